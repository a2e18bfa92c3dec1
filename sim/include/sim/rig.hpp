#pragma once
// The simulated machine as the DCU's board sees it: four actuators through their H-bridges, their
// potentiometers and ADC, the turntable under its position controller, and the mechanism that loads the
// rods (eq. 3), with seeded noise and injected faults. `tripod simulate` and the virtual DCU
// (`tripod dcu-sim`) both run the DCU core against it.

#include <array>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "dcu/core.hpp"
#include "dcu/epos.hpp"
#include "sim/epos_sim.hpp"
#include "sim/plant.hpp"
#include "tripod/kinematics.hpp"

namespace sim {

struct Fault {
  //! turntable: the EPOS reports a fault (a following error); epos-line: its serial line goes dead
  enum class Kind { sensor_open, sensor_short, stall, overload, lost_commands, turntable, epos_line };
  Kind kind = Kind::sensor_open;
  int link = 1;        // 1..4 (not used by lost_commands)
  double t = 0;        // injection time [s] (from the move's start in simulate, from start-up in dcu-sim)
  double force = 3000; // overload: extra force against the motion [N]
};
const char* fault_name(Fault::Kind k);
// "sensor-open:2@3.0", "stall:1@2", "overload:3@2.5", "lost-commands@4", "turntable@1", "epos-line@2";
// fails (invalid_argument) when malformed, a blank anywhere included, or at a time not in [0, 1e6] s
tripod::Outcome<Fault> parse_fault(const std::string& s);

struct RigOptions {
  unsigned seed = 1;
  double control_rate = 1000;        // the DCU's step rate [Hz]
  int plant_substeps = 2;            // plant steps per control step (2 kHz: a fortieth of the actuator lag)
  double payload = 0;                // [kg]
  double extra_load[4] = {0, 0, 0, 0};  // a constant extra load against each rod's motion [N]
  std::vector<Fault> faults;
  //! The turntable's EPOS on its serial line (115 200 baud, 8N1: 11.52 bytes a millisecond each way):
  //! the DCU talks to a simulated EPOS (sim::EposSim) through epos_in() and epos_out(), and the turntable
  //! turns as the EPOS drives it. Off: the DCU's three numbers and halt flag drive the turntable's model.
  bool epos = false;
  double epos_baud = 115200;
  //! The EPOS's turntable as it powers up: its count's zero this far from the machine's (the angle it
  //! reports minus the true one, until a homing sets the zero), and its home switch, at this true angle
  //! (or none: a search never finds it) [rad of the turntable].
  double turntable_power_up_offset = 0;
  double turntable_home_switch = 0;
  bool turntable_home_switch_present = true;
  double turntable_travel = 1e300;  //!< a homing that reaches this far from 0 (true) fails: a homing error [rad]
  //! The potentiometers' errors against the robot file's maps (dcu-sim --sensor-error): the true length
  //! at a count is (offset + error.offset) + counts * gain * (1 + error.gain); noise adds to the reading.
  struct SensorError {
    double offset = 0;  //!< [m]
    double gain = 0;    //!< relative
    double noise = -1;  //!< the reading's standard deviation [counts]; < 0: the model's (0.7)
  };
  std::array<SensorError, 4> sensor_error{};
};

//! The turntable's drive: encoder counts per turntable radian (the robot file's `dcu.epos`).
double turntable_counts_per_rad(const tripod::Robot& r);

//! Outputs that break a limit of this configuration (0 to 5 of them): a duty off [0, 1] or above the speed
//! limit, both inputs of a bridge high, a rod driven further into its soft margin, a duty in the safe
//! state, a turntable target off its range.
template <class S>
int outside_limits(const dcu::Config<S>& c, const dcu::Outputs<S>& out);

class Rig {
 public:
  //! The rods at `start` (true lengths), at rest; the turntable at 0.
  Rig(const tripod::Robot& r, const RigOptions& o, const tripod::Lengths& start);

  //! The board's inputs at time t [s] since the rig's start: ADC counts, DIAG lines, the turntable's
  //! angle (host_counter is the caller's). Faults due by t are injected first. Error not_assemblable
  //! when the rods reached lengths that cannot be assembled.
  template <class S>
  tripod::Outcome<dcu::Inputs<S>> read(double t);
  //! The DCU's outputs applied over one control period from time t.
  template <class S>
  void apply(const dcu::Outputs<S>& out, double t);
  //! Restarts the sensor noise from the seed (at a program's start, so that a move's run does not
  //! depend on how long the unit stood before it).
  void reseed() { rng_.seed(o_.seed); }
  //! Commands lost at t (a lost_commands fault is due).
  bool lost_commands(double t) const;

  tripod::Lengths lengths() const;
  tripod::Lengths rates() const;
  const tripod::Pose& pose() const { return q_; }
  const tripod::Vec4& forces() const { return F_; }
  double yaw() const { return platform_.angle; }
  //! The EPOS's serial line (RigOptions::epos): bytes from the DCU; bytes for it, at the line's pace.
  void epos_in(const uint8_t* bytes, size_t n);
  size_t epos_out(uint8_t* out, size_t cap);
  const EposSim* epos() const { return epos_.get(); }
  bool at_rest() const;
  //! Link (rod) 1..4 cannot move as driven: jammed, its clutch slipping, or against an end stop.
  bool stalled(int link) const { return jammed_[link - 1] || act_[link - 1].stalled; }
  const RigOptions& options() const { return o_; }

 private:
  const tripod::Robot* r_;
  RigOptions o_;
  std::array<Sensor, 4> sensors_{};
  std::array<Actuator, 4> act_{};
  std::array<HBridge, 4> bridge_{};
  std::array<bool, 4> jammed_{};
  Platform platform_;
  std::unique_ptr<EposSim> epos_;
  std::vector<uint8_t> to_epos_, to_dcu_;
  double credit_in_ = 0, credit_out_ = 0;
  bool epos_fault_done_ = false;
  std::mt19937_64 rng_;
  tripod::Pose q_;
  tripod::Vec4 qd_prev_ = tripod::Vec4::Zero(), qdd_ = tripod::Vec4::Zero(), F_ = tripod::Vec4::Zero();
};

}  // namespace sim
