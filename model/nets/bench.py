"""Short timing and precision benchmark of the networks: ``python -m model.nets.bench``.

Compares fp32 and bf16 autocast (and memory formats / samplers) in one run, since speeds on a
shared machine swing over minutes. Sections: ``unet``, ``encoder``, ``agg``, ``decoder``,
``accuracy`` (default: all). Prints one line per measurement.
"""

from __future__ import annotations

import argparse
import contextlib
import time

import numpy as np
import torch

from ..cameras import View, grid_points
from . import GASketch, NetConfig, Sketch2Depth, autocast_context, count_parameters, size_mb
from .common import CameraBatch


def _time(fn, reps: int = 3, warmup: int = 1) -> float:
    """Best (minimum) wall time of ``fn()`` in ms: the least disturbed by other load."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1000.0 * float(np.min(ts))


def _ctx(bf16: bool, device):
    return autocast_context(device, True) if bf16 else contextlib.nullcontext()


def _sphere_inputs(device, r: float = 0.3):
    """A filled-disc-outline sketch and its analytic depth at az=30, el=15 (a sphere looks the
    same from every view)."""
    n = 256
    c = (np.arange(n) + 0.5) / n - 0.5
    y, x = np.meshgrid(-c, c, indexing="ij")
    rr = np.sqrt(x**2 + y**2)
    sketch = (np.abs(rr - r) < 1.5 / n).astype(np.float32)
    depth = np.where(rr < r, 0.5 - np.sqrt(np.clip(r**2 - rr**2, 0, None)), 1.0).astype(np.float32)
    s = torch.from_numpy(sketch)[None, None].to(device)
    d = torch.from_numpy(depth)[None, None].to(device)
    return s, d, CameraBatch.from_views([View(30, 15)], device)


def bench_unet(device, reps):
    x = torch.zeros(1, 1, 256, 256, device=device)
    x[..., 60:200, 80:180] = 1.0
    vec = CameraBatch.from_views([View(30, 15)], device).vectors
    for ngf, cap in ((16, 128), (16, 96), (24, 96), (32, 128), (32, 256)):
        net = Sketch2Depth(1, ngf, cap).to(device).eval()
        row = [
            f"unet ngf={ngf} cap={cap}: {count_parameters(net) / 1e6:.2f} M params, "
            f"{size_mb(net):.1f} MB fp32"
        ]
        for bf16 in (False, True):
            for cl in (False, True):
                xi = x.contiguous(memory_format=torch.channels_last) if cl else x
                if cl:
                    net = net.to(memory_format=torch.channels_last)
                with torch.no_grad(), _ctx(bf16, device):
                    t = _time(lambda net=net, xi=xi: net(xi, vec), reps)
                row.append(f"{'bf16' if bf16 else 'fp32'}{'+CL' if cl else ''} {t:.1f} ms")
        print(" | ".join(row), flush=True)


def bench_encoder(device, reps):
    s, d, cams = _sphere_inputs(device)
    for pad, cl in (("zeros", False), ("zeros", True), ("replicate", True)):
        net = GASketch(NetConfig(conv_padding=pad, channels_last=cl)).to(device).eval()
        row = [f"lift+ifnet-encoder pad={pad} CL={cl}"]
        for bf16 in (False, True):
            with torch.no_grad(), _ctx(bf16, device):
                t_l = _time(lambda net=net: net.lift(s, d, cams), reps)
                v = net.lift(s, d, cams)
                t_e = _time(lambda net=net, v=v: net.encode(v), reps)
            row.append(f"{'bf16' if bf16 else 'fp32'} lift {t_l:.0f} + enc {t_e:.0f} = {t_l + t_e:.0f} ms")
        print(" | ".join(row), flush=True)


def bench_agg(device, reps):
    for variant in ("ours", "updater"):
        for cl in (False, True):
            net = GASketch(NetConfig(variant=variant, channels_last=cl)).to(device).eval()
            a = torch.randn(1, 16, 64, 64, 64, device=device)
            v = torch.randn(1, 16, 64, 64, 64, device=device)
            if cl:
                a = a.contiguous(memory_format=torch.channels_last_3d)
                v = v.contiguous(memory_format=torch.channels_last_3d)
            row = [f"aggregate variant={variant} CL={cl}"]
            for bf16 in (False, True):
                with torch.no_grad(), _ctx(bf16, device):
                    t = _time(lambda net=net, a=a, v=v: net.aggregate(a, v), reps)
                row.append(f"{'bf16' if bf16 else 'fp32'} {t:.0f} ms")
            print(" | ".join(row), flush=True)


def bench_decoder(device, reps, chunk=65536):
    s, d, cams = _sphere_inputs(device)
    pts = torch.rand(1, chunk, 3, device=device) - 0.5
    for sampler in ("grid_sample", "gather"):
        net = GASketch(NetConfig(sampler=sampler)).to(device).eval()
        row = [f"decoder sampler={sampler} ({chunk} pts/chunk)"]
        for bf16 in (False, True):
            with torch.no_grad(), _ctx(bf16, device):
                feats = net.encode(net.lift(s, d, cams))
                t = _time(lambda net=net, feats=feats: net.decode(feats, pts), reps)
                samp = net.ifnet.decoder.point_features
                t_s = _time(lambda samp=samp, feats=feats: samp(feats, pts), reps)
            row.append(
                f"{'bf16' if bf16 else 'fp32'} {chunk / t:.0f} k pts/s (sampling {t_s:.0f} of {t:.0f} ms)"
            )
        print(" | ".join(row), flush=True)
    # training-style step: forward + backward of decoder with 5000 points, batch 1
    for sampler in ("grid_sample", "gather"):
        net = GASketch(NetConfig(sampler=sampler)).to(device).train()
        p = torch.rand(1, 5000, 3, device=device) - 0.5
        row = [f"train step (lift+enc+dec fwd+bwd, 5000 pts, B=1) sampler={sampler}"]
        for bf16 in (False, True):

            def step(net=net, p=p, bf16=bf16):
                with _ctx(bf16, device):
                    logit = net.decode(net.encode(net.lift(s, d, cams)), p)
                logit.square().mean().backward()

            row.append(f"{'bf16' if bf16 else 'fp32'} {_time(step, 2):.0f} ms")
        print(" | ".join(row), flush=True)


def bench_accuracy(device, grid=64, fit_steps=150):
    """fp32 vs bf16 on (a) random weights and (b) random encoders + a decoder fitted to a sphere
    (so that the occupancy field has a real surface): occupancy probabilities and 0.5 masks on
    the grid^3 cell centres."""
    torch.manual_seed(0)
    s, d, cams = _sphere_inputs(device)
    net = GASketch(NetConfig()).to(device).eval()
    pts = torch.from_numpy(grid_points(grid).reshape(1, -1, 3)).to(device)
    inside = (pts.norm(dim=-1) < 0.3).float()

    def probs(bf16):
        out = []
        with torch.no_grad(), _ctx(bf16, device):
            dd = net.depth(s, cams, hard=True)
            feats = net.encode(net.lift(s, dd, cams))
            for c in torch.split(pts, 65536, 1):
                out.append(torch.sigmoid(net.decode(feats, c)))
        return torch.cat(out, 1)

    def compare(tag, p32, p16):
        diff = (p32 - p16).abs()
        m32, m16 = p32 > 0.5, p16 > 0.5
        flips = (m32 != m16).float().mean().item()
        iou = ((m32 & m16).sum() / (m32 | m16).sum().clamp(min=1)).item()
        print(
            f"accuracy [{tag}]: prob fp32 mean {p32.mean():.4f} std {p32.std():.4f}"
            f" | |diff| max {diff.max():.2e}"
            f" mean {diff.mean():.2e} | mask flips {flips * 100:.3f}% of {grid}^3 | mask IoU {iou:.5f}"
            f" | inside {m32.float().mean() * 100:.1f}%",
            flush=True,
        )

    def report(tag):
        p32 = probs(False)
        compare(tag + ", fp32 vs bf16 autocast", p32, probs(True))
        saved = {k: v.clone() for k, v in net.state_dict().items()}
        with torch.no_grad():
            for v in net.state_dict().values():
                if v.is_floating_point():
                    v.copy_(v.half().float())
        compare(tag + ", fp32 vs fp16-stored weights (fp32 compute)", p32, probs(False))
        net.load_state_dict(saved)

    report("random weights")
    # fit the decoder (encoders stay random, frozen) to the sphere's occupancy
    with torch.no_grad():
        dd = net.depth(s, cams, hard=True)
        feats = [f.detach() for f in net.encode(net.lift(s, dd, cams))]
    opt = torch.optim.Adam(net.ifnet.decoder.parameters(), 1e-3)
    for _ in range(fit_steps):
        idx = torch.randint(0, pts.shape[1], (4096,), device=device)
        loss = torch.nn.functional.binary_cross_entropy_with_logits(
            net.decode(feats, pts[:, idx]), inside[:, idx]
        )
        opt.zero_grad()
        loss.backward()
        opt.step()
    m = probs(False) > 0.5
    iou_gt = ((m & (inside > 0.5)).sum() / (m | (inside > 0.5)).sum()).item()
    print(
        f"decoder fitted {fit_steps} steps: loss {loss.item():.3f}, fp32 IoU vs sphere {iou_gt:.3f}",
        flush=True,
    )
    report("decoder fitted to a sphere")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("sections", nargs="*", default=["unet", "encoder", "agg", "decoder", "accuracy"])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--device", default=None, help="torch device (default: the default device)")
    args = ap.parse_args(argv)
    device = torch.device(args.device) if args.device else torch.empty(0).device
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, device {device}, "
        f"cpu capability {torch.backends.cpu.get_cpu_capability()}",
        flush=True,
    )
    for sec in args.sections:
        {
            "unet": bench_unet,
            "encoder": bench_encoder,
            "agg": bench_agg,
            "decoder": bench_decoder,
            "accuracy": lambda dev, reps: bench_accuracy(dev),
        }[sec](device, args.reps)


if __name__ == "__main__":
    main()
