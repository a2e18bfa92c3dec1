// tripod position: the optimal positioning (eq. 4) from the current lengths to a target.
#include "commands.hpp"

#include "tripod/positioning.hpp"

namespace tripod::cli {

namespace {

struct PositionAnswer {
  Positioning p;
  Pose start;
  Vec3 target;
};

nlohmann::json position_json(const PositionAnswer& a) {
  const Positioning& p = a.p;
  std::string reason;
  for (const auto& v : p.reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
  nlohmann::json j{{"reachable", p.reachable}, {"phi", p.pose.phi}, {"l", p.l}, {"reason", reason},
                   {"reasons", to_json(p.reasons)}, {"nearest", to_json(p.nearest)}, {"cost", p.cost},
                   {"configuration_for", p.reachable ? "target" : "nearest"},
                   {"start", {{"p_OM", to_json(a.start.p_OM)}, {"phi", a.start.phi}}}};
  if (!p.reachable) j["reason_phi"] = p.reason_phi;
  return j;
}

std::string position_text(const PositionAnswer& a) {
  const Positioning& p = a.p;
  if (p.reachable) return fmt("reachable: phi = %.6f rad, l = %s m, Phi = %.3e m^2\n", p.pose.phi, lens(p.l).c_str(), p.cost);
  std::string t = "not reachable" + fmt(" (at the closest tilt, phi = %.4f rad):\n", p.reason_phi) + list_violations(p.reasons, "  ");
  t += "nearest reachable point " + vec(p.nearest) + fmt(" m, %.1f mm away\n", (p.nearest - a.target).norm() * 1e3);
  t += fmt("there: phi = %.6f rad, l = %s m\n", p.pose.phi, lens(p.l).c_str());
  return t;
}

class PositionCommand : public Command {
  std::string from_, to_;

 public:
  void options(CLI::App& s) override {
    s.add_option("--from", from_, "current L1,L2,L3,L4 [m]")->required();
    s.add_option("--to", to_, "target X,Y,Z [m]")->required();
  }
  int run(const Invocation& in) override {
    const Robot r = load(in.g);
    const Lengths l0 = to_lengths(parse_list("--from", from_, 4, kMaxMetres));
    const auto to = parse_list("--to", to_, 3, kMaxMetres);
    const Vec3 target(to[0], to[1], to[2]);
    auto q0 = forward_kinematics(r, l0);
    if (!q0) throw RunError("position: --from: " + q0.error().message);
    auto p = position(r, l0, target);
    if (!p) throw RunError("position: " + p.error().message);
    const PositionAnswer a{*p, *q0, target};
    emit(in.g, position_json(a), position_text(a));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_position_command() { return std::make_unique<PositionCommand>(); }

}  // namespace tripod::cli
