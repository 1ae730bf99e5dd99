"""The recurrent state-space model (RSSM; Hafner et al. 2019, PlaNet; Dreamer v1-V3).

The latent state is s_t = (h_t, z_t): a deterministic recurrent part h (a GRU) and a
stochastic part z. One step of time:

    h_t = GRU(h_{t-1}, [z_{t-1}, a_{t-1}])        the sequence model
    prior:      z_t ~ p(z_t | h_t)                 what the model expects (imagination)
    posterior:  z_t ~ q(z_t | h_t, e_t)            after seeing the observation's embedding

The action at index t is the one taken *before* observation t (it led to o_t). A step
with ``is_first`` starts an episode: h, z and the action are reset to zero before it.

States travel as one "feature" tensor ``[h, z]`` (..., deter + stoch_dim): it is what the
heads, the actor and the critic read, and ``split`` recovers h and z for the next step.
"""

from __future__ import annotations

import torch
from torch import nn

from ..errors import NonFiniteError
from .distributions import categorical_kl, categorical_latent, gaussian_kl, gaussian_latent
from .networks import init_weights, mlp


class NonFiniteLatent(NonFiniteError):
    """A latent head's logits are NaN or inf: the world model's weights have diverged."""


class RSSM(nn.Module):
    def __init__(self, act_dim: int, embed_dim: int, *, deter: int, stoch: int, classes: int,
                 hidden: int, latent: str = "categorical", unimix: float = 0.01,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.deter, self.stoch, self.classes = deter, stoch, classes
        self.latent, self.unimix = latent, unimix
        self.stoch_dim = stoch * classes if latent == "categorical" else stoch
        head = stoch * classes if latent == "categorical" else 2 * stoch
        self.feature_dim = deter + self.stoch_dim
        self.act_dim = act_dim
        self.img_in = nn.Sequential(nn.Linear(self.stoch_dim + act_dim, hidden),
                                    nn.LayerNorm(hidden), nn.SiLU())
        self.gru = nn.GRUCell(hidden, deter)
        self.prior_net = mlp(deter, head, hidden, 1)
        self.post_net = mlp(deter + embed_dim, head, hidden, 1)
        if generator is not None:  # the world model initialises its RSSM with its own generator
            init_weights(self, generator)

    def initial(self, batch: tuple, device=None) -> torch.Tensor:
        """The state before an episode's first observation: zeros."""
        return torch.zeros(tuple(batch) + (self.feature_dim,), device=device)

    def split(self, feature: torch.Tensor):
        return feature[..., :self.deter], feature[..., self.deter:]

    def _sample(self, out: torch.Tensor, generator, sample: bool, head: str) -> torch.Tensor:
        """A head's output -> z, flat (..., stoch_dim). Non-finite logits (weights that
        diverged) raise ``NonFiniteError`` here, before ``torch.multinomial`` fails on them
        with a message about probabilities that names no cause."""
        if not torch.isfinite(out).all():
            bad = int((~torch.isfinite(out)).sum())
            raise NonFiniteLatent(f"the RSSM's {head} logits are not finite ({bad} of {out.numel()} "
                                 "are NaN or inf)")
        if self.latent == "categorical":
            logits = out.reshape(out.shape[:-1] + (self.stoch, self.classes))
            return categorical_latent(logits, self.unimix, generator, sample).reshape(out.shape[:-1] + (self.stoch_dim,))
        return gaussian_latent(out, generator, sample)

    def kl(self, p_out: torch.Tensor, q_out: torch.Tensor) -> torch.Tensor:
        """KL(p || q) between two heads' distributions, summed over the latent: (...,)."""
        if self.latent == "categorical":
            shape = p_out.shape[:-1] + (self.stoch, self.classes)
            return categorical_kl(p_out.reshape(shape), q_out.reshape(shape), self.unimix)
        return gaussian_kl(p_out, q_out)

    def _deter(self, feature: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The sequence model: h_t from (h_{t-1}, z_{t-1}, a_{t-1})."""
        h, z = self.split(feature)
        batch = h.shape[:-1]
        x = self.img_in(torch.cat([z, action], -1))
        h = self.gru(x.reshape(-1, x.shape[-1]), h.reshape(-1, self.deter))
        return h.reshape(batch + (self.deter,))

    def img_step(self, feature: torch.Tensor, action: torch.Tensor, generator=None, sample: bool = True):
        """One imagined step: the prior. Returns (next feature, prior head output)."""
        h = self._deter(feature, action)
        prior = self.prior_net(h)
        return torch.cat([h, self._sample(prior, generator, sample, "prior")], -1), prior

    def obs_step(self, feature: torch.Tensor, action: torch.Tensor, embed: torch.Tensor,
                 generator=None, sample: bool = True):
        """One observed step: the posterior given the embedding e_t.
        Returns (feature, posterior head output, prior head output)."""
        h = self._deter(feature, action)
        prior = self.prior_net(h)
        post = self.post_net(torch.cat([h, embed], -1))
        return torch.cat([h, self._sample(post, generator, sample, "posterior")], -1), post, prior

    def observe(self, embed: torch.Tensor, actions: torch.Tensor, is_first: torch.Tensor,
                generator=None, start: torch.Tensor | None = None):
        """Filter a batch of sequences: embed (B, T, E), actions (B, T, A) -- the action at
        index t led to observation t -- and is_first (B, T). ``start``: the state before
        index 0 (zeros if None). Returns features, posteriors and priors, each (B, T, .)."""
        batch, length = embed.shape[:2]
        feature = self.initial((batch,), embed.device) if start is None else start
        features, posts, priors = [], [], []
        for t in range(length):
            keep = (1.0 - is_first[:, t].float()).unsqueeze(-1)  # a new episode starts from zero
            feature, post, prior = self.obs_step(feature * keep, actions[:, t] * keep,
                                                 embed[:, t], generator)
            features.append(feature)
            posts.append(post)
            priors.append(prior)
        return torch.stack(features, 1), torch.stack(posts, 1), torch.stack(priors, 1)
