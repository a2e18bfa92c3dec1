#include "tripod/intervals.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace tripod;
constexpr double kPi = std::numbers::pi;

TEST(Intervals, ArcWrapsAroundPi) {
  const IntervalSet a = IntervalSet::arc(3.0, 3.5);
  ASSERT_EQ(a.size(), 2);
  EXPECT_NEAR(a.measure(), 0.5, 1e-15);
  EXPECT_TRUE(a.contains_angle(3.2));
  EXPECT_TRUE(a.contains_angle(3.4 - 2 * kPi));
  EXPECT_FALSE(a.contains_angle(2.9));
  EXPECT_NEAR(IntervalSet::arc(0, 7).measure(), 2 * kPi, 1e-15);
}

TEST(Intervals, AddMergesOverlaps) {
  IntervalSet s;
  s.add(0, 1);
  s.add(2, 3);
  s.add(0.5, 2.5);
  ASSERT_EQ(s.size(), 1);
  EXPECT_DOUBLE_EQ(s[0].lo, 0);
  EXPECT_DOUBLE_EQ(s[0].hi, 3);
}

// set operations against membership on a fine grid of samples
TEST(Intervals, OperationsAgainstSampledMembership) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-4, 4), w(0, 1.5);
  for (int trial = 0; trial < 300; ++trial) {
    IntervalSet a, b;
    for (int k = 0; k < 3; ++k) {
      double c = u(rng);
      a = a.unite(IntervalSet::arc(c, c + w(rng)));
      c = u(rng);
      b = b.unite(IntervalSet::arc(c, c + w(rng)));
    }
    const IntervalSet i = a.intersect(b), un = a.unite(b);
    const double d1 = u(rng) * 0.2, d2 = d1 + w(rng) * 0.5;
    const IntervalSet dil = a.dilate_arcs(d1, d2);
    const int n = 20000;
    int ci = 0, cu = 0;
    for (int k = 0; k < n; ++k) {
      const double th = -kPi + 2 * kPi * (k + 0.5) / n;
      const bool ia = a.contains(th), ib = b.contains(th);
      EXPECT_EQ(i.contains(th), ia && ib);
      EXPECT_EQ(un.contains(th), ia || ib);
      ci += ia && ib;
      cu += ia || ib;
      // dilation: th is in a + [d1, d2] when th - d lies in a for some d
      bool id = false;
      for (int m = 0; m <= 400 && !id; ++m) id = a.contains_angle(th - (d1 + (d2 - d1) * m / 400));
      if (id) {
        EXPECT_TRUE(dil.contains_angle(th));
      }
    }
    EXPECT_NEAR(i.measure(), 2 * kPi * ci / n, 2 * 2 * kPi * 6 / n);
    EXPECT_NEAR(un.measure(), 2 * kPi * cu / n, 2 * 2 * kPi * 6 / n);
  }
}
