"""The claims given to the report's statements that had no experiment: the §5 start cell,
"DOWN from the start not learned", free-space convergence, the final screen's
probabilities, "hard to tune", adequacy in a stochastic world, self-correction with respect
to sample size, the map after 2 trials, and the choices each network verdict rests on.
Each rule is fed synthetic numbers on both sides of its threshold."""

import numpy as np

from dyna_robot.infra.experiment import (INCONCLUSIVE, NOT_REPRODUCED, PARTLY, REPRODUCED,
                                         UNTESTABLE)
from dyna_robot.infra.registry import experiment_module
from dyna_robot.infra.results_page import choice_dependence
from dyna_robot.report.evaluation import optimal_q, spearman
from dyna_robot.report.neural_dyna import (LOOKUP_TABLE, REPORT_NETWORK, choices_text, naming_choices,
                                           unreported_choices)
from dyna_robot.report.neural_q import SECTION_5_START, section_5_world
from dyna_robot.stats import intervals
from dyna_robot.worlds import DOWN, RIGHT, UP
from dyna_robot.worlds.maze import shortest_path, shortest_path_length

S5 = experiment_module("sec_5_neural_q")
S5S = experiment_module("sec_5_neural_q_settings")
S43 = experiment_module("sec_4_3_neural_dyna")
F410 = experiment_module("fig_4_10_path_length_vs_p")
F411 = experiment_module("fig_4_11_policy_maps")


# -- the §5 start cell ----------------------------------------------------------------------

def test_the_section_5_start_gives_the_screen_s_17_step_route_and_a_13_step_optimum():
    world = section_5_world()
    assert world.maze.start == SECTION_5_START == (3, 0)
    assert shortest_path_length(world.maze) == 13
    q_star = optimal_q(world, 0.9)
    s = world.start_state
    best = set(np.flatnonzero(q_star[s] >= q_star[s].max() - 1e-12))
    assert best == {DOWN, RIGHT}  # "DOWN from the start" begins an optimal path
    # the route over the top is 17 steps: 3 up, 6 right, 3 down, 2 right, 3 up
    route = ([(3, 0), (2, 0), (1, 0), (0, 0)] + [(0, c) for c in range(1, 7)]
             + [(1, 6), (2, 6), (3, 6), (3, 7), (3, 8), (2, 8), (1, 8), (0, 8)])
    obstacles = world.maze.obstacles
    assert all(abs(r1 - r2) + abs(c1 - c2) == 1 and not obstacles[r2, c2]
               for (r1, c1), (r2, c2) in zip(route, route[1:]))
    assert len(route) - 1 == 17 and route[-1] == world.maze.goal
    # a bump-free path's length has the parity of the Manhattan distance: odd from (3, 0),
    # even from Fig. 2's S at (2, 0), where no such path takes 17 steps
    goal = np.array(world.maze.goal)
    assert np.abs(goal - (3, 0)).sum() % 2 == 1 and np.abs(goal - (2, 0)).sum() % 2 == 0
    assert q_star[s, UP] < q_star[s, DOWN]


def test_fig_2_keeps_its_own_start():
    assert shortest_path_length(experiment_module("fig_3_lookup_table").GridWorld(p=1.0).maze) == 14
    assert shortest_path(section_5_world().maze)[0] == (3, 0)


def _q_with_greedy_start(world, actions):
    q = np.zeros((len(actions), world.n_states, 4))
    for k, a in enumerate(actions):
        q[k, world.start_state, a] = 1.0
    return q


def test_down_not_learned_asks_more_of_it_in_the_runs_that_fail_to_improve():
    world = section_5_world()
    q_star = optimal_q(world, 0.9)
    runs = 40
    shortest = np.full((runs, 3), 13.0)
    shortest[: runs // 2] = 17.0  # half the runs end above the optimum of 13
    linked = _q_with_greedy_start(world, [UP] * (runs // 2) + [DOWN] * (runs // 2))
    c = S5.down_from_the_start_is_not_learned(world, shortest, linked, q_star, 0)
    assert c["verdict"] == REPRODUCED and c["value"] == 1.0
    # RIGHT is as good a first move as DOWN: not DOWN everywhere is no link to failing
    right = _q_with_greedy_start(world, [RIGHT] * runs)
    assert S5.down_from_the_start_is_not_learned(world, shortest, right, q_star, 0)["verdict"] == NOT_REPRODUCED
    at_optimum = np.full((runs, 3), 13.0)  # nothing fails to improve: nothing to explain
    assert S5.down_from_the_start_is_not_learned(world, at_optimum, linked, q_star, 0)["verdict"] == UNTESTABLE


# -- §5 free space and the final screen -------------------------------------------------------

def test_churn_by_third_counts_changes_of_the_greedy_action():
    greedy = np.zeros((7, 2, 3), dtype=int)  # (trials, runs, states)
    greedy[1::2, 0] = 1  # run 0 flips every trial, run 1 never
    thirds = S5.churn_by_third(greedy, np.arange(3))
    assert thirds.shape == (3, 2)
    assert np.allclose(thirds[:, 0], 1.0) and np.allclose(thirds[:, 1], 0.0)


def test_free_space_converges_when_the_churn_falls_below_five_percent():
    rng = np.random.default_rng(0)
    first = 0.4 + 0.05 * rng.random(30)
    assert S5.free_space_converges_eventually(np.stack([first, first / 2, 0.01 + 0.01 * rng.random(30)]),
                                              0)["verdict"] == REPRODUCED
    assert S5.free_space_converges_eventually(np.stack([first, first, 0.2 + 0.01 * rng.random(30)]),
                                              0)["verdict"] == PARTLY
    assert S5.free_space_converges_eventually(np.stack([first, first, first + 0.1]),
                                              0)["verdict"] == NOT_REPRODUCED


def test_the_screen_is_read_at_the_temperature_where_q_star_gives_0_99_below_g():
    world = section_5_world()
    q_star = optimal_q(world, 0.9)
    t = S5.screen_temperature(world, q_star)
    assert 0.01 < t < 0.05 and np.isclose(S5.best_probability_below_g(world, q_star, t), 0.99)
    # at the package's temperature not even Q* reaches the screen's 0.99 below G
    assert S5.best_probability_below_g(world, q_star, 0.05) < 0.9
    converged = np.repeat(q_star[None], 20, axis=0)  # Q-hat = Q*: the screen's numbers
    assert S5.the_final_screen_probabilities(world, converged, q_star, 0)["verdict"] == REPRODUCED
    sharper = converged.copy()
    sharper[:, :, RIGHT] += 0.2  # free-space gaps far above Q*'s: probabilities near 1
    assert S5.the_final_screen_probabilities(world, sharper, q_star, 0)["verdict"] == PARTLY


def test_hard_to_tune_counts_the_changes_that_move_the_outcome():
    rng = np.random.default_rng(1)
    default = 0.10 + 0.002 * rng.standard_normal(10)
    moved = {f"s{i}": (default + 0.05 + 0.002 * rng.standard_normal(10), 0.0) for i in range(5)}
    left = {f"t{i}": (default + 0.0005 * rng.standard_normal(10), 0.0) for i in range(3)}
    c = S5S.hard_to_tune(default, {**moved, **left}, 0)
    assert c["verdict"] == REPRODUCED and c["value"] == 5 / 8
    left = {f"t{i}": (default + 0.0005 * rng.standard_normal(10), 0.0) for i in range(6)}
    assert S5S.hard_to_tune(default, {**dict(list(moved.items())[:2]), **left}, 0)["verdict"] == NOT_REPRODUCED
    diverged = {f"d{i}": (np.array([]), 1.0) for i in range(4)}  # most runs diverged: moved
    four_left = dict(list(left.items())[:4])
    assert S5S.hard_to_tune(default, {**diverged, **four_left}, 0)["verdict"] == REPRODUCED


# -- §4: stochastic world, sample size, the map after 2 trials --------------------------------

def test_adequate_in_a_stochastic_world_is_read_at_p_0_8():
    ps = (1.0, 0.8)
    good = [np.full(40, 30.0), np.full(40, 15.0)]
    assert F410.adequate_in_a_stochastic_world("a", ps, good, 8)["verdict"] == REPRODUCED
    bad = [np.full(40, 15.0), np.full(40, np.inf)]
    assert F410.adequate_in_a_stochastic_world("a", ps, bad, 8)["verdict"] == NOT_REPRODUCED
    assert F410.adequate_in_a_stochastic_world("a", (1.0, 0.5), good, 8)["verdict"] == UNTESTABLE


def test_self_correcting_with_sample_size_needs_the_dependence_to_weaken():
    rng = np.random.default_rng(2)
    runs, trials = 60, 5
    first = rng.integers(100, 3000, runs)
    steps = np.column_stack([first] + [np.full(runs, 20)] * (trials - 1))
    wrong = np.zeros((trials, runs))
    wrong[0] = 0.3 - first / 1e4 + 0.01 * rng.random(runs)  # short walk, worse model
    wrong[1:] = 0.05 + 0.01 * rng.random((trials - 1, runs))  # corrected: no dependence left
    c = S43.self_correcting_with_respect_to_sample_size("a", steps, {"wrong_share": wrong}, 0)
    assert c["verdict"] == REPRODUCED
    wrong[1:] = wrong[0]  # never corrected: the dependence stays
    c = S43.self_correcting_with_respect_to_sample_size("a", steps, {"wrong_share": wrong}, 0)
    assert c["verdict"] == PARTLY
    collapsed = wrong.copy()
    collapsed[1:] = 0.25  # the last model one answer everywhere: no correlation, no correction
    c = S43.self_correcting_with_respect_to_sample_size("a", steps, {"wrong_share": collapsed}, 0)
    assert c["verdict"] == PARTLY
    wrong[:] = 0.25  # the trivial model whatever the walk: sample size does not matter
    c = S43.self_correcting_with_respect_to_sample_size("a", steps, {"wrong_share": wrong}, 0)
    assert c["verdict"] == NOT_REPRODUCED


def test_most_cells_decided_after_2_trials():
    one = np.full(20, 0.1)
    assert F411.most_cells_have_a_best_action_after_2_trials("a", np.full(20, 0.8), one, 0)["verdict"] == REPRODUCED
    assert F411.most_cells_have_a_best_action_after_2_trials("a", np.full(20, 0.2), one, 0)["verdict"] == NOT_REPRODUCED


def test_rank_correlation_matches_spearman_and_its_weakening_is_paired():
    rng = np.random.default_rng(3)
    x = rng.integers(0, 10, 50).astype(float)  # ties
    y = x + rng.normal(0, 2, 50)
    m = intervals.rank_correlation(x, y, 0)
    assert np.isclose(m["value"], spearman(x, y)) and m["interval"][0] > 0.5
    w = intervals.rank_correlation_weakening(x, y, rng.normal(size=50), 0)
    assert w["interval"][0] > 0  # the dependence on x is gone in the second measure
    assert intervals.rank_correlation(x, y, 0) == m  # the same seed, the same interval


# -- the choices each network verdict rests on ------------------------------------------------

def test_network_claims_name_the_package_s_choices_and_table_claims_do_not():
    assert unreported_choices(LOOKUP_TABLE) is None
    claims = naming_choices(REPORT_NETWORK, [{"claim": "x"}])
    assert claims[0]["unreported_choices"]["unit function"] == "tanh units, targets -1/+1"
    assert naming_choices(LOOKUP_TABLE, [{"claim": "x"}]) == [{"claim": "x"}]
    once = choices_text("logistic", "raw", 1.0)  # a network trained once: no momentum between
    assert once == {"unit function": "logistic units, targets 0/1",
                    "analog input scaling": "the raw cell indices", "initial weights": "uniform in +-1"}


def _sensitivity(verdict_default, verdict_other, differs):
    claim = lambda v, d="same": {"verdict": v, "n": 300, "differs from default": d}  # noqa: E731
    return {"schedules": {"each sample once": "net"},
            "choices": {"unit function": {"settings": {
                "tanh": {"label": "tanh", "default": True,
                         "schedules": {"each sample once": {"claims": {"oblivious": claim(verdict_default)}}}},
                "logistic": {"label": "logistic, targets 0/1",
                             "schedules": {"each sample once": {"claims": {
                                 "oblivious": claim(verdict_other, differs)}}}}}}}}


def test_the_results_page_says_which_choice_a_verdict_depends_on():
    c = {"claim": "net: the model ignores some obstacles.", "claim_key": "oblivious",
         "unreported_choices": {"unit function": "tanh units, targets -1/+1"}}
    items = dict(choice_dependence(c, _sensitivity(REPRODUCED, NOT_REPRODUCED, "decisive")))
    assert "tanh units" in items["Rests on"]
    assert "unit function" in items["Depends on"] and NOT_REPRODUCED in items["Depends on"]
    items = dict(choice_dependence(c, _sensitivity(REPRODUCED, REPRODUCED, "same")))
    assert items["Depends on"].startswith("none of the 1 choices")
    assert choice_dependence({"claim": "table: x"}, _sensitivity(REPRODUCED, REPRODUCED, "same")) == []


def test_the_section_5_temperature_is_a_positive_number_from_the_command_line():
    import argparse

    import pytest

    from dyna_robot.infra.arguments import positive_number
    assert positive_number("0.019") == 0.019
    for bad in ("0", "-1", "inf", "nan", "x"):
        with pytest.raises(argparse.ArgumentTypeError):
            positive_number(bad)
