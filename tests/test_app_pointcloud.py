"""Sketch-guided point-cloud completion in the window (File > Load / Clear point cloud), under
Xvfb:

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app_pointcloud.py

The engine runs the completion demo model (``conftest.completion_demo``: the demo model with a
point-cloud channel) or, for the error, the sketch-only demo model.
"""

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

import trimesh  # noqa: E402
from app_support import GUI_MARKS, pump  # noqa: E402,F401
from PySide6 import QtCore  # noqa: E402

from model.cameras import View  # noqa: E402

pytestmark = GUI_MARKS


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


@pytest.fixture
def completion_window(make_window, completion_demo):
    from model.session import Session

    return make_window(session_factory=lambda cat: Session(cat, model=completion_demo, resolution=32, history=8))


def _scan_ply(demo, path):
    from model.pointcloud import simulate_scan
    from model.render import render

    v = View(200.0, 10.0)
    pts = simulate_scan([render(demo.shape, v).depth], [v], np.random.default_rng(0), n_points=2000)
    trimesh.PointCloud(pts).export(path)
    return pts


def _orange_pixels(viewer) -> int:
    img = viewer.screenshot().astype(int)
    return int(((img[..., 0] > 180) & (img[..., 1] < 150) & (img[..., 2] < 90)).sum())


def test_load_point_cloud_shows_points_and_conditions_generation(completion_window, demo, tmp_path):
    w = completion_window
    assert w.engine_state == "ready" and w.act_load_points.isEnabled() and not w.act_clear_points.isEnabled()
    assert w.act_load_points.toolTip() and w.act_clear_points.toolTip()
    pts = _scan_ply(demo, tmp_path / "scan.ply")
    assert w.load_points(tmp_path / "scan.ply")
    assert w.viewer.shows_points and w.viewer.n_points == len(pts) and w.cloud is not None
    assert "Loaded 2000 points from scan.ply, read with Y up" in w.last_message, w.last_message
    assert "File > Up axis of opened files" in w.last_message
    np.testing.assert_allclose(w.cloud, pts, atol=1e-6)
    assert w.act_clear_points.isEnabled()
    w.viewer.plotter.render()
    pump(50)
    assert _orange_pixels(w.viewer) > 500  # the points are drawn (3 such pixels before: the axes)
    # cloud-only completion: Generate with an empty canvas
    assert not w.history.current.has_ink
    assert w.generate()
    assert w.shape is not None and w.shape.n_views == 1 and w.shape.kind == "first", w.last_message
    assert w.viewer.n_points == len(pts)  # still shown with the shape
    # the step was recorded with its cloud
    kinds = [s["kind"] for s in w._wrec.recorder.steps]
    assert kinds == ["points", "generate"]
    first = w._wrec.recorder.steps[0]
    assert first["source"] == "scan.ply" and first["up"] == "y"
    w.clear_points()
    assert w.cloud is None and not w.viewer.shows_points and "cleared" in w.last_message
    assert w._wrec.recorder.steps[-1]["kind"] == "points" and w._wrec.recorder.steps[-1]["points"] is None
    # a new session drops the cloud too
    assert w.load_points(tmp_path / "scan.ply") and w.viewer.shows_points
    w.new_session(confirm=False)
    assert w.cloud is None and not w.viewer.shows_points
    QtCore.QCoreApplication.processEvents()


def test_broken_cloud_and_sketch_only_weights_are_clear_errors(completion_window, make_window, demo, tmp_path):
    w = completion_window
    (tmp_path / "broken.ply").write_bytes(b"ply\nformat garbage\n")
    assert w.load_points(tmp_path / "broken.ply")
    assert "Could not load the point cloud" in w.last_error and "broken.ply" in w.last_error
    assert w.cloud is None and not w.viewer.shows_points
    w.last_error = ""
    assert w.load_points(tmp_path / "missing.xyz")
    assert "no such file" in w.last_error
    plain = make_window()  # the sketch-only demo model
    _scan_ply(demo, tmp_path / "scan.ply")
    assert plain.load_points(tmp_path / "scan.ply")
    assert "do not take a point cloud; use completion weights" in plain.last_error
    assert plain.cloud is None and not plain.viewer.shows_points


def test_a_z_up_cloud_is_read_with_the_up_axis_of_opened_files(completion_window, demo, tmp_path):
    """File > Up axis of opened files (Z up) applies to Load point cloud as to Open mesh: the cloud is turned
    into the shapes' frame, drawn so, and recorded with the axis it was read with."""
    from model.shapes.importer import Z_UP_TO_Y_UP

    w = completion_window
    pts = _scan_ply(demo, tmp_path / "scan.ply")
    z_up = pts @ np.linalg.inv(Z_UP_TO_Y_UP).T  # the same cloud as a Z-up tool writes it
    np.savetxt(tmp_path / "scan_z_up.xyz", z_up)
    w.mesh_up_actions["z"].trigger()
    assert w.load_points(tmp_path / "scan_z_up.xyz")
    assert "read with Z up" in w.last_message, w.last_message
    np.testing.assert_allclose(w.cloud, pts, atol=1e-5)  # back in the frame the shapes live in
    assert w.viewer.n_points == len(pts)
    step = w._wrec.recorder.steps[-1]
    assert step["kind"] == "points" and step["up"] == "z" and step["source"] == "scan_z_up.xyz"


def test_a_loaded_point_cloud_alone_is_unsaved_work_that_is_asked_about(completion_window, demo, tmp_path):
    """A point cloud is a recorded step that a session file keeps: loaded and nothing else, closing,
    New, a category switch and opening a session ask first (they discarded it silently before), and
    the question names it; once saved, or cleared again, nothing is lost and nothing is asked."""
    w = completion_window
    w.dialogs = True
    asked = []
    w.ask = lambda q: asked.append(q) or False
    assert not w.unsaved_since_save
    _scan_ply(demo, tmp_path / "scan.ply")
    assert w.load_points(tmp_path / "scan.ply") and w.cloud is not None and not w.has_shape
    assert w.unsaved_since_save and w.isWindowModified()
    assert not w.close() and w.isVisible() and "point cloud" in asked[-1], asked
    assert not w.new_session() and w.cloud is not None and "point cloud" in asked[-1]
    assert not w.switch_category("airplane") and w.category == "chair" and w.cloud is not None
    assert "point cloud" in asked[-1]
    # saved (the file keeps the cloud): nothing is lost, nothing asked
    assert w.save_session_to(tmp_path / "cloud.zip") and not w.unsaved_since_save, w.last_error
    n = len(asked)
    assert w.open_session(tmp_path / "cloud.zip") and len(asked) == n, asked
    assert w.cloud is not None and not w.unsaved_since_save  # an opened file's cloud is that file's
    # cleared: the session is empty again, nothing to lose
    w.clear_points()
    assert w.cloud is None and not w.unsaved_since_save
    # a cloud loaded after the save (the shape is the saved one): not in the file, so opening asks
    assert w.load_points(tmp_path / "scan.ply") and w.unsaved_since_save
    assert not w.open_session(tmp_path / "cloud.zip") and len(asked) == n + 1 and "point cloud" in asked[-1]
    w.ask = lambda q: True
    assert w.close() and not w.isVisible()


def test_a_loaded_cloud_alone_can_be_turned_in_a_turntable_as_the_3d_view_image_saves_it(completion_window, demo,
                                                                                           tmp_path):
    """Save turntable animation with a point cloud loaded but no shape yet said 'There is no shape to turn yet'
    while Save 3D view image saves the cloud's picture."""
    from PIL import Image

    w = completion_window
    _scan_ply(demo, tmp_path / "scan.ply")
    assert w.load_points(tmp_path / "scan.ply") and w.viewer.shows_points and not w.viewer.shows_mesh
    assert w.save_view_image(tmp_path / "v.png")
    assert w.save_turntable(tmp_path / "t.gif", frames=4), w.last_message
    with Image.open(tmp_path / "t.gif") as im:
        assert im.n_frames == 4
