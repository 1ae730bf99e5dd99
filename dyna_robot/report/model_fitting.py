"""Fitting the neural world model to random-walk samples: the experiment of report §4.2.

"A routine initially generates a random state. The robot, then randomly wanders around
the world generating a specified number of samples. ... The test set was generated in
exactly the same fashion. ... The number of test samples was always 500." (§4.2)

``fit_networks`` runs that protocol for several network settings and seeds at once: each
(setting, seed) pair is one lane of a ``BackpropNetwork``; all settings of one seed see
the same training and test walks, so settings are compared on identical data. After
every training cycle (one pass over the training set, pattern by pattern, in the order
the walk produced them) it records the four quantities of Figs. 4.2-4.9:

* ``train_err``, ``test_err``: squared error, the mean over samples of the sum over output
  units of (output - target)^2 (DEVIATION: the report does not define its normalisation);
* ``train_miss``, ``test_miss``: the share of samples with an output wrong after rounding
  (to plus or minus 1 for binary units, §4.2);

and, to test the report's explanation of rising test error ("the value of the weights
becomes so large that saturation begins to hinder generalization"), the root-mean-square
weight and the share of saturated hidden units (|activation| > 0.95) over every
state-action pair of the maze.

Errors are computed exactly but cheaply: the maze has only (free states) x 4 distinct
(state, action) pairs, so the network is evaluated once on each and every sample set is
a count of how often it holds each pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .encodings import Representation
from .mlp import INIT_RANGE, BackpropNetwork
from ..worlds.grid import GridWorld

# a tanh unit with |activation| above this has slope below 0.1 of its largest (a logistic
# unit: |2 a - 1| above it, the same share of its largest slope)
SATURATED = 0.95
N_TEST = 500  # report §4.2: "The number of test samples was always 500."
MEASURES = ("train_err", "test_err", "train_miss", "test_miss", "weight_rms", "saturation")


@dataclass(frozen=True)
class NetworkSetting:
    """One network of §4.2; the defaults are the report's final design."""

    representation: int = 4  # §4.1 numbering; 4 = three analog inputs, two binary outputs
    hidden: tuple[int, ...] = (5,)  # units per hidden layer
    eta: float = 0.05  # step size ETA
    momentum: float = 0.5  # momentum gain MOM
    samples: int = 100  # SAMPLES, the length of the training walk
    label: str = ""
    # P of the world the training walk is taken in (§4.3's random world: the chosen
    # action happens with probability P). 1: the report's §4.2 protocol. Below 1 the
    # training targets are noisy ("insensitive to noisy data", §4); the test set always
    # comes from, and is scored against, the deterministic world: the true model.
    sample_p: float = 1.0
    # what the report leaves open (``encodings``, ``mlp``); the defaults are the package's
    units: str = "tanh"  # tanh with -1/+1 targets, or "logistic" (0/1), "logistic_0.1_0.9"
    input_scale: str = "unit"  # analog inputs in [0, 1], or "bipolar" [-1, 1], "raw"
    init_range: float = INIT_RANGE  # initial weights uniform in +-init_range

    def __post_init__(self):
        # validates the number and the codings
        Representation(self.representation, units=self.units, input_scale=self.input_scale)
        if not self.init_range > 0:
            raise ValueError(f"init_range must be > 0, got {self.init_range}")
        if self.samples < 1:
            raise ValueError(f"SAMPLES must be >= 1, got {self.samples}")
        if not 0.0 < self.sample_p <= 1.0:
            raise ValueError(f"sample_p must be in (0, 1], got {self.sample_p}")


@dataclass
class ErrorCurves:
    """Per-cycle measurements, each an array (settings, seeds, cycles + 1); entry 0 of
    the last axis is before training."""

    settings: list[NetworkSetting]
    train_err: np.ndarray
    test_err: np.ndarray
    train_miss: np.ndarray
    test_miss: np.ndarray
    weight_rms: np.ndarray
    saturation: np.ndarray
    # reference models' test miss, (settings, seeds): "the robot always moves and never
    # reaches G", and a lookup table of the training samples that answers like that
    # reference for pairs it has not seen
    always_moves_miss: np.ndarray
    lookup_table_miss: np.ndarray
    # the training error of the best constant output (the training targets' mean), per
    # (setting, seed): a network above it has learned nothing about the inputs
    constant_train_err: np.ndarray
    measures = MEASURES

    @property
    def n_cycles(self) -> int:
        return self.train_err.shape[2] - 1

    def mean(self, measure: str) -> np.ndarray:
        """The curve averaged over seeds: (settings, cycles + 1)."""
        return getattr(self, measure).mean(axis=1)

    def median(self, measure: str) -> np.ndarray:
        """The median curve over seeds, (settings, cycles + 1): what the verdicts use, so
        that one diverging network does not decide a claim."""
        return np.median(getattr(self, measure), axis=1)

    def series(self) -> dict:
        """What the experiment JSON keeps: for each setting and measure, the mean, median
        and 25-75% range over seeds at ``summary_cycles`` (every early cycle, then spaced
        logarithmically), and every seed's value after the last cycle."""
        cycles = summary_cycles(self.n_cycles)
        out = {"cycles": cycles}
        for i, s in enumerate(self.settings):
            entry = {}
            for m in self.measures:
                values = getattr(self, m)[i]
                lo, hi = np.percentile(values[:, cycles], [25, 75], axis=0)
                entry[m] = {"mean": values[:, cycles].mean(axis=0),
                            "median": np.median(values[:, cycles], axis=0), "p25": lo, "p75": hi,
                            "final": values[:, -1]}
            entry["reference test miss"] = {"always moves": self.always_moves_miss[i],
                                            "lookup table": self.lookup_table_miss[i]}
            entry["reference train err"] = {"best constant output": self.constant_train_err[i]}
            out[s.label or str(i)] = entry
        return out


def summary_cycles(n_cycles: int, n_points: int = 60) -> np.ndarray:
    """Cycles 0-20, then about ``n_points`` more spaced logarithmically up to the last."""
    early = np.arange(min(20, n_cycles) + 1)
    late = np.geomspace(20, n_cycles, n_points) if n_cycles > 20 else []
    return np.unique(np.concatenate([early, np.rint(late)]).astype(int))


def state_action_pairs(world: GridWorld) -> tuple[np.ndarray, np.ndarray]:
    """Every (state, action) the robot can try: the non-goal free states times 4 actions."""
    states = np.repeat(world.nonterminal_states, world.n_actions)
    actions = np.tile(np.arange(world.n_actions), len(world.nonterminal_states))
    return states, actions


def random_walk_samples(world: GridWorld, n_samples: int, n_walks: int,
                        rng: np.random.Generator, applied: bool = False):
    """States and actions of ``n_walks`` random walks of ``n_samples`` steps (§4.2).

    Each walk starts at a random state and takes uniformly random actions; the samples are
    the (state, action) pairs it tries, in order, shape (n_walks, n_samples) each. With
    ``applied``, also the actions the world really applied (they differ where P < 1; the
    sample's outcome is the applied action's).
    DEVIATION (the report is silent): a walk that enters G goes on from a new random
    state, so no sample starts in G, where the robot never acts.
    """
    starts = world.nonterminal_states
    state = rng.choice(starts, size=n_walks)
    states = np.empty((n_walks, n_samples), dtype=np.intp)
    actions = rng.integers(0, world.n_actions, size=(n_walks, n_samples))
    done = np.empty_like(actions)
    for i in range(n_samples):
        states[:, i] = state
        done[:, i] = world.applied_actions(actions[:, i], rng)
        state = world.next_state[state, done[:, i]]
        state = np.where(state == world.goal_state, rng.choice(starts, size=n_walks), state)
    return (states, actions, done) if applied else (states, actions)


def _pair_index(world: GridWorld, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Index into ``state_action_pairs(world)`` of each (state, action)."""
    lookup = np.full(world.n_states, -1)
    lookup[world.nonterminal_states] = np.arange(len(world.nonterminal_states))
    return lookup[states] * world.n_actions + actions


def representation_of(setting: NetworkSetting, world: GridWorld) -> Representation:
    """The setting's representation for ``world``'s maze and rewards."""
    return Representation(setting.representation, *world.maze.shape, goal_reward=world.goal_reward,
                          bump_reward=world.bump_reward, units=setting.units,
                          input_scale=setting.input_scale)


def encoded_pairs(world: GridWorld, rep: Representation) -> tuple[np.ndarray, np.ndarray]:
    """Network inputs and targets of every (state, action) pair, in the deterministic
    world the samples come from."""
    states, actions = state_action_pairs(world)
    next_states = world.next_state[states, actions]
    rewards = world.reward[states, actions]
    n_cols = world.maze.shape[1]
    y, x = np.divmod(states, n_cols)
    y2, x2 = np.divmod(next_states, n_cols)
    return rep.encode_inputs(x, y, actions), rep.encode_targets(x, y, actions, rewards, x2, y2)


def fit_networks(settings: list[NetworkSetting], n_seeds: int, n_cycles: int,
                 rng: np.random.Generator, world: GridWorld | None = None,
                 n_test: int = N_TEST, progress=None) -> ErrorCurves:
    """Train every setting on ``n_seeds`` random-walk training sets for ``n_cycles``
    cycles and record the error curves (see the module text)."""
    if not settings:
        raise ValueError("give at least one NetworkSetting")
    if n_seeds < 1 or n_cycles < 1:
        raise ValueError(f"n_seeds and n_cycles must be >= 1, got {n_seeds}, {n_cycles}")
    # report §4.1: a negative reward for moving into an obstacle or a wall
    world = world if world is not None else GridWorld(bump_reward=-1.0)
    if world.p != 1.0:
        raise ValueError("the §4.2 protocol scores against the deterministic world's outcomes; "
                         f"give a world with P = 1 (got P = {world.p})")
    n_pairs = len(state_action_pairs(world)[0])
    max_samples = max(s.samples for s in settings)
    # one training walk (the longest any setting needs) and one test walk per seed;
    # a setting with SAMPLES = n trains on the first n samples of its seed's walk
    train_states, train_actions = random_walk_samples(world, max_samples, n_seeds, rng)
    test_states, test_actions = random_walk_samples(world, n_test, n_seeds, rng)
    train_pairs = _pair_index(world, train_states, train_actions)
    # noisy training walks, one per seed and P below 1 (drawn after the clean walks, so a
    # clean-only experiment draws what it always drew): the pair tried gives the inputs,
    # the pair applied the outcome, hence the target
    walks = {1.0: (train_pairs, train_pairs)}
    for p in sorted({s.sample_p for s in settings} - {1.0}, reverse=True):
        noisy = GridWorld(world.maze, p=p, goal_reward=world.goal_reward,
                          bump_reward=world.bump_reward)
        states, actions, done = random_walk_samples(noisy, max_samples, n_seeds, rng, applied=True)
        walks[p] = (_pair_index(world, states, actions), _pair_index(world, states, done))
    test_counts = np.stack([np.bincount(p, minlength=n_pairs) for p in
                            _pair_index(world, test_states, test_actions)]) / n_test

    # the reference models: an outcome other than "moved, no goal" is what they can miss
    pair_states, pair_actions = state_action_pairs(world)
    unusual = world.bumps[pair_states, pair_actions] | (
        world.next_state[pair_states, pair_actions] == world.goal_state)
    always_moves = np.tile((test_counts * unusual).sum(axis=1), (len(settings), 1))
    # the outcome (next state, reward) of each pair, to tell when two pairs' outcomes differ
    outcome = np.stack([world.next_state[pair_states, pair_actions],
                        world.reward[pair_states, pair_actions]], axis=1)
    lookup_table = np.zeros((len(settings), n_seeds))
    for i, setting in enumerate(settings):
        tried, applied = walks[setting.sample_p]
        for seed in range(n_seeds):
            # a lookup table keeps the last outcome seen for each pair (§3): wrong where
            # that outcome was a slip's, or, unseen, where the true outcome is unusual
            last = np.full(n_pairs, -1)
            last[tried[seed, :setting.samples]] = applied[seed, :setting.samples]
            seen = last >= 0
            wrong = np.where(seen, (outcome[np.maximum(last, 0)] != outcome).any(axis=1),
                             unusual)
            lookup_table[i, seed] = (test_counts[seed] * wrong).sum()

    shape = (len(settings), n_seeds, n_cycles + 1)
    curves = {m: np.zeros(shape) for m in MEASURES}
    # settings with the same number of hidden layers (and initial weight range) share one
    # batch of lanes
    batches = sorted({(len(s.hidden), s.init_range) for s in settings})
    total_steps = n_cycles * len(batches)
    for d_i, batch in enumerate(batches):
        group = [i for i, s in enumerate(settings) if (len(s.hidden), s.init_range) == batch]
        _fit_group(world, [settings[i] for i in group], group, n_seeds, n_cycles, rng,
                   walks, test_counts, n_pairs, curves,
                   progress=None if progress is None else
                   (lambda done, _t, base=d_i * n_cycles: progress(base + done, total_steps)))
    constant = np.zeros((len(settings), n_seeds))
    for i, setting in enumerate(settings):
        _, targets = encoded_pairs(world, representation_of(setting, world))
        for seed in range(n_seeds):
            t = targets[walks[setting.sample_p][1][seed, :setting.samples]]
            constant[i, seed] = ((t - t.mean(axis=0)) ** 2).sum(axis=1).mean()
    return ErrorCurves(settings=list(settings), always_moves_miss=always_moves,
                       lookup_table_miss=lookup_table, constant_train_err=constant, **curves)


def _fit_group(world, settings, setting_rows, n_seeds, n_cycles, rng, walks, test_counts,
               n_pairs, curves, progress):
    """Settings with one depth and initial weight range as lanes of one network: lane =
    setting * n_seeds + seed.

    ``walks[P]`` = (pairs tried, pairs applied), each (seeds, samples). The train measures
    score the pairs tried against their true outcomes (for noisy walks, not the noisy
    targets the network saw)."""
    reps = [representation_of(s, world) for s in settings]
    encoded = [encoded_pairs(world, r) for r in reps]
    n_in = max(r.n_inputs for r in reps)
    n_out = max(r.n_outputs for r in reps)
    hidden = tuple(max(s.hidden[k] for s in settings) for k in range(len(settings[0].hidden)))
    per_lane = lambda values: np.repeat(np.asarray(values), n_seeds, axis=0)  # noqa: E731
    net = BackpropNetwork(
        n_in, hidden, n_out, len(settings) * n_seeds, rng,
        eta=per_lane([s.eta for s in settings]), momentum=per_lane([s.momentum for s in settings]),
        linear_outputs=per_lane([r.linear_outputs for r in reps]),
        active_inputs=per_lane([r.n_inputs for r in reps]),
        active_hidden=[per_lane([s.hidden[k] for s in settings]) for k in range(len(hidden))],
        active_outputs=per_lane([r.n_outputs for r in reps]),
        units=per_lane([r.unit_function for r in reps]), init_range=settings[0].init_range)
    # every pair's inputs and targets, padded to the batch's widths: (lanes, pairs, units)
    pair_x = np.zeros((net.n_lanes, n_pairs, n_in))
    pair_t = np.zeros((net.n_lanes, n_pairs, n_out))
    for i, (x, t) in enumerate(encoded):
        pair_x[i * n_seeds:(i + 1) * n_seeds, :, :x.shape[1]] = x
        pair_t[i * n_seeds:(i + 1) * n_seeds, :, :t.shape[1]] = t
    samples = per_lane([s.samples for s in settings])
    max_samples = samples.max()
    # (lanes, samples): the pairs each lane's walk tried, and those whose outcome it saw
    lane_pairs = np.concatenate([walks[s.sample_p][0][:, :max_samples] for s in settings])
    lane_outcomes = np.concatenate([walks[s.sample_p][1][:, :max_samples] for s in settings])
    lanes = np.arange(net.n_lanes)
    train_x = pair_x[lanes[:, None], lane_pairs]
    train_t = pair_t[lanes[:, None], lane_outcomes]
    train_counts = np.zeros((net.n_lanes, n_pairs))
    for lane in lanes:
        train_counts[lane] = np.bincount(lane_pairs[lane, :samples[lane]], minlength=n_pairs)
    train_counts /= samples[:, None]
    test_w = np.tile(test_counts, (len(settings), 1))
    uneven = (samples != max_samples).any()

    def record(cycle):
        a = net.forward(pair_x)
        out = a[-1]
        sq = ((out - pair_t) ** 2).sum(axis=2)  # padded units are 0 on both sides
        miss = np.zeros((net.n_lanes, n_pairs), dtype=bool)
        for i, r in enumerate(reps):
            block = slice(i * n_seeds, (i + 1) * n_seeds)
            rounded = r.round_outputs(out[block, :, :r.n_outputs])
            miss[block] = (rounded != pair_t[block, :, :r.n_outputs]).any(axis=2)
        hidden_a = np.concatenate([h.reshape(net.n_lanes, -1) for h in a[1:-1]], axis=1)
        if net.logistic.any():  # a logistic unit's distance from its midpoint, as tanh's
            on = np.concatenate([np.broadcast_to(m, h.shape).reshape(net.n_lanes, -1)
                                 for m, h in zip(net.masks[1:-1], a[1:-1])], axis=1) > 0
            hidden_a = np.where(net.logistic[:, :, 0] & on, 2.0 * hidden_a - 1.0, hidden_a)
        n_hidden = sum(m.sum(axis=(1, 2)) for m in net.masks[1:-1])
        values = {"train_err": (sq * train_counts).sum(1), "test_err": (sq * test_w).sum(1),
                  "train_miss": (miss * train_counts).sum(1), "test_miss": (miss * test_w).sum(1),
                  "weight_rms": net.weight_norm(),
                  "saturation": (np.abs(hidden_a) > SATURATED).sum(1) / (n_hidden * n_pairs)}
        for m, v in values.items():
            curves[m][setting_rows, :, cycle] = v.reshape(len(settings), n_seeds)

    record(0)
    for cycle in range(1, n_cycles + 1):
        # pattern by pattern (§4.2). DEVIATION (the report is silent): every cycle shows
        # the samples in the order the walk produced them, as read back from the file
        net.train_sequence(train_x[:, :max_samples], train_t[:, :max_samples],
                           active=(np.arange(max_samples)[None, :] < np.asarray(samples)[:, None])
                           if uneven else None)
        record(cycle)
        if progress is not None:
            progress(cycle, n_cycles)
