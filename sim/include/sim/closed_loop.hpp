#pragma once
// Closed-loop simulation (Fig. 9's "experimental" half): a planned move through host -> DCU core ->
// H-bridges -> actuators -> mechanism -> potentiometers, with seeded noise and injected faults.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "host/telemetry.hpp"
#include "sim/rig.hpp"
#include "tripod/motion.hpp"
#include "tripod/table.hpp"

namespace sim {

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
  std::vector<Fault> faults;         // times from the move's start
  //! The rods' true lengths at the start, when not where the program starts (a plan made from
  //! measured lengths); within the DCU's start tolerance of the program's first knot.
  std::optional<tripod::Lengths> start;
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

//! The measured move as a row of the trajectory's table (tripod::trajectory_columns(); simulate --csv):
//! the rods' true lengths and rates, the gripper's point, the tilt and the link loads at time t.
std::array<double, 17> measured_row(const SimRecord& r);
//! Program against measured (Fig. 9; simulate --compare and the demo's file): the columns, and a row.
const tripod::Columns& compare_columns();
std::array<double, 13> compare_row(const SimRecord& r);

struct FaultReport {
  Fault fault;
  double t_safe = -1;                // first step in the safe state [s] (-1: never)
  double t_stopped = -1;             // every rod at rest after it [s]
  double t_driven = -1;              // a link's fault: the start of the last stretch before the safe state in
                                     // which the rod could not move and was driven at a duty of at least the
                                     // stall check's (0.3) [s] (-1: none reached the safe state)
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
  std::vector<host::TelemetryRow> telemetry;  // the DCU's telemetry samples, as a host would log them
};

//! The program goes to the DCU core as host::make_program() samples it (5 ms knots), streamed into its
//! ring as room frees. Not reentrant: the DCU core lives in static storage, as on the unit.
tripod::Outcome<SimResult> simulate_closed_loop(const tripod::Robot& r, const tripod::Trajectory& program,
                                                const SimOptions& opt);

}  // namespace sim
