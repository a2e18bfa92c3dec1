#pragma once
// The PC's side of the link's edges: transports (UDP datagrams, serial lines and pseudo-terminals with
// COBS framing), key files, pcap captures, and the robot's hash for the handshake. POSIX; errors as
// values (tripod::Outcome), one line each.

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <netinet/in.h>

#include "dcu/wire.hpp"
#include "tripod/robot.hpp"

namespace host {

using Key = std::array<uint8_t, dcu::wire::kKeySize>;

//! Writes a new random key (64 hex digits and a newline) to a file created with mode 0600; refuses to
//! overwrite one.
tripod::Outcome<bool> write_key(const std::string& path);
//! Reads a key file; refuses a file that is not regular, that its group or others may read or write
//! (as ssh does), or that is not 64 hex digits.
tripod::Outcome<Key> read_key(const std::string& path);

//! The robot's canonical text (one key=value line per parameter, numbers as %.17g, a fixed order) and
//! its SHA-256, which the DCU reports in WELCOME.
std::string canonical_text(const tripod::RobotSpec& s);
std::array<uint8_t, 32> robot_hash(const tripod::RobotSpec& s);
std::string hex(const uint8_t* p, size_t n);

//! The host's end of a link: one frame at a time, whatever the medium.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual bool send(const uint8_t* f, size_t n) = 0;
  //! One frame within timeout_ms: its size; 0 when none came; -1 when the link broke.
  virtual long receive(uint8_t* out, size_t cap, int timeout_ms) = 0;
  //! The descriptor to wait on for the next frame (-1: none), for a host with a loop of its own.
  virtual int fd() const { return -1; }
  std::string error;
};

//! udp://HOST:PORT (a connected UDP socket) or serial://PATH[?baud=N] (a serial line or a
//! pseudo-terminal, raw, COBS frames; 921600 baud by default).
tripod::Outcome<std::unique_ptr<Transport>> open_link(const std::string& url);

//! The DCU's end for dcu-sim: a UDP socket bound to HOST:PORT, with a small book of the addresses frames
//! came from (the unit names, for each frame it sends, the peer of the session it belongs to).
class UdpListener {
 public:
  static tripod::Outcome<std::unique_ptr<UdpListener>> bind(const std::string& url);
  ~UdpListener();
  int fd() const { return fd_; }
  uint16_t port() const { return port_; }
  //! One datagram if one is waiting: its own size (0 for an empty one; more than cap for one longer than
  //! the buffer, of which out holds the first cap bytes), -1 if none; and its sender's entry in the book
  //! (from 1).
  //! arrived: when the kernel took it [s since the epoch] (the simulated unit handles it at that tick,
  //! whenever the simulator itself gets to run).
  long receive(uint8_t* out, size_t cap, uint32_t* peer, double* arrived = nullptr);
  //! To the sender a book entry names (nothing for 0: no one has spoken).
  bool send(const uint8_t* f, size_t n, uint32_t peer);

 private:
  int fd_ = -1;
  uint16_t port_ = 0;
  static constexpr int kBook = 8;
  sockaddr_in book_[kBook]{};
  uint32_t used_ = 0;
};

class Pty {
 public:
  static tripod::Outcome<std::unique_ptr<Pty>> open(const std::string& link_path);
  ~Pty();
  int fd() const { return master_; }
  long read(uint8_t* out, size_t cap);
  //! Writes what the terminal's buffer takes; the rest is dropped, as on a serial line nobody reads.
  //! False when the terminal failed.
  bool write(const uint8_t* p, size_t n);
  uint64_t dropped() const { return dropped_; }
  const std::string& slave() const { return slave_; }

 private:
  int master_ = -1, slave_fd_ = -1;
  uint64_t dropped_ = 0;
  std::string slave_, link_;
};

//! A capture of a session as IPv4/UDP packets between 127.0.0.1:40000 (host) and 127.0.0.1:5555 (DCU),
//! whatever the medium, for Wireshark and tools/wireshark/tripod.lua.
class Pcap {
 public:
  static tripod::Outcome<std::unique_ptr<Pcap>> create(const std::string& path);
  ~Pcap();
  void write(bool from_host, const uint8_t* f, size_t n, double wall_s);
  bool close();  //!< false when the file could not be written whole

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
  bool ok_ = true;
};

}  // namespace host
