#include "tripod/motion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace tripod {

const char* law_name(Law law) {
  switch (law) {
    case Law::link_sine: return "link-sine";
    case Law::line_cubic: return "line-cubic";
    case Law::line_soft: return "line-soft";
    case Law::fastest: return "fastest";
    case Law::blend: return "blend";
  }
  return "?";
}

Outcome<Law> parse_law(const std::string& s) {
  for (Law l : {Law::link_sine, Law::line_cubic, Law::line_soft, Law::fastest})
    if (s == law_name(l)) return l;
  return Error{Error::Code::invalid_argument, "expected link-sine, line-cubic, line-soft or fastest"};
}

Timing sine_timing(double tau) {
  const double w = 2 * std::numbers::pi;
  return {tau - std::sin(w * tau) / w, 1 - std::cos(w * tau), w * std::sin(w * tau)};
}

Timing cubic_timing(double tau) {
  return {tau * tau * (3 - 2 * tau), 6 * tau * (1 - tau), 6 - 12 * tau};
}

Timing quintic_timing(double tau) {
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10 - 15 * tau + 6 * t2), 30 * t2 * (1 - 2 * tau + t2), 60 * tau * (1 - 3 * tau + 2 * t2)};
}

Timing TabulatedTiming::at(double time) const {
  if (t.empty()) return {0, 0, 0};
  if (time <= t.front()) return {s.front(), sd.front(), sdd.empty() ? 0 : sdd.front()};
  if (time >= t.back()) return {s.back(), sd.back(), 0};
  const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), time) - t.begin()) - 1;
  const double h = time - t[k];
  return {s[k] + sd[k] * h + 0.5 * sdd[k] * h * h, sd[k] + sdd[k] * h, sdd[k]};
}

Vec4 length_accelerations(const Robot& r, const Pose& q, const Vec4& qd, const Vec4& qdd) {
  const double OA = r.spec.OA, s = std::sin(q.phi), c = std::cos(q.phi);
  const Vec3 A(0, -OA * s, OA * c), dA(0, -OA * c, -OA * s);  // A, dA/dphi; d2A/dphi2 = -A
  const Vec3 Md = qd.head<3>(), Mdd = qdd.head<3>();
  const double ph = qd[3], phh = qdd[3];
  const Vec3 Ad = dA * ph, Add = dA * phh - A * ph * ph;
  // l = |r|: ldd = e . rdd + (|rd|^2 - (e . rd)^2) / l
  auto second = [](const Vec3& rv, const Vec3& rd, const Vec3& rdd) {
    const double l = rv.norm();
    const Vec3 e = rv / l;
    const double ed = e.dot(rd);
    return e.dot(rdd) + (rd.squaredNorm() - ed * ed) / l;
  };
  return Vec4(second(q.p_OM - A, Md - Ad, Mdd - Add), second(q.p_OM - p_OB(r), Md, Mdd),
              second(q.p_OM - p_OC(r), Md, Mdd), second(A - p_OD(r), Ad, Add));
}

Trajectory Trajectory::link_space(const Robot& r, const Lengths& l0, const Lengths& lk, double T) {
  Trajectory tr;
  tr.r_ = &r, tr.law_ = Law::link_sine, tr.T_ = T, tr.l0_ = l0, tr.lk_ = lk, tr.branch_ = r.spec.assembly;
  if (auto q = forward_kinematics(r, l0, tr.branch_)) tr.q0_ = *q;
  if (auto q = forward_kinematics(r, lk, tr.branch_)) tr.qk_ = *q;
  return tr;
}

Trajectory Trajectory::line(const Robot& r, Law law, const Pose& q0, const Pose& qk, double T) {
  Trajectory tr;
  tr.r_ = &r, tr.law_ = law, tr.T_ = T, tr.q0_ = q0, tr.qk_ = qk;
  tr.l0_ = inverse_kinematics(r, q0);
  tr.lk_ = inverse_kinematics(r, qk);
  return tr;
}

Trajectory Trajectory::blend(const Robot& r, const Lengths& l0, const Vec4& ld0, const Vec4& ldd0, const Lengths& lk, double T) {
  Trajectory tr = link_space(r, l0, lk, T);
  tr.law_ = Law::blend;
  for (int i = 0; i < 4; ++i) {
    const double V = ld0[i] * T, A = ldd0[i] * T * T, D = lk[i] - l0[i];
    // the end: P(1) = D, P'(1) = 0, P''(1) = 0, less what c1 and c2 give there
    const double e0 = D - V - 0.5 * A, e1 = -V - A, e2 = -A;
    tr.poly_[1][i] = V;
    tr.poly_[2][i] = 0.5 * A;
    tr.poly_[3][i] = 10 * e0 - 4 * e1 + 0.5 * e2;
    tr.poly_[4][i] = -15 * e0 + 7 * e1 - e2;
    tr.poly_[5][i] = 6 * e0 - 3 * e1 + 0.5 * e2;
  }
  return tr;
}

void Trajectory::poly_at(double tau, Vec4& p, Vec4& dp, Vec4& ddp) const {
  const auto& c = poly_;
  for (int i = 0; i < 4; ++i) {
    p[i] = l0_[i] + tau * (c[1][i] + tau * (c[2][i] + tau * (c[3][i] + tau * (c[4][i] + tau * c[5][i]))));
    dp[i] = c[1][i] + tau * (2 * c[2][i] + tau * (3 * c[3][i] + tau * (4 * c[4][i] + tau * 5 * c[5][i])));
    ddp[i] = 2 * c[2][i] + tau * (6 * c[3][i] + tau * (12 * c[4][i] + tau * 20 * c[5][i]));
  }
}

Trajectory Trajectory::link_space_timed(const Robot& r, const Lengths& l0, const Lengths& lk, TabulatedTiming timing) {
  Trajectory tr = link_space(r, l0, lk, timing.t.empty() ? 0 : timing.t.back());
  tr.law_ = Law::fastest;
  tr.tab_ = std::move(timing);
  return tr;
}

namespace {
bool in_link_space(Law law) { return law == Law::blend || law == Law::link_sine || law == Law::fastest; }
}  // namespace

Lengths Trajectory::lengths(double t) const {
  const double tc = std::clamp(t, 0.0, T_);
  Lengths l{};
  if (law_ == Law::blend) {
    Vec4 p, dp, ddp;
    poly_at(T_ > 0 ? tc / T_ : 1, p, dp, ddp);
    for (int i = 0; i < 4; ++i) l[i] = p[i];
    return l;
  }
  if (law_ == Law::link_sine || law_ == Law::fastest) {
    const double s = law_ == Law::link_sine ? sine_timing(T_ > 0 ? tc / T_ : 1).s : tab_.at(tc).s;
    for (int i = 0; i < 4; ++i) l[i] = l0_[i] + (lk_[i] - l0_[i]) * s;
    return l;
  }
  const double s = law_ == Law::line_cubic ? cubic_timing(T_ > 0 ? tc / T_ : 1).s : quintic_timing(T_ > 0 ? tc / T_ : 1).s;
  return inverse_kinematics(*r_, Pose{q0_.p_OM + s * (qk_.p_OM - q0_.p_OM), q0_.phi + s * (qk_.phi - q0_.phi)});
}

Outcome<Trajectory::Placement> Trajectory::place(double t) const {
  if (in_link_space(law_)) {
    const Lengths l = lengths(t);
    auto q = forward_kinematics(*r_, l, branch_);
    if (!q) return Error{Error::Code::not_assemblable, "the move's lengths at t = " + std::to_string(t) + " s have no pose: " + q.error().message};
    return Placement{l, *q};
  }
  const double tc = std::clamp(t, 0.0, T_);
  const double s = law_ == Law::line_cubic ? cubic_timing(T_ > 0 ? tc / T_ : 1).s : quintic_timing(T_ > 0 ? tc / T_ : 1).s;
  const Pose q{q0_.p_OM + s * (qk_.p_OM - q0_.p_OM), q0_.phi + s * (qk_.phi - q0_.phi)};
  return Placement{inverse_kinematics(*r_, q), q};
}

double Trajectory::rate(double t, int link) const {
  if (link < 1 || link > 4) return std::numeric_limits<double>::quiet_NaN();
  const int i = link - 1;
  const double tc = std::clamp(t, 0.0, T_);
  if (law_ == Law::blend) {
    if (t > T_) return 0;
    Vec4 p, dp, ddp;
    poly_at(tc / T_, p, dp, ddp);
    return dp[i] / T_;
  }
  if (law_ == Law::link_sine || law_ == Law::fastest) {
    if (t < 0 || t > T_) return 0;
    const double ds = law_ == Law::link_sine ? sine_timing(tc / T_).ds / T_ : tab_.at(tc).ds;
    return (lk_[i] - l0_[i]) * ds;
  }
  const Timing n = law_ == Law::line_cubic ? cubic_timing(tc / T_) : quintic_timing(tc / T_);
  const double ds = (t < 0 || t > T_) ? 0 : n.ds / T_;
  const Vec3 M = q0_.p_OM + n.s * (qk_.p_OM - q0_.p_OM), Md = ds * (qk_.p_OM - q0_.p_OM);
  const double phid = ds * (qk_.phi - q0_.phi);
  if (i == 1 || i == 2) {  // l = |M - B| or |M - C|
    const Vec3 rv = M - (i == 1 ? p_OB(*r_) : p_OC(*r_));
    return rv.dot(Md) / rv.norm();
  }
  const double phi = q0_.phi + n.s * (qk_.phi - q0_.phi), OA = r_->spec.OA;
  const double s = std::sin(phi), c = std::cos(phi);
  const Vec3 A(0, -OA * s, OA * c), Ad(0, -OA * c * phid, -OA * s * phid);
  if (i == 0) {  // l = |M - A|
    const Vec3 rv = M - A;
    return rv.dot(Md - Ad) / rv.norm();
  }
  const Vec3 rv = A - p_OD(*r_);  // l = |A - D|
  return rv.dot(Ad) / rv.norm();
}

MotionState Trajectory::at(double t, LinkFrame* frame) const {
  MotionState m;
  m.t = t;
  const double tc = std::clamp(t, 0.0, T_);
  if (law_ == Law::link_sine || law_ == Law::fastest || law_ == Law::blend) {
    // link space: s(t) scales every link's change (blend: each link its own quintic); the pose by
    // forward kinematics
    Timing tm{};
    Vec4 p, dp, ddp;
    if (law_ == Law::blend) {
      poly_at(T_ > 0 ? tc / T_ : 1, p, dp, ddp);
    } else if (law_ == Law::link_sine) {
      const Timing n = sine_timing(T_ > 0 ? tc / T_ : 1);
      tm = {n.s, n.ds / T_, n.dds / (T_ * T_)};
    } else {
      tm = tab_.at(tc);
    }
    if (t < 0 || t > T_) tm.ds = tm.dds = 0;
    Vec4 ld, ldd;
    for (int i = 0; i < 4; ++i) {
      if (law_ == Law::blend) {
        const bool moving = t <= T_;  // (before the start: its state there)
        m.l[i] = p[i];
        m.ld[i] = moving ? dp[i] / T_ : 0;
        m.ldd[i] = moving ? ddp[i] / (T_ * T_) : 0;
      } else {
        const double d = lk_[i] - l0_[i];
        m.l[i] = l0_[i] + d * tm.s;
        m.ld[i] = d * tm.ds;
        m.ldd[i] = d * tm.dds;
      }
      ld[i] = m.ld[i];
      ldd[i] = m.ldd[i];
    }
    double sn, cs;
    auto q = forward_kinematics(*r_, m.l, branch_, sn, cs);
    if (!q) return m.ok = false, m;
    m.q = *q;
    const LinkFrame f = link_frame(*r_, m.q, sn, cs);
    const auto qd = pose_rates(f, ld);
    if (!qd) return m.ok = false, m;
    m.qd = *qd;
    // J qdd = ldd - c(q, qd)
    const auto qdd = pose_rates(f, ldd - velocity_terms(f, m.qd));
    if (!qdd) return m.ok = false, m;
    m.qdd = *qdd;
    if (frame) *frame = f;
    return m;
  }
  // the straight line: the gripper and the tilt by one timing
  const Timing n = law_ == Law::line_cubic ? cubic_timing(T_ > 0 ? tc / T_ : 1) : quintic_timing(T_ > 0 ? tc / T_ : 1);
  const double s = n.s;
  const double ds = (t < 0 || t > T_) ? 0 : n.ds / T_;
  const double dds = (t < 0 || t > T_) ? 0 : n.dds / (T_ * T_);
  Vec4 dq;
  dq << qk_.p_OM - q0_.p_OM, qk_.phi - q0_.phi;
  m.q = Pose{q0_.p_OM + s * dq.head<3>(), q0_.phi + s * dq[3]};
  m.qd = ds * dq;
  m.qdd = dds * dq;
  const LinkFrame f = link_frame(*r_, m.q);
  m.l = inverse_kinematics(*r_, m.q);  // as place() gives them, to the last bit
  const Vec4 ld = length_rates(f, m.qd);
  const Vec4 ldd = length_rates(f, m.qdd) + velocity_terms(f, m.qd);
  for (int i = 0; i < 4; ++i) m.ld[i] = ld[i], m.ldd[i] = ldd[i];
  if (frame) *frame = f;
  return m;
}

}  // namespace tripod
