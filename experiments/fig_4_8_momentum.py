"""Report Figs. 4.8-4.9: the world-model network with momentum MOM = 0, 0.1, 0.5, 0.9.

Protocol of §4.2: representation 4, 5 hidden units, SAMPLES = 100, ETA = 0.05, trained
pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Momentum Gain MOM"):
1. "For no momentum the network converges very slowly. As momentum increases the
   convergence of the network increases."
2. "However, for large MOM the network does not converge at all."

Convergence speed is measured per network: the cycles its training error needs to reach a
level MOM 0, 0.1 and 0.5 all reach in the median (a network that never does counts as the
last cycle), compared seed by seed (all four settings see the same walks); "does not
converge" against the best constant output (a network that does no better has learned
nothing about its inputs). Every verdict is decided on a 95% interval over the networks.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import (add_network_arguments, error_curve_panels, network_scale,
                                              setting_config)
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, claim_by_rule
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

MOMENTA = (0.0, 0.1, 0.5, 0.9)


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(momentum=m, label=f"MOM = {m:g}") for m in MOMENTA]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_8 momentum"))
    claims = [momentum_speeds_up_convergence(curves, args.seed),
              large_momentum_does_not_converge(curves, seeds, args.seed)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.8-4.9: momentum MOM (5 hidden, SAMPLES = 100, "
                       "ETA = 0.05)", legend_title="momentum")


# -- the claims, each with its rule ---------------------------------------------------------

def reach_cycles(curve, level):
    """Per network (rows), the first cycle its curve is at or below ``level``; a network
    that never gets there counts as the last cycle (censored: it is at least that slow)."""
    reached = curve <= level
    return np.where(reached.any(axis=-1), np.argmax(reached, axis=-1), curve.shape[-1] - 1)


# report §4.2: "For no momentum the network converges very slowly. As momentum increases
# the convergence of the network increases." Two parts: reproduced if both neighbouring
# steps (0 -> 0.1 -> 0.5) speed it up, partly if no momentum is at least slower than 0.5.
FASTER = Rule(
    reproduced=all_of(above("MOM 0 - 0.1", 0, "MOM 0.1 reaches the level in fewer cycles than "
                            "MOM 0"),
                      above("MOM 0.1 - 0.5", 0, "MOM 0.5 in fewer than MOM 0.1"),
                      sentence="MOM 0.1 reaches the level in fewer cycles than MOM 0 and MOM 0.5 "
                               "in fewer than MOM 0.1 (95% intervals of the paired differences of "
                               "the cycles above 0)"),
    partly=above("MOM 0 - 0.5", 0, "MOM 0.5 reaches it in fewer cycles than MOM 0 (paired "
                 "interval above {threshold})"))


def momentum_speeds_up_convergence(curves, seed: int) -> dict:
    """1. Convergence speeds up with momentum over 0, 0.1, 0.5."""
    converging = curves.train_err[:3]  # MOM 0, 0.1, 0.5: (setting, seed, cycle)
    level = float(np.median(converging[:, :, -1], axis=1).max())
    reach = reach_cycles(converging, level)  # (setting, seed)
    measured = {f"MOM {MOMENTA[a]:g} - {MOMENTA[b]:g}": intervals.difference(
        paired_difference(reach[a], reach[b], seed), unit="cycles")
        for a, b in ((0, 1), (1, 2), (0, 2))}
    return claim_by_rule(
        "Without momentum the network converges very slowly; convergence speeds up as the "
        "momentum grows.",
        FASTER, measured,
        f"cycles until a network's training error reaches {level:.3f} (the highest final median "
        "of MOM 0, 0.1 and 0.5; never reached counts as the last cycle), median over networks: "
        + ", ".join(f"MOM {m:g}: {int(np.median(r))}" for m, r in zip(MOMENTA, reach))
        + "; smaller minus larger MOM, paired over seeds: "
        + "; ".join(f"{k}: {intervals.describe(m, 0)}" for k, m in measured.items()),
        measure="MOM 0 - 0.5")


# report §4.2: "However, for large MOM the network does not converge at all." Not at all:
# it ends no better than the best constant output (the training targets' mean), which has
# learned nothing about the inputs. DEVIATION: "no better" needs a tolerance to be decided
# on an interval: the final training error is at least 0.9 times the constant output's
# (the interval of the mean ratio over the networks above 0.9). Partly: it converges, but
# to a worse fit than MOM 0.5 (paired over seeds).
NO_CONVERGENCE = Rule(
    reproduced=above("ratio 0.9", 0.9, "MOM 0.9's final training error is at least {threshold} "
                     "times the best constant output's (interval of the mean ratio over networks "
                     "above it)"),
    partly=above("MOM 0.9 - 0.5", 0, "it ends above MOM 0.5's (paired interval above "
                 "{threshold}: a worse fit)"))


def large_momentum_does_not_converge(curves, seeds, seed: int) -> dict:
    """2. MOM = 0.9 does not converge: no better than the best constant output."""
    final = curves.train_err[:, :, -1]  # (setting, seed)
    constant = curves.constant_train_err[3]
    beaten = int(np.sum(final[3] < constant))
    measured = {"ratio 0.9": intervals.mean(final[3] / constant, seed,
                                            unit="final training error / constant output's"),
                "MOM 0.9 - 0.5": intervals.difference(paired_difference(final[3], final[2], seed),
                                                      unit="training error")}
    return claim_by_rule(
        "For large momentum (MOM = 0.9) the network does not converge at all.",
        NO_CONVERGENCE, measured,
        f"MOM 0.9: final training error {np.median(final[3]):.3f} (median over networks), against "
        f"{np.median(constant):.3f} for the best constant output, which {seeds - beaten} of {seeds} "
        f"MOM 0.9 networks do not beat; MOM 0.5 ends at {np.median(final[2]):.3f}; MOM 0.9 - 0.5: "
        f"{intervals.describe(measured['MOM 0.9 - 0.5'], 3)}; final test miss " + ", ".join(
            f"MOM {m:g}: {100 * t:.1f}%" for m, t in zip(MOMENTA, curves.median("test_miss")[:, -1])),
        measure="ratio 0.9")


EXPERIMENT = Experiment(
    name="fig_4_8_momentum", report_figure="Figs. 4.8-4.9",
    title="World-model network: momentum MOM 0, 0.1, 0.5, 0.9", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.2, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
