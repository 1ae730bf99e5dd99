"""The replay of real experience as one long sequence of steps, from which Dreamer's world
model is trained on chunks of ``seq_len`` consecutive steps.

Step i holds: the observation o_i; the action that led to it (zero at an episode's first
step); the reward received on arriving at it; ``is_first`` (o_i began an episode) and
``is_terminal`` (o_i is the goal). An episode of n real steps is n + 1 stored steps.
Chunks may cross episode boundaries: the RSSM resets its state wherever ``is_first`` is
set, so a chunk needs no alignment. A chunk that begins mid-episode starts from the zero
state and the posterior of its first observation (as V3's replay does).
"""

from __future__ import annotations

import numpy as np
import torch

FIELDS = ("obs", "action", "reward", "is_first", "is_terminal")


def as_tensors(chunks: dict, device) -> dict:
    """Sampled chunks as the world model's tensors: observations keep their stored dtype
    (images stay uint8 until the encoder), everything else float32."""
    return {name: torch.as_tensor(value, device=device) if name == "obs"
            else torch.as_tensor(value, device=device).float() for name, value in chunks.items()}


class SequenceReplay:
    def __init__(self, capacity: int, obs_shape: tuple, obs_dtype, act_dim: int):
        if capacity < 2:
            raise ValueError(f"capacity must be at least 2, got {capacity}")
        self.capacity = int(capacity)
        self.obs = np.zeros((self.capacity,) + tuple(obs_shape), dtype=obs_dtype)
        self.action = np.zeros((self.capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.is_first = np.zeros(self.capacity, dtype=bool)
        self.is_terminal = np.zeros(self.capacity, dtype=bool)
        self.next, self.size = 0, 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward: float, is_first: bool, is_terminal: bool) -> None:
        i = self.next
        self.obs[i], self.action[i], self.reward[i] = obs, action, reward
        self.is_first[i], self.is_terminal[i] = is_first, is_terminal
        self.next = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch: int, length: int, rng: np.random.Generator) -> dict:
        """``batch`` chunks of ``length`` consecutive steps: dict of (batch, length, ...)."""
        if self.size < length:
            raise ValueError(f"the replay holds {self.size} steps, fewer than a chunk of {length}")
        oldest = self.next if self.size == self.capacity else 0  # chunks never cross the write point
        starts = oldest + rng.integers(0, self.size - length + 1, size=batch)
        index = (starts[:, None] + np.arange(length)[None, :]) % self.capacity
        return {name: getattr(self, name)[index] for name in FIELDS}

    def state_dict(self) -> dict:
        return {"size": self.size, "next": self.next,
                **{name: getattr(self, name)[:self.size].copy() for name in FIELDS}}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.next = int(state["size"]), int(state["next"])
        for name in FIELDS:
            getattr(self, name)[:self.size] = state[name]
