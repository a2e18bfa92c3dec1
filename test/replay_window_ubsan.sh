#!/usr/bin/env bash
# Builds the replay window (dcu/src/wire.cpp) with its model test under UBSan, every finding fatal, and
# runs it: bash test/replay_window_ubsan.sh SOURCE_DIR
set -euo pipefail
src="$(cd "${1:-.}" && pwd)"
w="$(mktemp -d "${TMPDIR:-/tmp}/replay_ubsan.XXXXXX")"
trap 'rm -rf "$w"' EXIT
g++ -std=c++20 -O1 -g -fsanitize=undefined -fno-sanitize-recover=all -I"$src/dcu/include" \
    "$src/test/replay_window_ubsan.cpp" "$src/dcu/src/wire.cpp" -o "$w/replay_window_ubsan"
"$w/replay_window_ubsan"
