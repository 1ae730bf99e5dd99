"""The grid world of report Fig. 2 as a Gymnasium environment.

``import dyna_robot`` registers it as ``DynaRobot/GridMaze-v0`` (``worlds.registration``)::

    import dyna_robot, gymnasium as gym
    env = gym.make("DynaRobot/GridMaze-v0", p=0.8)

Observations are state indices (``row * n_cols + col``), actions 0-3 = UP, DOWN, RIGHT,
LEFT. The experiments use ``GridWorld`` directly, batched over many runs; this wrapper is
for the rest of the ecosystem and runs one robot.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .grid import ACTION_NAMES, GridWorld
from .maze import parse_maze

from .registration import GRID_ID as ENV_ID  # noqa: E402


class GridMazeEnv(gym.Env):
    """One robot in a maze; the episode (the report's trial) ends on entering G."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, maze: str | None = None, p: float = 1.0, goal_reward: float = 1.0,
                 bump_reward: float = 0.0, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        self.world = GridWorld(parse_maze(maze) if maze is not None else None, p=p,
                               goal_reward=goal_reward, bump_reward=bump_reward)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(self.world.n_states)
        self.action_space = spaces.Discrete(self.world.n_actions)
        self._state = self.world.start_state

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)  # seeds self.np_random, the generator every step draws from
        self._state = int(self.world.start_state)
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be one of 0-3 ({', '.join(ACTION_NAMES)}), got {action!r}")
        next_state, reward, terminated = self.world.step(
            np.arange(1), np.array([self._state]), np.array([int(action)]), self.np_random)
        self._state = int(next_state[0])
        return self._state, float(reward[0]), bool(terminated[0]), False, {}

    def render(self):
        if self.render_mode != "ansi":
            return None
        rows = [list(line) for line in self.world.maze.to_text().splitlines()]
        r, c = self.world.maze.cell(self._state)
        rows[r][c] = "R"
        return "\n".join("".join(row) for row in rows) + "\n"

