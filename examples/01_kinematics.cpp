// The paper's initial reading through forward and inverse kinematics.
#include <cstdio>

#include "tripod/kinematics.hpp"

int main() {
  auto robot = tripod::make_robot(tripod::paper_spec());
  if (!robot) {
    std::fprintf(stderr, "%s\n", robot.error().message.c_str());
    return 1;
  }
  const tripod::Lengths l{1.400, 1.500, 1.352, 0.903};
  auto q = tripod::forward_kinematics(*robot, l);
  if (!q) {
    std::fprintf(stderr, "%s\n", q.error().message.c_str());
    return 1;
  }
  std::printf("M0 = (%.4f, %.4f, %.4f) m, phi0 = %.4f rad\n", q->p_OM.x(), q->p_OM.y(), q->p_OM.z(), q->phi);
  const tripod::Lengths back = tripod::inverse_kinematics(*robot, *q);
  std::printf("l  = (%.6f, %.6f, %.6f, %.6f) m\n", back[0], back[1], back[2], back[3]);
  return 0;
}
