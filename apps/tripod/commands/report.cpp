// tripod report: the visual report (one HTML page) of a run's output folder, or of a move in a station's log.
#include "commands.hpp"

#include "../report.hpp"

namespace tripod::cli {

namespace {

class ReportCommand : public Command {
  std::string from_, out_, log_, move_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--from", from_, "the run's folder: trajectory CSVs, closed-loop CSV, sections, mesh");
    s.add_option("--from-log", log_, "instead: a station's log (SQLite), the move's telemetry: its program and its measured lengths");
    s.add_option("--move", move_, "with --from-log: the move's number (default the log's last move with telemetry)");
    s.add_option("--out", out_, "the page to write (default FROM/report.html; with --from-log, LOG's name with -moveN.html)");
  }
  int run(const Invocation& in) override {
    if (from_.empty() == log_.empty()) throw UsageError("report: give one of --from FOLDER and --from-log FILE");
    if (!move_.empty() && log_.empty()) throw UsageError("report: --move goes with --from-log");
    if (!log_.empty()) return run_report_from_log(in.g, log_, move_, out_);
    return run_report(in.g, in.config_given(), from_, out_);
  }
};

}  // namespace

std::unique_ptr<Command> make_report_command() { return std::make_unique<ReportCommand>(); }

}  // namespace tripod::cli
