"""Which lanes of a batched ``dyna.run_dyna`` take a real step, plan, or wait, and what
each lane's trials were.

The report's loop (§1) runs one robot. ``run_dyna`` runs many independent runs (lanes) at
once, and only that needs scheduling; for one lane (the robot agents) every step below
is trivially "the lane steps, then plans":

* **ordering by N**: lanes are visited in order of decreasing N, so the lanes still
  planning at hypothetical step k are a prefix of the lane array (a cheap slice), and
  the counts of that prefix are kept once per number of lanes when every lane has one N;
* **idle skipping**: a lane whose Q-hat is all 0 and whose model has seen no nonzero
  reward plans for nothing (every target r + gamma max Q is 0), so it takes its real
  steps ahead of the others and its planning is skipped (only speed changes);
* **the after-trial phase** (report §4): with ``planning="after_trial"`` lanes that end a
  trial wait until every lane has, then all learn from their trial and plan in one batch;
* **diverged lanes**: a lane whose Q-hat is no longer finite runs no more trials.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

_NO_LANES = np.zeros(0, dtype=np.intp)


class LaneSchedule:
    """The lanes' trial counters and what each lane owes, for ``run_dyna``.

    Iterating gives ``(ended, plan, act)`` until every lane ran its trials: the lanes whose
    ended trial the world model learns from now (None but in the after-trial phase), the
    lanes that do their N hypothetical experiences now (step 1), and the lanes that take
    a real step next (None in the after-trial phase and at the very end).
    """

    def __init__(self, n_hypothetical: np.ndarray, n_trials: int, *, max_steps: int,
                 planning: str, is_idle: Callable[[np.ndarray], np.ndarray] | None,
                 has_diverged: Callable[[np.ndarray], np.ndarray]):
        n_lanes = len(n_hypothetical)
        self.n_hypothetical, self.n_trials, self.max_steps = n_hypothetical, n_trials, max_steps
        self.after_trial = planning == "after_trial"
        self._plans_every_step = not self.after_trial
        self._is_idle, self._has_diverged = is_idle, has_diverged
        self.order = np.argsort(-n_hypothetical, kind="stable")
        self.trial = np.zeros(n_lanes, dtype=np.intp)  # trials each lane has finished
        self.steps = np.zeros(n_lanes, dtype=np.intp)  # real steps of its current trial
        self.steps_per_trial = np.zeros((n_lanes, n_trials), dtype=np.intp)
        self.truncated = np.zeros((n_lanes, n_trials), dtype=bool)
        self.stopped = np.zeros((n_lanes, n_trials), dtype=bool)
        self.owes_planning = np.zeros(n_lanes, dtype=bool)  # a real step's N hypothetical ones are due
        self.between_trials = np.zeros(n_lanes, dtype=bool)  # "after_trial": a trial's aftermath is due
        all_lanes = np.arange(n_lanes)
        self.idle = is_idle(all_lanes) if is_idle is not None else np.zeros(n_lanes, dtype=bool)
        self._same_n = bool((n_hypothetical == n_hypothetical[0]).all()) if n_lanes else True
        self._counts_by_width: dict[int, np.ndarray] = {}
        # the lanes still running, in `order`: recomputed only when a trial ended (the loop
        # runs ~10^5 times, most of them on an unchanged set of lanes)
        self._stale = True
        self.stop_diverged(all_lanes)

    def stop_diverged(self, lanes: np.ndarray) -> None:
        """Lanes whose Q-hat is no longer finite run no more trials: NaN never becomes a
        number again, so their trials would be random walks to the step limit, and a
        batch waits for its slowest lane. Checked when a trial ends (and at the start)."""
        gone = lanes[self._has_diverged(lanes)]
        if len(gone):
            self.stopped[gone] = np.arange(self.n_trials)[None, :] >= self.trial[gone, None]
            self.trial[gone] = self.n_trials
            self.owes_planning[gone] = False
            self.between_trials[gone] = False
            self._stale = True

    def planning_counts(self, lanes: np.ndarray) -> np.ndarray:
        """How many lanes (a prefix of ``lanes``, which are in ``order``) still plan at each
        hypothetical step k = 0 .. max N - 1; empty when none plans."""
        if len(lanes) == 0:
            return _NO_LANES
        if self._same_n:  # every lane plans N times: the same counts for every step k
            counts = self._counts_by_width.get(len(lanes))
            if counts is None:
                counts = self._counts_by_width[len(lanes)] = np.full(
                    int(self.n_hypothetical[0]), len(lanes), dtype=np.intp)
            return counts
        n_per_lane = self.n_hypothetical[lanes]
        n = int(n_per_lane.max(initial=0))
        return (n_per_lane[None, :] > np.arange(n)[:, None]).sum(axis=1)

    def took_real_step(self, lanes: np.ndarray) -> np.ndarray:
        """Each lane of ``lanes`` took a real step: its N hypothetical ones are owed (before
        the trial-end check, so that a lane stopped there owes nothing). True where the
        trial reached ``max_steps``."""
        self.steps[lanes] += 1
        self.owes_planning[lanes] = self._plans_every_step
        return self.steps[lanes] >= self.max_steps

    def end_trials(self, done: np.ndarray, cut: np.ndarray) -> bool:
        """Record the trials of ``done`` that just ended (``cut``: by a time limit, not at
        the goal). True when the world model is to learn from them now; False with
        ``planning="after_trial"``, where it learns in the phase between trials."""
        self._stale = True  # a lane's trial count changed: the running lanes may too
        trial = self.trial[done]
        self.steps_per_trial[done, trial] = self.steps[done]
        self.truncated[done, trial] = cut
        self.trial[done] += 1
        self.steps[done] = 0
        if self.after_trial:
            self.between_trials[done] = True  # learning and planning once all have arrived
            return False
        return True

    def trials_done(self) -> int:
        return int(self.trial.sum())

    def __iter__(self):
        order, trial, n_trials = self.order, self.trial, self.n_trials
        between, owes, idle = self.between_trials, self.owes_planning, self.idle
        any_idle = bool(idle.any())
        running = order
        while True:
            if self._stale:
                running = order[(trial[order] < n_trials) & ~between[order]]
                self._stale = False
            if len(running) == 0:
                due = order[between[order]]
                if len(due) == 0:
                    break
                # "after_trial": every lane finished a trial; all learn from it and plan
                # together, one batch (lanes are independent, so only speed changes)
                yield due, due, None
                between[due] = False
                self.stop_diverged(due)
                self._stale = True
                continue
            moving = running
            if any_idle:
                still = running[idle[running]]
                idle[still] = self._is_idle(still)
                any_idle = bool(idle.any())  # once no lane is idle, none becomes idle again
                if idle[running].any():
                    # idle lanes run ahead; the others wait (their results cannot depend on it)
                    moving = running[idle[running]]
                due = moving[owes[moving] & ~idle[moving]]
            else:
                due = moving[owes[moving]]
            owes[moving] = False
            yield None, due, moving
        # the hypothetical experiences owed by each lane's very last real step
        yield None, order[owes[order] & ~idle[order]], None
