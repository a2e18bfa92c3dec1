// tripod robot: the loaded, validated robot and what follows from it.
#include "commands.hpp"

namespace tripod::cli {

namespace {

class RobotCommand : public Command {
 public:
  void options(CLI::App&) override {}
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const VolumeResult vr = volume(r);
    emit(in.g, robot_json(r, vr), robot_text(r, vr));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_robot_command() { return std::make_unique<RobotCommand>(); }

}  // namespace tripod::cli
