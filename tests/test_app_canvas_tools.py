"""The canvas's tools in the window, as a user drives them (under Xvfb): the sizes the sliders show,
the eraser, the selection, and the messages they give."""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import (  # noqa: E402,F401
    GUI_MARKS,
    demo_one_thread,
    draw,
    draw_chair,
    gated_scale_window,
    generated,
    key,
    pump,
    wait_until,
)
from PySide6 import QtCore, QtGui  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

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
    assert (c.brush_px, c.smoothing) == (w.brush_slider.value(), w.smooth_slider.value())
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


def _wheel_notch(canvas, x, y, buttons=Qt.MouseButton.NoButton):
    pos = QtCore.QPointF(canvas.to_widget(x, y))
    ev = QtGui.QWheelEvent(pos, canvas.mapToGlobal(pos), QtCore.QPoint(0, 0), QtCore.QPoint(0, 120), buttons,
                           Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase, False)
    QtCore.QCoreApplication.sendEvent(canvas, ev)


def test_the_wheel_turned_mid_stroke_does_not_scale_the_shape_under_the_stroke(window):
    """A wheel notch while the left button drew a stroke scaled the shape under it: the points drawn before the notch
    stayed where they were on the canvas while the shape grew 1.1x, so the stroke no longer lay where it was drawn
    on the shape (and with the preview its points before and after the notch did not join)."""
    w = window
    generated(w)
    c = w.canvas
    steps = len(w.shape.timeline)
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.2))
    QTest.mouseMove(c, c.to_widget(0.8, 0.3))
    _wheel_notch(c, 0.8, 0.3, Qt.MouseButton.LeftButton)
    assert w.shape.scale == 1.0 and len(w.shape.timeline) == steps and c.preview_zoom == 1.0
    assert "Finish the stroke first" in w.last_message
    QTest.mouseMove(c, c.to_widget(0.8, 0.4))
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.4))
    s = w.history.current.ink[-1]
    assert s.points[0] == pytest.approx((0.8, 0.2), abs=0.005) and s.points[-1] == pytest.approx((0.8, 0.4), abs=0.005)
    _wheel_notch(c, 0.5, 0.5)  # the button up: the wheel scales the shape
    assert w.shape.scale == pytest.approx(1.1)
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.2, 0.2))
    QTest.mouseMove(c, c.to_widget(0.2, 0.3))
    for k in (Qt.Key.Key_Plus, Qt.Key.Key_Minus, Qt.Key.Key_0):  # nor the keys that scale like it, mid-stroke
        key(w, k)
        assert w.shape.scale == pytest.approx(1.1) and c.preview_zoom == 1.0, k
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.2, 0.3))
    assert w.history.current.ink[-1].points[0] == pytest.approx((0.2, 0.2), abs=0.005)


def test_a_stroke_drawn_while_a_scale_step_runs_stays_on_the_shape_when_it_replies(make_window, factory):
    """A stroke begun while a wheel notch's scale step ran (drawn through the wheel's preview, on the shape as
    shown) and still drawn when the step replied: the canvas's strokes were zoomed with the shape, the stroke
    being drawn was not, so its points from before the reply lay 1.1x nearer the middle than where they were
    drawn, and the stroke jumped where the reply came."""
    w, entered, release = gated_scale_window(make_window, factory)
    c = w.canvas
    try:
        _wheel_notch(c, 0.5, 0.5)
        assert wait_until(entered.is_set, 10)  # the worker is in the scale step
        assert c.preview_zoom == pytest.approx(1.1)
        QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.2))
        QTest.mouseMove(c, c.to_widget(0.8, 0.3))
    finally:
        release.set()
    assert wait_until(lambda: w.shape.scale == pytest.approx(1.1) and not w.engine.busy_on("shape"), 30)
    assert c.drawing and c.preview_zoom == 1.0
    QTest.mouseMove(c, c.to_widget(0.8, 0.4))
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.4))
    s = w.history.current.ink[-1]
    assert s.points[0] == pytest.approx((0.8, 0.2), abs=0.005), s.points  # under the pointer on the scaled shape
    assert all(x == pytest.approx(0.8, abs=0.005) for x, _ in s.points), s.points


def test_select_all_takes_a_stroke_drawn_past_the_edge_whole_and_moving_it_loses_nothing(window):
    """Ctrl+A's lasso ran along the canvas's edge: a stroke drawn on past it was cut there into pixels, and moving
    the drawing (to centre it, as the off-centre tip says) lost what lay past the edge and made the rest pixels.
    On an empty canvas it said "Nothing is drawn inside the lasso" (no lasso was drawn)."""
    import numpy as np

    w = window
    c = w.canvas
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    assert "Nothing is drawn yet" in w.last_message and c.selection is None
    w.set_tool(w.canvas.tool.PEN)
    draw(c, [[(0.5, 0.5), (0.8, 0.5), (1.1, 0.5)], [(0.3, 0.3), (0.3, 0.6)]])
    drawn = w.history.current
    assert max(x for x, _ in drawn.ink[0].points) > 1.05  # the widget is wider than the canvas's square
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    assert c.selection is not None and len(c.selection.strokes) == 2
    draw(c, [[(0.5, 0.5), (0.3, 0.5)]])  # dragged 0.2 to the left
    cur = w.history.current
    assert len(cur.ink) == 2 and cur.base is None  # strokes, not pixels
    row = np.nonzero(cur.raster()[128])[0]
    assert row.max() >= 225  # the part drawn past the edge (to 1.1) is on the canvas now, to about 0.9
    for moved, was in zip(cur.ink, drawn.ink):
        assert np.allclose(np.asarray(moved.points) - np.asarray(was.points), (-51 / 256, 0.0))
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_H)  # mirrored about the canvas's middle, as a lasso along its edges did
    assert np.allclose([1.0 - x for x, _ in w.history.current.ink[1].points], [x for x, _ in drawn.ink[1].points])


def test_a_stroke_drawn_through_a_shape_undo_of_a_scaling_stays_on_the_shape(window):
    """Undo shape (Ctrl+Alt+Z) of a wheel's scaling while a stroke was being drawn: the canvas's strokes were zoomed
    back with the shape, the stroke being drawn was not, so its points from before lay 1.1x off the shape."""
    w = window
    generated(w)
    c = w.canvas
    _wheel_notch(c, 0.5, 0.5)
    assert w.shape.scale == pytest.approx(1.1)
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.2))
    QTest.mouseMove(c, c.to_widget(0.8, 0.3))
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier)
    assert w.shape.scale == pytest.approx(1.0) and c.drawing
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.3))
    s = w.history.current.ink[-1]
    on_shape = (0.5 + 0.3 / 1.1, 0.5 - 0.3 / 1.1)  # where (0.8, 0.2) on the 1.1x shape lies on the shape at 1.0
    assert s.points[0] == pytest.approx(on_shape, abs=0.005), s.points


class _Paints(QtCore.QObject):
    def __init__(self):
        super().__init__()
        self.n = 0

    def eventFilter(self, obj, ev):
        if ev.type() == QtCore.QEvent.Type.Paint:
            self.n += 1
        return False


def test_the_brush_ring_under_the_mouse_follows_the_brush_size_keys_at_once(window):
    """Shift+] (or the slider) changed the brush size while the eraser's ring hovered on the canvas, but the canvas
    was not repainted: the ring kept the old size until the mouse moved."""
    from app.sketch import Tool

    w = window
    c = w.canvas
    w.set_tool(Tool.ERASER)
    QTest.mouseMove(c, c.to_widget(0.5, 0.5))
    pump(50)
    paints = _Paints()
    c.installEventFilter(paints)
    try:
        was = w.brush_slider.value()
        w.brush_slider.setValue(was + 4)  # what Shift+] does
        pump(50)
        assert c.brush_px == was + 4 and paints.n >= 1
    finally:
        c.removeEventFilter(paints)


def test_taking_away_from_a_mask_that_is_not_there_keeps_no_draft(window):
    """Shift + mask brush (or the Ctrl+Shift lasso) over a canvas without a mask was kept as a mask stroke: an undo
    step that did nothing, and the empty canvas counted as holding strokes, so turning the view kept a draft of
    nothing ("Your strokes at az 30° are kept")."""
    from app.sketch import Tool

    w = window
    w.set_tool(Tool.MASK)
    shift, ctrl = Qt.KeyboardModifier.ShiftModifier, Qt.KeyboardModifier.ControlModifier
    draw(w.canvas, [[(0.5, 0.4), (0.5, 0.6)]], modifiers=shift)
    draw(w.canvas, [[(0.3, 0.3), (0.6, 0.3), (0.6, 0.6), (0.3, 0.6)]], modifiers=shift | ctrl)
    assert not w.history.can_undo and not w.history.dirty and not w.history.current.mask
    assert "no editing mask" in w.last_message
    key(w, Qt.Key.Key_Right)
    assert w.key == (45, 15) and len(w.drafts) == 0
    draw(w.canvas, [[(0.4, 0.5), (0.6, 0.5)]])  # a mask: Shift takes part of it away as before
    draw(w.canvas, [[(0.5, 0.4), (0.5, 0.6)]], modifiers=shift)
    assert [m.tool for m in w.history.current.mask] == [Tool.MASK, Tool.UNMASK]


def test_a_stroke_drawn_wholly_beside_the_canvas_square_is_not_kept(window):
    """The canvas widget is wider than its square: a pen stroke drawn in the grey margin beside it showed nothing,
    yet was kept: an invisible undo step, and the blank canvas counted as strokes, kept as a draft when the view
    turned. A stroke that reaches the square (a line across it from margin to margin) is kept as before."""
    from app.sketch import Tool

    w = window
    c = w.canvas
    assert c.to_widget(-0.05, 0.5).x() > 0  # the margin is part of the widget
    for tool in (Tool.PEN, Tool.LINE, Tool.BAR, Tool.MASK):
        w.set_tool(tool)
        draw(c, [[(-0.09, 0.3), (-0.05, 0.6)]])
        assert not w.history.can_undo and not w.history.dirty, tool
        assert "outside the canvas" in w.last_message, tool
    w.set_tool(Tool.LINE)
    draw(c, [[(-0.08, 0.5), (1.08, 0.5)]])  # across the square
    assert len(w.history.current.ink) == 1 and w.history.current.raster()[128].all()
    key(w, Qt.Key.Key_Right)
    assert len(w.drafts) == 1  # (the line is a draft; the margin strokes were nothing)


def test_reaches_image_for_strokes_beside_across_and_around_the_square():
    from app.sketch import Stroke, Tool, reaches_image

    beside = Stroke(Tool.PEN, ((-0.1, 0.2), (-0.05, 0.8)), 3 / 512)
    across = Stroke(Tool.LINE, ((-0.1, 0.5), (1.1, 0.5)), 3 / 512)
    edge = Stroke(Tool.PEN, ((-0.004, 0.5), (-0.004, 0.6)), 4 / 256)  # its width reaches over the edge
    around = Stroke(Tool.MASK_AREA, ((-0.2, -0.2), (1.2, -0.2), (1.2, 1.2), (-0.2, 1.2)), 1 / 256)
    inside = Stroke(Tool.PEN, ((0.5, 0.5),), 3 / 512)
    assert not reaches_image(beside)
    assert all(reaches_image(s) for s in (across, edge, around, inside))


def test_clear_mask_without_a_mask_says_so(window):
    """Clear mask (Shift+C) with no mask did nothing without a word."""
    w = window
    draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])
    w.last_message = ""
    key(w, Qt.Key.Key_C, Qt.KeyboardModifier.ShiftModifier)
    assert "no editing mask" in w.last_message and len(w.history.current.ink) == 1 and not w.history.current.mask


def test_an_arrow_key_with_the_view_locked_says_it_is_locked(window):
    """With Lock view on, the arrow keys' actions were disabled: pressing one did nothing without a word (a right-drag
    said "The view is locked: press K to unlock it")."""
    w = window
    key(w, Qt.Key.Key_K)
    for k in (Qt.Key.Key_Right, Qt.Key.Key_Left, Qt.Key.Key_Up, Qt.Key.Key_Down):
        w.last_message = ""
        key(w, k)
        assert w.key == (30, 15) and "locked" in w.last_message and "K" in w.last_message, k
    key(w, Qt.Key.Key_K)
    key(w, Qt.Key.Key_Right)
    assert w.key == (45, 15)


def test_a_masked_edit_says_when_strokes_outside_the_mask_were_left_out(window):
    """A masked edit changes only the masked region: strokes drawn outside the mask changed nothing, and the reply
    said just "Edited ..." (the strokes then counted as generated). It now says so, and how to use them."""
    from app.sketch import Tool

    w = window
    generated(w)
    w.set_view(120, 15)
    w.set_tool(Tool.MASK)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    w.set_tool(Tool.PEN)
    draw(w.canvas, [[(0.4, 0.2), (0.6, 0.22)]])  # inside the mask
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and "Edited" in w.last_message and "outside the mask" not in w.last_message
    w.set_tool(Tool.MASK)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    w.set_tool(Tool.PEN)
    draw(w.canvas, [[(0.4, 0.2), (0.6, 0.22)], [(0.1, 0.85), (0.45, 0.9)]])  # the second far from the mask
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and "Edited" in w.last_message
    assert "outside the mask leaves the shape as it was" in w.last_message and "Shift+C" in w.last_message
    # the reference sketch arriving after the mask and strokes (a slow engine) is the shape's, not a change outside
    from app.sketch import SketchHistory

    ref = w.history.current.base
    w.set_view(200, 15)
    w.history = SketchHistory()
    w._refresh_all()
    w.set_tool(Tool.MASK)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    w.set_tool(Tool.PEN)
    draw(w.canvas, [[(0.4, 0.2), (0.6, 0.22)]])
    w._put_reference(ref)
    w._refresh_all()
    assert w.history.current.base_kind == "reference" and w.history.dirty
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and "outside the mask" not in w.last_message, w.last_message


def test_the_view_does_not_turn_while_the_selection_is_dragged(window):
    """An arrow key pressed while the selection was dragged turned the view: the canvas the move was on went (kept
    as a draft, the move cut short) and the drag went on over the new view's canvas. The view waits for the
    button, as it does while a stroke is drawn."""
    import numpy as np

    w = window
    c = w.canvas
    draw(c, [[(0.3, 0.3), (0.3, 0.6)]])
    drawn = w.history.current
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    assert c.selection is not None
    view = w.key
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.3, 0.45))
    QTest.mouseMove(c, c.to_widget(0.4, 0.45))
    assert c.dragging
    key(w, Qt.Key.Key_Right)
    assert w.key == view and "Finish the move first" in w.last_message
    QTest.mouseMove(c, c.to_widget(0.5, 0.45))
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.5, 0.45))
    moved = w.history.current
    assert np.allclose(np.asarray(moved.ink[0].points)[:, 0] - np.asarray(drawn.ink[0].points)[:, 0], 0.2, atol=0.01)
    key(w, Qt.Key.Key_Right)  # the button up: the view turns
    assert w.key != view


def test_space_drag_in_the_window_pans_the_zoomed_canvas_without_an_undo_step(window):
    """Only the middle button panned the zoomed canvas. Space + left drag pans it now, with the view slider just
    moved holding the keyboard focus: no stroke, no undo step, no draft."""
    w = window
    c = w.canvas
    draw(c, [[(0.3, 0.3), (0.6, 0.3)]])
    before = w.history.current
    key(w, Qt.Key.Key_Equal, Qt.KeyboardModifier.ControlModifier)
    assert c.zoom > 1.0
    w.az_slider.setFocus()
    p0 = c.to_widget(0.5, 0.5)
    QTest.mouseMove(c, p0)
    QtCore.QCoreApplication.sendEvent(c, QtGui.QEnterEvent(QtCore.QPointF(p0), QtCore.QPointF(p0),
                                                            QtCore.QPointF(c.mapToGlobal(p0))))
    QTest.keyPress(w.az_slider, Qt.Key.Key_Space)
    start = c._center
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    QTest.mouseMove(c, QtCore.QPoint(p0.x() + 80, p0.y() + 40))
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                       QtCore.QPoint(p0.x() + 80, p0.y() + 40))
    QTest.keyRelease(w.az_slider, Qt.Key.Key_Space)
    assert c._center[0] < start[0] and c._center[1] < start[1]
    assert w.history.current is before and not w.history.can_redo and len(w.history.states) == 2


def test_select_all_and_delete_on_a_reference_sketch_leaves_an_empty_canvas(window):
    """Ctrl+A then Delete on the reference sketch of a new view left an empty "loaded image": strokes not
    generated as far as the window knew (turning the view kept a draft of nothing, the work counted as changed).
    Deleting everything leaves an empty canvas, which the next reference sketch (R) fills again."""
    w = window
    generated(w)
    key(w, Qt.Key.Key_Right)
    assert w.history.current.base_kind == "reference" and w.history.current.has_ink
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_Delete)
    cur = w.history.current
    assert cur.base is None and not cur.ink and not cur.has_ink and cur.base_kind == ""
    assert not w.history.dirty and w.history.can_undo
    key(w, Qt.Key.Key_Right)
    assert len(w.drafts) == 0 and "kept" not in w.last_message, w.last_message


def test_a_draft_restored_after_the_shape_changed_lies_over_the_current_shape_s_reference(window):
    """Strokes kept at a view (a draft), the shape refined from another view, back at the first: the draft came
    back over the old shape's reference sketch (what Generate then sent with the strokes) until R was pressed. Its
    reference sketch is now the current shape's, the strokes as drawn; undoing them leaves that reference, clean."""
    import numpy as np

    from model.cameras import View

    w = window
    generated(w)
    key(w, Qt.Key.Key_Right)
    b = w.key
    old_ref = w.history.current.base
    assert w.history.current.base_kind == "reference"
    draw(w.canvas, [[(0.1, 0.1), (0.3, 0.12)]])
    drawn = w.history.current
    key(w, Qt.Key.Key_Right)
    key(w, Qt.Key.Key_Right)
    assert b in w.drafts
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)  # the reference taken away and the chair drawn:
    key(w, Qt.Key.Key_Delete)  # a refine that changes the shape
    key(w, Qt.Key.Key_P)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "refine", w.last_message
    now = np.asarray(w.engine.holder.session.reference_sketch(View(*map(float, b))).sketch, np.float32)
    assert not np.array_equal(now, old_ref)  # (the shape changed at that view)
    w.set_view(*b)
    cur = w.history.current
    assert cur.base_kind == "reference" and np.array_equal(cur.base, now)
    assert cur.ink == drawn.ink and w.history.dirty
    assert "Restored your strokes" in w.last_message and "current shape" in w.last_message, w.last_message
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert np.array_equal(w.history.current.base, now) and not w.history.current.ink and not w.history.dirty
    key(w, Qt.Key.Key_Right)  # nothing new there now: no draft
    assert b not in w.drafts


def test_a_draft_over_a_loaded_drawing_keeps_it_when_it_comes_back(window, tmp_path):
    """Only the engine's reference sketch is replaced under a restored draft: a drawing the user loaded stays, and
    after the shape changed the message says so (not that the reference sketch under the strokes is the new one)."""
    import cv2
    import numpy as np

    w = window
    generated(w)
    key(w, Qt.Key.Key_Right)
    b = w.key
    img = np.full((256, 256), 255, np.uint8)
    cv2.rectangle(img, (60, 60), (190, 200), 0, 2)
    cv2.imwrite(str(tmp_path / "mine.png"), img)
    assert w.load_sketch(tmp_path / "mine.png")
    mine = w.history.current
    key(w, Qt.Key.Key_Right)
    w.set_view(*b)
    assert w.history.current is mine and mine.base_kind == "image"
    key(w, Qt.Key.Key_Right)
    key(w, Qt.Key.Key_Right)
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_Delete)
    key(w, Qt.Key.Key_P)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "refine", w.last_message
    w.set_view(*b)
    cur = w.history.current
    assert cur.base_kind == "image" and np.array_equal(cur.base, mine.base) and cur.ink == mine.ink
    assert "your drawing here stays" in w.last_message and "R puts" in w.last_message, w.last_message


def test_ctrl_z_after_a_late_reference_sketch_takes_back_the_stroke_not_the_reference(window):
    """A stroke drawn on a new view before its reference sketch came (the engine busy): the reference was pushed on
    top, and Ctrl+Z took the reference sketch away, leaving the stroke. It goes under the strokes."""
    from app.sketch import SketchHistory

    w = window
    generated(w)
    key(w, Qt.Key.Key_Right)
    ref = w.history.current.base
    key(w, Qt.Key.Key_Right)
    w.history = SketchHistory()  # (as before its reference sketch comes)
    w._refresh_all()
    draw(w.canvas, [[(0.1, 0.1), (0.3, 0.1)]])
    w._put_reference(ref)
    w._refresh_all()
    assert w.history.current.base is ref and len(w.history.current.ink) == 1
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    cur = w.history.current
    assert not cur.ink and cur.base is ref and not w.history.dirty and not w.act_undo.isEnabled()


def test_a_draft_restored_and_generated_at_once_gets_the_new_shape_s_reference(make_window):
    """The reference sketch asked for a restored draft came while a Generate pressed at once was running: it was
    left out (the step holds the draft's states), and the draft's stale reference stayed under the strokes for
    good. It is asked again and comes after the step, from the shape the step made."""
    import numpy as np

    from model.cameras import View

    w = make_window(sync=False)
    assert wait_until(lambda: w.engine_state == "ready", 20)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert wait_until(lambda: w.has_shape and not w.engine.busy, 30), w.last_message
    w.set_view(120, 15)
    assert wait_until(lambda: not w.engine.busy, 20)
    draw(w.canvas, [[(0.1, 0.1), (0.3, 0.12)]])
    w.set_view(200, 15)
    assert wait_until(lambda: not w.engine.busy, 20)
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_Delete)
    key(w, Qt.Key.Key_P)
    draw_chair(w)
    key(w, Qt.Key.Key_G)  # the shape changes while the draft at 120 is away
    assert wait_until(lambda: w.shape.kind == "refine" and not w.engine.busy, 30), w.last_message
    w.set_view(120, 15)  # its reference sketch asked for...
    key(w, Qt.Key.Key_G)  # ...and Generate pressed before it comes
    assert wait_until(lambda: not w.engine.busy and w.shape.n_views == 3, 30), w.last_message
    pump(50)
    assert not w.engine.busy
    now = np.asarray(w.engine.holder.session.reference_sketch(View(120.0, 15.0)).sketch, np.float32)
    cur = w.history.current
    assert cur.base_kind == "reference" and np.array_equal(cur.base, now) and len(cur.ink) == 1
    assert not w.history.dirty  # generated: not a draft to keep


def test_a_late_reference_sketch_leaves_a_loaded_drawing_and_r_replaces_it(window, tmp_path):
    """A sketch image loaded on a new view before its reference sketch came (the engine busy): the reference
    sketch, arriving, took the loaded drawing's place (pushed on top). It stays, the user is told, and R (asked for)
    puts the reference sketch in its place."""
    import cv2
    import numpy as np

    from app.sketch import SketchHistory

    w = window
    generated(w)
    key(w, Qt.Key.Key_Right)
    w.history = SketchHistory()  # (as before its reference sketch comes)
    w._refresh_all()
    img = np.full((256, 256), 255, np.uint8)
    cv2.rectangle(img, (60, 60), (190, 200), 0, 2)
    cv2.imwrite(str(tmp_path / "mine.png"), img)
    assert w.load_sketch(tmp_path / "mine.png")
    mine = w.history.current
    w._request_reference()  # the view's own request, replying late
    assert w.history.current is mine and mine.base_kind == "image"
    assert "your own drawing stays" in w.last_message and "R puts" in w.last_message, w.last_message
    key(w, Qt.Key.Key_R)
    assert w.history.current.base_kind == "reference"
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current is mine


def test_select_all_takes_back_strokes_moved_past_the_canvas_edge(window):
    """A drawing dragged wholly past the canvas's edge (moving the selection): its strokes are kept (work, a draft
    when the view turns) but Ctrl+A said "Nothing is drawn yet", so they could not be selected and dragged back."""
    w = window
    c = w.canvas
    draw(c, [[(0.6, 0.4), (0.8, 0.45)]])
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    w.edit_selection("move", (0.5, 0.0))  # (a drag past the edge of the widget too)
    cur = w.history.current
    assert not cur.has_ink and len(cur.ink) == 1 and w.history.dirty
    key(w, Qt.Key.Key_Escape)
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    assert c.selection is not None and len(c.selection.strokes) == 1, w.last_message
    w.edit_selection("move", (-0.5, 0.0))
    assert w.history.current.has_ink


def test_a_tool_picked_while_space_is_held_keeps_the_hand_and_gets_its_cursor_after(window):
    """V pressed while Space was held (the hand showing) put the Select tool's cross in the hand's place, and Space's
    release then brought back the pen's arrow for the Select tool."""
    w = window
    c = w.canvas
    QTest.keyPress(c, Qt.Key.Key_Space)
    assert c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    key(w, Qt.Key.Key_V)
    assert c.tool is c.tool.SELECT and c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    QTest.keyRelease(c, Qt.Key.Key_Space)
    assert c.cursor().shape() == Qt.CursorShape.CrossCursor
    key(w, Qt.Key.Key_P)
    assert c.cursor().shape() == Qt.CursorShape.ArrowCursor
