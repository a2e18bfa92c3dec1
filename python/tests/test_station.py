"""The station's client (tripod.Station) against a real `tripod station` driving a `tripod dcu-sim`, both on
127.0.0.1 in a folder of the test's own (its key, its runtime folder, its log). Every wait is bounded, and
both processes are stopped by their pid at the end."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

import tripod
from conftest import L0, PAPER_YAML, TOOL

SPEED = 1          # the DCU's clock at the wall's (a jog's lease 120 ms, as on the machine)
# the link's watchdog in the DCU's time: 0.5 s of the wall's, not a real machine's 0.1 s, so that the station
# standing still on this shared 2-core machine (others' builds) does not trip it; the test is of the client
WATCHDOG = 0.5 * SPEED


def wait_file(path, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if os.path.exists(path) and os.path.getsize(path) > 0:
            with open(path) as f:
                return f.read().strip()
        time.sleep(0.02)
    return None


def stop(proc, timeout=15):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    if not TOOL:
        pytest.skip("TRIPOD_TOOL is not set (ctest sets it)")
    d = tmp_path_factory.mktemp("station")
    run = d / "run"
    run.mkdir(mode=0o700)
    env = dict(os.environ, XDG_RUNTIME_DIR=str(run))
    key = d / "k.key"
    subprocess.run([TOOL, "keygen", "--out", str(key)], check=True, timeout=10, capture_output=True)
    procs = []
    try:
        sim = subprocess.Popen([TOOL, "--config", PAPER_YAML, "--json", "dcu-sim", "--key", str(key), "--listen", "udp://127.0.0.1:0",
                                "--speed", str(SPEED), "--watchdog", str(WATCHDOG), "--ready", str(d / "dcu.ready")],
                               stdout=open(d / "dcu.json", "w"), stderr=open(d / "dcu.err", "w"), env=env)
        procs.append(sim)
        dcu = wait_file(d / "dcu.ready", 10)
        assert dcu, open(d / "dcu.err").read()
        st = subprocess.Popen([TOOL, "--config", PAPER_YAML, "station", "--dcu", dcu, "--key", str(key), "--listen", "http://127.0.0.1:0",
                               "--log", str(d), "--points", str(d / "points.yaml"), "--ready", str(d / "station.ready")],
                              stdout=open(d / "station.out", "w"), stderr=open(d / "station.err", "w"), env=env)
        procs.append(st)
        url = wait_file(d / "station.ready", 20)
        assert url, open(d / "station.err").read()
        yield {"url": url, "token_file": str(run / "tripod" / "station.token"), "run": str(run), "dir": d}
        assert stop(st) == 0, open(d / "station.err").read()
        assert stop(sim) == 0, open(d / "dcu.err").read()
        out = json.load(open(d / "dcu.json"))
        # whatever the client did, the unit never commanded outside its limits
        assert out["commands_outside_limits"] == 0
    finally:
        for p in procs:
            stop(p, 5)


@pytest.fixture(scope="module")
def client(station):
    with tripod.Station(station["url"], token_file=station["token_file"], client="pytest") as c:
        c.wait_status(lambda s: s["state"]["word"] == "ready" and s["lengths"] is not None, timeout=10)
        yield c


def test_found_through_the_runtime_folder_and_refused_without_the_token(station, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", station["run"])
    st = tripod.Station()
    assert st.url == station["url"]
    assert st.version()["api"] == 1
    bad = tripod.Station(station["url"], token="0" * 64)
    with pytest.raises(tripod.Error) as e:
        bad.status()
    assert e.value.status == 401 and e.value.code == "token" and str(e.value) == "wrong token"


def test_status_and_the_stream_report_the_measured_machine(client):
    s = client.status()
    assert s["state"]["word"] == "ready" and s["fault"] is None
    assert np.allclose(s["lengths"], L0, atol=2e-3)          # dcu-sim starts at the paper's reading
    # the pose it reports is forward kinematics of the measured lengths
    assert np.allclose([s["pose"][k] for k in ("x", "y", "z", "phi")], tripod.Robot().fk(s["lengths"]), atol=1e-6)
    with client.stream(timeout=5) as ws:
        first = ws.recv(5)
        assert first == {"type": "hello", "api": 1}
        samples = list(ws.messages(timeout=5, count=20, types={"telemetry"}))
    assert len(samples) == 20
    seqs = [m["seq"] for m in samples]
    assert seqs == sorted(seqs) and len(set(seqs)) == 20
    assert np.allclose(samples[-1]["measured"], s["lengths"], atol=2e-3)


def test_move_with_its_preview_then_hold_resume_and_the_events(client):
    r = tripod.Robot()
    target = [0.0, 1.3, 0.45]
    pv = client.move(to=target)
    assert pv["feasible"] is True and pv["preview"].startswith("p") and pv["law"] == "link-sine"
    # the preview's plan: the planner's, from the measured lengths, as the module plans it for the DCU
    here = np.array(pv["start"]["lengths"])
    mine = r.plan(here, target, for_dcu=True)
    assert mine.feasible and pv["plan"]["T"] == pytest.approx(mine.T, rel=0.02)
    assert np.allclose(pv["end"]["lengths"], mine.lk, atol=2e-3)
    with client.stream(timeout=5) as ws:
        started = client.go(pv)
        n = started["move"]
        client.wait_status(lambda s: s["move"] is not None and s["move"]["progress"] > 0.2, timeout=15)
        client.hold()
        held = client.wait_status(lambda s: s["state"]["word"] == "held", timeout=5)
        time.sleep(0.3)
        p1 = client.status()["move"]["progress"]
        time.sleep(0.3)
        assert client.status()["move"]["progress"] == p1          # the clock stands while held
        assert held["fault"] is None
        client.resume()
        rec = client.wait(n, timeout=30)
        events = [m for m in ws.messages(timeout=1) if m["type"] == "event"]
    assert rec["outcome"] == "completed" and rec["final_error"] < 1e-3
    kinds = [e["kind"] for e in events]
    assert "hold" in kinds and "resume" in kinds and "move" in kinds
    with pytest.raises(tripod.Error) as e:
        client.resume()                                           # nothing held: refused, nothing changes
    assert e.value.status == 409 and e.value.code == "state"


def test_stop_jog_estop_and_clear(client):
    # a move stopped mid-way ends stopped, at rest, the unit ready at once
    a = client.move(lengths=L0, go=True)
    assert a["started"] is True
    client.wait_status(lambda s: s["move"] is not None and s["move"]["progress"] > 0.1, timeout=15)
    client.stop()
    rec = client.wait(a["move"], timeout=15)
    assert rec["outcome"] == "stopped" and rec["distance_to_go"] > 1e-3
    client.wait_status(lambda s: s["state"]["word"] == "ready", timeout=5)
    # a jog of rod 4 for half a second, confirmed by the client's thread, let go
    before = client.status()["lengths"][3]
    jog = client.start_jog(rod=4, speed=0.5)
    jog.run_for(0.5)
    j = jog.end()
    assert j["outcome"] == "released" and j["kind"] == "jog", (j, jog.confirmations, jog.longest_gap, jog.refused)
    assert jog.confirmations > 10
    assert j["travelled"] > 5e-3 and j["at_edge"] is False
    # the rod catches up with its program's last knot (the position loop's lag, v / kp): wait until it stands
    last = client.status()["lengths"][3]
    for _ in range(60):
        time.sleep(0.05)
        now = client.status()["lengths"][3]
        if abs(now - last) < 5e-5:
            break
        last = now
    moved = now - before
    # outwards; its program went a little further than the rod, which trails it by v / kp and stands where
    # it is when the jog ends (the program discarded)
    assert 5e-3 < moved <= j["travelled"] + 1e-3
    assert j["lengths"][3] == pytest.approx(now, abs=1e-3)
    # the E-stop latches: a move is refused until clear
    client.estop()
    client.wait_status(lambda s: s["state"]["word"] == "estop", timeout=5)
    with pytest.raises(tripod.Error) as e:
        client.move(lengths=L0, go=True)
    assert e.value.status == 409
    client.clear()
    client.wait_status(lambda s: s["state"]["word"] == "ready", timeout=5)
    # an unreachable target: refused with the nearest point
    with pytest.raises(tripod.Error) as e:
        client.move(to=[0.3, 1.5, -0.7])
    assert e.value.code == "unreachable" and len(e.value.answer["nearest"]) == 3
