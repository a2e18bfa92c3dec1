#pragma once
// The control system's commands: tripod keygen, dcu-sim (the virtual DCU), run (the PC's control
// program) and dcu status|hold|resume|stop|estop|clear. Exit codes of run and dcu: 0 completed (or the
// command applied), 2 bad input, 3 no connection or the authentication or handshake refused, 4 the DCU
// faulted (or refused the command), 5 interrupted; 1 a robot file or output file.

#include <cstdint>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "app.hpp"
#include "commands/plan_options.hpp"
#include "dcu/core.hpp"
#include "host/telemetry.hpp"

namespace tripod::cli {

//! The DCU's faults by their status bits, in the order their names are given (run, dcu, dcu-sim, the
//! station): the one table of their names.
inline constexpr std::pair<uint32_t, const char*> kFaultKinds[] = {
    {dcu::kFaultSensor, "sensor"},     {dcu::kFaultStall, "stall"}, {dcu::kFaultDriver, "driver"},
    {dcu::kFaultWatchdog, "watchdog"}, {dcu::kFaultEstop, "estop"}, {dcu::kFaultTurntable, "turntable"}};

struct DcuSimArgs {
  std::string key, listen, pty, start, seed = "1", speed = "1", exit_after, ready, telemetry, payload, watchdog;
  std::vector<std::string> faults, slow;
  std::string flash, sensor_error, turntable_offset, home_switch;
  bool unconfigured = false;
};
int run_dcu_sim(const Globals& g, const DcuSimArgs& a);

struct LinkArgs {
  std::string dcu, key, pcap;
};

struct RunArgs {
  LinkArgs link;
  std::string to;
  PlanArgs plan;         //!< the move's options (commands/plan_options.hpp)
  bool nearest = false;  //!< a target outside the service area: the nearest reachable point instead of a refusal
  std::string telemetry, report, yaw;
  std::string realtime;  //!< SCHED_FIFO priority 1..99 with the memory locked (empty: as started)
};
int run_run(const Globals& g, const RunArgs& a);

int run_dcu_command(const Globals& g, const std::string& verb, const LinkArgs& a);

//! This process under SCHED_FIFO at `priority` with its memory locked (both or neither); a RunError
//! begun with `what` (the command) when refused (run --realtime, station --realtime).
void go_realtime(int priority, const std::string& what);
//! --realtime P: a SCHED_FIFO priority 1..99, 0 when not given (run, station).
int parse_realtime(const std::string& text);

int run_keygen(const Globals& g, const std::string& out);
//! tripod key-record: the key's record for the DCU's flash sector (firmware/key_record.hpp).
int run_key_record(const Globals& g, const std::string& key, const std::string& out);

struct PilArgs {
  std::string to, seed = "1", start, firmware, qemu, telemetry, yaw, trace;
  PlanArgs plan;  //!< the move's options: --law, --T, --payload, --hold-forces, --hold-fraction
  // serving the firmware's host link on a pseudo-terminal, for tripod run (instead of a move)
  std::string pty, key, speed, exit_after, ready;  // (speed: 0.1 when empty)
  std::string flash;  // with --pty: the configuration's flash sector as a file
};
//! SIGINT and SIGTERM end a wait at once and set interrupted(); the steady clock [s].
void catch_interrupts();
bool interrupted();
double steady_seconds();

//! --yaw: empty (the turntable is not commanded), else an angle within the DCU's default limits.
std::optional<double> parse_yaw(const std::string& s);
//! tripod pil: the firmware in QEMU with the plant in the loop, a move on it, and the same on the virtual DCU.
int run_pil(const Globals& g, const PilArgs& a);

//! The telemetry CSV's text (host::telemetry_columns(), io/csv.hpp's policy); with words (one a row), a
//! last column status_words of them.
std::string telemetry_csv(const std::vector<host::TelemetryRow>& rows, const std::vector<std::string>* words = nullptr);
//! Writes a telemetry CSV whole, or not at all.
void write_telemetry_csv(const std::string& path, const std::vector<host::TelemetryRow>& rows);
//! Writes a file's text whole, or not at all (a RunError with the reason otherwise).
void write_text(const std::string& path, const std::string& text);
//! The same for a text that may have failed to be made (an io::csv_table, say): its error as a RunError.
void write_text(const std::string& path, const Outcome<std::string>& text);

}  // namespace tripod::cli
