"""Shared fixtures: the module, the paper's robot, and the tool (TRIPOD_TOOL, set by CMake) with --json."""

import json
import os
import subprocess

import pytest

import tripod

SOURCE_DIR = os.environ.get("TRIPOD_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
PAPER_YAML = os.path.join(SOURCE_DIR, "config", "paper.yaml")
TOOL = os.environ.get("TRIPOD_TOOL")

L0 = [1.400, 1.500, 1.352, 0.903]      # the paper's initial reading


class ToolError(Exception):
    def __init__(self, code, err):
        super().__init__(err)
        self.code = code
        self.err = err


def run_tool(*args, timeout=120, config=None):
    """`tripod --json ARGS`: the JSON it prints; ToolError(code, stderr) when it exits non-zero."""
    if not TOOL:
        pytest.skip("TRIPOD_TOOL is not set (ctest sets it)")
    cmd = [TOOL, "--json", "--config", config or PAPER_YAML] + [str(a) for a in args]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise ToolError(p.returncode, p.stderr.strip())
    return json.loads(p.stdout)


def tool_error(*args, **kw):
    """The one line the tool prints for an error, without its 'tripod: error: ' prefix."""
    with pytest.raises(ToolError) as e:
        run_tool(*args, **kw)
    line = e.value.err.splitlines()[-1]
    assert line.startswith("tripod: error: "), line
    return line[len("tripod: error: "):]


def csv(v):
    return ",".join(repr(float(x)) for x in v)


@pytest.fixture(scope="session")
def robot():
    return tripod.Robot.from_file(PAPER_YAML)


@pytest.fixture(scope="session")
def tool():
    return run_tool
