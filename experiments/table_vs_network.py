"""Lookup tables against networks: the four compositions of world model and Q-hat.

The same Dyna loop, the same schedule (the report's §4: a real trial, then the model
learns, then N = 2000 hypothetical experiences), the same seeds and the same budget of
real steps, for:

* table model / table Q-hat (report §3),
* network model / table Q-hat (report §4; both the report's network and a network
  trained to a criterion, see ``dyna_robot/report/neural_dyna.py``),
* table model / network Q-hat (report §5, ``dyna_robot/report/neural_q.py``),
* network model / network Q-hat (report §6, the first item of future work: "Solve the
  2-D world problem presented above using neural networks for both the Q function and
  world model"),

in the deterministic world and in a random one (P = 0.8). DEVIATION: the world of §3
and §5 (reward 1 at G, 0 for bumps): with the bump penalty of §4 (-1) the network Q-hat
learns nothing within the budget, in a trial run of ours, while with reward 0 it does
(as in ``sec_5_neural_q``); the network world models only need "moved or not" and learn
the same either way.

Claims tested (report §6):
1. "The results show that generalization occurs": the network model answers pairs the
   robot never tried better than "the robot always moves" does.
2. "the use of the neural network for a simple world improve[s] the performance of the
   learning algorithms with respect to lookup tables."
3. Both networks together solve the maze (future work).
4. "Q function implementation using a neural net, even though hard to tune and slow to
   converge": the network Q-hat converges more slowly than the table.
A good path is one within 1.2 x the optimum (at most 16 steps; the optimum is 14).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from dyna_robot.report.agents import dyna_agent
from dyna_robot.infra.experiment import FUTURE_WORK, Experiment, Progress, claim, main
from dyna_robot.report.neural_dyna import BETA, GAMMA, MAX_STEPS, N_PLANNING, POLICY, REPORT_NETWORK, REPORT_NETWORK_S4, TRAINED_NETWORK
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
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


AGENTS = (
    Composition("table model / table Q", "table", "table"),
    Composition("report's network model / table Q", "network", "table", _network_model(REPORT_NETWORK)),
    Composition("network model (to criterion) / table Q", "network", "table", _network_model(TRAINED_NETWORK)),
    Composition("table model / network Q", "table", "network"),
    Composition("network model (to criterion) / network Q", "network", "network",
                _network_model(TRAINED_NETWORK)),
    Composition("report's network model, §4 procedure / table Q", "network", "table",
                _network_model(REPORT_NETWORK_S4)),
)


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per agent and world (default 10; 1 with --quick)")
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
        moves = ~world.bumps & (world.next_state != world.goal_state)  # what "always moves" gets right
        # NaN for a run whose first walk tried every pair
        out["untried_right"] = np.array([(~wrong[i][mask[i]]).mean() if mask[i].any() else np.nan
                                         for i in range(runs)])
        out["untried_always_moves_right"] = np.array([moves[mask[i]].mean() if mask[i].any()
                                                      else np.nan for i in range(runs)])
    return out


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


# -- the claims, each with its rule ---------------------------------------------------------

def _share(by, label, w="P=1"):
    return by[(label, w)]["runs reaching a good path"]


def _trials(by, label, w="P=1"):
    return by[(label, w)]["trials to a good path (median of those)"]


def _said(v) -> str:
    return "never" if v is None else f"{v:g}"


def _better(by, a, b, margin, sooner, w="P=1") -> bool:
    """Agent a better than b: clearly more runs reach a good path, or about as many, a
    trial sooner."""
    if abs(_share(by, a, w) - _share(by, b, w)) >= margin:
        return _share(by, a, w) > _share(by, b, w)
    return (_trials(by, a, w) is not None and _trials(by, b, w) is not None
            and _trials(by, a, w) <= _trials(by, b, w) - sooner)


# with 10 runs, two runs more is the smallest difference we call a difference
BETTER = dict(margin=0.2, sooner=1)

def _report_models() -> tuple[str, str]:
    """The report's network as a world model: once per sample, and under the §4 procedure."""
    return AGENTS[1].label, AGENTS[5].label


GENERALIZES = Rule(
    reproduced=Test("the report's network (once per sample or by the §4 procedure) beats 'always "
                    "moves' by >= {points:.0%} of the untried pairs",
                    lambda m, points: any(m["g"][lab][0] >= m["g"][lab][1] + points
                                          for lab in _report_models()),
                    points=0.05),
    partly=Test("the network trained to criterion does",
                lambda m, points: m["g"][AGENTS[2].label][0] >= m["g"][AGENTS[2].label][1] + points,
                points=0.05))


def generalization_occurs(results) -> dict:
    """1. Generalization: answers for pairs never tried."""
    g = {lab: (np.nanmedian(results[f"{lab}, P=1"]["untried_right"]),
               np.nanmedian(results[f"{lab}, P=1"]["untried_always_moves_right"]))
         for lab in (AGENTS[1].label, AGENTS[2].label, AGENTS[5].label)}
    return claim_by_rule(
        "Generalization occurs: the network model answers pairs never tried.",
        GENERALIZES, {"g": g},
        "after trial 1, share of the untried pairs answered right (median): " + "; ".join(
            f"{lab}: {100 * a:.0f}% (always moves: {100 * b:.0f}%)" for lab, (a, b) in g.items()))


NETWORK_MODEL_BETTER = Rule(
    reproduced=Test("the report's network model (once per sample or by the §4 procedure) is "
                    "better than the table model (P = 1; better: at least {margin:.0%} more runs "
                    "reach a good path within the budget, or about as many at least {sooner} trial "
                    "sooner)",
                    lambda m, margin, sooner: any(_better(m["by"], lab, AGENTS[0].label, margin, sooner)
                                                  for lab in _report_models()), **BETTER),
    partly=Test("the network trained to criterion is",
                lambda m, margin, sooner: _better(m["by"], AGENTS[2].label, AGENTS[0].label,
                                                  margin, sooner), **BETTER))


def a_network_model_improves_on_the_table(rows, by) -> dict:
    """2. Networks improve on lookup tables."""
    table = AGENTS[0].label
    return claim_by_rule(
        "A neural network world model improves on the lookup table in this simple world.",
        NETWORK_MODEL_BETTER, {"by": by},
        "; ".join(f"{r['agent']}, {r['world']}: {100 * r['runs reaching a good path']:.0f}% of runs reach "
                  f"a path <= {GOOD} steps (median trials "
                  f"{_said(r['trials to a good path (median of those)'])}, "
                  f"best path {r['best path (median)']:.0f})"
                  for r in rows if r["agent"] in (table, AGENTS[1].label, AGENTS[2].label,
                                                  AGENTS[5].label)))


def both_networks_solve_the_maze(by) -> dict:
    """3. Both networks together: the report's future work ("Time limitations prevented
    the combination of these two approaches"), built here and measured. No verdict on the
    report, which never ran it: the outcome is ours."""
    both, table = AGENTS[4].label, AGENTS[0].label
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
        f"table Q")


SLOW_Q = Rule(Test("the table Q-hat is better (at least {margin:.0%} more runs reach a good path, "
                   "or about as many at least {sooner} trial sooner)",
                   lambda m, margin, sooner: _better(m["by"], AGENTS[0].label, AGENTS[3].label,
                                                     margin, sooner), **BETTER))


def a_network_q_is_slow_to_converge(by) -> dict:
    """4. The network Q-hat converges more slowly than the table."""
    table, netq = AGENTS[0].label, AGENTS[3].label
    return claim_by_rule(
        "A neural-network Q-hat is slow to converge compared with the table.",
        SLOW_Q, {"by": by},
        f"{table}: {100 * _share(by, table):.0f}% of runs reach a good path, median "
        f"{_said(_trials(by, table))} trials; {netq}: {100 * _share(by, netq):.0f}%, median "
        f"{_said(_trials(by, netq))} trials, best path {by[(netq, 'P=1')]['best path (median)']:.0f} "
        f"(P = 1)")


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=1, full=10)
    n_trials = args.trials if args.trials is not None else sized(args, quick=2, full=20)
    if runs < 1 or n_trials < 2:
        raise ValueError("--runs must be >= 1 and --trials >= 2")
    worlds = (("P=1", 1.0), (f"P={P_RANDOM:g}", P_RANDOM))
    # each (world, agent) draws from its own stream of the seed, so adding an agent or a
    # world changes no other one's numbers
    streams = spawn_streams(args.seed, tuple(f"{a.label}, {w}" for w, _ in worlds for a in AGENTS))
    results, rows, wall_s = {}, [], []
    for world_name, p in worlds:
        world = GridWorld(p=p)  # reward 1 at G, 0 otherwise (see the module text)
        for agent in AGENTS:
            rng = numpy_generator(streams[f"{agent.label}, {world_name}"])
            r = run_composition(agent, world, runs, n_trials, rng)
            wall_s.append(r.pop("wall_s"))
            results[f"{agent.label}, {world_name}"] = r
            rows.append(summary_row(agent.label, world_name, r))
    text = table_text(rows)
    print("\n" + table_text(rows, wall_s))
    by = {(r["agent"], r["world"]): r for r in rows}
    claims = [generalization_occurs(results),
              a_network_model_improves_on_the_table(rows, by),
              both_networks_solve_the_maze(by),
              a_network_q_is_slow_to_converge(by)]
    return {"series": {"rows": rows, "table_text": text,
                       "runs": {k: {kk: vv for kk, vv in v.items()} for k, v in results.items()}},
            "claims": claims,
            "timing": {"wall_s, all runs": {f"{r['agent']}, {r['world']}": w for r, w in zip(rows, wall_s)}},
            "config": {"runs": runs, "trials": n_trials, "budget_real_steps": BUDGET, "good_path": GOOD,
                       "world": "Fig. 2 maze, reward 1 at G, 0 otherwise",
                       "planning_per_trial": N_PLANNING, "max_steps_per_trial": MAX_STEPS,
                       "p_random": P_RANDOM, "agents": [vars(a) for a in AGENTS]}}


def plot(record, path):
    runs = record["series"]["runs"]
    fig, axes = subplots(1, 2, width=13.0, height=4.5)
    for j, world_name in enumerate(("P=1", f"P={P_RANDOM:g}")):
        ax = axes[0, j]
        for color, agent in zip(PALETTE, AGENTS):
            steps = np.asarray(runs[f"{agent.label}, {world_name}"]["steps"], dtype=float)
            trials = np.arange(1, steps.shape[1] + 1)
            lo, hi = np.percentile(steps, [25, 75], axis=0)
            band(ax, trials, np.median(steps, axis=0), lo, hi, agent.label, color)
        ax.axhline(OPTIMUM, color="0.3", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel("steps")
        ax.set_title(f"{world_name}: steps per trial (median, band 25-75%)")
        ax.legend(fontsize=6.5)
    fig.suptitle("Lookup tables against networks: the same loop, schedule, seeds and budget", fontsize=10)
    save(fig, path)


EXPERIMENT = Experiment(
    name="table_vs_network", report_figure="§6 (no figure)",
    title="Lookup tables against networks: the four compositions of model and Q-hat", run=run,
    plot=plot, add_arguments=add_arguments, minutes=2.8, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
