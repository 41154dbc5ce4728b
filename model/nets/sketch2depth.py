"""View-aware Sketch2Depth translator (paper Sec. 4.1): a pix2pix-style U-Net on 256^2 images.

One class makes both models of Eq. 1:

* ``t(S, theta)``: ``Sketch2Depth(in_channels=1)``, input the sketch;
* ``t*(S, d, theta)``: ``Sketch2Depth(in_channels=2)``, input the sketch and the reference depth
  ``d`` rendered from the current shape (background 1.0).

Architecture: 8 stride-2 4x4 convolutions take 256^2 to a 1x1 bottleneck (pix2pix ``unet_256``:
LeakyReLU 0.2 / BatchNorm down, ReLU / BatchNorm transposed-conv up, skip connections). The
4-d view vector (sin az, cos az, sin el, cos el) goes through a linear layer to ``view_embed``
channels that are concatenated to the bottleneck, which makes the prediction view-aware.

Output: two heads from the last layer — a depth ``d in (0, 1)`` (sigmoid) and a foreground
probability ``m`` (sigmoid). The depth map is ``D = 1 - m * (1 - d)``, i.e. ``d`` on the shape
and the background sentinel 1.0 (``cameras.BG_DEPTH``) where ``m -> 0``. ``hard=True`` snaps ``m``
to {0, 1} at 0.5 (exact background 1.0), which is how every caller runs it at inference.

Training (``train.s2d_losses``) supervises the two heads separately: ``d`` with the L1 and normal
losses on the ground-truth foreground only, ``m`` with BCE + soft Dice against the silhouette.
(The v1/v2 bundles' training put the L1 loss on the soft composite ``D``; the net then learned ``m`` ~ 0.4 on the shape
and a ``d`` that made up for it, so the hard mask at 0.5 was empty and every lifting saw a
background-only depth map. Measured on the v2 bundles: hard-mask IoU 0.000 on airplane views.)

Also here: ``PatchDiscriminator``, pix2pix's 70x70 PatchGAN, for the adversarial part of the
pix2pix-style training (optional; it is never shipped).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ..cameras import BG_DEPTH


def _channels(ngf: int, max_channels: int, n_down: int = 8) -> list[int]:
    """Output channels of the 8 down-convolutions: ngf, 2ngf, 4ngf, 8ngf, 8ngf, ... capped."""
    return [min(ngf * 2 ** min(k, 3), max_channels) for k in range(n_down)]


def _init_pix2pix(module: nn.Module, gain: float = 0.02) -> None:
    """pix2pix initialisation: conv weights N(0, 0.02), BN weights N(1, 0.02), biases 0. (The
    view embedding keeps PyTorch's default init, so that the 4-d view code starts at a scale
    comparable to the bottleneck's activations.)"""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.normal_(m.weight, 0.0, gain)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.normal_(m.weight, 1.0, gain)
            nn.init.zeros_(m.bias)


class Sketch2Depth(nn.Module):
    """pix2pix U-Net (8 downsamplings, 256^2 -> 1x1) with the view vector at the bottleneck.

    Args:
        in_channels: 1 for ``t`` (sketch), 2 for ``t*`` (sketch + reference depth).
        ngf: filters of the first layer.
        max_channels: cap on the channels of the deep layers (pix2pix: ``8 * ngf``).
        view_embed: channels of the view embedding concatenated at the bottleneck.
        n_down: number of stride-2 levels (8 for 256^2 inputs; the input side must be 2**n_down).
    """

    def __init__(
        self,
        in_channels: int = 1,
        ngf: int = 16,
        max_channels: int | None = None,
        view_embed: int = 32,
        n_down: int = 8,
    ):
        super().__init__()
        if in_channels not in (1, 2):
            raise ValueError("in_channels must be 1 (sketch) or 2 (sketch + reference depth)")
        self.in_channels = in_channels
        self.n_down = n_down
        ch = _channels(ngf, max_channels or 8 * ngf, n_down)
        self.view = nn.Linear(4, view_embed)
        downs = []
        for k in range(n_down):
            cin = in_channels if k == 0 else ch[k - 1]
            conv = nn.Conv2d(cin, ch[k], 4, 2, 1, bias=(k == 0 or k == n_down - 1))
            if k == 0:
                downs.append(conv)
            elif k == n_down - 1:  # innermost: no norm (a 1x1 map)
                downs.append(nn.Sequential(nn.LeakyReLU(0.2), conv))
            else:
                downs.append(nn.Sequential(nn.LeakyReLU(0.2), conv, nn.BatchNorm2d(ch[k])))
        self.downs = nn.ModuleList(downs)
        ups = []
        for k in range(n_down):  # ups[k] undoes downs[k]
            cin = ch[k] + view_embed if k == n_down - 1 else 2 * ch[k]
            if k == 0:
                ups.append(nn.Sequential(nn.ReLU(), nn.ConvTranspose2d(cin, 2, 4, 2, 1)))
            else:
                ups.append(
                    nn.Sequential(
                        nn.ReLU(),
                        nn.ConvTranspose2d(cin, ch[k - 1], 4, 2, 1, bias=False),
                        nn.BatchNorm2d(ch[k - 1]),
                    )
                )
        self.ups = nn.ModuleList(ups)
        _init_pix2pix(self)

    def forward(
        self,
        sketch: torch.Tensor,
        view_vec: torch.Tensor,
        ref_depth: torch.Tensor | None = None,
        hard: bool = False,
        return_mask: bool = False,
        return_raw: bool = False,
    ):
        """sketch (B, 1, H, W) stroke 1 on 0; view_vec (B, 4); ref_depth (B, 1, H, W) in [0, 1]
        (required iff in_channels == 2) -> depth (B, 1, H, W) in [0, 1], background -> 1.

        With ``return_mask`` also returns the foreground probability m (B, 1, H, W) (for a
        silhouette loss). ``hard`` snaps m at 0.5 (inference). ``return_raw`` returns
        ``(depth, m, d)`` with the raw depth head ``d`` (B, 1, H, W) in (0, 1) (training).
        """
        side = 2**self.n_down
        if sketch.ndim != 4 or sketch.shape[1] != 1 or sketch.shape[-2:] != (side, side):
            raise ValueError(f"sketch must be (B, 1, {side}, {side}), got {tuple(sketch.shape)}")
        if view_vec.shape != (sketch.shape[0], 4):
            raise ValueError(f"view_vec must be (B, 4), got {tuple(view_vec.shape)}")
        x = sketch
        if self.in_channels == 2:
            if ref_depth is None or ref_depth.shape != sketch.shape:
                raise ValueError("t* needs ref_depth shaped like the sketch (B, 1, H, W)")
            x = torch.cat([sketch, ref_depth], 1)
        elif ref_depth is not None:
            raise ValueError("this Sketch2Depth (t) takes no reference depth")
        x = 2.0 * x - 1.0  # [0, 1] -> [-1, 1]
        skips = []
        for down in self.downs:
            x = down(x)
            skips.append(x)
        emb = self.view(view_vec.to(x.dtype)).view(x.shape[0], -1, 1, 1).expand(-1, -1, *x.shape[-2:])
        y = torch.cat([x, emb.to(x.dtype)], 1)
        for k in range(self.n_down - 1, -1, -1):
            y = self.ups[k](y)
            if k > 0:
                y = torch.cat([skips[k - 1], y], 1)
        y = y.float()
        d = torch.sigmoid(y[:, 0:1])
        m = torch.sigmoid(y[:, 1:2])
        if hard:
            m = (m > 0.5).to(m.dtype)
        depth = BG_DEPTH - m * (BG_DEPTH - d)
        if return_raw:
            return depth, m, d
        return (depth, m) if return_mask else depth


class PatchDiscriminator(nn.Module):
    """pix2pix's PatchGAN (70x70 receptive field with n_layers=3) for conditional adversarial
    training of Sketch2Depth: input cat(condition, depth) (B, in_channels, H, W) -> (B, 1, h, w)
    real/fake logits. Optional: the paper trains "similarly to pix2pix"."""

    def __init__(self, in_channels: int = 2, ndf: int = 32, n_layers: int = 3):
        super().__init__()
        layers = [nn.Conv2d(in_channels, ndf, 4, 2, 1), nn.LeakyReLU(0.2)]
        mult = 1
        for n in range(1, n_layers + 1):
            prev, mult = mult, min(2**n, 8)
            stride = 2 if n < n_layers else 1
            layers += [
                nn.Conv2d(ndf * prev, ndf * mult, 4, stride, 1, bias=False),
                nn.BatchNorm2d(ndf * mult),
                nn.LeakyReLU(0.2),
            ]
        layers += [nn.Conv2d(ndf * mult, 1, 4, 1, 1)]
        self.net = nn.Sequential(*layers)
        _init_pix2pix(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(2.0 * x - 1.0)
