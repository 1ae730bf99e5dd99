"""The lookup-table Dyna-Q of report §3 driving the continuous robot (issue 6: the first
rung of "the same Dyna loop, scaled up").

The same agent as our Fig. 3 (lookup-table model and Q-hat, Boltzmann temperature 0.05,
gain 0.5, gamma 0.9, N = 50 hypothetical experiences per real step from visited states),
run once on the grid world and once on the pymunk robot through the discretizing wrapper
of ``dyna_robot/worlds/robot_grid.py``: the cell under the robot is the state, each
action a velocity command held until the robot reaches the next cell centre or is
blocked.

Claim tested (ours, not the report's): the lookup-table agent learns the robot as it
learns the grid world.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length
from dyna_robot.worlds.robot_grid import RobotGridWorld

GAMMA, BETA, TEMPERATURE, N = 0.9, 0.5, 0.05, 50


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per world (default 10; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 20; 3 with --quick)")


# -- the claim and its rule -----------------------------------------------------------------

LEARNS_THE_ROBOT = Rule(
    reproduced=Test("the robot's last trials are within {grid}x the grid's and {factor}x the optimum",
                    lambda m, grid, factor: m["last_robot"] <= grid * m["last_grid"]
                    and m["last_robot"] <= factor * m["optimum"], grid=1.25, factor=2),
    partly=Test("it improved on trial 1", lambda m: m["last_robot"] < m["first_robot"]))


def the_robot_is_learned_as_the_grid(series, robot, n_trials, optimum) -> dict:
    """(ours) The lookup-table agent learns the robot as it learns the grid world."""
    moves = series["pymunk robot"]["steps"].sum()
    last = {k: float(np.median(v["steps"][:, -min(5, n_trials):])) for k, v in series.items()}
    first = {k: float(np.median(v["steps"][:, 0])) for k, v in series.items()}
    return claim_by_rule(
        "The lookup-table Dyna-Q agent learns the continuous robot, through the discretizing "
        "wrapper, as it learns the grid world.",
        LEARNS_THE_ROBOT, {"last_robot": last["pymunk robot"], "last_grid": last["grid world"],
                           "first_robot": first["pymunk robot"], "optimum": optimum},
        f"median steps (grid moves) in trial 1 / the last 5 trials: robot {first['pymunk robot']:.0f} / "
        f"{last['pymunk robot']:.1f}, grid world {first['grid world']:.0f} / {last['grid world']:.1f} "
        f"(optimum {optimum}); the robot took {robot.control_steps.sum() / moves:.2f} control steps "
        f"per grid move")


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=2, full=10)
    n_trials = args.trials if args.trials is not None else sized(args, quick=3, full=20)
    if runs < 1 or n_trials < 2:
        raise ValueError("--runs must be >= 1 and --trials >= 2")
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
    claims = [the_robot_is_learned_as_the_grid(series, robot, n_trials, optimum)]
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


EXPERIMENT = Experiment(
    name="robot_tabular_dyna", report_figure="§6 (robotic task)", group="robot",
    title="Lookup-table Dyna-Q on the pymunk robot through a discretizing wrapper", run=run,
    plot=plot, add_arguments=add_arguments, minutes=0.2, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
