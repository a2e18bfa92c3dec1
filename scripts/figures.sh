#!/usr/bin/env bash
# The README's images: runs the main job into out/ and screenshots its report's figures in headless
# Chromium into docs/img/. Run after scripts/demo.sh (or scripts/test.sh) has set up and built.
set -euo pipefail
cd "$(dirname "$0")/.."
build/bin/tripod demo --out out > /dev/null
node web/tools/figures.mjs out/report.html docs/img
