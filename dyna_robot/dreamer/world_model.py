"""Dreamer's world model: encoder, RSSM, decoder, reward and continuation heads, and the
loss that trains them together on replayed sequences (DreamerV3 eq. 4-5).

    L = L_pred + 0.5 L_dyn + 0.1 L_rep
    L_pred = reconstruction + reward (two-hot, symlog) + continuation (Bernoulli)

Image reconstruction is the squared error summed over pixels (in [-0.5, 0.5] units);
a state vector is encoded and reconstructed in symlog units (V3's choice for vectors).
The reward and continuation heads read the state s_t reached *with* observation t: r_t is
the reward received on arriving at o_t, c_t = 1 unless o_t is terminal.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from ..errors import NonFiniteError
from .distributions import TwoHot, kl_balance_loss, symlog
from .networks import ConvDecoder, ConvEncoder, image_target, init_weights, mlp
from .rssm import RSSM


class RSSMWorldModel(nn.Module):
    """Dreamer's networks as one module (the RSSM, encoder, decoder, reward and continue
    heads); the loop's ``RobotModel`` over it is ``dyna_parts.DreamerModel``."""

    def __init__(self, config, act_dim: int, generator: torch.Generator):
        super().__init__()
        self.config = config
        self.pixels = config.observation == "pixels"
        if self.pixels:
            self.encoder = ConvEncoder(config.image_shape, config.cnn_depth)
            embed = self.encoder.embed_dim
        else:
            obs_dim = config.obs_shape[0]
            embed = config.hidden
            self.encoder = mlp(obs_dim, embed, config.hidden, config.layers)
        self.rssm = RSSM(act_dim, embed, deter=config.deter, stoch=config.stoch,
                         classes=config.classes, hidden=config.hidden, latent=config.latent,
                         unimix=config.unimix)
        features = self.rssm.feature_dim
        if self.pixels:
            self.decoder = ConvDecoder(features, config.image_shape, config.cnn_depth)
        else:
            self.decoder = mlp(features, config.obs_shape[0], config.hidden, config.layers)
        self.twohot = TwoHot(config.reward_bins)
        self.reward_head = mlp(features, config.reward_bins, config.hidden, config.layers)
        self.cont_head = mlp(features, 1, config.hidden, config.layers)
        init_weights(self, generator)
        # V3 initialises the reward head's output at zero, so early predictions are 0
        nn.init.zeros_(self.reward_head[-1].weight)
        self.optimizer = torch.optim.Adam(self.parameters(), lr=config.model_lr)
        self.updates = 0

    # -- the parts, one at a time -----------------------------------------------------------
    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        return self.encoder(obs) if self.pixels else self.encoder(symlog(obs))

    def decode(self, feature: torch.Tensor) -> torch.Tensor:
        """The observation's reconstruction: image in [-0.5, 0.5] units, or the state
        (back from symlog units)."""
        out = self.decoder(feature)
        return out if self.pixels else torch.sign(out) * torch.expm1(out.abs())

    def reward(self, feature: torch.Tensor) -> torch.Tensor:
        return self.twohot.decode(self.reward_head(feature))

    def continuation(self, feature: torch.Tensor) -> torch.Tensor:
        """The probability that the state is not terminal."""
        return torch.sigmoid(self.cont_head(feature).squeeze(-1))

    def observe(self, batch: dict, generator) -> tuple:
        embed = self.embed(batch["obs"])
        return self.rssm.observe(embed, batch["action"], batch["is_first"], generator)

    # -- training ------------------------------------------------------------------------------
    def loss(self, batch: dict, generator):
        """The world model's loss on a batch of sequences (B, T, ...). Returns (loss,
        metrics, posterior features (B, T, F))."""
        c = self.config
        features, posts, priors = self.observe(batch, generator)
        out = self.decoder(features)
        if self.pixels:
            recon = ((out - image_target(batch["obs"])) ** 2).sum((-3, -2, -1))
        else:
            recon = ((out - symlog(batch["obs"])) ** 2).sum(-1)
        reward = self.twohot.loss(self.reward_head(features), batch["reward"])
        cont_target = 1.0 - batch["is_terminal"].float()
        cont = F.binary_cross_entropy_with_logits(self.cont_head(features).squeeze(-1), cont_target,
                                                  reduction="none")
        kl, kl_value = kl_balance_loss(self.rssm.kl, posts, priors, free=c.kl_free,
                                       dyn_scale=c.kl_dyn, rep_scale=c.kl_rep)
        loss = (recon + reward + cont + kl).mean()
        metrics = {"model_loss": loss.detach(), "recon_loss": recon.mean().detach(),
                   "reward_loss": reward.mean().detach(), "cont_loss": cont.mean().detach(),
                   "kl": kl_value.mean()}
        return loss, metrics, features

    def train_step(self, batch: dict, generator):
        """One Adam step on ``loss``; returns (metrics as floats, detached posterior features)."""
        loss, metrics, features = self.loss(batch, generator)
        if not torch.isfinite(loss):
            values = {k: float(v) for k, v in metrics.items()}
            bad = ", ".join(k for k, v in values.items() if not math.isfinite(v) and k != "model_loss")
            raise NonFiniteError(f"the world model's loss is {loss.item()} in its update {self.updates + 1}"
                                 f" (not finite: {bad or 'the sum only'}; metrics {values})")
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.parameters(), self.config.model_grad_clip)
        self.optimizer.step()
        self.updates += 1
        return {k: float(v) for k, v in metrics.items()}, features.detach()

    # -- open-loop prediction (the dreamer_imagination experiment) -------------------------------
    @torch.no_grad()
    def open_loop(self, batch: dict, context: int, generator, sample: bool = False):
        """Filter the first ``context`` steps of each sequence, then imagine the rest with the
        sequence's own actions, never seeing its observations. Returns the decoded
        predictions and predicted rewards of steps context .. T-1: (B, T - context, ...)."""
        first = {k: v[:, :context] for k, v in batch.items()}
        features, _, _ = self.observe(first, generator)
        feature = features[:, -1]
        frames, rewards = [], []
        for t in range(context, batch["action"].shape[1]):
            feature, _ = self.rssm.img_step(feature, batch["action"][:, t], generator, sample)
            frames.append(self.decode(feature))
            rewards.append(self.reward(feature))
        return torch.stack(frames, 1), torch.stack(rewards, 1)
