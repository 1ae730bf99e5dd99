"""Report §4.3 "self correcting", made visible: where the network world model is wrong
after each trial.

For each (state, action) of the maze -- drawn as the four triangles of a cell, pointing
U, D, R, L -- the share of runs in which the network's answer (next state or reward)
differs from the real world's, after trials 1 to 5, for the report's network under both training schedules
(``dyna_robot/report/neural_dyna.py``).

Claim tested (report §4.3): "the world model has been corrected in the very locations
which are the most critical to the optimal behavior of the system." The critical
locations are taken to be the states on a shortest path from S to G (17 of the 46 free
states other than G);
the claim holds if the model's wrong answers there halve from trial 1 to trial 5 and fall
more than elsewhere (the base rates differ: fewer walls border the paths), partly if they
fall and by more than elsewhere; each comparison is a paired difference over runs with
its bootstrap 95% interval (inconclusive where it straddles 0).
The package's contrast network (trained to criterion), which the report never ran, runs
through this script's ``run`` in ``experiments/contrast_network.py``, outside `dyna-robot
reproduce`: no verdict here rests on it.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.report.neural_dyna import is_ours, REPORT_NETWORK, REPORT_NETWORK_S4, TRAINED_NETWORK, run_agent
from dyna_robot.infra.plotting import subplots
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule, sized_arg
from dyna_robot.worlds import GridWorld
from dyna_robot.worlds.maze import cell_distances

# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, REPORT_NETWORK_S4)
# the package's contrast network, which the report never ran, runs through this script's
# ``run`` in ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`)
CONTRAST_AGENTS = (TRAINED_NETWORK,)
N_TRIALS = 5


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per agent (default 100; 3 with --quick)")


def critical_states(world) -> np.ndarray:
    """Bool per state: on some shortest path from S to G."""
    maze = world.maze
    total = cell_distances(maze, maze.start) + cell_distances(maze, maze.goal)
    return (total == total[maze.goal]).ravel()


def run(args, agents=AGENTS) -> dict:
    runs = sized_arg(args, "runs", quick=3, full=100, least=1)
    world = GridWorld(p=1.0, bump_reward=-1.0)
    rng = np.random.default_rng(args.seed)
    states = world.nonterminal_states
    critical = critical_states(world)[states]
    series, claims = {}, []
    for agent in agents:
        result = run_agent(agent, world, runs, N_TRIALS, rng,
                           progress=Progress(f"sec_4_3 errors {agent.short}"))
        wrong = result["measures"]["wrong"][:, :, states, :]  # (trial, lane, state, action)
        share = wrong.mean(axis=1)  # over runs: (trial, state, action)
        on_path = wrong[:, :, critical].mean(axis=(2, 3))  # (trial, lane)
        off_path = wrong[:, :, ~critical].mean(axis=(2, 3))
        claims.append(the_model_is_corrected_where_it_matters(agent.label, on_path, off_path,
                                                              args.seed, is_ours(agent)))
        series[agent.label] = {"short": agent.short, "wrong_share": share,
                               "wrong_on_path": on_path.T, "wrong_off_path": off_path.T}
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": N_TRIALS, "critical_states": states[critical],
                       "agents": [vars(a) for a in agents]}}


def plot(record, path):
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Rectangle

    world = GridWorld(p=1.0, bump_reward=-1.0)
    n_rows, n_cols = world.maze.shape
    states = world.nonterminal_states
    critical = set(record["config"]["critical_states"])
    series = record["series"]
    fig, axes = subplots(len(series), N_TRIALS, width=14.0, height=2.3 * len(series) + 0.5)
    # the triangle of each action inside a unit cell centred on (col, row): U, D, R, L
    corners = {0: [(-.5, -.5), (.5, -.5)], 1: [(-.5, .5), (.5, .5)],
               2: [(.5, -.5), (.5, .5)], 3: [(-.5, -.5), (-.5, .5)]}
    for i, (label, entry) in enumerate(series.items()):
        share = np.asarray(entry["wrong_share"], dtype=float)
        for t in range(N_TRIALS):
            ax = axes[i, t]
            polys, values = [], []
            for k, s in enumerate(states):
                row, col = divmod(int(s), n_cols)
                for a in range(4):
                    (x1, y1), (x2, y2) = corners[a]
                    polys.append([(col, row), (col + x1, row + y1), (col + x2, row + y2)])
                    values.append(share[t, k, a])
            coll = PolyCollection(polys, array=np.asarray(values), cmap="Reds", clim=(0, 1),
                                  edgecolors="0.85", linewidths=0.3)
            ax.add_collection(coll)
            ax.imshow(np.where(world.maze.obstacles, 1.0, np.nan), cmap="Greys", vmin=0, vmax=1.3)
            for s in critical:
                row, col = divmod(int(s), n_cols)
                ax.add_patch(Rectangle((col - .5, row - .5), 1, 1, fill=False, ec="#1f77b4", lw=0.8))
            gr, gc = divmod(world.goal_state, n_cols)
            ax.text(gc, gr, "G", ha="center", va="center", weight="bold")
            ax.set_xlim(-.5, n_cols - .5)
            ax.set_ylim(n_rows - .5, -.5)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            ax.set_title(f"{entry['short']}\nafter trial {t + 1}", fontsize=8)
    fig.subplots_adjust(left=0.02, right=0.86, top=0.82, bottom=0.03, wspace=0.06, hspace=0.35)
    fig.colorbar(coll, ax=axes.ravel().tolist(), shrink=0.8, label="share of runs with a wrong answer")
    runs = record["config"]["runs"]
    fig.suptitle(f"§4.3: where the network world model is wrong (each cell: triangles U/D/R/L; "
                 f"blue frame: on a shortest path; {runs} runs)", fontsize=10)
    fig.savefig(path, metadata={"Software": None})  # no tight_layout: the colorbar spans rows
    plt.close(fig)


# -- the claim and its rule -----------------------------------------------------------------

# report §4.3: "The next time the robot enters the planning phase, the world model has
# been corrected in the very locations which are the most critical to the optimal
# behavior of the system." -- per run, the share of wrong answers on the shortest-path
# states after trial 1 and after trial 5, and the same elsewhere; every comparison is a
# paired difference over runs with its bootstrap 95% interval. Two parts: corrected
# there (the share falls, to half: reproduced) and more than elsewhere (the base rates
# differ: fewer walls border the paths).
# DEVIATION: "corrected" as "halved by trial 5" for reproduced is ours (the report gives
# no number); a fall beyond noise that is larger than elsewhere's is partly.
CORRECTED = Rule(
    reproduced=all_of(below("halved", 0.0, "on the shortest paths the trial-5 share is below "
                            "half the trial-1 share (paired difference below {threshold})"),
                      above("more", 0.0, "it falls more than elsewhere (paired difference of "
                            "the falls above {threshold})")),
    partly=all_of(above("falls", 0.0, "it falls on the shortest paths (paired difference "
                        "above {threshold})"),
                  above("more", 0.0, "more than elsewhere")))


def the_model_is_corrected_where_it_matters(label, on_path, off_path, seed, ours=False) -> dict:
    """The model is corrected where it matters for the optimal path. ``on_path``,
    ``off_path``: (trials, runs) shares of wrong answers."""
    fall_on, fall_off = on_path[0] - on_path[-1], off_path[0] - off_path[-1]
    measured = {
        "more": intervals.difference(paired_difference(fall_on, fall_off, seed),
                                     unit="share of pairs"),
        "falls": intervals.difference(paired_difference(on_path[0], on_path[-1], seed),
                                      unit="share of pairs"),
        "halved": intervals.difference(paired_difference(on_path[-1], 0.5 * on_path[0], seed),
                                       unit="share of pairs")}
    mean_on, mean_off = on_path.mean(axis=1), off_path.mean(axis=1)
    return claim_by_rule(
        f"{'(ours) ' * ours}{label}: the model is corrected where it matters for the optimal path.",
        CORRECTED, measured,
        "mean share of wrong answers on shortest-path states / elsewhere after trials 1-5: "
        + ", ".join(f"{100 * a:.1f}% / {100 * b:.1f}%" for a, b in zip(mean_on, mean_off))
        + f"; fall on the paths {intervals.describe(measured['falls'], 3)}, fall there minus "
          f"fall elsewhere {intervals.describe(measured['more'], 3)}, trial 5 minus half of "
          f"trial 1 on the paths {intervals.describe(measured['halved'], 3)}",
        measure="more", role="ours" if ours else None)


EXPERIMENT = Experiment(
    name="sec_4_3_model_errors", report_figure="§4.3 (no figure)",
    title="Where the network world model is wrong after each trial", run=run, plot=plot,
    add_arguments=add_arguments, minutes=1.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
