"""Playing a robot policy's evaluation trials: the one place that steps the env for an
evaluation (``driver.evaluate``) and for the replay of a finished run
(``analysis.failures``).

A trial starts where the protocol says (``starts``: reset options, e.g. the spread start
cells, or None), with its own noise seed, and runs until the env ends it or
``config.max_episode_steps``. Each trial gives its return, its success (NaN where the env
does not say) and its steps; with ``details`` (the robot maze only) also what
``robot.trial_record`` records beyond them: where and how it ended and what the learner's
critic said at its start and end. Those readings are taken here, mid-trial and during
training (the driver's evaluations), so they stay in the robot layer; their analysis is in
``analysis.collapse`` and ``analysis.failures``.

What a policy must do, and its optional capabilities (a critic, side-by-side play), are
declared by ``robot.parts.EvaluatedPolicy``. Trials are played one by one, or, for a
policy with ``side_by_side`` (MPC, whose every action is a search), side by side: one batched call for every unfinished trial per step.
Either way each trial is its own env reset with its own seed, so both give the same
trials.
"""

from __future__ import annotations

import numpy as np

from .parts import EvaluatedPolicy
from .trial_record import TrialDetails


def play_one_by_one(learner: EvaluatedPolicy, config, episode_seeds, starts, *, sampled: bool = False,
                    details: bool = False) -> list[dict]:
    """Each trial in turn, with the policy's mean action or (``sampled``) actions drawn
    from it as in training (which draws from the learner's generator)."""
    env = config.make_env()
    record = TrialDetails(learner, config, env.unwrapped.world) if details else None
    trials = []
    for episode_seed, start in zip(episode_seeds, starts):
        obs, _ = env.reset(seed=episode_seed, options=start)
        learner.new_trial()  # no state carried from another trial
        if record is not None:
            record.begin(obs, start)
        total, ended, t, success = 0.0, False, 0, float("nan")
        action, reward = np.zeros(2), 0.0
        while not ended and t < config.max_episode_steps:
            action = (learner.act(np.arange(1), obs[None])[0] if sampled
                      else learner.mean_action(obs[None])[0])
            if record is not None:
                record.acting()
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            t += 1
            ended = terminated or truncated
            if "is_success" in info:
                success = float(info["is_success"])
            if record is not None:
                record.stepped(reward, info)
        trial = {"return": total, "success": success, "steps": t}
        if record is not None:
            trial.update(record.end(obs, action, reward))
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
