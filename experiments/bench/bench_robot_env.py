"""Benchmark: steps per second of one robot environment, as ``gymnasium.make`` builds it
(with its wrappers), random actions, resets included (the targets: >= 5000 steps/s
with state observations, >= 3000 with 64 x 64 pixels, on one core).

Usage: ``python experiments/bench/bench_robot_env.py [--steps 20000]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import dyna_robot  # noqa: F401  (registers the ids)

TARGETS = {"DynaRobot/Robot-v0": 5000, "DynaRobot/RobotPixels-v0": 3000}


def steps_per_second(env_id: str, n_steps: int, seed: int = 0) -> float:
    env = gym.make(env_id)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, (n_steps, 2)).astype(np.float32)
    t0 = time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n_steps / (time.process_time() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    for env_id, target in TARGETS.items():
        rate = steps_per_second(env_id, args.steps)
        print(f"{env_id:28s} {rate:8.0f} steps/s per CPU-second (target >= {target}: "
              f"{'met' if rate >= target else 'MISSED'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
