// Shared by the link's fuzz targets: a key, genuine frames of one session made by the real encoders
// (the seed corpus, and the only frames that may ever be accepted), and a unit in that session.
#pragma once
#include <cstring>
#include <set>
#include <vector>

#include "dcu/unit.hpp"
#include "dcu/wire.hpp"

namespace fz {

namespace w = dcu::wire;

inline const uint8_t* key() {
  static uint8_t k[32];
  static bool init = [] { for (int i = 0; i < 32; ++i) k[i] = uint8_t(0xA5 ^ (i * 29)); return true; }();
  (void)init;
  return k;
}

inline dcu::Config<float> config() {
  dcu::Config<float> c;
  const float mins[4] = {1.160f, 1.140f, 1.140f, 0.843f}, maxs[4] = {1.770f, 1.750f, 1.750f, 1.300f};
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = mins[i], c.l_max[i] = maxs[i];
    c.adc_scale[i] = (maxs[i] - mins[i]) / 3995.0f;
    c.adc_l0[i] = mins[i] - 50 * c.adc_scale[i];
  }
  return c;
}

inline std::vector<uint8_t> seal(uint8_t type, uint64_t session, uint32_t seq, const uint8_t* p, size_t n) {
  dcu::FrameMac mac;
  mac.set_key(key());
  w::Header h;
  h.type = type, h.session = session, h.seq = seq;
  std::vector<uint8_t> f(w::kOverhead + n);
  w::seal(mac, h, p, n, f.data());
  return f;
}

// a unit with a current session S (made by a HELLO and a heartbeat), and frames of every host type in S
struct World {
  dcu::Unit<float> unit;
  uint64_t session = 0;
  std::vector<std::vector<uint8_t>> genuine;  // every frame the harness made under the key
  std::set<std::vector<uint8_t>> genuine_set;

  void make() {
    const uint8_t entropy[4] = {1, 2, 3, 4};
    dcu::Identity id;
    unit.init(config(), key(), id, entropy, 4);
    w::Hello h;
    for (int i = 0; i < 16; ++i) h.nonce[i] = uint8_t(i);
    uint8_t p[32];
    uint8_t f[dcu::Unit<float>::kTxFrame];
    // HELLO, its CHALLENGE, HELLO with the challenge, WELCOME
    h.encode(p);
    auto first = seal(w::kHello, 0, 0, p, 32);
    keep(first);
    unit.receive(first.data(), first.size());
    w::Challenge c;
    c.decode(f + w::kHeader, unit.next_frame(f) - w::kOverhead);
    h.challenge = c.challenge;
    h.encode(p);
    auto hello = seal(w::kHello, 0, 0, p, 32);
    keep(hello);
    unit.receive(hello.data(), hello.size());
    const size_t n = unit.next_frame(f);
    w::Welcome wm;
    wm.decode(f + w::kHeader, n - w::kOverhead);
    dcu::FrameMac mac;
    mac.set_key(key());
    session = dcu::session_id(mac.hmac(), h.nonce, wm.dcu_nonce);
    uint32_t seq = 0;
    auto hb = seal(w::kHeartbeat, session, ++seq, nullptr, 0);
    keep(hb);
    unit.receive(hb.data(), hb.size());
    // one of each message, for the corpus
    for (uint8_t op = 1; op <= 11; ++op) {
      w::CommandMsg c;
      c.id = op, c.op = op, c.program = 7, c.knot_ticks = 5, c.value = 0.5f;
      uint8_t cp[16];
      c.encode(cp);
      keep(seal(w::kCommand, session, ++seq, cp, 16));
    }
    w::KnotsMsg k;
    k.program = 7, k.first = 0, k.count = 3, k.flags = 1;
    float kv[12] = {1.4f, 1.5f, 1.352f, 0.903f, 1.4f, 1.5f, 1.352f, 0.903f, 1.4f, 1.5f, 1.352f, 0.903f};
    uint8_t kp[w::kMaxPayload];
    keep(seal(w::kKnots, session, ++seq, kp, k.encode(kp, kv)));
    w::Resend r;
    r.first = 1, r.count = 5;
    uint8_t rp[8];
    r.encode(rp);
    keep(seal(w::kResend, session, ++seq, rp, 8));
  }
  void keep(const std::vector<uint8_t>& f) {
    genuine.push_back(f);
    genuine_set.insert(f);
  }
  bool is_genuine(const uint8_t* d, size_t n) const { return genuine_set.count(std::vector<uint8_t>(d, d + n)) > 0; }
};

}  // namespace fz
