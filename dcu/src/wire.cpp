// The wire format: see wire.hpp and docs/protocol.md.
#include "dcu/wire.hpp"

namespace dcu::wire {

namespace {

// the CRC-32 table of the reflected polynomial 0xEDB88320, computed at compile time
struct CrcTable {
  uint32_t t[256];
  constexpr CrcTable() : t{} {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
  }
};
constexpr CrcTable kCrc32;

}  // namespace

const char* type_name(uint8_t t) {
  switch (t) {
    case kHello: return "HELLO";
    case kHeartbeat: return "HEARTBEAT";
    case kCommand: return "COMMAND";
    case kKnots: return "KNOTS";
    case kResend: return "RESEND";
    case kConfig: return "CONFIG";
    case kWelcome: return "WELCOME";
    case kAck: return "ACK";
    case kTelemetry: return "TELEMETRY";
    case kKnotsAck: return "KNOTS_ACK";
    case kState: return "STATE";
    case kGone: return "GONE";
    case kChallenge: return "CHALLENGE";
  }
  return "?";
}

bool known_type(uint8_t t) { return type_name(t)[0] != '?'; }

size_t payload_size(uint8_t type, int knots) {
  switch (type) {
    case kHello: return 32;
    case kHeartbeat: return 0;
    case kCommand: return 16;
    case kKnots: return 12 + 16 * size_t(knots);
    case kResend: return 8;
    case kConfig: return kConfigPayload;
    case kWelcome: return 168;
    case kAck: return 24;
    case kTelemetry: return 96;
    case kKnotsAck: return 16;
    case kState: return 132;
    case kGone: return 12;
    case kChallenge: return 28;
  }
  return 0;
}

uint32_t crc32_more(uint32_t crc, const uint8_t* data, size_t n) {
  uint32_t c = crc ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = kCrc32.t[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint32_t crc32(const uint8_t* data, size_t n) { return crc32_more(0, data, n); }

size_t cobs_encode(const uint8_t* src, size_t n, uint8_t* dst) {
  // each run of up to 254 non-zero bytes is led by its length + 1; a zero ends a run
  size_t code_at = 0, out = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < n; ++i) {
    if (src[i] == 0) {
      dst[code_at] = code;
      code_at = out++;
      code = 1;
    } else {
      dst[out++] = src[i];
      if (++code == 0xFF) {
        dst[code_at] = code;
        code_at = out++;
        code = 1;
      }
    }
  }
  dst[code_at] = code;
  return out;
}

size_t cobs_decode(const uint8_t* src, size_t n, uint8_t* dst) {
  size_t in = 0, out = 0;
  while (in < n) {
    const uint8_t code = src[in++];
    if (code == 0 || in + code - 1 > n) return SIZE_MAX;
    for (int k = 1; k < code; ++k) {
      if (src[in] == 0) return SIZE_MAX;
      dst[out++] = src[in++];
    }
    if (code != 0xFF && in < n) dst[out++] = 0;
  }
  return out;
}

bool StreamDecoder::push(uint8_t b) {
  if (b != 0) {
    if (skipping_) return false;
    if (n_ == sizeof buf_) {  // longer than any frame's encoding: drop it up to the next zero
      skipping_ = true;
      n_ = 0;
      ++overruns;
      return false;
    }
    buf_[n_++] = b;
    return false;
  }
  const size_t n = n_;
  n_ = 0;
  if (skipping_) {
    skipping_ = false;
    return false;
  }
  if (n == 0) return false;  // an empty collection: a flush
  const size_t m = cobs_decode(buf_, n, buf_);  // (in place: each byte is written below where it was read)
  if (m == SIZE_MAX || m > kMaxFrame) {
    ++overruns;
    return false;
  }
  out_n_ = m;
  return true;
}

bool ReplayWindow::fresh(uint32_t seq) const {
  if (seq == 0) return false;
  if (seq > highest) return true;
  const uint32_t back = highest - seq;
  return back < 64 && !((seen >> back) & 1);
}

void ReplayWindow::accept(uint32_t seq) {
  if (seq > highest) {
    const uint32_t up = seq - highest;
    seen = up >= 64 ? 0 : seen << up;
    seen |= 1;
    highest = seq;
  } else {
    seen |= uint64_t(1) << (highest - seq);
  }
}

// ---------------------------------------------------------------------------------------------------

size_t Hello::encode(uint8_t* p) const {
  std::memset(p, 0, 32);
  std::memcpy(p, nonce, kNonce);
  put64(p + 16, challenge);
  p[24] = major;
  p[25] = minor;
  return 32;
}
bool Hello::decode(const uint8_t* p, size_t n) {
  if (n != 32) return false;
  std::memcpy(nonce, p, kNonce);
  challenge = get64(p + 16);
  major = p[24];
  minor = p[25];
  return true;
}

size_t Challenge::encode(uint8_t* p) const {
  std::memset(p, 0, 28);
  std::memcpy(p, host_nonce, kNonce);
  put64(p + 16, challenge);
  p[24] = reason;
  p[25] = major;
  p[26] = minor;
  return 28;
}
bool Challenge::decode(const uint8_t* p, size_t n) {
  if (n != 28) return false;
  std::memcpy(host_nonce, p, kNonce);
  challenge = get64(p + 16);
  reason = p[24];
  major = p[25];
  minor = p[26];
  return true;
}

size_t CommandMsg::encode(uint8_t* p) const {
  put32(p, id);
  p[4] = op;
  p[5] = 0;
  put16(p + 6, knot_ticks);
  put32(p + 8, program);
  putf(p + 12, value);
  return 16;
}
bool CommandMsg::decode(const uint8_t* p, size_t n) {
  if (n != 16) return false;
  id = get32(p);
  op = p[4];
  knot_ticks = get16(p + 6);
  program = get32(p + 8);
  value = getf(p + 12);
  return true;
}

size_t KnotsMsg::encode(uint8_t* p, const float* values) const {
  put32(p, program);
  put32(p + 4, first);
  put16(p + 8, count);
  put16(p + 10, flags);
  for (int k = 0; k < count * 4; ++k) putf(p + 12 + 4 * k, values[k]);
  return 12 + 16 * size_t(count);
}
bool KnotsMsg::decode(const uint8_t* p, size_t n) {
  if (n < 12) return false;
  program = get32(p);
  first = get32(p + 4);
  count = get16(p + 8);
  flags = get16(p + 10);
  knots = p + 12;
  return count >= 1 && count <= kMaxKnots && n == 12 + 16 * size_t(count);
}

size_t Resend::encode(uint8_t* p) const {
  put32(p, first);
  put16(p + 4, count);
  put16(p + 6, 0);
  return 8;
}
bool Resend::decode(const uint8_t* p, size_t n) {
  if (n != 8) return false;
  first = get32(p);
  count = get16(p + 4);
  return count >= 1 && count <= kMaxResend;
}

size_t Welcome::encode(uint8_t* p) const {
  std::memset(p, 0, 168);
  std::memcpy(p, host_nonce, kNonce);
  std::memcpy(p + 16, dcu_nonce, kNonce);
  p[32] = major;
  p[33] = minor;
  std::memcpy(p + 36, firmware, 16);
  std::memcpy(p + 52, robot_hash, 32);
  put16(p + 84, rate_hz);
  put16(p + 86, telemetry_ticks);
  put16(p + 88, watchdog_ticks);
  put16(p + 90, ring);
  put16(p + 92, history);
  put16(p + 94, max_knots);
  putf(p + 96, speed);
  for (int i = 0; i < 4; ++i) putf(p + 100 + 4 * i, l_min[i]), putf(p + 116 + 4 * i, l_max[i]);
  putf(p + 132, soft_margin);
  putf(p + 136, v_limit);
  putf(p + 140, v_nominal);
  putf(p + 144, start_tolerance);
  putf(p + 148, turntable_min);
  putf(p + 152, turntable_max);
  put32(p + 156, status);
  put16(p + 160, knot_ticks_min);
  put16(p + 162, knot_ticks_max);
  put32(p + 164, telemetry_seq);
  return 168;
}
bool Welcome::decode(const uint8_t* p, size_t n) {
  if (n != 168) return false;
  std::memcpy(host_nonce, p, kNonce);
  std::memcpy(dcu_nonce, p + 16, kNonce);
  major = p[32];
  minor = p[33];
  std::memcpy(firmware, p + 36, 16);
  firmware[15] = 0;
  std::memcpy(robot_hash, p + 52, 32);
  rate_hz = get16(p + 84);
  telemetry_ticks = get16(p + 86);
  watchdog_ticks = get16(p + 88);
  ring = get16(p + 90);
  history = get16(p + 92);
  max_knots = get16(p + 94);
  speed = getf(p + 96);
  for (int i = 0; i < 4; ++i) l_min[i] = getf(p + 100 + 4 * i), l_max[i] = getf(p + 116 + 4 * i);
  soft_margin = getf(p + 132);
  v_limit = getf(p + 136);
  v_nominal = getf(p + 140);
  start_tolerance = getf(p + 144);
  turntable_min = getf(p + 148);
  turntable_max = getf(p + 152);
  status = get32(p + 156);
  knot_ticks_min = get16(p + 160);
  knot_ticks_max = get16(p + 162);
  telemetry_seq = get32(p + 164);
  return true;
}

size_t AckMsg::encode(uint8_t* p) const {
  std::memset(p, 0, 24);
  put32(p, id);
  p[4] = op;
  p[5] = result;
  put32(p + 8, status);
  put32(p + 12, telemetry_seq);
  put64(p + 16, tick);
  return 24;
}
bool AckMsg::decode(const uint8_t* p, size_t n) {
  if (n != 24) return false;
  id = get32(p);
  op = p[4];
  result = p[5];
  status = get32(p + 8);
  telemetry_seq = get32(p + 12);
  tick = get64(p + 16);
  return true;
}

size_t TelemetryMsg::encode(uint8_t* p) const {
  put32(p, seq);
  put16(p + 4, flags);
  put16(p + 6, ring);
  put64(p + 8, tick);
  put32(p + 16, status);
  put32(p + 20, program);
  put64(p + 24, clock);
  putf(p + 32, kappa);
  for (int i = 0; i < 4; ++i) putf(p + 36 + 4 * i, measured[i]), putf(p + 52 + 4 * i, reference[i]), putf(p + 68 + 4 * i, duty[i]);
  putf(p + 84, turntable);
  putf(p + 88, turntable_target);
  put16(p + 92, moves);
  put16(p + 94, 0);
  return 96;
}
bool TelemetryMsg::decode(const uint8_t* p, size_t n) {
  if (n != 96) return false;
  seq = get32(p);
  flags = get16(p + 4);
  ring = get16(p + 6);
  tick = get64(p + 8);
  status = get32(p + 16);
  program = get32(p + 20);
  clock = get64(p + 24);
  kappa = getf(p + 32);
  for (int i = 0; i < 4; ++i) measured[i] = getf(p + 36 + 4 * i), reference[i] = getf(p + 52 + 4 * i), duty[i] = getf(p + 68 + 4 * i);
  turntable = getf(p + 84);
  turntable_target = getf(p + 88);
  moves = get16(p + 92);
  return true;
}

size_t KnotsAck::encode(uint8_t* p) const {
  put32(p, program);
  put32(p + 4, next);
  put32(p + 8, tail);
  p[12] = result;
  p[13] = epoch;
  put16(p + 14, free);
  return 16;
}
bool KnotsAck::decode(const uint8_t* p, size_t n) {
  if (n != 16) return false;
  program = get32(p);
  next = get32(p + 4);
  tail = get32(p + 8);
  result = p[12];
  epoch = p[13];
  free = get16(p + 14);
  return true;
}

size_t StateMsg::encode(uint8_t* p) const {
  put32(p, id);
  put32(p + 4, status);
  put64(p + 8, tick);
  put64(p + 16, clock);
  put32(p + 24, program);
  put32(p + 28, next);
  put32(p + 32, tail);
  put16(p + 36, ring);
  put16(p + 38, moves);
  for (int i = 0; i < 4; ++i)
    putf(p + 40 + 4 * i, measured[i]), putf(p + 56 + 4 * i, measured_mean[i]), putf(p + 72 + 4 * i, reference[i]);
  putf(p + 88, turntable);
  putf(p + 92, turntable_target);
  const uint32_t c[9] = {telemetry_seq, accepted, refused_crc, refused_mac, refused_replay, refused_malformed, hellos, challenges, busy};
  for (int k = 0; k < 9; ++k) put32(p + 96 + 4 * k, c[k]);
  return 132;
}
bool StateMsg::decode(const uint8_t* p, size_t n) {
  if (n != 132) return false;
  id = get32(p);
  status = get32(p + 4);
  tick = get64(p + 8);
  clock = get64(p + 16);
  program = get32(p + 24);
  next = get32(p + 28);
  tail = get32(p + 32);
  ring = get16(p + 36);
  moves = get16(p + 38);
  for (int i = 0; i < 4; ++i)
    measured[i] = getf(p + 40 + 4 * i), measured_mean[i] = getf(p + 56 + 4 * i), reference[i] = getf(p + 72 + 4 * i);
  turntable = getf(p + 88);
  turntable_target = getf(p + 92);
  uint32_t* c[9] = {&telemetry_seq, &accepted, &refused_crc, &refused_mac, &refused_replay, &refused_malformed, &hellos, &challenges, &busy};
  for (int k = 0; k < 9; ++k) *c[k] = get32(p + 96 + 4 * k);
  return true;
}

size_t Gone::encode(uint8_t* p) const {
  put32(p, first);
  put32(p + 4, count);
  put32(p + 8, oldest);
  return 12;
}
bool Gone::decode(const uint8_t* p, size_t n) {
  if (n != 12) return false;
  first = get32(p);
  count = get32(p + 4);
  oldest = get32(p + 8);
  return true;
}

}  // namespace dcu::wire
