// The installed package in use: the paper's robot (from the installed robot file in a full install),
// a pose through inverse and forward kinematics, a planned and certified move, the link forces of eq. 3,
// and a DCU core. Prints one line per check; exits 1 at the first that fails.
#include <cmath>
#include <cstdio>

#include "dcu/core.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/kinematics.hpp"
#include "tripod/planner.hpp"
#ifdef CONSUMER_FULL
#include "sim/closed_loop.hpp"
#include "tripod/io/robot_file.hpp"
#endif

extern int tripod_consumer_headers;

namespace {
int fail(const char* what, const std::string& why) {
  std::fprintf(stderr, "consumer: %s: %s\n", what, why.c_str());
  return 1;
}
}  // namespace

int main() {
#ifdef CONSUMER_FULL
  auto robot = tripod::io::load_robot(std::string(TRIPOD_DATA_DIR) + "/config/paper.yaml");
#else
  auto robot = tripod::make_robot(tripod::paper_spec());
#endif
  if (!robot) return fail("robot", robot.error().message);
  std::printf("headers included: %d\n", tripod_consumer_headers);

  // the paper's initial reading (section 8): lengths -> pose -> lengths
  const tripod::Lengths l0{1.400, 1.500, 1.352, 0.903};
  auto q0 = tripod::forward_kinematics(*robot, l0);
  if (!q0) return fail("fk", q0.error().message);
  const tripod::Lengths back = tripod::inverse_kinematics(*robot, *q0);
  double err = 0;
  for (int i = 0; i < 4; ++i) err = std::fmax(err, std::fabs(back[i] - l0[i]));
  std::printf("fk/ik round trip: %.3g m\n", err);
  if (!(err < 1e-9)) return fail("ik", "the round trip is off");

  // a planned, certified move to the paper's target
  tripod::PlanOptions opt;
  auto p = tripod::plan(*robot, l0, tripod::Vec3(0.1, 1.4, 0.2), opt);
  if (!p) return fail("plan", p.error().message);
  std::printf("plan: T = %.3f s, certified %s\n", p->T, p->analysis.feasible ? "feasible" : "infeasible");
  if (!p->analysis.feasible) return fail("plan", "the paper's move is not feasible");

  // eq. 3 both ways: the forces that give an acceleration give it back
  const tripod::Vec4 qdd(0.1, -0.2, 0.3, 0.05);
  auto F = tripod::inverse_dynamics(*robot, *q0, qdd);
  if (!F) return fail("dynamics", F.error().message);
  const tripod::Vec4 again = tripod::forward_dynamics(*robot, *q0, *F);
  std::printf("dynamics round trip: %.3g m/s^2\n", (again - qdd).norm());
  if (!((again - qdd).norm() < 1e-9)) return fail("dynamics", "the round trip is off");

  // the DCU's core starts idle, refusing nothing it has not been asked
  static dcu::Core<float> core;
  (void)core;
#ifdef CONSUMER_FULL
  sim::SimOptions so;
  so.extra_time = 0.5;
  auto run = sim::simulate_closed_loop(*robot, p->trajectory, so);
  if (!run) return fail("simulate", run.error().message);
  std::printf("simulated: ends %.3f mm from the target\n", run->final_error * 1e3);
  if (!(run->final_error < 2e-3)) return fail("simulate", "the simulated move ends too far off");
#endif
  std::printf("consumer: ok\n");
  return 0;
}
