#!/usr/bin/env bash
# The DCU's code (control core, SHA-256 and HMAC, wire format, the unit: protocol and command set) builds
# unchanged for the STM32F407's Cortex-M4F (single-precision FPU, hard float) as freestanding code: no
# double-precision arithmetic (no soft-float __aeabi_d*), no heap, no exceptions, no I/O; and the whole
# unit fits the firmware's RAM budget of 32 KiB.
set -euo pipefail
src="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
flags=(-std=c++20 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -O2 -fno-exceptions -fno-rtti -ffreestanding
       -fno-math-errno -Wall -Wextra -Wdouble-promotion -Werror -DDCU_FLOAT_ONLY -I"$src/dcu/include")
objs=()
for f in core sha256 wire unit epos; do
  arm-none-eabi-g++ "${flags[@]}" -c "$src/dcu/src/$f.cpp" -o "$out/$f.o"
  objs+=("$out/$f.o")
done
# the unit as the firmware will hold it: one object in static storage, its size checked by the compiler
cat > "$out/budget.cpp" <<'CPP'
#include "dcu/unit.hpp"
static_assert(sizeof(dcu::Unit<float>) <= 32 * 1024, "the unit must fit the firmware's 32 KiB of RAM");
dcu::Unit<float> the_unit;
CPP
arm-none-eabi-g++ "${flags[@]}" -c "$out/budget.cpp" -o "$out/budget.o"
undefined="$(arm-none-eabi-nm -u "${objs[@]}" "$out/budget.o" | grep -v ':$' | awk '{print $2}' | sort -u)"
if grep -q '__aeabi_d' <<<"$undefined"; then
  echo "FAIL: the float build calls double-precision helpers:"; echo "$undefined" | grep '__aeabi_d'; exit 1
fi
# what it needs from outside itself: the C library's memory functions and the compiler's 64-bit integer
# helpers, and nothing else (no heap, no exceptions, no I/O)
extern="$(echo "$undefined" | grep -v -E '^_ZN3dcu|^_ZNK3dcu' || true)"
for s in $extern; do
  case "$s" in memcpy|memset|memmove|__aeabi_memcpy*|__aeabi_memset*|__aeabi_memclr*|__aeabi_uldivmod|__aeabi_ul2f|__aeabi_f2ulz|__aeabi_ul2d) ;;
    *) echo "FAIL: the DCU's code needs '$s'"; exit 1 ;;
  esac
done
arm-none-eabi-size "${objs[@]}" "$out/budget.o"
bss=$(arm-none-eabi-size -A "$out/budget.o" | awk '$1==".bss"{print $2}')
echo "the unit in static storage: ${bss} bytes of RAM (budget 32768)"
test "$bss" -le 32768
echo "1 passed, 0 failed"
