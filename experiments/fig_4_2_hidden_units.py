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

Every verdict is decided on a 95% interval over the networks (seeds); the four sizes see
the same training and test walks, seed by seed, so sizes are compared paired over seeds.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import (add_network_arguments, error_curve_panels, network_scale,
                                              setting_config)
from dyna_robot.report.evaluation import spearman
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import bootstrap_generator, paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, any_of, below, claim_by_rule
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

HIDDEN_UNITS = (3, 5, 10, 30)


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(hidden=(h,), label=f"HIDDEN = {h}") for h in HIDDEN_UNITS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_2 hidden units"))
    claims = [the_training_error_falls_monotonically(curves, args.seed),
              the_test_error_rises_late_for_3_and_30(curves, args.seed),
              three_units_are_not_enough(curves, args.seed),
              saturation_explains_the_rise(curves, seeds, cycles, args.seed)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.2-4.4: hidden units (SAMPLES = 100, ETA = 0.05, "
                       "MOM = 0.5)", legend_title="hidden units")


# -- the claims, each with its rule ---------------------------------------------------------

# DEVIATION: a network's training error counts as monotone if it never rises more than 2%
# above its running minimum (pattern-by-pattern training wiggles; the report gives no
# tolerance)
MONOTONE_RISE = 0.02
# DEVIATION: a test error "gets worse" where it ends more than 5% above its own minimum
LATE_RISE = 0.05


def paired(a, b, seed, unit):
    return intervals.difference(paired_difference(a, b, seed), unit=unit)


# report §4.2: "In all cases, the training error is monotonically decreasing as expected."
# DEVIATION: "in all cases" is read as at least 80% of the networks of the four sizes,
# pooled (with 10 networks a size, even 10 of 10 would have a Wilson interval reaching
# down to 0.72, so a per-size test could not clear 0.8 at small sizes).
MONOTONE = Rule(above("monotone", 0.8, "more than {threshold:.0%} of all the networks are "
                      f"monotone (their training error never rises more than {MONOTONE_RISE:.0%} "
                      "above its running minimum; Wilson interval of the share, the four sizes "
                      "pooled)"))


def the_training_error_falls_monotonically(curves, seed: int) -> dict:
    """1. The training error falls monotonically, network by network."""
    per_net = curves.train_err  # (setting, seed, cycle)
    rises = np.max(per_net / np.minimum.accumulate(per_net, axis=2), axis=2) - 1
    monotone = rises <= MONOTONE_RISE
    measured = {"monotone": intervals.share(monotone, unit="share of networks")}
    return claim_by_rule(
        "In all cases the training error is monotonically decreasing.",
        MONOTONE, measured,
        ", ".join(f"{h} hidden: {int(m.sum())} of {m.size} networks monotone (median largest rise "
                  f"{100 * np.median(r):.1f}%)" for h, m, r in zip(HIDDEN_UNITS, monotone, rises)))


# report §4.2: "While 5, and 10 hidden units result in test error which is decreasing. 3
# and 30 hidden units show test error which gets worse after a large number of training
# cycles." Per network the rise of the final test error above its own minimum (final /
# minimum - 1), averaged per seed over 3 and 30 and over 5 and 10. Two parts: 3 and 30 get
# worse (their mean rise above LATE_RISE), 5 and 10 keep falling (theirs below it); and 3
# and 30 rise more than 5 and 10 (paired over seeds). Partly where one of the two parts
# of the sentence holds.
LATE_RISE_RULE = Rule(
    reproduced=all_of(above("rise 3, 30", LATE_RISE, "3 and 30 end more than {threshold:.0%} "
                            "above their minimum"),
                      below("rise 5, 10", LATE_RISE, "5 and 10 end less than {threshold:.0%} above "
                            "theirs"),
                      above("(3, 30) - (5, 10)", 0, "3 and 30 rise more than 5 and 10 (paired "
                            "interval above {threshold})"),
                      sentence=f"3 and 30 end more than {LATE_RISE:.0%} above their minimum, 5 "
                               f"and 10 less than {LATE_RISE:.0%} above theirs, and 3 and 30 rise "
                               "more than 5 and 10 (95% intervals over seeds)"),
    partly=any_of(above("rise 3, 30", LATE_RISE, "3 and 30 end more than {threshold:.0%} above "
                        "their minimum"),
                  below("rise 5, 10", LATE_RISE, "5 and 10 end less than {threshold:.0%} above "
                        "theirs")))


def the_test_error_rises_late_for_3_and_30(curves, seed: int) -> dict:
    """2. Test error rises late for 3 and 30 hidden units, keeps falling for 5 and 10."""
    test = curves.test_err  # (setting, seed, cycle)
    rise = test[:, :, -1] / test.min(axis=2) - 1  # (setting, seed)
    at = {h: rise[HIDDEN_UNITS.index(h)] for h in HIDDEN_UNITS}
    worse, better = (at[3] + at[30]) / 2, (at[5] + at[10]) / 2
    measured = {"(3, 30) - (5, 10)": paired(worse, better, seed, "rise of the test error"),
                "rise 3, 30": intervals.mean(worse, seed, unit="rise of the test error"),
                "rise 5, 10": intervals.mean(better, seed, unit="rise of the test error")}
    return claim_by_rule(
        "Test error keeps falling for 5 and 10 hidden units but gets worse after many "
        "cycles for 3 and 30.", LATE_RISE_RULE, measured,
        "final test error above its own minimum, mean over networks: " + ", ".join(
            f"{h} hidden: {100 * at[h].mean():+.1f}% (median minimum at cycle "
            f"{int(np.median(np.argmin(test[i], axis=1)))})" for i, h in enumerate(HIDDEN_UNITS))
        + f"; 3 and 30: {intervals.describe(measured['rise 3, 30'], 3)}; 5 and 10: "
          f"{intervals.describe(measured['rise 5, 10'], 3)}",
        measure="(3, 30) - (5, 10)")


# report §4.2: "Figure 4.4 indicate that 3 hidden units is not sufficient and that
# relatively little improvement is observed by increasing the number of hidden units from
# 5 to 10." Final test error, paired over seeds. "Relatively little": the gain from 5 to 10
# is under half the gain from 3 to 5 (DEVIATION: the half is ours), tested per seed as
# (e5 - e10) - 0.5 (e3 - e5) with its interval below 0. Partly where 3 units are worse than
# 5 but the 5 -> 10 gain is not shown small.
FIVE_SUFFICE = Rule(
    reproduced=all_of(above("3 - 5", 0, "3 units end with a higher test error than 5 (paired "
                            "interval above {threshold})"),
                      below("(5 - 10) - half (3 - 5)", 0, "5 -> 10 gains less than half of what "
                            "3 -> 5 gains (paired interval of (e5 - e10) - (e3 - e5) / 2 below "
                            "{threshold})")),
    partly=above("3 - 5", 0, "only 3 units ending higher (paired interval above {threshold})"))


def three_units_are_not_enough(curves, seed: int) -> dict:
    """3. 3 units are not enough; 5 -> 10 adds little (final test error, seed by seed)."""
    miss = curves.median("test_miss")[:, -1]
    final = curves.test_err[:, :, -1]  # (setting, seed): HIDDEN_UNITS order
    e3, e5, e10 = (final[HIDDEN_UNITS.index(h)] for h in (3, 5, 10))
    measured = {"3 - 5": paired(e3, e5, seed, "test error"),
                "(5 - 10) - half (3 - 5)": paired(e5 - e10, (e3 - e5) / 2, seed, "test error"),
                "5 - 10": paired(e5, e10, seed, "test error")}
    return claim_by_rule(
        "3 hidden units are not sufficient; going from 5 to 10 hidden units improves little.",
        FIVE_SUFFICE, measured,
        "final test error (median over networks) " + ", ".join(
            f"{h}: {np.median(e):.3f}" for h, e in zip(HIDDEN_UNITS, final))
        + "; final test miss " + ", ".join(f"{h}: {100 * m:.1f}%" for h, m in zip(HIDDEN_UNITS, miss))
        + f"; 3 minus 5 units: {intervals.describe(measured['3 - 5'], 3)}; 5 minus 10 units: "
          f"{intervals.describe(measured['5 - 10'], 3)}; for reference, 'the robot always moves' "
          f"misses {100 * curves.always_moves_miss.mean():.1f}% and a lookup table of the training "
          f"samples {100 * curves.lookup_table_miss.mean():.1f}%",
        measure="3 - 5")


def spearman_measure(a, b, seed: int, n_bootstrap: int = 2000) -> dict:
    """Spearman's rho of paired samples with its percentile-bootstrap 95% interval (the
    pairs resampled): ``intervals.mean`` bootstraps means only, so this is our own helper."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rng = bootstrap_generator(seed)
    rows = rng.integers(0, len(a), size=(n_bootstrap, len(a)))
    rhos = np.array([spearman(a[r], b[r]) for r in rows])
    low, high = np.quantile(rhos, [0.025, 0.975])
    return {"value": spearman(a, b), "interval": [float(low), float(high)], "n": int(len(a)),
            "method": "bootstrap", "unit": "Spearman's rho over networks"}


# report §4.2: "One possible explanation of this behavior is that after a certain number
# of training cycles the value of the weights becomes so large that saturation begins to
# hinder generalization." Over all networks: does the test error rise after its minimum
# where the saturation and the weights grow over the same cycles? DEVIATION: "explains"
# is read as a strong rank correlation, rho above 0.5 for both (95% bootstrap interval);
# partly where both are positive (above 0) but not shown strong.
SATURATION = Rule(
    reproduced=all_of(above("saturation", 0.5, "rho with the saturation growth above {threshold}"),
                      above("weight_rms", 0.5, "rho with the RMS-weight growth above {threshold}")),
    partly=all_of(above("saturation", 0.0, "rho with the saturation growth above {threshold}"),
                  above("weight_rms", 0.0, "rho with the RMS-weight growth above {threshold}")))


def saturation_explains_the_rise(curves, seeds, cycles, seed: int) -> dict:
    """4. The explanation: the test error rises where the weights grow and saturate."""
    # per network: growth after its own test-error minimum (ties in the ranks averaged)
    lanes = np.arange(len(HIDDEN_UNITS) * seeds)
    test_all = curves.test_err.reshape(-1, cycles + 1)
    best = np.argmin(test_all, axis=1)
    lane_rise = test_all[:, -1] - test_all[lanes, best]
    growth = {m: getattr(curves, m).reshape(-1, cycles + 1)[:, -1]
              - getattr(curves, m).reshape(-1, cycles + 1)[lanes, best]
              for m in ("saturation", "weight_rms")}
    rho = {m: spearman_measure(g, lane_rise, seed) for m, g in growth.items()}
    rms = curves.median("weight_rms")
    sat = curves.median("saturation")
    return claim_by_rule(
        "Explanation: the weights grow so large that saturation hinders generalization.",
        SATURATION, rho,
        f"over all {len(lanes)} networks, Spearman correlation between the rise of test error "
        f"after its minimum and, over the same cycles, the growth of saturated hidden units "
        f"{intervals.describe(rho['saturation'])} and of the RMS weight "
        f"{intervals.describe(rho['weight_rms'])} "
        f"({int(np.sum(best == cycles))} networks have their minimum at the last cycle); at the "
        "end (medians), " + ", ".join(
            f"{h} hidden: RMS weight {rms[i, 0]:.2f} -> {rms[i, -1]:.2f}, saturated "
            f"{100 * sat[i, -1]:.0f}%" for i, h in enumerate(HIDDEN_UNITS)),
        measure="saturation")


EXPERIMENT = Experiment(
    name="fig_4_2_hidden_units", report_figure="Figs. 4.2-4.4",
    title="World-model network: 3, 5, 10, 30 hidden units", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.4, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
