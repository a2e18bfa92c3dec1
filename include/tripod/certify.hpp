#pragma once
//! The certified check of a whole move: every limit at every instant of [0, T], not only at samples.
//!
//! Method: interval arithmetic with outward rounding (src/enclosure.hpp) over sub-intervals of the
//! normalised time tau = t / T. On each sub-interval it bounds the path's geometry (the path does not
//! depend on T): the link lengths, their rates per unit path parameter, the hinge cosines, the
//! assembly distance, the distance to singularity, and the coefficients of the link forces, which are
//! affine in the path's acceleration and its rate squared (F = a s'' + b s'^2 + c, eq. 3). With the
//! timing's bounds on that sub-interval this bounds every rod rate, force and load-dependent speed
//! limit. A sub-interval whose bounds keep every limit is certified; one whose bounds break a limit
//! everywhere, or whose midpoint breaks one for certain, gives a witness; any other is split in two.
//! Splitting stops at a width of `min_width` (in tau) or after `max_intervals` sub-intervals: what is
//! left then is undecided, and counts as infeasible.
//!
//! Tolerance: a limit counts as kept where its bound lies within `tolerance` of it (in the limit's unit:
//! m for lengths and the assembly, m/s for speeds, the cosine for hinges; force_max times it for
//! forces). Without one no move that touches a limit could be certified: the planned ends often lie on
//! one (positioning's optimum, a rod at its stroke's end), where rounding cannot tell inside from out.
//! A limit is broken (infeasible) only where it is broken for certain, by any amount.

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "tripod/analysis.hpp"

namespace tripod {

struct CertifyOptions {
  int initial = 8;              //!< equal sub-intervals to start from
  double min_width = 1e-9;      //!< the narrowest sub-interval split further, in tau
  int max_intervals = 200000;   //!< sub-intervals evaluated before the answer is undecided
  double tolerance = 1e-12;     //!< how far past a limit its bound may reach and count as kept
  //! a first look at each sub-interval in plain interval arithmetic, before its Taylor models: the
  //! same verdicts (a model's range lies within that extension), found faster where the limits are far
  bool natural_first = true;
  //! that look at the first sub-intervals (the roots) eight at once, in SIMD lanes: the same answers as
  //! one at a time, bit for bit (src/enclosure_lanes.hpp)
  bool lanes = true;
  //! with lanes and the eight default roots: the look goes on into the roots it leaves open, halving
  //! them at most this many times (their halves, then the halves of the halves it leaves open, eight
  //! at once). Where it keeps every piece, that is the certificate; otherwise the search begins from the
  //! roots as without it. It may split where the models would not need to (more sub-intervals, the
  //! same verdict), and never keeps a piece the models would not (0: the roots only)
  int deeper = 3;
};

struct Certificate {
  enum class Verdict { feasible, infeasible, undecided };
  Verdict verdict = Verdict::undecided;
  //! infeasible: a limit broken for certain at instant t [s], by at least `amount` ([m], [rad], [m/s]
  //! or [N]: a lower bound, with rounding); undecided: the sub-interval [t, t_end] left open
  Violation::Kind kind = Violation::Kind::pose;
  int link = 0;
  HingeId hinge = HingeId::A;
  double t = 0, t_end = 0;
  double amount = 0;
  int intervals = 0;            //!< sub-intervals evaluated
  int natural = 0;              //!< of them, kept by the first look in interval arithmetic (natural_first)
  bool feasible() const { return verdict == Verdict::feasible; }
};
const char* verdict_name(Certificate::Verdict v);
//! One line: "certified feasible over 37 sub-intervals", "infeasible: rod 2 ... at t = 4.2 s", ...
std::string describe(const Certificate& c);

//! Bounds [lo, hi] over the times [t0, t1] of tr (clamped to [0, T]), as the check computes them: every
//! value the move takes there lies within them. (A NaN time gives bounds that are NaN.)
struct MoveBounds {
  using B = std::array<double, 2>;
  std::array<B, 4> l, ld, F;          //!< lengths [m], rod rates [m/s], link forces [N]
  std::array<B, kHingeCount> cosine;  //!< hinge cosines (limits.hpp)
  B u;                                //!< the assembly distance (> 0 on the robot's branch) [m]
  B det, tilt;                        //!< the distances to singularity (kinematics.hpp)
};
MoveBounds bounds(const Robot& r, const Trajectory& tr, double payload, double t0, double t1);

//! Certifies trajectory tr (every law) with payload [kg]. Error invalid_argument for a duration that is
//! not positive and finite or a payload that is not a finite mass >= 0.
Outcome<Certificate> certify(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt = {});

//! One law's path (link_sine, line_cubic, line_soft: the path of a trajectory, whose T does not matter)
//! certified at one duration after another: what does not depend on T (the geometry of up to
//! kKeptGeometry sub-intervals) is computed once and kept. at(T) answers as certify() does for the
//! trajectory of duration T; for a fastest-law or blend trajectory (whose path is not kept), a payload
//! certify() refuses, or a T not positive and finite, an invalid_argument error.
class CertifiedPath {
 public:
  static constexpr size_t kKeptGeometry = 4096;  //!< at most about 6.5 MB
  CertifiedPath(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt = {});
  ~CertifiedPath();
  CertifiedPath(const CertifiedPath&) = delete;
  CertifiedPath& operator=(const CertifiedPath&) = delete;
  Outcome<Certificate> at(double T);

  //! The least duration at which sampled instants keep the rod speeds and forces: at an instant the
  //! least T has a closed form (F = P/T^2 + c, dl/dt = Q/T, the load-dependent speed a quadratic in 1/T),
  //! and its largest over tau is found on a grid of `grid` instants, then refined by golden section
  //! around the grid's best to 1e-7 in tau. An estimate from below of the least feasible T (instants
  //! only), for the search to start from; NaN where none is found (and for a grid outside 2..65536).
  struct Estimate {
    double T = std::numeric_limits<double>::quiet_NaN();
    double tau = std::numeric_limits<double>::quiet_NaN();  //!< the instant that needs it, t / T
  };
  Estimate estimate(int grid = 32);
  //! Whether the instant tau of the move of duration T breaks a limit for certain (with rounding): a
  //! witness that the move at T is infeasible.
  bool broken(double T, double tau);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool ok_ = false;
};

namespace detail {
//! For the tests: which of the first sub-intervals (the roots, up to 64) the first look keeps (bit k for
//! root k), in SIMD lanes (in_lanes) or one at a time. The two must agree bit for bit.
std::uint64_t first_look_at_roots(const Robot& r, const Trajectory& tr, double payload, const CertifyOptions& opt, bool in_lanes);
//! For the tests: the enclosures of the law's s' and s'' (in tau) over [a, b] within [0, 1] that the
//! first look takes: {s' lo, s' hi, s'' lo, s'' hi}.
std::array<double, 4> timing_rates(Law law, double a, double b);
}  // namespace detail

}  // namespace tripod
