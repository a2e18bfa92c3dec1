"""The client of the operator's station (`tripod station`, docs/station.md), in pure Python.

HTTP/1.1 through http.client with the station's token on every request; the telemetry stream through a
small WebSocket client of its own (RFC 6455, text frames, no extensions) on a plain socket. Every wait is
bounded: each request has a timeout, and every loop here ends within the time it is given.

    st = tripod.Station()                       # the station running on this machine (its station.json)
    st = tripod.Station("http://127.0.0.1:8765", token_file="station.token")
    pv = st.move(to=[0.1, 1.4, 0.2])            # a preview: nothing moves
    rec = st.go(pv["preview"], wait=True)       # run it, wait for its end: the move's record
    st.hold(); st.resume(); st.stop(); st.estop(); st.clear()
    rec = st.jog(rod=1, speed=0.5, duration=1)  # confirmed every 20 ms while it runs
    with st.stream() as s:                      # the telemetry and the events
        for msg in s.messages(timeout=2): ...

A refusal raises tripod.Error with the station's one-line "error" (what `tripod move` and the others
print), .code its code word ("state", "unreachable", ...), .status the HTTP status and .answer the whole
answer (a target outside the service area carries its "nearest").
"""

import base64
import hashlib
import http.client
import json
import os
import select
import socket
import struct
import threading
import time
import urllib.parse

from ._tripod import Error

__all__ = ["Station", "Stream", "Jog", "runtime_dir"]

_WS_GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


def _error(message, code, status=None, answer=None):
    e = Error(message)
    e.code = code
    e.status = status
    e.answer = answer
    return e


def runtime_dir():
    """The station's runtime folder: $XDG_RUNTIME_DIR/tripod, or /tmp/tripod-UID."""
    x = os.environ.get("XDG_RUNTIME_DIR")
    return os.path.join(x, "tripod") if x else "/tmp/tripod-%d" % os.getuid()


def _alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def running_station():
    """The running station's record on this machine ({url, pid, dcu, token_file, log}), or None."""
    path = os.path.join(runtime_dir(), "station.json")
    try:
        with open(path) as f:
            rec = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or not isinstance(rec.get("pid"), int) or not _alive(rec["pid"]):
        return None
    return rec


def _read_token(path):
    try:
        st = os.stat(path)
    except OSError as e:
        raise _error("%s: %s (the station writes its token there)" % (path, os.strerror(e.errno)), "token") from None
    if st.st_mode & 0o077:
        raise _error("%s: others may read it (a token file is mode 0600)" % path, "token")
    with open(path) as f:
        t = f.read(4096).strip()
    if not t:
        raise _error("%s: empty" % path, "token")
    return t


class Station:
    """A client of one station. url: http://HOST:PORT (default: the station running on this machine);
    token or token_file (default: the one the station wrote); timeout: each request's [s]."""

    def __init__(self, url=None, token=None, token_file=None, timeout=15.0, client="tripod-python"):
        if url is None:
            rec = running_station()
            if rec is None:
                raise _error("no station runs on this machine (tripod station --dcu URL --key FILE starts one; or give url)",
                             "connection")
            url = rec["url"]
            if token is None and token_file is None and isinstance(rec.get("token_file"), str):
                token_file = rec["token_file"]
        u = urllib.parse.urlsplit(url)
        if u.scheme != "http" or not u.hostname or not u.port:
            raise _error("url: expected http://HOST:PORT, got '%s'" % url, "value")
        self.url = "http://%s:%d" % (u.hostname, u.port)
        self.host, self.port = u.hostname, u.port
        if token is None:
            token = _read_token(token_file or os.path.join(runtime_dir(), "station.token"))
        self.token = token
        self.timeout = float(timeout)
        self.client = client
        self._conn = None
        self._lock = threading.Lock()

    # ---- requests ------------------------------------------------------------------------------------
    def _headers(self, body):
        h = {"Host": "%s:%d" % (self.host, self.port), "Authorization": "Bearer " + self.token,
             "X-Tripod-Client": self.client, "Connection": "keep-alive"}
        if body is not None:
            h["Content-Type"] = "application/json"
        return h

    def request(self, method, path, body=None, timeout=None, check=True):
        """One request to /api/v1/PATH: the answer (a dict). check: a status other than 200 raises tripod.Error."""
        data = None if body is None else json.dumps(body).encode()
        with self._lock:
            for attempt in (0, 1):
                if self._conn is None:
                    self._conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout or self.timeout)
                else:
                    self._conn.timeout = timeout or self.timeout
                    if self._conn.sock is not None:
                        self._conn.sock.settimeout(timeout or self.timeout)
                try:
                    self._conn.request(method, "/api/v1/" + path, body=data, headers=self._headers(body))
                    resp = self._conn.getresponse()
                    raw = resp.read()
                    status = resp.status
                    if resp.getheader("Connection", "").lower() == "close":
                        self._close()
                    break
                except (ConnectionError, http.client.RemoteDisconnected, http.client.BadStatusLine) as e:
                    # a kept-alive connection the station closed (10 s of silence): once more on a new one
                    self._close()
                    if attempt == 1:
                        raise _error("no station at %s (%s)" % (self.url, e), "connection") from None
                except (OSError, http.client.HTTPException) as e:
                    self._close()
                    raise _error("no station at %s (%s)" % (self.url, e), "connection") from None
        try:
            answer = json.loads(raw)
        except ValueError:
            answer = None
        if not isinstance(answer, dict):
            raise _error("the station's answer is not JSON", "connection", status)
        if check and status != 200:
            raise _error(answer.get("error", "HTTP %d" % status), answer.get("code", "http"), status, answer)
        return answer

    def _close(self):
        if self._conn is not None:
            try:
                self._conn.close()
            except OSError:
                pass
            self._conn = None

    def close(self):
        with self._lock:
            self._close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def post(self, path, body=None, **kw):
        return self.request("POST", path, {} if body is None else body, **kw)

    # ---- state ---------------------------------------------------------------------------------------
    def status(self):
        """The state in words, the measured machine, the move, the link, the clients (GET status)."""
        return self.get("status")

    def version(self):
        return self.get("version")

    def points(self):
        return self.get("points")["points"]

    def teach(self, name):
        return self.post("teach", {"name": name})

    def record(self, move):
        """A move's or a jog's record (GET moves/N)."""
        return self.get("moves/%d" % int(move))

    def wait_status(self, predicate, timeout=10.0, poll=0.02):
        """The status once predicate(status) holds; tripod.Error when it has not within timeout [s]."""
        end = time.monotonic() + timeout
        while True:
            s = self.status()
            if predicate(s):
                return s
            if time.monotonic() >= end:
                raise _error("the station's status did not come within %.1f s (state %s)" % (timeout, s["state"]["word"]),
                             "timeout", None, s)
            time.sleep(poll)

    def wait(self, move, timeout=60.0, poll=0.05):
        """The move's (or jog's) record once it has ended; tripod.Error when it has not within timeout [s]."""
        end = time.monotonic() + timeout
        while True:
            r = self.record(move)
            if r.get("ended"):
                return r
            if time.monotonic() >= end:
                raise _error("move %d did not end within %.1f s" % (int(move), timeout), "timeout", None, r)
            time.sleep(poll)

    # ---- moves ---------------------------------------------------------------------------------------
    def move(self, to=None, lengths=None, point=None, *, law=None, T=None, payload=None, yaw=None, hold_forces=None,
             hold_fraction=None, phi_law=None, mu=None, nearest=None, go=False):
        """Plans a move from the measured state (POST move): its preview, {preview, feasible, reasons, law, T, ...,
        plan}. Exactly one of to (x, y, z), lengths (l1..l4) and point (a taught point's name). go=True runs it
        at once if it is feasible (the answer then has started and move). A target outside the service area
        raises tripod.Error (code 'unreachable', .answer['nearest']); an infeasible preview is answered, not raised."""
        given = [k for k, v in (("to", to), ("lengths", lengths), ("point", point)) if v is not None]
        if len(given) != 1:
            raise _error("move: give exactly one of to, lengths and point", "value")
        body = {}
        if to is not None:
            body["to"] = [float(v) for v in to]
        if lengths is not None:
            body["lengths"] = [float(v) for v in lengths]
        if point is not None:
            body["point"] = str(point)
        for k, v in (("law", law), ("T", T), ("payload", payload), ("yaw", yaw), ("hold_forces", hold_forces),
                     ("hold_fraction", hold_fraction), ("phi_law", phi_law), ("mu", mu), ("nearest", nearest)):
            if v is not None:
                body[k] = v
        if go:
            body["go"] = True
        return self.post("move", body, timeout=max(self.timeout, 60.0))

    def go(self, preview, wait=False, timeout=120.0):
        """Runs a preview (POST go): {move, preview, started, T, law}; wait=True: the move's record at its end."""
        pid = preview["preview"] if isinstance(preview, dict) else str(preview)
        r = self.post("go", {"preview": pid}, timeout=max(self.timeout, 60.0))
        return self.wait(r["move"], timeout) if wait else r

    def hold(self):
        return self.post("hold")

    def resume(self):
        return self.post("resume")

    def stop(self):
        return self.post("stop")

    def estop(self):
        return self.post("estop")

    def clear(self):
        return self.post("clear")

    # ---- jogs ----------------------------------------------------------------------------------------
    def start_jog(self, rod=None, axis=None, tilt=False, turntable=False, *, speed, payload=None):
        """Starts a jog (POST jog) and confirms it from a thread of its own every 20 ms (the dead man's
        handle) until Jog.end(): a Jog, also a context manager. Exactly one of rod (1..4), axis ('x', 'y',
        'z'), tilt and turntable."""
        body = {}
        given = sum([rod is not None, axis is not None, bool(tilt), bool(turntable)])
        if given != 1:
            raise _error("jog: give exactly one of rod, axis, tilt and turntable", "value")
        if rod is not None:
            body["rod"] = int(rod)
        elif axis is not None:
            body["axis"] = str(axis)
        elif tilt:
            body["tilt"] = True
        else:
            body["turntable"] = True
        body["speed"] = float(speed)
        if payload is not None:
            body["payload"] = float(payload)
        answer = self.post("jog", body)
        return Jog(self, answer)

    def jog(self, rod=None, axis=None, tilt=False, turntable=False, *, speed, duration, payload=None):
        """A jog of duration [s] (at most 600), confirmed while it runs, then let go: its record at its end
        (outcome released, lapsed, fault or failed; travelled, reach, at_edge, lengths, pose)."""
        if not (0 < duration <= 600):
            raise _error("jog: duration: seconds in (0, 600]", "value")
        j = self.start_jog(rod, axis, tilt, turntable, speed=speed, payload=payload)
        try:
            j.run_for(duration)
        finally:
            rec = j.end()
        return rec

    # ---- the stream ----------------------------------------------------------------------------------
    def stream(self, timeout=5.0, session=None):
        """The WebSocket stream (GET stream): a Stream of {type: hello | telemetry | event, ...} messages."""
        return Stream(self, timeout=timeout, session=session)


class Jog:
    """A running jog: confirmed every 20 ms from its own thread (and no more than the station asks,
    confirm_every_s / 3) until end(). The answer of POST jog is .answer ({jog, what, reach, speed, ...})."""

    def __init__(self, station, answer):
        self.station = station
        self.answer = answer
        self.number = int(answer["jog"])
        self.confirmations = 0
        self.longest_gap = 0.0        # the longest between two confirmations answered [s]
        self.refused = None           # the answer that refused a confirmation (the jog ended by itself)
        self._every = min(max(float(answer.get("confirm_every_s", 0.1)) / 3, 1e-3), 0.02)
        self._stop = threading.Event()
        # a connection of its own, so that its confirmations never wait behind another request
        self._conn = Station(station.url, token=station.token, timeout=min(station.timeout, 2.0),
                             client=station.client + "-jog")
        self._thread = threading.Thread(target=self._confirm, name="tripod-jog-%d" % self.number, daemon=True)
        self._thread.start()
        self._record = None

    def _confirm(self):
        body = {"jog": self.number}
        last = time.monotonic()
        while not self._stop.is_set():
            try:
                a = self._conn.request("POST", "jog/alive", body, check=False)
            except Error as e:
                self.refused = {"error": str(e)}
                return
            if "error" in a:
                self.refused = a      # it ended (an edge reached, a fault, a stop from elsewhere)
                return
            self.confirmations += 1
            now = time.monotonic()
            self.longest_gap = max(self.longest_gap, now - last)
            last = now
            self._stop.wait(self._every)

    def run_for(self, seconds):
        """Waits seconds [s] while the jog is confirmed (less if it ends by itself)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and self._thread.is_alive():
            time.sleep(min(0.02, max(0.0, end - time.monotonic())))

    @property
    def running(self):
        return self._thread.is_alive()

    def end(self, timeout=4.0):
        """Lets the jog go (POST jog/end) and waits for its record (at most timeout [s])."""
        if self._record is not None:
            return self._record
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._conn.close()
        self.station.request("POST", "jog/end", {"jog": self.number}, check=False)
        self._record = self.station.wait(self.number, timeout=timeout, poll=0.02)
        return self._record

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.end()


class Stream:
    """The station's WebSocket stream: recv() gives one message (a dict) or None at the timeout;
    messages(timeout, count) iterates for at most timeout [s] of wall time. A context manager."""

    def __init__(self, station, timeout=5.0, session=None):
        self.station = station
        self.timeout = timeout
        self._buf = b""
        self._sock = None
        self.closed = False
        self._upgraded = False
        key = base64.b64encode(os.urandom(16)).decode()
        q = "token=" + urllib.parse.quote(station.token)
        if session:
            q += "&session=" + urllib.parse.quote(session)
        try:
            self._sock = socket.create_connection((station.host, station.port), timeout=timeout)
        except OSError as e:
            raise _error("no station at %s (%s)" % (station.url, e), "connection") from None
        req = ("GET /api/v1/stream?%s HTTP/1.1\r\nHost: %s:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\nX-Tripod-Client: %s\r\n\r\n"
               % (q, station.host, station.port, key, station.client))
        try:
            self._sock.sendall(req.encode())
            head = self._read_head(timeout)
        except (OSError, Error) as e:
            self.close()
            if isinstance(e, Error):
                raise
            raise _error("no station at %s (%s)" % (station.url, e), "connection") from None
        lines = head.split("\r\n")
        parts = lines[0].split(" ", 2)
        code = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0
        headers = {}
        for ln in lines[1:]:
            k, _, v = ln.partition(":")
            headers[k.strip().lower()] = v.strip()
        if code != 101:
            body = self._buf.decode(errors="replace")
            try:
                answer = json.loads(body)
            except ValueError:
                answer = {}
            self.close()
            raise _error(answer.get("error", "the stream was refused (HTTP %d)" % code), answer.get("code", "http"), code, answer)
        accept = base64.b64encode(hashlib.sha1((key + _WS_GUID).encode()).digest()).decode()
        if headers.get("sec-websocket-accept") != accept:
            self.close()
            raise _error("the stream's handshake is not a WebSocket's", "http", code)
        self._upgraded = True

    def _read_head(self, timeout):
        end = time.monotonic() + timeout
        while b"\r\n\r\n" not in self._buf:
            left = end - time.monotonic()
            if left <= 0:
                raise _error("the station did not answer the stream's handshake within %.1f s" % timeout, "timeout")
            r, _, _ = select.select([self._sock], [], [], left)
            if not r:
                continue
            chunk = self._sock.recv(65536)
            if not chunk:
                raise _error("the station closed the stream", "connection")
            self._buf += chunk
        head, _, self._buf = self._buf.partition(b"\r\n\r\n")
        return head.decode(errors="replace")

    def _fill(self, n, end):
        while len(self._buf) < n:
            left = end - time.monotonic()
            if left <= 0:
                return False
            r, _, _ = select.select([self._sock], [], [], left)
            if not r:
                continue
            chunk = self._sock.recv(65536)
            if not chunk:
                self.closed = True
                return False
            self._buf += chunk
        return True

    def _send(self, opcode, payload=b""):
        # a client's frames are masked (RFC 6455, 5.3)
        mask = os.urandom(4)
        head = bytes([0x80 | opcode])
        n = len(payload)
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 1 << 16:
            head += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack(">Q", n)
        masked = bytes(b ^ mask[k % 4] for k, b in enumerate(payload))
        try:
            self._sock.sendall(head + mask + masked)
        except OSError:
            self.closed = True

    def recv(self, timeout=None):
        """The next message (a dict), or None when none came within timeout [s] or the stream closed."""
        end = time.monotonic() + (self.timeout if timeout is None else timeout)
        message = b""
        while not self.closed:
            # (a partial frame stays in the buffer for the next call)
            if not self._fill(2, end):
                return None
            b0, b1 = self._buf[0], self._buf[1]
            n, at = b1 & 0x7F, 2
            if n == 126:
                if not self._fill(4, end):
                    return None
                n, at = struct.unpack(">H", self._buf[2:4])[0], 4
            elif n == 127:
                if not self._fill(10, end):
                    return None
                n, at = struct.unpack(">Q", self._buf[2:10])[0], 10
            masked = b1 & 0x80
            total = at + (4 if masked else 0) + n
            if not self._fill(total, end):
                return None
            payload = self._buf[at + (4 if masked else 0):total]
            if masked:
                m = self._buf[at:at + 4]
                payload = bytes(b ^ m[k % 4] for k, b in enumerate(payload))
            self._buf = self._buf[total:]
            opcode, fin = b0 & 0x0F, b0 & 0x80
            if opcode == 0x8:      # close
                self._send(0x8, payload[:2])
                self.closed = True
                return None
            if opcode == 0x9:      # ping
                self._send(0xA, payload)
                continue
            if opcode == 0xA:      # pong
                continue
            message += payload
            if fin:
                try:
                    return json.loads(message)
                except ValueError:
                    message = b""
                    continue
        return None

    def messages(self, timeout=None, count=None, types=None):
        """Messages for at most timeout [s] of wall time (the stream's own timeout by default), at most count
        of them, only those whose type is in types (a set of 'hello', 'telemetry', 'event')."""
        end = time.monotonic() + (self.timeout if timeout is None else timeout)
        k = 0
        while (count is None or k < count) and not self.closed:
            left = end - time.monotonic()
            if left <= 0:
                return
            m = self.recv(left)
            if m is None:
                return
            if types is None or m.get("type") in types:
                k += 1
                yield m

    def __iter__(self):
        return self.messages()

    def close(self):
        if self._sock is not None:
            if self._upgraded and not self.closed:
                self._send(0x8, struct.pack(">H", 1000))
            try:
                self._sock.close()
            except OSError:
                pass
            self._sock = None
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
