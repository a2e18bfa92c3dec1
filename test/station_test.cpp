// tripod station as processes, against tripod dcu-sim over UDP on 127.0.0.1: clients that hold, resume,
// stop and move again; a second client holding another's move; refusals that leave the unit ready; the
// one-shot commands refused while a station holds the DCU; a station killed mid-move (the DCU safe, the
// log readable); the HTTP edge (no token, a wrong one, another Origin or Host, malformed, oversized,
// 1000 connections at once); the WebSocket's watchers told of an E-stop. Every wait is bounded; every
// process is stopped at the end.
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <random>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "dcu/core.hpp"
#include "process_util.hpp"
#include "sim/plant.hpp"

namespace {

const char* kSpeed = "2";
const std::string kMove = "--to 0.1,1.4,0.2";      // link-sine, about 5 s of the DCU's time
const std::string kBack = "--to -0.2,1.2,0.6";

// an HTTP exchange over a socket of its own: the status and the body (the station closes after it)
struct Http {
  int code = 0;
  std::string head, body;
  json j() const { return json::parse(body, nullptr, false); }
};

Http http_raw(uint16_t port, const std::string& bytes, double timeout = 5) {
  Http h;
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(s);
    return h;
  }
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = send(s, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += size_t(n);
  }
  std::string in;
  const double end = now() + timeout;
  char buf[8192];
  while (now() < end) {
    pollfd pf{s, POLLIN, 0};
    if (poll(&pf, 1, 50) <= 0) continue;
    const ssize_t n = recv(s, buf, sizeof buf, 0);
    if (n <= 0) break;
    in.append(buf, size_t(n));
  }
  close(s);
  const auto sp = in.find(' ');
  if (in.rfind("HTTP/1.", 0) == 0 && sp != std::string::npos) h.code = std::atoi(in.c_str() + sp + 1);
  const auto b = in.find("\r\n\r\n");
  if (b != std::string::npos) h.head = in.substr(0, b), h.body = in.substr(b + 4);
  return h;
}

std::string request(const std::string& method, const std::string& path, uint16_t port, const std::string& token, const std::string& body = "",
                    const std::string& extra = "") {
  std::string r = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\nConnection: close\r\n";
  if (!token.empty()) r += "Authorization: Bearer " + token + "\r\n";
  if (!body.empty()) r += "Content-Type: application/json\r\n";
  r += extra;
  r += "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
  return r;
}

// a station in the background, its runtime folder in d, on the unit at url
struct StationProc {
  const Dir& d;
  pid_t pid = -1;
  std::string url, token;
  uint16_t port = 0;
  StationProc(const Dir& dir, const std::string& dcu, const std::string& key, const std::string& extra = "") : d(dir) {
    std::vector<std::string> a = {kTripod, "station", "--dcu", dcu, "--key", key, "--listen", "http://127.0.0.1:0", "--log", d.path,
                                  "--points", d / "points.yaml", "--ready", d / "station.ready"};
    for (auto& w : split(extra)) a.push_back(w);
    pid = spawn(a, d / "station.out", d / "station.err");
    EXPECT_TRUE(wait_file(d / "station.ready", 20)) << slurp(d / "station.err");
    url = slurp(d / "station.ready");
    while (!url.empty() && url.back() == '\n') url.pop_back();
    port = uint16_t(std::atoi(url.substr(url.rfind(':') + 1).c_str()));
    token = slurp(d / "run/tripod/station.token");
    while (!token.empty() && token.back() == '\n') token.pop_back();
  }
  Http get(const std::string& path) { return http_raw(port, request("GET", "/api/v1/" + path, port, token)); }
  Http post(const std::string& path, const std::string& body = "") { return http_raw(port, request("POST", "/api/v1/" + path, port, token, body)); }
  int stop() {
    if (pid < 0) return 0;
    kill(pid, SIGTERM);
    const int code = wait_for(pid, 20);
    pid = -1;
    return code;
  }
  ~StationProc() {
    if (pid > 0) kill(pid, SIGKILL), wait_for(pid, 5);
  }
};

// each test's own runtime folder (the station's token and address), as the clients find them
void runtime_in(const Dir& d) {
  fs::create_directories(d / "run");
  chmod((d / "run").c_str(), 0700);
  setenv("XDG_RUNTIME_DIR", (d / "run").c_str(), 1);
}

// the station's status until pred holds (or the time is up)
json status_until(StationProc& st, const std::function<bool(const json&)>& pred, double timeout) {
  const double end = now() + timeout;
  json j;
  Http h;
  while (now() < end) {
    h = st.get("status");
    j = h.j();
    if (j.is_object() && pred(j)) return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << "status never came: " << (j.is_discarded() ? "HTTP " + std::to_string(h.code) + " " + h.body : j.dump()) << "\nthe station said: "
                << slurp(st.d / "station.err");
  return j;
}

}  // namespace

TEST(Station, HoldFromAnotherClientThenResumeCompletesAsAnUninterruptedMove) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  // the status in words, and the measured pose as the DCU itself reports it
  Result r = tripod(d, "--json status");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.j()["state"]["word"], "ready");
  EXPECT_FALSE(r.j()["state"]["way_out"].get<std::string>().empty());
  const Result ds = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");  // looks without taking over
  ASSERT_EQ(ds.code, 0) << ds.err;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.j()["lengths"][i].get<double>(), ds.j()["measured"][i].get<double>(), 1e-3);
  EXPECT_NEAR(r.j()["pose"]["x"].get<double>(), -0.297, 2e-3);
  // an uninterrupted move, then one held by another client mid-way and resumed
  r = tripod(d, "--json move " + kMove + " --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const double plain = r.j()["move"]["final_error"].get<double>();
  EXPECT_LT(plain, 1e-3);
  r = tripod(d, "move " + kBack + " --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.2; }, 20);
  r = tripod(d, "hold");
  ASSERT_EQ(r.code, 0) << r.err;
  const json held = status_until(st, [](const json& j) { return j["state"]["word"] == "held"; }, 5);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the hold ramp is 0.25 s of the DCU's time
  const double p1 = st.get("status").j()["move"]["progress"].get<double>();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const json still = st.get("status").j();
  EXPECT_EQ(still["state"]["word"], "held") << still.dump();
  EXPECT_NEAR(still["move"]["progress"].get<double>(), p1, 1e-6) << "the clock moved while held";
  EXPECT_TRUE(still["fault"].is_null());
  // holding is never refused: a hold of a held move is an answer, not an error
  r = tripod(d, "hold");
  EXPECT_EQ(r.code, 0) << r.err;
  r = tripod(d, "resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(wait_for(mover, 60), 0) << slurp(d / "mv.err");
  const json mv = json::parse(slurp(d / "mv.out"))["move"];
  EXPECT_EQ(mv["outcome"], "completed");
  const double after_hold = mv["final_error"].get<double>();
  EXPECT_LT(after_hold, 1e-3);
  EXPECT_NEAR(after_hold, plain, 0.5e-3);
  EXPECT_EQ(mv["telemetry"]["lost"].get<int>(), 0);
  RecordProperty("final_error_plain_mm", std::to_string(plain * 1e3));
  RecordProperty("final_error_held_mm", std::to_string(after_hold * 1e3));
  // a resume with nothing held is refused (exit 4), and changes nothing
  r = tripod(d, "resume");
  EXPECT_EQ(r.code, 4);
  EXPECT_EQ(st.stop(), 0) << slurp(d / "station.err");
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
}

TEST(Station, StopEndsAtRestWithoutAFaultAndTheNextMoveIsTakenAtOnce) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.3; }, 20);
  Result r = tripod(d, "stop");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(wait_for(mover, 30), 5) << slurp(d / "mv.err");
  const json mv = json::parse(slurp(d / "mv.out"))["move"];
  EXPECT_EQ(mv["outcome"], "stopped");
  // not a "final error": where the rods stopped and what was still to go
  EXPECT_FALSE(mv.contains("final_error"));
  ASSERT_TRUE(mv["stopped_at"].is_object());
  EXPECT_GT(mv["distance_to_go"].get<double>(), 0.02);
  const json s = st.get("status").j();
  EXPECT_EQ(s["state"]["word"], "ready") << s.dump();
  EXPECT_TRUE(s["fault"].is_null());
  // the pose the move reported is where the rods stand
  EXPECT_NEAR(s["pose"]["x"].get<double>(), mv["stopped_at"]["x"].get<double>(), 1e-3);
  r = tripod(d, "--json move " + kMove + " --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["move"]["outcome"], "completed");
  EXPECT_LT(r.j()["move"]["final_error"].get<double>(), 1e-3);
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

TEST(Station, RefusedMovesLeaveTheUnitReady) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  // outside the service area: exit 2, the nearest point named, nothing run
  Result r = tripod(d, "move --to 3,3,3 --yes");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nearest reachable point"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--nearest"), std::string::npos) << r.err;
  r = tripod(d, "move --to 126,900,-275 --yes");  // millimetres given as metres
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("millimetres"), std::string::npos) << r.err;
  // infeasible: too short a duration; previewed, refused, not run
  r = tripod(d, "--json move " + kMove + " --T 0.5 --yes");
  EXPECT_EQ(r.code, 2) << r.out;
  const json pv = json::parse(r.out.substr(0, r.out.find('\n')), nullptr, false);
  ASSERT_TRUE(pv.is_object()) << r.out;
  EXPECT_FALSE(pv["preview"]["feasible"].get<bool>());
  EXPECT_FALSE(pv["preview"]["reasons"].empty());
  EXPECT_TRUE(pv["move"].is_null());
  // a preview not accepted runs nothing; a stale one is refused
  r = tripod(d, "--json move " + kMove);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string id = r.j()["preview"]["preview"];
  EXPECT_TRUE(r.j()["move"].is_null());
  const json s0 = st.get("status").j();
  EXPECT_EQ(s0["state"]["word"], "ready");
  EXPECT_TRUE(s0["last_move"].is_null()) << "a move ran without being accepted";
  // with --nearest: the nearest reachable point, and the answer says so
  r = tripod(d, "--json move --to 3,3,3 --nearest --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_FALSE(r.j()["preview"]["target_reachable"].get<bool>());
  EXPECT_TRUE(r.j()["preview"]["nearest_taken"].get<bool>());
  EXPECT_EQ(r.j()["move"]["outcome"], "completed");
  // the old preview is of another state now
  r = tripod(d, "go " + id);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("preview again"), std::string::npos) << r.err;
  const json s1 = st.get("status").j();
  EXPECT_EQ(s1["state"]["word"], "ready") << s1.dump();
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

TEST(Station, TaughtPointsAreGoneBackTo) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 4 --watchdog 0.2");  // (50 ms of wall time)
  StationProc st(d, sim.url, k);
  Result r = tripod(d, "--json teach home");
  ASSERT_EQ(r.code, 0) << r.err;
  const json home = r.j()["lengths"];
  struct stat sb {};
  ASSERT_EQ(stat((d / "points.yaml").c_str(), &sb), 0);
  r = tripod(d, "move " + kMove + " --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err;
  r = tripod(d, "--json points");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(r.j()["points"].size(), 1u);
  EXPECT_EQ(r.j()["points"][0]["name"], "home");
  r = tripod(d, "--json move --point home --yes", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["preview"]["kind"], "point");
  const json s = st.get("status").j();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(s["lengths"][i].get<double>(), home[i].get<double>(), 1e-3) << i;
  r = tripod(d, "move --point nowhere --yes");
  EXPECT_EQ(r.code, 2);
  r = tripod(d, "teach bad/name");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(st.stop(), 0);
}

TEST(Station, TheOneShotCommandsAreRefusedWhileAStationHoldsTheDcu) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kMove);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find(st.url), std::string::npos) << r.err;
  r = tripod(d, "dcu hold --dcu " + sim.url + " --key " + k);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("station"), std::string::npos) << r.err;
  // only looking is allowed: it does not take the unit over
  r = tripod(d, "dcu status --dcu " + sim.url + " --key " + k);
  EXPECT_EQ(r.code, 0) << r.err;
  // a second station is refused
  r = tripod(d, "station --dcu " + sim.url + " --key " + k + " --listen http://127.0.0.1:0 --log " + d.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("already runs"), std::string::npos) << r.err;
  // three clients at once while a move runs: one state, no session fought for
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  std::atomic<int> bad{0}, seen{0};
  std::vector<std::thread> ts;
  for (int c = 0; c < 3; ++c)
    ts.emplace_back([&] {
      for (int n = 0; n < 30; ++n) {
        const Http h = st.get("status");
        if (h.code != 200) ++bad;
        else ++seen;
        std::this_thread::sleep_for(std::chrono::milliseconds(30));
      }
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(wait_for(mover, 60), 0) << slurp(d / "mv.err");
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  // the station's session and the observers' looks: no other session took the unit
  EXPECT_LE(dj["hellos"].get<int>(), 3) << dj.dump();
}

TEST(Station, ASignalStopsTheMoveAtRestAndReleasesTheUnit) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.2; }, 20);
  EXPECT_EQ(st.stop(), 0) << slurp(d / "station.err");
  wait_for(mover, 10);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // six watchdog periods at speed 2
  const Result ds = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(ds.code, 0) << ds.err;
  const std::string names = ds.j()["status_names"].dump();
  EXPECT_EQ(names.find("watchdog"), std::string::npos) << names;
  EXPECT_EQ(names.find("running"), std::string::npos) << names;
  // the runtime folder has no station left
  EXPECT_FALSE(fs::exists(d / "run/tripod/station.json"));
  EXPECT_FALSE(fs::exists(d / "run/tripod/station.token"));
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

TEST(Station, KilledMidMoveTheDcuIsSafeAndTheLogReadable) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1");
  StationProc st(d, sim.url, k);
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.3; }, 20);
  kill(st.pid, SIGKILL);
  EXPECT_EQ(wait_for(st.pid, 5), -SIGKILL);
  st.pid = -1;
  EXPECT_EQ(wait_for(mover, 10), 3) << slurp(d / "mv.err");  // the client: no station
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const json dj = sim.stop();
  ASSERT_FALSE(dj["safe_state_after_last_frame_s"].is_null()) << dj.dump();
  EXPECT_LE(dj["safe_state_after_last_frame_s"].get<double>(), 0.101);
  EXPECT_GE(dj["safe_state_after_last_frame_s"].get<double>(), 0.099);
  EXPECT_TRUE(dj["safe_state"].get<bool>());
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  // the log: readable, the move not ended, its samples there to within a second of the end
  std::string log;
  for (const auto& e : fs::directory_iterator(d.path))
    if (e.path().extension() == ".sqlite") log = e.path().string();
  ASSERT_FALSE(log.empty());
  Result r = tripod(d, "--json log show " + log);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(r.j()["moves"].size(), 1u);
  EXPECT_TRUE(r.j()["moves"][0]["outcome"].is_null());
  r = tripod(d, "--json log export " + log + " --csv " + d / "all.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  uint64_t last_tick = 0;
  std::ifstream in(d / "all.csv");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    last_tick = std::max<uint64_t>(last_tick, std::stoull(f[2]));
  }
  // the DCU drove the rods until its watchdog tripped, 100 ticks after the station's last frame
  const uint64_t driven = dj["last_driven_tick"].get<uint64_t>();
  EXPECT_GE(last_tick + 100 + 1000, driven) << "the log misses more than its last second";
  RecordProperty("log_behind_last_frame_ms", std::to_string(double(driven) - 100 - double(last_tick)));
  // the station's runtime record is stale: a client is told no station runs
  r = tripod(d, "status");
  EXPECT_EQ(r.code, 3);
}

TEST(Station, TheEdgeRefusesWhatItShouldAndMovesNothing) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  struct stat sb {};
  ASSERT_EQ(stat((d / "run/tripod/station.token").c_str(), &sb), 0);
  EXPECT_EQ(sb.st_mode & 0777, 0600u);
  const json before = status_until(st, [](const json& j) { return j["lengths"].is_array(); }, 5);
  const uint16_t p = st.port;
  const std::string move = R"({"to":[0.1,1.4,0.2],"go":true})";
  // no token, a wrong one (of the same length too)
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, "", move)).code, 401);
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, "nottoken", move)).code, 401);
  std::string wrong = st.token;
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, wrong, move)).code, 401);
  // another origin, another Host (DNS rebinding), not JSON
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, move, "Origin: http://evil.example\r\n")).code, 403);
  {
    std::string req = request("POST", "/api/v1/move", p, st.token, move);
    req.replace(req.find("Host: 127.0.0.1"), 15, "Host: evil.example");
    EXPECT_EQ(http_raw(p, req).code, 421);
  }
  {
    std::string req = request("POST", "/api/v1/move", p, st.token, move);
    req.replace(req.find("application/json"), 16, "text/plain");
    EXPECT_EQ(http_raw(p, req).code, 415);
  }
  // malformed: not JSON, not an object, an unknown field (with the near miss named), a bad value
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, "{\"to\":[0.1,")).code, 400);
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, "[1,2,3]")).code, 400);
  Http h = http_raw(p, request("POST", "/api/v1/move", p, st.token, R"({"to":[0.1,1.4,0.2],"lw":"link-sine"})"));
  EXPECT_EQ(h.code, 400);
  EXPECT_NE(h.j()["error"].get<std::string>().find("did you mean 'law'"), std::string::npos) << h.body;
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, R"({"to":[0.1,1e400,0.2]})")).code, 400);
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, R"({"to":[0.1,1.4,0.2],"T":-1,"go":true})")).code, 400);
  EXPECT_EQ(http_raw(p, "\x16\x03\x01 not http at all\r\n\r\n").code, 400);
  EXPECT_EQ(http_raw(p, request("GET", "/api/v1/nosuch", p, st.token)).code, 404);
  EXPECT_EQ(http_raw(p, request("DELETE", "/api/v1/status", p, st.token)).code, 405);
  // oversized: a body past 64 KiB, headers past 8 KiB
  EXPECT_EQ(http_raw(p, request("POST", "/api/v1/move", p, st.token, "{\"to\":\"" + std::string(100000, 'x') + "\"}")).code, 413);
  EXPECT_EQ(http_raw(p, request("GET", "/api/v1/status", p, st.token, "", "X-Junk: " + std::string(10000, 'y') + "\r\n")).code, 431);
  // 1000 connections at once: each served or refused, the station alive
  rlimit rl{};
  getrlimit(RLIMIT_NOFILE, &rl);
  rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, 4096);
  setrlimit(RLIMIT_NOFILE, &rl);
  std::vector<int> socks;
  for (int n = 0; n < 1000; ++n) {
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(p);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (s >= 0 && connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) socks.push_back(s);
    else if (s >= 0) close(s);
  }
  EXPECT_GE(socks.size(), 900u);
  const std::string req = request("GET", "/api/v1/status", p, st.token);
  for (int s : socks) send(s, req.data(), req.size(), MSG_NOSIGNAL);
  int served = 0, refused = 0, silent = 0;
  for (int s : socks) {
    std::string in;
    char buf[4096];
    const double end = now() + 10;
    while (now() < end) {
      pollfd pf{s, POLLIN, 0};
      if (poll(&pf, 1, 20) <= 0) continue;
      const ssize_t n = recv(s, buf, sizeof buf, 0);
      if (n <= 0) break;
      in.append(buf, size_t(n));
    }
    close(s);
    if (in.rfind("HTTP/1.1 200", 0) == 0) ++served;
    else if (in.rfind("HTTP/1.1 503", 0) == 0 || in.empty()) ++refused;
    else ++silent;
  }
  EXPECT_EQ(silent, 0);
  EXPECT_GT(served, 0);
  RecordProperty("connections_served", served);
  RecordProperty("connections_refused", refused);
  // alive, and nothing moved
  const json after = st.get("status").j();
  ASSERT_TRUE(after.is_object());
  EXPECT_EQ(after["state"]["word"], "ready");
  EXPECT_TRUE(after["last_move"].is_null());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(after["lengths"][i].get<double>(), before["lengths"][i].get<double>(), 2e-4);
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

TEST(Station, WatchersAreToldOfAnEstopAndAForeignOriginIsRefused) {
  namespace net = boost::asio;
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  // a handshake's outcome (the stream closed again)
  auto try_ws = [&](const std::string& origin, const std::string& token, const std::string& agent = "") {
    net::io_context io;
    websocket::stream<net::ip::tcp::socket> w(io);
    beast::error_code e;
    w.next_layer().connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"), st.port), e);
    if (e) return e;
    w.set_option(websocket::stream_base::decorator([&](websocket::request_type& r) {
      if (!origin.empty()) r.set(beast::http::field::origin, origin);
      if (!agent.empty()) r.set(beast::http::field::user_agent, agent);
    }));
    w.handshake("127.0.0.1:" + std::to_string(st.port), "/api/v1/stream?token=" + token, e);
    return e;
  };
  EXPECT_TRUE(try_ws("http://evil.example", st.token)) << "a WebSocket from another origin was taken";
  EXPECT_TRUE(try_ws(st.url, std::string(st.token.size(), '0'))) << "a WebSocket with a wrong token was taken";
  EXPECT_FALSE(try_ws(st.url, st.token)) << "the station's own origin with its token was refused";
  // a browser's WebSocket without its Origin (a page of another site could leave it out): refused
  EXPECT_TRUE(try_ws("", st.token, "Mozilla/5.0 (X11; Linux x86_64)")) << "a browser's WebSocket without an Origin was taken";
  EXPECT_FALSE(try_ws("", st.token)) << "a client's WebSocket (no Origin, not a browser) with the token was refused";
  net::io_context ioc;
  websocket::stream<net::ip::tcp::socket> ws(ioc);
  ws.next_layer().connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"), st.port));
  ws.set_option(websocket::stream_base::decorator([&](websocket::request_type& r) { r.set(beast::http::field::origin, st.url); }));
  ws.handshake("127.0.0.1:" + std::to_string(st.port), "/api/v1/stream?token=" + st.token);
  // a move, an E-stop from another client: the watcher sees telemetry, then the E-stop
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.1; }, 20);
  Result r = tripod(d, "estop");
  ASSERT_EQ(r.code, 0) << r.err;
  bool telemetry = false, estop = false, latched = false;
  const timeval tv{0, 500000};
  setsockopt(ws.next_layer().native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const double end = now() + 10;
  while (now() < end && !(estop && latched)) {
    beast::flat_buffer b;
    beast::error_code rec;
    ws.read(b, rec);
    if (rec) continue;
    const json m = json::parse(beast::buffers_to_string(b.data()), nullptr, false);
    if (m["type"] == "telemetry") {
      telemetry = true;
      if (m["status"].get<uint32_t>() & dcu::kFaultEstop) latched = true;
    }
    if (m["type"] == "event" && m["kind"] == "estop") estop = true;
  }
  EXPECT_TRUE(telemetry);
  EXPECT_TRUE(estop);
  EXPECT_TRUE(latched);
  EXPECT_EQ(wait_for(mover, 10), 4) << slurp(d / "mv.err");
  const json mv = json::parse(slurp(d / "mv.out"))["move"];
  EXPECT_EQ(mv["outcome"], "estop");
  // the E-stop latches until cleared, and a move is refused meanwhile
  r = tripod(d, "move " + kMove + " --yes");
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("tripod clear"), std::string::npos) << r.err;
  r = tripod(d, "clear");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(st.get("status").j()["state"]["word"], "ready");
  beast::error_code cec;
  ws.close(websocket::close_code::normal, cec);
  EXPECT_EQ(st.stop(), 0);
  sim.stop();
}

TEST(Station, ItsOptionsAreChecked) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  Result r = tripod(d, "station --dcu udp://127.0.0.1:9 --key " + k + " --listen http://0.0.0.0:0 --log " + d.path);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--allow-remote"), std::string::npos) << r.err;
  r = tripod(d, "station --dcu udp://127.0.0.1:9 --key " + k + " --listen http://0.0.0.0:0 --allow-remote --log " + d.path);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--token-file"), std::string::npos) << r.err;
  r = tripod(d, "station --dcu udp://127.0.0.1:9 --key " + k + " --listen ftp://x --log " + d.path);
  EXPECT_EQ(r.code, 2);
  // no DCU there: exit 3 (its log records the refusal)
  r = tripod(d, "station --dcu udp://127.0.0.1:9 --key " + k + " --listen http://127.0.0.1:0 --log " + d.path, 30);
  EXPECT_EQ(r.code, 3);
  // clients without a station
  r = tripod(d, "status");
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("no station"), std::string::npos) << r.err;
  r = tripod(d, "move --to 0.1,1.4,0.2 --lengths 1,1,1,1");
  EXPECT_EQ(r.code, 2);
}

// The turntable's jog: while confirmed, the turntable turns at about its speed (targets a little ahead
// of it); its client killed, the targets stop and it rests within 200 ms of the DCU's time after the last
// confirmation, and stays there.
TEST(Station, TheTurntablesJogTurnsWhileConfirmedAndRestsWithin200msOfItsClientsDeath) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1");
  StationProc st(d, sim.url, k);
  const json before = status_until(st, [](const json& j) { return j["turntable"].is_number(); }, 5);
  const double a0 = before["turntable"].get<double>();
  Result r = tripod(d, "--json jog --turntable --speed -0.05 --for 2", 30);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["outcome"], "released");
  const double a1 = st.get("status").j()["turntable"].get<double>();
  EXPECT_LT(a1, a0 - 0.03) << "it turned the way asked";
  EXPECT_GT(a1, a0 - 0.05 * 2 - 0.01) << "no faster than asked";
  EXPECT_NEAR(r.j()["travelled"].get<double>(), a0 - a1, 2e-3);
  // faster than the station takes: held to 0.05 rad/s
  EXPECT_EQ(tripod(d, "jog --turntable --speed 0.3").code, 2);
  const pid_t jogger = spawn({kTripod, "jog", "--turntable", "--speed", "0.2"}, d / "jog.out", d / "jog.err");
  const json moving = status_until(st, [](const json& j) { return j["jog"].is_object() && j["jog"]["travelled"].get<double>() > 0.02; }, 10);
  EXPECT_NEAR(moving["jog"]["speed"].get<double>(), 0.05, 1e-9);
  const int n = moving["jog"]["jog"].get<int>();
  kill(jogger, SIGKILL);
  EXPECT_EQ(wait_for(jogger, 5), -SIGKILL);
  json out;
  const double end = now() + 5;
  while (now() < end) {
    out = st.get("moves/" + std::to_string(n)).j();
    if (out.value("ended", false)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(out.value("ended", false)) << out.dump();
  EXPECT_EQ(out["outcome"], "lapsed");
  ASSERT_TRUE(out["rest_after_last_renewal_s"].is_number()) << out.dump();
  EXPECT_LE(out["rest_after_last_renewal_s"].get<double>(), 0.200);
  const double rest = st.get("status").j()["turntable"].get<double>();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_NEAR(st.get("status").j()["turntable"].get<double>(), rest, 1e-3) << "it turned on after its rest";
  RecordProperty("turntable_rest_after_last_confirmation_s", std::to_string(out["rest_after_last_renewal_s"].get<double>()));
  std::printf("[ turntable] jogged %.4f rad in 2 s at 0.05 rad/s asked; killed, at rest %.3f s of the DCU's time after its last confirmation\n",
              a0 - a1, out["rest_after_last_renewal_s"].get<double>());
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

TEST(Station, AJogWhoseClientIsKilledComesToRestWithin200msOfItsLastConfirmation) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1");
  StationProc st(d, sim.url, k);
  const json before = status_until(st, [](const json& j) { return j["lengths"].is_array(); }, 5);
  const pid_t jogger = spawn({kTripod, "jog", "--rod", "1", "--speed", "0.8"}, d / "jog.out", d / "jog.err");
  // (its knots run a fifth of a second ahead of the rod)
  const json moving = status_until(st, [](const json& j) { return j["jog"].is_object() && j["jog"]["travelled"].get<double>() > 0.025; }, 10);
  EXPECT_EQ(moving["state"]["word"], "jogging");
  const int n = moving["jog"]["jog"].get<int>();
  kill(jogger, SIGKILL);
  EXPECT_EQ(wait_for(jogger, 5), -SIGKILL);
  json out;
  const double end = now() + 5;
  while (now() < end) {
    out = st.get("moves/" + std::to_string(n)).j();
    if (out.value("ended", false)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(out.value("ended", false)) << out.dump();
  EXPECT_EQ(out["outcome"], "lapsed");
  ASSERT_TRUE(out["rest_after_last_renewal_s"].is_number()) << out.dump();
  // the lease (120 ms), its ramp (50 ms) and a telemetry sample's 10 ms: within 200 ms of DCU time
  EXPECT_LE(out["rest_after_last_renewal_s"].get<double>(), 0.200);
  RecordProperty("rest_after_last_confirmation_s", std::to_string(out["rest_after_last_renewal_s"].get<double>()));
  // the rod moved, the others did not; all at rest and braked, no fault. Lengths averaged over ten
  // samples (a reading's noise is a count or two, 0.15 mm a count)
  auto mean_lengths = [&] {
    std::array<double, 4> m{};
    for (int k = 0; k < 10; ++k) {
      const Http h = st.get("status");
      const json j = h.j();
      if (!j.is_object() || !j["lengths"].is_array()) {
        ADD_FAILURE() << "status: " << h.code << " " << h.head << " " << h.body;
        return m;
      }
      for (int i = 0; i < 4; ++i) m[i] += j["lengths"][i].get<double>() / 10;
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
    }
    return m;
  };
  const auto rest = mean_lengths();
  EXPECT_GT(rest[0] - before["lengths"][0].get<double>(), 0.01);
  for (int i = 1; i < 4; ++i) EXPECT_NEAR(rest[i], before["lengths"][i].get<double>(), 1e-3);
  EXPECT_TRUE(st.get("status").j()["fault"].is_null());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto later = mean_lengths();
  EXPECT_NEAR(later[0], rest[0], 1e-4) << "still moving";
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
}

TEST(Station, JogsStopAtTheEdgeOfTheirReachWithinEveryLimit) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 2");
  StationProc st(d, sim.url, k);
  // rod 4 retracted at its full speed, far longer than its 57 mm to the range's end take
  Result r = tripod(d, "--json jog --rod 4 --speed -1 --for 2.5", 30);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.j()["at_edge"].get<bool>()) << r.out;
  const double l4 = r.j()["lengths"][3].get<double>();
  EXPECT_GE(l4, 0.843 + 0.002);  // never past the DCU's soft limit
  EXPECT_LE(l4, 0.843 + 0.0025 + 1e-3);  // and right up to the plan's margin
  // the gripper up along z until the service area's edge: the end within every limit
  r = tripod(d, "--json jog --axis z --speed 0.08 --for 6", 30);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.j()["at_edge"].get<bool>()) << r.out;
  const json l = r.j()["lengths"];
  r = tripod(d, "--json fk --l " + std::to_string(l[0].get<double>()) + "," + std::to_string(l[1].get<double>()) + "," +
                    std::to_string(l[2].get<double>()) + "," + std::to_string(l[3].get<double>()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.j()["within_limits"].get<bool>()) << r.out;
  // a jog with nowhere to go is refused, and moves are refused while one runs
  r = tripod(d, "jog --rod 4 --speed -1 --for 0.5");
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("no room"), std::string::npos) << r.err;
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
}

TEST(Station, AProgramRunsItsStepsInTurnAndIsHeldAndStoppedLikeAMove) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 4 --watchdog 0.2");  // (50 ms of wall time)
  StationProc st(d, sim.url, k);
  Result r = tripod(d, "--json teach start");
  ASSERT_EQ(r.code, 0) << r.err;
  const json home = r.j()["lengths"];
  std::ofstream(d / "prog.yaml") << "steps:\n  - to: [0.1, 1.4, 0.2]\n    dwell: 0.5\n  - to: [-0.2, 1.2, 0.6]\n    law: line-cubic\n  - point: start\n";
  r = tripod(d, "--json program " + d / "prog.yaml", 120);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["outcome"], "completed");
  EXPECT_EQ(r.j()["steps_done"].get<int>(), 3);
  ASSERT_EQ(r.j()["moves"].size(), 3u);
  const json s = st.get("status").j();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(s["lengths"][i].get<double>(), home[i].get<double>(), 1e-3);
  // the second move was the line law asked for, and each ran to completion
  for (int m : {1, 2, 3}) EXPECT_EQ(st.get("moves/" + std::to_string(m)).j()["outcome"], "completed") << m;
  EXPECT_EQ(st.get("moves/2").j()["law"], "line-cubic");
  // a step that cannot be taken ends the program there, the steps before it done
  std::ofstream(d / "bad.yaml") << "steps:\n  - to: [0.1, 1.4, 0.2]\n  - to: [3, 3, 3]\n  - point: start\n";
  r = tripod(d, "--json program " + d / "bad.yaml", 120);
  EXPECT_EQ(r.code, 2) << r.err << r.out;
  EXPECT_EQ(r.j()["outcome"], "refused");
  EXPECT_EQ(r.j()["steps_done"].get<int>(), 1);
  EXPECT_NE(r.j()["why"].get<std::string>().find("step 2"), std::string::npos) << r.out;
  // a step with a mistyped field is refused before anything moves
  std::ofstream(d / "typo.yaml") << "steps:\n  - point: start\n  - to: [0.1, 1.4, 0.2]\n    dwel: 1\n";
  r = tripod(d, "program " + d / "typo.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("did you mean 'dwell'"), std::string::npos) << r.err;
  EXPECT_TRUE(st.get("status").j()["move"].is_null());
  // held mid-move and resumed: it completes; stopped: it ends there (exit 5). From the start, so that
  // its first step is a move of some length
  ASSERT_EQ(tripod(d, "move --point start --yes", 60).code, 0);
  const pid_t runner = spawn({kTripod, "--json", "program", d / "prog.yaml"}, d / "pg.out", d / "pg.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.3; }, 20);
  ASSERT_EQ(tripod(d, "hold").code, 0);
  status_until(st, [](const json& j) { return j["state"]["word"] == "held"; }, 5);
  EXPECT_EQ(st.get("status").j()["program"]["phase"], "moving");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(tripod(d, "resume").code, 0);
  status_until(st, [](const json& j) { return j["program"].is_object() && j["program"]["step"].get<int>() == 2 && j["move"].is_object(); }, 20);
  ASSERT_EQ(tripod(d, "stop").code, 0);
  EXPECT_EQ(wait_for(runner, 30), 5) << slurp(d / "pg.err");
  // held between its moves: the dwell waits; a program that is held is said so
  std::ofstream(d / "dwell.yaml") << "steps:\n  - point: start\n    dwell: 4\n  - to: [0.1, 1.4, 0.2]\n";
  const pid_t dweller = spawn({kTripod, "--json", "program", d / "dwell.yaml"}, d / "dw.out", d / "dw.err");
  status_until(st, [](const json& j) { return j["program"].is_object() && j["program"]["phase"] == "dwelling"; }, 20);
  ASSERT_EQ(tripod(d, "hold").code, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // more than its 4 s of dwell at speed 4
  const json held = st.get("status").j();
  EXPECT_EQ(held["state"]["word"], "held") << held.dump();
  EXPECT_EQ(held["program"]["step"].get<int>(), 2);
  EXPECT_TRUE(held["move"].is_null()) << "the dwell ran on while held";
  ASSERT_EQ(tripod(d, "resume").code, 0);
  EXPECT_EQ(wait_for(dweller, 60), 0) << slurp(d / "dw.err");
  EXPECT_EQ(json::parse(slurp(d / "dw.out"))["outcome"], "completed");
  const json pg = json::parse(slurp(d / "pg.out"));
  EXPECT_EQ(pg["outcome"], "stopped");
  EXPECT_EQ(pg["steps_done"].get<int>(), 1);
  EXPECT_EQ(st.get("status").j()["state"]["word"], "ready");
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
}

// Re-targeting: a move taken over ten times in a row, each time to a random new target while it runs
// (through the API, and once through the CLI). Every re-target certified; the DCU's own account of its
// program speed (fed forward, tick to tick) has no step larger than a rod's drive can follow in one
// control step (its unloaded speed over its 20 ms lag, docs/drives.md: 3.25 mm/s in 1 ms); the move
// completes at the last target as an uninterrupted move would.
TEST(Station, ReTargetingTakesOverARunningMoveTenTimesWithTheRodSpeedsContinuous) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--T", "12", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.05; }, 20);
  std::mt19937_64 rng(20);
  std::uniform_real_distribution<double> ux(-0.2, 0.1), uy(1.2, 1.4), uz(0.2, 0.6), u01(0, 1);
  double step_max = 0;
  std::array<double, 3> last{};
  int taken = 0;
  for (int i = 0; i < 10; ++i) {
    last = {ux(rng), uy(rng), uz(rng)};
    json b{{"to", {last[0], last[1], last[2]}}, {"go", true}};
    if (i == 4) {
      // a duration asked for: that one if it is certified; else refused with its reason, and the move
      // runs on as it was (from a move riding a rod's speed limit few durations are)
      json bt = b;
      bt["T"] = 7.5;
      const Http ht = st.post("move", bt.dump());
      const json at = ht.j();
      if (at.value("feasible", false)) {
        EXPECT_DOUBLE_EQ(at["taken"]["T"].get<double>(), 7.5);
        ++taken;
      } else {
        EXPECT_FALSE(at["reasons"].empty()) << ht.body;
        EXPECT_FALSE(at.contains("taken"));
        const json sn = st.get("status").j();
        EXPECT_EQ(sn["move"]["move"].get<int>(), 1) << sn.dump();
      }
    }
    Http h;
    if (i == 7) {
      // through the CLI, as an operator would
      char to[96];
      std::snprintf(to, sizeof to, "%.6f,%.6f,%.6f", last[0], last[1], last[2]);
      const Result r = tripod(d, std::string("--json move --to ") + to + " --yes --no-wait", 30);
      ASSERT_EQ(r.code, 0) << r.err << r.out;
      h.code = 200, h.body = r.j()["preview"].dump();
    } else {
      h = st.post("move", b.dump());
    }
    ASSERT_EQ(h.code, 200) << "re-target " << i + 1 << ": " << h.body;
    const json a = h.j();
    ASSERT_EQ(a["retarget"].get<int>(), 1) << a.dump();  // (the running move's number)
    ASSERT_TRUE(a["taken"].is_object()) << a.dump();
    const json& t = a["taken"];
    EXPECT_EQ(t["retarget"].get<int>(), taken + 1);
    EXPECT_NE(t["certificate"].get<std::string>().find("certified feasible"), std::string::npos) << t.dump();
    ++taken;
    // the next one some way into this one's blend, while it still runs
    const double T = t["T"].get<double>(), wait_dcu = std::max(0.0, std::min(T * (0.15 + 0.35 * u01(rng)), T - 1.2));
    std::this_thread::sleep_for(std::chrono::milliseconds(int(1000 * wait_dcu / std::atof(kSpeed))));
  }
  EXPECT_EQ(wait_for(mover, 120), 0) << slurp(d / "mv.err");
  const json mv = json::parse(slurp(d / "mv.out"))["move"];
  EXPECT_EQ(mv["outcome"], "completed") << mv.dump();
  // completed where the DCU finds every rod within its 1 mm of the end; then held there
  EXPECT_LT(mv["final_error"].get<double>(), 2e-3) << mv.dump();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mv["target"][c].get<double>(), last[c], 1e-9);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const json pose = st.get("status").j()["pose"];
  const double settled = std::hypot(pose["x"].get<double>() - last[0], pose["y"].get<double>() - last[1], pose["z"].get<double>() - last[2]);
  EXPECT_LT(settled, 1e-3) << pose.dump();  // (the DCU's done tolerance: 1 mm)
  ASSERT_EQ(int(mv["retargets"].size()), taken);
  EXPECT_GE(taken, 10);
  for (const auto& rt : mv["retargets"]) step_max = std::max(step_max, rt["speed_step_at_splice"].get<double>());
  EXPECT_EQ(mv["telemetry"]["lost"].get<int>(), 0);
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  const sim::ActuatorParams drive;
  const double per_step = drive.speed_unloaded / drive.tau * 1e-3;  // [m/s] in one 1 ms control step
  const double dcu_step = dj["feed_speed_step_max"]["m_s"].get<double>();
  EXPECT_LT(dcu_step, per_step) << dj["feed_speed_step_max"].dump();
  EXPECT_LT(step_max, per_step);
  std::printf("[ retarget ] %d re-targets, all certified; the program speed's largest step at a splice %.3f mm/s (knot to knot), the DCU's largest "
              "tick to tick over the whole move %.3f mm/s, against %.2f mm/s a drive follows in one control step; final error %.3f mm when done, %.3f mm settled\n",
              taken, step_max * 1e3, dcu_step * 1e3, per_step * 1e3, mv["final_error"].get<double>() * 1e3, settled * 1e3);
  RecordProperty("speed_step_at_splice_mm_s", std::to_string(step_max * 1e3));
  RecordProperty("dcu_feed_step_max_mm_s", std::to_string(dcu_step * 1e3));
  // the page of the move from the station's log alone: its program and measured lengths, every sample
  std::string log;
  for (const auto& e : fs::directory_iterator(d.path))
    if (e.path().extension() == ".sqlite") log = e.path().string();
  ASSERT_FALSE(log.empty());
  const Result rp = tripod(d, "--json report --from-log " + log + " --move 1 --out " + d / "m1.html", 120);
  ASSERT_EQ(rp.code, 0) << rp.err;
  EXPECT_EQ(rp.j()["samples"].get<int>(), mv["telemetry"]["expected"].get<int>());
  EXPECT_NEAR(rp.j()["contour_max"].get<double>(), mv["contour_max"].get<double>(), 1e-3);
  EXPECT_GT(fs::file_size(d / "m1.html"), 100000u);
  EXPECT_EQ(tripod(d, "report --from-log " + log + " --move 9").code, 2);
}

TEST(Station, TheFirmwareInQemuIsHeldResumedAndJoggedThroughTheStation) {
  // the main path on the DCU's own firmware (held and resumed, re-targeted, jogged), its host link a pseudo-terminal as a board's serial line
  // would be, at pil --pty's default pace (0.1 of real time)
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim fw(d, "pil --pty " + d / "fw.pty" + " --key " + k, "fw");
  StationProc st(d, fw.url, k);
  const pid_t mover = spawn({kTripod, "--json", "move", "--to", "-0.1,1.3,0.5", "--T", "3.5", "--yes"}, d / "mv.out", d / "mv.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.3; }, 120);
  ASSERT_EQ(tripod(d, "hold").code, 0);
  status_until(st, [](const json& j) { return j["state"]["word"] == "held"; }, 30);
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // (0.3 s of the firmware's time)
  EXPECT_EQ(st.get("status").j()["state"]["word"], "held");
  ASSERT_EQ(tripod(d, "resume").code, 0);
  EXPECT_EQ(wait_for(mover, 180), 0) << slurp(d / "mv.err");
  const json mv = json::parse(slurp(d / "mv.out"))["move"];
  EXPECT_EQ(mv["outcome"], "completed");
  EXPECT_LT(mv["final_error"].get<double>(), 0.5e-3);
  EXPECT_EQ(mv["telemetry"]["lost"].get<int>(), 0);
  // a move re-targeted mid-way: the firmware takes the splice, and the move ends at the new target
  const pid_t mover2 = spawn({kTripod, "--json", "move", "--to", "0.1,1.4,0.2", "--T", "3.5", "--yes"}, d / "mv2.out", d / "mv2.err");
  status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.25; }, 120);
  const Http h = st.post("move", json{{"to", {-0.1, 1.3, 0.5}}, {"go", true}}.dump());
  ASSERT_EQ(h.code, 200) << h.body;
  ASSERT_TRUE(h.j().contains("taken")) << h.body;
  EXPECT_NE(h.j()["taken"]["certificate"].get<std::string>().find("certified feasible"), std::string::npos) << h.body;
  EXPECT_EQ(wait_for(mover2, 180), 0) << slurp(d / "mv2.err");
  const json mv2 = json::parse(slurp(d / "mv2.out"))["move"];
  EXPECT_EQ(mv2["outcome"], "completed");
  EXPECT_EQ(mv2["retargets"].size(), 1u);
  EXPECT_NEAR(mv2["target"][0].get<double>(), -0.1, 1e-9);
  EXPECT_LT(mv2["final_error"].get<double>(), 2e-3);
  // a jog, under the firmware's lease
  const Result r = tripod(d, "--json jog --rod 2 --speed 0.5 --for 4", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["outcome"], "released");
  EXPECT_GT(r.j()["travelled"].get<double>(), 0.002);
  EXPECT_EQ(st.stop(), 0) << slurp(d / "station.err");
  const json fj = fw.stop();
  EXPECT_EQ(fj["commands_outside_limits"].get<int>(), 0);
}

namespace {

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

double cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream f(all.substr(all.rfind(')') + 2));
  std::vector<std::string> v;
  for (std::string w; f >> w;) v.push_back(w);
  return v.size() > 13 ? double(std::stoll(v[11]) + std::stoll(v[12])) / double(sysconf(_SC_CLK_TCK)) : -1;
}

double env_number(const char* name, double dflt) {
  const char* v = std::getenv(name);
  return v && *v ? std::atof(v) : dflt;
}

}  // namespace

// A soak (scripts/soak.sh runs it for an hour of the DCU's time): 60 cycles of moves, holds, stops,
// re-targets, jogs and taught points spread over TRIPOD_SOAK_DCU_S seconds of the DCU's time (default 300) at
// dcu-sim --speed TRIPOD_SOAK_SPEED (default 5), the station idle between them. The station's memory
// at the start and the end, its processor time, the log's size, and every sample accounted for.
TEST(Station, Soak) {
  const double dcu_s = env_number("TRIPOD_SOAK_DCU_S", 300), speed = env_number("TRIPOD_SOAK_SPEED", 5);
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  // the DCU's watchdog given the wall-clock time it has on a real machine (0.1 s at speed 1): sped up,
  // its own 0.1 s of DCU time is 20 ms of wall time at speed 5, which one hiccup of a loaded 2-core
  // machine takes; the watchdog itself is tested at speed 1 (Control.TheWatchdogTimeIsMeasuredFromTheLastFrame)
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + std::to_string(speed) + " --watchdog " + std::to_string(0.1 * speed));
  // TRIPOD_SOAK_REALTIME: the station under SCHED_FIFO at that priority (station --realtime)
  const std::string rt = std::getenv("TRIPOD_SOAK_REALTIME") ? std::getenv("TRIPOD_SOAK_REALTIME") : "";
  StationProc st(d, sim.url, k, rt.empty() ? "" : "--realtime " + rt);
  const json s0 = status_until(st, [](const json& j) { return j["lengths"].is_array(); }, 5);
  const uint32_t seq0 = s0["sample"].get<uint32_t>();
  auto dcu_time = [&] { return double(st.get("status").j()["sample"].get<uint32_t>() - seq0) * 0.01; };
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const long rss0 = rss_kib(st.pid);
  const double cpu0 = cpu_s(st.pid), wall0 = now();
  const std::vector<std::string> targets = {"0.1,1.4,0.2", "-0.2,1.2,0.6", "0,1.3,0.4", "-0.1,1.3,0.5"};
  std::map<std::string, int> outcomes;
  int bad = 0;
  for (int i = 0; i < 60; ++i) {
    const double cycle_end = dcu_s * double(i + 1) / 60;
    // the target: the next in turn, or for a move to be held, stopped or re-targeted mid-way the farthest
    // from here
    std::string to = targets[size_t(i) % targets.size()];
    if (i % 6 == 0 || i % 6 == 1 || i % 6 == 3) {
      const json here = st.get("status").j()["pose"];
      double far = -1;
      for (const auto& t : targets) {
        double x, y, z;
        std::sscanf(t.c_str(), "%lf,%lf,%lf", &x, &y, &z);
        const double dd = std::hypot(x - here["x"].get<double>(), y - here["y"].get<double>(), z - here["z"].get<double>());
        if (dd > far) far = dd, to = t;
      }
    }
    if (i % 6 == 2) {
      const Result r = tripod(d, "--json jog --rod " + std::to_string(i % 4 + 1) + " --speed " + (i % 12 < 6 ? "0.5" : "-0.5") + " --for 0.1", 30);
      outcomes[r.code == 0 ? "jog " + r.j()["outcome"].get<std::string>() : "jog refused"]++;
    } else if (i % 6 == 0 || i % 6 == 1) {
      // a move held (then resumed) or stopped mid-way by another client
      const pid_t mover = spawn({kTripod, "--json", "move", "--to", to, "--yes"}, d / "mv.out", d / "mv.err");
      status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.2; }, 30);
      // (through the API itself: at ten times real time a client process takes a good part of the move
      // to start)
      if (i % 6 == 0) {
        const Http h = st.post("hold");
        EXPECT_EQ(h.code, 200);
        EXPECT_FALSE(h.j().contains("note")) << "nothing was held: " << h.body;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        EXPECT_EQ(st.post("resume").code, 200);
      } else {
        EXPECT_EQ(st.post("stop").code, 200);
      }
      const int code = wait_for(mover, 60);
      const json mv = json::parse(slurp(d / "mv.out"), nullptr, false);
      const std::string o = mv.is_object() ? mv["move"].value("outcome", std::string("?")) : "?";
      outcomes["move " + o]++;
      bad += !((i % 6 == 0 && o == "completed" && code == 0) || (i % 6 == 1 && o == "stopped" && code == 5));
    } else if (i % 6 == 5 && i % 12 == 5) {
      EXPECT_EQ(tripod(d, "teach p" + std::to_string(i)).code, 0);
      outcomes["teach"]++;
    } else if (i % 6 == 3) {
      // a move re-targeted mid-way by another client, to the next target in turn
      const pid_t mover = spawn({kTripod, "--json", "move", "--to", to, "--yes"}, d / "mv.out", d / "mv.err");
      status_until(st, [](const json& j) { return j["move"].is_object() && j["move"].value("progress", 0.0) > 0.2; }, 30);
      const size_t at = size_t(std::find(targets.begin(), targets.end(), to) - targets.begin());
      const std::string next = targets[(at + 2) % targets.size()];
      double x, y, z;
      std::sscanf(next.c_str(), "%lf,%lf,%lf", &x, &y, &z);
      const Http h = st.post("move", json{{"to", {x, y, z}}, {"go", true}}.dump());
      const bool taken = h.code == 200 && h.j().contains("taken");
      EXPECT_TRUE(taken) << "cycle " << i << ": the re-target: " << h.code << " " << h.body;
      const int code = wait_for(mover, 60);
      const json mv = json::parse(slurp(d / "mv.out"), nullptr, false);
      const std::string o = mv.is_object() ? mv["move"].value("outcome", std::string("?")) : "?";
      outcomes[taken ? "move re-targeted, " + o : "re-target refused (" + std::to_string(h.code) + "), " + o]++;
      bad += !(taken && o == "completed" && code == 0);
    } else {
      const Result r = tripod(d, "--json move " + (i % 6 == 5 ? "--point p" + std::to_string(i - 6) : "--to " + to) + " --yes", 60);
      const std::string o = r.code == 0 ? r.j()["move"]["outcome"].get<std::string>() : "refused";
      outcomes["move " + o]++;
      bad += o != "completed";
    }
    // idle until the cycle's share of the DCU's time has passed
    while (dcu_time() < cycle_end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const json sn = st.get("status").j();
    ASSERT_TRUE(sn["fault"].is_null()) << "cycle " << i << ": the station's longest gap " << sn["station"]["loop_max_gap_s"] << " s: " << sn.dump();
  }
  const json s1 = st.get("status").j();
  const long rss1 = rss_kib(st.pid);
  const double cpu = cpu_s(st.pid) - cpu0, wall = now() - wall0;
  const double dcu_hours = dcu_time() / 3600;
  const auto& smp = s1["link"]["samples"];
  EXPECT_EQ(smp["missing"].get<int>(), 0) << s1.dump();
  EXPECT_EQ(smp["expected"].get<int>(), smp["received"].get<int>() + smp["recovered"].get<int>()) << s1.dump();
  EXPECT_EQ(bad, 0);
  EXPECT_TRUE(s1["fault"].is_null());
  EXPECT_EQ(st.stop(), 0);
  const json dj = sim.stop();
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  // the log: every sample there
  uintmax_t log_bytes = 0;
  std::string log;
  for (const auto& e : fs::directory_iterator(d.path))
    if (e.path().string().find(".sqlite") != std::string::npos) {
      log_bytes += e.file_size();
      if (e.path().extension() == ".sqlite") log = e.path().string();
    }
  const Result ls = tripod(d, "--json log show " + log, 60);
  ASSERT_EQ(ls.code, 0) << ls.err;
  EXPECT_GE(ls.j()["samples"].get<int64_t>(), smp["expected"].get<int64_t>());
  std::string o;
  for (const auto& [name, n] : outcomes) o += (o.empty() ? "" : ", ") + name + " " + std::to_string(n);
  std::printf("[ soak     ] %.0f s of DCU time at speed %g (%.0f s of wall time): %s\n", dcu_hours * 3600, speed, wall, o.c_str());
  std::printf("[ soak     ] the station's loop: its longest gap %.1f ms\n", s1["station"]["loop_max_gap_s"].get<double>() * 1e3);
  std::printf("[ soak     ] station memory %ld -> %ld KiB, CPU %.1f %% of one core, log %.1f MiB (%.1f MiB per hour of DCU time), samples %d expected, %d received, %d recovered, %d missing\n",
              rss0, rss1, 100 * cpu / wall, double(log_bytes) / 1048576, double(log_bytes) / 1048576 / dcu_hours, smp["expected"].get<int>(),
              smp["received"].get<int>(), smp["recovered"].get<int>(), smp["missing"].get<int>());
  RecordProperty("rss_start_kib", rss0);
  RecordProperty("rss_end_kib", rss1);
  RecordProperty("cpu_percent", std::to_string(100 * cpu / wall));
  RecordProperty("log_mib_per_dcu_hour", std::to_string(double(log_bytes) / 1048576 / dcu_hours));
}

// Control (docs/station.md): a console commands only while it holds control, which it takes while its
// stream is open and loses when that closes; the command line's clients command while none holds it;
// Hold and E-stop are everyone's. And the console's own files: no token, but the Host and Origin rules.
TEST(Station, TheEdgeGivesControlToOneConsoleAtATime) {
  namespace net = boost::asio;
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  StationProc st(d, sim.url, k);
  const uint16_t p = st.port;
  auto as = [&](const std::string& session, const std::string& method, const std::string& path, const std::string& body = "") {
    return http_raw(p, request(method, "/api/v1/" + path, p, st.token, body, session.empty() ? "" : "X-Tripod-Session: " + session + "\r\n"));
  };
  const std::string go = "{\"to\":[0.1,1.4,0.2],\"go\":true}";
  // a console without control: its commands refused, its preview and its hold not
  EXPECT_EQ(as("c1", "POST", "move", go).code, 409);
  EXPECT_EQ(as("c1", "POST", "move", go).j()["code"], "control");
  EXPECT_EQ(as("c1", "POST", "move", "{\"to\":[0.1,1.4,0.2]}").code, 200);
  EXPECT_EQ(as("c1", "POST", "hold").code, 200);
  EXPECT_EQ(as("c1", "POST", "control", "{\"take\":true}").code, 409) << "control taken with no stream open";
  EXPECT_EQ(as("bad session!", "GET", "status").code, 400);
  // its stream open: it takes control
  net::io_context ioc;
  auto ws = std::make_unique<websocket::stream<net::ip::tcp::socket>>(ioc);
  ws->next_layer().connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"), p));
  ws->handshake("127.0.0.1:" + std::to_string(p), "/api/v1/stream?token=" + st.token + "&session=c1");
  Http h = as("c1", "POST", "control", "{\"take\":true}");
  ASSERT_EQ(h.code, 200) << h.body;
  EXPECT_TRUE(h.j()["control"]["yours"].get<bool>());
  EXPECT_FALSE(as("", "GET", "status").j()["control"]["yours"].get<bool>());
  // the command line's client and another console: refused their commands, not their hold or E-stop
  EXPECT_EQ(as("", "POST", "move", go).code, 409);
  EXPECT_EQ(as("", "POST", "stop").code, 409);
  EXPECT_EQ(as("c2", "POST", "resume").code, 409);
  EXPECT_EQ(as("c2", "POST", "teach", "{\"name\":\"x\"}").code, 409);
  EXPECT_EQ(as("c2", "POST", "jog", "{\"rod\":1,\"speed\":0.2}").code, 409);
  EXPECT_EQ(as("c2", "POST", "program", "{\"steps\":[{\"to\":[0.1,1.4,0.2]}]}").code, 409);
  EXPECT_EQ(as("", "POST", "hold").code, 200);
  EXPECT_EQ(as("c2", "POST", "estop").code, 200);
  EXPECT_EQ(as("c2", "POST", "clear").code, 409);
  // the holder commands
  EXPECT_EQ(as("c1", "POST", "clear").code, 200);
  h = as("c1", "POST", "move", go);
  ASSERT_EQ(h.code, 200) << h.body;
  EXPECT_TRUE(h.j()["started"].get<bool>());
  // a hold at once, before the DCU has started the program it is streamed: held as it starts
  h = as("", "POST", "hold");
  EXPECT_EQ(h.code, 200) << h.body;
  EXPECT_EQ(h.j().value("note", std::string()), "the move is held as it starts") << h.body;
  json held = status_until(st, [](const json& j) { return j["state"]["word"] == "held"; }, 10);
  // (from rest: the hold's ramp, and on a loaded machine the telemetry's own lag, end first; "held" is
  // said as the HOLD is taken)
  double p0 = held["move"].value("progress", 1.0);
  for (int k = 0; k < 20; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const double p = st.get("status").j()["move"].value("progress", 1.0);
    if (std::abs(p - p0) < 1e-4) break;
    p0 = p;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const json after = st.get("status").j();
  EXPECT_EQ(after["state"]["word"], "held") << after.dump();
  ASSERT_TRUE(after["move"].is_object()) << "the held move ended: " << after.dump();
  EXPECT_LT(p0, 0.2) << "the move went far before it was held";
  EXPECT_NEAR(after["move"].value("progress", 1.0), p0, 0.02) << "a held move went on";
  EXPECT_EQ(as("c1", "POST", "resume").code, 200);
  json done = status_until(st, [](const json& j) { return j["move"].is_null() && j["last_move"].is_object(); }, 30);
  EXPECT_EQ(done["last_move"]["outcome"], "completed") << done.dump();
  // its stream closed: control is let go, and the command line's client commands again
  beast::error_code e;
  ws->close(websocket::close_code::normal, e);
  ws.reset();
  status_until(st, [](const json& j) { return j["control"].is_null(); }, 5);
  EXPECT_EQ(as("", "POST", "stop").code, 200);
  // the console's files: no token needed, the page's policy set, Host and Origin checked
  h = http_raw(p, request("GET", "/console/", p, ""));
  EXPECT_EQ(h.code, 200);
  EXPECT_NE(h.head.find("script-src 'self'"), std::string::npos) << h.head;
  EXPECT_EQ(h.head.find("unsafe-inline"), std::string::npos) << h.head;
  EXPECT_NE(h.body.find("<script src=\"console.js\""), std::string::npos);
  EXPECT_EQ(http_raw(p, request("GET", "/console/", p, "", "", "Origin: http://evil.example\r\n")).code, 403);
  std::string other = request("GET", "/console/", p, "");
  other.replace(other.find("Host: 127.0.0.1"), 15, "Host: evil.example");
  EXPECT_EQ(http_raw(p, other).code, 421);
  EXPECT_EQ(http_raw(p, request("GET", "/console/secret.txt", p, "")).code, 404);
  EXPECT_EQ(http_raw(p, request("POST", "/console/", p, "")).code, 405);
  EXPECT_EQ(http_raw(p, request("GET", "/api/v1/robot", p, "")).code, 401);
  // the service area for the page: its section by a plane, computed aside
  EXPECT_EQ(st.get("section?axis=q&value=0.2").code, 400);
  h = st.get("section?axis=z&value=0.2");
  ASSERT_EQ(h.code, 200) << h.body;
  EXPECT_GT(h.j()["curves"].size(), 0u);
  EXPECT_EQ(st.stop(), 0);
  sim.stop();
}

// The turntable's homing through the station: a machine whose robot file requires it refuses the
// turntable's jog until `tripod home --turntable` has homed it on its switch; a switch never found ends
// in a time-out that the command names
TEST(Station, TheTurntableIsHomedThroughTheStationAndASwitchNeverFoundTimesOut) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  std::string paper = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  const std::string from = "homing: {required: false}";
  ASSERT_NE(paper.find(from), std::string::npos);
  auto robot = [&](const std::string& name, const std::string& homing) {
    std::string t = paper;
    t.replace(t.find(from), from.size(), "homing: " + homing);
    std::ofstream(d / name) << t;
    return d / name;
  };
  const std::string r1 = robot("switch.yaml", "{required: true, method: switch_positive, timeout: 20}");
  {
    // the EPOS's count 0.2 rad off the machine's at power-up; its home switch at the machine's 0.3 rad
    DcuSim sim(d, "--config " + r1 + " dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1 --turntable-offset 0.2 --home-switch 0.3");
    StationProc st(d, sim.url, k, "--config " + r1);
    // (what the drive's count says at power-up, once the DCU has read it)
    const json before = status_until(st, [](const json& j) {
      return j["turntable"].is_number() && std::abs(j["turntable"].get<double>() - 0.2) < 1e-3 && j["homing"]["turntable"] == "not homed";
    }, 5);
    EXPECT_TRUE(before["homing"]["required"].get<bool>());
    // not homed: the turntable's jog is refused, with the way out named
    Result r = tripod(d, "jog --turntable --speed 0.05 --for 0.5", 30);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("unhomed"), std::string::npos) << r.err << r.out << slurp(d / "station.err");
    EXPECT_NE(r.err.find("tripod home --turntable"), std::string::npos) << r.err;
    // homed on its switch: 0.3 rad at 0.1 rad/s, then back to its edge at 0.02 rad/s
    r = tripod(d, "--json home --turntable", 60);
    ASSERT_EQ(r.code, 0) << r.err << r.out << slurp(d / "station.err");
    const json h = r.j();
    EXPECT_EQ(h["outcome"], "homed");
    EXPECT_EQ(h["method"], "switch_positive");
    EXPECT_GT(h["took_s"].get<double>(), 3.0);
    EXPECT_LT(h["took_s"].get<double>(), 5.0);
    // the zero at the switch: the angle reported is within a few hundredths of it (the drive stopped
    // just past the edge)
    EXPECT_NEAR(h["turntable"].get<double>(), 0.0, 0.01);
    const json after = st.get("status").j();
    EXPECT_EQ(after["homing"]["turntable"], "homed");
    EXPECT_EQ(after["homing"]["last"]["outcome"], "homed");
    EXPECT_NE(after["status_words"].get<std::string>().find("homed"), std::string::npos);
    // now the jog turns it
    r = tripod(d, "--json jog --turntable --speed 0.05 --for 0.5", 30);
    EXPECT_EQ(r.code, 0) << r.err << r.out;
    EXPECT_GT(std::abs(r.j()["travelled"].get<double>()), 0.01);
    // the log has the homing's start and end
    EXPECT_EQ(st.stop(), 0);
    const json dj = sim.stop();
    EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  }
  {
    // a machine whose switch is never found: the homing times out after its 2 s, and says so
    const std::string r2 = robot("noswitch.yaml", "{required: true, method: switch_negative, timeout: 2}");
    Dir d2;  // (a station's own runtime folder and files)
    runtime_in(d2);
    DcuSim sim(d2, "--config " + r2 + " dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1 --home-switch none");
    StationProc st(d2, sim.url, k, "--config " + r2);
    status_until(st, [](const json& j) { return j["homing"]["turntable"] == "not homed"; }, 5);
    const double t0 = now();
    const Result r = tripod(d2, "home --turntable", 60);
    EXPECT_EQ(r.code, 1) << r.err << r.out;
    EXPECT_NE(r.err.find("not homed within 2 s"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("the home switch was never found"), std::string::npos) << r.err;
    EXPECT_GT(now() - t0, 1.9);
    const json s = st.get("status").j();
    EXPECT_EQ(s["homing"]["turntable"], "timed out");
    EXPECT_EQ(s["fault"], nullptr);  // (no fault: the host is told)
    EXPECT_EQ(st.stop(), 0);
    sim.stop();
  }
}

// Calibration from the rods' ends through the station (tripod calibrate --ends), on a machine whose
// potentiometers read a few millimetres and a few per cent off the robot file's maps: the maps written
// are within 0.3 mm of the true ones over each stroke; configured with them, a move ends within 1 mm
// of its target. (Rod 4's extend end breaks its force limit in every pose: its offset alone is fitted,
// so its sensor here is off by an offset alone.)
TEST(Station, CalibrationFromTheRodsEndsRecoversTheTrueMaps) {
  Dir d;
  runtime_in(d);
  const std::string k = key(d);
  const double off[4] = {0.002, -0.003, 0.001, -0.002}, gain[4] = {0.02, 0.01, -0.005, 0.0};
  {
    std::ofstream e(d / "err.yaml");
    for (int i = 0; i < 4; ++i) e << "l" << i + 1 << ": {offset: " << off[i] << ", gain: " << gain[i] << "}\n";
  }
  const std::string paper = std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml";
  // (the DCU's time twice the wall clock's; its watchdog 0.4 s of it, 200 ms of the wall clock's, room
  // for a hiccup of a loaded machine's; the host's link is lost after 300 ms of the DCU's time, 150 ms)
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 2 --watchdog 0.4 --sensor-error " + d / "err.yaml");
  std::string url = sim.url;
  json cal;
  {
    StationProc st(d, url, k);
    status_until(st, [](const json& j) { return j["lengths"].is_array(); }, 5);
    const Result r = tripod(d, "--json calibrate --ends --out " + d / "cal.yaml", 240);
    ASSERT_EQ(r.code, 0) << r.err << r.out << slurp(d / "station.err");
    cal = r.j();
    EXPECT_EQ(st.stop(), 0);
  }
  // config/paper.yaml's ranges, and the nominal maps they give (docs/model.md: the stroke over counts
  // 50 .. 4045)
  const double lo[4] = {1.160, 1.140, 1.140, 0.843}, hi[4] = {1.770, 1.750, 1.750, 1.300};
  ASSERT_TRUE(cal["sensors"].is_array());
  for (int i = 0; i < 4; ++i) {
    const json& f = cal["sensors"][i];
    const double nom_gain = (hi[i] - lo[i]) / 3995, nom_offset = lo[i] - 50 * nom_gain;
    const double t_off = nom_offset + off[i], t_gain = nom_gain * (1 + gain[i]);
    double worst = 0;
    for (const double l : {lo[i], hi[i]}) {
      const double c = (l - t_off) / t_gain;
      worst = std::max(worst, std::abs((f["offset"].get<double>() + f["gain"].get<double>() * c) - (t_off + t_gain * c)));
    }
    EXPECT_LT(worst, 0.3e-3) << "link " << i + 1 << ": " << f.dump();
    EXPECT_EQ(f["points"].get<int>(), i < 3 ? 2 : 1) << f.dump();
    RecordProperty("ends_map_error_mm_l" + std::to_string(i + 1), std::to_string(worst * 1e3));
    std::printf("[ ends] link %d: the map %.4f mm off the true one over the stroke\n", i + 1, worst * 1e3);
  }
  // the calibrated robot file sent to the DCU, and a move on it
  const std::string calfile = d / "cal.yaml";
  Result r = tripod(d, "--config " + calfile + " dcu configure --dcu " + url + " --key " + k, 30);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  {
    Dir d2;  // (the second station's own files)
    runtime_in(d2);
    StationProc st(d2, url, k, "--config " + calfile);
    status_until(st, [](const json& j) { return j["lengths"].is_array(); }, 5);
    r = tripod(d2, "--json move --lengths 1.45,1.42,1.40,0.95 --yes", 120);
    ASSERT_EQ(r.code, 0) << r.err << r.out << slurp(d2 / "station.err");
    EXPECT_EQ(st.stop(), 0);
  }
  const json dj = sim.stop();
  const double want[4] = {1.45, 1.42, 1.40, 0.95};
  double worst = 0;
  for (int i = 0; i < 4; ++i) worst = std::max(worst, std::abs(dj["true_lengths"][i].get<double>() - want[i]));
  EXPECT_LT(worst, 1e-3) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"], 0) << "(the end searches' rods past their soft limits are SEEK's)";
  EXPECT_EQ(dj["faults"].size(), 0u) << dj.dump();
  RecordProperty("ends_end_error_mm", std::to_string(worst * 1e3));
  std::printf("[ ends] a move on the calibrated maps ends %.3f mm from its target (the truth)\n", worst * 1e3);
}
