"""Report Figs. 4.8-4.9: the world-model network with momentum MOM = 0, 0.1, 0.5, 0.9.

Protocol of §4.2: representation 4, 5 hidden units, SAMPLES = 100, ETA = 0.05, trained
pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Momentum Gain MOM"):
1. "For no momentum the network converges very slowly. As momentum increases the
   convergence of the network increases."
2. "However, for large MOM the network does not converge at all."

Convergence speed is measured by the mean training error over all cycles (the area
under the curve, divided by the cycles).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.experiment import NOT_REPRODUCED, PARTLY, REPRODUCED, Experiment, Progress, claim, main
from dyna_robot.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.plotting import error_curve_panels

MOMENTA = (0.0, 0.1, 0.5, 0.9)


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(momentum=m, label=f"MOM = {m:g}") for m in MOMENTA]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_8 momentum"))
    train = curves.mean("train_err")
    area = train[:, 1:].mean(axis=1)
    claims = []
    # 1. convergence speeds up with momentum over 0, 0.1, 0.5
    ordered = bool(area[0] > area[1] > area[2])
    claims.append(claim(
        "Without momentum the network converges very slowly; convergence speeds up as the "
        "momentum grows.",
        REPRODUCED if ordered else PARTLY if area[0] > area[2] else NOT_REPRODUCED,
        "mean training error over the cycles " + ", ".join(
            f"MOM {m:g}: {a:.3f}" for m, a in zip(MOMENTA, area))
        + "; rule: reproduced if it falls strictly over MOM 0, 0.1, 0.5, partly if MOM 0.5 "
          "beats MOM 0"))
    # 2. MOM = 0.9 does not converge
    start, final = train[:, 0], train[:, -1]
    stuck = final[3] >= 0.8 * start[3]
    much_worse = final[3] >= 1.5 * final[2]
    claims.append(claim(
        "For large momentum (MOM = 0.9) the network does not converge at all.",
        REPRODUCED if stuck else PARTLY if much_worse else NOT_REPRODUCED,
        f"MOM 0.9: training error {start[3]:.3f} before training, {final[3]:.3f} at the end "
        f"(MOM 0.5 ends at {final[2]:.3f}); final test miss " + ", ".join(
            f"MOM {m:g}: {100 * t:.1f}%" for m, t in zip(MOMENTA, curves.mean("test_miss")[:, -1]))
        + "; rule: reproduced if MOM 0.9 ends at >= 80% of its starting error (no convergence), "
          "partly if it ends >= 1.5x MOM 0.5's error (converges to a much worse fit)"))
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.8-4.9: momentum MOM (5 hidden, SAMPLES = 100, "
                       "ETA = 0.05)", legend_title="momentum")


EXPERIMENT = Experiment(
    name="fig_4_8_momentum", report_figure="Figs. 4.8-4.9",
    title="World-model network: momentum MOM 0, 0.1, 0.5, 0.9", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.2, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
