#pragma once
//! Sensor calibration (bring-up): a rod's potentiometer map, length = offset + counts x gain, fitted by
//! least squares to lengths measured by hand (a tape) at readings of the ADC. The map's uncertainty over
//! the stroke comes from the fit's covariance, with the residuals' own scatter as the measurement's.

#include <array>
#include <vector>

#include "tripod/result.hpp"
#include "tripod/robot.hpp"

namespace tripod {

//! One point: the ADC's reading (counts, a mean over many readings: not a whole number) and the length
//! measured at it [m].
struct SensorPoint {
  double counts = 0;
  double length = 0;
};

struct SensorFit {
  SensorMap map;                    //!< the fitted map (given = true)
  double sd_offset = 0, sd_gain = 0, covariance = 0;  //!< the parameters' standard errors and covariance
  double sigma = 0;                 //!< the residuals' standard deviation (n - 2 degrees of freedom) [m]
  std::vector<double> residuals;    //!< measured minus fitted, per point [m]
  double rms = 0, max_abs = 0;      //!< of the residuals [m]
  double uncertainty = 0;           //!< the fitted length's largest standard error over the stroke [m]
  int points = 0;
};

//! Fits a rod's map to its points. Fails (invalid_argument) for fewer than three points, values that are
//! not finite, or points that do not fix a gain (their counts spanning less than 100).
Outcome<SensorFit> fit_sensor(const std::vector<SensorPoint>& points, const Range& stroke);

//! The counts a reading of length `reported` [m] stands for under `map` (the inverse of the map the
//! DCU reported it with).
inline double counts_of(const SensorMap& map, double reported) { return (reported - map.offset) / map.gain; }

}  // namespace tripod
