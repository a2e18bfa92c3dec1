// The DCU core under hostile values, for Core<float> (the target) and Core<double> (the reference).
// Built with AddressSanitizer and UndefinedBehaviorSanitizer (-fsanitize=address,undefined
// -fno-sanitize-recover=all), compiling dcu/src/core.cpp itself rather than linking tripod_dcu.
//
// Every configuration field (each scalar, each array element, the integers and the flag) is set in turn
// to NaN, +-inf, 0, its negation, +-1e30, the smallest denormal and 1e-30 (the integers to 0, 1, max,
// max - 1 and the values just past their bounds); every command field and every knot is hostile too.
// Either init(), the command or append_knots() refuses the value, or every output of every step stays
// finite and within its limits (the same checks as dcu_test's NothingOutsideTheLimitsWhateverTheInputs
// and more: see Checker::step). Any sanitizer report aborts the run.
#include "dcu/core.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace dcu;

namespace {

// ---------------------------------------------------------------------------------------------------
// counts over a test, printed and recorded as properties

struct Stats {
  uint64_t steps = 0, running_steps = 0, fault_steps = 0, samples = 0;
  uint64_t configs_refused = 0, configs_accepted = 0;
  uint64_t commands_ok = 0, commands_refused = 0, appends_ok = 0, appends_refused = 0;
  uint64_t begins = 0, starts = 0, dones = 0, trips = 0;
  uint32_t status_seen = 0;
};

void report(const char* what, const Stats& s) {
  std::printf(
      "[ hostile  ] %s: configurations refused %llu, accepted %llu; steps %llu (running %llu, in the safe "
      "state %llu); commands ok %llu, refused %llu; knot chunks ok %llu, refused %llu; programs begun %llu, "
      "started %llu, completed %llu; trips %llu; samples %llu; status bits seen 0x%x\n",
      what, (unsigned long long)s.configs_refused, (unsigned long long)s.configs_accepted,
      (unsigned long long)s.steps, (unsigned long long)s.running_steps, (unsigned long long)s.fault_steps,
      (unsigned long long)s.commands_ok, (unsigned long long)s.commands_refused, (unsigned long long)s.appends_ok,
      (unsigned long long)s.appends_refused, (unsigned long long)s.begins, (unsigned long long)s.starts,
      (unsigned long long)s.dones, (unsigned long long)s.trips, (unsigned long long)s.samples, s.status_seen);
  std::fflush(stdout);
  auto rec = [](const char* k, uint64_t v) { ::testing::Test::RecordProperty(k, std::to_string(v)); };
  rec("configurations_refused", s.configs_refused);
  rec("configurations_accepted", s.configs_accepted);
  rec("steps", s.steps);
  rec("running_steps", s.running_steps);
  rec("safe_state_steps", s.fault_steps);
  rec("commands_refused", s.commands_refused);
  rec("knot_chunks_refused", s.appends_refused);
  rec("programs_completed", s.dones);
}

template <class S>
const char* type_name() {
  return sizeof(S) == sizeof(float) ? "float" : "double";
}

// ---------------------------------------------------------------------------------------------------
// the configuration: the valid one of dcu_test, its fields by name, the hostile values

template <class S>
Config<S> valid_config() {
  Config<S> c;
  const S mins[4] = {S(1.160), S(1.140), S(1.140), S(0.843)}, maxs[4] = {S(1.770), S(1.750), S(1.750), S(1.300)};
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = mins[i], c.l_max[i] = maxs[i];
    c.adc_scale[i] = (maxs[i] - mins[i]) / S(3995);
    c.adc_l0[i] = mins[i] - 50 * c.adc_scale[i];
  }
  c.v_limit = S(0.05);
  return c;
}

template <class S>
struct ScalarField {
  std::string name;
  std::function<S&(Config<S>&)> at;
};

template <class S>
std::vector<ScalarField<S>> scalar_fields() {
  std::vector<ScalarField<S>> f;
#define DCU_FIELD(m) f.push_back({#m, [](Config<S>& c) -> S& { return c.m; }})
  DCU_FIELD(rate_hz);
  DCU_FIELD(soft_margin);
  DCU_FIELD(v_nominal);
  DCU_FIELD(v_limit);
  DCU_FIELD(kp);
  DCU_FIELD(contour_e0);
  DCU_FIELD(contour_e1);
  DCU_FIELD(done_tolerance);
  DCU_FIELD(start_tolerance);
  DCU_FIELD(ramp_time);
  DCU_FIELD(starve_time);
  DCU_FIELD(jump_max);
  DCU_FIELD(stall_duty);
  DCU_FIELD(stall_fraction);
  DCU_FIELD(stall_time);
  DCU_FIELD(hold_time);
  DCU_FIELD(settle_time);
  DCU_FIELD(v_loaded);
  DCU_FIELD(turntable_min);
  DCU_FIELD(turntable_max);
  DCU_FIELD(turntable_velocity);
  DCU_FIELD(turntable_acceleration);
#undef DCU_FIELD
  for (int i = 0; i < kLinks; ++i) {
    const std::string k = "[" + std::to_string(i) + "]";
    f.push_back({"l_min" + k, [i](Config<S>& c) -> S& { return c.l_min[i]; }});
    f.push_back({"l_max" + k, [i](Config<S>& c) -> S& { return c.l_max[i]; }});
    f.push_back({"adc_l0" + k, [i](Config<S>& c) -> S& { return c.adc_l0[i]; }});
    f.push_back({"adc_scale" + k, [i](Config<S>& c) -> S& { return c.adc_scale[i]; }});
  }
  return f;
}

// an integer field: its values, and which of them init() must refuse (the bounds its meaning implies)
template <class S>
struct IntField {
  std::string name;
  std::function<void(Config<S>&, int64_t)> set;
  std::function<int64_t(const Config<S>&)> get;
  std::vector<int64_t> values;
  std::function<bool(int64_t)> must_refuse;
};

template <class S>
std::vector<IntField<S>> int_fields() {
  const Config<S> v = valid_config<S>();
  std::vector<IntField<S>> f;
  const int64_t u16 = 0xFFFF, u32 = 0xFFFFFFFFll;
  f.push_back({"knot_ticks_min", [](Config<S>& c, int64_t x) { c.knot_ticks_min = uint16_t(x); },
               [](const Config<S>& c) { return int64_t(c.knot_ticks_min); },
               {0, 1, 2, u16, u16 - 1, v.knot_ticks_max, v.knot_ticks_max + 1, 60000, 60001},
               [=](int64_t x) { return x < 1 || x > v.knot_ticks_max; }});
  f.push_back({"knot_ticks_max", [](Config<S>& c, int64_t x) { c.knot_ticks_max = uint16_t(x); },
               [](const Config<S>& c) { return int64_t(c.knot_ticks_max); },
               {0, 1, 2, u16, u16 - 1, 59999, 60000, 60001},
               [=](int64_t x) { return x < v.knot_ticks_min; }});
  f.push_back({"telemetry_ticks", [](Config<S>& c, int64_t x) { c.telemetry_ticks = uint16_t(x); },
               [](const Config<S>& c) { return int64_t(c.telemetry_ticks); }, {0, 1, 2, u16, u16 - 1},
               [](int64_t x) { return x < 1; }});
  f.push_back({"adc_valid_min", [](Config<S>& c, int64_t x) { c.adc_valid_min = uint16_t(x); },
               [](const Config<S>& c) { return int64_t(c.adc_valid_min); },
               {0, 1, u16, u16 - 1, 4094, 4095, 4096, v.adc_valid_max - 1, v.adc_valid_max, v.adc_valid_max + 1},
               [=](int64_t x) { return x >= v.adc_valid_max; }});
  f.push_back({"adc_valid_max", [](Config<S>& c, int64_t x) { c.adc_valid_max = uint16_t(x); },
               [](const Config<S>& c) { return int64_t(c.adc_valid_max); },
               {0, 1, u16, u16 - 1, 4094, 4095, 4096, v.adc_valid_min, v.adc_valid_min + 1},
               [=](int64_t x) { return x > 4095 || x <= v.adc_valid_min; }});
  f.push_back({"speed_window", [](Config<S>& c, int64_t x) { c.speed_window = int(x); },
               [](const Config<S>& c) { return int64_t(c.speed_window); },
               {0, 1, 2, -1, -50, INT_MAX, INT_MAX - 1, INT_MIN, kWindow - 1, kWindow, kWindow + 1},
               [](int64_t x) { return x < 1 || x >= kWindow; }});
  f.push_back({"slope_window", [](Config<S>& c, int64_t x) { c.slope_window = int(x); },
               [](const Config<S>& c) { return int64_t(c.slope_window); },
               {0, 1, 2, 3, -1, -32, INT_MAX, INT_MIN, kWindow - 1, kWindow, kWindow + 1},
               [](int64_t x) { return x < 2 || x >= kWindow; }});
  f.push_back({"watchdog_steps", [](Config<S>& c, int64_t x) { c.watchdog_steps = uint32_t(x); },
               [](const Config<S>& c) { return int64_t(c.watchdog_steps); },
               {0, 1, 2, u32, u32 - 1, 59999, 60000, 60001, 100000, 0x80000000ll},
               [](int64_t x) { return x < 1 || x > 60000; }});  // (WELCOME carries it in 16 bits)
  return f;
}

template <class S>
std::vector<S> hostile_values(S original) {
  using L = std::numeric_limits<S>;
  return {L::quiet_NaN(), L::infinity(), -L::infinity(), S(0), -original, S(1e30), S(-1e30), L::denorm_min(), S(1e-30)};
}

// the ops the core knows (op_name() names them): 1 .. and whatever is added later
bool known_op(int op) { return std::strcmp(op_name(static_cast<Op>(op)), "?") != 0; }
const std::vector<int>& known_ops() {
  static const std::vector<int> ops = [] {
    std::vector<int> v;
    for (int op = 0; op < 256; ++op)
      if (known_op(op)) v.push_back(op);
    return v;
  }();
  return ops;
}
// some the core does not know
const std::vector<int>& unknown_ops() {
  static const std::vector<int> ops = [] {
    std::vector<int> v;
    for (int op : {0, 10, 11, 12, 77, 128, 254, 255})
      if (!known_op(op)) v.push_back(op);
    for (int op = 1; op < 256; ++op)
      if (!known_op(op)) {
        v.push_back(op);  // the first one past the known
        break;
      }
    return v;
  }();
  return ops;
}

template <class S>
bool same_bits(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

template <class S>
bool same_config(const Config<S>& a, const Config<S>& b) {
  Config<S> x = a, y = b;
  for (const auto& f : scalar_fields<S>())
    if (!same_bits(f.at(x), f.at(y))) return false;
  for (const auto& f : int_fields<S>())
    if (f.get(x) != f.get(y)) return false;
  return x.contour == y.contour;
}

template <class S>
std::string show(S v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", double(v));
  return b;
}

// ---------------------------------------------------------------------------------------------------
// the checks of one step's outputs

template <class S>
bool fin(S v) {
  return std::isfinite(v);
}

template <class S>
struct Checker {
  const Config<S>& c;
  // the program's knot spacing, from its accepted BEGIN (the clock's unit is knot_ticks * 65536)
  uint16_t knot_ticks = 1;
  bool prev_running = false, have_prev = false;
  uint32_t prev_program = 0;
  uint64_t prev_clock = 0;
  S prev_length[kLinks]{};

  // nullptr when every output is within its limits, else what is not
  std::string step(const Core<S>& core, const Inputs<S>& in, const Outputs<S>& out) {
    std::ostringstream e;
    const bool latched = out.status & kFaultLatched, running = out.status & kRunning;
    const S tol = S(1) + S(1e-6);
    for (int i = 0; i < kLinks; ++i) {
      const S d = out.duty[i], l = out.length[i];
      if (!fin(d) || !(d >= 0 && d <= 1)) e << "duty[" << i << "]=" << show(d) << " not finite in [0,1]; ";
      if (out.in_a[i] && out.in_b[i]) e << "in_a[" << i << "] and in_b[" << i << "] both set; ";
      if (!(d * c.v_nominal <= c.v_limit * tol))
        e << "duty[" << i << "]*v_nominal=" << show(d * c.v_nominal) << " above v_limit=" << show(c.v_limit) << "; ";
      if (!fin(l)) e << "length[" << i << "]=" << show(l) << " not finite; ";
      const S expect = c.adc_l0[i] + S(in.adc[i]) * c.adc_scale[i];
      if (!(std::abs(l - expect) <= S(1e-5) * (1 + std::abs(expect))))
        e << "length[" << i << "]=" << show(l) << " is not the reading " << show(expect) << "; ";
      if (!fin(out.reference[i])) e << "reference[" << i << "]=" << show(out.reference[i]) << " not finite; ";
      if (out.in_a[i] && d > 0 && !(l < c.l_max[i] - c.soft_margin))
        e << "link " << i << " extends at length " << show(l) << " past the soft limit "
          << show(c.l_max[i] - c.soft_margin) << " (duty " << show(d) << "); ";
      if (out.in_b[i] && d > 0 && !(l > c.l_min[i] + c.soft_margin))
        e << "link " << i << " retracts at length " << show(l) << " past the soft limit "
          << show(c.l_min[i] + c.soft_margin) << " (duty " << show(d) << "); ";
      // a reading off its band, a jump no rod can make, a bridge's fault: refused, by the safe state
      const uint32_t link = 1u << (kFaultLinkShift + i);
      if ((in.adc[i] < c.adc_valid_min || in.adc[i] > c.adc_valid_max) &&
          !(latched && (out.status & kFaultSensor) && (out.status & link)))
        e << "reading " << in.adc[i] << " of link " << i << " off the band [" << c.adc_valid_min << ", " << c.adc_valid_max
          << "] and no sensor fault; ";
      if (have_prev && std::abs(l - prev_length[i]) > c.jump_max && !(latched && (out.status & kFaultSensor) && (out.status & link)))
        e << "link " << i << " jumped from " << show(prev_length[i]) << " to " << show(l) << " and no sensor fault; ";
      if (in.diag_fault[i] && !(latched && (out.status & kFaultDriver) && (out.status & link)))
        e << "DIAG of link " << i << " and no driver fault; ";
      prev_length[i] = l;
      if (latched && (d != 0 || out.in_a[i] || out.in_b[i]))
        e << "safe state but link " << i << " duty " << show(d) << " in_a " << out.in_a[i] << " in_b " << out.in_b[i]
          << "; ";
    }
    have_prev = true;
    if (latched && !out.turntable_halt) e << "safe state but the turntable is not halted; ";
    if (latched && (running || core.program() != 0)) e << "safe state but the program is kept; ";
    if (!fin(out.turntable_target) || !(out.turntable_target >= c.turntable_min && out.turntable_target <= c.turntable_max))
      e << "turntable_target=" << show(out.turntable_target) << " outside [" << show(c.turntable_min) << ", "
        << show(c.turntable_max) << "]; ";
    if (!fin(out.turntable_velocity) || !fin(out.turntable_acceleration))
      e << "turntable velocity/acceleration not finite; ";
    if (!fin(out.kappa) || !(out.kappa >= 0 && out.kappa <= 1)) e << "kappa=" << show(out.kappa) << "; ";
    // the clock: never past the program's last knot held; non-decreasing while a program runs
    const uint32_t head = core.next_knot();
    if (core.program() != 0) {
      const uint64_t last = head ? uint64_t(head - 1) * knot_ticks * kClockUnit : 0;
      if (out.clock > last)
        e << "clock " << out.clock << " past the last knot held (" << head << " knots of " << knot_ticks
          << " ticks: " << last << "); ";
    } else if (out.clock != 0) {
      e << "clock " << out.clock << " without a program; ";
    }
    if (running && prev_running && core.program() == prev_program && out.clock < prev_clock)
      e << "clock went back from " << prev_clock << " to " << out.clock << "; ";
    if (core.ring_fill() > kRing) e << "ring fill " << core.ring_fill() << "; ";
    prev_running = running, prev_program = core.program(), prev_clock = out.clock;
    if (out.sample_ready) {
      const Sample<S>& s = out.sample;
      if (!fin(s.kappa) || !(s.kappa >= 0 && s.kappa <= 1)) e << "sample kappa=" << show(s.kappa) << "; ";
      if (!fin(s.turntable)) e << "sample turntable=" << show(s.turntable) << "; ";
      if (!fin(s.turntable_target) || !(s.turntable_target >= c.turntable_min && s.turntable_target <= c.turntable_max))
        e << "sample turntable_target=" << show(s.turntable_target) << "; ";
      for (int i = 0; i < kLinks; ++i) {
        if (!fin(s.measured[i])) e << "sample measured[" << i << "]=" << show(s.measured[i]) << "; ";
        if (!fin(s.reference[i])) e << "sample reference[" << i << "]=" << show(s.reference[i]) << "; ";
        if (!fin(s.duty[i]) || !(s.duty[i] >= -1 && s.duty[i] <= 1)) e << "sample duty[" << i << "]=" << show(s.duty[i]) << "; ";
      }
      if (s.ring > kRing) e << "sample ring " << s.ring << "; ";
    }
    return e.str();
  }
};

template <class S>
std::string describe(const Inputs<S>& in, const Outputs<S>& o) {
  std::ostringstream s;
  s << "inputs: adc";
  for (int i = 0; i < kLinks; ++i) s << " " << in.adc[i];
  s << " diag";
  for (int i = 0; i < kLinks; ++i) s << " " << in.diag_fault[i];
  s << " counter " << in.host_counter << " turntable " << show(in.turntable_angle) << "\noutputs: status 0x" << std::hex
    << o.status << std::dec << " clock " << o.clock << " kappa " << show(o.kappa) << "\n";
  for (int i = 0; i < kLinks; ++i)
    s << "  link " << i << ": duty " << show(o.duty[i]) << " a " << o.in_a[i] << " b " << o.in_b[i] << " length "
      << show(o.length[i]) << " reference " << show(o.reference[i]) << "\n";
  s << "  turntable target " << show(o.turntable_target) << " v " << show(o.turntable_velocity) << " a "
    << show(o.turntable_acceleration) << " halt " << o.turntable_halt;
  return s.str();
}

// ---------------------------------------------------------------------------------------------------
// the workload: a host (programs, knots, commands, hostile ones among them), a plant (rods moving by
// their duty, potentiometers, DIAG lines, the host's frame counter, the turntable) and the checks

template <class S>
class Workload {
 public:
  Workload(Core<S>& core, const Config<S>& c, uint64_t seed, Stats& st, std::string what)
      : core_(core), c_(c), rng_(seed), st_(st), what_(std::move(what)), check_{c_} {
    dt_ = 1.0 / double(c_.rate_hz);
    place_rods();
    tt_ = 0;
  }

  // the rods where the sensors read and the program may go, when there is such a place
  void place_rods() {
    for (int i = 0; i < kLinks; ++i) {
      // a start where the sensor reads and the program may go, when there is one
      const double a_lo = double(c_.adc_l0[i]) + c_.adc_valid_min * double(c_.adc_scale[i]);
      const double a_hi = double(c_.adc_l0[i]) + c_.adc_valid_max * double(c_.adc_scale[i]);
      const double s_lo = double(c_.l_min[i]) + double(c_.soft_margin), s_hi = double(c_.l_max[i]) - double(c_.soft_margin);
      const double lo = std::max(a_lo, s_lo), hi = std::min(a_hi, s_hi);
      l_[i] = lo < hi ? lo + (hi - lo) * uniform(0.2, 0.8) : 0.5 * (a_lo + a_hi);
      factor_[i] = 1;
    }
  }

  double storm = 0.15;          // the fraction of the time in stormy phases
  bool random_commands = true;  // hostile commands and appends among the host's own

  // n steps; false at the first failed check (reported)
  bool run(int64_t n) {
    for (int64_t k = 0; k < n; ++k)
      if (!tick()) return false;
    return true;
  }

  bool tick() {
    if (--phase_left_ <= 0) {
      // a storm: some of the hostilities at once, the others calm (so that programs still run)
      const bool stormy = uniform(0, 1) < storm;
      for (bool* b : {&st_adc_, &st_diag_, &st_counter_, &st_tt_, &st_cmd_, &st_knots_, &st_plant_})
        *b = stormy && chance(0.3);
      phase_left_ = int(uniform(200, 4000));
      for (int i = 0; i < kLinks; ++i) factor_[i] = st_plant_ && chance(0.5) ? pick<double>({0.0, 0.3, 0.7, 1.5}) : 1.0;
      feed_rate_ = chance(0.2) ? 0.002 : 0.3;
    }
    if (!scripted_) drive();
    if (random_commands && chance(st_cmd_ ? 0.05 : 0.0005)) hostile_command();
    if (random_commands && chance(st_knots_ ? 0.02 : 0.0002)) hostile_append();
    if (failed_) return false;
    in_ = inputs();
    out_ = core_.step(in_);
    ++st_.steps, ++steps_;
    st_.status_seen |= out_.status;
    if (out_.status & kRunning) ++st_.running_steps;
    if (out_.status & kFaultLatched) ++st_.fault_steps;
    if ((out_.status & kFaultLatched) && !(prev_status_ & kFaultLatched)) ++st_.trips;
    if ((out_.status & kDone) && !(prev_status_ & kDone)) ++st_.dones;
    if (out_.sample_ready) ++st_.samples;
    prev_status_ = out_.status;
    const std::string bad = check_.step(core_, in_, out_);
    if (!bad.empty()) return fail("step " + std::to_string(steps_) + ": " + bad + "\n" + describe(in_, out_));
    plant();
    return true;
  }

  // scripted setup for the command tests
  Result cmd(Op op, uint32_t program = 0, uint16_t knot_ticks = 0, S value = 0) {
    Command<S> x;
    x.op = op, x.program = program, x.knot_ticks = knot_ticks, x.value = value;
    return command(x);
  }
  Result begin(uint16_t ticks) { return cmd(Op::begin, program_ + 1 ? program_ + 1 : 1, ticks); }
  Result feed_knots(int n, bool end_of_move) {
    frac_ = S(0.9);
    return feed(n, end_of_move, false, false);
  }
  Result start() { return cmd(Op::start, program_); }
  uint32_t program() const { return program_; }
  const Outputs<S>& out() const { return out_; }
  bool failed() const { return failed_; }
  const S* committed() const { return committed_; }
  std::mt19937_64& rng() { return rng_; }
  // no host of its own, no hostility: for a scripted setup
  void set_scripted(bool on) {
    scripted_ = on, storm = 0, phase_left_ = INT_MAX, random_commands = !on;
    for (bool* b : {&st_adc_, &st_diag_, &st_counter_, &st_tt_, &st_cmd_, &st_knots_, &st_plant_}) *b = false;
    for (double& f : factor_) f = 1;
  }

  // a command, its result checked against what the protocol promises
  Result command(const Command<S>& x) {
    const uint32_t before = core_.status();
    const uint32_t prog_before = core_.program();
    const Result r = core_.command(x);
    (r == Result::ok ? st_.commands_ok : st_.commands_refused)++;
    const uint8_t op = uint8_t(x.op);
    std::ostringstream e;
    if (!known_op(op) && r != Result::op) e << "an unknown op " << int(op) << " gave " << result_name(r);
    if (x.op == Op::turntable && r == Result::ok &&
        !(fin(x.value) && x.value >= c_.turntable_min && x.value <= c_.turntable_max))
      e << "TURNTABLE " << show(x.value) << " accepted outside [" << show(c_.turntable_min) << ", "
        << show(c_.turntable_max) << "]";
    if (x.op == Op::turntable && !fin(x.value) && r != Result::value)
      e << "TURNTABLE " << show(x.value) << " gave " << result_name(r);
    if (x.op == Op::begin && r == Result::ok &&
        (x.program == 0 || x.program == prog_before || x.knot_ticks < c_.knot_ticks_min || x.knot_ticks > c_.knot_ticks_max ||
         (before & (kFaultLatched | kRunning))))
      e << "BEGIN program " << x.program << " knot_ticks " << x.knot_ticks << " accepted (status 0x" << std::hex << before
        << ")";
    if (x.op == Op::start && r == Result::ok && (x.program == 0 || x.program != prog_before || (before & kFaultLatched)))
      e << "START program " << x.program << " accepted";
    if (x.op == Op::estop && !(core_.status() & kFaultLatched)) e << "ESTOP did not latch the safe state";
    if (x.op == Op::start && r == Result::ok) {
      // the rods at the knot the clock is in
      const uint32_t at = core_.tail_knot();
      if (at >= knots_.size()) {
        e << "START with the clock at knot " << at << " of " << knots_.size();
      } else {
        for (int i = 0; i < kLinks; ++i)
          if (!(std::abs(knots_[at][i] - core_.measured()[i]) <= c_.start_tolerance))
            e << "START accepted with link " << i << " at " << show(core_.measured()[i]) << ", its knot at "
              << show(knots_[at][i]) << "; ";
      }
    }
    if (r != Result::ok && core_.status() != before && x.op != Op::estop)
      e << "refused " << op_name(x.op) << " (" << result_name(r) << ") changed the status";
    if (!e.str().empty()) {
      fail("step " + std::to_string(steps_) + ": " + e.str());
      return r;
    }
    if (r == Result::ok && x.op == Op::begin) {
      ++st_.begins;
      program_ = x.program;
      check_.knot_ticks = x.knot_ticks;
      ticks_ = x.knot_ticks;
      for (int i = 0; i < kLinks; ++i) committed_[i] = core_.measured()[i];
      have_committed_ = false;
      complete_ = false;
      knots_.clear();
      new_target();
    }
    if (r == Result::ok && x.op == Op::start) ++st_.starts;
    return r;
  }

  // append_knots, its result checked: refused whole (the ring unchanged) or taken
  Result append(uint32_t program, uint32_t first, const S* k, int count, bool end_of_move, int buffer_knots) {
    const uint32_t head = core_.next_knot(), fill = core_.ring_fill();
    const uint32_t cur = core_.program();
    const Result r = core_.append_knots(program, first, k, count, end_of_move);
    (r == Result::ok ? st_.appends_ok : st_.appends_refused)++;
    std::ostringstream e;
    const bool structural_bad = k == nullptr || count < 1 || count > kMaxChunk || cur == 0 || program != cur || first > head;
    if (structural_bad && r == Result::ok)
      e << "append_knots(program " << program << " (current " << cur << "), first " << first << " (next " << head
        << "), " << (k ? "knots" : "nullptr") << ", count " << count << ") accepted";
    if (!structural_bad && r == Result::ok) {
      // every new knot must be finite and inside the soft limits
      for (int j = int(head - first); j < count; ++j)
        for (int i = 0; i < kLinks; ++i) {
          const S v = k[j * kLinks + i];
          if (!fin(v) || !(v >= c_.l_min[i] + c_.soft_margin && v <= c_.l_max[i] - c_.soft_margin))
            e << "knot " << first + j << " link " << i << " = " << show(v) << " accepted; ";
        }
    }
    if (count > buffer_knots && r == Result::ok) e << "a count past the buffer accepted; ";
    if (r != Result::ok && (core_.next_knot() != head || core_.ring_fill() != fill))
      e << "refused (" << result_name(r) << ") but the ring changed";
    if (r == Result::ok && !structural_bad && first + uint32_t(count) > head &&
        core_.next_knot() != first + uint32_t(count))
      e << "accepted but the next knot is " << core_.next_knot() << ", not " << first + uint32_t(count);
    if (!e.str().empty()) fail("step " + std::to_string(steps_) + ": " + e.str());
    if (r == Result::ok && !structural_bad)
      for (int j = int(head - first); j < count; ++j) knots_.push_back({k[j * kLinks], k[j * kLinks + 1], k[j * kLinks + 2], k[j * kLinks + 3]});
    return r;
  }

 private:
  bool fail(const std::string& why) {
    if (!failed_) ADD_FAILURE() << "Core<" << type_name<S>() << "> " << what_ << ", " << why;
    failed_ = true;
    return false;
  }
  // a hostility's probability: in a storm of its kind, calm, or none in a scripted setup
  double p(bool storm_of_its_kind, double stormy, double calm) const { return scripted_ ? 0 : storm_of_its_kind ? stormy : calm; }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(rng_) < p; }
  int64_t integer(int64_t a, int64_t b) { return std::uniform_int_distribution<int64_t>(a, b)(rng_); }
  template <class T>
  T pick(std::initializer_list<T> v) {
    return *(v.begin() + integer(0, int64_t(v.size()) - 1));
  }

  S hostile_scalar(S near) {
    using L = std::numeric_limits<S>;
    switch (integer(0, 12)) {
      case 0: return L::quiet_NaN();
      case 1: return L::infinity();
      case 2: return -L::infinity();
      case 3: return S(1e30);
      case 4: return S(-1e30);
      case 5: return -near;
      case 6: return S(0);
      case 7: return L::denorm_min();
      case 8: return S(1e-30);
      case 9: return L::max();
      case 10: return L::lowest();
      case 11: return std::nextafter(near, L::infinity());
      default: return near * S(uniform(-3, 3));
    }
  }

  void new_target() {
    for (int i = 0; i < kLinks; ++i) {
      const S lo = c_.l_min[i] + c_.soft_margin, hi = c_.l_max[i] - c_.soft_margin;
      S t = committed_[i] + S(uniform(-0.03, 0.03));
      if (chance(0.1)) t = lo + S(uniform(0, 1)) * (hi - lo);
      if (chance(0.03)) t = chance(0.5) ? lo : hi;
      target_[i] = t < lo ? lo : t > hi ? hi : t;
    }
    frac_ = pick<S>({S(0.2), S(0.5), S(0.9), S(0.99), S(1.0)});
    if (chance(0.02)) frac_ = S(1.05);  // a program too fast: refused for its speed
  }

  // n knots on from the last taken, towards the target; end_of_move when it is reached
  std::vector<S> make_knots(int n, bool* reached) {
    std::vector<S> k(size_t(n) * kLinks);
    S g[kLinks];
    for (int i = 0; i < kLinks; ++i) g[i] = committed_[i];
    const S stepmax = frac_ * c_.v_limit * S(ticks_) / c_.rate_hz;
    bool there = true;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < kLinks; ++i) {
        const S d = target_[i] - g[i];
        g[i] += d > stepmax ? stepmax : d < -stepmax ? -stepmax : d;
        k[size_t(j) * kLinks + i] = g[i];
        if (j == n - 1) there = there && g[i] == target_[i];
      }
    *reached = there;
    return k;
  }

  Result feed(int n, bool end_of_move, bool may_be_hostile, bool may_end = true) {
    if (core_.program() == 0) return Result::program;
    const uint32_t room = core_.ring_free();
    if (n > int(room)) n = int(room);
    if (n < 1) return Result::full;
    bool reached = false;
    std::vector<S> k = make_knots(n, &reached);
    if (may_be_hostile && chance(p(st_knots_, 0.1, 0.002))) {
      const size_t at = size_t(integer(0, int64_t(k.size()) - 1));
      k[at] = hostile_scalar(k[at]);
    }
    end_of_move = end_of_move || (may_end && reached && chance(0.7));
    const Result r = append(program_, core_.next_knot(), k.data(), n, end_of_move, n);
    if (r == Result::ok) {
      for (int i = 0; i < kLinks; ++i) committed_[i] = k[size_t(n - 1) * kLinks + i];
      have_committed_ = true;
      if (end_of_move && chance(0.6)) complete_ = true;  // the program's last move: no more knots
      if (reached) new_target();
    } else if (chance(0.3)) {
      new_target();
    }
    return r;
  }

  // what a host does: programs begun, fed, started, held, resumed, stopped; faults cleared
  void drive() {
    const uint32_t st = core_.status();
    const bool running = st & kRunning;
    if (st & kFaultLatched) {
      // a technician puts a rod off its sensor's band (or stalled) right after a while
      if (++latched_for_ > 3000) place_rods(), latched_for_ = 0;
      if (chance(0.003)) cmd(Op::clear);
      return;
    }
    latched_for_ = 0;
    if (!running) {
      if (core_.program() != 0 && !(st & kDone) && chance(0.02)) {
        // begun and not started: the first knots, START
        if (core_.ring_fill() < 2) feed(int(integer(2, kMaxChunk)), false, true);
        start();
        return;
      }
      if (chance(0.005)) {
        if (core_.program() != 0 && (st & kDone) && chance(0.3)) {
          complete_ = false;
          feed(int(integer(1, kMaxChunk)), false, true);  // the next move of the same program
          start();
        } else {
          const uint16_t lo = c_.knot_ticks_min, hi = std::min<uint16_t>(c_.knot_ticks_max, uint16_t(std::min(60000, lo + 20)));
          uint16_t t = uint16_t(integer(lo, std::max(lo, hi)));
          if (chance(0.01)) t = c_.knot_ticks_max;
          cmd(Op::begin, program_ + 1 ? program_ + 1 : 1, t);
          if (core_.program() == program_) feed(int(integer(2, kMaxChunk)), false, true);
        }
      }
      if (chance(0.0005)) cmd(Op::turntable, 0, 0, S(uniform(double(c_.turntable_min), double(c_.turntable_max))));
      return;
    }
    if (!complete_ && chance(feed_rate_)) feed(int(integer(1, kMaxChunk)), false, true);
    if (chance(0.0003)) cmd(Op::hold);
    if ((st & kHolding) && chance(0.003)) cmd(Op::resume);
    if (chance(0.0001)) cmd(Op::stop);
    if (chance(p(st_cmd_, 0.0005, 0.00002))) cmd(Op::estop);
    if (chance(0.0005)) cmd(Op::turntable, 0, 0, S(uniform(double(c_.turntable_min), double(c_.turntable_max))));
  }

  void hostile_command() {
    Command<S> x;
    const std::vector<int>& ops = chance(0.85) ? known_ops() : unknown_ops();
    x.op = static_cast<Op>(ops[size_t(integer(0, int64_t(ops.size()) - 1))]);
    const int64_t kmin = c_.knot_ticks_min, kmax = c_.knot_ticks_max;
    x.knot_ticks = uint16_t(pick<int64_t>({0, 1, kmin - 1 < 0 ? 0 : kmin - 1, kmin, kmax, kmax + 1 > 0xFFFF ? 0xFFFF : kmax + 1,
                                           60000, 60001, 65534, 65535, integer(0, 65535), kmin}));
    x.program = uint32_t(pick<int64_t>({0, program_, int64_t(program_) + 1, 0xFFFFFFFFll, 0x80000000ll, 0x7FFFFFFFll,
                                        integer(0, 0xFFFFFFFFll), int64_t(core_.program())}));
    const S lo = c_.turntable_min, hi = c_.turntable_max;
    using L = std::numeric_limits<S>;
    switch (integer(0, 6)) {
      case 0: x.value = hostile_scalar(hi); break;
      case 1: x.value = std::nextafter(hi, L::infinity()); break;
      case 2: x.value = std::nextafter(lo, -L::infinity()); break;
      case 3: x.value = pick<S>({lo, hi, -lo, -hi}); break;
      case 4: x.value = S(uniform(-10, 10)); break;
      default: x.value = lo + S(uniform(0, 1)) * (hi - lo); break;
    }
    const Result r = command(x);
    if (r == Result::ok && x.op == Op::begin && chance(0.5)) feed(int(integer(2, kMaxChunk)), false, true);
  }

  void hostile_append() {
    const uint32_t head = core_.next_knot();
    const uint32_t program = uint32_t(pick<int64_t>({program_, program_, core_.program(), 0, int64_t(program_) + 1, 0xFFFFFFFFll}));
    const uint32_t first = uint32_t(pick<int64_t>({0xFFFFFFFFll, 0x80000000ll, 0x7FFFFFFFll, head, head, head, int64_t(head) + 1,
                                                   int64_t(head) + 1000, head ? int64_t(head) - 1 : 0, 0,
                                                   integer(0, 0xFFFFFFFFll)}));
    const int count = int(pick<int64_t>({-1, 0, 1, 2, kMaxChunk, kMaxChunk + 1, INT_MAX, INT_MIN, integer(1, kMaxChunk),
                                         integer(1, kMaxChunk)}));
    const int buffer = count >= 1 && count <= kMaxChunk ? count : kMaxChunk;
    // stand-still knots at the last one taken (valid whatever the first), one of them hostile perhaps
    std::vector<S> k(size_t(buffer) * kLinks);
    for (int j = 0; j < buffer; ++j)
      for (int i = 0; i < kLinks; ++i) k[size_t(j) * kLinks + i] = committed_[i];
    if (chance(0.5)) {
      const size_t at = size_t(integer(0, int64_t(k.size()) - 1));
      k[at] = hostile_scalar(k[at]);
    }
    const bool null = chance(0.15);
    const Result r = append(program, first, null ? nullptr : k.data(), count, chance(0.3), buffer);
    if (r == Result::ok && core_.next_knot() != head) {
      for (int i = 0; i < kLinks; ++i) committed_[i] = k[size_t(count - 1) * kLinks + i];
    }
  }

  Inputs<S> inputs() {
    Inputs<S> in;
    for (int i = 0; i < kLinks; ++i) {
      double x = (l_[i] - double(c_.adc_l0[i])) / double(c_.adc_scale[i]);
      if (chance(0.3)) x += pick<double>({-1.0, 1.0});  // the reading's noise
      in.adc[i] = !(x >= 0) ? 0 : x > 4095 ? 4095 : uint16_t(std::lround(x));
      if (chance(p(st_adc_, 0.003, 0.00001))) in.adc[i] = uint16_t(integer(0, 4095));
      if (chance(p(st_adc_, 0.0005, 0.000002))) in.adc[i] = pick<uint16_t>({0, 4095, c_.adc_valid_min, c_.adc_valid_max});
      in.diag_fault[i] = chance(p(st_diag_, 0.0003, 0.000002));
    }
    // the host's frame counter: moving, frozen (the watchdog), jumping, wrapping
    if (freeze_left_ > 0) {
      --freeze_left_;
    } else {
      ++counter_;
      if (chance(p(st_counter_, 0.005, 0.00002))) freeze_left_ = int(integer(1, int64_t(std::min<uint32_t>(c_.watchdog_steps, 200000u)) * 2 + 10));
      if (chance(p(st_counter_, 0.005, 0.00005))) counter_ = uint32_t(pick<int64_t>({0, 0xFFFFFFFFll, 0xFFFFFFF0ll, integer(0, 0xFFFFFFFFll)}));
    }
    in.host_counter = counter_;
    // the turntable follows its target; hostile readings in a storm
    const S goal = out_.turntable_target;
    const double dtt = double(c_.turntable_velocity) * dt_;
    if (!out_.turntable_halt && fin(goal)) tt_ += std::max(-dtt, std::min(dtt, double(goal) - tt_));
    in.turntable_angle = S(tt_);
    if (chance(p(st_tt_, 0.1, 0.0001))) in.turntable_angle = hostile_scalar(S(tt_));
    return in;
  }

  void plant() {
    for (int i = 0; i < kLinks; ++i) {
      const double dir = out_.in_a[i] ? 1 : out_.in_b[i] ? -1 : 0;
      l_[i] += dir * double(out_.duty[i]) * double(c_.v_nominal) * dt_ * factor_[i];
      if (chance(p(st_plant_, 0.0002, 0.0000005))) l_[i] += uniform(-0.02, 0.02);  // a slipping wiper
    }
  }

  Core<S>& core_;
  Config<S> c_;
  std::mt19937_64 rng_;
  Stats& st_;
  std::string what_;
  Checker<S> check_;
  double dt_ = 0.001, l_[kLinks]{}, factor_[kLinks]{}, tt_ = 0, feed_rate_ = 0.3;
  bool st_adc_ = false, st_diag_ = false, st_counter_ = false, st_tt_ = false, st_cmd_ = false, st_knots_ = false,
       st_plant_ = false;
  bool scripted_ = false, failed_ = false, have_committed_ = false, complete_ = false;
  int phase_left_ = 0, freeze_left_ = 0, latched_for_ = 0;
  int64_t steps_ = 0;
  uint32_t counter_ = 1, program_ = 0, prev_status_ = 0;
  uint16_t ticks_ = 1;
  S committed_[kLinks]{}, target_[kLinks]{}, frac_ = S(0.9);
  std::vector<std::array<S, kLinks>> knots_;  // the current program's knots, as taken
  Inputs<S> in_{};
  Outputs<S> out_{};
};

// what makes a configuration meaningless whatever the unit (core.hpp's comments): init() must refuse it
template <class S>
std::string nonsense(const Config<S>& c) {
  std::ostringstream e;
  for (const auto& f : scalar_fields<S>()) {
    Config<S> x = c;
    if (!std::isfinite(f.at(x))) e << f.name << " not finite; ";
  }
  if (!(c.rate_hz > 0)) e << "rate_hz <= 0; ";
  if (!(c.soft_margin >= 0)) e << "soft_margin < 0; ";
  if (!(c.v_nominal > 0)) e << "v_nominal <= 0; ";
  if (!(c.v_limit > 0 && c.v_limit <= c.v_nominal)) e << "v_limit not in (0, v_nominal]; ";
  if (!(c.kp >= 0)) e << "kp < 0 (positive feedback); ";
  if (!(c.contour_e0 >= 0 && c.contour_e1 > c.contour_e0)) e << "not 0 <= contour_e0 < contour_e1; ";
  if (!(c.done_tolerance > 0 && c.start_tolerance > 0)) e << "a tolerance <= 0; ";
  if (!(c.ramp_time > 0 && c.starve_time > 0)) e << "a ramp or starve time <= 0; ";
  if (!(c.jump_max > 0)) e << "jump_max <= 0; ";
  if (!(c.stall_duty >= 0 && c.stall_fraction >= 0 && c.stall_time > 0 && c.hold_time > 0)) e << "a stall value < 0; ";
  if (!(c.stall_duty < c.v_limit / c.v_nominal)) e << "a stall duty the duty never reaches (no stall check); ";
  if (!(c.stall_time <= 10 && c.hold_time <= 10)) e << "a stall time past 10 s (no stall check to speak of); ";
  if (!(c.settle_time > 0 && c.settle_time <= 10)) e << "a settling time not in (0, 10] s; ";
  if (!(c.v_loaded > 0 && c.v_loaded <= c.v_nominal)) e << "v_loaded not in (0, v_nominal]; ";
  if (c.slope_window < 2 || c.slope_window >= kWindow) e << "slope_window not in [2, kWindow); ";
  if (!(c.turntable_max > c.turntable_min)) e << "turntable_max <= turntable_min; ";
  if (!(c.turntable_velocity > 0 && c.turntable_acceleration > 0)) e << "a turntable profile limit <= 0; ";
  for (int i = 0; i < kLinks; ++i) {
    if (!(c.l_min[i] >= 0 && c.l_max[i] > c.l_min[i] + 2 * c.soft_margin)) e << "link " << i << ": no length range inside the soft limits; ";
    if (!(c.adc_scale[i] > 0)) e << "link " << i << ": adc_scale <= 0 (the reading inverted or constant); ";
  }
  if (c.knot_ticks_min < 1 || c.knot_ticks_min > c.knot_ticks_max) e << "no knot spacing; ";
  if (c.telemetry_ticks < 1) e << "telemetry_ticks 0; ";
  if (c.adc_valid_min >= c.adc_valid_max || c.adc_valid_max > 4095) e << "no valid 12-bit band; ";
  if (c.speed_window < 1 || c.speed_window >= kWindow) e << "speed_window not in [1, kWindow); ";
  if (c.watchdog_steps < 1) e << "watchdog_steps 0; ";
  return e.str();
}

// init() with a configuration: a refusal leaves the core as it was; an acceptance takes it whole
template <class S>
bool try_init(Core<S>& core, const Config<S>& c, Stats& st, const std::string& what) {
  const Config<S> before = core.config();
  const uint64_t tick = core.tick();
  const bool ok = core.init(c);
  if (ok) {
    ++st.configs_accepted;
    const std::string bad = nonsense(c);
    EXPECT_TRUE(bad.empty()) << what << ": accepted, but " << bad;
    EXPECT_TRUE(same_config(core.config(), c)) << what << ": accepted, but not stored as given";
    EXPECT_EQ(core.tick(), 0u) << what;
    EXPECT_EQ(core.status(), 0u) << what;
  } else {
    ++st.configs_refused;
    EXPECT_TRUE(same_config(core.config(), before)) << what << ": refused, but the configuration changed";
    EXPECT_EQ(core.tick(), tick) << what << ": refused, but the core changed";
  }
  return ok;
}

// the core before any init (a DCU with no configuration): it refuses everything but a look (STATE) and
// stays in the safe state
template <class S>
void uninitialised(Stats& st) {
  auto core = std::make_unique<Core<S>>();
  Command<S> x;
  for (int op = 0; op < 256; ++op) {
    x.op = static_cast<Op>(op);
    EXPECT_EQ(core->command(x), op == int(Op::state) ? Result::ok : Result::state) << op;
  }
  const S k[4] = {1, 1, 1, 1};
  EXPECT_NE(core->append_knots(0, 0, k, 1, false), Result::ok);
  Inputs<S> in;
  for (int n = 0; n < 1000; ++n) {
    in.adc[n % 4] = uint16_t(n * 37);
    in.turntable_angle = n % 2 ? std::numeric_limits<S>::quiet_NaN() : S(n);
    const Outputs<S> o = core->step(in);
    ++st.steps;
    ASSERT_TRUE(o.status & kFaultLatched);
    for (int i = 0; i < kLinks; ++i) ASSERT_TRUE(o.duty[i] == 0 && !o.in_a[i] && !o.in_b[i]);
  }
}

// every field of the configuration hostile in turn, a workload on each accepted one
template <class S>
void every_field_hostile(int steps_per_config) {
  Stats st;
  uninitialised<S>(st);
  auto core = std::make_unique<Core<S>>();
  const Config<S> valid = valid_config<S>();
  ASSERT_TRUE(core->init(valid));
  uint64_t seed = 1000;
  int reported = 0;
  // must_refuse: a value init() has to refuse (not finite, or past a bound its meaning implies); if it
  // takes it all the same, the workload still runs on it, to show what follows
  auto one = [&](const Config<S>& c, const std::string& what, bool must_refuse) {
    const bool ok = try_init(*core, c, st, what);
    EXPECT_FALSE(ok && must_refuse) << what << ": accepted";
    if (!ok) return;
    Workload<S> w(*core, c, ++seed, st, what);
    if (!w.run(steps_per_config)) ++reported;
  };
  for (const auto& f : scalar_fields<S>()) {
    Config<S> c = valid;
    const S original = f.at(c);
    for (const S v : hostile_values(original)) {
      if (reported > 20) return;
      c = valid;
      f.at(c) = v;
      one(c, "config " + f.name + " = " + show(v), !std::isfinite(v));
    }
  }
  for (const auto& f : int_fields<S>()) {
    for (const int64_t v : f.values) {
      if (reported > 20) return;
      Config<S> c = valid;
      f.set(c, v);
      one(c, "config " + f.name + " = " + std::to_string(f.get(c)), f.must_refuse(f.get(c)));
    }
  }
  for (const bool contour : {false, true}) {
    Config<S> c = valid;
    c.contour = contour;
    one(c, std::string("config contour = ") + (contour ? "true" : "false"), false);
  }
  report((std::string("every field hostile, ") + type_name<S>()).c_str(), st);
  EXPECT_GT(st.configs_accepted, 50u);
  EXPECT_GT(st.configs_refused, 200u);
  EXPECT_GT(st.running_steps, st.steps / 50);  // programs did run
  EXPECT_GT(st.dones, 10u);
}

// random configurations: several fields at once at the ends of (and just past) what init() takes
template <class S>
void extreme_configurations(int configs, int steps_per_config) {
  Stats st;
  auto core = std::make_unique<Core<S>>();
  const Config<S> valid = valid_config<S>();
  std::mt19937_64 rng(77);
  auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto logu = [&](double a, double b) { return std::exp(u(std::log(a), std::log(b))); };
  auto coin = [&](double p) { return u(0, 1) < p; };
  int reported = 0;
  for (int n = 0; n < configs && reported < 20; ++n) {
    Config<S> c = valid;
    std::ostringstream what;
    what << "extreme config #" << n << ":";
    auto set = [&](const char* name, S& field, double lo, double hi, bool log) {
      if (!coin(0.3)) return;
      const double r = u(0, 1);
      double v = r < 0.2 ? lo : r < 0.4 ? hi : log ? logu(lo, hi) : u(lo, hi);
      field = S(v);
      if (coin(0.1)) field = std::nextafter(field, r < 0.3 ? -std::numeric_limits<S>::infinity() : std::numeric_limits<S>::infinity());
      what << " " << name << "=" << show(field);
    };
    set("rate_hz", c.rate_hz, 10, 100000, true);
    set("soft_margin", c.soft_margin, 0, 0.05, false);
    set("v_nominal", c.v_nominal, 0.01, 10, true);
    set("kp", c.kp, 0, 1000, false);
    set("contour_e0", c.contour_e0, 0, 0.01, false);
    set("contour_e1", c.contour_e1, 0.002, 1, true);
    set("done_tolerance", c.done_tolerance, 1e-6, 1, true);
    set("start_tolerance", c.start_tolerance, 1e-6, 1, true);
    set("jump_max", c.jump_max, 1e-6, 10, true);
    set("stall_fraction", c.stall_fraction, 0, 1, false);
    set("stall_time", c.stall_time, 1 / double(c.rate_hz), 10, false);
    set("hold_time", c.hold_time, 1 / double(c.rate_hz), 10, false);
    set("settle_time", c.settle_time, 1 / double(c.rate_hz), 10, false);
    set("turntable_min", c.turntable_min, -100, 0, false);
    set("turntable_max", c.turntable_max, 0, 100, false);
    set("turntable_velocity", c.turntable_velocity, 1e-6, 100, true);
    set("turntable_acceleration", c.turntable_acceleration, 1e-6, 1000, true);
    // dependent ones after what they depend on
    set("v_limit", c.v_limit, 1e-5, double(c.v_nominal), true);
    set("v_loaded", c.v_loaded, 1e-5, double(c.v_nominal), true);
    set("stall_duty", c.stall_duty, 0, 0.9 * double(c.v_limit) / double(c.v_nominal), false);
    set("ramp_time", c.ramp_time, 2 / double(c.rate_hz), 100, true);
    set("starve_time", c.starve_time, 2 / double(c.rate_hz), 100, true);
    for (int i = 0; i < kLinks; ++i) {
      if (coin(0.1)) {
        c.adc_scale[i] = S(logu(1e-9, 1)), what << " adc_scale[" << i << "]=" << show(c.adc_scale[i]);
        c.adc_l0[i] = c.l_min[i] - 50 * c.adc_scale[i], what << " adc_l0[" << i << "]=" << show(c.adc_l0[i]);
      }
      if (coin(0.05)) c.l_min[i] = 0, what << " l_min[" << i << "]=0";
      if (coin(0.05)) c.l_max[i] = c.l_min[i] + 2 * c.soft_margin + S(2e-6), what << " l_max[" << i << "]=" << show(c.l_max[i]);
    }
    if (coin(0.2)) c.knot_ticks_min = uint16_t(u(1, 20)), what << " knot_ticks_min=" << c.knot_ticks_min;
    if (coin(0.2)) c.knot_ticks_max = uint16_t(coin(0.5) ? 60000 : u(c.knot_ticks_min, 60000)), what << " knot_ticks_max=" << c.knot_ticks_max;
    if (coin(0.2)) c.telemetry_ticks = uint16_t(coin(0.5) ? 1 : 65535), what << " telemetry_ticks=" << c.telemetry_ticks;
    if (coin(0.2)) c.speed_window = coin(0.5) ? 1 : kWindow - 1, what << " speed_window=" << c.speed_window;
    if (coin(0.2)) c.slope_window = coin(0.5) ? 2 : kWindow - 1, what << " slope_window=" << c.slope_window;
    if (coin(0.2)) c.watchdog_steps = coin(0.5) ? 1 : 60000, what << " watchdog_steps=" << c.watchdog_steps;
    if (coin(0.2)) c.adc_valid_min = 0, c.adc_valid_max = 4095, what << " adc band 0..4095";
    if (coin(0.1)) c.contour = false, what << " contour=false";
    if (!try_init(*core, c, st, what.str())) continue;
    Workload<S> w(*core, c, 5000 + uint64_t(n), st, what.str());
    if (!w.run(steps_per_config)) ++reported;
  }
  report((std::string("extreme configurations, ") + type_name<S>()).c_str(), st);
  EXPECT_GT(st.configs_accepted, uint64_t(configs) / 4);
}

// hostile commands against a valid configuration, in every state of the unit
enum class State { idle, begun, running, holding, stopping, done, faulted, count };
const char* state_name(State s) {
  static const char* n[] = {"idle", "begun", "running", "holding", "stopping", "done", "faulted"};
  return n[int(s)];
}

template <class S>
bool reach_(Workload<S>& w, State s) {
  if (!w.run(3)) return false;
  if (s == State::idle) return true;
  if (w.begin(5) != Result::ok) return false;
  if (w.feed_knots(kMaxChunk, s == State::done) != Result::ok) return false;
  if (s == State::begun) return true;
  if (s == State::faulted) return w.cmd(Op::estop) == Result::ok && w.run(2);
  if (w.start() != Result::ok) return false;
  if (!w.run(40)) return false;
  if (s == State::running) return true;
  if (s == State::holding) return w.cmd(Op::hold) == Result::ok && w.run(300);
  if (s == State::stopping) return w.cmd(Op::stop) == Result::ok && w.run(20);
  for (int k = 0; k < 5000 && !(w.out().status & kDone); ++k)
    if (!w.run(1)) return false;
  return (w.out().status & kDone) != 0;
}

template <class S>
bool reach(Workload<S>& w, State s) {
  w.set_scripted(true);
  bool ok = reach_(w, s);
  const uint32_t st = w.out().status;
  switch (s) {
    case State::idle: ok = ok && st == 0; break;
    case State::begun: ok = ok && st == 0 && w.program() != 0; break;
    case State::running: ok = ok && (st & kRunning) && !(st & kFaultLatched); break;
    case State::holding: ok = ok && (st & kRunning) && (st & kHolding) && !(st & kFaultLatched); break;
    case State::stopping: ok = ok && (st & kStopping); break;
    case State::done: ok = ok && st == kDone; break;
    default: ok = ok && (st & kFaultEstop); break;
  }
  EXPECT_TRUE(ok) << "the setup did not reach the state " << state_name(s) << ": status 0x" << std::hex << st;
  w.set_scripted(false);  // from here on the host goes on with its program, calmly
  return ok;
}

template <class S>
void hostile_commands() {
  Stats st;
  auto core = std::make_unique<Core<S>>();
  const Config<S> c = valid_config<S>();
  using L = std::numeric_limits<S>;
  std::vector<int> ops = known_ops();
  for (int op : {0, unknown_ops().back(), 255}) ops.push_back(op);
  const std::vector<uint16_t> ticks = {0, 1, 5, c.knot_ticks_max, uint16_t(c.knot_ticks_max + 1), 60000, 65535};
  const std::vector<uint32_t> progs = {0, 1, 2, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu};
  std::vector<S> values = hostile_values(c.turntable_max);
  for (S v : {c.turntable_min, c.turntable_max, std::nextafter(c.turntable_max, L::infinity()),
              std::nextafter(c.turntable_min, -L::infinity()), L::max(), L::lowest(), S(1)})
    values.push_back(v);
  uint64_t seed = 9000;
  int reported = 0;
  for (int s = 0; s < int(State::count) && reported < 10; ++s) {
    for (const int op : ops) {
      for (const uint16_t kt : ticks)
        for (const uint32_t pg : progs)
          for (size_t vi = 0; vi < values.size(); vi += (static_cast<Op>(op) == Op::turntable ? 1 : values.size())) {
            ASSERT_TRUE(core->init(c));
            Workload<S> w(*core, c, ++seed, st, std::string("state ") + state_name(State(s)));
            ASSERT_TRUE(reach(w, State(s))) << state_name(State(s));
            // the current program stands for "1"; its successor for "2"
            const uint32_t p = pg == 1 ? w.program() : pg == 2 ? w.program() + 1 : pg;
            Command<S> x;
            x.op = static_cast<Op>(op), x.knot_ticks = kt, x.program = p, x.value = values[vi];
            w.command(x);
            if (!w.run(static_cast<Op>(op) == Op::begin || static_cast<Op>(op) == Op::start ? 400 : 60)) ++reported;
          }
    }
  }
  report((std::string("hostile commands, ") + type_name<S>()).c_str(), st);
}

// hostile appends against a valid configuration: first, count, pointer, program, knot values
template <class S>
void hostile_appends() {
  Stats st;
  auto core = std::make_unique<Core<S>>();
  const Config<S> c = valid_config<S>();
  uint64_t seed = 20000;
  int reported = 0;
  const std::vector<int> counts = {-1, 0, 1, 2, kMaxChunk, kMaxChunk + 1, INT_MAX, INT_MIN};
  for (const State s : {State::idle, State::begun, State::running, State::done, State::faulted}) {
    // the structure of the call, with valid (standing) knots
    for (int fi = 0; fi < 8; ++fi)
      for (const int count : counts)
        for (int pi = 0; pi < 3; ++pi)
          for (const bool null : {false, true}) {
            if (reported > 10) return;
            ASSERT_TRUE(core->init(c));
            Workload<S> w(*core, c, ++seed, st, std::string("append in state ") + state_name(s));
            ASSERT_TRUE(reach(w, s)) << state_name(s);
            const uint32_t head = core->next_knot();
            const uint32_t firsts[8] = {0xFFFFFFFFu, 0x80000000u, 0x7FFFFFFFu, head + 1, head + 1000, head, head ? head - 1 : 0, 0};
            const uint32_t progs[3] = {w.program(), 0, w.program() + 1};
            const int buffer = count >= 1 && count <= kMaxChunk ? count : kMaxChunk;
            std::vector<S> k(size_t(buffer) * kLinks);
            for (int j = 0; j < buffer; ++j)
              for (int i = 0; i < kLinks; ++i) k[size_t(j) * kLinks + i] = w.committed()[i];
            w.append(progs[pi], firsts[fi], null ? nullptr : k.data(), count, false, buffer);
            if (!w.run(30)) ++reported;
          }
    if (s != State::begun && s != State::running) continue;
    // hostile knot values: each link, first, middle and last of a chunk, and a lone knot
    for (int i = 0; i < kLinks; ++i)
      for (const int shape : {0, 1, 2, 3}) {
        const S lo = c.l_min[i] + c.soft_margin, hi = c.l_max[i] - c.soft_margin;
        std::vector<S> values = hostile_values(S(1.4));
        using L = std::numeric_limits<S>;
        for (S v : {std::nextafter(lo, -L::infinity()), std::nextafter(hi, L::infinity()), L::max(), L::lowest(),
                    c.l_min[i], c.l_max[i]})
          values.push_back(v);
        values.push_back(S(-1));  // stands for "a segment 10 times too fast"
        for (const S v : values) {
          if (reported > 10) return;
          ASSERT_TRUE(core->init(c));
          Workload<S> w(*core, c, ++seed, st, std::string("hostile knot in state ") + state_name(s));
          ASSERT_TRUE(reach(w, s)) << state_name(s);
          const int count = shape == 3 ? 1 : kMaxChunk;
          const int at = shape == 0 ? 0 : shape == 1 ? count / 2 : count - 1;
          std::vector<S> k(size_t(count) * kLinks);
          for (int j = 0; j < count; ++j)
            for (int m = 0; m < kLinks; ++m) k[size_t(j) * kLinks + m] = w.committed()[m];
          const bool fast = v == S(-1);
          k[size_t(at) * kLinks + i] = fast ? w.committed()[i] + S(10) * c.v_limit * S(5) / c.rate_hz : v;
          const uint32_t head = core->next_knot();
          const Result r = w.append(w.program(), head, k.data(), count, false, count);
          const bool inside = std::isfinite(k[size_t(at) * kLinks + i]) && k[size_t(at) * kLinks + i] >= lo &&
                              k[size_t(at) * kLinks + i] <= hi;
          if (fast && inside) {
            EXPECT_EQ(r, Result::speed) << state_name(s) << " link " << i << " at " << at;
          }
          if (!std::isfinite(v)) {
            EXPECT_EQ(r, Result::value) << state_name(s) << " link " << i << " at " << at;
          }
          if (!w.run(200)) ++reported;
        }
      }
  }
  report((std::string("hostile appends, ") + type_name<S>()).c_str(), st);
}

// a valid configuration, a long run of hostile inputs, commands and knots
template <class S>
void long_run(int64_t steps) {
  Stats st;
  auto core = std::make_unique<Core<S>>();
  const Config<S> c = valid_config<S>();
  ASSERT_TRUE(core->init(c));
  Workload<S> w(*core, c, 4242, st, "long run");
  w.storm = 0.3;
  w.run(steps);
  report((std::string("long run, ") + type_name<S>()).c_str(), st);
  EXPECT_EQ(st.steps, uint64_t(steps));
  // the workload is not vacuous: programs ran to their end, and each kind of fault happened
  EXPECT_GT(st.dones, uint64_t(steps) / 50000);
  EXPECT_GT(st.starts, uint64_t(steps) / 20000);
  EXPECT_GT(st.running_steps, uint64_t(steps) / 10);
  EXPECT_GT(st.trips, uint64_t(steps) / 20000);
  for (uint32_t bit : {kFaultSensor, kFaultStall, kFaultDriver, kFaultWatchdog, kFaultEstop, kLimitActive, kContourSlowed,
                       kHolding, kStopping, kStarved})
    EXPECT_TRUE(st.status_seen & bit) << "status bit 0x" << std::hex << bit << " never seen";
}

}  // namespace

TEST(DcuHostile, EveryConfigurationFieldFloat) { every_field_hostile<float>(4000); }
TEST(DcuHostile, EveryConfigurationFieldDouble) { every_field_hostile<double>(4000); }
TEST(DcuHostile, ExtremeConfigurationsFloat) { extreme_configurations<float>(150, 4000); }
TEST(DcuHostile, ExtremeConfigurationsDouble) { extreme_configurations<double>(150, 4000); }
TEST(DcuHostile, HostileCommandsInEveryStateFloat) { hostile_commands<float>(); }
TEST(DcuHostile, HostileCommandsInEveryStateDouble) { hostile_commands<double>(); }
TEST(DcuHostile, HostileKnotAppendsFloat) { hostile_appends<float>(); }
TEST(DcuHostile, HostileKnotAppendsDouble) { hostile_appends<double>(); }
TEST(DcuHostile, LongRunOfHostileInputsFloat) { long_run<float>(2500000); }
TEST(DcuHostile, LongRunOfHostileInputsDouble) { long_run<double>(500000); }
