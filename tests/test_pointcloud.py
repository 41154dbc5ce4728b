"""Sketch-guided point-cloud completion (paper Sec. 6.1): readers and checks, voxelization in the
lifting volume's layout, simulated scans, the completion model (init from a sketch model),
training, the session, the reconstruct CLI, session files and eval-completion."""

import json

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F
import trimesh

from model.cameras import IMG, View, camera_frame, frames_tensor, grid_points, training_views
from model.data import store
from model.nets import GASketch, Lifting, tiny_config, transfer_weights
from model.pointcloud import (
    PointCloudError,
    check_points,
    npy_bytes,
    read_points,
    simulate_scan,
    voxelize,
)
from model.session import NO_POINTS, Session

V0, V1 = View(30.0, 15.0), View(120.0, 15.0)
VIEWS = training_views()


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


def _cloud(n=400, seed=0, lo=-0.3, hi=0.3):
    return np.random.default_rng(seed).uniform(lo, hi, (n, 3)).astype(np.float32)


# ----------------------------------------------------------------------------------------------
# readers and checks
# ----------------------------------------------------------------------------------------------


def test_readers_ply_xyz_txt_npy(tmp_path):
    p = _cloud(200)
    trimesh.PointCloud(p).export(tmp_path / "a.ply")
    got, notes = read_points(tmp_path / "a.ply")
    assert got.dtype == np.float32 and got.shape == (200, 3) and notes == []
    np.testing.assert_allclose(got, p, atol=1e-6)
    trimesh.creation.box(extents=(0.4, 0.4, 0.4)).export(tmp_path / "mesh.ply")
    got, notes = read_points(tmp_path / "mesh.ply")
    assert got.shape == (8, 3) and "mesh" in notes[0]
    cols = np.hstack([p, np.ones((200, 3))])  # x y z nx ny nz
    (tmp_path / "a.xyz").write_text("# a scan\n" + "\n".join(" ".join(f"{v:.7f}" for v in r) for r in cols) + "\n")
    got, notes = read_points(tmp_path / "a.xyz")
    np.testing.assert_allclose(got, p, atol=1e-6)
    assert notes == ["used the first 3 of 6 columns"]
    (tmp_path / "a.txt").write_text("\n".join(",".join(f"{v:.7f}" for v in r) for r in p))
    np.testing.assert_allclose(read_points(tmp_path / "a.txt")[0], p, atol=1e-6)
    np.save(tmp_path / "a.npy", p.astype(np.float64))
    np.testing.assert_array_equal(read_points(tmp_path / "a.npy")[0], p)


def test_a_z_up_cloud_is_turned_into_the_shapes_frame_as_a_z_up_mesh_is(tmp_path):
    """``read_points(..., up="z")``: (x, y, z) -> (x, z, -y), the importer's turn, for every format; the
    top of a Z-up cloud ends on +Y; points outside the cube still dropped after the turn."""
    from model.shapes.importer import Z_UP_TO_Y_UP

    p = _cloud(200)
    np.save(tmp_path / "a.npy", p)
    trimesh.PointCloud(p).export(tmp_path / "a.ply")
    (tmp_path / "a.xyz").write_text("\n".join(" ".join(f"{v:.7f}" for v in r) for r in p))
    want = p @ Z_UP_TO_Y_UP.T
    for name in ("a.npy", "a.ply", "a.xyz"):
        got, notes = read_points(tmp_path / name, up="z")
        np.testing.assert_allclose(got, want, atol=1e-6)
        np.testing.assert_allclose(read_points(tmp_path / name, up="Y")[0], p, atol=1e-6)  # case-blind
    top = np.array([[0.0, 0.0, 0.45], [0.1, 0.2, 0.0]])  # the highest point of a Z-up cloud, and one in front
    np.save(tmp_path / "top.npy", top)
    got = read_points(tmp_path / "top.npy", up="z")[0]
    np.testing.assert_allclose(got, [[0.0, 0.45, 0.0], [0.1, 0.0, -0.2]], atol=1e-7)
    np.save(tmp_path / "out.npy", np.array([[0.0, 0.0, 0.7], [0.1, 0.1, 0.1]]))
    got, notes = read_points(tmp_path / "out.npy", up="z")
    assert len(got) == 1 and notes == ["dropped 1 of 2 points outside the unit cube [-0.5, 0.5]^3"]
    with pytest.raises(PointCloudError, match="unknown up axis 'x'"):
        read_points(tmp_path / "a.npy", up="x")
    np.save(tmp_path / "flat.npy", np.zeros((5, 2)))  # a wrong shape is still named as such
    with pytest.raises(PointCloudError, match=r"\(N, 3\)"):
        read_points(tmp_path / "flat.npy", up="z")


@pytest.mark.parametrize(
    "name, content, match",
    [
        ("missing.ply", None, "no such file"),
        ("a.obj", b"v 0 0 0\n", "unknown format '.obj'"),
        ("broken.ply", b"ply\nformat garbage\n", "not a readable PLY"),
        ("noise.ply", bytes(range(256)) * 4, "not a readable PLY"),
        ("words.xyz", b"0.1 0.2 0.3\nx y z\n", r"words.xyz: line 2 is not numbers \('x y z'\)"),  # not a header
        ("two.xyz", b"0.1 0.2\n0.3 0.4\n", "2 column"),
        # ragged rows said numpy's 'the number of columns changed from 3 to 2 at row 2; use `usecols`...'
        ("ragged.txt", b"0.1 0.2 0.3\n0.1 0.2\n", r"ragged.txt: line 2 has 2 number\(s\) where line 1 has 3"),
        ("empty.xyz", b"# nothing\n", "empty"),
        # a PLY of no vertices said 'holds no single point set' of a cloud that is just empty
        ("empty.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                      b"property float z\nend_header\n", r"empty \(no points\)"),
        ("nan.xyz", b"0.1 0.2 0.3\nnan 0 0\n", "NaN or infinite"),
        ("far.xyz", b"10 10 10\n11 12 13\n", "none of the 2 points"),
        ("garbage.npy", b"not an npy file", "not a readable .npy"),
        ("zipped.npy", b"PK\x03\x04 not an archive", "not a readable .npy"),  # np.load reads "PK" as an .npz
    ],
)
def test_reader_errors_are_clear(tmp_path, name, content, match):
    if content is not None:
        (tmp_path / name).write_bytes(content)
    with pytest.raises(PointCloudError, match=match) as e:
        read_points(tmp_path / name)
    assert isinstance(e.value, ValueError) and name in str(e.value)


def test_text_clouds_skip_a_header_line_and_name_the_first_bad_line(tmp_path):
    """A first line of words ("x y z", "X,Y,Z") is a header, skipped (it was refused); comment lines
    before it too. A ragged row (2 or 4 numbers among rows of 3) or a line of words after the first
    point names its line number, in one line (it was numpy's raw message)."""
    p = _cloud(5)
    rows = [" ".join(f"{v:.7f}" for v in r) for r in p]
    for name, text in [("a.xyz", "x y z\n" + "\n".join(rows)),
                       ("a.csv", "X,Y,Z\n" + "\n".join(r.replace(" ", ",") for r in rows) + "\n"),
                       ("a.txt", "# scanner export\n// units: m\n\nx y z  # columns\n" + "\n".join(rows))]:
        (tmp_path / name).write_text(text)
        got, notes = read_points(tmp_path / name)
        np.testing.assert_allclose(got, p, atol=1e-6)
        assert len(notes) == 1 and notes[0].startswith("skipped the header line ")
    (tmp_path / "plain.xyz").write_text("# a comment\n" + "\n".join(rows))
    assert read_points(tmp_path / "plain.xyz")[1] == []  # no header: no note
    for name, bad, match in [
        ("two.xyz", "0.1 0.2", "line 5 has 2 number(s) where line 2 has 3"),
        ("four.xyz", "0.1 0.2 0.3 0.4", "line 5 has 4 number(s) where line 2 has 3"),
        ("words.xyz", "x y z", "line 5 is not numbers ('x y z')"),
        ("csv.csv", "0.1,0.2,abc", "line 5 is not numbers ('0.1,0.2,abc')"),
    ]:
        (tmp_path / name).write_text("x y z\n" + "\n".join(rows[:3] + [bad] + rows[3:]) + "\n")
        with pytest.raises(PointCloudError) as e:
            read_points(tmp_path / name)
        msg = str(e.value)
        assert msg == f"cannot read the point cloud {tmp_path / name}: {msg.split(': ', 1)[1]}" and match in msg, msg
        assert "\n" not in msg and "usecols" not in msg and "row" not in msg
    (tmp_path / "hdr2.xyz").write_text("x y z\nnx ny nz\n" + "\n".join(rows))  # one header line only
    with pytest.raises(PointCloudError, match="line 2 is not numbers"):
        read_points(tmp_path / "hdr2.xyz")


def test_npy_shapes_pickles_and_outside_points(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros((5, 2)))
    with pytest.raises(PointCloudError, match=r"\(N, 3\).*\(5, 2\)"):
        read_points(tmp_path / "flat.npy")
    np.save(tmp_path / "obj.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(PointCloudError, match="not a readable .npy"):
        read_points(tmp_path / "obj.npy")
    np.savez(tmp_path / "many.npz", a=np.zeros((5, 3)))
    (tmp_path / "many.npz").rename(tmp_path / "many.npy")
    with pytest.raises(PointCloudError, match="an .npz archive, not a .npy array"):
        read_points(tmp_path / "many.npy")
    np.save(tmp_path / "none.npy", np.zeros((0, 3)))
    with pytest.raises(PointCloudError, match="empty"):
        read_points(tmp_path / "none.npy")
    with pytest.raises(PointCloudError, match="numbers"):
        check_points(np.array([["a", "b", "c"]]))
    # outside the unit cube: dropped and counted, never rescaled
    p = np.array([[0.1, 0.2, 0.3], [0.6, 0.0, 0.0], [0.5, -0.5, 0.5], [0.0, 0.0, -0.51]], np.float32)
    got, notes = check_points(p)
    np.testing.assert_array_equal(got, p[[0, 2]])
    assert notes == ["dropped 2 of 4 points outside the unit cube [-0.5, 0.5]^3"]
    assert npy_bytes(got).startswith(b"\x93NUMPY")


# ----------------------------------------------------------------------------------------------
# voxelization: the lifting volume's (Z, Y, X) layout
# ----------------------------------------------------------------------------------------------


def test_voxelize_known_answer_in_the_lifted_tensor_layout():
    n = 16
    cells = [(3, 7, 12), (0, 0, 0), (15, 2, 9)]  # (k, j, i) = (z, y, x)
    centres = grid_points(n)
    pts = np.stack([centres[c] for c in cells])
    vol = voxelize(pts, n)
    assert vol.shape == (n, n, n) and vol.dtype == np.float32 and vol.sum() == len(cells)
    for c in cells:
        assert vol[c] == 1.0
    k, j, i = cells[0]
    np.testing.assert_allclose(pts[0], [(i + 0.5) / n - 0.5, (j + 0.5) / n - 0.5, (k + 0.5) / n - 0.5])
    # the lifting encoder's X: channel 3 is the cloud, at the flat index of the cell whose centre
    # the encoder projects (the same cell-centre list), and its z channel is that centre's depth
    lift = Lifting(grid=n, out_channels=4, in_extra=1, use_channels_last=False)
    v = View(40.0, 20.0)
    x = lift.sample(torch.zeros(1, 1, IMG, IMG), torch.ones(1, 1, IMG, IMG), frames_tensor([v]),
                    torch.from_numpy(vol)[None, None])
    assert x.shape == (1, 4, n, n, n) and torch.equal(x[0, 3], torch.from_numpy(vol))
    flat = np.flatnonzero(x[0, 3].reshape(-1).numpy())
    want = sorted(int(np.flatnonzero((lift.points.numpy() == p).all(1))[0]) for p in pts)
    assert flat.tolist() == want
    back = camera_frame(v)[2]
    assert float(x[0, 2, k, j, i]) == pytest.approx(0.5 - float(pts[0] @ back), abs=1e-6)
    # grid_sample at 2 p (align_corners=False) reads the occupied cell's value exactly
    g = torch.from_numpy(2.0 * pts).view(1, 1, 1, -1, 3).float()
    s = F.grid_sample(torch.from_numpy(vol)[None, None], g, mode="nearest", align_corners=False)
    assert s.reshape(-1).tolist() == [1.0, 1.0, 1.0]


def test_voxelize_cell_edges_and_outside_points():
    n = 8
    vol = voxelize(np.array([[-0.5 + 1 / n, -0.5, 0.5], [0.7, 0.0, 0.0], [0.5, 0.5, 0.5]]), n)
    assert vol[n - 1, 0, 1] == 1.0  # x on a cell edge goes to the upper cell; z = 0.5 to the last
    assert vol[n - 1, n - 1, n - 1] == 1.0 and vol.sum() == 2.0  # the outside point is ignored


# ----------------------------------------------------------------------------------------------
# simulated scans
# ----------------------------------------------------------------------------------------------


def _near_surface(mesh, pts):
    from scipy.spatial import cKDTree

    surf, _ = trimesh.sample.sample_surface(mesh, 200_000, seed=0)
    return cKDTree(surf).query(pts)[0]


def test_simulate_scan_points_lie_on_the_visible_surface(tiny_data):
    mesh = store.load_mesh(tiny_data, "s0")  # the 0.5 x 0.3 x 0.4 box
    views = store.Views(tiny_data, "s0")
    idx = [7, 50]
    depths, vs = [views.depth(i) for i in idx], [VIEWS[i] for i in idx]
    rng = np.random.default_rng(0)
    exact = simulate_scan(depths, vs, rng, noise=0.0, holes=(0, 0), n_points=10**9)
    assert exact.dtype == np.float32 and len(exact) == sum(int((d < 1).sum()) for d in depths)
    assert _near_surface(mesh, exact).max() < 0.006
    # from one view only the front faces are seen: no point on the far side of the box
    front = simulate_scan(depths[:1], vs[:1], rng, noise=0.0, holes=(0, 0), n_points=10**9)
    back = camera_frame(vs[0])[2]
    half = np.array([0.25, 0.15, 0.2])
    axis = np.argmin(np.abs(half - np.abs(front)), 1)  # the face each point lies on
    normal = np.zeros_like(front)
    normal[np.arange(len(front)), axis] = np.sign(front[np.arange(len(front)), axis])
    assert ((normal @ back) > 0).mean() > 0.99  # faces turned toward the camera (edges aside)
    noisy = simulate_scan(depths, vs, np.random.default_rng(1), noise=0.005, n_points=3000)
    assert len(noisy) == 3000
    d = _near_surface(mesh, noisy)
    assert 0.002 < np.median(d) < 0.01 and d.max() < 0.05
    again = simulate_scan(depths, vs, np.random.default_rng(1), noise=0.005, n_points=3000)
    np.testing.assert_array_equal(noisy, again)  # seeded
    holed = simulate_scan(depths, vs, np.random.default_rng(2), noise=0.0, holes=(3, 3), hole_radius=(0.08, 0.08),
                          n_points=10**9)
    assert len(holed) < 0.97 * len(exact)
    assert simulate_scan([np.ones((IMG, IMG))], [V0], rng).shape == (0, 3)
    with pytest.raises(ValueError, match="one view per depth map"):
        simulate_scan(depths, vs[:1], rng)


def test_dataset_yields_clouds_and_keeps_the_sketch_stream(tiny_data):
    from model.data.dataset import MultiViewShapes

    plain = MultiViewShapes(tiny_data, "train", n_views=2, n_points=64, seed=3)
    cloud = MultiViewShapes(tiny_data, "train", n_views=2, n_points=64, seed=3, cloud_grid=16)
    assert "cloud" not in plain[0]
    blank_sketch = empty_cloud = 0
    total = 0
    for epoch in range(20):
        plain.set_epoch(epoch)
        cloud.set_epoch(epoch)
        for k in range(len(plain)):
            a, b = plain[k], cloud[k]
            assert b["cloud"].shape == (1, 16, 16, 16) and b["cloud"].dtype == torch.float32
            assert set(torch.unique(b["cloud"]).tolist()) <= {0.0, 1.0}
            assert torch.equal(a["views"], b["views"]) and torch.equal(a["points"], b["points"])
            assert torch.equal(a["occ"], b["occ"]) and torch.equal(a["depth"], b["depth"])
            if not b["sketch"].any():
                blank_sketch += 1
                assert b["cloud"].any()
            else:
                assert torch.equal(a["sketch"], b["sketch"])
                empty_cloud += int(not b["cloud"].any())
            total += 1
    assert 0.08 < blank_sketch / total < 0.35 and 0.02 < empty_cloud / total < 0.22


# ----------------------------------------------------------------------------------------------
# the completion model: initialised from a sketch model
# ----------------------------------------------------------------------------------------------


def _outputs(model, extra=None, seed=0):
    if extra is None and model.cfg.lift_extra_channels:
        n = model.cfg.grid
        extra = torch.zeros(1, 1, n, n, n)
    g = torch.Generator().manual_seed(seed)
    sk = (torch.rand(1, 1, IMG, IMG, generator=g) > 0.97).float()
    pts = torch.rand(1, 500, 3, generator=g) - 0.5
    with torch.no_grad():
        d0 = model.depth(sk, V0)
        a = model.lift(sk, d0, V0, extra)
        d1 = model.depth(sk, V1, ref_depth=d0)
        a = model.aggregate(a, model.lift(sk, d1, V1, extra), n_prev=1)
        return model.decode(model.encode(a), pts)


def test_transfer_weights_makes_an_identical_completion_model():
    torch.manual_seed(0)
    sketch = GASketch(tiny_config()).eval()
    comp = GASketch(tiny_config(lift_extra_channels=1))
    rep = transfer_weights(comp, sketch.state_dict())
    comp.eval()
    assert rep["grown"] == ["lifting.conv_0.weight"] and rep["copied"] == len(sketch.state_dict()) - 1
    w = comp.lifting.conv_0.weight
    assert w.shape[1] == 4 and torch.equal(w[:, :3], sketch.lifting.conv_0.weight) and not w[:, 3].any()
    want = _outputs(sketch)
    n = comp.cfg.grid
    empty = torch.zeros(1, 1, n, n, n)
    full = torch.from_numpy(voxelize(_cloud(), n))[None, None]
    for extra in (empty, full):  # zero init: the same model whatever the cloud holds
        torch.testing.assert_close(_outputs(comp, extra), want, rtol=1e-5, atol=1e-6)
    comp.lifting.conv_0.weight.data[:, 3] = 0.5  # once trained, the cloud matters
    assert (_outputs(comp, full) - want).abs().max() > 1e-4
    with pytest.raises(ValueError, match="mismatched: ifnet"):
        transfer_weights(GASketch(tiny_config(decoder_hidden=16)), sketch.state_dict())
    with pytest.raises(ValueError, match="missing: s2d"):
        transfer_weights(comp, {k: v for k, v in sketch.state_dict().items() if not k.startswith("s2d_ref")})


def test_init_from_a_run_checkpoint_or_a_bundle(tmp_path):
    from model.train import init_from_weights
    from model.trainutil import save_checkpoint
    from model.weights import load_model, save_bundle

    torch.manual_seed(1)
    sketch = GASketch(tiny_config()).eval()
    run = tmp_path / "run"
    save_checkpoint(run / "model.pt", model=sketch.state_dict(), net_config=sketch.cfg.to_dict(), stage="agg",
                    stage_steps={"agg": 1}, category="chair")
    want = _outputs(sketch)
    for src in (run, run / "model.pt"):
        comp = GASketch(tiny_config(lift_extra_channels=1))
        init_from_weights(comp, src)
        torch.testing.assert_close(_outputs(comp.eval()), want, rtol=1e-5, atol=1e-6)
    b = save_bundle(tmp_path / "w.pt", sketch.state_dict(), sketch.cfg.to_dict(), {})
    comp = GASketch(tiny_config(lift_extra_channels=1))
    init_from_weights(comp, b)
    torch.testing.assert_close(_outputs(comp.eval()), _outputs(load_model(b)[0]), rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="differs in ngf"):
        init_from_weights(GASketch(tiny_config(ngf=4, lift_extra_channels=1)), b)
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="neither a weights bundle"):
        init_from_weights(comp, tmp_path / "junk.pt")
    with pytest.raises(FileNotFoundError):
        init_from_weights(comp, tmp_path / "nothing")


def test_completion_training_two_steps_single_and_agg(tiny_data, tmp_path):
    from model.train import TrainConfig, train
    from model.trainutil import save_checkpoint

    torch.manual_seed(2)
    sketch = GASketch(tiny_config())
    src = tmp_path / "sketch" / "model.pt"
    save_checkpoint(src, model=sketch.state_dict(), net_config=sketch.cfg.to_dict(), stage="agg",
                    stage_steps={}, category="chair")
    out = tmp_path / "completion"
    cfg = TrainConfig(category="chair", data=(str(tiny_data),), out=str(out), stages=("single", "agg"), steps=(2, 2),
                      batch=2, n_points=256, log_every=1, bf16=False, init_from=str(src.parent),
                      net=tiny_config(lift_extra_channels=1).to_dict())
    res = train(cfg)
    assert res["single"]["steps"] == 2 and res["agg"]["steps"] == 2
    conf = json.loads((out / "config.json").read_text())
    assert conf["init_from"] == str(src.parent) and conf["net"]["lift_extra_channels"] == 1
    ck = torch.load(out / "model.pt", weights_only=True)
    w = ck["model"]["lifting.conv_0.weight"]
    assert w.shape[1] == 4 and w[:, 3].abs().sum() > 0  # the cloud channel trained in "single"
    for k, v in sketch.state_dict().items():  # Sketch2Depth came from the sketch model, untouched
        if k.startswith(("s2d_first.", "s2d_ref.")):
            assert torch.equal(ck["model"][k], v), k
    for stage in ("single", "agg"):
        rows = (out / f"{stage}.csv").read_text().strip().splitlines()
        assert len(rows) == 3 and np.isfinite(float(rows[-1].split(",")[2]))
    # resuming does not initialise again
    res = train(TrainConfig(**dict(cfg.__dict__, steps=(2, 3))))
    assert res["single"].get("resumed") and res["agg"]["steps"] == 3


# ----------------------------------------------------------------------------------------------
# the session
# ----------------------------------------------------------------------------------------------


def _scan_of_demo(demo, views=(View(200.0, 10.0),), seed=0):
    from model.render import render

    return simulate_scan([render(demo.shape, v).depth for v in views], list(views), np.random.default_rng(seed))


def test_session_set_points_conditions_every_step(demo, completion_demo):
    s = Session("chair", model=completion_demo, resolution=32)
    assert s.takes_points and s.points is None
    s.generate(demo.sketches[0], V0)
    a_plain = s.A.clone()
    s.generate(demo.sketches[1], V1)
    a2_plain = s.A.clone()
    cloud = _scan_of_demo(demo)
    t = Session("chair", model=completion_demo, resolution=32, points=cloud)
    assert t.points.shape == cloud.shape and not t.points.flags.writeable
    t.generate(demo.sketches[0], V0)
    assert not torch.equal(t.A, a_plain)  # the first sketch sees the cloud
    t.generate(demo.sketches[1], V1)
    assert not torch.equal(t.A, a2_plain)  # and the next one
    mask = np.zeros((IMG, IMG), bool)
    mask[150:, 40:220] = True
    assert t.generate(demo.sketches[0], V0, mask).kind == "edit"
    # with the cloud cleared the steps are the sketch-only ones again
    t.reset()
    assert t.points is None
    t.generate(demo.sketches[0], V0)
    assert torch.equal(t.A, a_plain)
    # a blank sketch: an error without a cloud, cloud-only completion with one
    blank = np.zeros((IMG, IMG), np.float32)
    with pytest.raises(ValueError, match="sketch is empty"):
        t.generate(blank, V1)
    t.set_points(cloud)
    assert t.generate(blank, V1).kind == "refine"
    # the cloud follows the zoom: voxelized from points * scale
    vol = t._cloud_volume(1.5)
    assert torch.equal(vol[0, 0], torch.from_numpy(voxelize(cloud * 1.5, t.grid)))
    assert t.set_points(None) == [] and t.points is None


def test_set_points_on_sketch_weights_errors_clearly(demo):
    s = Session("chair", model=demo.model, resolution=32)
    assert not s.takes_points
    with pytest.raises(ValueError, match="do not take a point cloud; use completion weights") as e:
        s.set_points(_cloud())
    assert str(e.value) == NO_POINTS
    s.set_points(None)  # clearing is always fine
    with pytest.raises(PointCloudError, match="NaN"):
        Session("chair", model=GASketch(tiny_config(lift_extra_channels=1)), points=np.full((3, 3), np.nan))


# ----------------------------------------------------------------------------------------------
# reconstruct --points, session files, eval-completion
# ----------------------------------------------------------------------------------------------


def _run_cli(argv):
    from model.cli import main

    return main([str(a) for a in argv])


def test_reconstruct_with_points(demo, completion_bundle, demo_bundle, tmp_path, capsys):
    from model.weights import load_model

    cv2.imwrite(str(tmp_path / "a.png"), ((1.0 - demo.sketches[0]) * 255).astype(np.uint8))
    cloud = np.vstack([_scan_of_demo(demo), [[0.9, 0.0, 0.0]]])  # one point outside the cube
    trimesh.PointCloud(cloud).export(tmp_path / "scan.ply")
    out = tmp_path / "o.ply"
    argv = ["reconstruct", "--category", "chair", "--sketch", tmp_path / "a.png", "--view", "30,15",
            "--resolution", "32", "--threads", "1", "--points", tmp_path / "scan.ply", "-o", out]
    rc = _run_cli(argv + ["--weights", completion_bundle])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "dropped 1 of" in text and f"point cloud: {len(cloud) - 1} points" in text
    s = Session("chair", model=load_model(completion_bundle)[0], resolution=32, points=cloud[:-1])
    s.mirror = "mean"  # reconstruct starts a chair as the app does, mirror symmetric
    s.generate(demo.sketches[0], V0)
    got = trimesh.load(out, force="mesh")
    assert len(got.faces) == len(s.mesh.faces)
    np.testing.assert_allclose(np.sort(got.vertices, 0), np.sort(s.mesh.vertices, 0), atol=1e-6)
    out.unlink()
    # the same cloud as a Z-up tool writes it, read with --up z: the same shape
    from model.shapes.importer import Z_UP_TO_Y_UP

    np.save(tmp_path / "scan_z_up.npy", cloud[:-1] @ np.linalg.inv(Z_UP_TO_Y_UP).T)
    z_argv = list(argv)
    z_argv[z_argv.index(tmp_path / "scan.ply")] = tmp_path / "scan_z_up.npy"
    assert _run_cli(z_argv + ["--up", "z", "--weights", completion_bundle]) == 0
    assert f"point cloud: {len(cloud) - 1} points" in capsys.readouterr().out
    z_got = trimesh.load(out, force="mesh")
    assert len(z_got.faces) == len(got.faces)
    np.testing.assert_allclose(np.sort(z_got.vertices, 0), np.sort(got.vertices, 0), atol=1e-5)
    out.unlink()
    assert _run_cli(argv + ["--weights", demo_bundle]) == 2
    assert "do not take a point cloud" in capsys.readouterr().err and not out.exists()
    (tmp_path / "bad.xyz").write_text("1 2\n")
    argv[argv.index(tmp_path / "scan.ply")] = tmp_path / "bad.xyz"
    assert _run_cli(argv + ["--weights", completion_bundle]) == 2
    assert "cannot read the point cloud" in capsys.readouterr().err and not out.exists()


def test_session_file_records_the_cloud_and_replays_it(demo, completion_demo, tmp_path):
    from model.recording import Recorder, engine_settings, load_session, replay_steps, resume_start

    s = Session("chair", model=completion_demo, resolution=32, history=4)
    rec = Recorder("chair", {"kind": "demo"}, engine_settings(s))
    rec.generate(s, demo.sketches[0], V0)
    rec.set_points(s, _scan_of_demo(demo), source="scan.ply", up="z")
    rec.generate(s, demo.sketches[1], V1)
    rec.generate(s, np.zeros((IMG, IMG), np.float32), View(250.0, 0.0))  # blank: cloud only
    rec.set_points(s, None)
    rec.generate(s, demo.sketches[0], View(300.0, 30.0))
    path = rec.save(tmp_path / "sess")
    files = sorted(p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file())
    assert "steps/0001_points.npy" in files
    assert not (path / "steps/0001_points.npy").read_bytes().startswith(b"\x80")  # no pickle
    sf = load_session(path)
    steps = sf.steps
    assert [st["kind"] for st in steps] == ["generate", "points", "refine", "refine", "points", "refine"]
    assert steps[1]["points"] == "steps/0001_points.npy" and steps[1]["n_points"] == len(_scan_of_demo(demo))
    assert steps[4]["points"] is None and steps[4]["n_points"] == 0
    assert steps[1]["source"] == "scan.ply" and steps[1]["up"] == "z"  # what the file was, for analysts
    assert "source" not in steps[4] and "up" not in steps[4]
    with pytest.raises(ValueError, match="unknown up axis"):
        rec.set_points(s, _scan_of_demo(demo), up="x")
    assert s.points is None and len(rec.steps) == len(steps)  # nothing changed, nothing recorded
    np.testing.assert_array_equal(sf.points(steps[1]["points"]), _scan_of_demo(demo))
    s2, _ = replay_steps(sf, lambda cat: Session(cat, model=completion_demo, resolution=32, history=4))
    assert torch.equal(s2.A, s.A) and s2.points is None and resume_start(sf.doc) == 0
    # a corrupt cloud file is a clear error before anything runs
    (path / "steps/0001_points.npy").write_bytes(npy_bytes(np.zeros((4, 3)))[:20])
    from model.recording import SessionFileError

    with pytest.raises(SessionFileError, match="0001_points.npy"):
        load_session(path)
    # an unknown up axis in the file is a clear error too
    (path / "steps/0001_points.npy").write_bytes(npy_bytes(_scan_of_demo(demo)))
    doc = json.loads((path / "session.json").read_text())
    doc["steps"][1]["up"] = "sideways"
    (path / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match="unknown up axis 'sideways'"):
        load_session(path)


def test_eval_completion_writes_the_json_schema(tiny_data, completion_bundle, tmp_path):
    from model.cli import main

    out = tmp_path / "c.json"
    rc = main(["eval-completion", "--category", "chair", "--data", str(tiny_data), "--weights", str(completion_bundle),
               "--views", "1,2", "--json", str(out), "--limit", "1", "--split", "train", "--resolution", "32",
               "--metric-points", "5000"])
    assert rc == 0
    res = json.loads(out.read_text())
    assert res["category"] == "chair" and res["variant"] == "completion" and res["n_shapes"] == 1
    assert set(res["modes"]) == {"sketch+cloud", "sketch", "cloud"}
    for mode in res["modes"].values():
        assert set(mode) == {"1", "2"}
        for v in mode.values():
            assert set(v) == {"iou", "cd", "nc"} and 0 <= v["iou"] <= 1 and v["cd"] >= 0 and 0 <= v["nc"] <= 1
    row = res["per_shape"][0]
    assert row["n_points"] > 100 and not set(map(tuple, row["scan_views"])) & set(map(tuple, row["views"]))
    # sketch-only weights are refused with the session's message
    from model.nets.config import tiny_config as tc
    from model.weights import save_bundle

    w = save_bundle(tmp_path / "sketch.pt", GASketch(tc()).state_dict(), tc().to_dict(), {})
    assert main(["eval-completion", "--category", "chair", "--data", str(tiny_data), "--weights", str(w),
                 "--json", str(tmp_path / "x.json"), "--split", "train"]) == 2
    assert not (tmp_path / "x.json").exists()


def test_voxelized_mirror_image_is_the_volume_flipped_in_x():
    """What a mirrored edit with a cloud relies on (``Session._features(mirrored=True)``)."""
    from model.pointcloud import voxelize

    p = np.random.default_rng(3).uniform(-0.49, 0.49, (500, 3))
    np.testing.assert_array_equal(voxelize(p * [-1, 1, 1], 32), voxelize(p, 32)[..., ::-1])


def test_mirrored_edit_with_a_cloud_lifts_the_clouds_mirror_image(demo, completion_bundle, monkeypatch):
    from model.weights import load_model

    model = load_model(completion_bundle)[0]
    s = Session("chair", model=model, resolution=32, points=_scan_of_demo(demo))
    s.mirror = "mean"
    s.generate(demo.sketches[0], V0)
    clouds = []
    lift = model.lift
    monkeypatch.setattr(model, "lift", lambda S, D, cams, extra=None: clouds.append(extra) or lift(S, D, cams, extra))
    mask = np.zeros((256, 256), bool)
    mask[150:, 40:120] = True
    r = s.generate(demo.sketches[0], V0, mask)
    assert r.kind == "edit" and len(clouds) == 2  # as drawn, and as seen in the mirror
    assert clouds[0].sum() > 0 and torch.equal(clouds[1], clouds[0].flip(-1))
