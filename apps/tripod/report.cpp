// The visual report (report.hpp).
#include "report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "app.hpp"
#include "cli_util.hpp"
#include "host/station_log.hpp"
#include "host/telemetry.hpp"

namespace tripod::cli {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// seven significant digits: the page draws, it does not compute (times keep the CSV's nine, so that a
// duration reads the same as the planner's); NaN (a force with no pose) as null
json num(double v, int digits = 7) {
  if (!std::isfinite(v)) return nullptr;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

json column(const io::Table& t, const std::string& name) {
  const int i = t.index(name);
  json a = json::array();
  if (i < 0) return a;
  const int digits = name == "t" ? 9 : 7;
  for (double v : t.cols[i]) a.push_back(num(v, digits));
  return a;
}

json columns(const io::Table& t, const char* prefix, int n) {
  json a = json::array();
  for (int i = 1; i <= n; ++i) a.push_back(column(t, prefix + std::to_string(i)));
  return a;
}

json law_json(const std::string& name, const io::Table& t) {
  json j{{"name", name},
          {"t", column(t, "t")},
          {"l", columns(t, "l", 4)},
          {"dl", columns(t, "dl", 4)},
          {"p", json::array({column(t, "x"), column(t, "y"), column(t, "z")})},
          {"phi", column(t, "phi")},
          {"F", columns(t, "F", 4)}};
  if (t.index("yaw") >= 0) j["yaw"] = column(t, "yaw");  // the turntable's angle, where the run has it
  return j;
}

std::string read_file(const fs::path& p, size_t max_bytes = io::kMaxJsonBytes) {
  auto text = io::read_input(p.string(), max_bytes);
  if (!text) throw RunError(text.error().message);
  return std::move(*text);
}

// replaces the one occurrence of marker in page by text (the text is not scanned again)
void fill(std::string& page, const std::string& marker, const std::string& text) {
  const auto at = page.find(marker);
  if (at == std::string::npos || page.find(marker, at + marker.size()) != std::string::npos)
    throw RunError("report template: expected exactly one " + marker);
  page.replace(at, marker.size(), text);
}

// JSON inside <script>: '<' only occurs within its strings, where \u003c means the same
std::string json_safe(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) c == '<' ? o += "\\u003c" : o += c;
  return o;
}

// script text inside <script>: the HTML parser ends it at "</script" and changes state at "<!--" and
// "<script". In the bundle these occur only inside strings and regular expressions, where "\x3C" is "<".
std::string script_safe(const std::string& s) {
  auto at_word = [&](size_t i, const char* w) {
    for (size_t k = 0; w[k]; ++k)
      if (i + k >= s.size() || std::tolower(static_cast<unsigned char>(s[i + k])) != w[k]) return false;
    return true;
  };
  std::string o;
  o.reserve(s.size() + 64);
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<' && (at_word(i + 1, "!--") || at_word(i + 1, "script") || at_word(i + 1, "/script"))) o += "\\x3C";
    else o += s[i];
  }
  return o;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

const char* kClosedLoopColumns[] = {"t",          "program_l1", "program_l2", "program_l3", "program_l4",
                                    "measured_l1", "measured_l2", "measured_l3", "measured_l4"};

}  // namespace

std::string report_assets_dir() {
  if (const char* e = std::getenv("TRIPOD_REPORT_ASSETS"); e && *e) return e;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) return (exe.parent_path().parent_path() / "share" / "tripod" / "report").string();
  return "share/tripod/report";
}

namespace {

// a section CSV (curve,x,y,z): its plane, the coordinate that does not vary, and its curves
Section section_of(const io::Table& t, const std::string& path) {
  Section s;
  const int cx = t.index("x");
  for (int k = 0; k < 3; ++k)
    for (size_t row = 0; row < t.rows(); ++row)
      if (!std::isfinite(t.cols[cx + k][row]))
        throw RunError(path + ":" + std::to_string(row + 2) + ": " + "xyz"[k] + ": expected a finite number");
  int fixed = -1;
  for (int k = 0; k < 3; ++k) {
    const auto& c = t.cols[cx + k];
    const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
    if (*hi - *lo < 1e-9) fixed = k;
  }
  if (fixed < 0) throw RunError(path + ": no coordinate is constant: not a planar section");
  s.axis = "xyz"[fixed];
  s.value = t.cols[cx + fixed].front();
  const auto& curve = t.cols[t.index("curve")];
  for (size_t k = 0; k < t.rows(); ++k) {
    if (!(curve[k] >= 0 && curve[k] <= 100000 && curve[k] == std::floor(curve[k])))
      throw RunError(path + ":" + std::to_string(k + 2) + ": curve: expected a curve number 0, 1, ...");
    const size_t c = static_cast<size_t>(curve[k]);
    if (c >= s.curves.size()) s.curves.resize(c + 1);
    s.curves[c].emplace_back(t.cols[cx][k], t.cols[cx + 1][k], t.cols[cx + 2][k]);
  }
  return s;
}

// a CSV of the folder: a trajectory, the closed loop's table or a section; false for another kind
bool read_report_csv(const fs::path& f, ReportParts& p) {
  const std::string path = f.string();
  auto head = io::first_line(path);
  if (!head) throw RunError(head.error().message);
  const bool traj = *head == io::kTrajectoryHeader, loop = starts_with(*head, "t,program_l1,");
  const bool sect = *head == "curve,x,y,z";
  if (!traj && !loop && !sect) return false;
  auto t = io::read_table_csv(path);
  if (!t) throw RunError(t.error().message);
  if (traj || loop) {
    // times: finite and increasing, at least two of them
    const auto& ts = t->cols[0];
    if (ts.size() < 2) throw RunError(path + ": expected at least two rows (a start and an end)");
    for (size_t k = 0; k < ts.size(); ++k)
      if (!std::isfinite(ts[k]) || (k > 0 && !(ts[k] > ts[k - 1])))
        throw RunError(path + ":" + std::to_string(k + 2) + ": t: expected times that increase");
  }
  if (traj) {
    p.laws.emplace_back(f.stem().string(), std::move(*t));
  } else if (loop) {
    for (const char* c : kClosedLoopColumns)
      if (t->index(c) < 0) throw RunError(path + ": header lacks column '" + c + "'");
    if (p.closed_loop) throw RunError(path + ": a second closed-loop table (the first: " + p.closed_loop_label + ")");
    p.closed_loop = std::move(*t);
    p.closed_loop_label = f.stem().string();
  } else {
    p.sections.push_back(section_of(*t, path));
  }
  return true;
}

// run.json: the title, the command and the plans
void read_run_json(const fs::path& f, ReportParts& p) {
  const std::string path = f.string();
  json run;
  const std::string text = read_file(f);
  // (the parse recurses: a nesting deeper than the tool ever writes is refused before it)
  if (io::json_depth(text) > io::kMaxJsonDepth)
    throw RunError(path + ": nested deeper than " + std::to_string(io::kMaxJsonDepth) + " levels");
  try {
    run = json::parse(text);
  } catch (const json::parse_error& e) {
    throw RunError(path + ": not valid JSON (at byte " + std::to_string(e.byte) + ")");
  }
  if (!run.is_object()) throw RunError(path + ": expected a JSON object {title, command, plans}");
  if (run.contains("title") && run["title"].is_string()) p.title = run["title"];
  if (run.contains("command") && run["command"].is_string()) p.command = run["command"];
  if (run.contains("plans")) {
    if (!run["plans"].is_array()) throw RunError(path + ": plans: expected an array of plans");
    p.plans = run["plans"];
  }
}

// the folder's regular files, the laws in the demo's order first (its feasible case, then the paper's
// as written), then the others by name; what is not a regular file into `skipped`
std::vector<fs::path> report_files(const std::string& dir, std::vector<std::string>& skipped) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::error_code fe;
    if (e.is_regular_file(fe)) files.push_back(e.path());
    else if (!e.is_directory(fe)) skipped.push_back(e.path().filename().string() + " (not a regular file: not read)");
  }
  if (ec) throw RunError(dir + ": cannot list: " + ec.message());
  std::sort(files.begin(), files.end());
  const std::vector<std::string> order = {"link-sine",           "line-cubic",           "line-soft", "fastest",
                                          "as-written_link-sine", "as-written_line-cubic", "as-written_line-soft"};
  std::stable_sort(files.begin(), files.end(), [&](const fs::path& a, const fs::path& b) {
    auto rank = [&](const fs::path& f) {
      const auto it = std::find(order.begin(), order.end(), f.stem().string());
      return static_cast<int>(it - order.begin());
    };
    return rank(a) < rank(b);
  });
  return files;
}

}  // namespace

ReportParts report_parts_from_dir(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw RunError(dir + ": not a folder (expected a run's output folder, such as demo's out/)");
  ReportParts p;
  p.source = dir;
  std::vector<std::string> skipped;
  for (const fs::path& f : report_files(dir, skipped)) {
    const std::string name = f.filename().string(), path = f.string();
    if (f.extension() == ".csv") {
      if (!read_report_csv(f, p)) skipped.push_back(name);
    } else if (name == "service_area.ply") {
      auto m = io::read_mesh_ply(path);
      if (!m) throw RunError(m.error().message);
      p.mesh = std::move(*m);
    } else if (name == "run.json") {
      read_run_json(f, p);
    } else if (name == "summary.txt") {
      p.text = read_file(f);
    } else if (name != "report.html" && name != "robot.yaml") {
      skipped.push_back(name);
    }
  }
  if (p.laws.empty() && !p.closed_loop)
    throw RunError(dir + ": no trajectory CSV (header " + std::string(io::kTrajectoryHeader) +
                   ") and no closed-loop CSV (t,program_l1,...): nothing to plot");
  if (!skipped.empty()) {
    std::string s = "not shown (not a trajectory, closed-loop or section CSV):";
    for (const auto& k : skipped) s += " " + k;
    p.notes.push_back(s);
  }
  return p;
}

void complete_from_robot(const Robot& r, ReportParts& p) {
  if (p.sections.empty()) {
    p.sections.push_back(section(r, std::nullopt, 'z', 0.0));
    p.sections.push_back(section(r, std::nullopt, 'x', 0.0));
    p.notes.push_back("the sections z = 0 and x = 0 were computed from the robot file (the data had none)");
  }
  if (p.mesh.triangles.empty()) {
    p.mesh = boundary_mesh(r, std::nullopt, 40);
    p.notes.push_back("the service area's boundary was computed from the robot file (40-cell grid)");
  }
}

io::Table closed_loop_table(const std::vector<sim::SimRecord>& records) {
  io::Table tb;
  for (const char* c : kClosedLoopColumns) tb.names.push_back(c);
  tb.names.push_back("contour_error");
  tb.cols.assign(tb.names.size(), {});
  for (const auto& r : records) {
    tb.cols[0].push_back(r.t);
    for (int i = 0; i < 4; ++i) tb.cols[1 + i].push_back(r.program[i]), tb.cols[5 + i].push_back(r.measured[i]);
    tb.cols[9].push_back(r.contour_error);
  }
  return tb;
}

io::Table measured_table(const std::vector<sim::SimRecord>& records) {
  io::Table tb;
  std::string h = io::kTrajectoryHeader;
  for (size_t a = 0, b; a <= h.size(); a = b + 1) {
    b = h.find(',', a);
    if (b == std::string::npos) b = h.size();
    tb.names.push_back(h.substr(a, b - a));
  }
  tb.names.push_back("yaw");  // beyond the trajectory columns: the turntable's angle
  tb.cols.assign(tb.names.size(), {});
  for (const auto& r : records) {
    tb.cols[17].push_back(r.yaw);
    const double row[17] = {r.t,        r.measured[0], r.measured[1], r.measured[2], r.measured[3], r.rates[0],
                            r.rates[1], r.rates[2],    r.rates[3],    r.actual.x(),  r.actual.y(),  r.actual.z(),
                            r.phi,      r.force[0],    r.force[1],    r.force[2],    r.force[3]};
    for (int j = 0; j < 17; ++j) tb.cols[j].push_back(row[j]);
  }
  return tb;
}

// A move of a station's log: its program as the DCU ran it (the telemetry's reference lengths, and
// their rates by differences of the 10 ms samples) and its measured lengths (means over 10 ms; rates and
// forces not measured), the contour error against the path the references trace, and its plan's verdict
// where the log has its preview.
namespace {

// --move N of the log, or its last move with telemetry
const host::LogMove& log_move(const host::LogSummary& s, const std::string& file, const std::string& move) {
  const host::LogMove* m = nullptr;
  if (!move.empty()) {
    const double n = parse_number("--move", move);
    for (const auto& x : s.moves)
      if (double(x.id) == n) m = &x;
    if (!m) throw UsageError("--move: no move " + move + " in " + file + fmt(" (it has %zu)", s.moves.size()));
  } else {
    for (const auto& x : s.moves)
      if (x.kind != "jog" && x.first_seq) m = &x;
    if (!m) throw RunError("report --from-log: " + file + " has no move with telemetry");
  }
  return *m;
}

// a move's telemetry as the report's records: what was measured, and the program its references trace
// (with its rates by differences), and each measured point's contour error against that path
struct LogRecords {
  std::vector<sim::SimRecord> meas, prog;
  double cmax = 0, crms = 0;
};

LogRecords log_records(const Robot& r, const std::vector<host::LogSample>& rows, uint64_t t0) {
  const double rate = 1000;  // the DCU's ticks [Hz] (its WELCOME's; the log's samples carry ticks)
  LogRecords lr;
  auto& meas = lr.meas;
  auto& prog = lr.prog;
  std::vector<Vec3> ref_points;
  std::vector<double> ref_t;
  for (const auto& row : rows) {
    sim::SimRecord a, b;
    a.t = b.t = (double(row.m.tick) - double(t0)) / rate;
    for (int i = 0; i < 4; ++i) a.measured[i] = row.m.measured[i], a.program[i] = b.program[i] = b.measured[i] = row.m.reference[i];
    auto qa = forward_kinematics(r, a.measured);
    auto qb = forward_kinematics(r, b.measured);
    if (!qa || !qb) continue;
    a.actual = qa->p_OM, a.phi = qa->phi, a.planned = qb->p_OM;
    b.actual = b.planned = qb->p_OM, b.phi = qb->phi;
    a.yaw = b.yaw = row.m.turntable, a.status = b.status = row.m.status;
    for (int i = 0; i < 4; ++i) a.rates[i] = a.force[i] = b.force[i] = std::nan("");
    meas.push_back(a), prog.push_back(b);
    ref_points.push_back(qb->p_OM), ref_t.push_back(b.t);
  }
  if (meas.size() < 2) throw RunError("report --from-log: the move's samples have no pose (lengths that cannot be assembled)");
  // the program's rates: differences of its reference lengths (centred inside, one-sided at the ends)
  for (size_t k = 0; k < prog.size(); ++k) {
    const size_t a = k ? k - 1 : k, b = k + 1 < prog.size() ? k + 1 : k;
    for (int i = 0; i < 4; ++i)
      prog[k].rates[i] = prog[b].t > prog[a].t ? (prog[b].program[i] - prog[a].program[i]) / (prog[b].t - prog[a].t) : 0.0;
  }
  // the contour error: the measured point's distance from the path the references trace
  const double T = ref_t.back() - ref_t.front();
  const host::PathMeter path(
      [&](double t) {
        const double tt = ref_t.front() + t;
        const size_t k = size_t(std::upper_bound(ref_t.begin(), ref_t.end(), tt) - ref_t.begin());
        if (k == 0) return ref_points.front();
        if (k >= ref_t.size()) return ref_points.back();
        const double w = (tt - ref_t[k - 1]) / std::max(1e-12, ref_t[k] - ref_t[k - 1]);
        return Vec3(ref_points[k - 1] + w * (ref_points[k] - ref_points[k - 1]));
      },
      T, int(std::min<size_t>(20000, ref_points.size() * 4)));
  double csum = 0;
  for (auto& a : meas) {
    a.contour_error = path.distance(a.actual, a.t - ref_t.front());
    lr.cmax = std::max(lr.cmax, a.contour_error), csum += a.contour_error * a.contour_error;
  }
  lr.crms = std::sqrt(csum / double(meas.size()));
  return lr;
}

std::string log_move_text(const host::LogMove& m, size_t samples, const LogRecords& lr) {
  const json mj = m.json.empty() ? json::object() : json::parse(m.json, nullptr, false);
  std::string t = fmt("move %lld (%s): %s, %zu telemetry samples\n", (long long)m.id, m.kind.c_str(), m.ended ? m.outcome.c_str() : "not ended (the log stops mid-move)",
                      samples);
  if (mj.is_object() && mj.contains("final_error")) t += fmt("  final error %.3f mm\n", mj["final_error"].get<double>() * 1e3);
  if (mj.is_object() && mj.contains("retargets") && !mj["retargets"].empty()) t += fmt("  re-targeted %zu times\n", mj["retargets"].size());
  t += fmt("  contour error against the path the references trace: max %.3f mm, RMS %.3f mm\n", lr.cmax * 1e3, lr.crms * 1e3);
  return t;
}

}  // namespace

int run_report_from_log(const Globals& g, const std::string& file, const std::string& move, std::string out) {
  require_report_assets();
  const Robot r = load(g);
  auto s = host::read_log(file);
  if (!s) throw RunError("report --from-log: " + s.error().message);
  const host::LogMove& m = log_move(*s, file, move);
  auto rows = host::read_log_samples(file, m.first_seq, m.last_seq ? m.last_seq : UINT32_MAX);
  if (!rows) throw RunError("report --from-log: " + rows.error().message);
  if (rows->size() < 2) throw RunError(fmt("report --from-log: move %lld has %zu telemetry samples in %s: nothing to plot", (long long)m.id, rows->size(), file.c_str()));
  const LogRecords lr = log_records(r, *rows, m.start_tick ? m.start_tick : rows->front().m.tick);
  ReportParts rp;
  rp.title = fmt("tripod report --from-log: move %lld of %s", (long long)m.id, std::filesystem::path(file).filename().c_str());
  rp.source = g.command_line;
  const std::string pname = "program (from the log)";
  rp.laws.emplace_back(pname, measured_table(lr.prog));
  rp.laws.emplace_back("measured (telemetry)", measured_table(lr.meas));
  rp.closed_loop = closed_loop_table(lr.meas);
  rp.closed_loop_label = "move " + std::to_string(m.id);
  rp.plans = json::array();
  if (auto it = s->previews.find(m.preview); it != s->previews.end()) {
    const json pv = json::parse(it->second, nullptr, false);
    if (pv.is_object() && pv.contains("plan")) {
      json pl = pv["plan"];
      pl["law"] = pname;
      rp.plans.push_back(pl);
    }
  }
  const std::string t = log_move_text(m, rows->size(), lr);
  rp.text = t;
  rp.notes.push_back("from a station's log: the program is the DCU's reference lengths in its telemetry (rates by differences of its 10 ms samples); "
                     "the measured lengths are means over 10 ms; rod rates and forces are not measured");
  complete_from_robot(r, rp);
  if (out.empty()) {
    std::filesystem::path p(file);
    out = (p.parent_path() / (p.stem().string() + "-move" + std::to_string(m.id) + ".html")).string();
  }
  write_report(r, rp, out);
  emit(g, json{{"report", out}, {"log", file}, {"move", m.id}, {"samples", rows->size()}, {"contour_max", lr.cmax}}, "report -> " + out + "\n" + t);
  return 0;
}

int run_report(const Globals& g, bool config_given, const std::string& dir, std::string out) {
  require_report_assets();
  ReportParts p = report_parts_from_dir(dir);
  Globals gr = g;
  const fs::path own = fs::path(dir) / "robot.yaml";
  if (!config_given && fs::exists(own)) gr.config = own.string();
  const Robot r = load(gr);
  if (out.empty()) out = (fs::path(dir) / "report.html").string();
  if (p.title.empty()) p.title = "tripod report: " + dir;
  p.source = (p.command.empty() ? "" : "`" + p.command + "`, ") + "tripod report --from " + dir + " (robot " + gr.config + ")";
  complete_from_robot(r, p);
  write_report(r, p, out);
  json laws = json::array();
  for (const auto& l : p.laws) laws.push_back(l.first);
  emit(g, json{{"report", out}, {"laws", laws}, {"closed_loop", p.closed_loop ? json(p.closed_loop_label) : json(nullptr)},
               {"notes", p.notes}},
       "report -> " + out + "\n");
  return 0;
}

void require_report_assets() {
  const fs::path assets = report_assets_dir();
  for (const char* f : {"template.html", "report.js", "report.css"})
    if (!fs::exists(assets / f))
      throw RunError("report: " + (assets / f).string() +
                     " is missing: build the project (scripts/build.sh) after scripts/install-deps.sh, which installs the web packages");
}

void write_report(const Robot& r, const ReportParts& p, const std::string& file, const VolumeResult* vr_given) {
  require_report_assets();
  const fs::path assets = report_assets_dir();
  const VolumeResult vr = vr_given ? *vr_given : volume(r);
  json sections = json::array();
  for (const auto& s : p.sections) {
    json curves = json::array();
    for (const auto& c : s.curves) {
      json x = json::array(), y = json::array(), z = json::array();
      for (const auto& q : c) x.push_back(num(q.x())), y.push_back(num(q.y())), z.push_back(num(q.z()));
      curves.push_back({x, y, z});
    }
    sections.push_back({{"axis", std::string(1, s.axis)}, {"value", s.value}, {"curves", curves}});
  }
  json v = json::array(), f = json::array();
  for (const auto& q : p.mesh.vertices) v.push_back(num(q.x())), v.push_back(num(q.y())), v.push_back(num(q.z()));
  for (const auto& t : p.mesh.triangles) f.push_back(t[0]), f.push_back(t[1]), f.push_back(t[2]);
  json laws = json::array();
  for (const auto& [name, t] : p.laws) laws.push_back(law_json(name, t));
  json loop = nullptr;
  if (p.closed_loop)
    loop = {{"label", p.closed_loop_label},
            {"t", column(*p.closed_loop, "t")},
            {"program", columns(*p.closed_loop, "program_l", 4)},
            {"measured", columns(*p.closed_loop, "measured_l", 4)},
            {"contour_error", column(*p.closed_loop, "contour_error")}};
  char when[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  const json data{{"title", p.title},   {"source", p.source},        {"generated", when},
                  {"robot", robot_json(r, vr)}, {"sections", sections}, {"mesh", {{"v", v}, {"f", f}}},
                  {"laws", laws},       {"closed_loop", loop},        {"plans", p.plans},
                  {"text", p.text},     {"notes", p.notes}};
  std::string page = read_file(assets / "template.html");
  fill(page, "{{TITLE}}", html_escape(p.title));
  fill(page, "/*{{STYLE}}*/", read_file(assets / "report.css"));
  fill(page, "{{DATA}}", json_safe(data.dump(-1, ' ', false, json::error_handler_t::replace)));
  fill(page, "/*{{SCRIPT}}*/", script_safe(read_file(assets / "report.js")));
  if (auto w = io::write_output(file, page); !w) throw RunError(w.error().message);
}

}  // namespace tripod::cli
