// tripod dcu: one command to the DCU: status, hold, resume, stop, estop, clear, configure (control.cpp).
#include "commands.hpp"

#include "../control.hpp"

namespace tripod::cli {

namespace {

class DcuCommand : public Command {
  std::string verb_;
  LinkArgs a_;

 public:
  void options(CLI::App& s) override {
    s.add_option("command", verb_, "status|hold|resume|stop|estop|clear|configure")
        ->required()->check(CLI::IsMember({"status", "hold", "resume", "stop", "estop", "clear", "configure"}));
    s.add_option("--dcu", a_.dcu, "udp://HOST:PORT or serial:///dev/ttyX[?baud=N]")->required();
    s.add_option("--key", a_.key, "key file (tripod keygen)")->required();
    s.add_option("--pcap", a_.pcap, "capture the session's frames");
  }
  int run(const Invocation& in) override { return run_dcu_command(in.g, verb_, a_); }
};

}  // namespace

std::unique_ptr<Command> make_dcu_command() { return std::make_unique<DcuCommand>(); }

}  // namespace tripod::cli
