#!/usr/bin/env bash
# The installed package, as a researcher's project sees it (issue 24):
#  1. `cmake --install` of this build into a temporary prefix puts the headers, the libraries with
#     tripodConfig.cmake and its version file, the robot files, the report's bundle and the tool in place;
#  2. a consumer outside the tree (test/install/) finds it with find_package(tripod 0.1 REQUIRED),
#     includes every installed header, links every library and runs (kinematics, a certified plan,
#     eq. 3, a DCU core, a simulated move); a version the package does not match is refused;
#  3. the core alone configures and builds with Eigen and Boost's headers only (TRIPOD_CORE_ONLY, with
#     yaml-cpp, xsimd, CLI11, nlohmann-json, libsodium and SQLite hidden from CMake), installs, and a
#     consumer of tripod::core and tripod::dcu alone builds against it and runs.
# usage: install_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1
build=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
say() { echo "install_test: $*"; }
need() { [ -e "$1" ] || { echo "install_test: missing after install: ${1#$tmp/}"; exit 1; }; }

# 1. the full install
cmake --install "$build" --prefix "$tmp/full" > "$tmp/install.log"
for f in lib/cmake/tripod/tripodConfig.cmake lib/cmake/tripod/tripodConfigVersion.cmake lib/cmake/tripod/tripodTargets.cmake \
         lib/libtripod_core.a lib/libtripod_dcu.a lib/libtripod_io.a lib/libtripod_host.a lib/libtripod_sim.a \
         include/tripod/kinematics.hpp include/tripod/io/robot_file.hpp include/dcu/core.hpp include/host/session.hpp \
         include/sim/closed_loop.hpp share/tripod/config/paper.yaml bin/tripod; do
  need "$tmp/full/$f"
done
if [ -d "$build/share/tripod/report" ]; then
  need "$tmp/full/share/tripod/report/report.js"
  need "$tmp/full/share/tripod/console/index.html"
fi
say "installed $(find "$tmp/full" -type f | wc -l) files"
# the installed tool runs from its own prefix: its default robot file is the installed one, and its
# report's page is made from the installed bundle (the source tree moved out of its way)
# (the help taken whole first: grep -q stops reading at its match, and under pipefail the tool's SIGPIPE
# would then fail the test)
help="$(cd "$tmp" && "$tmp/full/bin/tripod" --help)"
grep -q -- "--config TEXT=$tmp/full/share/tripod/config/paper.yaml" <<<"$help" \
  || { echo "install_test: the installed tool's default robot file is not share/tripod/config/paper.yaml:"; \
       "$tmp/full/bin/tripod" --help | grep -A1 -- --config; exit 1; }
(cd "$tmp" && "$tmp/full/bin/tripod" --json robot > /dev/null) || { echo "install_test: the installed tool's robot failed"; exit 1; }
if [ -d "$build/share/tripod/report" ]; then
  (cd "$tmp" && "$tmp/full/bin/tripod" plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --report "$tmp/move.html" > /dev/null) \
    || { echo "install_test: the installed tool's report failed"; exit 1; }
  need "$tmp/move.html"
fi
say "the installed tool runs on its installed robot file and report bundle"

# 2. the consumer against it
cmake -S "$src/test/install" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$tmp/full" -DCMAKE_BUILD_TYPE=Release > "$tmp/c.log" \
  || { cat "$tmp/c.log"; exit 1; }
grep "the installed headers" "$tmp/c.log"
cmake --build "$tmp/consumer" -j2 > "$tmp/cb.log" 2>&1 || { cat "$tmp/cb.log"; exit 1; }
"$tmp/consumer/consumer"
# the version file: a package of another minor version is not taken
sed 's/find_package(tripod 0.1 REQUIRED)/find_package(tripod 0.2 REQUIRED)/' "$src/test/install/CMakeLists.txt" > "$tmp/v.txt"
mkdir -p "$tmp/wrong" && cp "$tmp/v.txt" "$tmp/wrong/CMakeLists.txt" && cp "$src/test/install/consumer.cpp" "$tmp/wrong/"
if cmake -S "$tmp/wrong" -B "$tmp/wrong/b" -DCMAKE_PREFIX_PATH="$tmp/full" > "$tmp/w.log" 2>&1; then
  echo "install_test: find_package(tripod 0.2) took the 0.1 package"; exit 1
fi
grep -q "0.1.0" "$tmp/w.log" || { echo "install_test: the version refusal does not name the version"; cat "$tmp/w.log"; exit 1; }
say "find_package(tripod 0.2) refused"

# 3. the core alone, its other packages hidden
hide=(-DCMAKE_DISABLE_FIND_PACKAGE_yaml-cpp=ON -DCMAKE_DISABLE_FIND_PACKAGE_xsimd=ON -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON
      -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON
      -DCMAKE_DISABLE_FIND_PACKAGE_pybind11=ON -DCMAKE_DISABLE_FIND_PACKAGE_Python3=ON)
cmake -S "$src" -B "$tmp/core" -DTRIPOD_CORE_ONLY=ON -DTRIPOD_BUILD_EXAMPLES=OFF -DCMAKE_BUILD_TYPE=None "${hide[@]}" \
  > "$tmp/core.log" 2>&1 || { cat "$tmp/core.log"; exit 1; }
cmake --build "$tmp/core" -j2 > "$tmp/coreb.log" 2>&1 || { tail -30 "$tmp/coreb.log"; exit 1; }
cmake --install "$tmp/core" --prefix "$tmp/coreonly" > /dev/null
need "$tmp/coreonly/lib/libtripod_core.a"
need "$tmp/coreonly/lib/libtripod_dcu.a"
for f in lib/libtripod_io.a include/tripod/io include/host bin/tripod; do
  [ ! -e "$tmp/coreonly/$f" ] || { echo "install_test: the core-only install has $f"; exit 1; }
done
cmake -S "$src/test/install" -B "$tmp/consumer-core" -DCMAKE_PREFIX_PATH="$tmp/coreonly" -DCONSUMER_FULL=OFF \
  -DCMAKE_BUILD_TYPE=Release > "$tmp/cc.log" || { cat "$tmp/cc.log"; exit 1; }
cmake --build "$tmp/consumer-core" -j2 > "$tmp/ccb.log" 2>&1 || { cat "$tmp/ccb.log"; exit 1; }
"$tmp/consumer-core/consumer"
say "the core alone: built with Eigen and Boost only, installed and used"
