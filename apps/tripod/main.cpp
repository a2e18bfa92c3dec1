// tripod: the command-line tool. Parsing, printing and files live here; the work is in the core.
// Each command's options and its handler; shared pieces in app.hpp, the main job in demo.cpp.
#include <typeinfo>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "app.hpp"
#include "control.hpp"
#include "report.hpp"
#include "station.hpp"
#include "station_api.hpp"
#include "host/program.hpp"
#include "host/station_log.hpp"
#include "host/telemetry.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/identify.hpp"
#include "tripod/masses.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/planner.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

using nlohmann::json;
using namespace tripod;
using namespace tripod::cli;

namespace {
// one line for the terminal: line breaks and tabs (a YAML block scalar's) as blanks, other control
// bytes (an escape sequence from a file) as \xNN, trailing blanks dropped
std::string one_line(const std::string& in) {
  std::string out;
  for (const unsigned char c : in) {
    if (c == '\n' || c == '\r' || c == '\t') {
      out += ' ';
    } else if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += char(c);
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  Globals g;
  CLI::App app{"tripod: plan, simulate and control a parallel manipulator-tripod"};
  app.set_help_all_flag("--help-all", "all commands' help");
  app.set_version_flag("--version", std::string("tripod ") + TRIPOD_VERSION);
  app.require_subcommand(1);
  app.add_option("--config", g.config, "robot file (YAML)")->capture_default_str();
  app.add_flag("--json", g.json, "print exactly one JSON object on stdout");
  app.add_flag("--no-hinge-limits", g.no_hinge_limits, "analyse with the length ranges alone");

  auto sub = [&](const char* name, const char* desc) {
    CLI::App* s = app.add_subcommand(name, desc);
    s->fallthrough();
    return s;
  };

  CLI::App* c_robot = sub("robot", "print the loaded, validated robot and what follows from it");

  std::string ik_x, ik_y, ik_z, ik_phi;
  CLI::App* c_ik = sub("ik", "inverse kinematics: pose -> link lengths (eq. 1)");
  c_ik->add_option("--x", ik_x, "gripper x [m]")->required();
  c_ik->add_option("--y", ik_y, "gripper y [m]")->required();
  c_ik->add_option("--z", ik_z, "gripper z [m]")->required();
  c_ik->add_option("--phi", ik_phi, "base tilt [rad]")->required();

  std::string fk_l, fk_branch = "working";
  CLI::App* c_fk = sub("fk", "forward kinematics: link lengths -> pose (eq. 2)");
  c_fk->add_option("--l", fk_l, "L1,L2,L3,L4 [m]")->required();
  c_fk->add_option("--branch", fk_branch, "assembly branch")->check(CLI::IsMember({"working", "mirror"}));

  std::string pos_from, pos_to;
  CLI::App* c_pos = sub("position", "optimal positioning (eq. 4) from the current lengths to a target");
  c_pos->add_option("--from", pos_from, "current L1,L2,L3,L4 [m]")->required();
  c_pos->add_option("--to", pos_to, "target X,Y,Z [m]")->required();

  std::string ws_phi, ws_mesh, ws_section, ws_out, ws_contains, ws_branch = "working";
  int ws_n = 256, ws_mesh_n = 60;
  CLI::App* c_ws = sub("workspace", "the service area (Fig. 3): volume, bounds, membership, mesh, sections");
  c_ws->add_option("--phi", ws_phi, "one tilt [rad]; default: every tilt link 4 allows");
  c_ws->add_option("--branch", ws_branch, "the assembly: working (the machine's) or mirror (behind the base)")
      ->check(CLI::IsMember({"working", "mirror"}))->capture_default_str();
  c_ws->add_option("--mesh", ws_mesh, "write the boundary mesh (.ply or .obj)");
  c_ws->add_option("--mesh-n", ws_mesh_n, "mesh grid cells per axis")->check(CLI::Range(8, 200));
  c_ws->add_option("--section", ws_section, "a planar section: z=Z, x=X or y=Y [m]");
  c_ws->add_option("--out", ws_out, "CSV file for --section");
  c_ws->add_option("--contains", ws_contains, "X,Y,Z: is this point inside, and if not, why");
  c_ws->add_option("--n", ws_n, "volume grid cells per axis")->check(CLI::Range(8, 2048));

  std::string id_readings, id_from, id_move, id_payload_range, id_mA_range, id_cycles;
  std::string id_out;
  bool id_masses = false, id_design = false;
  CLI::App* c_id = sub("identify", "identify OB, OA (one reading) or all four parameters (several); --masses: m + m_G and m_A from telemetry");
  c_id->add_option("--readings", id_readings, "CSV with columns l1,l2,l3,l4,x,y,z,phi (the geometry)");
  c_id->add_flag("--masses", id_masses, "the masses of eq. 3 (m + m_G at the gripper, so the payload m_G; m_A at hinge A) from the rods' speeds under load");
  c_id->add_option("--from", id_from, "with --masses: the moves' telemetry, a station's log (SQLite) or a telemetry CSV");
  c_id->add_option("--move", id_move, "with --from LOG: the moves to use, N, N,M,... or N-M (default: every sample of the log)");
  c_id->add_flag("--design", id_design, "with --masses: design an identification move that makes both masses observable inside the limits");
  c_id->add_option("--payload-range", id_payload_range, "with --design: LO,HI the payloads [kg] it must be feasible for (default the robot file's m_G)");
  c_id->add_option("--m-A-range", id_mA_range, "with --design: LO,HI the base's m_A [kg] it must be feasible for (default the robot file's)");
  c_id->add_option("--out", id_out, "write the robot file (--config) with the identified geometry or masses here");
  c_id->add_option("--cycles", id_cycles, "with --design: out-and-back cycles (default: as many as 1 % of the lightest masses takes, at most 20)");

  std::string pl_from, pl_to, pl_law = "link-sine", pl_philaw = "positioning", pl_mu, pl_T = "auto", pl_payload, pl_dt = "0.01", pl_csv;
  bool pl_hold = false;
  CLI::App* c_plan = sub("plan", "plan one move: positioning, a law, the checks over the whole duration");
  c_plan->add_option("--from", pl_from, "current L1,L2,L3,L4 [m]")->required();
  c_plan->add_option("--to", pl_to, "target X,Y,Z [m]")->required();
  c_plan->add_option("--law", pl_law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))->capture_default_str();
  c_plan->add_option("--phi-law", pl_philaw, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)")
      ->check(CLI::IsMember({"eq17", "positioning"}))->capture_default_str();
  c_plan->add_option("--mu", pl_mu, "eq. 17's factor (default 0 with --phi-law eq17)");
  c_plan->add_option("--T", pl_T, "duration [s] or auto (the least feasible)")->capture_default_str();
  c_plan->add_option("--payload", pl_payload, "carried mass [kg] (default none)");
  c_plan->add_option("--dt", pl_dt, "sampling step of the CSV and the figures [s] (the checks hold at every instant)")->capture_default_str();
  c_plan->add_option("--csv", pl_csv, "write the trajectory as CSV");
  std::string pl_report;
  c_plan->add_option("--report", pl_report, "write the visual report (HTML) of the move");
  c_plan->add_flag("--hold-forces", pl_hold, "end tilt only where the links hold the payload at rest within their force limit");
  std::string pl_hold_fraction;
  c_plan->add_option("--hold-fraction", pl_hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1] (default 1)");

  std::string dy_q, dy_qdd, dy_F, dy_payload;
  CLI::App* c_dyn = sub("dynamics", "eq. 3: link forces from accelerations (--qdd) or accelerations from forces (--F)");
  c_dyn->add_option("--q", dy_q, "pose X,Y,Z,PHI")->required();
  auto* o_qdd = c_dyn->add_option("--qdd", dy_qdd, "accelerations XDD,YDD,ZDD,PHIDD");
  auto* o_F = c_dyn->add_option("--F", dy_F, "link forces F1,F2,F3,F4 [N]");
  o_qdd->excludes(o_F);
  c_dyn->add_option("--payload", dy_payload, "carried mass [kg] (default none)");

  std::string si_from, si_to, si_law = "link-sine", si_T = "auto", si_payload, si_seed = "1", si_csv, si_compare, si_yaw = "0";
  std::vector<std::string> si_faults, si_slow;
  bool si_independent = false, si_double = false;
  CLI::App* c_sim = sub("simulate", "run a planned move through host, DCU core, drives, mechanism and sensors");
  c_sim->add_option("--from", si_from, "current L1,L2,L3,L4 [m]")->required();
  c_sim->add_option("--to", si_to, "target X,Y,Z [m]")->required();
  c_sim->add_option("--law", si_law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))->capture_default_str();
  c_sim->add_option("--T", si_T, "duration [s] or auto")->capture_default_str();
  c_sim->add_option("--payload", si_payload, "carried mass [kg] (default none)");
  c_sim->add_option("--seed", si_seed, "noise seed")->capture_default_str();
  c_sim->add_option("--fault", si_faults, "KIND[:LINK]@T: sensor-open, sensor-short, stall, overload, lost-commands");
  c_sim->add_option("--slow", si_slow, "LINK:NEWTONS: a constant extra load against that rod's motion");
  c_sim->add_option("--yaw", si_yaw, "turntable angle to reach during the move [rad]")->capture_default_str();
  c_sim->add_flag("--independent", si_independent, "plain independent loops instead of contour control");
  c_sim->add_flag("--double", si_double, "run the DCU core in double instead of the target's float");
  c_sim->add_option("--csv", si_csv, "the measured trajectory (the project's trajectory CSV)");
  c_sim->add_option("--compare", si_compare, "program against measured, Fig. 9: t,program_l1..4,measured_l1..4,...");
  std::string si_report, si_start, si_telemetry, si_hold_fraction;
  bool si_hold = false;
  c_sim->add_option("--report", si_report, "write the visual report (HTML): the program, what the drives did, Fig. 9");
  c_sim->add_option("--start", si_start, "the rods' true lengths at the start L1,L2,L3,L4 [m], when not --from (a plan from measured lengths)");
  c_sim->add_option("--telemetry", si_telemetry, "the DCU's telemetry of the move as CSV (as tripod run writes it)");
  c_sim->add_flag("--hold-forces", si_hold, "end tilt only where the links hold the payload at rest within their force limit");
  c_sim->add_option("--hold-fraction", si_hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1] (default 1)");

  std::string rp_from, rp_out, rp_log, rp_move;
  CLI::App* c_report = sub("report", "the visual report (one HTML page) of a run's output folder, or of a move in a station's log");
  c_report->add_option("--from", rp_from, "the run's folder: trajectory CSVs, closed-loop CSV, sections, mesh");
  c_report->add_option("--from-log", rp_log, "instead: a station's log (SQLite), the move's telemetry: its program and its measured lengths");
  c_report->add_option("--move", rp_move, "with --from-log: the move's number (default the log's last move with telemetry)");
  c_report->add_option("--out", rp_out, "the page to write (default FROM/report.html; with --from-log, LOG's name with -moveN.html)");

  std::string demo_out = "out";
  CLI::App* c_demo = sub("demo", "the main job: the paper's robot, its service area, and its section 8 experiment");
  c_demo->add_option("--out", demo_out, "output folder")->capture_default_str();

  std::string kg_out;
  CalibrateArgs cal;
  CLI::App* c_cal = sub("calibrate", "the rods' potentiometer maps: from lengths measured by hand, or from the rods' ends (docs/bring-up.md)");
  c_cal->add_option("--points", cal.points, "CSV: reported_l1..reported_l4 (tripod dcu status's measured_mean at a pose) and tape_l1..tape_l4 (the rods measured there) [m], a pose a line");
  c_cal->add_flag("--ends", cal.ends, "through the station: each rod driven slowly to both its ends, the map through them (the robot file's ranges are the strokes)");
  c_cal->add_option("--duty", cal.duty, "--ends: the duty the rods seek their ends at (default 0.15, at most 0.25)");
  c_cal->add_option("--approach", cal.approach, "--ends: the planned move stops this far from each end before the slow search [m] (default 0.025)");
  c_cal->add_option("--station", cal.client.station, "--ends: the station's URL (default: the one running on this machine)");
  c_cal->add_option("--token-file", cal.client.token_file, "--ends: the station's token file");
  c_cal->add_option("--out", cal.out, "write the robot file with the fitted maps here");
  c_cal->add_flag("--in-place", cal.in_place, "replace the robot file (--config) itself");
  CLI::App* c_keygen = sub("keygen", "write a new 256-bit key for the host <-> DCU link (a file of mode 0600)");
  c_keygen->add_option("--out", kg_out, "the key file to create (never overwritten)")->required();

  std::string kr_key, kr_out;
  CLI::App* c_keyrec = sub("key-record", "write the key's record for the DCU's flash (scripts/flash.sh writes it at 0x080E0000)");
  c_keyrec->add_option("--key", kr_key, "key file (tripod keygen)")->required();
  c_keyrec->add_option("--out", kr_out, "the record to create (44 bytes, mode 0600, never overwritten)")->required();

  DcuSimArgs ds;
  CLI::App* c_dcusim = sub("dcu-sim", "the virtual DCU: the DCU's own code on the simulated machine, over UDP or a pseudo-terminal");
  c_dcusim->add_option("--key", ds.key, "key file (tripod keygen)")->required();
  c_dcusim->add_option("--listen", ds.listen, "udp://HOST:PORT to listen on");
  c_dcusim->add_option("--pty", ds.pty, "create a pseudo-terminal and link it at PATH");
  c_dcusim->add_option("--start", ds.start, "the rods' lengths at start-up L1,L2,L3,L4 [m] (default the paper's initial reading)");
  c_dcusim->add_option("--seed", ds.seed, "noise seed")->capture_default_str();
  c_dcusim->add_option("--speed", ds.speed, "the DCU's clock this many times the wall clock's (its watchdog and telemetry too)")->capture_default_str();
  c_dcusim->add_option("--watchdog", ds.watchdog, "the link watchdog [s of the DCU's time] (default the machine's, 0.1 s); a test at --speed S may give S x 0.1 for the wall-clock budget of a real machine");
  c_dcusim->add_option("--exit-after", ds.exit_after, "stop after this many seconds of wall-clock time");
  c_dcusim->add_option("--ready", ds.ready, "write the link's address to FILE once listening");
  c_dcusim->add_option("--telemetry", ds.telemetry, "at exit, every telemetry sample the unit made, as CSV");
  c_dcusim->add_option("--payload", ds.payload, "carried mass [kg] (default none)");
  c_dcusim->add_option("--fault", ds.faults, "KIND[:LINK]@T, T from start-up: sensor-open, sensor-short, stall, overload; lost-commands, turntable (the EPOS reports a fault), epos-line (its serial line goes dead)");
  c_dcusim->add_option("--slow", ds.slow, "LINK:NEWTONS: a constant extra load against that rod's motion");
  c_dcusim->add_option("--flash", ds.flash, "the board's flash for the configuration: FILE's record used at start when it checks (none, or one that does not: unconfigured), and a host's CONFIG kept there");
  c_dcusim->add_flag("--unconfigured", ds.unconfigured, "start without a configuration (as a new board), whatever --flash holds");
  c_dcusim->add_option("--turntable-offset", ds.turntable_offset, "RAD: the EPOS's count at power-up this far from the machine's true turntable angle (what a homing corrects)");
  c_dcusim->add_option("--home-switch", ds.home_switch, "RAD|none: the turntable's home switch at this true angle (default 0), or none (a search never finds it)");
  c_dcusim->add_option("--sensor-error", ds.sensor_error, "FILE (YAML): the potentiometers' true maps against the robot file's: per rod offset [m] and gain (relative), and noise [counts]");

  RunArgs ra;
  CLI::App* c_run = sub("run", "the PC's control program: plan from the DCU's measured state, stream the program, supervise it");
  c_run->add_option("--dcu", ra.link.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
  c_run->add_option("--key", ra.link.key, "key file (tripod keygen)")->required();
  c_run->add_option("--to", ra.to, "target X,Y,Z [m]")->required();
  c_run->add_option("--law", ra.law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))->capture_default_str();
  c_run->add_option("--phi-law", ra.phi_law, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)")
      ->check(CLI::IsMember({"eq17", "positioning"}))->capture_default_str();
  c_run->add_option("--mu", ra.mu, "eq. 17's factor (default 0 with --phi-law eq17)");
  c_run->add_option("--T", ra.T, "duration [s] or auto (the least feasible)")->capture_default_str();
  c_run->add_option("--payload", ra.payload, "carried mass [kg] (default none)");
  c_run->add_option("--dt", ra.dt, "sampling step of the plan's figures [s] (its checks hold at every instant)")->capture_default_str();
  c_run->add_flag("--hold-forces", ra.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
  c_run->add_option("--hold-fraction", ra.hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1] (default 1)");
  c_run->add_option("--telemetry", ra.telemetry, "the move's telemetry as CSV (docs/protocol.md)");
  c_run->add_option("--report", ra.report, "write the visual report (HTML) with Fig. 9 from the telemetry");
  c_run->add_option("--yaw", ra.yaw, "turntable angle to reach during the move [rad] (default: the turntable stays)");
  c_run->add_option("--realtime", ra.realtime, "run first on the processor: SCHED_FIFO at this priority (1..99), the memory locked (root, or an rtprio and memlock limit)");
  c_run->add_flag("--nearest", ra.nearest, "a target outside the service area: go to the nearest reachable point instead of refusing");
  c_run->add_option("--pcap", ra.link.pcap, "capture the session's frames (Wireshark: tools/wireshark/tripod.lua)");

  PilArgs pa;
  CLI::App* c_pil = sub("pil", "processor in the loop: the DCU firmware in QEMU with the plant, a move on it, the virtual DCU beside");
  c_pil->add_option("--to", pa.to, "target X,Y,Z [m] (a move on the firmware, then on the virtual DCU)");
  c_pil->add_option("--pty", pa.pty, "instead: serve the firmware's host link on a pseudo-terminal here, for tripod run --dcu serial://PATH");
  c_pil->add_option("--key", pa.key, "with --pty: the key file (tripod keygen), provisioned as scripts/flash.sh does");
  c_pil->add_option("--speed", pa.speed, "with --pty: the firmware's time per wall-clock time (default 0.1, which this machine's QEMU keeps while it serves a move; it reaches about 0.4 idle)");
  c_pil->add_option("--exit-after", pa.exit_after, "with --pty: stop after this many seconds (default: at Ctrl-C)");
  c_pil->add_option("--ready", pa.ready, "with --pty: write the link's URL to this file once it is up");
  c_pil->add_option("--flash", pa.flash, "with --pty: the board's configuration sector as a file: its record at start (none: erased, the firmware unconfigured), the record a host's CONFIG left written back at exit");
  c_pil->add_option("--law", pa.law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))->capture_default_str();
  c_pil->add_option("--T", pa.T, "duration [s] or auto")->capture_default_str();
  c_pil->add_option("--payload", pa.payload, "carried mass [kg] (default none)");
  c_pil->add_flag("--hold-forces", pa.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
  c_pil->add_option("--hold-fraction", pa.hold_fraction, "with --hold-forces: within this fraction of the force limit");
  c_pil->add_option("--seed", pa.seed, "noise seed")->capture_default_str();
  c_pil->add_option("--start", pa.start, "the rods' lengths at start-up L1,L2,L3,L4 [m]");
  c_pil->add_option("--firmware", pa.firmware, "the PIL image (default build/firmware/tripod-dcu-pil.elf)");
  c_pil->add_option("--qemu", pa.qemu, "the emulator (default qemu-system-arm)");
  c_pil->add_option("--yaw", pa.yaw, "turntable angle to reach during the move, through the EPOS [rad]");
  c_pil->add_option("--trace", pa.trace, "each control step's instructions (step, whole interrupt) as CSV");
  c_pil->add_option("--telemetry", pa.telemetry, "the move's telemetry from the firmware, as CSV");

  std::string dcu_verb;
  LinkArgs da;
  CLI::App* c_dcu = sub("dcu", "one command to the DCU: status (looks without taking over), hold, resume, stop, estop, clear; configure (the robot file's configuration, kept by the DCU)");
  c_dcu->add_option("command", dcu_verb, "status|hold|resume|stop|estop|clear|configure")
      ->required()->check(CLI::IsMember({"status", "hold", "resume", "stop", "estop", "clear", "configure"}));
  c_dcu->add_option("--dcu", da.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
  c_dcu->add_option("--key", da.key, "key file (tripod keygen)")->required();
  c_dcu->add_option("--pcap", da.pcap, "capture the session's frames");

  // the station and its clients (station.hpp, docs/station.md)
  StationArgs sa;
  CLI::App* c_station = sub("station", "the operator's station: one host that owns the DCU and serves clients (HTTP, WebSocket)");
  c_station->add_option("--dcu", sa.link.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
  c_station->add_option("--key", sa.link.key, "key file (tripod keygen)")->required();
  c_station->add_option("--listen", sa.listen, "http://HOST:PORT to serve on (loopback unless --allow-remote)")->capture_default_str();
  c_station->add_option("--log", sa.log_dir, "folder for this run's log (a new SQLite file)")->capture_default_str();
  c_station->add_option("--token-file", sa.token_file, "where to write the clients' token (mode 0600; default in the runtime folder)");
  c_station->add_option("--points", sa.points, "the taught points file (YAML)")->capture_default_str();
  c_station->add_flag("--allow-remote", sa.allow_remote, "allow a listen address other than loopback (needs --token-file)");
  c_station->add_option("--exit-after", sa.exit_after, "stop after this many seconds of wall time");
  c_station->add_option("--ready", sa.ready, "write the station's URL to this file once it serves");
  c_station->add_option("--realtime", sa.realtime, "run first on the processor: SCHED_FIFO at this priority (1..99), the memory locked");

  ClientArgs ca;
  auto client = [&](CLI::App* s) {
    s->add_option("--station", ca.station, "the station's URL (default: the one running on this machine)");
    s->add_option("--token-file", ca.token_file, "the station's token file (default: the one it wrote on this machine)");
    return s;
  };
  MoveArgs ma;
  CLI::App* c_move = client(sub("move", "through the station: plan from the measured state, preview, and run once accepted"));
  c_move->add_option("--to", ma.to, "target X,Y,Z [m]");
  c_move->add_option("--lengths", ma.lengths, "target lengths L1,L2,L3,L4 [m]");
  c_move->add_option("--point", ma.point, "a taught point's name (tripod teach)");
  c_move->add_option("--yaw", ma.yaw, "turntable angle to reach during the move [rad]");
  c_move->add_option("--law", ma.law, "link-sine|line-cubic|line-soft|fastest")
      ->check(CLI::IsMember({"link-sine", "line-cubic", "line-soft", "fastest"}))->capture_default_str();
  c_move->add_option("--phi-law", ma.phi_law, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)")
      ->check(CLI::IsMember({"eq17", "positioning"}))->capture_default_str();
  c_move->add_option("--mu", ma.mu, "eq. 17's factor (with --phi-law eq17)");
  c_move->add_option("--T", ma.T, "duration [s] or auto (the least feasible)")->capture_default_str();
  c_move->add_option("--payload", ma.payload, "carried mass [kg] (default none)");
  c_move->add_flag("--hold-forces", ma.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
  c_move->add_option("--hold-fraction", ma.hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1]");
  c_move->add_flag("--nearest", ma.nearest, "a target outside the service area: go to the nearest reachable point instead of refusing");
  c_move->add_flag("--yes", ma.yes, "run the move without asking (the preview is still printed)");
  c_move->add_flag("--no-wait", ma.no_wait, "return once the move has started");
  std::string go_preview;
  bool go_no_wait = false;
  CLI::App* c_go = client(sub("go", "run a preview that tripod move made"));
  c_go->add_option("preview", go_preview, "the preview's id (p1, p2, ...)")->required();
  c_go->add_flag("--no-wait", go_no_wait, "return once the move has started");
  std::vector<std::pair<std::string, CLI::App*>> verbs;
  for (const char* v : {"hold", "resume", "stop", "estop", "clear"}) {
    const char* what = std::string(v) == "hold" ? "through the station: hold the move at rest on its path (any client; never refused)"
                     : std::string(v) == "resume" ? "through the station: resume the held move"
                     : std::string(v) == "stop" ? "through the station: a controlled stop to rest; the move discarded, the unit ready"
                     : std::string(v) == "estop" ? "through the station: the emergency stop (latches; tripod clear once safe)"
                                                 : "through the station: clear a latched fault";
    verbs.emplace_back(v, client(sub(v, what)));
  }
  bool home_turntable = false;
  CLI::App* c_home = client(sub("home", "through the station: home the turntable (CiA 402 homing, the robot file's dcu.homing)"));
  c_home->add_flag("--turntable", home_turntable, "the turntable (the one axis that homes)")->required();
  bool st_watch = false;
  CLI::App* c_status = client(sub("status", "through the station: the state in words, lengths, pose, the move, the link, the clients"));
  c_status->add_flag("--watch", st_watch, "keep showing it (Ctrl-C ends)");
  std::string teach_name;
  CLI::App* c_teach = client(sub("teach", "through the station: store the measured pose as a taught point"));
  c_teach->add_option("name", teach_name, "the point's name (letters, digits, - _ .)")->required();
  CLI::App* c_points = client(sub("points", "through the station: the taught points"));
  JogArgs ja;
  CLI::App* c_jog = client(sub("jog", "through the station: jog a rod, the gripper, the tilt or the turntable while confirmed"));
  c_jog->add_option("--rod", ja.rod, "rod 1..4");
  c_jog->add_option("--axis", ja.axis, "x|y|z: the gripper along the base frame's axis");
  c_jog->add_flag("--tilt", ja.tilt, "the tilt");
  c_jog->add_flag("--turntable", ja.turntable, "the turntable");
  c_jog->add_option("--speed", ja.speed, "a fraction of the limit (rods), m/s (axes), rad/s (tilt, turntable); either sign");
  c_jog->add_option("--for", ja.duration, "seconds to jog (default: until Ctrl-C)");
  std::string prog_file;
  bool prog_no_wait = false;
  CLI::App* c_program = client(sub("program", "through the station: run a sequence of taught points"));
  c_program->add_option("file", prog_file, "the program (YAML)")->required();
  c_program->add_flag("--no-wait", prog_no_wait, "return once it has started");
  std::string log_verb, log_path, log_move, log_csv;
  CLI::App* c_log = sub("log", "the station's logs: list [DIR], show FILE, export FILE --csv OUT");
  c_log->add_option("command", log_verb, "list|show|export")->required()->check(CLI::IsMember({"list", "show", "export"}));
  c_log->add_option("path", log_path, "the log (show, export) or the folder (list)");
  c_log->add_option("--move", log_move, "one move of the log");
  c_log->add_option("--csv", log_csv, "export: the telemetry CSV to write");

  // the whole command line, quoted where a word needs it: what a report says reproduces it
  g.command_line = "tripod";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_=.,:/+@%") == std::string::npos;
    g.command_line += " " + (plain ? a : "'" + a + "'");
  }

  try {
    // an unknown command is an error, with --help or not; an unknown option is named with its near miss
    {
      auto nearest = [](const std::string& w, const std::vector<std::string>& names) {
        std::string best;
        size_t bd = 99;
        for (const auto& n : names)
          if (const size_t d = api::edit_distance(w, n); d < bd) bd = d, best = n;
        return bd <= std::max<size_t>(2, w.size() / 3) ? best : std::string();
      };
      int i = 1;
      while (i < argc && argv[i][0] == '-') i += std::string(argv[i]) == "--config" ? 2 : 1;
      if (i < argc) {
        const std::string cmd = argv[i];
        CLI::App* sc = nullptr;
        std::vector<std::string> names;
        for (CLI::App* s : app.get_subcommands({})) {
          names.push_back(s->get_name());
          if (s->get_name() == cmd) sc = s;
        }
        if (!sc) {
          const std::string n = nearest(cmd, names);
          throw UsageError("unknown command '" + cmd + "'" + (n.empty() ? std::string() : " (did you mean '" + n + "'?)") + "; tripod --help lists them");
        }
        std::vector<std::string> opts;
        for (const CLI::Option* o : sc->get_options())
          for (const auto& l : o->get_lnames()) opts.push_back("--" + l);
        for (const CLI::Option* o : app.get_options())
          for (const auto& l : o->get_lnames()) opts.push_back("--" + l);
        for (int k = i + 1; k < argc; ++k) {
          std::string a = argv[k];
          if (a.size() <= 2 || a.rfind("--", 0) != 0) continue;
          a = a.substr(0, a.find('='));
          if (std::find(opts.begin(), opts.end(), a) != opts.end()) continue;
          // (a value of the option before it, such as a negative number, is not an option)
          if (k > i + 1) {
            const CLI::Option* before = sc->get_option_no_throw(std::string(argv[k - 1]).substr(0, std::string(argv[k - 1]).find('=')));
            if (before && before->get_type_size_max() > 0 && std::string(argv[k - 1]).find('=') == std::string::npos) continue;
          }
          const std::string n = nearest(a, opts);
          throw UsageError(cmd + ": unknown option " + a + (n.empty() ? std::string() : " (did you mean " + n + "?)"));
        }
      }
    }
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      throw UsageError(e.what());
    }
    // an option given an empty value (--phi '') is refused: it would read as "not given"
    {
      std::vector<const CLI::App*> apps{&app};
      for (size_t k = 0; k < apps.size(); ++k)
        for (const CLI::App* sub : apps[k]->get_subcommands()) apps.push_back(sub);
      for (const CLI::App* a : apps)
        for (const CLI::Option* o : a->get_options())
          if (o->count() > 0 && o->get_type_size_max() > 0)
            for (const auto& v : o->results())
              if (v.empty()) throw UsageError(o->get_name() + ": an empty value (leave the option out for its default)");
    }

    // a flag that the command does not use is refused, not ignored
    if (c_demo->parsed() && g.json)
      throw UsageError("demo: --json: the demo writes its report as text and files (plan, workspace and the others print JSON)");
    if ((c_keygen->parsed() || c_keyrec->parsed()) && (app.get_option("--config")->count() > 0 || g.no_hinge_limits))
      throw UsageError(std::string(c_keygen->parsed() ? "keygen" : "key-record") +
                       ": --config and --no-hinge-limits: a key does not depend on the robot");
    if (c_ws->parsed() && c_ws->get_option("--mesh-n")->count() > 0 && ws_mesh.empty())
      throw UsageError("--mesh-n needs --mesh FILE");
    if ((c_plan->parsed() && !pl_report.empty()) || (c_sim->parsed() && !si_report.empty()) || c_demo->parsed())
      require_report_assets();
    if (c_demo->parsed()) return run_demo(g, demo_out);
    if (c_report->parsed()) {
      if (rp_from.empty() == rp_log.empty()) throw UsageError("report: give one of --from FOLDER and --from-log FILE");
      if (!rp_move.empty() && rp_log.empty()) throw UsageError("report: --move goes with --from-log");
      if (!rp_log.empty()) return run_report_from_log(g, rp_log, rp_move, rp_out);
      return run_report(g, app.get_option("--config")->count() > 0, rp_from, rp_out);
    }
    if (c_keygen->parsed()) return run_keygen(g, kg_out);
    if (c_keyrec->parsed()) return run_key_record(g, kr_key, kr_out);
    if (c_dcusim->parsed()) return run_dcu_sim(g, ds);
    if (c_cal->parsed()) return run_calibrate(g, cal);
    if (c_run->parsed() && c_run->get_option("--phi-law")->count() > 0 && ra.law != "line-cubic" && ra.law != "line-soft")
      throw UsageError("--phi-law: only the line laws (line-cubic, line-soft) take an end tilt law");
    if (c_run->parsed()) return run_run(g, ra);
    if (c_dcu->parsed()) return run_dcu_command(g, dcu_verb, da);
    if (c_pil->parsed()) return run_pil(g, pa);
    if (c_station->parsed()) return run_station(g, sa);
    if (c_move->parsed()) return run_move(g, ca, ma);
    if (c_go->parsed()) return run_go(g, ca, go_preview, go_no_wait);
    for (const auto& [v, c] : verbs)
      if (c->parsed()) return run_station_verb(g, ca, v);
    if (c_status->parsed()) return run_status(g, ca, st_watch);
    if (c_home->parsed()) return run_home(g, ca);
    if (c_teach->parsed()) return run_teach(g, ca, teach_name);
    if (c_points->parsed()) return run_points(g, ca);
    if (c_jog->parsed()) return run_jog(g, ca, ja);
    if (c_program->parsed()) return run_program(g, ca, prog_file, prog_no_wait);
    if (c_log->parsed()) return run_log(g, log_verb, log_path, log_move, log_csv);

    const Robot r = load(g);

    if (c_robot->parsed()) {
      const VolumeResult vr = volume(r);
      emit(g, robot_json(r, vr), robot_text(r, vr));
      return 0;
    }

    if (c_ik->parsed()) {
      const Pose q{Vec3(parse_number("--x", ik_x, kMaxMetres), parse_number("--y", ik_y, kMaxMetres), parse_number("--z", ik_z, kMaxMetres)),
                   parse_number("--phi", ik_phi, kMaxRadians)};
      const Lengths l = inverse_kinematics(r, q);
      const auto vs = check_limits(r, q, l);
      const Singularity s = singularity(r, q);
      json j{{"l", l}, {"within_limits", vs.empty()}, {"violations", to_json(vs)}, {"singularity", to_json(s)},
             {"branch", branch_of(r, q) == Branch::working ? "working" : "mirror"}};
      std::string t = "l = " + lens(l) + " m\n";
      t += vs.empty() ? "within every limit\n" : "past limits:\n" + list_violations(vs, "  ");
      if (s.singular) t += fmt("singular pose (measure %.2e)\n", s.measure);
      emit(g, j, t);
      return 0;
    }

    if (c_fk->parsed()) {
      const Lengths l = to_lengths(parse_list("--l", fk_l, 4, kMaxMetres));
      const Branch b = fk_branch == "mirror" ? Branch::mirror : Branch::working;
      auto q = forward_kinematics(r, l, b);
      if (!q) throw RunError("fk: " + q.error().message);
      const auto vs = check_limits(r, *q, l);
      const Singularity s = singularity(r, *q);
      json j{{"x", q->p_OM.x()}, {"y", q->p_OM.y()}, {"z", q->p_OM.z()}, {"phi", q->phi}, {"branch", fk_branch},
             {"within_limits", vs.empty()}, {"violations", to_json(vs)}, {"singularity", to_json(s)}};
      std::string t = "M = " + vec(q->p_OM) + fmt(" m, phi = %.6f rad (%s branch)\n", q->phi, fk_branch.c_str());
      t += vs.empty() ? "within every limit\n" : "past limits:\n" + list_violations(vs, "  ");
      if (s.singular) t += fmt("singular pose (measure %.2e)\n", s.measure);
      emit(g, j, t);
      return 0;
    }

    if (c_pos->parsed()) {
      const Lengths l0 = to_lengths(parse_list("--from", pos_from, 4, kMaxMetres));
      const auto to = parse_list("--to", pos_to, 3, kMaxMetres);
      const Vec3 target(to[0], to[1], to[2]);
      auto q0 = forward_kinematics(r, l0);
      if (!q0) throw RunError("position: --from: " + q0.error().message);
      auto p = position(r, l0, target);
      if (!p) throw RunError("position: " + p.error().message);
      std::string reason;
      for (const auto& v : p->reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
      json j{{"reachable", p->reachable}, {"phi", p->pose.phi}, {"l", p->l}, {"reason", reason},
             {"reasons", to_json(p->reasons)}, {"nearest", to_json(p->nearest)}, {"cost", p->cost},
             {"configuration_for", p->reachable ? "target" : "nearest"}, {"start", {{"p_OM", to_json(q0->p_OM)}, {"phi", q0->phi}}}};
      if (!p->reachable) j["reason_phi"] = p->reason_phi;
      std::string t;
      if (p->reachable) {
        t = fmt("reachable: phi = %.6f rad, l = %s m, Phi = %.3e m^2\n", p->pose.phi, lens(p->l).c_str(), p->cost);
      } else {
        t = "not reachable" + fmt(" (at the closest tilt, phi = %.4f rad):\n", p->reason_phi) + list_violations(p->reasons, "  ");
        t += "nearest reachable point " + vec(p->nearest) + fmt(" m, %.1f mm away\n", (p->nearest - target).norm() * 1e3);
        t += fmt("there: phi = %.6f rad, l = %s m\n", p->pose.phi, lens(p->l).c_str());
      }
      emit(g, j, t);
      return 0;
    }

    if (c_ws->parsed()) {
      // the mirror branch only when asked for: the machine works on the branch it is assembled in
      Robot rw = r;
      if (ws_branch == "mirror") rw.spec.assembly = Branch::mirror;
      PhiChoice phi;
      if (!ws_phi.empty()) phi = parse_number("--phi", ws_phi, kMaxRadians);
      if (!ws_section.empty() && ws_out.empty()) throw UsageError("--section needs --out FILE");
      if (ws_section.empty() && !ws_out.empty()) throw UsageError("--out needs --section");
      char axis = 0;
      double value = 0;
      if (!ws_section.empty()) {
        if (ws_section.size() < 3 || ws_section[1] != '=' || std::string("xyz").find(ws_section[0]) == std::string::npos)
          throw UsageError("--section: expected z=Z, x=X or y=Y, got '" + ws_section + "'");
        axis = ws_section[0];
        value = parse_number("--section", ws_section.substr(2), kMaxMetres);
      }
      std::optional<Vec3> point;
      if (!ws_contains.empty()) {
        const auto p = parse_list("--contains", ws_contains, 3, kMaxMetres);
        point = Vec3(p[0], p[1], p[2]);
      }
      const VolumeResult vr = volume(rw, phi, ws_n);
      json j{{"volume_m3", vr.volume}, {"error_estimate_m3", vr.error_estimate}, {"grid", vr.n},
             {"bounds", {{"min", to_json(vr.min)}, {"max", to_json(vr.max)}}},
             {"phi", phi ? json(*phi) : json(nullptr)}, {"phi_range", {r.phi_range.min, r.phi_range.max}},
             {"branch", ws_branch}};
      std::string t = fmt("service area %s: %.5f m^3 (error estimate %.1e m^3)\n",
                          phi ? fmt("at phi = %.4f rad", *phi).c_str() : "over every tilt", vr.volume, vr.error_estimate);
      if (phi && !r.phi_range.contains(*phi))
        t += fmt("phi is outside the range link 4 allows, [%.4f, %.4f] rad\n", r.phi_range.min, r.phi_range.max);
      t += "bounds " + vec(vr.min) + " .. " + vec(vr.max) + " m\n";
      if (point) {
        const Membership m = classify(rw, *point, phi);
        j["inside"] = m.inside;
        j["reasons"] = to_json(m.reasons);
        j["at_phi"] = m.phi;
        t += "point " + vec(*point) + (m.inside ? fmt(" is inside (at phi = %.4f rad)\n", m.phi)
                                                : fmt(" is outside; at the closest tilt, phi = %.4f rad:\n", m.phi) +
                                                      list_violations(m.reasons, "  "));
      }
      if (!ws_mesh.empty()) {
        const Mesh mesh = boundary_mesh(rw, phi, ws_mesh_n, terminal_progress("mesh"));
        auto w = io::write_mesh(mesh, ws_mesh);
        if (!w) throw RunError(w.error().message);
        j["mesh"] = {{"file", ws_mesh}, {"vertices", mesh.vertices.size()}, {"triangles", mesh.triangles.size()}};
        t += fmt("mesh: %zu vertices, %zu triangles -> %s\n", mesh.vertices.size(), mesh.triangles.size(), ws_mesh.c_str());
      }
      if (axis) {
        const Section s = section(rw, phi, axis, value);
        auto w = io::write_section_csv(s, ws_out);
        if (!w) throw RunError(w.error().message);
        size_t pts = 0;
        for (const auto& c : s.curves) pts += c.size();
        j["section"] = {{"file", ws_out}, {"axis", std::string(1, axis)}, {"value", value}, {"curves", s.curves.size()}, {"points", pts}};
        t += fmt("section %c = %.4f: %zu curve(s), %zu points -> %s\n", axis, value, s.curves.size(), pts, ws_out.c_str());
      }
      emit(g, j, t);
      return 0;
    }

    if (c_plan->parsed()) {
      const Lengths l0 = to_lengths(parse_list("--from", pl_from, 4, kMaxMetres));
      const auto to = parse_list("--to", pl_to, 3, kMaxMetres);
      PlanOptions o;
      parse_law(pl_law, o.law);
      if (c_plan->get_option("--phi-law")->count() > 0 && o.law != Law::line_cubic && o.law != Law::line_soft)
        throw UsageError("--phi-law: only the line laws (line-cubic, line-soft) take an end tilt law");
      o.phi_law = pl_philaw == "eq17" ? PhiLaw::eq17 : PhiLaw::positioning;
      if (!pl_mu.empty()) {
        if (o.phi_law != PhiLaw::eq17) throw UsageError("--mu needs --phi-law eq17");
        o.mu = parse_number("--mu", pl_mu);
        if (o.mu <= -12) throw UsageError("--mu: expected a value > -12 (phi(T) = 12 phi0 / (12 + mu))");
      }
      o.T = parse_duration(pl_T, o.law);
      o.payload = parse_payload(pl_payload);
      o.dt = parse_number("--dt", pl_dt);
      if (o.dt < 1e-4 || o.dt > 10) throw UsageError("--dt: expected a step in [1e-4, 10] s");
      if (o.T && *o.T / o.dt > 1e6) throw UsageError("--dt: T / dt must be at most 1e6 samples");
      o.hold_forces = pl_hold;
      if (!pl_hold_fraction.empty()) o.hold_fraction = parse_hold_fraction(pl_hold_fraction, pl_hold);
      auto p = plan(r, l0, Vec3(to[0], to[1], to[2]), o);
      if (!p) throw RunError("plan: " + p.error().message);
      json j = plan_json(*p);
      // no duration works: there is no trajectory to write (the slow move analysed is not the plan)
      if (!p->T_found && (!pl_csv.empty() || !pl_report.empty())) {
        std::fprintf(stderr, "tripod: plan: %s: no trajectory written%s%s\n", p->least_T_note.c_str(),
                     pl_csv.empty() ? "" : (" to " + pl_csv).c_str(), pl_report.empty() ? "" : ", no report");
        pl_csv.clear(), pl_report.clear();
      }
      if (!pl_csv.empty()) {
        auto w = io::write_trajectory_csv(r, p->trajectory, o.payload, o.dt, pl_csv);
        if (!w) throw RunError(w.error().message);
        j["csv"] = pl_csv;
      }
      if (!pl_report.empty()) {
        ReportParts rp;
        rp.title = fmt("tripod plan: %s to %s m", law_name(p->law), vec(Vec3(to[0], to[1], to[2])).c_str());
        rp.source = g.command_line;
        rp.laws.emplace_back(law_name(p->law), io::trajectory_table(r, p->trajectory, o.payload, o.dt));
        rp.plans = json::array({plan_json(*p)});
        rp.text = plan_text(*p);
        complete_from_robot(r, rp);
        write_report(r, rp, pl_report);
        j["report"] = pl_report;
      }
      emit(g, j, plan_text(*p));
      return 0;
    }

    if (c_dyn->parsed()) {
      const auto qv = parse_list("--q", dy_q, 4, kMaxMetres);
      const Pose q{Vec3(qv[0], qv[1], qv[2]), qv[3]};
      const double payload = parse_payload(dy_payload);
      if (dy_qdd.empty() == dy_F.empty()) throw UsageError("dynamics: give exactly one of --qdd and --F");
      if (!dy_qdd.empty()) {
        const auto a = parse_list("--qdd", dy_qdd, 4);
        auto F = inverse_dynamics(r, q, Vec4(a[0], a[1], a[2], a[3]), payload);
        if (!F) throw RunError("dynamics: " + F.error().message);
        emit(g, json{{"F", {(*F)[0], (*F)[1], (*F)[2], (*F)[3]}}},
             fmt("F = (%.3f, %.3f, %.3f, %.3f) N\n", (*F)[0], (*F)[1], (*F)[2], (*F)[3]));
      } else {
        const auto f = parse_list("--F", dy_F, 4);
        auto a = forward_dynamics_checked(r, q, Vec4(f[0], f[1], f[2], f[3]), payload);
        if (!a) throw RunError("dynamics: " + a.error().message);
        emit(g, json{{"qdd", {(*a)[0], (*a)[1], (*a)[2], (*a)[3]}}},
             fmt("qdd = (%.6f, %.6f, %.6f) m/s^2, %.6f rad/s^2\n", (*a)[0], (*a)[1], (*a)[2], (*a)[3]));
      }
      return 0;
    }

    if (c_sim->parsed()) {
      const Lengths l0 = to_lengths(parse_list("--from", si_from, 4, kMaxMetres));
      const auto to = parse_list("--to", si_to, 3, kMaxMetres);
      PlanOptions o;
      parse_law(si_law, o.law);
      o.T = parse_duration(si_T, o.law);
      sim::SimOptions so;
      o.payload = so.payload = parse_payload(si_payload);
      const double seed = parse_number("--seed", si_seed);
      if (seed < 0 || seed != std::floor(seed) || seed > 4e9) throw UsageError("--seed: expected a whole number >= 0");
      so.seed = static_cast<unsigned>(seed);
      so.contour = !si_independent;
      so.single_precision = !si_double;
      so.platform_target = parse_number("--yaw", si_yaw);
      if (std::abs(so.platform_target) > 3.1) throw UsageError("--yaw: expected an angle within +-3.1 rad");
      for (const auto& f : si_faults) {
        sim::Fault fl;
        if (!sim::parse_fault(f, fl)) throw UsageError("--fault: expected KIND:LINK@T (KIND sensor-open, sensor-short, stall, overload) or lost-commands@T, got '" + f + "'");
        if (fl.kind == sim::Fault::Kind::turntable || fl.kind == sim::Fault::Kind::epos_line)
          throw UsageError("--fault: " + f + " needs the turntable's EPOS, which simulate does not model (tripod dcu-sim does)");
        so.faults.push_back(fl);
      }
      for (const auto& sl : si_slow) {
        const auto v = parse_list("--slow", sl.size() > 2 && sl[1] == ':' ? std::string(1, sl[0]) + "," + sl.substr(2) : sl, 2);
        if (v[0] < 1 || v[0] > 4 || v[0] != std::floor(v[0]) || v[1] < 0) throw UsageError("--slow: expected LINK:NEWTONS, LINK 1..4, NEWTONS >= 0");
        so.extra_load[static_cast<int>(v[0]) - 1] = v[1];
      }
      o.hold_forces = si_hold;
      if (!si_hold_fraction.empty()) o.hold_fraction = parse_hold_fraction(si_hold_fraction, si_hold);
      if (!si_start.empty()) so.start = to_lengths(parse_list("--start", si_start, 4, kMaxMetres));
      o.find_least_T = false;
      // planned 2.5 mm inside the ranges, where the DCU's soft limits begin
      auto rx = host::executable_robot(r);
      if (!rx) throw RunError("simulate: " + rx.error().message);
      auto p = plan(*rx, l0, Vec3(to[0], to[1], to[2]), o);
      if (!p) throw RunError("simulate: " + p.error().message);
      // (an infeasible move of a given duration is simulated, to see what it does; a move with no
      // duration at all has no trajectory to simulate)
      if (!p->T_found) throw UsageError("simulate: " + p->least_T_note + std::string(o.law == Law::fastest ? "" : " (give --T to simulate a move of that duration)"));
      auto res = sim::simulate_closed_loop(r, p->trajectory, so);
      if (!res) throw RunError("simulate: " + res.error().message);
      json faults = json::array();
      std::string ft;
      for (const auto& f : res->faults) {
        faults.push_back({{"kind", sim::fault_name(f.fault.kind)}, {"link", f.fault.link}, {"t", f.fault.t},
                          {"t_safe", f.t_safe >= 0 ? json(f.t_safe) : json(nullptr)},
                          {"time_to_safe_state", f.t_safe >= 0 ? json(f.t_safe - f.fault.t) : json(nullptr)},
                          {"t_stopped", f.t_stopped >= 0 ? json(f.t_stopped) : json(nullptr)}, {"status", f.status},
                          {"t_driven", f.t_driven >= 0 ? json(f.t_driven) : json(nullptr)},
                          {"time_driven_to_safe_state",
                           f.t_safe >= 0 && f.t_driven >= 0 ? json(f.t_safe - std::max(f.t_driven, f.fault.t)) : json(nullptr)}});
        ft += fmt("  fault %s", sim::fault_name(f.fault.kind)) +
              (f.fault.kind == sim::Fault::Kind::lost_commands ? std::string() : fmt(" on link %d", f.fault.link)) +
              fmt(" at %.3f s: ", f.fault.t) +
              (f.t_safe >= 0 ? fmt("safe state %.3f s later, rods at rest %.3f s later", f.t_safe - f.fault.t, f.t_stopped - f.fault.t)
                             : std::string("no safe state")) +
              (f.t_safe >= 0 && f.t_driven >= 0 ? fmt(" (%.3f s after its duty reached 0.3)\n", f.t_safe - std::max(f.t_driven, f.fault.t))
                                                : std::string("\n"));
      }
      json j{{"law", law_name(p->law)}, {"T", p->T}, {"plan_feasible", p->analysis.feasible},
             {"refused", res->refused},
             {"contour_error_max", res->contour_max}, {"contour_error_rms", res->contour_rms},
             {"final_error", res->final_error},
             {"link_error_max", {res->link_error_max[0], res->link_error_max[1], res->link_error_max[2], res->link_error_max[3]}},
             {"link_error_rms", {res->link_error_rms[0], res->link_error_rms[1], res->link_error_rms[2], res->link_error_rms[3]}},
             {"t_done", res->t_done >= 0 ? json(res->t_done) : json(nullptr)}, {"faults", faults},
             {"commands_outside_limits", res->commands_outside_limits}, {"final_status", res->final_status},
             {"contour_control", so.contour}, {"dcu_precision", so.single_precision ? "float" : "double"},
             {"yaw", res->yaw}, {"world_final", to_json(res->world_final)}};
      std::string t;
      if (!res->refused.empty()) {
        t = res->refused + "\n";
      } else {
        t = fmt("%s, T = %.3f s, %s, DCU in %s\n", law_name(p->law), p->T, so.contour ? "contour control" : "independent loops",
                so.single_precision ? "float" : "double");
        t += fmt("  contour error  max %.3f mm, RMS %.3f mm\n", res->contour_max * 1e3, res->contour_rms * 1e3);
        t += fmt("  final error    %.3f mm%s\n", res->final_error * 1e3, res->t_done >= 0 ? fmt(" (done at %.3f s)", res->t_done).c_str() : " (not done)");
        t += fmt("  link error     max %.3f %.3f %.3f %.3f mm (program at the same time)\n", res->link_error_max[0] * 1e3,
                 res->link_error_max[1] * 1e3, res->link_error_max[2] * 1e3, res->link_error_max[3] * 1e3);
        t += ft;
        t += fmt("  commands outside the limits: %d\n", res->commands_outside_limits);
      }
      if (!si_csv.empty() || !si_compare.empty() || !si_telemetry.empty()) {
        if (!si_csv.empty()) {
          std::ostringstream f;
          f << io::kTrajectoryHeader << "\n";
          for (const auto& rec : res->records) {
            f << fmt("%.4f", rec.t);
            for (double v : rec.measured) f << fmt(",%.9f", v);
            for (double v : rec.rates) f << fmt(",%.9g", v);
            f << fmt(",%.9f,%.9f,%.9f,%.9f", rec.actual.x(), rec.actual.y(), rec.actual.z(), rec.phi);
            for (double v : rec.force) f << fmt(",%.6f", v);
            f << "\n";
          }
          if (auto w = io::write_output(si_csv, f.str()); !w) throw RunError(w.error().message);
          j["csv"] = si_csv;
        }
        if (!si_telemetry.empty()) {
          std::ostringstream f;
          f << host::kTelemetryHeader << "\n";
          for (const auto& row : res->telemetry) f << host::telemetry_line(row) << "\n";
          if (auto w = io::write_output(si_telemetry, f.str()); !w) throw RunError(w.error().message);
          j["telemetry_csv"] = si_telemetry;
        }
        if (!si_compare.empty()) {
          std::ostringstream f;
          f << "t,program_l1,program_l2,program_l3,program_l4,measured_l1,measured_l2,measured_l3,measured_l4,contour_error,progress,yaw,status\n";
          for (const auto& rec : res->records) {
            f << fmt("%.4f", rec.t);
            for (double v : rec.program) f << fmt(",%.9f", v);
            for (double v : rec.measured) f << fmt(",%.9f", v);
            f << fmt(",%.9g,%.6f,%.6f,%u\n", rec.contour_error, rec.progress, rec.yaw, rec.status);
          }
          if (auto w = io::write_output(si_compare, f.str()); !w) throw RunError(w.error().message);
          j["compare"] = si_compare;
        }
      }
      if (!si_report.empty()) {
        ReportParts rp;
        rp.title = fmt("tripod simulate: %s, %s", law_name(p->law), so.contour ? "contour control" : "independent loops");
        rp.source = g.command_line;
        rp.laws.emplace_back(std::string(law_name(p->law)) + " (program)", io::trajectory_table(*rx, p->trajectory, so.payload, 0.01));
        if (!res->records.empty()) {
          rp.laws.emplace_back("measured", measured_table(res->records));
          rp.closed_loop = closed_loop_table(res->records);
          rp.closed_loop_label = law_name(p->law);
        }
        rp.plans = json::array({plan_json(*p)});
        rp.plans[0]["law"] = rp.laws.front().first;
        rp.text = t;
        complete_from_robot(r, rp);
        write_report(r, rp, si_report);
        j["report"] = si_report;
      }
      emit(g, j, t);
      return 0;
    }

    if (c_id->parsed()) {
      if (id_masses) {
        // the masses of eq. 3 from telemetry (tripod/masses.hpp), or the move that makes them observable
        if (!id_readings.empty()) throw UsageError("identify --masses: --readings is the geometry's (give --from LOG or --design)");
        if (id_design == !id_from.empty()) throw UsageError("identify --masses: give one of --from LOG and --design");
        if (!id_move.empty() && id_from.empty()) throw UsageError("identify --masses: --move goes with --from LOG");
        if (id_design && !id_out.empty()) throw UsageError("identify --masses: --out goes with --from LOG (the design identifies nothing)");
        if (!id_design && (!id_payload_range.empty() || !id_mA_range.empty() || !id_cycles.empty()))
          throw UsageError("identify --masses: --payload-range, --m-A-range and --cycles go with --design");
        auto kg = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
        auto mass_json = [&](const MassValue& m) {
          return json{{"observable", m.observable}, {"value", kg(m.value)}, {"stddev", kg(m.stddev)}, {"stddev_fit", kg(m.stddev_fit)},
                      {"lo", kg(m.lo)}, {"hi", kg(m.hi)}, {"why", m.why}};
        };
        if (id_design) {
          auto range = [](const std::string& name, const std::string& v, double dflt) {
            if (v.empty()) return std::array<double, 2>{dflt, dflt};
            const auto p = parse_list(name, v, 2);
            if (!(p[0] >= 0 && p[1] >= p[0] && p[1] <= 1000)) throw UsageError(name + ": expected LO,HI [kg], 0 <= LO <= HI <= 1000, got '" + v + "'");
            return std::array<double, 2>{p[0], p[1]};
          };
          MassDesignOptions o;
          const auto pg = range("--payload-range", id_payload_range, r.spec.m_G), pa = range("--m-A-range", id_mA_range, r.spec.m_A);
          if (!(pa[0] > 0)) throw UsageError("--m-A-range: m_A must be above 0 kg");
          o.payload_min = pg[0], o.payload_max = pg[1], o.m_A_min = pa[0], o.m_A_max = pa[1];
          if (!id_cycles.empty()) {
            const double n = parse_number("--cycles", id_cycles);
            if (!(n >= 1 && n <= 1000 && n == std::floor(n))) throw UsageError("--cycles: expected a whole number in [1, 1000], got '" + id_cycles + "'");
            o.max_cycles = static_cast<int>(n), o.target_relative_error = 1e-9;  // (exactly n)
          }
          auto d = design_mass_move(r, o);
          if (!d) throw RunError("identify --masses --design: " + d.error().message);
          const double per_cycle = d->T_out + d->T_back;
          auto end_json = [](const Lengths& l, const Pose& q) { return json{{"l", l}, {"p_OM", to_json(q.p_OM)}, {"phi", q.phi}}; };
          auto pred_json = [&](const MassPrediction& p) {
            return json{{"stddev_gripper", kg(p.stddev_M)}, {"stddev_m_A", kg(p.stddev_A)}, {"condition", kg(p.condition)},
                        {"observable_gripper", p.observable_M}, {"observable_m_A", p.observable_A}};
          };
          json j{{"start", end_json(d->start, d->q_start)}, {"end", end_json(d->end, d->q_end)}, {"T_out", d->T_out}, {"T_back", d->T_back},
                 {"cycles", d->cycles}, {"duration", d->cycles * per_cycle}, {"payload_range", pg}, {"m_A_range", pa},
                 {"prediction", pred_json(d->prediction)}, {"one_cycle", pred_json(d->one_cycle)},
                 {"candidates_scored", d->evaluated}, {"certified", d->certified}};
          auto csv = [](const Lengths& l) { return fmt("%.5f,%.5f,%.5f,%.5f", l[0], l[1], l[2], l[3]); };
          const std::string A = csv(d->start), B = csv(d->end);
          const bool box = pg[0] < pg[1] || pa[0] < pa[1];
          std::string t = box ? fmt("designed identification move, feasible for m_G %g..%g kg and m_A %g..%g kg (each leg certified at the four corners):\n",
                                    pg[0], pg[1], pa[0], pa[1])
                              : fmt("designed identification move, feasible for m_G %g kg and m_A %g kg (each leg certified):\n", pg[0], pa[0]);
          t += "  A: l = " + lens(d->start) + " m, M = " + vec(d->q_start.p_OM) + fmt(" m, phi = %.4f rad\n", d->q_start.phi);
          t += "  B: l = " + lens(d->end) + " m, M = " + vec(d->q_end.p_OM) + fmt(" m, phi = %.4f rad\n", d->q_end.phi);
          t += fmt("  A -> B in %.3f s, back in %.3f s (link-sine), %d cycles: %.1f min of moving\n", d->T_out, d->T_back, d->cycles, d->cycles * per_cycle / 60);
          auto pred = [&](const MassPrediction& p) {
            return fmt("m + m_G +- %.3f kg, m_A +- %.3f kg, conditioning %.3g", p.stddev_M, p.stddev_A, p.condition);
          };
          t += fmt("  predicted at the robot file's masses (%g + %g kg at M, %g kg at A), from the duties' noise alone (the model's own error, "
                   "%g %% of m_A, comes on top):\n", r.spec.m, r.spec.m_G, r.spec.m_A, 100 * MassOptions{}.model_error_A);
          t += "    one cycle: " + pred(d->one_cycle) + "\n    all " + std::to_string(d->cycles) + ": " + pred(d->prediction) + "\n";
          t += "  to run it through the station, then identify from its log:\n";
          t += "    tripod move --lengths " + A + " --yes\n";
          t += fmt("    %d times: tripod move --lengths %s --T %.3f --yes; tripod move --lengths %s --T %.3f --yes\n", d->cycles, B.c_str(), d->T_out,
                   A.c_str(), d->T_back);
          t += "    tripod identify --masses --from LOG\n";
          emit(g, j, t);
          return 0;
        }
        // the telemetry: a station's log (SQLite) or a telemetry CSV (tripod run/simulate --telemetry, tripod log export)
        auto head = io::first_line(id_from);
        if (!head) throw RunError("identify --masses: " + head.error().message);
        std::map<double, DriveSample> by_time;  // (in time order, each sample once)
        std::string source;
        const double rate = r.spec.dcu.rate_hz;
        if (head->rfind("SQLite format 3", 0) == 0) {
          auto s = host::read_log(id_from);
          if (!s) throw RunError("identify --masses: " + s.error().message);
          std::vector<std::pair<uint32_t, uint32_t>> spans;
          if (id_move.empty()) {
            spans.push_back({0, UINT32_MAX});
            source = fmt("every sample of %s (%zu moves)", id_from.c_str(), s->moves.size());
          } else {
            // N, N,M,... or N-M
            std::vector<int64_t> ids;
            size_t at = 0;
            while (at <= id_move.size()) {
              const size_t comma = std::min(id_move.find(',', at), id_move.size());
              const std::string part = id_move.substr(at, comma - at);
              const size_t dash = part.find('-', 1);
              const double a = parse_number("--move", dash == std::string::npos ? part : part.substr(0, dash));
              const double b = dash == std::string::npos ? a : parse_number("--move", part.substr(dash + 1));
              if (!(a >= 1 && b >= a && a == std::floor(a) && b == std::floor(b) && b - a < 100000))
                throw UsageError("--move: expected N, N,M,... or N-M (moves from 1), got '" + id_move + "'");
              for (double k = a; k <= b; ++k) ids.push_back(static_cast<int64_t>(k));
              at = comma + 1;
            }
            for (const int64_t id : ids) {
              const host::LogMove* m = nullptr;
              for (const auto& x : s->moves)
                if (x.id == id) m = &x;
              if (!m) throw UsageError(fmt("--move: no move %lld in %s (it has %zu)", static_cast<long long>(id), id_from.c_str(), s->moves.size()));
              if (!m->first_seq) throw UsageError(fmt("--move: move %lld of %s has no telemetry", static_cast<long long>(id), id_from.c_str()));
              spans.push_back({m->first_seq, m->last_seq ? m->last_seq : UINT32_MAX});
            }
            source = fmt("move%s %s of %s", ids.size() > 1 ? "s" : "", id_move.c_str(), id_from.c_str());
          }
          for (const auto& [first, last] : spans) {
            auto rows = host::read_log_samples(id_from, first, last);
            if (!rows) throw RunError("identify --masses: " + rows.error().message);
            for (const auto& row : *rows) {
              DriveSample x;
              x.t = double(row.m.tick) / rate;
              for (int i = 0; i < 4; ++i) x.l[i] = row.m.measured[i], x.duty[i] = row.m.duty[i], x.reference[i] = row.m.reference[i];
              by_time[x.t] = x;
            }
          }
        } else {
          if (!id_move.empty()) throw UsageError("identify --masses: --move picks moves of a station's log; " + id_from + " is a CSV");
          // (tripod log export adds the status in words, the one column that is not a number: left out)
          auto read = io::read_input(id_from, io::kMaxTableBytes);
          if (!read) throw RunError("identify --masses: " + read.error().message);
          std::string text = read.value();
          const std::string words = ",status_words";
          const std::string header = text.substr(0, text.find('\n'));
          if (header.size() >= words.size() && header.compare(header.size() - words.size(), words.size(), words) == 0) {
            std::string kept;
            kept.reserve(text.size());
            for (size_t at = 0; at < text.size();) {
              const size_t end = std::min(text.find('\n', at), text.size());
              const std::string ln = text.substr(at, end - at);
              const size_t comma = ln.rfind(',');
              kept += comma == std::string::npos ? ln : ln.substr(0, comma);
              kept += '\n';
              at = end + 1;
            }
            text = kept;
          }
          auto tab = io::parse_table_csv(text, id_from);
          if (!tab) throw RunError("identify --masses: " + tab.error().message);
          auto col = [&](const std::string& name, bool needed) {
            const int k = tab->index(name);
            if (k < 0 && needed)
              throw RunError("identify --masses: " + id_from + ": no column " + name + " (expected a telemetry CSV: tripod run or simulate --telemetry, tripod log export)");
            return k;
          };
          const int kt = col("tick", false) >= 0 ? col("tick", false) : col("t", true);
          const double per = tab->index("tick") >= 0 ? 1 / rate : 1;
          int kl[4], ku[4], kr[4];
          for (int i = 0; i < 4; ++i) {
            const std::string n = std::to_string(i + 1);
            kl[i] = col("measured_l" + n, true), ku[i] = col("duty" + n, true), kr[i] = col("reference_l" + n, false);
          }
          for (size_t row = 0; row < tab->rows(); ++row) {
            DriveSample x;
            x.t = tab->cols[kt][row] * per;
            for (int i = 0; i < 4; ++i) {
              x.l[i] = tab->cols[kl[i]][row], x.duty[i] = tab->cols[ku[i]][row];
              x.reference[i] = kr[i] >= 0 ? tab->cols[kr[i]][row] : 0.0;
            }
            if (!std::isfinite(x.t)) throw RunError(fmt("identify --masses: %s: row %zu: its time is not a number", id_from.c_str(), row + 1));
            by_time[x.t] = x;
          }
          source = id_from;
        }
        std::vector<DriveSample> samples;
        samples.reserve(by_time.size());
        for (const auto& [tt, x] : by_time) samples.push_back(x);
        auto e = estimate_masses(r, samples);
        if (!e) throw RunError("identify --masses: " + id_from + ": " + e.error().message);
        json rods = json::array();
        for (int i = 0; i < 4; ++i)
          rods.push_back({{"link", i + 1}, {"windows", e->windows[i]}, {"against_load", e->informative[i]}, {"with_load", e->helped[i]},
                          {"used", e->used[i]}, {"rms", e->rms[i]}});
        json j{{"source", source}, {"samples", samples.size()}, {"samples_with_pose", e->samples},
               {"gripper", mass_json(e->gripper)}, {"payload", mass_json(e->payload)}, {"m_A", mass_json(e->base)},
               {"m", r.spec.m}, {"z", MassOptions{}.z}, {"correlation", e->correlation}, {"condition", kg(e->condition)},
               {"lag", e->lag}, {"rods", rods}};
        auto line = [&](const std::string& name, const MassValue& m) {
          if (!m.observable) return fmt("  %s: not observable: %s\n", name.c_str(), m.why.c_str());
          return fmt("  %s = %.3f kg +- %.3f (95 %%: %.3f .. %.3f)\n", name.c_str(), m.value, m.stddev, m.lo, m.hi);
        };
        std::string t = fmt("masses from %zu telemetry samples (%s):\n", samples.size(), source.c_str());
        t += line("m + m_G (at the gripper M)", e->gripper);
        t += line("m_G (the payload; m = " + fmt("%g", r.spec.m) + " kg, the robot file's)", e->payload);
        t += line("m_A (the tilting base's share at its hinge A)", e->base);
        if (std::isfinite(e->condition))
          t += fmt("  conditioning %.3g (the information on both, scaled by the robot file's %g and %g kg), correlation %.2f\n", e->condition,
                   r.spec.m + r.spec.m_G, r.spec.m_A, e->correlation);
        t += "  windows against the load / with it, per link:";
        for (int i = 0; i < 4; ++i) t += fmt(" %d/%d%s", e->informative[i], e->helped[i], e->used[i] ? "" : " (not used)");
        t += "\n";
        if (!id_out.empty()) {
          // the masses the move made observable; the others as the robot file had them
          if (!e->payload.observable && !e->base.observable) throw RunError("identify --masses: --out: neither mass is observable from this telemetry: nothing to write");
          if (id_out == g.config) throw UsageError("identify: --out names the robot file itself: write a new one");
          write_robot_file(g.config, id_out, "tripod identify --masses --from " + id_from, [&](YAML::Node& root) {
            if (e->payload.observable) root["masses"]["m_G"] = e->payload.value;
            if (e->base.observable) root["masses"]["m_A"] = e->base.value;
          });
          j["robot_file"] = id_out;
          t += "wrote " + id_out + "\n";
        }
        emit(g, j, t);
        return 0;
      }
      if (id_readings.empty()) throw UsageError("identify: give --readings FILE (the geometry) or --masses (the masses)");
      if (!id_from.empty() || !id_move.empty() || id_design || !id_payload_range.empty() || !id_mA_range.empty() || !id_cycles.empty())
        throw UsageError("identify: --from, --move, --design, --payload-range, --m-A-range and --cycles go with --masses");
      if (!id_out.empty() && id_out == g.config) throw UsageError("identify: --out names the robot file itself: write a new one");
      auto rd = io::load_readings(id_readings);
      if (!rd) throw RunError(rd.error().message);
      if (rd->size() == 1) {
        if (!id_out.empty()) throw UsageError("identify: --out needs several readings (one fixes OB and OA only)");
        auto one = identify_one(rd->front(), r.spec.DK);
        if (!one) throw RunError("identify: " + one.error().message);
        auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
        json j{{"readings", 1}, {"OB", one->OB}, {"OA", one->OA}, {"OA_alternative", opt(one->OA_alternative)},
               {"DK_assumed", one->DK_assumed}, {"OK", opt(one->OK)}, {"OK_alternative", opt(one->OK_alternative)},
               {"note", "one reading fixes OB and OA; OK follows only for an assumed DK (the robot file's)"}};
        std::string t = fmt("from one reading: OB = %.4f m, OA = %.4f m\n", one->OB, one->OA);
        if (one->OA_alternative)
          t += fmt("  (link 1's equation has a second positive root, OA = %.4f m: one reading cannot tell)\n", *one->OA_alternative);
        t += one->OK ? fmt("with DK = %.4f m assumed: OK = %.4f m\n", one->DK_assumed, *one->OK)
                     : fmt("with DK = %.4f m assumed, link 4 cannot reach: no OK\n", one->DK_assumed);
        emit(g, j, t);
        return 0;
      }
      const Geometry g0{r.spec.OB, r.spec.OA, r.spec.OK, r.spec.DK};
      auto fit = fit_geometry(*rd, g0);
      if (!fit) throw RunError("identify: " + fit.error().message);
      json res = json::array();
      for (const auto& v : fit->residuals) res.push_back(v);
      json j{{"readings", rd->size()}, {"OB", fit->g.OB}, {"OA", fit->g.OA}, {"OK", fit->g.OK}, {"DK", fit->g.DK},
             {"stddev", {{"OB", fit->stddev[0]}, {"OA", fit->stddev[1]}, {"OK", fit->stddev[2]}, {"DK", fit->stddev[3]}}},
             {"residuals", res}, {"rms", fit->rms}, {"max_abs", fit->max_abs}, {"condition", fit->condition},
             {"iterations", fit->iterations}};
      std::string t = fmt("least squares over %zu readings (%d iterations):\n", rd->size(), fit->iterations);
      const char* names[4] = {"OB", "OA", "OK", "DK"};
      const double vals[4] = {fit->g.OB, fit->g.OA, fit->g.OK, fit->g.DK};
      for (int i = 0; i < 4; ++i) t += fmt("  %s = %.5f m  +- %.1e\n", names[i], vals[i], fit->stddev[i]);
      t += fmt("residuals: rms %.2e m, max %.2e m\n", fit->rms, fit->max_abs);
      if (!id_out.empty()) {
        write_robot_file(g.config, id_out, "tripod identify --readings " + id_readings, [&](YAML::Node& root) {
          for (int i = 0; i < 4; ++i) root["geometry"][names[i]] = vals[i];
        });
        j["robot_file"] = id_out;
        t += "wrote " + id_out + "\n";
      }
      emit(g, j, t);
      return 0;
    }
  } catch (const UsageError& e) {
    std::cerr << "tripod: error: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const RunError& e) {
    std::cerr << "tripod: error: " << one_line(e.what()) << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "tripod: error: out of memory (an input far larger than the tool needs?)\n";
    return 1;
  } catch (const std::exception& e) {
    // (a library's own text does not reach the user; a bug report can name the kind)
    std::cerr << "tripod: error: an unexpected failure (" << one_line(typeid(e).name()) << "); please report it\n";
    return 1;
  }
  return 0;
}
