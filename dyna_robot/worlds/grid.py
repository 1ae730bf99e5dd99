"""The grid world of report §3: a robot moving UP, DOWN, RIGHT or LEFT in a maze.

The world is a finite automaton (report §4.1): from each state an action either moves the
robot one cell or, at an edge or an obstacle, leaves it where it is. All methods work on
arrays of states, one entry per independent run ("lane"), so that many runs of the same
experiment advance together in one numpy call.
"""

from __future__ import annotations

import numpy as np

from ..loop_parts import World
from .validation import number, probability
from .maze import Maze, check_maze

# report §3: "The robot can move UP, DOWN, RIGHT, or LEFT" -- in that order.
UP, DOWN, RIGHT, LEFT = 0, 1, 2, 3
ACTION_NAMES = ("UP", "DOWN", "RIGHT", "LEFT")
N_ACTIONS = 4
MOVES = np.array([(-1, 0), (1, 0), (0, 1), (0, -1)])  # (d_row, d_col) of each action


class GridWorld(World):
    """The maze as a world: ``step(states, actions)`` gives next states and rewards.

    Parameters
    ----------
    maze:
        The layout; the report's Fig. 2 maze by default.
    p:
        Probability that the chosen action is the one applied (report §4.3, "the world
        applies it with probability P"). ``p = 1`` is the deterministic world.
    goal_reward:
        Reward on entering G (report §3: r = 1). The trial ends there.
    bump_reward:
        Reward for moving into a wall or an obstacle. 0 in §3; the report uses a negative
        reward from §4.1 on ("a negative reward was given when the robot moved into an
        obstacle or into a wall").
    """

    n_actions = N_ACTIONS

    def __init__(self, maze: Maze | None = None, p: float = 1.0,
                 goal_reward: float = 1.0, bump_reward: float = 0.0):
        # a NaN here would pass a plain range test (every comparison with NaN is False)
        # and turn up later as NaN rewards
        self.p = probability("P", p)
        self.goal_reward = number("goal_reward", goal_reward)
        self.bump_reward = number("bump_reward", bump_reward)
        self.maze = check_maze(maze)
        self.n_states = self.maze.n_states
        self.start_state = self.maze.start_state
        self.goal_state = self.maze.goal_state
        self.next_state, self.bumps = self._transition_table()
        # reward[s, a]: +goal_reward on entering G, bump_reward when blocked, else 0
        self.reward = np.where(self.next_state == self.goal_state, self.goal_reward,
                               np.where(self.bumps, self.bump_reward, 0.0))

    def _transition_table(self) -> tuple[np.ndarray, np.ndarray]:
        n_rows, n_cols = self.maze.shape
        rows, cols = np.divmod(np.arange(self.n_states), n_cols)
        next_rows = rows[:, None] + MOVES[None, :, 0]
        next_cols = cols[:, None] + MOVES[None, :, 1]
        inside = (next_rows >= 0) & (next_rows < n_rows) & (next_cols >= 0) & (next_cols < n_cols)
        free = np.zeros_like(inside)
        free[inside] = ~self.maze.obstacles[next_rows[inside], next_cols[inside]]
        # an edge or an obstacle leaves the robot in place
        stay = np.repeat(np.arange(self.n_states)[:, None], N_ACTIONS, axis=1)
        next_state = np.where(free, next_rows * n_cols + next_cols, stay)
        return next_state, ~free

    @property
    def free_states(self) -> np.ndarray:
        """States the robot can occupy (not obstacles)."""
        return np.flatnonzero(~self.maze.obstacles.ravel())

    @property
    def nonterminal_states(self) -> np.ndarray:
        """Free states other than G: where an action can be taken."""
        free = self.free_states
        return free[free != self.goal_state]

    def applied_actions(self, actions: np.ndarray, rng: np.random.Generator,
                        p=None) -> np.ndarray:
        """The actions the world really applies (report §4.3); ``p``: the probability of
        each entry (default: the world's P).

        DEVIATION: the report applies the chosen action "with probability P" and does not
        say what happens otherwise; its example ("try to go up, and actually go down")
        implies a different action. We apply one of the *other three* actions, uniformly,
        so ``p`` is exactly the probability that the chosen action happens.
        """
        actions = np.asarray(actions)
        p = self.p if p is None else p
        if np.all(p >= 1.0):
            return actions
        slip = rng.random(actions.shape) >= p
        other = (actions + rng.integers(1, N_ACTIONS, size=actions.shape)) % N_ACTIONS
        return np.where(slip, other, actions)

    def step(self, lanes, states, actions, rng: np.random.Generator):
        """One move for each lane: returns ``(next_states, rewards, terminated)``. The grid
        has no state of its own: the move depends on ``states`` only, not on ``lanes``.
        An action outside 0-3 (UP, DOWN, RIGHT, LEFT; -1 included) or a state outside the
        grid raises ``ValueError``."""
        return self._moves(states, actions, self.applied_actions(actions, rng))

    def _moves(self, states, actions, applied):
        """The moves of ``applied`` from ``states``, the chosen ``actions`` checked first.

        ``ravel_multi_index`` refuses an index outside the table, a negative one included
        (plain indexing would read action -1 as LEFT) and a fractional one, and its flat
        index makes the two look-ups 1-D: checked, the step is faster than the unchecked
        2-D look-ups it replaces (1.8 against 2.5 us for 30 lanes), so the batched loops
        that call it are not slowed."""
        flat = self._flat(states, actions)
        if applied is not actions:  # slipped actions (P < 1): in range by construction
            flat = self._flat(states, applied)
        next_states = self.next_state.take(flat)
        return next_states, self.reward.take(flat), next_states == self.goal_state

    def _flat(self, states, actions) -> np.ndarray:
        try:
            return np.ravel_multi_index((states, actions), self.next_state.shape)
        except (TypeError, ValueError):
            raise self._refusal(states, actions) from None

    def _refusal(self, states, actions) -> ValueError:
        a, s = np.asarray(actions), np.asarray(states)
        if a.dtype.kind not in "iu" or a.size and (a.min() < 0 or a.max() >= N_ACTIONS):
            return ValueError(f"actions must be integers 0-3 ({', '.join(ACTION_NAMES)}), "
                              f"got {a.tolist()!r}")
        return ValueError(f"states must be integers 0..{self.n_states - 1} (cells of the maze), "
                          f"got {s.tolist()!r}")

    def reset(self, lanes) -> np.ndarray:
        """The start state of each lane (every trial starts at S)."""
        return np.full(len(lanes), self.start_state, dtype=np.intp)


class GridWorldPerLane(GridWorld):
    """The grid world with a P of its own for each lane: runs that compare P values
    (Fig. 4.10) advance as lanes of one batch, so the loop's per-step work is paid once
    for all of them rather than once per P. Lane ``l`` moves exactly as in
    ``GridWorld(p=p_per_lane[l])``; ``p`` is the array of the lanes' P."""

    def __init__(self, p_per_lane, maze: Maze | None = None, goal_reward: float = 1.0,
                 bump_reward: float = 0.0):
        p_per_lane = np.array([probability("P", p)
                               for p in np.asarray(p_per_lane, dtype=float).ravel()])
        if len(p_per_lane) == 0:
            raise ValueError("need the P of at least one lane")
        super().__init__(maze, p=float(p_per_lane.min()), goal_reward=goal_reward,
                         bump_reward=bump_reward)
        self.p = p_per_lane

    def step(self, lanes, states, actions, rng: np.random.Generator):
        """One move for each lane, each with its lane's P."""
        return self._moves(states, actions, self.applied_actions(actions, rng, self.p[lanes]))
