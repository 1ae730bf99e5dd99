"""The report's planning steps 3-5, compiled for the lookup-table Q-hat (report §1, eq. (1)).

A Dyna step with N hypothetical experiences chooses an action from Q-hat(x, .) by the
Boltzmann distribution (step 3), reads the world model's answer (step 4) and updates
Q-hat by eq. (1) (step 5), N times, each choice seeing the Q-hat the previous update left.
As numpy calls each of those N rounds costs a few dozen interpreter round trips on rows of
four numbers, so the whole sequence is one call here. The world model's answers for every
action come in at once (``WorldModel.predict_every_action``: the model does not change
while planning), and the uniform draws of the N choices too, so nothing random happens
inside.

``boltzmann_choice`` is also the neural Q-hat's choice (``neural_q_kernel.plan``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def boltzmann_choice(values, temperature, u, weights):
    """report §1 step 3: the action drawn by inverse-CDF sampling with the uniform ``u``
    from P(a_i) = exp(Q_i / T) / sum_j exp(Q_j / T) -- the first action whose cumulative
    probability exceeds u, as ``policies.Boltzmann.choose`` (clipped to the last action
    should rounding leave the last cumulative probability a hair below 1). ``weights`` is
    scratch, one entry per action. A NaN value makes every comparison false: action 0,
    as numpy's version gives for a NaN row."""
    n = len(values)
    top = values[0]
    for b in range(1, n):
        if values[b] > top:
            top = values[b]
    total = 0.0
    for b in range(n):
        weights[b] = np.exp((values[b] - top) / temperature)  # shifted: cannot overflow
        total += weights[b]
    cumulative, count = 0.0, 0
    for b in range(n):
        cumulative += weights[b] / total
        if cumulative <= u:
            count += 1
    return min(count, n - 1)


@njit(cache=True)
def plan_table(q, lanes, states, rewards, next_states, known, n_active, u, temperature, gamma,
               beta, omega, gain_counts):
    """N one-step hypothetical experiences for the lookup tables ``q`` (lanes, states,
    actions), in place: for k = 0 .. N-1 and each lane ``lanes[i]``, i < ``n_active[k]``,
    choose a from ``q[lane, states[k, i]]`` with the uniform ``u[k, i]``, then, where the
    model knew the answer (``known[k, i, a]``), eq. (1):

        Q(x, a) += beta_k [r + gamma max_b Q(x', b) - Q(x, a)]

    with ``rewards[k, i, a]`` and ``next_states[k, i, a]``. The gain: constant ``beta``
    when it is > 0; else the visit gain beta_k = 1 / (n + 1) ** omega of the n-th update of
    (x, a), counted in ``gain_counts`` (flat, one entry per table cell)."""
    n_lanes, n_states, n_actions = q.shape
    weights = np.empty(n_actions)
    for k in range(len(n_active)):
        for i in range(n_active[k]):
            lane, x = lanes[i], states[k, i]
            if not (0 <= lane < n_lanes and 0 <= x < n_states):
                raise IndexError("lane or state out of range")
            a = boltzmann_choice(q[lane, x], temperature, u[k, i], weights)  # step 3
            if not known[k, i, a]:  # an entry the model never saw teaches nothing
                continue
            x_next = next_states[k, i, a]  # step 4: the model's answer
            if not 0 <= x_next < n_states:
                raise IndexError("next state out of range")
            future = q[lane, x_next, 0]
            for b in range(1, n_actions):
                if q[lane, x_next, b] > future:
                    future = q[lane, x_next, b]
            target = rewards[k, i, a] + gamma * future
            if beta > 0.0:
                gain = beta
            else:
                cell = (lane * n_states + x) * n_actions + a
                gain_counts[cell] += 1.0  # n: this update of (x, a) is its n-th
                gain = (gain_counts[cell] + 1.0) ** -omega
            q[lane, x, a] += gain * (target - q[lane, x, a])  # step 5, eq. (1)
