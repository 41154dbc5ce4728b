"""The 3D viewer and what is written from it (File > Export, the pictures), driven through the real window
under Xvfb:

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app_viewer.py
"""


import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw_chair, gated_window, key, wait_until  # noqa: E402,F401
from PySide6 import QtCore  # noqa: E402

pytestmark = GUI_MARKS
Qt = QtCore.Qt


def test_an_export_that_fails_while_another_is_queued_still_says_so(make_window, factory, tmp_path):
    """Two exports in a row (an OBJ, then quickly an STL while the first was still being written): the first's
    reply was dropped as stale, so its failure (here a folder that does not exist) was never reported; nor, had
    it worked, that it was saved."""
    w, entered, release = gated_window(make_window, factory, "export")
    bad, good = tmp_path / "gone" / "chair.obj", tmp_path / "chair.stl"
    try:
        assert w.export_to(bad)
        assert wait_until(entered.is_set, 10)
        assert w.export_to(good)
    finally:
        release.set()
    assert wait_until(lambda: not w.engine.busy, 30)
    assert good.is_file()
    assert "Could not export" in w.last_error and "gone" in w.last_error, w.last_error


def test_an_export_running_when_a_new_session_starts_still_says_it_was_saved(make_window, factory, tmp_path):
    """File > New while an export was being written: the file was written, but its reply went stale with the
    old session and the window never said so (or, had it failed, that it failed)."""
    w, entered, release = gated_window(make_window, factory, "export")
    out = tmp_path / "kept chair \u00e9.glb"
    try:
        assert w.export_to(out)
        assert wait_until(entered.is_set, 10)
        assert w.new_session(confirm=False)
    finally:
        release.set()
    assert wait_until(lambda: out.is_file() and f"Saved {out}" in w.last_message, 30), w.last_message


def _camera(viewer):
    cam = viewer.plotter.camera
    return tuple(cam.position) + tuple(cam.focal_point) + tuple(cam.up) + (cam.parallel_scale,)


def test_keys_pressed_after_a_click_in_the_viewer_do_not_change_it_behind_the_windows_back(make_window):
    """Clicked into (to turn it with the mouse), the viewer took the keyboard: VTK's and pyvista's own keys then
    turned on red-blue stereo (3), drew the shape as a wire frame (Shift+W, with Show edges unticked) or moved
    the camera off the canvas view (Shift+R, Shift+V)."""
    import numpy as np
    from PySide6.QtTest import QTest

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape
    v, it = w.viewer, w.viewer.plotter.interactor
    canvas_had = w.canvas.hasFocus()
    at = QtCore.QPoint(it.width() // 2, it.height() // 2)
    QTest.mousePress(it, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, at)
    QTest.mouseMove(it, at + QtCore.QPoint(40, 0))
    QTest.mouseRelease(it, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, at + QtCore.QPoint(40, 0))
    assert not it.hasFocus() and w.canvas.hasFocus() == canvas_had  # the keys go on to where they went
    v.set_view(w.view)
    before = _camera(v)
    shift = Qt.KeyboardModifier.ShiftModifier
    for k, mod in ((Qt.Key.Key_3, None), (Qt.Key.Key_W, shift), (Qt.Key.Key_R, shift), (Qt.Key.Key_V, shift),
                   (Qt.Key.Key_F, shift), (Qt.Key.Key_Q, None)):
        key(it, k, mod)  # (sent to the viewer itself: as if it had the focus)
    assert not v.plotter.render_window.GetStereoRender()
    assert str(v._actor.prop.representation).lower().endswith("surface") and not v.shows_edges
    np.testing.assert_allclose(_camera(v), before)


def test_a_point_cloud_alone_is_shown_and_pictured_without_the_shape_placeholder(qtbot):
    """A loaded point cloud with no shape yet: "Your 3D shape appears here" stayed written over it, in the
    viewer and in every frame of its turntable and its 3D view image."""
    import numpy as np

    from app.viewer import MeshViewer

    v = MeshViewer()
    qtbot.addWidget(v)
    v.resize(300, 300)
    v.show()

    def text():
        return "placeholder" in v.plotter.actors

    assert text()  # an empty viewer says where the shape will appear
    cloud = np.random.default_rng(0).uniform(-0.3, 0.3, (500, 3))
    v.set_points(cloud)
    assert v.shows_points and not text()
    v.set_mesh(None, "The shape is empty")  # a message of the step's stays, cloud or not
    assert text()
    v.set_mesh(None)
    assert not text()
    v.set_points(None)
    assert text()
    v.close_viewer()


def test_an_empty_shape_is_not_offered_for_export_before_a_file_name_is_chosen(make_window, tmp_path, monkeypatch):
    """A step that found no surface (the viewer says The shape is empty): Export asked for a file name and only
    then said there was no shape to export; the pictures said so before asking."""
    import dataclasses

    import trimesh
    from PySide6 import QtWidgets

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape
    w._set_shape(dataclasses.replace(w.shape, mesh=trimesh.Trimesh(), normals=None))
    assert w.has_shape and w.shape.n_faces == 0
    asked = []
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: asked.append(a) or (str(tmp_path / "chair.obj"), "")))
    w.export_dialog()
    assert not asked and "The shape is empty" in w.last_message, w.last_message
    assert not w.export_to(tmp_path / "chair.stl") and not (tmp_path / "chair.stl").exists()


def test_a_picture_that_cannot_be_written_leaves_the_one_of_that_name_as_it_was(make_window, tmp_path, monkeypatch):
    """Save 3D view image (or the sketch image) over an earlier picture: a write that failed part way (a full
    disk) left that picture empty or half written; the new one is written beside it, then put in its place."""
    from PySide6 import QtGui

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    pics = tmp_path / "pictures"
    pics.mkdir()
    old = pics / "chair 3d.png"
    assert w.save_view_image(old)
    kept = old.read_bytes()
    assert kept[:4] == b"\x89PNG"
    real = QtGui.QImage.save

    def full_disk(self, name, *a, **k):
        with open(name, "wb") as f:
            f.write(b"\x89PN")  # the first bytes, then the disk is full
        return False

    monkeypatch.setattr(QtGui.QImage, "save", full_disk)
    w.last_error = ""
    assert not w.save_view_image(old)
    assert "Could not save the 3D view image" in w.last_error
    assert old.read_bytes() == kept and sorted(p.name for p in pics.iterdir()) == ["chair 3d.png"]
    monkeypatch.setattr(QtGui.QImage, "save", real)
    assert w.save_sketch_image(pics / "sketch.jpg") and (pics / "sketch.jpg").read_bytes()[:2] == b"\xff\xd8"
