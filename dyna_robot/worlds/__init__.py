"""Worlds the robot acts in: the grid maze of report Fig. 2 (and, later, a pymunk robot)."""

from .grid import ACTION_NAMES, DOWN, LEFT, N_ACTIONS, RIGHT, UP, GridWorld
from .maze import (DYNA_MAZE, Maze, dyna_maze, parse_maze, shortest_path,
                   shortest_path_length)

__all__ = ["ACTION_NAMES", "DOWN", "LEFT", "N_ACTIONS", "RIGHT", "UP", "GridWorld",
           "DYNA_MAZE", "Maze", "dyna_maze", "parse_maze", "shortest_path",
           "shortest_path_length"]
