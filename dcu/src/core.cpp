// The DCU core's step, commands and program ring: see core.hpp. Instantiated for float (the target) and
// double (the reference). Each safety rule is one line marked SAFETY(name): test/safety_mutations.sh
// deletes each in turn and checks that a test fails.
#include "dcu/core.hpp"

namespace dcu {

namespace {

template <class S>
S abs_(S v) { return v < 0 ? -v : v; }
// NaN goes to lo: a clamp whose result is always within [lo, hi]
template <class S>
S clamp_(S v, S lo, S hi) { return v >= lo ? (v <= hi ? v : hi) : lo; }
template <class S>
bool finite_(S v) { return v == v && v - v == 0; }
// finite and within [lo, hi]
template <class S>
bool in_(S v, S lo, S hi) { return finite_(v) && v >= lo && v <= hi; }

}  // namespace

const char* result_name(Result r) {
  switch (r) {
    case Result::ok: return "ok";
    case Result::state: return "state";
    case Result::value: return "value";
    case Result::range: return "range";
    case Result::fault: return "fault";
    case Result::program: return "program";
    case Result::start: return "start";
    case Result::gap: return "gap";
    case Result::limits: return "limits";
    case Result::speed: return "speed";
    case Result::full: return "full";
    case Result::op: return "op";
    case Result::stale: return "stale";
    case Result::late: return "late";
    case Result::busy: return "busy";
    case Result::unhomed: return "unhomed";
  }
  return "?";
}

const char* homing_name(Homing h) {
  switch (h) {
    case Homing::none: return "none";
    case Homing::not_homed: return "not homed";
    case Homing::homing: return "homing";
    case Homing::homed: return "homed";
    case Homing::error: return "error";
    case Homing::timed_out: return "timed out";
    case Homing::aborted: return "aborted";
  }
  return "?";
}

const char* seek_name(Seek s) {
  switch (s) {
    case Seek::none: return "none";
    case Seek::seeking: return "seeking";
    case Seek::reached: return "reached";
    case Seek::ended: return "ended";
  }
  return "?";
}

const char* op_name(Op o) {
  switch (o) {
    case Op::state: return "state";
    case Op::hold: return "hold";
    case Op::resume: return "resume";
    case Op::stop: return "stop";
    case Op::estop: return "estop";
    case Op::clear: return "clear";
    case Op::turntable: return "turntable";
    case Op::begin: return "begin";
    case Op::start: return "start";
    case Op::release: return "release";
    case Op::lease: return "lease";
    case Op::configure: return "configure";
    case Op::home: return "home";
    case Op::seek: return "seek";
  }
  return "?";
}

template <class S>
bool Core<S>::valid(const Config<S>& c) {
  // every value finite and within a range a real unit can have
  bool ok = in_(c.rate_hz, S(10), S(100000)) && in_(c.soft_margin, S(0), S(1)) && in_(c.v_nominal, S(1e-4), S(10)) &&
            in_(c.v_limit, S(1e-5), c.v_nominal) && in_(c.kp, S(0), S(1000)) && in_(c.contour_e0, S(0), S(1)) &&
            in_(c.contour_e1, c.contour_e0 + S(1e-6), S(1)) && in_(c.done_tolerance, S(1e-6), S(1)) &&
            in_(c.start_tolerance, S(1e-6), S(1)) && in_(c.ramp_time, S(2) / c.rate_hz, S(100)) &&
            in_(c.starve_time, S(2) / c.rate_hz, S(100)) && in_(c.jump_max, S(1e-6), S(10)) &&
            in_(c.stall_fraction, S(0), S(1)) && in_(c.stall_time, S(1) / c.rate_hz, S(10)) &&
            in_(c.hold_time, S(1) / c.rate_hz, S(10)) && in_(c.settle_time, S(1) / c.rate_hz, S(10)) &&
            in_(c.turntable_min, S(-100), S(100)) &&
            in_(c.turntable_max, c.turntable_min + S(1e-6), S(100)) && in_(c.turntable_velocity, S(1e-6), S(100)) &&
            in_(c.turntable_acceleration, S(1e-6), S(1000)) && in_(c.lease_ramp_time, S(2) / c.rate_hz, S(100)) &&
            in_(c.home_switch_speed, S(0), c.turntable_velocity) && in_(c.home_zero_speed, S(0), c.turntable_velocity);
  // a stall check that cannot trip is none: its duty below what the speed limit lets the duty reach
  ok = ok && in_(c.stall_duty, S(0), S(0.9) * c.v_limit / c.v_nominal);
  ok = ok && c.knot_ticks_min >= 1 && c.knot_ticks_min <= c.knot_ticks_max && c.knot_ticks_max <= 60000;
  ok = ok && c.telemetry_ticks >= 1 && c.watchdog_steps >= 1 && c.watchdog_steps <= 60000;  // (WELCOME's 16 bits)
  ok = ok && c.lease_ticks_max >= 1 && c.lease_ticks_max <= 60000;
  ok = ok && c.adc_valid_min < c.adc_valid_max && c.adc_valid_max <= 4095 && c.speed_window >= 1 && c.speed_window < kWindow;
  ok = ok && c.slope_window >= 2 && c.slope_window < kWindow && in_(c.v_loaded, S(1e-5), c.v_nominal);
  for (int i = 0; ok && i < kLinks; ++i) {
    ok = in_(c.l_min[i], S(0), S(100)) && in_(c.l_max[i], c.l_min[i] + 2 * c.soft_margin + S(1e-6), S(100)) &&
         in_(c.adc_scale[i], S(1e-9), S(1)) && in_(c.adc_l0[i], S(-100), S(100));
  }
  return ok;
}

template <class S>
bool Core<S>::init(const Config<S>& c) {
  if (!valid(c)) return false;  // SAFETY(config)
  c_ = c;
  dt_ = S(1) / c.rate_hz;
  const int32_t n = c.slope_window;
  slope_n_ = n;
  slope_sj_ = n * (n - 1) / 2;                             // the sum of the ages 0 .. n-1
  const S d = S(n) * S(n) * (S(n) * S(n) - 1) / S(12);     // n * sum(age^2) - (sum age)^2
  for (int i = 0; i < kLinks; ++i) {
    lo_[i] = c.l_min[i] + c.soft_margin, hi_[i] = c.l_max[i] - c.soft_margin;
    speed_k_[i] = c.adc_scale[i] * c.rate_hz / d;
  }
  inv_v_nominal_ = S(1) / c.v_nominal;
  stall_k_ = c.stall_fraction * c.v_loaded;
  ramp_ = dt_ / c.ramp_time;
  lease_ramp_ = dt_ / c.lease_ramp_time;
  inv_contour_ = S(1) / (c.contour_e1 - c.contour_e0);
  starve_units_ = c.starve_time * c.rate_hz * S(kClockUnit);
  // every piece of working state afresh: a core may be initialised again for a new run
  ready_ = true;
  status_ = 0;
  tick_ = 0;
  program_ = head_ = knot_ = within_ = 0;
  chunk_ = Chunk{};
  knot_units_ = kClockUnit;
  knot_ticks_ = 1;
  moves_ = 0;
  starting_ = settling_ = false;
  kappa_hold_ = kappa_ring_ = 1;
  kappa_ = 0;
  for (int i = 0; i < kLinks; ++i) {
    l_prev_[i] = speed_[i] = stall_for_[i] = ref_[i] = sum_[i] = 0;
    sum_mean_[i] = sum_x_[i] = sum_jx_[i] = 0;
  }
  hist_n_ = hist_at_ = 0;
  have_prev_ = false;
  held_for_ = settling_for_ = 0;
  last_counter_ = counter_age_ = 0;
  lease_left_ = 0;
  armed_ = releasing_ = false;
  turntable_set_ = turntable_fault_ = false;
  turntable_target_ = turntable_angle_ = 0;
  homing_ = false;
  home_seq_ = 0;
  home_method_ = 0, home_timeout_ = 0, home_offset_ = 0;
  homing_in_ = 0;
  seek_ = Seek::none;
  seek_link_ = 0, seek_inside_ = false, seek_duty_ = seek_slow_ = 0, seek_left_ = seek_age_ = 0;
  seek_wide_ = -1;
  sum_n_ = 0;
  sample_seq_ = 0;
  return true;
}

template <class S>
Result Core<S>::reconfigure(const Config<S>& c) {
  if (!ready_) return init(c) ? Result::ok : Result::value;
  if (program_ != 0 || chunk_.active || homing_now() || seeking()) return Result::state;  // SAFETY(reconfigure-idle)
  if (!valid(c)) return Result::value;  // SAFETY(reconfigure)
  const uint64_t tick = tick_;
  const uint32_t home_seq = home_seq_;  // (the count of HOMEs never goes back: the unit compares it)
  const uint8_t homing_in = homing_in_;
  const uint32_t faults = status_ & (kFaultBits | (0xFu << kFaultLinkShift)), seq = sample_seq_;
  const uint16_t moves = moves_;
  init(c);
  tick_ = tick, sample_seq_ = seq, moves_ = moves, home_seq_ = home_seq;
  homing_in_ = homing_in;  // (the controller's homing is what it was: its code in the status at once)
  status_ |= faults | (uint32_t(homing_in) << kHomingShift);
  return Result::ok;
}

template <class S>
void Core<S>::discard() {
  chunk_.active = false;
  program_ = head_ = knot_ = within_ = 0;
  epoch_ = 0;
  settling_ = starting_ = false;
  lease_left_ = 0;
  status_ &= ~(kRunning | kHolding | kStopping | kStarved | kContourSlowed | kLeased);
}

template <class S>
void Core<S>::trip(uint32_t bit, int link) {
  status_ |= bit | kFaultLatched;
  if (link >= 0) status_ |= 1u << (kFaultLinkShift + link);
  status_ &= ~kDone;
  discard();
}

// The parts of command() and of step() (the members declared after discard() in core.hpp): each is
// called from that member alone, in this file, and defined inline so that the compiler inlines it there
// (the firmware's control interrupt has a budget of instructions: no calls, nothing passed by value but
// scalars; the image holds no copy of them).
// command()'s START, HOME and SEEK (running, fault: the status's bits when the command came)
template <class S>
inline Result Core<S>::command_start(const Command<S>& c, bool running, bool fault) {
  if (fault || turntable_fault_) return Result::fault;
  if (running || homing_now() || seeking()) return Result::state;  // SAFETY(start-homing)
  if (program_ == 0 || c.program != program_) return Result::program;
  if (head_ - knot_ < 2 || !have_prev_) return Result::start;
  for (int i = 0; i < kLinks; ++i)
    if (!(abs_(knot(knot_, i) - l_prev_[i]) <= c_.start_tolerance)) return Result::start;  // SAFETY(start-tolerance)
  status_ = (status_ | kRunning) & ~(kDone | kHolding | kStopping | kStarved);
  starting_ = true;  // the clock starts at the next tick
  seek_wide_ = -1;   // SAFETY(seek-band): every rod inside its soft limits now, the band the configured one
  kappa_hold_ = kappa_ring_ = 1;
  held_for_ = 0;
  return Result::ok;
}

template <class S>
inline Result Core<S>::command_home(const Command<S>& c, bool running, bool fault) {
  // the turntable's controller homes: knot_ticks the method, program the time-out [ticks], value the
  // angle the home position is given
  if (fault || turntable_fault_) return Result::fault;  // SAFETY(home-fault)
  if (homing_in_ == uint8_t(Homing::none) || running || homing_now() || seeking()) return Result::state;  // SAFETY(home-idle)
  const uint16_t m = c.knot_ticks;
  const bool on_switch = m == kHomeSwitchPositive || m == kHomeSwitchNegative;
  if (!on_switch && m != kHomeCurrent) return Result::value;
  if (on_switch && !(c_.home_switch_speed > 0 && c_.home_zero_speed > 0)) return Result::value;
  if (c.program == 0 || !finite_(c.value)) return Result::value;
  if (!(c.value >= c_.turntable_min && c.value <= c_.turntable_max)) return Result::range;  // SAFETY(home-range)
  homing_ = true;
  ++home_seq_;
  home_method_ = m, home_timeout_ = c.program, home_offset_ = c.value;
  turntable_set_ = false;  // after it, the turntable stands until a TURNTABLE
  status_ = (status_ & ~kHomingMask) | (uint32_t(Homing::homing) << kHomingShift);  // (in the ACK already)
  return Result::ok;
}

template <class S>
inline Result Core<S>::command_seek(const Command<S>& c, bool running, bool fault) {
  // one rod driven at a low duty, past its soft limits, until it stands against its end (the rod's
  // end found by where it stalls), or (kSeekInside) until it is back inside its soft limits
  if (fault) return Result::fault;
  if (running || homing_now() || seeking() || !have_prev_) return Result::state;  // SAFETY(seek-idle)
  const int link = c.knot_ticks & 0xFF, mode = c.knot_ticks >> 8;
  if (link < 1 || link > kLinks || mode > 1 || c.program == 0 || !finite_(c.value) || c.value == 0) return Result::value;
  // back inside: only towards the range's middle
  const int i = link - 1;
  if (mode == 1 && (c.value > 0) != (l_prev_[i] < (lo_[i] + hi_[i]) / 2)) return Result::value;  // SAFETY(seek-inward)
  if (abs_(c.value) > S(kSeekDutyMax) || c.program > kSeekTicksMax) return Result::range;  // SAFETY(seek-duty)
  // the program (a move done, holding its end) discarded: no rod is servoed, the others braked, and
  // none is driven back where a program had it once the search ends
  discard();
  status_ &= ~kDone;  // SAFETY(seek-discards)
  seek_ = Seek::seeking;
  seek_link_ = i, seek_inside_ = mode == 1, seek_duty_ = c.value;
  seek_left_ = c.program, seek_age_ = 0, seek_slow_ = 0;
  seek_wide_ = i;
  status_ = (status_ & ~kSeekMask) | (uint32_t(Seek::seeking) << kSeekShift);  // (in the ACK already)
  return Result::ok;
}

template <class S>
Result Core<S>::command(const Command<S>& c) {
  if (!ready_) return c.op == Op::state ? Result::ok : Result::state;  // (unconfigured: a look only)
  const bool running = status_ & kRunning, fault = status_ & kFaultLatched;
  switch (c.op) {
    case Op::state: return Result::ok;
    case Op::hold:
      if (!running || (status_ & kStopping)) return Result::state;
      status_ |= kHolding;
      return Result::ok;
    case Op::resume:
      if (!running || !(status_ & kHolding) || (status_ & kStopping)) return Result::state;
      status_ &= ~kHolding;
      return Result::ok;
    case Op::stop:
      if (running) status_ |= kStopping;
      else discard();
      homing_ = false;  // SAFETY(homing-stop): a homing under way is interrupted (the turntable halted)
      if (seeking()) seek_ = Seek::ended;  // SAFETY(seek-stop): and an end search (the rod braked)
      return Result::ok;
    case Op::estop:
      trip(kFaultEstop, -1);  // SAFETY(estop)
      return Result::ok;
    case Op::clear:
      if (running) return Result::state;
      status_ &= ~(kFaultBits | kDone | kLapsed | (0xFu << kFaultLinkShift));
      discard();
      turntable_set_ = false;  // nothing moves until commanded again
      return Result::ok;
    case Op::turntable:
      if (!finite_(c.value)) return Result::value;
      if (!(c.value >= c_.turntable_min && c.value <= c_.turntable_max)) return Result::range;  // SAFETY(turntable-range)
      if (fault || turntable_fault_) return Result::fault;
      if (homing_now()) return Result::state;  // SAFETY(turntable-homing)
      if (c_.home_required && homing_in_ != uint8_t(Homing::homed)) return Result::unhomed;  // SAFETY(turntable-unhomed)
      turntable_target_ = c.value;
      turntable_set_ = true;
      return Result::ok;
    case Op::begin:
      if (fault) return Result::fault;
      if (running) return Result::state;
      if (c.program == 0 || c.program == program_) return Result::program;
      if (c.knot_ticks < c_.knot_ticks_min || c.knot_ticks > c_.knot_ticks_max) return Result::range;
      discard();
      status_ &= ~kLapsed;
      program_ = c.program;
      knot_ticks_ = c.knot_ticks;
      knot_units_ = uint32_t(c.knot_ticks) * kClockUnit;
      status_ &= ~kDone;
      return Result::ok;
    case Op::release:
      // the host is done with the unit: the program discarded (the rods braked where they stand), and
      // the watchdog disarmed at the next step, its counter taken as the last, until the next session
      if (running) return Result::state;
      discard();
      status_ &= ~kDone;
      releasing_ = true;
      homing_ = false;  // SAFETY(homing-release): nothing moves once the host is done
      if (seeking()) seek_ = Seek::ended;  // SAFETY(seek-release)
      return Result::ok;
    case Op::lease:
      // the program runs only while its host renews this: knot_ticks more ticks from now
      if (fault) return Result::fault;
      if (program_ == 0 || c.program != program_) return Result::program;
      if (status_ & kLapsed) return Result::state;  // (lapsed: stopping, then discarded; not renewed)
      if (c.knot_ticks < 1 || c.knot_ticks > c_.lease_ticks_max) return Result::range;
      lease_left_ = c.knot_ticks;
      status_ |= kLeased;
      return Result::ok;
    case Op::start: return command_start(c, running, fault);
    case Op::configure: return Result::op;  // (a CONFIG message's, through reconfigure(); not a COMMAND)
    case Op::home: return command_home(c, running, fault);
    case Op::seek: return command_seek(c, running, fault);
  }
  return Result::op;
}

template <class S>
Result Core<S>::append_knots(uint32_t program, uint32_t first, const S* k, int count, bool end_of_move, uint8_t epoch,
                             bool splice) {
  bool done = false;
  Result r = take_knots(program, first, k, count, end_of_move, &done, epoch, splice);
  if (r == Result::ok && !done) r = feed_knots(kMaxChunk, &done);
  return r;
}

template <class S>
Result Core<S>::take_knots(uint32_t program, uint32_t first, const S* k, int count, bool end_of_move, bool* done,
                           uint8_t epoch, bool splice) {
  *done = false;
  chunk_.active = false;
  if (!ready_) return Result::state;
  if (program_ == 0 || program != program_) return Result::program;
  if (k == nullptr || count < 1 || count > kMaxChunk || first > 0x7FFFFFFFu) return Result::range;
  if (splice) {
    const uint8_t next = epoch_ == 255 ? 1 : uint8_t(epoch_ + 1);
    if (epoch == epoch_ && epoch != 0) {  // taken already (a retransmission)
      *done = true;
      return Result::ok;
    }
    if (epoch != next) return Result::stale;
    if (status_ & (kStopping | kLapsed)) return Result::state;  // (a stop discards the program)
    if (settling_ || (status_ & kDone)) return Result::state;  // (at its end: a new move, not a splice)
    if (first > head_) return Result::gap;
    if (first < knot_ + 2) return Result::late;  // (and again once the chunk is checked: feed_knots)
    if (first + uint32_t(count) - knot_ > kRing) return Result::full;
    chunk_ = Chunk{true, end_of_move, true, program, head_, uint32_t(count), 0, first, k};
    return Result::ok;
  }
  if (epoch != epoch_) return Result::stale;  // SAFETY(knot-epoch) (sent before a splice)
  if (first > head_) return Result::gap;
  const uint32_t skip = head_ - first;
  if (skip >= uint32_t(count)) {  // every one held already (a retransmission)
    *done = true;
    return Result::ok;
  }
  const uint32_t n = uint32_t(count) - skip;
  if (head_ - knot_ + n > kRing) return Result::full;
  chunk_ = Chunk{true, end_of_move, false, program, head_, n, 0, head_, k + skip * kLinks};
  return Result::ok;
}

template <class S>
Result Core<S>::feed_knots(int max, bool* done) {
  *done = false;
  // (a chunk whose program a fault or a stop discarded: the program is gone)
  if (!chunk_.active) return chunk_.program != 0 && chunk_.program != program_ ? Result::program : Result::state;
  // the program discarded or changed since the chunk began: nothing of it is taken
  if (program_ != chunk_.program || head_ != chunk_.head) {
    chunk_.active = false;
    return program_ != chunk_.program ? Result::program : Result::gap;
  }
  // the new knots: finite, within the soft limits, no segment faster than the rods may run (1 % of slack
  // for a program planned right at the limit and rounded to this scalar); written beyond the head, where
  // the clock does not read, and taken only when the whole chunk has passed. A splice's are checked
  // against the knot before its first, and written only once all have passed (they replace knots the
  // clock may yet read)
  const S step_max = S(1.01) * c_.v_limit * S(knot_ticks_) * dt_;
  const uint32_t end = chunk_.j + uint32_t(max) < chunk_.n ? chunk_.j + uint32_t(max) : chunk_.n;
  const uint32_t at = chunk_.at;
  for (uint32_t j = chunk_.j; j < end; ++j) {
    const S* kj = chunk_.src + j * kLinks;
    const bool has_prev = j > 0 || at > 0;
    const uint32_t slot = (at + j) & (kRing - 1);
    for (int i = 0; i < kLinks; ++i) {
      const S v = kj[i];
      Result bad = Result::ok;
      if (!finite_(v)) bad = Result::value;
      else if (!(v >= lo_[i] && v <= hi_[i])) bad = Result::limits;  // SAFETY(knot-limits)
      else if (has_prev && !(abs_(v - (j > 0 ? kj[i - kLinks] : knot(at - 1, i))) <= step_max)) bad = Result::speed;  // SAFETY(knot-speed)
      if (bad != Result::ok) {
        chunk_.active = false;
        return bad;
      }
      if (!chunk_.splice) knots_[slot][i] = v;
    }
    if (!chunk_.splice) end_[slot] = chunk_.end && j == chunk_.n - 1;  // (beyond the head: the clock reads it once taken)
  }
  chunk_.j = end;
  if (chunk_.j < chunk_.n) return Result::ok;
  chunk_.active = false;
  if (chunk_.splice) {
    // the clock may have come on while the chunk was checked: still short of the knot before the
    // splice's first, and the move not ending, or nothing is taken
    if (at < knot_ + 2) return Result::late;  // SAFETY(splice-late)
    if ((status_ & (kStopping | kLapsed | kDone)) || settling_) return Result::state;
    for (uint32_t j = 0; j < chunk_.n; ++j) {
      const uint32_t slot = (at + j) & (kRing - 1);
      for (int i = 0; i < kLinks; ++i) knots_[slot][i] = chunk_.src[j * kLinks + i];
      end_[slot] = chunk_.end && j == chunk_.n - 1;
    }
    head_ = at + chunk_.n;
    epoch_ = epoch_ == 255 ? 1 : uint8_t(epoch_ + 1);
  } else {
    head_ += chunk_.n;
  }
  *done = true;
  return Result::ok;
}

template <class S>
void Core<S>::references(S ref[kLinks], S rate[kLinks]) const {
  const bool next = knot_ + 1 < head_;
  const S a = S(within_) / S(knot_units_);
  const S knot_dt = S(knot_ticks_) * dt_;
  for (int i = 0; i < kLinks; ++i) {
    const S l0 = knot(knot_, i), l1 = next ? knot(knot_ + 1, i) : l0;
    ref[i] = l0 + a * (l1 - l0);
    rate[i] = (l1 - l0) / knot_dt;
  }
}

template <class S>
void Core<S>::measured_mean(S out[kLinks]) const {
  const uint32_t w = hist_n_ < uint32_t(c_.speed_window) ? hist_n_ : uint32_t(c_.speed_window);
  for (int i = 0; i < kLinks; ++i) out[i] = w > 0 ? c_.adc_l0[i] + S(sum_mean_[i]) / S(w) * c_.adc_scale[i] : l_prev_[i];
}

// step()'s phases, in the order of a tick: each called once a tick, from step() alone
template <class S>
inline void Core<S>::read_sensors(const Inputs<S>& in, Outputs<S>& out, S (&l)[kLinks]) {
  // the lengths, and the sensors' and bridges' health
  for (int i = 0; i < kLinks; ++i) {
    l[i] = c_.adc_l0[i] + S(in.adc[i]) * c_.adc_scale[i];
    // (the rod of an end search may read past the band, whose map is not yet known to be right, but not
    // near the ADC's ends, where an open or shorted wiper reads)
    const bool wide = i == seek_wide_;
    const uint16_t lo_band = wide ? uint16_t(c_.adc_valid_min / 4) : c_.adc_valid_min;
    const uint16_t hi_band = wide ? uint16_t(4095 - (4095 - c_.adc_valid_max) / 4) : c_.adc_valid_max;
    if (in.adc[i] < lo_band || in.adc[i] > hi_band) trip(kFaultSensor, i);  // SAFETY(sensor-band)
    if (have_prev_ && abs_(l[i] - l_prev_[i]) > c_.jump_max) trip(kFaultSensor, i);  // SAFETY(sensor-jump)
    if (in.diag_fault[i]) trip(kFaultDriver, i);  // SAFETY(diag)
    out.length[i] = l[i];
  }
}

template <class S>
inline void Core<S>::read_turntable(const Inputs<S>& in) {
  if (finite_(in.turntable_angle)) turntable_angle_ = in.turntable_angle;
  // the turntable's controller in fault while it is commanded or a program runs: the machine is not
  // where the host's plan puts it (TURNTABLE and START are refused while it lasts)
  turntable_fault_ = in.turntable_fault;
  status_ = turntable_fault_ ? status_ | kTurntableFault : status_ & ~kTurntableFault;
  if (turntable_fault_ && (turntable_set_ || homing_ || (status_ & kRunning))) trip(kFaultTurntable, -1);  // SAFETY(turntable-fault)
  // the homing: over once the controller took this HOME and no longer homes (or a fault stopped it)
  homing_in_ = in.turntable_homing < kHomingCodes ? in.turntable_homing : uint8_t(Homing::none);
  if (homing_ && in.turntable_home_taken == home_seq_ && homing_in_ != uint8_t(Homing::homing)) homing_ = false;
  if (status_ & kFaultLatched) homing_ = false;  // SAFETY(homing-fault)
  if ((status_ & kFaultLatched) && seeking()) seek_ = Seek::ended;  // SAFETY(seek-fault)
}

template <class S>
inline void Core<S>::push_readings(const Inputs<S>& in) {
  // the readings' window: the mean's sum and the slope's sums move by one reading, exactly (integers)
  const uint32_t at = hist_at_ & (kWindow - 1);
  const uint32_t back_mean = (hist_at_ - uint32_t(c_.speed_window)) & (kWindow - 1);
  const uint32_t back_slope = (hist_at_ - uint32_t(slope_n_)) & (kWindow - 1);
  const bool full_mean = hist_n_ >= uint32_t(c_.speed_window), full_slope = hist_n_ >= uint32_t(slope_n_);
  for (int i = 0; i < kLinks; ++i) {
    const int32_t x = in.adc[i];
    const int32_t old = full_slope ? int32_t(hist_[back_slope][i]) : 0;
    sum_mean_[i] += x - (full_mean ? int32_t(hist_[back_mean][i]) : 0);
    sum_jx_[i] += sum_x_[i] - slope_n_ * old;  // every reading a tick older, the oldest gone
    sum_x_[i] += x - old;
    hist_[at][i] = uint16_t(x);
  }
  hist_at_ = hist_at_ + 1;
  if (hist_n_ < kWindow) ++hist_n_;
  // the least-squares slope over the slope window (ages 0 .. n-1, newest first), in m/s
  const bool slope_ok = hist_n_ >= uint32_t(slope_n_);
  for (int i = 0; i < kLinks; ++i)
    speed_[i] = slope_ok ? S(slope_sj_ * sum_x_[i] - slope_n_ * sum_jx_[i]) * speed_k_[i] : S(0);
}

template <class S>
inline void Core<S>::watch_host(const Inputs<S>& in) {
  // the link watchdog: armed by the first frame, then the host must keep its counter moving
  if (releasing_) {
    releasing_ = armed_ = false;
    last_counter_ = in.host_counter;
    counter_age_ = 0;
  } else if (in.host_counter != last_counter_) {
    counter_age_ = 0;
    last_counter_ = in.host_counter;
    armed_ = true;
  } else if (armed_ && ++counter_age_ >= c_.watchdog_steps) {
    trip(kFaultWatchdog, -1);  // SAFETY(watchdog)
  }
}

template <class S>
inline S Core<S>::clock_rate(const S (&l)[kLinks], int& laggard) {
  // the lag behind the reference the clock stands at (the last tick's: the clock has not moved since)
  S worst = 0;
  for (int i = 0; i < kLinks; ++i) {
    const S e = abs_(ref_[i] - l[i]);
    if (e > worst) worst = e, laggard = i;
  }
  const S kc = c_.contour ? clamp_((c_.contour_e1 - worst) * inv_contour_, S(0), S(1)) : S(1);
  // a lease not renewed in time: a stop, faster than a hold's (the host that renewed it is gone)
  const bool lapse = (status_ & kLeased) && !(status_ & kLapsed) && lease_left_ > 0 && --lease_left_ == 0;
  if (lapse) status_ |= kLapsed | kStopping;  // SAFETY(lease)
  const S down = (status_ & kLapsed) ? lease_ramp_ : ramp_;
  kappa_hold_ = clamp_(kappa_hold_ + ((status_ & (kHolding | kStopping)) ? -down : ramp_), S(0), S(1));
  S kr = 1;
  if (!end_[(head_ - 1) & (kRing - 1)]) {
    const S ahead = S(uint64_t(head_ - 1 - knot_) * knot_units_ - within_);
    kr = clamp_(ahead / starve_units_, S(0), S(1));
  }
  kappa_ring_ = kr < kappa_ring_ + ramp_ ? kr : kappa_ring_ + ramp_;
  S kappa = kc < kappa_hold_ ? kc : kappa_hold_;
  kappa = kappa < kappa_ring_ ? kappa : kappa_ring_;
  status_ = kc < 1 ? status_ | kContourSlowed : status_ & ~kContourSlowed;
  status_ = kappa_ring_ < 1 ? status_ | kStarved : status_ & ~kStarved;
  // a clock held this long by the lag means the laggard cannot follow: a stall
  held_for_ = kc < S(0.05) ? held_for_ + dt_ : S(0);
  if (held_for_ >= c_.hold_time) trip(kFaultStall, laggard);  // SAFETY(stall-clock)
  return kappa;
}

template <class S>
inline void Core<S>::settle(const S (&l)[kLinks], int laggard) {
  // at a move's end: stand until every link is there; one that cannot get there is stalled
  bool there = true;
  for (int i = 0; i < kLinks; ++i) there = there && abs_(ref_[i] - l[i]) <= c_.done_tolerance;
  settling_for_ = there ? S(0) : settling_for_ + dt_;
  if (settling_for_ >= c_.settle_time) trip(kFaultStall, laggard);  // SAFETY(settle-time)
  if (there && settling_) {
    settling_ = false;
    ++moves_;
    if (knot_ + 1 >= head_) status_ = (status_ & ~(kRunning | kHolding | kStarved)) | kDone;
  }
}

template <class S>
inline void Core<S>::advance_clock(S kappa) {
  if ((status_ & kStopping) && kappa_hold_ <= 0) discard();
  if (status_ & kRunning) {
    // advance; the clock never passes the last knot held, and stops at a move's end
    within_ += uint32_t(kappa * S(kClockUnit) + S(0.5));
    if (within_ >= knot_units_) {
      if (knot_ + 1 < head_) {
        within_ -= knot_units_;
        ++knot_;
        if (end_[knot_ & (kRing - 1)]) within_ = 0, settling_ = true, settling_for_ = 0;
        if (knot_ + 1 >= head_) within_ = 0;
      } else {
        within_ = 0;
      }
    }
  }
}

template <class S>
inline S Core<S>::seek_speed(int i, S l) {
  // the end search's rod: at its duty, past the soft limits (its end is what it looks for); its end is
  // where it stalls, after its speed window has filled since the start
  S v = seek_duty_ * c_.v_nominal;
  if (v > c_.v_limit) v = c_.v_limit;  // SAFETY(seek-speed)
  if (v < -c_.v_limit) v = -c_.v_limit;  // SAFETY(seek-speed)
  ++seek_age_;
  const S d = abs_(v) * inv_v_nominal_, along = v > 0 ? speed_[i] : -speed_[i];
  const bool settled = seek_age_ > uint32_t(slope_n_) + uint32_t(c_.stall_time * c_.rate_hz);
  seek_slow_ = settled && along < stall_k_ * d ? seek_slow_ + dt_ : (seek_slow_ > dt_ ? seek_slow_ - dt_ : S(0));
  const bool inside = l >= lo_[i] + c_.done_tolerance && l <= hi_[i] - c_.done_tolerance;
  if (seek_inside_ ? inside : seek_slow_ >= c_.stall_time) seek_ = Seek::reached, v = 0;
  else if (--seek_left_ == 0) seek_ = Seek::ended, v = 0;  // SAFETY(seek-timeout)
  return v;
}

template <class S>
inline void Core<S>::drive(const S (&l)[kLinks], const S (&ref)[kLinks], const S (&rate)[kLinks], S kappa,
                                   bool start_tick, Outputs<S>& out) {
  const bool servo = !(status_ & kFaultLatched) && !start_tick && (status_ & (kRunning | kDone));
  const S ff = (status_ & kRunning) ? kappa : S(0);
  bool limited = false;
  for (int i = 0; i < kLinks; ++i) {
    const S e = ref[i] - l[i];
    out.feed[i] = servo ? ff * rate[i] : S(0);
    S v = servo ? ff * rate[i] + c_.kp * e : S(0);
    // the speed limit and the soft limits, whatever the program says
    if (v > c_.v_limit) v = c_.v_limit, limited = true;  // SAFETY(speed-limit)
    if (v < -c_.v_limit) v = -c_.v_limit, limited = true;  // SAFETY(speed-limit)
    const bool seek = seeking() && i == seek_link_ && !(status_ & kFaultLatched);
    if (seek) {
      v = seek_speed(i, l[i]);
    } else {
      if (v > 0 && l[i] >= hi_[i]) v = 0, limited = true;  // SAFETY(soft-limit-extend)
      if (v < 0 && l[i] <= lo_[i]) v = 0, limited = true;  // SAFETY(soft-limit-retract)
    }
    if (!(v == v)) v = 0;
    const S duty = clamp_(abs_(v) * inv_v_nominal_, S(0), S(1));
    out.duty[i] = duty;
    out.in_a[i] = v > 0 && duty > 0;
    out.in_b[i] = v < 0 && duty > 0;
    // stall: driven hard, and slower along its direction than that duty gives under the rated load; a
    // leaky count, so that the noise of one reading does not reset it
    const bool driven = duty >= c_.stall_duty && duty > 0 && !seek;
    const S along = v > 0 ? speed_[i] : -speed_[i];
    const bool slow = along < stall_k_ * duty;
    stall_for_[i] = driven && slow ? stall_for_[i] + dt_ : (stall_for_[i] > dt_ ? stall_for_[i] - dt_ : S(0));
    if (stall_for_[i] >= c_.stall_time) trip(kFaultStall, i);  // SAFETY(stall)
    l_prev_[i] = l[i];
    ref_[i] = ref[i];
  }
  have_prev_ = true;
  status_ = limited ? status_ | kLimitActive : status_ & ~kLimitActive;
}

template <class S>
inline void Core<S>::turntable_outputs(Outputs<S>& out) {
  // the turntable: halted until commanded, and in the safe state
  out.turntable_velocity = c_.turntable_velocity;
  out.turntable_acceleration = c_.turntable_acceleration;
  // (a homing: not halted, or the controller would not home; it sends no target while homing)
  if (status_ & kFaultLatched) homing_ = false;  // SAFETY(homing-fault)
  out.turntable_halt = !(turntable_set_ || homing_) || (status_ & kFaultLatched);
  out.turntable_target = turntable_set_ ? turntable_target_ : clamp_(turntable_angle_, c_.turntable_min, c_.turntable_max);
  out.turntable_home = home_seq_;
  out.turntable_homing = homing_;
  out.home_method = home_method_, out.home_timeout_ticks = home_timeout_, out.home_offset = home_offset_;
  // the homing's and the end search's codes in the status word
  status_ = (status_ & ~kHomingMask) | (uint32_t(homing_ ? uint8_t(Homing::homing) : homing_in_) << kHomingShift);
  status_ = (status_ & ~kSeekMask) | (uint32_t(seek_) << kSeekShift);
  out.seek_link = seeking() ? seek_link_ + 1 : 0;  // (the link 1..4; 0: none)
}

template <class S>
inline void Core<S>::finish_outputs(const S (&ref)[kLinks], S& kappa, Outputs<S>& out) {
  if (status_ & kFaultLatched) {
    // the safe state: every bridge braked at duty 0, the turntable halted
    for (int i = 0; i < kLinks; ++i) out.duty[i] = 0, out.in_a[i] = out.in_b[i] = false;  // SAFETY(safe-state)
    kappa = 0;
  }
  kappa_ = kappa;
  ++tick_;
  out.status = status_;
  out.clock = clock();
  out.kappa = kappa;
  for (int i = 0; i < kLinks; ++i) out.reference[i] = ref[i];
}

template <class S>
inline void Core<S>::telemetry(const S (&l)[kLinks], const S (&ref)[kLinks], S kappa, bool start_tick,
                                       Outputs<S>& out) {
  // telemetry: the means over telemetry_ticks ticks; a program's start begins a fresh interval
  if (start_tick) {
    sum_n_ = 0;
    for (int i = 0; i < kLinks; ++i) sum_[i] = 0;
  } else {
    for (int i = 0; i < kLinks; ++i) sum_[i] += l[i];
    if (++sum_n_ >= c_.telemetry_ticks) {
      Sample<S>& s = out.sample;
      s.seq = ++sample_seq_;
      s.tick = tick_;
      s.status = status_;
      s.program = program_;
      s.clock = out.clock;
      s.kappa = kappa;
      for (int i = 0; i < kLinks; ++i) {
        s.measured[i] = sum_[i] / S(sum_n_);
        s.reference[i] = ref[i];
        s.duty[i] = out.in_a[i] ? out.duty[i] : out.in_b[i] ? -out.duty[i] : S(0);
        sum_[i] = 0;
      }
      s.turntable = turntable_angle_;
      s.turntable_target = out.turntable_target;
      s.ring = uint16_t(ring_fill());
      s.moves = moves_;
      out.sample_ready = true;
      sum_n_ = 0;
    }
  }
}

template <class S>
void Core<S>::step(const Inputs<S>& in, Outputs<S>& out) {
  out.sample_ready = false;
  if (!ready_) {
    out = Outputs<S>{};
    out.status = kFaultLatched;
    return;
  }
  // the sensors and the bridges, the turntable's controller, the readings' window, the host's watchdog
  S l[kLinks];
  read_sensors(in, out, l);
  read_turntable(in);
  push_readings(in);
  watch_host(in);
  const bool start_tick = starting_;
  starting_ = false;
  // the program clock: kappa from contour control, the hold ramp and the ring's fill
  S kappa = 0;
  if ((status_ & kRunning) && !(status_ & kFaultLatched) && !start_tick) {
    int laggard = 0;
    kappa = clock_rate(l, laggard);
    if (settling_) {
      kappa = 0;
      settle(l, laggard);
    }
    advance_clock(kappa);
  }
  // the program's lengths and rates at the clock
  S ref[kLinks], rate[kLinks];
  if (program_) references(ref, rate);
  else for (int i = 0; i < kLinks; ++i) ref[i] = l[i], rate[i] = 0;
  // the control law and the duties (the end search's rod at its own), the turntable, the outputs
  drive(l, ref, rate, kappa, start_tick, out);
  turntable_outputs(out);
  finish_outputs(ref, kappa, out);
  telemetry(l, ref, kappa, start_tick, out);
}

template class Core<float>;
#ifndef DCU_FLOAT_ONLY  // the target's build: float alone, so no double arithmetic is linked in
template class Core<double>;
#endif

}  // namespace dcu
