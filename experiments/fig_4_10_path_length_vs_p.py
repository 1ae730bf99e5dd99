"""Report Fig. 4.10: "Path Length vs. P".

The §4 system (lookup-table Q-hat, network world model, the §4 schedule) in a random
world that applies the chosen action with probability P (otherwise one of the other
three, see ``GridWorld.applied_actions``), for P from 1 down to 0.5, 50 runs per P, both
network agents of ``dyna_robot/report/neural_dyna.py``.

Claims tested (report §4.3):
1. "P = 1 is the deterministic case, and it can be seen that this case is actually the
   worst."
2. "the noise actually helps the system to converge."
3. The explanation: "When the system is performing its random walk, the robot will
   sometimes try to go up, and actually go down. If down is a barrier the world rewards
   a negative reward. ... This 'false' teaching, increases the initial walk of the robot.
   The increase in the initial walk, increases the number of training samples shown to
   the network, which improves the world model."
4. (§4) "a neural network should be able to model a world which is stochastic ... [our
   experiments] demonstrate the ability of neural networks to perform adequately ... in
   the case of a stochastic world": at P = 0.8 the greedy path after the last trial is
   near-optimal (<= 17 steps) in more than half of the runs.
Claim 1 is judged on the figure's own quantity, path length (the steps of the last
trial): P = 1 against each other P, a difference of means over independent runs with its
bootstrap 95% interval. Convergence (claim 2) is measured by the trials until the greedy
path (followed in the deterministic maze) first takes at most 17 steps (our threshold);
a run that never gets there counts as one trial more than were run. The explanation
(claim 3) is tested with the first walk's length and the share of the maze's (state,
action) pairs the network answers wrongly after trial 1. Claims 2 and 3 are rank
correlations with P over every run, with a bootstrap 95% interval (runs resampled within
each P). Every verdict is decided on its interval: inconclusive where it straddles the
threshold.
The package's contrast network (trained to criterion), which the report never ran, runs
through this script's ``run`` in ``experiments/contrast_network.py``, outside `dyna-robot
reproduce`: no verdict here rests on it.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import UNTESTABLE, Experiment, Progress, claim, main
from dyna_robot.report.neural_dyna import (MAX_STEPS, N_PLANNING, REPORT_NETWORK, REPORT_NETWORK_S4,
                                           TRAINED_NETWORK, is_ours, naming_choices, run_agent,
                                           training_stops)
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import LEVEL, N_BOOTSTRAP, bootstrap_generator, independent_difference
from dyna_robot.infra.rules import Rule, Test, above, all_of, any_of, below, claim_by_rule, sized, sized_arg
from dyna_robot.worlds import GridWorldPerLane

P_VALUES = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
QUICK_P = (1.0, 0.5)
# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, REPORT_NETWORK_S4)
# the package's contrast network, which the report never ran, runs through this script's
# ``run`` in ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`)
CONTRAST_AGENTS = (TRAINED_NETWORK,)
CLOSE = 17


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per P (default 50; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 8; 3 with --quick)")


def trials_to_converge(greedy: np.ndarray) -> np.ndarray:
    """(trials, lanes) greedy path lengths -> first trial (1-based) with a path <= CLOSE."""
    ok = greedy <= CLOSE
    return np.where(ok.any(axis=0), ok.argmax(axis=0) + 1, greedy.shape[0] + 1)


def run(args, agents=AGENTS) -> dict:
    # 50 runs per P (30 before: "P = 1 is the worst" was inconclusive on one of three
    # master seeds); the contrast network's runs left this script, which pays for them
    runs = sized_arg(args, "runs", quick=2, full=50, least=1)
    n_trials = sized_arg(args, "trials", quick=3, full=8, least=2)
    ps = sized(args, quick=QUICK_P, full=P_VALUES)
    rng = np.random.default_rng(args.seed)
    series, claims = {}, []
    for agent in agents:
        entry, conv, walks, errors, last, final = {"short": agent.short}, [], [], [], [], []
        # every P as lanes of one batch (lane = P index * runs + run), each lane with its P
        world = GridWorldPerLane(np.repeat(ps, runs), bump_reward=-1.0)
        result = run_agent(agent, world, runs * len(ps), n_trials, rng,
                           progress=Progress(f"fig_4_10 {agent.short}, every P"))
        m = result["measures"]
        for i, p in enumerate(ps):
            lanes = np.arange(i * runs, (i + 1) * runs)
            conv.append(trials_to_converge(m["greedy_path"][:, lanes]))
            walks.append(result["steps"][lanes, 0])
            last.append(result["steps"][lanes, -1])
            final.append(m["greedy_path"][-1, lanes])
            errors.append(m["wrong_share"][0][lanes])
            stops = (training_stops(result["training_log"], lanes)
                     if "training_log" in result else None)
            entry[f"P = {p:g}"] = {"steps": result["steps"][lanes],
                                   "truncated": result["truncated"][lanes],
                                   "greedy_path": m["greedy_path"][:, lanes].T,
                                   "trials_to_converge": conv[-1],
                                   "model_wrong_share_after_trial_1": errors[-1],
                                   "training_stops": stops}
        series[agent.label] = entry
        claims += naming_choices(agent, agent_claims(agent.label, ps, conv, walks, errors, last,
                                                     final, n_trials, args.seed, ours=is_ours(agent)))
    return {"series": series, "claims": claims,
            "config": {"P": list(ps), "runs": runs, "trials": n_trials, "close": CLOSE,
                       "planning_per_trial": N_PLANNING, "max_steps_per_trial": MAX_STEPS,
                       "agents": [vars(a) for a in agents]}}


def plot(record, path):
    """Top row: each agent's path length per trial, one curve per P. Bottom row: the
    quantity the report plots, path length (the last trial) against P; the trials until
    the greedy path is near-optimal; and the report's explanation (first walk, model
    error after trial 1)."""
    series = record["series"]
    ps = record["config"]["P"]
    cols = max(len(series), 3)
    fig, axes = subplots(2, cols, width=5.2 * cols, height=8.0)
    for ax in axes[0, len(series):]:
        ax.set_axis_off()
    ax2 = axes[1, 2].twinx()  # model error on a second axis
    for j, (label, entry) in enumerate(series.items()):
        ax = axes[0, j]
        short = entry.get("short", label[:20])
        for color, p in zip(PALETTE, ps):
            steps = np.asarray(entry[f"P = {p:g}"]["steps"], dtype=float)
            trials = np.arange(1, steps.shape[1] + 1)
            lo, hi = np.percentile(steps, [25, 75], axis=0)
            band(ax, trials, np.median(steps, axis=0), lo, hi, f"P = {p:g}", color)
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel("steps (path length)")
        ax.set_title(short, fontsize=9)
        ax.legend(fontsize=7)
        last = [np.asarray(entry[f"P = {p:g}"]["steps"], dtype=float)[:, -1] for p in ps]
        conv = [np.asarray(entry[f"P = {p:g}"]["trials_to_converge"], dtype=float) for p in ps]
        err = [np.asarray(entry[f"P = {p:g}"]["model_wrong_share_after_trial_1"]) for p in ps]
        walk = [np.asarray(entry[f"P = {p:g}"]["steps"], dtype=float)[:, 0] for p in ps]
        band(axes[1, 0], ps, [np.median(v) for v in last], [np.percentile(v, 25) for v in last],
             [np.percentile(v, 75) for v in last], short, PALETTE[j])
        band(axes[1, 1], ps, [np.median(c) for c in conv], [np.percentile(c, 25) for c in conv],
             [np.percentile(c, 75) for c in conv], short, PALETTE[j])
        axes[1, 2].plot(ps, [np.median(w) for w in walk], "o-", color=PALETTE[j], label=short)
        ax2.plot(ps, [100 * np.median(e) for e in err], "s--", color=PALETTE[j], alpha=0.6)
    axes[1, 0].set_yscale("log")
    axes[1, 0].set_ylabel("steps in the last trial")
    axes[1, 0].set_title("path length against P (the report's Fig. 4.10)")
    axes[1, 1].set_title(f"trials until the greedy path is <= {record['config']['close']} steps")
    axes[1, 2].set_ylabel("median first walk (steps), circles")
    ax2.set_ylabel("model wrong after trial 1 (%), squares")
    axes[1, 2].set_title("the explanation: first walk and model error")
    for ax in axes[1, :3]:
        ax.set_xlabel("P")
        ax.legend(fontsize=7)
    runs = record["config"]["runs"]
    fig.suptitle(f"Fig. 4.10: path length against P ({runs} runs per P; line: median, band: 25-75%)",
                 fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------

def rank_correlation(groups, values, seed: int, n_bootstrap: int = N_BOOTSTRAP) -> dict:
    """Spearman's rank correlation of P with a per-run value over all runs, as a measure:
    its 95% interval by the percentile bootstrap, the runs resampled within each P (each P
    keeps its number of runs, so P itself keeps its spread). ``groups``: one P a group,
    ``values``: one array of per-run values a group."""
    x = np.concatenate([np.full(len(v), g, dtype=float) for g, v in zip(groups, values)])
    y = np.concatenate([np.asarray(v, dtype=float) for v in values])
    rng = bootstrap_generator(seed)
    starts = np.cumsum([0] + [len(v) for v in values])[:-1]
    picks = np.concatenate([s + rng.integers(0, len(v), size=(n_bootstrap, len(v)))
                            for s, v in zip(starts, values)], axis=1)  # (bootstrap, runs)
    rx = intervals.average_ranks(x[None, :])[0]  # P is the same in every resample: its ranks too
    ry = intervals.average_ranks(y[picks])
    rx, ry = rx - rx.mean(), ry - ry.mean(axis=1, keepdims=True)
    denom = np.sqrt((rx ** 2).sum() * (ry ** 2).sum(axis=1))
    rhos = np.where(denom > 0, (ry * rx).sum(axis=1) / np.where(denom > 0, denom, 1), 0.0)
    low, high = np.quantile(rhos, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return {"value": spearman(x, y), "interval": [float(low), float(high)], "n": int(len(y)),
            "method": "bootstrap", "unit": "rank correlation with P"}


def _key(p) -> str:
    return f"P 1 - P {p:g}"


def worst_rule(others) -> Rule:
    """The rule of claim 1 for the P values ``others`` (every P but 1)."""
    return Rule(all_of(*(above(_key(p), 0.0, f"P = 1's mean last-trial path is longer than at "
                               f"P = {p:g} (difference of means above {{threshold}})")
                         for p in others),
                       sentence="P = 1's mean last-trial path length is longer than at every "
                                "other P (each independent difference of means above 0)"))


# report §4.3: "Figure 4.10 shows typical behavior of the system with several different
# values of P. P = 1 is the deterministic case, and it can be seen that this case is
# actually the worst." -- on the figure's own quantity, path length: the steps of the last
# trial, P = 1 against each other P (independent runs: a difference of means with its
# bootstrap interval). Reproduced if P = 1 is longer than every other P beyond noise; not
# reproduced if some P is as long or longer beyond noise; inconclusive otherwise.
def the_deterministic_world_is_the_worst(name, ps, last_steps, conv, n_trials, seed,
                                         ours=False) -> dict:
    """1. The deterministic world (P = 1) is the worst."""
    measured = {_key(p): intervals.difference(
        independent_difference(last_steps[0], w, seed), unit="steps")
        for p, w in zip(ps[1:], last_steps[1:])}
    closest = min(measured, key=lambda k: measured[k]["value"])
    med_conv = [np.median(c) for c in conv]
    return claim_by_rule(
        f"{'(ours) ' * ours}{name}: the deterministic world (P = 1) is the worst.",
        worst_rule(ps[1:]), measured,
        "mean (median) steps in the last trial " + ", ".join(
            f"P {p:g}: {np.mean(w):.0f} ({np.median(w):.0f})" for p, w in zip(ps, last_steps))
        + "; P = 1 minus each P: " + ", ".join(
            f"{p:g}: {measured[_key(p)]['value']:+.0f} [{measured[_key(p)]['interval'][0]:+.0f}, "
            f"{measured[_key(p)]['interval'][1]:+.0f}]" for p in ps[1:])
        + f"; median trials until the greedy path takes <= {CLOSE} steps ({n_trials + 1}: "
          "never): " + ", ".join(f"P {p:g}: {c:.1f}" for p, c in zip(ps, med_conv))
        + f"; headline: the closest P ({closest})",
        measure=closest, role="ours" if ours else None)


# where the median run converges at no P, the measure ties almost every run at "never"
# and cannot separate the settings the claim compares: untestable, not "not reproduced"
NONE_CONVERGED = Test("the median run converges at no P (the measure ties almost every run "
                      "at 'never')", lambda m: bool((m["median_trials"] == m["never"]).all()))

# report §4.3: "The most surprising effect for us was that the noise actually helps the
# system to converge." -- the rank correlation of P with the trials until the greedy path
# is near-optimal (<= 17 steps, our threshold: the report gives none), over every run:
# positive beyond noise (less P, fewer trials) reproduced; negative beyond noise not.
# DEVIATION: "converge" as the greedy path within 17 steps is ours.
NOISE_HELPS = Rule(
    reproduced=above("rho", 0.0, "the rank correlation of P with the trials to converge is "
                     "above {threshold} (less P, fewer trials)"),
    untestable=NONE_CONVERGED)


def noise_helps_to_converge(name, ps, conv, n_trials, seed, ours=False) -> dict:
    """2. Noise helps the system converge."""
    med_conv = np.array([np.median(c) for c in conv])
    converged = [float(np.mean(c <= n_trials)) for c in conv]
    measured = {"rho": rank_correlation(ps, conv, seed), "median_trials": med_conv,
                "never": n_trials + 1}
    return claim_by_rule(
        f"{'(ours) ' * ours}{name}: noise helps the system converge.",
        NOISE_HELPS, measured,
        f"rank correlation of P with the trials until the greedy path takes <= {CLOSE} steps, "
        f"over all runs (positive: less P, fewer trials); runs converged within {n_trials} "
        "trials " + ", ".join(f"P {p:g}: {100 * c:.0f}%" for p, c in zip(ps, converged))
        + "; median trials " + ", ".join(f"P {p:g}: {c:.1f}" for p, c in zip(ps, med_conv)),
        measure="rho", role="ours" if ours else None)


# report §4.3: "When the system is performing its random walk, the robot will sometimes
# try to go up, and actually go down. ... This 'false' teaching, increases the initial
# walk of the robot. The increase in the initial walk, increases the number of training
# samples shown to the network, which improves the world model." -- two parts: the first
# walk lengthens as P falls (rank correlation of P with its steps below 0 beyond noise),
# and the model after trial 1 improves as P falls (the correlation of P with its share of
# wrong answers above 0 beyond noise). Both: reproduced; one: partly.
EXPLANATION = Rule(
    reproduced=all_of(below("rho_walk", 0.0, "the first walk lengthens as P falls (rank "
                            "correlation below {threshold})"),
                      above("rho_err", 0.0, "the model after trial 1 improves as P falls "
                            "(rank correlation of P with its wrong share above {threshold})")),
    partly=any_of(below("rho_walk", 0.0, "the first"), above("rho_err", 0.0, "the second"),
                  sentence="one of the two"))


def noise_lengthens_the_walk_and_betters_the_model(name, ps, first_walk, model_error, seed,
                                                   ours=False) -> dict:
    """3. The explanation: a longer first walk, a better world model."""
    med_walk = [np.median(w) for w in first_walk]
    med_err = [np.median(e) for e in model_error]
    measured = {"rho_walk": rank_correlation(ps, first_walk, seed),
                "rho_err": rank_correlation(ps, model_error, seed)}
    return claim_by_rule(
        f"{'(ours) ' * ours}{name}: explanation -- noise lengthens the first walk, and the "
        "longer walk gives a better world model.",
        EXPLANATION, measured,
        "median first walk " + ", ".join(f"P {p:g}: {w:.0f}" for p, w in zip(ps, med_walk))
        + f" steps (rank correlation with P over all runs {intervals.describe(measured['rho_walk'])}); "
          "median share of pairs the model answers wrongly after trial 1 " + ", ".join(
              f"P {p:g}: {100 * e:.0f}%" for p, e in zip(ps, med_err))
        + f" (rank correlation with P over all runs {intervals.describe(measured['rho_err'])})",
        measure="rho_walk", role="ours" if ours else None)


# report §4: "a neural network should be able to model a world which is stochastic. We
# have designed experiments that demonstrate the ability of neural networks to perform
# adequately ... in the case of a stochastic world." Read at P = 0.8 (the random world of
# the package's other stochastic checks): the greedy path after the last trial, followed
# in the deterministic maze, takes <= CLOSE steps in more than half of the runs (Wilson).
# DEVIATION: "adequately" as the near-optimal share of the §4.3 claims is ours.
ADEQUATE_P = 0.8
ADEQUATE = Rule(above("close", 0.5, f"at P = {ADEQUATE_P:g} the greedy path after the last "
                                    f"trial takes <= {CLOSE} steps in more than "
                                    "{threshold:.0%} of the runs"))


def adequate_in_a_stochastic_world(name, ps, final_greedy, n_trials, ours=False) -> dict:
    """4. The network world model performs adequately in a stochastic world (P = 0.8)."""
    text = (f"{'(ours) ' * ours}{name}: the network world model performs adequately in a "
            f"stochastic world (P = {ADEQUATE_P:g}).")
    shares = ", ".join(f"P {p:g}: {100 * np.mean(g <= CLOSE):.0f}%" for p, g in zip(ps, final_greedy))
    evidence = (f"greedy path after trial {n_trials} <= {CLOSE} steps (followed in the "
                f"deterministic maze) in {shares} of the runs")
    if ADEQUATE_P not in ps:
        return claim(text, UNTESTABLE, evidence + f"; P = {ADEQUATE_P:g} was not run",
                     role="ours" if ours else None)
    close = final_greedy[list(ps).index(ADEQUATE_P)] <= CLOSE
    return claim_by_rule(text, ADEQUATE, {"close": intervals.share(close)}, evidence,
                         role="ours" if ours else None)


def agent_claims(name: str, ps, conv, first_walk, model_error, last_steps, final_greedy,
                 n_trials: int, seed: int, ours: bool = False) -> list[dict]:
    """The four claims for one network agent."""
    return [the_deterministic_world_is_the_worst(name, ps, last_steps, conv, n_trials, seed, ours),
            noise_helps_to_converge(name, ps, conv, n_trials, seed, ours),
            noise_lengthens_the_walk_and_betters_the_model(name, ps, first_walk, model_error,
                                                           seed, ours),
            adequate_in_a_stochastic_world(name, ps, final_greedy, n_trials, ours)]


EXPERIMENT = Experiment(
    name="fig_4_10_path_length_vs_p", report_figure="Fig. 4.10",
    title="Path length against P, the probability the world applies the chosen action",
    run=run, plot=plot, add_arguments=add_arguments, minutes=2.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
