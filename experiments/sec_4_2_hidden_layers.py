"""Report §4.2: one hidden layer against two (no figure in the report).

"The squared error of randomly generated training and test samples were compared for one
and two hidden layers." Protocol of §4.2: representation 4, SAMPLES = 100, ETA = 0.05,
MOM = 0.5, pattern by pattern. DEVIATION: the report does not give the size of its
two-layer network; ours has 5 units in each hidden layer.

Claims tested (report §4.2):
1. "the training error decreased slightly for two hidden layers,"
2. "but the test error increases."
3. "Also, the training time of the network with two hidden layers was significantly
   longer." Counted so that it does not depend on the machine: the work of one cycle
   (proportional to the number of weights), and the work until the training error comes
   within 10% of its own final value (cycles to that plateau times the weights).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.experiment import NOT_REPRODUCED, PARTLY, REPRODUCED, Experiment, Progress, claim, main
from dyna_robot.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.plotting import error_curve_panels

LAYERS = ((5,), (5, 5))


def n_weights(hidden, n_in=3, n_out=2) -> int:
    sizes = (n_in, *hidden, n_out)
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))  # weights and biases


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(hidden=h, label=f"{len(h)} hidden layer{'s' * (len(h) > 1)} "
                               f"({' + '.join(map(str, h))} units)") for h in LAYERS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 hidden layers"))
    train, test = curves.train_err[:, :, -1], curves.test_err[:, :, -1]
    claims = []
    # 1. slightly lower training error with two layers
    change = train[1].mean() / train[0].mean() - 1
    share = float(np.mean(train[1] < train[0]))
    claims.append(claim(
        "Two hidden layers lower the training error slightly.",
        REPRODUCED if -0.5 <= change < 0 else PARTLY if change < 0 else NOT_REPRODUCED,
        f"final training error one layer {train[0].mean():.3f}, two layers {train[1].mean():.3f} "
        f"({100 * change:+.0f}%; lower on {100 * share:.0f}% of the training sets); rule: "
        "reproduced if two layers are lower by less than half, partly if lower by more"))
    # 2. but raise the test error
    claims.append(claim(
        "Two hidden layers raise the test error.",
        REPRODUCED if test[1].mean() > test[0].mean() else NOT_REPRODUCED,
        f"final test error one layer {test[0].mean():.3f}, two layers {test[1].mean():.3f}; "
        f"final test miss {100 * curves.mean('test_miss')[0, -1]:.1f}% vs "
        f"{100 * curves.mean('test_miss')[1, -1]:.1f}%; rule: reproduced if two layers end higher"))
    # 3. and train much longer: per cycle (work of one pass) and to the plateau
    mean_train = curves.mean("train_err")
    settle = [int(np.argmax(t <= 1.1 * t[-1])) for t in mean_train]
    per_cycle = n_weights(LAYERS[1]) / n_weights(LAYERS[0])
    to_plateau = settle[1] * n_weights(LAYERS[1]) / max(settle[0] * n_weights(LAYERS[0]), 1)
    longer = [per_cycle >= 1.5, to_plateau >= 1.5]
    claims.append(claim(
        "Two hidden layers take significantly longer to train.",
        REPRODUCED if all(longer) else PARTLY if any(longer) else NOT_REPRODUCED,
        f"a cycle costs {per_cycle:.2f}x as much ({n_weights(LAYERS[1])} against "
        f"{n_weights(LAYERS[0])} weights and biases); the mean training error comes within 10% "
        f"of its final value after {settle[0]} cycles (one layer) and {settle[1]} (two "
        f"layers), so the work to that plateau is {to_plateau:.2f}x; rule: reproduced if "
        "both ratios are >= 1.5, partly if one is"))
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
