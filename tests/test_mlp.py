"""The backprop network of report §4.2: its gradients, its momentum, its lanes."""

import numpy as np
import pytest

from dyna_robot.mlp import BackpropNetwork


def error(net, x, t):
    return 0.5 * ((net(x[:, None, :])[:, 0, :] - t) ** 2).sum(axis=1)


@pytest.mark.parametrize("hidden, linear", [((4,), False), ((4,), True), ((3, 4), False)])
def test_a_step_without_momentum_follows_the_error_gradient(hidden, linear):
    rng = np.random.default_rng(0)
    net = BackpropNetwork(3, hidden, 2, 2, rng, eta=0.1, momentum=0.0, linear_outputs=linear)
    x, t = rng.uniform(-1, 1, (2, 3)), rng.choice([-1.0, 1.0], (2, 2))
    numeric = []
    for params in (net.weights, net.biases):
        for p in params:
            g = np.zeros_like(p)
            for idx in np.ndindex(p.shape[1:]):
                for lane in range(2):
                    old = p[(lane, *idx)]
                    p[(lane, *idx)] = old + 1e-6
                    up = error(net, x, t)[lane]
                    p[(lane, *idx)] = old - 1e-6
                    down = error(net, x, t)[lane]
                    p[(lane, *idx)] = old
                    g[(lane, *idx)] = (up - down) / 2e-6
            numeric.append(g)
    before = [p.copy() for p in net.weights + net.biases]
    net.train_pattern(x, t)
    after = net.weights + net.biases
    for b, a, g in zip(before, after, numeric):
        np.testing.assert_allclose(a - b, -0.1 * g, atol=1e-8)


def test_momentum_adds_the_previous_change():
    rng = np.random.default_rng(1)
    plain = BackpropNetwork(2, (3,), 1, 1, rng, eta=0.2, momentum=0.0)
    heavy = BackpropNetwork(2, (3,), 1, 1, np.random.default_rng(2), eta=0.2, momentum=0.5)
    for src, dst in zip(plain.weights + plain.biases, heavy.weights + heavy.biases):
        dst[...] = src
    x, t = np.array([[0.3, -0.7]]), np.array([[1.0]])
    plain.train_pattern(x, t)
    heavy.train_pattern(x, t)
    # with no previous change the first step is plain backprop
    np.testing.assert_allclose(heavy.weights[0], plain.weights[0], atol=1e-15)
    w_before = heavy.weights[0].copy()
    previous = heavy.weight_steps[0].copy()
    # the gradient at the current weights, from a momentum-free twin at the same point
    twin = BackpropNetwork(2, (3,), 1, 1, np.random.default_rng(3), eta=0.2, momentum=0.0)
    for src, dst in zip(heavy.weights + heavy.biases, twin.weights + twin.biases):
        dst[...] = src
    twin.train_pattern(x, t)
    heavy.train_pattern(x, t)
    np.testing.assert_allclose(heavy.weights[0] - w_before,
                               (twin.weights[0] - w_before) + 0.5 * previous, atol=1e-12)


def test_a_masked_lane_learns_exactly_what_a_small_network_learns():
    rng = np.random.default_rng(4)
    small = BackpropNetwork(3, (5,), 2, 1, rng, eta=0.05, momentum=0.5)
    big = BackpropNetwork(9, (30,), 9, 2, np.random.default_rng(5), eta=0.05, momentum=0.5,
                          active_inputs=[3, 9], active_hidden=[[5, 30]], active_outputs=[2, 9])
    big.weights[0][0, :3, :5] = small.weights[0][0]
    big.weights[1][0, :5, :2] = small.weights[1][0]
    big.biases[0][0, :, :5] = small.biases[0][0]
    big.biases[1][0, :, :2] = small.biases[1][0]
    patterns = rng.uniform(0, 1, (200, 3))
    targets = np.where(patterns[:, :2] > 0.5, 1.0, -1.0)
    for p, t in zip(patterns, targets):
        small.train_pattern(p[None], t[None])
        xb = np.zeros((2, 9)); xb[:, :3] = p
        tb = np.zeros((2, 9)); tb[:, :2] = t
        big.train_pattern(xb, tb)
    np.testing.assert_allclose(big.weights[0][0, :3, :5], small.weights[0][0], atol=1e-12)
    assert np.all(big.weights[0][0, 3:, :] == 0) and np.all(big.weights[0][0, :, 5:] == 0)
    out_small = small(patterns[None])[0]
    xb = np.zeros((1, 200, 9)); xb[0, :, :3] = patterns
    out_big = big(np.concatenate([xb, xb]))[0]
    np.testing.assert_allclose(out_big[:, :2], out_small, atol=1e-12)
    assert np.all(out_big[:, 2:] == 0)


def test_pattern_by_pattern_backprop_learns_xor():
    rng = np.random.default_rng(6)
    x = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=float)
    t = np.array([[-1], [1], [1], [-1]], dtype=float)
    net = BackpropNetwork(2, (3,), 1, 10, rng, eta=0.1, momentum=0.5)
    xs, ts = np.repeat(x[None], 10, axis=0), np.repeat(t[None], 10, axis=0)
    before = ((net(xs) - ts) ** 2).sum(axis=(1, 2))
    for _ in range(500):
        net.train_cycle(xs, ts)
    after = ((net(xs) - ts) ** 2).sum(axis=(1, 2))
    solved = (np.sign(net(xs)) == ts).all(axis=(1, 2))
    assert after.mean() < 0.2 * before.mean()
    assert solved.sum() >= 7  # a few lanes may sit in XOR's local minimum


def test_frozen_lanes_keep_weights_and_momentum():
    net = BackpropNetwork(2, (3,), 1, 2, np.random.default_rng(7))
    net.train_pattern(np.ones((2, 2)), np.ones((2, 1)))
    w, m = net.weights[0].copy(), net.weight_steps[0].copy()
    net.train_pattern(np.ones((2, 2)), -np.ones((2, 1)), learning=np.array([True, False]))
    assert not np.allclose(net.weights[0][0], w[0])
    np.testing.assert_array_equal(net.weights[0][1], w[1])
    np.testing.assert_array_equal(net.weight_steps[0][1], m[1])


def test_bad_settings_are_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        BackpropNetwork(3, (0,), 2, 1, rng)
    with pytest.raises(ValueError):
        BackpropNetwork(3, (5,), 2, 1, rng, momentum=1.0)
    with pytest.raises(ValueError):
        BackpropNetwork(3, (5,), 2, 2, rng, eta=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError):
        BackpropNetwork(3, (5,), 2, 2, rng, active_hidden=[[6, 5]])
    net = BackpropNetwork(3, (5,), 2, 2, rng)
    with pytest.raises(ValueError):
        net(np.zeros((2, 4, 5)))
