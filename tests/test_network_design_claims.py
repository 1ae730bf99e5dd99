"""The rules of the world-model network's design experiments (report §4.1-4.2: Figs.
4.1-4.9, hidden layers, sample size, noisy samples), fed synthetic measures: each verdict
follows from the 95% interval against the threshold the rule names, inconclusive where
the interval straddles it."""

import json

import numpy as np
import pytest

from dyna_robot.infra.experiment import INCONCLUSIVE, NOT_REPRODUCED, PARTLY, REPRODUCED
from dyna_robot.infra.registry import EXPERIMENTS_DIR, experiment_module
from dyna_robot.report.evaluation import spearman

NAMES = ("fig_4_1_representations", "fig_4_2_hidden_units", "fig_4_5_step_size",
         "fig_4_8_momentum", "sec_4_2_hidden_layers", "sec_4_2_sample_size",
         "sec_4_2_noisy_samples")


def around(value, low, high, n=10, method="bootstrap"):
    return {"value": value, "interval": [low, high], "n": n, "method": method, "unit": ""}


def test_fig_4_1_similar_needs_the_interval_inside_the_tolerance():
    rule = experiment_module("fig_4_1_representations").SAME_WAY
    assert rule.judge({"wide - narrow": around(0.01, -0.03, 0.04)}) == REPRODUCED
    # the committed 1.5-point sign difference: a straddling interval decides nothing
    assert rule.judge({"wide - narrow": around(0.048, -0.01, 0.10)}) == INCONCLUSIVE
    assert rule.judge({"wide - narrow": around(0.12, 0.07, 0.18)}) == NOT_REPRODUCED
    assert rule.judge({"wide - narrow": around(-0.12, -0.18, -0.07)}) == NOT_REPRODUCED


def test_fig_4_1_similar_then_worse_has_two_parts():
    rule = experiment_module("fig_4_1_representations").SIMILAR_THEN_WORSE
    similar, worse = around(0.0, -0.02, 0.02), around(0.1, 0.05, 0.15)
    unlike, better = around(0.2, 0.1, 0.3), around(-0.1, -0.15, -0.05)
    assert rule.judge({"miss 3 - 4 early": similar, "err 3 - 4 end": worse}) == REPRODUCED
    assert rule.judge({"miss 3 - 4 early": similar, "err 3 - 4 end": better}) == PARTLY
    assert rule.judge({"miss 3 - 4 early": unlike, "err 3 - 4 end": better}) == NOT_REPRODUCED
    assert rule.judge({"miss 3 - 4 early": similar,
                       "err 3 - 4 end": around(0.0, -0.1, 0.1)}) == INCONCLUSIVE


def test_fig_4_2_monotone_is_a_pooled_share_and_the_rho_helper_brackets_its_value():
    module = experiment_module("fig_4_2_hidden_units")
    from dyna_robot.stats import intervals
    assert module.MONOTONE.judge({"monotone": intervals.share(40, 40)}) == REPRODUCED
    assert module.MONOTONE.judge({"monotone": intervals.share(36, 40)}) == INCONCLUSIVE
    assert module.MONOTONE.judge({"monotone": intervals.share(20, 40)}) == NOT_REPRODUCED
    rng = np.random.default_rng(1)
    a = rng.normal(size=40)
    rho = module.spearman_measure(a, a + rng.normal(scale=0.5, size=40), seed=0, n_bootstrap=400)
    assert rho["interval"][0] < rho["value"] < rho["interval"][1] and rho["interval"][0] > 0.5
    assert module.SATURATION.judge({"saturation": rho, "weight_rms": rho}) == REPRODUCED
    weak = module.spearman_measure(a, rng.normal(size=40), seed=0, n_bootstrap=400)
    assert weak["interval"][0] < 0 < weak["interval"][1]
    assert module.SATURATION.judge({"saturation": rho, "weight_rms": weak}) == INCONCLUSIVE


def test_fig_4_5_adequate_is_absolute_against_the_constant_output():
    rule = experiment_module("fig_4_5_step_size").ADEQUATE
    assert rule.judge({"ratio": around(0.3, 0.2, 0.4)}) == REPRODUCED
    assert rule.judge({"ratio": around(0.45, 0.26, 0.68)}) == INCONCLUSIVE
    assert rule.judge({"ratio": around(0.7, 0.6, 0.9)}) == PARTLY
    assert rule.judge({"ratio": around(1.1, 1.02, 1.2)}) == NOT_REPRODUCED


def test_fig_4_5_strange_needs_the_intervals_not_4_against_3_networks():
    rule = experiment_module("fig_4_5_step_size").STRANGE
    clear = {"jumps 0.1": around(0.03, 0.015, 0.05), "0.1 - 0.05": around(0.02, 0.005, 0.04)}
    assert rule.judge(clear) == REPRODUCED
    assert rule.judge({**clear, "0.1 - 0.05": around(0.003, -0.01, 0.02)}) == INCONCLUSIVE
    assert rule.judge({**clear, "0.1 - 0.05": around(-0.02, -0.04, -0.005)}) == PARTLY
    assert rule.judge({**clear, "jumps 0.1": around(0.005, 0.0, 0.009)}) == NOT_REPRODUCED


def test_reach_cycles_counts_a_network_that_never_gets_there_as_the_last_cycle():
    module = experiment_module("fig_4_5_step_size")
    curves = np.array([[1.0, 0.6, 0.4, 0.3], [1.0, 0.9, 0.8, 0.7]])
    assert module.reach_cycles(curves, 0.5).tolist() == [2, 3]


def test_fig_4_8_no_convergence_reads_the_ratio_interval():
    rule = experiment_module("fig_4_8_momentum").NO_CONVERGENCE
    worse = around(0.3, 0.1, 0.5)
    assert rule.judge({"ratio 0.9": around(1.2, 0.95, 1.4), "MOM 0.9 - 0.5": worse}) == REPRODUCED
    assert rule.judge({"ratio 0.9": around(0.9, 0.8, 1.0), "MOM 0.9 - 0.5": worse}) == INCONCLUSIVE
    assert rule.judge({"ratio 0.9": around(0.6, 0.5, 0.7), "MOM 0.9 - 0.5": worse}) == PARTLY


def test_hidden_layers_slower_is_the_interval_of_measured_cpu_time():
    module = experiment_module("sec_4_2_hidden_layers")
    assert module.LONGER.judge({"ratio": around(1.6, 1.5, 1.7)}) == REPRODUCED
    assert module.LONGER.judge({"ratio": around(1.3, 1.1, 1.5)}) == INCONCLUSIVE
    assert module.LONGER.judge({"ratio": around(1.15, 1.05, 1.2)}) == PARTLY
    assert module.LONGER.judge({"ratio": around(0.9, 0.8, 0.98)}) == NOT_REPRODUCED
    from dyna_robot.report.model_fitting import NetworkSetting
    settings = [NetworkSetting(hidden=h) for h in module.LAYERS]
    times = module.time_trainings(settings, seeds=2, cycles=2, repeats=2, seed=0)
    assert times.shape == (2, 2) and (times > 0).all()


def test_sample_size_is_a_trend_not_a_strict_fall_and_ranks_need_no_scipy():
    module = experiment_module("sec_4_2_sample_size")
    rng = np.random.default_rng(0)
    sizes = np.array([120, 240, 480, 960, 1920, 3360])
    y = rng.integers(0, 4, size=(7, 6)).astype(float)  # ties within rows
    assert np.allclose(module.spearman_rows(sizes, y), [spearman(sizes, row) for row in y])
    # falling but for one bump on every seed (the committed 960 bump): still a clear trend
    errors = np.tile([0.83, 0.80, 0.77, 0.81, 0.73, 0.72], (10, 1)) + rng.normal(0, 0.005, (10, 6))
    from dyna_robot.stats import intervals
    rho = intervals.mean(module.spearman_rows(sizes, errors), seed=0)
    assert module.MORE_IS_BETTER.judge({"rho": rho}) == REPRODUCED
    assert module.MORE_IS_BETTER.judge({"rho": around(-0.2, -0.5, 0.1)}) == INCONCLUSIVE


def test_noisy_samples_adequate_reads_the_trivial_baseline_at_every_size():
    module = experiment_module("sec_4_2_noisy_samples")
    rule = module.adequate_rule((100, 1000))
    clear, straddle, fails = around(0.05, 0.03, 0.07), around(0.02, -0.01, 0.05), around(0, -0.02, 0.01)
    assert rule.judge({"trivial - noisy 100": clear, "trivial - noisy 1000": clear}) == REPRODUCED
    assert rule.judge({"trivial - noisy 100": fails, "trivial - noisy 1000": clear}) == PARTLY
    assert rule.judge({"trivial - noisy 100": straddle, "trivial - noisy 1000": fails}) == INCONCLUSIVE
    assert rule.judge({"trivial - noisy 100": fails, "trivial - noisy 1000": fails}) == NOT_REPRODUCED


@pytest.mark.parametrize("name", NAMES)
def test_every_committed_claim_carries_a_measure(name):
    record = json.loads((EXPERIMENTS_DIR.parent / "figures" / f"{name}.json").read_text())
    for c in record["claims"]:
        assert {"value", "interval", "n"} <= set(c), (name, c["claim"])
        low, high = c["interval"]
        assert low <= high and c["n"] >= 1
