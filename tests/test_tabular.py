import numpy as np
import pytest

from dyna_robot.report.policies import Boltzmann, EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain, TabularQ, VisitGain


def make_q(gain=ConstantGain(0.5), gamma=0.9, lanes=2):
    return TabularQ(lanes, 3, 4, gamma=gamma, gain=gain, policy=EpsilonGreedy(0.0),
                    rng=np.random.default_rng(0))


def test_eq_1_against_a_hand_computed_update():
    q = make_q()
    q.q[1, 2] = [0.2, 0.6, 0.1, 0.0]  # max_b Q(x', b) = 0.6
    q.q[1, 0, 3] = 0.4
    q.update(np.array([1]), np.array([0]), np.array([3]), np.array([1.0]), np.array([2]))
    # 0.4 + 0.5 * (1 + 0.9 * 0.6 - 0.4) = 0.97
    assert q.q[1, 0, 3] == pytest.approx(0.97)
    assert q.q[0].sum() == 0  # the other lane is untouched


def test_update_sequence_equals_updates_one_by_one():
    rng = np.random.default_rng(3)
    for gain in (ConstantGain(0.3), VisitGain(0.7)):
        a, b = make_q(gain, lanes=3), make_q(gain, lanes=3)
        a.q[:] = b.q[:] = rng.random(a.q.shape)
        k = 20
        lanes = np.array([2, 0, 1])
        s, act = rng.integers(0, 3, (k, 3)), rng.integers(0, 4, (k, 3))
        r, s2 = rng.random((k, 3)), rng.integers(0, 3, (k, 3))
        n_active = np.array([3] * 10 + [2] * 5 + [1] * 5)
        a.update_sequence(lanes, s, act, r, s2, n_active)
        for i, m in enumerate(n_active):
            b.update(lanes[:m], s[i, :m], act[i, :m], r[i, :m], s2[i, :m])
        np.testing.assert_allclose(a.q, b.q)


def test_visit_gain_meets_the_conditions_under_eq_1():
    gain = VisitGain(0.8)
    counts = gain.new_table(1)
    betas = np.array([gain(counts, np.array([0]))[0] for _ in range(10_000)])
    assert np.all((betas > 0) & (betas < 1))
    assert np.all(np.diff(betas) < 0)
    assert betas[0] == pytest.approx(2 ** -0.8)
    with pytest.raises(ValueError):
        VisitGain(0.5)  # sum beta^2 would diverge


def test_boltzmann_probabilities_are_the_report_formula():
    q = np.array([[0.0, 1.0, 2.0, 3.0]])
    expected = np.exp(q) / np.exp(q).sum()
    np.testing.assert_allclose(Boltzmann(1.0).probabilities(q), expected)
    np.testing.assert_allclose(Boltzmann(0.5).probabilities(q), np.exp(2 * q) / np.exp(2 * q).sum())


def test_boltzmann_choice_samples_those_probabilities():
    q = np.tile([0.0, 1.0, 2.0, -1.0], (200_000, 1))
    policy = Boltzmann(1.0)
    freq = np.bincount(policy.choose(q, np.random.default_rng(0)), minlength=4) / len(q)
    np.testing.assert_allclose(freq, policy.probabilities(q[:1])[0], atol=0.005)


def test_epsilon_greedy_breaks_ties_at_random_and_explores():
    q = np.tile([1.0, 0.0, 1.0, 0.0], (100_000, 1))
    freq = np.bincount(EpsilonGreedy(0.2).choose(q, np.random.default_rng(0)), minlength=4) / len(q)
    np.testing.assert_allclose(freq, [0.45, 0.05, 0.45, 0.05], atol=0.005)
    np.testing.assert_allclose(EpsilonGreedy(0.2).probabilities(q[:1])[0], [0.45, 0.05, 0.45, 0.05])


@pytest.mark.parametrize("make", [lambda: Boltzmann(0.0), lambda: EpsilonGreedy(1.5),
                                  lambda: ConstantGain(0.0), lambda: make_q(gamma=1.2)])
def test_bad_parameters_are_errors(make):
    with pytest.raises(ValueError):
        make()


def test_optimal_q_of_the_random_world():
    """optimal_q with P: at P = 1 the deterministic Q*; at P = 1/4 every action is the
    same lottery, so the four values of a state are equal; in between Q* lies below the
    deterministic one (slips cost)."""
    from dyna_robot.report.evaluation import optimal_q
    from dyna_robot.worlds import GridWorld

    world = GridWorld()
    det = optimal_q(world, 0.9)
    assert np.allclose(optimal_q(world, 0.9, p=1.0), det)
    uniform = optimal_q(world, 0.9, p=0.25)
    free = world.nonterminal_states
    assert np.allclose(uniform[free], uniform[free, :1])
    noisy = optimal_q(world, 0.9, p=0.8)
    assert (noisy[free].max(axis=1) < det[free].max(axis=1)).all()
    with pytest.raises(ValueError):
        optimal_q(world, 0.9, p=0.0)
