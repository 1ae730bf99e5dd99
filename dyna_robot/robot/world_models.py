"""The world models that MBPO and MPC share, as the Dyna loop's ``WorldModel`` part:
the learned ensemble, a perfect model (the simulator itself) and none (model-free SAC).

All three read the *real buffer* (the robot's file of stored tuples, report §4), which
the learner fills; it is handed to them when the agent is built.
"""

from __future__ import annotations

import numpy as np
import torch

from .parts import RobotModel
from ..seeding import integer_seeds, numpy_generator, torch_generator
from ..worlds.robot_env import maze_world
from .ensemble import ProbabilisticEnsemble
from .replay import ReplayBuffer
from .simulators import placer_for


class EnsembleModel(RobotModel):
    """The probabilistic ensemble, refitted to the real buffer every
    ``model_train_freq`` real steps; hypothetical starts are ``rollout_batch`` real
    states; answers are samples of a random elite; a branch stops at G (the world's known
    termination function) or where the elites disagree more than ``max_disagreement``."""

    def __init__(self, config, obs_dim: int, act_dim: int, streams: dict, real: ReplayBuffer,
                 is_terminal, *, rollout_batch: int = 0, max_disagreement: float | None = None):
        self.config, self.real, self._is_terminal = config, real, is_terminal
        self.rollout_batch, self.max_disagreement = rollout_batch, max_disagreement
        self.device = torch.device(config.device)
        self.ensemble = ProbabilisticEnsemble(
            obs_dim, act_dim, members=config.ensemble_size, elites=config.n_elites,
            hidden=config.model_hidden, layers=config.model_layers, lr=config.model_lr,
            generator=torch_generator(streams["model_init"])).to(self.device)
        self.generator = torch_generator(streams["model_sample"], self.device)
        self.rng = numpy_generator(streams["model_data"])  # holdout splits, bootstraps, starts
        self.observed = 0
        self.last_fit = None  # ensemble.FitReport of the latest fit
        self.fits = 0
        # disagreement of every hypothetical step, summed per rollout depth since the last
        # time the driver read it (``take_disagreement``)
        self._depth = 0
        self._disagreement_sum = np.zeros(64)
        self._disagreement_count = np.zeros(64)

    def observe(self, lanes, x, a, r, x_next, terminated=None) -> None:
        """A real step happened (the learner has stored it): the ensemble LEARNS -- it is
        refitted to the whole real buffer -- when a fit is due."""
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
        shape (n, 1, batch, obs_dim); None before the first fit (an untrained ensemble
        would imagine noise), so the loop imagines nothing then."""
        if not self.ensemble.trained or self.rollout_batch == 0:
            return None
        idx = self.rng.integers(0, len(self.real), size=(n, 1, self.rollout_batch))
        self._depth = 0
        return self.real.obs[idx].astype(np.float64), None

    def predict(self, lanes, x, a, rng):
        """Step 4: the next state and reward of each branch from a random elite, and
        ``known``: False where the elites disagree more than ``max_disagreement``."""
        shape = x.shape[:-1]
        obs = torch.as_tensor(x.reshape(-1, x.shape[-1]), dtype=torch.float32, device=self.device)
        act = torch.as_tensor(a.reshape(-1, a.shape[-1]), dtype=torch.float32, device=self.device)
        next_obs, reward, disagreement = self.ensemble.step(obs, act, self.generator)
        disagreement = disagreement.cpu().numpy().astype(float)
        depth = min(self._depth, len(self._disagreement_sum) - 1)
        self._disagreement_sum[depth] += disagreement.sum()
        self._disagreement_count[depth] += len(disagreement)
        self._depth += 1
        limit = self.max_disagreement
        known = np.ones(len(disagreement), dtype=bool) if limit is None else disagreement <= limit
        return (reward.cpu().numpy().astype(np.float64).reshape(shape),
                next_obs.cpu().numpy().astype(np.float64).reshape(x.shape), known.reshape(shape))

    def is_terminal(self, states) -> np.ndarray:
        """A predicted state in G's cell ends its branch (MBPO's known termination)."""
        return self._is_terminal(states)

    def take_disagreement(self) -> list:
        """Mean disagreement per rollout depth since the last call (NaN where none)."""
        with np.errstate(invalid="ignore"):
            means = self._disagreement_sum / self._disagreement_count
        self._disagreement_sum[:] = 0.0
        self._disagreement_count[:] = 0.0
        return means.tolist()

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


class SimulatorModel(RobotModel):
    """A perfect world model: the task's own simulator answers each hypothetical step from
    the predicted state (``simulators.placer_for``: the robot maze, Pendulum,
    InvertedPendulum), with the world's own noise. Starts as the ensemble's: states of the
    real buffer. Nothing to learn, nothing to disagree on."""

    def __init__(self, config, streams: dict, real: ReplayBuffer, is_terminal, *,
                 rollout_batch: int):
        self.config, self.real, self._is_terminal = config, real, is_terminal
        self.rollout_batch = rollout_batch
        self.env = config.make_env()
        self.place = placer_for(self.env)
        self.env.reset(seed=integer_seeds(streams["simulator"], 1)[0])
        self.maze = maze_world(self.env)  # the robot maze's pymunk world (None: another task)
        self.rng = numpy_generator(streams["model_data"])

    def observe(self, lanes, x, a, r, x_next, terminated=None) -> None:
        """Nothing to learn: the simulator is the world."""

    def sample_starts(self, lanes, n: int, rng):
        """As the ensemble's, from ``init_steps`` real steps on (None before: the learner
        acts at random then, as with the ensemble before its first fit)."""
        if len(self.real) < max(self.config.init_steps, 1) or self.rollout_batch == 0:
            return None
        idx = self.rng.integers(0, len(self.real), size=(n, 1, self.rollout_batch))
        return self.real.obs[idx].astype(np.float64), None

    def predict(self, lanes, x, a, rng):
        shape = x.shape[:-1]
        flat_x, flat_a = x.reshape(-1, x.shape[-1]), a.reshape(-1, a.shape[-1])
        rewards, next_obs = np.zeros(len(flat_x)), np.zeros_like(flat_x)
        for i, (obs, act) in enumerate(zip(flat_x, flat_a)):
            self.place(self.env, obs)
            if self.maze is not None:  # the maze steps its world directly (no wrappers: fast)
                _, rewards[i], _, _ = self.maze.step(act)
                next_obs[i] = self.env.unwrapped.observation()
            else:  # through the wrappers, so the action is rescaled as the real one is;
                # the time limit's truncation is ignored: a branch is one step of the task
                next_obs[i], rewards[i], _, _, _ = self.env.step(act.astype(np.float32))
        return rewards.reshape(shape), next_obs.reshape(x.shape), np.ones(shape, dtype=bool)

    def is_terminal(self, states) -> np.ndarray:
        return self._is_terminal(states)

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state,
                "world_rng": self.env.unwrapped.np_random.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.env.unwrapped.np_random.bit_generator.state = state["world_rng"]
        if self.maze is not None:  # the maze draws its noise from the env's generator
            self.maze.rng = self.env.unwrapped.np_random


class NoModel(RobotModel):
    """The world model switched off: nothing is learned, no hypothetical experience."""

    def observe(self, lanes, x, a, r, x_next, terminated=None) -> None:
        """Nothing to learn."""

    def sample_starts(self, lanes, n, rng):
        raise RuntimeError("model-free SAC plans nothing: run it with n_hypothetical=0")

    def predict(self, lanes, x, a, rng):
        raise RuntimeError("model-free SAC has no world model")

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass
