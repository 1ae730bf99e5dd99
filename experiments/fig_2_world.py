"""Report Fig. 2: "Simple world for a navigation problem" (reprinted from Sutton 1990).

A 6 x 9 grid; the robot starts at S and must reach the goal G, moving UP, DOWN, RIGHT or
LEFT around the obstacles. The map is read from ``dyna_robot.worlds.maze.DYNA_MAZE``,
the same text every experiment uses, and a shortest path (breadth-first search) is drawn.

Claim checked: the maze is Sutton's Dyna maze, whose shortest path from S to G is 14 steps
(Sutton & Barto, Fig. 8.2).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.worlds import dyna_maze, shortest_path


def run(args) -> dict:
    maze = dyna_maze()
    path = shortest_path(maze)
    obstacles = [list(map(int, rc)) for rc in np.argwhere(maze.obstacles)]
    return {
        "config": {"map": maze.to_text()},
        "series": {"shape": list(maze.shape), "start": list(maze.start), "goal": list(maze.goal),
                   "obstacles": obstacles, "shortest_path": [list(c) for c in path]},
        "claims": [the_world_is_suttons_maze(maze, path, obstacles)],
    }


def plot(record: dict, path):
    from matplotlib.patches import Rectangle

    from dyna_robot.infra.plotting import save, subplots

    s = record["series"]
    n_rows, n_cols = s["shape"]
    fig, axes = subplots(width=5.2, height=3.8)
    ax = axes[0, 0]
    ax.grid(False)
    for r in range(n_rows):
        for c in range(n_cols):
            blocked = [r, c] in s["obstacles"]
            ax.add_patch(Rectangle((c, n_rows - 1 - r), 1, 1, facecolor="0.25" if blocked else "white",
                                   edgecolor="0.6", lw=0.8))
    for (label, (r, c)) in (("S", s["start"]), ("G", s["goal"])):
        ax.text(c + 0.5, n_rows - 1 - r + 0.5, label, ha="center", va="center", fontsize=16,
                weight="bold")
    xs = [c + 0.5 for r, c in s["shortest_path"]]
    ys = [n_rows - 1 - r + 0.5 for r, c in s["shortest_path"]]
    ax.plot(xs, ys, color="#1f77b4", lw=2, alpha=0.6,
            label=f"a shortest path ({len(xs) - 1} steps)")
    ax.set_xlim(0, n_cols)
    ax.set_ylim(0, n_rows)
    ax.set_aspect("equal")
    ax.set_xticks(np.arange(n_cols) + 0.5, [str(c) for c in range(n_cols)])
    ax.set_yticks(np.arange(n_rows) + 0.5, [str(r) for r in reversed(range(n_rows))])
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    ax.set_title("Fig. 2: the robot's world (actions UP, DOWN, RIGHT, LEFT)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=1)
    save(fig, path)


# -- the claim, with its rule ---------------------------------------------------------------

# report, Fig. 2's caption: "Simple world for a navigation problem. Reprinted from [1]"
# (Sutton 1990), and §3: "The robot can move UP, DOWN, RIGHT, or LEFT, within the confines
# of the world shown in figure 2". The facts are deterministic (the map is read from
# worlds.maze), so the shortest path is an exact measure: n = 1, its own interval.
SUTTON_MAZE = Rule(Test(
    "the shortest path is {steps} steps, the grid {shape[0]} x {shape[1]}, S at {start}, G at "
    "{goal} and the obstacles are {obstacles}",
    lambda m, steps, shape, start, goal, obstacles: m["steps"]["value"] == steps and m["shape"] == shape
    and m["start"] == start and m["goal"] == goal and sorted(m["obstacles"]) == sorted(obstacles),
    steps=14, shape=(6, 9), start=(2, 0), goal=(0, 8),
    obstacles=[[1, 2], [2, 2], [3, 2], [0, 7], [1, 7], [2, 7], [4, 5]]))


def the_world_is_suttons_maze(maze, path, obstacles) -> dict:
    """The world is Sutton's 6 x 9 Dyna maze."""
    return claim_by_rule(
        "The world of Fig. 2 is Sutton's 6 x 9 Dyna maze, 14 steps from S to G.",
        SUTTON_MAZE, {"steps": intervals.exact(len(path) - 1, unit="steps", why="breadth-first search of the map"),
                      "shape": maze.shape, "start": maze.start,
                      "goal": maze.goal, "obstacles": obstacles},
        f"{maze.shape[0]} x {maze.shape[1]} grid, S at {maze.start}, G at {maze.goal}, "
        f"{len(obstacles)} obstacles, breadth-first shortest path {len(path) - 1} steps")


EXPERIMENT = Experiment(
    name="fig_2_world", report_figure="Fig. 2",
    title="The 6 x 9 maze the robot navigates", run=run, plot=plot, minutes=0.02,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
