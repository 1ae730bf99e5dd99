"""Saving a run's whole state, and refusing to resume another run's: one mechanism for
both drivers of the Dyna loop (the report's trial-by-trial runs, ``report.run_by_trial``,
and the robot agents' runs, ``robot.driver``).

A checkpoint holds the run's ``identity`` (a JSON-able dict of its seed and settings) and
its state (Q-hat or networks, world model, buffers, generator states, counters, results
so far) as data only (``store.data_state``: arrays and JSON, no pickle), so a checkpoint
planted in a shared or downloaded run folder cannot run code when it is resumed. The
identity is read and checked before anything else: loading one whose identity differs
from the run's raises ``ValueError``, so a checkpoint is resumed only by the run that
wrote it. One that cannot be read back (empty, cut short by a full disk or a copy,
overwritten) raises ``errors.DamagedFileError`` naming the file.

A checkpoint written by an older version is a pickle, which runs code as it is read: it
is refused (``errors.UnsafeFileError``, saying how to remake it) unless it is trusted --
``trust=True``, or ``--trust-checkpoints`` on the command line, which sets
``TRUST_VARIABLE`` for the run and the sweep's worker processes it starts. Its next save
is in the new format.

A save goes to a new temporary file beside the checkpoint (never through a link planted
there, ``store.no_follow``), flushed to disk and renamed, so an interruption leaves the
old checkpoint or the new one, never half of one.
"""

from __future__ import annotations

import contextlib
import os
import pickle
from pathlib import Path
from typing import Callable

from ..errors import DamagedFileError, UnsafeFileError
from . import data_state
from .no_follow import naming, open_existing, open_new

TRUST_VARIABLE = "DYNA_ROBOT_TRUST_CHECKPOINTS"  # "1": read old pickled checkpoints too
_PICKLE = b"\x80"  # how every pickle of protocol 2 or later starts (all the older versions wrote)


def trusted_by_default() -> bool:
    """Whether this process was told to trust old pickled checkpoints (--trust-checkpoints)."""
    return os.environ.get(TRUST_VARIABLE) == "1"


@contextlib.contextmanager
def trusting(trust: bool):
    """With ``trust``, old pickled checkpoints are read for the ``with`` block, in this
    process and in the worker processes it starts (they inherit the environment)."""
    before = os.environ.get(TRUST_VARIABLE)
    if trust:
        os.environ[TRUST_VARIABLE] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(TRUST_VARIABLE, None)
        else:
            os.environ[TRUST_VARIABLE] = before


class Checkpoint:
    """The checkpoint file of one run.

    ``same(saved_identity, identity)`` decides whether a saved identity is this run's
    (default: equality); the robot driver lets settings added after a checkpoint was
    written take their defaults first. ``trust``: read an old pickled checkpoint (None:
    as the command line said, ``trusted_by_default``).
    """

    def __init__(self, path: str | Path, identity: dict | None = None,
                 same: Callable[[dict, dict], bool] | None = None, trust: bool | None = None):
        self.path = Path(path)
        self.identity = identity
        self.same = same or (lambda saved, mine: saved == mine)
        self.trust = trust

    def save(self, state: dict) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        fd = open_new(tmp)
        try:
            with naming(self.path), os.fdopen(fd, "wb") as f:
                data_state.write(f, self.identity, state)
                f.flush()
                os.fsync(f.fileno())  # on disk before the rename, so a crash cannot leave it empty
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)  # the old checkpoint is still whole; no half copy
            raise

    def exists(self) -> bool:
        """Whether there is a checkpoint (a link in its place counts: ``load`` refuses it)."""
        return self.path.is_symlink() or self.path.exists()

    def load(self) -> dict | None:
        """The saved state (with its ``identity``), or None if there is no checkpoint."""
        if not self.exists():
            return None
        with os.fdopen(open_existing(self.path, os.O_RDONLY), "rb") as f:
            head = f.read(4)
            f.seek(0)
            if head.startswith(_PICKLE):
                return self._checked(self._unpickle(f))
            if not data_state.is_data_state(head):
                raise self._damaged("it is empty" if not head else "it is not a saved state")
            reader = self._reading(lambda: data_state.Reader(f))
            try:
                identity = self._reading(reader.identity)
                self._check(identity)  # before any of the state is read
                saved = self._reading(reader.state)
            finally:
                reader.close()
        if not isinstance(saved, dict):
            raise self._damaged(f"it holds a {type(saved).__name__}, not a run's saved state")
        return {**saved, "identity": identity}

    def _reading(self, step: Callable):
        """``step()``, a failure to read the file raised as the file's damage."""
        try:
            return step()
        except (OSError, MemoryError):  # the disk or the machine, not the file
            raise
        except Exception as err:  # a cut archive fails in many ways (bad zip, EOF, a key)
            raise self._unreadable(err) from err

    def _unpickle(self, f) -> dict:
        """An old pickled checkpoint, read only when trusted (reading it can run code)."""
        trust = trusted_by_default() if self.trust is None else self.trust
        if not trust:
            raise UnsafeFileError(
                f"{self.path} is a checkpoint in the old pickle format, and reading a pickle can "
                "run code, so it is not read. To remake it, run again without --resume (or "
                f"delete {self.path}); if you made it yourself, add --trust-checkpoints "
                "(trust=True) to read it")
        try:
            return pickle.load(f)  # trusted by the user: their own file
        except (OSError, MemoryError):
            raise
        except Exception as err:  # a cut pickle fails in many ways (EOF, bad opcode, ...)
            raise self._unreadable(err) from err

    def _checked(self, saved) -> dict:
        if not isinstance(saved, dict) or "identity" not in saved:
            raise self._damaged(f"it holds a {type(saved).__name__}, not a run's saved state")
        self._check(saved["identity"])
        return saved

    def _check(self, identity) -> None:
        if self.identity is not None and not self.same(identity, self.identity):
            raise ValueError(f"{self.path} belongs to another run (other settings or another "
                             f"seed: {identity}); this run is {self.identity}. "
                             "Remove it, or choose another folder, to start afresh")

    def unreadable(self, err: Exception) -> DamagedFileError:
        """The error to raise when the loaded state cannot be restored (a part missing,
        ``KeyError: 'rows'``, or of the wrong shape): the file is damaged, and named."""
        return self._unreadable(err)

    def _unreadable(self, err: Exception) -> DamagedFileError:
        why = " ".join(str(err).split())  # one line, as the command line prints it
        return self._damaged(f"it cannot be read back ({type(err).__name__}: {why})")

    def _damaged(self, why: str) -> DamagedFileError:
        return DamagedFileError(
            f"{self.path} is damaged or incomplete: {why}. It may have been cut short (a full "
            f"disk, an interrupted copy) or overwritten. To continue, delete {self.path} and "
            "run again, which starts the run afresh (a robot run: or run it without --resume)")
