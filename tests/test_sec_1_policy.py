"""The §1 policy experiment (``experiments/sec_1_policy.py``): the greedy choice takes the
argmax with random ties, the determinism measure reads 1/4 for equal values and 1 for a
dominant one and counts only real steps, the rules decide on intervals, and a small run
writes decided claims and repeats itself under one seed."""

import argparse
import importlib.util

import numpy as np
import pytest

from dyna_robot.infra.experiment import INCONCLUSIVE, NOT_REPRODUCED, PARTLY, REPRODUCED, VERDICTS
from dyna_robot.infra.registry import EXPERIMENTS_DIR, ORDER
from dyna_robot.report.policies import Boltzmann, Greedy
from dyna_robot.report.tabular import ConstantGain, TabularQ


def _script():
    spec = importlib.util.spec_from_file_location("sec_1_policy_under_test",
                                                  EXPERIMENTS_DIR / "sec_1_policy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


sec2 = _script()


def around(value, low, high, n=30):
    return {"value": value, "interval": [low, high], "n": n, "method": "paired bootstrap",
            "unit": ""}


def test_greedy_takes_the_argmax_and_breaks_ties_at_random():
    rng = np.random.default_rng(0)
    q = np.tile([[0.1, 0.7, 0.7, 0.2]], (4000, 1))
    chosen = Greedy().choose(q, rng)
    assert set(np.unique(chosen)) == {1, 2}  # both maxima, never another action
    assert 0.45 < np.mean(chosen == 1) < 0.55
    dominant = Greedy().choose(np.array([[0.0, 0.0, 0.0, 0.3]] * 100), rng)
    assert (dominant == 3).all()
    ties = Greedy().choose(np.zeros((4000, 4)), rng)
    assert np.bincount(ties, minlength=4).min() > 850  # all four, about 1000 each


def test_greedy_and_boltzmann_take_the_same_action_from_the_same_draw_while_q_ties():
    """Common random numbers: with Q-hat all 0 both choices are uniform by one draw a row."""
    zeros = np.zeros((500, 4))
    a = Greedy().choose(zeros, np.random.default_rng(3))
    b = Boltzmann(sec2.TEMPERATURE).choose(zeros, np.random.default_rng(3))
    assert np.array_equal(a, b)


def test_determinism_is_a_quarter_for_equal_values_and_one_for_a_dominant_action():
    boltzmann = Boltzmann(sec2.TEMPERATURE)
    rows = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0]])
    p = sec2.most_likely_probability(boltzmann, rows)
    assert p[0] == pytest.approx(0.25)
    assert p[1] == pytest.approx(1.0, abs=1e-6)
    assert p[2] == pytest.approx(0.5, abs=1e-4)  # two maxima share it
    assert sec2.most_likely_probability(Greedy(), rows[2:]) == pytest.approx(0.5)
    # the printed formula (temperature 1) on Q in [0, 1] stays far from deterministic
    assert sec2.most_likely_probability(Boltzmann(1.0), rows[1:2]) == pytest.approx(
        np.e / (np.e + 3))


def test_real_choices_count_real_steps_only_and_reset_each_trial():
    learner = TabularQ(2, 3, 4, gamma=0.9, gain=ConstantGain(0.5), policy=Greedy(),
                       rng=np.random.default_rng(0))
    learner.q[1, 2] = [0.0, 1.0, 0.0, 0.0]
    learner.q[0, 1] = [1.0, 0.0, 0.0, 0.0]
    choices = sec2.RealChoices(learner)
    lanes = np.array([0, 1])
    for _ in range(2):  # real steps: lane 0 where Q ties, lane 1 where one action dominates
        assert learner.act(lanes, np.array([0, 2]))[1] == 1
    learner.act(lanes, np.array([1, 0]), hypothetical=True)  # planning: not counted
    assert choices.trial_means() == pytest.approx([0.25, 1.0])
    assert choices.trial_means() == pytest.approx([0.0, 0.0])  # reset: nothing since


def test_becomes_deterministic_needs_a_rise_at_each_stage_and_a_high_level():
    rule = sec2.BECOMES_DETERMINISTIC
    rising = {"early_rise": around(0.5, 0.45, 0.55), "late_rise": around(0.1, 0.05, 0.15),
              "rise": around(0.6, 0.55, 0.65), "last": around(0.95, 0.93, 0.97)}
    assert rule.judge(rising) == REPRODUCED
    # the measured shape: up to trial 4, then down, and never near 1
    falling = dict(rising, late_rise=around(-0.05, -0.07, -0.03), last=around(0.74, 0.71, 0.77))
    assert rule.judge(falling) == PARTLY
    assert rule.judge(dict(falling, rise=around(-0.1, -0.2, -0.05))) == NOT_REPRODUCED
    assert rule.judge(dict(rising, late_rise=around(0.01, -0.02, 0.04))) == INCONCLUSIVE


def test_stuck_where_boltzmann_escapes_is_decided_on_the_paired_differences():
    rule = sec2.STUCK_WHERE_BOLTZMANN_ESCAPES
    stuck = around(0.25, 0.1, 0.4)
    assert rule.judge({"stuck": stuck, "longer": around(1.2, 0.7, 1.8)}) == REPRODUCED
    assert rule.judge({"stuck": stuck, "longer": around(-0.5, -1, -0.1)}) == PARTLY
    assert rule.judge({"stuck": around(-0.2, -0.4, -0.1), "longer": around(-1, -2, -0.5)}) \
        == NOT_REPRODUCED
    assert rule.judge({"stuck": around(0.1, -0.05, 0.3), "longer": around(0.5, -0.1, 1.0)}) \
        == INCONCLUSIVE


def test_a_small_run_writes_decided_claims_on_common_random_numbers():
    record = sec2.run(argparse.Namespace(quick=True, seed=4, runs=2, trials=3))
    assert len(record["claims"]) == 2
    assert all(c["verdict"] in VERDICTS and c["evidence"] and "interval" in c
               for c in record["claims"])
    for name in sec2.POLICIES:
        assert (record["series"][name]["determinism"][:, 0] == 0.25).all()  # trial 1: Q-hat all 0
    # trial 1 is the same walk under both policies (common random numbers)
    assert np.array_equal(record["series"]["greedy"]["steps"][:, 0],
                          record["series"]["Boltzmann"]["steps"][:, 0])
    assert ORDER.index("sec_1_policy") == ORDER.index("fig_3_lookup_table") + 1


@pytest.mark.parametrize("policy", ["Boltzmann", "greedy"])
def test_one_seed_gives_the_same_numbers(policy):
    world = sec2.GridWorld(p=1.0)
    runs = [sec2.run_policy(world, sec2.POLICIES[policy], 2, 3, 5, None) for _ in range(2)]
    for key in ("steps", "determinism", "greedy_path"):
        assert np.array_equal(runs[0][key], runs[1][key])
