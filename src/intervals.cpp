#include "tripod/intervals.hpp"

#include <algorithm>
#include <cmath>

namespace tripod {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2 * std::numbers::pi;
}  // namespace

double wrap_angle(double v) {
  double w = std::fmod(v + kPi, kTwoPi);
  if (w < 0) w += kTwoPi;
  return w - kPi;
}

IntervalSet IntervalSet::of(double lo, double hi) {
  IntervalSet s;
  if (lo <= hi) s.add(lo, hi);
  return s;
}

IntervalSet IntervalSet::circle() { return of(-kPi, kPi); }

IntervalSet IntervalSet::arc(double lo, double hi) {
  if (hi - lo >= kTwoPi) return circle();
  IntervalSet s;
  if (hi < lo) return s;
  const double a = wrap_angle(lo);
  const double b = a + (hi - lo);
  if (b <= kPi) {
    s.add(a, b);
  } else {
    s.add(-kPi, b - kTwoPi);
    s.add(a, kPi);
  }
  return s;
}

double IntervalSet::measure() const {
  double m = 0;
  for (const auto& i : *this) m += i.length();
  return m;
}

bool IntervalSet::contains(double v) const {
  for (const auto& i : *this)
    if (v >= i.lo && v <= i.hi) return true;
  return false;
}

bool IntervalSet::contains_angle(double v) const { return contains(wrap_angle(v)); }

bool IntervalSet::add(double lo, double hi) {
  if (lo > hi) return true;
  // merge with every interval it touches
  std::array<Interval, kMax> out{};
  int m = 0;
  bool placed = false;
  for (const auto& i : *this) {
    if (i.hi < lo) {
      out[m++] = i;
    } else if (i.lo > hi) {
      if (!placed) {
        if (m == kMax) return false;
        out[m++] = {lo, hi};
        placed = true;
      }
      if (m == kMax) return false;
      out[m++] = i;
    } else {
      lo = std::min(lo, i.lo);
      hi = std::max(hi, i.hi);
    }
  }
  if (!placed) {
    if (m == kMax) return false;
    out[m++] = {lo, hi};
  }
  iv_ = out;
  n_ = m;
  return true;
}

IntervalSet IntervalSet::intersect(const IntervalSet& o) const {
  IntervalSet s;
  int i = 0, j = 0;
  while (i < n_ && j < o.n_) {
    const double lo = std::max(iv_[i].lo, o.iv_[j].lo);
    const double hi = std::min(iv_[i].hi, o.iv_[j].hi);
    if (lo <= hi && s.n_ < kMax) s.iv_[s.n_++] = {lo, hi};
    (iv_[i].hi < o.iv_[j].hi) ? ++i : ++j;
  }
  return s;
}

IntervalSet IntervalSet::unite(const IntervalSet& o) const {
  IntervalSet s = *this;
  for (const auto& i : o) s.add(i.lo, i.hi);
  return s;
}

IntervalSet IntervalSet::dilate_arcs(double dlo, double dhi) const {
  IntervalSet s;
  for (const auto& i : *this) {
    const IntervalSet a = arc(i.lo + dlo, i.hi + dhi);
    for (const auto& j : a) s.add(j.lo, j.hi);
  }
  return s;
}

}  // namespace tripod
