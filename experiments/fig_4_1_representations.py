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

from dyna_robot.infra.experiment import NOT_REPRODUCED, PARTLY, REPRODUCED, Experiment, Progress, claim, main
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

LABELS = {1: "rep. 1: 3 analog in, 3 analog out",
          2: "rep. 2: 9 binary in, 9 binary out",
          3: "rep. 3 ('Network 1'): 9 binary in, 2 out",
          4: "rep. 4 ('Network 2'): 3 analog in, 2 out"}
SIMILAR = 0.05  # two test-miss rates within 5 points are "similar"


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(representation=r, label=LABELS[r]) for r in (1, 2, 3, 4)]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_1 representations"))
    train, test = curves.train_err[:, :, -1], curves.test_err[:, :, -1]  # (rep, seed)
    miss = curves.median("test_miss")[:, -1]
    r1, r2, r3, r4 = range(4)
    claims = []
    # 1. binary inputs fit the training set better (same two outputs, so errors compare);
    #    the seeds share their training walks, so rep. 3 and 4 are compared seed by seed
    lower = float(np.mean(train[r3] < train[r4]))
    med3, med4 = np.median(train[r3]), np.median(train[r4])
    claims.append(claim(
        "Training error is smaller for binary inputs (representation 3) than for analog "
        "inputs (representation 4).",
        REPRODUCED if med3 < med4 and lower >= 0.7 else PARTLY if med3 < med4 else NOT_REPRODUCED,
        f"final training error (median over seeds) rep. 3 {med3:.3f}, rep. 4 {med4:.3f}; rep. 3 "
        f"lower on {100 * lower:.0f}% of the training sets; rule: reproduced if the median is "
        "lower and rep. 3 is lower on >= 70% of the sets, partly if only the median is"))
    # 2. the test error is similar, and grows worse for binary inputs with repetition:
    #    the seed-by-seed gap rep. 3 - rep. 4 early (cycle 10) and at the end
    early = min(10, cycles)
    gap = curves.test_err[r3] - curves.test_err[r4]  # (seed, cycle)
    gap_early, gap_end = float(np.median(gap[:, early])), float(np.median(gap[:, -1]))
    miss_gap_early = float(np.median(curves.test_miss[r3, :, early] - curves.test_miss[r4, :, early]))
    similar = abs(miss_gap_early) <= SIMILAR
    worse_late = gap_end > 0 and gap_end > gap_early
    claims.append(claim(
        "Test error is similar for both, and worse for binary inputs as the training set is "
        "shown repeatedly.",
        REPRODUCED if similar and worse_late else PARTLY if similar or gap_end > 0
        else NOT_REPRODUCED,
        f"median seed-by-seed test-error gap rep. 3 - rep. 4: {gap_early:+.3f} after {early} "
        f"cycles, {gap_end:+.3f} after {cycles} (rep. 3 worse at the end on "
        f"{100 * np.mean(gap[:, -1] > 0):.0f}% of the sets); test-miss gap after {early} cycles "
        f"{100 * miss_gap_early:+.1f} points; rule: reproduced if the test misses are within "
        f"{100 * SIMILAR:.0f} points after {early} cycles and the error gap is positive at the end "
        "and larger than early on, partly if only one of the two"))
    # 3. the two-output representations beat the wide-output ones
    better = max(miss[r3], miss[r4]) < min(miss[r1], miss[r2])
    claims.append(claim(
        "Representations 3 and 4 (two output units) are clearly better than 1 and 2 "
        "(argued, not measured, in the report).",
        REPRODUCED if better else PARTLY if min(miss[r3], miss[r4]) < min(miss[r1], miss[r2])
        else NOT_REPRODUCED,
        "final test miss (median) " + ", ".join(
            f"rep. {r}: {100 * m:.1f}%" for r, m in zip((1, 2, 3, 4), miss))
        + f" (for reference, 'the robot always moves' misses {100 * curves.always_moves_miss.mean():.1f}%, "
          f"a lookup table of the training samples {100 * curves.lookup_table_miss.mean():.1f}%)"
          "; rule: reproduced if both 3 and 4 miss less than both 1 and 2, partly if one does"))
    # 4. the report's expectation, read as: analog against binary inputs compares the same
    #    way with wide outputs (rep. 1 against 2) as with two outputs (rep. 4 against 3)
    wide, narrow = miss[r1] - miss[r2], miss[r4] - miss[r3]
    same_sign = np.sign(wide) == np.sign(narrow)
    claims.append(claim(
        "Representations 1 and 2 would perform like 4 and 3 respectively (expected, not "
        "measured, in the report): analog against binary inputs compares the same way.",
        REPRODUCED if same_sign and min(abs(wide), abs(narrow)) >= 0.01 else
        PARTLY if same_sign else NOT_REPRODUCED,
        f"test miss rep. 1 - rep. 2: {100 * wide:+.1f} points; rep. 4 - rep. 3: "
        f"{100 * narrow:+.1f} points (negative: the analog inputs miss less); the "
        f"absolute levels differ: {100 * miss[r1]:.0f}% and {100 * miss[r2]:.0f}% against "
        f"{100 * miss[r4]:.0f}% and {100 * miss[r3]:.0f}%; rule: reproduced if the two "
        "differences have the same sign and are each at least 1 point, partly if the same sign"))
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
