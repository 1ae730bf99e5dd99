"""Benchmark: the CPU cost of ``dyna-robot reproduce`` (target: every report figure at
full scale in at most 600 CPU-seconds together, on an idle machine).

Runs each experiment of the "report" group at full scale as a user runs it (a child
process: interpreter start, imports, training, plotting, JSON) one after another, and
prints its CPU-seconds and the total; writes ``figures/bench_reproduce.json``. The
figures themselves go to a temporary folder (``figures/`` is left as it is), or with
``--out figures`` to the committed folder: one run that regenerates and measures.

This machine's speed drifts (a fixed numeric kernel ran up to 2.4 times slower within an
hour), so CPU-seconds from different hours are not comparable. ``--baseline REV`` measures
a baseline in the same run: the report group of commit REV (from a temporary git worktree,
its own scripts and its own run counts) runs in a second process at the same time as ours,
so both see the same machine. The record then holds the ratio ours / baseline and, for the
baseline commit whose idle cost was recorded (``IDLE_BASELINES``), ours scaled to that idle
machine: ratio times the recorded idle CPU-s.

Usage: ``python experiments/bench/bench_reproduce.py [--out DIR] [--baseline REV]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

from dyna_robot import __version__
from dyna_robot.provenance import machine
from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.infra.registry import all_experiments, experiment_paths

TARGET_CPU_S = 600.0
ROOT = Path(__file__).resolve().parents[2]
# commits whose own figures/bench_reproduce.json was measured on an idle machine (their
# commit messages say so): c1000cb's is the cost the 600 CPU-s target was set against
IDLE_BASELINES = ("c1000cb",)


def recorded_cpu_s(rev: str) -> float:
    """The report group's CPU-s that commit ``rev`` recorded in its bench_reproduce.json."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:figures/bench_reproduce.json"],
                          check=True, capture_output=True, text=True).stdout
    return float(json.loads(text)["total_cpu_s"])


def child_cpu_seconds(cmd: list[str], env: dict | None = None) -> float:
    """CPU-seconds (user + system) that a child process used."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run_baseline(rev: str, result: dict) -> None:
    """The report group of commit ``rev``, each experiment in a child process from a
    temporary worktree (its code, its scripts, its run counts); CPU-s in ``result``."""
    with (tempfile.TemporaryDirectory() as tree, tempfile.TemporaryDirectory() as scratch,
          tempfile.TemporaryDirectory() as cache):
        env = {**os.environ, "PYTHONPATH": tree, "NUMBA_CACHE_DIR": cache}
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", tree, rev],
                       check=True)
        try:
            listing = subprocess.run(
                [sys.executable, "-c", "from dyna_robot.infra.registry import all_experiments, "
                 "experiment_paths as p; q = p(); print('\\n'.join(str(q[e.name]) for e in "
                 "all_experiments() if e.group == 'report'))"],
                cwd=tree, env=env, check=True, capture_output=True,
                text=True).stdout.split()
            result["total_cpu_s"] = sum(
                child_cpu_seconds([sys.executable, script, "--out", scratch], env)
                for script in listing)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tree],
                           check=False)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None,
                        help="folder for the figures (default: a temporary one, thrown away)")
    parser.add_argument("--baseline", default=None, metavar="REV",
                        help="also run commit REV's report group at the same time, in a second "
                             "process, and record the ratio (e.g. c1000cb)")
    args = parser.parse_args()
    paths = experiment_paths()
    names = [e.name for e in all_experiments() if e.group == "report"]
    rows, total = {}, 0.0
    # RUSAGE_CHILDREN counts the children this process has waited for: the baseline's
    # process is waited for only after our experiments, so its CPU never enters theirs
    worker = None
    if args.baseline is not None:
        worker = subprocess.Popen([sys.executable, __file__, "--baseline-only", args.baseline],
                                  stdout=subprocess.PIPE, text=True)
    # with a baseline, both sides compile the numba kernels afresh (a cache of their own),
    # so neither is credited with the other's, or an earlier run's, compilation
    with tempfile.TemporaryDirectory() as scratch, tempfile.TemporaryDirectory() as cache:
        out = args.out if args.out is not None else scratch
        env = None if worker is None else {**os.environ, "NUMBA_CACHE_DIR": cache}
        for name in names:
            cpu = child_cpu_seconds([sys.executable, str(paths[name]), "--out", out], env)
            rows[name] = round(cpu, 2)
            total += cpu
            print(f"{name:28s} {cpu:7.1f} CPU-s", flush=True)
    met = total <= TARGET_CPU_S
    print(f"{'all report experiments':28s} {total:7.1f} CPU-s  (target <= {TARGET_CPU_S:.0f}: "
          f"{'met' if met else 'MISSED'})")
    record = {"cpu_s": rows, "total_cpu_s": round(total, 2), "target_cpu_s": TARGET_CPU_S,
              "met": met, "machine": machine(), "version": __version__}
    if worker is not None:
        stdout, _ = worker.communicate()
        if worker.returncode != 0:
            raise SystemExit(f"the baseline run of {args.baseline} failed")
        base = float(stdout.split()[-1])
        ratio = total / base
        record["baseline"] = {"rev": args.baseline, "total_cpu_s": round(base, 2),
                              "ratio": round(ratio, 3)}
        print(f"{'baseline ' + args.baseline:28s} {base:7.1f} CPU-s  (ours / baseline = {ratio:.3f})")
        if any(args.baseline.startswith(k) for k in IDLE_BASELINES):
            idle = recorded_cpu_s(args.baseline)
            scaled = ratio * idle
            record["baseline"].update(idle_cpu_s=idle, scaled_cpu_s=round(scaled, 1))
            record["met"] = met = scaled <= TARGET_CPU_S
            print(f"{'ours on the idle machine':28s} {scaled:7.1f} CPU-s  (the baseline's recorded "
                  f"{idle:.0f} x {ratio:.3f}; target <= {TARGET_CPU_S:.0f}: "
                  f"{'met' if met else 'MISSED'})")
    (FIGURES_DIR / "bench_reproduce.json").write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--baseline-only":  # the second process
        measured: dict = {}
        run_baseline(sys.argv[2], measured)
        print(measured["total_cpu_s"])
        raise SystemExit(0)
    raise SystemExit(main())
