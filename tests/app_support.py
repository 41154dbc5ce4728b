"""Helpers for the app tests: a slow session wrapper, the strokes of a chair wireframe, and driving
the window with real mouse and key events (Qt is imported only by the helpers that need it)."""

from __future__ import annotations

import os
import time

import pytest

GUI_MARKS = [
    pytest.mark.gui,
    pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs a display: run under xvfb-run"),
]
"""A GUI test module's ``pytestmark``."""


@pytest.fixture(scope="module", autouse=True)
def demo_one_thread(one_thread, demo):
    """A GUI test module's engine: the demo model, torch on one thread (import it into the module)."""
    assert demo.fit_iou > 0.3, demo.description


def pump(ms: float) -> None:
    """Handle the GUI thread's events for ``ms`` milliseconds, sleeping in Python between rounds. Use it, not
    ``QTest.qWait``, wherever a worker thread must run meanwhile: PySide6's ``qWait`` keeps the GIL for the whole
    wait, so a Python worker thread barely runs (``scripts/qwait_gil.py`` measured ~1 % of its speed during a 1 s
    ``qWait``; test_app_mesh's threaded fits ran past their deadline on an idle 2-core machine), while
    ``time.sleep`` releases it."""
    from PySide6 import QtWidgets

    deadline = time.monotonic() + ms / 1000
    while True:
        QtWidgets.QApplication.processEvents()
        left = deadline - time.monotonic()
        if left <= 0:
            return
        time.sleep(min(0.005, left))


def wait_until(cond, seconds: float = 30.0) -> bool:
    """``pump`` until ``cond()`` holds or ``seconds`` have passed; returns ``cond()``."""
    deadline = time.monotonic() + seconds
    while not cond() and time.monotonic() < deadline:
        pump(10)
    return bool(cond())


class SlowSession:
    """Wraps a session: ``generate`` sleeps ``delay`` seconds first (in the worker thread)."""

    def __init__(self, session, delay: float = 1.0):
        self._s = session
        self.delay = delay
        self.calls = 0

    def generate(self, *a, **k):
        self.calls += 1
        time.sleep(self.delay)
        return self._s.generate(*a, **k)

    def __getattr__(self, name):
        return getattr(self._s, name)


def chair_strokes(view=None) -> list[list[tuple[float, float]]]:
    """Polylines (normalized canvas coordinates) of a simple chair wireframe seen from ``view``
    (the one the README screenshot draws, ``app.screenshot.wireframe_chair``)."""
    from app.screenshot import wireframe_chair
    from model.cameras import View

    return wireframe_chair(view or View(30.0, 15.0))



def draw(canvas, polylines, button=None, modifiers=None):
    """Draw polylines (normalized canvas coordinates) with real mouse events."""
    from PySide6 import QtCore
    from PySide6.QtTest import QTest

    button = QtCore.Qt.MouseButton.LeftButton if button is None else button
    modifiers = QtCore.Qt.KeyboardModifier.NoModifier if modifiers is None else modifiers
    for poly in polylines:
        QTest.mousePress(canvas, button, modifiers, canvas.to_widget(*poly[0]))
        for p in poly[1:]:
            QTest.mouseMove(canvas, canvas.to_widget(*p))
        QTest.mouseRelease(canvas, button, modifiers, canvas.to_widget(*poly[-1]))


def key(w, k, modifiers=None):
    from PySide6 import QtCore
    from PySide6.QtTest import QTest

    QTest.keyClick(w, k, QtCore.Qt.KeyboardModifier.NoModifier if modifiers is None else modifiers)


def draw_chair(w):
    """The chair wireframe drawn at the window's canvas view."""
    from model.cameras import View

    draw(w.canvas, chair_strokes(View(w.view.azimuth, w.view.elevation)))


def generated(w):
    """Draw the chair and Generate; the new shape."""
    from PySide6 import QtCore

    draw_chair(w)
    key(w, QtCore.Qt.Key.Key_G)
    assert w.shape is not None and w.shape.n_faces > 0, w.last_message
    return w.shape


def gated_factory(factory, method: str):
    """``(session_factory, entered, release)``: sessions of ``factory`` whose ``method`` (``"set_scale"``,
    ``"export"``, ``"generate"``...) sets the ``threading.Event`` ``entered`` and waits in the worker thread until
    the test sets ``release`` (a step held running)."""
    import threading

    entered, release = threading.Event(), threading.Event()

    class Gated:
        def __init__(self, session):
            self._s = session

        def __getattr__(self, name):
            attr = getattr(self._s, name)
            if name != method:
                return attr

            def held(*a, **k):
                entered.set()
                assert release.wait(20)
                return attr(*a, **k)

            return held

    return (lambda category: Gated(factory(category))), entered, release


def gated_window(make_window, factory, method: str):
    """``(window, entered, release)``: a threaded window (``make_window``) holding a generated chair, whose
    session's ``method`` is held running as ``gated_factory`` says."""
    from PySide6 import QtCore

    sessions, entered, release = gated_factory(factory, method)
    w = make_window(session_factory=sessions, sync=False)
    assert wait_until(lambda: w.engine_state == "ready", 20) and not w.engine.sync
    draw_chair(w)
    key(w, QtCore.Qt.Key.Key_G)
    assert wait_until(lambda: w.has_shape and not w.engine.busy_on("shape"), 30), w.last_message
    return w, entered, release


def gated_scale_window(make_window, factory):
    """``gated_window`` holding ``set_scale`` (a scale step held running)."""
    return gated_window(make_window, factory, "set_scale")


def grab_array(widget):
    """The widget's pixels at its logical size (HiDPI grabs are scaled down), (H, W, 3) uint8."""
    import numpy as np
    from PySide6 import QtCore, QtGui

    img = widget.grab().toImage()
    if img.size() != widget.size():
        img = img.scaled(widget.size(), QtCore.Qt.AspectRatioMode.IgnoreAspectRatio,
                         QtCore.Qt.TransformationMode.SmoothTransformation)
    img = img.convertToFormat(QtGui.QImage.Format.Format_RGB888)
    h, w, bpl = img.height(), img.width(), img.bytesPerLine()
    return np.frombuffer(img.constBits(), np.uint8).reshape(h, bpl)[:, : 3 * w].reshape(h, w, 3).copy()
