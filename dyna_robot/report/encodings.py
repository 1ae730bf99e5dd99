"""The four input/output representations of the neural world model (report §4.1).

Each representation turns (x, y, action) into network inputs, turns the true outcome
(x', y', reward) into network targets, and decodes network outputs back into an outcome.
x is the robot's column, y its row.

1. three analog inputs (x, y, action) -> three analog outputs (x', y', reward);
2. nine binary inputs (x, y, action in binary) -> nine binary outputs (x', y' in binary,
   a positive-reward unit, a negative-reward unit);
3. nine binary inputs -> two binary outputs (did the robot move; positive reward);
4. three analog inputs -> two binary outputs (the report's final choice, §4.2).

Representations 3 and 4 use the world being a finite automaton (§4.1): an action either
moves the robot one cell or leaves it in place, and a blocked move always carries the
negative reward, so "moved?" and "goal?" say everything.

DEVIATION (the report is silent on these): binary units are bipolar, -1 / +1, as the
report's "rounded to plus or minus 1" implies; bits are most significant first, 4 for x
(0-8), 3 for y (0-5), 2 for the action; analog inputs and outputs are scaled to [0, 1]
(x / (n_cols - 1), y / (n_rows - 1), action / 3) so no input dominates by its range.

Both are options, for measuring what the report leaves open (its representations stay
as §4.1 gives them: which units there are and what they mean):

* ``units``: how binary *targets* are coded for the sigmoid units that learn them, and
  where an output is rounded. "tanh": -1 / +1, rounded at 0 (the package's); "logistic":
  the logistic sigmoid's 0 / 1, rounded at 0.5; "logistic_0.1_0.9": 0.1 / 0.9 (the
  targets a 1990 backprop network most often used, reachable without infinite weights),
  rounded at 0.5. DEVIATION (the report is silent): binary *inputs* stay -1 / +1 under
  every unit function (an input is not a unit's output; one setting changes at a time).
* ``input_scale``: the analog inputs of representations 1 and 4. "unit": [0, 1] (the
  package's); "bipolar": [-1, 1]; "raw": the cell indices and the action number as they
  are (x 0-8, y 0-5, action 0-3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..worlds.grid import MOVES, N_ACTIONS


# the coding of binary targets per unit function: (value of a 0 bit, value of a 1 bit)
TARGET_CODES = {"tanh": (-1.0, 1.0), "logistic": (0.0, 1.0), "logistic_0.1_0.9": (0.1, 0.9)}
INPUT_SCALES = ("unit", "bipolar", "raw")


def _bits(values, n_bits: int, low: float = -1.0, high: float = 1.0) -> np.ndarray:
    """Binary code, most significant bit first, a 1 bit as ``high`` and a 0 bit as ``low``
    (bipolar by default): shape (n, n_bits)."""
    values = np.asarray(values, dtype=np.int64)
    shifts = np.arange(n_bits - 1, -1, -1)
    return np.where((values[:, None] >> shifts) & 1, high, low)


def _from_bits(units, midpoint: float = 0.0) -> np.ndarray:
    """Inverse of ``_bits``: each unit rounded at ``midpoint`` (an output above it is a 1
    bit; 0 for bipolar units)."""
    units = np.asarray(units)
    weights = 2 ** np.arange(units.shape[1] - 1, -1, -1)
    return ((units > midpoint) * weights).sum(axis=1)


@dataclass(frozen=True)
class Representation:
    """One of the four representations of §4.1, for an ``n_rows`` x ``n_cols`` grid."""

    number: int  # 1-4, the report's numbering
    n_rows: int = 6
    n_cols: int = 9
    goal_reward: float = 1.0
    bump_reward: float = -1.0
    units: str = "tanh"  # the coding of binary targets (``TARGET_CODES``)
    input_scale: str = "unit"  # the analog inputs' scale (``INPUT_SCALES``)

    def __post_init__(self):
        if self.number not in (1, 2, 3, 4):
            raise ValueError(f"the report has representations 1-4, got {self.number}")
        if self.units not in TARGET_CODES:
            raise ValueError(f"units must be one of {tuple(TARGET_CODES)}, got {self.units!r}")
        if self.input_scale not in INPUT_SCALES:
            raise ValueError(f"input_scale must be one of {INPUT_SCALES}, got {self.input_scale!r}")

    # -- the units ----------------------------------------------------------------------
    @property
    def unit_function(self) -> str:
        """The network's sigmoid (``mlp.UNIT_FUNCTIONS``): "tanh" or "logistic"."""
        return "tanh" if self.units == "tanh" else "logistic"

    @property
    def low(self) -> float:
        """A binary target's "no" (0 bit)."""
        return TARGET_CODES[self.units][0]

    @property
    def high(self) -> float:
        """A binary target's "yes" (1 bit)."""
        return TARGET_CODES[self.units][1]

    @property
    def midpoint(self) -> float:
        """Where a binary output is rounded: the unit's midpoint, 0 for tanh, 0.5 for the
        logistic sigmoid (also for 0.1 / 0.9 targets)."""
        return 0.0 if self.unit_function == "tanh" else 0.5

    # -- sizes --------------------------------------------------------------------------
    @property
    def binary_inputs(self) -> bool:
        return self.number in (2, 3)

    @property
    def linear_outputs(self) -> bool:
        """Only representation 1 has linear (analog) output units; the others sigmoid."""
        return self.number == 1

    @property
    def _x_bits(self) -> int:
        return max(1, int(np.ceil(np.log2(self.n_cols))))

    @property
    def _y_bits(self) -> int:
        return max(1, int(np.ceil(np.log2(self.n_rows))))

    @property
    def n_inputs(self) -> int:
        return self._x_bits + self._y_bits + 2 if self.binary_inputs else 3

    @property
    def n_outputs(self) -> int:
        return {1: 3, 2: self._x_bits + self._y_bits + 2, 3: 2, 4: 2}[self.number]

    # -- encoding -----------------------------------------------------------------------
    def encode_inputs(self, x, y, action) -> np.ndarray:
        x, y, action = (np.atleast_1d(np.asarray(v)) for v in (x, y, action))
        if self.binary_inputs:
            return np.hstack([_bits(x, self._x_bits), _bits(y, self._y_bits), _bits(action, 2)])
        if self.input_scale == "raw":
            return np.stack([x, y, action], axis=1).astype(float)
        unit = np.stack([x / (self.n_cols - 1), y / (self.n_rows - 1), action / (N_ACTIONS - 1)],
                        axis=1).astype(float)
        return unit if self.input_scale == "unit" else 2.0 * unit - 1.0

    def encode_targets(self, x, y, action, reward, next_x, next_y) -> np.ndarray:
        x, y, reward, next_x, next_y = (np.atleast_1d(np.asarray(v))
                                        for v in (x, y, reward, next_x, next_y))
        low, high = self.low, self.high
        positive = np.where(reward > 0, high, low)
        if self.number == 1:
            return np.stack([next_x / (self.n_cols - 1), next_y / (self.n_rows - 1),
                             reward.astype(float)], axis=1)
        if self.number == 2:
            negative = np.where(reward < 0, high, low)
            return np.hstack([_bits(next_x, self._x_bits, low, high),
                              _bits(next_y, self._y_bits, low, high),
                              positive[:, None], negative[:, None]])
        moved = np.where((next_x != x) | (next_y != y), high, low)
        return np.stack([moved, positive], axis=1)

    # -- decoding -----------------------------------------------------------------------
    def round_outputs(self, outputs) -> np.ndarray:
        """Each output unit rounded to the nearest value its target can take.

        Binary units round to plus or minus 1, as the report rounds for its "train miss"
        and "test miss" (§4.2); logistic units to their two targets, at 0.5. DEVIATION
        (the report defines rounding for binary units only): the analog units of
        representation 1 round to the nearest grid coordinate and the nearest of the three
        rewards. A pattern is a miss when any rounded output differs from its target.
        """
        outputs = np.asarray(outputs, dtype=float)
        if self.number != 1:
            return np.where(outputs > self.midpoint, self.high, self.low)
        rounded = np.empty_like(outputs)
        for j, n in ((0, self.n_cols), (1, self.n_rows)):
            rounded[..., j] = np.clip(np.rint(outputs[..., j] * (n - 1)), 0, n - 1) / (n - 1)
        levels = np.array([self.bump_reward, 0.0, self.goal_reward])
        rounded[..., 2] = levels[np.abs(outputs[..., 2, None] - levels).argmin(axis=-1)]
        return rounded

    def decode(self, x, y, action, outputs):
        """Network outputs -> (next_x, next_y, reward), each rounded to a legal value."""
        x, y, action = (np.atleast_1d(np.asarray(v)) for v in (x, y, action))
        outputs = np.atleast_2d(outputs)
        if self.number == 1:
            next_x = np.clip(np.rint(outputs[:, 0] * (self.n_cols - 1)), 0, self.n_cols - 1)
            next_y = np.clip(np.rint(outputs[:, 1] * (self.n_rows - 1)), 0, self.n_rows - 1)
            levels = np.array([self.bump_reward, 0.0, self.goal_reward])
            reward = levels[np.abs(outputs[:, 2:3] - levels[None, :]).argmin(axis=1)]
            return next_x.astype(int), next_y.astype(int), reward
        if self.number == 2:
            nb = self._x_bits
            mid = self.midpoint
            next_x = np.clip(_from_bits(outputs[:, :nb], mid), 0, self.n_cols - 1)
            next_y = np.clip(_from_bits(outputs[:, nb:nb + self._y_bits], mid), 0, self.n_rows - 1)
            reward = np.where(outputs[:, -2] > mid, self.goal_reward,
                              np.where(outputs[:, -1] > mid, self.bump_reward, 0.0))
            return next_x, next_y, reward
        moved = outputs[:, 0] > self.midpoint
        d_row, d_col = MOVES[action, 0], MOVES[action, 1]
        next_x = np.where(moved, np.clip(x + d_col, 0, self.n_cols - 1), x)
        next_y = np.where(moved, np.clip(y + d_row, 0, self.n_rows - 1), y)
        reward = np.where(~moved, self.bump_reward,
                          np.where(outputs[:, 1] > self.midpoint, self.goal_reward, 0.0))
        return next_x, next_y, reward
