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
};

//! Positions the gripper at p_OM from the configuration with lengths l0. Errors: invalid_argument for
//! non-finite input; internal if a result failed its own check (never a configuration past a limit).
Outcome<Positioning> position(const Robot& r, const Lengths& l0, const Vec3& p_OM);

//! Phi of eq. 4 at tilt phi for the target p_OM and start lengths l0 [m^2].
double positioning_cost(const Robot& r, const Lengths& l0, const Vec3& p_OM, double phi);

//! The minimiser of Phi over the feasible tilts of p_OM (empty set: nullopt).
std::optional<double> optimal_phi(const Robot& r, const Lengths& l0, const Vec3& p_OM);

}  // namespace tripod
