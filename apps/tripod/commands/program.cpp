// tripod program: through the station: run a sequence of taught points.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class ProgramCommand : public Command {
  ClientArgs c_;
  std::string file_;
  bool no_wait_ = false;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_option("file", file_, "the program (YAML)")->required();
    s.add_flag("--no-wait", no_wait_, "return once it has started");
  }
  int run(const Invocation& in) override { return run_program(in.g, c_, file_, no_wait_); }
};

}  // namespace

std::unique_ptr<Command> make_program_command() { return std::make_unique<ProgramCommand>(); }

}  // namespace tripod::cli
