#include "tripod/certify.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <numbers>
#include <optional>
#include <type_traits>
#include <utility>

#include "enclosure.hpp"
#include "enclosure_lanes.hpp"

namespace tripod {

namespace {

using detail::Enc;
using detail::EncL;
using K = Violation::Kind;

// the smallest interval holding both (unknown if either is)
Enc hull(const Enc& a, const Enc& b) {
  if (a.unknown() || b.unknown()) return Enc::nan();
  return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)};
}

// (an unknown bound on either side leaves the other's: both hold the value)
Enc intersect(const Enc& a, const Enc& b) {
  return {std::isnan(a.lo) ? b.lo : std::isnan(b.lo) ? a.lo : std::max(a.lo, b.lo),
          std::isnan(a.hi) ? b.hi : std::isnan(b.hi) ? a.hi : std::min(a.hi, b.hi)};
}

// A first-order Taylor model of a function f of the variable v over a sub-interval [va, vb] with
// midpoint m: f(m) in c, f'(v) in d for every v there, and f(v) in r (the smaller of the natural
// enclosure and c + d (v - m), both valid, so the bounds tighten quadratically as the sub-interval
// shrinks). h = [va - m, vb - m].
struct TM {
  Enc c, d, r, h;
};
// d (v - m) for v - m in h, with h within [-w, w] (w = h's larger end): one product, not four
Enc spread(const Enc& d, const Enc& h) {
  if (d.unknown() || h.unknown()) return Enc::nan();
  const double w = Enc::up(std::max(-h.lo, h.hi) * std::max(-d.lo, d.hi));
  return {-w, w};
}
TM tighten(Enc c, Enc d, Enc r, const Enc& h) { return {c, d, intersect(r, c + spread(d, h)), h}; }
TM constant(const Enc& k, const Enc& h) { return {k, Enc(0.0), k, h}; }
TM operator+(const TM& a, const TM& b) { return tighten(a.c + b.c, a.d + b.d, a.r + b.r, a.h); }
TM operator-(const TM& a, const TM& b) { return tighten(a.c - b.c, a.d - b.d, a.r - b.r, a.h); }
TM operator-(const TM& a) { return {-a.c, -a.d, -a.r, a.h}; }
TM operator+(const TM& a, const Enc& k) { return {a.c + k, a.d, a.r + k, a.h}; }
TM operator+(const TM& a, double k) { return a + Enc(k); }
TM operator+(double k, const TM& a) { return a + Enc(k); }
TM operator+(const Enc& k, const TM& a) { return a + k; }
TM operator-(const TM& a, const Enc& k) { return a + (-k); }
TM operator-(const Enc& k, const TM& a) { return -a + k; }
TM operator-(const TM& a, double k) { return a + Enc(-k); }
TM operator-(double k, const TM& a) { return -a + Enc(k); }
TM operator*(const TM& a, const Enc& k) { return {a.c * k, a.d * k, a.r * k, a.h}; }
TM operator*(const TM& a, double k) { return a * Enc(k); }
TM operator*(double k, const TM& a) { return a * Enc(k); }
TM operator*(const TM& a, const TM& b) { return tighten(a.c * b.c, a.d * b.r + a.r * b.d, a.r * b.r, a.h); }
TM inv(const TM& a) { return tighten(Enc(1.0) / a.c, -a.d / sqr(a.r), Enc(1.0) / a.r, a.h); }
TM sqr(const TM& a) { return tighten(sqr(a.c), 2.0 * a.r * a.d, sqr(a.r), a.h); }
TM sqrt(const TM& a) { return tighten(sqrt(a.c), a.d / (2.0 * sqrt(a.r)), sqrt(a.r), a.h); }
TM sin(const TM& a) { return tighten(sin(a.c), cos(a.r) * a.d, sin(a.r), a.h); }
TM cos(const TM& a) { return tighten(cos(a.c), -(sin(a.r) * a.d), cos(a.r), a.h); }

// The same computations at one point, in plain enclosures (N = Enc), or over a sub-interval in models
// (N = TM): a constant like x, and the range of x.
Enc inv(const Enc& a) { return Enc(1.0) / a; }
TM lift(const Enc& k, const TM& like) { return constant(k, like.h); }
Enc lift(const Enc& k, const Enc&) { return k; }
const Enc& range(const TM& a) { return a.r; }
const Enc& range(const Enc& a) { return a; }
// (and eight points or sub-intervals at once, in lanes: the first look at the roots)
EncL lift(const Enc& k, const EncL&) { return EncL(k); }
const EncL& range(const EncL& a) { return a; }
template <class N>
using RangeOf = std::decay_t<decltype(range(std::declval<const N&>()))>;

template <class N>
struct TV {
  N x, y, z;
};

// the robot's constants, from its spec's numbers
struct Consts {
  Enc R, sin_psi, cos_psi, c_l4, inv_2OA_R, two_OA_R, I, mAgOA, m, g, kF;
  double OA, OB, OK, DK;
  Enc inv_OA, inv_2OBOA, OA2, OB2, OAOB, two_OBOA;
};
Consts consts(const Robot& r, double payload) {
  const RobotSpec& sp = r.spec;
  Consts k;
  k.OA = sp.OA, k.OB = sp.OB, k.OK = sp.OK, k.DK = sp.DK;
  const Enc OA(sp.OA), OB(sp.OB), OK(sp.OK), DK(sp.DK);
  k.R = sqrt(sqr(OK) + sqr(DK));
  k.sin_psi = DK / k.R, k.cos_psi = OK / k.R;
  k.c_l4 = sqr(OK) + sqr(DK) + sqr(OA);
  k.two_OA_R = 2.0 * OA * k.R;
  k.inv_2OA_R = Enc(1.0) / k.two_OA_R;
  k.I = Enc(sp.m_A) * sqr(OA);
  k.g = Enc(sp.gravity);
  k.mAgOA = Enc(sp.m_A) * k.g * OA;
  k.m = Enc(sp.m) + Enc(payload);
  k.kF = (Enc(sp.speed_unloaded) - Enc(sp.speed_full_load)) / Enc(sp.force_max);
  k.inv_OA = Enc(1.0) / OA;
  k.OA2 = sqr(OA), k.OB2 = sqr(OB), k.OAOB = OA * OB, k.two_OBOA = 2.0 * k.OAOB;
  k.inv_2OBOA = Enc(1.0) / (2.0 * OB * OA);
  return k;
}

// The geometry of the path over one sub-interval, as models in the variable v: what does not depend
// on the duration.
template <class N>
struct Geo {
  N l[4];                 // lengths [m]
  N c[4];                 // the forces' static part [N]
  N cosine[kHingeCount];
  N u;                    // the assembly distance (M in front of the base's plane: > 0) [m]
  N det, tilt;            // the two distances to singularity: |det| and |dl4/dphi| / OA
  N P[4], Q[4];           // what the duration scales: F = P k2 + c, dl/dt = Q k1 (k1 = dv/dt, k2 = k1^2)
  RangeOf<N> exists{1.0};  // > 0 where a pose exists (link-space: u^2 and cos^2(phi - psi))
  RangeOf<N> exists2{1.0};
  bool line = false;
};

// what Q is made of: dl/ds (Q = dl/ds s')
template <class N>
struct Parts {
  N dl[4];
};

// what the timing gives over a sub-interval: s and its two derivatives in v
template <class N>
struct TimingM {
  N s, s1, s2;
};
using TimingTM = TimingM<TM>;

template <class N>
TimingM<N> timing_model(Law law, const N& tau) {
  switch (law) {
    case Law::link_sine: {
      const Enc w = 2.0 * detail::pi_enc();
      const N x = tau * w;
      const N sn = sin(x), cs = cos(x);
      return {tau - sn * (Enc(1.0) / w), 1.0 - cs, sn * w};
    }
    case Law::line_cubic: return {sqr(tau) * (3.0 - 2.0 * tau), 6.0 * tau * (1.0 - tau), 6.0 - 12.0 * tau};
    case Law::line_soft: {
      const N t2 = sqr(tau);
      return {t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2), 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)};
    }
    case Law::blend: return {tau, lift(Enc(1.0), tau), lift(Enc(0.0), tau)};  // s = tau
    case Law::fastest: break;
  }
  return {};
}

// The ranges of s' and s'' over [a, b] within [0, 1] where the plain extension overestimates them (tau
// enters more than once): a continuous function's extremes on [a, b] lie at its ends or where its
// derivative vanishes inside, so the hull of its enclosures there holds the range. line-cubic's
// s' = 6 tau (1 - tau) turns at 1/2 (its s'' is linear: exact already); line-soft's s' = 30 tau^2 (1 - tau)^2
// at 1/2, its s'' = 60 tau (1 - tau) (1 - 2 tau) at (3 -+ sqrt 3) / 6 (the points as enclosures);
// link-sine's rates have tau once. Enclosures of s' and s'' in s1, s2 (nullptr: left as they are).
void rate_ranges(Law law, double a, double b, Enc* s1, Enc* s2) {
  if (!(law == Law::line_cubic || law == Law::line_soft) || !(a < b)) return;
  auto at = [&](const Enc& t) { return timing_model(law, t); };
  auto inside = [&](const Enc& c) { return c.hi >= a && c.lo <= b; };
  const TimingM<Enc> ta = at(Enc(a)), tb = at(Enc(b));
  Enc r1 = hull(ta.s1, tb.s1);
  const Enc half(0.5);
  if (inside(half)) r1 = hull(r1, at(half).s1);
  if (law == Law::line_soft) {
    Enc r2 = hull(ta.s2, tb.s2);
    const Enc root3 = sqrt(Enc(3.0)), six(6.0);
    for (const Enc& c : {(Enc(3.0) - root3) / six, (Enc(3.0) + root3) / six})
      if (inside(c)) r2 = hull(r2, at(c).s2);
    if (s2) *s2 = intersect(*s2, r2);
  }
  if (s1) *s1 = intersect(*s1, r1);
}

// the fastest law's tabulated timing over [va, vb] (time) within one of its segments k
template <class N>
TimingM<N> table_model(const TabulatedTiming& tb, size_t k, const N& t) {
  if (k + 1 >= tb.t.size()) {  // past the last knot: at rest at the end
    const Enc z(0.0);
    return {lift(Enc(tb.s.back()), t), lift(Enc(tb.sd.back()), t), lift(z, t)};
  }
  const N h = t - tb.t[k];
  const double sdd = tb.sdd[k];
  return {tb.s[k] + h * tb.sd[k] + sqr(h) * (0.5 * sdd), tb.sd[k] + h * sdd, lift(Enc(sdd), t)};
}

// the path: its ends and the law's kind
struct Path {
  const Robot* r;
  Law law;
  bool link_space;
  double T;
  Lengths l0{}, d{};
  bool poly = false;      // blend: link i is l0[i] + sum_k c[k][i] s^k (s = tau), not l0 + s d
  double c[6][4]{};
  Pose q0;
  double dx = 0, dy = 0, dz = 0, dphi = 0;
  Consts k;
  double sign = 1;  // +1: the working assembly
};

// The geometry from the pose's base coordinates (X, U, V), tilt sines, lengths and the path's
// derivatives: forces, hinges, singularity (shared by both kinds of law). The gripper's acceleration
// over the sub-interval is acc (in base coordinates) and the tilt's phi_dd, from the timing; dp (and
// the path's dphi), what the pose moves per unit s, give the line laws' rates.
template <class N>
void forces_and_hinges(const Path& p, const N& X, const N& U, const N& V, const N& sphi, const N& cphi,
                       const N& sa, const N& ca, const TV<N>& acc, const N& phi_dd, const TV<N>& dp, Parts<N>& w,
                       Geo<N>& g) {
  const Consts& k = p.k;
  const Robot& r = *p.r;
  const double OA = k.OA, OB = k.OB;
  const N* L = g.l;
  const N inv_U = inv(U);
  const N inv_l[4] = {inv(L[0]), inv(L[1]), inv(L[2]), inv(L[3])};
  // links 1-3 by Cramer's rule with the triple product det = 2 OB OA U / (l1 l2 l3), in base coordinates
  const N fac1 = L[0] * inv_U * (k.m * k.inv_OA), fac2 = L[1] * inv_U * (k.m * k.inv_2OBOA),
           fac3 = L[2] * inv_U * (k.m * k.inv_2OBOA);
  const N OAU = OA * U, OBU = OB * U;
  const N c2u = OA * X - OB * V + k.OAOB, c3u = k.OAOB - OB * V - OA * X;
  auto f1 = [&](const TV<N>& q) { return (q.y * V - q.z * U) * fac1; };
  auto f2 = [&](const TV<N>& q) { return (c2u * q.y + OBU * q.z - OAU * q.x) * fac2; };
  auto f3 = [&](const TV<N>& q) { return (OAU * q.x + c3u * q.y + OBU * q.z) * fac3; };
  // (gravity has no x: its terms in x are left out)
  const N gy = sphi * k.g, gz = cphi * k.g;
  g.P[0] = f1(acc), g.c[0] = (gy * V - gz * U) * fac1;
  g.P[1] = f2(acc), g.c[1] = (c2u * gy + OBU * gz) * fac2;
  g.P[2] = f3(acc), g.c[2] = (c3u * gy + OBU * gz) * fac3;
  // the tilt row: I phi'' - m_A g OA sin(phi) = J14 F1 + J44 F4, J14 = OA U / l1, J44 = -OA R ca / l4
  const N J14 = OAU * inv_l[0];
  const N caR = ca * k.R;
  const N inv_J44 = -(L[3] * inv(ca) * (Enc(1.0) / (Enc(OA) * k.R)));
  g.P[3] = (phi_dd * k.I - J14 * g.P[0]) * inv_J44;
  g.c[3] = (-(sphi * k.mAgOA) - J14 * g.c[0]) * inv_J44;
  // distances to singularity
  g.det = U * k.two_OBOA * (inv_l[0] * inv_l[1] * inv_l[2]);
  g.tilt = caR * inv_l[3];
  // hinge cosines: the axes' dot products with the link vectors, A B C and A4 in base coordinates, D in
  // the tripod frame, over the links' lengths (the lengths factored out; link 4 has no x)
  const Vec3 &aA = r.hinge(HingeId::A).axis, &aB = r.hinge(HingeId::B).axis, &aC = r.hinge(HingeId::C).axis;
  const Vec3 &aD = r.hinge(HingeId::D).axis, &aA4 = r.hinge(HingeId::A4).axis;
  const N Vm = V - OA, Xm = X - OB, Xp = X + OB;
  g.cosine[0] = (X * aA.x() + U * aA.y() + Vm * aA.z()) * inv_l[0];
  g.cosine[1] = (Xm * aB.x() + U * aB.y() + V * aB.z()) * inv_l[1];
  g.cosine[2] = (Xp * aC.x() + U * aC.y() + V * aC.z()) * inv_l[2];
  g.cosine[3] = ((k.OK - OA * sphi) * aD.y() + (OA * cphi + k.DK) * aD.z()) * inv_l[3];
  g.cosine[4] = (-caR * aA4.y() - (OA - sa * k.R) * aA4.z()) * inv_l[3];
  g.u = U * p.sign;
  if (g.line) {
    // the rates per unit s: dl = J dq, with the links' directions e = (M - joint) / l
    const TV<N> e1{X * inv_l[0], U * inv_l[0], Vm * inv_l[0]};
    const TV<N> e2{Xm * inv_l[1], U * inv_l[1], V * inv_l[1]};
    const TV<N> e3{Xp * inv_l[2], U * inv_l[2], V * inv_l[2]};
    w.dl[0] = e1.x * dp.x + e1.y * dp.y + e1.z * dp.z + J14 * p.dphi;
    w.dl[1] = e2.x * dp.x + e2.y * dp.y + e2.z * dp.z;
    w.dl[2] = e3.x * dp.x + e3.y * dp.y + e3.z * dp.z;
    w.dl[3] = -(ca * (Enc(OA) * k.R * p.dphi)) * inv_l[3];
  }
}

// The geometry of a blend (a re-target's move): link i on its own quintic in s, l = l0 + sum c_k s^k,
// so that dl/ds = D and d2l/ds2 = E vary along the path (the straight line's have D = d, E = 0). The
// forward kinematics and its two derivatives in s as geometry_of's, with D and E for d and 0.
template <class N>
void geometry_poly(const Path& p, const TimingM<N>& tm, Geo<N>& g) {
  const Consts& k = p.k;
  const double OB = k.OB;
  const N& S = tm.s;
  Parts<N> w;
  g.line = false;
  N D[4], E[4];
  for (int i = 0; i < 4; ++i) {
    double c[6];
    for (int j = 0; j < 6; ++j) c[j] = p.c[j][i];
    // the derivatives' coefficients as enclosures (3 c3, 5 c5, ... may round)
    const Enc d2 = Enc(2.0) * Enc(c[2]), d3 = Enc(3.0) * Enc(c[3]), d4 = Enc(4.0) * Enc(c[4]), d5 = Enc(5.0) * Enc(c[5]);
    const Enc e3 = Enc(6.0) * Enc(c[3]), e4 = Enc(12.0) * Enc(c[4]), e5 = Enc(20.0) * Enc(c[5]);
    g.l[i] = S * (S * (S * (S * (S * c[5] + c[4]) + c[3]) + c[2]) + c[1]) + p.l0[i];
    D[i] = S * (S * (S * (S * d5 + d4) + d3) + d2) + c[1];
    E[i] = S * (S * (S * e5 + e4) + e3) + d2;
    w.dl[i] = D[i];
  }
  const N* L = g.l;
  const Enc inv_4OB = Enc(1.0) / Enc(4 * OB), inv_2OB = Enc(1.0) / Enc(2 * OB), inv_2OA = Enc(1.0) / Enc(2 * k.OA);
  const N x = (sqr(L[2]) - sqr(L[1])) * inv_4OB;
  const N m2 = (sqr(L[1]) + sqr(L[2])) * 0.5 - k.OB2;
  const N v = (m2 + k.OA2 - sqr(L[0])) * inv_2OA;
  const N u2 = m2 - sqr(x) - sqr(v);
  const N sa = (k.c_l4 - sqr(L[3])) * k.inv_2OA_R;
  const N ca2 = 1.0 - sqr(sa);
  g.exists = range(u2), g.exists2 = range(ca2);
  const N U = sqrt(u2) * p.sign, ca = sqrt(ca2);
  const N sphi = ca * k.sin_psi + sa * k.cos_psi, cphi = ca * k.cos_psi - sa * k.sin_psi;
  const N x1 = (L[2] * D[2] - L[1] * D[1]) * inv_2OB;
  const N m21 = L[1] * D[1] + L[2] * D[2];
  const N v1 = (m21 - 2.0 * (L[0] * D[0])) * inv_2OA;
  const N u21 = m21 - 2.0 * x * x1 - 2.0 * v * v1;
  const N inv_U = inv(U);
  const N U1 = u21 * inv_U * 0.5;
  const N x2 = (sqr(D[2]) - sqr(D[1]) + L[2] * E[2] - L[1] * E[1]) * inv_2OB;
  const N m22 = sqr(D[1]) + sqr(D[2]) + L[1] * E[1] + L[2] * E[2];
  const N v2 = (m22 - 2.0 * (sqr(D[0]) + L[0] * E[0])) * inv_2OA;
  const N u22 = m22 - 2.0 * sqr(x1) - 2.0 * x * x2 - 2.0 * sqr(v1) - 2.0 * v * v2;
  const N U2 = (u22 * 0.5 - sqr(U1)) * inv_U;
  const Enc m2k = Enc(-2.0) * k.inv_2OA_R;
  const N sa1 = L[3] * D[3] * m2k;
  const N sa2 = (sqr(D[3]) + L[3] * E[3]) * m2k;
  const N inv_ca = inv(ca);
  const N phi1 = sa1 * inv_ca;
  const N phi2 = (sa * sqr(phi1) + sa2) * inv_ca;
  const TV<N> alpha{x1, U1 - phi1 * v, v1 + phi1 * U};
  const TV<N> beta{x2, U2 - 2.0 * phi1 * v1 - phi2 * v - sqr(phi1) * U, v2 + 2.0 * phi1 * U1 + phi2 * U - sqr(phi1) * v};
  const N s1_2 = sqr(tm.s1);
  const TV<N> acc{alpha.x * tm.s2 + beta.x * s1_2, alpha.y * tm.s2 + beta.y * s1_2, alpha.z * tm.s2 + beta.z * s1_2};
  forces_and_hinges(p, x, U, v, sphi, cphi, sa, ca, acc, phi1 * tm.s2 + phi2 * s1_2, alpha, w, g);
  for (int i = 0; i < 4; ++i) g.Q[i] = w.dl[i] * tm.s1;
}

// the geometry over the sub-interval whose timing models are tm, of a law in link space (link_space) or
// on a line (the two kinds compiled apart, for the look in lanes, which takes one)
template <bool link_space, class N>
void geometry_of(const Path& p, const TimingM<N>& tm, Geo<N>& g) {
  const Consts& k = p.k;
  const double OA = k.OA, OB = k.OB;
  const N& S = tm.s;
  Parts<N> w;
  g.line = !link_space;
  if constexpr (link_space) {
    if (p.poly) return geometry_poly(p, tm, g);
    for (int i = 0; i < 4; ++i) {
      g.l[i] = S * p.d[i] + p.l0[i];
      w.dl[i] = lift(Enc(p.d[i]), S);
    }
    const N* L = g.l;
    // forward kinematics (kinematics.cpp), and its derivatives in s (l'' = 0)
    const Enc inv_4OB = Enc(1.0) / Enc(4 * OB), inv_2OB = Enc(1.0) / Enc(2 * OB), inv_2OA = Enc(1.0) / Enc(2 * OA);
    const N x = (sqr(L[2]) - sqr(L[1])) * inv_4OB;
    const N m2 = (sqr(L[1]) + sqr(L[2])) * 0.5 - k.OB2;
    const N v = (m2 + k.OA2 - sqr(L[0])) * inv_2OA;
    const N u2 = m2 - sqr(x) - sqr(v);
    const N sa = (k.c_l4 - sqr(L[3])) * k.inv_2OA_R;
    const N ca2 = 1.0 - sqr(sa);
    g.exists = range(u2), g.exists2 = range(ca2);
    const N U = sqrt(u2) * p.sign, ca = sqrt(ca2);
    const N sphi = ca * k.sin_psi + sa * k.cos_psi, cphi = ca * k.cos_psi - sa * k.sin_psi;
    const N x1 = (L[2] * p.d[2] - L[1] * p.d[1]) * inv_2OB;
    const N m21 = L[1] * p.d[1] + L[2] * p.d[2];
    const N v1 = (m21 - 2.0 * L[0] * p.d[0]) * inv_2OA;
    const N u21 = m21 - 2.0 * x * x1 - 2.0 * v * v1;
    const N inv_U = inv(U);
    const N U1 = u21 * inv_U * 0.5;
    const Enc x2 = (sqr(Enc(p.d[2])) - sqr(Enc(p.d[1]))) * inv_2OB;
    const Enc m22 = sqr(Enc(p.d[1])) + sqr(Enc(p.d[2]));
    const Enc v2 = (m22 - 2.0 * sqr(Enc(p.d[0]))) * inv_2OA;
    const N u22 = m22 - 2.0 * sqr(x1) - 2.0 * x * x2 - 2.0 * sqr(v1) - 2.0 * v * v2;
    const N U2 = (u22 * 0.5 - sqr(U1)) * inv_U;
    const N sa1 = L[3] * (-2.0 * p.d[3]) * k.inv_2OA_R;
    const Enc sa2 = Enc(-2.0) * sqr(Enc(p.d[3])) * k.inv_2OA_R;
    const N inv_ca = inv(ca);
    const N phi1 = sa1 * inv_ca;
    const N phi2 = (sa * sqr(phi1) + sa2) * inv_ca;
    // the gripper's acceleration in base coordinates: a = alpha s'' + beta s'^2 (the base turns about x),
    // and the tilt's, phi1 s'' + phi2 s'^2
    const TV<N> alpha{x1, U1 - phi1 * v, v1 + phi1 * U};
    const TV<N> beta{lift(x2, S), U2 - 2.0 * phi1 * v1 - phi2 * v - sqr(phi1) * U,
                  v2 + 2.0 * phi1 * U1 + phi2 * U - sqr(phi1) * v};
    const N s1_2 = sqr(tm.s1);
    const TV<N> acc{alpha.x * tm.s2 + beta.x * s1_2, alpha.y * tm.s2 + beta.y * s1_2, alpha.z * tm.s2 + beta.z * s1_2};
    forces_and_hinges(p, x, U, v, sphi, cphi, sa, ca, acc, phi1 * tm.s2 + phi2 * s1_2, alpha, w, g);
  } else {
    const Pose& q0 = p.q0;
    const N x = S * p.dx + q0.p_OM.x(), y = S * p.dy + q0.p_OM.y(), z = S * p.dz + q0.p_OM.z();
    const N phi = S * p.dphi + q0.phi;
    const N sphi = sin(phi), cphi = cos(phi);
    const N U = y * cphi + z * sphi, V = z * cphi - y * sphi;
    const N sa = sphi * k.cos_psi - cphi * k.sin_psi, ca = cphi * k.cos_psi + sphi * k.sin_psi;
    const N yz2 = sqr(y) + sqr(z);
    g.l[0] = sqrt(sqr(x) + yz2 + k.OA2 - 2.0 * OA * V);
    g.l[1] = sqrt(sqr(x - OB) + yz2);
    g.l[2] = sqrt(sqr(x + OB) + yz2);
    g.l[3] = sqrt(k.c_l4 - sa * k.two_OA_R);
    // the path is straight and the tilt's rate constant: the acceleration is alpha s'' alone
    const TV<N> alpha{lift(Enc(p.dx), S), cphi * p.dy + sphi * p.dz, cphi * p.dz - sphi * p.dy};
    const TV<N> acc{alpha.x * tm.s2, alpha.y * tm.s2, alpha.z * tm.s2};
    forces_and_hinges(p, x, U, V, sphi, cphi, sa, ca, acc, tm.s2 * p.dphi, alpha, w, g);
  }
  for (int i = 0; i < 4; ++i) g.Q[i] = w.dl[i] * tm.s1;
}
template <class N>
void geometry(const Path& p, const TimingM<N>& tm, Geo<N>& g) {
  if (p.link_space) geometry_of<true>(p, tm, g);
  else geometry_of<false>(p, tm, g);
}

// one limit's state on a sub-interval
struct Finding {
  int state = 0;  // 0 kept for certain, 1 open, 2 broken for certain
  K kind = K::pose;
  int link = 0;
  HingeId hinge = HingeId::A;
  double amount = 0;  // broken: the least excess
};

// merges a limit: broken wins over open, open over kept
void note(Finding& f, int state, K kind, int link, HingeId h, double amount) {
  if (state > f.state) f = {state, kind, link, h, amount};
}

// value within [lo, hi]: kept when its bounds are (within tol), broken when they are wholly outside
void range_limit(Finding& f, const Enc& v, double lo, double hi, K below, K above, int link, double tol) {
  if (v.lo >= lo - tol && v.hi <= hi + tol) return;
  if (v.hi < lo) return note(f, 2, below, link, HingeId::A, lo - v.hi);
  if (v.lo > hi) return note(f, 2, above, link, HingeId::A, v.lo - hi);
  note(f, 1, below, link, HingeId::A, 0);
}

// every limit on a sub-interval with geometry g, at the timing scale k1 = ds/dt per ds/dv, k2 its square
// (in two parts: the path's own limits, which do not depend on the duration, and the rates and forces)
template <class N>
Finding check_path(const Path& p, const Geo<N>& g, double tol) {
  const Robot& r = *p.r;
  const RobotSpec& sp = r.spec;
  Finding f;
  // a pose: assemblable (link-space) and not singular
  if (g.exists.hi <= 0 || g.exists2.hi <= 0) return note(f, 2, K::pose, 0, HingeId::A, 0), f;  // RULE(pose)
  if (!(g.exists.lo > 0 && g.exists2.lo > 0)) note(f, 1, K::pose, 0, HingeId::A, 0);  // RULE(pose)
  const double thr = sp.singularity_threshold;
  const Enc det = abs(range(g.det)), tilt = abs(range(g.tilt));
  if (det.hi < thr || tilt.hi < thr) return note(f, 2, K::pose, 0, HingeId::A, 0), f;  // RULE(pose)
  if (!(det.lo >= thr && tilt.lo >= thr)) note(f, 1, K::pose, 0, HingeId::A, 0);  // RULE(pose)
  if (g.line) {
    if (range(g.u).hi < 0) return note(f, 2, K::assembly, 0, HingeId::A, -range(g.u).hi), f;  // RULE(assembly)
    if (!(range(g.u).lo >= -tol)) note(f, 1, K::assembly, 0, HingeId::A, 0);  // RULE(assembly)
  }
  for (int i = 0; i < 4; ++i) range_limit(f, range(g.l[i]), sp.length[i].min, sp.length[i].max, K::too_short, K::too_long, i + 1, tol);  // RULE(length)
  if (sp.hinge_limits)
    for (int h = 0; h < kHingeCount; ++h) {
      const auto id = static_cast<HingeId>(h);
      if (!r.hinge_active(id)) continue;
      const double cmin = r.hinge(id).cos_half_angle;
      const Enc& cs = range(g.cosine[h]);
      if (cs.hi < cmin) note(f, 2, K::hinge, hinge_link(id), id, std::acos(std::clamp(cs.hi, -1.0, 1.0)) - r.hinge(id).half_angle);  // RULE(hinge)
      if (!(cs.lo >= cmin - tol)) note(f, 1, K::hinge, hinge_link(id), id, 0);  // RULE(hinge)
    }
  return f;
}
template <class N>
void check_timing(const Path& p, const Geo<N>& g, const Enc& k1, const Enc& k2, double tol, Finding& f) {
  const RobotSpec& sp = p.r->spec;
  const double Fmax = sp.force_max, vu = sp.speed_unloaded, vf = sp.speed_full_load;
  for (int i = 0; i < 4; ++i) {
    const N ld = g.Q[i] * k1;
    const N F = g.P[i] * k2 + g.c[i];
    const Enc& Fr = range(F);
    if (Fr.lo > Fmax) note(f, 2, K::force, i + 1, HingeId::A, Fr.lo - Fmax);  // RULE(force)
    if (Fr.hi < -Fmax) note(f, 2, K::force, i + 1, HingeId::A, -Fmax - Fr.hi);  // RULE(force)
    if (!(Fr.lo >= -Fmax - tol * Fmax && Fr.hi <= Fmax + tol * Fmax)) note(f, 1, K::force, i + 1, HingeId::A, 0);  // RULE(force)
    // the load-dependent speed limit (speed_limit): against = F sign(ld)
    Enc margin;
    const Enc& ldr = range(ld);
    if (ldr.lo > 0 || ldr.hi < 0) {
      const double sg = ldr.lo > 0 ? 1 : -1;
      const N against = F * sg, speed = ld * sg;
      if (range(against).hi <= 0) {
        margin = Enc(vu) - range(speed);  // the load helps: the unloaded speed
      } else if (range(against).lo >= 0 && range(against).hi <= Fmax) {
        margin = range(vu - against * p.k.kF - speed);  // smooth: the linear fall with the load
      } else {
        const Enc load = clamp(range(against) / Enc(Fmax), 0.0, 1.0);
        margin = Enc(vu) - (Enc(vu) - Enc(vf)) * load - range(speed);
      }
    } else {
      // the rate may vanish here: the worst load is |F|, the speed at most |ld|
      const Enc load = clamp(abs(Fr) / Enc(Fmax), 0.0, 1.0);
      margin = Enc(vu) - (Enc(vu) - Enc(vf)) * load - abs(ldr);
      margin.hi = Enc::up(vu);
    }
    if (margin.hi < 0) note(f, 2, K::speed, i + 1, HingeId::A, -margin.hi);  // RULE(speed)
    if (!(margin.lo >= -tol)) note(f, 1, K::speed, i + 1, HingeId::A, 0);  // RULE(speed)
  }
}
template <class N>
Finding check(const Path& p, const Geo<N>& g, const Enc& k1, const Enc& k2, double tol) {
  Finding f = check_path(p, g, tol);
  if (f.state != 2) check_timing(p, g, k1, k2, tol, f);
  return f;
}

struct Checker {
  Path p;
  const Trajectory* tr;
  Enc k1, k2;
  double tol = 0;

  // the timing models over [va, vb]; for the fastest law v is time and the sub-interval lies in one
  // of the table's segments (seg)
  TimingTM timing(double va, double vb, size_t seg) const {
    const double m = va == vb ? va : 0.5 * va + 0.5 * vb;
    const Enc h{Enc::down(va - m), Enc::up(vb - m)};
    const TM v{Enc(m), Enc(1.0), Enc(va, vb), h};
    if (p.law == Law::fastest) return table_model(tr->timing(), seg, v);
    TimingTM tm = timing_model(p.law, v);
    // s rises on [0, 1]: its bounds are its values at the ends; its rates' ranges, rate_ranges'
    if (va != vb) tm.s.r = intersect(tm.s.r, Enc(timing_model(p.law, Enc(va)).s.lo, timing_model(p.law, Enc(vb)).s.hi));
    rate_ranges(p.law, va, vb, &tm.s1.r, &tm.s2.r);
    return tm;
  }
  // the timing at the point v
  TimingM<Enc> timing(double v, size_t seg) const {
    if (p.law == Law::fastest) return table_model(tr->timing(), seg, Enc(v));
    return timing_model(p.law, Enc(v));
  }
  // The fastest law over its segments [k0, k0 + n), in the path parameter s: v = s over the range of s
  // the segments cover, and the rates ds/dt, d2s/dt2 (k1 = k2 = 1) as their bounds there, constant
  // models. Those enter the forces and rates only linearly (F = P + c with P = a s'' + b s'^2, and
  // dl/dt = dl/ds s'), so the bounds hold at every instant of the segments even though s'' jumps.
  TimingTM group(size_t k0, size_t n) const {
    const TabulatedTiming& tb = tr->timing();
    Enc s = Enc::nan(), sd = Enc::nan(), sdd = Enc::nan();
    for (size_t k = k0; k < k0 + n; ++k) {
      const Enc h = Enc(tb.t[k + 1]) - Enc(tb.t[k]);
      // ds/dt is linear in time on a segment; s lies within s_k + [0, h] ds/dt
      const Enc sd_k = hull(Enc(tb.sd[k]), tb.sd[k] + Enc(0.0, h.hi) * tb.sdd[k]);
      const Enc s_k = tb.s[k] + Enc(0.0, h.hi) * sd_k;
      const bool first = k == k0;
      s = first ? s_k : hull(s, s_k), sd = first ? sd_k : hull(sd, sd_k), sdd = first ? Enc(tb.sdd[k]) : hull(sdd, Enc(tb.sdd[k]));
    }
    const double m = 0.5 * s.lo + 0.5 * s.hi;
    const TM v{Enc(m), Enc(1.0), s, Enc(Enc::down(s.lo - m), Enc::up(s.hi - m))};
    return {v, lift(sd, v), lift(sdd, v)};
  }
};

}  // namespace

const char* verdict_name(Certificate::Verdict v) {
  switch (v) {
    case Certificate::Verdict::feasible: return "feasible";
    case Certificate::Verdict::infeasible: return "infeasible";
    case Certificate::Verdict::undecided: return "undecided";
  }
  return "?";
}

std::string describe(const Certificate& c) {
  char buf[240];
  switch (c.verdict) {
    case Certificate::Verdict::feasible:
      std::snprintf(buf, sizeof buf, "certified feasible at every instant (%d sub-intervals)", c.intervals);
      break;
    case Certificate::Verdict::undecided:
      std::snprintf(buf, sizeof buf, "undecided between t = %.9g and %.9g s (%s of link %d), counted infeasible",
                    c.t, c.t_end, kind_name(c.kind), c.link);
      break;
    case Certificate::Verdict::infeasible: {
      const Violation v = Violation::of_move(c.kind, c.link, c.hinge, c.t, c.t, c.amount);
      std::snprintf(buf, sizeof buf, "certified infeasible: %s", describe(v).c_str());
      break;
    }
  }
  return buf;
}

namespace {

void set_up(Checker& ck, const Robot& r, const Trajectory& tr, double payload) {
  Path& p = ck.p;
  p.r = &r;
  p.law = tr.law();
  p.link_space = p.law == Law::link_sine || p.law == Law::fastest || p.law == Law::blend;
  p.poly = p.law == Law::blend;
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 4; ++i) p.c[j][i] = tr.poly()[size_t(j)][i];
  p.T = tr.duration();
  p.k = consts(r, payload);
  p.sign = r.spec.assembly == Branch::working ? 1 : -1;
  p.l0 = tr.l0();
  for (int i = 0; i < 4; ++i) p.d[i] = tr.lk()[i] - tr.l0()[i];
  p.q0 = tr.q0();
  p.dx = tr.qk().p_OM.x() - tr.q0().p_OM.x(), p.dy = tr.qk().p_OM.y() - tr.q0().p_OM.y();
  p.dz = tr.qk().p_OM.z() - tr.q0().p_OM.z(), p.dphi = tr.qk().phi - tr.q0().phi;
  ck.tr = &tr;
  // the variable: tau = t / T, or the time itself for the fastest law's table
  if (p.law == Law::fastest) {
    ck.k1 = ck.k2 = Enc(1.0);
  } else {
    ck.k1 = Enc(1.0) / Enc(p.T);
    ck.k2 = sqr(ck.k1);
  }
}

MoveBounds::B pair(const Enc& e) { return {e.lo, e.hi}; }

}  // namespace

MoveBounds bounds(const Robot& r, const Trajectory& tr, double payload, double t0, double t1) {
  const detail::FlushTiny flush;
  if (std::isnan(t0) || std::isnan(t1)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    MoveBounds none;
    for (auto* group : {&none.l, &none.ld, &none.F})
      for (auto& b : *group) b = {nan, nan};
    for (auto& b : none.cosine) b = {nan, nan};
    none.u = none.det = none.tilt = {nan, nan};
    return none;
  }
  if (t1 < t0) std::swap(t0, t1);
  t0 = std::clamp(t0, 0.0, tr.duration()), t1 = std::clamp(t1, 0.0, tr.duration());
  Checker ck;
  set_up(ck, r, tr, payload);
  const Path& p = ck.p;
  MoveBounds out{};
  bool first = true;
  auto add_timing = [&](const auto& timing) {
    Geo<std::decay_t<decltype(timing.s)>> g;
    geometry(p, timing, g);
    auto put = [&](MoveBounds::B& b, const Enc& e) {
      b = first ? pair(e) : MoveBounds::B{std::min(b[0], e.lo), std::max(b[1], e.hi)};
    };
    for (int i = 0; i < 4; ++i) {
      put(out.l[i], range(g.l[i]));
      put(out.ld[i], range(g.Q[i] * ck.k1));
      put(out.F[i], range(g.P[i] * ck.k2 + g.c[i]));
    }
    for (int h = 0; h < kHingeCount; ++h) put(out.cosine[h], range(g.cosine[h]));
    put(out.u, range(g.u));
    put(out.det, range(g.det));
    put(out.tilt, range(g.tilt));
    first = false;
  };
  auto add = [&](double va, double vb, size_t seg) { add_timing(ck.timing(va, vb, seg)); };
  if (p.law == Law::fastest) {
    // a segment cut by t0 or t1 over its part in time; the whole segments between, as one group
    // (as the search first takes them)
    const auto& t = tr.timing().t;
    size_t run = 0, from = 0;
    auto flush = [&] {
      if (run > 1) add_timing(ck.group(from, run));
      else if (run == 1 && t[from + 1] > t[from]) add(t[from], t[from + 1], from);
      run = 0;
    };
    for (size_t k = 0; k + 1 < t.size(); ++k) {
      if (t[k + 1] < t0 || t[k] > t1) continue;
      if (t[k] >= t0 && t[k + 1] <= t1) {
        if (run == 0) from = k;
        ++run;
        continue;
      }
      flush();
      if (t[k + 1] > t[k]) add(std::max(t0, t[k]), std::min(t1, t[k + 1]), k);
    }
    flush();
    // the end: at rest (TabulatedTiming::at), which the last segment's formula meets only to rounding
    if (!t.empty() && t1 >= t.back()) add_timing(ck.timing(t.back(), t.size() - 1));
  } else {
    add(std::max(0.0, Enc::down(t0 / p.T)), std::min(1.0, Enc::up(t1 / p.T)), 0);
  }
  return out;
}

namespace {

// The search's sub-intervals as a tree: a node's geometry does not depend on T, so a path certified at
// one T after another (the least-T search) keeps the first `cap` nodes' geometry for the next.
struct Node {
  Node(double a_, double b_, size_t seg_, size_t segs_ = 1) : a(a_), b(b_), seg(seg_), segs(segs_) {}
  double a, b;   // the sub-interval of the variable (a group: its times)
  size_t seg;    // the fastest law's table segment
  size_t segs;   // more than 1: a group of the segments [seg, seg + segs) (Checker::group)
  int child = -1;                  // the first of its two halves, once split
  bool root = false;
  std::unique_ptr<Geo<TM>> g;      // kept geometry: the sub-interval's,
  std::unique_ptr<Geo<Enc>> mid;   // its midpoint's,
  Finding path_g, path_mid;        // and their check_path (while kept)
};

struct Tree {
  std::deque<Node> nodes;
  int roots = 0;
  size_t kept = 0, cap = 0;
};

// the fastest law's table segments a root holds
constexpr size_t kGroup = 64;

void plant(Tree& tree, const Checker& ck, const Trajectory& tr, const CertifyOptions& opt) {
  if (ck.p.law == Law::fastest) {
    const auto& t = tr.timing().t;
    const size_t n = t.size() < 2 ? 0 : t.size() - 1;
    for (size_t k = 0; k < n; k += kGroup) {
      const size_t m = std::min(kGroup, n - k);
      if (m > 1) tree.nodes.emplace_back(t[k], t[k + m], k, m);
      else if (t[k + 1] > t[k]) tree.nodes.emplace_back(t[k], t[k + 1], k);
    }
  } else {
    const int n = std::max(1, opt.initial);
    for (int k = 0; k < n; ++k) tree.nodes.emplace_back(static_cast<double>(k) / n, static_cast<double>(k + 1) / n, 0);
  }
  tree.roots = static_cast<int>(tree.nodes.size());
  for (Node& n : tree.nodes) n.root = true;
}

// the limits over one node's sub-interval (mid: at its midpoint), its geometry kept while the tree has room
template <class N>
Finding judge(const Checker& ck, Tree& tree, std::unique_ptr<Geo<N>>& slot, Finding& path, const auto& timing) {
  if (!slot) {
    Geo<N> g;
    geometry(ck.p, timing, g);
    if (tree.kept >= tree.cap) return check(ck.p, g, ck.k1, ck.k2, ck.tol);
    slot = std::make_unique<Geo<N>>(g), ++tree.kept;
    path = check_path(ck.p, *slot, ck.tol);
  }
  Finding f = path;
  if (f.state != 2) check_timing(ck.p, *slot, ck.k1, ck.k2, ck.tol, f);
  return f;
}
// the point a node's midpoint check looks at (a group's: the middle of its middle segment), in time
double middle(const Checker& ck, const Node& nd) {
  if (nd.segs == 1) return 0.5 * nd.a + 0.5 * nd.b;
  const auto& t = ck.tr->timing().t;
  const size_t k = nd.seg + nd.segs / 2;
  return 0.5 * t[k] + 0.5 * t[k + 1];
}

// over the node's sub-interval, or at its midpoint
Finding judge(const Checker& ck, Tree& tree, Node& nd, bool mid) {
  if (mid) return judge(ck, tree, nd.mid, nd.path_mid, ck.timing(middle(ck, nd), nd.seg + nd.segs / 2));
  return judge(ck, tree, nd.g, nd.path_g, nd.segs > 1 ? ck.group(nd.seg, nd.segs) : ck.timing(nd.a, nd.b, nd.seg));
}

// The limits over a node's sub-interval in the interval extension: the variable enters as the interval
// itself, no model, no derivative. A Taylor model's range is this same extension intersected with its
// mean-value form (and interval arithmetic is inclusion-monotone, but for an ulp in the computed ends of
// sin and cos, inside their widening), so where this keeps every limit the models keep them too: a
// cheaper look that changes no verdict, only how soon a sub-interval is done. Both are enclosures.
TimingM<Enc> natural_timing(Law law, double a, double b);
Finding natural(const Checker& ck, const Node& nd) {
  const TimingM<Enc> tm = natural_timing(ck.p.law, nd.a, nd.b);
  Geo<Enc> g;
  geometry(ck.p, tm, g);
  return check(ck.p, g, ck.k1, ck.k2, ck.tol);
}

// The first look at eight sub-intervals at once, in lanes (enclosure_lanes.hpp): the lanes whose every
// limit check() would find kept, from the same enclosures. Each condition below is one of check_path's
// and check_timing's, the broken ones and the open ones alike, as they are written there (but the two
// the comment below names): a lane is kept (its bit set) where none holds, as check() returns state 0
// where it notes nothing. (A NaN bound fails every comparison, here as there.)
using detail::Lane;
unsigned lanes_kept(const Path& p, const Geo<EncL>& g, const Enc& k1, const Enc& k2, double tol) {
  const Robot& r = *p.r;
  const RobotSpec& sp = r.spec;
  // bad: in each lane, how many conditions hold (each comparison goes straight into a selection of
  // constants, as enclosure_lanes.hpp explains; GCC 12 would split a chain of masks into one per lane)
  const Lane one = detail::lanes(1.0), no = detail::lanes(0.0);
  Lane bad = no;
  auto broken = [&](const Lane& x, double below) { bad += x < below ? one : no; };  // a condition x < below
  auto needs = [&](const Lane& x, double least) { bad += x >= least ? no : one; };  // a condition !(x >= least)
  // (check_path's tests of the pose's existence need no lane of their own: the distances to singularity
  // are U and cos(phi - psi) times factors, U = sqrt(u^2) and cos = sqrt(cos^2), so where u^2 or cos^2
  // may be 0 or less, or is NaN, a distance's lower bound is 0 or NaN, short of the threshold, which a
  // robot holds in (0, 1); nor do its broken-for-certain tests, exists.hi <= 0 and a distance's
  // hi < thr: every enclosure here has lo <= hi or a NaN bound, so each leaves an open test failing)
  const double thr = sp.singularity_threshold;
  const EncL det = abs(g.det), tilt = abs(g.tilt);
  needs(det.lo, thr);   // RULE(lanes_singular)
  needs(tilt.lo, thr);  // RULE(lanes_tilt)
  // (and of the assembly's open test, u.lo < -tol: with u.hi < 0 this one holds, and where u may be 0
  // or is NaN so may the gripper's distance, U times positive factors)
  if (g.line) broken(g.u.hi, 0.0);  // RULE(lanes_assembly)
  for (int i = 0; i < 4; ++i) {
    needs(g.l[i].lo, sp.length[i].min - tol);               // RULE(lanes_short)
    bad += g.l[i].hi <= sp.length[i].max + tol ? no : one;  // RULE(lanes_long)
  }
  if (sp.hinge_limits)
    for (int h = 0; h < kHingeCount; ++h) {
      const auto id = static_cast<HingeId>(h);
      if (!r.hinge_active(id)) continue;
      const double cmin = r.hinge(id).cos_half_angle;
      broken(g.cosine[h].hi, cmin);        // RULE(lanes_hinge_broken)
      needs(g.cosine[h].lo, cmin - tol);  // RULE(lanes_hinge_open)
    }
  const double Fmax = sp.force_max, vu = sp.speed_unloaded, vf = sp.speed_full_load;
  const Enc dv = Enc(vu) - Enc(vf);
  for (int i = 0; i < 4; ++i) {
    const EncL ld = g.Q[i] * k1;
    const EncL F = g.P[i] * k2 + g.c[i];
    bad += F.lo > Fmax ? one : no;                        // RULE(lanes_force_above)
    broken(F.hi, -Fmax);                                  // RULE(lanes_force_below)
    needs(F.lo, -Fmax - tol * Fmax);                      // RULE(lanes_force_open)
    bad += F.hi <= Fmax + tol * Fmax ? no : one;          // RULE(lanes_force_open)
    // the load-dependent speed limit: every case of check_timing's, then each lane's own (its two
    // conditions joined by or and by and are counted in constants: GCC 12 splits joined masks into one
    // comparison per lane)
    const Lane side = (ld.lo > 0.0 ? one : no) + (ld.hi < 0.0 ? one : no);  // > 0: ld.lo > 0 || ld.hi < 0
    const Lane sg = ld.lo > 0.0 ? one : -one;  // (check_timing's sign, in the lanes where there is one)
    const EncL against = F * sg, speed = ld * sg;
    const EncL helps = Enc(vu) - speed;
    const EncL smooth = vu - against * p.k.kF - speed;
    const EncL steep = Enc(vu) - dv * clamp(against / EncL(Enc(Fmax)), 0.0, 1.0) - speed;
    EncL still = Enc(vu) - dv * clamp(abs(F) / EncL(Enc(Fmax)), 0.0, 1.0) - abs(ld);
    still.hi = detail::lanes(Enc::up(vu));
    const Lane smooth_case = (against.lo >= 0.0 ? one : no) + (against.hi <= Fmax ? one : no);  // 2: both
    auto pick = [&](const Lane& a, const Lane& b, const Lane& c, const Lane& d) {
      const Lane loaded = smooth_case > 1.5 ? b : c;
      const Lane signed_case = against.hi <= 0.0 ? a : loaded;
      return side > 0.5 ? signed_case : d;
    };
    broken(pick(helps.hi, smooth.hi, steep.hi, still.hi), 0.0);  // RULE(lanes_speed_broken)
    needs(pick(helps.lo, smooth.lo, steep.lo, still.lo), -tol);  // RULE(lanes_speed_open)
  }
  unsigned bits = 0;
  for (int i = 0; i < detail::kLanes; ++i) bits |= bad[i] == 0.0 ? 1u << i : 0u;
  return bits;
}

// The first look at n <= 8 sub-intervals whose timings are tm[0..n): bit i set where sub-interval i is
// kept. Its geometry over the eight is the scalar one's (geometry<EncL>), all inlined here (flatten). On
// x86-64 it is compiled for AVX-512 (x86-64-v4: one instruction per operation on eight lanes) and called
// only where the processor has it (have_lanes); elsewhere the look goes one sub-interval at a time, to
// the same answers. (A baseline build of the lanes besides, SSE2 in four pieces, was 0.8 MB of code and
// took three quarters of this file's compile time.)
#if defined(__x86_64__)
#define TRIPOD_LANES_TARGET __attribute__((flatten, target("arch=x86-64-v4")))
#else
#define TRIPOD_LANES_TARGET __attribute__((flatten))
#endif
template <bool link_space>
TRIPOD_LANES_TARGET unsigned look_lanes(const Checker& ck, const TimingM<Enc>* tm, int n) {
  TimingM<EncL> t;
  for (int i = 0; i < detail::kLanes; ++i) {
    const TimingM<Enc>& x = tm[i < n ? i : 0];  // (spare lanes repeat the first)
    t.s.set(i, x.s), t.s1.set(i, x.s1), t.s2.set(i, x.s2);
  }
  Geo<EncL> g;
  geometry_of<link_space>(ck.p, t, g);
  return lanes_kept(ck.p, g, ck.k1, ck.k2, ck.tol) & ((1u << n) - 1);
}
// look_lanes for the path's kind of law
unsigned look_lanes_for(const Checker& ck, const TimingM<Enc>* tm, int n) {
  return ck.p.link_space ? look_lanes<true>(ck, tm, n) : look_lanes<false>(ck, tm, n);
}
#if defined(__x86_64__)
bool have_lanes() {
#if defined(__clang__)  // (clang 14 knows the features, not the level)
  static const bool v4 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2") &&
                         __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                         __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
                         __builtin_cpu_supports("avx512vl");
#else
  static const bool v4 = __builtin_cpu_supports("x86-64-v4");
#endif
  return v4;
}
#else
bool have_lanes() { return true; }
#endif

// natural()'s timing over [a, b]: s rises on [0, 1], so its bounds are its values at the ends (as
// Checker::timing has it)
TimingM<Enc> natural_timing(Law law, double a, double b) {
  TimingM<Enc> tm = timing_model(law, Enc(a, b));
  tm.s = intersect(tm.s, Enc(timing_model(law, Enc(a)).s.lo, timing_model(law, Enc(b)).s.hi));
  rate_ranges(law, a, b, &tm.s1, &tm.s2);  // (as the models' are)
  return tm;
}
// The timings over the default roots [k/8, (k+1)/8] and over their dyadic pieces [k/n, (k+1)/n] for
// n = 16, 32, 64 (the deeper look's), level by level: level L (the roots: 0) from level_at(L). They
// depend only on the law: computed once (under FlushTiny, as every call is). (Not inlined: its tables'
// making, inlined into certify(), made link-sine's check some 0.1 us slower in one build.)
constexpr int kDeepest = 3;
constexpr int level_at(int level) { return 8 * ((1 << level) - 1); }
[[gnu::noinline]] const TimingM<Enc>* dyadic_timings(Law law) {
  using Table = std::array<TimingM<Enc>, level_at(kDeepest + 1)>;
  auto make = [](Law l) {
    Table t;
    for (int level = 0; level <= kDeepest; ++level) {
      const int n = 8 << level;
      for (int k = 0; k < n; ++k) t[static_cast<size_t>(level_at(level) + k)] = natural_timing(l, k / double(n), (k + 1) / double(n));
    }
    return t;
  };
  static const Table sine = make(Law::link_sine), cubic = make(Law::line_cubic), soft = make(Law::line_soft);
  switch (law) {
    case Law::link_sine: return sine.data();
    case Law::line_cubic: return cubic.data();
    case Law::line_soft: return soft.data();
    case Law::fastest:
    case Law::blend: break;
  }
  return nullptr;
}
// the roots' (the table's first eight)
const TimingM<Enc>* root_timings(Law law) { return dyadic_timings(law); }

// The deeper look (CertifyOptions::deeper): the halves of the roots the first look left open, in lanes,
// then the halves of the halves it leaves open, to `levels` halvings. Where every piece is kept, the
// certificate: the pieces kept cover [0, 1] (dyadic ends, exact in binary), each kept as lanes_kept
// keeps a root. It gives up (empty) where a level would take more than 16 pieces, and where one leaves
// more pieces open than the level before it (a limit within reach: the models' part), so that a move
// near its limits pays for one level at most before the search. (Not inlined: inlined into certify(),
// GCC 12 made the eight roots' look, where it is not needed at all, 0.3-0.45 us slower.)
[[gnu::noinline]] std::optional<Certificate> look_deeper(const Checker& ck, unsigned roots_kept, int levels) {
  const TimingM<Enc>* table = dyadic_timings(ck.p.law);
  if (!table) return std::nullopt;
  std::array<int, 16> open{}, next{}, piece{};
  int n_open = 0;
  for (int k = 0; k < 8; ++k)
    if (!(roots_kept >> k & 1u)) open[static_cast<size_t>(n_open++)] = k;
  Certificate c;
  c.intervals = 8, c.natural = 8 - n_open;
  for (int level = 1; level <= std::min(levels, kDeepest); ++level) {
    const TimingM<Enc>* at = table + level_at(level);
    if (2 * n_open > 16) return std::nullopt;
    int n = 0;
    for (int i = 0; i < n_open; ++i) piece[static_cast<size_t>(n++)] = 2 * open[static_cast<size_t>(i)], piece[static_cast<size_t>(n++)] = 2 * open[static_cast<size_t>(i)] + 1;
    int n_next = 0;
    for (int k0 = 0; k0 < n; k0 += detail::kLanes) {
      const int m = std::min(detail::kLanes, n - k0);
      std::array<TimingM<Enc>, detail::kLanes> tm;
      for (int i = 0; i < m; ++i) tm[static_cast<size_t>(i)] = at[piece[static_cast<size_t>(k0 + i)]];
      const unsigned bits = look_lanes_for(ck, tm.data(), m);
      for (int i = 0; i < m; ++i)
        if (!(bits >> i & 1u)) next[static_cast<size_t>(n_next++)] = piece[static_cast<size_t>(k0 + i)];
    }
    c.intervals += n, c.natural += n - n_next;
    if (n_next == 0) {
      c.verdict = Certificate::Verdict::feasible;
      return c;
    }
    if (n_next > n_open) return std::nullopt;
    open = next, n_open = n_next;
  }
  return std::nullopt;
}

// the first look at the roots, eight at a time: bit k set where root k is kept (roots past 64: not looked at)
std::uint64_t look_at_roots(const Checker& ck, const Tree& tree) {
  const int n = std::min(tree.roots, 64);
  const TimingM<Enc>* fixed = n == 8 && tree.nodes[0].a == 0.0 && tree.nodes[7].b == 1.0 ? root_timings(ck.p.law) : nullptr;
  std::uint64_t bits = 0;
  for (int k0 = 0; k0 < n; k0 += detail::kLanes) {
    const int m = std::min(detail::kLanes, n - k0);
    std::array<TimingM<Enc>, detail::kLanes> tm;
    const TimingM<Enc>* use = fixed;
    if (!use) {
      for (int i = 0; i < m; ++i) {
        const Node& nd = tree.nodes[static_cast<size_t>(k0 + i)];
        tm[static_cast<size_t>(i)] = natural_timing(ck.p.law, nd.a, nd.b);
      }
      use = tm.data();
    }
    bits |= static_cast<std::uint64_t>(look_lanes_for(ck, use, m)) << k0;
  }
  return bits;
}

// the search at the timing scale ck.k1, ck.k2 (time = variable * to_time)
// (roots_given: the roots' look in lanes, when the caller has taken it)
Certificate search(const Checker& ck, Tree& tree, const CertifyOptions& opt, double to_time,
                   const std::uint64_t* roots_given = nullptr) {
  Certificate cert;
  const bool table = ck.p.law == Law::fastest;
  std::vector<int> stack;
  stack.reserve(64);  // (one allocation: the depth-first stack seldom holds more)
  for (int k = tree.roots; k-- > 0;) stack.push_back(k);
  bool open = false;
  if (table && !ck.tr->timing().t.empty()) {
    // the end: at rest (TabulatedTiming::at), which the last segment's formula meets only to rounding
    const auto& t = ck.tr->timing().t;
    Geo<Enc> g;
    geometry(ck.p, ck.timing(t.back(), t.size() - 1), g);
    const Finding f = check(ck.p, g, ck.k1, ck.k2, ck.tol);
    ++cert.intervals;
    if (f.state == 2) {
      cert.verdict = Certificate::Verdict::infeasible;
      cert.kind = f.kind, cert.link = f.link, cert.hinge = f.hinge, cert.amount = f.amount;
      cert.t = cert.t_end = t.back();
      return cert;
    }
    if (f.state == 1) open = true, cert.kind = f.kind, cert.link = f.link, cert.hinge = f.hinge, cert.t = cert.t_end = t.back();
  }
  // the first look (natural_first) where nothing is kept for another T, on the roots and then while it
  // decides at least one sub-interval in four: near a limit it seldom does, and the models follow anyway
  const bool look = opt.natural_first && tree.cap == 0 && !table;
  // (the roots' looks in lanes, eight at once: the same answers, lanes_kept's)
  const bool lanes = look && opt.lanes && have_lanes() && ck.p.law != Law::blend;
  const std::uint64_t roots_kept = lanes ? (roots_given ? *roots_given : look_at_roots(ck, tree)) : 0;
  int looked = 0, decided = 0;
  while (!stack.empty()) {
    const int index = stack.back();
    Node& nd = tree.nodes[static_cast<size_t>(index)];
    stack.pop_back();
    ++cert.intervals;
    if (look && (nd.root || 4 * decided >= looked)) {
      ++looked;
      const bool in_lanes = lanes && nd.root && index < 64;
      if (in_lanes ? (roots_kept >> index & 1u) != 0 : natural(ck, nd).state == 0) {
        ++decided, ++cert.natural;
        continue;
      }
    }
    const Finding f = judge(ck, tree, nd, false);
    if (f.state == 0) continue;
    const double m = middle(ck, nd);
    const Finding fm = f.state == 2 ? f : judge(ck, tree, nd, true);
    if (fm.state == 2) {
      cert.verdict = Certificate::Verdict::infeasible;
      cert.kind = fm.kind, cert.link = fm.link, cert.hinge = fm.hinge, cert.amount = fm.amount;
      cert.t = cert.t_end = m * to_time;
      return cert;
    }
    if ((nd.segs == 1 && nd.b - nd.a <= opt.min_width * (table ? ck.p.T : 1.0)) || cert.intervals >= opt.max_intervals) {
      if (!open) cert.kind = f.kind, cert.link = f.link, cert.hinge = f.hinge, cert.t = nd.a * to_time, cert.t_end = nd.b * to_time;
      open = true;
      if (cert.intervals >= opt.max_intervals) break;
      continue;
    }
    if (nd.child < 0) {
      nd.child = static_cast<int>(tree.nodes.size());
      const double a = nd.a, b = nd.b;
      const size_t seg = nd.seg, segs = nd.segs;
      if (segs == 1) {
        tree.nodes.emplace_back(a, m, seg);  // (a deque: nd stays valid)
        tree.nodes.emplace_back(m, b, seg);
      } else {  // a group splits into its two halves' segments
        const auto& t = ck.tr->timing().t;
        const size_t half = segs / 2;
        tree.nodes.emplace_back(t[seg], t[seg + half], seg, half);
        tree.nodes.emplace_back(t[seg + half], t[seg + segs], seg + half, segs - half);
      }
    }
    // (a segment of no duration holds no instant)
    for (int c : {nd.child + 1, nd.child}) {
      const Node& h = tree.nodes[static_cast<size_t>(c)];
      if (h.segs > 1 || h.b > h.a) stack.push_back(c);
    }
  }
  cert.verdict = open ? Certificate::Verdict::undecided : Certificate::Verdict::feasible;
  return cert;
}

bool valid(const Trajectory& tr, double payload) {
  return tr.duration() > 0 && std::isfinite(tr.duration()) && payload >= 0 && std::isfinite(payload);
}

}  // namespace

Outcome<Certificate> certify(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt) {
  const detail::FlushTiny flush;
  if (!(tr.duration() > 0 && std::isfinite(tr.duration())))
    return Error{Error::Code::invalid_argument, "certify: the move's duration is not positive and finite"};
  if (auto m = check_payload(payload, "certify: payload"); !m) return m.error();
  Checker ck;
  set_up(ck, r, tr, payload);
  ck.tol = opt.tolerance;
  // The eight default roots' first look in lanes, before any tree: where it keeps all eight, the
  // search would only count them (eight sub-intervals, all kept by the look), so that is the answer
  std::uint64_t roots_kept = 0;
  // (not for a blend: its lanes' geometry is the straight line's)
  const bool roots_first = opt.initial == 8 && opt.natural_first && opt.lanes && ck.p.law != Law::fastest && ck.p.law != Law::blend && have_lanes();
  if (roots_first) {
    roots_kept = look_lanes_for(ck, root_timings(ck.p.law), 8);
    if (roots_kept == 0xffu) {
      Certificate c;
      c.verdict = Certificate::Verdict::feasible;
      c.intervals = c.natural = 8;
      return c;
    }
    if (opt.deeper > 0)
      if (auto c = look_deeper(ck, static_cast<unsigned>(roots_kept), opt.deeper)) return *c;
  }
  Tree tree;  // (nothing kept: one T)
  plant(tree, ck, tr, opt);
  return search(ck, tree, opt, ck.p.law == Law::fastest ? 1.0 : ck.p.T, roots_first ? &roots_kept : nullptr);
}

namespace detail {

std::array<double, 4> timing_rates(Law law, double a, double b) {
  const FlushTiny flush;
  const TimingM<Enc> tm = natural_timing(law, a, b);
  return {tm.s1.lo, tm.s1.hi, tm.s2.lo, tm.s2.hi};
}

std::uint64_t first_look_at_roots(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt, bool in_lanes) {
  const FlushTiny flush;
  if (!valid(tr, payload) || tr.law() == Law::fastest) return 0;
  Checker ck;
  set_up(ck, r, tr, payload);
  ck.tol = opt.tolerance;
  Tree tree;
  plant(tree, ck, tr, opt);
  if (in_lanes && have_lanes()) return look_at_roots(ck, tree);
  std::uint64_t bits = 0;
  for (int k = 0; k < std::min(tree.roots, 64); ++k)
    if (natural(ck, tree.nodes[static_cast<size_t>(k)]).state == 0) bits |= std::uint64_t{1} << k;
  return bits;
}

}  // namespace detail

struct CertifiedPath::Impl {
  Checker ck;
  Tree tree;
  CertifyOptions opt;
  Trajectory tr;
};

CertifiedPath::CertifiedPath(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.opt = opt, m.tr = tr;
  set_up(m.ck, r, m.tr, payload);
  m.ck.tol = opt.tolerance;
  m.tree.cap = kKeptGeometry;
  ok_ = tr.law() != Law::fastest && tr.law() != Law::blend && valid(tr, payload);  // (a blend's path depends on T)
  if (ok_) plant(m.tree, m.ck, m.tr, opt);
}

CertifiedPath::~CertifiedPath() = default;

namespace {

// the least T at which the point geometry g keeps its rates and forces (from the enclosures' midpoints:
// an estimate), +inf where no T does, 0 where every T does
double point_least_T(const Path& p, const Geo<Enc>& g) {
  const RobotSpec& sp = p.r->spec;
  const double Fmax = sp.force_max, vu = sp.speed_unloaded, vf = sp.speed_full_load;
  const double kF = (vu - vf) / Fmax;
  auto mid = [](const Enc& e) { return 0.5 * e.lo + 0.5 * e.hi; };
  double k_max = std::numeric_limits<double>::infinity();  // the largest k = 1/T (k2 = k^2) that keeps them
  for (int i = 0; i < 4; ++i) {
    const double P = mid(g.P[i]), c = mid(g.c[i]), Q = mid(g.Q[i]);
    if (!std::isfinite(P) || !std::isfinite(c) || !std::isfinite(Q)) return std::numeric_limits<double>::infinity();
    if (std::abs(c) > Fmax) return std::numeric_limits<double>::infinity();
    // |P k^2 + c| <= Fmax
    if (P != 0) k_max = std::min(k_max, std::sqrt(std::max(0.0, (Fmax - (P > 0 ? c : -c)) / std::abs(P))));
    // |Q| k <= vu - kF max(0, sg (P k^2 + c)), sg the rate's sign: where the load opposes the motion,
    // alpha k^2 + beta k - gamma <= 0
    if (Q == 0) continue;
    const double sg = Q > 0 ? 1 : -1, alpha = kF * sg * P, beta = std::abs(Q), gamma = vu - kF * sg * c;
    double k = vu / beta;  // the load helps
    if (sg * (P * k * k + c) > 0) {
      const double disc = beta * beta + 4 * alpha * gamma;
      k = gamma <= 0 ? 0 : disc <= 0 ? k : 2 * gamma / (beta + std::sqrt(disc));
    }
    k_max = std::min(k_max, k);
  }
  return 1 / k_max;
}

}  // namespace

CertifiedPath::Estimate CertifiedPath::estimate(int grid) {
  const detail::FlushTiny flush;
  Estimate e;
  if (!ok_ || grid < 2 || grid > 65536) return e;
  const Checker& ck = impl_->ck;
  auto at = [&](double tau) {
    Geo<Enc> g;
    geometry(ck.p, ck.timing(tau, 0), g);
    return point_least_T(ck.p, g);
  };
  int best = 0;
  double best_T = -1;
  for (int k = 0; k <= grid; ++k) {
    const double T = at(static_cast<double>(k) / grid);
    if (T > best_T) best_T = T, best = k;
  }
  if (!std::isfinite(best_T) || best_T <= 0) return e;
  // golden section over the grid steps either side of the best instant
  double a = std::max(0.0, (best - 1.0) / grid), b = std::min(1.0, (best + 1.0) / grid);
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = at(x1), f2 = at(x2);
  while (b - a > 1e-7) {
    if (f1 >= f2) b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = at(x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = at(x2);
  }
  e.tau = f1 >= f2 ? x1 : x2;
  e.T = std::max({best_T, f1, f2});
  if (best_T >= e.T) e.tau = static_cast<double>(best) / grid;
  return e;
}

bool CertifiedPath::broken(double T, double tau) {
  const detail::FlushTiny flush;
  if (!ok_ || !(T > 0) || !std::isfinite(T) || !(tau >= 0 && tau <= 1)) return false;
  const Checker& ck = impl_->ck;
  Geo<Enc> g;
  geometry(ck.p, ck.timing(tau, 0), g);
  const Enc k1 = Enc(1.0) / Enc(T);
  return check(ck.p, g, k1, sqr(k1), ck.tol).state == 2;
}

Outcome<Certificate> CertifiedPath::at(double T) {
  const detail::FlushTiny flush;
  if (!ok_)
    return Error{Error::Code::invalid_argument, "certify: a kept path is link-sine's, line-cubic's or line-soft's, with a finite payload >= 0"};
  if (!(T > 0) || !std::isfinite(T)) return Error{Error::Code::invalid_argument, "certify: the move's duration is not positive and finite"};
  Checker& ck = impl_->ck;
  ck.p.T = T;
  ck.k1 = Enc(1.0) / Enc(T);
  ck.k2 = sqr(ck.k1);
  return search(ck, impl_->tree, impl_->opt, T);
}

}  // namespace tripod
