"""Open an existing mesh for editing (model/mesh_fit.py, Session.open_mesh): the fit, its undo and
cancel, what edits keep of it, its recording and replay, the CLI's --mesh and the PLY sniffing."""

import json

import numpy as np
import pytest
import torch
import trimesh

from model import mesh_fit as mf
from model.cameras import View
from model.recording import (
    Recorder,
    SessionFileError,
    engine_settings,
    load_session,
    mesh_iou,
    replay_steps,
    weights_identity,
)
from model.session import Session
from model.shapes.importer import ply_has_faces

V1 = View(120.0, 15.0)


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


@pytest.fixture(scope="module")
def chair():
    """A block the demo decoder (fitted to a procedural chair) has never seen, watertight, in the cube
    (a real chair's thin legs are beyond the demo's 32^3 grid)."""
    mesh = trimesh.creation.box((0.5, 0.3, 0.4))
    mesh.apply_translation((0.05, 0.02, 0.0))
    assert mesh.is_watertight
    return mesh


def _session(demo, **kw):
    kw.setdefault("resolution", 32)
    kw.setdefault("history", 8)
    return Session("chair", model=demo.model, **kw)


@pytest.fixture(scope="module")
def opened(demo, chair):
    """IoU with the block after the sketches alone, and after 15 fit steps (the same session)."""
    s = _session(demo)
    r0 = s.open_mesh(chair, steps=0)
    iou0 = mesh_iou(r0.mesh, chair)
    r = s.open_mesh(chair, steps=15)
    return s, r, iou0, mesh_iou(r.mesh, chair)


def test_the_fit_brings_the_shape_close_to_the_mesh(opened):
    s, r, iou0, iou = opened
    assert r.kind == "mesh" and r.n_views == len(mf.FIT_VIEWS) and r.scale == 1.0 and s.fitted
    assert iou > iou0 + 0.1 and iou > 0.55, (iou0, iou)
    assert r.timings["fit"] > 0 and len(r.mesh.faces) > 100


def test_the_fit_is_deterministic_and_leaves_the_networks_alone(demo, chair):
    before = {k: v.clone() for k, v in demo.model.state_dict().items()}
    grads = [None if p.grad is None else p.grad.clone() for p in demo.model.parameters()]
    a = _session(demo)
    a.open_mesh(chair, steps=5)
    b = _session(demo)
    b.open_mesh(chair, steps=5)
    assert torch.equal(a.A, b.A)
    after = demo.model.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)
    assert all((g is None and p.grad is None) or torch.equal(g, p.grad)
               for g, p in zip(grads, demo.model.parameters()))  # no gradient reached them


def test_open_mesh_is_an_undoable_step_and_later_steps_keep_the_fitted_extraction(demo, chair):
    s = _session(demo)
    sketch = _sketch_of(chair, V1)
    s.generate(sketch, View(30.0, 15.0))
    before = np.asarray(s.mesh.vertices).copy()
    assert not s.fitted
    s.open_mesh(chair, steps=3)
    assert s.fitted and [e["kind"] for e in s.timeline()] == ["empty", "first", "mesh"]
    s.generate(sketch, V1)  # a refine of the opened shape is extracted as it was
    assert s.fitted
    s.undo()
    s.undo()
    assert not s.fitted
    np.testing.assert_array_equal(np.asarray(s.mesh.vertices), before)
    ext_plain = s.extraction()
    ext_fitted = s.extraction(fitted=True)
    assert s.fitted_rule.base_resolution == max(s.rule.base_resolution, mf.FITTED_BASE_RESOLUTION)
    assert ext_fitted.evaluated != ext_plain.evaluated


def test_a_masked_edit_of_an_opened_mesh_keeps_the_features_outside_the_mask(demo, chair):
    s = _session(demo)
    s.open_mesh(chair, steps=3)
    a_before = s.A.clone()
    mask = np.zeros((256, 256), bool)
    mask[20:90, 150:230] = True
    r = s.generate(_sketch_of(chair, V1), V1, mask)
    assert r.kind == "edit" and r.edit_mask.any() and not r.edit_mask.all()
    outside = ~torch.from_numpy(r.edit_mask)
    assert torch.equal(s.A[0][:, outside], a_before[0][:, outside])


def test_a_cancelled_fit_changes_nothing(demo, chair):
    s = _session(demo)
    s.generate(_sketch_of(chair, V1), V1)
    a, mesh, hist = s.A, s.mesh, s.history_sizes
    seen = []

    def stop():
        return len(seen) >= 2

    with pytest.raises(mf.FitCancelled):
        s.open_mesh(chair, steps=10, progress=lambda k, n, loss: seen.append((k, n)), should_stop=stop)
    assert seen == [(1, 10), (2, 10)]
    assert s.A is a and s.mesh is mesh and s.history_sizes == hist and not s.fitted


@pytest.mark.parametrize("bad, message", [
    (lambda m: trimesh.Trimesh(m.vertices, m.faces[:-3], process=False), "not watertight"),
    (lambda m: m.copy().apply_scale(2.0), "outside the unit cube"),
    (lambda m: "chair.obj", "triangle mesh"),
])
def test_bad_meshes_are_refused_with_a_reason(demo, chair, bad, message):
    s = _session(demo)
    with pytest.raises(ValueError, match=message):
        s.open_mesh(bad(chair), steps=1)
    assert s.mesh is None


@pytest.mark.parametrize("steps", [-1, 1.5, True, mf.MAX_FIT_STEPS + 1])
def test_bad_step_counts_are_refused(demo, chair, steps):
    with pytest.raises(ValueError, match="steps"):
        _session(demo).open_mesh(chair, steps=steps)


def test_an_opened_mesh_is_recorded_and_replays(demo, chair, tmp_path):
    s = _session(demo)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    s.mirror = "mean"
    with pytest.raises(ValueError, match="unknown up axis 'x'"):
        rec.open_mesh(s, chair, steps=4, up="x")
    assert not rec.steps and s.mesh is None  # refused before anything ran
    rec.open_mesh(s, chair, steps=4, source="chair.obj", up="z")
    rec.generate(s, _sketch_of(chair, V1), V1)
    step = rec.steps[0]
    assert step["kind"] == "mesh" and step["input"].endswith("_input.ply") and step["fit_steps"] == 4
    assert step["fit_views"] == [list(v.as_tuple()) for v in mf.FIT_VIEWS] and step["source"] == "chair.obj"
    assert step["up"] == "z"  # the axis the file was read with (the stored input is already turned)
    path = rec.save(tmp_path / "opened")
    sf = load_session(path)
    assert sf.mesh(step["input"]).is_watertight
    t, _ = replay_steps(sf, lambda cat: _session(demo))
    assert torch.equal(t.A, s.A) and t.fitted and t.mirror == "mean"
    np.testing.assert_array_equal(np.asarray(t.mesh.vertices), np.asarray(s.mesh.vertices))
    # an unknown up axis, or a mesh step without its fit views, is refused when the file is opened
    doc = json.loads((path / "session.json").read_text())
    doc["steps"][0]["up"] = 3
    (path / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match="unknown up axis 3"):
        load_session(path)
    doc["steps"][0]["up"] = "y"
    del doc["steps"][0]["fit_views"]
    (path / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match="mesh"):
        load_session(path)


def test_ply_files_are_told_apart_by_their_faces(chair, tmp_path):
    mesh_ply = tmp_path / "m.ply"
    chair.export(mesh_ply)
    cloud_ply = tmp_path / "c.ply"
    trimesh.PointCloud(np.asarray(chair.vertices[:50])).export(cloud_ply)
    assert ply_has_faces(mesh_ply) and not ply_has_faces(cloud_ply)
    assert not ply_has_faces(tmp_path / "missing.ply")


def test_reconstruct_starts_from_a_mesh_and_edits_it(demo_bundle, chair, tmp_path, capsys):
    from model.engine_cli import main

    src = tmp_path / "in.obj"
    chair.export(src)
    out = tmp_path / "out.ply"
    assert main(["reconstruct", "--category", "chair", "--weights", str(demo_bundle), "--mesh", str(src),
                 "--fit-steps", "3", "--resolution", "32", "--threads", "1", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "step 0: opened" in text and "volume IoU" in text and out.exists()
    assert "warning" not in text
    stray = trimesh.util.concatenate([chair, trimesh.Trimesh([[5, 5, 5], [5.1, 5, 5], [5, 5.1, 5]], [[0, 1, 2]])])
    stray.export(tmp_path / "stray.obj")  # a stray triangle far away: the block comes out a speck
    assert main(["reconstruct", "--category", "chair", "--weights", str(demo_bundle), "--mesh",
                 str(tmp_path / "stray.obj"), "--fit-steps", "0", "--resolution", "32", "--threads", "1",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "warning: stray.obj: 3 vertices lie far outside the rest" in text and "left out" in text, text
    assert main(["reconstruct", "--category", "chair", "--weights", str(demo_bundle), "--mesh",
                 str(tmp_path / "none.obj"), "-o", str(out)]) == 2
    assert "none.obj" in capsys.readouterr().err


def _sketch_of(mesh, view):
    from model.lines import sketch_of
    from model.render import Renderer

    return sketch_of(Renderer(mesh).render(view))
