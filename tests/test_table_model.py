import numpy as np
import pytest

from dyna_robot.report.table_model import HypotheticalStarts, PerfectModel, TableModel
from dyna_robot.worlds import UP, GridWorld

L = np.array([0])


def test_deterministic_table_keeps_the_last_outcome():
    m = TableModel(1, 5, 4)
    m.observe(L, np.array([2]), np.array([1]), np.array([0.0]), np.array([3]))
    m.observe(L, np.array([2]), np.array([1]), np.array([1.0]), np.array([4]))
    r, s2, known = m.predict(L, np.array([2, 2]), np.array([1, 0]), np.random.default_rng(0))
    assert (r[0], s2[0], known[0]) == (1.0, 4, True)
    assert not known[1]  # never tried


def test_stochastic_table_samples_outcomes_in_proportion_to_counts():
    m = TableModel(1, 5, 4, stochastic=True)
    for s2, r, times in ((3, 0.0, 3), (4, 1.0, 1)):
        for _ in range(times):
            m.observe(L, np.array([2]), np.array([1]), np.array([r]), np.array([s2]))
    n = 100_000
    r, s2, known = m.predict(np.zeros(n, dtype=int), np.full(n, 2), np.full(n, 1), np.random.default_rng(0))
    assert known.all()
    assert np.mean(s2 == 4) == pytest.approx(0.25, abs=0.01)
    assert set(np.unique(s2)) == {3, 4}
    np.testing.assert_array_equal(r, (s2 == 4).astype(float))  # the reward goes with its outcome


def test_starts_come_from_what_was_visited():
    starts = HypotheticalStarts(2, 10, 4, "visited_pair")
    starts.observe(np.array([0, 1]), np.array([3, 7]), np.array([1, 2]))
    starts.observe(np.array([0]), np.array([5]), np.array([0]))
    s, a = starts.sample(np.array([0, 1]), 1000, np.random.default_rng(0))
    assert set(zip(s[:, 0], a[:, 0])) == {(3, 1), (5, 0)}
    assert set(zip(s[:, 1], a[:, 1])) == {(7, 2)}
    with pytest.raises(ValueError):
        HypotheticalStarts(1, 10, 4, "nowhere")


def test_perfect_model_answers_as_the_world_even_for_untried_pairs():
    world = GridWorld()
    m = PerfectModel(world, 1)
    below_goal = world.maze.state(1, 8)
    r, s2, known = m.predict(L, np.array([below_goal]), np.array([UP]), np.random.default_rng(0))
    assert known[0] and s2[0] == world.goal_state and r[0] == 1.0
    s, a = m.sample_starts(L, 500, np.random.default_rng(0))
    assert a is None and world.goal_state not in s and set(np.unique(s)) <= set(world.free_states)


def test_the_compiled_stochastic_answer_is_the_numpy_formulas_bit_for_bit():
    """``predict`` of a stochastic table (``_sample_outcomes``) against the numpy version:
    x' the first outcome whose cumulative count exceeds u times the total, r its mean."""
    rng = np.random.default_rng(0)
    model = TableModel(3, 12, 4, stochastic=True)
    for _ in range(300):
        lanes, s, a, s2 = (rng.integers(0, n, 4) for n in (3, 12, 4, 12))
        model.observe(lanes, s, a, rng.choice([0.0, 1.0, -1.0, 0.3], 4), s2)
    for shape in [(3,), (5, 3)]:  # one start per lane, or n starts per lane
        lanes, s, a = (rng.integers(0, n, shape) for n in (3, 12, 4))
        r, x2, known = model.predict(lanes, s, a, np.random.default_rng(1))
        counts = model.counts[model._key(lanes, s, a)]
        cumulative = counts.cumsum(axis=-1)
        u = np.random.default_rng(1).random(shape + (1,)) * cumulative[..., -1:]
        expected_x2 = np.minimum((cumulative <= u).sum(axis=-1), 11)
        n_seen = np.take_along_axis(counts, expected_x2[..., None], -1)[..., 0]
        sums = model.reward_sums[model._key(lanes, s, a)]
        sums = np.take_along_axis(sums, expected_x2[..., None], -1)[..., 0]
        assert np.array_equal(x2, expected_x2) and x2.dtype == expected_x2.dtype
        assert np.array_equal(r, sums / np.maximum(n_seen, 1.0))
