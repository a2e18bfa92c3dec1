// The simulated EPOS: its serial line, its object dictionary, its state machine and its profile position
// motion. See epos_sim.hpp.
#include "sim/epos_sim.hpp"

#include <algorithm>
#include <cmath>

namespace sim {

namespace {

constexpr uint8_t kOk = 0x4F, kFail = 0x46;  // 'O', 'F'
constexpr uint8_t kRead = 0x10, kWrite = 0x11, kAnswer = 0x00;

constexpr uint32_t kNoObject = 0x06020000, kNoSubindex = 0x06090011, kReadOnly = 0x06010002,
                   kRange = 0x06090030, kBadCommand = 0x0F00FFBF, kBadNode = 0x0F00FFB9;

constexpr uint16_t kCwSwitchOn = 0x01, kCwEnableVoltage = 0x02, kCwQuickStopOff = 0x04, kCwEnableOp = 0x08,
                   kCwNewSetpoint = 0x10, kCwImmediate = 0x20, kCwRelative = 0x40, kCwFaultReset = 0x80,
                   kCwHalt = 0x100;

bool known(uint16_t index) {
  switch (index) {
    case 0x1001: case 0x603F: case 0x6040: case 0x6041: case 0x6060: case 0x6061: case 0x6064: case 0x6067:
    case 0x607A: case 0x607C: case 0x607F: case 0x6081: case 0x6083: case 0x6084: case 0x6085: case 0x6098:
    case 0x6099: case 0x609A: return true;
    default: return false;
  }
}

bool valid_mode(int v) { return v == 1 || v == 3 || v == 6 || (v >= -6 && v <= -1); }
bool valid_method(int v) { return v == 23 || v == 27 || v == 35; }  // the methods simulated

// an INTEGER8 written in 32 bits: its value in the low byte, the rest zero (or its sign); false otherwise
bool int8_of(uint32_t value, int& v) {
  const uint32_t high = value >> 8;
  v = int8_t(value & 0xFF);
  return high == 0 || high == 0xFFFFFF;
}

}  // namespace

EposSim::EposSim(const EposParams& p) : p_(p) {
  mode_ = p.mode;
  max_pv_ = p.max_profile_velocity;
  window_ = p.position_window;
  shift_ = p.power_up_offset;
  pos_ = p.position + shift_;
  target_obj_ = target_ = int32_t(std::llround(pos_));
  sp_pv_ = pv_, sp_pa_ = pa_, sp_pd_ = pd_;
}

uint16_t EposSim::crc_xmodem(const uint8_t* bytes, size_t n) {
  uint16_t crc = 0;
  for (size_t i = 0; i < n; ++i) {
    crc = uint16_t(crc ^ (bytes[i] << 8));
    for (int b = 0; b < 8; ++b) crc = uint16_t(crc & 0x8000 ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

uint16_t EposSim::crc_words(const uint16_t* words, size_t n) {
  std::vector<uint8_t> be;
  be.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    be.push_back(uint8_t(words[i] >> 8));
    be.push_back(uint8_t(words[i] & 0xFF));
  }
  return crc_xmodem(be.data(), be.size());
}

// ---------------------------------------------------------------------------------------------------
// the line

void EposSim::receive(const uint8_t* bytes, size_t n) {
  for (size_t i = 0; i < n; ++i) take(bytes[i]);
}

size_t EposSim::transmit(uint8_t* out, size_t cap) {
  size_t n = 0;
  while (n < cap && !tx_.empty()) {
    out[n++] = tx_.front();
    tx_.pop_front();
  }
  return n;
}

std::vector<uint8_t> EposSim::transmit() {
  std::vector<uint8_t> out(tx_.begin(), tx_.end());
  tx_.clear();
  return out;
}

void EposSim::opcode(uint8_t b) {
  if (b == kRead || b == kWrite) {
    op_ = b;
    tx_.push_back(kOk);  // ready
    rx_ = Rx::len;
  } else {
    ++n_.unknown_opcodes;
    tx_.push_back(kFail);
    rx_ = Rx::opcode;
  }
}

void EposSim::take(uint8_t b) {
  since_byte_ = 0;
  switch (rx_) {
    case Rx::opcode: opcode(b); return;
    case Rx::len:
      body_.assign(1, b);
      need_ = 1 + 2 * (size_t(b) + 2);  // Len = b + 1 data words, then the CRC word
      rx_ = Rx::body;
      return;
    case Rx::body:
      body_.push_back(b);
      if (body_.size() == need_) process();
      return;
    case Rx::ready_ack:  // the master's 'O' to our answer's OpCode: the rest of the answer
      if (b == kOk) {
        tx_.insert(tx_.end(), answer_.begin(), answer_.end());
        rx_ = Rx::end_ack;
        return;
      }
      ++n_.answers_refused;
      rx_ = Rx::opcode;
      if (b != kFail) opcode(b);  // a new frame instead
      return;
    case Rx::end_ack:
      rx_ = Rx::opcode;
      if (b == kOk) return;
      ++n_.answers_refused;  // the master repeats its request if it wants the answer
      if (b != kFail) opcode(b);
      return;
  }
}

void EposSim::process() {
  const size_t len = size_t(body_[0]) + 1;
  std::vector<uint16_t> w(len + 2);
  w[0] = uint16_t((op_ << 8) | body_[0]);
  for (size_t i = 1; i < len + 2; ++i) w[i] = uint16_t(body_[2 * i - 1] | (body_[2 * i] << 8));
  if (crc_words(w.data(), len + 1) != w[len + 1]) {
    ++n_.crc_errors;
    tx_.push_back(kFail);
    rx_ = Rx::opcode;
    return;
  }
  ++n_.frames;
  tx_.push_back(kOk);  // end acknowledgement: the frame is taken

  uint32_t error = 0, value = 0;
  const bool read = op_ == kRead;
  if (len != (read ? 2u : 4u)) {
    error = kBadCommand;
  } else {
    const uint16_t index = w[1];
    const uint8_t node = uint8_t(w[2] >> 8), sub = uint8_t(w[2] & 0xFF);
    if (node != 0 && node != p_.node_id) {
      error = kBadNode;
    } else if (read) {
      error = read_object(index, sub, value);
      if (error) value = 0;
    } else {
      error = write_object(index, sub, uint32_t(w[3]) | (uint32_t(w[4]) << 16));
    }
  }
  if (error) ++n_.sdo_errors;

  std::vector<uint16_t> a;
  const size_t alen = read ? 4 : 2;
  a.push_back(uint16_t((kAnswer << 8) | (alen - 1)));
  a.push_back(uint16_t(error & 0xFFFF));
  a.push_back(uint16_t(error >> 16));
  if (read) {
    a.push_back(uint16_t(value & 0xFFFF));
    a.push_back(uint16_t(value >> 16));
  }
  const uint16_t crc = crc_words(a.data(), a.size());
  answer_.clear();
  answer_.push_back(uint8_t(alen - 1));
  for (size_t i = 1; i < a.size(); ++i) {
    answer_.push_back(uint8_t(a[i] & 0xFF));
    answer_.push_back(uint8_t(a[i] >> 8));
  }
  answer_.push_back(uint8_t(crc & 0xFF));
  answer_.push_back(uint8_t(crc >> 8));
  tx_.push_back(kAnswer);  // the answer's OpCode; the rest after the master's 'O'
  rx_ = Rx::ready_ack;
}

// ---------------------------------------------------------------------------------------------------
// the object dictionary

uint32_t EposSim::read_object(uint16_t index, uint8_t subindex, uint32_t& value) const {
  if (!known(index)) return kNoObject;
  if (index == 0x6099) {  // the homing speeds: sub 0 their number, 1 and 2 the speeds
    if (subindex > 2) return kNoSubindex;
    value = subindex == 0 ? 2u : subindex == 1 ? hs1_ : hs2_;
    return 0;
  }
  if (subindex != 0) return kNoSubindex;
  switch (index) {
    case 0x1001: value = error_register_; break;
    case 0x603F: value = error_code_; break;
    case 0x6040: value = cw_; break;
    case 0x6041: value = statusword(); break;
    case 0x6060:
    case 0x6061: value = uint8_t(mode_); break;  // an INTEGER8 in the low byte
    case 0x6064: value = uint32_t(int32_t(std::llround(pos_))); break;
    case 0x6067: value = window_; break;
    case 0x607A: value = uint32_t(target_obj_); break;
    case 0x607C: value = uint32_t(home_offset_); break;
    case 0x607F: value = max_pv_; break;
    case 0x6081: value = pv_; break;
    case 0x6083: value = pa_; break;
    case 0x6084: value = pd_; break;
    case 0x6085: value = qd_; break;
    case 0x6098: value = uint8_t(method_); break;
    case 0x609A: value = ha_; break;
    default: return kNoObject;
  }
  return 0;
}

uint32_t EposSim::write_object(uint16_t index, uint8_t subindex, uint32_t value) {
  if (!known(index)) return kNoObject;
  const auto accel = [&](uint32_t& to) {
    if (value < 1 || value > p_.max_acceleration) return kRange;
    to = value;
    return 0u;
  };
  if (index == 0x6099) {  // the homing speeds, within the maximal profile velocity
    if (subindex == 0) return kReadOnly;
    if (subindex > 2) return kNoSubindex;
    if (value < 1 || value > max_pv_) return kRange;
    (subindex == 1 ? hs1_ : hs2_) = value;
    return 0;
  }
  if (subindex != 0) return kNoSubindex;
  switch (index) {
    case 0x1001: case 0x603F: case 0x6041: case 0x6061: case 0x6064: return kReadOnly;
    case 0x6040:
      if (value > 0xFFFF) return kRange;
      control(uint16_t(value));
      return 0;
    case 0x6060: {
      int v = 0;
      if (!int8_of(value, v) || !valid_mode(v)) return kRange;
      if ((mode_ == 6) != (v == 6)) {  // into or out of homing mode: what either was doing stops
        moving_ = pending_valid_ = ack_ = false;
        target_ = int32_t(std::llround(pos_));
        if (homing()) hm_ = Hm::idle;
      }
      mode_ = int8_t(v);
      return 0;
    }
    case 0x6067: window_ = value; return 0;
    case 0x607A: target_obj_ = int32_t(value); ++n_.target_writes; return 0;
    case 0x607C: home_offset_ = int32_t(value); return 0;
    case 0x607F:
      if (value < 1 || value > 1000000) return kRange;
      max_pv_ = value;
      return 0;
    case 0x6081:
      if (value < 1 || value > max_pv_) return kRange;
      pv_ = value;
      return 0;
    case 0x6083: return accel(pa_);
    case 0x6084: return accel(pd_);
    case 0x6085: return accel(qd_);
    case 0x6098: {
      int v = 0;
      if (!int8_of(value, v) || !valid_method(v)) return kRange;
      method_ = int8_t(v);
      return 0;
    }
    case 0x609A: return accel(ha_);
    default: return kNoObject;
  }
}

// ---------------------------------------------------------------------------------------------------
// the state machine

uint16_t EposSim::statusword() const {
  uint16_t s = 0;
  switch (st_) {
    case State::not_ready: s = 0x0000; break;
    case State::switch_on_disabled: s = 0x0040; break;
    case State::ready_to_switch_on: s = 0x0021; break;
    case State::switched_on: s = 0x0023; break;
    case State::operation_enabled: s = 0x0037; break;  // with voltage enabled (the power stage on)
    case State::quick_stop_active: s = 0x0017; break;
    case State::fault_reaction_active: s = 0x001F; break;
    case State::fault: s = 0x0008; break;
    case State::unknown: break;  // (never the simulator's)
  }
  if (st_ != State::not_ready) s |= 0x0100;  // offset current measured (after the initialisation)
  if (st_ == State::operation_enabled && mode_ == 1) {
    const bool reached = (cw_ & kCwHalt) ? vel_ == 0 : !moving_ && std::abs(target_ - pos_) <= double(window_);
    if (reached) s |= 0x0400;
    if (ack_) s |= 0x1000;
  }
  if (st_ == State::operation_enabled && mode_ == 6) {
    // CiA 402: 10 at a standstill with no homing running (not started, interrupted, failed or done),
    // 12 homing attained, 13 homing error
    if ((hm_ == Hm::idle || hm_ == Hm::done) && vel_ == 0) s |= 0x0400;
    if (attained_) s |= 0x1000;
    if (homing_error_) s |= 0x2000;
  }
  if (following_error_) s |= 0x2000;
  if (referenced_ && st_ != State::not_ready) s |= 0x8000;  // position referenced to home position
  return s;
}

void EposSim::enter(State s) {
  const State from = st_;
  st_ = s;
  if (s == State::operation_enabled && from != State::operation_enabled) {
    moving_ = pending_valid_ = ack_ = false;
    target_ = int32_t(std::llround(pos_));  // holds where it stands
  }
  if (s != State::operation_enabled) moving_ = pending_valid_ = ack_ = false;
  if (s != State::operation_enabled && homing()) hm_ = Hm::idle;  // disabled: the homing interrupted
  // the power stage off: the geared turntable stops at once
  if (s != State::operation_enabled && s != State::quick_stop_active && s != State::fault_reaction_active) vel_ = 0;
}

void EposSim::control(uint16_t cw) {
  const uint16_t prev = cw_;
  cw_ = cw;
  if (cw & kCwFaultReset) {  // bit 7: its rising edge resets a fault; while high, no other command
    if (!(prev & kCwFaultReset) && st_ == State::fault) {
      error_code_ = 0;
      error_register_ = 0;
      following_error_ = false;
      enter(State::switch_on_disabled);
    }
    return;
  }
  // the command in bits 0-3 (CiA 402): disable voltage xxxx xx0x, quick stop xxxx x01x, shutdown
  // xxxx x110, switch on xxxx 0111 (also disable operation), enable operation xxxx 1111
  enum class Cmd { disable_voltage, quick_stop, shutdown, switch_on, enable } c;
  if (!(cw & kCwEnableVoltage)) c = Cmd::disable_voltage;
  else if (!(cw & kCwQuickStopOff)) c = Cmd::quick_stop;
  else if (!(cw & kCwSwitchOn)) c = Cmd::shutdown;
  else if (!(cw & kCwEnableOp)) c = Cmd::switch_on;
  else c = Cmd::enable;

  using S = State;
  S to = st_;
  bool allowed = false;
  switch (c) {
    case Cmd::shutdown:  // transitions 2, 6, 8
      allowed = st_ == S::switch_on_disabled || st_ == S::ready_to_switch_on || st_ == S::switched_on ||
                st_ == S::operation_enabled;
      to = S::ready_to_switch_on;
      break;
    case Cmd::switch_on:  // 3; and 5 (disable operation) from operation enabled
      allowed = st_ == S::ready_to_switch_on || st_ == S::switched_on || st_ == S::operation_enabled;
      to = S::switched_on;
      break;
    case Cmd::enable:  // 4; from ready to switch on, 3 then 4 (CiA 402's "switch on + enable operation")
      allowed = st_ == S::ready_to_switch_on || st_ == S::switched_on || st_ == S::operation_enabled;
      to = S::operation_enabled;
      break;
    case Cmd::disable_voltage:  // 7, 9, 10, 12
      allowed = st_ == S::switch_on_disabled || st_ == S::ready_to_switch_on || st_ == S::switched_on ||
                st_ == S::operation_enabled || st_ == S::quick_stop_active;
      to = S::switch_on_disabled;
      break;
    case Cmd::quick_stop:  // 7, 10 to switch on disabled; 11 to quick stop active
      allowed = st_ == S::switch_on_disabled || st_ == S::ready_to_switch_on || st_ == S::switched_on ||
                st_ == S::operation_enabled || st_ == S::quick_stop_active;
      to = st_ == S::operation_enabled || st_ == S::quick_stop_active ? S::quick_stop_active : S::switch_on_disabled;
      break;
  }
  if (!allowed) {  // refused: the state stays
    ++n_.refused_transitions;
    return;
  }
  if (to != st_) enter(to);
  if (!(cw & kCwNewSetpoint)) ack_ = false;  // the handshake: bit 12 follows bit 4 back down
  if (st_ == S::operation_enabled && mode_ == 1 && (cw & kCwNewSetpoint) && !(prev & kCwNewSetpoint)) setpoint();
  // homing mode: bit 4's rising edge starts a homing, its falling edge or the halt interrupts it
  if (st_ == S::operation_enabled && mode_ == 6) {
    if ((cw & kCwHalt) || !(cw & kCwNewSetpoint)) {
      if (homing()) hm_ = Hm::idle;
    } else if (!(prev & kCwNewSetpoint)) {
      start_homing();
    }
  }
}

void EposSim::start_homing() {
  ++n_.homings;
  hm_method_ = method_, hm_v1_ = hs1_, hm_v2_ = hs2_, hm_a_ = ha_, hm_offset_ = home_offset_;
  attained_ = homing_error_ = referenced_ = false;
  if (hm_method_ == 35) {  // actual position: the count here is the home offset, at once
    shift_ = hm_offset_ - true_position();
    pos_ = hm_offset_;
    attained_ = referenced_ = true;
    hm_ = Hm::done;
    return;
  }
  hm_dir_ = hm_method_ == 23 ? 1.0 : -1.0;
  hm_ = Hm::search;
}

void EposSim::inject_homing_error() {
  if (!homing()) return;
  homing_error_ = true;
  hm_ = Hm::idle;
}

void EposSim::power_cycle() {
  const Counters n = n_;
  const EposParams p = p_;
  EposParams q = p_;
  q.position = true_position();
  *this = EposSim(q);
  p_ = p;
  n_ = n;
}

void EposSim::setpoint() {
  int64_t t = target_obj_;
  if (cw_ & kCwRelative) t += moving_ ? target_ : std::llround(pos_);
  t = std::clamp<int64_t>(t, INT32_MIN, INT32_MAX);
  ++n_.setpoints;
  ack_ = true;
  if ((cw_ & kCwImmediate) || !moving_) {
    target_ = int32_t(t);
    moving_ = true;
    pending_valid_ = false;
    sp_pv_ = pv_, sp_pa_ = pa_, sp_pd_ = pd_;  // the profile as it stands at the set-point
  } else {
    pending_ = int32_t(t);
    pending_valid_ = true;
  }
}

void EposSim::inject_fault(uint16_t error_code) {
  error_code_ = error_code;
  // error register: bit 0 generic; bit 7 motion error for the 0x86xx codes (following error 0x8611)
  error_register_ = uint8_t(0x01 | ((error_code & 0xFF00) == 0x8600 ? 0x80 : 0));
  if (error_code == 0x8611) following_error_ = true;
  if (st_ == State::fault) return;
  // with the power stage on, the motor stops on the quick-stop ramp first
  enter(st_ == State::operation_enabled || st_ == State::quick_stop_active ? State::fault_reaction_active : State::fault);
}

// ---------------------------------------------------------------------------------------------------
// time and motion

void EposSim::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) return;
  if (rx_ != Rx::opcode) {
    since_byte_ += dt;
    if (since_byte_ >= p_.frame_timeout) {
      rx_ = Rx::opcode;
      ++n_.frame_timeouts;
    }
  }
  const int n = std::max(1, int(std::ceil(dt / 5e-4)));
  const double h = dt / n;
  for (int i = 0; i < n; ++i) {
    t_ += h;
    if (st_ == State::not_ready && t_ >= p_.init_time) enter(State::switch_on_disabled);
    advance(h);
  }
}

// towards a standstill at `rate`
static void brake(double& pos, double& vel, double rate, double h) {
  const double v0 = vel;
  vel = vel > 0 ? std::max(0.0, vel - rate * h) : std::min(0.0, vel + rate * h);
  pos += 0.5 * (v0 + vel) * h;
}

void EposSim::advance(double h) {
  const double kk = k();
  if (st_ == State::quick_stop_active || st_ == State::fault_reaction_active) {
    brake(pos_, vel_, qd_ * kk, h);
    if (vel_ == 0) enter(st_ == State::quick_stop_active ? State::switch_on_disabled : State::fault);
    return;
  }
  if (st_ == State::operation_enabled && mode_ == 6) return home(h);
  if (st_ != State::operation_enabled || mode_ != 1) {
    vel_ = 0;
    return;
  }
  const double vmax = sp_pv_ * kk, acc = sp_pa_ * kk, dec = sp_pd_ * kk;
  if ((cw_ & kCwHalt) || !moving_) {  // halt: to a standstill on the profile's deceleration; the target stays
    brake(pos_, vel_, dec, h);
    return;
  }
  // the time-optimal approach within the limits, trapezoidal (triangular for a short move): in the
  // direction of the target, the velocity at the step's end is the least of the profile velocity, the
  // present one plus a step of acceleration (of deceleration while still moving away), and the most
  // from which the deceleration still stops at the target after this step (with the position advanced
  // by the mean velocity: v'^2 / (2 dec) <= e - (v + v') h / 2); never less than a step of deceleration
  // below the present one (too fast for a target just ahead: it passes, and comes back)
  const double e = target_ - pos_;
  const double dir = e >= 0 ? 1.0 : -1.0;
  const double d = std::abs(e), v = dir * vel_;
  const double room = d - v * h / 2;
  const double stop = room > 0 ? (-dec * h + std::sqrt(dec * dec * h * h + 8 * dec * room)) / 2 : -1;
  if (stop <= dec * h && v >= 0 && v <= 2 * dec * h) {  // it stops at the target within this step
    pos_ = target_;
    vel_ = 0;
    moving_ = false;
    if (pending_valid_) {  // the buffered set-point follows
      target_ = pending_;
      pending_valid_ = false;
      moving_ = true;
      sp_pv_ = pv_, sp_pa_ = pa_, sp_pd_ = pd_;
    }
    return;
  }
  const double up = v < 0 ? dec : acc;
  const double v1 = std::max(std::min({vmax, v + up * h, stop}), v - dec * h);
  pos_ += dir * 0.5 * (v + v1) * h;
  vel_ = dir * v1;
}

// homing mode's motion: towards the velocity its phase wants at the homing acceleration (none when no
// homing runs: it stops), the switch passed first at the search speed, then again on the way back at the
// zero-search speed, where the zero is latched
void EposSim::home(double h) {
  const double kk = k(), acc = hm_a_ * kk;
  const double want = hm_ == Hm::search ? hm_dir_ * hm_v1_ * kk : hm_ == Hm::back ? -hm_dir_ * hm_v2_ * kk : 0.0;
  const double v0 = vel_;
  vel_ = want > v0 ? std::min(want, v0 + acc * h) : std::max(want, v0 - acc * h);
  const double t0 = true_position();
  pos_ += 0.5 * (v0 + vel_) * h;
  const double t1 = true_position();
  if (!homing()) return;
  if (t1 < p_.travel_min || t1 > p_.travel_max) {  // a travel limit before the switch: a homing error
    homing_error_ = true;
    hm_ = Hm::idle;
    return;
  }
  if (!p_.home_switch_present) return;
  const double sw = p_.home_switch, d = hm_ == Hm::search ? hm_dir_ : -hm_dir_;  // the way it must pass
  if (!(d > 0 ? t0 < sw && t1 >= sw : t0 > sw && t1 <= sw)) return;
  if (hm_ == Hm::search) {
    hm_ = Hm::back;
    return;
  }
  shift_ = hm_offset_ - sw;  // the count at the switch is the home offset
  pos_ = t1 + shift_;
  attained_ = referenced_ = true;
  hm_ = Hm::done;
}

}  // namespace sim
