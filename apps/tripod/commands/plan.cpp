// tripod plan: one move planned: positioning, a law, the checks over the whole duration; its CSV and
// its visual report.
#include "commands.hpp"

#include <cstdio>

#include "../report.hpp"
#include "plan_options.hpp"
#include "tripod/io/files.hpp"

namespace tripod::cli {

namespace {

class PlanCommand : public Command {
  std::string from_, to_, csv_, report_;
  PlanArgs a_;

  void write_report_of(const Invocation& in, const Robot& r, const Plan& p, const PlanOptions& o, const Vec3& target) const {
    ReportParts rp;
    rp.title = fmt("tripod plan: %s to %s m", law_name(p.law), vec(target).c_str());
    rp.source = in.g.command_line;
    rp.laws.emplace_back(law_name(p.law), io::trajectory_table(r, p.trajectory, o.payload, o.dt));
    rp.plans = nlohmann::json::array({plan_json(p)});
    rp.text = plan_text(p);
    complete_from_robot(r, rp);
    write_report(r, rp, report_);
  }

 public:
  void options(CLI::App& s) override {
    s.add_option("--from", from_, "current L1,L2,L3,L4 [m]")->required();
    s.add_option("--to", to_, "target X,Y,Z [m]")->required();
    add_law_option(s, a_.law);
    add_phi_law_option(s, a_, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)");
    s.add_option("--mu", a_.mu, "eq. 17's factor (default 0 with --phi-law eq17)");
    s.add_option("--T", a_.T, "duration [s] or auto (the least feasible)")->capture_default_str();
    s.add_option("--payload", a_.payload, "carried mass [kg] (default none)");
    s.add_option("--dt", a_.dt, "sampling step of the CSV and the figures [s] (the checks hold at every instant)")->capture_default_str();
    a_.has_dt = true;
    s.add_option("--csv", csv_, "write the trajectory as CSV");
    s.add_option("--report", report_, "write the visual report (HTML) of the move");
    add_hold_options(s, a_);
  }
  int run(const Invocation& in) override {
    if (!report_.empty()) require_report_assets();
    const Robot r = load(in.g);
    const Lengths l0 = to_lengths(parse_list("--from", from_, 4, kMaxMetres));
    const auto to = parse_list("--to", to_, 3, kMaxMetres);
    const Vec3 target(to[0], to[1], to[2]);
    const PlanOptions o = parse_plan_options(a_);
    auto p = plan(r, l0, target, o);
    if (!p) throw RunError("plan: " + p.error().message);
    nlohmann::json j = plan_json(*p);
    std::string csv = csv_, report = report_;
    // no duration works: there is no trajectory to write (the slow move analysed is not the plan)
    if (p->verdict == Plan::Verdict::no_duration && (!csv.empty() || !report.empty())) {
      std::fprintf(stderr, "tripod: plan: %s: no trajectory written%s%s\n", p->least_T_note.c_str(),
                   csv.empty() ? "" : (" to " + csv).c_str(), report.empty() ? "" : ", no report");
      csv.clear(), report.clear();
    }
    if (!csv.empty()) {
      auto w = io::write_trajectory_csv(r, p->trajectory, o.payload, o.dt, csv);
      if (!w) throw RunError(w.error().message);
      j["csv"] = csv;
    }
    if (!report.empty()) {
      write_report_of(in, r, *p, o, target);
      j["report"] = report;
    }
    emit(in.g, j, plan_text(*p));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_plan_command() { return std::make_unique<PlanCommand>(); }

}  // namespace tripod::cli
