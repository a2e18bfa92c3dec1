#!/usr/bin/env bash
# The input parsers under libFuzzer (Debian's clang, with AddressSanitizer, LeakSanitizer and
# UndefinedBehaviorSanitizer), one target per parser: the robot file, readings, the CSV tables, PLY
# meshes and a report folder's run.json (test/fuzz/fuzz_parsers.cpp), and the station's requests over
# HTTP (test/fuzz/fuzz_station.cpp: Boost.Beast's parser, the gate, the body, the fields). The parsers and
# the parts of the core they use are compiled here with the sanitizers; each target starts from a seed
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
# the core's sources the parsers reach (the planner, certify and the rest are not: a parser that comes to
# need one of them fails to link here, and the test with it)
core=(robot kinematics limits intervals workspace dynamics motion)
objs=()
pids=()
for f in "${core[@]}"; do
  "$cxx" "${flags[@]}" -c "$src/src/$f.cpp" -o "$work/$f.o" & pids+=($!)
  objs+=("$work/$f.o")
done
for f in robot_file files csv; do
  "$cxx" "${flags[@]}" -c "$src/src/io/$f.cpp" -o "$work/io_$f.o" & pids+=($!)
  objs+=("$work/io_$f.o")
done
"$cxx" "${flags[@]}" -I"$src/apps/tripod" -c "$src/apps/tripod/station_api.cpp" -o "$work/station_api.o" & pids+=($!)
for p in "${pids[@]}"; do wait "$p" || { echo "FAIL: the parsers do not build with clang"; exit 1; }; done
"$cxx" "${flags[@]}" -fsanitize=fuzzer -I"$src/apps/tripod" "$src/test/fuzz/fuzz_station.cpp" "$work/station_api.o" "${objs[@]}" \
  -lyaml-cpp -lsodium -o "$work/fuzz_station" || { echo "FAIL: fuzz_station does not build"; exit 1; }
targets=(robot readings table ply json)
for t in "${targets[@]}"; do
  def="FUZZ_$(echo "$t" | tr a-z A-Z)"
  "$cxx" "${flags[@]}" -fsanitize=fuzzer -D"$def" "$src/test/fuzz/fuzz_parsers.cpp" "${objs[@]}" -lyaml-cpp -o "$work/fuzz_$t" \
    || { echo "FAIL: fuzz_$t does not build"; exit 1; }
done

# the seeds: what the tool itself writes and reads
out="$work/out"
mkdir -p "$out" "$work/robot.corpus" "$work/readings.corpus" "$work/table.corpus" "$work/ply.corpus" "$work/json.corpus" "$work/station.corpus"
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
# the station's requests, as a client sends them (the token and Host the fuzz target's gate takes)
tok=00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff
req() {  # NAME METHOD PATH BODY
  printf '%s %s HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nAuthorization: Bearer %s\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n%s' \
    "$2" "$3" "$tok" "${#4}" "$4" > "$work/station.corpus/$1"
}
req move POST /api/v1/move '{"to":[0.1,1.4,0.2],"law":"line-cubic","T":8,"payload":5,"hold_forces":true,"hold_fraction":0.9,"yaw":0.2,"go":true}'
req lengths POST /api/v1/move '{"lengths":[1.4,1.5,1.352,0.903],"nearest":true}'
req point POST /api/v1/move '{"point":"home","law":"line-soft","phi_law":"eq17","mu":1}'
req jog POST /api/v1/jog '{"rod":2,"speed":-0.5,"payload":3}'
req jogaxis POST /api/v1/jog '{"axis":"z","speed":0.02}'
req program POST /api/v1/program '{"steps":[{"point":"home","dwell":1},{"to":[0.1,1.4,0.2],"T":"auto"}]}'
req teach POST /api/v1/teach '{"name":"home"}'
req go POST /api/v1/go '{"preview":"p1"}'
req status GET /api/v1/status ''
printf 'GET /api/v1/stream?token=%s HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nOrigin: http://127.0.0.1:8765\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\r\n' "$tok" > "$work/station.corpus/ws"
targets+=(station)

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
