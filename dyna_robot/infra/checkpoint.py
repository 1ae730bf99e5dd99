"""Saving a run's whole state, and refusing to resume another run's: one mechanism for
both drivers of the Dyna loop (the report's trial-by-trial runs, ``report.run_by_trial``,
and the robot agents' runs, ``robot.driver``).

A checkpoint is a pickle of a dict: the run's ``identity`` (a JSON-able dict of its seed
and settings) and its state (Q-hat or networks, world model, buffers, generator states,
counters, results so far). It is written to a temporary file and renamed, so an
interruption leaves the old checkpoint or the new one, never half of one. Loading one
whose identity differs from the run's raises ``ValueError``: a checkpoint is resumed only
by the run that wrote it. One that cannot be read back (empty, cut short by a full disk
or a copy, overwritten) raises ``errors.DamagedFileError`` naming the file.

Plain pickle holds numpy arrays, torch tensors and generator states alike, so the
report's numpy-only core needs no torch to save itself. Load only checkpoints you wrote.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Callable

from ..errors import DamagedFileError


class Checkpoint:
    """The checkpoint file of one run.

    ``same(saved_identity, identity)`` decides whether a saved identity is this run's
    (default: equality); the robot driver lets settings added after a checkpoint was
    written take their defaults first.
    """

    def __init__(self, path: str | Path, identity: dict | None = None,
                 same: Callable[[dict, dict], bool] | None = None):
        self.path = Path(path)
        self.identity = identity
        self.same = same or (lambda saved, mine: saved == mine)

    def save(self, state: dict) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            with open(tmp, "wb") as f:
                pickle.dump({**state, "identity": self.identity}, f, protocol=pickle.HIGHEST_PROTOCOL)
                f.flush()
                os.fsync(f.fileno())  # on disk before the rename, so a crash cannot leave it empty
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)  # the old checkpoint is still whole; no half copy
            raise

    def load(self) -> dict | None:
        """The saved state (with its ``identity``), or None if there is no checkpoint."""
        if not self.path.exists():
            return None
        with open(self.path, "rb") as f:
            try:
                saved = pickle.load(f)  # our own file (see the module's note)
            except (OSError, MemoryError):  # the disk or the machine, not the file
                raise
            except Exception as err:  # a cut pickle fails in many ways (EOF, bad opcode, ...)
                why = " ".join(str(err).split())  # one line, as the command line prints it
                raise self._damaged(f"it cannot be read back ({type(err).__name__}: {why})") from err
        if not isinstance(saved, dict) or "identity" not in saved:
            raise self._damaged(f"it holds a {type(saved).__name__}, not a run's saved state")
        if self.identity is not None and not self.same(saved.get("identity"), self.identity):
            raise ValueError(f"{self.path} belongs to another run (other settings or another "
                             f"seed: {saved.get('identity')}); this run is {self.identity}. "
                             "Remove it, or choose another folder, to start afresh")
        return saved

    def _damaged(self, why: str) -> DamagedFileError:
        return DamagedFileError(
            f"{self.path} is damaged or incomplete: {why}. It may have been cut short (a full "
            f"disk, an interrupted copy) or overwritten. To continue, delete {self.path} and "
            "run again, which starts the run afresh (a robot run: or run it without --resume)")
