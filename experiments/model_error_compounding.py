"""How the learned world model's error grows with the prediction horizon, where it is
wrong, and whether the ensemble knows (the background notes: "errors compound",
"contacts are where a smooth model is wrong", ensembles as an uncertainty signal).

The ensembles are those ``mbpo_robot``'s MBPO runs end with, one per seed (5, under
the robot evaluation protocol, ``robot.evaluation_protocol.ROBOT_PROTOCOL``; a run is continued or made first
if its checkpoint is not here). For each, held-out real trajectories are then recorded
in a fresh world (other seeds) with uniformly random actions from random start cells,
like the robot's first 500 steps (the trained policy reaches G in about 40 steps, too
soon for a 50-step horizon); the measures pool every model's segments. From points
along them, every elite predicts open loop: it is given the real actions and its own
previous prediction, never the real state again, for k = 1 .. 50 steps. Error: distance
(cells) between the elites' mean predicted position and the real one. Disagreement: the
spread (standard deviation, cells) of the elites' predicted positions. A state is *near
a wall* when the robot's rim is within 0.1 cells of a wall or an obstacle (it touches it
or is about to).

Claims tested:
1. model errors compound: the open-loop error grows with k, far beyond the one-step error;
2. contacts are where a smooth model is wrong: the one-step error is larger near walls;
3. disagreement predicts error: the two are rank-correlated.
"""

from __future__ import annotations

import numpy as np
import torch

from dyna_robot.report.evaluation import spearman
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized, sized_arg
from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.mbpo.run import QUICK, load_run
from dyna_robot.infra.robot_runs import runs_dir, seeds_of
from dyna_robot.worlds.maze import wall_distance
from dyna_robot.robot.evaluation_protocol import SEEDS, protocol_settings
from dyna_robot.seeding import integer_seeds, numpy_generator, spawn_streams
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.worlds.robot import RADIUS

HORIZON = 50
NEAR = 0.1  # cells between the robot's rim and a wall for "near a wall"


def add_arguments(parser):
    parser.add_argument("--steps", type=int, default=None,
                        help="real steps of the MBPO run that trains the model (default 6000)")
    parser.add_argument("--trajectories", type=int, default=None,
                        help="held-out real trajectories per model (default 40; 4 with --quick)")
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"mbpo_robot's MBPO runs whose models are measured (default {SEEDS}; "
                             "1 with --quick)")


def masked_mean(values: np.ndarray, where: np.ndarray) -> float:
    """The mean of the finite ``values`` where ``where`` holds; NaN where there are none (a
    short --quick run may have no step near, or away from, a wall at some k)."""
    chosen = values[where & np.isfinite(values)]
    return float(chosen.mean()) if len(chosen) else float("nan")


def record_trajectories(config, n: int, length: int, seed: int):
    """Real (obs, action) sequences with uniformly random actions, from streams of their
    own (independent of the training run's and of every other seed's)."""
    env = config.make_env()
    streams = spawn_streams(seed, ("actions", "worlds"))
    rng = numpy_generator(streams["actions"])
    obs_all, act_all = [], []
    for episode_seed in integer_seeds(streams["worlds"], n):
        obs, _ = env.reset(seed=episode_seed)
        observations, actions = [obs], []
        for _ in range(length):
            a = rng.uniform(-1.0, 1.0, 2)
            obs, _, terminated, _, _ = env.step(a)
            actions.append(a)
            observations.append(obs)
            if terminated:
                break
        obs_all.append(np.array(observations))
        act_all.append(np.array(actions))
    return obs_all, act_all


def open_loop(model, obs: np.ndarray, actions: np.ndarray, starts, horizon: int):
    """Each elite's own open-loop predictions from ``obs[t0]`` with the real actions:
    (len(starts), horizon, elites, obs_dim); NaN past the trajectory's end."""
    ens = model.ensemble
    out = np.full((len(starts), horizon, ens.n_elites, obs.shape[1]), np.nan)
    for i, t0 in enumerate(starts):
        steps = min(horizon, len(actions) - t0)
        state = torch.as_tensor(obs[t0], dtype=torch.float32).expand(ens.n_elites, 1, -1).clone()
        for k in range(steps):
            a = torch.as_tensor(actions[t0 + k], dtype=torch.float32).expand(ens.n_elites, 1, -1)
            state, _ = ens.mean_step(state, a)
            out[i, k] = state[:, 0].numpy()
    return out


def open_loop_errors(model, trajectories, maze, horizon: int):
    """From every 5th step of each held-out trajectory: the open-loop position error (cells),
    the elites' disagreement (cells) and whether a wall was touched so far, each
    (segments, horizon), NaN (False) past the trajectory's end."""
    scale = np.array([maze.shape[1], maze.shape[0]])  # observation position -> cells
    errors, spreads, near = [], [], []
    for obs, actions in zip(*trajectories):
        starts = list(range(0, max(len(actions) - 1, 1), 5))
        pred = open_loop(model, obs, actions, starts, horizon)
        for i, t0 in enumerate(starts):
            real = obs[t0 + 1:t0 + 1 + horizon, :2] * scale
            k = len(real)
            p = pred[i, :k, :, :2] * scale  # (k, elites, 2)
            err = np.full(horizon, np.nan)
            err[:k] = np.linalg.norm(p.mean(axis=1) - real, axis=1)
            spread = np.full(horizon, np.nan)
            spread[:k] = p.std(axis=1).mean(axis=1)
            dist = wall_distance(maze, real[:, 0], real[:, 1]) - RADIUS
            close = np.zeros(horizon, dtype=bool)
            close[:k] = np.maximum.accumulate(dist < NEAR)  # touched a wall on the way so far
            errors.append(err), spreads.append(spread), near.append(close)
    return np.array(errors), np.array(spreads), np.array(near)


def run(args) -> dict:
    base = sized(args, quick=dict(QUICK), full={})
    steps = args.steps if args.steps is not None else base.get("total_steps", 6000)
    n_traj = sized_arg(args, "trajectories", quick=4, full=40)
    # mbpo_robot's MBPO settings, the protocol's included, so its runs are these runs
    config = MBPOConfig(**{**base, **protocol_settings(args.quick), "total_steps": steps})
    seeds = seeds_of(args, full=SEEDS)  # mbpo_robot's MBPO seeds
    horizon = sized(args, quick=10, full=HORIZON)
    maze = config.make_env().world.maze
    measured = []
    for seed in seeds:
        # mbpo_robot's run of this seed, in this experiment's output folder: resumed (or
        # returned at once, when finished) from its checkpoint
        run_dir = runs_dir(args) / "mbpo_robot" / f"mbpo-seed{seed}"
        train(config, seed, run_dir, resume=True, progress=not args.quick, label="MBPO")
        _, model = load_run(run_dir, config, seed)
        trajectories = record_trajectories(config, n_traj, 2 * horizon, seed)
        measured.append(open_loop_errors(model, trajectories, maze, horizon))
    # every model's segments together: the claims are about the ensemble MBPO learns, not one run's
    errors, spreads, near = (np.concatenate(parts) for parts in zip(*measured))
    mean_err = np.nanmean(errors, axis=0)
    err_near = np.array([masked_mean(errors[:, j], near[:, j]) for j in range(horizon)])
    err_away = np.array([masked_mean(errors[:, j], ~near[:, j]) for j in range(horizon)])
    first = np.isfinite(errors[:, 0]) & np.isfinite(spreads[:, 0])
    claims = [model_errors_compound(mean_err, horizon),
              contacts_are_where_the_model_is_wrong(err_near, err_away, near, first),
              disagreement_predicts_error(errors, spreads)]
    series = {"k": np.arange(1, horizon + 1), "error": mean_err,
              "disagreement": np.nanmean(spreads, axis=0), "error_near": err_near,
              "error_away": err_away,
              "error_quartiles": np.nanpercentile(errors, [25, 75], axis=0),
              "one_step": {"error": errors[first, 0], "disagreement": spreads[first, 0],
                           "near": near[first, 0]}}
    return {"series": series, "claims": claims,
            "config": {"mbpo": config.to_dict(), "seeds": seeds, "eval_episodes": config.eval_episodes,
                       "start": config.start, "eval_starts": config.eval_starts,
                       "trajectories": n_traj, "horizon": horizon,
                       "near_cells": NEAR, "segments": int(len(errors)),
                       "run_dirs": [f"runs/mbpo_robot/mbpo-seed{seed}" for seed in seeds]}}


def plot(record, path):
    s = record["series"]
    fig, axes = subplots(1, 3, width=14.0, height=4.0)
    ax = axes[0, 0]
    k = np.asarray(s["k"])
    q = np.asarray(s["error_quartiles"], dtype=float)
    band(ax, k, np.asarray(s["error"], dtype=float), q[0], q[1], "open-loop error (band: 25-75%)", PALETTE[0])
    ax.plot(k, np.asarray(s["disagreement"], dtype=float), color=PALETTE[1], lw=1.6,
            label="ensemble disagreement")
    ax.set_yscale("log")
    ax.set_xlabel("prediction horizon k (steps)")
    ax.set_ylabel("cells")
    ax.legend()
    ax.set_title("Errors compound", fontsize=9)
    ax = axes[0, 1]
    ax.plot(k, np.asarray(s["error_near"], dtype=float), color=PALETTE[2], lw=1.6, label="touched a wall on the way")
    ax.plot(k, np.asarray(s["error_away"], dtype=float), color=PALETTE[3], lw=1.6, label="no wall so far")
    ax.set_yscale("log")
    ax.set_xlabel("prediction horizon k (steps)")
    ax.set_ylabel("mean position error (cells)")
    ax.legend()
    ax.set_title("Near walls and away from them", fontsize=9)
    ax = axes[0, 2]
    one = s["one_step"]
    near = np.asarray(one["near"], dtype=bool)
    d, e = np.asarray(one["disagreement"], dtype=float), np.asarray(one["error"], dtype=float)
    ax.scatter(d[~near], e[~near], s=8, color=PALETTE[3], alpha=0.6, label="away from walls")
    ax.scatter(d[near], e[near], s=8, color=PALETTE[2], alpha=0.8, label="near a wall")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("disagreement (cells)")
    ax.set_ylabel("one-step error (cells)")
    ax.legend()
    ax.set_title("Does disagreement predict error? (k = 1)", fontsize=9)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------

ERRORS_COMPOUND = Rule(
    reproduced=Test("the rank trend is > {trend} and the last k's error is > {growth}x k = 1's",
                    lambda m, trend, growth: m["trend"] > trend and m["growth"] > growth,
                    trend=0.9, growth=5),
    partly=Test("the last k's error is > {growth}x k = 1's", lambda m, growth: m["growth"] > growth, growth=1))


def model_errors_compound(mean_err, horizon) -> dict:
    """1. Model errors compound."""
    growth = mean_err[-1] / mean_err[0]
    trend = spearman(np.arange(1, horizon + 1), mean_err)
    return claim_by_rule(
        "Model errors compound: the open-loop prediction error grows with the horizon k, "
        "far beyond the one-step error.",
        ERRORS_COMPOUND, {"trend": trend, "growth": growth},
        f"mean position error {mean_err[0]:.3f} cells at k = 1, {mean_err[min(4, horizon - 1)]:.3f} at "
        f"k = 5, {mean_err[-1]:.3f} at k = {horizon} ({growth:.0f}x); Spearman of error against k "
        f"{trend:+.2f}")


WORSE_NEAR_WALLS = Rule(
    reproduced=Test("the ratio near / away is > {ratio}", lambda m, ratio: m["ratio"] > ratio, ratio=1.5),
    partly=Test("> {ratio}", lambda m, ratio: m["ratio"] > ratio, ratio=1))


def contacts_are_where_the_model_is_wrong(err_near, err_away, near, first) -> dict:
    """2. Contacts are where a smooth model is wrong."""
    one_near, one_away = float(err_near[0]), float(err_away[0])
    contact_ratio = one_near / one_away if one_away > 0 else np.inf
    return claim_by_rule(
        "Contacts are where a smooth model is wrong: the one-step error is larger near "
        "walls than away from them.",
        WORSE_NEAR_WALLS, {"ratio": contact_ratio},
        f"one-step error near walls {one_near:.4f} cells ({int(near[:, 0].sum())} cases), away "
        f"{one_away:.4f} ({int((~near[:, 0] & first).sum())}): ratio {contact_ratio:.1f}")


DISAGREEMENT_PREDICTS_ERROR = Rule(
    reproduced=Test("Spearman > {overall} overall and > {one_step} at k = 1",
                    lambda m, overall, one_step: m["overall"] > overall and m["one_step"] > one_step,
                    overall=0.5, one_step=0.3),
    partly=Test("> {overall} overall", lambda m, overall: m["overall"] > overall, overall=0.2))


def disagreement_predicts_error(errors, spreads) -> dict:
    """3. Disagreement predicts error."""
    ok = np.isfinite(errors) & np.isfinite(spreads)
    rho_all = spearman(spreads[ok], errors[ok])
    first = ok[:, 0]
    rho_1 = spearman(spreads[first, 0], errors[first, 0])
    return claim_by_rule(
        "The ensemble's disagreement predicts its error.",
        DISAGREEMENT_PREDICTS_ERROR, {"overall": rho_all, "one_step": rho_1},
        f"Spearman of disagreement against error over all (start, k): {rho_all:+.2f}; at k = 1 "
        f"alone: {rho_1:+.2f}")


EXPERIMENT = Experiment(
    name="model_error_compounding", report_figure="— (MBPO)", group="robot",
    title="The ensemble's open-loop error against the horizon, near walls and away, and its disagreement",
    run=run, plot=plot, add_arguments=add_arguments, minutes=12,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
