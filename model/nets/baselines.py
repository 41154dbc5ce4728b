"""Ablation variants and comparison baselines.

* ``MeanAggregator`` (variant ``avg``): A_i = mean(V_0..V_i), no parameters.
* ``ResidualUpdater`` (variant ``updater``): a re-implementation of the *updater* network of
  Delanoy et al. 2018 ("3D Sketching using Multi-View Deep Volumetric Prediction") in our
  feature space.
* ``PIFuNet`` (variant ``pifu``): PIFu (Saito et al. 2019) pixel-aligned implicit function with a
  small stacked-hourglass image encoder and multi-view average pooling inside the point MLP.
* ``visual_hull`` / ``visual_hull_points``: a non-learned baseline carving the grid with the
  filled sketch outlines.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ..cameras import View, grid_points, project, project_torch
from .aggregation import conv_bn
from .common import CameraBatch, as_cameras, channels_last

# --------------------------------------------------------------------------------------------
# Aggregation variants
# --------------------------------------------------------------------------------------------


class MeanAggregator(nn.Module):
    """``avg`` ablation: A_i = (n_prev * A_{i-1} + V_i) / (n_prev + 1), i.e. the running mean of
    V_0..V_i when A_{i-1} is the mean of ``n_prev`` views. No parameters."""

    def forward(self, a_prev: torch.Tensor, v: torch.Tensor, n_prev: int = 1) -> torch.Tensor:
        if a_prev.shape != v.shape:
            raise ValueError(f"A {tuple(a_prev.shape)} and V {tuple(v.shape)} differ")
        if n_prev < 1:
            raise ValueError("n_prev (views already in A) must be >= 1")
        return (a_prev.to(v.dtype) * n_prev + v) / (n_prev + 1)


class ResidualUpdater(nn.Module):
    """``updater`` variant, after Delanoy et al. 2018: A_i = A_{i-1} + g(cat(A_{i-1}, V_i)).

    Delanoy et al. predict a voxel grid from the first sketch and then apply an *updater* CNN
    that takes the current prediction plus the sketch of a new view and outputs an updated
    prediction, iterated over the views. Ours applies the same idea to the feature tensors:
    g is a small 3D U-Net (two stride-2 levels, skip connections, trilinear upsampling) and the
    update is residual, so the network only has to learn the correction the new view brings.

    How it differs from ``Aggregator`` (the paper's agg): agg re-synthesises A_i from scratch with
    three full-resolution 3x3x3 conv blocks (a 7^3 receptive field), while the updater keeps
    A_{i-1} through an identity path and predicts a multi-scale (U-Net, ~28^3 receptive field)
    residual. Differences from Delanoy et al.: they update occupancy voxels (not features),
    resample the volume into the new view's camera frame, feed the 2-D sketch through an image
    encoder, and iterate the updater over all views until convergence; we update features in the
    object frame (the lifting already aligns V_i with the grid) and apply it once per new view.
    Compute is comparable to agg (~14 GMAC at 64^3 vs 12.7).
    """

    def __init__(
        self, channels: int = 16, width: int = 32, padding_mode: str = "zeros", use_channels_last: bool = True
    ):
        super().__init__()
        self.use_channels_last = use_channels_last
        c0, c1, c2 = channels, width, 2 * width
        self.enc0 = conv_bn(2 * channels, c0, padding_mode)
        self.down1 = nn.Sequential(
            nn.Conv3d(c0, c1, 3, 2, 1, bias=False),
            nn.BatchNorm3d(c1),
            nn.ReLU(),
            conv_bn(c1, c1, padding_mode),
        )
        self.down2 = nn.Sequential(
            nn.Conv3d(c1, c2, 3, 2, 1, bias=False),
            nn.BatchNorm3d(c2),
            nn.ReLU(),
            conv_bn(c2, c2, padding_mode),
        )
        self.up1 = conv_bn(c2 + c1, c1, padding_mode)
        self.up0 = conv_bn(c1 + c0, c0, padding_mode)
        self.out = nn.Conv3d(c0, channels, 1)

    def forward(self, a_prev: torch.Tensor, v: torch.Tensor, n_prev: int = 1) -> torch.Tensor:
        if a_prev.shape != v.shape:
            raise ValueError(f"A {tuple(a_prev.shape)} and V {tuple(v.shape)} differ")
        a_prev = a_prev.to(v.dtype)
        x = channels_last(torch.cat([a_prev, v], 1), self.use_channels_last)
        e0 = self.enc0(x)
        e1 = self.down1(e0)
        e2 = self.down2(e1)
        u1 = self.up1(
            torch.cat([F.interpolate(e2, size=e1.shape[-3:], mode="trilinear", align_corners=False), e1], 1)
        )
        u0 = self.up0(
            torch.cat([F.interpolate(u1, size=e0.shape[-3:], mode="trilinear", align_corners=False), e0], 1)
        )
        delta = self.out(u0)
        return a_prev + delta.to(a_prev.dtype)


# --------------------------------------------------------------------------------------------
# PIFu
# --------------------------------------------------------------------------------------------


class _ConvBlock(nn.Module):
    """PIFu/HourGlass residual block: three BN-ReLU-conv3x3 (out/2, out/4, out/4) concatenated,
    plus a (projected) identity."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        c1, c2 = cout // 2, cout // 4
        c3 = cout - c1 - c2
        self.b1 = nn.Sequential(nn.BatchNorm2d(cin), nn.ReLU(), nn.Conv2d(cin, c1, 3, 1, 1, bias=False))
        self.b2 = nn.Sequential(nn.BatchNorm2d(c1), nn.ReLU(), nn.Conv2d(c1, c2, 3, 1, 1, bias=False))
        self.b3 = nn.Sequential(nn.BatchNorm2d(c2), nn.ReLU(), nn.Conv2d(c2, c3, 3, 1, 1, bias=False))
        self.skip = (
            nn.Identity()
            if cin == cout
            else nn.Sequential(nn.BatchNorm2d(cin), nn.ReLU(), nn.Conv2d(cin, cout, 1, bias=False))
        )

    def forward(self, x):
        y1 = self.b1(x)
        y2 = self.b2(y1)
        y3 = self.b3(y2)
        return torch.cat([y1, y2, y3], 1) + self.skip(x)


class _HourGlass(nn.Module):
    def __init__(self, depth: int, c: int):
        super().__init__()
        self.up = _ConvBlock(c, c)
        self.low1 = _ConvBlock(c, c)
        self.low2 = _HourGlass(depth - 1, c) if depth > 1 else _ConvBlock(c, c)
        self.low3 = _ConvBlock(c, c)

    def forward(self, x):
        up = self.up(x)
        low = self.low3(self.low2(self.low1(F.avg_pool2d(x, 2))))
        return up + F.interpolate(low, size=x.shape[-2:], mode="bilinear", align_corners=False)


class HourglassEncoder(nn.Module):
    """Stacked hourglass image encoder (PIFu's HGFilter, smaller): (B, Cin, 256, 256) ->
    list of per-stack feature maps (B, C, 64, 64) (the last one is used for queries; PIFu
    supervises every stack)."""

    def __init__(self, in_channels: int = 1, channels: int = 64, stacks: int = 2, depth: int = 4):
        super().__init__()
        c = channels
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, c, 7, 2, 3), nn.BatchNorm2d(c), nn.ReLU(), _ConvBlock(c, c)
        )
        self.pre = _ConvBlock(c, c)
        self.stacks = nn.ModuleList()
        for s in range(stacks):
            self.stacks.append(
                nn.ModuleDict(
                    {
                        "hg": _HourGlass(depth, c),
                        "top": _ConvBlock(c, c),
                        "ll": nn.Sequential(nn.Conv2d(c, c, 1), nn.BatchNorm2d(c), nn.ReLU()),
                        "out": nn.Conv2d(c, c, 1),
                        "bl": nn.Conv2d(c, c, 1) if s < stacks - 1 else nn.Identity(),
                        "al": nn.Conv2d(c, c, 1) if s < stacks - 1 else nn.Identity(),
                    }
                )
            )

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(2.0 * x - 1.0)
        x = self.pre(F.avg_pool2d(x, 2))
        outs = []
        for s, st in enumerate(self.stacks):
            ll = st["ll"](st["top"](st["hg"](x)))
            out = st["out"](ll)
            outs.append(out)
            if s < len(self.stacks) - 1:
                x = x + st["bl"](ll) + st["al"](out)
        return outs


class PIFuNet(nn.Module):
    """PIFu baseline: f(Phi(x_v, I_v), z_v(p)) with the per-view hidden features averaged over
    the views inside the MLP (PIFu's SurfaceClassifier: mean pooling after layer len//2; every
    layer after the first also sees the input feature again).

    ``encode(images (B, V, Cin, H, W), cams)`` -> state; ``decode(state, points (B, N, 3))`` ->
    logits (B, N). ``cams``: a list of V ``Cameras`` (each a batch of B) or frames (B, V, 3, 3).
    """

    def __init__(
        self, in_channels: int = 1, channels: int = 64, stacks: int = 2, mlp: Sequence[int] = (512, 256, 128)
    ):
        super().__init__()
        self.in_channels = in_channels
        self.image_encoder = HourglassEncoder(in_channels, channels, stacks)
        cin = channels + 1
        dims = [cin, *mlp, 1]
        self.layers = nn.ModuleList(
            nn.Linear(dims[i] + (cin if i else 0), dims[i + 1]) for i in range(len(dims) - 1)
        )
        self.pool_after = len(self.layers) // 2

    @staticmethod
    def _frames(cams, B: int, V: int, device) -> torch.Tensor:
        if isinstance(cams, torch.Tensor):
            frames = cams
        else:
            frames = torch.stack([as_cameras(c, device).frames for c in cams], 1)
        if frames.shape != (B, V, 3, 3):
            raise ValueError(f"frames must be (B, V, 3, 3) = ({B}, {V}, 3, 3), got {tuple(frames.shape)}")
        return frames.to(device)

    def encode(self, images: torch.Tensor, cams) -> dict:
        if images.ndim != 5 or images.shape[2] != self.in_channels:
            raise ValueError(f"images must be (B, V, {self.in_channels}, H, W), got {tuple(images.shape)}")
        B, V = images.shape[:2]
        fmap = self.image_encoder(images.flatten(0, 1))[-1]
        return {"fmap": fmap.view(B, V, *fmap.shape[1:]), "frames": self._frames(cams, B, V, images.device)}

    def decode(self, state: dict, points: torch.Tensor) -> torch.Tensor:
        fmap, frames = state["fmap"], state["frames"]
        B, V = fmap.shape[:2]
        if points.ndim != 3 or points.shape[0] != B or points.shape[-1] != 3:
            raise ValueError(f"points must be (B, N, 3) with B = {B}, got {tuple(points.shape)}")
        N = points.shape[1]
        feats = []
        for b in range(B):
            uv, depth = project_torch(points[b].float(), frames[b].float())  # (V, N, 2), (V, N)
            f = F.grid_sample(
                fmap[b],
                uv.view(V, 1, N, 2).to(fmap.dtype),
                mode="bilinear",
                padding_mode="zeros",
                align_corners=False,
            )  # (V, C, 1, N)
            z = (2.0 * depth - 1.0).view(V, N, 1)
            feats.append(torch.cat([f.view(V, -1, N).transpose(1, 2), z.to(f.dtype)], -1))
        feat = torch.stack(feats)  # (B, V, N, C + 1)
        if not torch.is_autocast_enabled(feat.device.type):
            feat = feat.to(self.layers[0].weight.dtype)
        y = feat
        for i, layer in enumerate(self.layers):
            y = layer(y if i == 0 else torch.cat([y, feat.to(y.dtype)], -1))
            if i < len(self.layers) - 1:
                y = F.leaky_relu(y)
            if i == self.pool_after:
                y = y.mean(1, keepdim=True)
                feat = feat.mean(1, keepdim=True)
        return y.view(B, N).float()

    def forward(self, images: torch.Tensor, cams, points: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(images, cams), points)


# --------------------------------------------------------------------------------------------
# Visual hull (non-learned)
# --------------------------------------------------------------------------------------------


def silhouette(sketch: np.ndarray, close: int = 5, threshold: float = 0.5) -> np.ndarray:
    """(H, W) sketch (stroke 1 on 0) -> (H, W) bool filled outline: strokes are closed with a
    ``close`` x ``close`` elliptic kernel (bridging small gaps), then everything not reached by a
    flood fill from the image border is inside."""
    s = np.asarray(sketch, np.float32)
    if s.ndim != 2:
        raise ValueError(f"sketch must be (H, W), got {s.shape}")
    strokes = (s > threshold).astype(np.uint8)
    if close > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close, close))
        strokes = cv2.morphologyEx(strokes, cv2.MORPH_CLOSE, k)
    flood = np.pad(strokes, 1)  # a background frame connects the whole border
    mask = np.zeros((flood.shape[0] + 2, flood.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, mask, (0, 0), 2)
    return flood[1:-1, 1:-1] != 2


def visual_hull_points(
    sketches: Sequence[np.ndarray], views: Sequence[View], points: np.ndarray, close: int = 5
) -> np.ndarray:
    """Occupancy (M,) bool of object-space ``points`` (M, 3): inside the filled outline of every
    sketch (nearest pixel) at its view; points projecting outside an image are empty."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    occ = np.ones(len(pts), bool)
    for sk, view in zip(sketches, views, strict=True):
        sil = silhouette(sk, close)
        h, w = sil.shape
        row, col, _ = project(pts, view, size=h)
        r = np.floor(row + 0.5).astype(np.int64)
        c = np.floor(col + 0.5).astype(np.int64)
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        inside = np.zeros(len(pts), bool)
        inside[ok] = sil[r[ok], c[ok]]
        occ &= inside
    return occ


def visual_hull(
    sketches: Sequence[np.ndarray], views: Sequence[View], grid: int = 64, close: int = 5
) -> np.ndarray:
    """Visual hull on the ``grid``^3 cell centres: (grid, grid, grid) bool in (Z, Y, X) layout."""
    pts = grid_points(grid).reshape(-1, 3)
    return visual_hull_points(sketches, views, pts, close).reshape(grid, grid, grid)


__all__ = [
    "MeanAggregator",
    "ResidualUpdater",
    "PIFuNet",
    "HourglassEncoder",
    "silhouette",
    "visual_hull",
    "visual_hull_points",
    "CameraBatch",
]
