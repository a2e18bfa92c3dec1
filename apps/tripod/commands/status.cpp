// tripod status: through the station: the state in words, lengths, pose, the move, the link, the clients.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class StatusCommand : public Command {
  ClientArgs c_;
  bool watch_ = false;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_flag("--watch", watch_, "keep showing it (Ctrl-C ends)");
  }
  int run(const Invocation& in) override { return run_status(in.g, c_, watch_); }
};

}  // namespace

std::unique_ptr<Command> make_status_command() { return std::make_unique<StatusCommand>(); }

}  // namespace tripod::cli
