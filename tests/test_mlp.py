"""The backprop network of report §4.2: its gradients, its momentum, its lanes."""

import numpy as np
import pytest

from dyna_robot.report.mlp import BackpropNetwork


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


def copy_params(src, dst):
    for a, b in zip(src.weights + src.biases, dst.weights + dst.biases):
        b[...] = a


def test_momentum_adds_the_previous_change_on_every_layer_and_bias():
    rng = np.random.default_rng(1)
    heavy = BackpropNetwork(2, (3, 2), 1, 1, rng, eta=0.2, momentum=0.5)
    x, t = np.array([[0.3, -0.7]]), np.array([[1.0]])
    for _ in range(2):
        before = [p.copy() for p in heavy.weights + heavy.biases]
        previous = [p.copy() for p in heavy.weight_steps + heavy.bias_steps]
        # plain backprop from the same point gives -ETA * gradient
        twin = BackpropNetwork(2, (3, 2), 1, 1, np.random.default_rng(3), eta=0.2, momentum=0.0)
        copy_params(heavy, twin)
        twin.train_pattern(x, t)
        heavy.train_pattern(x, t)
        for b, a, tw, prev in zip(before, heavy.weights + heavy.biases,
                                  twin.weights + twin.biases, previous):
            np.testing.assert_allclose(a - b, (tw - b) + 0.5 * prev, atol=1e-12)


def test_each_lane_uses_its_own_eta_momentum_and_output_units():
    settings = [(0.05, 0.5, False), (0.2, 0.0, True), (0.01, 0.9, False)]
    batch = BackpropNetwork(3, (4,), 2, 3, np.random.default_rng(0),
                            eta=[s[0] for s in settings], momentum=[s[1] for s in settings],
                            linear_outputs=[s[2] for s in settings])
    singles = []
    for lane, (eta, mom, linear) in enumerate(settings):
        net = BackpropNetwork(3, (4,), 2, 1, np.random.default_rng(1), eta=eta, momentum=mom,
                              linear_outputs=linear)
        for a, b in zip(batch.weights + batch.biases, net.weights + net.biases):
            b[0] = a[lane]
        singles.append(net)
    rng = np.random.default_rng(2)
    for _ in range(30):
        x, t = rng.uniform(-1, 1, (3, 3)), rng.choice([-1.0, 1.0], (3, 2))
        batch.train_pattern(x, t)
        for lane, net in enumerate(singles):
            net.train_pattern(x[lane:lane + 1], t[lane:lane + 1])
    for lane, net in enumerate(singles):
        for a, b in zip(batch.weights + batch.biases, net.weights + net.biases):
            np.testing.assert_allclose(a[lane], b[0], atol=1e-12)


@pytest.mark.parametrize("hidden, big_hidden", [((5,), (30,)), ((4, 3), (6, 7))])
def test_a_masked_lane_learns_exactly_what_a_small_network_learns(hidden, big_hidden):
    rng = np.random.default_rng(4)
    small = BackpropNetwork(3, hidden, 2, 1, rng, eta=0.05, momentum=0.5)
    big = BackpropNetwork(9, big_hidden, 9, 2, np.random.default_rng(5), eta=0.05, momentum=0.5,
                          active_inputs=[3, 9], active_hidden=[[h, H] for h, H in zip(hidden, big_hidden)],
                          active_outputs=[2, 9])
    for k in range(small.n_layers):
        fan_in, fan_out = small.sizes[k], small.sizes[k + 1]
        big.weights[k][0, :fan_in, :fan_out] = small.weights[k][0]
        big.biases[k][0, :, :fan_out] = small.biases[k][0]
    patterns = rng.uniform(0, 1, (200, 3))
    targets = np.where(patterns[:, :2] > 0.5, 1.0, -1.0)
    for p, t in zip(patterns, targets):
        small.train_pattern(p[None], t[None])
        # junk in the padded inputs and targets: the masks must keep it out
        xb = rng.uniform(-1, 1, (2, 9)); xb[:, :3] = p
        tb = rng.uniform(-1, 1, (2, 9)); tb[:, :2] = t
        big.train_pattern(xb, tb)
    for k in range(small.n_layers):
        fan_in, fan_out = small.sizes[k], small.sizes[k + 1]
        np.testing.assert_allclose(big.weights[k][0, :fan_in, :fan_out], small.weights[k][0], atol=1e-12)
        np.testing.assert_allclose(big.biases[k][0, :, :fan_out], small.biases[k][0], atol=1e-12)
        assert np.all(big.weights[k][0, fan_in:, :] == 0) and np.all(big.weights[k][0, :, fan_out:] == 0)
        assert np.all(big.biases[k][0, :, fan_out:] == 0)
    out_small = small(patterns[None])[0]
    xb = rng.uniform(-1, 1, (2, 200, 9)); xb[0, :, :3] = patterns
    out_big = big(xb)[0]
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
    params = lambda: [p.copy() for p in net.weights + net.biases + net.weight_steps + net.bias_steps]  # noqa: E731
    before = params()
    net.train_pattern(np.ones((2, 2)), -np.ones((2, 1)), learning=np.array([True, False]))
    after = params()
    assert not np.allclose(after[0][0], before[0][0])
    for b, a in zip(before, after):
        np.testing.assert_array_equal(a[1], b[1])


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


@pytest.mark.parametrize("hidden, linear", [((5,), False), ((5, 5), False), ((30,), True)])
def test_the_compiled_kernel_learns_what_the_numpy_reference_learns(hidden, linear):
    """Pattern by pattern, masked lanes and frozen lanes included: the same weights and
    momentum (to rounding) after 200 steps, and the same error on every learning lane."""
    import copy

    rng = np.random.default_rng(0)
    active_hidden = [np.array([5, 3, 5, 2])] * len(hidden) if hidden[0] == 5 else None
    a = BackpropNetwork(3, hidden, 2, 4, np.random.default_rng(1), eta=[0.05, 0.1, 0.01, 0.05],
                        momentum=0.5, linear_outputs=linear, active_hidden=active_hidden)
    b = copy.deepcopy(a)
    x = rng.uniform(-1, 1, (4, 200, 3))
    t = np.sign(rng.uniform(-1, 1, (4, 200, 2)))
    learning = rng.uniform(size=(4, 200)) > 0.2
    for i in range(200):
        ea = a.train_pattern_numpy(x[:, i], t[:, i], learning=learning[:, i])
        eb = b.train_pattern(x[:, i], t[:, i], learning=learning[:, i])
        np.testing.assert_allclose(eb[learning[:, i]], ea[learning[:, i]], rtol=1e-9, atol=1e-12)
    for name in ("weights", "biases", "weight_steps", "bias_steps"):
        for wa, wb in zip(getattr(a, name), getattr(b, name)):
            np.testing.assert_allclose(wb, wa, rtol=1e-9, atol=1e-12)
    c = copy.deepcopy(b)  # a whole sequence in one call equals the same steps one by one
    b.train_sequence(x, t, active=learning)
    for i in range(200):
        c.train_pattern(x[:, i], t[:, i], learning=learning[:, i])
    for wb, wc in zip(b.weights, c.weights):
        np.testing.assert_array_equal(wb, wc)


@pytest.mark.parametrize("patience, criterion", [(None, 0.0), (3, 0.0), (None, 0.3)])
def test_compiled_cyclic_training_follows_the_cycle_loop(patience, criterion):
    """train_until (the whole loop compiled) against the same loop written out: a cycle of
    train_sequence, the miss from a numpy forward pass rounded to +-1, then the stopping
    rules. Same cycles, same reason to stop, same weights, lanes of different lengths."""
    import copy

    from dyna_robot.report import backprop_kernel

    rng = np.random.default_rng(5)
    a = BackpropNetwork(3, (5,), 2, 3, np.random.default_rng(2))
    b = copy.deepcopy(a)
    x = rng.uniform(-1, 1, (3, 60, 3))
    t = np.sign(x[:, :, :2] + 0.3 * rng.normal(size=(3, 60, 2)))  # learnable, with noise
    lengths = np.array([60, 25, 0])
    valid = np.arange(60)[None, :] < lengths[:, None]
    cycles, stopped = a.train_until(x, t, lengths, max_cycles=40, criterion=criterion,
                                    patience=patience, min_gain=0.01)
    training, n_cycles = lengths > 0, np.zeros(3, dtype=int)
    why = np.full(3, backprop_kernel.CAP)
    best, since = np.full(3, np.inf), np.zeros(3, dtype=int)
    for _ in range(40):
        b.train_sequence(x, t, active=training[:, None] & valid)
        n_cycles += training
        wrong = ((np.where(b(x) > 0, 1.0, -1.0) != t).any(axis=2) & valid).sum(axis=1)
        miss = wrong / np.maximum(lengths, 1)
        met = training & (miss <= criterion)
        why[met] = backprop_kernel.CRITERION
        training &= ~met
        if patience:
            fell = miss < best - 0.01
            best, since = np.where(fell, miss, best), np.where(fell, 0, since + 1)
            flat = training & (since >= patience)
            why[flat] = backprop_kernel.PLATEAU
            training &= ~flat
    assert cycles.tolist() == n_cycles.tolist() and cycles[2] == 0
    assert stopped[:2].tolist() == why[:2].tolist()
    assert len(set(stopped[:2].tolist())) >= 1 and (cycles[:2] > 0).all()
    for wa, wb in zip(a.weights, b.weights):
        np.testing.assert_allclose(wa, wb, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="plus or minus 1"):
        a.train_until(x, 0.5 * t, lengths, max_cycles=2, criterion=0.0)
    with pytest.raises(ValueError, match="lengths"):
        a.train_until(x, t, [61, 0, 0], max_cycles=2, criterion=0.0)


def test_listed_lanes_learn_and_answer_as_copies_of_them_would():
    """train_lanes / outputs_of (compiled, in place) against select + train_pattern +
    assign: the same weights on the listed lanes, the others untouched."""
    import copy

    rng = np.random.default_rng(7)
    a = BackpropNetwork(9, (10,), 1, 5, np.random.default_rng(3), eta=[0.05, 0.1, 0.2, 0.05, 0.01],
                        linear_outputs=True, active_hidden=[np.array([10, 5, 10, 3, 10])])
    b = copy.deepcopy(a)
    for _ in range(30):
        lanes = np.sort(rng.choice(5, size=rng.integers(1, 6), replace=False))
        x, t = rng.uniform(-1, 1, (len(lanes), 9)), rng.uniform(-1, 1, (len(lanes), 1))
        probe = rng.uniform(-1, 1, (len(lanes), 4, 9))
        np.testing.assert_allclose(a.outputs_of(lanes, probe), b.select(lanes)(probe),
                                   rtol=1e-12, atol=1e-12)
        a.train_lanes(lanes, x, t)
        sub = b.select(lanes)
        sub.train_pattern(x, t)
        b.assign(lanes, sub)
    for wa, wb in zip(a.weights + a.weight_steps, b.weights + b.weight_steps):
        np.testing.assert_allclose(wa, wb, rtol=1e-12, atol=1e-12)
