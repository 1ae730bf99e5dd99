"""Stable-Baselines3's SAC as an external reference for the package's SAC.

A result of our SAC or MBPO means something only beside a trusted implementation run at
the same settings on the same task. ``train`` runs SB3's SAC with the fields of an
``MBPOConfig`` that SAC has (step size, batch, network, tau, gamma, initial entropy
coefficient, random start steps, gradient steps per real step) on ``config.make_env()``
(the same task, actions rescaled the same way), and evaluates it as the package's
driver does: every ``eval_every`` real steps, ``eval_episodes`` trials with the
deterministic action, the episode seeds drawn from the run's own "evaluation" stream.
It returns metrics rows with the driver's column names, so the multi-seed runner and
the plots treat it as one more agent (``SB3SACConfig.RUN_MODULE`` points here).

Stable-Baselines3 is an optional dependency (the ``validation`` extra, installed by the
test extra): the well-kept SAC that the field compares against.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..robot.driver import STREAMS, evaluate, progress_line, summarise
from ..robot.parts import EvaluatedPolicy
from ..provenance import machine
from ..seeding import integer_seeds, spawn_streams
from .config import MBPOConfig

COLUMNS = ("step", "updates", "wall_s", "cpu_s", "eval_success", "eval_return", "eval_steps")


@dataclass
class SB3SACConfig(MBPOConfig):
    """The settings of an SB3 SAC run: an ``MBPOConfig`` whose SAC fields SB3 uses (the
    world-model fields are ignored: SB3's SAC is model-free)."""

    RUN_MODULE: ClassVar[str] = "dyna_robot.mbpo.sb3_reference"
    use_model: bool = False


CONFIG = SB3SACConfig


class _Policy(EvaluatedPolicy):
    """SB3's deterministic action as the driver's ``evaluate`` asks for it."""

    def __init__(self, model):
        self.model = model

    def mean_action(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action)

    def new_trial(self) -> None:
        pass


def train(config: SB3SACConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "sb3-sac") -> dict:
    """One SB3 SAC run to ``config.total_steps`` real steps (or until ``config.solved``);
    rows as the driver's. (No
    checkpoint: a cut run starts over; these runs take seconds to minutes.)"""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    streams = spawn_streams(seed, STREAMS)
    episode_seeds = integer_seeds(streams["evaluation"], config.eval_episodes)
    env = config.make_env()
    env.reset(seed=integer_seeds(streams["world"], 1)[0])
    model = SAC("MlpPolicy", env, learning_rate=config.sac_lr, buffer_size=config.replay_size,
                learning_starts=config.init_steps, batch_size=config.sac_batch_size, tau=config.tau,
                gamma=config.gamma, train_freq=1, gradient_steps=config.updates_per_step,
                ent_coef=f"auto_{config.init_alpha}",
                target_entropy="auto" if config.target_entropy is None else config.target_entropy,
                policy_kwargs=dict(net_arch=[config.sac_hidden] * config.sac_layers),
                seed=integer_seeds(streams["learner_init"], 1)[0], device=config.device, verbose=0)
    rows: list[dict] = []
    started_wall, started_cpu = time.perf_counter(), time.process_time()

    def record(step: int) -> None:
        row = {"step": step, "updates": int(model._n_updates),
               "wall_s": time.perf_counter() - started_wall, "cpu_s": time.process_time() - started_cpu,
               **evaluate(_Policy(model), config, episode_seeds)}
        rows.append(row)
        if progress:
            print(progress_line(f"{label} seed {seed}", rows, config.total_steps), flush=True)

    next_eval = [config.eval_every]

    class Evaluations(BaseCallback):
        """Evaluate as the driver does: at the first trial boundary after each
        ``eval_every`` real steps (so both agents are measured at the same steps)."""

        def _on_step(self) -> bool:
            if self.num_timesteps >= next_eval[0] and bool(self.locals["dones"][0]):
                record(self.num_timesteps)
                next_eval[0] = self.num_timesteps + config.eval_every
            return not config.solved(rows)  # False ends learn(), as the driver stops

    record(0)
    model.learn(total_timesteps=config.total_steps, callback=Evaluations())
    if rows[-1]["step"] != config.total_steps and not config.solved(rows):
        record(config.total_steps)
    with open(out / "metrics.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        writer.writerows([[r[c] for c in COLUMNS] for r in rows])
    (out / "config.json").write_text(json.dumps({"config": config.to_dict(), "seed": seed,
                                                 "label": label, "machines": [machine()]},
                                                indent=2))
    return {"rows": rows, "summary": summarise(rows), "label": label, "seed": seed}
