// tripod simulate: a planned move run through the host, the DCU core, the drives, the mechanism and
// the sensors (sim/closed_loop.hpp); its answer, its CSVs and its visual report.
#include "commands.hpp"


#include "../control.hpp"
#include "../report.hpp"
#include "host/program.hpp"
#include "host/telemetry.hpp"
#include "plan_options.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/io/files.hpp"

namespace tripod::cli {

namespace {

using nlohmann::json;

json or_null(bool has, double v) { return has ? json(v) : json(nullptr); }

json faults_json(const std::vector<sim::FaultReport>& faults) {
  json a = json::array();
  for (const auto& f : faults)
    a.push_back({{"kind", sim::fault_name(f.fault.kind)}, {"link", f.fault.link}, {"t", f.fault.t},
                 {"t_safe", or_null(f.t_safe >= 0, f.t_safe)}, {"time_to_safe_state", or_null(f.t_safe >= 0, f.t_safe - f.fault.t)},
                 {"t_stopped", or_null(f.t_stopped >= 0, f.t_stopped)}, {"status", f.status},
                 {"t_driven", or_null(f.t_driven >= 0, f.t_driven)},
                 {"time_driven_to_safe_state", or_null(f.t_safe >= 0 && f.t_driven >= 0, f.t_safe - std::max(f.t_driven, f.fault.t))}});
  return a;
}

std::string faults_text(const std::vector<sim::FaultReport>& faults) {
  std::string t;
  for (const auto& f : faults)
    t += fmt("  fault %s", sim::fault_name(f.fault.kind)) +
         (f.fault.kind == sim::Fault::Kind::lost_commands ? std::string() : fmt(" on link %d", f.fault.link)) + fmt(" at %.3f s: ", f.fault.t) +
         (f.t_safe >= 0 ? fmt("safe state %.3f s later, rods at rest %.3f s later", f.t_safe - f.fault.t, f.t_stopped - f.fault.t)
                        : std::string("no safe state")) +
         (f.t_safe >= 0 && f.t_driven >= 0 ? fmt(" (%.3f s after its duty reached 0.3)\n", f.t_safe - std::max(f.t_driven, f.fault.t))
                                           : std::string("\n"));
  return t;
}

// the answer: the plan and what the closed loop did with it
struct SimAnswer {
  const Plan& plan;
  const sim::SimResult& res;
  const sim::SimOptions& so;
};

json sim_json(const SimAnswer& a) {
  const sim::SimResult& res = a.res;
  auto four = [](const auto& v) { return json{v[0], v[1], v[2], v[3]}; };
  return {{"law", law_name(a.plan.law)}, {"T", a.plan.T}, {"plan_feasible", a.plan.analysis.feasible},
          {"refused", res.refused},
          {"contour_error_max", res.contour_max}, {"contour_error_rms", res.contour_rms},
          {"final_error", res.final_error},
          {"link_error_max", four(res.link_error_max)}, {"link_error_rms", four(res.link_error_rms)},
          {"t_done", or_null(res.t_done >= 0, res.t_done)}, {"faults", faults_json(res.faults)},
          {"commands_outside_limits", res.commands_outside_limits}, {"final_status", res.final_status},
          {"contour_control", a.so.contour}, {"dcu_precision", a.so.single_precision ? "float" : "double"},
          {"yaw", res.yaw}, {"world_final", to_json(res.world_final)}};
}

std::string sim_text(const SimAnswer& a) {
  const sim::SimResult& res = a.res;
  if (!res.refused.empty()) return res.refused + "\n";
  std::string t = fmt("%s, T = %.3f s, %s, DCU in %s\n", law_name(a.plan.law), a.plan.T, a.so.contour ? "contour control" : "independent loops",
                      a.so.single_precision ? "float" : "double");
  t += fmt("  contour error  max %.3f mm, RMS %.3f mm\n", res.contour_max * 1e3, res.contour_rms * 1e3);
  t += fmt("  final error    %.3f mm%s\n", res.final_error * 1e3, res.t_done >= 0 ? fmt(" (done at %.3f s)", res.t_done).c_str() : " (not done)");
  t += fmt("  link error     max %.3f %.3f %.3f %.3f mm (program at the same time)\n", res.link_error_max[0] * 1e3,
           res.link_error_max[1] * 1e3, res.link_error_max[2] * 1e3, res.link_error_max[3] * 1e3);
  t += faults_text(res.faults);
  t += fmt("  commands outside the limits: %d\n", res.commands_outside_limits);
  return t;
}

class SimulateCommand : public Command {
  std::string from_, to_, seed_ = "1", csv_, compare_, yaw_ = "0", report_, start_, telemetry_;
  std::vector<std::string> faults_, slow_;
  bool independent_ = false, double_ = false;
  PlanArgs a_;

  sim::SimOptions sim_options() const {
    sim::SimOptions so;
    so.seed = parse_seed(seed_);
    so.contour = !independent_;
    so.single_precision = !double_;
    so.platform_target = parse_number("--yaw", yaw_);
    if (std::abs(so.platform_target) > 3.1) throw UsageError("--yaw: expected an angle within +-3.1 rad");
    so.faults = parse_faults(faults_, "KIND:LINK@T (KIND sensor-open, sensor-short, stall, overload) or lost-commands@T");
    for (size_t k = 0; k < so.faults.size(); ++k)
      if (so.faults[k].kind == sim::Fault::Kind::turntable || so.faults[k].kind == sim::Fault::Kind::epos_line)
        throw UsageError("--fault: " + faults_[k] + " needs the turntable's EPOS, which simulate does not model (tripod dcu-sim does)");
    parse_slow(slow_, so.extra_load);
    if (!start_.empty()) so.start = to_lengths(parse_list("--start", start_, 4, kMaxMetres));
    return so;
  }
  void write_files(const sim::SimResult& res, json& j) const {
    // the measured trajectory in the trajectory's columns; the DCU's telemetry; program against measured
    if (!csv_.empty()) write_text(csv_, io::csv_table(trajectory_columns(), res.records, sim::measured_row)), j["csv"] = csv_;
    if (!telemetry_.empty()) write_text(telemetry_, telemetry_csv(res.telemetry)), j["telemetry_csv"] = telemetry_;
    if (!compare_.empty()) write_text(compare_, io::csv_table(sim::compare_columns(), res.records, sim::compare_row)), j["compare"] = compare_;
  }
  void write_report_of(const Invocation& in, const Robot& r, const Robot& rx, const SimAnswer& a, const std::string& text) const {
    const Plan& p = a.plan;
    ReportParts rp;
    rp.title = fmt("tripod simulate: %s, %s", law_name(p.law), a.so.contour ? "contour control" : "independent loops");
    rp.source = in.g.command_line;
    rp.laws.emplace_back(std::string(law_name(p.law)) + " (program)", io::trajectory_table(rx, p.trajectory, a.so.payload, 0.01));
    if (!a.res.records.empty()) {
      rp.laws.emplace_back("measured", measured_table(a.res.records));
      rp.closed_loop = closed_loop_table(a.res.records);
      rp.closed_loop_label = law_name(p.law);
    }
    rp.plans = json::array({plan_json(p)});
    rp.plans[0]["law"] = rp.laws.front().first;
    rp.text = text;
    complete_from_robot(r, rp);
    write_report(r, rp, report_);
  }

 public:
  void options(CLI::App& s) override {
    s.add_option("--from", from_, "current L1,L2,L3,L4 [m]")->required();
    s.add_option("--to", to_, "target X,Y,Z [m]")->required();
    add_law_option(s, a_.law);
    s.add_option("--T", a_.T, "duration [s] or auto")->capture_default_str();
    s.add_option("--payload", a_.payload, "carried mass [kg] (default none)");
    s.add_option("--seed", seed_, "noise seed")->capture_default_str();
    s.add_option("--fault", faults_, "KIND[:LINK]@T: sensor-open, sensor-short, stall, overload, lost-commands");
    s.add_option("--slow", slow_, "LINK:NEWTONS: a constant extra load against that rod's motion");
    s.add_option("--yaw", yaw_, "turntable angle to reach during the move [rad]")->capture_default_str();
    s.add_flag("--independent", independent_, "plain independent loops instead of contour control");
    s.add_flag("--double", double_, "run the DCU core in double instead of the target's float");
    s.add_option("--csv", csv_, "the measured trajectory (the project's trajectory CSV)");
    s.add_option("--compare", compare_, "program against measured, Fig. 9: t,program_l1..4,measured_l1..4,...");
    s.add_option("--report", report_, "write the visual report (HTML): the program, what the drives did, Fig. 9");
    s.add_option("--start", start_, "the rods' true lengths at the start L1,L2,L3,L4 [m], when not --from (a plan from measured lengths)");
    s.add_option("--telemetry", telemetry_, "the DCU's telemetry of the move as CSV (as tripod run writes it)");
    add_hold_options(s, a_);
  }
  int run(const Invocation& in) override {
    if (!report_.empty()) require_report_assets();
    const Robot r = load(in.g);
    const Lengths l0 = to_lengths(parse_list("--from", from_, 4, kMaxMetres));
    const auto to = parse_list("--to", to_, 3, kMaxMetres);
    PlanOptions o = parse_plan_options(a_);
    o.find_least_T = false;
    sim::SimOptions so = sim_options();
    so.payload = o.payload;
    // planned 2.5 mm inside the ranges, where the DCU's soft limits begin
    auto rx = host::executable_robot(r);
    if (!rx) throw RunError("simulate: " + rx.error().message);
    auto p = plan(*rx, l0, Vec3(to[0], to[1], to[2]), o);
    if (!p) throw RunError("simulate: " + p.error().message);
    // (an infeasible move of a given duration is simulated, to see what it does; a move with no
    // duration at all has no trajectory to simulate)
    if (p->verdict == Plan::Verdict::no_duration) throw UsageError("simulate: " + p->least_T_note + std::string(o.law == Law::fastest ? "" : " (give --T to simulate a move of that duration)"));
    auto res = sim::simulate_closed_loop(r, p->trajectory, so);
    if (!res) throw RunError("simulate: " + res.error().message);
    const SimAnswer a{*p, *res, so};
    json j = sim_json(a);
    const std::string t = sim_text(a);
    write_files(*res, j);
    if (!report_.empty()) write_report_of(in, r, *rx, a, t), j["report"] = report_;
    emit(in.g, j, t);
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_simulate_command() { return std::make_unique<SimulateCommand>(); }

}  // namespace tripod::cli
