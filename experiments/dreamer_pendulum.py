"""Dreamer from state on Pendulum-v1, beside SAC: a check on a task with a known answer.

Before Dreamer's results on the robot can be read as findings, the implementation must
do what Dreamer is known to do where the answer is known. ``Pendulum-v1`` through the
public ``env_id`` API for Gymnasium tasks: 200-step episodes, returns from about -1600 to about
-150, solved above -200. The budget, evaluation and threshold are ``mbpo_benchmarks``'s
(6000 real steps, 5 evaluation episodes about every 500 steps, Gymnasium's random
starts), so SAC's curves are read from its committed JSON beside Dreamer's.

Dreamer here runs DreamerV3's behaviour settings (``dreamer.config.V3_BEHAVIOUR``: actor
and critic step sizes 3e-5, the critic bootstrapping itself with the slow critic as its
regulariser) and return normalisation, with this package's CPU-sized networks; the
DreamerV3 paper's proprioceptive control results are the reference for what a working
implementation reaches.

Claim tested (the known-answer check): Dreamer from state reaches an evaluation return of
-200 within the budget in which SAC (G = 1) does, in as large a share of seeds.
"""

from __future__ import annotations

import json

import numpy as np

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.config import V3_BEHAVIOUR
from dyna_robot.dreamer.run import QUICK
from dyna_robot.infra.experiment import FIGURES_DIR, Experiment, main
from dyna_robot.infra.benchmark_tasks import EVAL_EPISODES, TASKS, steps_to_threshold as benchmark_steps
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.infra.sweep import add_sweep_arguments
from dyna_robot.analysis.curves import TIMING_KEYS, columns, rows_of, timing_of
from dyna_robot.infra.run_curves import band_over_seeds
from dyna_robot.infra.robot_runs import run_agents, seeds_of

TASK = "Pendulum-v1"
THRESHOLD = TASKS[TASK]["threshold"]
# mbpo_benchmarks' own task settings and evaluation, so that the curves compare step for step
TASK_SETTINGS = {"env_id": TASK, "eval_episodes": EVAL_EPISODES,
                 **{k: v for k, v in TASKS[TASK].items() if k != "threshold"}}
SEEDS = 3
LABEL = "Dreamer (V3 behaviour), state"
REFERENCE = ("SAC, G = 1", "SB3 SAC, G = 1", "MBPO")
KEYS = ("step", "updates", "eval_return", "train_return", "model_loss", "reward_loss",
        "critic_loss", "imagined_return", "return_scale", "entropy")


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"seeds (default {SEEDS}; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None,
                        help=f"real steps per run (default {TASK_SETTINGS['total_steps']}, SAC's budget)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def agent(args) -> DreamerConfig:
    quick = {k: v for k, v in QUICK.items() if k not in ("max_episode_steps", "eval_episodes")}
    settings = {**TASK_SETTINGS, **V3_BEHAVIOUR, "device": args.device,
                **sized(args, quick={**quick, "eval_every": 100, "total_steps": 400}, full={})}
    if args.steps is not None:
        settings["total_steps"] = args.steps
    return DreamerConfig(**settings)


def sac_reference() -> dict:
    """SAC's, SB3's and MBPO's Pendulum curves from ``mbpo_benchmarks``'s committed JSON
    (empty if it was not run): the same task, budget and evaluation."""
    path = FIGURES_DIR / "mbpo_benchmarks.json"
    if not path.exists():
        return {}
    series = json.loads(path.read_text())["series"].get(TASK, {})
    return {label: {"seeds": s["seeds"],
                    "runs": [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in s["runs"]]}
            for label, s in series.items() if label in REFERENCE}


def run(args) -> dict:
    config = agent(args)
    seeds = seeds_of(args, full=SEEDS)
    rows = run_agents("dreamer_pendulum", {LABEL: config}, seeds, args, args.quick)
    runs = columns(rows[LABEL], KEYS)
    reference = sac_reference()
    claims = [dreamer_solves_pendulum(runs, reference, config.total_steps)]
    return {"series": {"dreamer": {LABEL: {"seeds": seeds, "runs": runs}}, "reference": reference},
            "claims": claims, "timing": timing_of(rows),
            "config": {"agents": {LABEL: config.to_dict()}, "seeds": seeds, "task": TASK,
                       "threshold": THRESHOLD, "v3_behaviour": dict(V3_BEHAVIOUR),
                       "runs_dir": "runs/dreamer_pendulum"}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    axes = axes[0]
    dreamer, reference = record["series"]["dreamer"], record["series"]["reference"]
    colors = dict(zip(list(dreamer) + list(reference), PALETTE))
    for label, s in {**dreamer, **reference}.items():
        band_over_seeds(axes[0], s["runs"], "eval_return", label, colors[label])
    axes[0].axhline(record["config"]["threshold"], color="0.3", ls=":", lw=1)
    axes[0].set_xlabel("real environment steps")
    axes[0].set_ylabel("evaluation return (mean of 5 episodes)")
    axes[0].set_title(f"{record['config']['task']} (band: min-max over seeds)", fontsize=9)
    for label, s in dreamer.items():
        band_over_seeds(axes[1], s["runs"], "imagined_return", f"{label}, imagined lambda-return at s_0", colors[label])
        band_over_seeds(axes[1], s["runs"], "return_scale", f"{label}, return scale S", PALETTE[-1])
    axes[1].set_xlabel("real environment steps")
    axes[1].set_title("Imagination: the lambda-return at s_0 and V3's scale S", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7)
    save(fig, path)


def steps_to_threshold(runs: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Per run (a ``columns`` dict): ``mbpo_benchmarks``'s measure, the real steps at the
    first evaluation with mean return >= THRESHOLD and whether it got there."""
    return benchmark_steps([rows_of(r) for r in runs], THRESHOLD)


# DEVIATION (our rule for "a budget where SAC solves it"): SAC (G = 1) solves it in
# 3 of its 5 seeds within the budget, so Dreamer must do so in at least as large a share
# (and in more than half of its seeds) for the check to pass.
SOLVES_AS_SAC = Rule(
    reproduced=Test("a share of Dreamer's seeds at least SAC's (G = 1) and more than half reach "
                    "the threshold within the budget",
                    lambda m: m["share"] >= m["sac_share"] and m["share"] > 0.5),
    partly=Test("some Dreamer seed does", lambda m: m["share"] > 0),
    untestable=Test("SAC's reference is missing (mbpo_benchmarks not run)", lambda m: m["sac_share"] is None))


def dreamer_solves_pendulum(runs, reference, budget) -> dict:
    steps, hit = steps_to_threshold(runs)
    finals = [float(np.mean(r["eval_return"][-3:])) for r in runs]
    sac = reference.get("SAC, G = 1")
    sac_share, sac_text = None, "SAC (G = 1): no reference"
    if sac:
        sac_steps, sac_hit = steps_to_threshold(sac["runs"])
        # SAC's runs are mbpo_benchmarks' (6000 steps): with another --steps, SAC counts
        # only what it reached within the same budget
        sac_hit = sac_hit & (sac_steps <= budget)
        sac_share = float(sac_hit.mean())
        sac_text = (f"SAC (G = 1, mbpo_benchmarks): {int(sac_hit.sum())} of {len(sac_hit)} seeds "
                    f"within {budget} steps, median {np.median(sac_steps):.0f} steps")
    return claim_by_rule(
        f"Dreamer from state reaches an evaluation return of {THRESHOLD:g} on {TASK} within "
        f"{budget} real steps in as large a share of seeds as SAC (G = 1) within the same.",
        SOLVES_AS_SAC, {"share": float(hit.mean()), "sac_share": sac_share},
        f"real steps to {THRESHOLD:g} per seed: "
        + ", ".join(f"{s:.0f}" + ("" if h else "+ (never)") for s, h in zip(steps, hit))
        + f" ({int(hit.sum())} of {len(hit)} seeds, median {np.median(steps):.0f}); mean of the last "
        f"three evaluations per seed: {', '.join(f'{f:.0f}' for f in finals)}; {sac_text}")


EXPERIMENT = Experiment(
    name="dreamer_pendulum", report_figure="— (Dreamer)", group="robot",
    title="Dreamer from state on Pendulum-v1 beside SAC: a task with a known answer",
    run=run, plot=plot, add_arguments=add_arguments, minutes=90,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
