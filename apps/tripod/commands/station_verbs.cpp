// tripod hold, resume, stop, estop and clear: one word to the station, each a command of its own.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class StationVerbCommand : public Command {
  std::string verb_;
  ClientArgs c_;

 public:
  explicit StationVerbCommand(std::string verb) : verb_(std::move(verb)) {}
  void options(CLI::App& s) override { add_client_options(s, c_); }
  int run(const Invocation& in) override { return run_station_verb(in.g, c_, verb_); }
};

}  // namespace

std::unique_ptr<Command> make_hold_command() { return std::make_unique<StationVerbCommand>("hold"); }
std::unique_ptr<Command> make_resume_command() { return std::make_unique<StationVerbCommand>("resume"); }
std::unique_ptr<Command> make_stop_command() { return std::make_unique<StationVerbCommand>("stop"); }
std::unique_ptr<Command> make_estop_command() { return std::make_unique<StationVerbCommand>("estop"); }
std::unique_ptr<Command> make_clear_command() { return std::make_unique<StationVerbCommand>("clear"); }

}  // namespace tripod::cli
