"""Learning curves of robot runs drawn as the mean over seeds and a min-max band
(``analysis.curves`` puts each run's rows on a common grid)."""

from __future__ import annotations

import numpy as np

from ..analysis.curves import curve, rows_of
from .plotting import PALETTE, band


def band_over_seeds(ax, runs: list[dict], key: str, label: str, color: str, x: str = "step") -> None:
    """The runs' ``key`` (each a ``columns`` dict) against ``x``: the mean over seeds as a
    line, their min-max as a band, where any seed measured it (no loss before the first
    update, no finished training trial at step 0)."""
    grid, values = curve([rows_of(r) for r in runs], key, x=x)
    measured = np.isfinite(values).any(axis=0)
    grid, values = grid[measured], values[:, measured]
    band(ax, grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0), np.nanmax(values, axis=0),
         f"{label} ({len(runs)} seeds)", color)


def plot_success(axes, series: dict, threshold: float, xs=("step", "cpu_s")) -> None:
    """Evaluation success against each of ``xs`` (one axis each), per agent: the mean over
    seeds as a line, min-max as a band."""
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
