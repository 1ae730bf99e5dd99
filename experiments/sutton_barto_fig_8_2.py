"""Sutton & Barto, Reinforcement Learning (2nd ed.), Fig. 8.2: Dyna-Q on the Dyna maze.

The report's world (its Fig. 2) is the textbook's Dyna maze, so the textbook's figure is
an independent cross-check of our lookup-table Dyna-Q. Caption: "A simple maze (inset)
and the average learning curves for Dyna-Q agents varying in their number of planning
steps (n) per real step. The task is to travel from S to G as quickly as possible."

Settings of the textbook: epsilon-greedy with epsilon = 0.1 (ties at random), step size
alpha = 0.1, gamma = 0.95, Q initialised to 0, planning from random previously observed
(state, action) pairs, n in {0, 5, 50}, 50 episodes, averaged over 30 runs.

Claim tested (textbook p. 165): "the nonplanning agent took about 25 episodes to reach
(epsilon-)optimal performance, whereas the n = 5 agent took about five episodes, and the
n = 50 agent took only three episodes."
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.dyna import run_dyna
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.stats.intervals import describe
from dyna_robot.stats.paired import LEVEL, bootstrap_generator
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule, sized_arg
from dyna_robot.report.policies import EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.worlds import GridWorld

PLANNING_STEPS = (0, 5, 50)

NEAR_OPTIMAL = 20  # mean steps per episode counted as (epsilon-)optimal: 14 + epsilon's detours


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="independent runs (default 30; 5 with --quick)")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per run (default 50)")


def episodes_to_near_optimal(mean_steps: np.ndarray) -> int | None:
    """First episode (1-based) from which the mean stays at or below NEAR_OPTIMAL."""
    above = np.flatnonzero(mean_steps > NEAR_OPTIMAL)
    first = 1 if len(above) == 0 else int(above[-1]) + 2
    return first if first <= len(mean_steps) else None


def reached_with_interval(steps: np.ndarray, seed: int, n_bootstrap: int = 2000) -> dict:
    """Episodes to (epsilon-)optimal of the runs' mean curve, as a measure: the percentile
    bootstrap over runs (the runs resampled with replacement, the mean curve and its first
    episode at or below NEAR_OPTIMAL found again in each resample). A resample that never
    gets there counts as one episode past the last, so the interval stays finite."""
    runs, episodes = steps.shape
    value = episodes_to_near_optimal(steps.mean(axis=0))
    rng = bootstrap_generator(seed)
    means = steps[rng.integers(0, runs, size=(n_bootstrap, runs))].mean(axis=1)
    over = means > NEAR_OPTIMAL
    # the last episode above the line, + 2 (1-based, the one after it); 1 where none is
    last_above = np.where(over.any(axis=1), episodes - 1 - np.argmax(over[:, ::-1], axis=1), -1)
    firsts = last_above + 2
    low, high = np.quantile(firsts, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    value = value if value is not None else episodes + 1
    # a step statistic's percentile interval can miss its own value: widened to hold it
    low, high = min(low, value), max(high, value)
    return {"value": float(value),
            "interval": [float(low), float(high)], "n": int(runs),
            "method": "bootstrap", "unit": "episodes"}


def differences(steps_by_n: dict, seed: int, n_bootstrap: int = 2000) -> dict:
    """Bootstrap intervals of the differences in episodes to near-optimal between the
    n's (their runs are independent: each resampled on its own)."""
    out = {}
    for a, b in ((0, 5), (5, 50)):
        rng = bootstrap_generator(seed + a + b)
        draws = []
        for n in (a, b):
            s = steps_by_n[n]
            means = s[rng.integers(0, len(s), size=(n_bootstrap, len(s)))].mean(axis=1)
            over = means > NEAR_OPTIMAL
            draws.append(np.where(over.any(axis=1),
                                  s.shape[1] + 1 - np.argmax(over[:, ::-1], axis=1), 1))
        d = draws[0] - draws[1]
        value = (episodes_to_near_optimal(steps_by_n[a].mean(axis=0)) or s.shape[1] + 1) - \
                (episodes_to_near_optimal(steps_by_n[b].mean(axis=0)) or s.shape[1] + 1)
        low, high = np.quantile(d, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
        low, high = min(low, value), max(high, value)  # as in reached_with_interval
        out[f"n={a} - n={b}"] = {"value": float(value), "interval": [float(low), float(high)],
                                 "n": 2 * len(s), "method": "independent bootstrap",
                                 "unit": "episodes"}
    return out


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=5, full=30, least=1)
    if args.episodes < 1:
        raise ValueError("--episodes must be at least 1")
    rng = np.random.default_rng(args.seed)
    world = GridWorld()
    n_hypothetical = np.repeat(PLANNING_STEPS, runs)  # all runs of all n in one batch
    model, learner = tabular_dyna_q(world, len(n_hypothetical), policy=EpsilonGreedy(0.1),
                                    gain=ConstantGain(0.1), gamma=0.95, rng=rng)
    result = run_dyna(world, model, learner, n_trials=args.episodes,
                      n_hypothetical=n_hypothetical, rng=rng)
    steps = result.steps_per_trial.reshape(len(PLANNING_STEPS), runs, args.episodes)

    means = {str(n): steps[i].mean(axis=0) for i, n in enumerate(PLANNING_STEPS)}
    reached = {n: episodes_to_near_optimal(means[str(n)]) for n in PLANNING_STEPS}
    measured = {f"n={n}": reached_with_interval(steps[i], args.seed + i)
                for i, n in enumerate(PLANNING_STEPS)}
    measured.update(differences({n: steps[i] for i, n in enumerate(PLANNING_STEPS)}, args.seed))
    return {
        "config": {"runs": runs, "episodes": args.episodes, "planning_steps": list(PLANNING_STEPS),
                   "epsilon": 0.1, "alpha": 0.1, "gamma": 0.95, "start": "visited_pair",
                   "real_updates": result.real_updates,
                   "hypothetical_updates": result.hypothetical_updates},
        "series": {"steps_per_episode": means,
                   "steps_p25": {str(n): np.percentile(steps[i], 25, axis=0) for i, n in enumerate(PLANNING_STEPS)},
                   "steps_p75": {str(n): np.percentile(steps[i], 75, axis=0) for i, n in enumerate(PLANNING_STEPS)},
                   "episodes_to_near_optimal": {str(n): reached[n] for n in PLANNING_STEPS}},
        "claims": [planning_reaches_near_optimal_sooner(measured, runs)],
    }


def plot(record: dict, path):
    from dyna_robot.infra.plotting import PALETTE, band, save, subplots

    series = record["series"]
    fig, axes = subplots(width=6.0, height=4.0)
    ax = axes[0, 0]
    for color, n in zip(PALETTE, record["config"]["planning_steps"]):
        mean, lo, hi = (np.asarray(series[key][str(n)])
                        for key in ("steps_per_episode", "steps_p25", "steps_p75"))
        episodes = np.arange(1, len(mean) + 1)
        # from episode 2, as in the book (the first is a ~800-step random walk)
        band(ax, episodes[1:], mean[1:], lo[1:], hi[1:], f"{n} planning steps", color)
    ax.axhline(14, color="k", ls=":", lw=1, label="shortest path (14)")
    ax.set_ylim(0, 800)
    ax.set_xlabel("episode (the first, a random walk of ~800 steps, is off the plot as in the book)")
    ax.set_ylabel("steps per episode")
    ax.set_title(f"Dyna-Q on the Dyna maze: mean and 25-75% of {record['config']['runs']} runs")
    ax.legend()
    save(fig, path)


# -- the claim, with its rule ---------------------------------------------------------------
TEXTBOOK_EPISODES = {0: 25, 5: 5, 50: 3}  # episodes to (epsilon-)optimal, textbook p. 165


#
# Sutton & Barto p. 165: "the nonplanning agent took about 25 episodes to reach
# (epsilon-)optimal performance, whereas the n = 5 agent took about five episodes, and the
# n = 50 agent took only three episodes."
# DEVIATION: "about" is not quantified; we read it as within max(2, 40% of the textbook's
# number) episodes, and require each n's 95% bootstrap interval to lie wholly inside that
# window (episodes are whole numbers, so the window's ends are widened by half an episode);
# partly where the intervals only put them in order (n=50 before n=5 before n=0).
SLACK, SHARE = 2, 0.4


def _window(n):
    half = max(SLACK, SHARE * TEXTBOOK_EPISODES[n]) + 0.5
    return TEXTBOOK_EPISODES[n] - half, TEXTBOOK_EPISODES[n] + half


PLANNING_SPEEDS_UP = Rule(
    reproduced=all_of(*[t for n in PLANNING_STEPS for t in (
        above(f"n={n}", _window(n)[0], f"n={n} takes more than {{threshold:g}}"),
        below(f"n={n}", _window(n)[1], "and fewer than {threshold:g} episodes"))],
        sentence="each n's episodes lie within max(2, 40% of the textbook's) of the textbook's"),
    partly=all_of(above("n=0 - n=5", 0.0, "n=5 reaches it sooner than n=0"),
                  above("n=5 - n=50", 0.0, "n=50 sooner than n=5 (bootstrap intervals of the "
                                          "differences above {threshold:g})")))


def planning_reaches_near_optimal_sooner(measured, runs) -> dict:
    """Episodes to (epsilon-)optimal: about 25, 5 and 3 for n = 0, 5, 50."""
    return claim_by_rule(
        "Without planning (n=0) about 25 episodes are needed to reach (epsilon-)optimal "
        "performance, with n=5 about five, with n=50 only three (Sutton & Barto, Fig. 8.2).",
        PLANNING_SPEEDS_UP, measured,
        ", ".join(f"n={n}: {describe(measured[f'n={n}'], 0)} episodes (textbook "
                  f"~{TEXTBOOK_EPISODES[n]})" for n in PLANNING_STEPS)
        + f"; 'reached' = mean steps stay <= {NEAR_OPTIMAL}, over {runs} runs",
        measure="n=0")


EXPERIMENT = Experiment(
    name="sutton_barto_fig_8_2",
    report_figure="S&B Fig. 8.2",
    title="Dyna-Q learning curves for n = 0, 5, 50 planning steps (textbook cross-check)",
    run=run, plot=plot, add_arguments=add_arguments, minutes=0.05,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
