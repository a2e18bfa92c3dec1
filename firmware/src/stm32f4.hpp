#pragma once
// The STM32F407's registers the DCU firmware uses (RM0090, the reference manual: addresses, offsets and
// bits as its register maps give them), and the buses that reach them: Mmio on the target, a fake register
// file in the host tests (test/firmware_regs_test.cpp). Set-up code is written against a Bus so that the
// tests check what it writes.

#include <cstdint>

namespace fw {

//! The target's bus: volatile 32-bit loads and stores.
struct Mmio {
  static uint32_t read(uint32_t addr) { return *reinterpret_cast<volatile uint32_t*>(addr); }
  static void write(uint32_t addr, uint32_t v) { *reinterpret_cast<volatile uint32_t*>(addr) = v; }
};

template <class Bus>
inline void set_bits(Bus& b, uint32_t addr, uint32_t mask, uint32_t value) {
  b.write(addr, (b.read(addr) & ~mask) | (value & mask));
}

namespace reg {

// reset and clock control (RM0090 section 7.3)
constexpr uint32_t RCC = 0x40023800;
constexpr uint32_t RCC_CR = RCC + 0x00, RCC_PLLCFGR = RCC + 0x04, RCC_CFGR = RCC + 0x08, RCC_AHB1ENR = RCC + 0x30,
                   RCC_AHB2ENR = RCC + 0x34, RCC_APB1ENR = RCC + 0x40, RCC_APB2ENR = RCC + 0x44, RCC_CSR = RCC + 0x74;
constexpr uint32_t RCC_CR_HSEON = 1u << 16, RCC_CR_HSERDY = 1u << 17, RCC_CR_PLLON = 1u << 24, RCC_CR_PLLRDY = 1u << 25;
constexpr uint32_t RCC_PLLCFGR_SRC_HSE = 1u << 22;
constexpr uint32_t RCC_CFGR_SW_PLL = 2u, RCC_CFGR_SWS_MASK = 3u << 2, RCC_CFGR_SWS_PLL = 2u << 2;
constexpr uint32_t RCC_CSR_LSION = 1u << 0, RCC_CSR_LSIRDY = 1u << 1;
// enable bits
constexpr uint32_t AHB1_GPIOA = 1u << 0, AHB1_GPIOB = 1u << 1, AHB1_GPIOC = 1u << 2, AHB1_GPIOD = 1u << 3,
                   AHB1_GPIOE = 1u << 4, AHB1_DMA2 = 1u << 22;
constexpr uint32_t AHB2_RNG = 1u << 6;
constexpr uint32_t APB1_TIM2 = 1u << 0, APB1_USART2 = 1u << 17, APB1_USART3 = 1u << 18, APB1_PWR = 1u << 28;
constexpr uint32_t APB2_TIM1 = 1u << 0, APB2_USART1 = 1u << 4, APB2_ADC1 = 1u << 8;

// flash interface (3.9) and power (5.4)
constexpr uint32_t FLASH_ACR = 0x40023C00;
// the flash interface's programming (RM0090 section 3.6): keys, status and control
constexpr uint32_t FLASH_KEYR = 0x40023C04, FLASH_SR = 0x40023C0C, FLASH_CR = 0x40023C10;
constexpr uint32_t FLASH_KEY1 = 0x45670123, FLASH_KEY2 = 0xCDEF89AB;
constexpr uint32_t FLASH_SR_EOP = 1u << 0, FLASH_SR_ERRORS = 0xF0u /* WRPERR PGAERR PGPERR PGSERR */, FLASH_SR_BSY = 1u << 16;
constexpr uint32_t FLASH_CR_PG = 1u << 0, FLASH_CR_PSIZE_X32 = 2u << 8, FLASH_CR_LOCK = 1u << 31;
constexpr uint32_t FLASH_ACR_PRFTEN = 1u << 8, FLASH_ACR_ICEN = 1u << 9, FLASH_ACR_DCEN = 1u << 10;
constexpr uint32_t PWR_CR = 0x40007000, PWR_CR_VOS = 1u << 14;

// general-purpose I/O (8.4): port n at GPIOA + 0x400 n
constexpr uint32_t GPIOA = 0x40020000;
constexpr uint32_t gpio(int port) { return GPIOA + 0x400u * uint32_t(port); }
constexpr uint32_t GPIO_MODER = 0x00, GPIO_OTYPER = 0x04, GPIO_OSPEEDR = 0x08, GPIO_PUPDR = 0x0C, GPIO_IDR = 0x10,
                   GPIO_ODR = 0x14, GPIO_BSRR = 0x18, GPIO_AFRL = 0x20, GPIO_AFRH = 0x24;
constexpr uint32_t MODE_INPUT = 0, MODE_OUTPUT = 1, MODE_AF = 2, MODE_ANALOG = 3;
constexpr uint32_t PULL_NONE = 0, PULL_UP = 1, PULL_DOWN = 2;

// timers: TIM1 (advanced, 17.4) and TIM2 (general purpose, 18.4) share these offsets
constexpr uint32_t TIM1 = 0x40010000, TIM2 = 0x40000000;
constexpr uint32_t TIM_CR1 = 0x00, TIM_DIER = 0x0C, TIM_SR = 0x10, TIM_EGR = 0x14, TIM_CCMR1 = 0x18, TIM_CCMR2 = 0x1C,
                   TIM_CCER = 0x20, TIM_CNT = 0x24, TIM_PSC = 0x28, TIM_ARR = 0x2C, TIM_CCR1 = 0x34, TIM_BDTR = 0x44;
constexpr uint32_t tim_ccr(int ch) { return TIM_CCR1 + 4u * uint32_t(ch); }  // ch 0..3
constexpr uint32_t TIM_CR1_CEN = 1u << 0, TIM_CR1_ARPE = 1u << 7, TIM_DIER_UIE = 1u << 0, TIM_SR_UIF = 1u << 0,
                   TIM_EGR_UG = 1u << 0, TIM_BDTR_MOE = 1u << 15;
// output compare: PWM mode 1 (OCxM = 110) with preload (OCxPE) for channels 1/3 (low byte) and 2/4 (high byte)
constexpr uint32_t TIM_CCMR_PWM1_LOW = (6u << 4) | (1u << 3), TIM_CCMR_PWM1_HIGH = (6u << 12) | (1u << 11);
constexpr uint32_t tim_ccer_enable(int ch) { return 1u << (4 * ch); }

// the analog-to-digital converter (13.13) and its common registers
constexpr uint32_t ADC1 = 0x40012000, ADC_COMMON = 0x40012300;
constexpr uint32_t ADC_SR = 0x00, ADC_CR1 = 0x04, ADC_CR2 = 0x08, ADC_SMPR1 = 0x0C, ADC_SMPR2 = 0x10, ADC_SQR1 = 0x2C,
                   ADC_SQR2 = 0x30, ADC_SQR3 = 0x34, ADC_DR = 0x4C, ADC_CCR = 0x04;
constexpr uint32_t ADC_CR1_SCAN = 1u << 8, ADC_CR2_ADON = 1u << 0, ADC_CR2_CONT = 1u << 1, ADC_CR2_DMA = 1u << 8,
                   ADC_CR2_DDS = 1u << 9, ADC_CR2_SWSTART = 1u << 30;

// DMA2 (10.5): stream s at 0x10 + 0x18 s
constexpr uint32_t DMA2 = 0x40026400;
constexpr uint32_t dma2_stream(int s) { return DMA2 + 0x10u + 0x18u * uint32_t(s); }
constexpr uint32_t DMA_SxCR = 0x00, DMA_SxNDTR = 0x04, DMA_SxPAR = 0x08, DMA_SxM0AR = 0x0C;
constexpr uint32_t DMA_CR_EN = 1u << 0, DMA_CR_CIRC = 1u << 8, DMA_CR_MINC = 1u << 10, DMA_CR_PSIZE_16 = 1u << 11,
                   DMA_CR_MSIZE_16 = 1u << 13, DMA_CR_PL_HIGH = 2u << 16;
constexpr uint32_t dma_chsel(uint32_t ch) { return ch << 25; }

// USARTs (30.6)
constexpr uint32_t USART1 = 0x40011000, USART2 = 0x40004400, USART3 = 0x40004800;
constexpr uint32_t USART_SR = 0x00, USART_DR = 0x04, USART_BRR = 0x08, USART_CR1 = 0x0C, USART_CR2 = 0x10, USART_CR3 = 0x14;
constexpr uint32_t USART_SR_RXNE = 1u << 5, USART_SR_TXE = 1u << 7, USART_SR_ORE = 1u << 3;
constexpr uint32_t USART_CR1_UE = 1u << 13, USART_CR1_TE = 1u << 3, USART_CR1_RE = 1u << 2, USART_CR1_RXNEIE = 1u << 5,
                   USART_CR1_TXEIE = 1u << 7;

// independent watchdog (21.4), clocked by the 32 kHz LSI
constexpr uint32_t IWDG_KR = 0x40003000, IWDG_PR = 0x40003004, IWDG_RLR = 0x40003008, IWDG_SR = 0x4000300C;
constexpr uint32_t IWDG_START = 0xCCCC, IWDG_RELOAD = 0xAAAA, IWDG_UNLOCK = 0x5555;

// random number generator (24.4)
constexpr uint32_t RNG_CR = 0x50060800, RNG_SR = 0x50060804, RNG_DR = 0x50060808;
constexpr uint32_t RNG_CR_EN = 1u << 2, RNG_SR_DRDY = 1u << 0, RNG_SR_ERRORS = (1u << 1) | (1u << 2);

// the Cortex-M4 core: system control block, NVIC, SysTick (PM0214)
constexpr uint32_t SCB_VTOR = 0xE000ED08, SCB_AIRCR = 0xE000ED0C, SCB_SHCSR = 0xE000ED24, SCB_CPACR = 0xE000ED88;
constexpr uint32_t NVIC_ISER = 0xE000E100, NVIC_ICER = 0xE000E180, NVIC_IPR = 0xE000E400;
constexpr uint32_t SYST_CSR = 0xE000E010, SYST_RVR = 0xE000E014, SYST_CVR = 0xE000E018;
// the data watchpoint and trace unit's cycle counter (ARMv7-M ARM C1.8), enabled through DEMCR.TRCENA
constexpr uint32_t DEMCR = 0xE000EDFC, DWT_CTRL = 0xE0001000, DWT_CYCCNT = 0xE0001004;
constexpr uint32_t DEMCR_TRCENA = 1u << 24, DWT_CTRL_CYCCNTENA = 1u << 0;

// interrupt numbers (RM0090 table 61)
constexpr int IRQ_TIM2 = 28, IRQ_USART1 = 37, IRQ_USART2 = 38, IRQ_USART3 = 39;

}  // namespace reg

template <class Bus>
inline void nvic_enable(Bus& b, int irq, uint8_t priority) {
  // IPR holds one priority byte per interrupt, its upper 4 bits used on the STM32F4
  const uint32_t ipr = reg::NVIC_IPR + uint32_t(irq & ~3);
  const int shift = 8 * (irq & 3);
  set_bits(b, ipr, 0xFFu << shift, uint32_t(priority << 4) << shift);
  b.write(reg::NVIC_ISER + 4u * uint32_t(irq / 32), 1u << (irq % 32));
}

}  // namespace fw
