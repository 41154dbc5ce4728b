"""The canvas's tools in the window, as a user drives them (under Xvfb): the sizes the sliders show,
the eraser, the selection, and the messages they give."""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, key, pump  # noqa: E402,F401
from PySide6 import QtCore  # noqa: E402

pytestmark = GUI_MARKS

Qt = QtCore.Qt


@pytest.fixture
def window(make_window):
    return make_window()


def test_the_eraser_and_mask_brush_are_as_wide_as_the_slider_says_from_the_start(window):
    """The brush slider showed 28 px at the start while the canvas erased and masked with its own default of 24 px
    (the slider's slot only ran once the slider was moved)."""
    from app.sketch import Tool

    w = window
    c = w.canvas
    assert (c.pen_px, c.brush_px, c.smoothing) == (w.pen_slider.value(), w.brush_slider.value(),
                                                  w.smooth_slider.value())
    draw(c, [[(0.2, 0.5), (0.8, 0.5)]])
    for tool in (Tool.ERASER, Tool.MASK):
        w.set_tool(tool)
        draw(c, [[(0.5, 0.4), (0.5, 0.6)]])
        s = (w.history.current.mask if tool is Tool.MASK else w.history.current.ink)[-1]
        assert s.tool is tool and s.width * c.area().width() == pytest.approx(w.brush_slider.value())
        assert w._slider_labels[w.brush_slider].text() == f"{w.brush_slider.value()}px"


def test_erasing_an_empty_canvas_keeps_no_draft_and_no_undo_step(window):
    """The eraser dragged over an empty canvas (a novice trying the tools, or after Clear) was kept as a stroke:
    an undo step that did nothing, and the empty canvas counted as strokes not generated, so turning the view
    said "Your strokes at az 30° are kept" and kept a draft of nothing."""
    from app.sketch import Tool

    w = window
    w.set_tool(Tool.ERASER)
    draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])
    assert not w.history.can_undo and not w.history.dirty and not w.act_undo.isEnabled()
    assert "Nothing to erase" in w.last_message
    key(w, Qt.Key.Key_Right)
    assert w.key == (45, 15) and len(w.drafts) == 0 and "kept" not in w.last_message
    w.set_tool(Tool.PEN)
    draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])
    key(w, Qt.Key.Key_C)  # cleared: nothing left to erase either
    w.set_tool(Tool.ERASER)
    n = len(w.history.states)
    draw(w.canvas, [[(0.5, 0.4), (0.5, 0.6)]])
    assert len(w.history.states) == n and not w.history.current.ink
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)  # the undo brings the stroke back, as before
    draw(w.canvas, [[(0.5, 0.4), (0.5, 0.6)]])  # and the eraser erases it
    cur = w.history.current
    assert [s.tool for s in cur.ink] == [Tool.PEN, Tool.ERASER] and not cur.raster()[128, 126:131].any()
