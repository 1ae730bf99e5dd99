"""Lookup-table world models (report §3) and where hypothetical experiences start.

A world model answers "what happens if I do action a in state x?" with a reward and a
next state (report §1). Two tables are offered:

* deterministic: remember the last outcome seen for each (x, a);
* stochastic: count the outcomes seen for each (x, a) and sample one in proportion.

``PerfectModel`` answers from the true world instead, for the report's remark (§4, first
paragraph) that with a perfect model the optimal path is learned on the second trial.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..loop_parts import WorldModel

START_RULES = ("visited_pair", "visited_state", "any_state")


class HypotheticalStarts:
    """The start of each hypothetical experience (report §1, step 2: "use a random state").

    ``rule="any_state"``: a random state of the world (any free cell but G), the action
    then chosen by the policy (report step 3) -- the report's rule as written; it suits a
    model that can answer for states never visited (a perfect model, a network).
    ``rule="visited_state"``: a random previously visited state, the action chosen by the
    policy. DEVIATION: the report says "a random state"; a lookup table knows nothing of
    states never visited, so a lookup-table model draws from the visited ones.
    ``rule="visited_pair"``: a random previously tried (state, action) pair, as in Sutton &
    Barto's tabular Dyna-Q, so a lookup-table model can always answer.
    """

    def __init__(self, n_lanes: int, n_states: int, n_actions: int, rule: str,
                 candidate_states=None):
        if rule not in START_RULES:
            raise ValueError(f"unknown start rule {rule!r}; choose one of {START_RULES}")
        self.rule = rule
        # a start that is a tried pair fixes the action too; else the policy chooses it
        self.fixes_actions = rule == "visited_pair"
        self.n_states, self.n_actions = n_states, n_actions
        if rule == "any_state":
            if candidate_states is None:
                raise ValueError("the 'any_state' rule needs the world's candidate states")
            self._candidates = np.asarray(candidate_states, dtype=np.intp)
            return
        n_items = n_states * n_actions if rule == "visited_pair" else n_states
        self._n_items = n_items
        self._seen = np.zeros(n_lanes * n_items, dtype=bool)
        self._list = np.zeros(n_lanes * n_items, dtype=np.intp)  # per lane, in order seen
        self._count = np.zeros(n_lanes, dtype=np.intp)

    def observe(self, lanes, states, actions):
        if self.rule == "any_state":
            return
        item = states * self.n_actions + actions if self.rule == "visited_pair" else states
        key = lanes * self._n_items + item
        new = ~self._seen[key]
        if new.any():
            lanes_new = lanes[new]
            self._seen[key[new]] = True
            self._list[lanes_new * self._n_items + self._count[lanes_new]] = item[new]
            self._count[lanes_new] += 1

    def sample(self, lanes, n: int, rng: np.random.Generator):
        """``n`` random starts per lane: ``(states, actions)``, each ``(n, len(lanes))``;
        ``actions`` is None unless the rule is "visited_pair" (the policy picks them)."""
        if self.rule == "any_state":
            return self._candidates[rng.integers(0, len(self._candidates), (n, len(lanes)))], None
        count = self._count[lanes]
        if (count == 0).any():
            raise RuntimeError("a hypothetical experience was asked for before any real one")
        pick = (rng.random((n, len(lanes))) * count).astype(np.intp)
        item = self._list[lanes * self._n_items + pick]
        if self.rule == "visited_pair":
            return np.divmod(item, self.n_actions)
        return item, None


class TableModel(WorldModel):
    """The lookup-table world model: (lane, x, a) -> (r, x').

    Parameters
    ----------
    stochastic:
        False: the last outcome seen (right for a deterministic world). True: counts of
        every outcome x' seen, sampled in proportion, with the mean reward seen for it.
    start:
        The rule for hypothetical start states; see ``HypotheticalStarts``.
    candidate_states:
        The states the "any_state" rule draws from.
    """

    def __init__(self, n_lanes: int, n_states: int, n_actions: int, *,
                 stochastic: bool = False, start: str = "visited_pair", candidate_states=None):
        self.n_states, self.n_actions = n_states, n_actions
        self.stochastic = stochastic
        self.starts = HypotheticalStarts(n_lanes, n_states, n_actions, start, candidate_states)
        size = n_lanes * n_states * n_actions
        self.known = np.zeros(size, dtype=bool)
        if stochastic:
            self.counts = np.zeros((size, n_states))
            self.reward_sums = np.zeros((size, n_states))
        else:
            self.next_state = np.zeros(size, dtype=np.intp)
            self.reward = np.zeros(size)
        self._saw_reward = np.zeros(n_lanes, dtype=bool)

    def _key(self, lanes, states, actions):
        return (lanes * self.n_states + states) * self.n_actions + actions

    def observe(self, lanes, states, actions, rewards, next_states, terminated=None):
        """Learn from one real experience per lane: store its answer (report §3)."""
        key = self._key(lanes, states, actions)
        self.known[key] = True
        if self.stochastic:
            self.counts[key, next_states] += 1.0
            self.reward_sums[key, next_states] += rewards
        else:
            self.next_state[key] = next_states
            self.reward[key] = rewards
        self._saw_reward[lanes] |= rewards != 0
        self.starts.observe(lanes, states, actions)

    @property
    def starts_fix_actions(self) -> bool:
        """The "visited_pair" start rule fixes the action (``WorldModel.starts_fix_actions``)."""
        return self.starts.fixes_actions

    def sample_starts(self, lanes, n: int, rng: np.random.Generator):
        return self.starts.sample(lanes, n, rng)

    def predict(self, lanes, states, actions, rng: np.random.Generator):
        """``(rewards, next_states, known)``; entries with ``known`` False are meaningless.
        A stochastic table draws x' in proportion to the counts (inverse-CDF: the first x'
        whose cumulative count exceeds u times the total), its reward the mean seen for it;
        compiled, as this runs for every hypothetical step (``_sample_outcomes``)."""
        return self._answers(self._key(lanes, states, actions), rng)

    def predict_every_action(self, lanes, states, rng: np.random.Generator):
        """``predict`` for every action at once (``WorldModel.predict_every_action``): the
        table rows of all of them in one index array, one call, not one per action."""
        key = self._key(np.asarray(lanes)[..., None], np.asarray(states)[..., None],
                        np.arange(self.n_actions))
        return self._answers(key, rng)

    def _answers(self, key, rng):
        known = self.known[key]
        if not self.stochastic:
            return self.reward[key], self.next_state[key], known
        key = np.ascontiguousarray(key)
        u = rng.random(key.shape)
        rewards, next_states = np.empty(key.shape), np.empty(key.shape, dtype=np.intp)
        _sample_outcomes(self.counts, self.reward_sums, key.reshape(-1),
                         np.ascontiguousarray(known).reshape(-1), u.reshape(-1),
                         rewards.reshape(-1), next_states.reshape(-1))
        return rewards, next_states, known

    def rewards_all_zero(self, lanes) -> np.ndarray:
        """True for lanes whose model has seen no nonzero reward yet."""
        return ~self._saw_reward[lanes]

    _STATE = ("known", "next_state", "reward", "counts", "reward_sums", "_saw_reward")
    _START_STATE = ("_seen", "_list", "_count")

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything learning changes, for a checkpoint."""
        state = {k: getattr(self, k).copy() for k in self._STATE if hasattr(self, k)}
        state.update({f"starts{k}": getattr(self.starts, k).copy()
                      for k in self._START_STATE if hasattr(self.starts, k)})
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        for k, v in state.items():
            owner, name = (self.starts, k[6:]) if k.startswith("starts") else (self, k)
            getattr(owner, name)[...] = v


class PerfectModel(WorldModel):
    """A world model that is the world itself (report §4: "a perfect world model").

    Every answer is right, including for (x, a) never tried, so hypothetical experiences
    can start anywhere: by default the report's rule as written, a random state.
    """

    def __init__(self, world, n_lanes: int, *, start: str = "any_state"):
        self.world, self.n_actions = world, world.n_actions
        self.starts = HypotheticalStarts(n_lanes, world.n_states, world.n_actions, start,
                                         world.nonterminal_states)
        self._all_zero = not np.any(world.reward)

    def observe(self, lanes, states, actions, rewards, next_states, terminated=None):
        """Nothing to learn (it is the world); only the visited states are noted."""
        self.starts.observe(lanes, states, actions)

    @property
    def starts_fix_actions(self) -> bool:
        """The "visited_pair" start rule fixes the action (``WorldModel.starts_fix_actions``)."""
        return self.starts.fixes_actions

    def sample_starts(self, lanes, n: int, rng: np.random.Generator):
        return self.starts.sample(lanes, n, rng)

    def predict(self, lanes, states, actions, rng: np.random.Generator):
        next_states, rewards, _ = self.world.step(lanes, states, actions, rng)
        return rewards, next_states, np.ones(np.shape(states), dtype=bool)

    def rewards_all_zero(self, lanes) -> np.ndarray:
        return np.full(len(lanes), self._all_zero)


@njit(cache=True)
def _sample_outcomes(counts, reward_sums, keys, known, u, rewards, next_states):
    """For each table row ``keys[i]``: the outcome x' whose cumulative count first exceeds
    ``u[i]`` times the row's total, and the mean reward seen for it; ``rewards`` and
    ``next_states`` receive them. The numbers of the numpy version

        cumulative = counts[key].cumsum(axis=-1)
        x' = min(count of (cumulative <= u * cumulative[-1]), n_states - 1)
        r  = reward_sums[key, x'] / max(counts[key, x'], 1)

    exactly: the counts are whole numbers, so every cumulative sum is exact whatever its
    order, and they never fall, so counting those <= u is finding the first above it. A
    row never seen (``known[i]`` False: all its counts 0) gives the last state and reward 0,
    as the numpy version does, without reading the row."""
    n_states = counts.shape[1]
    for i in range(len(keys)):
        row = keys[i]
        if not known[i]:
            next_states[i], rewards[i] = n_states - 1, 0.0
            continue
        total = 0.0
        for s in range(n_states):
            total += counts[row, s]
        threshold = u[i] * total
        cumulative, pick = 0.0, n_states - 1  # clipped, as numpy's min(..., n_states - 1)
        for s in range(n_states):
            cumulative += counts[row, s]
            if cumulative > threshold:
                pick = s
                break
        next_states[i] = pick
        rewards[i] = reward_sums[row, pick] / max(counts[row, pick], 1.0)
