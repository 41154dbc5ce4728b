"""Masked edits in the window (the demo model): what the status bar says about them.

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app_edit.py
"""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, generated, key  # noqa: E402,F401
from PySide6.QtCore import Qt  # noqa: E402

pytestmark = GUI_MARKS


@pytest.fixture
def window(make_window):
    return make_window()


def test_an_edit_whose_mask_reaches_no_part_of_the_shape_says_that_nothing_changed(window, demo, monkeypatch):
    """A small mask on empty canvas, far from the shape: its 3D mask holds no cell, so the edit changed nothing,
    yet the status bar said "Edited in 0.9 s from 2 views"; it says that nothing changed and what to do. A mask
    over the shape still says Edited. (The demo model's depth network is untrained: here it sees no surface in
    the sketch, as a trained one sees none on empty canvas.)"""
    import torch

    w = window
    generated(w)
    monkeypatch.setattr(demo.model, "depth", lambda sketch, *a, **k: torch.ones_like(sketch))
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.03, 0.03), (0.04, 0.03)]])  # a dab in the top left corner
    assert w.history.current.has_mask
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and w.shape.edit_cells == 0, w.last_message
    assert "Nothing changed" in w.last_message and "Edited" not in w.last_message
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)  # the mask back, as the message says
    assert w.history.current.has_mask
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.5), (0.7, 0.5), (0.7, 0.8), (0.3, 0.8)]])  # over the chair's legs
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.35, 0.6), (0.65, 0.6)]])
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and w.shape.edit_cells > 0
    assert "Edited" in w.last_message and "Nothing changed" not in w.last_message


def test_turning_away_from_a_painted_mask_says_that_the_mask_stays_with_its_view(window):
    """A mask painted at one view, then the view turned to draw the edit from another: the status bar said
    "Your strokes at az 30°, el +15° are kept" (no stroke was drawn) and Generate there refined everywhere. It says
    that the mask stays with the view it was painted at; back there it is restored and the edit uses it."""
    w = window
    generated(w)
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.5), (0.7, 0.5), (0.7, 0.8), (0.3, 0.8)]])
    assert w.history.current.has_mask
    w.set_view(120, 15)
    assert "Your mask at az 30" in w.last_message and "kept with that view" in w.last_message, w.last_message
    assert not w.history.current.has_mask
    w.set_view(30, 15)
    assert w.history.current.has_mask
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit"
