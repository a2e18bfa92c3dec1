#pragma once
// What the DCU firmware needs of its board: the STM32F407 board (board_f407.cpp) or QEMU's netduinoplus2
// in the loop with the plant simulator (board_pil.cpp). The control interrupt is the board's; it calls
// fw::control_tick() with the sensors it read and applies what comes back.

#include <cstddef>
#include <cstdint>

#include "dcu/core.hpp"
#include "firmware/key_record.hpp"
#include "firmware/plant_link.hpp"

namespace fw {

struct Sensors {
  uint16_t adc[dcu::kLinks];       // the potentiometers, 12-bit
  bool diag[dcu::kLinks];          // the bridges' DIAG lines (true: a fault)
};

//! The firmware's control step, from the board's control interrupt: the DCU's tick; its outputs.
const dcu::Outputs<float>& control_tick(const Sensors& s);

namespace board {
//! Clocks, pins, timers, converters and links, with every output in its safe state; not the tick yet.
void init();
//! Starts the control interrupt.
void start();
//! Every bridge at duty 0 and braked (IN_A = IN_B = 0). From any context, faults included.
void safe_outputs();
//! After a fault: whatever the board does to stop (the board: nothing, the watchdog resets; the PIL: says so).
void fault_stop();
//! The DCU's outputs to the bridges: duty on the PWM, the direction on IN_A/IN_B.
void apply(const dcu::Outputs<float>& out);
//! The host link (a serial WiFi bridge on a USART): bytes received since the last call; the room to
//! send without waiting; bytes to send (at most the room).
size_t host_read(uint8_t* out, size_t cap);
size_t host_room();
void host_write(const uint8_t* p, size_t n);
//! The turntable's EPOS on its serial line, the same way.
size_t epos_read(uint8_t* out, size_t cap);
size_t epos_room();
void epos_write(const uint8_t* p, size_t n);
//! Feeds the independent watchdog.
void feed_watchdog();
//! The control interrupt's rate [Hz] (a configuration of another rate is refused).
extern const float kRateHz;
//! Keeps a configuration's record (firmware/config_sector.hpp) for the next start; false when it could
//! not (the sector full, a programming error: the configuration holds until the next start).
//! `rec` stays untouched until storing() is false again.
bool store_record(const uint8_t* rec, size_t n);
bool storing();
//! Sleeps until an interrupt (WFI) unless `busy()` says there is work, checked with interrupts masked so
//! that none is missed between the check and the sleep (PM0214: WFI wakes on a pending interrupt even
//! with PRIMASK set); interrupts are unmasked again on return.
template <class Busy>
inline void idle(Busy&& busy) {
#ifdef __arm__
  asm volatile("cpsid i" ::: "memory");
  if (!busy()) asm volatile("dsb\n wfi" ::: "memory");
  asm volatile("cpsie i\n isb" ::: "memory");
#else
  (void)busy;
#endif
}
//! Bytes waiting in the host link's or the EPOS's receive ring.
bool rx_pending();
//! Random bytes for the unit's nonces; false when the source failed.
bool entropy(uint8_t* out, size_t n);
//! The link key (32 bytes) provisioned into its flash sector, or null when none is.
const uint8_t* key();
//! DCU time per wall-clock time: 1 on the board.
float speed();
//! A free-running count of core cycles, counting up modulo kCycleMask + 1 (DWT's CYCCNT on the board,
//! SysTick's 24 bits in QEMU, which has no DWT): what the main loop's work costs.
uint32_t cycles();
extern const uint32_t kCycleMask;
}  // namespace board

//! What the main loop's work has cost so far, by kind (main.cpp), with the stack's high-water mark.
plant::Stats loop_stats();
//! The stack's deepest use since reset [bytes] and its room, from the pattern startup.cpp paints.
uint32_t stack_used();
uint32_t stack_size();

//! The key at kKeyAddress (firmware/key_record.hpp) when its record is whole, else null.
const uint8_t* provisioned_key();

}  // namespace fw
