#include "station_api.hpp"

#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace tripod::cli::api {

json error_body(const Refused& r) {
  json j = r.extra.is_object() ? r.extra : json::object();
  j["api"] = kVersion;
  j["error"] = r.what();
  j["code"] = r.word;
  return j;
}

std::string printable(const std::string& in) {
  std::string out;
  for (const unsigned char c : in.substr(0, 200)) {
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

namespace {

bool same_token(const std::string& a, const std::string& b) {
  return a.size() == b.size() && !a.empty() && sodium_memcmp(a.data(), b.data(), a.size()) == 0;
}

std::string fmt(const char* f, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> d(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t prev = d[0];
    d[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

std::optional<Refused> check(const Gate& g, const Head& h, bool need_token) {
  if (!g.hosts.count(h.host)) return Refused(421, "host", "the Host header names another server");  // EDGE(host)
  if (!h.origin.empty() && !g.origins.count(h.origin)) return Refused(403, "origin", "requests from another origin are refused");  // EDGE(origin)
  if (h.upgrade && h.origin.empty() && h.user_agent.find("Mozilla") != std::string::npos) return Refused(403, "origin", "a browser's WebSocket must carry its Origin");  // EDGE(ws-origin)
  if (!need_token) return std::nullopt;
  std::string tok;
  if (h.authorization.rfind("Bearer ", 0) == 0) tok = h.authorization.substr(7);
  else if (h.upgrade) tok = query(h.target, "token");
  if (tok.empty()) return Refused(401, "token", "no token: every request carries the station's (Authorization: Bearer TOKEN)");  // EDGE(token)
  if (!same_token(tok, g.token)) return Refused(401, "token", "wrong token");  // EDGE(token)
  if (h.method == "POST" && h.has_body && h.content_type.rfind("application/json", 0) != 0) return Refused(415, "type", "a body must be application/json");  // EDGE(content-type)
  return std::nullopt;
}

std::optional<Refused> check_control(const std::optional<std::pair<std::string, std::string>>& holder, const std::string& session,
                                     const std::string& what) {
  if (holder ? session == holder->first : session.empty()) return std::nullopt;  // EDGE(control)
  if (holder) return Refused(409, "control", holder->second + " holds control: take control to " + what);
  return Refused(409, "control", "this console does not hold control: take control to " + what);
}

std::string session_id(const std::string& s) {
  if (s.size() > 64) throw Refused(400, "value", "X-Tripod-Session: at most 64 characters");
  for (unsigned char c : s)
    if (!(std::isalnum(c) || c == '-' || c == '_')) throw Refused(400, "value", "X-Tripod-Session: letters, digits, '-' and '_'");
  return s;
}

std::string query(const std::string& target, const std::string& key) {
  const auto q = target.find('?');
  if (q == std::string::npos) return {};
  std::istringstream in(target.substr(q + 1));
  for (std::string kv; std::getline(in, kv, '&');)
    if (kv.rfind(key + "=", 0) == 0) return kv.substr(key.size() + 1);
  return {};
}

std::string client_name(const std::string& x_tripod_client, const std::string& user_agent) {
  const std::string& n = x_tripod_client.empty() ? user_agent : x_tripod_client;
  std::string out;
  for (unsigned char c : n.substr(0, 64))
    if (c >= 0x20 && c < 0x7f) out += char(c);
  return out.empty() ? "anonymous" : out;
}

std::string api_path(const std::string& target) {
  const std::string path = target.substr(0, target.find('?'));
  const std::string prefix = "/api/v1/";
  if (path.rfind(prefix, 0) != 0) throw Refused(404, "path", "no such path (the API is under /api/v1/)");
  return path.substr(prefix.size());
}

json parse_body(const std::string& method, const std::string& body) {
  if (method != "POST" || body.empty()) return json::object();
  json b = json::parse(body, nullptr, false);
  if (b.is_discarded()) throw Refused(400, "json", "the body is not JSON");
  if (!b.is_object()) throw Refused(400, "json", "the body must be a JSON object");
  return b;
}

void only_fields(const json& b, std::initializer_list<const char*> allowed) {
  for (auto it = b.begin(); it != b.end(); ++it) {
    bool ok = false;
    std::string best;
    size_t bd = 99;
    for (const char* a : allowed) {
      if (it.key() == a) ok = true;
      const size_t d = edit_distance(it.key().substr(0, 64), a);
      if (d < bd) bd = d, best = a;
    }
    if (!ok)
      throw Refused(400, "field", "unknown field '" + printable(it.key()) + "'" + (bd <= 2 ? " (did you mean '" + best + "'?)" : std::string()));
  }
}

double number_field(const json& b, const char* k, double lo, double hi) {
  const json& v = b.at(k);
  if (!v.is_number()) throw Refused(400, "value", std::string(k) + ": expected a number");
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) throw Refused(400, "value", std::string(k) + fmt(": expected a number in [%g, %g]", lo, hi));
  return x;
}

std::vector<double> list_field(const json& b, const char* k, size_t n, double limit) {
  const json& v = b.at(k);
  const std::string want = std::string(k) + ": expected " + std::to_string(n) + " numbers";
  if (!v.is_array() || v.size() != n) throw Refused(400, "value", want);
  std::vector<double> out;
  for (const auto& e : v) {
    if (!e.is_number()) throw Refused(400, "value", want);
    const double x = e.get<double>();
    if (!std::isfinite(x) || std::abs(x) > limit) {
      char lim[32];
      std::snprintf(lim, sizeof lim, "%g", limit);
      throw Refused(400, "value", std::string(k) + ": each within " + lim);
    }
    out.push_back(x);
  }
  return out;
}

bool bool_field(const json& b, const char* k) {
  if (!b.contains(k)) return false;
  if (!b[k].is_boolean()) throw Refused(400, "value", std::string(k) + ": expected true or false");
  return b[k].get<bool>();
}

std::string string_field(const json& b, const char* k, size_t max) {
  const json& v = b.at(k);
  if (!v.is_string()) throw Refused(400, "value", std::string(k) + ": expected a string");
  const std::string s = v.get<std::string>();
  if (s.empty() || s.size() > max) throw Refused(400, "value", std::string(k) + ": expected 1 to " + std::to_string(max) + " characters");
  return s;
}

std::string point_name(const json& b, const char* k) {
  const std::string n = string_field(b, k, 64);
  for (unsigned char c : n)
    if (!(std::isalnum(c) || c == '-' || c == '_' || c == '.')) throw Refused(400, "value", std::string(k) + ": a name of letters, digits, '-', '_' and '.'");
  return n;
}

MoveRequest parse_move(const json& b) {
  only_fields(b, {"to", "lengths", "point", "yaw", "law", "T", "payload", "hold_forces", "hold_fraction", "phi_law", "mu", "nearest", "go"});
  const int given = int(b.contains("to")) + int(b.contains("lengths")) + int(b.contains("point"));
  if (given != 1) throw Refused(400, "value", "give exactly one of to, lengths and point");
  MoveRequest m;
  PlanOptions& o = m.options;
  if (b.contains("law")) {
    const std::string law = string_field(b, "law");
    const Outcome<Law> parsed = parse_law(law);
    if (!parsed) throw Refused(400, "value", "law: expected link-sine, line-cubic, line-soft or fastest, got '" + printable(law) + "'");
    o.law = *parsed;
  }
  if (b.contains("phi_law")) {
    const std::string pl = string_field(b, "phi_law");
    if (pl != "eq17" && pl != "positioning") throw Refused(400, "value", "phi_law: expected eq17 or positioning");
    if (o.law != Law::line_cubic && o.law != Law::line_soft) throw Refused(400, "value", "phi_law: only the line laws take it");
    o.phi_law = pl == "eq17" ? PhiLaw::eq17 : PhiLaw::positioning;
  }
  if (b.contains("mu")) {
    if (o.phi_law != PhiLaw::eq17) throw Refused(400, "value", "mu needs phi_law eq17");
    o.mu = number_field(b, "mu", -12 + 1e-9, 1e6);
  }
  if (b.contains("T")) {
    if (b["T"].is_string() && b["T"].get<std::string>() == "auto") o.T.reset();
    else if (o.law == Law::fastest) throw Refused(400, "value", "T: the fastest law finds its own duration");
    else o.T = number_field(b, "T", kMinDuration, kMaxDuration);
  }
  if (b.contains("payload")) o.payload = number_field(b, "payload", 0, kPhysical.mass_max);
  o.hold_forces = bool_field(b, "hold_forces");
  if (b.contains("hold_fraction")) {
    if (!o.hold_forces) throw Refused(400, "value", "hold_fraction needs hold_forces");
    o.hold_fraction = number_field(b, "hold_fraction", 1e-9, 1);
  }
  if (b.contains("yaw")) m.yaw = number_field(b, "yaw", -3.1, 3.1);
  m.nearest = bool_field(b, "nearest");
  m.go = bool_field(b, "go");
  if (b.contains("to")) {
    const auto t = list_field(b, "to", 3, 1e3);
    m.to = Vec3(t[0], t[1], t[2]);
  } else if (b.contains("lengths")) {
    const auto l = list_field(b, "lengths", 4, 1e3);
    m.lengths = Lengths{l[0], l[1], l[2], l[3]};
  } else {
    m.point = point_name(b, "point");
  }
  return m;
}

JogRequest parse_jog(const json& b) {
  only_fields(b, {"rod", "axis", "tilt", "turntable", "speed", "payload"});
  const int given = int(b.contains("rod")) + int(b.contains("axis")) + int(b.contains("tilt")) + int(b.contains("turntable"));
  if (given != 1) throw Refused(400, "value", "give exactly one of rod (1..4), axis (x, y, z), tilt and turntable");
  if (!b.contains("speed")) throw Refused(400, "value", "speed: a rod's fraction of its limit, m/s along an axis, rad/s of tilt");
  JogRequest j;
  if (b.contains("payload")) j.payload = number_field(b, "payload", 0, kPhysical.mass_max);
  if (b.contains("rod")) {
    const double n = number_field(b, "rod", 1, 4);
    if (n != std::floor(n)) throw Refused(400, "value", "rod: 1, 2, 3 or 4");
    j.rod = int(n);
    j.speed = number_field(b, "speed", -1, 1);
  } else if (b.contains("axis")) {
    const std::string ax = string_field(b, "axis", 1);
    if (ax != "x" && ax != "y" && ax != "z") throw Refused(400, "value", "axis: x, y or z");
    j.axis = ax[0] - 'x';
    j.speed = number_field(b, "speed", -0.1, 0.1);
  } else if (b.contains("turntable")) {
    if (!b["turntable"].is_boolean() || !b["turntable"].get<bool>()) throw Refused(400, "value", "turntable: true");
    j.turntable = true;
    j.speed = number_field(b, "speed", -0.2, 0.2);  // (the station takes at most 0.06 rad/s)
  } else {
    if (!b["tilt"].is_boolean() || !b["tilt"].get<bool>()) throw Refused(400, "value", "tilt: true");
    j.tilt = true;
    j.speed = number_field(b, "speed", -0.2, 0.2);
  }
  if (j.speed == 0) throw Refused(400, "value", "speed: not 0");
  return j;
}

std::vector<json> parse_steps(const json& b) {
  only_fields(b, {"steps"});
  if (!b.contains("steps") || !b["steps"].is_array() || b["steps"].empty() || b["steps"].size() > 1000)
    throw Refused(400, "value", "steps: a list of 1 to 1000 steps");
  std::vector<json> steps;
  for (size_t k = 0; k < b["steps"].size(); ++k) {
    const json& st = b["steps"][k];
    const std::string at = "step " + std::to_string(k + 1) + ": ";
    try {
      if (!st.is_object()) throw Refused(400, "value", "a step is an object");
      only_fields(st, {"to", "lengths", "point", "yaw", "law", "T", "payload", "hold_forces", "hold_fraction", "phi_law", "mu", "nearest", "dwell"});
      json move = st;
      if (move.contains("dwell")) {
        number_field(move, "dwell", 0, 3600);
        move.erase("dwell");
      }
      parse_move(move);
    } catch (const Refused& e) {
      throw Refused(e.code, e.word, at + e.what());
    }
    steps.push_back(st);
  }
  return steps;
}

}  // namespace tripod::cli::api
