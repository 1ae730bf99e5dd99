"""The experience file of report §4: real transitions stored as the robot moves.

"While the robot is moving around in the world during an actual trial, each state,
action, next state tuple is stored to a file. ... Before planning begins, the system
recalls each state, action, next state tuple and ... uses this tuple as a training sample
to the network." (report §4)

The file is CSV with a header, one row per real step, readable by ``numpy.loadtxt``,
pandas or a spreadsheet::

    lane,trial,step,x,y,action,reward,next_x,next_y

``x`` is the column and ``y`` the row of the robot's cell (the report's "x, y
coordinates"). Every ``write`` is flushed, so an interrupted run loses no row it had
written; ``load_transitions`` rejects a malformed or truncated file, naming the line.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

COLUMNS = ("lane", "trial", "step", "x", "y", "action", "reward", "next_x", "next_y")
_INTEGER = {"lane", "trial", "step", "x", "y", "action", "next_x", "next_y"}


class TransitionLog:
    """Appends real transitions to a CSV file as they happen (use as a context manager)."""

    def __init__(self, path: str | Path, append: bool = False):
        """A new file (``append=False``), or more rows at the end of an existing,
        well-formed one (``append=True``, for resuming an interrupted run)."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if append:
            self.rows_written = len(load_transitions(self.path)["lane"])
            self._file = self.path.open("a", newline="")
        else:
            self.rows_written = 0
            self._file = self.path.open("w", newline="")
            self._file.write(",".join(COLUMNS) + "\n")
            self._file.flush()

    def write(self, lane, trial, step, x, y, action, reward, next_x, next_y):
        """One row per element; every argument is a scalar or an array of equal length."""
        columns = np.broadcast_arrays(*map(np.asarray, (lane, trial, step, x, y, action, reward,
                                                        next_x, next_y)))
        rows = []
        for values in zip(*(c.ravel() for c in columns)):
            rows.append(",".join(repr(float(v)) if name == "reward" else str(int(v))
                                 for name, v in zip(COLUMNS, values)))
        self._file.write("\n".join(rows) + "\n")
        self._file.flush()
        self.rows_written += len(rows)

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def load_transitions(path: str | Path) -> dict[str, np.ndarray]:
    """Read an experience file into one array per column.

    Raises ``ValueError`` naming the file and line for a wrong header, a row with the wrong
    number of fields (a truncated last line included) or a field that is not a number.
    """
    path = Path(path)
    text = path.read_text()
    lines = text.splitlines()
    if not lines or lines[0].strip() != ",".join(COLUMNS):
        raise ValueError(f"{path}, line 1: the header must be {','.join(COLUMNS)!r}")
    if not text.endswith("\n"):
        raise ValueError(f"{path}, line {len(lines)}: the file ends mid-row (truncated)")
    values = {name: [] for name in COLUMNS}
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != len(COLUMNS):
            raise ValueError(f"{path}, line {number}: {len(fields)} fields, expected {len(COLUMNS)}")
        for name, field in zip(COLUMNS, fields):
            try:
                values[name].append(int(field) if name in _INTEGER else float(field))
            except ValueError:
                raise ValueError(f"{path}, line {number}: {name} = {field!r} is not a number") from None
    return {name: np.array(v, dtype=np.int64 if name in _INTEGER else float)
            for name, v in values.items()}


def truncate_transitions(path: str | Path, n_rows: int) -> dict[str, np.ndarray]:
    """Keep the first ``n_rows`` rows of an experience file and return them (as
    ``load_transitions``): the rows an interrupted trial wrote after the last saved state,
    a half-written last line among them, are dropped. The file is replaced atomically, so
    an interruption here leaves either the old file or the new one."""
    path = Path(path)
    lines = path.read_text().split("\n")
    head = "\n".join(lines[:n_rows + 1]) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(head)
    try:
        data = load_transitions(tmp)
    except ValueError as err:
        tmp.unlink()
        raise ValueError(f"{path}: the first {n_rows} rows, which the saved state was taken "
                         f"after, are not intact ({err})") from None
    if len(data["lane"]) < n_rows:
        tmp.unlink()
        raise ValueError(f"{path} holds {len(data['lane'])} rows, but the saved state was "
                         f"taken after {n_rows}: the file does not belong to this state")
    os.replace(tmp, path)
    return data
