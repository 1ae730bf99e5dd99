"""What the robot experiment scripts share (MBPO, MPC, Dreamer): runs as (configuration,
seed) through the sweep runner, and their learning curves summarised over seeds.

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

import numpy as np

from ..infra.experiment import FIGURES_DIR, output_dir
from ..store.output import start_afresh
from ..infra.sweep import Run, run_sweep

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


def curve(rows_per_seed: list[list[dict]], key: str, x: str = "step", grid=None,
          hold_to: float | None = None):
    """Each seed's ``key`` against ``x``, as a step function on a common grid: (grid,
    values (seeds, len(grid))). NaN after a run's last row, or, with ``hold_to``, its
    last value up to there (runs stopped once solved, ``stop_return``)."""
    if grid is None:
        grid = np.unique(np.concatenate([[r[x] for r in rows] for rows in rows_per_seed]))
    values = np.full((len(rows_per_seed), len(grid)), np.nan)
    for i, rows in enumerate(rows_per_seed):
        xs = np.array([r[x] for r in rows], dtype=float)
        ys = np.array([np.nan if r[key] is None else r[key] for r in rows], dtype=float)
        at = np.searchsorted(xs, grid, side="right") - 1  # the latest measurement so far
        ok = (at >= 0) & (grid <= max(xs[-1], -np.inf if hold_to is None else hold_to))
        values[i, ok] = ys[at[ok]]
    return np.asarray(grid, dtype=float), values


def first_reaching(rows: list[dict], threshold: float = 0.9, key: str = "eval_success"):
    """The first row whose ``key`` reaches ``threshold``, or None."""
    return next((r for r in rows if r[key] is not None and r[key] >= threshold), None)


def steps_to(rows_per_seed, threshold: float = 0.9, x: str = "step", key: str = "eval_success"):
    """Per seed: ``x`` at the first evaluation whose ``key`` reaches the threshold, and
    whether it was reached (if not, the run's last ``x``: a lower bound)."""
    values, reached = [], []
    for rows in rows_per_seed:
        hit = first_reaching(rows, threshold, key)
        values.append(float(hit[x]) if hit else float(rows[-1][x]))
        reached.append(hit is not None)
    return np.array(values), np.array(reached)


def band_over_seeds(ax, runs: list[dict], key: str, label: str, color: str, x: str = "step") -> None:
    """The runs' ``key`` (each a ``columns`` dict) against ``x``: the mean over seeds as a
    line, their min-max as a band, where any seed measured it (no loss before the first
    update, no finished training trial at step 0)."""
    from ..infra.plotting import band  # plotting only where a figure is drawn

    grid, values = curve([rows_of(r) for r in runs], key, x=x)
    measured = np.isfinite(values).any(axis=0)
    grid, values = grid[measured], values[:, measured]
    band(ax, grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0), np.nanmax(values, axis=0),
         f"{label} ({len(runs)} seeds)", color)


def wall_distance(maze, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance (cells) from points to the nearest wall or obstacle face."""
    n_rows, n_cols = maze.shape
    best = np.minimum.reduce([x, y, n_cols - x, n_rows - y])
    for r, c in zip(*np.nonzero(maze.obstacles)):
        dx = np.maximum.reduce([c - x, np.zeros_like(x), x - (c + 1)])
        dy = np.maximum.reduce([r - y, np.zeros_like(y), y - (r + 1)])
        best = np.minimum(best, np.hypot(dx, dy))
    return best


def seeds_of(args, full: int = 3, times: int = 1) -> list[int]:
    """The seeds of an experiment: ``--seeds`` of them from ``--seed`` (default ``full``,
    1 with --quick), ``times`` as many for an agent cheap enough to run more (SAC at one
    update per step); the first of them are the other agents' seeds."""
    n = args.seeds if args.seeds is not None else (1 if args.quick else full)
    if n < 1:
        raise ValueError("--seeds must be >= 1")
    return [args.seed + i for i in range(times * n)]


def columns(rows_per_seed: list[list[dict]], keys) -> list[dict]:
    """Each run's rows as columns, {key: [value per row]}: how the JSON stores a curve."""
    return [{k: [r[k] for r in rows] for k in keys} for rows in rows_per_seed]


TIMING_KEYS = ("cpu_s", "wall_s")  # machine-dependent: kept out of the series


def timing_of(rows_per_agent: dict) -> dict:
    """The measured times of every run, {label: {"runs": [{"step", "cpu_s", "wall_s"}]}}:
    what an experiment returns as ``timing`` (the JSON keeps it in ``runtime.measured``,
    apart from the numbers two runs with the same seed share)."""
    return {label: {"runs": columns(v, ("step",) + TIMING_KEYS)} for label, v in rows_per_agent.items()}


def with_timing(record: dict) -> dict:
    """The record's series with each run's measured times put back beside its steps, for
    plotting against compute (a record written before the times moved keeps its own)."""
    measured = record.get("runtime", {}).get("measured", {})
    series = {}
    for label, s in record["series"].items():
        runs = [dict(r) for r in s["runs"]]
        for r, t in zip(runs, measured.get(label, {}).get("runs", [])):
            r.update({k: t[k] for k in TIMING_KEYS if k in t})
        series[label] = {**s, "runs": runs}
    return series


def rows_of(run_columns: dict) -> list[dict]:
    """The inverse of ``columns`` for one run."""
    return [dict(zip(run_columns, values)) for values in zip(*run_columns.values())]


def plot_success(axes, series: dict, threshold: float, xs=("step", "cpu_s")) -> None:
    """Evaluation success against each of ``xs`` (one axis each), per agent: the mean over
    seeds as a line, min-max as a band."""
    from ..infra.plotting import PALETTE, band

    labels = {"step": "real environment steps", "cpu_s": "CPU seconds"}
    for color, (label, s) in zip(PALETTE * 2, series.items()):
        runs = [rows_of(r) for r in s["runs"]]
        for ax, x in zip(axes, xs):
            grid, values = curve(runs, "eval_success", x=x)
            band(ax, grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0),
                 np.nanmax(values, axis=0), f"{label} ({len(runs)} seeds)", color)
    for ax, x in zip(axes, xs):
        ax.axhline(threshold, color="0.3", ls=":", lw=1)
        ax.set_xlabel(labels.get(x, x))
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.03, 1.03)
    axes[0].legend(loc="lower right", fontsize=8)
