// The DCU firmware's main loop and control step, the same on every board: the unit (dcu/unit.hpp: the
// control core, the command set, the protocol) fed by the host link in the main loop and ticked by the
// board's control interrupt.
#include <atomic>
#include <cstring>

#include "board.hpp"
#include "dcu/unit.hpp"
#include "dcu/wire.hpp"
#include "firmware/config_sector.hpp"
#include "watchdog_feed.hpp"

namespace fw {

namespace {

dcu::Unit<float> g_unit;                 // 27 KB, in static storage
std::atomic<uint32_t> g_ticks{0};        // control steps so far (the watchdog's proof of life)
dcu::Outputs<float> g_out{};

// the main loop's costs, by kind (plant_link.hpp's Stats): a count, a sum and the largest
struct Tally {
  uint32_t n = 0, max = 0;
  uint64_t sum = 0;
  void add(uint32_t c) { ++n, sum += c, max = c > max ? c : max; }
};
Tally g_cost[plant::Stats::kinds];

int rx_kind(uint8_t type) {
  switch (type) {
    case dcu::wire::kHello: return plant::Stats::hello;
    case dcu::wire::kHeartbeat: return plant::Stats::heartbeat;
    case dcu::wire::kCommand: return plant::Stats::command;
    case dcu::wire::kKnots: return plant::Stats::knots;
    case dcu::wire::kResend: return plant::Stats::resend;
    default: return plant::Stats::other_rx;
  }
}

uint32_t since(uint32_t t0) { return (board::cycles() - t0) & board::kCycleMask; }

}  // namespace

plant::Stats loop_stats() {
  plant::Stats s{};
  for (int k = 0; k < plant::Stats::kinds; ++k)
    s.cost[k] = {g_cost[k].n, g_cost[k].n ? uint32_t(g_cost[k].sum / g_cost[k].n) : 0u, g_cost[k].max};
  s.stack_used = stack_used();
  s.stack_size = stack_size();
  return s;
}

const dcu::Outputs<float>& control_tick(const Sensors& s) {
  dcu::Inputs<float> in;
  for (int i = 0; i < dcu::kLinks; ++i) in.adc[i] = s.adc[i], in.diag_fault[i] = s.diag[i];
  g_unit.tick(in, g_out);
  board::apply(g_out);
  g_ticks.fetch_add(1, std::memory_order_release);
  return g_out;
}

const uint8_t* provisioned_key() {
  return key_of_record(reinterpret_cast<const uint8_t*>(kKeyAddress));
}

}  // namespace fw

int main() {
  using namespace fw;
  board::init();
  // no key, or no entropy: the outputs stay safe and nothing listens. The configuration is the last
  // record a host's CONFIG left in flash; without one that checks, the unit starts unconfigured (its
  // drives off) and waits for a host to configure it
  const uint8_t* key = board::key();
  uint8_t entropy[32];
  dcu::Identity id;
  std::memcpy(id.firmware, "tripod-dcu 0.5", 15);
  id.speed = board::speed();
  dcu::record::Contents rec;
  const bool have = current_record(reinterpret_cast<const uint8_t*>(kConfigAddress), rec, nullptr) != nullptr;
  const bool ok = key && board::entropy(entropy, sizeof entropy) &&
                  (have ? g_unit.init(rec, key, id, entropy, sizeof entropy, true)
                        : g_unit.init_unconfigured(key, id, entropy, sizeof entropy, board::kRateHz, true));
  if (!ok) {
    board::safe_outputs();
    board::fault_stop();
    for (;;) board::feed_watchdog();  // (the drives are off; the board says why where it can)
  }
  board::start();
  uint8_t rx[128], tx[dcu::Unit<float>::kTxFrame + 16];
  static uint8_t record[dcu::record::kRecordSize];  // a new configuration's record, on its way to flash
  fw::WatchdogFeed feed;
  for (;;) {
    // the host's bytes: a pass that completes one frame is that frame's cost (COBS, tag, replay, handling)
    const size_t n = board::host_read(rx, sizeof rx);
    if (n) {
      const uint32_t t0 = board::cycles(), before = g_unit.counters().accepted;
      g_unit.receive_stream(rx, n);
      if (g_unit.counters().accepted == before + 1) g_cost[rx_kind(g_unit.last_accepted_type())].add(since(t0));
    }
    // the interrupt's answers and telemetry made into frames and sent: the cost of each
    const uint32_t t1 = board::cycles(), sealed = g_unit.counters().sealed;
    g_unit.poll();
    size_t m;
    while (board::host_room() >= sizeof tx && (m = g_unit.next_stream(tx))) board::host_write(tx, m);
    const uint32_t made = g_unit.counters().sealed - sealed;
    if (made) {
      const uint32_t c = since(t1) / made;
      g_cost[plant::Stats::any_tx].add(c);
      if (made == 1 && g_unit.last_sealed_type() == dcu::wire::kTelemetry) g_cost[plant::Stats::telemetry_tx].add(c);
    }
    // a configuration a host's CONFIG made current: kept in flash, used from the next start
    if (!board::storing() && g_unit.take_record(record)) board::store_record(record, sizeof record);
    // the turntable's EPOS: its answers in, the client's requests out (poll() ran the client)
    uint8_t e[32];
    if ((m = board::epos_read(e, sizeof e))) g_unit.epos_receive(e, m);
    const size_t room = board::epos_room();
    if ((m = g_unit.epos_transmit(e, room < sizeof e ? room : sizeof e))) board::epos_write(e, m);
    // the watchdog is fed only while the control interrupt runs too: either context hung resets
    if (feed.due(g_ticks.load(std::memory_order_acquire))) board::feed_watchdog();
    // nothing to do: sleep until the next interrupt (the control tick, a byte on a link)
    board::idle([&] { return board::rx_pending() || !g_unit.main_idle() || g_ticks.load(std::memory_order_relaxed) != feed.fed_at(); });
  }
}
