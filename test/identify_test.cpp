#include "tripod/identify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "test_util.hpp"

using namespace tripod;

TEST(Identify, OneReadingOfThePaper) {
  const Reading rd{Lengths{1.400, 1.500, 1.352, 0.903}, Pose{Vec3(-0.297, 1.117, 0.759), 0.323}};
  auto id = identify_one(rd, 0.100);
  ASSERT_TRUE(id.ok()) << id.error().message;
  // by hand: OB = (l3^2 - l2^2) / (4 x)
  EXPECT_NEAR(id->OB, (1.352 * 1.352 - 1.5 * 1.5) / (4 * -0.297), 1e-15);
  EXPECT_NEAR(id->OB, 0.3553, 5e-5);
  EXPECT_NEAR(id->OA, 0.7911, 5e-5);
  EXPECT_FALSE(id->OA_alternative.has_value());  // the other root is negative: OA is fixed
  ASSERT_TRUE(id->OK.has_value());
  EXPECT_NEAR(*id->OK, 0.5554, 5e-4);
}

TEST(Identify, OneReadingRecoversExactGeometry) {
  const Robot& r = test::paper_robot();
  for (const Pose& q : test::sample_poses(r, 200, 1)) {
    if (std::abs(q.p_OM.x()) < 0.05) continue;
    auto id = identify_one(Reading{inverse_kinematics(r, q), q}, r.spec.DK);
    ASSERT_TRUE(id.ok());
    EXPECT_NEAR(id->OB, r.spec.OB, 1e-12);
    // the true OA is one of the roots; when the other is not positive it is the only answer
    const bool oa = std::abs(id->OA - r.spec.OA) < 1e-12;
    EXPECT_TRUE(oa || (id->OA_alternative && std::abs(*id->OA_alternative - r.spec.OA) < 1e-12));
    if (!id->OA_alternative) {
      EXPECT_TRUE(oa);
    }
    if (oa) {
      ASSERT_TRUE(id->OK.has_value());
      const bool ok = std::abs(*id->OK - r.spec.OK) < 1e-12;
      EXPECT_TRUE(ok || (id->OK_alternative && std::abs(*id->OK_alternative - r.spec.OK) < 1e-12));
    }
  }
  auto bad = identify_one(Reading{Lengths{1.4, 1.5, 1.5, 0.9}, Pose{Vec3(0, 1.1, 0.7), 0.3}}, 0.1);
  EXPECT_FALSE(bad.ok());
}

namespace {

std::vector<Reading> synthetic(const Geometry& truth, int n, double noise, unsigned seed) {
  RobotSpec s = paper_spec();
  s.OB = truth.OB, s.OA = truth.OA, s.OK = truth.OK, s.DK = truth.DK;
  const Robot r = *make_robot(s);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> e(0, noise);
  std::vector<Reading> out;
  for (const Pose& q : test::sample_poses(r, n, seed)) {
    Lengths l = inverse_kinematics(r, q);
    for (double& v : l) v += e(rng);
    Pose m = q;
    for (int i = 0; i < 3; ++i) m.p_OM[i] += e(rng);
    m.phi += e(rng) * 0.5;  // [rad], the tilt sensor a little better
    out.push_back(Reading{l, m});
  }
  return out;
}

}  // namespace

TEST(Identify, FitRecoversGeometryFromExactReadings) {
  const Geometry truth{0.36, 0.78, 0.57, 0.09};
  const Geometry start{0.3553, 0.7911, 0.5554, 0.100};
  auto fit = fit_geometry(synthetic(truth, 30, 0.0, 3), start);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_NEAR(fit->g.OB, truth.OB, 1e-9);
  EXPECT_NEAR(fit->g.OA, truth.OA, 1e-9);
  EXPECT_NEAR(fit->g.OK, truth.OK, 1e-9);
  EXPECT_NEAR(fit->g.DK, truth.DK, 1e-9);
  EXPECT_LT(fit->max_abs, 1e-10);
}

TEST(Identify, FitWithNoiseIsWithinItsStandardErrors) {
  const Geometry truth{0.36, 0.78, 0.57, 0.09};
  const Geometry start{0.3553, 0.7911, 0.5554, 0.100};
  const double noise = 2e-4;  // [m]
  auto fit = fit_geometry(synthetic(truth, 60, noise, 4), start);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  const double t[4] = {truth.OB, truth.OA, truth.OK, truth.DK};
  const double g[4] = {fit->g.OB, fit->g.OA, fit->g.OK, fit->g.DK};
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(fit->stddev[i], 0);
    EXPECT_LT(std::abs(g[i] - t[i]), 5 * fit->stddev[i] + 1e-6) << "parameter " << i;
    EXPECT_LT(std::abs(g[i] - t[i]), 3e-3) << "parameter " << i;
  }
  // residuals of the size of the noise
  EXPECT_GT(fit->rms, 0.3 * noise);
  EXPECT_LT(fit->rms, 5 * noise);
}

TEST(Identify, ReadingsOfNoMachineAreRefused) {
  // lengths and poses that no positive geometry explains
  const std::vector<Reading> rd{{Lengths{1, 2, 3, 4}, Pose{Vec3(5, 6, 7), 8}},
                                {Lengths{9, 1, 2, 3}, Pose{Vec3(4, 5, 6), 7}},
                                {Lengths{0.5, 0.7, 0.2, 3}, Pose{Vec3(-1, 2, 0.1), 5}}};
  auto fit = fit_geometry(rd, Geometry{0.3553, 0.7911, 0.5554, 0.100});
  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.error().message.find("no machine"), std::string::npos);
}

TEST(Identify, ReadingsAtOneTiltCannotFixOKAndDK) {
  const Robot& r = test::paper_robot();
  std::vector<Reading> rd;
  for (const Pose& q : test::sample_poses(r, 50, 6)) {
    const Pose p{q.p_OM, 0.1};
    if (!check_limits(r, p).empty()) continue;
    rd.push_back(Reading{inverse_kinematics(r, p), p});
  }
  ASSERT_GE(rd.size(), 2u);
  auto fit = fit_geometry(rd, Geometry{0.3553, 0.7911, 0.5554, 0.100});
  ASSERT_FALSE(fit.ok());
  EXPECT_EQ(fit.error().code, Error::Code::invalid_argument);
  EXPECT_FALSE(fit_geometry({rd[0]}, Geometry{0.3553, 0.7911, 0.5554, 0.100}).ok());
}
