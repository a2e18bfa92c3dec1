// The station's clients (tripod move, go, hold, resume, stop, estop, clear, status, teach, points) and
// tripod log: HTTP requests to a running tripod station (station.hpp, docs/station.md), and its log read
// back. Exit codes: 0 done, 2 bad input (a target outside the service area, an infeasible move), 3 no
// station or the token refused, 4 refused in this state or by the DCU (a move that ended in a fault),
// 5 interrupted or stopped; 1 a file.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <utility>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "host/link.hpp"
#include "host/station_log.hpp"
#include "host/telemetry.hpp"
#include "station.hpp"
#include "tripod/calibration.hpp"
#include "tripod/io/files.hpp"

namespace tripod::cli {

using nlohmann::json;
namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

std::optional<json> running_station();

namespace {

volatile sig_atomic_t g_int = 0;
void on_int(int s) { g_int = s; }

struct Station {
  std::string host, port, url, token;
};

struct Exit : std::runtime_error {
  int code;
  Exit(int c, const std::string& m) : std::runtime_error(m), code(c) {}
};

std::string read_small(const std::string& path) {
  auto t = io::read_input(path, 4096);
  if (!t) throw Exit(3, t.error().message);
  return *t;
}

Station find_station(const ClientArgs& c) {
  Station s;
  std::string token_file = c.token_file;
  if (c.station.empty()) {
    auto rec = running_station();
    if (!rec) throw Exit(3, "no station runs on this machine (tripod station --dcu URL --key FILE starts one; or give --station URL)");
    s.url = (*rec)["url"].get<std::string>();
    if (token_file.empty() && (*rec)["token_file"].is_string()) token_file = (*rec)["token_file"].get<std::string>();
  } else {
    s.url = c.station;
  }
  if (token_file.empty()) token_file = station_runtime_dir() + "/station.token";
  if (s.url.rfind("http://", 0) != 0) throw UsageError("--station: expected http://HOST:PORT, got '" + s.url + "'");
  const std::string hp = s.url.substr(7, s.url.find('/', 7) == std::string::npos ? std::string::npos : s.url.find('/', 7) - 7);
  const auto colon = hp.rfind(':');
  if (colon == std::string::npos || colon == 0) throw UsageError("--station: expected http://HOST:PORT, got '" + s.url + "'");
  s.host = hp.substr(0, colon), s.port = hp.substr(colon + 1);
  struct stat st {};
  if (::stat(token_file.c_str(), &st) != 0) throw Exit(3, token_file + ": " + std::strerror(errno) + " (the station writes its token there)");
  if (st.st_mode & 077) throw Exit(3, token_file + ": others may read it (a token file is mode 0600)");
  std::string t = read_small(token_file);
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
  if (t.empty()) throw Exit(3, token_file + ": empty");
  s.token = t;
  return s;
}

struct Reply {
  int code = 0;
  json body;
};

// a connection to the station, kept alive from one request to the next (a jog's confirmations)
class Conn {
 public:
  explicit Conn(const Station& s) : s_(s), stream_(ioc_) {}
  Reply request(http::verb method, const std::string& path, const json* body = nullptr) {
    try {
      if (!open_) {
        tcp::resolver res(ioc_);
        stream_.expires_after(std::chrono::seconds(15));
        stream_.connect(res.resolve(s_.host, s_.port));
        open_ = true;
      }
      stream_.expires_after(std::chrono::seconds(15));
      http::request<http::string_body> req{method, "/api/v1/" + path, 11};
      req.set(http::field::host, s_.host + ":" + s_.port);
      req.set(http::field::authorization, "Bearer " + s_.token);
      req.set("X-Tripod-Client", "tripod-cli/" + std::to_string(getpid()));
      req.keep_alive(true);
      if (body) {
        req.set(http::field::content_type, "application/json");
        req.body() = body->dump();
      }
      req.prepare_payload();
      http::write(stream_, req);
      http::response_parser<http::string_body> p;
      p.body_limit(64 << 20);
      http::read(stream_, buf_, p);
      if (!p.get().keep_alive()) close();
      Reply r;
      r.code = int(p.get().result_int());
      r.body = json::parse(p.get().body(), nullptr, false);
      if (r.body.is_discarded() || !r.body.is_object()) throw Exit(3, "the station's answer is not JSON");
      return r;
    } catch (const boost::system::system_error& e) {
      close();
      throw Exit(3, "no station at " + s_.url + " (" + e.code().message() + ")");
    }
  }
  ~Conn() { close(); }

 private:
  void close() {
    if (!open_) return;
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
    open_ = false;
  }
  const Station& s_;
  net::io_context ioc_;
  beast::tcp_stream stream_;
  beast::flat_buffer buf_;
  bool open_ = false;
};

Reply request(const Station& s, http::verb method, const std::string& path, const json* body = nullptr) {
  Conn c(s);
  return c.request(method, path, body);
}

// an answer that is not 200: its error, as an exit code
void check(const Reply& r) {
  if (r.code == 200) return;
  const std::string msg = r.body.value("error", std::string("HTTP ") + std::to_string(r.code));
  const int code = r.code == 400 || r.code == 404 || r.code == 422 ? 2 : r.code == 401 || r.code == 403 || r.code == 421 ? 3 : r.code == 503 ? 3 : 4;
  throw Exit(code, msg);
}

std::string f4(const json& a) {
  std::string t;
  for (const auto& v : a) t += (t.empty() ? "" : " ") + (v.is_number() ? fmt("%.4f", v.get<double>()) : std::string("-"));
  return t;
}
std::string pose_text(const json& p) {
  if (!p.is_object()) return "(no pose)";
  return fmt("(%.4f, %.4f, %.4f) m, tilt %.4f rad", p["x"].get<double>(), p["y"].get<double>(), p["z"].get<double>(), p["phi"].get<double>());
}

std::string preview_text(const json& p) {
  std::string t = fmt("preview %s: %s", p["preview"].get<std::string>().c_str(), p["law"].get<std::string>().c_str());
  t += p["T"].is_number() ? fmt(", T = %.3f s", p["T"].get<double>()) : std::string(", no duration");
  t += p["feasible"].get<bool>() ? ", feasible (certified at every instant)\n" : ", NOT feasible\n";
  for (const auto& r : p["reasons"]) t += "  " + r.get<std::string>() + "\n";
  if (p.value("nearest_taken", false)) {
    const auto& a = p["plan"]["end"]["p_OM"];
    t += fmt("  the target is outside the service area: planned to the nearest reachable point (%.4f, %.4f, %.4f) m\n", a[0].get<double>(),
             a[1].get<double>(), a[2].get<double>());
  }
  if (p.contains("retarget"))
    t += fmt("  a re-target: takes move %d over while it runs (from its state %.2f s into it, a blend to the new end at rest)\n",
             p["retarget"].get<int>(), p["start"]["at_s"].get<double>());
  if (p.contains("taken"))
    t += fmt("  taken at %.2f s of the move, T = %.3f s (planned again from there)\n", p["taken"]["at_s"].get<double>(), p["taken"]["T"].get<double>());
  t += "  from " + pose_text(p["start"]["pose"]) + ", lengths " + f4(p["start"]["lengths"]) + " m\n";
  t += "  to   " + pose_text(p["end"]["pose"]) + ", lengths " + f4(p["end"]["lengths"]) + " m\n";
  if (p["yaw"].is_number()) t += fmt("  turntable to %.4f rad\n", p["yaw"].get<double>());
  t += "  peak rod speeds " + f4(p["peak_speed"]) +
       fmt(" m/s (limit %.3f unloaded, %.3f at %.0f N)\n", p["speed_limit"]["unloaded"].get<double>(), p["speed_limit"]["full_load"].get<double>(),
           p["force_limit"].get<double>());
  std::string fs;
  for (const auto& v : p["peak_force"]) fs += (fs.empty() ? "" : " ") + fmt("%.0f", v.get<double>());
  t += "  peak link forces " + fs + fmt(" N (limit %.0f N)\n", p["force_limit"].get<double>());
  return t;
}

std::string status_text(const json& s) {
  std::string t = "state: " + s["state"]["word"].get<std::string>() + ": " + s["state"]["meaning"].get<std::string>() + "\n";
  t += "  way out: " + s["state"]["way_out"].get<std::string>() + "\n";
  t += "  status: " + s["status_words"].get<std::string>() + "\n";
  if (s["lengths"].is_array()) {
    for (int i = 0; i < 4; ++i) {
      const double l = s["lengths"][i], lo = s["ranges"][i][0], hi = s["ranges"][i][1];
      const int n = int(std::clamp((l - lo) / (hi - lo), 0.0, 1.0) * 20);
      t += fmt("  l%d %.4f m  [%.3f %s%s %.3f]\n", i + 1, l, lo, std::string(n, '#').c_str(), std::string(20 - n, '-').c_str(), hi);
    }
    t += "  pose " + pose_text(s["pose"]) + fmt(", turntable %.4f rad", s["turntable"].get<double>());
    if (s.contains("homing")) t += " (" + s["homing"]["turntable"].get<std::string>() + (s["homing"]["required"].get<bool>() ? ", homing required" : "") + ")";
    t += "\n";
  }
  if (s["move"].is_object()) {
    const auto& m = s["move"];
    t += fmt("  move %d: %.0f %% done", m["move"].get<int>(), m.value("progress", 0.0) * 100);
    if (m.contains("contour_error")) t += fmt(", contour error %.2f mm", m["contour_error"].get<double>() * 1e3);
    t += "\n";
  } else if (s["last_move"].is_object() && s["last_move"].value("ended", false)) {
    const auto& m = s["last_move"];
    t += fmt("  last move %d: %s", m["move"].get<int>(), m["outcome"].get<std::string>().c_str());
    if (m.contains("final_error")) t += fmt(", final error %.3f mm", m["final_error"].get<double>() * 1e3);
    if (m.contains("distance_to_go")) t += fmt(", stopped %.1f mm from its target", m["distance_to_go"].get<double>() * 1e3);
    t += "\n";
  }
  const auto& l = s["link"];
  t += std::string("  link: ") + (l["ready"].get<bool>() ? "ready" : "lost");
  if (l.contains("loss")) t += fmt(", samples lost %.2f %%", l["loss"].get<double>() * 100);
  if (l.contains("round_trip_s") && l["round_trip_s"].is_number()) t += fmt(", round trip %.1f ms", l["round_trip_s"].get<double>() * 1e3);
  if (l.contains("pace") && l["pace"].is_number()) t += fmt(", DCU pace %.3f", l["pace"].get<double>());
  t += "\n  clients:";
  for (const auto& c : s["clients"]) t += " " + c["name"].get<std::string>();
  t += fmt("; %d watching\n", s["watchers"].get<int>());
  return t;
}

template <class F>
int guarded(const Globals& g, F f) {
  (void)g;
  try {
    return f();
  } catch (const Exit& e) {
    std::cerr << "tripod: error: " << e.what() << "\n";
    return e.code;
  }
}

void catch_int() {
  struct sigaction sa {};
  sa.sa_handler = on_int;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// waits for move n to end; Ctrl-C stops it (a controlled stop, as the station does it)
int wait_move(const Globals& g, const Station& st, int n, json& out) {
  catch_int();
  const bool bar = isatty(STDERR_FILENO) && !g.json;
  bool stopped = false;
  for (;;) {
    if (g_int && !stopped) {
      stopped = true;
      const json none = json::object();
      request(st, http::verb::post, "stop", &none);
      if (bar) std::fprintf(stderr, "\nstopping ...\n");
    }
    const Reply r = request(st, http::verb::get, "moves/" + std::to_string(n));
    check(r);
    if (r.body.value("ended", false)) {
      out = r.body;
      break;
    }
    if (bar && r.body.contains("progress")) {
      const double f = r.body["progress"].get<double>();
      const int k = int(f * 30);
      std::fprintf(stderr, "\r[%s%s] %3.0f%%", std::string(k, '=').c_str(), std::string(30 - k, ' ').c_str(), f * 100);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (bar) std::fprintf(stderr, "\n");
  const std::string o = out["outcome"].get<std::string>();
  if (o == "completed") return 0;
  if (o == "stopped") return 5;
  if (o == "lost") return 3;
  return 4;
}

std::string outcome_text(const json& m) {
  std::string t = fmt("move %d: %s", m["move"].get<int>(), m["outcome"].get<std::string>().c_str());
  if (m.contains("final_error")) t += fmt(", final error %.3f mm", m["final_error"].get<double>() * 1e3);
  t += fmt(", contour error max %.3f mm, RMS %.3f mm\n", m["contour_max"].get<double>() * 1e3, m["contour_rms"].get<double>() * 1e3);
  if (m.contains("stopped_at"))
    t += "  the rods stopped at " + pose_text(m["stopped_at"]) + fmt(", %.1f mm from the target\n", m["distance_to_go"].get<double>() * 1e3);
  if (m.contains("why")) t += "  " + m["why"].get<std::string>() + (m["fault"].is_string() ? " (" + m["fault"].get<std::string>() + ")" : "") + "\n";
  if (m.contains("retargets") && !m["retargets"].empty()) {
    // taken over while it ran: where it went in the end, and by whom
    const auto& last = m["retargets"].back();
    const auto& p = last["target"];
    t += fmt("  re-targeted %d time%s, the last by %s at %.2f s of the move, to (%.4f, %.4f, %.4f) m\n", int(m["retargets"].size()),
             m["retargets"].size() == 1 ? "" : "s", last["client"].get<std::string>().c_str(), last["at_s"].get<double>(), p[0].get<double>(),
             p[1].get<double>(), p[2].get<double>());
  }
  const auto& tl = m["telemetry"];
  t += fmt("  telemetry: %d expected, %d received, %d recovered, %d lost\n", tl["expected"].get<int>(), tl["received"].get<int>(),
           tl["recovered"].get<int>(), tl["lost"].get<int>());
  return t;
}

}  // namespace

int run_move(const Globals& g, const ClientArgs& c, const MoveArgs& m) {
  return guarded(g, [&] {
    json b = json::object();
    const int given = int(!m.to.empty()) + int(!m.lengths.empty()) + int(!m.point.empty());
    if (given != 1) throw UsageError("move: give exactly one of --to X,Y,Z, --lengths L1,L2,L3,L4 and --point NAME");
    if (!m.to.empty()) b["to"] = parse_list("--to", m.to, 3, kMaxMetres);
    if (!m.lengths.empty()) b["lengths"] = parse_list("--lengths", m.lengths, 4, kMaxMetres);
    if (!m.point.empty()) b["point"] = m.point;
    if (auto y = parse_yaw(m.yaw)) b["yaw"] = *y;
    b["law"] = m.law;
    const Outcome<Law> law = parse_law(m.law);  // (the station refuses a bad name with its own answer)
    if (m.T != "auto") {
      if (law && *law == Law::fastest) throw UsageError("--T: the fastest law finds its own duration");
      b["T"] = parse_number("--T", m.T);
    }
    if (!m.payload.empty()) b["payload"] = parse_payload(m.payload);
    if (m.hold_forces) b["hold_forces"] = true;
    if (!m.hold_fraction.empty()) b["hold_fraction"] = parse_hold_fraction(m.hold_fraction, m.hold_forces);
    if (m.phi_law != "positioning") b["phi_law"] = m.phi_law;
    if (!m.mu.empty()) b["mu"] = parse_number("--mu", m.mu);
    if (m.nearest) b["nearest"] = true;
    if (m.yes) b["go"] = true;
    const Station st = find_station(c);
    Reply r = request(st, http::verb::post, "move", &b);
    if (r.code == 422 && r.body.value("code", "") == "unreachable") {
      if (g.json) std::cout << r.body.dump() << "\n";
      throw Exit(2, r.body["error"].get<std::string>());
    }
    check(r);
    json pv = r.body;
    if (!g.json) std::cout << preview_text(pv) << std::flush;
    if (!pv["feasible"].get<bool>()) {
      if (g.json) std::cout << json{{"preview", pv}, {"move", nullptr}}.dump() << "\n";
      throw Exit(2, "the move is not feasible; nothing was run");
    }
    int n = pv.value("move", 0);
    if (!n) {
      bool run = false;
      if (!g.json && isatty(STDIN_FILENO)) {
        std::cout << "run it? [y/N] " << std::flush;
        std::string ans;
        std::getline(std::cin, ans);
        run = ans == "y" || ans == "Y" || ans == "yes";
      }
      if (!run) {
        if (g.json) std::cout << json{{"preview", pv}, {"move", nullptr}}.dump() << "\n";
        else std::cout << "not run: tripod go " << pv["preview"].get<std::string>() << " runs it (or move ... --yes)\n";
        return 0;
      }
      const json gb{{"preview", pv["preview"]}};
      Reply gr = request(st, http::verb::post, "go", &gb);
      check(gr);
      n = gr.body["move"].get<int>();
    }
    if (m.no_wait) {
      if (g.json) std::cout << json{{"preview", pv}, {"move", {{"move", n}, {"started", true}}}}.dump() << "\n";
      else std::cout << "move " << n << " started\n";
      return 0;
    }
    json out;
    const int code = wait_move(g, st, n, out);
    if (g.json) std::cout << json{{"preview", pv}, {"move", out}}.dump() << "\n";
    else std::cout << outcome_text(out);
    return code;
  });
}

int run_go(const Globals& g, const ClientArgs& c, const std::string& preview, bool no_wait) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    const json b{{"preview", preview}};
    Reply r = request(st, http::verb::post, "go", &b);
    check(r);
    const int n = r.body["move"].get<int>();
    if (no_wait) {
      emit(g, r.body, "move " + std::to_string(n) + " started\n");
      return 0;
    }
    json out;
    const int code = wait_move(g, st, n, out);
    emit(g, out, outcome_text(out));
    return code;
  });
}

int run_station_verb(const Globals& g, const ClientArgs& c, const std::string& verb) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    const json none = json::object();
    Reply r = request(st, http::verb::post, verb, &none);
    check(r);
    emit(g, r.body, verb + ": " + r.body.value("result", std::string("ok")) + (r.body.contains("note") ? " (" + r.body["note"].get<std::string>() + ")" : "") + "\n");
    return 0;
  });
}

int run_home(const Globals& g, const ClientArgs& c) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    const json b{{"turntable", true}};
    Reply r = request(st, http::verb::post, "home", &b);
    check(r);
    const int n = r.body["home"].get<int>();
    const double timeout = r.body["timeout_s"].get<double>();
    if (!g.json) std::cerr << "homing the turntable (home " << n << ", method " << r.body["method"].get<std::string>() << ", time-out " << timeout << " s)\n";
    // the station reports the end; the wait is bounded by the DCU's own time-out, and a little more
    catch_int();
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout + 10);
    bool stopped = false;
    for (;;) {
      if (g_int && !stopped) {
        stopped = true;
        const json none = json::object();
        request(st, http::verb::post, "stop", &none);  // (a STOP interrupts the homing)
      }
      Reply s = request(st, http::verb::get, "status");
      check(s);
      const json& hm = s.body["homing"];
      if (hm["last"].is_object() && hm["last"]["home"].get<int>() == n) {
        const json& l = hm["last"];
        const bool ok = l["outcome"] == "homed";
        emit(g, l, "turntable: " + l["why"].get<std::string>() + fmt(" (in %.2f s; its angle now %.4f rad)\n", l["took_s"].get<double>(), l["turntable"].get<double>()));
        if (!ok) throw Exit(1, "the turntable is not homed: " + l["why"].get<std::string>());
        return 0;
      }
      if (std::chrono::steady_clock::now() > until) throw Exit(1, "the station reported no end of the homing within its time-out and 10 s more");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
}

namespace {
std::array<RodEnds, 4> measure_ends_or_exit(const Globals& g, const ClientArgs& c, const Robot& r, double duty, double approach);
}  // namespace

std::array<RodEnds, 4> measure_ends(const Globals& g, const ClientArgs& c, const Robot& r, double duty, double approach) {
  try {
    return measure_ends_or_exit(g, c, r, duty, approach);
  } catch (const Exit& e) {
    throw RunError(e.what());
  }
}

namespace {

// calibrate --ends through the station: each rod moved near each of its ends, the end found by SEEK, read
class EndSearch {
 public:
  EndSearch(const Globals& g, const Station& st, const Robot& r) : g_(g), st_(st), r_(r) {}

  tripod::Lengths lengths_now() const {
    Reply s = request(st_, http::verb::get, "status");
    check(s);
    tripod::Lengths l{};
    for (int i = 0; i < 4; ++i) l[size_t(i)] = s.body["lengths"][i].get<double>();
    return l;
  }
  void run_preview(const json& pv, const std::string& what) const {
    const json b{{"preview", pv["preview"]}};
    Reply m = request(st_, http::verb::post, "go", &b);
    check(m);
    json out;
    const int code = wait_move(g_, st_, m.body["move"].get<int>(), out);
    if (code != 0) throw Exit(code, "the move " + what + " ended " + out.value("outcome", std::string("?")) + (out.contains("why") ? ": " + out["why"].get<std::string>() : ""));
  }
  json preview(const tripod::Lengths& l) const {
    const json b{{"lengths", json::array({l[0], l[1], l[2], l[3]})}};
    Reply m = request(st_, http::verb::post, "move", &b);
    if (m.code == 422) return json{{"feasible", false}, {"reasons", {m.body.value("error", std::string("refused"))}}};  // (outside the service area)
    check(m);
    return m.body;
  }
  static std::string reason(const json& pv) {
    return pv.contains("reasons") && pv["reasons"].is_array() && !pv["reasons"].empty() ? pv["reasons"][0].get<std::string>() : std::string("?");
  }
  void move_to(const tripod::Lengths& l, const std::string& what) const {
    const json pv = preview(l);
    if (!pv.value("feasible", false)) throw Exit(4, "the move " + what + " is not feasible: " + reason(pv));
    run_preview(pv, what);
  }
  // rod i near an end: from where the others stand if that is feasible, else with the others moved to
  // a pose that makes it so (a rod at its end may load another past its force, or a hinge past its cone)
  std::string move_near(int i, double li, const std::string& what) const {
    tripod::Lengths l = lengths_now();
    l[size_t(i)] = li;
    json pv = preview(l);
    const std::string why = reason(pv);
    const double fr[3] = {0.5, 0.3, 0.7};
    for (int a = 0; a < 27 && !pv.value("feasible", false); ++a) {
      int k = 0;
      for (int j = 0; j < 4; ++j) {
        if (j == i) continue;
        const int pick = (a / (k == 0 ? 1 : k == 1 ? 3 : 9)) % 3;
        const auto& rg = r_.spec.length[size_t(j)];
        l[size_t(j)] = rg.min + fr[pick] * (rg.max - rg.min);
        ++k;
      }
      pv = preview(l);
    }
    if (!pv.value("feasible", false)) return "the move " + what + " is not feasible from here or from 27 other poses: " + why;
    run_preview(pv, what);
    return std::string();
  }
  // a SEEK, waited for; its end state
  void seek(int rod, double d, const char* to, double timeout) const {
    const json b{{"rod", rod}, {"duty", d}, {"to", to}, {"timeout_s", timeout}};
    Reply a = request(st_, http::verb::post, "seek", &b);
    check(a);
    const uint64_t tick = a.body["tick"].get<uint64_t>();
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout + 10);
    for (;;) {
      if (g_int) {
        const json none = json::object();
        request(st_, http::verb::post, "stop", &none);
        throw Exit(5, "stopped (Ctrl-C): the rod braked where it stood");
      }
      Reply s = request(st_, http::verb::get, "status");
      check(s);
      const std::string state = s.body["seek"]["state"].get<std::string>();
      if (s.body["fault"].is_string()) throw Exit(4, fmt("rod %d: a fault during its end search: ", rod) + s.body["fault"].get<std::string>());
      const bool fresh = s.body["tick"].is_number() && s.body["tick"].get<uint64_t>() > tick;  // (a sample after the SEEK)
      if (fresh && state != "seeking") {
        if (state == "reached") return;
        throw Exit(4, fmt("rod %d: its end search ended without %s (time-out %.1f s)", rod, std::string(to) == "end" ? "reaching its end" : "coming back inside", timeout));
      }
      if (std::chrono::steady_clock::now() > until) throw Exit(4, "the station reported no end of the end search");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  // the counts where the rod stands: the mean over `n` telemetry samples (each a mean over its interval)
  int read_counts(int i, double& mean, double& se) const {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // (the samples of the seek's last ticks out)
    std::vector<double> c;
    int last = -1;
    for (int k = 0; k < 400 && c.size() < 20; ++k) {
      Reply s = request(st_, http::verb::get, "status");
      check(s);
      const int seq = s.body.value("sample", 0);
      if (seq != last) {
        last = seq;
        c.push_back(counts_of(r_.spec.sensor[size_t(i)], s.body["lengths"][i].get<double>()));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    double m = 0, v = 0;
    for (double x : c) m += x;
    m /= double(c.size());
    for (double x : c) v += (x - m) * (x - m);
    mean = m;
    se = c.size() > 1 ? std::sqrt(v / double(c.size() - 1) / double(c.size())) : 0;
    return int(c.size());
  }
  // every rod's two ends, then back to `home`
  std::array<RodEnds, 4> measure(double duty, double approach, const tripod::Lengths& home) const;

 private:
  const Globals& g_;
  const Station& st_;
  const Robot& r_;
};

std::array<RodEnds, 4> EndSearch::measure(double duty, double approach, const tripod::Lengths& home) const {
  const Robot& r = r_;
  const bool say = !g_.json;
  std::array<RodEnds, 4> out{};
  const double v_slow = duty * r.spec.speed_full_load;
  const double timeout = (approach + 0.02) / v_slow + 2;
  for (int i = 0; i < 4; ++i) {
    const auto& rg = r.spec.length[size_t(i)];
    for (int side = 0; side < 2; ++side) {
      tripod::Lengths near = lengths_now();
      near[size_t(i)] = side == 0 ? rg.min + approach : rg.max - approach;
      if (say) std::cerr << fmt("rod %d: to %.1f mm from its %s end\n", i + 1, approach * 1e3, side == 0 ? "retract" : "extend");
      const std::string out_of_reach = move_near(i, near[size_t(i)], fmt("of rod %d near its end", i + 1));
      if (!out_of_reach.empty()) {
        (side == 0 ? out[size_t(i)].why_lo : out[size_t(i)].why_hi) = out_of_reach;
        if (say) std::cerr << fmt("rod %d: its %s end is out of reach: ", i + 1, side == 0 ? "retract" : "extend") << out_of_reach << "\n";
        continue;
      }
      const double before = lengths_now()[size_t(i)];
      if (say) std::cerr << fmt("rod %d: at duty %.2f to its %s end\n", i + 1, duty, side == 0 ? "retract" : "extend");
      seek(i + 1, side == 0 ? -duty : duty, "end", timeout);
      double m = 0, se = 0;
      out[size_t(i)].samples = read_counts(i, m, se);
      // a rod that hardly moved stood on its load, not against its end (the planned move near the end
      // kept every force within its limit; the map's error may make the rest of the way short)
      const double travelled = std::abs(r.spec.sensor[size_t(i)].offset + m * r.spec.sensor[size_t(i)].gain - before);
      if (travelled < 0.002)
        throw Exit(4, fmt("rod %d stalled %.1f mm into its search, %.0f mm from where its end should be: its load, not its end?",
                          i + 1, travelled * 1e3, approach * 1e3));
      (side == 0 ? out[size_t(i)].counts_lo : out[size_t(i)].counts_hi) = m;
      (side == 0 ? out[size_t(i)].se_lo : out[size_t(i)].se_hi) = se;
      (side == 0 ? out[size_t(i)].have_lo : out[size_t(i)].have_hi) = true;
      if (say) std::cerr << fmt("rod %d: its %s end reads %.2f counts (+- %.2f)\n", i + 1, side == 0 ? "retract" : "extend", m, se);
      seek(i + 1, side == 0 ? duty : -duty, "inside", timeout);
    }
  }
  move_to(home, "back to where the rods started");
  return out;
}

std::array<RodEnds, 4> measure_ends_or_exit(const Globals& g, const ClientArgs& c, const Robot& r, double duty, double approach) {
  const Station st = find_station(c);
  Reply s0 = request(st, http::verb::get, "status");
  check(s0);
  const std::string hash = host::hex(host::robot_hash(r.spec).data(), 32);
  if (s0.body.value("robot_hash", std::string()) != hash)
    throw Exit(2, "the station drives another robot file (robot hash " + s0.body.value("robot_hash", std::string("?")).substr(0, 16) +
                      "..., this one " + hash.substr(0, 16) + "...): give calibrate the station's --config");
  if (!s0.body["lengths"].is_array()) throw Exit(3, "the station has no telemetry from the DCU");
  tripod::Lengths home{};
  for (int i = 0; i < 4; ++i) home[size_t(i)] = s0.body["lengths"][i].get<double>();
  catch_int();
  return EndSearch(g, st, r).measure(duty, approach, home);
}
}  // namespace

int run_status(const Globals& g, const ClientArgs& c, bool watch) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    if (!watch || g.json) {
      Reply r = request(st, http::verb::get, "status");
      check(r);
      emit(g, r.body, status_text(r.body));
      return 0;
    }
    catch_int();
    const bool tty = isatty(STDOUT_FILENO);
    while (!g_int) {
      Reply r = request(st, http::verb::get, "status");
      check(r);
      std::cout << (tty ? "\033[H\033[2J" : "") << status_text(r.body) << (tty ? "" : "\n") << std::flush;
      for (int k = 0; k < (tty ? 2 : 10) && !g_int; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return 0;
  });
}

int run_teach(const Globals& g, const ClientArgs& c, const std::string& name) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    const json b{{"name", name}};
    Reply r = request(st, http::verb::post, "teach", &b);
    check(r);
    emit(g, r.body, "taught " + name + (r.body["replaced"].get<bool>() ? " (replaced)" : "") + ": lengths " + f4(r.body["lengths"]) + " m, " +
                        pose_text(r.body["pose"]) + ", in " + r.body["file"].get<std::string>() + "\n");
    return 0;
  });
}

int run_points(const Globals& g, const ClientArgs& c) {
  return guarded(g, [&] {
    const Station st = find_station(c);
    Reply r = request(st, http::verb::get, "points");
    check(r);
    std::string t = r.body["points"].empty() ? "no taught points (tripod teach NAME)\n" : "";
    for (const auto& p : r.body["points"]) t += p["name"].get<std::string>() + ": lengths " + f4(p["lengths"]) + " m, " + pose_text(p.value("pose", json())) + "\n";
    emit(g, r.body, t);
    return 0;
  });
}

int run_jog(const Globals& g, const ClientArgs& c, const JogArgs& j) {
  return guarded(g, [&] {
    json b = json::object();
    const int given = int(!j.rod.empty()) + int(!j.axis.empty()) + int(j.tilt) + int(j.turntable);
    if (given != 1) throw UsageError("jog: give exactly one of --rod N, --axis x|y|z, --tilt and --turntable");
    if (j.speed.empty()) throw UsageError("jog: --speed is required (a rod's fraction of its limit, m/s along an axis, rad/s of tilt)");
    const double speed = parse_number("--speed", j.speed);
    if (!j.rod.empty()) {
      const double n = parse_number("--rod", j.rod);
      if (!(n >= 1 && n <= 4 && n == std::floor(n))) throw UsageError("--rod: 1, 2, 3 or 4");
      if (!(std::abs(speed) <= 1) || speed == 0) throw UsageError("--speed: a fraction of the rod's limit, in [-1, 1], not 0");
      b["rod"] = int(n);
    } else if (!j.axis.empty()) {
      if (j.axis != "x" && j.axis != "y" && j.axis != "z") throw UsageError("--axis: x, y or z");
      if (!(std::abs(speed) <= 0.1) || speed == 0) throw UsageError("--speed: m/s along the axis, within 0.1, not 0");
      b["axis"] = j.axis;
    } else if (j.turntable) {
      if (!(std::abs(speed) <= 0.2) || speed == 0) throw UsageError("--speed: rad/s of the turntable, within 0.2 (the station takes at most 0.06), not 0");
      b["turntable"] = true;
    } else {
      if (!(std::abs(speed) <= 0.2) || speed == 0) throw UsageError("--speed: rad/s of tilt, within 0.2, not 0");
      b["tilt"] = true;
    }
    b["speed"] = speed;
    double duration = 0;
    if (!j.duration.empty()) {
      duration = parse_number("--for", j.duration);
      if (!(duration > 0 && duration <= 600)) throw UsageError("--for: seconds in (0, 600]");
    }
    const Station st = find_station(c);
    Reply r = request(st, http::verb::post, "jog", &b);
    check(r);
    const int n = r.body["jog"].get<int>();
    if (!g.json) std::cout << "jog " << n << ": " << r.body["what"].get<std::string>() << fmt(", reach %.4f", r.body["reach"].get<double>()) << "\n" << std::flush;
    // the dead man's handle: confirmed every 20 ms (four times within the DCU's 100 ms, where its clock
    // runs faster than the wall's) until the time is up or Ctrl-C
    const int every_us = int(std::clamp(r.body.value("confirm_every_s", 0.1) / 3, 1e-3, 0.02) * 1e6);
    catch_int();
    const json alive{{"jog", n}};
    const auto t0 = std::chrono::steady_clock::now();
    Conn conn(st);  // one connection for all the confirmations
    while (!g_int) {
      if (duration > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= duration) break;
      Reply a = conn.request(http::verb::post, "jog/alive", &alive);
      if (a.code != 200) break;  // it ended (an edge reached and let go, a fault, a stop from elsewhere)
      std::this_thread::sleep_for(std::chrono::microseconds(every_us));
    }
    request(st, http::verb::post, "jog/end", &alive);
    json out;
    for (int k = 0; k < 200; ++k) {
      Reply m = request(st, http::verb::get, "moves/" + std::to_string(n));
      check(m);
      if (m.body.value("ended", false)) {
        out = m.body;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (out.is_null()) throw Exit(4, "the jog did not end within 4 s");
    std::string t = fmt("jog %d: %s, travelled %.4f of its reach %.4f%s\n", n, out["outcome"].get<std::string>().c_str(), out["travelled"].get<double>(),
                        out["reach"].get<double>(), out["at_edge"].get<bool>() ? " (at its edge)" : "");
    if (out.contains("lengths")) t += "  lengths " + f4(out["lengths"]) + " m, " + pose_text(out.value("pose", json())) + "\n";
    emit(g, out, t);
    const std::string o = out["outcome"].get<std::string>();
    if (o != "released" && o != "lapsed" && out.contains("why")) throw Exit(4, "the jog " + o + ": " + out["why"].get<std::string>());
    return o == "released" || o == "lapsed" ? 0 : 4;
  });
}

namespace {

// a YAML node as JSON: maps, lists, and scalars as numbers, true and false where they read so
json yaml_json(const YAML::Node& n, int depth = 0) {
  if (depth > 16) throw UsageError("program: nested too deep");
  if (n.IsMap()) {
    json j = json::object();
    for (const auto& kv : n) j[kv.first.as<std::string>()] = yaml_json(kv.second, depth + 1);
    return j;
  }
  if (n.IsSequence()) {
    json j = json::array();
    for (const auto& e : n) j.push_back(yaml_json(e, depth + 1));
    return j;
  }
  if (n.IsScalar()) {
    const std::string v = n.as<std::string>();
    if (v == "true") return true;
    if (v == "false") return false;
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (!v.empty() && end && *end == 0 && n.Tag() != "!") return x;
    return v;
  }
  return nullptr;
}

}  // namespace

int run_program(const Globals& g, const ClientArgs& c, const std::string& file, bool no_wait) {
  return guarded(g, [&] {
    auto text = io::read_input(file, io::kMaxRobotFileBytes);
    if (!text) throw RunError(text.error().message);
    json steps;
    try {
      const YAML::Node root = YAML::Load(*text);
      if (!root.IsMap() || !root["steps"] || !root["steps"].IsSequence())
        throw RunError(file + ": a program is a map with 'steps', a list of moves (to, lengths or point; law, T, payload, yaw, dwell)");
      steps = yaml_json(root["steps"]);
    } catch (const YAML::Exception& e) {
      throw RunError(file + ": not YAML (line " + std::to_string(e.mark.line + 1) + ")");
    }
    const Station st = find_station(c);
    const json b{{"steps", steps}};
    Reply r = request(st, http::verb::post, "program", &b);
    check(r);
    const int n = r.body["program"].get<int>();
    if (no_wait) {
      emit(g, r.body, fmt("program %d started: %zu steps\n", n, steps.size()));
      return 0;
    }
    catch_int();
    bool stopped = false;
    json out;
    int shown = 0;
    for (;;) {
      if (g_int && !stopped) {
        stopped = true;
        const json none = json::object();
        request(st, http::verb::post, "stop", &none);
      }
      Reply p = request(st, http::verb::get, "program");
      check(p);
      if (p.body.value("program", 0) == n && p.body.value("ended", false)) {
        out = p.body;
        break;
      }
      if (!g.json && isatty(STDERR_FILENO) && p.body.value("step", 0) != shown) {
        shown = p.body.value("step", 0);
        std::fprintf(stderr, "step %d of %d\n", shown, p.body.value("steps", 0));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    const std::string o = out["outcome"].get<std::string>();
    emit(g, out, fmt("program %d: %s, %d of %d steps", n, o.c_str(), out["steps_done"].get<int>(), out["steps"].get<int>()) +
                     (out.contains("why") ? " (" + out["why"].get<std::string>() + ")" : std::string()) + "\n");
    return o == "completed" ? 0 : o == "stopped" ? 5 : o == "refused" ? 2 : o == "lost" ? 3 : 4;
  });
}

// --- tripod log ------------------------------------------------------------------------------------------

int run_log(const Globals& g, const std::string& verb, const std::string& path, const std::string& move, const std::string& csv) {
  if (verb == "list") {
    const std::string dir = path.empty() ? "." : path;
    if (!std::filesystem::is_directory(dir)) throw UsageError("log list: " + dir + " is not a folder");
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".sqlite") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    json l = json::array();
    std::string t;
    for (const auto& f : files) {
      auto s = host::read_log(f);
      if (!s) {
        t += f + ": " + s.error().message + "\n";
        continue;
      }
      l.push_back({{"file", f}, {"moves", s->moves.size()}, {"samples", s->samples}, {"seconds", s->t_last - s->t_first}});
      t += fmt("%s: %zu moves, %lld samples, %.1f s\n", f.c_str(), s->moves.size(), (long long)s->samples, s->t_last - s->t_first);
    }
    emit(g, json{{"logs", l}}, t.empty() ? "no logs in " + dir + "\n" : t);
    return 0;
  }
  if (path.empty()) throw UsageError("log " + verb + ": FILE is required");
  auto s = host::read_log(path);
  if (!s) throw RunError(s.error().message);
  std::optional<host::LogMove> mv;
  if (!move.empty()) {
    const double n = parse_number("--move", move);
    for (const auto& m : s->moves)
      if (double(m.id) == n) mv = m;
    if (!mv) throw UsageError("--move: no move " + move + " in " + path + fmt(" (it has %zu)", s->moves.size()));
  }
  if (verb == "show") {
    json meta = json::object();
    for (const auto& [k, v] : s->meta) meta[k] = v;
    json moves = json::array();
    std::string t = path + "\n";
    for (const auto& [k, v] : s->meta) t += "  " + k + ": " + v + "\n";
    t += fmt("  %lld commands, %lld events, %lld previews, %lld telemetry samples over %.1f s\n", (long long)s->commands, (long long)s->events,
             (long long)s->plans, (long long)s->samples, s->t_last - s->t_first);
    for (const auto& m : s->moves) {
      if (mv && m.id != mv->id) continue;
      json mj = m.json.empty() ? json::object() : json::parse(m.json, nullptr, false);
      moves.push_back({{"move", m.id}, {"preview", m.preview}, {"kind", m.kind}, {"outcome", m.ended ? json(m.outcome) : json(nullptr)},
                       {"t_start", m.t_start}, {"t_end", m.ended ? json(m.t_end) : json(nullptr)}, {"first_sample", m.first_seq},
                       {"last_sample", m.last_seq}, {"summary", mj}});
      t += fmt("  move %lld (%s): %s", (long long)m.id, m.kind.c_str(), m.ended ? m.outcome.c_str() : "not ended (the log stops mid-move)");
      if (m.ended) t += fmt(", %.1f s, samples %u..%u", m.t_end - m.t_start, m.first_seq, m.last_seq);
      t += "\n";
    }
    json ev = json::array();
    for (const auto& [tt, e] : s->event_list) ev.push_back({{"t", tt}, {"event", e}});
    if (!mv) {
      const size_t from = s->event_list.size() > 40 ? s->event_list.size() - 40 : 0;
      if (from) t += fmt("  (the last 40 of %zu events)\n", s->event_list.size());
      for (size_t k = from; k < s->event_list.size(); ++k) t += fmt("  %.3f %s\n", s->event_list[k].first, s->event_list[k].second.c_str());
    }
    emit(g, json{{"file", path}, {"meta", meta}, {"commands", s->commands}, {"events", ev}, {"previews", s->plans}, {"samples", s->samples}, {"moves", moves}}, t);
    return 0;
  }
  if (verb == "export") {
    if (csv.empty()) throw UsageError("log export: --csv FILE is required");
    const uint32_t first = mv ? mv->first_seq : 0, last = mv ? (mv->last_seq ? mv->last_seq : UINT32_MAX) : UINT32_MAX;
    auto rows = host::read_log_samples(path, first, last);
    if (!rows) throw RunError(rows.error().message);
    const double rate = 1000;
    const uint64_t t0 = mv ? mv->start_tick : (rows->empty() ? 0 : rows->front().m.tick);
    std::vector<host::TelemetryRow> out;
    std::vector<std::string> words;
    for (const auto& r : *rows) {
      auto row = host::to_row(r.m, t0, rate);
      row.recovered = r.resent;
      out.push_back(row);
      words.push_back(r.words);
    }
    write_text(csv, telemetry_csv(out, &words));
    emit(g, json{{"csv", csv}, {"rows", out.size()}}, fmt("wrote %zu samples to %s\n", out.size(), csv.c_str()));
    return 0;
  }
  throw UsageError("log: expected list, show or export, got '" + verb + "'");
}

}  // namespace tripod::cli
