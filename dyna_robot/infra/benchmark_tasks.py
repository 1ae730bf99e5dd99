"""The benchmark tasks with known answers (Gymnasium's ``Pendulum-v1`` and MuJoCo's
``InvertedPendulum-v5``) and the measure on them, which ``experiments/mbpo_benchmarks.py``
and ``experiments/dreamer_pendulum.py`` share so that their curves compare step for step.
"""

from __future__ import annotations

from ..analysis.curves import steps_to

# DEVIATION (the paper gives no Pendulum budget): 6000 real steps for Pendulum, 15 000
# for InvertedPendulum (the paper's curve spans 15 epochs of 1000 steps).
# DEVIATION (compute): an InvertedPendulum run stops once three evaluations in a row
# reach 1000 (``stop_return``): its steps to the threshold are unchanged, its curve is
# drawn at its last value from there.
TASKS = {
    "Pendulum-v1": dict(termination="none", threshold=-200.0, total_steps=6000,
                        max_episode_steps=200, eval_every=500),
    "InvertedPendulum-v5": dict(termination="pole_angle", threshold=1000.0, total_steps=15000,
                                max_episode_steps=1000, eval_every=500, stop_return=1000.0),
}
# evaluation trials (deterministic actions) per evaluation, on every task
EVAL_EPISODES = 5


def steps_to_threshold(rows_per_seed, threshold: float):
    """Per seed: real steps at the first evaluation with mean return >= threshold, and
    whether it got there (if not: the run's last step, a lower bound)."""
    return steps_to(rows_per_seed, threshold, key="eval_return")
