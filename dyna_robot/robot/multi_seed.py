"""One robot run for the sweep runner: the entry point every robot sweep record names by
``ENTRY`` ("fn" in ``<out>/runs/<experiment>/sweep/*.json``); the sweep glue that uses it
is ``infra.robot_runs``."""

from __future__ import annotations

import importlib

# the module keeps its old name because the committed sweep records name it: a record's "fn"
# must equal the run's for --resume to take it (``infra.sweep._same_run``)
ENTRY = "dyna_robot.robot.multi_seed:sweep_entry"


def sweep_entry(spec: dict, seed: int) -> dict:
    """One run for the sweep runner: ``spec`` = {"run_module" (the agent's ``run`` module,
    with ``CONFIG`` and ``train``), "config" (its fields), "run_dir", "label"}; resumes
    from the run's checkpoint where there is one of the same run."""
    run = importlib.import_module(spec["run_module"])
    config = run.CONFIG.from_dict(spec["config"])
    result = run.train(config, seed, spec["run_dir"], resume=True,
                       progress=spec.get("progress", True), label=spec["label"])
    return {"rows": result["rows"], "summary": result["summary"]}
