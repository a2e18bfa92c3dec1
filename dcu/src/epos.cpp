// The DCU's EPOS client: the frames, the link's handshakes and the drive's state machine. See epos.hpp.
#include "dcu/epos.hpp"

namespace dcu::epos {

namespace {

bool finite_(float v) { return v == v && v - v == 0; }
bool in_(float v, float lo, float hi) { return finite_(v) && v >= lo && v <= hi; }
// to the nearest integer, halves away from zero; |v| within the int32 range (checked by the caller)
int32_t round_(float v) { return v >= 0 ? int32_t(v + 0.5f) : -int32_t(-v + 0.5f); }
int32_t abs_(int32_t v) { return v < 0 ? -v : v; }

constexpr float kMaxCounts = 2.0e9f;    // |target| [counts]: int32 with a margin
constexpr float kMaxProfile = 1.0e8f;   // profile velocity [rpm] and accelerations [rpm/s]: uint32 with a margin

}  // namespace

State decode(uint16_t s) {
  // CiA 402's patterns over bits 0-3, 5 and 6
  if ((s & 0x4F) == 0x00) return State::not_ready;
  if ((s & 0x4F) == 0x40) return State::switch_on_disabled;
  if ((s & 0x6F) == 0x21) return State::ready_to_switch_on;
  if ((s & 0x6F) == 0x23) return State::switched_on;
  if ((s & 0x6F) == 0x27) return State::operation_enabled;
  if ((s & 0x6F) == 0x07) return State::quick_stop_active;
  if ((s & 0x4F) == 0x0F) return State::fault_reaction_active;
  if ((s & 0x4F) == 0x08) return State::fault;
  return State::unknown;
}

const char* state_name(State s) {
  switch (s) {
    case State::unknown: return "unknown";
    case State::not_ready: return "not ready to switch on";
    case State::switch_on_disabled: return "switch on disabled";
    case State::ready_to_switch_on: return "ready to switch on";
    case State::switched_on: return "switched on";
    case State::operation_enabled: return "operation enabled";
    case State::quick_stop_active: return "quick stop active";
    case State::fault_reaction_active: return "fault reaction active";
    case State::fault: return "fault";
  }
  return "?";
}

const char* homing_state_name(HomingState s) {
  switch (s) {
    case HomingState::not_homed: return "not homed";
    case HomingState::homing: return "homing";
    case HomingState::homed: return "homed";
    case HomingState::error: return "homing error";
    case HomingState::timed_out: return "homing timed out";
    case HomingState::aborted: return "homing aborted";
  }
  return "?";
}

uint16_t frame_crc(const uint16_t* words, size_t n) {
  // the register shifts each word in, most significant bit first; a bit carried out of bit 15 folds the
  // generator 0x1021 back in. The zero CRC word at the end pushes the last data bits through (the
  // "augmented" form, equal to CRC-16/XMODEM over the bytes before it).
  uint32_t reg = 0;
  for (size_t i = 0; i < n; ++i) {
    const uint32_t w = i + 1 == n ? 0u : words[i];
    for (int bit = 15; bit >= 0; --bit) {
      reg = (reg << 1) | ((w >> bit) & 1u);
      if (reg & 0x10000u) reg ^= 0x11021u;
    }
  }
  return uint16_t(reg);
}

bool make_frame(uint8_t opcode, const uint16_t* data, int len, Frame& out) {
  if (len < 1 || len > kMaxData || !data) return false;
  Frame f;
  f.len = uint8_t(len);
  f.word[0] = uint16_t((opcode << 8) | (len - 1));
  for (int i = 0; i < len; ++i) f.word[1 + i] = data[i];
  f.word[len + 1] = 0;
  f.word[len + 1] = frame_crc(f.word, f.words());
  out = f;
  return true;
}

Frame read_object(uint16_t index, uint8_t subindex, uint8_t node) {
  const uint16_t d[2] = {index, uint16_t((node << 8) | subindex)};
  Frame f;
  make_frame(kOpRead, d, 2, f);
  return f;
}

Frame write_object(uint16_t index, uint8_t subindex, uint32_t value, uint8_t node) {
  const uint16_t d[4] = {index, uint16_t((node << 8) | subindex), uint16_t(value & 0xFFFFu), uint16_t(value >> 16)};
  Frame f;
  make_frame(kOpWrite, d, 4, f);
  return f;
}

size_t wire_bytes(const Frame& f, uint8_t* out, size_t cap) {
  const size_t n = 2 + 2 * (size_t(f.len) + 1);
  if (!out || cap < n || f.len < 1 || f.len > kMaxData) return 0;
  out[0] = f.opcode();
  out[1] = uint8_t(f.word[0] & 0xFF);
  for (size_t i = 1; i < f.words(); ++i) {
    out[2 * i] = uint8_t(f.word[i] & 0xFF);
    out[2 * i + 1] = uint8_t(f.word[i] >> 8);
  }
  return n;
}

// ---------------------------------------------------------------------------------------------------
// the client: configuration and the DCU's side

bool Client::valid(const Config& c) {
  return in_(c.counts_per_rad, 1e-3f, 1e9f) && in_(c.velocity_rpm_per_rad_s, 1e-6f, 1e9f) &&
         in_(c.accel_rpm_s_per_rad_s2, 1e-6f, 1e9f) && c.timeout_ticks >= 1 && c.timeout_ticks <= 1000000 &&
         c.poll_ticks >= 1 && c.poll_ticks <= 1000000;
}

bool Client::init(const Config& c) {
  const bool ok = valid(c);
  *this = Client{};  // every piece of state afresh
  if (!ok) return false;
  c_ = c;
  ok_ = true;
  poll_age_ = c.poll_ticks;  // the first poll is due at once
  return true;
}

void Client::command(float target_rad, float velocity, float acceleration, bool halt) {
  if (!ok_) return;
  const float counts = target_rad * c_.counts_per_rad;
  const float rpm = velocity * c_.velocity_rpm_per_rad_s;
  const float rpm_s = acceleration * c_.accel_rpm_s_per_rad_s2;
  // every value finite, the target within int32 counts, the profile's limits positive and within uint32
  const bool ok = finite_(target_rad) && finite_(velocity) && finite_(acceleration) &&
                  in_(counts, -kMaxCounts, kMaxCounts) && velocity > 0 && in_(rpm, 0, kMaxProfile) &&
                  acceleration > 0 && in_(rpm_s, 0, kMaxProfile);
  if (!ok) return refuse();  // SAFETY(epos-values)
  invalid_ = false;
  have_cmd_ = true;
  want_ = round_(counts);
  const uint32_t v = uint32_t(rpm + 0.5f), a = uint32_t(rpm_s + 0.5f);
  v_rpm_ = v < 1 ? 1 : v;  // the slowest the units hold; 0 is no profile
  a_rpm_s_ = a < 1 ? 1 : a;
  halt_cmd_ = halt;
}

// a value not finite or out of range: the last valid command kept, and the drive stands
void Client::refuse() {
  ++n_.refused_commands;
  invalid_ = true;
}

bool Client::fault() const {
  if (!ok_) return true;
  const State s = state();
  return link_fault_ || sdo_fault_ || s == State::fault || s == State::fault_reaction_active;
}

bool Client::ready() const {
  return ok_ && !fault() && hm_ == Hm::none && mode_checked_ == kProfilePosition && state() == State::operation_enabled;
}

bool Client::target_reached() const {
  // the drive's bit 10 from a statusword read after the set-point's handshake, for the target the DCU
  // wants now, not halted
  return ready() && !halt_wanted() && sent_valid_ && sp_ == Sp::none && !halted() && sw_reads_ != reached_mark_ &&
         (sw_ & kSwTargetReached) && abs_(want_ - sent_) <= kDeadbandCounts;
}

float Client::angle() const { return ok_ ? float(pos_) / c_.counts_per_rad : 0.0f; }

void Client::reset_fault() {
  if (!ok_) return;
  link_fault_ = sdo_fault_ = false;
  mode_tries_ = 0;
  reset_ = true;
}

bool Client::home(const Homing& h) {
  if (!ok_) return false;
  const int8_t m = int8_t(h.method);
  const float v1 = h.switch_speed * c_.velocity_rpm_per_rad_s, v2 = h.zero_speed * c_.velocity_rpm_per_rad_s;
  const float a = h.acceleration * c_.accel_rpm_s_per_rad_s2, offset = h.home_offset * c_.counts_per_rad;
  // a method of ours, every value finite, the speeds and the acceleration positive and within uint32, the
  // offset within int32 counts, a time-out
  const bool ok = (m == int8_t(HomingMethod::home_switch_positive) || m == int8_t(HomingMethod::home_switch_negative) ||
                   m == int8_t(HomingMethod::actual_position)) &&
                  finite_(h.switch_speed) && h.switch_speed > 0 && in_(v1, 0, kMaxProfile) && finite_(h.zero_speed) &&
                  h.zero_speed > 0 && in_(v2, 0, kMaxProfile) && finite_(h.acceleration) && h.acceleration > 0 &&
                  in_(a, 0, kMaxProfile) && finite_(h.home_offset) && in_(offset, -kMaxCounts, kMaxCounts) &&
                  h.timeout_ticks >= 1;
  if (!ok) return ++n_.refused_commands, false;  // SAFETY(epos-homing-values)
  if (fault() || hm_ != Hm::none) return false;
  const auto units = [](float v) {
    const uint32_t u = uint32_t(v + 0.5f);
    return u < 1 ? 1u : u;  // the slowest the units hold
  };
  hm_method_ = m;
  hm_v1_ = units(v1), hm_v2_ = units(v2), hm_a_ = units(a);
  hm_offset_ = round_(offset);
  hm_timeout_ = h.timeout_ticks;
  hm_age_ = 0;
  hm_object_ = 0;
  hm_result_ = HomingState::homing;
  hs_ = HomingState::homing;
  hm_ = Hm::stand;
  return true;
}

// the homing's result decided: a failure is reported at once, success once back in profile position
// mode; the drive halted first if its homing may have started
void Client::end_homing(HomingState result) {
  hm_result_ = result;
  if (result != HomingState::homed) hs_ = result;
  hm_ = hm_ == Hm::start || hm_ == Hm::run ? Hm::stop : Hm::back;
}

void Client::cancel_homing() {
  if (hm_ == Hm::none || hm_ == Hm::stop || hm_ == Hm::back || hm_result_ != HomingState::homing) return;
  end_homing(HomingState::aborted);
}

// a fault: the homing is over at once (the fault's own handling halts the drive; the mode goes back to
// profile position mode after the reset)
void Client::abort_homing() {
  if (hm_ == Hm::none) return;
  hs_ = hm_result_ == HomingState::homing ? HomingState::aborted : hm_result_;
  hm_ = Hm::none;
}

// ---------------------------------------------------------------------------------------------------
// the decisions: one request at a time, chosen from what the client knows of the drive

void Client::next() {
  if (!ok_ || link_ != Link::idle) return;
  if (!have_sw_ || sw_stale_) return read(kStatusword, Job::read_status);
  if (pos_due_) return read(kPositionActual, Job::read_position);
  const State st = decode(sw_);

  // a fault of the drive: nothing moves until the DCU asks for the reset
  if (st == State::fault || st == State::fault_reaction_active) {
    sp_ = Sp::none;
    sent_valid_ = false;
    mode_sent_ = mode_checked_ = 0;
    abort_homing();  // SAFETY(epos-homing-fault)
    if (reset_ && st == State::fault) {
      // the reset is bit 7's rising edge: low first if it may be high
      if (!cw_known_ || (cw_ & kCwFaultReset)) return control(kCmdDisableVoltage, Why::reset_low);
      return control(kCmdFaultReset, Why::reset_edge);
    }
    return poll();
  }
  reset_ = false;

  // a fault of the link or a value the drive refused: stand until the reset, and only watch
  if (link_fault_ || sdo_fault_) {
    if (st == State::operation_enabled && !halted()) return control(kCmdEnableOperation | kCwHalt, Why::stand);  // SAFETY(epos-fault-halt)
    return poll();
  }

  // the mode (profile position mode; homing mode while homing), checked in the modes display
  if (!mode_ok()) {
    if (mode_sent_ != mode_wanted()) return write(kModes, uint32_t(uint8_t(mode_wanted())), Job::write_mode);
    return read(kModesDisplay, Job::read_mode);
  }

  // the state machine, one command from the state that allows it; a command the drive did not follow
  // is given again after poll_ticks
  if (st != State::operation_enabled) {
    sp_ = Sp::none;
    sent_valid_ = false;
    if (hm_ == Hm::run) end_homing(HomingState::aborted);  // the drive's homing stopped with its enable
    if (hold_) return poll();
    switch (st) {
      case State::switch_on_disabled: return control(kCmdShutdown, Why::machine);
      case State::ready_to_switch_on: return control(kCmdSwitchOn, Why::machine);
      // enabled halted: no motion before the first set-point of this client
      case State::switched_on: return control(kCmdEnableOperation | kCwHalt, Why::machine);
      default: return poll();  // not ready to switch on, quick stop active: the drive moves on by itself
    }
  }

  // a homing under way: its own requests, and no target
  if (hm_ != Hm::none) return homing();  // SAFETY(epos-homing-no-target)
  // operation enabled: stand
  if (halt_wanted()) return stand();  // SAFETY(epos-halt)
  if (c_.require_homing && hs_ != HomingState::homed) return stand();  // SAFETY(epos-homing-required)
  // ... or move: the profile first, then the set-point's handshake
  if (sp_ == Sp::none) {
    if (!profile_known_ || v_sent_ != v_rpm_) return write(kProfileVelocity, v_rpm_, Job::write_velocity);
    if (a_sent_ != a_rpm_s_) return write(kProfileAcceleration, a_rpm_s_, Job::write_acceleration);
    if (d_sent_ != a_rpm_s_) return write(kProfileDeceleration, a_rpm_s_, Job::write_deceleration);
    if (q_sent_ != a_rpm_s_) return write(kQuickStopDeceleration, a_rpm_s_, Job::write_quick_stop);
    if (!sent_valid_ || halted() || abs_(want_ - sent_) > kDeadbandCounts) {
      return write(kTargetPosition, uint32_t(want_), Job::write_target);
    }
    return poll();
  }
  if (sp_ == Sp::target) {
    // the set-point is bit 4's rising edge: low first if it may be high
    if (!cw_known_ || (cw_ & kCwNewSetpoint)) return control(kCmdEnableOperation, Why::setpoint_clear);
    return control(kCmdSetpoint, Why::setpoint);
  }
  // Sp::ack: the drive's acknowledgement in a statusword read after the set-point, then bit 4 low
  if (sw_reads_ != sp_mark_ && (sw_ & kSwSetpointAck)) return control(kCmdEnableOperation, Why::setpoint_done);
  if (sp_age_ > c_.timeout_ticks) {
    ++n_.setpoint_timeouts;
    sp_ = Sp::none;  // bit 4 low, then the whole handshake again
    return control(kCmdEnableOperation, Why::setpoint_clear);
  }
  return read(kStatusword, Job::read_status);
}

// the homing's next step, the drive operation enabled in the mode the step wants (next() sees to both)
void Client::homing() {
  switch (hm_) {
    case Hm::none: return;
    case Hm::stand:
      // from a standstill: no set-point under way, halted, and a statusword since that shows it standing
      if (sp_ != Sp::none || !halted() || (cw_ & kCwNewSetpoint)) return stand();  // SAFETY(epos-homing-standstill)
      if (!(sw_ & kSwTargetReached)) return poll();
      hm_ = Hm::objects;
      hm_object_ = 0;
      [[fallthrough]];
    case Hm::objects:
      switch (hm_object_) {
        case 0: return write(kHomingMethod, uint32_t(uint8_t(hm_method_)), Job::write_homing);
        case 1: return write(kHomingSpeeds, hm_v1_, Job::write_homing, kSubSwitchSearch);
        case 2: return write(kHomingSpeeds, hm_v2_, Job::write_homing, kSubZeroSearch);
        case 3: return write(kHomingAcceleration, hm_a_, Job::write_homing);
        case 4: return write(kHomeOffset, uint32_t(hm_offset_), Job::write_homing);
        default: break;
      }
      hm_ = Hm::mode;  // homing mode now wanted: next() writes and checks it first
      return next();
    case Hm::mode:
      hm_ = Hm::start;
      [[fallthrough]];
    case Hm::start:
      if (halt_wanted()) return poll();  // SAFETY(epos-homing-halt)
      // the start is bit 4's rising edge: low first if it may be high
      if (!cw_known_ || (cw_ & kCwHomingStart)) return control(kCmdEnableOperation, Why::homing_low);
      return control(kCmdHomingStart, Why::homing_start);
    case Hm::run:
      if (halt_wanted()) return end_homing(HomingState::aborted), homing();  // SAFETY(epos-homing-halt)
      // what the drive says in a statusword read since the start: an error, or attained and standing
      if (sw_reads_ != hm_mark_ && (sw_ & kSwHomingError)) return end_homing(HomingState::error), homing();  // SAFETY(epos-homing-error)
      if (sw_reads_ != hm_mark_ && (sw_ & kSwHomingAttained) && (sw_ & kSwTargetReached)) {
        return end_homing(HomingState::homed), homing();
      }
      return poll();
    case Hm::stop: return control(kCmdEnableOperation | kCwHalt, Why::homing_stop);
    case Hm::back:  // in profile position mode again, checked
      hm_ = Hm::none;
      hs_ = hm_result_;
      return next();
  }
}

// halted (the controlword's bit 8), whatever set-point was under way
void Client::stand() {
  if (sp_ == Sp::target) sp_ = Sp::none;  // the target written but not started: forget it
  if (sp_ == Sp::ack || !halted() || (cw_ & kCwNewSetpoint)) return control(kCmdEnableOperation | kCwHalt, Why::stand);
  poll();
}

void Client::poll() {
  if (poll_age_ < c_.poll_ticks) return;
  poll_age_ = 0;
  pos_due_ = true;  // the position right after the statusword
  read(kStatusword, Job::read_status);
}

void Client::read(uint16_t index, Job job) {
  req_ = read_object(index, 0);
  job_ = job;
  attempt_ = 0;
  send();
}

void Client::write(uint16_t index, uint32_t value, Job job, uint8_t subindex) {
  req_ = write_object(index, subindex, value);
  wrote_ = value;
  job_ = job;
  attempt_ = 0;
  send();
}

void Client::control(uint16_t cw, Why why) {
  why_ = why;
  if (why == Why::machine) machine_from_ = decode(sw_);
  write(kControlword, cw, Job::write_control);
}

// the answer taken: what it tells
void Client::done(uint32_t error, uint32_t value) {
  ++n_.answers;
  if (error != kErrNone) return refused(error);  // SAFETY(epos-refusal)
  switch (job_) {
    case Job::read_status:
      sw_ = uint16_t(value);
      have_sw_ = true;
      sw_stale_ = false;
      ++sw_reads_;
      if (hs_ == HomingState::homed && !(sw_ & kSwReferenced)) hs_ = HomingState::not_homed;  // SAFETY(epos-homing-referenced)
      if (machine_pending_) {
        machine_pending_ = false;
        if (decode(sw_) == machine_from_) {  // not followed (refused, or not yet): wait a poll period
          ++n_.unchanged;
          hold_ = true;
          poll_age_ = 0;
        }
      } else {
        hold_ = false;
      }
      break;
    case Job::read_position: pos_ = int32_t(value); pos_due_ = false; break;
    case Job::write_mode:
      // the drive's mode is this one now: not known to be any other until the display says so
      mode_sent_ = int8_t(value & 0xFF);
      mode_checked_ = 0;  // SAFETY(epos-mode-checked)
      break;
    case Job::read_mode:
      mode_checked_ = int8_t(value & 0xFF);
      if (mode_checked_ == mode_sent_) {
        mode_tries_ = 0;
      } else if (++mode_tries_ > kRetries) {  // the drive does not take the mode: a refused value
        latch_value_fault();
        mode_tries_ = 0;
      } else {
        mode_sent_ = 0;  // written again
      }
      break;
    case Job::write_homing:
      if (hm_ == Hm::objects) ++hm_object_;
      break;
    case Job::write_velocity: v_sent_ = value; profile_known_ = true; sent_valid_ = false; break;
    case Job::write_acceleration: a_sent_ = value; sent_valid_ = false; break;
    case Job::write_deceleration: d_sent_ = value; sent_valid_ = false; break;
    case Job::write_quick_stop: q_sent_ = value; break;
    case Job::write_target: sp_ = Sp::target; sp_counts_ = int32_t(value); break;
    case Job::write_control:
      cw_ = uint16_t(value);
      cw_known_ = true;
      switch (why_) {
        case Why::machine: machine_pending_ = true; sw_stale_ = true; break;
        case Why::stand: sp_ = Sp::none; sw_stale_ = true; break;
        case Why::setpoint:
          sp_ = Sp::ack;
          sp_age_ = 0;
          sp_mark_ = sw_reads_;
          break;
        case Why::setpoint_clear: break;
        case Why::setpoint_done:
          sent_ = sp_counts_;
          sent_valid_ = true;
          sp_ = Sp::none;
          reached_mark_ = sw_reads_;
          ++n_.setpoints;
          sw_stale_ = true;
          break;
        case Why::reset_low: break;
        case Why::reset_edge: reset_ = false; sw_stale_ = true; break;
        case Why::homing_low: break;
        case Why::homing_start:
          ++n_.homings;
          if (hm_ == Hm::start) hm_ = Hm::run, hm_mark_ = sw_reads_;  // (not if it ended meanwhile: stop follows)
          break;
        case Why::homing_stop:
          if (hm_ == Hm::stop) hm_ = Hm::back;
          sent_valid_ = false;  // the zero may have moved: any set-point is sent afresh
          sw_stale_ = true;
          break;
      }
      break;
  }
}

// the drive refused the access: nothing of it applies, and it is a fault until reset_fault()
void Client::refused(uint32_t error) {
  ++n_.sdo_errors;
  last_error_ = error;
  latch_value_fault();
}

// a value the drive did not take (refused, or a mode it did not enter): a fault until reset_fault()
void Client::latch_value_fault() {
  sdo_fault_ = true;
  abort_homing();  // SAFETY(epos-homing-fault)
}

// ---------------------------------------------------------------------------------------------------
// the link

void Client::push(uint8_t b) {
  if (uint8_t(tx_head_ - tx_tail_) >= kTxSize) return;  // cannot happen: at most an ack and one frame queued
  tx_[tx_head_++ & (kTxSize - 1)] = b;
}

size_t Client::transmit(uint8_t* out, size_t cap) {
  size_t n = 0;
  if (!out) return 0;
  while (n < cap && tx_tail_ != tx_head_) out[n++] = tx_[tx_tail_++ & (kTxSize - 1)];
  return n;
}

void Client::send() {
  ++n_.frames_sent;
  age_ = 0;
  push(req_.opcode());
  link_ = Link::ready_ack;
}

void Client::backoff(bool retry) {
  link_ = Link::backoff;
  retry_ = retry;
  heard_ = false;
  age_ = 0;
}

// a bad CRC, an 'F', a malformed answer: the request again once the line is quiet, up to kRetries times
void Client::fail() {
  if (attempt_ >= kRetries) return give_up();  // SAFETY(epos-retries)
  ++attempt_;
  ++n_.retries;
  backoff(true);
}

// kRetries retries failed: a link fault
void Client::give_up() {
  ++n_.failures;
  link_fault_ = true;
  invalidate();
  backoff(false);
}

// no answer in time: a link fault at once
void Client::lost() {
  ++n_.timeouts;
  link_fault_ = true;
  tx_tail_ = tx_head_;  // what is still queued belongs to the lost exchange
  invalidate();
  backoff(false);
}

// after a link fault nothing the client knew of the drive can be trusted (it may have been reset)
void Client::invalidate() {
  sw_stale_ = true;
  pos_due_ = false;
  cw_known_ = false;
  mode_sent_ = mode_checked_ = 0;
  profile_known_ = false;
  v_sent_ = a_sent_ = d_sent_ = q_sent_ = 0;
  sent_valid_ = false;
  sp_ = Sp::none;
  machine_pending_ = hold_ = false;
  abort_homing();  // SAFETY(epos-homing-fault)
}

void Client::receive(const uint8_t* bytes, size_t n) {
  if (!ok_ || !bytes) return;
  for (size_t i = 0; i < n; ++i) take(bytes[i]);
}

void Client::take(uint8_t b) {
  heard_ = true;
  switch (link_) {
    case Link::idle:
    case Link::backoff: ++n_.stray_bytes; return;
    case Link::ready_ack:
    case Link::end_ack:
      if (b != kAckOk) {
        ++(b == kAckFail ? n_.f_answers : n_.bad_answers);
        return fail();
      }
      age_ = 0;
      if (link_ == Link::end_ack) {
        link_ = Link::answer_op;
        return;
      }
      // ready: the rest of the frame
      push(uint8_t(req_.word[0] & 0xFF));
      for (size_t i = 1; i < req_.words(); ++i) {
        push(uint8_t(req_.word[i] & 0xFF));
        push(uint8_t(req_.word[i] >> 8));
      }
      link_ = Link::end_ack;
      return;
    case Link::answer_op:
      age_ = 0;
      if (b != kOpAnswer) {  // not an answer: refused as the EPOS refuses an unknown OpCode
        ++n_.bad_answers;
        push(kAckFail);
        return fail();
      }
      push(kAckOk);
      link_ = Link::answer_len;
      return;
    case Link::answer_len:
      age_ = 0;
      if (b + 1 > kMaxData) {  // its end cannot be told: wait for the line to fall quiet, then retry
        ++n_.bad_answers;
        return fail();
      }
      rx_len_ = uint8_t(b + 1);
      rx_[0] = uint16_t((kOpAnswer << 8) | b);
      rx_n_ = 0;
      link_ = Link::answer_body;
      return;
    case Link::answer_body: {
      age_ = 0;
      const int w = 1 + rx_n_ / 2;
      if (rx_n_ % 2 == 0) {
        rx_[w] = b;
      } else {
        rx_[w] = uint16_t(rx_[w] | (b << 8));
      }
      if (++rx_n_ < 2 * (rx_len_ + 1)) return;
      if (frame_crc(rx_, size_t(rx_len_) + 2) != rx_[rx_len_ + 1]) return crc_refused();  // SAFETY(epos-crc)
      push(kAckOk);
      return answer();
    }
  }
}

// an answer whose CRC does not match: 'F', and the request again
void Client::crc_refused() {
  ++n_.crc_errors;
  push(kAckFail);
  fail();
}

void Client::answer() {
  const uint32_t error = rx_[1] | (uint32_t(rx_[2]) << 16);
  const bool is_read = req_.opcode() == kOpRead;
  if (error == kErrNone && rx_len_ != (is_read ? 4 : 2)) return malformed();  // SAFETY(epos-answer-length)
  // a read: the value read; a write: the value written (taken by the drive)
  const uint32_t value = !is_read ? wrote_ : rx_len_ >= 4 ? rx_[3] | (uint32_t(rx_[4]) << 16) : 0u;
  link_ = Link::idle;
  done(error, value);
  next();  // the next request at once, behind the 'O'
}

// an answer not of this request's kind
void Client::malformed() {
  ++n_.bad_answers;
  fail();
}

void Client::tick() {
  if (!ok_) return;
  if (poll_age_ < 0xFFFFFFFFu) ++poll_age_;
  if (sp_ == Sp::ack && sp_age_ < 0xFFFFFFFFu) ++sp_age_;
  // the homing's time-out, whatever the client is busy with (a drive that never enables, a halt)
  if (hm_ != Hm::none && hm_result_ == HomingState::homing && ++hm_age_ >= hm_timeout_) end_homing(HomingState::timed_out);  // SAFETY(epos-homing-timeout)
  switch (link_) {
    case Link::idle: break;
    case Link::backoff:
      // a tick without a byte: the line is quiet, what was left of a broken exchange has passed
      if (!heard_) {
        link_ = Link::idle;
        if (retry_) {
          retry_ = false;
          send();
        }
      } else if (++age_ >= c_.timeout_ticks) {
        lost();  // a line that never falls quiet
      }
      break;
    default:
      if (++age_ >= c_.timeout_ticks) lost();  // SAFETY(epos-timeout)
      break;
  }
  heard_ = false;
  next();
}

}  // namespace dcu::epos
