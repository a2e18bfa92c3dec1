// tripod teach: through the station: store the measured pose as a taught point.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class TeachCommand : public Command {
  ClientArgs c_;
  std::string name_;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
    s.add_option("name", name_, "the point's name (letters, digits, - _ .)")->required();
  }
  int run(const Invocation& in) override { return run_teach(in.g, c_, name_); }
};

}  // namespace

std::unique_ptr<Command> make_teach_command() { return std::make_unique<TeachCommand>(); }

}  // namespace tripod::cli
