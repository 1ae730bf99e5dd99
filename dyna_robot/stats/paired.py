"""Paired comparisons over seeds: is an effect beyond seed-to-seed noise?

Two settings run on the same seeds (the same random walks, the same initial draws where
they share them) give paired values a_s, b_s. A claim that "a is higher than b" is
reproduced only with a paired-seed *majority* (a_s > b_s on more than half of the seeds)
*and* an effect larger than the seed-to-seed spread: the percentile-bootstrap 95%
interval of the mean paired difference (seeds resampled with replacement) must exclude 0.

Settings run on different draws (lanes of one batch) are compared with
``independent_difference``: the same two tests, over all pairs of runs and with each
sample resampled on its own.

The bootstrap draws from a stream of its own, a child of the experiment's seed reserved
for this analysis, so the interval is repeatable and no run's draws are reused.
"""

from __future__ import annotations

import numpy as np

BOOTSTRAP_KEY = 0xB007  # the spawn key of the analysis stream (a child of the seed)
N_BOOTSTRAP = 10_000
LEVEL = 0.95


def bootstrap_generator(seed: int) -> np.random.Generator:
    """The analysis stream of an experiment seed: independent of every run's streams."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(BOOTSTRAP_KEY,)))


def paired_difference(a, b, seed: int, n_bootstrap: int = N_BOOTSTRAP, level: float = LEVEL) -> dict:
    """a - b per seed: the mean, the shares of seeds where a > b and a < b, and the
    bootstrap interval of the mean difference at ``level``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or len(a) < 2:
        raise ValueError(f"need two paired 1-D samples of at least 2 seeds, got {a.shape}, {b.shape}")
    d = a - b
    rng = bootstrap_generator(seed)
    means = d[rng.integers(0, len(d), size=(n_bootstrap, len(d)))].mean(axis=1)
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return {"mean": float(d.mean()), "higher": float(np.mean(d > 0)), "lower": float(np.mean(d < 0)),
            "ci": [float(low), float(high)], "level": level, "seeds": len(d)}


def independent_difference(a, b, seed: int, n_bootstrap: int = N_BOOTSTRAP,
                           level: float = LEVEL) -> dict:
    """mean(a) - mean(b) for two settings run on *different* draws (not paired seeds): the
    shares of all (a_i, b_j) pairs with a_i > b_j and a_i < b_j (the majority test), and
    the bootstrap interval of the difference of means, each sample resampled on its own.
    The same keys as ``paired_difference``, so ``describe`` and ``beyond_noise`` apply."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or b.ndim != 1 or len(a) < 2 or len(b) < 2:
        raise ValueError(f"need two 1-D samples of at least 2 runs, got {a.shape}, {b.shape}")
    rng = bootstrap_generator(seed)
    means = (a[rng.integers(0, len(a), size=(n_bootstrap, len(a)))].mean(axis=1)
             - b[rng.integers(0, len(b), size=(n_bootstrap, len(b)))].mean(axis=1))
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    d = a[:, None] - b[None, :]
    return {"mean": float(a.mean() - b.mean()), "higher": float(np.mean(d > 0)),
            "lower": float(np.mean(d < 0)), "ci": [float(low), float(high)], "level": level,
            "seeds": f"{len(a)} and {len(b)} independent", "paired": False}


def describe(diff: dict, unit: str = "") -> str:
    """The paired difference in words, for a claim's evidence."""
    low, high = diff["ci"]
    if diff.get("paired", True):
        return (f"paired difference {diff['mean']:+.3f}{unit} (95% interval {low:+.3f} to "
                f"{high:+.3f}), higher on {100 * diff['higher']:.0f}% and lower on "
                f"{100 * diff['lower']:.0f}% of {diff['seeds']} seeds")
    return (f"difference of means {diff['mean']:+.3f}{unit} (95% interval {low:+.3f} to "
            f"{high:+.3f}; {diff['seeds']} runs), higher in {100 * diff['higher']:.0f}% and "
            f"lower in {100 * diff['lower']:.0f}% of all pairs of runs")


def beyond_noise(diff: dict) -> bool:
    """A paired-seed majority and an interval that excludes 0, in the same direction."""
    low, high = diff["ci"]
    return (diff["higher"] > 0.5 and low > 0) or (diff["lower"] > 0.5 and high < 0)
