#!/usr/bin/env bash
# The station's soak: an hour of the DCU's time at dcu-sim --speed 10 (six minutes of wall time), 60
# cycles of moves held and resumed, moves stopped mid-way, moves re-targeted mid-way, jogs, taught points and moves to them, the
# station idle between them. Prints the figures: the cycles' outcomes, the station's memory at the start
# and the end, its processor time, the log's size per hour of DCU time, and the telemetry samples
# expected, received, recovered and missing. The suite runs the same test over five minutes of DCU time.
#
#   bash scripts/soak.sh [DCU_SECONDS] [SPEED]        (default 3600 10; needs build/, scripts/build.sh)
#
# The DCU's watchdog is given the wall-clock time it has on a real machine (dcu-sim --watchdog 0.1 x
# SPEED: 100 ms), and as root the station runs under SCHED_FIFO (station --realtime 20), as a station
# beside a robot should.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/bin/station_test ] || { echo "soak: build first (bash scripts/build.sh)" >&2; exit 2; }
rt=""
[ "$(id -u)" = 0 ] && rt=20
TRIPOD_SOAK_DCU_S="${1:-3600}" TRIPOD_SOAK_SPEED="${2:-10}" TRIPOD_SOAK_REALTIME="${TRIPOD_SOAK_REALTIME:-$rt}" \
  build/bin/station_test --gtest_filter=Station.Soak
