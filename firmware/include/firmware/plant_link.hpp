#pragma once
// The processor-in-the-loop board's link to the plant simulator (tripod pil), on USART1: COBS frames
// with a CRC-32 (dcu/wire.hpp), one SENSORS frame from the plant and one OUTPUTS frame back per control
// tick, in lockstep, so that the plant paces the firmware's control loop deterministically. The same
// definitions serve both ends.

#include <cstdint>
#include <cstring>

#include "dcu/wire.hpp"

namespace fw::plant {

enum Type : uint8_t { kHello = 0x01, kSensors = 0x02, kQuery = 0x03, kReady = 0x81, kOutputs = 0x82, kStopped = 0x83, kStats = 0x84, kStored = 0x85 };
// STORED (firmware -> plant, after an OUTPUTS frame): a configuration's record for the flash (the type, then
// dcu/config_record.hpp's bytes); the plant keeps it, as the board's flash would (QEMU's flash is read-only)

struct Hello {           // plant -> firmware, once: what the board would have from its RNG, and its pace
  uint8_t entropy[32];
  float speed;           // DCU time per wall-clock time
};
struct Sensors {         // plant -> firmware, every tick
  uint32_t tick;
  uint16_t adc[4];
  uint8_t diag;          // bit i: link i's DIAG line asserted
};
struct Outputs {         // firmware -> plant, every tick
  uint32_t tick;
  float duty[4];         // the duties as the core gave them
  uint8_t dir;           // bits 0-3: IN_A of links 1-4; bits 4-7: IN_B
  uint8_t halt;          // the turntable halted
  uint32_t status;
  float turntable_target, turntable_velocity, turntable_acceleration;
  uint32_t cycles;       // SysTick counts the previous control step took: the unit's tick and its outputs
  uint32_t isr_cycles;   // ... and the whole interrupt, this link's frames (the board's ADC and PWM) included
};
struct Ready {           // firmware -> plant, once started (or not: why)
  uint8_t ok;            // 1: running; 0: no key or a refused configuration
};
// plant -> firmware, at any time between ticks: QUERY (a byte frame); the answer, STATS: what the main
// loop's work cost, in core cycles, by kind
struct Cost {
  uint32_t n = 0, mean = 0, max = 0;
};
struct Stats {
  enum Kind { hello, heartbeat, command, knots, resend, other_rx, telemetry_tx, any_tx, kinds };
  Cost cost[kinds];      // rx: the main loop's pass that took a frame of that type (COBS, tag, replay, handling);
                         // tx: a frame made and sent (its tag, COBS, into the UART)
  uint32_t stack_used;   // the stack's high-water mark [bytes] (from its painting at reset)
  uint32_t stack_size;   // the room the stack has [bytes]
};

// (de)serialisation: type, fields little-endian, CRC-32 of all before it
inline size_t encode_sensors(const Sensors& s, uint8_t* p) {
  p[0] = kSensors;
  dcu::wire::put32(p + 1, s.tick);
  for (int i = 0; i < 4; ++i) dcu::wire::put16(p + 5 + 2 * i, s.adc[i]);
  p[13] = s.diag;
  dcu::wire::put32(p + 14, dcu::wire::crc32(p, 14));
  return 18;
}
inline bool decode_sensors(const uint8_t* p, size_t n, Sensors& s) {
  if (n != 18 || p[0] != kSensors || dcu::wire::crc32(p, 14) != dcu::wire::get32(p + 14)) return false;
  s.tick = dcu::wire::get32(p + 1);
  for (int i = 0; i < 4; ++i) s.adc[i] = dcu::wire::get16(p + 5 + 2 * i);
  s.diag = p[13];
  return true;
}
inline size_t encode_hello(const Hello& h, uint8_t* p) {
  p[0] = kHello;
  std::memcpy(p + 1, h.entropy, 32);
  dcu::wire::putf(p + 33, h.speed);
  dcu::wire::put32(p + 37, dcu::wire::crc32(p, 37));
  return 41;
}
inline bool decode_hello(const uint8_t* p, size_t n, Hello& h) {
  if (n != 41 || p[0] != kHello || dcu::wire::crc32(p, 37) != dcu::wire::get32(p + 37)) return false;
  std::memcpy(h.entropy, p + 1, 32);
  h.speed = dcu::wire::getf(p + 33);
  return true;
}
inline size_t encode_outputs(const Outputs& o, uint8_t* p) {
  p[0] = kOutputs;
  dcu::wire::put32(p + 1, o.tick);
  for (int i = 0; i < 4; ++i) dcu::wire::putf(p + 5 + 4 * i, o.duty[i]);
  p[21] = o.dir;
  p[22] = o.halt;
  dcu::wire::put32(p + 23, o.status);
  dcu::wire::putf(p + 27, o.turntable_target);
  dcu::wire::putf(p + 31, o.turntable_velocity);
  dcu::wire::putf(p + 35, o.turntable_acceleration);
  dcu::wire::put32(p + 39, o.cycles);
  dcu::wire::put32(p + 43, o.isr_cycles);
  dcu::wire::put32(p + 47, dcu::wire::crc32(p, 47));
  return 51;
}
inline bool decode_outputs(const uint8_t* p, size_t n, Outputs& o) {
  if (n != 51 || p[0] != kOutputs || dcu::wire::crc32(p, 47) != dcu::wire::get32(p + 47)) return false;
  o.tick = dcu::wire::get32(p + 1);
  for (int i = 0; i < 4; ++i) o.duty[i] = dcu::wire::getf(p + 5 + 4 * i);
  o.dir = p[21];
  o.halt = p[22];
  o.status = dcu::wire::get32(p + 23);
  o.turntable_target = dcu::wire::getf(p + 27);
  o.turntable_velocity = dcu::wire::getf(p + 31);
  o.turntable_acceleration = dcu::wire::getf(p + 35);
  o.cycles = dcu::wire::get32(p + 39);
  o.isr_cycles = dcu::wire::get32(p + 43);
  return true;
}
constexpr size_t kStatsFrame = 1 + Stats::kinds * 12 + 8 + 4;
inline size_t encode_stats(const Stats& s, uint8_t* p) {
  p[0] = kStats;
  size_t k = 1;
  for (const Cost& c : s.cost) dcu::wire::put32(p + k, c.n), dcu::wire::put32(p + k + 4, c.mean), dcu::wire::put32(p + k + 8, c.max), k += 12;
  dcu::wire::put32(p + k, s.stack_used), dcu::wire::put32(p + k + 4, s.stack_size), k += 8;
  dcu::wire::put32(p + k, dcu::wire::crc32(p, k));
  return k + 4;
}
inline bool decode_stats(const uint8_t* p, size_t n, Stats& s) {
  if (n != kStatsFrame || p[0] != kStats || dcu::wire::crc32(p, n - 4) != dcu::wire::get32(p + n - 4)) return false;
  size_t k = 1;
  for (Cost& c : s.cost) c.n = dcu::wire::get32(p + k), c.mean = dcu::wire::get32(p + k + 4), c.max = dcu::wire::get32(p + k + 8), k += 12;
  s.stack_used = dcu::wire::get32(p + k), s.stack_size = dcu::wire::get32(p + k + 4);
  return true;
}
inline bool is_byte_frame(const uint8_t* p, size_t n, uint8_t type) {
  return n == 6 && p[0] == type && dcu::wire::crc32(p, 2) == dcu::wire::get32(p + 2);
}
inline size_t encode_byte_frame(uint8_t type, uint8_t value, uint8_t* p) {
  p[0] = type;
  p[1] = value;
  dcu::wire::put32(p + 2, dcu::wire::crc32(p, 2));
  return 6;
}

}  // namespace fw::plant
