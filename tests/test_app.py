"""The desktop app driven through its real window with pytest-qt, under Xvfb:

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app*.py

The engine is a real ``model.session.Session`` on the engine's demo model
(``model.session.fit_demo_model``: a tiny GASketch whose decoder is fitted to a procedural chair,
so its field has a real surface; ~3 s once per module), at mesh resolution 32, with one torch
thread, so that a step takes a fraction of a second.
"""

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import (  # noqa: E402,F401
    GUI_MARKS,
    SlowSession,
    demo_one_thread,
    draw,
    draw_chair,
    gated_scale_window,
    generated,
    grab_array,
    key,
    pump,
    wait_until,
)
from PySide6 import QtCore, QtGui, QtWidgets  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

pytestmark = GUI_MARKS

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "test-artifacts"
Qt = QtCore.Qt


@pytest.fixture
def window(make_window):
    return make_window()


# -- layout and controls -----------------------------------------------------------------------

def test_window_layout_controls_and_tooltips(window):
    from pyvistaqt import QtInteractor

    w = window
    sp = w.splitter
    assert isinstance(sp, QtWidgets.QSplitter) and sp.count() == 2
    assert w.canvas.isAncestorOf(sp.widget(0)) or sp.widget(0).isAncestorOf(w.canvas)
    assert isinstance(w.viewer.plotter, QtInteractor) and sp.widget(1) is w.viewer
    sizes = sp.sizes()
    sp.setSizes([sizes[0] + 200, sizes[1] - 200])
    pump(20)
    assert sp.sizes()[0] > sizes[0]
    assert (w.az_slider.minimum(), w.az_slider.maximum()) == (0, 359)
    assert (w.el_slider.minimum(), w.el_slider.maximum()) == (-15, 45)
    for s in (w.brush_slider, w.az_slider, w.el_slider, w.category_box, w.check_shadow, w.check_cue):
        assert s.toolTip(), s
    keys = [k.toString() for a in w.actions() for k in a.shortcuts()]
    assert len(keys) == len(set(keys)), sorted(k for k in keys if keys.count(k) > 1)  # no key does two things
    shortcuts = set(keys)
    for k in ("P", "L", "E", "M", "C", "K", "G", "Ctrl+Return", "Ctrl+Z", "Ctrl+Shift+Z", "Ctrl+Alt+Z", "Ctrl+E",
              "Ctrl+O", "Ctrl+N", "S", "D", "R"):
        assert k in shortcuts, k
    for a in w.actions():
        if a.shortcuts():
            assert a.toolTip(), a.text()
    # every toolbar button has a tooltip
    tb = w.findChild(QtWidgets.QToolBar, "tools")
    for b in tb.findChildren(QtWidgets.QToolButton):
        if b.defaultAction() is not None:
            assert b.toolTip(), b.text()
    assert w.engine_state == "ready"
    assert "Draw a chair" in w.canvas.hint  # first-run hint
    assert "both their outlines" in w.canvas.hint  # the chair's drawing tip (scripts/thin_parts_check.py)


def test_tool_shortcuts_and_sliders(window):
    from app.sketch import Tool

    w = window
    for k, tool in ((Qt.Key.Key_L, Tool.LINE), (Qt.Key.Key_E, Tool.ERASER), (Qt.Key.Key_M, Tool.MASK),
                    (Qt.Key.Key_P, Tool.PEN)):
        key(w, k)
        assert w.canvas.tool is tool
    w.brush_slider.setValue(40)
    assert w.canvas.brush_px == 40
    key(w, Qt.Key.Key_BracketLeft)  # [ and ] size the eraser and mask brush (the pen has one width: the model's)
    assert w.brush_slider.value() == 36 and w.canvas.brush_px == 36
    assert not hasattr(w, "pen_slider") and "Pen" not in [a.text() for a in w.actions() if "smaller" in a.text()]
    key(w, Qt.Key.Key_K)
    assert w.act_lock.isChecked() and not w.az_slider.isEnabled()
    assert not w.set_view(90, 0) and w.key == (30, 15)
    c = w.canvas
    QTest.mousePress(c, Qt.MouseButton.RightButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.5, 0.5))
    QTest.mouseMove(c, c.to_widget(0.8, 0.6))
    QTest.mouseRelease(c, Qt.MouseButton.RightButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.8, 0.6))
    assert w.key == (30, 15) and "locked" in w.last_message
    key(w, Qt.Key.Key_Right)  # arrow keys are locked too
    assert w.key == (30, 15)
    key(w, Qt.Key.Key_K)
    key(w, Qt.Key.Key_Right)
    assert w.key == (45, 15)
    assert w.set_view(90, 0) and w.key == (90, 0)
    assert w.set_view(10, 80) and w.key == (10, 45)  # elevation clamped to the UI range
    # mid-stroke the view stays (the stroke belongs to this view) and the status bar says why
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.3, 0.3))
    QTest.mouseMove(c, c.to_widget(0.4, 0.4))
    key(w, Qt.Key.Key_Right)
    assert w.key == (10, 45) and "Finish the stroke first" in w.last_message, w.last_message
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.4, 0.4))
    key(w, Qt.Key.Key_Right)
    assert w.key == (25, 45)


def test_strokes_are_resolution_independent(make_window):
    w = make_window()
    line = [[(0.2, 0.3), (0.5, 0.5), (0.8, 0.35)]]
    draw(w.canvas, line)
    r1 = np.array(w.history.current.raster())
    stroke1 = w.history.current.ink[0]
    w.resize(760, 560)
    pump(50)
    w.history.push(w.history.current.cleared())
    draw(w.canvas, line)
    r2 = np.array(w.history.current.raster())
    stroke2 = w.history.current.ink[0]
    assert r1.shape == (256, 256) and r1.dtype == np.float32
    np.testing.assert_allclose(stroke1.points, stroke2.points, atol=0.01)
    # the same line at 256 (within the 1 px that integer mouse positions allow)
    import cv2

    k = np.ones((3, 3), np.uint8)
    assert (r2 > cv2.dilate(r1, k)).sum() == 0 and (r1 > cv2.dilate(r2, k)).sum() == 0


def test_bar_tool_draws_a_straight_thin_part_as_its_outline(window):
    from app.sketch import BAR_PX, SIZE, Tool

    w = window
    key(w, Qt.Key.Key_B)
    assert w.canvas.tool is Tool.BAR and w.tool_actions[Tool.BAR].isChecked()
    draw(w.canvas, [[(0.5, 0.2), (0.55, 0.5), (0.5, 0.8)]])  # drag: only the end point counts
    (bar,) = w.history.current.ink
    assert bar.tool is Tool.BAR and len(bar.points) == 2 and bar.width == pytest.approx(BAR_PX / SIZE)
    r = np.array(w.history.current.raster())
    cols = np.nonzero(r[128])[0]
    assert len(cols) == 4 and 5 <= cols.max() - cols.min() <= 9  # two 2-px lines across a vertical bar
    # the canvas shows the outline too: dark pixels on both sides of the bar, white inside
    img = w.canvas.grab().toImage()
    a = w.canvas.area()
    y = int(a.top() + 0.5 * a.height())
    x0 = int(a.left() + 0.5 * a.width())
    dark = [x for x in range(x0 - 20, x0 + 21) if QtGui.QColor(img.pixel(x, y)).lightness() < 128]
    assert dark and min(dark) < x0 - 3 and max(dark) > x0 + 3
    assert QtGui.QColor(img.pixel(x0, y)).lightness() > 200
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert not w.history.current.has_ink


@pytest.mark.parametrize("category,wider", [("animal", True), ("chair", False)])
def test_the_engine_gets_the_categorys_engine_image(make_window, factory, category, wider):
    from app.sketch import OUTLINE_GROW_PX

    got = []

    def fac(cat):
        s = factory(cat)
        generate = s.generate
        s.generate = lambda sketch, view, mask=None: got.append(np.array(sketch)) or generate(sketch, view, mask)
        return s

    w = make_window(category=category, session_factory=fac)
    ring = [(0.5 + 0.25 * np.cos(t), 0.5 + 0.25 * np.sin(t)) for t in np.linspace(0, 2 * np.pi, 80)]
    draw(w.canvas, [ring])
    state = w.history.current
    assert w.generate() and len(got) == 1
    np.testing.assert_array_equal(got[0], state.engine_image(category))
    r = np.array(state.raster())
    assert (OUTLINE_GROW_PX.get(category, 0) > 0) == wider
    assert (got[0].sum() > r.sum() + 200) if wider else (got[0] == r).all()


def test_line_and_eraser_and_canvas_undo_redo(window):
    w = window
    key(w, Qt.Key.Key_L)
    draw(w.canvas, [[(0.2, 0.5), (0.4, 0.45), (0.8, 0.5)]])  # drag: only the end point counts
    ink = w.history.current.ink
    assert len(ink) == 1 and len(ink[0].points) == 2
    before = w.history.current.raster().sum()
    key(w, Qt.Key.Key_E)
    draw(w.canvas, [[(0.5, 0.3), (0.5, 0.7)]])
    assert 0 < w.history.current.raster().sum() < before
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current.raster().sum() == before
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert w.history.current.raster().sum() < before
    key(w, Qt.Key.Key_C)
    assert not w.history.current.has_ink
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current.has_ink


# -- the modeling loop ---------------------------------------------------------------------------

def test_draw_generate_shows_mesh_and_points(window):
    w = window
    draw_chair(w)
    assert w.history.dirty and w.history.current.raster().sum() > 500
    key(w, Qt.Key.Key_G)
    st = w.shape
    assert st is not None and st.n_views == 1 and st.kind == "first"
    assert w.viewer.n_faces > 0 and w.viewer.n_faces == st.n_faces
    from app.engine import CUE_POINTS

    assert w.canvas.has_cue and len(st.points) == CUE_POINTS
    assert not w.history.dirty  # generated from
    assert "1 view" in w.info_label.text() and " s" in w.info_label.text()
    assert not w.act_shadow.isChecked()  # the backdrop goes once there is a shape
    assert "Rotate the view" in w.canvas.hint
    assert w.act_generate.isEnabled() and not w.progress.isVisible()
    key(w, Qt.Key.Key_D)  # the points are toggleable
    assert not w.canvas.show_cue and not w.check_cue.isChecked()
    key(w, Qt.Key.Key_D)
    assert w.canvas.show_cue


def test_rotate_renders_reference_and_keeps_unsent_strokes(window):
    w = window
    generated(w)
    w.az_slider.setValue(120)
    assert w.key == (120, 15)
    cur = w.history.current
    assert cur.base_kind == "reference" and cur.raster().sum() > 200 and not w.history.dirty
    # right-drag rotates too
    c = w.canvas
    QTest.mousePress(c, Qt.MouseButton.RightButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.5, 0.5))
    for i in range(1, 11):
        QTest.mouseMove(c, c.to_widget(0.5 + 0.02 * i, 0.5))
    QTest.mouseRelease(c, Qt.MouseButton.RightButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.7, 0.5))
    assert w.key[0] != 120 and w.az_slider.value() == w.key[0]
    assert w.history.current.base_kind == "reference"
    # strokes not generated yet are kept per view, never lost
    w.set_view(200, 30)
    draw(w.canvas, [[(0.3, 0.3), (0.6, 0.6)]])
    mine = w.history.current
    w.set_view(240, 30)
    assert (200, 30) in w.drafts and "kept" in w.last_message and w.drafts_label.text()
    w.set_view(200, 30)
    assert w.history.current is mine and "Restored" in w.last_message and len(w.drafts) == 0


def test_refine_then_masked_edit_then_undo_redo(window):
    w = window
    first = generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_G)  # refine from the reference sketch
    refined = w.shape
    assert refined.kind == "refine" and refined.n_views == 2
    assert not np.array_equal(refined.mesh.vertices, first.mesh.vertices) or len(refined.mesh.vertices) != len(
        first.mesh.vertices)
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    assert w.history.current.has_mask
    a = grab_array(w.canvas).astype(int)  # a translucent orange overlay
    orange = (a[..., 0] > 200) & (a[..., 1] > 150) & (a[..., 1] < 225) & (a[..., 2] < 190)
    assert orange.sum() > 500, orange.sum()
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.35, 0.15), (0.5, 0.1), (0.65, 0.15)], [(0.4, 0.3), (0.6, 0.35)]])
    key(w, Qt.Key.Key_G)
    edited = w.shape
    assert edited.kind == "edit" and edited.n_views == 3 and edited.n_faces > 0
    assert "Edited" in w.last_message
    assert not w.history.current.mask  # the mask is used up (Ctrl+Z brings it back)
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current.has_mask and not w.history.dirty  # as it was used: nothing new to generate
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert not w.history.current.mask and not w.history.dirty
    before = (len(refined.mesh.vertices), len(edited.mesh.vertices))
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier)
    assert w.shape.kind == "undo" and w.shape.n_views == 2
    np.testing.assert_allclose(np.asarray(w.shape.mesh.vertices), np.asarray(refined.mesh.vertices), atol=1e-6)
    assert w.viewer.n_faces == refined.n_faces
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier
        | Qt.KeyboardModifier.ShiftModifier)
    assert w.shape.kind == "redo" and w.shape.n_views == 3
    np.testing.assert_allclose(np.asarray(w.shape.mesh.vertices), np.asarray(edited.mesh.vertices), atol=1e-6)
    assert before[0] > 0


def test_mask_tool_with_ctrl_fills_a_lasso_and_the_edit_uses_it(window):
    from app.sketch import Tool

    w = window
    generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_M)
    ctrl, shift = Qt.KeyboardModifier.ControlModifier, Qt.KeyboardModifier.ShiftModifier
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.5), (0.3, 0.5), (0.3, 0.21)]], modifiers=ctrl)
    (area,) = w.history.current.mask
    assert area.tool is Tool.MASK_AREA
    m = w.history.current.mask_raster()
    assert m[90, 128] and not m[150, 128] and 0.9 < m.sum() / (0.4 * 0.3 * 256 * 256) < 1.1
    a = grab_array(w.canvas).astype(int)  # shown as the brush's mask is: translucent orange
    orange = (a[..., 0] > 200) & (a[..., 1] > 150) & (a[..., 1] < 225) & (a[..., 2] < 190)
    assert orange.sum() > 5000, orange.sum()
    draw(w.canvas, [[(0.45, 0.25), (0.55, 0.25), (0.55, 0.35), (0.45, 0.35)]], modifiers=ctrl | shift)
    m2 = w.history.current.mask_raster()
    assert w.history.current.mask[-1].tool is Tool.UNMASK_AREA and not m2[77, 128] and m2[115, 90]
    draw(w.canvas, [[(0.1, 0.9), (0.11, 0.9)]], modifiers=ctrl)  # too small to be a region: nothing, and says so
    assert len(w.history.current.mask) == 2
    assert "too small" in w.last_message and "fills the mask inside" in w.last_message, w.last_message
    draw(w.canvas, [[(0.1, 0.9)]], modifiers=ctrl | shift)  # a click
    assert len(w.history.current.mask) == 2 and "removes the mask inside" in w.last_message, w.last_message
    key(w, Qt.Key.Key_I, ctrl)  # inverted: all but the region; twice: as it was
    m3 = w.history.current.mask_raster()
    assert m3[77, 128] and not m3[115, 90] and m3[200, 30] and "inverted" in w.last_message
    key(w, Qt.Key.Key_I, ctrl)
    assert w.history.current.mask_raster()[115, 90] and not w.history.current.mask_raster()[200, 30]
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.35, 0.25), (0.65, 0.3)]])
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit", w.last_message


def test_preview_of_the_edit_region_shows_what_generate_will_change(window):
    w = window
    key(w, Qt.Key.Key_M, Qt.KeyboardModifier.ShiftModifier)
    assert not w.viewer.shows_region and "Paint a mask" in w.last_message  # no shape, no mask: said
    generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.6), (0.7, 0.6), (0.7, 0.9)]])
    key(w, Qt.Key.Key_M, Qt.KeyboardModifier.ShiftModifier)
    assert w.viewer.shows_region and "region the edit will change" in w.last_message
    a = w.viewer.screenshot().astype(int)
    orange = (a[..., 0] > 200) & (a[..., 1] > 100) & (a[..., 1] < 220) & (a[..., 2] < 170)
    assert orange.sum() > 100, orange.sum()
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.35, 0.7), (0.6, 0.75)]])  # the canvas changed: the preview is stale, gone
    assert not w.viewer.shows_region
    key(w, Qt.Key.Key_M, Qt.KeyboardModifier.ShiftModifier)
    assert w.viewer.shows_region
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and not w.viewer.shows_region


def test_shape_history_panel_lists_the_steps_and_a_click_goes_there(window):
    w = window
    assert not w.timeline_dock.isVisible()
    key(w, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    assert w.timeline_dock.isVisible()
    first = generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_G)
    texts = [w.timeline_list.item(i).text() for i in range(w.timeline_list.count())]
    assert texts == ["0. No shape", "1. First sketch at 30\u00b0, 15\u00b0 \u00b7 1 view",
                     "2. Refined at 120\u00b0, 15\u00b0 \u00b7 2 views"], texts
    assert w.timeline_list.currentRow() == 2 and w.timeline_list.item(2).font().bold()
    rect = w.timeline_list.visualItemRect(w.timeline_list.item(1))
    QTest.mouseClick(w.timeline_list.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                     rect.center())
    pump(50)
    assert w.shape.n_views == 1 and w.viewer.n_faces == first.n_faces
    assert w.timeline_list.currentRow() == 1 and w.timeline_list.item(2).font().italic()  # undone, redoable
    assert w.last_message == "Went to shape step 1: 1 view."
    w.goto_shape(2)
    assert w.shape.n_views == 2 and w.timeline_list.count() == 3 and w.last_message == "Went to shape step 2: 2 views."
    steps = [st["kind"] for st in w._wrec.recorder.steps]
    assert steps[-2:] == ["undo", "redo"]  # recorded as the undo and redo they are
    w.new_session(confirm=False)
    assert w.timeline_list.count() in (0, 1)


def _mirror_iou(mesh):
    from model.metrics import mirror_iou

    return mirror_iou(mesh, 20000)


def test_mirror_toggle_makes_the_shape_symmetric_and_undo_takes_it_back(window):
    w = window
    assert w.act_mirror.isChecked() and w.mirror_mode == "mean"  # on for chairs from the start
    first = generated(w)
    assert first.mirror == "mean" and _mirror_iou(first.mesh) > 0.99
    key(w, Qt.Key.Key_Y)  # off: the shape is extracted again as the networks make it
    off = w.shape
    assert off.kind == "mirror" and off.mirror is None and not w.act_mirror.isChecked()
    assert _mirror_iou(off.mesh) < _mirror_iou(first.mesh)
    assert "Mirror symmetry off" in w.last_message and off.n_views == 1
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier)
    assert w.shape.kind == "undo" and w.act_mirror.isChecked() and w.mirror_mode == "mean"
    np.testing.assert_allclose(np.asarray(w.shape.mesh.vertices), np.asarray(first.mesh.vertices), atol=1e-6)
    steps = w._wrec.recorder.steps
    assert [s["kind"] for s in steps] == ["generate", "mirror", "undo"]
    assert [s["mirror"] for s in steps] == ["mean", None, "mean"]
    key(w, Qt.Key.Key_Y)  # off again, then a category switch starts with the category's default
    assert not w.act_mirror.isChecked()
    w.switch_category("animal", confirm=False)
    assert w.act_mirror.isChecked() and w.mirror_mode == "mean"
    key(w, Qt.Key.Key_Y)  # no shape yet: only the setting changes, for the next steps
    assert not w.act_mirror.isChecked() and w.mirror_mode is None and "Mirror symmetry off" in w.last_message
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape.mirror is None and w._wrec.recorder.steps[-1]["mirror"] is None


def test_sketched_views_menu_turns_the_canvas_back_to_a_view_the_shape_was_drawn_from(window):
    w = window
    w._fill_sketched_menu()
    assert [a.text() for a in w.sketched_menu.actions()] == ["(none yet)"]
    generated(w)
    first = w.key
    assert w.set_view(first[0] + 90, first[1])
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.3)]])
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "refine"
    assert w.sketched_views() == [first, w.key]
    w._fill_sketched_menu()
    acts = w.sketched_menu.actions()
    assert len(acts) == 2 and acts[1].text().endswith("(here)")
    acts[0].trigger()
    assert w.key == first
    w.undo_shape()  # back to the first step: its one view
    assert w.sketched_views() == [first]


def test_a_small_first_drawing_gets_a_tip_and_a_usual_one_none(window):
    w = window
    draw(w.canvas, [[(0.45, 0.45), (0.55, 0.45), (0.55, 0.55), (0.45, 0.55), (0.45, 0.45)]])
    key(w, Qt.Key.Key_G)
    assert w.has_shape or "empty shape" in w.last_message
    if w.has_shape:
        assert "The drawing spans 1" in w.last_message and "as large as the shadow" in w.last_message  # 10-11 %
    w.new_session(confirm=False)
    generated(w)
    assert "Rotate the view" in w.last_message and "spans" not in w.last_message  # the wireframe chair


def test_mouse_wheel_scales_with_reference_updated(window):
    w = window
    before = generated(w)
    c = w.canvas
    pos = QtCore.QPointF(c.to_widget(0.5, 0.5))
    ev = QtGui.QWheelEvent(pos, c.mapToGlobal(pos), QtCore.QPoint(0, 0), QtCore.QPoint(0, 240),
                           Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase,
                           False)
    QtWidgets.QApplication.sendEvent(c, ev)
    st = w.shape
    assert st.kind == "scale" and st.scale == pytest.approx(1.21, abs=1e-6)
    assert st.n_views == 1  # the drawing was generated from already: only the feature tensor is scaled
    cur = w.history.current
    assert cur.base_kind == "reference" and cur.raster().sum() > 200 and not w.history.dirty
    assert c.preview_zoom == 1.0 and "1.21" in w.info_label.text()
    # the canvas of the scaled shape starts over: no undo back to the drawing at the old size, to be
    # generated again as if new
    assert not w.history.can_undo
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current is cur and not w.history.dirty
    # so does a wheel turn over the engine's own reference sketch (no view per turn)
    QtWidgets.QApplication.sendEvent(c, ev)
    assert w.shape.n_views == 1 and w.shape.scale == pytest.approx(1.21 ** 2, abs=1e-6)
    # strokes drawn and not generated yet go in with the scaling, zoomed like the shape: one more view
    draw(c, [[(0.2, 0.9), (0.8, 0.9)]])
    assert w.history.dirty
    QtWidgets.QApplication.sendEvent(c, ev)
    st = w.shape
    assert st.kind == "scale" and st.scale == pytest.approx(1.21 ** 3, abs=1e-6) and st.n_views == 2
    assert w.history.current.base_kind == "reference" and not w.history.dirty and before.n_views == 1
    key(w, Qt.Key.Key_0)  # back to the generated size, a step of its own
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(1.0, abs=1e-9) and w.shape.can_undo
    key(w, Qt.Key.Key_0)
    assert "at the size it was generated at" in w.last_message


def test_the_wheel_at_the_scale_limit_adds_no_step(window):
    """Each wheel notch past the largest (or smallest) size asked the engine for the same scale again: a step
    that changed nothing, re-extracted the mesh and took an undo entry, so spinning at the limit pushed every
    real step out of the undo history."""
    from app.main_window import SCALE_RANGE

    w = window
    generated(w)
    w.set_scale(SCALE_RANGE[1])
    st = w.shape
    assert st.kind == "scale" and st.scale == pytest.approx(SCALE_RANGE[1])
    for _ in range(3):
        w._on_wheel(1)
    assert w.shape is st and len(w.shape.timeline) == len(st.timeline)
    assert "largest size" in w.last_message and w.canvas.preview_zoom == 1.0
    w._on_wheel(-1)  # away from the limit: a step again
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(SCALE_RANGE[1] / 1.1)
    assert len(w.shape.timeline) == len(st.timeline) + 1


def test_scaling_up_past_the_modelling_space_says_the_shape_is_cut_off(window):
    """The wheel went on to 'Scale 3.00' while the shape, pressed against the faces of the cube the feature tensor
    covers, stopped growing (a chair of the bundled weights: 0.85 wide from scale 2 on): nothing said why."""
    from model.extract import whole_scale

    w = window
    st = generated(w)
    limit = whole_scale(st.mesh.vertices, st.scale)
    assert limit is not None and limit > 1.05
    w.set_scale(1.0 + 0.5 * (limit - 1.0))  # grown within the space: no word of it
    assert w.shape.kind == "scale" and "no longer fits" not in w.last_message
    w.set_scale(3.0)
    assert w.shape.scale == pytest.approx(3.0) and "no longer fits the modelling space" in w.last_message
    assert "Scale 3.00." in w.last_message
    w.set_scale(1.0)  # scaling down says nothing of it
    assert "no longer fits" not in w.last_message


def _wheel_notches(canvas, notches: int) -> None:
    """A real mouse-wheel event over the middle of the canvas, ``notches`` notches away from the user."""
    pos = QtCore.QPointF(canvas.to_widget(0.5, 0.5))
    ev = QtGui.QWheelEvent(pos, canvas.mapToGlobal(pos), QtCore.QPoint(0, 0), QtCore.QPoint(0, 120 * notches),
                           Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase,
                           False)
    QtWidgets.QApplication.sendEvent(canvas, ev)


def test_a_wheel_notch_turned_while_a_scale_step_runs_is_applied_after_it(make_window, factory):
    """A notch turned while the worker ran a scale step started from the shape's scale before that step (the
    wheel's total was None by then): two notches of 1.1 came out 1.10, one step, the second notch lost."""
    w, entered, release = gated_scale_window(make_window, factory)
    n = len(w.shape.timeline)
    try:
        _wheel_notches(w.canvas, 1)
        assert wait_until(entered.is_set, 10)  # the debounce sent the step; the worker is in it
        _wheel_notches(w.canvas, 1)  # a second notch meanwhile
        assert w.canvas.preview_zoom == pytest.approx(1.21)  # previewed from the size the running step goes to
    finally:
        release.set()
    assert wait_until(lambda: w.shape.scale == pytest.approx(1.21) and not w.engine.busy_on("shape"), 30), \
        (w.shape.scale, w.last_message)
    pump(2 * 200)  # no third step follows
    assert w.shape.scale == pytest.approx(1.21) and not w.engine.busy_on("shape")
    assert [e["scale"] for e in w.shape.timeline[n:]] == [pytest.approx(1.1), pytest.approx(1.21)]
    assert w.canvas.preview_zoom == 1.0 and "1.21" in w.info_label.text()
    # 0 (back to the generated size) while a step away from it runs: not "already at it", from the old scale
    key(w, Qt.Key.Key_0)
    assert wait_until(lambda: w.shape.scale == pytest.approx(1.0) and not w.engine.busy_on("shape"), 30)
    n = len(w.shape.timeline)
    entered.clear(), release.clear()
    try:
        _wheel_notches(w.canvas, 1)
        assert wait_until(entered.is_set, 10)
        key(w, Qt.Key.Key_0)
        assert "at the size it was generated at" not in w.last_message
    finally:
        release.set()
    assert wait_until(lambda: len(w.shape.timeline) == n + 2 and not w.engine.busy_on("shape"), 30), \
        (w.shape.scale, w.last_message)
    assert [e["scale"] for e in w.shape.timeline[n:]] == [pytest.approx(1.1), pytest.approx(1.0)]


def test_the_wheel_keeps_a_pending_masked_edit_to_generate(window):
    """A mask and strokes in it, then a wheel notch: the strokes went in with the scaling as an unmasked sketch
    ("Scaled to 1.10 with a sketch at 120\u00b0"), changing the shape outside the mask, and left the canvas as
    generated while the mask stayed. The scaling now scales the shape alone; the mask and the strokes stay on the
    canvas, scaled with it as the wheel's preview showed them, for the masked edit."""
    from app.window_shape import _timeline_text

    w = window
    generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.35, 0.15), (0.5, 0.1), (0.65, 0.15)], [(0.4, 0.3), (0.6, 0.35)]])
    before = w.history.current
    assert before.has_mask and len(before.ink) == 2 and w.history.dirty
    n_views = w.shape.n_views
    _wheel_notches(w.canvas, 1)
    st = w.shape
    assert st.kind == "scale" and st.scale == pytest.approx(1.1)
    assert st.n_views == n_views and st.timeline[-1]["view"] is None  # no sketch went in with the scaling
    assert _timeline_text(st.timeline[-1]).startswith("Scaled to 1.10") and "sketch" not in _timeline_text(
        st.timeline[-1])
    h, cur = w.history, w.history.current
    assert h.dirty and cur.base_kind == "reference"  # still to generate, over the scaled shape's reference
    assert len(cur.ink) == 2 and len(cur.mask) == len(before.mask)
    for got, was in zip(cur.ink + cur.mask, before.ink + before.mask):
        np.testing.assert_allclose(np.asarray(got.points) - 0.5, (np.asarray(was.points) - 0.5) * 1.1, atol=1e-6)
    assert cur.has_mask
    # the edit then goes as one: masked, at this view, at the new scale
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "edit" and w.shape.scale == pytest.approx(1.1) and "Edited" in w.last_message
    assert w.shape.n_views == n_views + 1 and not w.history.current.mask
    # a mask alone (nothing drawn in it) does not send the canvas's reference sketch with a scaling either
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.6), (0.7, 0.6)]])
    _wheel_notches(w.canvas, 1)
    assert w.shape.kind == "scale" and w.shape.n_views == n_views + 1 and w.shape.timeline[-1]["view"] is None
    assert w.history.current.has_mask and not w.history.current.ink


def test_strokes_kept_at_another_view_scale_with_the_shape(window):
    """A draft kept at 120°, then a wheel notch at 30°: back at 120° the draft's strokes were at the old size
    over the scaled shape; they come back zoomed by the scaling about the middle, still to generate."""
    w = window
    generated(w)
    w.set_view(120, 15)
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.35)], [(0.45, 0.6), (0.55, 0.8)]])
    before = w.history.current
    w.set_view(30, 15)
    assert (120, 15) in w.drafts
    _wheel_notches(w.canvas, 1)
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(1.1)
    w.set_view(120, 15)
    cur = w.history.current
    assert w.history.dirty and len(cur.ink) == 2 and "Restored your strokes" in w.last_message
    for got, was in zip(cur.ink, before.ink):
        np.testing.assert_allclose(np.asarray(got.points) - 0.5, (np.asarray(was.points) - 0.5) * 1.1, atol=1e-6)
        assert got.width == pytest.approx(was.width * 1.1)
    w.history.undo()
    assert not w.history.dirty  # the draft's undo goes back to the zoomed reference, not the old size


def _assert_zoomed(got, was, factor: float) -> None:
    """The strokes ``got`` are ``was`` zoomed by ``factor`` about the middle of the canvas."""
    assert len(got) == len(was)
    for g, s in zip(got, was):
        np.testing.assert_allclose(np.asarray(g.points) - 0.5, (np.asarray(s.points) - 0.5) * factor, atol=1e-6)
        assert g.width == pytest.approx(s.width * factor)


def test_a_shape_undo_or_redo_of_a_scaling_zooms_the_canvas_and_the_drafts_back(window):
    """A wheel notch zooms the canvas's strokes and the drafts with the shape; Undo shape took the shape back to
    its old size and left them at the new one (off the shape), and so did Redo and going to a step. They are
    zoomed by the scale change of the scale steps passed, as the scaling zoomed them."""
    w = window
    generated(w)
    w.set_view(120, 15)
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.35)], [(0.45, 0.6), (0.55, 0.8)]])
    w.set_view(30, 15)
    draft = lambda: dict(w.drafts.items())[(120, 15)].current  # noqa: E731
    was_draft = draft()
    _wheel_notches(w.canvas, 1)
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(1.1)
    _assert_zoomed(draft().ink, was_draft.ink, 1.1)
    clean_ref = w.history.current
    assert clean_ref.base_kind == "reference" and not w.history.dirty
    # strokes and a mask still to generate, drawn over the scaled shape
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
    key(w, Qt.Key.Key_P)
    draw(w.canvas, [[(0.2, 0.85), (0.8, 0.9)]])
    drawn = w.history.current
    w.undo_shape()
    assert w.shape.scale == pytest.approx(1.0) and "Shape undo done" in w.last_message
    cur = w.history.current
    assert w.history.dirty and cur.has_mask
    _assert_zoomed(cur.ink, drawn.ink, 1 / 1.1)
    _assert_zoomed(cur.mask, drawn.mask, 1 / 1.1)
    _assert_zoomed(draft().ink, was_draft.ink, 1.0)  # the draft is back at the size it was drawn at
    w.redo_shape()
    assert w.shape.scale == pytest.approx(1.1)
    _assert_zoomed(w.history.current.ink, drawn.ink, 1.0)
    _assert_zoomed(w.history.current.mask, drawn.mask, 1.0)
    _assert_zoomed(draft().ink, was_draft.ink, 1.1)
    # a step that is no scaling (Mirror) is passed without a zoom; going to a step, the scale steps passed are
    # (back to the first shape: 1 / 1.21)
    key(w, Qt.Key.Key_Y)
    assert w.shape.kind == "mirror"
    _assert_zoomed(w.history.current.ink, drawn.ink, 1.0)
    _wheel_notches(w.canvas, 1)  # (the mask held: the strokes stay on the canvas, zoomed with the shape)
    assert w.shape.kind == "scale" and w.shape.scale == pytest.approx(1.21)
    _assert_zoomed(w.history.current.ink, drawn.ink, 1.1)
    _assert_zoomed(draft().ink, was_draft.ink, 1.21)
    first = next(i for i, e in enumerate(w.shape.timeline) if e["kind"] == "first")
    w.goto_shape(first)
    assert w.shape.timeline[first]["current"] and w.shape.scale == pytest.approx(1.0)
    assert f"Went to shape step {first}" in w.last_message
    _assert_zoomed(w.history.current.ink, drawn.ink, 1 / 1.1)
    _assert_zoomed(draft().ink, was_draft.ink, 1.0)
    # a clean canvas (the reference sketch alone) stays clean, and gets the reference sketch at the new size
    w.set_view(200, 15)
    ref = w.history.current.base
    w.goto_shape(len(w.shape.timeline) - 1)
    assert w.shape.scale == pytest.approx(1.21)
    assert not w.history.dirty and w.history.current.base_kind == "reference"
    assert not np.array_equal(w.history.current.base, ref)


def test_a_draft_restored_while_a_scale_step_runs_is_zoomed_with_the_shape(make_window, factory):
    """Strokes kept at 120°, a wheel notch at 30°, the view turned back to 120° while that step runs: the
    draft became the canvas before the reply, so the reply's zoom of the drafts passed it by and its strokes
    stayed at the old size over the scaled shape. The canvas turned to during the step is zoomed too."""
    w, entered, release = gated_scale_window(make_window, factory)
    w.set_view(120, 15)
    assert wait_until(lambda: not w.engine.busy, 20)
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.35)], [(0.45, 0.6), (0.55, 0.8)]])
    drawn = w.history.current
    w.set_view(30, 15)
    assert wait_until(lambda: not w.engine.busy, 20)
    try:
        _wheel_notches(w.canvas, 1)
        assert wait_until(entered.is_set, 10)  # the step is in the worker
        w.set_view(120, 15)
        assert "Restored your strokes" in w.last_message
    finally:
        release.set()
    assert wait_until(lambda: w.shape.kind == "scale" and not w.engine.busy, 30), w.last_message
    assert w.shape.scale == pytest.approx(1.1) and w.history.dirty
    _assert_zoomed(w.history.current.ink, drawn.ink, 1.1)
    w.set_view(200, 15)  # a fresh canvas turned to during a step gets the scaled shape's reference sketch
    assert wait_until(lambda: not w.engine.busy, 20)
    assert w.history.current.base_kind == "reference" and not w.history.dirty


def test_a_shape_undo_with_a_wheel_notch_pending_previews_from_the_new_size(window):
    """A wheel notch previewed (not sent yet), then Undo shape back to a smaller scale: the canvas went on
    previewing the notch from the scale before the undo, so it showed the shape 1.1 times larger where the
    step to come takes it 1.21 times larger."""
    w = window
    generated(w)
    _wheel_notches(w.canvas, 1)
    assert w.shape.scale == pytest.approx(1.1)
    w._send_scale = lambda: None  # the next notch waits (for the app's debounce timer)
    try:
        _wheel_notches(w.canvas, 1)
        assert w.canvas.preview_zoom == pytest.approx(1.1) and w._wheel_total == pytest.approx(1.21)
        w.undo_shape()
        assert w.shape.scale == pytest.approx(1.0)
        assert w.canvas.preview_zoom == pytest.approx(1.21)
    finally:
        del w._send_scale
    w._send_scale()  # the notch goes: to 1.21, as previewed
    assert w.shape.scale == pytest.approx(1.21) and w.canvas.preview_zoom == 1.0


def test_strokes_sent_with_a_scaling_are_no_draft_when_the_view_turned_during_the_step(make_window, factory):
    """Strokes at 120\u00b0, a wheel notch (they go in with the scaling), the view turned to 30\u00b0 while that step runs:
    the strokes were kept as a draft still to generate, and G back at 120\u00b0 put them in a second time. They are in
    the shape once the reply comes."""
    w, entered, release = gated_scale_window(make_window, factory)
    w.set_view(120, 15)
    assert wait_until(lambda: not w.engine.busy, 20)
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.35)]])
    n_views = w.shape.n_views
    try:
        _wheel_notches(w.canvas, 1)
        assert wait_until(entered.is_set, 10)  # the step, with the strokes, is in the worker
        w.set_view(30, 15)
        assert (120, 15) in w.drafts
    finally:
        release.set()
    assert wait_until(lambda: w.shape.kind == "scale" and not w.engine.busy_on("shape"), 30), w.last_message
    assert w.shape.n_views == n_views + 1  # the strokes went in with the scaling
    assert (120, 15) not in w.drafts
    w.set_view(120, 15)
    assert not w.history.dirty


# -- files ---------------------------------------------------------------------------------------

def test_export_writes_meshes_trimesh_loads(window, tmp_path):
    import trimesh

    w = window
    generated(w)
    for suffix in (".obj", ".ply", ".stl", ".glb"):
        p = tmp_path / f"shape{suffix}"
        assert w.export_to(p)
        assert p.exists(), w.last_error
        m = trimesh.load(p, force="mesh")
        assert len(m.faces) > 0
        assert "Saved" in w.last_message


def test_export_options_are_chosen_in_their_dialog_kept_between_runs_and_applied(make_window, tmp_path):
    import trimesh

    from app.export_options import ExportOptionsDialog
    from model.session import ExportOptions

    w = make_window()
    generated(w)
    assert w.export_options == ExportOptions()
    e = w.shape.extents
    assert f"W \u00d7 D \u00d7 H {e[0]:.2f} \u00d7 {e[2]:.2f} \u00d7 {e[1]:.2f}" in w.info_label.text()
    dlg = ExportOptionsDialog(w.export_options, w)
    assert not dlg.height.isEnabled()  # no height: as modelled
    dlg.sized.setChecked(True)
    dlg.height.setValue(45.0)
    dlg.unit.setCurrentText("cm")
    dlg.ground.setChecked(True)
    dlg.z_up.setChecked(True)
    dlg.smooth.setValue(3)
    dlg.min_part.setValue(5)
    w.set_export_options(dlg.options())
    assert "3x, pieces under 5% of the largest dropped, 45 cm tall, on the ground, Z up" in w.last_message
    assert f"{e[0] * 45 / e[1]:.3g} \u00d7 {e[2] * 45 / e[1]:.3g} \u00d7 45 cm" in w.info_label.text()  # at that height
    out = tmp_path / "chair.stl"
    assert w.export_to(out)
    assert "45 cm tall" in w.last_message and out.is_file()
    m = trimesh.load(out, force="mesh")
    assert m.extents[2] == pytest.approx(45.0, rel=1e-4) and m.bounds[0][2] == pytest.approx(0.0, abs=1e-4)
    w.close()  # the choice is kept for the next run
    w2 = make_window()
    assert w2.export_options == ExportOptions(smooth=3, height=45.0, unit="cm", ground=True, z_up=True, min_part=0.05)
    back = ExportOptionsDialog(w2.export_options, w2)
    assert back.sized.isChecked() and back.height.value() == 45.0 and back.z_up.isChecked()
    assert back.min_part.value() == 5
    back.surface.setCurrentIndex(1)
    assert back.options().resolution == 256


def test_export_options_say_when_the_finer_surface_is_no_finer_than_shown(window, monkeypatch):
    """At mesh resolution 256 (Edit > Preferences) 'Finer: 256³' was offered as finer: the export extracted the
    field again, taking longer, for the same surface."""
    from app.export_options import ExportOptionsDialog

    w = window
    seen = []
    monkeypatch.setattr(ExportOptionsDialog, "exec", lambda dlg: seen.append(dlg.surface.itemText(1)) or 0)
    for res in (256, 128):
        monkeypatch.setattr(w, "options", dataclasses.replace(w.options, resolution=res))
        w.export_options_dialog()
    assert "no finer than shown: the mesh resolution is 256" in seen[0]
    assert seen[1].startswith("Finer: 256") and "no finer" not in seen[1] and "takes longer" in seen[1]


def test_bad_inputs_give_clear_messages_and_lose_nothing(window, tmp_path):
    w = window
    # generate on an empty canvas
    sent = w.engine._gen
    key(w, Qt.Key.Key_G)
    assert "canvas is empty" in w.last_message and w.engine._gen == sent and w.shape is None
    # a broken image leaves the canvas as it was
    draw(w.canvas, [[(0.2, 0.2), (0.8, 0.8)]])
    before = w.history.current
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"this is not a png")
    assert not w.load_sketch(bad)
    assert "Could not load the sketch" in w.last_error and "not an image" in w.last_error
    assert w.history.current is before
    # a good one replaces the ink (undoable)
    import cv2

    img = np.full((400, 400), 255, np.uint8)
    cv2.rectangle(img, (100, 100), (300, 300), 0, 3)
    good = tmp_path / "square.png"
    cv2.imwrite(str(good), img)
    assert w.load_sketch(good)
    assert w.history.current.base_kind == "image" and w.history.current.raster().sum() > 300
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current is before
    # an unwritable export path
    key(w, Qt.Key.Key_G)
    assert w.shape is not None
    w.last_error = ""
    assert w.export_to(tmp_path / "no" / "such" / "folder" / "shape.obj")
    assert "Could not export" in w.last_error and "does not exist" in w.last_error
    w.last_error = ""
    w.export_to(tmp_path / "shape.xyz")
    assert "Could not export" in w.last_error and "unknown format" in w.last_error
    # the session is still usable after the errors
    w.set_view(90, 15)
    key(w, Qt.Key.Key_G)
    assert w.shape.n_views == 2


def test_engine_error_is_reported_and_session_stays_usable(window, monkeypatch):
    w = window
    generated(w)
    # an inverted canvas is rejected by the engine with a ValueError
    inverted = np.ones((256, 256), np.float32)
    w.engine.submit("generate", lambda h: h.session.generate(inverted, w.view), channel="shape")
    assert "Generation failed" in w.last_error and "inverted" in w.last_error
    assert w.shape.n_views == 1
    w.set_view(120, 15)
    key(w, Qt.Key.Key_G)
    assert w.shape.n_views == 2


# -- sessions ------------------------------------------------------------------------------------

def test_category_switch_resets_after_confirmation(window):
    w = window
    generated(w)
    w.set_view(90, 15)
    draw(w.canvas, [[(0.2, 0.2), (0.7, 0.7)]])
    asked = []
    w.ask = lambda q: asked.append(q) or False
    w.category_box.setCurrentText("airplane")
    assert asked and w.category == "chair" and w.category_box.currentText() == "chair" and w.shape is not None
    w.ask = lambda q: True
    w.category_box.setCurrentText("airplane")
    assert w.category == "airplane" and w.shape is None and w.viewer.n_faces == 0
    assert w.history.current.is_blank and len(w.drafts) == 0 and w.engine_state == "ready"
    assert "Draw an airplane" in w.canvas.hint and w.act_shadow.isChecked()
    assert "outlines" not in w.canvas.hint  # the chair's tip is the chair's
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape.n_views == 1 and w.shape.kind == "first"  # no features left from the chair
    assert w.new_session(confirm=False) and w.shape is None and w.history.current.is_blank


def test_missing_weights_keep_drawing_usable(make_window):
    from model.weights import WeightsError

    def no_weights(category):
        raise WeightsError(f"no bundled weights for {category} yet (expected assets/weights/{category}.pt)")

    w = make_window(session_factory=no_weights)
    assert w.engine_state == "unavailable"
    assert "unavailable" in w.engine_label.text().lower()
    assert "assets/weights/chair.pt" in w.engine_label.toolTip() and "--weights" in w.engine_label.toolTip()
    assert "unavailable" in w.canvas.banner and not w.act_generate.isEnabled()
    draw_chair(w)
    assert w.history.current.has_ink
    w.generate()
    assert "unavailable" in w.last_message and w.history.current.has_ink


def test_help_about_names_the_weights_device_and_settings(window, make_window):
    from model.weights import WeightsError

    assert window.ready
    rows = dict(window.about_rows())
    assert rows["category"] == "chair" and rows["weights"] == "demo weights (development model)"
    assert rows["device"].startswith("cpu, ") and "torch thread" in rows["device"] and "fp32" in rows["device"]
    assert rows["grid"] == "32\u00b3 features, meshes at 32\u00b3" and rows["mirror"].startswith("on")
    tip = window.engine_label.toolTip()
    assert "Weights: demo weights (development model)" in tip and f"Device: {rows['device']}" in tip
    window.act_mirror.trigger()
    assert dict(window.about_rows())["mirror"] == "off"
    help_menu = next(a.menu() for a in window.menuBar().actions() if a.text() == "&Help")
    assert window.act_about in help_menu.actions()
    window.act_about.trigger()
    box = window._about_box
    assert box.isVisible() and box.windowTitle() == "About GA-Sketching"
    text = box.findChild(QtWidgets.QTextBrowser, "about").toPlainText()
    assert "GA-Sketching desktop" in text and "demo weights (development model)" in text and rows["device"] in text
    box.accept()

    def no_weights(category):
        raise WeightsError(f"no bundled weights for {category} yet (expected assets/weights/{category}.pt)")

    w = make_window(session_factory=no_weights)
    assert dict(w.about_rows())["generation"].startswith("unavailable: no bundled weights for chair")


def test_quick_guide_is_in_help_and_shown_once_at_the_first_start(make_window):
    w = make_window()
    box = w.show_guide()
    assert box.isVisible() and "Generate (G)" in box.text() and "Mask (M)" in box.text() and "chair" in box.text()
    box.close()
    assert not w.first_run_guide()  # no dialogs (tests): never
    w.dialogs = True
    assert w.first_run_guide() and w._guide_box.isVisible()
    w._guide_box.close()
    assert not w.first_run_guide()  # seen once: not again, nor in the next run
    w.dialogs = False
    w.close()
    w2 = make_window()
    w2.dialogs = True
    assert not w2.first_run_guide()
    w2.dialogs = False


def test_preferences_persist_between_runs_and_bad_values_are_defaults(make_window, tmp_path, _own_preferences):
    w = make_window()
    defaults = (w.smooth_slider.value(), w.brush_slider.value(), w.act_cue.isChecked(), w.act_follow.isChecked())
    w.brush_slider.setValue(44)
    w.smooth_slider.setValue(4)
    w.act_cue.setChecked(False)
    w.act_follow.setChecked(False)
    w.splitter.setSizes([700, 500])
    sizes = w.splitter.sizes()
    w.prefs.remember("export", tmp_path / "out" / "x.obj")
    (tmp_path / "out").mkdir()
    w.close()
    assert _own_preferences.exists()
    w2 = make_window()
    assert (w2.smooth_slider.value(), w2.brush_slider.value(), w2.act_cue.isChecked(), w2.act_follow.isChecked()) \
        == (4, 44, False, False)
    assert w2.canvas.brush_px == 44.0 and w2.splitter.sizes() == sizes
    assert w2.smooth_slider.value() == 4 and w2.canvas.smoothing == 4.0
    assert w2.prefs.start("export", "chair.obj") == str((tmp_path / "out" / "chair.obj").resolve())
    assert w2.prefs.start("sketch") == ""  # never used: the current folder
    w2.close()
    # a study window's tools start from the defaults for every participant (the layout is kept)
    w3 = make_window(study_dir=tmp_path / "study")
    assert (w3.smooth_slider.value(), w3.brush_slider.value(), w3.act_cue.isChecked(), w3.act_follow.isChecked()) \
        == defaults
    assert w3.splitter.sizes() == sizes
    w3.close()
    # a hand-edited file: unreadable values are their defaults, an out-of-range size too
    _own_preferences.write_text("[tools]\nsmoothing=abc\nbrush=9999\n[canvas]\npoints=maybe\n[window]\ngeometry=xyz\n")
    w4 = make_window()
    assert (w4.smooth_slider.value(), w4.brush_slider.value(), w4.act_cue.isChecked()) == defaults[:3]
    # a preferences file that cannot be written: said once, nothing else lost
    (tmp_path / "a-file").write_text("")
    w5 = make_window(settings=tmp_path / "a-file" / "preferences.ini")
    w5.brush_slider.setValue(48)
    w5._save_prefs()
    assert "Preferences are not kept: could not write the preferences file" in w5.last_message
    w5.notify("something else")
    w5._save_prefs()
    assert w5.last_message == "something else" and w5.brush_slider.value() == 48


def _drag_events(w, paths):
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(str(p)) for p in paths])
    at = w.canvas.mapTo(w, w.canvas.rect().center())
    enter = QtGui.QDragEnterEvent(QtCore.QPointF(at), Qt.DropAction.CopyAction, mime, Qt.MouseButton.NoButton,
                                  Qt.KeyboardModifier.NoModifier)
    drop = QtGui.QDropEvent(QtCore.QPointF(at), Qt.DropAction.CopyAction, mime, Qt.MouseButton.NoButton,
                            Qt.KeyboardModifier.NoModifier)
    return mime, enter, drop


def test_clear_on_a_canvas_with_only_a_mask_says_how_to_clear_the_mask(window):
    """Clear (C) clears the sketch and keeps the mask; with no strokes it says so, and names Clear mask, instead of
    doing nothing without a word."""
    w = window
    key(w, Qt.Key.Key_M)
    draw(w.canvas, [[(0.4, 0.4), (0.6, 0.6)]])
    key(w, Qt.Key.Key_P)
    assert w.history.current.mask and not w.history.current.ink
    w.last_message = ""
    key(w, Qt.Key.Key_C)
    assert "Shift+C" in w.last_message and w.history.current.mask
    key(w, Qt.Key.Key_C, Qt.KeyboardModifier.ShiftModifier)
    assert not w.history.current.mask
    key(w, Qt.Key.Key_C)
    assert w.last_message == "The sketch is already empty."


def test_dropped_files_open_by_kind_and_others_are_refused(window, tmp_path):
    import cv2

    w = window
    draw_chair(w)
    drawn = w.history.current.raster()
    png = tmp_path / "chair.png"
    cv2.imwrite(str(png), (255 * (1 - drawn)).astype(np.uint8))  # dark lines on white paper
    w.clear_canvas()
    mime, enter, drop = _drag_events(w, [png])
    w.dragEnterEvent(enter)
    assert enter.isAccepted()
    text = QtCore.QMimeData()
    text.setText("not a file")
    plain = QtGui.QDragEnterEvent(enter.position(), Qt.DropAction.CopyAction, text,
                                  Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier)
    plain.ignore()
    w.dragEnterEvent(plain)
    assert not plain.isAccepted()
    w.dropEvent(drop)
    assert "Loaded chair.png" in w.last_message and w.history.current.has_ink
    got = w.history.current.raster() > 0.5
    assert (got & (drawn > 0.5)).sum() > 0.5 * got.sum()  # the drawing came back (thinned to ~2 px)
    # a saved session: opened (the work is saved, so nothing is asked)
    key(w, Qt.Key.Key_G)
    assert w.shape is not None and w.save_session_to(tmp_path / "s.zip")
    w.ask = lambda q: pytest.fail(f"asked {q!r} with everything saved")
    mime2, _, drop2 = _drag_events(w, [tmp_path / "s.zip", png])  # (the event holds the mime data: keep it)
    w.dropEvent(drop2)
    assert "Opened s.zip: 1 step replayed" in w.last_message, w.last_error
    assert "One file at a time: chair.png not opened." in w.last_message  # after the opening's own message
    # a point cloud on sketch-only weights, and a file of no known kind: said, nothing changes
    np.savetxt(tmp_path / "scan.xyz", np.zeros((10, 3)))
    faces = w.shape.n_faces
    assert not w.open_dropped(tmp_path / "scan.xyz") or "do not take a point cloud" in w.last_error
    (tmp_path / "notes.docx").write_text("x")
    assert not w.open_dropped(tmp_path / "notes.docx")
    assert "Cannot open notes.docx here: drop a sketch image" in w.last_error and w.shape.n_faces == faces


def test_save_writes_to_the_session_file_and_the_title_names_it(window, make_window, tmp_path, monkeypatch):
    from model.recording import load_session

    w = window
    asked = []

    def dialog(parent, title, start, filt):
        asked.append(title)
        return str(tmp_path / ("a" if len(asked) == 1 else "b")), "Session archive (*.zip)"

    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName", staticmethod(dialog))
    assert w.windowTitle() == "Untitled[*] \u2014 GA-Sketching" and not w.isWindowModified()
    generated(w)
    assert w.isWindowModified()
    key(w, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)  # the first save asks where
    assert len(asked) == 1 and w.session_file == tmp_path / "a.zip" and (tmp_path / "a.zip").is_file()
    assert w.windowTitle() == "a.zip[*] \u2014 GA-Sketching" and not w.isWindowModified()
    draw(w.canvas, [[(0.1, 0.1), (0.3, 0.15)]])
    assert w.isWindowModified()
    key(w, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)  # then it saves there, asking nothing
    assert len(asked) == 1 and not w.isWindowModified()
    assert len(load_session(tmp_path / "a.zip").canvas["current"]["states"][-1]["ink"]) == len(w.history.current.ink)
    key(w, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)  # save as
    assert len(asked) == 2 and w.session_file == tmp_path / "b.zip" and w.windowTitle().startswith("b.zip")
    w2 = make_window()
    assert w2.open_session(tmp_path / "a.zip", confirm=False)
    assert w2.session_file == tmp_path / "a.zip" and w2.windowTitle().startswith("a.zip") and not w2.isWindowModified()
    w2.new_session(confirm=False)
    assert w2.session_file is None and w2.windowTitle().startswith("Untitled")
    shortcuts = {k.toString(): a for a in w.actions() for k in a.shortcuts()}
    assert shortcuts["Ctrl+S"] is w.act_save_session and shortcuts["Ctrl+E"] is w.act_export


def test_quit_asks_only_while_work_is_unsaved(window, tmp_path):
    w = window
    w.dialogs = True
    asked = []
    w.ask = lambda q: asked.append(q) or False
    assert not w.unsaved_since_save  # nothing drawn: closing asks nothing
    generated(w)
    assert not w.close() and w.isVisible() and "not saved in a session file" in asked[-1]
    assert "Recover autosave" in asked[-1]
    assert w.save_session_to(tmp_path / "s")
    n = len(asked)
    w.new_session()  # saved: a new session needs no confirmation either
    assert len(asked) == n and w.shape is None
    draw_chair(w)
    assert not w.close() and len(asked) == n + 1  # new strokes since the save
    w.ask = lambda q: True
    assert w.open_session(tmp_path / "s")  # an opened file is saved work, its reference sketch too
    w.ask = lambda q: asked.append(q) or False
    w.set_view(200, 15)  # (a reference sketch arrives for the new view)
    assert w.history.current.base is not None and not w.unsaved_since_save
    assert w.close() and not w.isVisible() and len(asked) == n + 1


def test_sketch_and_3d_view_images_are_saved_and_the_sketch_reads_back(window, tmp_path):
    import cv2

    w = window
    assert not w.save_sketch_image(tmp_path / "empty.png") and "canvas is empty" in w.last_message
    generated(w)
    drawn = w.history.current.raster() > 0.5
    assert w.save_sketch_image(tmp_path / "sketch") and "Saved the sketch image" in w.last_message
    img = cv2.imread(str(tmp_path / "sketch.png"), cv2.IMREAD_UNCHANGED)
    assert img.shape == (256, 256) and set(np.unique(img)) == {0, 255}
    np.testing.assert_array_equal(img == 0, drawn)
    w.clear_canvas()
    assert w.load_sketch(tmp_path / "sketch.png")
    back = w.history.current.raster() > 0.5
    assert (back & drawn).sum() > 0.9 * back.sum()  # Load sketch reads the saved picture back
    assert w.save_view_image(tmp_path / "view.png")
    view = cv2.imread(str(tmp_path / "view.png"))
    assert min(view.shape[:2]) > 100
    assert view.reshape(-1, 3).std(0).max() > 5  # a shape, not a blank picture
    assert not w.save_view_image(tmp_path / "missing" / "view.png")
    assert "folder" in w.last_error and "does not exist" in w.last_error
    assert not w.save_sketch_image(tmp_path / "s.weird") and "cannot be written there" in w.last_error
    assert not (tmp_path / "s.weird").exists()
    assert w.act_save_sketch_image in next(a.menu() for a in w.menuBar().actions() if a.text() == "&File").actions()


def test_turntable_animation_is_one_turn_of_the_shape_as_a_looping_gif(window, tmp_path):
    from PIL import Image

    w = window
    assert not w.save_turntable(tmp_path / "t.gif") and "no shape to turn" in w.last_message
    generated(w)
    cam = w.viewer.plotter.camera
    before = np.array([cam.position, cam.up])
    assert w.save_turntable(tmp_path / "t", frames=8) and "8 frames" in w.last_message
    np.testing.assert_allclose([cam.position, cam.up], before, atol=1e-9)  # the viewer's camera is put back
    with Image.open(tmp_path / "t.gif") as im:
        assert im.n_frames == 8 and max(im.size) <= 480 and im.info.get("loop") == 0
        frames = []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("L"), np.float32))
    assert np.abs(frames[0] - frames[2]).mean() > 1.0  # a quarter turn later the shape looks different
    assert frames[0].std() > 5  # a shape, not a blank frame
    assert not w.save_turntable(tmp_path / "missing" / "t.gif") and "does not exist" in w.last_error
    assert sorted(p.name for p in tmp_path.glob("*.gif*")) == ["t.gif"]  # no part file left


def test_the_3d_view_image_of_an_empty_viewer_is_refused_as_the_turntable_is(window, tmp_path, monkeypatch):
    """Save 3D view image before any shape wrote a picture of the empty viewer's placeholder and said 'Saved'
    (the sketch image and the turntable say there is nothing to save); the menu says so before asking for a name."""
    w = window
    assert not w.viewer.shows_mesh
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName", lambda *a, **k: pytest.fail("asked for a name"))
    w.last_message = ""
    w.save_view_image_dialog()
    assert "no shape" in w.last_message
    assert not w.save_view_image(tmp_path / "v.png") and "no shape" in w.last_message
    assert not (tmp_path / "v.png").exists()
    generated(w)
    assert w.save_view_image(tmp_path / "v.png") and (tmp_path / "v.png").is_file()


def test_a_picture_saved_to_the_name_of_a_folder_says_it_is_a_folder(window, tmp_path):
    """Save 3D view image / sketch image onto a folder's name said 'a folder without write permission, or
    an unknown picture type' (neither: it is a folder); the turntable said just 'Is a directory'."""
    w = window
    generated(w)
    (tmp_path / "v.png").mkdir()
    (tmp_path / "t.gif").mkdir()
    for save, name in ((w.save_view_image, "v.png"), (w.save_sketch_image, "v.png"), (w.save_turntable, "t.gif")):
        w.last_error = None
        assert not save(tmp_path / name)
        assert f"{tmp_path / name} is a folder" in w.last_error and "permission" not in w.last_error
    assert sorted(p.name for p in tmp_path.glob("[tv]*")) == ["t.gif", "v.png"]  # nothing else written


def test_the_viewer_keeps_the_unit_cube_in_frame_when_it_is_made_narrow(window):
    """Dragging the splitter so that the 3D viewer is taller than wide cut the shape off at its sides: the camera's
    framing was worked out from the viewer's size only at a view change. A zoom of the user's is kept."""
    w = window
    generated(w)

    def half_width():  # of the part of the shapes' plane the viewer shows
        cam, p = w.viewer.plotter.camera, w.viewer.plotter
        return cam.parallel_scale * p.width() / max(1, p.height())

    assert half_width() >= 0.5
    total = sum(w.splitter.sizes())
    w.splitter.setSizes([total - 300, 300])
    pump(100)
    assert w.viewer.plotter.width() < w.viewer.plotter.height()
    assert half_width() >= 0.5
    w.viewer.plotter.camera.parallel_scale *= 0.5  # the user zooms in with the wheel
    w.splitter.setSizes([total - 400, 400])
    pump(100)
    p = w.viewer.plotter
    assert w.viewer.plotter.camera.parallel_scale * p.width() / p.height() == pytest.approx(0.5 * 1.02 / 2, rel=0.02)


def test_viewer_edges_and_the_ghost_of_the_previous_shape(window):
    w = window
    key(w, Qt.Key.Key_W)
    assert w.act_edges.isChecked() and w.viewer.shows_edges
    key(w, Qt.Key.Key_G, Qt.KeyboardModifier.ShiftModifier)
    assert w.act_ghost.isChecked() and not w.viewer.shows_ghost  # no earlier shape yet
    first = generated(w)
    assert not w.viewer.shows_ghost  # the first shape has no predecessor
    w.set_view(120, 15)
    draw(w.canvas, [[(0.3, 0.8), (0.7, 0.8)]])
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "refine" and w.viewer.ghost_faces == first.n_faces
    before = w.viewer.screenshot().astype(int)
    w.act_ghost.setChecked(False)
    assert not w.viewer.shows_ghost
    assert np.abs(w.viewer.screenshot().astype(int) - before).max() > 0  # the ghost was drawn
    w.act_ghost.setChecked(True)
    assert w.viewer.ghost_faces == first.n_faces
    w.undo_shape()
    assert w.shape.kind == "undo" and w.viewer.shows_ghost  # undo's ghost: the refined shape
    w.act_edges.setChecked(False)
    assert not w.viewer.shows_edges
    assert w.new_session(confirm=False) and not w.viewer.shows_ghost


def test_canvas_zoom_and_pan_draw_in_image_coordinates(window):
    w = window
    c = w.canvas
    f = c.frame()
    key(w, Qt.Key.Key_Equal, Qt.KeyboardModifier.ControlModifier)
    assert c.zoom == pytest.approx(1.25)
    c.set_zoom(2.0)
    assert c.area().width() == pytest.approx(2 * f.width()) and c.to_normalized(f.center()) == (0.5, 0.5)
    # a line across the middle 80 % of the frame is 40 % of the image wide at zoom 2
    y = f.center().y()
    p0 = QtCore.QPoint(round(f.left() + 0.1 * f.width()), round(y))
    p1 = QtCore.QPoint(round(f.right() - 0.1 * f.width()), round(y))
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    QTest.mouseMove(c, p1)
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p1)
    (stroke,) = w.history.current.ink
    xs = [x for x, _ in stroke.points]
    assert max(xs) - min(xs) == pytest.approx(0.4, abs=0.01) and min(xs) == pytest.approx(0.3, abs=0.01)
    cols = np.nonzero(w.history.current.raster()[128])[0]
    assert abs(cols.min() - 0.3 * 256) <= 3 and abs(cols.max() - 0.7 * 256) <= 3
    # Ctrl + wheel zooms about the cursor: the image point under it stays
    at = QtCore.QPointF(f.center().x() + 30, f.center().y() - 20)
    before = c.to_normalized(at)
    ev = QtGui.QWheelEvent(at, c.mapToGlobal(at), QtCore.QPoint(0, 0), QtCore.QPoint(0, 120), Qt.MouseButton.NoButton,
                           Qt.KeyboardModifier.ControlModifier, Qt.ScrollPhase.NoScrollPhase, False)
    QtWidgets.QApplication.sendEvent(c, ev)
    assert c.zoom == pytest.approx(2.5) and c.to_normalized(at) == pytest.approx(before, abs=1e-6)
    assert w.shape is None  # the canvas zoom is not the shape's scale
    # middle-drag pans; the image never leaves the frame
    x0 = c.to_normalized(f.center())[0]
    QTest.mousePress(c, Qt.MouseButton.MiddleButton, Qt.KeyboardModifier.NoModifier, f.center().toPoint())
    QTest.mouseMove(c, f.center().toPoint() + QtCore.QPoint(50, 0))
    QTest.mouseRelease(c, Qt.MouseButton.MiddleButton, Qt.KeyboardModifier.NoModifier,
                       f.center().toPoint() + QtCore.QPoint(50, 0))
    assert c.to_normalized(f.center())[0] == pytest.approx(x0 - 50 / c.area().width(), abs=1e-6)
    assert len(w.history.current.ink) == 1  # panning draws nothing
    c.pan_by(10000, -10000)
    a = c.area()
    assert a.left() == pytest.approx(f.left()) and a.bottom() == pytest.approx(f.bottom())
    c.set_zoom(100)
    assert c.zoom == 4.0
    key(w, Qt.Key.Key_0, Qt.KeyboardModifier.ControlModifier)
    assert c.zoom == 1.0 and c.area() == f


def test_pen_smoothing_slider_smooths_free_form_strokes_only(window):
    w = window
    zigzag = [(0.2 + 0.005 * i, 0.5 + (0.006 if i % 2 else -0.006)) for i in range(120)]
    draw(w.canvas, [zigzag])
    raw = np.asarray(w.history.current.ink[-1].points)
    w.smooth_slider.setValue(6)
    assert w.canvas.smoothing == 6 and w._slider_labels[w.smooth_slider].text() == "6"
    draw(w.canvas, [zigzag])
    smooth = np.asarray(w.history.current.ink[-1].points)
    assert np.abs(smooth[1:-1, 1] - 0.5).mean() < 0.35 * np.abs(raw[1:-1, 1] - 0.5).mean()
    assert np.allclose(smooth[0], raw[0]) and np.allclose(smooth[-1], raw[-1])
    key(w, Qt.Key.Key_L)
    draw(w.canvas, [[(0.2, 0.7), (0.6, 0.75)]])
    assert len(w.history.current.ink[-1].points) == 2  # a straight line is as drawn


def test_shift_snaps_straight_strokes_to_15_degree_steps(window):
    import math

    w = window
    c = w.canvas
    key(w, Qt.Key.Key_L)
    a = c.area()
    start = QtCore.QPoint(round(a.left() + 0.3 * a.width()), round(a.top() + 0.5 * a.height()))
    d = 0.3 * a.width()
    for mods, deg_in, deg_out in ((Qt.KeyboardModifier.ShiftModifier, 9.0, 15.0),
                                  (Qt.KeyboardModifier.ShiftModifier, 4.0, 0.0),
                                  (Qt.KeyboardModifier.ShiftModifier, -50.0, -45.0),
                                  (Qt.KeyboardModifier.NoModifier, 9.0, None)):
        rad = math.radians(deg_in)
        end = start + QtCore.QPoint(round(d * math.cos(rad)), round(d * math.sin(rad)))
        QTest.mousePress(c, Qt.MouseButton.LeftButton, mods, start)
        QTest.mouseMove(c, end)
        QTest.mouseRelease(c, Qt.MouseButton.LeftButton, mods, end)
        (x0, y0), (x1, y1) = w.history.current.ink[-1].points
        got = math.degrees(math.atan2(y1 - y0, x1 - x0))
        assert got == pytest.approx(deg_in if deg_out is None else deg_out, abs=0.5 if deg_out is None else 1e-6)
        assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.3, abs=0.01)  # the length is kept


def test_select_tool_moves_copies_mirrors_and_deletes_a_part_of_the_drawing(window):
    from app.sketch import Tool

    w = window
    c = w.canvas
    leg = [(0.2, 0.3), (0.22, 0.5), (0.25, 0.7)]
    seat = [(0.5, 0.2), (0.8, 0.25)]
    draw(c, [leg, seat])
    before = np.array(w.history.current.raster())
    key(w, Qt.Key.Key_V)
    assert c.tool is Tool.SELECT and w.tool_actions[Tool.SELECT].isChecked()
    draw(c, [[(0.6, 0.6), (0.9, 0.6), (0.9, 0.9), (0.6, 0.9), (0.6, 0.61)]])  # nothing there
    assert c.selection is None and "Nothing is drawn" in w.last_message
    draw(c, [[(0.1, 0.2), (0.35, 0.2), (0.35, 0.8), (0.1, 0.8), (0.1, 0.21)]])
    assert c.selection is not None and "Selected" in w.last_message
    n = len(w.history.states)
    # drag it: while the button is down the canvas shows it at the mouse, on release the sketch changes
    QTest.mousePress(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.22, 0.5))
    QTest.mouseMove(c, c.to_widget(0.42, 0.5))
    QTest.mouseMove(c, c.to_widget(0.52, 0.5))
    img = c.grab().toImage()
    at = c.to_widget(0.52, 0.5)
    assert min(QtGui.QColor(img.pixel(at.x() + dx, at.y())).lightness() for dx in range(-4, 5)) < 128
    assert len(w.history.states) == n  # not yet
    QTest.mouseRelease(c, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, c.to_widget(0.52, 0.5))
    cur = w.history.current
    moved = np.asarray(cur.ink[0].points) - np.asarray(leg)
    assert len(cur.ink) == 2 and np.allclose(moved[:, 0], 0.3, atol=0.01) and np.allclose(moved[:, 1], 0, atol=0.01)
    assert cur.ink[1].points[0] == pytest.approx(seat[0], abs=0.01)
    assert c.selection is not None and c.selection.lasso[0][0] == pytest.approx(0.1 + 0.3, abs=0.01)  # it follows
    assert w.history.dirty
    # copy (a second leg), mirror, delete: each one undoable step
    key(w, Qt.Key.Key_D, Qt.KeyboardModifier.ControlModifier)
    assert len(w.history.current.ink) == 3 and "Copied" in w.last_message
    assert w.history.current.ink[1] is cur.ink[1] and w.history.current.base is None  # the seat untouched
    copy = np.asarray(w.history.current.ink[2].points)
    key(w, Qt.Key.Key_H)
    flipped = np.asarray(w.history.current.ink[2].points)
    assert np.allclose(flipped[:, 1], copy[:, 1]) and flipped[0, 0] > flipped[-1, 0] and copy[0, 0] < copy[-1, 0]
    # the wheel over the selection scales it (not the shape), "," and "." too
    ys = np.asarray(w.history.current.ink[2].points)[:, 1]
    at = c.to_widget(*np.asarray(c.selection.lasso).mean(0))
    ev = QtGui.QWheelEvent(QtCore.QPointF(at), QtCore.QPointF(c.mapToGlobal(at)), QtCore.QPoint(0, 0),
                           QtCore.QPoint(0, 240), Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier,
                           Qt.ScrollPhase.NoScrollPhase, False)
    QtWidgets.QApplication.sendEvent(c, ev)
    ys2 = np.asarray(w.history.current.ink[2].points)[:, 1]
    assert np.ptp(ys2) == pytest.approx(np.ptp(ys) * 1.21, rel=1e-6) and w.shape is None
    key(w, Qt.Key.Key_Comma)
    key(w, Qt.Key.Key_Comma)
    assert np.ptp(np.asarray(w.history.current.ink[2].points)[:, 1]) == pytest.approx(np.ptp(ys), rel=1e-6)
    key(w, Qt.Key.Key_Delete)
    assert len(w.history.current.ink) == 2 and c.selection is None
    # undo goes back one edit at a time (move, copy, flip, wheel, two shrinks, delete) and drops the selection
    for _ in range(7):
        key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert np.array_equal(np.array(w.history.current.raster()), before) and c.selection is None
    # Ctrl+A takes everything, Esc lets go, another tool drops the selection
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    assert c.selection is not None and c.tool is Tool.SELECT
    key(w, Qt.Key.Key_Escape)
    assert c.selection is None
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_P)
    assert c.selection is None and c.tool is Tool.PEN
    key(w, Qt.Key.Key_Delete)  # nothing selected: said, nothing lost
    assert "Nothing is selected" in w.last_message and len(w.history.current.ink) == 2


def test_a_selected_part_of_the_reference_sketch_becomes_the_users_drawing(window):
    w = window
    generated(w)
    w.az_slider.setValue(120)
    ref = w.history.current
    assert ref.base_kind == "reference" and not w.history.dirty and ref.raster().sum() > 200
    key(w, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    key(w, Qt.Key.Key_Delete)
    assert not w.history.current.has_ink and not w.history.dirty  # an empty canvas, not an empty drawing
    key(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.history.current is ref
    lasso = [(0.0, 0.0), (0.5, 0.0), (0.5, 1.0), (0.0, 1.0)]  # the left half, moved up
    w.canvas.set_selection(ref.select(lasso))
    w.edit_selection("move", (0.0, -0.05))
    cur = w.history.current
    assert cur.base_kind == "image" and w.history.dirty
    r0, r1 = np.array(ref.raster()) > 0, np.array(cur.raster()) > 0
    assert np.array_equal(r0[:, 130:], r1[:, 130:])  # the right half as it was
    assert np.array_equal(r1[:-13, :126], r0[13:, :126])
    assert w.generate() and w.shape.n_views == 2  # the edited reference refines the shape


def test_file_dialogs_open_in_the_folder_their_kind_last_used(window, tmp_path, monkeypatch):
    import cv2

    w = window
    (tmp_path / "sketches").mkdir()
    png = tmp_path / "sketches" / "a.png"
    img = np.full((256, 256), 255, np.uint8)
    cv2.line(img, (40, 200), (220, 60), 0, 3)
    cv2.imwrite(str(png), img)
    starts = []
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        lambda parent, title, start, filt: starts.append((title, start)) or (str(png), ""))
    w.load_sketch_dialog()
    assert "Loaded a.png" in w.last_message and starts[-1] == ("Load a sketch image", "")
    w.load_sketch_dialog()
    assert starts[-1][1] == str((tmp_path / "sketches").resolve())
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        lambda parent, title, start, filt: starts.append((title, start)) or ("", ""))
    w.open_session_dialog()  # another kind: its own folder (none yet); cancelled: nothing happens
    assert starts[-1] == ("Open a session", "") and w.prefs.folder("session") == ""


def test_shadow_backdrop_before_first_generation(make_window, tmp_path):
    import cv2

    from model.sheets import nearest_shadow

    root = tmp_path / "shadows"
    (root / "chair").mkdir(parents=True)
    from model.cameras import View

    img = np.full((256, 256), 255, np.uint8)
    cv2.circle(img, (128, 128), 60, 90, 3)
    cv2.imwrite(str(nearest_shadow(root / "chair", View(30, 15))), img)
    w = make_window(shadows_root=root)
    assert w.canvas._shadow is not None and w.canvas.show_shadow
    a = grab_array(w.canvas)
    centre = w.canvas.to_widget(0.5, 0.5 - 60 / 256)
    assert a[centre.y() - 2 : centre.y() + 3, centre.x() - 2 : centre.x() + 3].min() < 230  # the shadow line
    w.set_view(200, 0)  # no file for this view: no backdrop, no error
    assert w.canvas._shadow is None
    w.set_view(30, 15)
    key(w, Qt.Key.Key_S)
    assert not w.canvas.show_shadow
    key(w, Qt.Key.Key_S)
    generated(w)
    assert not w.canvas.show_shadow  # off once there is a shape, toggleable
    key(w, Qt.Key.Key_S)
    assert w.canvas.show_shadow


def test_screenshot_after_generation_is_not_blank(window):
    w = window
    generated(w)
    w.set_view(120, 15)
    key(w, Qt.Key.Key_G)
    pump(50)
    ARTIFACTS.mkdir(exist_ok=True)
    from app.screenshot import save_window

    path = save_window(w, ARTIFACTS / "app-window.png")
    assert path.exists() and path.stat().st_size > 10_000
    a = grab_array(w)
    vr = w.viewer.geometry()
    tl = w.viewer.mapTo(w, QtCore.QPoint(0, 0))
    region = a[tl.y() : tl.y() + vr.height(), tl.x() : tl.x() + vr.width()]
    background = np.array([255, 255, 255])
    shape_px = (np.abs(region.astype(int) - background).sum(-1) > 40).sum()
    assert shape_px > 5000, shape_px
    canvas = grab_array(w.canvas)
    assert (canvas.sum(-1) < 200).sum() > 300  # dark strokes on the canvas


def test_viewer_renders_when_the_shape_changes_and_not_when_idle(window):
    """No timer re-renders the 3D view (pyvistaqt's default ``auto_update`` of 5 per second kept a
    software OpenGL busy on both cores of a 2-core machine, idle or not); a new shape or view still
    repaints it."""
    w = window
    plotter = w.viewer.plotter
    assert not plotter.render_timer.isActive()
    renders = []
    tag = plotter.ren_win.AddObserver("EndEvent", lambda *args: renders.append(time.perf_counter()))
    try:
        pump(300)
        renders.clear()
        pump(1000)
        assert renders == []  # idle: nothing renders (the 5 Hz timer would have rendered ~5 times)
        generated(w)
        pump(200)
        assert len(renders) >= 1  # the new mesh is drawn without anybody calling render()
        n = len(renders)
        w.viewer.set_view(w.view)
        pump(200)
        assert len(renders) > n
        # a left-drag in the viewer rotates the camera and renders, as before
        n, pos0 = len(renders), tuple(plotter.camera.position)
        widget = plotter.interactor
        c = widget.rect().center()
        L, no = Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier
        QTest.mousePress(widget, L, no, c)
        for dx in range(10, 120, 10):
            QTest.mouseMove(widget, c + QtCore.QPoint(dx, dx // 3))
            pump(10)
        QTest.mouseRelease(widget, L, no, c + QtCore.QPoint(110, 36))
        pump(200)
        assert tuple(plotter.camera.position) != pos0 and len(renders) > n
    finally:
        plotter.ren_win.RemoveObserver(tag)


# -- responsiveness ------------------------------------------------------------------------------

def test_gui_stays_responsive_while_a_slow_generation_runs(make_window, factory):
    slow = []

    def slow_factory(category):
        s = SlowSession(factory(category), delay=1.0)
        slow.append(s)
        return s

    w = make_window(session_factory=slow_factory, sync=False)
    QtCore.QCoreApplication.processEvents()
    assert wait_until(lambda: w.engine_state == "ready", 20) and not w.engine.sync
    draw_chair(w)
    ticks = []
    timer = QtCore.QTimer()
    timer.setInterval(20)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    key(w, Qt.Key.Key_G)
    assert w.progress.isVisible() and not w.act_generate.isEnabled()  # busy indicator
    key(w, Qt.Key.Key_G)  # ignored while busy: no second request
    deadline = time.monotonic() + 30
    while w.shape is None and time.monotonic() < deadline:
        pump(5)
    timer.stop()
    assert w.shape is not None and w.shape.n_faces > 0, w.last_message
    assert slow[0].calls == 1
    gaps = np.diff(ticks)
    print(f"timer ticks during the slow generation: {len(ticks)}, longest gap {gaps.max() * 1000:.0f} ms")
    assert len(ticks) >= 30, len(ticks)  # at least ~1 s of ticks
    # a GUI thread blocked by the 1 s generation would show a gap of >= 1 s; 0.3 s leaves room for a
    # loaded 2-core machine (135 ms was seen once on a CPU without AMX, in CI)
    assert gaps.max() < 0.3, f"the GUI thread stalled for {gaps.max() * 1000:.0f} ms"
    # the autosave job that follows the step may keep the worker busy a moment longer
    assert wait_until(lambda: not w.progress.isVisible(), 10)
    assert w.act_generate.isEnabled()
    # stale replies are dropped: rotate quickly through many views; only the last reference lands
    for az in range(40, 100, 5):
        w.set_view(az, 15)
    wait_until(lambda: not w.engine.busy, 20)
    assert w.key == (95, 15) and w.history.current.base_kind == "reference"
    from app.engine import Reply

    assert w.engine.is_stale(Reply(gen=1, kind="reference", channel="reference"))


def test_pyvista_qt_interactor_renders(qtbot):
    import pyvista as pv
    from pyvistaqt import QtInteractor

    plotter = QtInteractor()
    qtbot.addWidget(plotter)
    plotter.add_mesh(pv.Sphere(), color="orange")
    plotter.show()
    plotter.render()
    img = plotter.screenshot(return_img=True)
    assert img.shape[0] > 0 and np.unique(img.reshape(-1, img.shape[-1]), axis=0).shape[0] > 2
    plotter.close()


def test_cli_opens_and_says_when_weights_are_missing(qtbot, monkeypatch, tmp_path):
    """``ga-sketching app`` through app.cli: the window opens; without bundled weights it says
    generation is unavailable (here the weights folder is pointed at an empty one)."""
    import model.weights as mw
    from app import cli

    monkeypatch.setattr(mw, "WEIGHTS_DIR", tmp_path)
    seen = {}

    def check():
        for top in QtWidgets.QApplication.topLevelWidgets():
            if top.objectName() == "" and hasattr(top, "engine_state"):
                seen["state"] = top.engine_state
                seen["label"] = top.engine_label.toolTip()

    QtCore.QTimer.singleShot(1200, check)
    assert cli.main(["app", "--quit-after", "1.5"]) == 0
    assert seen.get("state") == "unavailable", seen
    assert "weights" in seen["label"]


def test_cli_opens_a_file_given_on_the_command_line(qtbot, monkeypatch, tmp_path):
    """``ga-sketching app FILE`` opens FILE as a drop would: a sketch image goes onto the canvas
    (even without weights: drawing needs no model); a file it cannot open is said."""
    import cv2

    import model.weights as mw
    from app import cli

    monkeypatch.setattr(mw, "WEIGHTS_DIR", tmp_path)
    img = np.full((256, 256), 255, np.uint8)
    cv2.line(img, (40, 60), (200, 180), 0, 2)
    cv2.imwrite(str(tmp_path / "mine.png"), img)
    (tmp_path / "notes.doc").write_text("x")
    for name, want in (("mine.png", "ink"), ("notes.doc", "Cannot open notes.doc")):
        seen = {"messages": set(), "done": False}

        def check(seen=seen):  # the window's state until it closes (it opens the file once its engine loaded)
            if seen["done"]:
                return
            for top in QtWidgets.QApplication.topLevelWidgets():
                if top.isVisible() and hasattr(top, "engine_state") and hasattr(top, "history"):
                    seen["ink"] = top.history.current.has_ink
                    seen["messages"].update({top.last_message, getattr(top, "last_error", "")})
            QtCore.QTimer.singleShot(100, check)

        QtCore.QTimer.singleShot(100, check)
        assert cli.main(["app", str(tmp_path / name), "--quit-after", "4"]) == 0
        seen["done"] = True
        assert (seen.get("ink") is True) if want == "ink" else any(want in m for m in seen["messages"]), seen


def test_a_file_or_an_app_option_without_the_app_command_opens_the_window(tmp_path, monkeypatch, capsys):
    """``ga-sketching FILE`` (how a desktop file association calls it) and ``ga-sketching --category
    airplane`` went to the headless command line, which said "invalid choice": they start the window as
    ``ga-sketching app ...`` does; the headless commands still go to ``model.cli``; a missing file or an
    unknown word is said, naming ``ga-sketching app FILE``."""
    import argparse

    import app.main_window as mw
    import model.cli as mc
    from app import cli

    calls = []
    monkeypatch.setattr(mw, "run", lambda argv, splash=None: calls.append(("app", argv)) or 0)
    monkeypatch.setattr(mc, "main", lambda argv=None: calls.append(("headless", argv)) or 0)
    session = tmp_path / "mine"
    session.mkdir()
    (tmp_path / "chair.zip").write_bytes(b"PK")
    for argv in ([str(tmp_path / "chair.zip"), "--no-splash"], [str(session), "--no-splash"],
                 ["--category", "airplane", "--no-splash"], ["--category=animal", "--no-splash"],
                 ["-v", str(session), "--no-splash"]):
        calls.clear()
        assert cli.main(argv) == 0 and calls == [("app", argv)], argv
    calls.clear()
    assert cli.main(["app", "--no-splash", str(session)]) == 0 and calls == [("app", ["--no-splash", str(session)])]
    for argv in (["weights", "--json"], ["-v", "data", "build"], ["--help"]):
        calls.clear()
        assert cli.main(argv) == 0 and calls == [("headless", argv)], argv
    assert "ga-sketching app --help" in capsys.readouterr().out  # --help names the window, not only the tools
    calls.clear()
    assert cli.main([str(tmp_path / "gone.zip")]) == 2 and not calls
    err = capsys.readouterr().err
    assert "gone.zip" in err and "no such file" in err and "ga-sketching app FILE" in err
    assert cli.main(["trian"]) == 2 and not calls
    err = capsys.readouterr().err
    assert "'trian' is not a command" in err and "train" in err and "ga-sketching app FILE" in err
    # the lists the choice is made by are the parsers' own
    sub = next(a for a in mc.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == cli.HEADLESS_COMMANDS
    app_opts = {o for a in mw.build_parser()._actions for o in a.option_strings}
    assert app_opts - {"-h", "--help", "-v", "--verbose"} == cli.APP_OPTIONS


def test_traced_session_redraws_a_generated_sketch_at_two_views(window):
    """The screenshot script's traced session: pen strokes copying a generated animal head's
    sketch at two views, each generated (the README's animal screenshot)."""
    from app.screenshot import traced_session

    w = window
    traced_session(w, "animal", 3)
    assert w.shape is not None and w.shape.n_views == 2 and w.shape.n_faces > 0
    assert len(w.history.current.ink) > 5 and w.history.current.base is None  # the reference was cleared
