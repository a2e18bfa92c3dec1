"""Named columns over one 2-D numpy array: the trajectory CSV's table, and the simulator's."""

import numpy as np


class Table:
    """A table of named columns: ``t.array`` is the (rows, columns) array, ``t["F1"]`` or ``t.F1`` a column
    (a view), ``t.columns`` the names in the CSV's order. ``t.to_csv(path)`` writes it as the tool does."""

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

    def to_csv(self, path):
        """Writes the table as the tool writes it: its header, then every number in the tool's precision
        policy for its column's quantity (1 us, 1 nm, 1 uN, 9 significant digits for rates; the same
        bytes as ``tripod simulate --csv``). Only the tool's own tables: another raises tripod.Error."""
        from ._tripod import _table_csv
        text = _table_csv(list(self.columns), self.array)
        with open(path, "w") as f:
            f.write(text)