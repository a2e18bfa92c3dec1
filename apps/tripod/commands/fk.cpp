// tripod fk: forward kinematics, the link lengths to a pose (eq. 2), with its limits and singularity.
#include "commands.hpp"

#include "tripod/limits.hpp"

namespace tripod::cli {

namespace {

struct FkAnswer {
  Pose q;
  std::string branch;
  std::vector<Violation> violations;
  Singularity singularity;
};

nlohmann::json fk_json(const FkAnswer& a) {
  return {{"x", a.q.p_OM.x()}, {"y", a.q.p_OM.y()}, {"z", a.q.p_OM.z()}, {"phi", a.q.phi}, {"branch", a.branch},
          {"within_limits", a.violations.empty()}, {"violations", to_json(a.violations)}, {"singularity", to_json(a.singularity)}};
}

std::string fk_text(const FkAnswer& a) {
  return "M = " + vec(a.q.p_OM) + fmt(" m, phi = %.6f rad (%s branch)\n", a.q.phi, a.branch.c_str()) +
         limits_text(a.violations, a.singularity);
}

class FkCommand : public Command {
  std::string l_, branch_ = "working";

 public:
  void options(CLI::App& s) override {
    s.add_option("--l", l_, "L1,L2,L3,L4 [m]")->required();
    s.add_option("--branch", branch_, "assembly branch")->check(CLI::IsMember({"working", "mirror"}));
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const Lengths l = to_lengths(parse_list("--l", l_, 4, kMaxMetres));
    auto q = forward_kinematics(r, l, branch_ == "mirror" ? Branch::mirror : Branch::working);
    if (!q) throw RunError("fk: " + q.error().message);
    FkAnswer a{*q, branch_, check_limits(r, *q, l), singularity(r, *q)};
    emit(in.g, fk_json(a), fk_text(a));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_fk_command() { return std::make_unique<FkCommand>(); }

}  // namespace tripod::cli
