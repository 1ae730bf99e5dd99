"""The §4.2 protocol: random-walk samples and the per-cycle error curves."""

import numpy as np
import pytest

from dyna_robot.report.encodings import Representation
from dyna_robot.report.mlp import BackpropNetwork
from dyna_robot.report.model_fitting import (NetworkSetting, encoded_pairs, fit_networks,
                                      random_walk_samples, state_action_pairs, summary_cycles)
from dyna_robot.worlds import GridWorld

WORLD = GridWorld(bump_reward=-1.0)


def test_random_walks_are_walks_that_never_act_in_g():
    rng = np.random.default_rng(0)
    states, actions = random_walk_samples(WORLD, 300, 4, rng)
    assert states.shape == actions.shape == (4, 300)
    assert not np.isin(states, [WORLD.goal_state]).any()
    assert np.isin(states, WORLD.free_states).all()
    nxt = WORLD.next_state[states[:, :-1], actions[:, :-1]]
    follows = nxt == states[:, 1:]
    # every step follows from the last, except the restarts after entering G
    assert np.all(follows | (nxt == WORLD.goal_state))
    again, _ = random_walk_samples(WORLD, 300, 4, np.random.default_rng(0))
    np.testing.assert_array_equal(states, again)


def test_curves_equal_a_direct_computation_over_the_samples():
    """The pair-count shortcut gives the errors a sample-by-sample evaluation gives, and
    training goes pattern by pattern in the walk's order."""
    setting = NetworkSetting(samples=40)
    curves = fit_networks([setting], n_seeds=2, n_cycles=3, rng=np.random.default_rng(9),
                          n_test=60)
    rng = np.random.default_rng(9)  # replay the same draws by hand
    train_s, train_a = random_walk_samples(WORLD, 40, 2, rng)
    test_s, test_a = random_walk_samples(WORLD, 60, 2, rng)
    rep = Representation(4)
    net = BackpropNetwork(3, (5,), 2, 2, rng, eta=0.05, momentum=0.5)
    pair_s, pair_a = state_action_pairs(WORLD)
    x_all, t_all = encoded_pairs(WORLD, rep)
    index = {(s, a): i for i, (s, a) in enumerate(zip(pair_s, pair_a))}
    lookup = lambda S, A: np.array([[index[(s, a)] for s, a in zip(rs, ra)]  # noqa: E731
                                    for rs, ra in zip(S, A)])
    tr, te = lookup(train_s, train_a), lookup(test_s, test_a)
    for cycle in range(4):
        if cycle:
            for i in range(40):
                net.train_pattern(x_all[tr[:, i]], t_all[tr[:, i]])
        for idx, err, miss in ((tr, curves.train_err, curves.train_miss),
                               (te, curves.test_err, curves.test_miss)):
            out = net(x_all[idx])
            np.testing.assert_allclose(((out - t_all[idx]) ** 2).sum(2).mean(1), err[0, :, cycle])
            wrong = (rep.round_outputs(out) != t_all[idx]).any(2).mean(1)
            np.testing.assert_allclose(wrong, miss[0, :, cycle])


def test_training_lowers_the_training_error_and_repeats_with_the_seed():
    settings = [NetworkSetting(), NetworkSetting(representation=3, hidden=(5, 5))]
    a = fit_networks(settings, 3, 15, np.random.default_rng(2))
    b = fit_networks(settings, 3, 15, np.random.default_rng(2))
    np.testing.assert_array_equal(a.test_err, b.test_err)
    assert np.all(a.train_err[:, :, -1].mean(1) < 0.5 * a.train_err[:, :, 0].mean(1))
    assert np.all(a.weight_rms[:, :, -1] > a.weight_rms[:, :, 0])  # learning grows weights


def test_reference_models_and_sample_size():
    settings = [NetworkSetting(samples=50), NetworkSetting(samples=2000)]
    c = fit_networks(settings, 2, 2, np.random.default_rng(3))
    # "always moves" misses exactly the bumps (the goal is entered rarely): about 24%
    assert 0.15 < c.always_moves_miss.mean() < 0.35
    # a lookup table of 2000 samples has seen nearly every pair; of 50, few
    assert np.all(c.lookup_table_miss[1] < 0.02)
    assert np.all(c.lookup_table_miss[0] > c.lookup_table_miss[1])


def test_summary_keeps_every_early_cycle_and_the_last():
    cycles = summary_cycles(1000)
    assert list(cycles[:21]) == list(range(21)) and cycles[-1] == 1000
    assert list(summary_cycles(5)) == [0, 1, 2, 3, 4, 5]


def test_bad_protocol_settings_are_errors():
    with pytest.raises(ValueError):
        NetworkSetting(representation=5)
    with pytest.raises(ValueError):
        NetworkSetting(samples=0)
    with pytest.raises(ValueError):
        fit_networks([], 2, 2, np.random.default_rng(0))
    with pytest.raises(ValueError):
        fit_networks([NetworkSetting()], 0, 2, np.random.default_rng(0))


def test_mixed_settings_in_one_batch_equal_separate_networks(monkeypatch):
    """Representations, depths, ETA, MOM and SAMPLES mixed in one call: every lane must
    score exactly like its own unpadded network trained on its own samples."""
    import dyna_robot.report.model_fitting as mf
    built = []

    class Spy(BackpropNetwork):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            built.append((self, [w.copy() for w in self.weights], [b.copy() for b in self.biases]))

    monkeypatch.setattr(mf, "BackpropNetwork", Spy)
    settings = [NetworkSetting(representation=1, hidden=(4,), eta=0.03, momentum=0.3, samples=30),
                NetworkSetting(representation=2, hidden=(7,), eta=0.05, momentum=0.5, samples=55),
                NetworkSetting(representation=3, hidden=(3, 6), eta=0.05, momentum=0.5, samples=20),
                NetworkSetting(representation=4, hidden=(5, 2), eta=0.1, momentum=0.0, samples=55)]
    n_seeds, n_cycles, n_test = 2, 3, 70
    curves = fit_networks(settings, n_seeds, n_cycles, np.random.default_rng(11), n_test=n_test)
    rng = np.random.default_rng(11)
    train_s, train_a = random_walk_samples(WORLD, 55, n_seeds, rng)
    test_s, test_a = random_walk_samples(WORLD, n_test, n_seeds, rng)
    pairs = {(s, a): i for i, (s, a) in enumerate(zip(*state_action_pairs(WORLD)))}
    groups = [[0, 1], [2, 3]]  # one hidden layer, then two: the order fit_networks batches
    for (batch, w0, b0), group in zip(built, groups):
        for g, si in enumerate(group):
            s = settings[si]
            rep = Representation(s.representation)
            x_all, t_all = encoded_pairs(WORLD, rep)
            for seed in range(n_seeds):
                lane = g * n_seeds + seed
                net = BackpropNetwork(rep.n_inputs, s.hidden, rep.n_outputs, 1, np.random.default_rng(0),
                                      eta=s.eta, momentum=s.momentum, linear_outputs=rep.linear_outputs)
                for k in range(net.n_layers):
                    net.weights[k][0] = w0[k][lane, :net.sizes[k], :net.sizes[k + 1]]
                    net.biases[k][0] = b0[k][lane, :, :net.sizes[k + 1]]
                tr = [pairs[p] for p in zip(train_s[seed, :s.samples], train_a[seed, :s.samples])]
                te = [pairs[p] for p in zip(test_s[seed], test_a[seed])]
                for cycle in range(n_cycles + 1):
                    for i in tr if cycle else []:
                        net.train_pattern(x_all[i][None], t_all[i][None])
                    for idx, err, miss in ((tr, curves.train_err, curves.train_miss),
                                           (te, curves.test_err, curves.test_miss)):
                        out = net(x_all[idx][None])[0]
                        assert abs(((out - t_all[idx]) ** 2).sum(1).mean() - err[si, seed, cycle]) < 1e-10
                        wrong = (rep.round_outputs(out) != t_all[idx]).any(1).mean()
                        assert abs(wrong - miss[si, seed, cycle]) < 1e-12
                rms = np.sqrt(sum((w ** 2).sum() for w in net.weights) / sum(w.size for w in net.weights))
                assert abs(rms - curves.weight_rms[si, seed, -1]) < 1e-10
                hidden = np.concatenate(net.forward(x_all[None])[1:-1], axis=2)[0]
                assert abs((np.abs(hidden) > 0.95).mean() - curves.saturation[si, seed, -1]) < 1e-12


def test_a_stochastic_world_is_refused():
    with pytest.raises(ValueError):
        fit_networks([NetworkSetting()], 2, 2, np.random.default_rng(0), world=GridWorld(p=0.8))


def test_noisy_walks_apply_the_chosen_action_with_probability_p():
    """A walk in a P < 1 world: the applied action is the chosen one at rate P, the next
    sample starts where the applied action led; at P = 1 the same walk as without
    ``applied`` (no extra draws)."""
    noisy = GridWorld(p=0.8, bump_reward=-1.0)
    states, actions, applied = random_walk_samples(noisy, 3000, 4, np.random.default_rng(1), applied=True)
    assert abs((applied == actions).mean() - 0.8) < 0.02
    follows = noisy.next_state[states[:, :-1], applied[:, :-1]]
    moved_on = follows != noisy.goal_state  # entering G restarts the walk elsewhere
    assert (states[:, 1:][moved_on] == follows[moved_on]).all()
    clean = random_walk_samples(WORLD, 200, 3, np.random.default_rng(2))
    s, a, done = random_walk_samples(WORLD, 200, 3, np.random.default_rng(2), applied=True)
    assert (s == clean[0]).all() and (a == clean[1]).all() and (done == a).all()


def test_noisy_samples_train_on_what_happened_and_score_against_the_true_model():
    """sample_p < 1: a lookup table of the noisy samples (its last outcome per pair) is
    wrong more often than one of clean samples, and the settings are checked."""
    settings = [NetworkSetting(samples=2000, label="clean"),
                NetworkSetting(samples=2000, sample_p=0.6, label="noisy")]
    curves = fit_networks(settings, 3, 2, np.random.default_rng(0))
    clean, noisy = curves.lookup_table_miss
    assert (noisy > clean + 0.05).all()
    with pytest.raises(ValueError, match="sample_p"):
        NetworkSetting(sample_p=0.0)
