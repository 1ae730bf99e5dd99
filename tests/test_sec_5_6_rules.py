"""The verdict rules of §5 (sec_5_neural_q, sec_5_neural_q_settings) and §6
(table_vs_network), fed synthetic numbers: each is decided on its 95% interval, so a
straddling interval gives inconclusive, and a claim about the package's contrast network
never lifts the report's verdict."""

import numpy as np
import pytest

from dyna_robot.infra.experiment import INCONCLUSIVE, NOT_REPRODUCED, PARTLY, REPRODUCED, overall_verdict
from dyna_robot.stats.paired import independent_difference, paired_difference
from dyna_robot.infra.registry import experiment_module
from dyna_robot.report.neural_model import NeuralWorldModel
from dyna_robot.worlds import GridWorld

TVN = experiment_module("table_vs_network")
S5 = experiment_module("sec_5_neural_q")
S5S = experiment_module("sec_5_neural_q_settings")


# -- table_vs_network ----------------------------------------------------------------------

def test_always_moves_is_scored_through_the_networks_decode():
    world = GridWorld(p=1.0)  # 0 for bumps: "moved" at the outer wall decodes to "stays", right
    model = NeuralWorldModel(world, 1, np.random.default_rng(0), representation=4)
    right = TVN.always_moves_right(model, world)
    pairs = right[model.pair_states, model.pair_actions]
    assert len(pairs) == 184 and pairs.sum() == 165  # 89.7%, not the 75% of "never bumps"
    bumps = world.bumps[model.pair_states, model.pair_actions]
    stays = world.next_state[model.pair_states, model.pair_actions] == model.pair_states
    # every bump it gets wrong is one into an inner obstacle, where the decode moves it in
    assert pairs[~bumps].sum() >= pairs.sum() - bumps.sum()
    assert (pairs[bumps & stays]).any() and not pairs[bumps].all()
    enters_g = world.next_state[model.pair_states, model.pair_actions] == world.goal_state
    assert not pairs[enters_g].any()  # "no goal reward" is wrong where the move enters G


def _untried(net, moves):
    return {"untried_right": np.asarray(net, float), "untried_always_moves_right": np.asarray(moves, float),
            "always_moves_right_all_pairs": 0.897}


def _generalization(once, s4):
    results = {f"{TVN.ONCE.label}, P=1": _untried(*once), f"{TVN.S4.label}, P=1": _untried(*s4)}
    return TVN.generalization_occurs(results, seed=0)


MOVES = [0.84, 0.80, 0.86, 0.83, 0.85, 0.82, 0.84, 0.86, 0.81, 0.85]


def test_generalization_is_decided_on_the_paired_interval_against_always_moves():
    same = (MOVES, MOVES)  # answering as "always moves" does on every pair: no generalization
    assert _generalization(same, same)["verdict"] == NOT_REPRODUCED
    better = ([m + 0.05 for m in MOVES], MOVES)
    record = _generalization(better, same)
    assert record["verdict"] == REPRODUCED and record["interval"][0] > 0 and record["n"] == 10
    # equal in 8 of 10 runs, better in 2: the interval touches 0, so no verdict either way
    two = ([m + (0.05 if i < 2 else 0.0) for i, m in enumerate(MOVES)], MOVES)
    worse = ([m - 0.08 for m in MOVES], MOVES)
    record = _generalization(two, worse)
    assert record["verdict"] == INCONCLUSIVE and record["interval"][0] <= 0 < record["interval"][1]
    assert _generalization(worse, worse)["verdict"] == NOT_REPRODUCED
    # a run whose first walk tried every pair (NaN) is left out of the pairing
    nan = ([np.nan] + [m + 0.05 for m in MOVES[1:]], MOVES)
    assert _generalization(nan, same)["n"] == 9


def test_the_contrast_network_claims_are_ours_and_never_lift_a_report_verdict():
    results = {f"{TVN.CONTRAST}, P=1": _untried([m + 0.05 for m in MOVES], MOVES)}
    ours = TVN.the_contrast_network_generalizes(results, seed=0)
    assert ours["role"] == "ours" and ours["claim"].startswith("(ours)") and ours["verdict"] == REPRODUCED
    report = _generalization((MOVES, MOVES), (MOVES, MOVES))
    assert overall_verdict([ours, report]) == NOT_REPRODUCED


def _agent(first, n_trials=20):
    first = np.asarray(first)
    return {"first_good_trial": first, "steps": np.zeros((len(first), n_trials))}


def test_trials_to_a_good_path_count_never_as_one_more_than_the_trials():
    assert TVN.trials_to_good(_agent([2, 0, 5])).tolist() == [2.0, 21.0, 5.0]


def test_a_slow_network_q_needs_its_interval_above_zero():
    table = _agent([2, 2, 3, 2, 2, 3, 2, 2, 0, 2])
    by = {(lab, "P=1"): {"runs reaching a good path": 0.5, "trials to a good path (median of those)": 3,
                         "best path (median)": 16} for lab in (TVN.TABLE.label, TVN.TABLE_NETWORK_Q.label)}

    def verdict(netq):
        results = {f"{TVN.TABLE.label}, P=1": table, f"{TVN.TABLE_NETWORK_Q.label}, P=1": _agent(netq)}
        return TVN.a_network_q_is_slow_to_converge(results, by, seed=0)["verdict"]

    assert verdict([0] * 10) == REPRODUCED  # never a good path: slower beyond noise
    assert verdict([1] * 10) == NOT_REPRODUCED  # faster on every run
    assert verdict([2, 2, 3, 2, 2, 3, 2, 2, 0, 2]) == INCONCLUSIVE  # the same runs: no verdict


# -- sec_5_neural_q ------------------------------------------------------------------------

@pytest.mark.parametrize("k, verdict", [(9, REPRODUCED), (5, INCONCLUSIVE), (1, PARTLY),
                                        (0, NOT_REPRODUCED)])
def test_the_17_step_path_is_a_wilson_share_of_runs(k, verdict):
    from dyna_robot.stats import intervals
    assert S5.REACHES_17.judge({"reached": intervals.share(k, 10)}) == verdict


def test_a_reward_spreading_is_judged_on_the_trained_networks_too():
    untrained = [1.0, 0.95, 1.0, 0.98, 1.0, 0.97, 1.0, 0.99, 1.0, 0.96]
    high = [[0.9, 0.8, 0.95, 0.85, 0.9, 0.92, 0.88, 0.9, 0.86, 0.91]]
    low = [[0.1, 0.2, 0.15, 0.3, 0.1, 0.25, 0.2, 0.1, 0.15, 0.2]]
    straddle = [[0.9, 0.1, 0.8, 0.2, 0.7, 0.3, 0.9, 0.1, 0.6, 0.4]]
    verdict = lambda trained: S5.a_reward_raises_the_action_everywhere(untrained, trained, [1], seed=0)["verdict"]  # noqa: E731
    assert verdict(high) == REPRODUCED
    assert verdict(low) == PARTLY  # the untrained network only: nearly automatic there
    assert verdict(straddle) == INCONCLUSIVE
    # a probe that hardly moves Q (None) is left out; a run counts its other probes
    record = S5.a_reward_raises_the_action_everywhere(untrained, [[None] * 10, high[0]], [1, 2], seed=0)
    assert record["verdict"] == REPRODUCED and record["n"] == 10


def test_left_and_down_slower_is_a_paired_interval_not_a_ranking_of_medians():
    rng = np.random.default_rng(0)
    updates = np.tile([27.0, 22.0, 38.0, 13.0], (10, 1)) + rng.uniform(0, 1, (10, 4))  # UP DOWN RIGHT LEFT
    free = np.arange(5)
    q_star = np.zeros((5, 4))

    def verdict(extra):  # the error of LEFT and DOWN minus that of RIGHT and UP, per run
        q = np.full((10, 5, 4), 0.02)
        q[:, :, [1, 3]] += np.asarray(extra)[:, None, None]
        return S5.rare_actions_are_learned_slowly(updates, q, q_star, free, seed=0)["verdict"]

    assert verdict(np.full(10, 0.007)) == REPRODUCED
    # larger in the median but not beyond the spread of the runs
    assert verdict(np.array([0.03, -0.02, 0.02, -0.025, 0.01, -0.01, 0.02, -0.015, 0.005, -0.01])) == INCONCLUSIVE
    assert verdict(np.full(10, -0.005)) == PARTLY  # fewer updates, but not learned more slowly


def test_unlearning_needs_the_far_walk_beyond_the_control_in_most_runs():
    start = np.full(10, 0.5)
    far = np.stack([start, start * (1 - np.array([0.6, 0.5, 0.7, 0.55, 0.65, 0.6, 0.5, 0.7, 0.6, 0.55]))], 1)
    same = np.stack([start, start], 1)
    verdict = lambda f, c: S5.a_walk_far_from_the_goal_unlearns(f, c, seed=0)["verdict"]  # noqa: E731
    assert verdict(far, same) == REPRODUCED
    assert verdict(far, far) == NOT_REPRODUCED  # no more than the control
    # a run whose Q was still near 0 explodes a relative drop; the absolute drops do not
    tiny = far.copy()
    tiny[0] = [1e-6, -0.3]
    assert verdict(tiny, same) == REPRODUCED
    # lowered by >= 20% in 6 of 10 runs: Wilson 31% to 83% straddles 50%
    some = np.stack([start, start * (1 - np.array([0.6, 0.5, 0.7, 0.55, 0.65, 0.6, 0.1, 0.1, 0.1, 0.1]))], 1)
    assert verdict(some, same) == INCONCLUSIVE
    assert verdict(np.stack([start, start * 0.9], 1), same) == PARTLY  # lower, but by 10%


# -- sec_5_neural_q_settings ---------------------------------------------------------------

def test_settings_claims_are_decided_on_their_intervals():
    small = np.array([0.12, 0.13, 0.14, 0.12, 0.13, 0.11, 0.12, 0.14, 0.13, 0.12])
    record = S5S.small_eta_prevents_oscillations(independent_difference(small, small + 0.08, 0),
                                                 small, small + 0.08, 0)
    assert record["verdict"] == REPRODUCED and record["n"] == 20
    shuffled = np.roll(small, 3) + np.array([0.05, -0.05] * 5)
    assert S5S.small_eta_prevents_oscillations(independent_difference(small, shuffled, 0), small,
                                               shuffled, 0)["verdict"] == INCONCLUSIVE
    near, far = np.zeros(10), small + 0.02

    def stabilise(near, right):
        return S5S.states_near_g_stabilise(paired_difference(near, far, 0), near, far, right, 0.8, 0.4,
                                           seed=0)["verdict"]

    assert stabilise(near, np.ones(10)) == REPRODUCED
    assert stabilise(near, np.full(10, 0.2)) == PARTLY  # stable near G, but on wrong actions
    assert stabilise(far + np.array([0.05, -0.05] * 5), np.ones(10)) == INCONCLUSIVE
