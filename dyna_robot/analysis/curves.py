"""Learning curves of robot runs summarised over seeds: each run's rows on a common grid
(``curve``), steps to a threshold, the rows as the JSON's columns and back, the runs'
measured times kept apart from their numbers (``infra.run_curves`` draws them)."""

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
