"""CEM-MPC's planning horizon, with and without a value bootstrap (the
background notes' "planning pitfall").

CEM-MPC of ``mpc_robot`` with horizon k in {1, 5, 10, 20, 50}, each once as plain MPC
(the sum of k predicted rewards) and once adding gamma^k V(s_k), a value function learned
by TD(0) from the real transitions.

Runs under the robot evaluation protocol (``robot.evaluation_protocol.ROBOT_PROTOCOL``: random training
starts, 20 spread evaluation starts), 5 seeds per setting; each setting is scored by the
area under its success curve (``analysis.over_seeds.success_auc``), summarised over seeds by
the IQM.

Claim tested (the notes'): long horizons plan on compounding model error, and a short
horizon with a value bootstrap does better.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.stats.paired import describe, paired_difference
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.analysis.curves import columns, curve, rows_of, timing_of
from dyna_robot.infra.mpc_horizons import horizon_configs
from dyna_robot.infra.robot_runs import run_agents, seeds_of
from dyna_robot.analysis.over_seeds import iqm, success_auc, summary
from dyna_robot.robot.evaluation_protocol import SEEDS
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"seeds per setting (default {SEEDS}; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run (default 2000)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def bootstrap_effect(mean_success, horizons, seed) -> dict:
    """What the value bootstrap does at each horizon, a measurement beside the claim (not
    a rule): V minus plain, paired over the shared seeds; empty for a single seed."""
    if len(mean_success[f"k = {horizons[0]}"]) < 2:
        return {}
    return {f"k = {k}": paired_difference(mean_success[f"k = {k}, V"], mean_success[f"k = {k}"], seed)
            for k in horizons}


def run(args) -> dict:
    seeds = seeds_of(args, full=SEEDS)
    base, configs = horizon_configs(args)
    horizons = sorted({c.horizon for c in configs.values()})
    rows = run_agents("mpc_horizon", configs, seeds, args, args.quick)
    # the area under the success curve over the budget: the mean evaluation success over the run
    mean_success = {label: np.array([success_auc(run_rows, base["total_steps"]) for run_rows in v])
                    for label, v in rows.items()}
    # over seeds, the IQM ("the median or interquartile mean"), not the mean
    score = {label: iqm(v) for label, v in mean_success.items()}
    claims = [a_short_bootstrapped_horizon_does_better(mean_success, score, horizons, args.seed)]
    series = {label: {"runs": columns(v, ("step", "eval_success")), "mean_success": mean_success[label],
                      "summary": summary(v, base["total_steps"], args.seed)}
              for label, v in rows.items()}
    return {"series": series, "claims": claims,
            "ablations": {"bootstrap_effect": bootstrap_effect(mean_success, horizons, args.seed)},
            "timing": timing_of(rows),
            "config": {"horizons": list(horizons), "seeds": seeds, "eval_episodes": base["eval_episodes"],
                       "start": base["start"], "eval_starts": base["eval_starts"],
                       "agents": {k: c.to_dict() for k, c in configs.items()}}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    horizons = record["config"]["horizons"]
    for color, v in zip(PALETTE, ("", ", V")):
        means = [iqm(record["series"][f"k = {k}{v}"]["mean_success"]) for k in horizons]  # the claim's
        # the IQM's bootstrap interval; a single seed has none (a bar of zero length)
        intervals = [record["series"][f"k = {k}{v}"]["summary"]["success_auc"]["iqm"]["ci"] or (m, m)
                     for k, m in zip(horizons, means)]
        below = [m - lo for m, (lo, _) in zip(means, intervals)]
        above = [hi - m for m, (_, hi) in zip(means, intervals)]
        shift = 1.04 if v else 1 / 1.04  # side by side on the log axis, so the bars do not overlap
        axes[0, 0].errorbar([k * shift for k in horizons], means, yerr=[below, above], fmt="o-", color=color,
                            capsize=3, label="with value bootstrap" if v else "sum of predicted rewards")
    axes[0, 0].set_xscale("log")
    axes[0, 0].set_xticks(horizons, [str(k) for k in horizons])
    axes[0, 0].minorticks_off()
    axes[0, 0].set_xlabel("planning horizon k")
    axes[0, 0].set_ylabel("mean evaluation success over the run\n(IQM over seeds, 95% interval)")
    axes[0, 0].legend()
    ax = axes[0, 1]
    for color, (label, s) in zip(PALETTE * 2, record["series"].items()):
        if ", V" in label:
            continue
        grid, values = curve([rows_of(r) for r in s["runs"]], "eval_success")
        ax.plot(grid, np.nanmean(values, axis=0), color=color, label=label)
    ax.set_xlabel("real environment steps")
    ax.set_ylabel("evaluation success rate")
    ax.legend()
    ax.set_title("Without bootstrap, by horizon (mean over seeds)", fontsize=9)
    save(fig, path)


# -- the claim, with its rule ---------------------------------------------------------------

# "Reproduced" needs effects beyond seed noise (the verdict rules): the
# settings share their seeds, so each comparison is a paired difference of the areas
# under the success curves, with a paired-seed majority and a bootstrap interval that
# excludes 0 (``stats.paired``). Made paired before the protocol run (the old rule
# compared the IQMs alone). "At least as good as every plain horizon": not worse than the
# best plain one beyond noise.
LONG_WORSE_SHORT_BOOTSTRAP_BETTER = Rule(
    reproduced=Test("the longest horizon is worse than the best plain one beyond seed noise, and the "
                    "shortest horizon above 1 with V beats the longest beyond noise and is not worse "
                    "than the best plain one beyond noise",
                    lambda m: m["long_worse"] and m["short_v_good"]),
    partly=Test("one of the two", lambda m: m["long_worse"] or m["short_v_good"]),
    untestable=Test("a single seed (no paired interval)", lambda m: m["single"]))


def _below(diff) -> bool:
    """a < b beyond noise, for diff = a - b."""
    return diff["lower"] > 0.5 and diff["ci"][1] < 0


def _above(diff) -> bool:
    return diff["higher"] > 0.5 and diff["ci"][0] > 0


def a_short_bootstrapped_horizon_does_better(mean_success, score, horizons, seed) -> dict:
    """Long horizons plan on compounding error; a short one with a bootstrap does better.
    ``mean_success``: each setting's area under the success curve per seed (the seeds in
    the same order); ``score``: their IQMs."""
    plain = {k: score[f"k = {k}"] for k in horizons}
    best_plain = max(plain, key=plain.get)
    short = min(horizons[1:], key=lambda k: k)  # the shortest non-trivial horizon
    longest, short_v, best = (mean_success[f"k = {horizons[-1]}"], mean_success[f"k = {short}, V"],
                              mean_success[f"k = {best_plain}"])
    evidence = "; ".join(f"{label}: mean success over the run (IQM over seeds) {value:.2f}"
                         for label, value in score.items())
    single = len(longest) < 2
    measured = {"single": single, "long_worse": False, "short_v_good": False}
    if not single:
        long_vs_best = paired_difference(longest, best, seed)
        v_vs_long, v_vs_best = paired_difference(short_v, longest, seed), paired_difference(short_v, best, seed)
        measured.update(long_worse=horizons[-1] != best_plain and _below(long_vs_best),
                        short_v_good=_above(v_vs_long) and not _below(v_vs_best))
        evidence += (f"; k = {horizons[-1]} against the best plain k = {best_plain}: {describe(long_vs_best)}; "
                     f"k = {short} with V against k = {horizons[-1]}: {describe(v_vs_long)}; against "
                     f"k = {best_plain}: {describe(v_vs_best)}")
    return claim_by_rule(
        "Long horizons plan on compounding model error; a short horizon with a value "
        "bootstrap does better.", LONG_WORSE_SHORT_BOOTSTRAP_BETTER, measured,
        f"{evidence}; best plain horizon k = {best_plain}; the shortest horizon above 1: k = {short}")


EXPERIMENT = Experiment(
    name="mpc_horizon", report_figure="— (MPC)", group="robot",
    title="CEM-MPC's planning horizon k, with and without a value bootstrap",
    run=run, plot=plot, add_arguments=add_arguments, minutes=240,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
