"""MPC in the grid world with the lookup-table model: the discrete counterpart of the
robot's CEM-MPC, where everything is small enough to search exhaustively.

At every real step each lane scores *all* 4^k action sequences of length k from its
current state through its lookup-table model (``report.table_model.TableModel``, learned by
trial and error as in report §3): the discounted sum of the model's rewards, plus
``gamma^k max_b Q-hat(x_k, b)`` at the end. Where the model meets a pair the robot never
tried it knows nothing, so the sequence stops there and is valued by Q-hat(x, a) instead.
Q-hat is learned by report eq. (1) from the real steps only -- there is no hypothetical
experience (N = 0): the planning happens in ``act``, not in replay. Each first action is
scored by its best sequence, and the lane's policy (epsilon-greedy by default, random
tie-breaking) chooses among the four.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..loop_parts import Learner


class TableMPC(Learner):
    """The loop's learner: exhaustive k-step search with the table model, then eq. (1)."""

    def __init__(self, q, model, world, horizon: int):
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.q, self.model, self.horizon = q, model, int(horizon)
        self.n_lanes, self.goal = q.n_lanes, world.goal_state
        # every sequence of k actions, (4^k, k); row i starts with action i // 4^(k-1)
        self.sequences = np.array(list(itertools.product(range(q.n_actions), repeat=horizon)))
        self.searched = 0  # sequences scored so far (the planning work)

    def first_action_scores(self, lanes, states) -> np.ndarray:
        """(len(lanes), n_actions): the best predicted return of a sequence starting with
        each action."""
        q, n_seq = self.q, len(self.sequences)
        lane = np.repeat(lanes, n_seq).reshape(len(lanes), n_seq)
        x = np.repeat(states, n_seq).reshape(len(lanes), n_seq)
        total = np.zeros(x.shape)
        going = np.ones(x.shape, dtype=bool)
        discount = 1.0
        for t in range(self.horizon):
            a = np.broadcast_to(self.sequences[:, t], x.shape)
            r, x_next, known = self.model.predict(lane, x, a, q.rng)
            q_xa = q.q[lane, x, a]
            # known: the model's reward; unknown: Q-hat's value of the untried pair, and stop
            total += np.where(going, discount * np.where(known, r, q_xa), 0.0)
            going &= known & (x_next != self.goal)
            x = np.where(known, x_next, x)
            discount *= q.gamma
        total += np.where(going, discount * q.q[lane, x].max(axis=-1), 0.0)
        self.searched += total.size
        return total.reshape(len(lanes), q.n_actions, -1).max(axis=-1)

    def act(self, lanes, states, hypothetical: bool = False):
        return self.q.policy.choose(self.first_action_scores(lanes, states), self.q.rng)

    def update(self, lanes, states, actions, rewards, next_states, mask=None, hypothetical=False):
        """Report eq. (1) on the real experience (the value the search bootstraps from)."""
        self.q.update(lanes, states, actions, rewards, next_states, mask=mask)

    def state_dict(self):
        return self.q.state_dict()

    def load_state_dict(self, state):
        self.q.load_state_dict(state)
