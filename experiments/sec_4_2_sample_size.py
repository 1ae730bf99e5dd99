"""Report §4.2 "Sample Size" and §4 "each training sample once" (no figures in the report).

In the Dyna loop the network's training set is whatever the robot's walks produced:
"The number of samples has ranged from 120 to 3360" (§4.2). Two claims about it:

1. "we did look at the absolute error levels to insure that the error decreases as the
   sample size increases. This behavior was observed as expected." (§4.2)
2. "It has been found (by experimentation) that it is sufficient to show each training
   sample to the network once. ... The final algorithm essentially learns the world
   model on line." (§4)

Protocol of §4.2 with the report's final network (representation 4, 5 hidden units,
ETA = 0.05, MOM = 0.5): for SAMPLES from 120 to 3360 (nested: each training set is the
start of one longer walk), the error after one cycle (each sample shown once, "on line")
and after many cycles. DEVIATION: "many" is 40 cycles here, 134 400 presentations at
SAMPLES = 3360 (the report does not say how many it used).

Every verdict is decided on a 95% interval over seeds (each seed's six training sets are
the starts of one walk, so sizes are compared within a seed).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import add_network_arguments, network_scale, setting_config
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule, sized
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks
from dyna_robot.infra.plotting import PALETTE, band, save, subplots

SAMPLE_SIZES = (120, 240, 480, 960, 1920, 3360)
QUICK_SIZES = (120, 240, 480)
MANY_CYCLES = 40


def run(args) -> dict:
    seeds, cycles = network_scale(args, full_cycles=MANY_CYCLES)
    sizes = sized(args, quick=QUICK_SIZES, full=SAMPLE_SIZES)
    settings = [NetworkSetting(samples=n, label=f"SAMPLES = {n}") for n in sizes]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 sample size"))
    many_miss = curves.median("test_miss")[:, -1]
    claims = [the_error_falls_with_the_sample_size(sizes, cycles, curves.test_err[:, :, -1],
                                                   many_miss, args.seed),
              one_pass_is_enough(sizes, cycles, curves, args.seed)]
    return {"series": {"sizes": list(sizes), "curves": curves.series()},
            "config": setting_config(settings, seeds, cycles), "claims": claims}


def plot(record, path):
    series = record["series"]
    sizes, curves = series["sizes"], series["curves"]
    cycles = np.asarray(curves["cycles"])
    fig, axes = subplots(1, 3, width=13.0, height=4.0)
    for j, (measure, name) in enumerate((("test_err", "test err (squared)"),
                                         ("test_miss", "test miss"))):
        ax = axes[0, j]
        for k, (at, label) in enumerate(((1, "after one cycle (on line)"),
                                         (len(cycles) - 1, f"after {cycles[-1]} cycles"))):
            m = [curves[f"SAMPLES = {n}"][measure] for n in sizes]
            band(ax, sizes, [v["mean"][at] for v in m], [v["p25"][at] for v in m],
                 [v["p75"][at] for v in m], label, PALETTE[k])
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes], minor=False)
        ax.set_xticks([], minor=True)
        ax.set_xlabel("SAMPLES (training walk length)")
        ax.set_title(f"{name} against the sample size")
    axes[0, 0].legend()
    ax = axes[0, 2]
    for color, n in zip(PALETTE, sizes):
        m = curves[f"SAMPLES = {n}"]["test_miss"]
        band(ax, cycles, m["mean"], m["p25"], m["p75"], f"SAMPLES = {n}", color)
    ax.set_xlabel("training cycle")
    ax.set_title("test miss per cycle")
    ax.legend(fontsize=7)
    n_seeds = len(curves[f"SAMPLES = {sizes[0]}"]["test_err"]["final"])
    fig.suptitle(f"§4.2: error against the sample size, one pass against many "
                 f"(5 hidden, ETA = 0.05, MOM = 0.5; {n_seeds} seeds, band 25-75%)", fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------

def ranks(values) -> np.ndarray:
    """Ranks along the last axis, 0..n-1, ties sharing their mean rank (numpy only: scipy
    need not be installed)."""
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, axis=-1, kind="stable")
    r = np.empty_like(values)
    np.put_along_axis(r, order, np.broadcast_to(np.arange(values.shape[-1], dtype=float),
                                                values.shape), axis=-1)
    for row in np.ndindex(values.shape[:-1]):  # average the ranks of ties
        v = values[row]
        for u in np.unique(v):
            tied = v == u
            if tied.sum() > 1:
                r[row][tied] = r[row][tied].mean()
    return r


def spearman_rows(x, y) -> np.ndarray:
    """Spearman's rho of ``x`` with each row of ``y`` (a row with no spread gives 0)."""
    rx, ry = ranks(x), ranks(y)
    rx, ry = rx - rx.mean(), ry - ry.mean(axis=-1, keepdims=True)
    norm = np.sqrt((rx ** 2).sum() * (ry ** 2).sum(axis=-1))
    return np.where(norm > 0, (ry * rx).sum(axis=-1) / np.where(norm > 0, norm, 1), 0.0)


# report §4.2: "we did look at the absolute error levels to insure that the error decreases
# as the sample size increases. This behavior was observed as expected." A trend, not a
# fall at every step: per seed Spearman's rho of the test error (after many cycles) with
# the sample size, and the interval of its mean over seeds below 0.
MORE_IS_BETTER = Rule(below("rho", 0, "the per-seed rank correlation of the test error with the "
                            "sample size is negative (the 95% interval of its mean over seeds "
                            "below {threshold})"))


def the_error_falls_with_the_sample_size(sizes, cycles, test_err, many_miss, seed: int) -> dict:
    """1. The error falls as the sample size grows."""
    rho = spearman_rows(sizes, test_err.T)  # test_err: (size, seed) -> one rho per seed
    measured = {"rho": intervals.mean(rho, seed, unit="Spearman's rho, test error with size")}
    many_err = np.median(test_err, axis=1)
    return claim_by_rule(
        "The error decreases as the sample size increases.",
        MORE_IS_BETTER, measured,
        f"test error after {cycles} cycles (median over seeds) " + ", ".join(
            f"{n}: {e:.3f}" for n, e in zip(sizes, many_err))
        + f"; per-seed rank correlation with the size negative on {int(np.sum(rho < 0))} of "
          f"{len(rho)} seeds; test miss " + ", ".join(
            f"{n}: {100 * m:.1f}%" for n, m in zip(sizes, many_miss)))


# report §4: "It has been found (by experimentation) that it is sufficient to show each
# training sample to the network once." Per size, paired over seeds: one cycle's test miss
# is close to many cycles' (DEVIATION: within 5% of the test samples, the interval of
# once - many below +0.05) and it has learned something (DEVIATION: at least 2% of the test
# samples below the trivial 'the robot always moves', the interval of trivial - once above
# 0.02; else both may just have learned nothing). Partly: so at every size >= 960 (the
# long walks of the Dyna loop).
CLOSE, LEARNED, LARGE = 0.05, 0.02, 960


def _one_pass_tests(sizes):
    return [all_of(below(f"once - many {n}", CLOSE, "below {threshold}"),
                   above(f"trivial - once {n}", LEARNED, "above {threshold}"),
                   sentence=f"SAMPLES = {n}") for n in sizes]


def one_pass_rule(sizes) -> Rule:
    large = [n for n in sizes if n >= LARGE]
    return Rule(
        reproduced=all_of(*_one_pass_tests(sizes), sentence=(
            f"at every size one cycle's test miss is less than {CLOSE:.0%} of the test samples "
            f"above many cycles' and more than {LEARNED:.0%} of them below 'always moves' (95% "
            "intervals of the paired differences over seeds)")),
        partly=all_of(*_one_pass_tests(large), sentence=f"so at every size >= {LARGE} (long walks)")
        if large else None)


def one_pass_is_enough(sizes, cycles, curves, seed: int) -> dict:
    """2. One pass over the samples is enough."""
    once, many = curves.test_miss[:, :, 1], curves.test_miss[:, :, -1]  # (size, seed)
    trivial = curves.always_moves_miss
    measured = {}
    for i, n in enumerate(sizes):
        measured[f"once - many {n}"] = intervals.difference(
            paired_difference(once[i], many[i], seed), unit="test miss")
        measured[f"trivial - once {n}"] = intervals.difference(
            paired_difference(trivial[i], once[i], seed), unit="test miss")
    rule = one_pass_rule(sizes)
    # the headline: the size whose 'learned' interval is least clear
    weakest = min(sizes, key=lambda n: measured[f"trivial - once {n}"]["interval"][0])
    return claim_by_rule(
        "Showing each training sample to the network once is sufficient.",
        rule, measured,
        f"test miss after one cycle / after {cycles} / of 'the robot always moves' (medians over "
        "seeds): " + ", ".join(
            f"{n}: {100 * np.median(o):.1f}% / {100 * np.median(m):.1f}% / {100 * np.median(t):.1f}%"
            for n, o, m, t in zip(sizes, once, many, trivial))
        + "; 'always moves' minus one cycle, paired over seeds: " + "; ".join(
            f"{n}: {intervals.describe(measured[f'trivial - once {n}'], 3)}" for n in sizes)
        + f"; headline: SAMPLES = {weakest}, the least clear",
        measure=f"trivial - once {weakest}")


EXPERIMENT = Experiment(
    name="sec_4_2_sample_size", report_figure="§4.2 (no figure)",
    title="World-model network: error against sample size; one pass against many cycles",
    run=run, plot=plot, add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
