// tripod: the command-line tool. Parsing, printing and files live here; the work is in the core.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "tripod/identify.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

using nlohmann::json;
using namespace tripod;
using namespace tripod::cli;

namespace {

struct Globals {
  std::string config = std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml";
  bool json = false;
  bool no_hinge_limits = false;
};

Robot load(const Globals& g) {
  auto r = io::load_robot(g.config);
  if (!r) throw RunError(r.error().message);
  if (!g.no_hinge_limits) return *r;
  RobotSpec s = r->spec;
  s.hinge_limits = false;
  auto r2 = make_robot(s);
  if (!r2) throw RunError(g.config + ": " + r2.error().message);
  return *r2;
}

void emit(const Globals& g, const json& j, const std::string& text) {
  if (g.json) std::cout << j.dump(2) << "\n";
  else std::cout << text;
}

// progress on a terminal only
Progress terminal_progress(const char* what) {
  if (!isatty(STDERR_FILENO)) return {};
  return [what, last = -1](double f) mutable {
    const int pct = static_cast<int>(f * 100);
    if (pct == last) return;
    last = pct;
    std::fprintf(stderr, "\r%s %3d%%%s", what, pct, pct >= 100 ? "\n" : "");
    std::fflush(stderr);
  };
}

std::string vec(const Vec3& v) { return fmt("(%.4f, %.4f, %.4f)", v.x(), v.y(), v.z()); }
std::string lens(const Lengths& l) { return fmt("(%.4f, %.4f, %.4f, %.4f)", l[0], l[1], l[2], l[3]); }
std::string list_violations(const std::vector<Violation>& vs, const char* indent) {
  std::string s;
  for (const auto& v : vs) s += indent + describe(v) + "\n";
  return s;
}

Lengths to_lengths(const std::vector<double>& v) { return Lengths{v[0], v[1], v[2], v[3]}; }

// ---- robot ----------------------------------------------------------------------------------------
json robot_json(const Robot& r, const VolumeResult& vr) {
  const RobotSpec& s = r.spec;
  json links = json::array();
  for (int i = 0; i < 4; ++i) links.push_back({{"min", s.length[i].min}, {"max", s.length[i].max}});
  json hinges = json::object();
  for (int i = 0; i < kHingeCount; ++i) {
    const auto h = static_cast<HingeId>(i);
    hinges[hinge_name(h)] = {{"link", hinge_link(h)}, {"enabled", r.hinge_active(h)},
                             {"axis", to_json(s.hinge[i].axis)}, {"half_angle", s.hinge[i].half_angle}};
  }
  return {{"name", s.name},
          {"geometry", {{"OB", s.OB}, {"OA", s.OA}, {"OK", s.OK}, {"DK", s.DK}}},
          {"links", links},
          {"actuator", {{"force_max", s.force_max}, {"speed_unloaded", s.speed_unloaded}, {"speed_full_load", s.speed_full_load}}},
          {"masses", {{"m", s.m}, {"m_A", s.m_A}, {"m_G", s.m_G}}},
          {"gravity", s.gravity},
          {"hinge_limits", {{"enabled", s.hinge_limits}, {"hinges", hinges}}},
          {"derived",
           {{"phi_range", {r.phi_range.min, r.phi_range.max}},
            {"phi_range_lengths_only", {r.phi_range_lengths.min, r.phi_range_lengths.max}},
            {"OD", r.R_DK},
            {"psi", r.psi},
            {"service_area_volume_m3", vr.volume},
            {"service_area_bounds", {{"min", to_json(vr.min)}, {"max", to_json(vr.max)}}}}}};
}

std::string robot_text(const Robot& r, const VolumeResult& vr) {
  const RobotSpec& s = r.spec;
  std::string t = fmt("robot '%s'\n", s.name.c_str());
  t += fmt("  geometry   OB %.4f  OA %.4f  OK %.4f  DK %.4f m\n", s.OB, s.OA, s.OK, s.DK);
  for (int i = 0; i < 4; ++i) t += fmt("  link %d     [%.3f, %.3f] m\n", i + 1, s.length[i].min, s.length[i].max);
  t += fmt("  actuator   %.0f N, %.3f m/s unloaded, %.3f m/s at full load\n", s.force_max, s.speed_unloaded, s.speed_full_load);
  t += fmt("  masses     m %.1f kg, m_A %.1f kg, payload m_G %.1f kg\n", s.m, s.m_A, s.m_G);
  if (!s.hinge_limits) t += "  hinges     limits off\n";
  for (int i = 0; s.hinge_limits && i < kHingeCount; ++i) {
    const auto h = static_cast<HingeId>(i);
    const auto& hl = s.hinge[i];
    t += fmt("  hinge %-3s  link %d, %s", hinge_name(h), hinge_link(h), hl.enabled ? "" : "off\n");
    if (hl.enabled)
      t += fmt("cone %.1f deg about (%.3f, %.3f, %.3f)\n", hl.half_angle * 180 / std::numbers::pi, hl.axis.x(),
               hl.axis.y(), hl.axis.z());
  }
  t += fmt("  tilt phi   [%.4f, %.4f] rad (link 4's length range alone: [%.4f, %.4f])\n", r.phi_range.min,
           r.phi_range.max, r.phi_range_lengths.min, r.phi_range_lengths.max);
  t += fmt("  service area %.4f m^3, bounds %s .. %s m\n", vr.volume, vec(vr.min).c_str(), vec(vr.max).c_str());
  return t;
}

// ---- demo (the main job) ---------------------------------------------------------------------------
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

  // the service area, with and without the hinges
  RobotSpec nh = r.spec;
  nh.hinge_limits = false;
  const Robot r_nh = *make_robot(nh);
  const VolumeResult vr_nh = volume(r_nh);
  const VolumeResult vr_phi0 = volume(r, q0->phi);
  t += "\n== The service area (section 3, Fig. 3)\n";
  t += fmt("  over every tilt   %.4f m^3 (+- %.1e), bounds %s .. %s m\n", vr.volume, vr.error_estimate,
           vec(vr.min).c_str(), vec(vr.max).c_str());
  t += fmt("  at phi0 only      %.4f m^3\n", vr_phi0.volume);
  t += fmt("  lengths alone     %.4f m^3: the hinge limits cost %.0f %%\n", vr_nh.volume,
           100 * (1 - vr.volume / vr_nh.volume));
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

  // the paper's target and optimal positioning (section 5)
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
  std::cout << t;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Globals g;
  CLI::App app{"tripod: plan, simulate and control a parallel manipulator-tripod"};
  app.set_help_all_flag("--help-all", "all commands' help");
  app.require_subcommand(1);
  app.add_option("--config", g.config, "robot file (YAML)")->capture_default_str();
  app.add_flag("--json", g.json, "print exactly one JSON object on stdout");
  app.add_flag("--no-hinge-limits", g.no_hinge_limits, "analyse with the length ranges alone");

  auto sub = [&](const char* name, const char* desc) {
    CLI::App* s = app.add_subcommand(name, desc);
    s->fallthrough();
    return s;
  };

  CLI::App* c_robot = sub("robot", "print the loaded, validated robot and what follows from it");

  std::string ik_x, ik_y, ik_z, ik_phi;
  CLI::App* c_ik = sub("ik", "inverse kinematics: pose -> link lengths (eq. 1)");
  c_ik->add_option("--x", ik_x, "gripper x [m]")->required();
  c_ik->add_option("--y", ik_y, "gripper y [m]")->required();
  c_ik->add_option("--z", ik_z, "gripper z [m]")->required();
  c_ik->add_option("--phi", ik_phi, "base tilt [rad]")->required();

  std::string fk_l, fk_branch = "working";
  CLI::App* c_fk = sub("fk", "forward kinematics: link lengths -> pose (eq. 2)");
  c_fk->add_option("--l", fk_l, "L1,L2,L3,L4 [m]")->required();
  c_fk->add_option("--branch", fk_branch, "assembly branch")->check(CLI::IsMember({"working", "mirror"}));

  std::string pos_from, pos_to;
  CLI::App* c_pos = sub("position", "optimal positioning (eq. 4) from the current lengths to a target");
  c_pos->add_option("--from", pos_from, "current L1,L2,L3,L4 [m]")->required();
  c_pos->add_option("--to", pos_to, "target X,Y,Z [m]")->required();

  std::string ws_phi, ws_mesh, ws_section, ws_out, ws_contains;
  int ws_n = 256, ws_mesh_n = 60;
  CLI::App* c_ws = sub("workspace", "the service area (Fig. 3): volume, bounds, membership, mesh, sections");
  c_ws->add_option("--phi", ws_phi, "one tilt [rad]; default: every tilt link 4 allows");
  c_ws->add_option("--mesh", ws_mesh, "write the boundary mesh (.ply or .obj)");
  c_ws->add_option("--mesh-n", ws_mesh_n, "mesh grid cells per axis")->check(CLI::Range(8, 400));
  c_ws->add_option("--section", ws_section, "a planar section: z=Z, x=X or y=Y [m]");
  c_ws->add_option("--out", ws_out, "CSV file for --section");
  c_ws->add_option("--contains", ws_contains, "X,Y,Z: is this point inside, and if not, why");
  c_ws->add_option("--n", ws_n, "volume grid cells per axis")->check(CLI::Range(8, 4096));

  std::string id_readings;
  CLI::App* c_id = sub("identify", "identify OB, OA (one reading) or all four parameters (several)");
  c_id->add_option("--readings", id_readings, "CSV with columns l1,l2,l3,l4,x,y,z,phi")->required();

  std::string demo_out = "out";
  CLI::App* c_demo = sub("demo", "the main job: the paper's robot, its initial reading, its service area");
  c_demo->add_option("--out", demo_out, "output folder")->capture_default_str();

  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      throw UsageError(e.what());
    }

    if (c_demo->parsed()) return run_demo(g, demo_out);

    const Robot r = load(g);

    if (c_robot->parsed()) {
      const VolumeResult vr = volume(r);
      emit(g, robot_json(r, vr), robot_text(r, vr));
      return 0;
    }

    if (c_ik->parsed()) {
      const Pose q{Vec3(parse_number("--x", ik_x), parse_number("--y", ik_y), parse_number("--z", ik_z)),
                   parse_number("--phi", ik_phi)};
      const Lengths l = inverse_kinematics(r, q);
      const auto vs = check_limits(r, q, l);
      const Singularity s = singularity(r, q);
      json j{{"l", l}, {"within_limits", vs.empty()}, {"violations", to_json(vs)}, {"singularity", to_json(s)},
             {"branch", branch_of(r, q) == Branch::working ? "working" : "mirror"}};
      std::string t = "l = " + lens(l) + " m\n";
      t += vs.empty() ? "within every limit\n" : "past limits:\n" + list_violations(vs, "  ");
      if (s.singular) t += fmt("singular pose (measure %.2e)\n", s.measure);
      emit(g, j, t);
      return 0;
    }

    if (c_fk->parsed()) {
      const Lengths l = to_lengths(parse_list("--l", fk_l, 4));
      const Branch b = fk_branch == "mirror" ? Branch::mirror : Branch::working;
      auto q = forward_kinematics(r, l, b);
      if (!q) throw RunError("fk: " + q.error().message);
      const auto vs = check_limits(r, *q, l);
      const Singularity s = singularity(r, *q);
      json j{{"x", q->p_OM.x()}, {"y", q->p_OM.y()}, {"z", q->p_OM.z()}, {"phi", q->phi}, {"branch", fk_branch},
             {"within_limits", vs.empty()}, {"violations", to_json(vs)}, {"singularity", to_json(s)}};
      std::string t = "M = " + vec(q->p_OM) + fmt(" m, phi = %.6f rad (%s branch)\n", q->phi, fk_branch.c_str());
      t += vs.empty() ? "within every limit\n" : "past limits:\n" + list_violations(vs, "  ");
      if (s.singular) t += fmt("singular pose (measure %.2e)\n", s.measure);
      emit(g, j, t);
      return 0;
    }

    if (c_pos->parsed()) {
      const Lengths l0 = to_lengths(parse_list("--from", pos_from, 4));
      const auto to = parse_list("--to", pos_to, 3);
      const Vec3 target(to[0], to[1], to[2]);
      auto q0 = forward_kinematics(r, l0);
      if (!q0) throw RunError("position: --from: " + q0.error().message);
      auto p = position(r, l0, target);
      if (!p) throw RunError("position: " + p.error().message);
      std::string reason;
      for (const auto& v : p->reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
      json j{{"reachable", p->reachable}, {"phi", p->pose.phi}, {"l", p->l}, {"reason", reason},
             {"reasons", to_json(p->reasons)}, {"nearest", to_json(p->nearest)}, {"cost", p->cost},
             {"configuration_for", p->reachable ? "target" : "nearest"}, {"start", {{"p_OM", to_json(q0->p_OM)}, {"phi", q0->phi}}}};
      if (!p->reachable) j["reason_phi"] = p->reason_phi;
      std::string t;
      if (p->reachable) {
        t = fmt("reachable: phi = %.6f rad, l = %s m, Phi = %.3e m^2\n", p->pose.phi, lens(p->l).c_str(), p->cost);
      } else {
        t = "not reachable" + fmt(" (at the closest tilt, phi = %.4f rad):\n", p->reason_phi) + list_violations(p->reasons, "  ");
        t += "nearest reachable point " + vec(p->nearest) + fmt(" m, %.1f mm away\n", (p->nearest - target).norm() * 1e3);
        t += fmt("there: phi = %.6f rad, l = %s m\n", p->pose.phi, lens(p->l).c_str());
      }
      emit(g, j, t);
      return 0;
    }

    if (c_ws->parsed()) {
      PhiChoice phi;
      if (!ws_phi.empty()) phi = parse_number("--phi", ws_phi);
      if (!ws_section.empty() && ws_out.empty()) throw UsageError("--section needs --out FILE");
      if (ws_section.empty() && !ws_out.empty()) throw UsageError("--out needs --section");
      char axis = 0;
      double value = 0;
      if (!ws_section.empty()) {
        if (ws_section.size() < 3 || ws_section[1] != '=' || std::string("xyz").find(ws_section[0]) == std::string::npos)
          throw UsageError("--section: expected z=Z, x=X or y=Y, got '" + ws_section + "'");
        axis = ws_section[0];
        value = parse_number("--section", ws_section.substr(2));
      }
      std::optional<Vec3> point;
      if (!ws_contains.empty()) {
        const auto p = parse_list("--contains", ws_contains, 3);
        point = Vec3(p[0], p[1], p[2]);
      }
      const VolumeResult vr = volume(r, phi, ws_n);
      json j{{"volume_m3", vr.volume}, {"error_estimate_m3", vr.error_estimate}, {"grid", vr.n},
             {"bounds", {{"min", to_json(vr.min)}, {"max", to_json(vr.max)}}},
             {"phi", phi ? json(*phi) : json(nullptr)}, {"phi_range", {r.phi_range.min, r.phi_range.max}}};
      std::string t = fmt("service area %s: %.5f m^3 (error estimate %.1e m^3)\n",
                          phi ? fmt("at phi = %.4f rad", *phi).c_str() : "over every tilt", vr.volume, vr.error_estimate);
      if (phi && !r.phi_range.contains(*phi))
        t += fmt("phi is outside the range link 4 allows, [%.4f, %.4f] rad\n", r.phi_range.min, r.phi_range.max);
      t += "bounds " + vec(vr.min) + " .. " + vec(vr.max) + " m\n";
      if (point) {
        const Membership m = classify(r, *point, phi);
        j["inside"] = m.inside;
        j["reasons"] = to_json(m.reasons);
        j["at_phi"] = m.phi;
        t += "point " + vec(*point) + (m.inside ? fmt(" is inside (at phi = %.4f rad)\n", m.phi)
                                                : fmt(" is outside; at the closest tilt, phi = %.4f rad:\n", m.phi) +
                                                      list_violations(m.reasons, "  "));
      }
      if (!ws_mesh.empty()) {
        const Mesh mesh = boundary_mesh(r, phi, ws_mesh_n, terminal_progress("mesh"));
        auto w = io::write_mesh(mesh, ws_mesh);
        if (!w) throw RunError(w.error().message);
        j["mesh"] = {{"file", ws_mesh}, {"vertices", mesh.vertices.size()}, {"triangles", mesh.triangles.size()}};
        t += fmt("mesh: %zu vertices, %zu triangles -> %s\n", mesh.vertices.size(), mesh.triangles.size(), ws_mesh.c_str());
      }
      if (axis) {
        const Section s = section(r, phi, axis, value);
        auto w = io::write_section_csv(s, ws_out);
        if (!w) throw RunError(w.error().message);
        size_t pts = 0;
        for (const auto& c : s.curves) pts += c.size();
        j["section"] = {{"file", ws_out}, {"axis", std::string(1, axis)}, {"value", value}, {"curves", s.curves.size()}, {"points", pts}};
        t += fmt("section %c = %.4f: %zu curve(s), %zu points -> %s\n", axis, value, s.curves.size(), pts, ws_out.c_str());
      }
      emit(g, j, t);
      return 0;
    }

    if (c_id->parsed()) {
      auto rd = io::load_readings(id_readings);
      if (!rd) throw RunError(rd.error().message);
      if (rd->size() == 1) {
        auto one = identify_one(rd->front(), r.spec.DK);
        if (!one) throw RunError("identify: " + one.error().message);
        auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
        json j{{"readings", 1}, {"OB", one->OB}, {"OA", one->OA}, {"OA_alternative", opt(one->OA_alternative)},
               {"DK_assumed", one->DK_assumed}, {"OK", opt(one->OK)}, {"OK_alternative", opt(one->OK_alternative)},
               {"note", "one reading fixes OB and OA; OK follows only for an assumed DK (the robot file's)"}};
        std::string t = fmt("from one reading: OB = %.4f m, OA = %.4f m\n", one->OB, one->OA);
        if (one->OA_alternative)
          t += fmt("  (link 1's equation has a second positive root, OA = %.4f m: one reading cannot tell)\n", *one->OA_alternative);
        t += one->OK ? fmt("with DK = %.4f m assumed: OK = %.4f m\n", one->DK_assumed, *one->OK)
                     : fmt("with DK = %.4f m assumed, link 4 cannot reach: no OK\n", one->DK_assumed);
        emit(g, j, t);
        return 0;
      }
      const Geometry g0{r.spec.OB, r.spec.OA, r.spec.OK, r.spec.DK};
      auto fit = fit_geometry(*rd, g0);
      if (!fit) throw RunError("identify: " + fit.error().message);
      json res = json::array();
      for (const auto& v : fit->residuals) res.push_back(v);
      json j{{"readings", rd->size()}, {"OB", fit->g.OB}, {"OA", fit->g.OA}, {"OK", fit->g.OK}, {"DK", fit->g.DK},
             {"stddev", {{"OB", fit->stddev[0]}, {"OA", fit->stddev[1]}, {"OK", fit->stddev[2]}, {"DK", fit->stddev[3]}}},
             {"residuals", res}, {"rms", fit->rms}, {"max_abs", fit->max_abs}, {"condition", fit->condition},
             {"iterations", fit->iterations}};
      std::string t = fmt("least squares over %zu readings (%d iterations):\n", rd->size(), fit->iterations);
      const char* names[4] = {"OB", "OA", "OK", "DK"};
      const double vals[4] = {fit->g.OB, fit->g.OA, fit->g.OK, fit->g.DK};
      for (int i = 0; i < 4; ++i) t += fmt("  %s = %.5f m  +- %.1e\n", names[i], vals[i], fit->stddev[i]);
      t += fmt("residuals: rms %.2e m, max %.2e m\n", fit->rms, fit->max_abs);
      emit(g, j, t);
      return 0;
    }
  } catch (const UsageError& e) {
    std::string msg = e.what();
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    std::cerr << "tripod: error: " << msg << "\n";
    return 2;
  } catch (const RunError& e) {
    std::cerr << "tripod: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "tripod: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
