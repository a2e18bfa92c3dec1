// A lossy UDP link for the tests: listens on 127.0.0.1:LISTEN, forwards to 127.0.0.1:TARGET and back to
// whoever last sent to it, dropping, duplicating, delaying out of order and corrupting datagrams both ways
// with seeded chances. Bounded: it exits after --seconds, or on SIGTERM. With --record FILE it writes
// every datagram the host sent (length-prefixed) for a later replay; with --replay FILE it sends such a
// file's datagrams to TARGET and exits. With --divert-after S it is also an on-path thief from S seconds
// on: each host datagram goes to TARGET first from a socket of its own, then as the host's; what the
// target answers to the thief is read and forgotten (docs/protocol.md section 4.2).
//
//   udp_proxy --listen P --target Q [--drop 0.1] [--dup 0.05] [--reorder 0.2] [--corrupt 0.01]
//             [--seed N] [--seconds S] [--record FILE] [--stats FILE]
//   udp_proxy --target Q --replay FILE
#include <arpa/inet.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace {

volatile sig_atomic_t g_stop = 0;
void on_term(int) { g_stop = 1; }

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

sockaddr_in local(int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

struct Held {
  double at;
  bool to_target;
  std::vector<uint8_t> b;
};

}  // namespace

int main(int argc, char** argv) {
  int listen_port = 0, target = 0;
  double drop = 0, dup = 0, reorder = 0, corrupt = 0, seconds = 60, divert_after = -1;
  unsigned seed = 1;
  std::string record, replay, stats;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--listen") listen_port = std::atoi(v.c_str());
    else if (k == "--target") target = std::atoi(v.c_str());
    else if (k == "--drop") drop = std::atof(v.c_str());
    else if (k == "--dup") dup = std::atof(v.c_str());
    else if (k == "--reorder") reorder = std::atof(v.c_str());
    else if (k == "--corrupt") corrupt = std::atof(v.c_str());
    else if (k == "--seed") seed = unsigned(std::atoi(v.c_str()));
    else if (k == "--seconds") seconds = std::atof(v.c_str());
    else if (k == "--record") record = v;
    else if (k == "--replay") replay = v;
    else if (k == "--stats") stats = v;
    else if (k == "--divert-after") divert_after = std::atof(v.c_str());
    else return std::fprintf(stderr, "udp_proxy: unknown option %s\n", k.c_str()), 2;
  }
  if (target <= 0) return std::fprintf(stderr, "udp_proxy: --target PORT\n"), 2;
  const sockaddr_in to = local(target);
  if (!replay.empty()) {
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    std::ifstream in(replay, std::ios::binary);
    uint32_t n = 0;
    int sent = 0;
    while (in.read(reinterpret_cast<char*>(&n), 4) && n <= 2048) {
      std::vector<uint8_t> b(n);
      if (!in.read(reinterpret_cast<char*>(b.data()), n)) break;
      sendto(s, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
      ++sent;
      usleep(200);
    }
    std::printf("%d\n", sent);
    return 0;
  }
  signal(SIGTERM, on_term);
  signal(SIGINT, on_term);
  const int up = socket(AF_INET, SOCK_DGRAM, 0), down = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in la = local(listen_port);
  if (bind(up, reinterpret_cast<sockaddr*>(&la), sizeof la) != 0) return std::perror("udp_proxy: bind"), 1;
  connect(down, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  const int thief = socket(AF_INET, SOCK_DGRAM, 0);
  connect(thief, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  long n_diverted = 0, n_stolen = 0;
  const double t_start = now();
  std::mt19937_64 rng(seed);
  auto u = [&] { return std::uniform_real_distribution<double>(0, 1)(rng); };
  sockaddr_in host{};
  bool have_host = false;
  std::vector<Held> held;
  std::ofstream rec;
  if (!record.empty()) rec.open(record, std::ios::binary);
  long n_in = 0, n_dropped = 0, n_dup = 0, n_corrupt = 0, n_late = 0;
  const double end = now() + seconds;
  uint8_t buf[4096];
  while (!g_stop && now() < end) {
    pollfd p[3] = {{up, POLLIN, 0}, {down, POLLIN, 0}, {thief, POLLIN, 0}};
    poll(p, 3, 1);
    if (p[2].revents & POLLIN)
      while (recv(thief, buf, sizeof buf, MSG_DONTWAIT) > 0) ++n_stolen;
    for (int side = 0; side < 2; ++side) {
      if (!(p[side].revents & POLLIN)) continue;
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n = recvfrom(side == 0 ? up : down, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n <= 0) continue;
      ++n_in;
      if (side == 0) {
        host = from, have_host = true;
        if (rec.is_open()) {
          const uint32_t len = uint32_t(n);
          rec.write(reinterpret_cast<const char*>(&len), 4).write(reinterpret_cast<const char*>(buf), n);
        }
      }
      if (u() < drop) {
        ++n_dropped;
        continue;
      }
      const int copies = u() < dup ? 2 : 1;
      n_dup += copies - 1;
      for (int c = 0; c < copies; ++c) {
        Held h{now() + (u() < reorder ? 0.003 * u() : 0.0), side == 0, std::vector<uint8_t>(buf, buf + n)};
        n_late += h.at > now();
        if (u() < corrupt) {
          h.b[size_t(rng() % h.b.size())] ^= uint8_t(1 + rng() % 255);
          ++n_corrupt;
        }
        held.push_back(std::move(h));
      }
    }
    const double t = now();
    for (size_t k = 0; k < held.size();) {
      if (held[k].at <= t) {
        if (held[k].to_target && divert_after >= 0 && t - t_start >= divert_after) {
          send(thief, held[k].b.data(), held[k].b.size(), 0);  // the thief's copy first
          ++n_diverted;
        }
        if (held[k].to_target) send(down, held[k].b.data(), held[k].b.size(), 0);
        else if (have_host) sendto(up, held[k].b.data(), held[k].b.size(), 0, reinterpret_cast<const sockaddr*>(&host), sizeof host);
        held.erase(held.begin() + long(k));
      } else {
        ++k;
      }
    }
  }
  if (!stats.empty()) {
    std::ofstream s(stats);
    s << "{\"datagrams\":" << n_in << ",\"dropped\":" << n_dropped << ",\"duplicated\":" << n_dup << ",\"corrupted\":" << n_corrupt
      << ",\"delayed\":" << n_late << ",\"diverted\":" << n_diverted << ",\"stolen\":" << n_stolen << "}\n";
  }
  return 0;
}
