#pragma once
// Internal to the core: bracketed root finding.

#include <cmath>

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

}  // namespace tripod::detail
