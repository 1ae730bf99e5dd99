"""Playing a robot policy's evaluation trials: the one place that steps the env for an
evaluation (``driver.evaluate``) and for the replay of a finished run
(``analysis.failures``).

A trial starts where the protocol says (``starts``: reset options, e.g. the spread start
cells, or None), with its own noise seed, and runs until the env ends it or
``config.max_episode_steps``. Each trial gives its return, its success (NaN where the env
does not say) and its steps; with ``details`` also where and how it ended (the robot maze
only, whose world has cells and counts bumps):

* ``end_cell`` and ``end_distance`` (its maze distance to G, cells), ``end_position``
  (x, y in cells), ``end_speed``, ``end_action`` and ``end_push`` (the last action and
  its size), ``bumped_at_end`` (the share of the last
  ``LAST_STEPS`` steps that bumped);
* for a learner with a critic (SAC's ``action_value``), ``start_q`` and ``end_q``: the critic's Q(s, a)
  where the trial started (with the mean action) and where it ended, and
  ``staying_return``: what staying at the end is worth (its last reward, forever);
* ``end_best_return``: the most any trial from the end can still return (``best_return``),
  the bound a critic's Q there should not exceed;
* ``discounted_return``: the trial's return discounted by ``config.gamma`` (what a critic
  at its start estimates, up to the tail a trial cut at ``max_episode_steps`` leaves out),
  and for a learner with a state-value critic (Dreamer's ``state_value``) ``start_value``,
  its V of the trial's first state: the critic's error on real experience.

What a policy must do, and its optional capabilities (a critic, side-by-side play), are
declared by ``robot.parts.EvaluatedPolicy``. Trials are played one by one, or, for a
policy with ``side_by_side`` (MPC, whose every action is a search), side by side: one batched call for every unfinished trial per step.
Either way each trial is its own env reset with its own seed, so both give the same
trials.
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


def play_one_by_one(learner: EvaluatedPolicy, config, episode_seeds, starts, *, sampled: bool = False,
                    details: bool = False) -> list[dict]:
    """Each trial in turn, with the policy's mean action or (``sampled``) actions drawn
    from it as in training (which draws from the learner's generator)."""
    env = config.make_env()
    world = env.unwrapped.world if details else None
    to_goal = cell_distances(world.maze, world.maze.goal) if details else None
    trials = []
    for episode_seed, start in zip(episode_seeds, starts):
        obs, _ = env.reset(seed=episode_seed, options=start)
        learner.new_trial()  # no state carried from another trial
        start_q = learner.action_value(obs) if details else None  # with the mean action
        total, ended, t, success = 0.0, False, 0, float("nan")
        bumps, so_far, action, reward = [], 0, np.zeros(2), 0.0
        discounted, start_value = 0.0, None
        while not ended and t < config.max_episode_steps:
            action = (learner.act(np.arange(1), obs[None])[0] if sampled
                      else learner.mean_action(obs[None])[0])
            if details and t == 0:
                start_value = learner.state_value()  # of the state the first action came from
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            discounted += config.gamma ** t * float(reward)
            t += 1
            ended = terminated or truncated
            if "is_success" in info:
                success = float(info["is_success"])
            if details:
                bumps.append(info["bumps"] > so_far)  # the env counts the episode's bumps
                so_far = info["bumps"]
        trial = {"return": total, "success": success, "steps": t}
        if details:
            trial.update(
                start=list(start["cell"]) if start and "cell" in start else None,
                end_cell=list(world.cell()), end_distance=float(to_goal[world.cell()]),
                end_position=[float(v) for v in world.state()[:2]],  # (x, y) in cells
                end_speed=float(np.hypot(*world.state()[2:])), end_push=float(np.hypot(*action)),
                end_action=[float(v) for v in action],  # its direction too: into which wall
                bumped_at_end=float(np.mean(bumps[-LAST_STEPS:])) if bumps else 0.0,
                start_q=start_q, end_q=learner.action_value(obs, action),
                staying_return=float(reward) / (1.0 - config.gamma),
                start_value=start_value, discounted_return=discounted,
                end_best_return=best_return(world))
        trials.append(trial)
    env.close()
    return trials


def play_side_by_side(learner: EvaluatedPolicy, config, episode_seeds, starts) -> list[dict]:
    """As ``play_one_by_one`` with the mean action, every unfinished trial's action from
    one call of ``learner.mean_action(obs, trials=...)`` per step."""
    envs = [config.make_env() for _ in episode_seeds]
    obs = [env.reset(seed=s, options=start)[0] for env, s, start in zip(envs, episode_seeds, starts)]
    n = len(envs)
    learner.new_trials(n)  # one fresh search per trial, nothing carried from another
    trials = [{"return": 0.0, "success": float("nan"), "steps": 0} for _ in range(n)]
    running = [i for i in range(n) if config.max_episode_steps > 0]
    while running:
        actions = learner.mean_action(np.stack([obs[i] for i in running]), trials=running)
        still = []
        for i, action in zip(running, actions):
            obs[i], reward, terminated, truncated, info = envs[i].step(action)
            trials[i]["return"] += float(reward)
            trials[i]["steps"] += 1
            if "is_success" in info:
                trials[i]["success"] = float(info["is_success"])
            if not (terminated or truncated) and trials[i]["steps"] < config.max_episode_steps:
                still.append(i)
        running = still
    for env in envs:
        env.close()
    return trials
