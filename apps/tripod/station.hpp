#pragma once
// tripod station: one long-lived host that owns the DCU's session, and serves its clients over HTTP
// with JSON and a WebSocket (docs/station.md); and the clients: tripod move, go, hold, resume, stop,
// estop, clear, status, teach, points, jog, program, and tripod log.

#include <optional>
#include <string>
#include <vector>

#include "app.hpp"
#include "control.hpp"

namespace tripod::cli {

//! The API's version (the paths' /api/v1 and every answer's "api").
inline constexpr int kStationApi = 1;

struct StationArgs {
  LinkArgs link;
  std::string listen = "http://127.0.0.1:8765";
  std::string log_dir = ".";      //!< a new SQLite file there each run
  std::string token_file;         //!< default: the runtime folder's station.token
  std::string points = "points.yaml";
  std::string exit_after;         //!< seconds of wall time (tests)
  std::string ready;              //!< write the URL there once listening
  std::string realtime;           //!< SCHED_FIFO priority 1..99, the memory locked (empty: as started)
  bool allow_remote = false;
};
int run_station(const Globals& g, const StationArgs& a);

//! The folder the station's address and token live in: $XDG_RUNTIME_DIR/tripod, else
//! /tmp/tripod-UID; created with mode 0700, refused when another user owns it or others may enter it.
std::string station_runtime_dir();
//! The station that holds `dcu_url` on this machine (its URL), if one runs: the one-shot commands are
//! refused then.
std::optional<std::string> station_holding(const std::string& dcu_url);

struct ClientArgs {
  std::string station;            //!< default: the runtime folder's station.json
  std::string token_file;         //!< default: the runtime folder's station.token
};

struct MoveArgs {
  std::string to, lengths, point, yaw, law = "link-sine", T = "auto", payload, hold_fraction, phi_law = "positioning", mu;
  bool hold_forces = false, nearest = false, yes = false, no_wait = false;
};
int run_move(const Globals& g, const ClientArgs& c, const MoveArgs& m);
int run_go(const Globals& g, const ClientArgs& c, const std::string& preview, bool no_wait);
//! hold, resume, stop, estop, clear
int run_station_verb(const Globals& g, const ClientArgs& c, const std::string& verb);
int run_status(const Globals& g, const ClientArgs& c, bool watch);
//! home --turntable: the turntable homed through the station, waited for; exit 1 unless homed
int run_home(const Globals& g, const ClientArgs& c);

//! One rod's ends as its potentiometer reads them (calibrate --ends): the counts where it stood against
//! its retract and its extend end, each the mean of the samples taken there, and their standard errors.
struct RodEnds {
  double counts_lo = 0, counts_hi = 0, se_lo = 0, se_hi = 0;
  bool have_lo = false, have_hi = false;  //!< false: that end out of reach within the limits (why says)
  std::string why_lo, why_hi;
  int samples = 0;
};
//! Through the station: each rod in turn to near its ends by a planned move (`approach` metres short of
//! the range's end under the present map), then at `duty` past its soft limit until it stalls against the
//! end (SEEK), read there, back inside (SEEK inside), and at last back where it started. The robot must
//! be the station's (the same robot hash). Throws Exit with the reason.
std::array<RodEnds, 4> measure_ends(const Globals& g, const ClientArgs& c, const Robot& r, double duty, double approach);

struct CalibrateArgs {
  std::string points, out, duty, approach;
  bool in_place = false, ends = false;
  ClientArgs client;  //!< --ends: the station
};
//! calibrate --points FILE (lengths taped by hand) or --ends (through the station, measure_ends)
int run_calibrate(const Globals& g, const CalibrateArgs& a);
int run_teach(const Globals& g, const ClientArgs& c, const std::string& name);
int run_points(const Globals& g, const ClientArgs& c);

struct JogArgs {
  std::string rod, axis, speed, duration;
  bool tilt = false, turntable = false;
};
int run_jog(const Globals& g, const ClientArgs& c, const JogArgs& j);
int run_program(const Globals& g, const ClientArgs& c, const std::string& file, bool no_wait);

//! tripod log list [DIR] | show FILE [--move N] | export FILE --csv OUT [--move N]
int run_log(const Globals& g, const std::string& verb, const std::string& path, const std::string& move, const std::string& csv);

}  // namespace tripod::cli
