#include "sample_batch_kernel.hpp"

namespace tripod::detail {

#ifdef TRIPOD_X86_64_KERNELS
void evaluate_avx2(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);
void evaluate_avx512(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b);
const char* arch_name_avx2();
const char* arch_name_avx512();
#endif

namespace {

// the kernel for the instruction set this file is compiled with (the build's baseline)
void evaluate_baseline(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) {
  BlockKernel<xsimd::default_arch>::run(r, tr, payload, b);
}
const char* arch_name_baseline() { return xsimd::default_arch::name(); }

struct Kernels {
  Kernel k[3];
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
