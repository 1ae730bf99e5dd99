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

from ..seeding import integer_seeds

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


def random_replay(config, steps: int, stream: np.random.SeedSequence, hold: int = 8,
                  act_dim: int = 2) -> SequenceReplay:
    """A replay of ``steps`` real steps of a random policy, stored as
    ``dyna_parts.DreamerModel`` stores them; the policy's draws and the world's noise come
    from two children of ``stream``. The policy holds each uniformly random action for
    ``hold`` steps (DEVIATION, our choice: a new random action every step makes the robot
    tremble in place, and a copy-the-last-frame predictor would be nearly right; held
    actions carry it across the maze and into walls)."""
    policy_stream, world_stream = stream.spawn(2)
    env = config.make_env()
    rng = np.random.default_rng(policy_stream)
    replay = SequenceReplay(2 * steps + 2, config.obs_shape, config.obs_dtype, act_dim)
    obs, _ = env.reset(seed=integer_seeds(world_stream, 1)[0])
    replay.add(obs, np.zeros(act_dim), 0.0, True, False)
    t, action = 0, np.zeros(act_dim)
    for i in range(steps):
        if i % hold == 0:
            action = rng.uniform(-1.0, 1.0, act_dim)
        obs, reward, terminated, truncated, _ = env.step(action)
        replay.add(obs, action, reward, False, terminated)  # a time-out is not terminal
        t += 1
        if terminated or truncated or t >= config.max_episode_steps:
            obs, _ = env.reset()
            replay.add(obs, np.zeros(act_dim), 0.0, True, False)
            t = 0
    return replay
