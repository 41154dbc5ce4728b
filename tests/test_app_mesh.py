"""File > Open mesh in the window, under Xvfb: a mesh file becomes the shape (fitted, undoable,
recorded, saved and reopened with the session); Mirror goes off for an asymmetric mesh; a cancel or
a bad file changes nothing; a dropped PLY is a mesh when it has faces and a point cloud when not."""

import numpy as np
import pytest
import trimesh

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, generated, key, pump, wait_until  # noqa: E402,F401
from PySide6 import QtCore  # noqa: E402

pytestmark = GUI_MARKS


@pytest.fixture
def window(make_window):
    return make_window()


def _block(tmp_path, name="block.obj", lopsided=False) -> str:
    """A block (symmetric about its middle), or with a second block on one side only."""
    m = trimesh.creation.box((0.5, 0.3, 0.4))
    if lopsided:
        side = trimesh.creation.box((0.2, 0.5, 0.2))
        side.apply_translation((0.3, 0.2, 0.0))
        m = trimesh.util.concatenate([m, side])
    p = tmp_path / name
    m.export(p)
    return str(p)


def test_an_opened_mesh_becomes_the_shape_as_an_undoable_recorded_step(window, tmp_path, make_window):
    w = window
    assert w.act_mirror.isChecked()
    assert w.open_mesh(_block(tmp_path), steps=3)
    assert w.has_shape and w.shape.kind == "mesh" and w.shape.n_faces > 0
    assert "Opened block.obj" in w.last_message and "volume IoU" in w.last_message
    assert "far outside" not in w.last_message
    assert w.act_mirror.isChecked()  # a symmetric block keeps Mirror
    assert w._mesh_progress is None
    texts = [w.timeline_list.item(i).text() for i in range(w.timeline_list.count())]
    assert texts[-1] == "1. Opened a mesh", texts
    rec = w._wrec.recorder
    assert rec.steps[-1]["kind"] == "mesh" and rec.steps[-1]["source"] == "block.obj"
    # saved and opened again: the replay fits the stored mesh again, to the same shape
    path = tmp_path / "opened.zip"
    assert w.save_session_to(path)
    v = make_window()
    assert v.open_session(path, confirm=False) and v.has_shape and v.shape.kind == "mesh"
    np.testing.assert_array_equal(np.asarray(v.shape.mesh.vertices), np.asarray(w.shape.mesh.vertices))
    w.undo_shape()
    assert not w.has_shape


def test_a_mesh_with_a_stray_triangle_far_away_opens_without_it_and_says_so(window, tmp_path):
    """A stray triangle far away made the opened shape a speck in the unit cube, without a word; it is left out
    (as the tiny separate pieces are), and the message says so."""
    assert window.open_mesh(_block(tmp_path), steps=0)
    clean = window.shape.extents
    m = trimesh.util.concatenate([trimesh.load(_block(tmp_path)),
                                  trimesh.Trimesh([[5, 5, 5], [5.1, 5, 5], [5, 5.1, 5]], [[0, 1, 2]])])
    m.export(tmp_path / "stray.obj")
    assert window.open_mesh(str(tmp_path / "stray.obj"), steps=0)
    assert "Opened stray.obj" in window.last_message, window.last_message
    assert "3 vertices lie far outside the rest" in window.last_message and "left out" in window.last_message
    np.testing.assert_allclose(window.shape.extents, clean, rtol=0.05)  # the block at its own size, not a speck


def test_mirror_goes_off_for_a_lopsided_mesh_and_a_cancel_changes_nothing(window, tmp_path, monkeypatch):
    from app.mesh_open import FitProgress

    w = window
    generated(w)
    before = w.shape
    monkeypatch.setattr(FitProgress, "should_stop", lambda self: True)
    assert w.open_mesh(_block(tmp_path, "lop.obj", lopsided=True), steps=3)
    assert w.shape is before and w.act_mirror.isChecked() and "cancelled: nothing changed" in w.last_message
    monkeypatch.undo()
    assert w.open_mesh(_block(tmp_path, "lop.obj", lopsided=True), steps=3)
    assert w.shape.kind == "mesh" and not w.act_mirror.isChecked() and "Mirror is off" in w.last_message
    w.undo_shape()
    assert w.shape.kind != "mesh" and w.act_mirror.isChecked()  # undo brings back the shape and its Mirror


def test_bad_mesh_files_and_dropped_plys(window, tmp_path, monkeypatch):
    from model import mesh_fit

    monkeypatch.setattr(mesh_fit, "FIT_STEPS", 3)  # a dropped mesh gets the default fit
    w = window
    broken = tmp_path / "broken.obj"
    broken.write_text("this is not a mesh\n")
    assert w.open_mesh(broken, steps=1)
    assert not w.has_shape and "Could not open the mesh" in w.last_error and "broken.obj" in w.last_error
    assert not w.open_mesh(tmp_path / "none.stl")
    assert "does not exist" in w.last_error
    (tmp_path / "folder.obj").mkdir()  # said "does not exist" of a folder that does
    assert not w.open_mesh(tmp_path / "folder.obj")
    assert "is a folder, not a mesh file" in w.last_error and "does not exist" not in w.last_error
    # a PLY with faces is opened as a mesh, one without as a point cloud (which the demo weights refuse)
    cloud = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).uniform(-0.3, 0.3, (200, 3))).export(cloud)
    assert w.open_dropped(cloud)
    assert "point cloud" in w.last_error.lower()
    assert not w.open_mesh(cloud)  # File > Open mesh of it: "not a valid PLY file" from the worker
    assert "holds points and no faces" in w.last_error and "File > Load point cloud reads it" in w.last_error
    mesh_ply = tmp_path / "block.ply"
    trimesh.creation.box((0.5, 0.3, 0.4)).export(mesh_ply)
    w.open_dropped(mesh_ply)
    assert w.has_shape and w.shape.kind == "mesh"


def test_a_z_up_mesh_stands_up_when_read_with_z_up_kept_between_runs(window, tmp_path, make_window, monkeypatch):
    """File > Up axis of opened files: a Z-up mesh (as 3D printing and CAD write them) lies on its side when opened as
    Y up and stands when opened as Z up; the app's own export with Z up reads back in the pose it had; the
    choice is recorded with the step and kept for the next start."""
    from app import mesh_open
    from model.recording import _read_mesh
    from model.session import ExportOptions
    from model.shapes.importer import load_mesh_file
    from model.shapes.parts import normalize_mesh

    monkeypatch.setattr(mesh_open, "IMPORT_RESOLUTION", 64)  # a block needs no finer grid
    w = window
    assert w.mesh_up == "y" and w.mesh_up_actions["y"].isChecked()
    file_menu = next(a.menu() for a in w.menuBar().actions() if a.text() == "&File")
    up_menu = next(a.menu() for a in file_menu.actions() if a.text() == "Up axis of opened files")
    assert up_menu.actions() == [w.mesh_up_actions["y"], w.mesh_up_actions["z"]]

    def opened():
        """The mesh the last step opened, as recorded (the fit's target)."""
        rec = w._wrec.recorder
        return _read_mesh(rec._files[rec.steps[-1]["input"]], "ply")

    z_up = tmp_path / "tall_z_up.stl"
    trimesh.creation.box((0.25, 0.35, 0.6)).export(z_up)  # tallest along +Z
    assert w.open_mesh(z_up, steps=1)
    assert int(np.argmax(opened().extents)) == 2  # read as Y up: on its side
    assert "Read with Y up" in w.last_message and "File > Up axis of opened files" in w.last_message
    step = w._wrec.recorder.steps[-1]
    assert step["up"] == "y" and step["source"] == "tall_z_up.stl"
    w.undo_shape()
    w.mesh_up_actions["z"].trigger()
    assert w.mesh_up == "z" and not w.mesh_up_actions["y"].isChecked()
    assert w.open_mesh(z_up, steps=1)
    assert int(np.argmax(opened().extents)) == 1 and "Read with Z up" in w.last_message  # standing along +Y
    assert w._wrec.recorder.steps[-1]["up"] == "z"
    # the app's export with Z up, read with Z up, is the shape in the pose it has in the app
    out = tmp_path / "export_z_up.obj"
    w.export_options = ExportOptions(z_up=True, ground=True)
    assert w.export_to(out) and out.is_file()
    here = normalize_mesh(w.shape.mesh.copy()).bounds
    np.testing.assert_allclose(load_mesh_file(out, up="z").bounds, here, atol=1e-5)
    assert not np.allclose(load_mesh_file(out, up="y").bounds, here, atol=1e-3)
    w.close()
    assert make_window().mesh_up == "z"  # kept between runs


def _zoomed(got, was, factor: float) -> None:
    """The strokes ``got`` are ``was`` zoomed by ``factor`` about the middle of the canvas."""
    assert len(got) == len(was)
    for g, s in zip(got, was):
        np.testing.assert_allclose(np.asarray(g.points) - 0.5, (np.asarray(s.points) - 0.5) * factor, atol=1e-6)


def test_a_mask_over_an_opened_mesh_is_scaled_with_it_and_back_with_an_undo(window, tmp_path):
    """An opened mesh (fitted from its own renders, sketched from no view of the user's) with a mask and strokes in
    it on the canvas: a wheel notch scales the shape alone and zooms the mask and the strokes with it, as over a
    sketched shape; Undo shape zooms them back. Undoing the opened mesh itself (a new shape at its own size, not a
    scaling) leaves the canvas as it is, though the scale goes from 1 back to the earlier shape's."""
    Qt = QtCore.Qt
    w = window
    assert w.open_mesh(_block(tmp_path), steps=0)
    assert w.shape.kind == "mesh" and w.sketched_views() == []
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.4, 0.3), (0.6, 0.35)]])
    before = w.history.current
    assert before.has_mask and w.history.dirty
    w._on_wheel(1)
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(1.1) and w.shape.timeline[-1]["view"] is None
    cur = w.history.current
    assert w.history.dirty and cur.has_mask
    _zoomed(cur.mask, before.mask, 1.1)
    _zoomed(cur.ink, before.ink, 1.1)
    w.undo_shape()
    assert w.shape.kind == "undo" and w.shape.scale == pytest.approx(1.0)
    _zoomed(w.history.current.mask, before.mask, 1.0)
    _zoomed(w.history.current.ink, before.ink, 1.0)
    # a scaled shape, then a mesh opened over it (scale 1, its own size): undoing that is no zoom
    w.new_session(confirm=False)
    generated(w)
    w._on_wheel(1)
    assert w.open_mesh(_block(tmp_path), steps=0)
    assert w.shape.scale == pytest.approx(1.0)
    draw(w.canvas, [[(0.4, 0.3), (0.6, 0.35)]])
    drawn = w.history.current
    w.undo_shape()
    assert w.shape.scale == pytest.approx(1.1)
    _zoomed(w.history.current.ink, drawn.ink, 1.0)


def _threaded_window(make_window, demo):
    """A threaded window with dialogs (the fit's progress dialog), its worker's session of the demo model on one torch
    thread (torch's threads are per OS thread; one, as on a shared CPU), ready; closing asks nothing."""
    from model.session import Session

    w = make_window(sync=False, dialogs=True, session_factory=lambda c: Session(c, model=demo.model, resolution=32,
                                                                                history=8, threads=1))
    w.ask = lambda question: True  # closing with unsaved work asks (a modal box) when dialogs are on
    assert wait_until(lambda: w.engine_state == "ready", 20) and not w.engine.sync
    return w


def test_the_fit_runs_in_the_worker_with_a_progress_dialog(make_window, demo, tmp_path, monkeypatch):
    """The threaded engine: the dialog follows the fit's steps to the end and closes (a cancel is the
    sync test's, above: the worker stops at the next step)."""
    import time

    from app import mesh_open

    monkeypatch.setattr(mesh_open, "IMPORT_RESOLUTION", 64)  # a block needs no finer grid
    w = _threaded_window(make_window, demo)
    assert w.open_mesh(_block(tmp_path), steps=3)
    progress = w._mesh_progress
    assert progress.dialog is not None and progress.dialog.isVisible() and not w.act_open_mesh.isEnabled()
    deadline = time.monotonic() + 180  # the import alone took 8 s on a loaded 2-core CPU
    while (w.shape is None or w.shape.kind != "mesh") and time.monotonic() < deadline:
        pump(20)
    assert w.shape is not None and w.shape.kind == "mesh", w.last_message
    assert progress.last == (3, 3) and progress.dialog is None  # followed to the end, then closed


def test_the_dialogs_cancel_stops_the_threaded_fit_and_changes_nothing(make_window, demo, tmp_path, monkeypatch):
    """The threaded engine: Cancel pressed in the progress dialog while the worker fits stops the fit at
    its next step; the shape, Mirror and the history stay as they were, and Open mesh is enabled again."""
    import time

    from PySide6 import QtWidgets

    from app import mesh_open

    monkeypatch.setattr(mesh_open, "IMPORT_RESOLUTION", 64)
    w = _threaded_window(make_window, demo)
    steps = 500  # far more than the fit can make before the cancel below lands
    assert w.open_mesh(_block(tmp_path, "lop.obj", lopsided=True), steps=steps)
    progress = w._mesh_progress
    deadline = time.monotonic() + 180
    while progress.last[0] < 1 and w._mesh_progress is not None and time.monotonic() < deadline:
        pump(20)
    assert 1 <= progress.last[0] < steps, progress.last  # the fit is under way
    button = progress.dialog.findChild(QtWidgets.QPushButton)
    assert button is not None and button.text() == "Cancel"
    button.click()  # the dialog's Cancel button, as the user presses it
    deadline = time.monotonic() + 60
    while w._mesh_progress is not None and time.monotonic() < deadline:
        pump(20)
    assert w._mesh_progress is None and progress.dialog is None
    assert progress.last[0] < steps and "cancelled: nothing changed" in w.last_message, w.last_message
    assert w.shape is None and not w.has_shape and w.act_mirror.isChecked() and w.act_open_mesh.isEnabled()
    assert w.timeline_list.count() == 0


def test_cancel_while_the_mesh_is_read_stops_before_the_fit_and_says_so_at_once(make_window, demo, tmp_path,
                                                                                 monkeypatch):
    """A huge mesh is read and made watertight for tens of seconds before the fit: Cancel then hid the dialog, but
    the import went on, the fit started, and only it stopped. Cancel says "nothing changed" at once, the import
    stops at its next stage and the fit never starts."""
    import threading
    import time

    from PySide6 import QtWidgets

    from app import mesh_open
    from model.shapes import importer

    monkeypatch.setattr(mesh_open, "IMPORT_RESOLUTION", 64)
    reading, release, later = threading.Event(), threading.Event(), []
    far = importer.far_outliers

    def slow_far_outliers(mesh):  # a stage of the import that takes long, as a 1.3M-face file's do
        reading.set()
        release.wait(60)
        return far(mesh)

    monkeypatch.setattr(importer, "far_outliers", slow_far_outliers)
    wt = importer.watertight
    monkeypatch.setattr(importer, "watertight", lambda *a, **k: later.append("watertight") or wt(*a, **k))
    w = _threaded_window(make_window, demo)
    assert w.open_mesh(_block(tmp_path), steps=3)
    progress = w._mesh_progress
    deadline = time.monotonic() + 60
    while not reading.is_set() and time.monotonic() < deadline:
        pump(20)
    assert reading.is_set()  # the worker is in the import
    progress.dialog.findChild(QtWidgets.QPushButton).click()
    pump(20)
    # said at once, while the worker is still in the import
    assert "cancelled: nothing changed" in w.last_message and not release.is_set(), w.last_message
    assert progress.dialog is None
    release.set()
    deadline = time.monotonic() + 60
    while w._mesh_progress is not None and time.monotonic() < deadline:
        pump(20)
    assert w._mesh_progress is None and later == [] and progress.last == (0, 0)  # no watertighting, no fit step
    assert "cancelled: nothing changed" in w.last_message and not w.has_shape and w.act_open_mesh.isEnabled()
