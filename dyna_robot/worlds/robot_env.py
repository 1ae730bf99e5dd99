"""The robot world as Gymnasium environments, with state or pixel observations.

* ``observation="state"``: position (x / n_cols, y / n_rows, in [0, 1]) and velocity (in
  units of the top speed, clipped to [-2, 2]), float32.
* ``observation="pixels"``: a top-down RGB image, ``size`` high and ``width`` wide (square,
  64 x 64, by default), uint8, drawn by a small numpy rasterizer with anti-aliased edges,
  so that sub-pixel motion changes the image; no display and no pygame are needed. A
  frame whose aspect is the maze's (48 x 32 for the 6 x 9 maze) has no border bands.

``render_mode="rgb_array"`` returns a larger picture for people. Registered ids:
``DynaRobot/Robot-v0`` (state), ``DynaRobot/RobotPixels-v0`` (pixels), and their random
variants ``DynaRobot/RobotRandom-v0`` / ``DynaRobot/RobotPixelsRandom-v0`` (P = 0.8, action
noise 0.1); the robot experiments' world, ``DynaRobot/RobotMaze-Shaped-v0`` (the trials
start at S) and ``DynaRobot/RobotMaze-Train-v0`` (random starts, as the experiments train;
``worlds.registration`` lists the 20 cells they evaluate from). ``gymnasium.make`` adds a ``TimeLimit`` of 200 steps: the step limit truncates,
it never terminates. ``info`` carries ``is_success`` and ``bumps`` (so far this episode).

Where a trial starts: at the centre of S (``start="fixed"``, the report's), or of a cell
drawn uniformly at each reset from those that are neither obstacles nor G
(``start="random"``); ``reset(options={"cell": (row, col)})`` starts at that cell's
centre whatever ``start`` says. Every start has zero velocity.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .validation import choice, integer, number
from .maze import Maze, check_start_cell, dyna_maze, parse_maze, start_cells
from .registration import MAX_EPISODE_STEPS  # noqa: F401  (the ids' trial length)
from .robot import RADIUS, RobotMaze

OBSERVATIONS = ("state", "pixels")
STARTS = ("fixed", "random")
FREE, OBSTACLE, GOAL, ROBOT = (235, 235, 235), (60, 60, 60), (120, 200, 120), (30, 90, 200)
# the robot's colours: "blue" (ROBOT, the default) or "red", saturated and far from the
# maze's greys and green in every channel but one
ROBOT_COLOURS = {"blue": ROBOT, "red": (230, 20, 20)}


class Rasterizer:
    """Draws the maze and the robot into an RGB image (uint8) ``size`` pixels high and
    ``width`` wide (None: ``size``, a square).

    The maze is scaled to fit (square pixels) and centred; where the frame's aspect is not
    the maze's, the bands beside it are drawn as wall. The background (walls, obstacles,
    goal) is drawn once with exact area coverage per pixel, the robot each frame as a disc
    of ``robot_colour`` whose edge pixels are blended by their covered fraction.
    """

    def __init__(self, maze: Maze, size: int, min_robot_pixels: float = 0.0,
                 width: int | None = None, robot_colour: tuple = ROBOT):
        self.size = self.height = int(size)
        self.width = self.height if width is None else int(width)
        self.min_robot_pixels = float(min_robot_pixels)
        self.robot_colour = np.asarray(robot_colour, dtype=float)
        n_rows, n_cols = maze.shape
        self.scale = min(self.width / n_cols, self.height / n_rows)
        self.offset = ((self.width - n_cols * self.scale) / 2, (self.height - n_rows * self.scale) / 2)
        # the share of each pixel that is wall or obstacle, and goal: the boxes do not
        # overlap, so their coverages add up exactly (blending box by box would leave
        # light seams between neighbouring obstacle cells)
        inside = self._coverage((0, 0, n_cols, n_rows))
        blocked = 1.0 - inside
        for row, col in zip(*np.nonzero(maze.obstacles)):
            blocked += self._coverage((col, row, col + 1, row + 1))
        g_row, g_col = maze.goal
        goal = self._coverage((g_col, g_row, g_col + 1, g_row + 1))
        free = np.clip(1.0 - blocked - goal, 0.0, 1.0)
        self.background = (free[:, :, None] * np.asarray(FREE, dtype=float)
                           + blocked[:, :, None] * np.asarray(OBSTACLE, dtype=float)
                           + goal[:, :, None] * np.asarray(GOAL, dtype=float))
        self._centres_x, self._centres_y = np.arange(self.width) + 0.5, np.arange(self.height) + 0.5

    def _to_pixels(self, x, y):
        return self.offset[0] + x * self.scale, self.offset[1] + y * self.scale

    def _coverage(self, box) -> np.ndarray:
        """The share of each pixel that a box (in cells) covers: (height, width)."""
        x0, y0 = self._to_pixels(box[0], box[1])
        x1, y1 = self._to_pixels(box[2], box[3])
        edges_x, edges_y = np.arange(self.width), np.arange(self.height)
        cover_x = np.clip(np.minimum(edges_x + 1, x1) - np.maximum(edges_x, x0), 0, 1)
        cover_y = np.clip(np.minimum(edges_y + 1, y1) - np.maximum(edges_y, y0), 0, 1)
        return cover_y[:, None] * cover_x[None, :]

    def draw(self, x: float, y: float) -> np.ndarray:
        """The frame with the robot's centre at (x, y), in cells."""
        image = self.background.copy()
        cx, cy = self._to_pixels(x, y)
        # DEVIATION: a small image may draw the robot larger than it is (at least
        # ``min_robot_pixels`` across), so that it covers whole pixels; collisions do not change
        r = max(RADIUS * self.scale, self.min_robot_pixels / 2)
        lo_x, hi_x = max(int(cx - r - 1), 0), min(int(cx + r + 2), self.width)
        lo_y, hi_y = max(int(cy - r - 1), 0), min(int(cy + r + 2), self.height)
        px, py = self._centres_x[lo_x:hi_x], self._centres_y[lo_y:hi_y]
        distance = np.hypot(px[None, :] - cx, py[:, None] - cy)
        alpha = np.clip(r + 0.5 - distance, 0.0, 1.0)[:, :, None]  # edge pixels partly covered
        patch = image[lo_y:hi_y, lo_x:hi_x]
        image[lo_y:hi_y, lo_x:hi_x] = (1 - alpha) * patch + alpha * self.robot_colour
        return np.rint(image).astype(np.uint8)


class RobotMazeEnv(gym.Env):
    """The continuous maze (``robot.RobotMaze``) as a Gymnasium environment.

    Parameters: ``observation`` ("state" or "pixels"), ``size`` (pixel observation's
    height), ``width`` (its width; None: ``size``, a square), ``min_robot_pixels`` (the
    robot is drawn at least this wide; 0: its true size), ``robot_colour`` ("blue" or
    "red", ``ROBOT_COLOURS``),
    ``render_mode`` (None or "rgb_array"), ``maze_map`` (a text map; the report's Fig. 2
    maze by default), ``start`` ("fixed": S; "random": a uniformly drawn cell that is
    neither an obstacle nor G, at each reset), and the world's ``p``, ``action_noise``,
    ``top_speed``, ``bump_reward``, ``shaping``, ``gamma``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, observation: str = "state", size: int = 64, render_mode: str | None = None,
                 maze_map: str | None = None, render_size: int = 256,
                 min_robot_pixels: float = 0.0, start: str = "fixed", width: int | None = None,
                 robot_colour: str = "blue", **world_kwargs):
        observation = choice("observation", observation, OBSERVATIONS)
        self.start = choice("start", start, STARTS)
        size = integer("size", size, minimum=8)  # pixels
        width = size if width is None else integer("width", width, minimum=8)
        robot_colour = choice("robot_colour", robot_colour, tuple(ROBOT_COLOURS))
        render_size = integer("render_size", render_size, minimum=8)
        render_mode = choice("render_mode", render_mode, (None, "rgb_array"))
        min_robot_pixels = number("min_robot_pixels", min_robot_pixels, low=0.0)
        maze = parse_maze(maze_map) if maze_map is not None else dyna_maze()
        self.world = RobotMaze(maze, **world_kwargs)
        self.start_cells = start_cells(maze)  # where start="random" draws from
        self.observation_kind, self.render_mode = observation, render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        if observation == "state":
            self.observation_space = spaces.Box(
                np.array([0, 0, -2, -2], dtype=np.float32), np.array([1, 1, 2, 2], dtype=np.float32))
        else:
            self.observation_space = spaces.Box(0, 255, shape=(size, width, 3), dtype=np.uint8)
        self._raster = (Rasterizer(maze, size, min_robot_pixels, width, ROBOT_COLOURS[robot_colour])
                        if observation == "pixels" else None)
        self._render_raster = Rasterizer(maze, render_size) if render_mode else None
        self.bumps = 0

    def observation(self):
        x, y, vx, vy = self.world.state()
        if self._raster is not None:
            return self._raster.draw(x, y)
        n_rows, n_cols = self.world.maze.shape
        speed = self.world.top_speed
        return np.clip(np.array([x / n_cols, y / n_rows, vx / speed, vy / speed]),
                       self.observation_space.low, self.observation_space.high).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a trial; ``options={"cell": (row, col)}`` starts it at that cell (not an
        obstacle, not G, inside the maze; else ``ValueError``)."""
        super().reset(seed=seed)
        options = {} if options is None else options
        unknown = set(options) - {"cell"}
        if unknown:  # a misspelt option would otherwise start the trial somewhere else
            raise ValueError(f"unknown reset options {sorted(unknown)}; the robot maze knows 'cell'")
        # the world draws from the environment's seeded generator (gymnasium's np_random)
        self.world.rng = self.np_random
        if "cell" in options:
            cell = check_start_cell(self.world.maze, options["cell"])
        elif self.start == "random":
            # drawn before the trial's noise, from the same seeded generator; "fixed" draws
            # nothing, so its trials are the draws they always were
            cell = self.start_cells[int(self.np_random.integers(len(self.start_cells)))]
        else:
            cell = None  # S
        self.world.reset(cell=cell)
        self.bumps = 0
        return self.observation(), {"is_success": False, "bumps": 0}

    def step(self, action):
        _, reward, terminated, info = self.world.step(action)
        self.bumps += int(info["bumped"])
        return (self.observation(), float(reward), bool(terminated), False,
                {"is_success": bool(info["is_success"]), "bumps": self.bumps})

    def background_image(self) -> np.ndarray:
        """The pixel observation's maze without the robot (uint8; pixel observations only)."""
        if self._raster is None:
            raise ValueError("background_image needs observation='pixels'")
        return np.rint(self._raster.background).astype(np.uint8)

    @property
    def render_raster(self) -> Rasterizer | None:
        """The rasterizer of ``render()`` (None without a render mode): its background,
        scale and offset map maze cells to rendered pixels."""
        return self._render_raster

    def render(self):
        if self._render_raster is None:
            return None
        x, y, _, _ = self.world.state()
        return self._render_raster.draw(x, y)


def maze_world(env) -> RobotMaze | None:
    """The robot maze's world (its pymunk simulation) inside ``env``, wrapped or not; None
    for any other task (a Gymnasium one), whose env has no such world."""
    inner = env.unwrapped
    return inner.world if isinstance(inner, RobotMazeEnv) else None
