"""One Dreamer run: Dreamer's parts (``parts``) in the shared robot driver
(``training.train_agent``: the Dyna loop trial by trial, evaluation, metrics.csv,
checkpoints with the replay, resume, the NaN guard).

Every real step is followed by one hypothetical experience: a world-model update on a
replayed batch (when one is due) and H imagined steps from its posterior states.
"""

from __future__ import annotations

from pathlib import Path

from ..robot.driver import Agent, train_agent
from .config import DreamerConfig
from .parts import DreamerLearner, DreamerModel, DreamerWorld

COLUMNS = ("model_updates", "model_loss", "recon_loss", "reward_loss", "cont_loss", "kl",
           "actor_loss", "critic_loss", "imagined_return", "return_scale", "entropy")


def build(config: DreamerConfig, seed: int) -> Agent:
    world = DreamerWorld(config, seed)
    model = DreamerModel(config, seed, world)
    learner = DreamerLearner(config, seed, model)

    def metrics() -> dict:
        losses = learner.last_losses
        return {"model_updates": model.world_model.updates,
                **{name: losses.get(name, float("nan")) for name in COLUMNS[1:]}}

    return Agent(world, model, learner, n_hypothetical=1,
                 rollout_length=lambda step: config.horizon, metrics=metrics, columns=COLUMNS)


def train(config: DreamerConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "dreamer") -> dict:
    """Run Dreamer to ``config.total_steps`` real steps (see ``training.train_agent``)."""
    return train_agent(config, seed, out_dir, build, resume=resume, progress=progress, label=label)
