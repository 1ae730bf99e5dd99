"""Dreamer on the pymunk robot, from state and from pixels, beside MBPO and SAC (Hafner et
al. 2020, DreamerV3 2023).

The report's Dyna loop once more, with Dreamer's parts (``dyna_robot/dreamer``): real
steps fill a replay of sequences; after every real step the RSSM world model takes one
update on 16 replayed sequences of 32 steps, and from 256 of that batch's posterior
states the actor imagines 15 steps in latent space; actor and critic learn from the
imagined trajectories only (lambda-returns, the actor by backpropagation through the
learned dynamics), with DreamerV3's behaviour settings (``dreamer.config.V3_BEHAVIOUR``:
actor and critic step sizes 3e-5, the critic bootstrapping itself with the slow critic
as its regulariser; V3's return normalisation). The world is the shared robot world
(``dyna_robot/robot``), as MBPO's: the report's Fig. 2 maze as the continuous robot,
smooth distance shaping, action noise 0.1, under the robot evaluation protocol (random
training starts; every 500 real steps the mean action from 20 fixed start cells spread over the
maze). The pixels are the maze-aspect frame: 32 x 48, the maze's aspect, the robot drawn red
and 6 px across (``dreamer_imagination``'s, where the model was shown to draw and move
it). 3 seeds per observation, 6000 real steps each; every evaluation's trials are kept
(``log_trials``), so the critic's value of each trial's start can be set beside the
return the trial really got.

Targets tested: a sustained success (the mean of the last three
evaluations) of at least 0.9 from state and 0.8 from pixels, in 3 of 3 seeds, each
within 3 CPU-hours per seed on this machine. MBPO and SAC come from ``mbpo_robot``'s
committed results (the same world, protocol and seeds).

The collapse after success ("diagnose ... from the logged quantities"):
``series.<agent>.collapse`` sets the actor's entropy, V3's return scale, the critic's
loss, the imagined return and the critic's error on real trials before a fall beside at
it (``analysis.collapse``). The contrast is a third agent from state with the first
Dreamer settings (step sizes 1e-4, the slow critic as the returns' target), on the
same seeds; claim 3 (ours) says which falls and why.
"""

from __future__ import annotations

import json

import numpy as np

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.config import V3_BEHAVIOUR
from dyna_robot.dreamer.run import QUICK
from dyna_robot.infra.experiment import FIGURES_DIR, Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.analysis.collapse import collapse_summary
from dyna_robot.analysis.curves import columns, curve, rows_of, timing_of
from dyna_robot.infra.run_curves import band_over_seeds
from dyna_robot.infra.robot_runs import run_agents, run_dir_of, seeds_of
from dyna_robot.robot.evaluation_protocol import protocol_settings
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments

TARGETS = {"state": 0.9, "pixels": 0.8}
BUDGET_CPU_HOURS = 3.0  # per seed, the target's
SEEDS = 3
LAST = 3  # "sustained": the mean of the last three evaluations
# the maze-aspect frame, dreamer_imagination's: the maze's aspect, a large red robot
PIXELS = dict(frame="fit", robot_colour="red", robot_min_pixels=6.0)
KEYS = ("step", "updates", "eval_success", "eval_return", "train_success",
        "train_return", "model_loss", "recon_loss", "reward_loss", "kl", "critic_loss",
        "imagined_return", "return_scale", "entropy", "critic_error", "start_value",
        "start_discounted_return")
# the contrast: the first Dreamer settings, the config's defaults (actor and critic step
# sizes 1e-4, the slow critic as the returns' target), from state, the rest as
# "Dreamer, state"
FORMER = "Dreamer, state, first settings"
# what is set before a fall beside at it (analysis.collapse): Dreamer's own logged quantities
DREAMER_QUANTITIES = ("entropy", "return_scale", "critic_loss", "imagined_return", "critic_error",
                      "train_return", "train_success", "model_loss")


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"seeds per observation (default {SEEDS}; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run (default 6000)")
    parser.add_argument("--observations", default="state,pixels,first",
                        help="comma-separated: state, pixels, first (from state with the first "
                             "Dreamer settings, the collapse's contrast); default all three")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def agents(args) -> dict[str, DreamerConfig]:
    base = {**protocol_settings(args.quick), **V3_BEHAVIOUR, "log_trials": True,
            **sized(args, quick=dict(QUICK), full={}), "device": args.device}
    if args.quick:  # the protocol's starts, a quick run's few trials
        base.update(eval_episodes=QUICK["eval_episodes"])
    if args.steps is not None:
        base["total_steps"] = args.steps
    kinds = [k.strip() for k in args.observations.split(",") if k.strip()]
    bad = set(kinds) - {*TARGETS, "first"}
    if bad or not kinds:
        raise ValueError(f"--observations takes state, pixels and/or first, got {args.observations!r}")
    out = {}
    for kind in kinds:
        if kind == "first":  # the contrast: the config's defaults, the first Dreamer settings
            former = {k: v for k, v in base.items() if k not in V3_BEHAVIOUR}
            out[FORMER] = DreamerConfig(**former, observation="state")
            continue
        pixels = PIXELS if kind == "pixels" else {}
        if kind == "pixels" and args.quick:  # the quick frame: 16 high, 24 wide
            pixels = {**pixels, "robot_min_pixels": 3.0}
        out[f"Dreamer, {kind}"] = DreamerConfig(**base, **pixels, observation=kind)
    return out


def mbpo_reference() -> dict:
    """MBPO and SAC's curves from ``mbpo_robot``'s committed JSON (empty if not run): the
    same world, protocol and seeds (their runs are not repeated here)."""
    path = FIGURES_DIR / "mbpo_robot.json"
    if not path.exists():
        return {}
    series = json.loads(path.read_text())["series"]
    keep = ("step", "updates", "eval_success", "eval_return", "train_success", "train_return")
    return {label: {"seeds": s["seeds"], "runs": [{k: r[k] for k in keep if k in r} for r in s["runs"]]}
            for label, s in series.items() if label in ("MBPO", "SAC, G = 10", "SAC, G = 1")}


def critic_on_real_trials(path) -> dict[int, dict]:
    """Per evaluation step (a run's ``trials.jsonl``): the critic's V of each trial's start
    against the trial's discounted return, medians over the trials: ``start_value``,
    ``start_discounted_return`` and ``critic_error`` (V minus the return; a trial cut at
    200 steps leaves out its tail, so failures' returns are a little too high)."""
    out = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        evaluation = json.loads(line)
        values = np.array([t["start_value"] for t in evaluation["trials"]], dtype=float)
        returns = np.array([t["discounted_return"] for t in evaluation["trials"]], dtype=float)
        out[int(evaluation["step"])] = {"start_value": float(np.median(values)),
                                        "start_discounted_return": float(np.median(returns)),
                                        "critic_error": float(np.median(values - returns))}
    return out


def with_critic_error(args, label, seeds, rows_per_seed) -> list[list[dict]]:
    """Each evaluation row with the critic's error on that evaluation's real trials."""
    out = []
    for seed, rows in zip(seeds, rows_per_seed):
        measured = critic_on_real_trials(run_dir_of(args, "dreamer_robot", label, seed) / "trials.jsonl")
        empty = dict.fromkeys(("start_value", "start_discounted_return", "critic_error"))
        out.append([{**r, **measured.get(int(r["step"]), empty)} for r in rows])
    return out


def run(args) -> dict:
    configs = agents(args)
    seeds = seeds_of(args, full=SEEDS)
    rows = run_agents("dreamer_robot", configs, seeds, args, args.quick)
    rows = {label: with_critic_error(args, label, seeds, v) for label, v in rows.items()}
    claims = [dreamer_keeps_the_target(label, config, rows[label])
              for label, config in configs.items() if label != FORMER]
    series = {label: {"seeds": seeds, "runs": columns(v, KEYS),
                      # the collapse after success, from Dreamer's logged quantities
                      "collapse": collapse_summary(v, quantities=DREAMER_QUANTITIES)}
              for label, v in rows.items()}
    if FORMER in series and "Dreamer, state" in series:
        claims.append(v3_keeps_what_the_first_settings_lose(series))
    return {"series": {"dreamer": series, "reference": mbpo_reference()}, "claims": claims,
            "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "eval_episodes": next(iter(configs.values())).eval_episodes,
                       "targets": TARGETS, "sustained_over_last": LAST,
                       "budget_cpu_hours": BUDGET_CPU_HOURS, "v3_behaviour": dict(V3_BEHAVIOUR),
                       "runs_dir": "runs/dreamer_robot"}}


def plot(record, path):
    # a third, empty row holds the legends: inside, six curves leave no free corner
    fig, axes = subplots(3, 2, width=11.0, height=8.6, gridspec_kw={"height_ratios": [1, 1, 0.16]})
    dreamer, reference = record["series"]["dreamer"], record["series"]["reference"]
    colors = dict(zip(list(dreamer) + list(reference), PALETTE * 2))
    for label, s in {**dreamer, **reference}.items():
        band_over_seeds(axes[0, 0], s["runs"], "eval_success", label, colors[label])
    for label, s in dreamer.items():
        band_over_seeds(axes[0, 1], s["runs"], "critic_error", label, colors[label])
        band_over_seeds(axes[1, 0], s["runs"], "eval_return", label, colors[label])
        grid, values = curve([rows_of(r) for r in s["runs"]], "train_return")
        measured = np.isfinite(values).any(axis=0)  # no finished training trial at step 0
        grid, values = grid[measured], values[:, measured]
        axes[1, 0].plot(grid, np.nanmean(values, axis=0), color=colors[label], ls="--", lw=1)
        band_over_seeds(axes[1, 1], s["runs"], "recon_loss", label, colors[label])
    axes[0, 0].set_ylabel("evaluation success rate")
    axes[0, 0].set_ylim(-0.03, 1.03)
    for target in record["config"]["targets"].values():
        axes[0, 0].axhline(target, color="0.3", ls=":", lw=1)
    axes[0, 1].axhline(0.0, color="0.3", ls=":", lw=1)
    axes[0, 1].set_ylabel("critic's V(start) - discounted return")
    longest = max(max(r["step"]) for s in dreamer.values() for r in s["runs"])
    axes[0, 0].set_xlim(0, longest)  # SAC at G = 1 ran longer; the comparison is over Dreamer's steps
    axes[0, 0].set_xlabel("real environment steps")
    axes[0, 0].set_title("Against real experience (band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_xlabel("real environment steps")
    axes[0, 1].set_title("The critic on the evaluation's real trials (median over the 20)", fontsize=9)
    axes[1, 0].set_xlabel("real environment steps")
    axes[1, 0].set_ylabel("return per trial")
    axes[1, 1].set_xlabel("real environment steps")
    axes[1, 1].set_ylabel("reconstruction loss")
    axes[1, 1].set_yscale("log")
    axes[1, 0].set_title("solid: evaluation (band: min-max); dashed: training (last 10 trials)",
                         fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()  # every agent, one colour each
    for ax in axes[2]:
        ax.remove()
    legend = fig.add_subplot(axes[0, 0].get_gridspec()[2, :])
    legend.axis("off")
    legend.legend(handles, labels, loc="center", ncol=3, fontsize=8, frameon=False)
    save(fig, path)


# -- the claims (one per observation), with their rule -------------------------------------

def sustained(rows) -> float:
    """The mean success of a run's last ``LAST`` evaluations (the target's "sustained")."""
    return float(np.mean([r["eval_success"] for r in rows[-LAST:]]))


WITHIN_BUDGET = Rule(
    reproduced=Test("every seed's mean of its last {last} evaluations reaches the target and "
                    "its run took at most {budget_cpu_hours:g} CPU-hours",
                    lambda m, last, budget_cpu_hours: all(m["good"]), last=LAST,
                    budget_cpu_hours=BUDGET_CPU_HOURS),
    partly=Test("some seed's", lambda m: any(m["good"])))


def dreamer_keeps_the_target(label, config, rows) -> dict:
    """1, 2. Dreamer's sustained success reaches the target within the CPU budget."""
    kind = config.observation
    target = TARGETS[kind]
    kept = [sustained(r) for r in rows]
    cpu = [r[-1]["cpu_s"] for r in rows]
    good = [k >= target and c <= BUDGET_CPU_HOURS * 3600 for k, c in zip(kept, cpu)]
    best = [max(x["eval_success"] for x in r) for r in rows]
    return claim_by_rule(
        f"From {kind}, Dreamer keeps an evaluation success rate of at least {target} (the mean "
        f"of its last {LAST} evaluations) on the shaped robot maze in every seed, within "
        f"{BUDGET_CPU_HOURS:.0f} CPU-hours per seed.",
        WITHIN_BUDGET, {"good": good},
        f"mean success of the last {LAST} evaluations per seed: {', '.join(f'{k:.2f}' for k in kept)}; "
        f"best evaluation {', '.join(f'{b:.2f}' for b in best)}; {config.total_steps} real steps "
        f"and {', '.join(str(r[-1]['updates']) for r in rows)} updates per run; the budget is "
        f"checked on this machine's CPU-hours per run (machine-dependent, in runtime.measured: "
        f"{'every run within it' if all(c <= BUDGET_CPU_HOURS * 3600 for c in cpu) else 'not every run within it'})")


# (ours) the collapse's cause, written after one exploratory run of each setting on seed 0
# (the first settings fell at step 3856 with the critic's value of the trials' starts 11.5 above
# their real discounted return; V3's kept 1.0 to the end), before the protocol run:
# seeds 1 and 2 are the test, seed 0 repeats the exploration
FALLS_WITH_AN_OVERVALUING_CRITIC = Rule(
    reproduced=Test("the first Dreamer settings fall in most of their runs that reach {threshold}, "
                    "V3's in none, and at every fall the critic's error on the real trials rises",
                    lambda m, threshold: m["former_falls"] > m["former_reached"] / 2
                    and m["v3_falls"] == 0 and m["error_rose_in"] == m["former_falls"], threshold=0.9),
    partly=Test("the falls differ so (the critic's error not rising at every fall)",
                lambda m: m["former_falls"] > m["former_reached"] / 2 and m["v3_falls"] == 0),
    untestable=Test("the first Dreamer settings never reach the threshold (nothing to fall from)",
                    lambda m: m["former_reached"] == 0))


def v3_keeps_what_the_first_settings_lose(series) -> dict:
    """3. (ours) The first Dreamer settings fall after success, with a critic that over-values
    the states the policy then goes to; V3's do not fall."""
    former, v3 = series[FORMER]["collapse"], series["Dreamer, state"]["collapse"]
    error = former["changes"].get("critic_error", {"rose_in": 0, "of": 0, "median_before": None,
                                                   "median_at": None})
    fmt = lambda v: "n/a" if v is None else f"{v:+.2f}"  # noqa: E731
    return claim_by_rule(
        "(ours) Dreamer's fall after success is its critic's: with the first Dreamer settings "
        "(step sizes 1e-4, the slow critic as target) it falls and its critic over-values the "
        "real trials' starts as it does; with DreamerV3's it does not fall.",
        FALLS_WITH_AN_OVERVALUING_CRITIC,
        {"former_reached": former["reached"], "former_falls": former["collapsed"],
         "v3_falls": v3["collapsed"], "error_rose_in": error["rose_in"]},
        f"the first Dreamer settings: {former['collapsed']} of the {former['reached']} runs that reached "
        f"0.9 fell ({former['recovered']} came back); the critic's error on the real trials "
        f"(its V of each start minus the trial's discounted return, median) "
        f"{fmt(error['median_before'])} before the fall and {fmt(error['median_at'])} at it, higher "
        f"in {error['rose_in']} of {error['of']} falls; V3's settings: {v3['collapsed']} of the "
        f"{v3['reached']} that reached 0.9 fell")


EXPERIMENT = Experiment(
    name="dreamer_robot", report_figure="— (Dreamer)", group="robot",
    title="Dreamer from state and from pixels on the pymunk robot, beside MBPO and SAC",
    run=run, plot=plot, add_arguments=add_arguments, minutes=240,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
