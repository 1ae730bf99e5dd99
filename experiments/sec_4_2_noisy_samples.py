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
2. (§4) "noisy: the network performs adequately in the presence of data noise": with
   samples from P = 0.8 it still answers well below the trivial model "the robot always
   moves" (which has learned nothing from the samples). A lookup table of the same noisy
   samples (its last outcome per pair), the alternative the report names, is shown beside
   it in the evidence.
3. (§4.2, relayed "from class") "noisy: if the training set had a noise component ... the
   network would eventually attempt to fit the noise": with noisy samples the test error
   rises after a large number of cycles, more than with clean samples.
Every verdict is decided on a 95% interval over seeds (paired: at one SAMPLES every P
and the references are scored on the same test walks of a seed).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.network_fitting import add_network_arguments, network_scale, setting_config
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, above, all_of, any_of, below, claim_by_rule, sized
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks

P_VALUES = (1.0, 0.9, 0.8, 0.7)
QUICK_P = (1.0, 0.8)
SIZES = (100, 1000)
QUICK_SIZES = (100,)
NOISY_P = 0.8  # the P the claims are judged at (the middle of Fig. 4.10's range)


def label(samples: int, p: float) -> str:
    return f"SAMPLES = {samples}, P = {p:g}"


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
    claims = [
        the_network_is_insensitive_to_noise(sizes, final_miss, clean, noisy, args.seed),
        the_network_performs_adequately_with_noise(sizes, final_miss, clean, noisy,
                                                   curves.always_moves_miss, table, args.seed),
        the_network_eventually_fits_the_noise(sizes, rise, clean, noisy, cycles, args.seed)]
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


# -- the claims, each with its rule ---------------------------------------------------------

def at_every_and_some(test, sizes, every: str, some: str = "so at some SAMPLES"):
    """(all of, any of) ``test(n)`` over the SAMPLES values: a claim's reproduced and partly."""
    return (all_of(*(test(n) for n in sizes), sentence=every),
            any_of(*(test(n) for n in sizes), sentence=some))


# report §4: "a neural network is relatively insensitive to noisy data collected from the
# world". DEVIATION: "relatively insensitive" is ours: the test miss with noisy samples is
# less than 5% of the test samples above the test miss with clean ones (the 95% interval
# of the paired difference noisy - clean below +0.05), at every SAMPLES; partly at some.
INSENSITIVE_POINTS = 0.05


def insensitive_rule(sizes) -> Rule:
    every, some = at_every_and_some(
        lambda n: below(f"noisy - clean {n}", INSENSITIVE_POINTS, "below {threshold}"), sizes,
        f"at every SAMPLES the 95% interval of the paired difference (noisy - clean test miss) "
        f"lies below +{INSENSITIVE_POINTS:.0%} of the test samples")
    return Rule(reproduced=every, partly=some if len(sizes) > 1 else None)


def the_network_is_insensitive_to_noise(sizes, final_miss, clean, noisy, seed: int) -> dict:
    """1. Test miss with noisy samples close to the test miss with clean ones."""
    measured = {f"noisy - clean {n}": intervals.difference(
        paired_difference(final_miss[noisy[n]], final_miss[clean[n]], seed), unit="test miss")
        for n in sizes}
    return claim_by_rule(
        f"noisy: a neural network is relatively insensitive to noisy data (samples from a "
        f"world with P = {NOISY_P:g}).",
        insensitive_rule(sizes), measured,
        "; ".join(f"SAMPLES = {n}: median final test miss {100 * np.median(final_miss[clean[n]]):.1f}% "
                  f"clean, {100 * np.median(final_miss[noisy[n]]):.1f}% noisy, noisy - clean "
                  f"{intervals.describe(measured[f'noisy - clean {n}'], 3)}" for n in sizes),
        measure=f"noisy - clean {max(sizes)}")


# report §4: "We have designed experiments that demonstrate the ability of neural networks
# to perform adequately in the presence of data noise". Adequate: trained on noisy samples
# the network still answers well below the trivial model 'the robot always moves', which
# has learned nothing from the samples. DEVIATION: "well below" is ours, at least 2% of
# the test samples (the interval of always-moves - network above 0.02; the same margin
# sec_4_2_sample_size asks of a network that has learned), at every SAMPLES; partly at some.
ADEQUATE_MARGIN = 0.02


def adequate_rule(sizes) -> Rule:
    every, some = at_every_and_some(
        lambda n: above(f"trivial - noisy {n}", ADEQUATE_MARGIN, "above {threshold}"), sizes,
        f"at every SAMPLES the noisy network's test miss is more than {ADEQUATE_MARGIN:.0%} of "
        "the test samples below 'the robot always moves' (95% interval of the paired "
        "difference)")
    return Rule(reproduced=every, partly=some if len(sizes) > 1 else None)


def the_network_performs_adequately_with_noise(sizes, final_miss, clean, noisy, trivial, table,
                                               seed: int) -> dict:
    """2. Adequate in the presence of noise: well below the trivial model."""
    measured = {}
    for n in sizes:
        measured[f"trivial - noisy {n}"] = intervals.difference(
            paired_difference(trivial[noisy[n]], final_miss[noisy[n]], seed), unit="test miss")
        measured[f"network - table {n}"] = intervals.difference(
            paired_difference(final_miss[noisy[n]], table[noisy[n]], seed), unit="test miss")
        measured[f"trivial - clean {n}"] = intervals.difference(
            paired_difference(trivial[clean[n]], final_miss[clean[n]], seed), unit="test miss")
    weakest = min(sizes, key=lambda n: measured[f"trivial - noisy {n}"]["interval"][0])
    return claim_by_rule(
        f"noisy: the network performs adequately in the presence of data noise (P = "
        f"{NOISY_P:g}): it answers well below the trivial model 'the robot always moves'.",
        adequate_rule(sizes), measured,
        "; ".join(f"SAMPLES = {n}: median test miss network {100 * np.median(final_miss[noisy[n]]):.1f}%, "
                  f"'always moves' {100 * np.median(trivial[noisy[n]]):.1f}%, always-moves - network "
                  f"{intervals.describe(measured[f'trivial - noisy {n}'], 3)} (the clean network's "
                  f"{intervals.describe(measured[f'trivial - clean {n}'], 3)}); for reference a lookup "
                  f"table of the same samples (last outcome per pair) "
                  f"{100 * np.median(table[noisy[n]]):.1f}%, network - table "
                  f"{intervals.describe(measured[f'network - table {n}'], 3)}" for n in sizes)
        + f"; headline: SAMPLES = {weakest}, the least clear",
        measure=f"trivial - noisy {weakest}")


# report §4.2: "It was explained in class that we should expect this behavior [test error
# which gets worse after a large number of training cycles] if our training set had a
# noise component, since the network would eventually attempt to fit the noise." Per
# SAMPLES: the rise of the test error above its minimum is larger with noisy samples than
# with clean ones (paired interval above 0) and the noisy rise itself is more than 5%
# (DEVIATION: the 5% "gets worse" of fig_4_2_hidden_units), at every SAMPLES; partly at some.
FIT_RISE = 0.05


def fits_the_noise_rule(sizes) -> Rule:
    every, some = at_every_and_some(
        lambda n: all_of(above(f"rise noisy - clean {n}", 0, "above {threshold}"),
                         above(f"rise noisy {n}", FIT_RISE, "above {threshold}"),
                         sentence=f"SAMPLES = {n}"), sizes,
        "at every SAMPLES the rise of the test error above its minimum (final / minimum - 1) is "
        f"larger with noisy samples than with clean ones and the noisy rise is more than "
        f"{FIT_RISE:.0%} (95% intervals over seeds)")
    return Rule(reproduced=every, partly=some if len(sizes) > 1 else None)


def the_network_eventually_fits_the_noise(sizes, rise, clean, noisy, cycles, seed: int) -> dict:
    """3. With noise the test error rises late: the network fits the noise."""
    measured = {}
    for n in sizes:
        measured[f"rise noisy - clean {n}"] = intervals.difference(
            paired_difference(rise[noisy[n]], rise[clean[n]], seed), unit="rise of the test error")
        measured[f"rise noisy {n}"] = intervals.mean(rise[noisy[n]], seed,
                                                     unit="rise of the test error")
    return claim_by_rule(
        "noisy: with a noise component in the training set the network eventually attempts "
        f"to fit the noise: its test error rises after many cycles (P = {NOISY_P:g}).",
        fits_the_noise_rule(sizes), measured,
        f"rise of the test error above its minimum by cycle {cycles}, " + "; ".join(
            f"SAMPLES = {n}: clean {intervals.describe(intervals.mean(rise[clean[n]], seed), 3)}, "
            f"noisy {intervals.describe(measured[f'rise noisy {n}'], 3)}, noisy - clean "
            f"{intervals.describe(measured[f'rise noisy - clean {n}'], 3)}" for n in sizes),
        measure=f"rise noisy - clean {min(sizes)}")


EXPERIMENT = Experiment(
    name="sec_4_2_noisy_samples", report_figure="§4 (no figure)",
    title="World-model network on noisy samples: against clean samples and a lookup table",
    run=run, plot=plot, add_arguments=add_network_arguments, minutes=0.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
