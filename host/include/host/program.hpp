#pragma once
// The host's side of a program: a planned trajectory as the DCU runs it. The DCU takes a stream of knots
// (the four link lengths every knot_ticks ticks) and refuses any within its soft margin of a range's
// end, so plans meant for execution are made for the robot with its ranges pulled in.

#include <array>
#include <cstdint>
#include <vector>

#include "tripod/motion.hpp"
#include "tripod/planner.hpp"

namespace host {

//! The DCU's soft margin [m] and the extra half millimetre plans keep inside it.
inline constexpr double kSoftMargin = 0.002, kPlanMargin = 0.0005;

//! The robot that plans meant for the DCU are made for: its ranges pulled in by `soft_margin` and
//! half a millimetre more (2.5 mm by default).
tripod::Outcome<tripod::Robot> executable_robot(const tripod::Robot& r, double soft_margin = kSoftMargin);

struct Program {
  uint16_t knot_ticks = 5;                    //!< knot spacing [ticks]
  double knot_dt = 0.005;                     //!< the same in seconds
  std::vector<std::array<double, 4>> knots;   //!< link lengths [m], knots[k] at k * knot_dt
  double duration() const { return knots.empty() ? 0 : knot_dt * double(knots.size() - 1); }
};

//! Samples a trajectory at knot_ticks / rate_hz: knot k at k * knot_dt, the last at the trajectory's
//! end (the final segment shorter when the duration is not a whole number of knots, so that it ends
//! exactly there and at rest).
Program make_program(const tripod::Trajectory& tr, uint16_t knot_ticks = 5, double rate_hz = 1000);

//! The robot a DCU's plans are made for, from the soft margin its WELCOME gives (in float: the
//! default's own value when it is the default).
tripod::Outcome<tripod::Robot> executable_robot_for(const tripod::Robot& r, float welcome_soft_margin);

//! A move planned from a DCU's measured state (its STATE's measured_mean) to `target`, for the robot
//! `rx` (executable_robot_for): the certified planner's plan. A target outside the service area is an
//! error (not_reachable) naming why and the nearest reachable point, unless `nearest` (the plan then
//! goes there); the plan may still be infeasible (runnable says why). `tripod run` and
//! `tripod station` plan through this.
tripod::Outcome<tripod::Plan> plan_from_state(const tripod::Robot& rx, const tripod::Lengths& measured, const tripod::Vec3& target,
                                              const tripod::PlanOptions& o, bool nearest);
//! Whether a plan may be run: refused (no duration, or its violations, in words) unless it is feasible.
tripod::Outcome<void> runnable(const tripod::Plan& p);

}  // namespace host
