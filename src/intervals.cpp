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
  // the intervals [i, j) that [lo, hi] touches merge with it into one
  int i = 0;
  while (i < n_ && iv_[i].hi < lo) ++i;
  int j = i;
  while (j < n_ && iv_[j].lo <= hi) ++j;
  if (i == j) {  // touches none: inserted before i
    if (n_ == kMax) return false;
    for (int k = n_; k > i; --k) iv_[k] = iv_[k - 1];
    iv_[i] = {lo, hi};
    ++n_;
    return true;
  }
  iv_[i] = {std::min(lo, iv_[i].lo), std::max(hi, iv_[j - 1].hi)};
  const int gone = j - i - 1;
  for (int k = i + 1; k + gone < n_; ++k) iv_[k] = iv_[k + gone];
  n_ -= gone;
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
