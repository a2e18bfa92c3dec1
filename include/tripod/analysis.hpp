#pragma once
//! Checks along a trajectory (section 5): rod-velocity signs (eqs. 6-12), rod travel, feasibility over
//! the whole duration (service area, load-dependent rod speed, force), and the least feasible duration.

#include <optional>
#include <string>
#include <vector>

#include "tripod/dynamics.hpp"
#include "tripod/limits.hpp"
#include "tripod/motion.hpp"

namespace tripod {

//! The rod speed limit [m/s] at force F [N] moving at rate ld: the unloaded speed, falling linearly
//! to the full-load speed at force_max when the force opposes the motion (F ld > 0: the motor drives
//! against the load); the unloaded speed when the load helps.
double speed_limit(const Robot& r, double F, double ld);

//! The angles of eqs. 6-12 for a straight-line move M0 -> Mk: beta, gamma between the lines M0B,
//! M0C and the path (the paper's links 2, 3); alpha between A0M0 and the path; delta between A0M0
//! and the path of A. The paper's conditions: link 2 (3) keeps a positive rate when beta (gamma)
//! >= pi/2; with beta < pi/2 it keeps a negative one while |M0Mk| <= l2(0) cos(beta) (the paper
//! prints l2(T); the foot of the perpendicular from B lies at l2(0) cos(beta)), else it changes sign
//! once, at path length l2(0) cos(beta). Link 1 keeps its sign while V_M' - V_A' (eq. 10) does.
struct LineAngles {
  double beta = 0, gamma = 0, alpha = 0, delta = 0;   //!< [rad]
  std::array<int, 3> predicted_changes{};              //!< links 1..3 (link 1 from the sampled eq. 10)
  std::array<double, 2> predicted_path_length{};       //!< links 2, 3: where the sign changes [m], or -1
};
LineAngles line_angles(const Robot& r, const Pose& q0, const Pose& qk);

//! Everything the checks find along a sampled trajectory.
struct Analysis {
  bool feasible = true;
  std::vector<Violation> violations;  //!< a move's (limits.hpp): one per kind and link, with its times
  std::array<double, 4> rod_travel{};               //!< sum of |dl| over the move [m]
  double total_travel = 0;
  std::array<int, 4> sign_changes{};
  std::array<std::vector<double>, 4> change_times;  //!< where each rod's rate changes sign [s]
  std::array<double, 4> peak_speed{};               //!< max |ld| [m/s]
  std::array<double, 4> peak_force{};               //!< max |F| [N]
  double min_speed_margin = 0;                      //!< min over samples and links of limit - |ld| [m/s]
  double path_length = 0;                           //!< gripper path length [m]
  double max_eq10_mismatch = 0;                     //!< max |ld1 - (V_M' - V_A')| over samples [m/s]
  int samples = 0;
  MotionState final;
  std::array<double, 4> final_force{};
};

//! Samples every `dt` [s] (and at T), checks, finds sign changes on the analytic rates (Illinois).
Analysis analyse(const Robot& r, const Trajectory& tr, double payload, double dt);

//! Only the feasibility verdict, on the same samples as analyse() (cheaper: no sign analysis).
bool feasible(const Robot& r, const Trajectory& tr, double payload, double dt);

}  // namespace tripod
