"""A world model of stochastic binary units that learns the transition probabilities of
the random world: report §6's future work, built.

"Another approach may be to have a Markov process as the world. This would probably
require a net with stochastic units, and/or nets which would learn the transition
probabilities, such as a Boltzmann Machine, to model the world." (report §6)

The random world of §4.3 is such a Markov process: the world applies the chosen action
"with probability P" (``GridWorld.applied_actions``: otherwise one of the other three), so
(x, a) has up to four outcomes. The report's network (§4.1, representations 3 and 4)
returns one next state, so it cannot say how often each happens; this model can.

``BoltzmannWorldModel`` is a conditional restricted Boltzmann machine, one per lane:

* conditioned on the (x, a) code of §4.1 representation 3 (nine bipolar binary units:
  x, y and the action in binary, ``encodings.Representation(3)``);
* its visible units are the outcome: which of the five moves the robot made (UP, DOWN,
  RIGHT, LEFT, or none: one softmax group of five units, exactly one on) and whether the
  goal reward came (one binary unit) -- representation 3's "moved?" and "goal?" widened to
  say which way, since in the random world a move can go any way;
* its hidden units are stochastic binary units;
* it learns by contrastive divergence (CD-k) from the stored real transitions after each
  trial (the §4 schedule: the trial's tuples are stored, the model trains, then planning);
* a hypothetical experience draws its outcome by Gibbs sampling (``predict``): a sampled
  next state per question, so planning sees the outcomes in about the proportions the
  machine learned.

Energy, for condition u, visible v and hidden h (all per lane)::

    E(v, h | u) = -v.(b + u A) - h.(c + u B) - v W h

With ten visible configurations the machine's distribution P(v | u) is also computed
exactly, from the free energy (``distribution``), for measuring it; sampling and learning
use only the stochastic units.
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
N_VISIBLE = N_MOVES + 1  # the move's softmax group, and the goal-reward unit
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
        machine): 32, enough to tell the maze's cells apart from their 9-bit code (the
        report's 5 units fit the deterministic two-output automaton, not this).
    cd_steps:
        k of CD-k, the Gibbs steps of the negative phase. DEVIATION: 1 (Hinton's CD-1),
        which learned the test's 0.8 / 0.2 outcome within 0.05.
    gibbs_steps:
        Gibbs steps of each sampled outcome in planning. DEVIATION: 10, from the hidden
        units given the condition alone (no visible state yet).
    learning_rate, momentum:
        Of the CD updates. DEVIATION: 0.1 and 0.5 (the report's MOM; its ETA of 0.05 is
        for backprop on squared error, a different gradient).
    updates_per_trial, batch_size:
        After each trial, ``updates_per_trial`` CD updates, each on ``batch_size`` of the
        lane's stored transitions drawn at random (with replacement). DEVIATION: the
        report shows each sample once to its network; a machine that learns frequencies
        needs to see the outcomes of a pair many times, so it keeps cycling the stored
        transitions at random: 300 updates of 32 after each trial.
    init_std:
        Initial weights normal with this deviation, biases 0. DEVIATION: 0.01 (Hinton's
        practical guide to RBMs).
    start:
        Where hypothetical experiences start: "any_state" (report §1 step 2, "a random
        state", as for the report's network), or "visited_state".
    """

    def __init__(self, world, n_lanes: int, rng: np.random.Generator, *, hidden: int = 32,
                 cd_steps: int = 1, gibbs_steps: int = 10, learning_rate: float = 0.1,
                 momentum: float = 0.5, updates_per_trial: int = 300, batch_size: int = 32,
                 init_std: float = 0.01, start: str = "any_state"):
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
        # the next state of each (state, move), a move off the grid leaving the robot in
        # place. DEVIATION: the code of the outcome names no cell outside the grid, so a
        # move the machine samples off it is read as "no move" (the report's decoding of
        # representations 3 and 4 clips to the grid the same way)
        rows, cols = np.divmod(states, self.n_cols)
        moves = np.vstack([MOVES, [0, 0]])
        r2, c2 = rows[:, None] + moves[None, :, 0], cols[:, None] + moves[None, :, 1]
        inside = (r2 >= 0) & (r2 < self.n_rows) & (c2 >= 0) & (c2 < self.n_cols)
        self._outcome = np.where(inside, r2 * self.n_cols + c2, states[:, None])
        self.starts = HypotheticalStarts(L, world.n_states, self.n_actions, start,
                                         world.nonterminal_states)
        # the stored real transitions (x, a, move, goal), per lane, and the current trial's
        self._stored = [np.zeros((0, 4), dtype=np.intp) for _ in range(L)]
        self._trial = [[] for _ in range(L)]
        self.last_trial_rows = [np.zeros((0, 4)) for _ in range(L)]  # (x, a, r, x') rows

    # -- the codes ----------------------------------------------------------------------
    def _move_of(self, states, next_states) -> np.ndarray:
        """Which of the five moves took ``states`` to ``next_states``."""
        d_row = next_states // self.n_cols - states // self.n_cols
        d_col = next_states % self.n_cols - states % self.n_cols
        move = np.full(np.shape(states), -1, dtype=np.intp)
        for k, (dr, dc) in enumerate(np.vstack([MOVES, [0, 0]])):
            move[(d_row == dr) & (d_col == dc)] = k
        if (move < 0).any():
            raise ValueError("a transition moved more than one cell: not a move of the grid world")
        return move

    def _visible(self, move, goal) -> np.ndarray:
        v = np.zeros(np.shape(move) + (N_VISIBLE,))
        np.put_along_axis(v, np.asarray(move)[..., None], 1.0, axis=-1)
        v[..., N_MOVES] = goal
        return v

    # -- the Dyna loop's model protocol --------------------------------------------------
    def observe(self, lanes, states, actions, rewards, next_states, terminated=None):
        """Store one real transition per lane; the machine learns from it at ``end_trial``."""
        lanes, states, actions = (np.asarray(v, dtype=np.intp) for v in (lanes, states, actions))
        next_states, rewards = np.asarray(next_states, dtype=np.intp), np.asarray(rewards, dtype=float)
        move, goal = self._move_of(states, next_states), (rewards > 0).astype(np.intp)
        for i, lane in enumerate(lanes.tolist()):
            self._trial[lane].append((states[i], actions[i], move[i], goal[i], rewards[i], next_states[i]))
        self.starts.observe(lanes, states, actions)

    def end_trial(self, lanes) -> None:
        """The trial ended for ``lanes``: store its transitions and train on all stored (CD-k)."""
        lanes = np.asarray(lanes, dtype=np.intp)
        for lane in lanes.tolist():
            rows = np.array(self._trial[lane], dtype=float).reshape(-1, 6)
            self._trial[lane] = []
            self.last_trial_rows[lane] = rows[:, [0, 1, 4, 5]]
            self._stored[lane] = np.concatenate([self._stored[lane], rows[:, :4].astype(np.intp)])
        self.train(lanes, self.updates_per_trial)

    def sample_starts(self, lanes, n: int, rng: np.random.Generator):
        return self.starts.sample(lanes, n, rng)

    def predict(self, lanes, states, actions, rng: np.random.Generator):
        """A sampled outcome per question: ``(rewards, next_states, known)`` (all known).
        Gibbs sampling: the hidden units given the condition, then ``gibbs_steps`` times
        the visible units given the hidden and the hidden given both; the last visible
        state is the outcome. No move: the bump reward; a move with the goal unit on: the
        goal reward; else 0 (representations 3 and 4 decode the same way)."""
        lanes, states, actions = self._questions(lanes, states, actions)
        move = np.empty(states.shape, dtype=np.intp)
        goal = np.empty(states.shape, dtype=bool)
        for lane, at in self._by_lane(lanes):
            W, v_field, h_field = self._fields(lane, states.ravel()[at], actions.ravel()[at])
            # every draw of the chains from the generator, in one call; compiled chains
            uniforms = rng.random((len(at), self.hidden + self.gibbs_steps * (2 + self.hidden)),
                                  dtype=np.float32)
            m, g = _gibbs_chains(np.ascontiguousarray(W), v_field, h_field, uniforms, self.gibbs_steps)
            move.ravel()[at], goal.ravel()[at] = m, g
        next_states = self._outcome[states, move]
        rewards = np.where(next_states == states, self.bump_reward,
                           np.where(goal, self.goal_reward, 0.0))
        return rewards, next_states, np.ones(states.shape, dtype=bool)

    def _questions(self, lanes, states, actions):
        states, actions = np.asarray(states), np.asarray(actions)
        for name, v, n in (("states", states, self.world.n_states), ("actions", actions, self.n_actions)):
            if v.dtype.kind not in "iu" or v.size and (v.min() < 0 or v.max() >= n):
                what = "cells of the maze" if name == "states" else "UP, DOWN, RIGHT, LEFT"
                raise ValueError(f"{name} must be integers 0..{n - 1} ({what}), got {v.tolist()!r}")
        lanes = np.broadcast_to(np.asarray(lanes, dtype=np.intp), states.shape)
        states, actions = np.broadcast_arrays(states.astype(np.intp), actions.astype(np.intp))
        return lanes, np.ascontiguousarray(states), np.ascontiguousarray(actions)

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
        """The move (one of five, softmax) and the goal unit, given their total input."""
        logits = field[..., :N_MOVES]
        prob = np.exp(logits - logits.max(axis=-1, keepdims=True))
        cumulative = np.cumsum(prob, axis=-1)
        u = rng.random(field.shape[:-1] + (1,)) * cumulative[..., -1:]
        move = np.minimum((cumulative <= u).sum(axis=-1), N_MOVES - 1)
        v = np.zeros(field.shape)
        np.put_along_axis(v, move[..., None], 1.0, axis=-1)
        v[..., N_MOVES] = rng.random(field.shape[:-1]) < _sigmoid(field[..., N_MOVES])
        return v

    # -- learning: contrastive divergence ---------------------------------------------------
    def train(self, lanes, n_updates: int) -> None:
        """``n_updates`` CD-k updates of the machines of ``lanes``, each on ``batch_size``
        of the lane's stored transitions drawn at random. The positive phase uses the
        hidden probabilities given the data, the negative phase k Gibbs steps from it
        (Hinton 2002); the gradient is the difference of the two phases' correlations."""
        lanes = np.asarray(lanes, dtype=np.intp)
        counts = np.array([len(self._stored[lane]) for lane in lanes.tolist()])
        lanes, counts = lanes[counts > 0], counts[counts > 0]
        if n_updates == 0 or len(lanes) == 0:
            return
        rng = self.rng
        width = counts.max()
        stored = np.zeros((len(lanes), width, 4), dtype=np.intp)
        for i, lane in enumerate(lanes.tolist()):
            stored[i, :counts[i]] = self._stored[lane]
        p = {k: v[lanes] for k, v in self.params.items()}
        vel = {k: v[lanes] for k, v in self._velocity.items()}
        rows = np.arange(len(lanes))[:, None]
        for _ in range(n_updates):
            pick = (rng.random((len(lanes), self.batch_size)) * counts[:, None]).astype(np.intp)
            batch = stored[rows, pick]  # (lanes, batch, 4): x, a, move, goal
            u = self._codes[batch[..., 0], batch[..., 1]]
            v0 = self._visible(batch[..., 2], batch[..., 3])
            v_field = p["b"][:, None] + np.einsum("lbi,liv->lbv", u, p["A"])
            h_field = p["c"][:, None] + np.einsum("lbi,lih->lbh", u, p["B"])
            W = p["W"]
            h0 = _sigmoid(h_field + np.einsum("lbv,lvh->lbh", v0, W))
            hk, vk = h0, v0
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
        for k in self.params:
            self.params[k][lanes] = p[k]
            self._velocity[k][lanes] = vel[k]

    # -- what the machine has learned, exactly ---------------------------------------------
    def distribution(self, lanes, states, actions) -> np.ndarray:
        """The machine's distribution of next states, (..., n_states), for each question:
        P(v | u) over the ten visible configurations from the free energy
        F(v | u) = -v.(b + u A) - sum_j softplus(c_j + (u B)_j + (v W)_j), the goal unit
        summed out, each move mapped to its cell. This is the distribution Gibbs sampling
        (``predict``) draws from; it is computed here for measuring only."""
        lanes, states, actions = self._questions(lanes, states, actions)
        configs = self._visible(np.repeat(np.arange(N_MOVES), 2), np.tile([0, 1], N_MOVES))  # (10, V)
        per_move = np.empty((states.size, N_MOVES))
        for lane, at in self._by_lane(lanes):
            W, v_field, h_field = self._fields(lane, states.ravel()[at], actions.ravel()[at])
            neg_free = v_field @ configs.T + _softplus(h_field[:, None, :] + (configs @ W)[None]).sum(-1)
            prob = np.exp(neg_free - neg_free.max(axis=1, keepdims=True))
            prob /= prob.sum(axis=1, keepdims=True)
            per_move[at] = prob.reshape(-1, N_MOVES, 2).sum(axis=2)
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
    condition alone (``h_field``), then ``steps`` times the visible units given the hidden
    (the move by its softmax, the goal unit by its sigmoid) and the hidden given both. The
    chains' uniforms come in ``uniforms``, per row: the first hidden state's, then per step
    the move's, the goal unit's and the hidden units'. Returns the last visible state:
    (move, goal) per row."""
    n, n_hidden = h_field.shape
    move = np.empty(n, dtype=np.intp)
    goal = np.empty(n, dtype=np.bool_)
    h = np.empty(n_hidden)
    field = np.empty(N_VISIBLE)
    prob = np.empty(N_MOVES)
    for i in range(n):
        for j in range(n_hidden):
            h[j] = 1.0 if uniforms[i, j] < 1.0 / (1.0 + np.exp(-h_field[i, j])) else 0.0
        at = n_hidden
        k, on = STAY, False
        for _ in range(steps):
            for v in range(N_VISIBLE):
                total = v_field[i, v]
                for j in range(n_hidden):
                    total += W[v, j] * h[j]
                field[v] = total
            top = field[0]
            for v in range(1, N_MOVES):
                top = max(top, field[v])
            z = 0.0
            for v in range(N_MOVES):
                prob[v] = np.exp(field[v] - top)
                z += prob[v]
            threshold, cumulative, k = uniforms[i, at] * z, 0.0, N_MOVES - 1
            for v in range(N_MOVES):
                cumulative += prob[v]
                if cumulative > threshold:
                    k = v
                    break
            on = uniforms[i, at + 1] < 1.0 / (1.0 + np.exp(-field[N_MOVES]))
            at += 2
            for j in range(n_hidden):
                x = h_field[i, j] + W[k, j] + (W[N_MOVES, j] if on else 0.0)
                h[j] = 1.0 if uniforms[i, at + j] < 1.0 / (1.0 + np.exp(-x)) else 0.0
            at += n_hidden
        move[i], goal[i] = k, on
    return move, goal
