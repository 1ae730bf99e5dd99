"""Report Figs. 4.5-4.7: the world-model network with step size ETA = 0.001, 0.01, 0.05, 0.1.

Protocol of §4.2: representation 4, 5 hidden units, SAMPLES = 100, MOM = 0.5, trained
pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Step Size ETA"):
1. "As expected, the training error decreases more quickly for larger step size."
2. "Strange behavior is observed for ETA = 0.1."
3. "ETA = 0.05 seemed to give adequate convergence."

"More quickly" is measured per network: the cycles its training error needs to reach a
level every setting reaches (a network that never does counts as the last cycle), compared
seed by seed between neighbouring step sizes; "strange behaviour" by how often a network's
training error jumps up by more than 10% from one cycle to the next; "adequate
convergence" against the best constant output (a network that outputs the training
targets' mean). Every verdict is decided on a 95% interval over the networks (seeds):
paired over seeds where settings are compared (all four see the same walks).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import (add_network_arguments, error_curve_panels, network_scale,
                                              setting_config)
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

ETAS = (0.001, 0.01, 0.05, 0.1)


# 120 networks per ETA (the other §4.1-4.2 scripts: 30): at 30, all three claims were
# inconclusive on one of three master seeds (the jump share's lower bound sat on 1%, the
# ratio's upper bound on 0.5, the 0.05-0.1 pair's on 0); 120 halve the intervals, for
# about 30 CPU-s more
SEEDS = 120


def run(args) -> dict:
    seeds, cycles = network_scale(args, full_seeds=SEEDS)
    settings = [NetworkSetting(eta=e, label=f"ETA = {e:g}") for e in ETAS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_5 step size"))
    claims = [larger_steps_learn_faster(curves, args.seed),
              eta_0_1_behaves_strangely(curves, seeds, args.seed),
              eta_0_05_converges_adequately(curves, args.seed)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.5-4.7: step size ETA (5 hidden, SAMPLES = 100, "
                       "MOM = 0.5)", legend_title="step size")


# -- the claims, each with its rule ---------------------------------------------------------

JUMP = 0.10  # a training error more than 10% above the previous cycle's is a jump
I01, I005 = ETAS.index(0.1), ETAS.index(0.05)
PAIRS = tuple(zip(ETAS[:-1], ETAS[1:]))  # neighbouring step sizes, smaller first


def pair_key(small, large) -> str:
    return f"ETA {small:g} - {large:g}"


# report §4.2: "As expected, the training error decreases more quickly for larger step size."
FASTER = Rule(
    reproduced=all_of(*(above(pair_key(a, b), 0, f"ETA {b:g} reaches the level in fewer cycles "
                              f"than ETA {a:g} (paired interval of the cycles above {{threshold}})")
                        for a, b in PAIRS),
                      sentence="each larger ETA reaches the level in fewer cycles than the next "
                               "smaller one (the 95% interval of every paired difference of the "
                               "cycles above 0)"),
    partly=above("ETA 0.001 - 0.1", 0, "ETA 0.1 reaches it in fewer cycles than ETA 0.001 (the "
                 "smallest against the largest step, paired interval above {threshold})"))


def reach_cycles(curve, level):
    """Per network (rows), the first cycle its curve is at or below ``level``; a network
    that never gets there counts as the last cycle (censored: it is at least that slow)."""
    reached = curve <= level
    return np.where(reached.any(axis=-1), np.argmax(reached, axis=-1), curve.shape[-1] - 1)


def larger_steps_learn_faster(curves, seed: int) -> dict:
    """1. Larger ETA, faster fall of the training error."""
    # "more quickly": cycles until a network's training error first reaches a level every
    # setting reaches in the median (the highest final median)
    train = curves.train_err  # (setting, seed, cycle)
    level = float(np.median(train[:, :, -1], axis=1).max())
    reach = reach_cycles(train, level)  # (setting, seed)
    measured = {pair_key(a, b): intervals.difference(
        paired_difference(reach[ETAS.index(a)], reach[ETAS.index(b)], seed), unit="cycles")
        for a, b in PAIRS + ((0.001, 0.1),)}
    weakest = min((pair_key(a, b) for a, b in PAIRS), key=lambda k: measured[k]["interval"][0])
    return claim_by_rule(
        "The training error decreases more quickly for a larger step size.",
        FASTER, measured,
        f"cycles until a network's training error reaches {level:.3f} (the highest final "
        "median; never reached counts as the last cycle), median over networks: "
        + ", ".join(f"ETA {e:g}: {int(np.median(r))}" for e, r in zip(ETAS, reach))
        + "; smaller minus larger ETA, paired over seeds: "
        + "; ".join(f"{k}: {intervals.describe(m, 0)}" for k, m in measured.items())
        + f"; headline: the least clear neighbouring pair, {weakest}",
        measure=weakest)


# report §4.2: "Strange behavior is observed for ETA = 0.1"; DEVIATION: the report does
# not say what was strange; we count jumps of the training error (> 10% up in one cycle)
# and call them strange where ETA 0.1 jumps on more than 1% of its cycles and more often
# than ETA 0.05 (paired over seeds); partly where it jumps, but not more than 0.05 does.
STRANGE = Rule(
    reproduced=all_of(above("jumps 0.1", 0.01, "ETA 0.1 jumps on more than {threshold:.0%} of "
                            "its cycles (interval of the mean over networks)"),
                      above("0.1 - 0.05", 0, "more often than ETA 0.05 (paired interval above "
                            "{threshold})")),
    partly=above("jumps 0.1", 0.01, "ETA 0.1 jumps on more than {threshold:.0%} of its cycles"))


def eta_0_1_behaves_strangely(curves, seeds, seed: int) -> dict:
    """2. Strange behaviour at ETA = 0.1: jumps in the training error."""
    per_seed = curves.train_err[:, :, 1:]
    jumped = per_seed[:, :, 1:] > (1 + JUMP) * per_seed[:, :, :-1]  # (setting, seed, cycle)
    rate = jumped.mean(axis=2)  # (setting, seed): each network's share of jumping cycles
    jumping_nets = jumped.any(axis=2).sum(axis=1)
    measured = {"jumps 0.1": intervals.mean(rate[I01], seed, unit="share of cycles"),
                "0.1 - 0.05": intervals.difference(paired_difference(rate[I01], rate[I005], seed),
                                                   unit="share of cycles")}
    return claim_by_rule(
        "Strange behaviour is observed for ETA = 0.1.",
        STRANGE, measured,
        f"share of cycles where a network's training error jumps up by > {JUMP:.0%} (mean over "
        "networks): " + ", ".join(
            f"ETA {e:g}: {100 * j:.2f}% ({n} of {seeds} networks ever jump)"
            for e, j, n in zip(ETAS, rate.mean(axis=1), jumping_nets))
        + f"; ETA 0.1 {intervals.describe(measured['jumps 0.1'], 4)}; ETA 0.1 - 0.05: "
          f"{intervals.describe(measured['0.1 - 0.05'], 4)}",
        measure="jumps 0.1")


# report §4.2: "ETA = 0.05 seemed to give adequate convergence". Adequate is absolute: the
# network converges well below what a network that learns nothing about its inputs gets
# (the best constant output, the training targets' mean). DEVIATION: "well below" is ours:
# the final training error at most half the constant output's (the ratio's interval over
# the networks below 0.5); partly where it is below the constant output's at all.
ADEQUATE = Rule(
    reproduced=below("ratio", 0.5, "ETA 0.05's final training error is below {threshold} times "
                     "the best constant output's (interval of the mean ratio over networks)"),
    partly=below("ratio", 1.0, "below the constant output's ({threshold}x)"))


def eta_0_05_converges_adequately(curves, seed: int) -> dict:
    """3. ETA = 0.05 converges adequately: well below the best constant output."""
    final = curves.train_err[:, :, -1]  # (setting, seed)
    ratio = final[I005] / curves.constant_train_err[I005]
    measured = {"ratio": intervals.mean(ratio, seed, unit="final training error / constant output's")}
    return claim_by_rule(
        "ETA = 0.05 gives adequate convergence.",
        ADEQUATE, measured,
        "final training error (median over networks) " + ", ".join(
            f"ETA {e:g}: {f:.3f}" for e, f in zip(ETAS, np.median(final, axis=1)))
        + f", best constant output {np.median(curves.constant_train_err[I005]):.3f}; ETA 0.05 "
          f"ends below half the constant output's on {int(np.sum(ratio < 0.5))} of {len(ratio)} "
          f"networks; final test miss ETA 0.05: "
          f"{100 * curves.median('test_miss')[I005, -1]:.1f}%")


EXPERIMENT = Experiment(
    name="fig_4_5_step_size", report_figure="Figs. 4.5-4.7",
    title="World-model network: step size ETA 0.001, 0.01, 0.05, 0.1", run=run, plot=plot,
    add_arguments=lambda parser: add_network_arguments(parser, full_seeds=SEEDS), minutes=0.6,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
