"""MBPO (Janner et al. 2019) on the robot maze, through the report's Dyna loop.

``config`` (every setting), ``batched`` (many small networks as one), ``ensemble`` (the
probabilistic world model), ``sac`` (the learner), ``replay`` (buffers), ``parts`` (the
loop's world, model and learner), ``run`` (a whole run: evaluation, metrics, checkpoints).
"""

from .config import MBPOConfig
from .run import train

__all__ = ["MBPOConfig", "train"]
