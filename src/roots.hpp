#pragma once
// Internal to the core: bracketed root finding.

#include <cmath>
#include <limits>

namespace tripod::detail {

// A root of f in [a, b], f(a) = fa and f(b) = fb of opposite signs: the Illinois variant of regula
// falsi (superlinear; at most 60 evaluations, stops when f is 0 or the bracket is under 1e-14).
template <class F>
double illinois(const F& f, double a, double b, double fa, double fb) {
  int side = 0;
  double c = a;
  for (int k = 0; k < 60; ++k) {
    c = (a * fb - b * fa) / (fb - fa);
    const double fc = f(c);
    if (fc == 0 || std::abs(b - a) < 1e-14) break;
    if ((fc > 0) == (fb > 0)) {
      b = c, fb = fc;
      if (side == -1) fa *= 0.5;
      side = -1;
    } else {
      a = c, fa = fc;
      if (side == +1) fb *= 0.5;
      side = +1;
    }
  }
  return c;
}

// A root of f in [a, b], f(a) = fa and f(b) = fb of opposite signs, where fd(x) gives f(x) and f'(x) as a
// pair: Newton's method kept within the bracket (each value's sign shrinks it; a step that would leave
// it, or a derivative that is 0 or not finite, bisects instead). Quadratic near a simple root; stops
// when f is 0, the step is under 4 ulps or the bracket under 1e-14 (at most 60 evaluations).
template <class FD>
double newton_bracketed(const FD& fd, double a, double b, double fa, double fb) {
  double x = (a * fb - b * fa) / (fb - fa);  // (from the chord's root)
  if (!((x - a) * (x - b) < 0)) x = 0.5 * (a + b);
  for (int k = 0; k < 60; ++k) {
    const auto [f, d] = fd(x);
    if (f == 0) return x;
    if ((f > 0) == (fa > 0)) a = x, fa = f;
    else b = x;
    double next = x - f / d;
    // (settled: a step under 4 ulps, whichever way rounding points it)
    if (std::isfinite(next) && std::abs(next - x) <= 4 * std::numeric_limits<double>::epsilon() * (1 + std::abs(x))) return next;
    if (!std::isfinite(next) || !((next - a) * (next - b) < 0)) next = 0.5 * (a + b);
    if (std::abs(b - a) < 1e-14) return next;
    x = next;
  }
  return x;
}

}  // namespace tripod::detail
