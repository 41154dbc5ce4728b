"""Opening damaged sessions, autosave without a model or while a session opens, and picking which autosave
File > Recover autosave restores (app/window_files.py)."""

import json

import cv2
import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, draw_chair, key, pump, wait_until  # noqa: E402,F401
from PySide6.QtCore import Qt  # noqa: E402

pytestmark = GUI_MARKS


def _sketch_png(tmp_path):
    img = np.full((256, 256), 255, np.uint8)
    cv2.rectangle(img, (70, 60), (190, 200), 0, 3)
    p = tmp_path / "box.png"
    cv2.imwrite(str(p), img)
    return p


def _saved(w, path):
    assert w.save_session_to(path), w.last_message
    wait_until(lambda: not w.engine.busy_on("save"), 20)
    assert (path / "session.json").is_file(), w.last_message
    return path


def test_a_damaged_canvas_image_leaves_the_rest_of_the_session_to_open(make_window, tmp_path):
    """A truncated canvas PNG (the loaded sketch image under the strokes) made the whole session unopenable.
    The rest opens (the shape, the strokes), the message names the damaged file, and Save does not write over
    the folder that still holds it."""
    w1 = make_window()
    assert w1.load_sketch(_sketch_png(tmp_path))
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.has_shape
    draw(w1.canvas, [[(0.2, 0.8), (0.8, 0.8)]])  # not generated yet
    p = _saved(w1, tmp_path / "s")
    bases = json.loads((p / "session.json").read_text())["canvas"]["bases"]
    assert bases
    damaged = p / bases[0]
    damaged.write_bytes(damaged.read_bytes()[:60])
    before = damaged.read_bytes()
    w2 = make_window()
    assert w2.open_session(p, confirm=False), w2.last_message
    assert w2.has_shape and w2.shape.n_faces == w1.shape.n_faces
    assert w2.history.current.ink == w1.history.current.ink and w2.history.current.base is None
    assert bases[0] in w2.last_error and "left out" in w2.last_error
    assert w2.session_file is None and w2.unsaved_since_save  # not the file's: Save asks where
    assert not w2.save_session_to(p) and "Not saved" in w2.last_message
    assert damaged.read_bytes() == before
    assert w2.save_session_to(tmp_path / "new")  # elsewhere it saves
    wait_until(lambda: not w2.engine.busy_on("save"), 20)
    assert (tmp_path / "new" / "session.json").is_file()


def test_a_damaged_step_sketch_opens_the_steps_before_it(make_window, tmp_path):
    """A garbage step sketch: the steps before it open, the message says which steps were left out and why."""
    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    first = w1.shape.n_faces
    w1.set_view(120, 15)
    key(w1, Qt.Key.Key_G)
    assert w1.shape.kind == "refine"
    p = _saved(w1, tmp_path / "s")
    steps = json.loads((p / "session.json").read_text())["steps"]
    (p / steps[1]["sketch"]).write_bytes(b"not a png at all")
    w2 = make_window()
    assert w2.open_session(p, confirm=False), w2.last_message
    assert w2.has_shape and w2.shape.n_faces == first and w2.shape.n_views == 1
    assert "the last 1 shape step (from step 2 of 2" in w2.last_error and steps[1]["sketch"] in w2.last_error
    assert (p / steps[1]["sketch"]).read_bytes() == b"not a png at all"
