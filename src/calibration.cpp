#include "tripod/calibration.hpp"

#include <algorithm>
#include <cmath>

namespace tripod {

Outcome<SensorFit> fit_sensor(const std::vector<SensorPoint>& points, const Range& stroke) {
  const int n = int(points.size());
  if (n < 3) return Error{Error::Code::invalid_argument, "calibration: at least three points a rod (two fix a line, the third its error)"};
  double lo = points[0].counts, hi = points[0].counts;
  for (const auto& p : points) {
    if (!std::isfinite(p.counts) || !std::isfinite(p.length))
      return Error{Error::Code::invalid_argument, "calibration: a point that is not a finite number"};
    lo = std::min(lo, p.counts), hi = std::max(hi, p.counts);
  }
  if (hi - lo < 100) return Error{Error::Code::invalid_argument, "calibration: the points span fewer than 100 counts (spread them over the stroke)"};
  // least squares in centred counts (well conditioned): length = a + b (c - cm)
  double cm = 0, lm = 0;
  for (const auto& p : points) cm += p.counts, lm += p.length;
  cm /= n, lm /= n;
  double sxx = 0, sxy = 0;
  for (const auto& p : points) sxx += (p.counts - cm) * (p.counts - cm), sxy += (p.counts - cm) * (p.length - lm);
  const double b = sxy / sxx, a = lm;
  SensorFit f;
  f.points = n;
  f.map.gain = b;
  f.map.offset = a - b * cm;
  f.map.given = true;
  double ss = 0;
  for (const auto& p : points) {
    const double r = p.length - (f.map.offset + f.map.gain * p.counts);
    f.residuals.push_back(r);
    ss += r * r;
    f.max_abs = std::max(f.max_abs, std::abs(r));
  }
  f.rms = std::sqrt(ss / n);
  f.sigma = n > 2 ? std::sqrt(ss / (n - 2)) : 0;
  // var(a) = s^2 / n, var(b) = s^2 / sxx, cov(a, b) = 0 in centred form; offset = a - b cm
  const double va = f.sigma * f.sigma / n, vb = f.sigma * f.sigma / sxx;
  f.sd_gain = std::sqrt(vb);
  f.sd_offset = std::sqrt(va + cm * cm * vb);
  f.covariance = -cm * vb;
  // the fitted length's standard error at count c: sqrt(va + (c - cm)^2 vb), largest at the stroke's ends
  double worst = 0;
  for (const double l : {stroke.min, stroke.max}) {
    const double c = (l - f.map.offset) / f.map.gain;
    worst = std::max(worst, std::sqrt(va + (c - cm) * (c - cm) * vb));
  }
  f.uncertainty = worst;
  return f;
}

}  // namespace tripod
