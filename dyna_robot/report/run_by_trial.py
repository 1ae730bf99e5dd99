"""The Dyna loop trial by trial: measurements after each trial, a saved state between trials.

The report's figures are per trial (steps per trial, policy maps "after 1, 2 and 5
trials"), and the §4 agent learns its network between trials, so trial boundaries are
where an experiment measures and where a long run can safely be saved and resumed.
``run_trials`` calls ``dyna.run_dyna`` once per trial; Q-hat and the world model carry
over from one call to the next. With ``planning="after_trial"`` the result is the same as
one call for all trials; with "every_step" the lanes' real steps interleave differently
(an idle lane runs ahead only within a call), so the random draws, and the numbers, differ.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from ..dyna import run_dyna
from ..store.checkpoint import Checkpoint


def run_trials(world, model, learner, *, n_trials: int, n_hypothetical, rng: np.random.Generator,
               planning: str = "every_step", max_steps_per_trial: int | None = None,
               measure: Callable[[int], dict] | None = None,
               checkpoint: str | Path | None = None, fingerprint: dict | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict:
    """Run ``n_trials`` trials; return steps, truncation flags, the trials not run (a
    lane whose Q-hat diverged stops, ``DynaResult.stopped``) and the measurements.

    ``measure(trial)`` is called after each trial (0-based) and returns a dict of arrays;
    each entry comes back stacked over trials, shape (n_trials, ...). ``checkpoint``: a
    file path; after every trial the whole state (Q-hat, model, generator, results so
    far) is saved there (``store.checkpoint``), and a run that finds one resumes after its
    last trial. Every part must then offer ``state_dict`` / ``load_state_dict``, and every
    random draw must come from ``rng``. ``fingerprint`` (a JSON-able dict: seed,
    settings) is saved with the state; a checkpoint with another fingerprint is refused
    rather than resumed.
    """
    if n_trials < 1:
        raise ValueError(f"n_trials must be >= 1, got {n_trials}")
    identity = {"fingerprint": fingerprint, "n_hypothetical": np.asarray(n_hypothetical).tolist(),
                "planning": planning, "max_steps_per_trial": max_steps_per_trial}
    n_lanes = learner.n_lanes
    steps = np.zeros((n_lanes, n_trials), dtype=np.intp)
    truncated = np.zeros((n_lanes, n_trials), dtype=bool)
    stopped = np.zeros((n_lanes, n_trials), dtype=bool)  # not run: Q-hat had diverged
    measures: dict[str, list] = {}
    first = 0
    saved_to = None if checkpoint is None else Checkpoint(checkpoint, identity)
    saved = None if saved_to is None else saved_to.load()
    if saved is not None:
        first = saved["trials_done"]
        if first > n_trials or saved["steps"].shape[0] != n_lanes:
            raise ValueError(f"{saved_to.path} holds {first} trials of {saved['steps'].shape[0]} "
                             f"lanes; this run asks for {n_trials} trials of {n_lanes} lanes")
        steps[:, :first] = saved["steps"][:, :first]
        truncated[:, :first] = saved["truncated"][:, :first]
        if "stopped" in saved:  # a checkpoint from before the loop stopped diverged lanes
            stopped[:, :first] = saved["stopped"][:, :first]
        rng.bit_generator.state = saved["rng"]
        learner.load_state_dict(saved["learner"])
        model.load_state_dict(saved["model"])
        measures = {k: list(v[:first]) for k, v in saved["measures"].items()}
    for t in range(first, n_trials):
        result = run_dyna(world, model, learner, n_trials=1, n_hypothetical=n_hypothetical,
                          rng=rng, planning=planning, max_steps_per_trial=max_steps_per_trial)
        steps[:, t] = result.steps_per_trial[:, 0]
        truncated[:, t] = result.truncated[:, 0]
        stopped[:, t] = result.stopped[:, 0]
        if measure is not None:
            for k, v in measure(t).items():
                measures.setdefault(k, []).append(np.asarray(v))
        if saved_to is not None:
            saved_to.save({"trials_done": t + 1, "steps": steps, "truncated": truncated,
                           "stopped": stopped,
                           "rng": rng.bit_generator.state, "learner": learner.state_dict(),
                           "model": model.state_dict(),
                           "measures": {k: np.stack(v) for k, v in measures.items()}})
        if progress is not None:
            progress(t + 1, n_trials)
    return {"steps": steps, "truncated": truncated, "stopped": stopped,
            "measures": {k: np.stack(v) for k, v in measures.items()}}
