"""Every setting of an MBPO (or model-free SAC) run: the shared ones of the robot run and
the ensemble (``robot.config``), and MBPO's own below.

Each field names the MBPO paper's value (Janner et al. 2019, appendix C, and the reference
code's defaults) and ours where they differ. Differences are forced by the CPU budget of
this package (a run must fit in minutes on 2 cores, the reference costs about 0.5 s per
real step) or by the task (a small 2-D maze, not a MuJoCo body); each is marked
``DEVIATION:`` and listed in the deviations table (``figures/DEVIATIONS.md``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields
from typing import ClassVar

from ..errors import MazeDefaultsWarning
from ..robot.config import (EnsembleConfig, count, flag, fraction, learning_rate, one_of,
                            optional, real, settings_in_help)


# the SAC settings tuned for the robot maze, whose values on another task cost compute
# or learning (``RobotRunConfig.env_id``): warned of where all are left at them
MAZE_TUNED = ("updates_per_step", "init_alpha", "sac_hidden")


@settings_in_help
@dataclass
class MBPOConfig(EnsembleConfig):
    """Every setting of an MBPO run, or of model-free SAC (``use_model=False``), on the
    robot maze or on any Gymnasium task with continuous actions (``env_id``).

    Each setting names the MBPO paper's value (Janner et al. 2019, appendix C) and ours
    where it differs (``DEVIATION``). A bad value is refused when the config is made
    (``ValueError`` naming the setting). ``to_dict``/``from_dict`` write and read it as
    JSON (``config.json`` of every run folder)::

        from dyna_robot.mbpo import MBPOConfig, train
        config = MBPOConfig(env_id="Pendulum-v1", termination="none",
                            updates_per_step=1, init_alpha=1.0, sac_hidden=256)
        train(config, seed=0, out_dir="runs/pendulum")
    """

    RUN_MODULE: ClassVar[str] = "dyna_robot.mbpo.run"

    # -- the run ------------------------------------------------------------------------
    use_model: bool = True
    """False: the world model is switched off, leaving model-free SAC (the baseline)."""
    world_model: str = "ensemble"
    """"ensemble": MBPO's learned model. "simulator": the pymunk simulator itself answers
    the hypothetical steps -- a perfect model (the report's comparisons with a perfect
    model, §3), to tell "is the loop right" apart from "is the learned model right"."""
    epoch_length: int = 1000
    """Real steps per epoch (the unit of the rollout-length schedule). Paper: 1000."""

    # -- hypothetical experience -------------------------------------------------------------
    rollout_batch: int = 400
    """Branches started per real step (their starts are states of the real buffer). Paper:
    100 000 every 250 steps, i.e. 400 per step; we start them every step."""
    rollout_min_length: int = 1
    """k at the start of the schedule. Paper (Hopper): 1."""
    rollout_max_length: int = 5
    """k at its end. Paper: 15 (Hopper), 1 (HalfCheetah), 25 (Ant). DEVIATION: 5, the
    notes' "k about 5" for a world with contacts."""
    rollout_min_epoch: int = 1
    """Epoch where k starts to grow. Paper (Hopper): 20 of 125. DEVIATION: 1 of 6."""
    rollout_max_epoch: int = 4
    """Epoch where k reaches its maximum. Paper (Hopper): 100. DEVIATION: 4."""
    model_retain_epochs: int = 1
    """Epochs of hypothetical experience kept in the model buffer (its capacity is
    rollout_batch x k_max x epoch_length x this, as MBPO's). Paper: 1."""
    max_disagreement: float | None = None
    """Stop a branch where the elites' disagreement (std of their next-state means) exceeds
    this; None: never (as the paper)."""

    # -- the learner (SAC) -------------------------------------------------------------------
    updates_per_step: int = 10
    """G, SAC gradient steps per real step. Paper: 20 (Hopper, Walker), 40 (others).
    DEVIATION: 10, the CPU budget (each update is a few milliseconds here)."""
    real_ratio: float = 0.05
    """Share of each SAC batch drawn from real experience (the rest hypothetical). Paper: 0.05."""
    sac_batch_size: int = 256
    """SAC batch. Paper: 256."""
    sac_hidden: int = 128
    """Units per hidden layer of actor and critics. Paper: 256. DEVIATION: 128, half the
    cost per update on this CPU; the task's state has 4 numbers, not 11-111."""
    sac_layers: int = 2
    """Hidden layers. Paper: 2."""
    sac_lr: float = 3e-4
    """Adam step size of actor, critics and temperature. Paper: 3e-4."""
    tau: float = 0.005
    """Polyak rate of the target critics. Paper: 0.005."""
    init_alpha: float = 0.1
    """The entropy temperature's starting value (it is learned from there). Reference
    code: 1.0. DEVIATION: 0.1, the maze's rewards are about 0.1-1 per step, not the
    1-10 of MuJoCo; at 1.0 the entropy bonus outweighs them for thousands of updates."""
    target_entropy: float | None = None
    """Entropy target of the temperature; None: -action_dim (paper)."""

    RULES: ClassVar[dict] = {
        **EnsembleConfig.RULES, "use_model": flag,
        "world_model": one_of(("ensemble", "simulator")), "epoch_length": count(1),
        "rollout_batch": count(1), "rollout_min_length": count(1), "rollout_max_length": count(1),
        "rollout_min_epoch": count(0), "rollout_max_epoch": count(0),
        "model_retain_epochs": count(1), "max_disagreement": optional(real(low=0.0, low_open=True)),
        "updates_per_step": count(0), "real_ratio": fraction, "sac_batch_size": count(1),
        "sac_hidden": count(1), "sac_layers": count(1), "sac_lr": learning_rate,
        "tau": real(0.0, 1.0, low_open=True),
        "init_alpha": real(low=0.0, low_open=True),  # the temperature is learned as its log
        "target_entropy": optional(real())}

    def __post_init__(self):
        super().__post_init__()
        defaults = {f.name: f.default for f in fields(self)}
        if self.env_id is not None and all(getattr(self, k) == defaults[k] for k in MAZE_TUNED):
            warnings.warn(MazeDefaultsWarning(
                f"env_id={self.env_id!r} runs with SAC settings tuned for the robot maze: "
                f"updates_per_step=10 (G = 10, about ten times SB3's compute), init_alpha=0.1, "
                f"sac_hidden=128; give them for this task (SB3 and the SAC paper: 1, 1.0, "
                f"256)"), stacklevel=3)
        if self.rollout_min_length > self.rollout_max_length:
            raise ValueError(f"rollout_min_length ({self.rollout_min_length}) cannot exceed "
                             f"rollout_max_length ({self.rollout_max_length})")
        if self.rollout_min_epoch > self.rollout_max_epoch:
            raise ValueError(f"rollout_min_epoch ({self.rollout_min_epoch}) cannot exceed "
                             f"rollout_max_epoch ({self.rollout_max_epoch})")

    def rollout_length(self, step: int) -> int:
        """k at a real step: linear in the epoch from min to max length (MBPO's schedule)."""
        epoch = step / self.epoch_length
        span = max(self.rollout_max_epoch - self.rollout_min_epoch, 1e-9)
        share = min(max((epoch - self.rollout_min_epoch) / span, 0.0), 1.0)
        return int(round(self.rollout_min_length
                         + share * (self.rollout_max_length - self.rollout_min_length)))
