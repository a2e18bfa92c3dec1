// Appendix A of docs/protocol.md, the test vectors: one whole session of protocol 1.2 under a published
// test key, frame by frame, made by the project's own code (the DCU's unit on the simulated machine,
// the host's frames sealed by hand with fixed nonces), and the robot hash of config/paper.yaml.
//
//   protocol_vectors --write docs/protocol-vectors.md    writes the appendix
//   protocol_vectors --check docs/protocol-vectors.md    exit 1 unless the file is what this makes
//
// Every vector is deterministic: the key, the host's nonces, the DCU's entropy and the simulator's seed
// are fixed, and the unit draws its nonces and challenges from them.
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "dcu/unit.hpp"
#include "dcu/wire.hpp"
#include "host/link.hpp"
#include "host/dcu_config.hpp"
#include "sim/virtual_dcu.hpp"
#include "tripod/io/robot_file.hpp"

namespace w = dcu::wire;

namespace {

std::string hex(const uint8_t* p, size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) s += d[p[i] >> 4], s += d[p[i] & 15];
  return s;
}
std::string hex(const std::vector<uint8_t>& v) { return hex(v.data(), v.size()); }
std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char b[512];
  va_list a;
  va_start(a, f);
  std::vsnprintf(b, sizeof b, f, a);
  va_end(a);
  return b;
}
std::string f32(float v) { return fmt("%.9g", double(v)); }

const char* result(uint8_t r) { return dcu::result_name(dcu::Result(r)); }

// the decoded fields of a payload, one "field NAME VALUE" line each (the main ones: the appendix's
// reader checks these; the bytes hold the rest)
std::vector<std::string> fields(uint8_t type, const uint8_t* p, size_t n) {
  std::vector<std::string> f;
  auto add = [&](const std::string& k, const std::string& v) { f.push_back("field " + k + " " + v); };
  switch (type) {
    case w::kHello: {
      w::Hello m;
      if (!m.decode(p, n)) break;
      add("nonce", hex(m.nonce, 16)), add("challenge", fmt("0x%016llx", (unsigned long long)m.challenge));
      add("major", std::to_string(m.major)), add("minor", std::to_string(m.minor));
      break;
    }
    case w::kChallenge: {
      w::Challenge m;
      if (!m.decode(p, n)) break;
      add("nonce", hex(m.host_nonce, 16)), add("challenge", fmt("0x%016llx", (unsigned long long)m.challenge));
      add("reason", std::to_string(m.reason)), add("major", std::to_string(m.major)), add("minor", std::to_string(m.minor));
      break;
    }
    case w::kWelcome: {
      w::Welcome m;
      if (!m.decode(p, n)) break;
      add("nonce", hex(m.host_nonce, 16)), add("dcu_nonce", hex(m.dcu_nonce, 16));
      add("major", std::to_string(m.major)), add("minor", std::to_string(m.minor)), add("firmware", m.firmware);
      add("robot_hash", hex(m.robot_hash, 32)), add("rate_hz", std::to_string(m.rate_hz));
      add("telemetry_ticks", std::to_string(m.telemetry_ticks)), add("watchdog_ticks", std::to_string(m.watchdog_ticks));
      add("ring", std::to_string(m.ring)), add("history", std::to_string(m.history)), add("max_knots", std::to_string(m.max_knots));
      add("status", fmt("0x%08x", m.status));
      break;
    }
    case w::kCommand: {
      w::CommandMsg m;
      if (!m.decode(p, n)) break;
      add("id", std::to_string(m.id)), add("op", fmt("%u %s", m.op, dcu::op_name(dcu::Op(m.op))));
      add("knot_ticks", std::to_string(m.knot_ticks)), add("program", std::to_string(m.program)), add("value", f32(m.value));
      break;
    }
    case w::kKnots: {
      w::KnotsMsg m;
      if (!m.decode(p, n)) break;
      add("program", std::to_string(m.program)), add("first", std::to_string(m.first)), add("count", std::to_string(m.count));
      add("flags", fmt("0x%04x", m.flags));
      for (int k = 0; k < m.count; ++k)
        add(fmt("knot%d", k), f32(m.knot(k, 0)) + "," + f32(m.knot(k, 1)) + "," + f32(m.knot(k, 2)) + "," + f32(m.knot(k, 3)));
      break;
    }
    case w::kResend: {
      w::Resend m;
      if (!m.decode(p, n)) break;
      add("first", std::to_string(m.first)), add("count", std::to_string(m.count));
      break;
    }
    case w::kAck: {
      w::AckMsg m;
      if (!m.decode(p, n)) break;
      add("id", std::to_string(m.id)), add("op", fmt("%u %s", m.op, dcu::op_name(dcu::Op(m.op))));
      add("result", fmt("%u %s", m.result, result(m.result))), add("status", fmt("0x%08x", m.status));
      add("telemetry_seq", std::to_string(m.telemetry_seq)), add("tick", std::to_string(m.tick));
      break;
    }
    case w::kKnotsAck: {
      w::KnotsAck m;
      if (!m.decode(p, n)) break;
      add("program", std::to_string(m.program)), add("next", std::to_string(m.next)), add("tail", std::to_string(m.tail));
      add("result", fmt("%u %s", m.result, result(m.result))), add("epoch", std::to_string(m.epoch)), add("free", std::to_string(m.free));
      break;
    }
    case w::kTelemetry: {
      w::TelemetryMsg m;
      if (!m.decode(p, n)) break;
      add("seq", std::to_string(m.seq)), add("flags", fmt("0x%04x", m.flags)), add("tick", std::to_string(m.tick));
      add("status", fmt("0x%08x", m.status)), add("program", std::to_string(m.program)), add("clock", std::to_string(m.clock));
      add("measured", f32(m.measured[0]) + "," + f32(m.measured[1]) + "," + f32(m.measured[2]) + "," + f32(m.measured[3]));
      break;
    }
    case w::kState: {
      w::StateMsg m;
      if (!m.decode(p, n)) break;
      add("id", std::to_string(m.id)), add("status", fmt("0x%08x", m.status)), add("tick", std::to_string(m.tick));
      add("program", std::to_string(m.program)), add("next", std::to_string(m.next));
      add("measured_mean", f32(m.measured_mean[0]) + "," + f32(m.measured_mean[1]) + "," + f32(m.measured_mean[2]) + "," + f32(m.measured_mean[3]));
      add("telemetry_seq", std::to_string(m.telemetry_seq)), add("accepted", std::to_string(m.accepted));
      add("hellos", std::to_string(m.hellos)), add("challenges", std::to_string(m.challenges));
      break;
    }
    case w::kGone: {
      w::Gone m;
      if (!m.decode(p, n)) break;
      add("first", std::to_string(m.first)), add("count", std::to_string(m.count)), add("oldest", std::to_string(m.oldest));
      break;
    }
    default: break;
  }
  return f;
}

struct Writer {
  std::string out;
  int n = 0;
  void line(const std::string& s = "") { out += s + "\n"; }
  // one frame: its title, what it shows, and its block
  void frame(const std::string& title, const std::string& about, const std::vector<uint8_t>& f) {
    w::Header h;
    h.type = f[1], h.length = w::get16(&f[2]), h.session = w::get64(&f[4]), h.seq = w::get32(&f[12]);
    const uint8_t* p = f.data() + w::kHeader;
    line(fmt("### A.4.%d %s", ++n, title.c_str()));
    line();
    line(about);
    line();
    line("```text");
    line(std::string("name ") + w::type_name(h.type));
    line(std::string("direction ") + (h.type < 0x80 ? "host->dcu" : "dcu->host"));
    line(fmt("type 0x%02x", h.type));
    line(fmt("session 0x%016llx", (unsigned long long)h.session));
    line(fmt("seq %u", h.seq));
    line(h.length ? "payload " + hex(p, h.length) : "payload");
    line("tag " + hex(p + h.length, w::kTag));
    line(fmt("crc 0x%08x", w::get32(p + h.length + w::kTag)));
    line("frame " + hex(f));
    std::vector<uint8_t> c(f.size() + f.size() / 254 + 3);
    c[0] = 0;
    const size_t m = w::cobs_encode(f.data(), f.size(), c.data() + 1);
    c[m + 1] = 0;
    c.resize(m + 2);
    line("cobs " + hex(c));
    for (const auto& x : fields(h.type, p, h.length)) line(x);
    line("```");
    line();
  }
};

// the host's side, by hand: frames sealed with fixed nonces, answers collected tick by tick
struct Host {
  sim::VirtualDcu& d;
  dcu::FrameMac mac;
  uint64_t session = 0;
  uint32_t seq = 0;
  std::vector<std::vector<uint8_t>> in;  // the DCU's frames since the last take()
  Host(sim::VirtualDcu& dcu, const uint8_t key[32]) : d(dcu) { mac.set_key(key); }
  std::vector<uint8_t> seal(uint8_t type, const uint8_t* pl, size_t n, uint64_t s, uint32_t q) {
    w::Header h;
    h.type = type, h.session = s, h.seq = q;
    std::vector<uint8_t> f(w::kOverhead + n);
    w::seal(mac, h, pl, n, f.data());
    return f;
  }
  void deliver(const std::vector<uint8_t>& f) { d.receive(f.data(), f.size(), 1); }
  void tick() {
    d.run_to(d.ticks() + 1);
    uint8_t b[w::kMaxFrame];
    size_t n;
    while ((n = d.next_frame(b))) in.emplace_back(b, b + n);
  }
  // the first frame of `type` within `ticks` ticks (heartbeats keep the session alive meanwhile)
  std::vector<uint8_t> await(uint8_t type, int ticks = 200) {
    for (int k = 0; k < ticks; ++k) {
      for (size_t i = 0; i < in.size(); ++i)
        if (in[i][1] == type) {
          auto f = in[i];
          in.erase(in.begin(), in.begin() + long(i) + 1);
          return f;
        }
      tick();
      if (session && k % 10 == 9) deliver(seal(w::kHeartbeat, nullptr, 0, session, ++seq));
    }
    std::fprintf(stderr, "protocol_vectors: no %s came\n", w::type_name(type));
    std::exit(3);
  }
  std::vector<uint8_t> command(uint32_t id, dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0) {
    w::CommandMsg c;
    c.id = id, c.op = uint8_t(op), c.program = program, c.knot_ticks = knot_ticks, c.value = value;
    uint8_t pl[16];
    c.encode(pl);
    return seal(w::kCommand, pl, 16, session, ++seq);
  }
};

std::string make(const std::string& source_dir) {
  auto robot = tripod::io::load_robot(source_dir + "/config/paper.yaml");
  if (!robot.ok()) {
    std::fprintf(stderr, "protocol_vectors: %s\n", robot.error().message.c_str());
    std::exit(2);
  }
  const tripod::Robot& r = robot.value();
  uint8_t key[32];
  for (int i = 0; i < 32; ++i) key[i] = uint8_t(i);
  const auto hash = host::robot_hash(r.spec);
  const std::string text = host::canonical_text(r.spec);
  sim::VirtualDcuOptions o;
  o.rig.seed = 1;
  dcu::Identity id;
  std::memcpy(id.robot_hash, hash.data(), 32);
  const uint8_t entropy[16] = {'t', 'e', 's', 't', ' ', 'v', 'e', 'c', 't', 'o', 'r', 's', 0, 0, 0, 1};
  auto made = sim::VirtualDcu::make(r, o, key, id, entropy, sizeof entropy);
  if (!made.ok()) {
    std::fprintf(stderr, "protocol_vectors: %s\n", made.error().message.c_str());
    std::exit(2);
  }
  sim::VirtualDcu& d = *made.value();
  Host h(d, key);
  Writer out;
  auto L = [&](const std::string& s = "") { out.line(s); };
  L("# Appendix A: test vectors of protocol 1.2");
  L();
  L("One whole session between a host and a DCU (`tripod dcu-sim`'s unit on the simulated machine), frame by");
  L("frame, under the published test key below, with the refusals a host meets; and the robot hash of");
  L("`config/paper.yaml`. Made by `build/bin/protocol_vectors --write docs/protocol-vectors.md`, and checked by");
  L("ctest twice: `protocol_vectors` (this file is exactly what the project's code makes) and");
  L("`conformance_vectors` (`tools/conformance/conformance.py --vectors`, which recomputes every tag, CRC,");
  L("COBS form, the session id and the hash with its own code). Section numbers refer to");
  L("[docs/protocol.md](protocol.md).");
  L();
  L("Each frame's block gives its header fields, its payload, tag and CRC, the whole frame, its stream form");
  L("(section 1.1: a leading zero, the COBS encoding, a trailing zero) and some decoded fields. All bytes are");
  L("in hexadecimal, in the order they are sent. A line `field NAME VALUE` gives a decoded field by its name");
  L("in section 5 (`nonce` is Nh, `dcu_nonce` Nd): integers in decimal, or in hexadecimal after 0x (the");
  L("challenge, the status word, flags); `op` and `result` as their number and name (`8 begin`, `0 ok`);");
  L("byte fields in hexadecimal; the firmware as its text; floats in decimal with 9 significant digits; a");
  L("KNOTS frame's knots as `knotN l1,l2,l3,l4`.");
  L();
  L("## A.1 The test key");
  L();
  L("The 32 bytes 00 01 02 … 1f. It is public: never use it on a machine.");
  L();
  L("```text");
  L("key " + hex(key, 32));
  L("```");
  L();
  L("## A.2 The robot hash of config/paper.yaml");
  L();
  L(fmt("The canonical text (section 5.3), %zu bytes, each line ended by one line feed:", text.size()));
  L();
  L("```text");
  out.out += text;  // (ends with its own line feed)
  L("```");
  L();
  L("Its SHA-256, the robot hash in WELCOME:");
  L();
  L("```text");
  L("robot_hash " + hex(hash.data(), 32));
  L("```");
  L();

  // a frame sent, and the DCU's answer of `type` to it, each written with its title and what it shows
  auto exchange = [&](const std::vector<uint8_t>& f, const std::string& title, const std::string& about, uint8_t type,
                      const std::string& answer_title, const std::string& answer_about) {
    h.deliver(f);
    out.frame(title, about, f);
    const auto answer = h.await(type);
    out.frame(answer_title, answer_about, answer);
    return answer;
  };

  // --- the handshake ---
  w::Hello m1;
  for (int i = 0; i < 16; ++i) m1.nonce[i] = uint8_t(0xa0 + i);
  uint8_t pl[w::kMaxPayload];
  m1.encode(pl);
  const auto hello1 = h.seal(w::kHello, pl, 32, 0, 0);
  h.deliver(hello1);
  const auto challenge1 = h.await(w::kChallenge, 5);
  w::Challenge c1;
  c1.decode(challenge1.data() + w::kHeader, 28);
  w::Hello m2;
  for (int i = 0; i < 16; ++i) m2.nonce[i] = uint8_t(0xb0 + i);
  m2.challenge = c1.challenge;
  m2.encode(pl);
  const auto hello2 = h.seal(w::kHello, pl, 32, 0, 0);
  h.deliver(hello2);
  const auto welcome = h.await(w::kWelcome, 5);
  w::Welcome wm;
  wm.decode(welcome.data() + w::kHeader, 168);
  h.session = w::get64(&welcome[4]);

  L("## A.3 The session id");
  L();
  L("From the second HELLO's nonce Nh and the WELCOME's Nd (section 4.1):");
  L("S = the first 8 bytes, little-endian, of HMAC-SHA-256(key, \"tripod session\" ‖ Nh ‖ Nd).");
  L();
  L("```text");
  L("Nh " + hex(m2.nonce, 16));
  L("Nd " + hex(wm.dcu_nonce, 16));
  L(fmt("session 0x%016llx", (unsigned long long)h.session));
  L("```");
  L();
  L("## A.4 The frames");
  L();
  out.frame("HELLO, the host's first", "Session 0, sequence number 0, challenge 0: the host has none yet (section 4.1).", hello1);
  out.frame("CHALLENGE, reason challenge", "The DCU's answer: its current challenge, echoing the HELLO's nonce. Nothing else changed.", challenge1);
  out.frame("HELLO with the challenge", "A new nonce, and the challenge just given.", hello2);
  out.frame("WELCOME", "In the new session S (A.3), sequence number 1, echoing the second HELLO's nonce. S is now pending.", welcome);

  // a recorded HELLO played again: challenged anew
  h.deliver(hello2);
  const auto challenge2 = h.await(w::kChallenge, 5);
  out.frame("CHALLENGE, to a HELLO played again",
            "The second HELLO sent again, byte for byte (a recording): its challenge is used up, so the DCU answers with "
            "a fresh one and moves nothing (R 4.4, R 4.5).",
            challenge2);
  w::Hello m3;
  for (int i = 0; i < 16; ++i) m3.nonce[i] = uint8_t(0xc0 + i);
  m3.major = 2;
  m3.encode(pl);
  const auto hello3 = h.seal(w::kHello, pl, 32, 0, 0);
  h.deliver(hello3);
  out.frame("HELLO of major version 2", "A HELLO of another major version: welcomed by no DCU of version 1.", hello3);
  out.frame("CHALLENGE, reason version", "The answer: reason 2, and the DCU's own version, 1.2 (R 3.3, R 4.2).", h.await(w::kChallenge, 5));

  // the session taken up (a pending session's STATE would not: a HEARTBEAT does)
  const auto beat = h.seal(w::kHeartbeat, nullptr, 0, h.session, ++h.seq);
  h.deliver(beat);
  out.frame("HEARTBEAT", "The host's first frame in S, sequence number 1: S becomes current (R 4.11).", beat);
  auto state = h.command(1, dcu::Op::state);
  h.deliver(state);
  out.frame("COMMAND op STATE", "Command id 1.", state);
  const int state_at = out.n;
  const auto st = h.await(w::kState);
  out.frame("STATE", "The answer to command 1: the measured lengths, the counters.", st);
  w::StateMsg sm;
  sm.decode(st.data() + w::kHeader, 132);

  // refusals of commands
  exchange(h.command(2, dcu::Op::hold), "COMMAND op HOLD, while idle", "Command id 2: nothing runs.",
           w::kAck, "ACK, result state", "HOLD is allowed only while a program runs (section 6.2).");
  exchange(h.command(3, dcu::Op::begin, 0, 5), "COMMAND op BEGIN, program 0", "Command id 3.",
           w::kAck, "ACK, result program", "A program's id is never 0.");
  exchange(h.command(4, dcu::Op::turntable, 0, 0, 100.0f), "COMMAND op TURNTABLE, 100 rad", "Command id 4.",
           w::kAck, "ACK, result range", "Outside [turntable_min, turntable_max].");
  exchange(h.command(5, dcu::Op(99)), "COMMAND op 99", "Command id 5: no such op.", w::kAck, "ACK, result op", "");
  exchange(h.command(5, dcu::Op::estop), "COMMAND op ESTOP with the last id", "Command id 5 again, with another op: not a retransmission (R 6.3).",
           w::kAck, "ACK, result stale", "Not applied: the unit is not in its safe state.");

  // a program of 32 knots from the measured lengths, link 1 out by 2 mm and back
  // the configuration (protocol 1.1): the robot file's record, then a record damaged in one byte
  {
    auto rec = host::dcu_record(r);
    if (!rec.ok()) std::exit(2);
    uint8_t pl[w::kConfigPayload];
    w::ConfigMsg m;
    m.id = 6;
    m.encode(pl, rec->bytes);
    exchange(h.seal(w::kConfig, pl, sizeof pl, h.session, ++h.seq), "CONFIG, the robot file's record",
             "Command id 6: config/paper.yaml's configuration (section 5.6), its hash the record's last 32 bytes.", w::kAck,
             "ACK, result ok, to CONFIG", "Taken while no program is loaded (op 12, configure); the robot hash in a WELCOME from now on is the record's.");
    m.id = 7;
    uint8_t bad[w::kConfigRecord];
    std::memcpy(bad, rec->bytes, sizeof bad);
    bad[100] ^= 0x40;
    m.encode(pl, bad);
    exchange(h.seal(w::kConfig, pl, sizeof pl, h.session, ++h.seq), "CONFIG, a record damaged in one byte",
             "Command id 7: byte 100 of the record changed, its hash not.", w::kAck, "ACK, result value, to CONFIG",
             "The record does not check (R 5.11): nothing of it is used.");
  }
  exchange(h.command(8, dcu::Op::begin, 1, 10), "COMMAND op BEGIN", "Command id 8: program 1, a knot every 10 ticks.",
           w::kAck, "ACK, result ok", "");
  std::vector<float> knots;
  const int count = 32;
  for (int k = 0; k < count; ++k) {
    const double s = 0.5 - 0.5 * std::cos(2 * M_PI * k / (count - 1));
    for (int i = 0; i < 4; ++i) knots.push_back(sm.measured_mean[i] + float(i == 0 ? 0.002 * s : 0.0));
  }
  w::KnotsMsg km;
  km.program = 1, km.first = 0, km.count = count, km.flags = w::kKnotsEnd;
  const auto kn = h.seal(w::kKnots, pl, km.encode(pl, knots.data()), h.session, ++h.seq);
  h.deliver(kn);
  out.frame("KNOTS", "Knots 0 to 31 of program 1, the last ending the move: link 1 out by up to 2 mm and back.", kn);
  out.frame("KNOTS_ACK, result ok", "Taken a knot a tick; next 32.", h.await(w::kKnotsAck));
  w::KnotsMsg gap;
  gap.program = 1, gap.first = 100, gap.count = 1;
  const auto kg = h.seal(w::kKnots, pl, gap.encode(pl, knots.data()), h.session, ++h.seq);
  h.deliver(kg);
  out.frame("KNOTS beyond the next", "A knot numbered 100, when the DCU expects 32.", kg);
  out.frame("KNOTS_ACK, result gap", "Send again from next (section 6.1).", h.await(w::kKnotsAck));
  const auto start = h.command(9, dcu::Op::start, 1);
  h.deliver(start);
  out.frame("COMMAND op START", "Command id 9.", start);
  const auto started = h.await(w::kAck);
  out.frame("ACK, result ok, to START", "Its tick is the move's time 0; its telemetry_seq the sample before the move's first.", started);
  const auto tel = h.await(w::kTelemetry);
  out.frame("TELEMETRY", "A sample of the move.", tel);
  const uint32_t sample = w::get32(tel.data() + w::kHeader);
  w::Resend rs;
  rs.first = sample, rs.count = 1;
  const auto resend = h.seal(w::kResend, pl, rs.encode(pl), h.session, ++h.seq);
  h.deliver(resend);
  out.frame("RESEND", "That sample again.", resend);
  std::vector<uint8_t> again;
  for (int k = 0; k < 50 && again.empty(); ++k) {
    const auto t = h.await(w::kTelemetry);
    if (w::get16(t.data() + w::kHeader + 4) & 1) again = t;
  }
  out.frame("TELEMETRY, resent", "The same sample, with the resent flag (flags bit 0).", again);
  w::Resend far;
  far.first = sample + 100000, far.count = 2;
  const auto resend2 = h.seal(w::kResend, pl, far.encode(pl), h.session, ++h.seq);
  h.deliver(resend2);
  out.frame("RESEND of samples not yet made", "", resend2);
  out.frame("GONE", "Not held: first, count, and the oldest sample the DCU holds.", h.await(w::kGone));
  exchange(h.command(10, dcu::Op::hold), "COMMAND op HOLD", "Command id 10, while the move runs.", w::kAck, "ACK, result ok, to HOLD", "");
  exchange(h.command(11, dcu::Op::resume), "COMMAND op RESUME", "Command id 11.", w::kAck, "ACK, result ok, to RESUME", "");
  exchange(h.command(12, dcu::Op::stop), "COMMAND op STOP", "Command id 12: decelerates, then discards the program.",
           w::kAck, "ACK, result ok, to STOP", "");
  for (int k = 0; k < 600; ++k) h.await(w::kTelemetry);  // (the stop's 0.25 s ramp, and the rods at rest)
  h.in.clear();
  // the turntable homed on its current position (protocol 1.2, section 6.6)
  exchange(h.command(13, dcu::Op::home, 1000, dcu::kHomeCurrent, 0.0f), "COMMAND op HOME, on the current position",
           "Command id 13: knot_ticks 35 (the method), program 1000 (the time-out, ticks), value 0 rad (the home angle).",
           w::kAck, "ACK, result ok, to HOME", "The status's homing code (bits 23..25) is 2, homing, from the next tick until the controller ends it.");
  for (int k = 0; k < 400; ++k) {
    const auto t = h.await(w::kTelemetry);
    if (((w::get32(t.data() + w::kHeader + 16) >> dcu::kHomingShift) & 7u) == uint32_t(dcu::Homing::homed)) break;
  }
  h.in.clear();
  exchange(h.command(14, dcu::Op::state), "COMMAND op STATE, after the homing", "Command id 14.", w::kState,
           "STATE, homed", "Its status's bits 23..25 hold 3, homed (section 5.5).");
  exchange(h.command(15, dcu::Op::release), "COMMAND op RELEASE", "Command id 15: the host is done.",
           w::kAck, "ACK, result ok, to RELEASE", "The session is released once this is sent (section 4.4).");
  exchange(h.command(15, dcu::Op::release), "COMMAND op RELEASE, again", "The same command in a new frame, as a host whose ACK was lost sends it (R 4.16).",
           w::kAck, "ACK, to RELEASE again", "The same answer again, in the released session.");
  L("## A.5 Frames refused without an answer");
  L();
  L(fmt("These come back with nothing; the DCU counts each (section 2). Change one byte of the COMMAND of A.4.%d", state_at));
  L("(`" + hex(state) + "`):");
  L();
  auto flipped = state;
  flipped[w::kHeader] ^= 1;  // the payload's first byte: the CRC fails
  L("```text");
  L("refused_crc " + hex(flipped));
  auto mac = state;
  mac[w::kHeader] ^= 1;
  w::put32(&mac[mac.size() - 4], w::crc32(mac.data(), mac.size() - 4));  // the CRC made good: the tag fails
  L("refused_mac " + hex(mac));
  L("```");
  L();
  L("The first is refused `crc`; the second, whose CRC is made good again, `mac`. The COMMAND itself, sent");
  L("again now, is refused `replay` (its sequence number is seen, and its session released).");
  return out.out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::strcmp(argv[1], "--write") != 0 && std::strcmp(argv[1], "--check") != 0)) {
    std::fprintf(stderr, "usage: protocol_vectors --write|--check FILE\n");
    return 2;
  }
  const std::string made = make(TRIPOD_SOURCE_DIR);
  if (std::strcmp(argv[1], "--write") == 0) {
    std::ofstream f(argv[2], std::ios::binary);
    f << made;
    if (!f) {
      std::fprintf(stderr, "protocol_vectors: cannot write %s\n", argv[2]);
      return 1;
    }
    return 0;
  }
  std::ifstream f(argv[2], std::ios::binary);
  const std::string have((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (!f && have.empty()) {
    std::fprintf(stderr, "protocol_vectors: cannot read %s\n", argv[2]);
    return 1;
  }
  if (have != made) {
    size_t i = 0;
    while (i < have.size() && i < made.size() && have[i] == made[i]) ++i;
    size_t line = 1;
    for (size_t k = 0; k < i; ++k) line += made[k] == '\n';
    std::fprintf(stderr, "protocol_vectors: %s differs from what the code makes, from line %zu (protocol_vectors --write %s)\n",
                 argv[2], line, argv[2]);
    return 1;
  }
  std::printf("protocol_vectors: %s is what the code makes (%zu bytes)\n", argv[2], made.size());
  return 0;
}
