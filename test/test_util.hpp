#pragma once
// Shared helpers of the tests: the paper's robot, seeded sampling of the service area.
#include <random>
#include <vector>

#include "tripod/workspace.hpp"

namespace tripod::test {

inline const Robot& paper_robot() {
  static const Robot r = *make_robot(paper_spec());
  return r;
}

inline Robot without_hinges(const Robot& r) {
  RobotSpec s = r.spec;
  s.hinge_limits = false;
  return *make_robot(s);
}

// uniform points inside the service area at their own random tilt (the pose within every limit)
inline std::vector<Pose> sample_poses(const Robot& r, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  const VolumeResult vr = volume(r, std::nullopt, 64);
  std::uniform_real_distribution<double> ux(vr.min.x() - 0.05, vr.max.x() + 0.05);
  std::uniform_real_distribution<double> uy(vr.min.y() - 0.05, vr.max.y() + 0.05);
  std::uniform_real_distribution<double> uz(vr.min.z() - 0.05, vr.max.z() + 0.05);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<Pose> out;
  while (static_cast<int>(out.size()) < count) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const IntervalSet f = feasible_phi(r, p);
    if (f.is_empty()) continue;
    // a tilt drawn uniformly from the feasible windows
    double t = u01(rng) * f.measure();
    for (const auto& iv : f) {
      if (t <= iv.length()) {
        out.push_back(Pose{p, iv.lo + t});
        break;
      }
      t -= iv.length();
    }
  }
  return out;
}

}  // namespace tripod::test
