"""``NetConfig``: the typed, frozen configuration of every network, stored with each checkpoint."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any

log = logging.getLogger(__name__)

VARIANTS = ("ours", "no-dp", "avg", "updater", "pifu")
LATER_DEPTH = ("reference", "sketch", "silhouette")
"""``NetConfig.later_depth`` / ``Session.later_depth``: t* with the rendered reference (the
paper), t alone, t's silhouette with t*'s depths."""
"""Model variants: ``ours`` (the paper), ``no-dp`` (lifting without the Sketch2Depth prior: X is
[S, z]), ``avg`` (A_i = mean of V_0..V_i instead of agg), ``updater`` (a Delanoy et al. 2018
style residual updater in feature space instead of agg), ``pifu`` (PIFu pixel-aligned implicit
function baseline; a different class, ``baselines.PIFuNet``)."""


@dataclass(frozen=True)
class NetConfig:
    """Architecture and run-time options of the GA-Sketching networks (and baselines)."""

    variant: str = "ours"
    """One of ``VARIANTS``."""

    grid: int = 64
    """Resolution N of the lifted feature volume (N^3 cell centres over [-0.5, 0.5]^3). The paper
    uses 64; it must be divisible by 8 (the IF-Net encoder pools three times). Tests use 16."""

    feat_channels: int = 16
    """C, the channels of the lifted tensors V_i and the aggregated tensor A_i (paper: 16)."""

    ngf: int = 16
    """Width of the Sketch2Depth U-Net (filters of its first layer; pix2pix default 64). 16 gives
    3.4 M parameters per U-Net (13.6 MB fp32), 32 gives 13.6 M (54 MB)."""

    s2d_max_channels: int = 128
    """Cap on the U-Net's channels at its deep layers (pix2pix: 8 * ngf). Lowering it shrinks the
    weights a lot (the 1x1..8x8 layers hold most of them) at little compute cost."""

    view_embed: int = 32
    """Channels of the learned embedding of the 4-d view vector, concatenated at the U-Net's 1x1
    bottleneck (the "camera parameter at the bottom-most of the network")."""

    ifnet_channels: tuple[int, ...] = (32, 64, 128, 128)
    """Channels of the IF-Net feature grids F0..F3 at N, N/2, N/4, N/8 (paper: 32/64/128/128)."""

    decoder_hidden: int = 256
    """Width of the point decoder MLP ((sum ifnet_channels + 3) -> h -> h -> h -> 1)."""

    lift_extra_channels: int = 0
    """Extra input channels of the lifting encoder's volume X (e.g. 1 for a voxelized point
    cloud); passed to ``lift(..., extra=(B, k, N, N, N))``."""

    conv_padding: str = "zeros"
    """Padding mode of the 3D convolutions: ``zeros`` (fast, fused into oneDNN) or ``replicate``
    (the official code's choice; an extra copy per conv). Shapes never touch the cube's border."""

    agg_residual: bool = False
    """``ours``: A_i = A_{i-1} + agg(cat(A_{i-1}, V_i)) with the last block's BatchNorm scale
    starting at zero, so an untrained agg returns A_{i-1} (the 1-view result) instead of noise.
    A deviation from the paper (A_i = agg(...)) for this CPU's short training: with a few hundred
    agg steps the plain module had not yet learnt to carry A_{i-1} through, and IoU fell with
    every view. False (the paper's form) for bundles that predate the option."""

    updater_width: int = 32
    """Base width of the ``updater`` variant's 3D U-Net."""

    pifu_in_channels: int = 1
    """Image channels the PIFu baseline sees: 1 (sketch, as in the paper's comparison) or 2
    (sketch + depth)."""

    pifu_channels: int = 64
    """Feature channels of the PIFu baseline's hourglass image encoder."""

    pifu_stacks: int = 2
    """Number of stacked hourglasses in the PIFu baseline."""

    pifu_mlp: tuple[int, ...] = (512, 256, 128)
    """Hidden widths of PIFu's point MLP; per-view features are averaged after the first
    ``len(pifu_mlp) // 2 + 1`` layers (PIFu's mid-network multi-view pooling)."""

    sampler: str = "gather"
    """How the decoder samples feature grids: ``gather`` (corner-row gather, channels-last;
    faster on CPU) or ``grid_sample`` (torch's). Same result to rounding."""

    bf16: bool = True
    """Use bf16 autocast for inference where the device supports it natively (AMX / AVX512-BF16
    CPUs); see ``autocast_context``. A run-time option: weights stay float32."""

    channels_last: bool = True
    """Run the 3D convolutions in ``channels_last_3d`` memory format (faster with oneDNN)."""

    later_depth: str = "reference"
    """How Sketch2Depth reads the sketches after the first view, in the agg stage's training and,
    by default, in a ``Session`` with these weights (``LATER_DEPTH``): ``reference``, t*(S, d)
    with d rendered from the current shape (the paper's Eq. 2); ``sketch``, t(S) for every view;
    ``silhouette``, t's hard silhouette filled with t*'s depths (``GASketch.depth_in_silhouette``)."""

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        if self.grid % 8 or self.grid < 8:
            raise ValueError(f"grid must be a positive multiple of 8, got {self.grid}")
        if len(self.ifnet_channels) != 4:
            raise ValueError("ifnet_channels needs 4 entries (F0..F3)")
        if self.conv_padding not in ("zeros", "replicate"):
            raise ValueError(f"conv_padding must be 'zeros' or 'replicate', got {self.conv_padding!r}")
        if self.sampler not in ("gather", "grid_sample"):
            raise ValueError(f"sampler must be 'gather' or 'grid_sample', got {self.sampler!r}")
        if self.pifu_in_channels not in (1, 2):
            raise ValueError("pifu_in_channels must be 1 or 2")
        if self.later_depth not in LATER_DEPTH:
            raise ValueError(f"later_depth must be one of {', '.join(LATER_DEPTH)}, got {self.later_depth!r}")

    @property
    def uses_depth(self) -> bool:
        """Whether the variant predicts depth with Sketch2Depth and lifts [S, D, z]."""
        return self.variant not in ("no-dp",)

    def replace(self, **changes) -> NetConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-python dict (JSON / checkpoint safe)."""
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NetConfig:
        """Inverse of ``to_dict``. Unknown keys (from a newer version) are ignored with a warning;
        missing keys take their defaults."""
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(names))
        if unknown:
            log.warning("NetConfig.from_dict: ignoring unknown keys %s", unknown)
        kw = {}
        for k, v in d.items():
            if k in names:
                kw[k] = tuple(v) if isinstance(v, list) else v
        return cls(**kw)


def tiny_config(**changes) -> NetConfig:
    """A small configuration for fast tests (16^3 grid, ngf 8, narrow IF-Net)."""
    base = NetConfig(
        grid=16,
        ngf=8,
        s2d_max_channels=32,
        view_embed=8,
        ifnet_channels=(8, 16, 16, 16),
        decoder_hidden=32,
        updater_width=8,
        pifu_channels=16,
        pifu_stacks=1,
        pifu_mlp=(32, 16, 8),
        bf16=False,
        channels_last=False,
    )
    return base.replace(**changes)
