"""Replay buffers: the real experience, and MBPO's buffer of hypothetical experience.

A ring buffer of fixed capacity over numpy arrays (float32), one row per transition
(s, a, r, s', terminal). The real buffer is the continuous world's version of the report's
file of stored tuples (§4): everything the robot experienced, which the world model is
fitted to and the hypothetical rollouts start from. The model buffer keeps only the
newest hypothetical transitions (MBPO: about one epoch's worth), because older ones came
from an older model and an older policy.
"""

from __future__ import annotations

import numpy as np

FIELDS = ("obs", "act", "reward", "next_obs", "terminal")


class ReplayBuffer:
    """Transitions in a ring buffer; ``add`` takes a batch, ``sample`` a random batch."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int):
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.act = np.zeros((capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.terminal = np.zeros(capacity, dtype=bool)
        self.size = 0  # rows holding data
        self.added = 0  # rows ever added (the next row goes to added % capacity)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, act, reward, next_obs, terminal) -> None:
        """Append a batch of transitions (the oldest are overwritten when full)."""
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs.shape[1])
        n = len(obs)
        if n == 0:
            return
        if n > self.capacity:  # only the newest fit
            keep = slice(n - self.capacity, n)
            obs, act, reward = obs[keep], np.asarray(act)[keep], np.asarray(reward)[keep]
            next_obs, terminal = np.asarray(next_obs)[keep], np.asarray(terminal)[keep]
            self.added += n - self.capacity
            n = self.capacity
        rows = (self.added + np.arange(n)) % self.capacity
        self.obs[rows] = obs
        self.act[rows] = np.asarray(act, dtype=np.float32).reshape(n, -1)
        self.reward[rows] = np.asarray(reward, dtype=np.float32).reshape(n)
        self.next_obs[rows] = np.asarray(next_obs, dtype=np.float32).reshape(n, -1)
        self.terminal[rows] = np.asarray(terminal, dtype=bool).reshape(n)
        self.added += n
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``n`` rows drawn uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        idx = rng.integers(0, self.size, size=n)
        return {f: getattr(self, f)[idx] for f in FIELDS}

    def all(self) -> dict[str, np.ndarray]:
        """Every stored row, oldest first."""
        if self.size < self.capacity:
            idx = np.arange(self.size)
        else:
            idx = (self.added + np.arange(self.capacity)) % self.capacity
        return {f: getattr(self, f)[idx] for f in FIELDS}

    def state_dict(self) -> dict:
        rows = self.all()  # only the rows in use: a checkpoint of a young run stays small
        return {**rows, "added": self.added, "capacity": self.capacity}

    def load_state_dict(self, state: dict) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"buffer capacity {state['capacity']} in the checkpoint, "
                             f"{self.capacity} here")
        n = len(state["obs"])
        self.size, self.added = 0, int(state["added"]) - n
        self.add(state["obs"], state["act"], state["reward"], state["next_obs"], state["terminal"])
