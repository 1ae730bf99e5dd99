"""The §4.3 experiments' verdict rules (sec_4_3_neural_dyna, fig_4_10, fig_4_11,
sec_4_3_model_errors), fed synthetic numbers: each verdict follows from a 95% interval,
inconclusive where the interval straddles the report's threshold, and a claim about the
package's contrast network is marked as ours."""

import numpy as np
import pytest

from dyna_robot.stats import intervals
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.registry import experiment_module


@pytest.fixture(scope="module")
def dyna():
    return experiment_module("sec_4_3_neural_dyna")


@pytest.fixture(scope="module")
def claims():
    """The §4.3 claims and their rules, which sec_4_3_neural_dyna and network_choices share."""
    from dyna_robot.infra import neural_dyna_claims
    return neural_dyna_claims


@pytest.fixture(scope="module")
def f410():
    return experiment_module("fig_4_10_path_length_vs_p")


def steps_with(trial_2_longer: int, trial_3_close: int, runs: int = 30) -> np.ndarray:
    """(runs, 3) steps: the first ``trial_2_longer`` runs have a longer trial 2, the first
    ``trial_3_close`` a trial 3 of 14 steps."""
    steps = np.tile([100.0, 50.0, 40.0], (runs, 1))
    steps[:trial_2_longer, 1] = 200
    steps[:trial_3_close, 2] = 14
    return steps


@pytest.mark.parametrize("k, verdict", [(25, "reproduced"), (14, "inconclusive"),
                                        (16, "inconclusive"), (5, "not reproduced")])
def test_usually_is_a_share_whose_wilson_interval_clears_one_half(claims, k, verdict):
    steps = steps_with(k, k)
    assert claims.the_second_trial_is_longer("x", steps)["verdict"] == verdict
    record = claims.the_third_trial_is_close_to_optimal("x", steps)
    assert record["verdict"] == verdict and record["n"] == 30
    low, high = intervals.wilson(k, 30)
    assert record["interval"] == pytest.approx([low, high])
    if verdict == "inconclusive":
        assert "runs_to_decide" in record


def test_the_contrast_networks_claims_are_ours(claims):
    from dyna_robot.report.neural_dyna import REPORT_NETWORK_S4, TRAINED_NETWORK, is_ours

    record = claims.the_third_trial_is_close_to_optimal("net", steps_with(25, 25), ours=True)
    assert record["role"] == "ours" and record["claim"].startswith("(ours) net")
    assert "role" not in claims.the_third_trial_is_close_to_optimal("net", steps_with(25, 25))
    assert is_ours(TRAINED_NETWORK) and not is_ours(REPORT_NETWORK_S4)


def test_oblivious_needs_a_model_better_than_always_moves(claims):
    rule = claims.oblivious_rule(0.24)
    repeated = intervals.share(25, 30)
    better = intervals.mean(np.full(30, 0.20) + np.linspace(-0.01, 0.01, 30), seed=0)
    no_better = intervals.mean(np.full(30, 0.25), seed=0)
    straddling = intervals.mean(np.linspace(0.20, 0.28, 30), seed=0)
    assert rule.judge({"repeated": repeated, "hit": repeated, "wrong": better}) == "reproduced"
    assert rule.judge({"repeated": repeated, "hit": repeated, "wrong": no_better}) == "not reproduced"
    assert rule.judge({"repeated": repeated, "hit": repeated, "wrong": straddling}) == "inconclusive"
    # bumps at ignored pairs in most runs, but repeatedly in few: partly
    assert rule.judge({"repeated": intervals.share(3, 30), "hit": repeated, "wrong": better}) == "partly"


def test_self_correcting_is_a_paired_difference_over_runs(claims):
    rule = claims.SELF_CORRECTING
    rng = np.random.default_rng(0)
    there = rng.uniform(0.6, 0.9, 30)
    big = {"runs": 30, "there": intervals.mean(there, 0),
           "more": intervals.difference(paired_difference(there, there - 0.4, 0))}
    assert rule.judge(big) == "reproduced"
    noise = rng.normal(0, 0.1, 30)
    small = {"runs": 30, "there": intervals.mean(there * 0.3, 0),
             "more": intervals.difference(paired_difference(there * 0.3, there * 0.3 + noise, 0))}
    assert rule.judge(small) == "inconclusive"
    assert rule.judge({**small, "runs": 1}) == "untestable"


def test_p1_is_the_worst_on_path_length_with_an_interval_against_each_p(f410):
    rng = np.random.default_rng(1)
    ps = (1.0, 0.9, 0.5)
    long, short = rng.normal(800, 100, 30), rng.normal(200, 100, 30)

    def verdict(last):
        conv = [np.full(30, 9)] * len(ps)
        return f410.the_deterministic_world_is_the_worst("x", ps, last, conv, 8, seed=0)["verdict"]
    assert verdict([long, short, short]) == "reproduced"
    # P = 1 shorter than P = 0.5 beyond noise: not the worst, whatever P = 0.9 says
    assert verdict([long, short, rng.normal(1400, 100, 30)]) == "not reproduced"
    # as long as P = 0.9 within noise: undecided
    assert verdict([long, short, rng.normal(800, 100, 30)]) == "inconclusive"


def test_rank_correlation_over_runs_has_a_bootstrap_interval(f410):
    rng = np.random.default_rng(2)
    ps = (1.0, 0.8, 0.6)
    rising = [rng.normal(10 * p, 1, 30) for p in ps]  # more P, more: positive
    rho = f410.rank_correlation(ps, rising, seed=0)
    assert rho["value"] > 0.7 and rho["interval"][0] > 0.5 and rho["n"] == 90
    flat = f410.rank_correlation(ps, [np.full(30, 0.25)] * 3, seed=0)
    assert flat["value"] == 0 and flat["interval"] == [0.0, 0.0]
    noise = f410.rank_correlation(ps, [rng.normal(0, 1, 30) for _ in ps], seed=0)
    assert noise["interval"][0] < noise["value"] < noise["interval"][1]
    # ties share their mean rank, as the package's spearman
    from dyna_robot.stats.intervals import average_ranks
    np.testing.assert_array_equal(average_ranks(np.array([[3.0, 1, 1, 2]])), [[4, 1.5, 1.5, 3]])


def test_noise_helps_is_untestable_only_where_no_p_converges(f410):
    ps = (1.0, 0.5)
    never = [np.full(30, 9), np.full(30, 9)]
    assert f410.noise_helps_to_converge("x", ps, never, 8, seed=0)["verdict"] == "untestable"
    rng = np.random.default_rng(3)
    slower = [rng.integers(1, 4, 30), rng.integers(5, 10, 30)]  # noise: more trials
    assert f410.noise_helps_to_converge("x", ps, slower, 8, seed=0)["verdict"] == "not reproduced"


def test_a_route_after_5_trials_is_a_wilson_share():
    module = experiment_module("fig_4_11_policy_maps")
    greedy = np.full(30, np.inf)
    greedy[:16] = 14
    record = module.the_policy_leads_to_g_after_5_trials("x", greedy)
    assert record["verdict"] == "inconclusive" and record["n"] == 30
    greedy[:26] = 16
    assert module.the_policy_leads_to_g_after_5_trials("x", greedy)["verdict"] == "reproduced"
    record = module.no_preferred_action_after_trial_1("x", np.full(30, 1.0), seed=0, ours=True)
    assert record["verdict"] == "untestable" and record["role"] == "ours" and record["n"] == 30


def test_model_errors_decide_on_paired_differences_over_runs():
    module = experiment_module("sec_4_3_model_errors")
    rng = np.random.default_rng(4)

    def verdict(on, off):
        return module.the_model_is_corrected_where_it_matters("x", on, off, seed=0)["verdict"]
    start = rng.uniform(0.2, 0.3, 30)
    flat = np.vstack([start] * 5)
    halved = np.vstack([start, *(start * 0.3 + rng.normal(0, 0.01, 30) for _ in range(4))])
    falls = np.vstack([start, *(start * 0.8 for _ in range(4))])
    assert verdict(halved, flat) == "reproduced"
    assert verdict(falls, flat) == "partly"
    assert verdict(flat, flat) == "not reproduced"  # nothing is ever corrected
    # a fall on the paths no larger than elsewhere's, within noise
    e = rng.normal(0, 0.05, 30)
    wobble = np.vstack([start, *(start * 0.8 + e - e.mean() for _ in range(4))])
    assert verdict(falls, wobble) == "inconclusive"


@pytest.mark.parametrize("name", ["sec_4_3_neural_dyna", "fig_4_10_path_length_vs_p",
                                  "fig_4_11_policy_maps", "sec_4_3_model_errors", "table_vs_network"])
def test_no_report_experiment_runs_the_contrast_network(name):
    """The contrast network (never run by the report) lives in contrast_network only: a report
    script's own agents leave it out, and its CONTRAST_AGENTS hold it for contrast_network."""
    module = experiment_module(name)
    from dyna_robot.report.neural_dyna import TRAINED_NETWORK

    def is_contrast(agent):
        return getattr(agent, "label", None) == TRAINED_NETWORK.label or (
            getattr(agent, "network_model", {}).get("hidden") == list(TRAINED_NETWORK.hidden)
            or getattr(agent, "network_model", {}).get("hidden") == TRAINED_NETWORK.hidden)

    assert not any(is_contrast(a) for a in module.AGENTS)
    assert any(is_contrast(a) for a in module.CONTRAST_AGENTS)
    assert experiment_module("contrast_network").SOURCES.count(name) == 1
