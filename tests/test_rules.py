"""The verdict rule of a claim: one definition gives the verdict and the rule's sentence."""

import numpy as np
import pytest

from dyna_robot.infra.experiment import NOT_REPRODUCED, PARTLY, REPRODUCED
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized, sized_arg

RULE = Rule(
    reproduced=Test("the drop is >= {big:.0%} and above the control's",
                    lambda m, big: m["drop"] >= big and m["drop"] > m["control"], big=0.2),
    partly=Test("it is above {floor}", lambda m, floor: m["drop"] > floor, floor=0.05),
    unless=Test("no run converged", lambda m: m["converged"] == 0))


@pytest.mark.parametrize("drop, control, converged, verdict", [
    (0.3, 0.1, 5, REPRODUCED), (0.3, 0.4, 5, PARTLY), (0.1, 0.0, 5, PARTLY),
    (0.01, 0.0, 5, NOT_REPRODUCED), (0.3, 0.1, 0, NOT_REPRODUCED)])
def test_a_rule_orders_unless_reproduced_partly(drop, control, converged, verdict):
    assert RULE.judge({"drop": drop, "control": control, "converged": converged}) == verdict


def test_the_rule_states_itself_with_its_own_thresholds():
    assert RULE.text == ("rule: reproduced if the drop is >= 20% and above the control's, "
                         "partly if it is above 0.05, not reproduced if no run converged")
    record = claim_by_rule("the net unlearns", RULE, {"drop": 0.3, "control": 0.1, "converged": 3},
                           "median drop 30%")
    assert record == {"claim": "the net unlearns", "verdict": REPRODUCED,
                      "evidence": "median drop 30%; " + RULE.text}


def test_a_sentence_naming_a_threshold_it_lacks_fails_when_defined():
    with pytest.raises(KeyError):
        Test("at least {share}", lambda m, share: True)


def test_sized_picks_the_quick_or_the_full_size():
    class Args:
        quick = True
    assert sized(Args, quick=3, full=30) == 3
    Args.quick = False
    assert sized(Args, quick=3, full=30) == 30


def test_sized_arg_takes_the_command_line_value_else_the_sized_default():
    from argparse import Namespace
    assert sized_arg(Namespace(quick=True, runs=None), "runs", quick=2, full=40) == 2
    assert sized_arg(Namespace(quick=False, runs=None), "runs", quick=2, full=40) == 40
    assert sized_arg(Namespace(quick=True, runs=7), "runs", quick=2, full=40, least=2) == 7


def test_sized_arg_refuses_a_value_below_its_least_naming_the_flag():
    from argparse import Namespace
    with pytest.raises(ValueError, match="--n-trials must be at least 3, got 2"):
        sized_arg(Namespace(quick=False, n_trials=2), "n_trials", quick=4, full=10, least=3)


def test_independent_difference_separates_shifted_samples_and_not_equal_ones():
    from dyna_robot.stats.paired import beyond_noise, describe, independent_difference

    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 0.3, 12), rng.normal(0.0, 0.3, 10)
    shifted = independent_difference(a, b, seed=0)
    assert beyond_noise(shifted) and shifted["mean"] > 0.5 and shifted["higher"] > 0.9
    same = independent_difference(b, rng.normal(0.0, 0.3, 10), seed=0)
    assert same["ci"][0] < 0 < same["ci"][1] and not beyond_noise(same)
    assert "difference of means" in describe(shifted) and "independent" in describe(shifted)
    assert independent_difference(a, b, seed=0) == shifted  # the analysis stream is seeded


def test_rollout_lengths_rule_needs_k5_beyond_noise_against_the_longest():
    import numpy as np

    from dyna_robot.infra.registry import experiment_module

    module = experiment_module("mbpo_rollout_length")
    lengths = (1, 5, 50)
    rows = {f"k = {k}": [[{"step": 0, "eval_success": 0.0}, {"step": 100, "eval_success": 1.0}]] * 5
            for k in lengths}
    final = {label: np.ones(5) for label in rows}

    def verdict(auc):
        auc = {label: np.asarray(v, dtype=float) for label, v in auc.items()}
        mean = {label: float(np.mean(v)) for label, v in auc.items()}
        return module.short_rollouts_beat_long_ones(rows, auc, mean, final, lengths, 100, seed=0)["verdict"]

    clear = {"k = 1": [0.5] * 5, "k = 5": [0.6, 0.7, 0.65, 0.62, 0.68], "k = 50": [0.3, 0.35, 0.2, 0.4, 0.3]}
    assert verdict(clear) == "reproduced"
    # higher on average but from one lucky seed: within noise, not reproduced
    lucky = {**clear, "k = 5": [0.9, 0.3, 0.25, 0.35, 0.3]}
    assert verdict(lucky) == "not reproduced"
    # beyond noise against k = 50, but k = 20 is best: partly
    rows_20 = {**rows, "k = 20": rows["k = 5"]}
    module_lengths = (1, 5, 20, 50)
    auc = {label: np.asarray(v, dtype=float) for label, v in {**clear, "k = 20": [0.9] * 5}.items()}
    mean = {label: float(np.mean(v)) for label, v in auc.items()}
    assert module.short_rollouts_beat_long_ones(rows_20, auc, mean, final | {"k = 20": np.ones(5)},
                                                module_lengths, 100, seed=0)["verdict"] == "partly"
    # below k = 50 on every seed: not reproduced
    assert verdict({**clear, "k = 5": [0.29, 0.34, 0.19, 0.39, 0.29]}) == "not reproduced"


def test_mpc_horizon_rule_is_paired_over_seeds():
    import numpy as np

    from dyna_robot.infra.registry import experiment_module

    module = experiment_module("mpc_horizon")
    horizons = (1, 5, 50)

    def verdict(auc):
        auc = {label: np.asarray(v, dtype=float) for label, v in auc.items()}
        score = {label: float(np.mean(v)) for label, v in auc.items()}
        return module.a_short_bootstrapped_horizon_does_better(auc, score, horizons, seed=0)["verdict"]

    good = [0.6, 0.7, 0.65, 0.62, 0.68]
    bad = [0.1, 0.15, 0.05, 0.2, 0.1]
    base = {"k = 1": good, "k = 1, V": good, "k = 5": good, "k = 50": bad, "k = 50, V": bad}
    assert verdict({**base, "k = 5, V": [0.61, 0.72, 0.66, 0.6, 0.7]}) == "reproduced"
    # the bootstrap run far below the best plain one on every seed: only the first half
    assert verdict({**base, "k = 5, V": [0.3, 0.35, 0.3, 0.32, 0.3]}) == "partly"
    # every horizon alike: nothing beyond noise
    flat = {label: [0.4, 0.5, 0.45, 0.42, 0.48] for label in base} | {"k = 5, V": [0.41, 0.49, 0.46, 0.42, 0.47]}
    assert verdict(flat) == "not reproduced"
    one = {label: [0.5] for label in flat}
    assert verdict(one) == "untestable"


def test_mbpo_robot_rules_are_untestable_when_every_run_ends_at_its_budget():
    import numpy as np

    from dyna_robot.analysis.over_seeds import ratio_of_medians
    from dyna_robot.infra import mbpo_comparison as module

    def verdicts(mbpo_steps, mbpo_hit, sac_steps, sac_hit):
        reach = {"MBPO": (np.asarray(mbpo_steps, float), np.asarray(mbpo_hit)),
                 "SAC": (np.asarray(sac_steps, float), np.asarray(sac_hit))}
        ratio = ratio_of_medians(reach["MBPO"][0], reach["SAC"][0], seed=0)
        return (module.the_model_saves_real_experience(reach, ratio, "MBPO", "SAC")["verdict"],
                module.the_gain_is_not_the_update_ratio(reach, ratio, "MBPO", "SAC")["verdict"],
                module.samples_not_compute(reach, reach, "MBPO", "SAC")["verdict"])

    # every run censored at its budget: a ratio of budgets (0.38 here) measures nothing
    assert verdicts([6000] * 5, [False] * 5, [16000] * 5, [False] * 5) == ("untestable",) * 3
    # one SAC run sustains it and no MBPO run does: MBPO did not get there, not untestable
    assert verdicts([6000] * 5, [False] * 5, [2000] + [16000] * 4, [True] + [False] * 4) == (
        "not reproduced", "not reproduced", "partly")
    # MBPO 4x fewer on every seed: the first claim holds
    assert verdicts([1000, 1100, 900, 1050, 950], [True] * 5, [4000, 4400, 3900, 4200, 4100],
                    [True] * 5)[0] == "reproduced"


def test_dreamer_collapse_rule_needs_falls_with_the_first_settings_only():
    from dyna_robot.infra.registry import experiment_module

    module = experiment_module("dreamer_robot")

    def series(former, v3, rose):
        def summary(reached, fell):
            return {"reached": reached, "collapsed": fell, "recovered": 0,
                    "changes": {"critic_error": {"rose_in": rose, "of": fell, "median_before": 0.1,
                                                 "median_at": 5.0}} if fell else {}}
        return {module.FORMER: {"collapse": summary(*former)}, "Dreamer, state": {"collapse": summary(*v3)}}

    verdict = lambda *a: module.v3_keeps_what_the_first_settings_lose(series(*a))["verdict"]  # noqa: E731
    assert verdict((3, 2), (3, 0), 2) == "reproduced"
    assert verdict((3, 2), (3, 0), 1) == "partly"  # the critic's error did not rise at one fall
    assert verdict((3, 2), (3, 1), 2) == "not reproduced"  # V3's fell too
    assert verdict((3, 1), (3, 0), 1) == "not reproduced"  # the first settings fell in only 1 of 3
    assert verdict((0, 0), (3, 0), 0) == "untestable"


def test_mpc_horizon_bootstrap_effect_is_v_minus_plain_per_horizon():
    from dyna_robot.infra.registry import experiment_module

    module = experiment_module("mpc_horizon")
    auc = {"k = 1": np.array([0.2, 0.3, 0.25]), "k = 1, V": np.array([0.5, 0.6, 0.55]),
           "k = 5": np.array([0.6, 0.5, 0.7]), "k = 5, V": np.array([0.4, 0.3, 0.5])}
    effect = module.bootstrap_effect(auc, (1, 5), seed=0)
    assert effect["k = 1"]["mean"] == pytest.approx(0.3) and effect["k = 1"]["higher"] == 1.0
    assert effect["k = 5"]["mean"] == pytest.approx(-0.2) and effect["k = 5"]["lower"] == 1.0
    assert effect["k = 5"]["ci"][1] < 0 < effect["k = 1"]["ci"][0]
    # one seed has no paired interval
    assert module.bootstrap_effect({label: v[:1] for label, v in auc.items()}, (1, 5), seed=0) == {}


def test_mpc_value_error_rule_needs_v_rising_with_distance_at_every_horizon():
    from dyna_robot.infra.registry import experiment_module

    module = experiment_module("mpc_value_error")

    def verdict(slopes):
        return module.the_bootstrap_cancels_the_shaping(slopes, gamma=0.99, seed=0)["verdict"]

    rising, flat = [0.8, 0.9, 1.0, 0.7, 0.95], [0.1, -0.2, 0.05, -0.1, 0.15]
    assert verdict({5: rising, 10: rising}) == "reproduced"
    assert verdict({5: rising, 10: flat}) == "partly"
    assert verdict({5: flat, 10: [-x for x in rising]}) == "not reproduced"  # falling is not rising
    assert verdict({5: [0.9], 10: [0.9]}) == "untestable"


def test_mpc_value_error_measures_the_shapings_distance_and_checks_runs():
    from dyna_robot.infra.registry import experiment_module
    from dyna_robot.mpc import MPCConfig

    module = experiment_module("mpc_value_error")
    config = MPCConfig()
    world = config.make_env().unwrapped.world
    (g_row, g_col), (s_row, s_col) = world.maze.goal, world.maze.start
    # observations: the centre of a cell, in the world's units (position over the maze's size)
    at = lambda row, col: [(col + 0.5) / world.n_cols, (row + 0.5) / world.n_rows, 0.0, 0.0]
    d_goal, d_start = module.maze_distance(config, np.array([at(g_row, g_col), at(s_row, s_col)]))
    assert d_goal < 0.6 < 5 < d_start  # G's centre is at G; S lies a long way round the maze
    rows = [{"step": 0, "eval_success": 0.0}, {"step": 600, "eval_success": 0.5}]
    theirs = [{"step": [0, 600], "eval_success": [0.0, 0.5]}, {"step": [0, 601], "eval_success": [0.0, 0.5]}]
    assert module.same_evaluations(rows, theirs, 0) is True
    assert module.same_evaluations(rows, theirs, 1) is False
    assert module.same_evaluations(rows, None, 0) is None


# -- verdicts decided on intervals -------------------------------------------------------

from dyna_robot.stats import intervals  # noqa: E402
from dyna_robot.infra.experiment import INCONCLUSIVE, overall_verdict  # noqa: E402
from dyna_robot.infra.rules import above, all_of, any_of, below  # noqa: E402

SHARE = Rule(reproduced=above("close", 0.5, "in more than {threshold:.0%} of the runs"),
             partly=Test("in any run", lambda m: m["close"]["k"] > 0))


def test_wilson_matches_the_textbook_values_and_stays_in_0_1():
    low, high = intervals.wilson(12, 30)  # 40% of 30: about 25% to 58%
    assert (round(low, 3), round(high, 3)) == (0.246, 0.577)  # (Wilson 1927)
    assert intervals.wilson(0, 10)[0] == 0.0 and intervals.wilson(10, 10)[1] == 1.0
    assert 0.27 < intervals.wilson(0, 10)[1] < 0.28  # the "rule of three" is 0.3
    with pytest.raises(ValueError):
        intervals.wilson(11, 10)


@pytest.mark.parametrize("k, n, verdict", [
    (12, 30, INCONCLUSIVE),        # 40% [25%, 58%] straddles 50%
    (140, 300, INCONCLUSIVE),      # 46.7% [41%, 52%]: still straddles
    (27, 30, REPRODUCED),          # 90% [74%, 97%]
    (3, 30, PARTLY),               # 10% [3%, 26%]: wholly below 50%, wholly above 0
    (0, 30, NOT_REPRODUCED)])      # in no run
def test_a_share_rule_decides_on_the_wilson_interval(k, n, verdict):
    assert SHARE.judge({"close": intervals.share(k, n)}) == verdict


def test_an_inconclusive_claim_says_how_many_runs_would_decide_it():
    record = claim_by_rule("trial 3 near-optimal", SHARE, {"close": intervals.share(12, 30)},
                           "12 of 30 runs")
    assert record["verdict"] == INCONCLUSIVE
    assert record["value"] == 0.4 and record["n"] == 30 and record["interval"][0] < 0.5
    needed = record["runs_to_decide"]
    low, high = intervals.wilson(round(0.4 * needed), needed)
    assert high < 0.5 and needed > 30  # at 40% that many runs put the interval below 50%
    assert f"about {needed} runs" in record["evidence"] and "straddles" in record["evidence"]


def test_combinators_are_three_valued():
    yes = Test("yes", lambda m: True)
    no = Test("no", lambda m: False)
    maybe = above("x", 0.5, "x above {threshold}")
    m = {"x": intervals.share(12, 30)}
    assert all_of(yes, maybe).holds(m) is None and all_of(no, maybe).holds(m) is False
    assert any_of(yes, maybe).holds(m) is True and any_of(no, maybe).holds(m) is None
    assert below("x", 0.7, "below {threshold}").holds(m) is True
    assert below("x", 0.5, "below {threshold}").holds(m) is None
    assert all_of(yes, maybe).text == "yes and x above 0.5"


def test_a_bootstrap_mean_narrows_with_more_runs():
    rng = np.random.default_rng(1)
    few, many = intervals.mean(rng.normal(1, 1, 10), seed=0), intervals.mean(rng.normal(1, 1, 1000), seed=0)
    assert few["interval"][0] < few["value"] < few["interval"][1]
    width = lambda m: m["interval"][1] - m["interval"][0]  # noqa: E731
    assert width(many) < width(few) / 5
    assert intervals.mean([1.0, 2.0, 3.0], seed=0) == intervals.mean([1.0, 2.0, 3.0], seed=0)


def test_claims_of_ours_and_structural_checks_do_not_lift_the_report_verdict():
    from dyna_robot.infra.experiment import claim
    ours = claim("(ours) the contrast network", REPRODUCED, "", role="ours")
    report = claim("the report's network", NOT_REPRODUCED, "")
    assert overall_verdict([ours, report]) == NOT_REPRODUCED
    assert overall_verdict([claim("x", INCONCLUSIVE, ""), claim("y", INCONCLUSIVE, "")]) == INCONCLUSIVE
    with pytest.raises(ValueError):
        claim("x", REPRODUCED, "", role="a whim")


@pytest.mark.parametrize("verdicts, overall", [
    ((REPRODUCED, REPRODUCED), REPRODUCED),
    ((REPRODUCED, INCONCLUSIVE), PARTLY),          # some reproduced, some undecided
    ((NOT_REPRODUCED, INCONCLUSIVE), NOT_REPRODUCED),  # none reproduced: not "partly"
    ((INCONCLUSIVE, INCONCLUSIVE), INCONCLUSIVE),
    ((REPRODUCED, NOT_REPRODUCED), PARTLY),
    ((PARTLY, INCONCLUSIVE), PARTLY)])
def test_the_overall_verdict_never_says_partly_where_nothing_reproduced(verdicts, overall):
    from dyna_robot.infra.experiment import claim
    assert overall_verdict([claim(str(i), v, "") for i, v in enumerate(verdicts)]) == overall
