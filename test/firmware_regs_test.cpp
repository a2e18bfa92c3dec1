// The DCU firmware's register-level set-up (firmware/src/setup.hpp, stm32f4.hpp) on the host: the board's
// init() and start() (firmware/src/board_f407.cpp) run against a fake STM32F407 register file, and what
// they leave in the registers, and the order they wrote it in, checked field by field against the
// reference manual. The test decodes every field itself, from its own addresses and bit positions, and
// applies the manual's formulas to them; it does not reuse the code's constants or its arithmetic
// (stm32f4.hpp's names are used only to make the calls the board makes).
//
// The source of the addresses, the fields and the formulas is RM0090 (the STM32F405/415, 407/417,
// 427/437, 429/439 reference manual, Rev 19):
//   2.3, Table 1     the peripherals' base addresses
//   3.5.1, Table 10  flash wait states against HCLK (2.7-3.6 V: one more each 30 MHz); 3.9.1 FLASH_ACR
//                    (LATENCY bits 2:0 on the F405/407)
//   5.4.1            PWR_CR (VOS, bit 14 on the F405/407: scale 1, needed above 144 MHz)
//   7.2              the clock tree: f_VCO = f_in x N / M (input 1-2 MHz, output 100-432 MHz),
//                    SYSCLK = f_VCO / P, PLL48CLK = f_VCO / Q; AHB at most 168 MHz, APB2 84, APB1 42;
//                    a timer on a prescaled APB counts at twice that APB's clock
//   7.3.1-7.3.3      RCC_CR, RCC_PLLCFGR, RCC_CFGR; 7.3.10, 7.3.11, 7.3.13, 7.3.14 the clock enables;
//                    7.3.21 RCC_CSR (LSION/LSIRDY); and their reset values
//   8.4              the GPIO registers (MODER, OTYPER, OSPEEDR, PUPDR, ODR, BSRR, AFRL/AFRH) and their
//                    reset values (port A's and B's debug pins)
//   10.3.3, Table 43 DMA2's request mapping (ADC1: stream 0, channel 0); 10.3.17 a stream's set-up (its
//                    registers written only while EN is 0, EN last); 10.5.5-10.5.8 SxCR, SxNDTR, SxPAR, SxM0AR
//   12.1.3, Table 61 the vector table (TIM2 28, USART2 38, USART3 39)
//   13.13            the ADC's registers (SR..DR at ADC1, CCR at the common block); conversion time =
//                    sampling time + 12 cycles at 12 bits
//   17.3.10, 17.4    TIM1: PWM mode 1 (edge aligned: f = f_TIM / ((PSC + 1)(ARR + 1)), duty CCR / (ARR + 1),
//                    preloads loaded by UG); 18.4 TIM2 (the same formula for its update rate)
//   21.3, 21.4       the independent watchdog: keys 0xCCCC, 0x5555, 0xAAAA; PR, RLR; timeout =
//                    (RLR + 1) x prescaler / f_LSI
//   30.3.4, 30.6     the USART's fractional baud rate (OVER8 = 0: baud = f_PCLK / (16 x USARTDIV),
//                    USARTDIV = mantissa + fraction / 16) and its registers
// and beside it PM0214 4.3 (the Cortex-M4's NVIC: ISER, byte-wide IPR; the STM32F4 implements the upper 4
// priority bits) and DS8626 (the STM32F405/407 datasheet: Table 7 pin definitions, Table 9 alternate
// functions, the LSI's 17 kHz min, 32 kHz typical, 47 kHz max; f_ADC at most 36 MHz).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "setup.hpp"
#include "stm32f4.hpp"

namespace {

// ---------------------------------------------------------------------------------------------------
// RM0090's addresses and offsets, written out here (not taken from stm32f4.hpp)
namespace rm {
constexpr uint32_t TIM2 = 0x40000000, IWDG = 0x40003000, USART2 = 0x40004400, USART3 = 0x40004800,
                   PWR = 0x40007000, TIM1 = 0x40010000, USART1 = 0x40011000, ADC1 = 0x40012000,
                   ADC_COMMON = 0x40012300, GPIOA = 0x40020000, RCC = 0x40023800, FLASH = 0x40023C00,
                   DMA2 = 0x40026400, RNG = 0x50060800;
constexpr uint32_t RCC_CR = RCC + 0x00, RCC_PLLCFGR = RCC + 0x04, RCC_CFGR = RCC + 0x08, RCC_AHB1ENR = RCC + 0x30,
                   RCC_AHB2ENR = RCC + 0x34, RCC_APB1ENR = RCC + 0x40, RCC_APB2ENR = RCC + 0x44, RCC_CSR = RCC + 0x74;
constexpr uint32_t FLASH_ACR = FLASH + 0x00, PWR_CR = PWR + 0x00;
constexpr uint32_t IWDG_KR = IWDG + 0x0, IWDG_PR = IWDG + 0x4, IWDG_RLR = IWDG + 0x8, IWDG_SR = IWDG + 0xC;
constexpr uint32_t gpio(int port) { return GPIOA + 0x400u * uint32_t(port); }
namespace gp {
constexpr uint32_t MODER = 0x00, OTYPER = 0x04, OSPEEDR = 0x08, PUPDR = 0x0C, ODR = 0x14, BSRR = 0x18, AFRL = 0x20,
                   AFRH = 0x24;
}
namespace tim {  // TIM1 (17.4) and TIM2 (18.4) share these
constexpr uint32_t CR1 = 0x00, DIER = 0x0C, SR = 0x10, EGR = 0x14, CCMR1 = 0x18, CCMR2 = 0x1C, CCER = 0x20,
                   PSC = 0x28, ARR = 0x2C, CCR1 = 0x34, BDTR = 0x44;
}
namespace adc {
constexpr uint32_t CR1 = 0x04, CR2 = 0x08, SMPR1 = 0x0C, SQR1 = 0x2C, SQR3 = 0x34, DR = 0x4C;
constexpr uint32_t CCR = ADC_COMMON + 0x04;
}
// DMA2 stream 0 (10.5: stream x at 0x10 + 0x18 x)
constexpr uint32_t DMA2_S0CR = DMA2 + 0x10, DMA2_S0NDTR = DMA2 + 0x14, DMA2_S0PAR = DMA2 + 0x18, DMA2_S0M0AR = DMA2 + 0x1C;
namespace usart {
constexpr uint32_t BRR = 0x08, CR1 = 0x0C, CR2 = 0x10;
}
// the core (PM0214)
constexpr uint32_t NVIC_ISER0 = 0xE000E100, NVIC_IPR0 = 0xE000E400, SCB_AIRCR = 0xE000ED0C;
// interrupt positions (Table 61)
constexpr int IRQ_TIM2 = 28, IRQ_USART2 = 38, IRQ_USART3 = 39;
}  // namespace rm

constexpr uint32_t field(uint32_t v, int lo, int width) { return (v >> lo) & ((1u << width) - 1u); }
constexpr bool bit(uint32_t v, int n) { return (v >> n) & 1u; }

constexpr double kHse = 8e6, kHsi = 16e6;  // the board's crystal; the internal RC

// ---------------------------------------------------------------------------------------------------
// The fake STM32F407: a register file (unknown registers read 0), a log of every access in order, and
// the hardware's behaviour where the code depends on it:
//  - RCC_CR: HSERDY follows HSEON, PLLRDY follows PLLON (the PLL locks only once its source is ready);
//    RCC_CFGR: SWS follows SW (to the PLL only once it is locked); RCC_CSR: LSIRDY follows LSION. Each
//    after `latency` reads that still say "not ready" (0: the first read after the write says ready).
//  - IWDG: KR reads 0; PR and RLR take a write only after 0x5555 (any other key locks them again); SR
//    shows PVU/RVU for `latency` reads after a PR/RLR write (0: SR reads 0).
//  - a peripheral whose RCC enable bit is 0 ignores writes and reads 0 (RM0090 7.3.10-7.3.14); every such
//    access is kept in gated().
//  - DMA2 stream 0: NDTR, PAR, M0AR and SxCR's configuration are write-protected while EN = 1 (10.5);
//    refused writes are kept in dropped(), like the locked IWDG's.
//  - GPIO BSRR sets and resets ODR bits (reads 0); NVIC ISER is write-one-to-set.
// The registers whose other bits the code must keep start at their reset values (RM0090 7.3, 8.4), with
// two deliberate exceptions: every ODR starts at 0xFFFF (as if a boot loader had left the pins high), so
// that the pins' safety rule is checked against the worst start, not the reset's zeros; and PWR_CR starts
// at 0 (scale 2; the F407 resets it to scale 1), so that the regulator check sees the code's write.
struct Access {
  bool write;
  bool effective;  // a write the hardware took
  uint32_t addr, value;
};

class FakeF407 {
 public:
  explicit FakeF407(int latency = 0) : latency_(latency) {
    r_[rm::RCC_CR] = 0x00000083;       // HSION, HSIRDY, HSITRIM 16
    r_[rm::RCC_PLLCFGR] = 0x24003010;  // M 16, N 192, P 2, Q 4, HSI
    r_[rm::RCC_AHB1ENR] = 0x00100000;  // CCMDATARAMEN
    r_[rm::RCC_CSR] = 0x0E000000;      // the reset flags
    r_[rm::IWDG_RLR] = 0x0FFF;
    r_[rm::gpio(0) + rm::gp::MODER] = 0xA8000000;  // PA13 SWDIO, PA14 SWCLK, PA15 JTDI: AF0
    r_[rm::gpio(0) + rm::gp::OSPEEDR] = 0x0C000000;
    r_[rm::gpio(0) + rm::gp::PUPDR] = 0x64000000;
    r_[rm::gpio(1) + rm::gp::MODER] = 0x00000280;  // PB3 JTDO/SWO, PB4 NJTRST: AF0
    r_[rm::gpio(1) + rm::gp::OSPEEDR] = 0x000000C0;
    r_[rm::gpio(1) + rm::gp::PUPDR] = 0x00000100;
    for (int p = 0; p < 9; ++p) r_[rm::gpio(p) + rm::gp::ODR] = 0xFFFF;
  }

  bool hse_dead = false;  // a crystal that never starts

  uint32_t read(uint32_t a) {
    if (!clocked(a)) {
      gated_.push_back({false, false, a, 0});
      note_read(a, 0);
      return 0;
    }
    uint32_t v = 0;
    if (a == rm::RCC_CR) {
      uint32_t& cr = r_[a];
      if (bit(cr, 16) && !bit(cr, 17) && !hse_dead) tick(hse_wait_, [&] { cr |= 1u << 17; });
      const bool src_ready = bit(r_[rm::RCC_PLLCFGR], 22) ? bit(cr, 17) : bit(cr, 1);
      if (bit(cr, 24) && !bit(cr, 25) && src_ready) tick(pll_wait_, [&] { cr |= 1u << 25; });
      v = cr;
    } else if (a == rm::RCC_CFGR) {
      uint32_t& cfgr = r_[a];
      const uint32_t sw = cfgr & 3u;
      const bool can = sw != 2 || bit(r_[rm::RCC_CR], 25);
      if (field(cfgr, 2, 2) != sw && can) tick(sws_wait_, [&] { cfgr = (cfgr & ~0xCu) | (sw << 2); });
      v = cfgr;
    } else if (a == rm::RCC_CSR) {
      uint32_t& csr = r_[a];
      if (bit(csr, 0) && !bit(csr, 1)) tick(lsi_wait_, [&] { csr |= 2u; });
      v = csr;
    } else if (a == rm::IWDG_SR) {
      v = (pvu_ > 0 ? 1u : 0u) | (rvu_ > 0 ? 2u : 0u);
      if (pvu_ > 0) --pvu_;
      if (rvu_ > 0) --rvu_;
    } else if (a == rm::IWDG_KR || is_gpio(a, rm::gp::BSRR)) {
      v = 0;
    } else {
      v = peek(a);
    }
    note_read(a, v);
    return v;
  }

  void write(uint32_t a, uint32_t v) {
    run_ = 0;
    log_.push_back({true, true, a, v});
    Access& me = log_.back();
    if (!clocked(a)) {
      me.effective = false;
      gated_.push_back(me);
      return;
    }
    const uint32_t old = peek(a);
    if (a == rm::RCC_CR) {
      const uint32_t ro = (1u << 1) | (1u << 17) | (1u << 25);  // HSIRDY, HSERDY, PLLRDY
      uint32_t nv = (v & ~ro) | (old & ro);
      if (!bit(nv, 16)) nv &= ~(1u << 17);
      if (!bit(nv, 24)) nv &= ~(1u << 25);
      if (bit(nv, 16) && !bit(old, 16)) hse_wait_ = latency_;
      if (bit(nv, 24) && !bit(old, 24)) pll_wait_ = latency_;
      r_[a] = nv;
    } else if (a == rm::RCC_CFGR) {
      r_[a] = (v & ~0xCu) | (old & 0xCu);  // SWS is read-only
      if ((v & 3u) != (old & 3u)) sws_wait_ = latency_;
    } else if (a == rm::RCC_CSR) {
      uint32_t nv = (v & ~2u) | (old & 2u);
      if (!bit(nv, 0)) nv &= ~2u;
      if (bit(nv, 0) && !bit(old, 0)) lsi_wait_ = latency_;
      r_[a] = nv;
    } else if (a == rm::IWDG_KR) {
      const uint32_t key = v & 0xFFFF;
      if (key == 0xCCCC) started_ = true;
      iwdg_unlocked_ = key == 0x5555;
    } else if (a == rm::IWDG_PR || a == rm::IWDG_RLR) {
      if (!iwdg_unlocked_) {
        me.effective = false;
        dropped_.push_back(me);
        return;
      }
      r_[a] = v & (a == rm::IWDG_PR ? 7u : 0xFFFu);
      (a == rm::IWDG_PR ? pvu_ : rvu_) = latency_;
    } else if (a == rm::IWDG_SR) {
      // read-only
    } else if (is_gpio(a, rm::gp::BSRR)) {
      uint32_t& odr = r_[a - rm::gp::BSRR + rm::gp::ODR];
      odr = ((odr & ~(v >> 16)) | v) & 0xFFFF;  // set wins over reset
    } else if (a >= rm::NVIC_ISER0 && a < rm::NVIC_ISER0 + 0x20) {
      r_[a] = old | v;
    } else if (a == rm::DMA2_S0NDTR || a == rm::DMA2_S0PAR || a == rm::DMA2_S0M0AR) {
      if (bit(peek(rm::DMA2_S0CR), 0)) {
        me.effective = false;
        dropped_.push_back(me);
        return;
      }
      r_[a] = v;
    } else if (a == rm::DMA2_S0CR && bit(old, 0)) {
      r_[a] = (old & ~1u) | (v & 1u);  // only EN can change while enabled
      if ((v & ~1u) != (old & ~1u)) dropped_.push_back(me);
    } else {
      r_[a] = v;
    }
  }

  uint32_t peek(uint32_t a) const {
    const auto it = r_.find(a);
    return it == r_.end() ? 0 : it->second;
  }
  const std::vector<Access>& log() const { return log_; }
  const std::vector<Access>& gated() const { return gated_; }
  const std::vector<Access>& dropped() const { return dropped_; }
  bool iwdg_started() const { return started_; }
  //! The most reads of one address in a row with no write between them: a polling loop's length.
  int longest_poll() const { return longest_; }

 private:
  static bool is_gpio(uint32_t a, uint32_t off) {
    return a >= rm::GPIOA && a < rm::gpio(9) && (a - rm::GPIOA) % 0x400 == off;
  }
  // the clock gates (RM0090 7.3.10, 7.3.11, 7.3.13, 7.3.14)
  bool clocked(uint32_t a) const {
    struct Gate {
      uint32_t base, enr;
      int bit;
    };
    static const std::vector<Gate> gates = [] {
      std::vector<Gate> g;
      for (int p = 0; p < 9; ++p) g.push_back({rm::gpio(p), rm::RCC_AHB1ENR, p});
      g.push_back({rm::DMA2, rm::RCC_AHB1ENR, 22});
      g.push_back({rm::RNG, rm::RCC_AHB2ENR, 6});
      g.push_back({rm::TIM2, rm::RCC_APB1ENR, 0});
      g.push_back({rm::USART2, rm::RCC_APB1ENR, 17});
      g.push_back({rm::USART3, rm::RCC_APB1ENR, 18});
      g.push_back({rm::PWR, rm::RCC_APB1ENR, 28});
      g.push_back({rm::TIM1, rm::RCC_APB2ENR, 0});
      g.push_back({rm::USART1, rm::RCC_APB2ENR, 4});
      g.push_back({rm::ADC1, rm::RCC_APB2ENR, 8});  // ADC1 and the common registers at +0x300
      return g;
    }();
    for (const Gate& g : gates)
      if (a >= g.base && a < g.base + 0x400) return bit(peek(g.enr), g.bit);
    return true;  // RCC, FLASH, IWDG, the core
  }
  template <class F>
  static void tick(int& wait, F ready) {
    if (wait > 0) --wait;
    else ready();
  }
  void note_read(uint32_t a, uint32_t v) {
    run_ = (run_ > 0 && a == run_addr_) ? run_ + 1 : 1;
    run_addr_ = a;
    longest_ = std::max(longest_, run_);
    log_.push_back({false, true, a, v});
  }

  int latency_;
  std::map<uint32_t, uint32_t> r_;
  std::vector<Access> log_, gated_, dropped_;
  int hse_wait_ = 0, pll_wait_ = 0, sws_wait_ = 0, lsi_wait_ = 0, pvu_ = 0, rvu_ = 0;
  bool iwdg_unlocked_ = false, started_ = false;
  int run_ = 0, longest_ = 0;
  uint32_t run_addr_ = 0;
};

// the log's effective writes to `addr` that satisfy `pred`: their positions in the log
std::vector<size_t> writes(const FakeF407& f, uint32_t addr, const std::function<bool(uint32_t)>& pred = {}) {
  std::vector<size_t> out;
  for (size_t i = 0; i < f.log().size(); ++i) {
    const Access& x = f.log()[i];
    if (x.write && x.effective && x.addr == addr && (!pred || pred(x.value))) out.push_back(i);
  }
  return out;
}
constexpr size_t kNever = SIZE_MAX;
size_t first_write(const FakeF407& f, uint32_t addr, const std::function<bool(uint32_t)>& pred = {}) {
  const auto w = writes(f, addr, pred);
  return w.empty() ? kNever : w.front();
}
size_t last_write(const FakeF407& f, uint32_t addr, const std::function<bool(uint32_t)>& pred = {}) {
  const auto w = writes(f, addr, pred);
  return w.empty() ? kNever : w.back();
}

// ---------------------------------------------------------------------------------------------------
// The board's start-up, as board_f407.cpp makes it: init() (its calls of setup.hpp, in order), then start().
// Board.CallsAsThisTestReplaysThem checks that board_f407.cpp still makes these calls.
constexpr uint32_t kAdcBuffer = 0x20001F40;  // where g_adc might be: any half-word-aligned SRAM address

struct Boot {
  FakeF407 bus;
  uint32_t pwm_period = 0;
  explicit Boot(int latency = 0) : bus(latency) {
    namespace r = fw::reg;
    using fw::Clocks;
    fw::clock_init(bus);
    fw::pins_init(bus);
    pwm_period = fw::pwm_init(bus, Clocks::tim_apb2, fw::kPwmHz);
    fw::adc_init(bus, kAdcBuffer);
    fw::usart_init(bus, r::USART2, Clocks::apb1, fw::kHostBaud, true, r::IRQ_USART2, 3);
    fw::usart_init(bus, r::USART3, Clocks::apb1, fw::kEposBaud, true, r::IRQ_USART3, 3);
    fw::iwdg_init(bus, fw::kWatchdogMs);
    // start()
    fw::tick_timer_init(bus, Clocks::tim_apb1, fw::kControlHz, 1);
  }
};

// the calls above as board_f407.cpp spells them (whitespace removed), in init()'s order, then start()'s
const char* const kBoardInitCalls[] = {
    "clock_init(bus);",
    "pins_init(bus);",
    "g_pwm_period=pwm_init(bus,Clocks::tim_apb2,kPwmHz);",
    "adc_init(bus,uint32_t(reinterpret_cast<uintptr_t>(&g_adc[0])));",
    "usart_init(bus,r::USART2,Clocks::apb1,kHostBaud,true,r::IRQ_USART2,3);",
    "usart_init(bus,r::USART3,Clocks::apb1,kEposBaud,true,r::IRQ_USART3,3);",
    "iwdg_init(bus,kWatchdogMs);",
};
const char* const kBoardStartCall = "tick_timer_init(bus,Clocks::tim_apb1,kControlHz,1);";
const char* const kBoardDutyScale = "uint32_t(d*float(g_pwm_period)+0.5f)";  // apply(): CCR from a duty
constexpr uint8_t kTickPriority = 1, kLinkPriority = 3;                      // as passed above

// ---------------------------------------------------------------------------------------------------
// The clock tree that a PLLCFGR and a CFGR give (RM0090 7.2, 7.3.2, 7.3.3)
struct Tree {
  uint32_t m, n, p, q, sw;
  bool pll_hse;
  double vco_in, vco, pll_p, pll_q, sysclk, hclk, pclk1, pclk2, tim_apb1, tim_apb2;
  uint32_t ahb_div, apb1_div, apb2_div;
};

uint32_t ahb_divider(uint32_t hpre) {
  static const uint32_t d[8] = {2, 4, 8, 16, 64, 128, 256, 512};  // 1000..1111 (no /32)
  return hpre < 8 ? 1 : d[hpre - 8];
}
uint32_t apb_divider(uint32_t ppre) { return ppre < 4 ? 1 : 1u << (ppre - 3); }  // 0xx /1, 100 /2 .. 111 /16

Tree tree(uint32_t pllcfgr, uint32_t cfgr) {
  Tree t{};
  t.m = field(pllcfgr, 0, 6), t.n = field(pllcfgr, 6, 9), t.p = 2 * (field(pllcfgr, 16, 2) + 1);
  t.pll_hse = bit(pllcfgr, 22), t.q = field(pllcfgr, 24, 4);
  t.vco_in = (t.pll_hse ? kHse : kHsi) / double(t.m);
  t.vco = t.vco_in * double(t.n);
  t.pll_p = t.vco / double(t.p);
  t.pll_q = t.q ? t.vco / double(t.q) : NAN;
  t.sw = field(cfgr, 0, 2);
  t.sysclk = t.sw == 0 ? kHsi : t.sw == 1 ? kHse : t.sw == 2 ? t.pll_p : NAN;
  t.ahb_div = ahb_divider(field(cfgr, 4, 4));
  t.apb1_div = apb_divider(field(cfgr, 10, 3));
  t.apb2_div = apb_divider(field(cfgr, 13, 3));
  t.hclk = t.sysclk / t.ahb_div;
  t.pclk1 = t.hclk / t.apb1_div;
  t.pclk2 = t.hclk / t.apb2_div;
  t.tim_apb1 = t.apb1_div == 1 ? t.pclk1 : 2 * t.pclk1;
  t.tim_apb2 = t.apb2_div == 1 ? t.pclk2 : 2 * t.pclk2;
  return t;
}
Tree tree(const FakeF407& f) { return tree(f.peek(rm::RCC_PLLCFGR), f.peek(rm::RCC_CFGR)); }

// flash wait states HCLK needs at 2.7-3.6 V (RM0090 Table 10): 0 up to 30 MHz, one more each 30 MHz
int wait_states_needed(double hclk) { return int(std::ceil(hclk / 30e6)) - 1; }

// ===================================================================================================
// the fake itself, and the polling loops

// Each polling loop of the set-up ended because the hardware said ready, not by its iteration limit: after
// the write that starts what the loop waits for, the code read the status register until it said ready
// (and at most latency + 1 times) before it wrote anything else.
struct PollResult {
  bool triggered = false;
  int reads = 0;
  bool ended_ready = false;
};
PollResult poll_after(const FakeF407& f, size_t trigger, uint32_t status, const std::function<bool(uint32_t)>& ready) {
  PollResult r;
  if (trigger == kNever) return r;
  r.triggered = true;
  for (size_t i = trigger + 1; i < f.log().size() && !f.log()[i].write; ++i) {
    if (f.log()[i].addr != status) continue;
    ++r.reads;
    r.ended_ready = ready(f.log()[i].value);
  }
  return r;
}

struct Poll {
  const char* what;
  std::function<size_t(const FakeF407&)> trigger;
  uint32_t status;
  std::function<bool(uint32_t)> ready;
};
const std::vector<Poll>& polls() {
  static const std::vector<Poll> p = {
      {"HSERDY after HSEON", [](const FakeF407& f) { return first_write(f, rm::RCC_CR, [](uint32_t v) { return bit(v, 16); }); },
       rm::RCC_CR, [](uint32_t v) { return bit(v, 17); }},
      {"PLLRDY after PLLON", [](const FakeF407& f) { return first_write(f, rm::RCC_CR, [](uint32_t v) { return bit(v, 24); }); },
       rm::RCC_CR, [](uint32_t v) { return bit(v, 25); }},
      {"SWS = PLL after SW = PLL",
       [](const FakeF407& f) { return first_write(f, rm::RCC_CFGR, [](uint32_t v) { return field(v, 0, 2) == 2; }); },
       rm::RCC_CFGR, [](uint32_t v) { return field(v, 2, 2) == 2; }},
      {"IWDG SR clear after PR/RLR",
       [](const FakeF407& f) {
         const size_t a = last_write(f, rm::IWDG_PR), b = last_write(f, rm::IWDG_RLR);
         return a == kNever || b == kNever ? kNever : std::max(a, b);
       },
       rm::IWDG_SR, [](uint32_t v) { return (v & 3u) == 0; }},
  };
  return p;
}

TEST(Polls, EachEndsOnReadyNotOnItsLimit) {
  for (const int latency : {0, 1, 5}) {
    const Boot b(latency);
    for (const Poll& p : polls()) {
      const PollResult r = poll_after(b.bus, p.trigger(b.bus), p.status, p.ready);
      EXPECT_TRUE(r.triggered) << p.what;
      EXPECT_TRUE(r.ended_ready) << p.what << " at latency " << latency << ": " << r.reads << " reads";
      // the code waited (latency reads said "not ready") and did not spin on
      EXPECT_EQ(r.reads, latency + 1) << p.what << " at latency " << latency;
    }
    EXPECT_LE(b.bus.longest_poll(), latency + 1) << "a loop polled longer than the hardware needed";
    EXPECT_TRUE(b.bus.iwdg_started());
  }
}

TEST(Polls, ASpinIsNoticed) {
  // the test's own check: a crystal that never starts makes clock_init spin, and the checks above see it
  FakeF407 f;
  f.hse_dead = true;
  fw::clock_init(f);
  const Poll& hse = polls()[0];
  const PollResult r = poll_after(f, hse.trigger(f), hse.status, hse.ready);
  EXPECT_TRUE(r.triggered);
  EXPECT_FALSE(r.ended_ready);
  EXPECT_GT(r.reads, 1000);
  EXPECT_GT(f.longest_poll(), 1000);
}

TEST(Polls, NoAccessToAnUnclockedOrLockedRegister) {
  const Boot b;
  for (const Access& a : b.bus.gated())
    ADD_FAILURE() << (a.write ? "write" : "read") << " of 0x" << std::hex << a.addr << " with its peripheral's clock off";
  for (const Access& a : b.bus.dropped())
    ADD_FAILURE() << "write of 0x" << std::hex << a.value << " to 0x" << a.addr << " refused (write-protected)";
}

// ===================================================================================================
// 1. clocks

TEST(Clocks, PllGives168MHzFromTheCrystal) {
  const Boot b;
  const uint32_t cr = b.bus.peek(rm::RCC_CR);
  EXPECT_TRUE(bit(cr, 16)) << "HSEON";
  EXPECT_FALSE(bit(cr, 18)) << "HSEBYP: the board has a crystal, not an external clock";
  EXPECT_TRUE(bit(cr, 24)) << "PLLON";
  const Tree t = tree(b.bus);
  EXPECT_TRUE(t.pll_hse) << "PLLSRC: HSE";
  EXPECT_GE(t.m, 2u);
  EXPECT_LE(t.m, 63u);
  EXPECT_GE(t.n, 50u);
  EXPECT_LE(t.n, 432u);
  EXPECT_GE(t.q, 2u);
  EXPECT_GE(t.vco_in, 1e6) << "VCO input";
  EXPECT_LE(t.vco_in, 2e6) << "VCO input";
  EXPECT_GE(t.vco, 100e6) << "VCO output";
  EXPECT_LE(t.vco, 432e6) << "VCO output";
  EXPECT_DOUBLE_EQ(t.pll_p, 168e6) << "SYSCLK = 8 MHz / M * N / P";
  // PLL48CLK: USB OTG FS and SDIO need 48 MHz, and the RNG (the unit's entropy) at most 48
  EXPECT_DOUBLE_EQ(t.pll_q, 48e6) << "PLL48CLK = 8 MHz / M * N / Q";
  std::printf("[ figure   ] PLL M %u N %u P %u Q %u: VCO in %.3g MHz, VCO %.4g MHz, SYSCLK %.4g MHz, PLL48CLK %.3g MHz\n",
              t.m, t.n, t.p, t.q, t.vco_in / 1e6, t.vco / 1e6, t.pll_p / 1e6, t.pll_q / 1e6);
}

TEST(Clocks, SwitchedToThePllWithTheBusesInSpec) {
  const Boot b;
  const uint32_t cfgr = b.bus.peek(rm::RCC_CFGR);
  const Tree t = tree(b.bus);
  EXPECT_EQ(t.sw, 2u) << "SW: PLL";
  EXPECT_EQ(field(cfgr, 2, 2), 2u) << "SWS: PLL";
  EXPECT_EQ(t.ahb_div, 1u) << "HPRE";
  EXPECT_EQ(t.apb1_div, 4u) << "PPRE1 (bits 12:10)";
  EXPECT_EQ(t.apb2_div, 2u) << "PPRE2 (bits 15:13)";
  EXPECT_DOUBLE_EQ(t.hclk, 168e6);
  EXPECT_DOUBLE_EQ(t.pclk1, 42e6);
  EXPECT_DOUBLE_EQ(t.pclk2, 84e6);
  EXPECT_LE(t.hclk, 168e6);
  EXPECT_LE(t.pclk1, 42e6) << "APB1 at most 42 MHz";
  EXPECT_LE(t.pclk2, 84e6) << "APB2 at most 84 MHz";
  EXPECT_DOUBLE_EQ(t.tim_apb1, 84e6) << "TIM2's clock: 2 x APB1 (APB1 prescaled)";
  EXPECT_DOUBLE_EQ(t.tim_apb2, 168e6) << "TIM1's clock: 2 x APB2 (APB2 prescaled)";
  std::printf("[ figure   ] HCLK %.4g MHz, APB1 %.3g MHz (timers %.3g), APB2 %.3g MHz (timers %.4g)\n", t.hclk / 1e6,
              t.pclk1 / 1e6, t.tim_apb1 / 1e6, t.pclk2 / 1e6, t.tim_apb2 / 1e6);
}

TEST(Clocks, FlashWaitStatesBeforeTheSwitch) {
  const Boot b;
  const uint32_t acr = b.bus.peek(rm::FLASH_ACR);
  EXPECT_EQ(field(acr, 0, 3), 5u) << "LATENCY";
  EXPECT_EQ(int(field(acr, 0, 3)), wait_states_needed(168e6)) << "Table 10 at 168 MHz, 2.7-3.6 V";
  EXPECT_TRUE(bit(acr, 9) && bit(acr, 10)) << "ICEN, DCEN: at 5 wait states the caches carry the control step";
  EXPECT_TRUE(bit(acr, 8)) << "PRFTEN";
  const size_t ws = first_write(b.bus, rm::FLASH_ACR, [](uint32_t v) { return field(v, 0, 3) >= 5; });
  const size_t sw = first_write(b.bus, rm::RCC_CFGR, [](uint32_t v) { return field(v, 0, 2) == 2; });
  ASSERT_NE(ws, kNever);
  ASSERT_NE(sw, kNever);
  EXPECT_LT(ws, sw) << "the wait states must be written before SYSCLK switches to the PLL";
}

TEST(Clocks, RegulatorScale1BeforeTheSwitch) {
  const Boot b;
  EXPECT_TRUE(bit(b.bus.peek(rm::PWR_CR), 14)) << "PWR_CR VOS: scale 1";
  const size_t vos = first_write(b.bus, rm::PWR_CR, [](uint32_t v) { return bit(v, 14); });
  const size_t sw = first_write(b.bus, rm::RCC_CFGR, [](uint32_t v) { return field(v, 0, 2) == 2; });
  ASSERT_NE(vos, kNever) << "no write of VOS the hardware took (PWR's clock on first)";
  EXPECT_LT(vos, sw);
}

// every state the set-up passes through is in spec, not only the last: after each write, replayed from
// reset, HCLK and the APBs within their maxima, the flash's wait states enough for HCLK, scale 1 above
// 144 MHz, the PLL configured only while it is off, and SYSCLK on the PLL only while it is on.
TEST(Clocks, InSpecAtEveryStepOfTheSequence) {
  const Boot b;
  uint32_t cr = 0x83, pllcfgr = 0x24003010, cfgr = 0, acr = 0, pwr = 0;
  int checked = 0;
  for (size_t i = 0; i < b.bus.log().size(); ++i) {
    const Access& a = b.bus.log()[i];
    if (!a.write || !a.effective) continue;
    if (a.addr == rm::RCC_PLLCFGR) {
      EXPECT_FALSE(bit(cr, 24)) << "PLLCFGR written with the PLL on, at " << i;
    }
    if (a.addr == rm::RCC_CR) cr = a.value;
    else if (a.addr == rm::RCC_PLLCFGR) pllcfgr = a.value;
    else if (a.addr == rm::RCC_CFGR) cfgr = a.value;
    else if (a.addr == rm::FLASH_ACR) acr = a.value;
    else if (a.addr == rm::PWR_CR) pwr = a.value;
    else continue;
    ++checked;
    const Tree t = tree(pllcfgr, cfgr);
    ASSERT_NE(t.sw, 3u) << "SW = 11 is not allowed, at " << i;
    if (t.sw == 2) {
      EXPECT_TRUE(bit(cr, 24)) << "SYSCLK on the PLL with the PLL off, at " << i;
    }
    EXPECT_LE(t.hclk, 168e6) << "at " << i;
    EXPECT_LE(t.pclk1, 42e6) << "APB1 over 42 MHz at " << i;
    EXPECT_LE(t.pclk2, 84e6) << "APB2 over 84 MHz at " << i;
    EXPECT_GE(int(field(acr, 0, 3)), wait_states_needed(t.hclk)) << "too few wait states for " << t.hclk << " Hz at " << i;
    if (t.hclk > 144e6) {
      EXPECT_TRUE(bit(pwr, 14)) << "over 144 MHz in scale 2 at " << i;
    }
  }
  EXPECT_GE(checked, 6);
}

TEST(Clocks, PeripheralClocksEnabled) {
  const Boot b;
  const uint32_t ahb1 = b.bus.peek(rm::RCC_AHB1ENR), ahb2 = b.bus.peek(rm::RCC_AHB2ENR),
                 apb1 = b.bus.peek(rm::RCC_APB1ENR), apb2 = b.bus.peek(rm::RCC_APB2ENR);
  for (int p = 0; p <= 4; ++p) EXPECT_TRUE(bit(ahb1, p)) << "GPIO" << char('A' + p) << "EN";
  EXPECT_TRUE(bit(ahb1, 22)) << "DMA2EN";
  EXPECT_TRUE(bit(ahb2, 6)) << "RNGEN";
  EXPECT_TRUE(bit(apb1, 0)) << "TIM2EN";
  EXPECT_TRUE(bit(apb1, 17)) << "USART2EN";
  EXPECT_TRUE(bit(apb1, 18)) << "USART3EN";
  EXPECT_TRUE(bit(apb1, 28)) << "PWREN";
  EXPECT_TRUE(bit(apb2, 0)) << "TIM1EN";
  EXPECT_TRUE(bit(apb2, 8)) << "ADC1EN";
}

// ===================================================================================================
// 2. TIM1: the bridges' PWM

TEST(Pwm, Tim1At10kHz) {
  const Boot b;
  const double f_tim = tree(b.bus).tim_apb2;
  ASSERT_DOUBLE_EQ(f_tim, 168e6);
  const uint32_t psc = b.bus.peek(rm::TIM1 + rm::tim::PSC), arr = b.bus.peek(rm::TIM1 + rm::tim::ARR);
  EXPECT_LE(psc, 0xFFFFu);
  EXPECT_LE(arr, 0xFFFFu) << "TIM1 is a 16-bit timer";
  const uint32_t cr1 = b.bus.peek(rm::TIM1 + rm::tim::CR1);
  EXPECT_EQ(field(cr1, 5, 2), 0u) << "CMS: edge aligned (center aligned would halve the rate)";
  EXPECT_FALSE(bit(cr1, 4)) << "DIR: up";
  const double f_pwm = f_tim / (double(psc + 1) * double(arr + 1));
  EXPECT_DOUBLE_EQ(f_pwm, 10000.0);
  EXPECT_LE(f_pwm, 10000.0) << "the VNH3SP30's most";
  std::printf("[ figure   ] PWM: TIM1 %.4g MHz / ((PSC %u + 1)(ARR %u + 1)) = %.6g Hz, %u steps of duty\n", f_tim / 1e6,
              psc, arr, f_pwm, arr + 1);
}

TEST(Pwm, FourChannelsInPwmMode1WithPreload) {
  const Boot b;
  const uint32_t ccmr1 = b.bus.peek(rm::TIM1 + rm::tim::CCMR1), ccmr2 = b.bus.peek(rm::TIM1 + rm::tim::CCMR2);
  for (int ch = 1; ch <= 4; ++ch) {
    const uint32_t ccmr = ch <= 2 ? ccmr1 : ccmr2;
    const int lo = (ch % 2 == 1) ? 0 : 8;
    EXPECT_EQ(field(ccmr, lo + 0, 2), 0u) << "CC" << ch << "S: output";
    EXPECT_TRUE(bit(ccmr, lo + 3)) << "OC" << ch << "PE";
    EXPECT_EQ(field(ccmr, lo + 4, 3), 6u) << "OC" << ch << "M: PWM mode 1 (110)";
  }
  const uint32_t ccer = b.bus.peek(rm::TIM1 + rm::tim::CCER);
  for (int ch = 1; ch <= 4; ++ch) {
    EXPECT_TRUE(bit(ccer, 4 * (ch - 1))) << "CC" << ch << "E";
    EXPECT_FALSE(bit(ccer, 4 * (ch - 1) + 1)) << "CC" << ch << "P: active high";
    if (ch < 4) {
      EXPECT_FALSE(bit(ccer, 4 * (ch - 1) + 2)) << "CC" << ch << "NE: no complementary output";
    }
  }
  EXPECT_TRUE(bit(b.bus.peek(rm::TIM1 + rm::tim::BDTR), 15)) << "BDTR MOE";
  EXPECT_TRUE(bit(b.bus.peek(rm::TIM1 + rm::tim::CR1), 0)) << "CR1 CEN";
  // duty 0 from the start: each CCR written 0, never anything else, before the outputs are enabled
  const size_t enable = std::min({first_write(b.bus, rm::TIM1 + rm::tim::CCER, [](uint32_t v) { return (v & 0x1111u) != 0; }),
                                  first_write(b.bus, rm::TIM1 + rm::tim::BDTR, [](uint32_t v) { return bit(v, 15); }),
                                  first_write(b.bus, rm::TIM1 + rm::tim::CR1, [](uint32_t v) { return bit(v, 0); })});
  ASSERT_NE(enable, kNever);
  for (int ch = 0; ch < 4; ++ch) {
    const uint32_t ccr = rm::TIM1 + rm::tim::CCR1 + 4u * uint32_t(ch);
    EXPECT_EQ(b.bus.peek(ccr), 0u) << "CCR" << ch + 1;
    EXPECT_TRUE(writes(b.bus, ccr, [](uint32_t v) { return v != 0; }).empty()) << "CCR" << ch + 1 << " written non-zero";
    EXPECT_LT(first_write(b.bus, ccr, [](uint32_t v) { return v == 0; }), enable) << "CCR" << ch + 1 << " 0 before the outputs";
  }
  // the preloads (PSC, ARR, CCRx with OCxPE) reach the counter only at an update: UG after them, before CEN
  const size_t ug = last_write(b.bus, rm::TIM1 + rm::tim::EGR, [](uint32_t v) { return bit(v, 0); });
  const size_t cen = first_write(b.bus, rm::TIM1 + rm::tim::CR1, [](uint32_t v) { return bit(v, 0); });
  ASSERT_NE(ug, kNever);
  EXPECT_GT(ug, last_write(b.bus, rm::TIM1 + rm::tim::ARR));
  EXPECT_GT(ug, last_write(b.bus, rm::TIM1 + rm::tim::PSC));
  EXPECT_GT(ug, last_write(b.bus, rm::TIM1 + rm::tim::CCMR2));
  EXPECT_LT(ug, cen);
}

TEST(Pwm, ThePeriodReturnedIsTheDutyScale) {
  const Boot b;
  const uint32_t arr = b.bus.peek(rm::TIM1 + rm::tim::ARR);
  EXPECT_EQ(b.pwm_period, arr + 1) << "pwm_init's result, which apply() scales the duties by";
  // PWM mode 1, up-counting: OCxREF high while CNT < CCRx; duty CCRx / (ARR + 1), 1 from CCRx > ARR on
  auto duty_of = [&](float d) {
    const uint32_t ccr = uint32_t(d * float(b.pwm_period) + 0.5f);  // board_f407.cpp's apply()
    return double(std::min(ccr, arr + 1)) / double(arr + 1);
  };
  EXPECT_DOUBLE_EQ(duty_of(0.0f), 0.0);
  EXPECT_DOUBLE_EQ(duty_of(1.0f), 1.0);
  EXPECT_NEAR(duty_of(0.5f), 0.5, 1.0 / double(arr + 1));
  EXPECT_NEAR(duty_of(0.3f), 0.3, 1.0 / double(arr + 1));
}

// ===================================================================================================
// 3. TIM2: the control tick, and the NVIC

TEST(Tick, Tim2At1kHzWithItsInterrupt) {
  const Boot b;
  const double f_tim = tree(b.bus).tim_apb1;
  ASSERT_DOUBLE_EQ(f_tim, 84e6);
  const uint32_t psc = b.bus.peek(rm::TIM2 + rm::tim::PSC), arr = b.bus.peek(rm::TIM2 + rm::tim::ARR);
  const uint32_t cr1 = b.bus.peek(rm::TIM2 + rm::tim::CR1);
  EXPECT_LE(psc, 0xFFFFu);
  EXPECT_EQ(field(cr1, 5, 2), 0u) << "CMS: edge aligned";
  const double f = f_tim / (double(psc + 1) * double(arr + 1));
  EXPECT_DOUBLE_EQ(f, 1000.0);
  EXPECT_TRUE(bit(b.bus.peek(rm::TIM2 + rm::tim::DIER), 0)) << "DIER UIE";
  EXPECT_TRUE(bit(cr1, 0)) << "CR1 CEN";
  // PSC is preloaded: an update (UG) after it, before CEN; and the UIF that UG raises cleared before UIE,
  // so that the first tick comes a period after start(), not at once
  const size_t ug = last_write(b.bus, rm::TIM2 + rm::tim::EGR, [](uint32_t v) { return bit(v, 0); });
  const size_t cen = first_write(b.bus, rm::TIM2 + rm::tim::CR1, [](uint32_t v) { return bit(v, 0); });
  ASSERT_NE(ug, kNever);
  EXPECT_GT(ug, last_write(b.bus, rm::TIM2 + rm::tim::PSC));
  EXPECT_LT(ug, cen);
  bool uif = false;
  uint32_t tim2_cr1 = 0;
  for (const Access& a : b.bus.log()) {
    if (!a.write || !a.effective) continue;
    if (a.addr == rm::TIM2 + rm::tim::CR1) tim2_cr1 = a.value;
    if (a.addr == rm::TIM2 + rm::tim::EGR && bit(a.value, 0) && !bit(tim2_cr1, 2)) uif = true;  // UG, URS 0
    if (a.addr == rm::TIM2 + rm::tim::SR) uif = uif && bit(a.value, 0);                         // rc_w0
    if (a.addr == rm::TIM2 + rm::tim::DIER && bit(a.value, 0)) {
      EXPECT_FALSE(uif) << "UIE with UIF pending";
    }
  }
  // the interrupt enabled in the NVIC before the counter runs
  EXPECT_LT(first_write(b.bus, rm::NVIC_ISER0, [](uint32_t v) { return bit(v, 28); }), cen);
  std::printf("[ figure   ] tick: TIM2 %.3g MHz / ((PSC %u + 1)(ARR %u + 1)) = %.6g Hz\n", f_tim / 1e6, psc, arr, f);
}

uint32_t ipr_byte(const FakeF407& f, int irq) {
  return field(f.peek(rm::NVIC_IPR0 + uint32_t(irq / 4) * 4u), 8 * (irq % 4), 8);
}

TEST(Tick, NvicEnablesExactlyTheBoardsInterruptsAtTheirPriorities) {
  const Boot b;
  EXPECT_EQ(b.bus.peek(rm::NVIC_ISER0), 1u << rm::IRQ_TIM2) << "ISER0: TIM2 (28) only";
  EXPECT_EQ(b.bus.peek(rm::NVIC_ISER0 + 4), (1u << (rm::IRQ_USART2 - 32)) | (1u << (rm::IRQ_USART3 - 32)))
      << "ISER1: USART2 (38), USART3 (39)";
  EXPECT_EQ(b.bus.peek(rm::NVIC_ISER0 + 8), 0u);
  // the priority byte: 4 bits implemented, the upper ones
  for (const int irq : {rm::IRQ_TIM2, rm::IRQ_USART2, rm::IRQ_USART3})
    EXPECT_EQ(ipr_byte(b.bus, irq) & 0x0Fu, 0u) << "IRQ " << irq << ": a priority in the unimplemented bits";
  EXPECT_EQ(ipr_byte(b.bus, rm::IRQ_TIM2), uint32_t(kTickPriority) << 4);
  EXPECT_EQ(ipr_byte(b.bus, rm::IRQ_USART2), uint32_t(kLinkPriority) << 4);
  EXPECT_EQ(ipr_byte(b.bus, rm::IRQ_USART3), uint32_t(kLinkPriority) << 4);
  // the tick above the links (numerically lower); with AIRCR's PRIGROUP at its reset 0 all 4 bits are
  // preemption, so the tick preempts a link's interrupt
  EXPECT_LT(ipr_byte(b.bus, rm::IRQ_TIM2), ipr_byte(b.bus, rm::IRQ_USART2));
  EXPECT_LT(ipr_byte(b.bus, rm::IRQ_TIM2), ipr_byte(b.bus, rm::IRQ_USART3));
  EXPECT_TRUE(writes(b.bus, rm::SCB_AIRCR).empty());
  // the neighbours in the same IPR words untouched
  for (const int irq : {29, 30, 31, 36, 37})
    EXPECT_EQ(ipr_byte(b.bus, irq), 0u) << "IRQ " << irq;
}

// ===================================================================================================
// 4. ADC1 and DMA2

TEST(Adc, ScansTheFourPotentiometersInOrder) {
  const Boot b;
  const uint32_t cr1 = b.bus.peek(rm::ADC1 + rm::adc::CR1), cr2 = b.bus.peek(rm::ADC1 + rm::adc::CR2);
  const uint32_t sqr1 = b.bus.peek(rm::ADC1 + rm::adc::SQR1), sqr3 = b.bus.peek(rm::ADC1 + rm::adc::SQR3);
  EXPECT_EQ(field(sqr1, 20, 4), 3u) << "SQR1 L: four conversions";
  const uint32_t want[4] = {10, 11, 12, 13};  // links 1..4 on PC0..PC3 (DS8626 Table 7: ADC123_IN10..13)
  for (int k = 0; k < 4; ++k) EXPECT_EQ(field(sqr3, 5 * k, 5), want[k]) << "SQ" << k + 1;
  // the sampling time of channels 10..13 (SMPR1: channel 10 + j in bits 3j+2:3j), the same for all four
  static const uint32_t cycles[8] = {3, 15, 28, 56, 84, 112, 144, 480};
  const uint32_t smpr1 = b.bus.peek(rm::ADC1 + rm::adc::SMPR1);
  const uint32_t smp10 = field(smpr1, 0, 3);
  for (const uint32_t ch : want) EXPECT_EQ(field(smpr1, 3 * int(ch - 10), 3), smp10) << "SMP" << ch;
  EXPECT_EQ(smp10, 6u) << "144 cycles (code 110)";
  EXPECT_TRUE(bit(cr1, 8)) << "CR1 SCAN";
  EXPECT_EQ(field(cr1, 24, 2), 0u) << "CR1 RES: 12 bits (the tick masks 0x0FFF)";
  EXPECT_TRUE(bit(cr2, 0)) << "CR2 ADON";
  EXPECT_TRUE(bit(cr2, 1)) << "CR2 CONT";
  EXPECT_TRUE(bit(cr2, 8)) << "CR2 DMA";
  EXPECT_TRUE(bit(cr2, 9)) << "CR2 DDS: DMA requests go on after the first circle";
  EXPECT_FALSE(bit(cr2, 11)) << "CR2 ALIGN: right";
  EXPECT_EQ(field(cr2, 28, 2), 0u) << "CR2 EXTEN: software start";
  // started by SWSTART, in a write after the one that set ADON
  const size_t adon = first_write(b.bus, rm::ADC1 + rm::adc::CR2, [](uint32_t v) { return bit(v, 0); });
  const size_t start = first_write(b.bus, rm::ADC1 + rm::adc::CR2, [](uint32_t v) { return bit(v, 30); });
  ASSERT_NE(start, kNever) << "SWSTART";
  EXPECT_LT(adon, start);
  EXPECT_TRUE(bit(b.bus.log()[start].value, 0)) << "ADON kept with SWSTART";
  // ADCCLK = APB2 / ADCPRE at most 36 MHz; a scan's time well inside a control period
  const uint32_t adcpre = field(b.bus.peek(rm::adc::CCR), 16, 2);
  const double adcclk = tree(b.bus).pclk2 / double(2 * (adcpre + 1));
  EXPECT_LE(adcclk, 36e6);
  const double scan = 4 * (cycles[smp10] + 12) / adcclk;
  EXPECT_LT(scan, 0.1e-3) << "a scan far shorter than the 1 ms tick";
  std::printf("[ figure   ] ADC: ADCCLK %.3g MHz, %u sampling cycles (SMP 0b%u%u%u) on channels 10-13, a scan of four %.3g us\n",
              adcclk / 1e6, cycles[smp10], smp10 >> 2 & 1, smp10 >> 1 & 1, smp10 & 1, scan * 1e6);
}

TEST(Adc, Dma2Stream0CopiesTheScanInACircle) {
  const Boot b;
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0PAR), 0x4001204Cu) << "PAR: ADC1_DR";
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0PAR), rm::ADC1 + rm::adc::DR);
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0M0AR), kAdcBuffer) << "M0AR: the buffer passed";
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0M0AR) % 2, 0u) << "half-word aligned";
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0NDTR), 4u) << "NDTR";
  EXPECT_EQ(b.bus.peek(rm::DMA2_S0NDTR), field(b.bus.peek(rm::ADC1 + rm::adc::SQR1), 20, 4) + 1) << "one item a conversion";
  const uint32_t cr = b.bus.peek(rm::DMA2_S0CR);
  EXPECT_EQ(field(cr, 25, 3), 0u) << "CHSEL: channel 0 (ADC1 on stream 0, Table 43)";
  EXPECT_EQ(field(cr, 6, 2), 0u) << "DIR: peripheral to memory";
  EXPECT_TRUE(bit(cr, 10)) << "MINC";
  EXPECT_FALSE(bit(cr, 9)) << "PINC";
  EXPECT_TRUE(bit(cr, 8)) << "CIRC";
  EXPECT_FALSE(bit(cr, 5)) << "PFCTRL: the DMA is the flow controller (needed for CIRC)";
  EXPECT_FALSE(bit(cr, 18)) << "DBM";
  EXPECT_EQ(field(cr, 11, 2), 1u) << "PSIZE: 16 bits";
  EXPECT_EQ(field(cr, 13, 2), 1u) << "MSIZE: 16 bits";
  EXPECT_TRUE(bit(cr, 0)) << "EN";
  // EN last, after the addresses and the count; the stream ready before the ADC makes requests
  const size_t en = first_write(b.bus, rm::DMA2_S0CR, [](uint32_t v) { return bit(v, 0); });
  ASSERT_NE(en, kNever);
  for (const uint32_t r : {rm::DMA2_S0PAR, rm::DMA2_S0M0AR, rm::DMA2_S0NDTR}) {
    ASSERT_NE(last_write(b.bus, r), kNever);
    EXPECT_LT(last_write(b.bus, r), en) << "0x" << std::hex << r;
  }
  EXPECT_LT(en, first_write(b.bus, rm::ADC1 + rm::adc::CR2, [](uint32_t v) { return bit(v, 8); }));
}

// ===================================================================================================
// 5. USART2 (the host link) and USART3 (the EPOS)

struct Line {
  const char* what;
  uint32_t base;
  double want;
  int irq;
};

TEST(Usart, BaudRatesWithin1PercentAndInterrupts) {
  const Boot b;
  const double pclk1 = tree(b.bus).pclk1;
  ASSERT_DOUBLE_EQ(pclk1, 42e6);
  for (const Line& l : {Line{"USART2 (host)", rm::USART2, 921600, rm::IRQ_USART2}, Line{"USART3 (EPOS)", rm::USART3, 115200, rm::IRQ_USART3}}) {
    const uint32_t cr1 = b.bus.peek(l.base + rm::usart::CR1), cr2 = b.bus.peek(l.base + rm::usart::CR2),
                   brr = b.bus.peek(l.base + rm::usart::BRR);
    EXPECT_FALSE(bit(cr1, 15)) << l.what << ": OVER8 0, oversampling by 16";
    const double usartdiv = double(field(brr, 4, 12)) + double(field(brr, 0, 4)) / 16.0;
    ASSERT_GT(usartdiv, 0) << l.what;
    const double baud = pclk1 / (16.0 * usartdiv);
    const double error = (baud - l.want) / l.want;
    EXPECT_LT(std::fabs(error), 0.01) << l.what << ": " << baud << " baud";
    EXPECT_TRUE(bit(cr1, 13)) << l.what << ": UE";
    EXPECT_TRUE(bit(cr1, 3)) << l.what << ": TE";
    EXPECT_TRUE(bit(cr1, 2)) << l.what << ": RE";
    EXPECT_TRUE(bit(cr1, 5)) << l.what << ": RXNEIE (the board receives by interrupt)";
    EXPECT_FALSE(bit(cr1, 7)) << l.what << ": TXEIE off until there is something to send";
    // 8N1: 8 data bits, no parity, one stop bit
    EXPECT_FALSE(bit(cr1, 12)) << l.what << ": M";
    EXPECT_FALSE(bit(cr1, 10)) << l.what << ": PCE";
    EXPECT_EQ(field(cr2, 12, 2), 0u) << l.what << ": STOP";
    EXPECT_TRUE(bit(b.bus.peek(rm::NVIC_ISER0 + 4u * uint32_t(l.irq / 32)), l.irq % 32)) << l.what << ": IRQ " << l.irq;
    std::printf("[ figure   ] %s: BRR 0x%03X (mantissa %u, fraction %u/16), %.1f baud for %.0f: %+.3f %%\n", l.what, brr,
                field(brr, 4, 12), field(brr, 0, 4), baud, l.want, 100 * error);
  }
}

// ===================================================================================================
// 6. the independent watchdog

TEST(Iwdg, KeySequenceAndA50msPeriod) {
  const Boot b;
  std::vector<uint32_t> keys;
  for (const size_t i : writes(b.bus, rm::IWDG_KR)) keys.push_back(b.bus.log()[i].value);
  EXPECT_EQ(keys, (std::vector<uint32_t>{0xCCCC, 0x5555, 0xAAAA})) << "start, unlock, reload";
  const size_t unlock = first_write(b.bus, rm::IWDG_KR, [](uint32_t v) { return v == 0x5555; });
  const size_t reload = first_write(b.bus, rm::IWDG_KR, [](uint32_t v) { return v == 0xAAAA; });
  for (const uint32_t r : {rm::IWDG_PR, rm::IWDG_RLR}) {
    ASSERT_NE(first_write(b.bus, r), kNever);
    EXPECT_GT(first_write(b.bus, r), unlock) << "written after 0x5555";
    EXPECT_LT(last_write(b.bus, r), reload) << "written before 0xAAAA";
  }
  EXPECT_TRUE(bit(b.bus.peek(rm::RCC_CSR), 0)) << "LSION";
  const uint32_t pr = b.bus.peek(rm::IWDG_PR), rlr = b.bus.peek(rm::IWDG_RLR);
  EXPECT_EQ(pr, 3u) << "/32";
  EXPECT_EQ(rlr, 49u);
  const uint32_t div = 4u << std::min(pr, 6u);  // 000 /4 ... 110 and 111 /256
  auto period = [&](double f_lsi) { return double(rlr + 1) * double(div) / f_lsi; };
  EXPECT_NEAR(period(32000), 0.050, 1e-12) << "(RLR + 1) x 32 / 32 kHz";
  // the LSI's spread in the datasheet (DS8626, LSI oscillator characteristics: 17 kHz min, 32 typical,
  // 47 max): the watchdog bites between these two
  const double shortest = period(47000), longest = period(17000);
  const double tick = 1.0 / (tree(b.bus).tim_apb1 /
                             (double(b.bus.peek(rm::TIM2 + rm::tim::PSC) + 1) * double(b.bus.peek(rm::TIM2 + rm::tim::ARR) + 1)));
  EXPECT_GT(shortest, 10 * tick) << "even at the fastest LSI, many control periods before a reset";
  std::printf("[ figure   ] IWDG: PR %u (/%u), RLR %u: %.1f ms at 32 kHz; %.1f ms (47 kHz) to %.1f ms (17 kHz)\n", pr, div,
              rlr, 1e3 * period(32000), 1e3 * shortest, 1e3 * longest);
}

// ===================================================================================================
// 7. the pin map

enum Port { A, B, C, D, E };
struct Want {
  int port, pin;
  uint32_t mode, af, pull;  // mode 0 input, 1 output, 2 AF, 3 analog; pull 0 none, 1 up, 2 down
};
// What the pins must be, from DS8626 (Table 7: PC0..PC3 are ADC123_IN10..IN13; Table 9: TIM1_CH1..CH4 on
// PE9, PE11, PE13, PE14 as AF1, USART2_TX/RX on PA2/PA3 and USART3_TX/RX on PB10/PB11 as AF7) and from
// the board as board_f407.cpp drives it (apply(): link i's IN_A/IN_B on PD(2i)/PD(2i + 1); the tick: link
// i's DIAG on PE(i), open drain, low a fault, so pulled up). Pulls: the bridges' inputs (IN_A, IN_B, PWM)
// down, so that a pin not driven brakes; the receive lines up, their idle level.
const Want kWant[] = {
    {C, 0, 3, 0, 0}, {C, 1, 3, 0, 0}, {C, 2, 3, 0, 0}, {C, 3, 3, 0, 0},      // potentiometers 1..4
    {E, 9, 2, 1, 2}, {E, 11, 2, 1, 2}, {E, 13, 2, 1, 2}, {E, 14, 2, 1, 2},  // PWM 1..4
    {D, 0, 1, 0, 2}, {D, 1, 1, 0, 2}, {D, 2, 1, 0, 2}, {D, 3, 1, 0, 2},      // IN_A/IN_B 1, 2
    {D, 4, 1, 0, 2}, {D, 5, 1, 0, 2}, {D, 6, 1, 0, 2}, {D, 7, 1, 0, 2},      // IN_A/IN_B 3, 4
    {E, 0, 0, 0, 1}, {E, 1, 0, 0, 1}, {E, 2, 0, 0, 1}, {E, 3, 0, 0, 1},      // DIAG 1..4
    {A, 2, 2, 7, 0}, {A, 3, 2, 7, 1}, {B, 10, 2, 7, 0}, {B, 11, 2, 7, 1},    // USART2, USART3 TX/RX
};

std::string pin_name(int port, int pin) { return std::string("P") + char('A' + port) + std::to_string(pin); }

TEST(Pins, TheMapIsTheBoardsAndTheDatasheets) {
  std::set<std::pair<int, int>> seen;
  for (const fw::Pin& p : fw::kPins) {
    EXPECT_TRUE(seen.insert({p.port, p.pin}).second) << pin_name(p.port, p.pin) << " twice in kPins";
    EXPECT_GE(p.port, 0);
    EXPECT_LE(p.port, 4);
    EXPECT_GE(p.pin, 0);
    EXPECT_LE(p.pin, 15);
  }
  EXPECT_EQ(std::size(fw::kPins), std::size(kWant));
  for (const Want& w : kWant) {
    const auto it = std::find_if(std::begin(fw::kPins), std::end(fw::kPins),
                                 [&](const fw::Pin& p) { return p.port == w.port && p.pin == w.pin; });
    ASSERT_NE(it, std::end(fw::kPins)) << pin_name(w.port, w.pin) << " missing from kPins";
    EXPECT_EQ(it->mode, w.mode) << pin_name(w.port, w.pin) << " (" << it->what << ")";
    EXPECT_EQ(it->af, w.af) << pin_name(w.port, w.pin) << " (" << it->what << ")";
    EXPECT_EQ(it->pull, w.pull) << pin_name(w.port, w.pin) << " (" << it->what << ")";
  }
}

uint32_t gpio_reg(const FakeF407& f, int port, uint32_t off) { return f.peek(rm::gpio(port) + off); }
uint32_t afr_field(const FakeF407& f, int port, int pin) {
  return field(gpio_reg(f, port, pin < 8 ? rm::gp::AFRL : rm::gp::AFRH), 4 * (pin % 8), 4);
}

TEST(Pins, RegistersHoldThePinMap) {
  const Boot b;
  for (const fw::Pin& p : fw::kPins) {
    const std::string n = pin_name(p.port, p.pin) + " (" + p.what + ")";
    EXPECT_EQ(field(gpio_reg(b.bus, p.port, rm::gp::MODER), 2 * p.pin, 2), p.mode) << n << ": MODER";
    EXPECT_EQ(field(gpio_reg(b.bus, p.port, rm::gp::PUPDR), 2 * p.pin, 2), p.pull) << n << ": PUPDR";
    EXPECT_EQ(afr_field(b.bus, p.port, p.pin), p.mode == 2 ? p.af : 0u) << n << ": AFR";
    const uint32_t speed = field(gpio_reg(b.bus, p.port, rm::gp::OSPEEDR), 2 * p.pin, 2);
    if (p.mode == 2) {
      EXPECT_GT(speed, 0u) << n << ": OSPEEDR, an AF pin above low speed";
    } else {
      EXPECT_EQ(speed, 0u) << n << ": OSPEEDR, low speed";
    }
    if (p.mode == 1 || p.mode == 2) {
      EXPECT_FALSE(bit(gpio_reg(b.bus, p.port, rm::gp::OTYPER), p.pin)) << n << ": push-pull";
    }
  }
  // the AF pins' speed, as found
  for (const fw::Pin& p : fw::kPins)
    if (p.mode == 2) {
      std::printf("[ figure   ] AF pins at OSPEEDR %u (00 low, 01 medium, 10 fast, 11 high)\n",
                  field(gpio_reg(b.bus, p.port, rm::gp::OSPEEDR), 2 * p.pin, 2));
      break;
    }
}

TEST(Pins, OtherPinsKeepTheirResetState) {
  // PA13/PA14 (SWD), PA15, PB3, PB4 (JTAG) above all: the debugger keeps working
  const Boot b;
  const FakeF407 reset;
  std::set<std::pair<int, int>> mapped;
  for (const fw::Pin& p : fw::kPins) mapped.insert({p.port, p.pin});
  for (int port = 0; port <= 4; ++port)
    for (int pin = 0; pin < 16; ++pin) {
      if (mapped.count({port, pin})) continue;
      for (const uint32_t off : {rm::gp::MODER, rm::gp::PUPDR, rm::gp::OSPEEDR})
        EXPECT_EQ(field(gpio_reg(b.bus, port, off), 2 * pin, 2), field(gpio_reg(reset, port, off), 2 * pin, 2))
            << pin_name(port, pin) << " at offset 0x" << std::hex << off;
      EXPECT_EQ(afr_field(b.bus, port, pin), afr_field(reset, port, pin)) << pin_name(port, pin);
    }
}

// pins_init's safety rule: every output pin (the bridges' IN_A/IN_B) is driven low through BSRR's reset
// half before its MODER makes it an output, so that no bridge input is high at any time between reset and
// set-up, whatever ODR held (the fake starts every ODR at 0xFFFF); and nothing drives one high after.
TEST(Pins, OutputsLowBeforeTheyBecomeOutputs) {
  const Boot b;
  const FakeF407 reset;
  uint32_t odr[5], moder[5], cleared[5] = {};
  for (int p = 0; p < 5; ++p) odr[p] = 0xFFFF, moder[p] = gpio_reg(reset, p, rm::gp::MODER);
  std::set<std::pair<int, int>> became_output;
  for (size_t i = 0; i < b.bus.log().size(); ++i) {
    const Access& a = b.bus.log()[i];
    if (!a.write || !a.effective || a.addr < rm::GPIOA || a.addr >= rm::gpio(5)) continue;
    const int port = int((a.addr - rm::GPIOA) / 0x400);
    const uint32_t off = (a.addr - rm::GPIOA) % 0x400;
    if (off == rm::gp::BSRR) {
      cleared[port] |= (a.value >> 16) & ~a.value & 0xFFFF;
      odr[port] = ((odr[port] & ~(a.value >> 16)) | a.value) & 0xFFFF;
      for (int pin = 0; pin < 16; ++pin)
        if (field(moder[port], 2 * pin, 2) == 1) {
          EXPECT_FALSE(bit(odr[port], pin)) << pin_name(port, pin) << " driven high at " << i;
        }
    } else if (off == rm::gp::ODR) {
      ADD_FAILURE() << "ODR of port " << char('A' + port) << " written directly at " << i;
    } else if (off == rm::gp::MODER) {
      for (int pin = 0; pin < 16; ++pin) {
        if (field(a.value, 2 * pin, 2) != 1 || field(moder[port], 2 * pin, 2) == 1) continue;
        became_output.insert({port, pin});
        EXPECT_TRUE(bit(cleared[port], pin)) << pin_name(port, pin) << " made an output with no BSRR reset before, at " << i;
        EXPECT_FALSE(bit(odr[port], pin)) << pin_name(port, pin) << " made an output while ODR is high, at " << i;
      }
      moder[port] = a.value;
    }
  }
  for (const fw::Pin& p : fw::kPins)
    if (p.mode == 1) {
      EXPECT_TRUE(became_output.count({p.port, p.pin})) << pin_name(p.port, p.pin);
      EXPECT_FALSE(bit(gpio_reg(b.bus, p.port, rm::gp::ODR), p.pin)) << pin_name(p.port, p.pin) << " high after set-up";
    }
  EXPECT_EQ(became_output.size(), 8u) << "the eight IN_A/IN_B";
}

// ===================================================================================================
// the calls this test replays are the board's

std::string read_board_source() {
#ifdef TRIPOD_SOURCE_DIR
  const std::filesystem::path root = TRIPOD_SOURCE_DIR;
#else
  const std::filesystem::path root = std::filesystem::path(__FILE__).parent_path().parent_path();
#endif
  std::ifstream in(root / "firmware" / "src" / "board_f407.cpp");
  std::stringstream s;
  s << in.rdbuf();
  std::string out;
  for (const char c : s.str())
    if (!std::isspace(static_cast<unsigned char>(c))) out += c;
  return out;
}

TEST(Board, CallsAsThisTestReplaysThem) {
  const std::string src = read_board_source();
  ASSERT_FALSE(src.empty()) << "firmware/src/board_f407.cpp not found (define TRIPOD_SOURCE_DIR)";
  const size_t init = src.find("voidinit(){"), start = src.find("voidstart(){");
  ASSERT_NE(init, std::string::npos);
  ASSERT_NE(start, std::string::npos);
  size_t at = init;
  for (const char* call : kBoardInitCalls) {
    const size_t k = src.find(call, at);
    ASSERT_NE(k, std::string::npos) << "init() no longer calls " << call << " (in this order): update Boot";
    EXPECT_LT(k, start) << call;
    at = k + 1;
  }
  EXPECT_NE(src.find(kBoardStartCall, start), std::string::npos) << "start(): " << kBoardStartCall;
  EXPECT_NE(src.find(kBoardDutyScale), std::string::npos) << "apply(): " << kBoardDutyScale;
}

}  // namespace

// The independent watchdog's feed against a fake board: a main loop that runs while the control
// interrupt ticks feeds it once a tick; a main loop that runs on with the interrupt stopped feeds it no
// more, and the watchdog (50 ms, setup.hpp) then resets the board
#include "watchdog_feed.hpp"

TEST(Firmware, TheWatchdogIsFedOnlyWhileTheControlInterruptTicks) {
  fw::WatchdogFeed feed;
  uint32_t ticks = 0, feeds = 0;
  // the main loop passes several times a tick (it sleeps between interrupts), the interrupt ticks
  for (int pass = 0; pass < 1000; ++pass) {
    if (pass % 4 == 3) ++ticks;
    if (feed.due(ticks)) ++feeds;
  }
  EXPECT_EQ(feeds, ticks);  // once a tick, never more
  // the interrupt stops (hung, or its timer dead): the main loop goes on, the watchdog is not fed
  const uint32_t before = feeds;
  for (int pass = 0; pass < 1000; ++pass)
    if (feed.due(ticks)) ++feeds;
  EXPECT_EQ(feeds, before);
  // it ticks again: fed again
  ++ticks;
  EXPECT_TRUE(feed.due(ticks));
  EXPECT_FALSE(feed.due(ticks));
}
