// tripod move: through the station: a move planned from the measured state, previewed, and run once accepted.
#include "commands.hpp"

#include "../station.hpp"
#include "plan_options.hpp"

namespace tripod::cli {

namespace {

class MoveCommand : public Command {
  ClientArgs c_;
  MoveArgs m_;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_option("--to", m_.to, "target X,Y,Z [m]");
    s.add_option("--lengths", m_.lengths, "target lengths L1,L2,L3,L4 [m]");
    s.add_option("--point", m_.point, "a taught point's name (tripod teach)");
    s.add_option("--yaw", m_.yaw, "turntable angle to reach during the move [rad]");
    add_law_option(s, m_.law);
    s.add_option("--phi-law", m_.phi_law, "line laws' end tilt: eq17 (with --mu) or positioning (eq. 4)")
        ->check(CLI::IsMember({"eq17", "positioning"}))->capture_default_str();
    s.add_option("--mu", m_.mu, "eq. 17's factor (with --phi-law eq17)");
    s.add_option("--T", m_.T, "duration [s] or auto (the least feasible)")->capture_default_str();
    s.add_option("--payload", m_.payload, "carried mass [kg] (default none)");
    s.add_flag("--hold-forces", m_.hold_forces, "end tilt only where the links hold the payload at rest within their force limit");
    s.add_option("--hold-fraction", m_.hold_fraction, "with --hold-forces: within this fraction of the force limit, (0, 1]");
    s.add_flag("--nearest", m_.nearest, "a target outside the service area: go to the nearest reachable point instead of refusing");
    s.add_flag("--yes", m_.yes, "run the move without asking (the preview is still printed)");
    s.add_flag("--no-wait", m_.no_wait, "return once the move has started");
  }
  int run(const Invocation& in) override { return run_move(in.g, c_, m_); }
};

}  // namespace

std::unique_ptr<Command> make_move_command() { return std::make_unique<MoveCommand>(); }

}  // namespace tripod::cli
