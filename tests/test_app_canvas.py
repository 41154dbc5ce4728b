"""The sketch canvas alone (no window, no model), driven with real mouse and focus events under Xvfb:
what a drag does when its release never comes, and what a click without a drag shows."""

import pytest

pytest.importorskip("PySide6")

from app_support import GUI_MARKS, grab_array  # noqa: E402
from PySide6 import QtCore, QtGui  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

pytestmark = GUI_MARKS

Qt = QtCore.Qt
LEFT, RIGHT, NONE = Qt.MouseButton.LeftButton, Qt.MouseButton.RightButton, Qt.MouseButton.NoButton
NOMOD = Qt.KeyboardModifier.NoModifier


@pytest.fixture
def canvas(qtbot):
    from app.canvas import SketchCanvas

    c = SketchCanvas()
    qtbot.addWidget(c)
    c.resize(500, 500)
    c.show()
    assert QTest.qWaitForWindowExposed(c)
    c.strokes, c.views = [], []
    c.strokeFinished.connect(c.strokes.append)
    c.viewDragged.connect(lambda dx, dy: c.views.append((dx, dy)))
    return c


def _move(c, x, y, buttons):
    """A mouse move with the buttons held as given (QTest's moves always report its own press)."""
    pos = QtCore.QPointF(c.to_widget(x, y))
    ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, pos, QtCore.QPointF(c.mapToGlobal(pos)), NONE, buttons,
                           NOMOD)
    QtCore.QCoreApplication.sendEvent(c, ev)


def _focus_out(c):
    """What the canvas gets when a dialog opens or the window is left with the button still down."""
    QtCore.QCoreApplication.sendEvent(c, QtGui.QFocusEvent(QtCore.QEvent.Type.FocusOut,
                                                           Qt.FocusReason.ActiveWindowFocusReason))


def test_a_stroke_whose_release_goes_to_a_dialog_is_kept_and_does_not_follow_the_mouse(canvas):
    from app.sketch import Tool

    c = canvas
    for tool in (Tool.PEN, Tool.LINE, Tool.ERASER, Tool.MASK):
        c.tool, c.strokes[:] = tool, []
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.2, 0.2))
        _move(c, 0.3, 0.3, LEFT)
        _move(c, 0.4, 0.4, LEFT)
        _focus_out(c)  # e.g. the restore-autosave question opens: the release goes to it
        assert not c.drawing, tool
        assert len(c.strokes) == 1 and c.strokes[0].tool is tool, tool  # what was drawn is kept
        assert c.strokes[0].points[-1] == pytest.approx((0.4, 0.4), abs=0.01), tool
        _move(c, 0.8, 0.2, NONE)  # back in the window, no button held: hovering draws nothing
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.6, 0.6))
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.7, 0.6))
        assert len(c.strokes) == 2 and c.strokes[1].points[0] == pytest.approx((0.6, 0.6), abs=0.01), tool
        assert all(x < 0.75 for s in c.strokes for x, _ in s.points), tool


def test_a_release_lost_without_a_focus_change_ends_the_stroke_at_the_next_move(canvas):
    c = canvas
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.2, 0.5))
    _move(c, 0.4, 0.5, LEFT)
    _move(c, 0.9, 0.9, NONE)  # the button came up elsewhere
    assert not c.drawing and len(c.strokes) == 1
    assert c.strokes[0].points[-1] == pytest.approx((0.4, 0.5), abs=0.01)
    # the view drag (right button) stops too: hovering does not turn the view
    QTest.mousePress(c, RIGHT, NOMOD, c.to_widget(0.5, 0.5))
    _move(c, 0.55, 0.5, RIGHT)
    assert len(c.views) == 1
    _focus_out(c)
    _move(c, 0.7, 0.5, NONE)
    QTest.mousePress(c, RIGHT, NOMOD, c.to_widget(0.2, 0.2))
    _move(c, 0.25, 0.2, RIGHT)
    _move(c, 0.6, 0.6, NONE)
    _move(c, 0.8, 0.8, NONE)
    assert len(c.views) == 2


def test_a_selection_moved_when_a_dialog_takes_the_release_lands_where_it_was_dragged(canvas):
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    sk = Sketch().add(Stroke(Tool.PEN, ((0.3, 0.5), (0.4, 0.5)), 3 / 256))
    c.set_sketch(sk)
    c.tool = Tool.SELECT
    c.set_selection(sk.select(((0.2, 0.4), (0.5, 0.4), (0.5, 0.6), (0.2, 0.6))))
    edits = []
    c.selectionEdited.connect(lambda op, v: edits.append((op, v)))
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.35, 0.5))
    _move(c, 0.45, 0.5, LEFT)
    _move(c, 0.55, 0.5, LEFT)
    _focus_out(c)
    assert len(edits) == 1 and edits[0][0] == "move" and edits[0][1] == pytest.approx((0.2, 0.0), abs=0.01)
    _move(c, 0.9, 0.9, NONE)  # the selection no longer follows the mouse
    assert c._sel_from is None and c._sel_offset == (0.0, 0.0)


def _dark_box(c, img):
    """The bounding box of the dark pixels of a grab, in normalized canvas coordinates (None: none)."""
    import numpy as np

    a = c.area()
    ys, xs = np.nonzero(img.astype(int).sum(-1) < 450)
    if len(xs) == 0:
        return None
    return ((xs.min() - a.left()) / a.width(), (ys.min() - a.top()) / a.height(),
            (xs.max() + 1 - a.left()) / a.width(), (ys.max() + 1 - a.top()) / a.height())


def test_a_bar_clicked_without_a_drag_shows_the_ring_the_model_gets(canvas):
    import numpy as np

    from app.sketch import Sketch, Tool

    c = canvas
    c.tool = Tool.BAR
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    held = _dark_box(c, grab_array(c))  # shown while the button is down
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    assert len(c.strokes) == 1 and len(c.strokes[0].points) == 1
    sk = Sketch().add(c.strokes[0])
    ys, xs = np.nonzero(sk.raster())
    assert len(xs) > 20 and sk.raster()[128, 128] == 0  # the model gets a ring about the point
    want = (xs.min() / 256, ys.min() / 256, (xs.max() + 1) / 256, (ys.max() + 1) / 256)
    c.set_sketch(sk)
    shown = _dark_box(c, grab_array(c))
    assert shown is not None and shown == pytest.approx(want, abs=3 / 256)
    assert held is not None and held == pytest.approx(want, abs=3 / 256)


def test_leaving_photo_adjusting_mid_drag_keeps_the_photo_where_it_is_shown(canvas):
    import numpy as np

    from app.underlay import Underlay

    c = canvas
    start = Underlay(np.full((40, 60), 128, np.uint8), (0, 0))
    c.set_underlay(start)
    c.set_adjust_underlay(True)
    moved = []
    c.underlayChanged.connect(moved.append)
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    _move(c, 0.6, 0.55, LEFT)
    _move(c, 0.7, 0.6, LEFT)
    c.set_adjust_underlay(False)  # "Shift+T or a tool when done", pressed before the button comes up
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.7, 0.6))
    # the window hears of the photo where the canvas shows it (else it jumps back at its next change)
    assert len(moved) == 1 and moved[0].center == pytest.approx((0.7, 0.6), abs=0.01)
    assert c.underlay is moved[0]
    assert not c.strokes  # and the rest of that drag draws nothing


def test_a_lasso_finished_after_a_switch_to_another_tool_selects_nothing(canvas):
    from app.sketch import Tool

    c = canvas
    made = []
    c.selectionMade.connect(made.append)
    ring = [(0.3, 0.3), (0.7, 0.3), (0.7, 0.7), (0.3, 0.7)]
    for tool in (Tool.PEN, Tool.MASK):
        c.tool = Tool.SELECT
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(*ring[0]))
        for p in ring[1:]:
            _move(c, *p, LEFT)
        c.tool = tool  # the tool's key, pressed with the button still down (the window drops selections)
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(*ring[-1]))
        assert not made and not c.drawing and not c.strokes, tool  # no selection under the pen to "drag"
    c.tool = Tool.SELECT
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(*ring[0]))
    for p in ring[1:]:
        _move(c, *p, LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(*ring[-1]))
    assert len(made) == 1  # with the Select tool it selects


def test_the_line_and_mask_brush_show_their_dot_while_the_button_is_held(canvas):
    import numpy as np

    from app.sketch import Tool

    c = canvas
    blank = grab_array(c).astype(int)
    for tool in (Tool.PEN, Tool.LINE, Tool.MASK):
        c.tool = tool
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
        held = (np.abs(grab_array(c).astype(int) - blank).sum(-1) > 30).sum()
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
        assert held > 0, tool  # the dot the release will draw is there already


def test_a_message_on_the_canvas_goes_when_a_stroke_starts_not_over_the_drawing(canvas):
    """The toast (a message for 3.5 s, in the middle of the canvas) stayed over the drawing while the user drew
    on; a left press now takes it away (the status bar keeps the message). A right-drag (turning the view) keeps it."""
    c = canvas
    c.show_toast("Canvas cleared (Ctrl+Z brings it back).")
    QTest.mousePress(c, RIGHT, NOMOD, c.to_widget(0.5, 0.5))
    QTest.mouseRelease(c, RIGHT, NOMOD, c.to_widget(0.5, 0.5))
    assert c.toast
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    assert c.toast == ""
    _move(c, 0.6, 0.6, LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.6, 0.6))
    assert len(c.strokes) == 1 and c.toast == ""


def test_a_stroke_drawn_while_the_wheel_previews_a_scaling_lands_under_the_pointer(canvas):
    """While the mouse wheel's scaling is previewed (the debounce and the scale step: ``preview_zoom``, the drawing
    shown zoomed about the centre), a stroke was drawn zoomed away from the pointer (at 0.94 for a pointer at 0.8,
    zoom 1.46) and went into the shape there: the strokes are now mapped through the preview, so the scaling's reply,
    which zooms them like the shape, puts them where they were drawn and shown."""
    import numpy as np

    from app.sketch import Stroke, Tool

    c = canvas
    z = 1.5
    c.preview_zoom = z
    blank = grab_array(c).astype(int)
    for tool in (Tool.PEN, Tool.ERASER, Tool.MASK, Tool.BAR):
        c.tool, c.strokes[:] = tool, []
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.8, 0.2))
        _move(c, 0.8, 0.3, LEFT)
        _move(c, 0.8, 0.4, LEFT)
        if tool is Tool.PEN:  # the line being drawn shows under the pointer, not zoomed away from it
            ink = np.abs(grab_array(c).astype(int) - blank).sum(-1) > 60
            ys, xs = np.nonzero(ink)
            pointer = c.to_widget(0.8, 0.3)
            assert len(xs) and abs(np.median(xs) - pointer.x()) <= 3, (np.median(xs), pointer.x())
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.8, 0.4))
        (s,) = c.strokes
        shown = s.scaled(z)  # where the scaling's reply puts it
        assert shown.points[0] == pytest.approx((0.8, 0.2), abs=0.005), tool
        assert shown.points[-1] == pytest.approx((0.8, 0.4), abs=0.005), tool
        if tool is Tool.ERASER:
            assert shown.width * c.area().width() == pytest.approx(c.brush_px), tool  # as wide as its ring
        if tool is Tool.BAR:
            assert shown.width == pytest.approx(6.0 / 256), tool  # the band the model gets after the step
    # and so is the Select tool's lasso
    sel = []
    c.selectionMade.connect(sel.append)
    c.tool = Tool.SELECT
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.75, 0.15))
    for x, y in ((0.85, 0.15), (0.85, 0.45), (0.75, 0.45)):
        _move(c, x, y, LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.75, 0.45))
    (lasso,) = sel
    assert Stroke(Tool.PEN, lasso, 0.01).scaled(z).points[2] == pytest.approx((0.85, 0.45), abs=0.005)


def _wheel(c, x, y, delta):
    pos = QtCore.QPointF(c.to_widget(x, y))
    ev = QtGui.QWheelEvent(pos, QtCore.QPointF(c.mapToGlobal(pos)), QtCore.QPoint(0, 0), QtCore.QPoint(0, delta),
                           NONE, NOMOD, Qt.ScrollPhase.NoScrollPhase, False)
    QtCore.QCoreApplication.sendEvent(c, ev)


def test_a_touchpad_s_small_wheel_steps_over_a_selection_scale_it_once_a_notch(canvas):
    """A touchpad or a high-resolution wheel sends one notch (120) as many small events (here 15 each); over a
    selection each was a scale edit of 1.1 ** 0.125: eight undo steps a notch, each resampling the part's pixels,
    whose 2-px lines came out about 6 px wide after one notch (a single 1.1 edit keeps them 2 px). Now the part is
    scaled once per whole notch, either way."""
    import numpy as np

    from app.canvas import SELECTION_SCALE_STEP
    from app.sketch import Sketch, Tool

    c = canvas
    base = np.zeros((256, 256), np.float32)
    base[100:102, 80:170] = 1.0
    c.set_sketch(Sketch(base=base, base_kind="reference"))
    c.tool = Tool.SELECT
    c.set_selection(c.sketch.select(((0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.25, 0.75))))
    edits = []
    c.selectionEdited.connect(lambda op, v: edits.append((op, v)))
    for _ in range(7):
        _wheel(c, 0.5, 0.5, 15)
    assert edits == []  # not a notch yet
    _wheel(c, 0.5, 0.5, 15)
    assert edits == [("scale", pytest.approx(SELECTION_SCALE_STEP))]
    _wheel(c, 0.5, 0.5, 240)  # a mouse wheel's two notches in one event: as before
    assert edits[1] == ("scale", pytest.approx(SELECTION_SCALE_STEP ** 2))
    for _ in range(8):
        _wheel(c, 0.5, 0.5, -15)
    assert edits[2:] == [("scale", pytest.approx(1 / SELECTION_SCALE_STEP))]


def test_the_points_layer_of_a_zoomed_in_canvas_is_not_drawn_at_twice_its_size(canvas):
    """The spatial-cue dots were drawn at twice the layer's size and averaged down whatever the size: at 400 % zoom
    (a 3000 px layer) that was a 144 MB image per Ctrl + wheel notch, most of a second on the GUI thread. Small
    layers still are (round dots); a large one is drawn at its size, and its dots are where the points are."""
    import tracemalloc

    import numpy as np

    c = canvas
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(20, 236, 500), rng.integers(20, 236, 500)
    c.set_cue(rows, cols, rng.random(500), rng.random((500, 3)) * 0.5 + 0.2)
    n = 3000
    tracemalloc.start()
    try:
        layer = c._cue_layer(n, n)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2.2 * n * n * 4, peak / 1e6  # one layer's pixels (and a copy), not four
    img = layer.convertToFormat(QtGui.QImage.Format.Format_ARGB32)
    a = np.frombuffer(img.constBits(), np.uint8).reshape(n, img.bytesPerLine() // 4, 4)[:, :n]
    y, x = int((rows[0] + 0.5) / 256 * n), int((cols[0] + 0.5) / 256 * n)
    assert a[y, x, 3] > 150 and a[:, :, 3].mean() < 60  # a dot at a point; most of the layer clear
    small = c._cue_layer(600, 600)  # (the small layer's path as before)
    assert small.width() == 600


def test_space_and_a_left_drag_pan_the_zoomed_canvas_and_draw_nothing(canvas):
    """The zoomed canvas panned with the middle button only: a touchpad, a one-button mouse or a pen could not pan.
    Space held makes the cursor an open hand and a left drag (a closed hand) pans, drawing nothing; the middle
    button still pans; without Space the left button draws again."""
    c = canvas
    c.set_zoom(2.0)
    start = c._center
    QTest.keyPress(c, Qt.Key.Key_Space)
    assert c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    for t in (QtCore.QEvent.Type.KeyRelease, QtCore.QEvent.Type.KeyPress):  # the held key's auto-repeat
        QtCore.QCoreApplication.sendEvent(c, QtGui.QKeyEvent(t, Qt.Key.Key_Space, NOMOD, " ", True))
    assert c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    assert c.cursor().shape() == Qt.CursorShape.ClosedHandCursor
    p0 = c.to_widget(0.5, 0.5)
    _move_to(c, QtCore.QPoint(p0.x() - 100, p0.y() - 50), LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(p0.x() - 100, p0.y() - 50))
    side = c.area().width()
    assert c._center == pytest.approx((start[0] + 100 / side, start[1] + 50 / side), abs=1e-6)
    assert not c.strokes and not c.drawing
    assert c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    QTest.keyRelease(c, Qt.Key.Key_Space)
    assert c.cursor().shape() == Qt.CursorShape.ArrowCursor
    draw_from = c.to_widget(0.5, 0.5)
    QTest.mousePress(c, LEFT, NOMOD, draw_from)
    _move_to(c, QtCore.QPoint(draw_from.x() + 40, draw_from.y()), LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(draw_from.x() + 40, draw_from.y()))
    assert len(c.strokes) == 1  # Space up: the left button draws
    moved = c._center
    QTest.mousePress(c, Qt.MouseButton.MiddleButton, NOMOD, draw_from)
    _move_to(c, QtCore.QPoint(draw_from.x() + 30, draw_from.y()), Qt.MouseButton.MiddleButton)
    QTest.mouseRelease(c, Qt.MouseButton.MiddleButton, NOMOD, QtCore.QPoint(draw_from.x() + 30, draw_from.y()))
    assert c._center[0] == pytest.approx(moved[0] - 30 / side, abs=1e-6) and len(c.strokes) == 1


def test_space_pans_while_another_widget_has_the_keyboard_focus(qtbot):
    """The view slider just moved has the focus, the pointer is over the canvas: Space is the canvas's hand, and the
    eraser end of a pen (a tablet's press) pans too rather than erasing. Space into a text field stays typing."""
    from PySide6 import QtWidgets

    from app.canvas import SketchCanvas

    top = QtWidgets.QWidget()
    qtbot.addWidget(top)
    lay = QtWidgets.QVBoxLayout(top)
    c, slider, field = SketchCanvas(), QtWidgets.QSlider(Qt.Orientation.Horizontal), QtWidgets.QLineEdit()
    for wdg in (c, slider, field):
        lay.addWidget(wdg)
    top.resize(500, 600)
    top.show()
    top.activateWindow()
    assert QTest.qWaitForWindowExposed(top) and QTest.qWaitForWindowActive(top)
    strokes = []
    c.strokeFinished.connect(strokes.append)
    c.set_zoom(2.0)
    slider.setFocus()
    QtCore.QCoreApplication.sendEvent(c, QtGui.QEnterEvent(QtCore.QPointF(10, 10), QtCore.QPointF(10, 10),
                                                            QtCore.QPointF(c.mapToGlobal(QtCore.QPoint(10, 10)))))
    QTest.keyPress(slider, Qt.Key.Key_Space)
    assert c._space_held and c.cursor().shape() == Qt.CursorShape.OpenHandCursor
    start = c._center
    c._stylus_eraser = True  # the press comes from the stylus's eraser end
    p0 = c.to_widget(0.5, 0.5)
    QTest.mousePress(c, LEFT, NOMOD, p0)
    _move_to(c, QtCore.QPoint(p0.x() - 60, p0.y()), LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(p0.x() - 60, p0.y()))
    assert not strokes and c._center[0] > start[0]
    QTest.keyRelease(slider, Qt.Key.Key_Space)
    assert not c._space_held
    field.setFocus()
    QTest.keyClick(field, Qt.Key.Key_Space)
    assert field.text() == " " and not c._space_held


def _move_to(c, pos, buttons):
    ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, QtCore.QPointF(pos), QtCore.QPointF(c.mapToGlobal(pos)),
                           NONE, buttons, NOMOD)
    QtCore.QCoreApplication.sendEvent(c, ev)


def test_the_points_layer_follows_new_points_set_twice_between_paints(canvas):
    """The spatial-cue layer was cached by the id of the points: set twice before a paint (the view slider dragged
    fast, a shape step and a view turn at once), the newest points could get the freed first set's id, and the
    canvas showed the dots of a view it had left."""
    import numpy as np

    c = canvas

    def cue(row):
        c.set_cue(np.full(5, row), np.arange(5) * 10 + 50, np.zeros(5), np.full((5, 3), 0.5))

    def dot_rows():
        img = c._cue_layer(400, 400).convertToFormat(QtGui.QImage.Format.Format_ARGB32)
        a = np.frombuffer(img.constBits(), np.uint8).reshape(400, img.bytesPerLine() // 4, 4)
        return np.nonzero(a[..., 3].max(1))[0]

    cue(30)
    dot_rows()
    for _ in range(5):  # (whether an id comes back is up to Python's allocator: a few tries)
        cue(100)
        cue(200)
        rows = dot_rows()
        assert abs(rows.mean() - 200.5 / 256 * 400) < 3, rows
        cue(30)
        dot_rows()


def test_a_stroke_in_the_margin_beside_a_zoomed_in_canvas_is_not_kept(canvas):
    """Zoomed in, the image goes on, hidden, past the white square: a stroke drawn in the grey margin beside it (a
    canvas wider than tall) showed nothing yet was kept, and the model got it. It is dropped with the message that
    says so at 100 %; one that crosses the square is kept."""
    from app.sketch import Tool

    c = canvas
    c.resize(800, 500)
    dropped = []
    c.strokeDropped.connect(dropped.append)
    c.set_zoom(2.0)
    f = c.frame()
    for tool in (Tool.PEN, Tool.LINE, Tool.MASK):
        c.tool = tool
        x = int(f.left()) - 60  # the margin left of the square
        QTest.mousePress(c, LEFT, NOMOD, QtCore.QPoint(x, 200))
        _move_to(c, QtCore.QPoint(x + 20, 260), LEFT)
        QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(x + 20, 260))
        assert not c.strokes and len(dropped) == 1 and "outside the canvas" in dropped[0], tool
        dropped.clear()
    c.tool = Tool.LINE  # across the square from margin to margin: kept
    QTest.mousePress(c, LEFT, NOMOD, QtCore.QPoint(int(f.left()) - 60, 250))
    _move_to(c, QtCore.QPoint(int(f.right()) + 60, 250), LEFT)
    QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(int(f.right()) + 60, 250))
    assert len(c.strokes) == 1 and not dropped
    c.set_zoom(1.0)
    c.tool = Tool.PEN  # at 100 % a stroke in the square is kept, one beside it dropped, as before
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.6, 0.5))
    QTest.mousePress(c, LEFT, NOMOD, QtCore.QPoint(int(f.left()) - 60, 250))
    QTest.mouseRelease(c, LEFT, NOMOD, QtCore.QPoint(int(f.left()) - 40, 250))
    assert len(c.strokes) == 2 and len(dropped) == 1


def test_pen_smoothing_takes_the_same_jitter_out_whatever_the_zoom(canvas):
    """The smoothing slider smoothed by pixels of the image: at 400 % a detail's corner (an L 20 px at 256 a side,
    drawn 190 screen px wide) was rounded by 4.5 px at 256 with smoothing 8, four times what the same gesture
    gives at 100 %. Smoothing follows the screen: at 400 % it is a quarter in image pixels."""
    import numpy as np

    from app.sketch import Tool

    c = canvas
    c.tool, c.smoothing = Tool.PEN, 8.0

    def corner_gap(zoom):
        c.set_zoom(1.0)
        c.set_zoom(zoom)
        c.strokes[:] = []
        x0, y0 = c._center[0] - 60 / 256 / zoom, c._center[1] - 60 / 256 / zoom  # an L of 120/zoom px at 256
        arm = 120 / 256 / zoom
        pts = [(x0 + arm * t, y0) for t in np.linspace(0, 1, 25)] + [(x0 + arm, y0 + arm * t)
                                                                    for t in np.linspace(0, 1, 25)[1:]]
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(*pts[0]))
        for p in pts[1:]:
            _move(c, *p, LEFT)
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(*pts[-1]))
        (s,) = c.strokes
        got = np.asarray(s.points)
        return float(np.min(np.linalg.norm(got - (x0 + arm, y0), axis=1))) * 256 * zoom  # in 100 % pixels

    at1, at4 = corner_gap(1.0), corner_gap(4.0)
    assert c.smoothing_px() == pytest.approx(2.0)
    assert at1 > 2.0 and at4 == pytest.approx(at1, rel=0.35), (at1, at4)  # the same rounding as the hand drew it


def test_a_stroke_added_is_painted_onto_the_drawing_s_layer_not_every_stroke_anew(canvas, monkeypatch):
    """Every canvas edit rendered every stroke anew (ink and mask layers): with a hundred strokes drawn that was
    70 ms after each stroke, 290 ms at 400 % (a 2-core machine), and a mask stroke re-rendered all the ink. The stroke added is
    painted onto the layer, an unchanged layer is kept; the pixels are those of a full render."""
    import numpy as np

    from app.canvas import INK, MASK_COLOR, SketchCanvas
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    rng = np.random.default_rng(1)
    base = np.zeros((256, 256), np.float32)
    base[60:200, 128] = 1.0
    sk = Sketch(base=base, base_kind="reference")
    for _ in range(30):
        sk = sk.add(Stroke(Tool.PEN, tuple(map(tuple, rng.random((8, 2)) * 0.8 + 0.1)), 3 / 500))
    c.set_sketch(sk)
    c._layers()
    painted = []
    real = SketchCanvas._paint_stroke
    monkeypatch.setattr(SketchCanvas, "_paint_stroke", staticmethod(lambda *a: painted.append(a[1]) or real(*a)))

    def pixels(img):
        img = img.convertToFormat(QtGui.QImage.Format.Format_ARGB32)
        return np.frombuffer(img.constBits(), np.uint8).reshape(img.height(), img.bytesPerLine()).copy()

    for stroke in (Stroke(Tool.ERASER, ((0.4, 0.4), (0.6, 0.6)), 0.05), Stroke(Tool.PEN, ((0.2, 0.8), (0.8, 0.8)), 0.01),
                   Stroke(Tool.MASK, ((0.3, 0.3), (0.7, 0.3)), 0.05)):
        painted.clear()
        ink_before = c._ink_cache
        sk = sk.add(stroke)
        c.set_sketch(sk)
        ink, mask = c._layers()
        assert painted == [stroke.tool], stroke.tool  # the stroke added, alone
        assert (ink is ink_before) == (stroke.tool is Tool.MASK)  # a mask stroke leaves the ink layer as it was
        n = ink.width()
        assert np.array_equal(pixels(ink), pixels(SketchCanvas._render_strokes(sk.ink, sk.base, n, INK)))
        assert np.array_equal(pixels(mask), pixels(SketchCanvas._render_strokes(sk.mask, None, n, MASK_COLOR)))
    undone = Sketch(base=sk.base, base_kind=sk.base_kind, ink=sk.ink[:-1], mask=sk.mask)  # fewer strokes: anew
    c.set_sketch(undone)
    ink, _ = c._layers()
    assert np.array_equal(pixels(ink), pixels(SketchCanvas._render_strokes(undone.ink, undone.base, ink.width(), INK)))
    c.set_sketch(sk.with_base(None, ""))  # another base: anew
    ink, _ = c._layers()
    assert np.array_equal(pixels(ink), pixels(SketchCanvas._render_strokes(sk.ink, None, ink.width(), INK)))


def test_a_lasso_in_the_margin_beside_a_zoomed_in_canvas_selects_nothing_hidden(canvas):
    """Zoomed in, a Select lasso drawn in the grey margin beside the square (where it does not even show) took the
    hidden strokes of the image there; it takes nothing now. One that reaches the square selects."""
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    c.resize(800, 500)
    made = []
    c.selectionMade.connect(made.append)
    c.set_zoom(2.0)
    f = c.frame()
    x = int(f.left()) - 80
    hidden = c.to_sketch(QtCore.QPointF(x + 30, 250))
    assert 0.0 < hidden[0] < 1.0  # the margin shows no image, yet is over it
    c.set_sketch(Sketch().add(Stroke(Tool.PEN, (hidden, (hidden[0] + 0.01, hidden[1])), 3 / 256)))
    c.tool = Tool.SELECT

    def lasso(x0, x1):
        ring = [QtCore.QPoint(x0, 200), QtCore.QPoint(x1, 200), QtCore.QPoint(x1, 300), QtCore.QPoint(x0, 300)]
        QTest.mousePress(c, LEFT, NOMOD, ring[0])
        for p in ring[1:]:
            _move_to(c, p, LEFT)
        QTest.mouseRelease(c, LEFT, NOMOD, ring[-1])

    lasso(x, x + 70)
    assert not made
    lasso(x, int(f.left()) + 40)  # into the square
    assert len(made) == 1


def test_a_touchpad_pinch_zooms_the_canvas_about_the_fingers(canvas):
    """A pinch on a touchpad (macOS and Linux send it as a native zoom gesture) did nothing: only Ctrl + wheel
    zoomed. It zooms about the fingers, in and out, within the canvas's zoom range."""
    from app.canvas import ZOOM_MAX

    c = canvas
    dev = QtGui.QPointingDevice.primaryPointingDevice()

    def pinch(value, x, y):
        pos = QtCore.QPointF(c.to_widget(x, y))
        ev = QtGui.QNativeGestureEvent(Qt.NativeGestureType.ZoomNativeGesture, dev, 2, pos, pos,
                                       QtCore.QPointF(c.mapToGlobal(pos)), value, QtCore.QPointF(0, 0))
        QtCore.QCoreApplication.sendEvent(c, ev)
        return pos

    under = c.to_normalized(QtCore.QPointF(c.to_widget(0.3, 0.3)))
    pos = pinch(0.5, 0.3, 0.3)
    assert c.zoom == pytest.approx(1.5)
    assert c.to_normalized(pos) == pytest.approx(under, abs=1e-6)  # the point under the fingers stays there
    for _ in range(10):
        pinch(0.5, 0.3, 0.3)
    assert c.zoom == ZOOM_MAX
    for _ in range(20):
        pinch(-0.5, 0.5, 0.5)
    assert c.zoom == 1.0


def _ink_across(c, img, x: float) -> float:
    """How many screen pixels of ink a grab has down the column at normalized ``x`` (darkness summed: a line's
    width, anti-aliased edges included)."""
    import numpy as np

    f = c.frame()
    col = img[int(f.top()) + 2:int(f.bottom()) - 2, c.to_widget(x, 0.5).x()].astype(float).mean(-1)  # inside the frame
    return float(np.clip((255.0 - col) / (255.0 - 26.7), 0, 1).sum())


def test_a_pen_stroke_shows_as_wide_as_the_model_gets_it_at_every_zoom(canvas):
    """A pen stroke drawn at 400 % was kept 0.75 px wide at 100 % (the pen's 3 screen pixels at that zoom) and
    showed as a hairline there, while the model gets every pen line 2 px wide at 256 (``Stroke.raster_width``).
    Strokes are shown at the model's width, whatever the zoom they were drawn at, while drawn and once kept."""
    from app.sketch import SIZE, Sketch, Tool

    c = canvas
    c.tool = Tool.PEN
    c.set_zoom(4.0)
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.45, 0.5))
    _move(c, 0.5, 0.5, LEFT)
    _move(c, 0.55, 0.5, LEFT)
    model_px = 2.0 / SIZE * c.area().width()  # the model's 2 px at 256, on the screen now
    held = _ink_across(c, grab_array(c), 0.5)
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.55, 0.5))
    assert len(c.strokes) == 1
    stroke = c.strokes[0]
    c.set_sketch(Sketch().add(stroke))
    for zoom in (4.0, 2.0, 1.0):
        c.set_zoom(zoom)
        want = stroke.raster_width() / SIZE * c.area().width()
        got = _ink_across(c, grab_array(c), 0.5)
        assert got == pytest.approx(want, abs=0.8), zoom
    assert held == pytest.approx(model_px, abs=0.8)  # drawn as it will be kept


def test_a_mask_stroke_over_the_mask_looks_as_it_will_be_kept_while_drawn(canvas):
    """The mask brush's stroke was drawn translucent over the translucent mask while the button was held, so the
    overlap showed darker than the rest of the mask until the release; it is painted onto the mask's layer."""
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    c.set_sketch(Sketch().add(Stroke(Tool.MASK, ((0.2, 0.5), (0.8, 0.5)), 0.2)))
    c.tool = Tool.MASK
    x, y = c.to_widget(0.5, 0.5).x(), c.to_widget(0.5, 0.5).y()
    before = grab_array(c)[y, x].astype(int)
    QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.5, 0.3))
    _move(c, 0.5, 0.5, LEFT)
    _move(c, 0.5, 0.7, LEFT)
    held = grab_array(c)
    QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.5, 0.7))
    assert abs(held[y, x].astype(int) - before).max() <= 3, (held[y, x], before)  # the overlap: no darker
    fresh = held[c.to_widget(0.5, 0.35).y(), x].astype(int)  # the new stroke alone: the mask's colour too
    assert abs(fresh - before).max() <= 3, (fresh, before)


def test_a_selection_of_the_whole_drawing_shows_its_ants_when_zoomed_in(canvas):
    """Ctrl+A selects the whole image (a lasso along its edges or past them); zoomed in, those edges lie off-screen
    and the marching ants showed nowhere: the user saw no selection. The ants run along the frame's edges where the
    selection goes on past them, at 100 % too (there they lay under the frame's border)."""
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    sk = Sketch().add(Stroke(Tool.PEN, ((0.4, 0.5), (0.6, 0.5)), 2 / 256))
    c.set_sketch(sk)
    c.set_selection(sk.select(((-0.1, -0.1), (1.1, -0.1), (1.1, 1.1), (-0.1, 1.1))))
    assert c.selection is not None
    for zoom in (2.0, 1.0, 4.0):
        c.set_zoom(zoom)
        img = grab_array(c).astype(int).sum(-1)
        f = c.frame()
        top, left = int(f.top()), int(f.left())
        mid = slice(left + 20, int(f.right()) - 20)
        band = img[top + 1:top + 5, mid]  # just inside the frame's top edge
        dark, white = (band < 200).any(0).mean(), (band > 700).any(0).mean()
        assert dark > 0.3 and white > 0.3, (zoom, dark, white)  # black dashes on white: the ants
        side = img[int(f.top()) + 20:int(f.bottom()) - 20, left + 1:left + 5]  # and down its left edge
        assert (side < 200).any(1).mean() > 0.3, zoom


def test_the_brush_ring_is_as_wide_as_the_brush_paints_when_zoomed_in(canvas):
    """A small brush at 400 %: its stroke is at least a pixel wide at 256 (what the model gets, and shown so), twice
    the 4 px ring that hovered under the mouse. The ring is as wide as the brush paints."""
    import numpy as np

    from app.sketch import SIZE, Tool

    c = canvas
    c.tool, c.brush_px = Tool.MASK, 4.0
    c.set_zoom(4.0)
    QTest.mouseClick(c, LEFT, NOMOD, c.to_widget(0.5, 0.5))
    assert len(c.strokes) == 1
    painted = c.strokes[0].raster_width() / SIZE * c.area().width()  # the dot it paints, on the screen
    assert painted > 6
    c.strokes.clear()
    at = c.to_widget(0.5, 0.5)
    _move(c, 0.5, 0.5, NONE)  # hovering: the ring
    img = grab_array(c).astype(int).sum(-1)
    y, x = at.y(), at.x()
    ys, xs = np.nonzero(img[y - 20:y + 21, x - 20:x + 21] < 600)
    assert len(xs) > 0
    ring = max(xs.max() - xs.min(), ys.max() - ys.min())
    assert ring == pytest.approx(painted, abs=2.0), (ring, painted)


def test_a_brush_stroke_at_400_percent_copies_only_the_part_of_its_layer_shown(canvas, monkeypatch):
    """While the eraser or mask brush was dragged, its whole layer was copied at every mouse move to paint the stroke
    on: at 400 % that is 16x the frame's pixels (~90 MB a move on a HiDPI screen), and the stroke lagged. Only the
    part the frame shows is, and it shows just as the stroke is kept."""
    from app.canvas import SketchCanvas
    from app.sketch import Sketch, Stroke, Tool

    c = canvas
    base = Sketch().add(Stroke(Tool.PEN, ((0.3, 0.3), (0.7, 0.7)), 2 / 256)).add(
        Stroke(Tool.MASK, ((0.3, 0.5), (0.7, 0.5)), 0.05))
    seen = []
    paint = SketchCanvas._paint_stroke

    def spy(p, tool, points, width_px, n, color):
        if points is c._current:
            seen.append((tool, p.device().width(), p.device().height()))
        paint(p, tool, points, width_px, n, color)

    monkeypatch.setattr(SketchCanvas, "_paint_stroke", staticmethod(spy))
    c.set_zoom(4.0)
    dpr, side = c.devicePixelRatioF(), c.frame().width()
    for tool in (Tool.MASK, Tool.ERASER):
        c.set_sketch(base)
        c.tool, c.strokes[:] = tool, []
        QTest.mousePress(c, LEFT, NOMOD, c.to_widget(0.47, 0.45))
        _move(c, 0.5, 0.5, LEFT)
        _move(c, 0.53, 0.55, LEFT)
        held = grab_array(c).astype(int)
        QTest.mouseRelease(c, LEFT, NOMOD, c.to_widget(0.53, 0.55))
        assert seen and all(t is tool and max(w, h) <= side * dpr + 4 for t, w, h in seen), (tool, seen[-1])
        seen.clear()
        c.set_sketch(base.add(c.strokes[0]))
        kept = grab_array(c).astype(int)
        f = c.frame()
        inside = (slice(int(f.top()) + 2, int(f.bottom()) - 2), slice(int(f.left()) + 2, int(f.right()) - 2))
        assert abs(held[inside] - kept[inside]).max() <= 40, tool  # in place: as it is kept


def test_the_photo_s_outline_lies_on_the_photo_while_the_wheel_previews_a_scaling(canvas):
    """Adjusting the reference photo while a scaling's reply was awaited (the drawing shown zoomed, the photo not):
    its dashed outline was drawn zoomed with the drawing, off the photo."""
    import numpy as np

    from app.underlay import Underlay

    c = canvas
    c.set_underlay(Underlay(np.full((40, 60), 255, np.uint8), (0.5, 0.5), scale=0.5))
    c.set_adjust_underlay(True)
    c.preview_zoom = 1.5
    img = grab_array(c).astype(int)
    r = c.underlay_rect()
    blue = (img[..., 2] - img[..., 0] > 60)  # the outline's blue dashes
    ys, xs = np.nonzero(blue)
    assert len(xs) > 20
    assert (xs.min(), xs.max()) == pytest.approx((r.left(), r.right()), abs=2.5)
    assert (ys.min(), ys.max()) == pytest.approx((r.top(), r.bottom()), abs=2.5)


def test_the_reference_sketch_of_a_zoomed_in_canvas_is_smoothed_at_a_bounded_size(monkeypatch):
    """Each Ctrl + wheel notch re-renders the reference sketch's layer at the new size, and it was blurred at that
    size (a blur as wide as 1/3 of a source pixel there): at 400 % on a HiDPI screen (a 6000 px layer) 1-6 s a notch.
    It is smoothed at up to ``BASE_SMOOTH_MAX`` and enlarged, and looks the same."""
    import cv2
    import numpy as np

    from app import canvas as mod
    from app.sketch import Sketch, Stroke, Tool

    sk = Sketch()
    for p in (((0.2, 0.3), (0.8, 0.35)), ((0.5, 0.1), (0.45, 0.9)), ((0.1, 0.9), (0.9, 0.1))):
        sk = sk.add(Stroke(Tool.PEN, p, 2 / 256))
    base = sk.raster()
    blurred = []
    blur = cv2.GaussianBlur
    monkeypatch.setattr(mod.cv2, "GaussianBlur", lambda a, *k, **kw: (blurred.append(a.shape), blur(a, *k, **kw))[1])
    n = 3000
    img = mod._base_image(base, n)
    assert img.width() == n and img.height() == n
    assert blurred and max(max(s) for s in blurred) <= getattr(mod, "BASE_SMOOTH_MAX", 1024), blurred
    img = img.convertToFormat(QtGui.QImage.Format.Format_ARGB32)
    got = np.frombuffer(img.constBits(), np.uint8).reshape(n, img.bytesPerLine() // 4, 4)[:, :n, 3] / 255.0
    b = cv2.GaussianBlur(cv2.resize(base, (n, n), interpolation=cv2.INTER_LINEAR), (0, 0), 0.35 * n / 256)
    want = np.clip((b - 0.5) * 2.5 + 0.5, 0.0, 1.0)  # smoothed at the layer's size: the look it had
    assert np.abs(got - want).mean() < 0.01 and np.quantile(np.abs(got - want), 0.999) < 0.2
    assert abs(got.sum() - want.sum()) < 0.01 * want.sum()
