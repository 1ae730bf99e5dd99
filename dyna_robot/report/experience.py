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
written; ``load_transitions`` rejects a malformed, truncated or out-of-range file with
``DamagedFileError`` (a ``ValueError``), naming the file and line.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import DamagedFileError
from ..store.no_follow import open_existing, replace_with
from ..worlds.grid import N_ACTIONS

COLUMNS = ("lane", "trial", "step", "x", "y", "action", "reward", "next_x", "next_y")
_INTEGER = {"lane", "trial", "step", "x", "y", "action", "next_x", "next_y"}
# what to do about a file the reader refuses: it is the run's record, so only a fresh run
# can write a good one
_ADVICE = ("the file is damaged or was not written for this run: check the path, or delete "
           "it (and the run's checkpoint) to start the run afresh")


class TransitionLog:
    """Appends real transitions to a CSV file as they happen (use as a context manager).

    ``shape`` (the maze's rows, cols), when given, is checked on every cell written, and
    on the rows already in the file when appending.
    """

    def __init__(self, path: str | Path, append: bool = False,
                 shape: tuple[int, int] | None = None):
        """A new file (``append=False``), or more rows at the end of an existing,
        well-formed one (``append=True``, for resuming an interrupted run)."""
        self.path = Path(path)
        self.shape = shape
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if append:
            self.rows_written = len(load_transitions(self.path, shape=shape)["lane"])
            flags = os.O_WRONLY | os.O_APPEND
        else:
            self.rows_written = 0
            flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC
        # never through a link planted in the file's place (``store.no_follow``)
        self._file = os.fdopen(open_existing(self.path, flags), "w", newline="")
        if not append:
            self._file.write(",".join(COLUMNS) + "\n")
            self._file.flush()

    def write(self, lane, trial, step, x, y, action, reward, next_x, next_y):
        """One row per element; every argument is a scalar or an array of equal length.
        Rows the reader would refuse (a non-finite reward, an action or cell out of
        range) raise ``ValueError`` before anything is written."""
        columns = np.broadcast_arrays(*map(np.asarray, (lane, trial, step, x, y, action, reward,
                                                        next_x, next_y)))
        problem = _first_problem(dict(zip(COLUMNS, (c.ravel() for c in columns))), self.shape)
        if problem is not None:
            index, message = problem
            raise ValueError(f"{self.path}: not writing row {index} of this call: {message}; "
                             "the transition comes from a world with bad settings or a bug")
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


def _first_problem(values: dict[str, np.ndarray], shape) -> tuple[int, str] | None:
    """The first row (0-based) whose values no run can have written, and what is wrong
    with it; None if every row is in range."""
    bounds = {name: (0, None) for name in ("lane", "trial", "step")}
    bounds["action"] = (0, N_ACTIONS - 1)
    rows, cols = (None, None) if shape is None else shape
    for name in ("x", "next_x"):
        bounds[name] = (0, None if cols is None else cols - 1)
    for name in ("y", "next_y"):
        bounds[name] = (0, None if rows is None else rows - 1)
    first = None
    for name in COLUMNS:
        column = np.asarray(values[name])
        bad = ~np.isfinite(column.astype(float))
        what = "is not finite"
        if name != "reward" and not bad.any():
            low, high = bounds[name]
            bad = (column < low) | (column > high if high is not None else False)
            what = f"is outside {low}..{high}" if high is not None else f"is below {low}"
            if name in ("x", "next_x") and high is not None:
                what += f" (the maze has {cols} columns)"
            elif name in ("y", "next_y") and high is not None:
                what += f" (the maze has {rows} rows)"
        hits = np.flatnonzero(bad)
        if hits.size and (first is None or hits[0] < first[0]):
            first = (int(hits[0]), f"{name} = {column[hits[0]].item()!r} {what}")
    return first


def _decode(data: bytes, path: Path) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise DamagedFileError(f"{path}: byte {err.start} is not text, so this is not an "
                               f"experience file (CSV); {_ADVICE}") from None


def _parse(text: str, path: Path, shape) -> dict[str, np.ndarray]:
    """The rows of ``text`` (a whole file, header first, ending with a newline); errors
    name ``path`` and the line."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != ",".join(COLUMNS):
        raise DamagedFileError(f"{path}, line 1: the header must be {','.join(COLUMNS)!r}; "
                               f"{_ADVICE}")
    if not text.endswith("\n"):
        raise DamagedFileError(f"{path}, line {len(lines)}: the file ends mid-row (truncated); "
                               f"{_ADVICE}")
    values = {name: [] for name in COLUMNS}
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != len(COLUMNS):
            raise DamagedFileError(f"{path}, line {number}: {len(fields)} fields, expected "
                                   f"{len(COLUMNS)}; {_ADVICE}")
        for name, field in zip(COLUMNS, fields):
            try:
                values[name].append(int(field) if name in _INTEGER else float(field))
            except ValueError:
                raise DamagedFileError(f"{path}, line {number}: {name} = {field!r} is not a "
                                       f"number; {_ADVICE}") from None
    data = {name: _column(name, v, path) for name, v in values.items()}
    problem = _first_problem(data, shape)
    if problem is not None:
        index, message = problem
        raise DamagedFileError(f"{path}, line {index + 2}: {message}; {_ADVICE}")
    return data


def _column(name: str, values: list, path: Path) -> np.ndarray:
    """One column as an array; an integer too large for int64 (a cell of 20 digits) names
    its line instead of numpy's bare ``OverflowError``."""
    if name not in _INTEGER:
        return np.array(values, dtype=float)
    try:
        return np.array(values, dtype=np.int64)
    except OverflowError:
        index = next(i for i, v in enumerate(values) if not -2**63 <= v < 2**63)
        raise DamagedFileError(f"{path}, line {index + 2}: {name} = {values[index]} is too large "
                               f"for an integer of 64 bits; {_ADVICE}") from None


def load_transitions(path: str | Path, shape: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """Read an experience file into one array per column.

    Raises ``DamagedFileError`` (a ``ValueError``) naming the file and line for bytes that
    are not text, a wrong header, a row with the wrong number of fields (a truncated last
    line included), a field that is not a number, a reward that is not finite, an action
    outside 0..3 or a negative lane, trial, step or cell; with ``shape`` (the maze's rows,
    cols), also for a cell outside the maze.
    """
    path = Path(path)
    return _parse(_decode(path.read_bytes(), path), path, shape)


def truncate_transitions(path: str | Path, n_rows: int,
                         shape: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """Keep the first ``n_rows`` rows of an experience file and return them (as
    ``load_transitions``): the rows an interrupted trial wrote after the last saved state,
    a half-written last line among them, are dropped. The file is replaced atomically, so
    an interruption here leaves either the old file or the new one."""
    path = Path(path)
    # the rows after the saved state may be half-written, so only the kept part is decoded
    # and checked, in memory, naming the file itself and its own line numbers
    parts = path.read_bytes().split(b"\n")
    complete = len(parts) - 2  # rows followed by a newline (the header and the tail aside)
    head = _decode(b"\n".join(parts[:n_rows + 1]) + b"\n", path)
    if complete < n_rows and head.split("\n", 1)[0].strip() == ",".join(COLUMNS):
        raise DamagedFileError(f"{path} holds {max(complete, 0)} complete rows, but the saved "
                               f"state was taken after {n_rows}: the file is incomplete or not "
                               "this run's; delete it and the run's checkpoint to start the "
                               "run afresh")
    data = _parse(head, path, shape)
    replace_with(path, head.encode())  # whole or not at all, never through a planted link
    return data
