"""The Dyna loop: the report's algorithm (§1, steps 1-6), written once for every agent.

    1. For each real experience, do N hypothetical experiences.
    2. Pick a state: the current state (real) or a random state (hypothetical).
    3. Choose an action from Q-hat(x, .) by a Boltzmann distribution.
    4. Do the action: the world (real) or the world model (hypothetical) gives x', r.
    5. Update Q-hat by eq. (1).
    6. Go to step 1.

``run_dyna`` is that loop. What it runs on is plugged in as three parts, whose protocols
``loop_parts`` declares: the ``World`` (step 4, real), the ``WorldModel`` (step 4,
hypothetical; it learns from every real experience) and the ``Learner`` (steps 3 and 5).
Eq. (1) treats real and hypothetical experience alike (the report's learners ignore
``hypothetical``); MBPO's learner keeps them apart.

Where each agent learns, in this function (search for ``LEARNS``):

* the **world model** learns in ``model.observe`` after every real step (table: stores
  the answer; MBPO and MPC: the ensemble refits when a fit is due; Dreamer: one RSSM step
  on a replayed batch when due; the §4 network only writes the tuple to its experience
  file) and in ``model.end_trial`` when a trial ends (the §4 network trains there: each
  new tuple once, the report's final algorithm, or every stored tuple cyclically, its §4
  procedure);
* the **behaviour** learns in ``learner.update`` after every real step (eq. (1); MBPO:
  G SAC updates; MPC: TD(0) on V) and in ``learner.update_rollout`` after every
  hypothetical rollout (eq. (1) per step; MBPO: stores the branch for SAC's batches;
  Dreamer: one actor-critic step on the rollout's lambda-returns), or
  ``learner.update_sequence`` for a table model whose starts fix the action, or
  ``learner.choose_and_update`` for a model with a finite set of actions that answers for
  all of them at once (the report's tables and network).
* MPC is decision-time planning: N = 0, and its ``act`` searches the world model.

Hypothetical experience is one step long in the report. MBPO branches k-step rollouts
from real states (``rollout_length``): each step continues from the state the model
predicted, while the model trusts its answer (``known``) and its known termination
function, ``model.is_terminal(x)``, says the branch has not reached the goal.
The states the parts exchange may carry more axes than the lane axis (MBPO: a batch of
branches per lane, and a state vector; Dreamer: latent feature tensors); the loop only
indexes the lane axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .loop_parts import Learner, Rollout, World, WorldModel

PLANNING_SCHEDULES = ("every_step", "after_trial")


@dataclass
class DynaResult:
    """What a run of the loop measured, per lane and trial (a trial ends at the goal)."""

    steps_per_trial: np.ndarray  # int, (n_lanes, n_trials): real steps of each trial
    truncated: np.ndarray  # bool, (n_lanes, n_trials): trial stopped at max_steps_per_trial
    real_updates: int  # eq. (1) updates from real experience, all lanes together
    hypothetical_updates: int  # eq. (1) updates from hypothetical experience
    # bool, (n_lanes, n_trials): trial not run, the lane's Q-hat had diverged
    # (``Learner.has_diverged``); its steps are 0 and it is not truncated
    stopped: np.ndarray


def run_dyna(world: World, model: WorldModel, learner: Learner, *, n_trials: int, n_hypothetical, rng: np.random.Generator,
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
        A world with a time limit of its own (``World.truncated``) cuts its trials there
        too, recorded the same way.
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
        Steps of each hypothetical experience (1 in the report; k in MBPO; H in Dreamer).
        Rollouts longer than 1 need a model that samples only states.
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
    state = world.reset(all_lanes)
    trial = np.zeros(n_lanes, dtype=np.intp)
    steps = np.zeros(n_lanes, dtype=np.intp)
    steps_per_trial = np.zeros((n_lanes, n_trials), dtype=np.intp)
    truncated = np.zeros((n_lanes, n_trials), dtype=bool)
    owes_planning = np.zeros(n_lanes, dtype=bool)  # a real step's N hypothetical ones are due
    stopped = np.zeros((n_lanes, n_trials), dtype=bool)
    idle = (learner.is_zero(all_lanes) & model.rewards_all_zero(all_lanes)
            if skip_idle_planning else np.zeros(n_lanes, dtype=bool))
    counts = {"real": 0, "hypothetical": 0}
    between_trials = np.zeros(n_lanes, dtype=bool)  # "after_trial": a trial's aftermath is due

    def stop_diverged(lanes):
        """Lanes whose Q-hat is no longer finite run no more trials: NaN never becomes a
        number again, so their trials would be random walks to the step limit, and a
        batch waits for its slowest lane. Checked when a trial ends (and at the start)."""
        gone = lanes[learner.has_diverged(lanes)]
        if len(gone):
            stopped[gone] = np.arange(n_trials)[None, :] >= trial[gone, None]
            trial[gone] = n_trials
            owes_planning[gone] = False
            between_trials[gone] = False

    stop_diverged(all_lanes)
    any_idle = bool(idle.any())

    same_n = bool((n_hyp == n_hyp[0]).all()) if n_lanes else True
    planning_counts = {}  # n_planning by the number of lanes, when every lane has one N

    def hypothetical_experiences(lanes):
        """Steps 2-5 with the world model, N[lane] times for each lane in ``lanes``."""
        if len(lanes) == 0:
            return
        # how many lanes (a prefix, see `order`) still plan at hypothetical step k
        if same_n:  # every lane plans N times: the same counts for every step k
            n = int(n_hyp[0])
            n_planning = planning_counts.get(len(lanes))
            if n_planning is None:
                n_planning = planning_counts[len(lanes)] = np.full(n, len(lanes), dtype=np.intp)
        else:
            n_per_lane = n_hyp[lanes]
            n = int(n_per_lane.max(initial=0))
            n_planning = (n_per_lane[None, :] > np.arange(n)[:, None]).sum(axis=1)
        if n == 0:
            return
        x, a = model.sample_starts(lanes, n, rng)  # step 2: random states
        if a is None and rollout_length == 1 and model.n_actions:
            # The model does not change while planning, so its answers for every action of
            # the N starts can be asked for at once (step 4); the learner then chooses each
            # action (step 3) and learns from its answer (step 5) one experience after
            # another, each choice seeing the Q-hat the previous update left.
            # DEVIATION (same distribution, other draws): a stochastic model draws an
            # outcome for every action, the chosen one's used.
            r, x_next, known = model.predict_every_action(np.broadcast_to(lanes, x.shape), x, rng)
            learner.choose_and_update(lanes, x, r, x_next, known, n_planning)  # LEARNS
        elif a is None:
            for k, m in enumerate(n_planning.tolist()):  # Python ints: cheaper slicing
                sub, x_k, going, rollout = lanes[:m], x[k, :m], None, Rollout()
                for depth in range(rollout_length):  # 1 step in the report, k in MBPO
                    a_k = learner.act(sub, x_k, hypothetical=True)  # step 3: Boltzmann (or other)
                    r_k, x_next_k, known_k = model.predict(sub, x_k, a_k, rng)  # step 4
                    valid = known_k if going is None else known_k & going
                    rollout.add(x_k, a_k, r_k, x_next_k, None if valid.all() else valid)
                    if depth + 1 < rollout_length:  # the branch goes on from x'
                        going = valid & ~model.is_terminal(x_next_k)
                        if not going.any():
                            break
                        x_k = x_next_k
                # step 5, eq. (1), for each step of the rollout: the behaviour LEARNS
                learner.update_rollout(sub, rollout)
        else:
            if rollout_length > 1:
                raise ValueError("a model whose starts fix the action gives one-step experiences")
            # The start fixed the action too, and the model does not change while planning,
            # so all N answers can be asked for at once (step 4); the updates (step 5) still
            # happen one after another, each seeing the Q-hat the previous one left.
            r, x_next, known = model.predict(lanes, x, a, rng)
            learner.update_sequence(lanes, x, a, r, x_next, n_planning, known)  # LEARNS
        counts["hypothetical"] += int(n_planning.sum())

    def real_experience(lanes):
        """Steps 2-5 with the world, once for each lane in ``lanes``."""
        x = state[lanes]  # step 2: the current state
        a = learner.act(lanes, x)  # step 3
        # step 4: the world answers
        x_next, r, terminated = world.step(lanes, x, a, rng)
        learner.update(lanes, x, a, r, x_next)  # step 5, eq. (1): the behaviour LEARNS
        model.observe(lanes, x, a, r, x_next, terminated)  # the world model LEARNS
        counts["real"] += len(lanes)
        steps[lanes] += 1
        # owed before the trial-end check, so that a lane stopped there owes nothing
        owes_planning[lanes] = planning == "every_step"
        # a trial ends at the goal, or cut: by the world's own time limit (Gymnasium's
        # truncation) or by the loop's; a cut trial's last state is not terminal
        ended = terminated | world.truncated(lanes) | (steps[lanes] >= max_steps)
        if ended.any():  # record the trial, start the next from S
            active["stale"] = True  # a lane's trial count changed: the active lanes may too
            done = lanes[ended]
            steps_per_trial[done, trial[done]] = steps[done]
            truncated[done, trial[done]] = ~terminated[ended]
            trial[done] += 1
            steps[done] = 0
            x_next = x_next.copy()
            x_next[ended] = world.reset(done)
            if planning == "after_trial":
                between_trials[done] = True  # learning and planning once all have arrived
            else:
                model.end_trial(done)  # the world model LEARNS from the trial (§4)
                stop_diverged(done)
            if progress is not None:
                progress(int(trial.sum()), n_lanes * n_trials)
        state[lanes] = x_next

    # the lanes still running, in `order`: recomputed only when a trial ended (the loop
    # runs ~10^5 times, most of them on an unchanged set of lanes)
    active = {"stale": True, "lanes": order}
    while True:
        if active["stale"]:
            active["lanes"] = order[(trial[order] < n_trials) & ~between_trials[order]]
            active["stale"] = False
        lanes = active["lanes"]
        if len(lanes) == 0:
            due = order[between_trials[order]]
            if len(due) == 0:
                break
            # "after_trial": lanes that finished a trial wait until every lane has, then
            # all learn from their trial and plan together, one batch (lanes are
            # independent, so only speed changes): the report's §4 phase between trials
            model.end_trial(due)  # the world model LEARNS from the trial (§4)
            hypothetical_experiences(due)
            between_trials[due] = False
            stop_diverged(due)
            active["stale"] = True
            continue
        moving = lanes
        if any_idle:
            still = lanes[idle[lanes]]
            idle[still] = learner.is_zero(still) & model.rewards_all_zero(still)
            any_idle = bool(idle.any())  # once no lane is idle, none becomes idle again
            if idle[lanes].any():
                # idle lanes run ahead; the others wait (their results cannot depend on it)
                moving = lanes[idle[lanes]]
            due = moving[owes_planning[moving] & ~idle[moving]]
        else:
            due = moving[owes_planning[moving]]
        hypothetical_experiences(due)  # step 1: N hypothetical experiences per real one
        owes_planning[moving] = False
        real_experience(moving)
    # the hypothetical experiences owed by each lane's very last real step
    hypothetical_experiences(order[owes_planning[order] & ~idle[order]])
    return DynaResult(steps_per_trial, truncated, counts["real"], counts["hypothetical"], stopped)
