#include "sample_batch_kernel.hpp"

#include <type_traits>

namespace tripod::detail {

#ifdef TRIPOD_X86_64_KERNELS
void evaluate_avx2(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);
void evaluate_avx512(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);
const char* arch_name_avx2();
const char* arch_name_avx512();
#endif

namespace {

// the kernel for the instruction set this file is compiled with (the build's baseline), or one sample
// at a time where xsimd has no double-precision SIMD for it
#ifdef XSIMD_NO_SUPPORTED_ARCHITECTURE
constexpr bool kHasSimd = false;
using BaselineLanes = ScalarLanes;
#else
// 32-bit NEON declares a double register it does not have (of no lanes)
template <class A>
constexpr bool has_double_lanes() {
  if constexpr (xsimd::types::has_simd_register<double, A>::value)
    return sizeof(xsimd::types::simd_register<double, A>) >= 2 * sizeof(double);
  else
    return false;
}
constexpr bool kHasSimd = has_double_lanes<xsimd::default_arch>();
using BaselineLanes = std::conditional_t<kHasSimd, SimdLanes<xsimd::default_arch>, ScalarLanes>;
#endif

void evaluate_baseline(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) {
  BlockKernel<BaselineLanes>::run(r, tr, payload, b);
}
const char* arch_name_baseline() { return BaselineLanes::name(); }

void evaluate_scalar(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) {
  BlockKernel<ScalarLanes>::run(r, tr, payload, b);
}

struct Kernels {
  Kernel k[4];
  int n = 0;
};

// the kernels the processor runs, widest first
Kernels find_kernels() {
  Kernels ks;
#ifdef TRIPOD_X86_64_KERNELS
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) ks.k[ks.n++] = {arch_name_avx512(), evaluate_avx512};
  if (__builtin_cpu_supports("x86-64-v3")) ks.k[ks.n++] = {arch_name_avx2(), evaluate_avx2};
#endif
  ks.k[ks.n++] = {arch_name_baseline(), evaluate_baseline};
  if (kHasSimd) ks.k[ks.n++] = {ScalarLanes::name(), evaluate_scalar};
  return ks;
}

const Kernels& kernels() {
  static const Kernels ks = find_kernels();
  return ks;
}

}  // namespace

void evaluate(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) { kernels().k[0].evaluate(r, tr, payload, b); }

const char* evaluate_arch() { return kernels().k[0].name; }

int kernel_count() { return kernels().n; }

Kernel kernel(int k) { return kernels().k[k]; }

}  // namespace tripod::detail
