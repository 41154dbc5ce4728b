"""Shared pieces of the networks: camera batches, precision (bf16 autocast), memory format and
the trilinear feature sampler used by the point decoder.

Nothing here names a device: every function takes a ``device`` or uses its tensors' device.
"""

from __future__ import annotations

import contextlib
import functools
import logging
from dataclasses import dataclass
from typing import Sequence, Union

import torch
import torch.nn.functional as F

from ..cameras import View, frames_tensor, view_vectors

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------
# Cameras
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraBatch:
    """The camera inputs of a batch of B views, both built by ``model.cameras``.

    frames:  (B, 3, 3) float camera frames (rows right, up, back), ``cameras.frames_tensor``.
    vectors: (B, 4) float view vectors (sin az, cos az, sin el, cos el), ``cameras.view_vectors``.
    """

    frames: torch.Tensor
    vectors: torch.Tensor

    @classmethod
    def from_views(cls, views: Sequence[View], device=None) -> CameraBatch:
        return cls(
            frames_tensor(views, dtype=torch.float32, device=device), view_vectors(views, device=device)
        )

    def to(self, device) -> CameraBatch:
        return CameraBatch(self.frames.to(device), self.vectors.to(device))

    def __len__(self) -> int:
        return self.frames.shape[0]

    def __post_init__(self):
        if self.frames.ndim != 3 or self.frames.shape[1:] != (3, 3):
            raise ValueError(f"frames must be (B, 3, 3), got {tuple(self.frames.shape)}")
        if self.vectors.shape != (self.frames.shape[0], 4):
            raise ValueError(
                f"vectors must be (B, 4) with B = {self.frames.shape[0]}, got {tuple(self.vectors.shape)}"
            )


Cameras = Union[CameraBatch, Sequence[View], View]


def as_cameras(views: Cameras, device=None) -> CameraBatch:
    """A ``CameraBatch`` from a CameraBatch, one View or a list of Views, on ``device``."""
    if isinstance(views, CameraBatch):
        return views if device is None else views.to(device)
    if isinstance(views, View):
        views = [views]
    return CameraBatch.from_views(list(views), device=device)


# --------------------------------------------------------------------------------------------
# Precision and memory format
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def cpu_bf16_supported() -> bool:
    """True when this CPU runs bf16 matmuls/convolutions natively (AMX or AVX512-BF16).

    Checked through oneDNN (``torch.ops.mkldnn._is_mkldnn_bf16_supported``) and the CPU flags in
    /proc/cpuinfo (``amx_bf16``, ``avx512_bf16``); ``torch.backends.cpu.get_cpu_capability()``
    reports "AMX..." on some builds as well. Without native support bf16 autocast is emulated and
    slower than fp32, so it is not used.
    """
    flags = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    flags = line
                    break
    except OSError:
        pass
    has_flag = any(w in flags.split() for w in ("amx_bf16", "avx512_bf16"))
    try:
        cap = torch.backends.cpu.get_cpu_capability().upper()
    except Exception:  # pragma: no cover - very old torch
        cap = ""
    try:
        mkldnn_ok = bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except Exception:  # pragma: no cover
        mkldnn_ok = False
    return ("AMX" in cap or has_flag) and (mkldnn_ok or "AMX" in cap)


def bf16_available(device) -> bool:
    """Whether bf16 autocast pays off on ``device`` (a torch.device or its string)."""
    device = torch.device(device)
    if device.type == "cpu":
        return cpu_bf16_supported()
    if device.type == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    return False


def autocast_context(device, enabled: bool = True):
    """``torch.autocast(<device type>, dtype=torch.bfloat16)`` when ``enabled`` and the device
    runs bf16 natively (CPU: AMX / AVX512-BF16; CUDA: bf16-capable GPU), else a null context.

    Use it around inference (and, if wanted, training forward passes); results that the engine
    keeps (A, depths) are returned as float32 by ``GASketch`` regardless.
    """
    device = torch.device(device)
    if enabled and bf16_available(device):
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


def channels_last(x: torch.Tensor, enabled: bool = True) -> torch.Tensor:
    """A 5-D tensor in ``torch.channels_last_3d`` memory format (4-D: ``channels_last``)."""
    if not enabled:
        return x
    if x.ndim == 5:
        return x.contiguous(memory_format=torch.channels_last_3d)
    if x.ndim == 4:
        return x.contiguous(memory_format=torch.channels_last)
    return x


def conv3d_channels_last(module: torch.nn.Module) -> torch.nn.Module:
    """Put the weights of every Conv3d / ConvTranspose3d of ``module`` in channels_last_3d (in
    place; ``Module.to(memory_format=...)`` refuses modules that also hold non-5-D tensors)."""
    for m in module.modules():
        if isinstance(m, (torch.nn.Conv3d, torch.nn.ConvTranspose3d)):
            m.weight.data = m.weight.data.contiguous(memory_format=torch.channels_last_3d)
    return module


# --------------------------------------------------------------------------------------------
# Trilinear sampling of feature grids at query points
# --------------------------------------------------------------------------------------------


def _check_points(points: torch.Tensor) -> None:
    if points.ndim != 3 or points.shape[-1] != 3:
        raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")


def sample_grid_sample(grid: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear features of ``grid`` (B, C, D, H, W) — a (C, Z, Y, X) volume over [-0.5, 0.5]^3 —
    at ``points`` (B, N, 3) object-space (x, y, z) -> (B, N, C). ``grid_sample`` with ``2 * p``,
    align_corners=False, border padding."""
    _check_points(points)
    B, N = points.shape[:2]
    g = (2.0 * points).to(grid.dtype).view(B, 1, 1, N, 3)
    out = F.grid_sample(grid, g, mode="bilinear", padding_mode="border", align_corners=False)
    return out.view(B, grid.shape[1], N).transpose(1, 2)


def trilinear_corners(points: torch.Tensor, size: tuple[int, int, int]) -> tuple[torch.Tensor, torch.Tensor]:
    """Corner indices and weights of trilinear interpolation on a (D, H, W) = ``size`` grid over
    [-0.5, 0.5]^3 (align_corners=False, border clamp, like ``grid_sample``).

    points (B, N, 3) object-space (x, y, z) -> (idx (B, N, 8) int64 flat ``(z * H + y) * W + x``,
    weights (B, N, 8) in the points' dtype, summing to 1)."""
    D, H, W = size
    s = torch.tensor([W, H, D], dtype=points.dtype, device=points.device)
    idx = ((points + 0.5) * s - 0.5).clamp(min=0)  # index = (p + 0.5) * size - 0.5
    idx = torch.minimum(idx, s - 1)
    i0 = idx.floor()
    frac = idx - i0
    i0 = i0.long()
    i1 = torch.minimum(i0 + 1, (s - 1).long())
    (x0, y0, z0), (x1, y1, z1) = i0.unbind(-1), i1.unbind(-1)
    fx, fy, fz = frac.unbind(-1)
    ids, ws = [], []
    for zi, wz in ((z0, 1 - fz), (z1, fz)):
        for yi, wy in ((y0, 1 - fy), (y1, fy)):
            for xi, wx in ((x0, 1 - fx), (x1, fx)):
                ids.append((zi * H + yi) * W + xi)
                ws.append(wz * wy * wx)
    return torch.stack(ids, -1), torch.stack(ws, -1)


def sample_gather(grid: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Same result as ``sample_grid_sample`` (to rounding), computed as a weighted gather of the
    8 corner rows of a channels-last view of ``grid`` with ``F.embedding_bag`` (mode 'sum',
    per-sample weights): each corner is one contiguous C-vector, which on CPU is 5-20x faster than
    ``grid_sample``'s per-channel strided reads. Differentiable in ``grid`` (not in ``points``).
    Output dtype is the grid's (bf16 grids give bf16 features)."""
    _check_points(points)
    B, C, D, H, W = grid.shape
    N = points.shape[1]
    table = grid.permute(0, 2, 3, 4, 1).reshape(B * D * H * W, C)  # free view for channels_last_3d
    idx, w = trilinear_corners(points.detach().float(), (D, H, W))
    if B > 1:
        idx = idx + (torch.arange(B, device=idx.device) * (D * H * W)).view(B, 1, 1)
    out = F.embedding_bag(
        idx.view(B * N, 8), table, per_sample_weights=w.view(B * N, 8).to(table.dtype), mode="sum"
    )
    return out.view(B, N, C)


SAMPLERS = {"grid_sample": sample_grid_sample, "gather": sample_gather}
