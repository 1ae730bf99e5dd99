"""The report's policy printouts (Fig. 4.11, the §5 final screen): for each free cell the
probability, in percent, of the best action and its letter.

    *   41D  57R 100D *   91D ...

Letters U, D, R, L are UP, DOWN, RIGHT, LEFT. Where the report's maps show "*" we show
"*" for a cell whose Q-hat values are all equal (no best action yet: never visited, or
never changed); obstacles are "##" and the goal "G" (DEVIATION: the report's printouts
do not say what "*" marks; its text marks obstacles with X on the maze above the map).
"""

from __future__ import annotations

import numpy as np

LETTERS = "UDRL"  # the order of worlds.grid.ACTION_NAMES


def best_actions(q: np.ndarray, policy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a Q-hat table (states, actions): the best action of each state, the policy's
    probability of it, and whether the state has a best action at all."""
    q = np.asarray(q, dtype=float)
    best = q.argmax(axis=-1)
    probability = np.take_along_axis(policy.probabilities(q), best[..., None], -1)[..., 0]
    decided = q.max(axis=-1) > q.min(axis=-1)
    return best, probability, decided


def policy_map_text(world, q: np.ndarray, policy) -> str:
    """One lane's policy as the report prints it, one line per row of the maze."""
    best, probability, decided = best_actions(q, policy)
    n_rows, n_cols = world.maze.shape
    lines = []
    for row in range(n_rows):
        cells = []
        for col in range(n_cols):
            s = row * n_cols + col
            if world.maze.obstacles[row, col]:
                cells.append("##")
            elif s == world.goal_state:
                cells.append("G")
            elif not decided[s]:
                cells.append("*")
            else:
                cells.append(f"{100 * probability[s]:.0f}{LETTERS[best[s]]}")
        lines.append(" ".join(f"{c:>5s}" for c in cells))
    return "\n".join(lines)


def draw_policy_map(ax, world, q: np.ndarray, policy, title: str = ""):
    """The same map as a picture: obstacles dark, an arrow and the percentage per cell."""
    from matplotlib.patches import Rectangle  # only figures need matplotlib

    best, probability, decided = best_actions(q, policy)
    n_rows, n_cols = world.maze.shape
    ax.imshow(world.maze.obstacles, cmap="Greys", vmin=0, vmax=1.6)
    arrows = {0: (0, -0.3), 1: (0, 0.3), 2: (0.3, 0), 3: (-0.3, 0)}
    for row in range(n_rows):
        for col in range(n_cols):
            s = row * n_cols + col
            if world.maze.obstacles[row, col]:
                continue
            if s == world.goal_state:
                ax.text(col, row, "G", ha="center", va="center", fontsize=10, weight="bold")
                continue
            if not decided[s]:
                ax.text(col, row, "*", ha="center", va="center", fontsize=9, color="0.4")
                continue
            dx, dy = arrows[int(best[s])]
            ax.arrow(col - dx / 2, row - dy / 2 - 0.12, dx, dy, head_width=0.12, color="#1f77b4",
                     length_includes_head=True)
            ax.text(col, row + 0.3, f"{100 * probability[s]:.0f}{LETTERS[best[s]]}", ha="center",
                    va="center", fontsize=6.5)
    start_row, start_col = divmod(world.start_state, n_cols)
    ax.add_patch(Rectangle((start_col - 0.5, start_row - 0.5), 1, 1, fill=False, ec="#2ca02c",
                           lw=1.5))  # S
    ax.set_xticks([])
    ax.set_yticks([])
    ax.grid(False)
    ax.set_title(title)
