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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def train_sequence(weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear,
                   x, targets, active, errors):
    """In place: ``weights[k]`` (lanes, fan_in, fan_out) etc. are updated; ``errors``
    (lanes, patterns) receives each pattern's E = 1/2 sum (a_K - t)^2 (0 where skipped).

    ``masks[k]`` (lanes, 1, size of layer k) switch off the padding units; ``eta``,
    ``momentum`` (lanes,), ``linear`` (lanes,) bool: linear output units; ``x`` (lanes,
    patterns, inputs), ``targets`` (lanes, patterns, outputs); ``active`` (lanes,
    patterns) bool: a pattern marked False is skipped, weights and momentum untouched."""
    n_layers = len(weights)
    n_lanes, n_patterns = active.shape
    widest = 0
    for k in range(n_layers + 1):
        widest = max(widest, masks[k].shape[2])
    a = np.zeros((n_layers + 1, widest))
    delta = np.zeros(widest)
    below = np.zeros(widest)
    for lane in range(n_lanes):
        for p in range(n_patterns):
            if not active[lane, p]:
                continue
            # forward pass: a_{k+1} = f(a_k W_k + b_k), switched-off units stay 0
            size_in = masks[0].shape[2]
            for i in range(size_in):
                a[0, i] = x[lane, p, i] * masks[0][lane, 0, i]
            for k in range(n_layers):
                w, b, m = weights[k], biases[k], masks[k + 1]
                fan_in, fan_out = w.shape[1], w.shape[2]
                last = k == n_layers - 1
                for j in range(fan_out):
                    z = 0.0
                    for i in range(fan_in):
                        z += a[k, i] * w[lane, i, j]
                    z += b[lane, 0, j]
                    value = z if (last and linear[lane]) else math.tanh(z)
                    a[k + 1, j] = value * m[lane, 0, j]
            # output error and delta_K = (a_K - t) f'(z_K)
            out_mask = masks[n_layers]
            n_out = out_mask.shape[2]
            e_total = 0.0
            for j in range(n_out):
                e = (a[n_layers, j] - targets[lane, p, j]) * out_mask[lane, 0, j]
                e_total += e * e
                slope = 1.0 if linear[lane] else 1.0 - a[n_layers, j] ** 2
                delta[j] = e * slope
            errors[lane, p] = 0.5 * e_total
            # backward pass with the momentum step, layer by layer from the output
            for k in range(n_layers - 1, -1, -1):
                w, b, ws, bs = weights[k], biases[k], weight_steps[k], bias_steps[k]
                fan_in, fan_out = w.shape[1], w.shape[2]
                if k > 0:  # delta of the layer below, through the weights before the step
                    for i in range(fan_in):
                        back = 0.0
                        for j in range(fan_out):
                            back += delta[j] * w[lane, i, j]
                        below[i] = back * (1.0 - a[k, i] ** 2)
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
