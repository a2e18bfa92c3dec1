#include "tripod/io/robot_file.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "tripod/io/files.hpp"

namespace tripod::io {

namespace {

// a parse failure carrying its line; caught below, never leaves this file
struct Fail {
  int line;
  std::string key, what;
};

class Reader {
 public:
  explicit Reader(std::map<std::string, int>& lines) : lines_(lines) {}

  static int line_of(const YAML::Node& n) { return n.Mark().line + 1; }

  // a mapping with exactly the allowed keys
  void keys(const YAML::Node& n, const std::string& path, const std::set<std::string>& allowed) {
    if (!n.IsMap()) throw Fail{line_of(n), path.empty() ? "(top level)" : path, "expected a mapping"};
    std::map<std::string, int> seen;
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) throw Fail{line_of(kv.first), path.empty() ? "(top level)" : path, "expected a key, got a list or mapping"};
      const std::string k = kv.first.Scalar();
      const std::string full = path.empty() ? k : path + "." + k;
      // (YAML's own rule; yaml-cpp keeps both and answers the first)
      if (const auto d = seen.find(k); d != seen.end())
        throw Fail{line_of(kv.first), full, "given twice (first on line " + std::to_string(d->second) + ")"};
      seen[k] = line_of(kv.first);
      lines_[full] = line_of(kv.first);
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        throw Fail{line_of(kv.first), full, "unknown key; expected one of " + list};
      }
    }
  }

  YAML::Node child(const YAML::Node& n, const std::string& path, const std::string& k) {
    const YAML::Node c = n[k];
    if (!c) {
      // point at the key of the mapping that lacks it, where there is one
      const auto it = lines_.find(path);
      throw Fail{it != lines_.end() ? it->second : line_of(n), path.empty() ? k : path + "." + k, "missing"};
    }
    return c;
  }

  double number(const YAML::Node& n, const std::string& key) {
    if (!n.IsScalar()) throw Fail{line_of(n), key, "expected a number"};
    const std::string s = n.Scalar();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
      throw Fail{line_of(n), key, "expected a finite number, got '" + s + "'"};
    return v;
  }

  double number_at(const YAML::Node& n, const std::string& path, const std::string& k) {
    return number(child(n, path, k), path.empty() ? k : path + "." + k);
  }

  bool boolean(const YAML::Node& n, const std::string& key) {
    if (!n.IsScalar()) throw Fail{line_of(n), key, "expected true or false"};
    const std::string s = n.Scalar();
    if (s == "true") return true;
    if (s == "false") return false;
    throw Fail{line_of(n), key, "expected true or false, got '" + s + "'"};
  }

  Vec3 vec3(const YAML::Node& n, const std::string& key) {
    if (!n.IsSequence() || n.size() != 3) throw Fail{line_of(n), key, "expected a list of three numbers"};
    return Vec3(number(n[0], key), number(n[1], key), number(n[2], key));
  }

 private:
  std::map<std::string, int>& lines_;
};

void read_geometry(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node geo = rd.child(root, "", "geometry");
  rd.keys(geo, "geometry", {"OB", "OA", "OK", "DK"});
  s.OB = rd.number_at(geo, "geometry", "OB");
  s.OA = rd.number_at(geo, "geometry", "OA");
  s.OK = rd.number_at(geo, "geometry", "OK");
  s.DK = rd.number_at(geo, "geometry", "DK");
}

void read_links(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node links = rd.child(root, "", "links");
  rd.keys(links, "links", {"l1", "l2", "l3", "l4"});
  for (int i = 0; i < 4; ++i) {
    const std::string k = "l" + std::to_string(i + 1), path = "links." + k;
    const YAML::Node l = rd.child(links, "links", k);
    rd.keys(l, path, {"min", "max"});
    s.length[i] = Range{rd.number_at(l, path, "min"), rd.number_at(l, path, "max")};
  }
}

void read_actuator(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node act = rd.child(root, "", "actuator");
  rd.keys(act, "actuator", {"force_max", "speed_unloaded", "speed_full_load"});
  s.force_max = rd.number_at(act, "actuator", "force_max");
  s.speed_unloaded = rd.number_at(act, "actuator", "speed_unloaded");
  s.speed_full_load = rd.number_at(act, "actuator", "speed_full_load");
}

void read_masses(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node ms = rd.child(root, "", "masses");
  rd.keys(ms, "masses", {"m", "m_A", "m_G"});
  s.m = rd.number_at(ms, "masses", "m");
  s.m_A = rd.number_at(ms, "masses", "m_A");
  s.m_G = rd.number_at(ms, "masses", "m_G");
}

// optional: the paper's hinge limits where a hinge or a key is not given
void read_hinge_limits(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node hl = root["hinge_limits"];
  if (!hl) return;
  rd.keys(hl, "hinge_limits", {"enabled", "A", "B", "C", "D", "A4"});
  if (hl["enabled"]) s.hinge_limits = rd.boolean(hl["enabled"], "hinge_limits.enabled");
  for (int i = 0; i < kHingeCount; ++i) {
    const std::string k = hinge_name(static_cast<HingeId>(i)), path = "hinge_limits." + k;
    const YAML::Node h = hl[k];
    if (!h) continue;
    rd.keys(h, path, {"enabled", "axis", "half_angle"});
    HingeLimit& lim = s.hinge[i];
    if (h["enabled"]) lim.enabled = rd.boolean(h["enabled"], path + ".enabled");
    lim.axis = rd.vec3(rd.child(h, path, "axis"), path + ".axis");
    lim.half_angle = rd.number_at(h, path, "half_angle");
  }
}

// the sensors' maps and the DCU's settings: optional, key by key (docs/model.md)
void opt_number(const YAML::Node& n, Reader& rd, const std::string& path, const char* k, double& v) {
  if (n[k]) v = rd.number_at(n, path, k);
}

int adc_count(const YAML::Node& n, Reader& rd, const std::string& key) {
  const double v = rd.number(n, key);
  if (v != std::floor(v) || v < 0 || v > 4095) throw Fail{Reader::line_of(n), key, "expected a whole count in 0..4095"};
  return int(v);
}

void read_sensors(const YAML::Node& root, Reader& rd, RobotSpec& s) {
  const YAML::Node sn = root["sensors"];
  if (!sn) return;
  DcuSettings& d = s.dcu;
  rd.keys(sn, "sensors", {"valid", "l1", "l2", "l3", "l4"});
  if (const YAML::Node v = sn["valid"]) {
    if (!v.IsSequence() || v.size() != 2) throw Fail{Reader::line_of(v), "sensors.valid", "expected [min, max] in counts"};
    d.adc_valid_min = adc_count(v[0], rd, "sensors.valid"), d.adc_valid_max = adc_count(v[1], rd, "sensors.valid");
  }
  for (int i = 0; i < 4; ++i) {
    const std::string k = "l" + std::to_string(i + 1), path = "sensors." + k;
    const YAML::Node m = sn[k];
    if (!m) continue;
    rd.keys(m, path, {"offset", "gain"});
    s.sensor[i].offset = rd.number_at(m, path, "offset");
    s.sensor[i].gain = rd.number_at(m, path, "gain");
    s.sensor[i].given = true;
  }
}

// dcu's own keys, in the order they are read
void read_dcu_settings(const YAML::Node& dn, Reader& rd, DcuSettings& d) {
  opt_number(dn, rd, "dcu", "rate_hz", d.rate_hz);
  opt_number(dn, rd, "dcu", "soft_margin", d.soft_margin);
  opt_number(dn, rd, "dcu", "kp", d.kp);
  if (dn["contour"]) d.contour = rd.boolean(dn["contour"], "dcu.contour");
  opt_number(dn, rd, "dcu", "contour_start", d.contour_start);
  opt_number(dn, rd, "dcu", "contour_stop", d.contour_stop);
  opt_number(dn, rd, "dcu", "done_tolerance", d.done_tolerance);
  opt_number(dn, rd, "dcu", "start_tolerance", d.start_tolerance);
  opt_number(dn, rd, "dcu", "ramp_time", d.ramp_time);
  opt_number(dn, rd, "dcu", "starve_time", d.starve_time);
  opt_number(dn, rd, "dcu", "telemetry_period", d.telemetry_period);
  opt_number(dn, rd, "dcu", "watchdog", d.watchdog);
  opt_number(dn, rd, "dcu", "jump_max", d.jump_max);
  opt_number(dn, rd, "dcu", "hold_time", d.hold_time);
  opt_number(dn, rd, "dcu", "settle_time", d.settle_time);
  opt_number(dn, rd, "dcu", "lease_ramp_time", d.lease_ramp_time);
  opt_number(dn, rd, "dcu", "lease_max", d.lease_max);
  opt_number(dn, rd, "dcu", "knot_period_max", d.knot_period_max);
}

void read_dcu_stall(const YAML::Node& dn, Reader& rd, DcuSettings& d) {
  const YAML::Node st = dn["stall"];
  if (!st) return;
  rd.keys(st, "dcu.stall", {"duty", "fraction", "time"});
  opt_number(st, rd, "dcu.stall", "duty", d.stall_duty);
  opt_number(st, rd, "dcu.stall", "fraction", d.stall_fraction);
  opt_number(st, rd, "dcu.stall", "time", d.stall_time);
}

void read_dcu_turntable(const YAML::Node& dn, Reader& rd, DcuSettings& d) {
  const YAML::Node tt = dn["turntable"];
  if (!tt) return;
  rd.keys(tt, "dcu.turntable", {"min", "max", "velocity", "acceleration"});
  opt_number(tt, rd, "dcu.turntable", "min", d.turntable.min);
  opt_number(tt, rd, "dcu.turntable", "max", d.turntable.max);
  opt_number(tt, rd, "dcu.turntable", "velocity", d.turntable_velocity);
  opt_number(tt, rd, "dcu.turntable", "acceleration", d.turntable_acceleration);
}

void read_dcu_epos(const YAML::Node& dn, Reader& rd, DcuSettings& d) {
  const YAML::Node ep = dn["epos"];
  if (!ep) return;
  rd.keys(ep, "dcu.epos", {"enabled", "encoder_counts_per_rev", "gear", "timeout", "poll"});
  if (ep["enabled"]) d.epos = rd.boolean(ep["enabled"], "dcu.epos.enabled");
  opt_number(ep, rd, "dcu.epos", "encoder_counts_per_rev", d.encoder_counts_per_rev);
  opt_number(ep, rd, "dcu.epos", "gear", d.gear);
  opt_number(ep, rd, "dcu.epos", "timeout", d.epos_timeout);
  opt_number(ep, rd, "dcu.epos", "poll", d.epos_poll);
}

void read_dcu_homing(const YAML::Node& dn, Reader& rd, DcuSettings& d) {
  const YAML::Node hm = dn["homing"];
  if (!hm) return;
  rd.keys(hm, "dcu.homing", {"required", "method", "switch_speed", "zero_speed", "offset", "timeout"});
  if (hm["required"]) d.home_required = rd.boolean(hm["required"], "dcu.homing.required");
  if (const YAML::Node m = hm["method"]) {
    const std::string v = m.IsScalar() ? m.Scalar() : std::string();
    if (v == "current") d.home_method = 35;
    else if (v == "switch_positive") d.home_method = 23;
    else if (v == "switch_negative") d.home_method = 27;
    else throw Fail{Reader::line_of(m), "dcu.homing.method", "expected current, switch_positive or switch_negative"};
  }
  opt_number(hm, rd, "dcu.homing", "switch_speed", d.home_switch_speed);
  opt_number(hm, rd, "dcu.homing", "zero_speed", d.home_zero_speed);
  opt_number(hm, rd, "dcu.homing", "offset", d.home_offset);
  opt_number(hm, rd, "dcu.homing", "timeout", d.home_timeout);
}

void read_dcu(const YAML::Node& root, Reader& rd, DcuSettings& d) {
  const YAML::Node dn = root["dcu"];
  if (!dn) return;
  rd.keys(dn, "dcu", {"rate_hz", "soft_margin", "kp", "contour", "contour_start", "contour_stop", "done_tolerance",
                      "start_tolerance", "ramp_time", "starve_time", "telemetry_period", "watchdog", "jump_max", "stall",
                      "hold_time", "settle_time", "lease_ramp_time", "lease_max", "knot_period_max", "turntable", "epos", "homing"});
  read_dcu_settings(dn, rd, d);
  read_dcu_stall(dn, rd, d);
  read_dcu_turntable(dn, rd, d);
  read_dcu_epos(dn, rd, d);
  read_dcu_homing(dn, rd, d);
}

RobotSpec read_spec(const YAML::Node& root, Reader& rd) {
  RobotSpec s = paper_spec();  // hinge defaults; every other field is required below
  rd.keys(root, "", {"name", "geometry", "links", "actuator", "masses", "gravity", "singularity_threshold",
                     "hinge_limits", "sensors", "dcu"});
  const YAML::Node name = rd.child(root, "", "name");
  if (!name.IsScalar()) throw Fail{Reader::line_of(name), "name", "expected a string"};
  s.name = name.Scalar();

  read_geometry(root, rd, s);
  read_links(root, rd, s);
  read_actuator(root, rd, s);
  read_masses(root, rd, s);
  if (root["gravity"]) s.gravity = rd.number_at(root, "", "gravity");
  if (root["singularity_threshold"]) s.singularity_threshold = rd.number_at(root, "", "singularity_threshold");
  read_hinge_limits(root, rd, s);
  read_sensors(root, rd, s);
  read_dcu(root, rd, s.dcu);
  return s;
}

}  // namespace

namespace {
// an error's text from the file's own bytes kept to one line: control bytes as \xNN
std::string printable(const std::string& in) {
  std::string out;
  for (const unsigned char c : in) {
    if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += char(c);
    }
  }
  return out;
}
}  // namespace

Outcome<Robot> parse_robot(const std::string& text, const std::string& file) {
  std::map<std::string, int> lines;
  Reader rd(lines);
  RobotSpec spec;
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root || root.IsNull()) return Error{Error::Code::invalid_robot, file + ": empty robot file"};
    spec = read_spec(root, rd);
  } catch (const Fail& f) {
    return Error{Error::Code::invalid_robot, file + ":" + std::to_string(f.line) + ": " + printable(f.key) + ": " + printable(f.what)};
  } catch (const YAML::Exception& e) {
    return Error{Error::Code::invalid_robot,
                 file + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + printable(e.msg)};
  }
  auto robot = make_robot(spec);
  if (!robot) {
    // the core names the key; add the line it was given on
    const std::string& msg = robot.error().message;
    const std::string key = msg.substr(0, msg.find(':'));
    std::string where = file;
    auto it = lines.find(key);
    if (it == lines.end()) it = lines.find(key.substr(0, key.rfind('.')));
    if (it != lines.end()) where += ":" + std::to_string(it->second);
    return Error{Error::Code::invalid_robot, where + ": " + msg};
  }
  return robot;
}

Outcome<Robot> load_robot(const std::string& path) {
  auto text = read_input(path, kMaxRobotFileBytes);
  if (!text) return Error{Error::Code::invalid_robot, text.error().message + " (the robot file)"};
  return parse_robot(*text, path);
}

}  // namespace tripod::io
