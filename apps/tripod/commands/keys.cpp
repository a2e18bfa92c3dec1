// tripod keygen and tripod key-record: the host <-> DCU link's key, and its record for the DCU's flash.
#include "commands.hpp"

#include "../control.hpp"

namespace tripod::cli {

namespace {

// a key does not depend on the robot: the robot's options are refused, not ignored
void refuse_robot_options(const Invocation& in, const char* name) {
  if (in.config_given() || in.g.no_hinge_limits)
    throw UsageError(std::string(name) + ": --config and --no-hinge-limits: a key does not depend on the robot");
}

class KeygenCommand : public Command {
  std::string out_;

 public:
  void options(CLI::App& s) override { s.add_option("--out", out_, "the key file to create (never overwritten)")->required(); }
  int run(const Invocation& in) override {
    refuse_robot_options(in, "keygen");
    return run_keygen(in.g, out_);
  }
};

class KeyRecordCommand : public Command {
  std::string key_, out_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--key", key_, "key file (tripod keygen)")->required();
    s.add_option("--out", out_, "the record to create (44 bytes, mode 0600, never overwritten)")->required();
  }
  int run(const Invocation& in) override {
    refuse_robot_options(in, "key-record");
    return run_key_record(in.g, key_, out_);
  }
};

}  // namespace

std::unique_ptr<Command> make_keygen_command() { return std::make_unique<KeygenCommand>(); }
std::unique_ptr<Command> make_key_record_command() { return std::make_unique<KeyRecordCommand>(); }

}  // namespace tripod::cli
