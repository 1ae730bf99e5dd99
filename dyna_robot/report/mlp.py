"""A feedforward network of sigmoid units trained by backpropagation (report §4.2).

The report's world-model network: one hidden layer of sigmoid units (two as an option,
for its one-vs-two-layer test), trained pattern by pattern by backpropagation with step
size ETA and momentum MOM. Its final design: 3 analog inputs, 5 hidden units, 2 binary
outputs, ETA = 0.05, MOM = 0.5 (§4.2, last paragraph).

Written to be read beside the report, with one extension that does not change the
maths: the network is *batched over lanes*. Lane ``l`` is an independent network with
its own weights, its own ETA and MOM, and its own training patterns; one numpy call
advances every lane by one pattern, so ten seeds times four settings cost one Python
loop, and each lane still sees its patterns one at a time, in order, as in the report.

Lanes of different sizes share one set of arrays: a lane with fewer inputs, hidden
units or outputs than the arrays have gets 0/1 masks that switch the extra units off
(their activations and every weight touching them stay exactly 0). ``tests/test_mlp.py``
checks that a masked lane learns exactly what an unpadded network of its size learns.

Notation, for pattern x with target t (all per lane), layers k = 0 .. K (0: inputs,
K: outputs); ``weights[k]`` and ``biases[k]`` lead out of layer k into layer k + 1:

    a_0 = x
    a_{k+1} = f(a_k W_k + b_k)            f = tanh on sigmoid units, identity on linear ones
    E = 1/2 sum_j (a_K,j - t_j)^2         the squared error of one pattern
    delta_K = (a_K - t) * f'(z_K)         f'(z) = 1 - a^2 for tanh, 1 for linear units
    delta_k = (delta_{k+1} W_k^T) * f'(z_k)                  for the hidden layers
    dW_k = -ETA * a_k^T delta_{k+1} + MOM * dW_k(previous pattern);   W_k += dW_k
    db_k = -ETA * delta_{k+1}       + MOM * db_k(previous pattern);   b_k += db_k

DEVIATION (the report is silent): the sigmoid is the bipolar one, tanh, so that binary
units can reach towards the report's -1 / +1 ("rounded to plus or minus 1"); initial
weights and biases are drawn uniformly from [-0.5, 0.5].

Both are options (``units``, ``init_range``), for measuring what the report leaves open:
``units="logistic"`` puts the logistic sigmoid f(z) = 1 / (1 + e^-z), f'(z) = a (1 - a),
on every sigmoid unit (report §4.1: "sigmoidal transfer functions were used for all
units"; the usual unit of a 1990 backprop network, with 0/1 or 0.1/0.9 targets, see
``encodings``), and ``init_range`` sets the half-width of the uniform initial draw.
``reset_momentum`` forgets the previous change (the momentum term) between trainings.
"""

from __future__ import annotations

import numpy as np

from . import backprop_kernel, backprop_two_layers

INIT_RANGE = 0.5  # DEVIATION: initial weights uniform in [-INIT_RANGE, INIT_RANGE]
# the sigmoid units' function: tanh (the package's), or the logistic sigmoid
UNIT_FUNCTIONS = ("tanh", "logistic")


def _logistic(z: np.ndarray) -> np.ndarray:
    """1 / (1 + e^-z) without overflow (``backprop_kernel.logistic_sigmoid`` in numpy)."""
    e = np.exp(-np.abs(z))
    return np.where(z >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def _units_per_lane(units, n_lanes: int) -> np.ndarray:
    """``units`` (one name, or one per lane) as a (n_lanes, 1, 1) bool: True = logistic."""
    names = np.broadcast_to(np.asarray(units, dtype=object), (n_lanes,))
    unknown = sorted({str(u) for u in names} - set(UNIT_FUNCTIONS))
    if unknown:
        raise ValueError(f"units must be one of {UNIT_FUNCTIONS} (one, or one per lane), "
                         f"got {unknown}")
    return np.array([u == "logistic" for u in names])[:, None, None]


def _per_lane(value, n_lanes: int, name: str) -> np.ndarray:
    """A scalar or one value per lane, as a (n_lanes, 1, 1) array for broadcasting."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        value = np.full(n_lanes, float(value))
    if value.shape != (n_lanes,):
        raise ValueError(f"{name} must be a number or one value per lane ({n_lanes}), "
                         f"got shape {value.shape}")
    return value[:, None, None]


def _mask(active, n_lanes: int, size: int, name: str) -> np.ndarray:
    """Per-lane 0/1 mask of shape (n_lanes, 1, size): lane l uses its first active[l] units."""
    if active is None:
        return np.ones((n_lanes, 1, size))
    active = np.broadcast_to(np.asarray(active, dtype=int), (n_lanes,))
    if (active < 1).any() or (active > size).any():
        raise ValueError(f"{name}: each lane needs between 1 and {size} units, got {active}")
    return (np.arange(size)[None, None, :] < active[:, None, None]).astype(float)


def _distinct_patterns(x, targets, lengths):
    """Per lane, its distinct (input, target) patterns among the first ``lengths`` and how
    often each occurs, padded to one shape: (check_x, check_targets, counts)."""
    per_lane = []
    for lane, n in enumerate(lengths):
        rows = np.ascontiguousarray(np.concatenate([x[lane, :n], targets[lane, :n]], axis=1))
        # each row's bytes as one opaque item: a 1-D sort, several times faster than
        # ``np.unique(rows, axis=0)``; the distinct rows come in another order, which the
        # miss count (a sum of whole counts) does not depend on
        items = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
        _, first, counts = np.unique(items, return_index=True, return_counts=True)
        per_lane.append((rows[first], counts))
    width = max(len(c) for _, c in per_lane)
    check_x = np.zeros((len(lengths), width, x.shape[2]))
    check_targets = np.zeros((len(lengths), width, targets.shape[2]))
    counts = np.zeros((len(lengths), width), dtype=np.int64)
    for lane, (unique, c) in enumerate(per_lane):
        check_x[lane, :len(c)] = unique[:, :x.shape[2]]
        check_targets[lane, :len(c)] = unique[:, x.shape[2]:]
        counts[lane, :len(c)] = c
    return check_x, check_targets, counts


class BackpropNetwork:
    """``n_lanes`` independent sigmoid networks, trained by backprop with momentum.

    Parameters
    ----------
    n_inputs, hidden, n_outputs:
        Layer sizes. ``hidden`` is a tuple, one entry per hidden layer: ``(5,)`` is the
        report's final network, ``(5, 5)`` its two-hidden-layer alternative.
    n_lanes:
        How many independent networks to hold.
    rng:
        Draws the initial weights.
    eta, momentum:
        The report's ETA and MOM; a number, or one value per lane.
    linear_outputs:
        Output units are linear instead of sigmoid (representation 1 of §4.1); a bool or
        one per lane.
    units:
        The sigmoid units' function, "tanh" (the default) or "logistic"; one, or one per
        lane.
    init_range:
        Initial weights and biases are uniform in [-init_range, init_range] (default
        ``INIT_RANGE``, 0.5).
    active_inputs, active_hidden, active_outputs:
        Per-lane unit counts for lanes smaller than the arrays (see the module text);
        ``active_hidden`` has one entry per hidden layer. ``None``: every unit is used.
    """

    def __init__(self, n_inputs: int, hidden: tuple[int, ...], n_outputs: int, n_lanes: int,
                 rng: np.random.Generator, eta=0.05, momentum=0.5, linear_outputs=False,
                 active_inputs=None, active_hidden=None, active_outputs=None, units="tanh",
                 init_range: float = INIT_RANGE):
        hidden = tuple(int(h) for h in np.atleast_1d(hidden))
        if n_inputs < 1 or n_outputs < 1 or not hidden or min(hidden) < 1 or n_lanes < 1:
            raise ValueError(f"every layer and the lane count need at least one unit, got "
                             f"inputs={n_inputs}, hidden={hidden}, outputs={n_outputs}, "
                             f"lanes={n_lanes}")
        self.sizes = (int(n_inputs), *hidden, int(n_outputs))
        self.n_lanes = int(n_lanes)
        self.eta = _per_lane(eta, n_lanes, "eta")
        self.momentum = _per_lane(momentum, n_lanes, "momentum")
        if (self.eta < 0).any() or (self.momentum < 0).any() or (self.momentum >= 1).any():
            raise ValueError("ETA must be >= 0 and MOM in [0, 1)")
        self.linear_outputs = _per_lane(linear_outputs, n_lanes, "linear_outputs") > 0
        self.logistic = _units_per_lane(units, n_lanes)
        init_range = float(init_range)
        if not (np.isfinite(init_range) and init_range > 0):
            raise ValueError(f"init_range must be a number > 0, got {init_range}")
        self.init_range = init_range
        active_hidden = [None] * len(hidden) if active_hidden is None else list(active_hidden)
        if len(active_hidden) != len(hidden):
            raise ValueError("active_hidden needs one entry per hidden layer")
        self.masks = [_mask(a, n_lanes, size, name) for a, size, name in zip(
            [active_inputs, *active_hidden, active_outputs], self.sizes,
            ["inputs", *(f"hidden layer {k + 1}" for k in range(len(hidden))), "outputs"])]
        # W[k] connects layer k to layer k + 1: shape (lanes, fan_in, fan_out)
        self.weights, self.biases = [], []
        for k, (fan_in, fan_out) in enumerate(zip(self.sizes[:-1], self.sizes[1:])):
            connected = self.masks[k].transpose(0, 2, 1) * self.masks[k + 1]
            w = rng.uniform(-init_range, init_range, (n_lanes, fan_in, fan_out)) * connected
            b = rng.uniform(-init_range, init_range, (n_lanes, 1, fan_out)) * self.masks[k + 1]
            self.weights.append(w)
            self.biases.append(b)
        # the previous pattern's weight changes, for the momentum term
        self.weight_steps = [np.zeros_like(w) for w in self.weights]
        self.bias_steps = [np.zeros_like(b) for b in self.biases]

    @property
    def n_layers(self) -> int:
        """Layers of weights: hidden layers + 1."""
        return len(self.weights)

    def _squash(self, z: np.ndarray) -> np.ndarray:
        """Each lane's sigmoid: tanh, or the logistic sigmoid on the lanes marked so."""
        if not self.logistic.any():
            return np.tanh(z)
        return np.where(self.logistic, _logistic(z), np.tanh(z))

    def _slope(self, a: np.ndarray) -> np.ndarray:
        """Each lane's f'(z) from its activation: 1 - a^2 (tanh) or a (1 - a) (logistic)."""
        if not self.logistic.any():
            return 1.0 - a ** 2
        return np.where(self.logistic, a * (1.0 - a), 1.0 - a ** 2)

    def reset_momentum(self) -> None:
        """Forget the previous changes: the next step's momentum term is 0 (every lane)."""
        for steps in (self.weight_steps, self.bias_steps):
            for arr in steps:
                arr[...] = 0.0

    # -- recall ---------------------------------------------------------------------
    def forward(self, x: np.ndarray) -> list[np.ndarray]:
        """Activations of every layer for inputs ``x`` of shape (lanes, patterns, inputs).

        Returns ``[a_0, a_1, ..., a_K]``; ``a_K`` is the output, (lanes, patterns, outputs).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 3 or x.shape[0] != self.n_lanes or x.shape[2] != self.sizes[0]:
            raise ValueError(f"inputs must have shape (lanes={self.n_lanes}, patterns, "
                             f"inputs={self.sizes[0]}), got {x.shape}")
        activations = [x * self.masks[0]]
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            z = activations[-1] @ w + b
            if k == self.n_layers - 1:
                a = np.where(self.linear_outputs, z, self._squash(z))
            else:
                a = self._squash(z)
            activations.append(a * self.masks[k + 1])  # switched-off units stay 0
        return activations

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The network's outputs for inputs of shape (lanes, patterns, inputs)."""
        return self.forward(x)[-1]

    # -- learning -------------------------------------------------------------------
    def train_sequence(self, x: np.ndarray, targets: np.ndarray, active=None) -> np.ndarray:
        """Every lane's patterns, one backpropagation step each, in order (the compiled
        kernel ``backprop_kernel.train_sequence``, or ``backprop_two_layers``' for one
        hidden layer: the maths of ``train_pattern_numpy``);
        returns E per lane and pattern (0 where skipped).

        ``x`` has shape (lanes, patterns, inputs), ``targets`` (lanes, patterns, outputs);
        ``active`` (lanes, patterns) bool, optional: a pattern marked False is skipped,
        weights and momentum untouched (a lane whose training set is used up).
        """
        x, targets = self._checked(x, targets)
        active = (np.ones(x.shape[:2], dtype=bool) if active is None
                  else np.ascontiguousarray(np.broadcast_to(active, x.shape[:2]), dtype=bool))
        errors = np.zeros(x.shape[:2])
        self._training_kernel().train_sequence(*self._kernel_arrays(), x, targets, active,
                                               errors, self._logistic_lanes())
        return errors

    def train_lanes(self, lanes, x: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """One backprop step per listed lane (distinct lanes): lane ``lanes[i]`` learns
        pattern ``x[i]`` (inputs,) with target ``targets[i]`` (outputs,); the other lanes
        are untouched. Returns each listed lane's E. The same maths as ``train_pattern``
        with those lanes learning, without copying lanes out and back."""
        lanes = np.ascontiguousarray(lanes, dtype=np.int64)
        x = np.ascontiguousarray(x, dtype=float).reshape(len(lanes), 1, -1)
        targets = np.ascontiguousarray(targets, dtype=float).reshape(len(lanes), 1, -1)
        if x.shape[2] != self.sizes[0] or targets.shape[2] != self.sizes[-1]:
            raise ValueError(f"need one pattern of {self.sizes[0]} inputs and {self.sizes[-1]} "
                             f"targets per listed lane, got {x.shape[1:]}, {targets.shape[1:]}")
        errors = np.zeros((len(lanes), 1))
        self._training_kernel().train_lanes(*self._kernel_arrays(), lanes, x, targets,
                                            errors, self._logistic_lanes())
        return errors[:, 0]

    def outputs_of(self, lanes, x: np.ndarray) -> np.ndarray:
        """The outputs of the listed lanes' networks, ``x`` (len(lanes), patterns, inputs):
        what ``self.select(lanes)(x)`` gives, computed in place (compiled)."""
        lanes = np.ascontiguousarray(lanes, dtype=np.int64)
        x = np.ascontiguousarray(x, dtype=float)
        if x.ndim != 3 or x.shape[0] != len(lanes) or x.shape[2] != self.sizes[0]:
            raise ValueError(f"inputs must have shape (lanes={len(lanes)}, patterns, "
                             f"inputs={self.sizes[0]}), got {x.shape}")
        out = np.empty((len(lanes), x.shape[1], self.sizes[-1]))
        weights, biases, _, _, masks, _, _, linear = self._kernel_arrays()
        backprop_kernel.forward_lanes(weights, biases, masks, linear, lanes, x, out,
                                      self._logistic_lanes())
        return out

    def train_until(self, x: np.ndarray, targets: np.ndarray, lengths, *, max_cycles: int,
                    criterion: float, patience: int | None = None, min_gain: float = 0.0):
        """§4's cyclic training, compiled (``backprop_kernel.train_until``; for one hidden
        layer ``backprop_two_layers``', the same numbers): lane ``l``'s
        first ``lengths[l]`` patterns, shown in order cycle after cycle, until its training
        miss (a pattern is a miss when any output is on the wrong side of the unit's
        midpoint: 0 for tanh, the report's rounding to plus or minus 1; 0.5 for logistic
        units) is at most ``criterion``, or it has not fallen by ``min_gain`` in
        ``patience`` cycles, or ``max_cycles`` cycles have been shown.

        For networks whose targets are binary (representations 2-4): -1 or +1 on tanh
        lanes, in [0, 1] and off 0.5 on logistic lanes. Returns
        ``(cycles, stopped)`` per lane; ``stopped`` holds ``backprop_kernel.CRITERION``,
        ``PLATEAU`` or ``CAP`` (lanes with no patterns: 0 cycles, ``CAP``).
        """
        x, targets = self._checked(x, targets)
        lengths = np.ascontiguousarray(lengths, dtype=np.int64)
        if lengths.shape != (self.n_lanes,) or (lengths < 0).any() or (lengths > x.shape[1]).any():
            raise ValueError(f"lengths must be one count per lane, each in 0..{x.shape[1]}, got {lengths}")
        if max_cycles < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        active = np.arange(x.shape[1])[None, :] < lengths[:, None]
        logistic = np.broadcast_to(self.logistic[:, :, 0], active.shape)
        if not np.isin(targets[active & ~logistic], (-1.0, 1.0)).all():
            raise ValueError("train_until rounds tanh outputs to plus or minus 1: their "
                             "targets must be -1 or +1")
        t_logistic = targets[active & logistic]
        if ((t_logistic < 0) | (t_logistic > 1) | (t_logistic == 0.5)).any():
            raise ValueError("train_until rounds logistic outputs at 0.5: their targets must "
                             "lie in [0, 1], off 0.5")
        check_x, check_targets, check_counts = _distinct_patterns(x, targets, lengths)
        cycles = np.zeros(self.n_lanes, dtype=np.int64)
        stopped = np.full(self.n_lanes, backprop_kernel.CAP, dtype=np.int64)
        self._training_kernel().train_until(
            *self._kernel_arrays(), x, targets, active, check_x, check_targets, check_counts,
            int(max_cycles), float(criterion), int(patience or 0), float(min_gain), cycles,
            stopped, self._logistic_lanes())
        return cycles, stopped

    def _checked(self, x, targets):
        x = np.ascontiguousarray(x, dtype=float)
        targets = np.ascontiguousarray(targets, dtype=float)
        if x.ndim != 3 or x.shape[0] != self.n_lanes or x.shape[2] != self.sizes[0]:
            raise ValueError(f"inputs must have shape (lanes={self.n_lanes}, patterns, "
                             f"inputs={self.sizes[0]}), got {x.shape}")
        if targets.shape != x.shape[:2] + (self.sizes[-1],):
            raise ValueError(f"targets must have shape {x.shape[:2] + (self.sizes[-1],)}, "
                             f"got {targets.shape}")
        return x, targets

    def _kernel_arrays(self):
        """The arrays the compiled kernels read and write in place (contiguous float64),
        built once and reused while the network holds the same arrays (a Dyna step calls
        the kernels a few times, and building the tuple cost more than the maths)."""
        cached = self.__dict__.get("_kernel_cache")
        learned = self.weights + self.biases + self.weight_steps + self.bias_steps
        # the same arrays as when cached: compared by id, which is safe because the cache
        # holds those arrays (no new array can take the id of one still alive)
        if cached is not None and cached[1] == list(map(id, learned)):
            return cached[0]
        for name in ("weights", "biases", "weight_steps", "bias_steps"):
            arrays = getattr(self, name)
            for k, arr in enumerate(arrays):
                if not (arr.flags.c_contiguous and arr.dtype == np.float64):
                    arrays[k] = np.ascontiguousarray(arr, dtype=np.float64)
        arrays = (tuple(self.weights), tuple(self.biases), tuple(self.weight_steps),
                  tuple(self.bias_steps), tuple(np.ascontiguousarray(m) for m in self.masks),
                  np.ascontiguousarray(self.eta[:, 0, 0]),
                  np.ascontiguousarray(self.momentum[:, 0, 0]),
                  np.ascontiguousarray(self.linear_outputs[:, 0, 0]))
        learned = self.weights + self.biases + self.weight_steps + self.bias_steps
        self._kernel_cache = (arrays, list(map(id, learned)), learned)
        return arrays

    def _training_kernel(self):
        """The compiled training loops for this network: ``backprop_two_layers`` (written
        out for one hidden layer, the same numbers bit for bit, faster) or the generic
        ``backprop_kernel`` for deeper networks."""
        return backprop_two_layers if self.n_layers == 2 else backprop_kernel

    def _logistic_lanes(self) -> np.ndarray:
        """(lanes,) bool, contiguous: which lanes' sigmoid units are logistic (kernels')."""
        cached = self.__dict__.get("_logistic_cache")
        if cached is None or cached[0] is not self.logistic:
            cached = (self.logistic, np.ascontiguousarray(self.logistic[:, 0, 0]))
            self._logistic_cache = cached
        return cached[1]

    def train_pattern(self, x: np.ndarray, target: np.ndarray, learning=None) -> np.ndarray:
        """One backpropagation step on one pattern per lane; returns each lane's error E
        (0 for a lane left untouched).

        ``x`` has shape (lanes, inputs), ``target`` (lanes, outputs). ``learning`` (a bool
        per lane, optional) leaves the lanes marked False untouched, weights and momentum
        alike, for lanes whose training set is already used up.
        """
        x = np.asarray(x, dtype=float)[:, None, :]
        target = np.asarray(target, dtype=float)[:, None, :]
        active = None if learning is None else np.asarray(learning, dtype=bool)[:, None]
        return self.train_sequence(x, target, active)[:, 0]

    def train_pattern_numpy(self, x: np.ndarray, target: np.ndarray, learning=None) -> np.ndarray:
        """``train_pattern`` in numpy, line by line the maths of the module text: the
        readable reference the compiled kernel is tested against (for the report's tiny
        networks the kernel is about 3x faster per call, and a whole cycle in one kernel
        call about 15x: 10 lanes of the 3-5-2 network, 1000 patterns, measured once)."""
        # forward pass, one pattern per lane: a[k] has shape (lanes, 1, units of layer k)
        a = self.forward(np.asarray(x, dtype=float)[:, None, :])
        output = a[-1]
        error = (output - np.asarray(target, dtype=float)[:, None, :]) * self.masks[-1]
        # delta of the output layer, dE/dz_K: f'(z) = 1 - a^2 on tanh units (a (1 - a) on
        # logistic ones), 1 on linear ones
        delta = error * np.where(self.linear_outputs, 1.0, self._slope(output))
        if learning is not None:
            learning = np.asarray(learning, dtype=bool)[:, None, None]
        for k in range(self.n_layers - 1, -1, -1):
            grad_w = a[k].transpose(0, 2, 1) @ delta  # dE/dW_k, (lanes, fan_in, fan_out)
            grad_b = delta
            if k > 0:  # back-propagate through the weights as they were for this pattern
                delta = (delta @ self.weights[k].transpose(0, 2, 1)) * self._slope(a[k])
            # momentum: this pattern's change = -ETA * gradient + MOM * the previous change
            step_w = self.momentum * self.weight_steps[k] - self.eta * grad_w
            step_b = self.momentum * self.bias_steps[k] - self.eta * grad_b
            if learning is not None:  # frozen lanes keep their weights and their momentum
                step_w = np.where(learning, step_w, 0.0)
                step_b = np.where(learning, step_b, 0.0)
                self.weight_steps[k] = np.where(learning, step_w, self.weight_steps[k])
                self.bias_steps[k] = np.where(learning, step_b, self.bias_steps[k])
            else:
                self.weight_steps[k], self.bias_steps[k] = step_w, step_b
            self.weights[k] += step_w
            self.biases[k] += step_b
        return 0.5 * (error[:, 0, :] ** 2).sum(axis=1)

    def train_cycle(self, x: np.ndarray, targets: np.ndarray) -> None:
        """One training cycle: every pattern once, in order, one backprop step each.

        ``x`` has shape (lanes, patterns, inputs), ``targets`` (lanes, patterns, outputs).
        """
        self.train_sequence(x, targets)

    # -- inspection -----------------------------------------------------------------
    def weight_norm(self) -> np.ndarray:
        """Root mean square of each lane's connected weights (biases excluded)."""
        total = np.zeros(self.n_lanes)
        count = np.zeros(self.n_lanes)
        for k, w in enumerate(self.weights):
            connected = self.masks[k].transpose(0, 2, 1) * self.masks[k + 1]
            total += (w ** 2).sum(axis=(1, 2))
            count += connected.sum(axis=(1, 2))
        return np.sqrt(total / count)

    # -- a few lanes at a time, and saved state ----------------------------------------
    _PER_LANE = ("eta", "momentum", "linear_outputs", "logistic")
    _PER_LAYER = ("masks", "weights", "biases", "weight_steps", "bias_steps")

    def select(self, lanes) -> "BackpropNetwork":
        """A copy holding only the networks of ``lanes``, for training a few lanes
        without paying for all of them; ``assign`` writes it back."""
        lanes = np.asarray(lanes, dtype=np.intp)
        sub = object.__new__(BackpropNetwork)
        sub.sizes, sub.n_lanes, sub.init_range = self.sizes, len(lanes), self.init_range
        for name in self._PER_LANE:
            setattr(sub, name, getattr(self, name)[lanes])
        for name in self._PER_LAYER:
            setattr(sub, name, [a[lanes] for a in getattr(self, name)])
        return sub

    def assign(self, lanes, sub: "BackpropNetwork") -> None:
        """Write back the weights (and momentum) a ``select``-ed copy has learned."""
        lanes = np.asarray(lanes, dtype=np.intp)
        for name in ("weights", "biases", "weight_steps", "bias_steps"):
            for mine, theirs in zip(getattr(self, name), getattr(sub, name)):
                mine[lanes] = theirs

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything that learning changes, for a checkpoint."""
        return {f"{name}_{k}": a.copy() for name in ("weights", "biases", "weight_steps", "bias_steps")
                for k, a in enumerate(getattr(self, name))}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        for name in ("weights", "biases", "weight_steps", "bias_steps"):
            arrays = getattr(self, name)
            for k in range(len(arrays)):
                saved = np.asarray(state[f"{name}_{k}"])
                if saved.shape != arrays[k].shape:
                    raise ValueError(f"saved {name}_{k} has shape {saved.shape}, this network "
                                     f"{arrays[k].shape}: not the same network")
                arrays[k] = saved.astype(float).copy()
