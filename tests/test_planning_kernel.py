"""The compiled planning steps 3-5 (``Learner.choose_and_update``) against the protocol's
act-then-update, and the models' answers for every action at once."""

import copy

import numpy as np
import pytest

from dyna_robot.dyna import run_dyna
from dyna_robot.loop_parts import Learner
from dyna_robot.report.agents import table_model_neural_q, tabular_dyna_q
from dyna_robot.report.neural_q import NeuralQ
from dyna_robot.report.planning_kernel import boltzmann_choice
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.table_model import PerfectModel, TableModel
from dyna_robot.report.tabular import ConstantGain, TabularQ, VisitGain
from dyna_robot.worlds import GridWorld

WORLD = GridWorld()


class ReplayedDraws:
    """A generator stand-in whose ``random(shape)`` hands out a fixed stream in order."""

    def __init__(self, stream):
        self.stream, self.at = np.asarray(stream), 0

    def random(self, shape):
        n = int(np.prod(shape))
        out = self.stream[self.at:self.at + n].reshape(shape)
        self.at += n
        return out


def planning_inputs(n_lanes, n, seed, n_active=None, unknown=0.2):
    rng = np.random.default_rng(seed)
    states = rng.choice(WORLD.nonterminal_states, (n, n_lanes))
    next_states = rng.integers(0, WORLD.n_states, (n, n_lanes, 4))
    rewards = (rng.random((n, n_lanes, 4)) < 0.3).astype(float)
    known = rng.random((n, n_lanes, 4)) >= unknown
    if n_active is None:
        n_active = np.full(n, n_lanes)
    return np.arange(n_lanes), states, rewards, next_states, known, np.asarray(n_active)


def learners(kind, n_lanes, seed):
    rng = np.random.default_rng(seed)
    if kind == "network":
        return NeuralQ(WORLD, n_lanes, rng, policy=Boltzmann(0.05))
    gain = ConstantGain(0.5) if kind == "table, constant gain" else VisitGain(0.8)
    learner = TabularQ(n_lanes, WORLD.n_states, 4, gamma=0.9, gain=gain, policy=Boltzmann(0.05), rng=rng)
    learner.q[...] = rng.random(learner.q.shape)  # not all ties: the choices matter
    return learner


def q_of(learner):
    return learner.q.copy()


@pytest.mark.parametrize("kind", ["table, constant gain", "table, visit gain", "network"])
@pytest.mark.parametrize("n_active", [None, [5, 5, 3, 3, 1, 0]])
def test_compiled_planning_is_act_then_update_in_order(kind, n_active):
    """The same choices and updates as the protocol's default, given the same uniform
    draws: the default draws them round by round (``Boltzmann.choose``), the compiled
    version all N at once, so the draws are laid out so that each choice gets the same one."""
    lanes, states, rewards, next_states, known, n_act = planning_inputs(5, 6, 1, n_active)
    fast, slow = learners(kind, 5, 2), learners(kind, 5, 2)
    stream = np.random.default_rng(3).random(int(n_act.sum()))
    slow.rng = ReplayedDraws(stream)
    Learner.choose_and_update(slow, lanes, states, rewards, next_states, known, n_act)
    # the compiled version reads u[k, i]: round k's draws, lane i
    grid, at = np.zeros(states.shape), 0
    for k, m in enumerate(n_act):
        grid[k, :m] = stream[at:at + m]
        at += m
    fast.rng = ReplayedDraws(grid.reshape(-1))
    fast.choose_and_update(lanes, states, rewards, next_states, known, n_act)
    np.testing.assert_array_equal(q_of(fast), q_of(slow))
    assert not np.array_equal(q_of(fast), q_of(learners(kind, 5, 2)))  # it learned something
    if kind == "network":
        np.testing.assert_array_equal(fast.updates_per_action, slow.updates_per_action)


def test_boltzmann_choice_is_the_inverse_cdf_of_the_report_formula():
    values = np.array([0.1, 0.5, 0.2, 0.4])
    policy = Boltzmann(0.3)
    cumulative = np.cumsum(policy.probabilities(values))
    for u in np.linspace(0.0, 0.999, 37):
        expected = min(int((cumulative <= u).sum()), 3)
        assert boltzmann_choice(values, 0.3, u, np.empty(4)) == expected


@pytest.mark.parametrize("stochastic", [False, True])
def test_every_action_answers_are_answers_the_table_would_give(stochastic):
    """Deterministic: exactly ``predict``'s answers. Stochastic: for every known row an
    outcome the table has seen, with the mean reward seen for it (the draws differ from
    one ``predict`` per action, so the answers are compared row by row, not by value)."""
    world = GridWorld(p=0.8 if stochastic else 1.0)
    model = TableModel(3, world.n_states, 4, stochastic=stochastic, start="visited_state")
    rng = np.random.default_rng(0)
    lanes = np.arange(3)
    for _ in range(300):
        x = rng.choice(world.nonterminal_states, 3)
        a = rng.integers(0, 4, 3)
        x2, r, term = world.step(lanes, x, a, rng)
        model.observe(lanes, x, a, r, x2, term)
    states = rng.choice(world.nonterminal_states, (4, 3))
    lanes_2d = np.broadcast_to(lanes, states.shape)
    r_all, x_all, known_all = model.predict_every_action(lanes_2d, states, np.random.default_rng(5))
    assert r_all.shape == x_all.shape == known_all.shape == (4, 3, 4)
    assert 0 < known_all.sum() < known_all.size  # some rows seen, some not
    for b in range(4):
        actions = np.full(states.shape, b)
        r, x2, known = model.predict(lanes_2d, states, actions, np.random.default_rng(5))
        np.testing.assert_array_equal(known_all[..., b], known)
        if not stochastic:
            np.testing.assert_array_equal(x_all[..., b][known], x2[known])
            np.testing.assert_array_equal(r_all[..., b][known], r[known])
            continue
        rows = model._key(lanes_2d, states, actions)[known]
        seen = model.counts[rows, x_all[..., b][known]]
        assert (seen > 0).all()
        mean_reward = model.reward_sums[rows, x_all[..., b][known]] / seen
        np.testing.assert_allclose(r_all[..., b][known], mean_reward)


def test_a_continuous_action_model_has_no_every_action_answers():
    from dyna_robot.robot.world_models import NoModel
    with pytest.raises(TypeError, match="continuous"):
        NoModel.predict_every_action(object.__new__(NoModel), np.arange(1), np.zeros((1, 1, 2)), None)


class ActThenUpdate(TabularQ):
    """A lookup-table Q-hat that plans through the protocol's default, not the kernel."""

    def choose_and_update(self, *args):
        return Learner.choose_and_update(self, *args)


def test_the_loop_with_compiled_planning_learns_as_the_protocol_default():
    """In the deterministic world every lane plans N times and the draws fall in the same
    order, so whole runs agree step for step."""
    results = []
    for learner_class in (TabularQ, ActThenUpdate):
        rng = np.random.default_rng(7)
        model, _ = tabular_dyna_q(WORLD, 6, policy=Boltzmann(0.05), gain=ConstantGain(0.5),
                                  gamma=0.9, rng=rng, start="visited_state")
        learner = learner_class(6, WORLD.n_states, 4, gamma=0.9, gain=ConstantGain(0.5),
                                policy=Boltzmann(0.05), rng=rng)
        result = run_dyna(WORLD, model, learner, n_trials=6, n_hypothetical=10, rng=rng,
                          max_steps_per_trial=2000)
        results.append((result.steps_per_trial, learner.q.copy()))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_allclose(results[0][1], results[1][1], rtol=0, atol=1e-12)
    assert results[0][0][:, -1].mean() < results[0][0][:, 0].mean()  # and it learned


def test_the_section_5_agent_gets_better_with_compiled_planning():
    rng = np.random.default_rng(11)
    model, learner = table_model_neural_q(WORLD, 4, policy=Boltzmann(0.05), gamma=0.9, rng=rng)
    result = run_dyna(WORLD, model, learner, n_trials=12, n_hypothetical=20, rng=rng,
                      max_steps_per_trial=4000)
    assert np.median(result.steps_per_trial[:, -4:]) < np.median(result.steps_per_trial[:, 0])


def test_a_perfect_model_answers_every_action_as_the_world():
    model = PerfectModel(WORLD, 2)
    states = np.array([[10, 20], [30, 11]])
    r, x2, known = model.predict_every_action(np.broadcast_to(np.arange(2), states.shape), states,
                                              np.random.default_rng(0))
    assert known.all()
    for b in range(4):
        np.testing.assert_array_equal(x2[..., b], WORLD.next_state[states, b])
        np.testing.assert_array_equal(r[..., b], WORLD.reward[states, b])


def test_copying_a_learner_keeps_its_kernel_path():
    learner = learners("network", 2, 0)
    twin = copy.deepcopy(learner)
    lanes, states, rewards, next_states, known, n_act = planning_inputs(2, 3, 4)
    learner.rng, twin.rng = np.random.default_rng(1), np.random.default_rng(1)
    learner.choose_and_update(lanes, states, rewards, next_states, known, n_act)
    twin.choose_and_update(lanes, states, rewards, next_states, known, n_act)
    np.testing.assert_array_equal(learner.q, twin.q)
