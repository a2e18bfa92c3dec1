#include "host/telemetry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace host {

TelemetryRow to_row(const dcu::wire::TelemetryMsg& m, uint64_t start_tick, double rate_hz) {
  dcu::Sample<float> s;
  s.seq = m.seq, s.tick = m.tick, s.status = m.status, s.program = m.program, s.clock = m.clock, s.kappa = m.kappa;
  for (int i = 0; i < 4; ++i) s.measured[i] = m.measured[i], s.reference[i] = m.reference[i], s.duty[i] = m.duty[i];
  s.turntable = m.turntable, s.turntable_target = m.turntable_target, s.ring = m.ring, s.moves = m.moves;
  return to_row(s, start_tick, rate_hz);
}

std::string telemetry_line(const TelemetryRow& r) {
  char b[512];
  int n = std::snprintf(b, sizeof b, "%.4f,%u,%llu,%u,%u,%.6f,%.6g", r.t, r.seq, static_cast<unsigned long long>(r.tick),
                        r.status, r.program, r.clock, r.kappa);
  std::string s(b, n);
  for (const auto* a : {&r.measured, &r.reference})
    for (double v : *a) n = std::snprintf(b, sizeof b, ",%.9g", v), s.append(b, n);
  for (double v : r.duty) n = std::snprintf(b, sizeof b, ",%.6g", v), s.append(b, n);
  n = std::snprintf(b, sizeof b, ",%.9g,%.9g,%u,%u,%d", r.turntable, r.turntable_target, r.ring, r.moves, r.recovered ? 1 : 0);
  s.append(b, n);
  return s;
}

PathMeter::PathMeter(const tripod::Trajectory& tr, int n) : T_(tr.duration()) {
  for (int k = 0; k <= n; ++k) {
    tripod::Lengths l{};
    tripod::Pose q;
    tr.place(T_ * k / n, l, q);
    path_.push_back(q.p_OM);
  }
}

PathMeter::PathMeter(const std::function<tripod::Vec3(double)>& at, double T, int n) : T_(T) {
  for (int k = 0; k <= n; ++k) path_.push_back(at(T_ * k / n));
}

double PathMeter::near(const tripod::Vec3& p, size_t lo, size_t hi) const {
  double best = 1e300;
  hi = std::min(hi, path_.size() - 1);
  for (size_t k = lo; k < hi; ++k) {
    const tripod::Vec3 a = path_[k], d = path_[k + 1] - a;
    const double L2 = d.squaredNorm();
    const double s = L2 > 0 ? std::clamp((p - a).dot(d) / L2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * d - p).squaredNorm());
  }
  return std::sqrt(best);
}

double PathMeter::distance(const tripod::Vec3& p, double t) const {
  const size_t n = path_.size() - 1;
  const size_t at = static_cast<size_t>(std::clamp(T_ > 0 ? t / T_ : 1.0, 0.0, 1.0) * double(n));
  const size_t lo = at > 30 ? at - 30 : 0, hi = at + 30;
  const double d = near(p, lo, hi);
  return d > 0.01 ? std::min(d, near(p, 0, n)) : d;
}

}  // namespace host
