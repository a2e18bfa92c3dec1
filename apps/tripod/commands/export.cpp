// tripod export --mjcf FILE: the mechanism as a MuJoCo model (tripod/io/mjcf.hpp), written whole or
// not at all.
#include "commands.hpp"

#include "tripod/io/files.hpp"
#include "tripod/io/mjcf.hpp"

namespace tripod::cli {

namespace {

class ExportCommand : public Command {
  std::string mjcf_, payload_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--mjcf", mjcf_, "the MJCF file to write (MuJoCo's XML model: the mechanism, its four links as tendons with their actuators)")->required();
    s.add_option("--payload", payload_, "carried mass [kg] added at the gripper (default the robot file's m_G)");
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const double payload = payload_.empty() ? r.spec.m_G : parse_payload(payload_);
    auto model = mjcf_model(r, payload);
    if (!model) throw RunError("export: " + model.error().message);
    if (auto w = io::write_output(mjcf_, *model); !w) throw RunError("export: " + w.error().message);
    emit(in.g, nlohmann::json{{"mjcf", mjcf_}, {"robot", r.spec.name}, {"payload", payload}, {"bytes", model->size()}},
         fmt("wrote %s: the MuJoCo model of robot '%s', payload %g kg (%zu bytes)\n", mjcf_.c_str(), r.spec.name.c_str(), payload, model->size()));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_export_command() { return std::make_unique<ExportCommand>(); }

}  // namespace tripod::cli
