"""The networks Dreamer is built of: MLPs, and the CNN encoder and decoder of the image.

V3's conventions: LayerNorm and SiLU after every hidden layer; convolutions of kernel 4
and stride 2 that halve the image down to 4 x 4 (32 x 32: three stages; 64 x 64: four),
channels doubling per stage; the decoder mirrors the encoder with transposed
convolutions. Weights are drawn from an explicit generator (``init_weights``), so a
seed fixes every network.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def init_weights(module: nn.Module, generator: torch.Generator) -> nn.Module:
    """Xavier-uniform weights and zero biases for every linear and convolution layer, and
    torch's own uniform(+-1/sqrt(units)) for GRU cells, all drawn from ``generator``
    (torch's default initialisation would use the global generator)."""
    for m in module.modules():
        if isinstance(m, (nn.Linear, nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.xavier_uniform_(m.weight, generator=generator)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.GRUCell):
            bound = 1.0 / math.sqrt(m.hidden_size)
            for p in m.parameters():
                nn.init.uniform_(p, -bound, bound, generator=generator)
    return module


def mlp(inputs: int, outputs: int, hidden: int, layers: int) -> nn.Sequential:
    """``layers`` hidden layers of Linear -> LayerNorm -> SiLU, then a linear output."""
    parts, width = [], inputs
    for _ in range(layers):
        parts += [nn.Linear(width, hidden), nn.LayerNorm(hidden), nn.SiLU()]
        width = hidden
    parts.append(nn.Linear(width, outputs))
    return nn.Sequential(*parts)


def _stages(size: int) -> int:
    stages = int(round(math.log2(size / 4)))
    if 4 * 2 ** stages != size:
        raise ValueError(f"image size must be 4 times a power of 2, got {size}")
    return stages


class ConvEncoder(nn.Module):
    """(..., size, size, 3) uint8 image -> (..., embed) vector."""

    def __init__(self, size: int, depth: int):
        super().__init__()
        layers, channels = [], 3
        for i in range(_stages(size)):
            out = depth * 2 ** i
            layers += [nn.Conv2d(channels, out, 4, 2, 1), nn.GroupNorm(1, out), nn.SiLU()]
            channels = out
        self.net = nn.Sequential(*layers, nn.Flatten())
        self.embed_dim = channels * 16

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        batch = image.shape[:-3]
        x = image.reshape((-1,) + image.shape[-3:]).permute(0, 3, 1, 2).float() / 255.0 - 0.5
        return self.net(x).reshape(batch + (self.embed_dim,))


class ConvDecoder(nn.Module):
    """(..., feature) -> (..., size, size, 3) the image's mean, in [-0.5, 0.5] units."""

    def __init__(self, features: int, size: int, depth: int):
        super().__init__()
        stages = _stages(size)
        self.channels = depth * 2 ** (stages - 1)
        self.project = nn.Linear(features, self.channels * 16)
        layers, channels = [], self.channels
        for i in reversed(range(stages)):
            out = 3 if i == 0 else depth * 2 ** (i - 1)
            layers.append(nn.ConvTranspose2d(channels, out, 4, 2, 1))
            if i > 0:
                layers += [nn.GroupNorm(1, out), nn.SiLU()]
            channels = out
        self.net = nn.Sequential(*layers)

    def forward(self, feature: torch.Tensor) -> torch.Tensor:
        batch = feature.shape[:-1]
        x = self.project(feature.reshape(-1, feature.shape[-1])).reshape(-1, self.channels, 4, 4)
        return self.net(x).permute(0, 2, 3, 1).reshape(batch + self.net_shape(x))

    def net_shape(self, x) -> tuple:
        size = 4 * 2 ** (len([m for m in self.net if isinstance(m, nn.ConvTranspose2d)]))
        return (size, size, 3)


def image_target(image: torch.Tensor) -> torch.Tensor:
    """uint8 image -> the decoder's target units, [-0.5, 0.5]."""
    return image.float() / 255.0 - 0.5
