"""Benchmark: the CPU cost of ``dyna-robot reproduce`` (target: every report figure at
full scale in at most 600 CPU-seconds together, on an idle machine).

Runs each experiment of the "report" group at full scale as a user runs it (a child
process: interpreter start, imports, training, plotting, JSON) one after another, and
prints its CPU-seconds and the total; writes ``figures/bench_reproduce.json``. The
figures themselves go to a temporary folder (``figures/`` is left as it is), or with
``--out figures`` to the committed folder: one run that regenerates and measures.

Usage: ``python experiments/bench/bench_reproduce.py [--out DIR]``
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile

from dyna_robot import __version__
from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.infra.registry import all_experiments, experiment_paths

TARGET_CPU_S = 600.0


def child_cpu_seconds(cmd: list[str]) -> float:
    """CPU-seconds (user + system) that a child process used."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None,
                        help="folder for the figures (default: a temporary one, thrown away)")
    args = parser.parse_args()
    paths = experiment_paths()
    names = [e.name for e in all_experiments() if e.group == "report"]
    rows, total = {}, 0.0
    with tempfile.TemporaryDirectory() as scratch:
        out = args.out if args.out is not None else scratch
        for name in names:
            cpu = child_cpu_seconds([sys.executable, str(paths[name]), "--out", out])
            rows[name] = round(cpu, 2)
            total += cpu
            print(f"{name:28s} {cpu:7.1f} CPU-s", flush=True)
    met = total <= TARGET_CPU_S
    print(f"{'all report experiments':28s} {total:7.1f} CPU-s  (target <= {TARGET_CPU_S:.0f}: "
          f"{'met' if met else 'MISSED'})")
    record = {"cpu_s": rows, "total_cpu_s": round(total, 2), "target_cpu_s": TARGET_CPU_S,
              "met": met, "machine": platform.platform(), "version": __version__}
    (FIGURES_DIR / "bench_reproduce.json").write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
