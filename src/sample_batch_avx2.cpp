// The sample kernel for AVX2 with FMA (x86-64-v3): this file alone is compiled for that instruction set
// (CMakeLists.txt) and is called only where the processor has it (sample_batch.cpp).
// Every inline function this file emits must be its own: the linker keeps one copy of each, and a copy
// built for AVX2 standing in for the baseline's would stop a processor without it. xsimd's
// kernels are templates on the instruction set, so theirs are; its scalar argument reduction is not, and
// is renamed here. The test sample_kernels (test/CMakeLists.txt) lists this object's weak symbols.
#define __kernel_rem_pio2 tripod_avx2_kernel_rem_pio2
#define __ieee754_rem_pio2 tripod_avx2_ieee754_rem_pio2
#include "sample_batch_kernel.hpp"

namespace tripod::detail {

void evaluate_avx2(const Robot& r, const Trajectory& tr, double payload, SampleBlock& b) {
  BlockKernel<SimdLanes<xsimd::default_arch>>::run(r, tr, payload, b);
}

const char* arch_name_avx2() { return xsimd::default_arch::name(); }

}  // namespace tripod::detail
