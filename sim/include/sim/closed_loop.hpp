#pragma once
// Closed-loop simulation (Fig. 9's "experimental" half): a planned move through host -> DCU core ->
// H-bridges -> actuators -> mechanism -> potentiometers, with seeded noise and injected faults.

#include <string>
#include <vector>

#include "tripod/motion.hpp"

namespace sim {

struct Fault {
  enum class Kind { sensor_open, sensor_short, stall, overload, lost_commands };
  Kind kind = Kind::sensor_open;
  int link = 1;        // 1..4 (not used by lost_commands)
  double t = 0;        // injection time [s]
  double force = 3000; // overload: extra force against the motion [N]
};
const char* fault_name(Fault::Kind k);
// "sensor-open:2@3.0", "stall:1@2", "overload:3@2.5", "lost-commands@4": false when malformed
bool parse_fault(const std::string& s, Fault& f);

struct SimOptions {
  bool contour = true;               // contour control on the DCU (false: independent loops)
  bool single_precision = true;      // the DCU core in float (the target's), else double
  unsigned seed = 1;
  double control_rate = 1000;        // DCU step rate [Hz]
  int plant_substeps = 2;            // plant steps per control step (2 kHz: a fortieth of the actuator lag)
  double payload = 0;                // [kg]
  double extra_time = 3.0;           // run this long past the program's end [s]
  double record_dt = 0.01;           // [s]
  double extra_load[4] = {0, 0, 0, 0};  // a constant extra load against each rod's motion [N]
  double platform_target = 0;        // turntable angle to reach during the move [rad]
  double kp = 8;                     // DCU position gain [1/s]
  std::vector<Fault> faults;
};

struct SimRecord {
  double t = 0, progress = 0;
  tripod::Lengths program{}, measured{};  // program at wall time t; the rods' true lengths
  tripod::Vec3 planned = tripod::Vec3::Zero(), actual = tripod::Vec3::Zero();  // gripper, tripod frame
  double phi = 0;                    // actual tilt [rad]
  tripod::Lengths rates{};           // the rods' true rates [m/s]
  tripod::Lengths force{};           // link loads from the mechanism [N]
  double contour_error = 0;          // the actual gripper's distance from the planned path [m]
  double yaw = 0;                    // turntable angle [rad]
  uint32_t status = 0;
};

struct FaultReport {
  Fault fault;
  double t_safe = -1;                // first step in the safe state [s] (-1: never)
  double t_stopped = -1;             // every rod at rest after it [s]
  uint32_t status = 0;
};

struct SimResult {
  std::vector<SimRecord> records;
  double contour_max = 0, contour_rms = 0;
  double final_error = 0;            // gripper distance from the planned end at the end of the run [m]
  double link_error_max[4] = {}, link_error_rms[4] = {};  // program (wall time) vs measured [m]
  double t_done = -1;                // when the DCU reported done [s]
  std::vector<FaultReport> faults;
  int commands_outside_limits = 0;   // outputs that broke a limit (must be 0)
  uint32_t final_status = 0;
  double yaw = 0;
  tripod::Vec3 world_final = tripod::Vec3::Zero();  // gripper in the world frame (turntable turned)
  std::string refused;               // the DCU refused the program: why
};

//! The DCU refuses programs within its soft margin of a range's end: plans meant for execution are made
//! for this robot, its ranges pulled in by that margin and half a millimetre more (2.5 mm by default).
tripod::Outcome<tripod::Robot> executable_robot(const tripod::Robot& r);

//! Not reentrant: the DCU core (32 KB of program) lives in static storage, as on the unit.
tripod::Outcome<SimResult> simulate_closed_loop(const tripod::Robot& r, const tripod::Trajectory& program,
                                                const SimOptions& opt);

}  // namespace sim
