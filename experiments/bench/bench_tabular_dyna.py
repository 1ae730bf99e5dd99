"""Benchmark: the cost of regenerating ``sutton_barto_fig_8_2`` (issue target: the learning
itself <= 2 CPU-seconds at 30 runs, the whole script <= 4 CPU-seconds).

Prints, measured in this run:
* the learning's CPU time and eq. (1) updates per second of ``run_dyna``, all 90 runs
  (n = 0, 5, 50 x 30) in one batch;
* the same workload done by a plain-Python Dyna-Q (one run at a time, dicts and lists,
  no model copies), and the ratio of the two;
* the whole script as a user runs it (interpreter start, imports, plotting, JSON),
  in CPU-seconds of the child process.

Usage: ``python experiments/bench/bench_tabular_dyna.py [--runs 30] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.dyna import run_dyna
from dyna_robot.report.policies import EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.worlds import GridWorld

PLANNING_STEPS = (0, 5, 50)
EPISODES, EPSILON, ALPHA, GAMMA = 50, 0.1, 0.1, 0.95


def batched(runs: int, seed: int) -> tuple[float, int]:
    rng = np.random.default_rng(seed)
    world = GridWorld()
    n_hyp = np.repeat(PLANNING_STEPS, runs)
    model, learner = tabular_dyna_q(world, len(n_hyp), policy=EpsilonGreedy(EPSILON),
                                    gain=ConstantGain(ALPHA), gamma=GAMMA, rng=rng)
    t0 = time.process_time()
    result = run_dyna(world, model, learner, n_trials=EPISODES, n_hypothetical=n_hyp, rng=rng)
    return time.process_time() - t0, result.real_updates + result.hypothetical_updates


def plain_python_run(next_state, start, goal, n_plan: int, rng: random.Random) -> int:
    """Textbook tabular Dyna-Q for one run, written the obvious way."""
    q = [[0.0] * 4 for _ in next_state]
    model, tried = {}, []
    updates = 0
    for _ in range(EPISODES):
        s = start
        while s != goal:
            row = q[s]
            if rng.random() < EPSILON:
                a = rng.randrange(4)
            else:
                best = max(row)
                a = rng.choice([i for i in range(4) if row[i] == best])
            s2 = next_state[s][a]
            r = 1.0 if s2 == goal else 0.0
            row[a] += ALPHA * (r + GAMMA * max(q[s2]) - row[a])
            if (s, a) not in model:
                tried.append((s, a))
            model[(s, a)] = (r, s2)
            for _ in range(n_plan):
                ps, pa = tried[rng.randrange(len(tried))]
                pr, ps2 = model[(ps, pa)]
                q[ps][pa] += ALPHA * (pr + GAMMA * max(q[ps2]) - q[ps][pa])
            updates += 1 + n_plan
            s = s2
    return updates


def plain_python(runs: int, seed: int) -> tuple[float, int]:
    world = GridWorld()
    next_state = world.next_state.tolist()
    rng = random.Random(seed)
    t0 = time.process_time()
    updates = sum(plain_python_run(next_state, world.start_state, world.goal_state, n, rng)
                  for n in PLANNING_STEPS for _ in range(runs))
    return time.process_time() - t0, updates


def whole_script_cpu_s() -> float:
    script = Path(__file__).resolve().parents[1] / "sutton_barto_fig_8_2.py"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([sys.executable, str(script), "--out", out], check=True,
                       capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--repeat", type=int, default=3, help="take the best of this many")
    args = parser.parse_args(argv)
    fast = min(batched(args.runs, seed) for seed in range(args.repeat))
    slow = plain_python(args.runs, 0)
    script = min(whole_script_cpu_s() for _ in range(args.repeat))
    print(f"workload: n = {PLANNING_STEPS} x {args.runs} runs x {EPISODES} episodes")
    print(f"run_dyna (batched numpy):  {fast[0]:.2f} CPU-s, {fast[1]:,} updates, "
          f"{fast[1] / fast[0]:,.0f} updates/s   (target <= 2 CPU-s)")
    print(f"plain Python, run by run: {slow[0]:.2f} CPU-s, {slow[1]:,} updates, "
          f"{slow[1] / slow[0]:,.0f} updates/s")
    print(f"speed-up in CPU time: {slow[0] / fast[0]:.1f}x; in updates/s: "
          f"{(fast[1] / fast[0]) / (slow[1] / slow[0]):.1f}x (run_dyna also skips the "
          f"hypothetical updates that provably change nothing, see dyna.run_dyna)")
    print(f"whole sutton_barto_fig_8_2.py: {script:.2f} CPU-s   (target <= 4 CPU-s)")


if __name__ == "__main__":
    main()
