// The DCU core on its own: limits whatever it is sent, the latch, the watchdog, program checks.
#include "dcu/core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace dcu;

namespace {

Config<float> config() {
  Config<float> c;
  const float mins[4] = {1.160f, 1.140f, 1.140f, 0.843f}, maxs[4] = {1.770f, 1.750f, 1.750f, 1.300f};
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = mins[i], c.l_max[i] = maxs[i];
    c.adc_scale[i] = (maxs[i] - mins[i]) / 3995.0f;
    c.adc_l0[i] = mins[i] - 50 * c.adc_scale[i];
  }
  return c;
}

uint16_t counts(const Config<float>& c, int i, float l) {
  return static_cast<uint16_t>(std::lround((l - c.adc_l0[i]) / c.adc_scale[i]));
}

// a straight program between two length vectors
std::vector<float> program(const float* a, const float* b, int n) {
  std::vector<float> p(n * 4);
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < 4; ++i) p[k * 4 + i] = a[i] + (b[i] - a[i]) * k / (n - 1);
  return p;
}

}  // namespace

TEST(Dcu, RefusesBadConfigurationAndPrograms) {
  static Core<float> core;
  Config<float> bad = config();
  bad.l_max[2] = bad.l_min[2];
  EXPECT_FALSE(core.init(bad));
  ASSERT_TRUE(core.init(config()));
  const float a[4] = {1.4f, 1.5f, 1.352f, 0.903f}, b[4] = {1.5f, 1.45f, 1.4f, 1.0f};
  auto p = program(a, b, 200);
  EXPECT_TRUE(core.load_program(p.data(), 200, 0.05f));
  EXPECT_FALSE(core.load_program(p.data(), 200, 0.001f));  // 100 mm in 0.2 s: faster than any rod
  EXPECT_TRUE(core.status() & kFaultProgram);
  const float out_of_range[4] = {1.4f, 1.5f, 1.749f, 0.903f};  // inside the range, past the soft limit
  auto q = program(a, out_of_range, 200);
  EXPECT_FALSE(core.load_program(q.data(), 200, 0.1f));
  EXPECT_FALSE(core.load_program(nullptr, 10, 0.1f));
  EXPECT_FALSE(core.load_program(p.data(), 1, 0.1f));
}

TEST(Dcu, NothingOutsideTheLimitsWhateverTheInputs) {
  // random readings, fault lines, counters and set-points: every output stays within its limits
  static Core<float> core;
  const Config<float> c = config();
  ASSERT_TRUE(core.init(c));
  const float a[4] = {1.4f, 1.5f, 1.352f, 0.903f}, b[4] = {1.5f, 1.45f, 1.4f, 1.0f};
  auto p = program(a, b, 400);
  ASSERT_TRUE(core.load_program(p.data(), 400, 0.05f));
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> adc(0, 4095), coin(0, 99);
  std::uniform_real_distribution<float> ang(-10, 10);
  int trips = 0;
  for (int k = 0; k < 200000; ++k) {
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) {
      in.adc[i] = static_cast<uint16_t>(adc(rng));
      in.diag_fault[i] = coin(rng) == 0;
    }
    in.host_counter = static_cast<uint32_t>(coin(rng) < 50 ? k : 0);
    in.start = coin(rng) < 5;
    in.clear_faults = coin(rng) < 20;
    in.platform_target = ang(rng);
    const Outputs<float> out = core.step(in);
    trips += (out.status & kFaultLatched) != 0;
    EXPECT_GE(out.platform_target, c.platform_min);
    EXPECT_LE(out.platform_target, c.platform_max);
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(out.duty[i] >= 0 && out.duty[i] <= 1);
      ASSERT_FALSE(out.in_a[i] && out.in_b[i]);
      const float l = c.adc_l0[i] + in.adc[i] * c.adc_scale[i];
      if (out.in_a[i] && out.duty[i] > 0) ASSERT_LT(l, c.l_max[i] - c.soft_margin);
      if (out.in_b[i] && out.duty[i] > 0) ASSERT_GT(l, c.l_min[i] + c.soft_margin);
      if (out.status & kFaultLatched) ASSERT_EQ(out.duty[i], 0.0f);
      // never faster than the speed limit
      ASSERT_LE(out.duty[i] * c.v_nominal, c.v_limit * 1.000001f);
    }
  }
  EXPECT_GT(trips, 1000);  // the random inputs do trip it, often
}

TEST(Dcu, FollowsAProgramAndLatchesFaults) {
  static Core<float> core;
  const Config<float> c = config();
  ASSERT_TRUE(core.init(c));
  const float a[4] = {1.4f, 1.5f, 1.352f, 0.903f}, b[4] = {1.45f, 1.48f, 1.38f, 0.95f};
  auto p = program(a, b, 100);
  ASSERT_TRUE(core.load_program(p.data(), 100, 0.02f));
  // an ideal plant: each rod moves by duty * v_nominal per step in its direction
  float l[4] = {a[0], a[1], a[2], a[3]};
  uint32_t counter = 0;
  Outputs<float> out{};
  for (int k = 0; k < 4000 && !(out.status & kDone); ++k) {
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) in.adc[i] = counts(c, i, l[i]);
    in.host_counter = ++counter;
    in.start = k == 0;
    out = core.step(in);
    for (int i = 0; i < 4; ++i) l[i] += (out.in_a[i] ? 1 : out.in_b[i] ? -1 : 0) * out.duty[i] * c.v_nominal * 0.001f;
  }
  ASSERT_TRUE(out.status & kDone);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], b[i], 1e-3);
  // an open wire: latched at once, safe outputs, reported with its link
  Inputs<float> in;
  for (int i = 0; i < 4; ++i) in.adc[i] = counts(c, i, l[i]);
  in.adc[2] = 0;
  in.host_counter = ++counter;
  out = core.step(in);
  EXPECT_TRUE(out.status & kFaultLatched);
  EXPECT_TRUE(out.status & kFaultSensor);
  EXPECT_TRUE(out.status & (1u << (kFaultLinkShift + 2)));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(out.duty[i], 0.0f);
  // the wire mended: still latched until cleared
  in.adc[2] = counts(c, 2, l[2]);
  in.host_counter = ++counter;
  out = core.step(in);
  EXPECT_TRUE(out.status & kFaultLatched);
  in.clear_faults = true;
  in.host_counter = ++counter;
  out = core.step(in);
  EXPECT_FALSE(out.status & kFaultLatched);
  // cleared while the cause persists: trips again
  in.adc[2] = 4095;
  in.host_counter = ++counter;
  out = core.step(in);
  EXPECT_TRUE(out.status & kFaultLatched);
}

TEST(Dcu, InitialisingAgainStartsAfresh) {
  // a stalled run, then init: the next run starts with no stall history
  static Core<float> core;
  const Config<float> c = config();
  const float a[4] = {1.4f, 1.5f, 1.352f, 0.903f}, b[4] = {1.5f, 1.45f, 1.45f, 1.0f};
  auto p = program(a, b, 400);
  for (int run = 0; run < 2; ++run) {
    ASSERT_TRUE(core.init(c));
    ASSERT_TRUE(core.load_program(p.data(), 400, 0.05f));
    Inputs<float> in;
    for (int i = 0; i < 4; ++i) in.adc[i] = counts(c, i, a[i]);  // the rods never move: a stall
    Outputs<float> out{};
    int k = 0;
    for (; k < 5000 && !(out.status & kFaultLatched); ++k) {
      in.host_counter = static_cast<uint32_t>(k + 1);
      in.start = k == 0;
      out = core.step(in);
    }
    EXPECT_TRUE(out.status & kFaultStall);
    static int first = 0;
    if (run == 0) first = k;
    else EXPECT_EQ(k, first);  // the same number of steps to the trip both times
  }
}

TEST(Dcu, WatchdogTripsWhenTheHostFallsSilent) {
  static Core<float> core;
  const Config<float> c = config();
  ASSERT_TRUE(core.init(c));
  const float a[4] = {1.4f, 1.5f, 1.352f, 0.903f}, b[4] = {1.45f, 1.48f, 1.38f, 0.95f};
  auto p = program(a, b, 100);
  ASSERT_TRUE(core.load_program(p.data(), 100, 0.05f));
  Inputs<float> in;
  for (int i = 0; i < 4; ++i) in.adc[i] = counts(c, i, a[i]);
  in.start = true;
  in.host_counter = 1;
  Outputs<float> out = core.step(in);
  in.start = false;
  int k = 0;
  while (!(out.status & kFaultLatched) && k < 1000) out = core.step(in), ++k;
  EXPECT_TRUE(out.status & kFaultWatchdog);
  EXPECT_EQ(k, static_cast<int>(c.watchdog_steps));
}
