"""Benchmark: milliseconds per MPC planning step (one real step's search) against the
number of candidates and the horizon, on one core (the target: 500 candidates,
horizon 10, 5 CEM iterations in <= 30 ms), for the world model of the MPC settings;
and, for that setting, the cost per trial-step of an evaluation's 20 trials planned side
by side (one batched search, ``MPCLearner.new_trials``) against one by one, in the same run
(the protocol's 20 evaluation trials made MPC's evaluation its dearest part).

The ensemble is untrained (its cost does not depend on its weights). Usage:
``python experiments/bench/bench_mpc.py [--repeats 20] [--model-hidden 64] [--model-layers 3]``; writes
``figures/bench_mpc.json``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.mpc import MPCConfig
from dyna_robot.mpc.run import build
from dyna_robot.robot.driver import STREAMS
from dyna_robot.seeding import spawn_streams

TARGET_MS = 30.0


def planning_ms(config: MPCConfig, repeats: int) -> float:
    agent = build(config, spawn_streams(0, STREAMS))
    learner, lanes = agent.learner, np.arange(1)
    agent.model.ensemble.trained = True
    learner.real_steps = config.init_steps  # past the random start: plan
    obs = agent.world.reset(lanes)
    learner.act(lanes, obs)  # warm-up
    t0 = time.process_time()
    for _ in range(repeats):
        learner.act(lanes, obs)
    return 1000 * (time.process_time() - t0) / repeats


def evaluation_ms(config: MPCConfig, trials: int, repeats: int) -> dict:
    """Milliseconds per trial-step of evaluation: ``trials`` searches at once, against
    the same searches one at a time."""
    agent = build(config, spawn_streams(0, STREAMS))
    learner = agent.learner
    agent.model.ensemble.trained = True
    learner.real_steps = config.init_steps
    obs = np.concatenate([agent.world.reset(np.arange(1)) for _ in range(trials)])
    lanes = list(range(trials))
    learner.new_trials(trials)
    learner.mean_action(obs, trials=lanes)  # warm-up
    t0 = time.process_time()
    for _ in range(repeats):
        learner.mean_action(obs, trials=lanes)
    side = 1000 * (time.process_time() - t0) / (repeats * trials)
    t0 = time.process_time()
    for _ in range(repeats):
        for i in lanes:
            learner.mean_action(obs[i:i + 1], trials=[i])
    alone = 1000 * (time.process_time() - t0) / (repeats * trials)
    return {"trials": trials, "side_by_side_ms_per_trial_step": side, "one_by_one_ms_per_trial_step": alone,
            "speed_up": alone / side}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--model-hidden", type=int, default=64,
                        help="units per layer of the world model (default 64, as mpc_robot's)")
    parser.add_argument("--model-layers", type=int, default=3,
                        help="hidden layers of the world model (default 3, as mpc_robot's)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = {"model_hidden": args.model_hidden, "model_layers": args.model_layers}
    rows = []
    for planner in ("cem", "random"):
        for candidates in (100, 500, 1000):
            for horizon in (5, 10, 20):
                config = MPCConfig(planner=planner, candidates=candidates,
                                    horizon=horizon, **base)
                ms = planning_ms(config, args.repeats)
                rows.append({"planner": planner, "candidates": candidates, "horizon": horizon,
                             "iterations": config.cem_iterations if planner == "cem" else 1, "ms": ms})
                print(f"{planner:6s} candidates {candidates:5d} horizon {horizon:3d}: {ms:7.1f} ms per step")
    target = next(r for r in rows if r["planner"] == "cem" and r["candidates"] == 500 and r["horizon"] == 10)
    verdict = "met" if target["ms"] <= TARGET_MS else "MISSED"
    config = MPCConfig(**base)
    print(f"CEM, 500 candidates, horizon 10, 5 iterations: {target['ms']:.1f} ms (target <= {TARGET_MS}: "
          f"{verdict}); world model {config.model_layers} x {config.model_hidden}, {config.n_elites} elites")
    evaluation = evaluation_ms(config, 20, max(2, args.repeats // 4))
    print(f"evaluation, 20 trials: {evaluation['side_by_side_ms_per_trial_step']:.1f} ms per trial-step side by "
          f"side, {evaluation['one_by_one_ms_per_trial_step']:.1f} one by one ({evaluation['speed_up']:.1f}x)")
    (FIGURES_DIR / "bench_mpc.json").write_text(json.dumps(
        {"target_ms": TARGET_MS, "verdict": verdict, "model_hidden": config.model_hidden,
         "model_layers": config.model_layers, "rows": rows, "evaluation": evaluation}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
