// The checks' block kernel (src/sample_batch*.cpp) against the per-sample functions it stands for:
// Trajectory::at, inverse_dynamics, hinge_cosines, the limits; and analyse()/feasible() against a
// sample-by-sample analysis written here from those functions alone. Every kernel this processor
// runs is checked (AVX-512, AVX2 and the baseline on an x86-64 with AVX-512).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "../src/sample_batch.hpp"
#include "test_util.hpp"
#include "tripod/analysis.hpp"
#include "tripod/topp.hpp"

namespace tripod {
namespace {

using test::paper_robot;

struct RefSample {
  MotionState m;
  LinkFrame f;
  Vec4 F = Vec4::Zero();
  bool ok = false;                       // pose, rates, forces found
  std::array<double, kHingeCount> cosines{};
  double margin = 0;                     // min over links of speed limit - |ld|
  bool clean = false;                    // ok and every limit kept
  double closeness = 1e300;              // the smallest distance of any tested quantity to its limit
};

RefSample reference(const Robot& r, const Trajectory& tr, double t, double payload) {
  RefSample s;
  s.m = tr.at(t, &s.f);
  if (s.m.ok) {
    if (auto F = inverse_dynamics(r, s.f, s.m.qdd, payload)) s.F = *F, s.ok = true;
  }
  if (!s.ok) return s;
  s.cosines = hinge_cosines(r, s.f);
  bool keeps = true;
  for (int i = 0; i < 4; ++i) {
    const Range& rg = r.spec.length[i];
    keeps &= rg.contains(s.m.l[i]);
    s.closeness = std::min({s.closeness, std::abs(s.m.l[i] - rg.min), std::abs(s.m.l[i] - rg.max)});
  }
  if (r.spec.hinge_limits)
    for (int h = 0; h < kHingeCount; ++h)
      if (r.hinge_active(static_cast<HingeId>(h))) {
        keeps &= s.cosines[h] >= r.spec.hinge[h].cos_half_angle;
        s.closeness = std::min(s.closeness, std::abs(s.cosines[h] - r.spec.hinge[h].cos_half_angle));
      }
  s.margin = 1e300;
  for (int i = 0; i < 4; ++i) {
    const double mi = speed_limit(r, s.F[i], s.m.ld[i]) - std::abs(s.m.ld[i]);
    s.margin = std::min(s.margin, mi);
    keeps &= mi >= 0 && std::abs(s.F[i]) <= r.spec.force_max;
    s.closeness = std::min({s.closeness, std::abs(mi), std::abs(std::abs(s.F[i]) - r.spec.force_max) / r.spec.force_max});
  }
  s.clean = keeps;
  return s;
}

// the moves the tests run: every law between random poses of the service area, at durations from
// far too fast to slow, with and without payload
struct Move {
  Trajectory tr;
  double payload;
  std::string name;
};

std::vector<Move> moves(const Robot& r, unsigned seed, int pairs) {
  const std::vector<Pose> poses = test::sample_poses(r, 2 * pairs, seed);
  std::vector<Move> out;
  // durations against the shortest the unloaded rod speed allows the sine law (peak rate 2 dl / T)
  const double factors[] = {0.6, 1.5, 4.0};
  for (int k = 0; k < pairs; ++k) {
    const Pose& q0 = poses[2 * k];
    const Pose& qk = poses[2 * k + 1];
    const Lengths l0 = inverse_kinematics(r, q0), lk = inverse_kinematics(r, qk);
    double dl = 0;
    for (int i = 0; i < 4; ++i) dl = std::max(dl, std::abs(lk[i] - l0[i]));
    const double payload = k % 2 ? 15.0 : 0.0;
    const double T = std::max(0.5, factors[k % 3] * 2 * dl / r.spec.speed_unloaded);
    char name[64];
    std::snprintf(name, sizeof name, "pair %d, T %.2f s, payload %.0f kg", k, T, payload);
    out.push_back({Trajectory::link_space(r, l0, lk, T), payload, std::string("link-sine ") + name});
    out.push_back({Trajectory::line(r, Law::line_cubic, q0, qk, T), payload, std::string("line-cubic ") + name});
    out.push_back({Trajectory::line(r, Law::line_soft, q0, qk, T), payload, std::string("line-soft ") + name});
    if (k % 4 == 0) {
      if (auto tp = fastest_timing(r, l0, lk, payload))
        out.push_back({Trajectory::link_space_timed(r, l0, lk, tp->timing), payload, std::string("fastest ") + name});
    }
    // a link-space move towards lengths that cannot be assembled: no pose after a while
    if (k % 3 == 1) {
      Lengths far = lk;
      far[0] = 3.0;
      out.push_back({Trajectory::link_space(r, l0, far, T), payload, std::string("link-sine to no pose ") + name});
    }
  }
  return out;
}

std::vector<double> grid(double T, double dt) {
  const int n = std::max(2, static_cast<int>(std::ceil(T / dt - 1e-9)));
  std::vector<double> t;
  for (int k = 0; k <= n; ++k) t.push_back(std::min(T, k * dt));
  return t;
}

void expect_near_rel(double a, double b, double rel, const char* what, const std::string& where) {
  EXPECT_LE(std::abs(a - b), rel * (1 + std::abs(b))) << what << " at " << where << ": " << a << " against " << b;
}

TEST(SampleBatch, EveryKernelMatchesThePerSampleFunctions) {
  ASSERT_GE(detail::kernel_count(), 1);
  std::printf("kernels on this processor:");
  for (int k = 0; k < detail::kernel_count(); ++k) std::printf(" %s", detail::kernel(k).name);
  std::printf(" (in use: %s)\n", detail::evaluate_arch());
  EXPECT_STREQ(detail::evaluate_arch(), detail::kernel(0).name);
  // (and a robot assembled on the mirror branch, behind its base: the kernel's pose on that branch)
  RobotSpec mirror = test::without_hinges(paper_robot()).spec;
  mirror.assembly = Branch::mirror;
  for (const Robot& r : {paper_robot(), test::without_hinges(paper_robot()), *make_robot(mirror)}) {
    int compared = 0, not_ok = 0, dirty = 0, edge = 0;
    for (const Move& mv : moves(r, 7, 12)) {
      const std::vector<double> ts = grid(mv.tr.duration(), 0.037);
      for (int kk = 0; kk < detail::kernel_count(); ++kk) {
        const detail::Kernel kern = detail::kernel(kk);
        for (size_t k0 = 0; k0 < ts.size(); k0 += detail::kBlock) {
          detail::SampleBlock b;
          b.n = static_cast<int>(std::min<size_t>(detail::kBlock, ts.size() - k0));
          for (int j = 0; j < detail::kBlock; ++j) b.t[j] = ts[k0 + std::min(j, b.n - 1)];
          kern.evaluate(r, mv.tr, mv.payload, b);
          for (int j = 0; j < b.n; ++j) {
            const RefSample s = reference(r, mv.tr, b.t[j], mv.payload);
            const std::string where = mv.name + " t " + std::to_string(b.t[j]) + " (" + kern.name + ")";
            for (int i = 0; i < 4; ++i) {
              expect_near_rel(b.l[i][j], s.m.l[i], 1e-12, "l", where);
              expect_near_rel(b.ld[i][j], s.m.ld[i], 1e-12, "ld", where);
            }
            const bool near_singular = std::abs(s.f.sing.measure - r.spec.singularity_threshold) < 1e-9;
            if (!near_singular) {
              EXPECT_EQ(b.ok[j] != 0, s.ok) << where;
            }
            if (!s.ok || b.ok[j] == 0) {
              ++not_ok;
              EXPECT_EQ(b.clean[j], 0) << where;
              continue;
            }
            ++compared;
            for (int i = 0; i < 3; ++i) expect_near_rel(b.M[i][j], s.m.q.p_OM[i], 1e-12, "M", where);
            for (int i = 0; i < 4; ++i) expect_near_rel(b.F[i][j], s.F[i], 1e-9, "F", where);
            for (int h = 0; h < kHingeCount; ++h) expect_near_rel(b.cosine[h][j], s.cosines[h], 1e-12, "hinge cosine", where);
            expect_near_rel(b.speed_margin[j], s.margin, 1e-12, "speed margin", where);
            if (s.closeness < 1e-9) {
              ++edge;  // on a limit to rounding: either verdict is right
              continue;
            }
            EXPECT_EQ(b.clean[j] != 0, s.clean) << where;
            dirty += !s.clean;
          }
        }
      }
    }
    // the moves reach every case: clean samples, broken limits, poses not found
    EXPECT_GT(compared, 10000);
    EXPECT_GT(dirty, 500);
    EXPECT_GT(compared - dirty, 2000);
    std::printf("%s: %d samples compared (%d breaking a limit), %d without a pose, %d on a limit to rounding\n",
                r.spec.hinge_limits ? "hinge limits" : "no hinge limits", compared, dirty, not_ok, edge);
  }
}

// analyse() as it was written before the block kernel: one sample at a time from the per-sample
// functions (the violations gathered by kind and link, sign changes by bisection on the rate)
Analysis sample_by_sample(const Robot& r, const Trajectory& tr, double payload, double dt) {
  using K = Violation::Kind;
  Analysis an;
  std::vector<Violation>& v = an.violations;
  auto add = [&](K k, int link, HingeId h, double t, double amount) {
    for (auto& x : v)
      if (x.kind == k && x.link == link && (k != K::hinge || x.hinge == h)) {
        if (amount > x.amount) x.amount = amount, x.during->t_worst = t;
        return;
      }
    v.push_back(Violation::of_move(k, link, h, t, t, amount));
  };
  const std::vector<double> ts = grid(tr.duration(), dt);
  an.min_speed_margin = 1e300;
  std::array<double, 4> last_sign{}, root{};
  RefSample prev;
  for (size_t k = 0; k < ts.size(); ++k) {
    const double t = ts[k];
    const RefSample s = reference(r, tr, t, payload);
    if (!s.ok) {
      add(K::pose, 0, HingeId::A, t, 0);
    } else {
      for (const Violation& x : check_limits(r, s.m.l, s.cosines)) add(x.kind, x.link, x.hinge, t, x.amount);
      for (int i = 0; i < 4; ++i) {
        const double mi = speed_limit(r, s.F[i], s.m.ld[i]) - std::abs(s.m.ld[i]);
        an.min_speed_margin = std::min(an.min_speed_margin, mi);
        if (mi < 0) add(K::speed, i + 1, HingeId::A, t, -mi);
        if (std::abs(s.F[i]) > r.spec.force_max) add(K::force, i + 1, HingeId::A, t, std::abs(s.F[i]) - r.spec.force_max);
      }
    }
    for (int i = 0; i < 4; ++i) {
      an.peak_speed[i] = std::max(an.peak_speed[i], std::abs(s.m.ld[i]));
      an.peak_force[i] = std::max(an.peak_force[i], std::abs(s.F[i]));
    }
    if (k == 0) {
      for (int i = 0; i < 4; ++i) root[i] = s.m.l[i];
    } else {
      an.path_length += (s.m.q.p_OM - prev.m.q.p_OM).norm();  // at() leaves q at 0 where it finds no pose
      for (int i = 0; i < 4; ++i) {
        const double ld = s.m.ld[i];
        if (std::abs(ld) <= 1e-9) continue;
        if (last_sign[i] != 0 && (ld > 0) != (last_sign[i] > 0)) {
          double a = prev.m.t, b = t;
          for (int it = 0; it < 60; ++it) {
            const double m = 0.5 * (a + b);
            ((tr.at(m).ld[i] > 0) == (last_sign[i] > 0) ? a : b) = m;
          }
          const double tc = 0.5 * (a + b);
          an.change_times[i].push_back(tc);
          an.rod_travel[i] += std::abs(tr.at(tc).l[i] - root[i]);
          root[i] = tr.at(tc).l[i];
        }
        last_sign[i] = ld > 0 ? 1 : -1;
      }
    }
    prev = s;
  }
  for (int i = 0; i < 4; ++i) {
    an.rod_travel[i] += std::abs(prev.m.l[i] - root[i]);
    an.sign_changes[i] = static_cast<int>(an.change_times[i].size());
    an.total_travel += an.rod_travel[i];
  }
  an.samples = static_cast<int>(ts.size());
  an.feasible = v.empty();
  return an;
}

TEST(SampleBatch, AnalysisMatchesASampleBySampleOne) {
  const Robot& r = paper_robot();
  int n_feasible = 0, n_infeasible = 0, kinds_seen = 0, changes = 0;
  std::array<bool, 6> kind_seen{};
  for (const Move& mv : moves(r, 11, 16))
    for (double dt : {0.05, 0.0131, 0.4}) {
      const Analysis a = analyse(r, mv.tr, mv.payload, dt);
      const Analysis e = sample_by_sample(r, mv.tr, mv.payload, dt);
      const std::string where = mv.name + ", dt " + std::to_string(dt);
      ASSERT_EQ(a.samples, e.samples) << where;
      EXPECT_EQ(a.feasible, e.feasible) << where;
      EXPECT_EQ(feasible(r, mv.tr, mv.payload, dt), e.feasible) << where;
      (e.feasible ? n_feasible : n_infeasible) += 1;
      ASSERT_EQ(a.violations.size(), e.violations.size()) << where;
      for (size_t k = 0; k < e.violations.size(); ++k) {
        const Violation &x = a.violations[k], &y = e.violations[k];
        ASSERT_TRUE(x.during && y.during) << where;
        EXPECT_EQ(x.kind, y.kind) << where;
        EXPECT_EQ(x.link, y.link) << where;
        EXPECT_EQ(x.hinge, y.hinge) << where;
        EXPECT_EQ(x.during->t_first, y.during->t_first) << where;
        EXPECT_EQ(x.during->t_worst, y.during->t_worst) << where;
        expect_near_rel(x.amount, y.amount, 1e-9, "violation amount", where);
        kind_seen[static_cast<int>(y.kind)] = true;
      }
      for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(a.sign_changes[i], e.sign_changes[i]) << where << " link " << i + 1;
        changes += e.sign_changes[i];
        if (a.sign_changes[i] == e.sign_changes[i]) {
          for (int c = 0; c < e.sign_changes[i]; ++c) EXPECT_NEAR(a.change_times[i][c], e.change_times[i][c], 1e-9) << where;
        }
        expect_near_rel(a.rod_travel[i], e.rod_travel[i], 1e-9, "rod travel", where);
        expect_near_rel(a.peak_speed[i], e.peak_speed[i], 1e-12, "peak speed", where);
        expect_near_rel(a.peak_force[i], e.peak_force[i], 1e-9, "peak force", where);
      }
      expect_near_rel(a.path_length, e.path_length, 1e-9, "path length", where);
      expect_near_rel(a.min_speed_margin, e.min_speed_margin, 1e-12, "speed margin", where);
    }
  for (bool k : kind_seen) kinds_seen += k;
  EXPECT_GT(n_feasible, 10);
  EXPECT_GT(n_infeasible, 10);
  EXPECT_GT(changes, 10);
  EXPECT_GE(kinds_seen, 4);  // speed, force and at least two of the service area's
  std::printf("%d feasible and %d infeasible analyses, %d kinds of violation, %d sign changes\n", n_feasible,
              n_infeasible, kinds_seen, changes);
}

}  // namespace
}  // namespace tripod
