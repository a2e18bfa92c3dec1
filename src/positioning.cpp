#include "tripod/positioning.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <limits>

#include "tripod/dynamics.hpp"

namespace tripod {

namespace {

// eq. 4's cost given sin(phi) and cos(phi): links 1 and 4 as inverse_kinematics finds them
double cost_sc(const Robot& r, const Lengths& l0, const Vec3& p, double s, double c) {
  const double OA = r.spec.OA;
  const double ay = p.y() + OA * s, az = p.z() - OA * c, dy4 = r.spec.OK - OA * s, dz4 = OA * c + r.spec.DK;
  const double e1 = std::sqrt(p.x() * p.x() + ay * ay + az * az) - l0[0], e4 = std::sqrt(dy4 * dy4 + dz4 * dz4) - l0[3];
  return e1 * e1 + e4 * e4;
}

// eq. 4's cost and its first two derivatives in phi (links 1 and 4 as cost_sc has them): with
// n1 = |(x, y + OA s, z - OA c)|, n4 = |(OK - OA s, OA c + DK)| and e = n - l0, f = e1^2 + e4^2
struct CostD {
  double f, d1, d2;
};
CostD cost_d(const Robot& r, const Lengths& l0, const Vec3& p, double phi) {
  const double OA = r.spec.OA, s = std::sin(phi), c = std::cos(phi);
  const double ay = p.y() + OA * s, az = p.z() - OA * c, dy4 = r.spec.OK - OA * s, dz4 = OA * c + r.spec.DK;
  const double n1 = std::sqrt(p.x() * p.x() + ay * ay + az * az), n4 = std::sqrt(dy4 * dy4 + dz4 * dz4);
  const double e1 = n1 - l0[0], e4 = n4 - l0[3];
  // n' = g / n, n'' = (g' - n'^2) / n
  const double g1 = OA * (ay * c + az * s), g1d = OA * (OA - ay * s + az * c);
  const double g4 = -OA * (dy4 * c + dz4 * s), g4d = OA * (OA + dy4 * s - dz4 * c);
  const double n1d = g1 / n1, n4d = g4 / n4, n1dd = (g1d - n1d * n1d) / n1, n4dd = (g4d - n4d * n4d) / n4;
  return {e1 * e1 + e4 * e4, 2 * (e1 * n1d + e4 * n4d), 2 * (n1d * n1d + e1 * n1dd + n4d * n4d + e4 * n4dd)};
}

// The least cost on [a, b] near x0: Newton's method on the derivative, kept within the bracket (the
// derivative's sign at each step shrinks it), halving it where a step would leave it or the curvature
// is not positive. The derivative's root to rounding (Brent's method on values alone stops at about
// sqrt(eps) in phi): the last point evaluated, once the next step is under 4 ulps, and its cost
// (positioning_cost's, the same expressions). NaN when it does not settle in 60 steps.
struct Min {
  double x, f;
};
Min newton_min(const Robot& r, const Lengths& l0, const Vec3& p, double a, double b, double x0) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  double x = x0;
  for (int k = 0; k < 60; ++k) {
    const CostD d = cost_d(r, l0, p, x);
    if (!std::isfinite(d.d1) || !std::isfinite(d.d2)) return {nan, nan};
    // the side the minimum lies on shrinks the bracket
    if (d.d1 > 0) b = x;
    else if (d.d1 < 0) a = x;
    else return {x, d.f};
    const double eps4 = 4 * std::numeric_limits<double>::epsilon() * (1 + std::abs(x));
    double next = d.d2 > 0 ? x - d.d1 / d.d2 : 0.5 * (a + b);
    // (settled: a step under 4 ulps, whichever way rounding points it; x is now an end of the bracket)
    if ((d.d2 > 0 && std::abs(next - x) <= eps4) || b - a <= 1e-15) return {x, d.f};
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    x = next;
  }
  return {nan, nan};
}

}  // namespace

double positioning_cost(const Robot& r, const Lengths& l0, const Vec3& p, double phi) {
  return cost_sc(r, l0, p, std::sin(phi), std::cos(phi));
}

IntervalSet static_force_windows(const Robot& r, const Vec3& p, const IntervalSet& windows, double payload,
                                 double fraction) {
  auto ok = [&](double phi) {
    auto F = inverse_dynamics(r, Pose{p, phi}, Vec4::Zero(), payload);
    return F.ok() && F->cwiseAbs().maxCoeff() <= fraction * r.spec.force_max;
  };
  IntervalSet out;
  for (const auto& iv : windows) {
    const int n = std::max(2, static_cast<int>(std::ceil(iv.length() / 0.002)));
    auto edge = [&](double in, double outside) {
      for (int k = 0; k < 60; ++k) {
        const double m = 0.5 * (in + outside);
        (ok(m) ? in : outside) = m;
      }
      return in;
    };
    double start = 0;
    bool inside = false;
    double prev = iv.lo;
    for (int k = 0; k <= n; ++k) {
      const double phi = iv.lo + iv.length() * k / n;
      const bool o = ok(phi);
      if (o && !inside) start = k == 0 ? phi : edge(phi, prev), inside = true;
      if (!o && inside) out.add(start, edge(prev, phi)), inside = false;
      prev = phi;
    }
    if (inside) out.add(start, iv.hi);
  }
  return out;
}

namespace {

// The least-cost tilt over the windows f among the candidates of each window (a scan against several
// local minima, then Newton's method in the best bracket; the scan's point; the middle), of those
// `accept` takes
template <class Accept>
std::optional<double> least_cost(const Robot& r, const Lengths& l0, const Vec3& p, const IntervalSet& f,
                                 const Accept& accept) {
  // keep clear of the window ends by a hair so the result passes the strict limit check
  constexpr double kInset = 1e-10;
  std::optional<double> best;
  double best_cost = 0;
  // a candidate and its cost: false where it is the best so far but not accepted
  auto consider = [&](double ph, double c) {
    if (best && c >= best_cost) return true;
    if (!accept(ph)) return false;
    best = ph, best_cost = c;
    return true;
  };
  for (const auto& iv : f) {
    if (iv.length() <= 2 * kInset) {  // a sliver: on the boundary within rounding
      const double mid = 0.5 * (iv.lo + iv.hi);
      consider(mid, positioning_cost(r, l0, p, mid));
      continue;
    }
    const double lo = iv.lo + kInset, hi = iv.hi - kInset;
    const int n = std::max(4, static_cast<int>(std::ceil((hi - lo) / 0.02)));
    int ib = 0;
    double cb = 1e300, c_before = 0, c_after = 0;  // the least cost scanned, and its neighbours'
    // the scan's sines and cosines by turning through the step h (it only brackets the minimum), a
    // chunk at a time: the turning is sequential, the costs are not (a loop the compiler vectorises)
    const double h = (hi - lo) / n, sh = std::sin(h), ch = std::cos(h);
    double sn = std::sin(lo), cs = std::cos(lo), c_last = 0;
    constexpr int kChunk = 32;
    std::array<double, kChunk> sv, cv, fv;
    for (int i0 = 0; i0 <= n; i0 += kChunk) {
      const int m = std::min(kChunk, n + 1 - i0);
      for (int j = 0; j < m; ++j) {
        sv[j] = sn, cv[j] = cs;
        const double s_next = sn * ch + cs * sh;
        cs = cs * ch - sn * sh, sn = s_next;
      }
      for (int j = 0; j < m; ++j) fv[j] = cost_sc(r, l0, p, sv[j], cv[j]);
      for (int j = 0; j < m; ++j) {
        if (i0 + j == ib + 1) c_after = fv[j];
        if (fv[j] < cb) cb = fv[j], ib = i0 + j, c_before = c_last;
        c_last = fv[j];
      }
    }
    const double x_b = lo + (hi - lo) * ib / n;
    const double a = lo + (hi - lo) * std::max(ib - 1, 0) / n;
    const double b = lo + (hi - lo) * std::min(ib + 1, n) / n;
    // Newton's method from the vertex of the parabola through the least cost and its neighbours (within
    // the bracket), else from the scan's point
    double x0 = x_b;
    if (ib > 0 && ib < n) {
      const double curv = c_before - 2 * cb + c_after, dx = 0.5 * h * (c_before - c_after) / curv;
      if (curv > 0 && std::abs(dx) < h) x0 = x_b + dx;
    }
    const Min nm = newton_min(r, l0, p, a, b, x0);
    // (the scan's point at the cost the scan found, from its turned sines, which drift by some ulps a
    // step; the window's middle only where neither is accepted, a verified fallback should rounding
    // spoil both)
    const bool taken = std::isfinite(nm.x) && consider(nm.x, nm.f);
    if (!consider(x_b, cb) && !taken) {
      const double mid = 0.5 * (lo + hi);
      consider(mid, positioning_cost(r, l0, p, mid));
    }
  }
  return best;
}

}  // namespace

std::optional<double> optimal_phi(const Robot& r, const Lengths& l0, const Vec3& p, const IntervalSet* windows) {
  // only verified tilts
  auto verified = [&](double ph) { return check_limits(r, Pose{p, ph}).empty(); };
  if (windows) return least_cost(r, l0, p, *windows, verified);
  // First over the tilts that meet every limit but hinge A's cone, a superset of the feasible ones
  // found without the cone's numerical arcs. A set's least cost is at most its subset's, so where the
  // superset's minimiser passes every limit, it is the feasible tilts' minimiser too, and the search
  // stops (the scan that brackets the minimum is the same approximation either way). Otherwise (the
  // cone bounds the optimum, or rounding at a window's end) the feasible tilts are searched, their
  // candidates verified one by one.
  if (r.hinge_active(HingeId::A) && r.spec.hinge_limits) {
    const auto any = [](double) { return true; };
    const std::optional<double> outer = least_cost(r, l0, p, feasible_phi_but_cone_A(r, p), any);
    if (!outer) return std::nullopt;  // no tilt meets even the other limits
    if (verified(*outer)) return outer;
  }
  return least_cost(r, l0, p, feasible_phi(r, p), verified);
}

Outcome<Positioning> position(const Robot& r, const Lengths& l0, const Vec3& p, const PositioningOptions& opt) {
  for (double v : l0)
    if (!std::isfinite(v)) return Error{Error::Code::invalid_argument, "start lengths must be finite"};
  if (!p.allFinite()) return Error{Error::Code::invalid_argument, "the target must be finite"};
  if (!(opt.hold_fraction > 0 && opt.hold_fraction <= 1))
    return Error{Error::Code::invalid_argument, "the hold fraction must be in (0, 1]"};
  if (opt.hold_payload)
    if (auto m = check_payload(*opt.hold_payload, "the held payload"); !m) return m.error();
  Positioning out;
  out.target = p;
  Vec3 goal = p;
  std::optional<double> phi = optimal_phi(r, l0, p);
  out.reachable = phi.has_value();
  if (!phi) {
    const Membership m = classify(r, p);
    out.reasons = m.reasons;
    out.reason_phi = m.phi;
    auto near = nearest_point(r, p);
    if (!near) return near.error();
    goal = *near;
    phi = optimal_phi(r, l0, goal);
    if (!phi) return Error{Error::Code::internal, "the nearest reachable point has no feasible tilt"};
  }
  if (opt.hold_payload) {
    // only the tilts at which the links hold the payload at rest
    const IntervalSet w = static_force_windows(r, goal, feasible_phi(r, goal), *opt.hold_payload, opt.hold_fraction);
    if (auto held = optimal_phi(r, l0, goal, &w)) {
      phi = held;
    } else {
      out.force_limited = true;  // every reachable tilt overloads a link: eq. 4's tilt is kept, flagged
      out.reachable = false;
    }
  }
  out.nearest = goal;
  out.pose = Pose{goal, *phi};
  out.l = inverse_kinematics(r, out.pose);
  // eq. 4's cost from links 1 and 4 as inverse_kinematics finds them (positioning_cost's expressions)
  const double e1 = out.l[0] - l0[0], e4 = out.l[3] - l0[3];
  out.cost = e1 * e1 + e4 * e4;
  if (auto F = inverse_dynamics(r, out.pose, Vec4::Zero(), opt.hold_payload.value_or(0))) out.static_force = *F;
  // the promise, never a configuration past a limit: optimal_phi returns only tilts that passed
  // check_limits at this very pose (the same computation again could not fail)
  return out;
}

}  // namespace tripod
