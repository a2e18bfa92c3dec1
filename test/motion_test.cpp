#include "tripod/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_util.hpp"
#include "tripod/planner.hpp"
#include "tripod/topp.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

const Lengths kL0{1.400, 1.500, 1.352, 0.903};

// a reachable end and start used throughout
Trajectory link_sine(double T) {
  const Robot& r = paper_robot();
  const Lengths lk{1.55, 1.42, 1.48, 1.05};
  return Trajectory::link_space(r, kL0, lk, T);
}

Trajectory line(Law law, double T) {
  const Robot& r = paper_robot();
  const Pose q0 = *forward_kinematics(r, kL0);
  const Pose qk{Vec3(0.1, 1.4, 0.2), 0.05};
  return Trajectory::line(r, law, q0, qk, T);
}

// analytic rates against central differences of the trajectory itself
void expect_consistent_derivatives(const Trajectory& tr) {
  const double h = 1e-5;
  double wl = 0, wld = 0, wq = 0, wqd = 0;
  for (int k = 1; k < 50; ++k) {
    const double t = tr.duration() * k / 50;
    const MotionState a = tr.at(t - h), b = tr.at(t + h), m = tr.at(t);
    ASSERT_TRUE(a.ok && b.ok && m.ok);
    for (int i = 0; i < 4; ++i) {
      wl = std::max(wl, std::abs((b.l[i] - a.l[i]) / (2 * h) - m.ld[i]));
      wld = std::max(wld, std::abs((b.ld[i] - a.ld[i]) / (2 * h) - m.ldd[i]));
    }
    Vec4 qa, qb;
    qa << a.q.p_OM, a.q.phi;
    qb << b.q.p_OM, b.q.phi;
    wq = std::max(wq, ((qb - qa) / (2 * h) - m.qd).cwiseAbs().maxCoeff());
    wqd = std::max(wqd, ((b.qd - a.qd) / (2 * h) - m.qdd).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(wl, 1e-8);
  EXPECT_LT(wld, 1e-7);
  EXPECT_LT(wq, 1e-8);
  EXPECT_LT(wqd, 1e-7);
}

}  // namespace

TEST(Motion, TimingBoundaryConditions) {
  for (auto f : {sine_timing, cubic_timing, quintic_timing}) {
    EXPECT_NEAR(f(0).s, 0, 1e-15);
    EXPECT_NEAR(f(1).s, 1, 1e-15);
    EXPECT_NEAR(f(0).ds, 0, 1e-15);
    EXPECT_NEAR(f(1).ds, 0, 1e-15);
    // derivatives against differences
    for (double tau : {0.1, 0.37, 0.5, 0.81}) {
      const double h = 1e-6;
      EXPECT_NEAR((f(tau + h).s - f(tau - h).s) / (2 * h), f(tau).ds, 1e-8);
      EXPECT_NEAR((f(tau + h).ds - f(tau - h).ds) / (2 * h), f(tau).dds, 1e-7);
    }
  }
  // zero acceleration at both ends for eq. 5 and the quintic; eq. 14's cubic jumps to +-6
  EXPECT_NEAR(sine_timing(0).dds, 0, 1e-12);
  EXPECT_NEAR(sine_timing(1).dds, 0, 1e-12);
  EXPECT_NEAR(quintic_timing(0).dds, 0, 1e-12);
  EXPECT_NEAR(quintic_timing(1).dds, 0, 1e-12);
  EXPECT_NEAR(cubic_timing(0).dds, 6, 1e-12);
  EXPECT_NEAR(cubic_timing(1).dds, -6, 1e-12);
  // peak rates: eq. 5 2/T at T/2, eq. 14 1.5/T
  EXPECT_NEAR(sine_timing(0.5).ds, 2, 1e-12);
  EXPECT_NEAR(cubic_timing(0.5).ds, 1.5, 1e-12);
}

TEST(Motion, LinkSineEndsAndDerivatives) {
  const Trajectory tr = link_sine(7.1);
  const MotionState a = tr.at(0), b = tr.at(7.1), mid = tr.at(3.55);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(a.l[i], kL0[i], 1e-15);
    EXPECT_NEAR(b.l[i], tr.lk()[i], 1e-15);
    EXPECT_NEAR(a.ld[i], 0, 1e-15);
    EXPECT_NEAR(b.ld[i], 0, 1e-15);
    EXPECT_NEAR(a.ldd[i], 0, 1e-12);
    EXPECT_NEAR(b.ldd[i], 0, 1e-12);
    EXPECT_NEAR(mid.ld[i], 2 * (tr.lk()[i] - kL0[i]) / 7.1, 1e-12);
  }
  EXPECT_LT(a.qd.norm(), 1e-12);
  expect_consistent_derivatives(tr);
}

TEST(Motion, LineLawsAreStraightWithTheirEndConditions) {
  for (Law law : {Law::line_cubic, Law::line_soft}) {
    const Trajectory tr = line(law, 9.0);
    const Vec3 p0 = tr.q0().p_OM, pk = tr.qk().p_OM, d = (pk - p0).normalized();
    for (int k = 0; k <= 20; ++k) {
      const MotionState m = tr.at(9.0 * k / 20);
      const Vec3 off = m.q.p_OM - p0;
      EXPECT_LT((off - off.dot(d) * d).norm(), 1e-12);  // on the line
    }
    const MotionState a = tr.at(0), b = tr.at(9.0);
    EXPECT_LT((b.q.p_OM - pk).norm(), 1e-14);
    EXPECT_NEAR(b.q.phi, tr.qk().phi, 1e-14);
    EXPECT_LT(a.qd.norm() + b.qd.norm(), 1e-14);
    if (law == Law::line_soft) EXPECT_LT(a.qdd.norm() + b.qdd.norm(), 1e-12);
    else EXPECT_GT(a.qdd.norm(), 1e-3);  // eq. 14 starts with a jump in acceleration
    expect_consistent_derivatives(tr);
  }
}

TEST(Motion, PlaceAgreesWithTheFullState) {
  for (const Trajectory& tr : {link_sine(7.1), line(Law::line_cubic, 9.0), line(Law::line_soft, 9.0)})
    for (int k = 0; k <= 20; ++k) {
      const double t = tr.duration() * k / 20;
      const auto at = tr.place(t);
      ASSERT_TRUE(at.ok());
      const Lengths& l = at->l;
      const Pose& q = at->q;
      EXPECT_EQ(tr.lengths(t), l);
      const MotionState m = tr.at(t);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(l[i], m.l[i]);
      EXPECT_EQ((q.p_OM - m.q.p_OM).norm(), 0.0);
      EXPECT_EQ(q.phi, m.q.phi);
    }
}

TEST(Motion, OneRateAgreesWithTheFullState) {
  const Robot& r = paper_robot();
  auto tp = fastest_timing(r, kL0, {1.55, 1.42, 1.48, 1.05}, 0);
  ASSERT_TRUE(tp.ok());
  const Trajectory fastest = Trajectory::link_space_timed(r, kL0, {1.55, 1.42, 1.48, 1.05}, tp->timing);
  double worst = 0;
  for (const Trajectory& tr : {link_sine(7.1), line(Law::line_cubic, 9.0), line(Law::line_soft, 9.0), fastest})
    for (int k = -2; k <= 82; ++k) {  // before, through and after the move
      const double t = tr.duration() * k / 80;
      const MotionState m = tr.at(t);
      for (int i = 0; i < 4; ++i) {
        EXPECT_NEAR(tr.rate(t, i + 1), m.ld[i], 1e-15) << law_name(tr.law()) << " t " << t << " link " << i + 1;
        worst = std::max(worst, std::abs(m.ld[i]));
      }
      EXPECT_TRUE(std::isnan(tr.rate(t, 0)) && std::isnan(tr.rate(t, 5)));  // links are 1..4
    }
  EXPECT_GT(worst, 0.01);  // the rates compared are not all zero
}

TEST(Motion, LengthAccelerationsAgainstDifferences) {
  const Robot& r = paper_robot();
  for (const Pose& q : test::sample_poses(r, 100, 5)) {
    const Vec4 qd(0.03, -0.02, 0.05, 0.04), qdd(0.2, 0.1, -0.3, 0.15);
    const double h = 1e-5;
    auto at = [&](double t) {
      const Vec4 dq = qd * t + 0.5 * qdd * t * t;
      return Pose{q.p_OM + dq.head<3>(), q.phi + dq[3]};
    };
    const Lengths a = inverse_kinematics(r, at(-h)), b = inverse_kinematics(r, at(h)), m = inverse_kinematics(r, at(0));
    const Vec4 ldd = length_accelerations(r, q, qd, qdd);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR((a[i] - 2 * m[i] + b[i]) / (h * h), ldd[i], 2e-5);
  }
}

TEST(Motion, FastestTimingIsContinuousAndMonotonic) {
  const Robot& r = paper_robot();
  const Lengths lk{1.55, 1.42, 1.48, 1.05};
  auto tp = fastest_timing(r, kL0, lk, 15.0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const Trajectory tr = Trajectory::link_space_timed(r, kL0, lk, tp->timing);
  EXPECT_NEAR(tr.at(tp->T).l[0], lk[0], 1e-12);
  double prev = -1;
  for (int k = 0; k <= 1000; ++k) {
    const Timing s = tp->timing.at(tp->T * k / 1000);
    EXPECT_GE(s.ds, -1e-15);
    EXPECT_GE(s.s, prev - 1e-15);
    prev = s.s;
  }
  // a piecewise-constant acceleration: rates continuous across knots
  for (size_t k = 1; k + 1 < tp->timing.t.size(); k += 37) {
    const double t = tp->timing.t[k];
    EXPECT_NEAR(tp->timing.at(t - 1e-9).ds, tp->timing.at(t + 1e-9).ds, 1e-6);
  }
  EXPECT_GE(tp->T, tp->T_lower_any - 1e-12);
  EXPECT_GE(tp->T, tp->T_lower_path - 1e-12);
}

// A re-target's move (blend) from a running move's state: its start is that state (lengths, rates and
// accelerations), its end the target at rest; its derivatives agree with differences of its lengths,
// and place() and rate() with at().
TEST(Motion, ABlendStartsFromAMovingStateAndEndsAtRest) {
  const Robot& r = paper_robot();
  const Trajectory old = link_sine(6.0);
  const MotionState s = old.at(2.2);  // mid-way: moving and accelerating
  ASSERT_GT(Vec4(s.ld[0], s.ld[1], s.ld[2], s.ld[3]).norm(), 0.01);
  const Lengths lk{1.45, 1.60, 1.40, 1.0};
  const double T = 3.7;
  const Trajectory b = Trajectory::blend(r, s.l, Vec4(s.ld[0], s.ld[1], s.ld[2], s.ld[3]), Vec4(s.ldd[0], s.ldd[1], s.ldd[2], s.ldd[3]), lk, T);
  EXPECT_EQ(b.law(), Law::blend);
  const MotionState a = b.at(0), e = b.at(T);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(a.l[i], s.l[i], 1e-15);
    EXPECT_NEAR(a.ld[i], s.ld[i], 1e-14);
    EXPECT_NEAR(a.ldd[i], s.ldd[i], 1e-13);
    EXPECT_NEAR(e.l[i], lk[i], 1e-14);
    EXPECT_NEAR(e.ld[i], 0, 1e-14);
    EXPECT_NEAR(e.ldd[i], 0, 1e-13);
  }
  // after its end: at rest there
  const MotionState after = b.at(T + 1);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(after.ld[i], 0.0);
    EXPECT_NEAR(after.l[i], lk[i], 1e-14);
  }
  // the gripper's pose where the old move had it, and its rates
  EXPECT_LT((a.q.p_OM - s.q.p_OM).norm(), 1e-12);
  EXPECT_LT((a.qd - s.qd).norm(), 1e-11);
  expect_consistent_derivatives(b);
  for (int k = 0; k <= 20; ++k) {
    const double t = T * k / 20;
    const auto at = b.place(t);
    ASSERT_TRUE(at.ok());
    const Lengths& l = at->l;
    EXPECT_EQ(b.lengths(t), l);
    const MotionState m = b.at(t);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(l[i], m.l[i]);
      EXPECT_NEAR(b.rate(t, i + 1), m.ld[i], 1e-15);
    }
  }
  // from rest it is the quintic timing on the straight link-space line (line-soft's timing)
  const Trajectory rest = Trajectory::blend(r, kL0, Vec4::Zero(), Vec4::Zero(), lk, T);
  for (int k = 0; k <= 10; ++k) {
    const double t = T * k / 10, sq = quintic_timing(t / T).s;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(rest.at(t).l[i], kL0[i] + sq * (lk[i] - kL0[i]), 1e-14);
  }
}
