"""Reference photos in the window (View > Reference photo), under Xvfb: shown under the strokes of
the view they were loaded at and never given to the model; moved and scaled with the mouse; saved,
autosaved and reopened with the session; bad files change nothing."""

import cv2
import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, draw_chair, generated, grab_array, key, pump  # noqa: E402,F401
from PySide6 import QtCore, QtGui, QtWidgets  # noqa: E402

pytestmark = GUI_MARKS

Qt = QtCore.Qt


@pytest.fixture
def window(make_window):
    return make_window()


def _photo_file(tmp_path, name="photo.png") -> str:
    """A light image with a dark square in its left half (so where it lies can be seen)."""
    img = np.full((400, 400, 3), 235, np.uint8)
    cv2.rectangle(img, (40, 120), (180, 280), (30, 30, 30), -1)
    p = tmp_path / name
    cv2.imwrite(str(p), img)
    return str(p)


def _dark_at(w, x, y) -> int:
    """Mean grey of the canvas's pixels about normalized point (x, y)."""
    a = grab_array(w.canvas)
    c = w.canvas.to_widget(x, y)
    return int(a[c.y() - 3: c.y() + 4, c.x() - 3: c.x() + 4].mean())


def test_a_reference_photo_is_shown_at_its_view_only_and_never_reaches_the_model(window, tmp_path):
    w = window
    w.act_shadow.setChecked(False)
    draw_chair(w)
    engine_before = w.history.current.engine_image(w.category).copy()
    n_states = len(w.history.states)
    blank = _dark_at(w, 0.27, 0.33)  # inside the photo's dark square, once loaded
    assert w.load_photo(_photo_file(tmp_path)) and "under your strokes" in w.last_message
    assert w.photo is not None and w.photo.view == w.key and w.canvas.underlay is w.photo
    shown = _dark_at(w, 0.27, 0.33)
    assert shown < blank - 40  # the dark square shows through (40 % opacity)
    np.testing.assert_array_equal(w.history.current.engine_image(w.category), engine_before)
    assert len(w.history.states) == n_states  # not a canvas edit (nothing to undo)
    # opacity
    w.photo_opacity_actions[0.8].trigger()
    assert w.photo.opacity == 0.8 and _dark_at(w, 0.27, 0.33) < shown - 20
    w.flip_photo()  # the dark square goes to the right half
    assert _dark_at(w, 0.73, 0.33) < blank - 40 and _dark_at(w, 0.27, 0.33) > _dark_at(w, 0.73, 0.33) + 40
    w.flip_photo()
    key(w, Qt.Key.Key_T)  # hide it
    assert not w.act_show_photo.isChecked() and _dark_at(w, 0.27, 0.33) > shown + 40
    key(w, Qt.Key.Key_T)
    # another view has none; coming back shows it again
    home = w.key
    assert w.set_view(home[0] + 90, home[1])
    assert w.canvas.underlay is None and "belongs to" in w.last_message
    assert not w.act_remove_photo.isEnabled() and not w.act_adjust_photo.isEnabled()
    assert w.set_view(*home)
    assert w.canvas.underlay is w.photo and w.act_remove_photo.isEnabled()
    # generating with it gives the same shape as without (the model never sees it)
    key(w, Qt.Key.Key_G)
    with_photo = w.shape
    w.remove_photo()
    assert w.photo is None and w.canvas.underlay is None and "Removed" in w.last_message
    w.new_session(confirm=False)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape.n_faces == with_photo.n_faces and np.array_equal(w.shape.mesh.vertices, with_photo.mesh.vertices)


def test_moving_and_scaling_the_photo_with_the_mouse_draws_nothing(window, tmp_path):
    w = window
    assert w.load_photo(_photo_file(tmp_path))
    key(w, Qt.Key.Key_T, Qt.KeyboardModifier.ShiftModifier)
    assert w.act_adjust_photo.isChecked() and w.canvas.adjust_underlay
    before = w.history.current
    draw(w.canvas, [[(0.5, 0.5), (0.55, 0.55), (0.6, 0.6)]])
    assert w.history.current is before  # a drag moves the photo, it draws nothing
    assert w.photo.center == pytest.approx((0.6, 0.6), abs=0.01)
    pos = w.canvas.to_widget(0.6, 0.6)
    for _ in range(3):
        ev = QtGui.QWheelEvent(QtCore.QPointF(pos), QtCore.QPointF(w.canvas.mapToGlobal(pos)), QtCore.QPoint(0, 0),
                               QtCore.QPoint(0, -120), Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier,
                               Qt.ScrollPhase.NoScrollPhase, False)
        QtCore.QCoreApplication.sendEvent(w.canvas, ev)
    assert w.photo.scale == pytest.approx(1.05 ** -3) and w.shape is None  # the wheel scaled the photo, not a shape
    w.fit_photo()
    assert w.photo.center == (0.5, 0.5) and w.photo.scale == 1.0
    key(w, Qt.Key.Key_P)  # picking a tool ends adjusting
    assert not w.act_adjust_photo.isChecked() and not w.canvas.adjust_underlay
    draw(w.canvas, [[(0.3, 0.3), (0.6, 0.3)]])
    assert len(w.history.current.ink) == 1
    w.set_view(w.key[0] + 90, w.key[1])
    key(w, Qt.Key.Key_T, Qt.KeyboardModifier.ShiftModifier)  # no photo at this view: nothing to adjust
    assert not w.act_adjust_photo.isEnabled() and not w.act_adjust_photo.isChecked()
    w.act_adjust_photo.setEnabled(True)
    w.act_adjust_photo.setChecked(True)  # (were it asked for anyway, it says why not)
    assert not w.act_adjust_photo.isChecked() and "no reference photo" in w.last_message


def test_photos_are_saved_autosaved_and_reopened_with_the_session(window, make_window, tmp_path):
    from model.recording import load_session

    w = window
    generated(w)
    assert w.save_session_to(tmp_path / "s0") and not w.unsaved_since_save
    assert w.load_photo(_photo_file(tmp_path, "front.jpg"))
    assert w.unsaved_since_save and w.isWindowModified()  # a new photo is work
    w.underlays[w.key] = w.photo.moved(0.1, 0.05).scaled(1.2).with_opacity(0.6)
    w._photo_changed()
    placed = w.photo.placement()
    assert w.save_session_to(tmp_path / "s.zip") and not w.unsaved_since_save
    w.set_photo_opacity(0.2)
    assert w.unsaved_since_save  # moved, scaled or faded since the save
    sf = load_session(tmp_path / "s.zip")
    assert [u["name"] for u in sf.canvas["underlays"]] == ["front.jpg"]
    w.set_photo_opacity(0.6)  # autosave holds the latest placement
    auto = next((tmp_path / "autosave").rglob("session.json")).parent
    assert load_session(auto).canvas["underlays"][0]["opacity"] == 0.6
    w2 = make_window()
    assert w2.open_session(tmp_path / "s.zip", confirm=False)
    assert w2.photo is not None and w2.photo.placement() == placed and w2.canvas.underlay is w2.photo
    np.testing.assert_array_equal(w2.photo.image, w.photo.image)
    assert not w2.unsaved_since_save
    w2.new_session(confirm=False)
    assert w2.photo is None and w2.underlays == {}


def test_a_broken_photo_file_changes_nothing(window, tmp_path):
    w = window
    assert w.load_photo(_photo_file(tmp_path))
    kept = w.photo
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8\xff not a jpeg")
    assert not w.load_photo(tmp_path / "broken.jpg")
    assert "Could not load the reference photo" in w.last_error and "not an image" in w.last_error
    assert w.photo is kept
    assert not w.load_photo(tmp_path / "missing.png") and w.photo is kept
    pump(10)


def test_the_file_dialog_loads_a_photo_and_remembers_its_folder(window, tmp_path, monkeypatch):
    w = window
    (tmp_path / "pics").mkdir()
    path = _photo_file(tmp_path / "pics")
    seen = []
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        staticmethod(lambda parent, title, start, filt: seen.append(start) or (path, "")))
    w.act_load_photo.trigger()
    assert w.photo is not None and w.photo.name == "photo.png"
    w.act_load_photo.trigger()
    assert seen[-1] == str((tmp_path / "pics").resolve())  # the next dialog opens where the last one chose


def test_a_drop_with_shift_is_a_reference_photo_and_a_photo_loaded_as_a_sketch_says_so(window, tmp_path):
    w = window
    path = _photo_file(tmp_path)
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(path)])
    at = QtCore.QPointF(w.canvas.mapTo(w, w.canvas.rect().center()))
    drop = QtGui.QDropEvent(at, Qt.DropAction.CopyAction, mime, Qt.MouseButton.NoButton, Qt.KeyboardModifier.ShiftModifier)
    w.dropEvent(drop)
    assert w.photo is not None and w.photo.name == "photo.png" and w.history.current.is_blank
    # without Shift an image is the drawing; one that is mostly ink is said to look like a photo
    img = np.full((300, 300), 240, np.uint8)
    img[40:260, 30:270] = np.linspace(10, 120, 240, dtype=np.uint8)[None, :]  # shaded, like a photo's object
    cv2.imwrite(str(tmp_path / "shaded.jpg"), img)
    assert w.open_dropped(tmp_path / "shaded.jpg")
    assert w.history.current.base_kind == "image" and "looks like a photo" in w.last_message
    lines = np.full((300, 300), 255, np.uint8)
    cv2.rectangle(lines, (60, 60), (240, 240), 0, 2)
    cv2.imwrite(str(tmp_path / "lines.png"), lines)
    assert w.load_sketch(tmp_path / "lines.png") and "Press Generate" in w.last_message
