#!/usr/bin/env bash
# The station's edge rules by deletion (run by hand, as the closing notes report it):
#
#   bash test/station_mutations.sh [SOURCE_DIR] [BUILD_DIR]       (default . and ./build, built first)
#
# Each rule of apps/tripod/station_api.cpp is one line marked `// EDGE(name)` (a name may mark several
# lines). For each name its lines are deleted from a copy, a tripod of its own is linked with it (the
# build's other objects as they are) and station_test's edge and WebSocket tests are run against it:
# some test must fail, or the rule is untested ("SURVIVED"). Writes only under a temporary folder.
set -uo pipefail
src="$(cd "${1:-.}" && pwd)"; b="$(cd "${2:-$src/build}" && pwd)"
w="$(mktemp -d "${TMPDIR:-/tmp}/station_mutations.XXXXXX")"
trap 'rm -rf "$w"' EXIT
defs=$(sed -n 's/^CXX_DEFINES = //p' $b/CMakeFiles/tripod.dir/flags.make)
incs=$(sed -n 's/^CXX_INCLUDES = //p' $b/CMakeFiles/tripod.dir/flags.make)
# the test against the mutant's path
tdefs=$(sed -n 's/^CXX_DEFINES = //p' $b/test/CMakeFiles/station_test.dir/flags.make | sed "s#TRIPOD_BIN=\\\\\"[^ ]*tripod\\\\\"#TRIPOD_BIN=\\\\\"$w/tripod\\\\\"#")
tincs=$(sed -n 's/^CXX_INCLUDES = //p' $b/test/CMakeFiles/station_test.dir/flags.make)
(cd $b/test && eval c++ -O1 $tdefs $tincs -std=c++20 -c $src/test/station_test.cpp -o $w/station_test.o) || { echo "test build failed"; exit 2; }
tlink=$(cat $b/test/CMakeFiles/station_test.dir/link.txt | sed "s#CMakeFiles/station_test.dir/station_test.cpp.o#$w/station_test.o#; s#-o [^ ]*station_test#-o $w/station_test#")
(cd $b/test && eval $tlink) || { echo "test link failed"; exit 2; }
link=$(cat $b/CMakeFiles/tripod.dir/link.txt | sed "s#CMakeFiles/tripod.dir/apps/tripod/station_api.cpp.o#$w/station_api.o#; s#-o [^ ]*bin/tripod#-o $w/tripod#")
survived=0
for rule in $(grep -o 'EDGE([a-z-]*)' "$src/apps/tripod/station_api.cpp" | sort -u | sed 's/EDGE(\(.*\))/\1/'); do
  grep -v "EDGE($rule)" "$src/apps/tripod/station_api.cpp" > $w/station_api.cpp
  (cd $b && eval c++ $defs $incs -I$src/apps/tripod -O1 -std=c++20 -c $w/station_api.cpp -o $w/station_api.o) || { echo "rule $rule: the mutant does not compile"; continue; }
  (cd $b && eval $link) || { echo "rule $rule: the mutant does not link"; continue; }
  out=$($w/station_test --gtest_filter='*Edge*:*Watchers*' 2>&1)
  failed=$(echo "$out" | grep -E '^\[  FAILED  \] Station\.[A-Za-z]+ \(' | sed -E 's/.*(Station\.[A-Za-z]+).*/\1/' | sort -u | tr '\n' ' ')
  if [ -n "$failed" ]; then echo "rule $rule: killed by $failed"; else echo "rule $rule: SURVIVED"; survived=1; fi
done
exit ${survived:-0}
