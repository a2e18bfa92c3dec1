// A hostile peer against `tripod dcu-sim` over UDP on 127.0.0.1, while a legitimate `tripod run` streams
// a program (docs/protocol.md section 13): floods of garbage, of forgeries with a good CRC, of recorded
// HELLOs; a HELLO meant to lock hosts out; empty, over-long and truncated datagrams. Each attack runs for
// a bounded time in turn. Asserted: the legitimate move completes with no sample lost for good, no
// watchdog trip, nothing commanded outside the limits, and every datagram the DCU took from its socket
// accepted or counted under a reason. The table of each attack (datagrams sent, the DCU's CPU, its
// counters) is printed and recorded.
//
// And the on-path diversion (section 4.2): a forwarder that sends each host frame first from its own
// address takes the answers; the host loses its link and says so, the DCU comes to its safe state by its
// watchdog, and nothing is commanded that the host did not send.
#include "process_util.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <random>

#include "dcu/unit.hpp"
#include "dcu/wire.hpp"

namespace {

namespace w = dcu::wire;
const std::string kSource = TRIPOD_SOURCE_DIR;

uint16_t free_port() {
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET, a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  close(s);
  return ntohs(a.sin_port);
}

std::array<uint8_t, 32> read_key(const std::string& path) {
  const std::string t = slurp(path);
  std::array<uint8_t, 32> k{};
  for (int i = 0; i < 32; ++i) k[i] = uint8_t(std::stoi(t.substr(2 * size_t(i), 2), nullptr, 16));
  return k;
}

double cpu_of(pid_t pid) {  // user + system time of a process [s]
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream f(s.substr(close + 2));
  std::string x;
  long ut = 0, st = 0;
  for (int i = 3; i <= 15 && f >> x; ++i) {
    if (i == 14) ut = std::stol(x);
    if (i == 15) st = std::stol(x);
  }
  return double(ut + st) / double(sysconf(_SC_CLK_TCK));
}

struct Udp {
  int fd = -1;
  sockaddr_in to{};
  explicit Udp(uint16_t port) {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    to.sin_family = AF_INET, to.sin_port = htons(port), to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~Udp() { close(fd); }
  bool send(const uint8_t* p, size_t n) { return sendto(fd, p, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) == ssize_t(n); }
  void drain() {  // (the DCU's answers to the attacker: read and forgotten)
    uint8_t b[2048];
    while (recv(fd, b, sizeof b, MSG_DONTWAIT) > 0) {
    }
  }
};

std::vector<uint8_t> seal(const dcu::FrameMac& mac, uint8_t type, uint64_t session, uint32_t seq, const uint8_t* p, size_t n) {
  w::Header h;
  h.type = type, h.session = session, h.seq = seq;
  std::vector<uint8_t> f(w::kOverhead + n);
  w::seal(mac, h, p, n, f.data());
  return f;
}

struct Attack {
  std::string name;
  double seconds;
  double rate;  // datagrams a second at most
  std::function<std::vector<uint8_t>(std::mt19937_64&, uint64_t)> make;
};

}  // namespace

TEST(HostilePeer, AttacksDuringAMoveMoveNothingAndLoseNoLegitimateSample) {
  Dir d;
  const std::string k = key(d);
  const auto kb = read_key(k);
  dcu::FrameMac mac;
  mac.set_key(kb.data());
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0");
  const uint16_t port = uint16_t(std::stoi(sim.url.substr(sim.url.rfind(':') + 1)));
  // a recording: 500 HELLOs a host sent earlier, under this key, each with a challenge of its day
  std::vector<std::vector<uint8_t>> hellos;
  std::mt19937_64 rec(5);
  for (int i = 0; i < 500; ++i) {
    w::Hello m;
    for (auto& b : m.nonce) b = uint8_t(rec());
    m.challenge = rec() | 1;
    uint8_t p[32];
    m.encode(p);
    hellos.push_back(seal(mac, w::kHello, 0, 0, p, 32));
  }
  // frames of a session, under the key: truncated at every length, none of them whole
  std::vector<std::vector<uint8_t>> cut;
  for (uint8_t type : {w::kHeartbeat, w::kCommand, w::kKnots, w::kResend}) {
    uint8_t p[w::kMaxPayload]{};
    const size_t n = type == w::kHeartbeat ? 0 : type == w::kCommand ? 16 : type == w::kResend ? 8 : 12 + 16 * 32;
    if (type == w::kKnots) w::put16(p + 8, 32);
    if (type == w::kResend) w::put16(p + 4, 5);
    const auto f = seal(mac, type, 0x1234, 7, p, n);
    for (size_t len = 0; len < f.size(); ++len) cut.emplace_back(f.begin(), f.begin() + long(len));
  }
  const std::vector<Attack> attacks = {
      {"garbage", 1.0, 20000, [](std::mt19937_64& g, uint64_t) {
         std::vector<uint8_t> f(1 + g() % 600);
         for (auto& b : f) b = uint8_t(g());
         return f;
       }},
      {"forged (good CRC, made-up tag)", 1.0, 20000, [](std::mt19937_64& g, uint64_t i) {
         std::vector<uint8_t> f(w::kOverhead + (i % 2 ? 16 : 32));
         for (auto& b : f) b = uint8_t(g());
         f[0] = 1, f[1] = i % 2 ? w::kCommand : w::kHello;
         w::put16(f.data() + 2, uint16_t(f.size() - w::kOverhead));
         w::put32(f.data() + f.size() - 4, w::crc32(f.data(), f.size() - 4));
         return f;
       }},
      {"recorded HELLOs", 1.0, 20000, [&](std::mt19937_64&, uint64_t i) { return hellos[i % hellos.size()]; }},
      {"lockout HELLO (challenge 2^64-1)", 0.2, 50, [&](std::mt19937_64&, uint64_t) {
         w::Hello m;
         m.challenge = ~uint64_t(0);
         uint8_t p[32];
         m.encode(p);
         return seal(mac, w::kHello, 0, 0, p, 32);
       }},
      {"sizes (0, 561, 4097, 65507 bytes)", 1.0, 4000, [](std::mt19937_64& g, uint64_t i) {
         const size_t n[4] = {0, w::kMaxFrame + 1, 4097, 65507};
         std::vector<uint8_t> f(n[i % 4]);
         for (auto& b : f) b = uint8_t(g());
         return f;
       }},
      {"truncated frames", 1.0, 10000, [&](std::mt19937_64&, uint64_t i) { return cut[i % cut.size()]; }},
  };
  double total = 0;
  for (const auto& a : attacks) total += a.seconds;
  // the legitimate host: a move longer than the attacks, from a second in
  const pid_t host = spawn({kTripod, "run", "--dcu", sim.url, "--key", k, "--to", "0.1,1.4,0.2", "--T", std::to_string(total + 3), "--json"},
                           d / "run.out", d / "run.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  Udp u(port);
  std::mt19937_64 g(17);
  std::string table = "attack | datagrams sent | DCU CPU % | accepted | crc | mac | replay | malformed | challenges\n";
  std::vector<json> rows;
  auto look = [&]() { return tripod(d, "dcu status --dcu " + sim.url + " --key " + k + " --json"); };
  json prev = look().j();
  for (const auto& a : attacks) {
    const double t0 = now(), c0 = cpu_of(sim.pid);
    uint64_t sent = 0;
    while (now() - t0 < a.seconds) {
      // paced: never ahead of the rate, in bursts of at most 64
      const uint64_t due = uint64_t((now() - t0) * a.rate);
      for (int b = 0; b < 64 && sent < due; ++b) {
        const auto f = a.make(g, sent);
        u.send(f.data(), f.size());
        ++sent;
      }
      u.drain();
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    const double cpu = (cpu_of(sim.pid) - c0) / (now() - t0) * 100;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const json now_j = look().j();
    auto delta = [&](const char* a1, const char* a2 = nullptr) {
      const json& x = a2 ? now_j["frames"][a1][a2] : now_j["frames"][a1];
      const json& y = a2 ? prev["frames"][a1][a2] : prev["frames"][a1];
      return x.get<long>() - y.get<long>();
    };
    json row{{"attack", a.name}, {"sent", sent}, {"cpu_percent", cpu}, {"accepted", delta("accepted")},
             {"crc", delta("refused", "crc")}, {"mac", delta("refused", "mac")}, {"replay", delta("refused", "replay")},
             {"malformed", delta("refused", "malformed")}, {"challenges", delta("challenges")}};
    rows.push_back(row);
    char line[256];
    std::snprintf(line, sizeof line, "%s | %llu | %.0f | %ld | %ld | %ld | %ld | %ld | %ld\n", a.name.c_str(), (unsigned long long)sent, cpu,
                  row["accepted"].get<long>(), row["crc"].get<long>(), row["mac"].get<long>(), row["replay"].get<long>(),
                  row["malformed"].get<long>(), row["challenges"].get<long>());
    table += line;
    prev = now_j;
  }
  const int code = wait_for(host, total + 30);
  const json run = json::parse(slurp(d / "run.out"), nullptr, false);
  // a new host after it all: no lockout
  const Result after = look();
  const json dj = sim.stop();
  std::printf("%s", table.c_str());
  RecordProperty("attacks", json(rows).dump());
  ASSERT_EQ(code, 0) << slurp(d / "run.err") << slurp(d / "run.out");
  ASSERT_FALSE(run.is_discarded());
  EXPECT_EQ(run["telemetry"]["lost"].get<int>(), 0) << run["telemetry"].dump();
  EXPECT_EQ(run["telemetry"]["received"].get<int>() + run["telemetry"]["recovered"].get<int>(), run["telemetry"]["expected"].get<int>());
  std::printf("legitimate samples: expected %d, received %d, recovered by RESEND %d, lost %d\n", run["telemetry"]["expected"].get<int>(),
              run["telemetry"]["received"].get<int>(), run["telemetry"]["recovered"].get<int>(), run["telemetry"]["lost"].get<int>());
  RecordProperty("recovered", run["telemetry"]["recovered"].get<int>());
  EXPECT_EQ(after.code, 0) << after.err;
  EXPECT_EQ(dj["faults"].dump().find("watchdog"), std::string::npos) << dj.dump();
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  // every datagram the unit took accepted or counted under a reason
  const json& f = dj["frames"];
  const long counted = f["accepted"].get<long>() + f["refused"]["crc"].get<long>() + f["refused"]["mac"].get<long>() +
                       f["refused"]["replay"].get<long>() + f["refused"]["malformed"].get<long>() + f["challenges"].get<long>();
  EXPECT_EQ(counted, dj["datagrams"].get<long>()) << dj.dump();
  uint64_t sent_all = 0;
  for (const auto& r : rows) sent_all += r["sent"].get<uint64_t>();
  std::printf("datagrams: the attacker sent %llu; the DCU took %ld from its socket, counted %ld\n", (unsigned long long)sent_all,
              dj["datagrams"].get<long>(), counted);
  // each attack's datagrams where they belong: of the frames the DCU counted during it (the socket may
  // have dropped some of a flood before the DCU read them), nine in ten at least under the attack's
  // reason (the host's own frames, and the looks' HELLOs, are counted too: a few hundred a second)
  for (const auto& r : rows) {
    const std::string n = r["attack"];
    const long all = r["accepted"].get<long>() + r["crc"].get<long>() + r["mac"].get<long>() + r["replay"].get<long>() +
                     r["malformed"].get<long>() + r["challenges"].get<long>();
    long expected = 0;
    if (n == "garbage") expected = r["crc"].get<long>() + r["malformed"].get<long>();
    else if (n.rfind("forged", 0) == 0) expected = r["mac"].get<long>();
    else if (n.rfind("recorded", 0) == 0 || n.rfind("lockout", 0) == 0) expected = r["challenges"].get<long>();
    else expected = r["malformed"].get<long>();
    if (n.rfind("lockout", 0) == 0) EXPECT_GE(expected, long(r["sent"].get<uint64_t>()) - 2) << n;  // (a slow trickle: none dropped)
    else EXPECT_GE(expected, all * 9 / 10 - 10) << n << ": " << r.dump();
  }
}

// An on-path thief that sends each host frame first from its own address takes the answers (docs/
// protocol.md section 4.2, the decision on defect 12): the host hears nothing, takes its link for lost
// and says so; the DCU, whose frames stop with the host's, comes to its safe state by its watchdog, and
// commands nothing outside the limits
TEST(HostilePeer, AnOnPathThiefTakesTheAnswersAndTheHostLosesItsLinkSafely) {
  Dir d;
  const std::string k = key(d);
  DcuSim sim(d, "dcu-sim --key " + k + " --listen udp://127.0.0.1:0");
  const std::string target = sim.url.substr(sim.url.rfind(':') + 1);
  const uint16_t port = free_port();
  const pid_t proxy = spawn({TRIPOD_PROXY, "--listen", std::to_string(port), "--target", target, "--seconds", "30", "--divert-after", "2",
                             "--stats", d / "proxy.json"},
                            d / "p.out", d / "p.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const double t0 = now();
  const Result r = tripod(d, "run --dcu udp://127.0.0.1:" + std::to_string(port) + " --key " + k + " --to 0.1,1.4,0.2 --T 8 --json", 30);
  const double ran = now() - t0;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(proxy, SIGTERM);
  wait_for(proxy, 5);
  const json dj = sim.stop();
  const json px = json::parse(slurp(d / "proxy.json"), nullptr, false);
  ASSERT_FALSE(px.is_discarded());
  std::printf("the thief sent %ld copies first and took %ld answers; the host ran %.2f s\n", px["diverted"].get<long>(),
              px["stolen"].get<long>(), ran);
  EXPECT_EQ(r.code, 3) << r.out << r.err;  // the link lost
  const json rj = json::parse(r.out, nullptr, false);
  ASSERT_FALSE(rj.is_discarded()) << r.out << r.err;
  EXPECT_NE(rj.value("why", std::string()).find("no frame from the DCU"), std::string::npos) << r.out;
  EXPECT_FALSE(rj["completed"].get<bool>());
  EXPECT_LT(ran, 2 + 1.5);  // within the link-lost time of the diversion, and the host's wind-up
  EXPECT_GT(px["stolen"].get<long>(), 10);
  EXPECT_NE(dj["faults"].dump().find("watchdog"), std::string::npos) << dj.dump();
  EXPECT_TRUE(dj["safe_state"].get<bool>());
  EXPECT_EQ(dj["commands_outside_limits"].get<int>(), 0);
  RecordProperty("stolen", px["stolen"].get<long>());
}
