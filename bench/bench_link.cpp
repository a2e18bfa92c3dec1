// Speed of the link's frames: the host's seal (encode + libsodium HMAC) and open (CRC, tag, decode), the
// DCU's (its own freestanding SHA-256), and the unit's whole path for a frame.
#include <benchmark/benchmark.h>

#include <vector>

#include "dcu/unit.hpp"
#include "dcu/wire.hpp"
#include "host/session.hpp"

namespace {

namespace w = dcu::wire;

const uint8_t* key() {
  static uint8_t k[32] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
  return k;
}

// a COMMAND (16 bytes of payload), a TELEMETRY (96) and a KNOTS frame of 32 knots (524)
std::vector<uint8_t> payload(uint8_t type) {
  std::vector<uint8_t> p(w::payload_size(type, 32));
  if (type == w::kKnots) {
    w::KnotsMsg k;
    k.program = 1, k.count = 32;
    std::vector<float> v(128, 1.4f);
    k.encode(p.data(), v.data());
  } else if (type == w::kTelemetry) {
    w::TelemetryMsg t;
    t.seq = 9, t.measured[0] = 1.4f;
    t.encode(p.data());
  } else {
    w::CommandMsg c;
    c.id = 3, c.op = 2;
    c.encode(p.data());
  }
  return p;
}

template <class Mac>
void seal(benchmark::State& st, const Mac& mac, uint8_t type) {
  const auto p = payload(type);
  uint8_t f[w::kMaxFrame];
  w::Header h;
  h.type = type, h.session = 0x1234, h.seq = 1;
  for (auto _ : st) {
    ++h.seq;
    benchmark::DoNotOptimize(w::seal(mac, h, p.data(), p.size(), f));
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(p.size() + w::kOverhead));
}

template <class Mac>
void open(benchmark::State& st, const Mac& mac, uint8_t type) {
  const auto p = payload(type);
  uint8_t f[w::kMaxFrame];
  w::Header h;
  h.type = type, h.session = 0x1234, h.seq = 1;
  const size_t n = w::seal(mac, h, p.data(), p.size(), f);
  const bool from_host = type < 0x80;
  for (auto _ : st) {
    w::Header o;
    benchmark::DoNotOptimize(w::open(mac, f, n, from_host, o));
    if (type == w::kTelemetry) {
      w::TelemetryMsg m;
      benchmark::DoNotOptimize(m.decode(f + w::kHeader, o.length));
    } else if (type == w::kKnots) {
      w::KnotsMsg m;
      benchmark::DoNotOptimize(m.decode(f + w::kHeader, o.length));
    }
  }
}

const host::SodiumMac& sodium() {
  static const host::SodiumMac m(key());
  return m;
}
const dcu::FrameMac& own() {
  static const dcu::FrameMac m = [] {
    dcu::FrameMac x;
    x.set_key(key());
    return x;
  }();
  return m;
}

// the host: encode + MAC, decode + verify
void BM_HostSealCommand(benchmark::State& st) { seal(st, sodium(), w::kCommand); }
void BM_HostSealKnots(benchmark::State& st) { seal(st, sodium(), w::kKnots); }
void BM_HostOpenTelemetry(benchmark::State& st) { open(st, sodium(), w::kTelemetry); }
// the DCU's side, with its own SHA-256: verifying what the host sends, sealing what it sends
void BM_DcuOpenCommand(benchmark::State& st) { open(st, own(), w::kCommand); }
void BM_DcuOpenKnots(benchmark::State& st) { open(st, own(), w::kKnots); }
void BM_DcuSealTelemetry(benchmark::State& st) { seal(st, own(), w::kTelemetry); }
BENCHMARK(BM_HostSealCommand);
BENCHMARK(BM_HostSealKnots);
BENCHMARK(BM_HostOpenTelemetry);
BENCHMARK(BM_DcuOpenCommand);
BENCHMARK(BM_DcuOpenKnots);
BENCHMARK(BM_DcuSealTelemetry);

// the unit's whole path for a frame of its session: checks, replay window, parse, hand-over
void BM_UnitReceiveHeartbeat(benchmark::State& st) {
  static dcu::Unit<float> unit;
  dcu::Config<float> c;
  const float mins[4] = {1.160f, 1.140f, 1.140f, 0.843f}, maxs[4] = {1.770f, 1.750f, 1.750f, 1.300f};
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = mins[i], c.l_max[i] = maxs[i];
    c.adc_scale[i] = (maxs[i] - mins[i]) / 3995.0f;
    c.adc_l0[i] = mins[i] - 50 * c.adc_scale[i];
  }
  const uint8_t entropy[1] = {1};
  dcu::Identity id;
  unit.init(c, key(), id, entropy, 1);
  w::Hello hello;
  uint8_t hp[32], f[w::kMaxFrame];
  w::Header h;
  h.type = w::kHello;
  // HELLO, its CHALLENGE, HELLO with the challenge, WELCOME
  hello.encode(hp);
  unit.receive(f, w::seal(own(), h, hp, 32, f));
  w::Challenge ch;
  ch.decode(f + w::kHeader, unit.next_frame(f) - w::kOverhead);
  hello.challenge = ch.challenge;
  hello.encode(hp);
  unit.receive(f, w::seal(own(), h, hp, 32, f));
  const size_t n = unit.next_frame(f);
  w::Welcome wm;
  wm.decode(f + w::kHeader, n - w::kOverhead);
  h.type = w::kHeartbeat, h.session = dcu::session_id(own().hmac(), hello.nonce, wm.dcu_nonce), h.seq = 0;
  std::vector<std::vector<uint8_t>> frames(1 << 16);
  for (auto& fr : frames) {
    ++h.seq;
    fr.resize(w::kOverhead);
    w::seal(own(), h, nullptr, 0, fr.data());
  }
  size_t k = 0;
  for (auto _ : st) {
    if (k == frames.size()) {
      st.PauseTiming();
      for (auto& fr : frames) {  // fresh numbers for another round
        ++h.seq;
        w::seal(own(), h, nullptr, 0, fr.data());
      }
      k = 0;
      st.ResumeTiming();
    }
    benchmark::DoNotOptimize(unit.receive(frames[k].data(), frames[k].size()));
    ++k;
  }
  if (unit.counters().accepted < 2) st.SkipWithError("frames were refused");
}
BENCHMARK(BM_UnitReceiveHeartbeat);

}  // namespace

BENCHMARK_MAIN();
