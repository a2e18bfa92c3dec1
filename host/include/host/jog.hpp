#pragma once
// A jog (tripod station): a rod, the gripper along a base-frame axis, or the tilt, moved at a speed for
// as long as its client keeps confirming it. The knots are made as the program runs, a fifth of a
// second ahead of the DCU's clock, along a path that never leaves the limits: the jog's reach along it
// is found before it starts (every length range, hinge and the assembly, and a margin from the
// singularity), and the speed falls to rest at its end. The program runs under the DCU's lease
// (docs/protocol.md, COMMAND op LEASE): each confirmation renews it for 120 ms of the DCU's time, and a
// lease that lapses brings the DCU's clock to rest over 50 ms, so the rods stand within 200 ms of the
// last confirmation whatever became of the client or the host. Without I/O: call step() after each
// Session::poll().

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "host/session.hpp"
#include "tripod/kinematics.hpp"

namespace host {

// The turntable's jog is not a program: the turntable's controller is sent a target a little ahead of
// where it stands, again as it turns, while the client confirms. The target is as far ahead as the
// controller's deceleration stops it from the jog's speed (v^2 / 2a), so that it turns at about that
// speed, and as much again as it turns while a new target is on its way (30 ms); once the targets stop
// it comes to rest within that and v / a. The targets stop early enough after the last confirmation for
// it to stand by a lease's time (120 ms of the DCU's), or at once with the host gone: at the 0.05 rad/s a
// turntable jog takes at most (a = 1 rad/s^2, the controller's profile; docs/drives.md) it rests within
// 0.2 s of the last confirmation with room for the station's and the link's hiccups.
struct JogSpec {
  enum class Kind { rod, axis, tilt, turntable };
  Kind kind = Kind::rod;
  int link = 1;         //!< Kind::rod: the rod, 1..4
  int axis = 0;         //!< Kind::axis: 0, 1, 2 for x, y, z of the base frame
  double speed = 0;     //!< signed: [m/s] for a rod or an axis, [rad/s] for the tilt
};

struct JogOptions {
  double rod_speed_max = 0.045;   //!< no rod faster than this [m/s] (the DCU's speed limit or the load's)
  double rod_accel = 0.25;        //!< no rod's speed changes faster than this [m/s^2]
  double lead = 0.2;              //!< knots made this far ahead of the DCU's clock [s]
  double lease = 0.12;            //!< each confirmation's lease [s of the DCU's time]
  double reach = 1.0;             //!< the path searched at most this far [m or rad] (a rod's stroke is 0.61 m)
  double singular_margin = 100;   //!< stop where the singularity measure falls below this times the threshold
  double turntable_accel = 1.0;   //!< the turntable controller's profile deceleration [rad/s^2] (the DCU's)
  double turntable_speed_max = 0.05;  //!< a turntable jog's speed at most [rad/s]: lease + latency + v / a within 0.2 s
  double turntable_latency = 0.03;   //!< a new target's way to the controller (the DCU, then the EPOS's set-point handshake) [s]
  double turntable_margin = 0.01;    //!< kept from the turntable's limits [rad]
};

//! The lengths along a jog's path at coordinate s >= 0 (its reach checked against every limit).
class JogPath {
 public:
  JogPath(const tripod::Robot& r, const tripod::Lengths& l0, const JogSpec& spec);
  //! The lengths at s, when the configuration there is within every limit and clear of the singularity.
  std::optional<tripod::Lengths> at(double s, double singular_margin) const;
  const tripod::Robot& robot() const { return r_; }

 private:
  const tripod::Robot& r_;
  tripod::Lengths l0_;
  tripod::Pose q0_;
  JogSpec spec_;
};

class JogRun {
 public:
  enum class Phase { begin, starting, running, ending, done, failed };
  JogRun(Session& s, const tripod::Robot& r, const tripod::Lengths& l0, const JogSpec& spec, uint32_t program, JogOptions o = {});
  //! Advances (now: wall-clock seconds as given to the session).
  Phase step(double now);
  //! The client's confirmation: the lease renewed (at most one LEASE in flight).
  void confirm();
  //! The client let go: the lease cut to a tick, so the DCU's clock comes to rest at once.
  void release();
  Phase phase() const { return phase_; }
  //! Why it failed (or, for a move whose knots were refused, why it is ending): empty until then.
  const std::optional<tripod::Error>& failure() const { return failure_; }
  double reach() const { return s_max_; }         //!< how far the path goes within the limits [m or rad]
  double travelled() const { return pos_; }         //!< the coordinate of the last knot made
  double speed() const { return v_target_; }      //!< the speed asked, limited by the rods' [m/s or rad/s]
  bool at_edge() const { return pos_ >= s_max_ - 1e-9 && v_ == 0; }
  uint32_t fault_status() const { return fault_status_; }
  //! The DCU's tick when the last renewal took effect (its ACK's), and when the jog started.
  uint64_t last_lease_tick() const { return lease_tick_; }
  uint64_t start_tick() const { return start_tick_; }
  //! The turntable's jog: the DCU's tick of the first sample after the last confirmation with the
  //! turntable at rest at its last target (within 0.5 mrad, under 1 mrad/s), 0 until then.
  uint64_t rest_tick() const { return rest_tick_; }

 private:
  void make_knots();
  uint16_t lease_ticks(double seconds) const;
  Phase step_turntable();
  Session& s_;
  JogPath path_;
  JogOptions o_;
  uint32_t program_;
  Phase phase_ = Phase::begin;
  std::optional<tripod::Error> failure_;
  double pos_ = 0, v_ = 0, s_max_ = 0, v_target_ = 0, a_ = 0, knot_dt_ = 0.005;
  uint32_t made_ = 0;
  uint32_t cmd_ = 0, lease_cmd_ = 0;
  bool begun_ = false, want_lease_ = false, released_ = false, started_ = false;
  uint32_t fault_status_ = 0;
  uint64_t lease_tick_ = 0, start_tick_ = 0;
  // the turntable's jog
  bool turntable_ = false;
  double theta0_ = 0, sign_ = 1, target_ = 0, last_theta_ = 0;
  uint64_t last_tick_ = 0, rest_tick_ = 0, confirmed_at_ = 0;
  uint32_t tt_cmd_ = 0;
};

}  // namespace host
