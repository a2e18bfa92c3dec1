// The host <-> DCU protocol: the wire format against hand-made cases, then the host's session against the
// virtual DCU over an in-memory link in simulated time (lossy, replayed, forged, silent, taken over).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <optional>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "dcu/unit.hpp"
#include "dcu/wire.hpp"
#include "dcu/config_record.hpp"
#include "dcu/sha256.hpp"
#include "host/dcu_config.hpp"
#include "host/jog.hpp"
#include "host/link.hpp"
#include "host/move.hpp"
#include "host/program.hpp"
#include "host/session.hpp"
#include "sim/closed_loop.hpp"
#include "sim/virtual_dcu.hpp"
#include "test_util.hpp"
#include "tripod/calibration.hpp"
#include "tripod/planner.hpp"

namespace w = dcu::wire;
using tripod::test::paper_robot;

namespace {

std::array<uint8_t, 32> key_of(uint8_t seed) {
  std::array<uint8_t, 32> k{};
  for (int i = 0; i < 32; ++i) k[i] = uint8_t(seed * 31 + i * 7 + 1);
  return k;
}

// the in-memory link: frames with a latency, optionally lost, duplicated, delayed out of order and
// corrupted, both ways
struct Net {
  Net(sim::VirtualDcu& d, host::Session* h) : dcu(d), host(h) {}
  sim::VirtualDcu& dcu;
  host::Session* host;
  host::Session* host2 = nullptr;    // a second host on the same link (it hears what the DCU sends)
  double t = 0;                      // wall clock [s]
  double speed = 1;                  // the DCU's ticks per wall-clock second over its rate
  double drop = 0, dup = 0, corrupt = 0, reorder = 0;
  // a serial line to the DCU (0: none): its bytes a second, each frame COBS-encoded and delimited,
  // in order, one after another
  double line_bytes_per_s = 0, line_free_at = 0;
  size_t line_bytes = 0;
  bool host_alive = true;
  bool dcu_alive = true;             // false: the DCU stands for good (an emulator off the processor)
  double mute_to_host_until = -1;    // every frame to the host lost until then
  std::function<void()> after_host_frame;  // called after each frame the host takes in
  std::mt19937_64 rng{11};
  struct Pkt {
    double at;
    bool to_dcu;
    std::vector<uint8_t> b;
    uint32_t peer = 1;  // host (1) or host2 (2): who sent it, or whom the DCU sends it to
  };
  std::vector<Pkt> flight;
  std::vector<std::vector<uint8_t>> to_dcu_log;  // every frame the host sent (a recording)
  int corrupted = 0;

  double u() { return std::uniform_real_distribution<double>(0, 1)(rng); }
  void send(bool to_dcu, const uint8_t* f, size_t n, uint32_t peer = 1) {
    std::vector<uint8_t> b(f, f + n);
    if (to_dcu) to_dcu_log.push_back(b);
    if (!to_dcu && t < mute_to_host_until) return;
    if (u() < drop) return;
    const int copies = u() < dup ? 2 : 1;
    for (int c = 0; c < copies; ++c) {
      Pkt p{t + 0.0005 + (u() < reorder ? 0.004 * u() : 0.0), to_dcu, b, peer};
      if (to_dcu && line_bytes_per_s > 0) {
        line_free_at = std::max(line_free_at, t) + double(n + n / 254 + 2) / line_bytes_per_s;
        line_bytes += n + n / 254 + 2;
        p.at = line_free_at;
      }
      if (u() < corrupt) {
        p.b[std::uniform_int_distribution<size_t>(0, p.b.size() - 1)(rng)] ^= uint8_t(1 + rng() % 255);
        ++corrupted;
      }
      flight.push_back(p);
    }
  }
  void deliver(bool to_dcu) {
    std::stable_sort(flight.begin(), flight.end(), [](const Pkt& a, const Pkt& b) { return a.at < b.at; });
    for (size_t k = 0; k < flight.size();) {
      if (flight[k].to_dcu == to_dcu && flight[k].at <= t) {
        // the DCU answers each session's peer: frames reach only the host they are for
        if (to_dcu) dcu.receive(flight[k].b.data(), flight[k].b.size(), flight[k].peer);
        else if (flight[k].peer == 2 && host2) host2->on_frame(flight[k].b.data(), flight[k].b.size(), t);
        else if (flight[k].peer != 2 && host) {
          host->on_frame(flight[k].b.data(), flight[k].b.size(), t);
          if (after_host_frame) after_host_frame();
        }
        flight.erase(flight.begin() + long(k));
      } else {
        ++k;
      }
    }
  }
  void step(double dt = 0.001) {
    t += dt;
    uint8_t buf[w::kMaxFrame];
    size_t n;
    if (host && host_alive) {
      host->poll(t);
      while ((n = host->next_frame(buf))) send(true, buf, n);
    }
    if (host2) {
      host2->poll(t);
      while ((n = host2->next_frame(buf))) send(true, buf, n, 2);
    }
    if (dcu_alive) {
      deliver(true);
      dcu.run_to(uint64_t(t * speed * dcu.rate()));
      uint32_t peer = 0;
      while ((n = dcu.next_frame(buf, &peer))) send(false, buf, n, peer);
    }
    deliver(false);
  }
  template <class F>
  bool until(F done, double timeout) {
    const double end = t + timeout;
    while (t < end) {
      if (done()) return true;
      step();
    }
    return done();
  }
};

std::unique_ptr<sim::VirtualDcu> make_dcu(const std::array<uint8_t, 32>& key, unsigned seed = 1, bool keep = false,
                                          std::vector<sim::Fault> faults = {}) {
  sim::VirtualDcuOptions o;
  o.rig.seed = seed;
  o.rig.faults = faults;
  o.keep_telemetry = keep;
  dcu::Identity id;
  const uint8_t entropy[4] = {1, 2, 3, uint8_t(seed)};
  auto v = sim::VirtualDcu::make(paper_robot(), o, key.data(), id, entropy, sizeof entropy);
  EXPECT_TRUE(v.ok());
  return std::move(v.value());
}

// connects and reads the state; the measured (mean) lengths
tripod::Lengths connect(Net& net, host::Session& s) {
  net.host = &s;
  s.connect(net.t);
  EXPECT_TRUE(net.until([&] { return s.state() == host::Session::State::ready; }, 1.0));
  const uint32_t id = s.command(dcu::Op::state);
  EXPECT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  tripod::Lengths l{};
  if (const host::Reply* r = s.reply(id))
    for (int i = 0; i < 4; ++i) l[i] = r->state.measured_mean[i];
  return l;
}

host::Program plan_program(const tripod::Lengths& l0, const tripod::Vec3& to, const tripod::Robot** rx_out = nullptr) {
  static const tripod::Robot rx = *host::executable_robot(paper_robot());
  tripod::PlanOptions o;
  o.law = tripod::Law::link_sine;
  auto p = tripod::plan(rx, l0, to, o);
  EXPECT_TRUE(p.ok());
  EXPECT_TRUE(p->analysis.feasible);
  if (rx_out) *rx_out = &rx;
  return host::make_program(p->trajectory);
}

const tripod::Vec3 kTarget(0.1, 1.4, 0.2);

// steps the link until the run is done or has failed, at most `timeout` seconds; true when it ended
bool finish(Net& net, host::MoveRun& run, double timeout) {
  return net.until([&] { return run.step(net.t) == host::MoveRun::Phase::done || run.phase() == host::MoveRun::Phase::failed; },
                   timeout);
}

}  // namespace

// --- the wire format -----------------------------------------------------------------------------

TEST(Wire, Crc32CheckValue) {
  const uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(w::crc32(s, 9), 0xCBF43926u);
  EXPECT_EQ(w::crc32(nullptr, 0), 0u);
  EXPECT_EQ(w::crc32_more(w::crc32(s, 4), s + 4, 5), 0xCBF43926u);  // (continued over the rest)
}

TEST(Wire, CobsRoundTripsAndHasNoZeros) {
  std::mt19937_64 rng(5);
  std::vector<std::vector<uint8_t>> cases = {{}, {0}, {0, 0}, {1}, std::vector<uint8_t>(254, 7), std::vector<uint8_t>(255, 7),
                                             std::vector<uint8_t>(w::kMaxFrame, 0), std::vector<uint8_t>(w::kMaxFrame, 9)};
  for (int k = 0; k < 2000; ++k) {
    std::vector<uint8_t> v(rng() % (w::kMaxFrame + 1));
    for (auto& b : v) b = uint8_t(rng() % 4 == 0 ? 0 : rng());
    cases.push_back(v);
  }
  for (const auto& v : cases) {
    uint8_t enc[w::kMaxEncoded + 8], dec[w::kMaxEncoded + 8];
    const size_t m = w::cobs_encode(v.data(), v.size(), enc);
    ASSERT_LE(m, v.size() + v.size() / 254 + 1);
    ASSERT_TRUE(std::find(enc, enc + m, 0) == enc + m);
    ASSERT_EQ(w::cobs_decode(enc, m, dec), v.size());
    ASSERT_TRUE(std::equal(v.begin(), v.end(), dec));
  }
  // a hand-made case (Cheshire and Baker's): 11 22 00 33 -> 03 11 22 02 33
  const uint8_t in[] = {0x11, 0x22, 0x00, 0x33}, want[] = {0x03, 0x11, 0x22, 0x02, 0x33};
  uint8_t enc[8];
  ASSERT_EQ(w::cobs_encode(in, 4, enc), 5u);
  EXPECT_EQ(std::memcmp(enc, want, 5), 0);
  const uint8_t bad[] = {0x05, 0x11};  // a code past the end
  uint8_t out[8];
  EXPECT_EQ(w::cobs_decode(bad, 2, out), SIZE_MAX);
}

TEST(Wire, StreamDecoderResynchronisesAfterGarbage) {
  const auto key = key_of(1);
  dcu::FrameMac mac;
  mac.set_key(key.data());
  std::vector<uint8_t> stream;
  std::mt19937_64 rng(2);
  std::vector<std::vector<uint8_t>> frames;
  for (int k = 0; k < 50; ++k) {
    w::Header h;
    h.type = w::kHeartbeat, h.session = 77, h.seq = uint32_t(k + 1);
    uint8_t f[w::kMaxFrame], e[w::kMaxEncoded];
    const size_t n = w::seal(mac, h, nullptr, 0, f);
    frames.emplace_back(f, f + n);
    // garbage between frames: random bytes, sometimes a run longer than any frame
    const size_t g = k % 7 == 0 ? 2000 : rng() % 40;
    for (size_t i = 0; i < g; ++i) stream.push_back(uint8_t(rng()));
    stream.push_back(0);
    const size_t m = w::cobs_encode(f, n, e);
    stream.insert(stream.end(), e, e + m);
    stream.push_back(0);
  }
  w::StreamDecoder d;
  int good = 0;
  for (uint8_t b : stream)
    if (d.push(b)) {
      w::Header h;
      if (w::open(mac, d.frame(), d.size(), true, h) == w::Refusal::none) {
        ASSERT_LT(size_t(good), frames.size());
        EXPECT_EQ(h.seq, uint32_t(good + 1));
        ++good;
      }
    }
  EXPECT_EQ(good, 50);  // every frame, whatever came before it
  EXPECT_GT(d.overruns, 0u);
}

TEST(Wire, EveryCorruptionIsRefusedForItsReason) {
  const auto key = key_of(1), other = key_of(2);
  dcu::FrameMac mac, wrong;
  mac.set_key(key.data());
  wrong.set_key(other.data());
  host::SodiumMac sodium(key.data());
  w::CommandMsg c;
  c.id = 3, c.op = uint8_t(dcu::Op::hold);
  uint8_t p[16], f[w::kMaxFrame], g[w::kMaxFrame];
  c.encode(p);
  w::Header h;
  h.type = w::kCommand, h.session = 0x1122334455667788ull, h.seq = 9;
  const size_t n = w::seal(mac, h, p, 16, f);
  // the DCU's HMAC and libsodium's give the same frame
  ASSERT_EQ(w::seal(sodium, h, p, 16, g), n);
  EXPECT_EQ(std::memcmp(f, g, n), 0);
  w::Header o;
  EXPECT_EQ(w::open(mac, f, n, true, o), w::Refusal::none);
  EXPECT_EQ(o.seq, 9u);
  EXPECT_EQ(o.session, h.session);
  EXPECT_EQ(w::open(mac, f, n, false, o), w::Refusal::malformed);  // a host type, at the host
  EXPECT_EQ(w::open(wrong, f, n, true, o), w::Refusal::mac);
  EXPECT_EQ(w::open(mac, f, n - 1, true, o), w::Refusal::malformed);
  for (size_t i = 0; i < n; ++i) {
    std::memcpy(g, f, n);
    g[i] ^= 0x10;
    const w::Refusal r = w::open(mac, g, n, true, o);
    EXPECT_TRUE(r == w::Refusal::crc || (i >= 2 && i < 4 && r == w::Refusal::malformed)) << i;
  }
  // a forger who fixes the CRC still fails the tag
  std::memcpy(g, f, n);
  g[20] ^= 1;
  w::put32(g + n - 4, w::crc32(g, n - 4));
  EXPECT_EQ(w::open(mac, g, n, true, o), w::Refusal::mac);
  // every byte of the tag counts: each one flipped, the CRC fixed, is refused (a check of fewer bytes
  // would let some through)
  for (size_t i = n - 20; i < n - 4; ++i) {
    std::memcpy(g, f, n);
    g[i] ^= 0x01;
    w::put32(g + n - 4, w::crc32(g, n - 4));
    EXPECT_EQ(w::open(mac, g, n, true, o), w::Refusal::mac) << "tag byte " << i - (n - 20);
  }
  // version 2, with a valid tag and CRC: malformed
  std::memcpy(g, f, n);
  g[0] = 2;
  mac.tag16(g, n - 20, g + n - 20);
  w::put32(g + n - 4, w::crc32(g, n - 4));
  EXPECT_EQ(w::open(mac, g, n, true, o), w::Refusal::malformed);
}

TEST(Wire, ReplayWindowAcceptsEachNumberOnce) {
  w::ReplayWindow rw;
  EXPECT_FALSE(rw.fresh(0));
  EXPECT_TRUE(rw.fresh(5));
  rw.accept(5);
  EXPECT_FALSE(rw.fresh(5));
  EXPECT_TRUE(rw.fresh(3));  // out of order, within the window
  rw.accept(3);
  EXPECT_FALSE(rw.fresh(3));
  rw.accept(100);
  EXPECT_TRUE(rw.fresh(37));   // 63 below: still in the window
  EXPECT_FALSE(rw.fresh(36));  // 64 below: too old
  EXPECT_FALSE(rw.fresh(5));
  rw.accept(37);
  EXPECT_FALSE(rw.fresh(37));
  rw.accept(1000);  // a jump past the window forgets it
  EXPECT_TRUE(rw.fresh(999));
  EXPECT_FALSE(rw.fresh(100));
}

TEST(Wire, MessagesRoundTrip) {
  w::TelemetryMsg t;
  t.seq = 7, t.flags = 1, t.ring = 300, t.tick = 1ull << 40, t.status = 0x2001, t.program = 9, t.clock = 123456789012ull;
  t.kappa = 0.5f, t.measured[2] = 1.25f, t.reference[3] = 0.9f, t.duty[1] = -0.75f, t.turntable = 1.5f, t.moves = 4;
  uint8_t b[200];
  ASSERT_EQ(t.encode(b), w::payload_size(w::kTelemetry));
  w::TelemetryMsg u;
  ASSERT_TRUE(u.decode(b, 96));
  EXPECT_EQ(std::memcmp(&t, &u, sizeof t), 0);
  EXPECT_FALSE(u.decode(b, 95));
  w::StateMsg s;
  s.id = 1, s.tick = 99, s.clock = 1ull << 35, s.measured_mean[3] = 0.903f, s.hellos = 12, s.refused_mac = 4;
  s.challenges = 5, s.busy = 6;
  ASSERT_EQ(s.encode(b), w::payload_size(w::kState));
  EXPECT_EQ(w::get32(b + 124), 5u);  // (docs/protocol.md: challenges at 124, busy at 128)
  EXPECT_EQ(w::get32(b + 128), 6u);
  w::StateMsg s2;
  ASSERT_TRUE(s2.decode(b, 132));
  EXPECT_EQ(std::memcmp(&s, &s2, sizeof s), 0);
  w::Welcome we;
  we.rate_hz = 1000, we.l_max[3] = 1.3f, we.speed = 4, we.telemetry_seq = 77, we.knot_ticks_max = 1000;
  std::strcpy(we.firmware, "x");
  ASSERT_EQ(we.encode(b), 168u);
  w::Welcome we2;
  ASSERT_TRUE(we2.decode(b, 168));
  EXPECT_EQ(std::memcmp(&we, &we2, sizeof we), 0);
  w::Hello he;
  he.challenge = 0x0102030405060708ull, he.minor = 3;
  std::memset(he.nonce, 0xAB, 16);
  ASSERT_EQ(he.encode(b), 32u);
  EXPECT_EQ(b[16], 0x08);  // challenge u64 at 16, little-endian; major at 24, minor at 25
  EXPECT_EQ(b[24], w::kVersion);
  EXPECT_EQ(b[25], 3);
  w::Hello he2;
  ASSERT_TRUE(he2.decode(b, 32));
  EXPECT_EQ(std::memcmp(he.nonce, he2.nonce, 16), 0);
  EXPECT_EQ(he2.challenge, he.challenge);
  EXPECT_EQ(he2.major, he.major);
  EXPECT_EQ(he2.minor, he.minor);
  w::Challenge ch;
  ch.challenge = 42, ch.reason = w::kOtherVersion;
  ASSERT_EQ(ch.encode(b), w::payload_size(w::kChallenge));
  EXPECT_EQ(b[24], w::kOtherVersion);
  w::Challenge ch2;
  ASSERT_TRUE(ch2.decode(b, 28));
  EXPECT_EQ(ch2.challenge, 42u);
  EXPECT_EQ(ch2.reason, w::kOtherVersion);
  EXPECT_EQ(ch2.major, w::kVersion);
  w::KnotsMsg k;
  float v[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  k.program = 3, k.first = 64, k.count = 2, k.flags = 1;
  ASSERT_EQ(k.encode(b, v), 44u);
  w::KnotsMsg k2;
  ASSERT_TRUE(k2.decode(b, 44));
  EXPECT_EQ(k2.knot(1, 2), 7.0f);
  EXPECT_FALSE(k2.decode(b, 43));
  w::put16(b + 8, 33);  // more knots than a frame may carry
  EXPECT_FALSE(k2.decode(b, 12 + 16 * 33));
}

// --- a jog's rod, numbered 1..4 as every public API numbers the links --------------------------------

TEST(Link, AJogNamesItsRodOneToFourAndRefusesAnyOther) {
  const tripod::Robot& r = paper_robot();
  const tripod::Lengths l0{1.400, 1.500, 1.352, 0.903};
  for (int link = 1; link <= 4; ++link) {
    host::JogSpec spec;
    spec.kind = host::JogSpec::Kind::rod, spec.link = link, spec.speed = 0.01;
    const host::JogPath path(r, l0, spec);
    const auto l = path.at(1e-3, 1.0);
    ASSERT_TRUE(l) << "link " << link;
    for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ((*l)[i], l0[i] + (i == link - 1 ? 1e-3 : 0.0)) << "link " << link << ", rod " << i + 1;
  }
  const auto key = key_of(9);
  host::Session s(key.data());
  for (int link : {0, 5, -1}) {
    host::JogSpec spec;
    spec.kind = host::JogSpec::Kind::rod, spec.link = link, spec.speed = 0.01;
    EXPECT_FALSE(host::JogPath(r, l0, spec).at(1e-3, 1.0)) << link;
    host::JogRun run(s, r, l0, spec, 1);
    EXPECT_EQ(run.phase(), host::JogRun::Phase::failed) << link;
    ASSERT_TRUE(run.failure()) << link;
    EXPECT_EQ(run.failure()->code, tripod::Error::Code::invalid_argument);
  }
  for (double speed : {std::nan(""), HUGE_VAL}) {  // a speed that is not a number is refused the same way
    host::JogSpec spec;
    spec.kind = host::JogSpec::Kind::rod, spec.link = 2, spec.speed = speed;
    host::JogRun run(s, r, l0, spec, 1);
    ASSERT_TRUE(run.failure()) << speed;
    EXPECT_EQ(run.failure()->code, tripod::Error::Code::invalid_argument) << speed;
  }
}

// --- the session against the virtual DCU ---------------------------------------------------------

TEST(Link, HandshakeStateAndAMoveToItsEnd) {
  const auto key = key_of(3);
  auto d = make_dcu(key, 1, true);
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  EXPECT_TRUE(d->unit().session_current());
  const tripod::Lengths start{1.400, 1.500, 1.352, 0.903};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l0[i], start[i], 0.2e-3);  // the mean of 50 readings
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(finish(net, run, 20));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  EXPECT_TRUE(run.lost().empty());
  EXPECT_EQ(run.expected(), run.received() + run.recovered());
  EXPECT_GT(run.expected(), uint32_t(p.duration() * 100) - 2);  // 100 Hz over the move
  // the rods where the program ends
  const auto l = d->rig().lengths();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], p.knots.back()[i], 1e-3);
  EXPECT_EQ(d->commands_outside_limits(), 0);
  EXPECT_EQ(d->unit().counters().mac + d->unit().counters().crc + d->unit().counters().replay, 0u);
  // every row is the DCU's own sample
  for (const auto& r : run.rows()) {
    const auto& smp = d->samples()[r.seq - 1];
    ASSERT_EQ(smp.seq, r.seq);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(float(r.measured[i]), smp.measured[i]);
  }
}

TEST(Link, TheTelemetryIsTheSimulatorsOfTheSameMoveAndSeed) {
  // run over the link from the rods' true start; simulate the same program from the same true start with
  // the same seed: the DCU code, the board and the noise from the program's start are the same
  const auto key = key_of(4);
  auto d = make_dcu(key, 7);
  Net net(*d, nullptr);
  net.speed = 3;
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  static const tripod::Robot rx = *host::executable_robot(paper_robot());
  tripod::PlanOptions po;
  auto plan = tripod::plan(rx, l0, kTarget, po);
  ASSERT_TRUE(plan.ok());
  const host::Program p = host::make_program(plan->trajectory);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::done; }, 20));
  sim::SimOptions so;
  so.seed = 7;
  so.start = tripod::Lengths{1.400, 1.500, 1.352, 0.903};
  auto sim = sim::simulate_closed_loop(paper_robot(), plan->trajectory, so);
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE(sim->refused.empty()) << sim->refused;
  const auto rows = run.rows();
  ASSERT_GT(rows.size(), 500u);
  double worst = 0;
  size_t compared = 0;
  for (const auto& r : rows) {
    // the simulator's sample at the same time from the move's start
    const auto it = std::find_if(sim->telemetry.begin(), sim->telemetry.end(), [&](const host::TelemetryRow& x) { return std::abs(x.t - r.t) < 1e-9; });
    if (it == sim->telemetry.end()) continue;
    ++compared;
    for (int i = 0; i < 4; ++i) worst = std::max({worst, std::abs(it->measured[i] - r.measured[i]), std::abs(it->reference[i] - r.reference[i])});
  }
  EXPECT_EQ(compared, rows.size());
  EXPECT_LE(worst, 0.1e-3);
  RecordProperty("worst_difference_m", std::to_string(worst));
}

TEST(Link, ALossyLinkStillCompletesAndItsGapsAreExact) {
  const auto key = key_of(5);
  auto d = make_dcu(key, 2, true);
  Net net(*d, nullptr);
  net.drop = 0.10, net.dup = 0.05, net.reorder = 0.2, net.corrupt = 0.01;
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(finish(net, run, 40));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure()) << std::hex << " status " << d->outputs().status;
  EXPECT_GT(net.corrupted, 3);
  EXPECT_GT(d->unit().counters().crc, 0u);
  EXPECT_GT(s.counters().crc, 0u);
  EXPECT_GT(s.counters().retransmitted + s.counters().knots_resent, 0u);
  EXPECT_GT(run.recovered(), 0u);  // RESEND brought some back
  // the DCU's pace, from its fresh samples alone (a resent one's tick is old), the latest by tick (a
  // sample overtaken on the way is older): 1, to the reordering's 4 ms over the move
  ASSERT_TRUE(s.pace().has_value());
  EXPECT_NEAR(*s.pace(), 1.0, 0.002);
  // the log is exact: every sample the DCU made in the move is in it, or named as lost
  const auto rows = run.rows();
  const auto lost = run.lost();
  EXPECT_EQ(rows.size() + lost.size(), run.expected());
  for (const auto& r : rows) {
    const auto& smp = d->samples()[r.seq - 1];
    ASSERT_EQ(smp.seq, r.seq);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(float(r.measured[i]), smp.measured[i]);
  }
  for (uint32_t q : lost) EXPECT_TRUE(s.gone().count(q) || !s.telemetry().count(q));
  const auto l = d->rig().lengths();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], p.knots.back()[i], 1e-3);
  EXPECT_EQ(d->commands_outside_limits(), 0);
}

TEST(Link, ASerialLinesTimeIsNotTakenForLostKnots) {
  // 921600 baud (92 160 bytes/s): a window of four chunks is 25 ms on the line, and the DCU takes a
  // knot a tick (none on a telemetry tick), 36 ms a chunk. Knots resent there would crowd the line
  // until the heartbeats came too late for the watchdog.
  const auto key = key_of(6);
  auto d = make_dcu(key, 1, false);
  Net net(*d, nullptr);
  net.line_bytes_per_s = 92160;
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(finish(net, run, 20));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure()) << std::hex << " status " << d->outputs().status;
  EXPECT_EQ(s.counters().knots_resent, 0u);
  EXPECT_TRUE(run.lost().empty());
  EXPECT_EQ(d->commands_outside_limits(), 0);
  // and a chunk that is lost is still sent again: one dropped on purpose, the move completes
  auto d2 = make_dcu(key, 1, false);
  Net net2(*d2, nullptr);
  net2.line_bytes_per_s = 92160;
  host::Session s2(key.data());
  const tripod::Lengths l2 = connect(net2, s2);
  const host::Program p2 = plan_program(l2, kTarget);
  host::MoveRun run2(s2, p2, 1);
  bool dropped = false;
  size_t chunk_frame = 0;
  ASSERT_TRUE(net2.until(
      [&] {
        if (!dropped)
          for (size_t k = 0; k < net2.flight.size(); ++k)
            if (net2.flight[k].to_dcu && net2.flight[k].b.size() > 300) {
              chunk_frame = net2.flight[k].b.size();
              net2.flight.erase(net2.flight.begin() + long(k));
              dropped = true;
              break;
            }
        return run2.step(net2.t) == host::MoveRun::Phase::done || run2.phase() == host::MoveRun::Phase::failed;
      },
      20));
  EXPECT_TRUE(dropped);
  ASSERT_EQ(run2.phase(), host::MoveRun::Phase::done) << tripod::message_of(run2.failure());
  EXPECT_GE(s2.counters().knots_rewound, 1u);
  // ... and costs the line about one window again (the chunks behind the lost one, each answered gap,
  // rewind the stream once between them, not once each: nine windows more here)
  EXPECT_LT(double(net2.line_bytes) - double(net.line_bytes), 2.0 * 4 * double(chunk_frame));
}

TEST(Link, ASilentHostPutsTheDcuInItsSafeStateAndANewSessionFinishes) {
  const auto key = key_of(6);
  auto d = make_dcu(key, 3);
  Net net(*d, nullptr);
  auto s = std::make_unique<host::Session>(key.data());
  const tripod::Lengths l0 = connect(net, *s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(*s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::running; }, 5));
  net.until([] { return false; }, 2.0);  // two seconds into the move
  ASSERT_TRUE(d->outputs().status & dcu::kRunning);
  net.host_alive = false;  // killed: not one more frame
  net.until([&] { return (d->outputs().status & dcu::kFaultLatched) != 0; }, 1.0);
  ASSERT_TRUE(d->outputs().status & dcu::kFaultWatchdog);
  const uint64_t after = d->safe_tick() - d->last_frame_tick();
  EXPECT_LE(after, 101u);  // 100 ms of silence, to the tick
  EXPECT_GE(after, 100u);
  net.until([] { return false; }, 0.5);
  EXPECT_TRUE(d->rig().at_rest());
  EXPECT_EQ(d->commands_outside_limits(), 0);
  // a new host: nothing moves until it has read the state and commanded
  net.host_alive = true;
  net.flight.clear();
  auto s2 = std::make_unique<host::Session>(key.data());
  const tripod::Lengths l1 = connect(net, *s2);
  ASSERT_TRUE(s2->last_state()->status & dcu::kFaultWatchdog);
  const uint32_t clr = s2->command(dcu::Op::clear);
  ASSERT_TRUE(net.until([&] { return s2->reply(clr) != nullptr; }, 1));
  EXPECT_EQ(s2->reply(clr)->result(), dcu::Result::ok);
  const host::Program p2 = plan_program(l1, kTarget);
  host::MoveRun run2(*s2, p2, 2);
  ASSERT_TRUE(finish(net, run2, 20));
  ASSERT_EQ(run2.phase(), host::MoveRun::Phase::done) << tripod::message_of(run2.failure());
  const auto l = d->rig().lengths();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], p2.knots.back()[i], 1e-3);
}

// The DCU's clock as the host measures it, against the pace it is run at; and a DCU that keeps less than
// its WELCOME announced, then falls silent, is named so (an emulator short of processor, or a board's
// clock set up wrong), where one at its pace is not
TEST(Link, TheDcusPaceIsMeasuredAndASlowDcusSilenceSaysSo) {
  const auto key = key_of(8);
  for (const double pace : {1.0, 0.95, 0.5}) {
    SCOPED_TRACE(pace);
    auto d = make_dcu(key, 2);  // its WELCOME announces 1
    Net net(*d, nullptr);
    net.speed = pace;
    host::Session s(key.data());
    connect(net, s);
    EXPECT_FALSE(s.pace().has_value());  // less than a second between its ticks yet
    net.until([] { return false; }, 3.0);
    ASSERT_EQ(s.state(), host::Session::State::ready) << tripod::message_of(s.failure());
    ASSERT_TRUE(s.pace().has_value());
    // ticks a wall-clock second, to a tick over the three seconds and the 10 ms between samples
    EXPECT_NEAR(*s.pace(), pace, 0.01);
    // 50 ms of the DCU's frames lost, then asked for again: the resent samples' ticks are old when they
    // come, and are not the pace's (which stays to the 10 ms between samples over the 3 s)
    const uint32_t seen = s.latest()->seq;
    net.mute_to_host_until = net.t + 0.05;
    net.until([] { return false; }, 0.05);
    s.want(seen + 1, seen + uint32_t(0.05 * pace * 100) + 1);
    int frames = 0;
    double worst = 0;
    net.after_host_frame = [&] { ++frames, worst = std::max(worst, std::abs(*s.pace() - pace)); };
    net.until([] { return false; }, 0.1);
    net.after_host_frame = nullptr;
    EXPECT_GE(s.recovered().size(), uint32_t(0.05 * pace * 100));  // the samples made in the 50 ms
    EXPECT_GT(frames, 5);
    EXPECT_LT(worst, 0.005);
    net.dcu_alive = false;
    EXPECT_TRUE(net.until([&] { return s.state() == host::Session::State::lost; }, 1.0));
    ASSERT_TRUE(s.failure());
    EXPECT_EQ(s.failure()->code, tripod::Error::Code::link);
    EXPECT_EQ(tripod::message_of(s.failure()).rfind("no frame from the DCU for 300 ms of its time", 0), 0u) << tripod::message_of(s.failure());
    const bool named = tripod::message_of(s.failure()).find("its clock ran at 0.5 of the wall clock's, not the 1 its WELCOME announced") != std::string::npos;
    EXPECT_EQ(named, pace == 0.5) << tripod::message_of(s.failure());
    EXPECT_EQ(tripod::message_of(s.failure()).find("its clock ran") != std::string::npos, pace < 0.9) << tripod::message_of(s.failure());
  }
}

TEST(Link, WrongKeysForgeriesAndReplaysAreRefusedAndNothingMoves) {
  const auto key = key_of(7), other = key_of(8);
  auto d = make_dcu(key, 4);
  Net net(*d, nullptr);
  const auto rest = d->rig().lengths();
  // a host with another key gets no WELCOME
  host::Session bad(other.data());
  net.host = &bad;
  bad.connect(net.t);
  net.until([&] { return bad.state() != host::Session::State::connecting; }, 3);
  EXPECT_EQ(bad.state(), host::Session::State::failed);
  EXPECT_GT(d->unit().counters().mac, 5u);
  EXPECT_FALSE(d->unit().session_current());
  // a real session, recorded, that runs part of a move and stops
  net.to_dcu_log.clear();
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::running; }, 5));
  net.until([] { return false; }, 1.0);
  run.stop();
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::stopped; }, 5));
  net.until([] { return false; }, 0.5);  // the rods come to rest
  const auto recording = net.to_dcu_log;
  // a second session takes over; then the first one's frames are played again, and forged ones sent
  host::Session s2(key.data());
  connect(net, s2);
  const auto moved = d->rig().lengths();
  const auto before = d->unit().counters();
  for (const auto& f : recording) d->receive(f.data(), f.size());
  std::mt19937_64 rng(9);
  dcu::FrameMac forger;
  forger.set_key(other.data());
  for (int k = 0; k < 200; ++k) {
    // a well-formed frame of the current session under a key that is not the DCU's
    w::Header h;
    h.type = w::kCommand, h.session = s2.session(), h.seq = 1000 + uint32_t(k);
    w::CommandMsg c;
    c.id = 50 + uint32_t(k), c.op = uint8_t(k % 2 ? dcu::Op::estop : dcu::Op::begin), c.program = 9, c.knot_ticks = 5;
    uint8_t pl[16], f[w::kMaxFrame];
    c.encode(pl);
    const size_t n = w::seal(forger, h, pl, 16, f);
    d->receive(f, n);
    // and random bytes with a valid CRC
    std::vector<uint8_t> junk(w::kOverhead + 16);
    for (auto& b : junk) b = uint8_t(rng());
    junk[0] = 1, junk[1] = w::kCommand;
    w::put16(junk.data() + 2, 16);
    w::put32(junk.data() + junk.size() - 4, w::crc32(junk.data(), junk.size() - 4));
    d->receive(junk.data(), junk.size());
  }
  net.until([] { return false; }, 0.5);
  const auto after = d->unit().counters();
  size_t hellos = 0;
  for (const auto& f : recording) hellos += f[1] == w::kHello;
  EXPECT_GT(hellos, 0u);
  EXPECT_EQ(after.challenges - before.challenges, hellos);  // a recorded HELLO: challenged, nothing welcomed
  EXPECT_EQ(after.hellos, before.hellos);
  EXPECT_EQ(after.replay - before.replay, recording.size() - hellos);  // every other recorded frame
  EXPECT_EQ(after.mac - before.mac, 400u);
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);  // no forged ESTOP was taken
  const auto now = d->rig().lengths();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(now[i], moved[i]);
  (void)rest;
}

// HELLO's freshness is the DCU's challenge, not a clock: a HELLO is welcomed only with the current
// challenge, once; every other HELLO whose tag checks is answered with a CHALLENGE and its reason, and
// moves nothing (docs/protocol.md section 2)
TEST(Link, AHelloIsWelcomedOnlyWithTheDcusCurrentChallengeAndOnlyOnce) {
  const auto key = key_of(21);
  auto d = make_dcu(key, 3);
  dcu::FrameMac mac;
  mac.set_key(key.data());
  // a HELLO, and the DCU's one answer to it
  struct Answer { uint8_t type = 0; w::Challenge c; w::Welcome wm; uint64_t session = 0; };
  auto hello = [&](uint64_t challenge, uint8_t nonce, uint32_t seq = 0, uint8_t major = w::kVersion, uint64_t session = 0) {
    w::Hello m;
    m.challenge = challenge, m.major = major;
    std::memset(m.nonce, nonce, sizeof m.nonce);
    uint8_t pl[64], f[w::kMaxFrame];
    const size_t pn = m.encode(pl);
    w::Header h;
    h.type = w::kHello, h.session = session, h.seq = seq;
    d->receive(f, w::seal(mac, h, pl, pn, f));
    Answer a;
    const size_t n = d->next_frame(f);
    EXPECT_EQ(d->next_frame(f), 0u);  // (one answer)
    w::Header ah;
    if (n == 0 || w::open(mac, f, n, false, ah) != w::Refusal::none) return a;
    a.type = ah.type, a.session = ah.session;
    if (ah.type == w::kChallenge) EXPECT_TRUE(a.c.decode(f + w::kHeader, ah.length));
    if (ah.type == w::kWelcome) EXPECT_TRUE(a.wm.decode(f + w::kHeader, ah.length));
    const uint8_t* echoed = ah.type == w::kChallenge ? a.c.host_nonce : a.wm.host_nonce;
    for (int k = 0; k < 16; ++k) EXPECT_EQ(echoed[k], nonce);
    return a;
  };
  const Answer first = hello(0, 1);  // a host's first HELLO has no challenge
  ASSERT_EQ(first.type, w::kChallenge);
  EXPECT_EQ(first.c.reason, w::kChallenged);
  EXPECT_EQ(first.session, 0u);
  EXPECT_NE(first.c.challenge, 0u);
  EXPECT_EQ(d->unit().counters().challenges, 1u);
  EXPECT_EQ(d->unit().counters().hellos, 0u);
  // one off: challenged again (the same challenge), nothing pending
  for (const uint64_t off : std::array<uint64_t, 3>{first.c.challenge + 1, first.c.challenge - 1, first.c.challenge ^ (uint64_t(1) << 63)}) {
    const Answer a = hello(off, 2);
    ASSERT_EQ(a.type, w::kChallenge);
    EXPECT_EQ(a.c.challenge, first.c.challenge);
  }
  EXPECT_EQ(d->unit().counters().hellos, 0u);
  // a HELLO of another major version, or with a seq or a session, is answered with its reason
  const Answer v2 = hello(first.c.challenge, 3, 0, 2);
  ASSERT_EQ(v2.type, w::kChallenge);
  EXPECT_EQ(v2.c.reason, w::kOtherVersion);
  EXPECT_EQ(v2.c.major, w::kVersion);
  EXPECT_EQ(v2.c.minor, w::kMinor);
  const Answer s7 = hello(first.c.challenge, 4, 7);
  ASSERT_EQ(s7.type, w::kChallenge);
  EXPECT_EQ(s7.c.reason, w::kBadHello);
  const Answer sess = hello(first.c.challenge, 4, 0, w::kVersion, 99);
  ASSERT_EQ(sess.type, w::kChallenge);
  EXPECT_EQ(sess.c.reason, w::kBadHello);
  {  // a HELLO framed in major version 2 (its first byte), sealed: answered version too (R 2.2)
    w::Hello m;
    m.major = 2;
    std::memset(m.nonce, 8, sizeof m.nonce);
    uint8_t pl[32], f[w::kMaxFrame];
    m.encode(pl);
    w::Header h;
    h.type = w::kHello;
    size_t n = w::seal(mac, h, pl, 32, f);
    f[0] = 2;
    mac.tag16(f, w::kHeader + 32, f + w::kHeader + 32);
    w::put32(f + n - 4, w::crc32(f, n - 4));
    d->receive(f, n);
    const size_t k = d->next_frame(f);
    w::Header ah;
    ASSERT_EQ(w::open(mac, f, k, false, ah), w::Refusal::none);
    ASSERT_EQ(ah.type, w::kChallenge);
    w::Challenge c;
    ASSERT_TRUE(c.decode(f + w::kHeader, ah.length));
    EXPECT_EQ(c.reason, w::kOtherVersion);
    // and any other frame of major 2 is malformed, unanswered
    h.type = w::kHeartbeat, h.session = 5, h.seq = 1;
    n = w::seal(mac, h, nullptr, 0, f);
    f[0] = 2;
    mac.tag16(f, w::kHeader, f + w::kHeader);
    w::put32(f + n - 4, w::crc32(f, n - 4));
    d->receive(f, n);
    EXPECT_EQ(d->next_frame(f), 0u);
  }
  EXPECT_EQ(d->unit().counters().malformed, 5u);
  EXPECT_EQ(d->unit().counters().hellos, 0u);
  // the challenge: welcomed, in the session both nonces give
  const Answer ok = hello(first.c.challenge, 5);
  ASSERT_EQ(ok.type, w::kWelcome);
  EXPECT_EQ(ok.wm.major, w::kVersion);
  EXPECT_EQ(ok.wm.minor, w::kMinor);
  uint8_t nh[16];
  std::memset(nh, 5, 16);
  EXPECT_EQ(ok.session, dcu::session_id(mac.hmac(), nh, ok.wm.dcu_nonce));
  EXPECT_EQ(d->unit().counters().hellos, 1u);
  // the same HELLO again (a recording): challenged, with a new challenge; a lockout by a HELLO from the
  // future is not possible, there is no time in it
  const Answer again = hello(first.c.challenge, 5);
  ASSERT_EQ(again.type, w::kChallenge);
  EXPECT_NE(again.c.challenge, first.c.challenge);
  EXPECT_EQ(d->unit().counters().hellos, 1u);
  const Answer next = hello(again.c.challenge, 6);
  EXPECT_EQ(next.type, w::kWelcome);
  EXPECT_EQ(d->unit().counters().hellos, 2u);
}

// Two hosts that connect at once each get in: the one whose challenge was taken is challenged again
TEST(Link, TwoHostsConnectingAtOnceAreEachWelcomed) {
  const auto key = key_of(23);
  auto d = make_dcu(key, 3);
  Net net(*d, nullptr);
  host::SessionOptions o;
  o.observe = true;
  host::Session a(key.data(), o), b(key.data(), o);
  net.host = &a, net.host2 = &b;
  a.connect(net.t);
  b.connect(net.t);
  ASSERT_TRUE(net.until([&] { return a.state() == host::Session::State::ready && b.state() == host::Session::State::ready; }, 3));
  EXPECT_EQ(d->unit().counters().hellos, 2u);
  EXPECT_GE(d->unit().counters().challenges, 2u);
}

// The host takes a DCU's frame only with its own session's id, however well it is sealed; and it gives
// a command up after exactly its retries
TEST(Link, TheHostRefusesAnotherSessionsFrameAndGivesUpAfterItsRetries) {
  const auto key = key_of(22);
  auto d = make_dcu(key, 6);
  Net net(*d, nullptr);
  host::SessionOptions o;
  o.link_lost = 5;  // (so that the retries, 25 of 40 ms, run out before the link is lost for its silence)
  host::Session s(key.data(), o);
  connect(net, s);
  dcu::FrameMac mac;
  mac.set_key(key.data());
  const uint32_t id = s.command(dcu::Op::hold);  // queued, not yet sent (the net not polled)
  auto ack = [&](uint64_t session, uint32_t seq) {
    w::AckMsg m;
    m.id = id, m.op = uint8_t(dcu::Op::hold), m.result = uint8_t(dcu::Result::ok);
    uint8_t pl[64], f[w::kMaxFrame];
    const size_t pn = m.encode(pl);
    w::Header h;
    h.type = w::kAck, h.session = session, h.seq = seq;
    const size_t n = w::seal(mac, h, pl, pn, f);
    s.on_frame(f, n, net.t);
  };
  const auto before = s.counters();
  ack(s.session() ^ 1, 1000000);
  EXPECT_EQ(s.reply(id), nullptr) << "an answer of another session was taken";
  EXPECT_EQ(s.counters().replay, before.replay + 1);
  ack(s.session(), 1000001);  // the same answer in the session: taken
  EXPECT_NE(s.reply(id), nullptr);
  // a DCU gone silent: the command is sent once and retransmitted max_retries times, then the link is lost
  net.dcu_alive = false;
  const auto r0 = s.counters().retransmitted;
  s.command(dcu::Op::state);
  net.until([&] { return s.state() == host::Session::State::lost; }, 30);
  EXPECT_EQ(s.state(), host::Session::State::lost);
  EXPECT_EQ(s.counters().retransmitted - r0, uint32_t(o.max_retries)) << tripod::message_of(s.failure());
  EXPECT_NE(tripod::message_of(s.failure()).find("did not answer"), std::string::npos) << tripod::message_of(s.failure());
  ASSERT_TRUE(s.failure());
  EXPECT_EQ(s.failure()->code, tripod::Error::Code::link);
}

TEST(Link, ANewSessionHoldsARunningMoveAndTheOldOneIsRefused) {
  const auto key = key_of(9);
  auto d = make_dcu(key, 5);
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::running; }, 5));
  net.until([] { return false; }, 1.0);
  // a second host connects while the first goes on sending
  host::Session s2(key.data());
  net.host2 = &s;
  const uint32_t before = d->unit().counters().replay;
  connect(net, s2);
  // the new host's first STATE already shows the hold (R 4.12: ahead of its commands)
  ASSERT_TRUE(s2.last_state().has_value());
  EXPECT_TRUE(s2.last_state()->status & dcu::kHolding);
  net.until([] { return false; }, 0.5);
  EXPECT_TRUE(d->outputs().status & dcu::kHolding);
  EXPECT_EQ(d->outputs().kappa, 0.0f);
  EXPECT_TRUE(d->outputs().status & dcu::kRunning);  // held, not dropped
  // the first host's frames are all refused as replay, and it loses the link
  net.until([&] { return s.state() == host::Session::State::lost; }, 2);
  EXPECT_EQ(s.state(), host::Session::State::lost);
  EXPECT_GT(d->unit().counters().replay, before + 10);
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);
}

TEST(Link, ARetransmittedCommandIsAppliedOnce) {
  const auto key = key_of(10);
  auto d = make_dcu(key, 6);
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::running; }, 5));
  // HOLD, RESUME, then the HOLD's frame again (a new sequence number, the same id): answered, not applied
  const uint32_t hold = s.command(dcu::Op::hold);
  ASSERT_TRUE(net.until([&] { return s.reply(hold) != nullptr; }, 1));
  std::vector<uint8_t> hold_frame;
  for (const auto& f : net.to_dcu_log)
    if (f[1] == w::kCommand && w::get32(f.data() + w::kHeader) == hold) hold_frame = f;
  ASSERT_FALSE(hold_frame.empty());
  const uint32_t resume = s.command(dcu::Op::resume);
  ASSERT_TRUE(net.until([&] { return s.reply(resume) != nullptr; }, 1));
  EXPECT_EQ(s.reply(resume)->result(), dcu::Result::ok);
  // re-seal the HOLD command with a fresh sequence number of the session
  w::Header h;
  w::open(host::SodiumMac(key.data()), hold_frame.data(), hold_frame.size(), true, h);
  ASSERT_EQ(h.type, w::kCommand);
  h.seq = w::get32(net.to_dcu_log.back().data() + 12) + 3;  // ahead of the host's, within the window
  uint8_t f[w::kMaxFrame];
  const size_t n = w::seal(host::SodiumMac(key.data()), h, hold_frame.data() + w::kHeader, 16, f);
  EXPECT_TRUE(d->receive(f, n));
  net.until([] { return false; }, 0.5);
  EXPECT_FALSE(d->outputs().status & dcu::kHolding);  // the old HOLD was not applied again
  EXPECT_GT(d->outputs().kappa, 0.5f) << std::hex << d->outputs().status;
}

TEST(Link, AnObserverLooksWithoutTakingOver) {
  const auto key = key_of(11);
  auto d = make_dcu(key, 8);
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1);
  ASSERT_TRUE(net.until([&] { return run.step(net.t) == host::MoveRun::Phase::running; }, 5));
  net.until([] { return false; }, 1.0);
  host::SessionOptions o;
  o.observe = true;
  host::Session look(key.data(), o);
  net.host2 = &look;
  look.connect(net.t);
  ASSERT_TRUE(net.until([&] { return look.state() == host::Session::State::ready; }, 1));
  const uint32_t id = look.command(dcu::Op::state);
  ASSERT_TRUE(net.until([&] { return look.reply(id) != nullptr; }, 1));
  EXPECT_TRUE(look.reply(id)->state.status & dcu::kRunning);
  EXPECT_GT(look.reply(id)->state.clock, 0u);
  // the move goes on under its own host, to its end, its telemetry all there at the first time of asking
  ASSERT_TRUE(finish(net, run, 20));
  EXPECT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  EXPECT_EQ(s.state(), host::Session::State::ready);
  EXPECT_EQ(run.recovered(), 0u);
  EXPECT_EQ(run.received(), run.expected());
  EXPECT_TRUE(look.telemetry().empty());  // none of it went to the observer
}

TEST(Link, ALossyLinkOverManySeedsNeverStalls) {
  // the same lossy link with twenty seeds of its own: every move completes within a generous time
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const auto key = key_of(uint8_t(20 + seed));
    auto d = make_dcu(key, seed);
    Net net(*d, nullptr);
    net.rng.seed(seed * 7919);
    net.drop = 0.10, net.dup = 0.05, net.reorder = 0.2, net.corrupt = 0.01;
    host::Session s(key.data());
    const tripod::Lengths l0 = connect(net, s);
    const host::Program p = plan_program(l0, kTarget);
    host::MoveRun run(s, p, 1);
    const bool ended = finish(net, run, 30);
    ASSERT_TRUE(ended) << "seed " << seed << ": stuck in phase " << int(run.phase()) << ", status " << std::hex << d->outputs().status
                       << std::dec << ", knots taken " << s.knots_taken() << " of " << s.knots_total() << ", clock " << d->outputs().clock;
    ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << "seed " << seed << ": " << tripod::message_of(run.failure()) << " status " << std::hex << run.fault_status();
  }
}

// --- the turntable's EPOS, through its frames -------------------------------------------------------

TEST(Link, TheTurntableTurnsThroughTheEposFramesDuringAMove) {
  const auto key = key_of(21);
  auto d = make_dcu(key, 1, true);
  ASSERT_TRUE(d->unit().has_epos());
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1, 0.5);
  ASSERT_TRUE(finish(net, run, 20));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  // the simulated drive turned the turntable there, commanded in profile position mode over its line
  const sim::EposSim* ep = d->rig().epos();
  ASSERT_NE(ep, nullptr);
  EXPECT_EQ(ep->state(), sim::EposSim::State::operation_enabled);
  EXPECT_EQ(ep->mode(), 1);
  EXPECT_GE(ep->counters().setpoints, 1u);
  EXPECT_EQ(ep->counters().crc_errors + ep->counters().unknown_opcodes + ep->counters().frame_timeouts, 0u);
  EXPECT_NEAR(d->rig().yaw(), 0.5, 1e-3);
  // the profile the DCU asked for: 0.5 rad/s and 1 rad/s^2 at the motor, 100:1
  EXPECT_EQ(ep->profile_velocity(), uint32_t(std::lround(0.5 * 100 * 60 / (2 * M_PI))));
  EXPECT_EQ(ep->profile_acceleration(), uint32_t(std::lround(1.0 * 100 * 60 / (2 * M_PI))));
  const auto& n = d->unit().epos().counters();
  EXPECT_EQ(n.crc_errors + n.timeouts + n.failures + n.sdo_errors, 0u);
  EXPECT_FALSE(d->unit().epos().fault());
  // the DCU's telemetry reports the angle the EPOS reads
  const auto rows = run.rows();
  ASSERT_FALSE(rows.empty());
  EXPECT_NEAR(rows.back().turntable, 0.5, 1e-3);
  EXPECT_NEAR(rows.back().turntable_target, 0.5, 1e-6);
  // the rods still end where the program does
  const auto l = d->rig().lengths();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(l[i], p.knots.back()[i], 1e-3);
}

TEST(Link, AnEposFaultStopsTheMoveAndClearBringsTheTurntableBack) {
  const auto key = key_of(22);
  // the drive reports a following error 2 s after start-up: the move is under way by then
  auto d = make_dcu(key, 1, false, {sim::Fault{sim::Fault::Kind::turntable, 1, 2.0}});
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1, 1.0);
  ASSERT_TRUE(finish(net, run, 20));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::failed);
  EXPECT_TRUE(run.fault_status() & dcu::kFaultTurntable) << tripod::message_of(run.failure());
  // the safe state within a few of the client's polls of the drive (10 ms each)
  ASSERT_GT(d->safe_tick(), 2000u);
  EXPECT_LT(d->safe_tick(), 2000u + 30u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(d->outputs().duty[i], 0.f);
  EXPECT_TRUE(d->outputs().turntable_halt);
  // TURNTABLE is refused while the drive is in fault; CLEAR resets the drive too, and it turns again
  uint32_t id = s.command(dcu::Op::turntable, 0, 0, 0.2f);
  ASSERT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  EXPECT_EQ(s.reply(id)->result(), dcu::Result::fault);
  id = s.command(dcu::Op::clear);
  ASSERT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  ASSERT_EQ(s.reply(id)->result(), dcu::Result::ok);
  ASSERT_TRUE(net.until([&] { return !d->unit().epos().fault() && d->unit().epos().ready(); }, 1.0));
  EXPECT_EQ(d->rig().epos()->state(), sim::EposSim::State::operation_enabled);
  id = s.command(dcu::Op::turntable, 0, 0, 0.2f);
  ASSERT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  ASSERT_EQ(s.reply(id)->result(), dcu::Result::ok);
  ASSERT_TRUE(net.until([&] { return std::abs(d->rig().yaw() - 0.2) < 1e-3 && d->unit().epos().target_reached(); }, 10.0));
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);
}

TEST(Link, ADeadEposLineStopsTheMoveWithinTheClientsTimeout) {
  const auto key = key_of(23);
  auto d = make_dcu(key, 1, false, {sim::Fault{sim::Fault::Kind::epos_line, 1, 2.0}});
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 1, 1.0);
  ASSERT_TRUE(finish(net, run, 20));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::failed);
  EXPECT_TRUE(run.fault_status() & dcu::kFaultTurntable) << tripod::message_of(run.failure()) << " status " << std::hex << run.fault_status() << " at "
                                                         << std::dec << d->safe_tick();
  EXPECT_TRUE(d->unit().epos().link_fault());
  // no answer for the client's 50 ticks: the safe state then, and not before the line died
  ASSERT_GT(d->safe_tick(), 2000u);
  EXPECT_LE(d->safe_tick(), 2000u + 55u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(d->outputs().duty[i], 0.f);
}

// --- the defects an independent host found (issue 22), each against the unit frame by frame -----------

namespace {

// A host written out by hand: a session opened by HELLO, CHALLENGE, HELLO, WELCOME, then frames sealed
// with their numbers, and the DCU's answers collected after each tick
struct RawHost {
  sim::VirtualDcu& d;
  dcu::FrameMac mac;
  uint64_t session = 0;
  uint32_t seq = 0, peer = 1;
  struct In { w::Header h; std::vector<uint8_t> p; };
  std::vector<In> in;
  RawHost(sim::VirtualDcu& dcu, const std::array<uint8_t, 32>& key) : d(dcu) { mac.set_key(key.data()); }
  void collect() {
    uint8_t f[w::kMaxFrame];
    size_t n;
    uint32_t to = 0;
    while ((n = d.next_frame(f, &to))) {
      w::Header h;
      if (to == peer && w::open(mac, f, n, false, h) == w::Refusal::none) in.push_back({h, std::vector<uint8_t>(f + w::kHeader, f + w::kHeader + h.length)});
    }
  }
  void raw(uint8_t type, const uint8_t* pl, size_t n, uint64_t s, uint32_t q) {
    w::Header h;
    h.type = type, h.session = s, h.seq = q;
    uint8_t f[w::kMaxFrame];
    d.receive(f, w::seal(mac, h, pl, n, f), peer);
  }
  void frame(uint8_t type, const uint8_t* pl, size_t n) { raw(type, pl, n, session, ++seq); }
  bool beat = true;  // a HEARTBEAT every 10 ms of a session (the watchdog's 100 ms)
  void run(double s) {  // tick by tick, as the main loop sends (the unit holds 8 frames to send)
    for (uint64_t end = d.ticks() + uint64_t(s * d.rate()); d.ticks() < end;) {
      d.run_to(d.ticks() + 1), collect();
      if (beat && session && d.ticks() % 10 == 0) frame(w::kHeartbeat, nullptr, 0);
    }
  }
  bool open_session() {
    w::Hello m;
    for (int k = 0; k < 16; ++k) m.nonce[k] = uint8_t(k + 7 * peer);
    uint8_t pl[32];
    for (int round = 0; round < 2; ++round) {
      in.clear();
      m.encode(pl);
      raw(w::kHello, pl, 32, 0, 0);
      collect();
      if (in.size() != 1) return false;
      if (in[0].h.type == w::kWelcome) {
        w::Welcome wm;
        wm.decode(in[0].p.data(), in[0].p.size());
        session = in[0].h.session, seq = 0;
        in.clear();
        frame(w::kHeartbeat, nullptr, 0);  // makes it current
        return session == dcu::session_id(mac.hmac(), m.nonce, wm.dcu_nonce);
      }
      w::Challenge c;
      c.decode(in[0].p.data(), in[0].p.size());
      m.challenge = c.challenge;
    }
    return false;
  }
  void command(uint32_t id, dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0) {
    w::CommandMsg c;
    c.id = id, c.op = uint8_t(op), c.program = program, c.knot_ticks = knot_ticks;
    uint8_t pl[16];
    c.encode(pl);
    frame(w::kCommand, pl, 16);
  }
  std::vector<In> of(uint8_t type) const {
    std::vector<In> r;
    for (const auto& x : in) if (x.h.type == type) r.push_back(x);
    return r;
  }
};

}  // namespace

// Defect 2: RESENDs that arrive together are each answered, in turn (eight at a time; one more is
// dropped and counted busy)
TEST(Link, ResendsArrivingTogetherAreEachAnswered) {
  const auto key = key_of(41);
  auto d = make_dcu(key, 2);
  RawHost h(*d, key);
  ASSERT_TRUE(h.open_session());
  h.run(0.5);  // some 50 samples made
  h.in.clear();
  for (uint32_t q = 10; q < 18; ++q) {  // eight RESENDs of one sample each, in one breath
    w::Resend r;
    r.first = q, r.count = 1;
    uint8_t pl[8];
    r.encode(pl);
    h.frame(w::kResend, pl, 8);
  }
  w::Resend far;
  far.first = 1000000, far.count = 3;  // a ninth: more than the DCU holds
  uint8_t pl[8];
  far.encode(pl);
  h.frame(w::kResend, pl, 8);
  h.run(0.05);
  std::set<uint32_t> resent;
  for (const auto& x : h.of(w::kTelemetry)) {
    w::TelemetryMsg t;
    ASSERT_TRUE(t.decode(x.p.data(), x.p.size()));
    if (t.flags & 1) resent.insert(t.seq);
  }
  EXPECT_EQ(resent, (std::set<uint32_t>{10, 11, 12, 13, 14, 15, 16, 17}));
  EXPECT_TRUE(h.of(w::kGone).empty());
  EXPECT_EQ(d->unit().counters().busy, 1u);
  // with room again, samples not yet made come back as one GONE
  h.in.clear();
  h.frame(w::kResend, pl, 8);
  h.run(0.02);
  ASSERT_EQ(h.of(w::kGone).size(), 1u);
  w::Gone g;
  g.decode(h.of(w::kGone)[0].p.data(), 12);
  EXPECT_EQ(g.first, 1000000u);
  EXPECT_EQ(g.count, 3u);
}

// Defect 3: every KNOTS frame is answered, the ones beyond the DCU's queue at once with `busy`
TEST(Link, EveryKnotsFrameIsAnsweredAndThoseBeyondTheQueueAreBusy) {
  const auto key = key_of(42);
  auto d = make_dcu(key, 3);
  RawHost h(*d, key);
  ASSERT_TRUE(h.open_session());
  h.command(1, dcu::Op::begin, 7, 5);
  h.run(0.01);
  ASSERT_EQ(h.of(w::kAck).size(), 1u);
  w::AckMsg begun;
  begun.decode(h.of(w::kAck)[0].p.data(), 24);
  ASSERT_EQ(begun.result, uint8_t(dcu::Result::ok)) << dcu::result_name(dcu::Result(begun.result));
  h.in.clear();
  const auto l = d->rig().lengths();
  const int frames = 12;
  for (int k = 0; k < frames; ++k) {  // twelve frames of 32 knots where the rods stand, back to back
    std::vector<float> v(32 * 4);
    for (int j = 0; j < 32; ++j)
      for (int i = 0; i < 4; ++i) v[4 * j + i] = float(l[i]);
    w::KnotsMsg m;
    m.program = 7, m.first = uint32_t(32 * k), m.count = 32;
    uint8_t pl[w::kMaxPayload];
    h.frame(w::kKnots, pl, m.encode(pl, v.data()));
  }
  h.command(2, dcu::Op::state);  // a command behind them: it has room of its own
  h.collect();
  const uint32_t queue = dcu::Unit<float>::kKnotFrames;
  EXPECT_TRUE(h.of(w::kAck).empty());  // (not busy)
  auto acks = h.of(w::kKnotsAck);
  ASSERT_EQ(acks.size(), size_t(frames) - queue);  // the ones beyond the queue: answered at once
  for (const auto& x : acks) {
    w::KnotsAck a;
    a.decode(x.p.data(), x.p.size());
    EXPECT_EQ(a.result, uint8_t(dcu::Result::busy));
    EXPECT_EQ(a.next, 0u);
  }
  h.in.clear();
  h.run(0.5);
  EXPECT_EQ(h.of(w::kState).size(), 1u);
  acks = h.of(w::kKnotsAck);
  ASSERT_EQ(acks.size(), size_t(queue));  // and the others when taken
  uint32_t next = 0;
  for (const auto& x : acks) {
    w::KnotsAck a;
    a.decode(x.p.data(), x.p.size());
    EXPECT_EQ(a.result, uint8_t(dcu::Result::ok));
    next = a.next;
  }
  EXPECT_EQ(next, 32 * queue);
  EXPECT_EQ(d->unit().counters().busy, uint32_t(frames) - queue);
}

// Defect 4: a RELEASE whose ACK was lost, sent again, is answered again; nothing else of the released
// session is taken
TEST(Link, ARetransmittedReleaseIsAnsweredAgainAfterTheSessionEnds) {
  const auto key = key_of(43);
  auto d = make_dcu(key, 4);
  RawHost h(*d, key);
  ASSERT_TRUE(h.open_session());
  h.beat = false;
  h.command(1, dcu::Op::release);
  h.run(0.01);
  ASSERT_EQ(h.of(w::kAck).size(), 1u);
  EXPECT_FALSE(d->unit().session_current());
  h.in.clear();  // (as if lost)
  h.command(1, dcu::Op::release);  // again, a new frame
  h.run(0.01);
  const auto acks = h.of(w::kAck);
  ASSERT_EQ(acks.size(), 1u);
  w::AckMsg a;
  a.decode(acks[0].p.data(), acks[0].p.size());
  EXPECT_EQ(a.id, 1u);
  EXPECT_EQ(a.op, uint8_t(dcu::Op::release));
  EXPECT_EQ(a.result, uint8_t(dcu::Result::ok));
  EXPECT_EQ(acks[0].h.session, h.session);
  EXPECT_FALSE(d->unit().session_current());  // still over
  // but nothing else: another command, a heartbeat, the RELEASE's own frame again
  const auto before = d->unit().counters().replay;
  h.in.clear();
  h.command(2, dcu::Op::state);
  h.frame(w::kHeartbeat, nullptr, 0);
  h.command(1, dcu::Op::hold);  // (RELEASE's id, another op)
  h.run(0.05);
  EXPECT_EQ(d->unit().counters().replay, before + 3);
  EXPECT_TRUE(h.in.empty());
  EXPECT_FALSE(d->unit().session_current());
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);  // the watchdog stays disarmed
}

// Defect 11: a retransmission is the same command byte for byte; the last id with another command is
// refused `stale` and not applied
TEST(Link, TheLastIdWithAnotherCommandIsStaleNotARetransmission) {
  const auto key = key_of(44);
  auto d = make_dcu(key, 5);
  RawHost h(*d, key);
  ASSERT_TRUE(h.open_session());
  h.command(1, dcu::Op::state);
  h.run(0.01);
  ASSERT_EQ(h.of(w::kState).size(), 1u);
  h.in.clear();
  h.command(1, dcu::Op::estop);  // the STATE's id: not applied, answered stale
  h.run(0.01);
  ASSERT_EQ(h.of(w::kAck).size(), 1u);
  ASSERT_TRUE(h.of(w::kState).empty());
  w::AckMsg a;
  a.decode(h.of(w::kAck)[0].p.data(), 24);
  EXPECT_EQ(a.result, uint8_t(dcu::Result::stale));
  EXPECT_EQ(a.op, uint8_t(dcu::Op::estop));
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);
  h.in.clear();
  h.command(1, dcu::Op::state);  // the same STATE again: answered afresh
  h.run(0.01);
  EXPECT_EQ(h.of(w::kState).size(), 1u);
  h.in.clear();
  h.command(0, dcu::Op::estop);  // id 0: never new, answered stale
  h.run(0.01);
  ASSERT_EQ(h.of(w::kAck).size(), 1u);
  a.decode(h.of(w::kAck)[0].p.data(), 24);
  EXPECT_EQ(a.result, uint8_t(dcu::Result::stale));
  EXPECT_FALSE(d->outputs().status & dcu::kFaultLatched);
  h.in.clear();
  h.command(2, dcu::Op::estop);  // a new id: applied
  h.run(0.01);
  EXPECT_TRUE(d->outputs().status & dcu::kFaultLatched);
}

// Defect 13: a final run of exactly 254 non-zero bytes is closed by one more code byte, 01
// (docs/protocol.md section 1.1)
TEST(Wire, AFinal254ByteRunIsClosedByTheCode01) {
  const std::vector<uint8_t> v(254, 0x5A);
  uint8_t enc[300], dec[300];
  const size_t m = w::cobs_encode(v.data(), v.size(), enc);
  ASSERT_EQ(m, 256u);
  EXPECT_EQ(enc[0], 0xFF);
  EXPECT_EQ(enc[255], 0x01);
  EXPECT_EQ(w::cobs_decode(enc, m, dec), 254u);
  // and one after a zero: 00 then 254 bytes
  std::vector<uint8_t> z(255, 0x5A);
  z[0] = 0;
  const size_t m2 = w::cobs_encode(z.data(), z.size(), enc);
  ASSERT_EQ(m2, 257u);
  EXPECT_EQ(enc[0], 0x01);
  EXPECT_EQ(enc[1], 0xFF);
  EXPECT_EQ(enc[256], 0x01);
  ASSERT_EQ(w::cobs_decode(enc, m2, dec), 255u);
  EXPECT_TRUE(std::equal(z.begin(), z.end(), dec));
}

// Defect 5: a sender MUST lead each frame with a zero. Garbage without a zero after it (line noise
// before the frame) joins the frame that follows and both are lost; with the leading zero the frame
// gets through. The DCU's own stream frames are led and ended by a zero
TEST(Wire, TheLeadingZeroKeepsAFrameAfterGarbage) {
  const auto key = key_of(3);
  dcu::FrameMac mac;
  mac.set_key(key.data());
  w::Header h;
  h.type = w::kHeartbeat, h.session = 5, h.seq = 1;
  uint8_t f[w::kMaxFrame], e[w::kMaxEncoded];
  const size_t n = w::seal(mac, h, nullptr, 0, f);
  const size_t m = w::cobs_encode(f, n, e);
  auto frames_from = [&](bool leading_zero) {
    w::StreamDecoder d;
    int good = 0;
    std::vector<uint8_t> s = {0x13, 0x37, 0x42};  // noise, after the last frame's zero
    if (leading_zero) s.push_back(0);
    s.insert(s.end(), e, e + m);
    s.push_back(0);
    for (uint8_t b : s)
      if (d.push(b)) {
        w::Header g;
        good += w::open(mac, d.frame(), d.size(), true, g) == w::Refusal::none;
      }
    return good;
  };
  EXPECT_EQ(frames_from(false), 0);
  EXPECT_EQ(frames_from(true), 1);
  // the unit's stream frames: 00, COBS, 00
  auto d = make_dcu(key, 2);
  RawHost raw(*d, key);
  w::Hello hm;
  uint8_t pl[32];
  hm.encode(pl);
  raw.raw(w::kHello, pl, 32, 0, 0);
  uint8_t out[dcu::Unit<float>::kTxFrame + 8];
  const size_t k = d->next_stream(out);
  ASSERT_GT(k, 2u);
  EXPECT_EQ(out[0], 0);
  EXPECT_EQ(out[k - 1], 0);
  EXPECT_TRUE(std::find(out + 1, out + k - 1, 0) == out + k - 1);
}

// Defect 13: BEGIN may reuse the id of a discarded program (only the current one's is refused)
TEST(Link, BeginMayReuseADiscardedProgramsId) {
  const auto key = key_of(45);
  auto d = make_dcu(key, 6);
  RawHost h(*d, key);
  ASSERT_TRUE(h.open_session());
  auto result_of = [&](uint32_t id, dcu::Op op, uint32_t program, uint16_t kt) {
    h.in.clear();
    h.command(id, op, program, kt);
    h.run(0.01);
    const auto acks = h.of(w::kAck);
    if (acks.size() != 1) return -1;
    w::AckMsg a;
    a.decode(acks[0].p.data(), 24);
    return int(a.result);
  };
  EXPECT_EQ(result_of(1, dcu::Op::begin, 3, 5), int(dcu::Result::ok));
  EXPECT_EQ(result_of(2, dcu::Op::begin, 3, 5), int(dcu::Result::program));  // the current one's id
  EXPECT_EQ(result_of(3, dcu::Op::stop, 0, 0), int(dcu::Result::ok));       // discarded
  EXPECT_EQ(result_of(4, dcu::Op::begin, 3, 5), int(dcu::Result::ok));      // and taken again
}

// --- the DCU configured at run time (CONFIG, protocol 1.1) ----------------------------------------

namespace {
// the robot file's record, with one of its settings changed
host::DcuRecord record_of(const tripod::Robot& r) {
  auto rec = host::dcu_record(r);
  EXPECT_TRUE(rec.ok()) << (rec.ok() ? "" : rec.error().message);
  return *rec;
}
tripod::Robot with_range(const tripod::Robot& r, int link, double lo, double hi) {
  tripod::RobotSpec s = r.spec;
  s.length[link] = {lo, hi};
  for (auto& m : s.sensor) m.given = true;  // (the sensors stay as mounted: their maps do not follow the range)
  auto out = tripod::make_robot(s);
  EXPECT_TRUE(out.ok()) << (out.ok() ? "" : out.error().message);
  return *out;
}
const host::Reply* wait_reply(Net& net, host::Session& s, uint32_t id) {
  net.until([&] { return s.reply(id) != nullptr; }, 2.0);
  return s.reply(id);
}
}  // namespace

TEST(Config, TheRecordRoundTripsAndEveryDamageIsRefusedForItsReason) {
  namespace rc = dcu::record;
  const host::DcuRecord rec = record_of(paper_robot());
  rc::Contents c;
  ASSERT_EQ(rc::decode(rec.bytes, rc::kRecordSize, c), rc::Check::ok);
  // the fields are the robot file's (host::dcu_config), bit for bit
  const auto want = host::dcu_config<float>(paper_robot());
  ASSERT_TRUE(want.ok());
  EXPECT_EQ(std::memcmp(&c.core.l_max, &want->l_max, sizeof want->l_max), 0);
  EXPECT_EQ(c.core.watchdog_steps, want->watchdog_steps);
  EXPECT_EQ(c.core.adc_scale[3], want->adc_scale[3]);
  EXPECT_EQ(c.core.speed_window, want->speed_window);
  EXPECT_EQ(c.core.slope_window, want->slope_window);
  EXPECT_EQ(c.core.contour, want->contour);
  EXPECT_TRUE(c.has_turntable);
  const auto h = host::robot_hash(paper_robot().spec);
  EXPECT_EQ(std::memcmp(c.robot, h.data(), 32), 0);
  // encoding what was decoded gives the same bytes
  uint8_t again[rc::kRecordSize];
  rc::encode(c, again);
  EXPECT_EQ(std::memcmp(again, rec.bytes, rc::kRecordSize), 0);
  // cut short, by every length down to nothing
  for (size_t n : {size_t(0), size_t(8), size_t(44), rc::kRecordSize - 1}) EXPECT_EQ(rc::decode(rec.bytes, n, c), rc::Check::short_record) << n;
  // one byte changed anywhere: its hash no longer checks (or, in the header, what it names)
  for (size_t i = 0; i < rc::kRecordSize; ++i) {
    uint8_t b[rc::kRecordSize];
    std::memcpy(b, rec.bytes, sizeof b);
    b[i] ^= 0x01;
    const rc::Check ck = rc::decode(b, sizeof b, c);
    const rc::Check expect = i < 8 ? rc::Check::magic : i < 10 ? rc::Check::version : i < 12 ? rc::Check::size : rc::Check::hash;
    ASSERT_EQ(ck, expect) << "byte " << i;
  }
  // another version (0, 3), its hash made again: refused for its version
  for (uint16_t v : {uint16_t(0), uint16_t(3)}) {
    uint8_t b[rc::kRecordSize];
    std::memcpy(b, rec.bytes, sizeof b);
    w::put16(b + 8, v);
    dcu::sha256(b, rc::kHashAt, b + rc::kHashAt);
    EXPECT_EQ(rc::decode(b, sizeof b, c), rc::Check::version) << v;
  }
  // the homing's fields (version 2): the flag and the two speeds round-trip, at bytes 244 and 248
  {
    rc::Contents h;
    ASSERT_EQ(rc::decode(rec.bytes, rc::kRecordSize, h), rc::Check::ok);
    h.core.home_required = true, h.core.home_switch_speed = 0.125f, h.core.home_zero_speed = 0.03125f;
    uint8_t b[rc::kRecordSize];
    rc::encode(h, b);
    EXPECT_EQ(w::getf(b + 244), 0.125f);
    EXPECT_EQ(w::getf(b + 248), 0.03125f);
    EXPECT_EQ(w::get32(b + 236) & 4u, 4u);  // flags bit 2
    rc::Contents back;
    ASSERT_EQ(rc::decode(b, sizeof b, back), rc::Check::ok);
    EXPECT_TRUE(back.core.home_required);
    EXPECT_TRUE(back.turntable.require_homing);
    EXPECT_EQ(back.core.home_switch_speed, 0.125f);
    EXPECT_EQ(back.core.home_zero_speed, 0.03125f);
    // a homing required of a turntable without its controller, a speed above the turntable's, a negative
    // one, a flag bit not defined: refused for their values
    for (int k = 0; k < 4; ++k) {
      rc::Contents bad = back;
      if (k == 0) bad.has_turntable = false;
      if (k == 1) bad.core.home_switch_speed = bad.core.turntable_velocity * 1.01f;
      if (k == 2) bad.core.home_zero_speed = -0.01f;
      rc::encode(bad, b);
      if (k == 3) w::put32(b + 236, w::get32(b + 236) | 8u), dcu::sha256(b, rc::kHashAt, b + rc::kHashAt);
      EXPECT_EQ(rc::decode(b, sizeof b, c), rc::Check::values) << k;
    }
    // version 1 (a protocol 1.1 host's): read without homing when bytes 244..251 are 0 and flag bit 2 is
    // clear; refused for its values otherwise
    for (int k = 0; k < 3; ++k) {
      rc::Contents v1 = back;
      v1.core.home_required = k == 2;
      v1.turntable.require_homing = k == 2;
      v1.core.home_switch_speed = v1.core.home_zero_speed = k == 1 ? 0.1f : 0.0f;
      rc::encode(v1, b);
      w::put16(b + 8, 1);
      dcu::sha256(b, rc::kHashAt, b + rc::kHashAt);
      rc::Contents got;
      EXPECT_EQ(rc::decode(b, sizeof b, got), k == 0 ? rc::Check::ok : rc::Check::values) << k;
      if (k == 0) {
        EXPECT_FALSE(got.core.home_required);
        EXPECT_EQ(got.core.home_switch_speed, 0.f);
      }
    }
  }
  // a whole record of a value the core refuses (a NaN soft margin, a watchdog of 0): refused for its values
  for (int k = 0; k < 3; ++k) {
    rc::Contents bad;
    ASSERT_EQ(rc::decode(rec.bytes, rc::kRecordSize, bad), rc::Check::ok);
    if (k == 0) bad.core.soft_margin = std::numeric_limits<float>::quiet_NaN();
    if (k == 1) bad.core.watchdog_steps = 0;
    if (k == 2) bad.turntable.counts_per_rad = -1;
    uint8_t b[rc::kRecordSize];
    rc::encode(bad, b);
    EXPECT_EQ(rc::decode(b, sizeof b, c), rc::Check::values) << k;
  }
}

// A new board: no configuration, its drives off, until a host's CONFIG; then the record's limits are the
// DCU's own, enforced whatever the host streams; damaged records and records at the wrong time are refused
// and change nothing
TEST(Config, AnUnconfiguredDcuDrivesNothingUntilConfiguredAndThenEnforcesTheRecordsLimits) {
  const auto key = key_of(21);
  sim::VirtualDcuOptions o;
  o.unconfigured = true;
  o.keep_telemetry = true;
  dcu::Identity id;
  const uint8_t entropy[4] = {4, 5, 6, 7};
  auto made = sim::VirtualDcu::make(paper_robot(), o, key.data(), id, entropy, sizeof entropy);
  ASSERT_TRUE(made.ok());
  sim::VirtualDcu& d = *made.value();
  Net net(d, nullptr);
  // a second alone: nothing driven, nothing outside the limits (an unconfigured unit makes no telemetry:
  // a host stays only as long as it keeps asking)
  net.until([] { return false; }, 1.0);
  EXPECT_EQ(d.last_driven_tick(), 0u);
  EXPECT_EQ(d.commands_outside_limits(), 0);
  EXPECT_TRUE(d.outputs().status & dcu::kFaultLatched);
  host::Session s(key.data());
  const tripod::Lengths seen = connect(net, s);  // (a look works unconfigured: it reads no lengths)
  for (int i = 0; i < 4; ++i) EXPECT_EQ(seen[i], 0.0);
  EXPECT_TRUE(s.welcome().status & dcu::kUnconfigured);
  const tripod::Lengths l0 = o.start;
  for (int i = 0; i < 32; ++i) ASSERT_EQ(s.welcome().robot_hash[i], 0);
  // a program's commands are refused, and over a second nothing is driven
  const host::Program p = plan_program(l0, kTarget);
  const uint32_t begin = s.command(dcu::Op::begin, 5, p.knot_ticks);
  const host::Reply* rb = wait_reply(net, s, begin);
  ASSERT_NE(rb, nullptr);
  EXPECT_EQ(rb->result(), dcu::Result::state);
  // the move's first rod to change beyond a limit between where it is and where the move takes it
  int link = 0;
  for (int i = 0; i < 4; ++i)
    if (std::abs(p.knots.back()[i] - l0[i]) > std::abs(p.knots.back()[link] - l0[link])) link = i;
  const double mid = (l0[link] + p.knots.back()[link]) / 2;
  const bool up = p.knots.back()[link] > l0[link];
  const tripod::Robot& paper = paper_robot();
  const tripod::Robot narrow = with_range(paper, link, up ? paper.spec.length[link].min : mid, up ? mid : paper.spec.length[link].max);
  const host::DcuRecord rec = record_of(narrow);
  // a damaged record: refused `value`, the unit still unconfigured
  {
    host::DcuRecord bad = rec;
    bad.bytes[100] ^= 0x40;
    const host::Reply* r = wait_reply(net, s, s.configure(bad.bytes));
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->result(), dcu::Result::value);
    EXPECT_FALSE(d.unit().configured());
  }
  // the narrow robot's record taken: the DCU's range is the record's
  const host::Reply* r = wait_reply(net, s, s.configure(rec.bytes));
  ASSERT_NE(r, nullptr);
  ASSERT_EQ(r->result(), dcu::Result::ok);
  EXPECT_EQ(r->ack.op, uint8_t(dcu::Op::configure));
  net.until([] { return false; }, 0.05);
  EXPECT_TRUE(d.unit().configured());
  EXPECT_FLOAT_EQ(d.config().l_max[link], float(narrow.spec.length[link].max));
  EXPECT_FLOAT_EQ(d.config().l_min[link], float(narrow.spec.length[link].min));
  uint8_t kept[dcu::record::kRecordSize];
  ASSERT_TRUE(d.take_record(kept));
  EXPECT_EQ(std::memcmp(kept, rec.bytes, sizeof kept), 0) << "the record kept is not the record sent";
  EXPECT_FALSE(d.take_record(kept));  // (once)
  // a host that streams the paper's move anyway (a new session: its WELCOME tells the new ranges, which a
  // host's own checks are not asked to honour here): the rod stops at the record's soft limit
  host::Session s2(key.data());
  connect(net, s2);
  EXPECT_FALSE(s2.welcome().status & dcu::kUnconfigured);
  EXPECT_FLOAT_EQ(s2.welcome().l_max[link], float(narrow.spec.length[link].max));
  host::MoveRun run(s2, p, 7);
  finish(net, run, 20);
  EXPECT_EQ(run.phase(), host::MoveRun::Phase::failed);
  EXPECT_NE(tripod::message_of(run.failure()).find("limits"), std::string::npos) << tripod::message_of(run.failure());
  ASSERT_TRUE(run.failure());
  EXPECT_EQ(run.failure()->code, tripod::Error::Code::refused);
  // (its first knots, inside the limits, may have started it: stopped, it is discarded)
  wait_reply(net, s2, s2.command(dcu::Op::stop));
  net.until([&] { return !(d.outputs().status & dcu::kRunning); }, 3.0);
  wait_reply(net, s2, s2.command(dcu::Op::clear));
  // the same move with that rod's knots held inside the record's soft limits: taken, and the rod goes to
  // the limit the record set, not the paper's
  const double soft = up ? narrow.spec.length[link].max - narrow.spec.dcu.soft_margin : narrow.spec.length[link].min + narrow.spec.dcu.soft_margin;
  host::Program q = p;
  for (auto& k : q.knots) k[link] = up ? std::min(k[link], soft - 1e-4) : std::max(k[link], soft + 1e-4);
  host::MoveRun run2(s2, q, 8);
  ASSERT_TRUE(finish(net, run2, 20));
  double reached = up ? 0 : 10;
  for (const auto& smp : d.samples()) reached = up ? std::max(reached, double(smp.measured[link])) : std::min(reached, double(smp.measured[link]));
  // (the DCU never drives a rod into its soft margin, commands_outside_limits; the rod's own overshoot of
  // its last knot stays inside the record's range)
  const double hard = up ? narrow.spec.length[link].max : narrow.spec.length[link].min;
  EXPECT_TRUE(up ? reached <= hard : reached >= hard) << "link " << link + 1 << " reached " << reached << ", the record's range ends at " << hard;
  EXPECT_TRUE(up ? reached > soft - 2e-3 : reached < soft + 2e-3) << "the rod did not go to its limit: " << reached << " (" << tripod::message_of(run2.failure()) << ")";
  EXPECT_EQ(d.commands_outside_limits(), 0);
  // another board rate: refused, nothing changed
  {
    tripod::RobotSpec sp = paper.spec;
    sp.dcu.rate_hz = 500;
    auto fast = tripod::make_robot(sp);
    ASSERT_TRUE(fast.ok());
    const host::DcuRecord other = record_of(*fast);
    const host::Reply* rr = wait_reply(net, s2, s2.configure(other.bytes));
    ASSERT_NE(rr, nullptr);
    EXPECT_EQ(rr->result(), dcu::Result::value);
    EXPECT_FLOAT_EQ(d.config().rate_hz, 1000.0f);
  }
}

TEST(Config, AConfigWhileAProgramIsLoadedIsRefusedAndTheMoveGoesOn) {
  const auto key = key_of(22);
  auto d = make_dcu(key, 2, true);
  Net net(*d, nullptr);
  host::Session s(key.data());
  const tripod::Lengths l0 = connect(net, s);
  const host::Program p = plan_program(l0, kTarget);
  host::MoveRun run(s, p, 3);
  // half a second into the move, the narrow record
  net.until([&] { run.step(net.t); return d->outputs().status & dcu::kRunning; }, 2.0);
  const host::DcuRecord rec = record_of(with_range(paper_robot(), 0, 1.2, 1.6));
  const uint32_t id = s.configure(rec.bytes);
  bool answered = false;
  ASSERT_TRUE(net.until([&] {
    run.step(net.t);
    answered = s.reply(id) != nullptr;
    return answered;
  }, 2.0));
  EXPECT_EQ(s.reply(id)->result(), dcu::Result::state);
  ASSERT_TRUE(finish(net, run, 20));
  EXPECT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  EXPECT_FLOAT_EQ(d->config().l_max[0], float(paper_robot().spec.length[0].max));
  uint8_t kept[dcu::record::kRecordSize];
  EXPECT_FALSE(d->take_record(kept));
}

// --- sensor calibration (bring-up) ------------------------------------------------------------------

namespace {
// plans from `from` to `to` on robot r (its executable form); nullopt when the planner refuses
std::optional<host::Program> plan_on(const tripod::Robot& r, const tripod::Lengths& from, const tripod::Vec3& to) {
  auto rx = host::executable_robot(r);
  if (!rx) return std::nullopt;
  tripod::PlanOptions o;
  o.law = tripod::Law::link_sine;
  auto p = tripod::plan(*rx, from, to, o);
  if (!p || !p->analysis.feasible) return std::nullopt;
  return host::make_program(p->trajectory);
}
tripod::Lengths measured_now(Net& net, host::Session& s) {
  const uint32_t id = s.command(dcu::Op::state);
  net.until([&] { return s.reply(id) != nullptr; }, 1.0);
  tripod::Lengths l{};
  if (const host::Reply* r = s.reply(id))
    for (int i = 0; i < 4; ++i) l[i] = r->state.measured_mean[i];
  return l;
}
}  // namespace

// A machine whose potentiometers read a few millimetres and a few per cent off the robot file's maps:
// driven to poses over its stroke, the DCU's readings and the rods' true lengths (the tape) fit maps
// within 0.3 mm of the true ones over the whole stroke; configured with them, a move ends within 1 mm of
// its target, where with the robot file's nominal maps it ended off by the sensors' error
TEST(Calibration, PointsRecoverTheTrueMapsAndAMoveThenEndsOnItsTarget) {
  const auto key = key_of(31);
  sim::VirtualDcuOptions o;
  // (errors the valid band allows: the nominal map leaves 10 counts at each end of the stroke, so that a
  // sensor reading 3 mm high would read below the band at its short end, a fault there on the machine too)
  const double off[4] = {-0.003, -0.002, -0.0025, -0.002}, gain[4] = {0.02, 0.015, 0.01, 0.02};
  for (int i = 0; i < 4; ++i) o.rig.sensor_error[i].offset = off[i], o.rig.sensor_error[i].gain = gain[i];
  dcu::Identity id;
  const uint8_t entropy[4] = {3, 1, 4, 1};
  const tripod::Robot& paper = paper_robot();
  auto made = sim::VirtualDcu::make(paper, o, key.data(), id, entropy, sizeof entropy);
  ASSERT_TRUE(made.ok());
  sim::VirtualDcu& d = *made.value();
  Net net(d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  // the poses: targets over the service area, each reached from the last (those the planner takes)
  std::vector<tripod::SensorPoint> pts[4];
  std::mt19937_64 tape(5);
  std::normal_distribution<double> tape_error(0, 0.1e-3);  // a tape read to a tenth of a millimetre
  auto record = [&] {
    const tripod::Lengths rep = measured_now(net, s), truth = d.rig().lengths();
    for (int i = 0; i < 4; ++i) pts[i].push_back({tripod::counts_of(paper.spec.sensor[i], rep[i]), truth[i] + tape_error(tape)});
  };
  record();
  const tripod::Vec3 targets[] = {{0.25, 1.25, 0.6}, {-0.25, 1.55, -0.1}, {0.0, 1.15, 0.9}, {0.3, 1.6, -0.3}, {-0.3, 1.3, 0.4}, {0.0, 1.45, 0.1}};
  int moved = 0;
  for (const auto& to : targets) {
    auto p = plan_on(paper, measured_now(net, s), to);
    if (!p) continue;
    host::MoveRun run(s, *p, 40 + moved);
    ASSERT_TRUE(finish(net, run, 30));
    ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
    net.until([] { return false; }, 0.2);  // (at rest: the mean over 50 readings settles)
    record();
    ++moved;
  }
  ASSERT_GE(moved, 4) << "too few of the poses could be planned";
  // the fit against the truth, over the whole stroke
  tripod::RobotSpec cal = paper.spec;
  for (int i = 0; i < 4; ++i) {
    auto f = tripod::fit_sensor(pts[i], paper.spec.length[i]);
    ASSERT_TRUE(f.ok()) << f.error().message;
    const tripod::SensorMap& nom = paper.spec.sensor[i];
    const double t_off = nom.offset + off[i], t_gain = nom.gain * (1 + gain[i]);
    double worst = 0;
    for (const double l : {paper.spec.length[i].min, paper.spec.length[i].max}) {
      const double c = (l - t_off) / t_gain;
      worst = std::max(worst, std::abs((f->map.offset + f->map.gain * c) - (t_off + t_gain * c)));
    }
    EXPECT_LT(worst, 0.3e-3) << "link " << i + 1 << ": the fitted map is " << worst * 1e3 << " mm off the true one";
    EXPECT_LT(f->rms, 0.3e-3) << "link " << i + 1;
    RecordProperty("map_error_mm_l" + std::to_string(i + 1), std::to_string(worst * 1e3));
    RecordProperty("uncertainty_mm_l" + std::to_string(i + 1), std::to_string(f->uncertainty * 1e3));
    cal.sensor[i] = f->map;
  }
  // a move on the nominal maps: it ends where the DCU believes, off by the sensors' error
  const tripod::Vec3 goal(0.1, 1.4, 0.2);
  auto before = plan_on(paper, measured_now(net, s), goal);
  ASSERT_TRUE(before.has_value());
  {
    host::MoveRun run(s, *before, 60);
    ASSERT_TRUE(finish(net, run, 30));
    ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  }
  double err_before = 0;
  for (int i = 0; i < 4; ++i) err_before = std::max(err_before, std::abs(d.rig().lengths()[i] - before->knots.back()[i]));
  EXPECT_GT(err_before, 2e-3) << "the sensors' error did not show";
  // configured with the fitted maps (a robot file's, through CONFIG), the same move from a new start
  auto calibrated = tripod::make_robot(cal);
  ASSERT_TRUE(calibrated.ok()) << calibrated.error().message;
  auto rec = host::dcu_record(*calibrated);
  ASSERT_TRUE(rec.ok());
  // (the move done holds its end until the session is released: a configuration waits for that)
  ASSERT_NE(wait_reply(net, s, s.command(dcu::Op::release)), nullptr);
  host::Session s2(key.data());
  connect(net, s2);
  const host::Reply* r = wait_reply(net, s2, s2.configure(rec->bytes));
  ASSERT_NE(r, nullptr);
  ASSERT_EQ(r->result(), dcu::Result::ok);
  net.until([] { return false; }, 0.2);
  ASSERT_FALSE(d.outputs().status & dcu::kFaultBits) << "status " << d.outputs().status;
  auto away = plan_on(*calibrated, measured_now(net, s2), tripod::Vec3(-0.2, 1.3, 0.5));
  ASSERT_TRUE(away.has_value());
  {
    host::MoveRun run(s2, *away, 61);
    ASSERT_TRUE(finish(net, run, 30));
    ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure()) << "; status " << d.outputs().status;
  }
  auto after = plan_on(*calibrated, measured_now(net, s2), goal);
  ASSERT_TRUE(after.has_value());
  host::MoveRun run(s2, *after, 62);
  ASSERT_TRUE(finish(net, run, 30));
  ASSERT_EQ(run.phase(), host::MoveRun::Phase::done) << tripod::message_of(run.failure());
  double err_after = 0;
  for (int i = 0; i < 4; ++i) err_after = std::max(err_after, std::abs(d.rig().lengths()[i] - after->knots.back()[i]));
  EXPECT_LT(err_after, 1e-3) << "before calibration " << err_before * 1e3 << " mm";
  RecordProperty("end_error_before_mm", std::to_string(err_before * 1e3));
  RecordProperty("end_error_after_mm", std::to_string(err_after * 1e3));
  std::printf("calibration: the end's error %.2f mm before, %.3f mm after\n", err_before * 1e3, err_after * 1e3);
}

// ---------------------------------------------------------------------------------------------------
// The turntable's homing through the unit (COMMAND op HOME), against the simulated EPOS on its serial
// line: the machine's true angle (the rig's) against the angle the DCU reports (the EPOS's count)

namespace {
const tripod::Robot& homing_robot() {
  static const tripod::Robot r = [] {
    tripod::RobotSpec s = tripod::paper_spec();
    s.dcu.home_required = true;
    return *tripod::make_robot(s);
  }();
  return r;
}
std::unique_ptr<sim::VirtualDcu> make_homing_dcu(const std::array<uint8_t, 32>& key, const sim::RigOptions& rig) {
  sim::VirtualDcuOptions o;
  o.rig = rig;
  o.rig.epos = true;
  dcu::Identity id;
  const uint8_t entropy[4] = {9, 8, 7, 6};
  auto v = sim::VirtualDcu::make(homing_robot(), o, key.data(), id, entropy, sizeof entropy);
  EXPECT_TRUE(v.ok());
  return std::move(v.value());
}
dcu::Homing homing_of(uint32_t status) { return static_cast<dcu::Homing>((status & dcu::kHomingMask) >> dcu::kHomingShift); }
// one command, answered; its result
dcu::Result ask(Net& net, host::Session& s, dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0) {
  const uint32_t id = s.command(op, program, knot_ticks, value);
  EXPECT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  return s.reply(id) ? s.reply(id)->result() : dcu::Result::busy;
}
// waits until the telemetry shows the homing over (a sample made after `after`); its end state and tick
std::pair<dcu::Homing, uint64_t> homing_end(Net& net, host::Session& s, uint64_t after, double budget) {
  std::pair<dcu::Homing, uint64_t> r{dcu::Homing::homing, 0};
  net.until([&] {
    const auto& tl = s.latest();
    if (!tl || tl->tick <= after) return false;
    const dcu::Homing h = homing_of(tl->status);
    if (h == dcu::Homing::homing) return false;
    r = {h, tl->tick};
    return true;
  }, budget);
  return r;
}
uint64_t latest_tick(host::Session& s) { return s.latest() ? s.latest()->tick : 0; }
// HOME, answered ok; its ACK's tick (the samples after it show the homing)
uint64_t home(Net& net, host::Session& s, uint32_t timeout_ticks, uint16_t method, float angle) {
  const uint32_t id = s.command(dcu::Op::home, timeout_ticks, method, angle);
  EXPECT_TRUE(net.until([&] { return s.reply(id) != nullptr; }, 1.0));
  const host::Reply* r = s.reply(id);
  EXPECT_TRUE(r && r->result() == dcu::Result::ok) << (r ? dcu::result_name(r->result()) : "no answer");
  return r ? r->ack.tick : 0;
}
}  // namespace

TEST(Link, TheTurntableIsHomedOnItsSwitchThroughTheUnitAndThenTakesTargets) {
  const auto key = key_of(41);
  sim::RigOptions rig;
  rig.turntable_power_up_offset = 0.3;  // the count's zero at power-up: 0.3 rad off the machine's
  rig.turntable_home_switch = 0.4;      // the home switch at the machine's 0.4 rad
  auto d = make_homing_dcu(key, rig);
  Net net(*d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  ASSERT_TRUE(net.until([&] { return d->unit().epos().ready(); }, 2.0));
  // not homed: a target is refused, and the turntable stands
  EXPECT_EQ(ask(net, s, dcu::Op::turntable, 0, 0, 0.2f), dcu::Result::unhomed);
  ASSERT_TRUE(net.until([&] { return s.latest() && homing_of(s.latest()->status) == dcu::Homing::not_homed; }, 1.0));
  EXPECT_NEAR(s.latest()->turntable, 0.3, 1e-4);  // what the drive's count says at power-up
  EXPECT_NEAR(d->rig().yaw(), 0.0, 1e-9);
  // HOME on the switch at positive speed (0.1 rad/s, then 0.02), the home position given 0 rad
  const uint64_t t0 = home(net, s, 20000, dcu::kHomeSwitchPositive, 0.0f);
  ASSERT_TRUE(net.until([&] { return s.latest() && s.latest()->tick > t0 && homing_of(s.latest()->status) == dcu::Homing::homing; }, 1.0));
  // the rods' START waits while it homes
  const auto [end, end_tick] = homing_end(net, s, t0, 30.0);
  ASSERT_EQ(end, dcu::Homing::homed);
  const sim::EposSim* ep = d->rig().epos();
  EXPECT_TRUE(ep->referenced());
  EXPECT_EQ(ep->homing_method(), 23);
  EXPECT_EQ(ep->homing_speed(1), uint32_t(std::lround(0.1 * 100 * 60 / (2 * M_PI))));
  EXPECT_EQ(ep->homing_speed(2), uint32_t(std::lround(0.02 * 100 * 60 / (2 * M_PI))));
  EXPECT_EQ(ep->mode(), 1);  // back in profile position mode
  EXPECT_TRUE(d->unit().epos().homed());
  // it took the search to the switch at 0.1 rad/s (4 s) and the way back at 0.02: between 4 and 6 s
  const double took = double(end_tick - t0) / 1000;
  EXPECT_GT(took, 4.0);
  EXPECT_LT(took, 6.0);
  // the zero is the switch: the angle the DCU reports is the machine's minus 0.4, to a few counts
  ASSERT_TRUE(net.until([&] { return s.latest() && s.latest()->tick > end_tick + 20; }, 1.0));
  EXPECT_NEAR(s.latest()->turntable, d->rig().yaw() - 0.4, 2e-4);
  RecordProperty("homing_took_s", std::to_string(took));
  RecordProperty("homing_zero_error_mrad", std::to_string((s.latest()->turntable - (d->rig().yaw() - 0.4)) * 1e3));
  std::printf("[ homing] on the switch in %.3f s of the DCU's time; the zero %.4f mrad from the switch\n", took,
              (s.latest()->turntable - (d->rig().yaw() - 0.4)) * 1e3);
  // the turntable stood after it: no target sent that the host did not mean
  EXPECT_TRUE(d->outputs().turntable_halt);
  // now a target is taken, and reached in the new frame: 0.1 rad is the machine's 0.5
  ASSERT_EQ(ask(net, s, dcu::Op::turntable, 0, 0, 0.1f), dcu::Result::ok);
  ASSERT_TRUE(net.until([&] { return std::abs(d->rig().yaw() - 0.5) < 1e-3 && d->unit().epos().target_reached(); }, 10.0));
  EXPECT_NEAR(s.latest()->turntable, 0.1, 2e-3);
  EXPECT_FALSE(s.latest()->status & dcu::kFaultLatched);
}

TEST(Link, AHomingWhoseSwitchIsNeverFoundTimesOutAndTheTurntableStands) {
  const auto key = key_of(42);
  sim::RigOptions rig;
  rig.turntable_home_switch_present = false;
  auto d = make_homing_dcu(key, rig);
  Net net(*d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  ASSERT_TRUE(net.until([&] { return d->unit().epos().ready(); }, 2.0));
  const uint64_t t0 = home(net, s, 2000, dcu::kHomeSwitchNegative, 0.0f);  // 2 s
  const auto [end, end_tick] = homing_end(net, s, t0, 10.0);
  ASSERT_EQ(end, dcu::Homing::timed_out);
  // at its time-out (the client counts its ticks from the request: within 0.1 s of 2 s)
  EXPECT_GE(double(end_tick - t0) / 1000, 2.0);
  EXPECT_LT(double(end_tick - t0) / 1000, 2.1);
  // it searched (the machine turned, negative), then the drive stood
  const double at_end = d->rig().yaw();
  EXPECT_LT(at_end, -0.1);
  net.until([] { return false; }, 0.5);
  EXPECT_NEAR(d->rig().yaw(), at_end, 0.01);  // (the deceleration's last few millimetres at most)
  const double stood = d->rig().yaw();
  net.until([] { return false; }, 0.5);
  EXPECT_EQ(d->rig().yaw(), stood);
  EXPECT_FALSE(d->rig().epos()->referenced());
  EXPECT_EQ(ask(net, s, dcu::Op::turntable, 0, 0, 0.0f), dcu::Result::unhomed);
  EXPECT_FALSE(s.latest()->status & dcu::kFaultLatched);  // (not a fault: the host is told, nothing latches)
}

// a configuration without the homing's speeds (a version 1 record's): the current position still homes
TEST(Link, HomingOnTheCurrentPositionNeedsNoSpeeds) {
  const auto key = key_of(44);
  sim::VirtualDcuOptions o;
  o.rig.epos = true;
  tripod::RobotSpec sp = tripod::paper_spec();
  sp.dcu.home_required = true;
  const tripod::Robot r = *tripod::make_robot(sp);
  auto rec = host::dcu_contents(r);
  ASSERT_TRUE(rec.ok());
  dcu::record::Contents k = *rec;
  k.core.home_switch_speed = k.core.home_zero_speed = 0;
  dcu::Identity id;
  const uint8_t entropy[4] = {4, 4, 4, 4};
  auto v = sim::VirtualDcu::make(r, o, key.data(), id, entropy, sizeof entropy);
  ASSERT_TRUE(v.ok());
  sim::VirtualDcu& d = *v.value();
  Net net(d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  uint8_t b[dcu::record::kRecordSize];
  dcu::record::encode(k, b);
  const host::Reply* c = wait_reply(net, s, s.configure(b));
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(c->result(), dcu::Result::ok);
  ASSERT_TRUE(net.until([&] { return d.unit().epos().ready(); }, 2.0));
  EXPECT_EQ(ask(net, s, dcu::Op::home, 1000, dcu::kHomeSwitchPositive, 0.0f), dcu::Result::value);  // (a switch needs them)
  const uint64_t t0 = home(net, s, 1000, dcu::kHomeCurrent, 0.1f);
  const auto e = homing_end(net, s, t0, 5.0);
  EXPECT_EQ(e.first, dcu::Homing::homed);
}

TEST(Link, HomingOnTheCurrentPositionAHomingErrorAndAStopThatInterruptsASearch) {
  const auto key = key_of(43);
  sim::RigOptions rig;
  rig.turntable_power_up_offset = -0.7;
  rig.turntable_home_switch_present = false;
  rig.turntable_travel = 0.3;  // a search that gets this far fails: the drive's homing error
  auto d = make_homing_dcu(key, rig);
  Net net(*d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  ASSERT_TRUE(net.until([&] { return d->unit().epos().ready(); }, 2.0));
  // on the current position: no motion, and the angle there becomes the one given
  uint64_t t0 = home(net, s, 2000, dcu::kHomeCurrent, 0.25f);
  auto e = homing_end(net, s, t0, 5.0);
  ASSERT_EQ(e.first, dcu::Homing::homed);
  EXPECT_LT(double(e.second - t0) / 1000, 0.2);
  EXPECT_NEAR(d->rig().yaw(), 0.0, 1e-9);
  ASSERT_TRUE(net.until([&] { return s.latest() && s.latest()->tick > e.second + 20; }, 1.0));
  EXPECT_NEAR(s.latest()->turntable, 0.25, 1e-4);
  EXPECT_EQ(ask(net, s, dcu::Op::turntable, 0, 0, 0.25f), dcu::Result::ok);
  // a search interrupted by a STOP: aborted, the drive decelerates and stands
  t0 = home(net, s, 20000, dcu::kHomeSwitchNegative, 0.0f);
  net.until([] { return false; }, 1.0);
  const double moving = d->rig().yaw();
  ASSERT_EQ(ask(net, s, dcu::Op::stop), dcu::Result::ok);
  e = homing_end(net, s, t0, 5.0);
  EXPECT_EQ(e.first, dcu::Homing::aborted);
  net.until([] { return false; }, 0.5);
  const double stood = d->rig().yaw();
  EXPECT_LT(stood, moving);          // it was moving negative ...
  EXPECT_GT(stood, moving - 0.02);   // ... and stopped within its deceleration
  net.until([] { return false; }, 0.5);
  EXPECT_EQ(d->rig().yaw(), stood);
  // a search to a switch that is not there, until the travel's end: the drive's homing error
  t0 = home(net, s, 20000, dcu::kHomeSwitchPositive, 0.0f);
  e = homing_end(net, s, t0, 10.0);
  ASSERT_EQ(e.first, dcu::Homing::error);
  EXPECT_LT(double(e.second - t0) / 1000, 5.0);  // (0.4 rad at 0.1 rad/s)
  EXPECT_EQ(ask(net, s, dcu::Op::turntable, 0, 0, 0.0f), dcu::Result::unhomed);  // (the error lost the zero)
  EXPECT_FALSE(s.latest()->status & dcu::kFaultLatched);
}

// A STOP right behind a HOME (in the tick after it, before the EPOS client has started it): the homing
// ends aborted at once, not held by the halt until its time-out (the conformance suite's row 'STOP the
// tick after HOME 23 (sent behind it): aborted' found it)
TEST(Link, AStopRightBehindAHomeAbortsItAtOnce) {
  const auto key = key_of(45);
  sim::RigOptions rig;
  rig.turntable_home_switch_present = false;
  auto d = make_homing_dcu(key, rig);
  Net net(*d, nullptr);
  host::Session s(key.data());
  connect(net, s);
  ASSERT_TRUE(net.until([&] { return d->unit().epos().ready(); }, 2.0));
  for (int round = 0; round < 3; ++round) {
    const uint32_t h = s.command(dcu::Op::home, 20000, dcu::kHomeSwitchPositive, 0.0f);
    const uint32_t st = s.command(dcu::Op::stop);
    const host::Reply* a = wait_reply(net, s, h);
    ASSERT_NE(a, nullptr);
    ASSERT_EQ(a->result(), dcu::Result::ok);
    ASSERT_NE(wait_reply(net, s, st), nullptr);
    const auto e = homing_end(net, s, a->ack.tick, 5.0);
    EXPECT_EQ(e.first, dcu::Homing::aborted) << "round " << round;
    EXPECT_LT(double(e.second - a->ack.tick) / 1000, 0.5) << "round " << round;
    // the turntable stood: no search ran
    EXPECT_LT(std::abs(d->rig().yaw()), 0.01) << "round " << round;
    net.until([] { return false; }, 0.3);
  }
}
