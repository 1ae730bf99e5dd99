"""The world model of MBPO and MPC: an ensemble of probabilistic networks (Janner et al.
2019, §4; Chua et al. 2018, PETS), used by ``world_models.EnsembleModel``.

Each member maps a (state, action) pair to a Gaussian over the state change and the
reward: ``mean, log_variance = net(normalise(s, a))``, ``(s' - s, r) ~ N(mean, exp(logvar))``.
Two kinds of uncertainty are kept apart: the variance of one member is the world's noise
as that member sees it (aleatoric); the spread of the members' means is what the data has
not pinned down (epistemic) -- the *disagreement* that MBPO's short rollouts guard against.

Training (``fit``), as in the MBPO reference:

* inputs normalised by the training data's mean and standard deviation;
* a held-out split (a share of the data, at most ``max_holdout``) never trained on;
* each member trains on its own bootstrap resample of the rest, so members differ;
* loss: the Gaussian negative log-likelihood, with soft learned bounds on the
  log-variance (``max_logvar`` / ``min_logvar``) that stop a member from claiming
  certainty or infinite noise where it has no data;
* epochs until no member's held-out error has improved by 1 % for ``patience`` epochs;
  every member keeps the weights of its best epoch *of this fit* (never the weights the
  fit started from);
* the ``n_elites`` members with the lowest held-out error answer predictions.

All members are computed together (``batched.BatchedMLP``): one matrix product per layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..errors import NonFiniteError
from .batched import BatchedMLP


def gaussian_nll(mean: torch.Tensor, logvar: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over everything of ``(target - mean)^2 / var + log var``: the Gaussian negative
    log-likelihood, doubled and without the constant log(2 pi) (as in the MBPO reference)."""
    return ((target - mean) ** 2 * torch.exp(-logvar) + logvar).mean()


@dataclass
class FitReport:
    """What one ``fit`` did."""

    epochs: int  # epochs trained
    holdout_mse: float  # held-out mean squared error of the elites' means (best epochs)
    holdout_mse_members: list  # per member
    train_nll: float  # last epoch's training loss (mean over members)
    n_train: int
    n_holdout: int


class ProbabilisticEnsemble(nn.Module):
    """An ensemble of ``members`` Gaussian networks; see the module text.

    Parameters: ``obs_dim``, ``act_dim``; ``members`` (7 in MBPO), ``elites`` (5),
    ``hidden`` and ``layers`` (200 and 4); ``weight_decay`` per layer (MBPO: 2.5e-5 on the
    first layer rising to 1e-4 on the last); ``lr`` (1e-3); ``generator`` for the initial
    weights.
    """

    def __init__(self, obs_dim: int, act_dim: int, *, members: int = 7, elites: int = 5,
                 hidden: int = 200, layers: int = 4, lr: float = 1e-3,
                 weight_decay: tuple = (2.5e-5, 5e-5, 7.5e-5, 7.5e-5, 1e-4),
                 generator: torch.Generator | None = None):
        super().__init__()
        if not 1 <= elites <= members:
            raise ValueError(f"need 1 <= elites <= members, got {elites} of {members}")
        self.obs_dim, self.act_dim, self.members, self.n_elites = obs_dim, act_dim, members, elites
        self.out_dim = obs_dim + 1  # the state change and the reward
        self.net = BatchedMLP(members, obs_dim + act_dim, 2 * self.out_dim, hidden, layers,
                              activation=nn.SiLU, generator=generator)  # swish, as MBPO
        # the learned bounds on the log-variance (MBPO: start at 0.5 and -10)
        self.max_logvar = nn.Parameter(torch.full((self.out_dim,), 0.5))
        self.min_logvar = nn.Parameter(torch.full((self.out_dim,), -10.0))
        self.register_buffer("input_mean", torch.zeros(obs_dim + act_dim))
        self.register_buffer("input_std", torch.ones(obs_dim + act_dim))
        self.register_buffer("elite_index", torch.arange(elites))
        decays = list(weight_decay)[:len(self.net.layers)]
        decays += [decays[-1]] * (len(self.net.layers) - len(decays))
        groups = [{"params": layer.parameters(), "weight_decay": d}
                  for layer, d in zip(self.net.layers, decays)]
        groups.append({"params": [self.max_logvar, self.min_logvar], "weight_decay": 0.0})
        # weight decay as an L2 term in the gradient, like the reference's decay losses
        self.optimizer = torch.optim.Adam(groups, lr=lr, fused=True)  # one kernel for all tensors
        self.trained = False

    # -- the forward pass -----------------------------------------------------------------
    def forward(self, obs: torch.Tensor, act: torch.Tensor, members: torch.Tensor | None = None):
        """Mean and bounded log-variance for every member (or the chosen ``members``):
        (members, batch, obs_dim + 1)."""
        x = (torch.cat([obs, act], dim=-1) - self.input_mean) / self.input_std
        out = self.net(x, members)
        mean, logvar = out[..., :self.out_dim], out[..., self.out_dim:]
        # soft bounds: smooth, so the bounds themselves receive gradients
        logvar = self.max_logvar - F.softplus(self.max_logvar - logvar)
        logvar = self.min_logvar + F.softplus(logvar - self.min_logvar)
        return mean, logvar

    def loss(self, obs, act, target) -> torch.Tensor:
        """NLL summed over members, plus the small pull that keeps the bounds tight."""
        mean, logvar = self(obs, act)
        nll = gaussian_nll(mean, logvar, target) * self.members  # every member's batch is equal
        return nll + 0.01 * (self.max_logvar.sum() - self.min_logvar.sum())

    # -- training ----------------------------------------------------------------------
    def fit(self, obs: np.ndarray, act: np.ndarray, reward: np.ndarray, next_obs: np.ndarray,
            rng: np.random.Generator, *, batch_size: int = 256, holdout_ratio: float = 0.2,
            max_holdout: int = 5000, patience: int = 5, max_epochs: int | None = None) -> FitReport:
        """Train on all transitions so far; see the module text for the protocol."""
        device = self.input_mean.device
        inputs = np.concatenate([obs, act], axis=1)
        targets = np.concatenate([next_obs - obs, reward[:, None]], axis=1)
        n = len(inputs)
        if n < 2:
            raise ValueError(f"need at least 2 transitions to fit the ensemble, got {n}")
        order = rng.permutation(n)
        n_hold = min(max(int(n * holdout_ratio), 1), max_holdout)
        hold, train = order[:n_hold], order[n_hold:]
        self.input_mean.copy_(torch.as_tensor(inputs[train].mean(axis=0), dtype=torch.float32))
        self.input_std.copy_(torch.as_tensor(inputs[train].std(axis=0), dtype=torch.float32).clamp_min(1e-6))

        def tensor(a):
            return torch.as_tensor(a, dtype=torch.float32, device=device)

        x_all, y_all = tensor(inputs), tensor(targets)
        x_hold, y_hold = x_all[hold], y_all[hold]
        o = self.obs_dim
        n_train = len(train)
        boot = train[rng.integers(0, n_train, size=(self.members, n_train))]  # bootstrap
        # Each fit measures its epochs against each other, not against the weights it
        # starts from (the MBPO reference starts every fit's best at 1e10). The held-out
        # rows of this fit were training rows of the last one, so the old weights look
        # better on them than they are: measured against them, a fit whose data has grown
        # into new states kept the old weights for good (on Pendulum, seed 4's
        # model stayed at held-out MSE 0.1, 5 epochs per fit, for 5000 steps).
        best = np.full(self.members, np.inf)
        best_state = [p.detach().clone() for p in self.net.parameters()]
        stale, epoch, nll = 0, 0, float("nan")
        while max_epochs is None or epoch < max_epochs:
            epoch += 1
            shuffled = np.take_along_axis(boot, rng.random(boot.shape).argsort(axis=1), axis=1)
            losses = []
            for start in range(0, n_train, batch_size):
                idx = torch.as_tensor(shuffled[:, start:start + batch_size], device=device)
                xb, yb = x_all[idx], y_all[idx]  # (members, batch, .)
                loss = self.loss(xb[..., :o], xb[..., o:], yb)
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                losses.append(loss.detach())
            nll = float(torch.stack(losses).mean()) / self.members
            if not np.isfinite(nll):
                raise NonFiniteError(f"the ensemble's training loss became {nll} in epoch {epoch}")
            mse = self.holdout_mse(x_hold[:, :o], x_hold[:, o:], y_hold)
            improved = mse < 0.99 * best  # by more than 1 % (the first epoch always)
            if improved.any():
                best = np.where(improved, mse, best)
                with torch.no_grad():  # each member keeps its own best weights
                    mask = torch.as_tensor(improved, device=device)
                    for p, kept in zip(self.net.parameters(), best_state):
                        kept[mask] = p[mask]
                stale = 0
            else:
                stale += 1
                if stale >= patience:
                    break
        with torch.no_grad():
            for p, kept in zip(self.net.parameters(), best_state):
                p.copy_(kept)
        final = self.holdout_mse(x_hold[:, :o], x_hold[:, o:], y_hold)
        elites = np.argsort(final, kind="stable")[:self.n_elites]
        self.elite_index.copy_(torch.as_tensor(elites, device=device))
        self.trained = True
        return FitReport(epoch, float(final[elites].mean()), final.tolist(), nll, n_train, n_hold)

    @torch.no_grad()
    def holdout_mse(self, obs, act, target) -> np.ndarray:
        """Mean squared error of each member's mean on held-out data: (members,)."""
        mean, _ = self(obs, act)
        return ((mean - target) ** 2).mean(dim=(1, 2)).cpu().numpy().astype(float)

    # -- prediction -----------------------------------------------------------------------
    @torch.no_grad()
    def step(self, obs: torch.Tensor, act: torch.Tensor, generator: torch.Generator):
        """Sample (next_obs, reward) for a batch: each row from a randomly chosen elite's
        Gaussian (MBPO), and the elites' disagreement: the standard deviation of their means
        of the next state, averaged over its coordinates. Shapes (n, obs_dim), (n,), (n,)."""
        mean, logvar = self(obs, act, self.elite_index)  # only the elites: (elites, n, out)
        if not (torch.isfinite(mean).all() and torch.isfinite(logvar).all()):
            raise NonFiniteError("the ensemble predicted a non-finite value")
        n = obs.shape[0]
        pick = torch.randint(0, self.n_elites, (n,), generator=generator, device=obs.device)
        rows = torch.arange(n, device=obs.device)
        noise = torch.randn(n, self.out_dim, generator=generator, device=obs.device)
        sample = mean[pick, rows] + noise * torch.exp(0.5 * logvar[pick, rows])
        disagreement = mean[..., :self.obs_dim].std(dim=0).mean(dim=-1)
        return obs + sample[:, :self.obs_dim], sample[:, self.obs_dim], disagreement

    @torch.no_grad()
    def mean_step(self, obs: torch.Tensor, act: torch.Tensor):
        """Every elite's mean next state and reward, no sampling: (elites, n, obs_dim),
        (elites, n). ``obs`` and ``act``: (n, .) for all elites, or one trajectory per
        elite, (elites, n, .)."""
        x = (torch.cat([obs, act], dim=-1) - self.input_mean) / self.input_std
        mean = self.net(x, self.elite_index)[..., :self.out_dim]  # the log-variance is not needed
        base = obs if obs.dim() == 3 else obs.expand(self.n_elites, *obs.shape)
        return base + mean[..., :self.obs_dim], mean[..., self.obs_dim]
