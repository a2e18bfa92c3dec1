#pragma once
// The block evaluator of sample_batch.hpp, written once over a lane policy L: SimdLanes<A> for an
// xsimd instruction set A (each translation unit that includes this instantiates it for the one it is
// compiled with), or ScalarLanes, one sample at a time, where xsimd has no double-precision SIMD
// (and as one more kernel for the tests to compare).

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#ifdef TRIPOD_HAVE_XSIMD
#include <xsimd/xsimd.hpp>
#else
// built without xsimd (a core-only build may leave it out): the scalar kernel alone
#define XSIMD_NO_SUPPORTED_ARCHITECTURE
#endif

#include "sample_batch.hpp"
#include "tripod/limits.hpp"

namespace tripod::detail {

#ifndef XSIMD_NO_SUPPORTED_ARCHITECTURE
template <class A>
struct SimdLanes {
  using V = xsimd::batch<double, A>;
  using Mask = xsimd::batch_bool<double, A>;
  static constexpr int W = static_cast<int>(V::size);
  static const char* name() { return A::name(); }
  static V load(const double* p) { return V::load_aligned(p); }
  static void store(const V& v, double* p) { v.store_aligned(p); }
  static V sqrt(const V& x) { return xsimd::sqrt(x); }
  static V abs(const V& x) { return xsimd::abs(x); }
  static V min(const V& a, const V& b) { return xsimd::min(a, b); }
  static V max(const V& a, const V& b) { return xsimd::max(a, b); }
  static V select(const Mask& m, const V& a, const V& b) { return xsimd::select(m, a, b); }
  static std::pair<V, V> sincos(const V& x) { return xsimd::sincos(x); }
  static bool all(const Mask& m) { return xsimd::all(m); }
  static bool any(const Mask& m) { return xsimd::any(m); }
};
#endif

struct ScalarLanes {
  using V = double;
  using Mask = bool;
  static constexpr int W = 1;
  static const char* name() { return "scalar"; }
  static V load(const double* p) { return *p; }
  static void store(V v, double* p) { *p = v; }
  static V sqrt(V x) { return std::sqrt(x); }
  static V abs(V x) { return std::abs(x); }
  static V min(V a, V b) { return std::min(a, b); }
  static V max(V a, V b) { return std::max(a, b); }
  static V select(Mask m, V a, V b) { return m ? a : b; }
  static std::pair<V, V> sincos(V x) { return {std::sin(x), std::cos(x)}; }
  static bool all(Mask m) { return m; }
  static bool any(Mask m) { return m; }
};

template <class L>
struct BlockKernel {
  using V = typename L::V;
  using Mask = typename L::Mask;
  static constexpr int W = L::W;
  static_assert(kBlock % W == 0);

  struct V3 {
    V x, y, z;
  };
  static V dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
  static V3 cross(const V3& a, const V3& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
  static V3 scale(const V3& a, const V& k) { return {a.x * k, a.y * k, a.z * k}; }
  static V3 sub(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  static double lanes_max(const V& x) {
    alignas(64) double a[W];
    L::store(x, a);
    double m = a[0];
    for (int k = 1; k < W; ++k) m = std::max(m, a[k]);
    return m;
  }
  static double lanes_min(const V& x) { return -lanes_max(-x); }
  static V finite(const V& x) { return x - x; }  // 0 where x is finite, NaN elsewhere
  // a tripod-frame direction in base coordinates (x, u, v), dotted with a base-frame axis
  static V base_cosine(const Vec3& axis, const V3& w, const V& s, const V& c) {
    return axis.x() * w.x + axis.y() * (w.y * c + w.z * s) + axis.z() * (w.z * c - w.y * s);
  }

  static void run(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) {
    const RobotSpec& sp = r.spec;
    const double T = tr.duration();
    const Law law = tr.law();
    const bool link_space = law == Law::link_sine || law == Law::fastest || law == Law::blend;
    const double OA = sp.OA, OB = sp.OB, g = sp.gravity, m = sp.m + payload;
    const double w = 2 * std::numbers::pi;
    // T > 0: every trajectory has a positive duration; divisions other than tau's are by reciprocals
    const double inv_T = 1 / T, inv_T2 = inv_T * inv_T, inv_w = 1 / w, inv_Fmax = 1 / sp.force_max;
    const double inf = std::numeric_limits<double>::infinity();
    // a hinge without a limit passes any cosine
    double cos_min[kHingeCount];
    for (int h = 0; h < kHingeCount; ++h)
      cos_min[h] = r.hinge_active(static_cast<HingeId>(h)) ? sp.hinge[h].cos_half_angle : -inf;
    const V3 D{V(0.0), V(-sp.OK), V(-sp.DK)};
    // the fastest law's timing is a table: looked up one sample at a time
    alignas(64) double tab_s[kBlock], tab_ds[kBlock], tab_dds[kBlock];
    if (law == Law::fastest)
      for (int k = 0; k < kBlock; ++k) {
        const Timing tm = tr.timing().at(std::clamp(b.t[k], 0.0, T));
        tab_s[k] = tm.s, tab_ds[k] = tm.ds, tab_dds[k] = tm.dds;
      }
    V peak_speed[4], peak_force[4], max_eq10(0.0), min_margin(inf);
    for (int i = 0; i < 4; ++i) peak_speed[i] = peak_force[i] = V(0.0);
    Mask all_clean(true), rising[4], falling[4];
    for (int i = 0; i < 4; ++i) rising[i] = falling[i] = Mask(false);
    for (int j = 0; j < kBlock; j += W) {
      const V t = L::load(b.t + j);
      const V tau = L::min(L::max(t, V(0.0)), V(T)) / T;  // divided: 1 exactly at T, where the rates vanish
      // the timing s(t) and its time derivatives
      V s(0.0), ds(0.0), dds(0.0);
      switch (law) {
        case Law::link_sine: {
          const auto sc = L::sincos(w * tau);
          s = tau - sc.first * inv_w, ds = (1 - sc.second) * inv_T, dds = w * sc.first * inv_T2;
          break;
        }
        case Law::fastest:
          s = L::load(tab_s + j), ds = L::load(tab_ds + j), dds = L::load(tab_dds + j);
          break;
        case Law::blend: break;  // (each link its own quintic, below)
        case Law::line_cubic:
          s = tau * tau * (3 - 2 * tau), ds = 6 * tau * (1 - tau) * inv_T, dds = (6 - 12 * tau) * inv_T2;
          break;
        case Law::line_soft: {
          const V t2 = tau * tau, t3 = t2 * tau;
          s = t3 * (10 - 15 * tau + 6 * t2), ds = 30 * t2 * (1 - 2 * tau + t2) * inv_T;
          dds = 60 * tau * (1 - 3 * tau + 2 * t2) * inv_T2;
          break;
        }
      }
      V l[4], ld[4], ldd[4];
      V3 M, Md, Mdd;
      V sn(0.0), cs(0.0), phid(0.0), phidd(0.0);
      Mask ok(true), pose_found(true);
      if (link_space) {
        if (law == Law::blend) {
          const auto& c = tr.poly();
          const Mask moving = t <= V(T);
          for (int i = 0; i < 4; ++i) {
            l[i] = tr.l0()[i] + tau * (c[1][i] + tau * (c[2][i] + tau * (c[3][i] + tau * (c[4][i] + tau * c[5][i]))));
            const V d1 = c[1][i] + tau * (2 * c[2][i] + tau * (3 * c[3][i] + tau * (4 * c[4][i] + tau * (5 * c[5][i]))));
            const V d2 = 2 * c[2][i] + tau * (6 * c[3][i] + tau * (12 * c[4][i] + tau * (20 * c[5][i])));
            ld[i] = L::select(moving, d1 * inv_T, V(0.0)), ldd[i] = L::select(moving, d2 * inv_T2, V(0.0));
          }
        } else {
          for (int i = 0; i < 4; ++i) {
            const double d = tr.lk()[i] - tr.l0()[i];
            l[i] = tr.l0()[i] + d * s, ld[i] = d * ds, ldd[i] = d * dds;
          }
        }
        // forward kinematics in closed form (as forward_kinematics, on the robot's assembly branch)
        const V l1s = l[0] * l[0], l2s = l[1] * l[1], l3s = l[2] * l[2], l4s = l[3] * l[3];
        const V sa = (r.c_l4 - l4s) * r.inv_2OA_R;
        const V ca = L::sqrt(1 - sa * sa);
        sn = r.sin_psi * ca + r.cos_psi * sa;
        cs = r.cos_psi * ca - r.sin_psi * sa;
        const V x = (l3s - l2s) * r.inv_4OB;
        const V m2 = 0.5 * (l2s + l3s) - OB * OB;
        const V v = (m2 + OA * OA - l1s) * r.inv_2OA;
        const V u2 = m2 - x * x - v * v;
        pose_found = (sa >= -1.0) & (sa <= 1.0) & (u2 >= 0.0);
        const V u = L::sqrt(u2) * (sp.assembly == Branch::working ? 1.0 : -1.0);  // the robot's branch
        M = {x, u * cs - v * sn, u * sn + v * cs};
      } else {
        const Pose& q0 = tr.q0();
        const Pose& qk = tr.qk();
        const double dx = qk.p_OM.x() - q0.p_OM.x(), dy = qk.p_OM.y() - q0.p_OM.y(), dz = qk.p_OM.z() - q0.p_OM.z();
        const double dphi = qk.phi - q0.phi;
        M = {q0.p_OM.x() + s * dx, q0.p_OM.y() + s * dy, q0.p_OM.z() + s * dz};
        Md = {ds * dx, ds * dy, ds * dz};
        Mdd = {dds * dx, dds * dy, dds * dz};
        phid = ds * dphi, phidd = dds * dphi;
        const auto sc = L::sincos(q0.phi + s * dphi);
        sn = sc.first, cs = sc.second;
      }
      // the link frame (as link_frame)
      const V3 Ap{V(0.0), -OA * sn, OA * cs};
      const V3 dA{V(0.0), -OA * cs, -OA * sn};
      const V3 rv[4] = {sub(M, Ap), {M.x - OB, M.y, M.z}, {M.x + OB, M.y, M.z}, sub(Ap, D)};
      V3 e[4];
      V len[4], inv_len[4];
      for (int i = 0; i < 4; ++i) {
        len[i] = L::sqrt(dot(rv[i], rv[i]));
        inv_len[i] = 1 / len[i];
        e[i] = scale(rv[i], inv_len[i]);
      }
      const V3 c23 = cross(e[1], e[2]), c31 = cross(e[2], e[0]), c12 = cross(e[0], e[1]);
      const V det = dot(e[0], c23);
      const V J14 = -dot(e[0], dA), J44 = dot(e[3], dA);
      const V inv_det = 1 / det, inv_J44 = 1 / J44;
      const V measure = L::min(L::abs(det), L::abs(J44) / OA);
      const Mask regular = measure >= sp.singularity_threshold;
      if (link_space) {
        // pose rates from the rod rates, then the accelerations from J qdd = ldd - c(q, qd)
        phid = ld[3] * inv_J44;
        const V b0 = ld[0] - J14 * phid;
        Md = scale({b0 * c23.x + ld[1] * c31.x + ld[2] * c12.x, b0 * c23.y + ld[1] * c31.y + ld[2] * c12.y,
                    b0 * c23.z + ld[1] * c31.z + ld[2] * c12.z},
                   inv_det);
        const V ph2 = phid * phid;
        const V3 Ad = scale(dA, phid);
        auto bend = [](const V3& ev, const V3& rd, const V& inv_l) {
          const V ed = dot(ev, rd);
          return (dot(rd, rd) - ed * ed) * inv_l;
        };
        const V c0 = dot(e[0], Ap) * ph2 + bend(e[0], sub(Md, Ad), inv_len[0]);
        const V c1 = bend(e[1], Md, inv_len[1]), c2 = bend(e[2], Md, inv_len[2]);
        const V c3 = -dot(e[3], Ap) * ph2 + bend(e[3], Ad, inv_len[3]);
        phidd = (ldd[3] - c3) * inv_J44;
        const V a0 = ldd[0] - c0 - J14 * phidd, a1 = ldd[1] - c1, a2 = ldd[2] - c2;
        Mdd = scale({a0 * c23.x + a1 * c31.x + a2 * c12.x, a0 * c23.y + a1 * c31.y + a2 * c12.y,
                     a0 * c23.z + a1 * c31.z + a2 * c12.z},
                    inv_det);
        ok = pose_found & regular;
      } else {
        for (int i = 0; i < 4; ++i) l[i] = len[i];
        ld[0] = dot(e[0], Md) + J14 * phid, ld[1] = dot(e[1], Md), ld[2] = dot(e[2], Md), ld[3] = J44 * phid;
        ok = regular;
      }
      // inverse dynamics (as inverse_dynamics on the frame)
      const V kb = m * inv_det;
      const V3 bv{kb * Mdd.x, kb * Mdd.y, kb * (Mdd.z + g)};
      V F[4];
      F[0] = dot(bv, c23), F[1] = dot(bv, c31), F[2] = dot(bv, c12);
      F[3] = (sp.m_A * OA * (OA * phidd - g * sn) - J14 * F[0]) * inv_J44;
      ok = ok & ((finite(F[0]) + finite(F[1]) + finite(F[2]) + finite(F[3])) == 0.0);
      const V cosv[kHingeCount] = {base_cosine(sp.hinge[0].axis, e[0], sn, cs), base_cosine(sp.hinge[1].axis, e[1], sn, cs),
                                   base_cosine(sp.hinge[2].axis, e[2], sn, cs), dot({V(sp.hinge[3].axis.x()), V(sp.hinge[3].axis.y()), V(sp.hinge[3].axis.z())}, e[3]),
                                   base_cosine(sp.hinge[4].axis, {-e[3].x, -e[3].y, -e[3].z}, sn, cs)};
      // eq. 10 as the paper splits it: ld1 = e1 . v_M - e1 . v_A
      const V eq10 = L::abs(ld[0] - (dot(e[0], Md) - dot(e[0], dA) * phid));
      const Mask has_pose = link_space ? ok : Mask(true);
      for (int i = 0; i < 4; ++i) {
        L::store(l[i], b.l[i] + j);
        L::store(ld[i], b.ld[i] + j);
        L::store(L::select(ok, F[i], V(0.0)), b.F[i] + j);
      }
      L::store(L::select(pose_found, M.x, V(0.0)), b.M[0] + j);
      L::store(L::select(pose_found, M.y, V(0.0)), b.M[1] + j);
      L::store(L::select(pose_found, M.z, V(0.0)), b.M[2] + j);
      for (int h = 0; h < kHingeCount; ++h) L::store(cosv[h], b.cosine[h] + j);
      L::store(L::select(has_pose, eq10, V(0.0)), b.eq10 + j);
      L::store(L::select(ok, V(1.0), V(0.0)), b.ok + j);
    }
    // the limits, from what the first pass stored (two passes keep fewer values live at once)
    for (int j = 0; j < kBlock; j += W) {
      const Mask ok = L::load(b.ok + j) != 0.0;
      Mask keeps = ok;
      V l[4], ld[4], F[4];
      for (int i = 0; i < 4; ++i) {
        l[i] = L::load(b.l[i] + j), ld[i] = L::load(b.ld[i] + j), F[i] = L::load(b.F[i] + j);
        keeps = keeps & (l[i] >= sp.length[i].min) & (l[i] <= sp.length[i].max);
      }
      if (sp.hinge_limits)
        for (int h = 0; h < kHingeCount; ++h) keeps = keeps & (L::load(b.cosine[h] + j) >= cos_min[h]);
      V margin(inf);
      for (int i = 0; i < 4; ++i) {
        // the load-dependent speed (speed_limit)
        const V against = L::select(ld[i] > 0.0, F[i], L::select(ld[i] < 0.0, -F[i], L::abs(F[i])));
        const V load = L::min(L::max(against * inv_Fmax, V(0.0)), V(1.0));
        const V lim = sp.speed_unloaded - (sp.speed_unloaded - sp.speed_full_load) * load;
        const V mi = lim - L::abs(ld[i]);
        margin = L::min(margin, mi);
        keeps = keeps & (mi >= 0.0) & (L::abs(F[i]) <= sp.force_max);
      }
      margin = L::select(ok, margin, V(inf));
      L::store(margin, b.speed_margin + j);
      L::store(L::select(keeps, V(1.0), V(0.0)), b.clean + j);
      for (int i = 0; i < 4; ++i) {
        peak_speed[i] = L::max(peak_speed[i], L::abs(ld[i])), peak_force[i] = L::max(peak_force[i], L::abs(F[i]));
        rising[i] = rising[i] | (ld[i] > kRateZero), falling[i] = falling[i] | (ld[i] < -kRateZero);
      }
      max_eq10 = L::max(max_eq10, L::load(b.eq10 + j));
      min_margin = L::min(min_margin, margin);
      all_clean = all_clean & keeps;
    }
    for (int i = 0; i < 4; ++i) b.peak_speed[i] = lanes_max(peak_speed[i]), b.peak_force[i] = lanes_max(peak_force[i]);
    b.max_eq10 = lanes_max(max_eq10);
    b.min_speed_margin = lanes_min(min_margin);
    b.all_clean = L::all(all_clean);
    for (int i = 0; i < 4; ++i) b.rising[i] = L::any(rising[i]), b.falling[i] = L::any(falling[i]);
    // the gripper's path over the block
    double path = 0;
    if (b.has_prev) {
      const double dx = b.M[0][0] - b.prev_M[0], dy = b.M[1][0] - b.prev_M[1], dz = b.M[2][0] - b.prev_M[2];
      path = std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    for (int k = 1; k < kBlock; ++k) {
      const double dx = b.M[0][k] - b.M[0][k - 1], dy = b.M[1][k] - b.M[1][k - 1], dz = b.M[2][k] - b.M[2][k - 1];
      path += std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    b.path = path;
  }
};

}  // namespace tripod::detail
