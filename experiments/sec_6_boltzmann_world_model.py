"""Report §6 (future work): a Boltzmann machine as the world model of the Markov world.

"Another approach may be to have a Markov process as the world. This would probably
require a net with stochastic units, and/or nets which would learn the transition
probabilities, such as a Boltzmann Machine, to model the world." (report §6)

The random world of §4.3 (P = 0.8: the chosen action is applied with probability P, else
one of the other three) is such a Markov process. Built here: a conditional restricted
Boltzmann machine (``dyna_robot/report/boltzmann_model.py``): conditioned on the binary
(x, a) code of §4.1 representation 3, stochastic binary hidden units, which of five moves
the robot made as visible units; trained by the Boltzmann machine learning rule on the
stored real transitions after each trial; each hypothetical experience a Gibbs-sampled
outcome. It is the world model of the §4 system (lookup-table Q-hat, the §4 schedule:
real trial, train, plan), in the one Dyna loop, beside the report's network (rep. 4, 5
hidden, each sample shown once), with the same Q-hat, policy and planning budget
(``dyna_robot/report/neural_dyna.py``).

Measured, on paired runs (run i of each agent starts from the same draws):
(a) how well each model's distribution of next states matches the world's true
    P(x' | x, a) on the pairs the machine's runs visited: the mean total variation
    distance over those pairs, after every trial, for the machine (its exact distribution
    from the free energy, and a check that its Gibbs samples follow it), for the report's
    network trained on the same transitions (it gives one next state, so its distribution
    is a point mass) and for the counting lookup table of the same transitions;
(b) the steps per trial of the Dyna agent with the machine against the agent with the
    report's network, in the P = 0.8 world, each with the gain sequence of eq. (1);
(c) the same two agents with the §4 agent's constant gain beta = 0.5, under which a
    sampled rare outcome can trap the near-greedy policy.
The report ran none of these, so every claim is "future work, built"; what we measured,
and our checks on it, are in the evidence with their 95% intervals over runs.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import FUTURE_WORK, Experiment, Progress, claim, main
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import above, all_of, below, sized_arg
from dyna_robot.report.agents import boltzmann_model_dyna_q, neural_model_dyna_q
from dyna_robot.report.neural_dyna import (BETA, GAMMA, MAX_STEPS, N_PLANNING, POLICY,
                                           REPORT_NETWORK)
from dyna_robot.report.neural_model import NeuralWorldModel
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.report.table_model import TableModel
from dyna_robot.report.tabular import ConstantGain, VisitGain
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import describe, paired_difference
from dyna_robot.worlds import GridWorld

P_RANDOM = 0.8
MACHINE = "Boltzmann machine (16 hidden)"
NETWORK = "report's network (rep. 4, 5 hidden)"
TABLE = "counting lookup table"
# DEVIATION: the machine's settings are ours (the report built none); see BoltzmannWorldModel
MACHINE_SETTINGS = dict(hidden=16, learning="exact", gibbs_steps=10, learning_rate=0.05,
                        momentum=0.9, updates_per_trial=50, init_std=0.3)
# DEVIATION: Gibbs samples per visited pair in the check that the samples follow the
# machine's distribution (ours)
GIBBS_CHECK_SAMPLES = 50
LAST = 5  # the last trials whose steps are compared
# the stream of the shadow models (the report's network and the table fed the machine's
# transitions) and of the Gibbs check: apart from every agent's run
SHADOW_KEY = 0x5AD0


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="paired runs per agent (default 20; 3 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 20; 3 with --quick)")


# -- the world's truth and the distances -------------------------------------------------------

def true_transitions(world) -> np.ndarray:
    """(states, actions, states): the random world's P(x' | x, a) (``applied_actions``:
    the chosen action with probability P, each other one with (1 - P) / 3)."""
    n, k = world.n_states, world.n_actions
    applied = np.full((k, k), (1.0 - world.p) / (k - 1))
    np.fill_diagonal(applied, world.p)
    truth = np.zeros((n, k, n))
    for b in range(k):
        truth[np.arange(n)[:, None], np.arange(k)[None, :], world.next_state[:, b][:, None]] += applied[:, b][None, :]
    return truth


def mean_distance(model_p, truth, visited) -> np.ndarray:
    """Per lane: the mean total variation distance 0.5 sum |P_model - P_true| over its
    visited pairs. ``model_p`` (lanes, states, actions, states), ``visited`` (lanes,
    states, actions)."""
    tv = 0.5 * np.abs(model_p - truth[None]).sum(axis=-1)
    return (tv * visited).sum(axis=(1, 2)) / np.maximum(visited.sum(axis=(1, 2)), 1)


class Shadows:
    """The report's network and the counting table, fed the machine's real transitions
    trial by trial: the three models judged on the same data."""

    def __init__(self, world, runs: int, rng: np.random.Generator):
        s = REPORT_NETWORK
        self.world, self.runs = world, runs
        self.network = NeuralWorldModel(world, runs, rng, representation=s.representation,
                                        hidden=s.hidden, eta=s.eta, momentum=s.momentum,
                                        training=s.training, units=s.units,
                                        input_scale=s.input_scale, init_range=s.init_range,
                                        momentum_between=s.momentum_between)
        self.table = TableModel(runs, world.n_states, world.n_actions, stochastic=True,
                                start="visited_state", candidate_states=world.nonterminal_states)

    def learn(self, trial_rows) -> None:
        longest = max(len(r) for r in trial_rows)
        for t in range(longest):  # the trial's transitions in order, the lanes that had one
            lanes = np.array([i for i, r in enumerate(trial_rows) if len(r) > t], dtype=np.intp)
            rows = np.stack([trial_rows[i][t] for i in lanes])
            s, a, r, s2 = rows[:, 0].astype(np.intp), rows[:, 1].astype(np.intp), rows[:, 2], rows[:, 3].astype(np.intp)
            self.network.observe(lanes, s, a, r, s2)
            self.table.observe(lanes, s, a, r, s2)
        self.network.end_trial(np.arange(self.runs))

    def visited(self) -> np.ndarray:
        return self.table.known.reshape(self.runs, self.world.n_states, self.world.n_actions)

    def distances(self, truth) -> dict:
        visited = self.visited()
        n = self.world.n_states
        counts = self.table.counts.reshape(self.runs, n, self.world.n_actions, n)
        table_p = counts / np.maximum(counts.sum(axis=-1, keepdims=True), 1)
        network_p = np.zeros_like(table_p)
        np.put_along_axis(network_p, self.network.next_state[..., None], 1.0, axis=-1)
        return {NETWORK: mean_distance(network_p, truth, visited),
                TABLE: mean_distance(table_p, truth, visited)}


def machine_distribution(model, runs, n_states, n_actions) -> np.ndarray:
    lanes, states, actions = np.meshgrid(np.arange(runs), np.arange(n_states), np.arange(n_actions),
                                         indexing="ij")
    return model.distribution(lanes, states, actions)


def gibbs_check(model, exact, visited, truth, rng, samples: int) -> dict:
    """Per lane, over its visited pairs: the mean distance of ``samples`` Gibbs samples'
    frequencies from the machine's exact distribution, the same for as many exact draws
    from it (the sampling noise alone), and of the samples from the truth."""
    out = {"gibbs_to_machine": [], "noise_alone": [], "gibbs_to_truth": []}
    n = exact.shape[-1]
    for lane in range(len(visited)):
        s, a = np.nonzero(visited[lane])
        if len(s) == 0:
            for v in out.values():
                v.append(np.nan)
            continue
        _, x2, _ = model.predict(np.full((samples, len(s)), lane), np.broadcast_to(s, (samples, len(s))),
                                 np.broadcast_to(a, (samples, len(s))), rng)
        freq = np.zeros((len(s), n))
        np.add.at(freq, (np.broadcast_to(np.arange(len(s)), x2.shape), x2), 1.0 / samples)
        p = exact[lane, s, a]
        noise = np.stack([rng.multinomial(samples, q / q.sum()) for q in p]) / samples
        out["gibbs_to_machine"].append(0.5 * np.abs(freq - p).sum(-1).mean())
        out["noise_alone"].append(0.5 * np.abs(noise - p).sum(-1).mean())
        out["gibbs_to_truth"].append(0.5 * np.abs(freq - truth[s, a]).sum(-1).mean())
    return {k: np.array(v) for k, v in out.items()}


# -- the runs -------------------------------------------------------------------------------

# The gain of eq. (1). The §4 agent's constant beta = 0.5 (``neural_dyna``) leaves Q-hat at
# the last sample's mercy: with a model that samples outcomes, one rare sampled bump puts
# -0.5 on a free move, which the Boltzmann policy at temperature 0.05 then never tries
# again in the trial (the same happens with the world itself as the model). A gain
# sequence meeting the conditions under eq. (1) (report §1) averages the samples instead.
# DEVIATION: both gains are run for both models, one thing changed at a time; the gain
# sequence (``VisitGain``, omega = 0.8, as in experiments/sec_1_gain.py) is ours.
GAINS = {"visit gain": VisitGain(0.8), "beta = 0.5": ConstantGain(BETA)}


def agent_name(model: str, gain: str) -> str:
    return f"{model}, {gain}"


def run_machine(world, runs, n_trials, seed, truth, gain, progress, judge_models: bool) -> dict:
    rng = np.random.default_rng(np.random.SeedSequence(seed))  # run i as the network's run i
    model, learner = boltzmann_model_dyna_q(world, runs, policy=POLICY, gain=gain, gamma=GAMMA,
                                            rng=rng, **MACHINE_SETTINGS)
    shadow_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SHADOW_KEY,)))
    shadows = Shadows(world, runs, shadow_rng) if judge_models else None

    def measure(_trial):
        shadows.learn(model.last_trial_rows)
        exact = machine_distribution(model, runs, world.n_states, world.n_actions)
        return {MACHINE: mean_distance(exact, truth, shadows.visited()), **shadows.distances(truth)}

    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING, rng=rng,
                        planning="after_trial", max_steps_per_trial=MAX_STEPS,
                        measure=measure if judge_models else None, progress=progress)
    out = {"steps": result["steps"], "truncated": result["truncated"]}
    if judge_models:
        exact = machine_distribution(model, runs, world.n_states, world.n_actions)
        out.update(distance={k: v.T for k, v in result["measures"].items()},  # (runs, trials)
                   visited_pairs=shadows.visited().sum(axis=(1, 2)),
                   gibbs_check=gibbs_check(model, exact, shadows.visited(), truth, shadow_rng,
                                           GIBBS_CHECK_SAMPLES))
    return out


def run_network(world, runs, n_trials, seed, gain, progress) -> dict:
    """The report's network (``neural_dyna.REPORT_NETWORK``) with this gain: the same Q-hat,
    policy, schedule and planning budget as the machine's agent."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    s = REPORT_NETWORK
    model, learner = neural_model_dyna_q(
        world, runs, policy=POLICY, gain=gain, gamma=GAMMA, rng=rng,
        representation=s.representation, hidden=s.hidden, eta=s.eta, momentum=s.momentum,
        training=s.training, units=s.units, input_scale=s.input_scale, init_range=s.init_range,
        momentum_between=s.momentum_between)
    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING, rng=rng,
                        planning="after_trial", max_steps_per_trial=MAX_STEPS, progress=progress)
    return {"steps": result["steps"], "truncated": result["truncated"]}


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=3, full=16, least=2)
    n_trials = sized_arg(args, "trials", quick=3, full=20, least=2)
    world = GridWorld(p=P_RANDOM, bump_reward=-1.0)  # §4.1: walls and obstacles give -1
    truth = true_transitions(world)
    series = {}
    for g, gain in GAINS.items():
        series[agent_name(MACHINE, g)] = run_machine(
            world, runs, n_trials, args.seed, truth, gain, Progress(f"sec_6 machine, {g}"),
            judge_models=g == "visit gain")
        series[agent_name(NETWORK, g)] = run_network(world, runs, n_trials, args.seed, gain,
                                                     Progress(f"sec_6 report's network, {g}"))
    claims = [the_machine_learns_the_probabilities(series[agent_name(MACHINE, "visit gain")],
                                                   n_trials, args.seed),
              dyna_plans_with_the_machine(series, "visit gain", n_trials, args.seed),
              the_constant_gain_traps_sampled_outcomes(series, n_trials, args.seed)]
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "P": P_RANDOM, "gamma": GAMMA,
                       "gains": {g: repr(v) for g, v in GAINS.items()},
                       "temperature": POLICY.temperature, "planning_per_trial": N_PLANNING,
                       "max_steps_per_trial": MAX_STEPS, "machine": MACHINE_SETTINGS,
                       "network": vars(REPORT_NETWORK), "gibbs_check_samples": GIBBS_CHECK_SAMPLES,
                       "last_trials_compared": min(LAST, n_trials)}}


def plot(record, path):
    machine = record["series"][agent_name(MACHINE, "visit gain")]
    fig, axes = subplots(1, 2, width=12.8, height=4.2)
    for color, (label, d) in zip(PALETTE, machine["distance"].items()):
        d = np.asarray(d, dtype=float)
        trials = np.arange(1, d.shape[1] + 1)
        lo, hi = np.percentile(d, [25, 75], axis=0)
        band(axes[0, 0], trials, np.median(d, axis=0), lo, hi, label, color)
    axes[0, 0].set_ylabel("mean total variation distance\nfrom the true P(x'|x,a), visited pairs")
    for color, (label, s) in zip(PALETTE, record["series"].items()):
        steps = np.asarray(s["steps"], dtype=float)
        trials = np.arange(1, steps.shape[1] + 1)
        lo, hi = np.percentile(steps, [25, 75], axis=0)
        band(axes[0, 1], trials, np.median(steps, axis=0), lo, hi, label, color)
    axes[0, 1].set_yscale("log")
    axes[0, 1].set_ylabel("steps per trial")
    for ax in axes[0]:
        ax.set_xlabel("trial")
        ax.legend(fontsize=7)
    cfg = record["config"]
    fig.suptitle(f"§6 future work: a Boltzmann machine as the world model, P = {cfg['P']:g} "
                 f"({cfg['runs']} paired runs, N = {cfg['planning_per_trial']} per trial; "
                 "line median, band 25-75%)", fontsize=10)
    save(fig, path)


# -- the claims: future work, built ------------------------------------------------------------
#
# report §6 names the Boltzmann machine as future work and never built one: no verdict on
# the report, FUTURE_WORK. Our checks, each on a 95% interval over runs, are stated in the
# evidence with their outcome.
OUTCOME = {True: "holds", False: "does not hold", None: "undecided (an interval straddles)"}
# DEVIATION: the checks and their thresholds are ours
CLOSER = all_of(below("machine - network", 0.0, "the machine's distance is below the report's "
                                                "network's (paired interval below {threshold:g})"),
                below("machine - table", 0.0, "below the counting table's (paired interval "
                                              "below {threshold:g})"))
NO_WORSE = below("machine - network", 0.0, "it takes fewer than the network's agent (paired "
                                           "interval below {threshold:g})")


def the_machine_learns_the_probabilities(machine, n_trials, seed) -> dict:
    last = {k: v[:, -1] for k, v in machine["distance"].items()}
    unit = "total variation distance"
    m = {"machine": intervals.mean(last[MACHINE], seed, unit=unit),
         "machine - network": intervals.difference(paired_difference(last[MACHINE], last[NETWORK], seed), unit),
         "machine - table": intervals.difference(paired_difference(last[MACHINE], last[TABLE], seed), unit)}
    check, g = CLOSER.holds(m), machine["gibbs_check"]
    first = {k: float(np.mean(v[:, 0])) for k, v in machine["distance"].items()}
    return claim(
        f"(§6 future work, built) A Boltzmann machine -- stochastic binary units, trained by "
        f"the Boltzmann machine learning rule -- learns the transition probabilities of the Markov world "
        f"(the random world, P = {P_RANDOM:g}) from the robot's real transitions.",
        FUTURE_WORK,
        f"mean total variation distance from the true P(x'|x,a) over the visited pairs after "
        f"trial {n_trials} (mean of runs): {MACHINE} {intervals.describe(m['machine'], 3)}, "
        f"{NETWORK} on the same transitions {np.mean(last[NETWORK]):.3f} (one next state "
        f"per pair: at best 1 - P), {TABLE} {np.mean(last[TABLE]):.3f}; after trial 1 "
        + ", ".join(f"{k} {v:.3f}" for k, v in first.items())
        + f"; machine - network {describe(paired_difference(last[MACHINE], last[NETWORK], seed))}, "
          f"machine - table {describe(paired_difference(last[MACHINE], last[TABLE], seed))}; "
          f"our check ({CLOSER.text}) {OUTCOME[check]}; visited pairs per run "
          f"{np.median(machine['visited_pairs']):.0f} (median); its Gibbs samples "
          f"({GIBBS_CHECK_SAMPLES} per visited pair, {MACHINE_SETTINGS['gibbs_steps']} steps) "
          f"lie {np.nanmean(g['gibbs_to_machine']):.3f} from its exact distribution, where "
          f"as many exact draws lie {np.nanmean(g['noise_alone']):.3f} (sampling noise alone), "
          f"and {np.nanmean(g['gibbs_to_truth']):.3f} from the truth",
        measure=m["machine"])


def last_steps(series, k) -> dict:
    return {name: s["steps"][:, -k:].mean(axis=1) for name, s in series.items()}


def dyna_plans_with_the_machine(series, gain, n_trials, seed) -> dict:
    k = min(LAST, n_trials)
    machine, network = agent_name(MACHINE, gain), agent_name(NETWORK, gain)
    last = last_steps(series, k)
    diff = paired_difference(last[machine], last[network], seed)
    first = series[machine]["steps"][:, 0]
    m = {"machine - network": intervals.difference(diff, unit="steps per trial"),
         "machine": intervals.mean(last[machine], seed, unit="steps per trial"),
         "machine, last - first": intervals.difference(
             paired_difference(last[machine], first, seed), unit="steps per trial")}
    learns = below("machine, last - first", 0.0, "the machine's agent takes fewer steps over the "
                                                 "last trials than in trial 1 (paired interval "
                                                 "below {threshold:g})")
    return claim(
        f"(§6 future work, built) The Dyna agent plans with the Boltzmann machine's sampled "
        f"outcomes in the P = {P_RANDOM:g} world (the gain sequence of eq. (1)): steps per "
        f"trial against the agent with the report's network (paired runs).",
        FUTURE_WORK,
        f"mean steps per trial over the last {k} of {n_trials} trials, {gain}: machine "
        f"{intervals.describe(m['machine'], 1)}, report's network {np.mean(last[network]):.1f}; "
        f"median of trial 1: machine {np.median(first):.0f}, network "
        f"{np.median(series[network]['steps'][:, 0]):.0f}; median of trial {n_trials}: machine "
        f"{np.median(series[machine]['steps'][:, -1]):.0f}, network "
        f"{np.median(series[network]['steps'][:, -1]):.0f}; machine - network {describe(diff)}; "
        f"our checks: {learns.text} {OUTCOME[learns.holds(m)]}, {NO_WORSE.text} "
        f"{OUTCOME[NO_WORSE.holds(m)]}; trials cut at {MAX_STEPS} steps (of "
        f"{series[machine]['steps'].size}): machine {int(series[machine]['truncated'].sum())}, "
        f"network {int(series[network]['truncated'].sum())}",
        measure=m["machine - network"])


def the_constant_gain_traps_sampled_outcomes(series, n_trials, seed) -> dict:
    k = min(LAST, n_trials)
    last = last_steps(series, k)
    pairs = {model: paired_difference(last[agent_name(model, "beta = 0.5")],
                                      last[agent_name(model, "visit gain")], seed)
             for model in (MACHINE, NETWORK)}
    m = {"machine: beta - visit": intervals.difference(pairs[MACHINE], unit="steps per trial")}
    longer = above("machine: beta - visit", 0.0, "the machine's agent takes more steps with the "
                                                 "constant gain (paired interval above {threshold:g})")
    cut = {name: int(s["truncated"].sum()) for name, s in series.items()}
    return claim(
        f"(§6 future work, built) The §4 agent's constant gain (beta = {BETA:g}) against the "
        f"gain sequence, with the machine's sampled outcomes and with the network's one answer "
        f"(a rare sampled bump can mark a free move, which the near-greedy policy then avoids).",
        FUTURE_WORK,
        f"mean steps per trial over the last {k} trials: " + ", ".join(
            f"{name} {np.mean(v):.1f}" for name, v in last.items())
        + f"; machine, beta = {BETA:g} - visit gain {describe(pairs[MACHINE])}; the report's "
          f"network, beta = {BETA:g} - visit gain {describe(pairs[NETWORK])}; our check "
          f"({longer.text}) {OUTCOME[longer.holds(m)]}; trials cut at {MAX_STEPS} steps: "
        + ", ".join(f"{name} {c}" for name, c in cut.items()),
        measure=m["machine: beta - visit"])


EXPERIMENT = Experiment(
    name="sec_6_boltzmann_world_model", report_figure="§6 (future work)", group="future",
    title="A Boltzmann machine learns the random world's transition probabilities; Dyna plans with it",
    run=run, plot=plot, add_arguments=add_arguments, minutes=1.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
