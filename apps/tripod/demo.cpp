// tripod demo, the README's main job: the paper's robot, its initial reading and service area,
// positioning to the paper's target, the section 8 experiment as written and its nearest feasible case,
// and that case run closed-loop through the DCU core and the simulated drives.
#include "app.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "control.hpp"
#include "report.hpp"
#include "host/program.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/identify.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/planner.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

namespace tripod::cli {

using nlohmann::json;

namespace {

std::string side_by_side(const std::vector<Plan>& plans) {
  std::string t = fmt("  %-26s", "");
  for (const auto& p : plans) t += fmt("%14s", law_name(p.law));
  t += "\n";
  auto row = [&](const char* name, auto f) {
    t += fmt("  %-26s", name);
    for (const auto& p : plans) t += fmt("%14s", f(p).c_str());
    t += "\n";
  };
  row("T [s]", [](const Plan& p) { return fmt("%.3f", p.T); });
  for (int i = 0; i < 4; ++i)
    row(fmt("rod %d travel [m]", i + 1).c_str(), [i](const Plan& p) { return fmt("%.4f", p.analysis.rod_travel[i]); });
  row("total travel [m]", [](const Plan& p) { return fmt("%.4f", p.analysis.total_travel); });
  row("sign changes (1 2 3 4)", [](const Plan& p) {
    const auto& s = p.analysis.sign_changes;
    return fmt("%d %d %d %d", s[0], s[1], s[2], s[3]);
  });
  for (int i = 0; i < 4; ++i)
    row(fmt("rod %d peak speed [m/s]", i + 1).c_str(), [i](const Plan& p) { return fmt("%.4f", p.analysis.peak_speed[i]); });
  for (int i = 0; i < 4; ++i)
    row(fmt("link %d peak force [N]", i + 1).c_str(), [i](const Plan& p) { return fmt("%.0f", p.analysis.peak_force[i]); });
  row("gripper path [m]", [](const Plan& p) { return fmt("%.4f", p.analysis.path_length); });
  row("feasible", [](const Plan& p) { return std::string(p.analysis.feasible ? "yes" : "no"); });
  row("least feasible T [s]", [](const Plan& p) { return p.least_T ? fmt("%.3f", *p.least_T) : std::string("none"); });
  for (const auto& p : plans)
    for (const auto& v : p.analysis.violations) t += fmt("    %-11s ", law_name(p.law)) + describe(v) + "\n";
  for (const auto& p : plans)
    if (!p.least_T) t += fmt("    %-11s ", law_name(p.law)) + p.least_T_note + "\n";
  return t;
}

// the paper's experiment (section 8): its start, target, duration, payload and sampling step
struct Experiment {
  Lengths l0{1.400, 1.500, 1.352, 0.903};
  Vec3 Mk{0.300, 1.500, -0.700};
  double T = 7.1, payload = 0, dt = 0.01;
  std::string out_dir;
};

// 1. as written: each law at the paper's duration, and why none is feasible
std::string experiment_as_written(const Robot& r, const Experiment& x, json& plans_written) {
  const Lengths& l0 = x.l0;
  const Vec3& Mk = x.Mk;
  const double T = x.T, payload = x.payload, dt = x.dt;
  const std::string& out_dir = x.out_dir;
  std::string t;
  std::vector<Plan> written;
  for (Law law : {Law::link_sine, Law::line_cubic, Law::line_soft}) {
    PlanOptions o;
    o.law = law, o.T = T, o.payload = payload, o.dt = dt;
    auto p = plan(r, l0, Mk, o);
    if (!p) throw RunError(std::string("demo: ") + law_name(law) + ": " + p.error().message);
    written.push_back(*p);
    // its trajectory too, so that the report shows where it breaks the limits
    const std::string name = std::string("as-written_") + law_name(law);
    auto w = io::write_trajectory_csv(r, p->trajectory, payload, dt, out_dir + "/" + name + ".csv");
    if (!w) throw RunError(w.error().message);
    json pj = plan_json(*p);
    pj["law"] = name;
    plans_written.push_back(pj);
  }
  t += "-- as written (eq. 4's end tilt, T = 7.1 s):\n" + side_by_side(written);
  t += "  trajectories -> " + out_dir + "/as-written_{link-sine,line-cubic,line-soft}.csv\n";
  t += "  The paper's numbers disagree with its own limits:\n";
  t += "    * Mk is outside the service area (link 3 would be 1.7803 m > 1.750 m); planned to the nearest point " +
       vec(written[0].qk.p_OM) + " m;\n";
  t += fmt("    * there eq. 4 picks phi = %.4f rad, where link 4 must hold %.0f N at rest (limit %.0f N);\n",
           written[0].qk.phi, std::abs(written[0].analysis.final_force[3]),
           r.spec.force_max);
  t += fmt("    * at T = 7.1 s the rods would need up to %.3f m/s (limit %.3f m/s unloaded).\n",
           std::max({written[0].analysis.peak_speed[2], written[1].analysis.peak_speed[2], written[2].analysis.peak_speed[2]}),
           r.spec.speed_unloaded);
  return t;
}

// 2. the nearest feasible case, planned 2.5 mm inside the ranges (where the DCU's soft limits begin) so
// that it can also be executed
// (rx: the robot the plans are of, which their trajectories refer to: the caller keeps it)
std::string experiment_feasible(const Robot& r, const Robot& rx, const Experiment& x, json& plans_out, std::vector<Plan>& feasible_case) {
  const Lengths& l0 = x.l0;
  const Vec3& Mk = x.Mk;
  const double payload = x.payload, dt = x.dt;
  const std::string& out_dir = x.out_dir;
  std::string t;
  const double fraction = 0.9;
  auto q0 = forward_kinematics(r, l0);
  auto Mf = farthest_holdable(rx, l0, q0->p_OM, Mk, payload, fraction);
  if (!Mf) throw RunError("demo: no point of M0 -> Mk can be reached and held");
  t += "-- the nearest feasible case: Mk pulled back along M0 -> Mk to the farthest point the links reach and hold\n";
  t += fmt("   at rest within %.0f %% of their force limit, Mk' = ", fraction * 100) + vec(*Mf) +
       fmt(" m (%.1f %% of the way); end tilt by eq. 4 among the tilts that hold; planned 2.5 mm inside the\n"
           "   length ranges (the DCU's soft limits); T = least feasible:\n",
           100 * (*Mf - q0->p_OM).norm() / (Mk - q0->p_OM).norm());
  for (Law law : {Law::link_sine, Law::line_cubic, Law::line_soft, Law::fastest}) {
    PlanOptions o;
    o.law = law, o.payload = payload, o.dt = dt, o.hold_forces = true, o.hold_fraction = fraction;
    auto p = plan(rx, l0, *Mf, o);
    if (!p) throw RunError(std::string("demo: ") + law_name(law) + ": " + p.error().message);
    feasible_case.push_back(*p);
    plans_out.push_back(plan_json(*p));
    const std::string file = out_dir + "/" + law_name(law) + ".csv";
    auto w = io::write_trajectory_csv(rx, p->trajectory, payload, dt, file);
    if (!w) throw RunError(w.error().message);
  }
  t += side_by_side(feasible_case);
  for (const auto& p : feasible_case)
    if (p.topp)
      t += fmt("  fastest: %.3f s. No monotonic move of any path is faster than %.3f s (the longest rod travel at the\n"
               "  unloaded speed), so this is within %.1f %% of the true minimum; along this path the speed limits alone,\n"
               "  at the plan's forces, would allow %.3f s.\n",
               p.topp->T, p.topp->T_lower_any, 100 * (p.topp->T / p.topp->T_lower_any - 1), p.topp->T_lower_path);
  for (const auto& p : feasible_case)
    if (p.angles && p.law == Law::line_cubic)
      t += fmt("  line laws, eqs. 6-12: beta %.3f, gamma %.3f, alpha %.3f, delta %.3f rad; links 2, 3 predicted to change sign:"
               " %s, %s; found %d, %d\n",
               p.angles->beta, p.angles->gamma, p.angles->alpha, p.angles->delta, p.angles->predicted_changes[1] ? "yes" : "no",
               p.angles->predicted_changes[2] ? "yes" : "no", p.analysis.sign_changes[1], p.analysis.sign_changes[2]);
  t += "  trajectories -> " + out_dir + "/{link-sine,line-cubic,line-soft,fastest}.csv\n";

  return t;
}

// 3. the "experimental" half of Fig. 9: the straight line through the DCU core and the drives, with a
// slowed rod and each fault
std::string experiment_closed_loop(const Robot& r, const Experiment& x, const Plan& line) {
  const double payload = x.payload;
  const std::string& out_dir = x.out_dir;
  std::string t;
  t += "\n== Closed loop (Fig. 9): " + std::string(law_name(line.law)) +
       fmt(" of the feasible case, T = %.3f s, DCU core in float at 1 kHz, plant at 2 kHz, seed 1\n", line.T);
  auto simulate_case = [&](sim::SimOptions so) {
    so.payload = payload;
    auto res = sim::simulate_closed_loop(r, line.trajectory, so);  // the plant and the DCU: the true ranges
    if (!res) throw RunError("demo: simulate: " + res.error().message);
    if (!res->refused.empty()) throw RunError("demo: simulate: " + res->refused);
    return *res;
  };
  const sim::SimResult nominal = simulate_case({});
  t += fmt("  contour error max %.3f mm, RMS %.3f mm; final error %.3f mm; link error max %.3f %.3f %.3f %.3f mm\n",
           nominal.contour_max * 1e3, nominal.contour_rms * 1e3, nominal.final_error * 1e3, nominal.link_error_max[0] * 1e3,
           nominal.link_error_max[1] * 1e3, nominal.link_error_max[2] * 1e3, nominal.link_error_max[3] * 1e3);
  {
    const std::string file = out_dir + "/fig9_line-cubic.csv";  // (simulate --compare's table)
    write_text(file, io::csv_table(sim::compare_columns(), nominal.records, sim::compare_row));
    t += "  program against measured -> " + file + "\n";
  }
  sim::SimOptions slow, slow_ind;
  slow.extra_load[2] = slow_ind.extra_load[2] = 2000;
  slow_ind.contour = false;
  const sim::SimResult a = simulate_case(slow), b = simulate_case(slow_ind);
  t += fmt("  link 3 slowed by 2000 N: contour control %.3f mm max / %.3f mm RMS, independent loops %.3f / %.3f mm\n",
           a.contour_max * 1e3, a.contour_rms * 1e3, b.contour_max * 1e3, b.contour_rms * 1e3);
  const sim::Fault faults[] = {{sim::Fault::Kind::sensor_open, 2, 3.0},
                               {sim::Fault::Kind::stall, 1, 3.0},
                               {sim::Fault::Kind::overload, 3, 3.0, 3000},
                               {sim::Fault::Kind::lost_commands, 1, 3.0}};
  for (const auto& f : faults) {
    sim::SimOptions so;
    so.faults = {f};
    const sim::SimResult res = simulate_case(so);
    const auto& rep = res.faults[0];
    t += fmt("  fault %-13s at 3.000 s: safe state after %.3f s, rods at rest after %.3f s, commands outside limits %d",
             sim::fault_name(f.kind), rep.t_safe - f.t, rep.t_stopped - f.t, res.commands_outside_limits) +
         (rep.t_safe >= 0 && rep.t_driven >= 0 ? fmt(" (%.3f s after the link's duty reached 0.3)\n", rep.t_safe - std::max(rep.t_driven, f.t))
                                               : std::string("\n"));
  }
  return t;
}

std::string run_experiment(const Robot& r, const std::string& out_dir, json& plans_out) {
  Experiment x;
  x.payload = r.spec.m_G, x.out_dir = out_dir;
  std::string t = "\n== The paper's experiment (section 8): l0 = " + lens(x.l0) + " m, Mk = " + vec(x.Mk) +
                  fmt(" m, T = %.1f s, m = %.0f kg, m_A = %.0f kg, payload %.0f kg\n", x.T, r.spec.m, r.spec.m_A, x.payload);
  json plans_written = json::array();
  t += experiment_as_written(r, x, plans_written);
  auto rx = host::executable_robot(r);
  if (!rx) throw RunError("demo: " + rx.error().message);
  std::vector<Plan> feasible_case;
  t += experiment_feasible(r, *rx, x, plans_out, feasible_case);
  t += experiment_closed_loop(r, x, feasible_case[1]);
  for (const auto& pj : plans_written) plans_out.push_back(pj);  // after the feasible case's
  return t;
}

// the service area, with and without the hinges; its sections and boundary mesh into out_dir
std::string demo_service_area(const Robot& r, const VolumeResult& vr, double phi0, const std::string& out_dir) {
  std::string t;
  RobotSpec nh = r.spec;
  nh.hinge_limits = false;
  const Robot r_nh = *make_robot(nh);
  const VolumeResult vr_nh = volume(r_nh);
  const VolumeResult vr_phi0 = volume(r, phi0);
  t += "\n== The service area (section 3, Fig. 3)\n";
  t += fmt("  over every tilt   %.4f m^3 (+- %.1e), bounds %s .. %s m\n", vr.volume, vr.error_estimate,
           vec(vr.min).c_str(), vec(vr.max).c_str());
  t += fmt("  at phi0 only      %.4f m^3\n", vr_phi0.volume);
  t += fmt("  lengths alone     %.4f m^3 (the working branch): the hinge limits cost %.1f %%\n", vr_nh.volume,
           100 * (1 - vr.volume / vr_nh.volume));
  t += "                    (the mirror branch behind the base has as much again; the machine cannot\n"
       "                    reach it without passing the singularity in the base's plane)\n";
  for (char axis : {'z', 'x'}) {
    const double value = axis == 'z' ? 0.0 : 0.0;
    const Section s = section(r, std::nullopt, axis, value);
    const std::string file = out_dir + fmt("/section_%c0.csv", axis);
    auto w = io::write_section_csv(s, file);
    if (!w) throw RunError(w.error().message);
    t += fmt("  section %c = 0     %zu curve(s) -> %s\n", axis, s.curves.size(), file.c_str());
  }
  const Mesh mesh = boundary_mesh(r, std::nullopt, 60, terminal_progress("mesh"));
  const std::string mesh_file = out_dir + "/service_area.ply";
  auto w = io::write_mesh(mesh, mesh_file);
  if (!w) throw RunError(w.error().message);
  t += fmt("  boundary mesh     %zu triangles -> %s\n", mesh.triangles.size(), mesh_file.c_str());
  return t;
}

// the paper's target and optimal positioning (section 5)
std::string demo_positioning(const Robot& r, const Lengths& l0) {
  std::string t;
  const Vec3 Mk(0.300, 1.500, -0.700);
  auto pos = position(r, l0, Mk);
  if (!pos) throw RunError(pos.error().message);
  t += "\n== Positioning to the paper's target Mk = " + vec(Mk) + " m (section 5, eq. 4)\n";
  if (pos->reachable) {
    t += fmt("  reachable: phi = %.4f rad, l = %s m\n", pos->pose.phi, lens(pos->l).c_str());
  } else {
    t += "  NOT reachable: the paper's target lies outside its own limits:\n" + list_violations(pos->reasons, "    ");
    t += "  nearest reachable point " + vec(pos->nearest) +
         fmt(" m (%.1f mm away)\n", (pos->nearest - Mk).norm() * 1e3);
    t += fmt("  positioned there: phi = %.4f rad, l = %s m\n", pos->pose.phi, lens(pos->l).c_str());
  }
  return t;
}

}  // namespace

int run_demo(const Globals& g, const std::string& out_dir) {
  const Robot r = load(g);
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw RunError(out_dir + ": cannot create the output folder: " + ec.message());
  const VolumeResult vr = volume(r);
  std::string t = "== The robot (config " + g.config + ")\n" + robot_text(r, vr);

  // the paper's initial reading
  const Lengths l0{1.400, 1.500, 1.352, 0.903};
  const Vec3 M0_paper(-0.297, 1.117, 0.759);
  const double phi0_paper = 0.323;
  auto q0 = forward_kinematics(r, l0);
  if (!q0) throw RunError("the paper's initial reading cannot be assembled with this robot: " + q0.error().message);
  t += "\n== The initial reading (section 8)\n";
  t += "  lengths       " + lens(l0) + " m\n";
  t += fmt("  forward kin.  M0 = %s m, phi0 = %.4f rad\n", vec(q0->p_OM).c_str(), q0->phi);
  t += fmt("  the paper     M0 = %s m, phi0 = %.4f rad; difference %.2f mm, %.2f mrad\n", vec(M0_paper).c_str(),
           phi0_paper, (q0->p_OM - M0_paper).norm() * 1e3, std::abs(q0->phi - phi0_paper) * 1e3);
  const auto v0 = check_limits(r, *q0, l0);
  t += v0.empty() ? "  within every limit\n" : "  past limits:\n" + list_violations(v0, "    ");

  t += demo_service_area(r, vr, q0->phi, out_dir);
  t += demo_positioning(r, l0);
  std::cout << t << std::flush;
  json plans = json::array();
  const std::string te = run_experiment(r, out_dir, plans);
  std::cout << te;

  // what the report reads besides the CSVs: the run, its text, and the robot it ran with
  const std::string command = "tripod demo --out " + out_dir;
  const json run{{"title", "tripod demo: the paper's robot and its section 8 experiment"}, {"command", command}, {"plans", plans}};
  auto write_text = [&](const std::string& name, const std::string& text) {
    if (auto w = io::write_output(out_dir + "/" + name, text); !w) throw RunError(w.error().message);
  };
  write_text("run.json", run.dump(1, ' ', false, json::error_handler_t::replace) + "\n");
  write_text("summary.txt", t + te);
  const std::string own = out_dir + "/robot.yaml";
  if (!std::filesystem::exists(own) || !std::filesystem::equivalent(g.config, own, ec))
    std::filesystem::copy_file(g.config, own, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) throw RunError(own + ": cannot copy the robot file: " + ec.message());
  ReportParts rp = report_parts_from_dir(out_dir);
  rp.source = "`" + command + "` (robot " + g.config + ")";
  complete_from_robot(r, rp);
  write_report(r, rp, out_dir + "/report.html", &vr);
  std::cout << "\n== The visual report -> " << out_dir << "/report.html\n";
  return 0;
}

}  // namespace tripod::cli
