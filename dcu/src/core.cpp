// The DCU core's step: see core.hpp. Instantiated for float (the target) and double (the reference).
#include "dcu/core.hpp"

namespace dcu {

namespace {

template <class S>
S abs_(S v) { return v < 0 ? -v : v; }
template <class S>
S clamp_(S v, S lo, S hi) { return v < lo ? lo : v > hi ? hi : v; }

}  // namespace

template <class S>
bool Core<S>::init(const Config<S>& c) {
  if (!(c.rate_hz > 0) || !(c.v_nominal > 0) || !(c.v_limit > 0) || !(c.kp >= 0) || !(c.contour_e1 > c.contour_e0))
    return false;
  for (int i = 0; i < kLinks; ++i)
    if (!(c.l_max[i] - c.l_min[i] > 2 * c.soft_margin) || !(c.adc_scale[i] > 0)) return false;
  if (c.adc_valid_min >= c.adc_valid_max || !(c.platform_max > c.platform_min)) return false;
  if (c.speed_window < 1 || c.speed_window >= kWindow) return false;
  c_ = c;
  // every piece of working state afresh: a core may be initialised again for a new run
  count_ = 0;
  prog_dt_ = 0;
  ready_ = true;
  status_ = 0;
  t_ = 0;
  for (int i = 0; i < kLinks; ++i) l_prev_[i] = speed_[i] = stall_for_[i] = 0;
  have_prev_ = false;
  last_counter_ = counter_age_ = 0;
  seen_counter_ = false;
  hist_n_ = hist_at_ = 0;
  held_for_ = 0;
  return true;
}

template <class S>
bool Core<S>::load_program(const S* knots, int count, S dt) {
  if (!ready_ || (status_ & kRunning)) return false;
  bool ok = knots != nullptr && count >= 2 && count <= kProgramCapacity && dt > 0;
  for (int k = 0; ok && k < count; ++k)
    for (int i = 0; i < kLinks; ++i) {
      const S l = knots[k * kLinks + i];
      if (!(l >= c_.l_min[i] + c_.soft_margin && l <= c_.l_max[i] - c_.soft_margin)) ok = false;
      // a sanity check on the program (commands are clamped to v_limit anyway): 1 % of slack for a
      // program planned right at the limit and rounded to this scalar
      if (k > 0 && abs_(l - knots[(k - 1) * kLinks + i]) > S(1.01) * c_.v_limit * dt) ok = false;
    }
  if (!ok) {
    status_ |= kFaultProgram;
    return false;
  }
  for (int k = 0; k < count; ++k)
    for (int i = 0; i < kLinks; ++i) prog_[k][i] = knots[k * kLinks + i];
  count_ = count;
  prog_dt_ = dt;
  status_ &= ~(kFaultProgram | kDone);
  t_ = 0;
  return true;
}

template <class S>
S Core<S>::reference(int i, S t, S* rate) const {
  const S end = prog_dt_ * S(count_ - 1);
  if (t <= 0) {
    *rate = 0;
    return prog_[0][i];
  }
  if (t >= end) {
    *rate = 0;
    return prog_[count_ - 1][i];
  }
  int k = static_cast<int>(t / prog_dt_);
  if (k > count_ - 2) k = count_ - 2;
  const S a = (t - S(k) * prog_dt_) / prog_dt_;
  *rate = (prog_[k + 1][i] - prog_[k][i]) / prog_dt_;
  return prog_[k][i] + a * (prog_[k + 1][i] - prog_[k][i]);
}

template <class S>
void Core<S>::trip(uint32_t bit, int link) {
  status_ |= bit | kFaultLatched;
  status_ &= ~kRunning;
  if (link >= 0) status_ |= 1u << (kFaultLinkShift + link);
}

template <class S>
Outputs<S> Core<S>::step(const Inputs<S>& in) {
  Outputs<S> out{};
  const S dt = S(1) / c_.rate_hz;
  if (!ready_) {
    out.status = kFaultLatched;
    out.platform_halt = true;
    return out;
  }
  if (in.clear_faults) status_ &= ~(kFaultLatched | kFaultSensor | kFaultStall | kFaultDriver | kFaultWatchdog |
                                    kFaultProgram | (0xFu << kFaultLinkShift));
  // the lengths, and the sensors' health
  S l[kLinks];
  for (int i = 0; i < kLinks; ++i) {
    l[i] = c_.adc_l0[i] + S(in.adc[i]) * c_.adc_scale[i];
    if (in.adc[i] < c_.adc_valid_min || in.adc[i] > c_.adc_valid_max) trip(kFaultSensor, i);
    else if (have_prev_ && abs_(l[i] - l_prev_[i]) > c_.jump_max) trip(kFaultSensor, i);
    if (in.diag_fault[i]) trip(kFaultDriver, i);
    out.length[i] = l[i];
  }
  // measured speed: the change over the window (the noise of one step would swamp a difference)
  for (int i = 0; i < kLinks; ++i) hist_[hist_at_][i] = l[i];
  const int w = hist_n_ < c_.speed_window ? hist_n_ : c_.speed_window;
  const int back = (hist_at_ - w + kWindow) % kWindow;
  for (int i = 0; i < kLinks; ++i) speed_[i] = w > 0 ? (l[i] - hist_[back][i]) / (S(w) * dt) : S(0);
  hist_at_ = (hist_at_ + 1) % kWindow;
  if (hist_n_ < kWindow - 1) ++hist_n_;
  // the command watchdog: the host must keep its counter moving
  if (!seen_counter_ || in.host_counter != last_counter_) {
    counter_age_ = 0;
    last_counter_ = in.host_counter;
    seen_counter_ = true;
  } else if (++counter_age_ >= c_.watchdog_steps && (status_ & kRunning)) {
    trip(kFaultWatchdog, -1);
  }
  if (in.start && count_ >= 2 && !(status_ & (kFaultLatched | kRunning))) {
    status_ |= kRunning;
    status_ &= ~kDone;
    t_ = 0;
  }
  out.platform_velocity = c_.platform_velocity;
  out.platform_acceleration = c_.platform_acceleration;
  out.platform_target = clamp_(in.platform_target, c_.platform_min, c_.platform_max);
  if (status_ & kFaultLatched) {
    // the safe state: every bridge braked at duty 0, the platform halted
    for (int i = 0; i < kLinks; ++i) l_prev_[i] = l[i], stall_for_[i] = 0;
    have_prev_ = true;
    out.platform_halt = true;
    out.status = status_;
    out.progress = t_;
    return out;
  }
  // contour control: the program clock slows as the worst lag grows
  S kappa = 1;
  if (status_ & kRunning) {
    S worst = 0;
    int laggard = 0;
    for (int i = 0; i < kLinks; ++i) {
      S rate;
      const S e = abs_(reference(i, t_, &rate) - l[i]);
      if (e > worst) worst = e, laggard = i;
    }
    if (c_.contour) kappa = clamp_((c_.contour_e1 - worst) / (c_.contour_e1 - c_.contour_e0), S(0), S(1));
    status_ = kappa < 1 ? status_ | kContourSlowed : status_ & ~kContourSlowed;
    t_ += kappa * dt;
    // a clock held this long means the laggard cannot follow: a stall
    held_for_ = kappa < S(0.05) ? held_for_ + dt : S(0);
    if (held_for_ >= c_.hold_time) trip(kFaultStall, laggard);
  }
  bool limited = false;
  bool all_in = true;
  for (int i = 0; i < kLinks; ++i) {
    S rate = 0;
    const S ref = count_ >= 2 ? reference(i, t_, &rate) : l[i];
    const S e = ref - l[i];
    if (abs_(e) > c_.done_tolerance) all_in = false;
    S v = (status_ & kRunning) || (status_ & kDone) ? kappa * rate + c_.kp * e : S(0);
    // the speed limit and the soft limits, whatever the program says
    if (v > c_.v_limit) v = c_.v_limit, limited = true;
    if (v < -c_.v_limit) v = -c_.v_limit, limited = true;
    if (v > 0 && l[i] >= c_.l_max[i] - c_.soft_margin) v = 0, limited = true;
    if (v < 0 && l[i] <= c_.l_min[i] + c_.soft_margin) v = 0, limited = true;
    const S duty = clamp_(abs_(v) / c_.v_nominal, S(0), S(1));
    out.duty[i] = duty;
    out.in_a[i] = v > 0 && duty > 0;
    out.in_b[i] = v < 0 && duty > 0;
    // stall: driven hard, hardly moving
    const bool driven = duty > c_.stall_duty;
    const bool slow = abs_(speed_[i]) < c_.stall_fraction * duty * c_.v_nominal;
    // a leaky count, so that the noise of a single reading does not reset it
    stall_for_[i] = driven && slow ? stall_for_[i] + dt : (driven ? (stall_for_[i] > dt ? stall_for_[i] - dt : S(0)) : S(0));
    if (stall_for_[i] >= c_.stall_time) trip(kFaultStall, i);
    l_prev_[i] = l[i];
  }
  have_prev_ = true;
  status_ = limited ? status_ | kLimitActive : status_ & ~kLimitActive;
  if ((status_ & kRunning) && t_ >= prog_dt_ * S(count_ - 1) && all_in) {
    status_ &= ~kRunning;
    status_ |= kDone;
  }
  if (status_ & kFaultLatched) {  // tripped during this step: safe outputs now
    for (int i = 0; i < kLinks; ++i) out.duty[i] = 0, out.in_a[i] = out.in_b[i] = false;
    out.platform_halt = true;
  }
  out.status = status_;
  out.progress = t_;
  return out;
}

template class Core<float>;
#ifndef DCU_FLOAT_ONLY  // the target's build: float alone, so no double arithmetic is linked in
template class Core<double>;
#endif

}  // namespace dcu
