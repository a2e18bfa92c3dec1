#include "sim/closed_loop.hpp"

#include "host/dcu_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "dcu/core.hpp"
#include "host/program.hpp"
#include "sim/rig.hpp"

namespace sim {

using tripod::Lengths;
using tripod::Robot;
using tripod::Vec3;
using tripod::Vec4;

namespace {

// the options' ranges, for a move of duration T
tripod::Outcome<void> check_run_options(const SimOptions& opt, double T) {
  using tripod::Error;
  if (!(opt.control_rate > 0) || opt.plant_substeps < 1 || !(opt.record_dt > 0))
    return Error{Error::Code::invalid_argument, "rates and steps must be positive"};
  if (auto m = tripod::check_payload(opt.payload); !m) return m.error();
  if (!(T > 0 && T + opt.extra_time <= 3600) || !(opt.extra_time >= 0))
    return Error{Error::Code::invalid_argument, "the move and its extra time must last at most 3600 s"};
  if (opt.control_rate > 1e5 || opt.control_rate < 100 || opt.plant_substeps > 100 || opt.record_dt < 1e-4)
    return Error{Error::Code::invalid_argument, "100 Hz to 100 kHz control, at most 100 plant steps each, records >= 0.1 ms apart"};
  return {};
}

// the DCU, configured from the robot
template <class S>
tripod::Outcome<dcu::Config<S>> configure_core(dcu::Core<S>& core, const Robot& r, const SimOptions& opt) {
  using tripod::Error;
  auto made = host::dcu_config<S>(r);
  if (!made) return made.error();
  dcu::Config<S> cfg = *made;
  if (double(cfg.rate_hz) != opt.control_rate)
    return Error{Error::Code::invalid_argument, "simulate: the control rate must be the robot file's dcu.rate_hz"};
  cfg.contour = opt.contour;
  cfg.kp = S(opt.kp);
  if (!core.init(cfg)) return Error{Error::Code::internal, "simulate: the DCU refused its configuration"};
  return cfg;
}

// the program's knots, streamed into the DCU's ring as room frees
template <class S>
struct KnotStream {
  const host::Program& program;
  size_t sent = 0;
  dcu::Result fed = dcu::Result::ok;
  void feed(dcu::Core<S>& core) {
    while (sent < program.knots.size() && fed == dcu::Result::ok) {
      const int n = static_cast<int>(std::min<size_t>(dcu::kMaxChunk, program.knots.size() - sent));
      if (core.ring_free() < uint32_t(n)) return;
      S chunk[dcu::kMaxChunk * 4];
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < 4; ++i) chunk[k * 4 + i] = S(program.knots[sent + k][i]);
      fed = core.append_knots(1, uint32_t(sent), chunk, n, sent + n == program.knots.size());
      if (fed == dcu::Result::ok) sent += n;
    }
  }
};

// the DCU's refusal of the program before START: of its knots, or of the turntable's target (empty: none)
template <class S>
std::string refusal_before_start(dcu::Core<S>& core, const KnotStream<S>& knots, const SimOptions& opt) {
  if (knots.fed != dcu::Result::ok)
    return std::string(dcu::result_name(knots.fed)) + " (a knot outside the soft limits, 2 mm inside the ranges, or a "
           "segment faster than the rods can run)";
  if (opt.platform_target != 0) {
    dcu::Command<S> tt;
    tt.op = dcu::Op::turntable, tt.value = S(opt.platform_target);
    if (core.command(tt) != dcu::Result::ok) return "turntable target out of range";
  }
  return {};
}

// START, after the unit's first step; the program's first tick in start_tick where taken
template <class S>
dcu::Result send_start(dcu::Core<S>& core, uint64_t& start_tick) {
  dcu::Command<S> start;
  start.op = dcu::Op::start, start.program = 1;
  const dcu::Result sr = core.command(start);
  if (sr == dcu::Result::ok) start_tick = core.tick() + 1;
  return sr;
}

// the rig's options: the faults in the rig's time (the move's time 0 is the rig's t0)
RigOptions rig_options_for(const SimOptions& opt, double t0) {
  RigOptions ro;
  ro.seed = opt.seed, ro.control_rate = opt.control_rate, ro.plant_substeps = opt.plant_substeps, ro.payload = opt.payload;
  for (int i = 0; i < 4; ++i) ro.extra_load[i] = opt.extra_load[i];
  ro.faults = opt.faults;
  for (auto& f : ro.faults) f.t += t0;
  return ro;
}

// after each due fault: when the DCU reached its safe state, when the rods came to rest, and for a
// link's fault how long the rod was driven while it could not move
template <class S>
void watch_faults(std::vector<FaultReport>& reports, double t, double hc, const dcu::Outputs<S>& out, const Rig& rig,
                  const double (&last_duty)[4], const dcu::Config<S>& cfg) {
  for (auto& rep : reports) {
    if (t < rep.fault.t) continue;
    const bool link_fault = rep.fault.kind == Fault::Kind::stall || rep.fault.kind == Fault::Kind::overload;
    if (rep.t_safe < 0 && (out.status & dcu::kFaultLatched)) rep.t_safe = t, rep.status = out.status;
    if (link_fault && rep.t_safe < 0) {
      // (the duty the rod was driven at over the last period, and whether it could move)
      const int i = rep.fault.link - 1;
      const bool stuck_and_driven = rig.stalled(rep.fault.link) && last_duty[i] >= double(cfg.stall_duty);
      if (!stuck_and_driven) rep.t_driven = -1;
      else if (rep.t_driven < 0) rep.t_driven = t - hc;
    }
    if (rep.t_safe >= 0 && rep.t_stopped < 0 && rig.at_rest()) rep.t_stopped = t;
  }
}

// the sums the records' RMS errors are taken from
struct RunErrors {
  double sum_c2 = 0, sum_e2[4] = {};
  int n_c = 0;
};

// one record at the move's time tm: the rods' lengths l and the pose q as read at this step
template <class S>
void record_step(const tripod::Trajectory& prog, const host::PathMeter& path, const Rig& rig, const dcu::Outputs<S>& out,
                 const Lengths& l, const tripod::Pose& q, double tm, double hc, SimResult& res, RunErrors& err) {
  const double T = prog.duration();
  SimRecord rec;
  rec.t = tm, rec.progress = double(out.clock) / dcu::kClockUnit * hc, rec.status = out.status, rec.yaw = rig.yaw();
  const auto planned = prog.place(std::min(tm, T));
  rec.program = planned ? planned->l : prog.lengths(std::min(tm, T));
  rec.planned = planned ? planned->q.p_OM : tripod::Vec3::Constant(std::nan(""));  // (a planned move has its poses)
  rec.measured = l, rec.actual = q.p_OM, rec.phi = q.phi;
  rec.rates = rig.rates();
  for (int i = 0; i < 4; ++i) rec.force[i] = rig.forces()[i];
  rec.contour_error = path.distance(q.p_OM, rec.progress);
  res.contour_max = std::max(res.contour_max, rec.contour_error);
  err.sum_c2 += rec.contour_error * rec.contour_error;
  for (int i = 0; i < 4; ++i) {
    const double e = std::abs(l[i] - rec.program[i]);
    res.link_error_max[i] = std::max(res.link_error_max[i], e);
    err.sum_e2[i] += e * e;
  }
  ++err.n_c;
  res.records.push_back(rec);
}

// the run's summary: the RMS errors, the end, the faults' times in the move's time, the world frame
void finish_run(SimResult& res, const RunErrors& err, const Vec3& planned_end, uint32_t final_status,
                std::vector<FaultReport>& reports, double t0, double yaw) {
  res.contour_rms = std::sqrt(err.sum_c2 / std::max(1, err.n_c));
  for (int i = 0; i < 4; ++i) res.link_error_rms[i] = std::sqrt(err.sum_e2[i] / std::max(1, err.n_c));
  const SimRecord& last = res.records.back();
  res.final_error = (last.actual - planned_end).norm();
  res.final_status = final_status;
  res.faults = std::move(reports);
  for (auto& rep : res.faults) {  // report in the move's time
    rep.fault.t -= t0;
    if (rep.t_safe >= 0) rep.t_safe -= t0;
    if (rep.t_stopped >= 0) rep.t_stopped -= t0;
    if (rep.t_driven >= 0) rep.t_driven -= t0;
  }
  res.yaw = yaw;
  const double c = std::cos(res.yaw), s = std::sin(res.yaw);
  res.world_final = Vec3(c * last.actual.x() - s * last.actual.y(), s * last.actual.x() + c * last.actual.y(), last.actual.z());
}

template <class S>
tripod::Outcome<SimResult> run(const Robot& r, const tripod::Trajectory& prog, const SimOptions& opt) {
  using tripod::Error;
  const double T = prog.duration();
  if (auto checked = check_run_options(opt, T); !checked) return checked.error();
  const double hc = 1 / opt.control_rate;
  static dcu::Core<S> core;  // the knot ring: static, as on the unit
  auto configured = configure_core(core, r, opt);
  if (!configured) return configured.error();
  const dcu::Config<S>& cfg = *configured;
  // the program as the host makes it: 5 ms knots, streamed into the ring as room frees
  const uint16_t knot_ticks = static_cast<uint16_t>(std::clamp(std::lround(0.005 * opt.control_rate), 1L, 1000L));
  const host::Program program = host::make_program(prog, knot_ticks, opt.control_rate);
  SimResult res;
  KnotStream<S> knots{program};
  dcu::Command<S> begin;
  begin.op = dcu::Op::begin, begin.program = 1, begin.knot_ticks = knot_ticks;
  core.command(begin);
  knots.feed(core);
  const auto m0 = prog.at(0);
  // the unit reads its sensors once (step 0), START comes, the next step arms it (step 1), and the
  // program's clock runs from step 2: the move's time 0 is the rig's time t0
  const double t0 = 2 * hc;
  const RigOptions ro = rig_options_for(opt, t0);
  Rig rig(r, ro, opt.start ? *opt.start : m0.l);
  auto refuse = [&](const std::string& why) {
    res.refused = "the DCU refused the program: " + why;
    res.final_status = core.status();
    return res;
  };
  if (const std::string why = refusal_before_start(core, knots, opt); !why.empty()) return refuse(why);
  // the planned path, for the contour error
  const host::PathMeter path(prog);
  const Vec3 planned_end = path.end();

  std::vector<FaultReport> reports;
  for (const Fault& f : ro.faults) reports.push_back(FaultReport{f});
  uint32_t counter = 0;
  uint64_t start_tick = 0;
  dcu::Outputs<S> out{};
  double next_record = 0;
  RunErrors err;
  const int steps = static_cast<int>(std::ceil((T + opt.extra_time) * opt.control_rate)) + 2;
  res.records.reserve(static_cast<size_t>((T + opt.extra_time) / opt.record_dt) + 2);
  res.telemetry.reserve(static_cast<size_t>((T + opt.extra_time) * opt.control_rate / cfg.telemetry_ticks) + 2);
  double last_duty[4] = {0, 0, 0, 0};
  for (int k = 0; k <= steps; ++k) {
    const double t = k * hc;  // since the rig's start; the move's time is t - hc
    auto sensed = rig.read<S>(t);
    if (!sensed) return Error{Error::Code::not_assemblable, "simulate: " + sensed.error().message};
    dcu::Inputs<S> in = *sensed;
    // the host: one frame per step (unless lost), START before the first
    if (!rig.lost_commands(t)) ++counter;
    in.host_counter = counter;
    const tripod::Lengths l = rig.lengths();
    const tripod::Pose q = rig.pose();
    out = core.step(in);
    if (k == 1) rig.reseed();  // the move's noise from its start (as the virtual DCU does)
    if (k == 0) {
      const dcu::Result sr = send_start(core, start_tick);
      if (sr != dcu::Result::ok)
        return refuse(std::string(dcu::result_name(sr)) + " at START (the rods farther than 3 mm from the first knot)");
    }
    knots.feed(core);
    // nothing outside the limits, whatever happened
    res.commands_outside_limits += outside_limits(cfg, out);
    watch_faults(reports, t, hc, out, rig, last_duty, cfg);
    if (res.t_done < 0 && (out.status & dcu::kDone)) res.t_done = t - t0;
    if (out.sample_ready) res.telemetry.push_back(host::to_row(out.sample, start_tick, opt.control_rate));
    // record, in the move's time (the rods read at t were driven by the program up to t - t0)
    const double tm = t - t0;
    if (k >= 2 && tm >= next_record - 1e-12) {
      next_record += opt.record_dt;
      record_step(prog, path, rig, out, l, q, tm, hc, res, err);
    }
    rig.apply(out, t);
    for (int i = 0; i < 4; ++i) last_duty[i] = double(out.duty[i]);
  }
  finish_run(res, err, planned_end, out.status, reports, t0, rig.yaw());
  return res;
}

}  // namespace

tripod::Outcome<SimResult> simulate_closed_loop(const Robot& r, const tripod::Trajectory& program, const SimOptions& opt) {
  return opt.single_precision ? run<float>(r, program, opt) : run<double>(r, program, opt);
}

std::array<double, 17> measured_row(const SimRecord& r) {
  return {r.t,          r.measured[0], r.measured[1], r.measured[2], r.measured[3], r.rates[0], r.rates[1], r.rates[2], r.rates[3],
          r.actual.x(), r.actual.y(),  r.actual.z(),  r.phi,         r.force[0],    r.force[1], r.force[2], r.force[3]};
}

const tripod::Columns& compare_columns() {
  using Q = tripod::Quantity;
  static const tripod::Columns c = {
      {"t", Q::time},             {"program_l1", Q::length},  {"program_l2", Q::length},  {"program_l3", Q::length},
      {"program_l4", Q::length},  {"measured_l1", Q::length}, {"measured_l2", Q::length}, {"measured_l3", Q::length},
      {"measured_l4", Q::length}, {"contour_error", Q::length}, {"progress", Q::ratio},   {"yaw", Q::angle},
      {"status", Q::count}};
  return c;
}

std::array<double, 13> compare_row(const SimRecord& r) {
  return {r.t,           r.program[0],  r.program[1],  r.program[2],    r.program[3], r.measured[0], r.measured[1],
          r.measured[2], r.measured[3], r.contour_error, r.progress,  r.yaw,        double(r.status)};
}

}  // namespace sim
