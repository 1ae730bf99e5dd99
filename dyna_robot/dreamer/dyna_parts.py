"""Dreamer's world model and learner as the parts of the report's Dyna loop
(``dyna.run_dyna``); the world is the shared robot world (``robot.world.RobotWorld``).

=================  ==========================  ============================================
part               report §1 (lookup table)    here
=================  ==========================  ============================================
world              the grid maze               ``RobotWorld``: the pymunk robot, state or
                                               pixel observations
world model        table of (x, a) -> (r, x')  ``DreamerModel``: the RSSM world model; it
                                               LEARNS in ``observe``, from a replayed batch
step 2 (starts)    a random visited state      posterior latent states of that batch
step 4 (answer)    the table's entry           the RSSM prior's next latent state and the
                                               reward head's reward; H = 15 steps long
learner, step 5    eq. (1) on Q-hat            ``DreamerLearner.update_rollout``: one
                                               actor-critic step on the rollout's
                                               lambda-returns
=================  ==========================  ============================================

Hypothetical states here are latent feature tensors, not observations; they keep the
gradient of the dynamics, so the actor can learn by backpropagating the imagined returns
through the model. One lane per process, as MBPO.
"""

from __future__ import annotations

import numpy as np
import torch

from ..errors import NonFiniteError
from ..loop_parts import Rollout
from ..robot.parts import RobotLearner, RobotModel
from ..seeding import numpy_generator, torch_generator
from .behavior import ActorCritic
from .replay import SequenceReplay, as_tensors
from .rssm import NonFiniteLatent
from .world_model import RSSMWorldModel

ACT_DIM = 2  # the robot maze's; a Gymnasium task's is read from its action space


def action_size(config) -> int:
    """The size of an action: the robot maze's 2, or ``env_id``'s, from its action space."""
    return ACT_DIM if config.env_id is None else config.dimensions()[1]


class DreamerModel(RobotModel):
    """The loop's world model: stores real steps in the sequence replay and, every
    ``train_every`` real steps (after ``init_steps``), LEARNS: one world-model update on a
    replayed batch, whose posterior states are kept as the next hypothetical starts."""

    def __init__(self, config, streams: dict):
        self.config = config
        self.device = torch.device(config.device)
        self.act_dim = act_dim = action_size(config)
        self.world_model = RSSMWorldModel(config, act_dim, torch_generator(streams["model_init"])).to(self.device)
        # imagination reads the model but must not train it: the actor's gradient passes
        # through the dynamics' activations, not into their weights (unfrozen to learn)
        self.world_model.requires_grad_(False)
        self.generator = torch_generator(streams["model_sample"], self.device)
        self.rng = numpy_generator(streams["model_data"])  # replay chunks
        capacity = min(config.replay_size, 2 * config.total_steps + 2)
        self.replay = SequenceReplay(capacity, config.obs_shape, config.obs_dtype, act_dim)
        self.observed = 0
        self._open = False  # the current episode's first observation is stored
        # posterior features of the latest update, the starts of the next hypothetical
        # experience (report step 2); None: no update since the last one, nothing to imagine
        self.next_starts: torch.Tensor | None = None
        self.last_metrics: dict = {}

    def observe(self, lanes, x, a, r, x_next, terminated) -> None:
        """A real step: o_t (first of its episode: stored with ``is_first``), then o_{t+1}
        with the action that led to it and the reward received there; then, when due, the
        world model LEARNS from a replayed batch."""
        if not self._open:
            self.replay.add(x[0], np.zeros(self.act_dim), 0.0, True, False)
            self._open = True
        self.replay.add(x_next[0], a[0], float(r[0]), False, bool(terminated[0]))
        self.observed += 1
        if self._update_due():
            self.next_starts = self.learn()

    def end_trial(self, lanes) -> None:
        """The trial ended (at G or cut): the next real step opens a new episode."""
        self._open = False

    def _update_due(self) -> bool:
        c = self.config
        return (self.observed >= max(c.init_steps, 1) and self.observed % c.train_every == 0
                and len(self.replay) >= c.seq_len)

    def batch(self, batch_size: int, length: int) -> dict:
        """A replayed batch as tensors (images stay uint8 until the encoder)."""
        return as_tensors(self.replay.sample(batch_size, length, self.rng), self.device)

    def diverged(self, error, doing: str) -> NonFiniteError:
        """``error`` (non-finite latent logits, or its text) with what a reader needs: the
        world model's weights diverged, after which of its updates, with which losses, and
        what to lower. The driver adds the real step and the checkpoint kept."""
        c, wm = self.config, self.world_model
        losses = ", ".join(f"{k} {v:.4g}" for k, v in self.last_metrics.items()) or "none yet"
        return NonFiniteError(
            f"{error} while {doing}: the world model's weights diverged after its update "
            f"{wm.updates} (whose losses were: {losses}); lower model_lr (now {c.model_lr:g}) "
            f"or model_grad_clip (now {c.model_grad_clip:g})")

    def learn(self) -> torch.Tensor:
        """One world-model update on a replayed batch; returns ``imagine_starts`` of its
        posterior states, (starts, F): where the next hypothetical experience starts."""
        c = self.config
        self.world_model.requires_grad_(True)
        try:
            metrics, posterior = self.world_model.train_step(self.batch(c.batch_size, c.seq_len),
                                                             self.generator)
        except NonFiniteLatent as error:  # (a non-finite loss: train_step has named it)
            raise self.diverged(error, "filtering a replayed batch") from error
        finally:
            self.world_model.requires_grad_(False)
        self.last_metrics = metrics
        flat = posterior.reshape(-1, self.world_model.rssm.feature_dim)
        count = min(c.imagine_starts, len(flat))
        pick = torch.randperm(len(flat), generator=self.generator, device=self.device)[:count]
        return flat[pick]

    def sample_starts(self, lanes, n: int, rng):
        """Step 2: the posterior states of the latest update (``next_starts``), shape
        (1, 1, starts, F), each used once; None when no update happened since the last
        hypothetical experience (nothing to imagine)."""
        if n != 1:
            raise ValueError(f"Dreamer imagines one batch of rollouts per real step, not {n}: "
                             "run it with n_hypothetical=1")
        starts, self.next_starts = self.next_starts, None
        if starts is None:
            return None
        return starts.reshape(1, 1, len(starts), starts.shape[-1]), None

    def predict(self, lanes, x, a, rng):
        """Step 4: the prior's next latent state and the predicted reward, with gradients."""
        try:
            next_feature, _ = self.world_model.rssm.img_step(x, a, self.generator)
        except NonFiniteLatent as error:
            raise self.diverged(error, "imagining a step") from error
        reward = self.world_model.reward(next_feature)
        if not torch.isfinite(reward).all():  # finite weights too large to give a finite reward
            raise self.diverged("the reward head's prediction is not finite", "imagining a step")
        return reward, next_feature, np.ones(tuple(x.shape[:-1]), dtype=bool)

    # imagined branches never stop early (the protocol's default is_terminal): Dreamer
    # learns termination as its continuation head, and the returns weight each step by it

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


class DreamerLearner(RobotLearner):
    """The loop's learner. Real steps: filter the observation into the latent state and act
    from it (uniformly at random before ``init_steps``). Hypothetical steps: act in the
    imagined state. After each rollout of H imagined steps: the actor-critic LEARNS."""

    n_lanes = 1

    def __init__(self, config, streams: dict, model: DreamerModel):
        self.config, self.model = config, model
        self.device = model.device
        features = model.world_model.rssm.feature_dim
        self.act_dim = action_size(config)
        self.behavior = ActorCritic(features, self.act_dim, config, torch_generator(streams["learner_init"])).to(self.device)
        self.generator = torch_generator(streams["learner_act"], self.device)
        self.real_steps = 0
        self.updates = 0
        self.last_losses: dict = {}
        self.new_trial()

    # -- real steps ----------------------------------------------------------------------------
    def new_trial(self) -> None:
        """The next observation starts an episode: the latent state restarts from zero."""
        self._state = self.model.world_model.rssm.initial((1,), self.device)
        self._prev_action = torch.zeros((1, self.act_dim), device=self.device)

    @torch.no_grad()
    def _filter(self, obs, sample: bool) -> torch.Tensor:
        obs = torch.as_tensor(np.asarray(obs, dtype=self.config.obs_dtype), device=self.device)
        wm = self.model.world_model
        try:
            self._state, _, _ = wm.rssm.obs_step(self._state, self._prev_action, wm.embed(obs),
                                                 self.generator, sample)
        except NonFiniteLatent as error:
            raise self.model.diverged(error, "filtering a real observation") from error
        return self._state

    @torch.no_grad()
    def mean_action(self, obs) -> np.ndarray:
        """Evaluation: the posterior's mode and the actor's mean action (deterministic).
        DEVIATION (our choice, as SAC's mean action): the papers evaluate sampled actions."""
        feature = self._filter(obs, sample=False)
        self._prev_action = self.behavior.actor.mode(feature)
        return self._prev_action.cpu().numpy().astype(np.float64)

    def trial_memory(self) -> tuple[torch.Tensor, torch.Tensor]:
        """What the learner carries from one step of a trial to the next: the latent state
        filtered so far and the action taken from it, one row per trial."""
        return self._state, self._prev_action

    def set_trial_memory(self, latent: torch.Tensor | None, action: torch.Tensor | None,
                         n: int = 1) -> None:
        """Carry on from ``trial_memory()``'s values; None: ``n`` trials start afresh."""
        if latent is None:
            self._state = self.model.world_model.rssm.initial((n,), self.device)
            self._prev_action = torch.zeros((n, self.act_dim), device=self.device)
        else:
            self._state, self._prev_action = latent, action

    @torch.no_grad()
    def state_value(self) -> float:
        """The critic's V of the latest filtered state: the value its imagination learned for
        where the robot really is (``robot.trial_record`` sets it beside the real return)."""
        return float(self.behavior.value(self._state)[0])

    # -- the loop's interface ----------------------------------------------------------------
    def act(self, lanes, x, hypothetical: bool = False):
        """Step 3. Real: a numpy observation, filtered into the latent state first.
        Hypothetical: a latent feature tensor of an imagined branch."""
        if not hypothetical:
            return self._real_act(x)
        if self.config.actor_gradient == "reinforce":
            # the score function of the action taken: no gradient through the sample
            action, _ = self.behavior.actor.sample(x.detach(), self.generator)
            return action.detach()
        action, _ = self.behavior.actor.sample(x, self.generator)  # reparameterised
        return action

    @torch.no_grad()
    def _real_act(self, obs) -> np.ndarray:
        feature = self._filter(obs, sample=True)
        if self.real_steps < self.config.init_steps:
            # one row per observation (a training trial's one, the draws as before)
            action = torch.rand((len(feature), self.act_dim), generator=self.generator,
                                device=self.device) * 2 - 1
        else:
            action, _ = self.behavior.actor.sample(feature, self.generator)
            if not torch.isfinite(action).all():  # finite weights, overflowing outputs
                c = self.config
                raise NonFiniteError(
                    f"the actor's action is not finite ({action.tolist()}) after actor-critic "
                    f"update {self.behavior.updates}: the actor diverged; lower actor_lr (now "
                    f"{c.actor_lr:g}) or actor_grad_clip (now {c.actor_grad_clip:g})")
        self._prev_action = action
        return action.cpu().numpy().astype(np.float64)

    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical: bool = False):
        """Step 5, real: count the step (the world model has stored it and learns there)."""
        if not hypothetical:
            self.real_steps += 1

    def update_rollout(self, lanes, rollout: Rollout) -> None:
        """Step 5 for an imagined rollout of H steps: the actor-critic LEARNS from its
        lambda-returns, weighting each step by the continuation head's c_t."""
        xs, actions, rewards, next_xs, _ = zip(*rollout.steps)
        features = torch.stack(list(xs) + [next_xs[-1]])[:, 0]  # (H + 1, N, F)
        actor = self.behavior.actor
        # DEVIATION (our choice): the log-densities are recomputed from the actions taken,
        # not kept from sampling, so that ``act`` records nothing; the same values up to the
        # clamp at +-(1 - 1e-6) that the tanh's inverse needs
        if self.config.actor_gradient == "reinforce":
            log_probs = [actor.log_prob(x.detach(), a) for x, a in zip(xs, actions)]
        else:
            log_probs = [actor.log_prob(x, a) for x, a in zip(xs, actions)]
        continues = [self.model.world_model.continuation(x_next) for x_next in next_xs]
        losses = self.behavior.update(features, torch.stack(log_probs)[:, 0],
                                      torch.stack(list(rewards))[:, 0], torch.stack(continues)[:, 0])
        self.updates += 1
        self.last_losses = {**self.model.last_metrics, **losses}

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
