"""The rules of the lookup-table experiments (Figs. 1-3, §1, the textbook cross-check and
the §6 robot), fed synthetic measures: each verdict follows from the 95% interval against
the threshold the rule names, inconclusive where the interval straddles it."""

import importlib.util

import numpy as np
import pytest

from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import FUTURE_WORK, INCONCLUSIVE, NOT_REPRODUCED, PARTLY, \
    REPRODUCED, UNTESTABLE
from dyna_robot.infra.registry import EXPERIMENTS_DIR
from dyna_robot.worlds import GridWorld


def script(name):
    spec = importlib.util.spec_from_file_location(f"lookup_{name}", EXPERIMENTS_DIR / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def around(value, low, high, n=30, method="bootstrap"):
    return {"value": value, "interval": [low, high], "n": n, "method": method, "unit": ""}


fig3 = script("fig_3_lookup_table")


def test_fig_3_random_world_is_read_against_the_optimal_policys_expected_steps():
    expected = {"deterministic": 14.0, "random": fig3.optimal_expected_steps(GridWorld(p=0.8))}
    assert 19.0 < expected["random"] < 21.0  # about 19.8 steps at P = 0.8
    assert fig3.optimal_expected_steps(GridWorld()) == pytest.approx(14.0)
    rule = fig3.both_worlds_rule(expected)
    # the committed run's 56 steps passed the old 25%-of-trial-1 rule; 2x 19.8 it does not
    assert rule.judge({"random": around(56.2, 51, 61), "deterministic": around(23, 21, 25)}) == PARTLY
    assert rule.judge({"random": around(30, 26, 34), "deterministic": around(23, 21, 25)}) == REPRODUCED
    assert rule.judge({"random": around(38, 33, 44), "deterministic": around(23, 21, 25)}) == INCONCLUSIVE
    assert rule.judge({"random": around(500, 400, 600), "deterministic": around(450, 300, 600)}) \
        == NOT_REPRODUCED


def test_fig_3_quickly_and_local_minima_decide_on_intervals():
    quick = fig3.quickly_rule(14)
    assert quick.judge({"N=50": around(17, 16, 18), "N=5": around(75, 61, 90)}) == REPRODUCED
    assert quick.judge({"N=50": around(17, 16, 18), "N=5": around(130, 100, 160)}) == INCONCLUSIVE
    assert quick.judge({"N=50": around(400, 200, 760), "N=5": around(370, 250, 500)}) == NOT_REPRODUCED
    minima = fig3.local_minima_rule(14)
    share = intervals.share(22, 30)
    assert minima.judge({"not_optimal": share, "last_5": around(23, 21, 25)}) == REPRODUCED
    assert minima.judge({"not_optimal": share, "last_5": around(27, 25, 30)}) == INCONCLUSIVE
    # the printed temperature: greedy paths optimal, behaviour a random walk
    assert minima.judge({"not_optimal": intervals.share(0, 10), "last_5": around(450, 300, 600)}) \
        == NOT_REPRODUCED


def test_fig_3_perfect_model_can_but_need_not():
    rule = fig3.perfect_rule(14)
    assert rule.judge({"perfect": intervals.share(7, 30), "second": around(17, 16, 18)}) == REPRODUCED
    # no run took the optimum, and trial 2 is near it: "can" is not refuted by 0 of 10
    assert rule.judge({"perfect": intervals.share(0, 10), "second": around(18, 16, 21)}) == INCONCLUSIVE
    # trial 2 a random walk: not reproduced
    assert rule.judge({"perfect": intervals.share(0, 10), "second": around(460, 300, 700)}) \
        == NOT_REPRODUCED


def test_fig_3_claims_at_the_package_temperature_are_ours():
    assert fig3._role(fig3.REPORT_TEMPERATURE) is None and fig3.REPORT_TEMPERATURE == 1.0
    assert fig3._role(fig3.TEMPERATURE) == "ours"
    assert fig3._text("The x.", fig3.TEMPERATURE).startswith("(ours)")


def test_sec_1_gain_keeps_falling_on_paired_intervals():
    rule = script("sec_1_gain").KEEPS_FALLING
    fall = lambda v, lo, hi: around(v, lo, hi, method="paired bootstrap")
    assert rule.judge({"first_fall": fall(-0.03, -0.04, -0.02), "last_fall": fall(-0.01, -0.02, -0.005)}) \
        == REPRODUCED
    assert rule.judge({"first_fall": fall(-0.03, -0.04, -0.02), "last_fall": fall(-0.001, -0.004, 0.002)}) \
        == INCONCLUSIVE
    assert rule.judge({"first_fall": fall(-0.03, -0.04, -0.02), "last_fall": fall(0.01, 0.005, 0.02)}) == PARTLY
    assert rule.judge({"first_fall": fall(0.01, 0.005, 0.02), "last_fall": fall(0.01, 0.005, 0.02)}) \
        == NOT_REPRODUCED


def test_sutton_barto_interval_is_a_bootstrap_over_runs():
    sb = script("sutton_barto_fig_8_2")
    steps = np.full((30, 50), 14.0)
    steps[:, :3] = 300.0  # every run above 20 for three episodes: reached at episode 4
    m = sb.reached_with_interval(steps, seed=0)
    assert m["value"] == 4 and m["interval"] == [4.0, 4.0] and m["n"] == 30
    steps[0, 40] = 400.0  # one run's late excursion lifts the mean curve above 20 at episode 41
    m = sb.reached_with_interval(steps, seed=0)
    assert m["value"] == 42 and m["interval"][0] == 4.0 and m["interval"][1] == 42.0
    window = {f"n={n}": around(t, t, t) for n, t in sb.TEXTBOOK_EPISODES.items()}
    diffs = {"n=0 - n=5": around(20, 18, 22), "n=5 - n=50": around(2, 1, 3)}
    assert sb.PLANNING_SPEEDS_UP.judge({**window, **diffs}) == REPRODUCED
    assert sb.PLANNING_SPEEDS_UP.judge({**window, "n=50": around(3, 3, 41), **diffs}) == INCONCLUSIVE


def test_fig_1_is_a_structural_check_that_fails_loudly():
    fig1 = script("fig_1_dyna_architecture")
    c = fig1.three_components_around_the_world(["dyna.run_dyna"])
    assert c["verdict"] == UNTESTABLE and c["role"] == "structural check" and c["n"] == 1
    with pytest.raises(RuntimeError, match="no_such_block"):
        fig1.three_components_around_the_world(["dyna.no_such_block"])


def test_the_robot_claims_are_future_work_with_a_measure():
    rw = script("robot_world").one_map_two_worlds(True, True, 28)
    assert rw["verdict"] == FUTURE_WORK and rw["value"] == 28 and rw["n"] == 1
    assert "FAILS" in script("robot_world").one_map_two_worlds(True, False, 200)["evidence"]
