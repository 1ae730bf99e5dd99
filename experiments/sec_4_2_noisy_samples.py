"""Report §4: the world-model network trained on noisy samples (no figure in the report).

"Another advantage to using a neural network to approximate the world model, is that a
neural network is relatively insensitive to noisy data collected from the world. ... We
have designed experiments that demonstrate the ability of neural networks to perform
adequately in the presence of data noise" (§4). The report names the advantage against
"a system which explicitly stores state, action, next state tuples" (a lookup table), and
its experiments on noise are the Dyna runs of Fig. 4.10; the §4.2 protocol was run only
on clean samples. Here it is run on noisy ones.

Protocol of §4.2 with the report's final network (representation 4, 5 hidden units,
ETA = 0.05, MOM = 0.5, pattern by pattern), except that the training walk is taken in
the random world of §4.3: the chosen action happens with probability P, otherwise one of
the other three (``GridWorld.applied_actions``), and the sample's target is what really
happened. The 500 test samples are scored against the deterministic world: the true
model. SAMPLES = 100 (the §4.2 default) and 1000 (the Dyna loop's training sets are
"120 to 3360"); P = 1, 0.9, 0.8, 0.7; every seed's walks share their random numbers'
stream across P only through the seed.

Claims tested:
1. (§4) "noisy: a neural network is relatively insensitive to noisy data": with samples
   from P = 0.8, the network's test miss is close to its test miss on clean samples.
2. (§4) "noisy: the network performs adequately in the presence of data noise", read
   against the alternative the report names: a lookup table of the same noisy samples
   (its last outcome per pair) answers worse than the network.
3. (§4.2, relayed "from class") "noisy: if the training set had a noise component ... the
   network would eventually attempt to fit the noise": with noisy samples the test error
   rises after a large number of cycles, more than with clean samples.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.paired import beyond_noise, describe, paired_difference
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.model_fitting import (NetworkSetting, add_network_arguments, fit_networks,
                                             network_scale, setting_config)

P_VALUES = (1.0, 0.9, 0.8, 0.7)
QUICK_P = (1.0, 0.8)
SIZES = (100, 1000)
QUICK_SIZES = (100,)
NOISY_P = 0.8  # the P the claims are judged at (the middle of Fig. 4.10's range)


def label(samples: int, p: float) -> str:
    return f"SAMPLES = {samples}, P = {p:g}"


# -- the claims, each with its rule ---------------------------------------------------------

def _close_at(m, size, points):
    return m["diffs"][size]["ci"][1] <= points


INSENSITIVE = Rule(
    reproduced=Test("at every SAMPLES the 95% interval of the paired difference (noisy - clean "
                    "test miss) lies below +{points:.0%} of the test samples",
                    lambda m, points: all(_close_at(m, n, points) for n in m["diffs"]),
                    points=0.05),
    partly=Test("so at some SAMPLES",
                lambda m, points: any(_close_at(m, n, points) for n in m["diffs"]), points=0.05))


def the_network_is_insensitive_to_noise(diffs, clean, noisy) -> dict:
    """1. Test miss with noisy samples close to the test miss with clean ones."""
    return claim_by_rule(
        f"noisy: a neural network is relatively insensitive to noisy data (samples from a "
        f"world with P = {NOISY_P:g}).",
        INSENSITIVE, {"diffs": diffs},
        "; ".join(f"SAMPLES = {n}: median final test miss {100 * clean[n]:.1f}% clean, "
                  f"{100 * noisy[n]:.1f}% noisy, {describe(d)}" for n, d in diffs.items()))


BETTER_THAN_TABLE = Rule(
    reproduced=Test("the network's test miss is below the lookup table's beyond seed noise "
                    "(paired-seed majority and a 95% interval below 0) at every SAMPLES",
                    lambda m: all(beyond_noise(d) and d["mean"] < 0 for d in m["diffs"].values())),
    partly=Test("so at some SAMPLES",
                lambda m: any(beyond_noise(d) and d["mean"] < 0 for d in m["diffs"].values())))


def the_network_beats_a_table_of_noisy_samples(diffs, network, table) -> dict:
    """2. Adequate in the presence of noise: better than a table of the same samples."""
    return claim_by_rule(
        f"noisy: the network performs adequately in the presence of data noise (P = "
        f"{NOISY_P:g}): it answers better than a lookup table that stores the same noisy "
        "samples.",
        BETTER_THAN_TABLE, {"diffs": diffs},
        "; ".join(f"SAMPLES = {n}: median test miss network {100 * network[n]:.1f}%, lookup "
                  f"table (last outcome per pair) {100 * table[n]:.1f}%, network - table "
                  f"{describe(d)}" for n, d in diffs.items()))


FITS_THE_NOISE = Rule(
    reproduced=Test("at every SAMPLES the rise of the test error above its minimum (final / "
                    "minimum - 1) is larger with noisy samples than with clean ones beyond "
                    "seed noise, and the noisy rise is > {rise:.0%} in the median",
                    lambda m, rise: all(beyond_noise(d) and d["mean"] > 0 and m["rise"][n] > rise
                                        for n, d in m["diffs"].items()), rise=0.05),
    partly=Test("so at some SAMPLES",
                lambda m, rise: any(beyond_noise(d) and d["mean"] > 0 and m["rise"][n] > rise
                                    for n, d in m["diffs"].items()), rise=0.05))


def the_network_eventually_fits_the_noise(diffs, rise_clean, rise_noisy, cycles) -> dict:
    """3. With noise the test error rises late: the network fits the noise."""
    return claim_by_rule(
        "noisy: with a noise component in the training set the network eventually attempts "
        f"to fit the noise: its test error rises after many cycles (P = {NOISY_P:g}).",
        FITS_THE_NOISE, {"diffs": diffs, "rise": rise_noisy},
        f"rise of the test error above its minimum by cycle {cycles} (median), " + "; ".join(
            f"SAMPLES = {n}: clean {100 * rise_clean[n]:.1f}%, noisy {100 * rise_noisy[n]:.1f}%, "
            f"noisy - clean {describe(d)}" for n, d in diffs.items()))


def run(args) -> dict:
    seeds, cycles = network_scale(args)
    ps = sized(args, quick=QUICK_P, full=P_VALUES)
    sizes = sized(args, quick=QUICK_SIZES, full=SIZES)
    if NOISY_P not in ps:
        raise ValueError(f"the claims are judged at P = {NOISY_P:g}, which must be among {ps}")
    settings = [NetworkSetting(samples=n, sample_p=p, label=label(n, p)) for n in sizes for p in ps]
    curves = fit_networks(settings, seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("sec_4_2 noisy samples"))
    index = {(s.samples, s.sample_p): i for i, s in enumerate(settings)}
    final_miss = curves.test_miss[:, :, -1]  # (settings, seeds)
    test_err = curves.test_err
    rise = test_err[:, :, -1] / test_err.min(axis=2) - 1  # (settings, seeds)
    table = curves.lookup_table_miss
    clean = {n: index[n, 1.0] for n in sizes}
    noisy = {n: index[n, NOISY_P] for n in sizes}
    med = lambda v: float(np.median(v))  # noqa: E731
    claims = [
        the_network_is_insensitive_to_noise(
            {n: paired_difference(final_miss[noisy[n]], final_miss[clean[n]], args.seed) for n in sizes},
            {n: med(final_miss[clean[n]]) for n in sizes}, {n: med(final_miss[noisy[n]]) for n in sizes}),
        the_network_beats_a_table_of_noisy_samples(
            {n: paired_difference(final_miss[noisy[n]], table[noisy[n]], args.seed) for n in sizes},
            {n: med(final_miss[noisy[n]]) for n in sizes}, {n: med(table[noisy[n]]) for n in sizes}),
        the_network_eventually_fits_the_noise(
            {n: paired_difference(rise[noisy[n]], rise[clean[n]], args.seed) for n in sizes},
            {n: med(rise[clean[n]]) for n in sizes}, {n: med(rise[noisy[n]]) for n in sizes}, cycles)]
    summary = {label(n, p): {"final test miss": final_miss[index[n, p]],
                             "lookup table test miss": table[index[n, p]],
                             "test error rise": rise[index[n, p]]} for n in sizes for p in ps}
    config = setting_config(settings, seeds, cycles)
    config.update(P=list(ps), samples=list(sizes), judged_at_P=NOISY_P,
                  world="training walks: Fig. 2 maze, the chosen action with probability P, "
                        "goal reward +1, bump reward -1; test samples and scoring: P = 1")
    return {"series": {"curves": curves.series(), "summary": summary}, "config": config,
            "claims": claims}


def plot(record, path):
    series, config = record["series"], record["config"]
    curves, summary = series["curves"], series["summary"]
    ps, sizes = config["P"], config["samples"]
    cycles = np.asarray(curves["cycles"])
    fig, axes = subplots(1, 3, width=14.0, height=4.2)
    for ax, measure, name in ((axes[0, 0], "test_miss", "test miss (true model)"),
                              (axes[0, 1], "test_err", "test error (squared, true model)")):
        for color, p in zip(PALETTE, ps):
            for n, style in zip(sizes, ("-", "--")):
                m = curves[label(n, p)][measure]
                ax.plot(cycles[1:], np.asarray(m["median"])[1:], style, color=color,
                        label=f"P = {p:g}, SAMPLES = {n}")
        ax.set_xscale("log")
        ax.set_xlabel("training cycle")
        ax.set_title(f"{name}, median over seeds", fontsize=9)
    axes[0, 0].legend(fontsize=6)
    ax = axes[0, 2]
    for j, n in enumerate(sizes):
        for k, (key, who) in enumerate((("final test miss", "network"),
                                        ("lookup table test miss", "lookup table"))):
            values = [np.asarray(summary[label(n, p)][key], dtype=float) for p in ps]
            band(ax, ps, [np.median(v) for v in values], [np.percentile(v, 25) for v in values],
                 [np.percentile(v, 75) for v in values], f"{who}, SAMPLES = {n}",
                 PALETTE[2 * j + k])
    ax.invert_xaxis()
    ax.set_xlabel("P of the world the training walk is taken in")
    ax.set_ylabel("test miss after training")
    ax.set_title("network against a lookup table of the same samples", fontsize=9)
    ax.legend(fontsize=7)
    fig.suptitle(f"§4: the world-model network on noisy samples (5 hidden, ETA 0.05, MOM 0.5; "
                 f"{config['seeds']} seeds, {config['cycles']} cycles; band 25-75%)", fontsize=10)
    save(fig, path)


EXPERIMENT = Experiment(
    name="sec_4_2_noisy_samples", report_figure="§4 (no figure)",
    title="World-model network on noisy samples: against clean samples and a lookup table",
    run=run, plot=plot, add_arguments=add_network_arguments, minutes=0.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
