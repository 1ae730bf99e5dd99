"""MBPO against model-free SAC on the pymunk robot (Janner et al. 2019): the agents, the
claims with their rules, the comparison and its figure that ``experiments/mbpo_robot.py``
and its variants (``mbpo_robot_sparse``: the reward only at G; ``robot_collapse``: SAC at
one update per step again, logging its trials) share. The experiment, its protocol and
its claims are described in ``experiments/mbpo_robot.py``.
"""

from __future__ import annotations

import numpy as np

from ..analysis.collapse import COLLAPSE_BELOW, collapse_summary
from ..analysis.curves import columns, timing_of, with_timing
from ..analysis.failures import run_failures
from ..analysis.over_seeds import describe_interval, ratio_of_medians, reach as sustained, summary
from ..mbpo import MBPOConfig
from ..mbpo.run import QUICK, load_run
from ..robot.evaluation_protocol import HOLD, SAC_SEED_FACTOR, SEEDS, THRESHOLD, protocol_settings
from .plotting import save, subplots
from .robot_runs import run_agents, run_dir_of, seeds_of
from .rules import Rule, Test, claim_by_rule, sized
from .run_curves import plot_success
from .sweep import add_sweep_arguments


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"seeds per agent (default {SEEDS}; 1 with --quick); SAC at one update "
                             f"per step runs {SAC_SEED_FACTOR}x as many")
    parser.add_argument("--steps", type=int, default=None,
                        help="real steps of MBPO and SAC at G updates (default 6000); SAC at one "
                             "update per step runs 10 000 more")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


# the compared agents' names (``agents``'s keys), by which ``compare`` picks them
MBPO = "MBPO"
ORACLE = "MBPO, simulator as model"
SAC_1 = "SAC, G = 1"


def sac_at(g: int) -> str:
    """The name of the model-free SAC at MBPO's ``g`` updates per real step."""
    return f"SAC, G = {g}"


def agents(args, world: dict | None = None, simulator: bool = True) -> dict[str, MBPOConfig]:
    """The compared agents, in the robot world with ``world``'s settings changed (none:
    the shaped world of this experiment); ``simulator``: with MBPO on the simulator."""
    base = sized(args, quick=dict(QUICK), full={})
    steps = args.steps if args.steps is not None else base.get("total_steps", 6000)
    common = {**base, **protocol_settings(args.quick), "device": args.device, **(world or {})}
    g = MBPOConfig(**common).updates_per_step
    oracle = {ORACLE: MBPOConfig(**{**common, "world_model": "simulator",
                                   "total_steps": max(steps // 2, 1),
                                   "rollout_batch": sized(args, quick=16, full=100)})}
    return {
        MBPO: MBPOConfig(**{**common, "total_steps": steps}),
        **(oracle if simulator else {}),
        sac_at(g): MBPOConfig(**{**common, "total_steps": steps, "use_model": False}),
        SAC_1: MBPOConfig(**{**common, "use_model": False, "updates_per_step": 1,
                               "total_steps": steps + sized(args, quick=100, full=10_000)}),
    }


def median_steps(reach, k) -> float:
    return float(np.median(reach[k][0]))


def describe(reach, k) -> str:
    steps, hit = reach[k]
    return (f"{k}: " + ", ".join(f"{s:.0f}" + ("" if h else "+") for s, h in zip(steps, hit))
            + f" (median {median_steps(reach, k):.0f})")


SUSTAINED = (f"real steps to a sustained success rate of {THRESHOLD} (the first evaluation "
             f"after which it stays there for {HOLD} more)")
LOWER_BOUND = "'+' marks a run that never sustained it (its budget, a lower bound)"


def ratio_text(ratio: dict, a: str, b: str) -> str:
    return f"ratio of medians {a} / {b} {describe_interval(ratio, 2)}"


def below(ratio: dict, bound: float) -> bool:
    """The ratio's interval lies below ``bound`` (False where there is no interval)."""
    return ratio["ci"] is not None and ratio["ci"][1] < bound


# -- the claims, each with its rule ---------------------------------------------------------

# Janner et al. 2019 report MBPO's gain in samples; the target on the robot: "MBPO
# >= 3x fewer real steps than SAC (G = 1) to a sustained 0.9". DEVIATION (our rule, the
# sources give no test): the point ratio of medians decides the size of the gain, its
# bootstrap interval decides that there is a gain at all (its upper bound below 1), so
# five seeds cannot pass on luck. Every MBPO seed must sustain 0.9 (the old rule's "every
# MBPO seed gets there"): then MBPO's steps are exact and only SAC's can be lower bounds
# (its budget), so a censored run can only make the measured ratio too high, against
# MBPO, never too low.
SAVES_EXPERIENCE = Rule(
    reproduced=Test("every MBPO seed sustains it, the ratio is <= 1/{fraction} and its interval "
                    "lies below 1",
                    lambda m, fraction: m["mbpo_hit"] and m["ratio"] <= 1 / fraction and m["below_1"],
                    fraction=3),
    partly=Test("every MBPO seed sustains it, the ratio is below {bound} and its interval lies "
                "below {bound}",
                lambda m, bound: m["mbpo_hit"] and m["ratio"] < bound and m["below_1"], bound=1),
    untestable=Test("either agent has a single run (no interval), or no run of either sustains "
                    "it (every number a budget: no ratio is measured)",
                    lambda m: m["no_interval"] or m["none_hit"]))

# (the second clause of ``untestable``, added when mbpo_robot_sparse's runs all ended at
# their budgets: a ratio of two budgets says nothing about the agents)


def neither_hit(reach, a: str, b: str) -> bool:
    """No run of ``a`` nor of ``b`` sustains the threshold."""
    return not (reach[a][1].any() or reach[b][1].any())


def the_model_saves_real_experience(reach, ratio, mbpo, sac_1) -> dict:
    """1. The model saves real experience."""
    mbpo_hit = reach[mbpo][1].all()
    return claim_by_rule(
        "The model saves real experience: MBPO sustains a success rate of 0.9 with at "
        "most a third of the real steps that SAC at one update per step needs.",
        SAVES_EXPERIENCE, {"mbpo_hit": mbpo_hit, "ratio": ratio["ratio"],
                           "below_1": below(ratio, 1.0), "no_interval": ratio["ci"] is None,
                           "none_hit": neither_hit(reach, mbpo, sac_1)},
        f"{SUSTAINED} per seed: {describe(reach, mbpo)}; {describe(reach, sac_1)}; "
        f"{ratio_text(ratio, 'MBPO', 'SAC (G = 1)')}; {LOWER_BOUND}")


# DEVIATION (our rule): as claim 1's, the interval separating "fewer" from a tie
NOT_THE_UPDATE_RATIO = Rule(
    reproduced=Test("every MBPO seed sustains it, the ratio is below {bound} and its interval "
                    "lies below {bound}",
                    lambda m, bound: m["mbpo_hit"] and m["ratio"] < bound and m["below_1"], bound=1),
    partly=Test("every MBPO seed sustains it and the ratio is below {bound} (its interval reaching it)",
                lambda m, bound: m["mbpo_hit"] and m["ratio"] < bound, bound=1),
    untestable=Test("either agent has a single run (no interval), or no run of either sustains "
                    "it (every number a budget: no ratio is measured)",
                    lambda m: m["no_interval"] or m["none_hit"]))


def the_gain_is_not_the_update_ratio(reach, ratio_g, mbpo, sac_g) -> dict:
    """2. Not by the update ratio alone."""
    return claim_by_rule(
        "The gain is not the update ratio alone: MBPO needs fewer real steps than SAC "
        "with as many updates per real step.",
        NOT_THE_UPDATE_RATIO, {"mbpo_hit": reach[mbpo][1].all(), "ratio": ratio_g["ratio"],
                               "below_1": below(ratio_g, 1.0), "no_interval": ratio_g["ci"] is None,
                               "none_hit": neither_hit(reach, mbpo, sac_g)},
        f"{describe(reach, sac_g)}; {ratio_text(ratio_g, 'MBPO', 'SAC at G')}")


MORE_COMPUTE = Rule(
    reproduced=Test("every MBPO seed gets there and MBPO takes more gradient updates",
                    lambda m: m["mbpo_hit"] and m["mbpo_updates"] > m["sac_updates"]),
    partly=Test("MBPO or SAC did not get there in every run",
                lambda m: not (m["mbpo_hit"] and m["sac_hit"])),
    untestable=Test("no run of either gets there (no update count is measured)",
                    lambda m: m["none_hit"]))


def samples_not_compute(reach, updates, mbpo, sac_1) -> dict:
    """3. It saves samples, not compute. Decided on the SAC gradient updates to the
    sustained threshold, which two runs with the same seed share; CPU seconds depend on the
    machine and are kept in the JSON's ``runtime.measured``."""
    mbpo_u, sac_u = float(np.median(updates[mbpo][0])), float(np.median(updates[sac_1][0]))
    sac_hit = reach[sac_1][1].all()
    return claim_by_rule(
        "The model saves samples, not compute: MBPO spends more compute than SAC (one update "
        "per step) to reach a success rate of 0.9.",
        MORE_COMPUTE, {"mbpo_hit": reach[mbpo][1].all(), "sac_hit": sac_hit,
                       "mbpo_updates": mbpo_u, "sac_updates": sac_u,
                       "none_hit": neither_hit(reach, mbpo, sac_1)},
        f"median SAC gradient updates to a sustained {THRESHOLD}: MBPO {mbpo_u:.0f} (and its world "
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
        f"{SUSTAINED}: {describe(reach, oracle)} (its runs are half as long; 100 branches per "
        f"step, the simulator is slow); {describe(reach, mbpo)}")


def where_collapsed_runs_fail(args, experiment, label, config, seeds, rows_per_seed) -> dict:
    """The collapse after success, from the policy: each run that reached the threshold and
    ends at ``COLLAPSE_BELOW`` or under is replayed from its final checkpoint
    (``analysis.failures``): success with the mean action and with sampled actions, and
    where its failed trials end. Runs without a checkpoint (a copy of the committed
    folders) are skipped and counted."""
    out, missing = {}, 0
    for seed, rows in zip(seeds, rows_per_seed):
        success = [r["eval_success"] for r in rows]
        if max(success) < THRESHOLD or success[-1] > COLLAPSE_BELOW:
            continue
        try:
            learner, _ = load_run(run_dir_of(args, experiment, label, seed), config, seed)
        except FileNotFoundError:
            missing += 1
            continue
        out[str(seed)] = run_failures(learner, config, seed)
    return {"what": " ".join(where_collapsed_runs_fail.__doc__.split()), "per_seed": out,
            "without_checkpoint": missing}


def compare(args, experiment: str, configs: dict[str, MBPOConfig]) -> dict:
    """Run ``configs`` (``agents``'s, with or without the simulator run) under the protocol
    and decide the claims; the runs go to ``runs/<experiment>``."""
    seeds = seeds_of(args, full=SEEDS)
    mbpo, sac_g, sac_1 = MBPO, sac_at(configs[MBPO].updates_per_step), SAC_1
    oracle = ORACLE if ORACLE in configs else None
    # "more for SAC, which is cheap"; the others' seeds are its first ones
    seeds_per_agent = {label: seeds for label in configs}
    seeds_per_agent[sac_1] = seeds_of(args, full=SEEDS, times=SAC_SEED_FACTOR)
    rows = run_agents(experiment, configs, seeds_per_agent, args, args.quick)
    budget = {k: configs[k].total_steps for k in configs}
    reach = {k: sustained(v, budget[k]) for k, v in rows.items()}
    updates = {k: sustained(v, budget[k], x="updates") for k, v in rows.items()}
    ratio = ratio_of_medians(reach[mbpo][0], reach[sac_1][0], args.seed)
    ratio_g = ratio_of_medians(reach[mbpo][0], reach[sac_g][0], args.seed)
    claims = [the_model_saves_real_experience(reach, ratio, mbpo, sac_1),
              the_gain_is_not_the_update_ratio(reach, ratio_g, mbpo, sac_g),
              samples_not_compute(reach, updates, mbpo, sac_1)]
    if oracle is not None:
        claims.append(the_learned_model_limits_mbpo(reach, mbpo, oracle))
    keys = ("step", "eval_success", "eval_return", "train_success", "updates")
    series = {label: {"seeds": seeds_per_agent[label], "runs": columns(v, keys),
                      "summary": summary(v, budget[label], args.seed),
                      # the collapse after success, "measure what changes when it happens"
                      "collapse": collapse_summary(v),
                      "collapsed_at_end": where_collapsed_runs_fail(
                          args, experiment, label, configs[label], seeds_per_agent[label], v)}
              for label, v in rows.items()}
    return {"series": series, "claims": claims, "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "seeds_per_agent": seeds_per_agent,
                       "eval_episodes": configs[mbpo].eval_episodes,
                       "start": configs[mbpo].start, "eval_starts": configs[mbpo].eval_starts,
                       "shaping": configs[mbpo].shaping,
                       "threshold": THRESHOLD, "hold": HOLD, "runs_dir": f"runs/{experiment}"}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    plot_success(axes[0], with_timing(record), record["config"]["threshold"])
    axes[0, 0].set_title("Against real experience (mean, band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_title("Against compute (this machine's CPU seconds)", fontsize=9)
    save(fig, path)
