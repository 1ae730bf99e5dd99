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
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.policies import EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.worlds import GridWorld

PLANNING_STEPS = (0, 5, 50)
TEXTBOOK_EPISODES = {0: 25, 5: 5, 50: 3}  # episodes to (epsilon-)optimal, textbook p. 165
NEAR_OPTIMAL = 20  # mean steps per episode counted as (epsilon-)optimal: 14 + epsilon's detours


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="independent runs (default 30; 5 with --quick)")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per run (default 50)")


def episodes_to_near_optimal(mean_steps: np.ndarray) -> int | None:
    """First episode (1-based) from which the mean stays at or below NEAR_OPTIMAL."""
    above = np.flatnonzero(mean_steps > NEAR_OPTIMAL)
    first = 1 if len(above) == 0 else int(above[-1]) + 2
    return first if first <= len(mean_steps) else None


# -- the claim, with its rule ---------------------------------------------------------------

def _ordered(reached) -> bool:
    """Every n reaches near-optimal, and n=50 no later than n=5, n=5 no later than n=0."""
    return all(reached[n] is not None for n in PLANNING_STEPS) and \
        reached[50] <= reached[5] <= reached[0]


PLANNING_SPEEDS_UP = Rule(
    reproduced=Test("they are ordered n=50 <= n=5 <= n=0 and each is within max({slack}, "
                    "{share:.0%} of the textbook's) episodes of the textbook's",
                    lambda m, slack, share: _ordered(m) and all(
                        m[n] is not None and abs(m[n] - TEXTBOOK_EPISODES[n])
                        <= max(slack, share * TEXTBOOK_EPISODES[n]) for n in PLANNING_STEPS),
                    slack=2, share=0.4),
    partly=Test("they are ordered", _ordered))


def planning_reaches_near_optimal_sooner(reached, runs) -> dict:
    """Episodes to (epsilon-)optimal: about 25, 5 and 3 for n = 0, 5, 50."""
    return claim_by_rule(
        "Without planning (n=0) about 25 episodes are needed to reach (epsilon-)optimal "
        "performance, with n=5 about five, with n=50 only three (Sutton & Barto, Fig. 8.2).",
        PLANNING_SPEEDS_UP, reached,
        ", ".join(f"n={n}: {reached[n]} episodes (textbook ~{TEXTBOOK_EPISODES[n]})"
                  for n in PLANNING_STEPS)
        + f"; 'reached' = mean steps stay <= {NEAR_OPTIMAL}, over {runs} runs")


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=5, full=30)
    if runs < 1 or args.episodes < 1:
        raise ValueError("--runs and --episodes must be at least 1")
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
    return {
        "config": {"runs": runs, "episodes": args.episodes, "planning_steps": list(PLANNING_STEPS),
                   "epsilon": 0.1, "alpha": 0.1, "gamma": 0.95, "start": "visited_pair",
                   "real_updates": result.real_updates,
                   "hypothetical_updates": result.hypothetical_updates},
        "series": {"steps_per_episode": means,
                   "steps_p25": {str(n): np.percentile(steps[i], 25, axis=0) for i, n in enumerate(PLANNING_STEPS)},
                   "steps_p75": {str(n): np.percentile(steps[i], 75, axis=0) for i, n in enumerate(PLANNING_STEPS)},
                   "episodes_to_near_optimal": {str(n): reached[n] for n in PLANNING_STEPS}},
        "claims": [planning_reaches_near_optimal_sooner(reached, runs)],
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


EXPERIMENT = Experiment(
    name="sutton_barto_fig_8_2",
    report_figure="S&B Fig. 8.2",
    title="Dyna-Q learning curves for n = 0, 5, 50 planning steps (textbook cross-check)",
    run=run, plot=plot, add_arguments=add_arguments, minutes=0.05,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
