"""Every setting of an MPC run: the shared ones of the robot run and the ensemble world
model (``robot.config``), and the planner's own below.

MPC is decision-time planning: it makes no hypothetical experience (N = 0) and
searches the learned ensemble for an action sequence at every real step instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..robot.config import EnsembleConfig, count, flag, learning_rate, one_of, real

PLANNERS = ("cem", "random")


@dataclass
class MPCConfig(EnsembleConfig):
    RUN_MODULE: ClassVar[str] = "dyna_robot.mpc.run"

    planner: str = "cem"
    """The optimiser: "cem" (cross-entropy method) or "random" (random shooting)."""
    horizon: int = 10
    """Steps of each candidate action sequence (PETS: 15-30)."""
    candidates: int = 500
    """Candidate sequences per optimiser iteration (PETS: 400-500)."""
    cem_iterations: int = 5
    """CEM iterations per real step (PETS: 5)."""
    cem_elite_fraction: float = 0.1
    """Share of candidates CEM refits to (PETS: 40 of 400)."""
    value_bootstrap: bool = False
    """Add gamma^k V(s_k), a value function learned by TD(0) from real transitions."""
    value_updates_per_step: int = 5
    """TD(0) updates of V per real step."""
    value_batch_size: int = 256
    """The TD(0) batch (as SAC's batch in MBPO)."""
    value_hidden: int = 128
    """Units per hidden layer of V (as SAC's critic in MBPO)."""
    value_layers: int = 2
    """Hidden layers of V."""
    value_lr: float = 3e-4
    """Adam step size of V."""
    value_tau: float = 0.005
    """Polyak rate of V's target copy."""

    RULES: ClassVar[dict] = {
        **EnsembleConfig.RULES, "planner": one_of(PLANNERS), "horizon": count(1),
        "candidates": count(2), "cem_iterations": count(1),
        "cem_elite_fraction": real(0.0, 1.0, low_open=True), "value_bootstrap": flag,
        "value_updates_per_step": count(0), "value_batch_size": count(1),
        "value_hidden": count(1), "value_layers": count(1), "value_lr": learning_rate,
        "value_tau": real(0.0, 1.0, low_open=True)}
