"""The collapse after success: "a finding to explain, not to hide: measure what
changes when it happens".

A run *collapses* when its evaluation success, having reached the protocol's threshold,
later falls to ``COLLAPSE_BELOW`` or under. For each collapse this module sets the
quantities the driver logs at every evaluation (``driver.train_agent``'s metrics: the
SAC temperature and policy entropy, the critic's loss, the training trials' return and
success, the world model's held-out error and the ensemble's disagreement) in the
evaluations *before* it (from the first one at the threshold up to the fall) beside those
*at* it (the fall and the evaluation after). Over seeds: how many runs reached the
threshold, how many of them fell, how many came back, and per quantity the medians before
and at the fall and the number of falls in which it rose. What the numbers say is for the
experiment's claims (``figures/README.md``); the module only measures. What the
evaluation trials at a fall recorded (``robot.trial_record``, taken during training by a
run with ``log_trials``) is read with ``analysis.failures``.
"""

from __future__ import annotations

import numpy as np

from ..robot.evaluation_protocol import THRESHOLD

# DEVIATION (our choice; the protocol names no bound): a fall to half the evaluation starts or
# fewer is a collapse, well below the threshold, so evaluation noise (20 starts: one start
# is 0.05) is not counted as one
COLLAPSE_BELOW = 0.5
# the logged quantities compared before and at a fall (those a run's metrics lack are left out)
QUANTITIES = ("alpha", "entropy", "critic_loss", "train_return", "train_success",
              "model_holdout_mse", "disagreement_last")
AT_WINDOW = 2  # the fall's evaluation and the one after it


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows], dtype=float)


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else None


def collapse_of(rows: list[dict], threshold: float = THRESHOLD, below: float = COLLAPSE_BELOW,
                key: str = "eval_success", quantities=QUANTITIES) -> dict | None:
    """One run's first fall after success; None if the run never reached ``threshold``.

    Returns ``peak_step`` (the first evaluation at the threshold), ``collapse_step`` (the
    first later evaluation at ``below`` or under; None if it never fell), ``recovered``
    (success back at the threshold after the fall), and ``before`` / ``at``: each logged
    quantity's mean over the evaluations from the peak to just before the fall, and over
    the fall and the evaluation after it (``quantities``: which; an agent's own, e.g.
    Dreamer's)."""
    if not 0.0 <= below < threshold <= 1.0:
        raise ValueError(f"need 0 <= below < threshold <= 1, got below={below}, threshold={threshold}")
    success = _column(rows, key)
    reached = np.flatnonzero(success >= threshold)
    if reached.size == 0:
        return None
    peak = int(reached[0])
    fell = np.flatnonzero(success[peak:] <= below)
    out = {"peak_step": int(rows[peak]["step"]), "collapse_step": None, "recovered": None,
           "before": {}, "at": {}}
    if fell.size == 0:
        return out
    fall = peak + int(fell[0])
    out["collapse_step"] = int(rows[fall]["step"])
    out["recovered"] = bool((success[fall:] >= threshold).any())
    for name in quantities:
        if not rows or name not in rows[0]:
            continue
        values = _column(rows, name)
        out["before"][name] = _mean(values[peak:fall])
        out["at"][name] = _mean(values[fall:fall + AT_WINDOW])
    return out


def collapse_summary(rows_per_seed: list[list[dict]], threshold: float = THRESHOLD,
                     below: float = COLLAPSE_BELOW, quantities=QUANTITIES) -> dict:
    """Over seeds: runs that reached the threshold, fell, came back; the median steps from
    the peak to the fall; and per logged quantity the medians before and at the fall and in
    how many falls it rose."""
    runs = [collapse_of(rows, threshold, below, quantities=quantities) for rows in rows_per_seed]
    reached = [r for r in runs if r is not None]
    fell = [r for r in reached if r["collapse_step"] is not None]
    changes = {}
    for name in quantities:
        pairs = [(r["before"].get(name), r["at"].get(name)) for r in fell]
        pairs = [(b, a) for b, a in pairs if b is not None and a is not None]
        if pairs:
            before, at = np.array(pairs).T
            changes[name] = {"median_before": float(np.median(before)),
                             "median_at": float(np.median(at)),
                             "rose_in": int((at > before).sum()), "of": len(pairs)}
    return {"threshold": threshold, "below": below, "runs": len(runs), "reached": len(reached),
            "collapsed": len(fell), "recovered": sum(bool(r["recovered"]) for r in fell),
            "median_steps_peak_to_collapse": (float(np.median([r["collapse_step"] - r["peak_step"]
                                                               for r in fell])) if fell else None),
            "changes": changes, "per_run": runs}
