#include "host/jog.hpp"

#include <algorithm>
#include <cmath>

#include "tripod/limits.hpp"

namespace host {

using tripod::Lengths;
using tripod::Pose;
using tripod::Vec3;

JogPath::JogPath(const tripod::Robot& r, const Lengths& l0, const JogSpec& spec) : r_(r), l0_(l0), spec_(spec) {
  auto q = tripod::forward_kinematics(r, l0);
  q0_ = q ? *q : Pose{};
}

std::optional<Lengths> JogPath::at(double s, double singular_margin) const {
  const double d = spec_.speed >= 0 ? s : -s;
  Lengths l = l0_;
  Pose q = q0_;
  switch (spec_.kind) {
    case JogSpec::Kind::rod: {
      if (spec_.link < 1 || spec_.link > 4) return std::nullopt;
      l[spec_.link - 1] += d;
      auto fk = tripod::forward_kinematics(r_, l);
      if (!fk) return std::nullopt;
      q = *fk;
      break;
    }
    case JogSpec::Kind::axis: {
      if (spec_.axis < 0 || spec_.axis > 2) return std::nullopt;
      Vec3 e = Vec3::Zero();
      e[spec_.axis] = 1;
      q.p_OM += d * e;
      l = tripod::inverse_kinematics(r_, q);
      break;
    }
    case JogSpec::Kind::tilt:
      q.phi += d;
      l = tripod::inverse_kinematics(r_, q);
      break;
    case JogSpec::Kind::turntable: break;  // (the rods stand: JogRun's own)
  }
  for (double v : l)
    if (!std::isfinite(v)) return std::nullopt;
  if (!tripod::check_limits(r_, q, l).empty()) return std::nullopt;
  if (tripod::singularity(r_, q).measure < singular_margin * r_.spec.singularity_threshold) return std::nullopt;
  return l;
}

JogRun::JogRun(Session& s, const tripod::Robot& r, const Lengths& l0, const JogSpec& spec, uint32_t program, JogOptions o)
    : s_(s), path_(r, l0, spec), o_(o), program_(program) {
  const double rate = s.welcome().rate_hz ? s.welcome().rate_hz : 1000;
  knot_dt_ = 5 / rate;
  if ((spec.kind == JogSpec::Kind::rod && !(spec.link >= 1 && spec.link <= 4)) || (spec.kind == JogSpec::Kind::axis && !(spec.axis >= 0 && spec.axis <= 2)) ||
      !std::isfinite(spec.speed)) {
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::invalid_argument, "jog: a rod 1..4, an axis 0..2 and a finite speed"};
    return;
  }
  if (spec.kind == JogSpec::Kind::turntable) {
    // from where it stands to its limit (less a margin) on the side it turns
    turntable_ = true;
    sign_ = spec.speed >= 0 ? 1 : -1;
    theta0_ = last_theta_ = target_ = s.latest() ? double(s.latest()->turntable) : 0.0;
    const auto& w = s.welcome();
    const double lo = double(w.turntable_min) + o_.turntable_margin, hi = double(w.turntable_max) - o_.turntable_margin;
    s_max_ = std::max(0.0, sign_ > 0 ? hi - theta0_ : theta0_ - lo);
    v_target_ = std::min(std::abs(spec.speed), o_.turntable_speed_max);
    if (!s.latest()) phase_ = Phase::failed, failure_ = tripod::Error{tripod::Error::Code::refused, "no telemetry yet: the turntable's angle is not known"};
    else if (s_max_ <= 1e-3) phase_ = Phase::failed, failure_ = tripod::Error{tripod::Error::Code::refused, "the turntable is at its limit that way: no room to jog"};
    return;
  }
  // the reach: the path marched in steps of 2 mm (2 mrad) until a limit, and the step that crossed it
  // bisected to 0.1 mm (some 500 configurations at most: a millisecond or two, within the DCU's
  // watchdog at any speed the simulator runs)
  const double ds = 2e-3;
  if (!path_.at(0, o_.singular_margin)) {
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::refused, "the machine is not within every limit where it stands: no jog from here"};
    return;
  }
  double sm = 0;
  while (sm + ds <= o_.reach && path_.at(sm + ds, o_.singular_margin)) sm += ds;
  if (sm + ds <= o_.reach) {
    double hi = sm + ds;
    while (hi - sm > 1e-4) {
      const double mid = 0.5 * (sm + hi);
      (path_.at(mid, o_.singular_margin) ? sm : hi) = mid;
    }
  }
  s_max_ = sm;
  // the rods' speeds along the path: the fastest rod's rate per unit of s, at the start
  double g = 0;
  const double dg = std::min(5e-4, sm);
  if (auto a = path_.at(dg, o_.singular_margin); a && sm > 0)
    for (int i = 0; i < 4; ++i) g = std::max(g, std::abs((*a)[i] - l0[i]) / dg);
  if (g <= 0) g = 1;
  v_target_ = std::min(std::abs(spec.speed), 0.95 * o_.rod_speed_max / g);
  a_ = o_.rod_accel / g;
  if (s_max_ < 1e-3) {  // (less than a millimetre, or a milliradian: within the readings' noise of the limit)
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::refused, "a limit right there: no room to jog that way"};
  }
}

uint16_t JogRun::lease_ticks(double seconds) const {
  const double rate = s_.welcome().rate_hz ? s_.welcome().rate_hz : 1000;
  return uint16_t(std::clamp(std::lround(seconds * rate), 1L, 1000L));
}

void JogRun::make_knots() {
  // knots up to `lead` ahead of the DCU's clock; the speed ramps at the rods' acceleration, and falls to
  // rest at the reach's end
  const uint32_t lead = uint32_t(std::ceil(o_.lead / knot_dt_));
  while (made_ < s_.knots_tail() + lead) {
    double goal = std::min(v_target_, std::sqrt(2 * a_ * std::max(0.0, s_max_ - pos_)));
    const double v = std::clamp(goal, v_ - a_ * knot_dt_, v_ + a_ * knot_dt_);
    const double sn = std::min(s_max_, pos_ + std::max(0.0, v) * knot_dt_);
    if (sn <= pos_ && made_ >= 2) {
      v_ = 0;
      break;  // at rest at the end of the reach: the DCU holds the last knot
    }
    auto l = path_.at(sn, o_.singular_margin);
    if (!l) {
      s_max_ = pos_, v_ = 0;  // (between the reach's samples: stop where the last knot is)
      break;
    }
    s_.append(*l);
    pos_ = sn, v_ = std::max(0.0, v);
    ++made_;
  }
}

void JogRun::confirm() { want_lease_ = true; }

void JogRun::release() {
  if (released_) return;
  released_ = true;
  if (turntable_) {
    // let go: no more targets, and the target where it stops from here
    if (phase_ == Phase::begin) phase_ = Phase::done;
    else if (phase_ == Phase::running) {
      phase_ = Phase::ending;
      if (const auto& tl = s_.latest()) {
        const double theta = double(tl->turntable), lead = v_target_ * v_target_ / (2 * o_.turntable_accel) + v_target_ * o_.turntable_latency;
        target_ = theta0_ + sign_ * std::min(s_max_, std::max(0.0, sign_ * (theta - theta0_)) + lead);
        tt_cmd_ = s_.command(dcu::Op::turntable, 0, 0, float(target_));
      }
    }
    return;
  }
  if (phase_ == Phase::begin) {
    phase_ = Phase::done;
    return;
  }
  // a lease of one tick: the DCU's clock comes to rest over its lease ramp, and the program is discarded
  cmd_ = s_.command(dcu::Op::lease, program_, lease_ticks(0));
  phase_ = Phase::ending;
}

JogRun::Phase JogRun::step_turntable() {
  const auto& tl = s_.latest();
  if (!tl) return phase_;
  if (tl->status & dcu::kFaultLatched) {
    fault_status_ = tl->status;
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::fault, "the DCU faulted"};
    return phase_;
  }
  const double theta = double(tl->turntable), rate = s_.welcome().rate_hz ? s_.welcome().rate_hz : 1000;
  const bool fresh = tl->tick != last_tick_;
  if (phase_ == Phase::begin) {
    started_ = true;
    start_tick_ = lease_tick_ = confirmed_at_ = tl->tick;
    phase_ = Phase::running;
  }
  if (want_lease_) lease_tick_ = confirmed_at_ = tl->tick, want_lease_ = false;  // (a confirmation: the DCU's time of its word)
  pos_ = std::min(s_max_, std::max(0.0, sign_ * (theta - theta0_)));
  if (phase_ == Phase::running) {
    if (const Reply* r = tt_cmd_ ? s_.reply(tt_cmd_) : nullptr; r && r->result() != dcu::Result::ok) {
      phase_ = Phase::failed;
      failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused TURNTABLE: ") + dcu::result_name(r->result()) +
             (r->result() == dcu::Result::unhomed ? " (the turntable is not homed: tripod home --turntable)" : "")};
      return phase_;
    }
    // the confirmations stopped for a lease's time: no more targets; the turntable stops at the last (a
    // rule: deleted, Station.TheTurntablesJogTurnsWhileConfirmedAndRestsWithin200msOfItsClientsDeath fails)
    if (double(tl->tick - confirmed_at_) / rate > o_.lease) phase_ = Phase::ending;
  }
  // targets go on only while the turntable can still stop at the last one before the lease's time
  // has passed since the last confirmation (its deceleration and a set-point's way)
  const double stop_time = v_target_ / o_.turntable_accel + o_.turntable_latency;
  const bool extend = double(tl->tick - confirmed_at_) / rate <= std::max(0.02, o_.lease - stop_time);
  if (phase_ == Phase::running && extend && (!tt_cmd_ || s_.reply(tt_cmd_))) {
    const double lead = v_target_ * v_target_ / (2 * o_.turntable_accel) + v_target_ * o_.turntable_latency;
    const double goal = theta0_ + sign_ * std::min(s_max_, std::max(0.0, sign_ * (theta - theta0_)) + lead);
    if (std::abs(goal - target_) > 1e-4) target_ = goal, tt_cmd_ = s_.command(dcu::Op::turntable, 0, 0, float(target_));
  }
  if (phase_ == Phase::ending && fresh) {
    // at rest: at its last target (within 0.5 mrad), under 1 mrad/s from one sample to the next
    const double dt = double(tl->tick - last_tick_) / rate;
    if (last_tick_ && dt > 0 && std::abs(theta - last_theta_) / dt < 1e-3 && std::abs(theta - target_) < 5e-4) {
      rest_tick_ = tl->tick;
      phase_ = Phase::done;
    }
  }
  if (fresh) last_tick_ = tl->tick, last_theta_ = theta;
  return phase_;
}

JogRun::Phase JogRun::step(double now) {
  (void)now;
  if (phase_ == Phase::done || phase_ == Phase::failed) return phase_;
  if (s_.state() != Session::State::ready) {
    phase_ = Phase::failed;
    failure_ = s_.failure() ? *s_.failure() : tripod::Error{tripod::Error::Code::link, "no session with the DCU"};
    return phase_;
  }
  if (turntable_) return step_turntable();
  const auto& tl = s_.latest();
  if (started_ && tl && (tl->status & dcu::kFaultLatched)) {
    fault_status_ = tl->status;
    phase_ = Phase::failed;
    failure_ = tripod::Error{tripod::Error::Code::fault, "the DCU faulted"};
    return phase_;
  }
  switch (phase_) {
    case Phase::begin:
      if (!begun_) {
        cmd_ = s_.command(dcu::Op::begin, program_, 5);
        begun_ = true;
      } else if (const Reply* r = s_.reply(cmd_)) {
        if (r->result() != dcu::Result::ok) {
          phase_ = Phase::failed;
          failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused BEGIN: ") + dcu::result_name(r->result())};
          break;
        }
        s_.stream_open(program_, 5);
        make_knots();
        phase_ = Phase::starting;
      }
      break;
    case Phase::starting:
      if (auto bad = s_.knots_refused()) {
        phase_ = Phase::failed;
        failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused the jog's knots: ") + dcu::result_name(*bad)};
        break;
      }
      if (!lease_cmd_ && s_.knots_taken() >= 2) {
        lease_cmd_ = s_.command(dcu::Op::lease, program_, lease_ticks(o_.lease));
        cmd_ = s_.command(dcu::Op::start, program_);
      } else if (lease_cmd_ && s_.reply(cmd_)) {
        const Reply* lr = s_.reply(lease_cmd_);
        const Reply* sr = s_.reply(cmd_);
        if (!lr || lr->result() != dcu::Result::ok || sr->result() != dcu::Result::ok) {
          phase_ = Phase::failed;
          failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused the jog's ") + (lr && lr->result() != dcu::Result::ok ? "LEASE: " + std::string(dcu::result_name(lr->result()))
                                                                                                : "START: " + std::string(dcu::result_name(sr->result())))};
          break;
        }
        started_ = true;
        start_tick_ = sr->ack.tick, lease_tick_ = lr->ack.tick;
        phase_ = Phase::running;
      }
      make_knots();
      break;
    case Phase::running:
      if (auto bad = s_.knots_refused()) {
        phase_ = Phase::failed;
        failure_ = tripod::Error{tripod::Error::Code::refused, std::string("the DCU refused the jog's knots: ") + dcu::result_name(*bad)};
        break;
      }
      // renewed on the client's word, one LEASE at a time
      if (const Reply* lr = s_.reply(lease_cmd_); lr && lr->result() == dcu::Result::ok) lease_tick_ = std::max(lease_tick_, lr->ack.tick);
      if (want_lease_ && s_.reply(lease_cmd_)) {
        lease_cmd_ = s_.command(dcu::Op::lease, program_, lease_ticks(o_.lease));
        want_lease_ = false;
      }
      if (const Reply* lr = s_.reply(lease_cmd_); lr && lr->result() != dcu::Result::ok) {
        phase_ = Phase::ending;  // lapsed already: the program is stopping or gone
        break;
      }
      if (tl && tl->seq > 0 && (tl->status & dcu::kLapsed)) {
        phase_ = Phase::ending;
        break;
      }
      make_knots();
      break;
    case Phase::ending:
      if (tl && !(tl->status & dcu::kRunning) && (!released_ || s_.reply(cmd_))) phase_ = Phase::done;
      break;
    default: break;
  }
  return phase_;
}

}  // namespace host
