#include "tripod/analysis.hpp"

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

const char* kind_name(TrajectoryViolation::Kind k) {
  switch (k) {
    case TrajectoryViolation::Kind::too_short: return "too_short";
    case TrajectoryViolation::Kind::too_long: return "too_long";
    case TrajectoryViolation::Kind::hinge: return "hinge";
    case TrajectoryViolation::Kind::speed: return "speed";
    case TrajectoryViolation::Kind::force: return "force";
    case TrajectoryViolation::Kind::pose: return "pose";
  }
  return "?";
}

std::string describe(const TrajectoryViolation& v) {
  char buf[200];
  switch (v.kind) {
    case TrajectoryViolation::Kind::too_short:
    case TrajectoryViolation::Kind::too_long:
      std::snprintf(buf, sizeof buf, "link %d %s by up to %.4f m (from t = %.3f s, worst at %.3f s)", v.link,
                    v.kind == TrajectoryViolation::Kind::too_short ? "too short" : "too long", v.amount, v.t_first, v.t_worst);
      break;
    case TrajectoryViolation::Kind::hinge:
      std::snprintf(buf, sizeof buf, "hinge %s of link %d past its limit by up to %.4f rad (from t = %.3f s, worst at %.3f s)",
                    hinge_name(v.hinge), v.link, v.amount, v.t_first, v.t_worst);
      break;
    case TrajectoryViolation::Kind::speed:
      std::snprintf(buf, sizeof buf, "rod %d faster than its load-dependent limit by up to %.4f m/s (from t = %.3f s, worst at %.3f s)",
                    v.link, v.amount, v.t_first, v.t_worst);
      break;
    case TrajectoryViolation::Kind::force:
      std::snprintf(buf, sizeof buf, "link %d force past its limit by up to %.0f N (from t = %.3f s, worst at %.3f s)", v.link,
                    v.amount, v.t_first, v.t_worst);
      break;
    case TrajectoryViolation::Kind::pose:
      std::snprintf(buf, sizeof buf, "no pose (lengths not assemblable or singular) from t = %.3f s", v.t_first);
      break;
  }
  return buf;
}

namespace {

double angle(const Vec3& a, const Vec3& b) {
  const double c = a.dot(b) / (a.norm() * b.norm());
  return std::acos(std::clamp(c, -1.0, 1.0));
}

// a sampled state with its link forces
struct Sample {
  MotionState m;
  LinkFrame f;  // the pose's geometry, shared by the rates, the forces and the hinge check
  Vec4 F = Vec4::Zero();
  bool F_ok = true;
};

// gathers violations by kind and link
struct Gather {
  std::vector<TrajectoryViolation> v;
  void add(TrajectoryViolation::Kind k, int link, HingeId h, double t, double amount) {
    for (auto& x : v)
      if (x.kind == k && x.link == link && (k != TrajectoryViolation::Kind::hinge || x.hinge == h)) {
        if (amount > x.amount) x.amount = amount, x.t_worst = t;
        return;
      }
    v.push_back({k, link, h, t, t, amount});
  }
};

void check_sample(const Robot& r, const Sample& s, Gather& g, double* min_margin) {
  using K = TrajectoryViolation::Kind;
  const double t = s.m.t;
  if (!s.m.ok || !s.F_ok) {
    g.add(K::pose, 0, HingeId::A, t, 0);
    return;
  }
  const std::array<double, kHingeCount> cosines = r.spec.hinge_limits ? hinge_cosines(r, s.f) : std::array<double, kHingeCount>{};
  // the usual case first, without building a list: every length in range and every hinge in its cone
  bool within = true;
  for (int i = 0; i < 4; ++i) within &= s.m.l[i] >= r.spec.length[i].min && s.m.l[i] <= r.spec.length[i].max;
  for (int i = 0; i < kHingeCount && r.spec.hinge_limits; ++i)
    within &= !r.hinge_active(static_cast<HingeId>(i)) || cosines[i] >= r.spec.hinge[i].cos_half_angle;
  if (!within)
    for (const Violation& v : check_limits(r, s.m.l, cosines))
      g.add(v.kind == Violation::Kind::too_short ? K::too_short : v.kind == Violation::Kind::too_long ? K::too_long : K::hinge,
            v.link, v.hinge, t, v.amount);
  for (int i = 0; i < 4; ++i) {
    const double lim = speed_limit(r, s.F[i], s.m.ld[i]);
    const double margin = lim - std::abs(s.m.ld[i]);
    if (min_margin) *min_margin = std::min(*min_margin, margin);
    if (margin < 0) g.add(K::speed, i + 1, HingeId::A, t, -margin);
    if (std::abs(s.F[i]) > r.spec.force_max) g.add(K::force, i + 1, HingeId::A, t, std::abs(s.F[i]) - r.spec.force_max);
  }
}

Sample sample_at(const Robot& r, const Trajectory& tr, double t, double payload) {
  Sample s;
  s.m = tr.at(t, &s.f);
  if (!s.m.ok) return s.F_ok = false, s;
  auto F = inverse_dynamics(r, s.f, s.m.qdd, payload);
  if (!F) return s.F_ok = false, s;
  s.F = *F;
  return s;
}

}  // namespace

static int sample_count(double T, double dt) { return std::max(2, static_cast<int>(std::ceil(T / dt - 1e-9))); }

bool feasible(const Robot& r, const Trajectory& tr, double payload, double dt) {
  Gather g;
  const double T = tr.duration();
  const int n = sample_count(T, dt);
  for (int k = 0; k <= n; ++k) {
    check_sample(r, sample_at(r, tr, std::min(T, k * dt), payload), g, nullptr);
    if (!g.v.empty()) return false;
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
  std::array<double, 4> prev_ld{};
  std::array<double, 4> last_root{};  // where the current monotone piece began: its length
  MotionState prev;                   // the previous sample's state and forces
  Vec4 prev_F = Vec4::Zero();
  const double eps = 1e-9;  // [m/s]: rates this small count as zero (the ends of the move)
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(T, k * dt);
    const Sample s = sample_at(r, tr, t, payload);
    check_sample(r, s, g, &an.min_speed_margin);
    for (int i = 0; i < 4; ++i) {
      an.peak_speed[i] = std::max(an.peak_speed[i], std::abs(s.m.ld[i]));
      an.peak_force[i] = std::max(an.peak_force[i], std::abs(s.F[i]));
    }
    if (k == 0) {
      for (int i = 0; i < 4; ++i) last_root[i] = s.m.l[i], prev_ld[i] = 0;
    } else {
      an.path_length += (s.m.q.p_OM - prev.q.p_OM).norm();
      for (int i = 0; i < 4; ++i) {
        const double ld = s.m.ld[i];
        if (std::abs(ld) <= eps) continue;
        if (prev_ld[i] != 0 && (ld > 0) != (prev_ld[i] > 0)) {
          // a sign change between the last nonzero rate and this one: bisect on the analytic rate
          double a = prev.t, b = t;
          const bool pos_a = prev_ld[i] > 0;
          for (int it = 0; it < 60; ++it) {
            const double m = 0.5 * (a + b);
            ((tr.at(m).ld[i] > 0) == pos_a ? a : b) = m;
          }
          const double tc = 0.5 * (a + b);
          an.change_times[i].push_back(tc);
          const double lc = tr.at(tc).l[i];
          an.rod_travel[i] += std::abs(lc - last_root[i]);
          last_root[i] = lc;
        }
        prev_ld[i] = ld;
      }
    }
    // eq. 10 as the paper splits it: ld1 = V_M' - V_A', V_M' = |v_M| cos(alpha), V_A' = phidot OA cos(delta),
    // alpha and delta the angles of v_M and v_A from link 1's axis
    if (s.m.ok) {
      const Vec3& e1 = s.f.e[0];
      const Vec3 vM = s.m.qd.head<3>(), vA = s.f.dA * s.m.qd[3];
      const double VM = e1.dot(vM);  // |v_M| cos(alpha)
      const double VA = e1.dot(vA);  // |v_A| cos(delta)
      an.max_eq10_mismatch = std::max(an.max_eq10_mismatch, std::abs(s.m.ld[0] - (VM - VA)));
    }
    prev = s.m;
    prev_F = s.F;
  }
  for (int i = 0; i < 4; ++i) {
    an.rod_travel[i] += std::abs(prev.l[i] - last_root[i]);
    an.sign_changes[i] = static_cast<int>(an.change_times[i].size());
    an.total_travel += an.rod_travel[i];
  }
  an.samples = n + 1;
  an.violations = g.v;
  an.feasible = g.v.empty();
  an.final = prev;
  for (int i = 0; i < 4; ++i) an.final_force[i] = prev_F[i];
  return an;
}

}  // namespace tripod
