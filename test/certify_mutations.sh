#!/usr/bin/env bash
# Mutation testing of the certified check's rules.
#
#   bash test/certify_mutations.sh SOURCE_DIR CORE_LIBRARY
#
# Every rule of the check is a line of SOURCE_DIR/src/certify.cpp marked `// RULE(name)`. For each name
# the lines marked with it are deleted from a copy of certify.cpp, which is compiled and linked with
# test/certify_test.cpp ahead of CORE_LIBRARY (libtripod_core.a: its own certify.o is then not used);
# some test must fail, or the rule is untested ("SURVIVED"). Exit status: 0 when the baseline passes
# and every rule is killed, 1 when one survived, 2 when something else went wrong. Writes only under a
# mktemp directory, removed on exit.
set -uo pipefail

die() { echo "certify_mutations: ERROR: $*" >&2; exit 2; }
[[ $# -eq 2 ]] || die "usage: bash $0 SOURCE_DIR CORE_LIBRARY"
src="$(cd "$1" && pwd)" || die "no $1"
lib="$2"
[[ -f "$src/src/certify.cpp" && -f "$lib" ]] || die "no $src/src/certify.cpp or no $lib"
CXX="${CXX:-g++}"
flags=(-std=c++20 -O2 -ffp-contract=off -fno-math-errno -Wno-psabi -I"$src/include" -I/usr/include/eigen3)
work="$(mktemp -d "${TMPDIR:-/tmp}/certify_mutations.XXXXXX")" || die "mktemp failed"
trap 'rm -rf "$work"' EXIT
cp "$src/src/certify.cpp" "$src/src/enclosure.hpp" "$src/src/enclosure_lanes.hpp" "$work/" || die "cannot copy the sources"

"$CXX" "${flags[@]}" -c "$src/test/certify_test.cpp" -o "$work/test.o" || die "the test does not compile"
# builds and runs one version of certify.cpp (with the tests named by $2, a gtest filter): the test's
# exit status
run() {
  "$CXX" "${flags[@]}" -c "$1" -o "$work/certify.o" || return 100
  "$CXX" "$work/test.o" "$work/certify.o" "$lib" -lgtest_main -lgtest -pthread -o "$work/t" || return 100
  timeout 600 "$work/t" --gtest_fail_fast --gtest_brief=1 --gtest_filter="$2" >"$work/log" 2>&1
}
# the baseline: every test passes; a mutant: the test of each limit on its own, or (for the rules of the
# look in lanes, RULE(lanes_...)) the comparison of that look with the look one sub-interval at a time,
# must fail
run "$work/certify.cpp" '*'

[[ $? -eq 0 ]] || { cat "$work/log"; die "the baseline fails"; }
names=$(grep -o 'RULE([a-z_]*)' "$work/certify.cpp" | sort -u | sed 's/RULE(\(.*\))/\1/')
[[ -n "$names" ]] || die "no rules marked"
survived=0
for n in $names; do
  sed "/RULE($n)/d" "$work/certify.cpp" >"$work/mutant.cpp"
  run "$work/mutant.cpp" 'Certify.EveryLimitIsCheckedOnItsOwn:Certify.TheLookInLanesKeepsTheRootsTheLookOneAtATimeKeeps'
  rc=$?
  if [[ $rc -eq 100 ]]; then die "the mutant without $n does not build"; fi
  if [[ $rc -eq 0 ]]; then echo "SURVIVED  $n"; survived=1; else echo "killed    $n ($(grep -m1 -o 'Certify\.[A-Za-z]*\|Enclosure\.[A-Za-z]*' "$work/log"))"; fi
done
exit $survived
