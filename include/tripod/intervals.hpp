#pragma once
//! Sets of closed intervals with fixed storage (no allocation): on the real line and on the circle of
//! angles [-pi, pi]. The service area is built from them.

#include <algorithm>
#include <array>
#include <numbers>

namespace tripod {

struct Interval {
  double lo, hi;  // no initialisers: a set leaves its unused storage unwritten (and never reads it)
  double length() const { return hi - lo; }
};

//! A sorted union of disjoint closed intervals, at most kMax of them.
class IntervalSet {
 public:
  static constexpr int kMax = 24;
  IntervalSet() = default;
  // copies only the intervals in use
  IntervalSet(const IntervalSet& o) : n_(o.n_) { std::copy(o.iv_.begin(), o.iv_.begin() + o.n_, iv_.begin()); }
  IntervalSet& operator=(const IntervalSet& o) {
    n_ = o.n_;
    std::copy(o.iv_.begin(), o.iv_.begin() + o.n_, iv_.begin());
    return *this;
  }
  static IntervalSet empty() { return {}; }
  static IntervalSet of(double lo, double hi);   //!< [lo, hi], empty when lo > hi
  //! The whole circle [-pi, pi].
  static IntervalSet circle();
  //! The arc of angles [lo, hi] (any reals, hi >= lo) mapped onto [-pi, pi]; the circle when
  //! hi - lo >= 2 pi.
  static IntervalSet arc(double lo, double hi);

  int size() const { return n_; }
  bool is_empty() const { return n_ == 0; }
  const Interval& operator[](int i) const { return iv_[i]; }
  const Interval* begin() const { return iv_.data(); }
  const Interval* end() const { return iv_.data() + n_; }

  double measure() const;
  bool contains(double v) const;
  //! Angle containment: v mapped onto [-pi, pi] first.
  bool contains_angle(double v) const;

  IntervalSet intersect(const IntervalSet& o) const;
  IntervalSet unite(const IntervalSet& o) const;
  //! For a set of angles: the Minkowski sum with [dlo, dhi], mapped back onto the circle.
  IntervalSet dilate_arcs(double dlo, double dhi) const;
  //! Adds [lo, hi] keeping the set sorted and disjoint. Returns false when storage is exhausted.
  bool add(double lo, double hi);

 private:
  std::array<Interval, kMax> iv_;  // [0, n_) in use, the rest never read
  int n_ = 0;
};

//! v mapped onto [-pi, pi).
double wrap_angle(double v);

}  // namespace tripod
