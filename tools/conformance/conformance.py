#!/usr/bin/env python3
"""A conformance suite for the host <-> DCU protocol 1.2 (docs/protocol.md).

An independent host, written from the specification text alone: it drives a DCU over UDP or a
serial line (a pseudo-terminal) and checks the requirements [R n.m] one row each. It also checks
the test vectors of Appendix A (docs/protocol-vectors.md) without a DCU.

Standard library only. Every timing is derived from the DCU's WELCOME (speed, rate_hz,
watchdog_ticks, telemetry_ticks); every wait is bounded.
"""

import argparse
import hashlib
import hmac
import math
import os
import re
import select
import socket
import stat
import struct
import sys
import time
import zlib

# ---------------------------------------------------------------------------------------------
# Constants of the specification

MAJOR, MINOR = 1, 2           # protocol 1.2 (section 3): minor 1 CONFIG, op 12, status bit 22;
                              # minor 2 HOME (op 13), result unhomed (15), status bits 23..25, and
                              # SEEK (op 14), status bits 26..27
HEADER = struct.Struct('<BBHQI')          # major, type, length, session, seq
HEADER_SIZE = 16
TAG_SIZE = 16
CRC_SIZE = 4
OVERHEAD = HEADER_SIZE + TAG_SIZE + CRC_SIZE   # 36
MAX_PAYLOAD = 524
MAX_FRAME = OVERHEAD + MAX_PAYLOAD             # 560
MAX_COLLECTION = 563

HELLO, HEARTBEAT, COMMAND, KNOTS, RESEND, CONFIG = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
WELCOME, ACK, TELEMETRY, KNOTS_ACK, STATE, GONE, CHALLENGE = 0x81, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87
HOST_TYPES = (HELLO, HEARTBEAT, COMMAND, KNOTS, RESEND, CONFIG)
UNKNOWN_HOST_TYPES = (0x00, 0x07, 0x08, 0x7F)     # no host type of 1.2 (0x06 is CONFIG since 1.1)
DCU_TYPES = (WELCOME, ACK, TELEMETRY, KNOTS_ACK, STATE, GONE, CHALLENGE)
TYPE_NAMES = {HELLO: 'HELLO', HEARTBEAT: 'HEARTBEAT', COMMAND: 'COMMAND', KNOTS: 'KNOTS',
              RESEND: 'RESEND', CONFIG: 'CONFIG', WELCOME: 'WELCOME', ACK: 'ACK', TELEMETRY: 'TELEMETRY',
              KNOTS_ACK: 'KNOTS_ACK', STATE: 'STATE', GONE: 'GONE', CHALLENGE: 'CHALLENGE'}
FIXED_SIZES = {HELLO: 32, HEARTBEAT: 0, COMMAND: 16, RESEND: 8, CONFIG: 292, WELCOME: 168, ACK: 24,
               TELEMETRY: 96, KNOTS_ACK: 16, STATE: 132, GONE: 12, CHALLENGE: 28}

# CHALLENGE reasons
R_CHALLENGE, R_VERSION, R_HELLO = 1, 2, 3

# ops
OP_STATE, OP_HOLD, OP_RESUME, OP_STOP, OP_ESTOP, OP_CLEAR, OP_TURNTABLE, OP_BEGIN, OP_START, \
    OP_RELEASE, OP_LEASE, OP_CONFIGURE, OP_HOME, OP_SEEK = range(1, 15)
OP_NAMES = {1: 'STATE', 2: 'HOLD', 3: 'RESUME', 4: 'STOP', 5: 'ESTOP', 6: 'CLEAR', 7: 'TURNTABLE',
            8: 'BEGIN', 9: 'START', 10: 'RELEASE', 11: 'LEASE', 12: 'CONFIGURE', 13: 'HOME',
            14: 'SEEK'}
# (op 12 is CONFIG's ACK's op only: in a COMMAND it is answered `op`, section 6.2)
UNKNOWN_OPS = (0, 15, 99, 255)     # no op of 1.2 (13 is HOME, 14 SEEK since 1.2)
# HOME (minor 2, section 6.6): knot_ticks the method, program the time-out [ticks], value the angle
HOME_CURRENT, HOME_SWITCH_POSITIVE, HOME_SWITCH_NEGATIVE = 35, 23, 27
HOME_METHODS = (HOME_CURRENT, HOME_SWITCH_POSITIVE, HOME_SWITCH_NEGATIVE)

# results
RESULTS = ['ok', 'state', 'value', 'range', 'fault', 'program', 'start', 'gap', 'limits', 'speed',
           'full', 'op', 'stale', 'late', 'busy', 'unhomed']
(OK, RSTATE, VALUE, RANGE, FAULT, PROGRAM, START_, GAP, LIMITS, SPEED, FULL, OP, STALE, LATE,
 BUSY, UNHOMED) = range(16)


def rname(r):
    return RESULTS[r] if 0 <= r < len(RESULTS) else 'result %d' % r


# status bits
ST_RUNNING, ST_DONE, ST_FAULT, ST_SENSOR, ST_STALL, ST_DRIVER, ST_WATCHDOG, ST_ESTOP, ST_LIMIT, \
    ST_CONTOUR, ST_HOLDING, ST_STOPPING, ST_STARVED, ST_SESSION, ST_TURNTABLE, ST_TURNTABLE_NOW = \
    [1 << i for i in range(16)]
ST_LINKS = 0xF << 16
ST_LEASED, ST_LAPSED = 1 << 20, 1 << 21
ST_UNCONFIGURED = 1 << 22          # minor 1 (section 5.5)
ST_HOMING_SHIFT = 23               # minor 2: bits 23..25, the homing's code (section 5.5)
ST_HOMING = 0x7 << ST_HOMING_SHIFT
ST_SEEK_SHIFT = 26                 # minor 2: bits 26..27, the last end search's code (section 5.5)
ST_SEEK = 0x3 << ST_SEEK_SHIFT
ST_DEFINED = (1 << 28) - 1
STATUS_NAMES = ['running', 'done', 'fault', 'sensor', 'stall', 'driver', 'watchdog', 'estop',
                'limit', 'contour', 'holding', 'stopping', 'starved', 'session', 'turntable',
                'turntable-now', 'link1', 'link2', 'link3', 'link4', 'leased', 'lapsed',
                'unconfigured']
# the homing's codes (section 5.5)
H_NONE, H_NOT_HOMED, H_HOMING, H_HOMED, H_ERROR, H_TIMED_OUT, H_ABORTED = range(7)
HOMING_NAMES = ['none', 'not homed', 'homing', 'homed', 'error', 'timed out', 'aborted']
H_ENDS = (H_HOMED, H_ERROR, H_TIMED_OUT, H_ABORTED)


def homing(s):
    """The homing code of a status word (bits 23..25)."""
    return (s & ST_HOMING) >> ST_HOMING_SHIFT


def hname(code):
    return '%d %s' % (code, HOMING_NAMES[code] if code < len(HOMING_NAMES) else '(undefined)')


def sname(s):
    names = [STATUS_NAMES[i] if i < len(STATUS_NAMES) else 'bit%d' % i
             for i in range(32) if s & (1 << i) and not (ST_HOMING | ST_SEEK) & (1 << i)]
    if s & ST_HOMING:
        names.append('homing=%d' % homing(s))
    if s & ST_SEEK:
        names.append('seek=%d' % ((s & ST_SEEK) >> ST_SEEK_SHIFT))
    return '0x%x(%s)' % (s, ','.join(names) or '-')


FLAG_END, FLAG_SPLICE = 1, 2


# ---------------------------------------------------------------------------------------------
# CRC-32 (ISO-HDLC), written out, and checked against zlib's

def _make_crc_table():
    table = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        table.append(c)
    return table


_CRC_TABLE = _make_crc_table()


def crc32_own(data):
    c = 0xFFFFFFFF
    for b in data:
        c = _CRC_TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def crc32(data):
    return zlib.crc32(data) & 0xFFFFFFFF


def self_check_crc():
    """The check value of section 1, by both implementations; and both agree on other data."""
    if crc32_own(b'123456789') != 0xCBF43926 or crc32(b'123456789') != 0xCBF43926:
        raise SystemExit('internal error: CRC-32 check value')
    probe = bytes(range(256)) * 3
    for n in (0, 1, 35, 100, 560, len(probe)):
        if crc32_own(probe[:n]) != crc32(probe[:n]):
            raise SystemExit('internal error: CRC-32 implementations disagree')


# ---------------------------------------------------------------------------------------------
# Tags, session ids

def mac(key, data):
    return hmac.new(key, data, hashlib.sha256).digest()[:TAG_SIZE]


def session_id(key, nh, nd):
    return struct.unpack('<Q', hmac.new(key, b'tripod session' + nh + nd,
                                        hashlib.sha256).digest()[:8])[0]


# ---------------------------------------------------------------------------------------------
# Frames

def seal(key, typ, session, seq, payload, major=MAJOR, length=None):
    """A frame: header, payload, tag over both, CRC over all before it."""
    if length is None:
        length = len(payload)
    body = HEADER.pack(major, typ, length & 0xFFFF, session, seq) + payload
    body += mac(key, body)
    return body + struct.pack('<I', crc32(body))


def recrc(frame):
    """The frame with its CRC recomputed (after tampering with bytes before it)."""
    return frame[:-4] + struct.pack('<I', crc32(frame[:-4]))


class Frame:
    __slots__ = ('raw', 'major', 'type', 'length', 'session', 'seq', 'payload', 'tag', 'crc',
                 't', 'link', 'msg', 'prev_tick')

    def __repr__(self):
        return '<%s s=%x seq=%d %s>' % (TYPE_NAMES.get(self.type, hex(self.type)), self.session,
                                        self.seq, self.msg)


def check_frame(key, raw, types):
    """Section 2's steps 1-4 and 6 at the host; returns (Frame, None) or (None, reason)."""
    if len(raw) < OVERHEAD:
        return None, 'malformed: %d bytes' % len(raw)
    major, typ, length, session, seq = HEADER.unpack_from(raw)
    if length > MAX_PAYLOAD or len(raw) != OVERHEAD + length:
        return None, 'malformed: %d bytes, length %d' % (len(raw), length)
    crc = struct.unpack_from('<I', raw, len(raw) - 4)[0]
    if crc32(raw[:-4]) != crc:
        return None, 'crc'
    tag = raw[HEADER_SIZE + length:HEADER_SIZE + length + TAG_SIZE]
    if not hmac.compare_digest(mac(key, raw[:HEADER_SIZE + length]), tag):
        return None, 'mac'
    if typ not in types or (major != MAJOR and typ not in (HELLO, CHALLENGE)):   # R 2.2
        return None, 'malformed: major %d type 0x%02x' % (major, typ)
    payload = raw[HEADER_SIZE:HEADER_SIZE + length]
    if typ in FIXED_SIZES:
        if length != FIXED_SIZES[typ]:
            return None, 'malformed: %s of %d bytes' % (TYPE_NAMES[typ], length)
    elif typ == KNOTS:
        if length < 12:
            return None, 'malformed: KNOTS of %d bytes' % length
        count = struct.unpack_from('<H', payload, 8)[0]
        if not 1 <= count <= 32 or length != 12 + 16 * count:
            return None, 'malformed: KNOTS count %d in %d bytes' % (count, length)
    f = Frame()
    f.raw, f.major, f.type, f.length, f.session, f.seq = raw, major, typ, length, session, seq
    f.payload, f.tag, f.crc, f.t, f.link, f.msg = payload, tag, crc, time.monotonic(), None, None
    f.prev_tick = None
    return f, None


# ---------------------------------------------------------------------------------------------
# COBS (section 1.1)

def cobs_encode(data):
    out = bytearray()
    run = bytearray()
    for b in data:
        if b == 0:
            out.append(len(run) + 1)
            out += run
            run = bytearray()
        else:
            run.append(b)
            if len(run) == 254:
                out.append(0xFF)
                out += run
                run = bytearray()
    out.append(len(run) + 1)          # the closing code byte: 0x01 after a zero or a 254-run
    out += run
    return bytes(out)


def cobs_decode(enc):
    """Returns the frame, or None when the collection does not decode."""
    if not enc:
        return None
    out = bytearray()
    i, n = 0, len(enc)
    while i < n:
        code = enc[i]
        if code == 0:
            return None
        i += 1
        if i + code - 1 > n:
            return None
        out += enc[i:i + code - 1]
        i += code - 1
        if i < n and code != 0xFF:
            out.append(0)
    return bytes(out)


# ---------------------------------------------------------------------------------------------
# Messages

S_HELLO = struct.Struct('<16sQBB6s')
S_COMMAND = struct.Struct('<IBBHIf')
S_KNOTS = struct.Struct('<IIHH')
S_RESEND = struct.Struct('<IHH')
S_WELCOME = struct.Struct('<16s16sBBH16s32sHHHHHHf4f4fffffffIHHI')
S_ACK = struct.Struct('<IBBHIIQ')
S_TELEMETRY = struct.Struct('<IHHQIIQf4f4f4fffHH')
S_KNOTS_ACK = struct.Struct('<IIIBBH')
S_STATE = struct.Struct('<IIQQIIIHH4f4f4fffI8I')
S_GONE = struct.Struct('<III')
S_CHALLENGE = struct.Struct('<16sQBBBB')
assert S_WELCOME.size == 168 and S_TELEMETRY.size == 96 and S_STATE.size == 132
assert S_ACK.size == 24 and S_CHALLENGE.size == 28 and S_KNOTS_ACK.size == 16


class Msg(dict):
    __getattr__ = dict.__getitem__

    def __repr__(self):
        return '{%s}' % ', '.join('%s=%r' % kv for kv in self.items() if kv[0] != 'raw')


def hello_payload(nh, challenge, major=MAJOR, minor=MINOR, reserved=b'\0' * 6):
    return S_HELLO.pack(nh, challenge, major, minor, reserved)


def command_payload(cid, op, knot_ticks=0, program=0, value=0.0, reserved=0):
    return S_COMMAND.pack(cid & 0xFFFFFFFF, op & 0xFF, reserved, knot_ticks & 0xFFFF,
                          program & 0xFFFFFFFF, value)


def knots_payload(program, first, knots, flags=0, count=None):
    body = b''.join(struct.pack('<4f', *k) for k in knots)
    return S_KNOTS.pack(program, first, len(knots) if count is None else count, flags) + body


def resend_payload(first, count, reserved=0):
    return S_RESEND.pack(first & 0xFFFFFFFF, count, reserved)


def decode_msg(typ, p):
    if typ == WELCOME:
        v = S_WELCOME.unpack(p)
        return Msg(nh=v[0], nd=v[1], major=v[2], minor=v[3], reserved=v[4],
                   firmware=v[5], robot_hash=v[6], rate_hz=v[7], telemetry_ticks=v[8],
                   watchdog_ticks=v[9], ring=v[10], history=v[11], max_knots=v[12], speed=v[13],
                   l_min=v[14:18], l_max=v[18:22], soft_margin=v[22], v_limit=v[23],
                   v_nominal=v[24], start_tolerance=v[25], turntable_min=v[26],
                   turntable_max=v[27], status=v[28], knot_ticks_min=v[29], knot_ticks_max=v[30],
                   telemetry_seq=v[31])
    if typ == ACK:
        v = S_ACK.unpack(p)
        return Msg(id=v[0], op=v[1], result=v[2], reserved=v[3], status=v[4],
                   telemetry_seq=v[5], tick=v[6])
    if typ == TELEMETRY:
        v = S_TELEMETRY.unpack(p)
        return Msg(seq=v[0], flags=v[1], ring=v[2], tick=v[3], status=v[4], program=v[5],
                   clock=v[6], kappa=v[7], measured=v[8:12], reference=v[12:16],
                   duty=v[16:20], turntable=v[20], turntable_target=v[21], moves=v[22],
                   reserved=v[23])
    if typ == KNOTS_ACK:
        v = S_KNOTS_ACK.unpack(p)
        return Msg(program=v[0], next=v[1], tail=v[2], result=v[3], epoch=v[4], free=v[5])
    if typ == STATE:
        v = S_STATE.unpack(p)
        return Msg(id=v[0], status=v[1], tick=v[2], clock=v[3], program=v[4], next=v[5],
                   tail=v[6], ring=v[7], moves=v[8], measured=v[9:13], measured_mean=v[13:17],
                   reference=v[17:21], turntable=v[21], turntable_target=v[22],
                   telemetry_seq=v[23], accepted=v[24], refused_crc=v[25], refused_mac=v[26],
                   refused_replay=v[27], refused_malformed=v[28], hellos=v[29],
                   challenges=v[30], busy=v[31])
    if typ == GONE:
        v = S_GONE.unpack(p)
        return Msg(first=v[0], count=v[1], oldest=v[2])
    if typ == CHALLENGE:
        v = S_CHALLENGE.unpack(p)
        return Msg(nh=v[0], challenge=v[1], reason=v[2], major=v[3], minor=v[4], reserved=v[5])
    if typ == HELLO:
        v = S_HELLO.unpack(p)
        return Msg(nh=v[0], challenge=v[1], major=v[2], minor=v[3], reserved=v[4])
    if typ == COMMAND:
        v = S_COMMAND.unpack(p)
        return Msg(id=v[0], op=v[1], reserved=v[2], knot_ticks=v[3], program=v[4], value=v[5])
    if typ == KNOTS:
        program, first, count, flags = S_KNOTS.unpack_from(p)
        knots = [struct.unpack_from('<4f', p, 12 + 16 * i) for i in range(count)]
        return Msg(program=program, first=first, count=count, flags=flags, knots=knots)
    if typ == RESEND:
        v = S_RESEND.unpack(p)
        return Msg(first=v[0], count=v[1], reserved=v[2])
    if typ == CONFIG:
        cid, reserved = struct.unpack_from('<II', p)
        if len(p) != 8 + RECORD_SIZE:
            raise struct.error('CONFIG of %d bytes' % len(p))
        return Msg(id=cid, reserved=reserved, record=bytes(p[8:]))
    return Msg()


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


# ---------------------------------------------------------------------------------------------
# The configuration's record (section 5.6, minor 1; its version 2, minor 2)

RECORD_SIZE = 284
RECORD_MAGIC = b'TRIPODC1'
# (offset, name, struct format) of each field, as section 5.6's table gives them
RECORD_LAYOUT = [
    (0, 'magic', '8s'), (8, 'version', 'H'), (10, 'size', 'H'), (12, 'robot_hash', '32s'),
    (44, 'rate_hz', 'f'), (48, 'l_min', '4f'), (64, 'l_max', '4f'), (80, 'soft_margin', 'f'),
    (84, 'v_nominal', 'f'), (88, 'v_loaded', 'f'), (92, 'v_limit', 'f'), (96, 'kp', 'f'),
    (100, 'contour_e0', 'f'), (104, 'contour_e1', 'f'), (108, 'done_tolerance', 'f'),
    (112, 'start_tolerance', 'f'), (116, 'ramp_time', 'f'), (120, 'starve_time', 'f'),
    (124, 'knot_ticks_min', 'H'), (126, 'knot_ticks_max', 'H'), (128, 'telemetry_ticks', 'H'),
    (130, 'adc_valid_min', 'H'), (132, 'adc_valid_max', 'H'), (134, 'lease_ticks_max', 'H'),
    (136, 'adc_l0', '4f'), (152, 'adc_scale', '4f'), (168, 'jump_max', 'f'),
    (172, 'stall_duty', 'f'), (176, 'stall_fraction', 'f'), (180, 'stall_time', 'f'),
    (184, 'hold_time', 'f'), (188, 'settle_time', 'f'), (192, 'watchdog_steps', 'I'),
    (196, 'lease_ramp_time', 'f'), (200, 'turntable_min', 'f'), (204, 'turntable_max', 'f'),
    (208, 'turntable_velocity', 'f'), (212, 'turntable_acceleration', 'f'),
    (216, 'counts_per_rad', 'f'), (220, 'velocity_rpm_per_rad_s', 'f'),
    (224, 'accel_rpm_s_per_rad_s2', 'f'), (228, 'epos_timeout_ticks', 'I'),
    (232, 'epos_poll_ticks', 'I'), (236, 'flags', 'I'), (240, 'speed_window', 'H'),
    (242, 'slope_window', 'H'), (244, 'home_switch_speed', 'f'), (248, 'home_zero_speed', 'f'),
    (252, 'hash', '32s')]
RECORD_FIELDS = {name: (off, fmt) for off, name, fmt in RECORD_LAYOUT}
RECORD_VERSION = 2                 # protocol 1.2; a DCU of minor 2 also takes version 1
# flags: bit 0 contour control, bit 1 the turntable's controller, bit 2 (version 2) the turntable
# must be homed before it takes a target (only with bit 1)
FLAG_CONTOUR, FLAG_CONTROLLER, FLAG_HOMING_REQUIRED = 1, 2, 4
RECORD_FLAGS = 0x7
RECORD_FLAGS_V1 = 0x3
HOME_SPEEDS = ('home_switch_speed', 'home_zero_speed')     # version 2's bytes 244..251


def _check_layout():
    off = 0
    for o, _, fmt in RECORD_LAYOUT:
        assert o == off, 'record layout: offset %d, expected %d' % (o, off)
        off += struct.calcsize('<' + fmt)
    assert off == RECORD_SIZE


_check_layout()

# The good record: Appendix A's A.4.21 (protocol 1.2: version 2), the record of config/paper.yaml
# (the robot every DCU under test runs), taken byte for byte (the CONFIG's payload without its id and
# reserved u32). The vectors mode checks that this copy is the appendix's; the DCU mode checks that
# the DCU's WELCOME gives this record's robot hash, ranges and limits before it sends any CONFIG.
GOOD_RECORD = bytes.fromhex(
    '545249504f44433102001c01bd006eb9c375a08c97ad76b7d4cb304f6cc06720b310070e3fcd4211b5ffb47b'
    '00007a44e17a943f85eb913f85eb913fd9ce573f5c8fe23f0000e03f0000e03f6666a63f6f12033bb81e853d'
    'ec51383db81e853d000000416f12833aa69bc43b6f12833aa69b443b0000803ecdcccc3d0100e8030a002800'
    'd70fe803b680933f5af1903f5af1903f0158563fa41b2039a41b2039a41b203945e6ef386f12833b9a99993e'
    '0000003fcdcc4c3d0000003f0000803f64000000cdcc4c3d666646c0666646400000003f0000803fdda5fe46'
    '80bb6e4480bb6e44320000000a0000000300000032002000cdcccc3d0ad7a33cfdba96271ba04bc20796c4fd'
    '914e225d7a0200cb287fc13c90b49ade4e6b686e')
assert len(GOOD_RECORD) == RECORD_SIZE


def record_fields(rec):
    """The record's fields by name (arrays as tuples); None when it is not 284 bytes."""
    if len(rec) != RECORD_SIZE:
        return None
    m = Msg()
    for off, name, fmt in RECORD_LAYOUT:
        v = struct.unpack_from('<' + fmt, rec, off)
        m[name] = v if len(v) > 1 else v[0]
    return m


def record_hash(rec):
    return hashlib.sha256(bytes(rec[:252])).digest()


def rehash(rec):
    """The record with its hash (bytes 252..284) made good again."""
    return bytes(rec[:252]) + record_hash(rec)


def encode_record(fields, keep_hash=False):
    """The suite's own record encoder: the 284 bytes of section 5.6 from its fields by name (as
    record_fields gives them; a field missing is 0), the hash over bytes 0..251 computed unless
    keep_hash (then the fields' own `hash`). A version 1 record (protocol 1.1) is made from the
    same fields: its bytes 244..251 are then whatever home_switch_speed and home_zero_speed hold
    (0 for a good one, section 5.6)."""
    b = bytearray(RECORD_SIZE)
    for off, name, fmt in RECORD_LAYOUT:
        if name == 'hash':
            continue
        v = fields.get(name)
        if v is None:
            continue
        struct.pack_into('<' + fmt, b, off, *(v if isinstance(v, (tuple, list)) else (v,)))
    if keep_hash:
        struct.pack_into('<32s', b, RECORD_FIELDS['hash'][0], fields.get('hash', bytes(32)))
        return bytes(b)
    return rehash(b)


def record_with(rec, name=None, value=None, index=None, keep_hash=False, **more):
    """The record with one field (or one element of an array field) set, and any more given by
    name (more=value), through the suite's own encoder; the hash recomputed unless keep_hash."""
    f = record_fields(rec)
    changes = dict(more)
    if name is not None:
        if index is not None:
            arr = list(f[name])
            arr[index] = value
            value = tuple(arr)
        changes[name] = value
    for k, v in changes.items():
        if k not in RECORD_FIELDS:
            raise KeyError('no record field %r' % k)
        f[k] = v
    out = encode_record(f, keep_hash=True)
    return out if keep_hash else rehash(out)


def record_v1(rec, **more):
    """A version 1 record (protocol 1.1) of the same values: version 1, bytes 244..251 0, flag
    bit 2 clear; then `more` set (which may make it a bad one); the hash recomputed."""
    f = record_fields(rec)
    ch = {'version': 1, 'flags': f.flags & ~FLAG_HOMING_REQUIRED, 'home_switch_speed': 0.0,
          'home_zero_speed': 0.0}
    ch.update(more)
    return record_with(rec, **ch)


def record_problems(rec, rate_hz=None):
    """What section 5.6 and R 5.11 let a host see wrong with a record: magic, version, size, hash,
    then the values (finite, the ranges 5.6 itself states, reserved bytes and flags 0) and rate_hz
    (when the DCU's is known). An empty list: nothing this suite can tell wrong (the ranges that
    5.6 sends to docs/drives.md and docs/model.md, but for watchdog's 1 to 60 000 ticks, are not
    given field by field, and are not checked here: SPEC_QUESTIONS.md 28)."""
    if len(rec) != RECORD_SIZE:
        return ['%d bytes, not %d' % (len(rec), RECORD_SIZE)]
    f = record_fields(rec)
    out = []
    if f.magic != RECORD_MAGIC:
        out.append('magic %r' % f.magic)
    if f.version not in (1, 2):
        out.append('version %d' % f.version)
    if f.size != RECORD_SIZE:
        out.append('size %d' % f.size)
    if record_hash(rec) != f.hash:
        out.append('its hash is not the SHA-256 of bytes 0..251')
    for _, name, fmt in RECORD_LAYOUT:
        if fmt.endswith('f'):
            vals = f[name] if isinstance(f[name], tuple) else (f[name],)
            if not all(math.isfinite(x) for x in vals):
                out.append('%s not finite' % name)
    if f.version == 1:
        if rec[244:252] != bytes(8):
            out.append('version 1: bytes 244..251 %s, not 0' % bytes(rec[244:252]).hex())
        if f.flags & ~RECORD_FLAGS_V1:
            out.append('version 1: flags 0x%x (bit 2 or undefined bits)' % f.flags)
    else:
        if f.flags & ~RECORD_FLAGS:
            out.append('flags 0x%x: undefined bits' % f.flags)
        if f.flags & FLAG_HOMING_REQUIRED and not f.flags & FLAG_CONTROLLER:
            out.append('flags 0x%x: bit 2 without bit 1' % f.flags)
        for k in HOME_SPEEDS:
            x, vmax = f[k], f.turntable_velocity
            if math.isfinite(x) and math.isfinite(vmax) and not 0 <= x <= vmax:
                out.append('%s %r outside [0, turntable_velocity %r]' % (k, x, vmax))
    if math.isfinite(f.v_limit) and math.isfinite(f.v_nominal) and f.v_limit > f.v_nominal:
        out.append('v_limit %r above v_nominal %r' % (f.v_limit, f.v_nominal))
    if not 1 <= f.watchdog_steps <= 60000:
        out.append('watchdog_steps %d outside 1 ... 60 000' % f.watchdog_steps)
    if rate_hz is not None and f.rate_hz != rate_hz:
        out.append('rate_hz %r, not the DCU\'s %r' % (f.rate_hz, rate_hz))
    return out


def config_payload(cid, rec, reserved=0):
    return struct.pack('<II', cid & 0xFFFFFFFF, reserved & 0xFFFFFFFF) + bytes(rec)


COUNTERS = ('accepted', 'refused_crc', 'refused_mac', 'refused_replay', 'refused_malformed',
            'hellos', 'challenges', 'busy')


# ---------------------------------------------------------------------------------------------
# Transports

class Fail(Exception):
    """A check that cannot go on (no answer, a wrong answer where the group needs a right one)."""


class UsageError(Exception):
    pass


class UdpLink:
    """One UDP socket on 127.0.0.1: one host address (R 4.13 tells hosts apart by address)."""
    kind = 'udp'

    def __init__(self, addr):
        self.addr = addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        except OSError:
            pass
        self.sock.bind(('127.0.0.1', 0))
        self.sock.connect(addr)
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.refused = 0          # ICMP port unreachable: nothing listens there
        self.violations = []

    def fileno(self):
        return self.sock.fileno()

    def send_frame(self, frame):
        self.send_raw(frame)

    def send_raw(self, data):
        try:
            self.sock.send(data)
        except ConnectionRefusedError:
            self.refused += 1
        except BlockingIOError:
            r = select.select([], [self.sock], [], 1.0)
            if r[1]:
                self.sock.send(data)

    def read(self):
        out = []
        while len(out) < 256:           # bounded: a flood must not hold the loop
            try:
                out.append(self.sock.recv(65536))
            except (BlockingIOError, InterruptedError):
                return out
            except ConnectionRefusedError:
                self.refused += 1
                return out
        return out

    def close(self):
        self.sock.close()


class SerialLink:
    """A byte stream (a pseudo-terminal or a serial line): frames COBS-encoded between zeros."""
    kind = 'serial'

    def __init__(self, path, baud=921600):
        import termios
        import tty
        self.path = path
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            speed = getattr(termios, 'B%d' % baud, None)
            if speed is not None:
                attrs[4] = attrs[5] = speed
            attrs[2] |= termios.CLOCAL | termios.CREAD
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error:
            pass
        try:
            termios.tcflush(self.fd, termios.TCIOFLUSH)   # what piled up before we listened
        except termios.error:
            pass
        self.buf = bytearray()
        self.zeros = 0              # zero bytes since the last collection ended
        self.zeros_before = 0       # zero bytes before the collection being read
        self.collections = 0
        self.violations = []        # (requirement, text): the DCU's side of section 1.1
        self.refused = 0
        self.port = None
        self.canonical_checked = 0

    def fileno(self):
        return self.fd

    def send_frame(self, frame):
        self.send_raw(b'\0' + cobs_encode(frame) + b'\0')

    def send_raw(self, data):
        data = memoryview(bytes(data))
        deadline = time.monotonic() + 2.0
        while data:
            try:
                n = os.write(self.fd, data)
                data = data[n:]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise Fail('the serial line does not take bytes (2 s)')
                select.select([], [self.fd], [], 0.05)
            except OSError as e:
                raise Fail('the serial line: %s (closed at the other end?)' % e.strerror)

    def read(self):
        out = []
        for _ in range(16):             # bounded: a flood must not hold the loop
            try:
                data = os.read(self.fd, 65536)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError as e:        # EIO: the other end closed
                self.refused += 1
                if not out:
                    raise Fail('the serial line: %s (closed at the other end?)' % e.strerror)
                return out
            if not data:
                return out
            self._feed(data, out)
        return out

    def _feed(self, data, out):
        i = 0
        n = len(data)
        while i < n:
            j = data.find(0, i)
            end = n if j < 0 else j
            if end > i:
                if not self.buf:
                    self.zeros_before = self.zeros
                self.buf += data[i:end]
            if j < 0:
                return
            if self.buf:
                self._collection(bytes(self.buf), out)
                self.buf = bytearray()
                self.zeros = 1
            else:
                self.zeros += 1
            i = j + 1

    def _collection(self, coll, out):
        self.collections += 1
        if self.collections == 1:
            return          # we may have come in in the middle of a frame: its tail
        if self.zeros_before < 2:
            self.violations.append(('R 1.6', 'a frame from the DCU preceded by %d zero byte(s) '
                                    'after the previous one' % self.zeros_before))
        if len(coll) > MAX_COLLECTION:
            self.violations.append(('R 1.7', 'a collection of %d bytes from the DCU' % len(coll)))
            return
        frame = cobs_decode(coll)
        if frame is None:
            self.violations.append(('1.1', 'a collection from the DCU that does not decode'))
            return
        self.canonical_checked += 1
        if cobs_encode(frame) != coll:
            self.violations.append(('1.1', 'a non-canonical COBS encoding from the DCU: %s'
                                    % coll[-8:].hex()))
        out.append(frame)

    def close(self):
        try:
            os.close(self.fd)
        except OSError:
            pass


# ---------------------------------------------------------------------------------------------
# The host side: a pump (one select loop for every host, with their heartbeats) and hosts

class Pump:
    def __init__(self, ctx):
        self.ctx = ctx
        self.links = []
        self.hosts = []
        self.nh_owner = {}
        self.session_owner = {}
        self.bad = []            # DCU frames refused at the host: (reason, hex)
        self.stray = []          # DCU frames no host of ours can claim
        self.hb = 0.01           # heartbeat period [wall s], set from the WELCOME
        self.answer_tick = 0     # the latest tick of an ACK or STATE received (any session)

    def add_link(self, link):
        if link not in self.links:
            self.links.append(link)

    def remove_link(self, link):
        if link is self.ctx.serial:
            return                  # the one line every host shares
        if link in self.links and not any(h.link is link for h in self.hosts):
            self.links.remove(link)
            link.close()

    def poll(self, timeout):
        self.service()
        nxt = self.next_heartbeat()
        if nxt is not None:
            timeout = min(timeout, max(0.0, nxt - time.monotonic()))
        try:
            r, _, _ = select.select(self.links, [], [], max(0.0, timeout))
        except InterruptedError:
            r = []
        for link in r:
            for raw in link.read():
                self.dispatch(raw, link)
        self.service()

    def drain(self, seconds):
        """Let time pass, receiving and heartbeating, for `seconds` of wall time."""
        deadline = time.monotonic() + seconds
        while True:
            rem = deadline - time.monotonic()
            if rem <= 0:
                return
            self.poll(rem)

    def next_heartbeat(self):
        t = None
        for h in self.hosts:
            if h.keepalive and h.current and h.session:
                due = max(h.last_tx + self.hb, h.quiet_until)
                t = due if t is None else min(t, due)
        return t

    def service(self):
        now = time.monotonic()
        for h in self.hosts:
            if h.keepalive and h.current and h.session and now >= h.last_tx + self.hb \
                    and now >= h.quiet_until:
                h.send(HEARTBEAT, b'')

    def dispatch(self, raw, link):
        f, why = check_frame(self.ctx.key, raw, DCU_TYPES)
        if f is None:
            self.bad.append((why, raw[:48].hex()))
            return
        f.link = link
        try:
            f.msg = decode_msg(f.type, f.payload)
        except struct.error as e:
            self.bad.append(('undecodable %s: %s' % (TYPE_NAMES[f.type], e), raw[:48].hex()))
            return
        if f.type in (ACK, STATE):
            f.prev_tick = self.answer_tick      # the DCU's time can only have advanced since
            self.answer_tick = max(self.answer_tick, f.msg.tick)
        owner = None
        if f.type in (CHALLENGE, WELCOME):
            owner = self.nh_owner.get(f.msg.nh)
            if f.type == CHALLENGE and (f.session != 0 or f.seq != 0):
                self.bad.append(('CHALLENGE in session %x seq %d' % (f.session, f.seq),
                                 raw[:48].hex()))
        elif f.session == 0:
            self.bad.append(('%s in session 0' % TYPE_NAMES[f.type], raw[:48].hex()))
            return
        else:
            owner = self.session_owner.get(f.session)
        if owner is None:
            self.stray.append(f)
            return
        owner.receive(f)


class Host:
    def __init__(self, ctx, name, link):
        self.ctx = ctx
        self.name = name
        self.link = link
        self.session = 0
        self.sessions = []
        self.next_seq = 1
        self.next_id = 1
        self._alive_from = 0.0
        self.quiet_until = 0.0
        self.keepalive = True
        self.current = False
        self.inbox = []
        self.telemetry = []
        self.last_tx = 0.0
        self.dcu_seq = {}            # session -> the highest sequence number from the DCU
        self.seq_violations = []
        self.welcome = None
        self.welcome_frame = None
        self.nh = None

    @property
    def keepalive(self):
        return self._keepalive

    @keepalive.setter
    def keepalive(self, on):
        if on:
            self._alive_from = time.monotonic()
        self._keepalive = on

    # -- sending
    def send(self, typ, payload, seq=None, session=None, major=MAJOR, length=None,
             counted=True):
        if seq is None:
            seq = self.next_seq
            self.next_seq += 1
        else:
            self.next_seq = max(self.next_seq, seq + 1)
        frame = seal(self.ctx.key, typ, self.session if session is None else session, seq,
                     payload, major=major, length=length)
        self.link.send_frame(frame)
        now = time.monotonic()
        if self.current and self.keepalive and self.last_tx:
            self.ctx.max_gap = max(self.ctx.max_gap, now - max(self.last_tx, self._alive_from))
        self.last_tx = now
        if counted:
            self.ctx.n_accepted += 1
        if typ != COMMAND or payload[4] != OP_STATE:
            self.current = True
        return frame

    def send_frame(self, frame, counted=False):
        """A frame made by the caller (usually one the DCU must refuse)."""
        self.link.send_frame(frame)
        if counted:
            self.ctx.n_accepted += 1

    def hello(self, challenge, nh=None, major=MAJOR, minor=MINOR, session=0, seq=0,
              frame_major=MAJOR, reserved=b'\0' * 6, payload=None, corrupt=None):
        nh = nh or os.urandom(16)
        self.ctx.pump.nh_owner[nh] = self
        self.nh = nh
        p = hello_payload(nh, challenge, major, minor, reserved) if payload is None else payload
        frame = seal(self.ctx.key, HELLO, session, seq, p, major=frame_major)
        if corrupt:
            frame = corrupt(frame)
        self.link.send_frame(frame)
        return nh

    def hello_answer(self, nh, timeout=None):
        return self.expect(lambda f: f.type in (CHALLENGE, WELCOME) and f.msg.nh == nh,
                           self.ctx.t_hello if timeout is None else timeout)

    def adopt(self, f):
        """Take a WELCOME (checked by the caller) as this host's session."""
        self.session = session_id(self.ctx.key, self.nh, f.msg.nd)
        self.sessions.append(self.session)
        self.ctx.pump.session_owner[self.session] = self
        self.next_seq = 1
        self.next_id = 1
        self.current = False
        self.welcome = f.msg
        self.welcome_frame = f
        self.dcu_seq[self.session] = f.seq
        self.ctx.n_accepted += 1

    def connect(self):
        """HELLO, CHALLENGE, HELLO, WELCOME; returns the WELCOME (pending session)."""
        c = self.first_hello()
        if c.type != CHALLENGE or c.msg.reason != R_CHALLENGE:
            raise Fail('HELLO with challenge 0 answered %s' % ans(c))
        for _ in range(3):
            nh = self.hello(c.msg.challenge)
            w = self.hello_answer(nh)
            if w is None:
                raise Fail('no answer to HELLO with the challenge')
            if w.type == WELCOME:
                break
            if w.type == CHALLENGE and w.msg.reason == R_CHALLENGE:
                c = w
                continue
            raise Fail('HELLO with the challenge answered %s' % ans(w))
        else:
            raise Fail('HELLO with the challenge never welcomed')
        if w.msg.major != MAJOR:
            raise Fail('WELCOME of major %d' % w.msg.major)
        if w.session != session_id(self.ctx.key, nh, w.msg.nd) or w.seq != 1:
            raise Fail('WELCOME with session %x seq %d, not S from Nh and Nd, seq 1'
                       % (w.session, w.seq))
        self.adopt(w)
        return w.msg

    def first_hello(self):
        """HELLO with challenge 0 until a CHALLENGE echoes the latest Nh (R 4.1, R 4.10): again
        with a new Nh after the retry time (0.2 s, longer once an older HELLO's answer shows the
        DCU slower than that), giving up after the connect timeout."""
        retry = 0.2 if self.ctx.W is None else max(0.2, self.ctx.t_hello / 4)
        deadline = time.monotonic() + (3.0 if self.ctx.W is None else 2 * self.ctx.t_hello)
        sent = []
        while time.monotonic() < deadline:
            nh = self.hello(0)
            sent.append(nh)
            until = min(deadline, time.monotonic() + retry)
            while time.monotonic() < until:
                f = self.expect(lambda f: f.type in (CHALLENGE, WELCOME) and f.msg.nh in sent,
                                max(0.0, until - time.monotonic()))
                if f is None:
                    break
                if f.msg.nh == nh:
                    return f
                retry *= 2          # an older HELLO answered: the DCU is slower than `retry`
            if self.link.refused:
                raise Fail('nothing listens there (ICMP port unreachable)')
        raise Fail('no answer to HELLO in %.1f s (nothing there, or it does not have this key)'
                   % (3.0 if self.ctx.W is None else 2 * self.ctx.t_hello))

    # -- receiving
    def receive(self, f):
        if f.session:
            last = self.dcu_seq.get(f.session, 0)
            if f.seq <= last:
                self.seq_violations.append('%s seq %d after %d in session %x'
                                           % (TYPE_NAMES[f.type], f.seq, last, f.session))
            else:
                self.dcu_seq[f.session] = f.seq
        if f.type == TELEMETRY and not f.msg.flags & 1:
            self.telemetry.append(f)
        else:
            self.inbox.append(f)

    def expect(self, pred, timeout):
        deadline = time.monotonic() + timeout
        while True:
            for i, f in enumerate(self.inbox):
                if pred(f):
                    del self.inbox[i]
                    return f
            rem = deadline - time.monotonic()
            if rem <= 0:
                return None
            self.ctx.pump.poll(rem)

    def collect(self, pred, seconds):
        """Every frame matching pred that arrives within `seconds` (and those already in)."""
        self.ctx.pump.drain(seconds)
        got = [f for f in self.inbox if pred(f)]
        self.inbox = [f for f in self.inbox if not pred(f)]
        return got

    def clear_inbox(self):
        self.ctx.pump.poll(0)
        self.inbox = []

    # -- commands
    def command(self, op, knot_ticks=0, program=0, value=0.0, cid=None, timeout=None,
                reserved=0, wait=True):
        if cid is None:
            cid = self.next_id
            self.next_id += 1
        self.send(COMMAND, command_payload(cid, op, knot_ticks, program, value, reserved))
        if not wait:
            return cid
        return self.answer(cid, timeout)

    def config(self, rec, cid=None, reserved=0, wait=True, timeout=None):
        """CONFIG (section 5.6) with the command id cid (the next one by default): its answer,
        an ACK of op 12 (or whatever came with that id), or None."""
        if cid is None:
            cid = self.next_id
            self.next_id += 1
        self.send(CONFIG, config_payload(cid, rec, reserved))
        if not wait:
            return cid
        return self.answer(cid, timeout)

    def answer(self, cid, timeout=None):
        return self.expect(lambda f: f.type in (ACK, STATE) and f.msg.id == cid,
                           self.ctx.t_answer if timeout is None else timeout)

    def cmd(self, op, **kw):
        """A command that must be answered: returns the ACK's (or STATE's) message."""
        f = self.command(op, **kw)
        if f is None:
            raise Fail('no answer to COMMAND %s' % OP_NAMES.get(op, op))
        return f.msg

    def cmd_ok(self, op, **kw):
        m = self.cmd(op, **kw)
        if m.get('result', OK) != OK:
            raise Fail('COMMAND %s answered %s (status %s)' % (OP_NAMES.get(op, op),
                                                               rname(m.result), sname(m.status)))
        return m

    def state(self):
        before = self.ctx.n_accepted
        # no heartbeat of ours between this request and its answer: the counters in the answer
        # then hold exactly the frames sent before it (at most half a watchdog period)
        self.quiet_until = time.monotonic() + self.ctx.ticks(self.ctx.wd) / 2 \
            if self.ctx.W is not None else 0.0
        try:
            f = self.command(OP_STATE)
        finally:
            self.quiet_until = 0.0
        if f is None:
            raise Fail('no answer to COMMAND STATE')
        if f.type != STATE:
            raise Fail('COMMAND STATE answered ACK %s' % rname(f.msg.result))
        f.msg['_sent'] = before + 1
        return f.msg

    def knots(self, program, first, knots, flags=0, wait=True, timeout=None):
        self.send(KNOTS, knots_payload(program, first, knots, flags))
        if not wait:
            return None
        f = self.expect(lambda f: f.type == KNOTS_ACK, self.ctx.t_answer if timeout is None
                        else timeout)
        if f is None:
            raise Fail('no KNOTS_ACK')
        return f.msg

    def knots_ack(self, timeout=None):
        f = self.expect(lambda f: f.type == KNOTS_ACK, self.ctx.t_answer if timeout is None
                        else timeout)
        return None if f is None else f.msg

    def wait_status(self, pred, timeout, poll_state=False):
        """Telemetry (or STATE) until pred(status-bearing message); returns it or None."""
        deadline = time.monotonic() + timeout
        seen = len(self.telemetry)
        while time.monotonic() < deadline:
            if poll_state:
                s = self.state()
                if pred(s):
                    return s
                self.ctx.pump.drain(min(self.ctx.ticks(self.ctx.tt), max(0.0, deadline - time.monotonic())))
                continue
            self.ctx.pump.poll(max(0.0, deadline - time.monotonic()))
            while seen < len(self.telemetry):
                m = self.telemetry[seen].msg
                seen += 1
                if pred(m):
                    return m
        return None

    def close(self):
        self.keepalive = False
        pump = self.ctx.pump
        if self in pump.hosts:
            pump.hosts.remove(self)
        pump.remove_link(self.link)


# ---------------------------------------------------------------------------------------------
# Rows

class Row:
    """One row of the table: a requirement, its section, a name; PASS unless a check failed."""

    def __init__(self, ctx, req, sec, name):
        self.ctx, self.req, self.sec, self.name = ctx, req, sec, name
        self.errors = []

    def check(self, cond, msg):
        if not cond:
            self.errors.append(msg)
        return bool(cond)

    def eq(self, got, want, what):
        return self.check(got == want, '%s %s, expected %s' % (what, fmt(got), fmt(want)))

    def fail(self, msg):
        self.errors.append(msg)

    def __enter__(self):
        return self

    def __exit__(self, et, ev, tb):
        if et is not None:
            if issubclass(et, (Fail, OSError)):
                self.errors.append(str(ev) or et.__name__)
            else:           # a check that crashed has not passed
                self.errors.append('internal error: %s: %s' % (et.__name__, ev))
        self.ctx.record(self.req, self.sec, self.name, self.errors)
        if et is not None and issubclass(et, OSError):
            raise Fail(str(ev))
        return False


def ans(f):
    """An answer, in short, for a reason."""
    if f is None:
        return '(no answer)'
    if isinstance(f, (list, tuple)):
        return '[%s]' % ', '.join(ans(x) for x in f[:4])
    if f.type == ACK:
        return 'ACK %s (op %d, status %s)' % (rname(f.msg.result), f.msg.op, sname(f.msg.status))
    if f.type == KNOTS_ACK:
        return 'KNOTS_ACK %s (next %d)' % (rname(f.msg.result), f.msg.next)
    if f.type == CHALLENGE:
        return 'CHALLENGE reason %d' % f.msg.reason
    if f.type == TELEMETRY:
        return 'TELEMETRY %d%s' % (f.msg.seq, ' (resent)' if f.msg.flags & 1 else '')
    if f.type == GONE:
        return 'GONE %d+%d' % (f.msg.first, f.msg.count)
    return TYPE_NAMES.get(f.type, hex(f.type))


def fmt(v):
    if isinstance(v, int) and not isinstance(v, bool) and v > 0xFFFF:
        return '0x%x' % v
    if isinstance(v, float):
        return '%.6g' % v
    if isinstance(v, bytes):
        return v.hex()
    return str(v)


def field_diff(got, want):
    def f(k, v):
        return sname(v) if k == 'status' else fmt(v)
    return ', '.join('%s %s (first %s)' % (k, f(k, got[k]), f(k, want[k])) for k in want
                     if k in got and got[k] != want[k] and not k.startswith('_')) or 'same fields'


def counter_errors(s0, s1, **want):
    """The counters' moves between two STATEs against those expected (others must stand still,
    'accepted' must move by exactly the frames this host sent that are to be accepted)."""
    errs = []
    for k in COUNTERS:
        got = s1[k] - s0[k]
        if k == 'accepted':
            exp = s1['_sent'] - s0['_sent'] + want.get('accepted', 0)
        else:
            exp = want.get(k, 0)
        if got != exp:
            errs.append('%s moved %+d, expected %+d' % (k, got, exp))
    return errs


class Ctx:
    def __init__(self, args, key):
        self.args = args
        self.key = key
        self.rows = []
        self.skipped = []
        self.subs = []              # contexts of other DCUs (--unconfigured-dcu)
        self.max_gap = 0.0          # the longest a kept-alive host went without sending [s]
        self.all_hosts = []
        self.n_accepted = 0
        self.pump = Pump(self)
        self.serial = None
        self.udp_addr = None
        self.t_hello = 2.0
        self.t_answer = 2.0
        self.t_quiet = 0.1
        self.W = None
        url = args.dcu
        if url.startswith('udp://'):
            hostport = url[len('udp://'):].rstrip('/')
            host, _, port = hostport.rpartition(':')
            if not port.isdigit() or not host:
                raise UsageError('--dcu %s: expected udp://127.0.0.1:PORT' % url)
            if host not in ('127.0.0.1', 'localhost'):
                raise UsageError('--dcu %s: this suite sends only to 127.0.0.1' % url)
            self.udp_addr = ('127.0.0.1', int(port))
            self.kind = 'udp'
        elif url.startswith('serial://'):
            path, _, query = url[len('serial://'):].partition('?')
            baud = 921600
            m = re.search(r'baud=(\d+)', query)
            if m:
                baud = int(m.group(1))
            if not path:
                raise UsageError('--dcu %s: expected serial:///path/to/pty' % url)
            self.kind = 'serial'
            self.serial_path, self.baud = path, baud
        else:
            raise UsageError('--dcu %s: expected udp://127.0.0.1:PORT or serial:///path' % url)

    # -- timing, from the WELCOME
    def set_timing(self, w):
        if not (w.rate_hz > 0 and w.telemetry_ticks > 0 and w.watchdog_ticks > 0
                and math.isfinite(w.speed) and w.speed > 0):
            raise Fail('WELCOME gives no usable timing (rate_hz %d, telemetry_ticks %d, '
                       'watchdog_ticks %d, speed %r)' % (w.rate_hz, w.telemetry_ticks,
                                                         w.watchdog_ticks, w.speed))
        self.W = w
        self.rate = w.rate_hz
        self.speed = w.speed
        self.wd = w.watchdog_ticks
        self.tt = w.telemetry_ticks
        # heartbeats every 10 ms of DCU time (R 7.1 asks for 20 ms at most), and 4 per watchdog
        self.pump.hb = min(self.ticks(0.010 * self.rate), self.ticks(self.wd) / 4)
        # an answer: the request queue (8) of 32-knot frames (36 ticks each) at worst, doubled
        self.t_answer = self.ticks(max(600, 4 * self.wd)) + 0.3
        # nothing more to come: some ticks beyond the answer that came (or a telemetry period)
        self.t_quiet = self.ticks(max(30, 2 * self.tt)) + 0.03
        self.t_hello = self.ticks(100) + 0.5
        # one command's answer when the request queue is empty
        self.t_short = self.ticks(150) + 0.2

    def ticks(self, n):
        """Wall-clock seconds for n ticks of DCU time."""
        return n / (self.rate * self.speed)

    def dcu_s(self, s):
        return s / self.speed

    # -- hosts
    def host(self, name='host'):
        if self.kind == 'udp':
            link = UdpLink(self.udp_addr)
        else:
            if self.serial is None:
                self.serial = SerialLink(self.serial_path, self.baud)
            link = self.serial
        self.pump.add_link(link)
        h = Host(self, name, link)
        self.pump.hosts.append(h)
        self.all_hosts.append(h)
        return h

    def new_link(self):
        link = UdpLink(self.udp_addr)
        self.pump.add_link(link)
        return link

    def close_all(self):
        for h in list(self.pump.hosts):
            h.close()

    # -- the table
    def record(self, req, sec, name, errors):
        ok = not errors
        why = ''
        if errors:
            first = errors[0] if len(errors[0]) <= 240 else errors[0][:237] + '...'
            why = first + (' (and %d more)' % (len(errors) - 1) if len(errors) > 1 else '')
        if not ok and 'watchdog' in why and getattr(self, 'W', None) is not None:
            why += (' [this host kept its session alive with gaps of at most %.0f ms; the '
                    'watchdog is %.0f ms of wall time]' % (self.max_gap * 1e3,
                                                          self.ticks(self.wd) * 1e3))
        self.max_gap = 0.0
        self.rows.append((req, sec, name, ok, why))
        line = '%-7s %-5s %-64s %s' % (req, sec, name[:64], 'PASS' if ok else 'FAIL: ' + why)
        print(line, flush=True)
        if errors and len(errors) > 1 and os.environ.get('CONFORMANCE_DEBUG'):
            for e in errors[1:]:
                print('%21s%s' % ('', e))

    def row(self, req, sec, name):
        return Row(self, req, sec, name)

    def skip(self, req, sec, name, why):
        """A row the suite cannot run against this DCU: printed, neither passed nor failed."""
        self.skipped.append((req, sec, name, why))
        print('%-7s %-5s %-64s %s' % (req, sec, name[:64], 'SKIP: ' + why), flush=True)

    def summary(self):
        passed = sum(1 for r in self.rows if r[3])
        failed = len(self.rows) - passed
        return passed, failed


# ---------------------------------------------------------------------------------------------
# Helpers for the checks

FAULTY = ST_FAULT | ST_ESTOP | ST_WATCHDOG | ST_LINKS | ST_TURNTABLE


def fresh(ctx, name='host'):
    """A host whose session is current and a DCU at rest: no program, nothing latched."""
    h = ctx.host(name)
    h.connect()
    h.send(HEARTBEAT, b'')
    s = h.state()
    if s.status & ST_RUNNING:
        h.cmd(OP_STOP)
        h.wait_status(lambda m: not m.status & ST_RUNNING, ctx.ticks(2 * ctx.rate) + 0.5,
                      poll_state=True)
        s = h.state()
    if s.status & (FAULTY | ST_DONE | ST_LAPSED) or s.program:
        h.cmd(OP_CLEAR)
        s = h.state()
    if s.status & (ST_FAULT | ST_RUNNING):
        raise Fail('the DCU does not come to rest: status %s after STOP and CLEAR' % sname(s.status))
    h.clear_inbox()
    return h


def teardown(ctx):
    """Release the session that is current (if it can be), close every host."""
    for h in list(ctx.pump.hosts):
        if h.current and h.keepalive and h.session:
            try:
                f = h.command(OP_STATE, timeout=ctx.t_quiet * 3)
                if f is not None and f.type == STATE and f.msg.status & ST_RUNNING:
                    h.command(OP_STOP, timeout=ctx.t_quiet * 3)
                    h.wait_status(lambda m: not m.status & ST_RUNNING,
                                  ctx.ticks(2 * ctx.rate) + 0.5, poll_state=True)
                h.command(OP_RELEASE, timeout=ctx.t_quiet * 3)
            except Fail:
                pass
    ctx.close_all()


def others(h, cid=None):
    """Frames this host holds that are not fresh telemetry (answers nobody asked for)."""
    h.ctx.pump.poll(0)
    return [f for f in h.inbox if cid is None or not (f.type in (ACK, STATE) and f.msg.id == cid)]


def soft_limits(w):
    lo = [w.l_min[i] + w.soft_margin for i in range(4)]
    hi = [w.l_max[i] - w.soft_margin for i in range(4)]
    return lo, hi


def choose_kt(ctx):
    """Knot spacing for the motion checks: 2 ms of DCU time (at least 2 ticks), in range."""
    w = ctx.W
    kt = max(2, int(round(ctx.rate * 0.002)))
    return max(w.knot_ticks_min, min(w.knot_ticks_max, kt))


def seg_max(ctx, kt):
    """The farthest one knot may be from the one before (section 6.4, without the 1 % slack)."""
    return ctx.W.v_limit * kt / ctx.rate


_program_id = [int.from_bytes(os.urandom(2), 'little') * 1000 + 1000]


def new_program():
    _program_id[0] += 1
    return _program_id[0]


def home(ctx, h):
    """The measured lengths (STATE's measured_mean), checked to lie inside the soft limits."""
    s = h.state()
    m = list(s.measured_mean)
    lo, hi = soft_limits(ctx.W)
    for i in range(4):
        if not (math.isfinite(m[i]) and lo[i] + 0.002 < m[i] < hi[i] - 0.002):
            raise Fail('measured_mean %s outside the soft limits [%s, %s]: cannot plan a move'
                       % (['%.4f' % x for x in m], ['%.4f' % x for x in lo],
                          ['%.4f' % x for x in hi]))
    return [f32(x) for x in m]


def send_all_knots(h, program, knots, start=0, flags_last=0, window=4, upto=None):
    """Send knots[start:upto] in frames of 32, at most `window` unconfirmed; every answer must
    be ok. Returns the KNOTS_ACKs."""
    upto = len(knots) if upto is None else upto
    acks = []
    first = start
    inflight = 0
    while first < upto or inflight:
        while first < upto and inflight < window:
            chunk = knots[first:min(upto, first + 32)]
            flags = flags_last if first + len(chunk) == len(knots) else 0
            h.knots(program, first, chunk, flags, wait=False)
            first += len(chunk)
            inflight += 1
        a = h.knots_ack()
        if a is None:
            raise Fail('no KNOTS_ACK (%d unconfirmed)' % inflight)
        inflight -= 1
        acks.append(a)
        if a.result != OK:
            try:
                st = 'STATE: status %s, program %d' % (sname(h.state().status), h.state().program)
            except Fail as e:
                st = str(e)
            raise Fail('KNOTS answered %s (next %d, tail %d, free %d; %s)'
                       % (rname(a.result), a.next, a.tail, a.free, st))
    return acks


def begun(ctx, h, n=0, kt=None, program=None, at=None):
    """BEGIN a program and send n knots standing at `at` (the measured lengths)."""
    kt = kt or choose_kt(ctx)
    program = program or new_program()
    h.cmd_ok(OP_BEGIN, program=program, knot_ticks=kt)
    at = at or home(ctx, h)
    if n:
        send_all_knots(h, program, [tuple(at)] * n)
    return program, kt, at


# ---------------------------------------------------------------------------------------------
# The checks, by group

def g_welcome(ctx):
    """Section 5.3 and 9: the WELCOME's fields."""
    w, wf = ctx.W, ctx.W_frame
    with ctx.row('R 4.8', '4.1', 'WELCOME: session S from Nh and Nd, seq 1, Nh echoed') as r:
        r.eq(wf.session, session_id(ctx.key, ctx.W_nh, w.nd), 'session')
        r.eq(wf.seq, 1, 'seq')
        r.eq(w.nh, ctx.W_nh, 'Nh')
        r.check(w.nd != bytes(16), 'Nd is zero')
        r.check(wf.session != 0, 'session 0 (R 4.7)')
    with ctx.row('R 3.3', '3', 'WELCOME: major 1, minor 2 (this page is 1.2)') as r:
        r.eq(w.major, MAJOR, 'major')
        r.eq(wf.major, MAJOR, "the frame's major")
        r.eq(w.minor, MINOR, 'minor')
    with ctx.row('R 0.1', '5.3', 'WELCOME: reserved bytes and undefined status bits 0') as r:
        r.eq(w.reserved, 0, 'reserved [34..36)')
        r.eq(w.status & ~ST_DEFINED, 0, 'undefined status bits')
        r.check(homing(w.status) <= H_ABORTED, 'the homing code %d (section 5.5: 0 to 6)'
                % homing(w.status))
        fw = w.firmware
        text = fw.rstrip(b'\0')
        r.check(all(0x20 <= c < 0x7F for c in text), 'firmware is not ASCII: %r' % fw)
        r.check(b'\0' not in text, 'firmware is not zero-padded: %r' % fw)
    with ctx.row('', '5.3', 'WELCOME: timing fields usable') as r:
        r.check(w.rate_hz > 0, 'rate_hz 0')
        r.check(0 < w.telemetry_ticks <= w.rate_hz, 'telemetry_ticks %d' % w.telemetry_ticks)
        r.check(0 < w.watchdog_ticks, 'watchdog_ticks 0')
        r.check(math.isfinite(w.speed) and w.speed > 0, 'speed %r' % w.speed)
        r.check(1 <= w.knot_ticks_min <= w.knot_ticks_max, 'knot_ticks [%d, %d]'
                % (w.knot_ticks_min, w.knot_ticks_max))
    with ctx.row('', '5.3', 'WELCOME: ranges and limits consistent') as r:
        for i in range(4):
            lo, hi = w.l_min[i], w.l_max[i]
            r.check(math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi,
                    'link %d range [%r, %r]' % (i + 1, lo, hi))
            r.check(0 <= w.soft_margin and 2 * w.soft_margin < hi - lo,
                    'soft_margin %r for link %d' % (w.soft_margin, i + 1))
        r.check(math.isfinite(w.v_limit) and w.v_limit > 0, 'v_limit %r' % w.v_limit)
        r.check(math.isfinite(w.v_nominal) and 0 < w.v_nominal, 'v_nominal %r' % w.v_nominal)
        r.check(math.isfinite(w.start_tolerance) and w.start_tolerance > 0,
                'start_tolerance %r' % w.start_tolerance)
        r.check(math.isfinite(w.turntable_min) and math.isfinite(w.turntable_max)
                and w.turntable_min < w.turntable_max,
                'turntable [%r, %r]' % (w.turntable_min, w.turntable_max))
    with ctx.row('', '9', 'WELCOME: ring 512, history 96, max_knots 32') as r:
        r.eq(w.ring, 512, 'ring')
        r.eq(w.history, 96, 'history')
        r.eq(w.max_knots, 32, 'max_knots')


def expect_one_answer(r, h, nh, what):
    """The answer to the HELLO with nonce nh, and no second one (R 4.6)."""
    a = h.hello_answer(nh)
    if a is None:
        r.fail('%s: no answer' % what)
        return None
    more = h.collect(lambda f: f.type in (CHALLENGE, WELCOME) and f.msg.nh == nh, h.ctx.t_quiet)
    r.check(not more, '%s: answered %d more time(s) (R 4.6: exactly one frame)'
            % (what, len(more)))
    if h.ctx.kind == 'udp':
        r.check(a.link is h.link, "%s: the answer went elsewhere than the HELLO's address (R 4.13)"
                % what)
    return a


def check_challenge(r, a, nh, reason, what, current=None):
    """Section 5.2: whatever the reason, a CHALLENGE echoes Nh, carries the DCU's current
    challenge (`current`, when the caller knows it), and the DCU's major and minor."""
    if a is None:
        return False
    if not r.check(a.type == CHALLENGE, '%s answered %s, expected CHALLENGE' %
                   (what, TYPE_NAMES[a.type])):
        return False
    w = r.ctx.W
    ok = r.eq(a.msg.reason, reason, '%s: CHALLENGE reason' % what)
    r.eq(a.msg.nh, nh, '%s: CHALLENGE Nh' % what)
    r.eq((a.session, a.seq), (0, 0), '%s: CHALLENGE (session, seq)' % what)
    r.eq((a.major, a.msg.major, a.msg.minor), (w.major, w.major, w.minor),
         "%s: CHALLENGE's (frame major, major, minor), the DCU's" % what)
    r.eq(a.msg.reserved, 0, '%s: CHALLENGE reserved' % what)
    r.check(a.msg.challenge != 0, '%s: challenge 0' % what)
    if current is not None:
        r.eq(a.msg.challenge, current, "%s: the challenge carried (the DCU's current)" % what)
    return ok


def g_handshake(ctx):
    """Section 4.1: HELLO, CHALLENGE, WELCOME, and the HELLOs refused."""
    o = fresh(ctx, 'observer')           # a current session, to read the counters
    a = ctx.host('hello')
    s0 = o.state()

    with ctx.row('R 4.4', '4.1', 'HELLO challenge 0: CHALLENGE reason challenge, Nh echoed') as r:
        nh = a.hello(0)
        c = expect_one_answer(r, a, nh, 'HELLO challenge 0')
        check_challenge(r, c, nh, R_CHALLENGE, 'HELLO challenge 0')
        s1 = o.state()
        r.errors += counter_errors(s0, s1, challenges=1)
    if c is None or c.type != CHALLENGE:
        raise Fail('no challenge: the handshake cannot be checked')
    C = c.msg.challenge

    with ctx.row('R 4.5', '4.1', 'HELLO with C: WELCOME in S, seq 1; counted hellos') as r:
        nh = a.hello(C)
        w = expect_one_answer(r, a, nh, 'HELLO with C')
        if r.check(w is not None and w.type == WELCOME, 'HELLO with C answered %s' % ans(w)):
            S = session_id(ctx.key, nh, w.msg.nd)
            r.eq(w.session, S, 'WELCOME session')
            r.eq(w.seq, 1, 'WELCOME seq')
            r.eq(w.msg.nh, nh, 'WELCOME Nh')
            r.eq(w.msg.major, MAJOR, 'WELCOME major')
            a.adopt(w)
        s2 = o.state()
        r.errors += counter_errors(s1, s2, hellos=1)
    if not a.session:
        raise Fail('no WELCOME: the handshake cannot be checked further')
    first_nd, first_s = a.welcome.nd, a.session

    with ctx.row('R 4.5', '4.1', 'the used challenge again: CHALLENGE with a new C') as r:
        nh = a.hello(C)
        c2 = expect_one_answer(r, a, nh, 'HELLO with the used C')
        if check_challenge(r, c2, nh, R_CHALLENGE, 'HELLO with the used C'):
            r.check(c2.msg.challenge != C, 'the challenge was not replaced: %x again' % C)
        s3 = o.state()
        r.errors += counter_errors(s2, s3, challenges=1)
    if c2 is None or c2.type != CHALLENGE:
        raise Fail('no second challenge')
    C = c2.msg.challenge

    with ctx.row('R 4.4', '4.1', 'challenge off by one (C+1, C-1, C^2^63): CHALLENGE C') as r:
        for bad in ((C + 1) & 0xFFFFFFFFFFFFFFFF, (C - 1) & 0xFFFFFFFFFFFFFFFF, C ^ (1 << 63)):
            nh = a.hello(bad)
            c3 = expect_one_answer(r, a, nh, 'HELLO with %x' % bad)
            check_challenge(r, c3, nh, R_CHALLENGE, 'HELLO with %x' % bad, C)
        s4 = o.state()
        r.errors += counter_errors(s3, s4, challenges=3)

    with ctx.row('R 4.5', '4.1', 'HELLO with the new C welcomed: a fresh Nd and S') as r:
        nh = a.hello(C)
        w = expect_one_answer(r, a, nh, 'HELLO with the new C')
        if r.check(w is not None and w.type == WELCOME, 'answered %s' % ans(w)):
            r.check(w.msg.nd != first_nd, 'Nd drawn again the same')
            r.eq(w.session, session_id(ctx.key, nh, w.msg.nd), 'session')
            r.check(w.session != first_s, 'the same session id again')
            a.adopt(w)
        s5 = o.state()
        r.errors += counter_errors(s4, s5, hellos=1)
    pending = a.session

    # a current challenge to offer, for the HELLOs to be refused for other reasons
    nh = a.hello(0)
    c = a.hello_answer(nh)
    if c is None or c.type != CHALLENGE:
        raise Fail('HELLO challenge 0 not answered CHALLENGE')
    C = c.msg.challenge
    s5 = o.state()

    with ctx.row('R 4.2', '4.1', 'HELLO of major 2 (payload): CHALLENGE version, C, malformed') as r:
        nh = a.hello(C, major=2)
        v = expect_one_answer(r, a, nh, 'HELLO major 2')
        check_challenge(r, v, nh, R_VERSION, 'HELLO major 2', C)
        s6 = o.state()
        r.errors += counter_errors(s5, s6, refused_malformed=1)

    with ctx.row('R 2.2', '2', 'HELLO framed major 2 (byte 0 and payload): CHALLENGE version') as r:
        nh = a.hello(C, major=2, frame_major=2)
        v = expect_one_answer(r, a, nh, 'HELLO whose frame is major 2')
        check_challenge(r, v, nh, R_VERSION, 'HELLO whose frame is major 2', C)
        s7 = o.state()
        r.errors += counter_errors(s6, s7, refused_malformed=1)

    with ctx.row('R 4.2', '4.1', 'HELLO framed major 2, payload major 1: CHALLENGE version') as r:
        nh = a.hello(C, frame_major=2)
        v = expect_one_answer(r, a, nh, 'HELLO whose first byte is 2')
        check_challenge(r, v, nh, R_VERSION, 'HELLO whose first byte is 2', C)
        s7b = o.state()
        r.errors += counter_errors(s7, s7b, refused_malformed=1)
    s7 = s7b

    with ctx.row('R 4.3', '4.1', 'HELLO seq 7 with C: CHALLENGE hello, C, malformed') as r:
        nh = a.hello(C, seq=7)
        v = expect_one_answer(r, a, nh, 'HELLO seq 7')
        check_challenge(r, v, nh, R_HELLO, 'HELLO seq 7', C)
        s8 = o.state()
        r.errors += counter_errors(s7, s8, refused_malformed=1)

    with ctx.row('R 4.3', '4.1', "HELLO in a session (the current one's): CHALLENGE hello") as r:
        nh = a.hello(C, session=o.session, seq=o.next_seq + 5)
        v = expect_one_answer(r, a, nh, 'HELLO in session S')
        check_challenge(r, v, nh, R_HELLO, 'HELLO in session S', C)
        nh = a.hello(C, session=0x0123456789ABCDEF)
        v = expect_one_answer(r, a, nh, 'HELLO in another session')
        check_challenge(r, v, nh, R_HELLO, 'HELLO in another session', C)
        s9 = o.state()
        r.errors += counter_errors(s8, s9, refused_malformed=2)

    with ctx.row('R 4.2', '4.1', 'order: major 2 and seq 7 -> version; seq 7, bad C -> hello') as r:
        nh = a.hello(C, major=2, seq=7)
        check_challenge(r, expect_one_answer(r, a, nh, 'HELLO major 2 seq 7'), nh, R_VERSION,
                        'HELLO major 2 seq 7', C)
        nh = a.hello(C, frame_major=2, session=5)
        check_challenge(r, expect_one_answer(r, a, nh, 'HELLO framed 2 in session 5'), nh,
                        R_VERSION, 'HELLO framed 2 in session 5', C)
        nh = a.hello(C ^ 0x55, seq=7)
        check_challenge(r, expect_one_answer(r, a, nh, 'HELLO seq 7 bad C'), nh, R_HELLO,
                        'HELLO seq 7 bad C', C)
        s10 = o.state()
        r.errors += counter_errors(s9, s10, refused_malformed=3)

    with ctx.row('R 4.2', '4.1', 'HELLO payload of 31, 33, 0 bytes: no answer, malformed') as r:
        p = hello_payload(os.urandom(16), C)
        nhs = []
        for body in (p[:31], p + b'\0', b''):
            nh = body[:16] if len(body) >= 16 else os.urandom(16)
            ctx.pump.nh_owner[nh] = a
            nhs.append(nh)
            a.send_frame(seal(ctx.key, HELLO, 0, 0, body))
        s11 = o.state()
        got = a.collect(lambda f: f.type in (CHALLENGE, WELCOME), ctx.t_quiet)
        r.check(not got, 'answered: %s' % ans(got))
        r.errors += counter_errors(s10, s11, refused_malformed=3)

    with ctx.row('R 1.2', '1', 'HELLO with a bad tag: no answer, counted mac') as r:
        nh = a.hello(C, corrupt=lambda fr: recrc(fr[:-20] + bytes([fr[-20] ^ 0x40]) + fr[-19:]))
        s12 = o.state()
        got = a.collect(lambda f: f.type in (CHALLENGE, WELCOME), ctx.t_quiet)
        r.check(not got, 'answered: %s' % ans(got))
        r.errors += counter_errors(s11, s12, refused_mac=1)

    with ctx.row('R 2.1', '2', 'HELLO with a bad CRC: no answer, counted crc') as r:
        nh = a.hello(C, corrupt=lambda fr: fr[:-1] + bytes([fr[-1] ^ 1]))
        s13 = o.state()
        got = a.collect(lambda f: f.type in (CHALLENGE, WELCOME), ctx.t_quiet)
        r.check(not got, 'answered: %s' % ans(got))
        r.errors += counter_errors(s12, s13, refused_crc=1)

    with ctx.row('R 4.6', '4.1', 'refused HELLOs change nothing: pending and current stay') as r:
        ps = a.state()
        r.eq(ps.id, a.next_id - 1, 'the pending session\'s STATE id')
        os_ = o.state()
        r.check(os_.status & ST_SESSION, 'status without session')
        r.eq(a.session, pending, 'pending session')

    with ctx.row('R 3.1', '3', 'HELLO of minor 7 (C unused so far) welcomed') as r:
        nh = a.hello(C, minor=7)
        w = expect_one_answer(r, a, nh, 'HELLO minor 7')
        if r.check(w is not None and w.type == WELCOME, 'answered %s (C was not used up by the '
                   'refused HELLOs: R 4.6)' % ans(w)):
            r.eq(w.msg.minor, ctx.W.minor, "WELCOME's minor: the DCU's")
            a.adopt(w)
        s14 = o.state()
        r.errors += counter_errors(s13, s14, hellos=1)

    with ctx.row('R 0.2', '5.1', 'HELLO with reserved bytes set: welcomed') as r:
        nh = a.hello(0)
        c = a.hello_answer(nh)
        if r.check(c is not None and c.type == CHALLENGE, 'HELLO 0 answered %s' % ans(c)):
            nh = a.hello(c.msg.challenge, reserved=b'\xff' * 6)
            w = expect_one_answer(r, a, nh, 'HELLO reserved ff')
            if r.check(w is not None and w.type == WELCOME, 'answered %s' % ans(w)):
                a.adopt(w)
    with ctx.row('R 3.1', '3', "HELLO of minor 0 (a 1.0 host) welcomed; the DCU's minor") as r:
        nh = a.hello(0)
        c = a.hello_answer(nh)
        if r.check(c is not None and c.type == CHALLENGE, 'HELLO 0 answered %s' % ans(c)):
            nh = a.hello(c.msg.challenge, minor=0)
            w = expect_one_answer(r, a, nh, 'HELLO minor 0')
            if r.check(w is not None and w.type == WELCOME, 'answered %s' % ans(w)):
                r.eq((w.msg.major, w.msg.minor), (MAJOR, ctx.W.minor),
                     "WELCOME's (major, minor): the DCU's own")
                a.adopt(w)
    with ctx.row('R 4.5', '13', 'a recorded HELLO played again: CHALLENGE, moves nothing') as r:
        nh = os.urandom(16)
        ctx.pump.nh_owner[nh] = a
        a.nh = nh
        nh0 = a.hello(0)
        c = a.hello_answer(nh0)
        if r.check(c is not None and c.type == CHALLENGE, 'HELLO 0 answered %s' % ans(c)):
            rec = seal(ctx.key, HELLO, 0, 0, hello_payload(nh, c.msg.challenge))
            a.send_frame(rec)
            w = a.hello_answer(nh)
            if r.check(w is not None and w.type == WELCOME, 'answered %s' % ans(w)):
                a.nh = nh
                a.adopt(w)
            s15 = o.state()
            for _ in range(5):
                a.send_frame(rec)
            got = a.collect(lambda f: f.type in (CHALLENGE, WELCOME) and f.msg.nh == nh,
                            ctx.t_quiet)
            r.eq(len(got), 5, 'answers to 5 replays')
            r.check(all(f.type == CHALLENGE and f.msg.reason == R_CHALLENGE for f in got),
                    'replayed HELLO answered %s' % ans(got))
            cs = set(f.msg.challenge for f in got if f.type == CHALLENGE)
            r.check(len(cs) <= 1, 'the replays changed the challenge: %d values' % len(cs))
            s16 = o.state()
            r.errors += counter_errors(s15, s16, challenges=5)
            ps = a.state()      # the session welcomed from the original is still the pending one
            r.check(ps is not None, 'the pending session lost')
            if cs:
                nh = a.hello(cs.pop())
                w = a.hello_answer(nh)
                r.check(w is not None and w.type == WELCOME,
                        'the challenge the replays carried does not welcome: %s' % ans(w))
    teardown(ctx)


def take_seq(h):
    q = h.next_seq
    h.next_seq += 1
    return q


def mk(h, typ, payload, seq=None, session=None, major=MAJOR, length=None, key=None):
    """A frame in this host's session with a fresh sequence number (not sent)."""
    return seal(key or h.ctx.key, typ, h.session if session is None else session,
                take_seq(h) if seq is None else seq, payload, major=major, length=length)


def flip(frame, i, bit=0x01):
    i %= len(frame)
    return frame[:i] + bytes([frame[i] ^ bit]) + frame[i + 1:]


def state_payload(h):
    cid = h.next_id
    h.next_id += 1
    return command_payload(cid, OP_STATE), cid


def refused_row(ctx, h, req, sec, name, frames, want, extra=None, raw=False):
    """Send frames (each must be dropped, unanswered) and check the counters' moves."""
    with ctx.row(req, sec, name) as r:
        s0 = h.state()
        for fr in frames:
            if raw:
                h.link.send_raw(fr)
            else:
                h.send_frame(fr)
        if extra:
            extra(r)
        s1 = h.state()
        r.errors += counter_errors(s0, s1, **want)
        got = others(h)
        r.check(not got, 'answered: %s' % ans(got))
        h.inbox = []
        return r


def g_refusals(ctx):
    """Section 2: every reason a frame is dropped, in its order, each counted, none answered."""
    h = fresh(ctx)
    K = ctx.key

    def hb():
        return mk(h, HEARTBEAT, b'')

    def st():
        return mk(h, COMMAND, state_payload(h)[0])

    good = st()
    refused_row(ctx, h, 'R 2.1', '2', 'short frames (1, 16, 35 bytes): malformed',
                [good[:1], good[:16], good[:35]], {'refused_malformed': 3})
    refused_row(ctx, h, 'R 2.1', '2', 'length field off by one (+1, -1, 0xffff): malformed',
                [seal(K, HEARTBEAT, h.session, take_seq(h), b'', length=1),
                 seal(K, COMMAND, h.session, take_seq(h), state_payload(h)[0], length=15),
                 seal(K, COMMAND, h.session, take_seq(h), state_payload(h)[0], length=17),
                 seal(K, COMMAND, h.session, take_seq(h), state_payload(h)[0], length=0xFFFF)],
                {'refused_malformed': 4})
    refused_row(ctx, h, 'R 2.1', '2', 'length 525 in a frame of 561 bytes: malformed',
                [mk(h, KNOTS, knots_payload(1, 0, [(0.5,) * 4] * 32) + b'\x01')],
                {'refused_malformed': 1})
    crcs = []
    for i in range(4):
        crcs.append(flip(st(), -4 + i, 0x80))
    refused_row(ctx, h, 'R 2.1', '2', 'a bad CRC (each of its 4 bytes): crc, not answered', crcs,
                {'refused_crc': 4})
    tags = []
    for i in range(16):
        fr = st()
        tags.append(recrc(flip(fr, len(fr) - 20 + i, 1 << (i % 8))))
    refused_row(ctx, h, 'R 1.2', '1', 'each of the 16 tag bytes flipped (CRC right): mac', tags,
                {'refused_mac': 16})
    other_key = bytes(b ^ 0x5A for b in K)
    fr = st()
    zero_tag = recrc(fr[:-20] + bytes(16) + fr[-4:])
    fr2 = st()
    payload_changed = recrc(flip(fr2, HEADER_SIZE + 4, 0x02))
    refused_row(ctx, h, 'R 1.2', '1', 'tag of zeros, another key, a payload changed: mac',
                [zero_tag, mk(h, COMMAND, state_payload(h)[0], key=other_key), payload_changed],
                {'refused_mac': 3})

    def estop_checks(r):
        s = h.state()
        r.check(not s.status & (ST_ESTOP | ST_FAULT), 'a forged ESTOP acted on: status %s'
                % sname(s.status))
    cid = h.next_id
    h.next_id += 1
    forged = recrc(flip(mk(h, COMMAND, command_payload(cid, OP_ESTOP)), -5, 0x10))
    refused_row(ctx, h, 'R 1.2', '1', 'a forged ESTOP (bad tag) is not acted on', [forged],
                {'refused_mac': 1}, extra=estop_checks)
    # the order of the steps
    bad_both = flip(flip(st(), -10, 0x04), -1, 0x04)                 # tag and CRC
    short_bad_crc = flip(seal(K, HEARTBEAT, h.session, take_seq(h), b'', length=3), -1, 1)
    tag_major = recrc(flip(mk(h, HEARTBEAT, b'', major=2), -6, 0x08))  # tag, then major
    tag_type = recrc(flip(mk(h, 0x07, b''), -6, 0x08))
    refused_row(ctx, h, 'R 2.1', '2', 'order: CRC before tag, size before CRC, tag before type',
                [bad_both, short_bad_crc, tag_major, tag_type],
                {'refused_crc': 1, 'refused_malformed': 1, 'refused_mac': 2})
    refused_row(ctx, h, 'R 2.1', '2', 'major 0 and 2 (HEARTBEAT, COMMAND): malformed',
                [mk(h, HEARTBEAT, b'', major=0), mk(h, HEARTBEAT, b'', major=2),
                 mk(h, COMMAND, state_payload(h)[0], major=2)], {'refused_malformed': 3})
    refused_row(ctx, h, 'R 2.1', '2', 'unknown types %s: malformed'
                % ', '.join('0x%02x' % t for t in UNKNOWN_HOST_TYPES),
                [mk(h, t, b'') for t in UNKNOWN_HOST_TYPES] + [mk(h, 0x07, bytes(292))],
                {'refused_malformed': len(UNKNOWN_HOST_TYPES) + 1})
    dcu_types = [0x80] + list(DCU_TYPES) + [0x88, 0xFF]
    refused_row(ctx, h, 'R 2.1', '2', 'DCU types (0x80-0x88, 0xff) at the DCU: malformed',
                [mk(h, t, bytes(FIXED_SIZES.get(t, 0))) for t in dcu_types],
                {'refused_malformed': len(dcu_types)})
    refused_row(ctx, h, 'R 2.1', '2', 'order: type before replay (unknown type, seq 0)',
                [mk(h, 0x07, b'', seq=0), mk(h, ACK, bytes(24), seq=0),
                 mk(h, 0x07, b'', session=0x1234)], {'refused_malformed': 3})
    refused_row(ctx, h, 'R 2.1', '2', 'order: replay before size (seq 0 / other session, size 15)',
                [mk(h, COMMAND, state_payload(h)[0][:15], seq=0),
                 mk(h, COMMAND, state_payload(h)[0][:15], session=h.session ^ 1),
                 mk(h, HEARTBEAT, b'\0', seq=h.next_seq - 2)], {'refused_replay': 3})
    sizes = [mk(h, HEARTBEAT, b'\0'), mk(h, HEARTBEAT, bytes(16)),
             mk(h, COMMAND, state_payload(h)[0][:15]), mk(h, COMMAND, state_payload(h)[0] + b'\0'),
             mk(h, COMMAND, b''), mk(h, RESEND, resend_payload(1, 1)[:7]),
             mk(h, RESEND, resend_payload(1, 1) + b'\0'), mk(h, HELLO, hello_payload(bytes(16), 0))]
    refused_row(ctx, h, 'R 5.1', '5', 'wrong payload sizes (HEARTBEAT, COMMAND, RESEND): malformed',
                sizes[:7], {'refused_malformed': 7})
    k1 = (0.5, 0.5, 0.5, 0.5)
    knots_bad = [mk(h, KNOTS, knots_payload(1, 0, [], count=0)),
                 mk(h, KNOTS, knots_payload(1, 0, [k1] * 32, count=33)),
                 mk(h, KNOTS, knots_payload(1, 0, [k1] * 2, count=3)),
                 mk(h, KNOTS, knots_payload(1, 0, [k1] * 2, count=1)),
                 mk(h, KNOTS, knots_payload(1, 0, [k1])[:27]),
                 mk(h, KNOTS, knots_payload(1, 0, [k1]) + b'\0'),
                 mk(h, KNOTS, knots_payload(1, 0, [k1])[:11])]
    refused_row(ctx, h, 'R 5.2', '5.1', 'KNOTS count 0, 33, mismatches, 11 bytes: malformed',
                knots_bad, {'refused_malformed': len(knots_bad)})
    refused_row(ctx, h, 'R 5.2', '5.1', 'KNOTS of 33 knots (540 bytes): malformed',
                [mk(h, KNOTS, knots_payload(1, 0, [k1] * 33))], {'refused_malformed': 1})
    refused_row(ctx, h, 'R 5.2', '5.1', 'RESEND count 0 and 65: malformed',
                [mk(h, RESEND, resend_payload(1, 0)), mk(h, RESEND, resend_payload(1, 65)),
                 mk(h, RESEND, resend_payload(1, 0xFFFF))], {'refused_malformed': 3})

    with ctx.row('R 2.1', '2', 'a dropped frame uses up nothing: its seq, its id accepted') as r:
        s0 = h.state()
        for kind in ('crc', 'mac', 'size', 'major', 'type'):
            q = take_seq(h)
            p, cid = state_payload(h)
            if kind == 'crc':
                bad = flip(seal(K, COMMAND, h.session, q, p), -1, 0x20)
            elif kind == 'mac':
                bad = recrc(flip(seal(K, COMMAND, h.session, q, p), -7, 0x20))
            elif kind == 'size':
                bad = seal(K, COMMAND, h.session, q, p + b'\0')
            elif kind == 'major':
                bad = seal(K, COMMAND, h.session, q, p, major=2)
            else:
                bad = seal(K, 0x07, h.session, q, p)
            h.send_frame(bad)
            h.send(COMMAND, p, seq=q)
            a = h.answer(cid)
            r.check(a is not None and a.type == STATE,
                    'after a %s refusal, seq %d with id %d answered %s' % (kind, q, cid, ans(a)))
        s1 = h.state()
        r.errors += counter_errors(s0, s1, refused_crc=1, refused_mac=1, refused_malformed=3)

    if ctx.kind == 'udp':
        refused_row(ctx, h, 'R 1.5', '1.1', 'datagrams: empty, 561 and 5000 bytes: malformed',
                    [b'', bytes(561), os.urandom(5000)], {'refused_malformed': 3}, raw=True)
        g1, g2 = st(), st()
        refused_row(ctx, h, 'R 1.4', '1.1', 'two frames in a datagram; a frame and a byte: malformed',
                    [g1 + g2, hb() + b'\0'], {'refused_malformed': 2}, raw=True)
    else:
        g_stream(ctx, h)
    h.inbox = []
    with ctx.row('R 2.1', '2', 'no refused frame answered, even later') as r:
        got = h.collect(lambda f: True, ctx.t_quiet)
        r.check(not got, 'answered: %s' % ans(got))
        if ctx.kind == 'udp':       # (on a shared line, an earlier host's session may be there)
            r.check(not ctx.pump.stray, 'frames of no session of ours: %s' % ans(ctx.pump.stray))


def cobs_framed(frame):
    return b'\0' + cobs_encode(frame) + b'\0'


def find_frame(build, cond, tries=5000):
    for i in range(tries):
        fr = build(i)
        if cond(fr):
            return fr
    return None


def nonzero_knot(i, base):
    """Lengths near base whose f32 bytes are all non-zero."""
    out = []
    for j in range(4):
        x = base[j] + ((i * 7 + j * 13) % 97) * 1.3e-5 + 1e-6
        b = bytearray(struct.pack('<f', x))
        for t in range(4):
            if b[t] == 0:
                b[t] = 1
        out.append(struct.unpack('<f', bytes(b))[0])
    return tuple(out)


def g_stream(ctx, h):
    """Section 1.1 and R 1.7 over a byte stream."""
    link = h.link
    K = ctx.key
    with ctx.row('R 1.7', '1.1', 'empty collections (zeros in a row) ignored') as r:
        s0 = h.state()
        link.send_raw(b'\0' * 8)
        s1 = h.state()
        r.errors += counter_errors(s0, s1)
    refused_row(ctx, h, 'R 1.7', '1.1', 'a collection of 600 bytes: thrown away, malformed',
                [b'\0' + b'\x41' * 600 + b'\0'], {'refused_malformed': 1}, raw=True)
    big = find_frame(lambda i: mk(h, KNOTS, knots_payload(1, 0, [nonzero_knot(i, (0.5,) * 4)] * 32)
                                  + b'\x07'), lambda fr: len(cobs_encode(fr)) == 564)
    refused_row(ctx, h, 'R 1.7', '1.1', 'a collection of 564 bytes (a 561-byte frame): malformed',
                [cobs_framed(big)] if big else [], {'refused_malformed': 1 if big else 0}, raw=True)
    refused_row(ctx, h, 'R 1.7', '1.1', 'a collection that does not decode: malformed',
                [b'\0\x05\x41\x41\0', b'\0\xff\x41\0'], {'refused_malformed': 2}, raw=True)

    def answered_after(r, data_fn, what, n=1):
        cids = []
        data = b''
        for _ in range(n):
            p, cid = state_payload(h)
            fr = mk(h, COMMAND, p)
            ctx.n_accepted += 1
            cids.append(cid)
            data += cobs_encode(fr) + b'\0'
        data_fn(data)
        for cid in cids:
            a = h.answer(cid)
            r.check(a is not None and a.type == STATE, '%s: a frame not answered' % what)

    with ctx.row('R 1.7', '1.1', 'garbage without a zero, then a frame: malformed, then in step') as r:
        s0 = h.state()
        answered_after(r, lambda d: link.send_raw(b'\x41\x42\x43\0' + d), 'after garbage')
        s1 = h.state()
        r.errors += counter_errors(s0, s1, refused_malformed=1)
    with ctx.row('R 1.7', '1.1', 'a frame cut short (cable), then a frame: in step') as r:
        s0 = h.state()
        cut = cobs_encode(mk(h, COMMAND, state_payload(h)[0]))[:20]
        answered_after(r, lambda d: link.send_raw(b'\0' + cut + b'\0' + d), 'after a cut frame')
        s1 = h.state()
        r.errors += counter_errors(s0, s1, refused_malformed=1)
    with ctx.row('R 1.7', '1.1', 'frames one zero apart (no leading zero): each accepted') as r:
        answered_after(r, lambda d: link.send_raw(b'\0' + d), 'one zero apart', n=3)
    with ctx.row('R 1.7', '1.1', 'a frame written in pieces, with pauses: accepted') as r:
        def pieces(d):
            # pauses of 20 ticks, with nothing else written meanwhile (no heartbeat between)
            link.send_raw(b'\0' + d[:5])
            time.sleep(ctx.ticks(20))
            link.send_raw(d[5:30])
            time.sleep(ctx.ticks(20))
            link.send_raw(d[30:])
        answered_after(r, pieces, 'in pieces')
    with ctx.row('', '1.1', 'the largest frame (560 bytes, a 563-byte collection) accepted') as r:
        if h.session.to_bytes(8, 'little').count(0):
            r.fail('(this session id has a zero byte: cannot build the frame)')
        else:
            seq0 = max(h.next_seq, 0x01010101)
            lf = find_frame(lambda i: seal(K, KNOTS, h.session, seq0 + i % 200 + (i // 200) * 0x100,
                                           knots_payload(0x11223344, 0x01010101,
                                                         [nonzero_knot(i, (0.5,) * 4)] * 32,
                                                         flags=0x0101)),
                            lambda fr: len(cobs_encode(fr)) == 563)
            if r.check(lf is not None, 'no such frame found'):
                h.next_seq = HEADER.unpack_from(lf)[4] + 1
                s0 = h.state()
                link.send_raw(cobs_framed(lf))
                ctx.n_accepted += 1
                a = h.knots_ack()
                r.check(a is not None, 'not answered')
                s1 = h.state()
                r.errors += counter_errors(s0, s1)
    with ctx.row('', '1.1', 'a frame ending in a 254-byte run (FF..01) accepted') as r:
        def build(i):
            kn = [nonzero_knot(i + j, (0.5,) * 4) for j in range(16)]
            b = bytearray(struct.pack('<f', kn[1][1]))
            b[1] = 0
            kn[1] = (kn[1][0], struct.unpack('<f', bytes(b))[0], kn[1][2], kn[1][3])
            return mk(h, KNOTS, knots_payload(0x11223344, 0x01010101, kn, flags=0x0101),
                      seq=h.next_seq + i)

        def cond(fr):
            return fr.rfind(b'\0') == len(fr) - 255
        ff = find_frame(build, cond)
        if r.check(ff is not None, 'no such frame found'):
            enc = cobs_encode(ff)
            r.check(enc[-256] == 0xFF and enc[-1] == 0x01, 'the encoding does not end FF..01')
            h.next_seq = HEADER.unpack_from(ff)[4] + 1
            s0 = h.state()
            link.send_raw(cobs_framed(ff))
            ctx.n_accepted += 1
            a = h.knots_ack()
            r.check(a is not None, 'not answered')
            s1 = h.state()
            r.errors += counter_errors(s0, s1)
    with ctx.row('', '1.1', 'a final 254-byte run without the closing 01: accepted too') as r:
        ff = find_frame(lambda i: build(i + 7919), cond)
        if r.check(ff is not None, 'no such frame found'):
            enc = cobs_encode(ff)
            h.next_seq = HEADER.unpack_from(ff)[4] + 1
            s0 = h.state()
            link.send_raw(b'\0' + enc[:-1] + b'\0')
            ctx.n_accepted += 1
            a = h.knots_ack()
            r.check(a is not None, 'not answered')
            s1 = h.state()
            r.errors += counter_errors(s0, s1)


def g_replay(ctx):
    """Section 4.5: the replay window, and frames of other sessions (R 4.18, R 4.20)."""
    h = fresh(ctx)
    h.keepalive = False          # every sequence number here is the check's own
    K = ctx.key

    def batch(seqs, n_ok):
        """COMMAND STATE at each seq (in order, back to back); which were answered. n_ok: how
        many the spec has accepted (for the counter)."""
        sent = []
        for q in seqs:
            p, cid = state_payload(h)
            h.send_frame(seal(K, COMMAND, h.session, q, p))
            sent.append((q, cid))
        h.next_seq = max(h.next_seq, max(seqs) + 1)
        ctx.n_accepted += n_ok
        last = h.state()       # after all of them: its answer comes after theirs
        answered = []          # for each frame sent, whether it was answered
        for q, cid in sent:
            hit = [f for f in h.inbox if f.type == STATE and f.msg.id == cid]
            answered.append(bool(hit))
            for f in hit:
                h.inbox.remove(f)
        return answered, last

    s0 = h.state()
    H = h.next_seq + 100
    seqs1 = [H, H - 64, H - 63, H - 63, 0, H - 5]
    ans1, s1 = batch(seqs1, 3)
    with ctx.row('R 4.18', '4.5', 'a jump ahead (H = last + 100) accepted') as r:
        r.check(ans1[0], 'seq %d (last + 100) not answered' % H)
    with ctx.row('R 4.18', '4.5', 'H - 64 refused replay') as r:
        r.check(not ans1[1], 'seq H - 64 answered')
    with ctx.row('R 4.18', '4.5', 'H - 63, unseen, accepted; again, refused') as r:
        r.check(ans1[2], 'seq H - 63 (unseen) not answered')
        r.check(not ans1[3], 'seq H - 63 a second time answered')
    with ctx.row('R 4.18', '4.5', 'seq 0 refused replay') as r:
        r.check(not ans1[4], 'seq 0 answered')
    with ctx.row('R 4.18', '4.5', 'out of order within the window (H-5) accepted') as r:
        r.check(ans1[5], 'seq H - 5 not answered')
    with ctx.row('R 4.18', '4.5', 'refused_replay counts each (H-64, H-63 again, 0)') as r:
        r.errors += counter_errors(s0, s1, refused_replay=3)
    # a second window, further on, with seen numbers and a large jump
    H2 = h.next_seq + 1000
    seqs2 = [H2, H2 - 40, H2 - 40, H2, H2 - 1, H - 5, H2 - 63, H2 - 62]
    ans2, s2 = batch(seqs2, 5)
    with ctx.row('R 4.18', '4.5', 'numbers seen (H, H-40 again) refused; H-1, H-40 accepted') as r:
        want = [True, True, False, False, True, False, True, True]
        for (q, a, w) in zip(seqs2, ans2, want):
            r.check(a == w, 'seq H%+d %s' % (q - H2, 'answered' if a else 'not answered'))
        r.errors += counter_errors(s1, s2, refused_replay=3)

    def probe_rows():
        s_a = h.state()
        p1, c1 = state_payload(h)
        h.send_frame(seal(K, COMMAND, 0x0123456789ABCDEF ^ h.session, take_seq(h), p1))
        p2, c2 = state_payload(h)
        h.send_frame(seal(K, COMMAND, 0, take_seq(h), p2))
        h.send_frame(seal(K, HEARTBEAT, 0, take_seq(h), b''))
        h.send_frame(seal(K, HEARTBEAT, h.session + 1, take_seq(h), b''))
        s_b = h.state()
        return s_a, s_b, c1, c2
    with ctx.row('R 4.20', '4.5', 'frames of another session and of session 0: replay') as r:
        s_a, s_b, c1, c2 = probe_rows()
        got = others(h)
        r.check(not got, 'answered: %s' % ans(got))
        r.errors += counter_errors(s_a, s_b, refused_replay=4)
    h.inbox = []
    with ctx.row('R 4.19', '4.5', 'seqs 2^32 - 2 and 2^32 - 1 accepted (no bound at a receiver)') as r:
        p, cid = state_payload(h)
        h.send_frame(seal(K, COMMAND, h.session, 0xFFFFFFFE, p))
        ctx.n_accepted += 1
        a = h.answer(cid)
        r.check(a is not None and a.type == STATE, 'seq 0xfffffffe not answered')
        p, cid = state_payload(h)
        h.send_frame(seal(K, COMMAND, h.session, 0xFFFFFFFE - 63, p))
        ctx.n_accepted += 1
        a = h.answer(cid)
        r.check(a is not None and a.type == STATE, 'seq 0xfffffffe - 63 then not answered')
        p, cid = state_payload(h)
        h.send_frame(seal(K, COMMAND, h.session, 0xFFFFFFFF, p))
        ctx.n_accepted += 1
        a = h.answer(cid)
        r.check(a is not None and a.type == STATE, 'seq 0xffffffff not answered')
    h.current = False            # this session can send no more


def running(ctx, h, n=512, kt=None):
    """A program standing still at the measured lengths, started: (program, kt, at, START ACK)."""
    prog, kt, at = begun(ctx, h, n=n, kt=kt)
    a = h.cmd(OP_START, program=prog)
    if a.result != OK:
        raise Fail('START of a program at the measured lengths answered %s (status %s)'
                   % (rname(a.result), sname(a.status)))
    return prog, kt, at, a


def wait_rest(ctx, h, timeout_s=2.0):
    """Until no program runs (STATE); returns the STATE or None."""
    return h.wait_status(lambda m: not m.status & ST_RUNNING, ctx.ticks(timeout_s * ctx.rate)
                         + 0.5, poll_state=True)


def g_sessions(ctx):
    """Sections 4.1 (6), 4.2, 4.3, 4.4: pending, current, over, released."""
    a = fresh(ctx, 'A')
    prog, kt, at, _ = running(ctx, a)
    b = ctx.host('B')
    b.connect()
    b.keepalive = False
    with ctx.row('R 4.11', '4.1', "a pending session's STATE answered in S, no take-over") as r:
        f = b.command(OP_STATE)
        if r.check(f is not None and f.type == STATE, 'STATE of the pending session: %s' % ans(f)):
            r.eq(f.session, b.session, 'session of the answer')
            r.check(f.seq >= 2, 'seq %d in S (after WELCOME 1)' % f.seq)
            r.check(f.msg.status & ST_RUNNING and not f.msg.status & ST_HOLDING,
                    'status %s: the program held by a STATE' % sname(f.msg.status))
            if ctx.kind == 'udp':
                r.check(f.link is b.link, "the answer did not go to the pending host's address")
        sa = a.state()
        r.check(sa.status & ST_RUNNING and not sa.status & ST_HOLDING,
                'the current session\'s program: status %s' % sname(sa.status))
    if ctx.kind == 'udp':
        with ctx.row('R 4.13', '4.2', 'telemetry to the current host only, not the pending one') as r:
            n_a = len(a.telemetry)
            ctx.pump.drain(ctx.ticks(4 * ctx.tt))
            b.command(OP_STATE)
            ctx.pump.drain(ctx.ticks(3 * ctx.tt))
            r.check(len(a.telemetry) > n_a, 'the current host got no telemetry')
            r.check(not b.telemetry, 'the pending host got telemetry')
    with ctx.row('R 4.11', '4.1', 'another frame of pending S: current; the old session over') as r:
        b.state()                   # (pending: answered, takes nothing over)
        b.keepalive = True
        b.send(HEARTBEAT, b'')
        a.keepalive = False
        a.clear_inbox()
        sb = b.state()
        r.check(sb.status & ST_SESSION, 'status %s without session' % sname(sb.status))
        fa = a.command(OP_STATE, timeout=ctx.t_quiet)
        a.send(HEARTBEAT, b'', counted=False)
        ctx.n_accepted -= 1   # (the STATE just above is refused too)
        sb2 = b.state()
        r.check(fa is None, "the old session's STATE answered: %r" % fa)
        r.errors += counter_errors(sb, sb2, refused_replay=2)
    with ctx.row('R 4.12', '4.1', 'a running program held at once: the first STATE after') as r:
        r.check(sb.status & ST_RUNNING and sb.status & ST_HOLDING,
                'status %s in the first STATE of the new current session, expected running '
                'and holding' % sname(sb.status))
        r.eq(sb.program, prog, 'program')
    with ctx.row('R 4.12', '4.1', "the held program's clock comes to rest") as r:
        # the hold ramp is 0.25 s: after 0.35 s of DCU time the clock must stand
        ctx.pump.drain(ctx.dcu_s(0.35))
        h1 = b.state()
        ctx.pump.drain(ctx.ticks(3 * ctx.tt))
        h2 = b.state()
        r.check(h1.status & ST_HOLDING, 'status %s 0.35 s after the take-over' % sname(h1.status))
        r.eq(h2.clock, h1.clock, 'the clock after %d more ticks' % (h2.tick - h1.tick))
    if ctx.kind == 'udp':
        with ctx.row('R 4.13', '4.2', 'telemetry follows the new current host') as r:
            n_a, n_b = len(a.telemetry), len(b.telemetry)
            ctx.pump.drain(ctx.ticks(2 * ctx.tt))
            n_a, n_b = len(a.telemetry), len(b.telemetry)
            ctx.pump.drain(ctx.ticks(5 * ctx.tt))
            r.check(len(b.telemetry) > n_b, 'the new current host gets no telemetry')
            r.eq(len(a.telemetry) - n_a, 0, 'samples to the old host')
        with ctx.row('R 4.13', '4.2', "a host's new address (roaming) takes its answers") as r:
            old = b.link
            b.link = ctx.new_link()
            f = b.command(OP_STATE)
            if r.check(f is not None and f.type == STATE, 'STATE from the new address: %s' % ans(f)):
                r.check(f.link is b.link, 'the answer went to the old address')
            ctx.pump.drain(ctx.ticks(2 * ctx.tt))
            n_new = sum(1 for t in b.telemetry if t.link is b.link)
            n_old2 = sum(1 for t in b.telemetry if t.link is old)
            ctx.pump.drain(ctx.ticks(4 * ctx.tt))
            r.check(sum(1 for t in b.telemetry if t.link is b.link) > n_new,
                    'no telemetry at the new address')
            r.eq(sum(1 for t in b.telemetry if t.link is old) - n_old2, 0,
                 'samples still to the old address')
    with ctx.row('R 4.7', '4.1', 'a later welcome replaces the pending session') as r:
        c = ctx.host('C')
        c.connect()
        c.keepalive = False
        d = ctx.host('D')
        d.connect()
        d.keepalive = False
        s0 = b.state()
        fc = c.command(OP_STATE, timeout=ctx.t_quiet)
        ctx.n_accepted -= 1
        fd = d.command(OP_STATE)
        s1 = b.state()
        r.check(fc is None, 'the replaced pending session answered: %s' % ans(fc))
        r.check(fd is not None and fd.type == STATE, 'the later pending session: %s' % ans(fd))
        r.errors += counter_errors(s0, s1, refused_replay=1)
        r.check(s1.status & ST_SESSION, 'the current session lost: %s' % sname(s1.status))
    with ctx.row('R 6.2', '6.2', 'RELEASE while running (holding): state') as r:
        m = b.cmd(OP_RELEASE)
        r.eq(rname(m.result), 'state', 'RELEASE')
    b.cmd(OP_STOP)
    st = wait_rest(ctx, b)
    if st is None:
        raise Fail('the program does not come to rest after STOP')
    with ctx.row('R 4.15', '4.4', 'RELEASE ok; every other frame of it refused replay') as r:
        rel = b.command(OP_RELEASE)
        rel_id = b.next_id - 1
        if not r.check(rel is not None and rel.type == ACK and rel.msg.result == OK,
                       'RELEASE answered %s' % ans(rel)):
            raise Fail('RELEASE not ok')
        b.keepalive = False
        e = ctx.host('E')
        e.connect()
        e.keepalive = False
        s0 = e.state()
        fb = b.command(OP_STATE, timeout=ctx.t_quiet)
        b.send(HEARTBEAT, b'')
        fb2 = b.command(OP_RELEASE, timeout=ctx.t_quiet)     # another id: refused too
        ctx.n_accepted -= 3
        s1 = e.state()
        r.check(fb is None and fb2 is None, 'answered: %s, %s' % (ans(fb), ans(fb2)))
        r.errors += counter_errors(s0, s1, refused_replay=3)
    with ctx.row('R 7.2', '7', 'RELEASE disarms the watchdog; no session current then') as r:
        ctx.pump.drain(ctx.ticks(2 * ctx.wd + 2 * ctx.tt))
        s2 = e.state()
        r.check(not s2.status & (ST_WATCHDOG | ST_FAULT), 'status %s after RELEASE and silence'
                % sname(s2.status))
        r.check(not s2.status & ST_SESSION, 'status %s: session still set' % sname(s2.status))
        r.eq(s2.program, 0, 'program after RELEASE')
        r.check(not s2.status & ST_RUNNING, 'running after RELEASE')
    with ctx.row('', '8', 'no telemetry while no session is current') as r:
        n = len(e.telemetry) + len(b.telemetry)
        ctx.pump.drain(ctx.ticks(4 * ctx.tt))
        r.eq(len(e.telemetry) + len(b.telemetry) - n, 0, 'samples sent')
    with ctx.row('R 4.16', '4.4', 'RELEASE again, same id, fresh seq: the same ACK again') as r:
        s0 = e.state()
        p = command_payload(rel_id, OP_RELEASE)
        for i in range(2):
            b.send(COMMAND, p)
            f = b.answer(rel_id)
            if r.check(f is not None, 'RELEASE again (%d) not answered' % (i + 1)):
                r.eq(f.session, b.session, 'session of the answer')
                r.eq((f.msg.id, f.msg.op, rname(f.msg.result)), (rel_id, OP_RELEASE, 'ok'),
                     '(id, op, result)')
                r.eq((f.msg.telemetry_seq, f.msg.tick), (rel.msg.telemetry_seq, rel.msg.tick),
                     "(telemetry_seq, tick): the first ACK's")
                now = e.state().status
                r.eq(sname(f.msg.status), sname(now), 'status (as it is now: no session current)')
                r.check(not f.msg.status & ST_SESSION, 'status %s with session' % sname(f.msg.status))
        s1 = e.state()
        r.errors += counter_errors(s0, s1)
        r.check(not s1.status & ST_SESSION, 'the released session current again: %s'
                % sname(s1.status))
    with ctx.row('R 4.16', '4.4', 'RELEASE again with a seq already used: replay') as r:
        s0 = e.state()
        b.send_frame(seal(ctx.key, COMMAND, b.session, b.next_seq - 1,
                          command_payload(rel_id, OP_RELEASE)))
        s1 = e.state()
        got = others(b)
        r.check(not got, 'answered: %s' % ans(got))
        r.errors += counter_errors(s0, s1, refused_replay=1)
    with ctx.row('R 7.2', '7', "a released session's RELEASE keeps nothing alive") as r:
        e.keepalive = True
        e.send(HEARTBEAT, b'')                    # E current now: the watchdog armed
        e.keepalive = False
        for _ in range(6):
            b.send(COMMAND, command_payload(rel_id, OP_RELEASE))
            b.answer(rel_id, timeout=ctx.ticks(ctx.wd // 3))
            ctx.pump.drain(ctx.ticks(ctx.wd // 3))
        e.keepalive = True
        s = e.state()
        r.check(s.status & ST_WATCHDOG, 'no watchdog after %d ticks of RELEASEs of the released '
                'session only: status %s' % (2 * ctx.wd, sname(s.status)))
        e.cmd(OP_CLEAR)
    with ctx.row('', '4.3', 'the released session kept until another is released') as r:
        f = None
        b.send(COMMAND, command_payload(rel_id, OP_RELEASE))
        f = b.answer(rel_id)
        if r.check(f is not None, "the released session's RELEASE not answered after another "
                   'session became current'):
            r.check(f.msg.status & ST_SESSION, 'its status %s: without session, E current'
                    % sname(f.msg.status))
            r.eq((f.msg.telemetry_seq, f.msg.tick), (rel.msg.telemetry_seq, rel.msg.tick),
                 "(telemetry_seq, tick): the first ACK's")
        m = e.cmd(OP_RELEASE)
        r.eq(rname(m.result), 'ok', "E's RELEASE")
        e.keepalive = False
        e.current = False
        b.send(COMMAND, command_payload(rel_id, OP_RELEASE))
        f = b.answer(rel_id, timeout=ctx.t_quiet)
        r.check(f is None, "B's RELEASE answered after E's release (the DCU keeps the last only)")
    with ctx.row('R 8.2', '8', "a pending session's RESEND makes it current") as r:
        g = fresh(ctx, 'G')
        ctx.pump.drain(ctx.ticks(3 * ctx.tt))
        last = g.telemetry[-1].msg.seq if g.telemetry else 0
        f = ctx.host('F')
        f.connect()
        f.send(RESEND, resend_payload(last, 1))
        t = f.expect(is_answer, ctx.t_answer)
        r.check(t is not None and t.session == f.session, 'the RESEND not answered in its session: '
                '%s' % ans(t))
        g.keepalive = False
        fg = g.command(OP_STATE, timeout=ctx.t_quiet)
        ctx.n_accepted -= 1
        r.check(fg is None, 'the old current session still answered: %s' % ans(fg))
        sf = f.state()
        r.check(sf.status & ST_SESSION, 'status %s' % sname(sf.status))


def g_commands(ctx):
    """Section 6.2 and 6.3: every op's refusals, in order; command ids."""
    with ctx.row('R 6.3', '6.3', "id 0 as a session's first command: stale") as r:
        z = ctx.host('first-id')
        z.connect()
        z.send(HEARTBEAT, b'')
        f = z.command(OP_STATE, cid=0, timeout=ctx.t_short)
        r.check(f is not None and f.type == ACK and f.msg.result == STALE,
                'COMMAND STATE id 0 answered %s' % ans(f))
        z.close()
    h = fresh(ctx)
    w = ctx.W
    acks = []

    def cmd(op, **kw):
        cid = kw.get('cid') or h.next_id
        f = h.command(op, **kw)
        if f is None:
            raise Fail('no answer to %s' % OP_NAMES.get(op, 'op %d' % op))
        if f.type == ACK:
            acks.append((cid, op, f.msg))
        return f.msg

    def result_row(req, sec, name, op, want, after=None, **kw):
        with ctx.row(req, sec, name) as r:
            m = cmd(op, **kw)
            r.eq(rname(m.get('result', 0)), want, '%s answered' % OP_NAMES.get(op, 'op %d' % op))
            if after:
                after(r, m)
            return m

    def nothing_begun(r, m):
        s = h.state()
        r.eq(s.program, 0, 'program after the refusal (R 6.2)')

    with ctx.row('R 6.3', '6.3', 'COMMAND id 0 (older than the last, 1): stale') as r:
        f = h.command(OP_STATE, cid=0, timeout=ctx.t_short)
        r.check(f is not None and f.type == ACK and f.msg.result == STALE,
                'COMMAND STATE id 0 answered %s' % ans(f))
        f = h.command(OP_HOLD, cid=0, timeout=ctx.t_short)
        r.check(f is not None and f.type == ACK and f.msg.result == STALE,
                'COMMAND HOLD id 0 answered %s' % ans(f))
    result_row('R 6.1', '6.2', 'HOLD when idle: state', OP_HOLD, 'state')
    result_row('R 6.1', '6.2', 'RESUME when idle: state', OP_RESUME, 'state')
    result_row('R 6.1', '6.2', 'STOP when idle: ok', OP_STOP, 'ok')
    result_row('R 6.1', '6.2', 'CLEAR when idle: ok', OP_CLEAR, 'ok')
    kt = choose_kt(ctx)
    result_row('R 6.1', '6.2', 'BEGIN program 0: program (nothing begun)', OP_BEGIN, 'program',
               nothing_begun, program=0, knot_ticks=kt)
    result_row('R 6.1', '6.2', 'BEGIN knot_ticks 0: range (nothing begun)', OP_BEGIN, 'range',
               nothing_begun, program=new_program(), knot_ticks=0)
    result_row('R 6.1', '6.2', 'BEGIN knot_ticks max+1: range', OP_BEGIN, 'range', nothing_begun,
               program=new_program(), knot_ticks=w.knot_ticks_max + 1)
    if w.knot_ticks_min > 1:
        result_row('R 6.1', '6.2', 'BEGIN knot_ticks min-1: range', OP_BEGIN, 'range',
                   nothing_begun, program=new_program(), knot_ticks=w.knot_ticks_min - 1)
    result_row('R 6.1', '6.2', 'order: BEGIN program 0, knot_ticks 0: program', OP_BEGIN,
               'program', program=0, knot_ticks=0)
    result_row('R 6.1', '6.2', 'START without a program: program', OP_START, 'program',
               program=new_program())
    result_row('R 6.1', '6.2', 'LEASE without a program: program', OP_LEASE, 'program',
               program=new_program(), knot_ticks=100)
    t0 = h.state().turntable_target

    def target_kept(r, m):
        r.eq(h.state().turntable_target, t0, 'turntable_target after the refusal (R 6.2)')
    for v, name in ((float('nan'), 'NaN'), (float('inf'), '+inf'), (float('-inf'), '-inf')):
        result_row('R 6.1', '6.2', 'TURNTABLE %s: value' % name, OP_TURNTABLE, 'value',
                   target_kept, value=v)
    result_row('R 6.1', '6.2', 'TURNTABLE above turntable_max: range', OP_TURNTABLE, 'range',
               target_kept, value=w.turntable_max + 0.1)
    result_row('R 6.1', '6.2', 'TURNTABLE below turntable_min: range', OP_TURNTABLE, 'range',
               target_kept, value=w.turntable_min - 0.1)
    tv = f32(min(w.turntable_max, max(w.turntable_min, t0 + 0.01)))
    if tv == t0:
        tv = f32(t0 - 0.01)

    def target_set(r, m):
        r.eq(h.state().turntable_target, tv, 'turntable_target')
    result_row('R 6.1', '6.2', 'TURNTABLE in range: ok, the target set', OP_TURNTABLE, 'ok',
               target_set, value=tv)
    h.cmd(OP_TURNTABLE, value=t0)
    for op in UNKNOWN_OPS:
        result_row('R 6.1', '6.2', 'unknown op %d: op' % op, op, 'op')
    result_row('R 6.1', '6.2', "op 12 (configure, CONFIG's ACK's op) in a COMMAND: op",
               OP_CONFIGURE, 'op')

    # a program begun
    at = home(ctx, h)
    p1 = new_program()

    def begun_state(r, m):
        s = h.state()
        r.eq((s.program, s.next, s.tail, s.ring), (p1, 0, 0, 0), '(program, next, tail, ring)')
    result_row('R 6.1', '6.2', 'BEGIN: ok; STATE program, next 0, ring 0', OP_BEGIN, 'ok',
               begun_state, program=p1, knot_ticks=kt)
    result_row('R 6.1', '6.2', "BEGIN the current program's id: program", OP_BEGIN, 'program',
               program=p1, knot_ticks=kt)
    result_row('R 6.1', '6.2', 'START another program id: program', OP_START, 'program',
               program=p1 + 1)
    result_row('R 6.1', '6.2', 'START without knots: start', OP_START, 'start', program=p1)
    h.knots(p1, 0, [tuple(at)])
    result_row('R 6.1', '6.2', 'START with one knot: start', OP_START, 'start', program=p1)
    result_row('R 6.1', '6.2', 'LEASE another program id: program', OP_LEASE, 'program',
               program=p1 + 1, knot_ticks=100)
    result_row('R 6.1', '6.2', 'LEASE knot_ticks 0: range', OP_LEASE, 'range', program=p1,
               knot_ticks=0)
    result_row('R 6.1', '6.2', 'LEASE knot_ticks 1001: range', OP_LEASE, 'range', program=p1,
               knot_ticks=1001)
    p2 = new_program()
    h.cmd_ok(OP_BEGIN, program=p2, knot_ticks=kt)
    lo, hi = soft_limits(w)
    tol = w.start_tolerance
    off = list(at)
    off[0] = at[0] + 3 * tol if at[0] + 3 * tol < hi[0] - 0.001 else at[0] - 3 * tol
    ramp = [tuple(off)] * 4
    a = h.knots(p2, 0, ramp)
    with ctx.row('R 6.1', '6.2', 'START 3 x start_tolerance from the measured lengths: start') as r:
        if r.check(a.result == OK, 'KNOTS answered %s' % rname(a.result)):
            m = cmd(OP_START, program=p2)
            r.eq(rname(m.result), 'start', 'START answered')
            r.check(not h.state().status & ST_RUNNING, 'running after a refused START')
    # running
    p3 = new_program()
    h.cmd_ok(OP_BEGIN, program=p3, knot_ticks=kt)
    send_all_knots(h, p3, [tuple(at)] * 256)
    with ctx.row('R 6.1', '6.2', 'START at the measured lengths: ok, running') as r:
        m = cmd(OP_START, program=p3)
        r.eq(rname(m.result), 'ok', 'START')
        r.check(m.status & ST_RUNNING, 'ACK status %s without running' % sname(m.status))
    result_row('R 6.1', '6.2', 'CLEAR while running: state', OP_CLEAR, 'state')
    result_row('R 6.1', '6.2', 'BEGIN while running: state', OP_BEGIN, 'state',
               program=new_program(), knot_ticks=kt)
    result_row('R 6.1', '6.2', 'START while running: state', OP_START, 'state', program=p3)
    result_row('R 6.1', '6.2', 'RESUME while running, not holding: state', OP_RESUME, 'state')
    result_row('R 6.1', '6.2', 'RELEASE while running: state', OP_RELEASE, 'state')

    def holding(r, m):
        r.check(m.status & ST_HOLDING, 'ACK status %s without holding' % sname(m.status))
    result_row('R 6.1', '6.2', 'HOLD while running: ok, holding', OP_HOLD, 'ok', holding)
    result_row('R 6.1', '6.2', 'HOLD while holding: ok', OP_HOLD, 'ok')

    def resumed(r, m):
        r.check(not m.status & ST_HOLDING, 'ACK status %s still holding' % sname(m.status))
    result_row('R 6.1', '6.2', 'RESUME while holding: ok', OP_RESUME, 'ok', resumed)

    def stopping(r, m):
        r.check(m.status & ST_STOPPING, 'ACK status %s without stopping' % sname(m.status))
    result_row('R 6.1', '6.2', 'STOP while running: ok, stopping', OP_STOP, 'ok', stopping)
    result_row('R 6.1', '6.2', 'HOLD while stopping: state', OP_HOLD, 'state')
    result_row('R 6.1', '6.2', 'RESUME while stopping: state', OP_RESUME, 'state')
    with ctx.row('', '6.2', 'STOP: decelerates, then the program discarded') as r:
        s = wait_rest(ctx, h)
        if r.check(s is not None, 'still running %s s of DCU time after STOP' % 2.0):
            r.eq(s.program, 0, 'program')
            r.check(not s.status & (ST_STOPPING | ST_FAULT), 'status %s' % sname(s.status))
    # ESTOP and the fault refusals
    p4 = new_program()
    h.cmd_ok(OP_BEGIN, program=p4, knot_ticks=kt)

    def estopped(r, m):
        r.check(m.status & ST_ESTOP and m.status & ST_FAULT, 'ACK status %s without estop, fault'
                % sname(m.status))
        r.eq(h.state().program, 0, 'program after ESTOP')
    result_row('R 6.1', '6.2', 'ESTOP: ok; estop and fault latched; program discarded', OP_ESTOP,
               'ok', estopped)
    result_row('R 6.1', '6.2', 'BEGIN with a fault latched: fault', OP_BEGIN, 'fault',
               program=new_program(), knot_ticks=kt)
    result_row('R 6.1', '6.2', 'order: BEGIN program 0 with a fault: fault', OP_BEGIN, 'fault',
               program=0, knot_ticks=0)
    result_row('R 6.1', '6.2', 'START with a fault latched: fault', OP_START, 'fault', program=p4)
    result_row('R 6.1', '6.2', 'TURNTABLE with a fault latched: fault', OP_TURNTABLE, 'fault',
               value=t0)
    result_row('R 6.1', '6.2', 'order: TURNTABLE NaN with a fault: value', OP_TURNTABLE, 'value',
               value=float('nan'))
    result_row('R 6.1', '6.2', 'order: TURNTABLE out of range with a fault: range', OP_TURNTABLE,
               'range', value=w.turntable_max + 1)
    result_row('R 6.1', '6.2', 'LEASE with a fault latched: fault', OP_LEASE, 'fault',
               program=p4, knot_ticks=100)

    def cleared(r, m):
        r.check(not m.status & (ST_FAULT | ST_ESTOP), 'ACK status %s' % sname(m.status))
        s = h.state()
        r.check(not s.status & (ST_FAULT | ST_ESTOP), 'STATE status %s' % sname(s.status))
    result_row('R 6.1', '6.2', 'CLEAR: ok, the latch cleared', OP_CLEAR, 'ok', cleared)

    # command ids (R 6.3)
    p5 = new_program()
    with ctx.row('R 6.3', '6.3', 'a retransmission (same bytes): same answer, applied once') as r:
        cid = h.next_id
        h.next_id += 1
        pl = command_payload(cid, OP_BEGIN, kt, p5)
        h.send(COMMAND, pl)
        a1 = h.answer(cid)
        r.check(a1 is not None and a1.msg.result == OK, 'BEGIN answered %s' % ans(a1))
        h.knots(p5, 0, [tuple(at)] * 3)
        h.send(COMMAND, pl)
        a2 = h.answer(cid)
        if r.check(a2 is not None, 'the retransmission not answered'):
            r.eq((a2.type, a2.msg.id, a2.msg.op, rname(a2.msg.result)),
                 (ACK, cid, OP_BEGIN, 'ok'), '(type, id, op, result)')
        s = h.state()
        r.eq((s.program, s.next), (p5, 3), '(program, next): BEGIN applied again would empty it')
    with ctx.row('R 6.3', '6.3', 'STATE retransmitted: answered afresh') as r:
        cid = h.next_id
        h.next_id += 1
        pl = command_payload(cid, OP_STATE)
        h.send(COMMAND, pl)
        a1 = h.answer(cid)
        ctx.pump.drain(ctx.ticks(2 * ctx.tt + 2))
        h.send(COMMAND, pl)
        a2 = h.answer(cid)
        if r.check(a1 is not None and a2 is not None, 'not answered'):
            r.eq(a2.type, STATE, 'the answer\'s type')
            if a2.type == STATE and a1.type == STATE:
                r.check(a2.msg.tick > a1.msg.tick, 'the same tick %d again: not afresh'
                        % a2.msg.tick)
    with ctx.row('R 6.3', '6.3', 'an older id: stale (an ACK, whatever the op)') as r:
        old = h.next_id - 2
        for op in (OP_STATE, OP_HOLD, OP_ESTOP):
            f = h.command(op, cid=old)
            if r.check(f is not None, '%s with an older id not answered' % OP_NAMES[op]):
                r.eq((f.type, f.msg.get('op'), rname(f.msg.get('result', 0))),
                     (ACK, op, 'stale'), '(type, op, result)')
        r.check(not h.state().status & ST_ESTOP, 'an old ESTOP applied')
    with ctx.row('R 6.3', '6.3', "a STATE's id reused for ESTOP: stale, not applied") as r:
        cid = h.next_id
        h.command(OP_STATE)
        f = h.command(OP_ESTOP, cid=cid)
        if r.check(f is not None, 'not answered'):
            r.eq((f.type, rname(f.msg.get('result', 0))), (ACK, 'stale'), '(type, result)')
        s = h.state()
        r.check(not s.status & (ST_ESTOP | ST_FAULT), 'status %s: applied' % sname(s.status))
    with ctx.row('R 6.3', '6.3', 'the last id, TURNTABLE with another value: stale') as r:
        cid = h.next_id
        f1 = h.command(OP_TURNTABLE, value=t0)
        f2 = h.command(OP_TURNTABLE, value=tv, cid=cid)
        r.check(f1 is not None and f1.msg.result == OK, 'TURNTABLE answered %s' % ans(f1))
        if r.check(f2 is not None, 'not answered'):
            r.eq(rname(f2.msg.result), 'stale', 'result')
        r.eq(h.state().turntable_target, t0, 'turntable_target')
    with ctx.row('R 6.3', '6.3', 'TURNTABLE NaN sent again (the same bytes): value again') as r:
        cid = h.next_id
        f1 = h.command(OP_TURNTABLE, value=float('nan'))
        f2 = h.command(OP_TURNTABLE, value=float('nan'), cid=cid)
        if r.check(f1 is not None and f2 is not None, 'not answered'):
            r.eq((rname(f1.msg.result), rname(f2.msg.result)), ('value', 'value'),
                 'results (the first, the retransmission)')
    with ctx.row('R 6.3', '6.3', 'the last id, only the reserved byte changed: a retransmission') as r:
        p6 = new_program()
        cid = h.next_id
        f1 = h.command(OP_BEGIN, program=p6, knot_ticks=kt)
        h.knots(p6, 0, [tuple(at)] * 3)
        f2 = h.command(OP_BEGIN, program=p6, knot_ticks=kt, cid=cid, reserved=0x5A)
        if r.check(f1 is not None and f2 is not None, 'not answered'):
            r.eq((rname(f1.msg.result), rname(f2.msg.result)), ('ok', 'ok'),
                 'results (the first, the one with the reserved byte changed)')
        s = h.state()
        r.eq((s.program, s.next), (p6, 3), '(program, next): BEGIN applied again would empty it')
    with ctx.row('R 6.3', '6.3', 'an id ahead by 10: a new command') as r:
        h.next_id += 9
        f = h.command(OP_STATE)
        r.check(f is not None and f.type == STATE, 'answered %s' % ans(f))
    with ctx.row('R 0.2', '0', 'fields an op does not use, the reserved byte: ignored') as r:
        f = h.command(OP_STATE, knot_ticks=999, program=0xDEADBEEF, value=float('nan'),
                    reserved=0xFF)
        r.check(f is not None and f.type == STATE, 'STATE with unused fields set: %s' % ans(f))
        f = h.command(OP_CLEAR, knot_ticks=0, program=77, value=float('inf'), reserved=0x80)
        r.check(f is not None and f.type == ACK and f.msg.result == OK,
                'CLEAR with unused fields set: %s' % ans(f))
        f = h.command(OP_HOLD, value=float('nan'))
        r.check(f is not None and f.type == ACK and f.msg.result == RSTATE,
                'HOLD (idle) with value NaN: %s' % ans(f))
    with ctx.row('R 0.1', '5.2', 'ACKs: id and op echoed, reserved 0, tick not going back') as r:
        last = 0
        for cid, op, m in acks:
            r.eq((m.id, m.op), (cid, op), 'ACK (id, op)')
            r.eq(m.reserved, 0, 'ACK reserved')
            r.eq(m.status & ~ST_DEFINED, 0, 'undefined status bits')
            r.check(m.tick >= last, 'ACK tick %d after %d' % (m.tick, last))
            last = max(last, m.tick)
    with ctx.row('', '9', 'command id 2^32 - 1 (the last of a session) a new command') as r:
        f = h.command(OP_STATE, cid=0xFFFFFFFF)
        r.check(f is not None and f.type == STATE, 'answered %s' % ans(f))
        f = h.command(OP_STATE, cid=0xFFFFFFFF)
        r.check(f is not None and f.type == STATE, 'sent again: answered %s' % ans(f))
    with ctx.row('R 6.3', '6.3', 'id 0 after id 2^32 - 1: an older id, stale') as r:
        f = h.command(OP_STATE, cid=0, timeout=ctx.t_short)
        r.check(f is not None and f.type == ACK and f.msg.result == STALE,
                'answered %s' % ans(f))


def g_knots(ctx):
    """Section 6.4: KNOTS answered whole or not at all, each refusal in its order."""
    h = fresh(ctx)
    w = ctx.W
    kt = choose_kt(ctx)
    at = home(ctx, h)
    lo, hi = soft_limits(w)
    vmax = seg_max(ctx, kt)
    A = tuple(at)

    def moved(link, dx, base=A):
        k = list(base)
        k[link] = f32(k[link] + dx)
        return tuple(k)

    with ctx.row('R 6.4', '6.4', 'KNOTS without a program: program') as r:
        a = h.knots(new_program(), 0, [A])
        r.eq(rname(a.result), 'program', 'result')
    p = new_program()
    h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
    with ctx.row('R 6.4', '6.4', 'KNOTS of another program: program') as r:
        a = h.knots(p + 1, 0, [A])
        r.eq(rname(a.result), 'program', 'result')
        r.eq(a.program, p + 1, "KNOTS_ACK's program (the frame's)")
    with ctx.row('R 6.4', '6.4', 'KNOTS 0..7: ok; next 8, free = ring - 8, epoch 0') as r:
        a = h.knots(p, 0, [A] * 8)
        r.eq((rname(a.result), a.program, a.next, a.tail, a.epoch), ('ok', p, 8, 0, 0),
             '(result, program, next, tail, epoch)')
        r.eq(a.free, w.ring - 8, 'free')
        s = h.state()
        r.eq((s.next, s.tail, s.ring), (8, 0, 8), 'STATE (next, tail, ring)')
    with ctx.row('', '9', 'a KNOTS frame of 32 knots (560 bytes, the largest frame): ok') as r:
        q = new_program()
        h.cmd_ok(OP_BEGIN, program=q, knot_ticks=kt)
        a = h.knots(q, 0, [A] * 32)
        r.eq((rname(a.result), a.next), ('ok', 32), '(result, next)')
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        h.knots(p, 0, [A] * 8)
    with ctx.row('R 6.4', '6.4', 'first beyond next (9): gap, next unchanged') as r:
        a = h.knots(p, 9, [A])
        r.eq((rname(a.result), a.next), ('gap', 8), '(result, next)')
    with ctx.row('R 6.4', '6.4', 'all knots held (0..7 again): ok, nothing taken') as r:
        a = h.knots(p, 0, [A] * 8)
        r.eq((rname(a.result), a.next), ('ok', 8), '(result, next)')
    with ctx.row('R 6.4', '6.4', 'overlapping (6..10): ok, the held ones skipped, next 11') as r:
        a = h.knots(p, 6, [A] * 5)
        r.eq((rname(a.result), a.next), ('ok', 11), '(result, next)')
    n = 11
    for name, knot, want in (('NaN (link 1)', (float('nan'),) + A[1:], 'value'),
                             ('+inf (link 3)', A[:2] + (float('inf'),) + A[3:], 'value'),
                             ('above the soft limit (link 2)', moved(1, hi[1] + 0.001 - A[1]),
                              'limits'),
                             ('below the soft limit (link 4)', moved(3, lo[3] - 0.001 - A[3]),
                              'limits')):
        with ctx.row('R 6.4', '6.4', 'a knot %s: %s, nothing taken' % (name, want)) as r:
            a = h.knots(p, n, [A, A, knot, A])
            r.eq((rname(a.result), a.next), (want, n), '(result, next)')
    with ctx.row('R 6.4', '6.4', 'a segment at 1.05 x v_limit (link 1): speed') as r:
        a = h.knots(p, n, [moved(0, 1.05 * vmax)])
        r.eq((rname(a.result), a.next), ('speed', n), '(result, next)')
    with ctx.row('R 6.4', '6.4', 'a segment at 1.05 x v_limit inside a frame (link 3, -): speed') as r:
        a = h.knots(p, n, [A, A, moved(2, -1.05 * vmax), A])
        r.eq((rname(a.result), a.next), ('speed', n), '(result, next)')
    with ctx.row('R 6.4', '6.4', 'segments at 0.999 x v_limit (each link): ok') as r:
        ks = []
        cur = list(A)
        for link in range(4):
            cur = list(cur)
            d = 0.999 * vmax
            cur[link] = f32(cur[link] + (d if cur[link] + d < hi[link] else -d))
            ks.append(tuple(cur))
        back = []
        for k in reversed(ks[:-1]):
            back.append(k)
        back.append(A)
        a = h.knots(p, n, ks + back)
        r.eq((rname(a.result), a.next), ('ok', n + len(ks) + len(back)), '(result, next)')
        n = a.next if a.result == OK else n
    with ctx.row('R 6.4', '6.4', 'order: the first knot and link that fails gives the result') as r:
        a = h.knots(p, n, [moved(0, hi[0] + 0.01 - A[0]), (float('nan'),) * 4])
        r.eq(rname(a.result), 'limits', 'knot 0 limits, knot 1 NaN')
        a = h.knots(p, n, [moved(0, 1.05 * vmax)[:1] + (float('nan'),) + A[2:]])
        r.eq(rname(a.result), 'speed', 'link 1 speed, link 2 NaN')
        a = h.knots(p, n, [(float('nan'),) + moved(1, hi[1] + 0.01 - A[1])[1:]])
        r.eq(rname(a.result), 'value', 'link 1 NaN, link 2 limits')
        s = h.state()
        r.eq(s.next, n, 'STATE next')
    with ctx.row('R 6.4', '6.4', 'stale epoch (epoch 1 and 255, not splices): stale') as r:
        a = h.knots(p, n, [A], flags=1 << 8)
        r.eq((rname(a.result), a.next), ('stale', n), '(result, next)')
        a = h.knots(p, n, [A], flags=255 << 8)
        r.eq((rname(a.result), a.next), ('stale', n), '(result, next)')
    def f32_up(x):
        """The least f32 >= x."""
        y = f32(x)
        if y < x:
            y = struct.unpack('<f', struct.pack('<I', struct.unpack('<I', struct.pack('<f', y))[0]
                                                + (1 if y > 0 else -1)))[0]
        return y

    def f32_down(x):
        """The greatest f32 <= x."""
        y = f32(x)
        if y > x:
            y = struct.unpack('<f', struct.pack('<I', struct.unpack('<I', struct.pack('<f', y))[0]
                                                - (1 if y > 0 else -1)))[0]
        return y

    def ulp_below(y):
        return struct.unpack('<f', struct.pack('<I', struct.unpack('<I', struct.pack('<f', y))[0]
                                               - 1))[0]

    def ulp_above(y):
        return struct.unpack('<f', struct.pack('<I', struct.unpack('<I', struct.pack('<f', y))[0]
                                               + 1))[0]
    with ctx.row('R 6.4', '6.4', 'the soft limits, bounds included; one f32 step beyond: limits') as r:
        for link in range(4):
            exact_lo = float(w.l_min[link]) + float(w.soft_margin)
            exact_hi = float(w.l_max[link]) - float(w.soft_margin)
            for x, want in ((f32_up(exact_lo), 'ok'), (ulp_below(f32_down(exact_lo)), 'limits'),
                            (f32_down(exact_hi), 'ok'), (ulp_above(f32_up(exact_hi)), 'limits')):
                q = new_program()
                h.cmd_ok(OP_BEGIN, program=q, knot_ticks=kt)
                k = list(A)
                k[link] = x
                a = h.knots(q, 0, [tuple(k)])
                r.eq(rname(a.result), want, 'knot 0 with link %d at %.9g' % (link + 1, x))
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        send_all_knots(h, p, [A] * n)
    with ctx.row('R 6.4', '6.4', "a program's first knot is checked for the limits only") as r:
        q = new_program()
        h.cmd_ok(OP_BEGIN, program=q, knot_ticks=kt)
        a = h.knots(q, 0, [moved(0, lo[0] + 0.0005 - A[0])])
        r.eq(rname(a.result), 'ok', 'knot 0 at 0.5 mm inside the soft limit (far from measured)')
        q2 = new_program()
        h.cmd_ok(OP_BEGIN, program=q2, knot_ticks=kt)
        a = h.knots(q2, 0, [moved(0, lo[0] - 0.0005 - A[0])])
        r.eq(rname(a.result), 'limits', 'knot 0 at 0.5 mm outside the soft limit')
    if not ctx.args.skip_slow:
        with ctx.row('R 6.4', '6.4', 'the ring: 512 knots ok, the 513th full; held ones ok') as r:
            q = new_program()
            h.cmd_ok(OP_BEGIN, program=q, knot_ticks=kt)
            acks = send_all_knots(h, q, [A] * w.ring)
            r.eq((acks[-1].next, acks[-1].free), (w.ring, 0), 'the last KNOTS_ACK (next, free)')
            a = h.knots(q, w.ring, [A])
            r.eq((rname(a.result), a.next), ('full', w.ring), '(result, next) of knot 512')
            a = h.knots(q, w.ring - 4, [A] * 4)
            r.eq(rname(a.result), 'ok', 'knots 508..511 again (held)')
            s = h.state()
            r.eq((s.next, s.ring), (w.ring, w.ring), 'STATE (next, ring)')
    g_busy(ctx, h, kt, A)
    g_splices(ctx, h, kt, A)


def g_busy(ctx, h, kt, A):
    """R 9.1: the request queue of 8."""
    # The queue fills only if the frames arrive faster than the DCU takes them (one a tick). On
    # a byte stream the line spreads them out, so each burst goes behind a KNOTS frame of 32
    # knots: the DCU checks its knots one a tick (some 36 ticks) and the frames behind it wait
    # (section 6.4, Timing). Whether that frame still counts among the 8 (and the 4 KNOTS) while
    # its knots are checked is not said: either is taken.
    big = [A] * 32

    def burst(p, n_knots, n_cmds):
        """KNOTS of 32 knots (0..31), then n_knots one-knot KNOTS (32, 33, ...), then n_cmds
        COMMAND STATEs, back to back. Returns (the small frames' KNOTS_ACKs, the big one's,
        {cid: answer})."""
        h.knots(p, 0, big, wait=False)
        for i in range(n_knots):
            h.knots(p, 32 + i, [A], wait=False)
        cids = [h.command(OP_STATE, wait=False) for _ in range(n_cmds)]
        kacks = []
        for _ in range(n_knots + 1):
            a = h.knots_ack()
            if a is None:
                break
            kacks.append(a)
        answers = {cid: h.answer(cid) for cid in cids}
        first = [a for a in kacks if a.result == OK and a.next == 32]
        rest = list(kacks)
        if first:
            rest.remove(first[0])
        return rest, (first[0] if first else None), answers

    def knots_taken(r, kacks, n_sent, allowed):
        busy = [a for a in kacks if a.result == BUSY]
        oks = sorted(a.next for a in kacks if a.result == OK)
        results = sorted(rname(a.result) for a in kacks)
        r.eq(len(kacks), n_sent, 'KNOTS_ACKs of the one-knot frames')
        r.check(all(a.result in (OK, BUSY) for a in kacks), 'results %s' % results)
        r.check(oks == list(range(33, 33 + len(oks))), 'the frames taken (next %s): not the first'
                % oks)
        r.check(len(oks) in allowed, '%d one-knot KNOTS frames taken behind the 32-knot one, '
                'expected %s: %s' % (len(oks), ' or '.join(map(str, allowed)), results))
        r.check(all((a.next, a.tail, a.free) == (0, 0, 0) for a in busy),
                'a busy KNOTS_ACK with next, tail, free not 0')
        return busy, len(oks)

    with ctx.row('R 9.1', '9', 'a 32-knot frame, 11 KNOTS behind it: 3 or 4 taken, the rest busy') as r:
        p = new_program()
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        s0 = h.state()
        kacks, first, _ = burst(p, 11, 0)
        s1 = h.state()
        r.check(first is not None, 'the 32-knot frame not answered ok')
        busy, taken = knots_taken(r, kacks, 11, (3, 4))
        r.errors += counter_errors(s0, s1, busy=len(busy))
        r.eq(s1.next, 32 + taken, 'STATE next (nothing of a busy frame taken)')
    with ctx.row('R 9.1', '9', 'a 32-knot frame, 6 KNOTS, 4 COMMANDs: 3-4 KNOTS, the 4 taken') as r:
        p = new_program()
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        s0 = h.state()
        kacks, first, answers = burst(p, 6, 4)
        s1 = h.state()
        r.check(all(f is not None and f.type == STATE for f in answers.values()),
                'the 4 COMMANDs behind the KNOTS frames: %s' % ans(list(answers.values())))
        busy, _ = knots_taken(r, kacks, 6, (3, 4))
        r.errors += counter_errors(s0, s1, busy=len(busy))
    with ctx.row('R 9.1', '9', 'a 32-knot frame, 12 COMMANDs: 7 or 8 taken, busy ids not taken') as r:
        p = new_program()
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        s0 = h.state()
        _, first, answers = burst(p, 0, 12)
        cids = sorted(answers)
        r.check(all(f is not None for f in answers.values()), 'not all answered')
        busy = [c for c in cids if answers[c] is not None and answers[c].type == ACK
                and answers[c].msg.result == BUSY]
        taken = [c for c in cids if answers[c] is not None and answers[c].type == STATE]
        r.check(taken == cids[:len(taken)] and len(taken) in (7, 8),
                '%d COMMANDs taken (%s), expected the first 7 or 8' % (len(taken), taken))
        later = [c for c in busy if not taken or c > max(taken)]
        if later:
            c = min(later)
            h.send(COMMAND, command_payload(c, OP_STATE))
            f = h.answer(c)
            r.check(f is not None and f.type == STATE,
                    'id %d sent again after busy: %s (the id must not have been taken)'
                    % (c, ans(f)))
            h.next_id = max(cids) + 1
        s1 = h.state()
        r.errors += counter_errors(s0, s1, busy=len(busy))
    if ctx.kind == 'udp':           # datagrams arrive at once: the queue without a 32-knot frame
        with ctx.row('R 9.1', '9', '12 one-knot KNOTS at once (UDP): 4 taken (+1 a tick), busy') as r:
            p = new_program()
            h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
            s0 = h.state()
            t0 = time.monotonic()
            for i in range(12):
                h.knots(p, i, [A], wait=False)
            slack = int(math.ceil((time.monotonic() - t0) * ctx.rate * ctx.speed)) + 1
            kacks = [h.knots_ack() for _ in range(12)]
            s1 = h.state()
            kacks = [a for a in kacks if a is not None]
            oks = sorted(a.next for a in kacks if a.result == OK)
            busy = [a for a in kacks if a.result == BUSY]
            r.eq(len(kacks), 12, 'KNOTS_ACKs')
            r.check(oks == list(range(1, len(oks) + 1)) and 4 <= len(oks) <= 4 + slack,
                    'taken (next %s), expected the first 4 (+%d)' % (oks, slack))
            r.errors += counter_errors(s0, s1, busy=len(busy))


def g_splices(ctx, h, kt, A):
    """Section 6.5 on a program begun (its clock at knot 0)."""
    p = new_program()
    h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
    send_all_knots(h, p, [A] * 64)
    vmax = seg_max(ctx, kt)
    B = (f32(A[0] + 0.5 * vmax),) + A[1:]
    with ctx.row('R 6.6', '6.5', 'a splice of epoch 1 at knot 10: ok, next 15, epoch 1') as r:
        a = h.knots(p, 10, [B] * 5, flags=FLAG_SPLICE | (1 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('ok', 15, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'the same splice again: ok, nothing changed') as r:
        a = h.knots(p, 10, [B] * 5, flags=FLAG_SPLICE | (1 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('ok', 15, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'after it: knots of epoch 0 stale, of epoch 1 ok') as r:
        a = h.knots(p, 15, [B])
        r.eq((rname(a.result), a.next), ('stale', 15), 'epoch 0: (result, next)')
        a = h.knots(p, 15, [B], flags=1 << 8)
        r.eq((rname(a.result), a.next), ('ok', 16), 'epoch 1: (result, next)')
    with ctx.row('R 6.6', '6.5', 'a splice of epoch 3 (not the next): stale') as r:
        a = h.knots(p, 12, [B], flags=FLAG_SPLICE | (3 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('stale', 16, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'a splice at knot 1 (below the clock\'s + 2): late') as r:
        a = h.knots(p, 1, [A], flags=FLAG_SPLICE | (2 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('late', 16, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'a splice beyond next: gap') as r:
        a = h.knots(p, 40, [A], flags=FLAG_SPLICE | (2 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('gap', 16, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'a splice too fast from the knot before first: speed') as r:
        a = h.knots(p, 8, [(f32(A[0] + 1.05 * vmax),) + A[1:]], flags=FLAG_SPLICE | (2 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('speed', 16, 1), '(result, next, epoch)')
    with ctx.row('R 6.6', '6.5', 'order: the last epoch again, then a stale one, beat gap and late') as r:
        a = h.knots(p, 40, [B], flags=FLAG_SPLICE | (1 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('ok', 16, 1), 'epoch 1 again, first beyond next')
        a = h.knots(p, 40, [B], flags=FLAG_SPLICE | (5 << 8))
        r.eq((rname(a.result), a.next), ('stale', 16), 'epoch 5, first beyond next')
        a = h.knots(p, 1, [A], flags=FLAG_SPLICE | (5 << 8))
        r.eq((rname(a.result), a.next), ('stale', 16), 'epoch 5, first below the clock + 2')
        a = h.knots(p + 1, 10, [A], flags=FLAG_SPLICE | (2 << 8))
        r.eq(rname(a.result), 'program', 'another program (step 1 first)')
    with ctx.row('R 6.6', '6.5', 'epoch 2 splice after the refusals: ok, next = first + count') as r:
        a = h.knots(p, 5, [A] * 3, flags=FLAG_SPLICE | (2 << 8))
        r.eq((rname(a.result), a.next, a.epoch), ('ok', 8, 2), '(result, next, epoch)')
        s = h.state()
        r.eq(s.next, 8, 'STATE next')


def plan_move(ctx, at, n, kt):
    """Out and back along a cosine: every link moves D (towards the middle of its range) and
    returns, at most 0.3 x v_limit. The last knot ends the move."""
    w = ctx.W
    lo, hi = soft_limits(w)
    tm = n * kt / ctx.rate
    d = min(0.005, 0.3 * w.v_limit * tm / math.pi)
    sign = [1.0 if at[i] + d + 0.001 < hi[i] else -1.0 for i in range(4)]
    for i in range(4):
        if not lo[i] + 0.001 < at[i] + sign[i] * d < hi[i] - 0.001:
            raise Fail('no room for a move of %.1f mm on link %d' % (d * 1e3, i + 1))
    knots = []
    for k in range(n):
        u = (1 - math.cos(2 * math.pi * k / (n - 1))) / 2
        knots.append(tuple(f32(at[i] + sign[i] * d * u) for i in range(4)))
    knots[-1] = tuple(at)
    return knots, d


def g_program(ctx):
    """Section 6.4 and 8: a whole move, the ring kept full (R 6.5), HOLD, RESUME, done."""
    h = fresh(ctx)
    w = ctx.W
    kt = choose_kt(ctx)
    at = home(ctx, h)
    s_first = h.state()
    moves0 = s_first.moves
    ring = w.ring
    n = ring + 128              # beyond the ring: R 6.5's refills
    knots, dist = plan_move(ctx, at, n, kt)
    p = new_program()
    h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
    first_fill = min(n, ring)
    acks = send_all_knots(h, p, knots, upto=first_fill, flags_last=FLAG_END)
    with ctx.row('R 6.4', '5.2', 'KNOTS_ACK while filling: program, next, tail 0, free') as r:
        nexts = sorted(a.next for a in acks)
        r.eq(nexts, [min(first_fill, 32 * (i + 1)) for i in range((first_fill + 31) // 32)],
             'the nexts')
        for a in acks:
            r.eq((a.program, a.tail, a.epoch), (p, 0, 0), 'KNOTS_ACK (program, tail, epoch)')
            r.eq(a.free, ring - (a.next - a.tail), 'KNOTS_ACK free (next %d)' % a.next)
    with ctx.row('', '5.4', 'STATE after the fill: program, next, tail 0, ring') as r:
        s = h.state()
        r.eq((s.program, s.next, s.tail, s.ring, s.clock), (p, first_fill, 0, first_fill, 0),
             '(program, next, tail, ring, clock)')
    start = h.cmd(OP_START, program=p)
    with ctx.row('R 6.1', '6.2', 'START at the measured lengths: ok, running') as r:
        r.eq(rname(start.result), 'ok', 'START')
        r.check(start.status & ST_RUNNING, 'ACK status %s' % sname(start.status))
    if start.result != OK:
        raise Fail('the move cannot be run')
    T0, q0 = start.tick, start.telemetry_seq
    sent = first_fill
    unconfirmed = 0
    tail = 0
    bad_acks = []
    hold = {}
    seen = 0
    done_msg = None
    budget = ctx.ticks(3 * n * kt + 2 * ctx.rate) + 2.0
    deadline = time.monotonic() + budget
    state = 'run'
    t_hold = None
    while time.monotonic() < deadline:
        while seen < len(h.telemetry):
            m = h.telemetry[seen].msg
            seen += 1
            if m.seq > q0 and m.program == p:
                tail = max(tail, m.clock // (65536 * kt))
            if m.status & ST_DONE and m.seq > q0:
                done_msg = m
        if done_msg:
            break
        while sent < n and sent < tail + ring and unconfirmed < 4:
            upto = min(n, sent + 32, tail + ring)
            chunk = knots[sent:upto]
            h.knots(p, sent, chunk, FLAG_END if upto == n else 0, wait=False)
            sent = upto
            unconfirmed += 1
        a = h.expect(lambda f: f.type == KNOTS_ACK, 0.0)
        while a is not None:
            unconfirmed -= 1
            if a.msg.result != OK:
                bad_acks.append(a.msg)
                if a.msg.result in (GAP, FULL):
                    sent = min(sent, a.msg.next)
            else:
                tail = max(tail, a.msg.tail)
            a = h.expect(lambda f: f.type == KNOTS_ACK, 0.0)
        if state == 'run' and tail >= n // 4:
            hold['ack'] = h.cmd(OP_HOLD)
            state = 'holding'
            t_hold = time.monotonic()
        elif state == 'holding' and time.monotonic() > t_hold + ctx.dcu_s(0.35):
            hold['s1'] = h.state()
            ctx.pump.drain(ctx.ticks(3 * ctx.tt))
            hold['s2'] = h.state()
            hold['resume'] = h.cmd(OP_RESUME)
            state = 'resumed'
        ctx.pump.poll(ctx.ticks(ctx.tt) / 2)
    with ctx.row('R 6.1', '6.2', 'HOLD in the move: ok, holding; the clock stands') as r:
        if r.check('s2' in hold, 'no HOLD made (the clock never reached a quarter)'):
            r.eq(rname(hold['ack'].result), 'ok', 'HOLD')
            r.check(hold['s1'].status & ST_HOLDING and hold['s1'].status & ST_RUNNING,
                    'status %s 0.35 s after HOLD' % sname(hold['s1'].status))
            r.eq(hold['s2'].clock, hold['s1'].clock, 'the clock %d ticks later'
                 % (hold['s2'].tick - hold['s1'].tick))
            r.eq(hold['s2'].tail, hold['s1'].tail, 'tail')
    with ctx.row('R 6.1', '6.2', 'RESUME: ok, the clock goes on') as r:
        if r.check('resume' in hold, 'no RESUME made'):
            r.eq(rname(hold['resume'].result), 'ok', 'RESUME')
            later = [t.msg for t in h.telemetry if t.msg.tick > hold['resume'].tick]
            r.check(any(m.clock > hold['s2'].clock for m in later), 'the clock stands after RESUME')
    with ctx.row('R 6.5', '6.4', 'the ring kept full from tail + ring: no gap, full, starved') as r:
        r.check(not bad_acks, 'KNOTS answered %s' % [rname(a.result) for a in bad_acks[:4]])
        r.eq(sent, n, 'knots sent')
        move = [t.msg for t in h.telemetry if q0 < t.msg.seq and t.msg.program == p]
        starved = [m for m in move if m.status & ST_STARVED]
        r.check(not starved, 'starved at sample %d' % (starved[0].seq if starved else 0))
        r.check(n > ring, '(the move fits the ring: --skip-slow)')
    with ctx.row('', '6.4', 'the move reaches done, moves + 1') as r:
        if r.check(done_msg is not None, 'not done within %.1f s' % budget):
            r.eq(done_msg.moves, moves0 + 1, 'moves')
        s = h.state()
        r.check(s.status & ST_DONE and not s.status & (ST_RUNNING | FAULTY),
                'STATE status %s' % sname(s.status))
        r.eq((s.program, s.tail, s.clock), (p, n - 1, (n - 1) * kt * 65536),
             '(program, tail, clock) at the end')
        r.eq(s.moves, moves0 + 1, 'STATE moves')
    with ctx.row('', '6.4', 'at the end every link within 1 mm of the last knot') as r:
        ctx.pump.drain(ctx.ticks(60))
        s = h.state()
        err = max(abs(s.measured_mean[i] - knots[-1][i]) for i in range(4))
        r.check(err <= 0.0015, 'measured_mean %.2f mm from the end' % (err * 1e3))
    move = [t.msg for t in h.telemetry if t.msg.seq > q0 and t.msg.tick <= (done_msg or s).tick]
    with ctx.row('', '8', "the move's samples at START's tick + k x telemetry_ticks") as r:
        r.check(move, 'no samples')
        if move:
            r.eq(move[0].seq, q0 + 1, "the move's first sample (START's number + 1)")
        for m in move:
            if m.tick - T0 != (m.seq - q0) * ctx.tt:
                r.fail('sample %d at tick %d: START at %d + %d x %d expected' %
                       (m.seq, m.tick, T0, m.seq - q0, ctx.tt))
                break
    with ctx.row('', '6.4', 'the reference: the knots interpolated linearly at the clock') as r:
        worst = (0.0, None)
        for m in move:
            x = m.clock / (65536.0 * kt)
            i = min(int(x), n - 1)
            u = x - i
            for j in range(4):
                nxt = knots[min(i + 1, n - 1)][j]
                want = knots[i][j] + u * (nxt - knots[i][j])
                e = abs(m.reference[j] - want)
                if e > worst[0]:
                    worst = (e, m.seq)
        r.check(worst[0] <= 2e-6, 'reference %.3g m off the interpolated knots at sample %s'
                % worst)
        far = max((abs(m.reference[0] - at[0]) for m in move), default=0.0)
        r.check(far >= 0.9 * dist, 'the reference went %.2f mm out of %.2f' % (far * 1e3,
                                                                             dist * 1e3))
    with ctx.row('', '8', 'TELEMETRY in the move: clock, kappa, reference, duty sane') as r:
        lo, hi = soft_limits(w)
        last = 0
        for m in move:
            if m.clock < last:
                r.fail('the clock went back at sample %d' % m.seq)
            last = m.clock
            if m.clock > (m.tick - T0) * 65536:
                r.fail('clock %d beyond 65536 a tick since START at sample %d' % (m.clock, m.seq))
            if not 0.0 <= m.kappa <= 1.0:
                r.fail('kappa %r at sample %d' % (m.kappa, m.seq))
            for i in range(4):
                if not (math.isfinite(m.reference[i]) and lo[i] - 1e-6 <= m.reference[i]
                        <= hi[i] + 1e-6):
                    r.fail('reference %r outside the soft limits at %d' % (m.reference[i], m.seq))
                if not (math.isfinite(m.duty[i]) and -1.0 <= m.duty[i] <= 1.0):
                    r.fail('duty %r at sample %d' % (m.duty[i], m.seq))
            if m.status & FAULTY:
                r.fail('status %s at sample %d' % (sname(m.status), m.seq))
            if m.flags or m.reserved or m.status & ~ST_DEFINED:
                r.fail('flags %d, reserved %d, status %s at sample %d'
                       % (m.flags, m.reserved, sname(m.status), m.seq))
            if len(r.errors) > 3:
                break
    with ctx.row('', '6.4', 'done, more knots, START: goes on; done again, moves + 2') as r:
        more = [tuple(knots[-1])] * 64
        acks = send_all_knots(h, p, knots + more, start=n, flags_last=FLAG_END)
        r.eq(max(a.next for a in acks), n + 64, 'KNOTS after done: next')
        m = h.cmd(OP_START, program=p)
        r.eq(rname(m.result), 'ok', 'START after done')
        s = h.wait_status(lambda m: m.status & ST_DONE and m.moves == moves0 + 2,
                          ctx.ticks(4 * 64 * kt + ctx.rate) + 0.5, poll_state=True)
        if r.check(s is not None, 'not done again with moves + 2'):
            r.eq((s.tail, s.program), (n + 63, p), '(tail, program)')
    with ctx.row('', '6.2', 'STOP when done: ok, the program discarded') as r:
        m = h.cmd(OP_STOP)
        r.eq(rname(m.result), 'ok', 'STOP')
        s = wait_rest(ctx, h)
        r.check(s is not None and s.program == 0, 'program %s after STOP' % (s and s.program))
    g_lease(ctx, h, kt, at)


def g_lease(ctx, h, kt, at):
    """Section 6.2: LEASE."""
    with ctx.row('', '6.2', 'LEASE renewed: runs leased, no lapse') as r:
        p = new_program()
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        send_all_knots(h, p, [tuple(at)] * 256)
        r.eq(rname(h.cmd(OP_LEASE, program=p, knot_ticks=100).result), 'ok', 'LEASE')
        r.eq(rname(h.cmd(OP_START, program=p).result), 'ok', 'START')
        t_end = time.monotonic() + ctx.ticks(300)
        n0 = len(h.telemetry)
        while time.monotonic() < t_end:
            m = h.cmd(OP_LEASE, program=p, knot_ticks=100)
            if m.result != OK:
                r.fail('LEASE renewal answered %s' % rname(m.result))
                break
            ctx.pump.drain(ctx.ticks(30))
        ms = [t.msg for t in h.telemetry[n0:]]
        r.check(ms and all(m.status & ST_LEASED for m in ms if m.status & ST_RUNNING),
                'a sample running without leased')
        r.check(not any(m.status & ST_LAPSED for m in ms), 'lapsed while renewed')
        r.check(h.state().status & ST_RUNNING, 'not running')
        h.cmd(OP_STOP)
        wait_rest(ctx, h)
    with ctx.row('', '6.2', 'a lease run out: lapsed, the program discarded, no fault') as r:
        p = new_program()
        h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
        send_all_knots(h, p, [tuple(at)] * 256)
        la = h.cmd(OP_LEASE, program=p, knot_ticks=60)
        r.eq(rname(h.cmd(OP_START, program=p).result), 'ok', 'START')
        m = h.wait_status(lambda m: m.status & ST_LAPSED, ctx.ticks(400) + 0.3)
        if r.check(m is not None, 'no lapsed within 400 ticks of a 60-tick lease'):
            r.check(m.tick >= la.tick + 60 - 1, 'lapsed at tick %d, the lease from %d + 60'
                    % (m.tick, la.tick))
        s = wait_rest(ctx, h, 1.0)
        if r.check(s is not None, 'still running'):
            r.eq(s.program, 0, 'program')
            r.check(s.status & ST_LAPSED and not s.status & FAULTY, 'status %s' % sname(s.status))
        m = h.cmd(OP_LEASE, program=p, knot_ticks=60)
        r.eq(rname(m.result), 'program', 'LEASE after the discard')
    with ctx.row('', '6.2', 'lapsed cleared by BEGIN') as r:
        m = h.cmd(OP_BEGIN, program=new_program(), knot_ticks=kt)
        r.eq(rname(m.result), 'ok', 'BEGIN')
        r.check(not m.status & ST_LAPSED, 'ACK status %s' % sname(m.status))


def gather(h, pred, n, timeout):
    """Up to n frames matching pred, in their order of arrival (waiting at most timeout), then
    any more that come within the quiet time."""
    got = []
    deadline = time.monotonic() + timeout
    while len(got) < n:
        f = h.expect(pred, max(0.0, deadline - time.monotonic()))
        if f is None:
            break
        got.append(f)
    got += h.collect(pred, h.ctx.t_quiet)
    return got


def is_resent(f):
    return f.type == TELEMETRY and f.msg.flags & 1


def is_answer(f):
    return is_resent(f) or f.type == GONE


def g_telemetry(ctx):
    """Section 8: samples, RESEND, GONE."""
    h = fresh(ctx)
    tt = ctx.tt
    w = ctx.W
    n0 = len(h.telemetry)
    ctx.pump.drain(ctx.ticks(30 * tt))
    ms = [t for t in h.telemetry[n0:]]
    with ctx.row('', '8', 'a sample every telemetry_ticks: seq + 1, tick + telemetry_ticks') as r:
        r.check(len(ms) >= 10, '%d samples in 30 periods' % len(ms))
        lost = 0
        for a, b in zip(ms, ms[1:]):
            ds, dt = b.msg.seq - a.msg.seq, b.msg.tick - a.msg.tick
            if ds <= 0:
                r.fail('sample %d after %d' % (b.msg.seq, a.msg.seq))
            elif dt != ds * tt:
                r.fail('samples %d and %d: %d ticks apart' % (a.msg.seq, b.msg.seq, dt))
            lost += ds - 1
        r.check(lost * 10 <= len(ms), '%d samples lost of %d' % (lost, len(ms) + lost))
        for t in ms:
            if t.session != h.session or t.msg.flags or t.msg.reserved or \
                    t.msg.status & ~ST_DEFINED:
                r.fail('sample %d: session %x, flags %d, reserved %d, status %s'
                       % (t.msg.seq, t.session, t.msg.flags, t.msg.reserved, sname(t.msg.status)))
                break
        r.check(all(t.msg.status & ST_SESSION for t in ms), 'a sample without session')
    fresh_by_seq = {t.msg.seq: t for t in h.telemetry}
    L = h.telemetry[-1].msg.seq if h.telemetry else 0
    if L < w.history + 80:
        ctx.pump.drain(ctx.ticks((w.history + 100 - L) * tt))
        L = h.telemetry[-1].msg.seq
    fresh_by_seq = {t.msg.seq: t for t in h.telemetry}
    with ctx.row('R 8.2', '8', 'RESEND of 5 held samples: each, resent flag, same sample') as r:
        h.send(RESEND, resend_payload(L - 10, 5))
        got = gather(h, is_answer, 5, ctx.t_answer)
        r.eq([(f.type, f.msg.get('seq')) for f in got],
             [(TELEMETRY, q) for q in range(L - 10, L - 5)], 'answers (type, seq)')
        for f in got:
            orig = fresh_by_seq.get(f.msg.get('seq'))
            if f.type == TELEMETRY and orig is not None:
                r.check(f.payload[:4] + f.payload[6:] == orig.payload[:4] + orig.payload[6:],
                        'resent sample %d differs from the sample sent' % f.msg.seq)
                r.eq(f.msg.flags, orig.msg.flags | 1, 'flags of the resent sample')
    with ctx.row('R 8.2', '9', 'RESEND of 64 held samples: all 64, in order') as r:
        L = h.telemetry[-1].msg.seq
        h.send(RESEND, resend_payload(L - 70, 64))
        got = gather(h, is_answer, 64, ctx.t_answer + ctx.ticks(64 * 2))
        r.eq([f.msg.get('seq') for f in got if f.type == TELEMETRY], list(range(L - 70, L - 6)),
             'resent seqs')
        gone = [f for f in got if f.type == GONE]
        r.check(not gone, 'GONE: %s' % ans(gone))
    with ctx.row('R 8.2', '8', 'RESEND of samples not yet made: one GONE (first, count, oldest)') as r:
        L = h.telemetry[-1].msg.seq
        h.send(RESEND, resend_payload(L + 1000, 5))
        got = gather(h, is_answer, 1, ctx.t_answer)
        if r.check(len(got) == 1 and got[0].type == GONE, 'answers %s' % ans(got)):
            g = got[0].msg
            r.eq((g.first, g.count), (L + 1000, 5), 'GONE (first, count)')
            r.check(L - w.history + 1 <= g.oldest <= L - w.history + 1 + 20,
                    'GONE oldest %d, the latest sample being %d' % (g.oldest, L))
    with ctx.row('R 8.1', '8', 'history: the latest - 90 held; the latest - 116 GONE') as r:
        L = h.telemetry[-1].msg.seq
        h.send(RESEND, resend_payload(L - 90, 1))
        h.send(RESEND, resend_payload(L - w.history - 20, 1))
        got = gather(h, is_answer, 2, ctx.t_answer)
        r.eq([(f.type, f.msg.get('seq', f.msg.get('first'))) for f in got],
             [(TELEMETRY, L - 90), (GONE, L - w.history - 20)], 'answers (type, seq/first)')
        for f in got:
            if f.type == GONE:
                r.eq(f.msg.count, 1, 'GONE count')
                r.check(L - w.history + 1 <= f.msg.oldest <= L - w.history + 21,
                        'GONE oldest %d, the latest sample %d' % (f.msg.oldest, L))
    with ctx.row('R 8.2', '8', 'RESEND across the oldest: GONE for the old run, the rest resent') as r:
        L = h.telemetry[-1].msg.seq
        first = L - w.history - 10
        h.send(RESEND, resend_payload(first, 20))
        got = gather(h, is_answer, 11, ctx.t_answer)
        gone = [f.msg for f in got if f.type == GONE]
        tel = [f.msg.seq for f in got if f.type == TELEMETRY]
        if r.check(len(gone) == 1, 'GONEs: %s' % ans([f for f in got if f.type == GONE])):
            g = gone[0]
            r.eq(g.first, first, 'GONE first')
            r.eq(g.oldest, g.first + g.count, 'GONE oldest (the first sample resent)')
            r.eq(tel, list(range(g.first + g.count, first + 20)), 'resent seqs')
            r.eq(got[0].type, GONE, 'the first answer (in increasing sample number)')
    with ctx.row('R 8.2', '8', 'RESEND across the latest: resent, then GONE for the rest') as r:
        L = h.telemetry[-1].msg.seq
        h.send(RESEND, resend_payload(L - 2, 10))
        got = gather(h, is_answer, 4, ctx.t_answer)
        gone = [f.msg for f in got if f.type == GONE]
        tel = [f.msg.seq for f in got if f.type == TELEMETRY]
        if r.check(len(gone) == 1 and tel, 'answers %s' % ans(got)):
            g = gone[0]
            r.eq(tel, list(range(L - 2, g.first)), 'resent seqs')
            r.eq(g.first + g.count, L + 8, 'GONE first + count')
            r.eq(got[-1].type, GONE, 'the last answer (in increasing sample number)')
    with ctx.row('R 8.2', '8', 'RESENDs answered in the order they came') as r:
        L = h.telemetry[-1].msg.seq
        for first in (L - 5, L + 500, L - 6):
            h.send(RESEND, resend_payload(first, 1))
        got = gather(h, is_answer, 3, ctx.t_answer)
        r.eq([(f.type, f.msg.get('seq', f.msg.get('first'))) for f in got],
             [(TELEMETRY, L - 5), (GONE, L + 500), (TELEMETRY, L - 6)], 'answers')
    with ctx.row('R 8.3', '8', '8 RESENDs sent together: each answered, none busy') as r:
        L = h.telemetry[-1].msg.seq
        s0 = h.state()
        for i in range(8):
            h.send(RESEND, resend_payload(L - 20 + i, 1))
        got = gather(h, is_answer, 8, ctx.t_answer)
        s1 = h.state()
        r.eq([f.msg.get('seq') for f in got], list(range(L - 20, L - 12)), 'resent seqs')
        r.errors += counter_errors(s0, s1)
    with ctx.row('R 8.3', '8', '12 RESENDs together: 8 or more answered, the rest busy') as r:
        L = h.telemetry[-1].msg.seq
        s0 = h.state()
        for i in range(12):
            h.send(RESEND, resend_payload(L - 40 + 2 * i, 2))
        got = gather(h, is_answer, 24, ctx.t_answer)
        s1 = h.state()
        seqs = [f.msg.seq for f in got if f.type == TELEMETRY]
        answered = len(set(seqs)) // 2
        busy = s1.busy - s0.busy
        r.check(len(seqs) == len(set(seqs)), 'a sample resent twice')
        r.check(busy <= 4, '%d RESENDs counted busy: more than the 4 beyond 8' % busy)
        if ctx.kind == 'udp':
            r.check(len(got) % 2 == 0 and answered >= 8, '%d samples answered' % len(got))
            r.eq(answered + busy, 12, 'RESENDs answered + counted busy')
        else:
            # on a line, an answer may also be lost to the DCU's 8 frames to send (section 9)
            r.check(answered + busy <= 12, '%d answered + %d busy of 12' % (answered, busy))
        r.errors += counter_errors(s0, s1, busy=busy)
    with ctx.row('', '8', 'samples numbered whether or not a session is current') as r:
        a = h.telemetry[-1].msg
        m = h.cmd(OP_RELEASE)
        r.eq(rname(m.result), 'ok', 'RELEASE')
        h.keepalive = False
        h.current = False
        ctx.pump.drain(ctx.ticks(20 * tt))
        h2 = fresh(ctx, 'again')
        ctx.pump.drain(ctx.ticks(3 * tt))
        if r.check(h2.telemetry, 'no telemetry in the new session'):
            b = h2.telemetry[0].msg
            r.eq(b.tick - a.tick, (b.seq - a.seq) * tt, 'ticks between samples %d and %d'
                 % (a.seq, b.seq))


def g_watchdog(ctx):
    """Section 7: the link watchdog."""
    h = fresh(ctx)
    wd, tt = ctx.wd, ctx.tt

    def silent(during=None):
        """CLEAR (an accepted frame at tick T0), then nothing from h but `during` every
        watchdog_ticks / 5; the first sample showing watchdog, and STATE after."""
        h.keepalive = False
        m = h.cmd(OP_CLEAR)
        h.last_ok_seq = h.next_seq - 1
        t0 = m.tick
        n0 = len(h.telemetry)
        first = None
        deadline = time.monotonic() + ctx.ticks(3 * wd + 3 * tt) + 0.2
        while time.monotonic() < deadline and first is None:
            if during:
                during()
            ctx.pump.drain(ctx.ticks(max(1, wd // 5)))
            for t in h.telemetry[n0:]:
                if t.msg.status & ST_WATCHDOG:
                    first = t.msg
                    break
        if first is not None:           # R 7.2: the session stays current, telemetry goes on
            ctx.pump.drain(ctx.ticks(3 * tt))
            silent.after = [t.msg for t in h.telemetry if t.msg.seq > first.seq]
        h.keepalive = True
        s = h.state()
        return t0, first, s

    def trip_row(req, name, during=None, before=None):
        with ctx.row(req, '7', name) as r:
            if before:
                before()
            t0, first, s = silent(during)
            if r.check(first is not None, 'no sample with watchdog within %d ticks of silence'
                       % (3 * wd)):
                r.check(first.status & ST_FAULT, 'watchdog without fault: %s'
                        % sname(first.status))
                dt = first.tick - t0
                r.check(wd - 2 <= dt <= wd + tt + 2, 'tripped %d ticks after the last frame, '
                        'watchdog_ticks %d' % (dt, wd))
            r.check(s.status & ST_WATCHDOG and s.status & ST_FAULT, 'STATE after: %s (latched)'
                    % sname(s.status))
            return s

    with ctx.row('R 7.2', '7', 'frames every 0.6 x watchdog_ticks keep it alive') as r:
        h.keepalive = False
        h.cmd_ok(OP_CLEAR)
        for _ in range(6):
            h.send(HEARTBEAT, b'')
            ctx.pump.drain(ctx.ticks(0.6 * wd))
        h.keepalive = True
        s = h.state()
        r.check(not s.status & (ST_WATCHDOG | ST_FAULT), 'status %s' % sname(s.status))
    silent.after = []
    trip_row('R 7.2', 'silence: fault and watchdog after watchdog_ticks')
    with ctx.row('R 7.2', '7', 'after the trip the session stays current: telemetry goes on') as r:
        after = silent.after
        r.check(len(after) >= 2, '%d samples in the %d ticks after the trip' % (len(after), 3 * tt))
        r.check(all(m.status & ST_SESSION and m.status & ST_WATCHDOG for m in after),
                'a sample after the trip without session or watchdog: %s'
                % ', '.join(sname(m.status) for m in after[:2]))
    with ctx.row('R 7.2', '7', 'CLEAR clears the trip; heartbeats keep it clear') as r:
        m = h.cmd(OP_CLEAR)
        r.eq(rname(m.result), 'ok', 'CLEAR')
        r.check(not m.status & (ST_FAULT | ST_WATCHDOG), 'ACK status %s' % sname(m.status))
        ctx.pump.drain(ctx.ticks(3 * wd))
        s = h.state()
        r.check(not s.status & (ST_FAULT | ST_WATCHDOG), 'status %s' % sname(s.status))
    other = ctx.host('hellos')

    def hellos():
        other.hello(0)
        if ctx.kind == 'udp':
            h.hello(0)
    trip_row('R 7.2', 'HELLOs (from the host and another) keep nothing alive', hellos)
    pend = ctx.host('pending')
    pend.connect()
    pend.keepalive = False
    answered = []

    def pending_state():
        f = pend.command(OP_STATE, timeout=ctx.ticks(wd // 6) + 0.01)
        answered.append(f is not None)
    trip_row('R 7.2', "a pending session's STATEs keep nothing alive", pending_state)
    with ctx.row('R 4.11', '4.1', "(the pending session's STATEs were answered)") as r:
        r.check(answered and all(answered), '%d of %d answered' % (sum(answered), len(answered)))
    K = ctx.key

    def refused():
        h.send_frame(recrc(flip(mk(h, HEARTBEAT, b''), -6, 0x01)))
        h.send_frame(seal(K, HEARTBEAT, h.session, h.last_ok_seq, b''))
        h.send_frame(flip(mk(h, HEARTBEAT, b''), -1, 0x01))
    trip_row('R 2.1', "refused frames of the session (mac, replay, crc) keep nothing alive",
             refused)
    h.cmd(OP_CLEAR)
    with ctx.row('R 7.3', '7', 'a trip discards a running program') as r:
        prog, kt, at, _ = running(ctx, h)
        t0, first, s = silent()
        r.check(first is not None, 'no trip')
        r.eq(s.program, 0, 'program after the trip')
        r.check(not s.status & ST_RUNNING, 'status %s' % sname(s.status))
    h.cmd(OP_CLEAR)


# ---------------------------------------------------------------------------------------------
# MAIN-PLACEHOLDER

# ---------------------------------------------------------------------------------------------
# CONFIG (section 5.6, minor 1)

# the WELCOME's fields that section 5.6's record gives (R 5.13: "its WELCOMEs give its ranges,
# limits and robot hash"): WELCOME field -> record field (SPEC_QUESTIONS.md 27)
WELCOME_FROM_RECORD = [('robot_hash', 'robot_hash'), ('rate_hz', 'rate_hz'), ('l_min', 'l_min'),
                       ('l_max', 'l_max'), ('soft_margin', 'soft_margin'), ('v_limit', 'v_limit'),
                       ('v_nominal', 'v_nominal'), ('start_tolerance', 'start_tolerance'),
                       ('turntable_min', 'turntable_min'), ('turntable_max', 'turntable_max'),
                       ('knot_ticks_min', 'knot_ticks_min'), ('knot_ticks_max', 'knot_ticks_max'),
                       ('telemetry_ticks', 'telemetry_ticks'),
                       ('watchdog_ticks', 'watchdog_steps')]


def welcome_vs_record(w, rec):
    """The WELCOME's fields that differ from the record's (each as a short text)."""
    f = record_fields(rec)
    out = []
    for wk, rk in WELCOME_FROM_RECORD:
        got, want = w[wk], f[rk]
        if isinstance(got, tuple):
            same = len(got) == len(want) and all(f32(a) == f32(b) for a, b in zip(got, want))
        elif isinstance(got, bytes):
            same = got == want
        else:
            same = got == want if not isinstance(want, float) else f32(got) == f32(want)
        if not same:
            if isinstance(got, tuple):
                out.append('%s %s, the record %s' % (wk, ','.join('%.6g' % x for x in got),
                                                     ','.join('%.6g' % x for x in want)))
            else:
                out.append('%s %s, the record %s' % (wk, fmt(got), fmt(want)))
    return out


def welcome_of(ctx, name='probe'):
    """A WELCOME from the DCU as it is now: a host that connects and never sends in its session
    (its session stays pending, the current one stays current: R 4.11)."""
    p = ctx.host(name)
    p.keepalive = False
    try:
        return p.connect()
    finally:
        p.close()


def changed_record(ctx, at):
    """For R 5.13 and for the refusals that must not be used: the good record with l_max of one link
    40 mm lower (inside its range, with 10 mm or more between the measured length and the new soft
    limit), another robot hash (the SHA-256 of a text naming the change: no robot file gives it,
    and the DCU cannot tell), and its hash recomputed. Returns (record, link index, new l_max)."""
    g = record_fields(GOOD_RECORD)
    for i in (1, 0, 2, 3):
        new = f32(g.l_max[i] - 0.040)
        if at[i] + 0.010 < new - g.soft_margin and g.l_min[i] + 2 * g.soft_margin + 0.05 < new:
            rec = record_with(GOOD_RECORD, 'l_max', new, index=i)
            rec = record_with(rec, 'robot_hash', hashlib.sha256(
                b'conformance.py: config/paper.yaml with l%d.max lowered by 40 mm' % (i + 1)).digest())
            return rec, i, new
    raise Fail('no link with 50 mm between its measured length %s and its l_max: cannot make '
               'a changed record' % ['%.4f' % x for x in at])


def cfg_answer(r, a, cid, want, what):
    """An answer to CONFIG: an ACK of op 12 with its id, the result wanted."""
    if not r.check(a is not None, '%s: no answer' % what):
        return False
    if not r.check(a.type == ACK, '%s answered %s, expected an ACK' % (what, TYPE_NAMES[a.type])):
        return False
    ok = r.eq((a.msg.id, a.msg.op), (cid, OP_CONFIGURE), '%s: ACK (id, op)' % what)
    ok = r.eq(rname(a.msg.result), want, '%s: result' % what) and ok
    r.eq(a.msg.reserved, 0, '%s: ACK reserved' % what)
    r.eq(a.msg.status & ~ST_DEFINED, 0, '%s: undefined status bits' % what)
    return ok


def settle(ctx, h, timeout_s=3.0, clean_s=0.2):
    """Until STATE shows neither turntable-now nor a latched fault for 0.2 s, a CLEAR every 0.5 s
    of DCU time while one shows (no program running); returns the last STATE and whether it came
    to that. (After a CONFIG, dcu-sim was seen to report turntable-now for long: SPEC_QUESTIONS.md
    36. The row 'a CONFIG of the record it runs changes nothing' reports it; this keeps it from
    failing other rows.)"""
    deadline = time.monotonic() + ctx.dcu_s(timeout_s) + 0.5
    last_clear = None
    clear_since = None
    while True:
        s = h.state()
        if not s.status & (ST_TURNTABLE_NOW | FAULTY):
            if clear_since is None:
                clear_since = s.tick
            if s.tick - clear_since >= clean_s * ctx.rate:     # clear for 0.2 s of DCU time
                return s, True
        else:
            clear_since = None
        if time.monotonic() > deadline:
            return s, False
        if not s.status & ST_RUNNING and (last_clear is None or
                                          time.monotonic() - last_clear > ctx.dcu_s(0.5)):
            h.cmd(OP_CLEAR)
            last_clear = time.monotonic()
        ctx.pump.drain(ctx.ticks(ctx.tt))


def g_config(ctx):
    """Section 5.6: CONFIG at a configured DCU (R 5.10 - R 5.13); the good record put back."""
    w0 = ctx.W
    with ctx.row('R 5.13', '5.6', "the DCU runs A.4.21's record: its WELCOME gives its fields") as r:
        r.check(w0.minor >= 1, 'the DCU is %d.%d: no CONFIG may be sent to it (R 3.2)'
                % (w0.major, w0.minor))
        r.check(not w0.status & ST_UNCONFIGURED, 'WELCOME status %s: unconfigured'
                % sname(w0.status))
        diff = welcome_vs_record(w0, GOOD_RECORD)
        for d in diff:
            r.fail('the first WELCOME: ' + d)
    if w0.minor < 1 or diff:
        raise Fail('the DCU does not run the record of config/paper.yaml (or is 1.0): no CONFIG '
                   'sent, so as not to change its configuration')
    h = fresh(ctx)
    at = home(ctx, h)
    bad_base, li, new_lmax = changed_record(ctx, at)
    g = record_fields(GOOD_RECORD)
    acks = []                 # every CONFIG's ACK: (what, frame)
    state = {'dirty': False}  # a record other than the good one may have been taken

    def config(rec, what, **kw):
        a = h.config(rec, **kw)
        if a is not None:
            acks.append((what, a))
        return a

    def still_good(r, s0=None, what='after it'):
        """Nothing of a refused record used: a new WELCOME gives the good record, STATE as before."""
        w = welcome_of(ctx)
        for d in welcome_vs_record(w, GOOD_RECORD):
            r.fail('WELCOME %s: %s' % (what, d))
        if s0 is not None:
            s = h.state()
            keep = FAULTY | ST_UNCONFIGURED | ST_RUNNING | ST_DONE | ST_SESSION
            r.eq(sname(s.status & keep), sname(s0.status & keep), 'STATE status %s' % what)
            r.eq(s.program, s0.program, 'program %s' % what)
            return s
        return None

    try:
        # -- R 5.12 first (a program started before any CONFIG is taken: see settle)
        with ctx.row('R 5.12', '5.6', 'CONFIG while a program is begun: state; the program goes on') as r:
            prog, kt, _ = begun(ctx, h, n=3, at=at)
            cid = h.next_id
            a = config(bad_base, 'CONFIG while begun')
            cfg_answer(r, a, cid, 'state', 'CONFIG while a program is begun')
            s = h.state()
            r.eq((s.program, s.next), (prog, 3), '(program, next) after the refusal')
            k = h.knots(prog, 3, [tuple(at)] * 2)
            r.eq((rname(k.result), k.next), ('ok', 5), 'KNOTS after it: (result, next)')
            still_good(r)
        with ctx.row('R 5.12', '5.6', 'CONFIG while a program runs: state; it runs on') as r:
            h.cmd_ok(OP_CLEAR)
            s, ok = settle(ctx, h)
            if not ok:
                raise Fail('status %s 3 s after CLEARs: no program can start' % sname(s.status))
            prog, kt, _, _ = running(ctx, h)
            s0 = h.state()
            cid = h.next_id
            a = config(bad_base, 'CONFIG while running')
            cfg_answer(r, a, cid, 'state', 'CONFIG while a program runs')
            ctx.pump.drain(ctx.ticks(3 * ctx.tt))
            s1 = h.state()
            r.check(s1.status & ST_RUNNING and s1.program == prog, 'after the refusal: status %s, '
                    'program %d' % (sname(s1.status), s1.program))
            r.check(s1.clock > s0.clock, 'the clock stood (%d, then %d)' % (s0.clock, s1.clock))
            still_good(r)
        h.cmd(OP_STOP)
        if wait_rest(ctx, h) is None:
            raise Fail('the program does not come to rest after STOP')
        with ctx.row('R 5.13', '5.6', 'a CONFIG of the record it runs changes nothing (8 x 0.2 s)') as r:
            s0, ok = settle(ctx, h)
            r.check(ok, 'before: status %s for 3 s, CLEARs sent' % sname(s0.status))
            for i in range(8):           # (each against the status before the first)
                n = len(h.telemetry)
                cid = h.next_id
                a = config(GOOD_RECORD, 'CONFIG %d of 8' % (i + 1))
                cfg_answer(r, a, cid, 'ok', 'CONFIG %d of 8' % (i + 1))
                ctx.pump.drain(ctx.dcu_s(0.2))
                seen = [(t.msg.tick, t.msg.status) for t in h.telemetry[n:]]
                s1 = h.state()
                seen.append((s1.tick, s1.status))
                changed = [(t, st) for t, st in seen if st & ~s0.status & ~(ST_LIMIT | ST_CONTOUR)]
                if changed and a is not None:
                    r.fail('CONFIG %d of 8 (ok at tick %d): status %s at tick %d (before %s)%s'
                           % (i + 1, a.msg.tick, sname(changed[0][1]), changed[0][0],
                              sname(s0.status), '; %s at tick %d' % (sname(s1.status), s1.tick)))
        with ctx.row('R 5.12', '5.6', 'CONFIG once STOP has discarded the program: taken (ok)') as r:
            s = h.state()
            r.eq(s.program, 0, 'program after STOP')
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG after STOP')
            cfg_answer(r, a, cid, 'ok', 'CONFIG after STOP')
        # -- R 5.10: a command, answered by an ACK of op 12; ids as R 6.3's
        with ctx.row('R 5.10', '5.6', "CONFIG of the DCU's record: ACK op 12 configure, its id, ok") as r:
            s0 = h.state()
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG')
            cfg_answer(r, a, cid, 'ok', 'CONFIG')
            if a is not None:
                r.check(not a.msg.status & ST_UNCONFIGURED, 'ACK status %s' % sname(a.msg.status))
            more = h.collect(lambda f: f.type in (ACK, STATE) and f.msg.id == cid, ctx.t_quiet)
            r.check(not more, 'answered %d more time(s)' % len(more))
            s1 = h.state()
            r.errors += counter_errors(s0, s1)
        with ctx.row('R 5.10', '5.6', 'the same id and record again: answered again, not applied twice') as r:
            s0 = h.state()
            cid = h.next_id
            p = config_payload(cid, GOOD_RECORD)
            h.next_id += 1
            h.send(CONFIG, p)
            a1 = h.answer(cid)
            cfg_answer(r, a1, cid, 'ok', 'CONFIG')
            h.send(CONFIG, p)
            a2 = h.answer(cid)
            cfg_answer(r, a2, cid, 'ok', 'the same CONFIG again')
            for a in (a1, a2):
                if a is not None:
                    acks.append(('CONFIG', a))
            more = h.collect(lambda f: f.type in (ACK, STATE) and f.msg.id == cid, ctx.t_quiet)
            r.check(not more, 'answered %d more time(s): each frame once' % len(more))
            s1 = h.state()
            r.errors += counter_errors(s0, s1)
            keep = FAULTY | ST_UNCONFIGURED | ST_RUNNING | ST_SESSION
            r.eq(sname(s1.status & keep), sname(s0.status & keep), 'STATE status')
        with ctx.row('R 5.10', '5.6', 'the last id with another record: stale, nothing of it used') as r:
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG')
            cfg_answer(r, a, cid, 'ok', 'CONFIG')
            state['dirty'] = True
            a = config(bad_base, 'CONFIG, the last id with another record', cid=cid)
            cfg_answer(r, a, cid, 'stale', 'the last id with the changed record')
            still_good(r)
        with ctx.row('R 5.10', '5.6', 'a stale id (older than the last; 0): stale, nothing used') as r:
            h.command(OP_STATE)
            old = h.next_id - 2
            a = config(bad_base, 'CONFIG with an older id', cid=old)
            cfg_answer(r, a, old, 'stale', 'CONFIG with an older id')
            a = config(bad_base, 'CONFIG with id 0', cid=0)
            cfg_answer(r, a, 0, 'stale', 'CONFIG with id 0')
            still_good(r)
        with ctx.row('R 5.10', '5.6', "a COMMAND's id (the last) for a CONFIG: stale, nothing used") as r:
            cid = h.next_id
            f = h.command(OP_STATE)
            r.check(f is not None and f.type == STATE, 'STATE answered %s' % ans(f))
            a = config(bad_base, "CONFIG with the last COMMAND's id", cid=cid)
            cfg_answer(r, a, cid, 'stale', "CONFIG with the last COMMAND's id")
            still_good(r)
        with ctx.row('R 5.10', '5.6', "a CONFIG's id (the last) for a COMMAND: stale, not applied") as r:
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG')
            cfg_answer(r, a, cid, 'ok', 'CONFIG')
            f = h.command(OP_ESTOP, cid=cid)
            if r.check(f is not None, "ESTOP with the CONFIG's id not answered"):
                r.eq((f.type, f.msg.get('op'), rname(f.msg.get('result', 0))),
                     (ACK, OP_ESTOP, 'stale'), '(type, op, result)')
            f = h.command(OP_STATE, cid=cid)
            if r.check(f is not None, "STATE with the CONFIG's id not answered"):
                r.eq((f.type, rname(f.msg.get('result', 0))), (ACK, 'stale'), '(type, result)')
            s = h.state()
            r.check(not s.status & (ST_ESTOP | ST_FAULT), 'status %s: the ESTOP applied'
                    % sname(s.status))
        with ctx.row('R 0.2', '5.1', "CONFIG with its reserved u32 set: taken (ignored)") as r:
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG, reserved set', reserved=0xA5A5A5A5)
            cfg_answer(r, a, cid, 'ok', 'CONFIG with reserved 0xa5a5a5a5')

        # -- R 5.1 and R 2.1: a CONFIG of another size
        with ctx.row('R 5.1', '5.1', 'CONFIG payloads of 291, 293, 0, 8, 524 bytes: malformed') as r:
            s0 = h.state()
            pl = config_payload(h.next_id, bad_base)
            frames = [mk(h, CONFIG, pl[:291]), mk(h, CONFIG, pl + b'\0'), mk(h, CONFIG, b''),
                      mk(h, CONFIG, pl[:8]), mk(h, CONFIG, (pl * 2)[:524])]
            for fr in frames:
                h.send_frame(fr)
            s1 = h.state()
            r.errors += counter_errors(s0, s1, refused_malformed=len(frames))
            got = others(h)
            r.check(not got, 'answered: %s' % ans(got))
            h.inbox = []
            still_good(r)
        with ctx.row('R 2.1', '2', 'CONFIG of 291 bytes at seq 0: replay (step 5 before 6)') as r:
            s0 = h.state()
            h.send_frame(mk(h, CONFIG, config_payload(h.next_id, bad_base)[:291], seq=0))
            s1 = h.state()
            r.errors += counter_errors(s0, s1, refused_replay=1)
        with ctx.row('R 2.1', '2', 'a CONFIG dropped for its size uses up nothing: its seq and id') as r:
            q = take_seq(h)
            cid = h.next_id
            h.next_id += 1
            p = config_payload(cid, GOOD_RECORD)
            h.send_frame(seal(ctx.key, CONFIG, h.session, q, p + b'\0'))
            h.send(CONFIG, p, seq=q)
            a = h.answer(cid)
            cfg_answer(r, a, cid, 'ok', 'CONFIG at the seq and id of the dropped one')
            if a is not None:
                acks.append(('CONFIG', a))

        # -- R 5.11: a record that does not check: value, nothing of it used
        s_ref = h.state()

        def refused_records(req, name, recs):
            with ctx.row(req, '5.6', name) as r:
                for what, rec in recs:
                    cid = h.next_id
                    a = config(rec, what)
                    cfg_answer(r, a, cid, 'value', what)
                still_good(r, s_ref)
        flips = []
        for off, name, fmt in RECORD_LAYOUT:
            n = struct.calcsize('<' + fmt)
            i = off + (n // 2 if name != 'hash' else n - 1)
            b = bytearray(bad_base)
            b[i] ^= 0x10
            flips.append(('byte %d (%s) changed' % (i, name), bytes(b)))
        refused_records('R 5.11', 'a byte changed in each field (its hash kept): value each', flips)
        b = bytearray(GOOD_RECORD)
        b[100] ^= 0x40                   # A.4.23's damage, the record's hash kept
        refused_records('R 5.11', "A.4.23's record (byte 100 of the good one changed): value",
                        [('A.4.23', bytes(b))])
        refused_records('R 5.11', 'another version (0, 3), its hash recomputed: value',
                        [('version %d' % v, record_with(bad_base, 'version', v)) for v in (0, 3)])
        refused_records('R 5.11', 'another size field (283, 285, 0), its hash recomputed: value',
                        [('size %d' % v, record_with(bad_base, 'size', v)) for v in (283, 285, 0)])
        refused_records('R 5.11', 'a bad magic (TRIPODC2, tripodc1), its hash recomputed: value',
                        [('magic %r' % v, record_with(bad_base, 'magic', v))
                         for v in (b'TRIPODC2', b'tripodc1')])
        refused_records('R 5.11', 'values not finite (NaN, +inf, -inf), hash recomputed: value',
                        [('l_max[%d] NaN' % li, record_with(bad_base, 'l_max', float('nan'), index=li)),
                         ('kp +inf', record_with(bad_base, 'kp', float('inf'))),
                         ('turntable_min -inf', record_with(bad_base, 'turntable_min',
                                                            float('-inf'))),
                         ('adc_scale[3] NaN', record_with(bad_base, 'adc_scale', float('nan'),
                                                          index=3))])
        refused_records('R 5.11', "rate_hz not the DCU's own (half, +1), hash recomputed: value",
                        [('rate_hz %g' % v, record_with(bad_base, 'rate_hz', v))
                         for v in (g.rate_hz / 2, g.rate_hz + 1)])
        refused_records('R 5.11', 'undefined flag bits (3, 31), bit 2 without bit 1: value',
                        [('flags bit 3', record_with(bad_base, 'flags', g.flags | 8)),
                         ('flags bit 31', record_with(bad_base, 'flags', g.flags | 1 << 31)),
                         ('flags bit 2 without bit 1', record_with(
                             bad_base, 'flags', (g.flags & ~FLAG_CONTROLLER) | FLAG_HOMING_REQUIRED))])
        # (version 2, section 5.6: each homing speed in [0, turntable_velocity])
        refused_records('R 5.11', 'a homing speed < 0, > turntable_velocity, NaN: value',
                        [('home_switch_speed -0.01', record_with(bad_base, 'home_switch_speed',
                                                                 -0.01)),
                         ('home_switch_speed turntable_velocity x 1.01', record_with(
                             bad_base, 'home_switch_speed', f32(g.turntable_velocity * 1.01))),
                         ('home_zero_speed -inf', record_with(bad_base, 'home_zero_speed',
                                                              float('-inf'))),
                         ('home_zero_speed turntable_velocity + 1', record_with(
                             bad_base, 'home_zero_speed', f32(g.turntable_velocity + 1))),
                         ('home_zero_speed NaN', record_with(bad_base, 'home_zero_speed',
                                                             float('nan')))])
        # (a version 1 record: bytes 244..251 reserved and 0, no flag bit 2: R 5.11)
        refused_records('R 5.11', 'version 1 with a byte of 244..251 set, or flag bit 2: value',
                        [('version 1, byte 244 set', record_v1(bad_base, home_switch_speed=
                                                               struct.unpack('<f', b'\x01\0\0\0')[0])),
                         ('version 1, byte 251 set', record_v1(bad_base, home_zero_speed=
                                                               struct.unpack('<f', b'\0\0\0\x80')[0])),
                         ('version 1 with the version 2 speeds', record_v1(
                             bad_base, home_switch_speed=g.home_switch_speed,
                             home_zero_speed=g.home_zero_speed)),
                         ('version 1, flag bit 2', record_v1(
                             bad_base, flags=g.flags | FLAG_HOMING_REQUIRED))])
        # (5.6: v_limit <= v_nominal, watchdog_steps at most 60 000; docs/model.md: 1 to 60 000 ticks)
        refused_records('R 5.11', 'v_limit above v_nominal; watchdog_steps 60 001, 0: value',
                        [('v_limit 1.5 x v_nominal', record_with(bad_base, 'v_limit',
                                                                 f32(1.5 * g.v_nominal))),
                         ('watchdog_steps 60001', record_with(bad_base, 'watchdog_steps', 60001)),
                         ('watchdog_steps 0', record_with(bad_base, 'watchdog_steps', 0))])

        # -- R 5.12: refused while a program is loaded, taken otherwise
        with ctx.row('R 5.12', '5.6', 'CONFIG with ESTOP latched: taken, the latch kept; CLEAR') as r:
            h.cmd_ok(OP_ESTOP)
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG with a fault latched')
            if cfg_answer(r, a, cid, 'ok', 'CONFIG with ESTOP latched'):
                r.check(a.msg.status & ST_ESTOP and a.msg.status & ST_FAULT,
                        'ACK status %s: the latch not kept' % sname(a.msg.status))
            s = h.state()
            r.check(s.status & ST_ESTOP and s.status & ST_FAULT, 'STATE status %s: the latch not '
                    'kept' % sname(s.status))
            m = h.cmd(OP_CLEAR)
            r.eq(rname(m.result), 'ok', 'CLEAR')
            s = h.state()
            r.check(not s.status & (ST_ESTOP | ST_FAULT), 'after CLEAR: status %s' % sname(s.status))
        with ctx.row('R 5.12', '5.6', "a CONFIG taken: the tick and the telemetry's numbering go on") as r:
            ctx.pump.drain(ctx.ticks(3 * ctx.tt))
            s0 = h.state()
            before = [t.msg for t in h.telemetry if t.msg.seq <= s0.telemetry_seq]
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG')
            cfg_answer(r, a, cid, 'ok', 'CONFIG')
            ctx.pump.drain(ctx.ticks(4 * ctx.tt))
            s1 = h.state()
            r.check(s1.tick > s0.tick, 'tick %d after %d' % (s1.tick, s0.tick))
            r.check(s1.telemetry_seq > s0.telemetry_seq, 'telemetry_seq %d after %d'
                    % (s1.telemetry_seq, s0.telemetry_seq))
            after = [t.msg for t in h.telemetry if t.msg.seq > s0.telemetry_seq]
            if r.check(before and after, 'samples before (%d) and after (%d) the CONFIG'
                       % (len(before), len(after))):
                b0, a0 = before[-1], after[0]
                r.eq(a0.seq, b0.seq + 1, 'the first sample after sample %d (numbered on)' % b0.seq)
                r.check(a0.tick > b0.tick, 'sample %d at tick %d after sample %d at tick %d'
                        % (a0.seq, a0.tick, b0.seq, b0.tick))
                r.eq([x.seq for x in after], list(range(a0.seq, a0.seq + len(after))),
                     'the samples after the CONFIG')
                # (whether the sampling interval may start afresh at a CONFIG taken, as it does
                # at a program's start, is not said: SPEC_QUESTIONS.md 33; from then on, every
                # telemetry_ticks)
                late = [x for x in after if a is not None and x.tick > a.msg.tick]
                r.eq([y.tick - x.tick for x, y in zip(late, late[1:])],
                     [ctx.tt] * max(0, len(late) - 1), 'ticks between the samples after it')
        with ctx.row('R 5.12', '5.6', 'two CONFIGs back to back: each ok, or busy and then taken') as r:
            cids = [h.config(GOOD_RECORD, wait=False), h.config(GOOD_RECORD, wait=False)]
            for cid in cids:
                p = config_payload(cid, GOOD_RECORD)
                a = h.answer(cid)
                tries = 0
                while a is not None and a.type == ACK and a.msg.result == BUSY and tries < 25:
                    tries += 1          # section 10: sent again after 40 ms of DCU time
                    ctx.pump.drain(ctx.ticks(0.040 * ctx.rate))
                    h.send(CONFIG, p)
                    a = h.answer(cid)
                cfg_answer(r, a, cid, 'ok', 'CONFIG %d of 2%s' % (cids.index(cid) + 1,
                                                                  ' (after %d busy)' % tries
                                                                  if tries else ''))
                if a is not None:
                    acks.append(('CONFIG', a))

        # -- R 5.13: the new configuration, from the ok on
        with ctx.row('R 5.13', '5.6', "after an ok: a new session's WELCOME gives the record's fields") as r:
            cid = h.next_id
            a = config(bad_base, 'CONFIG, l%d.max lowered' % (li + 1))
            cfg_answer(r, a, cid, 'ok', 'CONFIG with l%d.max %.4f' % (li + 1, new_lmax))
            w = welcome_of(ctx)
            for d in welcome_vs_record(w, bad_base):
                r.fail('the new WELCOME: ' + d)
            r.eq(f32(w.l_max[li]), new_lmax, 'the new WELCOME\'s l_max[%d]' % li)
        with ctx.row('R 5.13', '5.6', 'the DCU drives by it: a knot beyond the new soft limit: limits') as r:
            h.keepalive = False                 # R 5.13: a host connects again after a CONFIG
            h.current = False
            h = fresh(ctx, 'reconnected')
            prog = new_program()
            h.cmd_ok(OP_BEGIN, program=prog, knot_ticks=choose_kt(ctx))
            k = list(at)
            k[li] = f32(new_lmax - g.soft_margin + 0.010)   # inside the old soft limits
            a = h.knots(prog, 0, [tuple(k)])
            r.eq(rname(a.result), 'limits', 'knot 0 with l%d %.4f (the new soft limit %.4f, the '
                 'old %.4f): KNOTS' % (li + 1, k[li], new_lmax - g.soft_margin,
                                       g.l_max[li] - g.soft_margin))
            a = h.knots(prog, 0, [tuple(at)])
            r.eq(rname(a.result), 'ok', 'knot 0 at the measured lengths')
            h.cmd_ok(OP_STOP)
        with ctx.row('R 5.13', '5.6', 'the record of config/paper.yaml put back: WELCOME as at first') as r:
            cid = h.next_id
            a = config(GOOD_RECORD, 'CONFIG, the good record again')
            if cfg_answer(r, a, cid, 'ok', 'CONFIG of the good record'):
                state['dirty'] = False
            w = welcome_of(ctx)
            for d in welcome_vs_record(w, GOOD_RECORD):
                r.fail('the WELCOME: ' + d)
        settle(ctx, h)              # (the DCU left as it was found, turntable-now aside: see above)
        with ctx.row('', '5.2', "CONFIG's ACKs: op 12, reserved 0, tick not going back") as r:
            r.check(acks, 'no ACK')
            n_back = 0
            for what, a in acks:
                r.eq(a.msg.op, OP_CONFIGURE, '%s: ACK op' % what)
                if a.prev_tick is not None and a.msg.tick < a.prev_tick:
                    n_back += 1
                    if n_back <= 3:
                        r.fail('%s answered %s at tick %d (telemetry_seq %d), after an answer at '
                               'tick %d' % (what, rname(a.msg.result), a.msg.tick,
                                            a.msg.telemetry_seq, a.prev_tick))
            if n_back > 3:
                r.fail('%d of %d ACKs in all' % (n_back, len(acks)))
    finally:
        if state['dirty']:          # a row failed between: the good record back, whatever it takes
            try:
                x = fresh(ctx, 'restore')
                x.cmd(OP_STOP)
                wait_rest(ctx, x)
                a = x.config(GOOD_RECORD)
                if a is None or a.type != ACK or a.msg.result != OK:
                    print('warning: the good record could not be put back: %s' % ans(a),
                          file=sys.stderr)
            except Fail as e:
                print('warning: the good record could not be put back: %s' % e, file=sys.stderr)


# ---------------------------------------------------------------------------------------------
# Section 6.6 (minor 2): the turntable's homing

def quiet_turntable(ctx, h, timeout_s=6.0):
    """A STATE free of turntable-now and of latched faults (settle's CLEARs when one shows). After
    a CONFIG that changes the record, dcu-sim was seen to report turntable-now for some 2 s
    (SPEC_QUESTIONS.md 36, 43): every HOME and TURNTABLE is then answered `fault` first."""
    s = h.state()
    if not s.status & (ST_TURNTABLE_NOW | FAULTY):
        return s, True
    return settle(ctx, h, timeout_s)


def homing_trace(ctx, h, after_tick, n_tel, done, timeout_s):
    """The homing as the DCU shows it: (tick, code, turntable angle, what) of every fresh TELEMETRY
    (from h.telemetry[n_tel] on) and of STATEs polled, each of a tick after `after_tick`, in tick
    order, until done(trace) or timeout_s of DCU time."""
    deadline = time.monotonic() + ctx.dcu_s(timeout_s) + 0.3
    polled = []
    while True:
        s = h.state()
        polled.append((s.tick, homing(s.status), s.turntable, 'STATE'))
        tel = [(t.msg.tick, homing(t.msg.status), t.msg.turntable, 'TELEMETRY %d' % t.msg.seq)
               for t in h.telemetry[n_tel:]]
        tr = sorted([x for x in polled + tel if x[0] > after_tick], key=lambda x: (x[0], x[3]))
        if done(tr) or time.monotonic() > deadline:
            return tr
        ctx.pump.drain(min(ctx.ticks(max(2, ctx.tt // 2)), max(0.0, deadline - time.monotonic())))


def ended(tr):
    return bool(tr) and tr[-1][1] != H_HOMING


def check_codes(r, tr, what, end=None):
    """R 6.7: from the tick a HOME is applied the code is 2 until the controller ends it, then the
    end's (3..6): the samples of later ticks show 2, ..., 2, then one end code, which stays. `end`:
    the end expected (None: any, or none yet). Returns the end code seen (or None)."""
    if not r.check(tr, '%s: no TELEMETRY or STATE of a later tick' % what):
        return None
    codes = [c for _, c, _, _ in tr]
    first = codes[0]
    r.check(first == H_HOMING or first in H_ENDS, '%s: the first sample of a later tick (%s at tick '
            '%d) gives the homing code %s, expected 2 homing or an end (R 6.7)'
            % (what, tr[0][3], tr[0][0], hname(first)))
    i = next((j for j, c in enumerate(codes) if c != H_HOMING), None)
    got = None
    if i is not None:
        got = codes[i]
        r.check(got in H_ENDS, '%s: the homing code %s at tick %d after 2 homing'
                % (what, hname(got), tr[i][0]))
        back = [x for x in tr[i:] if x[1] != got]
        r.check(not back, '%s: the end %s at tick %d, then %s at tick %d' %
                (what, hname(got), tr[i][0], hname(back[0][1]), back[0][0]) if back else '')
    if end is not None:
        r.check(got == end, '%s: the homing ended %s, expected %s (%s)'
                % (what, hname(got) if got is not None else '(not: still 2 homing)', hname(end),
                   trace_text(tr)))
    return got


def trace_text(tr):
    """A homing trace in short: each run of one code as code@first tick..last tick."""
    runs = []
    for t, c, _, _ in tr:
        if runs and runs[-1][0] == c:
            runs[-1][2] = t
        else:
            runs.append([c, t, t])
    return 'codes ' + ', '.join('%d@%d..%d' % tuple(x) for x in runs[:8])


def wait_stands(ctx, h, timeout_s=1.0, span_s=0.05, tol=1.5e-4):
    """Until the turntable's angle (STATE) stays within tol (some 5 encoder counts) over span_s of
    DCU time (longer than its controller takes to act on a command); returns the STATE, or None."""
    deadline = time.monotonic() + ctx.dcu_s(timeout_s) + 0.3
    s0 = h.state()
    while time.monotonic() < deadline:
        ctx.pump.drain(ctx.dcu_s(span_s))
        s1 = h.state()
        if abs(s1.turntable - s0.turntable) <= tol:
            return s1
        s0 = s1
    return None


def stands_still(ctx, h, r, angle, seconds, what, tol=1e-3):
    """R 6.9: over `seconds` of DCU time every fresh TELEMETRY and a last STATE give the turntable
    within tol of `angle`; returns the last STATE."""
    n = len(h.telemetry)
    ctx.pump.drain(ctx.dcu_s(seconds))
    s = h.state()
    seen = [(t.msg.tick, t.msg.turntable) for t in h.telemetry[n:]] + [(s.tick, s.turntable)]
    away = [(t, a) for t, a in seen if not abs(a - angle) <= tol]
    r.check(not away, '%s: the turntable at %.5f rad at tick %d, %.5f away from where it stood '
            '(%.5f)' % (what, away[0][1], away[0][0], away[0][1] - angle, angle) if away else '')
    return s


def g_homing(ctx):
    """Section 6.6 (minor 2): HOME's refusals in R 6.1's order, the homing's codes (R 6.7), what is
    refused while it is under way and what interrupts it (R 6.8), the turntable after it (R 6.9), a
    record that requires it (flag bit 2, R 6.10), a version 1 record (section 5.6)."""
    w0 = ctx.W
    if w0.minor < 2:
        ctx.skip('R 3.2', '6.6', 'HOME (section 6.6): its rows', 'the DCU is %d.%d: no HOME may be '
                 'sent to it (R 3.2)' % (w0.major, w0.minor))
        return
    h = fresh(ctx)
    s = h.state()
    rate = ctx.rate
    if homing(s.status) == H_NONE:
        with ctx.row('R 6.1', '6.2', 'HOME at homing code 0 (no controller that homes): state') as r:
            m = h.cmd(OP_HOME, knot_ticks=HOME_CURRENT, program=rate, value=f32(s.turntable))
            r.eq(rname(m.result), 'state', 'HOME')
        ctx.skip('R 6.7', '6.6', 'HOME (section 6.6): the other rows', 'the DCU reports the '
                 'homing code 0: it has no turntable controller that homes')
        return
    s, ok = quiet_turntable(ctx, h)
    if not ok:
        raise Fail('status %s for 6 s, CLEARs sent: no HOME can be taken' % sname(s.status))
    ctx.homing_dirty = False      # a record other than the good one may have been taken
    try:
        homing_rows(ctx, h, s)
    finally:
        if ctx.homing_dirty:        # a row failed between: the good record back, whatever it takes
            try:
                x = fresh(ctx, 'restore')
                a = x.config(GOOD_RECORD)
                if a is None or a.type != ACK or a.msg.result != OK:
                    print('warning: the good record could not be put back: %s' % ans(a),
                          file=sys.stderr)
            except Fail as e:
                print('warning: the good record could not be put back: %s' % e, file=sys.stderr)


def homing_rows(ctx, h, s):
    w0 = ctx.W
    rate = ctx.rate
    lo, hi = w0.turntable_min, w0.turntable_max

    def inside(x):
        return f32(min(hi - 0.01, max(lo + 0.01, x)))

    def home(method=HOME_CURRENT, timeout=None, value=None):
        f = h.command(OP_HOME, knot_ticks=method, program=rate if timeout is None else timeout,
                      value=inside(s.turntable) if value is None else value)
        if f is None:
            raise Fail('no answer to HOME')
        return f.msg

    def abort_if_taken(m):
        if m.get('result') == OK:           # a HOME that should have been refused: stop it
            h.command(OP_STOP)

    def home_refused(r, what, want, **kw):
        m = home(**kw)
        r.eq((m.op, rname(m.result)), (OP_HOME, want), '%s: (op, result)' % what)
        abort_if_taken(m)
        return m

    def nothing_homed(r, code_before, what='after the refusals'):
        s = h.state()
        r.eq(hname(homing(s.status)), hname(code_before), 'the homing code %s (R 6.2: nothing '
             'applied)' % what)
        return s

    # -- HOME's refusals, R 6.1's order: fault, state, value, range
    code0 = homing(s.status)
    with ctx.row('R 6.1', '6.2', 'HOME method (knot_ticks) 0, 1, 34, 36, 99, 65535: value') as r:
        for meth in (0, 1, 34, 36, 99, 65535):
            home_refused(r, 'HOME method %d' % meth, 'value', method=meth)
        nothing_homed(r, code0)
    with ctx.row('R 6.1', '6.2', 'HOME time-out (program) 0: value, each method') as r:
        for meth in HOME_METHODS:
            home_refused(r, 'HOME method %d time-out 0' % meth, 'value', method=meth,
                         timeout=0)
        nothing_homed(r, code0)
    with ctx.row('R 6.1', '6.2', 'HOME value NaN, +inf, -inf: value') as r:
        for v in (float('nan'), float('inf'), float('-inf')):
            home_refused(r, 'HOME value %r' % v, 'value', value=v)
        nothing_homed(r, code0)
    with ctx.row('R 6.1', '6.2', 'HOME value above turntable_max, below turntable_min: range') as r:
        for v in (f32(hi + 0.1), f32(lo - 0.1)):
            home_refused(r, 'HOME value %.4f' % v, 'range', value=v)
        nothing_homed(r, code0)
    with ctx.row('R 6.1', '6.2', 'order: HOME method 99 (or time-out 0), value out of range: value') as r:
        home_refused(r, 'HOME method 99, value above max', 'value', method=99,
                     value=f32(hi + 1))
        home_refused(r, 'HOME time-out 0, value below min', 'value', timeout=0,
                     value=f32(lo - 1))
        nothing_homed(r, code0)
    prog, kt, _, _ = running(ctx, h, n=32)
    with ctx.row('R 6.1', '6.2', 'HOME while running: state; the program runs on') as r:
        home_refused(r, 'HOME while running', 'state')
        s1 = nothing_homed(r, code0)
        r.check(s1.status & ST_RUNNING and s1.program == prog, 'status %s, program %d'
                % (sname(s1.status), s1.program))
    with ctx.row('R 6.1', '6.2', 'order: HOME while running, method 99, value NaN: state') as r:
        home_refused(r, 'HOME running, method 99, value NaN', 'state', method=99,
                     value=float('nan'))
        home_refused(r, 'HOME running, time-out 0, value above max', 'state', timeout=0,
                     value=f32(hi + 1))
        nothing_homed(r, code0)
    h.cmd_ok(OP_ESTOP)          # (the program discarded at once, a fault latched)
    with ctx.row('R 6.1', '6.2', 'HOME with a fault latched (ESTOP): fault') as r:
        home_refused(r, 'HOME with ESTOP latched', 'fault')
        nothing_homed(r, code0)
    with ctx.row('R 6.1', '6.2', 'order: HOME with a fault, method 99, value out of range: fault') as r:
        home_refused(r, 'HOME fault, method 99, value above max', 'fault', method=99,
                     value=f32(hi + 1))
        home_refused(r, 'HOME fault, time-out 0, value NaN', 'fault', timeout=0,
                     value=float('nan'))
        nothing_homed(r, code0)
    h.cmd_ok(OP_CLEAR)
    s, ok = quiet_turntable(ctx, h)
    if not ok:
        raise Fail('status %s for 6 s after CLEAR: no HOME can be taken' % sname(s.status))

    # -- a homing under way: a switch method (23, positive), interrupted. Its time-out, 1 s of DCU
    # time, bounds what a lost interruption costs; the rows under way take some 0.1 s
    a0, t0 = s.turntable, s.turntable_target
    long_timeout = rate
    tv = inside(t0 + 0.01 if t0 + 0.01 < hi - 0.01 else t0 - 0.01)

    def wait_turning(r, what, since):
        """R 6.7's homing under way until the turntable has turned 2 mrad the positive way from
        where it stood (method 23: the controller searching at home_switch_speed, section 6.6):
        its STATE, or None."""
        deadline = time.monotonic() + ctx.dcu_s(0.5) + 0.3
        while time.monotonic() < deadline:
            s = h.state()
            if homing(s.status) != H_HOMING:
                r.fail('%s: the homing code %s at tick %d before the turntable turned'
                       % (what, hname(homing(s.status)), s.tick))
                return None
            if s.turntable - since >= 2e-3:
                return s
            ctx.pump.drain(ctx.ticks(2))
        r.fail('%s: the turntable has not turned 0.5 s of DCU time after HOME %d (at %.5f)'
               % (what, HOME_SWITCH_POSITIVE, s.turntable))
        return None

    with ctx.row('R 6.8', '6.6', 'STOP the tick after HOME 23 (sent behind it): aborted') as r:
        probe_timeout = max(50, rate // 10)         # 0.1 s: a STOP lost costs no more
        c_before = homing(h.state().status)
        n = len(h.telemetry)
        cid = h.command(OP_HOME, knot_ticks=HOME_SWITCH_POSITIVE, program=probe_timeout,
                        value=inside(a0), wait=False)
        sid = h.command(OP_STOP, wait=False)
        fa, fb = h.answer(cid), h.answer(sid)
        if not (r.check(fa is not None and fb is not None, 'HOME or STOP not answered: %s, %s'
                        % (ans(fa), ans(fb)))
                and r.eq((rname(fa.msg.result), rname(fb.msg.result)), ('ok', 'ok'),
                         '(HOME, STOP) answered')):
            raise Fail('HOME and STOP not both ok')
        tr = homing_trace(ctx, h, fb.msg.tick, n, ended, probe_timeout / rate + 0.3)
        got = check_codes(r, tr, 'STOP at tick %d, HOME at tick %d (the homing code %s before)'
                          % (fb.msg.tick, fa.msg.tick, hname(c_before)), end=H_ABORTED)
        if got is None:             # (still 2: wait for its time-out, so that the rows go on)
            homing_trace(ctx, h, fb.msg.tick, n, ended, 1.0)
        r.check(wait_stands(ctx, h) is not None, 'the turntable still turning 1 s after STOP')
        s = h.state()
        a0 = s.turntable

    def under_way(r, what):
        s = h.state()
        return r.check(homing(s.status) == H_HOMING, '%s: the homing code %s at tick %d: the homing '
                       'is no longer under way, so this was not checked (it must last longer)'
                       % (what, hname(homing(s.status)), s.tick))

    def start_long(r, what):
        """A long homing (23 from where the turntable stands: wait_turning tells its search from
        a turntable still moving)."""
        st = wait_stands(ctx, h)
        if st is None:
            raise Fail('%s: the turntable does not stand still before it' % what)
        n = len(h.telemetry)
        m = home(HOME_SWITCH_POSITIVE, timeout=long_timeout, value=inside(a0))
        if not r.eq(rname(m.result), 'ok', '%s: HOME %d' % (what, HOME_SWITCH_POSITIVE)):
            raise Fail('HOME %d (time-out %d ticks) answered %s (status %s)'
                       % (HOME_SWITCH_POSITIVE, long_timeout, rname(m.result), sname(m.status)))
        tr = homing_trace(ctx, h, m.tick, n, lambda tr: bool(tr), 50.0 / ctx.rate)
        check_codes(r, tr, what)
        return m, tr, st.turntable

    with ctx.row('R 6.7', '6.6', 'HOME 23 (switch, positive): ok; the code 2 from a later tick') as r:
        m, tr, a0 = start_long(r, 'HOME 23')
        if tr and tr[0][1] != H_HOMING:
            raise Fail('the homing ended %s at once: the rows of a homing under way cannot be '
                       'checked' % hname(tr[0][1]))
    with ctx.row('R 6.8', '6.6', 'while homing: TURNTABLE, START, HOME refused state; none applied') as r:
        for op, kw in ((OP_TURNTABLE, {'value': tv}), (OP_START, {'program': new_program()}),
                       (OP_HOME, {'knot_ticks': HOME_CURRENT, 'program': rate,
                                  'value': inside(a0)})):
            m = h.cmd(op, **kw)
            r.eq((m.op, rname(m.result)), (op, 'state'), '%s while homing: (op, result)'
                 % OP_NAMES[op])
            if op == OP_START and m.result == OK:
                h.command(OP_STOP)
        s1 = h.state()
        r.eq(f32(s1.turntable_target), f32(t0), 'turntable_target (R 6.2)')
        r.eq(s1.program, 0, 'program')
        under_way(r, 'after the refusals')
    with ctx.row('R 6.1', '6.2', 'order, while homing: TURNTABLE NaN value, beyond max range') as r:
        m = h.cmd(OP_TURNTABLE, value=float('nan'))
        r.eq(rname(m.result), 'value', 'TURNTABLE NaN while homing')
        m = h.cmd(OP_TURNTABLE, value=f32(hi + 0.1))
        r.eq(rname(m.result), 'range', 'TURNTABLE above turntable_max while homing')
        m = home(99, value=f32(hi + 1))
        r.eq(rname(m.result), 'state', 'HOME method 99, value above max, while homing')
        under_way(r, 'after them')
    with ctx.row('R 6.8', '6.6', 'while homing: CONFIG refused state, nothing of it used') as r:
        rec = record_with(GOOD_RECORD, robot_hash=hashlib.sha256(
            b'conformance.py: config/paper.yaml, a CONFIG sent while the turntable homes').digest())
        cid = h.next_id
        a = h.config(rec)
        if a is not None and a.type == ACK and a.msg.result == OK:
            ctx.homing_dirty = True
        cfg_answer(r, a, cid, 'state', 'CONFIG while homing')
        under_way(r, 'after it')
        w = welcome_of(ctx)
        r.eq(w.robot_hash, GOOD_RECORD[12:44], "a new WELCOME's robot hash (the record's in use)")
    with ctx.row('R 6.8', '6.6', 'STOP while the turntable turns: aborted; decelerates, stands') as r:
        if wait_turning(r, 'before STOP', a0) is None:
            raise Fail('no homing turning the turntable to interrupt')
        n = len(h.telemetry)
        m = h.cmd_ok(OP_STOP)
        tr = homing_trace(ctx, h, m.tick, n, ended, 0.5)
        check_codes(r, tr, 'after STOP', end=H_ABORTED)
        st = wait_stands(ctx, h)
        r.check(st is not None, 'the turntable still turning 1 s of DCU time after STOP')
    with ctx.row('R 6.9', '6.6', 'after it the turntable stands, turntable_target unchanged') as r:
        if st is None:
            raise Fail('the turntable does not stand')
        s1 = stands_still(ctx, h, r, st.turntable, 0.05, 'after the aborted homing')
        r.eq(f32(s1.turntable_target), f32(t0), 'turntable_target (the last TURNTABLE\'s)')
        r.eq(hname(homing(s1.status)), hname(H_ABORTED), 'the homing code')
    with ctx.row('R 6.10', '6.6', 'flag bit 2 clear, not homed (aborted): TURNTABLE taken') as r:
        tv = inside(st.turntable)                   # (where it stands: no motion to wait for)
        m = h.cmd(OP_TURNTABLE, value=tv)
        r.eq(rname(m.result), 'ok', 'TURNTABLE %.4f (homing code %s)' % (tv, hname(homing(m.status))))
        r.eq(f32(h.state().turntable_target), tv, 'turntable_target')
    with ctx.row('R 6.8', '6.6', 'ESTOP while the turntable turns (homing): aborted; CLEAR') as r:
        m, tr, a2 = start_long(r, 'HOME 23 again')
        if wait_turning(r, 'before ESTOP', a2) is not None:
            n = len(h.telemetry)
            e = h.cmd_ok(OP_ESTOP)
            tr = homing_trace(ctx, h, e.tick, n, ended, 0.5)
            check_codes(r, tr, 'after ESTOP', end=H_ABORTED)
            r.check(wait_stands(ctx, h) is not None, 'the turntable still turning 1 s after ESTOP')
        h.cmd_ok(OP_CLEAR)
    s, ok = quiet_turntable(ctx, h)
    with ctx.row('R 6.8', '6.6', 'RELEASE while it turns (homing): aborted, seen by the next host') as r:
        if not ok:
            raise Fail('status %s for 6 s after CLEAR: no HOME can be taken' % sname(s.status))
        m, tr, a2 = start_long(r, 'HOME 23 once more')
        if wait_turning(r, 'before RELEASE', a2) is not None:
            rel = h.cmd_ok(OP_RELEASE)
            h.keepalive = False
            h.current = False
            h = fresh(ctx, 'after-release')
            tr = homing_trace(ctx, h, rel.tick, 0, ended, 0.5)
            check_codes(r, tr, 'after RELEASE', end=H_ABORTED)
            r.check(wait_stands(ctx, h) is not None, 'the turntable still turning 1 s after '
                    'RELEASE')
    # (a time-out, R 6.8's last sentence, is not checked: no text gives the home switch's place,
    # so no HOME can be made that must time out: SPEC_QUESTIONS.md 40)
    ctx.skip('R 6.8', '6.6', 'a homing not homed within its time-out: timed out', 'the text '
             'does not say where the home switch is: no HOME must time out (SPEC_QUESTIONS.md 40)')

    # -- records: version 1 (read as no homing, speeds 0), then flag bit 2 (homing required)
    diff = welcome_vs_record(welcome_of(ctx), GOOD_RECORD)
    if diff:
        ctx.skip('R 6.10', '6.6', 'the rows that send CONFIG', 'the DCU does not run the record of '
                 'config/paper.yaml (%s): no CONFIG sent' % diff[0])
        return
    g = record_fields(GOOD_RECORD)
    rec_v1 = record_v1(GOOD_RECORD, robot_hash=hashlib.sha256(
        b'conformance.py: config/paper.yaml as a version 1 record (protocol 1.1)').digest())
    # (the suite's own encoder: GOOD_RECORD's fields, flag bit 2 set, a robot hash of its own)
    rec_req = record_with(GOOD_RECORD, flags=g.flags | FLAG_HOMING_REQUIRED,
                          robot_hash=hashlib.sha256(
                              b'conformance.py: config/paper.yaml with dcu.homing.required=1').digest())
    for rec in (rec_v1, rec_req):
        assert not record_problems(rec, g.rate_hz), record_problems(rec, g.rate_hz)
    ctx.homing_dirty = True
    with ctx.row('R 5.11', '5.6', 'a version 1 record (244..251 0, flag bit 2 clear): taken') as r:
        cid = h.next_id
        a = h.config(rec_v1)
        cfg_answer(r, a, cid, 'ok', 'CONFIG of a version 1 record')
        for d in welcome_vs_record(welcome_of(ctx), rec_v1):
            r.fail('a new WELCOME: ' + d)
    s, ok = settle(ctx, h, 6.0, 0.1)
    with ctx.row('R 6.1', '6.2', 'version 1 read as speeds 0: HOME 23 and 27 value') as r:
        if not ok:
            raise Fail('status %s for 6 s after the CONFIG: HOME is answered fault first '
                       '(SPEC_QUESTIONS.md 43)' % sname(s.status))
        c1 = homing(s.status)
        for meth in (HOME_SWITCH_POSITIVE, HOME_SWITCH_NEGATIVE):
            home_refused(r, 'HOME %d' % meth, 'value', method=meth, timeout=long_timeout)
        nothing_homed(r, c1)
    with ctx.row('R 6.10', '6.6', 'version 1 read as homing not required: TURNTABLE taken') as r:
        s = h.state()
        tv = inside(s.turntable)
        m = h.cmd(OP_TURNTABLE, value=tv)
        r.eq(rname(m.result), 'ok', 'TURNTABLE (homing code %s)' % hname(homing(m.status)))
        r.eq(f32(h.state().turntable_target), tv, 'turntable_target')
    with ctx.row('R 6.10', '6.6', "flag bit 2 (the suite's record): taken; NaN value, beyond range") as r:
        cid = h.next_id
        a = h.config(rec_req)
        cfg_answer(r, a, cid, 'ok', 'CONFIG with flag bit 2')
        for d in welcome_vs_record(welcome_of(ctx), rec_req):
            r.fail('a new WELCOME: ' + d)
        m = h.cmd(OP_TURNTABLE, value=float('nan'))
        r.eq(rname(m.result), 'value', 'TURNTABLE NaN (before unhomed)')
        m = h.cmd(OP_TURNTABLE, value=f32(lo - 0.1))
        r.eq(rname(m.result), 'range', 'TURNTABLE below turntable_min (before unhomed)')
    s, ok = settle(ctx, h, 6.0, 0.1)
    if not ok:
        raise Fail('status %s for 6 s after the CONFIG: TURNTABLE and HOME are answered '
                   'fault first (SPEC_QUESTIONS.md 43)' % sname(s.status))
    tgt = s.turntable_target
    with ctx.row('R 6.10', '6.6', 'homing required, not homed: TURNTABLE unhomed, not applied') as r:
        r.check(homing(s.status) != H_HOMED, 'the homing code %s already: cannot be checked'
                % hname(homing(s.status)))
        tv = inside(s.turntable + 0.01)
        m = h.cmd(OP_TURNTABLE, value=tv)
        r.eq(rname(m.result), 'unhomed', 'TURNTABLE %.4f (homing code %s)'
             % (tv, hname(homing(m.status))))
        r.eq(f32(h.state().turntable_target), f32(tgt), 'turntable_target (R 6.2)')
    with ctx.row('R 6.1', '6.2', 'order: homing required, not homed, a fault: TURNTABLE fault') as r:
        h.cmd_ok(OP_ESTOP)
        m = h.cmd(OP_TURNTABLE, value=inside(s.turntable))
        r.eq(rname(m.result), 'fault', 'TURNTABLE with ESTOP latched, not homed')
        h.cmd_ok(OP_CLEAR)
    s, ok = quiet_turntable(ctx, h)
    if not ok:
        raise Fail('status %s for 6 s after CLEAR' % sname(s.status))
    a1 = s.turntable
    v = inside(a1 + 0.05 if a1 + 0.05 < hi - 0.01 else a1 - 0.05)
    n = len(h.telemetry)
    m = home(HOME_CURRENT, timeout=2 * rate, value=v)
    tt = h.cmd(OP_TURNTABLE, value=inside(a1))       # at once: while the homing is under way
    with ctx.row('R 6.7', '6.6', 'HOME 35 (current position): ok; the code 2, then 3 homed') as r:
        if not r.eq(rname(m.result), 'ok', 'HOME 35 value %.4f' % v):
            raise Fail('HOME 35 answered %s (status %s)' % (rname(m.result), sname(m.status)))
        tr = homing_trace(ctx, h, m.tick, n, ended, 2.5)
        check_codes(r, tr, 'HOME 35', end=H_HOMED)
    name = 'homing required, a homing under way: TURNTABLE state'
    if not [x for x in tr if x[0] > tt.tick and x[1] == H_HOMING]:
        ctx.skip('R 6.8', '6.6', name, 'no sample after the TURNTABLE (tick %d) shows 2 homing: '
                 'it came after the homing (a loaded host?)' % tt.tick)
    else:
        with ctx.row('R 6.8', '6.6', name) as r:
            r.eq(rname(tt.result), 'state', 'TURNTABLE while homing (homing required: state '
                 'before unhomed)')
    with ctx.row('R 6.9', '6.6', 'after HOME 35: stands at its value, the old target not sent') as r:
        st = wait_stands(ctx, h)
        if st is None:
            raise Fail('the turntable does not stand after the homing')
        r.check(abs(st.turntable - v) <= 2e-3, 'the turntable at %.5f after homing where it '
                'stood to %.5f (section 6.6: the count where it stands becomes value)'
                % (st.turntable, v))
        # (a target from before sent again would have moved it towards tgt during wait_stands,
        # 0.05 rad away: the check of v above; and this for 0.1 s more)
        s1 = stands_still(ctx, h, r, st.turntable, 0.1, 'after the homing (the target from '
                          'before it, %.5f, is %.3f rad away)' % (tgt, tgt - st.turntable))
        r.eq(f32(s1.turntable_target), f32(tgt), 'turntable_target (the last TURNTABLE\'s)')
    with ctx.row('R 6.10', '6.6', 'homing required, homed: TURNTABLE taken, the target set') as r:
        s = h.state()
        r.eq(hname(homing(s.status)), hname(H_HOMED), 'the homing code')
        m = h.cmd(OP_TURNTABLE, value=v)
        r.eq(rname(m.result), 'ok', 'TURNTABLE %.4f' % v)
        r.eq(f32(h.state().turntable_target), v, 'turntable_target')
    with ctx.row('R 5.13', '5.6', 'the record of config/paper.yaml put back: WELCOME as at first') as r:
        cid = h.next_id
        a = h.config(GOOD_RECORD)
        if cfg_answer(r, a, cid, 'ok', 'CONFIG of the good record'):
            ctx.homing_dirty = False
        for d in welcome_vs_record(welcome_of(ctx), GOOD_RECORD):
            r.fail('the WELCOME: ' + d)
    # (the DCU is left homed, its turntable's zero 0.05 rad from where it was: a host sees no more
    # of that than the angles; not waited for: a turntable-now after this CONFIG, SPEC_QUESTIONS.md
    # 36, is for the next host to settle, as the groups here do)


# ---------------------------------------------------------------------------------------------
# Section 6.7 (minor 2): a rod's end search

SEEK_DUTY_MAX = 0.25             # SEEK's `range`: |value| above it (section 6.2)
SEEK_TIMEOUT_MAX = 120000        # and program (the time-out) above it
SK_NONE, SK_SEEKING, SK_REACHED, SK_ENDED = range(4)
SEEK_NAMES = ['none', 'seeking', 'reached', 'ended']
SK_ENDS = (SK_REACHED, SK_ENDED)


def seek_code(s):
    """The seek code of a status word (bits 26..27)."""
    return (s & ST_SEEK) >> ST_SEEK_SHIFT


def kname(code):
    return '%d %s' % (code, SEEK_NAMES[code])


def seek_kt(link, mode=0):
    """SEEK's knot_ticks: the link (1..4) in the low byte, the mode in the high byte."""
    return (mode << 8) | link


def seek_trace(ctx, h, after_tick, n_tel, done, timeout_s, link, poll_ticks=None):
    """The search as the DCU shows it: (tick, seek code, the link's measured length, the duties
    (TELEMETRY) or None (STATE), what) of every fresh TELEMETRY (from h.telemetry[n_tel] on) and of
    STATEs polled every poll_ticks ticks (0: back to back), each of a tick after `after_tick`, in
    tick order, until done(trace) or timeout_s of DCU time."""
    if poll_ticks is None:
        poll_ticks = max(2, ctx.tt // 2)
    deadline = time.monotonic() + ctx.dcu_s(timeout_s) + 0.3
    polled = []
    while True:
        s = h.state()
        polled.append((s.tick, seek_code(s.status), s.measured[link - 1], None, 'STATE'))
        tel = [(t.msg.tick, seek_code(t.msg.status), t.msg.measured[link - 1], t.msg.duty,
                'TELEMETRY %d' % t.msg.seq) for t in h.telemetry[n_tel:]]
        tr = sorted([x for x in polled + tel if x[0] > after_tick], key=lambda x: (x[0], x[4]))
        if done(tr) or time.monotonic() > deadline:
            return tr
        if poll_ticks:
            ctx.pump.drain(min(ctx.ticks(poll_ticks), max(0.0, deadline - time.monotonic())))
        else:
            ctx.pump.poll(0)


def sk_ended(tr):
    return bool(tr) and tr[-1][1] in SK_ENDS


def sk_text(tr):
    """A search's trace in short: each run of one code as code@first tick..last tick."""
    runs = []
    for x in tr:
        if runs and runs[-1][0] == x[1]:
            runs[-1][2] = x[0]
        else:
            runs.append([x[1], x[0], x[0]])
    return 'codes ' + ', '.join('%d@%d..%d' % tuple(x) for x in runs[:8])


def check_seek_codes(r, tr, what, end=None):
    """R 6.11, R 6.12: from the tick a SEEK is applied the seek code is 1 until it ends, then the
    end's (2 reached, 3 ended): the samples of later ticks show 1, ..., 1, then one end code, which
    stays. Returns the index of the first end sample in tr (or None)."""
    if not r.check(tr, '%s: no TELEMETRY or STATE of a later tick' % what):
        return None
    codes = [x[1] for x in tr]
    r.check(codes[0] in (SK_SEEKING,) + SK_ENDS, '%s: the first sample of a later tick (%s at tick '
            '%d) gives the seek code %s, expected 1 seeking or an end (R 6.11)'
            % (what, tr[0][4], tr[0][0], kname(codes[0])))
    i = next((j for j, c in enumerate(codes) if c != SK_SEEKING), None)
    if i is not None:
        got = codes[i]
        back = [x for x in tr[i:] if x[1] != got]
        r.check(not back, '%s: the end %s at tick %d, then %s at tick %d' %
                (what, kname(got), tr[i][0], kname(back[0][1]), back[0][0]) if back else '')
    if end is not None:
        got = codes[i] if i is not None else None
        r.check(got == end, '%s: the search ended %s, expected %s (%s)'
                % (what, kname(got) if got is not None else '(not: still 1 seeking)', kname(end),
                   sk_text(tr)))
    return i


def check_driven(r, tr, link, value, w, what):
    """R 6.11: every TELEMETRY of the search (seek code 1, a tick after SEEK's) gives that link's
    duty as value's (at most v_limit / v_nominal), every other link's 0. Returns how many."""
    want = math.copysign(min(abs(value), w.v_limit / w.v_nominal), value)
    n = 0
    for tick, code, _, duty, src in tr:
        if duty is None or code != SK_SEEKING:
            continue
        n += 1
        others_ = [duty[i] for i in range(4) if i != link - 1]
        if any(d != 0.0 for d in others_):
            r.fail('%s: %s (tick %d) gives the duties %s: another link driven (R 6.11: every '
                   'other bridge at duty 0)' % (what, src, tick, ['%.4f' % d for d in duty]))
            break
        if not abs(duty[link - 1] - want) <= 1e-5:
            r.fail('%s: %s (tick %d) gives link %d the duty %.5f, expected %.5f (R 6.11)'
                   % (what, src, tick, link, duty[link - 1], want))
            break
    return n


def check_prompt(r, tr, t, what):
    """R 6.12: a search ends on STOP, RELEASE or a fault: no sample of a tick after the tick that
    follows theirs (t) still gives the seek code 1."""
    late = [x for x in tr if x[0] > t + 1 and x[1] == SK_SEEKING]
    r.check(not late, '%s at tick %d: %s at tick %d still gives the seek code 1 seeking (%s)'
            % ((what, t, late[0][4], late[0][0], sk_text(tr)) if late else ('', 0, '', 0, '')))


def check_braked(r, tr, what):
    """R 6.12: however the search ends the link is then braked: every TELEMETRY that shows the end
    gives every duty 0 (no program runs)."""
    bad = [x for x in tr if x[3] is not None and x[1] in SK_ENDS and any(d != 0.0 for d in x[3])]
    r.check(not bad, '%s: %s (tick %d) shows the end %s with the duties %s (R 6.12: the link '
            'braked)' % ((what, bad[0][4], bad[0][0], kname(bad[0][1]),
                          ['%.4f' % d for d in bad[0][3]]) if bad else ('', '', 0, 0, [])))


def trapezoid(d, vmax, ramp):
    """A move of d (> 0) metres at most vmax, its speed ramped over `ramp` seconds: its time and
    its position at t."""
    ramp = min(ramp, d / vmax)
    T = d / vmax + ramp
    a = vmax / ramp

    def x(t):
        if t <= 0:
            return 0.0
        if t >= T:
            return d
        if t < ramp:
            return a * t * t / 2
        if t > T - ramp:
            u = T - t
            return d - a * u * u / 2
        return a * ramp * ramp / 2 + vmax * (t - ramp)
    return T, x


def plan_link_move(ctx, at, link, target, v_frac=0.85, ramp=0.1):
    """Knots that move one link from at[link] to target (the others standing at `at`), at most
    v_frac x v_limit, every knot inside the soft limits; at most 480 knots. (knots, knot_ticks)."""
    w = ctx.W
    lo, hi = soft_limits(w)
    i = link - 1
    d = target - at[i]
    T, x = trapezoid(abs(d), v_frac * w.v_limit, ramp)
    kt = max(choose_kt(ctx), int(math.ceil(T * ctx.rate / 480.0)))
    kt = max(w.knot_ticks_min, min(w.knot_ticks_max, kt))
    n = int(math.ceil(T * ctx.rate / kt)) + 2
    knots = []
    for k in range(n):
        p = list(at)
        p[i] = f32(at[i] + math.copysign(x(k * kt / ctx.rate), d))
        p[i] = min(max(p[i], f32(lo[i] + 2e-6)), f32(hi[i] - 2e-6))
        knots.append(tuple(p))
    knots[0] = tuple(at)
    return knots, kt


def run_move(ctx, h, knots, kt, what):
    """BEGIN, every knot (the last ends the move), START, until done: the done STATE."""
    p = new_program()
    h.cmd_ok(OP_BEGIN, program=p, knot_ticks=kt)
    send_all_knots(h, p, knots, flags_last=FLAG_END)
    m = h.cmd(OP_START, program=p)
    if m.result != OK:
        raise Fail('%s: START answered %s (status %s)' % (what, rname(m.result), sname(m.status)))
    s = h.wait_status(lambda m: m.status & (ST_DONE | FAULTY), ctx.ticks(2 * len(knots) * kt
                                                                         + ctx.rate) + 0.5,
                      poll_state=True)
    if s is None or not s.status & ST_DONE or s.status & FAULTY:
        raise Fail('%s: not done (status %s)' % (what, sname(s.status) if s else '(none)'))
    return s, p


def g_seek(ctx):
    """Section 6.7 (minor 2): SEEK's refusals in R 6.1's order (section 6.2), the search (R 6.11), its
    ends (R 6.12), what is refused while it runs (R 6.13); a rod driven to its end and back."""
    w0 = ctx.W
    if w0.minor < 2:
        ctx.skip('R 3.2', '6.7', 'SEEK (section 6.7): its rows', 'the DCU is %d.%d: no SEEK may be '
                 'sent to it (R 3.2)' % (w0.major, w0.minor))
        return
    h = fresh(ctx)
    ctx.seek_dirty = False        # a record other than the good one may have been taken
    try:
        seek_rows(ctx, h)
    finally:
        if ctx.seek_dirty:
            try:
                x = fresh(ctx, 'restore')
                a = x.config(GOOD_RECORD)
                if a is None or a.type != ACK or a.msg.result != OK:
                    print('warning: the good record could not be put back: %s' % ans(a),
                          file=sys.stderr)
            except Fail as e:
                print('warning: the good record could not be put back: %s' % e, file=sys.stderr)


def seek_rows(ctx, h):
    w = ctx.W
    rate = ctx.rate
    lo, hi = soft_limits(w)
    at = home(ctx, h)
    mid = [(w.l_min[i] + w.l_max[i]) / 2 for i in range(4)]
    # the DCU's record, when it is config/paper.yaml's (else what needs its stall rule and
    # done_tolerance is not checked)
    g = record_fields(GOOD_RECORD) if not welcome_vs_record(w, GOOD_RECORD) else None

    def inward(i):
        """The sign that drives link i + 1 towards the middle of its range."""
        return 1.0 if at[i] < mid[i] else -1.0

    # a link well off the middle (mode 1's direction rule), with room towards the middle
    off = sorted(range(4), key=lambda i: -abs(at[i] - mid[i]))
    if abs(at[off[0]] - mid[off[0]]) < 0.02:
        raise Fail('every link within 20 mm of the middle of its range (measured %s): mode 1\'s '
                   'direction cannot be told' % ['%.4f' % x for x in at])
    # the link of the searches that must not reach an end: the one farthest from its soft limits
    # (its searches go some millimetres towards the middle of its range and back)
    free = max(range(4), key=lambda i: min(at[i] - lo[i], hi[i] - at[i]))
    FL = free + 1
    fin = inward(free)

    def seek(link=FL, value=None, timeout=200, mode=0, kt=None):
        v = 0.2 * fin if value is None else value
        f = h.command(OP_SEEK, knot_ticks=seek_kt(link, mode) if kt is None else kt,
                      program=timeout, value=v)
        if f is None:
            raise Fail('no answer to SEEK')
        return f.msg

    def stop_if_taken(m):
        if m.get('result') == OK:           # a SEEK that should have been refused: stop it
            h.command(OP_STOP)

    def refused(r, what, want, **kw):
        m = seek(**kw)
        r.eq((m.op, rname(m.result)), (OP_SEEK, want), '%s: (op, result)' % what)
        stop_if_taken(m)
        return m

    def nothing_sought(r, code_before, what='after the refusals'):
        s = h.state()
        r.eq(kname(seek_code(s.status)), kname(code_before), 'the seek code %s (R 6.2: nothing '
             'applied)' % what)
        m = h.wait_status(lambda m: m.tick > s.tick, ctx.ticks(3 * ctx.tt) + 0.2)
        if r.check(m is not None, 'no TELEMETRY after the refusals'):
            if not s.status & ST_RUNNING:
                r.check(all(d == 0.0 for d in m.duty), 'TELEMETRY %d: duties %s %s (R 6.2: '
                        'nothing driven)' % (m.seq, ['%.4f' % d for d in m.duty], what))
        return s

    # -- SEEK's refusals, R 6.1's order: fault, state, value, range (the rod standing, idle)
    s = h.state()
    code0 = seek_code(s.status)
    with ctx.row('R 6.1', '6.2', 'SEEK link (knot_ticks low byte) 0, 5, 255; mode 2, 255: value') as r:
        for kt in (seek_kt(0), seek_kt(5), seek_kt(255), seek_kt(0, 1), seek_kt(FL, 2),
                   seek_kt(FL, 255), 0xFFFF):
            refused(r, 'SEEK knot_ticks 0x%04x' % kt, 'value', kt=kt)
        nothing_sought(r, code0)
    with ctx.row('R 6.1', '6.2', 'SEEK time-out (program) 0: value, modes 0 and 1') as r:
        refused(r, 'SEEK mode 0 time-out 0', 'value', timeout=0)
        refused(r, 'SEEK mode 1 time-out 0', 'value', timeout=0, mode=1)
        nothing_sought(r, code0)
    with ctx.row('R 6.1', '6.2', 'SEEK value NaN, +inf, -inf, 0, -0: value') as r:
        for v in (float('nan'), float('inf'), float('-inf'), 0.0, -0.0):
            refused(r, 'SEEK value %r' % v, 'value', value=v)
        nothing_sought(r, code0)
    with ctx.row('R 6.1', '6.2', "SEEK mode 1, value's sign away from the middle: value") as r:
        for i in off[:2]:
            if abs(at[i] - mid[i]) < 0.02:
                continue
            refused(r, 'SEEK mode 1 link %d (at %.4f, the middle %.4f) value %+.2f'
                    % (i + 1, at[i], mid[i], -0.1 * inward(i)), 'value', link=i + 1,
                    value=-0.1 * inward(i), mode=1)
        nothing_sought(r, code0)
    above = struct.unpack('<f', struct.pack('<I', struct.unpack('<I', struct.pack(
        '<f', SEEK_DUTY_MAX))[0] + 1))[0]
    with ctx.row('R 6.1', '6.2', 'SEEK |value| above 0.25 (one f32 step, 1), time-out 120 001: range') as r:
        for v in (above * fin, -above * fin, 1.0 * fin):
            refused(r, 'SEEK value %.9g' % v, 'range', value=v)
        refused(r, 'SEEK value %.9g, mode 1' % (above * fin), 'range', value=above * fin, mode=1)
        refused(r, 'SEEK time-out %d' % (SEEK_TIMEOUT_MAX + 1), 'range',
                timeout=SEEK_TIMEOUT_MAX + 1)
        nothing_sought(r, code0)
    with ctx.row('R 6.1', '6.2', 'order: SEEK value refusals before range ones: value') as r:
        refused(r, 'SEEK link 0, value 1', 'value', kt=seek_kt(0), value=1.0)
        refused(r, 'SEEK mode 2, time-out 120 001', 'value', kt=seek_kt(FL, 2),
                timeout=SEEK_TIMEOUT_MAX + 1)
        refused(r, 'SEEK time-out 0, value 1', 'value', timeout=0, value=fin)
        i = off[0]
        refused(r, 'SEEK mode 1 away from the middle, value %+.1f' % (-inward(i)), 'value',
                link=i + 1, value=-1.0 * inward(i), mode=1)
        nothing_sought(r, code0)
    prog, _, _, _ = running(ctx, h, n=32)
    with ctx.row('R 6.1', '6.2', 'SEEK while running: state, before value and range') as r:
        refused(r, 'SEEK while running', 'state')
        refused(r, 'SEEK while running, link 0', 'state', kt=seek_kt(0))
        refused(r, 'SEEK while running, value NaN, time-out 120 001', 'state',
                value=float('nan'), timeout=SEEK_TIMEOUT_MAX + 1)
        s1 = nothing_sought(r, code0)
        r.check(s1.status & ST_RUNNING and s1.program == prog, 'status %s, program %d: the '
                'program does not run on' % (sname(s1.status), s1.program))
    h.cmd_ok(OP_ESTOP)
    with ctx.row('R 6.1', '6.2', 'SEEK with a fault latched (ESTOP): fault, before the rest') as r:
        refused(r, 'SEEK with ESTOP latched', 'fault')
        refused(r, 'SEEK fault, link 5, value 1', 'fault', kt=seek_kt(5), value=1.0)
        refused(r, 'SEEK fault, time-out 120 001', 'fault', timeout=SEEK_TIMEOUT_MAX + 1)
        nothing_sought(r, code0)
    h.cmd_ok(OP_CLEAR)
    ctx.skip('R 6.1', '6.2', 'SEEK with no reading taken yet: state', 'a DCU that answers has '
             'taken readings: no host can make one that has none')
    ctx.skip('R 6.13', '6.7', "the searched link's reading checked against the wider band",
             'no host can make a reading between the configured band and the wider one: a rod '
             'whose map is right reads inside the band at its end (SPEC_QUESTIONS.md 50)')

    # -- SEEK while a homing is under way (R 6.1, section 6.2's state)
    s, ok = quiet_turntable(ctx, h)
    name = 'SEEK while a homing is under way (HOME 23): state'
    if homing(s.status) == H_NONE:
        ctx.skip('R 6.1', '6.2', name, 'the homing code 0: no turntable controller that homes')
    elif not ok:
        ctx.skip('R 6.1', '6.2', name, 'status %s: no HOME can be taken' % sname(s.status))
    else:
        with ctx.row('R 6.1', '6.2', name) as r:
            tv = f32(min(w.turntable_max - 0.01, max(w.turntable_min + 0.01, s.turntable)))
            # (its time-out 0.3 s: a STOP that does not interrupt it costs no more)
            m = h.cmd(OP_HOME, knot_ticks=HOME_SWITCH_POSITIVE, program=max(50, 3 * rate // 10),
                      value=tv)
            if not r.eq(rname(m.result), 'ok', 'HOME 23'):
                raise Fail('HOME 23 answered %s: no homing under way' % rname(m.result))
            s1 = h.state()
            if r.check(homing(s1.status) == H_HOMING, 'the homing code %s at tick %d: no homing '
                       'under way to check this with' % (hname(homing(s1.status)), s1.tick)):
                refused(r, 'SEEK while homing', 'state')
                refused(r, 'SEEK while homing, link 0', 'state', kt=seek_kt(0))
                s2 = nothing_sought(r, code0)
                r.eq(hname(homing(s2.status)), hname(H_HOMING), 'the homing code after it')
            h.cmd_ok(OP_STOP)           # (whether it ends the homing is the homing group's row)
            homing_trace(ctx, h, h.state().tick, len(h.telemetry), ended, 0.5)
            r.check(wait_stands(ctx, h) is not None, 'the turntable still turning 1 s after STOP')

    # -- a search under way (R 6.11, R 6.13), at SEEK's bounds, then stopped (R 6.12)
    s, _ = run_move(ctx, h, [tuple(home(ctx, h))] * 16, choose_kt(ctx), 'a move standing still')
    done_prog = s.program
    n = len(h.telemetry)
    v = SEEK_DUTY_MAX * fin
    m = seek(value=v, timeout=SEEK_TIMEOUT_MAX)
    T = m.tick
    with ctx.row('R 6.1', '6.2', 'SEEK at its bounds (|value| 0.25, time-out 120 000), a move done: ok') as r:
        r.eq((m.op, rname(m.result)), (OP_SEEK, 'ok'), 'SEEK link %d value %+.2f: (op, result)'
             % (FL, v))
        if m.result != OK:
            raise Fail('SEEK answered %s (status %s): the rows of a search cannot be checked'
                       % (rname(m.result), sname(m.status)))
    with ctx.row('R 6.11', '6.7', "SEEK's ACK: the status after it, seek code 1 seeking") as r:
        r.eq(kname(seek_code(m.status)), kname(SK_SEEKING), 'the seek code in the ACK (section '
             '5.2: the status word after it; R 6.11: from the tick a SEEK is applied)')
    probe_s = max(0.05, 4.0 * ctx.tt / rate)
    tr = seek_trace(ctx, h, T, n, lambda tr: len([x for x in tr if x[3] is not None]) >= 3 or
                    sk_ended(tr), probe_s + 0.2, FL)
    with ctx.row('R 6.11', '6.7', 'the seek code 1 seeking from a later tick, while it runs') as r:
        i = check_seek_codes(r, tr, 'SEEK at tick %d' % T)
        r.check(i is None, 'the search ended %s at tick %d, some %d ticks after it began, at duty '
                '%.2f towards the middle of link %d (%s)' % (kname(tr[i][1]), tr[i][0], tr[i][0] - T,
                                                            v, FL, sk_text(tr)) if i is not None else '')
    with ctx.row('R 6.11', '6.7', 'while it runs: that link alone driven, at duty value') as r:
        k = check_driven(r, tr, FL, v, w, 'SEEK link %d value %+.2f' % (FL, v))
        r.check(k >= 2, 'only %d TELEMETRY of the search (seek code 1) to look at' % k)
    with ctx.row('R 6.11', '6.7', 'the move done is discarded: program 0 in STATE and TELEMETRY') as r:
        st = h.state()
        r.eq(st.program, 0, 'STATE program (the program %d was done)' % done_prog)
        tel = [t.msg for t in h.telemetry[n:] if t.msg.tick > T]
        r.check(tel, 'no TELEMETRY after the SEEK')
        for t in tel:
            if t.program != 0:
                r.fail('TELEMETRY %d (tick %d): program %d' % (t.seq, t.tick, t.program))
                break
        r.check(not st.status & ST_RUNNING, 'STATE status %s' % sname(st.status))
    with ctx.row('R 6.13', '6.7', 'while it runs: START and SEEK refused state, before the rest') as r:
        for op, kw in ((OP_START, {'program': new_program()}),
                       (OP_START, {'program': done_prog}),
                       (OP_SEEK, {'knot_ticks': seek_kt(FL), 'program': 100, 'value': 0.1 * fin}),
                       (OP_SEEK, {'knot_ticks': seek_kt(0), 'program': 0, 'value': 1.0})):
            x = h.cmd(op, **kw)
            r.eq((x.op, rname(x.result)), (op, 'state'), '%s %s while seeking: (op, result)'
                 % (OP_NAMES[op], kw))
        st = h.state()
        r.eq(kname(seek_code(st.status)), kname(SK_SEEKING), 'the seek code after them')
        r.eq(st.program, 0, 'program')
    name = 'while it runs: HOME refused state, the homing code unchanged'
    st = h.state()
    if st.status & (ST_TURNTABLE_NOW | FAULTY):
        ctx.skip('R 6.13', '6.7', name, 'status %s: HOME is refused fault first' % sname(st.status))
    else:
        with ctx.row('R 6.13', '6.7', name) as r:
            x = h.cmd(OP_HOME, knot_ticks=HOME_CURRENT, program=rate, value=f32(
                min(w.turntable_max - 0.01, max(w.turntable_min + 0.01, st.turntable))))
            r.eq((x.op, rname(x.result)), (OP_HOME, 'state'), 'HOME 35 while seeking: (op, result)')
            if x.result == OK:
                r.fail('(a homing started: the STOP below ends both)')
            s2 = h.state()
            r.eq(kname(seek_code(s2.status)), kname(SK_SEEKING), 'the seek code after it')
            if x.result != OK:
                r.eq(hname(homing(s2.status)), hname(homing(st.status)), 'the homing code after it')
    name = 'while it runs: CONFIG refused state, nothing of it used'
    if g is None:
        ctx.skip('R 6.13', '6.7', name, 'the DCU does not run the record of config/paper.yaml: '
                 'no CONFIG sent')
    else:
        with ctx.row('R 6.13', '6.7', name) as r:
            rec = record_with(GOOD_RECORD, robot_hash=hashlib.sha256(
                b'conformance.py: config/paper.yaml, a CONFIG sent while a rod seeks its end').digest())
            cid = h.next_id
            a = h.config(rec)
            if a is not None and a.type == ACK and a.msg.result == OK:
                ctx.seek_dirty = True
            cfg_answer(r, a, cid, 'state', 'CONFIG while seeking')
            st = h.state()
            r.eq(kname(seek_code(st.status)), kname(SK_SEEKING), 'the seek code after it')
            w2 = welcome_of(ctx)
            r.eq(w2.robot_hash, GOOD_RECORD[12:44], "a new WELCOME's robot hash (the record's in use)")
    with ctx.row('R 6.12', '6.7', 'STOP while seeking: ended (3); the link braked') as r:
        n = len(h.telemetry)
        st = h.state()
        r.eq(kname(seek_code(st.status)), kname(SK_SEEKING), 'the seek code before STOP')
        x = h.cmd_ok(OP_STOP)
        tr = seek_trace(ctx, h, x.tick, n, lambda tr: sk_ended(tr) and
                        len([y for y in tr if y[3] is not None]) >= 2, 0.3, FL)
        check_seek_codes(r, tr, 'after STOP (tick %d)' % x.tick, end=SK_ENDED)
        check_prompt(r, tr, x.tick, 'STOP')
        check_braked(r, tr, 'after STOP')
        k = [y for y in tr if y[1] == SK_ENDED and y[3] is not None]
        r.check(k, 'no TELEMETRY showing the end')

    # -- a time-out (R 6.12): mode 0, the way back to where it stood, time-out 100 ticks
    P = 100
    with ctx.row('R 6.12', '6.7', 'mode 0, time-out 100 ticks: ended at its time-out (+-2 ticks)') as r:
        n = len(h.telemetry)
        v = -0.2 * fin
        m = seek(value=v, timeout=P)
        if not r.eq(rname(m.result), 'ok', 'SEEK link %d value %+.2f time-out %d' % (FL, v, P)):
            raise Fail('SEEK answered %s' % rname(m.result))
        T = m.tick
        ctx.pump.drain(max(0.0, ctx.ticks(P - 12)))
        tr = seek_trace(ctx, h, T, n, lambda tr: sk_ended(tr) and tr[-1][0] >= T + P + 3,
                        (P + 60.0) / rate, FL, poll_ticks=0)
        i = check_seek_codes(r, tr, 'SEEK at tick %d' % T, end=SK_ENDED)
        if i is not None and tr[i][1] == SK_ENDED:
            t1 = tr[i - 1][0] if i > 0 else T
            t2 = tr[i][0]
            r.check(t2 >= T + P - 2 and t1 <= T + P + 2, 'ended between ticks %d and %d: %d to %d '
                    'ticks after the SEEK, expected its time-out, %d (+-2)'
                    % (t1, t2, t1 - T, t2 - T, P))
            r.check(t1 >= T + P - 3 and t2 <= T + P + 3, 'the end seen between ticks %d and %d '
                    '(%d to %d after SEEK): too coarse to tell it is at %d (+-2)'
                    % (t1, t2, t1 - T, t2 - T, P))
        check_driven(r, tr, FL, v, w, 'SEEK link %d value %+.2f' % (FL, v))
        check_braked(r, tr, 'after its time-out')

    # -- ESTOP and RELEASE end it (R 6.12: a fault, RELEASE), the link braked
    with ctx.row('R 6.12', '6.7', 'ESTOP while seeking: ended (3); braked; CLEAR') as r:
        n = len(h.telemetry)
        m = seek(value=0.2 * fin, timeout=2 * rate)
        if not r.eq(rname(m.result), 'ok', 'SEEK'):
            raise Fail('SEEK answered %s' % rname(m.result))
        ctx.pump.drain(ctx.ticks(2 * ctx.tt))
        st = h.state()
        r.eq(kname(seek_code(st.status)), kname(SK_SEEKING), 'the seek code before ESTOP')
        e = h.cmd_ok(OP_ESTOP)
        tr = seek_trace(ctx, h, e.tick, n, lambda tr: sk_ended(tr) and
                        len([y for y in tr if y[3] is not None]) >= 2, 0.3, FL)
        check_seek_codes(r, tr, 'after ESTOP (tick %d)' % e.tick, end=SK_ENDED)
        check_prompt(r, tr, e.tick, 'ESTOP')
        check_braked(r, tr, 'after ESTOP')
        h.cmd_ok(OP_CLEAR)
    with ctx.row('R 6.12', '6.7', 'RELEASE while seeking: ended (3), seen by the next host; braked') as r:
        m = seek(value=-0.2 * fin, timeout=2 * rate)
        if not r.eq(rname(m.result), 'ok', 'SEEK'):
            raise Fail('SEEK answered %s' % rname(m.result))
        ctx.pump.drain(ctx.ticks(2 * ctx.tt))
        rel = h.cmd_ok(OP_RELEASE)
        h.keepalive = False
        h.current = False
        h = fresh(ctx, 'after-release')
        tr = seek_trace(ctx, h, rel.tick, 0, lambda tr: sk_ended(tr) and
                        len([y for y in tr if y[3] is not None]) >= 2, 0.3, FL)
        check_seek_codes(r, tr, 'after RELEASE (tick %d)' % rel.tick, end=SK_ENDED)
        check_prompt(r, tr, rel.tick, 'RELEASE')
        check_braked(r, tr, 'after RELEASE')

    # -- mode 1 from inside the soft limits: reached at once
    with ctx.row('R 6.12', '6.7', 'mode 1 inside the soft limits, to the middle: reached (2) at once') as r:
        n = len(h.telemetry)
        v = 0.2 * fin
        m = seek(value=v, timeout=rate, mode=1)
        if not r.eq(rname(m.result), 'ok', 'SEEK mode 1 link %d value %+.2f' % (FL, v)):
            raise Fail('SEEK answered %s' % rname(m.result))
        T = m.tick
        tr = seek_trace(ctx, h, T, n, lambda tr: sk_ended(tr) and
                        len([y for y in tr if y[3] is not None]) >= 1, 0.3, FL, poll_ticks=0)
        check_seek_codes(r, tr, 'SEEK mode 1 at tick %d' % T, end=SK_REACHED)
        late = [x for x in tr if x[1] == SK_SEEKING and x[0] > T + 3]
        r.check(not late, '%s at tick %d (%d ticks after the SEEK) still gives the seek code 1: the '
                'link was inside its soft limits already (%s)'
                % ((late[0][4], late[0][0], late[0][0] - T, sk_text(tr)) if late else ('', 0, 0, '')))
        check_braked(r, tr, 'after it')

    seek_end_rows(ctx, h, g)
    seek_limit_rows(ctx, h, g, FL, fin)


def seek_limit_rows(ctx, h, g, FL, fin):
    """R 6.11: the duty at most the speed limit, v_limit / v_nominal: a record whose v_limit is 0.15 x
    v_nominal (the suite's encoder, a robot hash of its own), a SEEK at 0.25, the good record back."""
    name = 'duty at most v_limit / v_nominal: a record of v_limit 0.15 x v_nominal'
    if g is None:
        ctx.skip('R 6.11', '6.7', name, 'the DCU does not run the record of config/paper.yaml: '
                 'no CONFIG sent')
        return
    # (stall_duty below the new limit too: docs/drives.md has a DCU refuse "a stall duty the speed
    # limit never lets the duty reach"; the text gives no other range, SPEC_QUESTIONS.md 28)
    vl = f32(0.15 * g.v_nominal)
    rec = record_with(GOOD_RECORD, v_limit=vl, stall_duty=f32(0.1), robot_hash=hashlib.sha256(
        b'conformance.py: config/paper.yaml with v_limit 0.15 x v_nominal, stall_duty 0.1').digest())
    assert not record_problems(rec, g.rate_hz), record_problems(rec, g.rate_hz)
    ctx.seek_dirty = True
    cid = h.next_id
    a = h.config(rec)
    if a is not None and a.type == ACK and a.msg.id == cid and a.msg.result == VALUE:
        ctx.skip('R 6.11', '6.7', name, 'the DCU refuses that record (value): the text gives no '
                 'range of v_limit (SPEC_QUESTIONS.md 28)')
        ctx.seek_dirty = False
        return
    with ctx.row('R 6.11', '6.7', name) as r:
        if not cfg_answer(r, a, cid, 'ok', 'CONFIG of v_limit %.5f' % vl):
            raise Fail('the record of v_limit %.5f not taken' % vl)
        n = len(h.telemetry)
        v = SEEK_DUTY_MAX * fin
        m = seek_cmd(h, FL, v, 60)
        if not r.eq(rname(m.result), 'ok', 'SEEK link %d value %+.2f' % (FL, v)):
            raise Fail('SEEK answered %s (status %s)' % (rname(m.result), sname(m.status)))
        tr = seek_trace(ctx, h, m.tick, n, sk_ended, 0.3, FL)
        check_seek_codes(r, tr, 'SEEK at tick %d' % m.tick, end=SK_ENDED)
        w2 = Msg(ctx.W)
        w2.update(v_limit=vl, v_nominal=g.v_nominal)
        k = check_driven(r, tr, FL, v, w2, 'SEEK link %d value %+.2f, v_limit %.5f, v_nominal %.5f'
                         % (FL, v, vl, g.v_nominal))
        r.check(k >= 2, 'only %d TELEMETRY of the search (seek code 1) to look at' % k)
        check_braked(r, tr, 'after its time-out')
    with ctx.row('R 5.13', '5.6', 'the record of config/paper.yaml put back: WELCOME as at first') as r:
        cid = h.next_id
        a = h.config(GOOD_RECORD)
        if cfg_answer(r, a, cid, 'ok', 'CONFIG of the good record'):
            ctx.seek_dirty = False
        for d in welcome_vs_record(welcome_of(ctx), GOOD_RECORD):
            r.fail('the WELCOME: ' + d)


def seek_end_rows(ctx, h, g):
    """A rod driven to its end (R 6.12, mode 0 `reached`) and back inside (mode 1): a move first
    takes the link nearest its end to half a millimetre inside its soft limit; then back where it
    stood."""
    w = ctx.W
    rate = ctx.rate
    lo, hi = soft_limits(w)
    at = home(ctx, h)
    # the link nearest an end of its range, and that end
    dist = []
    for i in range(4):
        dist.append((at[i] - lo[i], i, -1.0))
        dist.append((hi[i] - at[i], i, 1.0))
    d, i, sign = min(dist)
    L = i + 1
    vmove = 0.85 * w.v_limit
    t_move = d / vmove + 0.1
    budget = 2 * t_move + 2.0          # there and back, the searches and the settling
    names = ["mode 0 to the rod's end: reached (2), beyond its soft limit; braked",
             'mode 0 from against its end: reached, not before its speed window filled',
             'mode 1 from its end: reached once inside its soft limits by done_tolerance',
             'after the search, a move back to where the rod stood: done']
    why = None
    if budget > 10.0:
        why = ('the link nearest its end (link %d) is %.0f mm from its soft limit: some %.0f s of '
               'DCU time there and back' % (L, d * 1e3, budget))
    elif ctx.args.skip_slow:
        why = ('--skip-slow: link %d %.0f mm to its soft limit and back, some %.0f s of DCU time '
               '(%.0f s of wall time at speed %g)' % (L, d * 1e3, budget, ctx.dcu_s(budget),
                                                     ctx.speed))
    if why:
        for k, nm in enumerate(names):
            ctx.skip('R 6.12' if k < 3 else '', '6.7', nm, why)
        return
    name = names[0]
    target = f32((lo[i] + 0.0005) if sign < 0 else (hi[i] - 0.0005))
    knots, kt = plan_link_move(ctx, at, L, target)
    run_move(ctx, h, knots, kt, 'the move of link %d to %.4f' % (L, target))
    soft = lo[i] if sign < 0 else hi[i]
    rng = w.l_min[i] if sign < 0 else w.l_max[i]
    v = SEEK_DUTY_MAX * sign
    with ctx.row('R 6.12', '6.7', name) as r:
        n = len(h.telemetry)
        m = seek_cmd(h, L, v, 2 * rate)
        if not r.eq(rname(m.result), 'ok', 'SEEK link %d value %+.2f' % (L, v)):
            raise Fail('SEEK answered %s (status %s)' % (rname(m.result), sname(m.status)))
        T = m.tick
        tr = seek_trace(ctx, h, T, n, sk_ended, 2.2, L)
        check_seek_codes(r, tr, 'SEEK link %d at tick %d' % (L, T), end=SK_REACHED)
        check_driven(r, tr, L, v, w, 'SEEK link %d value %+.2f' % (L, v))
        check_braked(r, tr, 'after it')
        ctx.pump.drain(ctx.ticks(60))
        st = h.state()
        x = st.measured_mean[i]
        r.check((x - soft) * sign > 0, 'measured_mean %.5f at its end: not beyond its soft limit '
                '%.5f (the range ends at %.5f)' % (x, soft, rng))
        r.check(not st.status & (FAULTY | ST_STALL | ST_SENSOR), 'status %s at its end (R 6.11: '
                'its stall rule does not apply)' % sname(st.status))
    with ctx.row('R 6.12', '6.7', names[1]) as r:
        n = len(h.telemetry)
        m = seek_cmd(h, L, v, 2 * rate)
        if not r.eq(rname(m.result), 'ok', 'SEEK link %d value %+.2f' % (L, v)):
            raise Fail('SEEK answered %s' % rname(m.result))
        T = m.tick
        tr = seek_trace(ctx, h, T, n, sk_ended, 2.2, L, poll_ticks=2)
        i2 = check_seek_codes(r, tr, 'SEEK link %d at tick %d' % (L, T), end=SK_REACHED)
        if g is not None and i2 is not None:
            wmin = g.slope_window + 2 * g.stall_time * rate
            r.check(tr[i2][0] - T >= wmin - 1, 'reached at tick %d, %d ticks after the SEEK: before '
                    'its speed window filled (slope_window %d readings and stall_time %.3f s, then '
                    'stall_time: %d ticks at one reading a tick)'
                    % (tr[i2][0], tr[i2][0] - T, g.slope_window, g.stall_time, wmin))
        check_braked(r, tr, 'after it')
    with ctx.row('R 6.12', '6.7', names[2]) as r:
        n = len(h.telemetry)
        m = seek_cmd(h, L, -v, 2 * rate, mode=1)
        if not r.eq(rname(m.result), 'ok', 'SEEK mode 1 link %d value %+.2f' % (L, -v)):
            raise Fail('SEEK answered %s' % rname(m.result))
        T = m.tick
        tr = seek_trace(ctx, h, T, n, sk_ended, 2.2, L, poll_ticks=1)
        i3 = check_seek_codes(r, tr, 'SEEK mode 1 link %d at tick %d' % (L, T), end=SK_REACHED)
        check_braked(r, tr, 'after it')
        ctx.pump.drain(ctx.ticks(60))
        st = h.state()
        x = st.measured_mean[i]
        if g is not None:
            bound = soft - sign * g.done_tolerance
            r.check((bound - x) * sign >= -3e-4, 'measured_mean %.5f after it: not inside the soft '
                    'limit %.5f by done_tolerance %.4f (%.5f)' % (x, soft, g.done_tolerance, bound))
            r.check((bound - x) * sign <= 3e-3, 'measured_mean %.5f after it: %.1f mm inside %.5f '
                    '(the soft limit by done_tolerance): it went on' % (x, (bound - x) * sign * 1e3,
                                                                        bound))
            early = [y for y in tr[:i3] if y[3] is None and (bound - y[2]) * sign > 3e-4] \
                if i3 is not None else []
            r.check(not early, 'STATE at tick %d gives %.5f, inside %.5f, and the seek code 1'
                    % (early[0][0], early[0][2], bound) if early else '')
        else:
            r.check((soft - x) * sign >= 0, 'measured_mean %.5f after it: not inside the soft limit '
                    '%.5f' % (x, soft))
        r.check(not st.status & (FAULTY | ST_STALL | ST_SENSOR), 'status %s' % sname(st.status))
    with ctx.row('', '6.7', names[3]) as r:
        now = [f32(x) for x in h.state().measured_mean]
        now[i] = min(max(now[i], f32(lo[i] + 2e-6)), f32(hi[i] - 2e-6))
        knots, kt = plan_link_move(ctx, now, L, at[i])
        s, _ = run_move(ctx, h, knots, kt, 'the move of link %d back to %.4f' % (L, at[i]))
        ctx.pump.drain(ctx.ticks(60))
        st = h.state()
        r.check(abs(st.measured_mean[i] - at[i]) <= 0.0015, 'link %d at %.5f, not within 1 mm of '
                '%.5f' % (L, st.measured_mean[i], at[i]))
        r.check(not st.status & FAULTY, 'status %s' % sname(st.status))
        h.cmd(OP_STOP)


def seek_cmd(h, link, value, timeout, mode=0):
    """SEEK link (1..4), value the duty with its sign, timeout [ticks]: its ACK."""
    f = h.command(OP_SEEK, knot_ticks=seek_kt(link, mode), program=timeout, value=value)
    if f is None:
        raise Fail('no answer to SEEK')
    return f.msg


UNCONFIGURED_ROWS = [
    ('R 5.14', 'unconfigured: WELCOME bit 22, robot hash 0, zero ranges, rate_hz'),
    ('R 5.14', 'unconfigured: STATE bit 22, its lengths 0'),
    ('R 5.14', 'unconfigured: every COMMAND but STATE answered state'),
    ('R 5.14', 'unconfigured: KNOTS answered state, nothing held'),
    ('R 5.14', 'unconfigured: no telemetry made'),
    ('R 5.11', 'unconfigured: a damaged record, another rate: value, unconfigured'),
    ('R 5.15', 'unconfigured: CONFIG of the record: ok, configured from then'),
]


def g_unconfigured(ctx):
    """R 5.14 and R 5.15 against a second DCU started without a configuration."""
    url = ctx.args.unconfigured_dcu
    if not url:
        why = ctx.args.no_unconfigured_dcu or 'no --unconfigured-dcu given'
        for req, name in UNCONFIGURED_ROWS:
            ctx.skip(req, '5.6', name, why)
        return
    args = argparse.Namespace(**vars(ctx.args))
    args.dcu = url
    u = Ctx(args, ctx.key)
    u.rows, u.skipped = ctx.rows, ctx.skipped     # one table
    ctx.subs.append(u)
    h = u.host('unconfigured')
    try:
        w = h.connect()
    except Fail as e:
        raise Fail('the unconfigured DCU at %s: %s' % (url, e))
    # timing: its own rate and speed; the telemetry and watchdog periods of the configured DCU
    # where its WELCOME gives none (R 5.14 gives only rate_hz: SPEC_QUESTIONS.md 31)
    t = Msg(w)
    for k in ('rate_hz', 'telemetry_ticks', 'watchdog_ticks'):
        if not t[k]:
            t[k] = ctx.W[k]
    if not (math.isfinite(t.speed) and t.speed > 0):
        t['speed'] = ctx.W.speed
    u.set_timing(t)
    u.W_frame = h.welcome_frame
    prog = new_program()
    try:
        with u.row('R 5.14', '5.6', UNCONFIGURED_ROWS[0][1]) as r:
            r.eq((w.major, w.minor), (MAJOR, MINOR), '(major, minor)')
            r.check(w.status & ST_UNCONFIGURED, 'status %s without unconfigured' % sname(w.status))
            r.eq(w.status & ~ST_DEFINED, 0, 'undefined status bits')
            r.eq(w.robot_hash, bytes(32), 'robot hash')
            r.eq(tuple(w.l_min) + tuple(w.l_max), (0.0,) * 8, '(l_min, l_max)')
            r.check(w.rate_hz > 0, 'rate_hz 0')
            r.eq(w.telemetry_seq, 0, 'telemetry_seq (no sample made since start-up)')
        h.send(HEARTBEAT, b'')
        with u.row('R 5.14', '5.6', UNCONFIGURED_ROWS[1][1]) as r:
            s = h.state()
            r.check(s.status & ST_UNCONFIGURED, 'status %s without unconfigured' % sname(s.status))
            r.check(s.status & ST_SESSION, 'status %s without session' % sname(s.status))
            for k in ('measured', 'measured_mean', 'reference'):
                r.eq(tuple(s[k]), (0.0,) * 4, k)
            r.eq(s.program, 0, 'program')
        with u.row('R 5.14', '5.6', UNCONFIGURED_ROWS[2][1]) as r:
            s0 = h.state()
            ops = ((OP_HOLD, {}), (OP_RESUME, {}), (OP_STOP, {}), (OP_ESTOP, {}),
                   (OP_CLEAR, {}), (OP_TURNTABLE, {'value': 0.0}),
                   (OP_BEGIN, {'program': prog, 'knot_ticks': 10}),
                   (OP_START, {'program': prog}),
                   (OP_LEASE, {'program': prog, 'knot_ticks': 100}), (OP_RELEASE, {}))
            if w.minor >= 2:            # (HOME and SEEK: minor 2, R 3.2)
                ops += ((OP_HOME, {'knot_ticks': HOME_CURRENT, 'program': 1000, 'value': 0.0}),
                        (OP_SEEK, {'knot_ticks': seek_kt(1), 'program': 100, 'value': 0.1}))
            for op, kw in ops:
                f = h.command(op, **kw)
                if r.check(f is not None, '%s not answered' % OP_NAMES[op]):
                    r.eq((f.type, f.msg.get('op'), rname(f.msg.get('result', 0))),
                         (ACK, op, 'state'), '%s: (type, op, result)' % OP_NAMES[op])
                    r.check(f.msg.status & ST_UNCONFIGURED, '%s: ACK status %s'
                            % (OP_NAMES[op], sname(f.msg.status)))
            s1 = h.state()
            r.check(not s1.status & (ST_ESTOP | ST_FAULT), 'status %s: ESTOP applied'
                    % sname(s1.status))
            r.check(s1.status & ST_SESSION, 'status %s: RELEASE applied' % sname(s1.status))
            r.eq(s1.program, 0, 'program: BEGIN applied')
            r.eq(s1.turntable_target, s0.turntable_target, 'turntable_target')
            r.errors += counter_errors(s0, s1)
        with u.row('R 5.14', '5.6', UNCONFIGURED_ROWS[3][1]) as r:
            k = h.knots(prog, 0, [(1.4, 1.5, 1.35, 0.9)])
            r.eq((k.program, rname(k.result)), (prog, 'state'), 'KNOTS_ACK (program, result)')
            s = h.state()
            r.eq((s.program, s.next, s.ring), (0, 0, 0), 'STATE (program, next, ring)')
        with u.row('R 5.14', '5.6', UNCONFIGURED_ROWS[4][1]) as r:
            s0 = h.state()
            u.pump.drain(u.ticks(max(10 * u.tt, 0.2 * u.rate)))
            s1 = h.state()
            r.eq(len(h.telemetry), 0, 'TELEMETRY frames received')
            r.eq(s1.telemetry_seq, s0.telemetry_seq, 'telemetry_seq %.0f ms of DCU time later'
                 % (1e3 * max(10 * u.tt, 0.2 * u.rate) / u.rate))
            # (whether an unconfigured DCU's tick runs is not said: SPEC_QUESTIONS.md 32)
        with u.row('R 5.11', '5.6', UNCONFIGURED_ROWS[5][1]) as r:
            b = bytearray(GOOD_RECORD)
            b[100] ^= 0x40
            for what, rec in (('A.4.23 (byte 100 changed)', bytes(b)),
                              ('rate_hz %g' % (w.rate_hz / 2),
                               record_with(GOOD_RECORD, 'rate_hz', w.rate_hz / 2))):
                cid = h.next_id
                a = h.config(rec)
                if cfg_answer(r, a, cid, 'value', what):
                    r.check(a.msg.status & ST_UNCONFIGURED, '%s: ACK status %s' %
                            (what, sname(a.msg.status)))
            s = h.state()
            r.check(s.status & ST_UNCONFIGURED, 'STATE status %s' % sname(s.status))
            w2 = welcome_of(u)
            r.eq(w2.robot_hash, bytes(32), "a new WELCOME's robot hash")
        with u.row('R 5.15', '5.6', UNCONFIGURED_ROWS[6][1]) as r:
            cid = h.next_id
            a = h.config(GOOD_RECORD)
            if cfg_answer(r, a, cid, 'ok', 'CONFIG of the record of config/paper.yaml'):
                r.check(not a.msg.status & ST_UNCONFIGURED, 'ACK status %s' % sname(a.msg.status))
            u.pump.drain(u.ticks(60 + 3 * u.tt))      # 50 readings for measured_mean
            s = h.state()
            gr = record_fields(GOOD_RECORD)
            r.check(not s.status & ST_UNCONFIGURED, 'STATE status %s' % sname(s.status))
            for i in range(4):
                r.check(gr.l_min[i] - 0.01 <= s.measured_mean[i] <= gr.l_max[i] + 0.01,
                        'measured_mean %s outside the ranges' % ['%.4f' % x for x in
                                                                 s.measured_mean])
            r.check(h.telemetry, 'no TELEMETRY to the current session once configured')
            r.check(all(not t.msg.status & ST_UNCONFIGURED for t in h.telemetry),
                    'TELEMETRY with status unconfigured')
            w3 = welcome_of(u)
            for d in welcome_vs_record(w3, GOOD_RECORD):
                r.fail('a new WELCOME: ' + d)
            r.check(not w3.status & ST_UNCONFIGURED, 'a new WELCOME status %s' % sname(w3.status))
            p2 = new_program()
            m = h.cmd(OP_BEGIN, program=p2, knot_ticks=10)
            r.eq(rname(m.result), 'ok', 'BEGIN once configured')
            at = [f32(x) for x in s.measured_mean]
            k = h.knots(p2, 0, [tuple(at)] * 2)
            r.eq(rname(k.result), 'ok', 'KNOTS at the measured lengths once configured')
            h.cmd(OP_STOP)
    finally:
        try:
            teardown(u)
        except (Fail, OSError):
            u.close_all()
        if u.serial is not None:
            u.serial.close()


# ---------------------------------------------------------------------------------------------
# Appendix A: the test vectors, recomputed

CANONICAL_KEYS = (['tripod-robot', 'OB', 'OA', 'OK', 'DK', 'l1.min', 'l1.max', 'l2.min', 'l2.max',
                   'l3.min', 'l3.max', 'l4.min', 'l4.max', 'force_max', 'speed_unloaded',
                   'speed_full_load', 'm', 'm_A', 'm_G', 'gravity', 'hinge_limits']
                  + ['hinge.%s.%s' % (h, f) for h in ('A', 'B', 'C', 'D', 'A4')
                     for f in ('enabled', 'axis0', 'axis1', 'axis2', 'half_angle')]
                  + ['singularity_threshold']
                  # version 2 (protocol 1.1): the sensors, then the DCU's settings (section 5.3)
                  + ['sensor.l%d.%s' % (i, f) for i in range(1, 5) for f in ('offset', 'gain')]
                  + ['sensor.valid_min', 'sensor.valid_max']
                  + ['dcu.' + k for k in (
                      'rate_hz', 'soft_margin', 'kp', 'contour', 'contour_start', 'contour_stop',
                      'done_tolerance', 'start_tolerance', 'ramp_time', 'starve_time',
                      'telemetry_period', 'watchdog', 'jump_max', 'stall.duty', 'stall.fraction',
                      'stall.time', 'hold_time', 'settle_time', 'lease_ramp_time', 'lease_max',
                      'knot_period_max', 'turntable.min', 'turntable.max', 'turntable.velocity',
                      'turntable.acceleration', 'epos.enabled', 'epos.encoder_counts_per_rev',
                      'epos.gear', 'epos.timeout', 'epos.poll')]
                  # version 3 (protocol 1.2): the turntable's homing, at the end (section 5.3)
                  + ['dcu.homing.' + k for k in (
                      'required', 'method', 'switch_speed', 'zero_speed', 'offset', 'timeout')])
CANONICAL_VERSION = 3
CANONICAL_BOOLEANS = ('hinge_limits', 'dcu.contour', 'dcu.epos.enabled',
                      'dcu.homing.required')                        # and hinge.*.enabled

# How A.4.21's record comes from the canonical text, as far as the text lets a reader see it
# (SPEC_QUESTIONS.md 29): record field <- key (as f32), or (key, 'ticks'): the key's seconds times
# dcu.rate_hz, rounded. Not checked: v_limit, knot_ticks_min, counts_per_rad,
# velocity_rpm_per_rad_s, accel_rpm_s_per_rad_s2, speed_window, slope_window (no key gives them).
RECORD_FROM_TEXT = (
    [('rate_hz', None, 'dcu.rate_hz')]
    + [('l_min', i, 'l%d.min' % (i + 1)) for i in range(4)]
    + [('l_max', i, 'l%d.max' % (i + 1)) for i in range(4)]
    + [('soft_margin', None, 'dcu.soft_margin'), ('v_nominal', None, 'speed_unloaded'),
       ('v_loaded', None, 'speed_full_load'), ('kp', None, 'dcu.kp'),
       ('contour_e0', None, 'dcu.contour_start'), ('contour_e1', None, 'dcu.contour_stop'),
       ('done_tolerance', None, 'dcu.done_tolerance'),
       ('start_tolerance', None, 'dcu.start_tolerance'), ('ramp_time', None, 'dcu.ramp_time'),
       ('starve_time', None, 'dcu.starve_time'),
       ('knot_ticks_max', None, ('dcu.knot_period_max', 'ticks')),
       ('telemetry_ticks', None, ('dcu.telemetry_period', 'ticks')),
       ('adc_valid_min', None, 'sensor.valid_min'), ('adc_valid_max', None, 'sensor.valid_max'),
       ('lease_ticks_max', None, ('dcu.lease_max', 'ticks'))]
    + [('adc_l0', i, 'sensor.l%d.offset' % (i + 1)) for i in range(4)]
    + [('adc_scale', i, 'sensor.l%d.gain' % (i + 1)) for i in range(4)]
    + [('jump_max', None, 'dcu.jump_max'), ('stall_duty', None, 'dcu.stall.duty'),
       ('stall_fraction', None, 'dcu.stall.fraction'), ('stall_time', None, 'dcu.stall.time'),
       ('hold_time', None, 'dcu.hold_time'), ('settle_time', None, 'dcu.settle_time'),
       ('watchdog_steps', None, ('dcu.watchdog', 'ticks')),
       ('lease_ramp_time', None, 'dcu.lease_ramp_time'),
       ('turntable_min', None, 'dcu.turntable.min'), ('turntable_max', None, 'dcu.turntable.max'),
       ('turntable_velocity', None, 'dcu.turntable.velocity'),
       ('turntable_acceleration', None, 'dcu.turntable.acceleration'),
       ('epos_timeout_ticks', None, ('dcu.epos.timeout', 'ticks')),
       ('epos_poll_ticks', None, ('dcu.epos.poll', 'ticks')),
       # version 2 of the record, text version 3 (protocol 1.2)
       ('home_switch_speed', None, 'dcu.homing.switch_speed'),
       ('home_zero_speed', None, 'dcu.homing.zero_speed')])


def record_vs_text(rec, vals):
    """The record's fields that are not the canonical text's values (RECORD_FROM_TEXT)."""
    f = record_fields(rec)
    out = []
    try:
        rate = float(vals['dcu.rate_hz'])
    except (KeyError, ValueError):
        return ['no dcu.rate_hz in the canonical text']
    for name, i, key in RECORD_FROM_TEXT:
        got = f[name] if i is None else f[name][i]
        k = key[0] if isinstance(key, tuple) else key
        if k not in vals:
            out.append('no %s in the canonical text' % k)
            continue
        x = float(vals[k])
        want = round(x * rate) if isinstance(key, tuple) else x
        if isinstance(got, float):
            ok = got == f32(want)
        else:
            ok = got == want
        if not ok:
            out.append('%s%s %r, the text\'s %s=%s gives %r' % (name, '' if i is None else '[%d]' % i,
                                                               got, k, vals[k], want))
    flags = (FLAG_CONTOUR if vals.get('dcu.contour') == '1' else 0) | \
        (FLAG_CONTROLLER if vals.get('dcu.epos.enabled') == '1' else 0) | \
        (FLAG_HOMING_REQUIRED if vals.get('dcu.homing.required') == '1' else 0)
    if f.flags != flags:
        out.append('flags 0x%x, the text gives 0x%x (contour, epos.enabled, homing.required)'
                   % (f.flags, flags))
    if f.version != RECORD_VERSION:
        out.append('version %d, not %d' % (f.version, RECORD_VERSION))
    return out

FIELD_ALIASES = {'nonce': 'nh', 'Nh': 'nh', 'Nd': 'nd', 'dcu_nonce': 'nd',
                 'robot hash': 'robot_hash', 'hash': 'robot_hash'}
NAMED_VALUES = {'op': {v.lower(): k for k, v in OP_NAMES.items()},
                'result': {v: i for i, v in enumerate(RESULTS)},
                'reason': {'challenge': 1, 'version': 2, 'hello': 3}}


def text_blocks(text):
    """The fenced blocks marked ```text, each as its list of lines."""
    blocks, cur = [], None
    for line in text.split('\n'):
        s = line.strip()
        if cur is None:
            if s.startswith('```') and s[3:].strip().lower() == 'text':
                cur = []
        elif s.startswith('```'):
            blocks.append(cur)
            cur = None
        else:
            cur.append(line.rstrip('\r'))
    return blocks


def parse_int(v):
    return int(v, 0)


def field_matches(msg, name, value):
    """(ok, reason) for a 'field NAME VALUE' line against the decoded message."""
    m = re.fullmatch(r'knot(\d+)', name)
    if m and 'knots' in msg:
        i = int(m.group(1))
        if i >= len(msg.knots):
            return False, '%s: the frame has %d knots' % (name, len(msg.knots))
        got = msg.knots[i]
        key = name
    else:
        key = FIELD_ALIASES.get(name, name)
        key = key.lower() if key.lower() in msg else key
        if key not in msg:
            return False, 'no field %r in this message (section 5)' % name
        got = msg[key]
    try:
        if isinstance(got, bytes):
            if key == 'firmware' and not re.fullmatch(r'(0x)?[0-9a-fA-F]*', value):
                want = value.strip('"').encode().ljust(16, b'\0')
            else:
                want = bytes.fromhex(value.replace(' ', '').removeprefix('0x'))
        elif isinstance(got, (tuple, list)):
            parts = [p for p in re.split(r'[,\s]+', value.strip('[]() ')) if p]
            want = tuple(float(p) for p in parts)
            return (len(want) == len(got) and all(f32(a) == f32(b) for a, b in zip(got, want)),
                    '%s %s, the payload has %s' % (name, value, ','.join('%.9g' % g for g in got)))
        elif isinstance(got, float):
            want = float(value)
            ok = f32(want) == got or (math.isnan(want) and math.isnan(got))
            return ok, '%s %s, the payload has %r' % (name, value, got)
        else:
            named = NAMED_VALUES.get(key, {})
            words = value.split()
            if len(words) == 2 and named:         # "8 begin": the number and its name
                if named.get(words[1].lower(), int(words[0], 0)) != int(words[0], 0) and \
                        not (words[1] == '?' and int(words[0], 0) not in named.values()):
                    return False, '%s %s: the number and the name disagree' % (name, value)
                want = int(words[0], 0)
            elif value.lower() in named:
                want = named[value.lower()]
            else:
                want = parse_int(value)
    except (ValueError, KeyError) as e:
        return False, 'field %s: cannot read %r (%s)' % (name, value, e)
    return got == want, '%s %s, the payload has %s' % (name, value, fmt(got))


def run_vectors(path):
    try:
        with open(path, encoding='utf-8') as fh:
            text = fh.read()
    except OSError as e:
        raise UsageError('%s: %s' % (path, e.strerror))
    ctx = VectorCtx()

    def vec(r, computed, given, what):
        return r.check(computed == given, '%s: recomputed %s, the vector gives %s'
                       % (what, fmt(computed), fmt(given)))
    print('test vectors of %s, recomputed' % path)
    print('%-7s %-5s %-64s %s' % ('req', 'sec', 'check', 'result'))
    print('-' * 84)
    with ctx.row('', '1', 'CRC-32 check value 0xCBF43926 (own table and zlib)') as r:
        r.eq(crc32_own(b'123456789'), 0xCBF43926, 'own table')
        r.eq(crc32(b'123456789'), 0xCBF43926, 'zlib')
    blocks = text_blocks(text)
    key = robot_text = robot_hash = None
    nh = nd = session = None
    frames = []
    refused = []
    for b in blocks:
        kv = {}
        fields = []
        for line in b:
            name, _, value = line.strip().partition(' ')
            if name == 'field':
                fname, _, fval = value.partition(' ')
                fields.append((fname, fval.strip()))
            elif name:
                kv.setdefault(name, value.strip())
        if b and b[0].startswith('tripod-robot='):
            robot_text = ''.join(line + '\n' for line in b)
        elif 'name' in kv and 'frame' in kv:
            frames.append((kv, fields))
        else:
            for k in ('refused_crc', 'refused_mac', 'refused_malformed', 'refused_replay'):
                if k in kv:
                    refused.append((k, kv[k]))
            if 'key' in kv:
                key = kv['key']
            if 'robot_hash' in kv:
                robot_hash = kv['robot_hash']
            if 'Nh' in kv and 'Nd' in kv:
                nh, nd, session = kv['Nh'], kv['Nd'], kv.get('session')
    with ctx.row('', 'A', 'the key: 64 lowercase hex digits') as r:
        r.check(key is not None and re.fullmatch(r'[0-9a-f]{64}', key or ''),
                'no "key <64 hex>" block' if key is None else 'key %r' % key)
    kb = bytes.fromhex(key) if key and re.fullmatch(r'[0-9a-f]{64}', key) else None
    with ctx.row('', '5.3', 'canonical text: the keys of 5.3, in order, no spaces') as r:
        if r.check(robot_text is not None, 'no block starting tripod-robot='):
            r.eq(robot_text.split('\n')[0], 'tripod-robot=%d' % CANONICAL_VERSION, 'the first line')
            lines = robot_text[:-1].split('\n')
            keys = [ln.partition('=')[0] for ln in lines]
            if keys != CANONICAL_KEYS:
                i = next((j for j, (a, b) in enumerate(zip(keys, CANONICAL_KEYS)) if a != b),
                         min(len(keys), len(CANONICAL_KEYS)))
                r.fail('key %d is %r, 5.3 gives %r' % (i + 1, keys[i] if i < len(keys) else None,
                                                      CANONICAL_KEYS[i] if i < len(CANONICAL_KEYS)
                                                      else None))
            r.check(all('=' in ln and ' ' not in ln and '\t' not in ln for ln in lines),
                    'a line not key=value without spaces')
            r.check(all(c < 0x80 for c in robot_text.encode()), 'not ASCII')
    with ctx.row('', '5.3', 'canonical text: numbers as %.17g, booleans 1/0, axes normalised') as r:
        if robot_text is not None:
            vals = dict(ln.partition('=')[::2] for ln in robot_text[:-1].split('\n'))
            for k, v in vals.items():
                if k == 'tripod-robot':
                    continue
                if k in CANONICAL_BOOLEANS or k.endswith('.enabled'):
                    r.check(v in ('0', '1'), '%s=%s: not 0 or 1' % (k, v))
                    continue
                try:
                    x = float(v)
                except ValueError:
                    r.fail('%s=%s: not a number' % (k, v))
                    continue
                r.check('%.17g' % x == v, '%s=%s: %%.17g prints %s' % (k, v, '%.17g' % x))
            for hg in ('A', 'B', 'C', 'D', 'A4'):
                try:
                    ax = [float(vals['hinge.%s.axis%d' % (hg, i)]) for i in range(3)]
                except (KeyError, ValueError):
                    continue
                norm = math.sqrt(sum(a * a for a in ax))
                r.check(abs(norm - 1.0) < 4e-16 * 4, 'hinge %s axis norm %.17g' % (hg, norm))
    with ctx.row('', '5.3', 'robot hash = SHA-256 of the canonical text') as r:
        if r.check(robot_text is not None and robot_hash is not None,
                   'no canonical text or no robot_hash line'):
            vec(r, hashlib.sha256(robot_text.encode()).hexdigest(), robot_hash.lower(),
                'SHA-256')
    with ctx.row('R 4.7', '4.1', 'session id S from Nh and Nd under the key') as r:
        if r.check(nh and nd and session and kb, 'no "Nh / Nd / session" block (or no key)'):
            s = session_id(kb, bytes.fromhex(nh), bytes.fromhex(nd))
            vec(r, '0x%016x' % s, session.lower(), 'S')
    with ctx.row('', 'A.2', "the canonical text's length: the appendix's figure") as r:
        m = re.search(r'canonical text[^\n]*?, (\d+) bytes', text)
        if r.check(m and robot_text is not None, 'no "canonical text ..., N bytes" or no text'):
            r.eq(len(robot_text.encode()), int(m.group(1)), 'bytes')
    with ctx.row('', 'A', 'frame vectors present') as r:
        r.check(frames, 'no frame block (lines name, direction, type, ..., frame, cobs)')
    last_seq = {}
    for i, (kv, fields) in enumerate(frames):
        name = kv.get('name', '?')
        with ctx.row('R 1.1', '1', 'vector %d %s (%s): tag, crc, frame, cobs, fields'
                     % (i + 1, name, kv.get('direction', '?'))) as r:
            try:
                typ = parse_int(kv['type'])
                ses = parse_int(kv['session'])
                seq = parse_int(kv['seq'])
                payload = bytes.fromhex(kv.get('payload', ''))
                tag = bytes.fromhex(kv['tag'])
                crc = parse_int(kv['crc'])
                frame = bytes.fromhex(kv['frame'])
                cobs = bytes.fromhex(kv['cobs'])
            except (KeyError, ValueError) as e:
                r.fail('cannot read the block: %s' % e)
                continue
            r.eq(TYPE_NAMES.get(typ), name, 'the name of type 0x%02x' % typ)
            d = kv.get('direction')
            r.eq(d, 'host->dcu' if typ < 0x80 else 'dcu->host', 'direction')
            body = HEADER.pack(MAJOR, typ, len(payload), ses, seq) + payload
            if kb is not None:
                vec(r, mac(kb, body).hex(), tag.hex(), 'tag')
            vec(r, '0x%08x' % crc32(body + tag), '0x%08x' % crc, 'crc (zlib)')
            vec(r, '0x%08x' % crc32_own(body + tag), '0x%08x' % crc, 'crc (own table)')
            want = body + tag + struct.pack('<I', crc)
            vec(r, want.hex(), frame.hex(), 'frame')
            vec(r, (b'\0' + cobs_encode(want) + b'\0').hex(), cobs.hex(), 'cobs')
            if cobs[:1] == b'\0' and cobs[-1:] == b'\0':
                r.check(cobs_decode(cobs[1:-1]) == frame, 'cobs does not decode to the frame')
                r.check(b'\0' not in cobs[1:-1], 'a zero inside the encoding')
            if kb is not None:
                f, why = check_frame(kb, frame, HOST_TYPES if typ < 0x80 else DCU_TYPES)
                r.check(f is not None, 'the frame does not pass section 2: %s' % why)
            if typ in (HELLO, CHALLENGE):
                r.eq((ses, seq), (0, 0), '(session, seq) of %s' % name)
            elif session:
                r.eq('0x%016x' % ses, session.lower(), 'session')
                d_key = typ >= 0x80
                r.check(seq > last_seq.get(d_key, 0), 'seq %d after %d' % (seq,
                                                                         last_seq.get(d_key, 0)))
                last_seq[d_key] = seq
            if typ == WELCOME and len(payload) == 168:
                m = decode_msg(typ, payload)
                if nd:
                    r.eq(m.nd.hex(), nd.lower(), "WELCOME's Nd")
                if nh:
                    r.eq(m.nh.hex(), nh.lower(), "WELCOME's Nh")
                if robot_hash:
                    r.eq(m.robot_hash.hex(), robot_hash.lower(), "WELCOME's robot hash")
                if session:
                    r.eq(seq, 1, "WELCOME's seq")
            if fields:
                try:
                    m = decode_msg(typ, payload)
                except struct.error as e:
                    r.fail('payload does not decode: %s' % e)
                    continue
                for fname, fval in fields:
                    ok, why = field_matches(m, fname, fval)
                    r.check(ok, why)
    config_rows(ctx, frames, robot_text, robot_hash)
    vector_homing_rows(ctx, frames)
    known = []
    for kv, _ in frames:
        try:
            known.append(bytes.fromhex(kv['frame']))
        except ValueError:
            pass
    for k, hx in refused:
        with ctx.row('R 2.1', '2', 'a frame to refuse, %s: refused so, a byte off a vector' % k) as r:
            try:
                fr = bytes.fromhex(hx)
            except ValueError:
                r.fail('not hexadecimal')
                continue
            if kb is not None:
                f, why = check_frame(kb, fr, HOST_TYPES + DCU_TYPES)
                r.check(f is None and why.split(':')[0] == k[len('refused_'):],
                        'section 2 gives %s' % (why or 'accepted'))
            near = [g for g in known if len(g) == len(fr)
                    and sum(a != b for a, b in zip(g[:-4], fr[:-4])) + (g[-4:] != fr[-4:]
                                                                         and k == 'refused_crc')
                    == 1]
            r.check(near, 'no frame vector from which it differs in one byte (CRC aside)')
    passed, failed = ctx.summary()
    print('-' * 84)
    print('%d passed, %d failed' % (passed, failed))
    return 0 if failed == 0 and passed > 0 else 1


def config_rows(ctx, frames, robot_text, robot_hash):
    """Appendix A's CONFIG frames (section 5.6) against their ACKs, the canonical text and the
    WELCOME; the ACKs' ticks."""
    msgs = []
    for kv, _ in frames:
        try:
            typ = parse_int(kv['type'])
            msgs.append((typ, parse_int(kv['seq']), decode_msg(typ, bytes.fromhex(kv.get('payload', '')))))
        except (KeyError, ValueError, struct.error):
            msgs.append((None, None, None))
    welcome = next((m for t, _, m in msgs if t == WELCOME), None)
    vals = {}
    if robot_text is not None:
        vals = dict(ln.partition('=')[::2] for ln in robot_text[:-1].split('\n'))
    configs = [(i, m) for i, (t, _, m) in enumerate(msgs) if t == CONFIG]
    with ctx.row('', 'A.4', 'CONFIG vectors present, each with its ACK (op 12)') as r:
        r.check(configs, 'no CONFIG frame')
    good = None
    for i, m in configs:
        a = next((x for t, _, x in msgs[i + 1:] if t == ACK and x.id == m.id), None)
        with ctx.row('R 5.11', '5.6', 'vector %d CONFIG id %d: the record checks as its ACK says'
                     % (i + 1, m.id)) as r:
            if not r.check(a is not None, 'no ACK of id %d after it' % m.id):
                continue
            r.eq(a.op, OP_CONFIGURE, 'the ACK\'s op')
            probs = record_problems(m.record, welcome.rate_hz if welcome else None)
            if a.result == OK:
                r.check(not probs, 'answered ok, but the record: %s' % '; '.join(probs))
                good = good or m.record
            elif a.result == VALUE:
                r.check(probs, 'answered value, but this suite finds nothing wrong in the record')
            else:
                r.fail('answered %s' % rname(a.result))
            r.eq(m.reserved, 0, 'the CONFIG\'s reserved u32')
    with ctx.row('R 5.13', '5.6', "the record taken is the suite's copy, with A.2's robot hash") as r:
        if r.check(good is not None, 'no CONFIG answered ok'):
            r.check(good == GOOD_RECORD, "the record differs from the suite's copy of A.4.21 (bytes "
                    "%s)" % [j for j in range(RECORD_SIZE) if good[j] != GOOD_RECORD[j]][:8])
            if robot_hash:
                r.eq(record_fields(good).robot_hash.hex(), robot_hash.lower(), 'its robot hash')
    with ctx.row('', '5.6', "the record taken: the canonical text's values (as read, Q 29)") as r:
        if r.check(good is not None and vals, 'no record taken, or no canonical text'):
            for d in record_vs_text(good, vals):
                r.fail(d)
    with ctx.row('R 5.13', '5.3', "the WELCOME gives the record's fields (ranges, limits, hash)") as r:
        if r.check(good is not None and welcome is not None, 'no record taken, or no WELCOME'):
            for d in welcome_vs_record(welcome, good):
                r.fail(d)
    with ctx.row('', '5.2', "the ACKs' ticks do not go back (answers again aside)") as r:
        last, seen = None, set()
        for i, (t, _, m) in enumerate(msgs):
            if t not in (ACK, STATE):
                continue
            if t == ACK and m.id in seen:
                continue            # an answer again (R 4.16: the first's tick)
            seen.add(m.id)
            if last is not None and m.tick < last[1]:
                r.fail('vector %d %s id %d (%s) at tick %d, after vector %d at tick %d'
                       % (i + 1, TYPE_NAMES[t], m.id, rname(m.get('result', 0)), m.tick,
                          last[0] + 1, last[1]))
            if last is None or m.tick >= last[1]:
                last = (i, m.tick)


def vector_homing_rows(ctx, frames):
    """Protocol 1.2 in Appendix A: every status word's bits (the homing code 0..6, section 5.5),
    and the HOME exchange (section 6.6, R 6.7, R 3.2)."""
    msgs = []
    for kv, _ in frames:
        try:
            typ = parse_int(kv['type'])
            msgs.append((typ, decode_msg(typ, bytes.fromhex(kv.get('payload', '')))))
        except (KeyError, ValueError, struct.error):
            msgs.append((None, None))
    with ctx.row('R 0.1', '5.5', 'every status word: undefined bits 0, the homing code 0..6') as r:
        n = 0
        for i, (t, m) in enumerate(msgs):
            if m is None or 'status' not in m or t not in (WELCOME, ACK, STATE, TELEMETRY):
                continue
            n += 1
            r.check(not m.status & ~ST_DEFINED, 'vector %d %s: status %s, undefined bits set'
                    % (i + 1, TYPE_NAMES[t], sname(m.status)))
            r.check(homing(m.status) <= H_ABORTED, 'vector %d %s: homing code %d'
                    % (i + 1, TYPE_NAMES[t], homing(m.status)))
        r.check(n, 'no status word')
    hello = next((m for t, m in msgs if t == HELLO and m.challenge), None)
    welcome = next((m for t, m in msgs if t == WELCOME), None)
    homes = [(i, m) for i, (t, m) in enumerate(msgs) if t == COMMAND and m.op == OP_HOME]
    with ctx.row('', 'A.4', 'a HOME vector present (minor 2), with its ACK (op 13)') as r:
        r.check(homes, 'no COMMAND op 13')
    for i, m in homes:
        with ctx.row('R 6.7', '6.6', 'vector %d HOME id %d: its fields, its ACK, a later STATE'
                     % (i + 1, m.id)) as r:
            if r.check(welcome is not None and hello is not None, 'no HELLO or WELCOME'):
                r.check(min(hello.minor, welcome.minor) >= 2, 'HOME in a session of minors %d '
                        '(HELLO) and %d (WELCOME): R 3.2' % (hello.minor, welcome.minor))
            r.check(m.knot_ticks in HOME_METHODS, 'method (knot_ticks) %d' % m.knot_ticks)
            r.check(m.program != 0, 'time-out (program) 0')
            if welcome is not None:
                r.check(math.isfinite(m.value) and welcome.turntable_min <= m.value
                        <= welcome.turntable_max, 'value %r outside [turntable_min, '
                        'turntable_max]' % m.value)
            j, a = next(((j, x) for j, (t, x) in enumerate(msgs[i + 1:], i + 1)
                         if t == ACK and x.id == m.id), (None, None))
            if not r.check(a is not None, 'no ACK of id %d after it' % m.id):
                continue
            r.eq((a.op, rname(a.result)), (OP_HOME, 'ok'), "the ACK's (op, result)")
            later = next(((k, x) for k, (t, x) in enumerate(msgs[j + 1:], j + 1)
                          if t in (STATE, TELEMETRY) and x.tick > a.tick), (None, None))
            if r.check(later[1] is not None, 'no STATE or TELEMETRY of a later tick than the ACK'):
                code = homing(later[1].status)
                r.check(code == H_HOMING or code in H_ENDS, 'vector %d (tick %d, after the ACK '
                        'at tick %d): homing code %s, expected 2 homing or an end'
                        % (later[0] + 1, later[1].tick, a.tick, hname(code)))


class VectorCtx(Ctx):
    def __init__(self):             # pylint: disable=super-init-not-called
        self.rows = []
        self.skipped = []
        self.max_gap = 0.0
        self.W = None


GROUPS = [
    # name, requirement tags (for --only), function, slow
    ('welcome', 'R 3.3 R 4.8 R 0.1 5.3 9', g_welcome, False),
    ('handshake', 'R 4.1 R 4.2 R 4.3 R 4.4 R 4.5 R 4.6 R 3.1 R 3.3 R 1.2 R 0.2', g_handshake, False),
    ('refusals', 'R 1.2 R 1.4 R 1.5 R 1.7 R 2.1 R 5.1 R 5.2 1.1', g_refusals, False),
    ('replay', 'R 4.18 R 4.19 R 4.20', g_replay, False),
    ('sessions', 'R 4.7 R 4.11 R 4.12 R 4.13 R 4.15 R 4.16 R 7.2 R 6.2', g_sessions, False),
    ('commands', 'R 6.1 R 6.2 R 6.3 R 0.1 R 0.2', g_commands, False),
    ('knots', 'R 6.4 R 6.6 R 9.1', g_knots, False),
    ('program', 'R 6.1 R 6.4 R 6.5 8 6.2 lease', g_program, False),
    ('telemetry', 'R 8.1 R 8.2 R 8.3 8', g_telemetry, False),
    ('watchdog', 'R 7.2 R 7.3 7', g_watchdog, False),
    ('seek', 'R 6.1 R 6.2 R 6.11 R 6.12 R 6.13 6.7 SEEK', g_seek, False),
    ('config', 'R 5.1 R 5.10 R 5.11 R 5.12 R 5.13 5.6 CONFIG', g_config, False),
    ('homing', 'R 6.1 R 6.7 R 6.8 R 6.9 R 6.10 R 5.11 R 5.13 6.6 HOME', g_homing, False),
    ('unconfigured', 'R 5.14 R 5.15 R 5.11 5.6 CONFIG', g_unconfigured, False),
]


def read_key(path):
    try:
        st = os.stat(path)
    except OSError as e:
        raise UsageError('key file %s: %s' % (path, e.strerror))
    if st.st_mode & 0o077:
        raise UsageError('key file %s: mode %04o lets its group or others read or write it '
                         '(R 1.3); chmod 600 it' % (path, stat.S_IMODE(st.st_mode)))
    try:
        with open(path, 'rb') as fh:
            text = fh.read(200)
    except OSError as e:
        raise UsageError('key file %s: %s' % (path, e.strerror))
    if not re.fullmatch(rb'[0-9a-f]{64}\n', text):
        raise UsageError('key file %s: expected 64 lowercase hexadecimal digits and a newline'
                         % path)
    return bytes.fromhex(text[:64].decode())


def run_dcu(args):
    key = read_key(args.key)
    ctx = Ctx(args, key)
    if args.unconfigured_dcu:       # (its URL checked now, not when its rows come)
        Ctx(argparse.Namespace(**dict(vars(args), dcu=args.unconfigured_dcu)), key)
    print('conformance of %s to protocol 1.2 (docs/protocol.md)' % args.dcu, flush=True)
    if args.unconfigured_dcu:
        print('the rows of a DCU with no configuration (R 5.14, R 5.15) against %s'
              % args.unconfigured_dcu, flush=True)
    # the first session: the DCU's timing for every timer of the suite
    try:
        h = ctx.host('first')
        w = h.connect()
    except Fail as e:
        # (a row of its own: a DCU that answers, but not as the handshake requires, fails R 4.4-4.8)
        print('%-7s %-5s %-64s %s' % ('req', 'sec', 'check', 'result'))
        print('-' * 84)
        print('%-7s %-5s %-64s %s' % ('R 4.4', '4.1', 'the first handshake: HELLO, CHALLENGE, HELLO, WELCOME',
                                      'FAIL: %s' % e))
        print('-' * 84)
        print('0 passed, 1 failed')
        print('error: the DCU at %s cannot be reached: %s' % (args.dcu, e), file=sys.stderr)
        return 1
    except OSError as e:
        print('error: the DCU at %s cannot be reached: %s' % (args.dcu, e.strerror or e),
              file=sys.stderr)
        return 1
    ctx.W_frame = h.welcome_frame
    ctx.W_nh = h.nh
    try:
        ctx.set_timing(w)
    except Fail as e:
        print('error: %s' % e, file=sys.stderr)
        return 1
    print('firmware %r, rate %d Hz, speed %g, watchdog %d ticks, telemetry every %d ticks'
          % (w.firmware.rstrip(b'\0').decode('ascii', 'replace'), w.rate_hz, w.speed,
             w.watchdog_ticks, w.telemetry_ticks), flush=True)
    h.close()
    print('%-7s %-5s %-64s %s' % ('req', 'sec', 'check', 'result'))
    print('-' * 84)
    pattern = re.compile(args.only, re.I) if args.only else None
    t0 = time.monotonic()
    for name, tags, fn, slow in GROUPS:
        if pattern and not (pattern.search(name) or pattern.search(tags)):
            continue
        if slow and args.skip_slow:
            continue
        try:
            fn(ctx)
        except Fail as e:
            ctx.record('', '', '%s: aborted' % name, [str(e)])
        except OSError as e:
            ctx.record('', '', '%s: aborted' % name, ['%s' % e])
        except Exception as e:          # a DCU that makes the suite trip is failing it
            if os.environ.get('CONFORMANCE_DEBUG'):
                import traceback
                traceback.print_exc()
            ctx.record('', '', '%s: aborted' % name, ['internal error: %s: %s'
                                                      % (type(e).__name__, e)])
        finally:
            try:
                teardown(ctx)
            except (Fail, OSError):
                ctx.close_all()
        if os.environ.get('CONFORMANCE_TIMES'):
            print('  [%s done at %.1f s]' % (name, time.monotonic() - t0), flush=True)
    final_rows(ctx)
    for u in ctx.subs:
        final_rows(u, ' (the unconfigured DCU)')
    passed, failed = ctx.summary()
    print('-' * 84)
    print('%d passed, %d failed%s' % (passed, failed, ', %d skipped' % len(ctx.skipped)
                                      if ctx.skipped else ''))
    return 0 if failed == 0 and passed > 0 else 1


def final_rows(ctx, of=''):
    """What the host saw of every DCU frame during the run."""
    pump = ctx.pump
    with ctx.row('R 1.1', '1', "every DCU frame: size, CRC, tag, major, type's size" + of) as r:
        for why, hx in pump.bad[:3]:
            r.fail('a DCU frame refused (%s): %s...' % (why, hx[:40]))
    with ctx.row('R 4.17', '4.5', "the DCU's sequence numbers increase in each session" + of) as r:
        for h in ctx.all_hosts:
            for v in h.seq_violations[:2]:
                r.fail(v)
    if ctx.kind == 'serial' and ctx.serial is not None:
        with ctx.row('R 1.6', '1.1', "a zero byte before and after each of the DCU's frames" + of) as r:
            for req, text in ctx.serial.violations:
                if req == 'R 1.6':
                    r.fail(text)
        with ctx.row('', '1.1', "the DCU's COBS encodings canonical, at most 563 bytes" + of) as r:
            r.check(ctx.serial.canonical_checked > 0, 'no frame received over the line')
            for req, text in ctx.serial.violations:
                if req != 'R 1.6':
                    r.fail(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description='A conformance suite for the host <-> DCU protocol '
                                 '1.2 (docs/protocol.md)')
    ap.add_argument('--dcu', help='udp://127.0.0.1:PORT or serial:///path/to/pty')
    ap.add_argument('--unconfigured-dcu', metavar='URL',
                    help='a second DCU, started without a configuration (dcu-sim --unconfigured), '
                    'for the rows of R 5.14 and R 5.15; the suite configures it (use it once)')
    ap.add_argument('--no-unconfigured-dcu', metavar='WHY',
                    help='no such DCU: the R 5.14/5.15 rows are skipped, and WHY printed')
    ap.add_argument('--key', help='the key file (64 lowercase hex digits and a newline, 0600)')
    ap.add_argument('--only', help='run only the groups whose name or requirements match')
    ap.add_argument('--skip-slow', action='store_true', help='skip the long checks')
    ap.add_argument('--vectors', help='check the test vectors of Appendix A only (no DCU)')

    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    self_check_crc()
    try:
        if args.vectors:
            if args.dcu:
                raise UsageError('--vectors takes no --dcu')
            return run_vectors(args.vectors)
        if not args.dcu or not args.key:
            raise UsageError('--dcu and --key are needed (or --vectors FILE)')
        if args.unconfigured_dcu and args.no_unconfigured_dcu:
            raise UsageError('--unconfigured-dcu and --no-unconfigured-dcu exclude each other')
        if args.unconfigured_dcu and args.unconfigured_dcu == args.dcu:
            raise UsageError('--unconfigured-dcu is the --dcu: it must be a second DCU')
        if args.only:
            try:
                re.compile(args.only)
            except re.error as e:
                raise UsageError('--only %s: %s' % (args.only, e))
        return run_dcu(args)
    except UsageError as e:
        print('conformance.py: error: %s' % e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
