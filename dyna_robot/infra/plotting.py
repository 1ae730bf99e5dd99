"""One house style for every figure: matplotlib without a screen, one palette, one saver."""

from __future__ import annotations

import io

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are files; no display is needed or assumed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..store.output import write_atomic  # noqa: E402

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")

plt.rcParams.update({
    "figure.dpi": 110,
    "savefig.dpi": 110,
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.frameon": False,
})


def subplots(nrows: int = 1, ncols: int = 1, width: float = 6.4, height: float = 4.0, **kw):
    return plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kw)


def band(ax, x, mean, lo, hi, label: str, color: str):
    """A mean as a line with a spread (e.g. the 25-75% range of the runs) as a band."""
    ax.plot(x, mean, color=color, lw=1.6, label=label)
    ax.fill_between(x, lo, hi, color=color, alpha=0.18, lw=0)


def mean_band(ax, x, runs, label: str, color: str):
    """Mean over runs (rows) as a line, the 25-75% range of the runs as a band."""
    runs = np.asarray(runs, dtype=float)
    lo, hi = np.percentile(runs, [25, 75], axis=0)
    band(ax, x, runs.mean(axis=0), lo, hi, label, color)


def save(fig, path: Path):
    """Draw ``fig`` into ``path`` (its suffix names the format), whole or not at all."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    buffer = io.BytesIO()
    # no timestamp in the PNG's metadata, so the same numbers give the same file
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", metadata={"Software": None})
    plt.close(fig)
    write_atomic(path, buffer.getvalue())
