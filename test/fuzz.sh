#!/usr/bin/env bash
# The link's decoders under libFuzzer (Debian's clang, with AddressSanitizer, LeakSanitizer and
# UndefinedBehaviorSanitizer): the DCU's datagram and stream paths (fuzz_dcu) and the host's session and
# message decoders (fuzz_host), each for a fixed number of runs from a seed corpus of genuine frames; and
# the DCU's EPOS client under any bytes on its serial line (fuzz_epos).
# usage: fuzz.sh SOURCE_DIR RUNS
set -euo pipefail
src="$1"
runs="${2:-1000000}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cxx=clang++
command -v "$cxx" > /dev/null || cxx=clang++-14
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$src/dcu/include" -I"$src/host/include" -I"$src/include" -I/usr/include/eigen3)
dcu_src=("$src/dcu/src/core.cpp" "$src/dcu/src/sha256.cpp" "$src/dcu/src/wire.cpp" "$src/dcu/src/unit.cpp" "$src/dcu/src/epos.cpp" "$src/dcu/src/config_record.cpp")
"$cxx" "${flags[@]}" "$src/test/fuzz/fuzz_dcu.cpp" "${dcu_src[@]}" -o "$work/fuzz_dcu" & a=$!
"$cxx" "${flags[@]}" "$src/test/fuzz/fuzz_host.cpp" "$src/host/src/session.cpp" "${dcu_src[@]}" -lsodium -o "$work/fuzz_host" & b=$!
"$cxx" "${flags[@]}" "$src/test/fuzz/fuzz_epos.cpp" "$src/dcu/src/epos.cpp" -o "$work/fuzz_epos" & c=$!
wait $a && wait $b && wait $c || { echo "FAIL: the fuzz targets do not build"; exit 1; }
for t in fuzz_dcu fuzz_host fuzz_epos; do
  mkdir -p "$work/$t.corpus"
  echo "== $t: $runs runs"
  code=0
  # each target writes its seeds into the corpus before libFuzzer reads it: genuine frames its harness
  # made with the real encoders (in the same process: the host's session has fresh nonces each run)
  TRIPOD_FUZZ_SEEDS="$work/$t.corpus" "$work/$t" -runs="$runs" -max_len=700 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/" "$work/$t.corpus" > "$work/$t.log" 2>&1 || code=$?
  grep -E "^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::peak_rss_mb|==[0-9]+==ERROR|SUMMARY)|unauthenticated|Done " "$work/$t.log" || true
  if [ "$code" -ne 0 ]; then tail -30 "$work/$t.log"; echo "FAIL: $t"; exit 1; fi
done
echo "3 passed, 0 failed"
