#include "host/move.hpp"

#include <algorithm>
#include <cmath>

namespace host {

MoveRun::MoveRun(Session& s, const Program& p, uint32_t program_id, std::optional<double> yaw)
    : s_(s), p_(p), program_(program_id), yaw_(yaw), phase_(yaw ? Phase::turning : Phase::begin) {}

void MoveRun::stop() {
  if (phase_ == Phase::done || phase_ == Phase::failed || phase_ == Phase::stopped || phase_ == Phase::stopping) return;
  cmd_ = s_.command(dcu::Op::stop);
  phase_ = Phase::stopping;
}

MoveRun::Phase MoveRun::step(double now) {
  // a lost session first, then a latched fault, then the phase's own work
  if (s_.state() == Session::State::lost || s_.state() == Session::State::failed) {
    on_lost();
    return phase_;
  }
  const auto& tl = s_.latest();
  check_fault(tl);
  switch (phase_) {
    case Phase::turning: step_turning(); break;
    case Phase::begin: step_begin(); break;
    case Phase::filling: step_filling(); break;
    case Phase::starting: step_starting(); break;
    case Phase::running: step_running(now, tl); break;
    case Phase::finishing: step_finishing(now); break;
    case Phase::refused: step_refused(now); break;
    case Phase::stopping: step_stopping(tl); break;
    default: break;
  }
  return phase_;
}

void MoveRun::on_lost() {
  if (phase_ != Phase::done && phase_ != Phase::stopped) phase_ = Phase::failed, failure_ = s_.failure() ? *s_.failure() : tripod::Error{tripod::Error::Code::link, "the link was lost"};
}

void MoveRun::check_fault(const std::optional<dcu::wire::TelemetryMsg>& tl) {
  // a fault ends it, whatever the phase
  if (tl && (tl->status & dcu::kFaultLatched) && tl->seq >= first_ && first_ && phase_ != Phase::done) {
    fault_status_ = tl->status;
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::fault, "the DCU faulted"};
  }
}

void MoveRun::step_turning() {
  if (!turned_) {
    cmd_ = s_.command(dcu::Op::turntable, 0, 0, float(*yaw_));
    turned_ = true;
  } else if (const Reply* r = s_.reply(cmd_)) {
    if (r->result() != dcu::Result::ok) {
      phase_ = Phase::failed;
      failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused TURNTABLE: ") + dcu::result_name(r->result()) +
             (r->result() == dcu::Result::unhomed ? " (the turntable is not homed: tripod home --turntable)" : "")};
      fault_status_ = r->ack.status & dcu::kFaultLatched ? r->ack.status : 0;
      return;
    }
    phase_ = Phase::begin;
  }
}

void MoveRun::step_begin() {
  if (!begun_) {
    cmd_ = s_.command(dcu::Op::begin, program_, p_.knot_ticks);
    begun_ = true;
  } else if (const Reply* r = s_.reply(cmd_)) {
    if (r->result() != dcu::Result::ok) {
      phase_ = Phase::failed;
      failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused BEGIN: ") + dcu::result_name(r->result())};
      fault_status_ = r->ack.status & dcu::kFaultLatched ? r->ack.status : 0;
      return;
    }
    s_.stream(program_, p_);
    phase_ = Phase::filling;
  }
}

void MoveRun::step_filling() {
  if (auto bad = s_.knots_refused()) {
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused the program's knots: ") + dcu::result_name(*bad)};
    return;
  }
  const uint32_t ring = s_.welcome().ring ? s_.welcome().ring : dcu::kRing;
  if (s_.knots_taken() >= std::min<uint32_t>(uint32_t(s_.knots_total()), ring - dcu::kMaxChunk)) {
    cmd_ = s_.command(dcu::Op::start, program_);
    phase_ = Phase::starting;
  }
}

void MoveRun::step_starting() {
  if (const Reply* r = s_.reply(cmd_)) {
    if (r->result() != dcu::Result::ok) {
      phase_ = Phase::failed;
      failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused START: ") + dcu::result_name(r->result())};
      return;
    }
    start_tick_ = r->ack.tick;
    first_ = r->ack.telemetry_seq + 1;
    s_.want(first_, 0);  // from the first sample on, as they come
    phase_ = Phase::running;
  }
}

void MoveRun::step_running(double now, const std::optional<dcu::wire::TelemetryMsg>& tl) {
  if (auto bad = s_.knots_refused()) {
    // the DCU stops at the last knot it took; stop the program cleanly, and ask why: a fault that
    // discarded the program is the reason, not the refusal it brought
    failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused the program's knots: ") + dcu::result_name(*bad)};
    cmd_ = s_.command(dcu::Op::stop);
    state_cmd_ = s_.command(dcu::Op::state);
    refused_at_ = now;
    phase_ = Phase::refused;
    return;
  }
  if (tl && tl->seq >= first_ && tl->program == program_ && (tl->status & dcu::kDone) && !(tl->status & dcu::kRunning) &&
      (!yaw_ || std::abs(double(tl->turntable) - *yaw_) <= kYawTolerance)) {
    last_ = tl->seq;
    s_.want(first_, last_);
    phase_ = Phase::finishing;
    finishing_since_ = now;
  }
}

void MoveRun::step_finishing(double now) {
  // wait for what RESEND brings, for up to a second of the DCU's time
  const double speed = s_.welcome().speed > 0 ? s_.welcome().speed : 1;
  if (s_.missing().empty() || (now - finishing_since_) * speed > 1.0) phase_ = Phase::done;
}

void MoveRun::step_refused(double now) {
  const Reply* r = s_.reply(state_cmd_);
  const uint32_t st = r ? r->state.status : 0;
  if (st & dcu::kFaultLatched) fault_status_ = st, failure_ = tripod::Error{tripod::Error::Code::fault, "the DCU faulted"};
  const double speed = s_.welcome().speed > 0 ? s_.welcome().speed : 1;
  if (r || (now - refused_at_) * speed > 1.0) phase_ = Phase::failed;
}

void MoveRun::step_stopping(const std::optional<dcu::wire::TelemetryMsg>& tl) {
  if (tl && tl->seq >= first_ && !(tl->status & dcu::kRunning)) {
    if (first_) last_ = std::max(last_, tl->seq);
    phase_ = Phase::stopped;
  }
}

std::vector<TelemetryRow> MoveRun::rows() const {
  std::vector<TelemetryRow> out;
  const double rate = s_.welcome().rate_hz ? s_.welcome().rate_hz : 1000;
  const uint32_t last = last_ ? last_ : (s_.latest() ? s_.latest()->seq : 0);
  for (auto it = s_.telemetry().lower_bound(first_); first_ && it != s_.telemetry().end() && it->first <= last; ++it) {
    const auto& m = it->second;
    TelemetryRow r = to_row(m, start_tick_, rate);
    r.recovered = s_.recovered().count(m.seq) > 0;
    out.push_back(r);
  }
  return out;
}

uint32_t MoveRun::received() const {
  uint32_t n = 0;
  for (const auto& r : rows()) n += !r.recovered;
  return n;
}

uint32_t MoveRun::recovered() const {
  uint32_t n = 0;
  for (const auto& r : rows()) n += r.recovered;
  return n;
}

std::vector<uint32_t> MoveRun::lost() const {
  std::vector<uint32_t> l;
  for (uint32_t q = first_; first_ && q <= end_seq(); ++q)
    if (!s_.telemetry().count(q)) l.push_back(q);
  return l;
}

}  // namespace host
