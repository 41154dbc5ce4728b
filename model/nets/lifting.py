"""Geometry-aligned lifting encoder (paper Sec. 4.2, Feature Lifting).

For every cell centre X of the N^3 grid (``cameras.grid_points``), project it into view i
(``cameras.project_torch``: orthographic, uv in grid_sample coordinates, normalized depth),
sample the 2-D inputs I_i = [S_i, D_i] bilinearly at its projection and append its own depth
z(X) = 0.5 - dot(X, back). This builds X_i (B, 3, N, N, N) in (C, Z, Y, X) layout; two 3D
convolutions map it to the geometry-aligned tensor V_i (B, C, N, N, N) (paper: C = 16).

Channel order of X: [S, D, z] (variant ``ours``), [S, z] (``no-dp``), then any extra volume
channels (``in_extra``; e.g. a voxelized point cloud, given as a (B, k, N, N, N) volume).

Out-of-image projections (cube corners lie outside the view's [-0.5, 0.5]^2) read the
background: sketch 0, depth 1 (``cameras.BG_DEPTH``).
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from ..cameras import BG_DEPTH, grid_points, project_torch
from .common import channels_last


class Lifting(nn.Module):
    """Lifting encoder: [S, D] images + view -> X (B, 2|3 (+extra), N, N, N) -> V (B, C, N, N, N).

    Args:
        grid: N, the volume resolution.
        out_channels: C of V.
        use_depth: whether D is an input (False for the ``no-dp`` ablation: X = [S, z]).
        in_extra: extra volume channels appended to X (default 0).
        padding_mode: padding of the 3D convs ('zeros' or 'replicate').
        use_channels_last: run the convs in channels_last_3d.
    """

    def __init__(
        self,
        grid: int = 64,
        out_channels: int = 16,
        use_depth: bool = True,
        in_extra: int = 0,
        padding_mode: str = "zeros",
        use_channels_last: bool = True,
    ):
        super().__init__()
        self.grid = grid
        self.use_depth = use_depth
        self.in_extra = in_extra
        self.use_channels_last = use_channels_last
        self.in_channels = (3 if use_depth else 2) + in_extra
        pts = torch.from_numpy(grid_points(grid)).reshape(-1, 3)  # (N^3, 3), (k, j, i) order
        self.register_buffer("points", pts, persistent=False)
        self.conv_0 = nn.Conv3d(self.in_channels, out_channels, 3, padding=1, padding_mode=padding_mode)
        self.conv_1 = nn.Conv3d(out_channels, out_channels, 3, padding=1, padding_mode=padding_mode)
        self.bn = nn.BatchNorm3d(out_channels)

    def sample(
        self,
        sketch: torch.Tensor,
        depth: torch.Tensor | None,
        frames: torch.Tensor,
        extra: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Build X (B, in_channels, N, N, N) (no learned parts).

        sketch (B, 1, H, W); depth (B, 1, H, W) or None (``no-dp``); frames (B, 3, 3) from
        ``cameras.frames_tensor``; extra (B, in_extra, N, N, N) or None.
        """
        B = sketch.shape[0]
        if sketch.ndim != 4 or sketch.shape[1] != 1:
            raise ValueError(f"sketch must be (B, 1, H, W), got {tuple(sketch.shape)}")
        if frames.shape != (B, 3, 3):
            raise ValueError(f"frames must be (B, 3, 3) with B = {B}, got {tuple(frames.shape)}")
        n = self.grid
        pts = self.points.to(device=sketch.device)
        uv, z = project_torch(pts, frames.to(device=pts.device, dtype=pts.dtype))  # (B, M, 2), (B, M)
        g = uv.view(B, 1, -1, 2).to(sketch.dtype)
        chans = [F.grid_sample(sketch, g, mode="bilinear", padding_mode="zeros", align_corners=False)]
        if self.use_depth:
            if depth is None or depth.shape != sketch.shape:
                raise ValueError("depth (B, 1, H, W) shaped like the sketch is required")
            # sample (BG - D) with zero padding so that outside the image reads the background
            inv = F.grid_sample(
                BG_DEPTH - depth.to(sketch.dtype),
                g,
                mode="bilinear",
                padding_mode="zeros",
                align_corners=False,
            )
            chans.append(BG_DEPTH - inv)
        elif depth is not None:
            raise ValueError("this lifting encoder (no-dp) takes no depth")
        chans.append(z.view(B, 1, 1, -1).to(sketch.dtype))
        x = torch.cat(chans, 1).view(B, -1, n, n, n)
        if self.in_extra:
            if extra is None or extra.shape != (B, self.in_extra, n, n, n):
                raise ValueError(f"extra must be (B, {self.in_extra}, {n}, {n}, {n})")
            x = torch.cat([x, extra.to(x.dtype)], 1)
        elif extra is not None:
            raise ValueError("this lifting encoder has in_extra = 0")
        return x

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """X (B, in_channels, N, N, N) -> V (B, C, N, N, N): conv-ReLU-conv-ReLU-BN."""
        x = channels_last(x, self.use_channels_last)
        x = F.relu(self.conv_0(x))
        x = F.relu(self.conv_1(x))
        return self.bn(x)

    def forward(
        self,
        sketch: torch.Tensor,
        depth: torch.Tensor | None,
        frames: torch.Tensor,
        extra: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """[S, D] + frames -> V (B, C, N, N, N)."""
        return self.encode(self.sample(sketch, depth, frames, extra))
