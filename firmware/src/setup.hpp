#pragma once
// The DCU board's set-up at register level (RM0090), against a Bus: clocks, the pin map, the PWM timer,
// the control tick's timer, the ADC's scan with DMA, the USARTs, the independent watchdog. The host tests
// (test/firmware_regs_test.cpp) run the same functions against a fake register file and check what the
// reference manual requires: the frequencies that follow from the prescalers and periods, the ADC's
// channel sequence, every pin's mode and alternate function.

#include <cstdint>

#include "stm32f4.hpp"

namespace fw {

//! The clock tree after clock_init(): 168 MHz from an 8 MHz crystal (HSE) through the PLL.
struct Clocks {
  static constexpr uint32_t hse = 8000000;
  static constexpr uint32_t pll_m = 8, pll_n = 336, pll_p = 2, pll_q = 7;  // VCO 336 MHz, USB 48 MHz
  static constexpr uint32_t sysclk = hse / pll_m * pll_n / pll_p;          // 168 MHz
  static constexpr uint32_t apb1 = sysclk / 4, apb2 = sysclk / 2;          // 42 MHz, 84 MHz
  // a timer on a prescaled APB runs at twice its bus (RM0090 7.2)
  static constexpr uint32_t tim_apb1 = 2 * apb1, tim_apb2 = 2 * apb2;      // 84 MHz (TIM2), 168 MHz (TIM1)
  static constexpr uint32_t flash_wait_states = 5;                         // 150-168 MHz at 2.7-3.6 V
};
static_assert(Clocks::sysclk == 168000000 && Clocks::hse / Clocks::pll_m * Clocks::pll_n / Clocks::pll_q == 48000000);

//! One entry of the pin map: what a pin of the board is for.
struct Pin {
  int port;        // 0 = A ... 4 = E
  int pin;         // 0..15
  uint32_t mode;   // reg::MODE_*
  uint32_t af;     // alternate function number (MODE_AF)
  uint32_t pull;   // reg::PULL_*
  const char* what;
};

//! The board's pin map: the one table (docs/firmware.md prints it).
inline constexpr Pin kPins[] = {
    {2, 0, reg::MODE_ANALOG, 0, reg::PULL_NONE, "link 1 potentiometer (ADC123_IN10)"},
    {2, 1, reg::MODE_ANALOG, 0, reg::PULL_NONE, "link 2 potentiometer (ADC123_IN11)"},
    {2, 2, reg::MODE_ANALOG, 0, reg::PULL_NONE, "link 3 potentiometer (ADC123_IN12)"},
    {2, 3, reg::MODE_ANALOG, 0, reg::PULL_NONE, "link 4 potentiometer (ADC123_IN13)"},
    {4, 9, reg::MODE_AF, 1, reg::PULL_DOWN, "link 1 VNH3SP30 PWM (TIM1_CH1)"},
    {4, 11, reg::MODE_AF, 1, reg::PULL_DOWN, "link 2 VNH3SP30 PWM (TIM1_CH2)"},
    {4, 13, reg::MODE_AF, 1, reg::PULL_DOWN, "link 3 VNH3SP30 PWM (TIM1_CH3)"},
    {4, 14, reg::MODE_AF, 1, reg::PULL_DOWN, "link 4 VNH3SP30 PWM (TIM1_CH4)"},
    {3, 0, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 1 VNH3SP30 IN_A"},
    {3, 1, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 1 VNH3SP30 IN_B"},
    {3, 2, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 2 VNH3SP30 IN_A"},
    {3, 3, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 2 VNH3SP30 IN_B"},
    {3, 4, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 3 VNH3SP30 IN_A"},
    {3, 5, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 3 VNH3SP30 IN_B"},
    {3, 6, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 4 VNH3SP30 IN_A"},
    {3, 7, reg::MODE_OUTPUT, 0, reg::PULL_DOWN, "link 4 VNH3SP30 IN_B"},
    {4, 0, reg::MODE_INPUT, 0, reg::PULL_UP, "link 1 VNH3SP30 DIAG/EN (open drain, low: fault)"},
    {4, 1, reg::MODE_INPUT, 0, reg::PULL_UP, "link 2 VNH3SP30 DIAG/EN"},
    {4, 2, reg::MODE_INPUT, 0, reg::PULL_UP, "link 3 VNH3SP30 DIAG/EN"},
    {4, 3, reg::MODE_INPUT, 0, reg::PULL_UP, "link 4 VNH3SP30 DIAG/EN"},
    {0, 2, reg::MODE_AF, 7, reg::PULL_NONE, "host link TX (USART2) to the serial WiFi bridge"},
    {0, 3, reg::MODE_AF, 7, reg::PULL_UP, "host link RX (USART2) from the serial WiFi bridge"},
    {1, 10, reg::MODE_AF, 7, reg::PULL_NONE, "EPOS RS-232 TX (USART3, through a level shifter)"},
    {1, 11, reg::MODE_AF, 7, reg::PULL_UP, "EPOS RS-232 RX (USART3)"},
};

//! The ADC channels of links 1..4, in the scan's order.
inline constexpr uint32_t kAdcChannels[4] = {10, 11, 12, 13};
//! The ports of IN_A/IN_B (D) and DIAG (E).
inline constexpr int kBridgePort = 3, kDiagPort = 4;
inline constexpr uint32_t kPwmHz = 10000, kControlHz = 1000;
inline constexpr uint32_t kHostBaud = 921600, kEposBaud = 115200;
//! The independent watchdog's period: a main loop or control interrupt that stops for this long resets
//! the processor, and the reset puts every output in its safe state.
inline constexpr uint32_t kWatchdogMs = 50;

template <class Bus>
void clock_init(Bus& b) {
  // the crystal, then the regulator's scale 1 for 168 MHz
  set_bits(b, reg::RCC_CR, reg::RCC_CR_HSEON, reg::RCC_CR_HSEON);
  for (int n = 0; n < 100000 && !(b.read(reg::RCC_CR) & reg::RCC_CR_HSERDY); ++n) {
  }
  set_bits(b, reg::RCC_APB1ENR, reg::APB1_PWR, reg::APB1_PWR);
  set_bits(b, reg::PWR_CR, reg::PWR_CR_VOS, reg::PWR_CR_VOS);
  // flash wait states before the clock rises
  b.write(reg::FLASH_ACR, reg::FLASH_ACR_PRFTEN | reg::FLASH_ACR_ICEN | reg::FLASH_ACR_DCEN | Clocks::flash_wait_states);
  // AHB /1, APB1 /4, APB2 /2
  set_bits(b, reg::RCC_CFGR, (0xFu << 4) | (7u << 10) | (7u << 13), (0u << 4) | (5u << 10) | (4u << 13));
  // PLL: HSE / M * N / P; Q for USB
  b.write(reg::RCC_PLLCFGR, Clocks::pll_m | (Clocks::pll_n << 6) | (((Clocks::pll_p / 2) - 1) << 16) |
                                reg::RCC_PLLCFGR_SRC_HSE | (Clocks::pll_q << 24));
  set_bits(b, reg::RCC_CR, reg::RCC_CR_PLLON, reg::RCC_CR_PLLON);
  for (int n = 0; n < 100000 && !(b.read(reg::RCC_CR) & reg::RCC_CR_PLLRDY); ++n) {
  }
  set_bits(b, reg::RCC_CFGR, 3u, reg::RCC_CFGR_SW_PLL);
  for (int n = 0; n < 100000 && (b.read(reg::RCC_CFGR) & reg::RCC_CFGR_SWS_MASK) != reg::RCC_CFGR_SWS_PLL; ++n) {
  }
  // the peripherals' clocks
  set_bits(b, reg::RCC_AHB1ENR, ~0u,
           reg::AHB1_GPIOA | reg::AHB1_GPIOB | reg::AHB1_GPIOC | reg::AHB1_GPIOD | reg::AHB1_GPIOE | reg::AHB1_DMA2);
  set_bits(b, reg::RCC_AHB2ENR, reg::AHB2_RNG, reg::AHB2_RNG);
  set_bits(b, reg::RCC_APB1ENR, reg::APB1_TIM2 | reg::APB1_USART2 | reg::APB1_USART3, reg::APB1_TIM2 | reg::APB1_USART2 | reg::APB1_USART3);
  set_bits(b, reg::RCC_APB2ENR, reg::APB2_TIM1 | reg::APB2_ADC1, reg::APB2_TIM1 | reg::APB2_ADC1);
}

template <class Bus>
void pins_init(Bus& b) {
  // outputs low first (braked), then the modes
  for (const Pin& p : kPins)
    if (p.mode == reg::MODE_OUTPUT) b.write(reg::gpio(p.port) + reg::GPIO_BSRR, 1u << (16 + p.pin));
  for (const Pin& p : kPins) {
    const uint32_t g = reg::gpio(p.port), two = 2u * uint32_t(p.pin);
    set_bits(b, g + reg::GPIO_MODER, 3u << two, p.mode << two);
    set_bits(b, g + reg::GPIO_PUPDR, 3u << two, p.pull << two);
    set_bits(b, g + reg::GPIO_OSPEEDR, 3u << two, (p.mode == reg::MODE_AF ? 2u : 0u) << two);
    if (p.mode == reg::MODE_AF) {
      const uint32_t afr = g + (p.pin < 8 ? reg::GPIO_AFRL : reg::GPIO_AFRH), four = 4u * uint32_t(p.pin % 8);
      set_bits(b, afr, 0xFu << four, p.af << four);
    }
  }
}

//! TIM1's four channels in PWM mode 1 at `hz`: the compare register is the duty times period + 1.
template <class Bus>
uint32_t pwm_init(Bus& b, uint32_t tim_clock, uint32_t hz) {
  const uint32_t period = tim_clock / hz;  // counts per PWM cycle (PSC 0)
  b.write(reg::TIM1 + reg::TIM_PSC, 0);
  b.write(reg::TIM1 + reg::TIM_ARR, period - 1);
  for (int ch = 0; ch < 4; ++ch) b.write(reg::TIM1 + reg::tim_ccr(ch), 0);
  b.write(reg::TIM1 + reg::TIM_CCMR1, reg::TIM_CCMR_PWM1_LOW | reg::TIM_CCMR_PWM1_HIGH);
  b.write(reg::TIM1 + reg::TIM_CCMR2, reg::TIM_CCMR_PWM1_LOW | reg::TIM_CCMR_PWM1_HIGH);
  b.write(reg::TIM1 + reg::TIM_CCER, reg::tim_ccer_enable(0) | reg::tim_ccer_enable(1) | reg::tim_ccer_enable(2) | reg::tim_ccer_enable(3));
  b.write(reg::TIM1 + reg::TIM_BDTR, reg::TIM_BDTR_MOE);  // the advanced timer's main output enable
  b.write(reg::TIM1 + reg::TIM_EGR, reg::TIM_EGR_UG);
  b.write(reg::TIM1 + reg::TIM_CR1, reg::TIM_CR1_ARPE | reg::TIM_CR1_CEN);
  return period;
}

//! TIM2's update interrupt at `hz` (the control tick), counting at 1 MHz.
template <class Bus>
void tick_timer_init(Bus& b, uint32_t tim_clock, uint32_t hz, uint8_t priority) {
  b.write(reg::TIM2 + reg::TIM_PSC, tim_clock / 1000000 - 1);
  b.write(reg::TIM2 + reg::TIM_ARR, 1000000 / hz - 1);
  b.write(reg::TIM2 + reg::TIM_EGR, reg::TIM_EGR_UG);
  b.write(reg::TIM2 + reg::TIM_SR, 0);
  b.write(reg::TIM2 + reg::TIM_DIER, reg::TIM_DIER_UIE);
  nvic_enable(b, reg::IRQ_TIM2, priority);
  b.write(reg::TIM2 + reg::TIM_CR1, reg::TIM_CR1_CEN);
}

//! ADC1 scanning the four potentiometers continuously, DMA2 stream 0 (channel 0) writing them to
//! `buffer` (4 half-words) in a circle: the control tick reads the latest conversions.
template <class Bus>
void adc_init(Bus& b, uint32_t buffer) {
  b.write(reg::ADC_COMMON + reg::ADC_CCR, 1u << 16);  // ADCCLK = APB2 / 4 = 21 MHz (at most 36)
  b.write(reg::ADC1 + reg::ADC_CR1, reg::ADC_CR1_SCAN);
  // 144 cycles a sample (code 110) for channels 10..13: the potentiometers' source impedance
  b.write(reg::ADC1 + reg::ADC_SMPR1, (6u << 0) | (6u << 3) | (6u << 6) | (6u << 9));
  b.write(reg::ADC1 + reg::ADC_SQR1, (4u - 1) << 20);  // four conversions
  b.write(reg::ADC1 + reg::ADC_SQR3, kAdcChannels[0] | (kAdcChannels[1] << 5) | (kAdcChannels[2] << 10) | (kAdcChannels[3] << 15));
  const uint32_t s = reg::dma2_stream(0);
  b.write(s + reg::DMA_SxCR, 0);
  b.write(s + reg::DMA_SxPAR, reg::ADC1 + reg::ADC_DR);
  b.write(s + reg::DMA_SxM0AR, buffer);
  b.write(s + reg::DMA_SxNDTR, 4);
  b.write(s + reg::DMA_SxCR, reg::dma_chsel(0) | reg::DMA_CR_PL_HIGH | reg::DMA_CR_MSIZE_16 | reg::DMA_CR_PSIZE_16 |
                                 reg::DMA_CR_MINC | reg::DMA_CR_CIRC | reg::DMA_CR_EN);
  b.write(reg::ADC1 + reg::ADC_CR2, reg::ADC_CR2_ADON | reg::ADC_CR2_CONT | reg::ADC_CR2_DMA | reg::ADC_CR2_DDS);
  set_bits(b, reg::ADC1 + reg::ADC_CR2, reg::ADC_CR2_SWSTART, reg::ADC_CR2_SWSTART);
}

//! The baud-rate register for oversampling by 16: mantissa and a fraction in sixteenths, rounded.
constexpr uint32_t usart_brr(uint32_t pclk, uint32_t baud) { return (pclk + baud / 2) / baud; }

template <class Bus>
void usart_init(Bus& b, uint32_t base, uint32_t pclk, uint32_t baud, bool rx_interrupt, int irq, uint8_t priority) {
  b.write(base + reg::USART_CR1, 0);
  b.write(base + reg::USART_BRR, usart_brr(pclk, baud));
  b.write(base + reg::USART_CR2, 0);
  b.write(base + reg::USART_CR3, 0);
  b.write(base + reg::USART_CR1, reg::USART_CR1_UE | reg::USART_CR1_TE | reg::USART_CR1_RE | (rx_interrupt ? reg::USART_CR1_RXNEIE : 0));
  if (rx_interrupt) nvic_enable(b, irq, priority);
}

//! The independent watchdog at `ms` (LSI 32 kHz, prescaler 32: 1 kHz counts), started: from then on it
//! can only be fed, never stopped.
template <class Bus>
void iwdg_init(Bus& b, uint32_t ms) {
  set_bits(b, reg::RCC_CSR, reg::RCC_CSR_LSION, reg::RCC_CSR_LSION);
  b.write(reg::IWDG_KR, reg::IWDG_START);
  b.write(reg::IWDG_KR, reg::IWDG_UNLOCK);
  b.write(reg::IWDG_PR, 3);        // /32
  b.write(reg::IWDG_RLR, ms - 1);  // 32 kHz / 32 = 1 count a millisecond
  for (int n = 0; n < 100000 && (b.read(reg::IWDG_SR) & 3u); ++n) {
  }
  b.write(reg::IWDG_KR, reg::IWDG_RELOAD);
}

//! Programs n bytes (a multiple of 4) at a word-aligned, erased flash address, 32 bits at a time (RM0090
//! 3.6.4: the supply between 2.7 and 3.6 V allows x32): unlock, PSIZE x32 and PG, each word written and
//! BSY awaited, the errors checked, PG cleared and the interface locked again. The CPU stalls on flash
//! reads while a word programs (16 us at most): a record of 284 bytes, about a millisecond in all.
template <class Bus>
bool flash_program(Bus& b, uint32_t addr, const uint8_t* p, size_t n) {
  if ((addr & 3) || (n & 3)) return false;
  auto idle = [&] {
    for (uint32_t k = 0; k < 1000000; ++k)
      if (!(b.read(reg::FLASH_SR) & reg::FLASH_SR_BSY)) return true;
    return false;
  };
  if (!idle()) return false;
  if (b.read(reg::FLASH_CR) & reg::FLASH_CR_LOCK) b.write(reg::FLASH_KEYR, reg::FLASH_KEY1), b.write(reg::FLASH_KEYR, reg::FLASH_KEY2);
  b.write(reg::FLASH_SR, reg::FLASH_SR_ERRORS | reg::FLASH_SR_EOP);  // (write 1 to clear)
  b.write(reg::FLASH_CR, reg::FLASH_CR_PSIZE_X32 | reg::FLASH_CR_PG);
  bool ok = true;
  for (size_t i = 0; i < n && ok; i += 4) {
    b.write(addr + uint32_t(i), uint32_t(p[i]) | uint32_t(p[i + 1]) << 8 | uint32_t(p[i + 2]) << 16 | uint32_t(p[i + 3]) << 24);
    ok = idle() && !(b.read(reg::FLASH_SR) & reg::FLASH_SR_ERRORS);
  }
  b.write(reg::FLASH_CR, reg::FLASH_CR_LOCK);
  return ok;
}

}  // namespace fw
