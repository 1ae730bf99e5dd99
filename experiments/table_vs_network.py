"""Lookup tables against networks: the four compositions of world model and Q-hat.

The same Dyna loop, the same schedule (the report's §4: a real trial, then the model
learns, then N = 2000 hypothetical experiences), the same seeds and the same budget of
real steps, for:

* table model / table Q-hat (report §3),
* network model / table Q-hat (report §4: the report's network, each sample once and by
  its §4 procedure, see ``dyna_robot/report/neural_dyna.py``),
* table model / network Q-hat (report §5, ``dyna_robot/report/neural_q.py``),
* network model / network Q-hat (report §6, the first item of future work: "Solve the
  2-D world problem presented above using neural networks for both the Q function and
  world model": the report's network model with the §5 network Q-hat),

in the deterministic world and in a random one (P = 0.8). DEVIATION: the world of §3
and §5 (reward 1 at G, 0 for bumps): with the bump penalty of §4 (-1) the network Q-hat
learns nothing within the budget, in a trial run of ours, while with reward 0 it does
(as in ``sec_5_neural_q``); the network world models only need "moved or not" and learn
the same either way.

Claims tested (report §6), each decided on a 95% interval over runs:
1. "The results show that generalization occurs": after trial 1 the report's network
   model answers the pairs the robot never tried better than "the robot always moves"
   does, both read through the network's own decode (paired by run).
2. "the use of the neural network for a simple world improve[s] the performance of the
   learning algorithms with respect to lookup tables": the report's network model needs
   fewer trials to a good path than the table model.
3. Both networks together solve the maze (future work, built; no verdict).
4. "Q function implementation using a neural net, even though hard to tune and slow to
   converge": the network Q-hat needs more trials to a good path than the table.
A good path is one within 1.2 x the optimum (at most 16 steps; the optimum is 14).
The package's contrast network (trained to criterion), which the report never ran, is
compared with the table model on claims 1 and 2 in ``experiments/contrast_network.py``
(``CONTRAST_AGENTS``, ``contrast_claims``), outside `dyna-robot reproduce`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from dyna_robot.report.agents import dyna_agent
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import FUTURE_WORK, UNTESTABLE, Experiment, Progress, claim, main
from dyna_robot.stats.paired import independent_difference, paired_difference
from dyna_robot.report.neural_dyna import BETA, GAMMA, MAX_STEPS, N_PLANNING, POLICY, REPORT_NETWORK, REPORT_NETWORK_S4, TRAINED_NETWORK
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, above, any_of, claim_by_rule, sized_arg
from dyna_robot.seeding import numpy_generator, spawn_streams
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

OPTIMUM = shortest_path_length(dyna_maze())
GOOD = int(1.2 * OPTIMUM)  # 16 steps
BUDGET = 10000  # real steps per run
P_RANDOM = 0.8


def _network_model(setting) -> dict:
    return dict(representation=setting.representation, hidden=setting.hidden, eta=setting.eta,
                momentum=setting.momentum, training=setting.training,
                criterion=setting.criterion, max_cycles=setting.max_cycles, rows=setting.rows,
                patience=setting.patience, min_gain=setting.min_gain)


@dataclass(frozen=True)
class Composition:
    label: str
    model: str
    learner: str
    network_model: dict = field(default_factory=dict)


TABLE = Composition("table model / table Q", "table", "table")
ONCE = Composition("report's network model / table Q", "network", "table", _network_model(REPORT_NETWORK))
TABLE_NETWORK_Q = Composition("table model / network Q", "table", "network")
# report §6's future work, both networks together: the report's network model (each
# sample once, its final algorithm) with the §5 network Q-hat. DEVIATION (the report never
# ran it): this pairing is ours; the package's contrast network was the model here before
# it moved to experiments/contrast_network.py.
BOTH = Composition("report's network model / network Q", "network", "network",
                   _network_model(REPORT_NETWORK))
S4 = Composition("report's network model, §4 procedure / table Q", "network", "table",
                 _network_model(REPORT_NETWORK_S4))
AGENTS = (TABLE, ONCE, TABLE_NETWORK_Q, BOTH, S4)
# the package's contrast network, which the report never ran, beside the table model: run
# by ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`), with the claims
# ``contrast_claims`` makes
CONTRAST_TABLE = Composition("network model (to criterion) / table Q", "network", "table",
                             _network_model(TRAINED_NETWORK))
CONTRAST_AGENTS = (TABLE, CONTRAST_TABLE)


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per agent and world (default 20; 2 with --quick: an interval needs 2)")
    parser.add_argument("--trials", type=int, default=None, help="most trials per run (default 20; 2 with --quick)")


def run_composition(agent: Composition, world, runs: int, n_trials: int, rng) -> dict:
    model, learner = dyna_agent(world, runs, model=agent.model, learner=agent.learner, rng=rng,
                                policy=POLICY, gamma=GAMMA, gain=ConstantGain(BETA),
                                network_model=agent.network_model)
    untried = {}

    def measure(trial):
        if agent.model == "network" and trial == 0:  # generalization after the first trial
            tried = np.zeros(model.next_state.shape, dtype=bool)
            for lane, rows in enumerate(model.stored_rows):
                rows = np.asarray(rows, dtype=float).reshape(-1, 4)
                tried[lane, rows[:, 0].astype(int), rows[:, 1].astype(int)] = True
            pair = np.zeros_like(tried)
            pair[:, world.nonterminal_states] = True
            untried["mask"] = pair & ~tried
            untried["wrong"] = model.wrong_answers()
        return {}

    t0 = time.perf_counter()
    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING, rng=rng,
                        planning="after_trial", max_steps_per_trial=MAX_STEPS, measure=measure,
                        progress=Progress(f"table_vs_network {agent.label[:26]} P={world.p:g}"))
    wall = time.perf_counter() - t0
    steps = result["steps"]
    within = np.cumsum(steps, axis=1) <= BUDGET  # trials finished within the real-step budget
    good = within & (steps <= GOOD) & ~result["truncated"]
    first = np.where(good.any(axis=1), good.argmax(axis=1) + 1, 0)  # 0: never
    best = np.where(within.any(axis=1), np.where(within, steps, np.iinfo(np.int64).max).min(axis=1), -1)
    real_to_good = np.array([np.cumsum(steps[i])[f - 1] if f else -1 for i, f in enumerate(first)])
    out = {"steps": steps, "first_good_trial": first, "best_path": best,
           "real_steps_to_good": real_to_good,
           "hypothetical_steps_to_good": np.where(first > 0, N_PLANNING * (first - 1), -1),
           "wall_s": wall}
    if untried:
        mask, wrong = untried["mask"], untried["wrong"]
        moves = always_moves_right(model, world)
        # NaN for a run whose first walk tried every pair
        out["untried_right"] = np.array([(~wrong[i][mask[i]]).mean() if mask[i].any() else np.nan
                                         for i in range(runs)])
        out["untried_always_moves_right"] = np.array([moves[mask[i]].mean() if mask[i].any()
                                                      else np.nan for i in range(runs)])
        out["always_moves_right_all_pairs"] = float(moves[model.pair_states, model.pair_actions].mean())
    return out


def always_moves_right(model, world) -> np.ndarray:
    """Bool (states, actions): where the answer "the robot moved, no goal reward" is right,
    read through the network's own decode (``Representation.decode``), as the network's
    answers are read. The decode of representations 3 and 4 clips a move at the outer wall
    to "stays", which is right in this world (0 for bumps): scored without the decode,
    "always moves" would be wrong at every outer-wall bump that the network's same answer
    gets right, and the reference would be unfairly weak."""
    states, actions = model.pair_states, model.pair_actions
    n_cols = world.maze.shape[1]
    y, x = np.divmod(states, n_cols)
    outputs = np.tile([1.0, -1.0], (len(states), 1))  # moved: +1; positive reward: -1
    if model.rep.n_outputs != 2:
        raise ValueError("'always moves' is an answer of representations 3 and 4 only")
    next_x, next_y, reward = model.rep.decode(x, y, actions, outputs)
    right = np.zeros(world.next_state.shape, dtype=bool)
    right[states, actions] = ((next_y * n_cols + next_x == world.next_state[states, actions])
                              & (reward == world.reward[states, actions]))
    return right


def summary_row(label, world_name, r) -> dict:
    reached = r["first_good_trial"] > 0
    med = lambda v: float(np.median(v[reached])) if reached.any() else None  # noqa: E731
    return {"agent": label, "world": world_name, "runs reaching a good path": float(reached.mean()),
            "trials to a good path (median of those)": med(r["first_good_trial"]),
            "best path (median)": float(np.median(r["best_path"])),
            "real steps to a good path": med(r["real_steps_to_good"]),
            "hypothetical steps to a good path": med(r["hypothetical_steps_to_good"])}


def table_text(rows, wall_s=None) -> str:
    """The comparison as a text table; with ``wall_s`` (one per row: this machine's
    seconds, so not in the JSON's series) a wall-clock column too."""
    head = ("agent", "world", "reach", "trials", "best", "real", "hypoth.", "wall s")
    width = max(len(head[0]), *(len(r["agent"]) for r in rows))  # the agent column fits all
    lines = [f"{head[0]:{width}s} {head[1]:6s} {head[2]:>6s} {head[3]:>7s} {head[4]:>5s} {head[5]:>7s} "
             f"{head[6]:>8s}" + (f" {head[7]:>7s}" if wall_s is not None else "")]
    fmt = lambda v, spec: "never" if v is None else format(v, spec)  # noqa: E731
    for i, r in enumerate(rows):
        lines.append(
            f"{r['agent']:{width}s} {r['world']:6s} {100 * r['runs reaching a good path']:5.0f}% "
            f"{fmt(r['trials to a good path (median of those)'], '7.1f'):>7s} {r['best path (median)']:5.0f} "
            f"{fmt(r['real steps to a good path'], '7.0f'):>7s} "
            f"{fmt(r['hypothetical steps to a good path'], '8.0f'):>8s}"
            + (f" {wall_s[i]:7.1f}" if wall_s is not None else ""))
    return "\n".join(lines)


def run_compositions(args, agents) -> tuple[dict, list, list, int, int]:
    """Every composition of ``agents`` in both worlds: (results by "label, world", summary
    rows, wall seconds per row, runs, trials)."""
    # 20 runs per agent and world (10 before: "a network model improves on the table" was
    # inconclusive on one of three master seeds)
    runs = sized_arg(args, "runs", quick=2, full=20, least=1)
    n_trials = sized_arg(args, "trials", quick=2, full=20, least=2)
    worlds = (("P=1", 1.0), (f"P={P_RANDOM:g}", P_RANDOM))
    # each (world, agent) draws from its own stream of the seed, keyed by its label, so
    # adding or removing an agent or a world changes no other one's numbers
    streams = spawn_streams(args.seed, tuple(f"{a.label}, {w}" for w, _ in worlds for a in agents))
    results, rows, wall_s = {}, [], []
    for world_name, p in worlds:
        world = GridWorld(p=p)  # reward 1 at G, 0 otherwise (see the module text)
        for agent in agents:
            rng = numpy_generator(streams[f"{agent.label}, {world_name}"])
            r = run_composition(agent, world, runs, n_trials, rng)
            wall_s.append(r.pop("wall_s"))
            results[f"{agent.label}, {world_name}"] = r
            rows.append(summary_row(agent.label, world_name, r))
    return results, rows, wall_s, runs, n_trials


def record_of(args, agents, results, rows, wall_s, runs, n_trials, claims) -> dict:
    return {"series": {"rows": rows, "table_text": table_text(rows),
                       "runs": {k: {kk: vv for kk, vv in v.items()} for k, v in results.items()}},
            "claims": claims,
            "timing": {"wall_s, all runs": {f"{r['agent']}, {r['world']}": w for r, w in zip(rows, wall_s)}},
            "config": {"runs": runs, "trials": n_trials, "budget_real_steps": BUDGET, "good_path": GOOD,
                       "world": "Fig. 2 maze, reward 1 at G, 0 otherwise",
                       "planning_per_trial": N_PLANNING, "max_steps_per_trial": MAX_STEPS,
                       "p_random": P_RANDOM, "agents": [vars(a) for a in agents]}}


def contrast_claims(results, seed) -> list[dict]:
    """The two claims (ours) on the contrast network, from a run of ``CONTRAST_AGENTS``."""
    return [the_contrast_network_generalizes(results, seed),
            the_contrast_network_improves_on_the_table(results, seed)]


def run(args, agents=AGENTS) -> dict:
    results, rows, wall_s, runs, n_trials = run_compositions(args, agents)
    # the contrast network beside the table model (contrast_network), told by the labels: the
    # registry may have loaded this script twice, and two loads' agents never compare equal
    if [a.label for a in agents] == [a.label for a in CONTRAST_AGENTS]:
        return record_of(args, agents, results, rows, wall_s, runs, n_trials,
                         contrast_claims(results, args.seed))
    print("\n" + table_text(rows, wall_s))
    by = {(r["agent"], r["world"]): r for r in rows}
    claims = [generalization_occurs(results, args.seed),
              a_network_model_improves_on_the_table(results, rows, args.seed),
              both_networks_solve_the_maze(results, by),
              a_network_q_is_slow_to_converge(results, by, args.seed)]
    return record_of(args, agents, results, rows, wall_s, runs, n_trials, claims)


def plot(record, path):
    runs = record["series"]["runs"]
    fig, axes = subplots(1, 2, width=13.0, height=4.5)
    for j, world_name in enumerate(("P=1", f"P={P_RANDOM:g}")):
        ax = axes[0, j]
        for color, agent in zip(PALETTE, record["config"]["agents"]):
            steps = np.asarray(runs[f"{agent['label']}, {world_name}"]["steps"], dtype=float)
            trials = np.arange(1, steps.shape[1] + 1)
            lo, hi = np.percentile(steps, [25, 75], axis=0)
            band(ax, trials, np.median(steps, axis=0), lo, hi, agent['label'], color)
        ax.axhline(OPTIMUM, color="0.3", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel("steps")
        ax.set_title(f"{world_name}: steps per trial (median, band 25-75%)")
        ax.legend(fontsize=6.5)
    fig.suptitle("Lookup tables against networks: the same loop, schedule, seeds and budget", fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------
#
# Every verdict is decided on a 95% interval over runs (``stats.intervals``): reproduced
# only where the interval clears the threshold, not reproduced where it lies wholly on
# the other side, inconclusive where it straddles it. The runs of two agents draw from
# streams of their own, so agents are compared as independent samples; a network's
# answers and those of "always moves" on the same run's untried pairs are paired by run.
# The network trained to criterion (representation 3, 30 hidden units, cyclic training)
# is the package's contrast network, which the report never ran: its claims are ours
# (role "ours") and never lift the verdict of a report claim.

CONTRAST = CONTRAST_TABLE.label


def _report_models() -> tuple[str, str]:
    """The report's network as a world model: once per sample, and under the §4 procedure."""
    return ONCE.label, S4.label


def _share(by, label, w="P=1"):
    return by[(label, w)]["runs reaching a good path"]


def _trials(by, label, w="P=1"):
    return by[(label, w)]["trials to a good path (median of those)"]


def _said(v) -> str:
    return "never" if v is None else f"{v:g}"


def trials_to_good(r) -> np.ndarray:
    """Per run, the first trial with a good path within the budget; a run that never makes
    one counts as trials + 1 (the least it would have needed), so reaching a good path and
    reaching it sooner are one number per run."""
    first = np.asarray(r["first_good_trial"])
    n_trials = np.asarray(r["steps"]).shape[1]
    return np.where(first > 0, first, n_trials + 1).astype(float)


def untried_difference(r, seed) -> dict | None:
    """The network's share of the untried pairs answered right minus the share "always
    moves" gets right on the same pairs, paired by run; None with fewer than 2 runs that
    left a pair untried."""
    net, moves = np.asarray(r["untried_right"], float), np.asarray(r["untried_always_moves_right"], float)
    ok = np.isfinite(net) & np.isfinite(moves)
    if ok.sum() < 2:
        return None
    return intervals.difference(paired_difference(net[ok], moves[ok], seed),
                                unit="share of the untried pairs")


def fewer_trials(a, b, seed) -> dict | None:
    """mean trials to a good path of agent b minus agent a (positive: a is better), as
    independent samples; None with fewer than 2 runs each."""
    a, b = trials_to_good(a), trials_to_good(b)
    if len(a) < 2 or len(b) < 2:
        return None
    return intervals.difference(independent_difference(b, a, seed),
                                unit="trials to a good path (never = trials + 1)")


def _untestable(text, evidence, role=None) -> dict:
    return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval", role=role)


# report §6: "The results show that generalization occurs". DEVIATION: the report names
# no measure; we read "generalization occurs" as: after trial 1 the network answers the
# pairs the robot has not tried better than the answer that needs no learning, "the robot
# always moves" (this maze's majority answer), both read through the network's own decode.
GENERALIZES = Rule(any_of(
    above("once", 0.0, "the report's network shown each sample once answers more of the "
                       "untried pairs right than 'always moves' (paired difference over runs "
                       "above {threshold:g})"),
    above("s4", 0.0, "the report's network by the §4 procedure does")))
GENERALIZES_OURS = Rule(above("contrast", 0.0, "the network trained to criterion answers more "
                                               "untried pairs right than 'always moves' (paired "
                                               "difference over runs above {threshold:g})"))


def _untried_text(results, label) -> str:
    r = results[f"{label}, P=1"]
    net, moves = np.asarray(r["untried_right"], float), np.asarray(r["untried_always_moves_right"], float)
    same = int(np.sum(np.isclose(net, moves)))
    return (f"{label}: {100 * np.nanmean(net):.0f}% against {100 * np.nanmean(moves):.0f}% for "
            f"'always moves' (mean over runs; equal in {same} of {len(net)} runs)")


def generalization_occurs(results, seed) -> dict:
    """1. Generalization: answers for pairs never tried, against "always moves"."""
    once, s4 = _report_models()
    text = "Generalization occurs: the network model answers pairs never tried."
    all_pairs = results[f"{once}, P=1"]["always_moves_right_all_pairs"]
    evidence = ("after trial 1, share of the untried pairs answered right: "
                + "; ".join(_untried_text(results, lab) for lab in (once, s4))
                + f" ('always moves', read through the network's decode, is right on "
                  f"{100 * all_pairs:.1f}% of all the maze's pairs)")
    measured = {"once": untried_difference(results[f"{once}, P=1"], seed),
                "s4": untried_difference(results[f"{s4}, P=1"], seed)}
    if None in measured.values():
        return _untestable(text, evidence)
    return claim_by_rule(text, GENERALIZES, measured, evidence, measure="once")


def the_contrast_network_generalizes(results, seed) -> dict:
    """1 (ours). The same measure for the contrast network (never run by the report)."""
    text = ("(ours) The network model trained to criterion (the package's contrast network, "
            "not run by the report) answers pairs never tried better than 'always moves'.")
    evidence = "after trial 1: " + _untried_text(results, CONTRAST)
    diff = untried_difference(results[f"{CONTRAST}, P=1"], seed)
    if diff is None:
        return _untestable(text, evidence, role="ours")
    return claim_by_rule(text, GENERALIZES_OURS, {"contrast": diff}, evidence, role="ours")


# report §6: "the use of the neural network for a simple world improve[s] the performance
# of the learning algorithms with respect to lookup tables". DEVIATION: the report gives
# no measure; ours is the trials to a good path (<= 16 steps) within the budget of real
# steps in the deterministic world, a run that never gets one counted as trials + 1.
NETWORK_MODEL_BETTER = Rule(any_of(
    above("once", 0.0, "the report's network model shown each sample once needs fewer trials "
                       "to a good path than the table model (table minus network, independent "
                       "runs, above {threshold:g}; P = 1)"),
    above("s4", 0.0, "the report's network by the §4 procedure does")))
NETWORK_MODEL_BETTER_OURS = Rule(above("contrast", 0.0, "the network trained to criterion needs "
                                                        "fewer trials to a good path than the "
                                                        "table model (table minus network above "
                                                        "{threshold:g}; P = 1)"))


def _reach_text(rows) -> str:
    table = TABLE.label
    return "; ".join(
        f"{r['agent']}, {r['world']}: {100 * r['runs reaching a good path']:.0f}% of runs reach a "
        f"path <= {GOOD} steps (median trials {_said(r['trials to a good path (median of those)'])}, "
        f"best path {r['best path (median)']:.0f})"
        for r in rows if r["agent"] in (table, ONCE.label, CONTRAST, S4.label))


def a_network_model_improves_on_the_table(results, rows, seed) -> dict:
    """2. Networks improve on lookup tables (the report's network)."""
    table = results[f"{TABLE.label}, P=1"]
    once, s4 = _report_models()
    text = "A neural network world model improves on the lookup table in this simple world."
    evidence = _reach_text(rows)
    measured = {"once": fewer_trials(results[f"{once}, P=1"], table, seed),
                "s4": fewer_trials(results[f"{s4}, P=1"], table, seed)}
    if None in measured.values():
        return _untestable(text, evidence)
    return claim_by_rule(text, NETWORK_MODEL_BETTER, measured,
                         evidence + "; mean trials to a good path, P = 1: " + ", ".join(
                             f"{lab} {trials_to_good(results[f'{lab}, P=1']).mean():.1f}"
                             for lab in (TABLE.label, once, s4)),
                         measure="once")


def the_contrast_network_improves_on_the_table(results, seed) -> dict:
    """2 (ours). The contrast network against the table."""
    table = results[f"{TABLE.label}, P=1"]
    contrast = results[f"{CONTRAST}, P=1"]
    text = ("(ours) The network world model trained to criterion (the package's contrast "
            "network, not run by the report) improves on the lookup table.")
    evidence = (f"mean trials to a good path (never = trials + 1), P = 1: table "
                f"{trials_to_good(table).mean():.1f}, {CONTRAST} {trials_to_good(contrast).mean():.1f}")
    diff = fewer_trials(contrast, table, seed)
    if diff is None:
        return _untestable(text, evidence, role="ours")
    return claim_by_rule(text, NETWORK_MODEL_BETTER_OURS, {"contrast": diff}, evidence, role="ours")


def both_networks_solve_the_maze(results, by) -> dict:
    """3. Both networks together: the report's future work ("Time limitations prevented
    the combination of these two approaches"), built here and measured. No verdict on the
    report, which never ran it: the outcome is ours."""
    both, table = BOTH.label, TABLE.label
    reached = results[f"{both}, P=1"]["first_good_trial"] > 0
    return claim(
        "Future work (§2, §6): both networks together, world model and Q-hat; the report "
        "never ran the combination. Built here: does it solve the maze?",
        FUTURE_WORK,
        f"{both}: {100 * _share(by, both):.0f}% of runs (P = 1) and "
        f"{100 * _share(by, both, f'P={P_RANDOM:g}'):.0f}% "
        f"(P = {P_RANDOM:g}) reach a path <= {GOOD} steps within {BUDGET} real steps (median trials "
        f"{_said(_trials(by, both))}); its best path is a median "
        f"{by[(both, 'P=1')]['best path (median)']:.0f} "
        f"steps at P = 1, against {by[(table, 'P=1')]['best path (median)']:.0f} for the table model / "
        f"table Q; measured {intervals.describe(intervals.share(reached))}",
        measure=intervals.share(reached))


# report §6: "Q function implementation using a neural net, even though hard to tune and
# slow to converge". DEVIATION: "slow to converge" measured as more trials to a good path
# than the table Q-hat, with the same table model, schedule and budget.
SLOW_Q = Rule(above("slower", 0.0, "the network Q-hat needs more trials to a good path than the "
                                   "table Q-hat (network minus table, independent runs, above "
                                   "{threshold:g}; P = 1)"))


def a_network_q_is_slow_to_converge(results, by, seed) -> dict:
    """4. The network Q-hat converges more slowly than the table."""
    table, netq = TABLE.label, TABLE_NETWORK_Q.label
    text = "A neural-network Q-hat is slow to converge compared with the table."
    evidence = (f"{table}: {100 * _share(by, table):.0f}% of runs reach a good path, median "
                f"{_said(_trials(by, table))} trials; {netq}: {100 * _share(by, netq):.0f}%, median "
                f"{_said(_trials(by, netq))} trials, best path "
                f"{by[(netq, 'P=1')]['best path (median)']:.0f} (P = 1)")
    diff = fewer_trials(results[f"{table}, P=1"], results[f"{netq}, P=1"], seed)
    if diff is None:
        return _untestable(text, evidence)
    return claim_by_rule(text, SLOW_Q, {"slower": diff}, evidence)


EXPERIMENT = Experiment(
    name="table_vs_network", report_figure="§6 (no figure)",
    title="Lookup tables against networks: the four compositions of model and Q-hat", run=run,
    plot=plot, add_arguments=add_arguments, minutes=2.8, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
