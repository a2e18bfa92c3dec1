#!/usr/bin/env bash
# The DCU core builds unchanged for the STM32F407's Cortex-M4F (single-precision FPU, hard float), as
# freestanding code, and its float build links no double-precision arithmetic (no soft-float __aeabi_d*).
set -euo pipefail
src="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
arm-none-eabi-g++ -std=c++20 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -O2 \
  -fno-exceptions -fno-rtti -ffreestanding -fno-math-errno -Wall -Wextra -Wdouble-promotion -Werror \
  -DDCU_FLOAT_ONLY -I"$src/dcu/include" -c "$src/dcu/src/core.cpp" -o "$out/core.o"
undefined="$(arm-none-eabi-nm -u "$out/core.o")"
if echo "$undefined" | grep -q '__aeabi_d'; then
  echo "FAIL: the float core calls double-precision helpers:"; echo "$undefined" | grep '__aeabi_d'; exit 1
fi
if echo "$undefined" | grep -qE 'malloc|_Znw|__cxa_throw|printf|puts'; then
  echo "FAIL: the core needs the heap, exceptions or I/O:"; echo "$undefined"; exit 1
fi
arm-none-eabi-size "$out/core.o"
echo "1 passed, 0 failed"
