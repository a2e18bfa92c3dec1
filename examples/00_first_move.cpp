// The README's C++ example: the paper's machine, its initial reading, and a certified move.
#include <cstdio>

#include "tripod/planner.hpp"

int main() {
  const auto robot = tripod::make_robot(tripod::paper_spec());  // or tripod::io::load_robot("my.yaml")
  const tripod::Lengths l0{1.400, 1.500, 1.352, 0.903};          // the rods' lengths [m]
  const auto q0 = tripod::forward_kinematics(*robot, l0);        // eq. 2: the gripper M and the tilt
  std::printf("M0 = (%.4f, %.4f, %.4f) m, phi0 = %.4f rad\n", q0->p_OM.x(), q0->p_OM.y(), q0->p_OM.z(), q0->phi);
  const auto move = tripod::plan(*robot, l0, tripod::Vec3(0.1, 1.4, 0.2), tripod::PlanOptions{});
  if (!move) return std::fprintf(stderr, "%s\n", move.error().message.c_str()), 1;
  std::printf("T = %.3f s, %s\n", move->T, move->analysis.feasible ? "certified feasible" : "infeasible");
}
