"""The lookup-table Q function of report §1 and §3, updated by the report's eq. (1).

One table per lane: ``q[lane, state, action]``. Lanes are independent runs of the same
experiment, stacked so that one numpy call advances all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..loop_parts import Learner
from . import planning_kernel
from .policies import Boltzmann


@dataclass(frozen=True)
class ConstantGain:
    """A constant gain beta_k = beta (Sutton & Barto's step size alpha)."""

    beta: float

    def __post_init__(self):
        if not 0.0 < self.beta <= 1.0:
            raise ValueError(f"gain beta must lie in (0, 1], got {self.beta}")

    def new_table(self, size: int):
        return None

    def __call__(self, counts, idx):
        return self.beta


@dataclass(frozen=True)
class VisitGain:
    """A gain sequence meeting the conditions under report eq. (1).

    beta_k = 1 / (n + 1) ** omega for the n-th update of the same (x, a) (n = 1, 2, ...).
    With 0.5 < omega <= 1: 0 < beta_k < 1, sum beta_k = infinity, sum beta_k**2 < infinity,
    which with every action tried from every state gives Q-hat -> Q with probability 1.
    DEVIATION (a choice where the report is silent): this particular sequence, per (x, a).
    """

    omega: float = 0.8

    def __post_init__(self):
        if not 0.5 < self.omega <= 1.0:
            raise ValueError(
                f"omega must lie in (0.5, 1] for the gain conditions of eq. (1), got {self.omega}")

    def new_table(self, size: int):
        return np.zeros(size)

    def __call__(self, counts, idx):
        counts[idx] += 1.0  # n: this update of (x, a) is its n-th
        return (counts[idx] + 1.0) ** -self.omega


def _row_max(rows):
    """max over the last axis; the ufunc's own reduce skips ndarray.max's Python wrapper."""
    return np.maximum.reduce(rows, axis=-1)


class TabularQ(Learner):
    """Q-hat(x, a) as a lookup table, one per lane, with an action-choosing policy.

    Parameters
    ----------
    n_lanes, n_states, n_actions:
        Table shape.
    gamma:
        Discount factor of report eq. (1).
    gain:
        ``ConstantGain`` or ``VisitGain``: the beta_k of eq. (1).
    policy:
        ``Boltzmann`` (report §1 step 3) or ``EpsilonGreedy``.
    rng:
        The generator every action choice draws from.
    """

    def __init__(self, n_lanes: int, n_states: int, n_actions: int, *, gamma: float,
                 gain, policy, rng: np.random.Generator):
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
        self.n_lanes, self.n_states, self.n_actions = n_lanes, n_states, n_actions
        self.gamma = float(gamma)
        self.gain = gain
        self.policy = policy
        self.rng = rng
        self.q = np.zeros((n_lanes, n_states, n_actions))
        # flat views: one fancy-indexing call per update is what makes the batching pay
        self._flat = self.q.reshape(-1)
        self._rows = self.q.reshape(-1, n_actions)
        self._gain_counts = gain.new_table(self.q.size)

    def _row(self, lanes, states):
        return lanes * self.n_states + states

    def act(self, lanes, states, hypothetical: bool = False):
        """Choose an action for each (lane, state) from its row of Q-hat (report §1 step 3),
        for real and hypothetical experience alike."""
        return self.policy.choose(self._rows[self._row(lanes, states)], self.rng)

    def update(self, lanes, states, actions, rewards, next_states, mask=None,
               hypothetical: bool = False):
        """report eq. (1): Q(x,a) += beta_k [r + gamma max_b Q(x', b) - Q(x,a)].

        There is no special case for the end of a trial: no action is ever taken in G, so
        Q(G, .) stays 0 and bootstrapping from it adds nothing. ``mask`` (optional, bool)
        skips the entries where it is False (a hypothetical experience the model could not
        answer). ``hypothetical`` is ignored: eq. (1) learns from both kinds alike (§1).
        """
        if mask is not None:
            lanes, states, actions = lanes[mask], states[mask], actions[mask]
            rewards, next_states = np.asarray(rewards)[mask], next_states[mask]
        base = lanes * self.n_states  # the lane's first row, shared by x and x'
        idx = (base + states) * self.n_actions + actions
        q = self._flat[idx]
        target = rewards + self.gamma * _row_max(self._rows[base + next_states])
        self._flat[idx] = q + self.gain(self._gain_counts, idx) * (target - q)

    def update_sequence(self, lanes, states, actions, rewards, next_states, n_active, known=None):
        """Eq. (1) for K experiences per lane, applied in order: row k of each ``(K, n)``
        array is one experience per lane; only the first ``n_active[k]`` lanes take part.

        The same as K calls of ``update``; the index arithmetic is done once for all K,
        which halves the cost of planning. ``known`` as ``mask`` in ``update``.
        """
        if known is not None and not known.all():
            for k, m in enumerate(n_active):
                self.update(lanes[:m], states[k, :m], actions[k, :m], rewards[k, :m],
                            next_states[k, :m], mask=known[k, :m])
            return
        base = lanes * self.n_states
        idx = (base + states) * self.n_actions + actions
        next_rows = base + next_states
        flat, rows, gamma = self._flat, self._rows, self.gamma
        if isinstance(self.gain, ConstantGain):
            # Q + beta (r + gamma V - Q)  ==  (1 - beta) Q + beta r + beta gamma V
            beta = self.gain.beta
            beta_r = beta * rewards
            for k, m in enumerate(n_active):
                i = idx[k, :m]
                flat[i] = (1.0 - beta) * flat[i] + beta_r[k, :m] + (beta * gamma) * _row_max(
                    rows[next_rows[k, :m]])
            return
        for k, m in enumerate(n_active):
            i = idx[k, :m]
            q = flat[i]
            target = rewards[k, :m] + gamma * _row_max(rows[next_rows[k, :m]])
            flat[i] = q + self.gain(self._gain_counts, i) * (target - q)

    def choose_and_update(self, lanes, states, rewards, next_states, known, n_active):
        """Steps 3-5 of N hypothetical experiences, the model's answers for every action
        given (``Learner.choose_and_update``); compiled for the Boltzmann choice
        (``planning_kernel.plan_table``), the protocol's act-then-update otherwise."""
        if not isinstance(self.policy, Boltzmann):
            return super().choose_and_update(lanes, states, rewards, next_states, known, n_active)
        # the N choices' uniform draws, all at once (inverse-CDF sampling, as Boltzmann.choose)
        u = self.rng.random(np.shape(states))
        constant = isinstance(self.gain, ConstantGain)
        planning_kernel.plan_table(
            self.q, np.ascontiguousarray(lanes, dtype=np.int64),
            np.ascontiguousarray(states, dtype=np.int64),
            np.ascontiguousarray(rewards, dtype=float),
            np.ascontiguousarray(next_states, dtype=np.int64),
            np.ascontiguousarray(known, dtype=bool),
            np.ascontiguousarray(n_active, dtype=np.int64), u, float(self.policy.temperature),
            self.gamma, self.gain.beta if constant else 0.0, 0.0 if constant else self.gain.omega,
            np.zeros(1) if self._gain_counts is None else self._gain_counts)

    def is_zero(self, lanes) -> np.ndarray:
        """True for the lanes whose whole table is still exactly 0 (its initial value)."""
        return ~self.q[lanes].any(axis=(1, 2))

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything learning changes, for a checkpoint."""
        state = {"q": self.q.copy()}
        if self._gain_counts is not None:
            state["gain_counts"] = self._gain_counts.copy()
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        if state["q"].shape != self.q.shape:
            raise ValueError(f"saved Q-hat has shape {state['q'].shape}, this one {self.q.shape}")
        self.q[...] = state["q"]  # in place: the flat views stay valid
        if self._gain_counts is not None:
            self._gain_counts[...] = state["gain_counts"]

    def greedy_actions(self) -> np.ndarray:
        """argmax_a Q-hat(x, a) for every lane and state (ties: lowest action index)."""
        return self.q.argmax(axis=2)
