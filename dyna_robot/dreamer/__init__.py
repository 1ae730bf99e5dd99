"""Dreamer (Hafner et al. 2020; DreamerV3, 2023) on the robot maze, through the report's
Dyna loop.

``config`` (every setting), ``distributions`` (symlog, two-hot, latents, KL balancing),
``networks`` (MLPs, CNN encoder and decoder), ``rssm`` (the recurrent state-space model),
``world_model`` (encoder + RSSM + heads and their loss), ``behavior`` (actor, critic,
lambda-returns), ``replay`` (sequences of real steps), ``dyna_parts`` (the loop's world
model and learner; the world is the shared ``robot.world``), ``run`` (a whole run),
``frames`` (example frames kept in a JSON file).
"""

from .config import DreamerConfig
from .run import train

__all__ = ["DreamerConfig", "train"]
