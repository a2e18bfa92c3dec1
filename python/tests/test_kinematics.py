"""Robots, kinematics and the errors: the module against the tool's JSON, the vectorised calls against the
single ones, the Jacobian against finite differences."""

import math
import os
import threading
import time

import numpy as np
import pytest

import tripod
from conftest import L0, PAPER_YAML, csv, run_tool, tool_error


def random_poses(robot, n, seed=1):
    """Poses around the service area: points inside it at a tilt they are reachable at, and others."""
    rng = np.random.default_rng(seed)
    q = np.empty((n, 4))
    q[:, 0] = rng.uniform(-0.8, 0.8, n)
    q[:, 1] = rng.uniform(0.6, 1.8, n)
    q[:, 2] = rng.uniform(-0.9, 1.0, n)
    lo, hi = robot.phi_range
    q[:, 3] = rng.uniform(lo, hi, n)
    return q


# ---- robots ------------------------------------------------------------------------------------------

def same(a, b):
    """Equal structures, numbers within 1e-10 (the file gives 60 degrees as 1.0471975512 rad)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= 1e-10
    return a == b


def test_the_default_robot_is_the_paper_file(robot):
    assert same(tripod.Robot().spec, robot.spec)
    assert same(tripod.paper_spec(), robot.spec)
    assert not same(tripod.Robot(m_G=14.0).spec, robot.spec)


def test_the_robot_file_reads_as_the_tool_reads_it(robot):
    j = run_tool("robot")
    s = robot.spec
    assert j["name"] == s["name"]
    for k in ("OB", "OA", "OK", "DK"):
        assert j["geometry"][k] == s[k]
    assert [[x["min"], x["max"]] for x in j["links"]] == [list(r) for r in s["length"]]
    assert j["actuator"]["force_max"] == s["force_max"]
    assert j["masses"] == {"m": s["m"], "m_A": s["m_A"], "m_G": s["m_G"]}
    assert list(robot.phi_range) == j["derived"]["phi_range"]
    assert robot.OD == j["derived"]["OD"] and robot.psi == j["derived"]["psi"]
    for name, h in j["hinge_limits"]["hinges"].items():
        assert h["half_angle"] == s["hinges"][name]["half_angle"]
        assert h["axis"] == s["hinges"][name]["axis"]


def test_keyword_parameters_change_the_paper_machine():
    d = tripod.Robot()
    r = tripod.Robot(m_G=20.0, length=[(1.16, 1.77), (1.14, 1.75), (1.14, 1.75), (0.843, 1.25)])
    assert r.spec["m_G"] == 20.0 and r.length_ranges[3] == (0.843, 1.25)
    assert r.spec["OB"] == tripod.paper_spec()["OB"]
    # link 4's shorter range narrows the tilts it allows
    assert d.length_ranges[3][1] > 1.25
    assert d.phi_range[0] <= r.phi_range[0] and r.phi_range[1] <= d.phi_range[1]
    assert r.phi_range != d.phi_range
    assert tripod.Robot().replace(m_G=20.0).spec["m_G"] == 20.0
    with pytest.raises(TypeError):
        tripod.Robot(OBB=0.3)


def test_a_bad_robot_raises_the_tools_message(tmp_path):
    text = open(PAPER_YAML).read()
    bad = tmp_path / "bad.yaml"
    # the first geometry value made negative
    k = text.index("OB:")
    end = text.index("\n", k)
    bad.write_text(text[:k] + "OB: -0.3" + text[end:])
    msg = tool_error("robot", config=str(bad))
    with pytest.raises(tripod.Error) as e:
        tripod.Robot.from_file(str(bad))
    assert str(e.value) == msg
    assert e.value.code == "invalid_robot"
    assert isinstance(e.value, ValueError)
    with pytest.raises(tripod.Error) as e:
        tripod.Robot(OB=-0.3)
    assert "OB" in str(e.value)


def test_a_robot_from_yaml_text_is_the_files():
    text = open(PAPER_YAML).read()
    assert tripod.Robot.from_yaml(text, "paper.yaml").spec == tripod.Robot.from_file(PAPER_YAML).spec
    with pytest.raises(tripod.Error) as e:
        tripod.Robot.from_yaml(text.replace("OB:", "OBB:", 1), "mine.yaml")
    assert str(e.value).startswith("mine.yaml:")


def test_without_hinge_limits_as_the_tools_flag():
    r = tripod.Robot.from_file(PAPER_YAML, hinge_limits=False)
    assert r.spec["hinge_limits"] is False
    # a pose past a hinge cone only
    assert tripod.Robot().phi_range[0] >= r.phi_range[0]


# ---- inverse and forward kinematics ------------------------------------------------------------------

def test_ik_vectorised_equals_the_single_calls_and_the_tool(robot):
    q = random_poses(robot, 300)
    l, ok = robot.ik(q, return_mask=True)
    assert l.shape == (300, 4) and ok.shape == (300,) and ok.dtype == bool
    for i in range(300):
        li, oki = robot.ik(q[i], return_mask=True)
        assert li.shape == (4,)
        assert np.array_equal(li, l[i])
        assert oki == ok[i] == robot.within_limits(q[i])
    assert np.array_equal(robot.within_limits(q), ok)
    # some in, some out: the mask can be false and true
    assert 0 < ok.sum() < 300
    for i in (0, 1, 2, int(np.argmax(ok))):
        j = run_tool("ik", "--x", q[i, 0], "--y", q[i, 1], "--z", q[i, 2], "--phi", q[i, 3])
        info = robot.ik_info(q[i])
        assert j == info
        assert j["l"] == list(l[i])
        assert j["within_limits"] == bool(ok[i])


def test_ik_by_hand_at_the_paper_start(robot):
    # eq. 1 at the paper's reading: l1 = |M - A(phi)|, l2 = |M - B|, l3 = |M - C|, l4 = |A - D|
    s = robot.spec
    x, y, z, phi = -0.2970, 1.1170, 0.7595, 0.3230
    A = np.array([0, -s["OA"] * math.sin(phi), s["OA"] * math.cos(phi)])
    M = np.array([x, y, z])
    B, C, D = np.array([s["OB"], 0, 0]), np.array([-s["OB"], 0, 0]), np.array([0, -s["OK"], -s["DK"]])
    hand = [np.linalg.norm(M - A), np.linalg.norm(M - B), np.linalg.norm(M - C), np.linalg.norm(A - D)]
    assert np.allclose(robot.ik([x, y, z, phi]), hand, rtol=0, atol=1e-12)
    # and the demo's reading: 0.5 mm from the paper's rounded figures
    assert np.allclose(robot.ik([x, y, z, phi]), L0, atol=1.5e-3)


def test_fk_inverts_ik_and_marks_what_cannot_be_assembled(robot):
    q = random_poses(robot, 300, seed=2)
    working = np.array([robot.ik_info(qi)["branch"] == "working" for qi in q])
    l = robot.ik(q)
    l[::7] += [0.0, 0.0, 0.0, 5.0]   # link 4 far out of the base circle's reach: no configuration
    back, ok = robot.fk(l, return_mask=True)
    assert back.shape == (300, 4)
    bad = np.zeros(300, bool)
    bad[::7] = True
    assert np.array_equal(ok, ~bad)
    assert np.isnan(back[bad]).all() and not np.isnan(back[~bad]).any()
    sel = ~bad & working
    assert sel.sum() > 100
    assert np.allclose(back[sel], q[sel], atol=1e-9)
    for i in range(0, 300, 11):
        if ok[i]:
            assert np.array_equal(robot.fk(l[i]), back[i])
    # the mirror branch: the same lengths, the gripper behind the base
    m = robot.fk(l[~bad], branch="mirror")
    assert np.allclose(robot.ik(m), l[~bad], atol=1e-9)


def test_fk_of_one_unassemblable_set_raises_the_tools_message(robot):
    bad = [1.40, 1.50, 1.35, 3.0]
    msg = tool_error("fk", "--l", csv(bad))
    with pytest.raises(tripod.Error) as e:
        robot.fk(bad)
    assert str(e.value) == msg
    assert e.value.code == "not_assemblable"
    j = run_tool("fk", "--l", csv(L0))
    assert robot.fk_info(L0) == j
    assert np.array_equal(robot.fk(L0), [j["x"], j["y"], j["z"], j["phi"]])


def test_the_jacobian_is_the_derivative_of_ik(robot):
    q = random_poses(robot, 20, seed=3)
    J = robot.jacobian(q)
    assert J.shape == (20, 4, 4)
    h = 1e-6
    for i in range(20):
        fd = np.empty((4, 4))
        for k in range(4):
            d = np.zeros(4)
            d[k] = h
            fd[:, k] = (robot.ik(q[i] + d) - robot.ik(q[i] - d)) / (2 * h)
        assert np.allclose(J[i], fd, atol=1e-7)
        assert np.array_equal(robot.jacobian(q[i]), J[i])


def test_shapes_and_non_finite_rows(robot):
    with pytest.raises(tripod.Error) as e:
        robot.ik(np.zeros((3, 5)))
    assert "expected shape (4,) or (N, 4), got (3, 5)" in str(e.value)
    with pytest.raises(tripod.Error):
        robot.ik([0.0, 1.0, math.nan, 0.3])
    q = np.array([[0.0, 1.2, 0.2, 0.3], [0.0, math.nan, 0.2, 0.3]])
    l, ok = robot.ik(q, return_mask=True)
    assert not ok[1] and np.isnan(l[1]).any()
    assert robot.ik(np.empty((0, 4))).shape == (0, 4)


# ---- the GIL -----------------------------------------------------------------------------------------

def longest_stall_during(f):
    """The longest a spinning Python thread went without running while f() ran, and how long f took [s]."""
    stop = threading.Event()
    gap = [0.0]

    def spin():
        last = time.perf_counter()
        while not stop.is_set():
            now = time.perf_counter()
            gap[0] = max(gap[0], now - last)
            last = now
    t = threading.Thread(target=spin)
    t.start()
    time.sleep(0.02)
    gap[0] = 0.0
    t0 = time.perf_counter()
    f()
    took = time.perf_counter() - t0
    stop.set()
    t.join()
    return gap[0], took


def test_long_calls_let_other_threads_run(robot):
    q = random_poses(robot, 1000000, seed=4)
    q4 = np.concatenate([q] * 4)
    # with the GIL held through a call the spinning thread would stand still for all of it; released, it
    # stands only for the interpreter's switches (5 ms). Each call must last long enough to tell the two
    # apart: on a fast machine fk of 10^6 poses took 38 ms, so the larger input is taken when needed
    for name, small, large in (("ik", lambda: robot.ik(q, return_mask=True), lambda: robot.ik(q4, return_mask=True)),
                               ("fk", lambda: robot.fk(q), lambda: robot.fk(q4)),
                               ("contains", lambda: robot.contains(q[:400000, :3]), lambda: robot.contains(q4[:1600000, :3])),
                               ("volume", lambda: robot.volume(n=512), lambda: robot.volume(n=1024))):
        gap, took = longest_stall_during(small)
        if took <= 0.05:
            gap, took = longest_stall_during(large)
        assert took > 0.05, (name, took)
        assert gap < 0.5 * took, (name, gap, took)
