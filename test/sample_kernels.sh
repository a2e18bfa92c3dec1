#!/usr/bin/env bash
# The checks' sample kernels (src/sample_batch*.cpp) as built:
# 1. the AVX2 and AVX-512 objects emit no inline function of their own that another object also emits
#    (the linker keeps one copy, and an AVX copy standing in for the baseline's would stop a processor
#    without AVX): every weak or unique symbol in them names its instruction set;
# 2. where xsimd has no double-precision SIMD (32-bit ARM, with or without NEON) the kernel builds one
#    sample at a time (ScalarLanes), by the ARM cross-compiler the DCU check uses.
# Arguments: the source tree, then the core's object files (a ;-separated list).
set -euo pipefail
src="$1"
IFS=';' read -r -a objects <<< "$2"
failed=0 passed=0 seen=0
for o in "${objects[@]}"; do
  case "$o" in *sample_batch_avx*) ;; *) continue ;; esac
  seen=$((seen + 1))
  bad="$(nm -C --defined-only "$o" | awk '$2 ~ /^[WVu]$/ {$1=""; $2=""; print}' | grep -v -i 'avx' | grep -v '__gxx_personality' || true)"
  if [ -n "$bad" ]; then
    echo "FAIL: $(basename "$o") emits shared inline symbols:"; echo "$bad"; failed=$((failed + 1))
  else
    echo "ok: $(basename "$o") emits only its own inline symbols"; passed=$((passed + 1))
  fi
done
[ "$seen" -ge 2 ] || { echo "FAIL: the AVX2 and AVX-512 objects were not among the arguments"; failed=$((failed + 1)); }
inc="$(mktemp -d)"
trap 'rm -rf "$inc"' EXIT
ln -s /usr/include/xsimd "$inc/xsimd" && ln -s /usr/include/boost "$inc/boost"
for fpu in vfpv3-d16 neon-vfpv4; do
  # (Eigen's own NEON code does not build against newlib's int32_t: not ours to test here)
  arm-none-eabi-g++ -std=c++20 -mcpu=cortex-a7 -mfpu=$fpu -mfloat-abi=hard -O2 -fno-math-errno -D_POSIX_C_SOURCE=200809L \
    -DEIGEN_DONT_VECTORIZE -DTRIPOD_HAVE_XSIMD -Wall -Wextra -Werror -I"$src/include" -I/usr/include/eigen3 -I"$inc" \
    -c "$src/src/sample_batch.cpp" -o "$inc/sb.o"
  if arm-none-eabi-nm -C "$inc/sb.o" | grep 'BlockKernel<tripod::detail::ScalarLanes>::run' > /dev/null; then  # (not -q: under pipefail nm's SIGPIPE would fail it)
    echo "ok: 32-bit ARM ($fpu) builds the one-sample kernel"; passed=$((passed + 1))
  else
    echo "FAIL: 32-bit ARM ($fpu) has no one-sample kernel"; failed=$((failed + 1))
  fi
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
