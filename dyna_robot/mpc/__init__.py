"""Model-predictive control with the learned world model: decision-time
planning, the Dyna loop with N = 0. ``config`` (every setting), ``planners`` (random
shooting, CEM), ``agent`` (the planner as the loop's learner), ``run`` (a whole run),
``table_mpc`` (exhaustive search with the lookup-table model on the report's grid)."""

from .config import MPCConfig
from .run import train

__all__ = ["MPCConfig", "train"]
