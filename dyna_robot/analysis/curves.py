"""Learning curves of robot runs summarised over seeds: each run's rows on a common grid
(``curve``), steps to a threshold, the rows as the JSON's columns and back, the runs'
measured times kept apart from their numbers, and the curves drawn as mean and min-max
bands over seeds."""

from __future__ import annotations

import numpy as np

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
