"""ctest python_fig6: examples/python/fig6.py run as a user runs it; its PNG exists and is a drawing, and the
numbers it plotted are the tool's: `tripod plan --csv` for every series, `tripod dynamics` at instants."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import L0, SOURCE_DIR, csv, run_tool

OUT = os.environ.get("TRIPOD_FIG6_OUT", "/tmp/tripod-fig6.png")


@pytest.fixture(scope="module")
def figure():
    for f in (OUT, os.path.splitext(OUT)[0] + ".json"):
        if os.path.exists(f):
            os.remove(f)
    p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "examples", "python", "fig6.py"), OUT],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    with open(os.path.splitext(OUT)[0] + ".json") as f:
        return {"stdout": p.stdout, "data": json.load(f)}


def test_the_png_is_a_drawing(figure):
    import matplotlib.image
    with open(OUT, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(OUT) > 20000
    img = matplotlib.image.imread(OUT)
    assert img.shape[0] > 400 and img.shape[1] > 600
    rgb = img[:, :, :3].reshape(-1, 3)
    # mostly white paper, with the curves' colours on it: red and blue pixels both present
    white = (rgb > 0.95).all(axis=1).mean()
    assert 0.5 < white < 0.99
    red = ((rgb[:, 0] > 0.6) & (rgb[:, 1] < 0.35) & (rgb[:, 2] < 0.35)).sum()
    blue = ((rgb[:, 2] > 0.5) & (rgb[:, 0] < 0.3)).sum()
    assert red > 500 and blue > 500, (red, blue)


def test_the_plotted_forces_are_the_tools(figure, tmp_path):
    series = figure["data"]["series"]
    assert [(s["case"], s["law"]) for s in series] == [("as written", "link-sine"), ("as written", "line-cubic"),
                                                       ("nearest feasible", "link-sine"), ("nearest feasible", "line-cubic")]
    for k, s in enumerate(series):
        args = ["plan", "--from", csv(L0), "--to", csv(s["to"]), "--law", s["law"], "--payload", s["payload"],
                "--csv", tmp_path / ("s%d.csv" % k)]
        if s["T_given"]:
            args += ["--T", s["T"]]
        if s["hold_fraction"] is not None:
            args += ["--hold-forces", "--hold-fraction", s["hold_fraction"]]
        j = run_tool(*args)
        assert j["T"] == s["T"] and j["feasible"] == s["feasible"]
        assert j["peak_force"] == s["peak_force"]
        ref = np.loadtxt(tmp_path / ("s%d.csv" % k), delimiter=",", skiprows=1)
        assert np.allclose(ref[:, 0], s["t"], atol=1e-6)
        assert np.allclose(ref[:, 13:17].T, s["F"], atol=1e-6)
        for c in s["checks"]:
            d = run_tool("dynamics", "--q", csv(c["q"]), "--qdd", csv(c["qdd"]), "--payload", s["payload"])
            assert np.allclose(d["F"], c["F"], rtol=1e-12, atol=1e-9)


def test_the_figures_are_the_papers_case(figure):
    series = figure["data"]["series"]
    written = [s for s in series if s["case"] == "as written"]
    feasible = [s for s in series if s["case"] == "nearest feasible"]
    # as written, link 4 pulls 6791-6868 N by law against the 2300 N actuator (README, the demo's page)
    for s in written:
        assert 6750 < s["peak_force"][3] < 6950 and not s["feasible"]
    # the nearest feasible case keeps every link within the limit, and takes longer than 7.1 s
    for s in feasible:
        assert max(s["peak_force"]) < 2300 and s["feasible"] and s["T"] > 7.1
    assert "wrote" in figure["stdout"]
