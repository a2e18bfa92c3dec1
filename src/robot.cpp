#include "tripod/robot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "tripod/kinematics.hpp"
#include "tripod/limits.hpp"
#include "tripod/workspace.hpp"

namespace tripod {

const char* hinge_name(HingeId h) {
  switch (h) {
    case HingeId::A: return "A";
    case HingeId::B: return "B";
    case HingeId::C: return "C";
    case HingeId::D: return "D";
    case HingeId::A4: return "A4";
  }
  return "?";
}

int hinge_link(HingeId h) {
  switch (h) {
    case HingeId::A: return 1;
    case HingeId::B: return 2;
    case HingeId::C: return 3;
    case HingeId::D: return 4;
    case HingeId::A4: return 4;
  }
  return 0;
}

RobotSpec paper_spec() {
  RobotSpec s;
  s.name = "paper";
  s.OB = 0.3553;
  s.OA = 0.7911;
  s.OK = 0.5554;
  s.DK = 0.100;
  s.length = {Range{1.160, 1.770}, Range{1.140, 1.750}, Range{1.140, 1.750}, Range{0.843, 1.300}};
  s.force_max = 2300;
  s.speed_unloaded = 0.065;
  s.speed_full_load = 0.045;
  s.m = 50;
  s.m_A = 60;
  s.m_G = 15;
  const double deg = std::numbers::pi / 180;
  // links 1..3: a cone of 60 deg about the base's forward axis u
  for (HingeId h : {HingeId::A, HingeId::B, HingeId::C})
    s.hinge[static_cast<int>(h)] = HingeLimit{true, Vec3(0, 1, 0), 60 * deg, std::cos(60 * deg)};
  // link 4 at D: 35 deg about a line leaning 37.5 deg forward from vertical
  s.hinge[static_cast<int>(HingeId::D)] =
      HingeLimit{true, Vec3(0, std::sin(37.5 * deg), std::cos(37.5 * deg)), 35 * deg, std::cos(35 * deg)};
  // link 4 at A: 60 deg about the base's -v axis (from A back down towards O)
  s.hinge[static_cast<int>(HingeId::A4)] =
      HingeLimit{true, Vec3(0, 0, -1), 60 * deg, std::cos(60 * deg)};
  // the simulated machine's turntable starts at its EPOS's zero (config/paper.yaml says the same)
  s.dcu.home_required = false;
  return s;
}

namespace {

Error bad(const std::string& what) { return Error{Error::Code::invalid_robot, what}; }

bool finite(double v) { return std::isfinite(v); }

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// phi at which l4 takes the value `l` on the working root, clamped to the root's domain
double phi_of_l4(const Robot& r, double l) {
  const double s = (r.c_l4 - l * l) * r.inv_2OA_R;
  return r.psi + std::asin(std::clamp(s, -1.0, 1.0));
}

// whether link 4's hinges allow phi
bool link4_hinges_ok(const Robot& r, double phi) {
  const Pose q{Vec3::Zero(), phi};
  const auto cs = hinge_cosines(r, q);
  for (HingeId h : {HingeId::D, HingeId::A4}) {
    if (!r.hinge_active(h)) continue;
    if (cs[static_cast<int>(h)] < r.hinge(h).cos_half_angle) return false;
  }
  return true;
}

// every number against a physical range (robot.hpp, kPhysical): a value no machine of this kind has
// (a file in the wrong units, a typo of exponent) is refused where it enters. Each check below answers
// the first value it refuses, nothing when all pass

// the geometry's lengths and the links' ranges
Outcome<void> check_lengths(const RobotSpec& spec) {
  const PhysicalRanges& P = kPhysical;
  auto length_ok = [&](double v) { return finite(v) && v >= P.length_min && v <= P.length_max; };
  const std::string lengths = "a length in [" + num(P.length_min) + ", " + num(P.length_max) + "] m";
  const struct { const char* name; double v; } geo[] = {
      {"geometry.OB", spec.OB}, {"geometry.OA", spec.OA}, {"geometry.OK", spec.OK}};
  for (auto& g : geo)
    if (!length_ok(g.v)) return bad(std::string(g.name) + ": expected " + lengths + ", got " + num(g.v));
  if (!finite(spec.DK) || spec.DK < 0 || spec.DK > P.length_max)
    return bad("geometry.DK: expected a length in [0, " + num(P.length_max) + "] m, got " + num(spec.DK));
  for (int i = 0; i < 4; ++i) {
    const Range& rg = spec.length[i];
    const std::string key = "links.l" + std::to_string(i + 1);
    if (!length_ok(rg.min)) return bad(key + ".min: expected " + lengths + ", got " + num(rg.min));
    if (!length_ok(rg.max)) return bad(key + ".max: expected " + lengths + ", got " + num(rg.max));
    if (rg.min >= rg.max) return bad(key + ": expected min < max, got min " + num(rg.min) + " >= max " + num(rg.max));
  }
  return {};
}

Outcome<void> check_actuator(const RobotSpec& spec) {
  const PhysicalRanges& P = kPhysical;
  if (!finite(spec.force_max) || spec.force_max <= 0 || spec.force_max > P.force_max)
    return bad("actuator.force_max: expected a force in (0, " + num(P.force_max) + "] N, got " + num(spec.force_max));
  if (!finite(spec.speed_unloaded) || spec.speed_unloaded <= 0 || spec.speed_unloaded > P.speed_max)
    return bad("actuator.speed_unloaded: expected a speed in (0, " + num(P.speed_max) + "] m/s, got " + num(spec.speed_unloaded));
  if (!finite(spec.speed_full_load) || spec.speed_full_load <= 0 || spec.speed_full_load > P.speed_max)
    return bad("actuator.speed_full_load: expected a speed in (0, " + num(P.speed_max) + "] m/s, got " + num(spec.speed_full_load));
  if (spec.speed_full_load > spec.speed_unloaded) return bad("actuator.speed_full_load: expected at most speed_unloaded");
  return {};
}

// the masses, gravity and the singularity threshold
Outcome<void> check_masses_and_scalars(const RobotSpec& spec) {
  const PhysicalRanges& P = kPhysical;
  const std::string masses = num(P.mass_max) + "] kg, got ";
  if (!finite(spec.m) || spec.m <= 0 || spec.m > P.mass_max) return bad("masses.m: expected a mass in (0, " + masses + num(spec.m));
  if (!finite(spec.m_A) || spec.m_A <= 0 || spec.m_A > P.mass_max)
    return bad("masses.m_A: expected a mass in (0, " + masses + num(spec.m_A));
  if (!finite(spec.m_G) || spec.m_G < 0 || spec.m_G > P.mass_max)
    return bad("masses.m_G: expected a mass in [0, " + masses + num(spec.m_G));
  if (!finite(spec.gravity) || spec.gravity < 0 || spec.gravity > P.gravity_max)
    return bad("gravity: expected a value in [0, " + num(P.gravity_max) + "] m/s^2, got " + num(spec.gravity));
  if (!finite(spec.singularity_threshold) || spec.singularity_threshold <= 0 || spec.singularity_threshold >= 1)
    return bad("singularity_threshold: expected a value in (0, 1)");
  return {};
}

// the sensors: a map that gives every length of the stroke within the valid band, rising with the
// counts (the DCU's own checks are its record's: host::dcu_contents); a map not given is the nominal one
Outcome<void> complete_sensors(RobotSpec& s) {
  const DcuSettings& d = s.dcu;
  for (int i = 0; i < 4; ++i) {
    SensorMap& m = s.sensor[i];
    const std::string key = "sensors.l" + std::to_string(i + 1);
    if (!m.given) {
      m = nominal_sensor(s.length[i]);
      continue;
    }
    if (!finite(m.offset) || !finite(m.gain) || m.gain <= 0 || m.gain > 1e-2)
      return bad(key + ".gain: expected a positive gain in m per count (at most 0.01), got " + num(m.gain));
    const double c_lo = (s.length[i].min - m.offset) / m.gain, c_hi = (s.length[i].max - m.offset) / m.gain;
    if (c_lo < d.adc_valid_min || c_hi > d.adc_valid_max)
      return bad(key + ": the stroke [" + num(s.length[i].min) + ", " + num(s.length[i].max) + "] m reads counts [" +
                 num(c_lo) + ", " + num(c_hi) + "], outside the valid band [" + std::to_string(d.adc_valid_min) + ", " +
                 std::to_string(d.adc_valid_max) + "]");
  }
  return {};
}

// the hinges' cones: a unit axis and the cosine of the half angle
Outcome<void> complete_hinges(RobotSpec& s) {
  for (int i = 0; i < kHingeCount; ++i) {
    HingeLimit& h = s.hinge[i];
    const std::string key = std::string("hinge_limits.") + hinge_name(static_cast<HingeId>(i));
    if (!h.axis.allFinite() || h.axis.norm() < 1e-9) return bad(key + ".axis: expected a non-zero 3-vector");
    if (!finite(h.half_angle) || h.half_angle <= 0 || h.half_angle > std::numbers::pi)
      return bad(key + ".half_angle: expected an angle in (0, pi] rad, got " + num(h.half_angle));
    h.axis.normalize();
    h.cos_half_angle = std::cos(h.half_angle);
  }
  return {};
}

// the geometry's derived quantities and link 4's length range as a phi interval
Outcome<void> derive_geometry(Robot& r) {
  const RobotSpec& spec = r.spec;
  r.R_DK = std::hypot(spec.OK, spec.DK);
  r.psi = std::atan2(spec.DK, spec.OK);
  r.sin_psi = std::sin(r.psi);
  r.cos_psi = std::cos(r.psi);
  r.inv_4OB = 1 / (4 * spec.OB);
  r.inv_2OA = 1 / (2 * spec.OA);
  r.c_l4 = spec.OK * spec.OK + spec.DK * spec.DK + spec.OA * spec.OA;
  r.inv_2OA_R = 1 / (2 * spec.OA * r.R_DK);

  // l4 falls as phi rises on the working root
  const double l4_reach_min = std::abs(r.R_DK - spec.OA), l4_reach_max = r.R_DK + spec.OA;
  const Range& l4 = spec.length[3];
  if (l4.max < l4_reach_min || l4.min > l4_reach_max)
    return bad("links.l4: the range [" + num(l4.min) + ", " + num(l4.max) + "] m cannot join D to the base, whose reach is [" +
               num(l4_reach_min) + ", " + num(l4_reach_max) + "] m (impossible geometry)");
  r.phi_range_lengths = Range{phi_of_l4(r, l4.max), phi_of_l4(r, l4.min)};
  r.phi_range = r.phi_range_lengths;
  // numbers so small or large that their squares and quotients leave the doubles (a file in the wrong
  // units, say): every derived quantity must be finite, and every length's square a normal number
  for (const double v : {r.R_DK, r.psi, r.inv_4OB, r.inv_2OA, r.c_l4, r.inv_2OA_R, r.phi_range.min, r.phi_range.max})
    if (!std::isfinite(v)) return bad("geometry: its derived quantities are not finite (lengths far outside a machine's scale?)");
  for (const double v : {spec.OB, spec.OA, spec.OK, spec.length[0].min, spec.length[0].max, spec.length[1].min, spec.length[1].max,
                         spec.length[2].min, spec.length[2].max, spec.length[3].min, spec.length[3].max})
    if (!std::isnormal(v * v) || !std::isfinite(v * v * v * v)) return bad("geometry: the lengths underflow or overflow in their squares (" + num(v) + " m)");
  return {};
}

// link 4's hinges narrow the interval; they must leave one piece
Outcome<void> narrow_by_link4_hinges(Robot& r) {
  const int n = 4000;
  const double a = r.phi_range_lengths.min, b = r.phi_range_lengths.max;
  int first = -1, last = -1, pieces = 0;
  bool prev = false;
  for (int i = 0; i <= n; ++i) {
    const bool ok = link4_hinges_ok(r, a + (b - a) * i / n);
    if (ok && !prev) ++pieces;
    if (ok) { if (first < 0) first = i; last = i; }
    prev = ok;
  }
  if (pieces == 0) return bad("hinge_limits: link 4's hinges D and A4 allow no tilt within its length range (impossible geometry)");
  if (pieces > 1) return bad("hinge_limits: link 4's hinges D and A4 split the tilt range in pieces; expected one interval");
  // refine each end by bisection between the last failing and first passing sample
  auto refine = [&](double in, double out) {
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (in + out);
      (link4_hinges_ok(r, mid) ? in : out) = mid;
    }
    return in;
  };
  const double h = (b - a) / n;
  r.phi_range.min = first == 0 ? a : refine(a + first * h, a + (first - 1) * h);
  r.phi_range.max = last == n ? b : refine(a + last * h, a + (last + 1) * h);
  return {};
}

}  // namespace

SensorMap nominal_sensor(const Range& length) {
  SensorMap m;
  m.gain = (length.max - length.min) / 3995.0;
  m.offset = length.min - 50 * m.gain;
  return m;
}

Outcome<Robot> make_robot(const RobotSpec& spec) {
  if (auto c = check_lengths(spec); !c) return c.error();
  if (auto c = check_actuator(spec); !c) return c.error();
  if (auto c = check_masses_and_scalars(spec); !c) return c.error();
  const DcuSettings& d = spec.dcu;
  if (!(d.adc_valid_min >= 0 && d.adc_valid_min < d.adc_valid_max && d.adc_valid_max <= 4095))
    return bad("sensors.valid: expected counts 0 <= min < max <= 4095");
  Robot r;
  r.spec = spec;
  if (auto c = complete_sensors(r.spec); !c) return c.error();
  if (auto c = complete_hinges(r.spec); !c) return c.error();
  if (auto c = derive_geometry(r); !c) return c.error();
  if (r.spec.hinge_limits) {
    if (auto c = narrow_by_link4_hinges(r); !c) return c.error();
  }

  if (spec.length[1].max <= spec.OB || spec.length[2].max <= spec.OB)
    return bad("links.l2/l3: the longest link 2 or 3 is shorter than OB; links 2 and 3 cannot meet (impossible geometry)");
  if (!service_area_nonempty(r))
    return bad("the length ranges and hinge limits leave no point the gripper can reach (impossible geometry)");
  return r;
}

}  // namespace tripod
