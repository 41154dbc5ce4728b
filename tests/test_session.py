"""The modeling session (model/session.py): steps, masked editing, scale, history, export."""

import gc
import os
import threading

import numpy as np
import pytest
import torch
import torch.nn.functional as F
import trimesh

from model.cameras import IMG, View, grid_points, project, project_torch
from model.lines import sketch_of
from model.nets import GASketch, tiny_config
from model.nets.common import as_cameras, sample_grid_sample
from model.render import render
from model.session import (
    EXPORT_FORMATS,
    Reference,
    Session,
    StepResult,
    fit_demo_model,
    resample_features,
)

V0, V1 = View(30.0, 15.0), View(120.0, 15.0)


# ----------------------------------------------------------------------------------------------
# fixtures: a tiny real GASketch with a fitted decoder, and an "oracle" model
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def demo():
    """Tiny GASketch (grid 32), random encoders, decoder fitted to a procedural chair."""
    return fit_demo_model(tiny_config(grid=32), "chair", shape_seed=3, steps=150, batch=2048, lr=2e-2)


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One torch thread: on a CPU shared with other busy processes two threads are several times
    slower (OpenMP waits for a descheduled thread); restored afterwards."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _session(demo, **kw):
    kw.setdefault("resolution", 64)
    return Session("chair", model=demo.model, **kw)


class OracleNet(GASketch):
    """A controllable GASketch: occupancy comes straight from depths the test supplies.

    ``depth()`` pops the next (front, back) pair from ``queue`` and returns the front as D;
    ``lift`` marks the cells whose centre lies between the front and back depth at its pixel
    (V[0] = +1 inside, -1 outside, other channels 0), through the same projection as the real
    lifting encoder; ``aggregate`` is the cell-wise min (intersection: a refine can only remove)
    or max (union: a refine can only add); the decoder reads channel 0 trilinearly. So a masked
    edit can add (with min) or remove (with max) a part only through the session's 3D mask."""

    def __init__(self, agg="min"):
        super().__init__(tiny_config(grid=32))
        self.mode = agg
        self.queue = []
        self._back = None

    def depth(self, sketch, views, ref_depth=None, hard=False, return_mask=False):
        front, back = self.queue.pop(0)
        self._back = torch.from_numpy(back).view(1, 1, IMG, IMG)
        return torch.from_numpy(front).view(1, 1, IMG, IMG)

    def lift(self, sketch, depth, views, extra=None):
        n = self.cfg.grid
        cams = as_cameras(views)
        uv, z = project_torch(self.lifting.points, cams.frames)
        g = uv.view(1, 1, -1, 2)

        def samp(img):  # outside the image reads background (1)
            return 1.0 - F.grid_sample(1.0 - img, g, mode="nearest", padding_mode="zeros", align_corners=False)

        f, b = samp(depth).view(-1), samp(self._back).view(-1)
        h = 0.5 / n
        inside = (f < 1.0) & (z[0] >= f - h) & (z[0] <= b + h)
        v = torch.zeros(1, self.cfg.feat_channels, n, n, n)
        v[0, 0] = torch.where(inside, 1.0, -1.0).view(n, n, n)
        return v

    def aggregate(self, a_prev, v, n_prev=1):
        return torch.minimum(a_prev, v) if self.mode == "min" else torch.maximum(a_prev, v)

    def encode(self, a):
        return [a]

    def decode(self, feats, points):
        return 10.0 * sample_grid_sample(feats[0][:, :1], points)[..., 0]


def _box(center, extents):
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


P_CENTER, Q_CENTER = (-0.18, -0.05, 0.0), (0.2, 0.12, 0.0)
P = _box(P_CENTER, (0.2, 0.3, 0.2))
Q = _box(Q_CENTER, (0.14, 0.14, 0.14))
PQ = trimesh.util.concatenate([P, Q])
VE = View(20.0, 10.0)


def _maps(mesh, view=VE):
    m = render(mesh, view)
    return m, sketch_of(m), (m.depth, m.back)


def _q_mask(view=VE, grow=8):
    import cv2

    m = render(Q, view).mask.astype(np.uint8)
    return cv2.dilate(m, np.ones((2 * grow + 1, 2 * grow + 1), np.uint8)) > 0


def _contains(mesh, p):
    return bool(mesh.contains(np.asarray([p], float))[0])


# ----------------------------------------------------------------------------------------------
# steps
# ----------------------------------------------------------------------------------------------


def test_generate_outputs_types_and_shapes(demo):
    s = _session(demo)
    assert s.A is None and s.mesh is None and s.n_views == 0 and not s.can_undo
    r = s.generate(demo.sketches[0], V0)
    assert isinstance(r, StepResult) and r.kind == "first" and r.n_views == 1 and r.scale == 1.0
    assert isinstance(r.mesh, trimesh.Trimesh) and len(r.mesh.faces) > 100 and r.mesh.is_watertight
    assert r.mesh is s.mesh
    assert {"depth", "lift", "encode", "extract", "marching_cubes"} <= set(r.timings)
    assert r.seconds >= sum(r.timings.values()) * 0.5 and r.evaluated > 0
    assert s.A.shape == (1, 16, 32, 32, 32) and s.A.dtype == torch.float32
    r2 = s.generate(demo.sketches[1], V1)
    assert r2.kind == "refine" and r2.n_views == 2 and s.can_undo and not s.can_redo
    ref = s.reference_sketch(View(200.0, 30.0))
    assert isinstance(ref, Reference)
    assert ref.sketch.shape == ref.depth.shape == ref.back.shape == ref.mask.shape == (IMG, IMG)
    assert ref.sketch.dtype == np.float32 and ref.mask.dtype == bool and ref.mask.any()
    assert (ref.depth[~ref.mask] == 1.0).all() and (ref.back >= ref.depth).all()
    pts, rgb = s.surface_points(500, seed=1)
    assert pts.shape == rgb.shape == (500, 3) and 0.0 <= rgb.min() and rgb.max() <= 1.0
    from scipy.spatial import cKDTree

    assert cKDTree(s.mesh.vertices).query(pts)[0].max() < 2.0 / 64  # on the surface (within an edge)
    assert rgb.std(0).min() > 0.05  # colourful: every channel varies
    np.testing.assert_array_equal(s.surface_points(500, seed=1)[0], pts)  # seeded


def test_reference_sketch_is_the_line_recipe_of_the_current_mesh(demo):
    s = _session(demo)
    blank = s.reference_sketch(V0)
    assert not blank.sketch.any() and (blank.depth == 1).all() and not blank.mask.any()
    s.generate(demo.sketches[0], V0)
    v = View(75.0, -10.0)
    ref, maps = s.reference_sketch(v), render(s.mesh, v)
    np.testing.assert_array_equal(ref.sketch, sketch_of(maps))
    np.testing.assert_array_equal(ref.depth, maps.depth)
    np.testing.assert_array_equal(ref.back, maps.back)
    big = s.reference_sketch(v, preview_scale=1.5)  # a zoom preview changes nothing in the state
    assert big.mask.sum() > 1.5 * ref.mask.sum() and s.scale == 1.0


@pytest.mark.parametrize(
    "sketch, view, match",
    [
        (np.zeros((IMG, IMG)), V0, "empty"),
        (np.ones((IMG, IMG)), V0, "inverted"),
        (np.zeros((128, 128)), V0, "256x256"),
        (np.full((IMG, IMG), np.nan), V0, "NaN"),
        ("sketch", V0, "256x256"),
        (None, View(float("nan"), 10.0), "finite"),
        (None, View(10.0, 91.0), r"\[-90, 90\]"),
    ],
)
def test_generate_rejects_bad_input(demo, sketch, view, match):
    s = _session(demo)
    sketch = demo.sketches[0] if sketch is None else sketch
    with pytest.raises(ValueError, match=match):
        s.generate(sketch, view)
    assert s.A is None and not s.can_undo


def test_mask_needs_a_shape_and_pixels(demo):
    s = _session(demo)
    mask = np.zeros((IMG, IMG), bool)
    mask[:, :100] = True
    with pytest.raises(ValueError, match="existing shape"):
        s.generate(demo.sketches[0], V0, mask)
    s.generate(demo.sketches[0], V0)
    with pytest.raises(ValueError, match="mask is empty"):
        s.generate(demo.sketches[0], V0, np.zeros((IMG, IMG)))
    s.generate(demo.sketches[0], View(-80.0, 90.0))  # any elevation in [-90, 90] works


# ----------------------------------------------------------------------------------------------
# masked editing (Eq. 3-4)
# ----------------------------------------------------------------------------------------------


def test_3d_mask_known_answer_front_view(demo):
    """Front view, left half masked, D = 0.3 there, no current shape (d_f = d_b = 1): the mask is
    every cell with x < 0 and depth in [0.3, 1] (z <= 0.2), within half a cell."""
    s = _session(demo)
    v = View(0.0, 0.0)
    mask = np.zeros((IMG, IMG), bool)
    mask[:, : IMG // 2] = True
    D = np.where(mask, 0.3, 1.0).astype(np.float32)
    bg = np.ones((IMG, IMG), np.float32)
    m3, dil = s.edit_mask_3d(mask, D, bg, bg, v)
    c = grid_points(32)  # (Z, Y, X, 3)
    depth = 0.5 - c[..., 2]
    want = (c[..., 0] < 0) & (depth >= 0.3 - 0.5 / 32)
    np.testing.assert_array_equal(m3, want)
    pool = F.max_pool3d(torch.from_numpy(m3).float()[None, None], 5, stride=1, padding=2)[0, 0] > 0
    np.testing.assert_array_equal(dil, pool.numpy())
    # a current shape in front of nothing changes the range: D behind the old front -> [d_f, D]
    df = np.where(mask, 0.1, 1.0).astype(np.float32)
    db = np.where(mask, 0.6, 1.0).astype(np.float32)
    m3b, _ = s.edit_mask_3d(mask, D, df, db, v)
    want_b = (c[..., 0] < 0) & (depth >= 0.1 - 0.5 / 32) & (depth <= 0.3 + 0.5 / 32)
    np.testing.assert_array_equal(m3b, want_b)


@pytest.mark.parametrize("view", [View(0.0, 0.0), View(30.0, 15.0), View(225.0, 45.0)])
def test_3d_mask_of_background_pixels_is_empty(demo, view):
    """A mask over pixels where neither the sketch's depth nor the current shape has a surface (a dab on empty
    canvas) took the cells at the far end of the cube (z ~ 1, the background depth): it holds none, so the edit
    changes nothing there and the window can say so; where D has a surface the cells are there as before."""
    s = _session(demo)
    mask = np.ones((IMG, IMG), bool)
    bg = np.ones((IMG, IMG), np.float32)
    m3, dil = s.edit_mask_3d(mask, bg, bg, bg, view)
    assert not m3.any() and not dil.any()
    d = bg.copy()
    d[100:150, 100:150] = 0.5
    m3, _ = s.edit_mask_3d(mask, d, bg, bg, view)
    assert m3.any()
    row, col, _ = project(grid_points(32)[m3], view)
    r, c = np.floor(row + 0.5).astype(int), np.floor(col + 0.5).astype(int)
    assert ((r >= 100) & (r < 150) & (c >= 100) & (c < 150)).all()


def test_masked_edit_changes_no_feature_outside_the_dilated_mask(demo, monkeypatch):
    """Real (tiny) GASketch; the depth prediction is replaced by the shape's rendered depth so
    that the depth ranges are meaningful."""
    model = demo.model

    depths = {tuple(np.round(v.vector(), 4)): render(demo.shape, v).depth for v in (V0, V1)}

    def gt_depth(sketch, views, ref_depth=None, hard=False, return_mask=False):
        key = tuple(np.round(as_cameras(views).vectors[0].numpy(), 4))
        return torch.from_numpy(depths[key]).view(1, 1, IMG, IMG)

    monkeypatch.setattr(model, "depth", gt_depth)
    s = _session(demo)
    s.generate(demo.sketches[0], V0)
    s.generate(demo.sketches[1], V1)
    prev_a, prev_mesh = s.A, s.mesh
    mask = np.zeros((IMG, IMG), bool)
    mask[150:, 60:200] = True  # the lower part: legs
    r = s.generate(demo.sketches[0], V0, mask)
    assert r.kind == "edit" and r.n_views == 3 and r.edit_mask.shape == (32, 32, 32)
    dil = torch.from_numpy(r.edit_mask)
    assert 0 < dil.sum() < dil.numel() / 2
    outside = ~dil.expand_as(s.A[0])
    assert torch.equal(s.A[0][outside], prev_a[0][outside])  # bit-for-bit
    assert not torch.equal(s.A[0][~outside], prev_a[0][~outside])
    # every undilated mask cell projects into a masked pixel
    m3, _ = s.edit_mask_3d(mask, gt_depth(None, V0), *_maps(prev_mesh, V0)[2], V0)
    assert m3.any()
    row, col, _ = project(grid_points(32)[m3], V0)
    assert mask[np.floor(row + 0.5).astype(int), np.floor(col + 0.5).astype(int)].all()


def test_masked_edit_with_mirror_is_made_on_both_sides(demo):
    """With mirror symmetry on, an edit is also made as seen in the mirror (view (-az, el), sketch
    and mask flipped left to right): a one-sided mask edits its mirror image too, and features
    outside the two dilated masks stay bit-for-bit unchanged."""
    mask = np.zeros((IMG, IMG), bool)
    mask[120:, 30:110] = True  # the left part of the drawing only
    plain = _session(demo)
    plain.generate(demo.sketches[0], V0)
    one_side = plain.generate(demo.sketches[0], V0, mask).edit_mask
    s = _session(demo)
    s.mirror = "mean"
    s.generate(demo.sketches[0], V0)
    prev = s.A
    r = s.generate(demo.sketches[0], V0, mask)
    both = r.edit_mask
    assert r.kind == "edit" and r.n_views == 2
    def symmetric_part(m):  # the share of a (Z, Y, X) mask that its mirror image (x -> -x) covers
        return (m & m[:, :, ::-1]).sum() / m.sum()

    assert symmetric_part(one_side) < 0.2  # without the mirror: a mask on one side ...
    assert symmetric_part(both) > 0.95 and both.sum() > 1.5 * one_side.sum()  # ... with it: both sides
    outside = ~torch.from_numpy(both).expand_as(s.A[0])
    assert torch.equal(s.A[0][outside], prev[0][outside])


@pytest.mark.parametrize("mirror", [None, "mean"])
def test_edit_region_is_the_region_the_edit_then_changes_and_changes_nothing(demo, mirror):
    from model.session import region_mesh

    mask = np.zeros((IMG, IMG), bool)
    mask[120:, 30:110] = True
    s = _session(demo)
    s.mirror = mirror
    with pytest.raises(ValueError, match="existing shape"):
        s.edit_region(demo.sketches[0], V0, mask)
    s.generate(demo.sketches[0], V0)
    a, mesh, n, sizes = s.A.clone(), s.mesh, s.n_views, s.history_sizes
    region = s.edit_region(demo.sketches[1], V0, mask)
    assert torch.equal(s.A, a) and s.mesh is mesh and s.n_views == n and s.history_sizes == sizes
    r = s.generate(demo.sketches[1], V0, mask)
    assert np.array_equal(region, r.edit_mask) and region.any()
    m = region_mesh(region)
    n3 = region.shape[0]
    zyx = np.argwhere(region)
    lo = (zyx.min(0)[::-1] + 0.5) / n3 - 0.5  # the set cells' centres, (x, y, z)
    hi = (zyx.max(0)[::-1] + 0.5) / n3 - 0.5
    np.testing.assert_allclose(m.bounds, [lo - 0.5 / n3, hi + 0.5 / n3], atol=1e-6)
    assert len(region_mesh(np.zeros_like(region)).faces) == 0
    with pytest.raises(ValueError, match="N, N, N"):
        region_mesh(np.zeros((4, 4), bool))


def _outside_vertices(mesh, dilated):
    """The vertices of ``mesh`` (rounded) more than a cell away from the (Z, Y, X) mask ``dilated``."""
    from scipy import ndimage

    n = dilated.shape[0]
    near = ndimage.binary_dilation(dilated, np.ones((3, 3, 3), bool))
    v = np.asarray(mesh.vertices)
    i = np.clip(np.floor((v + 0.5) * n).astype(int), 0, n - 1)
    return {tuple(p) for p in np.round(v[~near[i[:, 2], i[:, 1], i[:, 0]]], 6)}


@pytest.mark.parametrize("mirror", [None, "mean"])
def test_masked_edit_leaves_the_surface_outside_its_dilated_mask_as_it_was(demo, mirror):
    """The edited tensor is the old one outside the dilated 3D mask, but the encoder sees the whole tensor, so the
    surface moved everywhere (with the bundled chair weights 2231 of 9526 filled cells outside the mask flipped):
    outside the mask the field is the one before the edit, so the surface there stays vertex for vertex, after a
    wheel scaling too, through a second edit, and when the shape is extracted again (Mirror toggled); undo and
    redo give each mesh back exactly."""
    mask = np.zeros((IMG, IMG), bool)
    mask[150:, 40:140] = True  # the lower left: legs on one side
    s = _session(demo)
    s.mirror = mirror
    s.generate(demo.sketches[0], V0)
    s.generate(demo.sketches[1], V1)
    s.set_scale(1.1)  # a wheel notch before the edit
    before = s.mesh
    r = s.generate(demo.sketches[1], V0, mask)
    dil = r.edit_mask
    assert r.kind == "edit" and 0 < dil.sum() < dil.size / 3
    kept = _outside_vertices(before, dil)
    assert len(kept) > 100 and _outside_vertices(s.mesh, dil) == kept
    assert not np.array_equal(np.asarray(s.mesh.vertices), np.asarray(before.vertices))  # the edit did something
    edited = s.mesh
    s.set_mirror(None if mirror else "mean")  # extracted again, from the same steps
    s.set_mirror(mirror)
    np.testing.assert_array_equal(s.mesh.vertices, edited.vertices)
    top = np.zeros((IMG, IMG), bool)
    top[:90, 60:200] = True  # a second edit, of the back
    r2 = s.generate(demo.sketches[0], V1, top)
    both = r2.edit_mask | dil
    assert len(_outside_vertices(edited, both)) > 50
    assert _outside_vertices(s.mesh, both) == _outside_vertices(edited, both)
    assert _outside_vertices(s.mesh, r2.edit_mask) == _outside_vertices(edited, r2.edit_mask)
    second = s.mesh
    for _ in range(4):
        s.undo()
    np.testing.assert_array_equal(s.mesh.vertices, before.vertices)
    s.goto(len(s.timeline()) - 1)
    np.testing.assert_array_equal(s.mesh.vertices, second.vertices)


def test_masked_edit_adds_a_part():
    net = OracleNet("min")
    s = Session("chair", model=net, resolution=64)
    _, sk_p, dp = _maps(P)
    _, sk_pq, dpq = _maps(PQ)
    net.queue = [dp]
    s.generate(sk_p, VE)
    assert _contains(s.mesh, P_CENTER) and not _contains(s.mesh, Q_CENTER)
    before_a, before_mesh = s.A, s.mesh
    # control: the same sketch as a plain refinement cannot add Q (intersection)
    net.queue = [dpq]
    s.generate(sk_pq, VE)
    assert not _contains(s.mesh, Q_CENTER)
    s.undo()
    assert torch.equal(s.A, before_a)
    net.queue = [dpq]
    r = s.generate(sk_pq, VE, mask=_q_mask())
    assert r.kind == "edit"
    assert _contains(s.mesh, Q_CENTER) and _contains(s.mesh, P_CENTER)
    out = ~torch.from_numpy(r.edit_mask).expand_as(s.A[0])
    assert torch.equal(s.A[0][out], before_a[0][out])
    # the mesh around P is unchanged vertex for vertex
    def near_p(m):
        v = np.asarray(m.vertices)
        return np.unique(v[v[:, 0] < -0.02], axis=0)

    np.testing.assert_array_equal(near_p(s.mesh), near_p(before_mesh))
    assert s.mesh.volume > before_mesh.volume + 0.5 * Q.volume


def test_masked_edit_removes_a_part():
    net = OracleNet("max")
    s = Session("chair", model=net, resolution=64)
    _, sk_p, dp = _maps(P)
    _, sk_pq, dpq = _maps(PQ)
    net.queue = [dpq]
    s.generate(sk_pq, VE)
    assert _contains(s.mesh, P_CENTER) and _contains(s.mesh, Q_CENTER)
    before_a = s.A
    net.queue = [dp]
    s.generate(sk_p, VE)  # control: a plain refinement (union) cannot remove Q
    assert _contains(s.mesh, Q_CENTER)
    s.undo()
    net.queue = [dp]
    r = s.generate(sk_p, VE, mask=_q_mask())
    assert not _contains(s.mesh, Q_CENTER) and _contains(s.mesh, P_CENTER)
    out = ~torch.from_numpy(r.edit_mask).expand_as(s.A[0])
    assert torch.equal(s.A[0][out], before_a[0][out])
    p_only = Session("chair", model=OracleNet("max"), resolution=64)
    p_only.model.queue = [dp]
    p_only.generate(sk_p, VE)
    assert abs(s.mesh.volume - p_only.mesh.volume) < 0.05 * p_only.mesh.volume
    # a mask that misses Q (above it, on empty canvas) removes nothing
    s.undo()
    away = np.zeros((IMG, IMG), bool)
    away[:40, 150:] = True
    net.queue = [dp]
    s.generate(sk_p, VE, mask=away)
    assert _contains(s.mesh, Q_CENTER)


# ----------------------------------------------------------------------------------------------
# scale
# ----------------------------------------------------------------------------------------------


def test_resample_features_known_answer():
    """A linear field f(p) = x + 2y - 3z is reproduced exactly by trilinear interpolation: zoom 2
    gives f(p / 2) = f(p) / 2 everywhere; zoom 0.5 gives f(2p) inside and the border value
    (empty space) outside."""
    c = torch.from_numpy(grid_points(32)).permute(3, 0, 1, 2)[None]  # (1, 3, Z, Y, X) = (x, y, z)
    f = (c[:, 0] + 2 * c[:, 1] - 3 * c[:, 2])[:, None]
    torch.testing.assert_close(resample_features(f, 2.0), f / 2.0, atol=1e-5, rtol=0)
    small = resample_features(f, 0.5)
    inner = c.abs().amax(1, keepdim=True) < 0.24
    torch.testing.assert_close(small[inner], (2.0 * f)[inner], atol=1e-5, rtol=0)
    assert torch.allclose(resample_features(f, 1.0), f, atol=1e-6)
    corner = small[0, 0, 0, 0, 0]  # far outside the shrunk cube: the border cell's value
    torch.testing.assert_close(corner, f[0, 0, 0, 0, 0], atol=1e-5, rtol=0)


def test_scale_always_resamples_the_unscaled_tensor(demo):
    s = _session(demo)
    s.generate(demo.sketches[0], V0)
    a0 = s.A
    r = s.set_scale(2.0)
    assert r.kind == "scale" and r.scale == 2.0 and r.n_views == 1 and not torch.equal(s.A, a0)
    assert s.A_unscaled is not None and torch.equal(s.A_unscaled, a0)
    s.set_scale(0.5)
    assert torch.equal(s.A, resample_features(a0, 0.5))  # one interpolation from the base ...
    assert not torch.equal(s.A, resample_features(resample_features(a0, 2.0), 0.25))  # ... not two
    s.set_scale(1.0)
    assert torch.equal(s.A, a0)
    s.zoom(2.0)
    s.zoom(0.5)
    assert s.scale == 1.0 and torch.equal(s.A, a0)
    for _ in range(4):
        s.undo()
    assert s.scale == 2.0 and torch.equal(s.A, resample_features(a0, 2.0))
    with pytest.raises(ValueError, match="scale must lie"):
        s.set_scale(10.0)
    with pytest.raises(ValueError, match="both"):
        s.set_scale(1.5, sketch=demo.sketches[1])


def test_scale_with_a_sketch_is_one_step_and_becomes_the_new_base(demo):
    s = _session(demo)
    s.generate(demo.sketches[0], V0)
    r = s.set_scale(1.5, demo.sketches[1], V1)
    assert r.kind == "scale" and r.n_views == 2 and r.scale == 1.5 and "depth" in r.timings
    assert s.base_scale == 1.5 and torch.equal(s.A, s.A_unscaled)
    a = s.A
    s.set_scale(1.5)  # total equal to base_scale: no resampling at all
    assert torch.equal(s.A, a)
    s.set_scale(3.0)  # a later zoom resamples the new base by 3 / 1.5
    assert torch.equal(s.A, resample_features(a, 2.0))
    s.generate(demo.sketches[0], V0)  # a refine after a zoom keeps the scale, makes a new base
    assert s.scale == 3.0 and s.base_scale == 3.0 and s.n_views == 3
    for _ in range(4):
        s.undo()
    assert s.n_views == 1 and s.scale == 1.0


def test_scale_scales_the_shape():
    net = OracleNet("min")
    s = Session("chair", model=net, resolution=64)
    _, sk, dp = _maps(P)
    net.queue = [dp]
    s.generate(sk, VE)
    e0 = s.mesh.extents
    s.set_scale(1.5)
    np.testing.assert_allclose(s.mesh.extents, 1.5 * e0, atol=3.0 / 64)
    np.testing.assert_allclose(s.mesh.centroid, 1.5 * np.asarray(P.centroid), atol=2.0 / 64)


# ----------------------------------------------------------------------------------------------
# history
# ----------------------------------------------------------------------------------------------


def _rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _n_tensors():
    import warnings

    gc.collect()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sum(1 for o in gc.get_objects() if isinstance(o, torch.Tensor))


def test_undo_redo_exact_and_redo_branch_dropped(demo):
    s = _session(demo, history=8)
    with pytest.raises(RuntimeError, match="nothing to undo"):
        s.undo()
    s.generate(demo.sketches[0], V0)
    a1, m1 = s.A, s.mesh
    s.generate(demo.sketches[1], V1)
    a2, f2 = s.A, len(s.mesh.faces)
    r = s.undo()
    assert r.kind == "undo" and r.n_views == 1 and torch.equal(s.A, a1)
    np.testing.assert_array_equal(s.mesh.vertices, np.asarray(m1.vertices))
    r = s.redo()
    assert r.kind == "redo" and torch.equal(s.A, a2) and len(r.mesh.faces) == f2
    s.undo()
    s.undo()
    assert s.mesh is None and s.n_views == 0
    assert s.A is None and s.can_redo and not s.can_undo
    s.redo()
    s.generate(demo.sketches[1], View(200.0, 0.0))  # a new step after undo drops the redo branch
    assert not s.can_redo
    with pytest.raises(RuntimeError, match="nothing to redo"):
        s.redo()
    s.reset()
    assert s.A is None and not s.can_undo and not s.can_redo and s.scale == 1.0


def test_a_step_that_fails_midway_leaves_the_session_and_its_history_as_they_were(demo, monkeypatch):
    """An error while an undo / redo restores a state (e.g. out of memory resampling a zoomed tensor), or
    while a step builds the new shape's ray caster, changes nothing: the same state, the same undo and redo
    entries, so that the next undo / redo / step works as if the failed one had not been asked for."""
    import model.render
    import model.session as ms

    s = _session(demo, history=8, resolution=32)
    s.generate(demo.sketches[0], V0)
    s.set_scale(1.5)  # undo / redo to this state resample its base
    scaled_a, scaled_v = s.A, np.array(s.mesh.vertices)
    s.generate(demo.sketches[1], V1)

    def snapshot():
        return (s.A, np.array(s.mesh.vertices), s.scale, s.n_views, s.history_sizes,
                [t["kind"] for t in s.timeline()], s.can_undo, s.can_redo)

    def same(a, b):
        assert a[0] is b[0] and np.array_equal(a[1], b[1]) and a[2:] == b[2:]

    def fail(*args, **kwargs):
        raise MemoryError("out of memory")

    def attempt(fn, where, name):
        before = snapshot()
        with monkeypatch.context() as m:
            m.setattr(where, name, fail)
            with pytest.raises(MemoryError):
                fn()
        same(snapshot(), before)

    attempt(s.undo, ms, "resample_features")
    s.undo()  # works afterwards, to the state it would have reached
    assert s.scale == 1.5 and torch.equal(s.A, scaled_a) and np.array_equal(s.mesh.vertices, scaled_v)
    assert s.history_sizes == (2, 1)
    s.undo()
    attempt(s.redo, ms, "resample_features")
    s.redo()
    assert s.scale == 1.5 and torch.equal(s.A, scaled_a) and s.history_sizes == (2, 1)
    attempt(lambda: s.generate(demo.sketches[1], View(200.0, 20.0)), model.render, "Renderer")
    assert s.can_redo and s.redo().n_views == 2  # the redo branch survived the failed step
    attempt(lambda: s.set_scale(2.0), model.render, "Renderer")
    s.undo()
    assert s.scale == 1.5 and s.reference_sketch(V1).mask.any()  # the ray caster of the shape shown


def _mirrored_volume_iou(mesh):
    from model.metrics import mirror_iou

    return mirror_iou(mesh, 20000)


def test_mirror_makes_the_shape_symmetric_as_an_undoable_step(demo):
    s = _session(demo, history=8)
    assert s.mirror is None and s.set_mirror(None) is None
    s.generate(demo.sketches[0], V0)
    a1, m1 = s.A, s.mesh
    plain = _mirrored_volume_iou(m1)
    assert plain < 0.98  # the demo field at this view is not symmetric
    r = s.set_mirror("mean")
    assert r.kind == "mirror" and s.mirror == "mean" and torch.equal(s.A, a1) and s.can_undo
    assert _mirrored_volume_iou(r.mesh) > 0.99 > plain
    assert s.set_mirror("mean") is None  # nothing to do
    r2 = s.generate(demo.sketches[1], V1)  # later steps extract symmetric shapes
    assert _mirrored_volume_iou(r2.mesh) > 0.99
    s.undo()
    s.undo()  # back before the mirror step: its setting too
    assert s.mirror is None and torch.equal(s.A, a1)
    np.testing.assert_array_equal(s.mesh.vertices, np.asarray(m1.vertices))
    s.redo()
    assert s.mirror == "mean" and _mirrored_volume_iou(s.mesh) > 0.99
    st = s.state_dict()
    assert st["mirror"] == "mean"
    t = _session(demo)
    t.load_state_dict(st)
    assert t.mirror == "mean"
    s.reset()  # a new shape keeps the setting
    assert s.mirror == "mean" and _mirrored_volume_iou(s.generate(demo.sketches[0], V0).mesh) > 0.99
    with pytest.raises(ValueError, match="mirror must be"):
        s.set_mirror("left")
    with pytest.raises(ValueError, match="mirror must be"):
        s.mirror = True


def test_100_steps_stay_within_the_bounded_history():
    small = fit_demo_model(tiny_config(grid=16), "chair", shape_seed=3, steps=100, batch=2048, lr=2e-2)
    s = Session("chair", model=small.model, resolution=32, history=4)
    rng = np.random.default_rng(0)
    sketches = small.sketches
    faces = []
    views = [V0, V1, View(250.0, 30.0)]

    def step(i):
        op = rng.integers(4) if s.A is not None else 0
        if op == 0 or (op == 1 and not s.can_undo) or (op == 2 and not s.can_redo):
            s.generate(sketches[i % 2], views[i % 3])
        elif op == 1:
            s.undo()
        elif op == 2:
            s.redo()
        else:
            s.zoom(1.1 if s.scale < 1.5 else 0.9)
        u, r = s.history_sizes
        assert u + r <= 4
        faces.append(0 if s.mesh is None else len(s.mesh.faces))

    for i in range(10):
        step(i)
    n0, rss0 = _n_tensors(), _rss_mb()
    for i in range(10, 110):
        step(i)
    n1, rss1 = _n_tensors(), _rss_mb()
    # at most history + 1 states, each with one base tensor, plus the current A
    assert n1 <= n0 + 6, (n0, n1)
    assert rss1 - rss0 < 60, (rss0, rss1)
    assert np.mean(np.asarray(faces) > 0) > 0.5  # the states held real meshes


def test_history_zero_keeps_no_states(demo):
    s = _session(demo, history=0, resolution=32)
    s.generate(demo.sketches[0], V0)
    s.generate(demo.sketches[1], V1)
    assert not s.can_undo and s.history_sizes == (0, 0)


# ----------------------------------------------------------------------------------------------
# category, export, state, threads
# ----------------------------------------------------------------------------------------------


def test_switch_category_resets_and_failed_switch_keeps_state(demo, tmp_path, monkeypatch):
    from model import weights

    s = _session(demo)
    s.generate(demo.sketches[0], V0)
    s.set_scale(1.3)
    with pytest.raises(ValueError, match="unknown category"):
        s.switch_category("table")
    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path)  # no bundled weights there
    with pytest.raises(weights.WeightsError, match="does not exist"):
        s.switch_category("airplane")
    assert s.category == "chair" and s.A is not None and s.scale == 1.3 and s.can_undo
    other = GASketch(tiny_config(grid=32))
    s.switch_category("airplane", model=other)
    assert s.category == "airplane" and s.model is other
    assert s.A is None and s.mesh is None and s.n_views == 0 and s.scale == 1.0
    assert not s.can_undo and not s.can_redo
    with pytest.raises(weights.WeightsError, match="does not exist"):
        Session("chair")


@pytest.mark.parametrize("suffix", sorted(EXPORT_FORMATS))
def test_export_round_trips(demo, tmp_path, suffix):
    s = _session(demo, resolution=32)
    s.generate(demo.sketches[0], V0)
    p = s.export(tmp_path / f"shape{suffix.upper() if suffix == '.obj' else suffix}")
    back = trimesh.load(p, force="mesh")
    assert len(back.faces) == len(s.mesh.faces)
    np.testing.assert_allclose(back.bounds, s.mesh.bounds, atol=1e-5)
    np.testing.assert_allclose(back.area, s.mesh.area, rtol=1e-4)
    assert sorted(os.listdir(tmp_path)) == [p.name]  # no temporary file left


def test_export_errors_are_clear_and_leave_nothing(demo, tmp_path):
    s = _session(demo, resolution=32)
    with pytest.raises(ValueError, match="no shape"):
        s.export(tmp_path / "a.obj")
    s.generate(demo.sketches[0], V0)
    with pytest.raises(ValueError, match="unknown format"):
        s.export(tmp_path / "a.xyz")
    with pytest.raises(OSError, match="does not exist"):
        s.export(tmp_path / "missing" / "a.obj")
    (tmp_path / "file").write_text("x")
    with pytest.raises(OSError, match=r"file"):
        s.export(tmp_path / "file" / "a.obj")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.geteuid() != 0:
            with pytest.raises(OSError, match=str(ro / "a.ply")):
                s.export(ro / "a.ply")
            assert os.listdir(ro) == []
    finally:
        ro.chmod(0o700)
    assert sorted(os.listdir(tmp_path)) == ["file", "ro"]


def test_export_options_size_place_orient_smooth_and_refine_the_mesh(demo, tmp_path):
    from model.session import ExportOptions

    s = _session(demo, resolution=32)
    s.generate(demo.sketches[0], V0)
    m0 = s.mesh
    tall = float(m0.bounds[1][1] - m0.bounds[0][1])
    m = s.export_mesh(ExportOptions(height=90, unit="cm", ground=True))
    assert m.bounds[0][1] == pytest.approx(0.0, abs=1e-9) and m.bounds[1][1] == pytest.approx(90.0)
    np.testing.assert_allclose(m.extents, m0.extents * 90 / tall, rtol=1e-9)
    glb = s.export(tmp_path / "a.glb", ExportOptions(height=90, unit="cm"))  # glTF is in metres
    assert trimesh.load(glb, force="mesh").extents[1] == pytest.approx(0.9, rel=1e-5)
    z = s.export_mesh(ExportOptions(z_up=True))
    np.testing.assert_allclose(z.bounds[:, 2], m0.bounds[:, 1], atol=1e-12)  # up is +Z
    np.testing.assert_allclose(z.bounds[:, 1], -m0.bounds[::-1, 2], atol=1e-12)  # the front faces -Y
    # but a .glb stays Y up, as glTF's specification has it (its readers turn it): not lying on its back
    glb_z = trimesh.load(s.export(tmp_path / "z.glb", ExportOptions(height=90, unit="cm", z_up=True)), force="mesh")
    assert glb_z.extents[1] == pytest.approx(0.9, rel=1e-5)
    smooth = s.export_mesh(ExportOptions(smooth=10))
    assert len(smooth.faces) == len(m0.faces) and not np.allclose(smooth.vertices, m0.vertices)
    assert abs(smooth.volume / m0.volume - 1) < 0.1  # Taubin keeps the volume
    fine = s.export_mesh(ExportOptions(resolution=64))
    assert len(fine.faces) > 2 * len(m0.faces) and s.mesh is m0  # extracted again; the session's mesh stays
    np.testing.assert_allclose(fine.bounds, m0.bounds, atol=2.5 / 32)
    assert ExportOptions(resolution=256, smooth=10, height=90, ground=True, z_up=True).describe() == (
        "256\u00b3, smoothed 10x, 90 cm tall, on the ground, Z up")
    assert ExportOptions(height=90, z_up=True).describe(glb=True) == "90 cm tall (written in m), Y up, as glTF is"
    assert ExportOptions(height=1, unit="m").describe(glb=True) == "1 m tall"
    for bad, msg in ((ExportOptions(height=-1), "positive"), (ExportOptions(unit="in"), "unit"),
                     (ExportOptions(smooth=-2), "smoothing"), (ExportOptions(resolution=48), "power of two")):
        with pytest.raises(ValueError, match=msg):
            s.export(tmp_path / "bad.obj", bad)
    assert sorted(os.listdir(tmp_path)) == ["a.glb", "z.glb"]


def test_drop_small_parts_keeps_the_pieces_at_least_that_share_of_the_largest(demo):
    from model.session import ExportOptions, drop_small_parts

    big = trimesh.creation.icosphere(3, radius=0.3)
    mid = trimesh.creation.icosphere(3, radius=0.12)  # area share (0.12 / 0.3)^2 = 0.16
    speck = trimesh.creation.icosphere(1, radius=0.02)  # 0.0044
    mid.apply_translation((0.5, 0, 0))
    speck.apply_translation((0, 0.5, 0))
    m = trimesh.util.concatenate([big, mid, speck])
    assert len(drop_small_parts(m, 0.0).faces) == len(m.faces)
    kept = drop_small_parts(m, 0.05)
    assert len(kept.faces) == len(big.faces) + len(mid.faces) and kept.is_watertight
    assert kept.bounds[1][1] == pytest.approx(0.3, abs=0.01)  # the speck above is gone
    only = drop_small_parts(m, 0.2)
    assert len(only.faces) == len(big.faces) and len(only.vertices) == len(big.vertices)
    # on a session's shape: the pieces it keeps, and the option's words and checks
    s = _session(demo, resolution=32)
    s.generate(demo.sketches[0], V0)
    n = len(s.mesh.faces)
    out = s.export_mesh(ExportOptions(min_part=0.5))
    assert 0 < len(out.faces) <= n and s.mesh is not None and len(s.mesh.faces) == n
    assert ExportOptions(min_part=0.05).describe() == "pieces under 5% of the largest dropped"
    with pytest.raises(ValueError, match="smallest piece"):
        ExportOptions(min_part=0.9).check()


def test_the_size_of_the_pieces_kept_is_known_without_dropping_them():
    """``kept_extents(piece_bounds(mesh), f)`` (what the app's status bar shows) is the size of
    ``drop_small_parts(mesh, f)`` (what Export writes), specks above and beside the shape or not."""
    from model.session import drop_small_parts, kept_extents, piece_bounds

    body = trimesh.creation.box(extents=(0.4, 0.6, 0.3))
    speck = trimesh.creation.icosphere(1, radius=0.01)
    speck.apply_translation((0.0, 0.4, 0.0))  # above the shape: it sets the whole mesh's height
    leg = trimesh.creation.box(extents=(0.05, 0.3, 0.05))
    leg.apply_translation((0.3, -0.4, 0.1))  # a piece apart, of a tenth of the body's area or so
    mesh = trimesh.util.concatenate([body, speck, leg])
    pieces = piece_bounds(mesh)
    assert len(pieces) == 3 and pieces[0][0] == pytest.approx(body.area) and pieces[-1][0] == pytest.approx(speck.area)
    for f in (0.0, 0.001, 0.01, 0.05, 0.5):
        np.testing.assert_allclose(kept_extents(pieces, f), drop_small_parts(mesh, f).extents, atol=1e-12)
    assert kept_extents(pieces, 0.01)[1] == pytest.approx(0.6 / 2 + 0.55) and kept_extents(pieces, 0.5)[1] == 0.6
    assert piece_bounds(trimesh.Trimesh()) == () and kept_extents((), 0.1) is None


def test_state_dict_round_trip(demo, tmp_path):
    s = _session(demo)
    s.generate(demo.sketches[0], V0)
    s.set_scale(1.25)
    torch.save(s.state_dict(), tmp_path / "s.pt")
    d = torch.load(tmp_path / "s.pt", weights_only=True)
    t = _session(demo)
    t.load_state_dict(d)
    assert torch.equal(t.A, s.A) and t.scale == 1.25 and t.n_views == 1 and not t.can_undo
    np.testing.assert_array_equal(t.mesh.faces, s.mesh.faces)
    np.testing.assert_allclose(t.mesh.vertices, s.mesh.vertices)
    t.set_scale(1.0)
    assert torch.equal(t.A, s.A_unscaled)
    d2 = dict(d, category="airplane")
    with pytest.raises(ValueError, match="switch_category"):
        t.load_state_dict(d2)
    t.load_state_dict(_session(demo).state_dict())
    assert t.A is None and t.mesh is None


def test_concurrent_use_is_refused(demo):
    s = _session(demo, resolution=32)
    s.generate(demo.sketches[0], V0)
    errors = []
    with s._lock:  # as if a step were running on the worker thread
        t = threading.Thread(target=lambda: errors.append(pytest.raises(RuntimeError, s.undo)))
        t.start()
        t.join()
    assert errors and "two threads" in str(errors[0].value)
    s.undo()  # and the owner thread still can


def test_extraction_stays_in_the_shapes_sphere_unless_zoomed():
    """Shapes are normalized into the sphere of radius 0.5: coarse-to-fine extraction does not
    decode the cube's corners (a floater there is dropped), dense extraction sees everything, and
    a zoom widens the sphere."""
    net = OracleNet("min")
    s = Session("chair", model=net, resolution=64)
    corner = _box((0.38, -0.38, -0.38), (0.12, 0.12, 0.12))  # all of it beyond radius 0.55
    _, sk, dp = _maps(trimesh.util.concatenate([P, corner]))
    net.queue = [dp]
    s.generate(sk, VE)
    assert s.clip_radius() == pytest.approx(0.5 + 1.5 / 32) and s.clip_radius(2.0) is None
    c2f, dense = s.extraction(), s.extraction(dense=True)
    i, j = int(round((0.38 + 0.5) * 64)), int(round((-0.38 + 0.5) * 64))  # corner grid [ix, iy, iz]
    assert dense.values[i, j, j] > 0.5 and c2f.values[i, j, j] < 0.5
    assert c2f.evaluated < 0.25 * dense.evaluated
    assert _contains(s.mesh, P_CENTER) and not _contains(s.mesh, (0.38, -0.38, -0.38))
    s.clip_to_sphere = False
    assert s.extraction().values[i, j, j] > 0.5


def test_extraction_rule_per_level_and_bad_values():
    from model.extract import DEFAULT_RULE, Rule

    r = Rule(band=(0.45, 0.3, 0.15), band_gap=(0, 0, 1))
    assert r.arguments(128) == {"res": 128, "base": 16, "margin": (0, 0, 0), "band": (0.45, 0.3, 0.15),
                                "gap": (0, 0, 1)}
    assert r.arguments(64)["band"] == (0.45, 0.15)  # 16 -> 32 -> 64: coarsest, finest
    assert r.arguments(256)["band"] == (0.45, 0.3, 0.3, 0.15)
    assert Rule(base_resolution=32, margin=1).arguments(128)["margin"] == (1, 0)
    assert Rule(band=0.2).band == (0.2, 0.2, 0.2) and Rule(**r.settings()) == r
    assert Session("chair", model=OracleNet("min")).rule == DEFAULT_RULE
    for bad in ({"band": 0.5}, {"band": (0.1, 0.2)}, {"band_gap": -1}, {"base_resolution": 2}, {"margin": -1}):
        with pytest.raises(ValueError, match="band|base_resolution"):
            Rule(**bad)


def test_later_depth_modes_pick_t_t_star_or_both_for_later_views(demo, monkeypatch):
    seen = {}
    for mode in ("reference", "sketch", "silhouette"):
        s = _session(demo)
        s.later_depth = mode
        calls = seen[mode] = []
        for name in ("depth", "depth_in_silhouette"):
            orig = getattr(s.model, name)

            def spy(*a, _orig=orig, _name=name, _calls=calls, **kw):
                _calls.append((_name, kw.get("ref_depth") is not None or _name == "depth_in_silhouette"))
                return _orig(*a, **kw)

            monkeypatch.setattr(s.model, name, spy)
        s.generate(demo.sketches[0], V0)
        s.generate(demo.sketches[1], V1)
        monkeypatch.undo()
    # the first view always uses t; later ones t*, t, or t's silhouette with t*'s depths
    assert seen["reference"] == [("depth", False), ("depth", True)]
    assert seen["sketch"] == [("depth", False), ("depth", False)]
    assert seen["silhouette"] == [("depth", False), ("depth_in_silhouette", True)]
    s = _session(demo)
    with pytest.raises(ValueError, match="later_depth"):
        s.later_depth = "bogus"
    assert s.later_depth == demo.model.cfg.later_depth == "reference"  # the weights' own by default
    s.model.cfg = s.model.cfg.replace(later_depth="silhouette")
    try:
        assert s.later_depth == "silhouette"
        s.later_depth = "sketch"
        assert s.later_depth == "sketch"
        s.later_depth = None  # back to the weights' own
        assert s.later_depth == "silhouette"
    finally:
        s.model.cfg = s.model.cfg.replace(later_depth="reference")


def test_depth_in_silhouette_is_t_star_inside_t_s_silhouette(demo):
    from model.nets.common import as_cameras

    m = demo.model
    S = torch.from_numpy(demo.sketches[1]).view(1, 1, IMG, IMG)
    ref = torch.ones(1, 1, IMG, IMG)
    with torch.inference_mode():
        D = m.depth_in_silhouette(S, [V1], ref)
        Dt = m.depth(S, [V1], hard=True)
        raw = m.s2d_ref(S, as_cameras([V1]).vectors, ref, return_raw=True)[2]
    inside = Dt < 1.0
    assert inside.any() and (~inside).any()
    assert torch.equal(D[~inside], torch.ones_like(D[~inside]))
    torch.testing.assert_close(D[inside], raw[inside].float())


def test_about_names_the_weights_device_precision_and_settings(demo, tmp_path):
    from model.recording import weights_identity
    from model.weights import load_model, save_bundle

    demo_bundle = save_bundle(tmp_path / "tiny.pt", demo.model.state_dict(), demo.model.cfg.to_dict(),
                              {"note": "test demo model"})
    model, desc = load_model(demo_bundle)
    s = Session("chair", model=model, resolution=32)
    s.description = desc
    n = torch.get_num_threads()
    rows = dict(s.about(weights_identity(demo_bundle)))
    assert rows["weights"].startswith("tiny.pt (sha256 ") and rows["path"] == str(demo_bundle.resolve())
    assert rows["note"] == "test demo model"
    assert rows["device"] == f"cpu, {'bf16 autocast' if s.bf16 else 'fp32'}, {n} torch thread{'s' if n != 1 else ''}"
    assert rows["grid"] == "32\u00b3 features, meshes at 32\u00b3" and rows["later views' depth"] == s.later_depth
    s.use_bf16(False)
    s.later_depth = "sketch"
    rows = dict(s.about(None))
    assert "fp32" in rows["device"] and rows["later views' depth"] == "sketch"
    assert rows["weights"] == "unknown weights" and "path" not in rows
    assert rows["network"].startswith(f"ours, {len(model.state_dict())} tensors, ")


def test_timeline_lists_the_reachable_states_and_goto_moves_along_it(demo):
    s = _session(demo)
    assert s.timeline() == [{"kind": "empty", "view": None, "n_views": 0, "scale": 1.0, "mirror": None,
                             "current": True}]
    s.generate(demo.sketches[0], V0)
    s.generate(demo.sketches[1], V1)
    s.set_scale(1.2)
    t = s.timeline()
    assert [e["kind"] for e in t] == ["empty", "first", "refine", "scale"] and t[-1]["current"]
    assert t[1]["view"] == V0.as_tuple() and t[2]["view"] == V1.as_tuple() and t[3]["scale"] == 1.2
    meshes = {}
    for i in (1, 2):
        s.goto(i)
        meshes[i] = np.array(s.mesh.vertices)
    assert s.n_views == 2 and [e["current"] for e in s.timeline()] == [False, False, True, False]
    calls = []
    res = s.goto(0, step=lambda which: calls.append(which) or getattr(s, which)())
    assert calls == ["undo", "undo"] and res.kind == "undo" and s.mesh is None and s.n_views == 0
    s.goto(3)
    assert s.scale == 1.2 and s.goto(3) is None
    s.goto(1)
    np.testing.assert_array_equal(s.mesh.vertices, meshes[1])  # exact, as undo is
    with pytest.raises(IndexError, match="states 0 to 3"):
        s.goto(4)
    s.generate(demo.sketches[1], V1)  # a new step drops the redo branch
    assert [e["kind"] for e in s.timeline()] == ["empty", "first", "refine"]


def test_saving_or_exporting_under_a_file_says_it_is_a_file_not_a_missing_folder(demo, tmp_path):
    """A path whose folder is a file was refused with "the folder X does not exist", X there for all to see (the
    export, the session file, reconstruct's -o): now the message says X is a file, not a folder."""
    from model.recording import write_session

    s = _session(demo, resolution=32)
    s.generate(demo.sketches[0], V0)
    (tmp_path / "notes").write_text("x")
    for write in (lambda p: s.export(p / "a.obj"), lambda p: write_session(p / "s.zip", {}, {}),
                  lambda p: write_session(p / "s", {}, {})):
        with pytest.raises(OSError) as e:
            write(tmp_path / "notes")
        assert "notes is a file, not a folder" in str(e.value) and "does not exist" not in str(e.value)
        with pytest.raises(OSError, match="the folder .*missing does not exist"):
            write(tmp_path / "missing")
