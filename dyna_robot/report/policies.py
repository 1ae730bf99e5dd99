"""Action choice from Q values: the report's Boltzmann distribution and epsilon-greedy.

Each policy takes a block of Q rows, shape ``(n_lanes, n_actions)``, and returns one
action per row, drawing from an explicit ``numpy.random.Generator``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Boltzmann:
    """report §1, step 3: P(a_i | x) = exp(Q(x, a_i)) / sum_j exp(Q(x, a_j)).

    ``temperature`` divides Q inside the exponential; 1 is the report's formula as printed.
    DEVIATION: a temperature is our addition (the report prints none).
    With rewards of 1 and gamma < 1, Q lies in [0, 1], where temperature 1 is nearly
    uniform, so lower temperatures are offered (see the README's deviations table).
    """

    temperature: float = 1.0

    def __post_init__(self):
        if not self.temperature > 0:
            raise ValueError(f"Boltzmann temperature must be > 0, got {self.temperature}")

    # The Dyna loop chooses ~10^5 times a run on tiny rows, so these call the ufuncs that
    # ``q.max``, ``w.sum`` and ``np.cumsum`` call, without their Python wrappers (same
    # operations, same numbers).

    def probabilities(self, q: np.ndarray) -> np.ndarray:
        # shift: exp cannot overflow
        z = (q - np.maximum.reduce(q, axis=-1, keepdims=True)) / self.temperature
        w = np.exp(z)
        return w / np.add.reduce(w, axis=-1, keepdims=True)

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        cumulative = np.add.accumulate(self.probabilities(q), axis=-1)
        u = rng.random(q.shape[:-1] + (1,))
        # first action whose cumulative probability exceeds u (inverse-CDF sampling);
        # clipped in case rounding leaves the last cumulative value a hair below 1
        return np.minimum(np.add.reduce(cumulative <= u, axis=-1), q.shape[-1] - 1)


@dataclass(frozen=True)
class EpsilonGreedy:
    """Greedy with probability 1 - epsilon, ties broken at random; uniform otherwise.

    This is Sutton & Barto's choice for Dyna-Q (Fig. 8.2). Random tie-breaking matters:
    with Q initialised to zero, a fixed tie-break would march into the first wall forever.
    """

    epsilon: float = 0.1

    def __post_init__(self):
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must lie in [0, 1], got {self.epsilon}")

    def probabilities(self, q: np.ndarray) -> np.ndarray:
        best = q == q.max(axis=-1, keepdims=True)
        greedy = best / best.sum(axis=-1, keepdims=True)
        return (1.0 - self.epsilon) * greedy + self.epsilon / q.shape[-1]

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        n_actions = q.shape[-1]
        # one draw per row: a random key per action, then "explore?" and "which action?"
        u = rng.random(q.shape[:-1] + (n_actions + 2,))
        best = q == q.max(axis=-1, keepdims=True)
        # the best-valued action with the largest key wins: a uniform tie-break
        greedy = (u[..., :n_actions] + best).argmax(axis=-1)
        explore = u[..., n_actions] < self.epsilon
        random_action = (u[..., n_actions + 1] * n_actions).astype(np.intp)
        return np.where(explore, random_action, greedy)


@dataclass(frozen=True)
class Greedy:
    """report §1: "Deterministically selecting the action that maximizes Q-hat" -- argmax_a
    Q(x, a), with ties among equal maxima broken uniformly at random.

    DEVIATION: the report gives no tie-break. A fixed one (the lowest action, UP) walks from
    S into the top wall and stays there while Q-hat is all 0 (a bump keeps every value 0), so ties
    are broken at random from the run's generator, by inverse-CDF sampling with one uniform
    per row as ``Boltzmann.choose``: where every value ties (all of Q-hat at the start) the
    two policies take the same action from the same draw, and this is Boltzmann's limit
    as the temperature falls to 0.
    """

    def probabilities(self, q: np.ndarray) -> np.ndarray:
        best = q == np.maximum.reduce(q, axis=-1, keepdims=True)
        return best / np.add.reduce(best, axis=-1, keepdims=True)

    def choose(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        cumulative = np.add.accumulate(self.probabilities(q), axis=-1)
        u = rng.random(q.shape[:-1] + (1,))
        return np.minimum(np.add.reduce(cumulative <= u, axis=-1), q.shape[-1] - 1)
