"""The distributions and transforms Dreamer's losses are made of, each a small function
that can be checked by hand (``tests/test_dreamer.py``).

* ``symlog`` / ``symexp`` (DreamerV3 eq. 9): squash targets of unknown scale, so one
  setting of the network fits rewards of 0.01 and of 100.
* ``TwoHot``: a real number as a distribution over fixed bins (V3 eq. 10-11): reward and
  critic heads predict logits over bins in symlog space and learn by cross-entropy, which
  does not let one large target dominate the gradient as a squared error does.
* ``categorical_latent`` / ``gaussian_latent``: the stochastic part of the RSSM state.
  V3's categorical latents (32 x 32 there) with 1 % uniform mix and straight-through
  gradients; Dreamer v1's diagonal Gaussian as an option.
* ``kl_balance_loss``: V3's KL balancing and free bits (eq. 5).
* ``TanhNormal`` sampling: the actor's continuous actions in [-1, 1].
"""

from __future__ import annotations

import math

import torch
from torch.nn import functional as F

from ..errors import NonFiniteError


def symlog(x: torch.Tensor) -> torch.Tensor:
    """sign(x) log(1 + |x|)  (DreamerV3 eq. 9)."""
    return torch.sign(x) * torch.log1p(torch.abs(x))


def symexp(x: torch.Tensor) -> torch.Tensor:
    """The inverse of ``symlog``: sign(x) (exp|x| - 1)."""
    return torch.sign(x) * torch.expm1(torch.abs(x))


class TwoHot:
    """Real numbers as two-hot weights over ``bins`` equally spaced bins in symlog space
    between ``low`` and ``high`` (V3: 255 bins in [-20, 20])."""

    def __init__(self, bins: int = 255, low: float = -20.0, high: float = 20.0):
        if bins < 2:
            raise ValueError(f"two-hot needs at least 2 bins, got {bins}")
        self.n = bins
        self.low, self.high = float(low), float(high)

    def grid(self, like: torch.Tensor) -> torch.Tensor:
        return torch.linspace(self.low, self.high, self.n, device=like.device, dtype=like.dtype)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """(...,) reals -> (..., bins) weights: the two bins around symlog(x) share the
        weight in proportion to closeness, so sum(weights * bins) = symlog(x) exactly
        (inside the range; clipped outside)."""
        if not torch.isfinite(x).all():  # a NaN would become a wild bin index
            raise NonFiniteError("a two-hot target (a reward or a return) is not finite")
        y = symlog(x).clamp(self.low, self.high)
        step = (self.high - self.low) / (self.n - 1)
        position = (y - self.low) / step
        below = position.floor().clamp(0, self.n - 2)
        above_weight = (position - below).clamp(0.0, 1.0)
        below = below.long()
        weights = torch.zeros(y.shape + (self.n,), device=x.device, dtype=x.dtype)
        weights.scatter_(-1, below.unsqueeze(-1), (1 - above_weight).unsqueeze(-1))
        weights.scatter_add_(-1, (below + 1).unsqueeze(-1), above_weight.unsqueeze(-1))
        return weights

    def decode(self, logits: torch.Tensor) -> torch.Tensor:
        """(..., bins) logits -> (...,) the expected value, back through ``symexp``."""
        return symexp((torch.softmax(logits, -1) * self.grid(logits)).sum(-1))

    def decode_weights(self, weights: torch.Tensor) -> torch.Tensor:
        """(..., bins) probabilities (e.g. ``encode``'s) -> (...,) reals."""
        return symexp((weights * self.grid(weights)).sum(-1))

    def loss(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Cross-entropy of the logits against the two-hot target, (...,)."""
        return -(self.encode(target.detach()) * F.log_softmax(logits, -1)).sum(-1)


# -- the RSSM's stochastic latent ----------------------------------------------------------

def categorical_probs(logits: torch.Tensor, unimix: float) -> torch.Tensor:
    """Softmax over the last axis mixed with ``unimix`` of the uniform (V3: 1 %), so no
    class has probability 0 and the KL stays finite."""
    probs = torch.softmax(logits, -1)
    return (1 - unimix) * probs + unimix / probs.shape[-1]


def categorical_latent(logits: torch.Tensor, unimix: float, generator: torch.Generator | None,
                       sample: bool = True) -> torch.Tensor:
    """(..., stoch, classes) logits -> one-hot samples with straight-through gradients
    (the forward value is the one-hot sample, the gradient that of the probabilities).
    ``sample=False``: the mode (argmax) instead, for deterministic evaluation."""
    probs = categorical_probs(logits, unimix)
    flat = probs.reshape(-1, probs.shape[-1])
    if sample:
        index = torch.multinomial(flat.detach(), 1, generator=generator).squeeze(-1)
    else:
        index = flat.argmax(-1)
    one_hot = F.one_hot(index, probs.shape[-1]).to(probs.dtype).reshape(probs.shape)
    return one_hot + (probs - probs.detach())  # exactly one-hot forward


def categorical_kl(p_logits: torch.Tensor, q_logits: torch.Tensor, unimix: float) -> torch.Tensor:
    """KL(p || q) of the unimixed categoricals, summed over latents and classes: (...,)."""
    p = categorical_probs(p_logits, unimix)
    q = categorical_probs(q_logits, unimix)
    return (p * (torch.log(p) - torch.log(q))).sum((-2, -1))


GAUSSIAN_MIN_STD = 0.1  # Dreamer v1's lower bound on the latent's standard deviation


def gaussian_stats(out: torch.Tensor):
    """A head's output (..., 2 * stoch) -> mean and std (softplus, at least 0.1)."""
    mean, raw = out.chunk(2, -1)
    return mean, F.softplus(raw) + GAUSSIAN_MIN_STD


def gaussian_latent(out: torch.Tensor, generator: torch.Generator | None, sample: bool = True):
    mean, std = gaussian_stats(out)
    if not sample:
        return mean
    return mean + std * torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)


def gaussian_kl(p_out: torch.Tensor, q_out: torch.Tensor) -> torch.Tensor:
    """KL(p || q) of diagonal Gaussians, summed over the latent: (...,)."""
    pm, ps = gaussian_stats(p_out)
    qm, qs = gaussian_stats(q_out)
    return (torch.log(qs / ps) + (ps ** 2 + (pm - qm) ** 2) / (2 * qs ** 2) - 0.5).sum(-1)


def kl_balance_loss(kl, post: torch.Tensor, prior: torch.Tensor, *, free: float,
                    dyn_scale: float, rep_scale: float):
    """DreamerV3 eq. (5): KL balancing with free bits.

    The dynamics loss ``max(free, KL(sg(post) || prior))`` trains the prior towards the
    posterior; the representation loss ``max(free, KL(post || sg(prior)))`` keeps the
    posterior predictable. Scaled 0.5 and 0.1 in V3, so the prior moves more than the
    posterior. ``kl(p, q)`` computes KL(p || q) from the heads' outputs. Below ``free``
    nats a term gives no gradient (free bits), so the model is not pushed to ignore the
    observation once the prior is already good. Returns (loss (...,), KL(post||prior)).
    """
    dyn = kl(post.detach(), prior)
    rep = kl(post, prior.detach())
    loss = dyn_scale * torch.clamp(dyn, min=free) + rep_scale * torch.clamp(rep, min=free)
    return loss, dyn.detach()


# -- the actor's action distribution -------------------------------------------------------

def tanh_normal_sample(mean: torch.Tensor, std: torch.Tensor, generator: torch.Generator | None):
    """a = tanh(mean + std * eps), reparameterised; and log pi(a) with the tanh's change
    of variables: (..., act_dim), (...,)."""
    eps = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
    u = mean + std * eps
    log_prob = (-0.5 * eps ** 2 - torch.log(std) - 0.5 * math.log(2 * math.pi)).sum(-1)
    log_prob = log_prob - (2 * (math.log(2.0) - u - F.softplus(-2 * u))).sum(-1)
    return torch.tanh(u), log_prob


def tanh_normal_log_prob(mean: torch.Tensor, std: torch.Tensor, action: torch.Tensor):
    """log pi(a) of a given action (clipped inside (-1, 1)) under the tanh-normal."""
    a = action.clamp(-1 + 1e-6, 1 - 1e-6)
    u = torch.atanh(a)
    eps = (u - mean) / std
    log_prob = (-0.5 * eps ** 2 - torch.log(std) - 0.5 * math.log(2 * math.pi)).sum(-1)
    return log_prob - (2 * (math.log(2.0) - u - F.softplus(-2 * u))).sum(-1)
