// The DCU board: an STM32F407 at 168 MHz from an 8 MHz crystal, the pin map of setup.hpp. TIM2's update
// interrupt at 1 kHz is the control interrupt: it reads the four potentiometers (ADC1 scanning them with
// DMA into adc_buffer, continuously) and the DIAG lines, runs the step, and writes TIM1's four PWM duties
// (10 kHz, the VNH3SP30's most) and IN_A/IN_B. The host link is USART2 (a serial WiFi bridge), the EPOS
// USART3 (RS-232 through a level shifter); both receive by interrupt into rings the main loop empties,
// and send from rings the transmit interrupt empties (the main loop never waits on a line).
// The independent watchdog resets the processor when either the main loop or the control interrupt
// stops for 50 ms (kWatchdogMs); after a reset every pin is an input, and the bridges' inputs are pulled
// down (setup.hpp's pin map: IN_A, IN_B and PWM with pull-downs, and external ones on the board: a
// board fact to check), which brakes them.
#include <atomic>
#include <cstring>

#include "dcu/spsc.hpp"

#include "board.hpp"
#include "firmware/config_sector.hpp"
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

static Ring<256> g_host, g_host_tx;
static Ring<64> g_epos, g_epos_tx;
static volatile uint16_t g_adc[4];  // DMA2 writes the conversions here
static uint32_t g_pwm_period = 1;

namespace {

// into the transmit ring (what does not fit is dropped: the callers ask for room first), then the
// transmit interrupt on
template <uint32_t N>
void usart_queue(uint32_t base, Ring<N>& ring, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n && ring.room() > 0; ++i) ring.push(p[i]);
  Mmio::write(base + r::USART_CR1, Mmio::read(base + r::USART_CR1) | r::USART_CR1_TXEIE);
}

// a USART's interrupt: the received bytes into their ring, the next byte to send from its ring (the
// transmit interrupt off once it is empty)
template <uint32_t N, uint32_t M>
void usart_irq(uint32_t base, Ring<N>& rx, Ring<M>& tx) {
  uint32_t sr;
  while ((sr = Mmio::read(base + r::USART_SR)) & (r::USART_SR_RXNE | r::USART_SR_ORE))
    rx.push(uint8_t(Mmio::read(base + r::USART_DR)));  // (reading DR clears an overrun too)
  if ((sr & r::USART_SR_TXE) && (Mmio::read(base + r::USART_CR1) & r::USART_CR1_TXEIE)) {
    uint8_t c;
    if (tx.take(&c, 1)) Mmio::write(base + r::USART_DR, c);
    else Mmio::write(base + r::USART_CR1, Mmio::read(base + r::USART_CR1) & ~r::USART_CR1_TXEIE);
  }
}

}  // namespace

void init() {
  Mmio bus;
  clock_init(bus);
  pins_init(bus);  // the bridges' inputs low: braked
  g_pwm_period = pwm_init(bus, Clocks::tim_apb2, kPwmHz);
  adc_init(bus, uint32_t(reinterpret_cast<uintptr_t>(&g_adc[0])));
  usart_init(bus, r::USART2, Clocks::apb1, kHostBaud, true, r::IRQ_USART2, 3);
  usart_init(bus, r::USART3, Clocks::apb1, kEposBaud, true, r::IRQ_USART3, 3);
  Mmio::write(r::RNG_CR, r::RNG_CR_EN);
  // the core's cycle counter (DWT), for the main loop's costs
  Mmio::write(r::DEMCR, Mmio::read(r::DEMCR) | r::DEMCR_TRCENA);
  Mmio::write(r::DWT_CYCCNT, 0);
  Mmio::write(r::DWT_CTRL, Mmio::read(r::DWT_CTRL) | r::DWT_CTRL_CYCCNTENA);
  iwdg_init(bus, kWatchdogMs);
}

void start() {
  Mmio bus;
  tick_timer_init(bus, Clocks::tim_apb1, kControlHz, 1);  // above the links' interrupts
}

void safe_outputs() {
  // every PWM compare 0 and every IN_A/IN_B low, by direct writes (no state, callable from a fault)
  for (int ch = 0; ch < 4; ++ch) Mmio::write(r::TIM1 + r::tim_ccr(ch), 0);
  Mmio::write(r::gpio(kBridgePort) + r::GPIO_BSRR, 0xFFu << 16);
}

void fault_stop() {}

void apply(const dcu::Outputs<float>& out) {
  uint32_t set = 0, reset = 0;
  for (int i = 0; i < 4; ++i) {
    const float d = out.duty[i] < 0 ? 0.0f : out.duty[i] > 1 ? 1.0f : out.duty[i];
    Mmio::write(r::TIM1 + r::tim_ccr(i), uint32_t(d * float(g_pwm_period) + 0.5f));
    const uint32_t a = 1u << (2 * i), b = 1u << (2 * i + 1);
    (out.in_a[i] ? set : reset) |= a;
    (out.in_b[i] ? set : reset) |= b;
  }
  Mmio::write(r::gpio(kBridgePort) + r::GPIO_BSRR, set | (reset << 16));
}

const uint32_t kCycleMask = 0xFFFFFFFF;
const float kRateHz = 1000;  // TIM2's update (setup.hpp)

bool store_record(const uint8_t* rec, size_t n) {
  // appended in the sector's next erased slot (firmware/config_sector.hpp); a full sector keeps the
  // configuration until the next start
  dcu::record::Contents c;
  size_t next = 0;
  current_record(reinterpret_cast<const uint8_t*>(kConfigAddress), c, &next);
  if (n != dcu::record::kRecordSize || next >= kConfigSlots) return false;
  Mmio bus;
  return flash_program(bus, kConfigAddress + uint32_t(next * kConfigSlot), rec, n);
}
bool storing() { return false; }  // (store_record() programs before it returns)
uint32_t cycles() { return Mmio::read(r::DWT_CYCCNT); }

size_t host_read(uint8_t* out, size_t cap) { return g_host.take(out, cap); }
bool rx_pending() { return !g_host.empty() || !g_epos.empty(); }
size_t host_room() { return g_host_tx.room(); }
void host_write(const uint8_t* p, size_t n) { usart_queue(r::USART2, g_host_tx, p, n); }
size_t epos_read(uint8_t* out, size_t cap) { return g_epos.take(out, cap); }
size_t epos_room() { return g_epos_tx.room(); }
void epos_write(const uint8_t* p, size_t n) { usart_queue(r::USART3, g_epos_tx, p, n); }
void feed_watchdog() { Mmio::write(r::IWDG_KR, r::IWDG_RELOAD); }

bool entropy(uint8_t* out, size_t n) {
  // the RNG peripheral: 32 bits at a time; a seed or clock error is a failure
  for (size_t i = 0; i < n; i += 4) {
    uint32_t sr = 0;
    for (int k = 0; k < 100000 && !((sr = Mmio::read(r::RNG_SR)) & r::RNG_SR_DRDY); ++k) {
      if (sr & r::RNG_SR_ERRORS) return false;
    }
    if (!(sr & r::RNG_SR_DRDY)) return false;
    const uint32_t v = Mmio::read(r::RNG_DR);
    for (size_t k = 0; k < 4 && i + k < n; ++k) out[i + k] = uint8_t(v >> (8 * k));
  }
  return true;
}

const uint8_t* key() { return provisioned_key(); }
float speed() { return 1.0f; }

}  // namespace fw::board

extern "C" void TIM2_IRQHandler() {
  using namespace fw;
  namespace r = fw::reg;
  Mmio::write(r::TIM2 + r::TIM_SR, 0);
  Sensors s;
  const uint32_t diag = Mmio::read(r::gpio(kDiagPort) + r::GPIO_IDR);
  for (int i = 0; i < 4; ++i) {
    s.adc[i] = uint16_t(board::g_adc[i] & 0x0FFF);
    s.diag[i] = !((diag >> i) & 1);  // open drain, pulled up: low is a fault
  }
  control_tick(s);
}

extern "C" void USART2_IRQHandler() { fw::board::usart_irq(fw::reg::USART2, fw::board::g_host, fw::board::g_host_tx); }
extern "C" void USART3_IRQHandler() { fw::board::usart_irq(fw::reg::USART3, fw::board::g_epos, fw::board::g_epos_tx); }
