"""Report Fig. 4.11: the policy "After 1 trial", "After 2 trials", "After 5 trials".

Each free cell shows the probability (percent) of the best action under the Boltzmann
policy and the action's letter (U, D, R, L), as the report prints it; "*" marks a cell
with no best action yet (all Q-hat values equal), "##" an obstacle (see
``dyna_robot/report/policy_map.py``). The maps of the first run of each network agent are drawn
and printed (the first run, not a chosen one); the claims are measured over all runs.

Claims tested (read from the report's printouts, Fig. 4.11):
1. After 1 trial the map shows no preferred action anywhere (every cell "*").
2. After 5 trials the policy leads from S to G: the report's last map has a route of
   high-probability actions to the goal. Tested as: the greedy path after 5 trials takes
   at most 17 steps (optimum 14; our threshold) in more than half of the runs, decided on
   the share's Wilson 95% interval (inconclusive where it straddles one half), over 60
   runs per agent (30 before: a share near 70% was reproduced on one master seed and
   inconclusive on another).
3. After 2 trials most free cells have a preferred action: the report's map of 2 trials
   shows one in 33 of the 46 free cells (or 45, the next map, if each caption names the
   map below it); tested as a mean share above one half.
The package's contrast network (trained to criterion), which the report never ran, runs
through this script's ``run`` in ``experiments/contrast_network.py``, outside `dyna-robot
reproduce`: no verdict here rests on it.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import UNTESTABLE, Experiment, Progress, claim, main
from dyna_robot.report.neural_dyna import (is_ours, POLICY, REPORT_NETWORK, REPORT_NETWORK_S4, TRAINED_NETWORK,
                                           naming_choices, run_agent)
from dyna_robot.infra.plotting import save, subplots
from dyna_robot.stats import intervals
from dyna_robot.infra.rules import Rule, above, claim_by_rule, sized_arg
from dyna_robot.report.policy_map import best_actions, draw_policy_map, policy_map_text
from dyna_robot.worlds import GridWorld

# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, REPORT_NETWORK_S4)
# the package's contrast network, which the report never ran, runs through this script's
# ``run`` in ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`)
CONTRAST_AGENTS = (TRAINED_NETWORK,)
SHOWN = (1, 2, 5)
CLOSE = 17
# 60 runs per agent (30 before): a share near 70% then has a Wilson interval of about
# +-12 points, clear of one half on any master seed; about 10 CPU-s for the two agents
RUNS = 60


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help=f"runs per agent (default {RUNS}; 3 with --quick)")


def run(args, agents=AGENTS) -> dict:
    runs = sized_arg(args, "runs", quick=3, full=RUNS, least=1)
    world = GridWorld(p=1.0, bump_reward=-1.0)
    rng = np.random.default_rng(args.seed)
    free = world.nonterminal_states
    series, claims = {}, []
    for agent in agents:
        result = run_agent(agent, world, runs, max(SHOWN), rng,
                           progress=Progress(f"fig_4_11 {agent.short}"))
        q = result["measures"]["q"]  # (trials, lanes, states, actions)
        maps = {f"after {t} trial{'s' * (t > 1)}": policy_map_text(world, q[t - 1, 0], POLICY)
                for t in SHOWN}
        for title, text in maps.items():
            print(f"\n{agent.label}, run 1, {title}:\n{text}")
        decided = np.array([best_actions(q[0, lane], POLICY)[2][free].mean() for lane in range(runs)])
        decided2 = np.array([best_actions(q[1, lane], POLICY)[2][free].mean() for lane in range(runs)])
        greedy5 = result["measures"]["greedy_path"][max(SHOWN) - 1]
        ours = is_ours(agent)
        claims += naming_choices(agent, [
                   no_preferred_action_after_trial_1(agent.label, decided, args.seed, ours),
                   the_policy_leads_to_g_after_5_trials(agent.label, greedy5, ours),
                   most_cells_have_a_best_action_after_2_trials(agent.label, decided2, decided,
                                                                args.seed, ours)])
        series[agent.label] = {"short": agent.short, "maps_run_1": maps, "q_run_1": q[[t - 1 for t in SHOWN], 0],
                               "decided_after_trial_1": decided, "decided_after_trial_2": decided2,
                               "greedy_path_after_5": greedy5}
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "shown_trials": list(SHOWN), "temperature": POLICY.temperature,
                       "agents": [vars(a) for a in agents]}}


def plot(record, path):
    world = GridWorld(p=1.0, bump_reward=-1.0)
    series = record["series"]
    fig, axes = subplots(len(series), len(SHOWN), width=13.0, height=3.6 * len(series))
    for i, (label, entry) in enumerate(series.items()):
        for j, t in enumerate(SHOWN):
            q = np.asarray(entry["q_run_1"][j], dtype=float)
            draw_policy_map(axes[i, j], world, q, POLICY,
                            f"{entry['short']}: run 1, after {t} trial{'s' * (t > 1)}")
    fig.suptitle("Fig. 4.11: probability (%) and letter of the best action; * = no best action "
                 "yet; green square = S", fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------

# Why the first map has no verdict: the report's printout "After 1 trial" is five rows of
# "*" for the six-row maze, and whether each caption names the map above or below it is
# ambiguous; the figure cannot be read, so the measured share is shown without a verdict
UNREADABLE = ("the report's 'After 1 trial' printout has 5 rows for the 6-row maze and its "
              "captions are ambiguous (above or below the map), so it cannot be read")


def no_preferred_action_after_trial_1(label, decided, seed, ours=False) -> dict:
    """1. After 1 trial no cell has a preferred action (untestable: the printout)."""
    measure = (intervals.mean(decided, seed, unit="share of free cells") if len(decided) >= 2
               else intervals.exact(decided[0], unit="share of free cells", why="one run"))
    return claim(
        f"{'(ours) ' * ours}{label}: after 1 trial no cell has a preferred action.", UNTESTABLE,
        f"after trial 1 a mean {intervals.describe(measure)} of the free cells have a best "
        f"action (median {100 * np.median(decided):.0f}%, lowest run {100 * decided.min():.0f}%); "
        f"untestable: {UNREADABLE}", measure=measure, role="ours" if ours else None)


# report Fig. 4.11, the map "After 5 trials": a route of high-probability actions from S
# to G. The report prints one map (one run); read as "in more than half of the runs",
# decided on the share's Wilson 95% interval (wholly above one half: reproduced; wholly
# below: not reproduced; straddling: inconclusive).
# DEVIATION: the route as a greedy path of at most 17 steps (optimum 14), and "more than
# half of the runs", are ours: the report shows one map and gives no number.
LEADS_TO_G = Rule(above("good", 0.5, "the greedy path after 5 trials takes <= 17 steps in "
                        "more than {threshold:.0%} of the runs"))


def the_policy_leads_to_g_after_5_trials(label, greedy5, ours=False) -> dict:
    """2. After 5 trials the policy leads from S to G."""
    good = greedy5 <= CLOSE
    return claim_by_rule(
        f"{'(ours) ' * ours}{label}: after 5 trials the policy leads from S to G.",
        LEADS_TO_G, {"good": intervals.share(good)},
        f"greedy path after 5 trials <= {CLOSE} steps in {int(good.sum())} of {len(greedy5)} "
        f"runs (reaches G at all in {100 * np.isfinite(greedy5).mean():.0f}%)",
        role="ours" if ours else None)


# report Fig. 4.11, the map "After 2 trials": whichever way the captions are read (the
# map above or below each), the map of 2 trials shows a best action in most free cells --
# 33 of the 46 (72%) in the map above "After 2 trials.", 45 (98%) in the one below it.
# DEVIATION: read as: the mean over runs of the share of free cells (G left out) with a
# best action after trial 2 is above one half (bootstrap interval).
MOST_DECIDED_AFTER_2 = Rule(above("decided", 0.5, "after 2 trials a mean of more than "
                                  "{threshold:.0%} of the free cells have a best action"))


def most_cells_have_a_best_action_after_2_trials(label, decided2, decided1, seed, ours=False) -> dict:
    """3. After 2 trials most free cells have a preferred action."""
    text = f"{'(ours) ' * ours}{label}: after 2 trials most free cells have a preferred action."
    evidence = (f"after trial 2 a median {100 * np.median(decided2):.0f}% of the free cells have a "
                f"best action (lowest run {100 * decided2.min():.0f}%); after trial 1 already "
                f"{100 * np.median(decided1):.0f}% (lowest {100 * decided1.min():.0f}%), where the "
                f"report's first map has none: here planning after trial 1 reaches nearly every "
                f"cell, so the share says nothing of the report's progression from 1 to 2 trials; "
                f"the report's maps: 33 of 46 above the caption 'After 2 trials.', 45 below it")
    if len(decided2) < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval",
                     role="ours" if ours else None)
    return claim_by_rule(text, MOST_DECIDED_AFTER_2,
                         {"decided": intervals.mean(decided2, seed, unit="share of free cells")},
                         evidence, role="ours" if ours else None)


EXPERIMENT = Experiment(
    name="fig_4_11_policy_maps", report_figure="Fig. 4.11",
    title="Policy maps after 1, 2 and 5 trials (probability of the best action)", run=run,
    plot=plot, add_arguments=add_arguments, minutes=1.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
