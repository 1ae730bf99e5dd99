"""Dreamer's behaviour: an actor and a critic learned from imagined trajectories only.

Given an imagined trajectory of latent states s_0 .. s_H (the actor chose a_t in s_t, the
model's prior gave s_{t+1}), predicted rewards r_t = r(s_{t+1}) and continuation
probabilities c_t = c(s_{t+1}):

* lambda-returns (Dreamer eq. 6; ``lambda_returns``):
      R_t = r_t + gamma c_t ((1 - lambda) V(s_{t+1}) + lambda R_{t+1}),   R_H = V(s_H)
* the critic learns R_t by two-hot cross-entropy (V3); the values in the returns come
  from a slow copy of the critic, which follows it by ``slow_critic_mix`` per update;
* the actor maximises R_t / max(1, S) plus an entropy bonus, S being the moving
  5th-95th percentile range of the returns (V3's return normalisation: rewards of any
  scale, without magnifying tiny ones). "dynamics": the gradient of R_t flows back
  through the learned dynamics into the actions (v1); "reinforce": the score function
  of the actions weighted by the advantage R_t - V(s_t) (V3).
* Every term at step t is weighted by the probability that the trajectory is still
  going, prod_{i<t} gamma c_i (detached).

The actor is the loop's policy: the Dyna loop calls ``act`` for real steps and for the
steps of imagination alike (``dyna_parts.DreamerLearner``).
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from ..errors import NonFiniteError
from .distributions import TwoHot, tanh_normal_log_prob, tanh_normal_sample
from .networks import init_weights, mlp


def lambda_returns(rewards: torch.Tensor, continues: torch.Tensor, values: torch.Tensor,
                   gamma: float, lam: float) -> torch.Tensor:
    """rewards, continues: (H, ...); values: (H + 1, ...) for s_0 .. s_H. Returns R_0 ..
    R_{H-1}: (H, ...). A continuation of 0 (an episode end) stops the bootstrap there."""
    horizon = rewards.shape[0]
    returns = [None] * horizon
    following = values[-1]  # R_H = V(s_H)
    for t in reversed(range(horizon)):
        following = rewards[t] + gamma * continues[t] * ((1 - lam) * values[t + 1] + lam * following)
        returns[t] = following
    return torch.stack(returns)


class ReturnScale:
    """S: the exponential moving average of the 95th minus the 5th percentile of the
    lambda-returns (V3). The actor divides its objective by max(1, S)."""

    def __init__(self, decay: float):
        self.decay, self.value = decay, None

    def update(self, returns: torch.Tensor) -> float:
        flat = returns.detach().reshape(-1).float()
        spread = float(torch.quantile(flat, 0.95) - torch.quantile(flat, 0.05))
        self.value = spread if self.value is None else self.decay * self.value + (1 - self.decay) * spread
        return max(1.0, self.value)


class Actor(nn.Module):
    """A tanh-squashed Gaussian over actions in [-1, 1]; std in [min_std, max_std]."""

    def __init__(self, features: int, act_dim: int, config):
        super().__init__()
        self.net = mlp(features, 2 * act_dim, config.hidden, config.layers)
        self.min_std, self.max_std = config.min_std, config.max_std

    def stats(self, feature: torch.Tensor):
        mean, raw = self.net(feature).chunk(2, -1)
        return mean, self.min_std + (self.max_std - self.min_std) * torch.sigmoid(raw + 2.0)

    def sample(self, feature: torch.Tensor, generator):
        mean, std = self.stats(feature)
        return tanh_normal_sample(mean, std, generator)

    def log_prob(self, feature: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """log pi(a | s) of a given (taken) action: REINFORCE's score function."""
        mean, std = self.stats(feature)
        return tanh_normal_log_prob(mean, std, action)

    def mode(self, feature: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.stats(feature)[0])


class ActorCritic(nn.Module):
    def __init__(self, features: int, act_dim: int, config, generator: torch.Generator):
        super().__init__()
        self.config = config
        self.actor = Actor(features, act_dim, config)
        self.critic = mlp(features, config.reward_bins, config.hidden, config.layers)
        init_weights(self, generator)
        nn.init.zeros_(self.critic[-1].weight)  # V3: the critic starts at 0
        self.slow_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.twohot = TwoHot(config.reward_bins)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self.scale = ReturnScale(config.return_decay)
        self.updates = 0

    def value(self, feature: torch.Tensor, slow: bool = False) -> torch.Tensor:
        return self.twohot.decode((self.slow_critic if slow else self.critic)(feature))

    def update(self, features, actions_log_prob, rewards, continues) -> dict:
        """One actor and one critic step on an imagined batch: features (H + 1, N, F) of
        s_0 .. s_H (carrying the dynamics' gradient in "dynamics" mode), the log-densities
        of the chosen actions (H, N), predicted rewards and continuations (H, N)."""
        c = self.config
        # critic_target "slow" (DEVIATION, v2's target network): the slow critic's
        # V(s_0) .. V(s_H) bootstrap the returns; "v3": the critic's own (V3)
        # (the values keep the gradient of the imagined states for the "dynamics" actor;
        # the critic's own weights are frozen for it, so the actor's loss never trains it)
        v3 = c.critic_target == "v3"
        self.critic.requires_grad_(False)
        try:
            values = self.value(features, slow=not v3)
        finally:
            self.critic.requires_grad_(True)
        if v3:
            with torch.no_grad():
                slow_values = self.value(features[:-1].detach(), slow=True)
        returns = lambda_returns(rewards, continues, values, c.gamma, c.lam)
        if not torch.isfinite(returns).all():  # say which input, before the two-hot does
            parts = {"imagined states": features, "predicted rewards": rewards,
                     "continuations": continues, "slow critic's values": values}
            bad = [k for k, v in parts.items() if not torch.isfinite(v).all()]
            cause = (f"the critic diverged (lower critic_lr, now {c.critic_lr:g})"
                     if bad == ["slow critic's values"] else
                     f"the world model diverged (lower model_lr, now {c.model_lr:g})")
            raise NonFiniteError(f"the imagined lambda-returns of actor-critic update {self.updates + 1} "
                                 f"are not finite (not finite: {', '.join(bad) or 'the returns only'}): "
                                 f"{cause}")
        with torch.no_grad():  # DEVIATION: s_0 has weight 1 (V3: the replayed state's continuation)
            alive = torch.cumprod(torch.cat([torch.ones_like(continues[:1]), c.gamma * continues[:-1]]), 0)
        scale = self.scale.update(returns)
        entropy = -actions_log_prob  # a one-sample estimate of the policy's entropy
        if c.actor_gradient == "dynamics":
            objective = returns / scale
        else:
            advantage = ((returns - values[:-1]) / scale).detach()  # V3: the same critic as the returns
            objective = actions_log_prob * advantage
        actor_loss = -(alive * (objective + c.entropy * entropy)).mean()
        critic_logits = self.critic(features[:-1].detach())
        critic_terms = self.twohot.loss(critic_logits, returns.detach())
        if v3:  # V3: the critic also learns the slow critic's value (a regulariser)
            critic_terms = critic_terms + c.slow_critic_reg * self.twohot.loss(critic_logits, slow_values)
        critic_loss = (alive * critic_terms).mean()
        if not (torch.isfinite(actor_loss) and torch.isfinite(critic_loss)):
            raise NonFiniteError(f"actor loss {actor_loss.item()}, critic loss {critic_loss.item()}")
        self.actor_optimizer.zero_grad(set_to_none=True)
        self.critic_optimizer.zero_grad(set_to_none=True)
        (actor_loss + critic_loss).backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), c.actor_grad_clip)
        nn.utils.clip_grad_norm_(self.critic.parameters(), c.actor_grad_clip)
        self.actor_optimizer.step()
        self.critic_optimizer.step()
        self._check_weights()
        with torch.no_grad():  # the slow critic follows the critic
            for slow, fast in zip(self.slow_critic.parameters(), self.critic.parameters()):
                slow.lerp_(fast, c.slow_critic_mix)
        self.updates += 1
        return {"actor_loss": float(actor_loss.detach()), "critic_loss": float(critic_loss.detach()),
                "imagined_return": float(returns[0].mean().detach()), "return_scale": scale,
                "entropy": float(entropy.mean().detach()), "imagined_value": float(values[0].mean().detach())}

    def _check_weights(self) -> None:
        """After an update: an actor or critic with a weight that is not finite has diverged
        (a rate such as ``actor_lr=1e308`` steps past float range). Say which, after which
        update, and what to lower, before its NaN action reaches the world as a bad command."""
        c = self.config
        for name, net, rate in (("actor", self.actor, "actor_lr"),
                                ("critic", self.critic, "critic_lr")):
            if not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
                raise NonFiniteError(
                    f"the {name}'s weights are not finite after actor-critic update "
                    f"{self.updates + 1}: the {name} diverged; lower {rate} (now "
                    f"{getattr(c, rate):g}) or actor_grad_clip (now {c.actor_grad_clip:g})")
