"""Errors shared by the learning agents."""


class NonFiniteError(RuntimeError):
    """A loss or a prediction became NaN or infinite."""


class DamagedFileError(ValueError):
    """A file the package wrote (a checkpoint, an experience file) cannot be read back:
    cut short, emptied, overwritten, or not the package's file. The message names the
    file and says how to continue."""


class UnsafeFileError(ValueError):
    """A file would have to run code to be read (a checkpoint pickled by an older version):
    refused unless the user says they trust it. The message names the file and how to
    remake it."""


class MazeDefaultsWarning(UserWarning):
    """A Gymnasium task (``env_id``) runs with settings tuned for the robot maze, which
    the user left at their defaults; the message names them and what they cost."""
