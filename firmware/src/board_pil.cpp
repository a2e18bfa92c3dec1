// The processor-in-the-loop board: QEMU's netduinoplus2 (an STM32F405 model with the F407's core and FPU).
// QEMU 7.2 models its USARTs, TIM2-5, SysTick and the NVIC, not its GPIO, RCC, ADC's conversions, DMA,
// TIM1 or IWDG, so this board exchanges the sensors and the bridges' commands with the plant simulator
// over USART1, one frame per control tick (plant_link.hpp): the frame's arrival is the control interrupt.
// USART2 carries the host link and USART3 the EPOS, as on the board. SysTick counts core cycles of QEMU's
// virtual time (with -icount, instructions) for the step's cost.
#include <atomic>
#include <cstring>

#include "dcu/spsc.hpp"

#include "board.hpp"
#include "dcu/config_record.hpp"
#include "firmware/plant_link.hpp"
#include "setup.hpp"
#include "stm32f4.hpp"

namespace fw::board {


namespace r = fw::reg;

namespace {
// the byte rings between a line's interrupt and the main loop (dcu/spsc.hpp: one side pushes, the
// other takes)
template <uint32_t N>
using Ring = dcu::Spsc<uint8_t, N>;
}  // namespace

// (a test image is built with a ring of 32 bytes, so that it fills: PIL_HOST_RING)
#ifndef PIL_HOST_RING
#define PIL_HOST_RING 256
#endif
static Ring<PIL_HOST_RING> g_host;
static Ring<64> g_epos;
// the plant's frames are short: a collector of their own (the host link's holds 563 bytes)
struct PlantRx {
  uint8_t buf[64], out[64];
  size_t n = 0, m = 0;
  bool skip = false;
  bool push(uint8_t c) {
    if (c != 0) {
      if (n == sizeof buf) skip = true, n = 0;
      if (!skip) buf[n++] = c;
      return false;
    }
    const size_t k = n;
    n = 0;
    if (skip || k == 0) return skip = false;
    m = dcu::wire::cobs_decode(buf, k, out);
    return m != SIZE_MAX;
  }
  const uint8_t* frame() const { return out; }
  size_t size() const { return m; }
};
static PlantRx g_plant_rx;
static plant::Hello g_hello{};
static uint32_t g_cycles = 0, g_isr_cycles = 0, g_tick = 0;
static plant::Outputs g_outputs{};
static bool g_started = false;

static void usart_send(uint32_t base, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    while (!(Mmio::read(base + r::USART_SR) & r::USART_SR_TXE)) {
    }
    Mmio::write(base + r::USART_DR, p[i]);
  }
}

static void plant_send(const uint8_t* frame, size_t n) {
  uint8_t e[plant::kStatsFrame + 8];
  e[0] = 0;
  const size_t m = dcu::wire::cobs_encode(frame, n, e + 1);
  e[m + 1] = 0;
  usart_send(r::USART1, e, m + 2);
}

// a configuration's record to the plant (its flash): handed over by the main loop, sent by the control
// interrupt after its OUTPUTS frame (the one context that writes USART1), COBS-encoded as it goes
// (the frame: the type, the record, the CRC-32 of both, as every plant frame)
static const uint8_t* g_store = nullptr;
static uint8_t g_store_crc[4];
static std::atomic<bool> g_store_pending{false};
static void plant_send_record() {
  const uint8_t head = plant::kStored;
  constexpr size_t kRec = dcu::record::kRecordSize;
  auto at = [&](size_t i) { return i == 0 ? head : i <= kRec ? g_store[i - 1] : g_store_crc[i - 1 - kRec]; };
  const size_t n = 1 + kRec + 4;
  uint8_t z = 0;
  usart_send(r::USART1, &z, 1);
  // COBS: each block a code (1 + the bytes before the next zero, at most 254 of them), then those bytes
  for (size_t i = 0; i <= n;) {
    size_t j = i;
    while (j < n && at(j) != 0 && j - i < 254) ++j;
    const uint8_t code = uint8_t(j - i + 1);
    usart_send(r::USART1, &code, 1);
    for (size_t k = i; k < j; ++k) {
      const uint8_t b = at(k);
      usart_send(r::USART1, &b, 1);
    }
    if (j - i == 254 && j < n) i = j;  // (a full block: no zero consumed)
    else i = j + 1;
  }
  usart_send(r::USART1, &z, 1);
}

static uint32_t systick() { return Mmio::read(r::SYST_CVR); }

const uint32_t kCycleMask = 0xFFFFFF;
const float kRateHz = 1000;  // the plant's ticks (sim::RigOptions::control_rate)

bool store_record(const uint8_t* rec, size_t n) {
  if (n != dcu::record::kRecordSize || g_store_pending.load(std::memory_order_acquire)) return false;
  g_store = rec;
  // the CRC-32 of the type and the record, as one run
  const uint8_t head = plant::kStored;
  dcu::wire::put32(g_store_crc, dcu::wire::crc32_more(dcu::wire::crc32(&head, 1), rec, n));
  g_store_pending.store(true, std::memory_order_release);
  return true;
}
bool storing() { return g_store_pending.load(std::memory_order_acquire); }
uint32_t cycles() { return (0xFFFFFFu - Mmio::read(r::SYST_CVR)) & kCycleMask; }

void init() {
  // the links: no clock tree to set (QEMU's RCC is a stub); 8N1 at any rate (QEMU ignores it)
  Mmio bus;
  usart_init(bus, r::USART1, 84000000, 921600, false, r::IRQ_USART1, 1);
  usart_init(bus, r::USART2, 42000000, 921600, true, r::IRQ_USART2, 3);
  usart_init(bus, r::USART3, 42000000, 115200, true, r::IRQ_USART3, 3);
  // TIM2 counting, its interrupt off: QEMU then keeps a virtual-time timer of its own, which wakes its
  // main loop every 100 us of the firmware's time, so that it goes on feeding the USARTs' bytes in (with
  // the CPU never idle and no timer due, QEMU 7.2's main loop can sleep through a USART that has been
  // read and is ready for the next byte: the lockstep then stops)
  Mmio::write(r::TIM2 + r::TIM_PSC, 47);  // QEMU's TIM2 counts at 48 MHz: 1 MHz
  Mmio::write(r::TIM2 + r::TIM_ARR, 99);  // 10 kHz
  Mmio::write(r::TIM2 + r::TIM_CR1, r::TIM_CR1_CEN);
  // SysTick free-running on the core clock, no interrupt: the step's cost
  Mmio::write(r::SYST_RVR, 0xFFFFFF);
  Mmio::write(r::SYST_CVR, 0);
  Mmio::write(r::SYST_CSR, 5);
  // the plant's HELLO: the entropy a board would have from its RNG, and the pace
  for (;;) {
    while (!(Mmio::read(r::USART1 + r::USART_SR) & r::USART_SR_RXNE)) {
    }
    if (g_plant_rx.push(uint8_t(Mmio::read(r::USART1 + r::USART_DR))) && plant::decode_hello(g_plant_rx.frame(), g_plant_rx.size(), g_hello)) break;
  }
}

void start() {
  g_started = true;
  uint8_t f[8];
  plant_send(f, plant::encode_byte_frame(plant::kReady, 1, f));
  Mmio bus;
  usart_init(bus, r::USART1, 84000000, 921600, true, r::IRQ_USART1, 1);  // the control interrupt's
}

void safe_outputs() {
  // the bridges are the plant's: it is told with every outputs frame; a fault handler says so once
  g_outputs.dir = 0;
  for (auto& d : g_outputs.duty) d = 0;
}

void fault_stop() {
  uint8_t f[8];
  plant_send(f, plant::encode_byte_frame(plant::kStopped, g_started ? 2 : 1, f));
}

void apply(const dcu::Outputs<float>& out) {
  g_outputs.tick = g_tick;
  for (int i = 0; i < 4; ++i) g_outputs.duty[i] = out.duty[i];
  g_outputs.dir = 0;
  for (int i = 0; i < 4; ++i) g_outputs.dir |= uint8_t((out.in_a[i] ? 1 : 0) << i) | uint8_t((out.in_b[i] ? 1 : 0) << (4 + i));
  g_outputs.halt = out.turntable_halt ? 1 : 0;
  g_outputs.status = out.status;
  g_outputs.turntable_target = out.turntable_target;
  g_outputs.turntable_velocity = out.turntable_velocity;
  g_outputs.turntable_acceleration = out.turntable_acceleration;
}

// QEMU's USARTs send at once (no line time): the room is unbounded
// QEMU's USARTs also receive at once (no line time): where a line at 921 600 baud brings 92 bytes a
// millisecond, QEMU brings what the pty holds as fast as they are read. So the host line's interrupt
// stops reading while its ring is full: it masks its own line in the NVIC and leaves the byte in DR
// (QEMU holds the rest back while RXNE is set), and a read that made room unmasks it. (Not RXNEIE:
// QEMU 7.2's USART does not lower its interrupt line when RXNEIE is cleared, and the NVIC pends a line
// held high again at the handler's return, so the handler ran again and again and the main loop never
// did.) No byte is lost for the ring's size
size_t host_read(uint8_t* out, size_t cap) {
  const size_t n = g_host.take(out, cap);
  if (n) Mmio::write(r::NVIC_ISER + 4u * (r::IRQ_USART2 / 32), 1u << (r::IRQ_USART2 % 32));
  return n;
}
bool rx_pending() { return !g_host.empty() || !g_epos.empty(); }
size_t host_room() { return SIZE_MAX; }
void host_write(const uint8_t* p, size_t n) { usart_send(r::USART2, p, n); }
size_t epos_read(uint8_t* out, size_t cap) { return g_epos.take(out, cap); }
size_t epos_room() { return SIZE_MAX; }
void epos_write(const uint8_t* p, size_t n) { usart_send(r::USART3, p, n); }
void feed_watchdog() {}  // QEMU 7.2 does not model the IWDG
bool entropy(uint8_t* out, size_t n) {
  if (n > sizeof g_hello.entropy) return false;
  std::memcpy(out, g_hello.entropy, n);
  return true;
}
const uint8_t* key() { return provisioned_key(); }
float speed() { return g_hello.speed > 0 ? g_hello.speed : 1.0f; }

}  // namespace fw::board

// the control interrupt: a sensors frame from the plant completes, the step runs, the outputs go back
extern "C" void USART1_IRQHandler() {
  using namespace fw;
  namespace r = fw::reg;
  const uint32_t t0 = board::systick();
  const uint8_t c = uint8_t(Mmio::read(r::USART1 + r::USART_DR));
  if (!board::g_plant_rx.push(c)) return;
  plant::Sensors s;
  if (!plant::decode_sensors(board::g_plant_rx.frame(), board::g_plant_rx.size(), s)) {
    // between ticks, the plant may ask what the main loop's work has cost
    if (plant::is_byte_frame(board::g_plant_rx.frame(), board::g_plant_rx.size(), plant::kQuery)) {
      uint8_t f[plant::kStatsFrame];
      board::plant_send(f, plant::encode_stats(loop_stats(), f));
    }
    return;
  }
  // the plant asking again for a tick already stepped (its frame or the answer was held up): the same
  // answer, and no second step
  static uint8_t last[56];
  static size_t last_n = 0;
  if (last_n && s.tick == board::g_tick) return board::plant_send(last, last_n);
  Sensors in;
  for (int i = 0; i < 4; ++i) in.adc[i] = s.adc[i], in.diag[i] = (s.diag >> i) & 1;
  board::g_tick = s.tick;
  const uint32_t t1 = board::systick();
  control_tick(in);
  const uint32_t t2 = board::systick();
  board::g_outputs.cycles = board::g_cycles;
  board::g_outputs.isr_cycles = board::g_isr_cycles;
  last_n = plant::encode_outputs(board::g_outputs, last);
  board::plant_send(last, last_n);
  if (board::g_store_pending.load(std::memory_order_acquire)) {
    board::plant_send_record();
    board::g_store_pending.store(false, std::memory_order_release);
  }
  board::g_cycles = (t1 - t2) & 0xFFFFFF;
  board::g_isr_cycles = (t0 - board::systick()) & 0xFFFFFF;
}

extern "C" void USART2_IRQHandler() {
  using namespace fw;
  namespace r = fw::reg;
  while (Mmio::read(r::USART2 + r::USART_SR) & r::USART_SR_RXNE) {
    if (board::g_host.full()) {  // (held in DR until the main loop makes room: host_read)
      Mmio::write(r::NVIC_ICER + 4u * (r::IRQ_USART2 / 32), 1u << (r::IRQ_USART2 % 32));
      return;
    }
    board::g_host.push(uint8_t(Mmio::read(r::USART2 + r::USART_DR)));
  }
}

extern "C" void USART3_IRQHandler() {
  using namespace fw;
  namespace r = fw::reg;
  while (Mmio::read(r::USART3 + r::USART_SR) & r::USART_SR_RXNE) board::g_epos.push(uint8_t(Mmio::read(r::USART3 + r::USART_DR)));
}
