"""The experiment scripts' shared arguments, checked once when the command line is read,
before any run starts.

Every script's parser is an ``ExperimentParser``: after parsing, a count (``--runs``,
``--trials``, ``--steps``, ``--seeds``, ...) below 1 and a ``--device`` torch cannot use
here are refused through ``parser.error`` (usage, one line naming the flag, exit status
2). A count of 0 would otherwise make an empty run whose statistics divide by zero deep
inside it, and ``--device cuda`` on a machine without a GPU was found only inside each
run, once per run. ``folder`` is the type of ``--out``: an empty name is refused rather
than read as the current folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

# the options that count something a run does or repeats: none of them can be 0
COUNTS = ("runs", "trials", "steps", "seeds", "episodes", "trajectories", "updates")
DEVICES = ("cpu", "cuda")


def folder(text: str) -> Path:
    """``--out``: a folder's name; "" (an unset shell variable, say) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError("needs a folder's name, got an empty one "
                                         "(leave --out out for the default folder)")
    return Path(text)


def positive_number(text: str) -> float:
    """A setting that must be a finite number above 0 (a temperature, a step size)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"needs a number, got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number above 0, got {text}")
    return value


class ExperimentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that checks the shared arguments' values once parsed."""

    def parse_known_args(self, args=None, namespace=None):
        parsed, extra = super().parse_known_args(args, namespace)
        check_counts(self, parsed)
        check_device(self, getattr(parsed, "device", None))
        return parsed, extra


def check_counts(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    for name in COUNTS:
        value = getattr(args, name, None)
        if isinstance(value, int) and not isinstance(value, bool) and value < 1:
            parser.error(f"argument --{name}: must be at least 1, got {value}")


def check_device(parser: argparse.ArgumentParser, device) -> None:
    """``--device``: cpu, cuda or cuda:N, and a GPU only where torch sees one (torch is
    imported only for a cuda device: the scripts with --device import it anyway)."""
    if device is None:
        return
    kind, colon, index = str(device).partition(":")
    if kind not in DEVICES or (colon and (kind == "cpu" or not index.isdigit())):
        parser.error(f"argument --device: must be cpu, cuda or cuda:N (GPU N), got {device!r}")
    if kind == "cuda":
        import torch

        if not torch.cuda.is_available():
            parser.error(f"argument --device: {device} was asked for, but torch sees no GPU "
                         "here; use --device cpu")
        if index and int(index) >= torch.cuda.device_count():
            parser.error(f"argument --device: {device} was asked for, but torch sees "
                         f"{torch.cuda.device_count()} GPU(s) here (cuda:0 is the first)")
