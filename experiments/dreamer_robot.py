"""Dreamer on the pymunk robot, from state and from pixels, beside MBPO and SAC (issue 9;
Hafner et al. 2020, DreamerV3 2023).

The report's Dyna loop once more, with Dreamer's parts (``dyna_robot/dreamer``): real
steps fill a replay of sequences; after every real step the RSSM world model takes one
update on 16 replayed sequences of 32 steps, and from 256 of that batch's posterior
states the actor imagines 15 steps in latent space; actor and critic learn from the
imagined trajectories only (lambda-returns, the actor by backpropagation through the
learned dynamics). The world is the shared robot world (``dyna_robot/robot``), as MBPO's (issue 7): the report's Fig. 2 maze as the
continuous robot, smooth distance shaping, action noise 0.1; success = reaching G within
200 steps, 10 evaluation trials with the mean action every 500 real steps. From state:
2 seeds of 6000 real steps (as MBPO's runs); from pixels: 1 seed of 3000 (an update from
pixels costs twice one from state, and the budget of this 2-core machine is hours).

Targets tested (the issue's):
1. from state, an evaluation success rate of at least 0.9, within a stated CPU budget
   (aim: at most 3 CPU-hours per seed);
2. from pixels (32 x 32), at least 0.8, within the budget.
MBPO and SAC come from ``mbpo_robot``'s committed results (the same world and seeds).
"""

from __future__ import annotations

import json

import numpy as np

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.run import QUICK
from dyna_robot.infra.experiment import FIGURES_DIR, Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.robot.multi_seed import (TIMING_KEYS, columns, curve, run_agents, rows_of, seeds_of,
                                         steps_to, timing_of)
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments

TARGETS = {"state": 0.9, "pixels": 0.8}
BUDGET_CPU_HOURS = 3.0  # per seed, the aim
KEYS = ("step", "updates", "eval_success", "eval_return", "train_success",
        "train_return", "model_loss", "recon_loss", "reward_loss", "kl", "critic_loss",
        "imagined_return", "entropy")


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help="seeds from state (default 2; 1 with --quick)")
    parser.add_argument("--pixel-seeds", type=int, default=1,
                        help="seeds from pixels (default 1: a pixel run costs about an hour here)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run from state (default 6000)")
    parser.add_argument("--pixel-steps", type=int, default=None,
                        help="real steps per run from pixels (default 3000: an update from pixels "
                             "costs twice one from state)")
    parser.add_argument("--observations", default="state,pixels",
                        help="comma-separated: state, pixels (default both)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def agents(args) -> dict[str, DreamerConfig]:
    base = {**sized(args, quick=dict(QUICK), full={}), "device": args.device}
    if args.steps is not None:
        base["total_steps"] = args.steps
    kinds = [k.strip() for k in args.observations.split(",") if k.strip()]
    bad = set(kinds) - set(TARGETS)
    if bad or not kinds:
        raise ValueError(f"--observations takes state and/or pixels, got {args.observations!r}")
    steps = {"state": base.get("total_steps", 6000),
             "pixels": args.pixel_steps if args.pixel_steps is not None else base.get("total_steps", 3000)}
    return {f"Dreamer, {kind}": DreamerConfig(**{**base, "total_steps": steps[kind]}, observation=kind)
            for kind in kinds}


def mbpo_reference() -> dict:
    """MBPO and SAC's curves from ``mbpo_robot``'s committed JSON (empty if not run): the
    same world, evaluation and seeds 0-2 (their runs are not repeated here)."""
    path = FIGURES_DIR / "mbpo_robot.json"
    if not path.exists():
        return {}
    series = json.loads(path.read_text())["series"]
    # without measured times (a record written before they moved to runtime holds them)
    return {label: {**s, "runs": [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in s["runs"]]}
            for label, s in series.items() if label in ("MBPO", "SAC, G = 10", "SAC, G = 1")}


# -- the claims (one per observation), with their rule -------------------------------------

def _within_budget(m, budget_cpu_hours):
    """Per seed: it got to the target and its whole run took at most the budget."""
    return np.asarray(m["hit"]) & np.array([c <= budget_cpu_hours * 3600 for c in m["cpu_s"]])


WITHIN_BUDGET = Rule(
    reproduced=Test("every seed gets there within the budget ({budget_cpu_hours:g} CPU-hours)",
                    lambda m, budget_cpu_hours: _within_budget(m, budget_cpu_hours).all(),
                    budget_cpu_hours=BUDGET_CPU_HOURS),
    partly=Test("some", lambda m, budget_cpu_hours: _within_budget(m, budget_cpu_hours).any(),
                budget_cpu_hours=BUDGET_CPU_HOURS))


def dreamer_reaches_the_target(label, config, rows) -> dict:
    """1, 2. Dreamer reaches the target success rate within the CPU budget."""
    kind = config.observation
    target = TARGETS[kind]
    reach, hit = steps_to(rows, target)
    cpu = [r[-1]["cpu_s"] for r in rows]
    best = [max(r["eval_success"] for r in run_rows) for run_rows in rows]
    final = [run_rows[-1]["eval_success"] for run_rows in rows]
    return claim_by_rule(
        f"From {kind}, Dreamer reaches an evaluation success rate of at least {target} on "
        f"the shaped robot maze within {BUDGET_CPU_HOURS:.0f} CPU-hours per seed.",
        WITHIN_BUDGET, {"hit": hit, "cpu_s": cpu},
        f"real steps to {target} per seed: "
        + ", ".join(f"{s:.0f}" + ("" if h else "+ (never)") for s, h in zip(reach, hit))
        + f"; best evaluation {', '.join(f'{b:.1f}' for b in best)}; final "
        f"{', '.join(f'{f:.1f}' for f in final)}; {config.total_steps} real steps and "
        f"{', '.join(str(r[-1]['updates']) for r in rows)} updates per run; the budget is "
        f"checked on this machine's CPU-hours per run (machine-dependent, in runtime.measured: "
        f"{'every run within it' if all(c <= BUDGET_CPU_HOURS * 3600 for c in cpu) else 'not every run within it'})")


def run(args) -> dict:
    if args.pixel_seeds < 1:
        raise ValueError("--pixel-seeds must be >= 1")
    configs = agents(args)
    seeds = {"state": seeds_of(args, full=2), "pixels": [args.seed + i for i in range(args.pixel_seeds)]}
    rows = {}
    for label, config in configs.items():  # each observation with its own seeds, one sweep each
        rows.update(run_agents("dreamer_robot", {label: config}, seeds[config.observation],
                                       args, args.quick))
    claims = [dreamer_reaches_the_target(label, config, rows[label]) for label, config in configs.items()]
    series = {label: {"seeds": seeds[configs[label].observation], "runs": columns(v, KEYS)}
              for label, v in rows.items()}
    return {"series": {"dreamer": series, "reference": mbpo_reference()}, "claims": claims,
            "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "targets": TARGETS, "budget_cpu_hours": BUDGET_CPU_HOURS,
                       "runs_dir": "runs/dreamer_robot"}}


def _plot_runs(ax, runs, key, x, label, color):
    grid, values = curve([rows_of(r) for r in runs], key, x=x)
    measured = np.isfinite(values).any(axis=0)  # e.g. no loss before the first update
    grid, values = grid[measured], values[:, measured]
    band(ax, grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0), np.nanmax(values, axis=0),
         f"{label} ({len(runs)} seeds)", color)


def plot(record, path):
    fig, axes = subplots(2, 2, width=11.0, height=7.5)
    dreamer, reference = record["series"]["dreamer"], record["series"]["reference"]
    colors = dict(zip(list(dreamer) + list(reference), PALETTE * 2))
    for label, s in {**dreamer, **reference}.items():
        _plot_runs(axes[0, 0], s["runs"], "eval_success", "step", label, colors[label])
    for label, s in dreamer.items():
        _plot_runs(axes[0, 1], s["runs"], "eval_success", "updates", label, colors[label])
        _plot_runs(axes[1, 0], s["runs"], "eval_return", "step", f"{label}, evaluation", colors[label])
        grid, values = curve([rows_of(r) for r in s["runs"]], "train_return")
        measured = np.isfinite(values).any(axis=0)  # no finished training trial at step 0
        grid, values = grid[measured], values[:, measured]
        axes[1, 0].plot(grid, np.nanmean(values, axis=0), color=colors[label], ls="--", lw=1,
                        label=f"{label}, training (mean of last 10 trials)")
        _plot_runs(axes[1, 1], s["runs"], "recon_loss", "step", label, colors[label])
    for ax in (axes[0, 0], axes[0, 1]):
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.03, 1.03)
        for target in record["config"]["targets"].values():
            ax.axhline(target, color="0.3", ls=":", lw=1)
    longest = max(max(r["step"]) for s in dreamer.values() for r in s["runs"])
    axes[0, 0].set_xlim(0, longest)  # SAC at G = 1 ran longer; the comparison is over Dreamer's steps
    axes[0, 0].set_xlabel("real environment steps")
    axes[0, 0].set_title("Against real experience (band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_xlabel("updates (world model + actor-critic)")
    axes[0, 1].set_title("Against updates", fontsize=9)
    axes[1, 0].set_xlabel("real environment steps")
    axes[1, 0].set_ylabel("return per trial")
    axes[1, 1].set_xlabel("real environment steps")
    axes[1, 1].set_ylabel("reconstruction loss")
    axes[1, 1].set_yscale("log")
    for ax in axes.flat:
        ax.legend(fontsize=7)
    save(fig, path)


EXPERIMENT = Experiment(
    name="dreamer_robot", report_figure="— (Dreamer)", group="robot",
    title="Dreamer from state and from pixels on the pymunk robot, beside MBPO and SAC",
    run=run, plot=plot, add_arguments=add_arguments, minutes=90, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
