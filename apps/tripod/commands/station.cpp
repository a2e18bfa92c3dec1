// tripod station: the operator's station, one host that owns the DCU and serves clients (station.cpp
// beside main.cpp, docs/station.md).
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class StationCommand : public Command {
  StationArgs a_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--dcu", a_.link.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
    s.add_option("--key", a_.link.key, "key file (tripod keygen)")->required();
    s.add_option("--listen", a_.listen, "http://HOST:PORT to serve on (loopback unless --allow-remote)")->capture_default_str();
    s.add_option("--log", a_.log_dir, "folder for this run's log (a new SQLite file)")->capture_default_str();
    s.add_option("--token-file", a_.token_file, "where to write the clients' token (mode 0600; default in the runtime folder)");
    s.add_option("--points", a_.points, "the taught points file (YAML)")->capture_default_str();
    s.add_flag("--allow-remote", a_.allow_remote, "allow a listen address other than loopback (needs --token-file)");
    s.add_option("--exit-after", a_.exit_after, "stop after this many seconds of wall time");
    s.add_option("--ready", a_.ready, "write the station's URL to this file once it serves");
    s.add_option("--realtime", a_.realtime, "run first on the processor: SCHED_FIFO at this priority (1..99), the memory locked");
  }
  int run(const Invocation& in) override { return run_station(in.g, a_); }
};

}  // namespace

std::unique_ptr<Command> make_station_command() { return std::make_unique<StationCommand>(); }

}  // namespace tripod::cli
