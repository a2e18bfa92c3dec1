#!/usr/bin/env bash
# Mutation testing of the DCU's link checks against the conformance suite (docs/protocol.md, issue 22):
# each check of the link deleted, or nudged by one (a byte of the tag, a step of the window, one of the
# challenge), in the DCU's own source; `tripod` rebuilt; `tools/conformance/conformance.py` run against
# `tripod dcu-sim` over UDP. Some named row must fail, or the check is untested ("SURVIVED").
#
#   bash test/link_mutations.sh SOURCE_DIR BUILD_DIR [NAME ...]
#
# By hand, not under ctest: it edits SOURCE_DIR's dcu/ in place (each file restored from a copy after
# each mutation, and on any exit) and rebuilds BUILD_DIR's tripod after each, then once more at the end.
# Exit status: 0 when the baseline passes and every mutation is killed; 1 when one survived; 2 otherwise.
set -uo pipefail
die() { echo "link_mutations: ERROR: $*" >&2; exit 2; }
[[ $# -ge 2 ]] || die "usage: bash $0 SOURCE_DIR BUILD_DIR [NAME ...]"
src="$(cd "$1" && pwd)" || die "no $1"
build="$(cd "$2" && pwd)" || die "no $2"
shift 2
only=("$@")
suite="$src/tools/conformance/conformance.py"
tripod="$build/bin/tripod"
[[ -f "$suite" ]] || die "no $suite"
work="$(mktemp -d "${TMPDIR:-/tmp}/link_mutations.XXXXXX")" || die "mktemp"
cp "$src/dcu/src/unit.cpp" "$src/dcu/src/wire.cpp" "$src/dcu/include/dcu/wire.hpp" "$work/"
restore() {
  cp "$work/unit.cpp" "$src/dcu/src/unit.cpp"
  cp "$work/wire.cpp" "$src/dcu/src/wire.cpp"
  cp "$work/wire.hpp" "$src/dcu/include/dcu/wire.hpp"
}
cleanup() {
  restore
  cmake --build "$build" --target tripod -j"$(nproc)" > /dev/null 2>&1 || echo "link_mutations: WARNING: the final rebuild failed" >&2
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# name # file # the line's text (a fixed string, found exactly once) # its replacement
mutations=(
  "tag-deleted#dcu/include/dcu/wire.hpp#  if (!mac.verify16(f, body, f + body)) return Refusal::mac;#"
  "tag-15-bytes#dcu/src/unit.cpp#  return equal_ct(full, tag, wire::kTag);#  return equal_ct(full, tag, wire::kTag - 1);"
  "crc-deleted#dcu/include/dcu/wire.hpp#  if (crc32(f, body + kTag) != get32(f + body + kTag)) return Refusal::crc;#"
  "window-deleted#dcu/src/unit.cpp#  if (h.session == 0 || (h.session != current_ && !pending) || !w.fresh(h.seq)) {#  if (h.session == 0 || (h.session != current_ && !pending)) {"
  "window-edge#dcu/src/wire.cpp#  return back < 64 && !((seen >> back) & 1);#  return back <= 64 && !(back < 64 && ((seen >> back) & 1));"
  "window-seen-ignored#dcu/src/wire.cpp#  return back < 64 && !((seen >> back) & 1);#  return back < 64;"
  "session-deleted#dcu/src/unit.cpp#  if (h.session == 0 || (h.session != current_ && !pending) || !w.fresh(h.seq)) {#  if (!w.fresh(h.seq)) {"
  "hello-challenge-deleted#dcu/src/unit.cpp#  else if (m.challenge != challenge_) why = wire::kChallenged;  // (challenge_ is never 0)#"
  "hello-challenge-plus-one#dcu/src/unit.cpp#  else if (m.challenge != challenge_) why = wire::kChallenged;  // (challenge_ is never 0)#  else if (m.challenge != challenge_ && m.challenge != challenge_ + 1) why = wire::kChallenged;"
  "hello-challenge-reused#dcu/src/unit.cpp#  challenge_ = fresh_challenge();  // each challenge welcomes one HELLO#"
  "hello-seq-unchecked#dcu/src/unit.cpp#  else if (h.session != 0 || h.seq != 0) why = wire::kBadHello;#"
  "size-deleted#dcu/include/dcu/wire.hpp#  if (n < kOverhead || n > kMaxFrame || n != kOverhead + get16(f + 2)) return Refusal::malformed;#  if (n < kOverhead || n > kMaxFrame) return Refusal::malformed;"
  "payload-size-deleted#dcu/src/unit.cpp#  if (!ok) {#  if (false) {"
  "release-not-answered-again#dcu/src/unit.cpp#  if (released_ != 0 && h.session == released_) {#  if (false) {"
  "retransmission-by-id#dcu/src/unit.cpp#      } else if (m.id == last_id_ && m.id != 0 && same_command(last_cmd_, p)) {#      } else if (m.id == last_id_ && m.id != 0) {"
  "resends-one-at-a-time#dcu/src/unit.cpp#      resends_[(resend_head_ + resend_n_++) % kResends] = {r.first, r.count};#      resend_n_ = 0, resend_head_ = 0, resends_[resend_n_++] = {r.first, r.count};"
)

run_suite() {  # the suite against a fresh dcu-sim; its table in $1
  local out="$1" ready="$work/ready" key="$work/k.key"
  rm -f "$ready"
  [[ -f "$key" ]] || "$tripod" keygen --out "$key" > /dev/null || return 2
  "$tripod" dcu-sim --key "$key" --listen udp://127.0.0.1:0 --ready "$ready" --exit-after 300 > "$work/sim.out" 2>&1 &
  local sim=$!
  for _ in $(seq 100); do [[ -s "$ready" ]] && break; sleep 0.1; done
  [[ -s "$ready" ]] || { kill $sim 2>/dev/null; return 2; }
  timeout 240 python3 "$suite" --dcu "$(cat "$ready")" --key "$key" --skip-slow > "$out" 2>&1
  local code=$?
  kill $sim 2>/dev/null
  wait $sim 2>/dev/null
  return $code
}

cmake --build "$build" --target tripod -j"$(nproc)" > "$work/build.log" 2>&1 || die "the baseline does not build"
run_suite "$work/base.txt"
[[ $? -eq 0 ]] || { cat "$work/base.txt"; die "the baseline fails the suite"; }
echo "baseline: $(tail -1 "$work/base.txt")"
survived=0
for m in "${mutations[@]}"; do
  IFS='#' read -r name file from to <<< "$m"
  if [[ ${#only[@]} -gt 0 && ! " ${only[*]} " =~ " $name " ]]; then continue; fi
  n=$(grep -cF -- "$from" "$src/$file")
  [[ "$n" -eq 1 ]] || { restore; die "$name: its line is in $file $n times"; }
  FROM="$from" TO="$to" python3 - "$src/$file" <<'EOF'
import os, sys
p = sys.argv[1]
s = open(p).read()
s = s.replace(os.environ["FROM"], os.environ["TO"], 1)
open(p, "w").write(s)
EOF
  if ! cmake --build "$build" --target tripod -j"$(nproc)" > "$work/build.log" 2>&1; then
    tail -5 "$work/build.log"; restore; die "$name: the mutant does not build"
  fi
  run_suite "$work/$name.txt"
  code=$?
  failed=$(grep -E "\bFAIL\b" "$work/$name.txt" | head -4 | sed -E 's/ +/ /g' | cut -c1-110 | paste -sd ';' -)
  [[ -n "$failed" ]] || failed="$(tail -2 "$work/$name.txt" | paste -sd ' ' - | cut -c1-200)"  # (no row: the suite's own last words)
  if [[ $code -eq 1 ]]; then
    echo "killed   $name: $failed"
  else
    echo "SURVIVED $name (suite exit $code)"
    survived=$((survived + 1))
  fi
  restore
done
[[ $survived -eq 0 ]] && { echo "every mutation killed"; exit 0; }
echo "$survived survived"
exit 1
