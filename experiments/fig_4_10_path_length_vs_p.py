"""Report Fig. 4.10: "Path Length vs. P".

The §4 system (lookup-table Q-hat, network world model, the §4 schedule) in a random
world that applies the chosen action with probability P (otherwise one of the other
three, see ``GridWorld.applied_actions``), for P from 1 down to 0.5, 30 runs per P, both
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
Convergence is measured by the trials until the greedy path (followed in the
deterministic maze) first takes at most 17 steps; a run that never gets there counts as
one trial more than were run. The explanation is tested with the first walk's length and
the share of the maze's (state, action) pairs the network answers wrongly after trial 1.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.report.neural_dyna import MAX_STEPS, N_PLANNING, REPORT_NETWORK, REPORT_NETWORK_S4, TRAINED_NETWORK, run_agent
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.worlds import GridWorld

P_VALUES = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
QUICK_P = (1.0, 0.5)
# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, TRAINED_NETWORK, REPORT_NETWORK_S4)
CLOSE = 17


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per P (default 30; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 8; 3 with --quick)")


def trials_to_converge(greedy: np.ndarray) -> np.ndarray:
    """(trials, lanes) greedy path lengths -> first trial (1-based) with a path <= CLOSE."""
    ok = greedy <= CLOSE
    return np.where(ok.any(axis=0), ok.argmax(axis=0) + 1, greedy.shape[0] + 1)


# -- the claims, each with its rule ---------------------------------------------------------

# where no run of any P converges, the measure ties every P at "never" and cannot separate
# the settings the claim compares: untestable, not "not reproduced"
NONE_CONVERGED = Test("the median run converges at no P (the measure ties every P at 'never')",
                      lambda m: bool((m["median_trials"] == m["never"]).all()))


def _p1_needs_the_most(med_conv) -> bool:
    """P = 1 needs the most trials, tied or not, and some P fewer."""
    return med_conv[0] == med_conv.max() and not (med_conv == med_conv[0]).all()


WORST = Rule(
    reproduced=Test("P = 1 needs strictly the most",
                    lambda m: _p1_needs_the_most(m["median_trials"])
                    and (m["median_trials"][1:] < m["median_trials"][0]).all()),
    partly=Test("tied for the most with another P needing fewer",
                lambda m: _p1_needs_the_most(m["median_trials"])),
    untestable=NONE_CONVERGED)


def the_deterministic_world_is_the_worst(name, ps, med_conv, last_steps, n_trials, converged,
                                         none) -> dict:
    """1. The deterministic world (P = 1) is the worst."""
    table = ", ".join(f"P {p:g}: {c:.1f}" for p, c in zip(ps, med_conv))
    return claim_by_rule(
        f"{name}: the deterministic world (P = 1) is the worst.",
        WORST, {"median_trials": med_conv, "never": n_trials + 1},
        f"median trials until the greedy path takes <= {CLOSE} steps ({n_trials + 1}: never): "
        f"{table}{none}; median steps in the last trial " + ", ".join(
            f"P {p:g}: {np.median(w):.0f}" for p, w in zip(ps, last_steps)))


NOISE_HELPS = Rule(
    reproduced=Test("the rank correlation is >= {strong}", lambda m, strong: m["rho"] >= strong,
                    strong=0.5),
    partly=Test("> {floor}", lambda m, floor: m["rho"] > floor, floor=0),
    untestable=NONE_CONVERGED)


def noise_helps_to_converge(name, ps, med_conv, n_trials, none) -> dict:
    """2. Noise helps the system converge."""
    rho = spearman(ps, med_conv)
    return claim_by_rule(
        f"{name}: noise helps the system converge.",
        NOISE_HELPS, {"rho": rho, "median_trials": med_conv, "never": n_trials + 1},
        f"rank correlation of P with the median trials to converge {rho:+.2f} (positive: less "
        f"P, fewer trials){none}")


EXPLANATION = Rule(
    reproduced=Test("the first walk lengthens (correlation <= {walk}) and the model improves "
                    "(>= +{model}) as P falls",
                    lambda m, walk, model: m["rho_walk"] <= walk and m["rho_err"] >= model,
                    walk=-0.5, model=0.5),
    partly=Test("one", lambda m, walk, model: m["rho_walk"] <= walk or m["rho_err"] >= model,
                walk=-0.5, model=0.5))


def noise_lengthens_the_walk_and_betters_the_model(name, ps, first_walk, med_err) -> dict:
    """3. The explanation: a longer first walk, a better world model."""
    med_walk = np.array([np.median(w) for w in first_walk])
    # the first walk never uses the model, so it is compared over every run, not medians
    rho_walk = spearman(np.repeat(ps, [len(w) for w in first_walk]), np.concatenate(first_walk))
    rho_err = spearman(ps, med_err)
    return claim_by_rule(
        f"{name}: explanation -- noise lengthens the first walk, and the longer walk gives a "
        "better world model.",
        EXPLANATION, {"rho_walk": rho_walk, "rho_err": rho_err},
        "median first walk " + ", ".join(f"P {p:g}: {w:.0f}" for p, w in zip(ps, med_walk))
        + f" steps (rank correlation with P over all runs {rho_walk:+.2f}); median share of pairs the model "
          "answers wrongly after trial 1 " + ", ".join(
              f"P {p:g}: {100 * e:.0f}%" for p, e in zip(ps, med_err))
        + f" (rank correlation with P {rho_err:+.2f})")


def agent_claims(name: str, ps, conv, first_walk, model_error, last_steps,
                 n_trials: int) -> list[dict]:
    """The three claims for one network agent."""
    med_conv = np.array([np.median(c) for c in conv])
    med_err = np.array([np.median(e) for e in model_error])
    converged = float(np.mean(np.concatenate(conv) <= n_trials))
    none = (f"; the median run converges at no P in {n_trials} trials ({100 * converged:.0f}% "
            f"of all runs converge)" if (med_conv > n_trials).all() else "")
    return [the_deterministic_world_is_the_worst(name, ps, med_conv, last_steps, n_trials,
                                                 converged, none),
            noise_helps_to_converge(name, ps, med_conv, n_trials, none),
            noise_lengthens_the_walk_and_betters_the_model(name, ps, first_walk, med_err)]


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=2, full=30)
    n_trials = args.trials if args.trials is not None else sized(args, quick=3, full=8)
    if runs < 1 or n_trials < 2:
        raise ValueError("--runs must be >= 1 and --trials >= 2")
    ps = sized(args, quick=QUICK_P, full=P_VALUES)
    rng = np.random.default_rng(args.seed)
    series, claims = {}, []
    for agent in AGENTS:
        entry, conv, walks, errors, last = {"short": agent.short}, [], [], [], []
        for p in ps:
            world = GridWorld(p=p, bump_reward=-1.0)
            result = run_agent(agent, world, runs, n_trials, rng,
                               progress=Progress(f"fig_4_10 {agent.short} P={p:g}"))
            m = result["measures"]
            conv.append(trials_to_converge(m["greedy_path"]))
            walks.append(result["steps"][:, 0])
            last.append(result["steps"][:, -1])
            errors.append(m["wrong_share"][0])
            entry[f"P = {p:g}"] = {"steps": result["steps"], "truncated": result["truncated"],
                                   "greedy_path": m["greedy_path"].T, "trials_to_converge": conv[-1],
                                   "model_wrong_share_after_trial_1": errors[-1],
                                   "training_stops": result.get("training_stops")}
        series[agent.label] = entry
        claims += agent_claims(agent.label, ps, conv, walks, errors, last, n_trials)
    return {"series": series, "claims": claims,
            "config": {"P": list(ps), "runs": runs, "trials": n_trials, "close": CLOSE,
                       "planning_per_trial": N_PLANNING, "max_steps_per_trial": MAX_STEPS,
                       "agents": [vars(a) for a in AGENTS]}}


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


EXPERIMENT = Experiment(
    name="fig_4_10_path_length_vs_p", report_figure="Fig. 4.10",
    title="Path length against P, the probability the world applies the chosen action",
    run=run, plot=plot, add_arguments=add_arguments, minutes=2.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
