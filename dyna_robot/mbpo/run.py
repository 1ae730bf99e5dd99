"""One MBPO (or model-free SAC, or MPC) run: MBPO's parts (``parts``) in the shared robot
driver (``training.train_agent``: the Dyna loop trial by trial, evaluation, metrics.csv,
checkpoints, resume, the NaN guard).

Every real step is followed by one hypothetical experience -- a batch of k-step branches
through the ensemble -- for MBPO; by none for model-free SAC and for MPC (which plans
inside ``act`` instead).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..robot.driver import BASE_COLUMNS, Agent, Checkpoint, evaluate, summarise, train_agent
from .config import MBPOConfig
from .parts import EnsembleModel, NoModel, RobotWorld, SACLearner, SimulatorModel

OBS_DIM, ACT_DIM = 4, 2
MBPO_COLUMNS = ("rollout_length", "model_fits", "model_holdout_mse", "model_epochs",
                "disagreement_first", "disagreement_last", "model_buffer", "critic_loss", "alpha",
                "entropy")
COLUMNS = BASE_COLUMNS + MBPO_COLUMNS

__all__ = ["train", "build", "evaluate", "summarise", "Checkpoint", "COLUMNS", "OBS_DIM", "ACT_DIM"]


def build(config: MBPOConfig, seed: int) -> Agent:
    world = RobotWorld(config, seed)
    if config.learner == "mpc":
        from ..mpc.agent import MPCLearner  # issue 8: plan at every step instead of replaying
        learner = MPCLearner(config, OBS_DIM, ACT_DIM, seed, world.is_terminal)
    else:
        learner = SACLearner(config, OBS_DIM, ACT_DIM, seed, world.is_terminal)
    if not config.use_model:
        model = NoModel()
    elif config.world_model == "simulator":
        model = SimulatorModel(config, learner.real, seed)
    else:
        model = EnsembleModel(config, OBS_DIM, ACT_DIM, seed, learner.real)
    if config.learner == "mpc":
        learner.model = model  # the planner searches with the world model part
    n_hypothetical = 1 if config.use_model and config.learner == "sac" else 0

    def rollout_length(step: int) -> int:
        return config.rollout_length(step)

    def metrics() -> dict:
        fit = getattr(model, "last_fit", None)
        depth = np.array(model.take_disagreement() if n_hypothetical else [np.nan])
        seen = depth[np.isfinite(depth)]
        row = {"rollout_length": config.rollout_length(learner.real_steps) if n_hypothetical else 0,
               "model_fits": getattr(model, "fits", 0),
               "model_holdout_mse": fit.holdout_mse if fit else float("nan"),
               "model_epochs": fit.epochs if fit else 0,
               "disagreement_first": float(seen[0]) if len(seen) else float("nan"),
               "disagreement_last": float(seen[-1]) if len(seen) else float("nan"),
               "model_buffer": len(learner.model_buffer) if n_hypothetical else 0}
        for name in ("critic_loss", "alpha", "entropy"):
            row[name] = learner.last_losses.get(name, float("nan"))
        return row

    return Agent(world, model, learner, n_hypothetical, rollout_length, metrics, MBPO_COLUMNS)


def train(config: MBPOConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "mbpo") -> dict:
    """Run to ``config.total_steps`` real steps; return the metrics rows and a summary
    (see ``training.train_agent``)."""
    return train_agent(config, seed, out_dir, build, resume=resume, progress=progress, label=label)
