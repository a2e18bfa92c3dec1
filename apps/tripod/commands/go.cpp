// tripod go: run a preview that tripod move made.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class GoCommand : public Command {
  ClientArgs c_;
  std::string preview_;
  bool no_wait_ = false;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_option("preview", preview_, "the preview's id (p1, p2, ...)")->required();
    s.add_flag("--no-wait", no_wait_, "return once the move has started");
  }
  int run(const Invocation& in) override { return run_go(in.g, c_, preview_, no_wait_); }
};

}  // namespace

std::unique_ptr<Command> make_go_command() { return std::make_unique<GoCommand>(); }

}  // namespace tripod::cli
