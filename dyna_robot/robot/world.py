"""The pymunk robot maze as the Dyna loop's ``World``, one lane (one run per process):
the world MBPO, MPC and Dreamer act in.

Keeps the statistics of the trial in progress (return, bumps) and of finished trials,
which the driver reports as the training success. Its random draws (the action noise)
come from the environment's own generator, seeded from the run's "world" stream.
"""

from __future__ import annotations

import numpy as np

from ..loop_parts import World
from ..seeding import integer_seeds


class RobotWorld(World):
    """The robot maze of ``config.make_env()`` (state or pixel observations)."""

    def __init__(self, config, stream: np.random.SeedSequence):
        self.env = config.make_env()
        self.env.reset(seed=integer_seeds(stream, 1)[0])
        maze = self.env.world.maze
        self.n_rows, self.n_cols = maze.shape
        self.goal = maze.goal
        self.episode_return = 0.0
        self.finished: list[tuple] = []  # finished trials: (return, success, steps)
        self._steps, self._reached = 0, False

    def reset(self, lanes) -> np.ndarray:
        if len(lanes) != 1:
            raise ValueError("RobotWorld runs one lane")
        if self._steps > 0:  # the loop resets when a trial ends: record it
            self.finished.append((self.episode_return, self._reached, self._steps))
        obs, _ = self.env.reset()
        self.episode_return, self._steps, self._reached = 0.0, 0, False
        return self._lane(obs)

    def step(self, lanes, x, a, rng):
        obs, reward, terminated, _, info = self.env.step(np.asarray(a, dtype=np.float64)[0])
        self.episode_return += reward
        self._steps += 1
        self._reached = bool(terminated)
        return self._lane(obs), np.array([reward]), np.array([terminated])

    @staticmethod
    def _lane(obs: np.ndarray) -> np.ndarray:
        """An observation as the loop's one-lane array: states in float64, images kept uint8."""
        return obs[None] if obs.dtype == np.uint8 else obs[None].astype(np.float64)

    def is_terminal(self, obs):
        """The known termination function of a state observation: the robot's centre is in
        G's cell (MBPO ends hypothetical branches, and MPC its candidates, by it)."""
        import torch  # the planners pass tensors

        floor = torch.floor if isinstance(obs, torch.Tensor) else np.floor
        obs = obs if isinstance(obs, torch.Tensor) else np.asarray(obs)
        row = floor(obs[..., 1] * self.n_rows)
        col = floor(obs[..., 0] * self.n_cols)
        return (row == self.goal[0]) & (col == self.goal[1])

    def state_dict(self) -> dict:
        return {"rng": self.env.np_random.bit_generator.state, "finished": list(self.finished)}

    def load_state_dict(self, state: dict) -> None:
        self.env.np_random.bit_generator.state = state["rng"]
        self.env.world.rng = self.env.np_random
        self.finished = [tuple(f) for f in state["finished"]]
