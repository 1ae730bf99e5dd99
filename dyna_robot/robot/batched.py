"""Several small networks computed as one: a member axis in front of every weight.

MBPO's world model is an ensemble of 7 networks and SAC's critic is a pair of them. Run
one after another, each is a chain of small matrix products and Python overhead; with the
members stacked along a leading axis, each layer is one batched matrix product
(``torch.baddbmm``) over all members at once. Inputs and outputs have the shape
(members, batch, features); member m's slice is exactly what member m alone computes.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class BatchedLinear(nn.Module):
    """``members`` independent linear layers ``in_features -> out_features``."""

    def __init__(self, members: int, in_features: int, out_features: int,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(members, in_features, out_features))
        self.bias = nn.Parameter(torch.zeros(members, 1, out_features))
        # the initialisation of torch.nn.Linear (uniform, fan-in scaled), member by member
        bound = 1.0 / math.sqrt(in_features)
        with torch.no_grad():
            self.weight.uniform_(-bound, bound, generator=generator)
            self.bias.uniform_(-bound, bound, generator=generator)

    def forward(self, x: torch.Tensor, members: torch.Tensor | None = None) -> torch.Tensor:
        """x: (members, batch, in) -> (members, batch, out); ``members`` (indices): compute
        only those members (x then has one slice per chosen member)."""
        if members is None:
            return torch.baddbmm(self.bias, x, self.weight)
        return torch.baddbmm(self.bias[members], x, self.weight[members])


class BatchedMLP(nn.Module):
    """``members`` multilayer perceptrons of the same shape, computed in one pass."""

    def __init__(self, members: int, in_features: int, out_features: int, hidden: int,
                 layers: int, activation: type[nn.Module] = nn.ReLU,
                 generator: torch.Generator | None = None):
        super().__init__()
        sizes = [in_features] + [hidden] * layers + [out_features]
        self.layers = nn.ModuleList(BatchedLinear(members, a, b, generator)
                                    for a, b in zip(sizes[:-1], sizes[1:]))
        self.activation = activation()
        self.members = members

    def forward(self, x: torch.Tensor, members: torch.Tensor | None = None) -> torch.Tensor:
        """x: (members, batch, in) -- or (batch, in), the same input for every member.
        ``members``: indices of the members to compute (all by default)."""
        if x.dim() == 2:
            x = x.expand(self.members if members is None else len(members), *x.shape)
        for layer in self.layers[:-1]:
            x = self.activation(layer(x, members))
        return self.layers[-1](x, members)
