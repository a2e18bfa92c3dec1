#pragma once
// Telemetry as the host keeps it: one row per DCU sample, in SI units and seconds from the move's start.

#include <array>
#include <cstdint>
#include <string>
#include <functional>
#include <vector>

#include "dcu/core.hpp"
#include "dcu/wire.hpp"
#include "tripod/motion.hpp"
#include "tripod/table.hpp"

namespace host {

struct TelemetryRow {
  uint32_t seq = 0;
  uint64_t tick = 0;
  double t = 0;                      //!< [s] from the move's start (the tick START gave)
  uint32_t status = 0, program = 0;
  double clock = 0;                  //!< the program's clock [s]
  double kappa = 0;
  std::array<double, 4> measured{}, reference{}, duty{};
  double turntable = 0, turntable_target = 0;
  uint16_t ring = 0, moves = 0;
  bool recovered = false;            //!< came by RESEND
};

//! The row of a DCU sample; start_tick: the move's time 0, rate_hz: the DCU's tick rate.
template <class S>
TelemetryRow to_row(const dcu::Sample<S>& s, uint64_t start_tick, double rate_hz) {
  TelemetryRow r;
  r.seq = s.seq;
  r.tick = s.tick;
  r.t = (double(s.tick) - double(start_tick)) / rate_hz;
  r.status = s.status;
  r.program = s.program;
  r.clock = double(s.clock) / double(dcu::kClockUnit) / rate_hz;
  r.kappa = double(s.kappa);
  for (int i = 0; i < 4; ++i) r.measured[i] = double(s.measured[i]), r.reference[i] = double(s.reference[i]), r.duty[i] = double(s.duty[i]);
  r.turntable = double(s.turntable), r.turntable_target = double(s.turntable_target);
  r.ring = s.ring, r.moves = s.moves;
  return r;
}

//! The row of a TELEMETRY message, as the host received it.
TelemetryRow to_row(const dcu::wire::TelemetryMsg& m, uint64_t start_tick, double rate_hz);

//! The telemetry CSV's header (docs/protocol.md; lengths [m], angles [rad], times [s]).
inline constexpr const char* kTelemetryHeader =
    "t,seq,tick,status,program,clock,kappa,measured_l1,measured_l2,measured_l3,measured_l4,"
    "reference_l1,reference_l2,reference_l3,reference_l4,duty1,duty2,duty3,duty4,turntable,turntable_target,"
    "ring,moves,recovered";
//! kTelemetryHeader's columns with their quantities (io/csv.hpp writes them), and a row's numbers in
//! them: the integers exactly, the clock's rate kappa and the duties as ratios.
const tripod::Columns& telemetry_columns();
std::array<double, 24> telemetry_cells(const TelemetryRow& r);

//! The planned path as a polyline (n segments), for the contour error: the gripper's distance from it.
class PathMeter {
 public:
  explicit PathMeter(const tripod::Trajectory& tr, int n = 2000);
  //! A path of pieces (a move re-targeted): the gripper's point at program time t in [0, T].
  PathMeter(const std::function<tripod::Vec3(double)>& at, double T, int n = 2000);
  //! The distance from p to the path, searched near the path's point at time t first (where the gripper
  //! should be), and over the whole path when that answer is not clearly interior [m].
  double distance(const tripod::Vec3& p, double t) const;
  const tripod::Vec3& end() const { return path_.back(); }

 private:
  double near(const tripod::Vec3& p, size_t lo, size_t hi) const;
  std::vector<tripod::Vec3> path_;
  double T_ = 1;
};

}  // namespace host
