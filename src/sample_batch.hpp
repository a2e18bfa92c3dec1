#pragma once
// Internal to the core: the checks' samples evaluated a block at a time, in SIMD lanes (xsimd).
//
// Per sample the same quantities as Trajectory::at + link_frame + inverse_dynamics + hinge_cosines +
// the limit tests of analysis.cpp, computed side by side for several samples at once: the lengths,
// rod rates, link forces, gripper position and hinge cosines, and whether the sample keeps every limit
// ("clean"). The per-sample functions stay the reference; test/sample_batch_test.cpp holds the two to
// each other.

#include "tripod/motion.hpp"

namespace tripod::detail {

constexpr int kBlock = 32;  // samples per block (a multiple of every SIMD width used)
constexpr double kRateZero = 1e-9;  // [m/s]: rod rates this small count as zero (the ends of a move)

struct SampleBlock {
  int n = 0;                                 // samples in use, <= kBlock (the caller sets t[0..n))
  alignas(64) double t[kBlock];              // [s]
  alignas(64) double l[4][kBlock];           // [m]
  alignas(64) double ld[4][kBlock];          // [m/s]
  alignas(64) double F[4][kBlock];           // [N], 0 where not ok
  alignas(64) double M[3][kBlock];           // p_OM [m], 0 where no pose was found
  alignas(64) double cosine[kHingeCount][kBlock];  // hinge cosines, as hinge_cosines() gives them
  alignas(64) double speed_margin[kBlock];   // min over links of limit - |ld| [m/s]; +inf where not ok
  alignas(64) double eq10[kBlock];           // |ld1 - (V_M' - V_A')| [m/s]; 0 where no pose
  alignas(64) double ok[kBlock];             // 1: pose found, not singular, finite forces
  alignas(64) double clean[kBlock];          // 1: ok and every limit kept
  // over the block's samples; input: the sample before the block's first (has_prev), if any
  bool has_prev = false;
  double prev_M[3] = {0, 0, 0};
  double path = 0;                           // sum of |M_k - M_k-1| [m], from prev_M if has_prev
  double peak_speed[4], peak_force[4];       // max |ld|, max |F|
  double max_eq10, min_speed_margin;
  bool rising[4], falling[4];                // some rate above kRateZero, some below -kRateZero
  bool all_clean;
};

// Evaluates samples t[0..n) of tr (times within [0, T]) with payload [kg]; lanes from n to kBlock
// must repeat sample n - 1 (they then change no maximum, minimum or sum).
void evaluate(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);

// The SIMD instruction set evaluate() runs with here ("avx512bw", "avx2", "sse2", ...).
const char* evaluate_arch();

// Every kernel this processor can run, widest first (evaluate() uses the first), the last one sample
// at a time; for tests and benchmarks.
struct Kernel {
  const char* name;
  void (*evaluate)(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);
};
int kernel_count();
Kernel kernel(int k);  // 0 <= k < kernel_count()

}  // namespace tripod::detail
