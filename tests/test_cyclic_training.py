"""The training loops written out for one hidden layer (``backprop_two_layers``) against the
generic ones (``backprop_kernel``): the same bits, every weight, bias, momentum step,
error, cycle count and reason to stop, on random networks with tanh and logistic lanes,
linear and sigmoid outputs, switched-off padding units, skipped patterns and NaN weights.

Equality is of the bits (``uint64`` views), which also tells -0.0 from 0.0 and one NaN
from another, where ``np.array_equal`` on the floats would not."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from dyna_robot.report import backprop_kernel, backprop_two_layers
from dyna_robot.report.mlp import BackpropNetwork, _distinct_patterns

LANES, N_IN, N_HID, N_OUT = 6, 4, 6, 3  # one shape: the two-layer kernels compile per shape


def same_bits(a, b) -> bool:
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    if a.dtype == np.float64:
        a, b = a.view(np.uint64), b.view(np.uint64)
    return a.shape == b.shape and np.array_equal(a, b)


def random_network(seed: int, nan_lane: int | None = None) -> BackpropNetwork:
    """Lanes of mixed units, outputs and sizes (the smaller ones padded with masked units)."""
    rng = np.random.default_rng(seed)
    net = BackpropNetwork(
        N_IN, (N_HID,), N_OUT, LANES, rng, eta=rng.uniform(0.01, 0.3, LANES),
        momentum=rng.uniform(0.0, 0.9, LANES),
        linear_outputs=[False, True, False, False, True, False],
        units=["tanh", "tanh", "logistic", "logistic", "logistic", "tanh"],
        active_inputs=[4, 3, 4, 2, 4, 4], active_hidden=[[6, 6, 3, 6, 1, 4]],
        active_outputs=[3, 3, 2, 3, 1, 3], init_range=1.0)
    if nan_lane is not None:
        net.weights[0][nan_lane, 0, 0] = np.nan
    return net


def patterns(seed: int, n: int, net: BackpropNetwork):
    """Inputs, and binary targets of each lane's unit (-1/+1 for tanh, 0/1 for logistic):
    which side of a random plane the input lies on, learnable in a few cycles."""
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1, 1, (LANES, 10, N_IN))  # few distinct inputs, as the grid's
    x = np.take_along_axis(pool, rng.integers(0, 10, (LANES, n))[:, :, None], axis=1)
    bits = x @ rng.normal(size=(N_IN, N_OUT)) > 0
    low = np.where(net.logistic, 0.0, -1.0)
    return x, np.where(bits, 1.0, low)


def learned(net: BackpropNetwork):
    return net.weights + net.biases + net.weight_steps + net.bias_steps


def assert_same_networks(a: BackpropNetwork, b: BackpropNetwork):
    assert all(same_bits(u, v) for u, v in zip(learned(a), learned(b)))


def test_a_bit_apart_is_detected():
    """The comparison itself can fail: -0.0 against 0.0, and one changed last bit."""
    assert not same_bits(np.array([0.0]), np.array([-0.0]))
    assert not same_bits(np.array([1.0]), np.array([np.nextafter(1.0, 2.0)]))
    assert same_bits(np.array([np.nan]), np.array([np.nan]))


@pytest.mark.parametrize("seed, nan_lane", [(0, None), (1, 3), (2, 0)])
def test_a_sequence_trains_to_the_same_bits(seed, nan_lane):
    net = random_network(seed, nan_lane)
    x, t = patterns(seed + 10, 40, net)
    active = np.random.default_rng(seed).uniform(size=(LANES, 40)) < 0.8
    active[5] = False  # a lane with nothing to learn stays as it was
    results = []
    for kernel in (backprop_kernel, backprop_two_layers):
        copy_ = copy.deepcopy(net)
        errors = np.zeros((LANES, 40))
        kernel.train_sequence(*copy_._kernel_arrays(), x, t, active, errors,
                              copy_._logistic_lanes())
        results.append((copy_, errors))
    (a, errors_a), (b, errors_b) = results
    assert_same_networks(a, b)
    assert same_bits(errors_a, errors_b)
    assert (errors_a[~active] == 0).all() and (errors_a[active] > 0).any()
    assert all(same_bits(u[5], v[5]) for u, v in zip(learned(a), learned(net)))
    if nan_lane is not None:  # NaN spreads through that lane alike, and no further
        assert np.isnan(a.weights[1][nan_lane]).any()
        assert not np.isnan(a.weights[1][np.arange(LANES) != nan_lane]).any()


def test_listed_lanes_train_to_the_same_bits():
    net = random_network(3, nan_lane=2)
    rng = np.random.default_rng(4)
    a, b = copy.deepcopy(net), copy.deepcopy(net)
    for _ in range(20):
        lanes = np.sort(rng.choice(LANES, size=rng.integers(1, LANES + 1), replace=False))
        x = rng.uniform(-1, 1, (len(lanes), 1, N_IN))
        t = rng.uniform(-1, 1, (len(lanes), 1, N_OUT))
        errors = [np.zeros((len(lanes), 1)), np.zeros((len(lanes), 1))]
        for copy_, kernel, e in ((a, backprop_kernel, errors[0]),
                                 (b, backprop_two_layers, errors[1])):
            kernel.train_lanes(*copy_._kernel_arrays(), lanes, x, t, e, copy_._logistic_lanes())
        assert same_bits(*errors)
    assert_same_networks(a, b)


@pytest.mark.parametrize("seed, criterion, patience, nan_lane",
                         [(5, 0.0, 0, None), (6, 0.3, 0, 1), (7, 0.0, 3, None), (8, 0.1, 5, 4)])
def test_cyclic_training_stops_alike_with_the_same_bits(seed, criterion, patience, nan_lane):
    net = random_network(seed, nan_lane)
    x, t = patterns(seed + 20, 30, net)
    lengths = np.array([30, 12, 30, 0, 7, 30])
    active = np.arange(30)[None, :] < lengths[:, None]
    check = _distinct_patterns(x, t, lengths)
    outcomes = []
    for kernel in (backprop_kernel, backprop_two_layers):
        copy_ = copy.deepcopy(net)
        cycles = np.zeros(LANES, dtype=np.int64)
        stopped = np.full(LANES, backprop_kernel.CAP, dtype=np.int64)
        kernel.train_until(*copy_._kernel_arrays(), x, t, active, *check, 25, criterion,
                           patience, 0.05, cycles, stopped, copy_._logistic_lanes())
        outcomes.append((copy_, cycles, stopped))
    (a, cycles_a, stopped_a), (b, cycles_b, stopped_b) = outcomes
    assert_same_networks(a, b)
    assert same_bits(cycles_a, cycles_b) and same_bits(stopped_a, stopped_b)
    assert cycles_a[3] == 0 and (cycles_a[lengths > 0] > 0).all()
    if patience:  # the plateau rule ends some lane before the cap
        assert backprop_kernel.PLATEAU in stopped_a
    if criterion > 0:
        assert backprop_kernel.CRITERION in stopped_a


def test_networks_with_one_hidden_layer_use_the_written_out_loops():
    """And deeper ones the generic loops, which give what the numpy step gives
    (``tests/test_mlp.py``)."""
    rng = np.random.default_rng(0)
    assert BackpropNetwork(3, (5,), 2, 1, rng)._training_kernel() is backprop_two_layers
    assert BackpropNetwork(3, (5, 5), 2, 1, rng)._training_kernel() is backprop_kernel
