"""The robot: the report's maze as a continuous world simulated with pymunk (report §6,
"Model more complex problems, such as robotic tasks").

One text map, two worlds: each cell of the map becomes a unit square, obstacles become
static boxes, the border four static walls; the robot is a disc of radius 0.3 moving in
the plane without gravity; the goal is the G cell. Coordinates are in cells, x to the
right (the column) and y down (the row), so a cell (row, col) spans
[col, col + 1] x [row, row + 1], as in the grid world and in an image.

Action: a commanded velocity in [-1, 1]^2, scaled to ``top_speed`` cells per control
step. It is realised by a pivot joint from a kinematic control body, whose velocity is
set, to the robot's dynamic body, with a bounded force: the physics engine, not the
command, decides where the robot goes, so no sustained push moves it through a wall
(setting the robot's own velocity could tunnel).

Stochasticity like the grid world: with probability 1 - P the command is turned by 90,
180 or 270 degrees (uniformly; ``GridWorld.applied_actions`` for the grid's version), and
optional Gaussian noise is added to it; every draw comes from the world's seeded
generator. ``reset`` rebuilds the space: pymunk keeps solver state (contact caches,
sleeping) that a body moved by hand would carry over, which breaks repeatability.

This file is the world only; the Gymnasium environments and the pixel observation are
built on it elsewhere.
"""

from __future__ import annotations

import functools

import math

import numpy as np
import pymunk

from .validation import choice, integer, number, probability
from .maze import Maze, cell_distances, check_maze, continuous_distances, parse_maze

RADIUS = 0.3  # the robot's radius, in cells
WALL = 0.5  # thickness of the border walls, outside the maze (thick: no tunnelling)
SHAPINGS = (False, True, "cell", "smooth")
FIELDS_CACHED = 4  # maps whose distance fields are kept (a 200 x 200 map's: 20 MB)


@functools.lru_cache(maxsize=FIELDS_CACHED)
def smooth_distance_field(map_text: str, resolution: int = 8) -> np.ndarray:
    """``maze.continuous_distances`` to G of the map ``map_text`` (``Maze.to_text()``),
    computed once per map and resolution: read-only, shared by every world on that map.
    It is a pure function of the map, so a cached field is the field (it took 35 s to
    build a 200 x 200 map's, at every evaluation)."""
    maze = parse_maze(map_text)
    field = continuous_distances(maze, maze.goal, resolution)
    field.flags.writeable = False
    return field


@functools.lru_cache(maxsize=FIELDS_CACHED)
def cell_distance_field(map_text: str) -> np.ndarray:
    """``maze.cell_distances`` to G of the map, cached and read-only as the smooth one."""
    maze = parse_maze(map_text)
    field = cell_distances(maze, maze.goal)
    field.flags.writeable = False
    return field


def check_seed(seed):
    """A world's ``seed``: None, an integer >= 0, or a numpy SeedSequence / Generator."""
    if isinstance(seed, (np.random.SeedSequence, np.random.Generator, np.random.BitGenerator)):
        return seed
    return integer("seed", seed, minimum=0, none_ok=True)


def check_action(action) -> np.ndarray:
    """A command as 2 finite floats (vx, vy); else ``ValueError`` saying what is wrong.
    A NaN would otherwise reach the physics and fail far away, as a NaN position."""
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"the action must be 2 numbers (vx, vy) in [-1, 1], got {action!r}") from None
    if a.size != 2:
        raise ValueError(f"the action must be 2 numbers (vx, vy) in [-1, 1], got shape {a.shape}: {action!r}")
    a = a.reshape(2)
    if not np.isfinite(a).all():
        raise ValueError(f"the action is not finite: {a.tolist()}; a command must be 2 finite "
                         "numbers in [-1, 1] (a policy that outputs NaN or inf has diverged)")
    return a


class RobotMaze:
    """The continuous maze world: ``reset() -> state``, ``step(action) -> (state, reward,
    terminated, info)``.

    Parameters
    ----------
    maze:
        The layout (the report's Fig. 2 maze by default), shared with the grid world.
    p:
        Probability that the commanded action is applied as given (otherwise turned).
    action_noise:
        Standard deviation of Gaussian noise added to the command (in [-1, 1] units).
    top_speed:
        Cells per control step at a full command.
    goal_reward, bump_reward:
        +1 on reaching G (ending the episode); ``bump_reward`` (negative) on each step
        the robot pushes into a wall or an obstacle, the grid world's bump.
    shaping:
        Add potential-based shaping (Ng, Harada & Russell 1999), gamma * phi(s') - phi(s),
        with phi minus the maze (geodesic) distance to G. ``True`` or ``"cell"``: the
        distance of the robot's cell, a step function of the position (a reward only
        when a cell border is crossed). ``"smooth"``: the distance from the robot's exact
        position (``maze.continuous_distances``, interpolated), so every step towards G
        pays in proportion to the progress -- a reward a smooth world model can learn.
    gamma:
        The discount the shaping uses.
    substeps:
        Physics steps per control step.
    """

    def __init__(self, maze: Maze | None = None, *, p: float = 1.0, action_noise: float = 0.0,
                 top_speed: float = 0.5, goal_reward: float = 1.0, bump_reward: float = -0.1,
                 shaping: bool | str = False, gamma: float = 0.99, substeps: int = 5,
                 seed: int | None = None):
        # every number is checked for finiteness too: NaN passes a plain range test
        # (each comparison with it is False) and would come back as NaN rewards
        self.p = probability("P", p)
        self.action_noise = number("action_noise", action_noise, low=0.0)
        self.top_speed = number("top_speed", top_speed, low=0.0, high=1.0, low_open=True,
                                what="must be a finite number in (0, 1] cells per step")
        self.goal_reward = number("goal_reward", goal_reward)
        self.bump_reward = number("bump_reward", bump_reward)
        self.shaping = choice("shaping", shaping, SHAPINGS)
        self.shaping = "cell" if self.shaping is True else self.shaping
        self.gamma = number("gamma", gamma, low=0.0, high=1.0)
        self.substeps = integer("substeps", substeps, minimum=1)
        self.maze = check_maze(maze)
        self.n_rows, self.n_cols = self.maze.shape
        self.rng = np.random.default_rng(check_seed(seed))
        # geodesic distance to G of every cell, for shaping (inf: obstacle); both fields
        # are computed once per map and shared read-only (the smooth one costs seconds on
        # a large map, and the evaluation builds a fresh world every time)
        text = self.maze.to_text()
        self._distance = cell_distance_field(text)
        self._fine = smooth_distance_field(text) if self.shaping == "smooth" else None
        self.space = None
        self.reset()

    # -- building the space ------------------------------------------------------------
    def _build(self, position) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = 0.01  # allowed overlap, in cells
        space.iterations = 30  # solver iterations: a corner push overlaps < 0.04 cells
        static = space.static_body
        w, h = float(self.n_cols), float(self.n_rows)
        boxes = [((-WALL, -WALL), (w + WALL, 0.0)), ((-WALL, h), (w + WALL, h + WALL)),
                 ((-WALL, 0.0), (0.0, h)), ((w, 0.0), (w + WALL, h))]
        rows, cols = np.nonzero(self.maze.obstacles)
        boxes += [((c, r), (c + 1.0, r + 1.0)) for r, c in zip(rows, cols)]
        for (x0, y0), (x1, y1) in boxes:
            shape = pymunk.Poly(static, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            shape.friction = 0.0
            space.add(shape)
        body = pymunk.Body(1.0, pymunk.moment_for_circle(1.0, 0.0, RADIUS))
        body.position = tuple(position)
        disc = pymunk.Circle(body, RADIUS)
        disc.friction = 0.0
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        drive = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
        drive.max_bias = 0.0  # the joint matches velocities; it does not drag positions
        drive.max_force = 10.0  # a bounded push: walls win (full speed within 2 steps)
        space.add(body, disc, control, drive)
        self.space, self.body, self.control = space, body, control

    # -- the world's interface ------------------------------------------------------------
    def reset(self, seed: int | None = None, cell: tuple[int, int] | None = None) -> np.ndarray:
        """Start at the centre of S (or of ``cell``) with zero velocity, in a freshly
        built space."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        row, col = self.maze.start if cell is None else cell
        if self.maze.obstacles[row, col]:
            raise ValueError(f"cell {(row, col)} is an obstacle")
        self._build((col + 0.5, row + 0.5))
        self.steps = 0
        return self.state()

    def place(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        """Put the robot at (x, y) with velocity (vx, vy) in the space as it is (no
        rebuild: fast, for using the simulator itself as a world model; the solver's
        warm-start caches of the previous contact are kept, a small inexactness).

        ``x`` in [0, n_cols] and ``y`` in [0, n_rows] (cells: the maze's walls bound it),
        every value finite, else ``ValueError`` naming the argument: a NaN would otherwise
        fail inside the simulator's integer conversion, and a point outside the walls
        would put the robot where no wall can stop it."""
        x, y, vx, vy = float(x), float(y), float(vx), float(vy)
        for name, value in (("x", x), ("y", y), ("vx", vx), ("vy", vy)):
            if not math.isfinite(value):
                raise ValueError(f"place: {name} must be a finite number, got {value}")
        if not (0.0 <= x <= self.n_cols and 0.0 <= y <= self.n_rows):
            raise ValueError(f"place: (x, y) = ({x:g}, {y:g}) is outside the maze, whose "
                             f"inside is x in [0, {self.n_cols}], y in [0, {self.n_rows}] (cells)")
        self.body.position = (x, y)
        self.body.velocity = (vx, vy)
        self.control.position = self.body.position
        self.control.velocity = self.body.velocity

    def state(self) -> np.ndarray:
        """Position (x, y) in cells and velocity in cells per control step (a control step
        lasts one time unit)."""
        x, y = self.body.position
        vx, vy = self.body.velocity
        return np.array([x, y, vx, vy], dtype=float)

    def cell(self) -> tuple[int, int]:
        """(row, col) of the cell under the robot's centre."""
        x, y = self.body.position
        return (min(max(int(np.floor(y)), 0), self.n_rows - 1),
                min(max(int(np.floor(x)), 0), self.n_cols - 1))

    def potential(self) -> float:
        """Minus the maze distance (in cells) to G: from the robot's cell, or ("smooth")
        from its position, interpolated bilinearly between the fine grid's points."""
        if self._fine is None:
            return -float(self._distance[self.cell()])
        x, y = self.body.position
        res = self._fine.shape[0] // self.n_rows
        fy, fx = y * res - 0.5, x * res - 0.5
        i0 = int(np.clip(np.floor(fy), 0, self._fine.shape[0] - 2))
        j0 = int(np.clip(np.floor(fx), 0, self._fine.shape[1] - 2))
        wy, wx = np.clip(fy - i0, 0, 1), np.clip(fx - j0, 0, 1)
        patch = self._fine[i0:i0 + 2, j0:j0 + 2]
        weights = np.array([[(1 - wy) * (1 - wx), (1 - wy) * wx], [wy * (1 - wx), wy * wx]])
        finite = np.isfinite(patch)  # next to an obstacle: only the free points count
        return -float((weights * np.where(finite, patch, 0)).sum() / (weights * finite).sum())

    def applied(self, action) -> np.ndarray:
        """The command the world applies: turned with probability 1 - P, plus noise."""
        a = np.clip(check_action(action), -1.0, 1.0)
        if self.p < 1.0 and self.rng.random() >= self.p:
            quarter = self.rng.integers(1, 4)  # 90, 180 or 270 degrees
            angle = quarter * np.pi / 2
            c, s = np.cos(angle), np.sin(angle)
            a = np.array([c * a[0] - s * a[1], s * a[0] + c * a[1]])
        if self.action_noise > 0:
            a = a + self.rng.normal(0.0, self.action_noise, 2)
        return np.clip(a, -1.0, 1.0)

    def step(self, action):
        """One control step: returns ``(state, reward, terminated, info)``."""
        command = self.applied(action)
        before = np.array(self.body.position)
        phi = self.potential()
        # one control step lasts 1 time unit: velocity in cells per unit = cells per step
        self.control.velocity = tuple(command * self.top_speed)
        dt = 1.0 / self.substeps
        for _ in range(self.substeps):
            self.space.step(dt)
        moved = np.array(self.body.position) - before
        wanted = command * self.top_speed
        # a bump: the robot pushed, and the world took away more than half of the push
        push = float(np.linalg.norm(wanted))
        bumped = push > 0.05 * self.top_speed and float(moved @ wanted) < 0.5 * push ** 2
        self.steps += 1
        reached = self.cell() == self.maze.goal
        reward = self.goal_reward if reached else (self.bump_reward if bumped else 0.0)
        if self.shaping:
            phi_next = 0.0 if reached else self.potential()
            reward += self.gamma * phi_next - phi
        return self.state(), reward, reached, {"bumped": bumped, "is_success": reached}
