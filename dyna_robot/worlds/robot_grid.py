"""The continuous robot seen as the grid world: a discretizing wrapper, so that the
lookup-table Dyna-Q of report §3 can drive the pymunk robot (the first rung of "the same
Dyna loop, scaled up").

The state is the cell under the robot's centre; UP, DOWN, RIGHT and LEFT are velocity
commands held until the robot reaches the centre of the next cell, or is blocked (it
bumped and made no progress), or a few control steps have passed. DEVIATION (our
choice): the held command steers for the next centre in proportion to the distance, so
the robot arrives slowly, keeps to the line of centres and does not overshoot.

``RobotGridWorld`` follows the grid world's interface (``reset``, ``step``, ``n_states``,
``start_state``, ...), with one robot per lane: the Dyna loop tells it which lanes it is
stepping, as it tells every world.
"""

from __future__ import annotations

import numpy as np

from ..loop_parts import World
from .validation import integer
from .grid import MOVES, N_ACTIONS, GridWorld
from .maze import Maze, check_maze
from .robot import RobotMaze

MAX_CONTROL_STEPS = 8  # per grid move
ARRIVED = 0.1  # cells from the next centre that count as arrived
GAIN = 2.0  # command per cell of distance to the next centre


class RobotGridWorld(World):
    """``n_lanes`` robots, each driven cell by cell; rewards as in the grid world."""

    n_actions = N_ACTIONS

    def __init__(self, n_lanes: int, maze: Maze | None = None, *, seed: int = 0,
                 goal_reward: float = 1.0, bump_reward: float = 0.0, **robot_kwargs):
        n_lanes = integer("n_lanes", n_lanes, minimum=1)
        seed = integer("seed", seed, minimum=0)
        self.maze = check_maze(maze)
        # the grid world of the same map: its tables describe the intended moves (for
        # evaluating greedy paths) and its numbering of states is shared; it checks the rewards
        self.grid = GridWorld(self.maze, goal_reward=goal_reward, bump_reward=bump_reward)
        self.goal_reward, self.bump_reward = self.grid.goal_reward, self.grid.bump_reward
        seeds = np.random.SeedSequence(seed).spawn(n_lanes)
        self.robots = [RobotMaze(self.maze, goal_reward=goal_reward, bump_reward=bump_reward,
                                 seed=np.random.default_rng(s), **robot_kwargs) for s in seeds]
        self.p = self.robots[0].p  # checked by the robot
        self.control_steps = np.zeros(n_lanes, dtype=np.int64)  # cost in robot steps

    # the grid world's description of the maze
    n_states = property(lambda self: self.grid.n_states)
    start_state = property(lambda self: self.grid.start_state)
    goal_state = property(lambda self: self.grid.goal_state)
    next_state = property(lambda self: self.grid.next_state)
    reward = property(lambda self: self.grid.reward)
    free_states = property(lambda self: self.grid.free_states)
    nonterminal_states = property(lambda self: self.grid.nonterminal_states)

    def _state(self, robot) -> int:
        row, col = robot.cell()
        return row * self.maze.shape[1] + col

    def reset(self, lanes) -> np.ndarray:
        lanes = np.asarray(lanes)
        for lane in lanes:
            self.robots[lane].reset()
        return np.full(len(lanes), self.start_state, dtype=np.intp)

    def _move(self, robot, action: int):
        """Hold one grid action; returns (bumped, reached G).

        The command steers for the centre of the next cell (proportionally, so the robot
        slows down as it arrives and does not overshoot into the cell beyond).
        """
        d_row, d_col = MOVES[action]
        row, col = robot.cell()
        target = np.array([col + d_col + 0.5, row + d_row + 0.5])  # (x, y)
        for _ in range(MAX_CONTROL_STEPS):
            offset = target - np.array(robot.body.position)
            if np.hypot(*offset) < ARRIVED:
                break
            _, _, reached, info = robot.step(np.clip(GAIN * offset, -1.0, 1.0))
            if reached:
                return info["bumped"], True
            if info["bumped"]:  # blocked: a wall or an obstacle
                return True, False
        return False, False

    def step(self, lanes, states, actions, rng=None):
        """One grid move per lane: ``(next_states, rewards, terminated)``."""
        lanes = np.asarray(lanes)
        next_states = np.empty(len(lanes), dtype=np.intp)
        rewards = np.zeros(len(lanes))
        terminated = np.zeros(len(lanes), dtype=bool)
        for i, (lane, action) in enumerate(zip(lanes, np.asarray(actions))):
            robot = self.robots[lane]
            before = robot.steps
            bumped, reached = self._move(robot, int(action))
            self.control_steps[lane] += robot.steps - before
            next_states[i] = self.goal_state if reached else self._state(robot)
            terminated[i] = reached
            rewards[i] = self.goal_reward if reached else (self.bump_reward if bumped else 0.0)
        return next_states, rewards, terminated
