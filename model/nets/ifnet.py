"""IF-Net-style implicit surface predictor (paper Sec. 4.3), without IF-Net's neighbour
displacements.

Encoder on A (B, C, N, N, N): per level two 3x3x3 convs (ReLU) + BatchNorm, then max-pool,
three times -> feature grids F0..F3 at N, N/2, N/4, N/8 with 32/64/128/128 channels.

Decoder for query points p (B, M, 3) in object space [-0.5, 0.5]^3: trilinear features
F0(p)..F3(p) (``grid_sample`` at 2p, align_corners=False, border padding, or the equivalent
corner gather) concatenated with p -> 355 channels -> MLP 355 -> 256 -> 256 -> 256 -> 1 (ReLU)
-> occupancy logits (B, M); occupancy = sigmoid(logit), inside where > 0.5 (logit > 0).

Split API so the engine encodes once and queries many points in chunks:
``feats = ifnet.encode(A)``; ``logits = ifnet.decode(feats, points)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F

from .common import SAMPLERS, channels_last


class IFNetEncoder(nn.Module):
    """A (B, C, N, N, N) -> [F0 (B, c0, N..), F1 (B, c1, N/2..), F2 (N/4), F3 (N/8)]."""

    def __init__(
        self,
        in_channels: int = 16,
        channels: Sequence[int] = (32, 64, 128, 128),
        padding_mode: str = "zeros",
        use_channels_last: bool = True,
    ):
        super().__init__()
        self.use_channels_last = use_channels_last
        levels = []
        cin = in_channels
        for c in channels:
            levels.append(
                nn.ModuleDict(
                    {
                        "conv_a": nn.Conv3d(cin, c, 3, padding=1, padding_mode=padding_mode),
                        "conv_b": nn.Conv3d(c, c, 3, padding=1, padding_mode=padding_mode),
                        "bn": nn.BatchNorm3d(c),
                    }
                )
            )
            cin = c
        self.levels = nn.ModuleList(levels)

    def forward(self, a: torch.Tensor) -> list[torch.Tensor]:
        x = channels_last(a, self.use_channels_last)
        feats = []
        for k, lv in enumerate(self.levels):
            if k:
                x = F.max_pool3d(x, 2)
            x = F.relu(lv["conv_a"](x))
            x = F.relu(lv["conv_b"](x))
            x = lv["bn"](x)
            feats.append(x)
        return feats


class PointDecoder(nn.Module):
    """(feature grids, points (B, M, 3)) -> occupancy logits (B, M)."""

    def __init__(
        self, feat_channels: Sequence[int] = (32, 64, 128, 128), hidden: int = 256, sampler: str = "gather"
    ):
        super().__init__()
        self.sampler = sampler
        cin = sum(feat_channels) + 3
        self.fc_0 = nn.Linear(cin, hidden)
        self.fc_1 = nn.Linear(hidden, hidden)
        self.fc_2 = nn.Linear(hidden, hidden)
        self.fc_out = nn.Linear(hidden, 1)

    def point_features(self, feats: Sequence[torch.Tensor], points: torch.Tensor) -> torch.Tensor:
        """(B, M, sum(c) + 3): F0(p) .. F3(p), p."""
        sample = SAMPLERS[self.sampler]
        parts = [sample(f, points) for f in feats]
        dtype = parts[0].dtype
        parts.append(points.to(dtype))
        return torch.cat([p.to(dtype) for p in parts], -1)

    def forward(self, feats: Sequence[torch.Tensor], points: torch.Tensor) -> torch.Tensor:
        if points.ndim != 3 or points.shape[-1] != 3 or points.shape[0] != feats[0].shape[0]:
            raise ValueError(
                f"points must be (B, M, 3) with B = {feats[0].shape[0]}, got {tuple(points.shape)}"
            )
        h = self.point_features(feats, points)
        if not torch.is_autocast_enabled(h.device.type):
            h = h.to(self.fc_0.weight.dtype)  # bf16 grids from an autocast encode, fp32 decode
        h = F.relu(self.fc_0(h))
        h = F.relu(self.fc_1(h))
        h = F.relu(self.fc_2(h))
        return self.fc_out(h).squeeze(-1).float()


class IFNet(nn.Module):
    """Encoder + point decoder, with the split ``encode`` / ``decode`` API."""

    def __init__(
        self,
        in_channels: int = 16,
        channels: Sequence[int] = (32, 64, 128, 128),
        hidden: int = 256,
        sampler: str = "gather",
        padding_mode: str = "zeros",
        use_channels_last: bool = True,
    ):
        super().__init__()
        self.encoder = IFNetEncoder(in_channels, channels, padding_mode, use_channels_last)
        self.decoder = PointDecoder(channels, hidden, sampler)

    def encode(self, a: torch.Tensor) -> list[torch.Tensor]:
        """A (B, C, N, N, N) -> list of 4 feature grids (B, c_k, N/2^k, ...) (channels_last_3d
        when the decoder gathers, so that every decode call reads them without a copy)."""
        feats = self.encoder(a)
        if self.decoder.sampler == "gather":
            feats = [channels_last(f) for f in feats]
        return feats

    def decode(self, feats: Sequence[torch.Tensor], points: torch.Tensor) -> torch.Tensor:
        """points (B, M, 3) in [-0.5, 0.5]^3 -> logits (B, M) float32."""
        return self.decoder(feats, points)

    def forward(self, a: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(a), points)
