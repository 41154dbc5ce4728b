"""File > Play back session's window (app.playback) on sessions that are not whole: a damaged step sketch."""

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, chair_strokes, demo_one_thread, wait_until  # noqa: E402,F401
from PySide6 import QtGui  # noqa: E402

pytestmark = GUI_MARKS


def _three_steps(demo, tmp_path):
    import cv2

    from model.cameras import View
    from model.recording import Recorder, engine_settings
    from model.session import Session

    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", None, engine_settings(s))
    for az in (30.0, 90.0, 150.0):
        sk = np.zeros((256, 256), np.float32)
        for poly in chair_strokes(View(az, 15.0)):
            cv2.polylines(sk, [(np.asarray(poly) * 255).round().astype(np.int32)], False, 1.0, 2)
        rec.generate(s, sk, View(az, 15.0))
    return rec.save(tmp_path / "three")


def test_a_damaged_step_sketch_is_said_at_its_step_and_the_rest_plays(qtbot, demo, tmp_path):
    """A session read with its damaged files left out (``load_session(path, damaged)``, as File > Open session
    reads one): the playback window raised at the damaged sketch's step, so the session could not be played at
    all; the step now says its sketch cannot be read, and shows its mesh, and every other step plays."""
    from app.playback import PlaybackWindow
    from model.recording import load_session

    path = _three_steps(demo, tmp_path)
    rel = load_session(path).steps[1]["sketch"]
    (path / rel).write_bytes((path / rel).read_bytes()[:40])  # a copy cut short
    damaged = []
    sf = load_session(path, damaged)
    assert [d[0] for d in damaged] == [rel]
    pb = PlaybackWindow(sf)
    qtbot.addWidget(pb)
    for i in range(3):
        pb.slider.setValue(i)
        assert pb.index == i and pb.viewer.n_faces > 0 and not pb.sketch_label.pixmap().isNull()
        assert (rel in pb.step_label.text()) == (i == 1), pb.step_label.text()
    pb.play_button.setChecked(True)  # plays through it
    pb.slider.setValue(0)
    pb._tick()
    pb._tick()
    assert pb.index == 2
    pb.close()


def test_a_damaged_mask_leaves_its_steps_sketch_shown(qtbot, demo, tmp_path):
    """A masked edit whose mask file is damaged showed the step as 'unreadable sketch' (its sketch, which reads
    well, was left out with the mask); the sketch shows, untinted, and the label names the damaged mask."""
    import cv2

    from app.playback import PlaybackWindow
    from model.cameras import View
    from model.recording import Recorder, engine_settings, load_session
    from model.session import Session

    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", None, engine_settings(s))
    sk = np.zeros((256, 256), np.float32)
    for poly in chair_strokes(View(30.0, 15.0)):
        cv2.polylines(sk, [(np.asarray(poly) * 255).round().astype(np.int32)], False, 1.0, 2)
    rec.generate(s, sk, View(30.0, 15.0))
    mask = np.zeros((256, 256), bool)
    mask[20:120, 20:120] = True
    rec.generate(s, sk, View(30.0, 15.0), mask=mask)
    path = rec.save(tmp_path / "masked")
    rel = load_session(path).steps[1]["mask"]
    (path / rel).write_bytes((path / rel).read_bytes()[:40])
    damaged = []
    pb = PlaybackWindow(load_session(path, damaged))
    qtbot.addWidget(pb)
    assert [d[0] for d in damaged] == [rel]
    pb.slider.setValue(1)
    img = pb.sketch_label.pixmap().toImage().convertToFormat(QtGui.QImage.Format.Format_Grayscale8)
    px = np.frombuffer(img.constBits(), np.uint8).reshape(img.height(), img.bytesPerLine())[:, : img.width()]
    assert px.min() < 80, "the sketch's dark strokes are shown"  # (the 'unreadable sketch' cell's text is grey)
    assert rel in pb.step_label.text() and pb.viewer.n_faces > 0
    pb.close()


def test_the_sketch_grows_with_the_window(qtbot, demo, tmp_path):
    """The step's sketch was scaled to its side of the window when the step was shown, and stayed that size when
    the window was made larger (a 256-pixel square in a maximized window)."""
    from app.playback import PlaybackWindow
    from model.recording import load_session

    pb = PlaybackWindow(load_session(_three_steps(demo, tmp_path)))
    qtbot.addWidget(pb)
    pb.resize(700, 420)
    pb.show()
    assert wait_until(lambda: pb.isVisible(), 5)
    pb.resize(1500, 950)
    assert wait_until(lambda: pb.sketch_label.height() > 600, 10), pb.sketch_label.size()
    side = min(pb.sketch_label.width(), pb.sketch_label.height())
    assert pb.sketch_label.pixmap().width() >= side - 4 > 600
    pb.close()
