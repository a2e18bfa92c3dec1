// The host's side of the protocol: see session.hpp and docs/protocol.md.
#include "host/session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace host {

namespace w = dcu::wire;

SodiumMac::SodiumMac(const uint8_t key[w::kKeySize]) {
  if (sodium_init() < 0) throw std::runtime_error("libsodium cannot start here");
  crypto_auth_hmacsha256_init(&keyed_, key, w::kKeySize);
}

void SodiumMac::tag16(const uint8_t* msg, size_t n, uint8_t out[w::kTag]) const {
  crypto_auth_hmacsha256_state st = keyed_;
  uint8_t full[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_update(&st, msg, n);
  crypto_auth_hmacsha256_final(&st, full);
  std::memcpy(out, full, w::kTag);
}

bool SodiumMac::verify16(const uint8_t* msg, size_t n, const uint8_t tag[w::kTag]) const {
  uint8_t t[w::kTag];
  tag16(msg, n, t);
  return sodium_memcmp(t, tag, w::kTag) == 0;
}

uint64_t SodiumMac::session_id(const uint8_t hn[w::kNonce], const uint8_t dn[w::kNonce]) const {
  crypto_auth_hmacsha256_state st = keyed_;
  static const char label[] = "tripod session";
  crypto_auth_hmacsha256_update(&st, reinterpret_cast<const uint8_t*>(label), sizeof label - 1);
  crypto_auth_hmacsha256_update(&st, hn, w::kNonce);
  crypto_auth_hmacsha256_update(&st, dn, w::kNonce);
  uint8_t full[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_final(&st, full);
  return w::get64(full);
}

Session::Session(const uint8_t key[w::kKeySize], SessionOptions o) : mac_(key), o_(o) {}

void Session::send(uint8_t type, const uint8_t* payload, size_t n) {
  w::Header h;
  h.type = type;
  h.session = type == w::kHello ? 0 : session_;
  h.seq = type == w::kHello ? 0 : ++tx_seq_;
  std::vector<uint8_t> f(w::kOverhead + n);
  w::seal(mac_, h, payload, n, f.data());
  if (log) log->push_back({true, f});
  out_.push_back(std::move(f));
  ++n_.sent;
}

size_t Session::next_frame(uint8_t* out) {
  if (out_.empty()) return 0;
  const size_t n = out_.front().size();
  std::memcpy(out, out_.front().data(), n);
  out_.pop_front();
  return n;
}

void Session::send_hello(double now) {
  randombytes_buf(nonce_, sizeof nonce_);  // a fresh nonce each HELLO: only the latest one's answers count
  w::Hello m;
  std::memcpy(m.nonce, nonce_, sizeof nonce_);
  m.challenge = challenge_;
  challenge_sent_ = challenge_;
  uint8_t p[32];
  m.encode(p);
  send(w::kHello, p, sizeof p);
  hello_at_ = now;
}

void Session::connect(double now) {
  state_ = State::connecting;
  failure_.reset();
  connect_at_ = now;
  last_tx_ = now;
  send_hello(now);
}

void Session::lose(tripod::Error::Code code, const std::string& why) {
  if (state_ == State::ready) state_ = State::lost;
  else state_ = State::failed;
  failure_ = tripod::Error{code, why};
}

uint32_t Session::command(dcu::Op op, uint32_t program, uint16_t knot_ticks, float value) {
  Pending p;
  p.id = ++next_id_;
  p.m.id = p.id;
  p.m.op = uint8_t(op);
  p.m.program = program;
  p.m.knot_ticks = knot_ticks;
  p.m.value = value;
  queue_.push_back(p);
  return p.id;
}

uint32_t Session::configure(const uint8_t record[w::kConfigRecord]) {
  Pending p;
  p.id = ++next_id_;
  p.m.id = p.id;
  p.m.op = uint8_t(dcu::Op::configure);
  p.config.assign(record, record + w::kConfigRecord);
  queue_.push_back(p);
  return p.id;
}

const Reply* Session::reply(uint32_t id) const {
  auto it = replies_.find(id);
  return it == replies_.end() ? nullptr : &it->second;
}

void Session::send_command() {
  const Pending& c = queue_.front();
  if (!c.config.empty()) {
    uint8_t p[w::kConfigPayload];
    w::ConfigMsg m;
    m.id = c.id;
    send(w::kConfig, p, m.encode(p, c.config.data()));
    return;
  }
  uint8_t p[16];
  c.m.encode(p);
  send(w::kCommand, p, sizeof p);
}

void Session::stream(uint32_t program, const Program& pr) {
  program_ = program;
  knots_.clear();
  for (const auto& k : pr.knots) knots_.push_back({float(k[0]), float(k[1]), float(k[2]), float(k[3])});
  knot_ticks_ = pr.knot_ticks;
  open_ = false;
  sent_ = acked_ = tail_ = 0;
  rewound_to_ = UINT32_MAX, rewound_at_ = -1;
  knots_refused_.reset();
  progress_at_ = last_tx_;
  epoch_ = splice_epoch_ = 0;
  splice_state_ = Splice::none;
  splice_refusal_.reset();
  replaced_.clear();
}

tripod::Outcome<void> Session::splice(uint32_t first, const std::vector<std::array<double, 4>>& knots) {
  // (within the knots the DCU has confirmed taking: a splice beyond its head would wait for knots that
  // are no longer sent)
  const auto refuse = [](const std::string& why) { return tripod::Error{tripod::Error::Code::refused, "splice: " + why}; };
  if (!program_ || knots_refused_) return refuse(program_ ? "the DCU refused the program's knots" : "no program streamed");
  if (knots.empty()) return refuse("no knots");
  if (splice_state_ == Splice::pending) return refuse("the last splice is not yet answered");
  if (first == 0 || first > acked_ || first > knots_.size())
    return refuse("knot " + std::to_string(first) + " is not within the " + std::to_string(acked_) + " the DCU has taken");
  replaced_.assign(knots_.begin() + first, knots_.end());
  replaced_open_ = open_;
  knots_.resize(first);
  for (const auto& k : knots) knots_.push_back({float(k[0]), float(k[1]), float(k[2]), float(k[3])});
  open_ = false;
  splice_first_ = first;
  splice_epoch_ = epoch_ == 255 ? 1 : uint8_t(epoch_ + 1);
  splice_state_ = Splice::pending;
  splice_refusal_.reset();
  sent_ = first;
  acked_ = std::min(acked_, first);
  tail_ = std::min(tail_, first);
  progress_at_ = -1e300;  // (sent at once)
  return {};
}

void Session::stream_open(uint32_t program, uint16_t knot_ticks) {
  Program none;
  none.knot_ticks = knot_ticks;
  stream(program, none);
  open_ = true;
}

void Session::append(const std::array<double, 4>& k) { knots_.push_back({float(k[0]), float(k[1]), float(k[2]), float(k[3])}); }

void Session::close_stream() {
  if (!open_) return;
  open_ = false;
  // the move's end rides on a knot not yet sent: the last one again, where it was sent already
  if (!knots_.empty() && sent_ >= knots_.size()) knots_.push_back(knots_.back());
}

void Session::send_knots(double now) {
  if (!program_ || knots_refused_ || knots_.empty()) return;
  // go-back-N: knots unconfirmed too long are sent again from the DCU's next. Too long: the retransmit
  // time past what the DCU needs to take the knots in flight (w::kKnotsPerTick a tick, none on a
  // telemetry tick), so that a slow line or a full window is not mistaken for a loss
  const double per_knot = welcome_.rate_hz ? 1.0 / (w::kKnotsPerTick * welcome_.rate_hz) *
                                                 (welcome_.telemetry_ticks > 1 ? double(welcome_.telemetry_ticks) / (welcome_.telemetry_ticks - 1) : 2.0)
                                           : 0.0;
  if (sent_ > acked_ && dcu_time(now) - dcu_time(progress_at_) >= o_.retransmit + per_knot * double(sent_ - acked_)) {
    sent_ = acked_;
    progress_at_ = now;
    ++n_.knots_resent;
  }
  const uint32_t ring = welcome_.ring ? welcome_.ring : dcu::kRing;
  if (splice_state_ == Splice::pending) {
    // the splice alone, again until it is answered
    if (sent_ > splice_first_) return;
    const uint32_t n = std::min<uint32_t>(w::kMaxKnots, uint32_t(knots_.size()) - splice_first_);
    w::KnotsMsg k;
    k.program = program_;
    k.first = splice_first_;
    k.count = uint16_t(n);
    k.flags = uint16_t((splice_first_ + n == knots_.size() ? w::kKnotsEnd : 0) | w::kKnotsSplice | (splice_epoch_ << 8));
    uint8_t p[w::kMaxPayload];
    const size_t len = k.encode(p, knots_[splice_first_].data());
    progress_at_ = now;
    send(w::kKnots, p, len);
    sent_ = splice_first_ + n;
    return;
  }
  while (sent_ < knots_.size()) {
    const uint32_t n = std::min<uint32_t>(w::kMaxKnots, uint32_t(knots_.size()) - sent_);
    if (sent_ + n > tail_ + ring || sent_ >= acked_ + 4 * w::kMaxKnots) break;
    w::KnotsMsg k;
    k.program = program_;
    k.first = sent_;
    k.count = uint16_t(n);
    k.flags = uint16_t((!open_ && sent_ + n == knots_.size() ? w::kKnotsEnd : 0) | (epoch_ << 8));
    uint8_t p[w::kMaxPayload];
    const size_t len = k.encode(p, knots_[sent_].data());
    if (sent_ == acked_) progress_at_ = now;  // (the timer runs from the first knots in flight)
    send(w::kKnots, p, len);
    sent_ += n;
  }
}

void Session::forget(uint32_t before) {
  telemetry_.erase(telemetry_.begin(), telemetry_.lower_bound(before));
  recovered_.erase(recovered_.begin(), recovered_.lower_bound(before));
  gone_.erase(gone_.begin(), gone_.lower_bound(before));
  if (want_from_ && want_from_ < before) want_from_ = before;
}

std::vector<uint32_t> Session::missing() const {
  std::vector<uint32_t> m;
  for (uint32_t s = want_from_; want_from_ && s <= want_to_; ++s)
    if (!telemetry_.count(s) && !gone_.count(s)) m.push_back(s);
  return m;
}

void Session::poll(double now) {
  if (state_ == State::connecting) {
    if (now - connect_at_ >= o_.connect_timeout) {
      lose(tripod::Error::Code::link, "no WELCOME from the DCU: nothing there, or it does not have this key");
      return;
    }
    if (now - hello_at_ >= o_.hello_retry) send_hello(now);
    return;
  }
  if (state_ != State::ready) return;
  const double t = dcu_time(now);
  if (!o_.observe && t - dcu_time(last_rx_) > o_.link_lost) {
    std::string why = "no frame from the DCU for " + std::to_string(int(o_.link_lost * 1000)) + " ms of its time";
    if (pace_short()) {
      char b[160];
      std::snprintf(b, sizeof b, " (its clock ran at %.3g of the wall clock's, not the %.3g its WELCOME announced)", *pace(), speed_);
      why += b;
    }
    lose(tripod::Error::Code::link, why);
    return;
  }
  // commands, one at a time
  if (!queue_.empty()) {
    if (cmd_sent_at_ < 0) {
      send_command();
      cmd_sent_at_ = now;
      cmd_tries_ = 0;
    } else if (t - dcu_time(cmd_sent_at_) >= o_.retransmit) {
      if (++cmd_tries_ > o_.max_retries) {
        lose(tripod::Error::Code::link, std::string("the DCU did not answer ") + dcu::op_name(dcu::Op(queue_.front().m.op)));
        return;
      }
      send_command();
      cmd_sent_at_ = now;
      ++n_.retransmitted;
    }
  }
  send_knots(now);
  // telemetry missed: ask again, one run of at most 64 at a time
  if (resend_at_ < 0 || t - dcu_time(resend_at_) >= o_.resend_every) {
    const auto m = missing();
    if (!m.empty()) {
      uint32_t run = 1;
      while (run < m.size() && run < uint32_t(w::kMaxResend) && m[run] == m[0] + run) ++run;
      w::Resend r;
      r.first = m[0];
      r.count = uint16_t(run);
      uint8_t p[8];
      r.encode(p);
      send(w::kResend, p, sizeof p);
      resend_at_ = now;
      ++n_.resend_requests;
    }
  }
  if (!out_.empty()) last_tx_ = now;
  if (!o_.observe && t - dcu_time(last_tx_) >= o_.heartbeat) {
    send(w::kHeartbeat, nullptr, 0);
    last_tx_ = now;
  }
}

void Session::clocked(uint64_t tick, double now) {
  if (!clock_first_) clock_first_ = Clocked{tick, now};
  clock_last_ = Clocked{tick, now};
}

std::optional<double> Session::pace() const {
  if (!clock_first_ || welcome_.rate_hz == 0) return std::nullopt;  // (the latest is set with the first)
  const double wall = clock_last_->at - clock_first_->at;
  if (!(wall >= 1.0)) return std::nullopt;
  // (as doubles: a sample overtaken on the way may be older than the first; ticks stay below 2^53)
  return (double(clock_last_->tick) - double(clock_first_->tick)) / welcome_.rate_hz / wall;
}

void Session::on_frame(const uint8_t* f, size_t n, double now) {
  if (log) log->push_back({false, std::vector<uint8_t>(f, f + n)});
  w::Header h;
  switch (w::open(mac_, f, n, false, h)) {
    case w::Refusal::none: break;
    case w::Refusal::malformed: ++n_.malformed; return;
    case w::Refusal::crc: ++n_.crc; return;
    case w::Refusal::mac: ++n_.mac; return;
    case w::Refusal::replay: ++n_.replay; return;
  }
  const uint8_t* p = f + w::kHeader;
  if (h.type == w::kChallenge) {
    on_challenge(h, p, now);
    return;
  }
  if (h.type == w::kWelcome) {
    on_welcome(h, p, now);
    return;
  }
  if (state_ != State::ready || h.session != session_ || !win_.fresh(h.seq)) {
    ++n_.replay;
    return;
  }
  bool ok = false;  // the payload decoded (its effects, if any, taken by the frame's type)
  switch (h.type) {
    case w::kAck:
    case w::kState: ok = on_reply(h, p); break;
    case w::kKnotsAck: ok = on_knots_ack(h, p, now); break;
    case w::kTelemetry: ok = on_telemetry(h, p, now); break;
    case w::kGone: ok = on_gone(h, p); break;
    default: break;
  }
  if (!ok) {
    ++n_.malformed;
    return;
  }
  win_.accept(h.seq);
  last_rx_ = now;
  ++n_.accepted;
}

void Session::on_challenge(const w::Header& h, const uint8_t* p, double now) {
  w::Challenge c;
  if (!c.decode(p, h.length)) {
    ++n_.malformed;
    return;
  }
  // an answer to this HELLO (its nonce), outside any session
  if (state_ != State::connecting || std::memcmp(c.host_nonce, nonce_, sizeof nonce_) != 0 || h.session != 0 || h.seq != 0) {
    ++n_.replay;
    return;
  }
  ++n_.accepted;
  if (c.reason == w::kOtherVersion) {
    lose(tripod::Error::Code::refused, "the DCU speaks protocol " + std::to_string(c.major) + "." + std::to_string(c.minor) + ", this host " +
         std::to_string(w::kVersion) + "." + std::to_string(w::kMinor));
    return;
  }
  if (c.reason != w::kChallenged) {
    lose(tripod::Error::Code::refused, "the DCU refused the HELLO (reason " + std::to_string(c.reason) + ")");
    return;
  }
  // HELLO again at once with the DCU's challenge; a challenge already tried waits for the retry timer
  // (another host took the one we had: the DCU draws a new one for each WELCOME)
  challenge_ = c.challenge;
  if (challenge_ != challenge_sent_) send_hello(now);
}

void Session::on_welcome(const w::Header& h, const uint8_t* p, double now) {
  w::Welcome m;
  if (!m.decode(p, h.length)) {
    ++n_.malformed;
    return;
  }
  // an answer to this HELLO (not a recorded one), in the session both nonces give
  if (state_ != State::connecting || std::memcmp(m.host_nonce, nonce_, sizeof nonce_) != 0 ||
      h.session != mac_.session_id(nonce_, m.dcu_nonce) || h.seq != 1) {
    ++n_.replay;
    return;
  }
  if (m.major != w::kVersion) {
    ++n_.accepted;
    lose(tripod::Error::Code::refused, "the DCU speaks protocol " + std::to_string(m.major) + "." + std::to_string(m.minor) + ", this host " +
         std::to_string(w::kVersion) + "." + std::to_string(w::kMinor));
    return;
  }
  if (!(m.speed > 0 && m.speed <= 1000) || m.rate_hz == 0 || m.telemetry_ticks == 0 || m.ring == 0) {
    ++n_.malformed;
    lose(tripod::Error::Code::refused, "the DCU's WELCOME is not one a DCU could send");
    return;
  }
  if (o_.robot_hash && std::memcmp(o_.robot_hash->data(), m.robot_hash, 32) != 0) {
    welcome_ = m;
    lose(tripod::Error::Code::refused, "the DCU is configured for another robot");
    return;
  }
  welcome_ = m;
  speed_ = m.speed;
  session_ = h.session;
  win_ = {};
  win_.accept(h.seq);
  tx_seq_ = 0;
  state_ = State::ready;
  last_rx_ = now;
  ++n_.accepted;
  if (!o_.observe) send(w::kHeartbeat, nullptr, 0);  // the DCU makes the session current at our first frame in it
  last_tx_ = now;
}

// the answer to a command: the queue's next one is sent once this one is answered
void Session::answered(uint32_t id, const Reply& r) {
  if (r.type == w::kAck && r.ack.result == uint8_t(dcu::Result::busy)) {
    // not taken (the DCU's queue was full): sent again when the retransmission time is up
    ++n_.busy;
    return;
  }
  if (!queue_.empty() && queue_.front().id == id) {
    queue_.pop_front();
    cmd_sent_at_ = -1;
  }
  replies_[id] = r;
}

bool Session::on_reply(const w::Header& h, const uint8_t* p) {
  Reply r;
  r.type = h.type;
  const bool ok = h.type == w::kAck ? r.ack.decode(p, h.length) : r.state.decode(p, h.length);
  if (!ok) return false;
  answered(h.type == w::kAck ? r.ack.id : r.state.id, r);
  if (h.type == w::kState) last_state_ = r.state;
  return true;
}

bool Session::on_knots_ack(const w::Header& h, const uint8_t* p, double now) {
  w::KnotsAck a;
  if (!a.decode(p, h.length)) return false;
  if (a.program != program_) return true;
  if (a.result == uint8_t(dcu::Result::busy)) {
    // not looked at (the DCU's queue was full; its next, tail and free are 0): the retransmission
    // timer sends it again
    ++n_.busy;
    return true;
  }
  if (splice_state_ == Splice::pending) {
    on_splice_answer(a, now);
    return true;  // (an answer to knots sent before the splice: nothing to take from it)
  }
  if (a.epoch != epoch_) return true;  // (an answer from before the last splice)
  if (a.next > acked_) acked_ = std::min<uint32_t>(a.next, uint32_t(knots_.size())), progress_at_ = now;
  sent_ = std::max(sent_, acked_);  // a late answer to knots sent before a rewind: taken, not to send again
  tail_ = std::max(tail_, std::min(a.tail, acked_));
  const auto res = dcu::Result(a.result);
  // full or gap: back to the DCU's next. The chunks already behind a lost one each answer gap with
  // the same next: one rewind serves them all, unless the retransmit time has passed since
  if (res == dcu::Result::full || res == dcu::Result::gap) {
    if (a.next != rewound_to_ || dcu_time(now) - dcu_time(rewound_at_) >= o_.retransmit) {
      sent_ = std::max(acked_, std::min(sent_, a.next));
      rewound_to_ = a.next, rewound_at_ = now;
      ++n_.knots_rewound;
    }
  } else if (res != dcu::Result::ok) {
    knots_refused_ = res;
  }
  return true;
}

void Session::on_splice_answer(const w::KnotsAck& a, double now) {
  const auto res = dcu::Result(a.result);
  if (a.epoch == splice_epoch_ && res == dcu::Result::ok) {
    // taken: the stream goes on from the DCU's next in the new epoch
    epoch_ = splice_epoch_;
    splice_state_ = Splice::taken;
    replaced_.clear();
    acked_ = std::min<uint32_t>(a.next, uint32_t(knots_.size())), progress_at_ = now;
    sent_ = acked_;
    tail_ = std::min(a.tail, acked_);
  } else if (a.epoch == epoch_ && res != dcu::Result::ok && res != dcu::Result::gap && res != dcu::Result::full &&
             res != dcu::Result::stale) {
    // refused (late: the clock was there): the knots as they were, streamed on from the DCU's next
    splice_state_ = Splice::refused;
    splice_refusal_ = res;
    knots_.resize(splice_first_);
    knots_.insert(knots_.end(), replaced_.begin(), replaced_.end());
    replaced_.clear();
    open_ = replaced_open_;
    acked_ = std::min<uint32_t>(a.next, uint32_t(knots_.size())), progress_at_ = now;
    sent_ = acked_;
    tail_ = std::max(tail_, std::min(a.tail, acked_));
  }
}

bool Session::on_telemetry(const w::Header& h, const uint8_t* p, double now) {
  w::TelemetryMsg m;
  if (!m.decode(p, h.length)) return false;
  if (!telemetry_.count(m.seq)) {
    telemetry_[m.seq] = m;
    if (m.flags & 1) recovered_.insert(m.seq);
    if (on_sample) on_sample(m, m.flags & 1);
  }
  if (!(m.flags & 1)) clocked(m.tick, now);
  if (!latest_ || m.seq > latest_->seq) latest_ = m;
  if (want_from_ && m.seq > want_to_) want_to_ = m.seq;
  // the clock's knot: the ring's room as the DCU runs, should its KNOTS_ACKs be lost
  if (m.program == program_ && program_ && knot_ticks_ > 0)
    tail_ = std::max(tail_, std::min<uint32_t>(uint32_t(m.clock / (uint64_t(dcu::kClockUnit) * knot_ticks_)), acked_));
  return true;
}

bool Session::on_gone(const w::Header& h, const uint8_t* p) {
  w::Gone g;
  if (!g.decode(p, h.length)) return false;
  for (uint32_t k = 0; k < std::min<uint32_t>(g.count, w::kMaxResend); ++k) gone_.insert(g.first + k);
  return true;
}

}  // namespace host
