"""Report §1: the policy's randomness -- stochastic at first, then deterministic; the greedy
choice stuck in local minima where the Boltzmann choice escapes.

The report says of the policy, in its §1 ("Introduction and Statement of the Problem"):

(i) "At the beginning of program execution the policy is stochastic and through learning
    progressively becomes deterministic", and of the Boltzmann choice: "As time progresses
    these local minima are eliminated from Q, allowing the selection process to become
    increasingly deterministic."
(ii) "Deterministically selecting the action that maximizes Q-hat is analogous to a
    steepest descent search, and is prone to getting stuck in local minima. ... the
    randomness allows the system to escape local minimum".

The agent is the one of Fig. 3 (``experiments/fig_3_lookup_table.py``, whose settings are
imported, not copied): lookup-table Q-hat and world model, N = 50 hypothetical experiences
per real step from visited states, Boltzmann temperature 0.05, gamma 0.9, constant gain
0.5, on the deterministic maze of Fig. 2 (P = 1). Its temperature is fixed (the report
gives no schedule, and ``policies.Boltzmann`` has none), so whatever makes the choice more
or less deterministic is Q-hat: the differences between its values at a state.

(i) How deterministic the choice is: at every real step, the probability the Boltzmann
    distribution gives the state's most likely action (1/4 where Q-hat ties, 1 where one
    action dominates), averaged over the trial's real steps. Trial 1 against the middle
    trials and the middle against the last, paired over runs.
(ii) The same agent with the greedy choice (``policies.Greedy``: argmax of Q-hat, ties
    broken at random from the run's generator) in the real and the hypothetical
    experiences alike (§1 step 3 is one choice for both), on common random numbers: run i
    of each policy starts from the same stream, and while Q-hat is all 0 the two choices
    take the same action from the same draw, so trial 1 is the same walk under both. A run
    is stuck where its greedy path (the argmax of Q-hat from S) is longer than the
    shortest (14 steps) in every one of the last trials; greedy against Boltzmann on the
    paired share of stuck runs and the paired final path length.

Settings where the report is silent (DEVIATION, rows in figures/DEVIATIONS.md): the greedy
tie-break, the step cap per trial, 30 runs of 20 trials, the windows of trials compared
("the last trials": the last 5; "the middle": the 5 around trial 10), 0.9 as
"deterministic".
"""

from __future__ import annotations

import math

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, above, all_of, any_of, claim_by_rule, sized_arg
from dyna_robot.report.agents import (FIG_3_BETA, FIG_3_GAMMA, FIG_3_PLANNING_STEPS, FIG_3_TEMPERATURE,
                                     tabular_dyna_q)
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q
from dyna_robot.report.policies import Boltzmann, Greedy
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.stats import intervals
from dyna_robot.stats.intervals import describe
from dyna_robot.stats.paired import describe as describe_paired, paired_difference
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

# -- settings: the Fig. 3 agent, imported from its script ----------------------------------
GAMMA, BETA, TEMPERATURE = FIG_3_GAMMA, FIG_3_BETA, FIG_3_TEMPERATURE
N_PLANNING = max(FIG_3_PLANNING_STEPS)  # N = 50, Fig. 3's largest
POLICIES = {"Boltzmann": Boltzmann(TEMPERATURE), "greedy": Greedy()}
# DEVIATION: a cap on a trial's real steps, so that a greedy run caught in a loop still ends;
# far above a random walk's ~890 steps from S, so trial 1 (a random walk) is never cut
MAX_STEPS = 10_000
# DEVIATION: "deterministic" read as the most likely action's probability above 0.9
DETERMINISTIC = 0.9
# DEVIATION: the trials compared: "the last trials" the last WINDOW, "the middle" the WINDOW
# around the middle trial (fewer where a short --trials run has no room)
WINDOW = 5


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None,
                        help="paired runs per policy (default 30; 4 with --quick)")
    parser.add_argument("--trials", type=int, default=None,
                        help="trials per run (default 20; 8 with --quick)")


def most_likely_probability(policy, q_rows) -> np.ndarray:
    """How deterministic the choice is at each row of Q-hat: the probability ``policy``
    gives its most likely action (1/4 for four equal values, 1 for a dominant one)."""
    return np.maximum.reduce(policy.probabilities(np.asarray(q_rows, dtype=float)), axis=-1)


class RealChoices:
    """Per lane, the mean of ``most_likely_probability`` over the real steps since the last
    ``trial_means`` call: the loop's only ``act`` calls with ``hypothetical=False`` are its
    real steps (step 3 with the world), and Q-hat is read before the step's update."""

    def __init__(self, learner):
        self.learner = learner
        self.total = np.zeros(learner.n_lanes)
        self.count = np.zeros(learner.n_lanes)
        act = learner.act

        def recording_act(lanes, states, hypothetical=False):
            if not hypothetical:
                p = most_likely_probability(learner.policy, learner.q[lanes, states])
                np.add.at(self.total, lanes, p)
                np.add.at(self.count, lanes, 1)
            return act(lanes, states, hypothetical)

        learner.act = recording_act  # on this learner only: the loop calls it unchanged

    def trial_means(self) -> np.ndarray:
        means = self.total / np.maximum(self.count, 1)
        self.total[:], self.count[:] = 0.0, 0.0
        return means


# -- run ----------------------------------------------------------------------------------

def run_policy(world, policy, runs, n_trials, seed, progress) -> dict:
    """One policy's runs of the Fig. 3 agent: steps, determinism and greedy path per trial."""
    # common random numbers: every policy's runs start from the same stream
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    model, learner = tabular_dyna_q(world, runs, policy=policy, gain=ConstantGain(BETA),
                                    gamma=GAMMA, rng=rng, start="visited_state")
    choices = RealChoices(learner)
    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING,
                        rng=rng, max_steps_per_trial=MAX_STEPS, progress=progress,
                        measure=lambda _trial: {
                            "determinism": choices.trial_means(),
                            "greedy_path": greedy_path_lengths(world, learner.greedy_actions())})
    m = result["measures"]
    return {"steps": result["steps"], "truncated": result["truncated"],
            "determinism": m["determinism"].T, "greedy_path": m["greedy_path"].T}


def windows(n_trials: int) -> dict:
    """0-based trial indices: trial 1, the middle window, the last window."""
    width = max(1, min(WINDOW, n_trials // 4))
    middle = max(1, (n_trials - width) // 2)
    return {"first": np.array([0]), "middle": np.arange(middle, middle + width),
            "last": np.arange(n_trials - width, n_trials)}


def limit_determinism(world) -> float:
    """``most_likely_probability`` of the Boltzmann choice on Q* (the values Q-hat tends
    to), averaged along the optimal path from S: where the choice goes as Q-hat converges."""
    q_star = optimal_q(world, GAMMA)
    state, probabilities = world.start_state, []
    while state != world.goal_state:
        probabilities.append(float(most_likely_probability(POLICIES["Boltzmann"], q_star[state])))
        state = world.next_state[state, q_star[state].argmax()]
    return float(np.mean(probabilities))


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=4, full=30, least=2)
    n_trials = sized_arg(args, "trials", quick=8, full=20, least=3)
    world = GridWorld(p=1.0)  # the Fig. 2 maze, deterministic
    optimum = shortest_path_length(dyna_maze())
    series = {name: run_policy(world, policy, runs, n_trials, args.seed,
                               Progress(f"sec_1 policy, {name}"))
              for name, policy in POLICIES.items()}
    w = windows(n_trials)
    limit = limit_determinism(world)
    claims = [the_policy_becomes_deterministic(series["Boltzmann"]["determinism"], w, limit,
                                               args.seed),
              greedy_gets_stuck_where_boltzmann_escapes(series, w, optimum, world.n_states,
                                                        args.seed)]
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "gamma": GAMMA, "beta": BETA,
                       "temperature": TEMPERATURE, "n_hypothetical": N_PLANNING, "p": 1.0,
                       "start": "visited_state", "max_steps_per_trial": MAX_STEPS,
                       "optimum": optimum, "loop_length": world.n_states,
                       "deterministic": DETERMINISTIC,
                       "windows": {k: (v + 1).tolist() for k, v in w.items()},
                       "limit_determinism": limit,
                       "policies": {name: repr(p) for name, p in POLICIES.items()}}}


# -- plot ---------------------------------------------------------------------------------

def plot(record, path):
    from dyna_robot.infra.plotting import PALETTE, band, save, subplots

    series, cfg = record["series"], record["config"]
    fig, axes = subplots(1, 3, width=16.0, height=4.2)
    for color, (name, s) in zip(PALETTE, series.items()):
        determinism = np.asarray(s["determinism"], dtype=float)
        trials = np.arange(1, determinism.shape[1] + 1)
        lo, hi = np.percentile(determinism, [25, 75], axis=0)
        band(axes[0, 0], trials, determinism.mean(axis=0), lo, hi, name, color)
        # a loop (inf; null once through JSON) drawn at n_states steps, as the claim counts it
        path_length = np.asarray(s["greedy_path"], dtype=float)
        path_length = np.where(np.isfinite(path_length), path_length, cfg["loop_length"])
        lo, hi = np.percentile(path_length, [25, 75], axis=0)
        band(axes[0, 1], trials, np.median(path_length, axis=0), lo, hi, name, color)
        optimal = (np.asarray(s["greedy_path"], dtype=float) == cfg["optimum"]).mean(axis=0)
        axes[0, 2].plot(trials, optimal, color=color, lw=1.6, label=name)
    axes[0, 0].axhline(cfg["limit_determinism"], color="0.4", ls="--", lw=1,
                       label=f"Boltzmann on Q* ({cfg['limit_determinism']:.2f})")
    axes[0, 0].axhline(0.25, color="k", ls=":", lw=1, label="uniform (0.25)")
    axes[0, 0].set_ylabel("P(most likely action), mean over real steps")
    axes[0, 1].axhline(cfg["optimum"], color="k", ls=":", lw=1,
                       label=f"shortest path ({cfg['optimum']})")
    axes[0, 1].set_ylabel(f"greedy path length (median, 25-75%; a loop at {cfg['loop_length']})")
    axes[0, 2].set_ylabel("share of runs with the shortest greedy path")
    for ax in axes[0]:
        ax.set_xlabel("trial")
        ax.legend(fontsize=7)
    fig.suptitle(f"§1: the Fig. 3 agent's choice, Boltzmann T = {cfg['temperature']:g} against "
                 f"greedy ({cfg['runs']} paired runs, N = {cfg['n_hypothetical']}, P = 1)",
                 fontsize=10)
    save(fig, path)


# -- claims -------------------------------------------------------------------------------

# report §1: "At the beginning of program execution the policy is stochastic and through
# learning progressively becomes deterministic" and "As time progresses these local minima
# are eliminated from Q, allowing the selection process to become increasingly
# deterministic" -- "progressively": it rises from the first trials to the middle and on to
# the last; "deterministic": its last trials' level above DETERMINISTIC. Partly where it is
# only more deterministic at the end than at the start.
BECOMES_DETERMINISTIC = Rule(
    reproduced=all_of(
        above("early_rise", 0.0, "the most likely action's probability rose from trial 1 to the "
                                 "middle trials"),
        above("late_rise", 0.0, "from the middle trials to the last (paired differences above "
                                "{threshold:g})"),
        above("last", DETERMINISTIC, "the last trials' mean is above {threshold:g}")),
    partly=above("rise", 0.0, "the last trials' probability is above trial 1's (paired "
                              "difference above {threshold:g})"))


def the_policy_becomes_deterministic(determinism, w, limit, seed) -> dict:
    """(i) The policy starts stochastic and progressively becomes deterministic."""
    first, middle, last = (determinism[:, w[k]].mean(axis=1) for k in ("first", "middle", "last"))
    unit = "P(most likely action)"
    diffs = {"late_rise": paired_difference(last, middle, seed),
             "early_rise": paired_difference(middle, first, seed),
             "rise": paired_difference(last, first, seed)}
    m = {k: intervals.difference(d, unit=unit) for k, d in diffs.items()}
    m["last"] = intervals.mean(last, seed, unit=unit)
    per_trial = determinism.mean(axis=0)
    peak = int(per_trial.argmax())
    bound = math.e / (math.e + 3)  # Q-hat in [0, 1]: exp(1) / (exp(1) + 3 exp(0)) at most
    return claim_by_rule(
        "The policy is stochastic at the beginning and through learning progressively becomes "
        "deterministic (the selection process becomes increasingly deterministic as local "
        "minima are eliminated from Q).",
        BECOMES_DETERMINISTIC, m,
        f"Boltzmann temperature {TEMPERATURE:g}, fixed (the report gives no schedule, the "
        f"package has none): what changes is Q-hat's differences between actions. Probability "
        f"of the most likely action, mean over each trial's real steps (mean of runs): trial 1 "
        f"{first.mean():.3f} (Q-hat all 0 until the goal: uniform by construction), trials "
        f"{w['middle'][0] + 1}-{w['middle'][-1] + 1} {middle.mean():.3f}, trials "
        f"{w['last'][0] + 1}-{w['last'][-1] + 1} {last.mean():.3f}; it peaks at trial "
        f"{peak + 1} ({per_trial[peak]:.3f}), when only the tried actions carry value, and falls "
        f"after as planning gives the other actions theirs: on Q* it is {limit:.3f} along the "
        f"optimal path, the level it tends to at this temperature. Middle - trial 1 "
        f"{describe_paired(diffs['early_rise'])}; last - middle "
        f"{describe_paired(diffs['late_rise'])}; last - trial 1 {describe_paired(diffs['rise'])}; "
        f"at the printed formula "
        f"(temperature 1) the probability is at most e/(e+3) = {bound:.3f} for any Q-hat in "
        f"[0, 1], so it can never become deterministic there",
        measure="late_rise")


# report §1: "Deterministically selecting the action that maximizes Q-hat is analogous to a
# steepest descent search, and is prone to getting stuck in local minima. ... the randomness
# allows the system to escape local minimum" -- a run is stuck where its greedy path is
# longer than the shortest in every one of the last trials; greedy minus Boltzmann, paired
# over runs, on the share of stuck runs and on the last trials' path length. Partly where
# only one of the two is above 0.
STUCK_WHERE_BOLTZMANN_ESCAPES = Rule(
    reproduced=all_of(
        above("stuck", 0.0, "greedy runs are stuck more often than Boltzmann runs"),
        above("longer", 0.0, "they end on longer paths (paired differences, greedy - Boltzmann, "
                             "above {threshold:g})")),
    partly=any_of(
        above("stuck", 0.0, "greedy runs are stuck more often"),
        above("longer", 0.0, "they end on longer paths")))


def greedy_gets_stuck_where_boltzmann_escapes(series, w, optimum, n_states, seed) -> dict:
    """(ii) The greedy choice gets stuck in local minima; the Boltzmann choice escapes."""
    last = w["last"]
    paths = {name: np.asarray(s["greedy_path"], dtype=float) for name, s in series.items()}
    stuck = {name: (p[:, last] > optimum).all(axis=1) for name, p in paths.items()}
    # DEVIATION: a greedy path that loops never reaches G; it counts as n_states steps,
    # longer than any path without a loop
    length = {name: np.minimum(p[:, last], n_states).mean(axis=1) for name, p in paths.items()}
    stuck_diff = paired_difference(stuck["greedy"], stuck["Boltzmann"], seed)
    longer_diff = paired_difference(length["greedy"], length["Boltzmann"], seed)
    m = {"stuck": intervals.difference(stuck_diff, unit="share of runs stuck"),
         "longer": intervals.difference(longer_diff, unit="steps")}
    shares = {name: intervals.share(s) for name, s in stuck.items()}
    # escapes: runs whose greedy path was longer than the shortest after trial 3 and is the
    # shortest after the last trial
    early = min(2, paths["greedy"].shape[1] - 1)
    escaped = {name: int(((p[:, early] > optimum) & (p[:, -1] == optimum)).sum())
               for name, p in paths.items()}
    optimal_early = {name: int((p[:, early] == optimum).sum()) for name, p in paths.items()}
    after = paths["greedy"][:, early:]
    frozen = int((after[:, 1:] == after[:, :-1]).all(axis=1).sum())  # a loop equals a loop
    n_runs, n_trials = paths["greedy"].shape
    steps = {name: np.asarray(s["steps"])[:, 0] for name, s in series.items()}
    return claim_by_rule(
        "Deterministically selecting the action that maximizes Q-hat gets stuck in local "
        "minima; the randomness of the Boltzmann choice lets the system escape them.",
        STUCK_WHERE_BOLTZMANN_ESCAPES, m,
        f"{n_runs} paired runs of {n_trials} trials, N = {N_PLANNING}, Boltzmann temperature "
        f"{TEMPERATURE:g} against greedy (ties at random; trial 1 the same walk under both: "
        f"{'identical' if np.array_equal(steps['greedy'], steps['Boltzmann']) else 'not identical'}"
        f", mean {steps['Boltzmann'].mean():.0f} steps); stuck (greedy path longer than "
        f"{optimum} in each of trials {last[0] + 1}-{last[-1] + 1}): greedy "
        f"{describe(shares['greedy'])}, Boltzmann {describe(shares['Boltzmann'])}, "
        f"{describe_paired(stuck_diff)}; greedy path over those trials, mean: greedy "
        f"{length['greedy'].mean():.2f}, Boltzmann {length['Boltzmann'].mean():.2f} steps, "
        f"{describe_paired(longer_diff)}; escaped (longer than {optimum} after trial "
        f"{early + 1}, the shortest after trial {n_trials}): greedy {escaped['greedy']}, "
        f"Boltzmann {escaped['Boltzmann']} of {n_runs} (the shortest already after trial "
        f"{early + 1}: greedy {optimal_early['greedy']}, Boltzmann {optimal_early['Boltzmann']}); "
        f"the greedy path never changed after "
        f"trial {early + 1} in {frozen} of {n_runs} greedy runs",
        measure="stuck")


EXPERIMENT = Experiment(
    name="sec_1_policy", report_figure="§1, the policy (no figure)", group="report",
    title="The policy's randomness: stochastic to deterministic; greedy against Boltzmann",
    run=run, plot=plot, add_arguments=add_arguments, minutes=0.1, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
