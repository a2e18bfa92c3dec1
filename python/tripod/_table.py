"""Named columns over one 2-D numpy array: the trajectory CSV's table, and the simulator's."""

import numpy as np


class Table:
    """A table of named columns: ``t.array`` is the (rows, columns) array, ``t["F1"]`` or ``t.F1`` a column
    (a view), ``t.columns`` the names in the CSV's order. ``t.to_csv(path)`` writes the tool's header."""

    __slots__ = ("array", "columns", "_index")

    def __init__(self, array, columns):
        array = np.asarray(array, dtype=float)
        columns = tuple(columns)
        if array.ndim != 2 or array.shape[1] != len(columns):
            raise ValueError("Table: %d columns named, array of shape %s" % (len(columns), array.shape))
        self.array = array
        self.columns = columns
        self._index = {c: k for k, c in enumerate(columns)}

    def __getitem__(self, name):
        if isinstance(name, str):
            return self.array[:, self._index[name]]
        # a list of names: those columns, as an (rows, len(names)) array
        return self.array[:, [self._index[n] for n in name]]

    def __getattr__(self, name):
        try:
            return self.array[:, object.__getattribute__(self, "_index")[name]]
        except KeyError:
            raise AttributeError(name) from None

    def __len__(self):
        return self.array.shape[0]

    def __contains__(self, name):
        return name in self._index

    def __repr__(self):
        return "<tripod.Table %d rows: %s>" % (len(self), ",".join(self.columns))

    def to_dict(self):
        """The columns as a dict of 1-D arrays (views)."""
        return {c: self.array[:, k] for k, c in enumerate(self.columns)}

    def to_csv(self, path, fmt="%.9g"):
        """Writes the table as CSV with its header (the tool's columns)."""
        np.savetxt(path, self.array, delimiter=",", header=",".join(self.columns), comments="", fmt=fmt)
