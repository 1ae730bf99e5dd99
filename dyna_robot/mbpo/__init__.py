"""MBPO (Janner et al. 2019) on the robot maze, through the report's Dyna loop.

``config`` (every setting), ``sac`` (soft actor-critic), ``sac_learner`` (SAC as the
loop's learner), ``run`` (a whole run: the parts wired together in the shared robot
driver). The world, the ensemble world model and the buffers are the shared robot layer's
(``dyna_robot.robot``), which MPC and Dreamer build on too.
"""

from .config import MBPOConfig
from .run import train

__all__ = ["MBPOConfig", "train"]
