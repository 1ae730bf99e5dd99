"""Q-hat as a neural network (report §5).

"Using a neural net to represent Q, the inputs are x_k, a_k and, as in [2], the target
is r + gamma max_b Q-hat(x_{k+1}, b). A feedforward net with 1 hidden layer was
implemented. The non-linearity at the hidden unit is a sigmoid, while a linear function
is used in the output. Backpropagation was used to update the network." (report §5)

``NeuralQ`` is a learner part for ``dyna.run_dyna``, like ``tabular.TabularQ``: it
chooses actions by the report's Boltzmann distribution over its Q-hat(x, .) and, for each
real or hypothetical experience, takes one backpropagation step of the network's output
for (x, a) towards the target. The report's settings: inputs binary-coded ("the inputs
were binary coded to prevent influence of bigger integers in the range"), eta = 0.05,
momentum, fewer than 20 hidden units, gamma = 0.9.

DEVIATION (the report is silent): 10 hidden units; momentum 0.5 (the world model's MOM
of §4.2); the target at the goal is r alone (no action is taken in G, so its value is 0,
as in the lookup table, rather than the network's output for G).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..loop_parts import Learner
from ..worlds import GridWorld, dyna_maze
from . import neural_q_kernel
from .encodings import Representation
from .mlp import BackpropNetwork
from .policies import Boltzmann

INPUT_CODES = ("binary", "integer")

# The §5 experiments' agent (``experiments/sec_5_neural_q*.py``): gamma 0.9 (report §5);
# DEVIATION (the report is silent): Boltzmann temperature 0.05, N = 20 hypothetical
# experiences per real step, a trial cut off after 4000 real steps.
SECTION_5_GAMMA, SECTION_5_TEMPERATURE, SECTION_5_N_HYPOTHETICAL, SECTION_5_MAX_STEPS = 0.9, 0.05, 20, 4000

# report §5, the final screen: the Fig. 2 maze with the robot "O" at row 3, column 0 (the row
# with the column-2 obstacle and no column-7 obstacle), and "a shortest path of 17 steps ...
# the DOWN action from the start state has not been learned yet". From (3, 0) the optimum is
# 13 steps (leaving DOWN or RIGHT) and the route over the top (leaving UP) is exactly 17;
# from Fig. 2's S at (2, 0) no bump-free path has odd length. So the §5 program started at
# (3, 0). DEVIATION (a reading of the screen; "Real Steps = 4" leaves room for the O being
# the robot mid-trial): the §5 experiments start at (3, 0); §3-§4 keep Fig. 2's S.
SECTION_5_START = (3, 0)


def section_5_world(p: float = 1.0):
    """The §5 world: the Fig. 2 maze started at ``SECTION_5_START``, reward 1 at G and 0
    otherwise (§3's rewards, whose lookup table is the world model of §5)."""
    return GridWorld(replace(dyna_maze(), start=SECTION_5_START), p=p)


class NeuralQ(Learner):
    """Q-hat(x, a) as a one-hidden-layer network per lane, with an action-choosing policy.

    Parameters
    ----------
    world:
        The grid world (its maze fixes the input coding, its goal the terminal state).
    n_lanes, rng:
        Independent runs; the generator for initial weights and action choices.
    policy:
        ``Boltzmann`` (report §1 step 3) or ``EpsilonGreedy``.
    gamma, hidden, eta, momentum:
        The report's gamma = 0.9 and network of §5; ``hidden``, ``eta`` and ``momentum``
        may give one value per lane.
    inputs:
        "binary" (bipolar bits of x, y and the action, the report's final choice) or
        "integer" (x, y, action as numbers, the report's first attempt).
    """

    def __init__(self, world, n_lanes: int, rng: np.random.Generator, *, policy, gamma: float = 0.9,
                 hidden: int = 10, eta: float = 0.05, momentum: float = 0.5,
                 inputs: str = "binary"):
        if inputs not in INPUT_CODES:
            raise ValueError(f"inputs must be one of {INPUT_CODES}, got {inputs!r}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
        self.world, self.n_lanes = world, n_lanes
        self.n_states, self.n_actions = world.n_states, world.n_actions
        self.policy, self.gamma, self.rng = policy, float(gamma), rng
        self.inputs = inputs
        # (states, actions, inputs): every (x, a) encoded, contiguous float64 (the kernels')
        self._codes = np.ascontiguousarray(self._input_codes(), dtype=float)
        # hidden, eta, momentum: one value, or one per lane (a sweep of settings as lanes;
        # a lane with fewer hidden units than the widest has the rest switched off)
        hidden = np.asarray(hidden, dtype=int)
        widest = int(hidden.max())
        self.net = BackpropNetwork(self._codes.shape[2], (widest,), 1, n_lanes, rng, eta=eta,
                                   momentum=momentum, linear_outputs=True,
                                   active_hidden=None if hidden.ndim == 0 else [hidden])
        # the leading inputs that code the state alone, the same for every action (the
        # compiled Q-hat sums their part of each hidden unit's input once per state)
        same = (self._codes == self._codes[:, :1, :]).all(axis=(0, 1))
        self._n_shared = int(np.argmin(same)) if not same.all() else len(same)
        self.terminal = np.zeros(self.n_states, dtype=bool)
        self.terminal[world.goal_state] = True
        self.updates_per_action = np.zeros((n_lanes, self.n_actions), dtype=np.int64)

    def _input_codes(self) -> np.ndarray:
        """Every (x, a) as network inputs, (states, actions, inputs): binary codes are
        the world model's (``encodings.Representation``, bipolar bits of x, y, action)."""
        n_rows, n_cols = self.world.maze.shape
        y, x = np.divmod(np.arange(self.n_states), n_cols)
        binary = Representation(3, n_rows, n_cols)  # binary inputs (representations 2, 3)
        codes = []
        for a in range(self.n_actions):
            action = np.full(self.n_states, a)
            codes.append(binary.encode_inputs(x, y, action) if self.inputs == "binary"
                         else np.stack([x, y, action], axis=1).astype(float))
        return np.stack(codes, axis=1)

    @property
    def input_codes(self) -> np.ndarray:
        """Every (x, a) as the network's inputs, (states, actions, inputs): a read-only
        view of the codes the network is trained and asked on."""
        codes = self._codes.view()
        codes.flags.writeable = False
        return codes

    # -- Q-hat ------------------------------------------------------------------------
    def values(self, lanes, states) -> np.ndarray:
        """Q-hat(x, .) for one state per lane: (len(lanes), actions); compiled
        (``neural_q_kernel.values``), the numbers of ``self.net.outputs_of(lanes,
        self._codes[states])[:, :, 0]``."""
        lanes = np.ascontiguousarray(lanes, dtype=np.int64)
        states = np.ascontiguousarray(states, dtype=np.int64)
        if states.shape != lanes.shape:
            raise ValueError(f"need one state per lane, got {states.shape} for {lanes.shape}")
        w0, b0, w1, b1, _, _, _, _, m0, m1, m2, _, _, linear = self._net_arrays()
        out = np.empty((len(lanes), self.n_actions))
        neural_q_kernel.values(w0, b0, w1, b1, m0, m1, m2, linear, self._codes, self._n_shared,
                               lanes, states, out)
        return out

    def _net_arrays(self):
        """The network's arrays as the kernels take them, one by one (weights, biases,
        their momentum steps, masks, eta, momentum, linear), rebuilt only when the network
        holds new arrays (``BackpropNetwork._kernel_arrays``)."""
        arrays = self.net._kernel_arrays()
        cached = self.__dict__.get("_net_arrays_cache")
        if cached is None or cached[0] is not arrays:
            weights, biases, weight_steps, bias_steps, masks, eta, momentum, linear = arrays
            flat = (*(p for pair in zip(weights, biases) for p in pair),
                    *(p for pair in zip(weight_steps, bias_steps) for p in pair),
                    *masks, eta, momentum, linear)
            self._net_arrays_cache = cached = (arrays, flat)
        return cached[1]

    @property
    def q(self) -> np.ndarray:
        """Q-hat for every lane, state and action: (lanes, states, actions)."""
        inputs = np.broadcast_to(self._codes.reshape(1, -1, self._codes.shape[2]),
                                 (self.n_lanes, self.n_states * self.n_actions, self._codes.shape[2]))
        return self.net(inputs).reshape(self.n_lanes, self.n_states, self.n_actions)

    def greedy_actions(self) -> np.ndarray:
        return self.q.argmax(axis=2)

    # -- the learner protocol ---------------------------------------------------------
    def act(self, lanes, states, hypothetical: bool = False):
        """report §1 step 3: an action from the Boltzmann distribution over Q-hat(x, .);
        compiled for the Boltzmann choice (``neural_q_kernel.act``: the numbers and draws
        of ``self.policy.choose(self.values(lanes, states), self.rng)``)."""
        if not isinstance(self.policy, Boltzmann):
            return self.policy.choose(self.values(lanes, states), self.rng)
        lanes = np.ascontiguousarray(lanes, dtype=np.int64)
        states = np.ascontiguousarray(states, dtype=np.int64)
        if states.shape != lanes.shape:
            raise ValueError(f"need one state per lane, got {states.shape} for {lanes.shape}")
        w0, b0, w1, b1, _, _, _, _, m0, m1, m2, _, _, linear = self._net_arrays()
        u = self.rng.random(len(lanes))  # the draws of Boltzmann.choose, one per lane
        actions = np.empty(len(lanes), dtype=np.intp)
        neural_q_kernel.act(w0, b0, w1, b1, m0, m1, m2, linear, self._codes, self._n_shared,
                            lanes, states, u, float(self.policy.temperature), actions)
        return actions

    def update(self, lanes, states, actions, rewards, next_states, mask=None,
               hypothetical: bool = False):
        """One backprop step of Q-hat(x, a) towards r + gamma max_b Q-hat(x', b) (§5);
        real and hypothetical experience alike (``hypothetical`` is ignored)."""
        # compiled (``neural_q_kernel.update``), the numbers of this numpy version:
        #   future = self.net.outputs_of(lanes, self._codes[next_states])[:, :, 0].max(axis=1)
        #   target = rewards + self.gamma * np.where(self.terminal[next_states], 0.0, future)
        #   self.net.train_lanes(lanes, self._codes[states, actions], target[:, None])
        lanes = np.ascontiguousarray(lanes, dtype=np.int64)
        n = len(lanes)
        valid = np.ones(n, dtype=bool) if mask is None else np.ascontiguousarray(mask, dtype=bool)
        if valid.shape != (n,):
            raise ValueError(f"mask needs one entry per lane ({n}), got shape {valid.shape}")
        states, actions, next_states = (np.ascontiguousarray(v, dtype=np.int64)
                                        for v in (states, actions, next_states))
        rewards = np.ascontiguousarray(rewards, dtype=float)
        if not states.shape == actions.shape == rewards.shape == next_states.shape == (n,):
            raise ValueError(f"need one state, action, reward and next state per lane ({n})")
        neural_q_kernel.update(*self._net_arrays(), self._codes, self._n_shared, self.terminal,
                               self.gamma, lanes, states, actions, rewards, next_states, valid,
                               self.updates_per_action)

    def choose_and_update(self, lanes, states, rewards, next_states, known, n_active):
        """Steps 3-5 of N hypothetical experiences, the model's answers for every action
        given (``Learner.choose_and_update``); compiled for the Boltzmann choice
        (``neural_q_kernel.plan``), the protocol's act-then-update otherwise."""
        if not isinstance(self.policy, Boltzmann):
            return super().choose_and_update(lanes, states, rewards, next_states, known, n_active)
        u = self.rng.random(np.shape(states))  # the N choices' uniform draws, all at once
        neural_q_kernel.plan(*self._net_arrays(), self._codes, self._n_shared, self.terminal,
                             self.gamma, np.ascontiguousarray(lanes, dtype=np.int64),
                             np.ascontiguousarray(states, dtype=np.int64),
                             np.ascontiguousarray(rewards, dtype=float),
                             np.ascontiguousarray(next_states, dtype=np.int64),
                             np.ascontiguousarray(known, dtype=bool),
                             np.ascontiguousarray(n_active, dtype=np.int64), u,
                             float(self.policy.temperature), self.updates_per_action)

    def has_diverged(self, lanes) -> np.ndarray:
        """Per lane: a weight or bias is no longer finite (a large eta or momentum made
        Q-hat overflow). Every later output and update of the lane is then NaN, so the
        loop stops its run (``Learner.has_diverged``)."""
        lanes = np.asarray(lanes, dtype=np.intp)
        finite = np.ones(len(lanes), dtype=bool)
        for arr in (*self.net.weights, *self.net.biases):
            finite &= np.isfinite(arr[lanes]).all(axis=(1, 2))
        return ~finite

    def copy_of_lanes(self, lanes, net=None) -> "NeuralQ":
        """An independent NeuralQ holding only ``lanes`` (or the given network), for
        experiments on a copy (the §5 probes); it shares the coding and the policy."""
        copy = object.__new__(NeuralQ)
        copy.__dict__.update(self.__dict__)
        copy.net = self.net.select(lanes) if net is None else net
        copy.n_lanes = copy.net.n_lanes
        copy.updates_per_action = np.zeros((copy.n_lanes, self.n_actions), dtype=np.int64)
        return copy

    # -- saved state --------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        state = {f"net_{k}": v for k, v in self.net.state_dict().items()}
        state["updates_per_action"] = self.updates_per_action.copy()
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        self.net.load_state_dict({k[4:]: v for k, v in state.items() if k.startswith("net_")})
        self.updates_per_action[...] = state["updates_per_action"]
