"""One Dreamer run: Dreamer's parts (``dyna_parts``) in the shared robot driver
(``robot.driver.train_agent``: the Dyna loop trial by trial, evaluation, metrics.csv,
checkpoints with the replay, resume, the NaN guard).

Every real step is followed by one hypothetical experience: H imagined steps from the
posterior states of the world model's latest update (none when no update was due), after
which the actor-critic learns from the rollout.
"""

from __future__ import annotations

from pathlib import Path

from ..robot.driver import Agent, train_agent
from ..robot.world import RobotWorld
from .config import DreamerConfig
from .dyna_parts import DreamerLearner, DreamerModel

COLUMNS = ("model_updates", "model_loss", "recon_loss", "reward_loss", "cont_loss", "kl",
           "actor_loss", "critic_loss", "imagined_return", "return_scale", "entropy")
CONFIG = DreamerConfig
# every Dreamer script's --quick: a tiny model and a few hundred steps, a check that
# everything runs (in CI), not a result
QUICK = dict(total_steps=240, init_steps=60, max_episode_steps=60, deter=32, stoch=4, classes=4,
             hidden=32, cnn_depth=4, image_size=16, batch_size=4, seq_len=8, horizon=5,
             imagine_starts=16, reward_bins=41, eval_every=120, eval_episodes=2,
             checkpoint_every=120, train_every=2)


def build(config: DreamerConfig, streams: dict) -> Agent:
    world = RobotWorld(config, streams["world"])
    model = DreamerModel(config, streams)
    learner = DreamerLearner(config, streams, model)

    def metrics() -> dict:
        losses = learner.last_losses
        return {"model_updates": model.world_model.updates,
                **{name: losses.get(name, float("nan")) for name in COLUMNS[1:]}}

    return Agent(world, model, learner, n_hypothetical=1,
                 rollout_length=lambda step: config.horizon, metrics=metrics, columns=COLUMNS)


def train(config: DreamerConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "dreamer", trust: bool | None = None) -> dict:
    """Run Dreamer to ``config.total_steps`` real steps (see ``robot.driver.train_agent``)."""
    return train_agent(config, seed, out_dir, build, resume=resume, progress=progress, label=label,
                       trust=trust)
