// tripod pil: the DCU firmware in QEMU with the plant simulator in the loop (sim/pil.hpp), a move run on
// it by the host's session over its serial link, and the same move on the virtual DCU (the same DCU code
// compiled for the PC) for comparison.
#include <poll.h>
#include <sodium.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "control.hpp"
#include "host/link.hpp"
#include "host/move.hpp"
#include "host/program.hpp"
#include "host/session.hpp"
#include "sim/pil.hpp"
#include "sim/virtual_dcu.hpp"
#include "tripod/io/files.hpp"

namespace tripod::cli {

using nlohmann::json;
namespace w = dcu::wire;

namespace {

// a host session over a byte stream, in the DCU's time (the ticks): connect, read the state, run a move
struct Driver {
  host::Session s;
  w::StreamDecoder rx;
  Driver(const uint8_t* key, const host::SessionOptions& o) : s(key, o) {}
  // the frames both ways, once a tick
  template <class Read, class Write>
  void pump(double now, Read&& read, Write&& write) {
    uint8_t b[1024];
    long n;
    while ((n = read(b, sizeof b)) > 0)
      for (long i = 0; i < n; ++i)
        if (rx.push(b[i])) s.on_frame(rx.frame(), rx.size(), now);
    s.poll(now);
    uint8_t f[w::kMaxFrame], e[w::kMaxEncoded + 2];
    size_t m;
    while ((m = s.next_frame(f))) {
      e[0] = 0;
      const size_t k = w::cobs_encode(f, m, e + 1);
      e[k + 1] = 0;
      write(e, k + 2);
    }
  }
};

}  // namespace

namespace {

// the PIL image: --firmware, else the build tree's (configured with TRIPOD_BUILD_FIRMWARE); a regular
// file of at most 64 MiB (the reader takes it whole), a missing one named with how to make it
std::string firmware_image(const PilArgs& a) {
  const std::string f =
      a.firmware.empty() ? (std::filesystem::path(TRIPOD_BINARY_DIR) / "firmware" / "tripod-dcu-pil.elf").string() : a.firmware;
  std::error_code ec;
  if (!std::filesystem::exists(f, ec))
    throw RunError("pil: no firmware image at " + f +
                   (a.firmware.empty() ? " (configure the build with -DTRIPOD_BUILD_FIRMWARE=ON, or give --firmware FILE)" : ""));
  if (!std::filesystem::is_regular_file(f, ec) || std::filesystem::file_size(f, ec) > (64u << 20) || ec)
    throw RunError("pil: --firmware " + f + ": not a firmware image (a regular ELF file of at most 64 MiB)");
  return f;
}

// what both modes take alike: the seed, the payload, the rods' start, the image and the emulator
sim::PilOptions pil_options(const PilArgs& a, double payload) {
  sim::PilOptions po;
  po.rig.seed = parse_seed(a.seed);
  po.rig.payload = payload;
  if (!a.start.empty()) po.start = to_lengths(parse_list("--start", a.start, 4, kMaxMetres));
  po.firmware = firmware_image(a);
  if (!a.qemu.empty()) po.qemu = a.qemu;
  return po;
}

// the configuration sector of --flash: FILE's record (whatever it holds), erased when FILE does not
// exist; without --flash, the robot file's record, as a host's CONFIG would have left it
void read_flash(const std::string& flash, sim::PilOptions& po) {
  if (flash.empty()) return;
  if (std::filesystem::exists(flash)) {
    auto t = io::read_input(flash, 4096);
    if (!t) throw RunError("--flash: " + t.error().message);
    po.record.assign(t->begin(), t->end());
    if (po.record.empty()) po.unconfigured = true;
  } else {
    po.unconfigured = true;
  }
}

// a configuration the firmware stored: into the board's flash file, whole or not at all
void write_flash(const std::string& flash, sim::Pil& pil) {
  if (flash.empty() || pil.stores() == 0) return;
  const std::string tmp = flash + ".new";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(pil.stored_record().data()), std::streamsize(pil.stored_record().size()));
    if (!f.flush()) throw RunError("--flash: cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), flash.c_str()) != 0) throw RunError("--flash: cannot replace " + flash);
}

// what serving the link saw: every status bit, the bytes each way, why it stopped (empty: asked to)
struct PilServed {
  uint32_t seen = 0;
  uint64_t host_in = 0, host_out = 0;
  std::string why;
  double wall = 0;
};

// the firmware's ticks paced at `speed` of the wall clock, the pseudo-terminal's bytes both ways, until a
// signal, --exit-after or a failed step
PilServed serve_link(sim::Pil& pil, host::Pty& pty, double speed, double exit_after) {
  PilServed s;
  const double t0 = steady_seconds(), tick_s = 1 / (speed * pil.rate());
  uint8_t b[4096];
  while (!interrupted()) {
    const double now = steady_seconds();
    if (exit_after > 0 && now - t0 >= exit_after) break;
    long n;
    while ((n = pty.read(b, sizeof b)) > 0) pil.host_write(b, size_t(n)), s.host_in += uint64_t(n);
    // the ticks due (QEMU's pace may be short of them: the host is told the speed, and the report says
    // what was reached)
    const uint64_t due = uint64_t((now - t0) / tick_s);
    tripod::Outcome<void> ok;
    for (int k = 0; k < 50 && pil.ticks() < due && ok; ++k) {
      ok = pil.step();
      s.seen |= pil.outputs().status;
      while ((n = pil.host_read(b, sizeof b)) > 0) pty.write(b, size_t(n)), s.host_out += uint64_t(n);
    }
    if (!ok) {
      s.why = ok.error().message;
      break;
    }
    const double wait = std::max(0.0, t0 + double(pil.ticks() + 1) * tick_s - steady_seconds());
    timespec ts{time_t(wait), long((wait - std::floor(wait)) * 1e9)};
    pollfd pf{pty.fd(), POLLIN, 0};
    ppoll(&pf, 1, &ts, nullptr);
  }
  s.wall = steady_seconds() - t0;
  return s;
}

json served_json(sim::Pil& pil, host::Pty& pty, const PilServed& s, const sim::ImageSize& size, double speed, const std::string& url) {
  const auto loop = pil.stats();
  json j{{"ticks", pil.ticks()},
         {"config_stored", pil.stores()},
         {"speed", speed},
         {"speed_reached", s.wall > 0 ? double(pil.ticks()) / pil.rate() / s.wall : 0.0},
         {"instructions_per_step", {{"mean", pil.instructions_mean()}, {"max", pil.instructions_max()}, {"steps_measured", pil.instructions_count()}}},
         {"flash_bytes", size.flash},
         {"ram_bytes", size.ram},
         {"stack_bytes", loop ? json{{"used", loop->stack_used}, {"size", loop->stack_size}} : json(nullptr)},
         {"commands_outside_limits", pil.commands_outside_limits()},
         {"safe_state", bool(pil.outputs().status & dcu::kFaultLatched)},
         {"status_seen", s.seen},
         {"turntable_rad", pil.rig().yaw()},
         {"plant_frames_resent", pil.resent()},
         {"qemu_kicks", pil.kicks()},
         {"host_bytes", {{"in", s.host_in}, {"out", s.host_out}, {"dropped", pty.dropped()}}},
         {"url", url}};
  if (!s.why.empty()) j["why"] = s.why;
  return j;
}

// tripod pil --pty: the firmware, the plant and the EPOS in lockstep, paced at --speed of the wall clock,
// the firmware's host link (its USART2) on a pseudo-terminal, as the board's serial WiFi bridge would
// carry it: tripod run drives it over the same protocol as the robot
int serve_pil(const Globals& g, const PilArgs& a) {
  const Robot r = load(g);
  if (!a.to.empty()) throw UsageError("pil: --to runs a move; --pty serves the link for one (give one of them)");
  if (a.key.empty()) throw UsageError("pil --pty: --key FILE is required (the host's key: tripod keygen)");
  // (the move's options belong to tripod run, which plans it)
  if (a.plan.law != "link-sine" || a.plan.T != "auto" || !a.plan.hold_fraction.empty() || a.plan.hold_forces || !a.yaw.empty() || !a.trace.empty() ||
      !a.telemetry.empty())
    throw UsageError("pil --pty: --law, --T, --hold-forces, --hold-fraction, --yaw, --trace and --telemetry go with a move (--to), or to tripod run");
  auto key = host::read_key(a.key);
  if (!key) throw UsageError(key.error().message);
  const double speed = a.speed.empty() ? 0.1 : parse_number("--speed", a.speed);
  if (!(speed >= 0.01 && speed <= 1)) throw UsageError("--speed: expected a factor in [0.01, 1]");
  double exit_after = 0;
  if (!a.exit_after.empty()) {
    exit_after = parse_number("--exit-after", a.exit_after);
    if (!(exit_after > 0 && exit_after <= 1e6)) throw UsageError("--exit-after: expected seconds in (0, 1e6]");
  }
  sim::PilOptions po = pil_options(a, parse_payload(a.plan.payload));
  po.speed = float(speed);
  read_flash(a.flash, po);
  const auto size = sim::image_size(po.firmware);
  if (!size) throw RunError(size.error().message);
  auto pty = host::Pty::open(a.pty);
  if (!pty) throw RunError(pty.error().message);
  auto started = sim::Pil::start(r, po, key->data());
  if (!started) throw RunError(started.error().message);
  sim::Pil& pil = *started.value();
  const std::string url = "serial://" + a.pty;
  if (!a.ready.empty()) write_text(a.ready, url + "\n");
  if (!g.json) std::printf("pil: the firmware's host link on %s, speed %g\n", url.c_str(), speed), std::fflush(stdout);
  catch_interrupts();
  const PilServed s = serve_link(pil, **pty, speed, exit_after);
  write_flash(a.flash, pil);
  const json j = served_json(pil, **pty, s, *size, speed, url);
  emit(g, j, fmt("pil: %llu ticks in %.1f s (speed %.3f of %.3f asked), %.0f instructions a step (mean), %.0f at most%s\n",
                 (unsigned long long)pil.ticks(), s.wall, j["speed_reached"].get<double>(), speed, pil.instructions_mean(),
                 pil.instructions_max(), s.why.empty() ? "" : ("; stopped: " + s.why).c_str()));
  return s.why.empty() ? 0 : 4;
}

// the main loop's costs, by kind of frame, and the CPU's load at the link's designed rates
struct LoopCost {
  json by_kind = json::object();
  double per_s = 0;  // instructions a second
  size_t stack_used = 0, stack_size = 0;
};

LoopCost loop_cost(sim::Pil& pil, const sim::PilOptions& po) {
  const auto loop = pil.stats();
  if (!loop) throw RunError("pil: " + loop.error().message);
  LoopCost lc;
  const double per = 0.168 * double(1u << po.icount_shift);  // SysTick counts a step, in core cycles per instruction
  const char* kind_names[] = {"hello", "heartbeat", "command", "knots", "resend", "other", "telemetry_sent", "any_sent"};
  for (int k = 0; k < fw::plant::Stats::kinds; ++k) {
    const auto& c = loop->cost[k];
    if (c.n) lc.by_kind[kind_names[k]] = {{"frames", c.n}, {"mean", double(c.mean) / per}, {"max", double(c.max) / per}};
  }
  // the designed rates: the control step at 1 kHz, a heartbeat and a telemetry sample every 10 ms, a
  // chunk of 32 knots every 160 ms of a move (5 ms knots) and its KNOTS_ACK
  const auto& cs = loop->cost;
  lc.per_s = pil.rate() * pil.instructions_mean() + 100 * double(cs[fw::plant::Stats::heartbeat].mean) / per +
             100 * double(cs[fw::plant::Stats::telemetry_tx].mean) / per + 6.25 * double(cs[fw::plant::Stats::knots].mean) / per +
             6.25 * double(cs[fw::plant::Stats::any_tx].mean) / per;
  lc.stack_used = loop->stack_used, lc.stack_size = loop->stack_size;
  return lc;
}

// the same move on the virtual DCU: the same program, start, seed and board, in the same lockstep; its
// telemetry against the firmware's: how many samples at the same times, and the most they differ
struct SilComparison {
  bool completed = false;
  size_t compared = 0;
  double worst = -1;
};

SilComparison compare_with_sil(const Robot& r, const sim::PilOptions& po, const uint8_t* key, const host::SessionOptions& so,
                               const host::Program& prog, const std::optional<double>& yaw, const std::vector<host::TelemetryRow>& rows) {
  sim::VirtualDcuOptions vo;
  vo.rig = po.rig;
  vo.start = po.start;
  dcu::Identity id;
  std::memcpy(id.robot_hash, so.robot_hash->data(), 32);
  uint8_t entropy[32];
  randombytes_buf(entropy, sizeof entropy);
  auto vd = sim::VirtualDcu::make(r, vo, key, id, entropy, sizeof entropy);
  if (!vd) throw RunError(vd.error().message);
  sim::VirtualDcu& v = *vd.value();
  Driver e(key, so);
  auto vnow = [&] { return v.time(); };
  auto vread = [&](uint8_t* b, size_t cap) {
    size_t n = 0, m;
    uint8_t f[dcu::Unit<float>::kTxFrame + 16];
    while (n + sizeof f <= cap && (m = v.next_stream(f))) std::memcpy(b + n, f, m), n += m;
    return long(n);
  };
  auto vwrite = [&](const uint8_t* b, size_t n) { v.receive_stream(b, n); };
  auto vuntil = [&](auto done, double dcu_seconds) {
    const uint64_t end = v.ticks() + uint64_t(dcu_seconds * v.rate());
    while (!done() && v.ticks() < end) v.run_to(v.ticks() + 1), e.pump(vnow(), vread, vwrite);
    return done();
  };
  e.s.connect(vnow());
  vuntil([&] { return e.s.state() != host::Session::State::connecting; }, 5);
  host::MoveRun vrun(e.s, prog, 1, yaw);
  vuntil([&] {
    const auto ph = vrun.step(vnow());
    return ph == host::MoveRun::Phase::done || ph == host::MoveRun::Phase::failed;
  }, prog.duration() + 30);
  SilComparison c;
  c.completed = vrun.phase() == host::MoveRun::Phase::done;
  const auto vrows = vrun.rows();
  std::map<long long, const host::TelemetryRow*> by_t;
  for (const auto& x : vrows) by_t[std::llround(x.t * 1e6)] = &x;
  for (const auto& x : rows) {
    auto it = by_t.find(std::llround(x.t * 1e6));
    if (it == by_t.end()) continue;
    ++c.compared;
    for (int i = 0; i < 4; ++i)
      c.worst = std::max({c.worst, std::abs(x.measured[i] - it->second->measured[i]), std::abs(x.reference[i] - it->second->reference[i])});
  }
  return c;
}

// everything pil answers with for a move: its JSON and its text are made from this
struct PilAnswer {
  sim::Pil& pil;
  const sim::PilOptions& po;
  const Plan& plan;
  const host::Program& prog;
  const host::MoveRun& run;
  const LoopCost& cost;
  const SilComparison& sil;
  const sim::ImageSize& size;
  const std::optional<double>& yaw;
};

json pil_json(const PilAnswer& a) {
  sim::Pil& pil = a.pil;
  const bool completed = a.run.phase() == host::MoveRun::Phase::done;
  json j{{"completed", completed},
         {"steps", pil.ticks()},
         {"instructions_per_step", {{"mean", pil.instructions_mean()}, {"max", pil.instructions_max()}, {"steps_measured", pil.instructions_count()}}},
         {"main_loop_instructions", a.cost.by_kind},
         {"cpu_load", {{"instructions_per_second", a.cost.per_s}, {"fraction_at_168_mhz", a.cost.per_s / 168e6},
                       {"rates", "control 1 kHz; heartbeat, telemetry 100 Hz; knots and KNOTS_ACK 6.25 chunks/s"}}},
         {"stack_bytes", {{"used", a.cost.stack_used}, {"size", a.cost.stack_size}}},
         {"flash_bytes", a.size.flash},
         {"ram_bytes", a.size.ram},
         {"sitl_max_difference_m", a.sil.compared ? json(a.sil.worst) : json(nullptr)},
         {"samples_compared", a.sil.compared},
         {"commands_outside_limits", pil.commands_outside_limits()},
         {"telemetry", {{"expected", a.run.expected()}, {"received", a.run.received()}, {"recovered", a.run.recovered()}, {"lost", a.run.lost().size()}}},
         {"sil_completed", a.sil.completed},
         {"plan", {{"law", law_name(a.plan.law)}, {"T", a.plan.T}, {"knots", a.prog.knots.size()}}},
         {"icount_shift", a.po.icount_shift},
         {"plant_frames_resent", pil.resent()},
         {"qemu_kicks", pil.kicks()},
         {"firmware", a.po.firmware}};
  if (!completed) j["why"] = tripod::message_of(a.run.failure()), j["dcu_status"] = pil.outputs().status;
  if (a.yaw) {
    const auto* ep = pil.rig().epos();
    j["turntable"] = {{"target_rad", *a.yaw}, {"final_rad", pil.rig().yaw()},
                      {"epos", {{"frames", ep->counters().frames}, {"setpoints", ep->counters().setpoints},
                                {"crc_errors", ep->counters().crc_errors}, {"state", sim::EposSim::state_name(ep->state())}}}};
  }
  return j;
}

std::string pil_text(const PilAnswer& a) {
  sim::Pil& pil = a.pil;
  const bool completed = a.run.phase() == host::MoveRun::Phase::done;
  std::string t = fmt("pil: %s, %s, T = %.3f s; %llu steps; %.0f instructions a step (mean), %.0f at most; flash %llu B, RAM %llu B\n",
                      completed ? "completed" : "not completed", law_name(a.plan.law), a.plan.T, (unsigned long long)pil.ticks(),
                      pil.instructions_mean(), pil.instructions_max(), (unsigned long long)a.size.flash, (unsigned long long)a.size.ram);
  t += a.sil.compared ? fmt("  telemetry against the virtual DCU's of the same move and seed: %zu samples, at most %.3g m apart\n", a.sil.compared, a.sil.worst)
                      : std::string("  no telemetry to compare\n");
  return t;
}

}  // namespace

int run_pil(const Globals& g, const PilArgs& a) {
  if (!a.pty.empty()) return serve_pil(g, a);
  if (a.to.empty()) throw UsageError("pil: --to X,Y,Z (a move) or --pty PATH (serve the link for tripod run) is required");
  if (!a.key.empty() || !a.exit_after.empty() || !a.ready.empty() || !a.speed.empty())
    throw UsageError("pil: --key, --speed, --exit-after and --ready go with --pty (a move makes a key of its own)");
  const Robot r = load(g);
  const auto to = parse_list("--to", a.to, 3, kMaxMetres);
  const PlanOptions o = parse_plan_options(a.plan);
  const std::optional<double> yaw = parse_yaw(a.yaw);
  sim::PilOptions po = pil_options(a, o.payload);
  po.keep_trace = !a.trace.empty();
  const auto size = sim::image_size(po.firmware);
  if (!size) throw RunError(size.error().message);
  // a key of its own, for this run only
  if (sodium_init() < 0) throw RunError("pil: libsodium cannot start");
  uint8_t key[32];
  randombytes_buf(key, sizeof key);
  host::SessionOptions so;
  so.robot_hash = host::robot_hash(r.spec);
  auto started = sim::Pil::start(r, po, key);
  if (!started) throw RunError(started.error().message);
  sim::Pil& pil = *started.value();
  auto now = [&] { return double(pil.ticks()) / pil.rate(); };
  Driver d(key, so);
  auto read = [&](uint8_t* b, size_t n) { return pil.host_read(b, n); };
  auto write = [&](const uint8_t* b, size_t n) { pil.host_write(b, n); };
  auto until = [&](auto done, double dcu_seconds) {
    const uint64_t end = pil.ticks() + uint64_t(dcu_seconds * pil.rate());
    while (!done() && pil.ticks() < end) {
      if (auto stepped = pil.step(); !stepped) throw RunError("pil: at tick " + std::to_string(pil.ticks()) + ": " + stepped.error().message);
      d.pump(now(), read, write);
    }
    return done();
  };
  d.s.connect(now());
  if (!until([&] { return d.s.state() != host::Session::State::connecting; }, 5) || d.s.state() != host::Session::State::ready)
    throw RunError("pil: no session with the firmware: " + (d.s.failure() ? d.s.failure()->message : std::string("no WELCOME")));
  const uint32_t st = d.s.command(dcu::Op::state);
  if (!until([&] { return d.s.reply(st) != nullptr; }, 2)) throw RunError("pil: no STATE from the firmware");
  Lengths l0{};
  for (int i = 0; i < 4; ++i) l0[i] = d.s.reply(st)->state.measured_mean[i];
  auto rx = host::executable_robot(r);
  if (!rx) throw RunError("pil: " + rx.error().message);
  auto p = plan(*rx, l0, Vec3(to[0], to[1], to[2]), o);
  if (!p) throw UsageError("pil: " + p.error().message);
  if (!p->analysis.feasible) throw UsageError("pil: the move is not feasible from the measured state");
  const host::Program prog = host::make_program(p->trajectory);
  host::MoveRun run(d.s, prog, 1, yaw);
  until([&] {
    const auto ph = run.step(now());
    return ph == host::MoveRun::Phase::done || ph == host::MoveRun::Phase::failed;
  }, prog.duration() + 30);
  const auto rows = run.rows();
  const LoopCost cost = loop_cost(pil, po);
  const SilComparison sil = compare_with_sil(r, po, key, so, prog, yaw, rows);
  const PilAnswer ans{pil, po, *p, prog, run, cost, sil, *size, yaw};
  json j = pil_json(ans);
  if (!a.trace.empty()) {
    using Q = tripod::Quantity;
    const tripod::Columns columns = {{"tick", Q::count}, {"step_instructions", Q::count}, {"isr_instructions", Q::count}, {"status", Q::count}};
    std::vector<double> cells;
    for (const auto& c : pil.instructions_trace()) cells.insert(cells.end(), {double(c.tick), c.step, c.isr, double(c.status)});
    write_text(a.trace, io::csv_text(columns, cells));
    j["trace_csv"] = a.trace;
  }
  if (!a.telemetry.empty()) {
    write_telemetry_csv(a.telemetry, rows);
    j["telemetry_csv"] = a.telemetry;
  }
  emit(g, j, pil_text(ans));
  return ans.run.phase() == host::MoveRun::Phase::done ? 0 : 4;
}

}  // namespace tripod::cli
