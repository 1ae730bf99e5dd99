"""A claim's measurement with its 95% interval and its n: what a verdict is decided on.

Every claim of a report experiment carries one *measure*: a plain dict

    {"value": 0.4, "interval": [0.25, 0.58], "n": 30, "method": "Wilson", "unit": "share of runs"}

made by one of the functions below, so the JSON says how sure the number is and a rule
(``rules.share_above``, ``rules.interval_above``, ...) can decide on the interval, not on
the point value. A verdict that a reviewer reruns with another master seed must come out
the same; a point value that sits inside its own noise cannot promise that, its interval
can (a straddling interval gives the verdict ``inconclusive``).

- ``share``: a share of runs (k of n), with the Wilson score interval: it stays inside
  [0, 1] and keeps its coverage at small n and at shares near 0 or 1, where the normal
  approximation does not.
- ``mean``: the mean of n runs, with the percentile bootstrap (runs resampled).
- ``difference``: a paired or independent difference from ``stats.paired``, as a measure.
- ``rank_correlation``, ``rank_correlation_weakening``: Spearman's rank correlation of
  two measures over runs, and how much weaker it is with another measure on the same runs
  (the percentile bootstrap, runs resampled, re-ranked in every resample).
- ``exact``: a number that does not vary from run to run (a property of the maze, of the
  code): its interval is the number itself, n = 1.
- ``runs_to_decide``: how many runs the interval would need, at the observed effect, to
  clear a threshold (said beside an ``inconclusive`` verdict).
"""

from __future__ import annotations

import math

import numpy as np

from .paired import LEVEL, N_BOOTSTRAP, bootstrap_generator

Z_95 = 1.959963984540054  # the standard normal's 97.5% quantile: a two-sided 95% interval


def wilson(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a share k / n."""
    if n <= 0:
        raise ValueError(f"a share needs n >= 1 runs, got {n}")
    if not 0 <= k <= n:
        raise ValueError(f"a share needs 0 <= k <= n, got k = {k}, n = {n}")
    if k == 0 or k == n:  # the closed form, exactly 0 or 1 at the end it touches
        bound = n / (n + z * z)
        return (0.0, 1 - bound) if k == 0 else (bound, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def share(hits, n: int | None = None, unit: str = "share of runs") -> dict:
    """A share of runs: ``hits`` a boolean array (one entry a run), or a count with ``n``."""
    if n is None:
        hits = np.asarray(hits, dtype=bool).ravel()
        k, n = int(hits.sum()), int(hits.size)
    else:
        k, n = int(hits), int(n)
    low, high = wilson(k, n)
    return {"value": k / n, "interval": [low, high], "n": n, "k": k, "method": "Wilson",
            "unit": unit}


def mean(values, seed: int, unit: str = "", n_bootstrap: int = N_BOOTSTRAP,
         level: float = LEVEL) -> dict:
    """The mean of n runs, with the percentile-bootstrap interval (runs resampled with
    replacement, from the analysis stream of ``seed``)."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size < 2:
        raise ValueError(f"a mean's interval needs at least 2 runs, got {v.size}")
    rng = bootstrap_generator(seed)
    means = v[rng.integers(0, v.size, size=(n_bootstrap, v.size))].mean(axis=1)
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return {"value": float(v.mean()), "interval": [float(low), float(high)], "n": int(v.size),
            "method": "bootstrap", "unit": unit}


def difference(diff: dict, unit: str = "") -> dict:
    """A difference of ``stats.paired`` (paired or independent) as a measure."""
    n = diff["seeds"]
    if isinstance(n, str):  # "10 and 10 independent"
        n = int(sum(int(w) for w in n.split() if w.isdigit()))
    method = "paired bootstrap" if diff.get("paired", True) else "independent bootstrap"
    return {"value": float(diff["mean"]), "interval": [float(x) for x in diff["ci"]], "n": int(n),
            "method": method, "unit": unit, "higher": diff["higher"], "lower": diff["lower"]}


def average_ranks(values: np.ndarray) -> np.ndarray:
    """The average ranks (1-based, ties share their mean rank) of each row of the 2-d
    ``values``: counted per distinct value, so a row of n values costs n, not n^2."""
    values = np.asarray(values, dtype=float)
    unique, index = np.unique(values, return_inverse=True)
    index = index.reshape(values.shape)
    rows, k = values.shape[0], unique.size
    counts = np.bincount((np.arange(rows)[:, None] * k + index).ravel(),
                         minlength=rows * k).reshape(rows, k).astype(float)
    below = np.cumsum(counts, axis=1) - counts  # how many values lie below each distinct one
    ranks = below + (counts + 1) / 2
    return np.take_along_axis(ranks, index, axis=1)


def _spearman_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman's correlation of each row pair of ``x`` and ``y`` (0 where one is constant);
    1-d arrays are one row."""
    if x.ndim == 1:
        return _spearman_rows(x[None], y[None])[0]
    rx, ry = average_ranks(x), average_ranks(y)
    rx, ry = rx - rx.mean(axis=-1, keepdims=True), ry - ry.mean(axis=-1, keepdims=True)
    norm = np.sqrt((rx ** 2).sum(axis=-1) * (ry ** 2).sum(axis=-1))
    return np.divide((rx * ry).sum(axis=-1), norm, out=np.zeros(norm.shape), where=norm > 0)


def _bootstrap_spearman(x, ys, seed: int, n_bootstrap: int, chunk: int = 500) -> np.ndarray:
    """(n_bootstrap, len(ys)) correlations of x with each of ``ys``, runs resampled
    together (the same resample for every y)."""
    rng = bootstrap_generator(seed)
    out = []
    for start in range(0, n_bootstrap, chunk):
        index = rng.integers(0, x.size, size=(min(chunk, n_bootstrap - start), x.size))
        out.append(np.stack([_spearman_rows(x[index], y[index]) for y in ys], axis=1))
    return np.concatenate(out)


def _paired_runs(*arrays) -> list[np.ndarray]:
    arrays = [np.asarray(a, dtype=float).ravel() for a in arrays]
    if len({a.size for a in arrays}) != 1:
        raise ValueError(f"a rank correlation needs one value per run in each measure, got "
                         f"{[a.size for a in arrays]}")
    if arrays[0].size < 3:
        raise ValueError(f"a rank correlation's interval needs at least 3 runs, got {arrays[0].size}")
    return arrays


def rank_correlation(x, y, seed: int, unit: str = "Spearman's rank correlation",
                     n_bootstrap: int = N_BOOTSTRAP, level: float = LEVEL) -> dict:
    """Spearman's rank correlation of ``x`` and ``y`` over runs, with the percentile
    bootstrap interval (runs resampled, from the analysis stream of ``seed``)."""
    x, y = _paired_runs(x, y)
    boot = _bootstrap_spearman(x, [y], seed, n_bootstrap)[:, 0]
    low, high = np.quantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return {"value": float(_spearman_rows(x, y)), "interval": [float(low), float(high)],
            "n": int(x.size), "method": "bootstrap", "unit": unit}


def rank_correlation_weakening(x, y_before, y_after, seed: int,
                               unit: str = "|rho before| - |rho after|",
                               n_bootstrap: int = N_BOOTSTRAP, level: float = LEVEL) -> dict:
    """|rho(x, y_before)| - |rho(x, y_after)| on the same runs (above 0: the dependence on
    x weakens), with the percentile bootstrap interval (each resample of runs used for both
    correlations)."""
    x, y_before, y_after = _paired_runs(x, y_before, y_after)
    boot = _bootstrap_spearman(x, [y_before, y_after], seed, n_bootstrap)
    weakening = np.abs(boot[:, 0]) - np.abs(boot[:, 1])
    low, high = np.quantile(weakening, [(1 - level) / 2, (1 + level) / 2])
    value = float(abs(_spearman_rows(x, y_before)) - abs(_spearman_rows(x, y_after)))
    return {"value": value, "interval": [float(low), float(high)], "n": int(x.size),
            "method": "paired bootstrap", "unit": unit}


def exact(value: float, unit: str = "", why: str = "deterministic") -> dict:
    """A number that is the same on every run: its own interval, n = 1."""
    return {"value": float(value), "interval": [float(value), float(value)], "n": 1,
            "method": f"exact ({why})", "unit": unit}


def is_measure(obj) -> bool:
    return isinstance(obj, dict) and "interval" in obj and "n" in obj and "value" in obj


def runs_to_decide(measure: dict, threshold: float, cap: int = 100_000) -> int | None:
    """The number of runs whose interval, at the observed value, would lie wholly on one
    side of ``threshold``; None where no number of runs would (the value is the threshold)
    or the measure has no spread to scale (an exact number)."""
    value, (low, high), n = measure["value"], measure["interval"], measure["n"]
    if value == threshold or measure["method"].startswith("exact"):
        return None
    if measure["method"] == "Wilson":
        for m in _grid(n, cap):
            lo, hi = wilson(round(value * m), m)
            if lo > threshold or hi < threshold:
                return m
        return None
    # bootstrap intervals narrow as 1 / sqrt(n); the half that faces the threshold is the
    # one that must shrink past it (a skewed interval's two halves differ)
    half = value - low if threshold < value else high - value
    needed = max(n + 1, math.ceil(n * (half / abs(value - threshold)) ** 2))
    return needed if needed <= cap else None


def _grid(n: int, cap: int):
    """n, n + 1, ... then coarser steps up to ``cap``: the search grid of runs_to_decide."""
    m = max(n, 1)
    while m <= cap:
        yield m
        m += max(1, m // 20)


def describe(measure: dict, digits: int = 2) -> str:
    """``0.40 [0.25, 0.58], n = 30 (Wilson)``"""
    low, high = measure["interval"]
    fmt = f"{{:.{digits}f}}"
    if measure["method"].startswith("exact"):
        return f"{fmt.format(measure['value'])} ({measure['method']})"
    return (f"{fmt.format(measure['value'])} [{fmt.format(low)}, {fmt.format(high)}], "
            f"n = {measure['n']} ({measure['method']})")
