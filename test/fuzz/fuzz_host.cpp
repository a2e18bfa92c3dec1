// The host's side under hostile input: any bytes as a frame from the DCU, to a session established with
// a unit over an in-process link (so that a frame of its session with a fresh number would be taken were
// its tag not checked); and every message decoder on any payload. No crash, no sanitizer report, and no
// frame accepted but the unit's own (the seed corpus).
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "fuzz_common.hpp"
#include "host/session.hpp"

namespace w = dcu::wire;

static host::Session* session;
static std::set<std::vector<uint8_t>>* genuine;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  static dcu::Unit<float> unit;
  const uint8_t entropy[4] = {9, 8, 7, 6};
  dcu::Identity id;
  unit.init(fz::config(), fz::key(), id, entropy, 4);
  session = new host::Session(fz::key());
  genuine = new std::set<std::vector<uint8_t>>;
  session->connect(0);
  // the handshake and a few hundred ticks of telemetry over an in-process link
  uint8_t f[w::kMaxFrame];
  std::vector<std::vector<uint8_t>> seeds;
  for (int k = 0; k < 400; ++k) {
    const double t = k * 0.001;
    session->poll(t);
    size_t n;
    while ((n = session->next_frame(f))) unit.receive(f, n);
    dcu::Inputs<float> in;
    for (int i = 0; i < 4; ++i) in.adc[i] = 2000;
    unit.tick(in);
    unit.poll();
    while ((n = unit.next_frame(f))) {
      seeds.emplace_back(f, f + n);
      genuine->insert(seeds.back());
      session->on_frame(f, n, t);
    }
    if (k == 5) session->command(dcu::Op::state);
  }
  if (session->state() != host::Session::State::ready) std::abort();
  if (const char* dir = std::getenv("TRIPOD_FUZZ_SEEDS")) {
    int k = 0;
    for (const auto& s : seeds) {
      char path[512];
      std::snprintf(path, sizeof path, "%s/frame%03d", dir, k++);
      if (FILE* o = std::fopen(path, "wb")) std::fwrite(s.data(), 1, s.size(), o), std::fclose(o);
      if (k > 60) break;
    }
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const uint32_t before = session->counters().accepted;
  // half the inputs (an odd last byte, which the CRC overwrites) with their CRC made right (a forger
  // computes CRCs), so that the tag decides
  std::vector<uint8_t> frame(data, data + size);
  if (size >= w::kOverhead && (data[size - 1] & 1)) w::put32(frame.data() + size - 4, w::crc32(frame.data(), size - 4));
  session->on_frame(frame.data(), frame.size(), 0.401);
  if (session->counters().accepted != before && !genuine->count(frame)) {
    std::fprintf(stderr, "the host accepted an unauthenticated frame\n");
    std::abort();
  }
  // the decoders themselves, on any payload
  w::Hello a; a.decode(data, size);
  w::CommandMsg b; b.decode(data, size);
  w::KnotsMsg c;
  if (c.decode(data, size))
    for (int k = 0; k < c.count; ++k) (void)c.knot(k, 3);
  w::Resend d; d.decode(data, size);
  w::Welcome e; e.decode(data, size);
  w::AckMsg f; f.decode(data, size);
  w::TelemetryMsg g; g.decode(data, size);
  w::KnotsAck h; h.decode(data, size);
  w::StateMsg i; i.decode(data, size);
  w::Gone j; j.decode(data, size);
  w::Challenge l; l.decode(data, size);
  uint8_t dec[w::kMaxEncoded + 8];
  if (size <= w::kMaxEncoded) w::cobs_decode(data, size, dec);
  return 0;
}
