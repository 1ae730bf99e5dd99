"""What an evaluation trial records beyond its return, success and steps (``robot.trials``
with ``details``; the robot maze only, whose world has cells and counts bumps): where and
how it ended, and what the learner's critic said at its start and its end.

* ``start``: the start cell (the protocol's reset option), or None;
* ``end_cell`` and ``end_distance`` (its maze distance to G, cells), ``end_position``
  (x, y in cells), ``end_speed``, ``end_action`` and ``end_push`` (the last action and
  its size), ``bumped_at_end`` (the share of the last ``LAST_STEPS`` steps that bumped);
* for a learner with a critic (SAC's ``action_value``), ``start_q`` and ``end_q``: the
  critic's Q(s, a) where the trial started (with the mean action) and where it ended, and
  ``staying_return``: what staying at the end is worth (its last reward, forever);
* ``end_best_return``: the most any trial from the end can still return (``best_return``),
  the bound a critic's Q there should not exceed;
* ``discounted_return``: the trial's return discounted by ``config.gamma`` (what a critic
  at its start estimates, up to the tail a trial cut at ``max_episode_steps`` leaves out),
  and for a learner with a state-value critic (Dreamer's ``state_value``) ``start_value``,
  its V of the trial's first state: the critic's error on real experience.

These readings live in the robot layer, not with the analysis over runs (``analysis/``,
which the robot layer may not import), because they are read *during* a trial: the critic
is asked where the trial starts and ends, while the learner is the one being trained, at
every evaluation of a run with ``log_trials`` (``driver.evaluate``). What they say about a
fall after success is worked out in ``analysis.collapse`` (over a run's evaluations) and
``analysis.failures`` (where the failed trials end, replayed from a checkpoint).
"""

from __future__ import annotations

import numpy as np

from ..worlds.maze import cell_distances
from .parts import EvaluatedPolicy

LAST_STEPS = 20  # the window of a trial's end in which bumps are counted


def best_return(world) -> float:
    """The most a trial from the robot's position can return: the goal's reward plus what
    the shaping pays on the way, which with undiscounted shaping (``shaping_gamma = 1``,
    every robot run's) telescopes to minus the potential here; bumps only subtract, and
    a discount only lowers it. With discounted shaping this is not a bound (NaN)."""
    if world.shaping and world.gamma != 1.0:
        return float("nan")
    return float(world.goal_reward - (world.potential() if world.shaping else 0.0))


class TrialDetails:
    """The details of the trials one player plays in one env, one trial at a time. The
    player calls ``begin`` after the env's reset and the learner's ``new_trial``,
    ``acting`` once the learner has chosen each action (before the env steps it),
    ``stepped`` after each step, and ``end`` when the trial is over, which gives the
    trial's record (the keys listed in this module's docstring)."""

    def __init__(self, learner: EvaluatedPolicy, config, world):
        self.learner, self.gamma, self.world = learner, config.gamma, world
        self.to_goal = cell_distances(world.maze, world.maze.goal)

    def begin(self, obs, start) -> None:
        """A trial starts at ``obs`` from the reset options ``start``."""
        self.start = start
        self.start_q = self.learner.action_value(obs)  # with the mean action
        self.start_value = None
        self.steps, self.bumps, self.so_far, self.discounted = 0, [], 0, 0.0

    def acting(self) -> None:
        """The learner has chosen the trial's next action; before the first step, its
        state-value critic's V of the state the first action came from."""
        if self.steps == 0:
            self.start_value = self.learner.state_value()

    def stepped(self, reward, info) -> None:
        """The env has stepped: its reward, and its info (the episode's bumps so far)."""
        self.discounted += self.gamma ** self.steps * float(reward)
        self.steps += 1
        self.bumps.append(info["bumps"] > self.so_far)
        self.so_far = info["bumps"]

    def end(self, obs, action, reward) -> dict:
        """The trial is over at ``obs`` after ``action`` paid ``reward`` (a zero action and
        reward where it took no step): its record."""
        start, world = self.start, self.world
        return dict(
            start=list(start["cell"]) if start and "cell" in start else None,
            end_cell=list(world.cell()), end_distance=float(self.to_goal[world.cell()]),
            end_position=[float(v) for v in world.state()[:2]],  # (x, y) in cells
            end_speed=float(np.hypot(*world.state()[2:])), end_push=float(np.hypot(*action)),
            end_action=[float(v) for v in action],  # its direction too: into which wall
            bumped_at_end=float(np.mean(self.bumps[-LAST_STEPS:])) if self.bumps else 0.0,
            start_q=self.start_q, end_q=self.learner.action_value(obs, action),
            staying_return=float(reward) / (1.0 - self.gamma),
            start_value=self.start_value, discounted_return=self.discounted,
            end_best_return=best_return(world))
