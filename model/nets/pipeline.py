"""``GASketch``: the one bundle of networks used by training, evaluation and the app.

    D_i = t(S_i, theta_i)             (i = 0)        ``depth(sketch, views)``
    D_i = t*(S_i, d_i, theta_i)       (i >= 1)       ``depth(sketch, views, ref_depth=d_i)``
    V_i = lifting([S_i, D_i], theta_i)               ``lift(sketch, depth, views)``
    A_0 = V_0;  A_i = agg(A_{i-1}, V_i)              ``aggregate(A, V, n_prev=i)``
    F   = IF-Net encoder(A)                          ``encode(A)``
    logits(p) = decoder(F, p)                        ``decode(F, points)``

Tensors the engine keeps between steps (D, V, A) are returned as float32 even under bf16
autocast; feature grids from ``encode`` stay in the compute dtype (bf16 under autocast).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn as nn

from .aggregation import Aggregator
from .baselines import MeanAggregator, ResidualUpdater
from .common import Cameras, as_cameras, autocast_context, conv3d_channels_last
from .config import NetConfig
from .ifnet import IFNet
from .lifting import Lifting
from .sketch2depth import Sketch2Depth


class GASketch(nn.Module):
    """Sketch2Depth t / t*, lifting encoder, aggregation and IF-Net for one category.

    Submodules: ``s2d_first`` (t, 1 input channel), ``s2d_ref`` (t*, sketch + reference depth),
    ``lifting``, ``agg``, ``ifnet``. For the ``no-dp`` variant both Sketch2Depth models are None;
    for ``avg`` ``agg`` is a parameter-free running mean; for ``updater`` a residual 3D U-Net.
    """

    def __init__(self, cfg: NetConfig | None = None):
        super().__init__()
        cfg = NetConfig() if cfg is None else cfg
        if cfg.variant == "pifu":
            raise ValueError("variant 'pifu' is baselines.PIFuNet; use model.nets.build_model(cfg)")
        self.cfg = cfg
        cl = cfg.channels_last
        if cfg.uses_depth:
            self.s2d_first = Sketch2Depth(1, cfg.ngf, cfg.s2d_max_channels, cfg.view_embed)
            self.s2d_ref = Sketch2Depth(2, cfg.ngf, cfg.s2d_max_channels, cfg.view_embed)
        else:
            self.s2d_first = None
            self.s2d_ref = None
        self.lifting = Lifting(
            cfg.grid, cfg.feat_channels, cfg.uses_depth, cfg.lift_extra_channels, cfg.conv_padding, cl
        )
        if cfg.variant == "avg":
            self.agg = MeanAggregator()
        elif cfg.variant == "updater":
            self.agg = ResidualUpdater(cfg.feat_channels, cfg.updater_width, cfg.conv_padding, cl)
        else:
            self.agg = Aggregator(cfg.feat_channels, cfg.conv_padding, cl, residual=cfg.agg_residual)
        self.ifnet = IFNet(
            cfg.feat_channels, cfg.ifnet_channels, cfg.decoder_hidden, cfg.sampler, cfg.conv_padding, cl
        )
        if cl:
            conv3d_channels_last(self)

    @classmethod
    def from_config(cls, cfg: NetConfig | dict) -> GASketch:
        return cls(NetConfig.from_dict(cfg) if isinstance(cfg, dict) else cfg)

    # -- helpers ---------------------------------------------------------------------------------

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def autocast(self, device=None):
        """bf16 autocast on capable devices when ``cfg.bf16``; else a null context."""
        return autocast_context(device if device is not None else self.device, self.cfg.bf16)

    # -- the pipeline --------------------------------------------------------------------------

    def depth(
        self,
        sketch: torch.Tensor,
        views: Cameras,
        ref_depth: torch.Tensor | None = None,
        hard: bool = False,
        return_mask: bool = False,
    ):
        """Sketch2Depth: sketch (B, 1, 256, 256) -> depth (B, 1, 256, 256) float32 in [0, 1]
        (background 1). ``ref_depth`` None uses t (first view), else t* with the depth rendered
        from the current shape (background 1). ``hard`` snaps the foreground mask (inference)."""
        if self.s2d_first is None:
            raise RuntimeError(f"variant {self.cfg.variant!r} has no Sketch2Depth")
        cams = as_cameras(views, sketch.device)
        net = self.s2d_first if ref_depth is None else self.s2d_ref
        out = net(sketch, cams.vectors, ref_depth, hard=hard, return_mask=return_mask)
        return tuple(o.float() for o in out) if return_mask else out.float()

    def depth_in_silhouette(self, sketch: torch.Tensor, views: Cameras, ref_depth: torch.Tensor) -> torch.Tensor:
        """Inference on a later view: t's hard silhouette of the sketch, filled with t*'s depth
        head given the reference ``ref_depth`` (background 1 outside). t* alone follows the
        reference's silhouette, which misses the parts the current shape lacks
        (``scripts/ref_depth_check.py``); t's depths are the worse ones."""
        if self.s2d_first is None:
            raise RuntimeError(f"variant {self.cfg.variant!r} has no Sketch2Depth")
        cams = as_cameras(views, sketch.device)
        silhouette = self.s2d_first(sketch, cams.vectors, None, hard=True).float() < 1.0
        raw = self.s2d_ref(sketch, cams.vectors, ref_depth, return_raw=True)[2].float()
        return torch.where(silhouette, raw, torch.ones_like(raw))

    def lift(
        self,
        sketch: torch.Tensor,
        depth: torch.Tensor | None,
        views: Cameras,
        extra: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """[S, D] at ``views`` -> V (B, C, N, N, N) float32. ``depth`` None for ``no-dp``.

        ``extra`` (B, k, N, N, N): the extra volume channels, required when
        ``cfg.lift_extra_channels`` = k > 0 (a voxelized point cloud, ``pointcloud.voxelize``;
        zeros for no points), None otherwise."""
        cams = as_cameras(views, sketch.device)
        return self.lifting(sketch, depth, cams.frames, extra).float()

    def aggregate(self, a_prev: torch.Tensor, v: torch.Tensor, n_prev: int = 1) -> torch.Tensor:
        """A_i = agg(A_{i-1}, V_i) (B, C, N, N, N) float32. ``n_prev``: views already in A
        (used by the ``avg`` variant's running mean only)."""
        return self.agg(a_prev, v, n_prev).float()

    def encode(self, a: torch.Tensor) -> list[torch.Tensor]:
        """A (B, C, N, N, N) -> IF-Net feature grids [F0..F3]."""
        return self.ifnet.encode(a)

    def decode(self, feats: Sequence[torch.Tensor], points: torch.Tensor) -> torch.Tensor:
        """points (B, M, 3) in [-0.5, 0.5]^3 -> occupancy logits (B, M) float32."""
        return self.ifnet.decode(feats, points)

    def encode_views(
        self,
        sketches: Sequence[torch.Tensor],
        views: Sequence[Cameras],
        depths: Sequence[torch.Tensor | None] | None = None,
        ref_depths: Sequence[torch.Tensor | None] | None = None,
        extras: Sequence[torch.Tensor | None] | None = None,
    ) -> torch.Tensor:
        """A from V views (no masks): sketches[i] (B, 1, H, W), views[i] Cameras (batch B).

        depths[i]: use this depth instead of Sketch2Depth (e.g. ground truth, or predictions
        precomputed by a frozen translator). Otherwise D_0 = t(S_0) and, for i >= 1,
        D_i = t*(S_i, ref_depths[i]) when ref_depths[i] is given, else t(S_i).
        extras: the extra lifting volume (B, k, N, N, N) of every view (``lift_extra_channels`` = k
        > 0) -- one tensor for all views (a point cloud conditions every lifting call) or one per
        view.
        """
        n = len(sketches)
        if len(views) != n:
            raise ValueError("one view per sketch")
        a = None
        for i in range(n):
            d = None
            if self.cfg.uses_depth:
                d = depths[i] if depths is not None and depths[i] is not None else None
                if d is None:
                    ref = ref_depths[i] if (ref_depths is not None and i > 0) else None
                    d = self.depth(sketches[i], views[i], ref)
            extra = extras if extras is None or torch.is_tensor(extras) else extras[i]
            v = self.lift(sketches[i], d, views[i], extra)
            a = v if a is None else self.aggregate(a, v, n_prev=i)
        return a

    def forward(
        self,
        sketches: Sequence[torch.Tensor],
        views: Sequence[Cameras],
        points: torch.Tensor,
        depths=None,
        ref_depths=None,
        extras=None,
    ) -> torch.Tensor:
        """Full pipeline for training: V views -> occupancy logits (B, M) at points (B, M, 3)."""
        return self.decode(
            self.encode(self.encode_views(sketches, views, depths, ref_depths, extras)), points
        )

    def parameter_groups(self) -> dict[str, nn.Module | None]:
        """The trainable parts by name (for freezing stages and for size reports)."""
        return {
            "s2d_first": self.s2d_first,
            "s2d_ref": self.s2d_ref,
            "lifting": self.lifting,
            "agg": self.agg,
            "ifnet": self.ifnet,
        }


GROWABLE = ("lifting.conv_0.weight",)
"""Tensors whose input channels may grow in ``transfer_weights`` (the lifting encoder's first
conv, when extra volume channels such as a point cloud are added)."""


def transfer_weights(model: nn.Module, state: dict, skip: tuple[str, ...] = ()) -> dict:
    """Initialise ``model`` from ``state``, the state dict of a model whose lifting encoder took
    fewer extra input channels (a sketch-only model -> a completion model with
    ``lift_extra_channels = 1``). Every tensor of the same name and shape is copied; in
    ``lifting.conv_0.weight`` (C_out, C_in, 3, 3, 3), whose C_in grew, the old input channels
    ([S, D, z]) are copied and the new ones set to zero, so the new model computes exactly what
    the old one did, whatever the extra volume holds. Missing, unexpected or otherwise mismatched
    tensors (another architecture) are a ``ValueError`` and change nothing. Tensors whose names
    start with one of ``skip`` (e.g. ``"agg."``: another aggregation module) are left as they are
    on both sides. Returns ``{"copied": number of tensors copied as they are, "grown": [names]}``."""
    own = {k: t for k, t in model.state_dict().items() if not k.startswith(skip)}
    state = {k: t for k, t in state.items() if not k.startswith(skip)}
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    grown, bad = [], []
    for k, t in own.items():
        s = state.get(k)
        if s is None or tuple(s.shape) == tuple(t.shape):
            continue
        if (k in GROWABLE and s.ndim == t.ndim and s.shape[0] == t.shape[0] and s.shape[2:] == t.shape[2:]
                and s.shape[1] < t.shape[1]):
            grown.append(k)
        else:
            bad.append(f"{k} {tuple(s.shape)} -> {tuple(t.shape)}")
    if missing or unexpected or bad:
        parts = [f"{label}: {', '.join(v[:6])}{' ...' if len(v) > 6 else ''}"
                 for label, v in (("missing", missing), ("unexpected", unexpected), ("mismatched", bad)) if v]
        raise ValueError("the source weights do not fit this network (only the lifting encoder's input "
                         "channels may grow); " + "; ".join(parts))
    with torch.no_grad():
        for k, t in own.items():
            s = state[k].to(device=t.device, dtype=t.dtype)
            if k in grown:
                t.zero_()
                t[:, : s.shape[1]].copy_(s)
            else:
                t.copy_(s)
    return {"copied": len(own) - len(grown), "grown": grown}
