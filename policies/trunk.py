"""The Long et al. (2018) network trunk, for one network or several stacked into one pass.

Per member: ``Conv1d(C -> 32, k5, s2) -> ReLU -> Conv1d(32 -> 32, k3, s2) -> ReLU -> FC 256 ->
ReLU`` over the scan channels (the *features*), then ``concat(features, extras) -> FC 128 ->
ReLU -> FC out`` (the *head*), where the extras are (goal, velocity) for an actor and (goal,
velocity, action) for a critic.

``members = E`` stacks E independent networks (their own weights, each initialised like a
PyTorch ``Conv1d`` / ``Linear``) so that all of them run in one batched pass: the first
convolution of all members is one convolution with ``E * 32`` output channels over the shared
input, the second a grouped convolution (``groups=E``), the fully connected layers batched matrix
products (``baddbmm``) over ``[E, B, ...]``. The twin critics of SAC are ``members=2``; the
arithmetic is that of two separate networks (``tests/test_networks.py`` checks it).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def conv_output_length(n_beams: int) -> int:
    """Length of the second convolution's output for ``n_beams`` input beams."""
    l1 = (n_beams - 5) // 2 + 1
    return (l1 - 3) // 2 + 1


class LongTrunk(nn.Module):
    """``members`` Long et al. trunks with heads, evaluated in one pass.

    Args:
        in_channels: scan channels C (3: [scan, predicted scan, uncertainty] or 3 stacked scans).
        n_beams: beams per channel (at least 9).
        extra_dim: size of the vector joined at the FC stage.
        out_dim: outputs per member.
        members: E, networks stacked.
        conv_channels: filters per convolution (32 in Long et al.).
        fc_sizes: the two fully connected widths (256, 128 in Long et al.).
        generator: torch generator for the initial weights (no global RNG).
    """

    def __init__(self, in_channels: int, n_beams: int, extra_dim: int, out_dim: int,
                 members: int = 1, conv_channels: int = 32,
                 fc_sizes: tuple[int, int] = (256, 128),
                 generator: torch.Generator | None = None):
        super().__init__()
        if n_beams < 9:
            raise ValueError(f"the Long et al. trunk needs at least 9 beams, got n_beams={n_beams}")
        if members < 1:
            raise ValueError(f"members must be >= 1, got {members}")
        e, c, k = members, conv_channels, conv_channels
        self.members, self.in_channels, self.n_beams = e, in_channels, n_beams
        self.extra_dim, self.out_dim, self.conv_channels = extra_dim, out_dim, conv_channels
        h1, h2 = fc_sizes
        self.fc_sizes = (h1, h2)
        flat = c * conv_output_length(n_beams)
        self.conv1_weight = nn.Parameter(torch.empty(e * c, in_channels, 5))
        self.conv1_bias = nn.Parameter(torch.empty(e * c))
        self.conv2_weight = nn.Parameter(torch.empty(e * k, c, 3))
        self.conv2_bias = nn.Parameter(torch.empty(e * k))
        self.fc1_weight = nn.Parameter(torch.empty(e, flat, h1))
        self.fc1_bias = nn.Parameter(torch.empty(e, 1, h1))
        self.fc2_weight = nn.Parameter(torch.empty(e, h1 + extra_dim, h2))
        self.fc2_bias = nn.Parameter(torch.empty(e, 1, h2))
        self.out_weight = nn.Parameter(torch.empty(e, h2, out_dim))
        self.out_bias = nn.Parameter(torch.empty(e, 1, out_dim))
        self._fan_in = {
            "conv1": in_channels * 5, "conv2": c * 3, "fc1": flat, "fc2": h1 + extra_dim,
            "out": h2,
        }
        self.reset_parameters(generator)

    @torch.no_grad()
    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """PyTorch's default init (kaiming-uniform with a = sqrt(5): U(-1/sqrt(fan_in),
        1/sqrt(fan_in)) for weights and biases), member by member."""
        for name, fan_in in self._fan_in.items():
            bound = 1.0 / math.sqrt(fan_in)
            for p in (getattr(self, f"{name}_weight"), getattr(self, f"{name}_bias")):
                p.uniform_(-bound, bound, generator=generator)

    def features(self, channels: Tensor) -> Tensor:
        """``[B, C, n_beams]`` -> ``[E, B, fc_sizes[0]]`` (convolutions and the first FC layer)."""
        b = channels.shape[0]
        h = F.relu(F.conv1d(channels, self.conv1_weight, self.conv1_bias, stride=2))
        h = F.relu(F.conv1d(h, self.conv2_weight, self.conv2_bias, stride=2, groups=self.members))
        h = h.reshape(b, self.members, -1).transpose(0, 1)
        return F.relu(torch.baddbmm(self.fc1_bias, h, self.fc1_weight))

    def head(self, features: Tensor, extras: Tensor) -> Tensor:
        """``features [E, B, 256]`` and ``extras [B, x]`` (or ``[E, B, x]``) -> ``[E, B, out]``."""
        if extras.dim() == 2:
            extras = extras.unsqueeze(0).expand(self.members, -1, -1)
        h = torch.cat([features, extras.to(features.dtype)], dim=-1)
        h = F.relu(torch.baddbmm(self.fc2_bias, h, self.fc2_weight))
        return torch.baddbmm(self.out_bias, h, self.out_weight)

    def forward(self, channels: Tensor, extras: Tensor) -> Tensor:
        return self.head(self.features(channels), extras)


__all__ = ["LongTrunk", "conv_output_length"]
