// tripod home: through the station: home the turntable (CiA 402 homing, the robot file's dcu.homing).
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class HomeCommand : public Command {
  ClientArgs c_;
  bool turntable_ = false;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_flag("--turntable", turntable_, "the turntable (the one axis that homes)")->required();
  }
  int run(const Invocation& in) override { return run_home(in.g, c_); }
};

}  // namespace

std::unique_ptr<Command> make_home_command() { return std::make_unique<HomeCommand>(); }

}  // namespace tripod::cli
