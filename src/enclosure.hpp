#pragma once
// Internal to the core: closed intervals of reals with outward rounding, for the certified checks
// (certify.cpp). Every operation returns an interval that contains the exact result of the operation on
// any reals in its operands.
//
// Rounding. IEEE 754 round-to-nearest makes +, -, *, / and sqrt exact to half an ulp. Each bound is
// moved outward by |x| 2^-51 + 2^-1022 (four half-ulps of a normal number, and far more than the
// rounding of a subnormal), so the rounded bound lies beyond the exact one. sin and cos come from the
// C library, whose error glibc documents as at most 1 ulp (its libm-test-ulps); their bounds move out by
// |x| 2^-49 + 2^-1022 (eight ulps). The file is compiled without contraction (-ffp-contract=off) and
// never under -ffast-math, so the compiler keeps each rounding where it is written.
//
// Tiny numbers. Widening an exact zero gives +-2^-1022, and products of such bounds fall below the
// normal range, where x86 processors take a slow path for every operation. Callers run the arithmetic
// under FlushTiny (on x86: the SSE unit's flush-to-zero and denormals-are-zero, and round-to-nearest,
// restored after): a result below 2^-1022 in size then becomes 0, an error under 2^-1022 that the
// absolute widening covers.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace tripod::detail {

#if defined(__SSE2__)
class FlushTiny {
 public:
  FlushTiny() : saved_(_mm_getcsr()) { _mm_setcsr((saved_ & ~0x6000u) | 0x8040u); }  // RC nearest, FTZ, DAZ
  ~FlushTiny() { _mm_setcsr(saved_); }
  FlushTiny(const FlushTiny&) = delete;
  FlushTiny& operator=(const FlushTiny&) = delete;

 private:
  unsigned saved_;
};
#else
struct FlushTiny {};  // elsewhere: the same bounds, by the slower path
#endif

struct Enc {
  double lo = 0, hi = 0;

  static constexpr double kRel = 0x1p-51, kAbs = 0x1p-1022;  // kAbs: the least normal number (no slow subnormal arithmetic)
  static double down(double x) { return x - (std::abs(x) * kRel + kAbs); }
  static double up(double x) { return x + (std::abs(x) * kRel + kAbs); }

  Enc() = default;
  // the exact double x (no rounding: the value is what it is)
  explicit Enc(double x) : lo(x), hi(x) {}
  Enc(double a, double b) : lo(a), hi(b) {}
  static Enc entire() { return {-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()}; }

  double width() const { return hi - lo; }
  // a bound that is NaN: nothing is known. Every operation on such an interval gives one (min and max
  // would otherwise drop the NaN and return a bound that holds nothing)
  bool unknown() const { return !(lo <= hi); }
  static Enc nan() { return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()}; }
};

inline Enc operator+(const Enc& a, const Enc& b) { return {Enc::down(a.lo + b.lo), Enc::up(a.hi + b.hi)}; }
inline Enc operator-(const Enc& a, const Enc& b) { return {Enc::down(a.lo - b.hi), Enc::up(a.hi - b.lo)}; }
inline Enc operator-(const Enc& a) { return {-a.hi, -a.lo}; }
inline Enc operator+(const Enc& a, double b) { return {Enc::down(a.lo + b), Enc::up(a.hi + b)}; }
inline Enc operator+(double b, const Enc& a) { return a + b; }
inline Enc operator-(const Enc& a, double b) { return {Enc::down(a.lo - b), Enc::up(a.hi - b)}; }
inline Enc operator-(double b, const Enc& a) { return {Enc::down(b - a.hi), Enc::up(b - a.lo)}; }

inline Enc operator*(const Enc& a, double k) {
  if (a.unknown() || std::isnan(k)) return Enc::nan();
  const double p = a.lo * k, q = a.hi * k;
  return {Enc::down(std::min(p, q)), Enc::up(std::max(p, q))};
}
inline Enc operator*(double k, const Enc& a) { return a * k; }
inline Enc operator*(const Enc& a, const Enc& b) {
  if (a.unknown() || b.unknown()) return Enc::nan();
  const double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
  const double lo = std::min(std::min(p1, p2), std::min(p3, p4)), hi = std::max(std::max(p1, p2), std::max(p3, p4));
  return {Enc::down(lo), Enc::up(hi)};
}
// an interval that holds 0 divides into everything
inline Enc operator/(const Enc& a, const Enc& b) {
  if (a.unknown() || b.unknown()) return Enc::nan();
  if (!(b.lo > 0 || b.hi < 0)) return Enc::entire();
  const double p1 = a.lo / b.lo, p2 = a.lo / b.hi, p3 = a.hi / b.lo, p4 = a.hi / b.hi;
  const double lo = std::min(std::min(p1, p2), std::min(p3, p4)), hi = std::max(std::max(p1, p2), std::max(p3, p4));
  return {Enc::down(lo), Enc::up(hi)};
}
inline Enc operator/(const Enc& a, double k) { return a / Enc(k); }

inline Enc sqr(const Enc& a) {
  if (a.unknown()) return Enc::nan();
  const double l = a.lo * a.lo, h = a.hi * a.hi;
  if (a.lo >= 0) return {Enc::down(l), Enc::up(h)};
  if (a.hi <= 0) return {Enc::down(h), Enc::up(l)};
  return {0.0, Enc::up(std::max(l, h))};
}
// the square root of the interval's non-negative part; a negative lower bound is the caller's to test
// (a NaN bound stays NaN)
inline Enc sqrt(const Enc& a) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double lo = a.lo > 0 ? std::max(0.0, Enc::down(std::sqrt(a.lo))) : a.lo <= 0 ? 0.0 : nan;
  const double hi = a.hi > 0 ? Enc::up(std::sqrt(a.hi)) : a.hi <= 0 ? 0.0 : nan;
  return {lo, hi};
}
inline Enc abs(const Enc& a) {
  if (a.unknown()) return Enc::nan();
  if (a.lo >= 0) return a;
  if (a.hi <= 0) return -a;
  return {0.0, std::max(-a.lo, a.hi)};
}
inline Enc clamp(const Enc& a, double lo, double hi) { return {std::clamp(a.lo, lo, hi), std::clamp(a.hi, lo, hi)}; }

// pi, from the doubles on either side of it
inline Enc pi_enc() { return {std::numbers::pi, std::nextafter(std::numbers::pi, 4.0)}; }

namespace enc_detail {
constexpr double kTrigRel = 0x1p-49;
inline double trig_down(double x) { return std::max(-1.0, x - (std::abs(x) * kTrigRel + Enc::kAbs)); }
inline double trig_up(double x) { return std::min(1.0, x + (std::abs(x) * kTrigRel + Enc::kAbs)); }
// whether [a, b] may hold a point c + 2 k pi (k an integer); errs towards yes by a margin far above
// the rounding of the quotients
inline bool may_hold(double a, double b, double c) {
  constexpr double two_pi = 2 * std::numbers::pi;
  const double ka = (a - c) / two_pi, kb = (b - c) / two_pi;
  const double slack = 1e-9 * (1 + std::max(std::abs(ka), std::abs(kb)));
  return std::floor(kb + slack) >= std::ceil(ka - slack);
}
}  // namespace enc_detail

// sin over an interval: its values at the ends, and 1 or -1 where the interval may hold a crest
inline Enc sin(const Enc& a) {
  using namespace enc_detail;
  if (!(a.width() < 6)) return {-1.0, 1.0};  // (also a NaN bound)
  const double sa = std::sin(a.lo), sb = std::sin(a.hi);
  double lo = trig_down(std::min(sa, sb)), hi = trig_up(std::max(sa, sb));
  if (may_hold(a.lo, a.hi, std::numbers::pi / 2)) hi = 1;
  if (may_hold(a.lo, a.hi, -std::numbers::pi / 2)) lo = -1;
  return {lo, hi};
}
inline Enc cos(const Enc& a) {
  using namespace enc_detail;
  if (!(a.width() < 6)) return {-1.0, 1.0};
  const double ca = std::cos(a.lo), cb = std::cos(a.hi);
  double lo = trig_down(std::min(ca, cb)), hi = trig_up(std::max(ca, cb));
  if (may_hold(a.lo, a.hi, 0.0)) hi = 1;
  if (may_hold(a.lo, a.hi, std::numbers::pi)) lo = -1;
  return {lo, hi};
}

}  // namespace tripod::detail
