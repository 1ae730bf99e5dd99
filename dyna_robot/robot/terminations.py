"""Termination functions for hypothetical experience: when does a branch of the world
model end?

A learned model predicts the next state and the reward; whether the episode ends there
is known from the task and given, as in MBPO (its ``static_fns``) and PETS. A wrong answer
is not harmless: a branch that ends too early teaches the learner that a state is final,
one that runs on past the end bootstraps from states the world never reaches. So the
config names the function (``RobotRunConfig.termination``), and a Gymnasium task without
one of these known rules must say "none" on purpose.

Each function takes observations (numpy or torch, any leading shape) and returns a bool
array of the leading shape: True where that state ends the episode.
"""

from __future__ import annotations

import numpy as np

TERMINATIONS = ("auto", "none", "maze_goal", "pole_angle")
POLE_ANGLE_LIMIT = 0.2  # radians: InvertedPendulum-v5 ends when |angle| > 0.2


def _torch_or_numpy(obs):
    import torch  # the planners pass tensors

    if isinstance(obs, torch.Tensor):
        return obs, torch
    return np.asarray(obs), np


def never(obs):
    """Pendulum and every task without terminal states: a branch runs its full length."""
    obs, xp = _torch_or_numpy(obs)
    return xp.zeros(obs.shape[:-1], dtype=bool) if xp is np else xp.zeros(obs.shape[:-1], dtype=xp.bool)


def pole_angle(obs):
    """Gymnasium's InvertedPendulum-v5: observation (cart position, pole angle, velocities);
    the episode ends when the pole leans more than 0.2 rad or a value is not finite."""
    obs, xp = _torch_or_numpy(obs)
    angle = obs[..., 1]
    finite = xp.isfinite(obs).all(-1) if xp is np else xp.isfinite(obs).all(dim=-1)
    return (xp.abs(angle) > POLE_ANGLE_LIMIT) | ~finite


def maze_goal(n_rows: int, n_cols: int, goal: tuple[int, int]):
    """The robot maze: the episode ends when the robot's centre is in G's cell
    (observation: x / columns, y / rows, velocities)."""
    def ended(obs):
        obs, xp = _torch_or_numpy(obs)
        row = xp.floor(obs[..., 1] * n_rows)
        col = xp.floor(obs[..., 0] * n_cols)
        return (row == goal[0]) & (col == goal[1])
    return ended


def termination_for(name: str, env):
    """The termination function ``name`` for ``env`` ("auto": the maze's goal for the
    robot maze; a Gymnasium task must name its rule)."""
    maze = getattr(env.unwrapped, "world", None)
    maze = getattr(maze, "maze", None)
    if name == "auto":
        if maze is None:
            raise ValueError(f"termination='auto' knows only the robot maze; for "
                             f"{env.spec.id if env.spec else env} name the rule: one of "
                             f"{TERMINATIONS[1:]} ('none' where the task never ends early)")
        name = "maze_goal"
    if name == "none":
        return never
    if name == "pole_angle":
        return pole_angle
    if name == "maze_goal":
        if maze is None:
            raise ValueError("termination='maze_goal' needs the robot maze")
        return maze_goal(*maze.shape, maze.goal)
    raise ValueError(f"termination must be one of {TERMINATIONS}, got {name!r}")
