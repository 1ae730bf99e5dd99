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

from .lane_schedule import LaneSchedule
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
        that finish a trial wait for the others, so the phase runs for all in one batch
        (``lane_schedule.LaneSchedule``).
    rollout_length:
        Steps of each hypothetical experience (1 in the report; k in MBPO; H in Dreamer).
        Rollouts longer than 1 need a model that samples only states.
    """
    n_hyp, max_steps = _checked(learner.n_lanes, n_hypothetical, n_trials, planning,
                                max_steps_per_trial, rollout_length)
    fixes_actions = model.starts_fix_actions  # the starts come with their actions (tables)
    if fixes_actions and rollout_length > 1:
        raise ValueError("a model whose starts fix the action gives one-step experiences")

    def is_idle(lanes):  # planning provably changes nothing there (``skip_idle_planning``)
        return learner.is_zero(lanes) & model.rewards_all_zero(lanes)

    # the lane scheduling of a batched run (ordering by N, idle skipping, the after-trial
    # phase): trivial for one lane, the robot agents'
    schedule = LaneSchedule(n_hyp, n_trials, max_steps=max_steps, planning=planning,
                            is_idle=is_idle if skip_idle_planning else None,
                            has_diverged=learner.has_diverged)
    state = world.reset(np.arange(learner.n_lanes))
    counts = {"real": 0, "hypothetical": 0}

    def hypothetical_experiences(lanes):
        """Steps 2-5 with the world model, N[lane] times for each lane in ``lanes``."""
        n_planning = schedule.planning_counts(lanes)  # lanes still planning at step k: a prefix
        starts = model.sample_starts(lanes, len(n_planning), rng) if len(n_planning) else None
        if starts is None:  # nothing to imagine this time
            return
        x, a = starts  # step 2: random states (and, for a table, the actions)
        if fixes_actions:
            # The start fixed the action too, and the model does not change while planning,
            # so all N answers can be asked for at once (step 4); the updates (step 5) still
            # happen one after another, each seeing the Q-hat the previous one left.
            r, x_next, known = model.predict(lanes, x, a, rng)
            learner.update_sequence(lanes, x, a, r, x_next, n_planning, known)  # LEARNS
        elif rollout_length == 1 and model.n_actions:
            # The model does not change while planning, so its answers for every action of
            # the N starts can be asked for at once (step 4); the learner then chooses each
            # action (step 3) and learns from its answer (step 5) one experience after
            # another, each choice seeing the Q-hat the previous update left.
            # DEVIATION (same distribution, other draws): a stochastic model draws an
            # outcome for every action, the chosen one's used.
            r, x_next, known = model.predict_every_action(np.broadcast_to(lanes, x.shape), x, rng)
            learner.choose_and_update(lanes, x, r, x_next, known, n_planning)  # LEARNS
        else:  # steps 3-5 along each rollout, 1 step in the report, k in MBPO, H in Dreamer
            imagine_rollouts(model, learner, lanes, x, n_planning, rollout_length, rng)
        counts["hypothetical"] += int(n_planning.sum())

    def real_experience(lanes):
        """Steps 2-5 with the world, once for each lane in ``lanes``."""
        x = state[lanes]  # step 2: the current state
        a = learner.act(lanes, x)  # step 3
        x_next, r, terminated = world.step(lanes, x, a, rng)  # step 4: the world answers
        learner.update(lanes, x, a, r, x_next)  # step 5, eq. (1): the behaviour LEARNS
        model.observe(lanes, x, a, r, x_next, terminated)  # the world model LEARNS
        counts["real"] += len(lanes)
        # a trial ends at the goal, or cut: by the world's own time limit (Gymnasium's
        # truncation) or by the loop's; a cut trial's last state is not terminal
        ended = terminated | world.truncated(lanes) | schedule.took_real_step(lanes)
        if ended.any():  # record the trial, start the next from S
            done = lanes[ended]
            x_next = x_next.copy()
            x_next[ended] = world.reset(done)
            if schedule.end_trials(done, cut=~terminated[ended]):
                model.end_trial(done)  # the world model LEARNS from the trial (§4)
                schedule.stop_diverged(done)
            if progress is not None:
                progress(schedule.trials_done(), learner.n_lanes * n_trials)
        state[lanes] = x_next

    for ended, plan, act in schedule:  # step 6: go to step 1, until every lane is done
        if ended is not None:  # "after_trial": the phase between trials (report §4)
            model.end_trial(ended)  # the world model LEARNS from the trial
        hypothetical_experiences(plan)  # step 1: N hypothetical experiences per real one
        if act is not None:
            real_experience(act)
    return DynaResult(schedule.steps_per_trial, schedule.truncated, counts["real"],
                      counts["hypothetical"], schedule.stopped)


def imagine_rollouts(model: WorldModel, learner: Learner, lanes, x, n_planning, rollout_length: int,
                     rng: np.random.Generator) -> None:
    """Steps 3-5 of hypothetical experience k on the prefix ``lanes[:n_planning[k]]``, from
    the starts ``x[k]``: the learner chooses (step 3), the model answers (step 4), and the
    rollout goes on from x' while the model trusts its answer (``known``) and its
    termination function says the branch has not ended; then the learner learns from the
    whole rollout (step 5)."""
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


def _checked(n_lanes: int, n_hypothetical, n_trials: int, planning: str,
             max_steps_per_trial: int | None, rollout_length: int) -> tuple[np.ndarray, int]:
    """``run_dyna``'s arguments checked: N per lane, and the step limit (none: the largest int)."""
    if planning not in PLANNING_SCHEDULES:
        raise ValueError(f"planning must be one of {PLANNING_SCHEDULES}, got {planning!r}")
    if n_trials < 1:
        raise ValueError(f"n_trials must be at least 1, got {n_trials}")
    n_hyp = np.broadcast_to(np.asarray(n_hypothetical, dtype=np.intp), (n_lanes,)).copy()
    if (n_hyp < 0).any():
        raise ValueError("n_hypothetical must be >= 0")
    if max_steps_per_trial is not None and max_steps_per_trial < 1:
        raise ValueError(f"max_steps_per_trial must be at least 1, got {max_steps_per_trial}")
    if rollout_length < 1:
        raise ValueError(f"rollout_length must be at least 1, got {rollout_length}")
    return n_hyp, np.iinfo(np.intp).max if max_steps_per_trial is None else max_steps_per_trial
