// tripod calibrate: the rods' potentiometer maps, from lengths measured by hand (--points) or from the
// rods' ends through the station (--ends); the work is in calibrate.cpp beside main.cpp.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class CalibrateCommand : public Command {
  CalibrateArgs a_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--points", a_.points, "CSV: reported_l1..reported_l4 (tripod dcu status's measured_mean at a pose) and tape_l1..tape_l4 (the rods measured there) [m], a pose a line");
    s.add_flag("--ends", a_.ends, "through the station: each rod driven slowly to both its ends, the map through them (the robot file's ranges are the strokes)");
    s.add_option("--duty", a_.duty, "--ends: the duty the rods seek their ends at (default 0.15, at most 0.25)");
    s.add_option("--approach", a_.approach, "--ends: the planned move stops this far from each end before the slow search [m] (default 0.025)");
    s.add_option("--station", a_.client.station, "--ends: the station's URL (default: the one running on this machine)");
    s.add_option("--token-file", a_.client.token_file, "--ends: the station's token file");
    s.add_option("--out", a_.out, "write the robot file with the fitted maps here");
    s.add_flag("--in-place", a_.in_place, "replace the robot file (--config) itself");
  }
  int run(const Invocation& in) override { return run_calibrate(in.g, a_); }
};

}  // namespace

std::unique_ptr<Command> make_calibrate_command() { return std::make_unique<CalibrateCommand>(); }

}  // namespace tripod::cli
