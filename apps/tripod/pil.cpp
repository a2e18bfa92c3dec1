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

std::string firmware_image(const PilArgs& a) {
  return a.firmware.empty() ? (std::filesystem::path(TRIPOD_BINARY_DIR) / "firmware" / "tripod-dcu-pil.elf").string() : a.firmware;
}

// what both modes take alike: the seed, the payload, the rods' start, the image and the emulator
sim::PilOptions pil_options(const PilArgs& a, double payload) {
  const double seed = parse_number("--seed", a.seed);
  if (seed < 0 || seed != std::floor(seed) || seed > 4e9) throw UsageError("--seed: expected a whole number >= 0");
  sim::PilOptions po;
  po.rig.seed = unsigned(seed);
  po.rig.payload = payload;
  if (!a.start.empty()) po.start = to_lengths(parse_list("--start", a.start, 4, kMaxMetres));
  po.firmware = firmware_image(a);
  if (!a.qemu.empty()) po.qemu = a.qemu;
  return po;
}

// tripod pil --pty: the firmware, the plant and the EPOS in lockstep, paced at --speed of the wall clock,
// the firmware's host link (its USART2) on a pseudo-terminal, as the board's serial WiFi bridge would
// carry it: tripod run drives it over the same protocol as the robot
int serve_pil(const Globals& g, const PilArgs& a) {
  const Robot r = load(g);
  if (!a.to.empty()) throw UsageError("pil: --to runs a move; --pty serves the link for one (give one of them)");
  if (a.key.empty()) throw UsageError("pil --pty: --key FILE is required (the host's key: tripod keygen)");
  // (the move's options belong to tripod run, which plans it)
  if (a.law != "link-sine" || a.T != "auto" || !a.hold_fraction.empty() || a.hold_forces || !a.yaw.empty() || !a.trace.empty() ||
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
  sim::PilOptions po = pil_options(a, parse_payload(a.payload));
  po.speed = float(speed);
  // the board's configuration sector: FILE's record (whatever it holds), erased when FILE does not
  // exist; without --flash, the robot file's record, as a host's CONFIG would have left it
  if (!a.flash.empty()) {
    if (std::filesystem::exists(a.flash)) {
      auto t = io::read_input(a.flash, 4096);
      if (!t) throw RunError("--flash: " + t.error().message);
      po.record.assign(t->begin(), t->end());
      if (po.record.empty()) po.unconfigured = true;
    } else {
      po.unconfigured = true;
    }
  }
  const auto size = sim::image_size(po.firmware);
  if (!size) throw RunError(size.error().message);
  auto pty = host::Pty::open(a.pty);
  if (!pty) throw RunError(pty.error().message);
  auto started = sim::Pil::start(r, po, key->data());
  if (!started) throw RunError(started.error().message);
  sim::Pil& pil = *started.value();
  const std::string url = "serial://" + a.pty;
  if (!a.ready.empty()) write_csv(a.ready, url, {});
  if (!g.json) std::printf("pil: the firmware's host link on %s, speed %g\n", url.c_str(), speed), std::fflush(stdout);
  catch_interrupts();
  const double t0 = steady_seconds(), tick_s = 1 / (speed * pil.rate());
  uint32_t seen = 0;
  uint64_t host_in = 0, host_out = 0;
  std::string why;
  uint8_t b[4096];
  while (!interrupted()) {
    const double now = steady_seconds();
    if (exit_after > 0 && now - t0 >= exit_after) break;
    long n;
    while ((n = (*pty)->read(b, sizeof b)) > 0) pil.host_write(b, size_t(n)), host_in += uint64_t(n);
    // the ticks due (QEMU's pace may be short of them: the host is told the speed, and the report says
    // what was reached)
    const uint64_t due = uint64_t((now - t0) / tick_s);
    bool ok = true;
    for (int k = 0; k < 50 && pil.ticks() < due && ok; ++k) {
      ok = pil.step();
      seen |= pil.outputs().status;
      while ((n = pil.host_read(b, sizeof b)) > 0) (*pty)->write(b, size_t(n)), host_out += uint64_t(n);
    }
    if (!ok) {
      why = pil.error();
      break;
    }
    const double wait = std::max(0.0, t0 + double(pil.ticks() + 1) * tick_s - steady_seconds());
    timespec ts{time_t(wait), long((wait - std::floor(wait)) * 1e9)};
    pollfd pf{(*pty)->fd(), POLLIN, 0};
    ppoll(&pf, 1, &ts, nullptr);
  }
  const double wall = steady_seconds() - t0;
  const auto loop = pil.stats();
  // a configuration the firmware stored: into the board's flash file, whole or not at all
  if (!a.flash.empty() && pil.stores() > 0) {
    const std::string tmp = a.flash + ".new";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f.write(reinterpret_cast<const char*>(pil.stored_record().data()), std::streamsize(pil.stored_record().size()));
      if (!f.flush()) throw RunError("--flash: cannot write " + tmp);
    }
    if (std::rename(tmp.c_str(), a.flash.c_str()) != 0) throw RunError("--flash: cannot replace " + a.flash);
  }
  json j{{"ticks", pil.ticks()},
         {"config_stored", pil.stores()},
         {"speed", speed},
         {"speed_reached", wall > 0 ? double(pil.ticks()) / pil.rate() / wall : 0.0},
         {"instructions_per_step", {{"mean", pil.instructions_mean()}, {"max", pil.instructions_max()}, {"steps_measured", pil.instructions_count()}}},
         {"flash_bytes", size->flash},
         {"ram_bytes", size->ram},
         {"stack_bytes", loop ? json{{"used", loop->stack_used}, {"size", loop->stack_size}} : json(nullptr)},
         {"commands_outside_limits", pil.commands_outside_limits()},
         {"safe_state", bool(pil.outputs().status & dcu::kFaultLatched)},
         {"status_seen", seen},
         {"turntable_rad", pil.rig().yaw()},
         {"plant_frames_resent", pil.resent()},
         {"qemu_kicks", pil.kicks()},
         {"host_bytes", {{"in", host_in}, {"out", host_out}, {"dropped", (*pty)->dropped()}}},
         {"url", url}};
  if (!why.empty()) j["why"] = why;
  emit(g, j, fmt("pil: %llu ticks in %.1f s (speed %.3f of %.3f asked), %.0f instructions a step (mean), %.0f at most%s\n",
                 (unsigned long long)pil.ticks(), wall, j["speed_reached"].get<double>(), speed, pil.instructions_mean(),
                 pil.instructions_max(), why.empty() ? "" : ("; stopped: " + why).c_str()));
  return why.empty() ? 0 : 4;
}

}  // namespace

int run_pil(const Globals& g, const PilArgs& a) {
  if (!a.pty.empty()) return serve_pil(g, a);
  if (a.to.empty()) throw UsageError("pil: --to X,Y,Z (a move) or --pty PATH (serve the link for tripod run) is required");
  if (!a.key.empty() || !a.exit_after.empty() || !a.ready.empty() || !a.speed.empty())
    throw UsageError("pil: --key, --speed, --exit-after and --ready go with --pty (a move makes a key of its own)");
  const Robot r = load(g);
  const auto to = parse_list("--to", a.to, 3, kMaxMetres);
  PlanOptions o;
  parse_law(a.law, o.law);
  o.T = parse_duration(a.T, o.law);
  o.payload = parse_payload(a.payload);
  o.hold_forces = a.hold_forces;
  if (!a.hold_fraction.empty()) o.hold_fraction = parse_hold_fraction(a.hold_fraction, a.hold_forces);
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
  auto tick = [&] {
    if (!pil.step()) throw RunError("pil: at tick " + std::to_string(pil.ticks()) + ": " + pil.error());
    d.pump(now(), read, write);
  };
  auto until = [&](auto done, double dcu_seconds) {
    const uint64_t end = pil.ticks() + uint64_t(dcu_seconds * pil.rate());
    while (!done() && pil.ticks() < end) tick();
    return done();
  };
  d.s.connect(now());
  if (!until([&] { return d.s.state() != host::Session::State::connecting; }, 5) || d.s.state() != host::Session::State::ready)
    throw RunError("pil: no session with the firmware: " + d.s.why());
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
  const bool completed = run.phase() == host::MoveRun::Phase::done;
  const auto rows = run.rows();
  // the main loop's costs, by kind of frame, and the CPU's load at the link's designed rates
  const auto loop = pil.stats();
  if (!loop) throw RunError("pil: " + loop.error().message);
  const double per = 0.168 * double(1u << po.icount_shift);  // SysTick counts a step, in core cycles per instruction
  const char* kind_names[] = {"hello", "heartbeat", "command", "knots", "resend", "other", "telemetry_sent", "any_sent"};
  json ml = json::object();
  for (int k = 0; k < fw::plant::Stats::kinds; ++k) {
    const auto& c = loop->cost[k];
    if (c.n) ml[kind_names[k]] = {{"frames", c.n}, {"mean", double(c.mean) / per}, {"max", double(c.max) / per}};
  }
  // the designed rates: the control step at 1 kHz, a heartbeat and a telemetry sample every 10 ms, a
  // chunk of 32 knots every 160 ms of a move (5 ms knots) and its KNOTS_ACK
  const auto& cs = loop->cost;
  const double rate = pil.rate(), per_s =
      rate * pil.instructions_mean() + 100 * double(cs[fw::plant::Stats::heartbeat].mean) / per +
      100 * double(cs[fw::plant::Stats::telemetry_tx].mean) / per + 6.25 * double(cs[fw::plant::Stats::knots].mean) / per +
      6.25 * double(cs[fw::plant::Stats::any_tx].mean) / per;
  // the same move on the virtual DCU: the same program, start, seed and board, in the same lockstep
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
  std::vector<uint8_t> to_dcu;
  auto vnow = [&] { return v.time(); };
  auto vread = [&](uint8_t* b, size_t cap) {
    size_t n = 0, m;
    uint8_t f[dcu::Unit<float>::kTxFrame + 16];
    while (n + sizeof f <= cap && (m = v.next_stream(f))) std::memcpy(b + n, f, m), n += m;
    return long(n);
  };
  auto vwrite = [&](const uint8_t* b, size_t n) { v.receive_stream(b, n); };
  auto vtick = [&] {
    v.run_to(v.ticks() + 1);
    e.pump(vnow(), vread, vwrite);
  };
  auto vuntil = [&](auto done, double dcu_seconds) {
    const uint64_t end = v.ticks() + uint64_t(dcu_seconds * v.rate());
    while (!done() && v.ticks() < end) vtick();
    return done();
  };
  e.s.connect(vnow());
  vuntil([&] { return e.s.state() != host::Session::State::connecting; }, 5);
  host::MoveRun vrun(e.s, prog, 1, yaw);
  vuntil([&] {
    const auto ph = vrun.step(vnow());
    return ph == host::MoveRun::Phase::done || ph == host::MoveRun::Phase::failed;
  }, prog.duration() + 30);
  const auto vrows = vrun.rows();
  double worst = -1;
  size_t compared = 0;
  std::map<long long, const host::TelemetryRow*> by_t;
  for (const auto& x : vrows) by_t[std::llround(x.t * 1e6)] = &x;
  for (const auto& x : rows) {
    auto it = by_t.find(std::llround(x.t * 1e6));
    if (it == by_t.end()) continue;
    ++compared;
    for (int i = 0; i < 4; ++i)
      worst = std::max({worst, std::abs(x.measured[i] - it->second->measured[i]), std::abs(x.reference[i] - it->second->reference[i])});
  }
  json j{{"completed", completed},
         {"steps", pil.ticks()},
         {"instructions_per_step", {{"mean", pil.instructions_mean()}, {"max", pil.instructions_max()}, {"steps_measured", pil.instructions_count()}}},
         {"main_loop_instructions", ml},
         {"cpu_load", {{"instructions_per_second", per_s}, {"fraction_at_168_mhz", per_s / 168e6},
                       {"rates", "control 1 kHz; heartbeat, telemetry 100 Hz; knots and KNOTS_ACK 6.25 chunks/s"}}},
         {"stack_bytes", {{"used", loop->stack_used}, {"size", loop->stack_size}}},
         {"flash_bytes", size->flash},
         {"ram_bytes", size->ram},
         {"sitl_max_difference_m", compared ? json(worst) : json(nullptr)},
         {"samples_compared", compared},
         {"commands_outside_limits", pil.commands_outside_limits()},
         {"telemetry", {{"expected", run.expected()}, {"received", run.received()}, {"recovered", run.recovered()}, {"lost", run.lost().size()}}},
         {"sil_completed", vrun.phase() == host::MoveRun::Phase::done},
         {"plan", {{"law", law_name(p->law)}, {"T", p->T}, {"knots", prog.knots.size()}}},
         {"icount_shift", po.icount_shift},
         {"plant_frames_resent", pil.resent()},
         {"qemu_kicks", pil.kicks()},
         {"firmware", po.firmware}};
  if (!completed) j["why"] = run.why(), j["dcu_status"] = pil.outputs().status;
  if (yaw) {
    const auto* ep = pil.rig().epos();
    j["turntable"] = {{"target_rad", *yaw}, {"final_rad", pil.rig().yaw()},
                      {"epos", {{"frames", ep->counters().frames}, {"setpoints", ep->counters().setpoints},
                                {"crc_errors", ep->counters().crc_errors}, {"state", sim::EposSim::state_name(ep->state())}}}};
  }
  if (!a.trace.empty()) {
    std::vector<std::string> lines;
    for (const auto& c : pil.instructions_trace()) lines.push_back(fmt("%llu,%.0f,%.0f,%u", (unsigned long long)c.tick, c.step, c.isr, c.status));
    write_csv(a.trace, "tick,step_instructions,isr_instructions,status", lines);
    j["trace_csv"] = a.trace;
  }
  if (!a.telemetry.empty()) {
    std::vector<std::string> lines;
    for (const auto& row : rows) lines.push_back(host::telemetry_line(row));
    write_telemetry_csv(a.telemetry, lines);
    j["telemetry_csv"] = a.telemetry;
  }
  std::string t = fmt("pil: %s, %s, T = %.3f s; %llu steps; %.0f instructions a step (mean), %.0f at most; flash %llu B, RAM %llu B\n",
                      completed ? "completed" : "not completed", law_name(p->law), p->T, (unsigned long long)pil.ticks(),
                      pil.instructions_mean(), pil.instructions_max(), (unsigned long long)size->flash, (unsigned long long)size->ram);
  t += compared ? fmt("  telemetry against the virtual DCU's of the same move and seed: %zu samples, at most %.3g m apart\n", compared, worst)
                : std::string("  no telemetry to compare\n");
  emit(g, j, t);
  return completed ? 0 : 4;
}

}  // namespace tripod::cli
