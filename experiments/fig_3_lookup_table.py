"""Report Fig. 3: "Results of Dyna Algorithm Using Lookup Tables".

The report's §3: lookup tables for both the world model and Q-hat, the robot moving in
the maze of Fig. 2, reward 1 on reaching G and 0 otherwise, actions chosen by the
Boltzmann distribution of §1 step 3, N hypothetical experiences per real one from random
states. The figure plots steps per trial against the trial number.

Claims tested (report §3 and §4):
1. "After an initial random walk first trial (until a reward r = 1 is received) ..."
2. "... the algorithm learns very quickly short paths to the goal."
3. "However, the shortest path is not always obtained, which is a result of the system
   getting stuck in local minima."
4. "Both the random and deterministic cases were successfully tested."
5. "when the system is given a perfect world model, it can learn an optimal path to the
   goal on the second trial" (§4, first paragraph).

Settings where the report is silent (each a DEVIATION in the README): gamma = 0.9 (the
only gamma the report gives, §5), constant gain beta = 0.5, Boltzmann temperature 0.05
(the printed formula, temperature 1, is nearly uniform over Q in [0, 1]: it is run too,
and shown), the random world applies the chosen action with P = 0.8, 30 trials, 30 runs.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.report.evaluation import greedy_path_lengths, random_walk_lengths
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials as run_dyna_by_trial
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

PLANNING_STEPS = (0, 5, 50)
# DEVIATION: the report gives none of these for Fig. 3. gamma = 0.9 is its only gamma (§5);
# temperature 0.05 because the printed formula (temperature 1) learns nothing (claim 2).
GAMMA, BETA, TEMPERATURE, P_RANDOM = 0.9, 0.5, 0.05, 0.8


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per curve (default 30; 6 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 30; 8 with --quick)")


def run_trials(world, n_hypothetical, n_trials, rng, *, model="table", temperature=TEMPERATURE,
               max_steps=None, progress=None):
    """Run lanes trial by trial; return steps per trial and the greedy path after each.

    Hypothetical experiences start at a random state and take the Boltzmann action
    (report §1 steps 2-3): any state for the perfect model, a visited one for the table.
    """
    n_hypothetical = np.asarray(n_hypothetical)
    start = "any_state" if model == "perfect" else "visited_state"
    model_part, learner = tabular_dyna_q(
        world, len(n_hypothetical), policy=Boltzmann(temperature), gain=ConstantGain(BETA),
        gamma=GAMMA, rng=rng, model=model, start=start)
    result = run_dyna_by_trial(world, model_part, learner, n_trials=n_trials,
                               n_hypothetical=n_hypothetical,
                               rng=rng, max_steps_per_trial=max_steps, progress=progress,
                               measure=lambda t: {"greedy": greedy_path_lengths(
                                   world, learner.greedy_actions())})
    return result["steps"], result["measures"]["greedy"].T


# -- the claims, each with its rule ---------------------------------------------------------

RANDOM_WALK = Rule(Test("every ratio is within 1 +- {tol}",
                        lambda m, tol: all(abs(r - 1) <= tol for r in m["ratios"].values()), tol=0.25))


def first_trial_is_a_random_walk(series, walks) -> dict:
    """1. The first trial is a random walk (the perfect model plans before it finds G)."""
    first_trial = {w: np.mean([series[w][f"N={n}"]["steps"][:, 0] for n in PLANNING_STEPS])
                   for w in series}
    ratios = {w: first_trial[w] / walks[w].mean() for w in series}
    return claim_by_rule(
        "The first trial is an initial random walk, until the reward r = 1 is received "
        "(a sanity check: it holds by construction, since Q-hat is all 0 until the first "
        "reward and the Boltzmann choice is then uniform).",
        RANDOM_WALK, {"ratios": ratios},
        ", ".join(f"{w} world: mean first trial {first_trial[w]:.0f} steps vs "
                  f"{walks[w].mean():.0f} for a uniform random walk (ratio {ratios[w]:.2f})"
                  for w in series),
        sanity_check=True)


QUICKLY = Rule(
    reproduced=Test("trial 3 <= {fast}x shortest for N=50 and <= {slow}x for N=5",
                    lambda m, fast, slow: m["N=50"] <= fast * m["optimum"]
                    and m["N=5"] <= slow * m["optimum"], fast=2, slow=10),
    partly=Test("only N=50 is within {fast}x", lambda m, fast: m["N=50"] <= fast * m["optimum"],
                fast=2))


def short_paths_are_learned_quickly(det, optimum, literal_trials, literal_steps) -> dict:
    """2. Short paths are learned very quickly."""
    third = {n: det[f"N={n}"]["steps"][:, 2].mean() for n in PLANNING_STEPS}
    return claim_by_rule(
        "After the first trial the algorithm learns short paths to the goal very quickly.",
        QUICKLY, {"N=50": third[50], "N=5": third[5], "optimum": optimum},
        "deterministic world, mean steps in trial 3: "
        + ", ".join(f"N={n}: {third[n]:.0f}" for n in PLANNING_STEPS)
        + f" (shortest {optimum}); with planning only. With the printed temperature 1 the "
        f"policy stays near uniform: N=50 trial {literal_trials} mean "
        f"{literal_steps[:, -1].mean():.0f} steps")


LOCAL_MINIMA = Rule(Test(
    ">= {share:.0%} of runs end non-optimal while the last 5 trials average <= {factor}x shortest",
    lambda m, share, factor: m["not_optimal"] >= share and m["last_5"] <= factor * m["optimum"],
    share=0.05, factor=2))


def the_shortest_path_is_not_always_found(det, optimum, n_trials) -> dict:
    """3. The shortest path is not always obtained."""
    final = det["N=50"]["greedy_path"][:, -1]
    not_opt = float(np.mean(final > optimum))
    last_5 = float(np.mean(det["N=50"]["steps"][:, -5:]))
    return claim_by_rule(
        "The shortest path is not always obtained (the system gets stuck in local minima).",
        LOCAL_MINIMA, {"not_optimal": not_opt, "last_5": last_5, "optimum": optimum},
        f"after {n_trials} trials with N=50, {100 * not_opt:.0f}% of runs have a greedy path "
        f"longer than {optimum} (median {np.median(final):.0f}), while the mean of the last "
        f"5 trials is {last_5:.1f} steps")


RANDOM_WORLD = Rule(
    reproduced=Test("the last 5 average <= {share:.0%} of trial 1",
                    lambda m, share: m["last"] <= share * m["first"], share=0.25),
    partly=Test("below it", lambda m: m["last"] < m["first"]))


def the_random_world_is_learned_too(series) -> dict:
    """4. The random world is learned too."""
    det, rnd = series["deterministic"], series["random"]
    first, last = rnd["N=50"]["steps"][:, 0].mean(), rnd["N=50"]["steps"][:, -5:].mean()
    return claim_by_rule(
        "Both the random and the deterministic worlds are learned successfully.",
        RANDOM_WORLD, {"first": first, "last": last},
        f"random world (P = {P_RANDOM}), N=50: {first:.0f} steps in trial 1, {last:.1f} on "
        f"average over the last 5 (deterministic: {det['N=50']['steps'][:, -5:].mean():.1f})")


PERFECT = Rule(
    # the report: "when the system is given a perfect world model, it *can* learn an
    # optimal path to the goal on the second trial" -- possible, not certain (§3 also says
    # the shortest path is not always obtained), and owed to the perfect model
    reproduced=Test("trial 2 takes the shortest path in some runs, and in more of them than "
                    "with the learned table model (N=50)",
                    lambda m: m["perfect"] > 0 and m["perfect"] > m["table"]),
    partly=Test("it does in some runs", lambda m: m["perfect"] > 0))


def a_perfect_model_can_be_optimal_on_trial_2(det, optimum) -> dict:
    """5. A perfect model can give the optimal path on the second trial."""
    perfect = det["perfect model, N=50"]
    opt_share = float(np.mean(perfect["greedy_path"][:, 0] == optimum))
    second = perfect["steps"][:, 1]
    exact, exact_table = float(np.mean(second == optimum)), float(np.mean(det["N=50"]["steps"][:, 1] == optimum))
    return claim_by_rule(
        "With a perfect world model the system can learn an optimal path to the goal on the "
        "second trial.",
        PERFECT, {"perfect": exact, "table": exact_table},
        f"perfect model (hypothetical starts anywhere), N=50: trial 2 took exactly the "
        f"{optimum}-step optimum in {100 * exact:.0f}% of runs (the learned table model, N=50: "
        f"{100 * exact_table:.0f}%), {second.mean():.1f} steps on average; the greedy path "
        f"after trial 1 is optimal in {100 * opt_share:.0f}% of runs (median "
        f"{np.median(perfect['greedy_path'][:, 0]):.0f})")


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=6, full=30)
    n_trials = args.trials if args.trials is not None else sized(args, quick=8, full=30)
    if runs < 1 or n_trials < 3:
        raise ValueError("--runs must be >= 1 and --trials >= 3")
    rng = np.random.default_rng(args.seed)
    optimum = shortest_path_length(dyna_maze())
    n_hyp = np.repeat(PLANNING_STEPS, runs)
    series, walks = {}, {}
    for world_name, p in (("deterministic", 1.0), ("random", P_RANDOM)):
        world = GridWorld(p=p)
        steps, greedy = run_trials(world, n_hyp, n_trials, rng,
                                   progress=Progress(f"fig_3 {world_name} table models"))
        perfect_steps, perfect_greedy = run_trials(world, np.full(runs, 50), n_trials, rng,
                                                   model="perfect",
                                                   progress=Progress(f"fig_3 {world_name} perfect model"))
        curves = {f"N={n}": {"steps": steps[i * runs:(i + 1) * runs],
                             "greedy_path": greedy[i * runs:(i + 1) * runs]}
                  for i, n in enumerate(PLANNING_STEPS)}
        curves["perfect model, N=50"] = {"steps": perfect_steps, "greedy_path": perfect_greedy}
        series[world_name] = curves
        walks[world_name] = random_walk_lengths(world, 2000, rng)

    # the Boltzmann formula exactly as printed (temperature 1), deterministic world, N = 50
    literal_trials = max(3, n_trials // 3)
    literal_steps, literal_greedy = run_trials(
        GridWorld(), np.full(runs, 50), literal_trials, rng, temperature=1.0,
        progress=Progress("fig_3 temperature 1"))
    series["deterministic"]["N=50, temperature 1 (formula as printed)"] = {
        "steps": literal_steps, "greedy_path": literal_greedy}

    claims = [first_trial_is_a_random_walk(series, walks),
              short_paths_are_learned_quickly(series["deterministic"], optimum, literal_trials, literal_steps),
              the_shortest_path_is_not_always_found(series["deterministic"], optimum, n_trials),
              the_random_world_is_learned_too(series),
              a_perfect_model_can_be_optimal_on_trial_2(series["deterministic"], optimum)]
    return {
        "config": {"runs": runs, "trials": n_trials, "planning_steps": list(PLANNING_STEPS),
                   "gamma": GAMMA, "beta": BETA, "temperature": TEMPERATURE,
                   "p_random_world": P_RANDOM,
                   "start": {"table": "visited_state", "perfect": "any_state"}, "optimum": optimum,
                   "literal_temperature_trials": literal_trials},
        "series": {"worlds": series,
                   "random_walk_mean": {w: walks[w].mean() for w in walks}},
        "claims": claims,
    }


def plot(record: dict, path):
    from dyna_robot.infra.plotting import PALETTE, mean_band, save, subplots

    worlds = record["series"]["worlds"]
    optimum = record["config"]["optimum"]
    fig, axes = subplots(1, 2, width=11.0, height=4.2, sharey=True)
    for ax, (world_name, curves) in zip(axes[0], worlds.items()):
        for color, (label, curve) in zip(PALETTE, curves.items()):
            steps = np.asarray(curve["steps"], dtype=float)
            mean_band(ax, np.arange(1, steps.shape[1] + 1), steps, label, color)
        ax.axhline(optimum, color="k", ls=":", lw=1, label=f"shortest path ({optimum})")
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        p = 1.0 if world_name == "deterministic" else record["config"]["p_random_world"]
        ax.set_title(f"{world_name} world (P = {p:g})")
    axes[0, 0].set_ylabel("steps per trial (mean, 25-75% band)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Lookup-table Dyna, Boltzmann T={record['config']['temperature']}, "
                 f"{record['config']['runs']} runs per curve", fontsize=10)
    save(fig, path)


EXPERIMENT = Experiment(
    name="fig_3_lookup_table",
    report_figure="Fig. 3",
    title="Steps per trial, lookup-table world model and Q-hat, N = 0, 5, 50, perfect model",
    run=run, plot=plot, add_arguments=add_arguments, minutes=1.5,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
