"""A world model of stochastic binary units that learns the transition probabilities of
the random world: report §6's future work, built.

"Another approach may be to have a Markov process as the world. This would probably
require a net with stochastic units, and/or nets which would learn the transition
probabilities, such as a Boltzmann Machine, to model the world." (report §6)

The random world of §4.3 is such a Markov process: the world applies the chosen action
"with probability P" (``GridWorld.applied_actions``: otherwise one of the other three), so
(x, a) has up to four outcomes. The report's network (§4.1, representations 3 and 4)
returns one next state, so it cannot say how often each happens; this model can.

``BoltzmannWorldModel`` is a conditional restricted Boltzmann machine, one per lane
(DEVIATION: §6 names "a Boltzmann Machine" and no architecture; a restricted one, its
visible units conditioned on the question, is the smallest that models P(x' | x, a)):

* conditioned on the (x, a) code of §4.1 representation 3 (nine bipolar binary units:
  x, y and the action in binary, ``encodings.Representation(3)``);
* its visible units are the outcome: which of the five moves the robot made (UP, DOWN,
  RIGHT, LEFT, or none: one softmax group of five units, exactly one on) --
  representation 3's "moved?" widened to say which way, since in the random world a move
  can go any way; the reward of entering a cell is remembered beside it (a bump, no move,
  gives the negative reward, as in representations 3 and 4);
* its hidden units are stochastic binary units;
* it learns by the Boltzmann machine learning rule (clamped minus free correlations) from
  the stored real transitions after each trial (the §4 schedule: the trial's tuples are
  stored, the model trains, then planning), its phases in expectation by default, or by
  contrastive divergence (CD-k) as an option;
* a hypothetical experience draws its outcome by Gibbs sampling (``predict``): a sampled
  next state per question, so planning sees the outcomes in about the proportions the
  machine learned.

Energy, for condition u, visible v and hidden h (all per lane)::

    E(v, h | u) = -v.(b + u A) - h.(c + u B) - v W h

With five visible states the machine's distribution P(v | u) is also computed exactly,
from the free energy (``distribution``), for measuring it and for the expected phases of
learning; planning samples it with the stochastic units.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..loop_parts import WorldModel
from ..worlds.grid import MOVES
from .encodings import Representation
from .table_model import HypotheticalStarts

N_MOVES = 5  # the moves a transition can show: UP, DOWN, RIGHT, LEFT (MOVES' order), none
STAY = 4
N_VISIBLE = N_MOVES  # the move's softmax group: exactly one unit on
CONFIGS = np.eye(N_MOVES)  # the five visible states
LEARNING_RULES = ("exact", "cd")
ADAM_BETA2 = 0.999
START_RULES = ("any_state", "visited_state")


def _sigmoid(z):
    return 0.5 * (1.0 + np.tanh(0.5 * z))  # the logistic function, without overflow


def _softplus(z):
    return np.logaddexp(0.0, z)


def _positive_int(name: str, value, least: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _positive_float(name: str, value, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return v


class BoltzmannWorldModel(WorldModel):
    """A conditional restricted Boltzmann machine as the world model, one per lane.

    Parameters
    ----------
    world:
        The grid world: its shape fixes the (x, a) code, its rewards the decoded rewards.
        The machine is told nothing of the obstacles or of P.
    n_lanes, rng:
        Independent runs, and the generator of the initial weights and of the training's
        draws (``end_trial`` gets no generator from the loop: pass the run's own, as
        ``agents`` does, so every draw of a run is from it).
    hidden:
        Stochastic binary hidden units. DEVIATION (the report builds no Boltzmann
        machine; so for every setting here): 16. With 40 samples of every pair of the
        maze, 16 units came within 0.08 of the true P(x'|x,a) in 300 full-batch updates,
        about as close as 32, for half the cost.
    learning:
        "exact" (the default): the Boltzmann machine learning rule with both phases in
        expectation, full batch over the visited pairs; "cd": CD-k on minibatches (see
        ``train``). DEVIATION: with 40 samples of every pair, CD-1 (and CD-5) on
        minibatches of 32 stayed about 0.25 from the true P(x'|x,a) after 5000 updates
        (learning rates 0.02-1, 32-100 hidden units); the exact rule reached 0.08 in 300.
    cd_steps, batch_size:
        Of "cd" only: k of CD-k (1, Hinton's CD-1) and the transitions of a minibatch (32).
    gibbs_steps:
        Gibbs steps of each sampled outcome in planning. DEVIATION: 10, from the hidden
        units given the condition alone (no visible state yet); their samples are checked
        against the exact distribution (tests, and the experiment's evidence).
    learning_rate, momentum:
        Of the learning steps ("exact": Adam's step size and beta1; "cd": plain momentum).
        DEVIATION: 0.05 and 0.9 (the report's ETA 0.05 and MOM 0.5 are for backprop on
        squared error, one sample at a time, a different gradient). In the P = 0.8 world,
        0.05 brought the machine as close to the truth as the counting table after 6
        trials; 0.1 ended further.
    updates_per_trial:
        Learning steps after each trial, on all the stored transitions. DEVIATION: the
        report shows each sample once to its network; a machine that learns frequencies
        needs its stored outcomes again and again: 100 steps after each trial, the
        momentum kept from one trial's training to the next.
    init_std:
        Initial weights normal with this deviation, biases 0. DEVIATION: 0.3 (0.1 and 0.01,
        tried, learned more slowly).
    start:
        Where hypothetical experiences start: "any_state" (report §1 step 2, "a random
        state", as for the report's network), or "visited_state".
    """

    def __init__(self, world, n_lanes: int, rng: np.random.Generator, *, hidden: int = 16,
                 learning: str = "exact", cd_steps: int = 1, batch_size: int = 32,
                 gibbs_steps: int = 10, learning_rate: float = 0.05, momentum: float = 0.9,
                 updates_per_trial: int = 100, init_std: float = 0.3, start: str = "any_state"):
        self.n_lanes = _positive_int("n_lanes", n_lanes)
        self.hidden = _positive_int("hidden", hidden)
        self.cd_steps = _positive_int("cd_steps", cd_steps)
        self.gibbs_steps = _positive_int("gibbs_steps", gibbs_steps)
        self.updates_per_trial = _positive_int("updates_per_trial", updates_per_trial, least=0)
        self.batch_size = _positive_int("batch_size", batch_size)
        self.learning_rate = _positive_float("learning_rate", learning_rate)
        self.momentum = _positive_float("momentum", momentum, allow_zero=True)
        if self.momentum >= 1:
            raise ValueError(f"momentum must be below 1, got {momentum!r}")
        init_std = _positive_float("init_std", init_std, allow_zero=True)
        if learning not in LEARNING_RULES:
            raise ValueError(f"learning must be one of {LEARNING_RULES}, got {learning!r}")
        self.learning = learning
        if start not in START_RULES:
            raise ValueError(f"start must be one of {START_RULES}, got {start!r}")
        self.world, self.rng = world, rng
        self.n_actions = world.n_actions
        self.n_rows, self.n_cols = world.maze.shape
        self.goal_reward, self.bump_reward = float(world.goal_reward), float(world.bump_reward)
        self.rep = Representation(3, self.n_rows, self.n_cols)  # the binary (x, a) code of §4.1
        # the condition of every (state, action), encoded once: (n_states, n_actions, inputs)
        states = np.arange(world.n_states)
        y, x = np.divmod(np.repeat(states, self.n_actions), self.n_cols)
        a = np.tile(np.arange(self.n_actions), world.n_states)
        self._codes = self.rep.encode_inputs(x, y, a).reshape(world.n_states, self.n_actions, -1)
        n_in, L, H = self.rep.n_inputs, self.n_lanes, self.hidden
        self.params = {"W": rng.normal(0.0, init_std, (L, N_VISIBLE, H)),
                       "A": rng.normal(0.0, init_std, (L, n_in, N_VISIBLE)),
                       "B": rng.normal(0.0, init_std, (L, n_in, H)),
                       "b": np.zeros((L, N_VISIBLE)), "c": np.zeros((L, H))}
        self._velocity = {k: np.zeros_like(v) for k, v in self.params.items()}
        # the exact rule's step sizes: Adam's second moments and step count, per lane
        self._square = {k: np.zeros_like(v) for k, v in self.params.items()}
        self._steps = np.zeros(L)
        # the next state of each (state, move), a move off the grid leaving the robot in
        # place. DEVIATION: the code of the outcome names no cell outside the grid, so a
        # move the machine samples off it is read as "no move" (the report's decoding of
        # representations 3 and 4 clips to the grid the same way)
        rows, cols = np.divmod(states, self.n_cols)
        moves = np.vstack([MOVES, [0, 0]])
        r2, c2 = rows[:, None] + moves[None, :, 0], cols[:, None] + moves[None, :, 1]
        inside = (r2 >= 0) & (r2 < self.n_rows) & (c2 >= 0) & (c2 < self.n_cols)
        self._outcome = np.where(inside, r2 * self.n_cols + c2, states[:, None])
        # the move from each cell to each cell: -1 where no single move goes (STAY last, so
        # a cell's move to itself is STAY even where a move off the grid also stays)
        self._move_table = np.full((world.n_states, world.n_states), -1, dtype=np.intp)
        for k in range(N_MOVES):
            self._move_table[states, self._outcome[:, k]] = k
        self.starts = HypotheticalStarts(L, world.n_states, self.n_actions, start,
                                         world.nonterminal_states)
        # the stored real transitions (x, a, move), per lane, and the current trial's
        self._stored = [np.zeros((0, 3), dtype=np.intp) for _ in range(L)]
        self._steps_of_trial = []  # per real step: (lane, x, a, move, r, x') rows
        # how often each outcome (CONFIGS' order) followed each pair, per lane
        self.outcomes = np.zeros((L, world.n_states, self.n_actions, N_MOVES))
        # DEVIATION: the reward is no unit of the machine. A goal-reward unit, tried, came
        # on with probability 0.02 on the step into G after 6 trials (one such sample a
        # trial among hundreds), so planning never saw the goal; the world's reward depends
        # on the cell entered (G) or on not moving (a bump), so the model keeps the reward
        # last seen on entering each cell, and the machine models the transitions, as §6
        # asks ("nets which would learn the transition probabilities")
        self.entry_reward = np.zeros((L, world.n_states))
        self.last_trial_rows = [np.zeros((0, 4)) for _ in range(L)]  # (x, a, r, x') rows

    # -- the codes ----------------------------------------------------------------------
    def _move_of(self, states, next_states) -> np.ndarray:
        """Which of the five moves took ``states`` to ``next_states``."""
        move = self._move_table[states, next_states]
        if (move < 0).any():
            raise ValueError("a transition moved more than one cell: not a move of the grid world")
        return move

    @staticmethod
    def _visible(move) -> np.ndarray:
        return CONFIGS[np.asarray(move)]

    # -- the Dyna loop's model protocol --------------------------------------------------
    def observe(self, lanes, states, actions, rewards, next_states, terminated=None):
        """Store one real transition per lane; the machine learns from it at ``end_trial``."""
        lanes, states, actions = (np.asarray(v, dtype=np.intp) for v in (lanes, states, actions))
        next_states, rewards = np.asarray(next_states, dtype=np.intp), np.asarray(rewards, dtype=float)
        move = self._move_of(states, next_states)
        self._steps_of_trial.append(np.stack([lanes, states, actions, move, rewards, next_states], axis=1))
        moved = move != STAY  # the reward of entering a cell, remembered
        self.entry_reward[lanes[moved], next_states[moved]] = rewards[moved]
        self.starts.observe(lanes, states, actions)

    def end_trial(self, lanes) -> None:
        """The trial ended for ``lanes``: store its transitions and train on all stored."""
        lanes = np.asarray(lanes, dtype=np.intp)
        steps = np.concatenate(self._steps_of_trial) if self._steps_of_trial else np.zeros((0, 6))
        ending = np.isin(steps[:, 0], lanes)
        self._steps_of_trial = [steps[~ending]] if (~ending).any() else []  # other lanes' trials go on
        steps = steps[ending]
        for lane in lanes.tolist():
            rows = steps[steps[:, 0] == lane, 1:]  # in the order they happened
            self.last_trial_rows[lane] = rows[:, [0, 1, 3, 4]]
            new = rows[:, :3].astype(np.intp)
            self._stored[lane] = np.concatenate([self._stored[lane], new])
            np.add.at(self.outcomes[lane], (new[:, 0], new[:, 1], new[:, 2]), 1)
        self.train(lanes, self.updates_per_trial)

    def sample_starts(self, lanes, n: int, rng: np.random.Generator):
        return self.starts.sample(lanes, n, rng)

    def predict(self, lanes, states, actions, rng: np.random.Generator):
        """A sampled outcome per question: ``(rewards, next_states, known)`` (all known).
        Gibbs sampling: the hidden units given the condition, then ``gibbs_steps`` times
        the visible units given the hidden and the hidden given both; the last visible
        state is the outcome. No move: the bump reward (as representations 3 and 4 decode
        it); a move: the reward last seen on entering that cell (``entry_reward``)."""
        lanes, states, actions = self._questions(lanes, states, actions)
        move = np.empty(states.shape, dtype=np.intp)
        for lane, at in self._by_lane(lanes):
            W, v_field, h_field = self._fields(lane, states.ravel()[at], actions.ravel()[at])
            # every draw of the chains from the generator, in one call; compiled chains
            uniforms = rng.random((len(at), self.hidden + self.gibbs_steps * (1 + self.hidden)),
                                  dtype=np.float32)
            move.ravel()[at] = _gibbs_chains(np.ascontiguousarray(W), v_field, h_field, uniforms,
                                             self.gibbs_steps)
        next_states = self._outcome[states, move]
        rewards = np.where(next_states == states, self.bump_reward, self.entry_reward[lanes, next_states])
        return rewards, next_states, np.ones(states.shape, dtype=bool)

    def _questions(self, lanes, states, actions):
        states, actions = np.asarray(states), np.asarray(actions)
        for name, v, n in (("states", states, self.world.n_states), ("actions", actions, self.n_actions)):
            if v.dtype.kind not in "iu" or v.size and (v.min() < 0 or v.max() >= n):
                what = "cells of the maze" if name == "states" else "UP, DOWN, RIGHT, LEFT"
                raise ValueError(f"{name} must be integers 0..{n - 1} ({what}), got {v.tolist()!r}")
        lanes = np.broadcast_to(np.asarray(lanes, dtype=np.intp), states.shape)
        states, actions = np.broadcast_arrays(states.astype(np.intp), actions.astype(np.intp))
        return lanes, np.array(states, order="C"), np.array(actions, order="C")  # 0-d stays 0-d

    @staticmethod
    def _by_lane(lanes):
        """(lane, flat indices of its questions), lane by lane."""
        flat = lanes.ravel()
        order = np.argsort(flat, kind="stable")
        values, first = np.unique(flat[order], return_index=True)
        for lane, at in zip(values.tolist(), np.split(order, first[1:])):
            yield lane, at

    def _fields(self, lane, states, actions):
        """W, and the visible and hidden units' fields from the condition alone."""
        p = self.params
        u = self._codes[states, actions]
        return p["W"][lane], p["b"][lane] + u @ p["A"][lane], p["c"][lane] + u @ p["B"][lane]

    # -- the stochastic units -------------------------------------------------------------
    @staticmethod
    def _sample_visible(field, rng):
        """The move (one of five, softmax), given the visible units' total input."""
        logits = field
        prob = np.exp(logits - logits.max(axis=-1, keepdims=True))
        cumulative = np.cumsum(prob, axis=-1)
        u = rng.random(field.shape[:-1] + (1,)) * cumulative[..., -1:]
        move = np.minimum((cumulative <= u).sum(axis=-1), N_MOVES - 1)
        v = np.zeros(field.shape)
        np.put_along_axis(v, move[..., None], 1.0, axis=-1)
        return v

    # -- learning: contrastive divergence ---------------------------------------------------
    def train(self, lanes, n_updates: int) -> None:
        """``n_updates`` learning steps of the machines of ``lanes`` on their stored
        transitions, by the Boltzmann machine learning rule: each weight changes by the
        correlation of its two units with the outcome clamped to the data (the positive
        phase) minus the same with it free (the negative phase) (Ackley, Hinton and
        Sejnowski 1985). "exact": both phases in expectation -- the hidden units summed out,
        the free outcome over its five visible states -- on every visited pair at once,
        each pair weighed evenly with its outcomes' observed frequencies (full-batch
        gradient ascent on the log-likelihood). "cd": CD-k (Hinton 2002), the negative
        phase k Gibbs steps from the data, on minibatches drawn at random."""
        lanes = np.asarray(lanes, dtype=np.intp)
        counts = np.array([len(self._stored[lane]) for lane in lanes.tolist()])
        lanes, counts = lanes[counts > 0], counts[counts > 0]
        if n_updates == 0 or len(lanes) == 0:
            return
        if self.learning == "exact":
            self._train_exact(lanes, n_updates)
        else:
            self._train_cd(lanes, counts, n_updates)

    def _train_exact(self, lanes, n_updates: int) -> None:
        # DEVIATION (the report gives no rule for a machine it did not build): the phases
        # in expectation rather than sampled, on all visited pairs at once. Measured on
        # 40 samples of every pair of the maze, CD-1 on minibatches of 32 (and CD-5, and
        # the exact phases on minibatches) stayed at a distance of about 0.25 from the true
        # P(x'|x,a) after 5000 updates; the full-batch rule reached 0.08 in 300.
        outcome = self.outcomes[lanes].reshape(len(lanes), -1, N_MOVES)  # (lanes, pairs, moves)
        seen = outcome.sum(axis=-1)
        q = outcome / np.maximum(seen, 1)[..., None]  # the observed P(outcome | pair)
        weight = (seen > 0) / np.maximum((seen > 0).sum(axis=1, keepdims=True), 1)
        u = self._codes.reshape(-1, self._codes.shape[-1])  # (pairs, inputs)
        p = {k: v[lanes] for k, v in self.params.items()}
        vel = {k: v[lanes] for k, v in self._velocity.items()}
        square = {k: v[lanes] for k, v in self._square.items()}
        steps = self._steps[lanes]
        for _ in range(n_updates):
            v_field = p["b"][:, None] + np.einsum("pi,liv->lpv", u, p["A"])
            pre = (p["c"][:, None] + np.einsum("pi,lih->lph", u, p["B"]))[:, :, None, :] \
                + np.einsum("cv,lvh->lch", CONFIGS, p["W"])[:, None]  # (lanes, pairs, moves, hidden)
            small = np.exp(-np.abs(pre))  # one exponential for both functions of ``pre``
            hc = np.where(pre >= 0, 1.0, small) / (1.0 + small)  # E[h | outcome, pair]
            softplus = np.maximum(pre, 0.0) + np.log1p(small)
            neg_free = np.einsum("cv,lpv->lpc", CONFIGS, v_field) + softplus.sum(-1)
            free = np.exp(neg_free - neg_free.max(axis=-1, keepdims=True))
            free /= free.sum(axis=-1, keepdims=True)  # P(outcome | pair), the machine's
            d = weight[..., None] * (q - free)  # clamped minus free, per outcome
            dv = d @ CONFIGS  # (lanes, pairs, visible)
            dh = np.einsum("lpc,lpch->lph", d, hc)
            grads = {"W": np.einsum("cv,lch->lvh", CONFIGS, np.einsum("lpc,lpch->lch", d, hc)),
                     "A": np.einsum("pi,lpv->liv", u, dv), "B": np.einsum("pi,lph->lih", u, dh),
                     "b": dv.sum(axis=1), "c": dh.sum(axis=1)}
            # DEVIATION: Adam's steps (Kingma and Ba 2015; beta1 = ``momentum``, beta2 =
            # 0.999), ascending: plain momentum steps that learned the maze's 200 pairs
            # in time diverged on a lone pair (the curvature grows as the pairs share
            # directions), and Adam's scale-free steps do neither
            steps += 1
            for k, g in grads.items():
                shape = (-1,) + (1,) * (g.ndim - 1)
                vel[k] = self.momentum * vel[k] + (1 - self.momentum) * g
                square[k] = ADAM_BETA2 * square[k] + (1 - ADAM_BETA2) * g * g
                mean = vel[k] / (1 - self.momentum ** steps).reshape(shape)
                scale = np.sqrt(square[k] / (1 - ADAM_BETA2 ** steps).reshape(shape)) + 1e-8
                p[k] = p[k] + self.learning_rate * mean / scale
        self._keep(lanes, p, vel)
        for k in self._square:
            self._square[k][lanes] = square[k]
        self._steps[lanes] = steps

    def _keep(self, lanes, p, vel) -> None:
        for k in self.params:
            self.params[k][lanes] = p[k]
            self._velocity[k][lanes] = vel[k]

    def _train_cd(self, lanes, counts, n_updates: int) -> None:
        rng = self.rng
        # DEVIATION (the report shows each stored sample in turn): a batch draws a visited
        # (x, a) pair at random, then one of its stored outcomes at random. The machine
        # learns P(outcome | x, a), which drawing the pairs evenly leaves unbiased, while a
        # rare pair -- the one step into G, once a trial -- is learned as well as a common
        # one (the exact rule weighs the pairs evenly the same way)
        width = counts.max()
        stored = np.zeros((len(lanes), width, 3), dtype=np.intp)
        first = np.zeros((len(lanes), width), dtype=np.intp)  # per lane: each pair's first row
        size = np.ones((len(lanes), width), dtype=np.intp)  # and its number of rows
        n_pairs = np.zeros(len(lanes), dtype=np.intp)
        for i, lane in enumerate(lanes.tolist()):
            rows_i = self._stored[lane]
            key = rows_i[:, 0] * self.n_actions + rows_i[:, 1]
            order = np.argsort(key, kind="stable")
            stored[i, :counts[i]] = rows_i[order]
            _, start, n_rows = np.unique(key[order], return_index=True, return_counts=True)
            n_pairs[i] = len(start)
            first[i, :len(start)], size[i, :len(start)] = start, n_rows
        p = {k: v[lanes] for k, v in self.params.items()}
        vel = {k: v[lanes] for k, v in self._velocity.items()}
        rows = np.arange(len(lanes))[:, None]
        for _ in range(n_updates):
            draw = rng.random((2, len(lanes), self.batch_size))
            pair = (draw[0] * n_pairs[:, None]).astype(np.intp)
            pick = first[rows, pair] + (draw[1] * size[rows, pair]).astype(np.intp)
            batch = stored[rows, pick]  # (lanes, batch, 3): x, a, move
            u = self._codes[batch[..., 0], batch[..., 1]]
            v0 = self._visible(batch[..., 2])
            v_field = p["b"][:, None] + np.einsum("lbi,liv->lbv", u, p["A"])
            h_field = p["c"][:, None] + np.einsum("lbi,lih->lbh", u, p["B"])
            W = p["W"]
            h0 = _sigmoid(h_field + np.einsum("lbv,lvh->lbh", v0, W))
            hk, vk = h0, v0  # the free phase: k Gibbs steps from the data
            for _ in range(self.cd_steps):
                h_sample = (rng.random(hk.shape) < hk).astype(float)
                vk = self._sample_visible(v_field + np.einsum("lbh,lvh->lbv", h_sample, W), rng)
                hk = _sigmoid(h_field + np.einsum("lbv,lvh->lbh", vk, W))
            dv, n = v0 - vk, self.batch_size
            grads = {"W": (np.einsum("lbv,lbh->lvh", v0, h0) - np.einsum("lbv,lbh->lvh", vk, hk)) / n,
                     "A": np.einsum("lbi,lbv->liv", u, dv) / n,
                     "B": np.einsum("lbi,lbh->lih", u, h0 - hk) / n,
                     "b": dv.mean(axis=1), "c": (h0 - hk).mean(axis=1)}
            for k, g in grads.items():
                vel[k] = self.momentum * vel[k] + self.learning_rate * g
                p[k] = p[k] + vel[k]
        self._keep(lanes, p, vel)

    # -- what the machine has learned, exactly ---------------------------------------------
    def distribution(self, lanes, states, actions) -> np.ndarray:
        """The machine's distribution of next states, (..., n_states), for each question:
        P(v | u) over the five visible states from the free energy
        F(v | u) = -v.(b + u A) - sum_j softplus(c_j + (u B)_j + (v W)_j), each move mapped
        to its cell. This is the distribution Gibbs sampling
        (``predict``) draws from; it is computed here for measuring only."""
        lanes, states, actions = self._questions(lanes, states, actions)
        configs = CONFIGS
        per_move = np.empty((states.size, N_MOVES))
        for lane, at in self._by_lane(lanes):
            W, v_field, h_field = self._fields(lane, states.ravel()[at], actions.ravel()[at])
            neg_free = v_field @ configs.T + _softplus(h_field[:, None, :] + (configs @ W)[None]).sum(-1)
            prob = np.exp(neg_free - neg_free.max(axis=1, keepdims=True))
            prob /= prob.sum(axis=1, keepdims=True)
            per_move[at] = prob
        out = np.zeros((states.size, self.world.n_states))
        cells = self._outcome[states.ravel()]  # (questions, 5): two moves may share a cell
        np.add.at(out, (np.arange(states.size)[:, None], cells), per_move)
        return out.reshape(states.shape + (self.world.n_states,))

    def stored_transitions(self) -> list[np.ndarray]:
        """Per lane, the stored (x, a) of every real transition (for the visited pairs)."""
        return [s[:, :2].copy() for s in self._stored]


@njit(cache=True, fastmath=True)
def _gibbs_chains(W, v_field, h_field, uniforms, steps):
    """One Gibbs chain per question (a row of the fields): the hidden units given the
    condition alone (``h_field``), then ``steps`` times the move given the hidden units
    (its softmax) and the hidden units given both. The chains' uniforms come in
    ``uniforms``, per row: the first hidden state's, then per step the move's and the
    hidden units'. Returns the last move of each chain."""
    n, n_hidden = h_field.shape
    move = np.empty(n, dtype=np.intp)
    h = np.empty(n_hidden)
    prob = np.empty(N_MOVES)
    for i in range(n):
        for j in range(n_hidden):
            h[j] = 1.0 if uniforms[i, j] < 1.0 / (1.0 + np.exp(-h_field[i, j])) else 0.0
        at = n_hidden
        k = STAY
        for _ in range(steps):
            top = -np.inf
            for v in range(N_MOVES):
                total = v_field[i, v]
                for j in range(n_hidden):
                    total += W[v, j] * h[j]
                prob[v] = total
                top = max(top, total)
            z = 0.0
            for v in range(N_MOVES):
                prob[v] = np.exp(prob[v] - top)
                z += prob[v]
            threshold, cumulative, k = uniforms[i, at] * z, 0.0, N_MOVES - 1
            for v in range(N_MOVES):
                cumulative += prob[v]
                if cumulative > threshold:
                    k = v
                    break
            at += 1
            for j in range(n_hidden):
                x = h_field[i, j] + W[k, j]
                h[j] = 1.0 if uniforms[i, at + j] < 1.0 / (1.0 + np.exp(-x)) else 0.0
            at += n_hidden
        move[i] = k
    return move
