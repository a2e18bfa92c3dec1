// tripod ik: inverse kinematics, a pose to the link lengths (eq. 1), with its limits and singularity.
#include "commands.hpp"

#include "tripod/limits.hpp"

namespace tripod::cli {

namespace {

struct IkAnswer {
  Lengths l{};
  std::vector<Violation> violations;
  Singularity singularity;
  Branch branch = Branch::working;
};

nlohmann::json ik_json(const IkAnswer& a) {
  return {{"l", a.l}, {"within_limits", a.violations.empty()}, {"violations", to_json(a.violations)},
          {"singularity", to_json(a.singularity)}, {"branch", a.branch == Branch::working ? "working" : "mirror"}};
}

std::string ik_text(const IkAnswer& a) {
  std::string t = "l = " + lens(a.l) + " m\n";
  t += limits_text(a.violations, a.singularity);
  return t;
}

class IkCommand : public Command {
  std::string x_, y_, z_, phi_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--x", x_, "gripper x [m]")->required();
    s.add_option("--y", y_, "gripper y [m]")->required();
    s.add_option("--z", z_, "gripper z [m]")->required();
    s.add_option("--phi", phi_, "base tilt [rad]")->required();
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const Pose q{Vec3(parse_number("--x", x_, kMaxMetres), parse_number("--y", y_, kMaxMetres), parse_number("--z", z_, kMaxMetres)),
                 parse_number("--phi", phi_, kMaxRadians)};
    IkAnswer a;
    a.l = inverse_kinematics(r, q);
    a.violations = check_limits(r, q, a.l);
    a.singularity = singularity(r, q);
    a.branch = branch_of(r, q);
    emit(in.g, ik_json(a), ik_text(a));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_ik_command() { return std::make_unique<IkCommand>(); }

}  // namespace tripod::cli
