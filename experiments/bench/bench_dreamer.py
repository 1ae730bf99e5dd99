"""Benchmark: seconds per Dreamer update (one world-model step on a replayed batch, H
imagined steps from its posterior states, one actor-critic step), for the CPU
configuration from state and from pixels (32 x 32), and for the paper-like configuration
(64 x 64, 512 units, 32 x 32 latents, sequences of 64) that is meant for a GPU.

The updates are made by the Dyna loop itself (``dyna.run_dyna``, one update after each
real step, the random start skipped), on a replay filled by a random policy first. CPU
time per update, the real steps included; one torch thread (``--threads``).

Usage: ``python experiments/bench/bench_dreamer.py [--updates 20] [--device cpu] [--threads 1]``;
writes ``figures/bench_dreamer.json``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.replay import random_replay
from dyna_robot.dreamer.run import build
from dyna_robot.dyna import run_dyna
from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.robot.driver import STREAMS
from dyna_robot.seeding import numpy_generator, spawn_streams


def seconds_per_update(config: DreamerConfig, updates: int, warmup: int = 1) -> dict:
    """CPU seconds per real step of the Dyna loop (``dyna.run_dyna``) past the random start,
    where every real step is followed by one update; the real step itself (filtering,
    acting, the simulator) costs milliseconds of the total."""
    config = DreamerConfig.from_dict({**config.to_dict(), "train_every": 1, "init_steps": 0,
                                      "max_episode_steps": 10 ** 6})
    streams = spawn_streams(0, STREAMS + ("prefill",))
    agent = build(config, streams)
    world, model, learner = agent.world, agent.model, agent.learner
    model.replay = random_replay(config, max(4 * config.seq_len, 300), streams["prefill"])
    rng = numpy_generator(streams["loop"])

    def real_steps(n: int) -> None:  # n real steps, each followed by one update
        run_dyna(world, model, learner, n_trials=1, n_hypothetical=1, rng=rng,
                 max_steps_per_trial=n, skip_idle_planning=False, rollout_length=config.horizon)

    real_steps(warmup)
    done = learner.updates
    cpu, wall = time.process_time(), time.perf_counter()
    real_steps(updates)
    if config.device.startswith("cuda"):
        torch.cuda.synchronize()
    timed = learner.updates - done
    cpu, wall = (time.process_time() - cpu) / timed, (time.perf_counter() - wall) / timed
    params = sum(p.numel() for p in model.world_model.parameters())
    params += sum(p.numel() for p in learner.behavior.parameters())
    return {"cpu_s_per_update": cpu, "wall_s_per_update": wall, "parameters": params,
            "updates_timed": timed}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=20, help="timed updates per CPU configuration")
    parser.add_argument("--paper-updates", type=int, default=2, help="timed updates of the paper-like one")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    common = dict(device=args.device, threads=args.threads)
    configs = {
        "CPU configuration, state": (DreamerConfig(observation="state", **common), args.updates),
        "CPU configuration, pixels 32 x 32": (DreamerConfig(observation="pixels", **common), args.updates),
        "paper-like, pixels 64 x 64": (DreamerConfig.paper_like(observation="pixels", **common),
                                       args.paper_updates),
    }
    results = {}
    for label, (config, n) in configs.items():
        r = seconds_per_update(config, n)
        results[label] = {**r, "config": config.to_dict()}
        print(f"{label:36s} {r['cpu_s_per_update']:.3f} CPU-s per update "
              f"({r['wall_s_per_update']:.3f} wall-s; {r['parameters'] / 1e6:.2f} M parameters; "
              f"{n} updates on {args.device}, {args.threads} thread(s))")
    out = FIGURES_DIR / f"bench_dreamer{'' if args.device == 'cpu' else '_' + args.device.split(':')[0]}.json"
    out.write_text(json.dumps({"device": args.device, "threads": args.threads, "results": results},
                              indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
