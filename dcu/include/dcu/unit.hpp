#pragma once
// The drive control unit as the host sees it: the protocol's DCU side (docs/protocol.md) around the
// control core. Freestanding: no heap (every buffer is a member; the firmware and dcu-sim keep the unit
// in static storage), no exceptions, no I/O, no virtual calls.
//
// Calling contexts (the firmware's, which dcu-sim keeps in one thread):
// - tick() runs in the control interrupt, at the core's rate;
// - receive(), receive_stream(), poll(), next_frame() and next_stream() run in the main loop;
// - between them, three single-producer single-consumer queues (dcu/spsc.hpp): requests (commands and
//   knots: main loop -> interrupt), responses (interrupt -> main loop) and telemetry samples (interrupt ->
//   main loop), and one atomic counter of accepted frames (the link watchdog's input). The core is
//   touched only by the interrupt; the sessions, the telemetry history and the transmit queue only by
//   the main loop.
//
// Every frame from outside is hostile until its CRC, its tag and its sequence number check; only then is
// its message parsed, and every value is checked again by the core before it is used.

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "dcu/config_record.hpp"
#include "dcu/core.hpp"
#include "dcu/epos.hpp"
#include "dcu/sha256.hpp"
#include "dcu/spsc.hpp"
#include "dcu/wire.hpp"

namespace dcu {

//! The frames' tag: HMAC-SHA-256 under the 32-byte key, truncated to 16 bytes, compared in constant time.
class FrameMac {
 public:
  void set_key(const uint8_t key[wire::kKeySize]) { h_.set_key(key, wire::kKeySize); }
  void tag16(const uint8_t* msg, size_t n, uint8_t out[wire::kTag]) const;
  bool verify16(const uint8_t* msg, size_t n, const uint8_t tag[wire::kTag]) const;
  const HmacSha256& hmac() const { return h_; }
  void wipe() { h_.wipe(); }

 private:
  HmacSha256 h_;
};

//! S = HMAC(key, "tripod session" || Nh || Nd), its first 8 bytes as a little-endian u64.
uint64_t session_id(const HmacSha256& key, const uint8_t host_nonce[wire::kNonce], const uint8_t dcu_nonce[wire::kNonce]);

//! What the unit reports of itself in WELCOME.
struct Identity {
  char firmware[16] = "tripod-dcu 0.2";
  uint8_t robot_hash[32]{};
  float speed = 1;  //!< DCU time per wall-clock time: 1 on hardware, N in dcu-sim --speed N
};

struct LinkCounters {
  uint32_t accepted = 0, crc = 0, mac = 0, replay = 0, malformed = 0;
  uint32_t hellos = 0;      //!< HELLOs answered with a WELCOME
  uint32_t challenges = 0;  //!< HELLOs answered with a CHALLENGE (without the current challenge)
  uint32_t busy = 0;        //!< frames accepted but not taken, their queue full (answered `busy`, or a RESEND dropped)
  uint32_t tx_dropped = 0;  //!< frames not sent for want of room (telemetry can be asked for again)
  uint32_t sealed = 0;      //!< frames made (sealed with their tag) to send
};

template <class S>
class Unit {
 public:
  static constexpr uint32_t kHistory = 96;    //!< telemetry samples kept for RESEND (0.96 s at 10 ms)
  static constexpr uint32_t kTxSlots = 8;
  static constexpr uint32_t kRequests = 8;  //!< COMMANDs and KNOTS frames waiting for the interrupt
  static constexpr uint32_t kKnotFrames = 4;  //!< ... of which KNOTS frames (their knots wait in a pool)
  static constexpr uint32_t kResends = 8;   //!< RESENDs being answered
  static constexpr int kKnotsPerTick = wire::kKnotsPerTick;  //!< knots of a chunk checked and taken a tick
  static constexpr size_t kTxFrame = wire::kOverhead + 168;  //!< the largest DCU frame (WELCOME)

  //! Configures the core, takes the key (32 bytes) and seeds the nonces from `entropy` (the board's
  //! RNG: on the STM32F407 its RNG peripheral). With `turntable`, the unit commands the turntable's EPOS
  //! over its serial line (epos_receive(), epos_transmit()) and the core's turntable angle and fault
  //! come from it; without, they come with tick()'s inputs. False when a configuration is refused.
  bool init(const Config<S>& c, const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n,
            const epos::Config* turntable = nullptr);
  //! The same from a configuration's record (a board's flash): id.robot_hash is the record's. With
  //! `epos_line`, the board has the EPOS's serial line (the record's turntable settings drive it).
  bool init(const record::Contents& rec, const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy,
            size_t n, bool epos_line);
  //! A unit without a configuration (none in flash, or one that does not check): its drives stay off
  //! (status kUnconfigured | kFaultLatched) and it takes only CONFIG and STATE until a host configures
  //! it. Its WELCOME reports the board's `rate_hz`, the core's defaults and zero ranges and robot hash.
  bool init_unconfigured(const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n,
                         float rate_hz, bool epos_line);
  bool configured() const { return configured_; }
  //! The configuration WELCOME reports (the core's once CONFIG's answer is out; defaults when unconfigured).
  const Config<S>& config() const { return c_; }
  //! A configuration CONFIG made current since the last call: its record (record::kRecordSize bytes) in
  //! out, to keep (the firmware: in flash, used from the next start). False when there is none.
  bool take_record(uint8_t out[record::kRecordSize]);

  // --- main loop ---
  //! One frame (a datagram, or one cut from a stream); `peer` names its sender for the transport (a
  //! datagram transport's address book entry; 0 for a stream). True when accepted. Answers go to the
  //! peer of the session they belong to: the current session's last accepted frame's, or the pending
  //! session's (a WELCOME, an observer's STATE), so that an observer never draws the controlling host's
  //! telemetry away.
  bool receive(const uint8_t* frame, size_t n, uint32_t peer = 0);
  //! Bytes of a stream transport; each frame cut from them goes to receive().
  void receive_stream(const uint8_t* bytes, size_t n);
  //! Takes what the interrupt handed over (responses, telemetry) and makes the frames to send.
  void poll();
  //! The next frame to send (its size; 0 when none) and the peer it goes to. out: room for kTxFrame.
  size_t next_frame(uint8_t* out, uint32_t* peer = nullptr);
  //! The same for a stream: COBS-encoded, with a leading and a trailing zero. out: room for kTxFrame + 8.
  size_t next_stream(uint8_t* out);
  const LinkCounters& counters() const { return n_; }
  //! The turntable's EPOS line (main loop): bytes from it; up to cap bytes to send to it.
  void epos_receive(const uint8_t* bytes, size_t n) { if (epos_on_) epos_.receive(bytes, n); }
  size_t epos_transmit(uint8_t* out, size_t cap) { return epos_on_ ? epos_.transmit(out, cap) : 0; }
  bool has_epos() const { return epos_on_; }
  const epos::Client& epos() const { return epos_; }
  bool session_current() const { return current_ != 0; }
  //! Nothing for the main loop to do until more bytes come or the interrupt hands something over: no
  //! answer, sample or frame waiting, no RESEND under way, no hold to hand over.
  bool main_idle() const {
    return resp_.empty() && samples_.empty() && tx_n_ == 0 && (resend_n_ == 0 || !current_) && !hold_;
  }
  //! The type of the last frame accepted (0 before any).
  uint8_t last_accepted_type() const { return last_type_; }
  //! The type of the last frame made to send (0 before any).
  uint8_t last_sealed_type() const { return last_sealed_; }
  //! The accepted frames' count, which the interrupt's watchdog reads.
  uint32_t accepted() const { return accepted_.load(std::memory_order_relaxed); }

  // --- control interrupt ---
  //! One control period: takes one request (of a chunk of knots, kKnotsPerTick knots), runs the core's
  //! step (in.host_counter is the accepted frames' count; with an EPOS, in.turntable_angle and
  //! in.turntable_fault are the EPOS client's), hands the responses, any telemetry sample and the
  //! turntable's command over.
  void tick(Inputs<S> in, Outputs<S>& out);
  Outputs<S> tick(const Inputs<S>& in) {
    Outputs<S> out{};
    tick(in, out);
    return out;
  }
  //! The core, for the interrupt's context (and single-threaded tests).
  const Core<S>& core() const { return core_; }

 private:
  struct Request {
    enum Kind : uint8_t { command, knot_chunk, hold, configure } kind = command;  // configure: the slot's
    bool stale = false;  // answer with `stale`, apply nothing
    uint64_t session = 0;  // the session to answer in
    uint32_t id = 0;
    Command<S> cmd;
    uint32_t program = 0, first = 0;
    uint16_t count = 0;
    bool end = false, splice = false;
    uint8_t epoch = 0;
    uint8_t slot = 0;  // the knots' slot in the pool
  };
  struct Response {
    enum Kind : uint8_t { ack, knots_ack, state, internal } kind = ack;  // internal: the takeover's hold (no answer)
    uint64_t session = 0;
    uint32_t id = 0;
    uint8_t op = 0, result = 0;
    uint32_t status = 0;
    uint64_t tick = 0, clock = 0;
    uint32_t program = 0, next = 0, tail = 0, free = 0, sample_seq = 0;
    uint16_t ring = 0, moves = 0;
    uint8_t epoch = 0;
    S measured[kLinks]{}, mean[kLinks]{}, reference[kLinks]{};
    S turntable = 0, turntable_target = 0;
  };

  void nonce(uint8_t out[wire::kNonce]);
  uint64_t fresh_challenge();
  //! A frame in `session` (the current, the pending or the released one), to its peer; or, in session
  //! 0, a CHALLENGE to `peer`.
  bool send(uint8_t type, const uint8_t* payload, size_t n, uint64_t session, uint32_t peer = 0);
  bool send(uint8_t type, const uint8_t* payload, size_t n) { return send(type, payload, n, current_); }
  bool tx_room() const { return tx_n_ < kTxSlots; }
  bool respond(const Response& r);
  bool hello(const wire::Header& h, const uint8_t* p, uint32_t peer);
  void busy_ack(const wire::CommandMsg& m, uint64_t session);
  void push_hold();
  void telemetry(const Sample<S>& s, bool resent);
  void poll_epos();
  void handle(const wire::Header& h, const uint8_t* p);
  bool push_command(const wire::CommandMsg& m, bool stale, uint64_t session);
  uint32_t status_word(uint32_t core_status) const {
    return core_status | (current_ ? uint32_t(kSession) : 0u) | (configured_ ? 0u : kUnconfigured);
  }
  bool start(const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n);
  void config_request(const wire::Header& h, const uint8_t* p);
  void config_done(const Response& r);

  // shared between the contexts
  Spsc<Request, kRequests> req_;
  // the KNOTS frames' knots, claimed in order by the main loop (pool_head_) and given back in order by
  // the interrupt as it finishes each frame (pool_tail_): at most kKnotFrames in the queue, so that a
  // command never waits for room behind them
  S knot_pool_[kKnotFrames][kMaxChunk * kLinks]{};
  uint32_t pool_head_ = 0;
  std::atomic<uint32_t> pool_tail_{0};
  Spsc<Response, 8> resp_;
  Spsc<Sample<S>, 16> samples_;
  std::atomic<uint32_t> accepted_{0};
  // the turntable: the core's command (interrupt -> main loop) and the EPOS's angle and fault (main loop
  // -> interrupt), each a float's bits or a flag; the interrupt's tick count paces the EPOS client
  std::atomic<uint32_t> tt_target_{0}, tt_velocity_{0}, tt_acceleration_{0}, tt_angle_{0}, ticks_{0};
  std::atomic<bool> tt_halt_{true}, tt_fault_{false};
  // the homing: the core's HOMEs (a count) and its request's values, and whether it waits for one
  // (interrupt -> main loop); the client's homing state and the last HOME it took (main loop -> interrupt)
  std::atomic<uint32_t> tt_home_{0}, tt_home_method_{0}, tt_home_timeout_{0}, tt_home_offset_{0};
  std::atomic<bool> tt_homing_{false};
  std::atomic<uint32_t> tt_homing_state_{0}, tt_home_taken_{0};
  std::atomic<bool> epos_on_{false};  // (the main loop sets it when a configuration starts the client)
  bool epos_line_ = false;            // the board has the EPOS's line
  // a configuration on its way (CONFIG): written by the main loop, read by the interrupt while its
  // request is queued, then made the unit's by the main loop when the interrupt's answer is ok
  record::Contents slot_{};
  bool slot_busy_ = false;
  // the interrupt's
  Core<S> core_;
  bool chunk_open_ = false;
  // the main loop's
  FrameMac mac_;
  Identity id_{};
  Config<S> c_{};
  epos::Config tt_{};
  bool has_turntable_ = false, configured_ = false, record_new_ = false;
  uint8_t pool_[kSha256Size]{};
  uint64_t nonces_ = 0;
  uint64_t current_ = 0, pending_ = 0, challenge_ = 0;
  wire::ReplayWindow win_, win_pending_;
  uint32_t tx_seq_ = 0, tx_seq_pending_ = 0;
  uint32_t last_id_ = 0;
  uint8_t last_cmd_[16]{};  // the last command's payload: a retransmission repeats it byte for byte
  // the last session released: its RELEASE, sent again, is answered again with its ACK (which may have
  // been lost); nothing else of it is accepted
  uint64_t released_ = 0;
  wire::ReplayWindow win_released_;
  uint32_t tx_seq_released_ = 0, peer_released_ = 0;
  bool in_flight_ = false, have_last_ = false, hold_ = false, releasing_ = false;
  Response last_{}, release_ack_{};
  Sample<S> history_[kHistory]{};
  uint32_t newest_ = 0;
  struct Ask { uint32_t first = 0, count = 0; };
  Ask resends_[kResends]{};
  uint32_t resend_head_ = 0, resend_n_ = 0;
  uint32_t status_ = 0;
  uint64_t tick_ = 0;
  uint8_t tx_[kTxSlots][kTxFrame]{};
  uint16_t tx_size_[kTxSlots]{};
  uint32_t tx_peer_[kTxSlots]{};
  uint32_t peer_ = 0, peer_pending_ = 0;
  uint32_t tx_head_ = 0, tx_n_ = 0;
  wire::StreamDecoder rx_;
  LinkCounters n_{};
  epos::Client epos_;
  uint32_t epos_ticks_ = 0;
  uint32_t home_taken_ = 0;     // the last of the core's HOMEs given to the client
  bool home_refused_ = false;   // the client refused it (reported aborted until the next)
  uint8_t last_type_ = 0, last_sealed_ = 0;
};

}  // namespace dcu
