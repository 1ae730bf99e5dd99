"""Soft actor-critic (Haarnoja et al. 2018): MBPO's learner, and on its own the model-free
baseline.

* The actor is a tanh-squashed Gaussian policy: ``a = tanh(mu(s) + sigma(s) * eps)``; its
  log-density carries the change-of-variables term of the tanh.
* Two Q networks (computed as one, ``robot.batched.BatchedMLP`` with 2 members) and their slow
  copies (Polyak averaging with ``tau``); targets use the smaller of the two (clipped
  double Q), which keeps the critic from chasing its own overestimates.
* The entropy temperature alpha is learned so that the policy's entropy stays near a
  target (``-action_dim``), instead of being a hand-set constant.

Targets: ``y = r + gamma (1 - terminal) [min_i Q'_i(s', a') - alpha log pi(a'|s')]``,
``a' ~ pi(.|s')``. A trial cut by the step limit is not terminal: its last state is
bootstrapped like any other.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..robot.batched import BatchedMLP
from ..errors import NonFiniteError

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class Actor(nn.Module):
    """The squashed Gaussian policy."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, layers: int,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.net = BatchedMLP(1, obs_dim, 2 * act_dim, hidden, layers, generator=generator)
        self.act_dim = act_dim

    def distribution(self, obs: torch.Tensor):
        out = self.net(obs.reshape(1, -1, obs.shape[-1]))[0]
        mu, log_std = out[:, :self.act_dim], out[:, self.act_dim:]
        return mu, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None):
        """A reparameterised action and its log-density: (n, act_dim), (n,)."""
        mu, log_std = self.distribution(obs)
        std = torch.exp(log_std)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device)
        u = mu + std * eps
        a = torch.tanh(u)
        # log N(u; mu, std) minus log|da/du|, the tanh's change of variables (stable form)
        log_prob = (-0.5 * eps ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        log_prob = log_prob - (2 * (np.log(2.0) - u - F.softplus(-2 * u))).sum(-1)
        return a, log_prob

    def mean_action(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action used for evaluation: tanh of the Gaussian's mean."""
        return torch.tanh(self.distribution(obs)[0])


class SAC(nn.Module):
    """Actor, twin critics with targets, learned temperature, and their optimisers."""

    def __init__(self, obs_dim: int, act_dim: int, *, hidden: int = 256, layers: int = 2,
                 lr: float = 3e-4, gamma: float = 0.99, tau: float = 0.005,
                 target_entropy: float | None = None, init_alpha: float = 1.0,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.gamma, self.tau = float(gamma), float(tau)
        self.actor = Actor(obs_dim, act_dim, hidden, layers, generator)
        self.critic = BatchedMLP(2, obs_dim + act_dim, 1, hidden, layers, generator=generator)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.log_alpha = nn.Parameter(torch.tensor(float(np.log(init_alpha))))
        self.target_entropy = -float(act_dim) if target_entropy is None else float(target_entropy)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=lr, fused=True)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=lr, fused=True)

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.exp()

    def q_values(self, critic, obs, act) -> torch.Tensor:
        """Both Q estimates: (2, n)."""
        return critic(torch.cat([obs, act], dim=-1))[..., 0]

    def update(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None) -> dict:
        """One gradient step of critic, actor and temperature on a batch; returns the losses."""
        obs, act, reward = batch["obs"], batch["act"], batch["reward"]
        next_obs, terminal = batch["next_obs"], batch["terminal"]
        alpha = self.alpha.detach()
        with torch.no_grad():
            next_act, next_log_prob = self.actor.sample(next_obs, generator)
            next_q = self.q_values(self.critic_target, next_obs, next_act).min(dim=0).values
            target = reward + self.gamma * (1.0 - terminal) * (next_q - alpha * next_log_prob)
        q = self.q_values(self.critic, obs, act)
        critic_loss = ((q - target) ** 2).mean(dim=1).sum()  # both critics
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        new_act, log_prob = self.actor.sample(obs, generator)
        q_new = self.q_values(self.critic, obs, new_act).min(dim=0).values
        actor_loss = (alpha * log_prob - q_new).mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()  # also leaves gradients on the critic; zeroed before its step
        self.actor_optimizer.step()

        alpha_loss = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        self.alpha_optimizer.zero_grad(set_to_none=True)
        alpha_loss.backward()
        self.alpha_optimizer.step()

        with torch.no_grad():  # the slow targets follow the critics
            for p, p_target in zip(self.critic.parameters(), self.critic_target.parameters()):
                p_target.lerp_(p, self.tau)
        losses = {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item(),
                  "alpha": alpha.item(), "entropy": -log_prob.mean().item()}
        for name, value in losses.items():
            if not np.isfinite(value):
                raise NonFiniteError(f"SAC's {name} became {value}")
        return losses

    def optimizer_state_dict(self) -> dict:
        return {"actor": self.actor_optimizer.state_dict(), "critic": self.critic_optimizer.state_dict(),
                "alpha": self.alpha_optimizer.state_dict()}

    def load_optimizer_state_dict(self, state: dict) -> None:
        self.actor_optimizer.load_state_dict(state["actor"])
        self.critic_optimizer.load_state_dict(state["critic"])
        self.alpha_optimizer.load_state_dict(state["alpha"])
