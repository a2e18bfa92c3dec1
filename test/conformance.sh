#!/usr/bin/env bash
# The conformance suite (tools/conformance/conformance.py, a second implementation of docs/protocol.md
# written from its text) against a DCU: tripod dcu-sim over UDP or a pseudo-terminal, or the firmware
# in QEMU over its pseudo-terminal (tripod pil --pty). Loopback only; every process bounded in time.
# For udp and pty, a second dcu-sim started with --unconfigured (the same key, its own port or pty)
# is the DCU of the rows of R 5.14 and R 5.15 (a DCU with no configuration); the firmware has no
# unconfigured start, so those rows are skipped there.
#
#   bash test/conformance.sh udp|pty|firmware SOURCE_DIR TRIPOD
set -uo pipefail
mode="$1" src="$2" tripod="$3"
work="$(mktemp -d "${TMPDIR:-/tmp}/conformance.XXXXXX")" || exit 2
pid="" pid2=""
cleanup() {
  [[ -n "$pid" ]] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
  [[ -n "$pid2" ]] && kill "$pid2" 2>/dev/null && wait "$pid2" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
"$tripod" keygen --out "$work/k.key" > /dev/null || exit 2
case "$mode" in
  udp) "$tripod" dcu-sim --key "$work/k.key" --listen udp://127.0.0.1:0 --ready "$work/ready" --exit-after 300 > "$work/dcu.out" 2>&1 & pid=$!
       "$tripod" dcu-sim --key "$work/k.key" --listen udp://127.0.0.1:0 --unconfigured --ready "$work/ready2" --exit-after 300 > "$work/dcu2.out" 2>&1 & pid2=$! ;;
  pty) "$tripod" dcu-sim --key "$work/k.key" --pty "$work/dcu.pty" --ready "$work/ready" --exit-after 300 > "$work/dcu.out" 2>&1 & pid=$!
       "$tripod" dcu-sim --key "$work/k.key" --pty "$work/dcu2.pty" --unconfigured --ready "$work/ready2" --exit-after 300 > "$work/dcu2.out" 2>&1 & pid2=$! ;;
  firmware) "$tripod" pil --pty "$work/dcu.pty" --key "$work/k.key" --ready "$work/ready" --exit-after 600 > "$work/dcu.out" 2>&1 & pid=$! ;;
  *) echo "usage: conformance.sh udp|pty|firmware SOURCE_DIR TRIPOD" >&2; exit 2 ;;
esac
up() {  # wait for a DCU's ready file: up FILE PID
  for _ in $(seq 600); do [[ -s "$1" ]] && return 0; kill -0 "$2" 2>/dev/null || return 1; sleep 0.1; done
  [[ -s "$1" ]]
}
up "$work/ready" "$pid" || { echo "conformance: the DCU did not come up"; cat "$work/dcu.out"; exit 1; }
extra=()
if [[ "$mode" == firmware ]]; then
  extra=(--skip-slow --no-unconfigured-dcu "the firmware (tripod pil) has no unconfigured start")
else
  up "$work/ready2" "$pid2" || { echo "conformance: the unconfigured DCU did not come up"; cat "$work/dcu2.out"; exit 1; }
  extra=(--unconfigured-dcu "$(cat "$work/ready2")")
fi
python3 "$src/tools/conformance/conformance.py" --dcu "$(cat "$work/ready")" --key "$work/k.key" "${extra[@]}"
