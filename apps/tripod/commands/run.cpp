// tripod run: the PC's control program: a move planned from the DCU's measured state, streamed,
// supervised (the work in control.cpp).
#include "commands.hpp"

#include "../control.hpp"
#include "plan_options.hpp"

namespace tripod::cli {

namespace {

class RunCommand : public Command {
  RunArgs a_;

 public:
  void options(CLI::App& s) override {
    PlanArgs& p = a_.plan;
    s.add_option("--dcu", a_.link.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
    s.add_option("--key", a_.link.key, "key file (tripod keygen)")->required();
    s.add_option("--to", a_.to, "target X,Y,Z [m]")->required();
    add_law_option(s, p.law);
    add_phi_law_option(s, p, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)");
    s.add_option("--mu", p.mu, "eq. 17's factor (default 0 with --phi-law eq17)");
    s.add_option("--T", p.T, "duration [s] or auto (the least feasible)")->capture_default_str();
    s.add_option("--payload", p.payload, "carried mass [kg] (default none)");
    s.add_option("--dt", p.dt, "sampling step of the plan's figures [s] (its checks hold at every instant)")->capture_default_str();
    p.has_dt = true;
    add_hold_options(s, p);
    s.add_option("--telemetry", a_.telemetry, "the move's telemetry as CSV (docs/protocol.md)");
    s.add_option("--report", a_.report, "write the visual report (HTML) with Fig. 9 from the telemetry");
    s.add_option("--yaw", a_.yaw, "turntable angle to reach during the move [rad] (default: the turntable stays)");
    s.add_option("--realtime", a_.realtime, "run first on the processor: SCHED_FIFO at this priority (1..99), the memory locked (root, or an rtprio and memlock limit)");
    s.add_flag("--nearest", a_.nearest, "a target outside the service area: go to the nearest reachable point instead of refusing");
    s.add_option("--pcap", a_.link.pcap, "capture the session's frames (Wireshark: tools/wireshark/tripod.lua)");
  }
  int run(const Invocation& in) override { return run_run(in.g, a_); }
};

}  // namespace

std::unique_ptr<Command> make_run_command() { return std::make_unique<RunCommand>(); }

}  // namespace tripod::cli
