"""Worlds the robot acts in: the grid maze of report Fig. 2 (``maze``, ``grid``, and
``gym_env`` for Gymnasium), the same maze as a continuous pymunk robot (``robot``,
``robot_env`` for Gymnasium, ``robot_grid`` to drive it cell by cell), the Gymnasium
ids that ``import dyna_robot`` registers (``registration``), and the checks that refuse
bad settings of the worlds and the run configurations (``validation``)."""

from .grid import ACTION_NAMES, DOWN, LEFT, N_ACTIONS, RIGHT, UP, GridWorld, GridWorldPerLane
from .maze import (DYNA_MAZE, Maze, dyna_maze, parse_maze, shortest_path,
                   shortest_path_length)

__all__ = ["ACTION_NAMES", "DOWN", "LEFT", "N_ACTIONS", "RIGHT", "UP", "GridWorld", "GridWorldPerLane",
           "DYNA_MAZE", "Maze", "dyna_maze", "parse_maze", "shortest_path",
           "shortest_path_length"]
