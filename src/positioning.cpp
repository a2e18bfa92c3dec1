#include "tripod/positioning.hpp"

#include <cmath>

#include <boost/math/tools/minima.hpp>

namespace tripod {

double positioning_cost(const Robot& r, const Lengths& l0, const Vec3& p, double phi) {
  const Lengths l = inverse_kinematics(r, Pose{p, phi});
  return (l[0] - l0[0]) * (l[0] - l0[0]) + (l[3] - l0[3]) * (l[3] - l0[3]);
}

std::optional<double> optimal_phi(const Robot& r, const Lengths& l0, const Vec3& p) {
  // keep clear of the window ends by a hair so the result passes the strict limit check
  constexpr double kInset = 1e-10;
  const IntervalSet f = feasible_phi(r, p);
  std::optional<double> best;
  double best_cost = 0;
  auto consider = [&](double ph) {
    const double c = positioning_cost(r, l0, p, ph);
    if (best && c >= best_cost) return;
    if (!check_limits(r, Pose{p, ph}).empty()) return;  // only verified tilts
    best = ph, best_cost = c;
  };
  for (const auto& iv : f) {
    if (iv.length() <= 2 * kInset) {  // a sliver: on the boundary within rounding
      consider(0.5 * (iv.lo + iv.hi));
      continue;
    }
    const double lo = iv.lo + kInset, hi = iv.hi - kInset;
    // a scan against several local minima, then Brent's method in the best bracket
    const int n = std::max(4, static_cast<int>(std::ceil((hi - lo) / 0.02)));
    int ib = 0;
    double cb = 1e300;
    for (int i = 0; i <= n; ++i) {
      const double c = positioning_cost(r, l0, p, lo + (hi - lo) * i / n);
      if (c < cb) cb = c, ib = i;
    }
    const double a = lo + (hi - lo) * std::max(ib - 1, 0) / n;
    const double b = lo + (hi - lo) * std::min(ib + 1, n) / n;
    const auto m = boost::math::tools::brent_find_minima(
        [&](double ph) { return positioning_cost(r, l0, p, ph); }, a, b, 52);
    consider(m.first);
    consider(lo + (hi - lo) * ib / n);
    consider(0.5 * (lo + hi));  // a verified fallback should rounding spoil both
  }
  return best;
}

Outcome<Positioning> position(const Robot& r, const Lengths& l0, const Vec3& p) {
  for (double v : l0)
    if (!std::isfinite(v)) return Error{Error::Code::invalid_argument, "start lengths must be finite"};
  if (!p.allFinite()) return Error{Error::Code::invalid_argument, "the target must be finite"};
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
  out.nearest = goal;
  out.pose = Pose{goal, *phi};
  out.l = inverse_kinematics(r, out.pose);
  out.cost = positioning_cost(r, l0, goal, *phi);
  // the promise: never a configuration past a limit (optimal_phi verified it; this guards the guard)
  if (!check_limits(r, out.pose, out.l).empty())
    return Error{Error::Code::internal, "positioning produced a configuration past a limit"};
  return out;
}

}  // namespace tripod
