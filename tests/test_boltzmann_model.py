"""The Boltzmann-machine world model of report §6's future work: it learns transition
probabilities, samples valid next states from them, and plans in the one Dyna loop."""

import numpy as np
import pytest

from dyna_robot.report.agents import boltzmann_model_dyna_q, dyna_agent
from dyna_robot.report.boltzmann_model import BoltzmannWorldModel
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.report.tabular import ConstantGain, VisitGain
from dyna_robot.worlds import GridWorld
from dyna_robot.worlds.grid import RIGHT, UP

WORLD = GridWorld(p=0.8, bump_reward=-1.0)
CELL = int(WORLD.nonterminal_states[10])  # row 1, column 4: free on every side
COMMON = dict(policy=Boltzmann(0.05), gain=ConstantGain(0.5), gamma=0.9)


def trained_on_one_pair(learning="exact", lanes=2, seed=0, n=400, **kw):
    """A machine shown ``n`` outcomes of (CELL, RIGHT) per lane: RIGHT 80%, UP 20%."""
    model = BoltzmannWorldModel(WORLD, lanes, np.random.default_rng(seed), learning=learning, **kw)
    draws = np.random.default_rng(seed + 1)
    right, up = WORLD.next_state[CELL, RIGHT], WORLD.next_state[CELL, UP]
    for _ in range(n):
        went_up = draws.random(lanes) < 0.2
        model.observe(np.arange(lanes), np.full(lanes, CELL), np.full(lanes, RIGHT),
                      np.zeros(lanes), np.where(went_up, up, right))
    model.end_trial(np.arange(lanes))
    return model, right, up


def sampled_share(model, lane, cell, n, rng):
    _, x2, known = model.predict(np.full(n, lane), np.full(n, CELL), np.full(n, RIGHT), rng)
    assert known.all()
    return np.mean(x2 == cell)


def test_it_learns_a_known_stochastic_transition_and_its_gibbs_samples_follow_it():
    model, right, up = trained_on_one_pair()
    for lane in range(2):
        seen_up = model.outcomes[lane, CELL, RIGHT, UP] / model.outcomes[lane, CELL, RIGHT].sum()
        exact = model.distribution(lane, CELL, RIGHT)
        assert abs(exact[up] - seen_up) < 0.02 and abs(exact[right] - (1 - seen_up)) < 0.02
        assert abs(exact[up] - 0.2) < 0.05
        share = sampled_share(model, lane, up, 2000, np.random.default_rng(7))
        assert abs(share - exact[up]) < 0.04  # 2000 draws: 4 standard errors ~ 0.036


def test_contrastive_divergence_learns_it_too():
    model, right, up = trained_on_one_pair("cd", updates_per_trial=300, learning_rate=0.1,
                                           momentum=0.5)
    for lane in range(2):
        assert abs(model.distribution(lane, CELL, RIGHT)[up] - 0.2) < 0.07


def test_an_untrained_machine_is_far_from_the_learned_one():
    # the test above can fail: before learning the outcome is spread over the five moves
    model = BoltzmannWorldModel(WORLD, 1, np.random.default_rng(0))
    p = model.distribution(0, CELL, RIGHT)
    assert p[WORLD.next_state[CELL, RIGHT]] < 0.6


def test_samples_are_cells_one_move_away_and_bumps_carry_the_bump_reward():
    model, _, _ = trained_on_one_pair(lanes=1, n=50)
    rng = np.random.default_rng(3)
    states = rng.choice(WORLD.n_states, size=(200, 1))
    actions = rng.integers(0, 4, size=(200, 1))
    r, x2, known = model.predict(np.zeros((200, 1), dtype=int), states, actions, rng)
    assert known.all() and x2.shape == states.shape
    assert ((x2 >= 0) & (x2 < WORLD.n_states)).all()
    rows, cols = np.divmod(states, 9)
    rows2, cols2 = np.divmod(x2, 9)
    assert (np.abs(rows2 - rows) + np.abs(cols2 - cols) <= 1).all()  # one move or none
    np.testing.assert_array_equal(r[x2 == states], -1.0)
    np.testing.assert_array_equal(r[x2 != states], 0.0)  # no cell entered with a reward yet
    p = model.distribution(np.zeros(len(states), dtype=int), states[:, 0], actions[:, 0])
    np.testing.assert_allclose(p.sum(axis=-1), 1.0)


def test_the_reward_of_entering_g_is_remembered():
    model = BoltzmannWorldModel(WORLD, 1, np.random.default_rng(0))
    below = WORLD.goal_state + 9
    model.observe(np.array([0]), np.array([below]), np.array([UP]), np.array([1.0]),
                  np.array([WORLD.goal_state]))
    model.end_trial(np.array([0]))
    r, x2, _ = model.predict(np.zeros(500, dtype=int), np.full(500, below), np.full(500, UP),
                             np.random.default_rng(1))
    assert (x2 == WORLD.goal_state).any()
    np.testing.assert_array_equal(r[x2 == WORLD.goal_state], 1.0)


def test_same_seed_same_samples_and_another_seed_other_samples():
    def samples(seed):
        model, _, _ = trained_on_one_pair(seed=0, n=100)
        return model.predict(np.zeros(300, dtype=int), np.full(300, CELL), np.full(300, RIGHT),
                             np.random.default_rng(seed))[1]
    np.testing.assert_array_equal(samples(5), samples(5))
    assert (samples(5) != samples(6)).any()


@pytest.mark.parametrize("kw, words", [
    (dict(hidden=0), "hidden must be an integer >= 1"),
    (dict(gibbs_steps=1.5), "gibbs_steps must be an integer >= 1"),
    (dict(learning_rate=-1), "learning_rate must be a finite number > 0"),
    (dict(learning_rate=float("nan")), "learning_rate must be a finite number > 0"),
    (dict(momentum=1.0), "momentum must be below 1"),
    (dict(learning="annealing"), "learning must be one of ('exact', 'cd')"),
    (dict(start="visited_pair"), "start must be one of ('any_state', 'visited_state')"),
])
def test_bad_arguments_are_refused_naming_the_argument(kw, words):
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        BoltzmannWorldModel(WORLD, 2, np.random.default_rng(0), **kw)


def test_bad_questions_are_refused_naming_them():
    model = BoltzmannWorldModel(WORLD, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="actions must be integers 0..3"):
        model.predict(np.zeros(1, dtype=int), np.array([CELL]), np.array([4]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="states must be integers 0..53"):
        model.distribution(0, 54, 0)
    with pytest.raises(ValueError, match="moved more than one cell"):
        model.observe(np.array([0]), np.array([0]), np.array([0]), np.array([0.0]), np.array([20]))


def test_it_is_composed_with_the_lookup_table_q_hat_like_the_network():
    model, learner = boltzmann_model_dyna_q(WORLD, 2, rng=np.random.default_rng(0), hidden=8, **COMMON)
    assert isinstance(model, BoltzmannWorldModel) and model.hidden == 8 and model.n_actions == 4
    same, _ = dyna_agent(WORLD, 2, model="boltzmann", learner="table", rng=np.random.default_rng(0),
                         **COMMON)
    assert isinstance(same, BoltzmannWorldModel)


@pytest.mark.slow
def test_a_quick_dyna_run_with_it_shortens_the_trials():
    """In the random world, the §4 schedule with the machine as the model and the gain
    sequence of eq. (1): the first trial is a random walk, the last ones follow what
    planning learned."""
    rng = np.random.default_rng(0)
    model, learner = boltzmann_model_dyna_q(WORLD, 6, rng=rng, policy=Boltzmann(0.05),
                                            gain=VisitGain(0.8), gamma=0.9)
    result = run_trials(WORLD, model, learner, n_trials=4, n_hypothetical=2000, rng=rng,
                        planning="after_trial", max_steps_per_trial=3000)
    steps = result["steps"]
    assert steps[:, -2:].mean() < 0.5 * steps[:, 0].mean(), steps
