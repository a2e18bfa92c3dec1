#!/usr/bin/env bash
# Installs what the project builds and tests with: Debian packages, then the report's web packages
# (three.js, Plotly.js, esbuild, playwright-core) from the npm registry into web/node_modules, as
# web/package-lock.json pins them. Idempotent; run as root.
set -euo pipefail
cd "$(dirname "$0")/.."
pkgs=(g++ cmake make libeigen3-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
      libgtest-dev libgmock-dev libbenchmark-dev libboost-dev libxsimd-dev libsodium-dev libsqlite3-dev pkg-config valgrind
      gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm tshark clang libfuzzer-14-dev libclang-rt-14-dev
      chromium fonts-liberation fonts-dejavu-core ca-certificates python3
      pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib libmujoco-dev)
# Node.js and npm: the machine's own if it has them, else Debian's
command -v node > /dev/null && command -v npm > /dev/null || pkgs+=(nodejs npm)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# the web packages, again only when the lock file changed since the last install
if [ ! -f web/node_modules/.package-lock.json ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  echo "installing the report's web packages (web/package-lock.json)"
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi
