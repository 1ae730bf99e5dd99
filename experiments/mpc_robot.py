"""Planning at every step: CEM and random-shooting MPC with the learned ensemble, against
MBPO and SAC on the pymunk robot (the background notes, Parts 2 and 13).

The same Dyna loop with N = 0 hypothetical experiences: the learner's ``act`` is a
search through the world model (``dyna_robot/mpc``), the model is learned from real
steps as in MBPO (refitted every 250 steps). MBPO and SAC are the runs of
``mbpo_robot`` (same seeds, same world), read from ``runs/mbpo_robot/`` in the output
folder, or else from ``figures/runs/mbpo_robot/``.

Runs under the robot evaluation protocol (``robot.evaluation_protocol.ROBOT_PROTOCOL``: random training
starts, 20 spread evaluation starts), 5 seeds per planner; only mbpo_robot's runs of the
same protocol are read (10 seeds of SAC, 5 of MBPO).

Claim tested (the notes'): with a learned model, planning at every step (CEM-MPC)
reaches a sustained success rate of 0.9 in fewer real steps than model-free SAC.
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.mpc import MPCConfig
from dyna_robot.mpc.run import QUICK
from dyna_robot.analysis.curves import columns, timing_of, with_timing
from dyna_robot.infra.run_curves import plot_success
from dyna_robot.infra.robot_runs import finished_runs_dir, run_agents, seeds_of
from dyna_robot.analysis.over_seeds import (describe_interval, ratio_of_medians, reach as sustained,
                                            summary)
from dyna_robot.robot.evaluation_protocol import (HOLD, SAC_SEED_FACTOR, SEEDS, THRESHOLD,
                                                  protocol_settings)
from dyna_robot.infra.plotting import save, subplots
from dyna_robot.infra.sweep import add_sweep_arguments, load_records

# MPC's own settings: its search costs (candidates x horizon x iterations) model passes
# per step, so its world model is smaller than MBPO's (DEVIATION: 3 x 64, CPU budget).
# Its evaluation trials are the protocol's 20 (they were 5 before the protocol).
MPC = dict(model_hidden=64, model_layers=3)


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help=f"seeds per planner (default {SEEDS}; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None, help="real steps per run (default 3000)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def mbpo_and_sac(seeds, args) -> tuple[dict, dict]:
    """The finished runs of mbpo_robot for these seeds ({label: seeds}), by agent (empty
    where missing), and each agent's budget (real steps). Only runs under this run's
    protocol (start, evaluation starts and trials): a run evaluated otherwise measures
    another success rate."""
    folder = finished_runs_dir(args, "mbpo_robot") / "sweep"
    protocol = protocol_settings(args.quick)
    out: dict[str, list] = {}
    budget: dict[str, int] = {}
    for record in sorted(load_records(folder).values(), key=lambda r: r["seed"]):
        spec = record["config"]
        label, config = spec["label"], spec["config"]
        if (label in seeds and record["seed"] in seeds[label]
                and all(config.get(k) == v for k, v in protocol.items())):
            out.setdefault(label, []).append(record["result"]["rows"])
            budget[label] = config["total_steps"]
    return out, budget


def run(args) -> dict:
    seeds = seeds_of(args, full=SEEDS)
    base = {**MPC, **sized(args, quick=dict(QUICK, total_steps=200), full={}),
            **protocol_settings(args.quick), "device": args.device}
    steps = args.steps if args.steps is not None else (base.get("total_steps") or 3000)
    base["total_steps"] = steps
    configs = {"CEM-MPC": MPCConfig(**base, planner="cem"),
               "random-shooting MPC": MPCConfig(**base, planner="random")}
    rows = run_agents("mpc_robot", configs, seeds, args, args.quick)
    budget = {k: c.total_steps for k, c in configs.items()}
    sac_seeds = seeds_of(args, full=SEEDS, times=SAC_SEED_FACTOR)  # as mbpo_robot runs them
    theirs, their_budget = mbpo_and_sac({"MBPO": seeds, "SAC, G = 1": sac_seeds}, args)
    rows.update(theirs)
    budget.update(their_budget)
    claims = [planning_beats_sac(rows, budget, args.seed)]
    series = {label: {"runs": columns(v, ("step", "eval_success")),
                      "summary": summary(v, budget[label], args.seed)} for label, v in rows.items()}
    return {"series": series, "claims": claims, "timing": timing_of(rows),
            "config": {"agents": {k: c.to_dict() for k, c in configs.items()}, "seeds": seeds,
                       "eval_episodes": base["eval_episodes"], "start": base["start"],
                       "eval_starts": base["eval_starts"], "threshold": THRESHOLD, "hold": HOLD}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    plot_success(axes[0], with_timing(record), record["config"]["threshold"])
    axes[0, 0].set_title("MPC against MBPO and SAC (mean, band: min-max over seeds)", fontsize=9)
    axes[0, 1].set_title("Against compute", fontsize=9)
    save(fig, path)


# -- the claim, with its rule ---------------------------------------------------------------

# DEVIATION (our rule; the notes give no test): as mbpo_robot's claim 1, the ratio of
# medians CEM / SAC decides, and its bootstrap interval must lie below 1 for
# "reproduced"; every CEM run must sustain 0.9, so that its steps are exact and SAC's
# budgets only lower bounds.
FEWER_STEPS_THAN_SAC = Rule(
    reproduced=Test("SAC's runs are here, every CEM run sustains it and the ratio of medians CEM / SAC "
                    "and its interval lie below 1",
                    lambda m: m["sac"] is not None and m["cem_all"] and m["ratio"] < 1 and m["below_1"]),
    partly=Test("every CEM run sustains it and the ratio is below 1 (its interval reaching 1), or "
                "every CEM run sustains it where SAC's runs are not here",
                lambda m: m["cem_all"] and (m["sac"] is None or m["ratio"] < 1)),
    untestable=Test("SAC's runs are here but either agent has a single run (no interval)",
                    lambda m: m["sac"] is not None and m["no_interval"]))


def planning_beats_sac(rows, budget, seed) -> dict:
    """CEM-MPC sustains 0.9 in fewer real steps than SAC."""
    reach = {k: sustained(v, budget[k]) for k, v in rows.items()}

    def med(k):
        return float(np.median(reach[k][0]))

    def describe(k):
        s, hit = reach[k]
        return f"{k}: " + ", ".join(f"{x:.0f}" + ("" if h else "+") for x, h in zip(s, hit)) + f" (median {med(k):.0f})"

    has_sac = "SAC, G = 1" in rows
    ratio = ratio_of_medians(reach["CEM-MPC"][0], reach["SAC, G = 1"][0], seed) if has_sac else None
    sustained_text = (f"real steps to a sustained success rate of {THRESHOLD} (the first evaluation after "
                      f"which it stays there for {HOLD} more)")
    if has_sac:
        evidence = (f"{sustained_text}: " + "; ".join(describe(k) for k in rows)
                    + f"; ratio of medians CEM-MPC / SAC (G = 1) {describe_interval(ratio, 2)}; "
                      "'+': never sustained it (its budget, a lower bound)")
    else:
        evidence = (f"{sustained_text}: {describe('CEM-MPC')}; {describe('random-shooting MPC')}; SAC's "
                    f"runs of mbpo_robot under this protocol are not here (run it first) -- partly at best")
    return claim_by_rule(
        "With a learned model, planning at every step (CEM-MPC) sustains a success rate of 0.9 in "
        "fewer real steps than model-free SAC.", FEWER_STEPS_THAN_SAC,
        {"cem_all": reach["CEM-MPC"][1].all(), "sac": med("SAC, G = 1") if has_sac else None,
         "ratio": ratio["ratio"] if has_sac else None,
         "below_1": has_sac and ratio["ci"] is not None and ratio["ci"][1] < 1,
         "no_interval": has_sac and ratio["ci"] is None},
        evidence)


EXPERIMENT = Experiment(
    name="mpc_robot", report_figure="— (MPC)", group="robot",
    title="CEM and random-shooting MPC with the learned ensemble against MBPO and SAC",
    run=run, plot=plot, add_arguments=add_arguments, minutes=40, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
