"""MBPO against model-free SAC on the pymunk robot (issue 7; Janner et al. 2019).

The report's Dyna loop with MBPO's parts (``dyna_robot/mbpo``): after every real step a
batch of k-step branches is rolled out from real states through an ensemble of 7
probabilistic networks, and SAC takes G updates on batches that are 5 % real. Baselines:
the same SAC with the model switched off, at one update per real step, and at MBPO's G
updates per step (so that the update ratio alone is not mistaken for the model's gift).
The world: the report's Fig. 2 maze as the continuous robot, with distance shaping and a
little action noise; success = reaching G within 200 steps, measured every 500 real
steps over 10 evaluation trials with the policy's mean action.

Claims tested (MBPO's and the background notes', not the report's):
1. the model saves real experience: MBPO reaches a success rate of 0.9 with at most a
   third of the real steps that SAC at one update per step needs;
2. not by the update ratio alone: MBPO also needs fewer real steps than SAC at G updates;
3. it saves samples, not compute: MBPO costs more CPU time to get there than SAC;
4. (ours) the learned model is what limits MBPO here: the same loop with the simulator
   itself as the world model (a perfect model, as the report's §3 comparisons) needs
   fewer real steps than MBPO with its ensemble.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.mbpo import MBPOConfig
from dyna_robot.mbpo.run import QUICK
from dyna_robot.robot.multi_seed import (columns, plot_success, run_agents, seeds_of, steps_to, timing_of,
                                         with_timing)
from dyna_robot.infra.plotting import save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments

THRESHOLD = 0.9


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help="seeds per agent (default 3; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None,
                        help="real steps of MBPO and SAC at G updates (default 6000); SAC at one "
                             "update per step runs 10 000 more")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def agents(args) -> dict[str, MBPOConfig]:
    base = sized(args, quick=dict(QUICK), full={})
    steps = args.steps if args.steps is not None else base.get("total_steps", 6000)
    common = {**base, "device": args.device}
    g = MBPOConfig(**common).updates_per_step
    return {
        "MBPO": MBPOConfig(**{**common, "total_steps": steps}),
        "MBPO, simulator as model": MBPOConfig(**{**common, "world_model": "simulator",
                                                  "total_steps": max(steps // 2, 1),
                                                  "rollout_batch": sized(args, quick=16, full=100)}),
        f"SAC, G = {g}": MBPOConfig(**{**common, "total_steps": steps, "use_model": False}),
        "SAC, G = 1": MBPOConfig(**{**common, "use_model": False, "updates_per_step": 1,
                                    "total_steps": steps + sized(args, quick=100, full=10_000)}),
    }


def median_steps(reach, k) -> float:
    return float(np.median(reach[k][0]))


def describe(reach, k) -> str:
    steps, hit = reach[k]
    return (f"{k}: " + ", ".join(f"{s:.0f}" + ("" if h else "+") for s, h in zip(steps, hit))
            + f" (median {median_steps(reach, k):.0f})")


# -- the claims, each with its rule ---------------------------------------------------------

SAVES_EXPERIENCE = Rule(
    reproduced=Test("every MBPO seed gets there and the ratio is <= 1/{fraction}",
                    lambda m, fraction: m["mbpo_hit"] and m["ratio"] <= 1 / fraction, fraction=3),
    partly=Test("every MBPO seed gets there and the ratio is below {bound}",
                lambda m, bound: m["mbpo_hit"] and m["ratio"] < bound, bound=1))


def the_model_saves_real_experience(reach, mbpo, sac_1) -> dict:
    """1. The model saves real experience."""
    mbpo_hit = reach[mbpo][1].all()
    ratio = median_steps(reach, mbpo) / median_steps(reach, sac_1)
    return claim_by_rule(
        "The model saves real experience: MBPO reaches a success rate of 0.9 with at "
        "most a third of the real steps that SAC at one update per step needs.",
        SAVES_EXPERIENCE, {"mbpo_hit": mbpo_hit, "ratio": ratio},
        f"real steps to a success rate of {THRESHOLD} per seed: {describe(reach, mbpo)}; "
        f"{describe(reach, sac_1)}; ratio of medians {ratio:.2f}; '+' marks a run that never "
        f"got there (its last step, a lower bound)")


NOT_THE_UPDATE_RATIO = Rule(Test(
    "every MBPO seed gets there and the ratio is below {bound}",
    lambda m, bound: m["mbpo_hit"] and m["ratio"] < bound, bound=1))


def the_gain_is_not_the_update_ratio(reach, mbpo, sac_g) -> dict:
    """2. Not by the update ratio alone."""
    ratio_g = median_steps(reach, mbpo) / median_steps(reach, sac_g)
    return claim_by_rule(
        "The gain is not the update ratio alone: MBPO needs fewer real steps than SAC "
        "with as many updates per real step.",
        NOT_THE_UPDATE_RATIO, {"mbpo_hit": reach[mbpo][1].all(), "ratio": ratio_g},
        f"{describe(reach, sac_g)}; ratio of medians MBPO / SAC at G {ratio_g:.2f}")


MORE_COMPUTE = Rule(
    reproduced=Test("every MBPO seed gets there and MBPO takes more gradient updates",
                    lambda m: m["mbpo_hit"] and m["mbpo_updates"] > m["sac_updates"]),
    partly=Test("MBPO or SAC did not get there in every run",
                lambda m: not (m["mbpo_hit"] and m["sac_hit"])))


def samples_not_compute(reach, updates, mbpo, sac_1) -> dict:
    """3. It saves samples, not compute. Decided on the SAC gradient updates to the
    threshold, which two runs with the same seed share; CPU seconds depend on the machine
    and are kept in the JSON's ``runtime.measured``."""
    mbpo_u, sac_u = float(np.median(updates[mbpo][0])), float(np.median(updates[sac_1][0]))
    sac_hit = reach[sac_1][1].all()
    return claim_by_rule(
        "The model saves samples, not compute: MBPO spends more compute than SAC (one update "
        "per step) to reach a success rate of 0.9.",
        MORE_COMPUTE, {"mbpo_hit": reach[mbpo][1].all(), "sac_hit": sac_hit,
                       "mbpo_updates": mbpo_u, "sac_updates": sac_u},
        f"median SAC gradient updates to the threshold: MBPO {mbpo_u:.0f} (and its world "
        f"model's training besides), SAC (G = 1) {sac_u:.0f}"
        f"{'' if sac_hit else ' (SAC did not get there in every run: a lower bound)'}; the CPU "
        "seconds (machine-dependent) are in runtime.measured")


SIMULATOR_IS_BETTER = Rule(Test(
    "every simulator run gets there in fewer median steps",
    lambda m: m["oracle_hit"] and m["oracle"] < m["mbpo"]))


def the_learned_model_limits_mbpo(reach, mbpo, oracle) -> dict:
    """4. (ours) The learned model is what limits MBPO."""
    return claim_by_rule(
        "(ours) The learned model is what limits MBPO here: with the simulator itself as its "
        "world model the same loop needs fewer real steps than with the ensemble.",
        SIMULATOR_IS_BETTER, {"oracle_hit": reach[oracle][1].all(),
                              "oracle": median_steps(reach, oracle), "mbpo": median_steps(reach, mbpo)},
        f"{describe(reach, oracle)} (its runs are half as long; 100 branches per step, the "
        f"simulator is slow); {describe(reach, mbpo)}")


def run(args) -> dict:
    seeds = seeds_of(args)
    configs = agents(args)
    rows = run_agents("mbpo_robot", configs, seeds, args, args.quick)
    mbpo, oracle, sac_g, sac_1 = list(configs)
    reach = {k: steps_to(v, THRESHOLD) for k, v in rows.items()}
    updates = {k: steps_to(v, THRESHOLD, x="updates") for k, v in rows.items()}
    claims = [the_model_saves_real_experience(reach, mbpo, sac_1),
              the_gain_is_not_the_update_ratio(reach, mbpo, sac_g),
              samples_not_compute(reach, updates, mbpo, sac_1),
              the_learned_model_limits_mbpo(reach, mbpo, oracle)]
    keys = ("step", "eval_success", "eval_return", "train_success", "updates")
    series = {label: {"seeds": seeds, "runs": columns(v, keys)} for label, v in rows.items()}
    return {"series": series, "claims": claims, "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "threshold": THRESHOLD, "runs_dir": "runs/mbpo_robot"}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    plot_success(axes[0], with_timing(record), record["config"]["threshold"])
    axes[0, 0].set_title("Against real experience (mean, band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_title("Against compute (this machine's CPU seconds)", fontsize=9)
    save(fig, path)


EXPERIMENT = Experiment(
    name="mbpo_robot", report_figure="— (MBPO)", group="robot",
    title="MBPO against model-free SAC on the pymunk robot, per real step and per CPU second",
    run=run, plot=plot, add_arguments=add_arguments, minutes=30, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
