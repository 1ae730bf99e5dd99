"""The neural Q-hat's two hot steps (``neural_q.NeuralQ``), compiled: Q-hat(x, .) for one
state per lane, and one eq. (1)-style update per lane.

A Dyna step with N = 20 hypothetical experiences asks the network for Q-hat(x, .) and
updates it 21 times per real step; the networks are tiny (9 inputs, 10 hidden units, 1
output), so as numpy calls each step cost a few dozen interpreter round trips and almost
no arithmetic. Here each of the two steps is one call:

    values:  out[i, b] = Q-hat_lane(x_i, b)                  lane = lanes[i]
    update:  target_i  = r_i + gamma * (0 if x'_i is G else max_b Q-hat_lane(x'_i, b))
             one backprop step of Q-hat_lane(x_i, a_i) towards target_i       (report §5)

The numbers are those of the numpy-plus-kernel version this replaces (``mlp``
``outputs_of`` for Q-hat, ``backprop_kernel.train_lanes`` for the step), bit for bit:
every value is computed by the same operations in the same order (numba compiles without
fast-math: no fused multiply-adds, no reordered sums). The step is
``backprop_kernel._train_lane``'s, written out for this one-hidden-layer, one-output
network (``_step``: its generic loops over a tuple of layers cost four times the maths
here). Q-hat(x, .) is written for the four actions at once, and two things make it faster
without changing a number:

* the inputs that code the state are the same for every action, and each hidden unit
  sums its inputs in order, the state's first: that part of the sums is done once;
* the loop over the hidden units is the inner one, each unit's sum still running over
  the inputs in order (i = 0, 1, ...), so the units' sums advance side by side.

The network has one hidden layer (report §5: "a feedforward net with 1 hidden layer")
and one output, so its arrays are passed one by one: numba checks the types of plain
arrays much faster than those of tuples of arrays, and these functions run ~10^5 times.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from .backprop_kernel import tanh
from .planning_kernel import boltzmann_choice


@njit(cache=True)
def _check(lane, state, action, w0, codes):
    """numpy's IndexError where numpy indexing would raise one (the loops do not check)."""
    if not (-w0.shape[0] <= lane < w0.shape[0] and -codes.shape[0] <= state < codes.shape[0]
            and -codes.shape[1] <= action < codes.shape[1]):
        raise IndexError("lane, state or action out of range")


@njit(cache=True)
def _state_values(lane, codes, state, n_shared, w0, b0, w1, b1, m0, m1, m2, linear, out,
                  shared, hidden):
    """``out[b]`` = Q-hat_lane(state, b) for every action b: ``forward_lanes``'s forward
    pass, the same operations in the same order for each unit. ``codes[state, b]`` are
    the inputs, whose first ``n_shared`` code the state alone; ``shared`` and ``hidden``
    are scratch, one entry per hidden unit."""
    n_in, n_hid = w0.shape[1], w0.shape[2]
    # the state's part of every hidden unit's sum z_j = sum_i (x_i * mask_i) w_ij
    for j in range(n_hid):
        shared[j] = 0.0
    for i in range(n_shared):
        x_i = codes[state, 0, i] * m0[lane, 0, i]
        for j in range(n_hid):
            shared[j] += x_i * w0[lane, i, j]
    for b in range(codes.shape[1]):
        for j in range(n_hid):
            hidden[j] = shared[j]
        for i in range(n_shared, n_in):  # the action's part, continuing the same sums
            x_i = codes[state, b, i] * m0[lane, 0, i]
            for j in range(n_hid):
                hidden[j] += x_i * w0[lane, i, j]
        for j in range(n_hid):
            hidden[j] = tanh(hidden[j] + b0[lane, 0, j]) * m1[lane, 0, j]
        z = 0.0
        for j in range(n_hid):
            z += hidden[j] * w1[lane, j, 0]
        z += b1[lane, 0, 0]
        value = z if linear[lane] else tanh(z)
        out[b] = value * m2[lane, 0, 0]


@njit(cache=True)
def values(w0, b0, w1, b1, m0, m1, m2, linear, codes, n_shared, lanes, states, out):
    """``out[i, b]`` = Q-hat(states[i], b) of lane ``lanes[i]``, for every action b;
    ``codes`` (states, actions, inputs) holds every (x, a) as the network's inputs."""
    shared, hidden = np.empty(w0.shape[2]), np.empty(w0.shape[2])
    for i in range(len(lanes)):
        _check(lanes[i], states[i], 0, w0, codes)
        _state_values(lanes[i], codes, states[i], n_shared, w0, b0, w1, b1, m0, m1, m2,
                      linear, out[i], shared, hidden)


@njit(cache=True)
def act(w0, b0, w1, b1, m0, m1, m2, linear, codes, n_shared, lanes, states, u, temperature,
        actions):
    """report §1 step 3 for one state per lane: ``actions[i]`` drawn from the Boltzmann
    distribution over Q-hat(``states[i]``, .) of lane ``lanes[i]`` with the uniform
    ``u[i]`` (``values`` and ``policies.Boltzmann.choose`` in one call)."""
    shared, hidden = np.empty(w0.shape[2]), np.empty(w0.shape[2])
    q, weights = np.empty(codes.shape[1]), np.empty(codes.shape[1])
    for i in range(len(lanes)):
        _check(lanes[i], states[i], 0, w0, codes)
        _state_values(lanes[i], codes, states[i], n_shared, w0, b0, w1, b1, m0, m1, m2,
                      linear, q, shared, hidden)
        actions[i] = boltzmann_choice(q, temperature, u[i], weights)


@njit(cache=True)
def _step(lane, state, action, target, w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0, m1, m2, eta,
          momentum, linear, codes, a0, a1, delta):
    """One backprop step of lane ``lane``'s Q-hat(x, a) towards ``target``: the step of
    ``backprop_kernel._train_lane`` for this one-hidden-layer, one-output network, the same
    operations in the same order (so the same numbers), written out for two layers without
    its tuples of layers. ``a0``, ``a1``, ``delta``: scratch (inputs, hidden, hidden)."""
    n_in, n_hid = w0.shape[1], w0.shape[2]
    # forward pass: a1 = tanh(a0 W0 + b0), out = a1 W1 + b1 (linear) or tanh of it
    for i in range(n_in):
        a0[i] = codes[state, action, i] * m0[lane, 0, i]
    for j in range(n_hid):
        a1[j] = 0.0
    for i in range(n_in):
        a_i = a0[i]
        for j in range(n_hid):
            a1[j] += a_i * w0[lane, i, j]
    for j in range(n_hid):
        a1[j] = tanh(a1[j] + b0[lane, 0, j]) * m1[lane, 0, j]
    z = 0.0
    for j in range(n_hid):
        z += a1[j] * w1[lane, j, 0]
    z = z + b1[lane, 0, 0]
    out = (z if linear[lane] else tanh(z)) * m2[lane, 0, 0]
    # output error and delta = (out - t) f'(z)
    e = (out - target) * m2[lane, 0, 0]
    d_out = e * (1.0 if linear[lane] else 1.0 - out ** 2)
    # the hidden deltas through W1 before its step
    for i in range(n_hid):
        delta[i] = (d_out * w1[lane, i, 0]) * (1.0 - a1[i] ** 2)
    for i in range(n_hid):
        step = momentum[lane] * ws1[lane, i, 0] - eta[lane] * (a1[i] * d_out)
        ws1[lane, i, 0] = step
        w1[lane, i, 0] += step
    step = momentum[lane] * bs1[lane, 0, 0] - eta[lane] * d_out
    bs1[lane, 0, 0] = step
    b1[lane, 0, 0] += step
    for i in range(n_in):
        for j in range(n_hid):
            step = momentum[lane] * ws0[lane, i, j] - eta[lane] * (a0[i] * delta[j])
            ws0[lane, i, j] = step
            w0[lane, i, j] += step
    for j in range(n_hid):
        step = momentum[lane] * bs0[lane, 0, j] - eta[lane] * delta[j]
        bs0[lane, 0, j] = step
        b0[lane, 0, j] += step


@njit(cache=True)
def _learn(lane, state, action, reward, next_state, w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0,
           m1, m2, eta, momentum, linear, codes, n_shared, terminal, gamma, scratch):
    """One backprop step of lane ``lane``'s Q-hat(x, a) towards r + gamma max_b
    Q-hat(x', b) (r alone where x' is terminal) (report §5); ``scratch`` from
    ``_scratch``."""
    shared, hidden, q, a0, delta = scratch
    _check(lane, state, action, w0, codes)
    _check(lane, next_state, 0, w0, codes)
    _state_values(lane, codes, next_state, n_shared, w0, b0, w1, b1, m0, m1, m2, linear, q,
                  shared, hidden)
    future = q[0]  # max_b Q-hat(x', b), NaN-propagating as numpy's max
    for b in range(1, len(q)):
        if q[b] > future or q[b] != q[b]:
            future = q[b]
    target = reward + gamma * (0.0 if terminal[next_state] else future)
    _step(lane, state, action, target, w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0, m1, m2, eta,
          momentum, linear, codes, a0, hidden, delta)


@njit(cache=True)
def _scratch(n_in, n_hid, n_actions):
    """What ``_state_values`` and ``_step`` read and write: one pattern."""
    return (np.empty(n_hid), np.empty(n_hid), np.empty(n_actions), np.empty(n_in),
            np.empty(n_hid))


@njit(cache=True)
def update(w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0, m1, m2, eta, momentum, linear,
           codes, n_shared, terminal, gamma, lanes, states, actions, rewards, next_states,
           valid, updates_per_action):
    """One backprop step per listed lane (distinct lanes) towards r + gamma max_b Q-hat(x', b)
    (r alone where x' is terminal), skipping the rows where ``valid`` is False; counts each
    step in ``updates_per_action[lane, a]``. Weights and momentum change in place.

    Each lane's target is read before its own step, and a lane's step touches only its own
    weights, so taking the lanes one by one is the numpy version's "all targets, then all
    steps"."""
    scratch = _scratch(w0.shape[1], w0.shape[2], codes.shape[1])
    for i in range(len(lanes)):
        if not valid[i]:
            continue
        _learn(lanes[i], states[i], actions[i], rewards[i], next_states[i], w0, b0, w1, b1,
               ws0, bs0, ws1, bs1, m0, m1, m2, eta, momentum, linear, codes, n_shared,
               terminal, gamma, scratch)
        updates_per_action[lanes[i], actions[i]] += 1


@njit(cache=True)
def plan(w0, b0, w1, b1, ws0, bs0, ws1, bs1, m0, m1, m2, eta, momentum, linear, codes,
         n_shared, terminal, gamma, lanes, states, rewards, next_states, known, n_active, u,
         temperature, updates_per_action):
    """N one-step hypothetical experiences (report §1 steps 3-5 with the §5 Q-hat): for
    k = 0 .. N-1 and each lane ``lanes[i]``, i < ``n_active[k]``: Q-hat(x, .) for
    x = ``states[k, i]``, an action by the Boltzmann distribution at ``temperature`` with
    the uniform ``u[k, i]``, then, where the model knew the answer (``known[k, i, a]``),
    one backprop step towards ``rewards[k, i, a]`` + gamma max_b Q-hat(``next_states[k, i,
    a]``, b). Each choice sees the weights the previous step left."""
    scratch = _scratch(w0.shape[1], w0.shape[2], codes.shape[1])
    shared, hidden = np.empty(w0.shape[2]), np.empty(w0.shape[2])
    values, weights = np.empty(codes.shape[1]), np.empty(codes.shape[1])
    for k in range(len(n_active)):
        for i in range(n_active[k]):
            lane, x = lanes[i], states[k, i]
            _check(lane, x, 0, w0, codes)
            _state_values(lane, codes, x, n_shared, w0, b0, w1, b1, m0, m1, m2, linear,
                          values, shared, hidden)
            a = boltzmann_choice(values, temperature, u[k, i], weights)  # step 3
            if not known[k, i, a]:
                continue
            _learn(lane, x, a, rewards[k, i, a], next_states[k, i, a], w0, b0, w1, b1, ws0,
                   bs0, ws1, bs1, m0, m1, m2, eta, momentum, linear, codes, n_shared,
                   terminal, gamma, scratch)  # steps 4 and 5
            updates_per_action[lane, a] += 1
