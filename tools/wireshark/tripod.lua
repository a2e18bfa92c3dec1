-- tripod.lua: a Wireshark dissector for the tripod host <-> DCU protocol, protocol 1.0
-- (docs/protocol.md), carried in UDP datagrams: one frame per datagram.
--
-- Use:   wireshark -X lua_script:tools/wireshark/tripod.lua capture.pcap
--        tshark    -X lua_script:tools/wireshark/tripod.lua -r capture.pcap [-V]
-- or copy it into the personal Lua plugin folder (~/.local/lib/wireshark/plugins/).
--
-- The dissector is registered on UDP port 5555 (a preference) and as a heuristic UDP dissector
-- (major version 1 in the first byte, size = 36 + length, length <= 524, a defined type), so it finds
-- frames on any port.
-- It checks the frame's size (36 to 560 bytes), the CRC-32, the version, the type and the payload as
-- a receiver does: its size for its type, a KNOTS count in 1..32 that matches the knots present, a
-- RESEND count in 1..64, a HELLO of major version 1 in session 0 with sequence number 0 (the DCU answers
-- any other with a CHALLENGE of reason "version" or "hello"); a failure is an expert info of severity
-- error and "[BAD CRC]" / "[MALFORMED]" in the Info column. Sequence number 0 and session 0 outside a
-- HELLO or a CHALLENGE, a CHALLENGE outside session 0 or with a sequence number other than 0, and a
-- WELCOME's sequence number other than 1 (refused as replays) are warnings.
-- The tag (truncated HMAC-SHA-256) is shown but not verified unless the key is given as a preference
-- (64 hexadecimal digits, as `tripod keygen` writes it); then the tag and a WELCOME's session id
-- are verified too.
--
-- Written for Wireshark 4.0 (Lua 5.2, bit32).

local bit = bit32
local band, bor, bxor, rshift, lshift, bnot = bit.band, bit.bor, bit.bxor, bit.rshift, bit.lshift, bit.bnot

local MIN_FRAME, MAX_PAYLOAD, HEADER, TRAILER = 36, 524, 16, 20  -- frames of 36 to 560 bytes
local MAX_KNOTS, MAX_RESEND = 32, 64
local DEFAULT_PORT = 5555

local p_tripod = Proto("tripod", "Tripod host-DCU protocol")

---------------------------------------------------------------------------------------------------
-- Names
---------------------------------------------------------------------------------------------------

local type_names = {
    [0x01] = "HELLO", [0x02] = "HEARTBEAT", [0x03] = "COMMAND", [0x04] = "KNOTS", [0x05] = "RESEND",
    [0x81] = "WELCOME", [0x82] = "ACK", [0x83] = "TELEMETRY", [0x84] = "KNOTS_ACK", [0x85] = "STATE",
    [0x86] = "GONE", [0x87] = "CHALLENGE",
}

local op_names = {
    [1] = "STATE", [2] = "HOLD", [3] = "RESUME", [4] = "STOP", [5] = "ESTOP", [6] = "CLEAR",
    [7] = "TURNTABLE", [8] = "BEGIN", [9] = "START", [10] = "RELEASE", [11] = "LEASE",
}

local result_names = {
    [0] = "ok", [1] = "state", [2] = "value", [3] = "range", [4] = "fault", [5] = "program",
    [6] = "start", [7] = "gap", [8] = "limits", [9] = "speed", [10] = "full", [11] = "op", [12] = "stale", [13] = "late",
    [14] = "busy",
}

-- a CHALLENGE's reason: why the DCU answered a HELLO with it and not with a WELCOME
local reason_names = {
    [1] = "challenge", -- send HELLO again with this challenge
    [2] = "version",   -- the DCU does not speak the HELLO's major version
    [3] = "hello",     -- a HELLO with a session or a sequence number other than 0
}

-- the status word's bits (section 3), in bit order
local status_bits = {
    { 0, "running", "a program is executing" },
    { 1, "done", "the last move is complete" },
    { 2, "fault", "the safe state is latched" },
    { 3, "sensor", "a reading off its valid band, or a jump" },
    { 4, "stall", "a rod driven but hardly moving, or the clock held too long" },
    { 5, "driver", "an H-bridge's DIAG line" },
    { 6, "watchdog", "no accepted frame for watchdog_ticks" },
    { 7, "estop", "an emergency stop" },
    { 8, "limit", "a soft limit or the speed limit shapes a command" },
    { 9, "contour", "contour control holds the clock back" },
    { 10, "holding", "a hold is in force" },
    { 11, "stopping", "a stop is decelerating" },
    { 12, "starved", "the knots run low" },
    { 13, "session", "a host session is current" },
    { 14, "turntable", "the turntable's controller faulted while commanded" },
    { 15, "turntable_now", "the turntable's controller reports a fault now" },
    { 20, "leased", "the program runs under a lease" },
    { 21, "lapsed", "its lease lapsed: stopped at rest, discarded" },
}
local STATUS_LINKS_MASK = 0x000F0000
local STATUS_RESERVED_MASK = 0xFFC00000

-- the payload's size for each type: a number, or a function of the size that says whether it is right
local function knots_size_ok(n) return n >= 12 + 16 and n <= 12 + 16 * MAX_KNOTS and (n - 12) % 16 == 0 end
local payload_size = {
    [0x01] = 32, [0x02] = 0, [0x03] = 16, [0x04] = knots_size_ok, [0x05] = 8,
    [0x81] = 168, [0x82] = 24, [0x83] = 96, [0x84] = 16, [0x85] = 132, [0x86] = 12, [0x87] = 28,
}
local payload_size_text = {
    [0x01] = "32", [0x02] = "0", [0x03] = "16", [0x04] = "12 + 16 k, 1 <= k <= 32", [0x05] = "8",
    [0x81] = "168", [0x82] = "24", [0x83] = "96", [0x84] = "16", [0x85] = "132", [0x86] = "12", [0x87] = "28",
}

local function name_of(t, v) return t[v] or string.format("unknown(%d)", v) end
local function direction_of(msg_type) return msg_type < 0x80 and "host->DCU" or "DCU->host" end

---------------------------------------------------------------------------------------------------
-- Fields
---------------------------------------------------------------------------------------------------

local F = {}
local fields_list = {}
local function field(key, f) F[key] = f; fields_list[#fields_list + 1] = f; return f end

-- frame
field("version", ProtoField.uint8("tripod.version", "Version (the protocol's major version)", base.DEC))
field("type", ProtoField.uint8("tripod.type", "Type", base.HEX, type_names))
field("direction", ProtoField.string("tripod.direction", "Direction"))
field("length", ProtoField.uint16("tripod.length", "Payload length", base.DEC))
field("session", ProtoField.uint64("tripod.session", "Session", base.HEX))
field("seq", ProtoField.uint32("tripod.seq", "Sequence number", base.DEC))
field("payload", ProtoField.bytes("tripod.payload", "Payload"))
field("tag", ProtoField.bytes("tripod.tag", "Tag"))
field("tag_good", ProtoField.bool("tripod.tag_good", "Tag good"))
field("tag_computed", ProtoField.bytes("tripod.tag.computed", "Computed tag"))
field("crc", ProtoField.uint32("tripod.crc", "CRC-32", base.HEX))
field("crc_computed", ProtoField.uint32("tripod.crc.computed", "Computed CRC-32", base.HEX))
field("crc_good", ProtoField.bool("tripod.crc_good", "CRC good"))

-- the status word's bits, shared by the status words of ACK, TELEMETRY, STATE and WELCOME
local f_status_bit = {}
for _, b in ipairs(status_bits) do
    f_status_bit[#f_status_bit + 1] = field("status." .. b[2],
        ProtoField.bool("tripod.status." .. b[2], b[2], 32, { b[3], "no" }, lshift(1, b[1])))
end
local f_status_links = {}
for i = 1, 4 do
    f_status_links[i] = field("status.link" .. i,
        ProtoField.bool("tripod.status.link" .. i, "link " .. i .. " fault", 32, { "latched", "no" },
            lshift(1, 15 + i)))
end
field("status.links", ProtoField.uint32("tripod.status.links", "links (faults latched)", base.HEX, nil,
    STATUS_LINKS_MASK))
field("status.reserved", ProtoField.uint32("tripod.status.reserved", "reserved bits", base.HEX, nil,
    STATUS_RESERVED_MASK))

-- the payload layouts: { offset, kind, name, label[, extra] }
-- kinds: u8 u16 u32 u64 x64 (u64 shown in hexadecimal) f32 f32x4 bytes string reserved status op result
-- reason flags16
local layouts = {
    [0x01] = { prefix = "hello",
        { 0, "bytes", "nh", "Nh (host nonce)", 16 },
        { 16, "x64", "challenge", "Challenge (the DCU's latest CHALLENGE; 0: none)" },
        { 24, "u8", "major", "Major version" },
        { 25, "u8", "minor", "Minor version" },
        { 26, "reserved", "reserved", "Reserved", 6 },
    },
    [0x02] = { prefix = "heartbeat" },
    [0x03] = { prefix = "command",
        { 0, "u32", "id", "Command id" },
        { 4, "op", "op", "Op" },
        { 5, "reserved", "reserved", "Reserved", 1 },
        { 6, "u16", "knot_ticks", "Knot ticks" },
        { 8, "u32", "program", "Program" },
        { 12, "f32", "value", "Value" },
    },
    [0x04] = { prefix = "knots",
        { 0, "u32", "program", "Program" },
        { 4, "u32", "first", "First knot" },
        { 8, "u16", "count", "Count" },
        { 10, "flags16", "flags", "Flags",
            { { "end_of_move", "end of move", 0x0001, { "the frame's last knot ends a move", "no" } },
              { "splice", "splice", 0x0002, { "replaces the program's knots from first on", "no" } },
              { "epoch", "epoch (bits 8..15: the program's splices when sent)", 0xFF00, { "not 0", "0" } } } },
        -- then the knots, decoded apart
    },
    [0x05] = { prefix = "resend",
        { 0, "u32", "first", "First sample" },
        { 4, "u16", "count", "Count" },
        { 6, "reserved", "reserved", "Reserved", 2 },
    },
    [0x81] = { prefix = "welcome",
        { 0, "bytes", "nh", "Nh (host nonce, echoed)", 16 },
        { 16, "bytes", "nd", "Nd (DCU nonce)", 16 },
        { 32, "u8", "major", "Major version" },
        { 33, "u8", "minor", "Minor version" },
        { 34, "reserved", "reserved", "Reserved", 2 },
        { 36, "string", "firmware", "Firmware", 16 },
        { 52, "bytes", "robot_hash", "Robot hash (SHA-256)", 32 },
        { 84, "u16", "rate_hz", "Rate [Hz] (ticks per second)" },
        { 86, "u16", "telemetry_ticks", "Telemetry ticks" },
        { 88, "u16", "watchdog_ticks", "Watchdog ticks" },
        { 90, "u16", "ring", "Ring (knots held)" },
        { 92, "u16", "history", "History (samples kept)" },
        { 94, "u16", "max_knots", "Max knots per KNOTS frame" },
        { 96, "f32", "speed", "Speed (DCU time per wall-clock time)" },
        { 100, "f32x4", "l_min", "l_min [m]" },
        { 116, "f32x4", "l_max", "l_max [m]" },
        { 132, "f32", "soft_margin", "Soft margin [m]" },
        { 136, "f32", "v_limit", "v_limit [m/s]" },
        { 140, "f32", "v_nominal", "v_nominal [m/s]" },
        { 144, "f32", "start_tolerance", "Start tolerance [m]" },
        { 148, "f32", "turntable_min", "Turntable min [rad]" },
        { 152, "f32", "turntable_max", "Turntable max [rad]" },
        { 156, "status", "status", "Status" },
        { 160, "u16", "knot_ticks_min", "Knot ticks min" },
        { 162, "u16", "knot_ticks_max", "Knot ticks max" },
        { 164, "u32", "telemetry_seq", "Telemetry seq (the latest sample)" },
    },
    [0x82] = { prefix = "ack",
        { 0, "u32", "id", "Command id" },
        { 4, "op", "op", "Op" },
        { 5, "result", "result", "Result" },
        { 6, "reserved", "reserved", "Reserved", 2 },
        { 8, "status", "status", "Status" },
        { 12, "u32", "telemetry_seq", "Telemetry seq (the latest sample when it took effect)" },
        { 16, "u64", "tick", "Tick (when it took effect; START: the move's time 0)" },
    },
    [0x83] = { prefix = "telemetry",
        { 0, "u32", "seq", "Sample seq" },
        { 4, "flags16", "flags", "Flags",
            { { "resent", "resent", 0x0001, { "an answer to RESEND", "no" } } } },
        { 6, "u16", "ring", "Ring (knots held from the clock's knot on)" },
        { 8, "u64", "tick", "Tick" },
        { 16, "status", "status", "Status" },
        { 20, "u32", "program", "Program" },
        { 24, "clock", "clock", "Clock (1/65536 tick)" },
        { 32, "f32", "kappa", "Kappa (clock rate)" },
        { 36, "f32x4", "measured", "Measured [m]" },
        { 52, "f32x4", "reference", "Reference [m]" },
        { 68, "f32x4", "duty", "Duty" },
        { 84, "f32", "turntable", "Turntable [rad]" },
        { 88, "f32", "turntable_target", "Turntable target [rad]" },
        { 92, "u16", "moves", "Moves" },
        { 94, "reserved", "reserved", "Reserved", 2 },
    },
    [0x84] = { prefix = "knots_ack",
        { 0, "u32", "program", "Program" },
        { 4, "u32", "next", "Next knot expected" },
        { 8, "u32", "tail", "Tail (the clock's knot)" },
        { 12, "result", "result", "Result" },
        { 13, "u8", "epoch", "Epoch (the program's splices)" },
        { 14, "u16", "free", "Free (knots)" },
    },
    [0x85] = { prefix = "state",
        { 0, "u32", "id", "Command id" },
        { 4, "status", "status", "Status" },
        { 8, "u64", "tick", "Tick" },
        { 16, "clock", "clock", "Clock (1/65536 tick)" },
        { 24, "u32", "program", "Program" },
        { 28, "u32", "next", "Next knot the DCU will take" },
        { 32, "u32", "tail", "Tail (the clock's knot)" },
        { 36, "u16", "ring", "Ring" },
        { 38, "u16", "moves", "Moves" },
        { 40, "f32x4", "measured", "Measured (latest) [m]" },
        { 56, "f32x4", "measured_mean", "Measured mean (last 50) [m]" },
        { 72, "f32x4", "reference", "Reference [m]" },
        { 88, "f32", "turntable", "Turntable [rad]" },
        { 92, "f32", "turntable_target", "Turntable target [rad]" },
        { 96, "u32", "telemetry_seq", "Telemetry seq (the latest)" },
        { 100, "u32", "accepted", "Frames accepted" },
        { 104, "u32", "refused_crc", "Refused: crc" },
        { 108, "u32", "refused_mac", "Refused: mac" },
        { 112, "u32", "refused_replay", "Refused: replay" },
        { 116, "u32", "refused_malformed", "Refused: malformed" },
        { 120, "u32", "hellos", "HELLOs answered" },
        { 124, "u32", "challenges", "HELLOs answered with a CHALLENGE" },
        { 128, "u32", "busy", "Busy (frames accepted but not taken, their queue full)" },
    },
    [0x86] = { prefix = "gone",
        { 0, "u32", "first", "First sample" },
        { 4, "u32", "count", "Count" },
        { 8, "u32", "oldest", "Oldest sample held" },
    },
    [0x87] = { prefix = "challenge",
        { 0, "bytes", "nh", "Nh (host nonce, echoed)", 16 },
        { 16, "x64", "challenge", "Challenge (for the next HELLO)" },
        { 24, "reason", "reason", "Reason" },
        { 25, "u8", "major", "Major version (the DCU's)" },
        { 26, "u8", "minor", "Minor version (the DCU's)" },
        { 27, "reserved", "reserved", "Reserved", 1 },
    },
}

local kind_size = { u8 = 1, u16 = 2, u32 = 4, u64 = 8, x64 = 8, clock = 8, f32 = 4, f32x4 = 16,
    status = 4, op = 1, result = 1, reason = 1, flags16 = 2 }

-- create the fields of the layouts
for _, layout in pairs(layouts) do
    local pre = "tripod." .. layout.prefix .. "."
    for _, e in ipairs(layout) do
        local off, kind, name, label, extra = e[1], e[2], e[3], e[4], e[5]
        local key = layout.prefix .. "." .. name
        if not F[key] then
            local abbr = pre .. name
            local f
            if kind == "u8" then f = ProtoField.uint8(abbr, label, base.DEC)
            elseif kind == "u16" then f = ProtoField.uint16(abbr, label, base.DEC)
            elseif kind == "u32" then f = ProtoField.uint32(abbr, label, base.DEC)
            elseif kind == "u64" or kind == "clock" then
                f = ProtoField.uint64(abbr, label, base.DEC)
            elseif kind == "x64" then f = ProtoField.uint64(abbr, label, base.HEX)
            elseif kind == "f32" or kind == "f32x4" then f = ProtoField.float(abbr, label)
            elseif kind == "bytes" or kind == "reserved" then f = ProtoField.bytes(abbr, label)
            elseif kind == "string" then f = ProtoField.string(abbr, label)
            elseif kind == "status" then f = ProtoField.uint32(abbr, label, base.HEX)
            elseif kind == "op" then f = ProtoField.uint8(abbr, label, base.DEC, op_names)
            elseif kind == "result" then f = ProtoField.uint8(abbr, label, base.DEC, result_names)
            elseif kind == "reason" then f = ProtoField.uint8(abbr, label, base.DEC, reason_names)
            elseif kind == "flags16" then
                f = ProtoField.uint16(abbr, label, base.HEX)
                for _, b in ipairs(extra) do
                    field(key .. "." .. b[1], ProtoField.bool(abbr .. "." .. b[1], b[2], 16, b[4], b[3]))
                end
            else error("tripod.lua: unknown kind " .. kind) end
            field(key, f)
        end
    end
end
-- the knots of a KNOTS frame
field("knots.knot", ProtoField.uint32("tripod.knots.knot", "Knot number", base.DEC))
for i = 1, 4 do field("knots.l" .. i, ProtoField.float("tripod.knots.l" .. i, "l" .. i .. " [m]")) end
-- derived
field("clock_ticks", ProtoField.double("tripod.clock_ticks", "Clock [ticks]"))
field("welcome.session_good", ProtoField.bool("tripod.welcome.session_good", "Session id good"))
field("welcome.session_computed",
    ProtoField.uint64("tripod.welcome.session_computed", "Computed session id", base.HEX))

p_tripod.fields = fields_list

---------------------------------------------------------------------------------------------------
-- Expert infos
---------------------------------------------------------------------------------------------------

local E = {
    bad_crc = ProtoExpert.new("tripod.bad_crc", "Bad CRC-32", expert.group.CHECKSUM, expert.severity.ERROR),
    bad_size = ProtoExpert.new("tripod.malformed.size", "Malformed frame: wrong size",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_version = ProtoExpert.new("tripod.malformed.version", "Malformed frame: version is not 1",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_type = ProtoExpert.new("tripod.malformed.type", "Malformed frame: unknown message type",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_payload = ProtoExpert.new("tripod.malformed.payload", "Malformed frame: wrong payload size for its type",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_count = ProtoExpert.new("tripod.malformed.count",
        "Malformed frame: a KNOTS count outside 1..32 or not its number of knots, or a RESEND count outside 1..64",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_hello = ProtoExpert.new("tripod.malformed.hello",
        "Bad HELLO: a session or a sequence number other than 0 (answered CHALLENGE reason hello), or a major version other than 1 (answered CHALLENGE reason version)",
        expert.group.MALFORMED, expert.severity.ERROR),
    bad_tag = ProtoExpert.new("tripod.bad_tag", "Tag does not verify under the configured key",
        expert.group.SECURITY, expert.severity.ERROR),
    bad_session = ProtoExpert.new("tripod.bad_session", "WELCOME's session id does not match its nonces",
        expert.group.SECURITY, expert.severity.ERROR),
    bad_key = ProtoExpert.new("tripod.bad_key", "The key preference is not 64 hexadecimal digits",
        expert.group.PROTOCOL, expert.severity.WARN),
    reserved = ProtoExpert.new("tripod.reserved_nonzero", "Reserved field is not zero",
        expert.group.PROTOCOL, expert.severity.WARN),
    session = ProtoExpert.new("tripod.session_unexpected", "Unexpected session id",
        expert.group.SEQUENCE, expert.severity.WARN),
    seq0 = ProtoExpert.new("tripod.seq_zero", "Sequence number 0 outside a HELLO or a CHALLENGE (always refused)",
        expert.group.SEQUENCE, expert.severity.WARN),
    seq_unexpected = ProtoExpert.new("tripod.seq_unexpected", "Unexpected sequence number",
        expert.group.SEQUENCE, expert.severity.WARN),
    value = ProtoExpert.new("tripod.value_unusual", "Value outside its documented range",
        expert.group.PROTOCOL, expert.severity.WARN),
}
p_tripod.experts = { E.bad_crc, E.bad_size, E.bad_version, E.bad_type, E.bad_payload, E.bad_count,
    E.bad_hello, E.bad_tag, E.bad_session, E.bad_key, E.reserved, E.session, E.seq0, E.seq_unexpected, E.value }

---------------------------------------------------------------------------------------------------
-- Preferences
---------------------------------------------------------------------------------------------------

p_tripod.prefs.port = Pref.uint("UDP port", DEFAULT_PORT, "The DCU's UDP port (the heuristic finds other ports too)")
p_tripod.prefs.key = Pref.string("Key (64 hex digits)", "",
    "The 256-bit pre-shared key, as `tripod keygen` writes it; if set, tags and WELCOME session ids are verified")

---------------------------------------------------------------------------------------------------
-- CRC-32 (ISO-HDLC, zlib): reflected 0xEDB88320, init 0xFFFFFFFF, xorout 0xFFFFFFFF
---------------------------------------------------------------------------------------------------

local crc_table = {}
for i = 0, 255 do
    local c = i
    for _ = 1, 8 do
        if band(c, 1) ~= 0 then c = bxor(rshift(c, 1), 0xEDB88320) else c = rshift(c, 1) end
    end
    crc_table[i] = c
end

local function crc32(s)
    local c = 0xFFFFFFFF
    for i = 1, #s do
        c = bxor(crc_table[band(bxor(c, s:byte(i)), 0xFF)], rshift(c, 8))
    end
    return bxor(c, 0xFFFFFFFF)
end
assert(crc32("123456789") == 0xCBF43926, "tripod.lua: CRC-32 self-test failed")

---------------------------------------------------------------------------------------------------
-- SHA-256 and HMAC-SHA-256 (FIPS 180-4, RFC 2104), for the optional key preference
---------------------------------------------------------------------------------------------------

local K256 = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2,
}
local rrotate = bit.rrotate

local function sha256(msg)
    local len = #msg
    -- padding: 0x80, zeros, the length in bits as a big-endian u64
    local bits = len * 8
    local pad = string.char(0x80) .. string.rep("\0", (55 - len) % 64)
    local hi = math.floor(bits / 0x100000000)
    local lo = bits % 0x100000000
    local function be32(v)
        return string.char(band(rshift(v, 24), 0xFF), band(rshift(v, 16), 0xFF), band(rshift(v, 8), 0xFF),
            band(v, 0xFF))
    end
    msg = msg .. pad .. be32(hi) .. be32(lo)
    local h0, h1, h2, h3 = 0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a
    local h4, h5, h6, h7 = 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19
    local w = {}
    for chunk = 1, #msg, 64 do
        for i = 0, 15 do
            local a, b, c, d = msg:byte(chunk + 4 * i, chunk + 4 * i + 3)
            w[i] = bor(lshift(a, 24), lshift(b, 16), lshift(c, 8), d)
        end
        for i = 16, 63 do
            local x, y = w[i - 15], w[i - 2]
            local s0 = bxor(rrotate(x, 7), rrotate(x, 18), rshift(x, 3))
            local s1 = bxor(rrotate(y, 17), rrotate(y, 19), rshift(y, 10))
            w[i] = band(w[i - 16] + s0 + w[i - 7] + s1, 0xFFFFFFFF)
        end
        local a, b, c, d, e, f, g, h = h0, h1, h2, h3, h4, h5, h6, h7
        for i = 0, 63 do
            local S1 = bxor(rrotate(e, 6), rrotate(e, 11), rrotate(e, 25))
            local ch = bxor(band(e, f), band(bnot(e), g))
            local t1 = h + S1 + ch + K256[i + 1] + w[i]
            local S0 = bxor(rrotate(a, 2), rrotate(a, 13), rrotate(a, 22))
            local maj = bxor(band(a, b), band(a, c), band(b, c))
            local t2 = S0 + maj
            h, g, f, e = g, f, e, band(d + t1, 0xFFFFFFFF)
            d, c, b, a = c, b, a, band(t1 + t2, 0xFFFFFFFF)
        end
        h0, h1 = band(h0 + a, 0xFFFFFFFF), band(h1 + b, 0xFFFFFFFF)
        h2, h3 = band(h2 + c, 0xFFFFFFFF), band(h3 + d, 0xFFFFFFFF)
        h4, h5 = band(h4 + e, 0xFFFFFFFF), band(h5 + f, 0xFFFFFFFF)
        h6, h7 = band(h6 + g, 0xFFFFFFFF), band(h7 + h, 0xFFFFFFFF)
    end
    return be32(h0) .. be32(h1) .. be32(h2) .. be32(h3) .. be32(h4) .. be32(h5) .. be32(h6) .. be32(h7)
end

local function xor_pad(key, v)
    local t = {}
    for i = 1, 64 do t[i] = string.char(bxor(key:byte(i) or 0, v)) end
    return table.concat(t)
end

local function hmac_sha256(key, msg)
    if #key > 64 then key = sha256(key) end
    return sha256(xor_pad(key, 0x5c) .. sha256(xor_pad(key, 0x36) .. msg))
end

local function tohex(s)
    return (s:gsub(".", function(c) return string.format("%02x", c:byte()) end))
end

assert(tohex(sha256("abc")) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad",
    "tripod.lua: SHA-256 self-test failed")
assert(tohex(hmac_sha256("Jefe", "what do ya want for nothing?")) ==
    "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843", "tripod.lua: HMAC self-test failed")

-- the key from the preference: nil (none), false (not 64 hex digits) or the 32 bytes
local function configured_key()
    local s = p_tripod.prefs.key
    if s == nil or s == "" then return nil end
    s = s:gsub("%s", "")
    if #s ~= 64 or s:find("[^0-9a-fA-F]") then return false end
    return (s:gsub("..", function(h) return string.char(tonumber(h, 16)) end))
end

---------------------------------------------------------------------------------------------------
-- Dissection
---------------------------------------------------------------------------------------------------

local function status_summary(v)
    local parts = {}
    for _, b in ipairs(status_bits) do
        if band(v, lshift(1, b[1])) ~= 0 then parts[#parts + 1] = b[2] end
    end
    local links = {}
    for i = 1, 4 do
        if band(v, lshift(1, 15 + i)) ~= 0 then links[#links + 1] = tostring(i) end
    end
    if #links > 0 then parts[#parts + 1] = "links=" .. table.concat(links, ",") end
    if band(v, STATUS_RESERVED_MASK) ~= 0 then
        parts[#parts + 1] = string.format("reserved=0x%08x", band(v, STATUS_RESERVED_MASK))
    end
    if #parts == 0 then return "none" end
    return table.concat(parts, "|")
end

local function add_status(tree, key, label, r)
    local v = r:le_uint()
    local st = tree:add_le(F[key], r)
    st:append_text(" (" .. status_summary(v) .. ")")
    for _, f in ipairs(f_status_bit) do st:add_le(f, r) end
    for _, f in ipairs(f_status_links) do st:add_le(f, r) end
    st:add_le(F["status.links"], r)
    if band(v, STATUS_RESERVED_MASK) ~= 0 then
        st:add_le(F["status.reserved"], r)
        st:add_proto_expert_info(E.reserved, "Reserved status bits set")
    end
    return v
end

local function is_zero(r)
    local s = r:raw()
    return not s:find("[^\0]")
end

-- decodes a fixed layout over the payload range pr (length n); returns the values by name
local function decode_layout(layout, pr, n, tree)
    local v = {}
    for _, e in ipairs(layout) do
        local off, kind, name, label, extra = e[1], e[2], e[3], e[4], e[5]
        local size = kind_size[kind] or extra
        if off + size > n then break end
        local key = layout.prefix .. "." .. name
        local r = pr(off, size)
        if kind == "u8" or kind == "u16" or kind == "u32" or kind == "op" or kind == "result" or kind == "reason" then
            v[name] = r:le_uint()
            local it = tree:add_le(F[key], r)
            if kind == "op" and not op_names[v[name]] then
                it:add_proto_expert_info(E.value, "Unknown op " .. v[name])
            elseif kind == "result" and not result_names[v[name]] then
                it:add_proto_expert_info(E.value, "Unknown result " .. v[name])
            elseif kind == "reason" and not reason_names[v[name]] then
                it:add_proto_expert_info(E.value, "Unknown reason " .. v[name])
            end
        elseif kind == "u64" or kind == "x64" then
            v[name] = r:le_uint64()
            tree:add_le(F[key], r)
        elseif kind == "clock" then
            v[name] = r:le_uint64()
            local it = tree:add_le(F[key], r)
            local ticks = v[name]:tonumber() / 65536
            it:append_text(string.format(" (%.5f ticks)", ticks))
            tree:add(F.clock_ticks, r, ticks):set_generated()
        elseif kind == "f32" then
            v[name] = r:le_float()
            tree:add_le(F[key], r)
        elseif kind == "f32x4" then
            local vals = {}
            for i = 0, 3 do vals[i + 1] = pr(off + 4 * i, 4):le_float() end
            v[name] = vals
            local sub = tree:add(r, string.format("%s: %g, %g, %g, %g", label, vals[1], vals[2], vals[3], vals[4]))
            for i = 0, 3 do
                sub:add_le(F[key], pr(off + 4 * i, 4)):append_text(string.format(" (link %d)", i + 1))
            end
        elseif kind == "bytes" then
            v[name] = r:bytes()
            tree:add(F[key], r)
        elseif kind == "string" then
            local s = r:raw()
            s = s:gsub("\0.*$", "")
            v[name] = s
            tree:add(F[key], r, s)
        elseif kind == "reserved" then
            local it = tree:add(F[key], r)
            if not is_zero(r) then it:add_proto_expert_info(E.reserved) end
        elseif kind == "status" then
            v[name] = add_status(tree, key, label, r)
        elseif kind == "flags16" then
            v[name] = r:le_uint()
            local it = tree:add_le(F[key], r)
            local known = 0
            for _, b in ipairs(extra) do
                it:add_le(F[key .. "." .. b[1]], r)
                known = bor(known, b[3])
            end
            if band(v[name], bnot(known)) ~= 0 then
                it:add_proto_expert_info(E.reserved, "Undefined flag bits set")
            end
        end
    end
    return v
end

-- the short summary of a message for the Info column
local function summary(t, v, n)
    local s
    if t == 0x01 then
        if v.minor == nil then return "" end
        s = string.format("challenge=0x%s v%d.%d", v.challenge:tohex(), v.major, v.minor)
    elseif t == 0x02 then
        s = ""
    elseif t == 0x03 then
        if v.op == nil then return "" end
        s = string.format("id=%d op=%s", v.id, name_of(op_names, v.op))
        if v.op == 8 then s = s .. string.format(" program=%d knot_ticks=%d", v.program, v.knot_ticks)
        elseif v.op == 9 then s = s .. string.format(" program=%d", v.program)
        elseif v.op == 7 then s = s .. string.format(" value=%g", v.value) end
    elseif t == 0x04 then
        if v.flags == nil then return "" end
        s = string.format("program=%d first=%d count=%d", v.program, v.first, v.count)
        if band(v.flags, 1) ~= 0 then s = s .. " end-of-move" end
        if band(v.flags, 2) ~= 0 then s = s .. " splice" end
        if band(v.flags, 0xFF00) ~= 0 then s = s .. string.format(" epoch=%d", math.floor(v.flags / 256)) end
    elseif t == 0x05 then
        if v.count == nil then return "" end
        s = string.format("first=%d count=%d", v.first, v.count)
    elseif t == 0x81 then
        if v.telemetry_seq == nil then return "" end
        s = string.format("protocol=%d.%d firmware=\"%s\" rate=%dHz status=%s", v.major, v.minor, v.firmware,
            v.rate_hz, status_summary(v.status))
    elseif t == 0x82 then
        if v.status == nil then return "" end
        if v.tick == nil then return "" end
        s = string.format("id=%d op=%s result=%s status=%s sample=%d tick=%s", v.id, name_of(op_names, v.op),
            name_of(result_names, v.result), status_summary(v.status), v.telemetry_seq, tostring(v.tick))
    elseif t == 0x83 then
        if v.status == nil then return "" end
        if v.moves == nil then return "" end
        s = string.format("sample=%d tick=%s status=%s", v.seq, tostring(v.tick), status_summary(v.status))
        if band(v.flags, 1) ~= 0 then s = s .. " resent" end
    elseif t == 0x84 then
        if v.free == nil then return "" end
        s = string.format("program=%d next=%d tail=%d result=%s free=%d", v.program, v.next, v.tail,
            name_of(result_names, v.result), v.free)
    elseif t == 0x85 then
        if v.status == nil then return "" end
        if v.busy == nil then return "" end
        s = string.format("id=%d status=%s tick=%s program=%d sample=%d", v.id, status_summary(v.status),
            tostring(v.tick), v.program, v.telemetry_seq)
    elseif t == 0x86 then
        if v.oldest == nil then return "" end
        s = string.format("first=%d count=%d oldest=%d", v.first, v.count, v.oldest)
    elseif t == 0x87 then
        if v.minor == nil then return "" end
        s = string.format("reason=%s challenge=0x%s v%d.%d", name_of(reason_names, v.reason), v.challenge:tohex(),
            v.major, v.minor)
    end
    return s or ""
end

local function dissect(tvb, pinfo, tree)
    local size = tvb:len()
    pinfo.cols.protocol:set("TRIPOD")
    local root = tree:add(p_tripod, tvb(), "Tripod host-DCU protocol")
    local bad_crc, malformed = false, false

    if size < HEADER then
        root:add_proto_expert_info(E.bad_size, string.format("Frame of %d bytes, shorter than its 16-byte header", size))
        if size >= 1 then root:add(F.version, tvb(0, 1)) end
        if size >= 2 then root:add(F.type, tvb(1, 1)) end
        pinfo.cols.info:set(string.format("tripod frame of %d bytes [MALFORMED]", size))
        return size
    end

    local version = tvb(0, 1):uint()
    local t = tvb(1, 1):uint()
    local length = tvb(2, 2):le_uint()
    local seq = tvb(12, 4):le_uint()
    local name = type_names[t]
    local dir = direction_of(t)

    root:append_text(string.format(", %s (%s), seq %d", name or string.format("type 0x%02x", t), dir, seq))

    local it = root:add(F.version, tvb(0, 1))
    if version ~= 1 then
        it:add_proto_expert_info(E.bad_version, string.format("Version %d, not 1", version))
        malformed = true
    end
    it = root:add(F.type, tvb(1, 1))
    it:append_text(" (" .. dir .. ")")
    if not name then
        it:add_proto_expert_info(E.bad_type, string.format("Unknown message type 0x%02x", t))
        malformed = true
    end
    root:add(F.direction, tvb(1, 1), dir):set_generated()
    local len_item = root:add_le(F.length, tvb(2, 2))
    local sess_item = root:add_le(F.session, tvb(4, 8))
    local session = tvb(4, 8):le_uint64()
    -- a HELLO and a CHALLENGE are outside any session: session 0, sequence number 0. The DCU answers a
    -- HELLO with another session or sequence number with a CHALLENGE of reason hello (counted malformed);
    -- the host refuses such a CHALLENGE as a replay
    if t == 0x01 and session ~= UInt64(0) then
        sess_item:add_proto_expert_info(E.bad_hello,
            "A HELLO carries session 0 (answered with a CHALLENGE of reason hello)")
        malformed = true
    elseif t == 0x87 and session ~= UInt64(0) then
        sess_item:add_proto_expert_info(E.session, "A CHALLENGE carries session 0 (refused as a replay)")
    elseif t ~= 0x01 and t ~= 0x87 and name and session == UInt64(0) then
        sess_item:add_proto_expert_info(E.session, "Session 0 outside a HELLO or a CHALLENGE (refused as a replay)")
    end
    -- every other frame counts from 1, and a WELCOME is its session's first DCU frame (the host refuses
    -- any other number as a replay)
    local seq_item = root:add_le(F.seq, tvb(12, 4))
    if t == 0x01 then
        if seq ~= 0 then
            seq_item:add_proto_expert_info(E.bad_hello,
                string.format("A HELLO carries sequence number 0, not %d (answered with a CHALLENGE of reason hello)", seq))
            malformed = true
        end
    elseif t == 0x87 then
        if seq ~= 0 then
            seq_item:add_proto_expert_info(E.seq_unexpected,
                string.format("A CHALLENGE carries sequence number 0, not %d (refused as a replay)", seq))
        end
    elseif seq == 0 then
        seq_item:add_proto_expert_info(E.seq0)
    elseif t == 0x81 and seq ~= 1 then
        seq_item:add_proto_expert_info(E.seq_unexpected,
            string.format("A WELCOME carries sequence number 1, not %d (refused as a replay)", seq))
    end

    -- the size: at least 36 and 36 + length, length <= 524 (a frame of at most 560 bytes)
    local n -- the payload's length as the datagram has it
    if size < MIN_FRAME then
        len_item:add_proto_expert_info(E.bad_size,
            string.format("Frame of %d bytes, shorter than 36 (36 + length = %d)", size, MIN_FRAME + length))
        malformed = true
        n = nil
    else
        n = size - MIN_FRAME
        if length > MAX_PAYLOAD then
            len_item:add_proto_expert_info(E.bad_size, string.format("Length %d exceeds %d", length, MAX_PAYLOAD))
            malformed = true
        end
        if size ~= MIN_FRAME + length then
            len_item:add_proto_expert_info(E.bad_size,
                string.format("Frame of %d bytes, but 36 + length = %d", size, MIN_FRAME + length))
            malformed = true
        end
    end

    local v = {}
    if n == nil then
        -- too short for a trailer: show what there is
        if size > HEADER then root:add(F.payload, tvb(HEADER, size - HEADER)) end
    else
        -- the payload
        if n > 0 then
            local pr = tvb(HEADER, n)
            local label = string.format("%s payload (%d bytes)", name or "Unknown", n)
            local ptree = root:add(F.payload, pr)
            ptree:set_text(label)
            local want = payload_size[t]
            local size_ok
            if type(want) == "number" then size_ok = (n == want)
            elseif type(want) == "function" then size_ok = want(n)
            end
            if name and not size_ok then
                ptree:add_proto_expert_info(E.bad_payload,
                    string.format("%s payload of %d bytes; its size is %s", name, n, payload_size_text[t]))
                malformed = true
            end
            if name and layouts[t] then
                v = decode_layout(layouts[t], pr, n, ptree)
            end
            if t == 0x01 and v.major ~= nil and v.major ~= 1 then
                -- the DCU answers a HELLO of another major version with a CHALLENGE of reason version
                ptree:add_proto_expert_info(E.bad_hello,
                    string.format("HELLO of major version %d, not 1 (answered with a CHALLENGE of reason version)",
                        v.major))
                malformed = true
            end
            if t == 0x84 and v.free ~= nil and v.result == 14 and (v.next ~= 0 or v.tail ~= 0 or v.free ~= 0) then
                -- a busy DCU took nothing: its answer says nothing of the ring
                ptree:add_proto_expert_info(E.value, "A KNOTS_ACK of result busy carries next, tail and free 0")
            end
            if t == 0x04 and v.count ~= nil then
                -- the knots present: whole 16-byte knots after the 12-byte head
                local k = math.floor((n - 12) / 16)
                if v.count < 1 or v.count > MAX_KNOTS then
                    ptree:add_proto_expert_info(E.bad_count,
                        string.format("KNOTS count %d outside 1..%d", v.count, MAX_KNOTS))
                    malformed = true
                elseif v.count ~= k or (n - 12) % 16 ~= 0 then
                    ptree:add_proto_expert_info(E.bad_count,
                        string.format("KNOTS count %d, but the payload holds %s knots", v.count,
                            (n - 12) % 16 == 0 and tostring(k) or string.format("%d and a partial", k)))
                    malformed = true
                end
                for i = 0, k - 1 do
                    local kr = pr(12 + 16 * i, 16)
                    local l = {}
                    for j = 1, 4 do l[j] = kr(4 * (j - 1), 4):le_float() end
                    local kt = ptree:add(kr, string.format("Knot %d: l1=%g l2=%g l3=%g l4=%g", v.first + i,
                        l[1], l[2], l[3], l[4]))
                    kt:add(F["knots.knot"], kr, v.first + i):set_generated()
                    for j = 1, 4 do kt:add_le(F["knots.l" .. j], kr(4 * (j - 1), 4)) end
                end
            end
            if t == 0x05 and v.count ~= nil and (v.count < 1 or v.count > MAX_RESEND) then
                ptree:add_proto_expert_info(E.bad_count,
                    string.format("RESEND count %d outside 1..%d", v.count, MAX_RESEND))
                malformed = true
            end
        elseif name and payload_size[t] ~= 0 then
            root:add_proto_expert_info(E.bad_payload,
                string.format("%s without a payload; its size is %s", name, payload_size_text[t]))
            malformed = true
        end

        -- the tag
        local key = configured_key()
        local tr = tvb(HEADER + n, 16)
        local tag_item = root:add(F.tag, tr)
        if key == nil then
            tag_item:set_text("Tag (not verified: the key is not known to Wireshark): " .. tohex(tr:raw()))
        elseif key == false then
            tag_item:append_text(" (not verified: the key preference is not 64 hex digits)")
            tag_item:add_proto_expert_info(E.bad_key)
        else
            local computed = hmac_sha256(key, tvb:raw(0, HEADER + n)):sub(1, 16)
            local good = computed == tr:raw()
            tag_item:append_text(good and " [correct]" or " [incorrect]")
            local sub = tag_item
            sub:add(F.tag_good, tr, good):set_generated()
            if not good then
                sub:add(F.tag_computed, tr, computed):set_generated()
                tag_item:add_proto_expert_info(E.bad_tag)
            end
            v._tag_bad = not good
            -- a WELCOME's session id: the first 8 bytes of HMAC(key, "tripod session" || Nh || Nd)
            if t == 0x81 and n >= 32 then
                local mac = hmac_sha256(key, "tripod session" .. tvb:raw(HEADER, 32))
                local b = { mac:byte(1, 8) }
                local computed_s = UInt64.new(b[1] + 256 * (b[2] + 256 * (b[3] + 256 * b[4])),
                    b[5] + 256 * (b[6] + 256 * (b[7] + 256 * b[8])))
                local sgood = computed_s == session
                sess_item:add(F["welcome.session_good"], tvb(4, 8), sgood):set_generated()
                if not sgood then
                    sess_item:add(F["welcome.session_computed"], tvb(4, 8), computed_s):set_generated()
                    sess_item:add_proto_expert_info(E.bad_session)
                    v._session_bad = true
                end
            end
        end

        -- the CRC over [0, 32 + n)
        local cr = tvb(HEADER + n + 16, 4)
        local crc = cr:le_uint()
        local computed = crc32(tvb:raw(0, HEADER + n + 16))
        local crc_item = root:add_le(F.crc, cr)
        bad_crc = crc ~= computed
        if bad_crc then
            crc_item:append_text(string.format(" [incorrect, should be 0x%08x]", computed))
            crc_item:add(F.crc_computed, cr, computed):set_generated()
            crc_item:add_proto_expert_info(E.bad_crc,
                string.format("Bad CRC-32: 0x%08x, computed 0x%08x", crc, computed))
        else
            crc_item:append_text(" [correct]")
        end
        root:add(F.crc_good, cr, not bad_crc):set_generated()
    end

    -- the Info column: NAME direction seq=N: summary [markers]
    local info = string.format("%s %s seq=%d", name or string.format("UNKNOWN(0x%02x)", t), dir, seq)
    if name and not malformed then
        local s = summary(t, v, n)
        if s ~= "" then info = info .. ": " .. s end
    end
    if v._tag_bad then info = info .. " [BAD TAG]" end
    if v._session_bad then info = info .. " [BAD SESSION]" end
    if bad_crc then info = info .. " [BAD CRC]" end
    if malformed then info = info .. " [MALFORMED]" end
    pinfo.cols.info:set(info)
    return size
end

function p_tripod.dissector(tvb, pinfo, tree)
    return dissect(tvb, pinfo, tree)
end

-- the heuristic: version 1, size = 36 + length, length <= 524 (36 to 560 bytes), a defined type
local function heuristic(tvb, pinfo, tree)
    local size = tvb:len()
    if size < MIN_FRAME or size > MIN_FRAME + MAX_PAYLOAD then return false end
    if tvb(0, 1):uint() ~= 1 then return false end
    if not type_names[tvb(1, 1):uint()] then return false end
    local length = tvb(2, 2):le_uint()
    if length > MAX_PAYLOAD or size ~= MIN_FRAME + length then return false end
    dissect(tvb, pinfo, tree)
    return true
end

local udp_port_table = DissectorTable.get("udp.port")
local registered_port = DEFAULT_PORT
udp_port_table:add(registered_port, p_tripod)
p_tripod:register_heuristic("udp", heuristic)

function p_tripod.prefs_changed()
    if p_tripod.prefs.port ~= registered_port then
        if registered_port ~= 0 then udp_port_table:remove(registered_port, p_tripod) end
        registered_port = p_tripod.prefs.port
        if registered_port ~= 0 then udp_port_table:add(registered_port, p_tripod) end
    end
end
