"""How a robot run is scored over seeds (the robot evaluation protocol, whose settings are
``robot.evaluation_protocol``): measures of one run's evaluation rows
(``driver.train_agent``'s metrics), and intervals of those measures over seeds.

The report measures trials to a good path, one run at a time. With many starts
(``RobotRunConfig.start="random"``, ``eval_starts="spread"``) an evaluation's success is a
rate, and a run is scored by:

* ``sustained_step``: when success first reached a threshold *and stayed there* (a run
  whose success touches 0.9 once and falls back has not learned the maze);
* ``success_auc``: the area under the success curve, a share of the budget, which rewards
  learning early and staying good;
* ``final_success``: the last evaluation's rate.

Over seeds, the interquartile mean (``iqm``) and the median, with percentile-bootstrap
intervals (``bootstrap_interval``, ``ratio_interval``): the statistics of rliable
(Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice"), written here in
a few lines of numpy rather than taken as a dependency. Every resample draws from
``stats.paired.bootstrap_generator(seed)``, the analysis stream of an experiment seed, so
an interval is repeatable.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..robot.evaluation_protocol import HOLD, THRESHOLD
from ..stats.paired import LEVEL, N_BOOTSTRAP, bootstrap_generator
from ..worlds.validation import integer, number

STATISTICS = ("median", "iqm")

def _values(rows: list[dict], key: str) -> np.ndarray:
    """``key`` of each row as floats (None as NaN, as ``curves.curve`` reads it)."""
    return np.array([np.nan if r[key] is None else r[key] for r in rows], dtype=float)


def sustained_step(rows: list[dict], threshold: float = 0.9, hold: int = 2,
                   key: str = "eval_success") -> float | None:
    """The real step of the first evaluation at which ``key`` reaches ``threshold`` and
    stays there: that evaluation and the next ``hold`` all >= ``threshold``. None if no
    evaluation does; a run that ends before ``hold`` more evaluations exist has not shown
    that it stays (DEVIATION, our choice: the report counts trials to a good path in one
    run; a noisy rate touches a threshold by chance, so touching it is not learning it). ``hold=0`` is the
    first evaluation at the threshold, ``curves.first_reaching``'s."""
    hold = integer("hold", hold, minimum=0)
    good = _values(rows, key) >= threshold  # NaN (no success measured) is never good
    for i in range(len(rows) - hold):
        if good[i:i + hold + 1].all():
            return float(rows[i]["step"])
    return None


def steps_or_budget(rows: list[dict], total_steps: int, threshold: float = 0.9, hold: int = 2,
                    key: str = "eval_success") -> tuple[float, bool]:
    """(steps, reached): ``sustained_step``, or ``total_steps`` for a run that never
    sustained the threshold -- a lower bound on its steps, as ``curves.steps_to``
    counts a run that never reached it. Medians and IQMs over seeds of these values are
    then lower bounds too where any run is unreached."""
    step = sustained_step(rows, threshold, hold, key)
    return (float(total_steps), False) if step is None else (step, True)


def reach(rows_per_seed: list[list[dict]], total_steps: int, threshold: float = THRESHOLD,
          hold: int = HOLD, x: str = "step") -> tuple[np.ndarray, np.ndarray]:
    """Per seed: ``x`` at the sustained evaluation (``sustained_step``) and whether it was
    sustained, as ``curves.steps_to`` gives them for the first evaluation at the
    threshold. A run that never sustains it counts its budget ``total_steps``
    (``steps_or_budget``), or, for another ``x`` (gradient "updates"), its last row's
    value: lower bounds both."""
    values, reached = [], []
    for rows in rows_per_seed:
        step, hit = steps_or_budget(rows, total_steps, threshold, hold)
        if x != "step":
            step = float(next(r for r in rows if r["step"] == step)[x]) if hit else float(rows[-1][x])
        values.append(step)
        reached.append(hit)
    return np.array(values), np.array(reached, dtype=bool)


def success_auc(rows: list[dict], total_steps: int, key: str = "eval_success") -> float:
    """The area under the success curve over the run's budget, divided by
    ``total_steps`` (so in [0, 1]): each evaluation's value holds until the next, the last
    one's until ``total_steps`` (a run stopped once solved keeps its last value, as
    ``curves.curve(hold_to=...)`` draws it). Before the first evaluation nothing is
    measured and nothing is counted (the driver evaluates at step 0, so nothing is lost).
    NaN where any evaluation measured no success (a task without ``is_success``)."""
    total_steps = number("total_steps", total_steps, low=0.0, low_open=True)
    if not rows:
        raise ValueError("success_auc needs at least one evaluation row")
    steps = np.clip(np.array([r["step"] for r in rows], dtype=float), 0.0, total_steps)
    if np.any(np.diff(steps) < 0):
        raise ValueError("the rows' steps must not decrease (rows in the order of the run)")
    widths = np.diff(np.append(steps, total_steps))
    return float(np.sum(widths * _values(rows, key)) / total_steps)


def final_success(rows: list[dict], key: str = "eval_success") -> float:
    """The last evaluation's success rate."""
    if not rows:
        raise ValueError("final_success needs at least one evaluation row")
    value = rows[-1][key]
    return float("nan") if value is None else float(value)


def _sample(values, name: str) -> np.ndarray:
    """Per-seed values as a finite 1-D float array of at least 2 runs (a bootstrap of one
    run has no spread to show); else ``ValueError``."""
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or len(x) < 2:
        raise ValueError(f"{name} must be a 1-D sample of at least 2 runs' values, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name} holds a value that is not finite: {x.tolist()}; a run that "
                         "never reached the threshold counts its budget (steps_or_budget)")
    return x


def _iqm_last_axis(x: np.ndarray) -> np.ndarray:
    """The interquartile mean along the last axis: sorted, int(n / 4) values cut from each
    end (``scipy.stats.trim_mean(x, 0.25)``, rliable's IQM), the rest averaged."""
    n = x.shape[-1]
    cut = int(0.25 * n)
    return np.sort(x, axis=-1)[..., cut:n - cut].mean(axis=-1)


def iqm(values) -> float:
    """The interquartile mean: the mean of the middle 50 % of the values (25 % trimmed
    from each end, ``int(n / 4)`` values, scipy's ``trim_mean`` and rliable's rule;
    fewer than 4 values: their mean). Robust to a few outlying seeds as the median is,
    but it uses half the values rather than one or two."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("iqm of no values")
    if not np.isfinite(x).all():
        raise ValueError(f"iqm of values that are not all finite: {x.tolist()}")
    return float(_iqm_last_axis(x))


def _statistic(statistic) -> Callable[[np.ndarray], np.ndarray]:
    """The statistic as a function of a (resamples, n) array, one value per row."""
    if callable(statistic):
        return lambda x: np.array([float(statistic(row)) for row in x])
    if statistic == "median":
        return lambda x: np.median(x, axis=-1)
    if statistic == "iqm":
        return _iqm_last_axis
    raise ValueError(f"statistic must be one of {', '.join(map(repr, STATISTICS))} or a "
                     f"function of a 1-D array, got {statistic!r}")


def _check_level(level) -> float:
    return number("level", level, 0.0, 1.0, low_open=True, high_open=True)


def _resampled(x: np.ndarray, stat, rng: np.random.Generator, n_bootstrap: int) -> np.ndarray:
    """``stat`` of ``n_bootstrap`` resamples of the runs, drawn with replacement."""
    return stat(x[rng.integers(0, len(x), size=(n_bootstrap, len(x)))])


def bootstrap_interval(values, statistic, seed: int, n_bootstrap: int = N_BOOTSTRAP,
                       level: float = LEVEL) -> dict:
    """``statistic`` ("median", "iqm" or a function of a 1-D array) of per-seed values,
    and its percentile-bootstrap interval at ``level``: the runs resampled with
    replacement ``n_bootstrap`` times (``stats.paired``'s analysis stream of ``seed``).
    Returns {"value", "ci": [low, high], "level", "n"}."""
    x = _sample(values, "values")
    stat, level = _statistic(statistic), _check_level(level)
    n_bootstrap = integer("n_bootstrap", n_bootstrap, minimum=1)
    boot = _resampled(x, stat, bootstrap_generator(seed), n_bootstrap)
    low, high = np.quantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return {"value": float(stat(x[None])[0]), "ci": [float(low), float(high)], "level": level,
            "n": len(x)}


def ratio_interval(a, b, seed: int, statistic="median", n_bootstrap: int = N_BOOTSTRAP,
                   level: float = LEVEL) -> dict:
    """statistic(a) / statistic(b) for two agents' per-seed values (for example MBPO's and
    SAC's steps to a sustained 0.9), and its percentile-bootstrap interval: each sample
    resampled on its own (the agents' runs are not paired), a's resamples first, from
    ``stats.paired``'s analysis stream of ``seed``. The values must be >= 0 and b's
    statistic > 0 in every resample (steps, seconds: a ratio of quantities that can be
    negative changes sign). Returns {"ratio", "ci": [low, high], "level", "n_a", "n_b"}."""
    x, y = _sample(a, "a"), _sample(b, "b")
    if (x < 0).any() or (y < 0).any():
        raise ValueError("ratio_interval needs values >= 0 (steps, seconds), "
                         f"got a={x.tolist()}, b={y.tolist()}")
    stat, level = _statistic(statistic), _check_level(level)
    n_bootstrap = integer("n_bootstrap", n_bootstrap, minimum=1)
    rng = bootstrap_generator(seed)
    top, bottom = _resampled(x, stat, rng, n_bootstrap), _resampled(y, stat, rng, n_bootstrap)
    if (bottom <= 0).any():
        raise ValueError(f"statistic(b) is 0 in some resamples of b={y.tolist()}: the ratio "
                         "has no interval (b's values must be > 0)")
    low, high = np.quantile(top / bottom, [(1 - level) / 2, (1 + level) / 2])
    return {"ratio": float(stat(x[None])[0] / stat(y[None])[0]), "ci": [float(low), float(high)],
            "level": level, "n_a": len(x), "n_b": len(y)}


def interval(values, statistic, seed: int) -> dict:
    """``bootstrap_interval``, or for a single run its value with ``ci`` None (a --quick
    run: one run has no spread to show)."""
    x = np.asarray(values, dtype=float)
    if len(x) >= 2:
        return bootstrap_interval(x, statistic, seed)
    return {"value": float(_statistic(statistic)(x[None])[0]), "ci": None, "level": LEVEL,
            "n": len(x)}


def ratio_of_medians(a, b, seed: int) -> dict:
    """``ratio_interval`` of the medians, or with ``ci`` None where either agent has a
    single run (no interval to draw)."""
    if min(len(a), len(b)) >= 2:
        return ratio_interval(a, b, seed)
    return {"ratio": float(np.median(a) / np.median(b)), "ci": None, "level": LEVEL,
            "n_a": len(a), "n_b": len(b)}


def summary(rows_per_seed: list[list[dict]], total_steps: int, seed: int,
            threshold: float = THRESHOLD, hold: int = HOLD) -> dict:
    """One agent's runs scored as the protocol asks: "real steps to a *sustained* 0.9 ..., the
    area under the success curve, and final success; summarise over seeds with the median
    or interquartile mean and a stratified-bootstrap 95% interval". Each measure as
    {"runs": per seed, "median": interval, "iqm": interval}; steps of a run that never
    sustained the threshold are its budget (``reached`` False: a lower bound). The
    bootstrap draws from the analysis stream of the experiment ``seed``."""
    steps, reached = reach(rows_per_seed, total_steps, threshold, hold)
    measures = {"steps_to_sustained": steps,
                "success_auc": np.array([success_auc(r, total_steps) for r in rows_per_seed]),
                "final_success": np.array([final_success(r) for r in rows_per_seed])}
    out = {"threshold": threshold, "hold": hold, "total_steps": total_steps,
           "reached": reached.tolist()}
    for name, values in measures.items():
        out[name] = {"runs": values.tolist(), "median": interval(values, "median", seed),
                     "iqm": interval(values, "iqm", seed)}
    return out


def describe_interval(result: dict, digits: int = 0) -> str:
    """A statistic (or ratio) and its interval as text: "1234 (bootstrap 95 % interval
    [900, 1500])"; without an interval, the value and why."""
    value = result["ratio"] if "ratio" in result else result["value"]
    if result["ci"] is None:
        return f"{value:.{digits}f} (one run: no interval)"
    low, high = result["ci"]
    return (f"{value:.{digits}f} (bootstrap {100 * result['level']:.0f} % interval "
            f"[{low:.{digits}f}, {high:.{digits}f}])")
