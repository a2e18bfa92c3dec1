// The planned move's options, and the simulated machine's (plan_options.hpp).
#include "plan_options.hpp"

#include <cmath>

namespace tripod::cli {

CLI::Option* add_law_option(CLI::App& s, std::string& law) {
  return s.add_option("--law", law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))
      ->capture_default_str();
}

CLI::Option* add_phi_law_option(CLI::App& s, PlanArgs& a, const char* description) {
  CLI::Option* o = s.add_option("--phi-law", a.phi_law, description)->check(CLI::IsMember({"eq17", "positioning"}))->capture_default_str();
  a.phi_law_option = o;
  return o;
}

PlanOptions parse_plan_options(const PlanArgs& a) {
  PlanOptions o;
  const Outcome<Law> law = parse_law(a.law);
  if (law) o.law = *law;
  if (!law) throw UsageError("--law: expected link-sine, line-cubic, line-soft or fastest, got '" + a.law + "'");
  const bool line = o.law == Law::line_cubic || o.law == Law::line_soft;
  if (a.phi_law_option && a.phi_law_option->count() > 0 && !line)
    throw UsageError("--phi-law: only the line laws (line-cubic, line-soft) take an end tilt law");
  o.phi_law = a.phi_law == "eq17" ? PhiLaw::eq17 : PhiLaw::positioning;
  if (!a.mu.empty()) {
    if (o.phi_law != PhiLaw::eq17) throw UsageError("--mu needs --phi-law eq17");
    o.mu = parse_number("--mu", a.mu);  // (its range depends on the start's tilt: the planner checks it)
  }
  o.T = parse_duration(a.T, o.law);
  o.payload = parse_payload(a.payload);
  if (a.has_dt) {
    o.dt = parse_number("--dt", a.dt);
    if (o.dt < 1e-4 || o.dt > 10) throw UsageError("--dt: expected a step in [1e-4, 10] s");
    if (o.T && *o.T / o.dt > 1e6) throw UsageError("--dt: T / dt must be at most 1e6 samples");
  }
  o.hold_forces = a.hold_forces;
  if (!a.hold_fraction.empty()) o.hold_fraction = parse_hold_fraction(a.hold_fraction, a.hold_forces);
  return o;
}

unsigned parse_seed(const std::string& text) {
  const double seed = parse_number("--seed", text);
  if (seed < 0 || seed != std::floor(seed) || seed > 4e9) throw UsageError("--seed: expected a whole number >= 0");
  return static_cast<unsigned>(seed);
}

void add_hold_options(CLI::App& s, PlanArgs& a) {
  s.add_flag("--hold-forces", a.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
  s.add_option("--hold-fraction", a.hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1] (default 1)");
}

std::vector<sim::Fault> parse_faults(const std::vector<std::string>& given, const std::string& usage) {
  std::vector<sim::Fault> out;
  for (const auto& f : given) {
    const auto fl = sim::parse_fault(f);  // (a blank anywhere is refused there)
    if (!fl) throw UsageError("--fault: expected " + usage + ", got '" + f + "'");
    out.push_back(*fl);
  }
  return out;
}

void parse_slow(const std::vector<std::string>& given, double (&extra_load)[4]) {
  for (const auto& sl : given) {
    const auto v = parse_list("--slow", sl.size() > 2 && sl[1] == ':' ? std::string(1, sl[0]) + "," + sl.substr(2) : sl, 2);
    if (v[0] < 1 || v[0] > 4 || v[0] != std::floor(v[0]) || v[1] < 0) throw UsageError("--slow: expected LINK:NEWTONS, LINK 1..4, NEWTONS >= 0");
    extra_load[static_cast<int>(v[0]) - 1] = v[1];
  }
}

}  // namespace tripod::cli
