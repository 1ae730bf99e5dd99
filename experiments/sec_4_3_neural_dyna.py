"""Report §4.3: the neural world model inside the Dyna loop, against the lookup-table model.

The report's system of §4: Q-hat a lookup table, the world model a network, both in the
Dyna loop; each real trial's transitions go to the experience file, the network is
trained on them when the trial ends, then N hypothetical experiences from random states
ask the network for next state and reward, tried pairs or not. Walls and obstacles give
reward -1, the goal +1. See ``dyna_robot/report/neural_dyna.py`` for the agents (the
report's network, each sample once and by its §4 procedure, and the lookup-table model).

Claims tested (report §4.3), for each network agent over 100 runs:
1. "During the planning phase after the first 'real world' experience ... The robot is
   oblivious to some of the obstacles and therefore begins planning a route that is
   obscured by an obstacle."
2. "The robot repeatedly tries to move through the object, and repeatedly fails. Each of
   these action-failures are then taught to the world model. The next time ... the world
   model has been corrected in the very locations which are the most critical" ("self
   correcting").
3. "the second 'real world' trial is usually longer than the previous trail,"
4. "however the third trial is usually optimum, or close to optimum."
5. (§4.2) "the system is self correcting with respect to sample size": a short first walk
   gives a worse model after trial 1, and the later trials take that dependence away.
"Usually" is read as "in more than half of the runs", decided on the share's Wilson 95%
interval: wholly above one half, reproduced; wholly below, not reproduced; straddling it,
inconclusive. "Close to optimum" is our threshold, at most 17 steps (the optimum is 14);
the report gives no number. Every verdict is decided on a 95% interval (Wilson for a
share of runs, the bootstrap for a mean or a paired difference over runs).

100 runs per agent (30 before): at 30 a share near one half has a Wilson interval of
about +-17 points and the verdict of one master seed was inside its own noise; 100 runs
cost about 3x as much CPU (57 CPU-s for the four agents at seed 0, against 18; the group of report
experiments has 600 CPU-s).

The package's contrast network (trained to criterion), which the report never ran, runs
through this script's ``run`` in ``experiments/contrast_network.py``, outside `dyna-robot
reproduce`: no verdict here rests on it.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np

from dyna_robot.infra.experiment import UNTESTABLE, Experiment, Progress, claim, main
from dyna_robot.report.neural_dyna import (is_ours, LOOKUP_TABLE, MAX_STEPS, N_PLANNING, REPORT_NETWORK,
                                    REPORT_NETWORK_S4, TRAINED_NETWORK, naming_choices, run_agent)
from dyna_robot.infra.neural_dyna_claims import STORY_KEYS, claim_role, named_claim, story_claims
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, above, all_of, below, claim_by_rule, sized_arg
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, LOOKUP_TABLE, REPORT_NETWORK_S4)
# the package's contrast network, which the report never ran, runs through this script's
# ``run`` in ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`)
CONTRAST_AGENTS = (TRAINED_NETWORK,)
# 100 runs per agent (30 before): a share near one half needs them for a Wilson interval
# of about +-10 points; they cost about 3x the CPU of 30 (see the docstring)
RUNS = 100


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help=f"seeds per agent (default {RUNS}; 4 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 10; 4 with --quick)")
    parser.add_argument("--checkpoint-dir", type=Path, default=None,
                        help="keep each agent's experience file (CSV) and saved state here; "
                             "running the same command again resumes an interrupted run")


def run(args, agents=AGENTS) -> dict:
    runs = sized_arg(args, "runs", quick=4, full=RUNS, least=1)
    n_trials = sized_arg(args, "trials", quick=4, full=10, least=3)
    world = GridWorld(p=1.0, bump_reward=-1.0)  # §4.1: walls and obstacles give -1
    rng = np.random.default_rng(args.seed)
    series, claims = {}, []
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.checkpoint_dir) if args.checkpoint_dir else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        results = {}
        for agent in agents:  # the experience file of report §4, and a state per trial
            stem = re.sub(r"[^a-z0-9]+", "_", agent.short)
            checkpoint = folder / f"{stem}.npz" if args.checkpoint_dir else None
            experience = folder / f"{stem}_experience.csv" if agent.model == "network" else None
            results[agent.label] = run_agent(agent, world, runs, n_trials, rng,
                                             checkpoint=checkpoint, experience_path=experience,
                                             fingerprint={"seed": args.seed, "trials": n_trials,
                                                          "agents": [a.label for a in agents]},
                                             progress=Progress(f"sec_4_3 {agent.short}"))
    for agent in agents:
        result = results[agent.label]
        m = result["measures"]
        entry = {"steps": result["steps"], "truncated": result["truncated"],
                 "greedy_path": m["greedy_path"].T}
        if agent.model == "network":
            # bumps in trial t at pairs the model before trial t (untrained for t = 1)
            # answered wrongly
            before = np.concatenate([m["untrained_wrong"][:1], m["wrong"][:-1]])
            m["ignored_bumps"] = (m["bumps"] * before).sum(axis=(2, 3))
            entry["model_wrong_share"] = m["wrong_share"].T
            entry["bumps_the_model_ignored"] = m["ignored_bumps"].T
            if "training_stops" in result:  # what ended each cyclic training
                entry["training_stops"] = result["training_stops"]
            always = float(world.bumps[world.nonterminal_states].mean())
            story = story_claims(agent.label, result["steps"], m, always, args.seed,
                                 ours=is_ours(agent))
            for key, c in zip(STORY_KEYS, story):  # how network_choices names each
                c["claim_key"] = key
            claims += naming_choices(agent, story + [self_correcting_with_respect_to_sample_size(
                agent.label, result["steps"], m, args.seed, ours=is_ours(agent))])
        series[agent.label] = entry
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "planning_per_trial": N_PLANNING,
                       "max_steps_per_trial": MAX_STEPS, "optimum": shortest_path_length(dyna_maze()),
                       "agents": [vars(a) for a in agents], "world": "Fig. 2 maze, P = 1, bump -1"}}


def plot(record, path):
    series = record["series"]
    short = {a["label"]: a["short"] for a in record["config"]["agents"]}  # legend names
    fig, axes = subplots(1, 3, width=15.0, height=4.4)
    for color, (label, s) in zip(PALETTE, series.items()):
        label = short.get(label, label)
        for ax, key in ((axes[0, 0], "steps"), (axes[0, 1], "greedy_path")):
            v = np.asarray([[np.nan if x is None else x for x in row] for row in s[key]], dtype=float)
            v = np.where(np.isfinite(v), v, MAX_STEPS)  # a looping greedy path drawn at the cap
            trials = np.arange(1, v.shape[1] + 1)
            lo, hi = np.nanpercentile(v, [25, 75], axis=0)
            band(ax, trials, np.nanmedian(v, axis=0), lo, hi, label, color)
        if "model_wrong_share" in s:
            v = np.asarray(s["model_wrong_share"], dtype=float)
            trials = np.arange(1, v.shape[1] + 1)
            lo, hi = np.percentile(v, [25, 75], axis=0)
            band(axes[0, 2], trials, np.median(v, axis=0), lo, hi, label, color)
    optimum = record["config"]["optimum"]
    for ax, title in ((axes[0, 0], "steps per trial"),
                      (axes[0, 1], "greedy path S -> G after the trial (looping: drawn at the cap)")):
        ax.axhline(optimum, color="0.3", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_title(title, fontsize=9)
    axes[0, 2].set_title("share of (state, action) pairs the network answers wrongly", fontsize=9)
    axes[0, 2].set_xlabel("trial")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    runs = len(next(iter(series.values()))["steps"])
    fig.suptitle(f"§4.3: the neural world model in the Dyna loop ({runs} runs each; line: median, "
                 "band: 25-75%)", fontsize=10)
    save(fig, path)


# -- the claims of this script beyond the four §4.3 ones (``infra/neural_dyna_claims.py``) --

# report §4.2: "the number of samples shown to the network is determined by the (initially
# random) walk of robot. The number of samples has ranged from 120 to 3360. It will be
# shown later that the system is self correcting with respect to sample size." Read as: a
# short first walk (few samples) gives a worse model after trial 1 -- the rank correlation
# over runs of the first walk's length with the model's wrong share after trial 1 is below
# 0 -- and the later trials correct it: the model gets better (its wrong share falls from
# trial 1 to the last, paired over runs) and the correlation after the last trial is weaker
# (|rho| after trial 1 minus |rho| after the last trial, on the same runs, above 0): a
# model that collapses to one answer everywhere loses the correlation too, and is no
# correction. DEVIATION: the report gives no measure; partly where only the first part
# holds.
SAMPLE_SIZE_CORRECTED = Rule(
    reproduced=all_of(
        below("rho_1", 0.0, "after trial 1 the model is worse the shorter the first walk (rank "
                            "correlation below {threshold})"),
        below("fall", 0.0, "the later trials correct it: the wrong share falls (paired difference, "
                           "last trial minus trial 1, below {threshold})"),
        above("weakening", 0.0, "and the correlation after the last trial is weaker (|rho after "
                                "trial 1| - |rho after the last| above {threshold})")),
    partly=below("rho_1", 0.0, "the first walk's length matters after trial 1 (rank "
                               "correlation below {threshold})"))


def self_correcting_with_respect_to_sample_size(name, steps, m, seed, ours=False) -> dict:
    """5. The system is self-correcting with respect to sample size."""
    first_walk, wrong = steps[:, 0].astype(float), m["wrong_share"]  # wrong: (trials, runs)
    tuples = np.cumsum(steps, axis=1)  # the experience file after each trial
    text = named_claim(f"{name}: the system is self-correcting with respect to sample size (the "
                  "first walk's samples, 120 to 3360 in the report).", ours)
    evidence = (f"first walk (the first training set) {int(first_walk.min())} to "
                f"{int(first_walk.max())} samples, median {np.median(first_walk):.0f} (the "
                f"report: 120 to 3360); the experience file after the last trial "
                f"{int(tuples[:, -1].min())} to {int(tuples[:, -1].max())}; the model's wrong "
                f"share median {100 * np.median(wrong[0]):.0f}% after trial 1, "
                f"{100 * np.median(wrong[-1]):.0f}% after trial {wrong.shape[0]}")
    if len(first_walk) < 3:
        return claim(text, UNTESTABLE, evidence + "; fewer than 3 runs: no interval", role=claim_role(ours))
    measured = {"rho_1": intervals.rank_correlation(first_walk, wrong[0], seed),
                "fall": intervals.difference(paired_difference(wrong[-1], wrong[0], seed),
                                             unit="wrong share, last trial minus trial 1"),
                "weakening": intervals.rank_correlation_weakening(first_walk, wrong[0], wrong[-1],
                                                                  seed)}
    rho_last = intervals.rank_correlation(first_walk, wrong[-1], seed)
    return claim_by_rule(text, SAMPLE_SIZE_CORRECTED, measured,
                         evidence + f"; rank correlation of the first walk's length with the wrong "
                         f"share after trial 1 {intervals.describe(measured['rho_1'])}, after trial "
                         f"{wrong.shape[0]} {intervals.describe(rho_last)}", measure="rho_1",
                         role=claim_role(ours))


EXPERIMENT = Experiment(
    name="sec_4_3_neural_dyna", report_figure="§4.3 (no figure)",
    title="Neural world model in the Dyna loop against the lookup-table model", run=run,
    plot=plot, add_arguments=add_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
