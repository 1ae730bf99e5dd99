"""The Dyna loop: the report's algorithm (§1, steps 1-6), written once for every agent.

    1. For each real experience, do N hypothetical experiences.
    2. Pick a state: the current state (real) or a random state (hypothetical).
    3. Choose an action from Q-hat(x, .) by a Boltzmann distribution.
    4. Do the action: the world (real) or the world model (hypothetical) gives x', r.
    5. Update Q-hat by eq. (1).
    6. Go to step 1.

``run_dyna`` is that loop. What it runs on is plugged in as three parts:

* ``world``   -- ``reset(n) -> states``; ``step(states, actions, rng) -> (x', r, terminated)``;
  a world with state of its own per lane (the robot) sets ``stateful = True`` and is
  also told which lanes: ``reset(n, lanes=...)``, ``step(..., lanes=...)``
* ``model``   -- the world model: ``observe(lanes, x, a, r, x')`` learns from a real
  experience; ``sample_starts(lanes, n, rng) -> (x, a or None)`` gives hypothetical start
  states (step 2); ``predict(lanes, x, a, rng) -> (r, x', known)`` answers (step 4);
  ``rewards_all_zero(lanes)`` says whether it has seen any reward yet; optionally
  ``end_trial(lanes)``, called when those lanes' trials end (the network model of §4
  learns there from the trial's stored experience).
* ``learner`` -- the value function and its policy: ``act(lanes, x) -> a`` (step 3),
  ``update(lanes, x, a, r, x', mask=None, hypothetical=False)`` (step 5),
  ``is_zero(lanes)``, ``n_lanes``. Eq. (1) treats real and hypothetical experience alike
  (the report's learners ignore ``hypothetical``); MBPO's learner keeps them apart.

Hypothetical experience is one step long in the report. MBPO branches k-step rollouts
from real states (``rollout_length``): each step continues from the state the model
predicted, while the model trusts its answer (``known``) and the world's known
termination function, ``world.is_terminal(x)``, says the branch has not reached the goal.
The states the parts exchange may carry more axes than the lane axis (MBPO: a batch of
branches per lane, and a state vector); the loop only indexes the lane axis.

A *lane* is one independent run. Every part holds its state for ``n_lanes`` runs and is
called on an array of lane indices, so 30 seeds of an experiment cost about what one
does: numpy does the per-lane work, Python does the loop once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


PLANNING_SCHEDULES = ("every_step", "after_trial")


@dataclass
class DynaResult:
    """What a run of the loop measured, per lane and trial (a trial ends at the goal)."""

    steps_per_trial: np.ndarray  # int, (n_lanes, n_trials): real steps of each trial
    truncated: np.ndarray  # bool, (n_lanes, n_trials): trial stopped at max_steps_per_trial
    real_updates: int  # eq. (1) updates from real experience, all lanes together
    hypothetical_updates: int  # eq. (1) updates from hypothetical experience


def run_dyna(world, model, learner, *, n_trials: int, n_hypothetical, rng: np.random.Generator,
             max_steps_per_trial: int | None = None,
             progress: Callable[[int, int], None] | None = None,
             skip_idle_planning: bool = True, planning: str = "every_step",
             rollout_length: int = 1) -> DynaResult:
    """Run every lane for ``n_trials`` trials of the Dyna loop.

    Parameters
    ----------
    n_hypothetical:
        N of report step 1, one int for all lanes or one per lane (so N = 0, 5 and 50
        can share one batch).
    max_steps_per_trial:
        Stop a trial after this many real steps (recorded in ``truncated``). None: never.
    progress:
        Called now and then with (trials finished, trials in all), over all lanes.
    skip_idle_planning:
        Skip the hypothetical experiences of a lane while they provably change nothing:
        its Q-hat is still all 0 and its model has seen no nonzero reward, so every
        target r + gamma max Q is 0 and eq. (1) leaves Q-hat at 0. Such lanes take their
        real steps ahead of the others (lanes are independent, so only speed changes).
    planning:
        When the hypothetical experiences happen. "every_step": N after every real one
        (report §1, step 1). "after_trial": N in a planning phase when a trial ends, after
        the model's ``end_trial`` (report §4: the trial ends at the goal, the network is
        trained on the stored tuples, "then the planning routine is executed"). Lanes
        that finish a trial wait for the others, so the phase runs for all in one batch.
    rollout_length:
        Steps of each hypothetical experience (1 in the report; k in MBPO). Rollouts
        longer than 1 need ``world.is_terminal`` and a model that samples only states.
    """
    if planning not in PLANNING_SCHEDULES:
        raise ValueError(f"planning must be one of {PLANNING_SCHEDULES}, got {planning!r}")
    if n_trials < 1:
        raise ValueError(f"n_trials must be at least 1, got {n_trials}")
    n_lanes = learner.n_lanes
    n_hyp = np.broadcast_to(np.asarray(n_hypothetical, dtype=np.intp), (n_lanes,)).copy()
    if (n_hyp < 0).any():
        raise ValueError("n_hypothetical must be >= 0")
    if max_steps_per_trial is not None and max_steps_per_trial < 1:
        raise ValueError(f"max_steps_per_trial must be at least 1, got {max_steps_per_trial}")
    if rollout_length < 1:
        raise ValueError(f"rollout_length must be at least 1, got {rollout_length}")
    max_steps = np.iinfo(np.intp).max if max_steps_per_trial is None else max_steps_per_trial

    # Lanes are visited in order of decreasing N, so the lanes still planning at
    # hypothetical step k are always a prefix of the lane array (a cheap slice).
    order = np.argsort(-n_hyp, kind="stable")
    all_lanes = np.arange(n_lanes)
    stateful = getattr(world, "stateful", False)
    state = world.reset(n_lanes, lanes=all_lanes) if stateful else world.reset(n_lanes)
    trial = np.zeros(n_lanes, dtype=np.intp)
    steps = np.zeros(n_lanes, dtype=np.intp)
    steps_per_trial = np.zeros((n_lanes, n_trials), dtype=np.intp)
    truncated = np.zeros((n_lanes, n_trials), dtype=bool)
    owes_planning = np.zeros(n_lanes, dtype=bool)  # a real step's N hypothetical ones are due
    idle = (learner.is_zero(all_lanes) & model.rewards_all_zero(all_lanes)
            if skip_idle_planning else np.zeros(n_lanes, dtype=bool))
    counts = {"real": 0, "hypothetical": 0}
    end_trial = getattr(model, "end_trial", lambda lanes: None)
    between_trials = np.zeros(n_lanes, dtype=bool)  # "after_trial": a trial's aftermath is due

    def hypothetical_experiences(lanes):
        """Steps 2-5 with the world model, N[lane] times for each lane in ``lanes``."""
        n_per_lane = n_hyp[lanes]
        n = int(n_per_lane.max(initial=0))
        if n == 0:
            return
        # how many lanes (a prefix, see `order`) still plan at hypothetical step k
        n_planning = (n_per_lane[None, :] > np.arange(n)[:, None]).sum(axis=1)
        x, a = model.sample_starts(lanes, n, rng)  # step 2: random states
        if a is None:
            for k, m in enumerate(n_planning):
                sub, x_k, going = lanes[:m], x[k, :m], None
                for depth in range(rollout_length):  # 1 step in the report, k in MBPO
                    a_k = learner.act(sub, x_k)  # step 3: Boltzmann (or other) choice
                    r_k, x_next_k, known_k = model.predict(sub, x_k, a_k, rng)  # step 4
                    valid = known_k if going is None else known_k & going
                    learner.update(sub, x_k, a_k, r_k, x_next_k,  # step 5, eq. (1)
                                   mask=None if valid.all() else valid, hypothetical=True)
                    if depth + 1 < rollout_length:  # the branch goes on from x'
                        going = valid & ~world.is_terminal(x_next_k)
                        if not going.any():
                            break
                        x_k = x_next_k
        else:
            if rollout_length > 1:
                raise ValueError("a model whose starts fix the action gives one-step experiences")
            # The start fixed the action too, and the model does not change while planning,
            # so all N answers can be asked for at once (step 4); the updates (step 5) still
            # happen one after another, each seeing the Q-hat the previous one left.
            r, x_next, known = model.predict(lanes, x, a, rng)
            learner.update_sequence(lanes, x, a, r, x_next, n_planning, known)
        counts["hypothetical"] += int(n_planning.sum())

    def real_experience(lanes):
        """Steps 2-5 with the world, once for each lane in ``lanes``."""
        x = state[lanes]  # step 2: the current state
        a = learner.act(lanes, x)  # step 3
        # step 4: the world answers
        x_next, r, terminated = (world.step(x, a, rng, lanes=lanes) if stateful
                                 else world.step(x, a, rng))
        learner.update(lanes, x, a, r, x_next)  # step 5, eq. (1)
        model.observe(lanes, x, a, r, x_next)  # the world model learns by trial and error
        counts["real"] += len(lanes)
        steps[lanes] += 1
        ended = terminated | (steps[lanes] >= max_steps)
        if ended.any():  # the trial ends at the goal: record it, start the next from S
            done = lanes[ended]
            steps_per_trial[done, trial[done]] = steps[done]
            truncated[done, trial[done]] = ~terminated[ended]
            trial[done] += 1
            steps[done] = 0
            x_next = x_next.copy()
            x_next[ended] = (world.reset(int(ended.sum()), lanes=done) if stateful
                             else world.reset(int(ended.sum())))
            if planning == "after_trial":
                between_trials[done] = True  # learning and planning once all have arrived
            else:
                end_trial(done)
            if progress is not None:
                progress(int(trial.sum()), n_lanes * n_trials)
        state[lanes] = x_next
        owes_planning[lanes] = planning == "every_step"

    while True:
        lanes = order[(trial[order] < n_trials) & ~between_trials[order]]
        if len(lanes) == 0:
            due = order[between_trials[order]]
            if len(due) == 0:
                break
            # "after_trial": lanes that finished a trial wait until every lane has, then
            # all learn from their trial and plan together, one batch (lanes are
            # independent, so only speed changes): the report's §4 phase between trials
            end_trial(due)
            hypothetical_experiences(due)
            between_trials[due] = False
            continue
        if idle.any():
            still = lanes[idle[lanes]]
            idle[still] = learner.is_zero(still) & model.rewards_all_zero(still)
        moving = lanes
        if idle[lanes].any():
            # idle lanes run ahead; the others wait (their results cannot depend on it)
            moving = lanes[idle[lanes]]
        due = moving[owes_planning[moving] & ~idle[moving]]
        hypothetical_experiences(due)  # step 1: N hypothetical experiences per real one
        owes_planning[moving] = False
        real_experience(moving)
    # the hypothetical experiences owed by each lane's very last real step
    hypothetical_experiences(order[owes_planning[order] & ~idle[order]])
    return DynaResult(steps_per_trial, truncated, counts["real"], counts["hypothetical"])
