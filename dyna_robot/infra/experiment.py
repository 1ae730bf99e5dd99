"""What every experiment script shares: its command line, its JSON record, its verdict.

An experiment script in ``experiments/`` defines ``EXPERIMENT = Experiment(...)`` with a
``run`` function (settings -> numbers) and a ``plot`` function (saved record -> PNG), and
ends with ``if __name__ == "__main__": main(EXPERIMENT)``. Running and plotting are
separate, so ``--redraw`` draws a figure again from its JSON without rerunning.

The JSON beside each figure holds ``claim`` (the report's words), ``verdict``
("reproduced", "partly", "not reproduced", "inconclusive", "untestable" or "future work,
built") and ``evidence`` (the measured numbers behind the verdict), one entry per tested
claim under ``claims`` with the measure it stands on (``value``, its 95% ``interval`` and
``n``, see ``intervals``), and the series plotted,
the configuration, the seed, the runtime, the package version and the machine (the
library versions and the CPU, ``provenance.machine``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..errors import DamagedFileError
from ..provenance import machine
from .arguments import ExperimentParser, folder
from ..store.checkpoint import trusting
from ..store.output import output_lock, prepare_output_dir, write_atomic
from .user_errors import EXIT_INTERRUPTED, EXIT_USER_ERROR, INTERRUPTED, is_user_error, one_line

REPO_ROOT = Path(__file__).resolve().parents[2]
FIGURES_DIR = REPO_ROOT / "figures"
QUICK_DIR = FIGURES_DIR / "quick"

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
# the source cannot be read (a garbled figure), or the measure cannot separate the
# settings it compares (every setting ties): no verdict either way, and the reason is said
UNTESTABLE = "untestable"
# what the report names as future work and never ran, built here and measured: a result of
# ours, not a claim of the report, so no verdict on the report
FUTURE_WORK = "future work, built"
# the 95% interval of the measure straddles the threshold the report's words set: another
# master seed could give either verdict, so none is given (the claim says how many runs
# would decide it at the observed effect)
INCONCLUSIVE = "inconclusive"
TESTED = (REPRODUCED, PARTLY, NOT_REPRODUCED)
VERDICTS = TESTED + (INCONCLUSIVE, UNTESTABLE, FUTURE_WORK)
# a claim's role other than evidence for the report: it holds by construction (a sanity
# check, a structural check of the code), or it is about a setting of ours the report
# never ran ("ours": reported beside the report's claim, never lifting its verdict)
ROLES = ("sanity check", "structural check", "ours")


@dataclass
class Experiment:
    """One report figure or experiment: how to run it and how to draw it."""

    name: str
    report_figure: str  # e.g. "Fig. 3", or "—" for cross-checks beyond the report
    title: str
    run: Callable[[argparse.Namespace], dict]  # returns {"series", "config", "claims"}
    # (and optionally "timing", machine-dependent times, "ablations", diagnoses, and
    # "sensitivity", the measures under the choices the report leaves open)
    plot: Callable[[dict, Path], None]
    # "report": part of `dyna-robot reproduce`; "robot", "sensitivity", "future" (what
    # report §6 names as future work): by name or --all
    group: str = "report"
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None
    minutes: float = 1.0  # rough full-scale runtime on a laptop, for `dyna-robot list`
    # True while the script is built and tested (--quick) but its full-scale run has not
    # been made yet: the README says so in its row, and no verdict is claimed for it
    full_run_pending: bool = False
    doc: str = field(default="")


def claim(text: str, verdict: str, evidence: str, *, measure: dict | None = None,
          sanity_check: bool = False, role: str | None = None) -> dict:
    """One tested claim: the report's words, the verdict, the measured evidence, and the
    measure it stands on (``intervals``: value, 95% interval, n) beside them.

    ``sanity_check`` (``role="sanity check"``): the claim holds by construction (the first
    trial of an agent whose Q-hat is all zero is a random walk whatever else is right): it
    is checked and shown, but it is no evidence for the report, so the overall verdict
    leaves it out; so do a ``"structural check"`` and a claim about a setting of ``"ours"``."""
    if verdict not in VERDICTS:
        raise ValueError(f"verdict must be one of {VERDICTS}, got {verdict!r}")
    role = "sanity check" if sanity_check else role
    if role is not None and role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    record = {"claim": text, "verdict": verdict, "evidence": evidence}
    if measure is not None:
        record.update({k: measure[k] for k in ("value", "interval", "n")},
                      measure={k: v for k, v in measure.items() if k not in ("value", "interval", "n")})
    if role is not None:
        record["role"] = role
    return record


def overall_verdict(claims: list[dict]) -> str:
    """The record's verdict over its claims about the report: reproduced if every one is;
    not reproduced if none is reproduced (even partly) and at least one is not;
    inconclusive if every one is; partly otherwise (some reproduced, some not or
    undecided). Sanity and structural checks, claims about settings of ours, untestable
    claims and future work built do not count; a record with no tested claim is
    untestable (or future work, built, if that is all it holds)."""
    tested = {c["verdict"] for c in claims
              if c["verdict"] in TESTED + (INCONCLUSIVE,) and c.get("role") is None}
    if not tested:
        verdicts = {c["verdict"] for c in claims}
        return FUTURE_WORK if verdicts == {FUTURE_WORK} else UNTESTABLE
    decided = tested - {INCONCLUSIVE}
    if not decided:
        return INCONCLUSIVE
    if tested == {REPRODUCED}:
        return REPRODUCED
    if decided == {NOT_REPRODUCED}:  # nothing reproduced; what is not undecided failed
        return NOT_REPRODUCED
    return PARTLY


def to_jsonable(obj):
    """numpy arrays and scalars to plain lists and numbers (inf and nan as null)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return None if not np.isfinite(obj) else float(obj)
    return obj


def _seed(text: str) -> int:
    """--seed: a non-negative integer (numpy's SeedSequence takes no negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {value}")
    return value


def parser_for(experiment: Experiment) -> argparse.ArgumentParser:
    parser = ExperimentParser(
        prog=f"{experiment.name}.py",
        description=f"{experiment.report_figure}: {experiment.title}")
    parser.add_argument("--quick", action="store_true",
                        help="small settings for a fast check; writes to figures/quick/ unless --out")
    parser.add_argument("--seed", type=_seed, default=0, help="seed of the experiment's generator "
                        "(a non-negative integer)")
    parser.add_argument("--out", type=folder, default=None,
                        help="folder for the PNG and JSON (default: figures/, or figures/quick/ with --quick)")
    parser.add_argument("--redraw", action="store_true",
                        help="draw the figure again from its saved JSON, without rerunning")
    parser.add_argument("--trust-checkpoints", action="store_true",
                        help="also resume checkpoints pickled by an older version (reading a "
                             "pickle can run code: only for checkpoints you made yourself)")
    if experiment.add_arguments is not None:
        experiment.add_arguments(parser)
    return parser


def output_dir(args: argparse.Namespace) -> Path:
    if args.out is not None:
        return Path(args.out).resolve()
    return QUICK_DIR if args.quick else FIGURES_DIR


def run_experiment(experiment: Experiment, args: argparse.Namespace) -> dict:
    """Run, record and draw one experiment; return its JSON record.

    The output folder is checked before the work and locked for it (a second run of the
    same experiment into the same folder is refused, ``output.OutputLocked``); the JSON is
    written first and whole (``output.write_atomic``), then the PNG, so a result is kept
    even where the figure cannot be drawn. ``--trust-checkpoints`` holds for the run and
    the worker processes it starts (``checkpoint.trusting``)."""
    out = prepare_output_dir(output_dir(args))
    with output_lock(out, experiment.name), trusting(getattr(args, "trust_checkpoints", False)):
        return _run_locked(experiment, args, out)


def _run_locked(experiment: Experiment, args: argparse.Namespace, out: Path) -> dict:
    json_path, png_path = out / f"{experiment.name}.json", out / f"{experiment.name}.png"
    if args.redraw:
        if not json_path.exists():
            raise FileNotFoundError(f"--redraw needs {json_path}; run the experiment first")
        return _redraw(experiment, json_path, png_path)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = experiment.run(args)
    claims = result["claims"]
    record = {
        "name": experiment.name,
        "report_figure": experiment.report_figure,
        "title": experiment.title,
        "claim": " ".join(c["claim"] for c in claims),
        "verdict": overall_verdict(claims),
        "evidence": "; ".join(f"{c['verdict']}: {c['evidence']}" for c in claims),
        "claims": claims,
        "quick": bool(args.quick),
        "seed": args.seed,
        "config": result["config"],
        "series": result["series"],
        # measurements beside the claims (an experiment's diagnoses, e.g. MBPO's ablations;
        # the claims' measures under the choices the report leaves open)
        **({"ablations": result["ablations"]} if "ablations" in result else {}),
        **({"sensitivity": result["sensitivity"]} if "sensitivity" in result else {}),
        "version": __version__,
        # the versions and CPU: a rerun elsewhere differs by round-off (``provenance``)
        "machine": machine(),
    }
    record = to_jsonable(record)
    # runtime is the one entry that differs between two runs with the same seed: the run's
    # CPU and wall seconds, and any times the experiment measured (``result["timing"]``)
    record["runtime"] = {"cpu_s": round(time.process_time() - cpu0, 3),
                         "wall_s": round(time.perf_counter() - wall0, 3),
                         **({"measured": to_jsonable(result["timing"])} if "timing" in result else {})}
    write_atomic(json_path, json.dumps(record, indent=1) + "\n")
    experiment.plot(record, png_path)
    return record


def _redraw(experiment: Experiment, json_path: Path, png_path: Path) -> dict:
    """--redraw: the figure from the saved JSON. A JSON that is not the record this
    experiment wrote (cut short, binary, hand-edited: a list, a series missing, a shape
    or a null where a number goes) is a ``DamagedFileError`` naming it, whatever the plot
    tripped over; the cause stays chained for a reader who wants it."""
    try:
        record = json.loads(json_path.read_bytes())
    except ValueError as err:  # a JSONDecodeError, or a UnicodeDecodeError for binary
        raise _not_the_record(json_path, experiment, err) from err
    if not isinstance(record, dict):
        raise _not_the_record(json_path, experiment, f"it holds a {type(record).__name__}")
    try:
        experiment.plot(record, png_path)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
        raise _not_the_record(json_path, experiment, err) from err
    return record


def _not_the_record(json_path: Path, experiment: Experiment, why) -> DamagedFileError:
    if isinstance(why, BaseException):
        why = f"{type(why).__name__}: {one_line(why)}"
    return DamagedFileError(
        f"--redraw: {json_path} is not a record {experiment.name} can draw ({why}); it may have "
        "been cut short or edited. Restore it (git checkout), or run the experiment again "
        "without --redraw to remake it")


def report_user_errors(prog: str, call: Callable[[], int]) -> int:
    """``call()``, an error a user can cause printed as one line (``user_errors``) with exit
    status 2, and Ctrl-C as one line with status 130: what every entry point does (the
    scripts here, ``dyna-robot`` in ``cli.main``). Any other error is a bug and keeps its
    traceback."""
    try:
        return call()
    except KeyboardInterrupt:
        print(f"{prog}: {INTERRUPTED}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as err:
        if not is_user_error(err):
            raise
        print(f"{prog}: error: {one_line(err)}", file=sys.stderr)
        return EXIT_USER_ERROR


def summary_line(name: str, record: dict) -> str:
    """The line a run prints: its verdict and evidence; a --quick run's small settings decide
    nothing, so it says so instead of printing a verdict."""
    if record.get("quick"):
        return (f"{name}: quick run, no verdict (small settings, a smoke test; run without "
                f"--quick for the verdict)")
    return f"{name}: {record['verdict']} -- {record['evidence']}"


def main(experiment: Experiment, argv: list[str] | None = None) -> int:
    """Command-line entry of one experiment script."""
    args = parser_for(experiment).parse_args(argv)

    def run() -> int:
        record = run_experiment(experiment, args)
        out = output_dir(args)
        print(f"{summary_line(experiment.name, record)} [{out / (experiment.name + '.png')}]")
        return 0

    return report_user_errors(experiment.name, run)



class Progress:
    """A progress line on stderr for long runs: redrawn in place on a terminal, a line
    every 10% elsewhere (CI logs)."""

    def __init__(self, label: str, stream=None, min_interval_s: float = 0.5):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.min_interval_s = min_interval_s
        self.t0 = time.perf_counter()
        self._last_draw = -1.0
        self._last_decile = -1

    def __call__(self, done: int, total: int):
        now = time.perf_counter() - self.t0
        frac = done / total if total else 1.0
        decile = int(frac * 10)
        if self.tty:
            if now - self._last_draw < self.min_interval_s and done < total:
                return
            self._last_draw = now
            end = "\n" if done >= total else ""
            self.stream.write(f"\r{self.label}: {100 * frac:5.1f}% ({done}/{total}) {now:6.1f}s{end}")
        elif decile > self._last_decile:
            self._last_decile = decile
            self.stream.write(f"{self.label}: {100 * frac:5.1f}% ({done}/{total}) {now:6.1f}s\n")
        self.stream.flush()
