#pragma once
//! The time-optimal timing of a link-space straight line l(s) = l0 + s (lk - l0), s in [0, 1]
//! (law `fastest`): every rod monotonic, within its load-dependent speed and its force limit.
//!
//! Method: time-optimal path parameterisation by reachability analysis (TOPP-RA): on a grid of s,
//! with x = sdot^2 and u = sddot, the link forces are affine in (u, x) (dynamics.hpp: no velocity
//! terms, so F = a u + b x + c); a backward pass finds the controllable sets of x, a forward pass
//! takes the greatest acceleration that stays controllable. The speed limit depends on the force; with
//! sqrt(x) replaced by its tangent at the last pass's x it becomes a linear, conservative constraint,
//! imposed with the force limits at both ends of every segment; passes repeat until the duration
//! settles, and every pass's timing keeps the limits.

#include "tripod/motion.hpp"

namespace tripod {

struct ToppResult {
  TabulatedTiming timing;       //!< s(t), piecewise constant sddot
  double T = 0;                 //!< the duration [s]
  double T_lower_path = 0;      //!< a lower bound for this path: the speed limits alone [s]
  double T_lower_any = 0;       //!< a lower bound for any monotonic move: max |dl_i| / unloaded speed [s]
  int grid = 0;                 //!< grid intervals
  int passes = 0;               //!< passes until the duration settled
};

//! Fails (invalid_argument) when l0 == lk, or not_reachable when the forces cannot be held at rest.
//! `margin` scales the speed and force limits (below 1 keeps the result inside them between samples).
Outcome<ToppResult> fastest_timing(const Robot& r, const Lengths& l0, const Lengths& lk, double payload,
                                   int grid = 800, double margin = 0.995);

}  // namespace tripod
