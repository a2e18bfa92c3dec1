#include "host/program.hpp"

#include <cmath>
#include <cstdio>

namespace host {

tripod::Outcome<tripod::Robot> executable_robot(const tripod::Robot& r, double soft_margin) {
  const double margin = soft_margin + kPlanMargin;
  tripod::RobotSpec s = r.spec;
  for (auto& rg : s.length) rg.min += margin, rg.max -= margin;
  return tripod::make_robot(s);
}

Program make_program(const tripod::Trajectory& tr, uint16_t knot_ticks, double rate_hz) {
  Program p;
  p.knot_ticks = knot_ticks;
  p.knot_dt = knot_ticks / rate_hz;
  const double T = tr.duration();
  const size_t n = static_cast<size_t>(std::ceil(T / p.knot_dt - 1e-9)) + 1;
  p.knots.resize(n < 2 ? 2 : n);
  for (size_t k = 0; k < p.knots.size(); ++k) {
    const double t = std::min(T, double(k) * p.knot_dt);
    const tripod::Lengths l = tr.lengths(t);
    for (int i = 0; i < 4; ++i) p.knots[k][i] = l[i];
  }
  return p;
}

tripod::Outcome<tripod::Robot> executable_robot_for(const tripod::Robot& r, float welcome_soft_margin) {
  return executable_robot(r, welcome_soft_margin == float(kSoftMargin) ? kSoftMargin : double(welcome_soft_margin));
}

tripod::Outcome<tripod::Plan> plan_from_state(const tripod::Robot& rx, const tripod::Lengths& measured, const tripod::Vec3& target,
                                              const tripod::PlanOptions& o, bool nearest) {
  auto p = tripod::plan(rx, measured, target, o);
  if (!p) return p.error();
  if (!p->target_reachable && !nearest) {
    std::string why;
    for (const auto& v : p->positioning.reasons) why += (why.empty() ? "" : "; ") + tripod::describe(v);
    if (why.empty() && p->positioning.force_limited) why = "every reachable tilt there overloads a link at rest";
    const tripod::Vec3 n = p->positioning.nearest;
    const bool big = target.cwiseAbs().maxCoeff() > 10;
    char buf[200];
    std::snprintf(buf, sizeof buf, "; the nearest reachable point is (%.4f, %.4f, %.4f) m", n.x(), n.y(), n.z());
    return tripod::Error{tripod::Error::Code::not_reachable, "the target is outside the service area (" + why + ")" + buf +
                                                                 (big ? " (positions are in metres: millimetres given?)" : "")};
  }
  return p;
}

tripod::Outcome<void> runnable(const tripod::Plan& p) {
  if (p.verdict == tripod::Plan::Verdict::feasible) return {};
  if (p.verdict == tripod::Plan::Verdict::no_duration) return tripod::Error{tripod::Error::Code::refused, p.least_T_note};
  std::string why;
  for (const auto& v : p.analysis.violations) why += (why.empty() ? "" : "; ") + tripod::describe(v);
  return tripod::Error{tripod::Error::Code::refused, why.empty() ? "not certified" : why};
}

}  // namespace host
