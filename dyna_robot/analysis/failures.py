"""Where a robot policy's failed trials end ("the collapse after success ... is a
finding to explain, not to hide: measure what changes when it happens").

``analysis.collapse`` sets the logged quantities before and at a fall; this module looks at
the policy itself, from a run's checkpoint. It replays the protocol's evaluation trials
(the spread start cells, ``driver.evaluate``) twice: with the policy's mean action, as the
evaluation does, and with actions *sampled* from the policy, as training does. For each
trial it keeps whether it reached G, the cell where it ended and that cell's maze
distance (cells) to G, the robot's speed and the action's size (the push) at the end, the
share of its last steps that bumped, and, for a learner with a critic, the critic's
Q(s, a) where the trial started and where it ended beside what staying there returns. Two questions
follow: does the sampled policy still reach G where the mean action fails (the mean is a
fixed point the noise escapes), and do the failed trials end next to G (the last step in
is what fails), far from it in many places (the policy does not know the way), or in one
place (an attractor every failing trial runs into), and does the critic over-value it?

The replay plays the trials as ``driver.evaluate`` does (``robot.trials``), with noise
seeds of its own; a run with ``log_trials`` keeps the same records at every evaluation.
The records are taken in the robot layer (``robot.trial_record``), not here: the driver
reads them mid-trial at a run's evaluations, during training, and the robot layer imports
no analysis; this module only replays trials and reads their records.
"""

from __future__ import annotations

import numpy as np

from ..seeding import integer_seeds, spawn_streams
from ..robot.driver import evaluation_starts
from ..robot.trials import play_one_by_one

NEAR_G = 1.0  # cells: a failed trial that ends this close to G failed on the way in


def trials_end(learner, config, seed: int, sampled: bool = False) -> list[dict]:
    """The protocol's evaluation trials of ``learner`` from ``config.eval_episodes`` spread
    start cells (noise seeds from a stream of their own, ``seed``'s "failures" stream),
    with the mean action or (``sampled``) actions drawn from the policy; each trial's
    record as ``robot.trial_record`` keeps it (``robot.trials`` with ``details``)."""
    if config.eval_starts != "spread":
        raise ValueError("trials_end replays the spread evaluation starts; "
                         f"this run has eval_starts={config.eval_starts!r}")
    episode_seeds = integer_seeds(spawn_streams(seed, ("failures",))["failures"], config.eval_episodes)
    return play_one_by_one(learner, config, episode_seeds, evaluation_starts(config, len(episode_seeds)),
                           sampled=sampled, details=True)


def failure_summary(mean_trials: list[dict], sampled_trials: list[dict] | None = None) -> dict:
    """One run's two replays side by side: success with the mean action and with sampled
    actions (None where only the mean action's trials were played: an evaluation's own
    trials); of the mean action's failed trials, where they end (median distance to G,
    share within ``NEAR_G`` cells), how fast the robot still moves and how often it bumps
    at the end."""
    failed = [t for t in mean_trials if not t["success"]]
    cells, counts = np.unique([t["end_cell"] for t in failed], axis=0, return_counts=True) if failed else ([], [])
    median = lambda key: float(np.median([t[key] for t in failed])) if failed else None  # noqa: E731
    return {"trials": len(mean_trials),
            "success_mean_action": float(np.mean([t["success"] for t in mean_trials])),
            "success_sampled": (float(np.mean([t["success"] for t in sampled_trials]))
                                if sampled_trials is not None else None),
            "failed": len(failed),
            "failed_end_distance": median("end_distance"),
            "failed_near_g": (float(np.mean([t["end_distance"] <= NEAR_G for t in failed]))
                              if failed else None),
            "failed_end_speed": median("end_speed"),
            "failed_end_push": median("end_push"),
            # where most failed trials end, and their share: one attractor, or many places
            "failed_common_end": ({"cell": cells[np.argmax(counts)].tolist(),
                                   "share": float(counts.max() / len(failed))} if failed else None),
            "failed_bumped_at_end": median("bumped_at_end"),
            # an attractor the critic over-values: its Q at the failed ends against what
            # staying there returns, and against its Q where successful trials started
            "failed_end_q": median("end_q") if failed and failed[0]["end_q"] is not None else None,
            "failed_staying_return": median("staying_return"),
            # the most a trial from the failed ends could still return: a Q above it is
            # wrong whatever the policy (trials replayed before this was kept lack it)
            "failed_best_return": median("end_best_return") if failed and "end_best_return" in failed[0] else None,
            "succeeded_start_q": (float(np.median([t["start_q"] for t in mean_trials if t["success"]]))
                                  if any(t["success"] for t in mean_trials)
                                  and mean_trials[0]["start_q"] is not None else None)}


def run_failures(learner, config, seed: int) -> dict:
    """``failure_summary`` of a trained learner, both replays made here."""
    return failure_summary(trials_end(learner, config, seed),
                           trials_end(learner, config, seed, sampled=True))
