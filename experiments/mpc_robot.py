"""Planning at every step: CEM and random-shooting MPC with the learned ensemble, against
MBPO and SAC on the pymunk robot (issue 8; the background notes, Parts 2 and 13).

The same Dyna loop with N = 0 hypothetical experiences: the learner's ``act`` is a
search through the world model (``dyna_robot/mpc``), the model is learned from real
steps as in MBPO (refitted every 250 steps). MBPO and SAC are the runs of
``mbpo_robot`` (same seeds, same world), read from ``runs/mbpo_robot/`` in the output
folder, or else from ``figures/runs/mbpo_robot/``.

Claim tested (the notes'): with a learned model, planning at every step (CEM-MPC)
reaches a success rate of 0.9 in fewer real steps than model-free SAC.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.mpc import MPCConfig
from dyna_robot.mpc.run import QUICK
from dyna_robot.robot.multi_seed import (columns, finished_runs_dir, plot_success, run_agents, seeds_of,
                                         steps_to, timing_of, with_timing)
from dyna_robot.infra.plotting import save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments, load_records

THRESHOLD = 0.9
# MPC's own settings: its search costs (candidates x horizon x iterations) model passes
# per step, so its world model is smaller than MBPO's (DEVIATION: 3 x 64, CPU budget)
MPC = dict(model_hidden=64, model_layers=3, eval_episodes=5)


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help="seeds per planner (default 3; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run (default 3000)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def mbpo_and_sac(seeds, args) -> dict:
    """The finished runs of mbpo_robot for these seeds, by agent (empty where missing)."""
    folder = finished_runs_dir(args, "mbpo_robot") / "sweep"
    out: dict[str, list] = {}
    for record in load_records(folder).values():
        spec = record["config"]
        if record["seed"] in seeds and spec["label"] in ("MBPO", "SAC, G = 1"):
            out.setdefault(spec["label"], []).append(record["result"]["rows"])
    return out


# -- the claim, with its rule ---------------------------------------------------------------

FEWER_STEPS_THAN_SAC = Rule(
    reproduced=Test("SAC's runs are here and every CEM run gets there in fewer median steps than SAC",
                    lambda m: m["sac"] is not None and m["cem_all"] and m["cem"] < m["sac"]),
    partly=Test("some CEM run gets there (every CEM run, where SAC's runs are not here)",
                lambda m: m["cem_any"] if m["sac"] is not None else m["cem_all"]))


def planning_beats_sac(rows) -> dict:
    """CEM-MPC reaches 0.9 in fewer real steps than SAC."""
    reach = {k: steps_to(v, THRESHOLD) for k, v in rows.items()}

    def med(k):
        return float(np.median(reach[k][0]))

    def describe(k):
        s, hit = reach[k]
        return f"{k}: " + ", ".join(f"{x:.0f}" + ("" if h else "+") for x, h in zip(s, hit)) + f" (median {med(k):.0f})"

    has_sac = "SAC, G = 1" in rows
    if has_sac:
        evidence = (f"real steps to a success rate of {THRESHOLD}: " + "; ".join(describe(k) for k in rows)
                    + "; '+': never got there (its last step)")
    else:
        evidence = (f"{describe('CEM-MPC')}; {describe('random-shooting MPC')}; SAC's runs of "
                    f"mbpo_robot are not here (run it first) -- partly at best")
    return claim_by_rule(
        "With a learned model, planning at every step (CEM-MPC) reaches a success rate of 0.9 in "
        "fewer real steps than model-free SAC.", FEWER_STEPS_THAN_SAC,
        {"cem_all": reach["CEM-MPC"][1].all(), "cem_any": reach["CEM-MPC"][1].any(),
         "cem": med("CEM-MPC"), "sac": med("SAC, G = 1") if has_sac else None},
        evidence)


def run(args) -> dict:
    seeds = seeds_of(args)
    base = {**MPC, **sized(args, quick=dict(QUICK, total_steps=200), full={}), "device": args.device}
    steps = args.steps if args.steps is not None else (base.get("total_steps") or 3000)
    base["total_steps"] = steps
    configs = {"CEM-MPC": MPCConfig(**base, planner="cem"),
               "random-shooting MPC": MPCConfig(**base, planner="random")}
    rows = run_agents("mpc_robot", configs, seeds, args, args.quick)
    rows.update(mbpo_and_sac(seeds, args))
    claims = [planning_beats_sac(rows)]
    series = {label: {"runs": columns(v, ("step", "eval_success"))} for label, v in rows.items()}
    return {"series": series, "claims": claims, "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "threshold": THRESHOLD}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    plot_success(axes[0], with_timing(record), record["config"]["threshold"])
    axes[0, 0].set_title("MPC against MBPO and SAC (mean, band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_title("Against compute", fontsize=9)
    save(fig, path)


EXPERIMENT = Experiment(
    name="mpc_robot", report_figure="— (MPC)", group="robot",
    title="CEM and random-shooting MPC with the learned ensemble against MBPO and SAC",
    run=run, plot=plot, add_arguments=add_arguments, minutes=30, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
