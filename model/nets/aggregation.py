"""Iterative feature aggregation module (paper Sec. 4.2, Eq. 2): A_i = agg(A_{i-1}, V_i).

Three stacked 3D convolutional blocks on cat(A_{i-1}, V_i) (2C = 32 channels) -> A_i (C = 16):
conv 32->32 BN ReLU, conv 32->16 BN ReLU, conv 16->16 BN.

Deviation from the official code: its third block ends in a ReLU, so every aggregated A_i >= 0
while A_0 = V_0 (the lifting output, after BatchNorm) is signed; the frozen IF-Net then sees two
different input distributions. Here the last block is linear (conv + BN), so agg can reproduce
V-like tensors. ``residual=True`` (``NetConfig.agg_residual``) adds A_{i-1} to the output, with the
last BatchNorm's scale initialised to zero, so the untrained module is the identity on A_{i-1}.
The masked editing (Eq. 3-4: replace - aggregate - replace) lives in the engine
and calls this module as ``agg(A_prev, V)``.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from .common import channels_last


def conv_bn(cin: int, cout: int, padding_mode: str = "zeros", relu: bool = True) -> nn.Sequential:
    layers = [nn.Conv3d(cin, cout, 3, padding=1, padding_mode=padding_mode, bias=False), nn.BatchNorm3d(cout)]
    if relu:
        layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Aggregator(nn.Module):
    """agg(A_prev (B, C, N, N, N), V (B, C, N, N, N)) -> A (B, C, N, N, N)."""

    def __init__(self, channels: int = 16, padding_mode: str = "zeros", use_channels_last: bool = True,
                 residual: bool = False):
        super().__init__()
        self.use_channels_last = use_channels_last
        self.residual = residual
        self.net = nn.Sequential(
            conv_bn(2 * channels, 2 * channels, padding_mode),
            conv_bn(2 * channels, channels, padding_mode),
            conv_bn(channels, channels, padding_mode, relu=False),
        )
        if residual:  # start as the identity on A_prev (NetConfig.agg_residual)
            nn.init.zeros_(self.net[-1][1].weight)

    def forward(self, a_prev: torch.Tensor, v: torch.Tensor, n_prev: int = 1) -> torch.Tensor:
        """``n_prev`` (views already in A) is accepted for a uniform API and ignored."""
        if a_prev.shape != v.shape:
            raise ValueError(f"A {tuple(a_prev.shape)} and V {tuple(v.shape)} differ")
        x = channels_last(torch.cat([a_prev.to(v.dtype), v], 1), self.use_channels_last)
        out = self.net(x)
        return out + a_prev.to(out.dtype) if self.residual else out
