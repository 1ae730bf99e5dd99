"""What the robot layer needs of a part beyond the Dyna loop's protocols (``loop_parts``):
the evaluation's policy, the driver's learner and its world model.

As in ``loop_parts``, each is an abstract base class: its required methods are abstract
(a part lacking one cannot be built), and its optional capabilities are declared here
with their defaults, so ``robot.trials``, ``robot.trial_record`` and ``robot.driver`` call them unconditionally
and nothing is found by ``hasattr``:

=================================  ================================================  ==================
capability                         meaning                                           default
=================================  ================================================  ==================
``EvaluatedPolicy.side_by_side``   plays evaluation trials side by side: one          False: one by one
                                   ``mean_action(obs, trials=...)`` call for all of
                                   them per step, after ``new_trials(n)`` (MPC)
``EvaluatedPolicy.action_value``   its critic's Q(s, a) (SAC's smaller twin)          None: no critic
``EvaluatedPolicy.state_value``    its critic's V of the latest filtered state       None: no critic
                                   (Dreamer's)
=================================  ================================================  ==================
"""

from __future__ import annotations

import abc

import numpy as np

from ..loop_parts import Learner, WorldModel


class EvaluatedPolicy(abc.ABC):
    """What an evaluation trial (``robot.trials``) asks of a policy: a learner of ours, or
    an outside policy wrapped (``robot.scoring``, the SB3 reference)."""

    # True: ``new_trials(n)`` then ``mean_action(obs, trials=...)`` plays n trials at once
    side_by_side: bool = False

    @abc.abstractmethod
    def mean_action(self, obs: np.ndarray) -> np.ndarray:
        """The evaluation policy's action for a batch of observations."""

    @abc.abstractmethod
    def new_trial(self) -> None:
        """A trial starts: forget what was carried within the last one (a latent state, a
        warm-started plan)."""

    # -- optional capabilities ----------------------------------------------------------
    def new_trials(self, n: int) -> None:
        """``n`` trials start side by side (``side_by_side`` policies only)."""
        raise TypeError(f"{type(self).__name__} plays its trials one by one (side_by_side is False)")

    def action_value(self, obs: np.ndarray, action: np.ndarray | None = None) -> float | None:
        """Its own estimate Q(s, a) of one observation and action (``action`` None: the
        evaluation policy's mean action there). Default: None, no action-value critic."""
        return None

    def state_value(self) -> float | None:
        """Its critic's V of the latest filtered state (called after the trial's first
        action). Default: None, no state-value critic."""
        return None


class RobotLearner(Learner, EvaluatedPolicy):
    """What the driver needs of a robot agent's learner, beyond the loop's ``Learner``:
    the evaluation's policy, its counters and a checkpoint's state."""

    real_steps: int  # real steps learned from so far
    updates: int  # gradient updates of its behaviour so far
    last_losses: dict  # the latest update's losses, for the metrics

    @abc.abstractmethod
    def state_dict(self) -> dict: ...

    @abc.abstractmethod
    def load_state_dict(self, state: dict) -> None: ...


class RobotModel(WorldModel):
    """The world model, with what a checkpoint needs."""

    @abc.abstractmethod
    def state_dict(self) -> dict: ...

    @abc.abstractmethod
    def load_state_dict(self, state: dict) -> None: ...
