#pragma once
// Internal to the core: the two-variable linear programmes of the fastest law's timing (topp.cpp).
// Rows a u + b x <= c, x = sdot^2 >= 0, u = sddot: the interval of x for which some u satisfies them
// all. x_range is what topp.cpp uses; x_range_pairs, Fourier-Motzkin elimination over every pair, is
// its reference in the tests (topp_test.cpp).

#include <algorithm>
#include <cmath>

namespace tripod::detail {

// a u + b x <= c
struct Row {
  double a, b, c;
};

// the most rows of one segment: 8 force and 4 speed limits at each end, and the backward pass's 4
constexpr int kSegRows = 2 * (8 + 4) + 4;

// the interval of x >= 0 for which some u satisfies every row a u + b x <= c (a two-variable linear
// programme). u is eliminated (Fourier-Motzkin): a row with a > 0 bounds u from above, one with a < 0
// from below, and each such pair holds for some u exactly when (a_i b_j - a_j b_i) x <= a_i c_j - a_j c_i;
// rows with a = 0 bound x directly. Exact, and O(n^2) in the rows.
inline bool x_range_pairs(const Row* rows, int n, double& xlo, double& xhi) {
  const double tol = 1e-9;
  double lo = -1e300, hi = 1e300;
  auto limit = [&](double K, double R, double scale) {  // K x <= R
    if (std::abs(K) <= 1e-15 * scale) {
      if (R < -tol * (1 + scale)) lo = 1, hi = 0;       // no x at all
    } else if (K > 0) {
      hi = std::min(hi, R / K);
    } else {
      lo = std::max(lo, R / K);
    }
  };
  // rows bounding u from above (a > 0) and from below (a < 0), with their magnitudes for the scale
  struct Side {
    double a, b, c, ma, mb, mc;
  };
  Side up[kSegRows], down[kSegRows];  // n <= kSegRows
  int nu = 0, nd = 0;
  for (int i = 0; i < n; ++i) {
    const Row& p = rows[i];
    if (std::abs(p.a) < 1e-15) {
      limit(p.b, p.c, std::abs(p.b) + std::abs(p.c));
      continue;
    }
    const Side sd{p.a, p.b, p.c, std::abs(p.a), std::abs(p.b), std::abs(p.c)};
    if (p.a > 0) up[nu++] = sd;
    else down[nd++] = sd;  // a <= -1e-15
  }
  for (int i = 0; i < nu; ++i) {
    const Side& p = up[i];
    for (int j = 0; j < nd; ++j) {
      const Side& q = down[j];
      const double K = p.a * q.b - q.a * p.b, R = p.a * q.c - q.a * p.c;
      limit(K, R, p.ma * q.mb + q.ma * p.mb + p.ma * q.mc + q.ma * p.mc);  // |p.a q.b| + ..., exactly
    }
  }
  if (!(hi < 1e299)) return false;  // unbounded: the rows always hold x <= x_max, so never here
  xlo = std::max(0.0, lo), xhi = hi;
  if (xlo > xhi) {
    if (xlo > xhi + tol * (1 + std::abs(xhi))) return false;
    xhi = xlo;  // a single point, up to rounding
  }
  return true;
}

// The same interval by the envelopes: u's bounds U_i(x) = (c_i - b_i x) / a_i (rows with a > 0) and
// L_j(x) (a < 0) are lines in x, and some u exists where g(x) = min U - max L >= 0, a concave function.
// From each end of x's own bounds (the rows with a = 0), a Newton step on the pair that is active there
// (the least U, the greatest L) goes to that pair's own bound on x, which is never past the interval's
// end (the pair's line lies above g); it stops where the active pair holds, and then every pair does.
// Each step is exact in the pair, as Fourier-Motzkin's, so both give the same interval to rounding,
// in O(n) a step, and a few steps, instead of O(n^2).
inline bool x_range(const Row* rows, int n, double& xlo, double& xhi) {
  const double tol = 1e-9;
  double lo = 0, hi = 1e300;  // x >= 0 always
  int up[kSegRows], down[kSegRows];  // n <= kSegRows
  int nu = 0, nd = 0;
  for (int i = 0; i < n; ++i) {
    const Row& p = rows[i];
    if (!std::isfinite(p.a) || !std::isfinite(p.b) || !std::isfinite(p.c)) return false;  // holds nothing
    if (std::abs(p.a) < 1e-15) {  // K x <= R, as x_range_pairs takes it
      const double K = p.b, R = p.c, scale = std::abs(p.b) + std::abs(p.c);
      if (std::abs(K) <= 1e-15 * scale) {
        if (R < -tol * (1 + scale)) return false;
      } else if (K > 0) {
        hi = std::min(hi, R / K);
      } else {
        lo = std::max(lo, R / K);
      }
      continue;
    }
    if (p.a > 0) up[nu++] = i;
    else down[nd++] = i;
  }
  if (!(hi < 1e299)) return false;
  // the pair active at x: the least upper bound on u and the greatest lower one; its constraint K x <= R
  auto active = [&](double x, double& K, double& R, double& scale) {
    int bi = up[0], bj = down[0];
    double bu = 1e300, bl = -1e300;
    for (int k = 0; k < nu; ++k) {
      const Row& p = rows[up[k]];
      const double v = (p.c - p.b * x) / p.a;
      if (v < bu) bu = v, bi = up[k];
    }
    for (int k = 0; k < nd; ++k) {
      const Row& q = rows[down[k]];
      const double v = (q.c - q.b * x) / q.a;
      if (v > bl) bl = v, bj = down[k];
    }
    const Row &p = rows[bi], &q = rows[bj];
    K = p.a * q.b - q.a * p.b, R = p.a * q.c - q.a * p.c;
    scale = std::abs(p.a * q.b) + std::abs(q.a * p.b) + std::abs(p.a * q.c) + std::abs(q.a * p.c);
  };
  // from one end inwards (dir +1: from above, -1: from below), to the active pair's bound on x until
  // that pair holds; false where no x is left
  auto walk = [&](double& x, double dir) {
    for (int k = 0; k <= nu * nd; ++k) {
      double K, R, scale;
      active(x, K, R, scale);
      if (std::abs(K) <= 1e-15 * scale) return !(R < -tol * (1 + scale));  // (R < ...: no x at all)
      if (K * x <= R) return true;
      if (dir * K < 0) return false;  // it needs x beyond the other side, which is ruled out already
      x = R / K;
    }
    return true;
  };
  if (nu > 0 && nd > 0 && !(walk(hi, 1) && walk(lo, -1))) return false;
  xlo = lo, xhi = hi;
  if (std::isnan(xlo) || std::isnan(xhi)) return false;
  if (xlo > xhi) {
    if (xlo > xhi + tol * (1 + std::abs(xhi))) return false;
    xhi = xlo;  // a single point, up to rounding
  }
  return true;
}

}  // namespace tripod::detail
