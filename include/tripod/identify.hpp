#pragma once
//! Identification of the geometric parameters OB, OA, OK, DK from readings (section 8).

#include <array>
#include <optional>
#include <vector>

#include "tripod/kinematics.hpp"

namespace tripod {

//! One reading: the four measured lengths and the measured gripper pose.
struct Reading {
  Lengths l{};
  Pose q;
};

struct Geometry {
  double OB = 0, OA = 0, OK = 0, DK = 0;  //!< [m]
};

//! What one reading gives: OB from links 2 and 3, OA from link 1, and OK for an assumed DK (one
//! equation cannot fix both). Link 1's and link 4's equations are quadratic: `OA` and `OK` are the
//! larger roots, and where the other root is positive too it is given as the alternative, since one
//! reading cannot tell them apart.
struct SingleIdentification {
  double OB = 0, OA = 0;
  std::optional<double> OA_alternative;
  double DK_assumed = 0;
  std::optional<double> OK;  //!< nullopt when link 4 cannot reach at the assumed DK
  std::optional<double> OK_alternative;
};
Outcome<SingleIdentification> identify_one(const Reading& reading, double DK_assumed);

//! A least-squares fit of all four parameters to several readings; residuals are predicted minus
//! measured lengths (eq. 1 at the measured pose).
struct Fit {
  Geometry g;
  std::array<double, 4> stddev{};          //!< standard errors of OB, OA, OK, DK [m]
  std::vector<Lengths> residuals;          //!< per reading [m]
  double rms = 0, max_abs = 0;             //!< over all residuals [m]
  double condition = 0;                    //!< of the normal matrix, a check on identifiability
  int iterations = 0;
};
//! Fails (invalid_argument) for fewer than two readings, non-finite data, or readings that do not fix
//! all four parameters (all at one tilt, say).
Outcome<Fit> fit_geometry(const std::vector<Reading>& readings, const Geometry& initial);

//! Lengths predicted at pose q with geometry g (eq. 1).
Lengths predict_lengths(const Geometry& g, const Pose& q);

}  // namespace tripod
