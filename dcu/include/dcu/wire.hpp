#pragma once
// The host <-> DCU wire format, protocol 1.0 (docs/protocol.md): frames, their CRC and tag, COBS for byte
// streams, the replay window, and every message's payload. Freestanding (no heap, no exceptions, no
// I/O): the DCU uses it with its own HMAC (dcu/sha256.hpp), the host with libsodium's.

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace dcu::wire {

constexpr uint8_t kVersion = 1;       //!< the protocol's major version: the frames' first byte
constexpr uint8_t kMinor = 2;         //!< its minor version, in HELLO and WELCOME (1: CONFIG; 2: HOME)
constexpr size_t kHeader = 16, kTag = 16, kCrc = 4, kOverhead = kHeader + kTag + kCrc;
constexpr size_t kMaxPayload = 524;                     // KNOTS of 32 knots, the largest message
constexpr size_t kMaxFrame = kOverhead + kMaxPayload;   // 560
constexpr size_t kMaxEncoded = kMaxFrame + (kMaxFrame + 253) / 254;  // COBS, without the delimiter: 563
constexpr size_t kKeySize = 32, kNonce = 16;
constexpr int kMaxKnots = 32, kMaxResend = 64;
//! A DCU takes at most this many knots of a chunk a control tick, and none on a tick that makes a
//! telemetry sample: a chunk's KNOTS_ACK comes that long after its frame (the host's timers allow it).
constexpr int kKnotsPerTick = 1;

enum Type : uint8_t {
  kHello = 0x01, kHeartbeat = 0x02, kCommand = 0x03, kKnots = 0x04, kResend = 0x05, kConfig = 0x06,
  kWelcome = 0x81, kAck = 0x82, kTelemetry = 0x83, kKnotsAck = 0x84, kState = 0x85, kGone = 0x86, kChallenge = 0x87,
};
//! Why a HELLO whose tag checks was answered with a CHALLENGE and not a WELCOME.
enum HelloRefusal : uint8_t { kChallenged = 1, kOtherVersion = 2, kBadHello = 3 };
const char* type_name(uint8_t t);
//! The payload size a type must have; for KNOTS, the size of a frame with `knots` knots. 0 for unknown
//! types (HEARTBEAT's is 0 too: use known_type()).
size_t payload_size(uint8_t type, int knots = 0);
bool known_type(uint8_t t);

//! Why a frame was refused (docs/protocol.md, section 1): the counters' names.
enum class Refusal : uint8_t { none = 0, malformed, crc, mac, replay };

// little-endian fields
inline void put16(uint8_t* p, uint16_t v) { p[0] = uint8_t(v), p[1] = uint8_t(v >> 8); }
inline void put32(uint8_t* p, uint32_t v) { for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i)); }
inline void put64(uint8_t* p, uint64_t v) { for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i)); }
inline void putf(uint8_t* p, float v) { uint32_t u; std::memcpy(&u, &v, 4); put32(p, u); }
inline uint16_t get16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t get32(const uint8_t* p) { uint32_t v = 0; for (int i = 3; i >= 0; --i) v = (v << 8) | p[i]; return v; }
inline uint64_t get64(const uint8_t* p) { uint64_t v = 0; for (int i = 7; i >= 0; --i) v = (v << 8) | p[i]; return v; }
inline float getf(const uint8_t* p) { const uint32_t u = get32(p); float v; std::memcpy(&v, &u, 4); return v; }

//! CRC-32/ISO-HDLC (zlib's crc32): reflected 0xEDB88320, init and final XOR 0xFFFFFFFF.
uint32_t crc32(const uint8_t* data, size_t n);
//! The same continued over more bytes: crc32(a ++ b) == crc32_more(crc32(a), b).
uint32_t crc32_more(uint32_t crc, const uint8_t* data, size_t n);

//! COBS: encodes n bytes into dst (room for n + n / 254 + 1), without the zero delimiter; its length.
size_t cobs_encode(const uint8_t* src, size_t n, uint8_t* dst);
//! Decodes into dst (room for n; dst may be src: every byte is written below where it was read); its
//! length, or SIZE_MAX when malformed.
size_t cobs_decode(const uint8_t* src, size_t n, uint8_t* dst);

//! A byte stream cut into frames at zero bytes (docs/protocol.md: byte streams). push() returns true
//! when a frame is ready in frame()/size(), valid until the next push() (it is decoded in place); an
//! over-long or undecodable collection is dropped and counted in overruns.
class StreamDecoder {
 public:
  bool push(uint8_t b);
  const uint8_t* frame() const { return buf_; }
  size_t size() const { return out_n_; }
  uint32_t overruns = 0;

 private:
  uint8_t buf_[kMaxEncoded]{};
  size_t n_ = 0, out_n_ = 0;
  bool skipping_ = false;
};

struct Header {
  uint8_t major = kVersion;  // (open(): the frame's first byte; seal() writes kVersion)
  uint8_t type = 0;
  uint16_t length = 0;
  uint64_t session = 0;
  uint32_t seq = 0;
};

//! Writes a frame: header, payload, tag (mac.tag16 over header and payload) and CRC. out needs room
//! for kOverhead + n; returns the frame's size.
template <class Mac>
size_t seal(const Mac& mac, const Header& h, const uint8_t* payload, size_t n, uint8_t* out) {
  out[0] = kVersion;
  out[1] = h.type;
  put16(out + 2, uint16_t(n));
  put64(out + 4, h.session);
  put32(out + 12, h.seq);
  if (n) std::memcpy(out + kHeader, payload, n);
  mac.tag16(out, kHeader + n, out + kHeader + n);
  put32(out + kHeader + n + kTag, crc32(out, kHeader + n + kTag));
  return kOverhead + n;
}

//! Checks a frame's size, CRC and tag, then its version and that its type is one `from_host` (true:
//! the host's types, at the DCU) may send: docs/protocol.md section 1, steps 1-4. The session, the
//! replay window and the payload's size are the caller's (steps 5-6).
template <class Mac>
Refusal open(const Mac& mac, const uint8_t* f, size_t n, bool from_host, Header& h) {
  if (n < kOverhead || n > kMaxFrame || n != kOverhead + get16(f + 2)) return Refusal::malformed;
  const size_t body = n - kTag - kCrc;
  if (crc32(f, body + kTag) != get32(f + body + kTag)) return Refusal::crc;
  if (!mac.verify16(f, body, f + body)) return Refusal::mac;
  h.major = f[0];
  h.type = f[1];
  h.length = get16(f + 2);
  h.session = get64(f + 4);
  h.seq = get32(f + 12);
  // (a HELLO or a CHALLENGE of another major version passes: its answer, or its reading, says so; every
  // major version keeps the header and those two messages as they are)
  const bool handshake = h.type == kHello || h.type == kChallenge;
  if ((f[0] != kVersion && !handshake) || !known_type(h.type) || ((h.type < 0x80) != from_host)) return Refusal::malformed;
  return Refusal::none;
}

//! Anti-replay: the highest sequence number accepted and a 64-bit window below it (bit i: highest - i
//! seen). A number is new when above the highest, or within the 63 below it and not seen; 0 never is.
struct ReplayWindow {
  uint32_t highest = 0;
  uint64_t seen = 0;
  bool fresh(uint32_t seq) const;
  void accept(uint32_t seq);
};

// ---------------------------------------------------------------------------------------------------
// Messages. Each encodes into a buffer of payload_size(type) bytes and decodes from exactly that many
// (decode() is false on any other size).

struct Hello {  // 32
  uint8_t nonce[kNonce]{};
  uint64_t challenge = 0;  // the DCU's latest CHALLENGE; 0 when the host has none
  uint8_t major = kVersion, minor = kMinor;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct Challenge {  // 28: the DCU's answer to a HELLO it does not welcome
  uint8_t host_nonce[kNonce]{};
  uint64_t challenge = 0;
  uint8_t reason = kChallenged, major = kVersion, minor = kMinor;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct CommandMsg {  // 16
  uint32_t id = 0;
  uint8_t op = 0;
  uint16_t knot_ticks = 0;
  uint32_t program = 0;
  float value = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

// KNOTS flags: the last knot ends a move; the chunk replaces the program's knots from its first on
// (a splice, whose epoch is the program's next); bits 8..15 the epoch
inline constexpr uint16_t kKnotsEnd = 1, kKnotsSplice = 2;

struct KnotsMsg {  // 12 + 16 count
  uint32_t program = 0, first = 0;
  uint16_t count = 0, flags = 0;  // kKnotsEnd, kKnotsSplice; bits 8..15: the chunk's epoch
  const uint8_t* knots = nullptr; // decode: count * 4 little-endian floats, in place
  float knot(int k, int i) const { return getf(knots + 16 * k + 4 * i); }
  //! Encodes with the knots given as count * 4 floats.
  size_t encode(uint8_t* p, const float* values) const;
  bool decode(const uint8_t* p, size_t n);
};

//! CONFIG (protocol 1.1): an id in the commands' sequence, 4 reserved bytes, and the configuration's
//! record (dcu/config_record.hpp), which the DCU checks whole before it uses any of it.
constexpr size_t kConfigRecord = 284, kConfigPayload = 8 + kConfigRecord;
struct ConfigMsg {
  uint32_t id = 0;
  const uint8_t* record = nullptr;  // decode: in place
  size_t encode(uint8_t* p, const uint8_t rec[kConfigRecord]) const {
    put32(p, id), put32(p + 4, 0);
    std::memcpy(p + 8, rec, kConfigRecord);
    return kConfigPayload;
  }
  bool decode(const uint8_t* p, size_t n) {
    if (n != kConfigPayload) return false;
    id = get32(p), record = p + 8;
    return true;
  }
};

struct Resend {  // 8
  uint32_t first = 0;
  uint16_t count = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct Welcome {  // 168
  uint8_t host_nonce[kNonce]{}, dcu_nonce[kNonce]{};
  uint8_t major = kVersion, minor = kMinor;
  char firmware[16]{};
  uint8_t robot_hash[32]{};
  uint16_t rate_hz = 0, telemetry_ticks = 0, watchdog_ticks = 0, ring = 0, history = 0, max_knots = 0;
  float speed = 1;
  float l_min[4]{}, l_max[4]{};
  float soft_margin = 0, v_limit = 0, v_nominal = 0, start_tolerance = 0, turntable_min = 0, turntable_max = 0;
  uint32_t status = 0;
  uint16_t knot_ticks_min = 0, knot_ticks_max = 0;
  uint32_t telemetry_seq = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct AckMsg {  // 24
  uint32_t id = 0;
  uint8_t op = 0, result = 0;
  uint32_t status = 0;
  uint32_t telemetry_seq = 0;  // the latest sample's number when the command took effect
  uint64_t tick = 0;  // when the command took effect; START: the tick of the move's time 0
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct TelemetryMsg {  // 96
  uint32_t seq = 0;
  uint16_t flags = 0;  // bit 0: resent
  uint16_t ring = 0;
  uint64_t tick = 0;
  uint32_t status = 0, program = 0;
  uint64_t clock = 0;
  float kappa = 0;
  float measured[4]{}, reference[4]{}, duty[4]{};
  float turntable = 0, turntable_target = 0;
  uint16_t moves = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct KnotsAck {  // 16
  uint32_t program = 0, next = 0, tail = 0;
  uint8_t result = 0;
  uint8_t epoch = 0;  // the program's splices when answered
  uint16_t free = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct StateMsg {  // 132
  uint32_t id = 0, status = 0;
  uint64_t tick = 0, clock = 0;
  uint32_t program = 0, next = 0, tail = 0;
  uint16_t ring = 0, moves = 0;
  float measured[4]{}, measured_mean[4]{}, reference[4]{};
  float turntable = 0, turntable_target = 0;
  uint32_t telemetry_seq = 0, accepted = 0, refused_crc = 0, refused_mac = 0, refused_replay = 0, refused_malformed = 0, hellos = 0;
  uint32_t challenges = 0, busy = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

struct Gone {  // 12
  uint32_t first = 0, count = 0, oldest = 0;
  size_t encode(uint8_t* p) const;
  bool decode(const uint8_t* p, size_t n);
};

}  // namespace dcu::wire
