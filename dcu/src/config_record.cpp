// The DCU's configuration record: see config_record.hpp.
#include "dcu/config_record.hpp"

#include "dcu/sha256.hpp"
#include "dcu/wire.hpp"

namespace dcu::record {

namespace {

constexpr uint8_t kMagic[8] = {'T', 'R', 'I', 'P', 'O', 'D', 'C', '1'};
constexpr uint32_t kFlagContour = 1u << 0, kFlagTurntable = 1u << 1, kFlagHomeRequired = 1u << 2;

// the fields in order, written or read by one walk so that the two cannot disagree
struct Writer {
  uint8_t* p;
  void f(float v) { wire::putf(p, v), p += 4; }
  void u16(uint16_t v) { wire::put16(p, v), p += 2; }
  void u32(uint32_t v) { wire::put32(p, v), p += 4; }
};
struct Reader {
  const uint8_t* p;
  void f(float& v) { v = wire::getf(p), p += 4; }
  void u16(uint16_t& v) { v = wire::get16(p), p += 2; }
  void u32(uint32_t& v) { v = wire::get32(p), p += 4; }
};

template <class IO, class C, class T, class F>
void walk(IO& io, C& core, T& tt, F& flags) {
  io.f(core.rate_hz);
  for (int i = 0; i < kLinks; ++i) io.f(core.l_min[i]);
  for (int i = 0; i < kLinks; ++i) io.f(core.l_max[i]);
  io.f(core.soft_margin);
  io.f(core.v_nominal);
  io.f(core.v_loaded);
  io.f(core.v_limit);
  io.f(core.kp);
  io.f(core.contour_e0);
  io.f(core.contour_e1);
  io.f(core.done_tolerance);
  io.f(core.start_tolerance);
  io.f(core.ramp_time);
  io.f(core.starve_time);
  io.u16(core.knot_ticks_min);
  io.u16(core.knot_ticks_max);
  io.u16(core.telemetry_ticks);
  io.u16(core.adc_valid_min);
  io.u16(core.adc_valid_max);
  io.u16(core.lease_ticks_max);
  for (int i = 0; i < kLinks; ++i) io.f(core.adc_l0[i]);
  for (int i = 0; i < kLinks; ++i) io.f(core.adc_scale[i]);
  io.f(core.jump_max);
  io.f(core.stall_duty);
  io.f(core.stall_fraction);
  io.f(core.stall_time);
  io.f(core.hold_time);
  io.f(core.settle_time);
  io.u32(core.watchdog_steps);
  io.f(core.lease_ramp_time);
  io.f(core.turntable_min);
  io.f(core.turntable_max);
  io.f(core.turntable_velocity);
  io.f(core.turntable_acceleration);
  io.f(tt.counts_per_rad);
  io.f(tt.velocity_rpm_per_rad_s);
  io.f(tt.accel_rpm_s_per_rad_s2);
  io.u32(tt.timeout_ticks);
  io.u32(tt.poll_ticks);
  io.u32(flags);
}

constexpr size_t kFieldsAt = 44;
// the fields' bytes: 42 floats, 8 half-words (6, then the two windows), 4 words, then (version 2) the
// homing's two speeds: up to the hash
constexpr size_t kFieldBytes = 4 * 42 + 2 * 8 + 4 * 4 + 4 * 2;

}  // namespace

const char* check_name(Check c) {
  switch (c) {
    case Check::ok: return "ok";
    case Check::short_record: return "short";
    case Check::magic: return "magic";
    case Check::version: return "version";
    case Check::size: return "size";
    case Check::hash: return "hash";
    case Check::values: return "values";
  }
  return "?";
}

void encode(const Contents& c, uint8_t out[kRecordSize]) {
  for (size_t i = 0; i < kRecordSize; ++i) out[i] = 0;
  for (size_t i = 0; i < 8; ++i) out[i] = kMagic[i];
  wire::put16(out + 8, kVersion);
  wire::put16(out + 10, uint16_t(kRecordSize));
  for (size_t i = 0; i < 32; ++i) out[kRobotAt + i] = c.robot[i];
  Writer w{out + kFieldsAt};
  Config<float> core = c.core;
  epos::Config tt = c.turntable;
  uint32_t flags = (core.contour ? kFlagContour : 0u) | (c.has_turntable ? kFlagTurntable : 0u) |
                   (core.home_required ? kFlagHomeRequired : 0u);
  walk(w, core, tt, flags);
  uint16_t windows[2] = {uint16_t(core.speed_window), uint16_t(core.slope_window)};
  w.u16(windows[0]);
  w.u16(windows[1]);
  w.f(core.home_switch_speed);
  w.f(core.home_zero_speed);
  sha256(out, kHashAt, out + kHashAt);
}

Check decode(const uint8_t* p, size_t n, Contents& c) {
  static_assert(kFieldsAt + kFieldBytes <= kHashAt, "the record's fields overrun its hash");
  if (n < kRecordSize) return Check::short_record;
  for (size_t i = 0; i < 8; ++i)
    if (p[i] != kMagic[i]) return Check::magic;
  const uint16_t version = wire::get16(p + 8);
  if (version != kVersion && version != 1) return Check::version;  // (1: a protocol 1.1 host's, read as 2)
  if (wire::get16(p + 10) != kRecordSize || n != kRecordSize) return Check::size;
  uint8_t h[kSha256Size];
  sha256(p, kHashAt, h);
  if (!equal_ct(h, p + kHashAt, kSha256Size)) return Check::hash;
  for (size_t i = 0; i < 32; ++i) c.robot[i] = p[kRobotAt + i];
  Reader r{p + kFieldsAt};
  uint32_t flags = 0;
  walk(r, c.core, c.turntable, flags);
  uint16_t windows[2];
  r.u16(windows[0]);
  r.u16(windows[1]);
  if (version == 1)
    for (const uint8_t* z = r.p; z < r.p + 8; ++z)
      if (*z) return Check::values;  // (version 1: reserved, 0; the homing's speeds then 0)
  r.f(c.core.home_switch_speed);
  r.f(c.core.home_zero_speed);
  if (r.p != p + kFieldsAt + kFieldBytes) return Check::size;
  if (version == 1 && (flags & kFlagHomeRequired)) return Check::values;  // (a flag version 1 does not have)
  c.core.speed_window = windows[0];
  c.core.slope_window = windows[1];
  c.core.contour = flags & kFlagContour;
  c.has_turntable = flags & kFlagTurntable;
  c.core.home_required = flags & kFlagHomeRequired;
  c.turntable.require_homing = c.core.home_required;
  if (flags & ~(kFlagContour | kFlagTurntable | kFlagHomeRequired)) return Check::values;
  // a homing required of a turntable that is not commanded through its controller could never be done
  if (c.core.home_required && !c.has_turntable) return Check::values;
  if (!Core<float>::valid(c.core)) return Check::values;
  if (c.has_turntable && !epos::Client::valid(c.turntable)) return Check::values;
  return Check::ok;
}

}  // namespace dcu::record
