// tripod points: through the station: the taught points.
#include "commands.hpp"

#include "../station.hpp"

namespace tripod::cli {

namespace {

class PointsCommand : public Command {
  ClientArgs c_;

 public:
  void options(CLI::App& s) override {
    add_client_options(s, c_);
  }
  int run(const Invocation& in) override { return run_points(in.g, c_); }
};

}  // namespace

std::unique_ptr<Command> make_points_command() { return std::make_unique<PointsCommand>(); }

}  // namespace tripod::cli
