#pragma once
// Internal to the core: eight enclosures (enclosure.hpp) side by side, one per lane, for the certified
// check's first look at eight sub-intervals at once (certify.cpp). Each operation is the scalar one of
// enclosure.hpp lane by lane, written with the same roundings, the same comparisons and the same order
// of operands (std::min(a, b) is b < a ? b : a, and so here), so a lane holds exactly the bounds the
// scalar Enc would: bit for bit, NaN for NaN. Only sin and cos, which the C library computes, go lane by
// lane through the scalar functions.
//
// The lanes are GCC vector extensions: the compiler turns each operation into one AVX-512 instruction
// where the caller is compiled for it (certify.cpp's look is cloned for x86-64-v4 and for the baseline),
// and into four SSE2 ones elsewhere. Callers keep the scalar code's conditions: FlushTiny's rounding
// mode, and no contraction (-ffp-contract=off).

#include <cstdint>
#include <limits>

#include "enclosure.hpp"

// (a 64-byte vector's ABI differs with and without AVX-512; these functions are all inlined into one
// caller compiled one way, and none is exported)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"

namespace tripod::detail {

constexpr int kLanes = 8;
typedef double Lane __attribute__((vector_size(8 * kLanes)));
typedef std::int64_t LaneBits __attribute__((vector_size(8 * kLanes)));

inline Lane lanes(double x) { return Lane{} + x; }
inline Lane lane_abs(const Lane& x) { return (Lane)((LaneBits)x & INT64_C(0x7fffffffffffffff)); }
inline Lane lane_min(const Lane& a, const Lane& b) { return b < a ? b : a; }  // std::min
inline Lane lane_max(const Lane& a, const Lane& b) { return a < b ? b : a; }  // std::max
inline Lane lane_clamp(const Lane& v, double lo, double hi) {                // std::clamp
  const Lane l = lanes(lo), h = lanes(hi);
  return v < l ? l : (h < v ? h : v);
}
inline Lane lane_down(const Lane& x) { return x - (lane_abs(x) * Enc::kRel + Enc::kAbs); }
inline Lane lane_up(const Lane& x) { return x + (lane_abs(x) * Enc::kRel + Enc::kAbs); }
inline Lane lane_nan() { return lanes(std::numeric_limits<double>::quiet_NaN()); }
struct EncL {
  Lane lo, hi;
  EncL() = default;
  EncL(const Lane& a, const Lane& b) : lo(a), hi(b) {}
  explicit EncL(double x) : lo(lanes(x)), hi(lanes(x)) {}
  explicit EncL(const Enc& e) : lo(lanes(e.lo)), hi(lanes(e.hi)) {}
  Enc lane(int i) const { return {lo[i], hi[i]}; }
  void set(int i, const Enc& e) { lo[i] = e.lo, hi[i] = e.hi; }
};

// x where a is known (Enc::unknown() is !(lo <= hi)), NaN elsewhere: x - 0 is x, -0 included, and
// x - NaN is NaN. (GCC 12 splits a comparison whose mask is used twice into one per lane; a comparison
// that selects between two constants once stays one vector instruction.)
inline Lane unknown_nan(const EncL& a) { return a.lo <= a.hi ? lanes(0.0) : lane_nan(); }
inline Lane if_known(const EncL& a, const Lane& x) { return x - unknown_nan(a); }
// (both known: 0 + 0 = 0, and x - 0 is x; else NaN, as the scalar's Enc::nan())
inline Lane unknown_nan(const EncL& a, const EncL& b) { return unknown_nan(a) + unknown_nan(b); }

inline EncL operator+(const EncL& a, const EncL& b) { return {lane_down(a.lo + b.lo), lane_up(a.hi + b.hi)}; }
inline EncL operator-(const EncL& a, const EncL& b) { return {lane_down(a.lo - b.hi), lane_up(a.hi - b.lo)}; }
inline EncL operator-(const EncL& a) { return {-a.hi, -a.lo}; }
inline EncL operator+(const EncL& a, double b) { return {lane_down(a.lo + b), lane_up(a.hi + b)}; }
inline EncL operator+(double b, const EncL& a) { return a + b; }
inline EncL operator-(const EncL& a, double b) { return {lane_down(a.lo - b), lane_up(a.hi - b)}; }
inline EncL operator-(double b, const EncL& a) { return {lane_down(b - a.hi), lane_up(b - a.lo)}; }
inline EncL operator+(const EncL& a, const Enc& b) { return a + EncL(b); }
inline EncL operator+(const Enc& b, const EncL& a) { return EncL(b) + a; }
inline EncL operator-(const EncL& a, const Enc& b) { return a - EncL(b); }
inline EncL operator-(const Enc& b, const EncL& a) { return EncL(b) - a; }

// (k NaN: p and q are NaN, and so both bounds, as the scalar's Enc::nan())
inline EncL operator*(const EncL& a, double k) {
  const Lane p = a.lo * k, q = a.hi * k;
  return {if_known(a, lane_down(lane_min(p, q))), if_known(a, lane_up(lane_max(p, q)))};
}
inline EncL operator*(double k, const EncL& a) { return a * k; }
// by a factor per lane, none NaN: in each lane the scalar a * k
inline EncL operator*(const EncL& a, const Lane& k) {
  const Lane p = a.lo * k, q = a.hi * k;
  return {if_known(a, lane_down(lane_min(p, q))), if_known(a, lane_up(lane_max(p, q)))};
}
inline EncL operator*(const EncL& a, const EncL& b) {
  const Lane p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
  const Lane lo = lane_min(lane_min(p1, p2), lane_min(p3, p4)), hi = lane_max(lane_max(p1, p2), lane_max(p3, p4));
  const Lane u = unknown_nan(a, b);
  return {lane_down(lo) - u, lane_up(hi) - u};
}
inline EncL operator*(const EncL& a, const Enc& b) { return a * EncL(b); }
inline EncL operator*(const Enc& b, const EncL& a) { return EncL(b) * a; }
// (a divisor that holds 0 divides into everything: b.lo > 0 or b.hi < 0 is max(b.lo, -b.hi) > 0, a NaN
// bound aside, which makes the result NaN anyway)
inline EncL operator/(const EncL& a, const EncL& b) {
  const Lane p1 = a.lo / b.lo, p2 = a.lo / b.hi, p3 = a.hi / b.lo, p4 = a.hi / b.hi;
  const Lane lo = lane_min(lane_min(p1, p2), lane_min(p3, p4)), hi = lane_max(lane_max(p1, p2), lane_max(p3, p4));
  const Lane inf = lanes(std::numeric_limits<double>::infinity());
  const Lane side = lane_max(b.lo, -b.hi);
  const Lane u = unknown_nan(a, b);
  return {(side > 0.0 ? lane_down(lo) : -inf) - u, (side > 0.0 ? lane_up(hi) : inf) - u};
}
inline EncL inv(const EncL& a) { return EncL(1.0) / a; }

inline EncL sqr(const EncL& a) {
  const Lane l = a.lo * a.lo, h = a.hi * a.hi;
  const Lane lo = a.lo >= 0.0 ? lane_down(l) : a.hi <= 0.0 ? lane_down(h) : lanes(0.0);
  const Lane hi = a.lo >= 0.0 ? lane_up(h) : a.hi <= 0.0 ? lane_up(l) : lane_up(lane_max(l, h));
  return {if_known(a, lo), if_known(a, hi)};
}
inline Lane lane_sqrt(const Lane& x) {
  Lane r;
  for (int i = 0; i < kLanes; ++i) r[i] = __builtin_sqrt(x[i]);
  return r;
}
inline EncL sqrt(const EncL& a) {
  const Lane nan = lane_nan();
  const Lane lo = a.lo > 0.0 ? lane_max(lanes(0.0), lane_down(lane_sqrt(a.lo))) : a.lo <= 0.0 ? lanes(0.0) : nan;
  const Lane hi = a.hi > 0.0 ? lane_up(lane_sqrt(a.hi)) : a.hi <= 0.0 ? lanes(0.0) : nan;
  return {lo, hi};
}
// (the scalar's three cases, a.lo >= 0, a.hi <= 0 and the rest, as std::max's alone: where a is known,
// max(max(lo, -hi), 0) and max(hi, -lo) are its bounds bit for bit, either zero included; selections
// on the two shared comparisons would be split into one per lane)
inline EncL abs(const EncL& a) {
  const Lane lo = lane_max(lane_max(a.lo, -a.hi), lanes(0.0)), hi = lane_max(a.hi, -a.lo);
  return {if_known(a, lo), if_known(a, hi)};
}
inline EncL clamp(const EncL& a, double lo, double hi) { return {lane_clamp(a.lo, lo, hi), lane_clamp(a.hi, lo, hi)}; }
// (the C library's, lane by lane; out of line, as they are long and seldom called)
[[gnu::noinline]] inline EncL sin(const EncL& a) {
  EncL r;
  for (int i = 0; i < kLanes; ++i) r.set(i, sin(a.lane(i)));
  return r;
}
[[gnu::noinline]] inline EncL cos(const EncL& a) {
  EncL r;
  for (int i = 0; i < kLanes; ++i) r.set(i, cos(a.lane(i)));
  return r;
}

}  // namespace tripod::detail

#pragma GCC diagnostic pop
