"""Checks of the settings the worlds and the run configurations are made from.

A bad value is refused where it is given, with a ``ValueError`` that names the setting,
the value and what is allowed -- not found later as a NaN reward, a crash deep inside a
run, or an error about something else. A wrong type (a string for a number) is a bad
value too, so one ``except ValueError`` catches every bad setting (the CLI prints it as
one line). ``bool`` is refused where a number is asked for: ``p=True`` is a slip, not 1.
"""

from __future__ import annotations

import math
import numbers


def _interval(low, high, low_open: bool, high_open: bool) -> str:
    if low is None and high is None:
        return ""
    if high is None:
        return f" {'>' if low_open else '>='} {low:g}"
    if low is None:
        return f" {'<' if high_open else '<='} {high:g}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def number(name: str, value, low: float | None = None, high: float | None = None, *,
           low_open: bool = False, high_open: bool = False, what: str | None = None) -> float:
    """``value`` as a float if it is a finite real number within the bounds (None:
    unbounded; ``*_open``: the bound itself is excluded); else ``ValueError``.
    ``what`` replaces the message's "must be a finite number ..." part."""
    allowed = what or f"must be a finite number{_interval(low, high, low_open, high_open)}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} {allowed}, got {value!r} (a {type(value).__name__})")
    try:
        v = float(value)
    except OverflowError:  # an int too large for a float
        v = math.inf
    bad = (not math.isfinite(v)
           or (low is not None and (v <= low if low_open else v < low))
           or (high is not None and (v >= high if high_open else v > high)))
    if bad:
        raise ValueError(f"{name} {allowed}, got {value!r}")
    return v


def probability(name: str, value, what: str = "a probability") -> float:
    """A finite number in [0, 1]."""
    return number(name, value, what=f"is {what} and must be a finite number in [0, 1]",
                  low=0.0, high=1.0)


def integer(name: str, value, minimum: int | None = None, *, none_ok: bool = False) -> int | None:
    """``value`` as an int if it is an integer (not a bool, not a float such as 5.0)
    at least ``minimum``; None passes when ``none_ok``. Else ``ValueError``."""
    if value is None and none_ok:
        return None
    allowed = "an integer" + (f" >= {minimum}" if minimum is not None else "")
    allowed = ("None or " + allowed) if none_ok else allowed
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be {allowed}, got {value!r} (a {type(value).__name__})")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return int(value)


def choice(name: str, value, allowed: tuple):
    """``value`` if it is one of ``allowed`` and of its type (``1`` is not ``True``);
    else ``ValueError`` listing the choices."""
    for option in allowed:
        if isinstance(value, type(option)) and value == option:
            return option
    listed = ", ".join(repr(option) for option in allowed)
    raise ValueError(f"{name} must be one of {listed}, got {value!r}")
