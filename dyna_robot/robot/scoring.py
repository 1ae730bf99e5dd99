"""Scoring any policy the way the robot experiments score their own: ``evaluate``.

The robot evaluation protocol (``evaluation_protocol.ROBOT_PROTOCOL``): an evaluation is 20
trials with the deterministic action, trial i starting at the centre of
``evaluation_cells()[i]`` -- ``worlds.maze.spread_cells(maze, 20)``, the same 20 cells for
every agent and seed -- with zero velocity, each with its own noise seed (the
"evaluation" stream of a run's seed, ``robot.driver.STREAMS``). A trial ends when the
robot reaches G (success, ``info["is_success"]``), or after ``max_episode_steps`` (200)
steps (no success); the score is the share of trials that succeeded, beside the mean
return and the mean steps. The world is the one every robot experiment trains in, the
registered ``DynaRobot/RobotMaze-Train-v0`` (``worlds.registration``); its
``reset(options={"cell": (row, col)})`` starts a trial at that cell.

``evaluate`` plays the trials through the package's own evaluation
(``robot.driver.evaluate``, ``robot.trials``), the code that writes every run's
``eval_success``: for a policy of ours (``robot.policy.Policy``) with its learner
itself (an MPC's trials side by side, as its runs do), for any other object with SB3's
``predict(obs, state=None, episode_start=None, deterministic=False) -> (action, state)``
through that method, one observation batch of one row per step, the state carried within
a trial and dropped between trials.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..seeding import integer_seeds, spawn_streams
from ..worlds.maze import check_maze, parse_maze, spread_cells
from .config import RobotRunConfig
from .driver import STREAMS
from .driver import evaluate as evaluate_learner
from .parts import EvaluatedPolicy
from .evaluation_protocol import ROBOT_PROTOCOL

EPISODES = ROBOT_PROTOCOL["eval_episodes"]  # 20


def evaluation_cells(n: int = EPISODES, maze_map: str | None = None) -> list[tuple[int, int]]:
    """The (row, col) cells the protocol's ``n`` evaluation trials start from, in order:
    ``spread_cells`` of the maze (the report's Fig. 2 maze by default)."""
    maze = check_maze(parse_maze(maze_map) if maze_map is not None else None)
    return [tuple(int(v) for v in cell) for cell in spread_cells(maze, n)]


def episode_seeds(seed: int, n: int = EPISODES) -> list[int]:
    """The noise seeds of the ``n`` evaluation trials of a run with seed ``seed``: the same
    at every evaluation of that run."""
    return integer_seeds(spawn_streams(int(seed), STREAMS)["evaluation"], n)


class _Predicting(EvaluatedPolicy):
    """An object with SB3's ``predict`` as the driver's evaluation asks for a learner:
    ``mean_action`` of a batch, ``new_trial`` where a trial starts."""

    def __init__(self, policy):
        self.policy, self.state, self.starting = policy, None, True

    def new_trial(self) -> None:
        self.state, self.starting = None, True

    def mean_action(self, obs: np.ndarray) -> np.ndarray:
        action, self.state = self.policy.predict(obs, state=self.state,
                                                 episode_start=np.array([self.starting]),
                                                 deterministic=True)
        self.starting = False
        return np.asarray(action, dtype=np.float64).reshape(len(obs), -1)


def protocol_config(config=None, episodes: int = EPISODES):
    """The settings an evaluation runs under: ``config`` (a run's; the robot maze's
    defaults, ``RobotRunConfig()``, when None) with the protocol's starts and
    ``episodes`` trials (a Gymnasium task keeps its own starts)."""
    config = RobotRunConfig() if config is None else config
    if config.env_id is not None:
        return dataclasses.replace(config, eval_episodes=episodes)
    return dataclasses.replace(config, **{**ROBOT_PROTOCOL, "eval_episodes": episodes})


def evaluate(policy, *, episodes: int = EPISODES, seed: int | None = None, config=None) -> dict:
    """Score ``policy`` (ours, or any object with SB3's ``predict``) as the robot
    experiments score their runs: ``episodes`` trials from the spread cells, deterministic
    actions. ``seed``: whose evaluation noise (default: a policy of ours its own run's
    seed, so the score is its run's last ``eval_success``; another policy seed 0).
    ``config``: the world's settings (default: a policy of ours its run's, another the
    experiments' world, ``DynaRobot/RobotMaze-Train-v0``).

    Returns ``success`` (the share of trials that reached G, in [0, 1]; NaN on a task
    that reports none), ``return`` and ``steps`` (means over trials), ``episodes``,
    ``seed`` and ``cells`` (the start cells, in order)."""
    from .policy import Policy  # (its checkpoint loading imports torch: only when scoring)

    ours = isinstance(policy, Policy)
    if seed is None:
        # DEVIATION (our choice, the report scores no outside policy): a policy that is no
        # run of ours meets the evaluation noise of a run with seed 0, the same for every
        # such policy, so two of them are scored on the same trials
        seed = policy.seed if ours else 0
    if config is None and ours:
        config = policy.config
    settings = protocol_config(config, episodes)
    learner = policy.learner if ours else _Predicting(policy)
    scored = evaluate_learner(learner, settings, episode_seeds(seed, episodes))
    cells = (evaluation_cells(episodes, settings.maze_map) if settings.env_id is None else None)
    return {"success": scored["eval_success"], "return": scored["eval_return"],
            "steps": scored["eval_steps"], "episodes": episodes, "seed": int(seed),
            "cells": cells}
