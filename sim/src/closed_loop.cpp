#include "sim/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "dcu/core.hpp"
#include "sim/plant.hpp"
#include "tripod/dynamics.hpp"

namespace sim {

using tripod::Lengths;
using tripod::Robot;
using tripod::Vec3;
using tripod::Vec4;

const char* fault_name(Fault::Kind k) {
  switch (k) {
    case Fault::Kind::sensor_open: return "sensor-open";
    case Fault::Kind::sensor_short: return "sensor-short";
    case Fault::Kind::stall: return "stall";
    case Fault::Kind::overload: return "overload";
    case Fault::Kind::lost_commands: return "lost-commands";
  }
  return "?";
}

bool parse_fault(const std::string& s, Fault& f) {
  const auto at = s.find('@');
  if (at == std::string::npos) return false;
  std::string head = s.substr(0, at), tail = s.substr(at + 1);
  char* end = nullptr;
  f.t = std::strtod(tail.c_str(), &end);
  if (tail.empty() || *end != 0 || !std::isfinite(f.t) || f.t < 0) return false;
  std::string kind = head;
  const auto colon = head.find(':');
  if (colon != std::string::npos) {
    kind = head.substr(0, colon);
    const std::string link = head.substr(colon + 1);
    if (link.size() != 1 || link[0] < '1' || link[0] > '4') return false;
    f.link = link[0] - '0';
  }
  for (auto k : {Fault::Kind::sensor_open, Fault::Kind::sensor_short, Fault::Kind::stall, Fault::Kind::overload,
                 Fault::Kind::lost_commands})
    if (kind == fault_name(k)) {
      f.kind = k;
      return (k == Fault::Kind::lost_commands) == (colon == std::string::npos);
    }
  return false;
}

namespace {

// distance from p to the polyline path, searched over segments [lo, hi)
double distance_to_path(const std::vector<Vec3>& path, const Vec3& p, size_t lo = 0, size_t hi = SIZE_MAX) {
  double best = 1e300;
  hi = std::min(hi, path.size() - 1);
  for (size_t k = lo; k < hi; ++k) {
    const Vec3 a = path[k], d = path[k + 1] - a;
    const double L2 = d.squaredNorm();
    const double s = L2 > 0 ? std::clamp((p - a).dot(d) / L2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * d - p).squaredNorm());
  }
  return std::sqrt(best);
}

template <class S>
tripod::Outcome<SimResult> run(const Robot& r, const tripod::Trajectory& prog, const SimOptions& opt) {
  using tripod::Error;
  if (!(opt.control_rate > 0) || opt.plant_substeps < 1 || !(opt.payload >= 0) || !(opt.record_dt > 0))
    return Error{Error::Code::invalid_argument, "rates, steps and payload must be positive"};
  const double T = prog.duration();
  if (!(T > 0 && T + opt.extra_time <= 3600) || !(opt.extra_time >= 0))
    return Error{Error::Code::invalid_argument, "the move and its extra time must last at most 3600 s"};
  if (opt.control_rate > 1e5 || opt.plant_substeps > 100 || opt.record_dt < 1e-4)
    return Error{Error::Code::invalid_argument, "at most 100 kHz control, 100 plant steps each, records >= 0.1 ms apart"};
  const double hc = 1 / opt.control_rate, hp = hc / opt.plant_substeps;
  // the DCU, configured from the robot
  static dcu::Core<S> core;  // 32 KB of program: static, as on the unit
  dcu::Config<S> cfg;
  cfg.rate_hz = S(opt.control_rate);
  cfg.contour = opt.contour;
  cfg.kp = S(opt.kp);
  cfg.v_nominal = S(r.spec.speed_unloaded);
  cfg.v_limit = S(r.spec.speed_unloaded);
  std::array<Sensor, 4> sensors{};
  std::array<Actuator, 4> act{};
  std::array<HBridge, 4> bridge{};
  for (int i = 0; i < 4; ++i) {
    const auto& rg = r.spec.length[i];
    cfg.l_min[i] = S(rg.min), cfg.l_max[i] = S(rg.max);
    // the potentiometer spans the stroke over counts 50..4045
    sensors[i].scale = (rg.max - rg.min) / 3995.0;
    sensors[i].l0 = rg.min - 50 * sensors[i].scale;
    cfg.adc_l0[i] = S(sensors[i].l0), cfg.adc_scale[i] = S(sensors[i].scale);
    act[i].p.speed_unloaded = r.spec.speed_unloaded;
    act[i].p.speed_full_load = r.spec.speed_full_load;
    act[i].p.force_rated = r.spec.force_max;
    act[i].p.l_min = rg.min, act[i].p.l_max = rg.max;
  }
  if (!core.init(cfg)) return Error{Error::Code::internal, "simulate: the DCU refused its configuration"};
  // the program: lengths at up to 2048 knots
  const int knots = std::clamp(static_cast<int>(std::ceil(T / 0.005)) + 1, 2, dcu::kProgramCapacity);
  std::vector<S> table(knots * 4);
  for (int k = 0; k < knots; ++k) {
    Lengths lk{};
    tripod::Pose qk;
    prog.place(T * k / (knots - 1), lk, qk);
    for (int i = 0; i < 4; ++i) table[k * 4 + i] = S(lk[i]);
  }
  SimResult res;
  if (!core.load_program(table.data(), knots, S(T / (knots - 1)))) {
    res.refused = "the DCU refused the program: a knot outside the soft limits (2 mm inside the ranges) or a segment "
                  "faster than the rods can run";
    res.final_status = core.status();
    return res;
  }
  // the planned path, for the contour error
  std::vector<Vec3> path;
  for (int k = 0; k <= 2000; ++k) {
    Lengths lp{};
    tripod::Pose qp;
    prog.place(T * k / 2000, lp, qp);
    path.push_back(qp.p_OM);
  }
  const Vec3 planned_end = path.back();
  const auto m0 = prog.at(0);
  for (int i = 0; i < 4; ++i) act[i].l = m0.l[i];

  std::mt19937_64 rng(opt.seed);
  Platform platform;
  std::vector<FaultReport> reports;
  for (const Fault& f : opt.faults) reports.push_back(FaultReport{f});
  std::array<bool, 4> jammed{};
  uint32_t counter = 0;
  Vec4 qd_prev = Vec4::Zero(), qdd = Vec4::Zero();
  dcu::Outputs<S> out{};
  double next_record = 0, sum_c2 = 0, sum_e2[4] = {};
  int n_c = 0;
  const int steps = static_cast<int>(std::ceil((T + opt.extra_time) * opt.control_rate));
  res.records.reserve(static_cast<size_t>((T + opt.extra_time) / opt.record_dt) + 2);
  for (int k = 0; k <= steps; ++k) {
    const double t = k * hc;
    // faults due now
    bool lost = false;
    for (auto& rep : reports) {
      if (t < rep.fault.t) continue;
      const int i = rep.fault.link - 1;
      switch (rep.fault.kind) {
        case Fault::Kind::sensor_open: sensors[i].wire = Sensor::Wire::open; break;
        case Fault::Kind::sensor_short: sensors[i].wire = Sensor::Wire::short_to_supply; break;
        case Fault::Kind::stall: jammed[i] = true; break;
        case Fault::Kind::overload: break;  // applied with the loads
        case Fault::Kind::lost_commands: lost = true; break;
      }
    }
    // the mechanism: pose from the rods, loads from eq. 3 with the payload
    Lengths l{};
    Vec4 ld;
    for (int i = 0; i < 4; ++i) l[i] = act[i].l, ld[i] = act[i].v;
    auto q = tripod::forward_kinematics(r, l);
    if (!q) return Error{Error::Code::internal, "simulate: the rods reached lengths that cannot be assembled"};
    // rates from the rods' rates (the inverse Jacobian), then the loads by eq. 3
    Vec4 F = Vec4::Zero();
    if (auto Ji = tripod::inverse_jacobian(r, *q)) {
      const Vec4 qd = *Ji * ld;
      qdd += 0.1 * ((qd - qd_prev) / hc - qdd);  // a light filter on the differenced rates
      qd_prev = qd;
      if (auto f = tripod::inverse_dynamics(r, *q, qdd, opt.payload)) F = *f;
    }
    // the host: one command frame per step (unless lost), start at t = 0
    if (!lost) ++counter;
    dcu::Inputs<S> in{};
    for (int i = 0; i < 4; ++i) in.adc[i] = sensors[i].read(act[i].l, rng), in.diag_fault[i] = bridge[i].fault;
    in.host_counter = counter;
    in.start = k == 0;
    in.platform_target = S(opt.platform_target);
    out = core.step(in);
    // nothing outside the limits, whatever happened
    for (int i = 0; i < 4; ++i) {
      const double d = double(out.duty[i]);
      const bool bad_duty = !(d >= 0 && d <= 1) || (out.in_a[i] && out.in_b[i]);
      const double lm = double(out.length[i]);
      const bool into_limit = (out.in_a[i] && d > 0 && lm >= r.spec.length[i].max - double(cfg.soft_margin)) ||
                              (out.in_b[i] && d > 0 && lm <= r.spec.length[i].min + double(cfg.soft_margin));
      const bool unsafe = (out.status & dcu::kFaultLatched) && d > 0;
      res.commands_outside_limits += bad_duty || into_limit || unsafe;
    }
    if (!(double(out.platform_target) >= double(cfg.platform_min) && double(out.platform_target) <= double(cfg.platform_max)))
      ++res.commands_outside_limits;
    for (auto& rep : reports) {
      if (t < rep.fault.t) continue;
      if (rep.t_safe < 0 && (out.status & dcu::kFaultLatched)) rep.t_safe = t, rep.status = out.status;
      bool rest = true;
      for (const auto& a : act) rest = rest && std::abs(a.v) < 1e-4;
      if (rep.t_safe >= 0 && rep.t_stopped < 0 && rest) rep.t_stopped = t;
    }
    if (res.t_done < 0 && (out.status & dcu::kDone)) res.t_done = t;
    // record
    if (t >= next_record - 1e-12) {
      next_record += opt.record_dt;
      SimRecord rec;
      rec.t = t, rec.progress = double(out.progress), rec.status = out.status, rec.yaw = platform.angle;
      tripod::Pose pq;
      prog.place(std::min(t, T), rec.program, pq);
      rec.measured = l, rec.planned = pq.p_OM, rec.actual = q->p_OM, rec.phi = q->phi;
      for (int i = 0; i < 4; ++i) rec.rates[i] = act[i].v, rec.force[i] = F[i];
      // near the program's clock first (the gripper is near its plan there); the whole path when the
      // window's answer is not clearly interior
      const size_t at = static_cast<size_t>(std::clamp(double(out.progress) / T, 0.0, 1.0) * 2000);
      const size_t lo = at > 30 ? at - 30 : 0, hi = at + 30;
      rec.contour_error = distance_to_path(path, q->p_OM, lo, hi);
      if (rec.contour_error > 0.01) rec.contour_error = std::min(rec.contour_error, distance_to_path(path, q->p_OM));
      res.contour_max = std::max(res.contour_max, rec.contour_error);
      sum_c2 += rec.contour_error * rec.contour_error;
      for (int i = 0; i < 4; ++i) {
        const double e = std::abs(l[i] - rec.program[i]);
        res.link_error_max[i] = std::max(res.link_error_max[i], e);
        sum_e2[i] += e * e;
      }
      ++n_c;
      res.records.push_back(rec);
    }
    // the plant until the next control step
    for (int s = 0; s < opt.plant_substeps; ++s) {
      for (int i = 0; i < 4; ++i) {
        const double u = bridge[i].output(double(out.duty[i]), out.in_a[i], out.in_b[i]);
        double Fi = F[i];
        const double dir = u > 0 ? 1 : u < 0 ? -1 : 0;
        Fi += dir * opt.extra_load[i];
        for (const auto& rep : reports)
          if (rep.fault.kind == Fault::Kind::overload && rep.fault.link == i + 1 && t >= rep.fault.t) Fi += dir * rep.fault.force;
        if (jammed[i]) {
          act[i].v = 0;
          act[i].stalled = true;
          act[i].current = std::abs(u) * act[i].p.current_locked;
        } else {
          act[i].step(u, Fi, hp);
        }
        bridge[i].update(out.in_a[i], out.in_b[i], act[i].current, hp);
      }
      platform.step(double(out.platform_target), double(out.platform_velocity), double(out.platform_acceleration),
                    out.platform_halt, hp);
    }
  }
  res.contour_rms = std::sqrt(sum_c2 / std::max(1, n_c));
  for (int i = 0; i < 4; ++i) res.link_error_rms[i] = std::sqrt(sum_e2[i] / std::max(1, n_c));
  const SimRecord& last = res.records.back();
  res.final_error = (last.actual - planned_end).norm();
  res.final_status = out.status;
  res.faults = reports;
  res.yaw = platform.angle;
  const double c = std::cos(platform.angle), s = std::sin(platform.angle);
  res.world_final = Vec3(c * last.actual.x() - s * last.actual.y(), s * last.actual.x() + c * last.actual.y(), last.actual.z());
  return res;
}

}  // namespace

tripod::Outcome<Robot> executable_robot(const Robot& r) {
  const double margin = double(dcu::Config<double>{}.soft_margin) + 0.0005;
  tripod::RobotSpec s = r.spec;
  for (auto& rg : s.length) rg.min += margin, rg.max -= margin;
  return tripod::make_robot(s);
}

tripod::Outcome<SimResult> simulate_closed_loop(const Robot& r, const tripod::Trajectory& program, const SimOptions& opt) {
  return opt.single_precision ? run<float>(r, program, opt) : run<double>(r, program, opt);
}

}  // namespace sim
