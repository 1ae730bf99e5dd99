import numpy as np
import pytest

from dyna_robot.report.encodings import Representation
from dyna_robot.worlds import GridWorld


def every_transition(world):
    states = np.repeat(world.nonterminal_states, 4)
    actions = np.tile(np.arange(4), len(world.nonterminal_states))
    next_states = world.next_state[states, actions]
    rewards = world.reward[states, actions]
    y, x = np.divmod(states, world.maze.shape[1])
    y2, x2 = np.divmod(next_states, world.maze.shape[1])
    return x, y, actions, rewards, x2, y2


@pytest.mark.parametrize("number, n_in, n_out", [(1, 3, 3), (2, 9, 9), (3, 9, 2), (4, 3, 2)])
def test_sizes_are_the_reports(number, n_in, n_out):
    rep = Representation(number)
    assert (rep.n_inputs, rep.n_outputs) == (n_in, n_out)
    x, y, a, r, x2, y2 = every_transition(GridWorld(bump_reward=-1.0))
    assert rep.encode_inputs(x, y, a).shape == (len(x), n_in)
    assert rep.encode_targets(x, y, a, r, x2, y2).shape == (len(x), n_out)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_targets_decode_back_to_every_true_outcome(number):
    rep = Representation(number)
    x, y, a, r, x2, y2 = every_transition(GridWorld(bump_reward=-1.0))
    dx, dy, dr = rep.decode(x, y, a, rep.encode_targets(x, y, a, r, x2, y2))
    np.testing.assert_array_equal(dx, x2)
    np.testing.assert_array_equal(dy, y2)
    np.testing.assert_array_equal(dr, r)


def test_binary_units_are_bipolar_and_inputs_distinguish_every_pair():
    rep = Representation(2)
    x, y, a, *_ = every_transition(GridWorld(bump_reward=-1.0))
    inputs = rep.encode_inputs(x, y, a)
    assert set(np.unique(inputs)) == {-1.0, 1.0}
    assert len(np.unique(inputs, axis=0)) == len(x)
    analog = Representation(4).encode_inputs(x, y, a)
    assert analog.min() >= 0 and analog.max() <= 1


def test_there_are_only_four_representations():
    with pytest.raises(ValueError, match="1-4"):
        Representation(5)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_targets_round_to_themselves_and_survive_small_noise(number):
    rep = Representation(number)
    x, y, a, r, x2, y2 = every_transition(GridWorld(bump_reward=-1.0))
    targets = rep.encode_targets(x, y, a, r, x2, y2)
    np.testing.assert_array_equal(rep.round_outputs(targets), targets)
    noise = np.random.default_rng(0).uniform(-0.04, 0.04, targets.shape)
    np.testing.assert_array_equal(rep.round_outputs(targets + noise), targets)
    if number != 1:  # binary units: the sign decides
        np.testing.assert_array_equal(rep.round_outputs(0.2 * targets), targets)
