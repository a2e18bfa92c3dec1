#include "host/link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sodium.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

namespace host {

namespace w = dcu::wire;
using tripod::Error;

namespace {

Error fail(const std::string& m) { return Error{Error::Code::invalid_argument, m}; }
std::string sys(const std::string& what) { return what + ": " + std::strerror(errno); }

// HOST:PORT, the port 1..65535 (0 too when `any`: a port the system chooses)
bool split_host_port(const std::string& s, std::string& host, uint16_t& port, bool any = false) {
  const auto c = s.rfind(':');
  if (c == std::string::npos || c == 0 || c + 1 >= s.size() || s.size() - c - 1 > 5) return false;
  for (size_t i = c + 1; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  const long p = std::stol(s.substr(c + 1));
  if (p < (any ? 0 : 1) || p > 65535) return false;
  host = s.substr(0, c);
  port = uint16_t(p);
  return true;
}

bool resolve(const std::string& host, uint16_t port, sockaddr_in& out) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &res) != 0 || !res) return false;
  out = *reinterpret_cast<sockaddr_in*>(res->ai_addr);
  out.sin_port = htons(port);
  freeaddrinfo(res);
  return true;
}

bool set_raw(int fd, speed_t baud) {
  termios t{};
  if (tcgetattr(fd, &t) != 0) return false;
  cfmakeraw(&t);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  cfsetispeed(&t, baud);
  cfsetospeed(&t, baud);
  return tcsetattr(fd, TCSANOW, &t) == 0;
}

bool write_all(int fd, const uint8_t* p, size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, p, n);
    if (k < 0 && (errno == EINTR || errno == EAGAIN)) {
      pollfd pf{fd, POLLOUT, 0};
      ::poll(&pf, 1, 100);
      continue;
    }
    if (k <= 0) return false;
    p += k, n -= size_t(k);
  }
  return true;
}

class UdpLink : public Transport {
 public:
  explicit UdpLink(int fd) : fd_(fd) {}
  ~UdpLink() override { ::close(fd_); }
  bool send(const uint8_t* f, size_t n) override {
    if (::send(fd_, f, n, 0) == ssize_t(n)) return true;
    // a refused datagram (nothing listening yet) is a lost frame, not a broken link
    if (errno == ECONNREFUSED || errno == EAGAIN) return true;
    error = sys("udp send");
    return false;
  }
  int fd() const override { return fd_; }
  long receive(uint8_t* out, size_t cap, int timeout_ms) override {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r <= 0) return r < 0 && errno != EINTR ? -1 : 0;
    const ssize_t n = ::recv(fd_, out, cap, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) return errno == ECONNREFUSED || errno == EAGAIN || errno == EINTR ? 0 : -1;
    return size_t(n) > cap ? 0 : n;  // longer than any frame: dropped
  }

 private:
  int fd_;
};

class SerialLink : public Transport {
 public:
  explicit SerialLink(int fd) : fd_(fd) {}
  ~SerialLink() override { ::close(fd_); }
  bool send(const uint8_t* f, size_t n) override {
    uint8_t e[w::kMaxEncoded + 2];
    e[0] = 0;
    const size_t m = w::cobs_encode(f, n, e + 1);
    e[m + 1] = 0;
    if (write_all(fd_, e, m + 2)) return true;
    error = sys("serial write");
    return false;
  }
  int fd() const override { return fd_; }
  long receive(uint8_t* out, size_t cap, int timeout_ms) override {
    // bytes already read first, then wait for more
    for (int round = 0; round < 2; ++round) {
      while (at_ < n_) {
        if (dec_.push(buf_[at_++])) {
          if (dec_.size() > cap) continue;
          std::memcpy(out, dec_.frame(), dec_.size());
          return long(dec_.size());
        }
      }
      if (round == 1) break;
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, timeout_ms);
      if (r < 0) return errno == EINTR ? 0 : -1;
      if (r == 0) return 0;
      if (p.revents & (POLLHUP | POLLERR) && !(p.revents & POLLIN)) {
        error = "serial line hung up";
        return -1;
      }
      const ssize_t k = ::read(fd_, buf_, sizeof buf_);
      if (k < 0) return errno == EAGAIN || errno == EINTR ? 0 : -1;
      n_ = size_t(k), at_ = 0;
    }
    return 0;
  }

 private:
  int fd_;
  uint8_t buf_[4096];
  size_t n_ = 0, at_ = 0;
  w::StreamDecoder dec_;
};

}  // namespace

// --- keys ----------------------------------------------------------------------------------------

std::string hex(const uint8_t* p, size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) s += d[p[i] >> 4], s += d[p[i] & 15];
  return s;
}

tripod::Outcome<bool> write_key(const std::string& path) {
  if (sodium_init() < 0) return fail("libsodium cannot start");
  Key k;
  randombytes_buf(k.data(), k.size());
  const std::string text = hex(k.data(), k.size()) + "\n";
  sodium_memzero(k.data(), k.size());
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) return fail(errno == EEXIST ? path + ": exists (a key is never overwritten)" : sys(path));
  const bool ok = fchmod(fd, 0600) == 0 && write_all(fd, reinterpret_cast<const uint8_t*>(text.data()), text.size()) && fsync(fd) == 0;
  const bool closed = ::close(fd) == 0;
  if (!ok || !closed) {
    ::unlink(path.c_str());
    return fail(sys(path + ": cannot write"));
  }
  return true;
}

tripod::Outcome<Key> read_key(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return fail(sys("key file " + path));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return fail("key file " + path + ": not a regular file");
  }
  if (st.st_mode & 077) {
    ::close(fd);
    char m[8];
    std::snprintf(m, sizeof m, "%04o", unsigned(st.st_mode & 07777));
    return fail("key file " + path + " may be read or written by others (mode " + m + "): chmod 600 " + path);
  }
  char buf[80];
  const ssize_t n = ::read(fd, buf, sizeof buf);
  ::close(fd);
  size_t len = n > 0 ? size_t(n) : 0;
  while (len > 0 && (buf[len - 1] == '\n' || buf[len - 1] == '\r')) --len;
  Key k{};
  auto val = [](char c) { return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1; };
  bool ok = len == 64;
  for (size_t i = 0; ok && i < 32; ++i) {
    const int hi = val(buf[2 * i]), lo = val(buf[2 * i + 1]);
    ok = hi >= 0 && lo >= 0;
    k[i] = uint8_t(hi * 16 + lo);
  }
  sodium_memzero(buf, sizeof buf);
  if (!ok) return fail("key file " + path + ": expected 64 hexadecimal digits (tripod keygen writes one)");
  return k;
}

// --- the robot's hash ----------------------------------------------------------------------------

std::string canonical_text(const tripod::RobotSpec& s) {
  std::string t;
  char b[96];
  auto num = [&](const char* k, double v) {
    std::snprintf(b, sizeof b, "%s=%.17g\n", k, v);
    t += b;
  };
  t += "tripod-robot=3\n";
  num("OB", s.OB), num("OA", s.OA), num("OK", s.OK), num("DK", s.DK);
  const char* ln[4] = {"l1", "l2", "l3", "l4"};
  for (int i = 0; i < 4; ++i) {
    char k[16];
    std::snprintf(k, sizeof k, "%s.min", ln[i]), num(k, s.length[i].min);
    std::snprintf(k, sizeof k, "%s.max", ln[i]), num(k, s.length[i].max);
  }
  num("force_max", s.force_max), num("speed_unloaded", s.speed_unloaded), num("speed_full_load", s.speed_full_load);
  num("m", s.m), num("m_A", s.m_A), num("m_G", s.m_G), num("gravity", s.gravity);
  t += std::string("hinge_limits=") + (s.hinge_limits ? "1" : "0") + "\n";
  const char* hn[5] = {"A", "B", "C", "D", "A4"};
  for (int h = 0; h < 5; ++h) {
    const auto& hl = s.hinge[h];
    std::snprintf(b, sizeof b, "hinge.%s.enabled=%d\n", hn[h], hl.enabled ? 1 : 0);
    t += b;
    for (int a = 0; a < 3; ++a) {
      char k[32];
      std::snprintf(k, sizeof k, "hinge.%s.axis%d", hn[h], a);
      num(k, hl.axis[a]);
    }
    char k[32];
    std::snprintf(k, sizeof k, "hinge.%s.half_angle", hn[h]);
    num(k, hl.half_angle);
  }
  num("singularity_threshold", s.singularity_threshold);
  // the sensors and the DCU's settings (version 2): a DCU configured from this text drives by them
  for (int i = 0; i < 4; ++i) {
    char k[32];
    std::snprintf(k, sizeof k, "sensor.%s.offset", ln[i]), num(k, s.sensor[i].offset);
    std::snprintf(k, sizeof k, "sensor.%s.gain", ln[i]), num(k, s.sensor[i].gain);
  }
  const tripod::DcuSettings& d = s.dcu;
  num("sensor.valid_min", d.adc_valid_min), num("sensor.valid_max", d.adc_valid_max);
  num("dcu.rate_hz", d.rate_hz), num("dcu.soft_margin", d.soft_margin), num("dcu.kp", d.kp);
  t += std::string("dcu.contour=") + (d.contour ? "1" : "0") + "\n";
  num("dcu.contour_start", d.contour_start), num("dcu.contour_stop", d.contour_stop);
  num("dcu.done_tolerance", d.done_tolerance), num("dcu.start_tolerance", d.start_tolerance);
  num("dcu.ramp_time", d.ramp_time), num("dcu.starve_time", d.starve_time), num("dcu.telemetry_period", d.telemetry_period);
  num("dcu.watchdog", d.watchdog), num("dcu.jump_max", d.jump_max);
  num("dcu.stall.duty", d.stall_duty), num("dcu.stall.fraction", d.stall_fraction), num("dcu.stall.time", d.stall_time);
  num("dcu.hold_time", d.hold_time), num("dcu.settle_time", d.settle_time), num("dcu.lease_ramp_time", d.lease_ramp_time);
  num("dcu.lease_max", d.lease_max), num("dcu.knot_period_max", d.knot_period_max);
  num("dcu.turntable.min", d.turntable.min), num("dcu.turntable.max", d.turntable.max);
  num("dcu.turntable.velocity", d.turntable_velocity), num("dcu.turntable.acceleration", d.turntable_acceleration);
  t += std::string("dcu.epos.enabled=") + (d.epos ? "1" : "0") + "\n";
  num("dcu.epos.encoder_counts_per_rev", d.encoder_counts_per_rev), num("dcu.epos.gear", d.gear);
  num("dcu.epos.timeout", d.epos_timeout), num("dcu.epos.poll", d.epos_poll);
  t += std::string("dcu.homing.required=") + (d.home_required ? "1" : "0") + "\n";
  num("dcu.homing.method", d.home_method), num("dcu.homing.switch_speed", d.home_switch_speed);
  num("dcu.homing.zero_speed", d.home_zero_speed), num("dcu.homing.offset", d.home_offset);
  num("dcu.homing.timeout", d.home_timeout);
  return t;
}

std::array<uint8_t, 32> robot_hash(const tripod::RobotSpec& s) {
  const std::string t = canonical_text(s);
  std::array<uint8_t, 32> h{};
  crypto_hash_sha256(h.data(), reinterpret_cast<const uint8_t*>(t.data()), t.size());
  return h;
}

// --- the host's transports -----------------------------------------------------------------------

tripod::Outcome<std::unique_ptr<Transport>> open_link(const std::string& url) {
  if (url.rfind("udp://", 0) == 0) {
    std::string h;
    uint16_t port = 0;
    sockaddr_in a{};
    if (!split_host_port(url.substr(6), h, port)) return fail("--dcu: expected udp://HOST:PORT, got '" + url + "'");
    if (!resolve(h, port, a)) return fail("--dcu: cannot resolve '" + h + "'");
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return fail(sys("socket"));
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      return fail(sys("--dcu: connect " + url));
    }
    return std::unique_ptr<Transport>(new UdpLink(fd));
  }
  if (url.rfind("serial://", 0) == 0) {
    std::string path = url.substr(9);
    speed_t baud = B921600;
    const auto q = path.find('?');
    if (q != std::string::npos) {
      const std::string opt = path.substr(q + 1);
      path = path.substr(0, q);
      const struct { const char* s; speed_t b; } bauds[] = {{"baud=115200", B115200}, {"baud=230400", B230400}, {"baud=460800", B460800},
                                                          {"baud=921600", B921600}, {"baud=1000000", B1000000}, {"baud=2000000", B2000000}};
      bool found = false;
      for (const auto& b : bauds)
        if (opt == b.s) baud = b.b, found = true;
      if (!found) return fail("--dcu: serial options: baud=115200|230400|460800|921600|1000000|2000000, got '" + opt + "'");
    }
    if (path.empty() || path[0] != '/') return fail("--dcu: expected serial:///dev/ttyX, got '" + url + "'");
    const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return fail(sys("--dcu: " + path));
    if (!isatty(fd) || !set_raw(fd, baud)) {
      ::close(fd);
      return fail("--dcu: " + path + " is not a serial line");
    }
    return std::unique_ptr<Transport>(new SerialLink(fd));
  }
  return fail("--dcu: expected udp://HOST:PORT or serial:///dev/ttyX, got '" + url + "'");
}

// --- the DCU's ends, for dcu-sim -----------------------------------------------------------------

tripod::Outcome<std::unique_ptr<UdpListener>> UdpListener::bind(const std::string& url) {
  std::string h;
  uint16_t port = 0;
  sockaddr_in a{};
  if (url.rfind("udp://", 0) != 0 || !split_host_port(url.substr(6), h, port, true))
    return fail("--listen: expected udp://HOST:PORT (PORT 0: one the system chooses), got '" + url + "'");
  if (!resolve(h, port, a)) return fail("--listen: cannot resolve '" + h + "'");
  std::unique_ptr<UdpListener> l(new UdpListener);
  l->fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (l->fd_ < 0) return fail(sys("socket"));
  if (::bind(l->fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return fail(sys("--listen: bind " + url));
  const int on = 1;
  setsockopt(l->fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  socklen_t len = sizeof a;
  getsockname(l->fd_, reinterpret_cast<sockaddr*>(&a), &len);
  l->port_ = ntohs(a.sin_port);
  return l;
}

UdpListener::~UdpListener() {
  if (fd_ >= 0) ::close(fd_);
}

long UdpListener::receive(uint8_t* out, size_t cap, uint32_t* peer, double* arrived) {
  sockaddr_in from{};
  iovec iov{out, cap};
  alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(timespec))];
  msghdr m{};
  m.msg_name = &from;
  m.msg_namelen = sizeof from;
  m.msg_iov = &iov;
  m.msg_iovlen = 1;
  m.msg_control = ctrl;
  m.msg_controllen = sizeof ctrl;
  const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT | MSG_TRUNC);  // (the datagram's own size, even when longer than cap)
  if (n < 0) return -1;
  if (arrived) {
    *arrived = -1;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c))
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        *arrived = double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
      }
  }
  // the sender's entry: found, or the oldest one replaced
  uint32_t k = 0;
  for (; k < std::min<uint32_t>(used_, kBook); ++k)
    if (book_[k].sin_addr.s_addr == from.sin_addr.s_addr && book_[k].sin_port == from.sin_port) break;
  if (k == std::min<uint32_t>(used_, kBook)) k = used_++ % kBook, book_[k] = from;
  *peer = k + 1;
  return n;
}

bool UdpListener::send(const uint8_t* f, size_t n, uint32_t peer) {
  if (peer == 0 || peer > uint32_t(kBook) || peer > used_) return false;
  const sockaddr_in& to = book_[peer - 1];
  return ::sendto(fd_, f, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) == ssize_t(n);
}

tripod::Outcome<std::unique_ptr<Pty>> Pty::open(const std::string& link_path) {
  std::unique_ptr<Pty> p(new Pty);
  p->master_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p->master_ < 0 || grantpt(p->master_) != 0 || unlockpt(p->master_) != 0) return fail(sys("--pty: posix_openpt"));
  const char* name = ptsname(p->master_);
  if (!name) return fail(sys("--pty: ptsname"));
  p->slave_ = name;
  // the unit's end raw too, and held open so that the line stays up between host sessions
  p->slave_fd_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p->slave_fd_ < 0 || !set_raw(p->slave_fd_, B921600)) return fail(sys("--pty: " + p->slave_));
  const int fl = fcntl(p->master_, F_GETFL);
  fcntl(p->master_, F_SETFL, fl | O_NONBLOCK);
  struct stat st {};
  if (lstat(link_path.c_str(), &st) == 0) {
    if (!S_ISLNK(st.st_mode)) return fail("--pty: " + link_path + " exists and is not a link");
    ::unlink(link_path.c_str());
  }
  if (::symlink(name, link_path.c_str()) != 0) return fail(sys("--pty: link " + link_path));
  p->link_ = link_path;
  return p;
}

Pty::~Pty() {
  if (!link_.empty()) ::unlink(link_.c_str());
  if (slave_fd_ >= 0) ::close(slave_fd_);
  if (master_ >= 0) ::close(master_);
}

long Pty::read(uint8_t* out, size_t cap) {
  const ssize_t n = ::read(master_, out, cap);
  return n < 0 ? 0 : n;
}

bool Pty::write(const uint8_t* p, size_t n) {
  // a serial line has no flow control: with no reader, or one that has fallen behind, what does not fit
  // in the terminal's buffer is lost (the link's retransmissions recover it), and the DCU never waits
  while (n > 0) {
    const ssize_t k = ::write(master_, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0 && errno == EAGAIN) {
      dropped_ += n;
      return true;
    }
    if (k <= 0) return false;
    p += k, n -= size_t(k);
  }
  return true;
}

// --- pcap ----------------------------------------------------------------------------------------

tripod::Outcome<std::unique_ptr<Pcap>> Pcap::create(const std::string& path) {
  std::unique_ptr<Pcap> p(new Pcap);
  p->f_ = std::fopen(path.c_str(), "wb");
  if (!p->f_) return fail(sys("--pcap: " + path));
  p->path_ = path;
  uint8_t g[24];
  w::put32(g, 0xa1b2c3d4u);  // microsecond timestamps, little-endian fields
  w::put16(g + 4, 2), w::put16(g + 6, 4);
  w::put32(g + 8, 0), w::put32(g + 12, 0), w::put32(g + 16, 65535), w::put32(g + 20, 101);  // LINKTYPE_RAW
  p->ok_ = std::fwrite(g, 1, 24, p->f_) == 24;
  return p;
}

Pcap::~Pcap() { close(); }

void Pcap::write(bool from_host, const uint8_t* f, size_t n, double wall_s) {
  if (!f_) return;
  std::vector<uint8_t> pkt(28 + n, 0);
  uint8_t* ip = pkt.data();
  ip[0] = 0x45;
  ip[2] = uint8_t((28 + n) >> 8), ip[3] = uint8_t(28 + n);  // network byte order
  ip[8] = 64, ip[9] = 17;  // TTL, UDP
  const uint8_t lo[4] = {127, 0, 0, 1};
  std::memcpy(ip + 12, lo, 4), std::memcpy(ip + 16, lo, 4);
  uint32_t sum = 0;
  for (int i = 0; i < 20; i += 2) sum += uint32_t(ip[i] << 8 | ip[i + 1]);
  while (sum >> 16) sum = (sum & 0xFFFF) + (sum >> 16);
  ip[10] = uint8_t(~sum >> 8), ip[11] = uint8_t(~sum);
  uint8_t* udp = ip + 20;
  const uint16_t sp = from_host ? 40000 : 5555, dp = from_host ? 5555 : 40000;
  udp[0] = uint8_t(sp >> 8), udp[1] = uint8_t(sp), udp[2] = uint8_t(dp >> 8), udp[3] = uint8_t(dp);
  udp[4] = uint8_t((8 + n) >> 8), udp[5] = uint8_t(8 + n);  // checksum 0: none (IPv4)
  std::memcpy(udp + 8, f, n);
  uint8_t rec[16];
  w::put32(rec, uint32_t(wall_s)), w::put32(rec + 4, uint32_t((wall_s - double(uint32_t(wall_s))) * 1e6));
  w::put32(rec + 8, uint32_t(pkt.size())), w::put32(rec + 12, uint32_t(pkt.size()));
  ok_ = ok_ && std::fwrite(rec, 1, 16, f_) == 16 && std::fwrite(pkt.data(), 1, pkt.size(), f_) == pkt.size();
}

bool Pcap::close() {
  if (!f_) return ok_;
  ok_ = std::fflush(f_) == 0 && ok_;
  ok_ = std::fclose(f_) == 0 && ok_;
  f_ = nullptr;
  return ok_;
}

}  // namespace host
