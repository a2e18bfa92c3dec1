// The fastest law's linear programmes (src/topp_lp.hpp): the envelope method topp.cpp uses against
// Fourier-Motzkin elimination over every pair, on random programmes shaped like the timing's own.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "../src/topp_lp.hpp"

using tripod::detail::Row;

namespace {

// a segment's rows: forces at both ends (pairs +-), linearised speed limits, and the backward pass's
// four (x within [0, x_max], and the next knot's controllable set reached by x + 2 h u)
std::vector<Row> programme(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), pos(0.1, 1);
  std::vector<Row> rows;
  const double h = 1.0 / 800, Fmax = 2300;
  for (int e = 0; e < 2; ++e)
    for (int i = 0; i < 4; ++i) {
      const double fa = 50 * u(rng), fb = 30 * u(rng), fc = 2000 * u(rng);
      rows.push_back({fa + e * 2 * h * fb, fb, Fmax - fc});
      rows.push_back({-fa - e * 2 * h * fb, -fb, Fmax + fc});
    }
  for (int e = 0; e < 2; ++e)
    for (int i = 0; i < 4; ++i) {
      const double a = 1e-3 * u(rng), b = pos(rng) + 1e-3 * u(rng);
      rows.push_back({a + e * 2 * h * b, b, 0.05 * pos(rng)});
    }
  const double x_max = pos(rng), khi = x_max * pos(rng), klo = std::uniform_real_distribution<double>(0, 1)(rng) < 0.7 ? 0 : khi * pos(rng);
  rows.push_back({0, 1, x_max});
  rows.push_back({0, -1, 0});
  rows.push_back({2 * h, 1, khi});
  rows.push_back({-2 * h, -1, -klo});
  return rows;
}

}  // namespace

TEST(ToppProgramme, TheEnvelopesAgreeWithEveryPairsElimination) {
  std::mt19937_64 rng(17);
  int feasible = 0, empty = 0, narrowed = 0;
  for (int k = 0; k < 200000; ++k) {
    std::vector<Row> rows = programme(rng);
    // some with fewer rows, in another order
    if (k % 3 == 1) rows.erase(rows.begin(), rows.begin() + static_cast<long>(k % 16));
    if (k % 5 == 2) std::shuffle(rows.begin(), rows.end(), rng);
    double lo1 = 0, hi1 = 0, lo2 = 0, hi2 = 0;
    const bool a = tripod::detail::x_range(rows.data(), static_cast<int>(rows.size()), lo1, hi1);
    const bool b = tripod::detail::x_range_pairs(rows.data(), static_cast<int>(rows.size()), lo2, hi2);
    ASSERT_EQ(a, b) << "programme " << k;
    if (!a) {
      ++empty;
      continue;
    }
    ++feasible;
    narrowed += hi2 < 0.999 * rows[rows.size() - 4].c;  // a force or speed row binds, not x_max
    ASSERT_NEAR(lo1, lo2, 1e-12 * (1 + std::abs(lo2))) << "programme " << k;
    ASSERT_NEAR(hi1, hi2, 1e-12 * (1 + std::abs(hi2))) << "programme " << k;
  }
  std::printf("[ topp     ] %d feasible programmes (%d bound by a force or speed), %d empty\n", feasible, narrowed, empty);
  EXPECT_GT(feasible, 50000);
  EXPECT_GT(empty, 10000);
  EXPECT_GT(narrowed, 20000);
}

// by hand: u <= 0 and u >= 2 - x need x >= 2, which x <= 1 rules out; with x <= 3 they leave [2, 3];
// u <= 1 - x and u >= 0 need x <= 1, which x >= 1.5 rules out, and x >= 0.5 leaves [0.5, 1]
TEST(ToppProgramme, SmallProgrammesByHand) {
  using tripod::detail::x_range;
  using tripod::detail::x_range_pairs;
  double lo = 0, hi = 0;
  const Row beyond[] = {{1, 0, 0}, {-1, -1, -2}, {0, 1, 1}};
  EXPECT_FALSE(x_range(beyond, 3, lo, hi));
  EXPECT_FALSE(x_range_pairs(beyond, 3, lo, hi));
  const Row within[] = {{1, 0, 0}, {-1, -1, -2}, {0, 1, 3}};
  ASSERT_TRUE(x_range(within, 3, lo, hi));
  EXPECT_DOUBLE_EQ(lo, 2);
  EXPECT_DOUBLE_EQ(hi, 3);
  const Row short_of[] = {{1, 1, 1}, {-1, 0, 0}, {0, -1, -1.5}, {0, 1, 10}};
  EXPECT_FALSE(x_range(short_of, 4, lo, hi));
  EXPECT_FALSE(x_range_pairs(short_of, 4, lo, hi));
  const Row reach[] = {{1, 1, 1}, {-1, 0, 0}, {0, -1, -0.5}, {0, 1, 10}};
  ASSERT_TRUE(x_range(reach, 4, lo, hi));
  EXPECT_DOUBLE_EQ(lo, 0.5);
  EXPECT_DOUBLE_EQ(hi, 1);
  // a row that is not a finite number: no interval (not one with NaN ends)
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 3; ++k) {
    Row bad[] = {{1, 1, 1}, {-1, 0, 0}, {0, 1, 10}};
    (k == 0 ? bad[0].a : k == 1 ? bad[1].b : bad[2].c) = k == 2 ? std::numeric_limits<double>::infinity() : nan;
    EXPECT_FALSE(x_range(bad, 3, lo, hi)) << k;
  }
}
