"""Benchmark: wall time of one CPU-bound sweep with ``--jobs 1`` and ``--jobs 2`` (the
target on the project's 2-core machine: ``--jobs 2`` at least 1.7x faster).

The sweep is ``--runs`` runs of :func:`dyna_robot.infra.sweep.demo_run` (a fixed amount of
single-core numpy work, ~3 µs a step), each in its own child process as every sweep runs.
Prints the seconds of each, the speed-up, the overhead of the runner (wall time of the
``--jobs 1`` sweep beyond the sum of its runs' own times: process start, imports, saving),
and checks that both sweeps give the same numbers. The load average before each sweep is
recorded too, and the cores each sweep actually got (its runs' CPU-seconds over its wall
time): other work on the machine lowers the speed-up. Writes
``figures/bench_sweep.json``.

Usage: ``python experiments/bench/bench_sweep.py [--runs 8] [--steps 600000]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import tempfile
import time
from pathlib import Path

from dyna_robot import __version__
from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.infra.sweep import Run, run_sweep

TARGET = 1.7
OUT = FIGURES_DIR / "bench_sweep.json"


def children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # the finished (waited-for) runs
    return usage.ru_utime + usage.ru_stime


def timed_sweep(runs: list[Run], jobs: int) -> tuple[float, dict, float, float, float]:
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as folder:
        cpu0, t0 = children_cpu_seconds(), time.perf_counter()
        result = run_sweep(runs, folder, jobs=jobs, progress=False)
        wall = time.perf_counter() - t0
        cores_used = (children_cpu_seconds() - cpu0) / wall
        if not result.ok:
            raise SystemExit(f"the benchmark sweep failed: {result.failed}")
        run_seconds = sum(json.loads(p.read_text())["seconds"]
                          for p in Path(folder).glob("*.json"))
    return wall, result.results, run_seconds, cores_used, load


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=600_000,
                        help="demo_run steps per run (600000: ~2 s on the project machine)")
    args = parser.parse_args()
    runs = [Run(f"demo-seed{seed}", "dyna_robot.infra.sweep:demo_run", {"n": args.steps}, seed)
            for seed in range(args.runs)]

    one, results_one, run_seconds, cores_one, load_one = timed_sweep(runs, jobs=1)
    two, results_two, _, cores_two, load_two = timed_sweep(runs, jobs=2)
    speedup = one / two
    same = results_one == results_two
    print(f"{args.runs} runs of demo_run x {args.steps} steps, {os.cpu_count()} CPUs")
    print(f"--jobs 1: {one:6.1f} s  (runs' own time {run_seconds:.1f} s, runner overhead "
          f"{(one - run_seconds) / args.runs:.2f} s a run; {cores_one:.2f} cores used; "
          f"load average before {load_one:.2f})")
    print(f"--jobs 2: {two:6.1f} s  ({cores_two:.2f} cores used; load average before "
          f"{load_two:.2f})")
    print(f"speed-up {speedup:.2f}x (target >= {TARGET}: {'met' if speedup >= TARGET else 'MISSED'})"
          f"; same numbers: {same}")
    if cores_two < 1.8:
        print("note: the --jobs 2 sweep got fewer than 1.8 cores' worth of CPU time: other "
              "work on the machine was competing for the cores, so the speed-up is low")

    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps({
        "benchmark": "bench_sweep", "runs": args.runs, "steps_per_run": args.steps,
        "seconds_jobs_1": round(one, 2), "seconds_jobs_2": round(two, 2),
        "runs_own_seconds_jobs_1": round(run_seconds, 2), "speedup": round(speedup, 3),
        "target": TARGET, "met": speedup >= TARGET, "same_numbers": same,
        "cores_used": {"jobs_1": round(cores_one, 2), "jobs_2": round(cores_two, 2)},
        "cpu_count": os.cpu_count(),
        "load_average_before": {"jobs_1": round(load_one, 2), "jobs_2": round(load_two, 2)},
        "machine": platform.platform(), "python": platform.python_version(),
        "version": __version__}, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
