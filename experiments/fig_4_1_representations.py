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
experimentally"). Verdicts use medians over seeds, and compare representations seed by
seed (all four see the same training and test walks).

Squared errors of different representations have different units (2, 3 or 9 outputs),
so the comparisons across output layers (claims 3, 4) use the test miss, the share of
test samples with any output wrong after rounding, which means the same for all four.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

LABELS = {1: "rep. 1: 3 analog in, 3 analog out",
          2: "rep. 2: 9 binary in, 9 binary out",
          3: "rep. 3 ('Network 1'): 9 binary in, 2 out",
          4: "rep. 4 ('Network 2'): 3 analog in, 2 out"}
R1, R2, R3, R4 = range(4)  # rows of the curves: representations 1 to 4


# -- the claims, each with its rule ---------------------------------------------------------

BINARY_TRAINS_BETTER = Rule(
    reproduced=Test("the median is lower and rep. 3 is lower on >= {share:.0%} of the sets",
                    lambda m, share: m["median_3"] < m["median_4"] and m["lower"] >= share,
                    share=0.7),
    partly=Test("only the median is", lambda m: m["median_3"] < m["median_4"]))


def binary_inputs_train_better(curves) -> dict:
    """1. Binary inputs fit the training set better."""
    # same two outputs, so errors compare; the seeds share their training walks, so rep. 3
    # and 4 are compared seed by seed
    train = curves.train_err[:, :, -1]  # (rep, seed)
    lower = float(np.mean(train[R3] < train[R4]))
    med3, med4 = np.median(train[R3]), np.median(train[R4])
    return claim_by_rule(
        "Training error is smaller for binary inputs (representation 3) than for analog "
        "inputs (representation 4).",
        BINARY_TRAINS_BETTER, {"median_3": med3, "median_4": med4, "lower": lower},
        f"final training error (median over seeds) rep. 3 {med3:.3f}, rep. 4 {med4:.3f}; rep. 3 "
        f"lower on {100 * lower:.0f}% of the training sets")


SIMILAR_THEN_WORSE = Rule(
    reproduced=Test("the test misses are within {similar:.0%} of the test samples early on and "
                    "the error gap is positive at the end and larger than early on",
                    lambda m, similar: abs(m["miss_gap_early"]) <= similar
                    and (m["gap_end"] > 0 and m["gap_end"] > m["gap_early"]), similar=0.05),
    partly=Test("the misses are within {similar:.0%} of the test samples early on or the gap is "
                "positive at the end",
                lambda m, similar: abs(m["miss_gap_early"]) <= similar or m["gap_end"] > 0,
                similar=0.05))


def the_test_error_is_similar_then_worse_for_binary(curves, cycles) -> dict:
    """2. The test error is similar, and grows worse for binary inputs with repetition."""
    # the seed-by-seed gap rep. 3 - rep. 4 early (cycle 10) and at the end
    early = min(10, cycles)
    gap = curves.test_err[R3] - curves.test_err[R4]  # (seed, cycle)
    gap_early, gap_end = float(np.median(gap[:, early])), float(np.median(gap[:, -1]))
    miss_gap_early = float(np.median(curves.test_miss[R3, :, early] - curves.test_miss[R4, :, early]))
    return claim_by_rule(
        "Test error is similar for both, and worse for binary inputs as the training set is "
        "shown repeatedly.",
        SIMILAR_THEN_WORSE,
        {"gap_early": gap_early, "gap_end": gap_end, "miss_gap_early": miss_gap_early},
        f"median seed-by-seed test-error gap rep. 3 - rep. 4: {gap_early:+.3f} after {early} "
        f"cycles, {gap_end:+.3f} after {cycles} (rep. 3 worse at the end on "
        f"{100 * np.mean(gap[:, -1] > 0):.0f}% of the sets); test-miss gap after {early} cycles "
        f"{100 * miss_gap_early:+.1f} points")


TWO_OUTPUTS_BETTER = Rule(
    reproduced=Test("both 3 and 4 miss less than both 1 and 2",
                    lambda m: max(m[R3], m[R4]) < min(m[R1], m[R2])),
    partly=Test("one does", lambda m: min(m[R3], m[R4]) < min(m[R1], m[R2])))


def two_outputs_are_better(curves, miss) -> dict:
    """3. The two-output representations beat the wide-output ones."""
    return claim_by_rule(
        "Representations 3 and 4 (two output units) are clearly better than 1 and 2 "
        "(argued, not measured, in the report).",
        TWO_OUTPUTS_BETTER, miss,
        "final test miss (median) " + ", ".join(
            f"rep. {r}: {100 * m:.1f}%" for r, m in zip((1, 2, 3, 4), miss))
        + f" (for reference, 'the robot always moves' misses {100 * curves.always_moves_miss.mean():.1f}%, "
          f"a lookup table of the training samples {100 * curves.lookup_table_miss.mean():.1f}%)")


SAME_WAY = Rule(
    reproduced=Test("the two differences have the same sign and are each at least {gap:.0%} of "
                    "the test samples",
                    lambda m, gap: np.sign(m["wide"]) == np.sign(m["narrow"])
                    and min(abs(m["wide"]), abs(m["narrow"])) >= gap, gap=0.01),
    partly=Test("the same sign", lambda m: np.sign(m["wide"]) == np.sign(m["narrow"])))


def wide_outputs_compare_the_same_way(miss) -> dict:
    """4. Representations 1 and 2 perform like 4 and 3 (read as a relative statement)."""
    # analog against binary inputs compares the same way with wide outputs (rep. 1 against
    # 2) as with two outputs (rep. 4 against 3)
    wide, narrow = miss[R1] - miss[R2], miss[R4] - miss[R3]
    return claim_by_rule(
        "Representations 1 and 2 would perform like 4 and 3 respectively (expected, not "
        "measured, in the report): analog against binary inputs compares the same way.",
        SAME_WAY, {"wide": wide, "narrow": narrow},
        f"test miss rep. 1 - rep. 2: {100 * wide:+.1f} points; rep. 4 - rep. 3: "
        f"{100 * narrow:+.1f} points (negative: the analog inputs miss less); the "
        f"absolute levels differ: {100 * miss[R1]:.0f}% and {100 * miss[R2]:.0f}% against "
        f"{100 * miss[R4]:.0f}% and {100 * miss[R3]:.0f}%")


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(representation=r, label=LABELS[r]) for r in (1, 2, 3, 4)]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_1 representations"))
    miss = curves.median("test_miss")[:, -1]
    claims = [binary_inputs_train_better(curves),
              the_test_error_is_similar_then_worse_for_binary(curves, cycles),
              two_outputs_are_better(curves, miss),
              wide_outputs_compare_the_same_way(miss)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Fig. 4.1: the four representations of §4.1 (5 hidden, "
                       "SAMPLES = 100)", legend_title="representation")


EXPERIMENT = Experiment(
    name="fig_4_1_representations", report_figure="Fig. 4.1",
    title="Test error against the network representation (all four of §4.1)", run=run,
    plot=plot, add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
