#pragma once
//! Identification of the lumped masses of eq. 3 from a move's telemetry (docs/model.md, "Masses from
//! telemetry").
//!
//! The masses (the paper's names, section 4 and 8):
//! - m: the mechanism's own share lumped at the gripper point M (50 kg in the paper, "identified");
//! - m_G: the payload carried at M; eq. 3 sees only the sum m + m_G at M, so the telemetry gives that
//!   sum, and m_G follows with m taken from the robot file;
//! - m_A: the tilting (rotary) base's share lumped at its hinge A, where link 1 is fixed (60 kg).
//!
//! Eq. 3's link forces are linear in the two masses at M and A: F = (m + m_G) f_M(q, qdd) +
//! m_A f_A(q, qdd), f_A zero on links 1-3. The actuators' speed falls with the load against the motion,
//! v = u (v0 - k_F clamp(sgn(u) F, 0, F_max)), k_F = (v0 - v_F) / F_max (docs/drives.md), so with the
//! commanded duty u known, each rod's deficit of length against v0 u is linear in the masses where the
//! load opposes the motion, and nothing where it helps. Least squares on those deficits, weighted by
//! the noise's own structure, gives the masses and their covariance.

#include <optional>
#include <string>
#include <vector>

#include "tripod/kinematics.hpp"
#include "tripod/motion.hpp"

namespace tripod {

//! One telemetry sample as the estimator takes it (a DCU sample, docs/protocol.md).
struct DriveSample {
  double t = 0;                     //!< the sample's time [s] (its tick)
  Lengths l{};                      //!< measured lengths: the mean of the sample interval's readings [m]
  Vec4 duty = Vec4::Zero();         //!< the duties commanded at the sample's tick, signed (> 0 extends)
  //! the program's lengths at the sample's tick [m], where the telemetry has them (zero: not known):
  //! the rods' rates and accelerations are taken from them (they carry no reading's noise)
  Lengths reference{};
};

//! The link forces per unit mass at a pose with accelerations qdd: F = (m + m_G) per_M + m_A per_A.
struct ForceRegressor {
  Vec4 per_M = Vec4::Zero();        //!< [N/kg] of the mass at the gripper M (m + m_G)
  Vec4 per_A = Vec4::Zero();        //!< [N/kg] of the mass at hinge A (m_A); zero on links 1-3
};
//! Fails (singular) where inverse_dynamics does.
Outcome<ForceRegressor> force_regressor(const Robot& r, const Pose& q, const Vec4& qdd);

struct MassOptions {
  //! the actuators' speed lag [s] (docs/drives.md: a first-order lag of 20 ms, an assumption of the
  //! plant): held at this value, or, with lag_sd > 0, estimated with the masses from this value with
  //! that standard deviation as a prior [s]. A millisecond off biases the masses by about a third of
  //! their standard error over the designed move
  double lag = 0.02;
  double lag_sd = 0;
  //! each rod's unloaded speed per unit duty: the robot file's speed_unloaded, or, with speed_sd > 0,
  //! estimated per rod from it with this relative standard deviation as a prior. The masses rest on it:
  //! 0.1 % of it is about 1 % of a mass (docs/model.md)
  double speed_sd = 0;
  //! a sample's mean length is the rod's length this long before the sample's time, the middle of the
  //! readings it averages; nullopt: from the robot file's DCU settings, (telemetry_period - 1 / rate) / 2
  //! (4.5 ms at 10 ms and 1 kHz) [s]
  std::optional<double> length_delay;
  //! a sample's duty acts over its tick, the middle of which is this long after the sample's time;
  //! nullopt: half a tick of the robot file's DCU rate (0.5 ms) [s]
  std::optional<double> duty_delay;
  //! sample intervals summed into one equation (0.2 s at 10 ms)
  int window = 20;
  //! a window counts only where the rod is driven: its mean |duty| at least this
  double min_duty = 0.1;
  //! a rod's windows are fitted only where it was driven both against its load and with it, each in at
  //! least this many windows: a rod driven one way cannot tell the load's loss of speed from an error
  //! of its speed per duty (the duties as sampled are a few tenths of a percent off near a move's ends)
  int min_windows = 10;
  //! the model's own error, a systematic standard uncertainty added in quadrature to each mass's
  //! statistical one, relative to the mass. Measured in simulation by fitting each rod alone with the
  //! other mass at the truth (docs/model.md): links 1-3 give the mass at M within 0.2 % (and the
  //! fit's own intervals cover it: none added), link 4 gives m_A 0.5-0.8 % low
  double model_error_M = 0;
  double model_error_A = 0.01;
  //! the interval's two-sided level: estimate +- z standard errors (1.96: 95 %)
  double z = 1.96;
  //! a mass is observable when its standard error is at most this fraction of its value in the robot
  //! file (m + m_G for the mass at M, m_A)
  double max_relative_error = 0.1;
};

//! One mass as identified.
struct MassValue {
  bool observable = false;          //!< false: no number is given (value and the interval are NaN)
  double value = 0;                 //!< [kg]
  double stddev = 0;                //!< standard error [kg]: the fit's and the model's (MassOptions::model_error_*)
  double stddev_fit = 0;            //!< the fit's alone [kg]
  double lo = 0, hi = 0;            //!< value -+ z stddev [kg]
  std::string why;                  //!< not observable: why, in words
};

struct MassEstimate {
  MassValue gripper;                //!< m + m_G, the mass at M
  MassValue payload;                //!< m_G = (m + m_G) - m, m from the robot file (the same interval, shifted)
  MassValue base;                   //!< m_A, the mass at A
  double correlation = 0;           //!< of the two estimates (0 when one is not observable)
  double lag = 0, lag_stddev = 0;   //!< the actuators' lag, as held or estimated (stddev 0: held) [s]
  double speed[4] = {}, speed_stddev[4] = {};  //!< each rod's unloaded speed per unit duty, as held or estimated [m/s]
  //! the information matrix of the masses at M and A, scaled by the robot file's values (unit-free):
  //! its condition number (infinite when singular) and its eigenvalues, smallest first
  double condition = 0;
  double eig_min = 0, eig_max = 0;
  int windows[4] = {0, 0, 0, 0};    //!< equations per rod (windows where it was driven)
  int informative[4] = {0, 0, 0, 0};//!< ... of them with the load against the motion (at the robot file's masses)
  int helped[4] = {0, 0, 0, 0};     //!< ... and with the load helping or none (the rod at its unloaded speed)
  bool used[4] = {};                //!< the rod was driven both ways (MassOptions::min_windows): its windows are fitted
  //! a window's noise as the residuals show it (pooled over the rods in their sensors' metres per
  //! count): the sampled lengths' at each of its two ends (shared with the next window), and the rest,
  //! the duties' as sampled, over the window [m]
  double noise_length[4] = {};
  double noise_window[4] = {};
  double rms[4] = {};               //!< residuals per rod [m]
  int iterations = 0;
  int samples = 0;                  //!< samples with a pose
};

//! Estimates the masses from telemetry samples (in time order, at least 3 s of them; several moves
//! may follow each other: a gap in the samples' times breaks the equations there). The speeds v0,
//! v_F, F_max, the sensors' maps, the DCU's rate and telemetry period are the robot file's, and so is
//! m (the arm's own share at M) that the payload is told from. Where m_A is not observable, the mass at
//! M is fitted on links 1-3 alone, where m_A does not enter. Errors: invalid_argument (non-finite
//! values, times not increasing, too few samples, a duty outside [-1, 1], options out of range),
//! not_assemblable (no sample's lengths give a pose).
Outcome<MassEstimate> estimate_masses(const Robot& r, const std::vector<DriveSample>& samples, const MassOptions& o = {});

//! What a planned move would tell, predicted from the plan alone: the duty each rod needs for its
//! planned rate under its load (masses as in r, payload m_G), the deficits' sensitivity to the masses,
//! and the noise of a sampled duty (the position gain times a reading's noise, one sample in each
//! telemetry period). The standard errors are those of the rods' duty noise alone (the lengths' own
//! noise adds little over a whole move), counting only rods driven both against their load and with it
//! (as estimate_masses does), without the model's own error.
struct MassPrediction {
  double stddev_M = 0, stddev_A = 0;  //!< predicted standard errors [kg] (infinite: not observable)
  double condition = 0;               //!< of the scaled information matrix (as MassEstimate::condition)
  double eig_min = 0, eig_max = 0;
  bool observable_M = false, observable_A = false;  //!< by MassOptions::max_relative_error
};
struct PredictionOptions {
  double noise_counts = 0.7;          //!< a reading's noise [ADC counts] (docs/drives.md)
  double max_relative_error = 0.1;    //!< as MassOptions
  double min_duty = 0.1;              //!< as MassOptions: a rod counts as driven at this duty or more
  //! a rod's information counts where it is driven at least this long both against its load and with
  //! it (MassOptions: min_windows windows of window samples) [s]
  double min_driven = 2.0;
};
//! The sensors' maps, the DCU's gain and telemetry period are the robot file's; the masses r's m + m_G
//! at M and m_A.
MassPrediction predict_masses(const Robot& r, const Trajectory& tr, const PredictionOptions& o = {});

//! A designed identification move: a cycle of two link-space moves (eq. 5), out from `start` to `end`
//! and back, repeated `cycles` times, inside every limit for every mass in the box given (each leg
//! certified at the box's corners: the forces and the load-dependent speed limits are linear in the
//! masses, so the corners bound them). On the way out some rods drive against their loads, on the way
//! back the others, so that each rod is driven both ways. The ends are chosen among seeded candidates
//! for the least predicted relative standard error of one cycle at the box's lightest masses (the
//! larger of the two masses'), and the cycles are as many as it takes to bring that to
//! `target_relative_error` (at most `max_cycles`).
struct MassDesignOptions {
  double payload_min = 0, payload_max = 0;  //!< m_G range the move must be feasible for [kg]
  double m_A_min = 0, m_A_max = 0;          //!< m_A range [kg] (0, 0: the robot file's value alone)
  int candidates = 200;                     //!< configurations drawn (seeded) for the ends
  unsigned seed = 1;
  double margin = 0.0025;                   //!< the ends and the path this far inside the length ranges [m]
  double T_factor = 1.05;                   //!< each leg's duration, this times its least feasible one
  double target_relative_error = 0.01;      //!< predicted standard errors at most this of the lightest masses
  int max_cycles = 20;
  PredictionOptions prediction;
};
struct MassDesign {
  Lengths start{}, end{};
  Pose q_start, q_end;
  double T_out = 0, T_back = 0;             //!< each leg's duration [s]
  int cycles = 1;
  MassPrediction prediction;                //!< of all the cycles, at the robot file's masses (m + m_G, m_A)
  MassPrediction one_cycle;                 //!< of one cycle
  int evaluated = 0, certified = 0;         //!< candidate cycles scored; of the best, certified feasible
};
//! Errors: invalid_argument (a range not finite or inverted, a mass below zero), not_reachable (no
//! candidate certified feasible for the whole box).
Outcome<MassDesign> design_mass_move(const Robot& r, const MassDesignOptions& o);

}  // namespace tripod
