#include "host/dcu_config.hpp"

#include <cmath>
#include <string>

#include "host/link.hpp"

namespace host {

using tripod::Error;

namespace {
Error bad(const std::string& what) { return Error{Error::Code::invalid_robot, what}; }
// a time as a whole number of ticks of the DCU's step, within [lo, hi]
bool ticks_of(double seconds, double rate, long lo, long hi, long& out) {
  const double t = std::round(seconds * rate);
  if (!std::isfinite(t) || t < double(lo) || t > double(hi)) return false;
  out = long(t);
  return true;
}
}  // namespace

template <class S>
tripod::Outcome<dcu::Config<S>> dcu_config(const tripod::Robot& r) {
  const tripod::RobotSpec& sp = r.spec;
  const tripod::DcuSettings& d = sp.dcu;
  dcu::Config<S> c;
  if (!(d.rate_hz >= 10 && d.rate_hz <= 65535)) return bad("dcu.rate_hz: expected a rate in [10, 65535] Hz");
  c.rate_hz = S(d.rate_hz);
  c.v_nominal = S(sp.speed_unloaded);
  c.v_limit = S(sp.speed_unloaded);
  c.v_loaded = S(sp.speed_full_load);
  for (int i = 0; i < 4; ++i) {
    c.l_min[i] = S(sp.length[i].min), c.l_max[i] = S(sp.length[i].max);
    c.adc_l0[i] = S(sp.sensor[i].offset), c.adc_scale[i] = S(sp.sensor[i].gain);
  }
  c.adc_valid_min = uint16_t(d.adc_valid_min), c.adc_valid_max = uint16_t(d.adc_valid_max);
  c.soft_margin = S(d.soft_margin);
  c.kp = S(d.kp);
  c.contour = d.contour;
  c.contour_e0 = S(d.contour_start), c.contour_e1 = S(d.contour_stop);
  c.done_tolerance = S(d.done_tolerance), c.start_tolerance = S(d.start_tolerance);
  c.ramp_time = S(d.ramp_time), c.starve_time = S(d.starve_time);
  c.jump_max = S(d.jump_max);
  c.stall_duty = S(d.stall_duty), c.stall_fraction = S(d.stall_fraction), c.stall_time = S(d.stall_time);
  c.hold_time = S(d.hold_time), c.settle_time = S(d.settle_time);
  c.lease_ramp_time = S(d.lease_ramp_time);
  c.turntable_min = S(d.turntable.min), c.turntable_max = S(d.turntable.max);
  c.turntable_velocity = S(d.turntable_velocity), c.turntable_acceleration = S(d.turntable_acceleration);
  c.home_required = d.home_required && d.epos;
  c.home_switch_speed = S(d.home_switch_speed), c.home_zero_speed = S(d.home_zero_speed);
  if (!(d.home_switch_speed > 0 && d.home_switch_speed <= d.turntable_velocity))
    return bad("dcu.homing.switch_speed: expected a speed in (0, dcu.turntable.velocity] rad/s");
  if (!(d.home_zero_speed > 0 && d.home_zero_speed <= d.turntable_velocity))
    return bad("dcu.homing.zero_speed: expected a speed in (0, dcu.turntable.velocity] rad/s");
  if (!(d.home_offset >= d.turntable.min && d.home_offset <= d.turntable.max))
    return bad("dcu.homing.offset: expected an angle within dcu.turntable's range");
  if (!(d.home_timeout > 0 && d.home_timeout * d.rate_hz <= 4e9 && d.home_timeout * d.rate_hz >= 1))
    return bad("dcu.homing.timeout: expected a time of at least one tick, under 4e9 ticks");
  long t = 0;
  if (!ticks_of(d.telemetry_period, d.rate_hz, 1, 65535, t)) return bad("dcu.telemetry_period: expected 1 to 65 535 of the DCU's ticks");
  c.telemetry_ticks = uint16_t(t);
  if (!ticks_of(d.watchdog, d.rate_hz, 1, 60000, t)) return bad("dcu.watchdog: expected 1 to 60 000 of the DCU's ticks");
  c.watchdog_steps = uint32_t(t);
  if (!ticks_of(d.lease_max, d.rate_hz, 1, 60000, t)) return bad("dcu.lease_max: expected 1 to 60 000 of the DCU's ticks");
  c.lease_ticks_max = uint16_t(t);
  if (!ticks_of(d.knot_period_max, d.rate_hz, 1, 60000, t)) return bad("dcu.knot_period_max: expected 1 to 60 000 of the DCU's ticks");
  c.knot_ticks_max = uint16_t(t);
  if (!dcu::Core<S>::valid(c))
    return bad("dcu: a setting the DCU refuses (a value not finite, not positive, or past its range: docs/model.md's table)");
  return c;
}
template tripod::Outcome<dcu::Config<float>> dcu_config<float>(const tripod::Robot&);
template tripod::Outcome<dcu::Config<double>> dcu_config<double>(const tripod::Robot&);

dcu::epos::Config epos_config(const tripod::Robot& r) {
  const tripod::DcuSettings& d = r.spec.dcu;
  dcu::epos::Config c;
  c.counts_per_rad = float(d.encoder_counts_per_rev * d.gear / (2 * M_PI));
  c.velocity_rpm_per_rad_s = float(d.gear * 60 / (2 * M_PI));  // motor rpm per turntable rad/s
  c.accel_rpm_s_per_rad_s2 = c.velocity_rpm_per_rad_s;
  c.timeout_ticks = uint32_t(std::lround(std::max(1.0, d.epos_timeout * d.rate_hz)));
  c.poll_ticks = uint32_t(std::lround(std::max(1.0, d.epos_poll * d.rate_hz)));
  return c;
}

tripod::Outcome<dcu::record::Contents> dcu_contents(const tripod::Robot& r) {
  auto c = dcu_config<float>(r);
  if (!c) return c.error();
  dcu::record::Contents k;
  k.core = *c;
  k.turntable = epos_config(r);
  k.has_turntable = r.spec.dcu.epos;
  const auto h = robot_hash(r.spec);
  for (int i = 0; i < 32; ++i) k.robot[i] = h[i];
  // what the DCU will check, checked here first
  uint8_t b[dcu::record::kRecordSize];
  dcu::record::encode(k, b);
  dcu::record::Contents back;
  const dcu::record::Check ck = dcu::record::decode(b, sizeof b, back);
  if (ck != dcu::record::Check::ok)
    return bad(std::string("dcu.epos: a setting the DCU refuses (") + dcu::record::check_name(ck) + ")");
  return k;
}

tripod::Outcome<DcuRecord> dcu_record(const tripod::Robot& r) {
  auto k = dcu_contents(r);
  if (!k) return k.error();
  DcuRecord rec;
  dcu::record::encode(*k, rec.bytes);
  return rec;
}

}  // namespace host
