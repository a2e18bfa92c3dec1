// tripod jog: through the station: jog a rod, the gripper, the tilt or the turntable while confirmed.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class JogCommand : public Command {
  ClientArgs c_;
  JogArgs j_;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_option("--rod", j_.rod, "rod 1..4");
    s.add_option("--axis", j_.axis, "x|y|z: the gripper along the base frame's axis");
    s.add_flag("--tilt", j_.tilt, "the tilt");
    s.add_flag("--turntable", j_.turntable, "the turntable");
    s.add_option("--speed", j_.speed, "a fraction of the limit (rods), m/s (axes), rad/s (tilt, turntable); either sign");
    s.add_option("--for", j_.duration, "seconds to jog (default: until Ctrl-C)");
  }
  int run(const Invocation& in) override { return run_jog(in.g, c_, j_); }
};

}  // namespace

std::unique_ptr<Command> make_jog_command() { return std::make_unique<JogCommand>(); }

}  // namespace tripod::cli
