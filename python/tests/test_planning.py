"""Dynamics, the service area, plan, certify and simulate: the module against the tool's JSON and CSV, the
vectorised calls against the single ones, eq. 3 against a hand calculation."""

import math

import numpy as np
import pytest

import tripod
from conftest import L0, csv, run_tool, tool_error

TARGET = [0.1, 1.4, 0.2]


def close(a, b, rel=1e-12, abs_=1e-12):
    """Equal JSON-like structures, numbers to rel / abs (the tool's JSON gives 17 digits: they agree exactly
    when the same code ran on the same input)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), (sorted(a), sorted(b))
        for k in a:
            close(a[k], b[k], rel, abs_)
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), (a, b)
        for x, y in zip(a, b):
            close(x, y, rel, abs_)
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=abs_)
    else:
        assert a == b


# ---- dynamics, eq. 3 ---------------------------------------------------------------------------------

def poses_inside(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = []
    while len(q) < n:
        c = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.9, 1.6), rng.uniform(-0.4, 0.8), rng.uniform(-0.6, 0.4)])
        if robot.within_limits(c):
            q.append(c)
    return np.array(q)


def test_inverse_dynamics_against_the_tool_and_eq3_by_hand(robot):
    q = poses_inside(robot, 40, seed=5)
    rng = np.random.default_rng(6)
    qdd = rng.normal(0, 0.3, (40, 4))
    payload = 15.0
    F = robot.inverse_dynamics(q, qdd, payload=payload)
    s = robot.spec
    m, mA, OA, g = s["m"] + payload, s["m_A"], s["OA"], s["gravity"]
    for i in range(40):
        # Mq qdd + G = J^T F (docs/model.md), with J from the finite differences of ik
        h = 1e-6
        J = np.column_stack([(robot.ik(q[i] + h * e) - robot.ik(q[i] - h * e)) / (2 * h) for e in np.eye(4)])
        lhs = np.array([m * qdd[i, 0], m * qdd[i, 1], m * qdd[i, 2] + m * g,
                        mA * OA ** 2 * qdd[i, 3] - mA * g * OA * math.sin(q[i, 3])])
        assert np.allclose(J.T @ F[i], lhs, rtol=1e-6, atol=1e-4)
        assert np.array_equal(robot.inverse_dynamics(q[i], qdd[i], payload=payload), F[i])
    for i in (0, 1, 2):
        j = run_tool("dynamics", "--q", csv(q[i]), "--qdd", csv(qdd[i]), "--payload", payload)
        assert j["F"] == list(F[i])
    # one pose for many accelerations, and back: forward dynamics inverts it
    F1 = robot.inverse_dynamics(q[0], qdd, payload=payload)
    assert np.allclose(robot.forward_dynamics(q[0], F1, payload=payload), qdd, atol=1e-9)
    j = run_tool("dynamics", "--q", csv(q[3]), "--F", csv(F[3]), "--payload", payload)
    assert np.allclose(j["qdd"], qdd[3], atol=1e-9)
    assert j["qdd"] == list(robot.forward_dynamics(q[3], F[3], payload=payload))


def test_a_singular_pose_raises_one_and_nans_a_row(robot):
    # M on the line through B and C (the tilt axis) is singular: the three links meet there in a plane
    sing = [0.0, 0.0, 0.0, 0.3]
    msg = tool_error("dynamics", "--q", csv(sing), "--qdd", "0,0,0,0")
    with pytest.raises(tripod.Error) as e:
        robot.inverse_dynamics(sing, [0, 0, 0, 0])
    assert str(e.value) == msg and e.value.code == "singular"
    F, ok = robot.inverse_dynamics([sing, [0.0, 1.2, 0.3, 0.1]], [0, 0, 0, 0], return_mask=True)
    assert list(ok) == [False, True] and np.isnan(F[0]).all() and np.isfinite(F[1]).all()
    with pytest.raises(tripod.Error) as e:
        robot.inverse_dynamics([0.0, 1.2, 0.3, 0.1], [0, 0, 0, 0], payload=-1)
    assert str(e.value) == "payload: expected a mass in [0, 1e6] kg"


# ---- the service area --------------------------------------------------------------------------------

def test_membership_vectorised_equals_classify_and_the_tool(robot):
    rng = np.random.default_rng(7)
    p = np.column_stack([rng.uniform(-1.2, 1.2, 400), rng.uniform(0, 1.8, 400), rng.uniform(-1.3, 1.7, 400)])
    inside = robot.contains(p)
    assert 50 < inside.sum() < 350
    at = robot.contains(p, phi=0.2)
    assert (at <= inside).all() and at.sum() < inside.sum()      # one tilt reaches less than every tilt
    for i in range(0, 400, 9):
        assert robot.classify(p[i])["inside"] == inside[i] == robot.contains(p[i])
    for i in (0, 1, int(np.argmax(inside))):
        j = run_tool("workspace", "--n", 16, "--contains", csv(p[i]))
        c = robot.classify(p[i])
        assert j["inside"] == c["inside"] and j["at_phi"] == c["at_phi"]
        close(j["reasons"], c["reasons"])


def test_volume_against_the_tool_and_its_refinement(robot):
    j = run_tool("workspace", "--n", 64)
    v = robot.volume(n=64)
    for k in ("volume_m3", "error_estimate_m3", "grid", "bounds", "phi", "branch"):
        close(v[k], j[k])
    j = run_tool("workspace", "--n", 64, "--phi", 0.3230, "--branch", "mirror")
    close(robot.volume(phi=0.3230, n=64, branch="mirror")["volume_m3"], j["volume_m3"])
    # the README's figures: 2.3375 m^3 over every tilt, 0.9762 m^3 at phi0
    assert robot.volume()["volume_m3"] == pytest.approx(2.3375, abs=5e-4)
    assert robot.volume(phi=0.3230)["volume_m3"] == pytest.approx(0.9762, abs=5e-4)
    # a Monte Carlo estimate over the bounds, independent of the arcs' integration
    b = v["bounds"]
    lo, hi = np.array(b["min"]), np.array(b["max"])
    rng = np.random.default_rng(8)
    pts = lo + (hi - lo) * rng.random((200000, 3))
    mc = robot.contains(pts).mean() * np.prod(hi - lo)
    assert mc == pytest.approx(v["volume_m3"], rel=0.02)


# ---- plan and certify --------------------------------------------------------------------------------

@pytest.mark.parametrize("law,extra", [("link-sine", {}), ("line-cubic", {"T": 8.0}), ("line-soft", {"payload": 15.0}),
                                       ("fastest", {})])
def test_plan_equals_the_tools_json_and_csv(robot, tmp_path, law, extra):
    args = ["plan", "--from", csv(L0), "--to", csv(TARGET), "--law", law, "--csv", tmp_path / "t.csv"]
    for k, v in extra.items():
        args += ["--" + k, v]
    j = run_tool(*args)
    del j["csv"]
    p = robot.plan(L0, TARGET, law=law, **extra)
    close(p.to_dict(), j)
    assert p.feasible == j["feasible"] and p.T == j["T"] and p.law == law
    assert p.certificate["verdict"] == j["certificate"]["verdict"] == "feasible"
    assert p.verdict == j["verdict"] == "feasible" and p.reasons == j["reasons"] and len(p.reasons) == 2
    assert p.analysis["peak_force"] == j["peak_force"]
    tr = p.trajectory()
    assert tr.columns == tuple(open(tmp_path / "t.csv").readline().strip().split(","))
    ref = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    assert tr.array.shape == ref.shape
    # the CSV rounds to 6 digits after the point (t, forces) or 9 (lengths, pose) or 9 significant (rates)
    assert np.allclose(tr.t, ref[:, 0], atol=1e-6)
    assert np.allclose(tr[["l1", "l2", "l3", "l4", "x", "y", "z", "phi"]], ref[:, [1, 2, 3, 4, 9, 10, 11, 12]], atol=1e-9)
    assert np.allclose(tr[["dl1", "dl2", "dl3", "dl4"]], ref[:, 5:9], rtol=1e-8, atol=1e-15)
    assert np.allclose(tr[["F1", "F2", "F3", "F4"]], ref[:, 13:17], atol=1e-6)
    # the table agrees with itself: the ends are the plan's, the forces those of eq. 3 at the samples
    assert np.allclose(tr.array[0, 1:5], L0) and np.allclose(tr.array[-1, 1:5], p.lk)
    k = len(tr) // 3
    st = p.state(tr.t[k])
    assert np.allclose(st["l"], tr.array[k, 1:5], atol=1e-12)
    assert np.allclose(robot.inverse_dynamics(st["q"], st["qdd"], payload=p.payload), tr.array[k, 13:17], atol=1e-9)


def test_certify_at_other_durations_agrees_with_the_tool(robot):
    p = robot.plan(L0, TARGET, law="line-cubic")
    least = p.least_T
    assert p.T == pytest.approx(least, rel=1e-5)
    hi = p.certify(T=least * 1.01)
    lo = p.certify(T=least * 0.95)
    assert hi["verdict"] == "feasible" and lo["verdict"] == "infeasible"
    j = run_tool("plan", "--from", csv(L0), "--to", csv(TARGET), "--law", "line-cubic", "--T", least * 0.95)
    close(lo, j["certificate"])
    assert j["feasible"] is False and j["verdict"] == "infeasible"
    # a heavier payload at the same T: the forces grow, the verdict can change only towards infeasible
    heavy = p.certify(payload=200.0)
    assert heavy["verdict"] in ("infeasible", "feasible")
    j = run_tool("plan", "--from", csv(L0), "--to", csv(TARGET), "--law", "line-cubic", "--T", p.T, "--payload", 200)
    assert heavy["verdict"] == j["certificate"]["verdict"]


def test_plan_errors_carry_the_tools_message(robot):
    bad = [1.40, 1.50, 1.35, 3.0]
    msg = tool_error("plan", "--from", csv(bad), "--to", csv(TARGET))
    with pytest.raises(tripod.Error) as e:
        robot.plan(bad, TARGET)
    assert str(e.value) == msg
    with pytest.raises(tripod.Error, match="law: expected"):
        robot.plan(L0, TARGET, law="sine")
    with pytest.raises(tripod.Error, match="the fastest law finds its own duration"):
        robot.plan(L0, TARGET, law="fastest", T=5)
    # an unreachable target: planned to the nearest point, as the tool does
    far = [0.3, 1.5, -0.7]
    p = robot.plan(L0, far, law="link-sine", T=20.0)
    j = run_tool("plan", "--from", csv(L0), "--to", csv(far), "--T", 20)
    assert p.target_reachable is False is j["target_reachable"]
    close(p.to_dict()["end"], j["end"])


def test_the_verdict_with_no_duration_equals_the_tools(robot):
    # 500 kg: no duration (the links cannot hold it at rest); T None, the reasons first say why
    j = run_tool("plan", "--from", csv(L0), "--to", csv(TARGET), "--payload", 500)
    p = robot.plan(L0, TARGET, payload=500.0)
    close(p.to_dict(), j)
    assert p.verdict == j["verdict"] == "no_duration"
    assert p.T is None is j["T"] and p.feasible is False
    assert p.reasons == j["reasons"] and p.reasons[0] == p.least_T_note == j["reason"]
    assert "no_duration" in repr(p)
    q = robot.plan(L0, TARGET, T=0.95 * robot.plan(L0, TARGET).least_T)
    assert q.verdict == "infeasible" and q.feasible is False and q.reasons


# ---- simulate ----------------------------------------------------------------------------------------

def test_simulate_equals_the_tool(robot, tmp_path):
    j = run_tool("simulate", "--from", csv(L0), "--to", csv(TARGET), "--seed", 3, "--slow", "3:500",
                 "--csv", tmp_path / "m.csv", "--compare", tmp_path / "c.csv", "--telemetry", tmp_path / "t.csv")
    for k in ("csv", "compare", "telemetry_csv"):
        del j[k]
    s = robot.simulate(L0, TARGET, seed=3, slow={3: 500.0})
    close(s.to_dict(), j)
    assert 0 < j["contour_error_max"] < 5e-3 and j["faults"] == []
    rec = s.records
    ref = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1)
    assert rec.array.shape == ref.shape
    assert np.allclose(rec.array[:, 1:5], ref[:, 1:5], atol=1e-9)
    assert np.allclose(rec.array[:, 13:], ref[:, 13:], atol=1e-6)
    cmp = s.compare
    ref = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    assert np.allclose(cmp.array[:, 1:9], ref[:, 1:9], atol=1e-9)
    # the contour error's figures are the records' own
    assert cmp.contour_error.max() == pytest.approx(j["contour_error_max"], rel=1e-12)
    # the program is the plan made for the DCU (2.5 mm inside the ranges)
    plan = robot.plan(L0, TARGET, find_least_T=False, for_dcu=True)
    assert s.plan.T == plan.T == j["T"]
    assert len(s.telemetry) > 100 and s.telemetry.columns[0] == "t"
    # the module's tables written as the tool writes them: the same bytes, file for file
    for table, name in ((s.records, "m.csv"), (s.compare, "c.csv"), (s.telemetry, "t.csv")):
        table.to_csv(tmp_path / ("py_" + name))
        assert (tmp_path / ("py_" + name)).read_bytes() == (tmp_path / name).read_bytes(), name
    with pytest.raises(tripod.Error, match="not one of the tool's tables"):
        tripod.Table(s.records.array[:, :2], ("a", "b")).to_csv(tmp_path / "other.csv")


def test_a_simulated_fault_ends_safe(robot):
    j = run_tool("simulate", "--from", csv(L0), "--to", csv(TARGET), "--fault", "stall:2@1.5")
    s = robot.simulate(L0, TARGET, faults=["stall:2@1.5"]).to_dict()
    close(s, j)
    assert s["faults"][0]["kind"] == "stall" and s["faults"][0]["t_safe"] is not None
    assert s["commands_outside_limits"] == 0
    with pytest.raises(tripod.Error, match="needs the turntable's EPOS"):
        robot.simulate(L0, TARGET, faults=["turntable@1"])
    # the library's parser refuses what the tool refuses (a blank anywhere), so the module does too
    for bad in ("stall:1@ 1", " stall:1@1", "stall:1@1 ", "stall:5@1", "lost-commands:1@1", "stall@1"):
        with pytest.raises(tripod.Error, match="faults: expected"):
            robot.simulate(L0, TARGET, faults=[bad])
        assert "--fault: expected" in tool_error("simulate", "--from", csv(L0), "--to", csv(TARGET), "--fault", bad)
