#!/usr/bin/env bash
# The main job: set up, build, and run `tripod demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
exec build/bin/tripod demo "$@"
