// tripod calibrate: the rods' potentiometer maps from lengths measured by hand (bring-up, docs/bring-up.md)
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app.hpp"
#include "cli_util.hpp"
#include "tripod/calibration.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"

namespace tripod::cli {

using nlohmann::json;

namespace {

// the points file: a header naming reported_l1..reported_l4 and tape_l1..tape_l4 (any order), a pose a
// line; '#' starts a comment. reported: the lengths the DCU gave at the pose (tripod dcu status's
// measured_mean, under the robot file's maps), tape: the rods measured there [m]
std::array<std::vector<SensorPoint>, 4> read_points(const std::string& path, const Robot& r) {
  auto text = io::read_input(path, 1 << 20);
  if (!text) throw UsageError("--points: " + text.error().message);
  std::istringstream in(*text);
  std::string line;
  int ln = 0, col[8];
  bool header = false;
  std::array<std::vector<SensorPoint>, 4> pts;
  auto cells = [](const std::string& s) {
    std::vector<std::string> out;
    std::string c;
    std::istringstream ss(s);
    while (std::getline(ss, c, ',')) {
      while (!c.empty() && (c.back() == ' ' || c.back() == '\r')) c.pop_back();
      while (!c.empty() && c.front() == ' ') c.erase(c.begin());
      out.push_back(c);
    }
    return out;
  };
  while (std::getline(in, line)) {
    ++ln;
    if (const auto h = line.find('#'); h != std::string::npos) line.resize(h);
    const auto cs = cells(line);
    if (cs.empty() || (cs.size() == 1 && cs[0].empty())) continue;
    const std::string where = path + ":" + std::to_string(ln) + ": ";
    if (!header) {
      for (int k = 0; k < 8; ++k) {
        const std::string name = std::string(k < 4 ? "reported_l" : "tape_l") + char('1' + k % 4);
        col[k] = -1;
        for (size_t c = 0; c < cs.size(); ++c)
          if (cs[c] == name) col[k] = int(c);
        if (col[k] < 0) throw UsageError("--points: " + where + "expected a header with reported_l1..reported_l4 and tape_l1..tape_l4, no " + name);
      }
      header = true;
      continue;
    }
    double v[8];
    for (int k = 0; k < 8; ++k) {
      if (size_t(col[k]) >= cs.size()) throw UsageError("--points: " + where + "expected 8 numbers");
      char* end = nullptr;
      v[k] = std::strtod(cs[size_t(col[k])].c_str(), &end);
      if (cs[size_t(col[k])].empty() || *end != 0 || !std::isfinite(v[k]) || v[k] <= 0 || v[k] > 100)
        throw UsageError("--points: " + where + "expected a length in metres, got '" + cs[size_t(col[k])] + "'");
    }
    for (int i = 0; i < 4; ++i) pts[i].push_back({counts_of(r.spec.sensor[i], v[i]), v[4 + i]});
  }
  if (!header) throw UsageError("--points: " + path + ": no header");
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

int run_calibrate(const Globals& g, const std::string& points, const std::string& out, bool in_place) {
  const Robot r = load(g);
  if (points.empty()) throw UsageError("calibrate: --points FILE is required (--ends is not built yet: docs/bring-up.md)");
  if (in_place && !out.empty()) throw UsageError("calibrate: give --out FILE or --in-place, not both");
  const std::string target = in_place ? g.config : out;
  if (!target.empty() && !in_place && target == g.config) throw UsageError("calibrate: --out names the robot file itself: use --in-place to replace it");
  const auto pts = read_points(points, r);
  std::array<SensorFit, 4> fit;
  for (int i = 0; i < 4; ++i) {
    auto f = fit_sensor(pts[i], r.spec.length[i]);
    if (!f) throw RunError("calibrate: link " + std::to_string(i + 1) + ": " + f.error().message);
    fit[i] = *f;
  }
  // the new robot file: the old one with its sensors' maps
  std::string written;
  if (!target.empty()) {
    write_robot_file(g.config, target, "tripod calibrate --points " + points, [&](YAML::Node& root) {
      for (int i = 0; i < 4; ++i) {
        YAML::Node m;
        m["offset"] = fit[i].map.offset;
        m["gain"] = fit[i].map.gain;
        m.SetStyle(YAML::EmitterStyle::Flow);
        root["sensors"]["l" + std::to_string(i + 1)] = m;
      }
    });
    written = target;
  }
  json j = json::array();
  std::string t;
  for (int i = 0; i < 4; ++i) {
    const auto& f = fit[i];
    const auto& old = r.spec.sensor[i];
    // where the old map and the new disagree most over the stroke: the correction
    double shift = 0;
    for (const double l : {r.spec.length[i].min, r.spec.length[i].max}) {
      const double c = counts_of(f.map, l);
      shift = std::max(shift, std::abs((old.offset + old.gain * c) - l));
    }
    j.push_back({{"link", i + 1},
                 {"offset", f.map.offset},
                 {"gain", f.map.gain},
                 {"sd_offset", f.sd_offset},
                 {"sd_gain", f.sd_gain},
                 {"points", f.points},
                 {"residual_rms", f.rms},
                 {"residual_max", f.max_abs},
                 {"uncertainty", f.uncertainty},
                 {"correction_max", shift},
                 {"residuals", f.residuals}});
    t += fmt("link %d: offset %.6f m, gain %.6e m/count (%+.2f %% of the old); %d points, residuals RMS %.3f mm, max %.3f mm; "
             "the map's uncertainty over the stroke %.3f mm (1 sigma); the old map off by up to %.2f mm\n",
             i + 1, f.map.offset, f.map.gain, 100 * (f.map.gain / old.gain - 1), f.points, f.rms * 1e3, f.max_abs * 1e3,
             f.uncertainty * 1e3, shift * 1e3);
  }
  if (!written.empty()) t += "wrote " + written + " (send it to the DCU: tripod --config " + written + " dcu configure)\n";
  emit(g, json{{"sensors", j}, {"robot_file", written.empty() ? json(nullptr) : json(written)}}, t);
  return 0;
}

}  // namespace tripod::cli
