"""Where a run writes, safely: the output folder checked before the work, a lock so that
two runs of one experiment cannot write into one folder at once, and files written whole
or not at all.

A run that finishes must not lose its result to a folder it cannot write (the check comes
first), a half-written JSON must never replace a good one (a temporary file in the same
folder, then one rename), and two runs of the same experiment into the same folder, or two
writers of one run's folder, would interleave their rows: the second is refused with the
first one's name. Lock and temporary files are never opened through a planted link.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import shutil
import socket
import tempfile
from pathlib import Path

from .no_follow import naming, open_existing, open_new, refuse_link

try:  # POSIX: an advisory lock the kernel drops when its holder dies
    import fcntl
except ImportError:  # pragma: no cover - Windows: the lock file's existence is the lock
    fcntl = None


class OutputError(OSError):
    """The output folder cannot be used (not a folder, not writable, ...): one line for
    the user, with what to do."""


class OutputLocked(OutputError):
    """Another run of the same experiment is writing into the same folder."""


def prepare_output_dir(out: Path) -> Path:
    """Make ``out`` (and its parents) if needed and check that a file can be written in it;
    raise ``OutputError`` saying what is wrong otherwise. Returns the resolved path."""
    out = Path(out).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: is a file, not a folder; give a folder (it is made "
                          "if it does not exist)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        parent = next((p for p in out.parents if p.exists() and not p.is_dir()), out)
        raise OutputError(f"--out {out}: {parent} is a file, so no folder can be made "
                          "under it; give another folder") from None
    except PermissionError:
        raise OutputError(f"--out {out}: no permission to make this folder; give a folder "
                          "you can write to") from None
    try:  # the work may take hours: find out now whether its result can be kept
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        raise OutputError(f"--out {out}: cannot write into this folder ({err.strerror or err}); "
                          "give a folder you can write to") from None
    return out


def _holder() -> str:
    started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    return f"process {os.getpid()} on {socket.gethostname()}, started {started}"


@contextlib.contextmanager
def output_lock(out: Path, name: str):
    """Hold the lock of experiment ``name`` in folder ``out`` for the ``with`` block.

    The lock file (``.<name>.lock``) names its holder; it stays in the folder when the
    run ends (removing it could let two later runs both think they hold it), and a lock
    left by a run that died is free again: the kernel drops the lock with its process.
    """
    def refusal(holder: str) -> OutputError:
        return OutputLocked(f"{out}: {name} is already being run into this folder by "
                            f"{holder}; wait for it to finish, or give another --out")
    with held_lock(Path(out) / f".{name}.lock", refusal) as path:
        yield path


@contextlib.contextmanager
def run_folder_lock(folder: Path):
    """Hold the lock of one run's folder (``.run.lock``) for the ``with`` block: the one
    writer of its metrics and checkpoint, whichever experiment (or direct call) runs it.
    Two experiments share run folders (``model_error_compounding`` resumes
    ``mbpo_robot``'s runs), so an experiment's own lock cannot keep them apart."""
    def refusal(holder: str) -> OutputError:
        return OutputLocked(f"{folder}: this run's folder is being written by {holder}; wait "
                            "for it to finish (it may be another experiment that shares the "
                            "run), or give another --out")
    with held_lock(Path(folder) / ".run.lock", refusal) as path:
        yield path


def start_afresh(out_dir: str | Path) -> None:
    """Empty a run's folder for a fresh start (its lock file aside), holding its lock, so
    that a run another process is writing there is refused rather than deleted under it."""
    out = Path(out_dir)
    refuse_link(out)  # a planted link would have the target's files deleted
    if not out.is_dir():
        return
    with run_folder_lock(out) as lock:
        for child in out.iterdir():
            if child == lock:
                continue
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()


@contextlib.contextmanager
def held_lock(path: Path, refusal):
    """Hold an exclusive lock on the file ``path`` (made if needed, never through a link:
    ``no_follow``) for the ``with`` block, writing this process into it; where another
    holds it, raise ``refusal(holder)``, the holder as its lock file names it."""
    fd = open_existing(path, os.O_RDWR | os.O_CREAT)
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or "another run"
                raise refusal(holder) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, (_holder() + "\n").encode(), 0)
        yield path
    finally:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all: a temporary file in the same
    folder (new, never through a link: ``no_follow``), flushed to disk, then renamed over
    ``path`` (one step for the file system)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = open_new(tmp)
    try:
        with naming(path), os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
