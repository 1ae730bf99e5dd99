"""Maze layouts read from small text maps (report Fig. 2).

A map is a block of text, one line per row of the grid::

    S  the robot's start           G  the goal
    #  an obstacle (X also works)  .  a free cell

``DYNA_MAZE`` is the 6 x 9 world of the report's Fig. 2, which is Sutton's Dyna maze
(Sutton 1990; Sutton & Barto, *Reinforcement Learning*, Fig. 8.2). States are numbered
row-major from the top-left corner: ``state = row * n_cols + col``.
"""

from __future__ import annotations

import os
from collections import deque
from dataclasses import dataclass

import numpy as np

from .validation import integer

# report Fig. 2: start S at (2, 0), goal G at (0, 8), seven obstacles; 14 steps S -> G.
DYNA_MAZE = """\
.......#G
..#....#.
S.#....#.
..#......
.....#...
.........
"""

_FREE, _OBSTACLE = ".", "#"
_KNOWN = {".": _FREE, "#": _OBSTACLE, "X": _OBSTACLE, "S": _FREE, "G": _FREE}


@dataclass(frozen=True)
class Maze:
    """A rectangular grid of free cells and obstacles with one start and one goal."""

    obstacles: np.ndarray  # bool, shape (n_rows, n_cols); True where a cell is blocked
    start: tuple[int, int]  # (row, col) of S
    goal: tuple[int, int]  # (row, col) of G

    @property
    def shape(self) -> tuple[int, int]:
        return self.obstacles.shape

    @property
    def n_states(self) -> int:
        return self.obstacles.size

    def state(self, row: int, col: int) -> int:
        """Row-major state index of a cell."""
        return row * self.shape[1] + col

    def cell(self, state: int) -> tuple[int, int]:
        """(row, col) of a state index."""
        return divmod(int(state), self.shape[1])

    @property
    def start_state(self) -> int:
        return self.state(*self.start)

    @property
    def goal_state(self) -> int:
        return self.state(*self.goal)

    def to_text(self) -> str:
        rows = []
        for r in range(self.shape[0]):
            line = ["#" if self.obstacles[r, c] else "." for c in range(self.shape[1])]
            line[self.start[1]] = "S" if r == self.start[0] else line[self.start[1]]
            line[self.goal[1]] = "G" if r == self.goal[0] else line[self.goal[1]]
            rows.append("".join(line))
        return "\n".join(rows) + "\n"


_PATH_ENDINGS = (".txt", ".map", ".maze")


def _looks_like_path(text: str) -> bool:
    """One line with a path separator or a file ending, or the name of a file that exists:
    a file name given where the map's text was meant."""
    text = text.strip()
    if not text or "\n" in text:
        return False
    if "/" in text or "\\" in text or text.lower().endswith(_PATH_ENDINGS):
        return True
    try:
        return os.path.isfile(text)
    except (OSError, ValueError):  # a name the file system cannot hold (e.g. a NUL byte)
        return False


def parse_maze(text: str) -> Maze:
    """Read a maze from a text map (a ``str``, not a file name: to read a file, pass
    ``Path(name).read_text()``); raise ``ValueError`` saying what is wrong with a bad map,
    ``TypeError`` for something that is not text."""
    if not isinstance(text, str):
        if isinstance(text, (bytes, bytearray)):
            how = ("decode it (parse_maze(data.decode())), or read the file as text: "
                   "parse_maze(Path(name).read_text())")
        elif isinstance(text, os.PathLike):
            how = f"read the file first: parse_maze(Path({os.fspath(text)!r}).read_text())"
        else:
            how = "to read a map from a file: parse_maze(Path(name).read_text())"
        raise TypeError(f"a maze map is text (a str, one line per row of S, G, #, X and .), "
                        f"got {type(text).__name__}; {how}")
    lines = [line.strip() for line in text.strip("\n").splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        raise ValueError("maze map is empty")
    width = len(lines[0])
    starts, goals = [], []
    for r, line in enumerate(lines):
        if len(line) != width:
            raise ValueError(
                f"maze map rows are ragged: row {r} has {len(line)} cells, row 0 has {width}"
            )
        for c, ch in enumerate(line):
            if ch not in _KNOWN:
                if _looks_like_path(text):
                    raise ValueError(
                        f"{text.strip()!r} looks like a file path, but a maze map is the map's "
                        f"text; read the file first: parse_maze(Path({text.strip()!r}).read_text())")
                raise ValueError(
                    f"unknown character {ch!r} at row {r}, column {c}; use S, G, #, X or ."
                )
            if ch == "S":
                starts.append((r, c))
            elif ch == "G":
                goals.append((r, c))
    for name, found in (("start S", starts), ("goal G", goals)):
        if len(found) != 1:
            where = ", ".join(map(str, found))
            raise ValueError(
                f"maze map needs exactly one {name}, found {len(found)}"
                + (f" at {where}" if found else "")
            )
    obstacles = np.array([[_KNOWN[ch] == _OBSTACLE for ch in line] for line in lines])
    maze = Maze(obstacles=obstacles, start=starts[0], goal=goals[0])
    if shortest_path_length(maze) is None:
        raise ValueError(f"the goal G at {maze.goal} cannot be reached from the start S at {maze.start}")
    return maze


def shortest_path(maze: Maze) -> list[tuple[int, int]] | None:
    """The cells of one shortest path from S to G (breadth-first search), or None."""
    n_rows, n_cols = maze.shape
    parent = {maze.start: None}
    frontier = deque([maze.start])
    while frontier:
        cell = frontier.popleft()
        if cell == maze.goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1]
        r, c = cell
        for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1)):
            nr, nc = r + dr, c + dc
            if (0 <= nr < n_rows and 0 <= nc < n_cols and not maze.obstacles[nr, nc]
                    and (nr, nc) not in parent):
                parent[(nr, nc)] = cell
                frontier.append((nr, nc))
    return None


def cell_distances(maze: Maze, source: tuple[int, int]) -> np.ndarray:
    """Fewest moves from ``source`` to every cell (the maze, or geodesic, distance), as a
    float array of the maze's shape; ``inf`` for obstacles and unreachable cells."""
    n_rows, n_cols = maze.shape
    dist = np.full(maze.shape, np.inf)
    dist[source] = 0
    frontier = deque([source])
    while frontier:
        r, c = frontier.popleft()
        for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1)):
            nr, nc = r + dr, c + dc
            if (0 <= nr < n_rows and 0 <= nc < n_cols and not maze.obstacles[nr, nc]
                    and np.isinf(dist[nr, nc])):
                dist[nr, nc] = dist[r, c] + 1
                frontier.append((nr, nc))
    return dist


def continuous_distances(maze: Maze, source: tuple[int, int], resolution: int = 8) -> np.ndarray:
    """Maze distance (in cells) to the ``source`` cell from the centres of a fine grid of
    ``resolution`` x ``resolution`` points per cell: Dijkstra over the 8-connected points of
    free cells, the source cell's points at 0. Shape (n_rows * resolution, n_cols *
    resolution); ``inf`` inside obstacles. The 8-connected grid makes it an
    over-estimate of the Euclidean geodesic by at most 8 %."""
    import heapq

    resolution = integer("resolution", resolution, minimum=1)
    fine = np.repeat(np.repeat(~maze.obstacles, resolution, axis=0), resolution, axis=1)
    dist = np.full(fine.shape, np.inf)
    r0, c0 = source
    dist[r0 * resolution:(r0 + 1) * resolution, c0 * resolution:(c0 + 1) * resolution] = 0.0
    heap = [(0.0, int(i), int(j)) for i, j in zip(*np.nonzero(dist == 0))]
    step = 1.0 / resolution
    moves = [(di, dj, step * np.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    rows, cols = fine.shape
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di, dj, cost in moves:
            ni, nj = i + di, j + dj
            # a diagonal move may not cut the corner of a blocked point
            if (0 <= ni < rows and 0 <= nj < cols and fine[ni, nj] and fine[i, nj] and fine[ni, j]
                    and d + cost < dist[ni, nj]):
                dist[ni, nj] = d + cost
                heapq.heappush(heap, (d + cost, ni, nj))
    return dist


def shortest_path_length(maze: Maze) -> int | None:
    """Fewest moves from S to G, or None if G cannot be reached."""
    path = shortest_path(maze)
    return None if path is None else len(path) - 1


def start_cells(maze: Maze) -> list[tuple[int, int]]:
    """The cells a trial may start in: every cell that is neither an obstacle nor G (a
    trial that starts in G would have ended), S among them; row-major order."""
    return [(int(r), int(c)) for r, c in zip(*np.nonzero(~maze.obstacles)) if (r, c) != maze.goal]


def check_start_cell(maze: Maze, cell) -> tuple[int, int]:
    """``cell`` as (row, col) if a trial may start there (``start_cells``); else
    ``ValueError`` saying why (out of the maze, an obstacle, G)."""
    try:
        row, col = cell
    except (TypeError, ValueError):
        raise ValueError(f"a start cell is (row, col), got {cell!r}") from None
    row, col = integer("the start cell's row", row), integer("the start cell's column", col)
    n_rows, n_cols = maze.shape
    if not (0 <= row < n_rows and 0 <= col < n_cols):  # a negative index would wrap round
        raise ValueError(f"start cell {(row, col)} is outside the {n_rows} x {n_cols} maze")
    if maze.obstacles[row, col]:
        raise ValueError(f"start cell {(row, col)} is an obstacle")
    if (row, col) == maze.goal:
        raise ValueError(f"start cell {(row, col)} is the goal G: a trial there would have ended")
    return row, col


def spread_cells(maze: Maze, n: int) -> list[tuple[int, int]]:
    """``n`` distinct start cells spread evenly through ``start_cells`` (row-major): the
    centred systematic sample, cell ``floor((i + 1/2) M / n)`` of the M for i < n.

    DEVIATION (our choice; the report's trials all start at S): a fixed evaluation set
    for ``RobotRunConfig.eval_starts="spread"``. A systematic sample of the cells is a
    sample of the uniform start distribution (``start="random"``) with no draw in it, so
    its success rate estimates the rate over uniform starts, the same set for every agent
    and seed; farthest-point sampling would cover the maze too, but picks corners and dead
    ends first, so its rate would over-weight the hardest starts. ``n = M``: every cell."""
    cells = start_cells(maze)
    n = integer("the number of spread start cells", n, minimum=1)
    if n > len(cells):
        raise ValueError(f"{n} distinct start cells asked for, but the maze has only "
                         f"{len(cells)} cells that are neither obstacles nor G")
    # consecutive picks are M / n >= 1 cells apart, so no cell is picked twice
    return [cells[(2 * i + 1) * len(cells) // (2 * n)] for i in range(n)]


def dyna_maze() -> Maze:
    """The world of report Fig. 2."""
    return parse_maze(DYNA_MAZE)


def check_maze(maze) -> Maze:
    """A world's ``maze`` argument: a ``Maze``, or None for the report's Fig. 2 maze."""
    if maze is None:
        return dyna_maze()
    if not isinstance(maze, Maze):
        hint = "; read a text map with parse_maze(text)" if isinstance(maze, str) else ""
        raise ValueError(f"maze must be a Maze or None (the report's Fig. 2 maze), "
                         f"got {type(maze).__name__}{hint}")
    return maze


def wall_distance(maze, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance (cells) from points to the nearest wall or obstacle face."""
    n_rows, n_cols = maze.shape
    best = np.minimum.reduce([x, y, n_cols - x, n_rows - y])
    for r, c in zip(*np.nonzero(maze.obstacles)):
        dx = np.maximum.reduce([c - x, np.zeros_like(x), x - (c + 1)])
        dy = np.maximum.reduce([r - y, np.zeros_like(y), y - (r + 1)])
        best = np.minimum(best, np.hypot(dx, dy))
    return best
