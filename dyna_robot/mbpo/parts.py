"""MBPO as the three parts of the report's Dyna loop (``dyna.run_dyna``).

=================  ==========================  =======================================
part               report §1 (lookup table)    here
=================  ==========================  =======================================
world              the grid maze               ``RobotWorld``: the pymunk robot
world model        table of (x, a) -> (r, x')  ``EnsembleModel``: the Gaussian ensemble
step 2 (starts)    a random visited state      ``rollout_batch`` states of the real buffer
step 4 (answer)    the table's entry           a sample of a random elite; k steps long
learner, step 5    eq. (1) on Q-hat            ``SACLearner``: store, then G SAC updates
=================  ==========================  =======================================

One lane (one run) per process: seeds run side by side as processes (``sweep``), not as
lanes, because a run is a few networks and a lane axis over them would buy nothing.
"""

from __future__ import annotations

import numpy as np
import torch

from ..robot.ensemble import ProbabilisticEnsemble
from ..robot.replay import ReplayBuffer
from .sac import SAC


class RobotWorld:
    """The robot maze (state observations) as the loop's stateful world, one lane.

    Keeps the statistics of the trial in progress (return, bumps) and of finished trials.
    Its random draws come from the environment's own seeded generator, not the loop's.
    """

    stateful = True

    def __init__(self, config, seed: int):
        self.env = config.make_env()
        self.env.reset(seed=seed)
        maze = self.env.world.maze
        self.n_rows, self.n_cols = maze.shape
        self.goal = maze.goal
        self.episode_return, self.finished = 0.0, []  # finished: (return, success, steps)
        self._steps, self._reached = 0, False

    def reset(self, n: int, lanes=None) -> np.ndarray:
        if n != 1:
            raise ValueError("RobotWorld runs one lane")
        if self._steps > 0:  # the loop resets when a trial ends: record it
            self.finished.append((self.episode_return, self._reached, self._steps))
        obs, _ = self.env.reset()
        self.episode_return, self._steps, self._reached = 0.0, 0, False
        return self._lane(obs)

    def step(self, x, a, rng, lanes=None):
        obs, reward, terminated, _, info = self.env.step(np.asarray(a, dtype=np.float64)[0])
        self.episode_return += reward
        self._steps += 1
        self._reached = bool(terminated)
        return self._lane(obs), np.array([reward]), np.array([terminated])

    @staticmethod
    def _lane(obs: np.ndarray) -> np.ndarray:
        """An observation as the loop's one-lane array: states in float64, images kept uint8."""
        return obs[None] if obs.dtype == np.uint8 else obs[None].astype(np.float64)

    def is_terminal(self, obs) -> np.ndarray:
        """The known termination function: the robot's centre is in G's cell (MBPO
        terminates hypothetical branches by such a function of the predicted state)."""
        floor = torch.floor if isinstance(obs, torch.Tensor) else np.floor  # planners pass tensors
        obs = obs if isinstance(obs, torch.Tensor) else np.asarray(obs)
        row = floor(obs[..., 1] * self.n_rows)
        col = floor(obs[..., 0] * self.n_cols)
        return (row == self.goal[0]) & (col == self.goal[1])

    def state_dict(self) -> dict:
        return {"rng": self.env.np_random.bit_generator.state, "finished": list(self.finished)}

    def load_state_dict(self, state: dict) -> None:
        self.env.np_random.bit_generator.state = state["rng"]
        self.env.world.rng = self.env.np_random
        self.finished = [tuple(f) for f in state["finished"]]


class SACLearner:
    """The loop's learner: real and hypothetical experience go to separate buffers, and
    every real step is followed by G SAC updates on batches that mix them (``real_ratio``).

    Before ``init_steps`` real steps it acts uniformly at random and does not learn.
    """

    n_lanes = 1

    def __init__(self, config, obs_dim: int, act_dim: int, seed: int, is_terminal):
        self.config, self.is_terminal = config, is_terminal
        self.device = torch.device(config.device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        init = torch.Generator().manual_seed(seed + 1)
        self.sac = SAC(obs_dim, act_dim, hidden=config.sac_hidden, layers=config.sac_layers,
                       lr=config.sac_lr, gamma=config.gamma, tau=config.tau,
                       target_entropy=config.target_entropy, init_alpha=config.init_alpha,
                       generator=init).to(self.device)
        self.rng = np.random.default_rng(seed + 2)  # minibatch draws
        self.real = ReplayBuffer(config.replay_size, obs_dim, act_dim)
        k_max = config.rollout_max_length
        capacity = config.rollout_batch * k_max * config.epoch_length * config.model_retain_epochs
        self.model_buffer = ReplayBuffer(capacity if config.use_model else 1, obs_dim, act_dim)
        self.act_dim = act_dim
        self.real_steps, self.updates = 0, 0
        self.last_losses: dict = {}

    def _tensor(self, a) -> torch.Tensor:
        return torch.as_tensor(np.asarray(a), dtype=torch.float32, device=self.device)

    @torch.no_grad()
    def act(self, lanes, x) -> np.ndarray:
        """Step 3: an action sampled from the policy (uniform while exploring)."""
        x = np.asarray(x)
        flat = x.reshape(-1, x.shape[-1])
        if self.real_steps < self.config.init_steps:
            a = torch.rand((len(flat), self.act_dim), generator=self.generator, device=self.device) * 2 - 1
        else:
            a, _ = self.sac.actor.sample(self._tensor(flat), self.generator)
        return a.cpu().numpy().astype(np.float64).reshape(x.shape[:-1] + (self.act_dim,))

    @torch.no_grad()
    def mean_action(self, obs) -> np.ndarray:
        return self.sac.actor.mean_action(self._tensor(obs)).cpu().numpy().astype(np.float64)

    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical: bool = False):
        """Step 5. Hypothetical experience is stored for later batches; a real one is stored
        and then the policy learns (G updates) -- the continuous counterpart of eq. (1)."""
        x, a, r, x_next = (np.asarray(v) for v in (x, a, r, x_next))
        obs_dim = x.shape[-1]
        x, a = x.reshape(-1, obs_dim), a.reshape(-1, self.act_dim)
        r, x_next = r.reshape(-1), x_next.reshape(-1, obs_dim)
        if mask is not None:
            keep = np.asarray(mask).reshape(-1)
            x, a, r, x_next = x[keep], a[keep], r[keep], x_next[keep]
        terminal = self.is_terminal(x_next)
        if hypothetical:
            self.model_buffer.add(x, a, r, x_next, terminal)
            return
        self.real.add(x, a, r, x_next, terminal)
        self.real_steps += 1
        if self.real_steps < self.config.init_steps:
            return
        for _ in range(self.config.updates_per_step):
            self.last_losses = self.sac.update(self._batch(), self.generator)
            self.updates += 1

    def _batch(self) -> dict[str, torch.Tensor]:
        """``real_ratio`` of the batch from real experience, the rest hypothetical (all
        real while the model buffer is empty, and always for model-free SAC)."""
        n = self.config.sac_batch_size
        n_real = n if len(self.model_buffer) == 0 else int(round(n * self.config.real_ratio))
        parts = [self.real.sample(n_real, self.rng)]
        if n_real < n:
            parts.append(self.model_buffer.sample(n - n_real, self.rng))
        batch = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        return {k: self._tensor(v.astype(np.float32)) for k, v in batch.items()}

    def is_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        return {"sac": self.sac.state_dict(), "optimizers": self.sac.optimizer_state_dict(),
                "generator": self.generator.get_state(), "rng": self.rng.bit_generator.state,
                "real": self.real.state_dict(), "model_buffer": self.model_buffer.state_dict(),
                "real_steps": self.real_steps, "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.sac.load_state_dict(state["sac"])
        self.sac.load_optimizer_state_dict(state["optimizers"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.real.load_state_dict(state["real"])
        self.model_buffer.load_state_dict(state["model_buffer"])
        self.real_steps, self.updates = int(state["real_steps"]), int(state["updates"])


class EnsembleModel:
    """The loop's world model: the ensemble, refitted to the real buffer every
    ``model_train_freq`` real steps; hypothetical starts are real states; answers are
    samples of a random elite; branches stop where the elites disagree too much."""

    def __init__(self, config, obs_dim: int, act_dim: int, seed: int, real: ReplayBuffer):
        self.config, self.real = config, real
        self.device = torch.device(config.device)
        init = torch.Generator().manual_seed(seed + 3)
        self.ensemble = ProbabilisticEnsemble(
            obs_dim, act_dim, members=config.ensemble_size, elites=config.n_elites,
            hidden=config.model_hidden, layers=config.model_layers, lr=config.model_lr,
            generator=init).to(self.device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed + 4)
        self.rng = np.random.default_rng(seed + 5)  # holdout splits, bootstraps, starts
        self.observed = 0
        self.last_fit = None  # ensemble.FitReport of the latest fit
        self.fits = 0
        # disagreement of every hypothetical step, summed per rollout depth since the last
        # time the driver read it (``take_disagreement``)
        self._depth = 0
        self._disagreement_sum = np.zeros(64)
        self._disagreement_count = np.zeros(64)

    def observe(self, lanes, x, a, r, x_next) -> None:
        """A real step happened (the learner has stored it): refit when one is due."""
        self.observed += 1
        if self.observed >= max(self.config.init_steps, 2) and self.observed % self.config.model_train_freq == 0:
            self.fit()

    def fit(self) -> None:
        data = self.real.all()
        self.last_fit = self.ensemble.fit(
            data["obs"], data["act"], data["reward"], data["next_obs"], self.rng,
            batch_size=self.config.model_batch_size, holdout_ratio=self.config.holdout_ratio,
            patience=self.config.model_patience, max_epochs=self.config.model_max_epochs)
        self.fits += 1

    def sample_starts(self, lanes, n: int, rng):
        """Step 2: ``rollout_batch`` states of the real buffer per hypothetical experience,
        shape (n, 1, batch, obs_dim); none before the first fit."""
        batch = self.config.rollout_batch if self.ensemble.trained else 0
        idx = self.rng.integers(0, max(len(self.real), 1), size=(n, 1, batch))
        self._depth = 0
        return self.real.obs[idx].astype(np.float64), None

    def predict(self, lanes, x, a, rng):
        """Step 4: the next state and reward of each branch from a random elite, and
        ``known``: False where the elites disagree more than ``max_disagreement``."""
        shape = x.shape[:-1]
        obs = torch.as_tensor(x.reshape(-1, x.shape[-1]), dtype=torch.float32, device=self.device)
        act = torch.as_tensor(a.reshape(-1, a.shape[-1]), dtype=torch.float32, device=self.device)
        if len(obs) == 0:
            return np.zeros(shape), x.copy(), np.ones(shape, dtype=bool)
        next_obs, reward, disagreement = self.ensemble.step(obs, act, self.generator)
        disagreement = disagreement.cpu().numpy().astype(float)
        depth = min(self._depth, len(self._disagreement_sum) - 1)
        self._disagreement_sum[depth] += disagreement.sum()
        self._disagreement_count[depth] += len(disagreement)
        self._depth += 1
        limit = self.config.max_disagreement
        known = np.ones(len(disagreement), dtype=bool) if limit is None else disagreement <= limit
        return (reward.cpu().numpy().astype(np.float64).reshape(shape),
                next_obs.cpu().numpy().astype(np.float64).reshape(x.shape), known.reshape(shape))

    def take_disagreement(self) -> list:
        """Mean disagreement per rollout depth since the last call (NaN where none)."""
        with np.errstate(invalid="ignore"):
            means = self._disagreement_sum / self._disagreement_count
        self._disagreement_sum[:] = 0.0
        self._disagreement_count[:] = 0.0
        return means.tolist()

    def rewards_all_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        return {"ensemble": self.ensemble.state_dict(), "optimizer": self.ensemble.optimizer.state_dict(),
                "trained": self.ensemble.trained, "generator": self.generator.get_state(),
                "rng": self.rng.bit_generator.state, "observed": self.observed, "fits": self.fits}

    def load_state_dict(self, state: dict) -> None:
        self.ensemble.load_state_dict(state["ensemble"])
        self.ensemble.optimizer.load_state_dict(state["optimizer"])
        self.ensemble.trained = bool(state["trained"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.observed, self.fits = int(state["observed"]), int(state["fits"])


class SimulatorModel:
    """A perfect world model: the pymunk simulator answers each hypothetical step from the
    predicted state (``RobotMaze.place``), with the world's own noise. Starts as the
    ensemble's: states of the real buffer. Nothing to learn, nothing to disagree on."""

    def __init__(self, config, real: ReplayBuffer, seed: int):
        self.config, self.real = config, real
        self.env = config.make_env()
        self.env.reset(seed=seed + 6)
        self.world = self.env.world
        self.rng = np.random.default_rng(seed + 5)
        self.fits, self.last_fit = 0, None

    def observe(self, lanes, x, a, r, x_next) -> None:
        pass

    def sample_starts(self, lanes, n: int, rng):
        batch = self.config.rollout_batch if len(self.real) >= max(self.config.init_steps, 1) else 0
        idx = self.rng.integers(0, max(len(self.real), 1), size=(n, 1, batch))
        return self.real.obs[idx].astype(np.float64), None

    def predict(self, lanes, x, a, rng):
        shape = x.shape[:-1]
        flat_x, flat_a = x.reshape(-1, x.shape[-1]), a.reshape(-1, a.shape[-1])
        rewards, next_obs = np.zeros(len(flat_x)), np.zeros_like(flat_x)
        w, speed = self.world, self.world.top_speed
        for i, (obs, act) in enumerate(zip(flat_x, flat_a)):
            w.place(obs[0] * w.n_cols, obs[1] * w.n_rows, obs[2] * speed, obs[3] * speed)
            _, rewards[i], _, _ = w.step(act)
            next_obs[i] = self.env._observation()
        return rewards.reshape(shape), next_obs.reshape(x.shape), np.ones(shape, dtype=bool)

    def take_disagreement(self) -> list:
        return [float("nan")]

    def rewards_all_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "world_rng": self.world.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.world.rng.bit_generator.state = state["world_rng"]


class NoModel:
    """The world model switched off: nothing is learned, no hypothetical experience."""

    def observe(self, lanes, x, a, r, x_next) -> None:
        pass

    def sample_starts(self, lanes, n, rng):
        raise RuntimeError("model-free SAC plans nothing: run it with n_hypothetical=0")

    def predict(self, lanes, x, a, rng):
        raise RuntimeError("model-free SAC has no world model")

    def rewards_all_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass
