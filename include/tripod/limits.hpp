#pragma once
//! Limits of a configuration: link length ranges and hinge rotation limits.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "tripod/kinematics.hpp"

namespace tripod {

//! One broken limit, of a pose (check_limits) or along a move (analyse(), the certificate in certify.hpp).
//! `amount` is how far past the limit: [m] for lengths and the assembly, [rad] for hinges, [m/s] for a
//! rod's speed, [N] for a force (0 for pose).
//!
//! The origin is told by `during`: empty for a pose's check, which knows the value and the bound broken
//! (`value`, `limit`); set for a move's check, which knows when (`during->t_first`, `during->t_worst`)
//! and leaves `value` and `limit` NaN (they differ from sample to sample). describe() writes each
//! origin's own line.
struct Violation {
  //! too_short, too_long, hinge, assembly: a pose's or a move's; speed, force, pose: a move's only
  //! (pose: no pose at all, the lengths not assemblable or singular). assembly: M on the other side of
  //! the base's plane (a pose's value: its distance u [m]).
  enum class Kind { too_short, too_long, hinge, speed, force, pose, assembly };
  //! When along a move [s]: the first sample past the limit and where it is worst.
  struct During {
    double t_first = 0;
    double t_worst = 0;
  };
  Kind kind = Kind::pose;
  int link = 0;                 //!< 1..4 (0 for pose and assembly)
  HingeId hinge = HingeId::A;   //!< for Kind::hinge
  double value = std::numeric_limits<double>::quiet_NaN();  //!< a pose's: the length [m] or the hinge angle [rad]
  double limit = std::numeric_limits<double>::quiet_NaN();  //!< a pose's: the bound broken
  double amount = 0;            //!< value past limit, > 0 (the worst excess along a move)
  std::optional<During> during; //!< a move's: when; empty for a pose's

  //! A move's violation: first past the limit at t_first, worst (by `amount`) at t_worst.
  static Violation of_move(Kind kind, int link, HingeId hinge, double t_first, double t_worst, double amount) {
    Violation v;
    v.kind = kind, v.link = link, v.hinge = hinge, v.amount = amount, v.during = During{t_first, t_worst};
    return v;
  }
};

//! The kind's name as the tool's JSON gives it: "too_short", "too_long", "hinge", "speed", "force",
//! "pose", "assembly".
const char* kind_name(Violation::Kind k);

//! A readable one-line description. A pose's, e.g. "link 1 too long by 0.0123 m (1.7823 > 1.7700)"; a
//! move's, e.g. "link 1 too long by up to 0.0123 m (from t = 0.500 s, worst at 0.750 s)".
std::string describe(const Violation& v);

//! The cosine of each hinge's link direction with its mounting axis at pose q (indexed by HingeId);
//! a hinge is within its limit when this is >= cos(half_angle).
std::array<double, kHingeCount> hinge_cosines(const Robot& r, const Pose& q);

//! The same through a LinkFrame of the pose.
std::array<double, kHingeCount> hinge_cosines(const Robot& r, const LinkFrame& f);

//! The angle [rad] of each hinge's link from its mounting axis at pose q (indexed by HingeId).
std::array<double, kHingeCount> hinge_angles(const Robot& r, const Pose& q);

//! Every broken limit of pose q with lengths l = inverse_kinematics(q); empty when within all limits.
//! Strict: no tolerance. Hinges are checked only when the robot has them enabled.
std::vector<Violation> check_limits(const Robot& r, const Pose& q);
//! The same, given the lengths already computed.
std::vector<Violation> check_limits(const Robot& r, const Pose& q, const Lengths& l);
//! The same, given the lengths and the hinge cosines (hinge_cosines()).
std::vector<Violation> check_limits(const Robot& r, const Lengths& l, const std::array<double, kHingeCount>& cosines);

}  // namespace tripod
