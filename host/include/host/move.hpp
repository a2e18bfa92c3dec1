#pragma once
// One program run on a connected session (docs/protocol.md section 6): BEGIN, knots until the ring is
// full, START, the knots kept coming, supervision of the telemetry until the DCU is done, and the
// telemetry it missed asked for again. Without I/O: call step() after each Session::poll().

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "host/program.hpp"
#include "host/session.hpp"
#include "host/telemetry.hpp"

namespace host {

class MoveRun {
 public:
  //! refused: knots refused while running, the DCU asked for its state (a fault is then the reason)
  enum class Phase { turning, begin, filling, starting, running, refused, finishing, done, failed, stopping, stopped };
  //! The turntable is within this of its target at the end of a move with one [rad].
  static constexpr double kYawTolerance = 1e-3;

  //! With `yaw`, the turntable is commanded there first (TURNTABLE), turns while the rods move, and the
  //! move is done when both are there.
  MoveRun(Session& s, const Program& p, uint32_t program_id, std::optional<double> yaw = std::nullopt);
  //! Advances; the phase after it. now: wall-clock seconds (as given to the session).
  Phase step(double now);
  //! A controlled stop (Ctrl-C): STOP, then wait until the DCU stands.
  void stop();
  Phase phase() const { return phase_; }
  //! Why it failed (or, for a move whose knots were refused, why it is ending): empty until then.
  const std::optional<tripod::Error>& failure() const { return failure_; }
  uint32_t fault_status() const { return fault_status_; }  //!< the status word with the fault, if one

  uint64_t start_tick() const { return start_tick_; }
  uint32_t first_sample() const { return first_; }
  uint32_t last_sample() const { return last_; }
  //! The move's telemetry, in order of sample number, from its first sample to the one that showed it
  //! done (or the last one received).
  std::vector<TelemetryRow> rows() const;
  //! Samples expected, received at first, recovered by RESEND, and lost (with their numbers).
  //! (a move that did not finish: up to the latest sample received)
  uint32_t expected() const { return end_seq() >= first_ && first_ ? end_seq() - first_ + 1 : 0; }
  uint32_t received() const;
  uint32_t recovered() const;
  std::vector<uint32_t> lost() const;
  //! The move's last sample: the one that showed it done, else the latest received.
  uint32_t end_seq() const { return last_ ? last_ : (s_.latest() ? s_.latest()->seq : 0); }

 private:
  // step()'s parts: the session lost, a latched fault, and each phase's own work
  void on_lost();
  void check_fault(const std::optional<dcu::wire::TelemetryMsg>& tl);
  void step_turning();
  void step_begin();
  void step_filling();
  void step_starting();
  void step_running(double now, const std::optional<dcu::wire::TelemetryMsg>& tl);
  void step_finishing(double now);
  void step_refused(double now);
  void step_stopping(const std::optional<dcu::wire::TelemetryMsg>& tl);

  Session& s_;
  const Program& p_;
  uint32_t program_;
  std::optional<double> yaw_;
  Phase phase_ = Phase::begin;
  std::optional<tripod::Error> failure_;
  uint32_t cmd_ = 0;
  uint64_t start_tick_ = 0;
  uint32_t first_ = 0, last_ = 0;
  uint32_t fault_status_ = 0;
  double finishing_since_ = -1, refused_at_ = 0;
  uint32_t state_cmd_ = 0;
  bool begun_ = false, turned_ = false;
};

}  // namespace host
