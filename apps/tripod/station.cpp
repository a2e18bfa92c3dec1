// tripod station: one long-lived host that owns the DCU's session and serves clients (station.hpp,
// docs/station.md). One thread: the loop moves the DCU's frames, steps the move, writes the log, and
// runs whatever the HTTP and WebSocket connections (Boost.Beast on Asio) have ready.
#include "station.hpp"

#include <pwd.h>
#include <signal.h>
#include <sodium.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <utility>
#include <cmath>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <functional>
#include <mutex>
#include <spawn.h>
#include <sys/wait.h>
#include <thread>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "host/driver.hpp"
#include "host/jog.hpp"
#include "host/move.hpp"
#include "host/program.hpp"
#include "host/station_log.hpp"
#include "host/telemetry.hpp"
#include "station_api.hpp"
#include "tripod/io/files.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/planner.hpp"
#include "tripod/workspace.hpp"

namespace tripod::cli {

using nlohmann::json;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
namespace w = dcu::wire;

// --- the runtime folder --------------------------------------------------------------------------------

std::string station_runtime_dir() {
  const char* x = std::getenv("XDG_RUNTIME_DIR");
  const std::string dir = x && *x ? std::string(x) + "/tripod" : "/tmp/tripod-" + std::to_string(getuid());
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) throw RunError(dir + ": " + std::strerror(errno));
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw RunError(dir + ": not a folder");
  if (st.st_uid != getuid()) throw RunError(dir + ": owned by another user");
  if (st.st_mode & 077) throw RunError(dir + ": others may enter it (chmod 700)");
  return dir;
}

namespace {

bool alive(long pid) { return pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM); }

// the station's record in the runtime folder: {"url", "pid", "dcu", "token_file", "log"}
std::optional<json> station_record() {
  const char* x = std::getenv("XDG_RUNTIME_DIR");
  const std::string dir = x && *x ? std::string(x) + "/tripod" : "/tmp/tripod-" + std::to_string(getuid());
  std::ifstream in(dir + "/station.json");
  if (!in) return std::nullopt;
  std::stringstream ss;
  ss << in.rdbuf();
  json j = json::parse(ss.str(), nullptr, false);
  if (!j.is_object() || !j.contains("pid") || !j["pid"].is_number_integer() || !alive(j["pid"].get<long>())) return std::nullopt;
  return j;
}

}  // namespace

std::optional<std::string> station_holding(const std::string& dcu_url) {
  auto j = station_record();
  if (!j || !(*j)["dcu"].is_string() || (*j)["dcu"].get<std::string>() != dcu_url || !(*j)["url"].is_string()) return std::nullopt;
  return (*j)["url"].get<std::string>();
}

std::optional<json> running_station() { return station_record(); }

namespace {

volatile sig_atomic_t g_stop = 0;

using api::printable;

void on_stop(int s) { g_stop = s; }

double wall() { return double(host::wall_now_us()) * 1e-6; }

std::string hex_token() {
  uint8_t b[32];
  randombytes_buf(b, sizeof b);
  std::string t = host::hex(b, sizeof b);
  sodium_memzero(b, sizeof b);
  return t;
}

// a file written whole with mode 0600 (a temporary file beside it, renamed into place)
void write_private(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp" + std::to_string(getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) throw RunError(tmp + ": " + std::strerror(errno));
  const bool ok = ::fchmod(fd, 0600) == 0 && ::write(fd, text.data(), text.size()) == ssize_t(text.size()) && ::fsync(fd) == 0;
  if (::close(fd) != 0 || !ok || ::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throw RunError(path + ": cannot write");
  }
}

// --- a request's errors ----------------------------------------------------------------------------------

struct Answer {
  Answer() = default;
  Answer(int c, json b) : code(c), body(std::move(b)) {}
  int code = 200;
  json body;
  // instead of JSON: a file's bytes (the console's, a report) with its type, and a file name to save it as
  std::string raw, type, attachment;
  // work too long for the station's loop (a section of the service area, a report): run on a thread of
  // its own, and its answer sent when it is done. It reads only what it captured, never the station.
  std::function<Answer()> later;
  // with later: run on the loop's thread with later's answer, before it is sent (it may read and change
  // the station; a Refused it throws is answered as an error)
  std::function<Answer(Answer)> then;
};

Answer error(int code, const std::string& word, const std::string& msg, json extra = json::object()) {
  extra["api"] = kStationApi;
  extra["error"] = msg;
  extra["code"] = word;
  return {code, extra};
}

using api::Refused;

// --- the state in words ----------------------------------------------------------------------------------

struct Words {
  std::string state, meaning, way_out;
};

std::string fault_names(uint32_t s) {
  std::string n;
  for (const auto& [bit, name] : kFaultKinds)
    if (s & bit) n += (n.empty() ? "" : "+") + std::string(name);
  std::string links;
  for (int i = 0; i < 4; ++i)
    if (s & (1u << (dcu::kFaultLinkShift + i))) links += (links.empty() ? "" : ", ") + std::to_string(i + 1);
  if (!links.empty()) n += " (link " + links + ")";
  return n.empty() ? "fault" : n;
}

Words words_of(bool link_ready, const std::string& link_why, uint32_t s, bool moving, bool jogging, bool program_held = false) {
  if (!link_ready)
    return {"lost", "the station has no session with the DCU" + (link_why.empty() ? std::string() : " (" + link_why + ")"),
            "check the DCU's power and its link; the station connects again by itself every second"};
  if (s & dcu::kFaultLatched) {
    if (s & dcu::kFaultEstop)
      return {"estop", "an emergency stop latched the safe state: every rod braked, the turntable halted, the program discarded",
              "once it is safe to move: tripod clear"};
    return {"fault", "a fault (" + fault_names(s) + ") latched the safe state: every rod braked, the turntable halted, the program discarded",
            "find and remove the cause (docs/drives.md names each fault's), then tripod clear; a cause that persists trips again"};
  }
  if (s & dcu::kStopping) return {"stopping", "a stop is bringing the move to rest along its path; the move is then discarded", "wait: the unit is ready once at rest"};
  if (s & dcu::kHolding) return {"held", "the move is held at rest on its path (no fault)", "tripod resume continues it; tripod stop discards it"};
  if (program_held) return {"held", "the program is held between its moves (no fault)", "tripod resume continues it; tripod stop ends it"};
  if (jogging) return {"jogging", "a jog runs while its client keeps confirming it", "release the jog (or let it lapse): it comes to rest within 200 ms"};
  if (moving || (s & dcu::kRunning))
    return {"moving", "a move is running", "tripod hold pauses it, tripod stop ends it at rest, tripod estop latches the safe state"};
  return {"ready", "idle: the rods hold where they stand; the unit takes a move or a jog", "tripod move --to X,Y,Z (a preview first)"};
}

// --- the request's fields ---------------------------------------------------------------------------------

using api::bool_field;
using api::list_field;
using api::number_field;
using api::only_fields;
using api::point_name;
using api::string_field;

json lengths_json(const Lengths& l) { return {l[0], l[1], l[2], l[3]}; }
json pose_json(const Pose& q) { return {{"x", q.p_OM.x()}, {"y", q.p_OM.y()}, {"z", q.p_OM.z()}, {"phi", q.phi}}; }

// --- taught points -------------------------------------------------------------------------------------

struct Point {
  Lengths l{};
  Pose pose;
  double turntable = 0;
  double taught = 0;  // wall clock
};

std::map<std::string, Point> load_points(const std::string& path) {
  std::map<std::string, Point> pts;
  if (!std::filesystem::exists(path)) return pts;
  std::string text;
  if (auto t = io::read_input(path, io::kMaxRobotFileBytes); !t) throw RunError(t.error().message);
  else text = *t;
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root["points"]) return pts;
    if (!root["points"].IsMap()) throw RunError(path + ": 'points' must be a map of names");
    for (const auto& kv : root["points"]) {
      Point p;
      const auto l = kv.second["lengths"];
      if (!l || !l.IsSequence() || l.size() != 4) throw RunError(path + ": point " + kv.first.as<std::string>() + ": 'lengths' must be 4 numbers");
      for (int i = 0; i < 4; ++i) p.l[i] = l[i].as<double>();
      for (double v : p.l)
        if (!std::isfinite(v) || std::abs(v) > kMaxMetres) throw RunError(path + ": point " + kv.first.as<std::string>() + ": lengths out of range");
      p.turntable = kv.second["turntable"] ? kv.second["turntable"].as<double>() : 0.0;
      p.taught = kv.second["taught"] ? kv.second["taught"].as<double>() : 0.0;
      pts[kv.first.as<std::string>()] = p;
    }
  } catch (const YAML::Exception& e) {
    throw RunError(path + ": not a points file (line " + std::to_string(e.mark.line + 1) + ")");
  }
  return pts;
}

std::string points_yaml(const std::map<std::string, Point>& pts) {
  std::string t = "# taught points (tripod teach): the measured lengths [m], the pose they give, the turntable [rad]\npoints:\n";
  for (const auto& [name, p] : pts) {
    t += "  " + name + ":\n";
    t += fmt("    lengths: [%.6f, %.6f, %.6f, %.6f]\n", p.l[0], p.l[1], p.l[2], p.l[3]);
    t += fmt("    pose: {x: %.6f, y: %.6f, z: %.6f, phi: %.6f}\n", p.pose.p_OM.x(), p.pose.p_OM.y(), p.pose.p_OM.z(), p.pose.phi);
    t += fmt("    turntable: %.6f\n", p.turntable);
    t += fmt("    taught: %.3f\n", p.taught);
  }
  return t;
}

// --- the station -------------------------------------------------------------------------------------

struct Preview {
  std::string id;
  Plan plan;
  // a re-target's: the running move it takes over, and the plan of its end (planned afresh from the
  // move's state when it is run)
  int retarget_of = 0;
  Plan end;
  PlanOptions options;
  std::optional<double> yaw;
  Lengths l0{};
  uint16_t moves_at = 0;
  uint32_t program_at = 0;
  json j;
  bool feasible = false;
  std::string kind;  // move, point, lengths
};

struct ActiveMove {
  int number = 0;
  uint32_t program = 0;  // its id on the DCU
  int64_t log_id = 0;
  std::string preview;
  Plan plan;
  host::Program prog;
  std::unique_ptr<host::MoveRun> run;
  std::unique_ptr<host::PathMeter> meter;
  double t0 = 0;
  std::string stopped_by;
  bool hold_pending = false;  // a hold asked before the DCU ran it: held as it starts
  // its pieces: the planned move, then each re-target's blend from program time t0 (knot k0 on), n knots
  struct Piece {
    double t0 = 0;
    uint32_t k0 = 0, n = 0;
    Trajectory tr;
  };
  std::vector<Piece> pieces;
  json retargets = json::array();
  double total() const { return pieces.back().t0 + pieces.back().tr.duration(); }
  const Piece& piece_at(double t) const {
    const Piece* p = &pieces.front();
    for (const auto& x : pieces)
      if (x.t0 <= t) p = &x;
    return *p;
  }
  MotionState state_at(double t) const {
    const Piece& p = piece_at(t);
    return p.tr.at(t - p.t0);
  }
};

struct ActiveJog {
  int number = 0;
  int64_t log_id = 0;
  std::string client, what, session;
  std::unique_ptr<Robot> rx;
  std::unique_ptr<host::JogRun> run;
  double t0 = 0;
  bool released = false, turntable = false;
};

// a program: steps (a move's fields and a dwell) run one after another, each planned from the measured
// state when its turn comes
struct ActiveProgram {
  int number = 0;
  std::string client;
  std::vector<json> steps;
  size_t at = 0;                // the step running or dwelling
  bool dwelling = false, held = false, stop_asked = false;
  uint64_t dwell_until = 0;     // the DCU's tick the dwell ends at
  uint64_t dwell_left = 0;      // while held: the dwell's ticks left
  std::vector<int> moves;       // the moves it ran
  int move_now = 0;
};

struct ClientSeen {
  double last = 0;
  uint64_t requests = 0;
  std::string address;
};

// the console that holds control: its session (X-Tripod-Session), name and address
struct Control {
  std::string session, client, address;
  double since = 0;
};

// what the service area's requests compute on a thread of their own, kept once computed
struct AreaCache {
  std::mutex m;
  std::map<std::string, json> sections;
  std::string robot_text;  // GET robot's answer, empty until computed
};

class Station {
 public:
  Station(const Robot& r, const StationArgs& a, const host::Key& key, host::StationLog* log)
      : r_(r), a_(a), key_(key), log_(log) {}

  //! Opens the DCU's session; 0 or run()'s exit code.
  tripod::Outcome<void> connect();
  //! One pass of the loop (DCU side), waiting up to wait_ms for a frame from the DCU.
  void pass(int wait_ms = 1);
  //! The DCU link's descriptor (-1: none), and a hook called before the link is replaced.
  int link_fd() const { return d_ ? d_->fd() : -1; }
  std::function<void()> on_relink;
  //! A request: method, path (with its query), body, the client's name and address.
  Answer handle(const std::string& method, const std::string& target, const std::string& body, const std::string& client,
                const std::string& address, const std::string& session = {});
  //! A console's last stream closed: the control it held is let go, and so is its jog.
  void session_gone(const std::string& session);
  void stream_opened(const std::string& session);
  //! The tripod binary and the robot file a report's child process runs with.
  std::string self_exe, config;
  //! A controlled end: a running move stopped at rest, the session released.
  void shut_down();

  // the WebSocket's clients: each takes a line of JSON
  std::function<void(const std::string&)> broadcast;
  int watchers = 0;
  std::string url;

 private:
  Answer status(const std::string& session = {});
  json control_json(const std::string& session) const;
  Answer control(const json& b, const std::string& session, const std::string& client, const std::string& address);
  void check_control(const std::string& session, const std::string& what) const;
  Answer area(const std::string& path, const std::string& target);
  Answer report(int n);
  Answer preview(const json& b);
  //! The same for a client (POST move): planned on a thread of its own, so that the loop keeps the DCU's
  //! link (its watchdog allows 100 ms) while a plan is certified; kept, and with go run, on the loop.
  Answer preview_later(const json& b, bool go, const std::string& client);
  Answer go(const json& b, const std::string& client);
  Vec3 resolve_target(const api::MoveRequest& req, PlanOptions& o, std::string& kind, std::optional<double>* yaw);
  json preview_body(const std::string& id, const std::string& kind, const Plan& p, const Vec3& target, json start, std::optional<double> yaw,
                    double payload) const;
  Answer keep(Preview pv);
  // a new move while one runs: a re-target (docs/station.md)
  Answer retarget_preview(const api::MoveRequest& req, const json& b);
  Answer retarget_go(Preview& pv, const std::string& client);
  struct Splice {
    uint32_t knot = 0;
    double t = 0;
    MotionState from;
    Plan plan;
    host::Program prog;
  };
  tripod::Outcome<Splice> plan_splice(const Plan& end, const PlanOptions& o, double lead);
  const Robot& executable();
  std::map<float, std::unique_ptr<Robot>> executable_;
  Answer verb(const std::string& v, const std::string& client);
  Answer teach(const json& b);
  Answer points();
  Answer move_info(int n);
  void finish_move();
  Answer program(const json& b, const std::string& client);
  Answer program_info();
  void step_program();
  void end_program(const std::string& outcome, const std::string& why);
  Answer jog(const json& b, const std::string& client, const std::string& session = {});
  Answer jog_alive(const json& b, bool end);
  Answer home(const json& b, const std::string& client);
  Answer seek(const json& b, const std::string& client);
  void finish_home();
  json homing_json() const;
  void finish_jog();
  void event(const std::string& kind, const json& detail);
  void wire_session();
  //! The status word: the latest telemetry's, or a command's answer that came after it.
  uint32_t status_word() const {
    const host::Session* s = d_ && d_->has_session() ? &d_->session() : nullptr;
    if (!s) return 0;
    // (a sample of the tick a command took effect at was made before it: the answer is newer)
    if (s->latest() && s->latest()->tick > ack_tick_) return s->latest()->status;
    return ack_status_;
  }
  tripod::Outcome<w::StateMsg> state_now();
  //! Where a move or a jog starts: the measured lengths (a STATE's mean), the DCU's counters, and the
  //! robot with its ranges pulled in by the DCU's soft margin; refused when the unit cannot start one.
  struct Start {
    Lengths l0{};
    uint16_t moves = 0;
    uint32_t program = 0;
    const Robot* rx = nullptr;  // (the station's: plans keep a pointer to it)
  };
  Start start();
  bool stale(const Preview& p, std::string& why);

  const Robot& r_;
  const StationArgs& a_;
  host::Key key_;
  host::StationLog* log_;
  std::unique_ptr<host::Driver> d_;
  std::string link_why_;
  double reconnect_at_ = 0, state_at_ = 0, commit_at_ = 0, forget_at_ = 0;
  uint32_t state_cmd_ = 0;
  double state_sent_ = 0, rtt_ = -1;
  double last_pass_ = 0, max_gap_ = 0;
  uint64_t ack_tick_ = 0;
  // the turntable's homing (POST home): the one under way, and how the last one ended
  struct HomeRun {
    int number = 0;
    std::string client, method;
    double t0 = 0, timeout_s = 0;
    uint64_t tick = 0;  // its ACK's tick: the samples after it show the homing
  };
  std::optional<HomeRun> home_;
  json last_home_;
  int homes_ = 0;
  int seek_rod_ = 0;  // the rod of the last SEEK
  bool down_ = false;  // shut down
  std::string robot_hex_;  // the robot file's hash, in hex (made once)
  uint32_t ack_status_ = 0;
  uint32_t last_status_ = 0xffffffffu;
  bool have_status_ = false;
  std::map<std::string, Preview> previews_;
  std::deque<std::string> preview_order_;
  int next_preview_ = 0, next_move_ = 0;
  bool in_program_ = false;  // the program's own preview and go
  std::unique_ptr<ActiveMove> move_;
  std::unique_ptr<ActiveJog> jog_;
  std::unique_ptr<ActiveProgram> program_;
  json last_program_;
  int next_program_ = 0;
  std::map<int, json> moves_;
  std::map<std::string, ClientSeen> clients_;
  std::optional<Control> control_;
  std::map<std::string, int> streams_;  // a console's open streams, by session
  std::shared_ptr<AreaCache> area_ = std::make_shared<AreaCache>();
  // link quality: fresh samples, resent ones, the first seen and the latest
  uint64_t fresh_ = 0, resent_ = 0;
  uint32_t first_seq_ = 0;
};

void Station::event(const std::string& kind, const json& detail) {
  const double t = wall();
  if (log_) log_->event(t, kind, detail.is_string() ? detail.get<std::string>() : detail.dump());
  if (broadcast) broadcast(json{{"type", "event"}, {"kind", kind}, {"t", t}, {"detail", detail}}.dump());
}

void Station::wire_session() {
  auto& s = d_->session();
  s.on_sample = [this](const w::TelemetryMsg& m, bool resent) {
    resent ? ++resent_ : ++fresh_;
    if (!first_seq_) first_seq_ = m.seq;
    if (log_) log_->sample(wall(), m, resent);
    if (broadcast && !resent && watchers > 0) {
      Lengths lm{};
      for (int i = 0; i < 4; ++i) lm[i] = m.measured[i];
      json j{{"type", "telemetry"}, {"seq", m.seq}, {"tick", m.tick}, {"status", m.status}, {"words", host::status_words(m.status)},
             {"program", m.program}, {"kappa", m.kappa}, {"measured", lengths_json(lm)},
             {"reference", {m.reference[0], m.reference[1], m.reference[2], m.reference[3]}},
             {"turntable", m.turntable}, {"moves", m.moves}, {"sent", wall()}};
      j["pose"] = j["forces"] = j["contour_error"] = nullptr;
      if (auto q = forward_kinematics(r_, lm)) {
        j["pose"] = pose_json(*q);
        // the links' forces as the station estimates them: the static ones that hold the measured pose
        // (no payload, no acceleration)
        if (auto F = inverse_dynamics(r_, *q, Vec4::Zero(), 0)) j["forces"] = {(*F)[0], (*F)[1], (*F)[2], (*F)[3]};
        if (move_ && m.program == move_->program) {
          const double rate = d_->session().welcome().rate_hz ? d_->session().welcome().rate_hz : 1000;
          j["contour_error"] = move_->meter->distance(q->p_OM, double(m.clock) / dcu::kClockUnit / rate);
        }
      }
      broadcast(j.dump());
    }
  };
}

tripod::Outcome<void> Station::connect() {
  d_ = std::make_unique<host::Driver>();
  host::SessionOptions o;
  o.robot_hash = host::robot_hash(r_.spec);
  // (a serial line's DCU may be an emulator short of processor: its WELCOME is given longer)
  const double wait = a_.link.dcu.rfind("serial://", 0) == 0 ? 15 : 5;
  if (auto opened = d_->open(a_.link.dcu, key_, o, wait, [] { return g_stop != 0; }); !opened) return opened.error();
  wire_session();
  auto& s = d_->session();
  // the first sample (the measured state) before anyone is served
  d_->until([&] { return s.latest().has_value() || s.state() != host::Session::State::ready; }, 2, [] { return g_stop != 0; });
  // every sample from here on, asked for again when missed
  if (s.latest()) s.want(s.latest()->seq, 0);
  event("link", json{{"state", "ready"}, {"firmware", s.welcome().firmware}, {"speed", s.welcome().speed}});
  return {};
}

tripod::Outcome<w::StateMsg> Station::state_now() {
  if (!d_ || !d_->ready())
    return Error{Error::Code::link, "no session with the DCU" + (link_why_.empty() ? std::string() : " (" + link_why_ + ")")};
  const auto r = d_->call(dcu::Op::state, 0, 0, 0, 2);
  if (!r || r->type != w::kState) return Error{Error::Code::link, "the DCU did not answer STATE"};
  return r->state;
}

Station::Start Station::start() {
  const auto st = state_now();
  if (!st) throw Refused(503, "link", st.error().message);
  if (st->status & dcu::kFaultLatched)
    throw Refused(409, "fault", "the DCU is in its safe state (" + fault_names(st->status) + "): tripod clear, once the cause is gone");
  if (st->status & dcu::kRunning) throw Refused(409, "state", "the DCU is running a program: tripod stop");
  Start at;
  for (int i = 0; i < 4; ++i) at.l0[i] = st->measured_mean[i];
  at.moves = st->moves, at.program = st->program;
  at.rx = &executable();
  return at;
}

void Station::pass(int wait_ms) {
  const double now = host::steady_now();
  if (!d_ || !d_->has_session() || d_->session().state() == host::Session::State::lost ||
      d_->session().state() == host::Session::State::failed) {
    // the link is lost: the move with it; connect again every second
    if (move_) {
      move_->run->step(now);
      finish_move();
    }
    if (jog_) {
      jog_->run->step(now);
      finish_jog();
    }
    if (program_) end_program("lost", "the link to the DCU was lost");
    if (d_ && d_->has_session() && link_why_.empty()) {
      link_why_ = message_of(d_->session().failure());
      event("link", json{{"state", "lost"}, {"why", link_why_}});
    }
    if (now >= reconnect_at_) {
      reconnect_at_ = now + 1.0;
      if (on_relink) on_relink();  // (the loop lets go of the old link's descriptor first)
      const auto linked = connect();
      link_why_ = linked ? std::string() : linked.error().message;
    }
    return;
  }
  // the longest this loop went without a pass (a host kept off its processor shows here)
  if (last_pass_ > 0) max_gap_ = std::max(max_gap_, now - last_pass_);
  if (last_pass_ > 0 && now - last_pass_ > 0.05) event("station", json{{"stalled_s", now - last_pass_}});  // (the DCU's watchdog allows 0.1 s)
  last_pass_ = now;
  d_->pump(wait_ms);
  auto& s = d_->session();
  if (move_ && move_->hold_pending && s.latest() && s.latest()->program == move_->program && (s.latest()->status & dcu::kRunning)) {
    move_->hold_pending = false;
    s.command(dcu::Op::hold);
  }
  if (move_) {
    const auto ph = move_->run->step(host::steady_now());
    if (ph == host::MoveRun::Phase::done || ph == host::MoveRun::Phase::failed || ph == host::MoveRun::Phase::stopped) finish_move();
  }
  if (jog_) {
    const auto ph = jog_->run->step(host::steady_now());
    if (ph == host::JogRun::Phase::done || ph == host::JogRun::Phase::failed) finish_jog();
  }
  if (program_) step_program();
  if (home_) finish_home();
  // state changes and faults, as the telemetry shows them
  if (s.latest()) {
    const uint32_t st = s.latest()->status;
    const uint32_t mask = ~(dcu::kLimitActive | dcu::kContourSlowed | dcu::kStarved);
    if (!have_status_ || (st & mask) != (last_status_ & mask)) {
      const uint32_t rose = have_status_ ? st & ~last_status_ : st;
      event("state", json{{"status", st}, {"words", host::status_words(st)}});
      if ((rose & dcu::kFaultLatched)) event(st & dcu::kFaultEstop ? "estop" : "fault", json{{"fault", fault_names(st)}, {"status", st}});
      last_status_ = st, have_status_ = true;
    }
  }
  // a STATE a second: the round trip, and the measured mean for the status
  if (state_cmd_ && s.reply(state_cmd_)) {
    rtt_ = host::steady_now() - state_sent_;
    state_cmd_ = 0;
  }
  if (!state_cmd_ && now >= state_at_) {
    state_at_ = now + 1.0;
    state_cmd_ = s.command(dcu::Op::state);
    state_sent_ = now;
  }
  // the log: committed four times a second
  if (log_ && now >= commit_at_) {
    commit_at_ = now + 0.25;
    log_->commit();
  }
  // what the current move and the log no longer need
  if (now >= forget_at_ && s.latest()) {
    forget_at_ = now + 1.0;
    uint32_t keep = s.latest()->seq > 3000 ? s.latest()->seq - 3000 : 0;
    if (move_ && move_->run->first_sample()) keep = std::min(keep, move_->run->first_sample());
    else if (move_) keep = 0;
    if (jog_) keep = 0;
    if (keep) s.forget(keep);
  }
}

void Station::finish_move() {
  auto& m = *move_;
  auto& run = *m.run;
  const auto rows = run.rows();
  double cmax = 0, csum = 0;
  std::optional<Pose> last_pose;
  for (const auto& row : rows) {
    Lengths lm{};
    for (int i = 0; i < 4; ++i) lm[i] = row.measured[i];
    auto q = forward_kinematics(r_, lm);
    if (!q) continue;
    const double e = m.meter->distance(q->p_OM, row.clock);
    cmax = std::max(cmax, e), csum += e * e;
    last_pose = *q;
  }
  const double crms = rows.empty() ? 0 : std::sqrt(csum / double(rows.size()));
  const auto ph = run.phase();
  std::string outcome = ph == host::MoveRun::Phase::done ? "completed" : ph == host::MoveRun::Phase::stopped ? "stopped" : "failed";
  const uint32_t fs = run.fault_status();
  if (outcome == "failed" && (fs & dcu::kFaultLatched)) outcome = fs & dcu::kFaultEstop ? "estop" : "fault";
  else if (outcome == "failed" && d_ && d_->has_session() && d_->session().state() != host::Session::State::ready) outcome = "lost";
  const Vec3 target = m.plan.qk.p_OM;
  const auto lost = run.lost();
  json j{{"api", kStationApi},
         {"move", m.number},
         {"preview", m.preview},
         {"ended", true},
         {"outcome", outcome},
         {"law", law_name(m.pieces.front().tr.law())},
         {"T", m.total()},
         {"target", to_json(target)},
         {"retargets", m.retargets},
         {"contour_max", cmax},
         {"contour_rms", crms},
         {"wall_s", host::steady_now() - m.t0},
         {"telemetry", {{"expected", run.expected()}, {"received", run.received()}, {"recovered", run.recovered()}, {"lost", lost.size()}}},
         {"fault", fs & dcu::kFaultLatched ? json(fault_names(fs)) : json(nullptr)}};
  if (run.failure() && outcome != "completed") j["why"] = run.failure()->message;
  if (!m.stopped_by.empty()) j["stopped_by"] = m.stopped_by;
  if (last_pose) {
    const double dist = (last_pose->p_OM - target).norm();
    if (outcome == "completed") {
      j["final_error"] = dist;
    } else {
      // not a final error: where the rods stopped, and what was still to go
      j["stopped_at"] = pose_json(*last_pose);
      j["distance_to_go"] = dist;
    }
  }
  if (log_) log_->move_end(m.log_id, wall(), outcome, run.first_sample(), run.last_sample() ? run.last_sample() : (rows.empty() ? 0 : rows.back().seq),
                           run.start_tick(), j.dump());
  event("move", json{{"move", m.number}, {"outcome", outcome}});
  moves_[m.number] = j;
  while (moves_.size() > 64) moves_.erase(moves_.begin());
  move_.reset();
}

bool Station::stale(const Preview& p, std::string& why) {
  const auto& s = d_->session();
  if (!s.latest()) return false;
  const auto& tl = *s.latest();
  if (tl.moves != p.moves_at) {
    why = "a move ended since the preview";
    return true;
  }
  for (int i = 0; i < 4; ++i)
    if (std::abs(double(tl.measured[i]) - p.l0[i]) > 0.001) {
      why = fmt("link %d moved %.1f mm since the preview", i + 1, std::abs(double(tl.measured[i]) - p.l0[i]) * 1e3);
      return true;
    }
  return false;
}

// the refusal of a target outside the service area: its words, and the nearest point and the reason as
// fields (the positioning's, planned again without the figures)
[[noreturn]] void unreachable(const Robot& rx, const Lengths& l0, const Vec3& target, const PlanOptions& o, const std::string& why) {
  PlanOptions q = o;
  q.T = 10, q.find_least_T = false, q.figures = false;
  json extra = json::object();
  if (auto p = plan(rx, l0, target, q)) {
    std::string reason;
    for (const auto& v : p->positioning.reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
    extra = json{{"nearest", to_json(p->positioning.nearest)}, {"reason", reason}};
  }
  throw Refused(422, "unreachable", why + "; --nearest (the API's nearest: true) goes there", extra);
}

// a move's target from its request: a point, given lengths (o.end_lengths), or a taught point's (with its
// turntable angle into *yaw, when yaw is asked for and not given)
Vec3 Station::resolve_target(const api::MoveRequest& req, PlanOptions& o, std::string& kind, std::optional<double>* yaw) {
  kind = "move";
  if (req.to) return *req.to;
  if (req.lengths) {
    o.end_lengths = *req.lengths;
    kind = "lengths";
    return Vec3::Zero();
  }
  const auto pts = load_points(a_.points);
  auto it = pts.find(*req.point);
  if (it == pts.end()) throw Refused(404, "point", "no taught point '" + *req.point + "' in " + a_.points + " (tripod points lists them)");
  o.end_lengths = it->second.l;
  if (yaw && !*yaw && std::abs(it->second.turntable) > 1e-9) *yaw = it->second.turntable;
  kind = "point";
  return Vec3::Zero();
}

// the gripper's path of a trajectory, at 81 instants: for a console to draw
json path_json(const Trajectory& tr) {
  json out = json::array();
  const double T = tr.duration();
  for (int k = 0; k <= 80; ++k) {
    const MotionState m = tr.at(T * k / 80.0);
    if (m.ok) out.push_back({m.q.p_OM.x(), m.q.p_OM.y(), m.q.p_OM.z()});
  }
  return out;
}

// a preview's answer (docs/station.md, POST move): the plan's figures against the limits
json Station::preview_body(const std::string& id, const std::string& kind, const Plan& p, const Vec3& target, json start,
                           std::optional<double> yaw, double payload) const {
  json reasons = json::array();
  if (p.verdict == Plan::Verdict::no_duration) reasons.push_back(p.least_T_note);
  for (const auto& v : p.analysis.violations) reasons.push_back(describe(v));
  const Analysis& an = p.analysis;
  return {{"api", kStationApi},
          {"preview", id},
          {"kind", kind},
          {"feasible", p.verdict == Plan::Verdict::feasible},
          {"reasons", reasons},
          {"law", law_name(p.law)},
          {"T", p.verdict != Plan::Verdict::no_duration ? json(p.T) : json(nullptr)},
          {"least_T", p.least_T ? json(*p.least_T) : json(nullptr)},
          {"target", kind == "move" ? to_json(target) : to_json(p.qk.p_OM)},
          {"target_reachable", p.target_reachable},
          {"planned_to", to_json(p.qk.p_OM)},
          {"nearest_taken", !p.target_reachable},
          {"start", std::move(start)},
          {"end", {{"lengths", lengths_json(p.lk)}, {"pose", pose_json(p.qk)}, {"tilt", p.qk.phi}}},
          {"yaw", yaw ? json(*yaw) : json(nullptr)},
          {"peak_speed", an.peak_speed},
          {"speed_limit", {{"unloaded", r_.spec.speed_unloaded}, {"full_load", r_.spec.speed_full_load},
                           {"note", "the limit a rod may use falls linearly with its force, from unloaded at 0 N to full_load at force_max"}}},
          {"peak_force", an.peak_force},
          {"force_limit", r_.spec.force_max},
          {"payload", payload},
          {"certificate", describe(p.certificate)},
          {"path", path_json(p.trajectory)},
          {"plan", plan_json(p)}};
}

// a preview kept for go (the last 16), and logged
Answer Station::keep(Preview pv) {
  if (log_) log_->plan(wall(), pv.id, pv.feasible, pv.j.dump());
  Answer a{200, pv.j};
  const std::string id = pv.id;
  previews_[id] = std::move(pv);
  preview_order_.push_back(id);
  while (preview_order_.size() > 16) {
    previews_.erase(preview_order_.front());
    preview_order_.pop_front();
  }
  return a;
}

Answer Station::preview(const json& b) {
  const api::MoveRequest req = api::parse_move(b);
  PlanOptions o = req.options;
  std::optional<double> yaw = req.yaw;
  const bool nearest = req.nearest;
  if (program_ && !in_program_) throw Refused(409, "state", "program " + std::to_string(program_->number) + " is running: tripod stop ends it");
  if (move_ && !program_) return retarget_preview(req, b);
  if (move_) throw Refused(409, "state", "a move is running (move " + std::to_string(move_->number) + "): tripod stop it first, or hold it");
  if (jog_) throw Refused(409, "state", "a jog is running: let it go first");
  std::string kind;
  const Vec3 target = resolve_target(req, o, kind, &yaw);
  // from the measured state
  const Start at = start();
  const Lengths l0 = at.l0;
  const uint16_t moves_at = at.moves;
  const uint32_t program_at = at.program;
  const auto& rx = at.rx;
  auto p = host::plan_from_state(*rx, l0, target, o, nearest);
  if (!p && p.error().code == Error::Code::not_reachable) unreachable(*rx, l0, target, o, p.error().message);
  if (!p) throw Refused(422, "plan", p.error().message);
  Preview pv;
  pv.id = "p" + std::to_string(++next_preview_);
  pv.yaw = yaw;
  pv.l0 = l0;
  pv.moves_at = moves_at;
  pv.program_at = program_at;
  pv.kind = kind;
  pv.feasible = p->verdict == Plan::Verdict::feasible;
  const auto q0 = forward_kinematics(*rx, l0);
  pv.j = preview_body(pv.id, kind, *p, target, {{"lengths", lengths_json(l0)}, {"pose", q0 ? pose_json(*q0) : json(nullptr)}}, yaw, o.payload);
  pv.plan = std::move(*p);
  return keep(std::move(pv));
}

Answer Station::preview_later(const json& b, bool go_too, const std::string& client) {
  const api::MoveRequest req = api::parse_move(b);
  if ((program_ && !in_program_) || (move_ && !program_) || move_ || jog_) return preview(b);  // (refused, or a re-target: at once)
  PlanOptions o = req.options;
  std::optional<double> yaw = req.yaw;
  const bool nearest = req.nearest;
  std::string kind;
  const Vec3 target = resolve_target(req, o, kind, &yaw);
  const Start at = start();
  // the plan, made on its thread from what was captured here; then, on the loop, kept as a preview
  struct Made {
    std::optional<Plan> plan;
    std::optional<Answer> refused;
  };
  auto made = std::make_shared<Made>();
  Answer a;
  a.later = [made, rx = at.rx, l0 = at.l0, target, o, nearest]() -> Answer {
    try {
      auto p = host::plan_from_state(*rx, l0, target, o, nearest);
      if (!p && p.error().code == Error::Code::not_reachable) unreachable(*rx, l0, target, o, p.error().message);
      if (!p) throw Refused(422, "plan", p.error().message);
      made->plan = std::move(*p);
    } catch (const Refused& e) {
      made->refused = error(e.code, e.word, e.what(), e.extra);
    }
    return Answer{};
  };
  a.then = [this, made, at, target, o, yaw, kind, go_too, client](Answer) -> Answer {
    if (made->refused) return *made->refused;
    if (down_) throw Refused(503, "link", "the station is stopping");
    Preview pv;
    pv.id = "p" + std::to_string(++next_preview_);
    pv.yaw = yaw;
    pv.l0 = at.l0;
    pv.moves_at = at.moves;
    pv.program_at = at.program;
    pv.kind = kind;
    pv.feasible = made->plan->verdict == Plan::Verdict::feasible;
    const auto q0 = forward_kinematics(*at.rx, at.l0);
    pv.j = preview_body(pv.id, kind, *made->plan, target, {{"lengths", lengths_json(at.l0)}, {"pose", q0 ? pose_json(*q0) : json(nullptr)}}, yaw,
                        o.payload);
    pv.plan = std::move(*made->plan);
    Answer r = keep(std::move(pv));
    if (go_too && r.body.value("feasible", false)) {
      Answer g = go(json{{"preview", r.body["preview"]}}, client);
      r.body["started"] = true;
      r.body["move"] = g.body["move"];
      if (g.body.contains("retarget")) r.body["taken"] = g.body;
    }
    return r;
  };
  return a;
}

Answer Station::go(const json& b, const std::string& client) {
  only_fields(b, {"preview"});
  if (!b.contains("preview")) throw Refused(400, "value", "preview: which preview to run");
  const std::string id = string_field(b, "preview", 32);
  auto it = previews_.find(id);
  if (it == previews_.end()) throw Refused(404, "preview", "no preview '" + printable(id) + "' (previews are kept for the last 16 asked)");
  Preview& pv = it->second;
  if (pv.retarget_of) {
    Answer a = retarget_go(pv, client);
    previews_.erase(id);
    return a;
  }
  if (!pv.feasible) throw Refused(422, "infeasible", "the preview is not feasible: " + (pv.j["reasons"].empty() ? std::string("see its reasons") : pv.j["reasons"][0].get<std::string>()));
  if (move_) throw Refused(409, "state", "a move is running (move " + std::to_string(move_->number) + ")");
  if (jog_) throw Refused(409, "state", "a jog is running: let it go first");
  if (program_ && !in_program_) throw Refused(409, "state", "program " + std::to_string(program_->number) + " is running: tripod stop ends it");
  if (!d_ || !d_->ready()) throw Refused(503, "link", "no session with the DCU");
  auto& s = d_->session();
  if (status_word() & dcu::kFaultLatched)
    throw Refused(409, "fault", "the DCU is in its safe state (" + fault_names(status_word()) + "): tripod clear, once the cause is gone");
  std::string why;
  if (stale(pv, why)) throw Refused(409, "stale", "the preview is of another state (" + why + "): preview again");
  auto m = std::make_unique<ActiveMove>();
  m->number = ++next_move_;
  m->preview = id;
  m->plan = pv.plan;
  m->prog = host::make_program(m->plan.trajectory, 5, s.welcome().rate_hz);
  m->meter = std::make_unique<host::PathMeter>(m->plan.trajectory);
  m->pieces.push_back({0, 0, uint32_t(m->prog.knots.size()), m->plan.trajectory});
  uint32_t program_id = 0;
  while (program_id == 0 || program_id == pv.program_at) program_id = randombytes_random();
  m->program = program_id;
  m->run = std::make_unique<host::MoveRun>(s, m->prog, program_id, pv.yaw);
  m->t0 = host::steady_now();
  m->log_id = m->number;
  if (log_) log_->move_start(m->log_id, wall(), id, pv.kind, program_id);
  json j{{"api", kStationApi}, {"move", m->number}, {"preview", id}, {"started", true}, {"T", m->plan.T}, {"law", law_name(m->plan.law)}};
  moves_[m->number] = json{{"api", kStationApi}, {"move", m->number}, {"preview", id}, {"ended", false}};
  event("move", json{{"move", m->number}, {"started", true}, {"client", client}});
  move_ = std::move(m);
  previews_.erase(it);
  return {200, j};
}

// --- re-targeting -----------------------------------------------------------------------------------
//
// A move asked for while one runs takes the running one over without a stop: at a knot K a little ahead
// of the DCU's clock (the lead: time to plan, to send, and for the DCU to take it), the path's state
// there (lengths, rates, accelerations) starts a blend to the new target at rest, certified at every
// instant; its knots replace the program's from K on in one splice (docs/protocol.md). The rods' program
// speeds are continuous through K (the blend starts with the old path's rates and accelerations), and
// the move goes on as one program, its record listing each re-target.

const Robot& Station::executable() {
  // one per DCU soft margin, kept while the station runs: a plan's trajectory points to its robot
  const float margin = d_->session().welcome().soft_margin;
  auto& slot = executable_[margin];
  if (!slot) {
    auto rx = host::executable_robot_for(r_, margin);
    if (!rx) throw Refused(500, "robot", rx.error().message);
    slot = std::make_unique<Robot>(std::move(rx.value()));
  }
  return *slot;
}

tripod::Outcome<Station::Splice> Station::plan_splice(const Plan& end, const PlanOptions& o, double lead) {
  auto& m = *move_;
  auto& s = d_->session();
  const double h = m.prog.knot_dt;
  // the knot the DCU's clock is in: its latest word on it (an answer to knots, or a sample)
  uint32_t now_k = s.knots_tail();
  if (s.latest() && s.latest()->program == m.program)
    now_k = std::max<uint32_t>(now_k, uint32_t(s.latest()->clock / (uint64_t(dcu::kClockUnit) * m.prog.knot_ticks)));
  const uint32_t K0 = now_k + 2 + uint32_t(std::ceil(lead / h));
  const auto& last = m.pieces.back();
  // (just after a splice the ring may not yet hold knots that far: they come at some knots a tick)
  if (K0 > s.knots_taken() && K0 + 2 < last.k0 + last.n) d_->until([&] { return s.knots_taken() >= K0 + 20; }, 0.1);
  const Robot& rx = executable();
  // From the first knot the lead allows, and where no blend from there is certified (a rod riding its
  // speed limit there, say), from later ones: up to a second further on. With its duration free, the
  // blend is given 5 % more than its least certified one where that is certified too, so that it does
  // not ride a limit itself (the next re-target starts from it).
  std::optional<Splice> best;
  std::string why;
  // (within a budget of the loop's time: the DCU's link is not pumped while this plans)
  const double t_start = host::steady_now();
  for (double delay : {0.0, 0.1, 0.2, 0.4, 0.7, 1.0}) {
    if (best && host::steady_now() - t_start > 0.02) break;
    const uint32_t K = K0 + uint32_t(std::lround(delay / h));
    if (K + 2 >= last.k0 + last.n) break;
    if (K > s.knots_taken()) {  // (beyond the knots the DCU holds: later, once they are there)
      if (!best) why = fmt("the DCU's ring is not yet that far ahead of its clock (knot %u wanted, %u held, the clock at %u): ask again in a moment", K,
                           s.knots_taken(), now_k);
      break;
    }
    Splice sp;
    sp.knot = K;
    sp.t = double(K) * h;
    sp.from = m.state_at(sp.t);
    if (!sp.from.ok) continue;
    auto p = plan_blend(rx, sp.from, end, o);
    if (!p) throw Refused(422, "plan", p.error().message);
    Plan chosen = *p;
    if (chosen.verdict == Plan::Verdict::feasible && !o.T) {
      PlanOptions o2 = o;
      o2.T = 1.05 * chosen.T;
      auto q = plan_blend(rx, sp.from, end, o2);
      if (q && q->verdict == Plan::Verdict::feasible) {
        Plan slower = *q;
        slower.least_T = chosen.T;
        slower.least_T_note = "5 % above the least certified duration (" + chosen.least_T_note + ")";
        slower.reasons = {describe(slower.certificate), "T " + slower.least_T_note};
        chosen = std::move(slower);
      }
    }
    sp.plan = std::move(chosen);
    const bool ok = sp.plan.verdict == Plan::Verdict::feasible;
    if (ok || !best) {
      sp.prog = host::make_program(sp.plan.trajectory, m.prog.knot_ticks, s.welcome().rate_hz ? s.welcome().rate_hz : 1000);
      best = std::move(sp);
    }
    if (ok) break;
  }
  if (best) return std::move(*best);
  if (why.empty()) why = fmt("the move ends within %.2f s of the DCU's time, too soon to take it over: let it end, then move", lead + 4 * h);
  return Error{Error::Code::refused, why};
}

Answer Station::retarget_preview(const api::MoveRequest& req, const json& b) {
  auto& m = *move_;
  if (b.contains("law") && b["law"] != "link-sine")
    throw Refused(400, "value", "law: a re-target's move is a blend from the running move's state (its own law); give none");
  if (req.yaw) throw Refused(400, "value", "yaw: the turntable is not re-targeted with a running move; give none");
  if (!m.run || m.run->phase() != host::MoveRun::Phase::running)
    throw Refused(409, "state", "move " + std::to_string(m.number) + " is not running yet (or is ending): a re-target takes over a running move");
  if (!m.stopped_by.empty()) throw Refused(409, "state", "move " + std::to_string(m.number) + " is stopping");
  if (d_->session().splice_state() == host::Session::Splice::pending) throw Refused(409, "state", "a re-target is being taken: ask again");
  PlanOptions o = req.options;
  std::string kind;
  const Vec3 target = resolve_target(req, o, kind, nullptr);
  // the end configuration, from where the move will be taken over (its reachability, its end lengths)
  const double speed = d_->session().welcome().speed > 0 ? d_->session().welcome().speed : 1;
  const double lead = 0.15 + 0.1 * speed;
  const Robot& rx = executable();
  PlanOptions eo = o;
  eo.T = 10, eo.find_least_T = false, eo.figures = false;
  // (the state at the knot the splice would take now: its lengths decide the positioning's start)
  uint32_t now_k = d_->session().knots_tail();
  const double t_now = std::min(m.total(), double(now_k + 2 + uint32_t(std::ceil(lead / m.prog.knot_dt))) * m.prog.knot_dt);
  const MotionState at = m.state_at(t_now);
  auto end = host::plan_from_state(rx, at.l, target, eo, req.nearest);
  if (!end && end.error().code == Error::Code::not_reachable) unreachable(rx, at.l, target, eo, end.error().message);
  if (!end) throw Refused(422, "plan", end.error().message);
  auto sp = plan_splice(*end, o, lead);
  if (!sp) throw Refused(409, "state", sp.error().message);
  const Plan& p = sp->plan;
  Preview pv;
  pv.id = "p" + std::to_string(++next_preview_);
  pv.retarget_of = m.number;
  pv.end = *end;
  pv.options = o;
  pv.kind = kind;
  pv.feasible = p.verdict == Plan::Verdict::feasible;
  pv.l0 = sp->from.l;
  pv.j = preview_body(pv.id, kind, p, target,
                      {{"lengths", lengths_json(sp->from.l)}, {"pose", pose_json(sp->from.q)}, {"at_s", sp->t},
                       {"note", "the running move's state where the re-target would take it over now (it is planned again from a little later when run)"}},
                      std::nullopt, o.payload);
  pv.j["retarget"] = m.number;
  pv.plan = p;
  return keep(std::move(pv));
}

Answer Station::retarget_go(Preview& pv, const std::string& client) {
  if (!move_ || move_->number != pv.retarget_of)
    throw Refused(409, "stale", "move " + std::to_string(pv.retarget_of) + " has ended since the preview: preview again");
  if (!pv.feasible) throw Refused(422, "infeasible", "the preview is not feasible: " + (pv.j["reasons"].empty() ? std::string("see its reasons") : pv.j["reasons"][0].get<std::string>()));
  auto& m = *move_;
  if (!m.run || m.run->phase() != host::MoveRun::Phase::running || !m.stopped_by.empty())
    throw Refused(409, "state", "move " + std::to_string(m.number) + " is no longer running");
  auto& s = d_->session();
  const double speed = s.welcome().speed > 0 ? s.welcome().speed : 1;
  double lead = 0.15 + 0.1 * speed;
  // planned afresh from a little ahead of the clock now; late (the clock got there first): further ahead
  for (int attempt = 0; attempt < 3; ++attempt, lead *= 2) {
    auto sp = plan_splice(pv.end, pv.options, lead);
    if (!sp) throw Refused(409, "state", sp.error().message);
    if (sp->plan.verdict != Plan::Verdict::feasible) {
      std::string reason = sp->plan.verdict == Plan::Verdict::no_duration ? sp->plan.least_T_note : "";
      for (const auto& v : sp->plan.analysis.violations) reason += (reason.empty() ? "" : "; ") + describe(v);
      throw Refused(422, "infeasible", "the re-target from the move's state now is not feasible: " + reason);
    }
    if (auto spliced = s.splice(sp->knot, sp->prog.knots); !spliced) throw Refused(409, "state", "the move's stream cannot be spliced now: " + spliced.error().message);
    d_->until([&] { return s.splice_state() != host::Session::Splice::pending; }, std::max(0.5, 2 * lead / speed));
    if (s.splice_state() == host::Session::Splice::pending) throw Refused(503, "link", "the DCU did not answer the re-target's splice");
    if (s.splice_state() == host::Session::Splice::refused) {
      if (s.splice_refusal() == dcu::Result::late) continue;
      throw Refused(409, "refused", std::string("the DCU refused the re-target's splice: ") + dcu::result_name(*s.splice_refusal()));
    }
    // taken: the move goes on along the blend
    const double h = m.prog.knot_dt;
    const MotionState before = m.state_at(sp->t - h);
    double step = 0;
    {
      // the program's speed step at the splice, knot to knot: (L(K) - L(K-1)) / h against (L(K+1) - L(K)) / h
      const auto& k = sp->prog.knots;
      for (int i = 0; i < 4; ++i) {
        const double v_before = (sp->from.l[i] - before.l[i]) / h, v_after = k.size() > 1 ? (k[1][i] - k[0][i]) / h : 0.0;
        step = std::max(step, std::abs(v_after - v_before));
      }
    }
    m.pieces.push_back({sp->t, sp->knot, uint32_t(sp->prog.knots.size()), sp->plan.trajectory});
    m.plan = sp->plan;
    auto* mp = &m;
    m.meter = std::make_unique<host::PathMeter>([mp](double t) { return mp->state_at(t).q.p_OM; }, m.total());
    const json rt{{"retarget", int(m.retargets.size()) + 1},
                  {"client", client},
                  {"preview", pv.id},
                  {"at_s", sp->t},
                  {"knot", sp->knot},
                  {"T", sp->plan.T},
                  {"target", to_json(sp->plan.qk.p_OM)},
                  {"certificate", describe(sp->plan.certificate)},
                  {"speed_step_at_splice", step},
                  {"attempts", attempt + 1}};
    m.retargets.push_back(rt);
    moves_[m.number]["retargets"] = m.retargets;
    event("retarget", json{{"move", m.number}, {"client", client}, {"at_s", sp->t}, {"target", to_json(sp->plan.qk.p_OM)}});
    json j{{"api", kStationApi}, {"move", m.number}, {"preview", pv.id}, {"started", true}, {"retarget", rt["retarget"]},
           {"T", sp->plan.T}, {"law", law_name(sp->plan.law)}, {"at_s", sp->t}, {"certificate", rt["certificate"]}};
    return {200, j};
  }
  throw Refused(409, "late", "the DCU's clock reached each splice point before it was taken (three tries): the link is too slow for a re-target now");
}

Answer Station::verb(const std::string& v, const std::string& client) {
  if (!d_ || !d_->ready()) throw Refused(503, "link", "no session with the DCU");
  auto& s = d_->session();
  const struct { const char* name; dcu::Op op; } ops[] = {{"hold", dcu::Op::hold}, {"resume", dcu::Op::resume}, {"stop", dcu::Op::stop},
                                                        {"estop", dcu::Op::estop}, {"clear", dcu::Op::clear}};
  dcu::Op op = dcu::Op::state;
  for (const auto& o : ops)
    if (v == o.name) op = o.op;
  const uint32_t before = s.latest() ? s.latest()->status : 0;
  if ((op == dcu::Op::stop || op == dcu::Op::hold) && jog_) {
    // a jog held or stopped: let go, to rest at once
    jog_->released = true;
    jog_->run->release();
    event(v, json{{"client", client}, {"jog", jog_->number}});
    return {200, json{{"api", kStationApi}, {"command", v}, {"result", "ok"}, {"jog", jog_->number}, {"note", "the jog comes to rest"}}};
  }
  if (program_ && op == dcu::Op::stop) program_->stop_asked = true;
  if (program_ && !move_ && (op == dcu::Op::hold || op == dcu::Op::resume || op == dcu::Op::stop)) {
    // between its moves (dwelling): the dwell is held, resumed, or the program ended
    auto& pg = *program_;
    const uint64_t now_tick = s.latest() ? s.latest()->tick : 0;
    if (op == dcu::Op::hold && !pg.held) pg.held = true, pg.dwell_left = pg.dwell_until > now_tick ? pg.dwell_until - now_tick : 0;
    else if (op == dcu::Op::resume) {
      if (!pg.held) throw Refused(409, "state", "nothing is held: nothing to resume");
      pg.held = false, pg.dwell_until = now_tick + pg.dwell_left;
    } else if (op == dcu::Op::stop) {
      end_program("stopped", "stopped by " + client);
    }
    event(v, json{{"client", client}, {"program", pg.number}});
    return {200, json{{"api", kStationApi}, {"command", v}, {"result", "ok"}, {"program", pg.number}}};
  }
  if (op == dcu::Op::stop && move_) {
    // the move's own stop: to rest, then the program discarded; the move ends "stopped"
    move_->stopped_by = client;
    move_->run->stop();
    event("stop", json{{"client", client}, {"move", move_->number}});
    return {200, json{{"api", kStationApi}, {"command", v}, {"result", "ok"}, {"move", move_->number},
                      {"note", "the move comes to rest along its path, then is discarded; the unit is then ready"}}};
  }
  const auto r = d_->call(op, 0, 0, 0, 2);
  if (!r) throw Refused(503, "link", "the DCU did not answer " + v);
  const auto res = r->result();
  if (r->type == w::kAck && r->ack.tick >= ack_tick_) ack_tick_ = r->ack.tick, ack_status_ = r->ack.status;
  json j{{"api", kStationApi}, {"command", v}, {"result", dcu::result_name(res)}, {"status", r->ack.status}, {"words", host::status_words(r->ack.status)}};
  event(v, json{{"client", client}, {"result", dcu::result_name(res)}});
  if (program_ && op == dcu::Op::hold && res == dcu::Result::ok) program_->held = true;
  if (program_ && op == dcu::Op::resume && res == dcu::Result::ok) program_->held = false;
  if (op == dcu::Op::hold && res == dcu::Result::state && move_ && !(before & dcu::kHolding)) {
    // a move streamed but not yet started on the DCU: held as soon as it runs
    move_->hold_pending = true;
    if (program_) program_->held = true;
    j["result"] = "ok";
    j["note"] = "the move is held as it starts";
    return {200, j};
  }
  if (op == dcu::Op::resume && res == dcu::Result::state && move_ && move_->hold_pending) {
    move_->hold_pending = false;
    if (program_) program_->held = false;
    j["result"] = "ok";
    j["note"] = "the hold asked before the move started is withdrawn";
    return {200, j};
  }
  if (op == dcu::Op::hold && res == dcu::Result::state) {
    // holding is never refused: with nothing running there is nothing to hold
    j["result"] = "ok";
    j["note"] = before & dcu::kHolding ? "already held" : "nothing is running: nothing to hold";
    return {200, j};
  }
  if (op == dcu::Op::resume && res == dcu::Result::state)
    throw Refused(409, "state", "nothing is held: nothing to resume", j);
  if (res != dcu::Result::ok) throw Refused(409, "dcu", "the DCU refused " + v + ": " + dcu::result_name(res), j);
  return {200, j};
}

Answer Station::program(const json& b, const std::string& client) {
  std::vector<json> steps = api::parse_steps(b);
  if (move_ || jog_ || program_) throw Refused(409, "state", "a move, a jog or a program is running");
  if (status_word() & dcu::kFaultLatched) throw Refused(409, "fault", "the DCU is in its safe state (" + fault_names(status_word()) + "): tripod clear, once the cause is gone");
  // every step's taught point there before any runs
  const auto pts = load_points(a_.points);
  for (size_t k = 0; k < steps.size(); ++k)
    if (steps[k].contains("point") && !pts.count(steps[k]["point"].get<std::string>()))
      throw Refused(404, "point", fmt("step %zu: no taught point '", k + 1) + steps[k]["point"].get<std::string>() + "'");
  auto pg = std::make_unique<ActiveProgram>();
  pg->number = ++next_program_;
  pg->client = client;
  pg->steps = std::move(steps);
  pg->dwelling = true;  // (a dwell of none before the first step)
  pg->dwell_until = 0;
  event("program", json{{"program", pg->number}, {"steps", pg->steps.size()}, {"client", client}});
  program_ = std::move(pg);
  return {200, json{{"api", kStationApi}, {"program", program_->number}, {"steps", program_->steps.size()}, {"started", true}}};
}

Answer Station::program_info() {
  if (!program_) {
    if (last_program_.is_null()) throw Refused(404, "program", "no program has run");
    return {200, last_program_};
  }
  const auto& pg = *program_;
  return {200, json{{"api", kStationApi}, {"program", pg.number}, {"ended", false}, {"step", pg.at + 1}, {"steps", pg.steps.size()},
                    {"phase", move_ ? "moving" : pg.held ? "held" : "dwelling"}, {"held", pg.held}, {"moves", pg.moves}}};
}

void Station::end_program(const std::string& outcome, const std::string& why) {
  auto& pg = *program_;
  last_program_ = json{{"api", kStationApi}, {"program", pg.number}, {"ended", true}, {"outcome", outcome}, {"steps", pg.steps.size()},
                       {"steps_done", outcome == "completed" ? pg.steps.size() : pg.at}, {"moves", pg.moves}};
  if (!why.empty()) last_program_["why"] = why;
  event("program", json{{"program", pg.number}, {"outcome", outcome}});
  program_.reset();
}

void Station::step_program() {
  auto& pg = *program_;
  if (move_) return;  // its move runs
  if (pg.move_now) {
    // the step's move has ended: on, or the program ends with it
    const json& m = moves_[pg.move_now];
    pg.move_now = 0;
    const std::string o = m.value("outcome", std::string("?"));
    if (o != "completed") {
      end_program(o == "stopped" || pg.stop_asked ? "stopped" : o, m.value("why", std::string("move ") + std::to_string(m.value("move", 0)) + " " + o));
      return;
    }
    const double rate = d_->session().welcome().rate_hz ? d_->session().welcome().rate_hz : 1000;
    const uint64_t now_tick = d_->session().latest() ? d_->session().latest()->tick : 0;
    pg.dwelling = true;
    pg.dwell_until = now_tick + uint64_t(pg.steps[pg.at].value("dwell", 0.0) * rate);
    ++pg.at;
    if (pg.at >= pg.steps.size() && pg.steps.back().value("dwell", 0.0) == 0) {
      end_program("completed", "");
      return;
    }
  }
  if (pg.held) return;
  const uint64_t now_tick = d_->session().latest() ? d_->session().latest()->tick : 0;
  if (pg.dwelling && now_tick < pg.dwell_until) return;
  pg.dwelling = false;
  if (pg.at >= pg.steps.size()) {
    end_program("completed", "");
    return;
  }
  // the next step: planned from where the machine stands, and run if feasible
  json body = pg.steps[pg.at];
  body.erase("dwell");
  body["go"] = true;
  in_program_ = true;
  try {
    Answer a = preview(body);
    if (!a.body.value("feasible", false)) {
      in_program_ = false;
      end_program("refused", fmt("step %zu is not feasible: ", pg.at + 1) + (a.body["reasons"].empty() ? std::string("?") : a.body["reasons"][0].get<std::string>()));
      return;
    }
    Answer g = go(json{{"preview", a.body["preview"]}}, "program " + std::to_string(pg.number));
    in_program_ = false;
    pg.move_now = g.body["move"].get<int>();
    pg.moves.push_back(pg.move_now);
  } catch (const Refused& e) {
    in_program_ = false;
    end_program("refused", fmt("step %zu: ", pg.at + 1) + e.what());
  }
}

Answer Station::jog(const json& b, const std::string& client, const std::string& session) {
  const api::JogRequest req = api::parse_jog(b);
  const double payload = req.payload;
  if (move_) throw Refused(409, "state", "a move is running (move " + std::to_string(move_->number) + ")");
  if (jog_) throw Refused(409, "state", "a jog is running (" + jog_->what + ", by " + jog_->client + ")");
  if (program_) throw Refused(409, "state", "program " + std::to_string(program_->number) + " is running");
  Start at = start();
  const Lengths l0 = at.l0;
  const auto& wl = d_->session().welcome();
  auto& rx = at.rx;
  auto q = forward_kinematics(*rx, l0);
  if (!q) throw Refused(409, "pose", "the measured lengths cannot be assembled: " + q.error().message);
  // the rods' load-dependent limits where the machine stands (holding the payload at rest)
  const auto F = inverse_dynamics(*rx, *q, Vec4::Zero(), payload);
  double v_rod = std::min<double>(wl.v_limit > 0 ? wl.v_limit : r_.spec.speed_unloaded, r_.spec.speed_unloaded);
  std::array<double, 4> v_lim{};
  for (int i = 0; i < 4; ++i) {
    const double f = F ? std::min(1.0, std::abs((*F)[i]) / r_.spec.force_max) : 1.0;
    v_lim[i] = std::min(v_rod, r_.spec.speed_unloaded - (r_.spec.speed_unloaded - r_.spec.speed_full_load) * f);
  }
  host::JogSpec spec;
  host::JogOptions jo;
  std::string what;
  jo.rod_speed_max = *std::min_element(v_lim.begin(), v_lim.end());
  if (req.rod) {
    spec.kind = host::JogSpec::Kind::rod, spec.link = req.rod;
    spec.speed = req.speed * v_lim[req.rod - 1];
    jo.rod_speed_max = v_lim[req.rod - 1];
    what = fmt("rod %d at %.2f of its limit (%.4f m/s)", req.rod, req.speed, spec.speed);
  } else if (req.axis >= 0) {
    spec.kind = host::JogSpec::Kind::axis, spec.axis = req.axis;
    spec.speed = req.speed;
    what = fmt("the gripper along %c at %.4f m/s", char('x' + req.axis), spec.speed);
  } else if (req.turntable) {
    spec.kind = host::JogSpec::Kind::turntable;
    spec.speed = req.speed;
    what = fmt("the turntable at %.4f rad/s", std::copysign(std::min(std::abs(spec.speed), jo.turntable_speed_max), spec.speed));
  } else {
    spec.kind = host::JogSpec::Kind::tilt;
    spec.speed = req.speed;
    what = fmt("the tilt at %.4f rad/s", spec.speed);
  }
  auto jg = std::make_unique<ActiveJog>();
  jg->rx = std::make_unique<Robot>(*rx);
  uint32_t program_id = 0;
  while (program_id == 0 || program_id == at.program) program_id = randombytes_random();
  jg->run = std::make_unique<host::JogRun>(d_->session(), *jg->rx, l0, spec, program_id, jo);
  jg->turntable = spec.kind == host::JogSpec::Kind::turntable;
  if (jg->run->phase() == host::JogRun::Phase::failed) throw Refused(409, "edge", "jog " + what + ": " + message_of(jg->run->failure()));
  jg->number = ++next_move_;
  jg->client = client;
  jg->what = what;
  jg->session = session;
  jg->t0 = host::steady_now();
  jg->run->confirm();
  jg->log_id = jg->number;
  if (log_) log_->move_start(jg->log_id, wall(), "", "jog", program_id);
  json j{{"api", kStationApi}, {"jog", jg->number}, {"what", what}, {"reach", jg->run->reach()}, {"speed", jg->run->speed()},
         {"confirm_every_s", 0.1 / (wl.speed > 0 ? double(wl.speed) : 1.0)},
         {"note", "confirm (jog/alive) at least every 100 ms of the DCU's time (confirm_every_s of the wall clock's); it comes to rest within 200 ms of its time after the last"}};
  moves_[jg->number] = json{{"api", kStationApi}, {"move", jg->number}, {"kind", "jog"}, {"ended", false}};
  event("jog", json{{"jog", jg->number}, {"what", what}, {"client", client}});
  jog_ = std::move(jg);
  return {200, j};
}

Answer Station::jog_alive(const json& b, bool end) {
  only_fields(b, {"jog"});
  if (!b.contains("jog")) throw Refused(400, "value", "jog: the jog's number");
  const double n = number_field(b, "jog", 1, 1e9);
  if (!jog_ || jog_->number != int(n)) {
    auto it = moves_.find(int(n));
    if (it != moves_.end() && it->second.value("ended", false))
      throw Refused(409, "ended", "the jog has ended (" + it->second.value("outcome", std::string("?")) + ")", it->second);
    throw Refused(404, "jog", "no such jog");
  }
  if (end) {
    jog_->released = true;
    jog_->run->release();
  } else {
    jog_->run->confirm();
  }
  return {200, json{{"api", kStationApi}, {"jog", jog_->number}, {"travelled", jog_->run->travelled()}, {"at_edge", jog_->run->at_edge()}}};
}

void Station::finish_jog() {
  auto& jg = *jog_;
  auto& run = *jg.run;
  const auto& s = d_->session();
  const double rate = s.welcome().rate_hz ? s.welcome().rate_hz : 1000;
  // when the rods stood braked: the first sample after the last renewal with the program gone
  // (the turntable's: the first sample after the last confirmation with it at rest)
  uint64_t rest = run.rest_tick();
  if (!jg.turntable)
    for (const auto& [seq, m] : s.telemetry())
      if (m.tick > run.last_lease_tick() && !(m.status & dcu::kRunning) && run.last_lease_tick()) {
        rest = m.tick;
        break;
      }
  std::string outcome = run.phase() == host::JogRun::Phase::failed ? (run.fault_status() & dcu::kFaultLatched ? "fault" : "failed")
                        : jg.released                               ? "released"
                                                                    : "lapsed";
  json j{{"api", kStationApi}, {"move", jg.number}, {"kind", "jog"}, {"ended", true}, {"outcome", outcome}, {"what", jg.what},
         {"travelled", run.travelled()}, {"reach", run.reach()}, {"at_edge", run.at_edge()},
         {"last_renewal_tick", run.last_lease_tick()}, {"rest_tick", rest ? json(rest) : json(nullptr)},
         {"rest_after_last_renewal_s", rest ? json(double(rest - run.last_lease_tick()) / rate) : json(nullptr)},
         {"wall_s", host::steady_now() - jg.t0}};
  if (run.failure()) j["why"] = run.failure()->message;
  if (s.latest()) {
    Lengths lm{};
    for (int i = 0; i < 4; ++i) lm[i] = s.latest()->measured[i];
    j["lengths"] = lengths_json(lm);
    if (auto q = forward_kinematics(r_, lm)) j["pose"] = pose_json(*q);
  }
  if (log_) log_->move_end(jg.log_id, wall(), outcome, 0, 0, run.start_tick(), j.dump());
  event("jog", json{{"jog", jg.number}, {"outcome", outcome}});
  moves_[jg.number] = j;
  jog_.reset();
}

Answer Station::teach(const json& b) {
  only_fields(b, {"name"});
  if (!b.contains("name")) throw Refused(400, "value", "name: the point's name");
  const std::string name = point_name(b, "name");
  const auto st = state_now();
  if (!st) throw Refused(503, "link", st.error().message);
  if (st->status & dcu::kRunning) throw Refused(409, "state", "a program is running: teach at rest");
  Point p;
  for (int i = 0; i < 4; ++i) p.l[i] = st->measured_mean[i];
  auto q = forward_kinematics(r_, p.l);
  if (!q) throw Refused(409, "pose", "the measured lengths cannot be assembled: " + q.error().message);
  p.pose = *q;
  p.turntable = st->turntable;
  p.taught = wall();
  auto pts = load_points(a_.points);
  const bool replaced = pts.count(name) > 0;
  pts[name] = p;
  // written whole (a temporary file, synced, renamed) by a thread of its own while the link is kept
  // alive: a disk's fsync can take longer than the DCU's watchdog allows the loop
  auto done = std::async(std::launch::async, [path = a_.points, text = points_yaml(pts)] { return io::write_output(path, text); });
  d_->until([&] { return done.wait_for(std::chrono::seconds(0)) == std::future_status::ready; }, 60);
  if (auto wr = done.get(); !wr) throw Refused(500, "file", wr.error().message);
  event("teach", json{{"name", name}, {"lengths", lengths_json(p.l)}});
  return {200, json{{"api", kStationApi}, {"point", name}, {"replaced", replaced}, {"lengths", lengths_json(p.l)}, {"pose", pose_json(p.pose)},
                    {"turntable", p.turntable}, {"file", a_.points}}};
}

// --- control: one console commands, every console watches ------------------------------------------------
//
// A console (a browser's page) names itself with a session (X-Tripod-Session, and session= on its
// stream). It commands only while it holds control, which it takes explicitly (POST control) while its
// stream is open, and which it loses when another takes it or when its last stream closes. Hold and
// E-stop work from everyone, always. A client with no session (the command line's) commands while no
// console holds control.

json Station::control_json(const std::string& session) const {
  if (!control_) return nullptr;
  return {{"client", control_->client}, {"address", control_->address}, {"since_s", wall() - control_->since},
          {"yours", !session.empty() && session == control_->session}};
}

void Station::check_control(const std::string& session, const std::string& what) const {
  std::optional<std::pair<std::string, std::string>> holder;
  if (control_) holder = {control_->session, "'" + control_->client + "' (" + control_->address + ")"};
  if (auto r = api::check_control(holder, session, what)) throw *r;
}

Answer Station::control(const json& b, const std::string& session, const std::string& client, const std::string& address) {
  only_fields(b, {"take", "release"});
  const bool take = bool_field(b, "take"), release = bool_field(b, "release");
  if (take == release) throw Refused(400, "value", "give take: true or release: true");
  if (session.empty()) throw Refused(400, "value", "control is a console's: send its X-Tripod-Session");
  if (take) {
    auto it = streams_.find(session);
    if (it == streams_.end() || it->second <= 0)
      throw Refused(409, "control", "a console takes control while its stream is open (GET stream?session=...): control ends when it closes");
    json from = nullptr;
    if (control_ && control_->session != session) from = {{"client", control_->client}, {"address", control_->address}};
    if (jog_ && jog_->session != session) {  // (the jog was another's: let go)
      jog_->released = true;
      jog_->run->release();
    }
    control_ = Control{session, client, address, wall()};
    event("control", json{{"client", client}, {"address", address}, {"taken_from", from}});
  } else {
    if (!control_ || control_->session != session) throw Refused(409, "control", "this console does not hold control");
    control_.reset();
    event("control", json{{"client", nullptr}, {"released_by", client}});
  }
  return {200, json{{"api", kStationApi}, {"control", control_json(session)}}};
}

void Station::stream_opened(const std::string& session) {
  if (!session.empty()) ++streams_[session];
}

void Station::session_gone(const std::string& session) {
  if (session.empty()) return;
  auto it = streams_.find(session);
  if (it == streams_.end() || --it->second > 0) return;
  streams_.erase(it);
  if (jog_ && jog_->session == session) {  // a closed tab or a lost connection lets its jog go at once
    jog_->released = true;
    jog_->run->release();
  }
  if (control_ && control_->session == session) {
    event("control", json{{"client", nullptr}, {"released_by", control_->client}, {"why", "its console's stream closed"}});
    control_.reset();
  }
}

// --- the service area and the reports: computed on a thread of their own ------------------------------------

Answer Station::area(const std::string& path, const std::string& target) {
  auto cache = area_;
  const Robot& r = r_;
  if (path == "robot") {
    {
      std::lock_guard<std::mutex> lk(cache->m);
      if (!cache->robot_text.empty()) {
        Answer done;
        done.raw = cache->robot_text, done.type = "application/json";
        return done;
      }
    }
    Answer a;
    a.later = [cache, &r] {
      const VolumeResult vr = volume(r);
      const Mesh mesh = boundary_mesh(r, std::nullopt, 40);
      json v = json::array(), f = json::array();
      // (to a tenth of a millimetre: a drawing's precision, and a third of the bytes)
      auto tenth = [](double x) { return std::round(x * 1e4) / 1e4; };
      for (const auto& q : mesh.vertices) v.push_back(tenth(q.x())), v.push_back(tenth(q.y())), v.push_back(tenth(q.z()));
      for (const auto& t : mesh.triangles) f.push_back(t[0]), f.push_back(t[1]), f.push_back(t[2]);
      const json j{{"api", kStationApi}, {"robot", robot_json(r, vr)}, {"mesh", {{"v", v}, {"f", f}}}};
      Answer done;
      done.raw = j.dump() + "\n", done.type = "application/json";  // (written here, not on the station's loop)
      std::lock_guard<std::mutex> lk(cache->m);
      cache->robot_text = done.raw;
      return done;
    };
    return a;
  }
  // section?axis=z&value=0.2: the service area's section by that plane, over every tilt; values on a
  // 1 cm grid
  const std::string ax = api::query(target, "axis"), vs = api::query(target, "value");
  if (ax != "x" && ax != "y" && ax != "z") throw Refused(400, "value", "axis: x, y or z");
  char* end = nullptr;
  const double v = vs.empty() ? NAN : std::strtod(vs.c_str(), &end);
  if (vs.empty() || *end || !std::isfinite(v) || std::abs(v) > 10) throw Refused(400, "value", "value: the plane's coordinate [m], within 10");
  const double snapped = std::round(v * 100) / 100;
  const std::string key = ax + fmt(":%.2f", snapped);
  {
    std::lock_guard<std::mutex> lk(cache->m);
    if (auto it = cache->sections.find(key); it != cache->sections.end()) return {200, it->second};
  }
  Answer a;
  a.later = [cache, &r, key, axis = ax[0], snapped] {
    const Section sec = section(r, std::nullopt, axis, snapped, 160);
    json curves = json::array();
    for (const auto& c : sec.curves) {
      json x = json::array(), y = json::array(), z = json::array();
      for (const auto& q : c) x.push_back(q.x()), y.push_back(q.y()), z.push_back(q.z());
      curves.push_back({x, y, z});
    }
    json j{{"api", kStationApi}, {"axis", std::string(1, axis)}, {"value", snapped}, {"curves", curves}};
    std::lock_guard<std::mutex> lk(cache->m);
    if (cache->sections.size() >= 512) cache->sections.erase(cache->sections.begin());  // (bounded, whatever is asked)
    cache->sections[key] = j;
    return Answer{200, j};
  };
  return a;
}

// a finished move's visual report, made from the log by `tripod report --from-log` in a process of its own
Answer Station::report(int n) {
  auto it = moves_.find(n);
  if (it == moves_.end()) throw Refused(404, "move", "no move " + std::to_string(n) + " (the last 64 are kept)");
  if (!it->second.value("ended", false)) throw Refused(409, "state", "move " + std::to_string(n) + " has not ended");
  if (it->second.value("kind", std::string()) == "jog") throw Refused(404, "move", "a jog has no report");
  if (!log_) throw Refused(404, "move", "the station keeps no log");
  log_->commit();
  Answer a;
  a.later = [exe = self_exe, config = config, log = log_->path(), n] {
    char dir[] = "/tmp/tripod-report-XXXXXX";
    if (!::mkdtemp(dir)) return error(500, "file", "report: no temporary folder");
    const std::string out = std::string(dir) + "/report.html", err = std::string(dir) + "/err.txt";
    std::string why;
    for (int attempt = 0; attempt < 4; ++attempt) {  // (the log's writer commits four times a second)
      if (attempt) std::this_thread::sleep_for(std::chrono::milliseconds(300));
      std::vector<std::string> args{exe, "--config", config, "report", "--from-log", log, "--move", std::to_string(n), "--out", out};
      std::vector<char*> argv;
      for (auto& x : args) argv.push_back(x.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
      posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      pid_t pid = 0;
      const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      int status = 0;
      if (rc == 0) ::waitpid(pid, &status, 0);
      if (rc == 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        std::ifstream in(out, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        std::filesystem::remove_all(dir);
        Answer page;
        page.raw = ss.str(), page.type = "text/html; charset=utf-8", page.attachment = "tripod-move-" + std::to_string(n) + ".html";
        return page;
      }
      std::ifstream e(err);
      std::getline(e, why);
    }
    std::filesystem::remove_all(dir);
    return error(500, "file", "report: " + (why.empty() ? std::string("tripod report failed") : printable(why)));
  };
  return a;
}

Answer Station::points() {
  const auto pts = load_points(a_.points);
  json l = json::array();
  for (const auto& [name, p] : pts) {
    json e{{"name", name}, {"lengths", lengths_json(p.l)}, {"turntable", p.turntable}, {"taught", p.taught}};
    if (auto q = forward_kinematics(r_, p.l)) e["pose"] = pose_json(*q);
    l.push_back(e);
  }
  return {200, json{{"api", kStationApi}, {"file", a_.points}, {"points", l}}};
}

Answer Station::move_info(int n) {
  auto it = moves_.find(n);
  if (it == moves_.end()) throw Refused(404, "move", "no move " + std::to_string(n) + " (the last 64 are kept; the log has them all)");
  json j = it->second;
  if (move_ && move_->number == n) {
    auto& run = *move_->run;
    const auto& s = d_->session();
    j["phase"] = int(run.phase());
    j["progress"] = 0.0;
    // (the clock of this move's program: until it starts the DCU's clock is the last one's)
    if (s.latest() && s.latest()->program == move_->program && run.first_sample() && s.latest()->seq >= run.first_sample()) {
      const double rate = s.welcome().rate_hz ? s.welcome().rate_hz : 1000;
      const double tc = double(s.latest()->clock) / dcu::kClockUnit / rate;
      j["progress"] = std::clamp(tc / std::max(1e-9, move_->total()), 0.0, 1.0);
      j["clock"] = tc;
    }
  }
  return {200, j};
}

namespace {
const char* method_name(int m) {
  return m == dcu::kHomeSwitchPositive ? "switch_positive" : m == dcu::kHomeSwitchNegative ? "switch_negative" : "current";
}
using dcu::homing_of;
}  // namespace

json Station::homing_json() const {
  const uint32_t st = status_word();
  const tripod::DcuSettings& d = r_.spec.dcu;
  json j{{"turntable", dcu::homing_name(homing_of(st))}, {"required", d.home_required && d.epos}, {"method", method_name(d.home_method)}};
  if (home_) j["current"] = {{"home", home_->number}, {"client", home_->client}, {"method", home_->method}, {"for_s", host::steady_now() - home_->t0}};
  else j["current"] = nullptr;
  j["last"] = last_home_.is_null() ? json(nullptr) : last_home_;
  return j;
}

Answer Station::seek(const json& b, const std::string& client) {
  only_fields(b, {"rod", "duty", "to", "timeout_s"});
  for (const char* k : {"rod", "duty", "to", "timeout_s"})
    if (!b.contains(k)) throw Refused(400, "value", std::string("seek: ") + k + " missing (rod 1..4, duty: signed, > 0 extends, to: end|inside, timeout_s)");
  const int rod = int(number_field(b, "rod", 1, 4));
  if (b["rod"].get<double>() != rod) throw Refused(400, "value", "rod: 1, 2, 3 or 4");
  const double duty = number_field(b, "duty", -dcu::kSeekDutyMax, dcu::kSeekDutyMax);
  if (duty == 0) throw Refused(400, "value", "duty: not 0 (its sign is the direction)");
  if (!b["to"].is_string() || (b["to"] != "end" && b["to"] != "inside")) throw Refused(400, "value", "to: end or inside");
  const double rate = r_.spec.dcu.rate_hz;
  const double timeout = number_field(b, "timeout_s", 1 / rate, dcu::kSeekTicksMax / rate);
  if (!d_ || !d_->ready()) throw Refused(503, "link", "no session with the DCU");
  if (move_ || jog_ || program_ || home_) throw Refused(409, "busy", "a move, jog, program or homing is under way: stop it first");
  const uint16_t kt = uint16_t(rod | (b["to"] == "inside" ? dcu::kSeekInside : 0));
  const auto r = d_->call(dcu::Op::seek, uint32_t(std::lround(timeout * rate)), kt, float(duty), 2);
  if (!r) throw Refused(503, "link", "the DCU did not answer seek");
  const auto res = r->result();
  if (r->type == w::kAck && r->ack.tick >= ack_tick_) ack_tick_ = r->ack.tick, ack_status_ = r->ack.status;
  event("seek", json{{"client", client}, {"rod", rod}, {"duty", duty}, {"to", b["to"]}, {"result", dcu::result_name(res)}});
  if (res != dcu::Result::ok) throw Refused(409, dcu::result_name(res), std::string("the DCU refused SEEK: ") + dcu::result_name(res));
  seek_rod_ = rod;
  return {200, json{{"api", kStationApi}, {"command", "seek"}, {"result", "ok"}, {"rod", rod}, {"tick", r->ack.tick}}};
}

Answer Station::home(const json& b, const std::string& client) {
  only_fields(b, {"turntable"});
  if (!(b.contains("turntable") && b["turntable"] == true)) throw Refused(400, "value", "home: {\"turntable\": true} (the turntable is the one axis that homes)");
  if (!d_ || !d_->ready()) throw Refused(503, "link", "no session with the DCU");
  if (move_ || jog_ || program_) throw Refused(409, "busy", "a move, jog or program is under way: stop it first");
  if (home_) throw Refused(409, "busy", "a homing is under way (home " + std::to_string(home_->number) + ")");
  const tripod::DcuSettings& d = r_.spec.dcu;
  if (!d.epos) throw Refused(409, "state", "the robot file's turntable has no EPOS (dcu.epos.enabled: false): nothing to home");
  const double ticks = std::round(d.home_timeout * d.rate_hz);
  const auto r = d_->call(dcu::Op::home, uint32_t(ticks), uint16_t(d.home_method), float(d.home_offset), 2);
  if (!r) throw Refused(503, "link", "the DCU did not answer home");
  const auto res = r->result();
  if (r->type == w::kAck && r->ack.tick >= ack_tick_) ack_tick_ = r->ack.tick, ack_status_ = r->ack.status;
  event("home", json{{"client", client}, {"result", dcu::result_name(res)}, {"method", method_name(d.home_method)}});
  if (res != dcu::Result::ok) {
    const std::string why = res == dcu::Result::fault ? "a fault is latched or the turntable's controller reports one: clear it first"
                          : res == dcu::Result::state ? "the DCU cannot home now (a program runs, a homing is under way, or it has no turntable controller)"
                          : res == dcu::Result::value ? "the DCU refused the homing's values (a switch method needs the record's homing speeds)"
                          : res == dcu::Result::range ? "dcu.homing.offset is outside the DCU's turntable range"
                                                      : std::string("the DCU refused HOME: ") + dcu::result_name(res);
    throw Refused(409, dcu::result_name(res), why);
  }
  home_ = HomeRun{++homes_, client, method_name(d.home_method), host::steady_now(), d.home_timeout, r->ack.tick};
  return {200, json{{"api", kStationApi}, {"command", "home"}, {"result", "ok"}, {"home", home_->number}, {"method", home_->method},
                    {"timeout_s", d.home_timeout}, {"note", "the turntable homes; status's homing shows how it ends"}}};
}

void Station::finish_home() {
  const auto& s = d_->session();
  const auto& tl = s.latest();
  if (!tl || tl->tick <= home_->tick) return;  // (no sample after its ACK yet)
  const dcu::Homing h = homing_of(tl->status);
  if (h == dcu::Homing::homing) return;
  const double took = double(tl->tick - home_->tick) / r_.spec.dcu.rate_hz;
  std::string why;
  if (h == dcu::Homing::homed) why = "homed: the turntable's zero is set";
  else if (h == dcu::Homing::timed_out) why = fmt("not homed within %g s (dcu.homing.timeout)%s", home_->timeout_s,
                                                 home_->method == "current" ? "" : ": the home switch was never found");
  else if (h == dcu::Homing::error) why = "the EPOS reported a homing error";
  else if (h == dcu::Homing::aborted) why = tl->status & dcu::kFaultLatched ? "aborted by a fault (" + fault_names(tl->status) + ")" : "aborted (a stop, a release, or the EPOS refused it)";
  else why = std::string("ended ") + dcu::homing_name(h);
  last_home_ = json{{"home", home_->number}, {"client", home_->client}, {"method", home_->method}, {"outcome", dcu::homing_name(h)},
                    {"why", why}, {"took_s", took}, {"turntable", tl->turntable}};
  event("home", json{{"home", home_->number}, {"outcome", dcu::homing_name(h)}, {"why", why}, {"took_s", took}});
  home_.reset();
}

Answer Station::status(const std::string& session) {
  json j{{"api", kStationApi}};
  j["control"] = control_json(session);
  const bool ready = d_ && d_->ready();
  const host::Session* s = d_ && d_->has_session() ? &d_->session() : nullptr;
  const uint32_t st = status_word();
  const Words wd = words_of(ready, link_why_, st, move_ != nullptr, jog_ != nullptr, program_ && program_->held && !move_);
  j["state"] = {{"word", wd.state}, {"meaning", wd.meaning}, {"way_out", wd.way_out}};
  j["status"] = st;
  j["status_words"] = host::status_words(st);
  j["fault"] = st & dcu::kFaultLatched ? json(fault_names(st)) : json(nullptr);
  json ranges = json::array();
  for (int i = 0; i < 4; ++i) ranges.push_back(json::array({r_.spec.length[i].min, r_.spec.length[i].max}));
  j["ranges"] = ranges;
  if (s && s->latest()) {
    const auto& tl = *s->latest();
    Lengths lm{};
    for (int i = 0; i < 4; ++i) lm[i] = tl.measured[i];
    j["lengths"] = lengths_json(lm);
    auto q = forward_kinematics(r_, lm);
    j["pose"] = q ? pose_json(*q) : json(nullptr);
    j["tilt"] = q ? json(q->phi) : json(nullptr);
    j["turntable"] = tl.turntable;
    j["moves_completed"] = tl.moves;
    j["sample"] = tl.seq;
    j["tick"] = tl.tick;
  } else {
    j["lengths"] = j["pose"] = j["tilt"] = j["turntable"] = j["tick"] = nullptr;
  }
  if (move_) {
    json mv = move_info(move_->number).body;
    if (s && s->latest()) {
      Lengths lm{};
      for (int i = 0; i < 4; ++i) lm[i] = s->latest()->measured[i];
      if (auto q = forward_kinematics(r_, lm)) mv["contour_error"] = move_->meter->distance(q->p_OM, mv.value("clock", 0.0));
    }
    j["move"] = mv;
  } else {
    j["move"] = nullptr;
  }
  j["program"] = program_ ? program_info().body : json(nullptr);
  j["last_program"] = last_program_.is_null() ? json(nullptr) : last_program_;
  if (jog_) {
    j["jog"] = {{"jog", jog_->number}, {"what", jog_->what}, {"client", jog_->client}, {"travelled", jog_->run->travelled()},
                {"reach", jog_->run->reach()}, {"at_edge", jog_->run->at_edge()}, {"speed", jog_->run->speed()}};
  } else {
    j["jog"] = nullptr;
  }
  j["last_move"] = moves_.empty() ? json(nullptr) : moves_.rbegin()->second;
  j["homing"] = homing_json();
  {
    const auto sk = dcu::seek_of(st);
    j["seek"] = {{"state", dcu::seek_name(sk)}, {"rod", seek_rod_ ? json(seek_rod_) : json(nullptr)}};
  }
  if (robot_hex_.empty()) robot_hex_ = host::hex(host::robot_hash(r_.spec).data(), 32);
  j["robot_hash"] = robot_hex_;
  json link{{"ready", ready}, {"why", link_why_.empty() ? json(nullptr) : json(link_why_)}, {"dcu", a_.link.dcu}};
  if (s) {
    const uint64_t expected = s->latest() && first_seq_ ? uint64_t(s->latest()->seq - first_seq_ + 1) : 0;
    const uint64_t have = fresh_ + resent_;
    link["samples"] = {{"expected", expected}, {"received", fresh_}, {"recovered", resent_},
                       {"missing", expected > have ? expected - have : 0}};
    link["loss"] = expected ? double(expected > fresh_ ? expected - fresh_ : 0) / double(expected) : 0.0;
    link["round_trip_s"] = rtt_ >= 0 ? json(rtt_) : json(nullptr);
    link["pace"] = s->pace() ? json(*s->pace()) : json(nullptr);
    link["speed"] = s->welcome().speed;
    link["firmware"] = s->welcome().firmware;
    const auto& c = s->counters();
    link["frames"] = {{"sent", c.sent}, {"accepted", c.accepted}, {"retransmitted", c.retransmitted},
                      {"refused", {{"crc", c.crc}, {"mac", c.mac}, {"replay", c.replay}, {"malformed", c.malformed}}}};
  }
  j["link"] = link;
  json cl = json::array();
  const double now = wall();
  for (const auto& [name, c] : clients_)
    if (now - c.last < 30) cl.push_back({{"name", name}, {"address", c.address}, {"last_seen_s", now - c.last}, {"requests", c.requests}});
  j["clients"] = cl;
  j["watchers"] = watchers;
  j["station"] = {{"url", url}, {"pid", getpid()}, {"log", log_ ? json(log_->path()) : json(nullptr)}, {"points", a_.points},
                  {"loop_max_gap_s", max_gap_}};
  return {200, j};
}

Answer Station::handle(const std::string& method, const std::string& target, const std::string& body, const std::string& client,
                       const std::string& address, const std::string& session) {
  auto& c = clients_[client];
  c.last = wall(), ++c.requests, c.address = address;
  // (clients not seen for ten minutes are forgotten: every tripod command is a client of its own)
  if (clients_.size() > 64)
    for (auto it = clients_.begin(); it != clients_.end();) it = c.last - it->second.last > 600 ? clients_.erase(it) : std::next(it);
  Answer a;
  try {
    const std::string p = api::api_path(target);
    if (method != "GET" && method != "POST") throw Refused(405, "method", "only GET and POST");
    const json b = api::parse_body(method, body);
    auto want = [&](const char* m) {
      if (method != m) throw Refused(405, "method", std::string("use ") + m + " for " + p);
    };
    auto no_fields = [&] { only_fields(b, {}); };
    // (a console commands only while it holds control; hold and estop are everyone's)
    auto commands = [&](const char* what) { check_control(session, what); };
    if (p == "status") want("GET"), a = status(session);
    else if (p == "version") want("GET"), a = {200, json{{"api", kStationApi}, {"tripod", TRIPOD_VERSION}}};
    else if (p == "move") {
      want("POST");
      const bool go_too = b.is_object() && b.contains("go") && b["go"] == true;
      if (go_too) commands("run a move");
      a = preview_later(b, go_too, client);
      if (!a.later && go_too && a.body.value("feasible", false)) {
        Answer g = go(json{{"preview", a.body["preview"]}}, client);
        a.body["started"] = true;
        a.body["move"] = g.body["move"];
        if (g.body.contains("retarget")) a.body["taken"] = g.body;  // (planned again from a little later: its T and start)
      }
    } else if (p == "go") want("POST"), commands("run a move"), a = go(b, client);
    else if (p == "hold" || p == "estop") want("POST"), no_fields(), a = verb(p, client);
    else if (p == "resume" || p == "stop" || p == "clear") want("POST"), no_fields(), commands(p.c_str()), a = verb(p, client);
    else if (p == "teach") want("POST"), commands("teach"), a = teach(b);
    else if (p == "jog") want("POST"), commands("jog"), a = jog(b, client, session);
    else if (p == "home") want("POST"), commands("home"), a = home(b, client);
    else if (p == "seek") want("POST"), commands("seek"), a = seek(b, client);
    else if (p == "program") {
      if (method == "POST") commands("run a program");
      a = method == "POST" ? program(b, client) : program_info();
    } else if (p == "control") want("POST"), a = control(b, session, client, address);
    else if (p == "robot" || p == "section") want("GET"), a = area(p, target);
    else if (p == "jog/alive") want("POST"), a = jog_alive(b, false);
    else if (p == "jog/end") want("POST"), a = jog_alive(b, true);
    else if (p == "points") want("GET"), a = points();
    else if (p.rfind("moves/", 0) == 0) {
      want("GET");
      const std::string n = p.substr(6);
      if (n.size() > 7 && n.compare(n.size() - 7, 7, "/report") == 0) {
        const std::string k = n.substr(0, n.size() - 7);
        if (k.empty() || k.size() > 9 || k.find_first_not_of("0123456789") != std::string::npos) throw Refused(404, "move", "moves/N/report: N a move's number");
        a = report(std::stoi(k));
      } else {
        if (n.empty() || n.size() > 9 || n.find_first_not_of("0123456789") != std::string::npos) throw Refused(404, "move", "moves/N: N a move's number");
        a = move_info(std::stoi(n));
      }
    } else throw Refused(404, "path", "no such path: " + printable(p));
  } catch (const Refused& e) {
    a = error(e.code, e.word, e.what(), e.extra);
  } catch (const RunError& e) {
    a = error(500, "file", e.what());
  }
  if (a.then) {
    // (answered on the loop once its work is done: its errors caught, and logged then)
    auto then = std::move(a.then);
    a.then = [this, then = std::move(then), method, target, body, client](Answer w) {
      Answer r;
      try {
        r = then(std::move(w));
      } catch (const Refused& e) {
        r = error(e.code, e.word, e.what(), e.extra);
      } catch (const RunError& e) {
        r = error(500, "file", e.what());
      }
      if (log_ && method == "POST")
        log_->command(wall(), client, method + " " + target.substr(0, 256), body.substr(0, 4096), r.code, r.body.dump().substr(0, 4096));
      return r;
    };
    return a;
  }
  if (log_ && method == "POST")
    log_->command(wall(), client, method + " " + target.substr(0, 256), body.substr(0, 4096), a.code, a.body.dump().substr(0, 4096));
  return a;
}

void Station::shut_down() {
  down_ = true;  // (an answer still being computed starts nothing now)
  if (!d_ || !d_->ready()) return;
  if (jog_) {
    jog_->released = true;
    jog_->run->release();
    const double end = host::steady_now() + 5;
    while (jog_ && host::steady_now() < end) pass();
  }
  if (program_) program_->stop_asked = true;
  if (move_) {
    move_->stopped_by = "station (signal)";
    move_->run->stop();
    const double end = host::steady_now() + 10;
    while (move_ && host::steady_now() < end) pass();
  }
  if (d_->ready()) {
    const auto& s = d_->session();
    if (!(s.latest() && (s.latest()->status & (dcu::kFaultLatched | dcu::kRunning)))) d_->call(dcu::Op::release, 0, 0, 0, 2);
  }
  event("station", json{{"state", "stopped"}});
  if (log_) log_->commit();
}

// --- the HTTP and WebSocket side -------------------------------------------------------------------------

struct ServerConfig {
  api::Gate gate;  // the token, the station's origin, the Host headers accepted
  int max_connections = 512;
};

class WsConn;

class Server {
 public:
  Server(net::io_context& ioc, tcp::endpoint ep, Station& st, ServerConfig cfg) : ioc_(ioc), acc_(ioc), st_(st), cfg_(std::move(cfg)) {
    acc_.open(ep.protocol());
    acc_.set_option(net::socket_base::reuse_address(true));
    acc_.bind(ep);
    acc_.listen(net::socket_base::max_listen_connections);
    st_.broadcast = [this](const std::string& m) { send_all(m); };
  }
  uint16_t port() const { return acc_.local_endpoint().port(); }
  void accept();
  Station& station() { return st_; }
  const ServerConfig& cfg() const { return cfg_; }
  int connections = 0;
  std::set<std::shared_ptr<WsConn>> ws;
  void send_all(const std::string& m);
  net::io_context& ioc() { return ioc_; }
  int jobs = 0;  // answers being computed on threads of their own (at most 2 at once)
  //! The console's files (share/tripod/console), read once.
  const std::string* console_file(const std::string& name, std::string& why);

 private:
  net::io_context& ioc_;
  tcp::acceptor acc_;
  net::steady_timer retry_{ioc_};
  Station& st_;
  ServerConfig cfg_;
  std::map<std::string, std::string> files_;
};

std::string console_dir() {
  if (const char* e = std::getenv("TRIPOD_CONSOLE_ASSETS"); e && *e) return e;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) return (exe.parent_path().parent_path() / "share" / "tripod" / "console").string();
  return "share/tripod/console";
}

const std::string* Server::console_file(const std::string& name, std::string& why) {
  if (auto it = files_.find(name); it != files_.end()) return &it->second;
  const std::string path = console_dir() + "/" + name;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why = "the console is not built (" + path + " is missing): scripts/build.sh";
    return nullptr;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return &(files_[name] = ss.str());
}

std::string header(const http::request<http::string_body>& req, http::field f) {
  auto it = req.find(f);
  return it == req.end() ? std::string() : std::string(it->value());
}

api::Head head_of(const http::request<http::string_body>& req, bool upgrade) {
  api::Head h;
  h.method = std::string(req.method_string());
  h.target = std::string(req.target());
  h.host = header(req, http::field::host);
  h.origin = header(req, http::field::origin);
  h.authorization = header(req, http::field::authorization);
  h.content_type = header(req, http::field::content_type);
  h.user_agent = header(req, http::field::user_agent);
  auto it = req.find("X-Tripod-Client");
  h.client = api::client_name(it == req.end() ? std::string() : std::string(it->value()), h.user_agent);
  auto se = req.find("X-Tripod-Session");
  h.session = upgrade ? api::query(h.target, "session") : se == req.end() ? std::string() : std::string(se->value());
  h.upgrade = upgrade;
  h.has_body = !req.body().empty();
  return h;
}

// the checks every request passes before it is handled: the Host, the Origin, the token
std::optional<Answer> gate(const Server& srv, const api::Head& h) {
  if (auto r = api::check(srv.cfg().gate, h)) return Answer{r->code, api::error_body(*r)};
  return std::nullopt;
}

http::response<http::string_body> make_response(const Answer& a, unsigned version, bool keep) {
  http::response<http::string_body> res{static_cast<http::status>(a.code), version};
  res.set(http::field::server, "tripod-station");
  res.set(http::field::content_type, a.type.empty() ? "application/json" : a.type);
  res.set(http::field::cache_control, "no-store");
  res.set("X-Content-Type-Options", "nosniff");
  // (a report is a page of its own, with its script inline: saved, never shown from the station's origin)
  res.set("Content-Security-Policy", a.attachment.empty() ? "default-src 'none'" : "default-src 'none'; sandbox");
  if (!a.attachment.empty()) res.set(http::field::content_disposition, "attachment; filename=\"" + a.attachment + "\"");
  res.keep_alive(keep);
  res.body() = a.type.empty() ? a.body.dump() + "\n" : a.raw;
  res.prepare_payload();
  return res;
}

// the console's own files: the page, its script and its style. Its policy lets in only scripts and
// styles from the station itself and a connection back to it (no inline or remote script)
http::response<http::string_body> console_response(const std::string& file, const std::string& type, const std::string& host,
                                                   unsigned version, bool keep) {
  http::response<http::string_body> res{http::status::ok, version};
  res.set(http::field::server, "tripod-station");
  res.set(http::field::content_type, type);
  res.set(http::field::cache_control, "no-store");
  res.set("X-Content-Type-Options", "nosniff");
  res.set("X-Frame-Options", "DENY");
  res.set("Referrer-Policy", "no-referrer");
  res.set("Content-Security-Policy", "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self' ws://" +
                                         host + "; worker-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'");
  res.keep_alive(keep);
  res.body() = file;
  res.prepare_payload();
  return res;
}

class WsConn : public std::enable_shared_from_this<WsConn> {
 public:
  WsConn(tcp::socket&& s, Server& srv, std::string session) : ws_(std::move(s)), srv_(srv), session_(std::move(session)) {}
  void start(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(4096);
    req_ = std::move(req);
    ws_.async_accept(req_, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->srv_.ws.insert(self);
      ++self->srv_.station().watchers;
      self->srv_.station().stream_opened(self->session_);
      self->opened_ = true;
      self->send(json{{"type", "hello"}, {"api", kStationApi}}.dump());
      self->read();
    });
  }
  void send(const std::string& m) {
    if (closed_) return;
    if (q_.size() >= 512) {  // a watcher that does not read: dropped, not waited for
      close();
      return;
    }
    q_.push_back(m);
    if (!writing_) write();
  }

 private:
  void close() {
    if (closed_) return;
    closed_ = true;
    if (srv_.ws.erase(shared_from_this())) --srv_.station().watchers;
    if (opened_) srv_.station().session_gone(session_);
    beast::error_code ec;
    beast::get_lowest_layer(ws_).close();
  }
  void read() {
    ws_.async_read(rbuf_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return self->close();
      self->rbuf_.consume(self->rbuf_.size());  // (clients' messages are not commands: the HTTP side takes those)
      self->read();
    });
  }
  void write() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(q_.front()), [self = shared_from_this()](beast::error_code ec, size_t) {
      self->q_.pop_front();
      if (ec) return self->close();
      if (!self->q_.empty()) self->write();
      else self->writing_ = false;
    });
  }
  websocket::stream<beast::tcp_stream> ws_;
  Server& srv_;
  http::request<http::string_body> req_;
  beast::flat_buffer rbuf_;
  std::deque<std::string> q_;
  bool writing_ = false, closed_ = false, opened_ = false;
  std::string session_;
};

void Server::send_all(const std::string& m) {
  auto copy = ws;
  for (const auto& c : copy) c->send(m);
}

class HttpConn : public std::enable_shared_from_this<HttpConn> {
 public:
  HttpConn(tcp::socket&& s, Server& srv) : stream_(std::move(s)), srv_(srv) {
    ++srv_.connections;
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    address_ = ec ? "?" : ep.address().to_string();
  }
  ~HttpConn() { --srv_.connections; }
  void read() {
    parser_.emplace();
    parser_->header_limit(8 * 1024);
    parser_->body_limit(64 * 1024);
    stream_.expires_after(std::chrono::seconds(10));
    http::async_read(stream_, buf_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::eof || ec == net::error::connection_reset ||
        ec == net::error::operation_aborted) {
      beast::error_code e2;
      stream_.socket().shutdown(tcp::socket::shutdown_both, e2);
      return;
    }
    if (ec) {
      const bool big = ec == http::error::body_limit || ec == http::error::buffer_overflow;
      const bool head = ec == http::error::header_limit;
      reply(big ? error(413, "size", "the request is larger than 64 KiB") : head ? error(431, "size", "the headers are larger than 8 KiB")
                                                                             : error(400, "http", "not an HTTP request"),
            11, false);
      return;
    }
    auto req = parser_->release();
    const bool upgrade = websocket::is_upgrade(req);
    api::Head h = head_of(req, upgrade);
    const std::string target(req.target());
    const std::string path = target.substr(0, target.find('?'));
    if (!upgrade && (path == "/" || path == "/console" || path.rfind("/console/", 0) == 0)) return console(req, h, path);
    if (auto refused = gate(srv_, h)) {
      reply(*refused, req.version(), false);
      return;
    }
    try {
      h.session = api::session_id(h.session);
    } catch (const Refused& e) {
      reply(Answer{e.code, api::error_body(e)}, req.version(), false);
      return;
    }
    if (upgrade) {
      if (path != "/api/v1/stream") {
        reply(error(404, "path", "the WebSocket is /api/v1/stream"), req.version(), false);
        return;
      }
      stream_.expires_never();
      std::make_shared<WsConn>(stream_.release_socket(), srv_, h.session)->start(std::move(req));
      return;
    }
    Answer a = srv_.station().handle(h.method, target, req.body(), h.client, address_, h.session);
    if (a.later) return later(std::move(a.later), std::move(a.then), req.version(), req.keep_alive());
    reply(a, req.version(), req.keep_alive());
  }
  // the console's files: the Host and Origin rules, no token (docs/station.md, "The console")
  void console(const http::request<http::string_body>& req, const api::Head& h, const std::string& path) {
    if (auto r = api::check(srv_.cfg().gate, h, false)) return reply(Answer{r->code, api::error_body(*r)}, req.version(), false);
    if (h.method != "GET") return reply(error(405, "method", "the console's files: GET"), req.version(), false);
    if (path == "/" || path == "/console") {
      res_ = {http::status::found, req.version()};
      res_.set(http::field::location, "/console/");
      res_.set(http::field::cache_control, "no-store");
      res_.keep_alive(req.keep_alive());
      res_.prepare_payload();
      return write(req.keep_alive());
    }
    static const std::map<std::string, std::pair<std::string, std::string>> files{
        {"/console/", {"index.html", "text/html; charset=utf-8"}},
        {"/console/index.html", {"index.html", "text/html; charset=utf-8"}},
        {"/console/console.js", {"console.js", "text/javascript; charset=utf-8"}},
        {"/console/console.css", {"console.css", "text/css; charset=utf-8"}},
        {"/console/jog-worker.js", {"jog-worker.js", "text/javascript; charset=utf-8"}}};
    auto it = files.find(path);
    if (it == files.end()) return reply(error(404, "path", "no such file of the console"), req.version(), false);
    std::string why;
    const std::string* f = srv_.console_file(it->second.first, why);
    if (!f) return reply(error(500, "file", why), req.version(), false);
    res_ = console_response(*f, it->second.second, h.host, req.version(), req.keep_alive());
    write(req.keep_alive());
  }
  // an answer computed on a thread of its own, sent from the loop's thread when it is done
  void later(std::function<Answer()> work, std::function<Answer(Answer)> then, unsigned version, bool keep) {
    if (srv_.jobs >= 2) return reply(error(503, "busy", "two answers are being computed: ask again in a moment"), version, false);
    ++srv_.jobs;
    std::thread([work = std::move(work), then = std::move(then), self = shared_from_this(), version, keep] {
      // below the station's loop: never SCHED_FIFO (a station under --realtime would otherwise share its
      // priority with this work, and two of them hold both processors), and nice 10; so are the
      // processes it starts
      sched_param none{};
      pthread_setschedparam(pthread_self(), SCHED_OTHER, &none);
      setpriority(PRIO_PROCESS, pid_t(syscall(SYS_gettid)), 10);
      Answer a;
      try {
        a = work();
      } catch (const std::exception& e) {
        a = error(500, "file", e.what());
      }
      net::post(self->srv_.ioc(), [self, a = std::move(a), then, version, keep]() mutable {
        --self->srv_.jobs;
        if (then) a = then(std::move(a));
        self->reply(a, version, keep);
      });
    }).detach();
  }
  void reply(const Answer& a, unsigned version, bool keep) {
    res_ = make_response(a, version, keep);
    write(keep);
  }
  void write(bool keep) {
    http::async_write(stream_, res_, [self = shared_from_this(), keep](beast::error_code ec, size_t) {
      if (!ec && keep) return self->read();
      beast::error_code e2;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, e2);
    });
  }
  beast::tcp_stream stream_;
  Server& srv_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::response<http::string_body> res_;
  std::string address_;
};

void Server::accept() {
  acc_.async_accept([this](beast::error_code ec, tcp::socket s) {
    if (!ec) {
      if (connections >= cfg_.max_connections) {
        // too many at once: a short answer, and closed
        const std::string m = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: 62\r\n\r\n"
                              "{\"api\":1,\"code\":\"busy\",\"error\":\"too many connections at once\"}";
        beast::error_code e2;
        s.non_blocking(true, e2);
        s.write_some(net::buffer(m), e2);
        s.close(e2);
      } else {
        // (no Nagle: a telemetry message of a few hundred bytes goes at once, not 40 ms later with the next ACK)
        beast::error_code e2;
        s.set_option(tcp::no_delay(true), e2);
        std::make_shared<HttpConn>(std::move(s), *this)->read();
      }
    }
    if (ec == net::error::operation_aborted) return;
    if (ec) {
      // out of descriptors (or another refusal of the system's): try again shortly, not at once
      retry_.expires_after(std::chrono::milliseconds(50));
      retry_.async_wait([this](beast::error_code e) {
        if (!e) accept();
      });
      return;
    }
    accept();
  });
}

// http://HOST:PORT
bool parse_listen(const std::string& url, std::string& host, uint16_t& port) {
  if (url.rfind("http://", 0) != 0) return false;
  const std::string hp = url.substr(7);
  const auto c = hp.rfind(':');
  if (c == std::string::npos || c == 0 || c + 1 >= hp.size() || hp.size() - c - 1 > 5) return false;
  for (size_t i = c + 1; i < hp.size(); ++i)
    if (hp[i] < '0' || hp[i] > '9') return false;
  const long p = std::stol(hp.substr(c + 1));
  if (p < 0 || p > 65535) return false;
  host = hp.substr(0, c);
  port = uint16_t(p);
  return true;
}

}  // namespace

namespace {

// --listen http://HOST:PORT: a loopback address, or another with --allow-remote and --token-file
struct Listen {
  std::string host;
  uint16_t port = 0;
  net::ip::address addr;
};

Listen parse_station_listen(const StationArgs& a) {
  Listen l;
  if (!parse_listen(a.listen, l.host, l.port)) throw UsageError("--listen: expected http://HOST:PORT, got '" + a.listen + "'");
  boost::system::error_code aec;
  l.addr = net::ip::make_address(l.host == "localhost" ? "127.0.0.1" : l.host, aec);
  if (aec) throw UsageError("--listen: '" + l.host + "' is not an IP address");
  if (!l.addr.is_loopback()) {
    if (!a.allow_remote) throw UsageError("--listen " + a.listen + ": not a loopback address; a station others can reach needs --allow-remote");
    if (a.token_file.empty()) throw UsageError("--allow-remote needs --token-file FILE (where the clients' token is written)");
  }
  return l;
}

// the log: a new file for this run in --log's folder, with what it is of
std::unique_ptr<host::StationLog> open_station_log(const Globals& g, const StationArgs& a, const Robot& r, std::string& log_path) {
  if (!std::filesystem::is_directory(a.log_dir)) throw UsageError("--log: " + a.log_dir + " is not a folder");
  char stamp[32];
  const std::time_t now_t = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::gmtime(&now_t));
  std::unique_ptr<host::StationLog> log;
  for (int k = 0; k < 100 && !log; ++k) {
    log_path = a.log_dir + "/station-" + stamp + (k ? "-" + std::to_string(k) : "") + ".sqlite";
    if (std::filesystem::exists(log_path)) continue;
    auto l = host::StationLog::create(log_path);
    if (!l) throw RunError("--log: " + l.error().message);
    log = std::move(l.value());
  }
  if (!log) throw RunError("--log: no free name in " + a.log_dir);
  log->meta("dcu", a.link.dcu);
  log->meta("robot", host::hex(host::robot_hash(r.spec).data(), 32));
  log->meta("config", g.config);
  log->meta("started", std::to_string(wall()));
  log->meta("tripod", TRIPOD_VERSION);
  return log;
}

// the loop until a signal or --exit-after: it waits on whatever comes first, a frame from the DCU or
// a client (at most a millisecond), so that neither waits for the other
void serve_station(net::io_context& ioc, Station& st, double exit_after) {
  net::posix::stream_descriptor dcu_fd(ioc);
  bool armed = false;
  uint64_t generation = 0;
  auto unwatch = [&] {
    if (dcu_fd.is_open()) {
      boost::system::error_code e;
      dcu_fd.cancel(e);
      dcu_fd.release();
    }
    armed = false;
    ++generation;
  };
  st.on_relink = unwatch;
  const double t0 = host::steady_now();
  while (!g_stop) {
    if (exit_after > 0 && host::steady_now() - t0 >= exit_after) break;
    if (!dcu_fd.is_open() && st.link_fd() >= 0) {
      boost::system::error_code e;
      dcu_fd.assign(st.link_fd(), e);
    }
    if (dcu_fd.is_open() && !armed) {
      armed = true;
      dcu_fd.async_wait(net::posix::descriptor_base::wait_read, [&, g = generation](const boost::system::error_code&) {
        if (g == generation) armed = false;
      });
    }
    ioc.run_one_for(std::chrono::milliseconds(1));
    // the clients' handlers, a couple of milliseconds' worth a pass: a flood of requests never keeps
    // the DCU's link waiting (its watchdog allows 100 ms of its time)
    const double budget = host::steady_now() + 0.002;
    while (host::steady_now() < budget && ioc.poll_one()) {
    }
    st.pass(0);
  }
  g_stop = 0;
  unwatch();
  st.on_relink = nullptr;
}

void catch_station_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

}  // namespace

int run_station(const Globals& g, const StationArgs& a) {
  const Robot r = load(g);
  // every input checked before the DCU is touched
  if (a.link.key.empty()) throw UsageError("--key FILE is required (tripod keygen --out FILE writes one)");
  auto key = host::read_key(a.link.key);
  if (!key) throw UsageError(key.error().message);
  if (a.link.dcu.rfind("udp://", 0) != 0 && a.link.dcu.rfind("serial://", 0) != 0)
    throw UsageError("--dcu: expected udp://HOST:PORT or serial:///dev/ttyX, got '" + a.link.dcu + "'");
  const Listen listen = parse_station_listen(a);
  double exit_after = 0;
  if (!a.exit_after.empty()) {
    exit_after = parse_number("--exit-after", a.exit_after);
    if (!(exit_after > 0 && exit_after <= 1e7)) throw UsageError("--exit-after: expected seconds in (0, 1e7]");
  }
  const int realtime = parse_realtime(a.realtime);
  (void)load_points(a.points);  // a bad points file is refused now, not at the first teach
  const std::string rt = station_runtime_dir();
  if (auto other = running_station()) throw RunError("a station already runs on this machine (pid " + std::to_string((*other)["pid"].get<long>()) + ", " +
                                                     (*other)["url"].get<std::string>() + ")");
  std::string log_path;
  std::unique_ptr<host::StationLog> log = open_station_log(g, a, r, log_path);
  catch_station_signals();
  // (before the link opens: a refusal sends nothing)
  if (realtime)
    go_realtime(realtime, "station");
  Station st(r, a, *key, log.get());
  {
    std::error_code ec;
    st.self_exe = std::filesystem::read_symlink("/proc/self/exe", ec).string();
    st.config = g.config;
  }
  if (auto linked = st.connect(); !linked) {
    log->event(wall(), "link", "refused: " + linked.error().message);
    throw ExitError(link_exit(linked.error()), "station: " + linked.error().message);
  }
  net::io_context ioc;
  ServerConfig cfg;
  cfg.gate.token = hex_token();
  std::unique_ptr<Server> srv;
  try {
    srv = std::make_unique<Server>(ioc, tcp::endpoint(listen.addr, listen.port), st, cfg);
  } catch (const boost::system::system_error& e) {
    throw RunError("station: --listen " + a.listen + ": " + e.code().message());
  }
  const uint16_t bound = srv->port();
  const std::string url = "http://" + listen.host + ":" + std::to_string(bound);
  st.url = url;
  ServerConfig& c = const_cast<ServerConfig&>(srv->cfg());
  c.gate.hosts = {listen.host + ":" + std::to_string(bound), "127.0.0.1:" + std::to_string(bound), "localhost:" + std::to_string(bound)};
  for (const auto& h : c.gate.hosts) c.gate.origins.insert("http://" + h);
  const std::string token_file = a.token_file.empty() ? rt + "/station.token" : a.token_file;
  write_private(token_file, cfg.gate.token + "\n");
  write_private(rt + "/station.json", json{{"url", url}, {"pid", getpid()}, {"dcu", a.link.dcu}, {"token_file", token_file}, {"log", log_path}}.dump() + "\n");
  log->meta("url", url);
  srv->accept();
  if (!a.ready.empty()) write_private(a.ready, url + "\n");
  if (!g.json)
    std::cout << "station: " << url << " (token in " << token_file << "), DCU " << a.link.dcu << ", log " << log_path << "\n"
              << "console: " << url << "/console/#token=" << cfg.gate.token << "\n"
              << std::flush;
  serve_station(ioc, st, exit_after);
  st.shut_down();
  // the answers still being computed on their threads read the robot: they end first
  for (const double until = host::steady_now() + 20; srv->jobs > 0 && host::steady_now() < until;) ioc.run_one_for(std::chrono::milliseconds(10));
  ::unlink((rt + "/station.json").c_str());
  ::unlink(token_file.c_str());
  const auto samples = log->samples();
  log.reset();
  emit(g, json{{"api", kStationApi}, {"url", url}, {"log", log_path}, {"samples", samples}}, "station: stopped; log " + log_path + "\n");
  return 0;
}

}  // namespace tripod::cli
