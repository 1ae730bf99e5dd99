"""MBPO's rollout length k: short branches against long ones (Janner et al.
2019, §4 and Fig. 7; the background notes' "model errors compound").

The MBPO agent of ``mbpo_robot`` with k held fixed at 1, 5, 20 or 50 (no schedule). The
number of hypothetical transitions per real step is the same for every k (400 =
branches x k), so only how far the branches reach changes, not how much imagined
experience the learner gets.

Runs under the robot evaluation protocol (``robot.evaluation_protocol.ROBOT_PROTOCOL``: random training
starts, 20 spread evaluation starts), 5 seeds per k; each k is scored by the area under
its success curve (``analysis.over_seeds.success_auc``), summarised over seeds by the IQM.

Claim tested (MBPO's): short rollouts (k about 5) beat long ones, because model errors
compound along a branch.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.stats.paired import describe, paired_difference
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized, sized_arg
from dyna_robot.mbpo import MBPOConfig
from dyna_robot.mbpo.run import QUICK
from dyna_robot.analysis.curves import columns, curve, rows_of, timing_of
from dyna_robot.infra.robot_runs import run_agents, seeds_of
from dyna_robot.analysis.over_seeds import (final_success, iqm, reach as sustained, success_auc,
                                            summary)
from dyna_robot.robot.evaluation_protocol import SEEDS, THRESHOLD, protocol_settings
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments

LENGTHS = (1, 5, 20, 50)
TRANSITIONS_PER_STEP = 400


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help="seeds per k (default 5; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run (default 3000)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def run(args) -> dict:
    seeds = seeds_of(args, full=SEEDS)
    base = {**sized(args, quick=dict(QUICK), full={}), **protocol_settings(args.quick)}
    steps = sized_arg(args, "steps", quick=200, full=3000)
    lengths = sized(args, quick=(1, 5, 20), full=LENGTHS)
    per_step = sized(args, quick=40, full=TRANSITIONS_PER_STEP)
    configs = {f"k = {k}": MBPOConfig(**{**base, "total_steps": steps, "device": args.device,
                                         "rollout_min_length": k, "rollout_max_length": k,
                                         "rollout_batch": max(per_step // k, 1)})
               for k in lengths}
    rows = run_agents("mbpo_rollout_length", configs, seeds, args, args.quick)
    # the area under the success curve over the budget: the mean evaluation success over the run
    auc = {label: np.array([success_auc(run_rows, steps) for run_rows in v]) for label, v in rows.items()}
    final = {label: np.array([final_success(run_rows) for run_rows in v]) for label, v in rows.items()}
    # over seeds, the IQM ("the median or interquartile mean"), not the mean
    mean_auc = {label: iqm(a) for label, a in auc.items()}
    claims = [short_rollouts_beat_long_ones(rows, auc, mean_auc, final, lengths, steps, args.seed)]
    series = {label: {"runs": columns(v, ("step", "eval_success")),
                      "mean_success": auc[label], "final": final[label],
                      "summary": summary(v, steps, args.seed)}
              for label, v in rows.items()}
    first = next(iter(configs.values()))
    return {"series": series, "claims": claims, "timing": timing_of(rows),
            "config": {"lengths": list(lengths), "transitions_per_step": per_step, "seeds": seeds,
                       "eval_episodes": first.eval_episodes, "start": first.start,
                       "eval_starts": first.eval_starts,
                       "agents": {k: c.to_dict() for k, c in configs.items()}, "threshold": THRESHOLD}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    labels = list(record["series"])
    for color, label in zip(PALETTE, labels):
        s = record["series"][label]
        grid, values = curve([rows_of(r) for r in s["runs"]], "eval_success")
        band(axes[0, 0], grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0),
             np.nanmax(values, axis=0), label, color)
    axes[0, 0].axhline(record["config"]["threshold"], color="0.3", ls=":", lw=1)
    axes[0, 0].set_xlabel("real environment steps")
    axes[0, 0].set_ylabel("evaluation success rate")
    axes[0, 0].legend(loc="lower right")
    axes[0, 0].set_title("Learning curves (mean, band: min-max over seeds)", fontsize=9)
    ax = axes[0, 1]
    for i, (color, label) in enumerate(zip(PALETTE, labels)):
        values = record["series"][label]["mean_success"]
        ax.bar(i, iqm(values), color=color, alpha=0.6)  # the claim's statistic
        ax.scatter(np.full(len(values), i), values, color=color, zorder=3)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel("mean evaluation success over the run (bar: IQM)")
    ax.set_title(f"{record['config']['transitions_per_step']} hypothetical transitions per real "
                 "step for every k", fontsize=9)
    save(fig, path)


# -- the claim, with its rule ---------------------------------------------------------------

# "Reproduced" needs an effect beyond seed noise (the verdict rules): the k
# runs share their seeds, so k = 5 against the longest k is a paired difference of the
# areas under the success curves, with a paired-seed majority and a bootstrap interval
# that excludes 0 (``stats.paired``). Made stricter before the protocol run was read (the
# old rule compared the IQMs alone).
SHORT_BEATS_LONG = Rule(
    reproduced=Test("k = 5 beats the longest k beyond seed noise (a paired-seed majority and a 95% "
                    "interval of the paired difference above 0) and a short k (k in {short}) is best",
                    lambda m, short: m["beyond_noise"] and m["best_k"] in short, short=(1, 5)),
    partly=Test("k = 5 beats the longest k beyond seed noise, but a long k is best",
                lambda m: m["beyond_noise"]),
    untestable=Test("a single seed (no paired interval)", lambda m: m["single"]))


def short_rollouts_beat_long_ones(rows, auc, mean_auc, final, lengths, budget, seed) -> dict:
    """Short rollouts beat long ones (``auc``: each k's area under the success curve per
    seed, the seeds in the same order for every k; ``mean_auc``: their IQM)."""
    reach = {label: sustained(v, budget) for label, v in rows.items()}
    best = max(mean_auc, key=mean_auc.get)
    longest = f"k = {lengths[-1]}"
    single = len(auc["k = 5"]) < 2
    diff = None if single else paired_difference(auc["k = 5"], auc[longest], seed)
    evidence = "; ".join(
        f"{label}: mean success over the run (IQM over seeds) {mean_auc[label]:.2f}, final "
        f"{', '.join(f'{x:.2f}' for x in final[label])}, steps to a sustained {THRESHOLD}: "
        + ", ".join(f"{s:.0f}" + ("" if h else "+") for s, h in zip(*reach[label]))
        for label in rows)
    return claim_by_rule(
        "Short model rollouts (k about 5) beat long ones, because model errors compound.",
        SHORT_BEATS_LONG, {"beyond_noise": not single and diff["higher"] > 0.5 and diff["ci"][0] > 0,
                           "best_k": int(best.removeprefix("k = ")), "single": single},
        f"{evidence} ('+': never sustained it, its budget); best k by mean success: {best}; k = 5 against "
        f"{longest}: " + ("one seed" if single else describe(diff)))


EXPERIMENT = Experiment(
    name="mbpo_rollout_length", report_figure="— (MBPO)", group="robot",
    title="MBPO's rollout length: k = 1, 5, 20, 50", run=run, plot=plot,
    add_arguments=add_arguments, minutes=35, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
