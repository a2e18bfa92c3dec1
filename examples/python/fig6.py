#!/usr/bin/env python3
"""Fig. 6 of the paper: the link forces along the section 8 move, from the Python module.

The paper moves the gripper from its initial reading l0 = (1.400, 1.500, 1.352, 0.903) m to
Mk = (0.3, 1.5, -0.7) m in T = 7.1 s carrying m_G = 15 kg, and plots the forces the links must exert
(eq. 3, the "programmatic forces"). Two cases, each by the link-space sine law (eq. 5) and the straight
line (eq. 14's cubic):

- as written: Mk is outside the service area, so the move is planned to its nearest reachable point,
  where eq. 4's tilt makes link 4 pull far past its 2300 N actuator;
- the nearest feasible case (as `tripod demo` takes it): Mk pulled back along M0 -> Mk to the farthest
  point the links reach and hold at rest within 90 % of their force limit, its end tilt chosen among the
  tilts that hold, at the least feasible duration.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/fig6.py out/fig6.png

writes the figure (matplotlib, Agg) and, beside it, FIG.json: every plotted series with the arguments
that reproduce it with `tripod plan`, and a few instants' poses and accelerations for `tripod dynamics`.
"""

import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tripod  # noqa: E402

L0 = [1.400, 1.500, 1.352, 0.903]
MK = [0.300, 1.500, -0.700]
T_PAPER = 7.1
HOLD = 0.9
LAWS = ("link-sine", "line-cubic")


def study(robot, dt=0.01):
    """The plotted series: a list of dicts {case, law, to, T, payload, hold_fraction, plan, table}."""
    payload = robot.spec["m_G"]
    out = []
    for law in LAWS:
        p = robot.plan(L0, MK, law=law, T=T_PAPER, payload=payload, dt=dt)
        out.append(dict(case="as written", law=law, to=list(MK), T=T_PAPER, payload=payload, hold_fraction=None, plan=p))
    m0 = robot.fk(L0)[:3]
    mf = robot.farthest_holdable(L0, m0, MK, payload=payload, fraction=HOLD)
    if mf is None:
        raise SystemExit("fig6: no point of M0 -> Mk can be reached and held")
    for law in LAWS:
        p = robot.plan(L0, mf, law=law, payload=payload, dt=dt, hold_forces=True, hold_fraction=HOLD)
        out.append(dict(case="nearest feasible", law=law, to=[float(v) for v in mf], T=p.T, payload=payload,
                        hold_fraction=HOLD, plan=p))
    for s in out:
        s["table"] = s["plan"].trajectory()
    return out


def plot(robot, series, path):
    fmax = robot.spec["force_max"]
    colours = {"link-sine": "tab:blue", "line-cubic": "tab:red"}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for i, ax in enumerate(axes.flat):
        for s in series:
            tb = s["table"]
            style = "-" if s["case"] == "nearest feasible" else ":"
            ax.plot(tb.t, tb["F%d" % (i + 1)], style, color=colours[s["law"]], lw=1.8,
                    label="%s, %s (T = %.2f s)" % (s["law"], s["case"], s["T"]))
        for y in (fmax, -fmax):
            ax.axhline(y, color="0.5", ls="--", lw=1)
        ax.set_title("link %d" % (i + 1))
        ax.set_ylabel("F%d [N]" % (i + 1))
        ax.grid(alpha=0.3)
        if i >= 2:
            ax.set_xlabel("t [s]")
    axes.flat[1].legend(fontsize=8, loc="lower left")  # (link 2 keeps its lower half free)
    fig.suptitle("Fig. 6: link forces along the section 8 move (payload %.0f kg; dashed: the actuators' %.0f N)"
                 % (series[0]["payload"], fmax))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def sidecar(series, path):
    """The plotted numbers, with what reproduces them through the tool."""
    rows = []
    for s in series:
        tb, p = s["table"], s["plan"]
        picks = np.linspace(0, len(tb) - 1, 5).astype(int)
        checks = []
        for k in picks:
            st = p.state(float(tb.t[k]))
            checks.append({"t": float(tb.t[k]), "q": st["q"], "qdd": st["qdd"], "F": [float(tb["F%d" % j][k]) for j in (1, 2, 3, 4)]})
        rows.append({"case": s["case"], "law": s["law"], "to": s["to"], "T": s["T"], "T_given": s["case"] == "as written",
                     "payload": s["payload"], "hold_fraction": s["hold_fraction"], "feasible": p.feasible,
                     "t": tb.t.tolist(), "F": tb[["F1", "F2", "F3", "F4"]].T.tolist(),
                     "peak_force": p.analysis["peak_force"], "checks": checks})
    with open(path, "w") as f:
        json.dump({"l0": L0, "series": rows}, f)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("png", help="the figure to write")
    ap.add_argument("--config", help="robot file (default: the paper's machine)")
    a = ap.parse_args(argv)
    robot = tripod.Robot.from_file(a.config) if a.config else tripod.Robot()
    series = study(robot)
    plot(robot, series, a.png)
    sidecar(series, os.path.splitext(a.png)[0] + ".json")
    fmax = robot.spec["force_max"]
    print("Fig. 6: peak link forces [N] (limit %.0f N)" % fmax)
    for s in series:
        pk = s["plan"].analysis["peak_force"]
        print("  %-16s %-10s T = %6.3f s  %5.0f %5.0f %5.0f %5.0f  %s" % (s["case"], s["law"], s["T"], *pk,
              "feasible" if s["plan"].feasible else "NOT feasible"))
    print("wrote", a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
