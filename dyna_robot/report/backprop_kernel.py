"""The backprop step of ``mlp.BackpropNetwork``, compiled: every lane's patterns, one by
one, in a single call.

The networks are tiny (3-9 inputs, 5-30 hidden units), so the numpy version spends its
time in the interpreter, dozens of array calls per pattern, not in arithmetic. This
kernel is the same maths, written as loops that numba compiles once (cached on disk):
for each lane, for each of its patterns in order, a forward pass, the output error,
back-propagation through the weights as they were for this pattern, and the momentum
step ``dW = -ETA * grad + MOM * dW_previous``. Lanes are independent, so looping over
them outside changes nothing; each lane still sees its patterns one at a time, in the
report's order. ``tests/test_mlp.py`` checks it against the numpy version step by step.

``train_until`` is §4's cyclic training ("shown to the network cyclically until some
error criteria is met") with the whole loop compiled: cycle after cycle over a lane's
patterns, after each cycle the training miss (the share of patterns with any output on
the wrong side of 0, the report's rounding to plus or minus 1; of 0.5 for logistic units),
and the stopping rules.
A cycle of a 3-5-2 network costs about as much as the Python around it, so the miss check
and the stopping rules live here too, not in a numpy loop over cycles.

Two things make the loops faster than the first version: each layer's sums run with the
loop over inputs outside the one over units, so weight rows are read contiguously (every
sum still adds its terms in the same order: the same numbers), and ``tanh`` is computed
from one ``exp`` (below: round-off differences only, about 2e-16), which more than halved
the cost of a step of the 9-30-2 network, where libm's tanh was half of it.

The unit function is tanh by default; a lane marked ``logistic`` uses the logistic
sigmoid 1 / (1 + e^-z) on every sigmoid unit instead (slope a (1 - a), where tanh's is
1 - a^2), the usual unit of a 1990 backprop network (report §4.1 names only "sigmoidal
transfer functions"). Its miss rounds at the unit's midpoint, 0.5, where tanh's rounds at 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# why a cyclic training ended, as ``train_until`` writes it (``neural_model.STOPPED_BY``)
CRITERION, PLATEAU, CAP = 0, 1, 2


@njit(cache=True, inline="always")
def tanh(z):
    """tanh(z) as sign(z) (1 - e) / (1 + e) with e = exp(-2|z|): one ``exp`` and one
    division, about 2.5 times faster than libm's ``tanh``, which was half the cost of a
    backprop step of the 9-30-2 network. Its error is below 2e-16 in absolute terms
    (relative: at most a few units in the last place for |z| > 0.5; for small |z| the
    subtraction 1 - e loses relative digits, never absolute ones), so the outputs move by
    round-off only. NaN stays NaN, and +-inf give +-1."""
    e = math.exp(-2.0 * abs(z))
    t = (1.0 - e) / (1.0 + e)
    return t if z >= 0.0 else -t


@njit(cache=True, inline="always")
def logistic_sigmoid(z):
    """1 / (1 + e^-z), from e = exp(-|z|) so that no exp overflows: 1 / (1 + e) for
    z >= 0, e / (1 + e) below. NaN stays NaN; +-inf give 1 and 0."""
    e = math.exp(-abs(z))
    return 1.0 / (1.0 + e) if z >= 0.0 else e / (1.0 + e)


@njit(cache=True, inline="always")
def squash(z, logistic):
    """A sigmoid unit's activation: the logistic sigmoid where ``logistic``, else tanh."""
    return logistic_sigmoid(z) if logistic else tanh(z)


@njit(cache=True, inline="always")
def slope(a, logistic):
    """The unit's derivative from its activation a: a (1 - a) for the logistic sigmoid,
    1 - a^2 for tanh."""
    return a * (1.0 - a) if logistic else 1.0 - a ** 2


@njit(cache=True)
def _scratch(masks):
    widest = 0
    for k in range(len(masks)):
        widest = max(widest, masks[k].shape[2])
    return np.zeros((len(masks), widest)), np.zeros(widest), np.zeros(widest)


@njit(cache=True)
def _train_lane(lane, row, weights, biases, weight_steps, bias_steps, masks, eta, momentum,
                linear, x, targets, active, errors, a, delta, below, logistic=False):
    """Lane ``lane``'s patterns ``x[row]`` in order, one backprop step each (skipping
    those not active; ``row`` is the lane's row in x, targets, active and errors);
    ``logistic``: this lane's sigmoid units are logistic (else tanh).

    One function for a whole lane, not one call per pattern: for the 3-5-2 network a call
    per pattern (its tuples of arrays passed each time) costs three times the maths."""
    n_layers = len(weights)
    for p in range(active.shape[1]):
        if not active[row, p]:
            continue
        # forward pass: a_{k+1} = f(a_k W_k + b_k), switched-off units stay 0
        size_in = masks[0].shape[2]
        for i in range(size_in):
            a[0, i] = x[row, p, i] * masks[0][lane, 0, i]
        for k in range(n_layers):
            w, b, m = weights[k], biases[k], masks[k + 1]
            fan_in, fan_out = w.shape[1], w.shape[2]
            last = k == n_layers - 1
            # z_j = sum_i a_i W_ij, the inputs i in order for every unit j, as a loop over
            # i outside one over j: the rows of W are read contiguously and the units'
            # sums advance side by side (each sum's order, hence its value, unchanged)
            for j in range(fan_out):
                a[k + 1, j] = 0.0
            for i in range(fan_in):
                a_i = a[k, i]
                for j in range(fan_out):
                    a[k + 1, j] += a_i * w[lane, i, j]
            for j in range(fan_out):
                z = a[k + 1, j] + b[lane, 0, j]
                value = z if (last and linear[lane]) else squash(z, logistic)
                a[k + 1, j] = value * m[lane, 0, j]
        # output error and delta_K = (a_K - t) f'(z_K)
        out_mask = masks[n_layers]
        n_out = out_mask.shape[2]
        e_total = 0.0
        for j in range(n_out):
            e = (a[n_layers, j] - targets[row, p, j]) * out_mask[lane, 0, j]
            e_total += e * e
            delta[j] = e * (1.0 if linear[lane] else slope(a[n_layers, j], logistic))
        errors[row, p] = 0.5 * e_total
        # backward pass with the momentum step, layer by layer from the output
        for k in range(n_layers - 1, -1, -1):
            w, b, ws, bs = weights[k], biases[k], weight_steps[k], bias_steps[k]
            fan_in, fan_out = w.shape[1], w.shape[2]
            if k > 0:  # delta of the layer below, through the weights before the step
                for i in range(fan_in):
                    back = 0.0
                    for j in range(fan_out):
                        back += delta[j] * w[lane, i, j]
                    below[i] = back * slope(a[k, i], logistic)
            for i in range(fan_in):
                for j in range(fan_out):
                    step = momentum[lane] * ws[lane, i, j] - eta[lane] * (a[k, i] * delta[j])
                    ws[lane, i, j] = step
                    w[lane, i, j] += step
            for j in range(fan_out):
                step = momentum[lane] * bs[lane, 0, j] - eta[lane] * delta[j]
                bs[lane, 0, j] = step
                b[lane, 0, j] += step
            if k > 0:
                for i in range(fan_in):
                    delta[i] = below[i]


@njit(cache=True)
def train_sequence(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                   x, targets, active, errors, logistic):
    """In place: ``weights[k]`` (lanes, fan_in, fan_out) etc. are updated; ``errors``
    (lanes, patterns) receives each pattern's E = 1/2 sum (a_K - t)^2 (0 where skipped).

    ``masks[k]`` (lanes, 1, size of layer k) switch off the padding units; ``eta``,
    ``momentum`` (lanes,), ``linear`` (lanes,) bool: linear output units; ``x`` (lanes,
    patterns, inputs), ``targets`` (lanes, patterns, outputs); ``active`` (lanes,
    patterns) bool: a pattern marked False is skipped, weights and momentum untouched;
    ``logistic`` (lanes,) bool: logistic sigmoid units (else tanh)."""
    a, delta, below = _scratch(masks)
    for lane in range(active.shape[0]):
        _train_lane(lane, lane, weights, biases, weight_steps, bias_steps, masks, eta, momentum,
                    linear, x, targets, active, errors, a, delta, below, logistic[lane])


@njit(cache=True)
def train_lanes(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                lanes, x, targets, errors, logistic):
    """``train_sequence`` for the listed lanes only: row i of ``x`` (len(lanes), patterns,
    inputs), ``targets`` and ``errors`` belongs to lane ``lanes[i]``; other lanes are
    untouched. (A Dyna step trains the lanes whose trial goes on, without copying them.)"""
    a, delta, below = _scratch(masks)
    active = np.ones(x.shape[:2], dtype=np.bool_)
    for i in range(len(lanes)):
        _train_lane(lanes[i], i, weights, biases, weight_steps, bias_steps, masks, eta,
                    momentum, linear, x, targets, active, errors, a, delta, below,
                    logistic[lanes[i]])


@njit(cache=True)
def forward_lanes(weights, biases, masks, linear, lanes, x, out, logistic):
    """The outputs of the listed lanes' networks: ``out[i, p]`` for input ``x[i, p]`` of
    lane ``lanes[i]`` (the numpy forward pass, one row at a time)."""
    a, _, _ = _scratch(masks)
    n_layers = len(weights)
    for i in range(len(lanes)):
        lane = lanes[i]
        for p in range(x.shape[1]):
            for u in range(masks[0].shape[2]):
                a[0, u] = x[i, p, u] * masks[0][lane, 0, u]
            for k in range(n_layers):
                w, b, m = weights[k], biases[k], masks[k + 1]
                fan_in, fan_out = w.shape[1], w.shape[2]
                last = k == n_layers - 1
                for j in range(fan_out):  # the sums in _train_lane's order (see there)
                    a[k + 1, j] = 0.0
                for u in range(fan_in):
                    a_u = a[k, u]
                    for j in range(fan_out):
                        a[k + 1, j] += a_u * w[lane, u, j]
                for j in range(fan_out):
                    z = a[k + 1, j] + b[lane, 0, j]
                    value = z if (last and linear[lane]) else squash(z, logistic[lane])
                    a[k + 1, j] = value * m[lane, 0, j]
            for j in range(out.shape[2]):
                out[i, p, j] = a[n_layers, j]


@njit(cache=True)
def _misses(lane, weights, biases, masks, linear, x, targets, counts, a, logistic):
    """The weighted count of a lane's rows with an output on the wrong side of the unit's
    midpoint (0 for tanh, 0.5 for the logistic sigmoid: either way where z = 0): row p
    counts ``counts[lane, p]`` times (0: not a row of this lane). The forward pass is
    written out again here, as in ``forward_lanes``: a shared function called per pattern
    cost more than the arithmetic (see ``_train_lane``)."""
    n_layers = len(weights)
    out_mask = masks[n_layers]
    wrong = 0
    for p in range(counts.shape[1]):
        if counts[lane, p] == 0:
            continue
        for i in range(masks[0].shape[2]):
            a[0, i] = x[lane, p, i] * masks[0][lane, 0, i]
        for k in range(n_layers):
            w, b, m = weights[k], biases[k], masks[k + 1]
            fan_in, fan_out = w.shape[1], w.shape[2]
            last = k == n_layers - 1
            for j in range(fan_out):  # the sums in _train_lane's order (see there)
                a[k + 1, j] = 0.0
            for i in range(fan_in):
                a_i = a[k, i]
                for j in range(fan_out):
                    a[k + 1, j] += a_i * w[lane, i, j]
            for j in range(fan_out):
                z = a[k + 1, j] + b[lane, 0, j]
                # only the output's side of the midpoint is read, and it is z's side of 0:
                # no squashing on the last layer
                a[k + 1, j] = (z if last else squash(z, logistic)) * m[lane, 0, j]
        midpoint = 0.5 if logistic else 0.0
        for j in range(out_mask.shape[2]):
            high = targets[lane, p, j] > midpoint
            if out_mask[lane, 0, j] > 0 and (a[n_layers, j] > 0) != high:
                wrong += counts[lane, p]
                break
    return wrong


@njit(cache=True)
def train_until(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                x, targets, active, check_x, check_targets, check_counts, max_cycles, criterion,
                patience, min_gain, cycles, stopped, logistic):
    """Each lane's active patterns, shown cyclically in order until its training miss is
    at most ``criterion`` (``stopped[lane] = CRITERION``), or it has not fallen by
    ``min_gain`` in ``patience`` cycles (``PLATEAU``; ``patience`` 0: never), or after
    ``max_cycles`` cycles (``CAP``); ``cycles[lane]`` receives the cycles shown. A lane
    with no active pattern is left untouched.

    The miss, checked after every cycle, is the share of the lane's patterns with an
    output on the wrong side of the unit's midpoint (``_misses``). It is counted over
    ``check_x``/``check_targets``, the distinct patterns with their counts
    ``check_counts``: the weights are fixed while the
    miss is counted, so a repeated pattern is right or wrong every time alike, and the
    count is the same as over every pattern, for a fraction of the forward passes."""
    a, delta, below = _scratch(masks)
    errors = np.zeros(active.shape)
    for lane in range(active.shape[0]):
        n = check_counts[lane].sum()
        if n == 0:
            continue
        best, since = np.inf, 0
        stopped[lane] = CAP
        for _ in range(max_cycles):
            _train_lane(lane, lane, weights, biases, weight_steps, bias_steps, masks, eta,
                        momentum, linear, x, targets, active, errors, a, delta, below,
                        logistic[lane])
            cycles[lane] += 1
            miss = _misses(lane, weights, biases, masks, linear, check_x, check_targets,
                           check_counts, a, logistic[lane]) / n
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
