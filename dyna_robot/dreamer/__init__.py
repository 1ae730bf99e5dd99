"""Dreamer (Hafner et al. 2020; DreamerV3, 2023) on the robot maze, through the report's
Dyna loop.

``config`` (every setting), ``distributions`` (symlog, two-hot, latents, KL balancing),
``networks`` (MLPs, CNN encoder and decoder), ``rssm`` (the recurrent state-space model),
``world_model`` (encoder + RSSM + heads and their loss), ``behavior`` (actor, critic,
lambda-returns), ``replay`` (sequences of real steps), ``parts`` (the loop's world, model
and learner), ``run`` (a whole run).
"""

from .config import DreamerConfig
from .run import train

__all__ = ["DreamerConfig", "train"]
