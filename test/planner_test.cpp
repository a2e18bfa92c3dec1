#include "tripod/planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "test_util.hpp"
#include "tripod/certify.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/kinematics.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {
const Lengths kL0{1.400, 1.500, 1.352, 0.903};
const Vec3 kTarget(0.1, 1.4, 0.2);
}  // namespace

// One check of a payload, where each call takes it: the same range and the same one line everywhere
TEST(Planner, EveryCallThatTakesAPayloadHoldsItToOneRange) {
  const Robot& r = paper_robot();
  const auto q = forward_kinematics(r, kL0);
  ASSERT_TRUE(q.ok());
  PlanOptions o;
  o.T = 10, o.find_least_T = false;
  auto good = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(good.ok());
  for (double m : {-1e-9, 1e6 * (1 + 1e-12), std::nan(""), HUGE_VAL}) {
    o.payload = m;
    const std::vector<Outcome<void>> checks = {
        check_payload(m),
        [&]() -> Outcome<void> { auto p = plan(r, kL0, kTarget, o); if (!p) return p.error(); return {}; }(),
        [&]() -> Outcome<void> { auto c = certify(r, good->trajectory, m); if (!c) return c.error(); return {}; }(),
        [&]() -> Outcome<void> { auto f = inverse_dynamics(r, *q, Vec4::Zero(), m); if (!f) return f.error(); return {}; }(),
        [&]() -> Outcome<void> { auto a = forward_dynamics_checked(r, *q, Vec4::Zero(), m); if (!a) return a.error(); return {}; }(),
    };
    for (size_t k = 0; k < checks.size(); ++k) {
      ASSERT_FALSE(checks[k].ok()) << "payload " << m << ", call " << k;
      EXPECT_EQ(checks[k].error().code, Error::Code::invalid_argument);
      const std::string& msg = checks[k].error().message;
      EXPECT_NE(msg.find("expected a mass in [0, 1e6] kg"), std::string::npos) << "call " << k << ": " << msg;
    }
  }
  // its ends are in
  for (double m : {0.0, 1e6}) {
    EXPECT_TRUE(check_payload(m).ok()) << m;
    EXPECT_TRUE(inverse_dynamics(r, *q, Vec4::Zero(), m).ok()) << m;
  }
}

TEST(Analysis, SpeedLimitByHand) {
  const Robot& r = paper_robot();
  EXPECT_DOUBLE_EQ(speed_limit(r, 0, 0.01), 0.065);
  EXPECT_DOUBLE_EQ(speed_limit(r, 2300, 0.01), 0.045);    // pushing while extending: against the load
  EXPECT_DOUBLE_EQ(speed_limit(r, -2300, -0.01), 0.045);  // pulling while retracting
  EXPECT_DOUBLE_EQ(speed_limit(r, 1150, 0.01), 0.055);
  EXPECT_DOUBLE_EQ(speed_limit(r, -2300, 0.01), 0.065);   // the load helps
}

TEST(Analysis, LinkSineRodsAreMonotonic) {
  const Robot& r = paper_robot();
  PlanOptions o;
  o.law = Law::link_sine, o.T = 12.0;
  auto p = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(p.ok()) << p.error().message;
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(p->analysis.sign_changes[i], 0);
    EXPECT_NEAR(p->analysis.rod_travel[i], std::abs(p->lk[i] - kL0[i]), 1e-12);
  }
}

TEST(Analysis, LineSignChangesWhereTheFootOfThePerpendicularFalls) {
  // the paper's analysis: link 2 (3) changes sign iff the foot of the perpendicular from B (C) lies on
  // the path, at path length l(0) cos(beta); the found time matches the timing's inverse there
  const Robot& r = paper_robot();
  int checked = 0;
  for (const Pose& q : test::sample_poses(r, 60, 12)) {
    for (Law law : {Law::line_cubic, Law::line_soft}) {
      PlanOptions o;
      o.law = law, o.T = 20.0, o.dt = 0.02;
      auto p = plan(r, kL0, q.p_OM, o);
      ASSERT_TRUE(p.ok());
      ASSERT_TRUE(p->angles.has_value());
      const double L = (p->qk.p_OM - p->q0.p_OM).norm();
      for (int link : {2, 3}) {
        const int pred = p->angles->predicted_changes[link - 1];
        const int found = p->analysis.sign_changes[link - 1];
        EXPECT_EQ(pred, found) << "link " << link;
        if (pred && found) {
          const double u = p->angles->predicted_path_length[link - 2] / L;
          double a = 0, b = 1;
          for (int k = 0; k < 80; ++k) {
            const double m = 0.5 * (a + b);
            ((law == Law::line_cubic ? cubic_timing(m) : quintic_timing(m)).s < u ? a : b) = m;
          }
          EXPECT_NEAR(p->analysis.change_times[link - 1][0], 0.5 * (a + b) * p->T, 1e-6);
          ++checked;
        }
      }
      EXPECT_LT(p->analysis.max_eq10_mismatch, 1e-12);  // eq. 10's split of link 1's rate
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(Analysis, RodTravelAgainstDenseSampling) {
  const Robot& r = paper_robot();
  PlanOptions o;
  o.law = Law::line_cubic, o.T = 20.0;
  auto p = plan(r, kL0, Vec3(0.2, 1.45, -0.3), o);
  ASSERT_TRUE(p.ok());
  std::array<double, 4> travel{};
  Lengths prev = p->trajectory.at(0).l;
  for (int k = 1; k <= 200000; ++k) {
    const Lengths l = p->trajectory.at(20.0 * k / 200000).l;
    for (int i = 0; i < 4; ++i) travel[i] += std::abs(l[i] - prev[i]);
    prev = l;
  }
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(p->analysis.rod_travel[i], travel[i], 1e-9);
}

TEST(Analysis, LeastFeasibleDuration) {
  const Robot& r = paper_robot();
  for (Law law : {Law::link_sine, Law::line_cubic, Law::line_soft}) {
    PlanOptions o;
    o.law = law, o.payload = 15;
    auto p = plan(r, kL0, kTarget, o);
    ASSERT_TRUE(p.ok());
    ASSERT_TRUE(p->least_T.has_value()) << p->least_T_note;
    EXPECT_TRUE(p->T_auto);
    EXPECT_TRUE(p->analysis.feasible);
    o.T = 0.99 * *p->least_T;
    auto q = plan(r, kL0, kTarget, o);
    ASSERT_TRUE(q.ok());
    EXPECT_FALSE(q->analysis.feasible);
    bool speed = false;
    for (const auto& v : q->analysis.violations) speed |= v.kind == Violation::Kind::speed;
    EXPECT_TRUE(speed);
  }
}

// Without figures: the same plan, the same certificate and verdict (the witness as the only violation
// of an infeasible one), and no samples taken
TEST(Analysis, APlanWithoutFiguresHasTheSameVerdict) {
  const Robot& r = paper_robot();
  int feasible = 0, infeasible = 0;
  for (Law law : {Law::link_sine, Law::line_cubic, Law::line_soft, Law::fastest})
    for (double T : {0.0, 2.0, 12.0}) {
      PlanOptions o;
      o.law = law, o.payload = 15, o.find_least_T = false;
      if (T > 0) o.T = T;
      auto a = plan(r, kL0, kTarget, o);
      o.figures = false;
      auto b = plan(r, kL0, kTarget, o);
      ASSERT_TRUE(a.ok() && b.ok());
      EXPECT_EQ(a->T, b->T);
      EXPECT_EQ(a->certificate.verdict, b->certificate.verdict);
      EXPECT_EQ(a->certificate.intervals, b->certificate.intervals);
      EXPECT_EQ(a->analysis.feasible, b->analysis.feasible) << law_name(law) << " T " << T;
      EXPECT_GT(a->analysis.samples, 0);
      EXPECT_EQ(b->analysis.samples, 0);
      if (!b->analysis.feasible) {
        ++infeasible;
        ASSERT_EQ(b->analysis.violations.size(), 1u);
        EXPECT_EQ(b->analysis.violations[0].kind, b->certificate.kind);
      } else {
        ++feasible;
        EXPECT_TRUE(b->analysis.violations.empty());
      }
    }
  EXPECT_GE(feasible, 6);
  EXPECT_GE(infeasible, 2);
}

TEST(Analysis, NoDurationIsAnAnswerWithItsReason) {
  // 500 kg: the static forces alone exceed the limits along the path, whatever the timing
  const Robot& r = paper_robot();
  for (Law law : {Law::fastest, Law::link_sine, Law::line_cubic}) {
    PlanOptions o;
    o.law = law, o.payload = 500;
    auto p = plan(r, kL0, kTarget, o);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->verdict, Plan::Verdict::no_duration) << law_name(law);
    EXPECT_FALSE(p->least_T.has_value());
    EXPECT_FALSE(p->analysis.feasible);
    EXPECT_EQ(p->least_T_note.rfind("no duration", 0), 0u) << p->least_T_note;
    ASSERT_FALSE(p->analysis.violations.empty());
    EXPECT_EQ(p->analysis.violations[0].kind, Violation::Kind::force);
    if (law != Law::fastest) {
      // the headline's amount is its detail's: the worst violation of the move analysed, in the same form
      const auto worst = *std::max_element(p->analysis.violations.begin(), p->analysis.violations.end(),
                                           [](const auto& a, const auto& b) { return a.amount < b.amount; });
      char amount[32];
      std::snprintf(amount, sizeof amount, "by %.3g N", worst.amount);
      EXPECT_NE(p->least_T_note.find(amount), std::string::npos) << p->least_T_note;
      EXPECT_NE(describe(worst).find(std::string("up to ") + (amount + 3)), std::string::npos) << describe(worst);
    }
  }
  // and 15 kg finds one
  PlanOptions o;
  o.law = Law::fastest, o.payload = 15;
  auto p = plan(paper_robot(), kL0, kTarget, o);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->verdict, Plan::Verdict::feasible);
}

TEST(Analysis, FastestAgainstBoundsAndRefinement) {
  const Robot& r = paper_robot();
  PlanOptions o;
  o.law = Law::fastest, o.payload = 15;
  auto p = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_TRUE(p->analysis.feasible);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(p->analysis.sign_changes[i], 0);
  ASSERT_TRUE(p->topp.has_value());
  EXPECT_GE(p->T, p->topp->T_lower_any);
  EXPECT_GE(p->T, p->topp->T_lower_path);
  // at the limit: the same timing run 1 % faster breaks a limit
  TabulatedTiming faster = p->topp->timing;
  for (double& t : faster.t) t *= 0.99;
  for (double& v : faster.sd) v /= 0.99;
  for (double& a : faster.sdd) a /= 0.99 * 0.99;
  const Trajectory quick = Trajectory::link_space_timed(r, p->l0, p->lk, faster);
  EXPECT_FALSE(feasible(r, quick, 15, 0.005));
  o.law = Law::link_sine;
  auto s = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(s.ok());
  EXPECT_LT(p->T, *s->least_T);  // faster than the sine law's least duration
  // the grid: every grid's timing keeps the limits on whole segments, so the duration falls towards
  // the optimum as the grid refines, about halving its excess each time (docs/model.md has the study);
  // from the default 800 intervals to 1600 it moves by 0.07 % here
  auto a = fastest_timing(r, p->l0, p->lk, 15, 800), b = fastest_timing(r, p->l0, p->lk, 15, 1600);
  auto c = fastest_timing(r, p->l0, p->lk, 15, 400);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_GE(a->T, b->T - 1e-9);
  EXPECT_GE(c->T, a->T - 1e-9);
  EXPECT_NEAR(a->T, b->T, 2e-3 * b->T);
}

TEST(Analysis, Eq17EndTilt) {
  const Robot& r = paper_robot();
  const double phi0 = forward_kinematics(r, kL0)->phi;
  PlanOptions o;
  o.law = Law::line_soft, o.phi_law = PhiLaw::eq17, o.mu = 6, o.T = 30.0;
  auto p = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->qk.phi, 12 * phi0 / 18, 1e-15);
  EXPECT_NEAR(p->trajectory.at(30.0).q.phi, 12 * phi0 / 18, 1e-12);
  // ending on eq. 4's tilt reports the mu that does so
  o.phi_law = PhiLaw::positioning;
  auto q = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(q.ok());
  EXPECT_NEAR(12 * phi0 / (12 + q->mu), q->qk.phi, 1e-12);
}

TEST(Analysis, ThePapersExperimentAsWrittenIsInfeasible) {
  const Robot& r = paper_robot();
  PlanOptions o;
  o.law = Law::line_cubic, o.T = 7.1, o.payload = 15;
  auto p = plan(r, kL0, Vec3(0.3, 1.5, -0.7), o);
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE(p->target_reachable);
  EXPECT_FALSE(p->analysis.feasible);
  EXPECT_FALSE(p->least_T.has_value());
  // the straight line makes links 1, 2 and 3 reverse, as the paper reports
  EXPECT_EQ(p->analysis.sign_changes[0], 1);
  EXPECT_EQ(p->analysis.sign_changes[1], 1);
  EXPECT_EQ(p->analysis.sign_changes[2], 1);
  // pulled back to what the links hold, every law has a feasible duration
  const Vec3 M0 = forward_kinematics(r, kL0)->p_OM;
  auto Mf = farthest_holdable(r, kL0, M0, Vec3(0.3, 1.5, -0.7), 15, 0.9);
  ASSERT_TRUE(Mf.has_value());
  for (Law law : {Law::link_sine, Law::line_cubic, Law::line_soft, Law::fastest}) {
    PlanOptions f;
    f.law = law, f.payload = 15, f.hold_forces = true, f.hold_fraction = 0.9;
    auto q = plan(r, kL0, *Mf, f);
    ASSERT_TRUE(q.ok()) << q.error().message;
    EXPECT_TRUE(q->analysis.feasible) << law_name(law);
  }
}

TEST(Analysis, BadInput) {
  const Robot& r = paper_robot();
  PlanOptions o;
  o.T = -1.0;
  EXPECT_FALSE(plan(r, kL0, kTarget, o).ok());
  o.T = 5.0, o.dt = 0;
  EXPECT_FALSE(plan(r, kL0, kTarget, o).ok());
  o.dt = 0.01, o.payload = NAN;
  EXPECT_FALSE(plan(r, kL0, kTarget, o).ok());
  o.payload = 0;
  EXPECT_FALSE(plan(r, Lengths{1.4, 1.5, 1.352, 3.0}, kTarget, o).ok());
  EXPECT_FALSE(plan(r, kL0, Vec3(INFINITY, 0, 0), o).ok());
}

TEST(Planner, HoldForcesNeverChoosesAnEndTiltWithNoDuration) {
  // the demo's target with 15 kg: the end tilt that holds the payload right at link 4's limit leaves the
  // line-cubic law, whose acceleration at the end is not zero, no duration at all; a tilt with room to
  // spare is chosen instead, and the move is feasible
  const Robot& r = paper_robot();
  const Vec3 target(0.126173, 1.38848, -0.275041);
  PlanOptions o;
  o.law = Law::line_cubic, o.payload = 15, o.hold_forces = true;
  auto p = plan(r, kL0, target, o);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->verdict, Plan::Verdict::feasible) << p->least_T_note;
  EXPECT_TRUE(p->analysis.feasible) << p->least_T_note;
  // the retry's tilt is the reasons' last line
  ASSERT_FALSE(p->reasons.empty());
  EXPECT_EQ(p->reasons.back().rfind("the end tilt holds the payload within", 0), 0u) << p->reasons.back();
  EXPECT_TRUE(p->target_reachable);
  EXPECT_NE(p->least_T_note.find("within"), std::string::npos) << p->least_T_note;
  // its end holds the payload at rest below the limit, by what the margin leaves
  auto F = inverse_dynamics(r, p->qk, Vec4::Zero(), 15);
  ASSERT_TRUE(F.ok());
  EXPECT_LT(F->cwiseAbs().maxCoeff(), r.spec.force_max * (1 - 0.5e-3));
  // where the limit's edge has a duration, nothing changes: link-sine ends at rest with no acceleration
  o.law = Law::link_sine;
  auto q = plan(r, kL0, target, o);
  ASSERT_TRUE(q.ok());
  EXPECT_NE(q->verdict, Plan::Verdict::no_duration);
  EXPECT_EQ(q->least_T_note.find("its edge left no duration"), std::string::npos) << q->least_T_note;
}

// A re-target's plan: a running move taken over at its state mid-way, to another target at rest, by the
// blend law. Its start is that state; it is certified at its T and not a little below it (the scan's
// bisection), and dense samples of it keep every limit; a given T is taken as given; a state that is not
// finite is refused.
TEST(Analysis, ARetargetIsPlannedFromTheRunningMovesState) {
  const Robot& r = paper_robot();
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  PlanOptions o;
  o.payload = 5;
  auto first = plan(r, l0, Vec3(0.1, 1.4, 0.2), o);
  ASSERT_TRUE(first.ok() && first->analysis.feasible);
  int planned = 0;
  for (double at : {0.25, 0.5, 0.7}) {
    const MotionState s = first->trajectory.at(at * first->T);
    PlanOptions eo = o;
    eo.T = 10, eo.find_least_T = false, eo.figures = false;
    auto end = plan(r, s.l, Vec3(-0.2, 1.2, 0.6), eo);
    ASSERT_TRUE(end.ok() && end->target_reachable);
    const auto t0 = std::chrono::steady_clock::now();
    auto b = plan_blend(r, s, *end, o);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(b.ok()) << b.error().message;
    ASSERT_EQ(b->verdict, Plan::Verdict::feasible) << b->least_T_note;
    EXPECT_TRUE(b->analysis.feasible);
    EXPECT_EQ(b->law, Law::blend);
    const MotionState b0 = b->trajectory.at(0);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(b0.l[i], s.l[i], 1e-15);
      EXPECT_NEAR(b0.ld[i], s.ld[i], 1e-14);
      EXPECT_NEAR(b->trajectory.at(b->T).l[i], end->lk[i], 1e-14);
    }
    EXPECT_TRUE(certify(r, b->trajectory, o.payload)->feasible());
    EXPECT_FALSE(certify(r, Trajectory::blend(r, s.l, Vec4(s.ld[0], s.ld[1], s.ld[2], s.ld[3]), Vec4(s.ldd[0], s.ldd[1], s.ldd[2], s.ldd[3]),
                                              end->lk, b->T * (1 - 2.5e-3)), o.payload)->feasible())
        << "certified a little below the least T found";
    // dense samples (every 2 ms) of the plan keep every rod speed and force limit
    for (double t = 0; t <= b->T; t += 2e-3) {
      LinkFrame f;
      const MotionState m = b->trajectory.at(t, &f);
      ASSERT_TRUE(m.ok);
      auto F = inverse_dynamics(r, f, m.qdd, o.payload);
      ASSERT_TRUE(F.ok());
      for (int i = 0; i < 4; ++i) {
        EXPECT_LE(std::abs(m.ld[i]), speed_limit(r, (*F)[i], m.ld[i]) + 1e-9) << "t " << t;
        EXPECT_LE(std::abs((*F)[i]), r.spec.force_max + 1e-6) << "t " << t;
      }
    }
    auto rest = plan(r, s.l, Vec3(-0.2, 1.2, 0.6), o);  // (the same move from rest there, for the figure)
    ASSERT_TRUE(rest.ok());
    std::printf("[ retarget ] at %.0f %% of the move: T = %.3f s (from rest there: %.3f s), planned in %.1f ms\n", 100 * at, b->T, rest->T, took * 1e3);
    // a given T: that one, its verdict the certificate's
    PlanOptions go = o;
    go.T = 0.3;
    auto fast = plan_blend(r, s, *end, go);
    ASSERT_TRUE(fast.ok());
    EXPECT_EQ(fast->T, 0.3);
    EXPECT_EQ(fast->verdict, Plan::Verdict::infeasible);
    EXPECT_FALSE(fast->analysis.feasible);
    EXPECT_FALSE(fast->analysis.violations.empty());
    ++planned;
  }
  EXPECT_EQ(planned, 3);
  MotionState bad = first->trajectory.at(1.0);
  bad.ld[2] = std::nan("");
  PlanOptions eo = o;
  eo.T = 10, eo.find_least_T = false, eo.figures = false;
  auto end = plan(r, l0, Vec3(-0.2, 1.2, 0.6), eo);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(plan_blend(r, bad, *end, o).ok());
}

// ---- the plan's verdict (issue 24): one per verdict, each from a case whose outcome is known apart from
// the planner, and each agreeing with analysis.feasible and the certificate ----------------------------

namespace {

// Dense samples (every 1 ms) of a move against the rods' load-dependent speed limits and the force limit:
// the first broken, as kind and link (nullopt where none is), found without the certificate
std::optional<std::pair<Violation::Kind, int>> first_broken_by_samples(const Robot& r, const Trajectory& tr, double payload) {
  for (double t = 0; t <= tr.duration(); t += 1e-3) {
    LinkFrame f;
    const MotionState m = tr.at(t, &f);
    if (!m.ok) return std::make_pair(Violation::Kind::pose, 0);
    auto F = inverse_dynamics(r, f, m.qdd, payload);
    if (!F.ok()) return std::make_pair(Violation::Kind::pose, 0);
    for (int i = 0; i < 4; ++i) {
      if (std::abs(m.ld[i]) > speed_limit(r, (*F)[i], m.ld[i]) + 1e-9) return std::make_pair(Violation::Kind::speed, i + 1);
      if (std::abs((*F)[i]) > r.spec.force_max + 1e-6) return std::make_pair(Violation::Kind::force, i + 1);
    }
  }
  return std::nullopt;
}

bool any_reason_has(const Plan& p, const std::string& s) {
  return std::any_of(p.reasons.begin(), p.reasons.end(), [&](const std::string& x) { return x.find(s) != std::string::npos; });
}

}  // namespace

TEST(Planner, VerdictNames) {
  EXPECT_STREQ(verdict_name(Plan::Verdict::feasible), "feasible");
  EXPECT_STREQ(verdict_name(Plan::Verdict::infeasible), "infeasible");
  EXPECT_STREQ(verdict_name(Plan::Verdict::no_duration), "no_duration");
}

// The demo's (and the README's) move with T auto: 5.075 s, certified feasible (README, "From C++"); dense
// samples of it keep every speed and force limit
TEST(Planner, VerdictFeasibleForTheDemosMove) {
  const Robot& r = paper_robot();
  auto p = plan(r, kL0, kTarget, PlanOptions{});
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->verdict, Plan::Verdict::feasible);
  EXPECT_TRUE(p->T_auto);
  EXPECT_NEAR(p->T, 5.075, 5e-4);
  ASSERT_TRUE(p->least_T.has_value());
  EXPECT_EQ(p->T, *p->least_T);
  EXPECT_FALSE(first_broken_by_samples(r, p->trajectory, 0).has_value());
  // the verdict agrees with the figures' flag, the certificate, and the certificate made again
  EXPECT_TRUE(p->analysis.feasible);
  EXPECT_TRUE(p->analysis.violations.empty());
  EXPECT_TRUE(p->certificate.feasible());
  EXPECT_TRUE(certify(r, p->trajectory, 0)->feasible());
  // its reasons: the certificate's line, then how T was found
  ASSERT_EQ(p->reasons.size(), 2u);
  EXPECT_EQ(p->reasons[0], describe(p->certificate));
  EXPECT_EQ(p->reasons[1].rfind("T the least certified duration", 0), 0u) << p->reasons[1];
  // a T given above it: feasible too, and said to be given
  PlanOptions o;
  o.T = 8.0;
  auto g = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->verdict, Plan::Verdict::feasible);
  EXPECT_FALSE(g->T_auto);
  ASSERT_EQ(g->reasons.size(), 2u);
  EXPECT_EQ(g->reasons[1].rfind("T given", 0), 0u) << g->reasons[1];
}

// The same move at 0.95 times its least T: the rods run 1/0.95 times as fast, and dense samples find a
// limit broken; the verdict is infeasible and its reasons name that limit
TEST(Planner, VerdictInfeasibleBelowTheLeastDurationNamesTheLimit) {
  const Robot& r = paper_robot();
  auto least = plan(r, kL0, kTarget, PlanOptions{});
  ASSERT_TRUE(least.ok() && least->least_T);
  PlanOptions o;
  o.T = 0.95 * *least->least_T;
  auto p = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(p.ok()) << p.error().message;
  const auto broken = first_broken_by_samples(r, p->trajectory, 0);
  ASSERT_TRUE(broken.has_value()) << "dense samples keep every limit at 0.95 T";
  EXPECT_EQ(p->verdict, Plan::Verdict::infeasible);
  EXPECT_FALSE(p->T_auto);
  EXPECT_FALSE(p->analysis.feasible);
  EXPECT_EQ(p->certificate.verdict, Certificate::Verdict::infeasible);
  EXPECT_FALSE(certify(r, p->trajectory, 0)->feasible());
  // one reason per violation, each its description, then the least feasible T; the limit the samples
  // broke among them
  ASSERT_EQ(p->reasons.size(), p->analysis.violations.size() + 1);
  for (size_t k = 0; k < p->analysis.violations.size(); ++k) EXPECT_EQ(p->reasons[k], describe(p->analysis.violations[k]));
  EXPECT_EQ(p->reasons.back().rfind("T given; the least feasible is 5.07", 0), 0u) << p->reasons.back();
  const std::string name = broken->first == Violation::Kind::speed
                               ? "rod " + std::to_string(broken->second) + " faster than its load-dependent limit"
                               : "link " + std::to_string(broken->second) + " force past its limit";
  EXPECT_TRUE(any_reason_has(*p, name)) << name << " not among the reasons; the first: " << p->reasons[0];
}

// 500 kg: the links cannot hold it at rest at the start (eq. 3 with no motion), where a link-sine move
// begins with neither rate nor acceleration, so no duration can work; the verdict is no_duration, T null
// in the JSON, and the reasons say why and then what the slow move analysed breaks
TEST(Planner, VerdictNoDurationForAPayloadTheLinksCannotHoldAtRest) {
  const Robot& r = paper_robot();
  auto F0 = inverse_dynamics(r, *forward_kinematics(r, kL0), Vec4::Zero(), 500);
  ASSERT_TRUE(F0.ok());
  ASSERT_GT(F0->cwiseAbs().maxCoeff(), r.spec.force_max) << "500 kg is held at rest at the start";
  const MotionState s0 = Trajectory::link_space(r, kL0, kL0, 10).at(0);  // (any link-sine move: at rest at t = 0)
  for (int i = 0; i < 4; ++i) EXPECT_EQ(s0.ldd[i], 0.0);
  PlanOptions o;
  o.payload = 500;
  auto p = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->verdict, Plan::Verdict::no_duration);
  EXPECT_FALSE(p->least_T.has_value());
  EXPECT_FALSE(p->analysis.feasible);
  EXPECT_FALSE(p->certificate.feasible());
  EXPECT_FALSE(certify(r, p->trajectory, 500)->feasible());
  ASSERT_FALSE(p->reasons.empty());
  EXPECT_EQ(p->reasons[0], p->least_T_note);
  EXPECT_EQ(p->reasons[0].rfind("no duration", 0), 0u) << p->reasons[0];
  EXPECT_EQ(p->reasons.size(), 1 + p->analysis.violations.size());
  EXPECT_TRUE(any_reason_has(*p, "force past its limit")) << p->reasons[0];
  // a T given changes nothing of the search: there is still none
  o.T = 20.0;
  auto g = plan(r, kL0, kTarget, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->verdict, Plan::Verdict::infeasible) << "a given T is a duration: it breaks a limit";
  EXPECT_FALSE(g->analysis.feasible);
  EXPECT_EQ(g->reasons.back().rfind("T given; no duration", 0), 0u) << g->reasons.back();
}
