"""MPC in the grid world with the lookup-table model: the discrete counterpart of the
robot's CEM-MPC, where the search is exhaustive and everything is small.

Every agent runs the report's loop (``dyna.run_dyna``) on the Fig. 2 maze, 30 runs, with
a lookup-table model learned by trial and error, Q-hat learned by eq. (1) from real steps
(gamma 0.9, beta 0.5, epsilon-greedy 0.1):

* Q-learning: no model used (N = 0, no search);
* MPC, k = 1 .. 5: at each real step all 4^k action sequences are scored through the
  model, bootstrapped by Q-hat at their end (``dyna_robot/mpc/table_mpc.py``); N = 0;
* Dyna-Q, N = 50: the report's way -- no search, 50 hypothetical experiences per real step.

Claim tested (ours): planning at decision time speeds learning more the further it looks
(fewer trials to a near-shortest path as k grows), at a search cost that grows as 4^k.
"""

from __future__ import annotations

import time

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.mpc.table_mpc import TableMPC
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized, sized_arg
from dyna_robot.report.policies import EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

GAMMA, BETA, EPSILON, N_DYNA, GOOD = 0.9, 0.5, 0.1, 50, 17


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per agent (default 30; 4 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 20; 4 with --quick)")


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=4, full=30, least=1)
    n_trials = sized_arg(args, "trials", quick=4, full=20, least=2)
    horizons = sized(args, quick=(1, 2, 3), full=(1, 2, 3, 4, 5))
    world = GridWorld()
    rng = np.random.default_rng(args.seed)
    agents = {"Q-learning (N = 0)": (None, 0)}
    agents.update({f"MPC, k = {k}": (k, 0) for k in horizons})
    agents[f"Dyna-Q (N = {N_DYNA})"] = (None, N_DYNA)
    series, timing = {}, {}
    for label, (k, n) in agents.items():
        model, q = tabular_dyna_q(world, runs, policy=EpsilonGreedy(EPSILON), gain=ConstantGain(BETA),
                                  gamma=GAMMA, rng=rng)
        learner = q if k is None else TableMPC(q, model, world, k)
        t0 = time.process_time()
        result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=n, rng=rng,
                            max_steps_per_trial=3000)
        steps = result["steps"]
        median = np.median(steps, axis=0)
        good = np.nonzero(median <= GOOD)[0]
        cpu = time.process_time() - t0
        # the CPU cost is this machine's: kept apart from the numbers a seed fixes
        timing[label] = {"cpu_s": cpu, "cpu_ms_per_step": 1000 * cpu / steps.sum()}
        series[label] = {"steps": steps, "median": median,
                         "trials_to_good": int(good[0]) + 1 if len(good) else None,
                         "sequences_per_step": 4 ** k if k else 0,
                         "hypothetical_per_step": n}
    claims = [planning_further_ahead_speeds_learning(series, horizons, n_trials)]
    return {"series": series, "claims": claims, "timing": timing,
            "config": {"runs": runs, "trials": n_trials, "gamma": GAMMA, "beta": BETA,
                       "epsilon": EPSILON, "horizons": list(horizons), "n_dyna": N_DYNA,
                       "good": GOOD, "optimum": shortest_path_length(dyna_maze())}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    ax = axes[0, 0]
    for color, (label, s) in zip(PALETTE * 2, record["series"].items()):
        median = np.asarray(s["median"], dtype=float)
        ax.plot(np.arange(1, len(median) + 1), median, "o-", ms=3, color=color, label=label)
    ax.axhline(record["config"]["optimum"], color="0.3", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("steps (median over runs)")
    ax.legend(fontsize=7)
    ax.set_title(f"Grid maze, {record['config']['runs']} runs per agent", fontsize=9)
    ax = axes[0, 1]
    horizons = record["config"]["horizons"]
    measured = record.get("runtime", {}).get("measured") or record["series"]  # older records
    cpu = [measured[f"MPC, k = {k}"]["cpu_ms_per_step"] for k in horizons]
    ax.semilogy(horizons, cpu, "o-", color=PALETTE[0], label=f"MPC ({record['config']['runs']} runs as lanes)")
    ax.semilogy(horizons, [4.0 ** (k - horizons[-1]) * cpu[-1] for k in horizons], ":",
                color="0.4", label="4^k, through the last point")
    ax.set_xlabel("horizon k")
    ax.set_ylabel("CPU milliseconds per real step")
    ax.legend()
    ax.set_title("The price of looking further", fontsize=9)
    save(fig, path)


# -- the claim and its rule -----------------------------------------------------------------

LOOKING_FURTHER = Rule(
    reproduced=Test("the trend is <= {trend} and the longest horizon beats Q-learning",
                    lambda m, trend: m["trend"] <= trend and m["longest"] < m["q_only"], trend=-0.9),
    partly=Test("it beats Q-learning only", lambda m: m["longest"] < m["q_only"]))


def planning_further_ahead_speeds_learning(series, horizons, n_trials) -> dict:
    """(ours) Planning at decision time speeds learning more the further it looks."""
    to_good = [series[f"MPC, k = {k}"]["trials_to_good"] or n_trials + 1 for k in horizons]
    trend = spearman(np.array(horizons, dtype=float), np.array(to_good, dtype=float))
    dyna = series[f"Dyna-Q (N = {N_DYNA})"]["trials_to_good"] or n_trials + 1
    q_only = series["Q-learning (N = 0)"]["trials_to_good"] or n_trials + 1
    evidence = "; ".join(
        f"{label}: median steps {', '.join(f'{m:.0f}' for m in s['median'][:5])}, ...; first trial with "
        f"median <= {GOOD}: {s['trials_to_good'] or 'never'}; {s['sequences_per_step']} sequences "
        f"scored per real step"
        for label, s in series.items())
    return claim_by_rule(
        "(ours) Planning at decision time with the learned lookup-table model speeds learning "
        "more the further it looks (it scores 4^k sequences per real step).",
        LOOKING_FURTHER, {"trend": trend, "longest": to_good[-1], "q_only": q_only},
        f"{evidence}; Spearman of trials-to-good against k {trend:+.2f}; Dyna-Q (N = {N_DYNA}) "
        f"{dyna} trials")


EXPERIMENT = Experiment(
    name="mpc_grid", report_figure="— (MPC)", group="robot",
    title="MPC with the lookup-table model in the grid world: horizon against trials and cost",
    run=run, plot=plot, add_arguments=add_arguments, minutes=1, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
