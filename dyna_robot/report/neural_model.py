"""The neural-network world model inside the Dyna loop (report §4).

"While the robot is moving around in the world during an actual trial, each state,
action, next state tuple is stored to a file. When the robot has found the goal state,
the trial ends. Before planning begins, the system recalls each ... tuple and after
preprocessing uses this tuple as a training sample to the network. ... Once the world
model has been trained, the planning routine is executed. The planning routine sends
the network a tuple specifying the current state and action ... The network returns the
next state and the reward." (report §4)

``NeuralWorldModel`` is that model as a part of ``dyna.run_dyna``:

* ``observe`` stores each real transition (and writes it to the experience file);
* ``end_trial`` trains the network on the trial's transitions, pattern by pattern, each
  shown once ("it is sufficient to show each training sample to the network once"), or,
  as an option, on all stored transitions until an error criterion is met;
* ``predict`` answers for any (state, action), tried or not: this is where the network
  generalizes, which a lookup table cannot (§4, second paragraph).

The network does not change while the robot plans, so after each training the model
asks it once for every (state, action) of the maze and answers planning queries from
that table of answers: the same answers, without a forward pass per query.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..loop_parts import WorldModel
from .encodings import Representation
from .experience import TransitionLog, truncate_transitions
from .mlp import INIT_RANGE, BackpropNetwork
from .model_fitting import state_action_pairs
from .table_model import HypotheticalStarts

TRAINING_RULES = ("once", "until")
ROW_RULES = ("distinct", "all")
# what the momentum term holds when a training starts (report §4.2 names MOM, not this)
MOMENTUM_BETWEEN = ("kept", "reset")
# why a cyclic training ended, per lane and training (``training_log``)
STOPPED_BY = ("criterion", "plateau", "cap")


class NeuralWorldModel(WorldModel):
    """A backprop network as the world model, one per lane (report §4.1-4.2).

    Parameters
    ----------
    world:
        The grid world; its maze fixes the encodings, its rewards the decoded rewards.
    n_lanes, rng:
        Independent runs, and the generator for the initial weights.
    representation, hidden, eta, momentum:
        The network of §4.2; the defaults are the report's final design.
    units, input_scale, init_range:
        What the report leaves open (``encodings``, ``mlp``): the sigmoid units' function
        and target coding ("tanh", ±1: the package's; "logistic", 0/1; "logistic_0.1_0.9"),
        the analog inputs' scale ("unit" [0, 1], the package's; "bipolar" [-1, 1]; "raw"
        cell indices), the initial weights' half-range (0.5, the package's).
    momentum_between:
        "kept" (the package's): the momentum term carries the last change of one training
        into the first step of the next, as one network trained on and on would; "reset":
        each training (after each trial) starts with no momentum. DEVIATION (the report
        is silent): "kept" is ours.
    training:
        "once": after each trial, each of its transitions is shown once (the report's
        final algorithm). "until": the stored transitions are shown cyclically until the
        training miss is at most ``criterion``, or (with ``patience``) it has not fallen
        by ``min_gain`` for ``patience`` cycles, or ``max_cycles`` is reached (§4: "shown
        to the network cyclically until some error criteria is met").
    rows:
        What "until" cycles over: "all" (the default), every stored row, repeats included,
        as the report stores them -- the repeats are the majority vote that noisy outcomes
        need (three noisy "moved" rows against one "bump" row at a wall); "distinct", each
        distinct stored transition once (an earlier choice of ours, kept as an option).
    patience, min_gain:
        The plateau criterion of "until": a lane stops when its training miss has not
        fallen by at least ``min_gain`` (a share of the rows) in ``patience`` cycles.
        None: only ``criterion`` and ``max_cycles`` end training. Why each training ended
        is kept in ``training_log`` (so how often the cap decided can be reported).
    experience_path:
        The experience file (CSV, see ``experience.py``); None keeps the tuples in memory.
    """

    def __init__(self, world, n_lanes: int, rng: np.random.Generator, *, representation: int = 4,
                 hidden=(5,), eta: float = 0.05, momentum: float = 0.5, training: str = "once",
                 criterion: float = 0.0, max_cycles: int = 50, rows: str = "all",
                 patience: int | None = None, min_gain: float = 0.005,
                 experience_path: str | Path | None = None, units: str = "tanh",
                 input_scale: str = "unit", init_range: float = INIT_RANGE,
                 momentum_between: str = "kept"):
        if training not in TRAINING_RULES:
            raise ValueError(f"training must be one of {TRAINING_RULES}, got {training!r}")
        if rows not in ROW_RULES:
            raise ValueError(f"rows must be one of {ROW_RULES}, got {rows!r}")
        if max_cycles < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        if momentum_between not in MOMENTUM_BETWEEN:
            raise ValueError(f"momentum_between must be one of {MOMENTUM_BETWEEN}, "
                             f"got {momentum_between!r}")
        if patience is not None and patience < 1:
            raise ValueError(f"patience must be >= 1 or None, got {patience}")
        self.world = world
        self.n_lanes = n_lanes
        self.n_rows, self.n_cols = world.maze.shape
        self.rep = Representation(representation, self.n_rows, self.n_cols,
                                  goal_reward=world.goal_reward, bump_reward=world.bump_reward,
                                  units=units, input_scale=input_scale)
        self.net = BackpropNetwork(self.rep.n_inputs, hidden, self.rep.n_outputs, n_lanes, rng,
                                   eta=eta, momentum=momentum,
                                   linear_outputs=self.rep.linear_outputs,
                                   units=self.rep.unit_function, init_range=init_range)
        self.momentum_between = momentum_between
        self.training, self.criterion, self.max_cycles = training, float(criterion), max_cycles
        self.rows, self.patience, self.min_gain = rows, patience, float(min_gain)
        # one entry per cyclic training: {"lanes", "cycles", "stopped_by"} (arrays per lane)
        self.training_log: list[dict] = []
        self.n_actions = world.n_actions  # it answers for the world's four moves
        # report §1 step 2, "a random state": the network answers for any state
        self.starts = HypotheticalStarts(n_lanes, world.n_states, world.n_actions, "any_state",
                                         world.nonterminal_states)
        self.pair_states, self.pair_actions = state_action_pairs(world)
        y, x = np.divmod(self.pair_states, self.n_cols)
        self._pair_inputs = self.rep.encode_inputs(x, y, self.pair_actions)
        self.trial = np.zeros(n_lanes, dtype=np.intp)  # trials finished, per lane
        self._step = np.zeros(n_lanes, dtype=np.intp)
        # the tuples (x, a, r, x') as rows of float arrays (states and actions are whole
        # numbers, exact in a float): the current trial's in one buffer, a row per real
        # step (one array write per step, where a list per lane cost a Python loop over
        # the lanes), every finished trial's per lane, with their network patterns
        # encoded once (a training "until" shows all of them after every trial)
        self._trial_buf = np.zeros((n_lanes, 256, 4))
        self._trial_len = np.zeros(n_lanes, dtype=np.intp)
        self._stored = [np.zeros((0, 4)) for _ in range(n_lanes)]
        self._stored_patterns = [self._patterns(np.zeros((0, 4))) for _ in range(n_lanes)]
        self.last_trial_rows = [np.zeros((0, 4)) for _ in range(n_lanes)]  # of the trial finished last
        self.experience_path = None if experience_path is None else Path(experience_path)
        # opened at the first real step (a new file), or by ``load_state_dict`` (appending
        # to the file of the interrupted run): building a model never erases a file
        self._log = None
        # the network's answer for every (state, action); G's row stays "stay, reward 0"
        self.next_state = np.tile(np.arange(world.n_states)[None, :, None], (n_lanes, 1, world.n_actions))
        self.reward = np.zeros((n_lanes, world.n_states, world.n_actions))
        self._refresh(np.arange(n_lanes), self.net)

    # -- the Dyna loop's model protocol ----------------------------------------------
    def observe(self, lanes, states, actions, rewards, next_states, terminated=None):
        """Store one real transition per lane, and write it to the experience file."""
        lanes = np.asarray(lanes, dtype=np.intp)
        row = self._trial_len[lanes]
        if len(row) and row.max() >= self._trial_buf.shape[1]:  # a long trial: twice the room
            grown = np.zeros((self.n_lanes, 2 * self._trial_buf.shape[1], 4))
            grown[:, :self._trial_buf.shape[1]] = self._trial_buf
            self._trial_buf = grown
        self._trial_buf[lanes, row] = np.stack(
            [np.asarray(v, dtype=float) for v in (states, actions, rewards, next_states)], axis=1)
        self._trial_len[lanes] += 1
        if self.experience_path is not None:
            if self._log is None:
                self._log = TransitionLog(self.experience_path, shape=self.world.maze.shape)
            y, x = np.divmod(states, self.n_cols)
            y2, x2 = np.divmod(next_states, self.n_cols)
            self._log.write(lanes, self.trial[lanes], self._step[lanes], x, y, actions, rewards, x2, y2)
        self._step[lanes] += 1

    def end_trial(self, lanes):
        """The trial ended for ``lanes``: train their networks on its transitions (§4)."""
        lanes = np.asarray(lanes, dtype=np.intp)
        batches = []
        for lane in lanes:
            new = self._trial_buf[lane, :self._trial_len[lane]].copy()
            self._trial_len[lane] = 0
            self.last_trial_rows[lane] = new
            x_new, t_new = self._patterns(new)
            self._stored[lane] = np.concatenate([self._stored[lane], new])
            x_old, t_old = self._stored_patterns[lane]
            self._stored_patterns[lane] = (np.concatenate([x_old, x_new]),
                                           np.concatenate([t_old, t_new]))
            batches.append((x_new, t_new) if self.training == "once" else self._patterns_to_cycle(lane))
        self.trial[lanes] += 1
        self._step[lanes] = 0
        self._train(lanes, batches)

    @property
    def starts_fix_actions(self) -> bool:
        """The "visited_pair" start rule fixes the action (``WorldModel.starts_fix_actions``)."""
        return self.starts.fixes_actions

    def sample_starts(self, lanes, n: int, rng: np.random.Generator):
        return self.starts.sample(lanes, n, rng)

    def predict(self, lanes, states, actions, rng: np.random.Generator):
        """The network's ``(rewards, next_states, known)``; it answers every pair."""
        return (self.reward[lanes, states, actions], self.next_state[lanes, states, actions],
                np.ones(np.shape(states), dtype=bool))

    def rewards_all_zero(self, lanes) -> np.ndarray:
        """True where every answer the model would give has reward 0 (then planning
        cannot change a Q-hat that is all 0)."""
        return ~self.reward[lanes].any(axis=(1, 2))

    # -- learning ---------------------------------------------------------------------
    def _patterns(self, rows):
        rows = np.asarray(rows, dtype=float).reshape(-1, 4)
        s, a, r, s2 = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2], rows[:, 3].astype(int)
        y, x = np.divmod(s, self.n_cols)
        y2, x2 = np.divmod(s2, self.n_cols)
        return self.rep.encode_inputs(x, y, a), self.rep.encode_targets(x, y, a, r, x2, y2)

    def _rows_to_cycle(self, stored):
        """What a cyclic training shows, in stored order: every row, or the distinct ones."""
        return list(stored) if self.rows == "all" else self._distinct(stored)

    def _patterns_to_cycle(self, lane):
        """The (inputs, targets) of ``_rows_to_cycle`` for a lane's stored rows; for "all"
        the patterns encoded as each trial ended (the same numbers, not encoded again)."""
        if self.rows == "all":
            return self._stored_patterns[lane]
        return self._patterns(self._rows_to_cycle(self._stored_rows[lane]))

    @staticmethod
    def _distinct(rows):
        """The distinct transitions among ``rows``, in the order first seen (``rows=
        "distinct"``: each outcome weighed once, whatever its count; no experiment uses it)."""
        if not rows:
            return rows
        array = np.asarray(rows, dtype=float)
        _, first = np.unique(array, axis=0, return_index=True)
        return [rows[i] for i in np.sort(first)]

    def _train(self, lanes, batches):
        """``batches``: per lane, its (inputs, targets) patterns in the order shown."""
        lengths = np.array([len(b_x) for b_x, _ in batches])
        if lengths.max(initial=0) == 0:
            return
        n = lengths.max()
        x = np.zeros((len(lanes), n, self.rep.n_inputs))
        t = np.zeros((len(lanes), n, self.rep.n_outputs))
        for i, (b_x, b_t) in enumerate(batches):
            x[i, :len(b_x)], t[i, :len(b_t)] = b_x, b_t
        net = self.net.select(lanes)  # train only the lanes whose trial ended
        if self.momentum_between == "reset":  # this training starts with no momentum
            net.reset_momentum()
        if self.training == "once":  # pattern by pattern, in the order they were stored
            net.train_sequence(x, t, active=np.arange(n)[None, :] < lengths[:, None])
        elif self.rep.number != 1:  # binary outputs, rounded at the midpoint: compiled
            cycles, stopped = net.train_until(x, t, lengths, max_cycles=self.max_cycles,
                                              criterion=self.criterion, patience=self.patience,
                                              min_gain=self.min_gain)
            self._log_training(lanes, lengths, cycles, stopped)
        else:
            self._train_until_numpy(net, lanes, x, t, lengths)
        self.net.assign(lanes, net)
        self._refresh(lanes, net)

    def _log_training(self, lanes, lengths, cycles, stopped):
        trained = lengths > 0
        if trained.any():
            self.training_log.append({"lanes": lanes[trained].copy(), "cycles": cycles[trained],
                                      "stopped_by": np.array([STOPPED_BY[k] for k in stopped[trained]])})

    def _train_until_numpy(self, net, lanes, x, t, lengths):
        """The cyclic training with the miss of ``round_outputs`` (representation 1's analog
        outputs round to grid values, which the compiled loop does not do); the same rules
        as ``BackpropNetwork.train_until``."""
        n = x.shape[1]
        training = lengths > 0
        valid = np.arange(n)[None, :] < lengths[:, None]
        cycles = np.zeros(len(lanes), dtype=np.intp)
        stopped = np.full(len(lanes), STOPPED_BY.index("cap"))
        best = np.full(len(lanes), np.inf)  # the plateau criterion's best miss so far
        since = np.zeros(len(lanes), dtype=np.intp)  # cycles since it last fell by min_gain
        for _ in range(self.max_cycles):
            net.train_sequence(x, t, active=training[:, None] & valid)
            cycles += training
            wrong = (self.rep.round_outputs(net(x)) != t).any(axis=2)
            miss = (wrong & valid).sum(axis=1) / np.maximum(lengths, 1)
            met = training & (miss <= self.criterion)
            stopped[met] = STOPPED_BY.index("criterion")
            training &= ~met
            if self.patience is not None:
                fell = miss < best - self.min_gain
                best = np.where(fell, miss, best)
                since = np.where(fell, 0, since + 1)
                flat = training & (since >= self.patience)
                stopped[flat] = STOPPED_BY.index("plateau")
                training &= ~flat
            if not training.any():
                break
        self._log_training(lanes, lengths, cycles, stopped)

    def _refresh(self, lanes, net):
        """Ask the (just trained) networks of ``lanes`` for every (state, action)."""
        outputs = net(np.broadcast_to(self._pair_inputs, (len(lanes),) + self._pair_inputs.shape))
        y, x = np.divmod(self.pair_states, self.n_cols)
        for i, lane in enumerate(lanes):
            nx, ny, r = self.rep.decode(x, y, self.pair_actions, outputs[i])
            self.next_state[lane, self.pair_states, self.pair_actions] = ny * self.n_cols + nx
            self.reward[lane, self.pair_states, self.pair_actions] = r

    # -- inspection -------------------------------------------------------------------
    def wrong_answers(self) -> np.ndarray:
        """Bool (lanes, states, actions): where the model's answer (next state or reward)
        differs from the deterministic world's; False for G and obstacles."""
        world = self.world
        wrong = np.zeros(self.next_state.shape, dtype=bool)
        s, a = self.pair_states, self.pair_actions
        wrong[:, s, a] = ((self.next_state[:, s, a] != world.next_state[s, a])
                          | (self.reward[:, s, a] != world.reward[s, a]))
        return wrong

    def error_rate(self) -> np.ndarray:
        """Share of the maze's (state, action) pairs the model answers wrongly, per lane."""
        return self.wrong_answers()[:, self.pair_states, self.pair_actions].mean(axis=1)

    def stored_transitions(self) -> np.ndarray:
        """Real transitions stored so far (finished trials), per lane."""
        return np.array([len(rows) for rows in self._stored])

    @property
    def _stored_rows(self) -> list[list[tuple]]:
        """The stored transitions per lane as lists of (x, a, r, x') tuples."""
        return [[(int(s), int(a), float(r), int(s2)) for s, a, r, s2 in rows.tolist()]
                for rows in self._stored]

    @property
    def stored_rows(self) -> tuple[tuple[tuple, ...], ...]:
        """The real transitions (x, a, r, x') stored so far (finished trials), per lane: a
        read-only copy of what the network is trained on."""
        return tuple(tuple(rows) for rows in self._stored_rows)

    # -- saved state (for resuming between trials) --------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        if self._trial_len.any():
            raise RuntimeError("the model's state is saved between trials only")
        state = {f"net_{k}": v for k, v in self.net.state_dict().items()}
        state.update(trial=self.trial.copy(), next_state=self.next_state.copy(),
                     stored_per_lane=self.stored_transitions(),
                     reward=self.reward.copy(),
                     rows_written=np.array(-1 if self.experience_path is None else
                                           0 if self._log is None else self._log.rows_written),
                     training_log=[dict(entry) for entry in self.training_log])
        if self.experience_path is None:  # no file to rebuild the stored tuples from
            state["stored_lane"], state["stored_rows"] = self._flat_stored()
        return state

    def _flat_stored(self):
        lanes = np.repeat(np.arange(self.n_lanes), self.stored_transitions()).astype(np.intp)
        rows = np.concatenate(self._stored).reshape(-1, 4)
        return lanes, rows

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a saved state; with an experience file, the stored tuples are read
        back from it (and rows written after the saved state, by an interrupted trial,
        are dropped: the resumed run writes them again)."""
        self.net.load_state_dict({k[4:]: v for k, v in state.items() if k.startswith("net_")})
        self.trial[:] = state["trial"]
        self.training_log = [dict(entry) for entry in state.get("training_log", [])]
        self.next_state[:] = state["next_state"]
        self.reward[:] = state["reward"]
        self._step[:] = 0
        self._trial_len[:] = 0
        rows_written = int(state["rows_written"])
        if rows_written >= 0:
            if self.experience_path is None:
                raise ValueError("the saved state was taken with an experience file; give "
                                 "the model its experience_path to resume")
            self.close()
            data = truncate_transitions(self.experience_path, rows_written, shape=self.world.maze.shape)
            self._log = TransitionLog(self.experience_path, append=True, shape=self.world.maze.shape)
            s = data["y"] * self.n_cols + data["x"]
            s2 = data["next_y"] * self.n_cols + data["next_x"]
            row_lanes = np.asarray(data["lane"])
            rows = np.stack([s, data["action"], data["reward"], s2], axis=1).astype(float)
        else:
            row_lanes = np.asarray(state["stored_lane"])
            rows = np.asarray(state["stored_rows"], dtype=float).reshape(-1, 4)
        # each lane's rows in the order stored, and their patterns encoded again
        self._stored = [rows[row_lanes == lane] for lane in range(self.n_lanes)]
        self._stored_patterns = [self._patterns(r) for r in self._stored]
        if not np.array_equal(self.stored_transitions(), state["stored_per_lane"]):
            raise ValueError("the experience file's rows per lane do not match the saved state "
                             f"({list(self.stored_transitions())} against "
                             f"{list(state['stored_per_lane'])}): not this run's file")

    def close(self):
        if self._log is not None:
            self._log.close()
            self._log = None

