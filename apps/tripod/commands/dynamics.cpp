// tripod dynamics: eq. 3, the link forces from accelerations (--qdd) or the accelerations from forces (--F).
#include "commands.hpp"

#include "tripod/dynamics.hpp"

namespace tripod::cli {

namespace {

class DynamicsCommand : public Command {
  std::string q_, qdd_, F_, payload_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--q", q_, "pose X,Y,Z,PHI")->required();
    auto* o_qdd = s.add_option("--qdd", qdd_, "accelerations XDD,YDD,ZDD,PHIDD");
    auto* o_F = s.add_option("--F", F_, "link forces F1,F2,F3,F4 [N]");
    o_qdd->excludes(o_F);
    s.add_option("--payload", payload_, "carried mass [kg] (default none)");
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const auto qv = parse_list("--q", q_, 4, kMaxMetres);
    const Pose q{Vec3(qv[0], qv[1], qv[2]), qv[3]};
    const double payload = parse_payload(payload_);
    if (qdd_.empty() == F_.empty()) throw UsageError("dynamics: give exactly one of --qdd and --F");
    if (!qdd_.empty()) {
      const auto a = parse_list("--qdd", qdd_, 4);
      auto F = inverse_dynamics(r, q, Vec4(a[0], a[1], a[2], a[3]), payload);
      if (!F) throw RunError("dynamics: " + F.error().message);
      emit(in.g, nlohmann::json{{"F", {(*F)[0], (*F)[1], (*F)[2], (*F)[3]}}},
           fmt("F = (%.3f, %.3f, %.3f, %.3f) N\n", (*F)[0], (*F)[1], (*F)[2], (*F)[3]));
    } else {
      const auto f = parse_list("--F", F_, 4);
      auto a = forward_dynamics_checked(r, q, Vec4(f[0], f[1], f[2], f[3]), payload);
      if (!a) throw RunError("dynamics: " + a.error().message);
      emit(in.g, nlohmann::json{{"qdd", {(*a)[0], (*a)[1], (*a)[2], (*a)[3]}}},
           fmt("qdd = (%.6f, %.6f, %.6f) m/s^2, %.6f rad/s^2\n", (*a)[0], (*a)[1], (*a)[2], (*a)[3]));
    }
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_dynamics_command() { return std::make_unique<DynamicsCommand>(); }

}  // namespace tripod::cli
