"""Tests of model/nets: shapes of every network and variant, known answers of the lifting,
view awareness, the visual hull, precision helpers, samplers and gradient flow.

Tiny random-weights configurations (16^3 grid, ngf 8) keep the whole file fast on a CPU.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json

import cv2
import numpy as np
import pytest
import torch

from model.cameras import IMG, View, grid_points
from model.nets import (
    VARIANTS,
    CameraBatch,
    GASketch,
    MeanAggregator,
    NetConfig,
    PIFuNet,
    ResidualUpdater,
    Sketch2Depth,
    autocast_context,
    build_model,
    common,
    freeze,
    silhouette,
    tiny_config,
    visual_hull,
)
from model.nets.aggregation import Aggregator
from model.nets.common import sample_gather, sample_grid_sample

torch.set_num_threads(max(1, min(2, torch.get_num_threads())))

G = 16  # tiny grid


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)


def _sketch(b: int = 2) -> torch.Tensor:
    s = torch.zeros(b, 1, IMG, IMG)
    s[:, :, 60:200, 80:90] = 1.0
    s[:, :, 60:70, 80:180] = 1.0
    return s


def _views(b: int = 2) -> list[View]:
    return [View(30.0 * i, 15.0) for i in range(b)]


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------


def test_config_roundtrip_and_validation(caplog):
    cfg = NetConfig(variant="updater", ngf=24, ifnet_channels=(8, 16, 32, 32))
    d = json.loads(json.dumps(cfg.to_dict()))
    assert NetConfig.from_dict(d) == cfg
    d["from_the_future"] = 1
    assert NetConfig.from_dict(d) == cfg  # ignored, with a warning
    assert "from_the_future" in caplog.text
    with pytest.raises(ValueError):
        NetConfig(variant="nope")
    with pytest.raises(ValueError):
        NetConfig(grid=20)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.ngf = 3  # frozen


def test_build_model_types():
    for v in VARIANTS:
        net = build_model(tiny_config(variant=v).to_dict())
        assert isinstance(net, PIFuNet if v == "pifu" else GASketch)
    with pytest.raises(ValueError):
        GASketch(tiny_config(variant="pifu"))
    assert GASketch.from_config(tiny_config().to_dict()).cfg == tiny_config()


# ---------------------------------------------------------------------------------------------
# shapes
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["ours", "no-dp", "avg", "updater"])
@pytest.mark.parametrize("cl", [False, True])
def test_pipeline_shapes(variant, cl):
    cfg = tiny_config(variant=variant, channels_last=cl)
    net = GASketch(cfg).eval()
    B, M = 2, 37
    s, views = _sketch(B), _views(B)
    with torch.no_grad():
        if cfg.uses_depth:
            d = net.depth(s, views)
            assert d.shape == (B, 1, IMG, IMG) and d.dtype == torch.float32
            d2 = net.depth(s, views, ref_depth=d)
            assert d2.shape == (B, 1, IMG, IMG)
        else:
            assert net.s2d_first is None and net.s2d_ref is None
            with pytest.raises(RuntimeError):
                net.depth(s, views)
            d = None
        v = net.lift(s, d, views)
        assert v.shape == (B, cfg.feat_channels, G, G, G) and v.dtype == torch.float32
        a = net.aggregate(v, net.lift(s, d, _views(B)[::-1]), n_prev=1)
        assert a.shape == v.shape
        feats = net.encode(a)
        assert [tuple(f.shape) for f in feats] == [
            (B, c, G >> k, G >> k, G >> k) for k, c in enumerate(cfg.ifnet_channels)
        ]
        logits = net.decode(feats, torch.rand(B, M, 3) - 0.5)
        assert logits.shape == (B, M) and logits.dtype == torch.float32
        assert torch.isfinite(logits).all()


def test_full_size_shapes_and_sizes():
    """The real configuration builds, with the sizes the report quotes (no forward pass)."""
    net = GASketch(NetConfig())
    n = {k: sum(p.numel() for p in m.parameters()) for k, m in net.parameter_groups().items()}
    assert n["lifting"] == 3 * 16 * 27 + 16 + 16 * 16 * 27 + 16 + 2 * 16
    assert 1.9e6 < n["ifnet"] < 2.1e6
    assert n["ifnet"] - sum(p.numel() for p in net.ifnet.encoder.parameters()) == (
        355 * 256 + 256 + 2 * (256 * 256 + 256) + 257
    )
    assert net.lifting.points.shape == (64**3, 3)


def test_sketch2depth_range_background_and_args():
    net = Sketch2Depth(1, ngf=8, max_channels=32, view_embed=8).eval()
    s, vec = _sketch(2), CameraBatch.from_views(_views(2)).vectors
    with torch.no_grad():
        d, m = net(s, vec, return_mask=True)
        assert d.shape == m.shape == (2, 1, IMG, IMG)
        assert (d >= 0).all() and (d <= 1).all()
        dh, mh = net(s, vec, hard=True, return_mask=True)
        assert set(torch.unique(mh).tolist()) <= {0.0, 1.0}
        assert torch.all(dh[mh == 0] == 1.0)  # background is exactly the sentinel
    with pytest.raises(ValueError):
        net(s, vec, ref_depth=torch.ones_like(s))  # t takes no reference
    ref = Sketch2Depth(2, ngf=8, max_channels=32, view_embed=8)
    with pytest.raises(ValueError):
        ref(s, vec)  # t* needs one
    with pytest.raises(ValueError):
        net(s[:, :, :128, :128], vec)


def test_pifu_shapes_single_and_multi_view():
    cfg = tiny_config(variant="pifu")
    net = build_model(cfg).eval()
    B, V, M = 2, 3, 29
    imgs = _sketch(B * V).view(B, V, 1, IMG, IMG)
    cams = [CameraBatch.from_views([View(40.0 * v, 10.0)] * B) for v in range(V)]
    pts = torch.rand(B, M, 3) - 0.5
    with torch.no_grad():
        out = net(imgs, cams, pts)
        assert out.shape == (B, M)
        one = net(imgs[:, :1], cams[:1], pts)
        assert one.shape == (B, M)
        frames = torch.stack([c.frames for c in cams], 1)
        assert torch.allclose(net(imgs, frames, pts), out)


def test_aggregation_variants():
    a = torch.randn(1, 4, 8, 8, 8)
    vs = [torch.randn(1, 4, 8, 8, 8) for _ in range(3)]
    mean = MeanAggregator()
    acc = vs[0]
    for i in range(1, 3):
        acc = mean(acc, vs[i], n_prev=i)
    assert torch.allclose(acc, torch.stack(vs).mean(0), atol=1e-6)
    up = ResidualUpdater(4, 8, use_channels_last=False).eval()
    torch.nn.init.zeros_(up.out.weight)
    torch.nn.init.zeros_(up.out.bias)
    assert torch.allclose(up(a, vs[0]), a)  # a zero residual keeps A
    with pytest.raises(ValueError):
        mean(a, torch.randn(1, 4, 8, 8, 4))


def test_residual_agg_starts_as_identity_and_then_learns():
    """NetConfig.agg_residual: the untrained agg returns A_{i-1} exactly (in train and eval mode);
    one optimizer step moves it off the identity; the plain agg does not pass A through."""
    a, v = torch.randn(2, 4, 8, 8, 8), torch.randn(2, 4, 8, 8, 8)
    res = Aggregator(4, use_channels_last=False, residual=True)
    for mode in (res.train, res.eval):
        mode()
        assert torch.equal(res(a, v), a)
    res.train()
    opt = torch.optim.SGD(res.parameters(), lr=0.1)
    ((res(a, v) - v) ** 2).mean().backward()
    opt.step()
    assert not torch.allclose(res(a, v), a)
    plain = Aggregator(4, use_channels_last=False).eval()
    assert not torch.allclose(plain(a, v), a)
    net = build_model(tiny_config(agg_residual=True))
    assert net.agg.residual and not build_model(tiny_config()).agg.residual


# ---------------------------------------------------------------------------------------------
# lifting: known answers
# ---------------------------------------------------------------------------------------------


def _lift_x(view: View, sketch: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
    net = GASketch(tiny_config())
    return net.lifting.sample(sketch, depth, CameraBatch.from_views([view]).frames)[0]  # (3, Z, Y, X)


def test_lifting_known_answer_front_view():
    px = IMG // G  # pixels per cell (16)
    m, n = 5, 9  # image block row m, column n (in cells)
    sketch = torch.zeros(1, 1, IMG, IMG)
    sketch[..., m * px : (m + 1) * px, n * px : (n + 1) * px] = 1.0
    depth = torch.full((1, 1, IMG, IMG), 1.0)
    depth[..., m * px : (m + 1) * px, n * px : (n + 1) * px] = 0.3
    x = _lift_x(View(0, 0), sketch, depth)
    assert x.shape == (3, G, G, G)
    expected = torch.zeros(G, G, G, dtype=torch.bool)
    expected[:, G - 1 - m, n] = True  # constant x (i = n) and y (j = G-1-m); every z
    assert torch.equal(x[0] != 0, expected)
    assert torch.allclose(x[0][expected], torch.ones(G))
    assert torch.allclose(x[1][expected], torch.full((G,), 0.3))
    assert torch.allclose(x[1][~expected], torch.ones(int((~expected).sum())))
    z_world = torch.from_numpy(grid_points(G)[..., 2])
    assert torch.allclose(x[2], 0.5 - z_world, atol=1e-6)


def test_lifting_known_answer_side_view():
    """az = 90: the camera sits on +X, image x runs along -Z; a bright image column is a line
    of voxels of constant (y, z) along x."""
    px = IMG // G
    m, n = 3, 12
    sketch = torch.zeros(1, 1, IMG, IMG)
    sketch[..., m * px : (m + 1) * px, n * px : (n + 1) * px] = 1.0
    x = _lift_x(View(90, 0), sketch, torch.ones(1, 1, IMG, IMG))
    expected = torch.zeros(G, G, G, dtype=torch.bool)
    expected[G - 1 - n, G - 1 - m, :] = True  # z index from image column (x_img = -z)
    assert torch.equal(x[0] > 1e-6, expected)
    x_world = torch.from_numpy(grid_points(G)[..., 0])
    assert torch.allclose(x[2], 0.5 - x_world, atol=1e-6)


def test_lifting_outside_image_reads_background():
    """At az = 45 the cube's corners project outside the image: they read sketch 0, depth 1."""
    view = View(45, 30)
    x = _lift_x(view, torch.ones(1, 1, IMG, IMG), torch.zeros(1, 1, IMG, IMG))
    from model.cameras import project

    row, col, _ = project(grid_points(G), view)
    inner = torch.from_numpy((row >= 0) & (row <= IMG - 1) & (col >= 0) & (col <= IMG - 1))
    far = torch.from_numpy((row <= -1) | (row >= IMG) | (col <= -1) | (col >= IMG))
    assert inner.any() and far.any()
    assert torch.all(x[0][far] == 0) and torch.all(x[1][far] == 1)
    assert torch.allclose(x[0][inner], torch.tensor(1.0), atol=1e-6)
    assert torch.allclose(x[1][inner], torch.tensor(0.0), atol=1e-6)


def test_lifting_extra_channels():
    cfg = tiny_config(lift_extra_channels=1)
    net = GASketch(cfg).eval()
    s, views = _sketch(1), _views(1)
    extra = torch.rand(1, 1, G, G, G)
    with torch.no_grad():
        d = net.depth(s, views)
        x = net.lifting.sample(s, d, CameraBatch.from_views(views).frames, extra)
        assert x.shape == (1, 4, G, G, G) and torch.equal(x[:, 3:], extra)
        assert net.lift(s, d, views, extra=extra).shape == (1, 16, G, G, G)
        with pytest.raises(ValueError):
            net.lift(s, d, views)


# ---------------------------------------------------------------------------------------------
# view awareness
# ---------------------------------------------------------------------------------------------


def test_sketch2depth_is_view_aware():
    """Same sketch, different view -> different depth, for t and t*. In training mode (BatchNorm
    on batch statistics, as when training) the two batch elements differ only by their view."""
    net = GASketch(tiny_config()).train()
    s = _sketch(1).expand(2, -1, -1, -1).contiguous()
    ref = torch.rand(1, 1, IMG, IMG).expand(2, -1, -1, -1).contiguous()
    with torch.no_grad():
        same = net.depth(s, [View(0, 0), View(0, 0)])
        diff = net.depth(s, [View(0, 0), View(120, 30)])
        rdiff = net.depth(s, [View(0, 0), View(120, 30)], ref_depth=ref)
    assert torch.equal(same[0], same[1])
    assert (diff[0] - diff[1]).abs().max() > 1e-4
    assert (rdiff[0] - rdiff[1]).abs().max() > 1e-4
    # and in eval mode the view vector still reaches the output (non-zero gradient)
    t = net.s2d_first.eval()
    vec = CameraBatch.from_views([View(30, 15)]).vectors.requires_grad_(True)
    t(s[:1], vec).sum().backward()
    assert vec.grad.abs().sum() > 0


# ---------------------------------------------------------------------------------------------
# visual hull
# ---------------------------------------------------------------------------------------------


def _circle_sketch(r: float) -> np.ndarray:
    img = np.zeros((IMG, IMG), np.uint8)
    cv2.circle(img, (IMG // 2, IMG // 2), int(round(r * IMG)), 1, thickness=2)
    return img.astype(np.float32)


def test_silhouette_fills_outline():
    sil = silhouette(_circle_sketch(0.3))
    yy, xx = np.mgrid[:IMG, :IMG] + 0.5
    rr = np.hypot(yy - IMG / 2, xx - IMG / 2)
    assert sil[rr < 0.3 * IMG - 1].all()  # the inside is filled
    assert not sil[rr > 0.3 * IMG + 3].any()  # nothing beyond the stroke

    assert not silhouette(np.zeros((IMG, IMG), np.float32)).any()


def test_visual_hull_of_a_sphere():
    r = 0.35
    sk = _circle_sketch(r)
    views = [View(0, 0), View(90, 0), View(0, 90)]
    hull = visual_hull([sk] * 3, views, grid=64)
    assert hull.shape == (64, 64, 64)
    sphere = np.linalg.norm(grid_points(64), axis=-1) < r
    iou = (hull & sphere).sum() / (hull | sphere).sum()
    assert iou > 0.8, iou  # the tri-cylinder (Steinmetz) solid: ~0.89
    assert hull[sphere].mean() > 0.99  # carving never removes the object itself


# ---------------------------------------------------------------------------------------------
# precision and samplers
# ---------------------------------------------------------------------------------------------


def test_autocast_context_fallback(monkeypatch):
    dev = torch.empty(0).device
    assert isinstance(autocast_context(dev, enabled=False), contextlib.nullcontext)
    monkeypatch.setattr(common, "bf16_available", lambda device: False)
    assert isinstance(common.autocast_context(dev, enabled=True), contextlib.nullcontext)
    monkeypatch.setattr(common, "bf16_available", lambda device: True)
    ctx = common.autocast_context(dev, enabled=True)
    assert isinstance(ctx, torch.autocast)
    with ctx:
        y = torch.nn.functional.linear(torch.randn(2, 8), torch.randn(4, 8))
    assert y.dtype == torch.bfloat16


def test_model_autocast_respects_config():
    net = GASketch(tiny_config(bf16=False))
    assert isinstance(net.autocast(), contextlib.nullcontext)


def test_samplers_agree_values_and_gradients():
    grid = torch.randn(2, 5, 8, 12, 16, requires_grad=True)
    pts = torch.rand(2, 300, 3) * 1.3 - 0.65  # includes points beyond the border
    a, b = sample_gather(grid, pts), sample_grid_sample(grid, pts)
    assert a.shape == (2, 300, 5)
    assert torch.allclose(a, b, atol=1e-5)
    (ga,) = torch.autograd.grad(a.square().sum(), grid)
    (gb,) = torch.autograd.grad(b.square().sum(), grid)
    assert torch.allclose(ga, gb, atol=1e-4)
    cl = grid.detach().contiguous(memory_format=torch.channels_last_3d)
    assert torch.allclose(sample_gather(cl, pts), b, atol=1e-5)


def test_decoder_samplers_and_chunks_agree():
    net_g = GASketch(tiny_config(sampler="gather")).eval()
    net_s = GASketch(tiny_config(sampler="grid_sample")).eval()
    net_s.load_state_dict(net_g.state_dict())
    s, views = _sketch(1), _views(1)
    pts = torch.rand(1, 500, 3) - 0.5
    with torch.no_grad():
        a = net_g.lift(s, net_g.depth(s, views), views)
        out_g = net_g.decode(net_g.encode(a), pts)
        out_s = net_s.decode(net_s.encode(a), pts)
        feats = net_g.encode(a)
        chunks = torch.cat([net_g.decode(feats, c) for c in torch.split(pts, 128, 1)], 1)
    assert torch.allclose(out_g, out_s, atol=1e-5)
    assert torch.allclose(out_g, chunks, atol=1e-6)


def test_channels_last_matches_contiguous():
    a = GASketch(tiny_config(channels_last=True)).eval()
    b = GASketch(tiny_config(channels_last=False)).eval()
    b.load_state_dict(a.state_dict())
    s, views = _sketch(1), _views(1)
    pts = torch.rand(1, 200, 3) - 0.5
    with torch.no_grad():
        la = a([s], [views], pts)
        lb = b([s], [views], pts)
    assert torch.allclose(la, lb, atol=1e-4)


@pytest.mark.skipif(not common.bf16_available(torch.empty(0).device), reason="no native bf16 here")
def test_bf16_close_to_fp32():
    net = GASketch(tiny_config(bf16=True)).eval()
    s, views = _sketch(1), _views(1)
    pts = torch.rand(1, 300, 3) - 0.5
    with torch.no_grad():
        p32 = torch.sigmoid(net([s], [views], pts))
        with net.autocast():
            p16 = torch.sigmoid(net([s], [views], pts))
    assert p16.dtype == torch.float32
    assert (p32 - p16).abs().max() < 0.05


# ---------------------------------------------------------------------------------------------
# gradients, freezing, checkpoints
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["ours", "updater"])
def test_gradients_reach_every_parameter(variant):
    net = GASketch(tiny_config(variant=variant)).train()
    B = 2
    s0, s1 = _sketch(B), _sketch(B).flip(-1)
    v0, v1 = _views(B), [View(90, 30)] * B
    ref = torch.rand(B, 1, IMG, IMG)
    pts = torch.rand(B, 64, 3) - 0.5
    logits = net([s0, s1], [v0, v1], pts, ref_depths=[None, ref])
    torch.nn.functional.binary_cross_entropy_with_logits(logits, (pts.norm(dim=-1) < 0.3).float()).backward()
    missing = [n for n, p in net.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not missing, missing


def test_gradients_reach_every_pifu_parameter():
    net = build_model(tiny_config(variant="pifu")).train()
    B, V = 2, 2
    imgs = _sketch(B * V).view(B, V, 1, IMG, IMG)
    cams = [CameraBatch.from_views([View(60.0 * v, 10.0)] * B) for v in range(V)]
    pts = torch.rand(B, 64, 3) - 0.5
    net(imgs, cams, pts).square().mean().backward()
    missing = [n for n, p in net.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not missing, missing


def test_freeze_single_view_parts():
    net = GASketch(tiny_config()).train()
    for part in (net.s2d_first, net.s2d_ref, net.lifting, net.ifnet):
        freeze(part)
    assert all(not p.requires_grad for m in (net.lifting, net.ifnet) for p in m.parameters())
    assert not net.ifnet.training and net.agg.training
    assert all(p.requires_grad for p in net.agg.parameters())


def test_checkpoint_roundtrip():
    cfg = tiny_config(variant="updater")
    net = GASketch(cfg).eval()
    buf = io.BytesIO()
    torch.save({"config": cfg.to_dict(), "state": net.state_dict()}, buf)
    buf.seek(0)
    ck = torch.load(buf, map_location=torch.empty(0).device, weights_only=True)
    net2 = GASketch.from_config(ck["config"]).eval()
    net2.load_state_dict(ck["state"])
    s, views = _sketch(1), _views(1)
    pts = torch.rand(1, 50, 3) - 0.5
    with torch.no_grad():
        assert torch.equal(net([s], [views], pts), net2([s], [views], pts))
