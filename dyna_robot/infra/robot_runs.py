"""Robot runs as (configuration, seed) through the sweep runner (MBPO, MPC, Dreamer): what
the robot experiment scripts share to run their agents, and their seeds.

Each run keeps its own folder, ``<out>/runs/<experiment>/<run>/`` (``<out>`` the
experiment's output folder: ``figures/``, ``figures/quick/`` or ``--out``), with
``config.json`` and ``metrics.csv`` (committed, so figures can be redrawn from them) and
``checkpoint.pt`` (not committed). A sweep interrupted and started again with
``--resume`` skips finished runs, and a run killed midway continues from its checkpoint.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import json
from pathlib import Path

from ..robot.multi_seed import ENTRY
from ..store.output import start_afresh
from .experiment import FIGURES_DIR, output_dir
from .sweep import Run, run_sweep

RUNS_DIR = FIGURES_DIR / "runs"  # the full-scale runs' folder when no --out is given


def runs_dir(args) -> Path:
    """Where an experiment's run folders go: ``runs/`` in its output folder, so that
    ``--out DIR`` keeps every file of the run under DIR."""
    return output_dir(args) / "runs"


def finished_runs_dir(args, experiment: str) -> Path:
    """Another experiment's run folders, to read its finished runs: in this run's output
    folder if it has them, else where a default run of that experiment puts them."""
    mine = runs_dir(args) / experiment
    if mine.exists():
        return mine
    return (FIGURES_DIR / "quick" / "runs" if args.quick else RUNS_DIR) / experiment


def run_agents(experiment: str, agents: dict, seeds, args, quick: bool) -> dict:
    """Every agent x seed through ``infra.sweep.run_sweep``; returns {label: [rows per seed]}.

    ``agents`` maps a label to a configuration of any robot agent (``MBPOConfig``,
    ``MPCConfig``, ``DreamerConfig``); its ``RUN_MODULE`` names the agent that runs it.
    ``seeds``: the seeds of every agent, or {label: seeds} where agents run different
    numbers of seeds (a cheap agent more: "more for SAC, which is cheap").
    ``args`` carries the sweep options (--jobs, --scheduler, --resume). Without --resume a
    run's old folder is emptied first, so the numbers are always this code's; that is done
    holding the folder's lock, so a run another process is writing there is refused, not
    deleted under it.
    """
    root = runs_dir(args) / experiment
    seeds_per_agent = seeds if isinstance(seeds, dict) else {label: seeds for label in agents}
    runs, names = [], {}
    for label, config in agents.items():
        for seed in seeds_per_agent[label]:
            run_dir = run_dir_of(args, experiment, label, seed)
            name = run_dir.name
            if not args.resume:  # under the folder's lock: a run being written is not deleted
                start_afresh(run_dir)
            spec = {"run_module": config.RUN_MODULE, "config": config.to_dict(),
                    "run_dir": str(run_dir), "label": label, "progress": not quick}
            runs.append(Run(name=name, fn=ENTRY, config=spec, seed=seed))
            names[name] = label
    options = {"jobs": args.jobs, "scheduler": args.scheduler, "resume": args.resume}
    if args.jobs == 1 and args.scheduler is None:  # one at a time: in this process, no start-up
        options.update(executor=cf.ThreadPoolExecutor(max_workers=1), threads_per_run=None,
                       scheduler=None)
    result = run_sweep(runs, root / "sweep", progress=not quick, same_config=same_spec, **options)
    if not result.ok and set(result.failed) <= set(result.user_errors):
        # every failure is the user's to fix (a damaged checkpoint, a full disk, a diverging
        # setting): the first as its own class, so the script prints its one line (the
        # sweep's summary above named every failed run)
        raise result.error(next(iter(result.failed)))
    if not result.ok:
        failed = "; ".join(f"{k}: {v.splitlines()[-1] if v else v}" for k, v in result.failed.items())
        raise RuntimeError(f"{len(result.failed)} run(s) failed: {failed}")
    out: dict[str, list] = {label: [] for label in agents}
    for run in runs:
        out[names[run.name]].append(result.results[run.name]["rows"])
    return out


def run_dir_of(args, experiment: str, label: str, seed: int) -> Path:
    """The folder of one run of ``run_agents``: ``<out>/runs/<experiment>/<label>-seed<seed>``."""
    return runs_dir(args) / experiment / f"{_slug(label)}-seed{seed}"


def same_spec(saved: dict, mine: dict) -> bool:
    """A saved run is this run when its spec is this one's, its configuration read back
    through the agent's config class: a setting added since takes its default, which is
    the behaviour the saved run had (the checkpoints' rule, ``driver._same_run``). Where
    its folder was (``run_dir``, absolute) and whether it printed progress are not what
    was run: a sweep folder moved or copied from another ``--out`` still matches."""
    how = ("config", "run_dir", "progress")
    rest = lambda spec: {k: v for k, v in spec.items() if k not in how}  # noqa: E731
    if rest(saved) != rest(mine):
        return False
    try:
        config_type = importlib.import_module(mine["run_module"]).CONFIG
        then = config_type.read_back(saved["config"])
    except (ImportError, AttributeError, KeyError, TypeError, ValueError):
        return False
    return json.loads(json.dumps(then)) == mine["config"]


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in label.lower()).strip("-").replace("--", "-")


def seeds_of(args, full: int = 3, times: int = 1) -> list[int]:
    """The seeds of an experiment: ``--seeds`` of them from ``--seed`` (default ``full``,
    1 with --quick), ``times`` as many for an agent cheap enough to run more (SAC at one
    update per step); the first of them are the other agents' seeds."""
    n = args.seeds if args.seeds is not None else (1 if args.quick else full)
    if n < 1:
        raise ValueError("--seeds must be >= 1")
    return [args.seed + i for i in range(times * n)]
