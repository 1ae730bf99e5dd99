"""``backprop_kernel``'s training loops written out for a network with one hidden layer
(two layers of weights), compiled for its layer sizes: the report's world-model network
(§4.2: "one hidden layer"; 3 inputs, 5 hidden units, 2 outputs in §4.3) and every other
network with ``hidden=(h,)``.

§4's cyclic training (``train_until``: every stored tuple "shown to the network
cyclically until some error criteria is met") was most of the CPU time of the report's
§4.3 experiments. ``backprop_kernel`` is generic over a tuple of layers, and its loops
run to sizes read from the arrays at run time. Here the two layers are written out (as
``neural_q_kernel._step`` did for §5's network), and the three layer sizes are
compile-time constants: they reach the compiled functions as the lengths of tuples
(``_sizes``), which numba types by length, so each network shape gets its own machine
code (compiled once, cached on disk) whose loops have fixed trip counts, which the
compiler unrolls. For the 3-5-2 network
that makes a cycle about 1.5 times cheaper
(``experiments/bench/bench_cyclic_training.py``); writing the layers out without fixing
the sizes gained only about 1.1 times, since half of a cycle is its ``tanh`` calls.

The numbers are those of the generic version, bit for bit: every value is computed by
the same floating-point operations in the same order (numba compiles without fast-math:
no fused multiply-adds, no reordered sums), with the same ``tanh``/``logistic_sigmoid``
helpers, the same multiplications by the masks (so switched-off units and NaN weights
behave alike), and the same stopping rules. ``tests/test_cyclic_training.py`` checks
weights, momentum steps, errors, cycles and the reasons to stop with ``np.array_equal``.

``train_sequence``, ``train_lanes`` and ``train_until`` take the same arguments as their
``backprop_kernel`` namesakes (tuples of two weight arrays, three masks), so
``mlp.BackpropNetwork`` picks this module for its two-layer networks and nothing else
changes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .backprop_kernel import CAP, CRITERION, PLATEAU, slope, squash


def _sizes(weights):
    """The layer sizes (inputs, hidden, outputs) as tuples of that many zeros: numba types
    a tuple by its length, so inside the kernels ``len`` of each is a constant."""
    w0, w1 = weights
    return (0,) * w0.shape[1], (0,) * w0.shape[2], (0,) * w1.shape[2]


@njit(cache=True)
def _scratch(n_in, n_hid, n_out):
    """One pattern's activations per layer, and the deltas of the output and hidden units."""
    return (np.zeros(n_in), np.zeros(n_hid), np.zeros(n_out), np.zeros(n_out),
            np.zeros(n_hid))


@njit(cache=True)
def _train_lane(inputs, hidden, outputs, lane, row, w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0,
                m1, m2, eta, momentum, linear, x, targets, active, errors, a0, a1, a2, delta,
                below, logistic):
    """``backprop_kernel._train_lane`` for two layers of weights: lane ``lane``'s patterns
    ``x[row]`` in order, one backprop step each (skipping those not active); ``inputs``,
    ``hidden``, ``outputs``: the layer sizes (``_sizes``). Every step below is the generic
    one's for k = 0 and k = 1, in its order."""
    n_in, n_hid, n_out = len(inputs), len(hidden), len(outputs)
    # the lane's arrays and settings, picked out once (the same numbers, fewer lookups)
    w0, b0, w1, b1 = w0[lane], b0[lane, 0], w1[lane], b1[lane, 0]
    ws0, bs0, ws1, bs1 = ws0[lane], bs0[lane, 0], ws1[lane], bs1[lane, 0]
    m0, m1, m2 = m0[lane, 0], m1[lane, 0], m2[lane, 0]
    eta, mom, lin = eta[lane], momentum[lane], linear[lane]
    for p in range(active.shape[1]):
        if not active[row, p]:
            continue
        x_p, t_p = x[row, p], targets[row, p]
        # forward pass: a1 = f(a0 W0 + b0), a2 = f(a1 W1 + b1) (or linear), masked
        for i in range(n_in):
            a0[i] = x_p[i] * m0[i]
        for j in range(n_hid):
            a1[j] = 0.0
        for i in range(n_in):  # each sum over the inputs in order, the units side by side
            a_i = a0[i]
            for j in range(n_hid):
                a1[j] += a_i * w0[i, j]
        for j in range(n_hid):
            z = a1[j] + b0[j]
            a1[j] = squash(z, logistic) * m1[j]
        for j in range(n_out):
            a2[j] = 0.0
        for i in range(n_hid):
            a_i = a1[i]
            for j in range(n_out):
                a2[j] += a_i * w1[i, j]
        for j in range(n_out):
            z = a2[j] + b1[j]
            value = z if lin else squash(z, logistic)
            a2[j] = value * m2[j]
        # output error and delta_2 = (a2 - t) f'(z2)
        e_total = 0.0
        for j in range(n_out):
            e = (a2[j] - t_p[j]) * m2[j]
            e_total += e * e
            delta[j] = e * (1.0 if lin else slope(a2[j], logistic))
        errors[row, p] = 0.5 * e_total
        # layer 1: the hidden deltas through W1 before its step, then its momentum step
        for i in range(n_hid):
            back = 0.0
            for j in range(n_out):
                back += delta[j] * w1[i, j]
            below[i] = back * slope(a1[i], logistic)
        for i in range(n_hid):
            for j in range(n_out):
                step = mom * ws1[i, j] - eta * (a1[i] * delta[j])
                ws1[i, j] = step
                w1[i, j] += step
        for j in range(n_out):
            step = mom * bs1[j] - eta * delta[j]
            bs1[j] = step
            b1[j] += step
        # layer 0, with the hidden deltas
        for i in range(n_in):
            for j in range(n_hid):
                step = mom * ws0[i, j] - eta * (a0[i] * below[j])
                ws0[i, j] = step
                w0[i, j] += step
        for j in range(n_hid):
            step = mom * bs0[j] - eta * below[j]
            bs0[j] = step
            b0[j] += step


@njit(cache=True)
def _misses(inputs, hidden, outputs, lane, w0, b0, w1, b1, m0, m1, m2, x, targets, counts,
            a0, a1, a2, logistic):
    """``backprop_kernel._misses`` for two layers of weights: the weighted count of a
    lane's rows with an output on the wrong side of the unit's midpoint."""
    n_in, n_hid, n_out = len(inputs), len(hidden), len(outputs)
    w0, b0, w1, b1 = w0[lane], b0[lane, 0], w1[lane], b1[lane, 0]
    m0, m1, m2 = m0[lane, 0], m1[lane, 0], m2[lane, 0]
    midpoint = 0.5 if logistic else 0.0
    wrong = 0
    for p in range(counts.shape[1]):
        if counts[lane, p] == 0:
            continue
        x_p, t_p = x[lane, p], targets[lane, p]
        for i in range(n_in):
            a0[i] = x_p[i] * m0[i]
        for j in range(n_hid):
            a1[j] = 0.0
        for i in range(n_in):
            a_i = a0[i]
            for j in range(n_hid):
                a1[j] += a_i * w0[i, j]
        for j in range(n_hid):
            z = a1[j] + b0[j]
            a1[j] = squash(z, logistic) * m1[j]
        for j in range(n_out):
            a2[j] = 0.0
        for i in range(n_hid):
            a_i = a1[i]
            for j in range(n_out):
                a2[j] += a_i * w1[i, j]
        for j in range(n_out):  # the output's side of the midpoint is z's side of 0
            z = a2[j] + b1[j]
            a2[j] = z * m2[j]
        for j in range(n_out):
            high = t_p[j] > midpoint
            if m2[j] > 0 and (a2[j] > 0) != high:
                wrong += counts[lane, p]
                break
    return wrong


@njit(cache=True)
def _train_sequence(inputs, hidden, outputs, weights, biases, weight_steps, bias_steps, masks,
                    eta, momentum, linear, x, targets, active, errors, logistic):
    w0, w1 = weights
    b0, b1 = biases
    ws0, ws1 = weight_steps
    bs0, bs1 = bias_steps
    m0, m1, m2 = masks
    a0, a1, a2, delta, below = _scratch(len(inputs), len(hidden), len(outputs))
    for lane in range(active.shape[0]):
        _train_lane(inputs, hidden, outputs, lane, lane, w0, b0, w1, b1, ws0, bs0, ws1, bs1,
                    m0, m1, m2, eta, momentum, linear, x, targets, active, errors, a0, a1, a2,
                    delta, below, logistic[lane])


def train_sequence(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                   x, targets, active, errors, logistic):
    """``backprop_kernel.train_sequence`` for two layers of weights (the same arguments)."""
    _train_sequence(*_sizes(weights), weights, biases, weight_steps, bias_steps, masks, eta,
                    momentum, linear, x, targets, active, errors, logistic)


@njit(cache=True)
def _train_lanes(inputs, hidden, outputs, weights, biases, weight_steps, bias_steps, masks,
                 eta, momentum, linear, lanes, x, targets, errors, logistic):
    w0, w1 = weights
    b0, b1 = biases
    ws0, ws1 = weight_steps
    bs0, bs1 = bias_steps
    m0, m1, m2 = masks
    a0, a1, a2, delta, below = _scratch(len(inputs), len(hidden), len(outputs))
    active = np.ones(x.shape[:2], dtype=np.bool_)
    for i in range(len(lanes)):
        _train_lane(inputs, hidden, outputs, lanes[i], i, w0, b0, w1, b1, ws0, bs0, ws1, bs1,
                    m0, m1, m2, eta, momentum, linear, x, targets, active, errors, a0, a1, a2,
                    delta, below, logistic[lanes[i]])


def train_lanes(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                lanes, x, targets, errors, logistic):
    """``backprop_kernel.train_lanes`` for two layers of weights (the same arguments)."""
    _train_lanes(*_sizes(weights), weights, biases, weight_steps, bias_steps, masks, eta,
                 momentum, linear, lanes, x, targets, errors, logistic)


@njit(cache=True)
def _train_until(inputs, hidden, outputs, weights, biases, weight_steps, bias_steps, masks,
                 eta, momentum, linear, x, targets, active, check_x, check_targets,
                 check_counts, max_cycles, criterion, patience, min_gain, cycles, stopped,
                 logistic):
    w0, w1 = weights
    b0, b1 = biases
    ws0, ws1 = weight_steps
    bs0, bs1 = bias_steps
    m0, m1, m2 = masks
    a0, a1, a2, delta, below = _scratch(len(inputs), len(hidden), len(outputs))
    errors = np.zeros(active.shape)
    for lane in range(active.shape[0]):
        n = check_counts[lane].sum()
        if n == 0:
            continue
        best, since = np.inf, 0
        stopped[lane] = CAP
        for _ in range(max_cycles):
            _train_lane(inputs, hidden, outputs, lane, lane, w0, b0, w1, b1, ws0, bs0, ws1,
                        bs1, m0, m1, m2, eta, momentum, linear, x, targets, active, errors,
                        a0, a1, a2, delta, below, logistic[lane])
            cycles[lane] += 1
            miss = _misses(inputs, hidden, outputs, lane, w0, b0, w1, b1, m0, m1, m2,
                           check_x, check_targets, check_counts, a0, a1, a2,
                           logistic[lane]) / n
            if miss <= criterion:
                stopped[lane] = CRITERION
                break
            if patience > 0:
                if miss < best - min_gain:
                    best, since = miss, 0
                else:
                    since += 1
                if since >= patience:
                    stopped[lane] = PLATEAU
                    break


def train_until(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                x, targets, active, check_x, check_targets, check_counts, max_cycles, criterion,
                patience, min_gain, cycles, stopped, logistic):
    """``backprop_kernel.train_until`` (§4's cyclic training) for two layers of weights:
    the same arguments, the same stopping rules in the same order."""
    _train_until(*_sizes(weights), weights, biases, weight_steps, bias_steps, masks, eta,
                 momentum, linear, x, targets, active, check_x, check_targets, check_counts,
                 max_cycles, criterion, patience, min_gain, cycles, stopped, logistic)
