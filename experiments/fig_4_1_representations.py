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
   similar to the fourth and third respectively" (not tested in the report).

Squared errors of different representations have different units (2, 3 or 9 outputs),
so the comparisons across output layers (claims 3, 4) use the test miss, the share of
test samples with any output wrong after rounding, which means the same for all four.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.experiment import NOT_REPRODUCED, PARTLY, REPRODUCED, Experiment, Progress, claim, main
from dyna_robot.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.plotting import error_curve_panels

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
    miss = curves.mean("test_miss")[:, -1]
    r1, r2, r3, r4 = range(4)
    claims = []
    # 1. binary inputs fit the training set better (same two outputs, so errors compare)
    lower = float(np.mean(train[r3] < train[r4]))
    claims.append(claim(
        "Training error is smaller for binary inputs (representation 3) than for analog "
        "inputs (representation 4).",
        REPRODUCED if train[r3].mean() < train[r4].mean() and lower >= 0.7 else
        PARTLY if train[r3].mean() < train[r4].mean() else NOT_REPRODUCED,
        f"final training error rep. 3 {train[r3].mean():.3f}, rep. 4 {train[r4].mean():.3f}; "
        f"rep. 3 lower on {100 * lower:.0f}% of the training sets; rule: reproduced if lower "
        "on average and on >= 70% of the sets, partly if only on average"))
    # 2. but the test error is similar, and worse for binary inputs with more cycles
    test_curves = curves.mean("test_err")
    rise3 = float(test_curves[r3, -1] / test_curves[r3].min() - 1)
    worse = test[r3].mean() > test[r4].mean()
    similar_early = abs(curves.mean("test_miss")[r3, 10] - curves.mean("test_miss")[r4, 10]) <= SIMILAR
    claims.append(claim(
        "Test error is similar for both, and worse for binary inputs as the training set is "
        "shown repeatedly.",
        REPRODUCED if worse and similar_early else PARTLY if worse or similar_early else NOT_REPRODUCED,
        f"final test error rep. 3 {test[r3].mean():.3f}, rep. 4 {test[r4].mean():.3f} "
        f"(rep. 3 ends {100 * rise3:+.1f}% from its minimum); test miss after 10 cycles "
        f"{100 * curves.mean('test_miss')[r3, 10]:.1f}% vs {100 * curves.mean('test_miss')[r4, 10]:.1f}%; "
        f"rule: reproduced if rep. 3 ends with the higher test error and the test misses are "
        f"within {100 * SIMILAR:.0f} points after 10 cycles, partly if one of the two"))
    # 3. the two-output representations beat the wide-output ones
    better = max(miss[r3], miss[r4]) < min(miss[r1], miss[r2])
    claims.append(claim(
        "Representations 3 and 4 (two output units) are clearly better than 1 and 2.",
        REPRODUCED if better else PARTLY if min(miss[r3], miss[r4]) < min(miss[r1], miss[r2])
        else NOT_REPRODUCED,
        "final test miss " + ", ".join(f"rep. {r}: {100 * m:.1f}%" for r, m in zip((1, 2, 3, 4), miss))
        + f" (for reference, 'the robot always moves' misses {100 * curves.always_moves_miss.mean():.1f}%, "
          f"a lookup table of the training samples {100 * curves.lookup_table_miss.mean():.1f}%)"
          "; rule: reproduced if both 3 and 4 miss less than both 1 and 2, partly if one does"))
    # 4. the report's untested expectation: 1 performs like 4, 2 like 3
    pairs = [(r1, r4), (r2, r3)]
    close = [abs(miss[a] - miss[b]) <= SIMILAR for a, b in pairs]
    claims.append(claim(
        "Representation 1 would perform like 4, and 2 like 3 (expected, untested in the report).",
        REPRODUCED if all(close) else PARTLY if any(close) else NOT_REPRODUCED,
        f"final test miss rep. 1 {100 * miss[r1]:.1f}% vs rep. 4 {100 * miss[r4]:.1f}%, rep. 2 "
        f"{100 * miss[r2]:.1f}% vs rep. 3 {100 * miss[r3]:.1f}%; rule: reproduced if both pairs "
        f"are within {100 * SIMILAR:.0f} points, partly if one is"))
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
