#pragma once
//! Planning one move: positioning (eq. 4), a law, the checks over the whole duration, and the least
//! feasible duration.

#include <optional>
#include <string>
#include <vector>

#include "tripod/analysis.hpp"
#include "tripod/certify.hpp"
#include "tripod/positioning.hpp"
#include "tripod/topp.hpp"

namespace tripod {

//! How the line laws end the tilt: eq. 17 with its factor mu (phi(T) = 12 phi0 / (12 + mu)), or on
//! the optimal tilt of eq. 4 (the mu that does so is reported).
enum class PhiLaw { eq17, positioning };

//! The longest and the shortest duration a plan may have [s] (below a millisecond the rates' 1/T^2
//! leave any machine's range long before they leave the numbers').
constexpr double kMaxDuration = 1e4;
constexpr double kMinDuration = 1e-3;

struct PlanOptions {
  Law law = Law::link_sine;
  PhiLaw phi_law = PhiLaw::positioning;
  double mu = 0;                    //!< eq. 17's factor (phi_law eq17)
  std::optional<double> T;          //!< duration [s]; nullopt: the least feasible one (auto)
  double payload = 0;               //!< carried mass [kg]
  double dt = 0.01;                 //!< sampling step of the figures (analysis) [s]; the checks are certified
  //! Beyond eq. 4: choose the end tilt among those where the links hold the payload at rest within
  //! their force limit (PositioningOptions::hold_payload).
  bool hold_forces = false;
  double hold_fraction = 1.0;       //!< ... within this fraction of force_max
  bool find_least_T = true;         //!< also search the least feasible duration (always when T is auto)
  //! false: no figures (analysis holds only the verdict and the certificate's witness, samples = 0):
  //! the planning alone, positioning, the law and the certified check
  bool figures = true;
  //! Go to exactly these lengths (a taught point): the end configuration is theirs, positioning is
  //! skipped and the target is their gripper point; unreachable when a limit is past there.
  std::optional<Lengths> end_lengths;
};

struct Plan {
  //! How the plan came out: one verdict, with its reasons. It agrees with the certificate (feasible only
  //! where the certificate is) and with analysis.feasible (true exactly when the verdict is feasible).
  enum class Verdict {
    //! certified feasible at T over the whole move (every instant, every limit)
    feasible,
    //! a duration T (given, or the least found) at which a limit is broken, or which the certificate
    //! could not decide (counted infeasible): analysis.violations say which limit, and where
    infeasible,
    //! no duration is certified: the path leaves the service area, even a slow move breaks a limit (the
    //! static forces), the fastest law finds no timing, or a blend none up to kMaxBlend. T is then that
    //! of a slow move along the same path (or the longest blend tried), analysed to show why
    no_duration,
  };
  Law law = Law::link_sine;
  Positioning positioning;          //!< the end configuration (for the nearest point if unreachable)
  //! whether the target itself was reached (false: planned to the nearest point, positioning.nearest);
  //! a fact about the target, not the verdict: the move to the nearest point has its own verdict
  bool target_reachable = true;
  Pose q0, qk;                      //!< start and end poses
  Lengths l0{}, lk{};
  double mu = 0;                    //!< eq. 17's factor in effect (line laws)
  bool mu_defined = true;           //!< false when phi(T) = 0 (no mu gives it)
  double T = 0;                     //!< the duration [s]; with no_duration, that of the move analysed
  Verdict verdict = Verdict::feasible;
  //! One line each. feasible: the certificate's line, then how T was found ("T given", or the least
  //! certified with the search's note). infeasible: one line per violation (analysis.violations,
  //! described), the certificate's line when it left the move undecided, and with a T given what the
  //! search found, if it ran ("T given; the least feasible is ...", or why there is none). no_duration: why there is
  //! none (least_T_note), then the violations of the move analysed. After plan()'s hold_forces retry
  //! (a tilt with room to spare, when the one asked for left no duration), a last line on the tilt taken.
  std::vector<std::string> reasons;
  bool T_auto = false;              //!< T was chosen by the planner (no T given): an input, not a verdict
  std::optional<double> least_T;    //!< the least feasible duration, if any [s]
  //! The note of the duration's search only: how the least T was shown ("certified (every instant) at
  //! T; ..."), "not searched", or why there is none ("no duration: ..."), with the hold_forces retry's
  //! end tilt appended. The verdict's reasons quote it; it stays for the JSON's least_T_note.
  std::string least_T_note;
  Trajectory trajectory;
  //! the figures on samples every dt; analysis.feasible is verdict == Verdict::feasible (a violation
  //! the samples miss is added to analysis.violations from the certificate's witness)
  Analysis analysis;
  Certificate certificate;          //!< the whole move, every instant (certify.hpp)
  std::optional<LineAngles> angles; //!< line laws
  std::optional<ToppResult> topp;   //!< fastest
};

//! "feasible", "infeasible", "no_duration" (the JSON's "verdict")
const char* verdict_name(Plan::Verdict v);

//! Eq. 17's end tilt phi(T) = 12 phi0 / (12 + mu) from the start's tilt phi0, where mu enters: it must be
//! a tilt the base can take, within r.phi_range (or between it and phi0, for a start outside it). Errors:
//! invalid_argument for a mu that is not finite, is <= -12, or ends the tilt outside that range (the
//! message gives the range of mu that does not, from this phi0).
Outcome<double> eq17_end_tilt(const Robot& r, double phi0, double mu);

//! Plans a move from lengths l0 to target p_OM. Errors: invalid_argument (non-finite input, l0 that
//! cannot be assembled, T not in [1e-3, 1e4] s, a line law's eq. 17 mu (eq17_end_tilt), dt not in [1e-4, 10] s, more than 1e6 samples, payload < 0),
//! and the failures of the fastest law.
Outcome<Plan> plan(const Robot& r, const Lengths& l0, const Vec3& p_OM, const PlanOptions& opt);

//! A re-target: a move already running is taken over at its state `from` (lengths, rates and
//! accelerations at the instant the new move begins) and brought to `end`'s end configuration at rest by
//! the blend law (Trajectory::blend), certified at every instant. `end` is a plan of the new target from
//! from.l (its positioning, reachability and end lengths are taken; its law and duration are not). With
//! opt.T, that duration; otherwise the least certified one found: the durations 1.1^k times a first
//! guess (the rods' travel at their unloaded speed, a quintic's peak 1.875 times its mean) tried in
//! turn up to kMaxBlend, then bisected to 0.2 % against the last one not certified. (A blend's path
//! changes with T, so feasibility need not be monotone in it: the least found is the least of that scan.)
//! Figures as opt asks. Verdict no_duration when none is certified (analysed at the longest tried).
constexpr double kMaxBlend = 30;
Outcome<Plan> plan_blend(const Robot& r, const MotionState& from, const Plan& end, const PlanOptions& opt);

//! The point of the segment from -> to farthest along it (by a 200-step scan refined by bisection)
//! that the machine reaches and holds at rest with `payload` (positioning with hold_payload);
//! nullopt when none is. Used to carry on with the nearest feasible case of a target that is not.
std::optional<Vec3> farthest_holdable(const Robot& r, const Lengths& l0, const Vec3& from, const Vec3& to, double payload,
                                      double fraction = 1.0);

//! The least T for which the law's trajectory between the same ends is certified feasible (certify.hpp),
//! to 1e-6 relative. First from the instants' own least T (CertifiedPath::estimate): certified a hair
//! above it, with the instant that needs it broken for certain 1e-6 below, so the least feasible T
//! itself lies within 1e-6. Where that does not close, a bracket by doubling and a bisection, every
//! trial certified (within 1e-6 of the least certified T); `from_estimate` = false takes that way
//! alone. The path does not depend on T, so limits of the service area make every T infeasible:
//! no T then. The answer also says how T was found, or why there is none, and gives the certificate at
//! T (from the same kept geometry).
struct LeastDuration {
  std::optional<double> T;   //!< the least certified duration [s]; empty: none is certified
  std::string note;          //!< how T was found, or why there is none (a Plan's least_T_note)
  Certificate certificate;   //!< at T (undecided without one)
};
LeastDuration least_feasible_T(const Robot& r, const Plan& p, double payload, bool from_estimate = true);

}  // namespace tripod
