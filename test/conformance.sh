#!/usr/bin/env bash
# The conformance suite (tools/conformance/conformance.py, a second implementation of docs/protocol.md
# written from its text) against a DCU: tripod dcu-sim over UDP or a pseudo-terminal, or the firmware
# in QEMU over its pseudo-terminal (tripod pil --pty). Loopback only; every process bounded in time.
#
#   bash test/conformance.sh udp|pty|firmware SOURCE_DIR TRIPOD
set -uo pipefail
mode="$1" src="$2" tripod="$3"
work="$(mktemp -d "${TMPDIR:-/tmp}/conformance.XXXXXX")" || exit 2
pid=""
cleanup() { [[ -n "$pid" ]] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
"$tripod" keygen --out "$work/k.key" > /dev/null || exit 2
case "$mode" in
  udp) "$tripod" dcu-sim --key "$work/k.key" --listen udp://127.0.0.1:0 --ready "$work/ready" --exit-after 300 > "$work/dcu.out" 2>&1 & pid=$! ;;
  pty) "$tripod" dcu-sim --key "$work/k.key" --pty "$work/dcu.pty" --ready "$work/ready" --exit-after 300 > "$work/dcu.out" 2>&1 & pid=$! ;;
  firmware) "$tripod" pil --pty "$work/dcu.pty" --key "$work/k.key" --ready "$work/ready" --exit-after 600 > "$work/dcu.out" 2>&1 & pid=$! ;;
  *) echo "usage: conformance.sh udp|pty|firmware SOURCE_DIR TRIPOD" >&2; exit 2 ;;
esac
for _ in $(seq 600); do [[ -s "$work/ready" ]] && break; kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
[[ -s "$work/ready" ]] || { echo "conformance: the DCU did not come up"; cat "$work/dcu.out"; exit 1; }
extra=()
[[ "$mode" == firmware ]] && extra=(--skip-slow)
python3 "$src/tools/conformance/conformance.py" --dcu "$(cat "$work/ready")" --key "$work/k.key" "${extra[@]}"
