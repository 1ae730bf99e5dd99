"""The world a robot agent (MBPO, SAC, MPC, Dreamer) acts in, as the Dyna loop's
``World``, one lane (one run per process): the pymunk robot maze, or any Gymnasium task
with continuous actions (``RobotRunConfig.env_id``).

Keeps the statistics of the trial in progress (return, success) and of finished trials,
which the driver reports as the training success. Its random draws (the action noise)
come from the environment's own generator, seeded from the run's "world" stream.
"""

from __future__ import annotations

import numpy as np

from ..loop_parts import World
from ..seeding import integer_seeds
from .terminations import termination_for


class RobotWorld(World):
    """The world of ``config.make_env()`` (state or pixel observations).

    ``step`` passes on the env's *termination* as the loop's ``terminated``, and its
    *truncation* (the env's own ``TimeLimit``) as ``truncated``: the trial ends there for
    every agent, but its last state is not terminal, so learners still bootstrap from it
    (Gymnasium's rule). A trial counts as a success where the env reports ``info["is_success"]`` (the
    robot maze: G reached); for a task that reports none, success is not measured."""

    def __init__(self, config, stream: np.random.SeedSequence):
        self.env = config.make_env()
        self.env.reset(seed=integer_seeds(stream, 1)[0])
        self._ended = termination_for(config.termination, self.env)
        self.episode_return = 0.0
        self.finished: list[tuple] = []  # finished trials: (return, success, steps)
        self._steps, self._reached, self._cut = 0, False, False

    def reset(self, lanes) -> np.ndarray:
        if len(lanes) != 1:
            raise ValueError("RobotWorld runs one lane")
        if self._steps > 0:  # the loop resets when a trial ends: record it
            self.finished.append((self.episode_return, self._reached, self._steps))
        obs, _ = self.env.reset()
        self.episode_return, self._steps, self._reached, self._cut = 0.0, 0, False, False
        return self._lane(obs)

    def step(self, lanes, x, a, rng):
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(a, dtype=np.float64)[0])
        self._cut = bool(truncated) and not terminated
        self.episode_return += float(reward)
        self._steps += 1
        self._reached = bool(info["is_success"]) if "is_success" in info else float("nan")
        return self._lane(obs), np.array([float(reward)]), np.array([terminated])

    def truncated(self, lanes) -> np.ndarray:
        """Whether the env's time limit cut the trial at the step just taken."""
        return np.array([self._cut])

    @property
    def dimensions(self) -> tuple[int, int]:
        """(observation size, action size), read from the env's spaces."""
        return (int(np.prod(self.env.observation_space.shape)),
                int(np.prod(self.env.action_space.shape)))

    @staticmethod
    def _lane(obs: np.ndarray) -> np.ndarray:
        """An observation as the loop's one-lane array: states in float64, images kept uint8."""
        obs = np.asarray(obs)
        return obs[None] if obs.dtype == np.uint8 else obs[None].astype(np.float64)

    def is_terminal(self, obs):
        """The known termination function of a state observation (``config.termination``):
        MBPO ends hypothetical branches by it, and MPC its candidates."""
        return self._ended(obs)

    def state_dict(self) -> dict:
        return {"rng": self.env.np_random.bit_generator.state, "finished": list(self.finished)}

    def load_state_dict(self, state: dict) -> None:
        self.env.np_random.bit_generator.state = state["rng"]
        from ..worlds.robot_env import maze_world  # (made already where the env is the maze)

        world = maze_world(self.env)
        if world is not None:  # the robot maze draws its noise from the env's generator
            world.rng = self.env.np_random
        self.finished = [tuple(f) for f in state["finished"]]
