"""Report Fig. 4.1: "Test Error vs. Network representation".

The four input/output representations of §4.1, each a network with 5 hidden units
trained by the §4.2 protocol (SAMPLES = 100, ETA = 0.05, MOM = 0.5, pattern by pattern).
The report plots representation 3 ("Network 1", binary inputs) against representation 4
("Network 2", analog inputs); its data for representations 1 and 2 was lost, so it could
not show them. We run all four.

Claims tested (report §4.1):
1. "training error is smaller for binary inputs" (representation 3 against 4).
2. "the test error is similar for both cases and is actually worse for binary inputs as
   the training set is repeatedly shown to the network."
3. "Due to the reduced size of the output layer, the third and fourth representation are
   clearly better than the first and second."
4. "It is reasonable to expect that the performance of the first and second will be
   similar to the fourth and third respectively." Read literally (1 performs like 4)
   this contradicts claim 3; we test it as the relative statement it must mean: analog
   against binary inputs compares the same way in 1 against 2 as in 4 against 3.
The report measured neither 3 nor 4 ("even though we have not explicitly compared them
experimentally"). Every verdict is decided on a 95% interval of a paired difference over
seeds (all four representations see the same training and test walks, seed by seed).

Squared errors of different representations have different units (2, 3 or 9 outputs),
so the comparisons across output layers (claims 3, 4) use the test miss, the share of
test samples with any output wrong after rounding, which means the same for all four.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import (add_network_arguments, error_curve_panels, network_scale,
                                              setting_config)
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, any_of, below, claim_by_rule
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks
from dyna_robot.report.neural_dyna import choices_text

LABELS = {1: "rep. 1: 3 analog in, 3 analog out",
          2: "rep. 2: 9 binary in, 9 binary out",
          3: "rep. 3 ('Network 1'): 9 binary in, 2 out",
          4: "rep. 4 ('Network 2'): 3 analog in, 2 out"}


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(representation=r, label=LABELS[r]) for r in (1, 2, 3, 4)]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_1 representations"))
    claims = [binary_inputs_train_better(curves, args.seed),
              the_test_error_is_similar_then_worse_for_binary(curves, cycles, args.seed),
              two_outputs_are_better(curves, args.seed),
              wide_outputs_compare_the_same_way(curves, args.seed)]
    # the two claims network_choices measures again under the choices the report leaves
    # open (every setting here is at the package's)
    for c in claims[:2]:
        c["unreported_choices"] = choices_text(settings[0].units, settings[0].input_scale,
                                               settings[0].init_range)
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Fig. 4.1: the four representations of §4.1 (5 hidden, "
                       "SAMPLES = 100)", legend_title="representation")


# -- the claims, each with its rule ---------------------------------------------------------

R1, R2, R3, R4 = range(4)  # rows of the curves: representations 1 to 4


# DEVIATION: the report gives no tolerance for "similar"; ours is 5% of the test samples
# (test miss), decided on the interval: similar where the whole 95% interval of the paired
# difference lies within +-SIMILAR, not similar where it lies wholly outside.
SIMILAR = 0.05
EARLY = 10  # "similar" is judged after 10 cycles, before the training set is shown repeatedly


def within(key: str, tolerance: float, what: str):
    """The interval of ``measured[key]`` inside +-tolerance (three-valued, as rules.above)."""
    return all_of(above(key, -tolerance, "above {threshold}"), below(key, tolerance, "below {threshold}"),
                  sentence=f"{what} lies within +-{tolerance:.0%} of the test samples (95% interval)")


def paired(a, b, seed, unit):
    return intervals.difference(paired_difference(a, b, seed), unit=unit)


# report §4.1: "As can be seen from figure 4.1, training error is smaller for binary inputs."
BINARY_TRAINS_BETTER = Rule(below("3 - 4", 0, "rep. 3 ends with a lower training error than rep. "
                                  "4 (the 95% interval of the paired difference below {threshold})"))


def binary_inputs_train_better(curves, seed: int) -> dict:
    """1. Binary inputs fit the training set better."""
    # same two outputs, so the squared errors compare
    train = curves.train_err[:, :, -1]  # (rep, seed)
    measured = {"3 - 4": paired(train[R3], train[R4], seed, "training error")}
    return claim_by_rule(
        "Training error is smaller for binary inputs (representation 3) than for analog "
        "inputs (representation 4).",
        BINARY_TRAINS_BETTER, measured,
        f"final training error (median over seeds) rep. 3 {np.median(train[R3]):.3f}, rep. 4 "
        f"{np.median(train[R4]):.3f}; rep. 3 lower on {100 * measured['3 - 4']['lower']:.0f}% of "
        "the training sets")


# report §4.1: "Surprisingly however, the test error is similar for both cases and is
# actually worse for binary inputs as the training set is repeatedly shown to the network."
# Two parts: similar (early, on the test miss) and worse for binary at the end (the test
# error, rep. 3 - rep. 4, paired interval above 0); partly where one part holds.
SIMILAR_THEN_WORSE = Rule(
    reproduced=all_of(within("miss 3 - 4 early", SIMILAR, f"the test-miss gap after {EARLY} cycles"),
                      above("err 3 - 4 end", 0, "rep. 3's test error is higher at the end"),
                      sentence=f"the test-miss gap rep. 3 - rep. 4 after {EARLY} cycles lies within "
                               f"+-{SIMILAR:.0%} of the test samples and rep. 3's final test "
                               "error is higher (paired interval above 0)"),
    partly=any_of(within("miss 3 - 4 early", SIMILAR, f"the test-miss gap after {EARLY} cycles"),
                  above("err 3 - 4 end", 0, "rep. 3's test error is higher at the end"),
                  sentence="one of the two holds"))


def the_test_error_is_similar_then_worse_for_binary(curves, cycles, seed: int) -> dict:
    """2. The test error is similar, and grows worse for binary inputs with repetition."""
    early = min(EARLY, cycles)
    err, miss = curves.test_err, curves.test_miss  # (rep, seed, cycle)
    measured = {"miss 3 - 4 early": paired(miss[R3, :, early], miss[R4, :, early], seed,
                                           "test miss"),
                "err 3 - 4 end": paired(err[R3, :, -1], err[R4, :, -1], seed, "test error"),
                "err 3 - 4 early": paired(err[R3, :, early], err[R4, :, early], seed, "test error")}
    return claim_by_rule(
        "Test error is similar for both, and worse for binary inputs as the training set is "
        "shown repeatedly.",
        SIMILAR_THEN_WORSE, measured,
        f"rep. 3 - rep. 4, paired over seeds: test miss after {early} cycles "
        f"{intervals.describe(measured['miss 3 - 4 early'], 3)}; test error after {early} cycles "
        f"{intervals.describe(measured['err 3 - 4 early'], 3)}, after {cycles} "
        f"{intervals.describe(measured['err 3 - 4 end'], 3)} (rep. 3 worse at the end on "
        f"{100 * measured['err 3 - 4 end']['higher']:.0f}% of the sets)",
        measure="err 3 - 4 end")


# report §4.1: "Due to the reduced size of the output layer, the third and fourth
# representation are clearly better than the first and second." Per seed the worse of 3
# and 4 against the better of 1 and 2 (test miss); partly where only the better of 3 and 4
# beats them.
TWO_OUTPUTS_BETTER = Rule(
    reproduced=below("worst narrow - best wide", 0, "both 3 and 4 miss less than both 1 and 2 "
                     "(per seed the worse of 3 and 4 minus the better of 1 and 2: paired interval "
                     "below {threshold})"),
    partly=below("best narrow - best wide", 0, "the better of 3 and 4 does (paired interval below "
                 "{threshold})"))


def two_outputs_are_better(curves, seed: int) -> dict:
    """3. The two-output representations beat the wide-output ones."""
    final = curves.test_miss[:, :, -1]  # (rep, seed)
    best_wide = np.minimum(final[R1], final[R2])
    measured = {"worst narrow - best wide": paired(np.maximum(final[R3], final[R4]), best_wide,
                                                   seed, "test miss"),
                "best narrow - best wide": paired(np.minimum(final[R3], final[R4]), best_wide,
                                                  seed, "test miss")}
    return claim_by_rule(
        "Representations 3 and 4 (two output units) are clearly better than 1 and 2 "
        "(argued, not measured, in the report).",
        TWO_OUTPUTS_BETTER, measured,
        "final test miss (median over seeds) " + ", ".join(
            f"rep. {r}: {100 * np.median(m):.1f}%" for r, m in zip((1, 2, 3, 4), final))
        + f" (for reference, 'the robot always moves' misses {100 * curves.always_moves_miss.mean():.1f}%, "
          f"a lookup table of the training samples {100 * curves.lookup_table_miss.mean():.1f}%)")


# report §4.1: "It is reasonable to expect that the performance of the first and second
# will be similar to the fourth and third respectively." Read as the relative statement it
# must mean (claim 3 rules out equal levels): analog against binary inputs compares alike
# with wide outputs (rep. 1 - rep. 2) as with two outputs (rep. 4 - rep. 3). Per seed the
# difference of the two differences; similar within +-SIMILAR of the test samples (the
# DEVIATION above), not similar where the interval lies wholly outside.
SAME_WAY = Rule(within("wide - narrow", SIMILAR, "the difference (rep. 1 - rep. 2) - (rep. 4 - "
                       "rep. 3) of the test miss, paired over seeds,"))


def wide_outputs_compare_the_same_way(curves, seed: int) -> dict:
    """4. Representations 1 and 2 perform like 4 and 3 (read as a relative statement)."""
    final = curves.test_miss[:, :, -1]  # (rep, seed)
    wide, narrow = final[R1] - final[R2], final[R4] - final[R3]
    measured = {"wide - narrow": paired(wide, narrow, seed, "test miss"),
                "wide": intervals.mean(wide, seed, unit="test miss"),
                "narrow": intervals.mean(narrow, seed, unit="test miss")}
    return claim_by_rule(
        "Representations 1 and 2 would perform like 4 and 3 respectively (expected, not "
        "measured, in the report): analog against binary inputs compares the same way.",
        SAME_WAY, measured,
        f"test miss rep. 1 - rep. 2: {intervals.describe(measured['wide'], 3)}; rep. 4 - rep. 3: "
        f"{intervals.describe(measured['narrow'], 3)} (negative: the analog inputs miss less); "
        f"the absolute levels differ: {100 * np.median(final[R1]):.0f}% and "
        f"{100 * np.median(final[R2]):.0f}% against {100 * np.median(final[R4]):.0f}% and "
        f"{100 * np.median(final[R3]):.0f}% (medians)",
        measure="wide - narrow")


EXPERIMENT = Experiment(
    name="fig_4_1_representations", report_figure="Fig. 4.1",
    title="Test error against the network representation (all four of §4.1)", run=run,
    plot=plot, add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
