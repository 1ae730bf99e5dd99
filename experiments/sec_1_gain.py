"""Report §1: the gain conditions of eq. (1), in the random world.

"If beta_k is a gain sequence such that 0 < beta_k < 1, sum beta_k = infinity, sum
beta_k^2 < infinity and all actions continue to be tried from all states,
P(lim Q-hat_k = Q) = 1" (§1, after eq. (1)). The report's experiments, and ours of Fig. 3,
use a constant gain, which meets the first two conditions but not the third: where the
outcome of an action is random, a constant gain keeps Q-hat moving with every sample and
never settles on Q. In the deterministic world the difference cannot show; in the
random world (P = 0.8) it should.

The Fig. 3 agent (lookup-table Q-hat and world model, the model counting outcomes in
the random world, N = 50 hypothetical experiences per real step from visited states,
Boltzmann temperature 0.05, gamma 0.9), with three gains: the constant beta = 0.5 of
Fig. 3, and ``VisitGain`` beta = 1 / (n + 1)^omega for the n-th update of a pair with
omega = 0.8 and 1 (both meet the conditions). The three share their runs' random
streams (run i of each gain starts from the same draws), so they are compared on paired
runs. Q* is the random world's (``optimal_q`` with P = 0.8); the error is mean |Q-hat -
Q*| over the (state, action) pairs the run has tried, after every trial.

Claim tested (§1), in the report's words: under a gain sequence meeting the conditions,
Q-hat converges to Q -- its error against Q* keeps falling towards 0. The report states a
limit, no finite-time ranking of gains, so the test is that the error keeps falling over
the run (from the first third's end to the second's, and on to the last trial, on the same
pairs: those tried by the end of the first third), each fall decided on its paired 95%
interval over runs. Beside it, two claims of ours (role "ours", no verdict on the report):
the gain sequence against the constant gain after the last trial, and how far Q-hat still
moves per trial under each. The temperature 0.05 is the package's (the Fig. 3 agent's), not
the report's; the theorem's conditions do not involve it.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import describe, paired_difference
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, all_of, below, claim_by_rule, sized_arg
from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.report.tabular import ConstantGain, VisitGain
from dyna_robot.worlds import GridWorld

# the Fig. 3 agent (experiments/fig_3_lookup_table.py), in its random world
GAMMA, TEMPERATURE, P_RANDOM, N_PLANNING = 0.9, 0.05, 0.8, 50
GAINS = {"constant beta = 0.5 (Fig. 3)": ConstantGain(0.5),
         "visit gain, omega = 0.8": VisitGain(0.8),
         "visit gain, omega = 1": VisitGain(1.0)}
CONSTANT, SEQUENCE = "constant beta = 0.5 (Fig. 3)", "visit gain, omega = 0.8"


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per gain (default 30; 4 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 30; 6 with --quick)")


def run_gain(world, gain, runs, n_trials, seed, q_star, checkpoints, progress) -> dict:
    """One gain's runs: steps, greedy path and |Q-hat - Q*| after every trial, and at the
    ``checkpoints`` (1-based trials) on the pairs tried by the first of them."""
    # every gain starts from the same stream: run i of each gain sees the same first draws
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    model, learner = tabular_dyna_q(world, runs, policy=Boltzmann(TEMPERATURE), gain=gain,
                                    gamma=GAMMA, rng=rng, start="visited_state")

    def measure(_trial):
        tried = model.known.reshape(learner.q.shape)  # the pairs the model has seen
        error = np.abs(learner.q - q_star[None])
        return {"q_error": (error * tried).sum(axis=(1, 2)) / np.maximum(tried.sum(axis=(1, 2)), 1),
                "greedy_path": greedy_path_lengths(world, learner.greedy_actions()),
                "q": learner.q.copy(), "tried": tried.copy()}

    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING,
                        rng=rng, measure=measure, progress=progress)
    m = result["measures"]
    # how far Q-hat moves from one trial to the next, over the pairs tried by then
    moved = np.abs(np.diff(m["q"], axis=0)) * m["tried"][:-1]
    movement = moved.sum(axis=(2, 3)) / np.maximum(m["tried"][:-1].sum(axis=(2, 3)), 1)
    # the error at the checkpoints on one fixed set of pairs per run, those tried by the
    # first checkpoint: the pairs tried by the end grow in number, and a newly tried pair
    # enters with its Q-hat far from Q*, which would hide a fall on the pairs already known
    fixed = m["tried"][checkpoints[0] - 1]
    on_fixed = np.stack([(np.abs(m["q"][k - 1] - q_star[None]) * fixed).sum(axis=(1, 2))
                         / np.maximum(fixed.sum(axis=(1, 2)), 1) for k in checkpoints], axis=1)
    return {"steps": result["steps"], "q_error": m["q_error"].T, "greedy_path": m["greedy_path"].T,
            "movement": movement.T, "q_error_fixed_pairs": on_fixed}


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=4, full=30, least=2)
    n_trials = sized_arg(args, "trials", quick=6, full=30, least=4)
    world = GridWorld(p=P_RANDOM)
    q_star = optimal_q(world, GAMMA, p=P_RANDOM)
    checkpoints = (n_trials // 3, 2 * n_trials // 3, n_trials)
    series = {label: run_gain(world, gain, runs, n_trials, args.seed, q_star, checkpoints,
                              Progress(f"sec_1 gain, {label}"))
              for label, gain in GAINS.items()}
    errors = {label: s["q_error_fixed_pairs"] for label, s in series.items()}
    falls = {label: (paired_difference(e[:, 1], e[:, 0], args.seed),
                     paired_difference(e[:, 2], e[:, 1], args.seed)) for label, e in errors.items()}
    final = {label: s["q_error"][:, -1] for label, s in series.items()}
    moves = {label: s["movement"][:, -5:].mean(axis=1) for label, s in series.items()}
    constant = np.median(series[CONSTANT]["q_error"], axis=0)
    still_falling = float(1 - constant[-1] / constant[-(n_trials // 3) - 1])
    paths = {label: s["greedy_path"][:, -1] for label, s in series.items()}
    claims = [the_gain_sequence_converges(falls, errors, checkpoints, SEQUENCE, args.seed),
              nearer_than_the_constant_gain(paired_difference(final[SEQUENCE], final[CONSTANT], args.seed),
                                            final, n_trials),
              the_gain_sequence_settles(paired_difference(moves[SEQUENCE], moves[CONSTANT], args.seed),
                                        moves, still_falling, paths)]
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "P": P_RANDOM, "gamma": GAMMA,
                       "temperature": TEMPERATURE, "n_hypothetical": N_PLANNING,
                       "gains": {label: repr(g) for label, g in GAINS.items()},
                       "checkpoints": list(checkpoints)}}


def plot(record, path):
    series = record["series"]
    fig, axes = subplots(1, 3, width=17.0, height=4.2)
    for color, (label, s) in zip(PALETTE, series.items()):
        for ax, key, first in ((axes[0, 0], "q_error", 1), (axes[0, 1], "movement", 2),
                               (axes[0, 2], "steps", 1)):
            v = np.asarray(s[key], dtype=float)
            trials = np.arange(first, v.shape[1] + first)
            lo, hi = np.percentile(v, [25, 75], axis=0)
            band(ax, trials, np.median(v, axis=0), lo, hi, label, color)
    axes[0, 0].set_yscale("log")
    axes[0, 0].set_ylabel("mean |Q-hat - Q*| over tried pairs")
    axes[0, 1].set_yscale("log")
    axes[0, 1].set_ylabel("mean |change of Q-hat| since the last trial")
    axes[0, 2].set_yscale("log")
    axes[0, 2].set_ylabel("steps per trial")
    for ax in axes[0]:
        ax.set_xlabel("trial")
        ax.legend(fontsize=7)
    cfg = record["config"]
    fig.suptitle(f"§1: constant gain against gain sequences, random world P = {cfg['P']:g} "
                 f"({cfg['runs']} paired runs, N = {cfg['n_hypothetical']}; line median, band 25-75%)",
                 fontsize=10)
    save(fig, path)


# report §1: "If beta_k is a gain sequence such that 0 < beta_k < 1, sum beta_k = infinity,
# sum beta_k^2 < infinity and all actions continue to be tried from all states,
# P(lim Q-hat_k = Q) = 1" -- a limit: read at finite time as "the error against Q* keeps
# falling", both falls (first third -> second third -> last trial) below 0 on their paired
# 95% intervals; partly where only the first is.
# DEVIATION: the report ran no experiment on it; the checkpoints and the random world
# (P = 0.8, where a constant gain cannot settle) are ours.
KEEPS_FALLING = Rule(
    reproduced=all_of(
        below("first_fall", 0.0, "the error fell from the first checkpoint to the second"),
        below("last_fall", 0.0, "from the second to the last trial (paired differences "
                                "below {threshold:g})")),
    partly=below("first_fall", 0.0, "the error fell from the first checkpoint to the second"))


def the_gain_sequence_converges(falls, errors, checkpoints, label, seed) -> dict:
    m = {"last_fall": intervals.difference(falls[label][1], unit="|Q-hat - Q*|"),
         "first_fall": intervals.difference(falls[label][0], unit="|Q-hat - Q*|")}
    return claim_by_rule(
        f"gain: with a gain sequence meeting the conditions of eq. (1) (sum beta = inf, sum "
        f"beta^2 < inf) Q-hat converges to Q: its error against Q* keeps falling towards 0 "
        f"(random world, P = {P_RANDOM:g}).",
        KEEPS_FALLING, m,
        f"{label}: mean |Q-hat - Q*| over the pairs tried by trial {checkpoints[0]}, after trials "
        + "/".join(str(k) for k in checkpoints) + " (median of runs) " + "; ".join(
            f"{g}: " + "/".join(f"{v:.4f}" for v in np.median(e, axis=0)) for g, e in errors.items())
        + f"; {label}, trial {checkpoints[1]} - trial {checkpoints[0]} {describe(falls[label][0])}"
        + f", trial {checkpoints[2]} - trial {checkpoints[1]} {describe(falls[label][1])}"
        + "; the other gain sequence, " + ", ".join(
            f"{g}: last fall {describe(f[1])}" for g, f in falls.items() if g not in (label, CONSTANT))
        + "; a finite run cannot show the limit itself, only that the fall goes on",
        measure="last_fall")


# (ours) the report gives no finite-time ranking of gains: the comparisons below are ours
NEARER = Rule(below("error", 0.0, "the gain sequence's final error minus the constant gain's is "
                                  "below {threshold:g} (paired 95% interval)"))
SETTLES = Rule(below("movement", 0.0, "the gain sequence's Q-hat moves less per trial over the "
                                      "last 5 trials than the constant gain's (paired interval "
                                      "below {threshold:g})"))


def nearer_than_the_constant_gain(error, final, n_trials) -> dict:
    return claim_by_rule(
        f"(ours) After {n_trials} trials the gain sequence ({SEQUENCE}) is nearer Q* than the "
        f"constant gain of Fig. 3 ({CONSTANT}).",
        NEARER, {"error": intervals.difference(error, unit="|Q-hat - Q*|")},
        "final mean |Q-hat - Q*| over tried pairs (median) " + ", ".join(
            f"{label}: {np.median(v):.4f}" for label, v in final.items())
        + f"; {SEQUENCE} - {CONSTANT} {describe(error)}", role="ours")


def the_gain_sequence_settles(movement, moves, still_falling, paths) -> dict:
    return claim_by_rule(
        f"(ours) The gain sequence's Q-hat settles: it moves less from trial to trial than the "
        f"constant gain's, which keeps moving with every sample of the random world.",
        SETTLES, {"movement": intervals.difference(movement, unit="|change of Q-hat| per trial")},
        "mean |change of Q-hat| per trial over the last 5 trials (median) " + ", ".join(
            f"{label}: {np.median(v):.4f}" for label, v in moves.items())
        + f", {SEQUENCE} - {CONSTANT} {describe(movement)}; the constant gain's median error "
          f"over tried pairs still fell {100 * still_falling:.0f}% over the last third of the run; "
          "final greedy path <= 17 steps in " + ", ".join(
              f"{label}: {100 * np.mean(p <= 17):.0f}%" for label, p in paths.items()) + " of runs",
        role="ours")


EXPERIMENT = Experiment(
    name="sec_1_gain", report_figure="§1 eq. (1) (no figure)",
    title="The gain conditions of eq. (1): constant gain against gain sequences, P = 0.8",
    run=run, plot=plot, add_arguments=add_arguments, minutes=1.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
