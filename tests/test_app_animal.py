"""The animal category in the window: listed in the category box (with its Ctrl+3 shortcut), and,
without trained animal weights, the usual "generation is unavailable" state instead of a crash;
the chair session the window started with is unaffected, and switching back works."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import chair_strokes  # noqa: E402
from PySide6 import QtCore  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

from model.shapes import CATEGORIES  # noqa: E402

Qt = QtCore.Qt


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


def test_animal_is_selectable_and_missing_weights_say_so(make_window, factory, monkeypatch, tmp_path):
    from model import weights
    from model.session import Session

    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path / "no-weights")

    def fac(cat):  # the demo model for chair; the real bundled-weights path for animal
        return Session(cat) if cat == "animal" else factory(cat)

    w = make_window(session_factory=fac)
    assert w.category == "chair" and w.engine_state == "ready"
    items = [w.category_box.itemText(i) for i in range(w.category_box.count())]
    assert items == list(CATEGORIES) and "animal" in items
    assert "Ctrl+3 animal" in w.category_box.toolTip()

    QTest.keyClick(w, Qt.Key.Key_3, Qt.KeyboardModifier.ControlModifier)  # no unsaved work: no question
    assert w.category == "animal" and w.category_box.currentText() == "animal"
    assert w.engine_state == "unavailable"
    assert "animal.pt" in w.engine_error and "does not exist" in w.engine_error
    assert "unavailable" in w.engine_label.text().lower() and "--weights" in w.engine_label.toolTip()
    assert not w.act_generate.isEnabled()
    c = w.canvas
    for poly in chair_strokes(w.view)[:3]:  # drawing still works
        QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(*poly[0]))
        for p in poly[1:]:
            QTest.mouseMove(c, c.to_widget(*p))
        QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(*poly[-1]))
    assert w.history.current.has_ink
    w.generate()  # refused with the message, not a crash
    assert "unavailable" in w.last_message and w.history.current.has_ink

    w.ask = lambda q: True
    w.category_box.setCurrentText("chair")
    assert w.category == "chair" and w.engine_state == "ready"
