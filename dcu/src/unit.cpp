// The DCU's protocol side and command set: see unit.hpp and docs/protocol.md.
#include "dcu/unit.hpp"

#include <cstring>

namespace dcu {

namespace {

constexpr uint8_t kSessionLabel[] = {'t', 'r', 'i', 'p', 'o', 'd', ' ', 's', 'e', 's', 's', 'i', 'o', 'n'};
constexpr uint8_t kNonceLabel[] = {'t', 'r', 'i', 'p', 'o', 'd', ' ', 'n', 'o', 'n', 'c', 'e'};

template <class S>
float f32(S v) { return static_cast<float>(v); }

// the DCU's code is freestanding: no memcmp
// the same command: its fields equal (id, op, knot_ticks, program, value), its reserved byte aside
bool same_command(const uint8_t a[16], const uint8_t b[16]) {
  uint8_t d = 0;
  for (size_t i = 0; i < 16; ++i) d |= i == 5 ? 0 : uint8_t(a[i] ^ b[i]);
  return d == 0;
}

uint32_t bits(float v) {
  uint32_t b;
  std::memcpy(&b, &v, 4);
  return b;
}
float from_bits(uint32_t b) {
  float v;
  std::memcpy(&v, &b, 4);
  return v;
}
uint32_t homing_code(epos::HomingState h) {
  switch (h) {
    case epos::HomingState::not_homed: return uint32_t(Homing::not_homed);
    case epos::HomingState::homing: return uint32_t(Homing::homing);
    case epos::HomingState::homed: return uint32_t(Homing::homed);
    case epos::HomingState::error: return uint32_t(Homing::error);
    case epos::HomingState::timed_out: return uint32_t(Homing::timed_out);
    case epos::HomingState::aborted: return uint32_t(Homing::aborted);
  }
  return uint32_t(Homing::not_homed);
}

}  // namespace

void FrameMac::tag16(const uint8_t* msg, size_t n, uint8_t out[wire::kTag]) const {
  uint8_t full[kSha256Size];
  h_.mac(msg, n, full);
  std::memcpy(out, full, wire::kTag);
}

bool FrameMac::verify16(const uint8_t* msg, size_t n, const uint8_t tag[wire::kTag]) const {
  uint8_t full[kSha256Size];
  h_.mac(msg, n, full);
  return equal_ct(full, tag, wire::kTag);
}

uint64_t session_id(const HmacSha256& key, const uint8_t host_nonce[wire::kNonce], const uint8_t dcu_nonce[wire::kNonce]) {
  Sha256 in = key.begin();
  in.update(kSessionLabel, sizeof kSessionLabel);
  in.update(host_nonce, wire::kNonce);
  in.update(dcu_nonce, wire::kNonce);
  uint8_t t[kSha256Size];
  key.finish(in, t);
  return wire::get64(t);
}

template <class S>
bool Unit<S>::init(const Config<S>& c, const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n,
                   const epos::Config* turntable) {
  if (key == nullptr) return false;
  epos::Config with = turntable ? *turntable : epos::Config{};
  with.require_homing = c.home_required;  // (the core's rule, and the client's as a second guard)
  if (turntable && !epos_.init(with)) return false;
  if (!core_.init(c)) return false;
  epos_on_ = turntable != nullptr;
  epos_line_ = turntable != nullptr;
  c_ = c;
  tt_ = with;
  has_turntable_ = turntable != nullptr;
  configured_ = true;
  return start(key, id, entropy, n);
}

template <class S>
bool Unit<S>::init(const record::Contents& rec, const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy,
                   size_t n, bool epos_line) {
  Identity with = id;
  for (int i = 0; i < 32; ++i) with.robot_hash[i] = rec.robot[i];
  const bool tt = epos_line && rec.has_turntable;
  if (!init(rec.core, key, with, entropy, n, tt ? &rec.turntable : nullptr)) return false;
  epos_line_ = epos_line;
  tt_ = rec.turntable;
  tt_.require_homing = rec.core.home_required;
  has_turntable_ = rec.has_turntable;
  return true;
}

template <class S>
bool Unit<S>::init_unconfigured(const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n,
                                float rate_hz, bool epos_line) {
  if (key == nullptr || !(rate_hz >= 10 && rate_hz <= 65535)) return false;
  core_.forget();  // not ready: the step's outputs are the safe state (in place: the core is 10 KB)
  c_ = Config<S>{};
  c_.rate_hz = S(rate_hz);
  epos_on_ = false;  // (the EPOS's client starts with the configuration that says how to drive it)
  epos_line_ = epos_line;
  tt_ = epos::Config{};
  has_turntable_ = false;
  configured_ = false;
  Identity none = id;
  for (int i = 0; i < 32; ++i) none.robot_hash[i] = 0;
  return start(key, none, entropy, n);
}

template <class S>
bool Unit<S>::start(const uint8_t key[wire::kKeySize], const Identity& id, const uint8_t* entropy, size_t n) {
  epos_ticks_ = 0;
  ticks_.store(0);
  tt_halt_.store(true);
  tt_fault_.store(false);
  tt_target_.store(0), tt_velocity_.store(0), tt_acceleration_.store(0), tt_angle_.store(0);
  tt_home_.store(0), tt_home_method_.store(0), tt_home_timeout_.store(0), tt_home_offset_.store(0);
  tt_homing_.store(false), tt_homing_state_.store(0), tt_home_taken_.store(0);
  home_taken_ = 0, home_refused_ = false;
  slot_busy_ = record_new_ = false;
  id_ = id;
  id_.firmware[15] = 0;
  mac_.set_key(key);
  sha256(entropy, entropy ? n : 0, pool_);
  nonces_ = 0;
  current_ = pending_ = released_ = 0;
  win_ = win_pending_ = win_released_ = {};
  tx_seq_ = tx_seq_pending_ = tx_seq_released_ = 0;
  last_id_ = 0;
  std::memset(last_cmd_, 0, sizeof last_cmd_);
  in_flight_ = have_last_ = hold_ = releasing_ = chunk_open_ = false;
  newest_ = resend_head_ = resend_n_ = 0;
  tx_head_ = tx_n_ = 0;
  peer_ = peer_pending_ = peer_released_ = 0;
  last_type_ = 0;
  n_ = {};
  accepted_.store(0);
  pool_head_ = 0;
  pool_tail_.store(0);
  challenge_ = fresh_challenge();
  return true;
}

template <class S>
bool Unit<S>::take_record(uint8_t out[record::kRecordSize]) {
  if (!record_new_) return false;
  record::Contents c;
  c.core = c_;
  c.turntable = tt_;
  c.has_turntable = has_turntable_;
  for (int i = 0; i < 32; ++i) c.robot[i] = id_.robot_hash[i];
  record::encode(c, out);
  record_new_ = false;
  return true;
}

template <class S>
void Unit<S>::nonce(uint8_t out[wire::kNonce]) {
  // keyed, so unpredictable without the key; the count makes each unique, the pool each boot's
  Sha256 in = mac_.hmac().begin();
  in.update(kNonceLabel, sizeof kNonceLabel);
  in.update(pool_, sizeof pool_);
  uint8_t count[8];
  wire::put64(count, ++nonces_);
  in.update(count, 8);
  uint8_t t[kSha256Size];
  mac_.hmac().finish(in, t);
  std::memcpy(out, t, wire::kNonce);
}

template <class S>
uint64_t Unit<S>::fresh_challenge() {
  uint64_t c = 0;
  while (c == 0) {  // (0 is a host's "none")
    uint8_t t[wire::kNonce];
    nonce(t);
    c = wire::get64(t);
  }
  return c;
}

template <class S>
bool Unit<S>::send(uint8_t type, const uint8_t* payload, size_t n, uint64_t session, uint32_t peer) {
  // each session's own numbering and peer; a CHALLENGE is outside any (session 0, seq 0)
  uint32_t none = 0;
  uint32_t* seq = session == 0 ? &none : session == current_ ? &tx_seq_ : session == pending_ ? &tx_seq_pending_
                : session == released_ ? &tx_seq_released_ : nullptr;
  if (!tx_room() || seq == nullptr || (session == 0) != (type == wire::kChallenge) || *seq == 0xFFFFFFFEu) {
    ++n_.tx_dropped;
    return false;
  }
  wire::Header h;
  h.type = type;
  h.session = session;
  h.seq = session == 0 ? 0 : ++*seq;
  const uint32_t slot = (tx_head_ + tx_n_) % kTxSlots;
  tx_size_[slot] = static_cast<uint16_t>(wire::seal(mac_, h, payload, n, tx_[slot]));
  tx_peer_[slot] = session == 0 ? peer : session == current_ ? peer_ : session == pending_ ? peer_pending_ : peer_released_;
  ++tx_n_;
  ++n_.sealed;
  last_sealed_ = type;
  return true;
}

template <class S>
size_t Unit<S>::next_frame(uint8_t* out, uint32_t* peer) {
  if (tx_n_ == 0) return 0;
  const size_t n = tx_size_[tx_head_];
  if (peer) *peer = tx_peer_[tx_head_];
  std::memcpy(out, tx_[tx_head_], n);
  tx_head_ = (tx_head_ + 1) % kTxSlots;
  --tx_n_;
  return n;
}

template <class S>
size_t Unit<S>::next_stream(uint8_t* out) {
  uint8_t f[kTxFrame];
  const size_t n = next_frame(f);
  if (n == 0) return 0;
  out[0] = 0;  // flushes whatever garbage the receiver holds
  const size_t m = wire::cobs_encode(f, n, out + 1);
  out[1 + m] = 0;
  return m + 2;
}

template <class S>
void Unit<S>::receive_stream(const uint8_t* bytes, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const uint32_t before = rx_.overruns;
    if (rx_.push(bytes[i])) receive(rx_.frame(), rx_.size());
    if (rx_.overruns != before) ++n_.malformed;
  }
}

template <class S>
bool Unit<S>::receive(const uint8_t* f, size_t n, uint32_t peer) {
  wire::Header h;
  switch (wire::open(mac_, f, n, true, h)) {
    case wire::Refusal::none: break;
    case wire::Refusal::malformed: ++n_.malformed; return false;
    case wire::Refusal::crc: ++n_.crc; return false;
    case wire::Refusal::mac: ++n_.mac; return false;
    case wire::Refusal::replay: ++n_.replay; return false;
  }
  const uint8_t* p = f + wire::kHeader;
  if (h.type == wire::kHello) return hello(h, p, peer);
  // the last session released: its RELEASE again (its ACK may have been lost), answered again as it was,
  // and nothing else
  if (released_ != 0 && h.session == released_) {
    wire::CommandMsg m;
    if (h.type == wire::kCommand && m.decode(p, h.length) && m.op == uint8_t(Op::release) && m.id == release_ack_.id &&
        win_released_.fresh(h.seq)) {
      win_released_.accept(h.seq);
      ++n_.accepted;
      last_type_ = h.type;
      peer_released_ = peer;
      respond(release_ack_);
      return true;
    }
    ++n_.replay;
    return false;
  }
  // a frame of a session: the current one, or the pending one (which it then makes current)
  const bool pending = h.session != 0 && h.session == pending_;
  wire::ReplayWindow& w = pending ? win_pending_ : win_;
  if (h.session == 0 || (h.session != current_ && !pending) || !w.fresh(h.seq)) {
    ++n_.replay;
    return false;
  }
  // the payload's size for its type
  bool ok = false;
  switch (h.type) {
    case wire::kHeartbeat: ok = h.length == 0; break;
    case wire::kCommand: ok = h.length == wire::payload_size(wire::kCommand); break;
    case wire::kResend: { wire::Resend r; ok = r.decode(p, h.length); break; }
    case wire::kKnots: { wire::KnotsMsg k; ok = k.decode(p, h.length); break; }
    case wire::kConfig: ok = h.length == wire::kConfigPayload; break;
    default: break;
  }
  if (!ok) {
    ++n_.malformed;
    return false;
  }
  w.accept(h.seq);
  ++n_.accepted;
  last_type_ = h.type;
  if (pending) peer_pending_ = peer;
  else peer_ = peer;
  if (pending && h.type == wire::kCommand && p[4] == uint8_t(Op::state)) {
    // a look without taking over (tripod dcu status): answered in the pending session; it neither
    // makes that session current nor feeds the watchdog
    wire::CommandMsg m;
    m.decode(p, h.length);
    push_command(m, false, pending_);
    return true;
  }
  if (pending) {
    // a new host takes over: the old session is over, and a running program holds
    current_ = pending_;
    win_ = win_pending_;
    tx_seq_ = tx_seq_pending_;
    peer_ = peer_pending_;
    pending_ = 0;
    last_id_ = 0;
    in_flight_ = have_last_ = releasing_ = false;
    std::memset(last_cmd_, 0, sizeof last_cmd_);
    resend_n_ = 0;
    hold_ = true;
    push_hold();  // at once, ahead of this host's commands
  }
  // the controlling session's frames, and only those, keep the watchdog quiet (not once it is releasing
  // the unit: the watchdog is disarmed then, and must stay so)
  if (!releasing_) accepted_.fetch_add(1, std::memory_order_release);
  handle(h, p);
  return true;
}

template <class S>
bool Unit<S>::hello(const wire::Header& h, const uint8_t* p, uint32_t peer) {
  wire::Hello m;
  if (!m.decode(p, h.length)) {  // (no nonce to answer to)
    ++n_.malformed;
    return false;
  }
  // freshness without clocks: a HELLO is welcomed only with the DCU's current challenge, which it then
  // replaces; any other HELLO whose tag checks (a first one, a recorded one, another version's) is
  // answered with a CHALLENGE giving the reason and the challenge to use, and moves nothing
  uint8_t why = 0;
  if (h.major != wire::kVersion || m.major != wire::kVersion) why = wire::kOtherVersion;
  else if (h.session != 0 || h.seq != 0) why = wire::kBadHello;
  else if (m.challenge != challenge_) why = wire::kChallenged;  // (challenge_ is never 0)
  if (why != 0) {
    if (why == wire::kChallenged) ++n_.challenges;
    else ++n_.malformed;
    wire::Challenge c;
    std::memcpy(c.host_nonce, m.nonce, wire::kNonce);
    c.challenge = challenge_;
    c.reason = why;
    uint8_t buf[28];
    send(wire::kChallenge, buf, c.encode(buf), 0, peer);
    return false;
  }
  challenge_ = fresh_challenge();  // each challenge welcomes one HELLO
  wire::Welcome w;
  std::memcpy(w.host_nonce, m.nonce, wire::kNonce);
  uint64_t s = 0;
  while (s == 0) {  // 0 is no session
    nonce(w.dcu_nonce);
    s = session_id(mac_.hmac(), m.nonce, w.dcu_nonce);
  }
  pending_ = s;
  win_pending_ = {};
  tx_seq_pending_ = 0;
  peer_pending_ = peer;
  std::memcpy(w.firmware, id_.firmware, 16);
  std::memcpy(w.robot_hash, id_.robot_hash, 32);
  w.rate_hz = static_cast<uint16_t>(c_.rate_hz < S(65535) ? c_.rate_hz : S(65535));
  w.telemetry_ticks = c_.telemetry_ticks;
  w.watchdog_ticks = static_cast<uint16_t>(c_.watchdog_steps);
  w.ring = kRing;
  w.history = kHistory;
  w.max_knots = kMaxChunk;
  w.speed = id_.speed;
  for (int i = 0; i < kLinks; ++i) w.l_min[i] = f32(c_.l_min[i]), w.l_max[i] = f32(c_.l_max[i]);
  w.soft_margin = f32(c_.soft_margin);
  w.v_limit = f32(c_.v_limit);
  w.v_nominal = f32(c_.v_nominal);
  w.start_tolerance = f32(c_.start_tolerance);
  w.turntable_min = f32(c_.turntable_min);
  w.turntable_max = f32(c_.turntable_max);
  w.status = status_word(status_);
  w.knot_ticks_min = c_.knot_ticks_min;
  w.knot_ticks_max = c_.knot_ticks_max;
  w.telemetry_seq = newest_;
  uint8_t buf[168];
  w.encode(buf);
  send(wire::kWelcome, buf, sizeof buf, pending_);
  ++n_.hellos;
  ++n_.accepted;  // (not the watchdog's: that counts a session's frames)
  last_type_ = wire::kHello;
  return true;
}

template <class S>
void Unit<S>::busy_ack(const wire::CommandMsg& m, uint64_t session) {
  // the interrupt's queue is full: answered at once, not applied; the host sends it again
  ++n_.busy;
  wire::AckMsg a;
  a.id = m.id, a.op = m.op, a.result = uint8_t(Result::busy), a.status = status_word(status_), a.tick = tick_;
  a.telemetry_seq = newest_;
  uint8_t buf[24];
  send(wire::kAck, buf, a.encode(buf), session);
}

template <class S>
void Unit<S>::push_hold() {
  if (!hold_) return;
  if (Request* r = req_.claim()) {
    r->kind = Request::hold;
    r->stale = false;
    r->id = 0;
    r->session = current_;
    req_.commit();
    hold_ = false;
  }
}

template <class S>
bool Unit<S>::push_command(const wire::CommandMsg& m, bool stale, uint64_t session) {
  Request* r = req_.claim();
  if (!r) {
    busy_ack(m, session);
    return false;
  }
  r->kind = Request::command;
  r->stale = stale;
  r->session = session;
  r->id = m.id;
  r->cmd.op = static_cast<Op>(m.op);
  r->cmd.knot_ticks = m.knot_ticks;
  r->cmd.program = m.program;
  r->cmd.value = S(m.value);
  req_.commit();
  return true;
}

template <class S>
void Unit<S>::handle(const wire::Header& h, const uint8_t* p) {
  switch (h.type) {
    case wire::kCommand: {
      wire::CommandMsg m;
      m.decode(p, h.length);
      if (m.id > last_id_) {
        if (push_command(m, false, current_)) {
          last_id_ = m.id, in_flight_ = true, have_last_ = false;
          std::memcpy(last_cmd_, p, sizeof last_cmd_);
          if (m.op == uint8_t(Op::release)) releasing_ = true;
        }
      } else if (m.id == last_id_ && m.id != 0 && same_command(last_cmd_, p)) {
        // a retransmission (the same command: its fields equal): applied once; answered again (STATE afresh).
        // The same id with another command is refused `stale`, below
        if (in_flight_) break;
        if (m.op == uint8_t(Op::state)) push_command(m, false, current_);
        else if (have_last_) respond(last_);
      } else {
        push_command(m, true, current_);
      }
      break;
    }
    case wire::kKnots: {
      wire::KnotsMsg k;
      k.decode(p, h.length);
      Request* r = pool_head_ - pool_tail_.load(std::memory_order_acquire) < kKnotFrames ? req_.claim() : nullptr;
      if (!r) {
        // the queue is full: answered at once, nothing looked at (next, tail and free 0: the main loop does
        // not know them); the host's retransmission sends it again
        ++n_.busy;
        wire::KnotsAck a;
        a.program = k.program, a.result = uint8_t(Result::busy), a.epoch = uint8_t(k.flags >> 8);
        uint8_t buf[16];
        send(wire::kKnotsAck, buf, a.encode(buf));
        break;
      }
      r->kind = Request::knot_chunk;
      r->stale = false;
      r->id = 0;
      r->session = current_;
      r->program = k.program;
      r->first = k.first;
      r->count = k.count;
      r->end = k.flags & wire::kKnotsEnd;
      r->splice = k.flags & wire::kKnotsSplice;
      r->epoch = uint8_t(k.flags >> 8);
      r->slot = uint8_t(pool_head_ % kKnotFrames);
      for (int j = 0; j < k.count; ++j)
        for (int i = 0; i < kLinks; ++i) knot_pool_[r->slot][j * kLinks + i] = S(k.knot(j, i));
      ++pool_head_;
      req_.commit();
      break;
    }
    case wire::kConfig: config_request(h, p); break;
    case wire::kResend: {
      wire::Resend r;
      r.decode(p, h.length);
      if (resend_n_ == kResends) {  // (answered in turn; one more than they hold is dropped, counted)
        ++n_.busy;
        break;
      }
      resends_[(resend_head_ + resend_n_++) % kResends] = {r.first, r.count};
      break;
    }
    default: break;  // HEARTBEAT: its arrival was the point
  }
}

template <class S>
void Unit<S>::config_request(const wire::Header& h, const uint8_t* p) {
  wire::ConfigMsg m;
  m.decode(p, h.length);
  // its id follows the commands': a retransmission (the same id and record) is answered again
  uint8_t digest[16];
  for (int i = 0; i < 16; ++i) digest[i] = m.record[record::kHashAt + i];
  wire::CommandMsg as;  // (the answer's fields, and the id's bookkeeping, as for a command)
  as.id = m.id, as.op = uint8_t(Op::configure);
  if (m.id == last_id_ && m.id != 0 && same_command(last_cmd_, digest)) {
    if (!in_flight_ && have_last_) respond(last_);
    return;
  }
  auto answer = [&](Result res) {
    wire::AckMsg a;
    a.id = m.id, a.op = uint8_t(Op::configure), a.result = uint8_t(res), a.status = status_word(status_), a.tick = tick_;
    a.telemetry_seq = newest_;
    uint8_t buf[24];
    send(wire::kAck, buf, a.encode(buf));
  };
  if (m.id <= last_id_) return answer(Result::stale);
  if (slot_busy_) {  // (one configuration at a time: the host sends it again)
    ++n_.busy;
    return answer(Result::busy);
  }
  // the record whole and every value in range before anything of it is used
  // (and at the board's rate: its timer ticks the core)
  if (record::decode(m.record, wire::kConfigRecord, slot_) != record::Check::ok || slot_.core.rate_hz != f32(c_.rate_hz)) {
    last_id_ = m.id;  // (answered: its id is spent)
    std::memcpy(last_cmd_, digest, sizeof last_cmd_);
    last_ = Response{};
    last_.kind = Response::ack, last_.session = current_, last_.id = m.id, last_.op = uint8_t(Op::configure);
    last_.result = uint8_t(Result::value), last_.status = status_, last_.tick = tick_, last_.sample_seq = newest_;
    have_last_ = true, in_flight_ = false;
    return answer(Result::value);
  }
  Request* r = req_.claim();
  if (!r) {
    ++n_.busy;
    return answer(Result::busy);
  }
  r->kind = Request::configure;
  r->stale = false;
  r->session = current_;
  r->id = m.id;
  r->cmd = Command<S>{};
  r->cmd.op = Op::configure;
  slot_busy_ = true;
  req_.commit();
  last_id_ = m.id, in_flight_ = true, have_last_ = false;
  std::memcpy(last_cmd_, digest, sizeof last_cmd_);
}

template <class S>
void Unit<S>::config_done(const Response& r) {
  slot_busy_ = false;
  if (r.result != uint8_t(Result::ok)) return;
  // the unit's now: WELCOME's values and robot, the EPOS's client, the record to keep
  c_ = slot_.core;
  // the EPOS's client started afresh only when its settings change (a running client's drive stays
  // where it is; a new one reads its state again before it commands it)
  const bool same_tt = epos_on_ && has_turntable_ == slot_.has_turntable && tt_.counts_per_rad == slot_.turntable.counts_per_rad &&
                       tt_.velocity_rpm_per_rad_s == slot_.turntable.velocity_rpm_per_rad_s &&
                       tt_.accel_rpm_s_per_rad_s2 == slot_.turntable.accel_rpm_s_per_rad_s2 &&
                       tt_.timeout_ticks == slot_.turntable.timeout_ticks && tt_.poll_ticks == slot_.turntable.poll_ticks;
  tt_ = slot_.turntable;
  tt_.require_homing = slot_.core.home_required;
  if (same_tt) epos_.set_require_homing(tt_.require_homing);  // (in place: its drive and its homing kept)
  has_turntable_ = slot_.has_turntable;
  for (int i = 0; i < 32; ++i) id_.robot_hash[i] = slot_.robot[i];
  const bool tt = epos_line_ && has_turntable_;
  if (tt && !same_tt) epos_.init(tt_);  // (checked with the record: record::decode)
  epos_on_ = tt;
  configured_ = true;
  record_new_ = true;
}

template <class S>
bool Unit<S>::respond(const Response& r) {
  uint8_t buf[132];
  const uint64_t session = r.session;
  auto send = [&](uint8_t type, const uint8_t* pl, size_t n) { return this->send(type, pl, n, session); };
  if (r.kind == Response::knots_ack) {
    wire::KnotsAck a;
    a.program = r.program, a.next = r.next, a.tail = r.tail, a.result = r.result;
    a.free = static_cast<uint16_t>(r.free);
    a.epoch = r.epoch;
    return send(wire::kKnotsAck, buf, a.encode(buf));
  }
  if (r.kind == Response::state && r.result == uint8_t(Result::ok)) {
    wire::StateMsg s;
    s.id = r.id, s.status = status_word(r.status), s.tick = r.tick, s.clock = r.clock;
    s.program = r.program, s.next = r.next, s.tail = r.tail, s.ring = r.ring, s.moves = r.moves;
    for (int i = 0; i < kLinks; ++i)
      s.measured[i] = f32(r.measured[i]), s.measured_mean[i] = f32(r.mean[i]), s.reference[i] = f32(r.reference[i]);
    s.turntable = f32(r.turntable), s.turntable_target = f32(r.turntable_target);
    s.telemetry_seq = r.sample_seq;
    s.accepted = n_.accepted, s.refused_crc = n_.crc, s.refused_mac = n_.mac, s.refused_replay = n_.replay;
    s.refused_malformed = n_.malformed, s.hellos = n_.hellos, s.challenges = n_.challenges, s.busy = n_.busy;
    return send(wire::kState, buf, s.encode(buf));
  }
  wire::AckMsg a;
  a.id = r.id, a.op = r.op, a.result = r.result, a.status = status_word(r.status), a.tick = r.tick;
  a.telemetry_seq = r.sample_seq;
  return send(wire::kAck, buf, a.encode(buf));
}

template <class S>
void Unit<S>::telemetry(const Sample<S>& s, bool resent) {
  wire::TelemetryMsg t;
  t.seq = s.seq, t.flags = resent ? 1 : 0, t.ring = s.ring, t.tick = s.tick, t.status = status_word(s.status);
  t.program = s.program, t.clock = s.clock, t.kappa = f32(s.kappa);
  for (int i = 0; i < kLinks; ++i) t.measured[i] = f32(s.measured[i]), t.reference[i] = f32(s.reference[i]), t.duty[i] = f32(s.duty[i]);
  t.turntable = f32(s.turntable), t.turntable_target = f32(s.turntable_target), t.moves = s.moves;
  uint8_t buf[96];
  send(wire::kTelemetry, buf, t.encode(buf));
}

template <class S>
void Unit<S>::poll() {
  if (epos_on_) poll_epos();
  // a takeover's hold, handed over as soon as there is room
  push_hold();
  // the interrupt's answers, while there is room to send them (they wait otherwise)
  while (const Response* r = resp_.front()) {
    // a configuration's answer: the unit's once the interrupt took it, whether or not its host is still there
    if (slot_busy_ && r->kind == Response::ack && r->op == uint8_t(Op::configure)) config_done(*r);
    // the takeover's hold, or a session that is gone: no one to answer
    if (r->kind == Response::internal || r->session == 0 || (r->session != current_ && r->session != pending_)) {
      resp_.pop();
      continue;
    }
    if (!tx_room()) break;
    // (the main loop's own answers, busy and a refused CONFIG, give the latest tick it knows: never before
    // one the interrupt gave)
    if (r->tick > tick_) tick_ = r->tick;
    if (r->session == current_ && r->id == last_id_ && r->kind != Response::knots_ack) last_ = *r, have_last_ = true, in_flight_ = false;
    respond(*r);
    // CLEAR: the turntable's faults are reset too (the drive's by its controlword)
    if (epos_on_ && r->kind == Response::ack && r->op == uint8_t(Op::clear) && r->result == uint8_t(Result::ok)) epos_.reset_fault();
    // a released session is over once its answer is sent
    if (r->session == current_ && r->kind == Response::ack && r->op == uint8_t(Op::release)) {
      if (r->result == uint8_t(Result::ok)) {
        released_ = current_, win_released_ = win_, tx_seq_released_ = tx_seq_, peer_released_ = peer_;
        release_ack_ = *r;
        current_ = 0;
      }
      releasing_ = false;
    }
    resp_.pop();
  }
  // telemetry: kept for RESEND, sent while a session is current
  while (const Sample<S>* s = samples_.front()) {
    history_[s->seq % kHistory] = *s;
    newest_ = s->seq;
    status_ = s->status;
    if (s->tick > tick_) tick_ = s->tick;
    if (current_) telemetry(*s, false);
    samples_.pop();
  }
  // RESEND, in the order they came: the samples still held, and one GONE for each run of those that are not
  if (!current_) resend_n_ = 0;
  while (resend_n_ > 0 && tx_room()) {
    Ask& a = resends_[resend_head_];
    if (a.count == 0) {
      resend_head_ = (resend_head_ + 1) % kResends, --resend_n_;
      continue;
    }
    const uint32_t q = a.first;
    const bool held = q >= 1 && q <= newest_ && newest_ - q < kHistory && history_[q % kHistory].seq == q;
    if (held) {
      telemetry(history_[q % kHistory], true);
      ++a.first, --a.count;
      continue;
    }
    uint32_t run = 0;
    while (run < a.count) {
      const uint32_t x = a.first + run;
      if (x >= 1 && x <= newest_ && newest_ - x < kHistory && history_[x % kHistory].seq == x) break;
      ++run;
    }
    wire::Gone g;
    g.first = a.first, g.count = run;
    g.oldest = newest_ >= kHistory ? newest_ - kHistory + 1 : 1;
    uint8_t buf[12];
    send(wire::kGone, buf, g.encode(buf));
    a.first += run, a.count -= run;
  }
}

template <class S>
void Unit<S>::poll_epos() {
  // the core's wishes as the interrupt last published them, and the client's clock: the control ticks
  // since the last pass (a main loop late by more than a few is not made up: the timeouts only stretch)
  const uint32_t t = ticks_.load(std::memory_order_acquire);
  if (t == 0) return;  // nothing published yet
  // a HOME the core took: given to the client once (its values were published before the count)
  const uint32_t home = tt_home_.load(std::memory_order_acquire);
  const bool wish = tt_homing_.load(std::memory_order_acquire);
  if (home != home_taken_ && !wish) {
    // taken and already let go (a STOP in the tick after it): never started, reported aborted
    home_refused_ = true;
    home_taken_ = home;
  } else if (home != home_taken_) {
    epos::Homing h;
    h.method = static_cast<epos::HomingMethod>(int8_t(tt_home_method_.load(std::memory_order_relaxed)));
    h.switch_speed = float(c_.home_switch_speed), h.zero_speed = float(c_.home_zero_speed);
    // (on the current position nothing moves: a record without the speeds, version 1's, still homes; the
    // client takes none of 0)
    if (h.method == epos::HomingMethod::actual_position) {
      if (!(h.switch_speed > 0)) h.switch_speed = float(c_.turntable_velocity);
      if (!(h.zero_speed > 0)) h.zero_speed = float(c_.turntable_velocity);
    }
    h.acceleration = float(c_.turntable_acceleration);
    h.home_offset = from_bits(tt_home_offset_.load(std::memory_order_relaxed));
    h.timeout_ticks = tt_home_timeout_.load(std::memory_order_relaxed);
    home_refused_ = !epos_.home(h);
    home_taken_ = home;
  }
  // the core's halt; and while the core waits for a homing the client is not (or no longer) doing, a
  // halt too: the target the core gives then is not one it means
  bool halt = tt_halt_.load(std::memory_order_acquire);
  if (wish && epos_.homing_state() != epos::HomingState::homing) halt = true;
  // the core let the homing go (STOP, RELEASE, a fault): the client's ends now, started or not
  if (!wish && home == home_taken_ && epos_.homing_state() == epos::HomingState::homing) epos_.cancel_homing();
  epos_.command(from_bits(tt_target_.load(std::memory_order_relaxed)), from_bits(tt_velocity_.load(std::memory_order_relaxed)),
                from_bits(tt_acceleration_.load(std::memory_order_relaxed)), halt);
  for (int k = 0; k < 4 && epos_ticks_ != t; ++k) epos_.tick(), ++epos_ticks_;
  epos_ticks_ = t;
  tt_angle_.store(bits(epos_.angle()), std::memory_order_relaxed);
  tt_fault_.store(epos_.fault(), std::memory_order_release);
  // the homing's state before the HOME it belongs to (the interrupt reads them the other way round)
  tt_homing_state_.store(home_refused_ ? uint32_t(Homing::aborted) : homing_code(epos_.homing_state()), std::memory_order_relaxed);
  tt_home_taken_.store(home_taken_, std::memory_order_release);
}

template <class S>
void Unit<S>::tick(Inputs<S> in, Outputs<S>& out) {
  in.host_counter = accepted_.load(std::memory_order_acquire);
  if (epos_on_) {
    in.turntable_fault = tt_fault_.load(std::memory_order_acquire);
    in.turntable_angle = S(from_bits(tt_angle_.load(std::memory_order_relaxed)));
    in.turntable_home_taken = tt_home_taken_.load(std::memory_order_acquire);
    in.turntable_homing = uint8_t(tt_homing_state_.load(std::memory_order_relaxed));
  }
  // one request a tick, and a chunk of knots a few knots a tick, but none on a tick that makes a
  // telemetry sample: the interrupt's work stays bounded
  const Request* r = core_.sample_due() ? nullptr : req_.front();
  Response* a = r ? resp_.claim() : nullptr;  // (no room for the answer: next tick)
  if (a) {
    Result res = Result::ok;
    bool finished = true, state = false;
    uint64_t at = 0;
    if (r->kind == Request::hold) {
      Command<S> hold;
      hold.op = Op::hold;
      res = core_.command(hold);
    } else if (r->kind == Request::knot_chunk) {
      bool done = false;
      if (!chunk_open_) res = core_.take_knots(r->program, r->first, knot_pool_[r->slot], r->count, r->end, &done, r->epoch, r->splice);
      if (res == Result::ok && !done) res = core_.feed_knots(kKnotsPerTick, &done);
      chunk_open_ = res == Result::ok && !done;
      finished = !chunk_open_;
    } else if (r->stale) {
      res = Result::stale;
    } else if (r->kind == Request::configure) {
      res = core_.reconfigure(slot_.core);
      at = core_.tick();
    } else {
      const bool start = r->cmd.op == Op::start;
      res = core_.command(r->cmd);
      state = r->cmd.op == Op::state && res == Result::ok;
      at = core_.tick() + (start && res == Result::ok ? 1 : 0);
    }
    if (finished) {
      *a = Response{};
      a->kind = r->kind == Request::knot_chunk ? Response::knots_ack : r->kind == Request::hold ? Response::internal
              : state ? Response::state : Response::ack;
      a->session = r->session;
      a->id = r->id;
      a->op = uint8_t(r->cmd.op);
      a->result = uint8_t(res);
      a->status = core_.status();
      a->tick = at ? at : core_.tick();
      a->clock = core_.clock();
      a->program = r->kind == Request::knot_chunk ? r->program : core_.program();
      a->next = core_.next_knot();
      a->tail = core_.tail_knot();
      a->free = core_.ring_free();
      a->ring = static_cast<uint16_t>(core_.ring_fill());
      a->moves = core_.moves();
      a->epoch = core_.epoch();
      a->sample_seq = core_.sample_seq();
      if (state) core_.measured_mean(a->mean);
      for (int i = 0; i < kLinks; ++i) a->measured[i] = core_.measured()[i], a->reference[i] = core_.reference()[i];
      a->turntable = core_.turntable_angle();
      a->turntable_target = core_.turntable_target();
      resp_.commit();
      if (r->kind == Request::knot_chunk) pool_tail_.store(pool_tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
      req_.pop();
    }
  }
  core_.step(in, out);
  if (out.sample_ready) samples_.push(out.sample);  // full only if the main loop stalled: a gap RESEND reports
  if (epos_on_) {
    tt_target_.store(bits(f32(out.turntable_target)), std::memory_order_relaxed);
    tt_velocity_.store(bits(f32(out.turntable_velocity)), std::memory_order_relaxed);
    tt_acceleration_.store(bits(f32(out.turntable_acceleration)), std::memory_order_relaxed);
    tt_home_method_.store(out.home_method, std::memory_order_relaxed);
    tt_home_timeout_.store(out.home_timeout_ticks, std::memory_order_relaxed);
    tt_home_offset_.store(bits(f32(out.home_offset)), std::memory_order_relaxed);
    tt_homing_.store(out.turntable_homing, std::memory_order_relaxed);
    tt_halt_.store(out.turntable_halt, std::memory_order_release);
    tt_home_.store(out.turntable_home, std::memory_order_release);
    ticks_.store(ticks_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }
}

template class Unit<float>;  // (the configuration's record is in float: the unit too)

}  // namespace dcu
