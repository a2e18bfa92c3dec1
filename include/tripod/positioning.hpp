#pragma once
//! Optimal positioning of the redundant machine (section 5, eq. 4).
//!
//! From the current lengths l0 and a target gripper point M_k: l2 and l3 follow from eq. 1; the tilt
//! phi, and with it l1 and l4, minimises Phi(phi) = (l1(phi) - l1_0)^2 + (l4(phi) - l4_0)^2 over the
//! tilts at which every length range and hinge limit holds.

#include <string>
#include <vector>

#include "tripod/workspace.hpp"

namespace tripod {

struct Positioning {
  bool reachable = false;
  Pose pose;                        //!< final pose: the target's (or, unreachable, the nearest point's)
  Lengths l{};                      //!< final lengths at `pose`, within every limit
  double cost = 0;                  //!< Phi at the optimum [m^2]
  Vec3 target = Vec3::Zero();
  Vec3 nearest = Vec3::Zero();      //!< the target itself when reachable
  std::vector<Violation> reasons;   //!< why the target is unreachable, at the tilt that comes closest
  double reason_phi = 0;            //!< that tilt [rad]
  bool force_limited = false;       //!< every reachable tilt of the (nearest) point overloads a link
  Vec4 static_force = Vec4::Zero(); //!< link forces holding the configuration at rest (with hold_payload) [N]
};

//! Beyond eq. 4: `hold_payload` >= 0 also keeps the end configuration's static link forces (holding
//! that payload at rest) within the actuators' force limit, which eq. 4 does not consider.
struct PositioningOptions {
  std::optional<double> hold_payload;  //!< [kg]; nullopt: eq. 4 as the paper states it
  double hold_fraction = 1.0;          //!< static forces within this fraction of force_max (room for dynamics)
};

//! Positions the gripper at p_OM from the configuration with lengths l0. Errors: invalid_argument for
//! non-finite input; internal if a result failed its own check (never a configuration past a limit).
//! With hold_payload, a point whose every reachable tilt overloads a link is unreachable
//! (force_limited): eq. 4's configuration is returned, within every geometric limit, flagged.
Outcome<Positioning> position(const Robot& r, const Lengths& l0, const Vec3& p_OM,
                              const PositioningOptions& opt = {});

//! The tilts within `windows` at which the static forces holding `payload` at p_OM are within the
//! force limit (a scan at 0.002 rad refined by bisection).
IntervalSet static_force_windows(const Robot& r, const Vec3& p_OM, const IntervalSet& windows, double payload,
                                 double fraction = 1.0);

//! Phi of eq. 4 at tilt phi for the target p_OM and start lengths l0 [m^2].
double positioning_cost(const Robot& r, const Lengths& l0, const Vec3& p_OM, double phi);

//! The minimiser of Phi over the feasible tilts of p_OM (empty set: nullopt); with `windows`, over
//! those instead of feasible_phi(p_OM).
std::optional<double> optimal_phi(const Robot& r, const Lengths& l0, const Vec3& p_OM,
                                  const IntervalSet* windows = nullptr);

}  // namespace tripod
