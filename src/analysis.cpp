#include "tripod/analysis.hpp"

#include "roots.hpp"
#include "sample_batch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tripod {

double speed_limit(const Robot& r, double F, double ld) {
  const RobotSpec& s = r.spec;
  const double against = ld > 0 ? F : ld < 0 ? -F : std::abs(F);
  const double load = std::clamp(against / s.force_max, 0.0, 1.0);
  return s.speed_unloaded - (s.speed_unloaded - s.speed_full_load) * load;
}

namespace {

double angle(const Vec3& a, const Vec3& b) {
  const double c = a.dot(b) / (a.norm() * b.norm());
  return std::acos(std::clamp(c, -1.0, 1.0));
}

// gathers violations by kind and link
struct Gather {
  std::vector<Violation> v;
  void add(Violation::Kind k, int link, HingeId h, double t, double amount) {
    for (auto& x : v)
      if (x.kind == k && x.link == link && (k != Violation::Kind::hinge || x.hinge == h)) {
        if (amount > x.amount) x.amount = amount, x.during->t_worst = t;
        return;
      }
    v.push_back(Violation::of_move(k, link, h, t, t, amount));
  }
};

// the violations of sample j of a block (one that is not clean)
void gather(const Robot& r, const detail::SampleBlock& b, int j, Gather& g) {
  using K = Violation::Kind;
  const double t = b.t[j];
  if (b.ok[j] == 0) {
    g.add(K::pose, 0, HingeId::A, t, 0);
    return;
  }
  Lengths l;
  std::array<double, kHingeCount> cosines{};
  for (int i = 0; i < 4; ++i) l[i] = b.l[i][j];
  for (int h = 0; h < kHingeCount; ++h) cosines[h] = b.cosine[h][j];
  // (from the lengths and cosines: too_short, too_long and hinge only)
  for (const Violation& v : check_limits(r, l, cosines)) g.add(v.kind, v.link, v.hinge, t, v.amount);
  for (int i = 0; i < 4; ++i) {
    const double F = b.F[i][j], ld = b.ld[i][j];
    const double margin = speed_limit(r, F, ld) - std::abs(ld);
    if (margin < 0) g.add(K::speed, i + 1, HingeId::A, t, -margin);
    if (std::abs(F) > r.spec.force_max) g.add(K::force, i + 1, HingeId::A, t, std::abs(F) - r.spec.force_max);
  }
}

// where rod i's rate, positive at a when pos_a, changes sign in [a, b], by bisection
double bisect_rate(const Trajectory& tr, int i, double a, double b, bool pos_a) {
  for (int it = 0; it < 60; ++it) {
    const double m = 0.5 * (a + b);
    ((tr.rate(m, i + 1) > 0) == pos_a ? a : b) = m;
  }
  return 0.5 * (a + b);
}

int sample_count(double T, double dt) { return std::max(2, static_cast<int>(std::ceil(T / dt - 1e-9))); }

// puts samples k0, k0 + 1, ... (up to the last, n) of the grid t_k = min(T, k dt) into the block and
// evaluates it; lanes past the last repeat it
void evaluate_samples(const Robot& r, const Trajectory& tr, double payload, double dt, int k0, int n, detail::SampleBlock& b) {
  const double T = tr.duration();
  b.n = std::min(detail::kBlock, n + 1 - k0);
  for (int j = 0; j < detail::kBlock; ++j) b.t[j] = std::min(T, (k0 + std::min(j, b.n - 1)) * dt);
  detail::evaluate(r, tr, payload, b);
}

}  // namespace

bool feasible(const Robot& r, const Trajectory& tr, double payload, double dt) {
  const int n = sample_count(tr.duration(), dt);
  detail::SampleBlock b;
  for (int k0 = 0; k0 <= n; k0 += detail::kBlock) {
    evaluate_samples(r, tr, payload, dt, k0, n, b);
    if (!b.all_clean) return false;
  }
  return true;
}

LineAngles line_angles(const Robot& r, const Pose& q0, const Pose& qk) {
  LineAngles a;
  const Vec3 d = qk.p_OM - q0.p_OM;
  const double L = d.norm();
  const Vec3 B = p_OB(r), C = p_OC(r), A0 = p_OA(r, q0.phi);
  if (L <= 0) return a;
  a.beta = angle(B - q0.p_OM, d);
  a.gamma = angle(C - q0.p_OM, d);
  a.alpha = angle(q0.p_OM - A0, d);
  const Vec3 dA(0, -r.spec.OA * std::cos(q0.phi), -r.spec.OA * std::sin(q0.phi));
  a.delta = angle(q0.p_OM - A0, dA * (qk.phi >= q0.phi ? 1.0 : -1.0));
  const double l2 = (q0.p_OM - B).norm(), l3 = (q0.p_OM - C).norm();
  const double s2 = l2 * std::cos(a.beta), s3 = l3 * std::cos(a.gamma);
  a.predicted_changes[1] = s2 > 0 && s2 < L;
  a.predicted_changes[2] = s3 > 0 && s3 < L;
  a.predicted_path_length = {a.predicted_changes[1] ? s2 : -1, a.predicted_changes[2] ? s3 : -1};
  return a;
}

Analysis analyse(const Robot& r, const Trajectory& tr, double payload, double dt) {
  Analysis an;
  const double T = tr.duration();
  const int n = sample_count(T, dt);
  Gather g;
  an.min_speed_margin = 1e300;
  std::array<double, 4> prev_ld{};    // the last nonzero rate (only its sign counts), 0 before any
  std::array<double, 4> last_root{};  // where the current monotone piece began: its length
  std::array<double, 4> last_l{};     // the previous sample's lengths
  std::array<double, 4> prev_rate{};  // the previous sample's rates
  double prev_t = 0;
  const double eps = detail::kRateZero;
  detail::SampleBlock b;
  for (int k0 = 0; k0 <= n; k0 += detail::kBlock) {
    evaluate_samples(r, tr, payload, dt, k0, n, b);
    if (!b.all_clean)
      for (int j = 0; j < b.n; ++j)
        if (b.clean[j] == 0) gather(r, b, j, g);
    an.min_speed_margin = std::min(an.min_speed_margin, b.min_speed_margin);
    an.max_eq10_mismatch = std::max(an.max_eq10_mismatch, b.max_eq10);
    an.path_length += b.path;
    for (int i = 0; i < 4; ++i) {
      an.peak_speed[i] = std::max(an.peak_speed[i], b.peak_speed[i]);
      an.peak_force[i] = std::max(an.peak_force[i], b.peak_force[i]);
    }
    // the rods' rate signs: a block whose nonzero rates all keep the last sign changes none
    for (int i = 0; i < 4; ++i) {
      if (k0 > 0 && !(b.rising[i] && b.falling[i])) {
        if (!b.rising[i] && !b.falling[i]) continue;
        const bool up = b.rising[i];
        if (prev_ld[i] == 0 || (prev_ld[i] > 0) == up) {
          prev_ld[i] = up ? 1 : -1;
          continue;
        }
      }
      const double* rate = b.ld[i];
      for (int j = 0; j < b.n; ++j) {
        const double ld = rate[j];
        if (k0 + j == 0) {
          last_root[i] = b.l[i][j], prev_ld[i] = 0;
        } else if (std::abs(ld) > eps) {
          if (prev_ld[i] != 0 && (ld > 0) != (prev_ld[i] > 0)) {
            // a sign change between the previous sample and this one: the root of the analytic rate
            // (the previous rate may be a zero one; the last nonzero one has the other sign)
            const double t = b.t[j], t_prev = j > 0 ? b.t[j - 1] : prev_t;
            const double ld_prev = j > 0 ? rate[j - 1] : prev_rate[i];
            const double tc = ld_prev == 0 || (ld_prev > 0) == (ld > 0)
                                  ? bisect_rate(tr, i, t_prev, t, prev_ld[i] > 0)
                                  : detail::illinois([&](double tm) { return tr.rate(tm, i + 1); }, t_prev, t, ld_prev, ld);
            an.change_times[i].push_back(tc);
            const double lc = tr.at(tc).l[i];
            an.rod_travel[i] += std::abs(lc - last_root[i]);
            last_root[i] = lc;
          }
          prev_ld[i] = ld;
        }
      }
    }
    const int last = b.n - 1;
    for (int i = 0; i < 4; ++i) last_l[i] = b.l[i][last], prev_rate[i] = b.ld[i][last], an.final_force[i] = b.F[i][last];
    for (int c = 0; c < 3; ++c) b.prev_M[c] = b.M[c][last];
    b.has_prev = true;
    prev_t = b.t[last];
  }
  for (int i = 0; i < 4; ++i) {
    an.rod_travel[i] += std::abs(last_l[i] - last_root[i]);
    an.sign_changes[i] = static_cast<int>(an.change_times[i].size());
    an.total_travel += an.rod_travel[i];
  }
  an.samples = n + 1;
  an.violations = g.v;
  an.feasible = g.v.empty();
  an.final = tr.at(prev_t);
  return an;
}

}  // namespace tripod
