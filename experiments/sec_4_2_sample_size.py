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
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import PALETTE, band, save, subplots

SAMPLE_SIZES = (120, 240, 480, 960, 1920, 3360)
QUICK_SIZES = (120, 240, 480)
MANY_CYCLES = 40


# -- the claims, each with its rule ---------------------------------------------------------
# verdicts use medians over seeds

MORE_IS_BETTER = Rule(
    reproduced=Test("it falls at every step", lambda m: bool(np.all(np.diff(m["errors"]) < 0))),
    partly=Test("the rank correlation is negative", lambda m: m["rho"] < 0))


def the_error_falls_with_the_sample_size(sizes, cycles, many_err, many_miss) -> dict:
    """1. The error falls as the sample size grows."""
    rho = spearman(sizes, many_err)
    return claim_by_rule(
        "The error decreases as the sample size increases.",
        MORE_IS_BETTER, {"errors": many_err, "rho": rho},
        f"test error after {cycles} cycles (median) " + ", ".join(
            f"{n}: {e:.3f}" for n, e in zip(sizes, many_err))
        + f" (rank correlation with the size {rho:+.2f}); test miss " + ", ".join(
            f"{n}: {100 * m:.1f}%" for n, m in zip(sizes, many_miss)))


def _one_pass_suffices(m, close, learned):
    """Per size: one cycle's test miss is within ``close`` of many cycles' and at least
    ``learned`` below the trivial 'the robot always moves' (else both may just have
    learned nothing)."""
    return (m["once"] - m["many"] <= close) & (m["once"] <= m["trivial"] - learned)


ONE_PASS = Rule(
    reproduced=Test("at every size one cycle's test miss is at most {close:.0%} of the test "
                    "samples above many cycles' and at least {learned:.0%} of them below "
                    "'always moves'",
                    lambda m, close, learned: _one_pass_suffices(m, close, learned).all(),
                    close=0.05, learned=0.02),
    partly=Test("so at every size >= {large} (long walks)",
                lambda m, large, close, learned: (np.asarray(m["sizes"]) >= large).any()
                and _one_pass_suffices(m, close, learned)[np.asarray(m["sizes"]) >= large].all(),
                large=960, close=0.05, learned=0.02))


def one_pass_is_enough(sizes, cycles, once_miss, many_miss, trivial) -> dict:
    """2. One pass over the samples is enough."""
    return claim_by_rule(
        "Showing each training sample to the network once is sufficient.",
        ONE_PASS, {"sizes": sizes, "once": once_miss, "many": many_miss, "trivial": trivial},
        f"test miss after one cycle / after {cycles} / of 'the robot always moves': " + ", ".join(
            f"{n}: {100 * o:.1f}% / {100 * m:.1f}% / {100 * t:.1f}%"
            for n, o, m, t in zip(sizes, once_miss, many_miss, trivial)))


def run(args) -> dict:
    seeds, cycles = network_scale(args, full_cycles=MANY_CYCLES)
    sizes = sized(args, quick=QUICK_SIZES, full=SAMPLE_SIZES)
    settings = [NetworkSetting(samples=n, label=f"SAMPLES = {n}") for n in sizes]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 sample size"))
    many_err = curves.median("test_err")[:, -1]  # verdicts use medians over seeds
    once_miss, many_miss = curves.median("test_miss")[:, 1], curves.median("test_miss")[:, -1]
    trivial = np.median(curves.always_moves_miss, axis=1)
    claims = [the_error_falls_with_the_sample_size(sizes, cycles, many_err, many_miss),
              one_pass_is_enough(sizes, cycles, once_miss, many_miss, trivial)]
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


EXPERIMENT = Experiment(
    name="sec_4_2_sample_size", report_figure="§4.2 (no figure)",
    title="World-model network: error against sample size; one pass against many cycles",
    run=run, plot=plot, add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
