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

const tripod::Columns& telemetry_columns() {
  using Q = tripod::Quantity;
  static const tripod::Columns c = {
      {"t", Q::time},           {"seq", Q::count},          {"tick", Q::count},         {"status", Q::count},
      {"program", Q::count},    {"clock", Q::time},         {"kappa", Q::ratio},        {"measured_l1", Q::length},
      {"measured_l2", Q::length}, {"measured_l3", Q::length}, {"measured_l4", Q::length}, {"reference_l1", Q::length},
      {"reference_l2", Q::length}, {"reference_l3", Q::length}, {"reference_l4", Q::length}, {"duty1", Q::ratio},
      {"duty2", Q::ratio},      {"duty3", Q::ratio},        {"duty4", Q::ratio},        {"turntable", Q::angle},
      {"turntable_target", Q::angle}, {"ring", Q::count},   {"moves", Q::count},        {"recovered", Q::count}};
  return c;
}

std::array<double, 24> telemetry_cells(const TelemetryRow& r) {
  return {r.t,
          double(r.seq),
          double(r.tick),
          double(r.status),
          double(r.program),
          r.clock,
          r.kappa,
          r.measured[0], r.measured[1], r.measured[2], r.measured[3],
          r.reference[0], r.reference[1], r.reference[2], r.reference[3],
          r.duty[0], r.duty[1], r.duty[2], r.duty[3],
          r.turntable,
          r.turntable_target,
          double(r.ring),
          double(r.moves),
          r.recovered ? 1.0 : 0.0};
}

PathMeter::PathMeter(const tripod::Trajectory& tr, int n) : T_(tr.duration()) {
  // (a point without a pose, which a planned move does not have, is the last one that had one)
  for (int k = 0; k <= n; ++k) {
    const auto at = tr.place(T_ * k / n);
    path_.push_back(at ? at->q.p_OM : path_.empty() ? tr.q0().p_OM : path_.back());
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
