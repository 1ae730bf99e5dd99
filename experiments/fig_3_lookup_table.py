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

Each claim is judged at the report's own Boltzmann (§1 step 3, temperature 1, as printed),
and again, as a claim of ours, at the package's temperature 0.05: the printed formula is
nearly uniform over Q in [0, 1] and learns little, so the report's Fig. 3 must have run
some other setting it does not give.

Settings where the report is silent (each a DEVIATION in the README): gamma = 0.9 (the
only gamma the report gives, §5), constant gain beta = 0.5, the random world applies the
chosen action with P = 0.8; at temperature 0.05, 30 trials and 30 runs per curve; at the
printed temperature 1 (whose trials are random walks of hundreds of steps, each costing
50 planning updates) 10 runs, 6 trials (3 with the perfect model, whose claim reads
trial 2).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.agents import (FIG_3_BETA, FIG_3_GAMMA, FIG_3_PLANNING_STEPS, FIG_3_TEMPERATURE,
                                     tabular_dyna_q)
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q, random_walk_lengths
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.stats.intervals import describe
from dyna_robot.infra.rules import Rule, above, all_of, any_of, below, claim_by_rule, sized, sized_arg
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials as run_dyna_by_trial
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

# DEVIATION (``report/agents.py``): the report gives none of these for Fig. 3. gamma = 0.9 is
# its only gamma (§5); temperature 0.05 is ours (the printed formula, temperature 1, learns
# little: claim 2); P = 0.8 for the random world.
PLANNING_STEPS = FIG_3_PLANNING_STEPS
GAMMA, BETA, TEMPERATURE, P_RANDOM = FIG_3_GAMMA, FIG_3_BETA, FIG_3_TEMPERATURE, 0.8
REPORT_TEMPERATURE = 1.0  # report §1 step 3: P(a_i|x) = exp(Q-hat(x, a_i)) / sum_j exp(...)
# the runs at temperature 1: trials of table models, trials of the perfect model
LITERAL_TRIALS, LITERAL_PERFECT_TRIALS = 6, 3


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


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=6, full=30, least=2)
    n_trials = sized_arg(args, "trials", quick=8, full=30, least=3)
    literal_runs = sized(args, quick=3, full=10) if args.runs is None else max(2, runs // 3)
    literal_trials = sized(args, quick=3, full=LITERAL_TRIALS)
    rng = np.random.default_rng(args.seed)
    optimum = shortest_path_length(dyna_maze())
    worlds = {"deterministic": GridWorld(), "random": GridWorld(p=P_RANDOM)}
    expected = {w: optimal_expected_steps(world) for w, world in worlds.items()}
    series, walks, literal = {}, {}, {}
    for world_name, world in worlds.items():
        n_hyp = np.repeat(PLANNING_STEPS, runs)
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

    # the Boltzmann formula exactly as printed (temperature 1): the report's own setting
    # (N = 5 and 50 in the deterministic world, N = 50 in the random one, the perfect model)
    plan = {"deterministic": (5, 50), "random": (50,)}
    for world_name, world in worlds.items():
        n_hyp = np.repeat(plan[world_name], literal_runs)
        steps, greedy = run_trials(world, n_hyp, literal_trials, rng, temperature=REPORT_TEMPERATURE,
                                   progress=Progress(f"fig_3 {world_name}, temperature 1"))
        literal[world_name] = {f"N={n}": {"steps": steps[i * literal_runs:(i + 1) * literal_runs],
                                          "greedy_path": greedy[i * literal_runs:(i + 1) * literal_runs]}
                               for i, n in enumerate(plan[world_name])}
    steps, greedy = run_trials(worlds["deterministic"], np.full(literal_runs, 50),
                               min(literal_trials, LITERAL_PERFECT_TRIALS), rng, model="perfect",
                               temperature=REPORT_TEMPERATURE,
                               progress=Progress("fig_3 perfect model, temperature 1"))
    literal["deterministic"]["perfect model, N=50"] = {"steps": steps, "greedy_path": greedy}
    for world_name in worlds:
        series[world_name].update({f"{k}, temperature 1 (formula as printed)": v
                                   for k, v in literal[world_name].items()})

    first_trials = {w: np.concatenate([series[w][f"N={n}"]["steps"][:, 0] for n in PLANNING_STEPS]
                                      + [literal[w][k]["steps"][:, 0] for k in literal[w]
                                         if not k.startswith("perfect")])
                    for w in worlds}
    claims = [first_trial_is_a_random_walk(first_trials, walks, args.seed)]
    for temperature, s in ((REPORT_TEMPERATURE, literal),
                           (TEMPERATURE, {w: series[w] for w in worlds})):
        claims += [short_paths_are_learned_quickly(s["deterministic"], optimum, temperature, args.seed),
                   the_shortest_path_is_not_always_found(s["deterministic"], optimum, temperature,
                                                         args.seed),
                   the_random_world_is_learned_too(s, expected, temperature, args.seed),
                   a_perfect_model_can_be_optimal_on_trial_2(s["deterministic"], optimum, temperature,
                                                             args.seed)]
    return {
        "config": {"runs": runs, "trials": n_trials, "planning_steps": list(PLANNING_STEPS),
                   "gamma": GAMMA, "beta": BETA, "temperature": TEMPERATURE,
                   "report_temperature": REPORT_TEMPERATURE, "p_random_world": P_RANDOM,
                   "start": {"table": "visited_state", "perfect": "any_state"}, "optimum": optimum,
                   "optimal_expected_steps": expected,
                   "literal_temperature_runs": literal_runs,
                   "literal_temperature_trials": literal_trials,
                   "literal_temperature_perfect_trials": min(literal_trials, LITERAL_PERFECT_TRIALS)},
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
        for i, (label, curve) in enumerate(curves.items()):
            steps = np.asarray(curve["steps"], dtype=float)
            mean_band(ax, np.arange(1, steps.shape[1] + 1), steps, label, PALETTE[i % len(PALETTE)])
        ax.axhline(optimum, color="k", ls=":", lw=1, label=f"shortest path ({optimum})")
        expected = record["config"].get("optimal_expected_steps", {}).get(world_name)
        if expected is not None and world_name != "deterministic":
            ax.axhline(expected, color="0.4", ls="--", lw=1,
                       label=f"optimal policy, expected ({expected:.1f})")
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        p = 1.0 if world_name == "deterministic" else record["config"]["p_random_world"]
        ax.set_title(f"{world_name} world (P = {p:g})")
    axes[0, 0].set_ylabel("steps per trial (mean, 25-75% band)")
    for ax in axes[0]:
        ax.legend(fontsize=6)
    cfg = record["config"]
    fig.suptitle(f"Lookup-table Dyna, Boltzmann T={cfg['temperature']} ({cfg['runs']} runs per "
                 f"curve) and T=1 as printed ({cfg.get('literal_temperature_runs', cfg['runs'])} "
                 "runs)", fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------
#
# Every report claim is judged at the report's own setting, the Boltzmann of §1 step 3 as
# printed (temperature 1: "P(a_i|x) = exp(Q-hat(x, a_i)) / sum_j exp(Q-hat(x, a_j))"), and
# again at the package's temperature 0.05 as a claim of ours ("(ours)", role "ours"): a
# temperature the report never gives cannot lift the verdict on the report's words.

# report §3: "After an initial random walk first trial (until a reward r = 1 is received)"
# DEVIATION: the report gives no tolerance; the first trial's mean length, as a share of
# a uniform random walk's, must lie (its 95% interval) within 1 +- 0.3 -- with Q-hat all 0
# the Boltzmann choice is uniform at any temperature, so the table-model runs of both
# worlds and both temperatures are pooled.
RANDOM_WALK = Rule(all_of(
    above("ratio", 1 - 0.3, "the first trial's mean length is above {threshold:.2f}"),
    below("ratio", 1 + 0.3, "below {threshold:.2f} times a uniform random walk's")))


def first_trial_is_a_random_walk(first_trials, walks, seed) -> dict:
    """1. The first trial is a random walk (the perfect model plans before it finds G)."""
    ratios = np.concatenate([first_trials[w] / walks[w].mean() for w in first_trials])
    m = {"ratio": intervals.mean(ratios, seed, unit="first trial / random walk")}
    return claim_by_rule(
        "The first trial is an initial random walk, until the reward r = 1 is received "
        "(a sanity check: it holds by construction, since Q-hat is all 0 until the first "
        "reward and the Boltzmann choice is then uniform).",
        RANDOM_WALK, m,
        "first trial of every table-model run against a uniform random walk of the same world: "
        + ", ".join(f"{w} world {first_trials[w].mean():.0f} steps (mean of {len(first_trials[w])} "
                    f"runs) vs {walks[w].mean():.0f} ({len(walks[w])} walks)" for w in first_trials),
        sanity_check=True)


# report §3: "the algorithm learns very quickly short paths to the goal"
# DEVIATION: "very quickly" and "short" are not quantified; we read them as trial 3's mean
# (95% interval) at most 2x the shortest path with N = 50, at most 10x with N = 5; partly
# where only N = 50 is.
def quickly_rule(optimum):
    fast = below("N=50", 2 * optimum, "trial 3's mean is below {threshold:g} steps for N=50")
    slow = below("N=5", 10 * optimum, "below {threshold:g} for N=5")
    return Rule(reproduced=all_of(fast, slow), partly=fast)


def short_paths_are_learned_quickly(det, optimum, temperature, seed) -> dict:
    """2. Short paths are learned very quickly."""
    m = {f"N={n}": intervals.mean(det[f"N={n}"]["steps"][:, 2], seed, unit="steps")
         for n in (50, 5)}
    zero = det["N=0"]["steps"][:, 2].mean() if "N=0" in det else None
    return claim_by_rule(
        _text("After the first trial the algorithm learns short paths to the goal very quickly.",
              temperature),
        quickly_rule(optimum), m,
        f"deterministic world, temperature {temperature:g}, mean steps in trial 3: "
        + ", ".join(f"{k}: {v['value']:.0f}" for k, v in m.items())
        + (f", N=0: {zero:.0f}" if zero is not None else "") + f" (shortest {optimum})",
        measure="N=50", role=_role(temperature))


# report §3: "However, the shortest path is not always obtained, which is a result of the
# system getting stuck in local minima." -- "however": short paths are learned, but not
# always the shortest one.
# DEVIATION: "not always" read as more than 5% of runs (Wilson interval) ending with a greedy
# path longer than the shortest; "short paths" as the last 5 trials' mean (interval) below
# 2x the shortest.
def local_minima_rule(optimum):
    return Rule(all_of(
        above("not_optimal", 0.05, "more than {threshold:.0%} of runs end with a greedy path "
                                   "longer than the shortest"),
        below("last_5", 2 * optimum, "the last 5 trials average below {threshold:g} steps")))


def the_shortest_path_is_not_always_found(det, optimum, temperature, seed) -> dict:
    """3. The shortest path is not always obtained."""
    final = det["N=50"]["greedy_path"][:, -1]
    n_trials = det["N=50"]["steps"].shape[1]
    m = {"not_optimal": intervals.share(final > optimum, unit="share of runs"),
         "last_5": intervals.mean(det["N=50"]["steps"][:, -5:].mean(axis=1), seed,
                                  unit="steps")}
    return claim_by_rule(
        _text("The shortest path is not always obtained (the system gets stuck in local minima).",
              temperature),
        local_minima_rule(optimum), m,
        f"temperature {temperature:g}, after {n_trials} trials with N=50: greedy path longer "
        f"than {optimum} in {m['not_optimal']['k']} of {m['not_optimal']['n']} runs (median "
        f"{np.median(final):.0f}); mean of the last 5 trials {describe(m['last_5'], 1)}",
        role=_role(temperature))


# report §3: "Both the random and deterministic cases were successfully tested, as reported
# in figure 3." -- "successfully" read against the best that can be done in each world: the
# optimal policy's expected path length (14 steps deterministic, about 19.8 at P = 0.8).
# DEVIATION: the tolerance is ours, the same 2x that reads "short paths" above: the last 5
# trials' mean (95% interval over runs) below 2x the optimal policy's expected steps; partly
# where only one of the two worlds is.
def both_worlds_rule(expected):
    det = below("deterministic", 2 * expected["deterministic"],
                "the deterministic world's last 5 trials average below {threshold:.1f} steps")
    rnd = below("random", 2 * expected["random"],
                "the random world's below {threshold:.1f} (2x each world's optimal expected steps)")
    return Rule(reproduced=all_of(det, rnd), partly=any_of(det, rnd))


def the_random_world_is_learned_too(series, expected, temperature, seed) -> dict:
    """4. The random world is learned too."""
    m = {w: intervals.mean(series[w]["N=50"]["steps"][:, -5:].mean(axis=1), seed,
                           unit="steps") for w in ("random", "deterministic")}
    first = {w: series[w]["N=50"]["steps"][:, 0].mean() for w in m}
    n_trials = series["random"]["N=50"]["steps"].shape[1]
    return claim_by_rule(
        _text("Both the random and the deterministic worlds are learned successfully.", temperature),
        both_worlds_rule(expected), m,
        f"temperature {temperature:g}, N=50, {n_trials} trials, mean of the last 5: random world "
        f"(P = {P_RANDOM}) {describe(m['random'], 1)} against the optimal policy's expected "
        f"{expected['random']:.1f} steps (trial 1: {first['random']:.0f}); deterministic "
        f"{describe(m['deterministic'], 1)} against {expected['deterministic']:.0f} (trial 1: "
        f"{first['deterministic']:.0f})",
        measure="random", role=_role(temperature))


# report §4: "when the system is given a perfect world model, it can learn an optimal path
# to the goal on the second trial" -- "can": possible, not certain (§3 also says the
# shortest path is not always obtained).
# DEVIATION: "can" read as more than 0 runs (the Wilson interval's lower end above 0) taking
# exactly the shortest path on trial 2; not reproduced where trial 2's mean (interval) lies
# wholly above 2x the shortest (no such run can be near); the learned table model's share
# (N=50) is told beside it.
def perfect_rule(optimum):
    return Rule(
        reproduced=above("perfect", 0.0, "the share of runs whose trial 2 takes the shortest path "
                                         "is above {threshold:g}"),
        unless=above("second", 2 * optimum, "trial 2's mean is above {threshold:g} steps"))


def a_perfect_model_can_be_optimal_on_trial_2(det, optimum, temperature, seed) -> dict:
    """5. A perfect model can give the optimal path on the second trial."""
    perfect = det["perfect model, N=50"]
    m = {"perfect": intervals.share(perfect["steps"][:, 1] == optimum, unit="share of runs"),
         "second": intervals.mean(perfect["steps"][:, 1], seed, unit="steps")}
    table = det["N=50"]["steps"][:, 1] == optimum
    greedy = perfect["greedy_path"][:, 0] == optimum
    return claim_by_rule(
        _text("With a perfect world model the system can learn an optimal path to the goal on "
              "the second trial.", temperature),
        perfect_rule(optimum), m,
        f"temperature {temperature:g}, perfect model (hypothetical starts anywhere), N=50: trial 2 "
        f"took exactly the {optimum}-step optimum in {m['perfect']['k']} of {m['perfect']['n']} "
        f"runs (the learned table model, N=50: {int(table.sum())} of {table.size}), trial 2's "
        f"mean {describe(m['second'], 1)}; the greedy path after trial 1 is optimal in "
        f"{int(greedy.sum())} of {greedy.size} runs",
        measure="perfect", role=_role(temperature))


def _role(temperature):
    """A claim at a temperature other than the report's is ours."""
    return None if temperature == REPORT_TEMPERATURE else "ours"


def _text(text, temperature):
    return (text if temperature == REPORT_TEMPERATURE
            else f"(ours) At temperature {temperature:g}: {text[0].lower()}{text[1:]}")


def optimal_expected_steps(world, gamma=GAMMA) -> float:
    """Expected steps from S to G of the greedy policy of Q* (value iteration in
    ``optimal_q``), by policy evaluation: t = 1 + P_pi t on the non-goal states."""
    pi = optimal_q(world, gamma, p=world.p).argmax(axis=1)
    n = world.n_actions
    applied = np.full((n, n), (1.0 - world.p) / (n - 1))  # chose a, b happens (GridWorld)
    np.fill_diagonal(applied, world.p)
    states = [s for s in world.free_states if s != world.goal_state]
    index = {s: i for i, s in enumerate(states)}
    transition = np.zeros((len(states), len(states)))
    for s in states:
        for b in range(n):
            s2 = world.next_state[s, b]
            if s2 in index:
                transition[index[s], index[s2]] += applied[pi[s], b]
    steps = np.linalg.solve(np.eye(len(states)) - transition, np.ones(len(states)))
    return float(steps[index[world.start_state]])


EXPERIMENT = Experiment(
    name="fig_3_lookup_table",
    report_figure="Fig. 3",
    title="Steps per trial, lookup-table world model and Q-hat, N = 0, 5, 50, perfect model",
    run=run, plot=plot, add_arguments=add_arguments, minutes=1.5,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
