"""The networks Dreamer is built of: MLPs, and the CNN encoder and decoder of the image.

V3's conventions: LayerNorm and SiLU after every hidden layer; convolutions of kernel 4
and stride 2 that halve the image until it is 4 pixels high (32 x 32: three stages, down
to 4 x 4; 64 x 64: four), channels doubling per stage; the decoder mirrors the encoder
with transposed convolutions. A frame may be wider than high (the maze-aspect frame: 32 high and 48
wide, the maze's aspect, ends at 4 x 6): its width must then be a multiple of 2 to the
number of stages. Weights are drawn from an explicit generator (``init_weights``), so a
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


def image_shape(size) -> tuple[int, int]:
    """An image size as (height, width): an int is a square's side."""
    if isinstance(size, (tuple, list)):
        height, width = size
        return int(height), int(width)
    return int(size), int(size)


def _stages(size) -> int:
    """Stride-2 stages that take the image's height down to 4 (its width must halve as often)."""
    height, width = image_shape(size)
    stages = int(round(math.log2(height / 4))) if height >= 4 else -1
    if stages < 1 or 4 * 2 ** stages != height:
        raise ValueError(f"image height must be 4 times a power of 2 (at least 8), got {height}")
    if width < 2 ** stages or width % 2 ** stages:
        raise ValueError(f"image width must be a multiple of {2 ** stages} (height {height}), "
                         f"got {width}")
    return stages


def bottom_shape(size) -> tuple[int, int]:
    """(height, width) of the encoder's last feature map (the decoder's first): 4 high."""
    # DEVIATION: V3's frames are square and end at 4 x 4; a frame of the maze's
    # aspect (32 x 48) ends at 4 x 6, so the embedding and the decoder's projection are 1.5x
    height, width = image_shape(size)
    stages = _stages(size)
    return height // 2 ** stages, width // 2 ** stages


class ConvEncoder(nn.Module):
    """(..., height, width, 3) uint8 image -> (..., embed) vector. ``size``: the side of a
    square image, or (height, width)."""

    def __init__(self, size, depth: int):
        super().__init__()
        layers, channels = [], 3
        for i in range(_stages(size)):
            out = depth * 2 ** i
            layers += [nn.Conv2d(channels, out, 4, 2, 1), nn.GroupNorm(1, out), nn.SiLU()]
            channels = out
        self.net = nn.Sequential(*layers, nn.Flatten())
        h, w = bottom_shape(size)
        self.embed_dim = channels * h * w

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        batch = image.shape[:-3]
        x = image.reshape((-1,) + image.shape[-3:]).permute(0, 3, 1, 2).float() / 255.0 - 0.5
        return self.net(x).reshape(batch + (self.embed_dim,))


class ConvDecoder(nn.Module):
    """(..., feature) -> (..., height, width, 3) the image's mean, in [-0.5, 0.5] units.
    ``size``: the side of a square image, or (height, width)."""

    def __init__(self, features: int, size, depth: int):
        super().__init__()
        stages = _stages(size)
        self.shape = image_shape(size) + (3,)
        self.bottom = bottom_shape(size)
        self.channels = depth * 2 ** (stages - 1)
        self.project = nn.Linear(features, self.channels * self.bottom[0] * self.bottom[1])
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
        x = self.project(feature.reshape(-1, feature.shape[-1])).reshape(
            (-1, self.channels) + self.bottom)
        return self.net(x).permute(0, 2, 3, 1).reshape(batch + self.shape)


def image_target(image: torch.Tensor) -> torch.Tensor:
    """uint8 image -> the decoder's target units, [-0.5, 0.5]."""
    return image.float() / 255.0 - 0.5
