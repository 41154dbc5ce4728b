"""The networks of GA-Sketching (one implementation for training, evaluation and the app).

    from model.nets import NetConfig, build_model, autocast_context
    net = build_model(NetConfig(variant="ours"))       # GASketch (or PIFuNet for "pifu")
    with torch.no_grad(), net.autocast():
        D = net.depth(S, [View(30, 15)])               # t; later views: ref_depth=d_i (t*)
        A = net.lift(S, D, [View(30, 15)])             # A_0 = V_0
        A = net.aggregate(A, net.lift(S1, D1, v1), n_prev=1)
        feats = net.encode(A)
        logits = net.decode(feats, points)             # (B, M); inside where logit > 0

Modules: ``sketch2depth`` (U-Net t / t*, PatchGAN), ``lifting``, ``aggregation``, ``ifnet``,
``baselines`` (avg, updater, PIFu, visual hull), ``pipeline`` (GASketch), ``config``
(NetConfig), ``common`` (cameras batch, bf16 autocast, samplers), ``bench`` (timings).
"""

from __future__ import annotations

import torch.nn as nn

from .aggregation import Aggregator
from .baselines import MeanAggregator, PIFuNet, ResidualUpdater, silhouette, visual_hull, visual_hull_points
from .common import (
    CameraBatch,
    as_cameras,
    autocast_context,
    bf16_available,
    channels_last,
    cpu_bf16_supported,
)
from .config import VARIANTS, NetConfig, tiny_config
from .ifnet import IFNet, IFNetEncoder, PointDecoder
from .lifting import Lifting
from .pipeline import GASketch, transfer_weights
from .sketch2depth import PatchDiscriminator, Sketch2Depth


def build_model(cfg: NetConfig | dict) -> GASketch | PIFuNet:
    """The network for ``cfg.variant``: ``GASketch`` for ours / no-dp / avg / updater, ``PIFuNet``
    for pifu."""
    if isinstance(cfg, dict):
        cfg = NetConfig.from_dict(cfg)
    if cfg.variant == "pifu":
        return PIFuNet(cfg.pifu_in_channels, cfg.pifu_channels, cfg.pifu_stacks, cfg.pifu_mlp)
    return GASketch(cfg)


def count_parameters(module: nn.Module | None) -> int:
    return 0 if module is None else sum(p.numel() for p in module.parameters())


def size_mb(module: nn.Module | None, bytes_per_value: int = 4) -> float:
    """Size of a module's state (parameters + buffers) in MB (1e6 bytes)."""
    if module is None:
        return 0.0
    n = sum(t.numel() for t in module.state_dict().values() if t.is_floating_point())
    return n * bytes_per_value / 1e6


def freeze(module: nn.Module | None) -> None:
    """Freeze a sub-network for a later training stage: no gradients and eval mode (BatchNorm
    uses its running statistics). Call again after every ``model.train()``, which would put it
    back into training mode."""
    if module is None:
        return
    module.eval()
    for p in module.parameters():
        p.requires_grad_(False)


__all__ = [
    "VARIANTS",
    "NetConfig",
    "tiny_config",
    "build_model",
    "GASketch",
    "transfer_weights",
    "Sketch2Depth",
    "PatchDiscriminator",
    "Lifting",
    "Aggregator",
    "MeanAggregator",
    "ResidualUpdater",
    "IFNet",
    "IFNetEncoder",
    "PointDecoder",
    "PIFuNet",
    "silhouette",
    "visual_hull",
    "visual_hull_points",
    "CameraBatch",
    "as_cameras",
    "autocast_context",
    "bf16_available",
    "cpu_bf16_supported",
    "channels_last",
    "count_parameters",
    "size_mb",
    "freeze",
]
