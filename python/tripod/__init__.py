"""tripod: plan, simulate and control the parallel manipulator-tripod (Nesmianov et al., CIT&DS 2015).

The Python face of the project's C++ libraries (python/README.md)::

    import numpy as np, tripod
    r = tripod.Robot()                                   # the paper's machine (config/paper.yaml)
    r = tripod.Robot.from_file("config/paper.yaml")      # or a robot file; Robot(OB=0.3, ...) changes parameters
    l = r.ik([[-0.297, 1.117, 0.7595, 0.323]])           # (N, 4) poses -> (N, 4) lengths, eq. 1
    q, ok = r.fk(l, return_mask=True)                    # lengths -> poses, eq. 2 (NaN rows where none)
    p = r.plan([1.4, 1.5, 1.352, 0.903], [0.1, 1.4, 0.2], law="line-cubic")
    tr = p.trajectory()                                  # the CSV's columns: tr.t, tr.F1, tr["x"], tr.array
    p.to_dict(), p.analysis, p.certificate               # what `tripod --json plan` prints
    s = r.simulate([1.4, 1.5, 1.352, 0.903], [0.1, 1.4, 0.2])   # the closed loop, as `tripod simulate`
    st = tripod.Station()                                # the client of a running `tripod station`

Errors are ``tripod.Error`` (a ValueError) with the one-line message the tool prints.
"""

from . import _tripod
from ._table import Table
from ._tripod import (COMPARE_COLUMNS, TELEMETRY_COLUMNS, TRAJECTORY_COLUMNS, Error, Plan, Robot, Simulation,
                      paper_spec)

__version__ = _tripod.__version__

TRAJECTORY_COLUMNS = tuple(TRAJECTORY_COLUMNS)
COMPARE_COLUMNS = tuple(COMPARE_COLUMNS)
TELEMETRY_COLUMNS = tuple(TELEMETRY_COLUMNS)


def _trajectory(self, dt=None):
    """The move sampled every dt [s] (default the plan's) and at its end, in the trajectory CSV's columns
    (t, l1..l4, dl1..dl4, x, y, z, phi, F1..F4; SI units; forces NaN where the pose is singular), as
    `tripod plan --csv` writes them (there rounded to 6-9 digits). Raises tripod.Error when no duration
    works (the tool then writes no CSV)."""
    return Table(self._table(dt), TRAJECTORY_COLUMNS)


Plan.trajectory = _trajectory
Simulation.records = property(lambda self: Table(self._records(), TRAJECTORY_COLUMNS),
                              doc="The measured move in the trajectory CSV's columns (`simulate --csv`)")
Simulation.compare = property(lambda self: Table(self._compare(), COMPARE_COLUMNS),
                              doc="Program against measured lengths, contour error, progress (`simulate --compare`)")
Simulation.telemetry = property(lambda self: Table(self._telemetry(), TELEMETRY_COLUMNS),
                                doc="The DCU's telemetry samples (`simulate --telemetry`)")


def load(path, hinge_limits=None):
    """A robot file (YAML): the same as Robot.from_file."""
    return Robot.from_file(path, hinge_limits)


from .station import Station, Stream, Jog  # noqa: E402  (pure Python: the station's HTTP API)

__all__ = ["Robot", "Plan", "Simulation", "Table", "Error", "Station", "Stream", "Jog", "load", "paper_spec",
           "TRAJECTORY_COLUMNS", "COMPARE_COLUMNS", "TELEMETRY_COLUMNS"]
