#include "tripod/positioning.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "test_util.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

const Lengths kL0{1.400, 1.500, 1.352, 0.903};

// the least Phi over a dense scan of tilts, each checked against every limit
struct Brute {
  bool any = false;
  double phi = 0, cost = 1e300;
};
Brute brute_force(const Robot& r, const Lengths& l0, const Vec3& p, int n) {
  Brute b;
  for (int i = 0; i <= n; ++i) {
    const double phi = r.phi_range.min + (r.phi_range.max - r.phi_range.min) * i / n;
    if (!check_limits(r, Pose{p, phi}).empty()) continue;
    const double c = positioning_cost(r, l0, p, phi);
    b.any = true;
    if (c < b.cost) b.cost = c, b.phi = phi;
  }
  return b;
}

// a boundary point on the ray from an inside point `in` through direction d, by bisection
Vec3 boundary_on_ray(const Robot& r, const Vec3& in, const Vec3& d) {
  double a = 0, b = 0.05;
  while (contains(r, in + b * d)) a = b, b *= 2;
  for (int k = 0; k < 200; ++k) {
    const double m = 0.5 * (a + b);
    (contains(r, in + m * d) ? a : b) = m;
  }
  return in + a * d;
}

void expect_within_limits(const Robot& r, const Positioning& p) {
  const auto vs = check_limits(r, p.pose, p.l);
  EXPECT_TRUE(vs.empty()) << (vs.empty() ? "" : describe(vs[0]));
  const Lengths l = inverse_kinematics(r, p.pose);
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(l[i], p.l[i]);
}

}  // namespace

TEST(Positioning, AgainstDenseBruteForceOverTilt) {
  const Robot& r = paper_robot();
  int compared = 0;
  for (const Pose& target : test::sample_poses(r, 300, 77)) {
    auto p = position(r, kL0, target.p_OM);
    ASSERT_TRUE(p.ok()) << p.error().message;
    ASSERT_TRUE(p->reachable);
    expect_within_limits(r, *p);
    EXPECT_LT((p->pose.p_OM - target.p_OM).norm(), 1e-15);
    const Brute b = brute_force(r, kL0, target.p_OM, 100000);
    if (!b.any) continue;  // a window narrower than the scan
    ++compared;
    // positioning keeps 1e-10 rad inside each window's ends so that the strict check passes; at an end
    // that costs |dPhi/dphi| * 1e-10, below 1e-10 m^2 here
    EXPECT_LE(p->cost, b.cost + 1e-10) << "phi " << p->pose.phi << " brute " << b.phi;
    // and the scan comes within its resolution of the optimum
    EXPECT_LT(b.cost - p->cost, 1e-6);
  }
  EXPECT_GT(compared, 250);
}

TEST(Positioning, StationaryInTheInterior) {
  // where the optimum is interior, dPhi/dphi = 0 (the paper's necessary condition)
  const Robot& r = paper_robot();
  int interior = 0;
  for (const Pose& target : test::sample_poses(r, 200, 78)) {
    auto p = position(r, kL0, target.p_OM);
    ASSERT_TRUE(p.ok());
    const IntervalSet f = feasible_phi(r, target.p_OM);
    bool at_end = false;
    for (const auto& iv : f) at_end |= std::abs(p->pose.phi - iv.lo) < 1e-6 || std::abs(p->pose.phi - iv.hi) < 1e-6;
    if (at_end) continue;
    ++interior;
    const double h = 1e-5;
    const double d = (positioning_cost(r, kL0, target.p_OM, p->pose.phi + h) -
                      positioning_cost(r, kL0, target.p_OM, p->pose.phi - h)) / (2 * h);
    EXPECT_NEAR(d, 0.0, 1e-6);
  }
  EXPECT_GT(interior, 20);
}

TEST(Positioning, TargetsOnJustInsideAndJustOutsideTheBoundary) {
  const Robot& r = paper_robot();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  const auto starts = test::sample_poses(r, 40, 79);
  for (const Pose& s : starts) {
    const Vec3 d = Vec3(n01(rng), n01(rng), n01(rng)).normalized();
    const Vec3 edge = boundary_on_ray(r, s.p_OM, d);
    // on the boundary (the inside end of the bisection)
    auto on = position(r, kL0, edge);
    ASSERT_TRUE(on.ok()) << on.error().message;
    expect_within_limits(r, *on);
    // just inside
    const Vec3 in = edge - 1e-6 * d;
    auto pin = position(r, kL0, in);
    ASSERT_TRUE(pin.ok());
    EXPECT_TRUE(pin->reachable);
    expect_within_limits(r, *pin);
    const Brute b = brute_force(r, kL0, in, 20000);
    if (b.any) {
      EXPECT_LE(pin->cost, b.cost + 1e-10);
    }
    // just outside: unreachable with reasons, positioned at a nearest point at most 1e-6 m away
    const Vec3 out = edge + 1e-6 * d;
    if (contains(r, out)) continue;  // the ray grazed the boundary
    auto pout = position(r, kL0, out);
    ASSERT_TRUE(pout.ok()) << pout.error().message;
    EXPECT_FALSE(pout->reachable);
    EXPECT_FALSE(pout->reasons.empty());
    EXPECT_LE((pout->nearest - out).norm(), 1e-6 + 1e-8);
    expect_within_limits(r, *pout);
  }
}

TEST(Positioning, ThePapersTargetIsOutsideItsOwnLimits) {
  const Robot& r = paper_robot();
  auto p = position(r, kL0, Vec3(0.3, 1.5, -0.7));
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE(p->reachable);
  ASSERT_EQ(p->reasons.size(), 1u);
  EXPECT_EQ(p->reasons[0].link, 3);
  EXPECT_NEAR(p->reasons[0].amount, 0.0303, 1e-4);
  expect_within_limits(r, *p);
  EXPECT_NEAR((p->nearest - Vec3(0.3, 1.5, -0.7)).norm(), p->reasons[0].amount, 1e-6);
}

TEST(Positioning, BadInput) {
  const Robot& r = paper_robot();
  auto a = position(r, kL0, Vec3(NAN, 1, 0));
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().code, Error::Code::invalid_argument);
  auto far = position(r, kL0, Vec3(1e200, 0, 0));  // not "the service area is empty"
  ASSERT_FALSE(far.ok());
  EXPECT_EQ(far.error().code, Error::Code::invalid_argument);
  auto b = position(r, Lengths{1.4, INFINITY, 1.3, 0.9}, Vec3(0, 1, 0));
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, Error::Code::invalid_argument);
}

TEST(Positioning, WithoutHingeLimits) {
  const Robot nh = test::without_hinges(paper_robot());
  for (const Pose& target : test::sample_poses(nh, 100, 80)) {
    auto p = position(nh, kL0, target.p_OM);
    ASSERT_TRUE(p.ok());
    ASSERT_TRUE(p->reachable);
    expect_within_limits(nh, *p);
    const Brute b = brute_force(nh, kL0, target.p_OM, 50000);
    if (b.any) {
      EXPECT_LE(p->cost, b.cost + 1e-10);
    }
  }
}

TEST(Positioning, TheSearchOverTheTiltsButHingeAsConeFindsTheFeasibleOptimum) {
  // optimal_phi first minimises over feasible_phi_but_cone_A, a superset of the feasible tilts, and
  // stops where that minimiser passes every limit; given the feasible windows it searches them, each
  // candidate verified. The two must agree, whether hinge A's cone bounds the optimum or not: on the
  // paper's robot, where it seldom does, and on one with hinge A's cone narrowed, where it often does.
  RobotSpec narrow = paper_robot().spec;
  narrow.hinge[static_cast<int>(HingeId::A)].half_angle *= 0.6;
  const Robot narrowed = *make_robot(narrow);
  int on_cone = 0, inside_cone = 0;
  for (const Robot* rp : {&paper_robot(), &narrowed}) {
    const Robot& r = *rp;
    const auto targets = test::sample_poses(r, 400, 80);
    const auto starts = test::sample_poses(r, 400, 81);
    for (size_t i = 0; i < targets.size(); ++i) {
      const Vec3& p = targets[i].p_OM;
      const Lengths l0 = inverse_kinematics(r, starts[i]);
      const IntervalSet f = feasible_phi(r, p);
      const IntervalSet outer = feasible_phi_but_cone_A(r, p);
      // a superset: every feasible window lies within one of the outer ones
      for (const auto& iv : f) {
        bool within = false;
        for (const auto& o : outer) within |= o.lo <= iv.lo && iv.hi <= o.hi;
        EXPECT_TRUE(within) << "window [" << iv.lo << ", " << iv.hi << "]";
      }
      const auto fast = optimal_phi(r, l0, p);
      const auto full = optimal_phi(r, l0, p, &f);
      ASSERT_EQ(fast.has_value(), full.has_value());
      if (!full) continue;
      EXPECT_TRUE(check_limits(r, Pose{p, *fast}).empty()) << "phi " << *fast;
      const double cf = positioning_cost(r, l0, p, *fast), cw = positioning_cost(r, l0, p, *full);
      EXPECT_NEAR(cf, cw, 1e-12 * (1 + cw)) << "phi " << *fast << " against " << *full;
      const double cA = hinge_cosines(r, Pose{p, *full})[static_cast<int>(HingeId::A)];
      (std::abs(cA - r.hinge(HingeId::A).cos_half_angle) < 1e-7 ? on_cone : inside_cone) += 1;
    }
  }
  // both ways through the search are taken
  EXPECT_GT(on_cone, 20);
  EXPECT_GT(inside_cone, 200);
  RecordProperty("optimum_on_hinge_A_cone", on_cone);
  RecordProperty("optimum_inside_it", inside_cone);
}

TEST(Positioning, GivenWindowsPastTheLimitsTheMiddleIsTheVerifiedFallback) {
  // Windows given to optimal_phi (as the held-payload search gives them) that reach past the feasible
  // tilts: where the cost falls on past a feasible window's end, Newton's point and the scan's lie
  // outside it and fail the limit check, and the window's middle, inside, is the answer.
  const Robot& r = paper_robot();
  const auto targets = test::sample_poses(r, 400, 82);
  const auto starts = test::sample_poses(r, 400, 83);
  int cases = 0;
  for (size_t i = 0; i < targets.size(); ++i) {
    const Vec3& p = targets[i].p_OM;
    const Lengths l0 = inverse_kinematics(r, starts[i]);
    const IntervalSet f = feasible_phi(r, p);
    if (f.size() != 1) continue;
    const double f1 = f[0].lo, f2 = f[0].hi, L = 0.5 * (f2 - f1);
    for (const double dir : {-1.0, 1.0}) {  // past the lower end, past the upper one
      const double end = dir < 0 ? f1 : f2, far = end + dir * L;
      if (far < r.phi_range.min || far > r.phi_range.max) continue;
      // the cost falling on past the end, over the whole extension
      bool falls = true;
      for (int k = 0; k < 50; ++k)
        falls &= positioning_cost(r, l0, p, end + dir * L * (k + 1) / 50) < positioning_cost(r, l0, p, end + dir * L * k / 50);
      if (!falls) continue;
      ++cases;
      const IntervalSet w = dir < 0 ? IntervalSet::of(far, f2) : IntervalSet::of(f1, far);
      const auto phi = optimal_phi(r, l0, p, &w);
      ASSERT_TRUE(phi.has_value());
      EXPECT_TRUE(check_limits(r, Pose{p, *phi}).empty()) << "phi " << *phi;
      EXPECT_GE(*phi, f1);
      EXPECT_LE(*phi, f2);
    }
  }
  EXPECT_GT(cases, 5);
  RecordProperty("cases", cases);
}
