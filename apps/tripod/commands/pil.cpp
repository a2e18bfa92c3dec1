// tripod pil: processor in the loop: the DCU firmware in QEMU with the plant, a move on it and the
// virtual DCU beside (the work in pil.cpp beside main.cpp).
#include "commands.hpp"

#include "../control.hpp"
#include "plan_options.hpp"

namespace tripod::cli {

namespace {

class PilCommand : public Command {
  PilArgs a_;

 public:
  void options(CLI::App& s) override {
    PlanArgs& p = a_.plan;
    s.add_option("--to", a_.to, "target X,Y,Z [m] (a move on the firmware, then on the virtual DCU)");
    s.add_option("--pty", a_.pty, "instead: serve the firmware's host link on a pseudo-terminal here, for tripod run --dcu serial://PATH");
    s.add_option("--key", a_.key, "with --pty: the key file (tripod keygen), provisioned as scripts/flash.sh does");
    s.add_option("--speed", a_.speed, "with --pty: the firmware's time per wall-clock time (default 0.1, which this machine's QEMU keeps while it serves a move; it reaches about 0.4 idle)");
    s.add_option("--exit-after", a_.exit_after, "with --pty: stop after this many seconds (default: at Ctrl-C)");
    s.add_option("--ready", a_.ready, "with --pty: write the link's URL to this file once it is up");
    s.add_option("--flash", a_.flash, "with --pty: the board's configuration sector as a file: its record at start (none: erased, the firmware unconfigured), the record a host's CONFIG left written back at exit");
    add_law_option(s, p.law);
    s.add_option("--T", p.T, "duration [s] or auto")->capture_default_str();
    s.add_option("--payload", p.payload, "carried mass [kg] (default none)");
    s.add_flag("--hold-forces", p.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
    s.add_option("--hold-fraction", p.hold_fraction, "with --hold-forces: within this fraction of the force limit");
    s.add_option("--seed", a_.seed, "noise seed")->capture_default_str();
    s.add_option("--start", a_.start, "the rods' lengths at start-up L1,L2,L3,L4 [m]");
    s.add_option("--firmware", a_.firmware, "the PIL image (default build/firmware/tripod-dcu-pil.elf)");
    s.add_option("--qemu", a_.qemu, "the emulator (default qemu-system-arm)");
    s.add_option("--yaw", a_.yaw, "turntable angle to reach during the move, through the EPOS [rad]");
    s.add_option("--trace", a_.trace, "each control step's instructions (step, whole interrupt) as CSV");
    s.add_option("--telemetry", a_.telemetry, "the move's telemetry from the firmware, as CSV");
  }
  int run(const Invocation& in) override { return run_pil(in.g, a_); }
};

}  // namespace

std::unique_ptr<Command> make_pil_command() { return std::make_unique<PilCommand>(); }

}  // namespace tripod::cli
