"""Report §4.2: one hidden layer against two (no figure in the report).

"The squared error of randomly generated training and test samples were compared for one
and two hidden layers." Protocol of §4.2: representation 4, SAMPLES = 100, ETA = 0.05,
MOM = 0.5, pattern by pattern. DEVIATION: the report does not give the size of its
two-layer network; ours has 5 units in each hidden layer.

Claims tested (report §4.2):
1. "the training error decreased slightly for two hidden layers,"
2. "but the test error increases."
3. "Also, the training time of the network with two hidden layers was significantly
   longer." Counted so that it does not depend on the machine: the work (cycles times
   weights, to which one backprop step is proportional) until the training error first
   reaches a level both networks reach.
Verdicts use medians over seeds.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.paired import beyond_noise, describe, paired_difference
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

LAYERS = ((5,), (5, 5))


def n_weights(hidden, n_in=3, n_out=2) -> int:
    sizes = (n_in, *hidden, n_out)
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))  # weights and biases


# -- the claims, each with its rule ---------------------------------------------------------
# verdicts use medians over seeds; both networks see the same walks, seed by seed

SLIGHTLY_LOWER = Rule(
    reproduced=Test("two layers are lower by at most {most:.0%}",
                    lambda m, most: -most <= m["change"] < 0, most=0.5),
    partly=Test("lower by more", lambda m: m["change"] < 0))


def two_layers_train_slightly_better(curves) -> dict:
    """1. Slightly lower training error with two layers."""
    train = curves.train_err[:, :, -1]  # (setting, seed)
    med = np.median(train, axis=1)
    change = med[1] / med[0] - 1
    share = float(np.mean(train[1] < train[0]))
    return claim_by_rule(
        "Two hidden layers lower the training error slightly.",
        SLIGHTLY_LOWER, {"change": change},
        f"final training error (median) one layer {med[0]:.3f}, two layers {med[1]:.3f} "
        f"({100 * change:+.0f}%; lower on {100 * share:.0f}% of the training sets)")


HIGHER_TEST = Rule(Test(
    "two layers end higher on a paired-seed majority and the 95% interval of the paired "
    "difference excludes 0", lambda m: m["diff"]["higher"] > 0.5 and beyond_noise(m["diff"])))


def two_layers_test_worse(curves, seed: int) -> dict:
    """2. But two layers raise the test error (beyond the seed-to-seed spread)."""
    test = curves.test_err[:, :, -1]  # (setting, seed)
    med_test = np.median(test, axis=1)
    diff = paired_difference(test[1], test[0], seed)  # two layers - one layer, seed by seed
    return claim_by_rule(
        "Two hidden layers raise the test error.",
        HIGHER_TEST, {"diff": diff},
        f"final test error (median) one layer {med_test[0]:.3f}, two layers {med_test[1]:.3f}; "
        f"two minus one layer: {describe(diff)}; final test miss "
        f"{100 * curves.median('test_miss')[0, -1]:.1f}% vs "
        f"{100 * curves.median('test_miss')[1, -1]:.1f}%")


LONGER = Rule(
    reproduced=Test("two layers need >= {factor}x the work", lambda m, factor: m["ratio"] >= factor,
                    factor=1.5),
    partly=Test("more than {factor}x", lambda m, factor: m["ratio"] > factor, factor=1))


def two_layers_train_longer(curves) -> dict:
    """3. And two layers train much longer."""
    # the work (cycles x weights) to reach a training error that both networks reach
    median_train = curves.median("train_err")
    level = float(median_train[:, -1].max())
    reach = [int(np.argmax(t <= level)) for t in median_train]
    work = [r * n_weights(h) for r, h in zip(reach, LAYERS)]
    ratio = work[1] / max(work[0], 1)
    return claim_by_rule(
        "Two hidden layers take significantly longer to train.",
        LONGER, {"ratio": ratio},
        f"the median training error first reaches {level:.3f} (the level both reach) after "
        f"{reach[0]} cycles with one layer and {reach[1]} with two; with {n_weights(LAYERS[0])} "
        f"and {n_weights(LAYERS[1])} weights and biases that is {ratio:.2f}x the work")


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(hidden=h, label=f"{len(h)} hidden layer{'s' * (len(h) > 1)} "
                               f"({' + '.join(map(str, h))} units)") for h in LAYERS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 hidden layers"))
    claims = [two_layers_train_slightly_better(curves),
              two_layers_test_worse(curves, args.seed),
              two_layers_train_longer(curves)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "§4.2: one against two hidden layers (SAMPLES = 100, "
                       "ETA = 0.05, MOM = 0.5)", legend_title="network")


EXPERIMENT = Experiment(
    name="sec_4_2_hidden_layers", report_figure="§4.2 (no figure)",
    title="World-model network: one against two hidden layers", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
