// tripod demo: the main job (demo.cpp beside main.cpp): the paper's robot, its service area, and its
// section 8 experiment.
#include "commands.hpp"

#include "../report.hpp"

namespace tripod::cli {

namespace {

class DemoCommand : public Command {
  std::string out_ = "out";

 public:
  void options(CLI::App& s) override { s.add_option("--out", out_, "output folder")->capture_default_str(); }
  int run(const Invocation& in) override {
    // (a flag that the command does not use is refused, not ignored)
    if (in.g.json) throw UsageError("demo: --json: the demo writes its report as text and files (plan, workspace and the others print JSON)");
    require_report_assets();
    return run_demo(in.g, out_);
  }
};

}  // namespace

std::unique_ptr<Command> make_demo_command() { return std::make_unique<DemoCommand>(); }

}  // namespace tripod::cli
