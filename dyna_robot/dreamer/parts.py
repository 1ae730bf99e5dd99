"""Dreamer as the three parts of the report's Dyna loop (``dyna.run_dyna``).

=================  ==========================  ============================================
part               report §1 (lookup table)    here
=================  ==========================  ============================================
world              the grid maze               ``DreamerWorld``: the pymunk robot, state or
                                               pixel observations
world model        table of (x, a) -> (r, x')  ``DreamerModel``: the RSSM world model; it
                                               learns from replayed sequences
step 2 (starts)    a random visited state      posterior latent states of a replayed batch
step 4 (answer)    the table's entry           the RSSM prior's next latent state and the
                                               reward head's reward; H = 15 steps long
learner, step 5    eq. (1) on Q-hat            ``DreamerLearner``: gathers the H imagined
                                               steps, then one actor-critic update
=================  ==========================  ============================================

Hypothetical states here are latent feature tensors, not observations; they keep the
gradient of the dynamics, so the actor can learn by backpropagating the imagined returns
through the model. Real observations arrive as numpy arrays; ``DreamerLearner.act`` tells
the two apart by type. One lane per process, as MBPO.
"""

from __future__ import annotations

import numpy as np
import torch

from ..mbpo.parts import RobotWorld
from .behavior import ActorCritic
from .replay import SequenceReplay, as_tensors
from .world_model import WorldModel

ACT_DIM = 2


class DreamerWorld(RobotWorld):
    """The robot world of MBPO, with this run's observation (pixels stay uint8)."""

    @property
    def terminated(self) -> bool:
        """Whether the last real step reached G."""
        return self._reached

    def is_terminal(self, x) -> np.ndarray:
        """Imagined branches never stop early: Dreamer learns termination as its
        continuation head, and the returns weight each step by it."""
        return np.zeros(tuple(x.shape[:-1]), dtype=bool)


class DreamerModel:
    """The loop's world model: stores real steps in the sequence replay, and every
    ``train_every`` real steps (after ``init_steps``) takes one world-model update when
    the loop asks for hypothetical starts; the starts are that batch's posterior states."""

    def __init__(self, config, seed: int, world: DreamerWorld):
        self.config, self.world = config, world
        self.device = torch.device(config.device)
        init = torch.Generator().manual_seed(seed + 3)
        self.world_model = WorldModel(config, ACT_DIM, init).to(self.device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed + 4)
        self.rng = np.random.default_rng(seed + 5)  # replay chunks, imagination starts
        capacity = min(config.replay_size, 2 * config.total_steps + 2)
        self.replay = SequenceReplay(capacity, config.obs_shape, config.obs_dtype, ACT_DIM)
        self.observed = 0
        self._open = False  # the current episode's first observation is stored
        self.last_metrics: dict = {}

    def new_trial(self) -> None:
        self._open = False

    def observe(self, lanes, x, a, r, x_next) -> None:
        """A real step: o_t (first of its episode: stored with ``is_first``), then o_{t+1}
        with the action that led to it and the reward received there."""
        if not self._open:
            self.replay.add(x[0], np.zeros(ACT_DIM), 0.0, True, False)
            self._open = True
        self.replay.add(x_next[0], a[0], float(r[0]), False, self.world.terminated)
        self.observed += 1

    def _update_due(self) -> bool:
        c = self.config
        return (self.observed >= max(c.init_steps, 1) and self.observed % c.train_every == 0
                and len(self.replay) >= c.seq_len)

    def batch(self, batch_size: int, length: int) -> dict:
        """A replayed batch as tensors (images stay uint8 until the encoder)."""
        return as_tensors(self.replay.sample(batch_size, length, self.rng), self.device)

    def sample_starts(self, lanes, n: int, rng):
        """Step 2: train the world model on a replayed batch (when due), and return
        ``imagine_starts`` of its posterior states, (n, 1, starts, F); none when not due."""
        c = self.config
        features = self.world_model.rssm.feature_dim
        if n != 1 or not self._update_due():
            return torch.zeros((n, 1, 0, features), device=self.device), None
        self.world_model.requires_grad_(True)
        metrics, posterior = self.world_model.train_step(self.batch(c.batch_size, c.seq_len),
                                                         self.generator)
        self.last_metrics = metrics
        flat = posterior.reshape(-1, features)
        count = min(c.imagine_starts, len(flat))
        pick = torch.randperm(len(flat), generator=self.generator, device=self.device)[:count]
        # imagination reads the model but must not train it: the actor's gradient passes
        # through the dynamics' activations, not into their weights
        self.world_model.requires_grad_(False)
        return flat[pick].reshape(1, 1, count, features), None

    def predict(self, lanes, x, a, rng):
        """Step 4: the prior's next latent state and the predicted reward, with gradients."""
        if x.shape[-2] == 0:  # no update was due: nothing to imagine
            return torch.zeros(tuple(x.shape[:-1])), x, np.ones(tuple(x.shape[:-1]), dtype=bool)
        next_feature, _ = self.world_model.rssm.img_step(x, a, self.generator)
        reward = self.world_model.reward(next_feature)
        return reward, next_feature, np.ones(tuple(x.shape[:-1]), dtype=bool)

    def rewards_all_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        return {"world_model": self.world_model.state_dict(),
                "optimizer": self.world_model.optimizer.state_dict(),
                "model_updates": self.world_model.updates, "generator": self.generator.get_state(),
                "rng": self.rng.bit_generator.state, "replay": self.replay.state_dict(),
                "observed": self.observed}

    def load_state_dict(self, state: dict) -> None:
        self.world_model.load_state_dict(state["world_model"])
        self.world_model.optimizer.load_state_dict(state["optimizer"])
        self.world_model.updates = int(state["model_updates"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.replay.load_state_dict(state["replay"])
        self.observed = int(state["observed"])


class DreamerLearner:
    """The loop's learner. Real steps: filter the observation into the latent state and act
    from it (uniformly at random before ``init_steps``). Hypothetical steps: act in the
    imagined state, gather the step; after H of them, one actor-critic update."""

    n_lanes = 1

    def __init__(self, config, seed: int, model: DreamerModel):
        self.config, self.model = config, model
        self.device = model.device
        init = torch.Generator().manual_seed(seed + 1)
        features = model.world_model.rssm.feature_dim
        self.behavior = ActorCritic(features, ACT_DIM, config, init).to(self.device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed + 2)
        self.real_steps = 0
        self.updates = 0
        self.last_losses: dict = {}
        self._trajectory: dict = {"features": [], "log_probs": [], "rewards": [], "continues": []}
        self.new_trial()

    # -- real steps ----------------------------------------------------------------------------
    def new_trial(self) -> None:
        """The next observation starts an episode: the latent state restarts from zero."""
        self._state = self.model.world_model.rssm.initial((1,), self.device)
        self._prev_action = torch.zeros((1, ACT_DIM), device=self.device)
        self.model.new_trial()

    @torch.no_grad()
    def _filter(self, obs, sample: bool) -> torch.Tensor:
        obs = torch.as_tensor(np.asarray(obs, dtype=self.config.obs_dtype), device=self.device)
        wm = self.model.world_model
        self._state, _, _ = wm.rssm.obs_step(self._state, self._prev_action, wm.embed(obs),
                                             self.generator, sample)
        return self._state

    @torch.no_grad()
    def _real_act(self, obs) -> np.ndarray:
        feature = self._filter(obs, sample=True)
        if self.real_steps < self.config.init_steps:
            action = torch.rand((1, ACT_DIM), generator=self.generator, device=self.device) * 2 - 1
        else:
            action, _ = self.behavior.actor.sample(feature, self.generator)
        self._prev_action = action
        return action.cpu().numpy().astype(np.float64)

    @torch.no_grad()
    def mean_action(self, obs) -> np.ndarray:
        """Evaluation: the posterior's mode and the actor's mean action (deterministic).
        DEVIATION (our choice, as SAC's mean action): the papers evaluate sampled actions."""
        feature = self._filter(obs, sample=False)
        self._prev_action = self.behavior.actor.mode(feature)
        return self._prev_action.cpu().numpy().astype(np.float64)

    # -- the loop's interface ----------------------------------------------------------------
    def act(self, lanes, x):
        """Step 3, real (numpy observation) or imagined (latent feature tensor)."""
        if not isinstance(x, torch.Tensor):
            return self._real_act(x)
        if x.shape[-2] == 0:
            return torch.zeros(tuple(x.shape[:-1]) + (ACT_DIM,), device=self.device)
        actor = self.behavior.actor
        if self.config.actor_gradient == "reinforce":
            # the score function of the action taken: its gradient must not pass through the
            # reparameterised sample, nor the dynamics
            x = x.detach()
            action, _ = actor.sample(x, self.generator)
            action = action.detach()
            log_prob = actor.log_prob(x, action)
        else:  # the returns' gradient flows back through the action into the actor
            action, log_prob = actor.sample(x, self.generator)
        self._trajectory["features"].append(x)
        self._trajectory["log_probs"].append(log_prob)
        return action

    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical: bool = False):
        """Step 5. Real: count the step (the world model stores it). Imagined: gather
        (r_t, c_t); at the horizon, the actor-critic learns from the whole trajectory."""
        if not hypothetical:
            self.real_steps += 1
            return
        if not isinstance(x_next, torch.Tensor) or x_next.shape[-2] == 0:
            return
        trajectory = self._trajectory
        trajectory["rewards"].append(r)
        trajectory["continues"].append(self.model.world_model.continuation(x_next))
        if len(trajectory["rewards"]) < self.config.horizon:
            return
        features = torch.stack(trajectory["features"] + [x_next])[:, 0]  # (H + 1, N, F)
        losses = self.behavior.update(
            features, torch.stack(trajectory["log_probs"])[:, 0],
            torch.stack(trajectory["rewards"])[:, 0], torch.stack(trajectory["continues"])[:, 0])
        for values in trajectory.values():
            values.clear()
        self.updates += 1
        self.last_losses = {**self.model.last_metrics, **losses}

    def is_zero(self, lanes) -> np.ndarray:
        return np.zeros(len(lanes), dtype=bool)

    def state_dict(self) -> dict:
        b = self.behavior
        return {"behavior": b.state_dict(), "actor_optimizer": b.actor_optimizer.state_dict(),
                "critic_optimizer": b.critic_optimizer.state_dict(), "scale": b.scale.value,
                "generator": self.generator.get_state(), "real_steps": self.real_steps,
                "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        b = self.behavior
        b.load_state_dict(state["behavior"])
        b.actor_optimizer.load_state_dict(state["actor_optimizer"])
        b.critic_optimizer.load_state_dict(state["critic_optimizer"])
        b.scale.value = state["scale"]
        self.generator.set_state(state["generator"])
        self.real_steps, self.updates = int(state["real_steps"]), int(state["updates"])
