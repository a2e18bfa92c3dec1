#pragma once
// The host's side of the protocol (docs/protocol.md), without I/O: frames and the time go in, frames
// come out. A Session does the handshake, sends commands one at a time and retransmits them, streams a
// program's knots with go-back-N, keeps the telemetry log and asks again for what it missed, sends
// heartbeats, and tells when the link is lost. `tripod run` drives it over a socket or a serial line;
// the tests over an in-memory link in simulated time.

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <sodium.h>

#include "dcu/core.hpp"
#include "dcu/wire.hpp"
#include "host/program.hpp"
#include "tripod/result.hpp"

namespace host {

//! The frames' tag by libsodium: HMAC-SHA-256 truncated to 16 bytes, compared in constant time.
class SodiumMac {
 public:
  explicit SodiumMac(const uint8_t key[dcu::wire::kKeySize]);
  void tag16(const uint8_t* msg, size_t n, uint8_t out[dcu::wire::kTag]) const;
  bool verify16(const uint8_t* msg, size_t n, const uint8_t tag[dcu::wire::kTag]) const;
  //! The session id of docs/protocol.md section 2.
  uint64_t session_id(const uint8_t host_nonce[dcu::wire::kNonce], const uint8_t dcu_nonce[dcu::wire::kNonce]) const;

 private:
  crypto_auth_hmacsha256_state keyed_{};
};

struct SessionOptions {
  // in DCU time [s] (the WELCOME's speed scales them to the wall clock)
  double heartbeat = 0.01;          //!< a frame at least this often (10 in the watchdog's 100 ms)
  double retransmit = 0.04;         //!< a command or knots unanswered this long are sent again
  int max_retries = 25;             //!< ... at most this many times, then the link is lost
  double link_lost = 0.3;           //!< nothing accepted from the DCU this long: lost
  double resend_every = 0.02;       //!< RESEND for missing telemetry at most this often
  // in wall-clock time [s], before the WELCOME tells the DCU's speed
  double hello_retry = 0.2;
  double connect_timeout = 2.0;
  //! Only look (tripod dcu status): STATE queries in a session the DCU keeps pending, which neither takes
  //! it over from another host nor keeps its watchdog quiet. No heartbeats.
  bool observe = false;
  //! The robot the host plans for: a WELCOME with another robot's hash is refused before the session is
  //! taken up (the DCU is never taken over from whoever drives it).
  std::optional<std::array<uint8_t, 32>> robot_hash;
};

struct Reply {
  uint8_t type = 0;                 //!< kAck or kState
  dcu::wire::AckMsg ack;            //!< for kAck
  dcu::wire::StateMsg state;        //!< for kState
  dcu::Result result() const { return type == dcu::wire::kState ? dcu::Result::ok : dcu::Result(ack.result); }
};

struct HostCounters {
  uint32_t accepted = 0, crc = 0, mac = 0, replay = 0, malformed = 0;
  uint32_t sent = 0, retransmitted = 0, knots_resent = 0, knots_rewound = 0, resend_requests = 0;
  uint32_t busy = 0;  //!< commands and KNOTS frames the DCU answered `busy` (its queue full): sent again
};

class Session {
 public:
  enum class State { idle, connecting, ready, lost, failed };

  Session(const uint8_t key[dcu::wire::kKeySize], SessionOptions o = {});

  //! Starts the handshake: HELLO at time now [s] (monotonic); the DCU's CHALLENGE is answered with
  //! another, and its WELCOME opens the session (docs/protocol.md section 2).
  void connect(double now);
  //! A frame from the DCU, received at now.
  void on_frame(const uint8_t* f, size_t n, double now);
  //! Timers: HELLO again, retransmissions, heartbeats, RESEND, liveness.
  void poll(double now);
  //! The next frame to send (its size, 0 when none); out: room for wire::kMaxFrame.
  size_t next_frame(uint8_t* out);

  State state() const { return state_; }
  //! Why the link failed or was lost (code link or refused), empty while it has not.
  const std::optional<tripod::Error>& failure() const { return failure_; }
  const dcu::wire::Welcome& welcome() const { return welcome_; }
  uint64_t session() const { return session_; }

  //! Queues a command (sent when those before it are answered); its id.
  uint32_t command(dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0);
  //! A CONFIG with this record (dcu/config_record.hpp), sent and retried as a command; its ACK's op is
  //! configure.
  uint32_t configure(const uint8_t record[dcu::wire::kConfigRecord]);
  //! The answer to command id, once it has come.
  const Reply* reply(uint32_t id) const;
  //! The latest STATE the DCU sent (any command's).
  const std::optional<dcu::wire::StateMsg>& last_state() const { return last_state_; }

  //! Streams a program's knots (program id, knots from 0, the last ending the move).
  void stream(uint32_t program, const Program& p);
  //! An open stream (a jog): knots come with append() as the program runs, and none ends a move until
  //! close_stream(), after which the last one does.
  void stream_open(uint32_t program, uint16_t knot_ticks);
  void append(const std::array<double, 4>& knot);
  void close_stream();
  //! The knot the DCU's clock is in, as its answers and telemetry tell.
  uint32_t knots_tail() const { return tail_; }
  //! The knots the DCU has taken so far (its `next`), and whether it refused some (with the result).
  uint32_t knots_taken() const { return acked_; }
  size_t knots_total() const { return knots_.size(); }
  std::optional<dcu::Result> knots_refused() const { return knots_refused_; }
  //! A re-target: the knots from `first` on replaced by `knots` (the last ending the move), sent as a
  //! splice (docs/protocol.md, KNOTS), nothing else streamed until the DCU has answered it. Refused (and
  //! nothing changed) without a streamed program, past the knots the DCU has confirmed taking, or while a
  //! splice is pending.
  tripod::Outcome<void> splice(uint32_t first, const std::vector<std::array<double, 4>>& knots);
  //! The last splice: pending (no answer yet), taken, or refused (with the DCU's result: late when its
  //! clock had reached it; the knots as they were before it are streamed on).
  enum class Splice { none, pending, taken, refused };
  Splice splice_state() const { return splice_state_; }
  std::optional<dcu::Result> splice_refusal() const { return splice_refusal_; }

  //! Telemetry received, by sample number (first copies and recovered ones).
  const std::map<uint32_t, dcu::wire::TelemetryMsg>& telemetry() const { return telemetry_; }
  //! Sample numbers recovered by RESEND, and those the DCU no longer held (lost for good).
  const std::set<uint32_t>& recovered() const { return recovered_; }
  const std::set<uint32_t>& gone() const { return gone_; }
  //! Ask again for every sample from `from` to `to` (inclusive) not yet received.
  void want(uint32_t from, uint32_t to) { want_from_ = from, want_to_ = std::max(want_to_, to); }
  //! Samples in [want_from, want_to] neither received nor gone.
  std::vector<uint32_t> missing() const;
  const std::optional<dcu::wire::TelemetryMsg>& latest() const { return latest_; }
  //! Forgets the samples numbered below `before` (received, recovered, gone) and asks for none of them
  //! again: a long-lived host (tripod station) keeps what its current move and its log still need.
  void forget(uint32_t before);
  //! Called with each sample as it is first stored (resent: it came by RESEND), for a log.
  std::function<void(const dcu::wire::TelemetryMsg&, bool resent)> on_sample;

  //! The DCU's clock against the wall clock, measured: its seconds (ticks over rate_hz) per wall-clock
  //! second, between the first and the latest fresh TELEMETRY (a resent sample's tick is older than its
  //! arrival). 1 for a board whose clock is right; the WELCOME's speed for dcu-sim and pil, or
  //! less where an emulator is short of processor. Empty until a second's worth of wall time lies between.
  std::optional<double> pace() const;
  //! Whether that pace is known and under 0.9 of the speed the WELCOME announced: such a DCU's silences
  //! are longer than the host's clock makes them (an emulator short of processor, a board's clock wrong)
  bool pace_short() const { const auto p = pace(); return p && *p < 0.9 * speed_; }

  const HostCounters& counters() const { return n_; }
  //! Every frame sent and received, in order (for --pcap): true for the host's own.
  struct Logged {
    bool from_host;
    std::vector<uint8_t> bytes;
  };
  std::vector<Logged>* log = nullptr;

 private:
  void send(uint8_t type, const uint8_t* payload, size_t n);
  void send_hello(double now);
  void send_command();
  void send_knots(double now);
  double dcu_time(double wall) const { return wall * speed_; }
  void lose(tripod::Error::Code code, const std::string& why);
  void clocked(uint64_t tick, double now);
  // on_frame's frames by type, once wire::open has checked the frame (p: its payload). The handshake's
  // take the frame's counting on themselves; the others only decode and act, answering whether the
  // payload decoded, and on_frame checks the session and window before and counts after.
  void on_challenge(const dcu::wire::Header& h, const uint8_t* p, double now);
  void on_welcome(const dcu::wire::Header& h, const uint8_t* p, double now);
  bool on_reply(const dcu::wire::Header& h, const uint8_t* p);  // an ACK or a STATE
  void answered(uint32_t id, const Reply& r);
  bool on_knots_ack(const dcu::wire::Header& h, const uint8_t* p, double now);
  void on_splice_answer(const dcu::wire::KnotsAck& a, double now);  // a KNOTS_ACK while a splice is pending
  bool on_telemetry(const dcu::wire::Header& h, const uint8_t* p, double now);
  bool on_gone(const dcu::wire::Header& h, const uint8_t* p);

  SodiumMac mac_;
  SessionOptions o_;
  State state_ = State::idle;
  std::optional<tripod::Error> failure_;
  uint8_t nonce_[dcu::wire::kNonce]{};
  uint64_t challenge_ = 0, challenge_sent_ = 0;  // the DCU's latest CHALLENGE; the one the last HELLO carried
  double hello_at_ = 0, connect_at_ = 0;
  uint64_t session_ = 0;
  uint32_t tx_seq_ = 0;
  dcu::wire::ReplayWindow win_;
  dcu::wire::Welcome welcome_{};
  double speed_ = 1;
  double last_rx_ = 0, last_tx_ = 0;
  std::deque<std::vector<uint8_t>> out_;
  // commands
  struct Pending {
    uint32_t id;
    dcu::wire::CommandMsg m;
    std::vector<uint8_t> config;  // a CONFIG's record (m.op configure), else empty
  };
  std::deque<Pending> queue_;
  uint32_t next_id_ = 0;
  double cmd_sent_at_ = -1;
  int cmd_tries_ = 0;
  std::map<uint32_t, Reply> replies_;
  std::optional<dcu::wire::StateMsg> last_state_;
  // knots
  uint32_t program_ = 0;
  uint16_t knot_ticks_ = 0;
  std::vector<std::array<float, 4>> knots_;
  uint32_t sent_ = 0, acked_ = 0, tail_ = 0;
  bool open_ = false;  // an open stream: no knot ends the move yet
  double progress_at_ = 0;
  uint32_t rewound_to_ = UINT32_MAX;  // the knot the last full or gap answer sent the stream back to
  double rewound_at_ = -1;
  std::optional<dcu::Result> knots_refused_;
  // a splice: its first knot, its epoch, and the knots it replaced (streamed again if it is refused)
  uint8_t epoch_ = 0, splice_epoch_ = 0;
  Splice splice_state_ = Splice::none;
  std::optional<dcu::Result> splice_refusal_;
  uint32_t splice_first_ = 0;
  std::vector<std::array<float, 4>> replaced_;
  bool replaced_open_ = false;
  // telemetry
  std::map<uint32_t, dcu::wire::TelemetryMsg> telemetry_;
  std::set<uint32_t> recovered_, gone_;
  std::optional<dcu::wire::TelemetryMsg> latest_;
  uint32_t want_from_ = 0, want_to_ = 0;
  double resend_at_ = -1;
  // the DCU's pace: its first and latest ticks as made, and when they came
  struct Clocked {
    uint64_t tick;
    double at;
  };
  std::optional<Clocked> clock_first_, clock_last_;
  HostCounters n_;
};

}  // namespace host
