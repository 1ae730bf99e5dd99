"""Measuring what was learned: the length of the greedy path from S to G."""

from __future__ import annotations

import numpy as np


def greedy_path_lengths(world, greedy_actions: np.ndarray, max_len: int | None = None) -> np.ndarray:
    """Steps from S to G following ``greedy_actions[lane, state]`` in the deterministic world.

    Returns a float array, one entry per lane; ``inf`` where the greedy path loops or
    has not reached G after ``max_len`` steps (default: the number of states, the longest
    loop-free path).
    """
    greedy_actions = np.atleast_2d(greedy_actions)
    n_lanes = greedy_actions.shape[0]
    max_len = world.n_states if max_len is None else max_len
    state = np.full(n_lanes, world.start_state)
    length = np.full(n_lanes, np.inf)
    lanes = np.arange(n_lanes)
    for step in range(1, max_len + 1):
        # the path the policy means: the deterministic moves, whatever the world's P
        state = world.next_state[state, greedy_actions[lanes, state]]
        arrived = (state == world.goal_state) & np.isinf(length)
        length[arrived] = step
        if not np.isinf(length).any():
            break
    return length


def random_walk_lengths(world, n_walks: int, rng: np.random.Generator,
                        max_len: int = 1_000_000) -> np.ndarray:
    """Steps a uniform random walk from S takes to reach G, for ``n_walks`` walks.

    The baseline for "the first trial is a random walk": with Q-hat all zero the
    Boltzmann choice is uniform, so trial 1 should take this long on average.
    """
    state = world.reset(np.arange(n_walks))
    length = np.zeros(n_walks, dtype=np.intp)
    walking = np.arange(n_walks)
    for _ in range(max_len):
        actions = rng.integers(0, world.n_actions, size=len(walking))
        state[walking], _, arrived = world.step(walking, state[walking], actions, rng)
        length[walking] += 1
        walking = walking[~arrived]
        if len(walking) == 0:
            break
    return length


def rank(values) -> np.ndarray:
    """Ranks 0..n-1 of ``values``; tied values share the mean of their ranks."""
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(len(values))
    for v in np.unique(values):
        tied = values == v
        ranks[tied] = ranks[tied].mean()
    return ranks


def spearman(a, b) -> float:
    """Spearman's rank correlation of two equal-length samples (ties: average ranks)."""
    ra, rb = rank(a), rank(b)
    if ra.std() == 0 or rb.std() == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def optimal_q(world, gamma: float, sweeps: int = 500, p: float = 1.0) -> np.ndarray:
    """Q* by value iteration: (states, actions), Q*(G, .) = 0. ``p``: the probability that
    the chosen action is applied (otherwise one of the other three, uniformly, as in
    ``GridWorld.applied_actions``); 1, the deterministic world."""
    if not 0.0 < p <= 1.0:
        raise ValueError(f"p must be in (0, 1], got {p}")
    n = world.n_actions
    applied = np.full((n, n), (1.0 - p) / (n - 1))  # applied[a, b]: chose a, b happens
    np.fill_diagonal(applied, p)
    q = np.zeros((world.n_states, n))
    terminal = np.zeros(world.n_states, dtype=bool)
    terminal[world.goal_state] = True
    for _ in range(sweeps):
        v = np.where(terminal, 0.0, q.max(axis=1))
        outcome = world.reward + gamma * v[world.next_state]  # (states, applied action)
        q = outcome if p == 1.0 else outcome @ applied.T
        q[terminal] = 0.0
    return q
