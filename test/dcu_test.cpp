// The DCU core on its own: the streamed program, the command set, the integer clock, and each safety
// rule by a test that fails when the rule is deleted (test/safety_mutations.sh names them).
#include "dcu/core.hpp"
#include "dcu/spsc.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <random>
#include <vector>

using namespace dcu;

namespace {

// the paper's ranges; a speed limit below the rods' nominal speed, so that the limit is not the duty's
// own saturation
Config<float> config() {
  Config<float> c;
  const float mins[4] = {1.160f, 1.140f, 1.140f, 0.843f}, maxs[4] = {1.770f, 1.750f, 1.750f, 1.300f};
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = mins[i], c.l_max[i] = maxs[i];
    c.adc_scale[i] = (maxs[i] - mins[i]) / 3995.0f;
    c.adc_l0[i] = mins[i] - 50 * c.adc_scale[i];
  }
  c.v_limit = 0.05f;
  return c;
}

uint16_t counts(const Config<float>& c, int i, float l) {
  return static_cast<uint16_t>(std::lround((l - c.adc_l0[i]) / c.adc_scale[i]));
}

using Knot = std::array<float, 4>;

// a straight program between two length vectors, n knots
std::vector<Knot> line(const Knot& a, const Knot& b, int n) {
  std::vector<Knot> p(n);
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < 4; ++i) p[k][i] = a[i] + (b[i] - a[i]) * float(k) / float(n - 1);
  return p;
}

// the core with an ideal plant: each rod moves by duty * v_nominal * factor per step in its direction
struct Bench {
  Core<float>& core;
  Config<float> c;
  float l[4];
  float factor[4] = {1, 1, 1, 1};
  float stop_lo[4] = {-1e9f, -1e9f, -1e9f, -1e9f}, stop_hi[4] = {1e9f, 1e9f, 1e9f, 1e9f};
  uint32_t counter = 0;
  bool frames = true;                // the host keeps sending
  std::vector<Knot> prog;
  uint32_t sent = 0, program = 0;
  bool end_of_move = true;
  Outputs<float> out{};

  Bench(Core<float>& k, const Config<float>& cfg, const Knot& at) : core(k), c(cfg) {
    for (int i = 0; i < 4; ++i) l[i] = at[i];
    EXPECT_TRUE(core.init(c));
    frames = false;
    step();  // the unit has read its sensors once before anyone commands it
    frames = true;
  }
  Result cmd(Op op, uint32_t prg = 0, uint16_t knot_ticks = 5, float value = 0) {
    Command<float> x;
    x.op = op, x.program = prg, x.knot_ticks = knot_ticks, x.value = value;
    return core.command(x);
  }
  // BEGIN a program and send what fits
  Result begin(const std::vector<Knot>& p, uint16_t knot_ticks = 5) {
    prog = p;
    sent = 0;
    const Result r = cmd(Op::begin, ++program, knot_ticks);
    if (r == Result::ok) feed();
    return r;
  }
  Result feed(size_t upto = SIZE_MAX) {
    upto = std::min(upto, prog.size());
    while (sent < upto) {
      const int n = static_cast<int>(std::min<size_t>(kMaxChunk, upto - sent));
      if (core.ring_free() < uint32_t(n)) return Result::full;
      const Result r = core.append_knots(program, sent, prog[sent].data(), n, end_of_move && sent + n == prog.size());
      if (r != Result::ok) return r;
      sent += n;
    }
    return Result::ok;
  }
  Inputs<float> inputs() {
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) in.adc[i] = counts(c, i, l[i]);
    if (frames) ++counter;
    in.host_counter = counter;
    return in;
  }
  Outputs<float> step(const Inputs<float>& in) {
    out = core.step(in);
    const float dt = 1 / c.rate_hz;
    for (int i = 0; i < 4; ++i) {
      l[i] += (out.in_a[i] ? 1.f : out.in_b[i] ? -1.f : 0.f) * out.duty[i] * c.v_nominal * dt * factor[i];
      l[i] = std::clamp(l[i], stop_lo[i], stop_hi[i]);  // the rods' mechanical ends
    }
    return out;
  }
  Outputs<float> step() { return step(inputs()); }
  // steps until done or a fault, feeding as room frees; the number of steps
  int run(int max_steps) {
    int k = 0;
    for (; k < max_steps; ++k) {
      step();
      feed();
      if ((out.status & (kDone | kFaultLatched)) && !(out.status & kRunning)) break;
    }
    return k;
  }
};

const Knot kA{1.4f, 1.5f, 1.352f, 0.903f}, kB{1.45f, 1.48f, 1.38f, 0.95f};

}  // namespace

TEST(Dcu, RefusesBadConfiguration) {  // SAFETY(config)
  static Core<float> core;
  Config<float> bad = config();
  bad.l_max[2] = bad.l_min[2];
  EXPECT_FALSE(core.init(bad));
  bad = config();
  bad.contour_e1 = std::numeric_limits<float>::infinity();  // once the clock's NaN, an index off its table
  EXPECT_FALSE(core.init(bad));
  bad = config();
  bad.adc_l0[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(core.init(bad));
  bad = config();
  bad.v_limit = 2 * bad.v_nominal;  // a limit the duty cannot express
  EXPECT_FALSE(core.init(bad));
  bad = config();
  bad.stall_duty = 0.8f;  // above what the speed limit lets the duty reach (0.77): no stall check at all
  EXPECT_FALSE(core.init(bad));
  bad = config();
  bad.stall_time = 100;
  EXPECT_FALSE(core.init(bad));
  EXPECT_TRUE(core.init(config()));
}

// CONFIG's new configuration (Core::reconfigure): refused whole while a program is loaded or when a value
// is bad; taken otherwise, with the tick, the telemetry's numbering and the latched faults kept
TEST(Dcu, AReconfigurationIsRefusedWholeWhenBadOrWhileAProgramIsLoaded) {  // SAFETY(reconfigure) SAFETY(reconfigure-idle)
  static Core<float> core;
  const Knot a{1.40f, 1.50f, 1.352f, 0.903f};
  Bench b(core, config(), a);
  for (int k = 0; k < 200; ++k) b.step();
  const uint64_t tick = core.tick();
  Config<float> bad = config();
  bad.l_max[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(core.reconfigure(bad), Result::value);
  EXPECT_EQ(core.config().l_max[1], config().l_max[1]);
  Config<float> narrow = config();
  narrow.l_max[0] = 1.45f;
  // a program loaded (BEGIN): refused, nothing changed
  Command<float> begin;
  begin.op = Op::begin, begin.program = 3, begin.knot_ticks = 5;
  ASSERT_EQ(core.command(begin), Result::ok);
  EXPECT_EQ(core.reconfigure(narrow), Result::state);
  EXPECT_EQ(core.config().l_max[0], config().l_max[0]);
  Command<float> stop;
  stop.op = Op::stop;
  core.command(stop);
  for (int k = 0; k < 600; ++k) b.step();
  ASSERT_EQ(core.program(), 0u);
  EXPECT_EQ(core.reconfigure(narrow), Result::ok);
  EXPECT_EQ(core.config().l_max[0], 1.45f);
  EXPECT_GE(core.tick(), tick + 600);  // (the tick kept)
  // and enforced: a knot beyond the new soft limit is refused
  ASSERT_EQ(core.command(begin), Result::ok);
  float k[2][4] = {{a[0], a[1], a[2], a[3]}, {1.449f, a[1], a[2], a[3]}};
  EXPECT_EQ(core.append_knots(3, 0, &k[0][0], 2, true), Result::limits);
}

TEST(Dcu, KnotsAreCheckedWholeBeforeAnyIsTaken) {
  static Core<float> core;
  Bench b(core, config(), kA);
  const auto p = line(kA, kB, 400);
  const Knot last = p.back();
  ASSERT_EQ(b.begin(p), Result::ok);
  EXPECT_EQ(core.next_knot(), 400u);
  // a retransmission of held knots changes nothing; knots beyond the next are a gap
  EXPECT_EQ(core.append_knots(b.program, 10, p[10].data(), 5, false), Result::ok);
  EXPECT_EQ(core.next_knot(), 400u);
  EXPECT_EQ(core.append_knots(b.program, 401, p[10].data(), 1, false), Result::gap);
  EXPECT_EQ(core.append_knots(b.program + 7, 400, last.data(), 1, false), Result::program);
  // a knot past the soft limit (inside the range): refused, and none of its chunk taken
  std::vector<Knot> q(kMaxChunk, last);
  for (int k = 0; k < kMaxChunk; ++k) q[k][2] = last[2] + 0.0002f * float(k + 1);
  q[kMaxChunk - 1][2] = config().l_max[2] - 0.001f;
  EXPECT_EQ(core.append_knots(b.program, 400, q[0].data(), kMaxChunk, false), Result::limits);
  EXPECT_EQ(core.next_knot(), 400u);
  // a segment faster than the speed limit: 0.05 m/s * 5 ms = 0.25 mm per knot
  q = {last, last};
  q[1][0] += 0.0003f;
  EXPECT_EQ(core.append_knots(b.program, 400, q[0].data(), 2, false), Result::speed);
  q[1][0] = last[0] + 0.0002f;
  EXPECT_EQ(core.append_knots(b.program, 400, q[0].data(), 2, false), Result::ok);
  EXPECT_EQ(core.next_knot(), 402u);
  // the same two again and one more: only the third is new
  q.push_back(q[1]);
  EXPECT_EQ(core.append_knots(b.program, 400, q[0].data(), 3, false), Result::ok);
  EXPECT_EQ(core.next_knot(), 403u);
  q = {q[1], q[1]};
  q[1][3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(core.append_knots(b.program, 403, q[0].data(), 2, false), Result::value);
  EXPECT_EQ(core.append_knots(b.program, 403, q[0].data(), kMaxChunk + 1, false), Result::range);
  EXPECT_EQ(core.append_knots(b.program, 403, q[0].data(), 0, false), Result::range);
  // the ring holds kRing knots: one more is full
  std::vector<Knot> still(kMaxChunk, q[0]);
  Result r = Result::ok;
  uint32_t at = core.next_knot();
  while (r == Result::ok) {
    r = core.append_knots(b.program, at, still[0].data(), kMaxChunk, false);
    if (r == Result::ok) at += kMaxChunk;
  }
  EXPECT_EQ(r, Result::full);
  EXPECT_LE(core.ring_fill(), kRing);
  EXPECT_GT(core.ring_fill() + kMaxChunk, kRing);
}

TEST(Dcu, FollowsAProgramLongerThanItsRing) {
  static Core<float> core;
  Bench b(core, config(), kA);
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  auto p = line(kA, far, 4 * int(kRing));  // 10 s at 5 ms: four times the ring
  ASSERT_EQ(b.begin(p), Result::ok);
  EXPECT_EQ(core.ring_fill(), kRing);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  const int steps = b.run(20000);
  ASSERT_TRUE(b.out.status & kDone) << b.out.status;
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_EQ(core.moves(), 1);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(b.l[i], far[i], 1e-3);
  // 2047 knot intervals of 5 ms at full rate, and some settling
  EXPECT_GE(steps, 2047 * 5);
  EXPECT_LT(steps, 2047 * 5 + 500);
}

TEST(Dcu, TheClockIsAnIntegerAndDoesNotDrift) {
  // an hour at full rate: the clock is exactly ticks * 65536, where a float sum of 1 ms steps would be
  // about a second off
  static Core<float> core;
  Bench b(core, config(), kA);
  std::vector<Knot> p(720001, kA);  // one hour of 5 ms knots, standing still
  ASSERT_EQ(b.begin(p), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.step();  // the start tick
  float sum = 0;
  for (int k = 1; k <= 3600000; ++k) {
    b.step();
    b.feed();
    sum += 0.001f;
    if (k % 1000000 == 0 || k == 3600000) {
      ASSERT_EQ(b.out.clock, uint64_t(k) * kClockUnit) << k;
    }
  }
  EXPECT_GT(std::abs(sum - 3600.0f), 0.5f);  // what the float clock would have done
}

TEST(Dcu, TheRingRunningDrySlowsTheClockToAStopWithoutAJump) {
  static Core<float> core;
  Bench b(core, config(), kA);
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  auto p = line(kA, far, 1000);
  ASSERT_EQ(b.begin(p), Result::ok);  // 512 of the 1000
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  const float vmax = config().v_limit * 0.001f;
  float ref_prev[4];
  for (int i = 0; i < 4; ++i) ref_prev[i] = p[0][i];
  bool starved = false;
  const uint64_t last = uint64_t(kRing - 1) * 5 * kClockUnit;
  uint64_t clock = 0;
  for (int k = 0; k < 5000; ++k) {
    b.step();
    for (int i = 0; i < 4; ++i) {
      ASSERT_LE(std::abs(b.out.reference[i] - ref_prev[i]), 1.01f * vmax) << "a jump at step " << k;
      ref_prev[i] = b.out.reference[i];
    }
    ASSERT_LE(b.out.clock, last);  // never past the last knot held
    ASSERT_GE(b.out.clock, clock);
    clock = b.out.clock;
    starved |= (b.out.status & kStarved) != 0;
  }
  EXPECT_TRUE(starved);
  EXPECT_TRUE(b.out.status & kRunning);
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_GT(b.out.clock, last - 5 * kClockUnit);  // it came up to the last knot
  EXPECT_LT(b.out.kappa, 0.01f);
  // the knots come: it resumes without a jump and completes
  for (int k = 0; k < 8000 && !(b.out.status & kDone); ++k) {
    b.feed();
    b.step();
    for (int i = 0; i < 4; ++i) {
      ASSERT_LE(std::abs(b.out.reference[i] - ref_prev[i]), 1.01f * vmax) << "a jump after resuming, step " << k;
      ref_prev[i] = b.out.reference[i];
    }
  }
  EXPECT_TRUE(b.out.status & kDone);
  EXPECT_FALSE(b.out.status & kStarved);
}

TEST(Dcu, HoldResumeAndStopDecelerateAlongThePath) {
  static Core<float> core;
  Bench b(core, config(), kA);
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  ASSERT_EQ(b.begin(line(kA, far, 1000)), Result::ok);
  EXPECT_EQ(b.cmd(Op::hold), Result::state);  // nothing to hold yet
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 1000; ++k) b.step(), b.feed();
  ASSERT_EQ(b.cmd(Op::hold), Result::ok);
  // the clock's rate falls to 0 within the ramp (0.25 s) and stands
  int k = 0;
  for (; k < 400 && b.out.kappa > 0; ++k) b.step(), b.feed();
  EXPECT_NEAR(k, 250, 2);
  const uint64_t held = b.out.clock;
  for (int j = 0; j < 500; ++j) b.step(), b.feed();
  EXPECT_EQ(b.out.clock, held);
  EXPECT_TRUE(b.out.status & kHolding);
  EXPECT_TRUE(b.out.status & kRunning);
  ASSERT_EQ(b.cmd(Op::resume), Result::ok);
  EXPECT_EQ(b.cmd(Op::resume), Result::state);  // not holding any more
  for (int j = 0; j < 300; ++j) b.step(), b.feed();
  EXPECT_FLOAT_EQ(b.out.kappa, 1.0f);
  // stop: decelerate, then the program is gone and nothing moves
  ASSERT_EQ(b.cmd(Op::stop), Result::ok);
  for (int j = 0; j < 300; ++j) b.step();
  EXPECT_FALSE(b.out.status & kRunning);
  EXPECT_EQ(core.program(), 0u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f);
  EXPECT_EQ(b.feed(), Result::program);  // knots of the discarded program are refused
}

TEST(Dcu, ALeaseNotRenewedStopsTheProgramAtRestWithoutAFault) {  // SAFETY(lease)
  static Core<float> core;
  Bench b(core, config(), kA);
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  auto p = line(kA, far, 4000);  // a long way: only its lease ends it
  b.end_of_move = false;
  ASSERT_EQ(b.begin(p), Result::ok);
  // the lease's own checks: the current program, a length of 1 .. lease_ticks_max ticks
  EXPECT_EQ(b.cmd(Op::lease, b.program + 1, 100), Result::program);
  EXPECT_EQ(b.cmd(Op::lease, b.program, 0), Result::range);
  EXPECT_EQ(b.cmd(Op::lease, b.program, 1001), Result::range);
  ASSERT_EQ(b.cmd(Op::lease, b.program, 120), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  EXPECT_TRUE(b.core.status() & kLeased);
  // renewed every 50 ticks for a second: it runs on at full rate
  for (int k = 0; k < 1000; ++k) {
    if (k % 50 == 0) ASSERT_EQ(b.cmd(Op::lease, b.program, 120), Result::ok);
    b.step(), b.feed();
  }
  EXPECT_TRUE(b.out.status & kRunning);
  EXPECT_FALSE(b.out.status & kLapsed);
  EXPECT_FLOAT_EQ(b.out.kappa, 1.0f);
  // then not: it lapses 120 ticks after the last renewal, and the clock comes to rest over 50 ms
  // (the lease ramp), the program discarded; no fault
  ASSERT_EQ(b.cmd(Op::lease, b.program, 120), Result::ok);
  int lapsed_at = -1, rest_at = -1;
  float ref_prev[4];
  for (int i = 0; i < 4; ++i) ref_prev[i] = b.out.reference[i];
  for (int k = 0; k < 1000 && rest_at < 0; ++k) {
    b.step(), b.feed();
    if (lapsed_at < 0 && (b.out.status & kLapsed)) lapsed_at = k;
    bool moved = false;
    for (int i = 0; i < 4; ++i) moved |= b.out.reference[i] != ref_prev[i], ref_prev[i] = b.out.reference[i];
    if (lapsed_at >= 0 && !moved && !(b.out.status & kRunning)) rest_at = k;
  }
  EXPECT_NEAR(lapsed_at, 120, 1);
  ASSERT_GE(rest_at, 0) << "never came to rest";
  EXPECT_LE(rest_at, 120 + 52);
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_TRUE(b.out.status & kLapsed);
  EXPECT_EQ(core.program(), 0u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f);
  // a lapsed program is not renewed; the next BEGIN starts afresh
  EXPECT_EQ(b.cmd(Op::lease, b.program, 120), Result::program);
  b.end_of_move = true;
  ASSERT_EQ(b.begin(line(Knot{b.l[0], b.l[1], b.l[2], b.l[3]}, kB, 400)), Result::ok);
  EXPECT_FALSE(core.status() & kLapsed);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.run(10000);
  EXPECT_TRUE(b.out.status & kDone);
}

TEST(Dcu, AMoveQueuedBehindAnotherRunsOn) {
  static Core<float> core;
  Bench b(core, config(), kA);
  auto p = line(kA, kB, 300);
  ASSERT_EQ(b.begin(p), Result::ok);
  // the second move from the first one's end, sent before the first completes
  auto q = line(kB, kA, 300);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 200; ++k) b.step();
  ASSERT_EQ(core.append_knots(b.program, 300, q[1].data(), 32, false), Result::ok);
  b.prog.insert(b.prog.end(), q.begin() + 1, q.end());
  b.sent = 332;
  b.run(10000);
  EXPECT_TRUE(b.out.status & kDone);
  EXPECT_EQ(core.moves(), 2);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(b.l[i], kA[i], 1e-3);
}

TEST(Dcu, CommandsAreCheckedInEveryState) {
  static Core<float> core;
  Bench b(core, config(), kA);
  b.step();
  EXPECT_EQ(b.cmd(Op::start, 1), Result::program);   // no program
  EXPECT_EQ(b.cmd(Op::begin, 0), Result::program);   // program 0 is none
  EXPECT_EQ(b.cmd(Op::begin, 5, 0), Result::range);  // knots 0 ticks apart
  EXPECT_EQ(b.cmd(Op::begin, 5, 1001), Result::range);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  EXPECT_EQ(b.cmd(Op::begin, b.program), Result::program);  // the same program again
  EXPECT_EQ(b.cmd(Op::start, b.program + 1), Result::program);
  EXPECT_EQ(b.cmd(static_cast<Op>(42)), Result::op);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::state);  // already running
  EXPECT_EQ(b.cmd(Op::begin, 99), Result::state);
  EXPECT_EQ(b.cmd(Op::clear), Result::state);  // clear would drop a running program
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, std::numeric_limits<float>::quiet_NaN()), Result::value);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, std::numeric_limits<float>::infinity()), Result::value);
}

TEST(Dcu, StartNeedsTheRodsAtTheProgramsFirstKnot) {  // SAFETY(start-tolerance)
  static Core<float> core;
  Knot off = kA;
  off[1] += 0.005f;  // the rods 5 mm from where the program starts
  Bench b(core, config(), off);
  b.step();
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::start);
  b.l[1] = kA[1] + 0.002f;
  b.step();
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::ok);
}

TEST(Dcu, SoftLimitStopsARodExtendingPastIt) {  // SAFETY(soft-limit-extend)
  // a program running up to link 3's soft limit at full speed; the rod a little ahead of it, past the
  // soft limit: the feed-forward would still push it on
  static Core<float> core;
  const Config<float> c = config();
  const float lim = c.l_max[2] - c.soft_margin;
  Knot a = kA, e = kA;
  a[2] = lim - 0.0002f * 9, e[2] = lim;
  Bench b(core, c, a);
  b.step();
  ASSERT_EQ(b.begin(line(a, e, 10)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.step();  // the start tick
  b.l[2] = lim + 0.0001f;
  Inputs<float> in = b.inputs();
  in.adc[2] = counts(c, 2, lim) + 1;  // one count past the soft limit
  b.step(in);
  EXPECT_FALSE(b.out.in_a[2] && b.out.duty[2] > 0) << "extends past the soft limit";
  EXPECT_TRUE(b.out.status & kLimitActive);
}

TEST(Dcu, SoftLimitStopsARodRetractingPastIt) {  // SAFETY(soft-limit-retract)
  static Core<float> core;
  const Config<float> c = config();
  const float lim = c.l_min[3] + c.soft_margin;
  Knot a = kA, e = kA;
  a[3] = lim + 0.0002f * 9, e[3] = lim;
  Bench b(core, c, a);
  b.step();
  ASSERT_EQ(b.begin(line(a, e, 10)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.step();
  Inputs<float> in = b.inputs();
  in.adc[3] = counts(c, 3, lim) - 1;
  b.step(in);
  EXPECT_FALSE(b.out.in_b[3] && b.out.duty[3] > 0) << "retracts past the soft limit";
}

TEST(Dcu, NoRateAboveTheSpeedLimit) {  // SAFETY(speed-limit)
  // the rods 2.5 mm behind the program in both directions: k_p e alone asks for 0.02 m/s; with the
  // program's own rate the command saturates, and must saturate at the limit
  static Core<float> core;
  Config<float> c = config();
  c.kp = 30;
  Knot a = kA, e = kA;
  e[0] = a[0] + 0.0002f * 99, e[1] = a[1] - 0.0002f * 99;
  Bench b(core, c, a);
  b.step();
  ASSERT_EQ(b.begin(line(a, e, 100)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.factor[0] = b.factor[1] = 0.5f;  // slow rods: the lag grows
  float worst = 0;
  for (int k = 0; k < 600; ++k) {
    b.step();
    for (int i = 0; i < 4; ++i) worst = std::max(worst, b.out.duty[i] * c.v_nominal);
  }
  EXPECT_LE(worst, c.v_limit * 1.000001f);
  EXPECT_GE(worst, c.v_limit * 0.999f);  // it did saturate
}

TEST(Dcu, ADriverFaultLatchesTheSafeState) {  // SAFETY(diag)
  static Core<float> core;
  Bench b(core, config(), kA);
  b.step();
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 300; ++k) b.step();
  Inputs<float> in = b.inputs();
  in.diag_fault[1] = true;
  b.step(in);
  EXPECT_TRUE(b.out.status & kFaultDriver);
  EXPECT_TRUE(b.out.status & kFaultLatched);
  EXPECT_TRUE(b.out.status & (1u << (kFaultLinkShift + 1)));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f);
}

TEST(Dcu, AReadingDriftingOffItsBandIsASensorFault) {  // SAFETY(sensor-band)
  // one count a step, far below the jump limit, down through the band's end; then up through its top
  for (int dir : {-1, +1}) {
    static Core<float> core;
    const Config<float> c = config();
    int cnt = dir < 0 ? c.adc_valid_min + 20 : c.adc_valid_max - 20;
    Knot at = kA;
    at[0] = c.adc_l0[0] + float(cnt) * c.adc_scale[0];
    Bench b(core, c, at);
    Inputs<float> in = b.inputs();
    int tripped_at = -1;
    for (int k = 0; k < 40 && tripped_at < 0; ++k) {
      in.adc[0] = static_cast<uint16_t>(cnt);
      ++in.host_counter;
      b.step(in);
      if (b.out.status & kFaultSensor) tripped_at = cnt;
      cnt += dir;
    }
    EXPECT_EQ(tripped_at, dir < 0 ? c.adc_valid_min - 1 : c.adc_valid_max + 1) << dir;
    EXPECT_TRUE(b.out.status & (1u << kFaultLinkShift));
  }
}

TEST(Dcu, AJumpNoRodCanMakeIsASensorFault) {  // SAFETY(sensor-jump)
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  b.step();
  Inputs<float> in = b.inputs();
  const int jump = static_cast<int>(c.jump_max / c.adc_scale[3]) + 3;  // 4 mm: within the band
  in.adc[3] = static_cast<uint16_t>(in.adc[3] + jump);
  ++in.host_counter;
  b.step(in);
  EXPECT_TRUE(b.out.status & kFaultSensor);
  EXPECT_TRUE(b.out.status & (1u << (kFaultLinkShift + 3)));
  // a change within the limit is not
  static Core<float> core2;
  Bench d(core2, c, kA);
  d.step();
  in = d.inputs();
  in.adc[3] = static_cast<uint16_t>(in.adc[3] + jump - 6);
  d.step(in);
  EXPECT_FALSE(d.out.status & kFaultSensor);
}

TEST(Dcu, ARodDrivenButNotMovingIsAStall) {  // SAFETY(stall)
  // the rods never move: the stall trips, and the same number of steps after a fresh init
  static Core<float> core;
  const Config<float> c = config();
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  int first = -1;
  for (int run = 0; run < 2; ++run) {
    Bench b(core, c, kA);
    b.factor[0] = b.factor[1] = b.factor[2] = b.factor[3] = 0;
    b.step();
    ASSERT_EQ(b.begin(line(kA, far, 1000)), Result::ok);
    ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
    const int k = b.run(5000);
    EXPECT_TRUE(b.out.status & kFaultStall);
    if (run == 0) first = k;
    else EXPECT_EQ(k, first);
    EXPECT_LT(k, 200);  // the duty check (the slope's window and 0.05 s), well before the clock's hold (0.5 s)
  }
}

// The measured speed against a least-squares fit done here the long way (in double, over the window's
// readings), on readings that wander at random.
TEST(Dcu, TheMeasuredSpeedIsTheLeastSquaresSlopeOfTheReadings) {
  static Core<float> core;
  const Config<float> c = config();
  ASSERT_TRUE(core.init(c));
  std::mt19937 rng(5);
  std::vector<std::array<int, 4>> seen;
  int x[4] = {1000, 2000, 3000, 500};
  for (int k = 0; k < 3000; ++k) {
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) {
      x[i] += int(rng() % 7) - 3 + (k / 500 % 2 ? 2 : -1) * (i + 1);  // drifts that turn, and noise
      x[i] = std::clamp(x[i], 100, 4000);
      in.adc[i] = uint16_t(x[i]);
    }
    in.host_counter = uint32_t(k);
    core.step(in);
    seen.push_back({x[0], x[1], x[2], x[3]});
    const int n = c.slope_window;
    for (int i = 0; i < 4; ++i) {
      if (int(seen.size()) < n) {
        EXPECT_EQ(core.measured_speed()[i], 0.f);
        continue;
      }
      double st = 0, sx = 0, stt = 0, stx = 0;
      for (int j = 0; j < n; ++j) {
        const double t = double(j) / double(c.rate_hz);  // oldest first
        const double l = double(c.adc_l0[i]) + double(seen[seen.size() - size_t(n) + size_t(j)][i]) * double(c.adc_scale[i]);
        st += t, sx += l, stt += t * t, stx += t * l;
      }
      const double slope = (n * stx - st * sx) / (n * stt - st * st);
      ASSERT_NEAR(core.measured_speed()[i], slope, 1e-5 + 1e-4 * std::abs(slope)) << "step " << k << " link " << i;
    }
  }
  // and the mean over its window, as STATE reports it
  float mean[4];
  core.measured_mean(mean);
  for (int i = 0; i < 4; ++i) {
    double m = 0;
    for (int j = 0; j < c.speed_window; ++j) m += seen[seen.size() - 1 - size_t(j)][i];
    m = double(c.adc_l0[i]) + m / c.speed_window * double(c.adc_scale[i]);
    EXPECT_NEAR(mean[i], m, 2e-6) << i;
  }
}

TEST(Dcu, ARodThatCannotReachTheMovesEndIsAStall) {  // SAFETY(settle-time)
  // link 4 stops 1.5 mm short of the end: too little lag for the clock's hold, too little duty for the
  // duty's check; the settling time catches it
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  std::vector<Knot> p(400);  // from rest to rest (smoothstep): slow near the end
  for (size_t k = 0; k < p.size(); ++k) {
    const float a = float(k) / float(p.size() - 1), sa = a * a * (3 - 2 * a);
    for (int i = 0; i < 4; ++i) p[k][i] = kA[i] + (kB[i] - kA[i]) * sa;
  }
  ASSERT_EQ(b.begin(p), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  int k = 0;
  for (; k < 5000 && std::abs(b.l[3] - kB[3]) > 0.0015f; ++k) b.step(), b.feed();
  b.factor[3] = 0;
  float duty_max = 0;
  int since = 0;
  for (; since < 3000 && !(b.out.status & kFaultLatched); ++since) {
    b.step(), b.feed();
    duty_max = std::max(duty_max, b.out.duty[3]);
  }
  EXPECT_TRUE(b.out.status & kFaultStall);
  EXPECT_TRUE(b.out.status & (1u << (kFaultLinkShift + 3)));
  EXPECT_LT(duty_max, c.stall_duty);
  // the last knot comes some 0.2 s after the freeze, then settle_time
  EXPECT_GT(since, int(c.settle_time * c.rate_hz));
  EXPECT_LT(since, int((c.settle_time + 0.4f) * c.rate_hz));
  EXPECT_FALSE(b.out.status & kDone);
}

TEST(Dcu, AClockHeldByALaggingRodIsAStall) {  // SAFETY(stall-clock)
  // a low gain and a slow program keep the stuck rod's duty under the stall check's 0.3 (link 3's
  // feed-forward 0.15, its feedback at most 0.18, and the one falls as the other grows): only the
  // clock's hold can tell
  static Core<float> core;
  Config<float> c = config();
  c.kp = 2;
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  Bench b(core, c, kA);
  b.factor[2] = 0;
  b.step();
  ASSERT_EQ(b.begin(line(kA, far, 2000)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  float duty_max = 0;
  for (int k = 0; k < 5000 && !(b.out.status & kFaultLatched); ++k) {
    b.step(), b.feed();
    if (!(b.out.status & kFaultLatched)) duty_max = std::max(duty_max, b.out.duty[2]);
  }
  EXPECT_TRUE(b.out.status & kFaultStall);
  EXPECT_TRUE(b.out.status & (1u << (kFaultLinkShift + 2)));
  EXPECT_LT(duty_max, c.stall_duty);
  // and when: the trip comes hold_time after the clock stood, so half the hold_time trips it that much
  // sooner (within a few ticks)
  auto trip_tick = [&](float hold) {
    static Core<float> core2;
    Config<float> c2 = c;
    c2.hold_time = hold;
    Bench b2(core2, c2, kA);
    b2.factor[2] = 0;
    b2.step();
    EXPECT_EQ(b2.begin(line(kA, far, 2000)), Result::ok);
    EXPECT_EQ(b2.cmd(Op::start, b2.program), Result::ok);
    int k = 0;
    for (; k < 8000 && !(b2.out.status & kFaultLatched); ++k) b2.step(), b2.feed();
    return k;
  };
  const int full = trip_tick(0.5f), half = trip_tick(0.25f);
  EXPECT_NEAR((full - half) / c.rate_hz, 0.25, 0.005) << full << " and " << half << " ticks";
}

TEST(Dcu, ATripInTheMiddleOfAStepGivesSafeOutputsAtOnce) {  // SAFETY(safe-state)
  // link 4 stalls while links 1-3 are driven: in the step that trips, every duty is 0
  static Core<float> core;
  const Config<float> c = config();
  const Knot far{1.5f, 1.45f, 1.45f, 1.0f};
  Bench b(core, c, kA);
  b.factor[3] = 0;
  b.step();
  ASSERT_EQ(b.begin(line(kA, far, 1000)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  bool driven_before = false;
  for (int k = 0; k < 5000; ++k) {
    b.step();
    b.feed();
    if (b.out.status & kFaultLatched) break;
    driven_before = b.out.duty[0] > 0;
  }
  ASSERT_TRUE(b.out.status & kFaultStall);
  EXPECT_TRUE(b.out.status & (1u << (kFaultLinkShift + 3)));
  EXPECT_TRUE(driven_before);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f) << i;
}

TEST(Dcu, TheWatchdogTripsWhenTheHostFallsSilentWhateverTheState) {  // SAFETY(watchdog)
  static Core<float> core;
  const Config<float> c = config();
  {
    // before any frame it is not armed
    Bench b(core, c, kA);
    b.frames = false;
    for (int k = 0; k < 1000; ++k) b.step();
    EXPECT_FALSE(b.out.status & kFaultLatched);
  }
  for (bool running : {true, false}) {
    Bench b(core, c, kA);
    b.step();
    ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
    if (running) {
      ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
    }
    for (int k = 0; k < 50; ++k) b.step();
    b.frames = false;
    int k = 0;
    while (!(b.out.status & kFaultLatched) && k < 1000) b.step(), ++k;
    EXPECT_TRUE(b.out.status & kFaultWatchdog);
    EXPECT_EQ(k, static_cast<int>(c.watchdog_steps));
    EXPECT_EQ(core.program(), 0u);  // the program is discarded
  }
}

TEST(Dcu, AnEmergencyStopIsTheSafeStateAtOnce) {  // SAFETY(estop)
  static Core<float> core;
  Bench b(core, config(), kA);
  b.step();
  ASSERT_EQ(b.begin(line(kA, {1.5f, 1.45f, 1.45f, 1.0f}, 1000)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  ASSERT_EQ(b.cmd(Op::turntable, 0, 0, 1.0f), Result::ok);
  for (int k = 0; k < 500; ++k) b.step(), b.feed();
  ASSERT_GT(b.out.duty[0], 0.0f);
  ASSERT_EQ(b.cmd(Op::estop), Result::ok);
  b.step();
  EXPECT_TRUE(b.out.status & kFaultEstop);
  EXPECT_TRUE(b.out.status & kFaultLatched);
  EXPECT_TRUE(b.out.turntable_halt);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::fault);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.5f), Result::fault);
  // cleared: idle, braked, the program gone, the turntable halted until commanded
  ASSERT_EQ(b.cmd(Op::clear), Result::ok);
  b.step();
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_TRUE(b.out.turntable_halt);
  EXPECT_EQ(core.program(), 0u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.0f);
}

TEST(Dcu, TheTurntableTargetStaysWithinItsLimits) {  // SAFETY(turntable-range)
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  b.step();
  EXPECT_TRUE(b.out.turntable_halt);  // nothing moves until commanded
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, c.turntable_max + 0.01f), Result::range);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, c.turntable_min - 0.01f), Result::range);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 1e30f), Result::range);
  b.step();
  EXPECT_TRUE(b.out.turntable_halt);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, c.turntable_max), Result::ok);
  b.step();
  EXPECT_FALSE(b.out.turntable_halt);
  EXPECT_EQ(b.out.turntable_target, c.turntable_max);
}

TEST(Dcu, ATurntableFaultStopsACommandedTurntableOrAProgram) {  // SAFETY(turntable-fault)
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  auto faulty = [&] {
    Inputs<float> in = b.inputs();
    in.turntable_fault = true;
    return b.step(in);
  };
  // a fault while the turntable stands uncommanded and nothing runs: reported, not latched; but nothing
  // may start until it goes
  faulty();
  EXPECT_TRUE(b.out.status & kTurntableFault);
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.3f), Result::fault);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::fault);
  b.step();
  EXPECT_FALSE(b.out.status & kTurntableFault);
  // a program running: the fault latches the safe state at once
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 100; ++k) b.step(), b.feed();
  ASSERT_TRUE(b.out.status & kRunning);
  faulty();
  EXPECT_TRUE(b.out.status & kFaultTurntable);
  EXPECT_TRUE(b.out.status & kFaultLatched);
  EXPECT_FALSE(b.out.status & kRunning);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.f);
  EXPECT_TRUE(b.out.turntable_halt);
  // cleared, the turntable commanded: a fault then latches too, with no program
  b.step();
  ASSERT_EQ(b.cmd(Op::clear), Result::ok);
  b.step();
  ASSERT_EQ(b.cmd(Op::turntable, 0, 0, 0.3f), Result::ok);
  b.step();
  EXPECT_FALSE(b.out.turntable_halt);
  faulty();
  EXPECT_TRUE(b.out.status & kFaultTurntable);
  EXPECT_TRUE(b.out.turntable_halt);
}

TEST(Dcu, AProgramPastTheLimitsIsRefusedKnotByKnot) {  // SAFETY(knot-limits) SAFETY(knot-speed)
  // two programs a planner should never make: one that ends 1 mm into link 1's last 2 mm, one that
  // asks for 0.1 m/s
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  b.step();
  Knot e = kA;
  e[0] = c.l_max[0] - c.soft_margin + 0.001f;
  ASSERT_EQ(b.begin(line(kA, e, 2000)), Result::ok);
  // the knots are taken up to the soft limit and no further
  EXPECT_EQ(b.feed(), Result::full);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  Result r = Result::ok;
  for (int k = 0; k < 20000 && r != Result::limits; ++k) {
    b.step();
    r = b.feed();
  }
  EXPECT_EQ(r, Result::limits);
  Knot fast = kA;
  fast[1] += 0.1f * 0.005f * 100;  // 0.1 m/s over 100 knots
  static Core<float> core2;
  Bench d(core2, c, kA);
  d.step();
  ASSERT_EQ(d.cmd(Op::begin, 1, 5), Result::ok);
  auto p = line(kA, fast, 101);
  EXPECT_EQ(core2.append_knots(1, 0, p[0].data(), 32, false), Result::speed);
  EXPECT_EQ(core2.next_knot(), 0u);
  // the slack is 1 %: 5 % over the limit is refused, the limit itself taken
  for (const float over : {1.05f, 0.999f}) {
    static Core<float> core3;
    Bench e3(core3, c, kA);
    e3.step();
    ASSERT_EQ(e3.cmd(Op::begin, 1, 5), Result::ok);
    Knot end = kA;
    end[1] += over * c.v_limit * 0.005f * 100;  // 100 segments of 5 ticks
    auto q = line(kA, end, 101);
    EXPECT_EQ(core3.append_knots(1, 0, q[0].data(), 32, false), over > 1 ? Result::speed : Result::ok) << over << " x the limit";
  }
}

TEST(Dcu, NothingOutsideTheLimitsWhateverTheInputs) {
  // random readings, fault lines, counters and commands: every output stays within its limits
  static Core<float> core;
  const Config<float> c = config();
  ASSERT_TRUE(core.init(c));
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> adc(0, 4095), coin(0, 999);
  std::uniform_real_distribution<float> ang(-10, 10), len(0.5f, 2.0f);
  int trips = 0, running = 0, leased = 0;
  uint32_t prog = 0, next = 0;
  for (int k = 0; k < 200000; ++k) {
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) {
      in.adc[i] = static_cast<uint16_t>(coin(rng) < 999 || k % 7 ? 2000 + (adc(rng) & 7) : adc(rng));
      in.diag_fault[i] = coin(rng) == 0 && k % 5 == 0;
    }
    in.host_counter = static_cast<uint32_t>(coin(rng) < 998 ? k : 0);
    in.turntable_angle = ang(rng);
    const int x = coin(rng);
    Command<float> cmd;
    cmd.op = static_cast<Op>(x == 39 ? 42 : 1 + x % 11);  // 11: LEASE; 42: an unknown op
    cmd.program = x % 3 ? prog : uint32_t(x);
    // (the longest lease: programs run under it, and it lapses)
    cmd.knot_ticks = static_cast<uint16_t>(cmd.op == Op::lease ? 1000 : x % 7);
    cmd.value = ang(rng);
    if (x < 40) {
      if (core.command(cmd) == Result::ok && cmd.op == Op::begin) prog = cmd.program, next = 0;
    }
    if (x % 50 == 0) {
      float kn[8];
      for (int j = 0; j < 8; ++j) kn[j] = x % 100 == 0 ? len(rng) : c.adc_l0[j % 4] + 2003 * c.adc_scale[j % 4];
      if (core.append_knots(prog, next, kn, 2, coin(rng) < 100) == Result::ok) next += 2;
    }
    const Outputs<float> out = core.step(in);
    trips += (out.status & kFaultLatched) != 0;
    running += (out.status & kRunning) != 0;
    leased += (out.status & kLeased) != 0;
    ASSERT_GE(out.turntable_target, c.turntable_min);
    ASSERT_LE(out.turntable_target, c.turntable_max);
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(out.duty[i] >= 0 && out.duty[i] <= 1);
      ASSERT_FALSE(out.in_a[i] && out.in_b[i]);
      const float l = c.adc_l0[i] + in.adc[i] * c.adc_scale[i];
      if (out.in_a[i] && out.duty[i] > 0) {
        ASSERT_LT(l, c.l_max[i] - c.soft_margin);
      }
      if (out.in_b[i] && out.duty[i] > 0) {
        ASSERT_GT(l, c.l_min[i] + c.soft_margin);
      }
      if (out.status & kFaultLatched) {
        ASSERT_EQ(out.duty[i], 0.0f);
      }
      ASSERT_LE(out.duty[i] * c.v_nominal, c.v_limit * 1.000001f);
    }
  }
  EXPECT_GT(trips, 1000);  // the random inputs do trip it, often
  EXPECT_GT(running, 1000);  // and programs ran
  EXPECT_GT(leased, 1000);   // some under a lease (its lapse: ALeaseNotRenewedStopsTheProgramAtRestWithoutAFault)
}

TEST(Dcu, AReleasedUnitWaitsForTheNextHostWithoutTripping) {
  static Core<float> core;
  Bench b(core, config(), kA);
  for (int k = 0; k < 20; ++k) b.step();  // armed
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  EXPECT_EQ(b.cmd(Op::release), Result::state);  // not while a program runs
  ASSERT_EQ(b.cmd(Op::stop), Result::ok);
  for (int k = 0; k < 400; ++k) b.step();
  ASSERT_FALSE(b.out.status & kRunning);
  ASSERT_EQ(b.cmd(Op::release), Result::ok);
  b.step();  // the frame that carried the release still counts
  b.frames = false;
  for (int k = 0; k < 1000; ++k) b.step();
  EXPECT_FALSE(b.out.status & kFaultLatched);
  // the next host's first frame arms it again
  b.frames = true;
  b.step();
  b.frames = false;
  for (int k = 0; k < 200; ++k) b.step();
  EXPECT_TRUE(b.out.status & kFaultWatchdog);
}

// A re-target's splice: knots from `first` on replaced ahead of the clock, the reference continuous
// across it, the move ending at the splice's end; the DCU's epoch counts it, and knots sent before it
// (of the old epoch) are stale.
TEST(Dcu, ASpliceReplacesTheKnotsAheadOfTheClockAndTheMoveEndsAtItsEnd) {  // SAFETY(knot-epoch)
  static Core<float> core;
  Bench b(core, config(), kA);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 300; ++k) b.step(), b.feed();
  const uint32_t tail = core.tail_knot(), head = core.next_knot();
  ASSERT_GT(tail, 40u);
  ASSERT_GT(head, tail + 40);
  // from knot first on: on to kC, a few millimetres off, from the old knot there
  const uint32_t first = tail + 20;
  const Knot kC{b.prog[first][0] + 0.004f, b.prog[first][1] - 0.004f, b.prog[first][2] + 0.003f, b.prog[first][3] + 0.002f};
  const auto q = line(b.prog[first], kC, 32);
  EXPECT_EQ(core.epoch(), 0);
  EXPECT_EQ(core.append_knots(b.program, first, q[0].data(), 32, true, 1, true), Result::ok);
  EXPECT_EQ(core.epoch(), 1);
  EXPECT_EQ(core.next_knot(), first + 32);
  // again (its answer lost): taken already, nothing changed
  EXPECT_EQ(core.append_knots(b.program, first, q[0].data(), 32, true, 1, true), Result::ok);
  EXPECT_EQ(core.next_knot(), first + 32);
  // knots of the old epoch, sent before it: stale, nothing taken
  EXPECT_EQ(core.append_knots(b.program, first + 32, b.prog[first + 32].data(), 8, false, 0), Result::stale);
  EXPECT_EQ(core.next_knot(), first + 32);
  // a splice that skips an epoch: stale
  EXPECT_EQ(core.append_knots(b.program, first + 10, q[10].data(), 4, true, 3, true), Result::stale);
  // the reference: no jump anywhere (a knot's step at most), and the move ends at kC
  float prev[4];
  for (int i = 0; i < 4; ++i) prev[i] = b.out.reference[i];
  float jump = 0;
  for (int k = 0; k < 20000; ++k) {
    b.step();
    for (int i = 0; i < 4; ++i) jump = std::max(jump, std::abs(b.out.reference[i] - prev[i])), prev[i] = b.out.reference[i];
    if ((b.out.status & kDone) && !(b.out.status & kRunning)) break;
  }
  EXPECT_TRUE(b.out.status & kDone);
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_LT(jump, 0.05f * 5e-3f * 1.01f);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(b.l[i], kC[i], 1e-3) << i;
}

// A splice is taken only ahead of the clock: where the clock has reached the knot before its first, or
// reaches it while the chunk is being checked, it is late, and nothing of it is taken: the move runs
// on to its old end.
TEST(Dcu, ASpliceTheClockHasReachedIsLateAndChangesNothing) {  // SAFETY(splice-late)
  static Core<float> core;
  Bench b(core, config(), kA);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 300; ++k) b.step(), b.feed();
  uint32_t tail = core.tail_knot();
  const uint32_t head = core.next_knot();
  const Knot kC{b.prog[tail][0] + 0.004f, b.prog[tail][1] - 0.004f, b.prog[tail][2] + 0.003f, b.prog[tail][3] + 0.002f};
  auto q = line(b.prog[tail + 1], kC, 32);
  EXPECT_EQ(core.append_knots(b.program, tail + 1, q[0].data(), 32, true, 1, true), Result::late);
  EXPECT_EQ(core.epoch(), 0);
  EXPECT_EQ(core.next_knot(), head);
  // taken at a knot ahead, checked a few knots a step while the clock comes on to it
  tail = core.tail_knot();
  const uint32_t first = tail + 3;
  q = line(b.prog[first], kC, 32);
  bool done = false;
  ASSERT_EQ(core.take_knots(b.program, first, q[0].data(), 32, true, &done, 1, true), Result::ok);
  Result r = Result::ok;
  while (r == Result::ok && !done) {
    for (int k = 0; k < 6; ++k) b.step();
    r = core.feed_knots(2, &done);
  }
  EXPECT_EQ(r, Result::late);
  EXPECT_EQ(core.epoch(), 0);
  EXPECT_EQ(core.next_knot(), head);
  b.run(20000);
  EXPECT_TRUE(b.out.status & kDone);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(b.l[i], kB[i], 1e-3) << i;
}

// A splice is checked as any knots are (the knot before its first counts as the previous one), and is
// refused while the move stops or has ended.
TEST(Dcu, ASpliceIsCheckedLikeAnyKnotsAndNotTakenWhileStopping) {
  static Core<float> core;
  Bench b(core, config(), kA);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  for (int k = 0; k < 300; ++k) b.step(), b.feed();
  const uint32_t first = core.tail_knot() + 20, head = core.next_knot();
  Knot far = b.prog[first];
  far[1] += 0.01f;  // a step no rod makes in one knot
  std::vector<Knot> q(4, far);
  EXPECT_EQ(core.append_knots(b.program, first, q[0].data(), 4, true, 1, true), Result::speed);
  EXPECT_EQ(core.next_knot(), head);
  EXPECT_EQ(core.epoch(), 0);
  // not finite, or far out: refused, nothing taken
  for (const float bad : {std::nanf(""), std::numeric_limits<float>::infinity(), 1e30f}) {
    std::vector<Knot> z = line(b.prog[first], b.prog[first + 4], 4);
    z[2][3] = bad;
    EXPECT_NE(core.append_knots(b.program, first, z[0].data(), 4, true, 1, true), Result::ok) << bad;
    EXPECT_EQ(core.next_knot(), head);
    EXPECT_EQ(core.epoch(), 0);
  }
  ASSERT_EQ(b.cmd(Op::stop), Result::ok);
  q = line(b.prog[first], b.prog[first + 8], 8);
  EXPECT_EQ(core.append_knots(b.program, first, q[0].data(), 8, true, 1, true), Result::state);
  b.run(20000);
  EXPECT_EQ(core.append_knots(b.program, 1, q[0].data(), 8, true, 1, true), Result::program);  // (discarded)
}

// The splice's bound, knot by knot: with the clock in knot first - 2 it is taken; in knot first - 1 (the
// segment it interpolates ends at first) it is late. (A bound one knot looser fails the second.)
TEST(Dcu, ASpliceIsTakenUpToTheKnotBeforeItsFirstAndNoFurther) {  // SAFETY(splice-late)
  for (const uint32_t behind : {2u, 1u}) {
    static Core<float> core;
    Bench b(core, config(), kA);
    ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
    ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
    for (int k = 0; k < 300; ++k) b.step(), b.feed();
    const uint32_t first = core.tail_knot() + 4;
    const Knot kC{b.prog[first][0] + 0.004f, b.prog[first][1] - 0.004f, b.prog[first][2] + 0.003f, b.prog[first][3] + 0.002f};
    const auto q = line(b.prog[first], kC, 32);
    bool done = false;
    ASSERT_EQ(core.take_knots(b.program, first, q[0].data(), 32, true, &done, 1, true), Result::ok);
    for (int k = 0; k < 100 && core.tail_knot() < first - behind; ++k) b.step();
    ASSERT_EQ(core.tail_knot(), first - behind);
    const Result r = core.feed_knots(kMaxChunk, &done);
    EXPECT_EQ(r, behind == 2 ? Result::ok : Result::late) << "the clock in knot first - " << behind;
    EXPECT_EQ(core.epoch(), behind == 2 ? 1 : 0);
  }
}

// ---------------------------------------------------------------------------------------------------
// The turntable's homing (COMMAND op HOME): the core takes the request, hands it to the turntable's
// controller through its outputs, and follows the controller's homing state in its inputs

namespace {
// the controller's side, as the unit gives it: its homing state and the last HOME it took
struct Controller {
  Homing state = Homing::not_homed;
  uint32_t taken = 0;
  Inputs<float> with(Inputs<float> in) const {
    in.turntable_homing = uint8_t(state);
    in.turntable_home_taken = taken;
    return in;
  }
};
Homing homing_bits(uint32_t status) { return static_cast<Homing>((status & kHomingMask) >> kHomingShift); }
Config<float> homing_config() {
  Config<float> c = config();
  c.home_required = true;
  c.home_switch_speed = 0.1f, c.home_zero_speed = 0.02f;
  return c;
}
}  // namespace

TEST(Dcu, HomeIsCheckedWholeBeforeItIsTaken) {
  static Core<float> core;
  const Config<float> c = homing_config();
  Bench b(core, c, kA);
  Controller tt;
  // a unit whose turntable cannot home (no controller: the inputs' none): refused state
  b.step();
  EXPECT_EQ(homing_bits(b.out.status), Homing::none);
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, 0), Result::state);
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(homing_bits(b.out.status), Homing::not_homed);
  // a method the unit does not know, a time-out of 0, an angle not finite or off the range
  EXPECT_EQ(b.cmd(Op::home, 1000, 0, 0), Result::value);
  EXPECT_EQ(b.cmd(Op::home, 1000, 24, 0), Result::value);
  EXPECT_EQ(b.cmd(Op::home, 0, kHomeCurrent, 0), Result::value);
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, std::numeric_limits<float>::quiet_NaN()), Result::value);
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, c.turntable_max + 0.01f), Result::range);
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, c.turntable_min - 0.01f), Result::range);
  // a switch method without the configuration's speeds
  {
    static Core<float> slow;
    Config<float> c0 = homing_config();
    c0.home_switch_speed = 0;
    Bench b0(slow, c0, kA);
    b0.step(tt.with(b0.inputs()));
    EXPECT_EQ(b0.cmd(Op::home, 1000, kHomeSwitchPositive, 0), Result::value);
    EXPECT_EQ(b0.cmd(Op::home, 1000, kHomeCurrent, 0), Result::ok);  // (no motion: needs no speed)
  }
  // nothing of a refused HOME was taken
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.out.turntable_home, 0u);
  EXPECT_FALSE(b.out.turntable_homing);
  EXPECT_TRUE(b.out.turntable_halt);
  // a program running: refused state; a fault latched: refused fault
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, 0), Result::state);
  ASSERT_EQ(b.cmd(Op::estop), Result::ok);
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, 0), Result::fault);
  // the controller in fault: refused fault
  ASSERT_EQ(b.cmd(Op::clear), Result::ok);
  Inputs<float> in = tt.with(b.inputs());
  in.turntable_fault = true;
  b.step(in);
  EXPECT_EQ(b.cmd(Op::home, 1000, kHomeCurrent, 0), Result::fault);
}

TEST(Dcu, AHomingIsHandedToTheControllerAndEndsWhenItSaysSo) {
  static Core<float> core;
  const Config<float> c = homing_config();
  Bench b(core, c, kA);
  Controller tt;
  tt.state = Homing::homed, tt.taken = 0;  // (homed before: a new HOME must not end on that old state)
  b.step(tt.with(b.inputs()));
  ASSERT_EQ(b.cmd(Op::home, 5000, kHomeSwitchNegative, 0.25f), Result::ok);
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.out.turntable_home, 1u);
  EXPECT_TRUE(b.out.turntable_homing);
  EXPECT_FALSE(b.out.turntable_halt);  // (a halt would keep the controller from homing)
  EXPECT_EQ(b.out.home_method, kHomeSwitchNegative);
  EXPECT_EQ(b.out.home_timeout_ticks, 5000u);
  EXPECT_EQ(b.out.home_offset, 0.25f);
  EXPECT_EQ(homing_bits(b.out.status), Homing::homing);
  // not yet taken by the controller: the old homed state does not end it
  for (int k = 0; k < 5; ++k) b.step(tt.with(b.inputs()));
  EXPECT_TRUE(b.out.turntable_homing);
  // while it homes: another HOME, a TURNTABLE and a START are refused state
  tt.taken = 1, tt.state = Homing::homing;
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.cmd(Op::home, 5000, kHomeCurrent, 0), Result::state);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.1f), Result::state);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::state);
  // a reconfiguration waits for it too
  EXPECT_EQ(core.reconfigure(c), Result::state);
  // the controller done: the core stands the turntable (halt) until a TURNTABLE means a target
  tt.state = Homing::homed;
  b.step(tt.with(b.inputs()));
  EXPECT_FALSE(b.out.turntable_homing);
  EXPECT_TRUE(b.out.turntable_halt);
  EXPECT_EQ(homing_bits(b.out.status), Homing::homed);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::ok);
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.1f), Result::ok);
  b.step(tt.with(b.inputs()));
  EXPECT_FALSE(b.out.turntable_halt);
  EXPECT_EQ(b.out.turntable_target, 0.1f);
}

TEST(Dcu, ATurntableThatMustBeHomedRefusesTargetsUntilItIs) {  // SAFETY(turntable-unhomed)
  static Core<float> core;
  Config<float> c = homing_config();
  Bench b(core, c, kA);
  Controller tt;
  for (Homing h : {Homing::none, Homing::not_homed, Homing::error, Homing::timed_out, Homing::aborted}) {
    tt.state = h;
    b.step(tt.with(b.inputs()));
    EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.1f), Result::unhomed) << homing_name(h);
    b.step(tt.with(b.inputs()));
    EXPECT_TRUE(b.out.turntable_halt) << homing_name(h);
  }
  tt.state = Homing::homed;
  b.step(tt.with(b.inputs()));
  EXPECT_EQ(b.cmd(Op::turntable, 0, 0, 0.1f), Result::ok);
  // not required: taken whatever the homing
  static Core<float> free_core;
  c.home_required = false;
  Bench f(free_core, c, kA);
  tt.state = Homing::not_homed;
  f.step(tt.with(f.inputs()));
  EXPECT_EQ(f.cmd(Op::turntable, 0, 0, 0.1f), Result::ok);
}

TEST(Dcu, StopReleaseAndFaultsInterruptAHoming) {  // SAFETY(turntable-homing)
  static Core<float> core;
  const Config<float> c = homing_config();
  Controller tt;
  for (int how = 0; how < 4; ++how) {
    Bench b(core, c, kA);
    tt = Controller{};
    b.step(tt.with(b.inputs()));
    ASSERT_EQ(b.cmd(Op::home, 5000, kHomeSwitchPositive, 0), Result::ok) << how;
    b.step(tt.with(b.inputs()));
    ASSERT_EQ(b.out.turntable_home, 1u) << how;
    tt.taken = 1, tt.state = Homing::homing;
    b.step(tt.with(b.inputs()));
    ASSERT_FALSE(b.out.turntable_halt) << how;
    Inputs<float> in = tt.with(b.inputs());
    if (how == 0) ASSERT_EQ(b.cmd(Op::stop), Result::ok);
    if (how == 1) ASSERT_EQ(b.cmd(Op::release), Result::ok);
    if (how == 2) ASSERT_EQ(b.cmd(Op::estop), Result::ok);
    if (how == 3) in.turntable_fault = true;  // the controller in fault while it homes: latched
    b.step(in);
    EXPECT_TRUE(b.out.turntable_halt) << how;
    EXPECT_FALSE(b.out.turntable_homing) << how;
    if (how == 3) EXPECT_TRUE(b.out.status & kFaultTurntable);
    // the halt stays while the controller winds up its homing (it reports it ended, aborted)
    tt.state = Homing::aborted;
    b.step(tt.with(b.inputs()));
    EXPECT_TRUE(b.out.turntable_halt) << how;
    EXPECT_EQ(homing_bits(b.out.status), Homing::aborted) << how;
  }
}

// ---------------------------------------------------------------------------------------------------
// A rod's end search (COMMAND op SEEK): one rod at a low duty past its soft limits to its mechanical end,
// found where it stalls; or back inside the soft limits

namespace {
Seek seek_bits(uint32_t status) { return static_cast<Seek>((status & kSeekMask) >> kSeekShift); }
Knot core_lengths(const Core<float>& k) { return Knot{k.measured()[0], k.measured()[1], k.measured()[2], k.measured()[3]}; }
}  // namespace

TEST(Dcu, SeekIsCheckedWholeBeforeItIsTaken) {  // SAFETY(seek-duty) SAFETY(seek-idle) SAFETY(seek-inward)
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  b.step();
  EXPECT_EQ(b.cmd(Op::seek, 1000, 0, -0.1f), Result::value);  // link 0
  EXPECT_EQ(b.cmd(Op::seek, 1000, 5, -0.1f), Result::value);  // link 5
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1 | (2 << 8), -0.1f), Result::value);  // a mode not defined
  EXPECT_EQ(b.cmd(Op::seek, 0, 1, -0.1f), Result::value);      // no time-out
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, 0.0f), Result::value);    // no duty
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, std::numeric_limits<float>::quiet_NaN()), Result::value);
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, -0.26f), Result::range);  // above kSeekDutyMax
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, 0.26f), Result::range);
  EXPECT_EQ(b.cmd(Op::seek, kSeekTicksMax + 1, 1, 0.1f), Result::range);
  // back inside, but outwards (the rod is mid-range: its middle is... below it for link 2 at 1.5 m)
  EXPECT_EQ(b.cmd(Op::seek, 1000, 2 | kSeekInside, 0.1f), Result::value);
  b.step();
  EXPECT_EQ(seek_bits(b.out.status), Seek::none);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.f);
  // while a program runs: state; while one seeks: state (and START, HOME, a reconfiguration too)
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.step();
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, -0.1f), Result::state);
  ASSERT_EQ(b.cmd(Op::stop), Result::ok);
  for (int k = 0; k < 400; ++k) b.step();
  ASSERT_FALSE(b.out.status & kRunning);
  ASSERT_EQ(b.cmd(Op::seek, 5000, 1, -0.1f), Result::ok);
  EXPECT_EQ(seek_bits(core.status()), Seek::seeking);  // (what its ACK gives)
  b.step();
  EXPECT_EQ(seek_bits(b.out.status), Seek::seeking);
  EXPECT_EQ(b.cmd(Op::seek, 1000, 2, -0.1f), Result::state);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  EXPECT_EQ(b.cmd(Op::start, b.program), Result::state);
  EXPECT_EQ(core.reconfigure(c), Result::state);
  // a fault latched: fault
  ASSERT_EQ(b.cmd(Op::estop), Result::ok);
  b.step();
  EXPECT_EQ(b.cmd(Op::seek, 1000, 1, -0.1f), Result::fault);
}

TEST(Dcu, ASeekDrivesOneRodPastItsSoftLimitToItsEndAndBackInside) {  // SAFETY(seek-speed)
  static Core<float> core;
  const Config<float> c = config();
  Knot at = kA;
  at[0] = c.l_min[0] + 0.004f;  // rod 1 4 mm from its range's end, 2 mm inside its soft limit
  Bench b(core, c, at);
  b.stop_lo[0] = c.l_min[0] - 0.001f;  // its true end 1 mm past the range (a sensor map 1 mm off)
  b.step();
  ASSERT_EQ(b.cmd(Op::seek, 20000, 1, -0.2f), Result::ok);
  const Knot others{b.l[0], b.l[1], b.l[2], b.l[3]};
  int k = 0, at_end = -1;
  float duty_max = 0;
  for (; k < 20000; ++k) {
    b.step();
    duty_max = std::max(duty_max, b.out.duty[0]);
    for (int i = 1; i < 4; ++i) ASSERT_EQ(b.out.duty[i], 0.f) << "rod " << i + 1 << " driven at tick " << k;
    if (at_end < 0 && b.l[0] <= b.stop_lo[0]) at_end = k;
    if (seek_bits(b.out.status) != Seek::seeking) break;
  }
  ASSERT_EQ(seek_bits(b.out.status), Seek::reached);
  EXPECT_FALSE(b.out.status & kFaultLatched);
  EXPECT_NEAR(duty_max, 0.2f, 1e-6);
  // past the soft limit (2 mm inside the range) to the end, 5 mm of travel at 0.2 x 65 mm/s: 0.38 s
  ASSERT_GE(at_end, 0);
  EXPECT_NEAR(at_end, 0.005 / (0.2 * 0.065) * 1000, 20);
  // it stood there: found within the slope window and the stall time of arriving (32 + 50 ticks, and the
  // leaky count's ramp)
  EXPECT_GT(k - at_end, 40);
  EXPECT_LT(k - at_end, 200);
  EXPECT_EQ(b.l[0], b.stop_lo[0]);
  for (int j = 0; j < 50; ++j) b.step();
  EXPECT_EQ(b.out.duty[0], 0.f);
  EXPECT_FALSE(b.out.in_a[0] || b.out.in_b[0]);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(b.l[i], others[i]);
  // back inside: towards the middle, until it is inside the soft limits by done_tolerance, then braked
  ASSERT_EQ(b.cmd(Op::seek, 20000, 1 | kSeekInside, 0.2f), Result::ok);
  b.step();
  for (k = 0; k < 20000 && seek_bits(b.out.status) == Seek::seeking; ++k) b.step();
  ASSERT_EQ(seek_bits(b.out.status), Seek::reached);
  EXPECT_GE(b.l[0], c.l_min[0] + c.soft_margin + c.done_tolerance - c.adc_scale[0]);  // (to a count)
  EXPECT_LT(b.l[0], c.l_min[0] + c.soft_margin + c.done_tolerance + 0.0005f);
  b.step();
  EXPECT_EQ(b.out.duty[0], 0.f);
  // the other way, to the extend end: also past its soft limit
  static Core<float> core2;
  Knot hi = kA;
  hi[3] = c.l_max[3] - 0.003f;
  Bench e(core2, c, hi);
  e.stop_hi[3] = c.l_max[3] + 0.002f;
  e.step();
  ASSERT_EQ(e.cmd(Op::seek, 20000, 4, 0.15f), Result::ok);
  e.step();
  for (k = 0; k < 20000 && seek_bits(e.out.status) == Seek::seeking; ++k) e.step();
  EXPECT_EQ(seek_bits(e.out.status), Seek::reached);
  EXPECT_EQ(e.l[3], e.stop_hi[3]);
  // the speed limit holds for the seeking rod too: a duty of 0.25 is 16 mm/s, the limit here 10 mm/s
  static Core<float> core3;
  Config<float> slow = c;
  slow.v_limit = 0.01f;
  slow.stall_duty = 0.1f;
  Bench v(core3, slow, kA);
  v.step();
  ASSERT_EQ(v.cmd(Op::seek, 2000, 2, 0.25f), Result::ok);
  for (k = 0; k < 100; ++k) {
    v.step();
    ASSERT_LE(v.out.duty[1], 0.01f / slow.v_nominal + 1e-6f) << k;
  }
  EXPECT_GT(v.out.duty[1], 0.f);
}

TEST(Dcu, ASeekEndsAtItsTimeOutAndOnStopReleaseAndFaults) {  // SAFETY(seek-timeout) SAFETY(seek-stop) SAFETY(seek-release) SAFETY(seek-fault)
  static Core<float> core;
  const Config<float> c = config();
  for (int how = 0; how < 4; ++how) {
    Bench b(core, c, kA);
    b.step();
    ASSERT_EQ(b.cmd(Op::seek, 300, 2, 0.1f), Result::ok);  // 0.3 s: a rod that never stalls
    for (int k = 0; k < 100; ++k) b.step();
    ASSERT_EQ(seek_bits(b.out.status), Seek::seeking);
    ASSERT_GT(b.out.duty[1], 0.f);
    if (how == 1) ASSERT_EQ(b.cmd(Op::stop), Result::ok);
    if (how == 2) ASSERT_EQ(b.cmd(Op::release), Result::ok);
    if (how == 3) ASSERT_EQ(b.cmd(Op::estop), Result::ok);
    int k = 0;
    for (; k < 1000 && seek_bits(b.out.status) == Seek::seeking; ++k) b.step();
    EXPECT_EQ(seek_bits(b.out.status), Seek::ended) << how;
    if (how == 0) EXPECT_NEAR(k, 200, 2);  // its 300 ticks
    else EXPECT_LE(k, 1);
    b.step();
    EXPECT_EQ(b.out.duty[1], 0.f) << how;
  }
}

// Outputs::seek_link names the rod an end search drives as the core's API numbers a link: 1..4, and 0 when
// none is driven (no search, or one that ended)
TEST(Dcu, SeekLinkNumbersTheSeekingRodOneToFourAndZeroForNone) {
  static Core<float> core;
  const Config<float> c = config();
  for (int link = 1; link <= 4; ++link) {
    Bench b(core, c, kA);
    b.step();
    EXPECT_EQ(b.out.seek_link, 0) << "no end search yet";
    ASSERT_EQ(b.cmd(Op::seek, 300, uint16_t(link), 0.1f), Result::ok);
    for (int k = 0; k < 50; ++k) {
      b.step();
      ASSERT_EQ(seek_bits(b.out.status), Seek::seeking) << link;
      ASSERT_EQ(b.out.seek_link, link) << "tick " << k;
    }
    // (the rod the search drives is the one seek_link names)
    for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i] > 0, i + 1 == link) << "link " << link << ", rod " << i + 1;
    ASSERT_EQ(b.cmd(Op::stop), Result::ok);
    b.step();
    EXPECT_EQ(seek_bits(b.out.status), Seek::ended);
    EXPECT_EQ(b.out.seek_link, 0) << "the search of link " << link << " ended";
  }
  // unconfigured: the safe state's outputs, no rod driven
  static Core<float> idle;
  EXPECT_EQ(idle.step(Inputs<float>{}).seek_link, 0);
}

TEST(Dcu, TheSeekingRodMayReadPastTheBandButNotAnOpenWire) {  // SAFETY(sensor-band)
  static Core<float> core;
  const Config<float> c = config();
  auto length_at = [&](int i, float counts) { return c.adc_l0[i] + counts * c.adc_scale[i]; };
  Knot at = kA;
  at[0] = length_at(0, 45);  // in the band (40 ..), its end below it, at count 20
  Bench b(core, c, at);
  b.stop_lo[0] = length_at(0, 20);
  b.step();
  ASSERT_FALSE(b.out.status & kFaultLatched);
  ASSERT_EQ(b.cmd(Op::seek, 5000, 1, -0.1f), Result::ok);
  b.step();
  int k = 0;
  for (; k < 5000 && seek_bits(b.out.status) == Seek::seeking; ++k) b.step();
  ASSERT_EQ(seek_bits(b.out.status), Seek::reached);
  EXPECT_FALSE(b.out.status & kFaultLatched) << "the rod at count 20, past the band, while it seeks and after";
  for (k = 0; k < 100; ++k) b.step();
  EXPECT_FALSE(b.out.status & kFaultLatched);
  // another rod past its band: a fault as ever
  {
    static Core<float> other;
    Bench o(other, c, at);
    o.stop_lo[0] = length_at(0, 20);
    o.step();
    ASSERT_EQ(o.cmd(Op::seek, 5000, 1, -0.1f), Result::ok);
    Inputs<float> in = o.inputs();
    in.adc[1] = uint16_t(c.adc_valid_min - 1);
    o.l[1] = length_at(1, float(c.adc_valid_min - 1));
    o.step(in);
    EXPECT_TRUE(o.out.status & kFaultSensor);
    EXPECT_TRUE(o.out.status & (1u << (kFaultLinkShift + 1)));
  }
  // the seeking rod's wiper open (reading near 0): a fault
  Inputs<float> in = b.inputs();
  in.adc[0] = 3;
  b.step(in);
  EXPECT_TRUE(b.out.status & kFaultSensor);
  EXPECT_TRUE(b.out.status & (1u << kFaultLinkShift));
  // once a program starts, the rod's band is the configured one again: the rod seeks its end past the
  // band, comes back inside, a program starts, and a reading past the band is a fault (the jump rule
  // widened here so that only the band can trip)
  static Core<float> again;
  Config<float> cj = c;
  cj.jump_max = 0.02f;
  Bench p(again, cj, at);
  p.stop_lo[0] = length_at(0, 20);
  p.step();
  ASSERT_EQ(p.cmd(Op::seek, 5000, 1, -0.1f), Result::ok);
  p.step();
  for (k = 0; k < 5000 && seek_bits(p.out.status) == Seek::seeking; ++k) p.step();
  ASSERT_EQ(seek_bits(p.out.status), Seek::reached);
  ASSERT_EQ(p.cmd(Op::seek, 5000, 1 | kSeekInside, 0.1f), Result::ok);
  p.step();
  for (k = 0; k < 5000 && seek_bits(p.out.status) == Seek::seeking; ++k) p.step();
  ASSERT_EQ(seek_bits(p.out.status), Seek::reached);
  ASSERT_FALSE(p.out.status & kFaultLatched);
  const Knot here = core_lengths(again);
  Knot there = here;
  there[0] += 0.02f;
  ASSERT_EQ(p.begin(line(here, there, 400)), Result::ok);
  ASSERT_EQ(p.cmd(Op::start, p.program), Result::ok);
  p.step();
  ASSERT_FALSE(p.out.status & kFaultLatched);
  Inputs<float> pin = p.inputs();
  pin.adc[0] = uint16_t(c.adc_valid_min - 1);
  p.step(pin);
  EXPECT_TRUE(p.out.status & kFaultSensor);
}

TEST(Dcu, ASeekAfterAMoveLeavesNoRodServoedToTheMovesEnd) {  // SAFETY(seek-discards)
  static Core<float> core;
  const Config<float> c = config();
  Bench b(core, c, kA);
  ASSERT_EQ(b.begin(line(kA, kB, 400)), Result::ok);
  ASSERT_EQ(b.cmd(Op::start, b.program), Result::ok);
  b.run(20000);
  ASSERT_TRUE(b.out.status & kDone);
  const Knot end{b.l[0], b.l[1], b.l[2], b.l[3]};
  b.stop_lo[0] = b.l[0] - 0.003f;  // rod 1's end 3 mm below where the move left it
  ASSERT_EQ(b.cmd(Op::seek, 5000, 1, -0.2f), Result::ok);
  b.step();
  EXPECT_FALSE(b.out.status & kDone);
  EXPECT_EQ(b.core.program(), 0u);
  int k = 0;
  for (; k < 5000 && seek_bits(b.out.status) == Seek::seeking; ++k) {
    b.step();
    for (int i = 1; i < 4; ++i) ASSERT_EQ(b.out.duty[i], 0.f) << i;
  }
  ASSERT_EQ(seek_bits(b.out.status), Seek::reached);
  // it stays against its end: not driven back to the move's end
  for (k = 0; k < 500; ++k) b.step();
  EXPECT_EQ(b.l[0], b.stop_lo[0]);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.out.duty[i], 0.f);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(b.l[i], end[i]);
}

// The queue between the DCU's contexts and the firmware's byte rings (dcu/spsc.hpp), against a
// std::deque under a seeded random mix of pushes and takes that wraps the indices many times
TEST(Spsc, AgreesWithADequeThroughWrapsFullAndEmpty) {
  dcu::Spsc<uint8_t, 16> q;
  std::deque<uint8_t> model;
  std::mt19937 rng(7);
  uint8_t next = 0;
  int dropped = 0, taken = 0;
  for (int step = 0; step < 20000; ++step) {
    ASSERT_EQ(q.room(), 16u - model.size());
    ASSERT_EQ(q.full(), model.size() == 16);
    ASSERT_EQ(q.empty(), model.empty());
    const bool filling = (step / 500) % 2 == 0;  // phases that fill it and phases that drain it
    if (rng() % 10 < (filling ? 9u : 2u)) {
      const bool stored = q.push(next);
      ASSERT_EQ(stored, model.size() < 16);  // a full ring drops what does not fit
      if (stored) model.push_back(next); else ++dropped;
      ++next;
    } else {
      uint8_t out[8];
      const uint32_t cap = 1 + rng() % 8;
      const uint32_t n = q.take(out, cap);
      ASSERT_EQ(n, std::min<uint32_t>(cap, uint32_t(model.size())));
      for (uint32_t i = 0; i < n; ++i, model.pop_front()) ASSERT_EQ(out[i], model.front());
      taken += int(n);
    }
  }
  EXPECT_GT(dropped, 0);    // the mix reached full ...
  EXPECT_GT(taken, 5000);   // ... and moved many laps of 16
  // front/pop and take see the same entries
  dcu::Spsc<int, 4> r;
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(r.push(i));
  EXPECT_FALSE(r.push(9));
  EXPECT_EQ(*r.front(), 0);
  r.pop();
  int out[4];
  EXPECT_EQ(r.take(out, 4), 3u);
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[2], 3);
  EXPECT_TRUE(r.empty());
}
