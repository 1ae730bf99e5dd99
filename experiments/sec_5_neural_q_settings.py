"""Report §5: the neural Q-hat's settings -- step size, hidden units, momentum, input coding.

"Different number of hidden units (usually below 20), different eta, momentum gains and
input implementations (integer, binary) were tested." The report gives no numbers for
these tests, only what it concluded: "a choice of small eta (= 0.05) was made to prevent
oscillations in the convergence to Q-hat and the inputs were binary coded to prevent
influence of bigger integers in the range", after which "the states closer to the goal
learned and stabilized at the right preferred actions after a few steps. However, the
other states in 'free-space' randomly changed their evaluation and most promising action
along time". Its final screen shows the best action's probability 0.99 next to G and
0.32-0.58 in free space.

The §5 agent of ``sec_5_neural_q.py`` (network Q-hat, lookup-table world model, N = 20
hypothetical experiences per real step), one setting changed at a time from its default
(binary inputs, 10 hidden units, eta 0.05, MOM 0.5): eta 0.02, 0.2 and 0.5; 5 and 20
hidden units; MOM 0 and 0.9; integer inputs. Settings with binary inputs run as lanes of
one batch (their runs draw from one generator, so settings are compared as independent
samples, not paired seeds); integer inputs run in a batch of their own.

Measured per run: the greedy path from S after every trial; the *churn* -- how often the
greedy action of a state changes from one trial to the next, over the second half of the
trials -- split by the state's distance to G (near: at most 2 steps, free space: at least
5); whether the greedy action near G is a right one (optimal by Q*); |Q-hat - Q*|. A run
whose Q-hat overflows to NaN has diverged: it is counted (``diverged_runs``) and left out
of the measures, and the loop stops it when the trial it diverged in ends (NaN never
becomes a number again; its later trials are not run, their steps null in the JSON).

Claims tested, each decided on a 95% interval over runs:
1. "small eta (= 0.05) ... prevent[s] oscillations in the convergence to Q-hat": less
   churn with eta 0.05 than with eta 0.2.
2. "the inputs were binary coded to prevent influence of bigger integers in the range":
   binary inputs give a Q-hat nearer Q* than integer inputs.
3. "the states closer to the goal learned and stabilized at the right preferred actions
   ... the other states in free-space randomly changed their evaluation and most
   promising action along time" (the default setting): less churn near G than in free
   space, and right actions near G.
4. §6: the network Q-hat is "hard to tune": at least half of the one-at-a-time changes
   from the final setting move the outcome (|Q-hat - Q*| at the end) decisively.
The hidden-unit and momentum sweeps have no verdict of their own: the report states no
result for them; they count in claim 4.

DEVIATION (the report is silent): 60 trials per run (the report's screen is after 161;
the settings are compared, not the final path), 10 runs per setting; the rest as in
``sec_5_neural_q.py``. DEVIATION (ours): a run whose Q-hat diverged stops at the end of
that trial instead of walking at random to the 4000-step limit in every later trial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import (INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, Experiment, Progress,
                                         claim, main)
from dyna_robot.stats.paired import describe, independent_difference, paired_difference
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.rules import Rule, above, all_of, any_of, below, claim_by_rule, sized, sized_arg
from dyna_robot.report.agents import table_model_neural_q
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q
from dyna_robot.report.neural_q import (SECTION_5_GAMMA as GAMMA, SECTION_5_MAX_STEPS as MAX_STEPS,
                                        SECTION_5_N_HYPOTHETICAL as N_HYPOTHETICAL,
                                        SECTION_5_TEMPERATURE, section_5_world)
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.policy_map import best_actions
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds.maze import cell_distances

POLICY = Boltzmann(SECTION_5_TEMPERATURE)  # the §5 agent of sec_5_neural_q.py

NEAR, FAR = 2, 5  # steps to G: "closer to the goal" and "free space"


@dataclass(frozen=True)
class QSetting:
    label: str
    hidden: int = 10
    eta: float = 0.05
    momentum: float = 0.5
    inputs: str = "binary"


DEFAULT = QSetting("default (binary, 10 hidden, eta 0.05, MOM 0.5)")
SETTINGS = (DEFAULT,
            QSetting("eta 0.02", eta=0.02), QSetting("eta 0.2", eta=0.2), QSetting("eta 0.5", eta=0.5),
            QSetting("5 hidden", hidden=5), QSetting("20 hidden", hidden=20),
            QSetting("MOM 0", momentum=0.0), QSetting("MOM 0.9", momentum=0.9),
            QSetting("integer inputs", inputs="integer"))
LARGE_ETA = "eta 0.2"  # claim 1's contrast to eta 0.05
SETTING_NAMED = {setting.label: setting for setting in SETTINGS}
QUICK_SETTINGS = tuple(SETTING_NAMED[label] for label in (DEFAULT.label, LARGE_ETA, "integer inputs"))


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs per setting (default 10; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per run (default 60; 6 with --quick)")


def run_batch(world, settings, runs, n_trials, rng, progress) -> dict:
    """One batch of lanes (setting-major: lane = setting * runs + run); every trial's
    greedy actions and path, and the final Q-hat."""
    per_lane = lambda values: np.repeat(np.asarray(values), runs)  # noqa: E731
    model, learner = table_model_neural_q(
        world, len(settings) * runs, policy=POLICY, gamma=GAMMA, rng=rng,
        hidden=per_lane([s.hidden for s in settings]), eta=per_lane([s.eta for s in settings]),
        momentum=per_lane([s.momentum for s in settings]), inputs=settings[0].inputs)

    def measure(_trial):
        greedy = learner.greedy_actions()
        return {"greedy_actions": greedy, "greedy_path": greedy_path_lengths(world, greedy)}

    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_HYPOTHETICAL,
                        rng=rng, max_steps_per_trial=MAX_STEPS, measure=measure, progress=progress)
    q = learner.q
    out = {}
    for i, s in enumerate(settings):
        lanes = slice(i * runs, (i + 1) * runs)
        out[s.label] = {"greedy_actions": result["measures"]["greedy_actions"][:, lanes],
                        "greedy_path": result["measures"]["greedy_path"][:, lanes],
                        # a trial not run (the lane had diverged) has no step count
                        "steps": np.where(result["stopped"][lanes], np.nan, result["steps"][lanes]),
                        "q": q[lanes]}
    return out


def churn(greedy_actions, states) -> np.ndarray:
    """Per run: the share of trial-to-trial changes of the greedy action over ``states``,
    in the second half of the trials. ``greedy_actions`` is (trials, runs, states)."""
    late = greedy_actions[greedy_actions.shape[0] // 2:][:, :, states]
    return (np.diff(late, axis=0) != 0).mean(axis=(0, 2))


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=2, full=10, least=2)
    n_trials = sized_arg(args, "trials", quick=6, full=60, least=4)
    settings = sized(args, quick=QUICK_SETTINGS, full=SETTINGS)
    world = section_5_world()  # the Fig. 2 maze from the §5 start (3, 0); §3's rewards
    streams = np.random.SeedSequence(args.seed).spawn(2)  # binary batch, integer batch
    results = {}
    for coding, stream in zip(("binary", "integer"), streams):
        group = [s for s in settings if s.inputs == coding]
        if group:
            results.update(run_batch(world, group, runs, n_trials, np.random.default_rng(stream),
                                     Progress(f"sec_5 settings, {coding} inputs")))
    free = world.nonterminal_states
    dist = cell_distances(world.maze, world.maze.goal).ravel()
    near, far = free[dist[free] <= NEAR], free[dist[free] >= FAR]
    q_star = optimal_q(world, GAMMA)
    right_actions = q_star >= q_star.max(axis=1, keepdims=True) - 1e-9
    summary = {}
    for s in settings:
        r = results[s.label]
        q = r["q"]
        # a run whose Q-hat is no longer finite has diverged: its greedy actions (argmax of
        # NaN) mean nothing, so its measures are NaN and it is counted instead
        diverged = ~np.isfinite(q).all(axis=(1, 2))
        final_greedy = r["greedy_actions"][-1]
        _, probability, _ = best_actions(np.nan_to_num(q), POLICY)
        measures = {
            "churn": churn(r["greedy_actions"], free), "churn_near_G": churn(r["greedy_actions"], near),
            "churn_free_space": churn(r["greedy_actions"], far),
            "q_error": np.abs(q[:, free] - q_star[free]).mean(axis=(1, 2)),
            "right_near_G": right_actions[near, final_greedy[:, near]].mean(axis=1),
            "best_probability_near_G": np.median(probability[:, near], axis=1),
            "best_probability_free_space": np.median(probability[:, far], axis=1)}
        summary[s.label] = {**{k: np.where(diverged, np.nan, v) for k, v in measures.items()},
                            "final_greedy_path": np.where(diverged, np.inf, r["greedy_path"][-1]),
                            "diverged_runs": int(diverged.sum()), "setting": vars(s)}
    d = summary[DEFAULT.label]
    finite = lambda v: np.asarray(v)[np.isfinite(v)]  # noqa: E731  (diverged runs left out)
    claims = []
    if LARGE_ETA in summary:
        large = summary[LARGE_ETA]
        claims.append(small_eta_prevents_oscillations(
            independent_difference(finite(d["churn"]), finite(large["churn"]), args.seed),
            finite(d["churn"]), finite(large["churn"]), large["diverged_runs"]))
    integer = next((s.label for s in settings if s.inputs == "integer"), None)
    if integer is not None:
        i = summary[integer]
        claims.append(binary_inputs_beat_integers(
            independent_difference(finite(d["q_error"]), finite(i["q_error"]), args.seed),
            finite(d["q_error"]), finite(i["q_error"]), d["final_greedy_path"],
            i["final_greedy_path"]))
    kept = np.isfinite(d["churn_near_G"]) & np.isfinite(d["churn_free_space"])  # not diverged
    claims.append(states_near_g_stabilise(
        paired_difference(d["churn_near_G"][kept], d["churn_free_space"][kept], args.seed),
        d["churn_near_G"][kept], d["churn_free_space"][kept], d["right_near_G"],
        float(np.median(d["best_probability_near_G"])), float(np.median(d["best_probability_free_space"])),
        args.seed))
    changes = {label: (finite(summary[label]["q_error"]), summary[label]["diverged_runs"] / runs)
               for label in summary if label != DEFAULT.label}
    if changes:
        claims.append(hard_to_tune(finite(d["q_error"]), changes, args.seed))
    series = {label: {"greedy_path": results[label]["greedy_path"].T, "steps": results[label]["steps"],
                      **{k: v for k, v in summary[label].items() if k != "setting"}}
              for label in summary}
    return {"series": series, "claims": claims,
            "config": {"runs": runs, "trials": n_trials, "settings": [vars(s) for s in settings],
                       "gamma": GAMMA, "n_hypothetical": N_HYPOTHETICAL,
                       "max_steps_per_trial": MAX_STEPS, "temperature": POLICY.temperature,
                       "near_G": NEAR, "free_space": FAR}}


def plot(record, path):
    series = record["series"]
    labels = list(series)
    fig, axes = subplots(1, 3, width=15.0, height=4.6)
    x = np.arange(len(labels))
    for ax, key, name in ((axes[0, 0], "churn", "churn of the greedy action (2nd half)"),
                          (axes[0, 1], "q_error", "mean |Q-hat - Q*| at the end")):
        values = [np.asarray(series[k][key], dtype=float) for k in labels]
        ax.boxplot([v[np.isfinite(v)] if np.isfinite(v).any() else [np.nan] for v in values],
                   positions=x, widths=0.6)
        names = [f"{k} ({series[k]['diverged_runs']} diverged)" if series[k]["diverged_runs"] else k
                 for k in labels]
        ax.set_xticks(x, names, rotation=60, ha="right", fontsize=7)
        ax.set_title(name, fontsize=9)
    ax = axes[0, 2]
    d = series[DEFAULT.label]
    for j, (key, name) in enumerate((("churn_near_G", "near G"), ("churn_free_space", "free space"))):
        v = np.asarray(d[key], dtype=float)
        ax.scatter(np.full(len(v), j) + np.linspace(-0.1, 0.1, len(v)), v, color=PALETTE[j], label=name)
    ax.set_xticks([0, 1], ["near G (<= 2 steps)", "free space (>= 5)"])
    ax.set_title("default setting: churn by distance to G (one dot per run)", fontsize=9)
    cfg = record["config"]
    fig.suptitle(f"§5: neural Q-hat settings, one changed at a time ({cfg['runs']} runs x "
                 f"{cfg['trials']} trials each; boxes: runs)", fontsize=10)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------
#
# Every verdict is decided on a 95% interval (``stats.intervals``): reproduced only where
# the interval clears the threshold, not reproduced where it lies wholly on the other
# side, inconclusive where it straddles it. Settings with binary inputs run as lanes of
# one batch and integer inputs in another, so two settings are compared as independent
# samples; near G against free space is paired by run (the same networks).

# report §5: "a choice of small eta (= 0.05) was made to prevent oscillations in the
# convergence to Q-hat". DEVIATION: the report names no larger eta nor a measure of
# oscillation; ours: the churn of the greedy action is lower at eta 0.05 than at 0.2.
LESS_CHURN = Rule(below("diff", 0.0, "eta 0.05 churns less than eta 0.2 (difference of means, "
                                     "independent runs, below {threshold:g})"))


def small_eta_prevents_oscillations(diff, small, large, large_diverged) -> dict:
    """1. eta 0.05 churns less than eta 0.2 (a diverged run, Q-hat NaN, counts apart)."""
    return claim_by_rule(
        "A small eta (= 0.05) prevents oscillations in the convergence to Q-hat.",
        LESS_CHURN, {"diff": intervals.difference(diff, unit="churn, eta 0.05 minus eta 0.2")},
        f"churn of the greedy action (second half of the trials, every free state), median "
        f"eta 0.05 {100 * np.median(small):.1f}%, {LARGE_ETA} {100 * np.median(large):.1f}% "
        f"({large_diverged} of its runs diverged and are left out); eta 0.05 - {LARGE_ETA} "
        f"{describe(diff)}")


# report §5: "the inputs were binary coded to prevent influence of bigger integers in the
# range". DEVIATION: the report gives no measure; ours: binary inputs end nearer Q* (mean
# |Q-hat - Q*| over free states) than integer inputs.
NEARER_Q_STAR = Rule(below("diff", 0.0, "binary inputs end nearer Q* than integer inputs "
                                        "(difference of means, independent runs, below "
                                        "{threshold:g})"))


def binary_inputs_beat_integers(diff, binary, integer, path_b, path_i) -> dict:
    """2. Binary inputs give a Q-hat nearer Q* than integer inputs."""
    return claim_by_rule(
        "Binary-coded inputs prevent the influence of bigger integers in the range: binary "
        "inputs learn Q-hat better than integer inputs.",
        NEARER_Q_STAR, {"diff": intervals.difference(diff, unit="|Q-hat - Q*|, binary minus integer")},
        f"mean |Q-hat - Q*| over free states at the end, median binary {np.median(binary):.3f}, "
        f"integer {np.median(integer):.3f}; binary - integer {describe(diff)}; greedy path "
        f"<= 17 steps at the end in {100 * np.mean(path_b <= 17):.0f}% (binary) and "
        f"{100 * np.mean(path_i <= 17):.0f}% (integer) of runs")


# report §5: "the states closer to the goal learned and stabilized at the right preferred
# actions after a few steps. However, the other states in 'free-space' randomly changed
# their evaluation and most promising action along time". Two parts: less churn near G
# than in free space (paired by run), and right actions near G. DEVIATION: "the right
# preferred actions" read as: the greedy action is right (optimal by Q*) in more than half
# of the states within 2 steps of G (mean over runs); partly where one part holds.
STABLE_NEAR_G = Rule(
    reproduced=all_of(
        below("diff", 0.0, "churn near G is below churn in free space (paired difference over "
                           "runs below {threshold:g})"),
        above("right", 0.5, "the greedy action near G is right in more than {threshold:.0%} of "
                            "the states (mean over runs)")),
    partly=any_of(below("diff", 0.0, "less churn near G"), above("right", 0.5, "right near G"),
                  sentence="one of the two"))


def states_near_g_stabilise(diff, near, far, right, p_near, p_far, seed) -> dict:
    """3. Near G the greedy action settles on a right one; in free space it keeps changing.
    ``right`` is per run: the share of the states near G whose greedy action is right."""
    right = np.asarray(right, dtype=float)
    right = right[np.isfinite(right)]
    return claim_by_rule(
        "States closer to the goal stabilise at the right preferred actions, while free-space "
        "states keep changing their most promising action.",
        STABLE_NEAR_G, {"diff": intervals.difference(diff, unit="churn, near G minus free space"),
                        "right": intervals.mean(right, seed, unit="share of the states near G")},
        f"churn (second half of the trials) median near G (<= {NEAR} steps) {100 * np.median(near):.1f}%, "
        f"free space (>= {FAR} steps) {100 * np.median(far):.1f}%, near - far {describe(diff)}; "
        f"greedy action right (optimal by Q*) near G in a mean {100 * right.mean():.0f}% of the "
        f"states (over runs); best action's probability (median) near G {p_near:.2f}, free space "
        f"{p_far:.2f} (the report's screen: 0.99 next to G, 0.32-0.58 elsewhere)")


# report §6: "Q function implementation using a neural net, even though hard to tune and
# slow to converge". DEVIATION: "hard to tune" read as: the outcome is sensitive to the
# settings the report says it tried (eta, hidden units, momentum, input coding). For each
# one-at-a-time change, the difference of its mean |Q-hat - Q*| at the end from the final
# setting's (independent runs, 95% interval): it *moves* the outcome where the interval
# excludes 0 or where most of its runs diverge; it *leaves* it where the interval lies
# within +-NO_EFFECT of the final setting's mean. Reproduced if at least half of the
# changes move it; not reproduced if more than half leave it; else inconclusive.
# a change "leaves" the outcome within +-NO_EFFECT of the final setting's mean error: a
# quarter, so that at 10 runs per setting (intervals about 0.02 wide) it can be shown
NO_EFFECT = 0.25


def hard_to_tune(default_error, changes, seed) -> dict:
    """4. Most one-at-a-time changes move the outcome. ``changes`` maps a setting's label
    to (its finite |Q-hat - Q*| per run, its diverged share)."""
    text = "The network Q-hat is hard to tune: its outcome is sensitive to its settings."
    margin = NO_EFFECT * float(np.mean(default_error))
    moves, leaves, parts = 0, 0, []
    for label, (error, diverged) in changes.items():
        if diverged > 0.5 or len(error) < 2:
            moves += diverged > 0.5
            parts.append(f"{label}: {100 * diverged:.0f}% of runs diverged")
            continue
        diff = intervals.difference(independent_difference(error, default_error, seed),
                                    unit="|Q-hat - Q*|, setting minus final")
        lo, hi = diff["interval"]
        moved, left = lo > 0 or hi < 0, -margin < lo and hi < margin
        moves, leaves = moves + moved, leaves + left
        parts.append(f"{label}: {diff['value']:+.3f} [{lo:+.3f}, {hi:+.3f}] "
                     + ("moves" if moved else "leaves" if left else "undecided"))
    half = len(changes) / 2
    verdict = REPRODUCED if moves >= half else NOT_REPRODUCED if leaves > half else INCONCLUSIVE
    return claim(text, verdict,
                 f"mean |Q-hat - Q*| at the end, final setting {np.mean(default_error):.3f}; each "
                 f"change minus it: " + "; ".join(parts) + f"; {moves} of {len(changes)} changes "
                 f"move it, {leaves} leave it (within +-{margin:.3f}, {NO_EFFECT:.0%} of the final "
                 f"setting's mean); rule: reproduced if at least half move it, not reproduced if "
                 f"more than half leave it, else inconclusive",
                 measure={"value": moves / len(changes),
                          "interval": [moves / len(changes), 1 - leaves / len(changes)],
                          "n": len(changes), "method": "count bounds (the undecided changes "
                                                      "counted either way)",
                          "unit": "share of the changes that move the outcome"})


EXPERIMENT = Experiment(
    name="sec_5_neural_q_settings", report_figure="§5 (no figure)",
    title="Neural Q-hat: step size, hidden units, momentum, integer against binary inputs",
    run=run, plot=plot, add_arguments=add_arguments, minutes=2.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
