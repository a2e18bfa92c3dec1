// tripod identify: the geometry (OB, OA from one reading; all four parameters from several), or with
// --masses the masses of eq. 3 from telemetry, or the move that makes them observable (--design).
#include "commands.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>

#include "host/station_log.hpp"
#include "tripod/identify.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/masses.hpp"

namespace tripod::cli {

namespace {

using nlohmann::json;

json kg(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json mass_json(const MassValue& m) {
  return json{{"observable", m.observable}, {"value", kg(m.value)}, {"stddev", kg(m.stddev)}, {"stddev_fit", kg(m.stddev_fit)},
              {"lo", kg(m.lo)}, {"hi", kg(m.hi)}, {"why", m.why}};
}

struct IdentifyArgs {
  std::string readings, from, move, payload_range, mA_range, cycles, out;
  bool masses = false, design = false;
};

// ---- the geometry ------------------------------------------------------------------------------

int identify_one_reading(const Globals& g, const Robot& r, const Reading& reading) {
  auto one = identify_one(reading, r.spec.DK);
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

int identify_geometry(const Globals& g, const Robot& r, const IdentifyArgs& a) {
  if (a.readings.empty()) throw UsageError("identify: give --readings FILE (the geometry) or --masses (the masses)");
  if (!a.from.empty() || !a.move.empty() || a.design || !a.payload_range.empty() || !a.mA_range.empty() || !a.cycles.empty())
    throw UsageError("identify: --from, --move, --design, --payload-range, --m-A-range and --cycles go with --masses");
  if (!a.out.empty() && a.out == g.config) throw UsageError("identify: --out names the robot file itself: write a new one");
  auto rd = io::load_readings(a.readings);
  if (!rd) throw RunError(rd.error().message);
  if (rd->size() == 1) {
    if (!a.out.empty()) throw UsageError("identify: --out needs several readings (one fixes OB and OA only)");
    return identify_one_reading(g, r, rd->front());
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
  if (!a.out.empty()) {
    write_robot_file(g.config, a.out, "tripod identify --readings " + a.readings, [&](YAML::Node& root) {
      for (int i = 0; i < 4; ++i) root["geometry"][names[i]] = vals[i];
    });
    j["robot_file"] = a.out;
    t += "wrote " + a.out + "\n";
  }
  emit(g, j, t);
  return 0;
}

// ---- the masses' identification move (--design) -------------------------------------------------

std::array<double, 2> mass_range(const std::string& name, const std::string& v, double dflt) {
  if (v.empty()) return std::array<double, 2>{dflt, dflt};
  const auto p = parse_list(name, v, 2);
  if (!(p[0] >= 0 && p[1] >= p[0] && p[1] <= 1000)) throw UsageError(name + ": expected LO,HI [kg], 0 <= LO <= HI <= 1000, got '" + v + "'");
  return std::array<double, 2>{p[0], p[1]};
}

json prediction_json(const MassPrediction& p) {
  return json{{"stddev_gripper", kg(p.stddev_M)}, {"stddev_m_A", kg(p.stddev_A)}, {"condition", kg(p.condition)},
              {"observable_gripper", p.observable_M}, {"observable_m_A", p.observable_A}};
}

struct DesignAnswer {
  const Robot& r;
  const MassDesign& d;
  std::array<double, 2> pg, pa;
};

json design_json(const DesignAnswer& a) {
  const MassDesign& d = a.d;
  auto end_json = [](const Lengths& l, const Pose& q) { return json{{"l", l}, {"p_OM", to_json(q.p_OM)}, {"phi", q.phi}}; };
  return {{"start", end_json(d.start, d.q_start)}, {"end", end_json(d.end, d.q_end)}, {"T_out", d.T_out}, {"T_back", d.T_back},
          {"cycles", d.cycles}, {"duration", d.cycles * (d.T_out + d.T_back)}, {"payload_range", a.pg}, {"m_A_range", a.pa},
          {"prediction", prediction_json(d.prediction)}, {"one_cycle", prediction_json(d.one_cycle)},
          {"candidates_scored", d.evaluated}, {"certified", d.certified}};
}

std::string design_text(const DesignAnswer& a) {
  const MassDesign& d = a.d;
  const RobotSpec& s = a.r.spec;
  const auto &pg = a.pg, &pa = a.pa;
  const double per_cycle = d.T_out + d.T_back;
  auto csv = [](const Lengths& l) { return fmt("%.5f,%.5f,%.5f,%.5f", l[0], l[1], l[2], l[3]); };
  const std::string A = csv(d.start), B = csv(d.end);
  const bool box = pg[0] < pg[1] || pa[0] < pa[1];
  std::string t = box ? fmt("designed identification move, feasible for m_G %g..%g kg and m_A %g..%g kg (each leg certified at the four corners):\n",
                            pg[0], pg[1], pa[0], pa[1])
                      : fmt("designed identification move, feasible for m_G %g kg and m_A %g kg (each leg certified):\n", pg[0], pa[0]);
  t += "  A: l = " + lens(d.start) + " m, M = " + vec(d.q_start.p_OM) + fmt(" m, phi = %.4f rad\n", d.q_start.phi);
  t += "  B: l = " + lens(d.end) + " m, M = " + vec(d.q_end.p_OM) + fmt(" m, phi = %.4f rad\n", d.q_end.phi);
  t += fmt("  A -> B in %.3f s, back in %.3f s (link-sine), %d cycles: %.1f min of moving\n", d.T_out, d.T_back, d.cycles, d.cycles * per_cycle / 60);
  auto pred = [&](const MassPrediction& p) {
    return fmt("m + m_G +- %.3f kg, m_A +- %.3f kg, conditioning %.3g", p.stddev_M, p.stddev_A, p.condition);
  };
  t += fmt("  predicted at the robot file's masses (%g + %g kg at M, %g kg at A), from the duties' noise alone (the model's own error, "
           "%g %% of m_A, comes on top):\n", s.m, s.m_G, s.m_A, 100 * MassOptions{}.model_error_A);
  t += "    one cycle: " + pred(d.one_cycle) + "\n    all " + std::to_string(d.cycles) + ": " + pred(d.prediction) + "\n";
  t += "  to run it through the station, then identify from its log:\n";
  t += "    tripod move --lengths " + A + " --yes\n";
  t += fmt("    %d times: tripod move --lengths %s --T %.3f --yes; tripod move --lengths %s --T %.3f --yes\n", d.cycles, B.c_str(), d.T_out,
           A.c_str(), d.T_back);
  t += "    tripod identify --masses --from LOG\n";
  return t;
}

int design_masses(const Globals& g, const Robot& r, const IdentifyArgs& a) {
  MassDesignOptions o;
  const auto pg = mass_range("--payload-range", a.payload_range, r.spec.m_G), pa = mass_range("--m-A-range", a.mA_range, r.spec.m_A);
  if (!(pa[0] > 0)) throw UsageError("--m-A-range: m_A must be above 0 kg");
  o.payload_min = pg[0], o.payload_max = pg[1], o.m_A_min = pa[0], o.m_A_max = pa[1];
  if (!a.cycles.empty()) {
    const double n = parse_number("--cycles", a.cycles);
    if (!(n >= 1 && n <= 1000 && n == std::floor(n))) throw UsageError("--cycles: expected a whole number in [1, 1000], got '" + a.cycles + "'");
    o.max_cycles = static_cast<int>(n), o.target_relative_error = 1e-9;  // (exactly n)
  }
  auto d = design_mass_move(r, o);
  if (!d) throw RunError("identify --masses --design: " + d.error().message);
  const DesignAnswer ans{r, *d, pg, pa};
  emit(g, design_json(ans), design_text(ans));
  return 0;
}

// ---- the telemetry the masses are identified from ----------------------------------------------

struct Telemetry {
  std::map<double, DriveSample> by_time;  //!< in time order, each sample once
  std::string source;
};

// --move N, N,M,... or N-M: the move numbers
std::vector<int64_t> parse_moves(const std::string& text) {
  std::vector<int64_t> ids;
  size_t at = 0;
  while (at <= text.size()) {
    const size_t comma = std::min(text.find(',', at), text.size());
    const std::string part = text.substr(at, comma - at);
    const size_t dash = part.find('-', 1);
    const double a = parse_number("--move", dash == std::string::npos ? part : part.substr(0, dash));
    const double b = dash == std::string::npos ? a : parse_number("--move", part.substr(dash + 1));
    if (!(a >= 1 && b >= a && a == std::floor(a) && b == std::floor(b) && b - a < 100000))
      throw UsageError("--move: expected N, N,M,... or N-M (moves from 1), got '" + text + "'");
    for (double k = a; k <= b; ++k) ids.push_back(static_cast<int64_t>(k));
    at = comma + 1;
  }
  return ids;
}

// a station's log (SQLite): every sample, or those of the moves asked for
Telemetry telemetry_from_log(const std::string& path, const std::string& moves, double rate) {
  auto s = host::read_log(path);
  if (!s) throw RunError("identify --masses: " + s.error().message);
  Telemetry tm;
  std::vector<std::pair<uint32_t, uint32_t>> spans;
  if (moves.empty()) {
    spans.push_back({0, UINT32_MAX});
    tm.source = fmt("every sample of %s (%zu moves)", path.c_str(), s->moves.size());
  } else {
    const std::vector<int64_t> ids = parse_moves(moves);
    for (const int64_t id : ids) {
      const host::LogMove* m = nullptr;
      for (const auto& x : s->moves)
        if (x.id == id) m = &x;
      if (!m) throw UsageError(fmt("--move: no move %lld in %s (it has %zu)", static_cast<long long>(id), path.c_str(), s->moves.size()));
      if (!m->first_seq) throw UsageError(fmt("--move: move %lld of %s has no telemetry", static_cast<long long>(id), path.c_str()));
      spans.push_back({m->first_seq, m->last_seq ? m->last_seq : UINT32_MAX});
    }
    tm.source = fmt("move%s %s of %s", ids.size() > 1 ? "s" : "", moves.c_str(), path.c_str());
  }
  for (const auto& [first, last] : spans) {
    auto rows = host::read_log_samples(path, first, last);
    if (!rows) throw RunError("identify --masses: " + rows.error().message);
    for (const auto& row : *rows) {
      DriveSample x;
      x.t = double(row.m.tick) / rate;
      for (int i = 0; i < 4; ++i) x.l[i] = row.m.measured[i], x.duty[i] = row.m.duty[i], x.reference[i] = row.m.reference[i];
      tm.by_time[x.t] = x;
    }
  }
  return tm;
}

// (tripod log export adds the status in words, the one column that is not a number: left out)
std::string without_status_words(const std::string& text) {
  const std::string words = ",status_words";
  const std::string header = text.substr(0, text.find('\n'));
  if (header.size() < words.size() || header.compare(header.size() - words.size(), words.size(), words) != 0) return text;
  std::string kept;
  kept.reserve(text.size());
  for (size_t at = 0; at < text.size();) {
    const size_t end = std::min(text.find('\n', at), text.size());
    const std::string ln = text.substr(at, end - at);
    const size_t comma = ln.rfind(',');
    kept += comma == std::string::npos ? ln : ln.substr(0, comma);
    kept += '\n';
    at = end + 1;
  }
  return kept;
}

// a telemetry CSV (tripod run/simulate --telemetry, tripod log export)
Telemetry telemetry_from_csv(const std::string& path, double rate) {
  auto read = io::read_input(path, io::kMaxTableBytes);
  if (!read) throw RunError("identify --masses: " + read.error().message);
  auto tab = io::parse_table_csv(without_status_words(read.value()), path);
  if (!tab) throw RunError("identify --masses: " + tab.error().message);
  auto col = [&](const std::string& name, bool needed) {
    const int k = tab->index(name);
    if (k < 0 && needed)
      throw RunError("identify --masses: " + path + ": no column " + name + " (expected a telemetry CSV: tripod run or simulate --telemetry, tripod log export)");
    return k;
  };
  const int kt = col("tick", false) >= 0 ? col("tick", false) : col("t", true);
  const double per = tab->index("tick") >= 0 ? 1 / rate : 1;
  int kl[4], ku[4], kr[4];
  for (int i = 0; i < 4; ++i) {
    const std::string n = std::to_string(i + 1);
    kl[i] = col("measured_l" + n, true), ku[i] = col("duty" + n, true), kr[i] = col("reference_l" + n, false);
  }
  Telemetry tm;
  for (size_t row = 0; row < tab->rows(); ++row) {
    DriveSample x;
    x.t = tab->cols[kt][row] * per;
    for (int i = 0; i < 4; ++i) {
      x.l[i] = tab->cols[kl[i]][row], x.duty[i] = tab->cols[ku[i]][row];
      x.reference[i] = kr[i] >= 0 ? tab->cols[kr[i]][row] : 0.0;
    }
    if (!std::isfinite(x.t)) throw RunError(fmt("identify --masses: %s: row %zu: its time is not a number", path.c_str(), row + 1));
    tm.by_time[x.t] = x;
  }
  tm.source = path;
  return tm;
}

// ---- the masses from telemetry (--from) ----------------------------------------------------------

json estimate_json(const Robot& r, const MassEstimate& e, size_t samples, const std::string& source) {
  json rods = json::array();
  for (int i = 0; i < 4; ++i)
    rods.push_back({{"link", i + 1}, {"windows", e.windows[i]}, {"against_load", e.informative[i]}, {"with_load", e.helped[i]},
                    {"used", e.used[i]}, {"rms", e.rms[i]}});
  return {{"source", source}, {"samples", samples}, {"samples_with_pose", e.samples},
          {"gripper", mass_json(e.gripper)}, {"payload", mass_json(e.payload)}, {"m_A", mass_json(e.base)},
          {"m", r.spec.m}, {"z", MassOptions{}.z}, {"correlation", e.correlation}, {"condition", kg(e.condition)},
          {"lag", e.lag}, {"rods", rods}};
}

std::string estimate_text(const Robot& r, const MassEstimate& e, size_t samples, const std::string& source) {
  auto line = [&](const std::string& name, const MassValue& m) {
    if (!m.observable) return fmt("  %s: not observable: %s\n", name.c_str(), m.why.c_str());
    return fmt("  %s = %.3f kg +- %.3f (95 %%: %.3f .. %.3f)\n", name.c_str(), m.value, m.stddev, m.lo, m.hi);
  };
  std::string t = fmt("masses from %zu telemetry samples (%s):\n", samples, source.c_str());
  t += line("m + m_G (at the gripper M)", e.gripper);
  t += line("m_G (the payload; m = " + fmt("%g", r.spec.m) + " kg, the robot file's)", e.payload);
  t += line("m_A (the tilting base's share at its hinge A)", e.base);
  if (std::isfinite(e.condition))
    t += fmt("  conditioning %.3g (the information on both, scaled by the robot file's %g and %g kg), correlation %.2f\n", e.condition,
             r.spec.m + r.spec.m_G, r.spec.m_A, e.correlation);
  t += "  windows against the load / with it, per link:";
  for (int i = 0; i < 4; ++i) t += fmt(" %d/%d%s", e.informative[i], e.helped[i], e.used[i] ? "" : " (not used)");
  t += "\n";
  return t;
}

int masses_from_telemetry(const Globals& g, const Robot& r, const IdentifyArgs& a) {
  auto head = io::first_line(a.from);
  if (!head) throw RunError("identify --masses: " + head.error().message);
  const double rate = r.spec.dcu.rate_hz;
  Telemetry tm;
  if (head->rfind("SQLite format 3", 0) == 0) {
    tm = telemetry_from_log(a.from, a.move, rate);
  } else {
    if (!a.move.empty()) throw UsageError("identify --masses: --move picks moves of a station's log; " + a.from + " is a CSV");
    tm = telemetry_from_csv(a.from, rate);
  }
  std::vector<DriveSample> samples;
  samples.reserve(tm.by_time.size());
  for (const auto& [tt, x] : tm.by_time) samples.push_back(x);
  auto e = estimate_masses(r, samples);
  if (!e) throw RunError("identify --masses: " + a.from + ": " + e.error().message);
  json j = estimate_json(r, *e, samples.size(), tm.source);
  std::string t = estimate_text(r, *e, samples.size(), tm.source);
  if (!a.out.empty()) {
    // the masses the move made observable; the others as the robot file had them
    if (!e->payload.observable && !e->base.observable) throw RunError("identify --masses: --out: neither mass is observable from this telemetry: nothing to write");
    if (a.out == g.config) throw UsageError("identify: --out names the robot file itself: write a new one");
    write_robot_file(g.config, a.out, "tripod identify --masses --from " + a.from, [&](YAML::Node& root) {
      if (e->payload.observable) root["masses"]["m_G"] = e->payload.value;
      if (e->base.observable) root["masses"]["m_A"] = e->base.value;
    });
    j["robot_file"] = a.out;
    t += "wrote " + a.out + "\n";
  }
  emit(g, j, t);
  return 0;
}

int identify_masses(const Globals& g, const Robot& r, const IdentifyArgs& a) {
  // the masses of eq. 3 from telemetry (tripod/masses.hpp), or the move that makes them observable
  if (!a.readings.empty()) throw UsageError("identify --masses: --readings is the geometry's (give --from LOG or --design)");
  if (a.design == !a.from.empty()) throw UsageError("identify --masses: give one of --from LOG and --design");
  if (!a.move.empty() && a.from.empty()) throw UsageError("identify --masses: --move goes with --from LOG");
  if (a.design && !a.out.empty()) throw UsageError("identify --masses: --out goes with --from LOG (the design identifies nothing)");
  if (!a.design && (!a.payload_range.empty() || !a.mA_range.empty() || !a.cycles.empty()))
    throw UsageError("identify --masses: --payload-range, --m-A-range and --cycles go with --design");
  return a.design ? design_masses(g, r, a) : masses_from_telemetry(g, r, a);
}

class IdentifyCommand : public Command {
  IdentifyArgs a_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--readings", a_.readings, "CSV with columns l1,l2,l3,l4,x,y,z,phi (the geometry)");
    s.add_flag("--masses", a_.masses, "the masses of eq. 3 (m + m_G at the gripper, so the payload m_G; m_A at hinge A) from the rods' speeds under load");
    s.add_option("--from", a_.from, "with --masses: the moves' telemetry, a station's log (SQLite) or a telemetry CSV");
    s.add_option("--move", a_.move, "with --from LOG: the moves to use, N, N,M,... or N-M (default: every sample of the log)");
    s.add_flag("--design", a_.design, "with --masses: design an identification move that makes both masses observable inside the limits");
    s.add_option("--payload-range", a_.payload_range, "with --design: LO,HI the payloads [kg] it must be feasible for (default the robot file's m_G)");
    s.add_option("--m-A-range", a_.mA_range, "with --design: LO,HI the base's m_A [kg] it must be feasible for (default the robot file's)");
    s.add_option("--out", a_.out, "write the robot file (--config) with the identified geometry or masses here");
    s.add_option("--cycles", a_.cycles, "with --design: out-and-back cycles (default: as many as 1 % of the lightest masses takes, at most 20)");
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    return a_.masses ? identify_masses(in.g, r, a_) : identify_geometry(in.g, r, a_);
  }
};

}  // namespace

std::unique_ptr<Command> make_identify_command() { return std::make_unique<IdentifyCommand>(); }

}  // namespace tripod::cli
