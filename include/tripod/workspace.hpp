#pragma once
//! The service area (section 3, Fig. 3): the set of gripper points M the robot reaches within its
//! length ranges and hinge limits, for one tilt phi or over every phi that link 4 allows.
//!
//! Method (docs/model.md, "Service area"): every limit of links 1..3 is fixed to the tilting base, so in
//! base coordinates the reachable set does not depend on phi; in cylindrical coordinates (x, rho, theta)
//! about the tilt axis, tilting by phi turns it by phi. For each (x, rho) the reachable angles are a
//! set of arcs, found in closed form (the hinge cone at A by bracketed root finding), and the service
//! area over a phi range is that set dilated by the range. Volume, membership, sections, the boundary
//! mesh and the nearest reachable point all come from these arcs.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tripod/intervals.hpp"
#include "tripod/limits.hpp"

namespace tripod {

//! Which tilt the service area is for: one phi, or (nullopt) the union over the robot's phi_range.
using PhiChoice = std::optional<double>;

//! A progress callback: called with the done fraction in [0, 1]. May be empty.
using Progress = std::function<void(double)>;

//! Base-frame angles theta_b (M_b = (x, rho cos theta_b, rho sin theta_b)) that satisfy every limit of
//! links 1..3 at radius rho [m] from the tilt axis and abscissa x [m].
IntervalSet base_arcs(const Robot& r, double x, double rho);
//! Tripod-frame angles theta = atan2(z, y) that are reachable at (x, rho) for the tilt choice.
IntervalSet world_arcs(const Robot& r, double x, double rho, const PhiChoice& phi);

//! The tilts phi (within phi_range) at which point p_OM is reachable; empty when it is not.
IntervalSet feasible_phi(const Robot& r, const Vec3& p_OM);
//! The tilts (within phi_range) at which p_OM meets every limit but hinge A's cone: a superset of
//! feasible_phi(), the same where hinge A has no limit, and without its costliest part (the cone's
//! arcs are found numerically).
IntervalSet feasible_phi_but_cone_A(const Robot& r, const Vec3& p_OM);

//! Whether the service area contains p_OM.
bool contains(const Robot& r, const Vec3& p_OM, const PhiChoice& phi = std::nullopt);

//! A tilt at which p_OM passes the strict limit check (check_limits), if there is one: the middle of a
//! window of feasible_phi(), or the given phi. On the boundary, within rounding, there may be none.
std::optional<double> verified_tilt(const Robot& r, const Vec3& p_OM, const PhiChoice& phi = std::nullopt);

//! A point's membership, and when outside, why: the limits broken at the tilt that comes closest
//! (for a fixed phi, at that phi).
struct Membership {
  bool inside = false;
  double phi = 0;                    //!< the tilt the answer refers to [rad]
  std::vector<Violation> reasons;    //!< empty when inside
  bool phi_out_of_range = false;     //!< a fixed phi outside the robot's phi_range
};
Membership classify(const Robot& r, const Vec3& p_OM, const PhiChoice& phi = std::nullopt);

//! Volume [m^3] with its error estimate and the axis-aligned bounds of the service area.
struct VolumeResult {
  double volume = 0;
  double error_estimate = 0;  //!< max(|V(n) - V(n/2)|, |V(n/2) - V(n/4)|) (docs/model.md)
  Vec3 min = Vec3::Zero(), max = Vec3::Zero();
  int n = 0;                  //!< cells per axis of the (x, rho^2) grid
};
//! Integrates the arc measure over (x, rho^2) with the midpoint rule on n x n cells (n rounded up to
//! a multiple of 4).
VolumeResult volume(const Robot& r, const PhiChoice& phi = std::nullopt, int n = 256,
                    const Progress& progress = {});
//! The midpoint-rule volume alone, for refinement studies.
double volume_at(const Robot& r, const PhiChoice& phi, int n);

//! A triangle mesh of the boundary, triangles wound with outward normals.
struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};
//! Marching tetrahedra over an n^3 grid of the bounds; each vertex placed on the boundary by bisection.
Mesh boundary_mesh(const Robot& r, const PhiChoice& phi, int n, const Progress& progress = {});

//! A planar section's boundary as polylines (closed ones repeat their first point at the end).
struct Section {
  char axis = 'z';          //!< the plane is axis = value
  double value = 0;
  std::vector<std::vector<Vec3>> curves;
};
Section section(const Robot& r, const PhiChoice& phi, char axis, double value, int n = 200);

//! The reachable point nearest to p_OM (p_OM itself when it is reachable); the answer passes the
//! strict limit check at verified_tilt().
Outcome<Vec3> nearest_point(const Robot& r, const Vec3& p_OM, const PhiChoice& phi = std::nullopt);

//! True when some point can be reached (a coarse scan); used to reject impossible robots.
bool service_area_nonempty(const Robot& r);

//! The range of x and of rho^2 over which links 2 and 3 can both be within their ranges.
struct XRange {
  double lo = 0, hi = 0;
};
XRange x_extent(const Robot& r);
//! The interval of rho^2 at abscissa x where links 2 and 3 are within their ranges (lo > hi: none).
Interval rho2_extent(const Robot& r, double x);

}  // namespace tripod
