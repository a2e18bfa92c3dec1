// tripod dcu-sim: the virtual DCU, the DCU's own code on the simulated machine, over UDP or a
// pseudo-terminal (the work in control.cpp).
#include "commands.hpp"

#include "../control.hpp"

namespace tripod::cli {

namespace {

class DcuSimCommand : public Command {
  DcuSimArgs a_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--key", a_.key, "key file (tripod keygen)")->required();
    s.add_option("--listen", a_.listen, "udp://HOST:PORT to listen on");
    s.add_option("--pty", a_.pty, "create a pseudo-terminal and link it at PATH");
    s.add_option("--start", a_.start, "the rods' lengths at start-up L1,L2,L3,L4 [m] (default the paper's initial reading)");
    s.add_option("--seed", a_.seed, "noise seed")->capture_default_str();
    s.add_option("--speed", a_.speed, "the DCU's clock this many times the wall clock's (its watchdog and telemetry too)")->capture_default_str();
    s.add_option("--watchdog", a_.watchdog, "the link watchdog [s of the DCU's time] (default the machine's, 0.1 s); a test at --speed S may give S x 0.1 for the wall-clock budget of a real machine");
    s.add_option("--exit-after", a_.exit_after, "stop after this many seconds of wall-clock time");
    s.add_option("--ready", a_.ready, "write the link's address to FILE once listening");
    s.add_option("--telemetry", a_.telemetry, "at exit, every telemetry sample the unit made, as CSV");
    s.add_option("--payload", a_.payload, "carried mass [kg] (default none)");
    s.add_option("--fault", a_.faults, "KIND[:LINK]@T, T from start-up: sensor-open, sensor-short, stall, overload; lost-commands, turntable (the EPOS reports a fault), epos-line (its serial line goes dead)");
    s.add_option("--slow", a_.slow, "LINK:NEWTONS: a constant extra load against that rod's motion");
    s.add_option("--flash", a_.flash, "the board's flash for the configuration: FILE's record used at start when it checks (none, or one that does not: unconfigured), and a host's CONFIG kept there");
    s.add_flag("--unconfigured", a_.unconfigured, "start without a configuration (as a new board), whatever --flash holds");
    s.add_option("--turntable-offset", a_.turntable_offset, "RAD: the EPOS's count at power-up this far from the machine's true turntable angle (what a homing corrects)");
    s.add_option("--home-switch", a_.home_switch, "RAD|none: the turntable's home switch at this true angle (default 0), or none (a search never finds it)");
    s.add_option("--sensor-error", a_.sensor_error, "FILE (YAML): the potentiometers' true maps against the robot file's: per rod offset [m] and gain (relative), and noise [counts]");
  }
  int run(const Invocation& in) override { return run_dcu_sim(in.g, a_); }
};

}  // namespace

std::unique_ptr<Command> make_dcu_sim_command() { return std::make_unique<DcuSimCommand>(); }

}  // namespace tripod::cli
