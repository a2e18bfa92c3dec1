#!/usr/bin/env bash
# The input parsers under libFuzzer (Debian's clang, with AddressSanitizer, LeakSanitizer and
# UndefinedBehaviorSanitizer), one target per parser: the robot file, readings, the CSV tables, PLY
# meshes and a report folder's run.json (test/fuzz/fuzz_parsers.cpp). The core and the parsers are
# compiled here with the sanitizers (the baseline sample kernel only); each target starts from a seed
# corpus of the tool's own outputs, made by the tripod built beside it, and runs a fixed number of inputs.
# usage: fuzz_parsers.sh SOURCE_DIR TRIPOD_BIN RUNS
set -euo pipefail
src="$1"
tripod="$2"
runs="${3:-100000}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cxx=clang++
command -v "$cxx" > /dev/null || cxx=clang++-14
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-math-errno
       -ffp-contract=off -I"$src/include" -I/usr/include/eigen3)
core=(robot kinematics limits intervals workspace positioning identify dynamics motion analysis sample_batch topp planner certify)
objs=()
pids=()
for f in "${core[@]}"; do
  "$cxx" "${flags[@]}" -c "$src/src/$f.cpp" -o "$work/$f.o" & pids+=($!)
  objs+=("$work/$f.o")
done
for f in robot_file files; do
  "$cxx" "${flags[@]}" -c "$src/src/io/$f.cpp" -o "$work/io_$f.o" & pids+=($!)
  objs+=("$work/io_$f.o")
done
for p in "${pids[@]}"; do wait "$p" || { echo "FAIL: the parsers do not build with clang"; exit 1; }; done
targets=(robot readings table ply json)
for t in "${targets[@]}"; do
  def="FUZZ_$(echo "$t" | tr a-z A-Z)"
  "$cxx" "${flags[@]}" -fsanitize=fuzzer -D"$def" "$src/test/fuzz/fuzz_parsers.cpp" "${objs[@]}" -lyaml-cpp -o "$work/fuzz_$t" \
    || { echo "FAIL: fuzz_$t does not build"; exit 1; }
done

# the seeds: what the tool itself writes and reads
out="$work/out"
mkdir -p "$out" "$work/robot.corpus" "$work/readings.corpus" "$work/table.corpus" "$work/ply.corpus" "$work/json.corpus"
"$tripod" demo --out "$out" > /dev/null
"$tripod" workspace --mesh "$out/small.ply" --mesh-n 8 > /dev/null
cp "$src/config/paper.yaml" "$out/robot.yaml" "$work/robot.corpus/"
printf 'l1,l2,l3,l4,x,y,z,phi\n1.400,1.500,1.352,0.903,-0.297,1.117,0.7595,0.323\n' > "$work/readings.corpus/paper.csv"
printf '# two readings\nphi,x,y,z,l1,l2,l3,l4\n0.323,-0.297,1.117,0.7595,1.4,1.5,1.352,0.903\n0.1,0.1,1.4,0.2,1.49,1.43,1.48,1.07\n' > "$work/readings.corpus/two.csv"
n=0
for f in "$out"/*.csv; do
  # a trajectory's first rows are enough to seed its format
  head -c 4000 "$f" > "$work/table.corpus/$(basename "$f")"
  n=$((n + 1))
done
head -c 6000 "$out/small.ply" > "$work/ply.corpus/small.ply"
cp "$out/run.json" "$work/json.corpus/"
[ "$n" -ge 3 ] || { echo "FAIL: the demo wrote no CSVs to seed from"; exit 1; }

for t in "${targets[@]}"; do
  echo "== fuzz_$t: $runs runs from $(ls "$work/$t.corpus" | wc -l) seeds"
  code=0
  "$work/fuzz_$t" -runs="$runs" -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$work/" "$work/$t.corpus" > "$work/$t.log" 2>&1 || code=$?
  grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|==[0-9]+==ERROR|SUMMARY)|broke its promise|Done " "$work/$t.log" || true
  if [ "$code" -ne 0 ]; then
    tail -30 "$work/$t.log"
    keep="${TMPDIR:-/tmp}/fuzz_parsers_artifacts"
    mkdir -p "$keep" && cp "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$keep/" 2>/dev/null || true
    echo "FAIL: fuzz_$t (its input kept in $keep)"
    exit 1
  fi
done
echo "${#targets[@]} passed, 0 failed"
