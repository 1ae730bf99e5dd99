"""The three parts the Dyna loop (``dyna.run_dyna``) is made of, as declared protocols.

Report §1 names them: the *world* the robot acts in, the *world model* it learns by trial
and error, and the *evaluation function* Q-hat with the policy that reads it (here: the
*learner*). Every agent of the package -- the lookup table of §3, the network model of §4,
the network Q of §5, MBPO, MPC and Dreamer -- is the loop with its own three parts.

A *lane* is one independent run. Every part holds its state for ``n_lanes`` runs and is
called on an array of lane indices, so 30 seeds of an experiment cost about what one does.
The robot agents (MBPO, MPC, Dreamer) run one lane per process.

Each protocol is an abstract base class (as mbrl-lib's ``Model``): what every part must
do is an ``abc.abstractmethod``, so a part that lacks one cannot be built (``TypeError``
naming it), then come its optional capabilities with their default behaviour. A part
subclasses its protocol and overrides the capabilities it has; the loop calls every
method unconditionally, so nothing is discovered by ``getattr`` and a reader sees each
capability here, with what it means when absent:

========================  =====================================================  =========================
capability                meaning                                                default
========================  =====================================================  =========================
``World.truncated``       the world's own time limit cut the trial just now       never: the loop's limit only
``WorldModel.end_trial``  the model learns when a trial ends (report §4)          learns nothing
``WorldModel.is_terminal``  a predicted state ends its branch (k-step rollouts)   every branch may go on
``WorldModel.rewards_all_zero``  it has seen no reward yet (skip-idle planning)   "cannot tell": False
``WorldModel.n_actions``  it answers for a finite set of actions                 0: continuous actions
``WorldModel.predict_every_action``  answers for every action at once            ``predict`` per action
``WorldModel.starts_fix_actions``  ``sample_starts`` gives the actions too (tables)  False: the learner chooses
``Learner.choose_and_update``  choose and learn N times from answers for every action  ``act``, ``update`` per step
``Learner.update_rollout``  learn from a whole hypothetical rollout at once       eq. (1) per step, in order
``Learner.update_sequence``  apply N one-step updates whose answers came at once  ``update`` N times
``Learner.is_zero``       Q-hat is still all 0 (skip-idle planning)               "cannot tell": False
``Learner.has_diverged``  Q-hat is no longer finite: the lane's run stops         never diverges
========================  =====================================================  =========================
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np


class World(abc.ABC):
    """The real world (report §1, step 4, real experience)."""

    @abc.abstractmethod
    def reset(self, lanes: np.ndarray) -> np.ndarray:
        """The start state S of each of these lanes (a new trial)."""
        ...

    @abc.abstractmethod
    def step(self, lanes: np.ndarray, states, actions, rng: np.random.Generator):
        """Do the actions: ``(x', r, terminated)``, one entry per lane. A stateless world
        (the grid) computes from ``states``; a world with state of its own per lane (the
        robot) moves the bodies of ``lanes``."""
        ...

    # -- optional capabilities ----------------------------------------------------------
    def truncated(self, lanes: np.ndarray) -> np.ndarray:
        """Per lane of the ``step`` just taken: True where the world's own time limit cut
        the trial there (Gymnasium's ``truncated``). The trial ends, but the state reached
        is not terminal: learners bootstrap from it. Default: never (the loop's
        ``max_steps_per_trial`` is the only limit)."""
        return np.zeros(len(lanes), dtype=bool)


class WorldModel(abc.ABC):
    """The world model: learns from real experience, answers hypothetical questions."""

    # the actions it answers for are 0 .. n_actions - 1 (the report's four moves); 0: the
    # actions are continuous (MBPO, MPC and Dreamer on the robot)
    n_actions: int = 0
    # True: ``sample_starts`` fixes the actions too (the report's tables start from a
    # visited state-action pair), so the learner chooses none (``Learner.update_sequence``)
    starts_fix_actions: bool = False

    @abc.abstractmethod
    def observe(self, lanes: np.ndarray, states, actions, rewards, next_states,
                terminated: np.ndarray) -> None:
        """The world model learns from one real experience of each lane ("by trial and
        error"): a table stores it, MBPO's ensemble refits when a fit is due, Dreamer's
        RSSM takes a gradient step on a replayed batch when due; the §4 network stores it
        in its experience file and trains at ``end_trial``."""
        ...

    @abc.abstractmethod
    def sample_starts(self, lanes: np.ndarray, n: int, rng: np.random.Generator):
        """Step 2 of N hypothetical experiences: start states ``x`` (n, lanes, ...) and,
        for a model whose starts fix the action too (``starts_fix_actions``: the report's
        tables), the actions; else None and the learner chooses. None instead of the pair:
        nothing to imagine this time (a robot model before its first fit; Dreamer when no
        update of its world model gave new posterior states), so this real step is
        followed by no hypothetical experience."""
        ...

    @abc.abstractmethod
    def predict(self, lanes: np.ndarray, states, actions, rng: np.random.Generator):
        """Step 4, hypothetical: ``(r, x', known)``; ``known`` is False where the model has
        no answer (an unvisited table entry), and that experience teaches nothing."""
        ...

    # -- optional capabilities ----------------------------------------------------------
    def end_trial(self, lanes: np.ndarray) -> None:
        """A trial of these lanes ended: learning that is due then (the §4 network trains
        on the trial's stored tuples). Default: nothing."""

    def is_terminal(self, states) -> np.ndarray:
        """Whether predicted states end their branch of a k-step rollout (MBPO: the known
        termination function, the goal cell). Default: never."""
        return np.zeros(np.shape(states)[:-1], dtype=bool)

    def rewards_all_zero(self, lanes: np.ndarray) -> np.ndarray:
        """Per lane: True when the model provably predicts reward 0 everywhere (skip-idle
        planning). Default: False, "cannot tell"."""
        return np.zeros(len(lanes), dtype=bool)

    def predict_every_action(self, lanes: np.ndarray, states, rng: np.random.Generator):
        """Step 4 for every one of the ``n_actions`` actions at once: ``(r, x', known)``,
        each of shape ``states.shape + (n_actions,)``, for ``lanes`` of shape ``states.shape``.
        Default: ``predict`` once per action."""
        if self.n_actions < 1:
            raise TypeError(f"{type(self).__name__} answers for continuous actions; "
                            "predict_every_action needs n_actions >= 1")
        answers = [self.predict(lanes, states, np.full(np.shape(states), b, dtype=np.intp), rng)
                   for b in range(self.n_actions)]
        return tuple(np.stack(part, axis=-1) for part in zip(*answers))


@dataclass
class Rollout:
    """One hypothetical experience, ``rollout_length`` steps long (1 in the report, k in
    MBPO, H in Dreamer): per step the states, actions, rewards, next states and
    ``valid``, the branches still going that the model could answer (None: all)."""

    steps: list = field(default_factory=list)

    def add(self, x, a, r, x_next, valid) -> None:
        self.steps.append((x, a, r, x_next, valid))


class Learner(abc.ABC):
    """The evaluation function and its policy (report: Q-hat and the Boltzmann choice)."""

    n_lanes: int

    @abc.abstractmethod
    def act(self, lanes: np.ndarray, states, hypothetical: bool = False):
        """Step 3: an action for each state (real, or inside a hypothetical rollout)."""
        ...

    @abc.abstractmethod
    def update(self, lanes: np.ndarray, states, actions, rewards, next_states, mask=None,
               hypothetical: bool = False) -> None:
        """Step 5, eq. (1) in the report: learn from one experience per lane; ``mask``
        leaves out the entries that are False."""
        ...

    # -- optional capabilities ----------------------------------------------------------
    def update_rollout(self, lanes: np.ndarray, rollout: Rollout) -> None:
        """Step 5 for a whole hypothetical rollout, once it has ended. Default: ``update``
        on each step in order, which is the report's per-experience eq. (1) (a rollout's
        actions never depend on its own updates: the model answers, the learner learns).
        Dreamer overrides it: one actor-critic step on the lambda-returns of the rollout."""
        # DEVIATION (exact here): the report updates after each hypothetical experience; a
        # rollout's steps are learned from once it has ended, which is the same for every
        # learner of the package (a one-step rollout is the report's case)
        for x, a, r, x_next, valid in rollout.steps:
            self.update(lanes, x, a, r, x_next, mask=valid, hypothetical=True)

    def update_sequence(self, lanes: np.ndarray, states, actions, rewards, next_states,
                        n_active: np.ndarray, known=None) -> None:
        """N one-step hypothetical updates whose answers came all at once (a model whose
        starts fix the action): update k uses the prefix ``lanes[:n_active[k]]``, and each
        sees the Q-hat the previous one left. Default: ``update`` N times."""
        for k, m in enumerate(n_active):
            valid = None if known is None else known[k, :m]
            if valid is not None and valid.all():
                valid = None
            self.update(lanes[:m], states[k, :m], actions[k, :m], rewards[k, :m],
                        next_states[k, :m], mask=valid, hypothetical=True)

    def choose_and_update(self, lanes: np.ndarray, states, rewards, next_states, known,
                          n_active: np.ndarray) -> None:
        """N one-step hypothetical experiences from the starts ``states`` (N, lanes), the
        model's answers for every action given at once (``WorldModel.predict_every_action``,
        each (N, lanes, actions)): for k = 0 .. N-1, on the prefix ``lanes[:n_active[k]]``,
        choose an action (step 3), read its answer (step 4) and learn from it (step 5), each
        choice seeing the Q-hat the previous update left -- the report's steps 3-5 in
        order. Default: ``act`` and ``update`` once per step."""
        for k, m in enumerate(n_active):
            sub = lanes[:m]
            a = np.asarray(self.act(sub, states[k, :m], hypothetical=True))
            rows = np.arange(m)
            valid = known[k, rows, a]
            self.update(sub, states[k, :m], a, rewards[k, rows, a], next_states[k, rows, a],
                        mask=None if valid.all() else valid, hypothetical=True)

    def is_zero(self, lanes: np.ndarray) -> np.ndarray:
        """Per lane: True while Q-hat is all 0 (skip-idle planning). Default: False."""
        return np.zeros(len(lanes), dtype=bool)

    def has_diverged(self, lanes: np.ndarray) -> np.ndarray:
        """Per lane: True once Q-hat holds a value that is not finite (NaN or infinite),
        which no later update can undo; the loop then stops the lane's run at the end of
        its trial (``DynaResult.stopped``). Default: False (a lookup table's values stay
        bounded by the rewards)."""
        return np.zeros(len(lanes), dtype=bool)
