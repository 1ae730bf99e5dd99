"""Opening the files a run makes for itself -- lock files, temporary files, the metrics it
appends to -- without following a symbolic link that someone planted in their place.

A run writes into folders others can write to (a shared ``--out``, a downloaded run
folder). A link named ``checkpoint.pt.tmp`` or ``.NAME.lock`` pointing elsewhere would
make a plain ``open`` write through it into the target: any file the user can write.
Here the last part of the path is opened with ``O_NOFOLLOW`` (a link there fails
instead of being followed), a temporary file is created with ``O_EXCL`` (it must be
new: a link, even one to nowhere, is never reused), and what is opened must be a
regular file. A refusal is a ``PlantedLinkError`` naming the path and what to do.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path

# O_NOFOLLOW is POSIX; where it is missing (Windows) links need privileges to make, and
# the check below (is it a link?) still refuses one found in place
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class PlantedLinkError(OSError):
    """A file a run makes for itself is a symbolic link (or not a regular file): refused,
    one line naming it."""


def _refuse(path: Path, what: str) -> PlantedLinkError:
    return PlantedLinkError(f"{path} is {what}, where this run keeps a file of its own; it is "
                            "not followed. Remove it (someone else may have put it there) and "
                            "run again")


def refuse_link(path: str | Path) -> None:
    """Raise ``PlantedLinkError`` if ``path`` is a symbolic link (a folder about to be
    emptied: through a link, what would go is the target's)."""
    if Path(path).is_symlink():
        raise _refuse(Path(path), "a symbolic link")


def open_new(path: str | Path) -> int:
    """A file descriptor of ``path`` created afresh for writing (``O_EXCL``). A regular
    file already there is what an interrupted write of this kind left (the folder's
    lock keeps other writers out), so it is removed first; a link is refused."""
    path = Path(path)
    for _ in range(2):
        try:
            return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o644)
        except FileExistsError:
            kind = os.lstat(path).st_mode
            if not stat.S_ISREG(kind):
                raise _refuse(path, "a symbolic link" if stat.S_ISLNK(kind) else
                              "not a regular file") from None
            path.unlink()  # our own leftover, a regular file: unlinking it touches nothing else
    raise _refuse(path, "made again as soon as it is removed")  # pragma: no cover - a race


def open_existing(path: str | Path, flags: int, mode: int = 0o644) -> int:
    """``os.open(path, flags)`` that refuses a link in place of the file (``O_NOFOLLOW``)
    and anything but a regular file (a FIFO would block, a device write elsewhere)."""
    path = Path(path)
    try:
        fd = os.open(path, flags | _NOFOLLOW | _CLOEXEC, mode)
    except OSError as err:
        if err.errno == errno.ELOOP or (not _NOFOLLOW and path.is_symlink()):
            raise _refuse(path, "a symbolic link") from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise _refuse(path, "not a regular file")
    if not _NOFOLLOW and path.is_symlink():  # pragma: no cover - Windows
        os.close(fd)
        raise _refuse(path, "a symbolic link")
    return fd


@contextlib.contextmanager
def naming(path: str | Path):
    """An ``OSError`` of the system without a file (a write's or an fsync's: a full disk,
    ENOSPC) raised again naming ``path``, so its one line says which file failed."""
    try:
        yield
    except OSError as err:
        if err.filename is None and err.strerror:
            raise OSError(err.errno, err.strerror, str(path)) from err
        raise


def replace_with(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all: a new temporary file beside it
    (``open_new``), flushed to disk, then renamed over ``path``. The rename replaces a
    link at ``path`` itself, never its target."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fd = open_new(tmp)
    try:
        with naming(path), os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())  # on disk before the rename, so a crash cannot leave it empty
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # the old file is still whole; leave no half copy
        raise
