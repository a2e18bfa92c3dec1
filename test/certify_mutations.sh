#!/usr/bin/env bash
# Mutation testing of the certified check's rules.
#
#   bash test/certify_mutations.sh SOURCE_DIR CORE_LIBRARY
#
# Every rule of the check is a line of SOURCE_DIR/src/certify.cpp marked `// RULE(name)`, a whole
# statement. In a copy of certify.cpp each such line is made conditional on a switch read at start
# (`if (tripod_mutant != K) { the line }`, K the rule's number), and the copy is compiled once and linked
# with test/certify_test.cpp ahead of CORE_LIBRARY (libtripod_core.a: its own certify.o is then not
# used). Run with TRIPOD_MUTANT=K, the test runs without rule K's lines, as if they were deleted; some
# test must fail, or the rule is untested ("SURVIVED"). Exit status: 0 when the baseline passes and
# every rule is killed, 1 when one survived, 2 when something else went wrong. Writes only under a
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

names=$(grep -o 'RULE([a-z_]*)' "$work/certify.cpp" | sort -u | sed 's/RULE(\(.*\))/\1/')
[[ -n "$names" ]] || die "no rules marked"
# each marked line behind its rule's switch; every marked line must have been taken
k=0
edits=()
for n in $names; do
  k=$((k + 1))
  edits+=(-e "s|^\([[:space:]]*\)\(.*;\)[[:space:]]*// RULE($n)[[:space:]]*\$|\1if (tripod_mutant != $k) { \2 }  // RULE($n)|")
done
{ echo 'extern int tripod_mutant;'; sed "${edits[@]}" "$work/certify.cpp"; } >"$work/switched.cpp"
marked=$(grep -c '// RULE(' "$work/certify.cpp")
switched=$(grep -c '^[[:space:]]*if (tripod_mutant != [0-9]*) {.*}  // RULE(' "$work/switched.cpp")
[[ "$marked" -eq "$switched" ]] || die "$marked lines marked, $switched of them put behind a switch (a rule must be one whole statement on its line)"
printf '#include <cstdlib>\nint tripod_mutant = [] { const char* k = std::getenv("TRIPOD_MUTANT"); return k ? std::atoi(k) : 0; }();\n' >"$work/switch.cpp"

"$CXX" "${flags[@]}" -c "$src/test/certify_test.cpp" -o "$work/test.o" || die "the test does not compile"
"$CXX" "${flags[@]}" -c "$work/switched.cpp" -o "$work/certify.o" || die "the switched certify.cpp does not compile"
"$CXX" "${flags[@]}" -c "$work/switch.cpp" -o "$work/switch.o" || die "the switch does not compile"
"$CXX" "$work/test.o" "$work/certify.o" "$work/switch.o" "$lib" -lgtest_main -lgtest -pthread -o "$work/t" || die "the test does not link"
# runs the tests named by $2 (a gtest filter) without rule $1 (0: none); the test's exit status
run() {
  TRIPOD_MUTANT="$1" timeout 600 "$work/t" --gtest_fail_fast --gtest_brief=1 --gtest_filter="$2" >"$work/log" 2>&1
}
# the baseline: every test passes with every rule in; a mutant: the test of each limit on its own, or
# (for the rules of the look in lanes, RULE(lanes_...)) the comparison of that look with the look one
# sub-interval at a time, must fail
run 0 '*'
[[ $? -eq 0 ]] || { cat "$work/log"; die "the baseline fails"; }
survived=0
k=0
for n in $names; do
  k=$((k + 1))
  run "$k" 'Certify.EveryLimitIsCheckedOnItsOwn:Certify.TheLookInLanesKeepsTheRootsTheLookOneAtATimeKeeps'
  rc=$?
  if [[ $rc -eq 0 ]]; then echo "SURVIVED  $n"; survived=1; else echo "killed    $n ($(grep -m1 -o 'Certify\.[A-Za-z]*\|Enclosure\.[A-Za-z]*' "$work/log"))"; fi
done
exit $survived
