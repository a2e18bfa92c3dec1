// Instructions per kinematics call, for valgrind's callgrind:
//   valgrind --tool=callgrind --callgrind-out-file=cg.out build/bin/count_kinematics
//   callgrind_annotate cg.out | grep -E 'inverse_kinematics|forward_kinematics'
// Each function is called kCalls times on varied inputs; divide its inclusive count by kCalls.
#include <cstdio>
#include <vector>

#include "tripod/kinematics.hpp"

using namespace tripod;

int main() {
  constexpr int kCalls = 100000;
  const Robot r = *make_robot(paper_spec());
  std::vector<Pose> ps;
  for (int i = 0; i < 256; ++i)
    ps.push_back(Pose{Vec3(-0.4 + 0.003 * i, 1.0 + 0.001 * i, 0.2 + 0.002 * i), -0.3 + 0.002 * i});
  std::vector<Lengths> ls;
  for (const auto& q : ps) ls.push_back(inverse_kinematics(r, q));
  double sink = 0;
  for (int i = 0; i < kCalls; ++i) sink += inverse_kinematics(r, ps[i & 255])[0];
  for (int i = 0; i < kCalls; ++i) {
    auto q = forward_kinematics(r, ls[i & 255]);
    sink += q.ok() ? q->phi : 0;
  }
  std::printf("%d calls each (checksum %.6f)\n", kCalls, sink);
  return 0;
}
