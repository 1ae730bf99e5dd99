"""Report §4.2: one hidden layer against two (no figure in the report).

"The squared error of randomly generated training and test samples were compared for one
and two hidden layers." Protocol of §4.2: representation 4, SAMPLES = 100, ETA = 0.05,
MOM = 0.5, pattern by pattern. DEVIATION: the report does not give the size of its
two-layer network; ours has 5 units in each hidden layer.

Claims tested (report §4.2):
1. "the training error decreased slightly for two hidden layers,"
2. "but the test error increases."
3. "Also, the training time of the network with two hidden layers was significantly
   longer." Measured as CPU time (``time.process_time``): the same training (every seed,
   ``TIMED_CYCLES`` cycles) of the one- and the two-layer network, alternated
   ``TIMED_REPEATS`` times so that a busy moment of a shared machine hits both alike; the
   verdict reads the interval of the mean ratio over the repetitions. For reference the
   evidence also gives the work (cycles x weights) until the median training error reaches
   a level both reach.
Every verdict is decided on a 95% interval; both networks see the same walks, seed by
seed, so they are compared paired over seeds.
"""

from __future__ import annotations

import time

import numpy as np

from dyna_robot.infra.network_fitting import (add_network_arguments, error_curve_panels, network_scale,
                                              setting_config)
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule, sized
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

LAYERS = ((5,), (5, 5))
# the timed trainings: each repetition trains both networks once, on fresh walks of its own
# seed stream, for TIMED_CYCLES cycles on every seed (about 0.2-0.4 CPU-s each), after one
# untimed warm-up training of each (the first call pays for first-use costs)
TIMED_REPEATS, TIMED_CYCLES = 6, 200
QUICK_REPEATS, QUICK_TIMED_CYCLES = 3, 20


def time_trainings(settings, seeds, cycles, repeats, seed):
    """CPU seconds of ``repeats`` trainings of each setting, alternated (one, two, one, two,
    ...): (repeats, settings). Both networks of a repetition train on the same walks,
    drawn from a stream of their own (a child of the seed), so the timed runs leave the
    measured curves alone."""
    for s in settings:  # warm-up, untimed
        fit_networks([s], seeds, 2, np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0x71AE,))))
    times = np.zeros((repeats, len(settings)))
    for r in range(repeats):
        order = range(len(settings)) if r % 2 == 0 else reversed(range(len(settings)))
        for j in order:
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0x71AE, r)))
            start = time.process_time()
            fit_networks([settings[j]], seeds, cycles, rng)
            times[r, j] = time.process_time() - start
    return times


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    settings = [NetworkSetting(hidden=h, label=f"{len(h)} hidden layer{'s' * (len(h) > 1)} "
                               f"({' + '.join(map(str, h))} units)") for h in LAYERS]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 hidden layers"))
    repeats = sized(args, quick=QUICK_REPEATS, full=TIMED_REPEATS)
    timed_cycles = sized(args, quick=QUICK_TIMED_CYCLES, full=TIMED_CYCLES)
    times = time_trainings(settings, seeds, timed_cycles, repeats, args.seed)
    claims = [two_layers_train_slightly_better(curves, args.seed),
              two_layers_test_worse(curves, args.seed),
              two_layers_train_longer(curves, times, timed_cycles, seeds, args.seed)]
    return {"series": curves.series(), "config": setting_config(settings, seeds, cycles),
            "claims": claims}


def plot(record, path):
    error_curve_panels(record, path, "§4.2: one against two hidden layers (SAMPLES = 100, "
                       "ETA = 0.05, MOM = 0.5)", legend_title="network")


# -- the claims, each with its rule ---------------------------------------------------------

def n_weights(hidden, n_in=3, n_out=2) -> int:
    sizes = (n_in, *hidden, n_out)
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))  # weights and biases


# report §4.2: "the training error decreased slightly for two hidden layers". Two parts,
# paired over seeds on the final training error: lower (two - one below 0) and slightly so.
# DEVIATION: "slightly" is ours: lower by at most half (two - one/2 above 0: linear in the
# errors, so one network with a tiny error cannot blow a ratio up); partly where it is
# lower by more.
SLIGHTLY_LOWER = Rule(
    reproduced=all_of(below("two - one", 0, "two layers end with a lower training error (paired "
                            "interval of two - one below {threshold})"),
                      above("two - one/2", 0, "lower by at most half (paired interval of two - "
                            "one/2 above {threshold})")),
    partly=below("two - one", 0, "lower by more (paired interval of two - one below {threshold})"))


def two_layers_train_slightly_better(curves, seed: int) -> dict:
    """1. Slightly lower training error with two layers."""
    train = curves.train_err[:, :, -1]  # (setting, seed): the same training set for both
    med = np.median(train, axis=1)
    measured = {"two - one": intervals.difference(paired_difference(train[1], train[0], seed),
                                                  unit="training error"),
                "two - one/2": intervals.difference(paired_difference(train[1], train[0] / 2, seed),
                                                    unit="training error")}
    return claim_by_rule(
        "Two hidden layers lower the training error slightly.",
        SLIGHTLY_LOWER, measured,
        f"final training error (median over networks) one layer {med[0]:.3f}, two layers "
        f"{med[1]:.3f} (lower on {100 * np.mean(train[1] < train[0]):.0f}% of the training sets); "
        f"two - one/2: {intervals.describe(measured['two - one/2'], 3)}",
        measure="two - one")


# report §4.2: "but the test error increases" (two layers against one, paired over seeds)
HIGHER_TEST = Rule(above("diff", 0, "two layers end with a higher test error (the 95% interval "
                         "of the paired difference, two minus one layer, above {threshold})"))


def two_layers_test_worse(curves, seed: int) -> dict:
    """2. But two layers raise the test error."""
    test = curves.test_err[:, :, -1]  # (setting, seed)
    med_test = np.median(test, axis=1)
    diff = intervals.difference(paired_difference(test[1], test[0], seed), unit="test error")
    return claim_by_rule(
        "Two hidden layers raise the test error.",
        HIGHER_TEST, {"diff": diff},
        f"final test error (median over networks) one layer {med_test[0]:.3f}, two layers "
        f"{med_test[1]:.3f}; higher with two layers on {100 * diff['higher']:.0f}% of the "
        f"training sets; final test miss {100 * curves.median('test_miss')[0, -1]:.1f}% vs "
        f"{100 * curves.median('test_miss')[1, -1]:.1f}%")


# report §4.2: "the training time of the network with two hidden layers was significantly
# longer". DEVIATION: "significantly" is ours: at least 1.25 times the CPU time of one
# layer (the interval of the mean ratio over the repetitions above 1.25); partly where
# it is longer, but by less (above 1).
LONGER = Rule(
    reproduced=above("ratio", 1.25, "training two layers takes more than {threshold}x the CPU "
                     "time of one layer (interval of the mean ratio over repetitions)"),
    partly=above("ratio", 1.0, "more than {threshold}x"))


def two_layers_train_longer(curves, times, timed_cycles, seeds, seed: int) -> dict:
    """3. And two layers train much longer: CPU time of the same training."""
    ratio = times[:, 1] / times[:, 0]
    measured = {"ratio": intervals.mean(ratio, seed, unit="CPU time, two layers / one layer")}
    # for reference: the work (cycles x weights) to reach a training error that both reach
    median_train = curves.median("train_err")
    level = float(median_train[:, -1].max())
    reach = [int(np.argmax(t <= level)) for t in median_train]
    work = [r * n_weights(h) for r, h in zip(reach, LAYERS)]
    return claim_by_rule(
        "Two hidden layers take significantly longer to train.",
        LONGER, measured,
        f"CPU time of one training ({seeds} seeds x {timed_cycles} cycles, the same for both), "
        f"median of {len(times)} alternated repetitions: one layer {np.median(times[:, 0]):.3f} s, "
        f"two layers {np.median(times[:, 1]):.3f} s (timings on a shared machine are noisy: the "
        f"verdict reads the interval of the ratio); for reference, the median training error "
        f"first reaches {level:.3f} (the level both reach) after {reach[0]} cycles with one layer "
        f"and {reach[1]} with two, with {n_weights(LAYERS[0])} and {n_weights(LAYERS[1])} "
        f"weights and biases {work[1] / max(work[0], 1):.2f}x the work")


EXPERIMENT = Experiment(
    name="sec_4_2_hidden_layers", report_figure="§4.2 (no figure)",
    title="World-model network: one against two hidden layers", run=run, plot=plot,
    add_arguments=add_network_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
