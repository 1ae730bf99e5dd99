"""Report §4.3: the neural world model inside the Dyna loop, against the lookup-table model.

The report's system of §4: Q-hat a lookup table, the world model a network, both in the
Dyna loop; each real trial's transitions go to the experience file, the network is
trained on them when the trial ends, then N hypothetical experiences from random states
ask the network for next state and reward, tried pairs or not. Walls and obstacles give
reward -1, the goal +1. See ``dyna_robot/report/neural_dyna.py`` for the three agents (the
report's network, a network trained to a criterion, the lookup-table model).

Claims tested (report §4.3), for each network agent over 30 seeds:
1. "During the planning phase after the first 'real world' experience ... The robot is
   oblivious to some of the obstacles and therefore begins planning a route that is
   obscured by an obstacle."
2. "The robot repeatedly tries to move through the object, and repeatedly fails. Each of
   these action-failures are then taught to the world model. The next time ... the world
   model has been corrected in the very locations which are the most critical" ("self
   correcting").
3. "the second 'real world' trial is usually longer than the previous trail,"
4. "however the third trial is usually optimum, or close to optimum."
"Usually" is read as "in more than half of the runs"; "close to optimum" as at most
17 steps (the optimum is 14; the report's own §5 result, 17 steps, it calls near-optimal).
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np

from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.report.neural_dyna import (LOOKUP_TABLE, MAX_STEPS, N_PLANNING, REPORT_NETWORK,
                                    REPORT_NETWORK_S4, TRAINED_NETWORK, run_agent)
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.worlds import GridWorld, dyna_maze, shortest_path_length

# the report's network under its own §4 procedure comes last, so the shared generator
# gives the other agents the draws they had before it was added
AGENTS = (REPORT_NETWORK, TRAINED_NETWORK, LOOKUP_TABLE, REPORT_NETWORK_S4)
CLOSE = 17


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="seeds per agent (default 30; 4 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 10; 4 with --quick)")
    parser.add_argument("--checkpoint-dir", type=Path, default=None,
                        help="keep each agent's experience file (CSV) and saved state here; "
                             "running the same command again resumes an interrupted run")


# -- the claims, each with its rule ---------------------------------------------------------

OBLIVIOUS = Rule(
    reproduced=Test("in more than {share:.0%} of the runs and a median >= {times} times",
                    lambda m, share, times: m["hit_share"] > share and m["median_ignored"] >= times,
                    share=0.5, times=2),
    partly=Test("in any run", lambda m: m["hit_share"] > 0),
    unless=Test("the model knows no obstacle better than 'always moves'",
                lambda m: not m["wrong_median"] < m["always_moves"]))


def the_model_ignores_some_obstacles(name, m, always_moves_share) -> dict:
    """1. The model ignores some obstacles, and the robot runs into them."""
    # in trial 2 the robot runs, repeatedly, into obstacles the model (after trial 1) did
    # not know: bumps at pairs the model answered "moves". A model that ignores every
    # obstacle ("always moves") is not the report's "oblivious to some".
    ignored = m["ignored_bumps"][1]  # bumps in trial 2 at pairs the model got wrong
    hit = ignored > 0
    median_ignored = np.median(ignored[hit]) if hit.any() else 0
    wrong_median = float(np.median(m["wrong_share"][0]))
    return claim_by_rule(
        f"{name}: the model ignores some obstacles, so in the next trial the robot runs into "
        "them repeatedly.",
        OBLIVIOUS, {"hit_share": hit.mean(), "median_ignored": median_ignored,
                    "wrong_median": wrong_median, "always_moves": always_moves_share},
        f"in trial 2 the robot bumps where the model of trial 1 said it would move in "
        f"{100 * hit.mean():.0f}% of runs, a median {median_ignored:.0f} "
        f"times in those runs; after trial 1 the model answers a median "
        f"{100 * np.median(m['wrong_share'][0]):.0f}% of the pairs wrongly, 'the robot always "
        f"moves' {100 * always_moves_share:.0f}%")


SELF_CORRECTING = Rule(
    reproduced=Test(">= {share:.0%} are corrected where it bumped and more than {factor}x the "
                    "rate elsewhere",
                    lambda m, share, factor: m["there"] >= share
                    and m["there"] > factor * m["elsewhere"],
                    share=0.5, factor=2),
    partly=Test("more than elsewhere", lambda m: m["there"] > m["elsewhere"]))


def the_second_trial_corrects_the_model(name, m) -> dict:
    """2. The second trial corrects the model where the robot bumped (self-correcting)."""
    wrong1, wrong2, bumps2 = m["wrong"][0], m["wrong"][1], m["bumps"][1]
    at_bumps = wrong1 & (bumps2 > 0)
    fixed_there = (at_bumps & ~wrong2).sum() / max(at_bumps.sum(), 1)
    elsewhere = wrong1 & ~(bumps2 > 0)
    fixed_else = (elsewhere & ~wrong2).sum() / max(elsewhere.sum(), 1)
    share = m["wrong_share"]
    return claim_by_rule(
        f"{name}: the second trial corrects the model where the robot bumped (self-correcting).",
        SELF_CORRECTING, {"there": fixed_there, "elsewhere": fixed_else},
        f"of the model's wrong answers at pairs the robot bumped into in trial 2, "
        f"{100 * fixed_there:.0f}% are right after trial 2, against {100 * fixed_else:.0f}% of "
        f"its other wrong answers ({int(at_bumps.sum())} and {int(elsewhere.sum())} over all "
        f"runs; the others include pairs not tried at all, so any model that fits its "
        f"training data does better where it bumped); share of the maze's pairs the model "
        f"gets wrong, median after trials 1-5: "
        + ", ".join(f"{100 * np.median(w):.0f}%" for w in share[:5]))


LONGER = Rule(Test("in more than {share:.0%} of the runs",
                   lambda m, share: m["longer_share"] > share, share=0.5))


def the_second_trial_is_longer(name, steps) -> dict:
    """3. The second trial is usually longer than the first."""
    longer = steps[:, 1] > steps[:, 0]
    return claim_by_rule(
        f"{name}: the second trial is usually longer than the first.",
        LONGER, {"longer_share": longer.mean()},
        f"trial 2 longer than trial 1 in {100 * longer.mean():.0f}% of {steps.shape[0]} runs "
        f"(median steps {np.median(steps[:, 0]):.0f} then {np.median(steps[:, 1]):.0f})")


THIRD_CLOSE = Rule(
    reproduced=Test("in more than {share:.0%} of the runs",
                    lambda m, share: m["close_share"] > share, share=0.5),
    partly=Test("in any", lambda m: m["close_share"] > 0))


def the_third_trial_is_close_to_optimal(name, steps) -> dict:
    """4. The third trial is usually optimal or close to it."""
    close = steps[:, 2] <= CLOSE
    return claim_by_rule(
        f"{name}: the third trial is usually optimal or close to it.",
        THIRD_CLOSE, {"close_share": close.mean()},
        f"trial 3 takes <= {CLOSE} steps (optimum 14) in {100 * close.mean():.0f}% of runs "
        f"(exactly 14 in {100 * np.mean(steps[:, 2] == 14):.0f}%; median {np.median(steps[:, 2]):.0f})")


def story_claims(name: str, steps: np.ndarray, m: dict, always_moves_share: float) -> list[dict]:
    """The four §4.3 claims for one network agent."""
    return [the_model_ignores_some_obstacles(name, m, always_moves_share),
            the_second_trial_corrects_the_model(name, m),
            the_second_trial_is_longer(name, steps),
            the_third_trial_is_close_to_optimal(name, steps)]


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=4, full=30)
    n_trials = args.trials if args.trials is not None else sized(args, quick=4, full=10)
    if runs < 1 or n_trials < 3:
        raise ValueError("--runs must be >= 1 and --trials >= 3")
    world = GridWorld(p=1.0, bump_reward=-1.0)  # §4.1: walls and obstacles give -1
    rng = np.random.default_rng(args.seed)
    series, claims = {}, []
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.checkpoint_dir) if args.checkpoint_dir else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        results = {}
        for agent in AGENTS:  # the experience file of report §4, and a state per trial
            stem = re.sub(r"[^a-z0-9]+", "_", agent.short)
            checkpoint = folder / f"{stem}.npz" if args.checkpoint_dir else None
            experience = folder / f"{stem}_experience.csv" if agent.model == "network" else None
            results[agent.label] = run_agent(agent, world, runs, n_trials, rng,
                                             checkpoint=checkpoint, experience_path=experience,
                                             fingerprint={"seed": args.seed, "trials": n_trials,
                                                          "agents": [a.label for a in AGENTS]},
                                             progress=Progress(f"sec_4_3 {agent.short}"))
    for agent in AGENTS:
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
            claims += story_claims(agent.label, result["steps"], m, always)
        series[agent.label] = entry
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "planning_per_trial": N_PLANNING,
                       "max_steps_per_trial": MAX_STEPS, "optimum": shortest_path_length(dyna_maze()),
                       "agents": [vars(a) for a in AGENTS], "world": "Fig. 2 maze, P = 1, bump -1"}}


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


EXPERIMENT = Experiment(
    name="sec_4_3_neural_dyna", report_figure="§4.3 (no figure)",
    title="Neural world model in the Dyna loop against the lookup-table model", run=run,
    plot=plot, add_arguments=add_arguments, minutes=0.3, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
