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
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.stats import intervals
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.rules import Rule, Test, above, all_of, below, claim_by_rule, sized_arg
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, LOOKUP_TABLE, REPORT_NETWORK_S4)
# the package's contrast network, which the report never ran, runs through this script's
# ``run`` in ``experiments/contrast_network.py`` (outside `dyna-robot reproduce`)
CONTRAST_AGENTS = (TRAINED_NETWORK,)
CLOSE = 17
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


# -- the claims, each with its rule ---------------------------------------------------------

def _named(name: str, ours: bool) -> str:
    return f"(ours) {name}" if ours else name


def _role(ours: bool):
    return "ours" if ours else None


def _mean(values, seed: int, unit: str) -> dict:
    """The bootstrap mean of per-run values; with fewer than 2 runs (a --quick run) the one
    value as an exact number, which a rule reads as "too few runs" (untestable)."""
    values = np.asarray(values, dtype=float)
    if values.size >= 2:
        return intervals.mean(values, seed, unit=unit)
    return intervals.exact(values[0] if values.size else np.nan, unit=unit, why="fewer than 2 runs")


TOO_FEW = Test("fewer than {least} runs give the measure", lambda m, least: m["runs"] < least, least=2)

# report §4.3: "During the planning phase after the first 'real world' experience the
# behavior of the robot usually indicates that the system has not adequately learned the
# proper world model. The robot is oblivious to some of the obstacles ... The robot
# repeatedly tries to move through the object, and repeatedly fails."
# "usually": in more than half of the runs (the share's Wilson interval wholly above 0.5);
# "repeatedly": at least 2 bumps in trial 2 at pairs the model after trial 1 got wrong;
# "some of the obstacles": a model no better than "the robot always moves" (it knows no
# obstacle) is not the report's, and makes the claim not reproduced.
# DEVIATION: "repeatedly" as >= 2 bumps, and a partly verdict for runs that bump into an
# ignored obstacle but not repeatedly, are ours; the report gives no number.
def oblivious_rule(always_moves: float) -> Rule:
    """The rule of claim 1; ``always_moves``: the share of the maze's pairs that "the robot
    always moves" answers wrongly, the precondition's threshold."""
    def no_better(m, always):
        low, high = m["wrong"]["interval"]
        return True if low >= always else False if high < always else None
    return Rule(
        reproduced=above("repeated", 0.5, "the robot bumps >= 2 times in trial 2 at pairs the "
                         "model got wrong in more than {threshold:.0%} of the runs"),
        partly=above("hit", 0.5, "it bumps there at least once in more than {threshold:.0%} "
                     "of the runs"),
        unless=Test("the model after trial 1 is no better than 'always moves' (the interval of "
                    "its mean wrong share is not wholly below {always:.1%})", no_better,
                    bounds=(("wrong", always_moves),), always=always_moves))


def the_model_ignores_some_obstacles(name, m, always_moves_share, seed, ours=False) -> dict:
    """1. The model ignores some obstacles, and the robot runs into them."""
    # in trial 2 the robot runs, repeatedly, into obstacles the model (after trial 1) did
    # not know: bumps at pairs the model answered "moves". A model that ignores every
    # obstacle ("always moves") is not the report's "oblivious to some".
    ignored = m["ignored_bumps"][1]  # bumps in trial 2 at pairs the model got wrong
    hit = ignored > 0
    median_ignored = np.median(ignored[hit]) if hit.any() else 0
    measured = {"repeated": intervals.share(ignored >= 2), "hit": intervals.share(hit),
                "wrong": _mean(m["wrong_share"][0], seed, "share of pairs")}
    return claim_by_rule(
        _named(f"{name}: the model ignores some obstacles, so in the next trial the robot runs "
               "into them repeatedly.", ours),
        oblivious_rule(always_moves_share), measured,
        f"in trial 2 the robot bumps where the model of trial 1 said it would move in "
        f"{100 * hit.mean():.0f}% of runs ({intervals.describe(measured['hit'])}), at least "
        f"twice in {100 * np.mean(ignored >= 2):.0f}%, a median {median_ignored:.0f} times in "
        f"the runs that bump there; after trial 1 the model answers a mean "
        f"{intervals.describe(measured['wrong'])} of the pairs wrongly, 'the robot always "
        f"moves' {100 * always_moves_share:.0f}%", measure="repeated", role=_role(ours))


# report §4.3: "Each of these action-failures are then taught to the world model. The next
# time the robot enters the planning phase, the world model has been corrected in the very
# locations which are the most critical" -- per run, the share of the model's wrong
# answers at pairs the robot bumped into in trial 2 that are right after trial 2, against
# the same share at its other wrong answers (a paired difference over runs).
# DEVIATION: "has been corrected" read as most of them (a mean share above 50%) is ours;
# corrected there more than elsewhere, but not most, is partly.
SELF_CORRECTING = Rule(
    reproduced=all_of(above("there", 0.5, "a mean of more than {threshold:.0%} are corrected "
                            "where it bumped"),
                      above("more", 0.0, "more than elsewhere (paired difference over runs "
                            "above {threshold})")),
    partly=above("more", 0.0, "more than elsewhere (paired difference above {threshold})"),
    untestable=TOO_FEW)


def the_second_trial_corrects_the_model(name, m, seed, ours=False) -> dict:
    """2. The second trial corrects the model where the robot bumped (self-correcting)."""
    wrong1, wrong2, bumps2 = m["wrong"][0], m["wrong"][1], m["bumps"][1]  # (lanes, s, a)
    at_bumps = wrong1 & (bumps2 > 0)
    elsewhere = wrong1 & ~(bumps2 > 0)
    n_there, n_else = at_bumps.sum(axis=(1, 2)), elsewhere.sum(axis=(1, 2))
    runs = (n_there > 0) & (n_else > 0)  # runs with both kinds of wrong answer
    fixed_there = (at_bumps & ~wrong2).sum(axis=(1, 2))[runs] / n_there[runs]
    fixed_else = (elsewhere & ~wrong2).sum(axis=(1, 2))[runs] / n_else[runs]
    measured = {"runs": int(runs.sum()), "there": _mean(fixed_there, seed, "share corrected")}
    measured["more"] = (intervals.difference(paired_difference(fixed_there, fixed_else, seed),
                                             unit="share corrected")
                        if runs.sum() >= 2 else intervals.exact(np.nan, why="fewer than 2 runs"))
    share = m["wrong_share"]
    return claim_by_rule(
        _named(f"{name}: the second trial corrects the model where the robot bumped "
               "(self-correcting).", ours),
        SELF_CORRECTING, measured,
        f"in the {int(runs.sum())} runs with wrong answers both at pairs the robot bumped into "
        f"in trial 2 and elsewhere, a mean {100 * np.mean(fixed_there):.0f}% of the first are "
        f"right after trial 2, against {100 * np.mean(fixed_else):.0f}% of the others "
        f"({int(n_there.sum())} and {int(n_else.sum())} wrong answers over all runs; the others "
        f"include pairs not tried at all, so any model that fits its training data does better "
        f"where it bumped); share of the maze's pairs the model gets wrong, median after "
        f"trials 1-5: " + ", ".join(f"{100 * np.median(w):.0f}%" for w in share[:5]),
        measure="more", role=_role(ours))


# report §4.3: "Normal behavior of the system that the second 'real world' trial is
# usually longer than the previous trail" -- "usually": in more than half of the runs
# (Wilson interval wholly above 0.5: reproduced; wholly below: not reproduced).
LONGER = Rule(above("longer", 0.5, "trial 2 is longer than trial 1 in more than "
                    "{threshold:.0%} of the runs"))


def the_second_trial_is_longer(name, steps, ours=False) -> dict:
    """3. The second trial is usually longer than the first."""
    longer = steps[:, 1] > steps[:, 0]
    measured = {"longer": intervals.share(longer)}
    return claim_by_rule(
        _named(f"{name}: the second trial is usually longer than the first.", ours),
        LONGER, measured,
        f"trial 2 longer than trial 1 in {int(longer.sum())} of {steps.shape[0]} runs "
        f"(median steps {np.median(steps[:, 0]):.0f} then {np.median(steps[:, 1]):.0f})",
        role=_role(ours))


# report §4.3: "however the third trial is usually optimum, or close to optimum" --
# "usually": in more than half of the runs (Wilson interval wholly above 0.5).
# DEVIATION: "close to optimum" as at most 17 steps (the optimum is 14) is our threshold;
# the report gives none.
THIRD_CLOSE = Rule(above("close", 0.5, "trial 3 takes <= 17 steps in more than "
                         "{threshold:.0%} of the runs"))


def the_third_trial_is_close_to_optimal(name, steps, ours=False) -> dict:
    """4. The third trial is usually optimal or close to it."""
    close = steps[:, 2] <= CLOSE
    measured = {"close": intervals.share(close)}
    return claim_by_rule(
        _named(f"{name}: the third trial is usually optimal or close to it.", ours),
        THIRD_CLOSE, measured,
        f"trial 3 takes <= {CLOSE} steps (optimum 14) in {int(close.sum())} of {len(close)} runs "
        f"(exactly 14 in {100 * np.mean(steps[:, 2] == 14):.0f}%; median {np.median(steps[:, 2]):.0f})",
        role=_role(ours))


# the four §4.3 claims by the names the sensitivity record (network_choices) gives them
STORY_KEYS = ("oblivious", "self-correcting", "trial 2 longer", "trial 3 near-optimal")


def story_claims(name: str, steps: np.ndarray, m: dict, always_moves_share: float, seed: int,
                 ours: bool = False) -> list[dict]:
    """The four §4.3 claims for one network agent."""
    return [the_model_ignores_some_obstacles(name, m, always_moves_share, seed, ours),
            the_second_trial_corrects_the_model(name, m, seed, ours),
            the_second_trial_is_longer(name, steps, ours),
            the_third_trial_is_close_to_optimal(name, steps, ours)]


# report §4.2: "the number of samples shown to the network is determined by the (initially
# random) walk of robot. The number of samples has ranged from 120 to 3360. It will be
# shown later that the system is self correcting with respect to sample size." Read as: a
# short first walk (few samples) gives a worse model after trial 1 -- the rank correlation
# over runs of the first walk's length with the model's wrong share after trial 1 is below
# 0 -- and the later trials correct it: the correlation after the last trial is weaker
# (|rho| after trial 1 minus |rho| after the last trial, on the same runs, above 0). DEVIATION: the report gives
# no measure; partly where only the first part holds.
SAMPLE_SIZE_CORRECTED = Rule(
    reproduced=all_of(
        below("rho_1", 0.0, "after trial 1 the model is worse the shorter the first walk (rank "
                            "correlation below {threshold})"),
        above("weakening", 0.0, "the later trials correct it: the correlation after the last "
                                "trial is weaker (|rho after trial 1| - |rho after the last| "
                                "above {threshold})")),
    partly=below("rho_1", 0.0, "the first walk's length matters after trial 1 (rank "
                               "correlation below {threshold})"))


def self_correcting_with_respect_to_sample_size(name, steps, m, seed, ours=False) -> dict:
    """5. The system is self-correcting with respect to sample size."""
    first_walk, wrong = steps[:, 0].astype(float), m["wrong_share"]  # wrong: (trials, runs)
    tuples = np.cumsum(steps, axis=1)  # the experience file after each trial
    text = _named(f"{name}: the system is self-correcting with respect to sample size (the "
                  "first walk's samples, 120 to 3360 in the report).", ours)
    evidence = (f"first walk (the first training set) {int(first_walk.min())} to "
                f"{int(first_walk.max())} samples, median {np.median(first_walk):.0f} (the "
                f"report: 120 to 3360); the experience file after the last trial "
                f"{int(tuples[:, -1].min())} to {int(tuples[:, -1].max())}; the model's wrong "
                f"share median {100 * np.median(wrong[0]):.0f}% after trial 1, "
                f"{100 * np.median(wrong[-1]):.0f}% after trial {wrong.shape[0]}")
    if len(first_walk) < 3:
        return claim(text, UNTESTABLE, evidence + "; fewer than 3 runs: no interval", role=_role(ours))
    measured = {"rho_1": intervals.rank_correlation(first_walk, wrong[0], seed),
                "weakening": intervals.rank_correlation_weakening(first_walk, wrong[0], wrong[-1],
                                                                  seed)}
    rho_last = intervals.rank_correlation(first_walk, wrong[-1], seed)
    return claim_by_rule(text, SAMPLE_SIZE_CORRECTED, measured,
                         evidence + f"; rank correlation of the first walk's length with the wrong "
                         f"share after trial 1 {intervals.describe(measured['rho_1'])}, after trial "
                         f"{wrong.shape[0]} {intervals.describe(rho_last)}", measure="rho_1",
                         role=_role(ours))


EXPERIMENT = Experiment(
    name="sec_4_3_neural_dyna", report_figure="§4.3 (no figure)",
    title="Neural world model in the Dyna loop against the lookup-table model", run=run,
    plot=plot, add_arguments=add_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
