"""Report Figs. 4.5-4.7: the world-model network with step size ETA = 0.001, 0.01, 0.05, 0.1.

Protocol of §4.2: representation 4, 5 hidden units, SAMPLES = 100, MOM = 0.5, trained
pattern by pattern; the four error measures after every cycle.

Claims tested (report §4.2, "Step Size ETA"):
1. "As expected, the training error decreases more quickly for larger step size."
2. "Strange behavior is observed for ETA = 0.1."
3. "ETA = 0.05 seemed to give adequate convergence."

"More quickly" is measured by the cycles the median training error needs to reach a
level every setting reaches; "strange behaviour" by how often a network's training
error jumps up by more than 10% from one cycle to the next. Verdicts use medians over
seeds.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                      network_scale, setting_config)
from dyna_robot.infra.plotting import error_curve_panels

ETAS = (0.001, 0.01, 0.05, 0.1)
JUMP = 0.10  # a training error more than 10% above the previous cycle's is a jump
I01, I005 = ETAS.index(0.1), ETAS.index(0.05)


# -- the claims, each with its rule ---------------------------------------------------------

FASTER = Rule(
    reproduced=Test("they fall strictly with ETA", lambda m: bool(np.all(np.diff(m["reach"]) < 0))),
    partly=Test("ETA 0.001 is the slowest and slower than 0.1",
                lambda m: m["reach"][0] == m["reach"].max() and m["reach"][0] > m["reach"][-1]))


def larger_steps_learn_faster(train) -> dict:
    """1. Larger ETA, faster fall of the training error."""
    # "more quickly": cycles until the median training error first reaches a level every
    # setting reaches (the highest final median)
    level = float(train[:, -1].max())
    reach = np.array([int(np.argmax(t <= level)) for t in train])
    return claim_by_rule(
        "The training error decreases more quickly for a larger step size.",
        FASTER, {"reach": reach},
        f"cycles until the median training error reaches {level:.3f} (the level all reach): "
        + ", ".join(f"ETA {e:g}: {r}" for e, r in zip(ETAS, reach)))


STRANGE = Rule(
    reproduced=Test("ETA 0.1 jumps on > {share:.0%} of cycles and at least {factor}x as often as "
                    "ETA 0.05",
                    lambda m, share, factor: m["ETA 0.1"] > share
                    and m["ETA 0.1"] >= factor * m["ETA 0.05"], share=0.01, factor=2),
    partly=Test("more often than 0.05", lambda m: m["ETA 0.1"] > m["ETA 0.05"]))


def eta_0_1_behaves_strangely(curves, seeds) -> dict:
    """2. Strange behaviour at ETA = 0.1: jumps in the training error."""
    per_seed = curves.train_err[:, :, 1:]
    jumped = per_seed[:, :, 1:] > (1 + JUMP) * per_seed[:, :, :-1]  # (setting, seed, cycle)
    jumps = jumped.mean(axis=(1, 2))
    jumping_nets = jumped.any(axis=2).sum(axis=1)
    return claim_by_rule(
        "Strange behaviour is observed for ETA = 0.1.",
        STRANGE, {"ETA 0.1": jumps[I01], "ETA 0.05": jumps[I005]},
        f"share of cycles where a network's training error jumps up by > {JUMP:.0%}: " + ", ".join(
            f"ETA {e:g}: {100 * j:.2f}% ({n} of {seeds} networks ever jump)"
            for e, j, n in zip(ETAS, jumps, jumping_nets)))


ADEQUATE = Rule(
    reproduced=Test("ETA 0.05 ends within {within:.0%} of the best final training error",
                    lambda m, within: m["ETA 0.05"] <= (1 + within) * m["best"], within=0.1),
    partly=Test("within {within:.0%}", lambda m, within: m["ETA 0.05"] <= (1 + within) * m["best"],
                within=0.5))


def eta_0_05_converges_adequately(curves, train) -> dict:
    """3. ETA = 0.05 converges adequately: final training error close to the best."""
    final = train[:, -1]
    return claim_by_rule(
        "ETA = 0.05 gives adequate convergence.",
        ADEQUATE, {"ETA 0.05": final[I005], "best": final.min()},
        "final training error (median) " + ", ".join(f"ETA {e:g}: {f:.3f}" for e, f in zip(ETAS, final))
        + f"; final test miss ETA 0.05: {100 * curves.median('test_miss')[I005, -1]:.1f}%")


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(eta=e, label=f"ETA = {e:g}") for e in ETAS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("fig_4_5 step size"))
    train = curves.median("train_err")  # verdicts use medians over seeds
    claims = [larger_steps_learn_faster(train),
              eta_0_1_behaves_strangely(curves, seeds),
              eta_0_05_converges_adequately(curves, train)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "Figs. 4.5-4.7: step size ETA (5 hidden, SAMPLES = 100, "
                       "MOM = 0.5)", legend_title="step size")


EXPERIMENT = Experiment(
    name="fig_4_5_step_size", report_figure="Figs. 4.5-4.7",
    title="World-model network: step size ETA 0.001, 0.01, 0.05, 0.1", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.2, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
