"""What happens when SAC's success on the robot falls after it has been reached ("the
collapse after success ... is a finding to explain, not to hide: measure what
changes when it happens").

In ``mbpo_robot`` every run of SAC at one update per step (10 of 10) sustains 0.9 and
then falls to 0.5 or under, all between steps 3234 and 4203, and comes back; the logs
show that the training trials keep succeeding and the temperature only follows its
trend, and those runs keep only their final checkpoint, so a fall cannot be replayed.
This experiment runs the same 10 runs again (the same configuration and seeds, so the
same numbers: checked against ``mbpo_robot``'s runs where they are here) with
``log_trials``: every evaluation keeps each of its 20 trials' end (``robot.trial_record``):
the cell, its distance to G, the speed, the push, the bumps, and the critic's Q(s, a) at
the start and at the end beside the most a trial from there can still return.

At each run's first fall (``analysis.collapse``) it compares the fall's evaluation with the
last one before it at the threshold. Claims tested (ours: hypotheses, the first from the
one replay ``mbpo_robot`` made, of MBPO's seed 1; the second and third written after a
first look at these runs' falls, so they are descriptions checked on every run, not
predictions):
1. the failed trials of a fall end in one place: the most common end cell holds at
   least half of them (an attractor, not a policy lost everywhere);
2. the mean action fails on the way in: the failed trials end within one cell of G;
3. the critic over-values where they end: its Q(s, a) there exceeds the most any trial
   from there can return (``robot.trial_record.best_return``), so the critic is wrong, not only
   the mean action.
"""

from __future__ import annotations

import json

import numpy as np

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.mbpo_comparison import SAC_1, agents
from dyna_robot.infra.rules import Rule, Test, claim_by_rule
from dyna_robot.infra.sweep import add_sweep_arguments, load_records
from dyna_robot.analysis.collapse import COLLAPSE_BELOW, collapse_of
from dyna_robot.analysis.failures import NEAR_G, failure_summary
from dyna_robot.infra.robot_runs import finished_runs_dir, run_agents, run_dir_of, seeds_of
from dyna_robot.robot.evaluation_protocol import SAC_SEED_FACTOR, SEEDS, THRESHOLD

AGENT = SAC_1
# DEVIATION (our rule): "one place" = the most common end cell of the failed trials holds
# at least half of them; a claim holds when it holds in a majority of the falls
ONE_PLACE = 0.5


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"runs (default {SEEDS * SAC_SEED_FACTOR}, as mbpo_robot's SAC at G = 1; 1 with --quick)")
    parser.add_argument("--steps", type=int, default=None,
                        help="real steps (default 6000 + 10 000, as mbpo_robot's)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def evaluations(args, seed: int) -> list[dict]:
    """A run's trials.jsonl: one {"step", "trials"} per evaluation."""
    path = run_dir_of(args, "robot_collapse", AGENT, seed) / "trials.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()]


def same_as_mbpo_robot(args, config, seeds, rows) -> dict:
    """Each run's evaluation successes against mbpo_robot's run of the same seed and
    configuration (without log_trials), where that run is here."""
    mine = {k: v for k, v in config.to_dict().items() if k != "log_trials"}
    theirs = {}
    for record in load_records(finished_runs_dir(args, "mbpo_robot") / "sweep").values():
        spec = record["config"]
        their = {k: v for k, v in spec["config"].items() if k != "log_trials"}
        if spec["label"] == AGENT and their == mine:
            theirs[record["seed"]] = [r["eval_success"] for r in record["result"]["rows"]]
    compared = [s for s in seeds if s in theirs]
    same = [s for s, r in zip(seeds, rows) if s in theirs and theirs[s] == [x["eval_success"] for x in r]]
    return {"compared": compared, "identical": same}


def at_the_fall(args, seed: int, rows: list[dict]) -> dict | None:
    """The fall's evaluation against the last one before it at the threshold."""
    fall = collapse_of(rows)
    if fall is None or fall["collapse_step"] is None:
        return None
    by_step = {e["step"]: e["trials"] for e in evaluations(args, seed)}
    steps = [r["step"] for r in rows]
    i = steps.index(fall["collapse_step"])
    before = max(j for j in range(i) if rows[j]["eval_success"] >= THRESHOLD)
    summary = failure_summary(by_step[steps[i]])
    return {"seed": seed, "peak_step": fall["peak_step"], "fall_step": steps[i], "before_step": steps[before],
            "success_before": rows[before]["eval_success"], "success_at": rows[i]["eval_success"],
            "recovered": fall["recovered"], "at": summary,
            "before": failure_summary(by_step[steps[before]]),
            # the critic's Q where each trial started, before and at the fall (medians)
            "start_q_before": float(np.median([t["start_q"] for t in by_step[steps[before]]])),
            "start_q_at": float(np.median([t["start_q"] for t in by_step[steps[i]]])),
            "failed_trials": [{k: t.get(k) for k in ("start", "end_cell", "end_position", "end_action", "end_q",
                                                     "end_best_return", "end_distance")}
                              for t in by_step[steps[i]] if not t["success"]],
            # the mean action where the trials ended, before (its last step into G) and at the fall
            "push_before": float(np.median([t["end_push"] for t in by_step[steps[before]]])),
            "push_at": float(np.median([t["end_push"] for t in by_step[steps[i]] if not t["success"]] or [np.nan]))}


def run(args) -> dict:
    seeds = seeds_of(args, full=SEEDS, times=SAC_SEED_FACTOR)
    config = agents(args)[AGENT]
    config = type(config).from_dict({**config.to_dict(), "log_trials": True})
    rows = run_agents("robot_collapse", {AGENT: config}, seeds, args, args.quick)[AGENT]
    falls = [f for f in (at_the_fall(args, s, r) for s, r in zip(seeds, rows)) if f is not None]
    failed = [f for f in falls if f["at"]["failed"]]
    one_place = [f for f in failed if f["at"]["failed_common_end"]["share"] >= ONE_PLACE]
    near_g = [f for f in failed if f["at"]["failed_near_g"] >= 0.5]
    over = [f for f in failed if f["at"]["failed_end_q"] is not None
            and f["at"]["failed_end_q"] > f["at"]["failed_best_return"]]
    ends = "; ".join(f"seed {f['seed']} at step {f['fall_step']} ({f['success_before']:.2f} -> {f['success_at']:.2f}): "
                     f"{f['at']['failed']} failed, {f['at']['failed_common_end']['share']:.0%} of them at "
                     f"{tuple(f['at']['failed_common_end']['cell'])}, median {f['at']['failed_end_distance']:.0f} "
                     f"cells from G, speed {f['at']['failed_end_speed']:.2f}, push {f['at']['failed_end_push']:.2f}"
                     for f in failed)
    values = "; ".join(f"seed {f['seed']}: Q at the failed ends {f['at']['failed_end_q']:.2f}, the most a trial "
                       f"from there returns {f['at']['failed_best_return']:.2f}" for f in failed)
    measured = {"falls": len(falls), "one_place": len(one_place), "near_g": len(near_g), "over": len(over)}
    fell = f"{len(falls)} of {len(seeds)} runs fell from {THRESHOLD} to {COLLAPSE_BELOW} or under"
    claims = [
        claim_by_rule("(ours) The failed trials of a fall after success end in one place: an attractor, "
                      "not a policy lost everywhere.", ATTRACTOR, measured,
                      f"{fell}; in {len(one_place)} the most common end holds >= {ONE_PLACE:.0%}; {ends}"),
        claim_by_rule("(ours) The mean action fails on the way in: the failed trials of a fall end within "
                      "one cell of G.", NEXT_TO_G, measured,
                      f"{fell}; in {len(near_g)} at least half of the failed trials end within {NEAR_G:.0f} "
                      "cell of G"),
        claim_by_rule("(ours) The critic over-values where the failed trials end: its Q there exceeds the "
                      "most a trial from there can return.", OVER_VALUED, measured,
                      f"over-valued in {len(over)} of {len(falls)} falls; {values}")]
    return {"series": {"runs": [{"seed": s, "step": [x["step"] for x in r],
                                 "eval_success": [x["eval_success"] for x in r],
                                 "train_success": [x["train_success"] for x in r]} for s, r in zip(seeds, rows)],
                       "falls": falls,
                       # the logging changes no number: the runs against mbpo_robot's of the same seeds
                       "same_as_mbpo_robot": same_as_mbpo_robot(args, config, seeds, rows)},
            "claims": claims,
            "config": {"agent": AGENT, "seeds": seeds, "eval_episodes": config.eval_episodes,
                       "start": config.start, "eval_starts": config.eval_starts, "threshold": THRESHOLD,
                       "below": COLLAPSE_BELOW, "one_place": ONE_PLACE, "agents": {AGENT: config.to_dict()}}}


def plot(record, path):
    fig, axes = subplots(1, 2, width=11.0, height=4.0)
    ax = axes[0, 0]
    falls = {f["seed"]: f for f in record["series"]["falls"]}
    for color, r in zip(PALETTE * 4, record["series"]["runs"]):
        ax.plot(r["step"], r["eval_success"], color=color, lw=1, alpha=0.8)
        if r["seed"] in falls:
            f = falls[r["seed"]]
            ax.plot([f["fall_step"]], [f["success_at"]], "v", color=color)
    ax.axhline(record["config"]["threshold"], color="grey", ls=":", lw=1)
    ax.set_xlabel("real environment steps")
    ax.set_ylabel("evaluation success (20 spread starts)")
    ax.set_title(f"{record['config']['agent']}: each run, its first fall marked", fontsize=9)
    ax = axes[0, 1]
    for color, f in zip(PALETTE * 4, record["series"]["falls"]):
        trials = f["failed_trials"]
        if trials:
            ax.scatter([t["end_best_return"] for t in trials], [t["end_q"] for t in trials], s=10,
                       color=color, label=f"seed {f['seed']}")
    lims = ax.get_xlim()
    ax.plot(lims, lims, color="grey", lw=1, ls=":")
    ax.set_xlabel("the most a trial from the end can return")
    ax.set_ylabel("the critic's Q at the failed trial's end")
    ax.set_title("At the fall: failed trials' ends (above the dotted line: over-valued)", fontsize=9)
    if record["series"]["falls"]:
        ax.legend(fontsize=7)
    save(fig, path)


ATTRACTOR = Rule(
    reproduced=Test("in a majority of the falls the most common end cell holds at least "
                    "{share:.0%} of the failed trials", lambda m, share: m["one_place"] > m["falls"] / 2,
                    share=ONE_PLACE),
    partly=Test("in some falls", lambda m: m["one_place"] > 0),
    untestable=Test("no run fell", lambda m: m["falls"] == 0))

NEXT_TO_G = Rule(
    reproduced=Test("in a majority of the falls at least half of the failed trials end within "
                    "{near:.0f} cell of G", lambda m, near: m["near_g"] > m["falls"] / 2, near=NEAR_G),
    partly=Test("in some falls", lambda m: m["near_g"] > 0),
    untestable=Test("no run fell", lambda m: m["falls"] == 0))

OVER_VALUED = Rule(
    reproduced=Test("in a majority of the falls the critic's median Q at the failed ends exceeds the "
                    "median of the most a trial from there can return", lambda m: m["over"] > m["falls"] / 2),
    partly=Test("in some falls", lambda m: m["over"] > 0),
    untestable=Test("no run fell", lambda m: m["falls"] == 0))


EXPERIMENT = Experiment(
    name="robot_collapse", report_figure="— (SAC)", group="robot",
    title="What happens when SAC's success on the robot falls after it has been reached",
    run=run, plot=plot, add_arguments=add_arguments, minutes=25, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
