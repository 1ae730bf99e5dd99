"""One MBPO (or model-free SAC) run: MBPO's parts in the shared robot driver
(``robot.driver.train_agent``: the Dyna loop trial by trial, evaluation, metrics.csv,
checkpoints, resume, the NaN guard).

Every real step is followed by one hypothetical experience -- a batch of k-step branches
through the ensemble -- for MBPO; by none for model-free SAC.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..robot.driver import BASE_COLUMNS, Agent, load_parts, train_agent
from ..robot.replay import ReplayBuffer
from ..robot.world import RobotWorld
from ..robot.world_models import EnsembleModel, NoModel, SimulatorModel
from .config import MBPOConfig
from .sac_learner import SACLearner

OBS_DIM, ACT_DIM = 4, 2  # the robot maze's (state observations); other tasks read theirs
MBPO_COLUMNS = ("rollout_length", "model_fits", "model_holdout_mse", "model_epochs",
                "disagreement_first", "disagreement_last", "model_buffer", "critic_loss", "alpha",
                "entropy")
COLUMNS = BASE_COLUMNS + MBPO_COLUMNS
CONFIG = MBPOConfig
# the settings of every MBPO script's --quick: tiny networks and a few hundred steps, a
# check that everything runs (in CI), not a result
QUICK = dict(total_steps=300, init_steps=100, updates_per_step=2, epoch_length=100,
             ensemble_size=3, n_elites=2, model_hidden=32, model_layers=2, model_train_freq=100,
             model_max_epochs=5, rollout_batch=32, rollout_max_length=3, rollout_max_epoch=3,
             sac_hidden=32, sac_batch_size=64, eval_every=100, eval_episodes=2,
             checkpoint_every=100)

__all__ = ["train", "build", "load_run", "COLUMNS", "OBS_DIM", "ACT_DIM", "QUICK"]


def build(config: MBPOConfig, streams: dict) -> Agent:
    """MBPO's three parts, wired at construction: the real buffer that the learner fills
    is the one the world model fits and starts its branches from."""
    world = RobotWorld(config, streams["world"])
    obs_dim, act_dim = world.dimensions  # any task: the sizes come from its spaces
    real = ReplayBuffer(config.replay_size, obs_dim, act_dim)
    if not config.use_model:
        model = NoModel()
    elif config.world_model == "simulator":
        model = SimulatorModel(config, streams, real, world.is_terminal,
                               rollout_batch=config.rollout_batch)
    else:
        model = EnsembleModel(config, obs_dim, act_dim, streams, real, world.is_terminal,
                              rollout_batch=config.rollout_batch,
                              max_disagreement=config.max_disagreement)
    learner = SACLearner(config, obs_dim, act_dim, streams, real, world.is_terminal)
    n_hypothetical = 1 if config.use_model else 0
    # only the learned ensemble is fitted and disagrees; the simulator and no model have
    # no fit to report (their columns: 0 fits, NaN)
    fitted = model if isinstance(model, EnsembleModel) else None

    def metrics() -> dict:
        fit = fitted.last_fit if fitted is not None else None
        depth = np.array(fitted.take_disagreement() if fitted is not None else [float("nan")])
        seen = depth[np.isfinite(depth)]
        row = {"rollout_length": config.rollout_length(learner.real_steps) if n_hypothetical else 0,
               "model_fits": fitted.fits if fitted is not None else 0,
               "model_holdout_mse": fit.holdout_mse if fit else float("nan"),
               "model_epochs": fit.epochs if fit else 0,
               "disagreement_first": float(seen[0]) if len(seen) else float("nan"),
               "disagreement_last": float(seen[-1]) if len(seen) else float("nan"),
               "model_buffer": len(learner.model_buffer) if n_hypothetical else 0}
        for name in ("critic_loss", "alpha", "entropy"):
            row[name] = learner.last_losses.get(name, float("nan"))
        return row

    return Agent(world, model, learner, n_hypothetical, config.rollout_length, metrics, MBPO_COLUMNS)


def train(config: MBPOConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "mbpo", trust: bool | None = None) -> dict:
    """Run to ``config.total_steps`` real steps; return the metrics rows and a summary
    (see ``robot.driver.train_agent``)."""
    return train_agent(config, seed, out_dir, build, resume=resume, progress=progress, label=label,
                       trust=trust)


def load_run(run_dir: str | Path, config: MBPOConfig, seed: int, *, trust: bool | None = None):
    """The learner and world model of a finished run, from its checkpoint."""
    agent = load_parts(run_dir, config, seed, build, trust=trust)
    return agent.learner, agent.model
