"""The errors a user can cause, each as the one line every entry point prints.

A user causes an error by what they give the package: a value (``ValueError``: a bad
setting, a saved run or checkpoint that belongs to another run, a damaged or unsafe file,
``errors.DamagedFileError`` and ``errors.UnsafeFileError`` among them), a folder or a disk
(``OSError``: no permission, a full disk, a run holding the lock, a planted link), or
settings under which a run diverges (``errors.NonFiniteError``, which names what to
lower). Each already says which file or flag and what to do; here it becomes one line,
and the command exits with status 2. Anything else is a bug of the package, whose
traceback is what a report of it needs, so it is left to propagate.

A run that fails in a worker process of the sweep comes back as text; ``describe`` and
``rebuild`` carry a user-caused failure across as its class and message, so the script
that started the sweep reports it as the same one line (``infra.robot_runs.run_agents``).
"""

from __future__ import annotations

import errno as errno_codes

from ..errors import DamagedFileError, NonFiniteError, UnsafeFileError
from ..store.no_follow import PlantedLinkError
from ..store.output import OutputError

USER_ERRORS = (OSError, ValueError, NonFiniteError)
EXIT_USER_ERROR = 2  # argparse's status for a usage error: the same for every user error
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C
INTERRUPTED = "interrupted; the checkpoints are kept, rerun with --resume"

_FULL = (errno_codes.ENOSPC, getattr(errno_codes, "EDQUOT", errno_codes.ENOSPC))
# the package's own classes, by name, for a failure that crossed a process boundary as text
_CLASSES = {cls.__name__: cls for cls in (DamagedFileError, UnsafeFileError, NonFiniteError,
                                          OutputError, PlantedLinkError, OSError, ValueError)}


def is_user_error(err: BaseException) -> bool:
    return isinstance(err, USER_ERRORS)


def one_line(err: BaseException) -> str:
    """``err`` as one line: its message with the line breaks folded; an error of the
    system (``OSError`` with ``strerror``) as ``file: why``, and for a full disk what to do."""
    if isinstance(err, OSError) and err.strerror and not isinstance(err, (OutputError,
                                                                          PlantedLinkError)):
        text = f"{err.filename}: {err.strerror}" if err.filename else err.strerror
        if err.errno in _FULL:
            text += ("; free some space (or give another --out) and rerun with --resume: the "
                     "checkpoints written so far are kept")
        return text
    return " ".join(str(err).split())


def describe(err: BaseException) -> dict | None:
    """A user-caused error as JSON (class name, message, errno, file) for ``rebuild``; None
    for any other error (a bug: its traceback text is what is kept)."""
    if not is_user_error(err):
        return None
    kind = type(err).__name__ if type(err).__name__ in _CLASSES else (
        "OSError" if isinstance(err, OSError) else
        "NonFiniteError" if isinstance(err, NonFiniteError) else "ValueError")
    if isinstance(err, OSError) and err.strerror and kind == "OSError":
        return {"type": kind, "errno": err.errno, "strerror": err.strerror,
                "filename": None if err.filename is None else str(err.filename)}
    return {"type": kind, "message": one_line(err)}


def rebuild(description: dict, prefix: str = "") -> BaseException:
    """The error ``describe`` described, ``prefix`` (e.g. the run's name) before its message."""
    if description["type"] == "OSError" and "strerror" in description:
        filename = description["filename"]
        return OSError(description["errno"], description["strerror"],
                       filename if filename is None else prefix + filename)
    return _CLASSES.get(description["type"], ValueError)(prefix + description["message"])
