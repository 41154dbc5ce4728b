"""The main window: wires the canvas, the viewer, the controls and the engine together.

It holds the app's state (current view, the per-view sketch histories, the last shape snapshot)
and turns user actions into engine requests (``app.engine``); it never touches tensors and never
calls the session from the GUI thread.

Workflow (paper, Sec. 3): draw a sketch over the shadow backdrop, Generate; rotate the canvas (the
sliders or a right-drag) and the current shape's reference sketch appears as the canvas's base
layer, to be modified and generated again (refinement); paint an editing mask and sketch inside
it, Generate (local edit); the mouse wheel scales the shape globally.

Strokes are never lost silently: a canvas with strokes the shape has not seen yet is kept as a
*draft* of its view when the user rotates away, and comes back when the user returns to that view
(View > Kept drafts lists them). Clear, load and every stroke are undoable (Ctrl+Z).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from model.cameras import UI_ELEVATION_RANGE, View, project

from .canvas import SketchCanvas
from .engine import Engine, Reply, ShapeState, shape_state
from .sessions import SessionFactory, SessionOptions, make_factory
from .shadows import ShadowLibrary
from .sketch import Drafts, Sketch, SketchHistory, Stroke, Tool, load_sketch_image, view_key

log = logging.getLogger(__name__)

CATEGORIES = ("chair", "airplane")
START_VIEW = View(30.0, 15.0)
WHEEL_FACTOR = 1.1
"""Scale change per wheel notch."""
SCALE_RANGE = (0.3, 3.0)
WHEEL_DEBOUNCE_MS = 200
DRAG_DEG_PER_PX = (0.5, 0.3)
"""Right-drag: degrees of azimuth and elevation per logical pixel."""
EXPORT_FILTER = "Wavefront OBJ (*.obj);;Stanford PLY (*.ply);;STL (*.stl);;glTF binary (*.glb)"
IMAGE_FILTER = "Sketch images (*.png *.jpg *.jpeg *.bmp);;All files (*)"


def _article(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


class MainWindow(QtWidgets.QMainWindow):
    """The GA-Sketching window.

    ``session_factory(category) -> Session`` makes the engine session (default: from
    ``options``, see ``app.sessions``); ``sync=True`` runs engine calls on the calling thread
    (tests); ``dialogs=False`` reports errors in the status bar and on the canvas only, without
    message boxes; ``shadows_root`` overrides ``assets/shadows``."""

    def __init__(self, category: str = "chair", session_factory: SessionFactory | None = None,
                 options: SessionOptions | None = None, sync: bool | None = None,
                 shadows_root: str | Path | None = None, dialogs: bool = True):
        super().__init__()
        if category not in CATEGORIES:
            raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")
        self.setWindowTitle("GA-Sketching")
        self.resize(1280, 760)
        self.category = category
        self.factory = session_factory or make_factory(options or SessionOptions())
        self.dialogs = dialogs
        self.shadows = ShadowLibrary(shadows_root) if shadows_root else ShadowLibrary()
        self.engine = Engine(self, sync=sync)
        self.engine.replied.connect(self._on_reply)
        self.engine.dropped_reply.connect(self._on_dropped)
        self.engine.busyChanged.connect(self._on_busy)

        self.view = START_VIEW
        self.key = view_key(*self.view.as_tuple())
        self.history = SketchHistory()
        self.drafts = Drafts()
        self.shape: ShapeState | None = None
        self.engine_state = "loading"
        self.engine_error = ""
        self.last_message = ""
        self.last_error = ""
        self._rotated_since_first = False
        self._ref_wanted: tuple[int, int] | None = None
        self._wheel_total: float | None = None
        self._error_box: QtWidgets.QMessageBox | None = None
        self._wheel_timer = QtCore.QTimer(self, singleShot=True, interval=WHEEL_DEBOUNCE_MS)
        self._wheel_timer.timeout.connect(self._send_scale)

        self._build_ui()
        self._apply_view(initial=True)
        self._refresh_all()
        self._load_session(category)

    # ================================================================= UI construction ======

    def _action(self, text: str, shortcut, tip: str, slot=None, checkable=False, checked=False,
                icon: QtWidgets.QStyle.StandardPixmap | None = None) -> QtGui.QAction:
        a = QtGui.QAction(text, self)
        keys = [shortcut] if isinstance(shortcut, str) else list(shortcut or [])
        if keys:
            a.setShortcuts([QtGui.QKeySequence(k) for k in keys])
            a.setShortcutContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        names = ", ".join(QtGui.QKeySequence(k).toString(QtGui.QKeySequence.SequenceFormat.NativeText) for k in keys)
        a.setToolTip(f"{tip} ({names})" if names else tip)
        a.setStatusTip(tip)
        if icon is not None:
            a.setIcon(self.style().standardIcon(icon))
        if checkable:
            a.setCheckable(True)
            a.setChecked(checked)
            if slot:
                a.toggled.connect(slot)
        elif slot:
            a.triggered.connect(lambda _=False, f=slot: f())
        self.addAction(a)
        return a

    def _slider(self, lo: int, hi: int, value: int, tip: str, slot) -> QtWidgets.QSlider:
        s = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        s.setRange(lo, hi)
        s.setValue(value)
        s.setToolTip(tip)
        s.setFocusPolicy(QtCore.Qt.FocusPolicy.ClickFocus)
        s.valueChanged.connect(slot)
        return s

    def _build_ui(self) -> None:
        S = QtWidgets.QStyle.StandardPixmap
        self.canvas = SketchCanvas()
        self.canvas.strokeFinished.connect(self._on_stroke)
        self.canvas.viewDragged.connect(self._on_view_drag)
        self.canvas.wheelSteps.connect(self._on_wheel)
        self.canvas.lockedDragAttempt.connect(lambda: self.notify("The view is locked: press K to unlock it."))

        # -- actions ------------------------------------------------------------------------
        self.tool_group = QtGui.QActionGroup(self)
        self.tool_actions: dict[Tool, QtGui.QAction] = {}
        for tool, text, key, tip in (
            (Tool.PEN, "Pen", "P", "Free-form pen: draw curves"),
            (Tool.LINE, "Line", "L", "Straight line: press, drag, release"),
            (Tool.ERASER, "Eraser", "E", "Eraser: erase strokes and the reference sketch"),
            (Tool.MASK, "Mask", "M", "Editing mask: paint the region to edit, then sketch inside it and "
             "Generate (Shift-drag removes from the mask)"),
        ):
            a = self._action(text, key, tip, checkable=True, checked=tool is Tool.PEN)
            a.toggled.connect(lambda on, t=tool: on and self.set_tool(t))
            self.tool_group.addAction(a)
            self.tool_actions[tool] = a
        self.act_clear = self._action("Clear", "C", "Clear the sketch (undoable)", self.clear_canvas,
                                      icon=S.SP_DialogResetButton)
        self.act_clear_mask = self._action("Clear mask", "Shift+C", "Clear the editing mask", self.clear_mask)
        self.act_lock = self._action("Lock view", "K", "Lock / unlock the canvas view", self._on_lock,
                                     checkable=True)
        self.act_generate = self._action("\u2605 Generate", ["G", "Ctrl+Return", "Ctrl+Enter"],
                                         "Generate the 3D shape from the sketch (with a mask: edit that region)",
                                         self.generate)
        self.act_undo = self._action("Undo stroke", ["Ctrl+Z"], "Undo the last canvas edit", self.undo_stroke,
                                     icon=S.SP_ArrowBack)
        self.act_redo = self._action("Redo stroke", ["Ctrl+Shift+Z", "Ctrl+Y"], "Redo a canvas edit",
                                     self.redo_stroke, icon=S.SP_ArrowForward)
        self.act_undo_shape = self._action("Undo shape", "Ctrl+Alt+Z", "Go back to the previous shape",
                                           self.undo_shape)
        self.act_redo_shape = self._action("Redo shape", "Ctrl+Alt+Shift+Z", "Redo an undone shape step",
                                           self.redo_shape)
        self.act_load = self._action("Load sketch\u2026", "Ctrl+O", "Load a sketch image (PNG/JPG) onto the canvas",
                                     self.load_sketch_dialog, icon=S.SP_DialogOpenButton)
        self.act_export = self._action("Export\u2026", ["Ctrl+E", "Ctrl+S"], "Export the shape (OBJ, PLY, STL, GLB)",
                                       self.export_dialog, icon=S.SP_DialogSaveButton)
        self.act_new = self._action("New session", "Ctrl+N", "Start over with an empty canvas and no shape",
                                    self.new_session, icon=S.SP_FileIcon)
        self.act_shadow = self._action("Shadow", "S", "Show the shadow backdrop (ShadowDraw) for this view",
                                       self._refresh_canvas_state, checkable=True, checked=True)
        self.act_cue = self._action("Points", "D", "Show colorful points sampled from the shape over the canvas",
                                    self._refresh_canvas_state, checkable=True, checked=True)
        self.act_follow = self._action("Viewer follows", "F", "The 3D viewer follows the canvas view",
                                       self._on_follow, checkable=True, checked=True)
        self.act_reference = self._action("Refresh reference", "R",
                                          "Render the reference sketch of the current shape at this view "
                                          "(your strokes stay on top)", self.refresh_reference)
        self.act_hints = self._action("Hints", "F1", "Show hints on the canvas", self._refresh_canvas_state,
                                      checkable=True, checked=True)
        self.act_viewer_home = self._action("Viewer to canvas view", "Home",
                                            "Put the 3D viewer's camera at the canvas view",
                                            lambda: self.viewer.set_view(self.view))
        self.act_az_left = self._action("Azimuth -15\u00b0", "Left", "Rotate the canvas view left",
                                        lambda: self.rotate_by(-15, 0))
        self.act_az_right = self._action("Azimuth +15\u00b0", "Right", "Rotate the canvas view right",
                                         lambda: self.rotate_by(15, 0))
        self.act_el_up = self._action("Elevation +15\u00b0", "Up", "Look from higher up", lambda: self.rotate_by(0, 15))
        self.act_el_down = self._action("Elevation -15\u00b0", "Down", "Look from lower down",
                                        lambda: self.rotate_by(0, -15))
        self.act_pen_smaller = self._action("Pen smaller", "[", "Thinner pen", lambda: self._bump(self.pen_slider, -1))
        self.act_pen_bigger = self._action("Pen bigger", "]", "Thicker pen", lambda: self._bump(self.pen_slider, 1))
        self.act_brush_smaller = self._action("Brush smaller", "Shift+[", "Smaller eraser / mask brush",
                                              lambda: self._bump(self.brush_slider, -4))
        self.act_brush_bigger = self._action("Brush bigger", "Shift+]", "Bigger eraser / mask brush",
                                             lambda: self._bump(self.brush_slider, 4))
        self.act_scale_up = self._action("Scale up", ["+", "="], "Scale the shape up (like the wheel)",
                                         lambda: self._on_wheel(1))
        self.act_scale_down = self._action("Scale down", "-", "Scale the shape down (like the wheel)",
                                           lambda: self._on_wheel(-1))
        self.act_shortcuts = self._action("Keyboard shortcuts", "Ctrl+/", "List every shortcut", self.show_shortcuts)
        self.act_quit = self._action("Quit", "Ctrl+Q", "Quit", self.close)

        # -- toolbar (short labels; the menus carry the full names) ---------------------------
        for a, short in ((self.act_undo, "Undo"), (self.act_redo, "Redo"), (self.act_undo_shape, "Shape \u21b6"),
                         (self.act_redo_shape, "Shape \u21b7"), (self.act_load, "Load"), (self.act_export, "Export"),
                         (self.act_new, "New"), (self.act_lock, "Lock")):
            a.setIconText(short)
        tb = self.addToolBar("Tools")
        tb.setObjectName("tools")
        tb.setMovable(False)
        tb.setToolButtonStyle(QtCore.Qt.ToolButtonStyle.ToolButtonTextOnly)
        self.category_box = QtWidgets.QComboBox()
        self.category_box.addItems(CATEGORIES)
        self.category_box.setCurrentText(self.category)
        self.category_box.setToolTip("Shape category: switching starts a fresh session (Ctrl+1 chair, Ctrl+2 airplane)")
        self.category_box.setFocusPolicy(QtCore.Qt.FocusPolicy.ClickFocus)
        self.category_box.currentTextChanged.connect(self._on_category_box)
        for i, cat in enumerate(CATEGORIES):
            self._action(f"Category {cat}", f"Ctrl+{i + 1}", f"Switch to {cat}s",
                         lambda c=cat: self.category_box.setCurrentText(c))
        tb.addWidget(self.category_box)
        tb.addSeparator()
        for a in self.tool_actions.values():
            tb.addAction(a)
        tb.addSeparator()
        for a in (self.act_clear, self.act_lock):
            tb.addAction(a)
        tb.addAction(self.act_generate)
        gen_button = tb.widgetForAction(self.act_generate)
        gen_button.setObjectName("generate")
        gen_button.setStyleSheet("QToolButton#generate { font-weight: bold; padding: 2px 10px; }")
        tb.addSeparator()
        for a in (self.act_undo, self.act_redo, self.act_undo_shape, self.act_redo_shape):
            tb.addAction(a)
        tb.addSeparator()
        for a in (self.act_shadow, self.act_cue):
            tb.addAction(a)
        tb.addSeparator()
        for a in (self.act_load, self.act_export, self.act_new):
            tb.addAction(a)

        # -- menus --------------------------------------------------------------------------
        mb = self.menuBar()
        m = mb.addMenu("&File")
        for a in (self.act_new, self.act_load, self.act_export, None, self.act_quit):
            m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&Edit")
        for a in (self.act_undo, self.act_redo, None, self.act_undo_shape, self.act_redo_shape, None,
                  self.act_clear, self.act_clear_mask, None, self.act_scale_up, self.act_scale_down):
            m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&Tools")
        for a in list(self.tool_actions.values()) + [None, self.act_pen_smaller, self.act_pen_bigger,
                                                    self.act_brush_smaller, self.act_brush_bigger, None,
                                                    self.act_generate]:
            m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&View")
        for a in (self.act_az_left, self.act_az_right, self.act_el_up, self.act_el_down, self.act_lock, None,
                  self.act_reference, self.act_shadow, self.act_cue, self.act_hints, None, self.act_follow,
                  self.act_viewer_home):
            m.addSeparator() if a is None else m.addAction(a)
        self.drafts_menu = m.addMenu("Kept drafts")
        self.drafts_menu.setToolTipsVisible(True)
        self.drafts_menu.aboutToShow.connect(self._fill_drafts_menu)
        m = mb.addMenu("&Help")
        m.addAction(self.act_shortcuts)

        # -- sliders ------------------------------------------------------------------------
        self.pen_slider = self._slider(1, 12, 3, "Pen size in canvas pixels ([ and ])", self._on_pen_size)
        self.brush_slider = self._slider(4, 120, 28, "Eraser and mask brush size in canvas pixels (Shift+[ and Shift+])",
                                         self._on_brush_size)
        self.az_slider = self._slider(0, 359, int(self.view.azimuth),
                                      "Azimuth of the canvas view, full circle (Left/Right arrows, right-drag)",
                                      self._on_view_sliders)
        lo, hi = (int(v) for v in UI_ELEVATION_RANGE)
        self.el_slider = self._slider(lo, hi, int(self.view.elevation),
                                      "Elevation of the canvas view, -15\u00b0 to 45\u00b0 (Up/Down arrows, right-drag)",
                                      self._on_view_sliders)
        self._slider_labels: dict[QtWidgets.QSlider, QtWidgets.QLabel] = {}
        grid = QtWidgets.QGridLayout()
        grid.setContentsMargins(6, 2, 6, 2)
        grid.setHorizontalSpacing(8)
        for i, (name, s, unit) in enumerate((("Pen", self.pen_slider, "px"), ("Eraser/Mask", self.brush_slider, "px"),
                                              ("Azimuth", self.az_slider, "\u00b0"),
                                              ("Elevation", self.el_slider, "\u00b0"))):
            r, c = divmod(i, 2)
            lab = QtWidgets.QLabel(name)
            lab.setToolTip(s.toolTip())
            val = QtWidgets.QLabel()
            val.setMinimumWidth(42)
            val.setToolTip(s.toolTip())
            val.setProperty("unit", unit)
            self._slider_labels[s] = val
            grid.addWidget(lab, r, 3 * c)
            grid.addWidget(s, r, 3 * c + 1)
            grid.addWidget(val, r, 3 * c + 2)
        self.check_shadow = QtWidgets.QCheckBox("Shadow")
        self.check_shadow.setToolTip(self.act_shadow.toolTip())
        self.check_shadow.setChecked(True)
        self.check_shadow.toggled.connect(self.act_shadow.setChecked)
        self.act_shadow.toggled.connect(self.check_shadow.setChecked)
        self.check_cue = QtWidgets.QCheckBox("Points")
        self.check_cue.setToolTip(self.act_cue.toolTip())
        self.check_cue.setChecked(True)
        self.check_cue.toggled.connect(self.act_cue.setChecked)
        self.act_cue.toggled.connect(self.check_cue.setChecked)
        grid.addWidget(self.check_shadow, 0, 6)
        grid.addWidget(self.check_cue, 1, 6)
        for s in self._slider_labels:
            self._update_slider_label(s)

        left = QtWidgets.QWidget()
        lv = QtWidgets.QVBoxLayout(left)
        lv.setContentsMargins(0, 0, 0, 0)
        lv.setSpacing(2)
        lv.addLayout(grid)
        lv.addWidget(self.canvas, 1)

        from .viewer import MeshViewer

        self.viewer = MeshViewer()
        self.splitter = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.splitter.setObjectName("splitter")
        self.splitter.addWidget(left)
        self.splitter.addWidget(self.viewer)
        self.splitter.setChildrenCollapsible(False)
        self.splitter.setStretchFactor(0, 1)
        self.splitter.setStretchFactor(1, 1)
        self.setCentralWidget(self.splitter)

        # -- status bar ---------------------------------------------------------------------
        sb = self.statusBar()
        self.engine_label = QtWidgets.QLabel()
        self.engine_label.setObjectName("engine")
        self.engine_label.setWordWrap(False)
        self.info_label = QtWidgets.QLabel()
        self.info_label.setToolTip("Views generated so far, the shape's scale and the last step's time")
        self.drafts_label = QtWidgets.QLabel()
        self.drafts_label.setToolTip("Views whose strokes are not generated yet (View > Kept drafts)")
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 0)
        self.progress.setMaximumWidth(120)
        self.progress.setMaximumHeight(14)
        self.progress.setToolTip("The engine is working")
        self.progress.setVisible(False)
        sb.addPermanentWidget(self.engine_label)
        sb.addPermanentWidget(self.drafts_label)
        sb.addPermanentWidget(self.info_label)
        sb.addPermanentWidget(self.progress)
        self.canvas.setFocus()

    # ================================================================= engine plumbing ======

    def _load_session(self, category: str) -> None:
        self.engine_state = "loading"
        self.engine_error = ""
        factory = self.factory

        def load(holder, cat=category):
            holder.session = None
            holder.session = factory(cat)
            holder.category = cat
            return cat

        self.engine.submit("load", load, channel="load")
        self._refresh_all()

    def _on_reply(self, r: Reply) -> None:
        handler = getattr(self, f"_reply_{r.kind}", None)
        if handler is None:  # pragma: no cover - a programming error
            log.error("no handler for reply %s", r.kind)
            return
        handler(r)
        self._refresh_all()

    def _on_dropped(self, r: Reply) -> None:
        if r.kind == "reference":
            self._pump_reference()
        self._refresh_all()

    def _on_busy(self, busy: bool) -> None:
        self.progress.setVisible(busy)
        self._refresh_actions()

    @property
    def ready(self) -> bool:
        return self.engine_state == "ready"

    @property
    def has_shape(self) -> bool:
        return self.shape is not None and self.shape.n_views > 0

    def _reply_load(self, r: Reply) -> None:
        if r.error:
            self.engine_state = "unavailable"
            self.engine_error = r.error
            self.notify(f"Generation is unavailable: {r.error}", timeout=0, toast=False)
            log.warning("engine unavailable: %s", r.error)
        else:
            self.engine_state = "ready"
            self.notify(f"Ready: draw {_article(self.category)} and press Generate (G).", toast=False)

    # ================================================================= canvas editing =======

    def set_tool(self, tool: Tool) -> None:
        self.canvas.tool = tool
        if not self.tool_actions[tool if tool is not Tool.UNMASK else Tool.MASK].isChecked():
            self.tool_actions[tool].setChecked(True)
        self.canvas.update()

    def _set_sketch(self, state: Sketch, clean: bool = False) -> None:
        self.history.push(state)
        if clean:
            self.history.mark_clean()
        self._refresh_all()

    def _on_stroke(self, stroke: Stroke) -> None:
        self._set_sketch(self.history.current.add(stroke))

    def clear_canvas(self) -> None:
        cur = self.history.current
        if cur.base is None and not cur.ink:
            return
        self._set_sketch(cur.cleared())
        self.notify("Canvas cleared (Ctrl+Z brings it back).")

    def clear_mask(self) -> None:
        if self.history.current.mask:
            self._set_sketch(self.history.current.mask_cleared())

    def undo_stroke(self) -> None:
        if self.history.can_undo:
            self.history.undo()
            self._refresh_all()

    def redo_stroke(self) -> None:
        if self.history.can_redo:
            self.history.redo()
            self._refresh_all()

    def load_sketch_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Load a sketch image", "", IMAGE_FILTER)
        if path:
            self.load_sketch(path)

    def load_sketch(self, path: str | Path) -> bool:
        """Put a sketch image on the canvas (replacing its ink; undoable). A file that is not a
        readable sketch leaves the canvas unchanged and says why."""
        try:
            img = load_sketch_image(path)
        except ValueError as e:
            self.report_error(f"Could not load the sketch: {e}")
            return False
        self._set_sketch(self.history.current.with_base(img, "image", keep_ink=False))
        self.notify(f"Loaded {Path(path).name}. Press Generate (G) to build the shape.")
        return True

    # ================================================================= views ================

    def _on_view_sliders(self, _v=None) -> None:
        self._update_slider_label(self.sender()) if isinstance(self.sender(), QtWidgets.QSlider) else None
        self.set_view(self.az_slider.value(), self.el_slider.value())

    def _on_view_drag(self, dx: float, dy: float) -> None:
        az, el = self._drag_acc
        az -= dx * DRAG_DEG_PER_PX[0]
        el += dy * DRAG_DEG_PER_PX[1]
        el = min(max(el, UI_ELEVATION_RANGE[0]), UI_ELEVATION_RANGE[1])
        self._drag_acc = (az % 360.0, el)
        self.set_view(az, el)

    def rotate_by(self, daz: float, delev: float) -> None:
        self.set_view(self.view.azimuth + daz, self.view.elevation + delev)

    def set_view(self, azimuth: float, elevation: float) -> bool:
        """Move the canvas to view ``(azimuth, elevation)`` (whole degrees; elevation clamped to
        the UI range). Returns False when the view is locked."""
        if self.act_lock.isChecked():
            self.notify("The view is locked: press K to unlock it.")
            return False
        el = min(max(float(elevation), UI_ELEVATION_RANGE[0]), UI_ELEVATION_RANGE[1])
        key = view_key(azimuth, el)
        if not self.canvas.drawing and key == self.key:
            return True
        if self.canvas.drawing:
            return False
        if self.history.dirty:
            self.drafts.keep(self.key, self.history)
            self.notify(f"Your strokes at {self._view_text(self.key)} are kept: come back to that view to "
                        "continue them (View > Kept drafts).")
        self.key = key
        self.view = View(float(key[0]), float(key[1]))
        restored = self.drafts.take(key)
        if restored is not None:
            self.history = restored
            self.notify(f"Restored your strokes at {self._view_text(key)}.")
        else:
            self.history = SketchHistory()
            if self.has_shape:
                self._request_reference()
        if self.has_shape:
            self._rotated_since_first = True
        self._apply_view()
        self._refresh_all()
        return True

    @staticmethod
    def _view_text(key) -> str:
        return f"az {key[0]}\u00b0, el {key[1]:+d}\u00b0"

    def _apply_view(self, initial: bool = False) -> None:
        for s, v in ((self.az_slider, self.key[0]), (self.el_slider, self.key[1])):
            if s.value() != v:
                s.blockSignals(True)
                s.setValue(v)
                s.blockSignals(False)
            self._update_slider_label(s)
        acc = getattr(self, "_drag_acc", None)
        if acc is None or view_key(*acc) != self.key:  # keep the fraction of a degree while dragging
            self._drag_acc = (float(self.view.azimuth), float(self.view.elevation))
        self.canvas.set_shadow(self.shadows.image(self.category, self.view))
        self._update_cue()
        if self.act_follow.isChecked() or initial:
            self.viewer.set_view(self.view)

    def _on_follow(self, on: bool) -> None:
        if on:
            self.viewer.set_view(self.view)

    def _on_lock(self, locked: bool) -> None:
        self.canvas.view_locked = locked
        for s in (self.az_slider, self.el_slider):
            s.setEnabled(not locked)
        for a in (self.act_az_left, self.act_az_right, self.act_el_up, self.act_el_down):
            a.setEnabled(not locked)
        self.notify("View locked." if locked else "View unlocked.", toast=False)
        self.canvas.update()

    def _fill_drafts_menu(self) -> None:
        self.drafts_menu.clear()
        keys = self.drafts.keys()
        if not keys:
            a = self.drafts_menu.addAction("(none)")
            a.setEnabled(False)
        for k in keys:
            a = self.drafts_menu.addAction(self._view_text(k))
            a.setToolTip("Go to this view and continue its strokes")
            a.triggered.connect(lambda _=False, k=k: self.set_view(*k))

    # ================================================================= reference sketches ===

    def refresh_reference(self) -> None:
        if not self.has_shape:
            self.notify("There is no shape yet: draw and press Generate (G) first.")
            return
        self._request_reference()

    def _request_reference(self) -> None:
        self._ref_wanted = self.key
        self._pump_reference()

    def _pump_reference(self) -> None:
        """Keep at most one reference request in flight; the latest wanted view wins."""
        if self._ref_wanted is None or self.engine.busy_on("reference") or not self.ready:
            return
        key, self._ref_wanted = self._ref_wanted, None
        view = View(float(key[0]), float(key[1]))
        self.engine.submit("reference", lambda h, v=view: (key, h.session.reference_sketch(v)),
                           channel="reference")

    def _reply_reference(self, r: Reply) -> None:
        if r.error:
            self.notify(f"No reference sketch: {r.error}", toast=False)
        else:
            key, ref = r.value
            if key == self.key:
                self._put_reference(ref.sketch)
        self._pump_reference()

    def _put_reference(self, sketch: np.ndarray, factor: float = 1.0) -> None:
        """Make the reference sketch the base layer of the current canvas; the user's strokes
        stay on top (scaled by ``factor`` about the centre after a global scaling)."""
        h = self.history
        was_clean = not h.dirty
        cur = h.current.scaled(factor) if factor != 1.0 else h.current
        new = cur.with_base(np.asarray(sketch, np.float32), "reference")
        h.replace_or_push(new)
        if was_clean:
            h.mark_clean()

    # ================================================================= shape steps ==========

    def generate(self) -> bool:
        """Generate (first view), refine (later views) or, with a mask, edit the shape from the
        current canvas. Returns whether a request was sent."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        if self.engine.busy_on("shape"):
            self.notify("Still working on the last step\u2026")
            return False
        state = self.history.current
        if not state.has_ink:
            self.notify(f"The canvas is empty: draw {_article(self.category)} as seen from this angle first, "
                        "then press Generate (G).")
            return False
        mask = None
        if state.has_mask:
            if self.has_shape:
                mask = np.array(state.mask_raster(), bool)
            else:
                self.notify("The mask is ignored: there is no shape to edit yet.", toast=False)
        sketch = np.array(state.raster(), np.float32)
        view, hist = self.view, self.history

        def job(holder):
            s = holder.session
            return shape_state(s, s.generate(sketch, view, mask))

        self._pending_generate = (hist, state, mask is not None)
        self.statusBar().showMessage("Editing\u2026" if mask is not None else "Generating\u2026")
        self.engine.submit("generate", job, channel="shape")
        self._refresh_all()
        return True

    def _reply_generate(self, r: Reply) -> None:
        hist, state, edited = getattr(self, "_pending_generate", (None, None, False))
        if r.error:
            self.report_error(f"Generation failed: {r.error}")
            return
        first = not self.has_shape
        if hist is not None:
            hist.mark_clean(state)
            if edited and hist.current is state:
                hist.push(state.mask_cleared())
                hist.mark_clean()
        self.drafts.discard_clean()
        self._set_shape(r.value)
        st = r.value
        if st.n_faces == 0:
            self.notify("The model returned an empty shape: try a clearer or larger sketch.")
        else:
            verb = "Edited" if edited else ("Generated" if first else "Refined")
            self.notify(f"{verb} in {st.seconds:.2f} s from {st.n_views} view{'s' if st.n_views != 1 else ''}. "
                        + ("Rotate the view to refine it from another angle." if first else ""), toast=False)
        if first and st.n_views > 0:
            self.act_shadow.setChecked(False)
        if hist is not self.history and not self.history.dirty and self.has_shape:
            self._request_reference()

    def _set_shape(self, st: ShapeState) -> None:
        prev = self.shape
        self.shape = st
        self.viewer.set_mesh(st.mesh if st.n_views > 0 else None,
                             "" if st.n_views == 0 or st.n_faces else "The shape is empty", normals=st.normals)
        if prev is None or prev.n_views == 0:
            self.viewer.set_view(self.view)
        if st.n_views == 0:
            self.act_shadow.setChecked(True)
            self._rotated_since_first = False
        self._update_cue()

    def undo_shape(self) -> None:
        self._shape_history_step("undo")

    def redo_shape(self) -> None:
        self._shape_history_step("redo")

    def _shape_history_step(self, which: str) -> None:
        if not self.ready or self.shape is None:
            return
        if not (self.shape.can_undo if which == "undo" else self.shape.can_redo):
            self.notify(f"Nothing to {which} in the shape history.")
            return

        def job(holder):
            s = holder.session
            return shape_state(s, getattr(s, which)())

        self.engine.submit(which, job, channel="shape")

    def _reply_undo(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not {r.kind}: {r.error}")
            return
        self._set_shape(r.value)
        self.notify(f"Shape {r.kind} done: {r.value.n_views} view{'s' if r.value.n_views != 1 else ''}.", toast=False)
        if self.has_shape and not self.history.dirty:
            self._request_reference()

    _reply_redo = _reply_undo

    # -- global scaling (mouse wheel) ----------------------------------------------------------

    def _on_wheel(self, steps: float) -> None:
        if not self.ready or not self.has_shape:
            self.notify("Generate a shape first; the mouse wheel then scales it.")
            return
        base = self._wheel_total if self._wheel_total is not None else self.shape.scale
        total = float(np.clip(base * WHEEL_FACTOR ** steps, *SCALE_RANGE))
        self._wheel_total = total
        self.canvas.preview_zoom = total / max(self.shape.scale, 1e-6)
        self.canvas.update()
        self._wheel_timer.start()
        if self.engine.sync:
            self._wheel_timer.stop()
            self._send_scale()

    def set_scale(self, total: float) -> None:
        """Scale the shape to ``total`` (relative to its generated size), like the wheel."""
        if not self.has_shape:
            self.notify("Generate a shape first; the mouse wheel then scales it.")
            return
        self._wheel_total = float(total)
        self._send_scale()

    def _send_scale(self) -> None:
        if self._wheel_total is None or self.shape is None:
            return
        if self.engine.busy_on("shape"):
            self._wheel_timer.start()  # try again when the running step is done
            return
        total, self._wheel_total = self._wheel_total, None
        factor = total / max(self.shape.scale, 1e-6)
        state = self.history.current
        # the canvas zoomed like the shape: applied with the scaling (paper Sec. 3.3)
        zoomed = np.array(state.zoomed_raster(factor), np.float32)
        sketch, view = (zoomed, self.view) if zoomed.any() else (None, None)
        key, ref_view = self.key, self.view

        def job(holder):
            s = holder.session
            st = shape_state(s, s.set_scale(total, sketch=sketch, view=view))
            ref = s.reference_sketch(ref_view) if st.n_views > 0 else None
            return st, ref, key, factor

        self._pending_scale = (self.history, state)
        self.engine.submit("scale", job, channel="shape")

    def _reply_scale(self, r: Reply) -> None:
        if self._wheel_total is None:
            self.canvas.preview_zoom = 1.0
        if r.error:
            self.canvas.preview_zoom = 1.0
            self.report_error(f"Scaling failed: {r.error}")
            return
        st, ref, key, factor = r.value
        self._set_shape(st)
        hist, sent = getattr(self, "_pending_scale", (None, None))
        if ref is not None and key == self.key and hist is self.history:
            cur = hist.current
            # the sketch went into the shape with the scaling: the canvas becomes the fresh
            # reference sketch (strokes drawn since the request stay, scaled, on top)
            keep = () if cur is sent else tuple(s.scaled(factor) for s in cur.ink[len(sent.ink):])
            new = Sketch(base=np.asarray(ref.sketch, np.float32), base_kind="reference", ink=keep,
                         mask=tuple(m.scaled(factor) for m in cur.mask))
            hist.push(new)
            if not keep:
                hist.mark_clean()
        if self._wheel_total is not None:
            self.canvas.preview_zoom = self._wheel_total / max(st.scale, 1e-6)
        self.notify(f"Scale {st.scale:.2f}.", toast=False)

    # -- export --------------------------------------------------------------------------------

    def export_dialog(self) -> None:
        if not self.has_shape:
            self.notify("There is no shape to export yet.")
            return
        path, filt = QtWidgets.QFileDialog.getSaveFileName(self, "Export the shape", f"{self.category}.obj",
                                                           EXPORT_FILTER)
        if path:
            if not Path(path).suffix:
                path += "." + filt.split("*.")[1].split(")")[0] if "*." in filt else ".obj"
            self.export_to(path)

    def export_to(self, path: str | Path) -> bool:
        if not self.ready or not self.has_shape:
            self.notify("There is no shape to export yet.")
            return False
        p = Path(path)
        self.engine.submit("export", lambda h: h.session.export(p), channel="export")
        return True

    def _reply_export(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not export: {r.error}")
        else:
            self.notify(f"Saved {r.value}.", toast=False)

    # -- sessions and categories ---------------------------------------------------------------

    @property
    def unsaved_work(self) -> bool:
        return self.has_shape or self.history.dirty or len(self.drafts) > 0

    def ask(self, question: str) -> bool:
        """Ask the user to confirm (tests replace this)."""
        b = QtWidgets.QMessageBox.question(self, "GA-Sketching", question,
                                           QtWidgets.QMessageBox.StandardButton.Yes
                                           | QtWidgets.QMessageBox.StandardButton.Cancel)
        return b == QtWidgets.QMessageBox.StandardButton.Yes

    def _reset_local(self) -> None:
        self._wheel_timer.stop()
        self._wheel_total = None
        self._ref_wanted = None
        self.canvas.preview_zoom = 1.0
        self.drafts.clear()
        self.history = SketchHistory()
        self.shape = None
        self._rotated_since_first = False
        self.viewer.set_mesh(None)
        self.act_shadow.setChecked(True)
        self._apply_view()

    def new_session(self, confirm: bool = True) -> bool:
        if confirm and self.unsaved_work and not self.ask("Start a new session? The shape and the sketches "
                                                          "that are not exported will be lost."):
            return False
        self.engine.invalidate()
        self._reset_local()
        if self.engine_state == "ready":
            self.engine.submit("reset", lambda h: h.session.reset(), channel="shape")
        else:
            self._load_session(self.category)
        self.notify("New session.", toast=False)
        self._refresh_all()
        return True

    def _reply_reset(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not reset the session: {r.error}")

    def _on_category_box(self, cat: str) -> None:
        if cat == self.category:
            return
        if not self.switch_category(cat):
            self.category_box.blockSignals(True)
            self.category_box.setCurrentText(self.category)
            self.category_box.blockSignals(False)

    def switch_category(self, cat: str, confirm: bool = True) -> bool:
        """Start a fresh session for ``cat`` (asks first when there is unsaved work)."""
        if cat not in CATEGORIES:
            raise ValueError(f"unknown category {cat!r}")
        if cat == self.category:
            return True
        if confirm and self.unsaved_work and not self.ask(f"Switch to {cat}s? This starts a fresh session; "
                                                          "the current shape and sketches will be lost."):
            return False
        self.engine.invalidate()
        self.category = cat
        if self.category_box.currentText() != cat:
            self.category_box.blockSignals(True)
            self.category_box.setCurrentText(cat)
            self.category_box.blockSignals(False)
        self._reset_local()
        self._load_session(cat)
        return True

    # ================================================================= feedback =============

    def notify(self, text: str, timeout: int = 6000, toast: bool = True) -> None:
        """A message for the user: in the status bar and, briefly, on the canvas."""
        self.last_message = text
        self.statusBar().showMessage(text, timeout)
        if toast:
            self.canvas.show_toast(text)
        log.info("%s", text)

    def report_error(self, text: str) -> None:
        """An error: status bar, canvas, and a (non-blocking) message box."""
        self.last_error = text
        self.notify(text, timeout=12000)
        if self.dialogs:
            if self._error_box is not None:
                self._error_box.close()
            box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Warning, "GA-Sketching", text,
                                        QtWidgets.QMessageBox.StandardButton.Ok, self)
            box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
            box.open()
            self._error_box = box

    def _unavailable_text(self) -> str:
        if self.engine_state == "loading":
            return f"Loading the {self.category} model\u2026 drawing works meanwhile."
        return (f"Generation is unavailable: {self.engine_error} Drawing still works. Start the app with "
                "--weights PATH (a trained bundle) or --random-weights (development).")

    def show_shortcuts(self) -> None:
        rows = []
        for a in self.actions():
            ks = a.shortcuts()
            if ks:
                keys = ", ".join(k.toString(QtGui.QKeySequence.SequenceFormat.NativeText) for k in ks)
                rows.append(f"<tr><td><b>{keys}</b></td><td>{a.statusTip() or a.text()}</td></tr>")
        text = "<table cellspacing=4>" + "".join(rows) + "</table>"
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "Keyboard shortcuts", text,
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setTextFormat(QtCore.Qt.TextFormat.RichText)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()

    # ================================================================= refresh ==============

    def _on_pen_size(self, v: int) -> None:
        self.canvas.pen_px = float(v)
        self._update_slider_label(self.pen_slider)

    def _on_brush_size(self, v: int) -> None:
        self.canvas.brush_px = float(v)
        self._update_slider_label(self.brush_slider)
        self.canvas.update()

    @staticmethod
    def _bump(slider: QtWidgets.QSlider, d: int) -> None:
        slider.setValue(slider.value() + d)

    def _update_slider_label(self, s) -> None:
        lab = self._slider_labels.get(s)
        if lab is not None:
            lab.setText(f"{s.value()}{lab.property('unit')}")

    def _update_cue(self) -> None:
        st = self.shape
        if st is None or st.n_views == 0 or len(st.points) == 0:
            self.canvas.set_cue(None)
            return
        rows, cols, depth = project(st.points, self.view)
        self.canvas.set_cue(rows, cols, depth, st.colors)

    def _refresh_canvas_state(self, *_):
        c = self.canvas
        c.set_sketch(self.history.current)
        c.show_shadow = self.act_shadow.isChecked()
        c.show_cue = self.act_cue.isChecked()
        c.view_label = self._view_text(self.key) + ("  \U0001f512" if self.act_lock.isChecked() else "")
        hint = ""
        if self.act_hints.isChecked():
            cur = self.history.current
            if not self.has_shape and cur.is_blank:
                hint = f"Draw {_article(self.category)} as seen from this angle, then press Generate (G)."
            elif not self.has_shape and not self.engine.busy_on("shape") and cur.ink and len(cur.ink) >= 3:
                hint = "When the sketch is done, press Generate (G)."
            elif self.has_shape and not self._rotated_since_first:
                hint = ("Rotate the view (right-drag or the sliders) to refine the shape from another angle. "
                        "Mask (M) + sketch edits a part; the mouse wheel scales the shape.")
        c.hint = hint
        if self.engine_state == "unavailable":
            c.banner = "Generation is unavailable (see the status bar). You can still draw."
        elif self.engine_state == "loading":
            c.banner = f"Loading the {self.category} model\u2026"
        else:
            c.banner = ""
        c.update()

    def _refresh_actions(self) -> None:
        shape_busy = self.engine.busy_on("shape")
        self.act_generate.setEnabled(self.ready and not shape_busy)
        self.act_generate.setToolTip(
            "Generate the 3D shape from the sketch; with a mask, edit that region (G, Ctrl+Return)"
            if self.ready else self._unavailable_text())
        self.act_undo.setEnabled(self.history.can_undo)
        self.act_redo.setEnabled(self.history.can_redo)
        st = self.shape
        self.act_undo_shape.setEnabled(self.ready and st is not None and st.can_undo and not shape_busy)
        self.act_redo_shape.setEnabled(self.ready and st is not None and st.can_redo and not shape_busy)
        self.act_export.setEnabled(self.ready and self.has_shape)
        self.act_reference.setEnabled(self.ready and self.has_shape)

    def _refresh_status(self) -> None:
        if self.engine_state == "unavailable":
            self.engine_label.setText("\u26a0 Generation unavailable")
            self.engine_label.setStyleSheet("color: #a03000; font-weight: bold;")
            self.engine_label.setToolTip(self._unavailable_text())
        elif self.engine_state == "loading":
            self.engine_label.setText(f"Loading {self.category} model\u2026")
            self.engine_label.setStyleSheet("")
            self.engine_label.setToolTip("")
        else:
            self.engine_label.setText(self.category)
            self.engine_label.setStyleSheet("")
            self.engine_label.setToolTip(f"Category: {self.category}")
        st = self.shape
        if st is None or st.n_views == 0:
            self.info_label.setText("no shape yet")
        else:
            self.info_label.setText(f"{st.n_views} view{'s' if st.n_views != 1 else ''} \u00b7 scale {st.scale:.2f}"
                                    f" \u00b7 last step {st.kind} {st.seconds:.2f} s \u00b7 {st.n_faces} faces")
        n = len(self.drafts)
        self.drafts_label.setText(f"{n} kept draft{'s' if n != 1 else ''}" if n else "")
        self.drafts_label.setVisible(bool(n))

    def _refresh_all(self) -> None:
        self._refresh_canvas_state()
        self._refresh_actions()
        self._refresh_status()

    # ================================================================= lifetime =============

    def closeEvent(self, e: QtGui.QCloseEvent) -> None:
        self.engine.invalidate()
        self.engine.shutdown()
        self.viewer.close_viewer()
        super().closeEvent(e)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ga-sketching app", description="GA-Sketching desktop: model 3D shapes by "
                                "sketching them from several views.")
    p.add_argument("--category", choices=CATEGORIES, default="chair", help="shape category to start with")
    p.add_argument("--weights", metavar="PATH", help="a weights bundle to use for every category "
                   "(default: the bundled weights under assets/weights)")
    p.add_argument("--random-weights", action="store_true",
                   help="an untrained tiny network (development: the shapes are noise)")
    p.add_argument("--device", help="torch device for inference (default: the engine's choice)")
    p.add_argument("--resolution", type=int, default=128, help="mesh resolution (marching cubes)")
    p.add_argument("--threads", type=int, default=-1, help="torch threads (default: all cores but one, "
                   "which stays free for the window)")
    p.add_argument("--sync", action="store_true", help="run the engine on the GUI thread (debugging)")
    p.add_argument("--quit-after", type=float, default=0, help="close after N seconds (smoke tests)")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    return p


def run(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["ga-sketching"])
    app.setApplicationName("GA-Sketching")
    opts = SessionOptions(weights=args.weights, random_weights=args.random_weights, device=args.device,
                          resolution=args.resolution, threads=None if args.threads == 0 else args.threads)
    w = MainWindow(args.category, options=opts, sync=True if args.sync else None)
    w.show()
    if args.quit_after:
        QtCore.QTimer.singleShot(int(args.quit_after * 1000), w.close)
    return app.exec()

