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
