"""The lookup-table Dyna-Q of report §3 driving the continuous robot (the first
rung of "the same Dyna loop, scaled up").

The same agent as our Fig. 3 (lookup-table model and Q-hat, Boltzmann temperature 0.05,
gain 0.5, gamma 0.9, N = 50 hypothetical experiences per real step from visited states),
run once on the grid world and once on the pymunk robot through the discretizing wrapper
of ``dyna_robot/worlds/robot_grid.py``: the cell under the robot is the state, each
action a velocity command held until the robot reaches the next cell centre or is
blocked.

Report §6 names robotic tasks as future work; this is built here, so the claim's verdict
is "future work, built", with the measured numbers and their 95% intervals over runs, and
our check (the agent learns the robot as it learns the grid world) said in the evidence.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import FUTURE_WORK, Experiment, Progress, claim, main
from dyna_robot.stats.intervals import describe
from dyna_robot.stats.paired import independent_difference
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import all_of, below, sized_arg
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length
from dyna_robot.worlds.robot_grid import RobotGridWorld

GAMMA, BETA, TEMPERATURE, N = 0.9, 0.5, 0.05, 50


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per world (default 10; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 20; 3 with --quick)")


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=2, full=10, least=2)
    n_trials = sized_arg(args, "trials", quick=3, full=20, least=2)
    rng = np.random.default_rng(args.seed)
    optimum = shortest_path_length(dyna_maze())
    worlds = {"grid world": GridWorld(), "pymunk robot": RobotGridWorld(runs, seed=args.seed)}
    series = {}
    for name, world in worlds.items():
        model, learner = tabular_dyna_q(world, runs, policy=Boltzmann(TEMPERATURE),
                                        gain=ConstantGain(BETA), gamma=GAMMA, rng=rng,
                                        start="visited_state")
        result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N, rng=rng,
                            progress=Progress(f"robot_tabular_dyna {name}"))
        series[name] = {"steps": result["steps"]}
    robot = worlds["pymunk robot"]
    claims = [the_robot_is_learned_as_the_grid(series, robot, n_trials, optimum, args.seed)]
    series["pymunk robot"]["control_steps_per_run"] = robot.control_steps
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "gamma": GAMMA, "beta": BETA,
                       "temperature": TEMPERATURE, "n_hypothetical": N, "optimum": optimum}}


def plot(record, path):
    fig, axes = subplots(1, 1, width=6.4, height=4.0)
    ax = axes[0, 0]
    for color, (name, s) in zip(PALETTE, record["series"].items()):
        steps = np.asarray(s["steps"], dtype=float)
        trials = np.arange(1, steps.shape[1] + 1)
        lo, hi = np.percentile(steps, [25, 75], axis=0)
        band(ax, trials, np.median(steps, axis=0), lo, hi, name, color)
    ax.axhline(record["config"]["optimum"], color="0.3", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("steps (grid moves)")
    ax.set_title(f"Lookup-table Dyna-Q (N = {N}) on the grid and on the robot "
                 f"({record['config']['runs']} runs)", fontsize=9)
    ax.legend()
    save(fig, path)


# -- the claim: future work, built -----------------------------------------------------------
#
# report §6: "Model more complex problems, such as robotic tasks" -- never run in the
# report, so no verdict on it: FUTURE_WORK. Our check, on intervals over runs (the robot's
# last 5 trials' mean below 1.25x the grid world's mean and below 2x the optimum), is a
# Rule of ours whose outcome the evidence states.
# DEVIATION: the factors 1.25 and 2 are ours.
GRID, FACTOR = 1.25, 2


def the_robot_is_learned_as_the_grid(series, robot, n_trials, optimum, seed) -> dict:
    """(ours) The lookup-table agent learns the robot as it learns the grid world."""
    moves = series["pymunk robot"]["steps"].sum()
    k = min(5, n_trials)
    last = {name: v["steps"][:, -k:].mean(axis=1) for name, v in series.items()}
    m = {name: intervals.mean(v, seed, unit="steps (grid moves)") for name, v in last.items()}
    ratio = intervals.difference(independent_difference(
        last["pymunk robot"], GRID * last["grid world"], seed), unit="steps")
    m["robot - 1.25 x grid"] = ratio
    check = all_of(below("robot - 1.25 x grid", 0.0, "the robot's last trials average below "
                                                    f"{GRID}x the grid world's"),
                   below("pymunk robot", FACTOR * optimum, "below {threshold:g} steps"))
    outcome = {True: "holds", False: "does not hold", None: "undecided (an interval straddles)"}[
        check.holds(m)]
    first = {name: float(np.mean(v["steps"][:, 0])) for name, v in series.items()}
    return claim(
        "(ours) The lookup-table Dyna-Q agent learns the continuous robot, through the "
        "discretizing wrapper, as it learns the grid world (report §6's future work: "
        "\"robotic tasks\", built).",
        FUTURE_WORK,
        f"mean steps (grid moves) over the last {k} trials: robot {describe(m['pymunk robot'], 1)}, "
        f"grid world {describe(m['grid world'], 1)} (trial 1: robot {first['pymunk robot']:.0f}, "
        f"grid {first['grid world']:.0f}; optimum {optimum}); robot - {GRID} x grid "
        f"{describe(ratio, 1)}; our check ({check.text}) {outcome}; the robot took "
        f"{robot.control_steps.sum() / moves:.2f} control steps per grid move",
        measure=m["pymunk robot"])


EXPERIMENT = Experiment(
    name="robot_tabular_dyna", report_figure="§6 (robotic task)", group="robot",
    title="Lookup-table Dyna-Q on the pymunk robot through a discretizing wrapper", run=run,
    plot=plot, add_arguments=add_arguments, minutes=0.2, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
