"""Benchmark: the cost of regenerating every figure of report §4.1-4.2 (issue target: all
of them at full scale in at most 2 CPU-minutes together).

Prints, measured in this run:
* each §4.2 experiment script run at full scale as a user runs it (a child process:
  interpreter start, imports, training, plotting, JSON), in CPU-seconds, and the total;
* what batching the networks over lanes buys: the Figs. 4.2-4.4 workload (4 settings x
  10 seeds) for a few cycles as one batched network, against one network per (setting,
  seed) trained one after the other, and the ratio.

Usage: ``python experiments/bench/bench_network_figures.py [--cycles-compare 20]``
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

SCRIPTS = ("fig_4_1_representations", "fig_4_2_hidden_units", "fig_4_5_step_size",
           "fig_4_8_momentum", "sec_4_2_hidden_layers", "sec_4_2_sample_size")
TARGET_CPU_S = 120.0
HERE = Path(__file__).resolve().parents[1]  # experiments/


def child_cpu_seconds(cmd: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def batching_ratio(cycles: int) -> tuple[float, float]:
    settings = [NetworkSetting(hidden=(h,)) for h in (3, 5, 10, 30)]
    t0 = time.process_time()
    fit_networks(settings, 10, cycles, np.random.default_rng(0))
    batched = time.process_time() - t0
    t0 = time.process_time()
    for s in settings:
        for seed in range(10):
            fit_networks([s], 1, cycles, np.random.default_rng(seed))
    return batched, time.process_time() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles-compare", type=int, default=20,
                        help="cycles for the batched-against-one-by-one comparison")
    args = parser.parse_args()
    total = 0.0
    with tempfile.TemporaryDirectory() as out:
        for name in SCRIPTS:
            cpu = child_cpu_seconds([sys.executable, str(HERE / f"{name}.py"), "--out", out])
            total += cpu
            print(f"{name:28s} {cpu:6.1f} CPU-s (full scale)")
    print(f"{'all six':28s} {total:6.1f} CPU-s  (target <= {TARGET_CPU_S:.0f}: "
          f"{'met' if total <= TARGET_CPU_S else 'MISSED'})")
    batched, single = batching_ratio(args.cycles_compare)
    print(f"Figs. 4.2-4.4 workload, {args.cycles_compare} cycles: batched {batched:.2f} CPU-s, "
          f"one network at a time {single:.2f} CPU-s, ratio {single / batched:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
