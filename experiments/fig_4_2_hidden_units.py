"""Report Figs. 4.2-4.4: the world-model network with 3, 5, 10 and 30 hidden units.

Protocol of §4.2: representation 4 (three analog inputs, two binary outputs), SAMPLES =
100 random-walk training samples, 500 test samples walked the same way, MOM = 0.5,
ETA = 0.05, trained pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Number of Hidden Units"):
1. "In all cases, the training error is monotonically decreasing."
2. "5, and 10 hidden units result in test error which is decreasing. 3 and 30 hidden
   units show test error which gets worse after a large number of training cycles."
3. "3 hidden units is not sufficient and relatively little improvement is observed by
   increasing the number of hidden units from 5 to 10."
4. The report's explanation of claim 2: "after a certain number of training cycles the
   value of the weights becomes so large that saturation begins to hinder
   generalization." Tested with the weight size and the share of saturated hidden units.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.paired import beyond_noise, describe, paired_difference
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

HIDDEN_UNITS = (3, 5, 10, 30)
# a network's training error is monotone if it never rises more than 2% above its running
# minimum (the evidence counts monotone networks with it, the rule states it)
MONOTONE_RISE = 0.02


# -- the claims, each with its rule ---------------------------------------------------------
# Verdicts use the median over seeds: one diverging network must not decide a claim.

def _monotone(rises, rise):
    """Share of the networks of each size whose largest rise is at most ``rise``."""
    return (rises <= rise).mean(axis=1)


MONOTONE = Rule(
    reproduced=Test(">= {share:.0%} of the networks of every size are monotone (their training "
                    "error never rises more than {rise:.0%} above its running minimum)",
                    lambda m, rise, share: _monotone(m["rises"], rise).min() >= share,
                    rise=MONOTONE_RISE, share=0.8),
    partly=Test("so for some size", lambda m, rise, share: _monotone(m["rises"], rise).max() >= share,
                rise=MONOTONE_RISE, share=0.8))


def the_training_error_falls_monotonically(curves) -> dict:
    """1. The training error falls monotonically, network by network."""
    per_net = curves.train_err  # (setting, seed, cycle)
    rises = np.max(per_net / np.minimum.accumulate(per_net, axis=2), axis=2) - 1
    monotone = _monotone(rises, MONOTONE_RISE)
    return claim_by_rule(
        "In all cases the training error is monotonically decreasing.",
        MONOTONE, {"rises": rises},
        ", ".join(f"{h} hidden: {100 * m:.0f}% of networks monotone (median largest rise "
                  f"{100 * np.median(r):.1f}%)" for h, m, r in zip(HIDDEN_UNITS, monotone, rises)))


def _rising(rise, threshold):
    """The sizes whose test error ends more than ``threshold`` above its minimum."""
    return {h for h in HIDDEN_UNITS if rise[h] > threshold}


LATE_RISE = Rule(
    reproduced=Test("exactly 3 and 30 end > {rise:.0%} above their minimum",
                    lambda m, rise: _rising(m, rise) == {3, 30}, rise=0.05),
    partly=Test("3 and 30 rise more than 5 and 10 or one of them rises",
                lambda m, rise: min(m[3], m[30]) > max(m[5], m[10]) or bool(_rising(m, rise) & {3, 30}),
                rise=0.05))


def the_test_error_rises_late_for_3_and_30(test) -> dict:
    """2. Test error rises late for 3 and 30 hidden units, keeps falling for 5 and 10."""
    rise = {h: float(t[-1] / t.min() - 1) for h, t in zip(HIDDEN_UNITS, test)}
    return claim_by_rule(
        "Test error keeps falling for 5 and 10 hidden units but gets worse after many "
        "cycles for 3 and 30.", LATE_RISE, rise,
        ", ".join(f"{h} hidden: final test error {100 * rise[h]:+.1f}% from its minimum "
                  f"(min at cycle {int(np.argmin(t))})" for h, t in zip(HIDDEN_UNITS, test))
        + " (median curves)")


FIVE_SUFFICE = Rule(
    reproduced=Test("3 units end higher than 5 beyond noise (a paired-seed majority and a 95% "
                    "interval of the paired difference that excludes 0) and 5->10 gains under "
                    "{share:.0%} of what 3->5 gains",
                    lambda m, share: m["3 vs 5"]["higher"] > 0.5 and beyond_noise(m["3 vs 5"])
                    and m["3 vs 5"]["mean"] > 0 and m["5 vs 10"]["mean"] < share * m["3 vs 5"]["mean"],
                    share=0.5),
    partly=Test("only 3 units ending higher beyond noise",
                lambda m: m["3 vs 5"]["higher"] > 0.5 and beyond_noise(m["3 vs 5"])))


def three_units_are_not_enough(curves, test, seed: int) -> dict:
    """3. 3 units are not enough; 5 -> 10 adds little (final test error, seed by seed)."""
    miss = curves.median("test_miss")[:, -1]
    err = test[:, -1]
    final = curves.test_err[:, :, -1]  # (setting, seed): HIDDEN_UNITS order
    three, five, ten = (HIDDEN_UNITS.index(h) for h in (3, 5, 10))
    three_vs_five = paired_difference(final[three], final[five], seed)
    five_vs_ten = paired_difference(final[five], final[ten], seed)
    return claim_by_rule(
        "3 hidden units are not sufficient; going from 5 to 10 hidden units improves little.",
        FIVE_SUFFICE, {"3 vs 5": three_vs_five, "5 vs 10": five_vs_ten},
        "final test error (median) " + ", ".join(f"{h}: {e:.3f}" for h, e in zip(HIDDEN_UNITS, err))
        + "; final test miss " + ", ".join(f"{h}: {100 * m:.1f}%" for h, m in zip(HIDDEN_UNITS, miss))
        + f"; 3 minus 5 units: {describe(three_vs_five)}; 5 minus 10 units: {describe(five_vs_ten)}"
        + f"; for reference, 'the robot always moves' misses "
          f"{100 * curves.always_moves_miss.mean():.1f}% and a lookup table of the training "
          f"samples {100 * curves.lookup_table_miss.mean():.1f}%")


SATURATION = Rule(
    reproduced=Test("both correlations are >= {both}", lambda m, both: min(m.values()) >= both,
                    both=0.5),
    partly=Test("one is >= {one}", lambda m, one: max(m.values()) >= one, one=0.2))


def saturation_explains_the_rise(curves, seeds, cycles) -> dict:
    """4. The explanation: the test error rises where the weights grow and saturate."""
    # per network: growth after its own test-error minimum (ties in the ranks averaged)
    lanes = np.arange(len(HIDDEN_UNITS) * seeds)
    test_all = curves.test_err.reshape(-1, cycles + 1)
    best = np.argmin(test_all, axis=1)
    lane_rise = test_all[:, -1] - test_all[lanes, best]
    growth = {m: getattr(curves, m).reshape(-1, cycles + 1)[:, -1]
              - getattr(curves, m).reshape(-1, cycles + 1)[lanes, best]
              for m in ("saturation", "weight_rms")}
    rho = {m: spearman(g, lane_rise) for m, g in growth.items()}
    rms = curves.median("weight_rms")
    sat = curves.median("saturation")
    return claim_by_rule(
        "Explanation: the weights grow so large that saturation hinders generalization.",
        SATURATION, rho,
        f"over all {len(lanes)} networks, Spearman correlation between the rise of test error "
        f"after its minimum and, over the same cycles, the growth of saturated hidden units "
        f"{rho['saturation']:+.2f} and of the RMS weight {rho['weight_rms']:+.2f} "
        f"({int(np.sum(best == cycles))} networks have their minimum at the last cycle); at the "
        "end (medians), " + ", ".join(
            f"{h} hidden: RMS weight {rms[i, 0]:.2f} -> {rms[i, -1]:.2f}, saturated "
            f"{100 * sat[i, -1]:.0f}%" for i, h in enumerate(HIDDEN_UNITS)))


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(hidden=(h,), label=f"HIDDEN = {h}") for h in HIDDEN_UNITS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_2 hidden units"))
    test = curves.median("test_err")
    claims = [the_training_error_falls_monotonically(curves),
              the_test_error_rises_late_for_3_and_30(test),
              three_units_are_not_enough(curves, test, args.seed),
              saturation_explains_the_rise(curves, seeds, cycles)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.2-4.4: hidden units (SAMPLES = 100, ETA = 0.05, "
                       "MOM = 0.5)", legend_title="hidden units")


EXPERIMENT = Experiment(
    name="fig_4_2_hidden_units", report_figure="Figs. 4.2-4.4",
    title="World-model network: 3, 5, 10, 30 hidden units", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.4, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
