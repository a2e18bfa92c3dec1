// tripod calibrate: the rods' potentiometer maps from lengths measured by hand (bring-up, docs/bring-up.md)
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "app.hpp"
#include "cli_util.hpp"
#include "tripod/calibration.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "dcu/core.hpp"
#include "station.hpp"

namespace tripod::cli {

using nlohmann::json;

namespace {

// the points file: a header naming reported_l1..reported_l4 and tape_l1..tape_l4 (any order), a pose a
// line; '#' starts a comment. reported: the lengths the DCU gave at the pose (tripod dcu status's
// measured_mean, under the robot file's maps), tape: the rods measured there [m]
std::array<std::vector<SensorPoint>, 4> read_points(const std::string& path, const Robot& r) {
  auto text = io::read_input(path, 1 << 20);
  if (!text) throw UsageError("--points: " + text.error().message);
  auto t = io::parse_table_csv(*text, path);
  if (!t) throw UsageError("--points: " + t.error().message);
  int col[8];
  for (int k = 0; k < 8; ++k) {
    const std::string name = std::string(k < 4 ? "reported_l" : "tape_l") + char('1' + k % 4);
    col[k] = t->index(name);
    if (col[k] < 0) throw UsageError("--points: " + path + ": expected a header with reported_l1..reported_l4 and tape_l1..tape_l4, no " + name);
  }
  std::array<std::vector<SensorPoint>, 4> pts;
  for (size_t row = 0; row < t->rows(); ++row) {
    double v[8];
    for (int k = 0; k < 8; ++k) {
      v[k] = t->cols[size_t(col[k])][row];
      if (!std::isfinite(v[k]) || v[k] <= 0 || v[k] > 100)
        throw UsageError("--points: " + path + ":" + std::to_string(t->lines[row]) + ": " + t->names[size_t(col[k])] +
                         ": expected a length in metres, got " + fmt("%g", v[k]));
    }
    for (int i = 0; i < 4; ++i) pts[i].push_back({counts_of(r.spec.sensor[i], v[i]), v[4 + i]});
  }
  return pts;
}

}  // namespace

void write_robot_file(const std::string& from, const std::string& to, const std::string& by, const std::function<void(YAML::Node&)>& edit) {
  auto text = io::read_input(from, 1 << 20);
  if (!text) throw RunError(text.error().message);
  YAML::Node root;
  try {
    root = YAML::Load(*text);
  } catch (const YAML::Exception& e) {
    throw RunError(from + ": not valid YAML: " + e.msg);
  }
  edit(root);
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << root;
  const std::string y = "# written by " + by + " from " + from + "\n" + e.c_str() + "\n";
  // what is written must load as a robot whose DCU settings make a configuration, or nothing is written
  auto back = io::parse_robot(y, to);
  if (!back) throw RunError("the new robot file would not load: " + back.error().message);
  auto w = io::write_output(to, y);
  if (!w) throw RunError(w.error().message);
}

namespace {
// the stroke's largest disagreement between the old map and a new one
double correction(const SensorMap& old, const SensorMap& now, const Range& stroke) {
  double shift = 0;
  for (const double l : {stroke.min, stroke.max}) {
    const double c = counts_of(now, l);
    shift = std::max(shift, std::abs((old.offset + old.gain * c) - l));
  }
  return shift;
}
}  // namespace

namespace {

// the map through the two ends: the robot file's ranges are the rods' strokes, end to end. A rod with
// one end out of reach keeps its gain, its offset from the end it reached
SensorFit fit_ends(const RodEnds& e, const Range& rg, const SensorMap& old, int i) {
  SensorFit f;
  if (!e.have_lo && !e.have_hi) throw RunError(fmt("calibrate: rod %d: neither end within reach: ", i + 1) + e.why_lo);
  if (e.have_lo && e.have_hi) {
    if (!(e.counts_hi - e.counts_lo > 100))
      throw RunError(fmt("calibrate: rod %d: its ends read %.1f and %.1f counts: no stroke between them", i + 1, e.counts_lo, e.counts_hi));
    f.map.gain = (rg.max - rg.min) / (e.counts_hi - e.counts_lo);
    f.map.offset = rg.min - e.counts_lo * f.map.gain;
    f.points = 2;
    // each end's reading is a mean with its standard error: the map's 1-sigma error at a length is
    // the two ends' errors carried linearly, largest at an end
    f.uncertainty = f.map.gain * std::max(e.se_lo, e.se_hi);
    const double n = e.counts_hi - e.counts_lo;
    f.sd_gain = f.map.gain * std::hypot(e.se_lo, e.se_hi) / n;
    f.sd_offset = std::hypot(f.map.gain * e.se_lo, e.counts_lo * f.sd_gain);
  } else {
    f.map.gain = old.gain;
    f.map.offset = e.have_lo ? rg.min - e.counts_lo * old.gain : rg.max - e.counts_hi * old.gain;
    f.points = 1;
    f.sd_offset = old.gain * (e.have_lo ? e.se_lo : e.se_hi);
    f.uncertainty = f.sd_offset;  // (and the gain's error, which one end does not show)
  }
  return f;
}

// what calibrate found: the four maps, the ends they came from (--ends), the valid band
struct Calibration {
  std::array<SensorFit, 4> fit;
  std::array<RodEnds, 4> ends{};
  bool from_ends = false;
  int valid_min = 0, valid_max = 0;
  bool widened = false;
  std::string how, written;
};

void fit_from_ends(const Globals& g, const CalibrateArgs& a, const Robot& r, Calibration& c) {
  const double duty = a.duty.empty() ? 0.15 : parse_number("--duty", a.duty, 1);
  if (!(duty >= 0.05 && duty <= dcu::kSeekDutyMax)) throw UsageError(fmt("--duty: expected a duty in [0.05, %.2f]", double(dcu::kSeekDutyMax)));
  const double approach = a.approach.empty() ? 0.025 : parse_number("--approach", a.approach, 1);
  if (!(approach >= 0.005 && approach <= 0.1)) throw UsageError("--approach: expected a distance in [0.005, 0.1] m");
  c.ends = measure_ends(g, a.client, r, duty, approach);
  for (int i = 0; i < 4; ++i) c.fit[size_t(i)] = fit_ends(c.ends[size_t(i)], r.spec.length[size_t(i)], r.spec.sensor[size_t(i)], i);
  c.how = "tripod calibrate --ends";
}

void write_maps(const Globals& g, const std::string& target, const Calibration& c) {
  write_robot_file(g.config, target, c.how, [&](YAML::Node& root) {
    for (int i = 0; i < 4; ++i) {
      YAML::Node m;
      m["offset"] = c.fit[size_t(i)].map.offset;
      m["gain"] = c.fit[size_t(i)].map.gain;
      m.SetStyle(YAML::EmitterStyle::Flow);
      root["sensors"]["l" + std::to_string(i + 1)] = m;
    }
    if (c.widened) {
      YAML::Node v;
      v.push_back(c.valid_min);
      v.push_back(c.valid_max);
      v.SetStyle(YAML::EmitterStyle::Flow);
      root["sensors"]["valid"] = v;
    }
  });
}

// one rod's map in the answer: its JSON row, and its line of text
json calibration_row(const Robot& r, const Calibration& c, int i, std::string& t) {
  const auto& f = c.fit[size_t(i)];
  const auto& old = r.spec.sensor[size_t(i)];
  const double shift = correction(old, f.map, r.spec.length[size_t(i)]);
  json row{{"link", i + 1},        {"offset", f.map.offset}, {"gain", f.map.gain}, {"sd_offset", f.sd_offset},
           {"sd_gain", f.sd_gain}, {"points", f.points},     {"uncertainty", f.uncertainty}, {"correction_max", shift}};
  if (c.from_ends) {
    const auto& e = c.ends[size_t(i)];
    row["ends_counts"] = {e.have_lo ? json(e.counts_lo) : json(nullptr), e.have_hi ? json(e.counts_hi) : json(nullptr)};
    row["ends_se_counts"] = {e.have_lo ? json(e.se_lo) : json(nullptr), e.have_hi ? json(e.se_hi) : json(nullptr)};
    if (!e.have_lo || !e.have_hi) row["out_of_reach"] = e.have_lo ? e.why_hi : e.why_lo;
    row["samples"] = e.samples;
    const std::string lo = e.have_lo ? fmt("%.2f (+- %.2f)", e.counts_lo, e.se_lo) : std::string("out of reach");
    const std::string hi = e.have_hi ? fmt("%.2f (+- %.2f)", e.counts_hi, e.se_hi) : std::string("out of reach");
    t += fmt("link %d: its ends read %s and %s counts; offset %.6f m, gain %.6e m/count (%+.2f %% of the old%s); "
             "the map's uncertainty over the stroke %.3f mm (1 sigma); the old map off by up to %.2f mm\n",
             i + 1, lo.c_str(), hi.c_str(), f.map.offset, f.map.gain, 100 * (f.map.gain / old.gain - 1),
             f.points == 1 ? ": one end only, the gain kept" : "", f.uncertainty * 1e3, shift * 1e3);
    if (f.points == 1) t += "  " + (e.have_lo ? e.why_hi : e.why_lo) + "\n";
  } else {
    row["residual_rms"] = f.rms, row["residual_max"] = f.max_abs, row["residuals"] = f.residuals;
    t += fmt("link %d: offset %.6f m, gain %.6e m/count (%+.2f %% of the old); %d points, residuals RMS %.3f mm, max %.3f mm; "
             "the map's uncertainty over the stroke %.3f mm (1 sigma); the old map off by up to %.2f mm\n",
             i + 1, f.map.offset, f.map.gain, 100 * (f.map.gain / old.gain - 1), f.points, f.rms * 1e3, f.max_abs * 1e3,
             f.uncertainty * 1e3, shift * 1e3);
  }
  return row;
}

}  // namespace

int run_calibrate(const Globals& g, const CalibrateArgs& a) {
  const Robot r = load(g);
  if (a.points.empty() == !a.ends) throw UsageError("calibrate: give one of --points FILE and --ends");
  if (a.in_place && !a.out.empty()) throw UsageError("calibrate: give --out FILE or --in-place, not both");
  if (!a.ends && (!a.duty.empty() || !a.approach.empty())) throw UsageError("calibrate: --duty and --approach go with --ends");
  const std::string target = a.in_place ? g.config : a.out;
  if (!target.empty() && !a.in_place && target == g.config) throw UsageError("calibrate: --out names the robot file itself: use --in-place to replace it");
  Calibration c;
  c.from_ends = a.ends;
  if (a.ends) {
    fit_from_ends(g, a, r, c);
  } else {
    const auto pts = read_points(a.points, r);
    for (int i = 0; i < 4; ++i) {
      auto f = fit_sensor(pts[size_t(i)], r.spec.length[size_t(i)]);
      if (!f) throw RunError("calibrate: link " + std::to_string(i + 1) + ": " + f.error().message);
      c.fit[size_t(i)] = *f;
    }
    c.how = "tripod calibrate --points " + a.points;
  }
  // the valid band, widened where an end reads outside it (4 counts beyond the end, within the ADC's
  // 1 .. 4094, so that an open or shorted wiper still reads outside)
  c.valid_min = r.spec.dcu.adc_valid_min, c.valid_max = r.spec.dcu.adc_valid_max;
  if (a.ends)
    for (const auto& e : c.ends) {
      if (e.have_lo) c.valid_min = std::min(c.valid_min, std::max(1, int(std::floor(e.counts_lo)) - 4));
      if (e.have_hi) c.valid_max = std::max(c.valid_max, std::min(4094, int(std::ceil(e.counts_hi)) + 4));
    }
  c.widened = c.valid_min != r.spec.dcu.adc_valid_min || c.valid_max != r.spec.dcu.adc_valid_max;
  if (!target.empty()) write_maps(g, target, c), c.written = target;
  json j = json::array();
  std::string t;
  for (int i = 0; i < 4; ++i) j.push_back(calibration_row(r, c, i, t));
  if (c.widened) t += fmt("an end reads outside the valid band: sensors.valid widened to [%d, %d]\n", c.valid_min, c.valid_max);
  if (!c.written.empty()) t += "wrote " + c.written + " (send it to the DCU: tripod --config " + c.written + " dcu configure)\n";
  emit(g, json{{"sensors", j}, {"valid", {c.valid_min, c.valid_max}}, {"robot_file", c.written.empty() ? json(nullptr) : json(c.written)}}, t);
  return 0;
}

}  // namespace tripod::cli
