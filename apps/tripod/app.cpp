// The tool's shared pieces (app.hpp).
#include "app.hpp"

#include <unistd.h>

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
#include "sim/closed_loop.hpp"
#include "tripod/identify.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/planner.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

#include "host/dcu_config.hpp"

namespace tripod::cli {

using nlohmann::json;

std::vector<std::string> default_robot_file_candidates() {
  std::vector<std::string> c;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml"};
  const std::filesystem::path prefix = exe.parent_path().parent_path();
  c.push_back((prefix / "share" / "tripod" / "config" / "paper.yaml").lexically_normal().string());
  // the source tree's only for the tool in its own build tree (bin/ of TRIPOD_BINARY_DIR): an installed
  // or copied tool does not read a source tree that happens to be where it was built
  if (std::filesystem::equivalent(prefix, TRIPOD_BINARY_DIR, ec)) c.push_back(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  return c;
}

std::string default_robot_file() {
  for (const auto& f : default_robot_file_candidates()) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(f, ec)) return f;
  }
  return {};
}

Robot load(const Globals& g) {
  if (g.config.empty()) {
    std::string where;
    for (const auto& f : default_robot_file_candidates()) where += (where.empty() ? "" : " nor ") + f;
    throw RunError("no robot file: give --config FILE (the default robot file is not at " + where + ")");
  }
  auto r = io::load_robot(g.config);
  if (!r) throw RunError(r.error().message);
  // its DCU settings make a configuration a DCU takes (the one place that makes it: host::dcu_contents)
  if (auto d = host::dcu_contents(*r); !d) throw RunError(g.config + ": " + d.error().message);
  if (!g.no_hinge_limits) return *r;
  RobotSpec s = r->spec;
  s.hinge_limits = false;
  auto r2 = make_robot(s);
  if (!r2) throw RunError(g.config + ": " + r2.error().message);
  return *r2;
}

void emit(const Globals& g, const json& j, const std::string& text) {
  // (bytes that are not UTF-8, from a file's strings, printed as U+FFFD rather than failing)
  if (g.json) std::cout << j.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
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

// --T SECONDS|auto: nullopt for auto; the fastest law takes none (it finds its own)
std::optional<double> parse_duration(const std::string& text, Law law) {
  if (text == "auto") return std::nullopt;
  if (law == Law::fastest) throw UsageError("--T: the fastest law finds its own duration (the time-optimal one): leave --T out");
  const double T = parse_number("--T", text);
  if (!(T >= kMinDuration && T <= kMaxDuration)) throw UsageError("--T: expected a duration in [1e-3, 1e4] s or auto");
  return T;
}

// --payload KG, none when not given
double parse_hold_fraction(const std::string& text, bool hold_forces) {
  if (!hold_forces) throw UsageError("--hold-fraction needs --hold-forces");
  const double f = parse_number("--hold-fraction", text);
  if (!(f > 0 && f <= 1)) throw UsageError("--hold-fraction: expected a fraction in (0, 1]");
  return f;
}

double parse_payload(const std::string& text) {
  if (text.empty()) return 0;
  const double m = parse_number("--payload", text);
  if (auto ok = check_payload(m, "--payload"); !ok) throw UsageError(ok.error().message);
  return m;
}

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

// ---- plan ------------------------------------------------------------------------------------------
json plan_json(const Plan& p) {
  const Analysis& a = p.analysis;
  json times = json::array();
  for (const auto& t : a.change_times) times.push_back(t);
  std::string reason;
  for (const auto& v : p.positioning.reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
  const Certificate& c = p.certificate;
  json cert{{"verdict", verdict_name(c.verdict)}, {"sub_intervals", c.intervals}, {"first_look", c.natural}, {"message", describe(c)}};
  if (c.verdict == Certificate::Verdict::infeasible)
    cert.update({{"kind", kind_name(c.kind)}, {"link", c.link}, {"t", c.t}, {"amount", c.amount}});
  if (c.verdict == Certificate::Verdict::undecided)
    cert.update({{"kind", kind_name(c.kind)}, {"link", c.link}, {"t", c.t}, {"t_end", c.t_end}});
  const bool found = p.verdict != Plan::Verdict::no_duration;
  json j{{"law", law_name(p.law)},
         {"verdict", verdict_name(p.verdict)},
         {"reasons", p.reasons},
         {"feasible", a.feasible},
         {"certificate", cert},
         {"violations", to_json(a.violations)},
         {"T", found ? json(p.T) : json(nullptr)},
         {"T_auto", p.T_auto},
         {"least_T", p.least_T ? json(*p.least_T) : json(nullptr)},
         {"least_T_note", p.least_T_note},
         {"rod_travel", a.rod_travel},
         {"total_travel", a.total_travel},
         {"sign_changes", a.sign_changes},
         {"sign_change_times", times},
         {"peak_speed", a.peak_speed},
         {"peak_force", a.peak_force},
         {"path_length", a.path_length},
         {"samples", a.samples},
         {"target_reachable", p.target_reachable},
         {"target_reason", p.positioning.force_limited && reason.empty()
                               ? "every reachable tilt there overloads a link at rest (--hold-forces)" : reason},
         {"force_limited", p.positioning.force_limited},
         {"end", {{"p_OM", to_json(p.qk.p_OM)}, {"phi", p.qk.phi}, {"l", p.lk}}},
         {"final", {{"l", a.final.l}, {"p_OM", to_json(a.final.q.p_OM)}, {"phi", a.final.q.phi}, {"F", a.final_force}}}};
  if (p.law == Law::line_cubic || p.law == Law::line_soft) {
    j["mu"] = p.mu_defined ? json(p.mu) : json(nullptr);
    if (p.angles)
      j["angles"] = {{"beta", p.angles->beta}, {"gamma", p.angles->gamma}, {"alpha", p.angles->alpha}, {"delta", p.angles->delta},
                     {"predicted_sign_changes_links_2_3", {p.angles->predicted_changes[1], p.angles->predicted_changes[2]}},
                     {"predicted_path_length_links_2_3", p.angles->predicted_path_length},
                     {"eq10_max_mismatch", a.max_eq10_mismatch}};
  }
  if (!found) {
    // no duration: why, and which slow move the figures and violations above are of
    j["reason"] = p.least_T_note;
    j["analysed_T"] = p.T;
    j["analysed_law"] = law_name(p.law == Law::fastest ? Law::link_sine : p.law);
  }
  if (p.topp)
    j["fastest"] = {{"T", p.topp->T}, {"lower_bound_path", p.topp->T_lower_path}, {"lower_bound_any", p.topp->T_lower_any},
                    {"gap_to_lower_bound_any", p.topp->T / p.topp->T_lower_any - 1}, {"grid", p.topp->grid}};
  return j;
}

std::string plan_text(const Plan& p) {
  const Analysis& a = p.analysis;
  const bool found = p.verdict != Plan::Verdict::no_duration;
  // the first line ends on the verdict's word
  std::string t = found ? fmt("%s: T = %.3f s%s, %s\n", law_name(p.law), p.T, p.T_auto ? " (least feasible)" : "", verdict_name(p.verdict))
                        : fmt("%s: %s, %s; the figures below are of a %.0f s %s move along the same path\n", law_name(p.law),
                              verdict_name(p.verdict), p.least_T_note.c_str(), p.T, law_name(p.law == Law::fastest ? Law::link_sine : p.law));
  if (p.positioning.force_limited)
    t += "  every reachable tilt at the end overloads a link at rest: eq. 4's tilt kept, the forces will show it\n";
  else if (!p.target_reachable)
    t += "  target not reachable; planned to the nearest point " + vec(p.qk.p_OM) + " m\n";
  t += fmt("  rod travel   %.4f %.4f %.4f %.4f m (total %.4f m)\n", a.rod_travel[0], a.rod_travel[1], a.rod_travel[2],
           a.rod_travel[3], a.total_travel);
  t += fmt("  sign changes %d %d %d %d\n", a.sign_changes[0], a.sign_changes[1], a.sign_changes[2], a.sign_changes[3]);
  t += fmt("  peak speed   %.4f %.4f %.4f %.4f m/s\n", a.peak_speed[0], a.peak_speed[1], a.peak_speed[2], a.peak_speed[3]);
  t += fmt("  peak force   %.0f %.0f %.0f %.0f N\n", a.peak_force[0], a.peak_force[1], a.peak_force[2], a.peak_force[3]);
  if (found) t += p.least_T ? fmt("  least feasible T %.3f s\n", *p.least_T) : "  least feasible T: " + p.least_T_note + "\n";
  if (found) t += "  " + describe(p.certificate) + "\n";
  for (const auto& v : a.violations) t += "  " + describe(v) + "\n";
  return t;
}

// ---- demo (the main job) ---------------------------------------------------------------------------

}  // namespace tripod::cli
