"""The four claims of report §4.3 on one network agent in the Dyna loop, each with its
rule: the model ignores some obstacles ("oblivious"), the second trial corrects it where
the robot bumped ("self-correcting"), the second trial is usually longer, the third
usually near-optimal. ``experiments/sec_4_3_neural_dyna.py`` tests them on the report's
networks (its docstring says how each is read), ``experiments/network_choices.py`` under
the choices the report leaves open, on the same measures.
"""

from __future__ import annotations

import numpy as np

from ..stats import intervals
from ..stats.paired import paired_difference
from .rules import Rule, Test, above, all_of, claim_by_rule

CLOSE = 17


# -- the claims, each with its rule ---------------------------------------------------------

def named_claim(name: str, ours: bool) -> str:
    return f"(ours) {name}" if ours else name


def claim_role(ours: bool):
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
        named_claim(f"{name}: the model ignores some obstacles, so in the next trial the robot runs "
               "into them repeatedly.", ours),
        oblivious_rule(always_moves_share), measured,
        f"in trial 2 the robot bumps where the model of trial 1 said it would move in "
        f"{100 * hit.mean():.0f}% of runs ({intervals.describe(measured['hit'])}), at least "
        f"twice in {100 * np.mean(ignored >= 2):.0f}%, a median {median_ignored:.0f} times in "
        f"the runs that bump there; after trial 1 the model answers a mean "
        f"{intervals.describe(measured['wrong'])} of the pairs wrongly, 'the robot always "
        f"moves' {100 * always_moves_share:.0f}%", measure="repeated", role=claim_role(ours))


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
        named_claim(f"{name}: the second trial corrects the model where the robot bumped "
               "(self-correcting).", ours),
        SELF_CORRECTING, measured,
        f"in the {int(runs.sum())} runs with wrong answers both at pairs the robot bumped into "
        f"in trial 2 and elsewhere, a mean {100 * np.mean(fixed_there):.0f}% of the first are "
        f"right after trial 2, against {100 * np.mean(fixed_else):.0f}% of the others "
        f"({int(n_there.sum())} and {int(n_else.sum())} wrong answers over all runs; the others "
        f"include pairs not tried at all, so any model that fits its training data does better "
        f"where it bumped); share of the maze's pairs the model gets wrong, median after "
        f"trials 1-5: " + ", ".join(f"{100 * np.median(w):.0f}%" for w in share[:5]),
        measure="more", role=claim_role(ours))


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
        named_claim(f"{name}: the second trial is usually longer than the first.", ours),
        LONGER, measured,
        f"trial 2 longer than trial 1 in {int(longer.sum())} of {steps.shape[0]} runs "
        f"(median steps {np.median(steps[:, 0]):.0f} then {np.median(steps[:, 1]):.0f})",
        role=claim_role(ours))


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
        named_claim(f"{name}: the third trial is usually optimal or close to it.", ours),
        THIRD_CLOSE, measured,
        f"trial 3 takes <= {CLOSE} steps (optimum 14) in {int(close.sum())} of {len(close)} runs "
        f"(exactly 14 in {100 * np.mean(steps[:, 2] == 14):.0f}%; median {np.median(steps[:, 2]):.0f})",
        role=claim_role(ours))


# the four claims by the names the sensitivity record (network_choices) gives them
STORY_KEYS = ("oblivious", "self-correcting", "trial 2 longer", "trial 3 near-optimal")


def story_claims(name: str, steps: np.ndarray, m: dict, always_moves_share: float, seed: int,
                 ours: bool = False) -> list[dict]:
    """The four §4.3 claims for one network agent."""
    return [the_model_ignores_some_obstacles(name, m, always_moves_share, seed, ours),
            the_second_trial_corrects_the_model(name, m, seed, ours),
            the_second_trial_is_longer(name, steps, ours),
            the_third_trial_is_close_to_optimal(name, steps, ours)]
