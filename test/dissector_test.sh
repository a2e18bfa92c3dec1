#!/usr/bin/env bash
# dissector_test.sh: checks the tripod Wireshark dissector on a capture.
#
#   bash test/dissector_test.sh LUA_FILE PCAP_FILE EXPECTED_FRAMES EXPECTED_BAD
#
# Runs tshark (never capturing: it only reads PCAP_FILE) with -X lua_script:LUA_FILE, under a fresh
# configuration (HOME, XDG_CONFIG_HOME and TMPDIR in a mktemp directory, removed at the end), and
# checks that
#   - the script loads without a Lua error and registers the protocol "tripod";
#   - the capture holds EXPECTED_FRAMES frames;
#   - every UDP packet decodes as tripod, with tripod.type and tripod.seq, and an Info column that
#     names the type and says seq=N (a type the protocol does not define is allowed only in a frame
#     marked bad);
#   - exactly EXPECTED_BAD frames are marked bad: tripod.crc_good false, or an expert info of the
#     group Malformed (or Wireshark's own malformed-packet marker); every bad frame has an expert info
#     of severity error and "[BAD CRC]" / "[MALFORMED]" in its Info column, matching the reason, and
#     no good frame has either marker or an error;
#   - no frame raised a Lua error while it was dissected;
#   - every good HELLO and CHALLENGE decodes its fields (Nh and the challenge; a CHALLENGE's reason too)
#     and shows them in its Info column; every good CHALLENGE echoes the Nh of a HELLO of the capture,
#     and each of reason "challenge" gives a challenge other than 0 that a HELLO of the capture carries;
#     a capture with a HELLO of challenge 0 (a host's first) and a WELCOME holds a CHALLENGE (protocol
#     1.0: the DCU welcomes a HELLO only with the challenge it gave);
#   - a display filter on the same criteria counts the same bad frames.
# Prints one summary line on standard output (details of failures on standard error) and exits
# 0 on success, 1 on a failed check, 2 on a usage error.

set -u

usage() {
    echo "usage: bash $0 LUA_FILE PCAP_FILE EXPECTED_FRAMES EXPECTED_BAD" >&2
    exit 2
}

[ "$#" -eq 4 ] || usage
lua_file=$1
pcap_file=$2
expected_frames=$3
expected_bad=$4

case "$expected_frames" in '' | *[!0-9]*) echo "EXPECTED_FRAMES must be a number" >&2; usage ;; esac
case "$expected_bad" in '' | *[!0-9]*) echo "EXPECTED_BAD must be a number" >&2; usage ;; esac
if [ ! -r "$lua_file" ]; then echo "dissector_test: FAIL: cannot read $lua_file"; exit 1; fi
if [ ! -r "$pcap_file" ]; then echo "dissector_test: FAIL: cannot read $pcap_file"; exit 1; fi
if ! command -v tshark >/dev/null 2>&1; then echo "dissector_test: FAIL: tshark not found"; exit 1; fi

work=$(mktemp -d "${TMPDIR:-/tmp}/dissector_test.XXXXXX") || { echo "dissector_test: FAIL: mktemp"; exit 1; }
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/home" "$work/config" "$work/tmp"

# a fresh configuration: no personal preferences, profiles or plugins can interfere
run_tshark() {
    env HOME="$work/home" XDG_CONFIG_HOME="$work/config" TMPDIR="$work/tmp" \
        WIRESHARK_CONFIG_DIR="$work/config/wireshark" tshark "$@"
}

# absolute paths, since tshark runs from the caller's directory anyway but messages are clearer
lua_abs=$(cd "$(dirname "$lua_file")" && pwd)/$(basename "$lua_file")
pcap_abs=$(cd "$(dirname "$pcap_file")" && pwd)/$(basename "$pcap_file")

failures=0
fail() {
    echo "dissector_test: $*" >&2
    failures=$((failures + 1))
}

# 1. the script loads and registers the protocol
run_tshark -G protocols -X "lua_script:$lua_abs" >"$work/protocols" 2>"$work/protocols.err"
if grep -q -i -E 'lua.*error|error during loading' "$work/protocols.err"; then
    fail "the Lua script does not load: $(grep -i -m1 -E 'error' "$work/protocols.err")"
fi
if ! awk -F'\t' '$3 == "tripod" { found = 1 } END { exit !found }' "$work/protocols"; then
    fail "the script does not register the protocol tripod"
fi

# 2. dissect the capture
run_tshark -n -r "$pcap_abs" -X "lua_script:$lua_abs" -T fields \
    -E separator=/t -E occurrence=a -E aggregator=, -E header=n \
    -e frame.number -e udp.srcport -e tripod -e tripod.type -e tripod.seq -e tripod.crc_good \
    -e _ws.expert.group -e _ws.expert.severity -e _ws.malformed -e _ws.lua.error \
    -e tripod.hello.nh -e tripod.hello.challenge -e tripod.challenge.nh -e tripod.challenge.challenge \
    -e tripod.challenge.reason -e _ws.col.Info \
    >"$work/fields" 2>"$work/fields.err"
rc=$?
if [ "$rc" -ne 0 ]; then
    fail "tshark exited with $rc: $(grep -v -i 'running as user' "$work/fields.err" | head -n 1)"
fi
if grep -q -i -E 'lua.*error|error during loading' "$work/fields.err"; then
    fail "Lua error: $(grep -i -m1 -E 'error' "$work/fields.err")"
fi

# the checks per frame; awk prints "frames udp tripod bad" on its last line, failures before it
awk -F'\t' '
BEGIN {
    name["1"] = "HELLO"; name["2"] = "HEARTBEAT"; name["3"] = "COMMAND"; name["4"] = "KNOTS"
    name["5"] = "RESEND"; name["129"] = "WELCOME"; name["130"] = "ACK"; name["131"] = "TELEMETRY"
    name["132"] = "KNOTS_ACK"; name["133"] = "STATE"; name["134"] = "GONE"; name["135"] = "CHALLENGE"
    reason["1"] = "challenge"; reason["2"] = "version"; reason["3"] = "hello"
    MALFORMED = 117440512   # PI_MALFORMED, 0x07000000
    ERROR = 8388608         # PI_ERROR, 0x00800000
    frames = udp = tripod = bad = 0
    challenges = welcomes = hello_zero = 0
}
function first(s,   a) { split(s, a, ","); return a[1] }
function number(s) {
    s = first(s)
    if (s ~ /^0[xX][0-9a-fA-F]+$/) return strtonum_hex(s)
    return s + 0
}
function strtonum_hex(s,   i, c, v) {
    v = 0
    s = tolower(substr(s, 3))
    for (i = 1; i <= length(s); i++) { c = index("0123456789abcdef", substr(s, i, 1)) - 1; v = v * 16 + c }
    return v
}
function has(list, value, label,   a, i, n) {
    n = split(list, a, ",")
    for (i = 1; i <= n; i++) {
        if (a[i] == "") continue
        if (tolower(a[i]) == tolower(label)) return 1
        if (a[i] ~ /^[0-9]+$/ && a[i] + 0 == value) return 1
        if (a[i] ~ /^0[xX]/ && strtonum_hex(a[i]) == value) return 1
    }
    return 0
}
function problem(msg) { print "frame " $1 ": " msg; problems++ }
{
    frames++
    fno = $1; sport = $2; proto = $3; type = $4; seq = $5; crc_good = $6
    groups = $7; severities = $8; ws_malformed = $9; lua_error = $10
    hello_nh = $11; hello_challenge = $12; challenge_nh = $13; challenge_challenge = $14; challenge_reason = $15
    info = $16
    if (lua_error != "") problem("a Lua error while dissecting: " info)
    if (sport == "") next
    udp++
    if (proto == "" && type == "") { problem("UDP packet not decoded as tripod: " info); next }
    tripod++
    if (type == "") problem("no tripod.type")
    if (seq == "") problem("no tripod.seq")
    t = number(type) ""
    cg = tolower(first(crc_good))
    crc_bad = (cg == "0" || cg == "false")
    malformed = has(groups, MALFORMED, "Malformed") || ws_malformed != ""
    is_bad = crc_bad || malformed
    if (is_bad) bad++
    if (t in name) {
        if (index(" " info " ", " " name[t] " ") == 0 && index(info, name[t] " ") != 1)
            problem("Info does not name the type " name[t] ": " info)
    } else if (!malformed) {
        problem("undefined type " type " not marked malformed: " info)
    }
    if (seq != "" && index(info, "seq=" first(seq)) == 0) problem("Info does not show seq=" first(seq) ": " info)
    if (crc_bad != (index(info, "[BAD CRC]") > 0)) problem("crc_good and [BAD CRC] in Info disagree: " info)
    if (has(groups, MALFORMED, "Malformed") != (index(info, "[MALFORMED]") > 0))
        problem("malformed expert info and [MALFORMED] in Info disagree: " info)
    if (is_bad && !has(severities, ERROR, "Error")) problem("marked bad without an expert info of severity error")
    if (!is_bad && has(severities, ERROR, "Error")) problem("an expert info of severity error in a frame not marked bad: " info)
    # the handshake: HELLO and CHALLENGE (protocol 1.0), their fields and their Info. A bad HELLO is
    # answered too (a CHALLENGE of reason version or hello): its Nh and challenge count, when decoded
    if (t == "1" && hello_nh != "" && hello_challenge != "") {
        hello_nonce[tolower(first(hello_nh))] = 1
        carried[tolower(first(hello_challenge))] = 1   # (64 bits: compared as text, not as awk numbers)
    }
    if (is_bad) next
    if (t == "1") {
        if (hello_nh == "" || hello_challenge == "") { problem("a HELLO without its Nh or its challenge: " info); next }
        hc = tolower(first(hello_challenge))
        if (hc ~ /^0x0+$/) hello_zero++
        if (index(info, "challenge=" hc) == 0)
            problem("Info does not show the HELLO'"'"'s challenge " first(hello_challenge) ": " info)
    } else if (t == "135") {
        challenges++
        if (challenge_nh == "" || challenge_challenge == "" || challenge_reason == "") {
            problem("a CHALLENGE without its Nh, its challenge or its reason: " info); next
        }
        r = number(challenge_reason) ""
        cc = tolower(first(challenge_challenge))
        if (!(r in reason)) problem("a CHALLENGE of an unknown reason " r ": " info)
        else if (index(info, "reason=" reason[r] " challenge=" cc) == 0)
            problem("Info does not show the CHALLENGE'"'"'s reason " reason[r] " and challenge " first(challenge_challenge) ": " info)
        echoed[challenges] = tolower(first(challenge_nh)); echoed_frame[challenges] = fno
        if (r == "1") {
            if (cc ~ /^0x0+$/) problem("a CHALLENGE of reason challenge gives challenge 0: " info)
            given[fno] = cc
        }
    } else if (t == "129") welcomes++
}
END {
    for (i = 1; i <= challenges; i++)
        if (!(echoed[i] in hello_nonce))
            print "frame " echoed_frame[i] ": the CHALLENGE echoes Nh " echoed[i] ", no HELLO'"'"'s in the capture"
    for (f in given)
        if (!(given[f] in carried))
            print "frame " f ": no HELLO of the capture carries the challenge this CHALLENGE gave"
    if (hello_zero > 0 && welcomes > 0 && challenges == 0)
        print "a HELLO of challenge 0 and a WELCOME, but no CHALLENGE decoded"
    print frames, udp, tripod, bad
}
' "$work/fields" >"$work/checks"
counts=$(tail -n 1 "$work/checks")
if [ "$(wc -l <"$work/checks")" -gt 1 ]; then
    while IFS= read -r line; do fail "$line"; done < <(sed '$d' "$work/checks")
fi
read -r frames udp decoded bad <<<"$counts"
frames=${frames:-0}; udp=${udp:-0}; decoded=${decoded:-0}; bad=${bad:-0}

# 3. the same count of bad frames by a display filter
filter='tripod.crc_good == 0 || _ws.expert.group == 0x07000000 || _ws.malformed'
filtered=$(run_tshark -n -r "$pcap_abs" -X "lua_script:$lua_abs" -Y "$filter" -T fields -e frame.number \
    2>"$work/filter.err" | grep -c .)
if [ "$filtered" != "$bad" ]; then
    fail "the display filter '$filter' finds $filtered bad frames, the field check $bad"
fi

[ "$frames" -eq "$expected_frames" ] || fail "$frames frames, expected $expected_frames"
[ "$bad" -eq "$expected_bad" ] || fail "$bad frames marked bad, expected $expected_bad"
[ "$udp" -gt 0 ] || fail "no UDP packet in the capture"

summary="$frames frames ($expected_frames expected), $udp UDP, $decoded decoded as tripod, $bad bad ($expected_bad expected)"
if [ "$failures" -eq 0 ]; then
    echo "dissector_test: PASS: $summary"
    exit 0
fi
echo "dissector_test: FAIL ($failures problems): $summary"
exit 1
