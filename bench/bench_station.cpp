// The station's latency on loopback: from a client's request to the answer, through the station, the
// DCU's link and back. The benchmark starts its own tripod dcu-sim (real time) and tripod station, in
// a temporary runtime folder, and talks HTTP/1.1 to the station over one kept-alive connection (so
// that a TCP handshake is not what is measured).
//
//   BM_StationStatus: GET status (the station alone)
//   BM_StationHold:   POST hold with nothing running (the station sends HOLD to the DCU and answers
//                     once the DCU's ACK is back: the DCU has acted on it)
//   BM_StationHoldHeld: POST hold during a move (the DCU holds the program's clock)
// Each reports the latencies' p50 and p99 [µs] besides Google Benchmark's mean.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

namespace {

namespace fs = std::filesystem;
const std::string kTripod = TRIPOD_BIN;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

pid_t spawn(const std::vector<std::string>& args, const std::string& out) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(o, 1), dup2(o, 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

bool wait_file(const std::string& p, double timeout) {
  const double end = now() + timeout;
  while (now() < end) {
    if (fs::exists(p) && !slurp(p).empty()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// the DCU, the station, and one kept-alive connection to it
struct Rig {
  std::string dir, token;
  pid_t sim = -1, station = -1;
  uint16_t port = 0;
  int sock = -1;
  bool ok = false;
  Rig() {
    char t[] = "/tmp/tripod_bench_XXXXXX";
    dir = mkdtemp(t);
    fs::create_directories(dir + "/run");
    chmod((dir + "/run").c_str(), 0700);
    setenv("XDG_RUNTIME_DIR", (dir + "/run").c_str(), 1);
    const std::string key = dir + "/k.key";
    if (waitpid(spawn({kTripod, "keygen", "--out", key}, dir + "/keygen.out"), nullptr, 0) < 0) return;
    sim = spawn({kTripod, "dcu-sim", "--key", key, "--listen", "udp://127.0.0.1:0", "--ready", dir + "/dcu.url"}, dir + "/sim.out");
    if (!wait_file(dir + "/dcu.url", 10)) return;
    station = spawn({kTripod, "station", "--dcu", slurp(dir + "/dcu.url"), "--key", key, "--listen", "http://127.0.0.1:0", "--log", dir,
                     "--ready", dir + "/station.url"},
                    dir + "/station.out");
    if (!wait_file(dir + "/station.url", 10)) return;
    const std::string url = slurp(dir + "/station.url");
    port = uint16_t(std::atoi(url.substr(url.rfind(':') + 1).c_str()));
    token = slurp(dir + "/run/tripod/station.token");
    sock = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const int one = 1;
    setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ok = connect(sock, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Rig() {
    if (sock >= 0) close(sock);
    for (pid_t p : {station, sim})
      if (p > 0) kill(p, SIGTERM), waitpid(p, nullptr, 0);
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  // one request, its whole answer read (Content-Length); the status code
  int request(const std::string& method, const std::string& path, const std::string& body = "") {
    std::string r = method + " /api/v1/" + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                    "\r\nAuthorization: Bearer " + token + "\r\nX-Tripod-Client: bench_station\r\n";
    if (!body.empty()) r += "Content-Type: application/json\r\n";
    r += "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    if (send(sock, r.data(), r.size(), MSG_NOSIGNAL) != ssize_t(r.size())) return -1;
    std::string in;
    char buf[16384];
    size_t need = std::string::npos;
    while (need == std::string::npos || in.size() < need) {
      const ssize_t n = recv(sock, buf, sizeof buf, 0);
      if (n <= 0) return -1;
      in.append(buf, size_t(n));
      const auto h = in.find("\r\n\r\n");
      if (need == std::string::npos && h != std::string::npos) {
        const auto cl = in.find("Content-Length: ");
        need = h + 4 + (cl != std::string::npos && cl < h ? std::stoul(in.substr(cl + 16)) : 0);
      }
    }
    return std::atoi(in.c_str() + 9);
  }
};

Rig& rig() {
  static Rig r;
  return r;
}

void report(benchmark::State& state, std::vector<double>& lat) {
  if (lat.empty()) return;
  std::sort(lat.begin(), lat.end());
  state.counters["p50_us"] = lat[lat.size() / 2] * 1e6;
  state.counters["p99_us"] = lat[std::min(lat.size() - 1, lat.size() * 99 / 100)] * 1e6;
  state.counters["max_us"] = lat.back() * 1e6;
}

void BM_StationStatus(benchmark::State& state) {
  Rig& r = rig();
  if (!r.ok) return state.SkipWithError("no station");
  std::vector<double> lat;
  for (auto _ : state) {
    const double t0 = now();
    if (r.request("GET", "status") != 200) return state.SkipWithError("status refused");
    lat.push_back(now() - t0);
  }
  report(state, lat);
}
BENCHMARK(BM_StationStatus)->Iterations(2000)->UseRealTime();

void BM_StationHold(benchmark::State& state) {
  Rig& r = rig();
  if (!r.ok) return state.SkipWithError("no station");
  std::vector<double> lat;
  for (auto _ : state) {
    const double t0 = now();
    if (r.request("POST", "hold") != 200) return state.SkipWithError("hold refused");
    lat.push_back(now() - t0);
  }
  report(state, lat);
}
BENCHMARK(BM_StationHold)->Iterations(2000)->UseRealTime();

void BM_StationHoldHeld(benchmark::State& state) {
  Rig& r = rig();
  if (!r.ok) return state.SkipWithError("no station");
  // a long move, held and resumed again and again
  if (r.request("POST", "move", R"({"to":[0.1,1.4,0.2],"T":600,"go":true})") != 200) return state.SkipWithError("move refused");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::vector<double> lat;
  for (auto _ : state) {
    const double t0 = now();
    if (r.request("POST", "hold") != 200) return state.SkipWithError("hold refused");
    lat.push_back(now() - t0);
    state.PauseTiming();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    r.request("POST", "resume");
    state.ResumeTiming();
  }
  report(state, lat);
  r.request("POST", "stop");
}
BENCHMARK(BM_StationHoldHeld)->Iterations(500)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
