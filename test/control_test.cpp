// The control system as processes: tripod dcu-sim and tripod run over real UDP sockets on 127.0.0.1 and
// real pseudo-terminals, a lossy proxy between them, a host killed mid-move, wrong keys, replays and
// forgeries, a DCU for another robot, and the session's capture decoded by Wireshark's tshark. Every wait
// is bounded; every process is stopped at the end.
#include <arpa/inet.h>
#include <sched.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "dcu/wire.hpp"
#include "process_util.hpp"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string fmt2(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string fmt2(const char* f, uint8_t v) {
  char b[8];
  std::snprintf(b, sizeof b, f, unsigned(v));
  return b;
}

const std::string kProxy = TRIPOD_PROXY, kSource = TRIPOD_SOURCE_DIR;
// the demo's feasible case (Mk' of `tripod demo`), line-cubic with 15 kg; planned from the measured state
// with 5 % of the force limit to spare (at the demo's 10 %, the point it was found by, a plan from lengths
// a few hundredths of a millimetre off lies on the holding limit)
const std::string kDemoMove = "--to 0.126173,1.38848,-0.275041 --law line-cubic --payload 15 --hold-forces --hold-fraction 0.95";
const std::string kShortMove = "--to 0.1,1.4,0.2";
// tripod run over the firmware's pseudo-terminal, at pil --pty's default pace: 0.1 of real time, which
// this machine's QEMU keeps with room to spare while it serves a move. Faster (0.25 was the default),
// QEMU falls behind the pace its WELCOME announces, and a moment off the processor becomes a silence the
// host must take for a lost link (300 ms of the DCU's time: 1.2 s of wall time at 0.25, 3 s at 0.1; one
// CI run failed so). A move of 0.37 m in 3.5 s keeps the test short at it (the virtual DCU ends it
// 0.08 mm from the target).
const double kPtyDefaultSpeed = 0.1;
const std::string kPtyMove = "--to -0.1,1.3,0.5 --T 3.5";
const char* kSpeed = "2";

uint16_t free_udp_port() {
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t l = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &l);
  close(s);
  return ntohs(a.sin_port);
}

// tripod run of `move` against the unit at url, in the background: its stdout to d/out, stderr to d/err
pid_t spawn_run(const Dir& d, const std::string& url, const std::string& k, const std::string& move, bool json,
                const std::string& out, const std::string& err) {
  std::vector<std::string> a = {kTripod, "run", "--dcu", url, "--key", k};
  if (json) a.push_back("--json");
  for (auto& w : split(move)) a.push_back(w);
  return spawn(a, d / out, d / err);
}


// telemetry CSV rows by sample number
std::map<uint32_t, std::vector<std::string>> telemetry_csv(const std::string& path) {
  std::map<uint32_t, std::vector<std::string>> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t,seq,tick,status", 0), 0u) << path;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() > 2) rows[uint32_t(std::stoul(f[1]))] = f;
  }
  return rows;
}

// A run that failed because this shared machine kept the host off its processor longer than the DCU's
// watchdog allows (the host says so: host_starved, tested below) is the machine's doing, not what the
// tests with whole moves test: their scenario begins again, with a new DCU, at most three times.
bool starved_again(const Result& r, int attempt) {
  if (attempt >= 3 || r.code != 4) return false;
  const json j = json::parse(r.out, nullptr, false);
  if (!j.is_object() || !j.value("host_starved", false)) return false;
  std::fprintf(stderr, "attempt %d: %s\n", attempt, j.value("why", std::string()).c_str());
  return true;
}

}  // namespace

TEST(Control, KeysAndBadInputAreRefusedWithOneLine) {
  Dir d;
  const std::string k = key(d);
  struct stat st {};
  ASSERT_EQ(stat(k.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(slurp(k).size(), 65u);
  Result r = tripod(d, "keygen --out " + k);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("never overwritten"), std::string::npos) << r.err;
  // a key others may read, as ssh refuses one
  const std::string open_key = d / "open.key";
  fs::copy_file(k, open_key);
  chmod(open_key.c_str(), 0644);
  r = tripod(d, "run --dcu udp://127.0.0.1:9 --key " + open_key + " " + kShortMove);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("chmod 600"), std::string::npos) << r.err;
  // any bit for the group or the others: 0640 and 0604 too, and 0620 (written by the group)
  for (const mode_t m : {0640, 0604, 0620, 0601}) {
    chmod(open_key.c_str(), m);
    r = tripod(d, "run --dcu udp://127.0.0.1:9 --key " + open_key + " " + kShortMove);
    EXPECT_EQ(r.code, 2) << std::oct << m;
    EXPECT_NE(r.err.find("chmod 600"), std::string::npos) << std::oct << m << ": " << r.err;
  }
  std::ofstream(d / "bad.key") << "not a key\n";
  chmod((d / "bad.key").c_str(), 0600);
  r = tripod(d, "dcu status --dcu udp://127.0.0.1:9 --key " + d / "bad.key");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("64 hexadecimal digits"), std::string::npos) << r.err;
  r = tripod(d, "run --dcu tcp://127.0.0.1:9 --key " + k + " " + kShortMove);
  EXPECT_EQ(r.code, 2);
  r = tripod(d, "run --dcu udp://127.0.0.1:9 --key " + k + " --to 1,2");
  EXPECT_EQ(r.code, 2);
  r = tripod(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --pty " + d / "p");
  EXPECT_EQ(r.code, 2);
  r = tripod(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 0");
  EXPECT_EQ(r.code, 2);
  r = tripod(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --start 1,1,1");
  EXPECT_EQ(r.code, 2);
  for (const char* args : {"run", "dcu status", "dcu-sim"}) {
    r = tripod(d, std::string(args) + " --key " + k);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  // nothing listening: no connection, within its bounded wait
  r = tripod(d, "run --dcu udp://127.0.0.1:" + std::to_string(free_udp_port()) + " --key " + k + " " + kShortMove);
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(Control, TheDemosMoveOverUdpIsTheSimulatorsOfTheSameSeed) {
  for (int attempt = 1;; ++attempt) {
    Dir d;
    const std::string k = key(d);
    DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --payload 15 --seed 3 --speed " + kSpeed);
    const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kDemoMove + " --telemetry " + d / "run.csv" + " --json", 120);
    if (starved_again(r, attempt)) continue;
    ASSERT_EQ(r.code, 0) << r.err << r.out;
    const json j = r.j();
    EXPECT_TRUE(j["completed"].get<bool>());
    EXPECT_LT(j["final_error"].get<double>(), 0.5e-3);
    EXPECT_LT(j["contour_max"].get<double>(), 3e-3);
    EXPECT_EQ(j["telemetry"]["lost"].get<int>(), 0);
    EXPECT_EQ(j["telemetry"]["expected"].get<int>(), j["telemetry"]["received"].get<int>() + j["telemetry"]["recovered"].get<int>());
    const double T = j["plan"]["T"].get<double>();
    EXPECT_GE(j["telemetry"]["expected"].get<int>(), int(T * 100));
    const json dj = sim.stop();
    EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
    EXPECT_EQ(dj["frames"]["refused"]["mac"].get<int>() + dj["frames"]["refused"]["crc"].get<int>(), 0);
    EXPECT_FALSE(dj["safe_state"].get<bool>());  // released at the end: no watchdog trip
    // the same move and seed in the simulator, from the lengths the run planned from, the rods where they were
    std::string from;
    for (const auto& v : j["start"]) from += (from.empty() ? "" : ",") + [&] { char b[40]; std::snprintf(b, 40, "%.17g", v.get<double>()); return std::string(b); }();
    const Result s = tripod(d, "simulate --from " + from + " --start 1.4,1.5,1.352,0.903 --seed 3 " + kDemoMove + " --telemetry " + d / "sim.csv" + " --json");
    ASSERT_EQ(s.code, 0) << s.err;
    EXPECT_DOUBLE_EQ(s.j()["T"].get<double>(), T);  // the same plan
    const auto a = telemetry_csv(d / "run.csv"), b = telemetry_csv(d / "sim.csv");
    std::map<std::string, std::vector<std::string>> by_t;
    for (const auto& [q, f] : b) by_t[f[0]] = f;
    double worst = 0;
    size_t n = 0;
    for (const auto& [q, f] : a) {
      auto it = by_t.find(f[0]);
      ASSERT_NE(it, by_t.end()) << "no simulated sample at t = " << f[0];
      for (int c = 7; c <= 14; ++c) worst = std::max(worst, std::abs(std::stod(f[c]) - std::stod(it->second[c])));
      ++n;
    }
    EXPECT_EQ(n, a.size());
    EXPECT_GT(n, 1000u);
    EXPECT_LE(worst, 0.1e-3);
    RecordProperty("samples", int(n));
    RecordProperty("worst_difference_m", std::to_string(worst));
    return;
  }
}

TEST(Control, TheDemosMoveOverAPseudoTerminal) {
  for (int attempt = 1;; ++attempt) {
    Dir d;
    const std::string k = key(d);
    DcuSim sim(d, "dcu-sim --key " + k + " --pty " + d / "dcu.pty" + " --payload 15 --speed " + kSpeed);
    EXPECT_EQ(sim.url, "serial://" + d / "dcu.pty");
    const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kDemoMove + " --json", 120);
    if (starved_again(r, attempt)) continue;
    ASSERT_EQ(r.code, 0) << r.err << r.out;
    const json j = r.j();
    EXPECT_TRUE(j["completed"].get<bool>());
    EXPECT_EQ(j["telemetry"]["lost"].get<int>(), 0);
    EXPECT_LT(j["final_error"].get<double>(), 0.5e-3);
    const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
    ASSERT_EQ(st.code, 0) << st.err;
    EXPECT_EQ(st.j()["moves"].get<int>(), 1);
    const json dj = sim.stop();
    EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
    EXPECT_FALSE(fs::exists(d / "dcu.pty"));  // its link removed on exit
    return;
  }
}

TEST(Control, ALossyLinkStillCompletesAndTheLogIsExact) {
  Dir d;
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --payload 15 --telemetry " + d / "dcu.csv" + " --speed 1");
  const std::string target = sim.url.substr(sim.url.rfind(':') + 1);
  const uint16_t port = free_udp_port();
  const pid_t proxy = spawn({kProxy, "--listen", std::to_string(port), "--target", target, "--drop", "0.1", "--dup", "0.05", "--reorder",
                             "0.2", "--corrupt", "0.01", "--seed", "4", "--seconds", "100", "--stats", d / "proxy.json"},
                            d / "proxy.out", d / "proxy.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const Result r = tripod(d, "run --dcu udp://127.0.0.1:" + std::to_string(port) + " --key " + k + " " + kDemoMove + " --telemetry " +
                                 d / "run.csv" + " --json", 120);
  kill(proxy, SIGTERM);
  wait_for(proxy, 10);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = r.j();
  EXPECT_TRUE(j["completed"].get<bool>());
  const json dj = sim.stop();
  const json pj = json::parse(slurp(d / "proxy.json"));
  EXPECT_GT(pj["dropped"].get<int>(), 100);
  EXPECT_GT(pj["corrupted"].get<int>(), 5);
  EXPECT_GT(dj["frames"]["refused"]["crc"].get<int>(), 0);
  EXPECT_GT(j["frames"]["refused"]["crc"].get<int>(), 0);
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  // exact: the rows are the DCU's own samples; with the ones named lost they are every sample of the move
  const auto host = telemetry_csv(d / "run.csv"), unit = telemetry_csv(d / "dcu.csv");
  std::set<uint32_t> lost;
  for (const auto& q : j["telemetry"]["lost_samples"]) lost.insert(q.get<uint32_t>());
  const uint32_t first = host.begin()->first, last = std::max(host.rbegin()->first, lost.empty() ? 0 : *lost.rbegin());
  EXPECT_EQ(j["telemetry"]["expected"].get<uint32_t>(), last - first + 1);
  for (uint32_t q = first; q <= last; ++q) {
    ASSERT_TRUE(unit.count(q)) << q;
    if (lost.count(q)) {
      EXPECT_FALSE(host.count(q)) << q;
      continue;
    }
    ASSERT_TRUE(host.count(q)) << "sample " << q << " neither logged nor named lost";
    // every column but the status, where the unit's frames add the session bit its own record lacks
    for (int c = 2; c <= 22; ++c) {
      if (c == 3) continue;
      ASSERT_EQ(host.at(q)[c], unit.at(q)[c]) << "sample " << q << " column " << c;
    }
    ASSERT_EQ(std::stoul(host.at(q)[3]) & ~0x2000ul, std::stoul(unit.at(q)[3])) << "sample " << q;
  }
  EXPECT_GT(j["telemetry"]["recovered"].get<int>(), 0);
  RecordProperty("recovered", j["telemetry"]["recovered"].get<int>());
  RecordProperty("lost", int(lost.size()));
}

// The kill must find the move running. On a shared machine a host kept off the processor for longer than
// the watchdog's 100 ms (50 ms of wall time at --speed 2) has the DCU stop the move before that, by the
// watchdog; then, and only then, the scenario begins again with a new DCU, at most three times, since
// what is tested here is the kill.
TEST(Control, AHostKilledMidMoveLeavesTheDcuSafeAndANewOneFinishes) {
  for (int attempt = 1;; ++attempt) {
    Dir d;
    const std::string k = key(d);
    DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --payload 15 --speed " + kSpeed);
    const pid_t host = spawn_run(d, sim.url, k, kDemoMove, false, "run.out", "run.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // a few seconds into the move
    const Result mid = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");  // looks, without taking over
    ASSERT_EQ(mid.code, 0) << mid.err;
    if (mid.j()["status_names"].dump().find("running") == std::string::npos) {
      ASSERT_NE(mid.j()["status_names"].dump().find("watchdog"), std::string::npos) << mid.out;
      kill(host, SIGKILL);
      wait_for(host, 5);
      ASSERT_LT(attempt, 3) << "the watchdog stopped the move before the kill three times running: " << mid.out;
      continue;
    }
    RecordProperty("attempts", attempt);
    kill(host, SIGKILL);
    EXPECT_EQ(wait_for(host, 5), -SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
    ASSERT_EQ(st.code, 0) << st.err;
    const auto names = st.j()["status_names"].dump();
    EXPECT_NE(names.find("watchdog"), std::string::npos) << names;
    EXPECT_EQ(names.find("running"), std::string::npos) << names;
    // nothing moves for a new host until it has cleared and commanded; then it finishes from where it stands
    Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kDemoMove);
    EXPECT_EQ(r.code, 4);
    EXPECT_NE(r.err.find("safe state"), std::string::npos) << r.err;
    r = tripod(d, "dcu clear --dcu " + sim.url + " --key " + k);
    ASSERT_EQ(r.code, 0) << r.err << r.out;
    r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kDemoMove + " --json", 120);
    if (starved_again(r, attempt)) continue;
    ASSERT_EQ(r.code, 0) << r.err << r.out;
    EXPECT_TRUE(r.j()["completed"].get<bool>());
    const json dj = sim.stop();
    EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
    EXPECT_NE(dj["faults"].dump().find("watchdog"), std::string::npos);
    return;
  }
}

TEST(Control, TheWatchdogTimeIsMeasuredFromTheLastFrame) {
  // the host killed, the DCU's own account: safe within 100 ms (plus a tick) of the last frame it took
  Dir d;
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 1");
  const pid_t host = spawn_run(d, sim.url, k, kShortMove, false, "run.out", "run.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  kill(host, SIGKILL);
  wait_for(host, 5);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const json dj = sim.stop();
  ASSERT_FALSE(dj["safe_state_after_last_frame_s"].is_null()) << dj.dump();
  EXPECT_LE(dj["safe_state_after_last_frame_s"].get<double>(), 0.101);
  EXPECT_GE(dj["safe_state_after_last_frame_s"].get<double>(), 0.099);
  EXPECT_TRUE(dj["safe_state"].get<bool>());
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  RecordProperty("safe_state_after_last_frame_s", std::to_string(dj["safe_state_after_last_frame_s"].get<double>()));
}

TEST(Control, DcuSimsWatchdogIsSetInTheDcusTime) {
  // dcu-sim --watchdog 0.25 at --speed 2: safe 0.25 s of the DCU's time after the last frame (a test
  // sped up gives its host the wall-clock budget of a real machine this way)
  Dir d;
  const std::string k = key(d);
  EXPECT_EQ(tripod(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --watchdog 0").code, 2);
  EXPECT_EQ(tripod(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --watchdog 61").code, 2);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 2 --watchdog 0.25");
  const pid_t host = spawn_run(d, sim.url, k, kShortMove, false, "run.out", "run.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  kill(host, SIGKILL);
  wait_for(host, 5);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const json dj = sim.stop();
  ASSERT_FALSE(dj["safe_state_after_last_frame_s"].is_null()) << dj.dump();
  EXPECT_LE(dj["safe_state_after_last_frame_s"].get<double>(), 0.251);
  EXPECT_GE(dj["safe_state_after_last_frame_s"].get<double>(), 0.249);
  EXPECT_TRUE(dj["safe_state"].get<bool>());
}

TEST(Control, AHostKeptOffTheProcessorIsToldFromTheUnitLosingItsFrames) {
  // the host stopped (SIGSTOP) for 300 ms of wall time, six times what the watchdog allows at --speed 2:
  // the DCU trips, and the host, once run again, says that it was the host
  {
    Dir d;
    const std::string k = key(d);
    DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
    const pid_t host = spawn_run(d, sim.url, k, kShortMove, true, "run.json", "run.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    kill(host, SIGSTOP);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    kill(host, SIGCONT);
    EXPECT_EQ(wait_for(host, 20), 4) << slurp(d / "run.err");
    const json j = json::parse(slurp(d / "run.json"));
    EXPECT_EQ(j["fault"], "watchdog");
    EXPECT_TRUE(j["host_starved"].get<bool>());
    EXPECT_GE(j["host_max_gap_s"].get<double>(), 0.3);
    EXPECT_NE(j["why"].get<std::string>().find("this host did not run for"), std::string::npos) << j["why"];
    EXPECT_EQ(sim.stop()["commands_outside_limits"].get<int>(), 0);
  }
  // the unit losing every frame from 1 s of its time on, the host running: the same trip, not the host's
  for (int attempt = 1;; ++attempt) {
    Dir d;
    const std::string k = key(d);
    DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --fault lost-commands@1 --speed " + kSpeed);
    const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --json", 60);
    EXPECT_EQ(r.code, 4) << r.err << r.out;
    const json j = r.j();
    // (this machine's own 40 ms off the processor, at that instant, would make it the host's too)
    if (j["host_max_gap_s"].get<double>() > 0.02 && attempt < 3) continue;
    EXPECT_EQ(j["fault"], "watchdog");
    EXPECT_FALSE(j["host_starved"].get<bool>());
    EXPECT_LT(j["host_max_gap_s"].get<double>(), 0.02);
    EXPECT_EQ(j["why"], "the DCU faulted");
    return;
  }
}

TEST(Control, WrongKeysReplaysAndForgeriesAreRefusedAndNothingMoves) {
  Dir d;
  const std::string k = key(d), other = key(d, "other.key");
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 3");
  const std::string target = sim.url.substr(sim.url.rfind(':') + 1);
  Result r = tripod(d, "run --dcu " + sim.url + " --key " + other + " " + kShortMove);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("key"), std::string::npos) << r.err;
  r = tripod(d, "dcu estop --dcu " + sim.url + " --key " + other);
  EXPECT_EQ(r.code, 3);
  // a real run through a recording proxy
  const uint16_t port = free_udp_port();
  const pid_t proxy = spawn({kProxy, "--listen", std::to_string(port), "--target", target, "--seconds", "60", "--record", d / "rec.bin"},
                            d / "p.out", d / "p.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  r = tripod(d, "run --dcu udp://127.0.0.1:" + std::to_string(port) + " --key " + k + " " + kShortMove + " --json", 60);
  kill(proxy, SIGTERM);
  wait_for(proxy, 5);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const Result before = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(before.code, 0);
  // the whole recorded session played again, later: HELLO, heartbeats, knots, START and all
  const Result rep = tripod(d, "dcu status --dcu " + sim.url + " --key " + k);  // (a look between, as anyone might)
  (void)rep;
  Result played{0, "", ""};
  {
    const int code = wait_for(spawn({kProxy, "--target", target, "--replay", d / "rec.bin"}, d / "replay.out", d / "replay.err"), 60);
    ASSERT_EQ(code, 0);
    played.out = slurp(d / "replay.out");
  }
  const int n_replayed = std::stoi(played.out);
  EXPECT_GT(n_replayed, 200);
  // forgeries: well-formed frames with a valid CRC and a made-up tag
  {
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET, to.sin_port = htons(uint16_t(std::stoi(target))), to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    std::mt19937_64 rng(8);
    for (int n = 0; n < 100; ++n) {
      std::vector<uint8_t> f(dcu::wire::kOverhead + 16);
      for (auto& b : f) b = uint8_t(rng());
      f[0] = 1, f[1] = n % 2 ? dcu::wire::kCommand : dcu::wire::kHello;
      if (f[1] == dcu::wire::kHello) f.resize(dcu::wire::kOverhead + 32);
      dcu::wire::put16(f.data() + 2, uint16_t(f.size() - dcu::wire::kOverhead));
      dcu::wire::put32(f.data() + f.size() - 4, dcu::wire::crc32(f.data(), f.size() - 4));
      sendto(s, f.data(), f.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    }
    close(s);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const Result after = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(after.code, 0);
  const json b = before.j(), a = after.j();
  // (the recorded HELLOs are answered with a CHALLENGE and counted there, as are the first HELLOs of the
  // two looks since, `rep` and `after`; every other recorded frame is a replay)
  const int challenged = a["frames"]["challenges"].get<int>() - b["frames"]["challenges"].get<int>() - 2;
  EXPECT_GT(challenged, 0);
  EXPECT_EQ(a["frames"]["refused"]["replay"].get<int>() - b["frames"]["refused"]["replay"].get<int>() + challenged, n_replayed);
  EXPECT_EQ(a["frames"]["hellos"], b["frames"]["hellos"].get<int>() + 2);  // (the two looks since: no recorded HELLO welcomed)
  EXPECT_GE(a["frames"]["refused"]["mac"].get<int>() - b["frames"]["refused"]["mac"].get<int>(), 100);
  // no motion. The means of 50 readings with 0.7 counts of noise (and the quantisation's 1/12 count^2)
  // differ by a standard deviation of sqrt(2/50 * (0.49 + 1/12)) = 0.15 count; allow six of them,
  // 0.9 count (0.14 mm on the longest stroke), where a replayed move shifts the rods by centimetres.
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(a["measured_mean"][i].get<double>(), b["measured_mean"][i].get<double>(), 0.14e-3) << i;
  EXPECT_EQ(a["moves"], b["moves"]);
  const json dj = sim.stop();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  // and exactly: no bridge drove a rod after the recorded run's end
  EXPECT_LT(dj["last_driven_tick"].get<uint64_t>(), b["tick"].get<uint64_t>());
  EXPECT_GT(dj["last_driven_tick"].get<uint64_t>(), 0u);
  RecordProperty("replayed_refused", n_replayed);
}

TEST(Control, ADcuConfiguredForAnotherRobotIsRefused) {
  Dir d;
  const std::string k = key(d);
  std::string yaml = slurp(kSource + "/config/paper.yaml");
  yaml.replace(yaml.find("OB: 0.3553"), 10, "OB: 0.3554");
  std::ofstream(d / "other.yaml") << yaml;
  DcuSim sim(d, "--config " + d / "other.yaml" + " dcu-sim --key " + k + " --listen udp://127.0.0.1:0");
  const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("another robot"), std::string::npos) << r.err;
  const json dj = sim.stop();
  EXPECT_EQ(dj["frames"]["accepted"].get<int>(), 1);  // the HELLO alone: the host never spoke in the session
}

TEST(Control, ACaptureOfASessionDecodesInWireshark) {
  if (std::system("command -v tshark > /dev/null 2>&1") != 0) GTEST_SKIP() << "tshark is not installed";
  Dir d;
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed 3");
  const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --pcap " + d / "s.pcap" + " --json", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  sim.stop();
  // count the records; corrupt one COMMAND's payload in a copy
  std::string pcap = slurp(d / "s.pcap");
  size_t at = 24, records = 0, corrupted = 0;
  while (at + 16 <= pcap.size()) {
    const uint32_t len = dcu::wire::get32(reinterpret_cast<const uint8_t*>(pcap.data() + at + 8));
    const size_t frame = at + 16 + 28;
    if (!corrupted && pcap[frame + 1] == char(dcu::wire::kCommand)) pcap[frame + 20] ^= 0x5a, corrupted = records + 1;
    at += 16 + len;
    ++records;
  }
  ASSERT_EQ(at, pcap.size());
  ASSERT_GT(corrupted, 0u);
  std::ofstream(d / "bad.pcap", std::ios::binary) << pcap;
  const std::string cmd = "bash " + kSource + "/test/dissector_test.sh " + kSource + "/tools/wireshark/tripod.lua ";
  EXPECT_EQ(std::system((cmd + d / "s.pcap " + std::to_string(records) + " 0 > " + d / "ok.txt 2>&1").c_str()), 0) << slurp(d / "ok.txt");
  EXPECT_EQ(std::system((cmd + d / "bad.pcap " + std::to_string(records) + " 1 > " + d / "bad.txt 2>&1").c_str()), 0) << slurp(d / "bad.txt");
  // and it can fail: the corrupted capture is not clean
  EXPECT_NE(std::system((cmd + d / "bad.pcap " + std::to_string(records) + " 0 > /dev/null 2>&1").c_str()), 0);
  RecordProperty("frames", int(records));
}

// the policy and priority the kernel shows for a process (fields 41 and 40 of /proc/PID/stat), and its
// locked memory [kB] (VmLck in /proc/PID/status); -1 when it has gone
std::array<long, 3> scheduling_of(pid_t pid) {
  const std::string st = slurp("/proc/" + std::to_string(pid) + "/stat");
  const size_t close = st.rfind(')');
  if (close == std::string::npos) return {-1, -1, -1};
  std::istringstream in(st.substr(close + 2));
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  if (f.size() < 39) return {-1, -1, -1};
  const std::string status = slurp("/proc/" + std::to_string(pid) + "/status");
  const size_t at = status.find("VmLck:");
  const long locked = at == std::string::npos ? -1 : std::atol(status.c_str() + at + 6);
  return {std::atol(f[38].c_str()), std::atol(f[37].c_str()), locked};  // (f[0] is field 3)
}

// whether this process may take SCHED_FIFO (root, or an rtprio limit): asked in a child
bool may_take_fifo() {
  const pid_t pid = fork();
  if (pid == 0) {
    sched_param sp{};
    sp.sched_priority = 1;
    _exit(sched_setscheduler(0, SCHED_FIFO, &sp) == 0 ? 0 : 1);
  }
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

// --realtime: tripod run under SCHED_FIFO at the priority asked, its memory locked, as the kernel shows
// it; refused (no rtprio, or no memlock), it exits 1 with the reason before its first frame
TEST(Control, RealtimeRunsTheHostUnderSchedFifoOrSendsNothing) {
  Dir d;
  const std::string k = key(d);
  for (const char* v : {"0", "100", "1.5", "-3", "nan", "x"}) {
    const Result r = tripod(d, "run --dcu udp://127.0.0.1:9 --key " + k + " " + kShortMove + " --realtime " + v);
    EXPECT_EQ(r.code, 2) << v;
    EXPECT_NE(r.err.find("--realtime"), std::string::npos) << r.err;
  }
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  const bool privileged = may_take_fifo();
  // refused: the limit at 0, and (for root) the capability that passes it dropped
  const struct { const char* limit; const char* cap; const char* why; } refusals[] = {
      {"--rtprio=0:0", "sys_nice", "SCHED_FIFO at priority 20 refused"}, {"--memlock=0:0", "ipc_lock", "cannot lock the memory"}};
  for (const auto& x : refusals) {
    std::vector<std::string> a = {"/usr/bin/prlimit", x.limit};
    if (privileged) a.insert(a.end(), {"/usr/bin/setpriv", "--bounding-set=-" + std::string(x.cap), "--inh-caps=-" + std::string(x.cap)});
    a.insert(a.end(), {kTripod, "run", "--dcu", sim.url, "--key", k, "--to", "0.1,1.4,0.2", "--realtime", "20"});
    const int code = wait_for(spawn(a, d / "rt.out", d / "rt.err"), 30);
    const std::string err = slurp(d / "rt.err");
    EXPECT_EQ(code, 1) << err;
    // (a user without the privilege may be refused the lock first, whichever limit is at 0)
    const bool either = !privileged && (err.find(refusals[0].why) != std::string::npos || err.find(refusals[1].why) != std::string::npos);
    EXPECT_TRUE(err.find(x.why) != std::string::npos || either) << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  }
  // nothing was sent: the only HELLO the DCU has heard is the status command's own
  const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(st.code, 0) << st.err;
  EXPECT_EQ(st.j()["frames"]["hellos"].get<int>(), 1);
  if (!privileged) GTEST_SKIP() << "this process may not take SCHED_FIFO: the run under it is not tried";
  // taken: the kernel shows it while the move runs, and the JSON says so
  const pid_t host = spawn_run(d, sim.url, k, kShortMove + " --realtime 20", true, "run.json", "run.err");
  std::array<long, 3> seen{-1, -1, -1};
  for (int n = 0; n < 4000 && seen[0] != SCHED_FIFO; ++n) {
    seen = scheduling_of(host);
    if (seen[0] < 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(seen[0], SCHED_FIFO);
  EXPECT_EQ(seen[1], 20);
  EXPECT_GT(seen[2], 0);  // kB locked
  ASSERT_EQ(wait_for(host, 60), 0) << slurp(d / "run.err");
  const json j = json::parse(slurp(d / "run.json"));
  EXPECT_TRUE(j["completed"].get<bool>());
  EXPECT_EQ(j["realtime"]["policy"].get<std::string>(), "SCHED_FIFO");
  EXPECT_EQ(j["realtime"]["priority"].get<int>(), 20);
  EXPECT_TRUE(j["realtime"]["memory_locked"].get<bool>());
  EXPECT_EQ(sim.stop()["commands_outside_limits"].get<int>(), 0);
}

TEST(Control, CtrlCIsAControlledStopAndTheReportShowsTheTelemetry) {
  Dir d;
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0 --speed " + kSpeed);
  const pid_t host = spawn_run(d, sim.url, k, kShortMove, true, "run.json", "run.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  kill(host, SIGINT);
  EXPECT_EQ(wait_for(host, 20), 5) << slurp(d / "run.err");
  const json j = json::parse(slurp(d / "run.json"));
  EXPECT_FALSE(j["completed"].get<bool>());
  EXPECT_TRUE(j["interrupted"].get<bool>());
  EXPECT_TRUE(j["fault"].is_null());
  // not a final error: where the rods stopped and what was still to go
  EXPECT_TRUE(j["final_error"].is_null());
  ASSERT_TRUE(j["stopped_at"].is_object()) << j.dump();
  EXPECT_GT(j["distance_to_go"].get<double>(), 0.01);
  EXPECT_EQ(j["telemetry"]["expected"].get<int>(), j["telemetry"]["received"].get<int>() + j["telemetry"]["recovered"].get<int>() +
                                                        j["telemetry"]["lost"].get<int>());
  // the unit decelerated along the path and stands: no program, no fault, released (no watchdog trip)
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(st.code, 0) << st.err;
  const auto names = st.j()["status_names"].dump();
  EXPECT_EQ(names.find("running"), std::string::npos) << names;
  EXPECT_EQ(names.find("fault"), std::string::npos) << names;
  EXPECT_EQ(st.j()["moves"].get<int>(), 0);
  // a whole move with its page: Fig. 9 from the telemetry
  const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --report " + d / "run.html" + " --json", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(r.j()["report"].get<std::string>(), d / "run.html");
  const std::string page = slurp(d / "run.html");
  EXPECT_GT(page.size(), 100000u);
  EXPECT_NE(page.find("measured (telemetry)"), std::string::npos);
  EXPECT_NE(page.find("tripod run"), std::string::npos);
  EXPECT_NE(page.find("--report"), std::string::npos) << "the page's command line is not the whole one";
  const json dj = sim.stop();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  EXPECT_FALSE(dj["safe_state"].get<bool>());
}

// Processor in the loop: the demo's feasible move on the DCU firmware in QEMU (netduinoplus2, -icount),
// the plant and the simulated EPOS in lockstep, the turntable turning through the EPOS's frames; its
// telemetry against the virtual DCU's run of the same program and seed (the same float core, bit for bit).
TEST(Control, TheDemosMoveRunsOnTheFirmwareInQemu) {
  Dir d;
  const Result r = tripod(d, "pil " + kDemoMove + " --yaw 0.3 --json", 600);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = r.j();
  EXPECT_TRUE(j["completed"].get<bool>());
  EXPECT_TRUE(j["sil_completed"].get<bool>());
  // the targets: the control step, flash, RAM (the stack's room included), the CPU's load
  EXPECT_LE(j["instructions_per_step"]["max"].get<double>(), 2000);
  EXPECT_GT(j["instructions_per_step"]["steps_measured"].get<int>(), 10000);
  EXPECT_LE(j["flash_bytes"].get<int>(), 64 * 1024);
  EXPECT_LE(j["ram_bytes"].get<int>(), 32 * 1024);
  EXPECT_LT(j["stack_bytes"]["used"].get<int>(), j["stack_bytes"]["size"].get<int>());
  EXPECT_LT(j["cpu_load"]["fraction_at_168_mhz"].get<double>(), 0.5);
  EXPECT_GT(j["main_loop_instructions"]["heartbeat"]["frames"].get<int>(), 500);
  EXPECT_GT(j["main_loop_instructions"]["telemetry_sent"]["frames"].get<int>(), 500);
  // the same as the virtual DCU, sample for sample
  EXPECT_EQ(j["sitl_max_difference_m"].get<double>(), 0.0);
  EXPECT_GT(j["samples_compared"].get<int>(), 1000);
  EXPECT_EQ(j["telemetry"]["lost"].get<int>(), 0);
  EXPECT_EQ(j["commands_outside_limits"].get<int>(), 0);
  // the turntable there, through the EPOS
  EXPECT_NEAR(j["turntable"]["final_rad"].get<double>(), 0.3, 1e-3);
  EXPECT_GE(j["turntable"]["epos"]["setpoints"].get<int>(), 1);
  EXPECT_EQ(j["turntable"]["epos"]["crc_errors"].get<int>(), 0);
  EXPECT_EQ(j["turntable"]["epos"]["state"].get<std::string>(), "operation enabled");
  RecordProperty("instructions_max", std::to_string(j["instructions_per_step"]["max"].get<double>()));
}

// QEMU's USART brings a host byte as soon as the firmware has read the last: the host ring fills
// whenever the main loop is slower than the line's bytes come. The PIL image with a ring of 32 bytes
// (tripod-dcu-pil-ring32) fills it in every frame of more than 32 bytes; the line is held back while
// it is full, and the move runs as on the full-sized ring, with nothing lost
TEST(Control, AFullHostRingOnTheFirmwareHoldsTheLineBackAndLosesNothing) {
  Dir d;
  const std::string image = (fs::path(TRIPOD_BINARY_DIR) / "firmware" / "tripod-dcu-pil-ring32.elf").string();
  ASSERT_TRUE(fs::exists(image)) << image;
  const Result r = tripod(d, "pil " + kShortMove + " --firmware " + image + " --json", 600);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = r.j();
  EXPECT_TRUE(j["completed"].get<bool>());
  EXPECT_EQ(j["sitl_max_difference_m"].get<double>(), 0.0);
  EXPECT_EQ(j["telemetry"]["lost"].get<int>(), 0);
  EXPECT_EQ(j["commands_outside_limits"].get<int>(), 0);
}

// A new board: dcu-sim with an empty flash is unconfigured, and refuses a host, naming both hashes; tripod
// dcu configure sends the robot file's record, which it keeps in its flash and uses from its next start; a
// host with another robot file is refused with both hashes named
TEST(Control, AnUnconfiguredDcuIsConfiguredOnceAndUsesItFromItsNextStart) {
  Dir d;
  const std::string k = key(d);
  const std::string flash = d / "flash.bin";
  {
    DcuSim sim(d, "dcu-sim --listen udp://127.0.0.1:0 --key " + k + " --speed 2 --flash " + flash);
    const Result refused = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --json", 30);
    EXPECT_EQ(refused.code, 3) << refused.out << refused.err;
    EXPECT_NE(refused.err.find("no configuration (its hash 0000000000000000"), std::string::npos) << refused.err;
    const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
    ASSERT_EQ(st.code, 0) << st.err;
    EXPECT_NE(st.j()["status_names"].dump().find("unconfigured"), std::string::npos) << st.out;
    EXPECT_FALSE(st.j()["robot_matches"].get<bool>());
    const Result cfg = tripod(d, "dcu configure --dcu " + sim.url + " --key " + k + " --json");
    ASSERT_EQ(cfg.code, 0) << cfg.out << cfg.err;
    EXPECT_EQ(cfg.j()["result"], "ok");
    EXPECT_EQ(cfg.j()["robot_before"], std::string(64, '0'));
    EXPECT_EQ(cfg.j()["record_bytes"].get<int>(), 284);
    // the flash holds the record the host sent: its hash is the one it names
    const std::string rec = slurp(flash);
    ASSERT_EQ(rec.size(), 284u);
    std::string tail_hex;
    for (size_t i = 252; i < 284; ++i) tail_hex += fmt2("%02x", uint8_t(rec[i]));
    EXPECT_EQ(tail_hex, cfg.j()["record"].get<std::string>());
    sim.stop();
  }
  // its next start: configured from its flash, a move runs at once
  DcuSim sim(d, "dcu-sim --listen udp://127.0.0.1:0 --key " + k + " --speed 2 --flash " + flash, "dcu2");
  const Result r = tripod(d, "run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --json", 60);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(r.j()["completed"].get<bool>());
  // a host whose robot file differs in one DCU setting: refused, both hashes named
  const std::string other = d / "other.yaml";
  {
    std::ofstream o(other);
    // (config/paper.yaml's dcu section with one more key)
    std::string t = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
    const std::string at = "\ndcu:\n";
    ASSERT_NE(t.find(at), std::string::npos);
    t.insert(t.find(at) + at.size(), "  soft_margin: 0.003\n");
    o << t;
  }
  const Result no = tripod(d, "--config " + other + " run --dcu " + sim.url + " --key " + k + " " + kShortMove + " --json", 30);
  EXPECT_EQ(no.code, 3) << no.out << no.err;
  const Result st = tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json");
  ASSERT_EQ(st.code, 0) << st.err;
  const std::string mine = st.j()["robot"].get<std::string>().substr(0, 16);
  EXPECT_NE(no.err.find("configured for another robot (its hash " + mine), std::string::npos) << no.err;
  EXPECT_NE(no.err.find(other + "'s "), std::string::npos) << no.err;
  const json dj = sim.stop();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
}

// The firmware in QEMU with an erased configuration sector: unconfigured; configured over its host link
// with a robot file whose range for link 1 is narrower, it reports that range, stores the record (the PIL's
// flash), and starts from it the next time
TEST(Control, TheFirmwareInQemuIsConfiguredOverItsLinkAndStartsFromItsFlash) {
  Dir d;
  const std::string k = key(d);
  const std::string flash = d / "fw-flash.bin", narrow = d / "narrow.yaml";
  {
    std::string y = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
    const std::string from = "l1: {min: 1.160, max: 1.770}";
    ASSERT_NE(y.find(from), std::string::npos);
    y.replace(y.find(from), from.size(), "l1: {min: 1.160, max: 1.600}");
    // (the potentiometer stays as mounted: the paper's map of link 1)
    y += "\nsensors:\n  l1: {offset: " + fmt2("%.17g", 1.160 - 50 * (0.61 / 3995.0)) + ", gain: " + fmt2("%.17g", 0.61 / 3995.0) + "}\n";
    std::ofstream(narrow) << y;
  }
  {
    DcuSim fw(d, "pil --pty " + d / "fw.pty --key " + k + " --flash " + flash, "fw");
    const Result st = tripod(d, "--config " + narrow + " dcu status --dcu " + fw.url + " --key " + k + " --json", 60);
    ASSERT_EQ(st.code, 0) << st.err;
    EXPECT_NE(st.j()["status_names"].dump().find("unconfigured"), std::string::npos) << st.out;
    const Result cfg = tripod(d, "--config " + narrow + " dcu configure --dcu " + fw.url + " --key " + k + " --json", 60);
    ASSERT_EQ(cfg.code, 0) << cfg.out << cfg.err;
    const Result st2 = tripod(d, "--config " + narrow + " dcu status --dcu " + fw.url + " --key " + k + " --json", 60);
    ASSERT_EQ(st2.code, 0) << st2.err;
    EXPECT_TRUE(st2.j()["robot_matches"].get<bool>()) << st2.out;
    EXPECT_NEAR(st2.j()["ranges"]["l_max"][0].get<double>(), 1.600, 1e-6);
    EXPECT_NEAR(st2.j()["ranges"]["l_max"][1].get<double>(), 1.750, 1e-6);
    const json fj = fw.stop();
    EXPECT_EQ(fj["config_stored"].get<int>(), 1);
  }
  ASSERT_EQ(slurp(flash).size(), 284u);
  DcuSim fw(d, "pil --pty " + d / "fw.pty --key " + k + " --flash " + flash, "fw2");
  const Result st = tripod(d, "--config " + narrow + " dcu status --dcu " + fw.url + " --key " + k + " --json", 60);
  ASSERT_EQ(st.code, 0) << st.err;
  EXPECT_TRUE(st.j()["robot_matches"].get<bool>()) << st.out;
  EXPECT_EQ(st.j()["status_names"].dump().find("unconfigured"), std::string::npos) << st.out;
  EXPECT_NEAR(st.j()["ranges"]["l_max"][0].get<double>(), 1.600, 1e-6);
  fw.stop();
}

// The firmware's pace behind a pseudo-terminal: the speed asked, where the machine can keep up with it
// (a twentieth of real time: this machine's QEMU reaches about a fifth), neither ahead nor behind
TEST(Control, TheFirmwaresPaceIsTheOneAsked) {
  Dir d;
  const std::string k = key(d);
  const Result r = tripod(d, "pil --pty " + d / "pace.pty --key " + k + " --speed 0.05 --exit-after 4 --json", 60);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = r.j();
  EXPECT_NEAR(j["speed_reached"].get<double>(), 0.05, 0.05 * 0.05) << r.out;
  EXPECT_GT(j["ticks"].get<int>(), 150);
  EXPECT_FALSE(fs::exists(d / "pace.pty"));
}

TEST(Control, TheFirmwareInQemuServesTripodRunOverAPseudoTerminal) {
  // the firmware's host link, as a board's serial line would be: tripod run drives it, the turntable too
  Dir d;
  const std::string k = key(d);
  DcuSim fw(d, "pil --pty " + d / "fw.pty" + " --key " + k, "fw");
  EXPECT_EQ(fw.url, "serial://" + d / "fw.pty");
  const Result r = tripod(d, "run --dcu " + fw.url + " --key " + k + " " + kPtyMove + " --yaw 0.2 --json", 240);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = r.j();
  EXPECT_TRUE(j["completed"].get<bool>());
  EXPECT_NEAR(j["dcu"]["speed"].get<double>(), kPtyDefaultSpeed, 1e-7);  // its WELCOME's pace (a float)
  // and the pace the host measured from its ticks: never ahead (the arrivals' jitter aside)
  EXPECT_LE(j["dcu"]["pace_measured"].get<double>(), kPtyDefaultSpeed * 1.01);
  EXPECT_GT(j["dcu"]["pace_measured"].get<double>(), 0.0);
  EXPECT_EQ(j["telemetry"]["lost"].get<int>(), 0);
  EXPECT_LT(j["final_error"].get<double>(), 0.5e-3);
  const Result st = tripod(d, "dcu status --dcu " + fw.url + " --key " + k + " --json");
  ASSERT_EQ(st.code, 0) << st.err;
  EXPECT_EQ(st.j()["moves"].get<int>(), 1);
  EXPECT_EQ(st.j()["firmware"].get<std::string>(), "tripod-dcu 0.5");
  const json fj = fw.stop();
  EXPECT_EQ(fj["commands_outside_limits"].get<int>(), 0);
  EXPECT_NEAR(fj["turntable_rad"].get<double>(), 0.2, 1e-3);
  EXPECT_LE(fj["instructions_per_step"]["max"].get<double>(), 2000);
  // the pace: never ahead of the speed asked (a tick runs only once the wall clock has reached it). How
  // near it comes is this shared machine's at the time: reported here, held by TheFirmwaresPaceIsTheOneAsked
  const double reached = fj["speed_reached"].get<double>();
  EXPECT_GT(reached, 0.0);
  EXPECT_LE(reached, kPtyDefaultSpeed * 1.001);
  RecordProperty("speed_reached", std::to_string(reached));
  EXPECT_FALSE(fs::exists(d / "fw.pty"));
  // and its refusals
  Result bad = tripod(d, "pil --pty " + d / "x.pty");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--key"), std::string::npos) << bad.err;
  bad = tripod(d, "pil --pty " + d / "x.pty --key " + k + " " + kShortMove);
  EXPECT_EQ(bad.code, 2);
  bad = tripod(d, "pil --pty " + d / "x.pty --key " + k + " --speed 3");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--speed"), std::string::npos) << bad.err;
  bad = tripod(d, "pil --pty " + d / "x.pty --key " + k + " --law fastest");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--law"), std::string::npos) << bad.err;
  bad = tripod(d, "pil " + kShortMove + " --speed 0.5");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--speed"), std::string::npos) << bad.err;
  bad = tripod(d, "pil");
  EXPECT_EQ(bad.code, 2);
  EXPECT_FALSE(fs::exists(d / "x.pty"));
}

// a process's children, from /proc (its state letter too: 'Z', dead and not yet reaped)
static std::vector<std::pair<pid_t, char>> children_of(pid_t parent) {
  std::vector<std::pair<pid_t, char>> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string n = e.path().filename();
    if (n.empty() || !std::all_of(n.begin(), n.end(), ::isdigit)) continue;
    const std::string st = slurp(e.path() / "stat");
    const size_t close = st.rfind(')');  // "pid (comm) S ppid ..."
    if (close == std::string::npos) continue;
    char state = 0;
    int ppid = 0;
    if (std::sscanf(st.c_str() + close + 1, " %c %d", &state, &ppid) == 2 && ppid == parent) out.emplace_back(std::stoi(n), state);
  }
  return out;
}

static bool running(pid_t pid) {
  const std::string st = slurp("/proc/" + std::to_string(pid) + "/stat");
  const size_t close = st.rfind(')');
  return close != std::string::npos && close + 2 < st.size() && st[close + 2] != 'Z' && st[close + 2] != 'X';
}

TEST(Control, AKilledPilTakesItsQemuWithIt) {
  // killed, tripod pil runs no destructor: its QEMU must still end, not spin on a core for ever
  Dir d;
  const std::string k = key(d);
  DcuSim fw(d, "pil --pty " + d / "fw.pty" + " --key " + k + " --speed 0.25", "fw");
  const auto kids = children_of(fw.pid);
  ASSERT_EQ(kids.size(), 1u);
  const pid_t qemu = kids[0].first;
  const std::string cmdline = slurp("/proc/" + std::to_string(qemu) + "/cmdline");
  EXPECT_NE(cmdline.find("qemu-system-arm"), std::string::npos);
  ASSERT_TRUE(running(qemu));
  // its sockets' folder (the key's record in it): gone once the firmware runs, so that a killed tripod
  // pil, which runs no destructor, leaves nothing behind
  const size_t at = cmdline.find("/tmp/tripod_pil_");
  const std::string folder = at == std::string::npos ? std::string() : cmdline.substr(at, cmdline.find('/', at + 5) - at);
  ASSERT_EQ(folder.size(), std::string("/tmp/tripod_pil_XXXXXX").size()) << cmdline;
  EXPECT_FALSE(fs::exists(folder));
  kill(fw.pid, SIGKILL);
  EXPECT_EQ(wait_for(fw.pid, 5), -SIGKILL);
  fw.pid = -1;
  bool gone = false;
  for (int n = 0; n < 400 && !gone; ++n) {
    gone = !running(qemu);
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(gone) << "QEMU " << qemu << " outlived its tripod pil";
  if (!gone) kill(qemu, SIGKILL);
  EXPECT_FALSE(fs::exists(folder));
  if (fs::exists(folder)) fs::remove_all(folder);
}
