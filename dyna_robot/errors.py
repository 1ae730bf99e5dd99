"""Errors shared by the learning agents."""


class NonFiniteError(RuntimeError):
    """A loss or a prediction became NaN or infinite."""
