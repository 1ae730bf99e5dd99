"""Report Figs. 4.8-4.9: the world-model network with momentum MOM = 0, 0.1, 0.5, 0.9.

Protocol of §4.2: representation 4, 5 hidden units, SAMPLES = 100, ETA = 0.05, trained
pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Momentum Gain MOM"):
1. "For no momentum the network converges very slowly. As momentum increases the
   convergence of the network increases."
2. "However, for large MOM the network does not converge at all."

Convergence speed is measured by the cycles the median training error needs to reach
a level MOM 0, 0.1 and 0.5 all reach; "does not converge" by comparison with the best
constant output (a network that does no better has learned nothing about its inputs).
Verdicts use medians over seeds.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

MOMENTA = (0.0, 0.1, 0.5, 0.9)


# -- the claims, each with its rule ---------------------------------------------------------

FASTER = Rule(
    reproduced=Test("they fall strictly over MOM 0, 0.1, 0.5",
                    lambda m: bool(m["reach"][0] > m["reach"][1] > m["reach"][2])),
    partly=Test("MOM 0.5 is faster than MOM 0", lambda m: m["reach"][0] > m["reach"][2]))


def momentum_speeds_up_convergence(train) -> dict:
    """1. Convergence speeds up with momentum over 0, 0.1, 0.5."""
    converging = train[:3]  # MOM 0, 0.1, 0.5
    level = float(converging[:, -1].max())
    reach = np.array([int(np.argmax(t <= level)) for t in converging])
    return claim_by_rule(
        "Without momentum the network converges very slowly; convergence speeds up as the "
        "momentum grows.",
        FASTER, {"reach": reach},
        f"cycles until the median training error reaches {level:.3f} (the level MOM 0, 0.1 "
        "and 0.5 all reach): " + ", ".join(f"MOM {m:g}: {r}" for m, r in zip(MOMENTA, reach)))


NO_CONVERGENCE = Rule(
    reproduced=Test("MOM 0.9 ends no better than the best constant output",
                    lambda m: m["MOM 0.9"] >= m["constant"]),
    partly=Test("it ends >= {factor}x MOM 0.5's error (converges to a much worse fit)",
                lambda m, factor: m["MOM 0.9"] >= factor * m["MOM 0.5"], factor=1.5))


def large_momentum_does_not_converge(curves, train, seeds) -> dict:
    """2. MOM = 0.9 does not converge: no better than the best constant output."""
    final = train[:, -1]
    constant = float(np.median(curves.constant_train_err[3]))
    above = int(np.sum(curves.train_err[3, :, -1] >= curves.constant_train_err[3]))
    return claim_by_rule(
        "For large momentum (MOM = 0.9) the network does not converge at all.",
        NO_CONVERGENCE, {"MOM 0.9": final[3], "MOM 0.5": final[2], "constant": constant},
        f"MOM 0.9: final training error {final[3]:.3f} (median), against {constant:.3f} for "
        f"the best constant output, which {above} of {seeds} MOM 0.9 networks do not beat; MOM "
        f"0.5 ends at {final[2]:.3f}; final test miss " + ", ".join(
            f"MOM {m:g}: {100 * t:.1f}%" for m, t in zip(MOMENTA, curves.median("test_miss")[:, -1])))


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(momentum=m, label=f"MOM = {m:g}") for m in MOMENTA]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_8 momentum"))
    train = curves.median("train_err")  # verdicts use medians over seeds
    claims = [momentum_speeds_up_convergence(train),
              large_momentum_does_not_converge(curves, train, seeds)]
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
