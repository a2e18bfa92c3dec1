// tripod keygen, dcu-sim, run and dcu: the control system at the command line (control.hpp).
#include "control.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sodium.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "firmware/key_record.hpp"
#include "host/driver.hpp"
#include "host/dcu_config.hpp"
#include "host/link.hpp"
#include "host/move.hpp"
#include "host/program.hpp"
#include "host/session.hpp"
#include "host/telemetry.hpp"
#include "report.hpp"
#include "station.hpp"
#include "sim/virtual_dcu.hpp"
#include "tripod/io/files.hpp"
#include "tripod/planner.hpp"

namespace tripod::cli {

using nlohmann::json;
namespace w = dcu::wire;

namespace {

volatile sig_atomic_t g_signal = 0;
void on_signal(int s) { g_signal = s; }

void catch_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a wait ends at once
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

double steady() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
uint64_t wall_us() {
  return uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}
double wall_s() { return double(wall_us()) * 1e-6; }

}  // namespace

void catch_interrupts() { catch_signals(); }
bool interrupted() { return g_signal != 0; }
double steady_seconds() { return steady(); }

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// an exit with its code and one line on stderr (the command line's edge prints it)
[[noreturn]] void fail(int code, const std::string& msg) { throw ExitError(code, msg); }

json status_names(uint32_t s) {
  static const char* names[] = {"running", "done", "fault", "sensor", "stall", "driver", "watchdog", "estop",
                                "limit", "contour", "holding", "stopping", "starved", "session", "turntable",
                                "turntable-now"};
  json j = json::array();
  for (int b = 0; b < 16; ++b)
    if (s & (1u << b)) j.push_back(names[b]);
  for (int i = 0; i < 4; ++i)
    if (s & (1u << (dcu::kFaultLinkShift + i))) j.push_back("link" + std::to_string(i + 1));
  if (s & dcu::kLeased) j.push_back("leased");
  if (s & dcu::kLapsed) j.push_back("lapsed");
  if (s & dcu::kUnconfigured) j.push_back("unconfigured");
  return j;
}

// the fault's name(s): sensor, stall, driver, watchdog, estop, turntable
std::string fault_name(uint32_t s) {
  std::string n;
  for (const auto& [bit, name] : kFaultKinds)
    if (s & bit) n += (n.empty() ? "" : "+") + std::string(name);
  for (int i = 0; i < 4; ++i)
    if (s & (1u << (dcu::kFaultLinkShift + i))) n += " (link " + std::to_string(i + 1) + ")";
  return n.empty() ? "fault" : n;
}

host::Key key_or_throw(const std::string& path) {
  if (path.empty()) throw UsageError("--key FILE is required (tripod keygen --out FILE writes one)");
  auto k = host::read_key(path);
  if (!k) throw UsageError(k.error().message);
  return *k;
}


// the link, the session and the loop that moves frames between them (host::Driver), ended early by a signal
struct Client {
  host::Driver d;
  host::Session* s = nullptr;
  void pump(int timeout_ms) { d.pump(timeout_ms); }
  template <class F>
  tripod::Outcome<void> until(F done, double timeout_s) {
    return d.until(done, timeout_s, [] { return g_signal != 0; });
  }
};

void check_link_url(const std::string& url) {
  if (url.rfind("udp://", 0) != 0 && url.rfind("serial://", 0) != 0)
    throw UsageError("--dcu: expected udp://HOST:PORT or serial:///dev/ttyX, got '" + url + "'");
}

// connects (as an observer, when only looking) and checks the handshake; else ExitError 3 (5 when a
// signal stopped it), its line begun with `what`
void open_client(const Globals& g, const LinkArgs& a, const Robot& r, bool observe, Client& c, const std::string& what,
                 bool check_robot = true) {
  const host::Key key = key_or_throw(a.key);
  check_link_url(a.dcu);
  if (!a.pcap.empty()) {
    auto p = host::Pcap::create(a.pcap);
    if (!p) throw RunError(p.error().message);
    c.d.pcap = std::move(p.value());
  }
  host::SessionOptions o;
  o.observe = observe;
  if (check_robot) o.robot_hash = host::robot_hash(r.spec);
  const auto opened = c.d.open(a.dcu, key, o, 10, [] { return g_signal != 0; });
  if (opened) {
    c.s = &c.d.session();
    return;
  }
  // another robot's hash: both named, and what to do
  const auto h = host::robot_hash(r.spec);
  if (c.d.has_session() && c.d.session().welcome().rate_hz != 0 && std::memcmp(h.data(), c.d.session().welcome().robot_hash, 32) != 0) {
    static const uint8_t none[32] = {};
    const uint8_t* theirs = c.d.session().welcome().robot_hash;
    if (std::memcmp(theirs, none, 32) == 0)
      fail(3, what + ": the DCU has no configuration (its hash 0000000000000000..., " + g.config + "'s " + host::hex(h.data(), 8) +
                  "...): tripod dcu configure sends it");
    fail(3, what + ": the DCU is configured for another robot (its hash " + host::hex(theirs, 8) + "..., " + g.config + "'s " +
                host::hex(h.data(), 8) + "...)");
  }
  fail(link_exit(opened.error()), what + ": " + opened.error().message);
}

// one command, answered (whatever the DCU's result); else ExitError 3 or 5, its line begun with `what`
host::Reply call(Client& c, const std::string& what, dcu::Op op, uint32_t program = 0, uint16_t knot_ticks = 0, float value = 0) {
  auto rep = c.d.call(op, program, knot_ticks, value, 10, [] { return g_signal != 0; });
  if (!rep) fail(link_exit(rep.error()), what + ": " + rep.error().message);
  return *rep;
}
// ... for a command whose answer matters less than the exit: empty when the link failed
std::optional<host::Reply> try_call(Client& c, dcu::Op op) {
  auto rep = c.d.call(op, 0, 0, 0, 10, [] { return g_signal != 0; });
  if (!rep) return std::nullopt;
  return *rep;
}

}  // namespace

std::string telemetry_csv(const std::vector<host::TelemetryRow>& rows, const std::vector<std::string>* words) {
  const tripod::Columns& c = host::telemetry_columns();
  std::string t = io::csv_header(c) + (words ? ",status_words\n" : "\n");
  for (size_t k = 0; k < rows.size(); ++k) {
    t += io::csv_line(c, host::telemetry_cells(rows[k]).data());
    if (words) t += "," + (*words)[k];
    t += "\n";
  }
  return t;
}

void write_telemetry_csv(const std::string& path, const std::vector<host::TelemetryRow>& rows) {
  write_text(path, telemetry_csv(rows));
}

void write_text(const std::string& path, const std::string& text) {
  if (auto w = io::write_output(path, text); !w) throw RunError(w.error().message);
}

void write_text(const std::string& path, const Outcome<std::string>& text) {
  if (!text) throw RunError(text.error().message);
  write_text(path, *text);
}

// --- keygen --------------------------------------------------------------------------------------

int run_keygen(const Globals& g, const std::string& out) {
  if (out.empty()) throw UsageError("keygen: --out FILE is required");
  auto r = host::write_key(out);
  if (!r) throw RunError("keygen: " + r.error().message);
  emit(g, json{{"key", out}, {"mode", "0600"}}, "wrote a 256-bit key to " + out + " (mode 0600)\n");
  return 0;
}

int run_key_record(const Globals& g, const std::string& key, const std::string& out) {
  host::Key k = key_or_throw(key);
  uint8_t rec[fw::kKeyRecordSize];
  fw::make_key_record(k.data(), rec);
  sodium_memzero(k.data(), k.size());
  const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    sodium_memzero(rec, sizeof rec);
    throw RunError("key-record: " + out + (errno == EEXIST ? ": exists (never overwritten)" : ": " + std::string(std::strerror(errno))));
  }
  const bool ok = ::fchmod(fd, 0600) == 0 && ::write(fd, rec, sizeof rec) == ssize_t(sizeof rec) && ::fsync(fd) == 0;
  sodium_memzero(rec, sizeof rec);
  if (::close(fd) != 0 || !ok) {
    ::unlink(out.c_str());
    throw RunError("key-record: " + out + ": cannot write");
  }
  emit(g, json{{"record", out}, {"bytes", fw::kKeyRecordSize}, {"address", "0x080E0000"}, {"mode", "0600"}},
       fmt("wrote the key's record to %s (%zu bytes, mode 0600), for flash at 0x080E0000\n", out.c_str(), fw::kKeyRecordSize));
  return 0;
}

// --- dcu-sim -------------------------------------------------------------------------------------

// dcu-sim --sensor-error FILE: per rod `lN: {offset: M, gain: G}` (the true map's offset and relative
// gain error against the robot file's) and `noise: COUNTS` (every rod's), each optional
std::array<sim::RigOptions::SensorError, 4> read_sensor_error(const std::string& path) {
  auto text = io::read_input(path, 64 * 1024);
  if (!text) throw UsageError("--sensor-error: " + text.error().message);
  std::array<sim::RigOptions::SensorError, 4> e{};
  auto number = [&](const YAML::Node& n, const std::string& key, double lo, double hi) {
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      throw UsageError("--sensor-error: " + path + ": " + key + ": expected a number");
    }
    if (!(v >= lo && v <= hi)) throw UsageError("--sensor-error: " + path + ": " + key + ": expected a value in [" + fmt("%g", lo) + ", " + fmt("%g", hi) + "]");
    return v;
  };
  try {
    const YAML::Node root = YAML::Load(*text);
    if (!root.IsMap()) throw UsageError("--sensor-error: " + path + ": expected a mapping of l1..l4 and noise");
    for (const auto& kv : root) {
      const std::string k = kv.first.as<std::string>();
      if (k == "noise") {
        const double nz = number(kv.second, "noise", 0, 100);
        for (auto& x : e) x.noise = nz;
      } else if (k.size() == 2 && k[0] == 'l' && k[1] >= '1' && k[1] <= '4') {
        auto& x = e[size_t(k[1] - '1')];
        if (!kv.second.IsMap()) throw UsageError("--sensor-error: " + path + ": " + k + ": expected {offset: M, gain: G}");
        for (const auto& f : kv.second) {
          const std::string fk = f.first.as<std::string>();
          if (fk == "offset") x.offset = number(f.second, k + ".offset", -0.1, 0.1);
          else if (fk == "gain") x.gain = number(f.second, k + ".gain", -0.5, 0.5);
          else throw UsageError("--sensor-error: " + path + ": " + k + "." + fk + ": unknown key; expected offset, gain");
        }
      } else {
        throw UsageError("--sensor-error: " + path + ": " + k + ": unknown key; expected l1, l2, l3, l4, noise");
      }
    }
  } catch (const YAML::Exception& ex) {
    throw UsageError("--sensor-error: " + path + ": not valid YAML: " + ex.msg);
  }
  return e;
}

namespace {

// dcu-sim's options as the virtual DCU takes them; its clock's speed and when it stops
struct DcuSimSetup {
  sim::VirtualDcuOptions o;
  std::vector<uint8_t> flash;  // the board's flash, when --flash (o.record points here)
  double speed = 1, exit_after = 0;
};

void parse_dcu_sim(const DcuSimArgs& a, DcuSimSetup& d) {
  sim::VirtualDcuOptions& o = d.o;
  if (!a.start.empty()) o.start = to_lengths(parse_list("--start", a.start, 4, kMaxMetres));
  o.rig.seed = parse_seed(a.seed);
  d.speed = parse_number("--speed", a.speed);
  if (!(d.speed >= 0.01 && d.speed <= 100)) throw UsageError("--speed: expected a factor in [0.01, 100]");
  if (!a.exit_after.empty()) {
    d.exit_after = parse_number("--exit-after", a.exit_after);
    if (!(d.exit_after > 0 && d.exit_after <= 1e6)) throw UsageError("--exit-after: expected seconds in (0, 1e6]");
  }
  o.rig.payload = parse_payload(a.payload);
  if (!a.watchdog.empty()) {
    const double w = parse_number("--watchdog", a.watchdog), steps = std::round(w * o.rig.control_rate);
    if (!(w > 0) || steps < 1 || steps > 60000) throw UsageError("--watchdog: expected seconds of the DCU's time, one tick to 60 000 ticks");
    o.watchdog_steps = uint32_t(steps);
  }
  o.rig.faults = parse_faults(a.faults, "KIND:LINK@T (KIND sensor-open, sensor-short, stall, overload) or KIND@T (lost-commands, turntable, epos-line)");
  parse_slow(a.slow, o.rig.extra_load);
  if (!a.sensor_error.empty()) o.rig.sensor_error = read_sensor_error(a.sensor_error);
  if (!a.turntable_offset.empty()) o.rig.turntable_power_up_offset = parse_number("--turntable-offset", a.turntable_offset, 10);
  if (a.home_switch == "none") o.rig.turntable_home_switch_present = false;
  else if (!a.home_switch.empty()) o.rig.turntable_home_switch = parse_number("--home-switch", a.home_switch, 10);
  // the board's flash: the record a CONFIG left there, used when it checks
  if (!a.flash.empty() && std::filesystem::exists(a.flash)) {
    auto t = io::read_input(a.flash, 4096);
    if (!t) throw RunError("--flash: " + t.error().message);
    d.flash.assign(t->begin(), t->end());
    o.record = &d.flash;
  } else if (!a.flash.empty()) {
    o.record = &d.flash;  // (no file: an erased sector)
  }
  o.unconfigured = a.unconfigured;
  o.keep_telemetry = !a.telemetry.empty();
}

// the virtual DCU's link: a UDP socket or a pseudo-terminal
struct SimLink {
  std::unique_ptr<host::UdpListener> udp;
  std::unique_ptr<host::Pty> pty;
  std::string url;
  int fd = -1;
};

SimLink open_sim_link(const DcuSimArgs& a) {
  SimLink k;
  if (!a.listen.empty()) {
    auto l = host::UdpListener::bind(a.listen);
    if (!l) throw UsageError(l.error().message);
    k.udp = std::move(l.value());
    k.fd = k.udp->fd();
    k.url = "udp://" + a.listen.substr(6, a.listen.rfind(':') - 6) + ":" + std::to_string(k.udp->port());
  } else {
    auto p = host::Pty::open(a.pty);
    if (!p) throw RunError(p.error().message);
    k.pty = std::move(p.value());
    k.fd = k.pty->fd();
    k.url = "serial://" + a.pty;
  }
  return k;
}

// a configuration a host's CONFIG made current: into the board's flash, whole or not at all
void keep_record(sim::VirtualDcu& v, const std::string& flash) {
  uint8_t rec[dcu::record::kRecordSize];
  if (!v.take_record(rec) || flash.empty()) return;
  const std::string tmp = flash + ".new";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(rec), sizeof rec);
    if (!f.flush()) throw RunError("--flash: cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), flash.c_str()) != 0) throw RunError("--flash: cannot replace " + flash);
}

// what the serving loop saw: every status bit, every datagram given to the unit, its wall and processor time
struct Served {
  uint32_t seen = 0;
  uint64_t datagrams = 0;
  double wall = 0, cpu = 0;
};

// the main loop until a signal, --exit-after or a rig that cannot go on: what arrived, then the ticks
// due, then what to send
Served serve_dcu(sim::VirtualDcu& v, SimLink& k, const DcuSimSetup& d, const std::string& flash) {
  Served s;
  const double t0 = steady(), cpu0 = cpu_seconds();
  const double clock_offset = wall_s() - steady();  // the kernel stamps datagrams in wall-clock time
  const double tick_s = 1 / (d.speed * v.rate());
  uint8_t buf[4096], out[dcu::Unit<float>::kTxFrame + 16];
  while (!g_signal) {
    const double now = steady();
    if (d.exit_after > 0 && now - t0 >= d.exit_after) break;
    if (k.udp) {
      // each frame at the tick it arrived in, however late this process got to run
      long n;
      double arrived = 0;
      uint32_t peer = 0;
      while ((n = k.udp->receive(buf, sizeof buf, &peer, &arrived)) >= 0) {
        if (arrived > 0) v.run_to(std::min(uint64_t((now - t0) / tick_s), uint64_t(std::max(0.0, arrived - clock_offset - t0) / tick_s)));
        // every datagram goes to the unit, the empty and the over-long ones too (held to the buffer's
        // 4096 bytes, which no frame's size matches): it counts them malformed
        v.receive(buf, std::min(size_t(n), sizeof buf), peer);
        ++s.datagrams;
      }
    } else {
      long n;
      while ((n = k.pty->read(buf, sizeof buf)) > 0) v.receive_stream(buf, size_t(n));
    }
    v.run_to(uint64_t((now - t0) / tick_s));
    s.seen |= v.outputs().status;
    keep_record(v, flash);
    size_t n;
    if (k.udp) {
      uint32_t peer = 0;
      while ((n = v.next_frame(out, &peer))) k.udp->send(out, n, peer);
    } else {
      while ((n = v.next_stream(out))) k.pty->write(out, n);
    }
    if (!v.rig_ok()) break;
    // sleep until the next tick is due or a frame comes
    const double next = t0 + double(v.ticks() + 1) * tick_s;
    const double wait = std::max(0.0, next - steady());
    timespec ts{time_t(wait), long((wait - std::floor(wait)) * 1e9)};
    pollfd pf{k.fd, POLLIN, 0};
    ppoll(&pf, 1, &ts, nullptr);
  }
  s.wall = steady() - t0, s.cpu = cpu_seconds() - cpu0;
  return s;
}

json dcu_sim_json(const sim::VirtualDcu& v, const Served& s, double speed, const std::string& url) {
  const auto& n = v.unit().counters();
  const auto& out_now = v.outputs();
  json faults = json::array();
  for (const auto& [bit, name] : kFaultKinds)
    if (s.seen & bit) faults.push_back(name);
  const bool tripped = s.seen & dcu::kFaultWatchdog;
  json j{{"frames", {{"accepted", n.accepted}, {"refused", {{"crc", n.crc}, {"mac", n.mac}, {"replay", n.replay}, {"malformed", n.malformed}}},
                     {"challenges", n.challenges}, {"busy", n.busy}}},
         {"datagrams", s.datagrams},
         {"hellos", n.hellos},
         {"faults", faults},
         {"safe_state", bool(out_now.status & dcu::kFaultLatched)},
         {"safe_state_after_last_frame_s", tripped && v.safe_tick() >= v.last_frame_tick() ? json(double(v.safe_tick() - v.last_frame_tick()) / v.rate()) : json(nullptr)},
         {"lengths", {out_now.length[0], out_now.length[1], out_now.length[2], out_now.length[3]}},
         {"true_lengths", {v.rig().lengths()[0], v.rig().lengths()[1], v.rig().lengths()[2], v.rig().lengths()[3]}},  // (the simulated rods')
         {"status", out_now.status},
         {"status_names", status_names(out_now.status)},
         {"commands_outside_limits", v.commands_outside_limits()},
         {"feed_speed_step_max", {{"m_s", v.reference_speed_step().step}, {"tick", v.reference_speed_step().tick}, {"link", v.reference_speed_step().link}}},
         {"ticks", v.ticks()},
         {"last_driven_tick", v.last_driven_tick()},
         {"dcu_time_s", v.time()},
         {"wall_s", s.wall},
         {"cpu_s", s.cpu},
         {"speed", speed},
         {"link", url}};
  if (!v.rig_ok()) j["error"] = "the rods reached lengths that cannot be assembled";
  return j;
}

std::string dcu_sim_text(const sim::VirtualDcu& v) {
  const auto& n = v.unit().counters();
  return "dcu-sim: " + std::to_string(v.ticks()) + " ticks, frames accepted " + std::to_string(n.accepted) + ", refused crc " +
         std::to_string(n.crc) + " mac " + std::to_string(n.mac) + " replay " + std::to_string(n.replay) + " malformed " +
         std::to_string(n.malformed) + (v.outputs().status & dcu::kFaultLatched ? ", safe state" : "") + "\n";
}

}  // namespace

int run_dcu_sim(const Globals& g, const DcuSimArgs& a) {
  const Robot r = load(g);
  const host::Key key = key_or_throw(a.key);
  if (a.listen.empty() == a.pty.empty()) throw UsageError("dcu-sim: give exactly one of --listen udp://HOST:PORT and --pty PATH");
  DcuSimSetup d;
  parse_dcu_sim(a, d);
  dcu::Identity id;
  std::snprintf(id.firmware, sizeof id.firmware, "tripod-dcu-sim");
  const auto h = host::robot_hash(r.spec);
  std::memcpy(id.robot_hash, h.data(), 32);
  id.speed = float(d.speed);
  uint8_t entropy[32];
  randombytes_buf(entropy, sizeof entropy);
  auto vd = sim::VirtualDcu::make(r, d.o, key.data(), id, entropy, sizeof entropy);
  if (!vd) throw RunError(vd.error().message);
  sim::VirtualDcu& v = *vd.value();
  SimLink k = open_sim_link(a);
  if (!a.ready.empty()) write_text(a.ready, k.url + "\n");
  if (!g.json) std::cout << "dcu-sim: " << k.url << ", robot " << host::hex(h.data(), 8) << "..., speed " << d.speed << "\n" << std::flush;
  catch_signals();
  const Served s = serve_dcu(v, k, d, a.flash);
  json j = dcu_sim_json(v, s, d.speed, k.url);
  if (!a.telemetry.empty()) {
    std::vector<host::TelemetryRow> rows;
    for (const auto& x : v.samples()) rows.push_back(host::to_row(x, 0, v.rate()));
    write_telemetry_csv(a.telemetry, rows);
    j["telemetry"] = a.telemetry;
  }
  emit(g, j, dcu_sim_text(v));
  return v.rig_ok() ? 0 : 1;
}

// --- run -----------------------------------------------------------------------------------------

// --realtime: the host's loop ahead of every ordinary process on its processor (SCHED_FIFO) and its
// memory locked (no page fault mid-move), so that the DCU's watchdog does not see a host kept off the
// processor. Both or neither: a refusal undoes the lock, and is a RunError begun with `what`.
void go_realtime(int priority, const std::string& what) {
  const std::string head = what + ": --realtime " + std::to_string(priority) + ": ";
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    throw RunError(head + "cannot lock the memory (" + std::strerror(errno) + "): run as root, or raise the user's memlock limit");
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    const int e = errno;
    munlockall();
    throw RunError(head + "SCHED_FIFO at priority " + std::to_string(priority) + " refused (" + std::strerror(e) +
                   "): run as root, or give the user an rtprio limit (limits.conf)");
  }
}

int parse_realtime(const std::string& text) {
  if (text.empty()) return 0;
  const double v = parse_number("--realtime", text);
  if (!(v >= 1 && v <= 99 && v == std::floor(v))) throw UsageError("--realtime: expected a SCHED_FIFO priority, an integer in 1..99");
  return int(v);
}

namespace {

// the progress bar on a terminal: how far the program's clock is, and the contour error there
void show_progress(const Robot& r, Client& c, const host::PathMeter& meter, const host::Program& prog) {
  const auto& tl = *c.s->latest();
  const double tc = double(tl.clock) / dcu::kClockUnit / c.s->welcome().rate_hz;
  double contour = 0;
  Lengths lm{};
  for (int i = 0; i < 4; ++i) lm[i] = tl.measured[i];
  if (auto q = forward_kinematics(r, lm)) contour = meter.distance(q->p_OM, tc);
  const double frac = std::clamp(tc / std::max(1e-9, prog.duration()), 0.0, 1.0);
  const int filled = int(frac * 30);
  std::fprintf(stderr, "\r[%s%s] %3.0f%%  t %6.2f / %.2f s  contour %.2f mm ", std::string(filled, '=').c_str(),
               std::string(30 - filled, ' ').c_str(), frac * 100, tc, prog.duration(), contour * 1e3);
}

// what streaming the move took: whether it was interrupted, the longest pass of the host's loop, the
// wall and processor time
struct Streamed {
  bool interrupted = false;
  double max_gap = 0, wall = 0, cpu = 0;
};

// the move streamed and supervised to its end (done, failed or stopped; a signal stops it), then the
// unit released where it may be
Streamed stream_move(const Globals& g, const Robot& r, Client& c, host::MoveRun& run, const host::PathMeter& meter,
                     const host::Program& prog, double last_pass, double max_gap) {
  Streamed s;
  const bool bar = isatty(STDERR_FILENO) && !g.json;
  const double t0 = steady(), cpu0 = cpu_seconds();
  double last_bar = 0;
  for (;;) {
    const double pass = steady();
    max_gap = std::max(max_gap, pass - last_pass);
    last_pass = pass;
    c.pump(2);
    const auto ph = run.step(steady());
    if (ph == host::MoveRun::Phase::done || ph == host::MoveRun::Phase::failed || ph == host::MoveRun::Phase::stopped) break;
    if (g_signal && !s.interrupted) {
      s.interrupted = true;
      run.stop();
    }
    if (bar && steady() - last_bar > 0.1 && c.s->latest()) {
      last_bar = steady();
      show_progress(r, c, meter, prog);
    }
  }
  s.max_gap = std::max(max_gap, steady() - last_pass);  // (the pass that saw the end may have been the long one)
  if (bar) std::fprintf(stderr, "\n");
  s.wall = steady() - t0, s.cpu = cpu_seconds() - cpu0;
  // done with the unit: release it, so that its watchdog waits for the next host (a faulted unit stays
  // latched, and a lost link has no one to release)
  g_signal = 0;  // the interruption was the stop, done: the release is not to be cut short too
  if (c.s->state() == host::Session::State::ready && !(run.fault_status() & dcu::kFaultLatched) &&
      (run.phase() == host::MoveRun::Phase::done || run.phase() == host::MoveRun::Phase::stopped))
    try_call(c, dcu::Op::release);
  return s;
}

// the telemetry through forward kinematics: the records, the contour error and the final error
struct Measured {
  std::vector<sim::SimRecord> records;
  double cmax = 0, crms = 0, final_error = -1;
};

Measured measure_move(const Robot& r, const Plan& p, const host::PathMeter& meter, const std::vector<host::TelemetryRow>& rows) {
  Measured m;
  double csum = 0;
  for (const auto& row : rows) {
    Lengths lm{};
    for (int i = 0; i < 4; ++i) lm[i] = row.measured[i];
    auto q = forward_kinematics(r, lm);
    if (!q) continue;
    const double e = meter.distance(q->p_OM, row.clock);
    m.cmax = std::max(m.cmax, e), csum += e * e;
    m.final_error = (q->p_OM - meter.end()).norm();
    sim::SimRecord rec;
    rec.t = row.t, rec.progress = row.clock, rec.measured = lm, rec.actual = q->p_OM, rec.phi = q->phi, rec.contour_error = e;
    const double tp = std::clamp(row.t, 0.0, p.T);
    const auto planned = p.trajectory.place(tp);
    rec.program = planned ? planned->l : p.trajectory.lengths(tp);
    rec.planned = planned ? planned->q.p_OM : Vec3::Constant(std::nan(""));  // (a planned move has its poses)
    for (int i = 0; i < 4; ++i) rec.rates[i] = std::nan(""), rec.force[i] = std::nan("");  // (not measured: the telemetry has lengths)
    rec.yaw = row.turntable, rec.status = row.status;
    m.records.push_back(rec);
  }
  m.crms = m.records.empty() ? 0 : std::sqrt(csum / double(m.records.size()));
  return m;
}

// everything run answers with: its JSON and its text are made from this
struct RunAnswer {
  const Plan& plan;
  const host::Program& prog;
  const host::MoveRun& run;
  const host::Session& session;
  const Lengths& l0;
  const Streamed& streamed;
  const Measured& measured;
  int realtime = 0;
  bool completed = false, starved = false;
  uint32_t fault = 0;
  std::string why;
  double dcu_speed = 1;
};

// a watchdog trip with a gap of the host's own close to the watchdog's time: the host was not run
void explain_starvation(RunAnswer& a) {
  const auto& wl = a.session.welcome();
  a.dcu_speed = wl.speed > 0 ? double(wl.speed) : 1.0;
  const double watchdog_wall = wl.rate_hz ? double(wl.watchdog_ticks) / wl.rate_hz / a.dcu_speed : 0.0;
  const double heartbeat_wall = host::SessionOptions{}.heartbeat / a.dcu_speed;
  a.starved = (a.fault & dcu::kFaultWatchdog) && watchdog_wall > 0 && a.streamed.max_gap >= watchdog_wall - 2 * heartbeat_wall;
  a.why = tripod::message_of(a.run.failure());
  if (a.starved)
    a.why = fmt("the DCU's watchdog tripped: this host did not run for %.0f ms of wall time, and the watchdog allows %.0f ms "
                "(%u ticks at %u Hz, speed %g); the host needs a processor of its own%s",
                a.streamed.max_gap * 1e3, watchdog_wall * 1e3, unsigned(wl.watchdog_ticks), unsigned(wl.rate_hz), a.dcu_speed,
                a.realtime ? "" : " (tripod run --realtime)");
}

json run_answer_json(const RunAnswer& a) {
  const Measured& m = a.measured;
  const auto lost = a.run.lost();
  json lost_j = json::array();
  for (uint32_t q : lost) lost_j.push_back(q);
  const auto& hc = a.session.counters();
  const auto& wl = a.session.welcome();
  const bool at_end = m.final_error >= 0;
  json j{{"completed", a.completed},
         {"final_error", a.completed && at_end ? json(m.final_error) : json(nullptr)},
         {"distance_to_go", !a.completed && at_end ? json(m.final_error) : json(nullptr)},
         {"stopped_at", !a.completed && !m.records.empty() ? json{{"x", m.records.back().actual.x()}, {"y", m.records.back().actual.y()},
                                                                  {"z", m.records.back().actual.z()}, {"phi", m.records.back().phi}}
                                                            : json(nullptr)},
         {"contour_max", m.cmax},
         {"contour_rms", m.crms},
         {"telemetry", {{"expected", a.run.expected()}, {"received", a.run.received()}, {"recovered", a.run.recovered()}, {"lost", lost.size()}, {"lost_samples", lost_j}}},
         {"fault", a.fault ? json(fault_name(a.fault)) : json(nullptr)},
         {"interrupted", a.streamed.interrupted},
         {"plan", plan_json(a.plan)},
         {"start", {a.l0[0], a.l0[1], a.l0[2], a.l0[3]}},
         {"start_tick", a.run.start_tick()},
         {"dcu", {{"firmware", wl.firmware}, {"speed", wl.speed}, {"rate_hz", wl.rate_hz},
                  {"pace_measured", a.session.pace() ? json(*a.session.pace()) : json(nullptr)}}},
         {"frames", {{"sent", hc.sent}, {"accepted", hc.accepted}, {"retransmitted", hc.retransmitted}, {"knots_resent", hc.knots_resent},
                     {"knots_rewound", hc.knots_rewound},
                     {"resend_requests", hc.resend_requests}, {"refused", {{"crc", hc.crc}, {"mac", hc.mac}, {"replay", hc.replay}, {"malformed", hc.malformed}}}}},
         {"wall_s", a.streamed.wall},
         {"cpu_s", a.streamed.cpu},
         {"host_max_gap_s", a.streamed.max_gap},
         {"host_starved", a.starved},
         {"realtime", a.realtime ? json{{"policy", "SCHED_FIFO"}, {"priority", a.realtime}, {"memory_locked", true}} : json(nullptr)}};
  if (!a.completed && !a.why.empty()) j["why"] = a.why;
  return j;
}

std::string run_answer_text(const RunAnswer& a) {
  const Plan& p = a.plan;
  const Measured& m = a.measured;
  std::string t = fmt("%s: %s, T = %.3f s, %zu knots\n", a.completed ? "completed" : a.streamed.interrupted ? "interrupted" : "not completed",
                      law_name(p.law), p.T, a.prog.knots.size());
  if (!p.target_reachable)
    t += fmt("  the target is outside the service area: planned to the nearest reachable point (%.4f, %.4f, %.4f) m (--nearest)\n",
             p.qk.p_OM.x(), p.qk.p_OM.y(), p.qk.p_OM.z());
  if (!a.completed && !a.why.empty()) t += "  " + a.why + (a.fault && !a.starved ? " (" + fault_name(a.fault) + ")" : "") + "\n";
  if (a.completed) {
    t += fmt("  contour error max %.3f mm, RMS %.3f mm; final error %.3f mm\n", m.cmax * 1e3, m.crms * 1e3, m.final_error * 1e3);
  } else {
    // not a final error: where the rods stopped, and what was still to go
    t += fmt("  contour error max %.3f mm, RMS %.3f mm\n", m.cmax * 1e3, m.crms * 1e3);
    if (!m.records.empty())
      t += fmt("  the rods stopped at (%.4f, %.4f, %.4f) m, tilt %.4f rad, %.1f mm from the target\n", m.records.back().actual.x(),
               m.records.back().actual.y(), m.records.back().actual.z(), m.records.back().phi, m.final_error * 1e3);
  }
  t += fmt("  telemetry: %u expected, %u received, %u recovered, %zu lost\n", a.run.expected(), a.run.received(), a.run.recovered(), a.run.lost().size());
  if (a.session.pace_short())
    t += fmt("  the DCU's clock kept %.3g of the wall clock's, not the %g its WELCOME announced (an emulator short of processor, or a board's clock set up wrong)\n",
             *a.session.pace(), a.dcu_speed);
  return t;
}

void write_run_report(const Globals& g, const Robot& r, const Robot& rx, const RunAnswer& a, double payload, const std::string& text,
                      const std::string& file) {
  const Plan& p = a.plan;
  ReportParts rp;
  rp.title = fmt("tripod run: %s on the DCU", law_name(p.law));
  rp.source = g.command_line;
  rp.laws.emplace_back(std::string(law_name(p.law)) + " (program)", io::trajectory_table(rx, p.trajectory, payload, 0.01));
  rp.laws.emplace_back("measured (telemetry)", measured_table(a.measured.records));
  rp.closed_loop = closed_loop_table(a.measured.records);
  rp.closed_loop_label = law_name(p.law);
  rp.plans = json::array({plan_json(p)});
  rp.plans[0]["law"] = rp.laws.front().first;
  rp.text = text;
  rp.notes.push_back("measured lengths from the DCU's telemetry (means over 10 ms); rod rates and forces are not measured");
  complete_from_robot(r, rp);
  write_report(r, rp, file);
}

// the move's program streamed and supervised, its telemetry measured, and the answer printed: the exit code
int run_move_on_dcu(const Globals& g, const RunArgs& a, const Robot& r, const Robot& rx, Client& c, const Plan& p, const Lengths& l0,
                    uint32_t current_program, double payload, int realtime, double last_pass, double max_gap) {
  const host::Program prog = host::make_program(p.trajectory, 5, c.s->welcome().rate_hz);
  uint32_t program_id = 0;
  while (program_id == 0 || program_id == current_program) program_id = randombytes_random();
  host::MoveRun run(*c.s, prog, program_id, parse_yaw(a.yaw));
  const host::PathMeter meter(p.trajectory);
  const Streamed streamed = stream_move(g, r, c, run, meter, prog, last_pass, max_gap);
  const auto rows = run.rows();
  const Measured measured = measure_move(r, p, meter, rows);
  RunAnswer ans{p, prog, run, *c.s, l0, streamed, measured, realtime, run.phase() == host::MoveRun::Phase::done, false, run.fault_status(), {}, 1};
  explain_starvation(ans);
  json j = run_answer_json(ans);
  if (!a.telemetry.empty()) {
    write_telemetry_csv(a.telemetry, rows);
    j["telemetry_csv"] = a.telemetry;
  }
  if (c.d.pcap) {
    c.pump(0);
    if (!c.d.pcap->close()) throw RunError(a.link.pcap + ": cannot write");
    j["pcap"] = a.link.pcap;
  }
  const std::string t = run_answer_text(ans);
  if (!a.report.empty() && !measured.records.empty()) write_run_report(g, r, rx, ans, payload, t, a.report), j["report"] = a.report;
  emit(g, j, t);
  if (ans.completed) return 0;
  if (streamed.interrupted || run.phase() == host::MoveRun::Phase::stopped) return 5;
  if (c.s->state() != host::Session::State::ready) return 3;
  return 4;
}

}  // namespace

int run_run(const Globals& g, const RunArgs& a) {
  const Robot r = load(g);
  // every input checked before anything is sent
  const auto to = parse_list("--to", a.to, 3, kMaxMetres);
  const PlanOptions o = parse_plan_options(a.plan);
  if (!a.report.empty()) require_report_assets();
  const int realtime = parse_realtime(a.realtime);
  // a station holds this DCU: it is asked, not fought for the session
  if (auto st = station_holding(a.link.dcu))
    fail(3, "run: tripod station at " + *st + " holds this DCU: ask it (tripod move --to ...), or stop the station first");
  // (before the link opens: a refusal sends nothing)
  if (realtime)
    go_realtime(realtime, "run");
  Client c;
  open_client(g, a.link, r, false, c, "run");
  catch_signals();
  // the measured state, and the robot's ranges pulled in by the DCU's soft margin
  const host::Reply st = call(c, "run", dcu::Op::state);
  // the DCU's watchdog runs from here: the longest this host went without a pass of its loop (planning
  // included), to tell a host kept off the processor from a fault of the unit's own
  const double last_pass = steady();
  const auto& state = st.state;
  if (state.status & dcu::kFaultLatched)
    fail(4, "run: the DCU is in its safe state (" + fault_name(state.status) + "): tripod dcu clear, once the cause is gone");
  if (state.status & dcu::kRunning) fail(4, "run: the DCU is running a program (tripod dcu stop)");
  Lengths l0{};
  for (int i = 0; i < 4; ++i) l0[i] = state.measured_mean[i];
  auto rx = host::executable_robot_for(r, c.s->welcome().soft_margin);
  if (!rx) throw RunError("run: " + rx.error().message);
  // planned from the measured state as the station plans (host::plan_from_state)
  auto p = host::plan_from_state(*rx, l0, Vec3(to[0], to[1], to[2]), o, a.nearest);
  // a move refused here leaves the unit as it found it: released, not latched by its watchdog
  auto refuse = [&](const std::string& why) {
    try_call(c, dcu::Op::release);
    fail(2, "run: " + why);
  };
  if (!p) refuse(p.error().message + (p.error().code == tripod::Error::Code::not_reachable ? "; --nearest goes there" : ""));
  if (const auto go = host::runnable(*p); !go) refuse("the move is not feasible: " + go.error().message);
  return run_move_on_dcu(g, a, r, *rx, c, *p, l0, state.program, o.payload, realtime, last_pass, 0);
}

// --- dcu status|hold|resume|stop|estop|clear ----------------------------------------------------

// dcu configure: the robot file's configuration to the DCU, which checks it, takes it while no program is
// loaded, and keeps it (the firmware: in flash); the robot's hash, before and after
int run_dcu_configure(const Globals& g, const LinkArgs& a, const Robot& r) {
  auto rec = host::dcu_record(r);
  if (!rec) throw RunError(g.config + ": " + rec.error().message);
  if (auto st = station_holding(a.dcu))
    fail(3, "dcu configure: tripod station at " + *st + " holds this DCU: stop the station first");
  Client c;
  open_client(g, a, r, false, c, "dcu configure", false);
  const std::string before = host::hex(c.s->welcome().robot_hash, 32);
  const uint32_t id = c.s->configure(rec->bytes);
  const auto waited = c.until([&] { return c.s->reply(id) != nullptr || c.s->state() != host::Session::State::ready; }, 10);
  const host::Reply* rep = c.s->reply(id);
  if (!rep) {
    const tripod::Error e = !waited ? waited.error() : c.s->failure() ? *c.s->failure() : tripod::Error{tripod::Error::Code::link, "the link was lost"};
    fail(link_exit(e), "dcu configure: " + e.message);
  }
  const auto h = host::robot_hash(r.spec);
  const std::string robot = host::hex(h.data(), 32), record = host::hex(rec->hash(), 32);
  json j{{"command", "configure"}, {"result", dcu::result_name(rep->result())}, {"robot_before", before}, {"robot", robot},
         {"record", record}, {"record_bytes", dcu::record::kRecordSize}};
  std::string t;
  if (rep->result() == dcu::Result::ok)
    t = "dcu configure: ok: the DCU runs " + g.config + " (robot " + robot.substr(0, 16) + "..., record " + record.substr(0, 16) +
        "..., " + std::to_string(dcu::record::kRecordSize) + " bytes); it had " + before.substr(0, 16) + "...\n";
  else
    t = std::string("dcu configure: ") + dcu::result_name(rep->result()) +
        (rep->result() == dcu::Result::state ? ": a program is loaded (stop it first)" : rep->result() == dcu::Result::value ? ": the DCU refused a value" : "") + "\n";
  if (c.s->state() == host::Session::State::ready) {
    const auto rel = try_call(c, dcu::Op::release);
    j["released"] = rel && rel->result() == dcu::Result::ok;
  }
  emit(g, j, t);
  return rep->result() == dcu::Result::ok ? 0 : 4;
}

int run_dcu_command(const Globals& g, const std::string& verb, const LinkArgs& a) {
  const Robot r = load(g);
  if (verb == "configure") return run_dcu_configure(g, a, r);
  const struct { const char* name; dcu::Op op; } verbs[] = {{"status", dcu::Op::state}, {"hold", dcu::Op::hold}, {"resume", dcu::Op::resume},
                                                          {"stop", dcu::Op::stop}, {"estop", dcu::Op::estop}, {"clear", dcu::Op::clear}};
  dcu::Op op = dcu::Op::state;
  bool found = false;
  for (const auto& v : verbs)
    if (verb == v.name) op = v.op, found = true;
  if (!found) throw UsageError("dcu: expected status, hold, resume, stop, estop, clear or configure, got '" + verb + "'");
  if (op != dcu::Op::state)
    if (auto st = station_holding(a.dcu))
      fail(3, "dcu " + verb + ": tripod station at " + *st + " holds this DCU: ask it (tripod " + verb + "), or stop the station first");
  Client c;
  // (a look is allowed whatever the DCU's configuration: it says whose it is)
  open_client(g, a, r, op == dcu::Op::state, c, "dcu " + verb, op != dcu::Op::state);
  const host::Reply reply = call(c, "dcu " + verb, op);
  const host::Reply* rep = &reply;
  // the state after it, as an observer would see it
  const std::optional<host::Reply> after = op == dcu::Op::state ? std::optional<host::Reply>(reply) : try_call(c, dcu::Op::state);
  const host::Reply* st = after ? &*after : nullptr;
  json j{{"command", verb}, {"result", dcu::result_name(rep->result())}};
  std::string t = "dcu " + verb + ": " + dcu::result_name(rep->result()) + "\n";
  if (st && st->type == w::kState) {
    const auto& s = st->state;
    j["status"] = s.status;
    j["status_names"] = status_names(s.status);
    j["measured"] = {s.measured[0], s.measured[1], s.measured[2], s.measured[3]};
    j["measured_mean"] = {s.measured_mean[0], s.measured_mean[1], s.measured_mean[2], s.measured_mean[3]};
    j["tick"] = s.tick;
    j["program"] = s.program;
    j["ring"] = s.ring;
    j["moves"] = s.moves;
    j["frames"] = {{"accepted", s.accepted}, {"refused", {{"crc", s.refused_crc}, {"mac", s.refused_mac}, {"replay", s.refused_replay}, {"malformed", s.refused_malformed}}}, {"hellos", s.hellos},
                   {"challenges", s.challenges}, {"busy", s.busy}};
    j["firmware"] = c.s->welcome().firmware;
    const auto mine = host::robot_hash(r.spec);
    j["robot"] = host::hex(c.s->welcome().robot_hash, 32);
    j["robot_matches"] = std::memcmp(mine.data(), c.s->welcome().robot_hash, 32) == 0;
    const auto& wm = c.s->welcome();
    j["ranges"] = {{"l_min", {wm.l_min[0], wm.l_min[1], wm.l_min[2], wm.l_min[3]}}, {"l_max", {wm.l_max[0], wm.l_max[1], wm.l_max[2], wm.l_max[3]}},
                   {"soft_margin", wm.soft_margin}, {"watchdog_ticks", wm.watchdog_ticks}};
    std::string names;
    for (const auto& n : status_names(s.status)) names += (names.empty() ? "" : " ") + n.get<std::string>();
    t += fmt("  status %s; lengths %.4f %.4f %.4f %.4f m; program %u, %u knots held; %u moves done\n", names.empty() ? "idle" : names.c_str(),
             s.measured_mean[0], s.measured_mean[1], s.measured_mean[2], s.measured_mean[3], s.program, s.ring, s.moves);
    t += "  robot " + host::hex(c.s->welcome().robot_hash, 8) + "..." +
         (std::memcmp(mine.data(), c.s->welcome().robot_hash, 32) == 0 ? " (" + g.config + "'s)\n" : ", not " + g.config + "'s " + host::hex(mine.data(), 8) + "...\n");
    t += fmt("  frames accepted %u; refused crc %u, mac %u, replay %u, malformed %u; HELLOs challenged %u; busy %u\n", s.accepted, s.refused_crc,
             s.refused_mac, s.refused_replay, s.refused_malformed, s.challenges, s.busy);
  }
  if (op != dcu::Op::state && c.s->state() == host::Session::State::ready) {
    // a command's session ends with it; after a stop or a hold the unit stays where it is
    const auto rel = try_call(c, dcu::Op::release);
    j["released"] = rel && rel->result() == dcu::Result::ok;
  }
  if (c.d.pcap) {
    c.pump(0);
    if (!c.d.pcap->close()) throw RunError(a.pcap + ": cannot write");
  }
  emit(g, j, t);
  return rep->result() == dcu::Result::ok ? 0 : 4;
}

std::optional<double> parse_yaw(const std::string& s) {
  if (s.empty()) return std::nullopt;
  const double y = parse_number("--yaw", s);
  if (!(std::abs(y) <= 3.1)) throw UsageError("--yaw: expected an angle within +-3.1 rad");
  return y;
}

}  // namespace tripod::cli
