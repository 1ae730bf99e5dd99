"""One MPC run: decision-time planning with the learned ensemble, in the shared robot
driver (``robot.driver.train_agent``).

The loop runs with N = 0 hypothetical experiences: the world model LEARNS from every real
step (the ensemble refits when due, ``model.observe``), and the behaviour is a search
through it at every step (``MPCLearner.act``); with ``value_bootstrap`` the value
function V LEARNS by TD(0) in ``learner.update``.
"""

from __future__ import annotations

from pathlib import Path

from ..robot.driver import Agent, train_agent
from ..robot.replay import ReplayBuffer
from ..robot.world import RobotWorld
from ..robot.world_models import EnsembleModel
from .agent import MPCLearner
from .config import MPCConfig

OBS_DIM, ACT_DIM = 4, 2  # the robot maze's (state observations); other tasks read theirs
COLUMNS = ("model_fits", "model_holdout_mse", "model_epochs", "plans", "critic_loss")
CONFIG = MPCConfig
# every MPC script's --quick: a tiny model, few candidates, a few hundred steps
QUICK = dict(total_steps=300, init_steps=100, ensemble_size=3, n_elites=2, model_hidden=32,
             model_layers=2, model_train_freq=100, model_max_epochs=5, candidates=50,
             cem_iterations=2, horizon=5, value_batch_size=64, value_hidden=32, eval_every=100,
             eval_episodes=2, checkpoint_every=100)


def build(config: MPCConfig, streams: dict) -> Agent:
    """The robot world, the ensemble world model, and the planner as the learner."""
    world = RobotWorld(config, streams["world"])
    obs_dim, act_dim = world.dimensions  # any task: the sizes come from its spaces
    real = ReplayBuffer(config.replay_size, obs_dim, act_dim)
    model = EnsembleModel(config, obs_dim, act_dim, streams, real, world.is_terminal)
    learner = MPCLearner(config, obs_dim, act_dim, streams, real, model, world.is_terminal)

    def metrics() -> dict:
        fit = model.last_fit
        model.take_disagreement()  # no hypothetical steps: nothing to report
        return {"model_fits": model.fits,
                "model_holdout_mse": fit.holdout_mse if fit else float("nan"),
                "model_epochs": fit.epochs if fit else 0, "plans": learner.plans,
                "critic_loss": learner.last_losses.get("critic_loss", float("nan"))}

    return Agent(world, model, learner, n_hypothetical=0, rollout_length=lambda step: 1,
                 metrics=metrics, columns=COLUMNS)


def train(config: MPCConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "mpc", trust: bool | None = None) -> dict:
    """Run MPC to ``config.total_steps`` real steps (see ``robot.driver.train_agent``)."""
    return train_agent(config, seed, out_dir, build, resume=resume, progress=progress, label=label,
                       trust=trust)
