"""Why the value bootstrap does not help CEM-MPC on the robot (ours; a diagnosis of
``mpc_horizon``'s second half).

``mpc_horizon`` scores a plan by the discounted sum of its k predicted rewards plus
gamma^k V(s_k), with V learned by TD(0) from the real transitions. On the robot the
reward is the dense potential-based shaping: phi(s') - phi(s) per step, phi = minus the
maze distance d to G (``worlds.robot``; ``shaping_gamma`` = 1), plus the goal's reward and
the bumps. Over k steps the shaping telescopes, so the plain sum is about
d(s_0) - d(s_k): it pulls a plan towards G with weight 1 per cell of d(s_k). The return
still to come from s_k is that shaping too, about d(s_k) + 1, so the value of a state
*rises* with its distance to G, and gamma^k V(s_k) adds about +gamma^k d(s_k) back: the
bootstrapped score's pull towards G is only 1 - gamma^k b per cell, b the slope of V
against d (0.05 at k = 5 and 0.10 at k = 10 for the true b of about 1), so the search
ranks its candidates by a small remainder of the shaping plus V's errors.

This experiment measures b. It makes ``mpc_horizon``'s runs of k = 5 and k = 10 with V
again, its settings and 5 seeds, in a run folder of its own (``mpc_horizon`` keeps only
its records; a run whose checkpoint is here returns at once), checks each against
``mpc_horizon``'s record (the same evaluations), and, on every state of each run's real
buffer (all 2000 real steps), compares V(s) with the maze distance d(s) of the shaping
(the same smooth distance field): the least-squares slope b of V on d and their rank
correlation.

Claim tested (ours, a hypothesis written before the measurement): the bootstrap cancels
the shaping's pull: V rises with the distance to G (b > 0 beyond seed noise at every
horizon measured), so gamma^k V(s_k) takes back part of what the k predicted rewards gain
by ending nearer G.
"""

from __future__ import annotations

import numpy as np
import torch

import json

from dyna_robot.infra.experiment import Experiment, main, output_dir
from dyna_robot.stats.paired import describe, paired_difference
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.mpc_horizons import horizon_configs
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.mpc.run import build, train
from dyna_robot.report.evaluation import spearman
from dyna_robot.robot.driver import load_parts
from dyna_robot.infra.robot_runs import run_dir_of, seeds_of
from dyna_robot.robot.evaluation_protocol import SEEDS
from dyna_robot.robot.simulators import placer_for

HORIZONS = (5, 10)  # the shortest horizon above 1 (the claim's) and the best plain one
SCATTER_POINTS = 400  # states per run drawn in the figure (every state is measured)


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"mpc_horizon's seeds whose runs are measured (default {SEEDS}; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None,
                        help="real steps of each run (default mpc_horizon's: 2000)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")


def maze_distance(config, states: np.ndarray) -> np.ndarray:
    """The shaping's maze distance to G (cells; minus its potential) of each state: the
    robot put there in a world of ``config`` (``RobotMaze.potential``)."""
    env = config.make_env()
    env.reset(seed=0)  # the distance field is fixed; the seed only readies the world
    place, world = placer_for(env), env.unwrapped.world
    distance = np.empty(len(states))
    for i, s in enumerate(states):
        place(env, s)
        distance[i] = -world.potential()
    return distance


def train_as_swept(config, seed: int, run_dir, **kwargs) -> dict:
    """``mpc.run.train`` with --resume, on one torch thread, as ``mpc_horizon``'s sweep
    workers make its runs (``threads_per_run`` = 1), so a run is made here as it was there."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return train(config, seed, run_dir, resume=True, **kwargs)
    finally:
        torch.set_num_threads(threads)


def committed_horizon_runs(args, seeds) -> dict:
    """``mpc_horizon``'s evaluation curves per setting, from its JSON in this output folder
    ({} where there is none, or it ran other seeds)."""
    path = output_dir(args) / "mpc_horizon.json"
    if not path.exists():
        return {}
    record = json.loads(path.read_text())
    if record["config"]["seeds"][:len(seeds)] != list(seeds):
        return {}
    return {label: s["runs"] for label, s in record["series"].items()}


def same_evaluations(rows: list[dict], horizon_runs: list[dict] | None, i: int) -> bool | None:
    """Whether a run made here evaluated at the same steps with the same success as
    ``mpc_horizon``'s run i of its setting (None: that record is not here)."""
    if horizon_runs is None or i >= len(horizon_runs):
        return None
    theirs = horizon_runs[i]
    return ([r["step"] for r in rows] == list(theirs["step"])
            and np.allclose([r["eval_success"] for r in rows], theirs["eval_success"]))


def value_against_distance(learner, config) -> dict:
    """V(s) and d(s) on every state of the learner's real buffer; the slope of V on d and
    their rank correlation."""
    states = learner.real.obs[:len(learner.real)].astype(np.float64)
    with torch.no_grad():
        values = learner.value(torch.as_tensor(states, dtype=torch.float32,
                                               device=learner.device)).cpu().numpy().astype(np.float64)
    distance = maze_distance(config, states)
    slope, intercept = np.polyfit(distance, values, 1)
    # what of V the distance does not explain: to the planner, variation of V(s_k)
    # between candidates that ends no nearer G
    residual = values - (intercept + slope * distance)
    return {"slope": float(slope), "intercept": float(intercept), "residual_std": float(residual.std()),
            "spearman": spearman(values, distance), "states": len(states),
            "value": values, "distance": distance}


def run(args) -> dict:
    seeds = seeds_of(args, full=SEEDS)
    _, configs = horizon_configs(args)  # mpc_horizon's runs, to the setting
    horizons = sized(args, quick=(5,), full=HORIZONS)
    series, slopes = {}, {}
    horizon_runs = committed_horizon_runs(args, seeds)
    top_speed = next(iter(configs.values())).make_env().unwrapped.world.top_speed  # cells per step
    for k in horizons:
        label = f"k = {k}, V"
        config, runs = configs[label], []
        for seed in seeds:
            run_dir = run_dir_of(args, "mpc_value_error", label, seed)
            # mpc_horizon's run of this seed, made again (returned at once when its
            # checkpoint is here at the end): the same settings, so the same run
            rows = train_as_swept(config, seed, run_dir, progress=not args.quick, label=label)["rows"]
            learner = load_parts(run_dir, config, seed, build).learner
            runs.append({**value_against_distance(learner, config),
                         "same_as_mpc_horizon": same_evaluations(rows, horizon_runs.get(label), seeds.index(seed))})
        slopes[k] = [r["slope"] for r in runs]
        keep = [np.linspace(0, r["states"] - 1, min(SCATTER_POINTS, r["states"])).astype(int) for r in runs]
        series[label] = {"same_as_mpc_horizon": [r["same_as_mpc_horizon"] for r in runs],
                         "slope": slopes[k], "intercept": [r["intercept"] for r in runs],
                         "spearman": [r["spearman"] for r in runs],
                         "residual_std": [r["residual_std"] for r in runs],
                         # the most k steps can gain on the shaping: k moves at top speed
                         "most_shaping_gain": k * top_speed, "states": [r["states"] for r in runs],
                         "pull_left": [1 - config.gamma ** k * b for b in slopes[k]],
                         "scatter": [{"distance": r["distance"][i], "value": r["value"][i]}
                                     for r, i in zip(runs, keep)]}
    gamma = next(iter(configs.values())).gamma
    claims = [the_bootstrap_cancels_the_shaping(slopes, gamma, args.seed)]
    return {"series": series, "claims": claims,
            "config": {"horizons": list(horizons), "seeds": seeds, "gamma": gamma,
                       "eval_episodes": configs[f"k = {horizons[0]}, V"].eval_episodes,
                       "runs": {f"k = {k}, V": [f"runs/mpc_value_error/"
                                                f"{run_dir_of(args, 'mpc_value_error', f'k = {k}, V', s).name}"
                                                for s in seeds] for k in horizons},
                       "agents": {f"k = {k}, V": configs[f"k = {k}, V"].to_dict() for k in horizons}}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    ax = axes[0, 0]
    for color, (label, s) in zip(PALETTE, record["series"].items()):
        for i, (points, b, c) in enumerate(zip(s["scatter"], s["slope"], s["intercept"])):
            d, v = np.asarray(points["distance"], dtype=float), np.asarray(points["value"], dtype=float)
            ax.scatter(d, v, s=3, alpha=0.25, color=color, label=f"{label} (a dot: a real state)" if i == 0 else None)
            grid = np.array([d.min(), d.max()])
            ax.plot(grid, c + b * grid, color=color, lw=1.0)
    ax.set_xlabel("maze distance to G, d(s) (cells)")
    ax.set_ylabel("V(s), the bootstrap's value")
    ax.set_title("V against the distance, every seed (lines: least squares)", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for j, (color, (label, s)) in enumerate(zip(PALETTE, record["series"].items())):
        pull = np.asarray(s["pull_left"], dtype=float)
        ax.scatter(np.full(len(pull), j) + np.linspace(-0.1, 0.1, len(pull)), pull, color=color, zorder=3)
        ax.hlines(np.median(pull), j - 0.2, j + 0.2, color=color)
    ax.axhline(1.0, color="0.5", ls="--", lw=1, label="the plain sum's pull (1 per cell)")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xticks(range(len(record["series"])), list(record["series"]))
    ax.set_ylabel("pull towards G left, 1 - gamma^k b (per cell)")
    ax.set_title("What the bootstrap leaves of the shaping (a dot: a seed)", fontsize=9)
    ax.legend(fontsize=8)
    save(fig, path)


# "Beyond seed noise" as in every claim of the project: a majority of seeds and a
# bootstrap interval of the mean over seeds that excludes 0 (``stats.paired``, the slopes
# against 0).
BOOTSTRAP_CANCELS_SHAPING = Rule(
    reproduced=Test("V rises with the distance to G beyond seed noise at every horizon measured",
                    lambda m: m["single"] is False and all(m["rises"].values())),
    partly=Test("at some horizons", lambda m: m["single"] is False and any(m["rises"].values())),
    untestable=Test("a single seed (no interval over seeds)", lambda m: m["single"]))


def the_bootstrap_cancels_the_shaping(slopes: dict, gamma: float, seed: int) -> dict:
    """``slopes``: {k: slope of V on d per seed}."""
    single = any(len(v) < 2 for v in slopes.values())
    rises, parts = {}, []
    for k, b in slopes.items():
        b = np.asarray(b, dtype=float)
        pull = 1 - gamma ** k * b  # the bootstrapped score's pull towards G, per cell
        parts.append(f"k = {k}: slope of V on d per seed {', '.join(f'{x:+.2f}' for x in b)}; "
                     f"the pull towards G left, 1 - gamma^k b: {', '.join(f'{x:.2f}' for x in pull)}")
        if not single:
            diff = paired_difference(b, np.zeros_like(b), seed)
            rises[k] = diff["higher"] > 0.5 and diff["ci"][0] > 0
            parts[-1] += f"; the slope against 0: {describe(diff)}"
    return claim_by_rule(
        "(ours) The value bootstrap cancels the shaping's pull: V rises with the maze distance "
        "to G, so gamma^k V(s_k) takes back part of what the predicted rewards gain by ending nearer G.",
        BOOTSTRAP_CANCELS_SHAPING, {"single": single, "rises": rises}, "; ".join(parts))


EXPERIMENT = Experiment(
    name="mpc_value_error", report_figure="— (MPC)", group="robot",
    title="Why the value bootstrap does not help CEM-MPC: V against the shaping's distance",
    run=run, plot=plot, add_arguments=add_arguments, minutes=25, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
