// tripod log: the station's logs: list [DIR], show FILE, export FILE --csv OUT (station_client.cpp).
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class LogCommand : public Command {
  std::string verb_, path_, move_, csv_;

 public:
  void options(CLI::App& s) override {
    s.add_option("command", verb_, "list|show|export")->required()->check(CLI::IsMember({"list", "show", "export"}));
    s.add_option("path", path_, "the log (show, export) or the folder (list)");
    s.add_option("--move", move_, "one move of the log");
    s.add_option("--csv", csv_, "export: the telemetry CSV to write");
  }
  int run(const Invocation& in) override { return run_log(in.g, verb_, path_, move_, csv_); }
};

}  // namespace

std::unique_ptr<Command> make_log_command() { return std::make_unique<LogCommand>(); }

}  // namespace tripod::cli
