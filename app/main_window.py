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

Sessions (``model.recording``): every shape step is recorded, in the worker, by a ``Recorder``
(its inputs: sketch, mask, view, scale, strokes; its result: the mesh). File > Save session
writes the recording and the canvas (histories and drafts) as a session folder or ``.zip``; File >
Open session validates the file, replays its steps headlessly in the worker into a *fresh*
session (so a failure changes nothing), then swaps it in and restores the canvas. After every
shape step the app autosaves (``AutosaveStore``: ``$GA_SKETCHING_AUTOSAVE_DIR`` or the user's
AppData folder); a lock file with the PID marks a running instance, and the next launch offers to
restore the autosave of an instance that died. Study mode (``app.study``): Study menu or
``--study DIR``.

Sketch-guided point-cloud completion: File > Load point cloud reads a PLY / XYZ / NPY cloud in the
worker (``model.pointcloud``) and gives it to the session (``Session.set_points``, recorded), so
every later step is conditioned on it; the viewer draws it as points, and Generate works on an
empty canvas (cloud-only completion). Weights without a point-cloud channel refuse it with a clear
message. File > Clear point cloud, New session and a category switch remove it.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
import time
import types
import uuid
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets
from shiboken6 import isValid

from model.cameras import UI_ELEVATION_RANGE, View, project
from model.extract import MIRROR_DEFAULT, MIRRORS
from model.recording import (
    RULE_KEYS,
    AutosaveStore,
    Recorder,
    SessionFileError,
    describe_weights,
    engine_settings,
    load_session,
    recorded_bf16,
    replay_steps,
    resume_start,
    weights_identity,
)
from model.session import EXPORT_FORMATS, ExportOptions, kept_extents
from model.shapes import CATEGORIES

from .canvas import SELECTION_SCALE_STEP, ZOOM_STEP, SketchCanvas
from .engine import Engine, Reply, ShapeState, shape_state
from .session_io import autosave_root, canvas_restore, canvas_snapshot, sketch_strokes, underlays_restore
from .sessions import SessionFactory, SessionOptions, make_factory
from .settings import Preferences
from .shadows import ShadowLibrary
from .sketch import (
    SMOOTHING_MAX,
    Drafts,
    Sketch,
    SketchHistory,
    Stroke,
    Tool,
    drawing_tip,
    load_sketch_image,
    view_key,
)
from .underlay import DEFAULT_OPACITY, OPACITIES, Underlay, load_underlay_image

log = logging.getLogger(__name__)

DUPLICATE_OFFSET = (12 / 256, 12 / 256)
"""Where Duplicate selection puts the copy (normalized: 12 pixels right and down at 256)."""

START_VIEW = View(30.0, 15.0)
WHEEL_FACTOR = 1.1
"""Scale change per wheel notch."""
UP_AXIS_MENU = "Up axis of opened files"
"""File's submenu: the up axis (Y or Z) that Open mesh and Load point cloud read files with."""
SCALE_RANGE = (0.3, 3.0)
WHEEL_DEBOUNCE_MS = 200
DRAG_DEG_PER_PX = (0.5, 0.3)
"""Right-drag: degrees of azimuth and elevation per logical pixel."""
EXPORT_FILTER = "Wavefront OBJ (*.obj);;Stanford PLY (*.ply);;STL (*.stl);;glTF binary (*.glb)"
SKETCH_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
IMAGE_FILTER = "Sketch images (" + " ".join(f"*{s}" for s in SKETCH_SUFFIXES) + ");;All files (*)"
SESSION_OPEN_FILTER = "GA-Sketching sessions (session.json *.zip);;All files (*)"
SESSION_SAVE_FILTER = "Session folder (*);;Session archive (*.zip)"


class _WorkerRecording:
    """What only engine jobs touch (the worker thread): the recorder of the current session."""

    def __init__(self):
        self.recorder: Recorder | None = None

    def on_load(self, session, category: str, ident: dict, fresh: bool = False) -> None:
        if self.recorder is None or fresh:
            self.recorder = Recorder(category, ident, engine_settings(session))
        else:
            self.recorder.switch_category(category, ident, engine_settings(session))


CANVAS_AUTOSAVE_MS = 3000
"""A canvas edit (stroke, erasure, clear, loaded image, selection edit) is autosaved this long after
the last one, so that a crash loses at most that much drawing; shape steps autosave at once."""
TURNTABLE_SIDE = 480
"""The longest side of a turntable animation's frames (px)."""
PHOTO_COVERAGE = 0.2
"""A loaded sketch image whose binarized ink covers more than this fraction of its square (before
thin lines are made of thick ones) is said to look like a photo (line drawings cover a few percent)."""


def _size_text(extents, options: ExportOptions) -> str:
    """The shape's size, width x depth x height: in the export's unit when Export options give it a
    height (as Export writes it), else in the shapes' frame (a bounding-box diagonal of about 1)."""
    if not extents or extents[1] <= 0:
        return "no size"
    w, h, d = extents
    if options.height:
        k = options.height / h
        return f"{w * k:.3g} \u00d7 {d * k:.3g} \u00d7 {h * k:.3g} {options.unit} (W \u00d7 D \u00d7 H)"
    return f"W \u00d7 D \u00d7 H {w:.2f} \u00d7 {d:.2f} \u00d7 {h:.2f}"


def _with_threads(device_text: str, n: int) -> str:
    """``Session.about``'s device row with its thread count replaced by ``n``."""
    head = device_text.rsplit(", ", 1)[0] if "torch thread" in device_text else device_text
    return f"{head}, {n} torch thread{'s' if n != 1 else ''}"


def _article(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


def _about_rows(session, category: str, identity: dict | None) -> list[tuple[str, str]]:
    """(label, text) rows naming what ``session`` runs on (``Session.about``), for Help > About and
    the status bar's engine label; a session without ``about`` gets its category and weights."""
    about = getattr(session, "about", None)
    if callable(about):
        return about(identity)
    return [("category", category), ("weights", describe_weights(identity))]


DRAWING_TIPS = {
    "chair": "Draw legs and rungs with both their outlines, or with the Bar tool (B): the model reads "
             "a single line as the edge of a solid block.",
}
"""Shown with the first-view hint. Chair: the README's wireframe chair with one line per leg came out
with a solid block under the seat from 3 of 4 views, with outlined legs from none
(``scripts/thin_parts_check.py``)."""


class MainWindow(QtWidgets.QMainWindow):
    """The GA-Sketching window.

    ``session_factory(category) -> Session`` makes the engine session (default: from
    ``options``, see ``app.sessions``); ``sync=True`` runs engine calls on the calling thread
    (tests); ``dialogs=False`` reports errors in the status bar and on the canvas only, without
    message boxes; ``shadows_root`` overrides ``assets/shadows``.

    ``autosave_dir``: where autosaves go (None: ``$GA_SKETCHING_AUTOSAVE_DIR`` or the AppData
    folder; False: no autosave). ``weights_identity(category) -> dict`` names the weights a
    custom ``session_factory`` uses (default: from ``options``; ``{"kind": "demo"}`` for a custom
    factory). ``study_dir`` / ``tasks``: the study folder and task list of study mode.
    ``settings``: the preferences file (``app.settings``; None: ``$GA_SKETCHING_SETTINGS`` or the
    per-user default; False: none); in study mode only the window's layout is kept, so that every
    participant starts with the same tools."""

    def __init__(self, category: str = "chair", session_factory: SessionFactory | None = None,
                 options: SessionOptions | None = None, sync: bool | None = None,
                 shadows_root: str | Path | None = None, dialogs: bool = True,
                 autosave_dir: str | Path | bool | None = None, weights_identity=None,
                 study_dir: str | Path | None = None, tasks=None, settings: str | Path | bool | None = None):
        super().__init__()
        if category not in CATEGORIES:
            raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")
        self.setWindowTitle("GA-Sketching")
        self.resize(1280, 760)
        self.category = category
        self.options = options or SessionOptions()
        self.factory = session_factory or make_factory(self.options)
        self._identity_fn = weights_identity or (
            (lambda cat: {"kind": "demo", "file": None, "sha256": None}) if session_factory is not None
            else self._options_identity)
        self.dialogs = dialogs
        self.prefs = Preferences(settings)
        self._keep_tools = study_dir is None
        self._prefs_warned = False
        self.shadows = ShadowLibrary(shadows_root) if shadows_root else ShadowLibrary()
        self.engine = Engine(self, sync=sync)
        self.engine.replied.connect(self._on_reply)
        self.engine.dropped_reply.connect(self._on_dropped)
        self.engine.busyChanged.connect(self._on_busy)

        self.view = START_VIEW
        self.key = view_key(*self.view.as_tuple())
        self.history = SketchHistory()
        self.drafts = Drafts()
        self.underlays: dict[tuple[int, int], Underlay] = {}
        """The reference photos by view key (``app.underlay``; at most one a view, only shown)."""
        self.conditions: dict = {}
        """What the current study task fixes (``set_conditions``; empty outside study tasks)."""
        self.shape: ShapeState | None = None
        self.cloud: np.ndarray | None = None
        """The point cloud the engine's session holds (from the worker's replies), or None."""
        self.mirror_mode: str | None = None
        """The engine session's mirror symmetry setting (``Session.mirror``), as the Mirror action shows
        it; every session load starts it at the category's default (``_start_mirror``)."""
        self.engine_state = "loading"
        self.engine_error = ""
        self.engine_about: list[tuple[str, str]] = []
        self._ghost_of = None  # the shape before the last step (View > Ghost of the previous shape)
        self._playbacks: list = []  # File > Play back session windows
        self.last_message = ""
        self.last_error = ""
        self._rotated_since_first = False
        self._ref_wanted: tuple[int, int] | None = None
        self._wheel_total: float | None = None
        self._error_box: QtWidgets.QMessageBox | None = None
        self._canvas_autosave_timer = QtCore.QTimer(self, singleShot=True, interval=CANVAS_AUTOSAVE_MS)
        self._canvas_autosave_timer.timeout.connect(self._autosave)
        self._wheel_timer = QtCore.QTimer(self, singleShot=True, interval=WHEEL_DEBOUNCE_MS)
        self._wheel_timer.timeout.connect(self._send_scale)
        self._wrec = _WorkerRecording()  # engine jobs only
        self._calls: dict[str, object] = {}
        self._fresh_callback = None
        self._pending_open = None
        self._restore_offered = False
        self.autosave: AutosaveStore | None = None
        if autosave_dir is not False:
            try:
                self.autosave = AutosaveStore(Path(autosave_dir) if autosave_dir else autosave_root())
                self.autosave.acquire()
                self.autosave.prune()
            except OSError as e:
                log.warning("autosave is off: cannot write to %s: %s",
                            getattr(self.autosave, "root", autosave_dir), e)
                self.autosave = None

        from .study import StudyController

        self.export_options = ExportOptions()
        self._build_ui()
        self._restore_prefs()
        self.setAcceptDrops(True)
        self._saved_marker = None
        self.session_file: Path | None = None
        """The session file the work was last saved to or opened from (None: not saved yet)."""
        self.study = StudyController(self, root=study_dir, tasks=tasks)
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
        self.canvas.underlayChanged.connect(self._on_underlay_adjusted)
        self.canvas.viewDragged.connect(self._on_view_drag)
        self.canvas.wheelSteps.connect(self._on_wheel)
        self.canvas.lockedDragAttempt.connect(lambda: self.notify("The view is locked: press K to unlock it."))
        self.canvas.strokeDropped.connect(self.notify)
        self.canvas.selectionMade.connect(self._on_selection_made)
        self.canvas.selectionEdited.connect(
            lambda op, arg: self.edit_selection(op, factor=arg) if op == "scale" else self.edit_selection(op, arg))

        # -- actions ------------------------------------------------------------------------
        self.tool_group = QtGui.QActionGroup(self)
        self.tool_actions: dict[Tool, QtGui.QAction] = {}
        for tool, text, key, tip in (
            (Tool.PEN, "Pen", "P", "Free-form pen: draw curves"),
            (Tool.LINE, "Line", "L", "Straight line: press, drag, release (Shift: angles in 15\u00b0 steps)"),
            (Tool.BAR, "Bar", "B", "Thin part: press, drag, release draws a leg, rung or strut as its two "
             "outlines, as the model reads thin parts (Shift: angles in 15\u00b0 steps)"),
            (Tool.ERASER, "Eraser", "E", "Eraser: erase strokes and the reference sketch"),
            (Tool.MASK, "Mask", "M", "Editing mask: paint the region to edit, then sketch inside it and "
             "Generate (Shift-drag removes from the mask; with Ctrl a lasso adds, or removes, the region inside it)"),
            (Tool.SELECT, "Select", "V", "Select: draw a lasso around a part of the drawing, then drag it to move "
             "it; the wheel over it scales it; Delete removes it, Ctrl+D copies it, H mirrors it left to right "
             "(Ctrl+A: all, Esc: none)"),
        ):
            a = self._action(text, key, tip, checkable=True, checked=tool is Tool.PEN)
            a.toggled.connect(lambda on, t=tool: on and self.set_tool(t))
            a.triggered.connect(lambda _=False: self.act_adjust_photo.setChecked(False))  # the tool in use too
            self.tool_group.addAction(a)
            self.tool_actions[tool] = a
        self.act_clear = self._action("Clear", "C", "Clear the sketch (undoable)", self.clear_canvas,
                                      icon=S.SP_DialogResetButton)
        self.act_clear_mask = self._action("Clear mask", "Shift+C", "Clear the editing mask", self.clear_mask)
        self.act_invert_mask = self._action("Invert mask", "Ctrl+I", "Turn the editing mask inside out: edit "
                                            "everything but the painted region", self.invert_mask)
        self.act_select_all = self._action("Select all", "Ctrl+A", "Select the whole drawing (the Select tool)",
                                           self.select_all)
        self.act_deselect = self._action("Deselect", "Esc", "Drop the selection", lambda: self.canvas.set_selection(None))
        self.act_sel_delete = self._action("Delete selection", ["Delete", "Backspace"],
                                           "Remove the selected part of the drawing (undoable)",
                                           lambda: self.edit_selection("delete"))
        self.act_sel_duplicate = self._action("Duplicate selection", "Ctrl+D", "Copy the selected part beside "
                                              "itself; drag the copy where it belongs (e.g. a second leg)",
                                              lambda: self.edit_selection("duplicate"))
        self.act_sel_flip = self._action("Flip selection", "H", "Mirror the selected part left to right in place",
                                         lambda: self.edit_selection("flip"))
        self.act_sel_bigger = self._action("Enlarge selection", ".", "Scale the selected part up about its middle "
                                           "(or the mouse wheel over it with the Select tool)",
                                           lambda: self.edit_selection("scale", factor=SELECTION_SCALE_STEP))
        self.act_sel_smaller = self._action("Shrink selection", ",", "Scale the selected part down about its middle",
                                            lambda: self.edit_selection("scale", factor=1 / SELECTION_SCALE_STEP))
        self.act_mirror = self._action(
            "Mirror", "Y", "Mirror symmetry: make the shape symmetric left to right, as chairs, airplanes and animal heads are "
            "(the mean of the shape and its mirror image; a part drawn on one side only fades). Off: the "
            "networks' shape as it is (the paper's method)", self._on_mirror, checkable=True)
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
        self.act_load_weights = self._action(
            "Use weights\u2026", None, "Use a weights bundle (made by ga-sketching export-weights) for every category "
            "instead of the bundled ones, now and at the next starts; the session starts over", self.load_weights_dialog)
        self.act_bundled_weights = self._action(
            "Use the bundled weights", None, "Go back to each category's bundled weights (assets/weights); the session "
            "starts over", self.use_bundled_weights)
        self.act_open_mesh = self._action(
            "Open mesh\u2026", "Ctrl+Alt+M", "Open an existing mesh (OBJ, OFF, PLY, STL) as the shape, to edit it "
            "with sketches and masks: the shape is fitted to the mesh (tens of seconds; undoable)",
            self.open_mesh_dialog)
        from model.shapes.importer import UP_AXES

        self.mesh_up_group = QtGui.QActionGroup(self)
        self.mesh_up_actions: dict[str, QtGui.QAction] = {}
        up_texts = {"y": ("Y up", "Meshes and point clouds to open stand along +Y (OBJ files from most tools, this "
                          "app's export by default)"),
                    "z": ("Z up", "Meshes and point clouds to open stand along +Z (STL for 3D printing, CAD, Blender, "
                          "scanners, this app's export with Z up)")}
        for axis in UP_AXES:
            text, tip = up_texts[axis]
            a = QtGui.QAction(text, self, checkable=True, checked=axis == UP_AXES[0])
            a.setStatusTip(tip)
            a.setToolTip(tip)
            self.mesh_up_group.addAction(a)
            self.mesh_up_actions[axis] = a
        self.act_load_points = self._action(
            "Load point cloud\u2026", "Ctrl+Shift+P", "Load a partial point cloud (PLY, XYZ/TXT, NPY; in the shapes' "
            "unit cube) that guides every later step: sketch-guided completion (needs completion weights)",
            self.load_points_dialog)
        self.act_clear_points = self._action("Clear point cloud", None,
                                             "Remove the point cloud: later steps use the sketches only",
                                             self.clear_points)
        self.act_export = self._action("Export\u2026", "Ctrl+E", "Export the shape (OBJ, PLY, STL, GLB)",
                                       self.export_dialog, icon=S.SP_DialogSaveButton)
        self.act_preferences = self._action(
            "Preferences\u2026", "Ctrl+,", "Where and how the engine runs: the device (CPU or a CUDA GPU), the mesh "
            "resolution and the torch threads", self.preferences_dialog)
        self.act_export_options = self._action(
            "Export options\u2026", None, "How Export writes the shape: a finer surface, smoothing, small pieces left "
            "out, its real height, standing on the ground, Z up", self.export_options_dialog)
        self.act_save_sketch_image = self._action(
            "Save sketch image\u2026", None, "Save the canvas's sketch at this view as a PNG (256\u00b2, dark lines on "
            "white, the reference sketch included): Load sketch reads it back", self.save_sketch_image_dialog)
        self.act_save_view_image = self._action("Save 3D view image\u2026", None,
                                                "Save the 3D viewer's picture as a PNG", self.save_view_image_dialog)
        self.act_save_turntable = self._action(
            "Save turntable animation\u2026", None, "Save an animated GIF of the shape turning once about its "
            "up axis, seen as the 3D viewer sees it", self.save_turntable_dialog)
        self.act_new = self._action("New session", "Ctrl+N", "Start over with an empty canvas and no shape",
                                    self.new_session, icon=S.SP_FileIcon)
        self.act_load_photo = self._action(
            "Load reference photo\u2026", "Ctrl+Alt+O", "Show a photo or drawing under your strokes at this view, to "
            "trace over (the model does not see it; Load sketch makes an image the drawing)", self.load_photo_dialog)
        self.act_show_photo = self._action("Show reference photo", "T", "Show this view's reference photo under "
                                           "the strokes", self._refresh_canvas_state, checkable=True, checked=True)
        self.act_adjust_photo = self._action(
            "Move and scale reference photo", "Shift+T", "Drag to move this view's reference photo, turn the wheel "
            "to scale it (nothing is drawn until this is off again or a tool is picked)", self._on_adjust_photo,
            checkable=True)
        self.act_fit_photo = self._action("Fit reference photo", None, "Put the reference photo back in the middle, "
                                          "its longer side across the canvas", self.fit_photo)
        self.act_flip_photo = self._action("Flip reference photo", None, "Mirror the reference photo left to right "
                                           "(a photo of the shape's other side)", self.flip_photo)
        self.act_remove_photo = self._action("Remove reference photo", None, "Take this view's reference photo "
                                             "away", self.remove_photo)
        self.photo_opacity_group = QtGui.QActionGroup(self)
        self.photo_opacity_actions: dict[float, QtGui.QAction] = {}
        for o in OPACITIES:
            a = QtGui.QAction(f"{round(o * 100)} %", self, checkable=True, checked=o == DEFAULT_OPACITY)
            a.setStatusTip(f"Show the reference photo at {round(o * 100)} % opacity")
            a.triggered.connect(lambda _=False, v=o: self.set_photo_opacity(v))
            self.photo_opacity_group.addAction(a)
            self.photo_opacity_actions[o] = a
        self.act_shadow = self._action("Shadow", "S", "Show the shadow backdrop (ShadowDraw) for this view",
                                       self._refresh_canvas_state, checkable=True, checked=True)
        self.act_cue = self._action("Points", "D", "Show colorful points sampled from the shape over the canvas",
                                    self._refresh_canvas_state, checkable=True, checked=True)
        self.act_zoom_in = self._action("Zoom canvas in", ["Ctrl++", "Ctrl+="], "Zoom the canvas in to draw details "
                                        "(Ctrl + wheel; middle-drag pans)",
                                        lambda: self.canvas.set_zoom(self.canvas.zoom * ZOOM_STEP))
        self.act_zoom_out = self._action("Zoom canvas out", "Ctrl+-", "Zoom the canvas out",
                                         lambda: self.canvas.set_zoom(self.canvas.zoom / ZOOM_STEP))
        self.act_zoom_fit = self._action("Whole canvas", "Ctrl+0", "Show the whole canvas (zoom 100 %)",
                                         lambda: self.canvas.set_zoom(1.0))
        self.act_edges = self._action("Show edges", "W", "Draw the 3D shape's triangle edges", self._on_edges,
                                      checkable=True)
        self.act_ghost = self._action("Ghost of the previous shape", "Shift+G",
                                      "Show the shape before the last step grey and see-through in the 3D viewer, "
                                      "to see what the step changed", self._on_ghost, checkable=True)
        self.act_region = self._action(
            "Preview the edit region", "Shift+M", "Show in the 3D viewer, orange, the region that Generate will "
            "change with this mask and sketch (everything outside it stays as it is)", self.preview_edit_region)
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
        self.act_scale_reset = self._action("Original size", "0", "Scale the shape back to the size it was "
                                            "generated at (a shape step, undoable)", self.reset_scale)
        self.act_shortcuts = self._action("Keyboard shortcuts", "Ctrl+/", "List every shortcut", self.show_shortcuts)
        self.act_guide = self._action("Quick guide", None, "The modeling loop in nine steps", self.show_guide)
        self.act_about = self._action("About GA-Sketching\u2026", None, "The app's version and what the model "
                                      "runs on: weights, their training data and recipe, device, precision",
                                      self.show_about)
        self.act_save_session = self._action("Save session", "Ctrl+S",
                                             "Save the whole session (every step, the sketches and the canvas) "
                                             "to its session file, or ask where the first time",
                                             self.save_session)
        self.act_save_session_as = self._action("Save session as\u2026", "Ctrl+Shift+S",
                                                "Save the whole session as a session folder or .zip, to open and "
                                                "continue later", self.save_session_dialog)
        self.act_open_session = self._action("Open session\u2026", "Ctrl+Shift+O",
                                             "Open a saved session: its steps are replayed and you continue "
                                             "where it ended", self.open_session_dialog)
        self.act_playback = self._action("Play back session\u2026", None,
                                         "Watch a saved session step by step in a window of its own (its sketches "
                                         "and meshes; the current session is not touched)", self.playback_dialog)
        self.act_recover = self._action("Recover autosave\u2026", None,
                                        "Open the most recent autosave of an earlier run of the app",
                                        self.recover_autosave)
        self.act_autosave = self._action("Autosave", None, "Save the session automatically after every shape "
                                         "step (for recovery after a crash)", checkable=True,
                                         checked=self.autosave is not None)
        self.act_autosave.setEnabled(self.autosave is not None)
        self.act_study_start = self._action("Start study\u2026", None,
                                            "Run a user-study session: participant ID, timed tasks, questionnaires",
                                            lambda: self.study.start_dialog())
        self.act_study_done = self._action("Task done", "Ctrl+Shift+D", "Finish the current study task",
                                           lambda: self.study.done_asked())
        self.act_study_questionnaires = self._action(
            "Questionnaires\u2026", None, "The study's closing questionnaires (SUS, NASA-TLX), after the last task",
            lambda: self.study.show_questionnaires())
        self.act_study_abort = self._action("Abort study", None, "Stop the study session (finished tasks stay saved)",
                                            lambda: self.study.abort_asked())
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
        self.category_box.setToolTip("Shape category: switching starts a fresh session ("
                                     + ", ".join(f"Ctrl+{i + 1} {c}" for i, c in enumerate(CATEGORIES)) + ")")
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
        for a in (self.act_shadow, self.act_cue, self.act_mirror):
            tb.addAction(a)
        tb.addSeparator()
        for a in (self.act_load, self.act_export, self.act_new):
            tb.addAction(a)

        # -- the shape history panel (a dock, hidden until asked for) ------------------------------
        self.timeline_list = QtWidgets.QListWidget()
        self.timeline_list.setToolTip("Every shape step you can go back or forward to: click one to go there "
                                      "(undo and redo, as often as it takes)")
        # (after the click's own handling: going there refills this list)
        self.timeline_list.itemClicked.connect(
            lambda item: QtCore.QTimer.singleShot(0, lambda row=self.timeline_list.row(item): self.goto_shape(row)))
        self.timeline_dock = QtWidgets.QDockWidget("Shape history", self)
        self.timeline_dock.setObjectName("shape_history")
        self.timeline_dock.setWidget(self.timeline_list)
        self.addDockWidget(QtCore.Qt.DockWidgetArea.RightDockWidgetArea, self.timeline_dock)
        self.timeline_dock.hide()
        toggle = self.timeline_dock.toggleViewAction()
        toggle.setShortcut(QtGui.QKeySequence("Ctrl+H"))
        toggle.setStatusTip("Show the shape history: every step, to go back or forward to any")
        self.addAction(toggle)

        # -- menus --------------------------------------------------------------------------
        mb = self.menuBar()
        m = mb.addMenu("&File")
        for a in (self.act_new, self.act_open_session, "recent", self.act_save_session, self.act_save_session_as,
                  self.act_playback, None,
                  self.act_load, self.act_load_photo, self.act_open_mesh,
                  self.act_load_points, self.act_clear_points, self.act_export, self.act_export_options,
                  self.act_save_sketch_image,
                  self.act_save_view_image, self.act_save_turntable, None, self.act_load_weights,
                  self.act_bundled_weights, None, self.act_autosave, self.act_recover, None, self.act_quit):
            if a == "recent":
                self.recent_menu = m.addMenu("Open recent")
                self.recent_menu.setToolTipsVisible(True)
                self.recent_menu.aboutToShow.connect(self._fill_recent_menu)
            elif a is self.act_load_points:
                m.addAction(a)
                up = m.addMenu(UP_AXIS_MENU)
                up.setToolTipsVisible(True)
                for b in self.mesh_up_actions.values():
                    up.addAction(b)
            else:
                m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&Edit")
        for a in (self.act_undo, self.act_redo, None, self.act_undo_shape, self.act_redo_shape, None,
                  self.act_clear, self.act_clear_mask, self.act_invert_mask, None, self.act_select_all, self.act_deselect,
                  self.act_sel_delete, self.act_sel_duplicate, self.act_sel_flip, self.act_sel_bigger,
                  self.act_sel_smaller, None,
                  self.act_mirror, self.act_scale_up, self.act_scale_down, self.act_scale_reset, None,
                  self.act_preferences):
            m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&Tools")
        for a in list(self.tool_actions.values()) + [None, self.act_pen_smaller, self.act_pen_bigger,
                                                    self.act_brush_smaller, self.act_brush_bigger, None,
                                                    self.act_generate]:
            m.addSeparator() if a is None else m.addAction(a)
        m = mb.addMenu("&View")
        for a in (self.act_az_left, self.act_az_right, self.act_el_up, self.act_el_down, self.act_lock, None,
                  self.act_zoom_in, self.act_zoom_out, self.act_zoom_fit, None,
                  self.act_reference, self.act_shadow, self.act_cue, self.act_hints, None, self.act_follow,
                  self.act_viewer_home, self.act_edges, self.act_ghost, self.act_region):
            m.addSeparator() if a is None else m.addAction(a)
        m.addAction(self.timeline_dock.toggleViewAction())
        photo = m.addMenu("Reference photo")
        for a in (self.act_load_photo, None, self.act_show_photo, self.act_adjust_photo, self.act_fit_photo,
                  self.act_flip_photo, self.act_remove_photo, None):
            photo.addSeparator() if a is None else photo.addAction(a)
        opacity = photo.addMenu("Opacity")
        for a in self.photo_opacity_actions.values():
            opacity.addAction(a)
        self.drafts_menu = m.addMenu("Kept drafts")
        self.drafts_menu.setToolTipsVisible(True)
        self.drafts_menu.aboutToShow.connect(self._fill_drafts_menu)
        self.sketched_menu = m.addMenu("Sketched views")
        self.sketched_menu.setToolTipsVisible(True)
        self.sketched_menu.aboutToShow.connect(self._fill_sketched_menu)
        m = mb.addMenu("&Study")
        for a in (self.act_study_start, self.act_study_done, self.act_study_questionnaires, self.act_study_abort):
            m.addAction(a)
        m = mb.addMenu("&Help")
        m.addAction(self.act_guide)
        m.addAction(self.act_shortcuts)
        m.addAction(self.act_about)

        # -- sliders ------------------------------------------------------------------------
        self.pen_slider = self._slider(1, 12, 3, "Pen size in canvas pixels ([ and ])", self._on_pen_size)
        self.brush_slider = self._slider(4, 120, 28, "Eraser and mask brush size in canvas pixels (Shift+[ and Shift+])",
                                         self._on_brush_size)
        self.smooth_slider = self._slider(0, SMOOTHING_MAX, 0, "Pen smoothing: takes the jitter of the hand out of "
                                          "free-form strokes (0: as drawn)", self._on_smoothing)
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
                                              ("Elevation", self.el_slider, "\u00b0"),
                                              ("Smoothing", self.smooth_slider, ""))):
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

    def _load_session(self, category: str, fresh: bool = False) -> None:
        """Load ``category``'s session in the worker (``fresh``: with a new recording)."""
        self.engine_state = "loading"
        self.engine_error = ""
        self.engine_about = []
        factory, wrec, ident = self.factory, self._wrec, self._identity_fn
        mirror = self._start_mirror(category)

        def load(holder, cat=category):
            holder.session = None
            holder.session = factory(cat)
            holder.session.mirror = mirror
            holder.category = cat
            idn = ident(cat)
            wrec.on_load(holder.session, cat, idn, fresh=fresh)
            return _about_rows(holder.session, cat, idn)

        self.engine.submit("load", load, channel="load")
        self._refresh_all()

    def _options_identity(self, category: str) -> dict:
        """Identity of the weights ``options`` give ``category`` (runs in the worker: hashing)."""
        o = self.options
        if o.random_weights:
            return weights_identity(kind="random")
        if o.weights:
            return weights_identity(o.weights)
        from model.weights import weights_path

        p = weights_path(category)
        return weights_identity(p) if p.exists() else weights_identity(kind="unknown")

    def _call(self, fn, callback, kind: str = "call") -> int:
        """Run ``fn(holder)`` in the worker; ``callback(value, error)`` on the GUI thread, also when
        the reply has gone stale (the work was done)."""
        token = uuid.uuid4().hex
        self._calls[token] = callback
        return self.engine.submit(kind, fn, channel=f"call:{token}")

    def _reply_call(self, r: Reply) -> None:
        cb = self._calls.pop(r.channel.split(":", 1)[1], None)
        if cb is not None:
            cb(r.value, r.error)

    def _on_reply(self, r: Reply) -> None:
        handler = getattr(self, f"_reply_{r.kind}", None)
        if handler is None:  # pragma: no cover - a programming error
            log.error("no handler for reply %s", r.kind)
            return
        handler(r)
        self._refresh_all()

    def _on_dropped(self, r: Reply) -> None:
        if r.kind == "open_mesh" and getattr(self, "_mesh_progress", None) is not None:
            self._mesh_progress.close()  # a stale reply (a new session meanwhile): the dialog goes too
            self._mesh_progress = None
        if r.kind == "open":  # a New or a category switch while it replayed: no open is pending any more
            self._pending_open = None
        if r.kind == "reference":
            self._pump_reference()
        elif r.channel.startswith("call:"):
            self._reply_call(r)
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
        self.engine_about = [] if r.error else list(r.value)
        if r.error:
            self.engine_state = "unavailable"
            self.engine_error = r.error
            if "CUDA" in r.error:
                self.engine_error += " (Edit > Preferences chooses the device for the next start)"
            self.notify(f"Generation is unavailable: {self.engine_error}", timeout=0, toast=False)
            log.warning("engine unavailable: %s", r.error)
        else:
            self.engine_state = "ready"
            log.info("engine ready: %s", self.category)
            gone = None if self.options.weights else self.prefs.missing_weights()
            if gone:  # File > Use weights' bundle of an earlier run is no longer there
                self.notify(f"The weights chosen with File > Use weights ({gone}) are gone: the bundled weights are "
                            "in use.", toast=True)
            else:
                self.notify(f"Ready: draw {_article(self.category)} and press Generate (G).", toast=False)
            self._autosave()
            if not self._restore_offered:
                self._restore_offered = True
                QtCore.QTimer.singleShot(0, self, self._offer_restore)

    # ================================================================= canvas editing =======

    def set_tool(self, tool: Tool) -> None:
        self.canvas.tool = tool
        self.act_adjust_photo.setChecked(False)
        if tool is Tool.SELECT:
            self.canvas.setCursor(QtCore.Qt.CursorShape.CrossCursor)
        else:
            self.canvas.set_selection(None)
            self.canvas.unsetCursor()
        if not self.tool_actions[tool if tool is not Tool.UNMASK else Tool.MASK].isChecked():
            self.tool_actions[tool].setChecked(True)
        self.canvas.update()

    def _set_sketch(self, state: Sketch, clean: bool = False) -> None:
        self.history.push(state)
        if clean:
            self.history.mark_clean()
        self._refresh_all()
        if not clean:
            self._canvas_autosave_timer.start()  # strokes not generated yet are autosaved too

    def _log(self, kind: str, **data) -> None:
        """An event of the session's interaction log (``Recorder.log``), with the canvas view."""
        rec = self._wrec.recorder
        if rec is not None:
            rec.log(kind, view=[int(self.key[0]), int(self.key[1])], **data)

    def _on_stroke(self, stroke: Stroke) -> None:
        self._set_sketch(self.history.current.add(stroke))
        self._log("stroke", tool=stroke.tool.value, points=len(stroke.points),
                  seconds=round(self.canvas.last_stroke_seconds, 3))

    # -- the selection (Select tool) -------------------------------------------------------------

    def _on_selection_made(self, lasso) -> None:
        sel = self.history.current.select(lasso)
        if sel is None:
            self.notify("Nothing is drawn inside the lasso.")
            return
        self.canvas.set_selection(sel)
        self.notify("Selected: drag it to move it, the wheel over it scales it; Delete removes it, Ctrl+D copies it, "
                    "H mirrors it.", toast=False)

    def select_all(self) -> None:
        self.set_tool(Tool.SELECT)
        whole = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
        self._on_selection_made(whole)

    def edit_selection(self, op: str, offset: tuple[float, float] | None = None, factor: float = 1.0) -> None:
        """Move (by ``offset``), duplicate (the copy ``DUPLICATE_OFFSET`` away unless ``offset``
        says), delete, flip or scale (by ``factor``) the selected part of the drawing: one undoable
        canvas edit, the selection following the part (``Sketch.edit_selection``)."""
        sel = self.canvas.selection
        if sel is None:
            self.notify("Nothing is selected: draw a lasso around a part with the Select tool (V).")
            return
        if offset is None:
            offset = DUPLICATE_OFFSET if op == "duplicate" else (0.0, 0.0)
        try:
            new, after = self.history.current.edit_selection(sel, op, offset, factor)
        except ValueError as e:
            self.notify(f"The selection cannot be edited: {e}")
            return
        self._set_sketch(new)
        self.canvas.set_selection(after)
        self._log("selection", op=op)
        if op == "duplicate":
            self.notify("Copied: drag the copy where it belongs.", toast=False)

    def clear_canvas(self) -> None:
        cur = self.history.current
        if cur.base is None and not cur.ink:  # nothing to clear: say so, and where the mask goes
            self.notify("The sketch is empty; Clear mask (Shift+C) removes the editing mask." if cur.mask
                        else "The sketch is already empty.")
            return
        self._set_sketch(cur.cleared())
        self._log("clear")
        self.notify("Canvas cleared (Ctrl+Z brings it back).")

    def clear_mask(self) -> None:
        if self.history.current.mask:
            self._set_sketch(self.history.current.mask_cleared())
            self._log("clear_mask")

    def invert_mask(self) -> None:
        cur = self.history.current
        self._set_sketch(cur.mask_inverted())
        self._log("invert_mask")
        self.notify("Mask inverted: the edit changes everything but the region painted before (Ctrl+Z undoes)."
                    if cur.has_mask else "Mask inverted: the whole canvas is masked.", toast=False)

    def undo_stroke(self) -> None:
        if self.history.can_undo:
            self.history.undo()
            self._log("undo_stroke")
            self._refresh_all()
            self._canvas_autosave_timer.start()

    def redo_stroke(self) -> None:
        if self.history.can_redo:
            self.history.redo()
            self._log("redo_stroke")
            self._refresh_all()
            self._canvas_autosave_timer.start()

    def _open_dialog(self, title: str, kind: str, filt: str) -> str:
        """A file-open dialog in the folder that ``kind``'s dialogs last used ('' when cancelled)."""
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, title, self.prefs.start(kind), filt)
        if path:
            self.prefs.remember(kind, path)
        return path

    def load_sketch_dialog(self) -> None:
        path = self._open_dialog("Load a sketch image", "sketch", IMAGE_FILTER)
        if path:
            self.load_sketch(path)

    def load_sketch(self, path: str | Path) -> bool:
        """Put a sketch image on the canvas (replacing its ink; undoable). A file that is not a
        readable sketch leaves the canvas unchanged and says why."""
        stats: dict = {}
        try:
            img = load_sketch_image(path, stats)
        except ValueError as e:
            self.report_error(f"Could not load the sketch: {e}")
            return False
        self._set_sketch(self.history.current.with_base(img, "image", keep_ink=False))
        self._log("load_sketch")
        if stats["coverage"] > PHOTO_COVERAGE:
            self.notify(f"Loaded {Path(path).name}, but {stats['coverage']:.0%} of it came out as ink: it looks like "
                        "a photo, not a line drawing. To trace over it instead, undo (Ctrl+Z) and use File > Load "
                        "reference photo (Ctrl+Alt+O), or drop it with Shift held.", toast=False)
        else:
            self.notify(f"Loaded {Path(path).name}. Press Generate (G) to build the shape.")
        return True

    # -- reference photos (shown under the strokes, never given to the model) ----------------------

    def load_photo_dialog(self) -> None:
        path = self._open_dialog("Load a reference photo", "photo", IMAGE_FILTER)
        if path:
            self.load_photo(path)

    def load_photo(self, path: str | Path) -> bool:
        """Show the image at ``path`` under the strokes of the current view (replacing that view's
        photo, keeping its opacity). A file that is not a readable image changes nothing and says why."""
        if not self.conditions.get("photo", True):
            self.notify("Reference photos are not part of this study task.")
            return False
        try:
            img = load_underlay_image(path)
        except ValueError as e:
            self.report_error(f"Could not load the reference photo: {e}")
            return False
        old = self.underlays.get(self.key)
        self.underlays[self.key] = Underlay(img, self.key, Path(path).name,
                                            opacity=old.opacity if old is not None else DEFAULT_OPACITY)
        self.act_show_photo.setChecked(True)
        self._photo_changed("load_photo")
        self.notify(f"{Path(path).name} is under your strokes at {self._view_text(self.key)} (only there; the model "
                    "does not see it). View > Reference photo moves, scales (Shift+T), fades or removes it.")
        return True

    @property
    def photo(self) -> Underlay | None:
        """The current view's reference photo, or None."""
        return self.underlays.get(self.key)

    def _photo_changed(self, event: str | None = None) -> None:
        self.canvas.set_underlay(self.photo)
        self._update_photo_actions()
        self._refresh_title()
        if event:
            self._log(event)
        self._autosave()

    def _update_photo_actions(self) -> None:
        u = self.photo
        for a in (self.act_adjust_photo, self.act_fit_photo, self.act_flip_photo, self.act_remove_photo):
            a.setEnabled(u is not None)
        if u is None and self.act_adjust_photo.isChecked():
            self.act_adjust_photo.setChecked(False)
        for o, a in self.photo_opacity_actions.items():
            a.setEnabled(u is not None)
            a.setChecked(u is not None and abs(u.opacity - o) < 1e-6)

    def _on_adjust_photo(self, on: bool) -> None:
        if on and self.photo is None:
            self.act_adjust_photo.setChecked(False)
            self.notify("This view has no reference photo: File > Load reference photo (Ctrl+Alt+O).")
            return
        if on:
            self.act_show_photo.setChecked(True)
            self.canvas.set_selection(None)
        self.canvas.set_adjust_underlay(on)
        if on:
            self.notify("Drag to move the reference photo, turn the wheel to scale it; Shift+T or a tool when done.")
        elif self.canvas.tool is Tool.SELECT:
            self.canvas.setCursor(QtCore.Qt.CursorShape.CrossCursor)

    def _on_underlay_adjusted(self, u: Underlay) -> None:
        if self.photo is None or u.view != self.key:
            return
        self.underlays[self.key] = u
        self._photo_changed()

    def fit_photo(self) -> None:
        if self.photo is not None:
            self.underlays[self.key] = self.photo.fitted()
            self._photo_changed()

    def flip_photo(self) -> None:
        if self.photo is not None:
            self.underlays[self.key] = self.photo.flipped()
            self._photo_changed()

    def set_photo_opacity(self, opacity: float) -> None:
        if self.photo is not None:
            self.underlays[self.key] = self.photo.with_opacity(opacity)
            self._photo_changed()

    def remove_photo(self) -> None:
        u = self.underlays.pop(self.key, None)
        if u is not None:
            self._photo_changed("remove_photo")
            self.notify(f"Removed the reference photo {u.name} (File > Load reference photo brings one back).")

    # -- an existing mesh to edit (File > Open mesh) ---------------------------------------------

    def open_mesh_dialog(self) -> None:
        from app.mesh_open import MESH_FILTER

        path = self._open_dialog("Open a mesh to edit", "mesh", MESH_FILTER)
        if path:
            self.open_mesh(path)

    @property
    def mesh_up(self) -> str:
        """The up axis meshes and point clouds are opened with (File > Up axis of opened files: ``"y"`` or
        ``"z"``; kept between runs)."""
        return next((axis for axis, a in self.mesh_up_actions.items() if a.isChecked()), "y")

    def open_mesh(self, path: str | Path, steps: int | None = None) -> bool:
        """Make the mesh at ``path`` the shape (``app.mesh_open``): read with the up axis of File > Up axis of
        opened files, made watertight and fitted in the worker, with a progress dialog that can cancel; an undoable,
        recorded step. A file that cannot be read, or a cancel, changes nothing and says so. Returns whether
        the request was sent."""
        from app.mesh_open import FitProgress, open_mesh_job

        if not self._can_step():
            return False
        if self.study.active:  # a study task's shape is sketched, as sessions are not opened during one either
            self.notify("Meshes cannot be opened during a study.")
            return False
        p = Path(path)
        if not p.is_file():
            self.report_error(f"Could not open the mesh: {p} does not exist.")
            return False
        progress = FitProgress(self, f"Opening {p.name}", show=self.dialogs)
        self._mesh_progress = progress
        job = open_mesh_job(p, self._wrec, progress, "mirror" in self.conditions, steps, up=self.mesh_up)
        self.statusBar().showMessage(f"Opening {p.name}: fitting the shape to it\u2026")
        self.engine.submit("open_mesh", job, channel="shape")
        self._refresh_all()
        return True

    def _reply_open_mesh(self, r: Reply) -> None:
        progress, self._mesh_progress = getattr(self, "_mesh_progress", None), None
        if progress is not None:
            progress.close()
        if r.error:
            if r.exc_type == "FitCancelled":
                self.notify("Opening the mesh was cancelled: nothing changed.")
            else:
                self.report_error(f"Could not open the mesh: {r.error}")
            return
        o = r.value
        first = not self.has_shape
        self._set_shape(o.state)
        extra = " Mirror is off: the mesh is not its own mirror image." if o.mirror_off else ""
        notes = f" ({'; '.join(o.notes)})" if o.notes else ""
        self.notify(f"Opened {o.name}{notes}: the shape matches it at volume IoU {o.iou:.2f} (after "
                    f"{o.state.seconds:.0f} s). Mask (M) a part and redraw it to edit; Undo shape takes it back.{extra} "
                    f"Read with {o.up.upper()} up: lying on its side? Undo, choose File > {UP_AXIS_MENU}, open it again.",
                    timeout=12000, toast=False)
        if first:
            self._auto_shadow(False)
        self._request_reference()
        self._autosave()


    def load_points_dialog(self) -> None:
        from model.pointcloud import FILE_FILTER

        path = self._open_dialog("Load a point cloud", "points", FILE_FILTER)
        if path:
            self.load_points(path)

    def load_points(self, path: str | Path) -> bool:
        """Read a point cloud file in the worker (with the up axis of File > Up axis of opened files) and
        give it to the session (recorded): every later step is conditioned on it. Unreadable files and
        weights without point-cloud support are reported and change nothing. Returns whether the
        request was sent."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        p, wrec, up = Path(path), self._wrec, self.mesh_up

        def job(holder):
            from model.pointcloud import read_points

            s = holder.session
            if not getattr(s, "takes_points", False):
                from model.session import NO_POINTS

                raise ValueError(NO_POINTS)
            points, notes = read_points(p, up=up)
            rec = wrec.recorder
            notes = notes + (rec.set_points(s, points, source=p.name, up=up) if rec is not None
                             else s.set_points(points))
            return p.name, s.points, notes, up

        self.engine.submit("points", job, channel="points")
        return True

    def _reply_points(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not load the point cloud: {r.error}")
            return
        name, points, notes, up = r.value
        self.cloud = points
        self.viewer.set_points(points, self.shape.scale if self.shape is not None else 1.0)
        self.notify(f"Loaded {len(points)} points from {name}, read with {up.upper()} up: every step now uses them"
                    + ("" if self.has_shape else " (Generate with an empty canvas completes the cloud alone)")
                    + "." + ("" if not notes else " Note: " + "; ".join(notes) + ".")
                    + f" Lying on its side? Choose File > {UP_AXIS_MENU} and load it again.", toast=True)
        self._autosave()

    def clear_points(self) -> None:
        """Remove the point cloud from the session (recorded); the shape stays as it is."""
        if not self.ready or self.cloud is None:
            return
        wrec = self._wrec

        def job(holder):
            s, rec = holder.session, wrec.recorder
            if rec is not None:
                rec.set_points(s, None)
            else:
                s.set_points(None)

        self.engine.submit("clear_points", job, channel="points")

    def _reply_clear_points(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not clear the point cloud: {r.error}")
            return
        self.cloud = None
        self.viewer.set_points(None)
        self.notify("Point cloud cleared: later steps use the sketches only.", toast=False)
        self._autosave()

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
            # (the status bar only: a message on the canvas would cover the stroke being drawn)
            self.notify("Finish the stroke first: the view turns once the mouse button is up.", toast=False)
            return False
        if self.history.dirty:
            self.drafts.keep(self.key, self.history)
            self.notify(f"Your strokes at {self._view_text(self.key)} are kept: come back to that view to "
                        "continue them (View > Kept drafts).")
        left_photo = self.photo
        self.key = key
        self.view = View(float(key[0]), float(key[1]))
        self._log("view")
        if left_photo is not None and self.photo is None:
            self.notify(f"The reference photo {left_photo.name} belongs to {self._view_text(left_photo.view)}: it "
                        "shows there.")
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
        if self.canvas.underlay is not self.photo:
            self.canvas.set_underlay(self.photo)
            self._update_photo_actions()
        self._update_cue()
        if self.act_follow.isChecked() or initial:
            self.viewer.set_view(self.view)

    def _on_edges(self, on: bool) -> None:
        self.viewer.set_edges(on)

    def _on_ghost(self, on: bool) -> None:
        prev = self._ghost_of
        self.viewer.set_ghost(prev.mesh if on and prev is not None else None)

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

    def _fill_recent_menu(self) -> None:
        self.recent_menu.clear()
        items = self.prefs.recent()
        for i, path in enumerate(items):
            a = self.recent_menu.addAction(f"&{i + 1} {Path(path).name}")
            a.setToolTip(path)
            a.triggered.connect(lambda _=False, p=path: self.open_recent(p))
        if not items:
            self.recent_menu.addAction("(none)").setEnabled(False)
        else:
            self.recent_menu.addSeparator()
            self.recent_menu.addAction("Clear the list", self._clear_recent)
        enabled = self.act_open_session.isEnabled()
        for a in self.recent_menu.actions():
            if a.toolTip() in items:
                a.setEnabled(enabled)

    def playback_dialog(self) -> None:
        path = self._open_dialog("Play back a session", "session", SESSION_OPEN_FILTER)
        if path:
            self.play_back(path)

    def play_back(self, path: str | Path):
        """Open a window that plays ``path`` back step by step (``app.playback``); a file that is
        not a readable session is said, and nothing opens. Returns the window or None."""
        from .playback import PlaybackWindow

        try:
            win = PlaybackWindow(load_session(path), self)
        except (SessionFileError, ValueError) as e:
            self.report_error(f"Could not play back the session: {e}")
            return None
        self._playbacks = [w for w in self._playbacks if isValid(w)] + [win]  # a closed one is deleted
        win.show()
        return win

    def open_recent(self, path: str | Path) -> bool:
        """File > Open recent: open ``path``, or, when it has gone, say so and drop it from the list."""
        if not Path(path).exists():
            self.prefs.remove_recent(path)
            self._sync_prefs()
            self.report_error(f"{path} no longer exists; it was removed from the recent sessions.")
            return False
        return self.open_session(path)

    def _clear_recent(self) -> None:
        self.prefs.clear_recent()
        self._sync_prefs()

    # -- preferences (app.settings) ---------------------------------------------------------------

    def _restore_prefs(self) -> None:
        p = self.prefs
        geo = p.bytes("window/geometry")
        if geo is not None:
            self.restoreGeometry(geo)
        split = p.bytes("window/splitter")
        if split is not None:
            self.splitter.restoreState(split)
        if not self._keep_tools:
            return
        try:
            self.export_options = ExportOptions(**p.export_options()).check()
        except ValueError:
            self.export_options = ExportOptions()
        for slider, key in ((self.pen_slider, "tools/pen"), (self.brush_slider, "tools/brush"),
                            (self.smooth_slider, "tools/smoothing")):
            slider.setValue(p.int(key, slider.value(), slider.minimum(), slider.maximum()))
        for act, key in ((self.act_cue, "canvas/points"), (self.act_hints, "canvas/hints"),
                         (self.act_follow, "canvas/follow"), (self.act_edges, "viewer/edges"),
                         (self.act_ghost, "viewer/ghost")):
            act.setChecked(p.bool(key, act.isChecked()))
        self.mesh_up_actions[p.choice("mesh/up", self.mesh_up, tuple(self.mesh_up_actions))].setChecked(True)

    def _save_prefs(self) -> None:
        p = self.prefs
        p.set("window/geometry", self.saveGeometry())
        p.set("window/splitter", self.splitter.saveState())
        if self._keep_tools:
            p.set("tools/pen", self.pen_slider.value())
            p.set("tools/brush", self.brush_slider.value())
            p.set("tools/smoothing", self.smooth_slider.value())
            p.set("canvas/points", self.act_cue.isChecked())
            p.set("canvas/hints", self.act_hints.isChecked())
            p.set("canvas/follow", self.act_follow.isChecked())
            p.set("viewer/edges", self.act_edges.isChecked())
            p.set("viewer/ghost", self.act_ghost.isChecked())
            p.set("mesh/up", self.mesh_up)
            p.set_export_options(self.export_options)
        self._sync_prefs()

    def _sync_prefs(self) -> None:
        why = self.prefs.sync()
        if why and not self._prefs_warned:
            self._prefs_warned = True
            log.warning("%s", why)
            self.notify(f"Preferences are not kept: {why}.", toast=False)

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

    def sketched_views(self) -> list[tuple[int, int]]:
        """The views the current shape was sketched from (its steps up to now that carried a
        sketch, as far back as the shape history reaches), in the order first used."""
        out: list[tuple[int, int]] = []
        st = self.shape
        for e in (st.timeline if st is not None else ()):
            if e.get("view") is not None and e.get("kind") in ("first", "refine", "edit", "scale"):
                k = view_key(*e["view"])
                if k not in out:
                    out.append(k)
            if e.get("current"):
                break
        return out

    def _fill_sketched_menu(self) -> None:
        self.sketched_menu.clear()
        views = self.sketched_views()
        if not views:
            a = self.sketched_menu.addAction("(none yet)")
            a.setEnabled(False)
        for i, k in enumerate(views):
            a = self.sketched_menu.addAction(f"{i + 1}. {self._view_text(k)}" + ("  (here)" if k == self.key else ""))
            a.setToolTip("Turn the canvas to this view (its reference sketch shows the shape from there)")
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

    def _can_step(self) -> bool:
        """Whether a shape step can be sent now (the engine ready and not busy with one); says why not."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        if self.engine.busy_on("shape"):
            self.notify("Still working on the last step\u2026")
            return False
        return True

    def generate(self) -> bool:
        """Generate (first view), refine (later views) or, with a mask, edit the shape from the
        current canvas. Returns whether a request was sent."""
        if not self._can_step():
            return False
        state = self.history.current
        if not state.has_ink and self.cloud is None:
            self.notify(f"The canvas is empty: draw {_article(self.category)} as seen from this angle first, "
                        "then press Generate (G).")
            return False
        mask = None
        if state.has_mask:
            if self.has_shape:
                mask = np.array(state.mask_raster(), bool)
            else:
                self.notify("The mask is ignored: there is no shape to edit yet.", toast=False)
        sketch = state.engine_image(self.category)
        view, hist = self.view, self.history
        strokes, base, wrec = sketch_strokes(state), state.base, self._wrec
        tip = drawing_tip(sketch, self.category) if not self.has_shape and mask is None else ""

        def job(holder):
            s = holder.session
            rec = wrec.recorder
            if rec is not None:
                step = rec.generate(s, sketch, view, mask, strokes, base)
            else:
                step = s.generate(sketch, view, mask)
            return shape_state(s, step, pieces=holder.pieces_wanted)

        self._pending_generate = (hist, state, mask is not None, tip)
        self.statusBar().showMessage("Editing\u2026" if mask is not None else "Generating\u2026")
        self.engine.submit("generate", job, channel="shape")
        self._refresh_all()
        return True

    def _reply_generate(self, r: Reply) -> None:
        hist, state, edited, tip = getattr(self, "_pending_generate", (None, None, False, ""))
        if r.error:
            self.report_error(f"Generation failed: {r.error}")
            return
        first = not self.has_shape
        if hist is not None:
            hist.mark_clean(state)
            if edited and hist.current is state:
                hist.push(state.mask_cleared())
                hist.mark_clean(keep=True)  # Ctrl+Z brings the mask back as it was used, not as a new edit
        self.drafts.discard_clean()
        self._set_shape(r.value)
        st = r.value
        if st.n_faces == 0:
            self.notify("The model returned an empty shape: try a clearer or larger sketch.")
        else:
            verb = "Edited" if edited else ("Generated" if first else "Refined")
            self.notify(f"{verb} in {st.seconds:.2f} s from {st.n_views} view{'s' if st.n_views != 1 else ''}. "
                        + (tip or ("Rotate the view to refine it from another angle." if first else "")), toast=False)
        if first and st.n_views > 0:
            self._auto_shadow(False)
        if hist is not self.history and not self.history.dirty and self.has_shape:
            self._request_reference()
        self._autosave()

    # -- the region a masked edit will change ------------------------------------------------------

    def preview_edit_region(self) -> bool:
        """Ask the engine which 3D region an edit with the current mask and sketch would change
        (``Session.edit_region``) and show it in the viewer until the canvas or the shape changes."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        state = self.history.current
        if not self.has_shape or not state.has_mask:
            self.notify("Paint a mask (M) over the part to edit first: the preview shows the region of the shape "
                        "that the edit will change.")
            return False
        sketch, mask, view = state.engine_image(self.category), np.array(state.mask_raster(), bool), self.view
        shape = self.shape

        def job(holder):
            from model.session import region_mesh

            cells = holder.session.edit_region(sketch, view, mask)
            return state, shape, region_mesh(cells), float(cells.mean())

        self.engine.submit("region", job, channel="preview")
        return True

    def _reply_region(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"No edit region: {r.error}")
            return
        state, shape, mesh, share = r.value
        if state is not self.history.current or shape is not self.shape:
            return  # the canvas or the shape changed meanwhile
        self.viewer.set_region(mesh)
        self._region_for = (state, shape)
        self.notify(f"Orange: the region the edit will change ({share * 100:.1f} % of the grid); the rest stays "
                    "as it is.", toast=False)

    def _drop_stale_region(self) -> None:
        made_for = getattr(self, "_region_for", None)
        if self.viewer.shows_region and (made_for is None or made_for[0] is not self.history.current
                                         or made_for[1] is not self.shape):
            self.viewer.set_region(None)

    def _set_shape(self, st: ShapeState) -> None:
        prev = self.shape
        self.shape = st
        self._fill_timeline()
        self._ghost_of = prev if prev is not None and prev.n_views > 0 and st.n_views > 0 else None
        self._on_ghost(self.act_ghost.isChecked())
        self._show_mirror(st.mirror)  # the session's: undo and redo bring back that of their state
        self.viewer.set_mesh(st.mesh if st.n_views > 0 else None,
                             "" if st.n_views == 0 or st.n_faces else "The shape is empty", normals=st.normals)
        self.cloud = st.cloud
        self.viewer.set_points(st.cloud, st.scale)
        if prev is None or prev.n_views == 0:
            self.viewer.set_view(self.view)
        if st.n_views == 0:
            self._auto_shadow(True)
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

        wrec = self._wrec

        def job(holder):
            s = holder.session
            rec = wrec.recorder
            return shape_state(s, getattr(rec, which)(s) if rec is not None else getattr(s, which)(),
                               pieces=holder.pieces_wanted)

        self.engine.submit(which, job, channel="shape")

    def goto_shape(self, index: int) -> None:
        """Go to the ``index``-th state of the shape history (the Shape history panel): undo or redo
        as often as it takes, each step recorded as such."""
        if not self.ready or self.shape is None or self.engine.busy_on("shape"):
            return
        wrec = self._wrec

        def job(holder):
            s = holder.session
            rec = wrec.recorder
            step = s.goto(index, step=(lambda which: getattr(rec, which)(s)) if rec is not None else None)
            return None if step is None else shape_state(s, step, pieces=holder.pieces_wanted)

        self.engine.submit("goto", job, channel="shape")

    def _reply_goto(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not go there in the shape history: {r.error}")
        elif r.value is not None:
            self._reply_undo(r)

    def _fill_timeline(self) -> None:
        lst = self.timeline_list
        lst.clear()
        entries = self.shape.timeline if self.shape is not None else ()
        here = next((i for i, e in enumerate(entries) if e["current"]), -1)
        for i, e in enumerate(entries):
            item = QtWidgets.QListWidgetItem(f"{i}. {_timeline_text(e)}")
            f = item.font()
            if i == here:
                f.setBold(True)
            elif i > here:
                f.setItalic(True)
                item.setForeground(QtGui.QColor(120, 120, 120))
                item.setToolTip("Undone: click to redo up to here")
            item.setFont(f)
            lst.addItem(item)
        if here >= 0:
            lst.setCurrentRow(here)

    def _reply_undo(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not {r.kind}: {r.error}")
            return
        self._set_shape(r.value)
        self.notify(f"Shape {r.kind} done: {r.value.n_views} view{'s' if r.value.n_views != 1 else ''}.", toast=False)
        if self.has_shape and not self.history.dirty:
            self._request_reference()
        self._autosave()

    _reply_redo = _reply_undo

    # -- mirror symmetry ----------------------------------------------------------------------

    def _start_mirror(self, category: str, on: bool | None = None) -> str | None:
        """A new session of ``category`` starts with its default mirror setting (``MIRROR_DEFAULT``;
        ``on``: Mirror on or off instead), which the Mirror action then shows."""
        mode = MIRROR_DEFAULT.get(category) if on is None else (MIRRORS[0] if on else None)
        self._show_mirror(mode)
        return mode

    def _show_mirror(self, mode: str | None) -> None:
        """The session's mirror setting, as the GUI knows it, on the Mirror action."""
        self.mirror_mode = mode
        self.act_mirror.blockSignals(True)
        self.act_mirror.setChecked(mode is not None)
        self.act_mirror.blockSignals(False)

    def _on_mirror(self, on: bool) -> None:
        """Mirror (Y): the setting for the next steps; a shape that exists is made symmetric (or
        taken back to the networks' own) at once, as an undoable shape step."""
        mode = MIRRORS[0] if on else None
        if not self.ready or self.engine.busy_on("shape"):
            self._show_mirror(self.mirror_mode)
            self.notify(self._unavailable_text() if not self.ready else "Still working on the last step\u2026")
            return
        wrec = self._wrec

        def job(holder):
            s = holder.session
            rec = wrec.recorder
            step = rec.set_mirror(s, mode) if rec is not None else s.set_mirror(mode)
            return mode, None if step is None else shape_state(s, step, pieces=holder.pieces_wanted)

        self.statusBar().showMessage("Mirroring\u2026" if on else "Taking the mirror symmetry off\u2026")
        self.engine.submit("mirror", job, channel="shape")

    def _reply_mirror(self, r: Reply) -> None:
        if r.error:
            self._show_mirror(self.mirror_mode)
            self.report_error(f"Could not change the mirror symmetry: {r.error}")
            return
        mode, st = r.value
        self._show_mirror(mode)
        on = mode is not None
        if st is None:
            self.notify("Mirror symmetry " + ("on: shapes come out symmetric left to right." if on
                                              else "off: shapes come out as the networks make them."), toast=False)
            self._autosave()
            return
        self._set_shape(st)
        self.notify(("Made symmetric" if on else "Mirror symmetry off") + f" in {st.seconds:.2f} s "
                    "(Ctrl+Alt+Z takes it back).", toast=False)
        if self.has_shape and not self.history.dirty:
            self._request_reference()
        self._autosave()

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

    def reset_scale(self) -> None:
        """Back to the generated size (scale 1), like the wheel; says so when it is already."""
        if self.has_shape and abs(self.shape.scale - 1.0) < 1e-6 and self._wheel_total is None:
            self.notify("The shape is at the size it was generated at.")
            return
        self.canvas.preview_zoom = 1.0 / max(self.shape.scale, 1e-6) if self.has_shape else 1.0
        self.set_scale(1.0)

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
        if abs(total - self.shape.scale) < 1e-9:  # the wheel at a limit (or turned back): no step, which
            self.canvas.preview_zoom = 1.0          # would fill the undo history with steps that change nothing
            self.canvas.update()
            if total in SCALE_RANGE:
                self.notify(f"The shape is at its {'largest' if total == SCALE_RANGE[1] else 'smallest'} size "
                            f"({total:g} times the generated one).")
            return
        factor = total / max(self.shape.scale, 1e-6)
        state = self.history.current
        # the feature tensor is scaled (paper Sec. 3.3); strokes drawn at this view and not generated yet go in
        # with the scaling, zoomed like the shape. A canvas that holds only what was generated from, or the
        # engine's own reference sketch, adds nothing: sent again it would count as one more view per wheel
        # turn and pull the shape towards its own rendering.
        zoomed = state.zoomed(factor).engine_image(self.category) if self.history.dirty else None
        sketch, view = (zoomed, self.view) if zoomed is not None and zoomed.any() else (None, None)
        key, ref_view = self.key, self.view
        strokes = sketch_strokes(state) if sketch is not None else None
        wrec = self._wrec

        def job(holder):
            s = holder.session
            rec = wrec.recorder
            step = (rec.set_scale(s, total, sketch, view, strokes) if rec is not None
                    else s.set_scale(total, sketch=sketch, view=view))
            st = shape_state(s, step, pieces=holder.pieces_wanted)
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
            new = Sketch(base=np.asarray(ref.sketch, np.float32), base_kind="reference",
                         mask=tuple(m.scaled(factor) for m in cur.mask))
            # the canvas of the scaled shape starts over: an undo must not bring back the drawing at the
            # old size as strokes to generate from (Ctrl+Alt+Z takes the scaling itself back)
            hist.restart(new)
            if keep:
                hist.push(dataclasses.replace(new, ink=keep))
        if self._wheel_total is not None:
            self.canvas.preview_zoom = self._wheel_total / max(st.scale, 1e-6)
        self.notify(f"Scale {st.scale:.2f}.", toast=False)
        self._refresh_all()
        self._autosave()

    # -- export --------------------------------------------------------------------------------

    def export_dialog(self) -> None:
        if not self.has_shape:
            self.notify("There is no shape to export yet.")
            return
        path, filt = QtWidgets.QFileDialog.getSaveFileName(
            self, "Export the shape", self.prefs.start("export", f"{self.category}.obj"), EXPORT_FILTER)
        if path:
            self.prefs.remember("export", path)
            path = self._with_suffix(path, EXPORT_FORMATS, "." + filt.split("*.")[1].split(")")[0]
                                     if "*." in filt else ".obj")
            if path:
                self.export_to(path)

    def _with_suffix(self, path: str, known, suffix: str) -> str | None:
        """A save dialog's answer with ``suffix`` added when it ends in none of ``known`` (a name typed without
        one, or with a dot of its own: "chair.v2"). The dialog asked before replacing the name typed, not the
        name made here: a file of that name is asked about now (None: keep it, save nothing)."""
        if Path(path).suffix.lower() in known:
            return path
        out = path + suffix
        if Path(out).exists() and self.dialogs and not self.ask(f"{Path(out).name} already exists. Replace it?"):
            return None
        return out

    def export_to(self, path: str | Path) -> bool:
        """Export the shape to ``path`` as File > Export options say (``self.export_options``)."""
        if not self.ready or not self.has_shape:
            self.notify("There is no shape to export yet.")
            return False
        p, opt = Path(path), self.export_options
        if opt.resolution:
            self.notify(f"Exporting at {opt.resolution}\u00b3\u2026", toast=False)
        self.engine.submit("export", lambda h: (h.session.export(p, opt), opt), channel="export")
        return True

    def _reply_export(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not export: {r.error}")
        else:
            path, opt = r.value
            self.notify(f"Saved {path} ({opt.describe(glb=Path(path).suffix.lower() == '.glb')}).", toast=False)

    def export_options_dialog(self) -> None:
        from .export_options import ExportOptionsDialog

        dlg = ExportOptionsDialog(self.export_options, self)
        if dlg.exec() == QtWidgets.QDialog.DialogCode.Accepted:
            self.set_export_options(dlg.options())

    # -- the weights (File > Use weights) -----------------------------------------------------------

    def load_weights_dialog(self) -> None:
        path = self._open_dialog("Use a weights bundle", "weights", "Weights bundles (*.pt);;All files (*)")
        if path:
            self.load_weights(path)

    def load_weights(self, path: str | Path, confirm: bool = True) -> bool:
        """Use the weights bundle at ``path`` (made by ``ga-sketching export-weights``) for every
        category, now and at the next starts until File > Use the bundled weights. It is loaded in
        the worker first: a file that is not a bundle, or whose tensors do not fit its network,
        changes nothing and says why; then the session starts over with it. Returns whether the
        check was sent."""
        p = Path(path)
        if not p.is_file():
            self.report_error(f"Could not use the weights: {p} is not a file.")
            return False
        if self.engine.busy_on("shape") or self.study.active:
            self.notify("The weights cannot change during a study task or while a step runs.")
            return False
        if confirm and self.unsaved_since_save and not self.ask(
                f"Use {p.name}? The current {self._work_words()} that are not saved will be lost."):
            return False
        device = self.options.device

        category = self.category

        def job(holder):
            from model.session import Session
            from model.weights import load_model

            model, description = load_model(p, device)
            Session(category, model=model)  # what the session will be made of: e.g. a PIFu baseline's bundle is not
            return str(description.get("category") or "")

        def done(trained_on, error):
            if error:
                self.report_error(f"Could not use the weights {p.name}: {error}")
                return
            self.prefs.set_weights(str(p.resolve()))
            self._sync_prefs()
            self._use_options(dataclasses.replace(self.options, weights=str(p), random_weights=False))
            what = f" (trained on {trained_on} shapes)" if trained_on else ""
            self.notify(f"Using {p.name}{what} for every category (File > Use the bundled weights goes back).",
                        toast=False)

        self._call(job, done)
        return True

    def use_bundled_weights(self, confirm: bool = True) -> bool:
        """Back to the bundled weights of each category (``assets/weights``), now and at the next starts."""
        if self.options.weights is None and not self.options.random_weights:
            self.notify("The bundled weights are in use.")
            return False
        if self.engine.busy_on("shape") or self.study.active:
            self.notify("The weights cannot change during a study task or while a step runs.")
            return False
        if confirm and self.unsaved_since_save and not self.ask(
                f"Use the bundled weights? The current {self._work_words()} that are not saved will be lost."):
            return False
        self.prefs.set_weights(None)
        self._sync_prefs()
        self._use_options(dataclasses.replace(self.options, weights=None, random_weights=False))
        self.notify("Using the bundled weights.", toast=False)
        return True

    def _use_options(self, options: SessionOptions) -> None:
        """A new engine factory from ``options``; the session starts over with a new recording."""
        self.options = options
        self.factory = make_factory(options)
        self._identity_fn = self._options_identity
        self.engine.invalidate()
        self._reset_local()
        self._load_session(self.category, fresh=True)

    def preferences_dialog(self) -> None:
        from model.config import cuda_devices

        from .preferences import PreferencesDialog

        about = dict(self.engine_about)
        dlg = PreferencesDialog(self.prefs.engine(), cuda_devices(), about.get("device", ""), self)
        if dlg.exec() == QtWidgets.QDialog.DialogCode.Accepted:
            self.set_engine_preferences(dlg.engine())

    def set_engine_preferences(self, engine: dict) -> None:
        """Keep ``engine`` (``PreferencesDialog.engine``) for the next start; the threads are set now."""
        old = self.prefs.engine()
        self.prefs.set_engine(engine["device"], engine["resolution"], engine["threads"])
        self._sync_prefs()
        later = [k for k in ("device", "resolution") if engine[k] != old[k]]
        if later:
            self.notify(f"The new {' and '.join('mesh resolution' if k == 'resolution' else k for k in later)} "
                        "will be used from the next start of the app.", toast=False)
        if engine["threads"] != old["threads"]:
            self.set_threads(engine["threads"])

    def set_threads(self, threads: int) -> None:
        """Set the engine's torch threads now (-1: all cores but one), in the worker."""
        n = max(1, (os.cpu_count() or 2) - 1) if threads < 1 else int(threads)

        def job(holder):
            from model.session import set_threads

            return set_threads(n)

        def done(value, error):
            if error:
                self.report_error(f"Could not set the threads: {error}")
                return
            self.engine_about = [(k, v if k != "device" else _with_threads(v, value)) for k, v in self.engine_about]
            self.notify(f"The engine uses {value} torch thread{'s' if value != 1 else ''} now.", toast=False)

        self._call(job, done)

    @property
    def export_options(self) -> ExportOptions:
        """How Export writes the shape (File > Export options; kept between runs)."""
        return self._export_options

    @export_options.setter
    def export_options(self, options: ExportOptions) -> None:
        self._export_options = options
        # the worker works out the mesh's pieces with each shape while they are dropped (the status bar's size)
        self.engine.holder.pieces_wanted = bool(options.min_part)

    def set_export_options(self, options: ExportOptions) -> None:
        self.export_options = options.check()
        self.notify(f"Export: {options.describe()}.", toast=False)
        self._refresh_status()  # the size in the status bar is in the export's unit

    # -- pictures ------------------------------------------------------------------------------

    def _image_dialog(self, title: str, name: str) -> str | None:
        path, filt = QtWidgets.QFileDialog.getSaveFileName(self, title, self.prefs.start("image", name),
                                                           "PNG images (*.png);;JPEG images (*.jpg);;All files (*)")
        if not path:
            return None
        self.prefs.remember("image", path)
        known = {"." + bytes(f).decode().lower() for f in QtGui.QImageWriter.supportedImageFormats()}
        return self._with_suffix(path, known, ".jpg" if "*.jpg" in filt else ".png")

    def save_sketch_image_dialog(self) -> None:
        path = self._image_dialog("Save the sketch image", f"{self.category}-sketch-{self.key[0]}-{self.key[1]}.png")
        if path:
            self.save_sketch_image(path)

    def save_turntable_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save the turntable animation", self.prefs.start(
            "image", f"{self.category}-turntable.gif"), "Animated GIF (*.gif);;All files (*)")
        if path:
            self.prefs.remember("image", path)
            path = self._with_suffix(path, {".gif"}, ".gif")
            if path:
                self.save_turntable(path)

    def save_turntable(self, path: str | Path, frames: int | None = None) -> bool:
        """An animated GIF of one turn of the 3D viewer's camera about the shape (``MeshViewer.turntable``;
        ``frames``: its default, 36), frames at most ``TURNTABLE_SIDE`` px a side, 3 s a turn, looping;
        written atomically (a name without ``.gif`` gets it)."""
        from PIL import Image

        p = Path(path)
        if p.suffix.lower() != ".gif":
            p = p.with_name(p.name + ".gif")
        if not self.viewer.shows_mesh:
            self.notify("There is no shape to turn yet: draw and Generate (G) first.")
            return False
        if not p.parent.is_dir():
            self.report_error(f"Could not save the turntable animation: the folder {p.parent} does not exist.")
            return False
        self.statusBar().showMessage("Rendering the turntable\u2026")
        QtWidgets.QApplication.processEvents()
        images = []
        for arr in (self.viewer.turntable(frames) if frames else self.viewer.turntable()):
            im = Image.fromarray(np.ascontiguousarray(arr[..., :3]))
            im.thumbnail((TURNTABLE_SIDE, TURNTABLE_SIDE))
            images.append(im.convert("P", palette=Image.Palette.ADAPTIVE))
        tmp = p.with_name(f".{p.name}.part")
        try:
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=round(3000 / len(images)), loop=0)
            os.replace(tmp, p)
        except OSError as e:
            tmp.unlink(missing_ok=True)
            self.report_error(f"Could not save the turntable animation to {p}: {e.strerror or e}.")
            return False
        self.notify(f"Saved the turntable animation ({len(images)} frames) to {p}.", toast=False)
        return True

    def save_view_image_dialog(self) -> None:
        path = self._image_dialog("Save the 3D view image", f"{self.category}-3d.png")
        if path:
            self.save_view_image(path)

    def save_sketch_image(self, path: str | Path) -> bool:
        """The canvas's image at this view (256\u00b2, dark lines on white) as a picture file."""
        img = self.history.current.raster() > 0.5
        if not img.any():
            self.notify("The canvas is empty: there is no sketch to save.")
            return False
        return self._save_picture(np.where(img, 0, 255).astype(np.uint8), path, "sketch")

    def save_view_image(self, path: str | Path) -> bool:
        """What the 3D viewer shows, at its size, as a picture file."""
        return self._save_picture(np.asarray(self.viewer.screenshot())[..., :3], path, "3D view")

    def _save_picture(self, arr: np.ndarray, path: str | Path, what: str) -> bool:
        p = Path(path)
        if not p.suffix:
            p = p.with_suffix(".png")
        arr = np.ascontiguousarray(arr)
        fmt = QtGui.QImage.Format.Format_Grayscale8 if arr.ndim == 2 else QtGui.QImage.Format.Format_RGB888
        img = QtGui.QImage(arr.data, arr.shape[1], arr.shape[0], arr.strides[0], fmt).copy()
        if not p.parent.is_dir():
            self.report_error(f"Could not save the {what} image: the folder {p.parent} does not exist.")
            return False
        if not img.save(str(p)):
            self.report_error(f"Could not save the {what} image to {p}: it cannot be written there "
                              "(a folder without write permission, or an unknown picture type).")
            return False
        self.notify(f"Saved the {what} image to {p}.", toast=False)
        return True

    # -- session files, autosave, crash recovery ------------------------------------------------

    def _canvas_snapshot(self) -> tuple[dict, dict]:
        return canvas_snapshot(self.key, self.history, self.drafts, self.underlays.values())

    def save_session(self) -> None:
        """Save to the session file the work came from or was last saved to; the first time, ask where."""
        if self.session_file is not None and self.ready:
            self.save_session_to(self.session_file)
        else:
            self.save_session_dialog()

    def save_session_dialog(self) -> None:
        if not self.ready:
            self.notify(self._unavailable_text())
            return
        path, filt = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save the session", self.prefs.start("session", f"{self.category}-session"), SESSION_SAVE_FILTER)
        if path:
            self.prefs.remember("session", path)
            if "zip" in filt:
                path = self._with_suffix(path, {".zip"}, ".zip")
            if path:
                self.save_session_to(path)

    def save_session_to(self, path: str | Path) -> bool:
        """Save the recording and the canvas to ``path`` (a folder; ``.zip``: one archive), in the
        worker, after the steps already asked for."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        canvas, images = self._canvas_snapshot()
        p, wrec, marker = Path(path), self._wrec, self._work_marker()

        def job(holder):
            if wrec.recorder is None:
                raise ValueError("there is no session to save yet")
            return wrec.recorder.save(p, canvas, images), len(wrec.recorder), marker

        self.engine.submit("save", job, channel="save")
        return True

    def _reply_save(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not save the session: {r.error}")
        else:
            path, n, self._saved_marker = r.value
            self.session_file = Path(path)
            self.notify(f"Saved the session ({n} step{'s' if n != 1 else ''}) to {path}.", toast=False)
            self.prefs.add_recent(path)
            self._sync_prefs()
            self._refresh_title()

    def _autosave(self) -> None:
        """Autosave the recording and the canvas (in the worker; see ``AutosaveStore.save``)."""
        if self.autosave is None or not self.act_autosave.isChecked():
            return
        self._canvas_autosave_timer.stop()
        canvas, images = self._canvas_snapshot()
        store, wrec, work = self.autosave, self._wrec, self.unsaved_work

        def job(holder):
            rec = wrec.recorder
            if rec is None or not (len(rec) or work):  # nothing drawn, loaded or generated yet
                return None
            return store.save(rec, canvas, images)

        self.engine.submit("autosave", job, channel="autosave")

    def _reply_autosave(self, r: Reply) -> None:
        if r.error:
            self.last_error = f"Autosave failed: {r.error}"
            self.notify(self.last_error, toast=False)

    def open_session_dialog(self) -> None:
        path = self._open_dialog("Open a session", "session", SESSION_OPEN_FILTER)
        if path:
            self.open_session(path)

    def open_session(self, path: str | Path, confirm: bool = True, restored_slot: Path | None = None) -> bool:
        """Open a session file and continue it: validate it here (a corrupt file, a missing image
        or a newer format is a clear error and changes nothing), then replay its steps in the
        worker into a fresh session from the factory; only when that worked are the session, the
        recording and the canvas replaced. Returns whether the replay was started."""
        if not self.ready:
            self.notify(self._unavailable_text())
            return False
        if self.study.active:
            self.notify("Sessions cannot be opened during a study.")
            return False
        if self.engine.busy_on("shape") or self._pending_open is not None:
            self.notify("Still working on the last step\u2026")
            return False
        try:
            sf = load_session(path)
            canvas = canvas_restore(sf.canvas, sf.image) if sf.canvas else None
            photos = underlays_restore(sf.canvas, sf.image)
        except (SessionFileError, ValueError) as e:
            self.report_error(f"Could not open the session: {e}")
            if restored_slot is not None and self.autosave is not None:
                self.autosave.forget(restored_slot)
            return False
        what = f"Open {Path(path).name}?" if restored_slot is None else "Restore the autosaved session?"
        if confirm and self.unsaved_since_save and not self.ask(
                f"{what} The current {self._work_words()} that are not saved will be lost."):
            return False
        factory, wrec, ident = self.factory, self._wrec, self._identity_fn
        start = resume_start(sf.doc)

        def job(holder):
            t0 = time.perf_counter()
            # fresh sessions: the old one is untouched; a closing window stops the replay between two steps
            session, last = replay_steps(sf, factory, start, on_step=holder.check_closing)
            notes = []
            for cat, rec_id in sf.doc["weights"].items():
                if any(s.get("category") == cat for s in sf.steps[start:]) or cat == session.category:
                    cur = ident(cat)
                    if (cur.get("kind"), cur.get("sha256")) != (rec_id.get("kind"), rec_id.get("sha256")):
                        notes.append(f"recorded with {describe_weights(rec_id)}, now {describe_weights(cur)}: "
                                     "the shapes may differ")
            eng, now = sf.doc.get("engine") or {}, engine_settings(session)
            diff = [k for k in ("resolution", *RULE_KEYS) if k in eng and eng[k] != now[k]]
            if diff:
                notes.append("recorded with other engine settings (" + ", ".join(
                    f"{k} {eng[k]} vs {now[k]}" for k in diff) + "): the meshes may differ slightly")
            if not session.bf16_possible and any(recorded_bf16(sf, st) for st in sf.steps[start:]):
                notes.append("recorded under bf16 autocast (e.g. on a CPU with AMX), replayed in fp32 here: "
                             "the meshes may differ slightly")
            holder.session, holder.category = session, session.category
            wrec.recorder = sf.recorder()
            step = last if last is not None else types.SimpleNamespace(kind="open", seconds=time.perf_counter() - t0)
            return (shape_state(session, step, pieces=holder.pieces_wanted), session.category, notes,
                    len(sf.steps) - start)

        self._pending_open = (Path(path), canvas, restored_slot, photos)
        self.statusBar().showMessage(f"Opening {Path(path).name}: replaying {len(sf.steps) - start} steps\u2026")
        self.engine.submit("open", job, channel="shape")
        return True

    def _reply_open(self, r: Reply) -> None:
        path, canvas, slot, photos = self._pending_open or (None, None, None, {})
        self._pending_open = None
        if r.error:
            self.report_error(f"Could not open the session: {r.error}")
            if slot is not None and self.autosave is not None:
                self.autosave.forget(slot)
            return
        st, cat, notes, n = r.value
        self.engine.invalidate()  # replies about the old state (e.g. a reference) are stale now
        self._reset_local()
        if cat != self.category:
            self.category = cat
            self.category_box.blockSignals(True)
            self.category_box.setCurrentText(cat)
            self.category_box.blockSignals(False)
        if canvas is not None:
            self.key, self.history, self.drafts = canvas
            self.view = View(float(self.key[0]), float(self.key[1]))
        self.underlays = dict(photos)
        self._apply_view()
        self._set_shape(st)
        if self.has_shape:
            self._auto_shadow(False)
            self._rotated_since_first = True
            if self.history.current.base is None and not self.history.dirty:
                self._request_reference()
        what = "Restored the autosaved session" if slot is not None else f"Opened {path.name}"
        self.notify(f"{what}: {n} step{'s' if n != 1 else ''} replayed; continue where it ended."
                    + ("" if not notes else " Note: " + "; ".join(notes)), toast=True)
        if slot is not None and self.autosave is not None:
            self.autosave.discard(slot)
        if slot is None and path is not None:
            self.prefs.add_recent(path)
            self._sync_prefs()
            self._saved_marker = self._work_marker()  # the work is that file's
            self.session_file = path.parent if path.name == "session.json" else path
            self._refresh_title()
        self._autosave()

    def _offer_restore(self) -> None:
        """After the first engine load: offer the autosave of an instance that died."""
        if self.autosave is None or not self.ready:
            return
        try:
            crashed = self.autosave.crashed()
        except OSError as e:
            log.warning("cannot look for autosaves: %s", e)
            return
        if not crashed:
            return
        c = crashed[0]
        for other in crashed[1:]:
            self.autosave.forget(other.slot)
        what = f"{c.steps} shape step{'s' if c.steps != 1 else ''}" if c.steps else "sketches, no shape yet"
        text = (f"GA-Sketching did not close properly last time (process {c.pid}). Restore the autosaved "
                f"session ({what}, last saved {c.modified})?")
        self.ask_restore(text, lambda yes, c=c: self._restore_answer(c, yes))

    def ask_restore(self, text: str, answer) -> None:
        """Offer to restore an autosave without blocking; ``answer(bool)`` gets the choice (tests
        replace this). Without dialogs the offer stays in the status bar (File > Recover)."""
        if not self.dialogs:
            self.notify(text + " Use File > Recover autosave.", toast=False)
            return
        B = QtWidgets.QMessageBox.StandardButton
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Question, "Restore the last session?", text,
                                    B.Yes | B.No, self)
        box.setDefaultButton(B.Yes)
        box.buttonClicked.connect(lambda b: answer(box.standardButton(b) == B.Yes))
        box.open()
        self._restore_box = box

    def _restore_answer(self, c, yes: bool) -> None:
        if yes:  # the offer does not block: work done since the start is asked about, not replaced unasked
            self.open_session(c.session, restored_slot=c.slot)
        elif self.autosave is not None:
            self.autosave.forget(c.slot)
            self.notify("The autosave is kept: File > Recover autosave opens it later.", toast=False)

    def recover_autosave(self) -> bool:
        if self.autosave is None:
            self.notify("Autosave is off.")
            return False
        try:
            p = self.autosave.previous()
        except OSError as e:
            self.report_error(f"Cannot read the autosave folder: {e}")
            return False
        if p is None:
            self.notify(f"There is no earlier autosave (in {self.autosave.root}).")
            return False
        # restored as a crash's autosave is: unsaved work of this window, not a file of the user's (no Save into
        # the autosave folder, which is pruned; no Open recent entry)
        return self.open_session(p, restored_slot=p.parent)

    # -- study support ---------------------------------------------------------------------------

    def _auto_shadow(self, on: bool) -> None:
        """The shadow's own changes (off after the first shape, on for an empty one), unless a study
        task's conditions fix it."""
        if "shadow" not in self.conditions:
            self.act_shadow.setChecked(on)

    def set_conditions(self, conditions: dict) -> None:
        """Fix parts of the interface for a study task (``model.study.CONDITIONS``; ``{}``: none):
        the shadow, points and hints shown or hidden with their toggles locked, Mirror locked (the
        task's session starts with it as the task says: ``start_fresh``), reference photos allowed
        or not."""
        self.conditions = dict(conditions)
        for name, act, box in (("shadow", self.act_shadow, self.check_shadow), ("points", self.act_cue, self.check_cue),
                               ("hints", self.act_hints, None)):
            if name in self.conditions:
                act.setChecked(bool(self.conditions[name]))
            act.setEnabled(name not in self.conditions)
            if box is not None:
                box.setEnabled(name not in self.conditions)
        self.act_mirror.setEnabled("mirror" not in self.conditions)
        photos = self.conditions.get("photo", True)
        self.act_load_photo.setEnabled(photos)
        if not photos and self.underlays:
            self.underlays = {}
            self._photo_changed()
        self._refresh_all()

    def start_fresh(self, category: str, on_ready=None, mirror: bool | None = None) -> None:
        """A fresh, empty session of ``category`` with a new recording (a study task); no
        confirmation. ``on_ready(ok)`` when the engine has it. ``mirror``: start with Mirror on or
        off (None: the category's default)."""
        self.engine.invalidate()
        self.act_lock.setChecked(False)
        self.view = START_VIEW  # every task starts alike
        self.key = view_key(*self.view.as_tuple())
        if category != self.category:
            self.category = category
            self.category_box.blockSignals(True)
            self.category_box.setCurrentText(category)
            self.category_box.blockSignals(False)
        self._reset_local()
        self.engine_state = "loading"
        self.engine_about = []
        self._fresh_callback = on_ready
        factory, wrec, ident = self.factory, self._wrec, self._identity_fn
        mirror = self._start_mirror(category, mirror)

        def job(holder, cat=category):
            if holder.session is None or holder.category != cat:
                holder.session = None
                holder.session = factory(cat)
                holder.category = cat
            else:
                holder.session.reset()
            holder.session.mirror = mirror
            idn = ident(cat)
            wrec.on_load(holder.session, cat, idn, fresh=True)
            return _about_rows(holder.session, cat, idn)

        self.engine.submit("fresh", job, channel="load")
        self._refresh_all()

    def _reply_fresh(self, r: Reply) -> None:
        cb, self._fresh_callback = self._fresh_callback, None
        self.engine_about = [] if r.error else list(r.value)
        if r.error:
            self.engine_state = "unavailable"
            self.engine_error = r.error
            self.report_error(f"Generation is unavailable: {r.error}")
        else:
            self.engine_state = "ready"
            self.notify(f"Ready: draw {_article(self.category)} and press Generate (G).", toast=False)
        if cb is not None:
            cb(not r.error)

    def save_study_task(self, folder: Path, mesh_path: Path, callback) -> None:
        """In the worker, after the steps asked for: save the recording to ``folder``, the current
        mesh to ``mesh_path`` (when there is a shape) and return the task's metrics;
        ``callback(result, error)`` on the GUI thread (result: views, edits, steps, mesh)."""
        from model.study import interaction_metrics, task_metrics

        canvas, images = self._canvas_snapshot()
        wrec = self._wrec

        def job(holder):
            rec = wrec.recorder
            if rec is None:
                raise ValueError("there is no recording")
            folder.parent.mkdir(parents=True, exist_ok=True)
            rec.save(folder, canvas, images)
            s = holder.session
            has_mesh = s.mesh is not None and len(s.mesh.faces) > 0
            if has_mesh:
                s.export(mesh_path)
            return dict(task_metrics(rec.steps), **interaction_metrics(rec.events), mesh=has_mesh)

        self._call(job, callback)

    # -- sessions and categories ---------------------------------------------------------------

    @property
    def unsaved_work(self) -> bool:
        """Work a fresh session would lose: a shape, strokes or a loaded image not generated yet, kept
        drafts, reference photos, or a loaded point cloud (a recorded step a session file keeps)."""
        return (self.has_shape or self.history.dirty or len(self.drafts) > 0 or bool(self.underlays)
                or self.cloud is not None)

    def _work_words(self) -> str:
        """What the questions before discarding the work name: the point cloud too when one is loaded."""
        return "shape, sketches and point cloud" if self.cloud is not None else "shape and sketches"

    def _work_marker(self) -> tuple:
        """What the work is now: the shape step (the object itself, held, so that no new one can
        take its place) and the strokes, mask and loaded image of the current canvas and every kept
        draft that were not generated yet (``SketchHistory.dirty``; generated ones are in the
        shape's steps), the reference photos (each placement by identity: ``Underlay`` is
        immutable) and the loaded point cloud (by identity: a load or a clear replaces it). The view
        and a reference sketch are not work: both come back from the shape."""

        def content(h: SketchHistory) -> tuple:
            cur = h.current
            if not h.dirty:
                return (), (), None
            return cur.ink, cur.mask, cur.base if cur.base_kind == "image" else None

        photos = tuple(sorted(self.underlays.items(), key=lambda kv: kv[0]))  # photos by identity
        return ((self.shape, content(self.history), photos, self.cloud)
                + tuple((k, content(h)) for k, h in self.drafts.items()))

    @property
    def unsaved_since_save(self) -> bool:
        """Work that no session file holds: ``unsaved_work`` changed since the last Save session
        (or since the session file was opened)."""
        if not self.unsaved_work:
            return False
        saved, now = self._saved_marker, self._work_marker()
        if saved is None or len(saved) != len(now) or saved[0] is not now[0]:
            return True

        def same(a, b) -> bool:  # (ink, mask, image): strokes by value, an image by identity
            return a[0] == b[0] and a[1] == b[1] and a[2] is b[2]

        return not same(saved[1], now[1]) or saved[2] != now[2] or saved[3] is not now[3] or not all(
            ka == kb and same(a, b) for (ka, a), (kb, b) in zip(saved[4:], now[4:]))

    # -- files dropped on the window --------------------------------------------------------------

    def open_dropped(self, path: str | Path, photo: bool = False) -> bool:
        """A file dropped on the window: a session (its folder, ``session.json`` or ``.zip``) is
        opened, a sketch image loaded onto the canvas (``photo``, a drop with Shift held: shown
        under the strokes as the view's reference photo), a mesh opened (``open_mesh``; a PLY with
        faces), a point cloud loaded; anything else is said and changes nothing."""
        from model.pointcloud import SUFFIXES as CLOUD_SUFFIXES

        p = Path(path)
        suffix = p.suffix.lower()
        if (p.is_dir() and (p / "session.json").is_file()) or p.name == "session.json" or suffix == ".zip":
            return self.open_session(p)
        if suffix in SKETCH_SUFFIXES:
            return self.load_photo(p) if photo else self.load_sketch(p)
        from app.mesh_open import MESH_SUFFIXES, is_mesh_file

        if is_mesh_file(p):
            return self.open_mesh(p)
        if suffix in CLOUD_SUFFIXES:
            return self.load_points(p)
        self.report_error(f"Cannot open {p.name} here: drop a sketch image ({', '.join(SKETCH_SUFFIXES)}), a saved "
                          f"session (its folder, session.json or .zip), a mesh ({', '.join(MESH_SUFFIXES)}) or a "
                          f"point cloud ({', '.join(CLOUD_SUFFIXES)}).")
        return False

    @staticmethod
    def _dropped_files(mime: QtCore.QMimeData) -> list[str]:
        return [u.toLocalFile() for u in mime.urls() if u.isLocalFile()] if mime.hasUrls() else []

    def dragEnterEvent(self, e: QtGui.QDragEnterEvent) -> None:
        if self._dropped_files(e.mimeData()):
            e.acceptProposedAction()

    def dragMoveEvent(self, e: QtGui.QDragMoveEvent) -> None:
        if self._dropped_files(e.mimeData()):
            e.acceptProposedAction()

    def dropEvent(self, e: QtGui.QDropEvent) -> None:
        files = self._dropped_files(e.mimeData())
        if not files:
            return
        e.acceptProposedAction()
        self.open_dropped(files[0], photo=bool(e.modifiers() & QtCore.Qt.KeyboardModifier.ShiftModifier))
        if len(files) > 1:  # said after the opening's own message, which would hide it
            rest = [Path(f).name for f in files[1:]]
            skipped = ", ".join(rest[:3]) + (f" and {len(rest) - 3} more" if len(rest) > 3 else "")
            self.notify(f"{self.last_message} One file at a time: {skipped} not opened.".strip())

    def _quit_question(self) -> str:
        keep = (" The last autosave (after the last shape step) stays for File > Recover autosave."
                if self.autosave is not None and self.act_autosave.isChecked() else "")
        return f"Quit GA-Sketching? The current {self._work_words()} are not saved in a session file.{keep}"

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
        self.underlays = {}
        self.session_file = None
        self.shape = None
        self._fill_timeline()
        self._rotated_since_first = False
        self.viewer.set_mesh(None)
        self._ghost_of = None
        self.viewer.set_ghost(None)
        self.cloud = None  # a reset, a category switch and an opened session start without one
        self.viewer.set_points(None)
        self._auto_shadow(True)
        self._apply_view()

    def new_session(self, confirm: bool = True) -> bool:
        if self.study.state in ("starting", "saving"):  # the study's own fresh session is on its way
            self.notify("The study is saving a task or getting the next one ready: a moment\u2026")
            return False
        if confirm and self.unsaved_since_save and not self.ask(f"Start a new session? The {self._work_words()} "
                                                          "that are not saved in a session file will be lost."):
            return False
        self.engine.invalidate()
        self._reset_local()
        if self.engine_state == "ready":
            wrec = self._wrec
            # a new session starts with the category's default (a study task's locked setting stays)
            mirror = self.mirror_mode if "mirror" in self.conditions else self._start_mirror(self.category)

            def job(holder):
                rec, s = wrec.recorder, holder.session
                if rec is not None and len(rec):
                    rec.reset(s)
                    if s.mirror != mirror:
                        rec.set_mirror(s, mirror)  # recorded, so that a replay's later steps see it too
                else:
                    s.reset()
                    s.set_mirror(mirror)

            self.engine.submit("reset", job, channel="shape")
        else:
            self._load_session(self.category)
        self.notify("New session.", toast=False)
        self._refresh_all()
        return True

    def _reply_reset(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not reset the session: {r.error}")
        else:
            self._autosave()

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
        if self.study.locks_category:
            self.notify(f"The category is fixed during a study task ({self.category}).")
            return False
        if confirm and self.unsaved_since_save and not self.ask(f"Switch to {cat}s? This starts a fresh session; "
                                                          f"the current {self._work_words()} will be lost."):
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
        if self.options.weights:  # File > Use weights' choice (kept between runs) or --weights
            return (f"Generation is unavailable: {self.engine_error} Drawing still works. File > Use the bundled "
                    "weights goes back to the app's own, File > Use weights takes another bundle.")
        return (f"Generation is unavailable: {self.engine_error} Drawing still works. Start the app with "
                "--weights PATH (a trained bundle) or --random-weights (development).")

    def about_rows(self) -> list[tuple[str, str]]:
        """What Help > About lists: the engine's rows (``Session.about``) and the Mirror setting,
        or why generation is unavailable."""
        if self.engine_state == "unavailable":
            return [("category", self.category), ("generation", f"unavailable: {self.engine_error}")]
        if self.engine_state == "loading" or not self.engine_about:
            return [("category", self.category), ("model", f"loading the {self.category} model\u2026")]
        mirror = "on (the mean of the shape and its mirror image)" if self.act_mirror.isChecked() else "off"
        return list(self.engine_about) + [("mirror", mirror)]

    def show_about(self) -> None:
        import html
        from importlib.metadata import PackageNotFoundError, version

        try:
            ver = version("ga-sketching")
        except PackageNotFoundError:
            ver = "(not installed)"
        rows = "".join(f"<tr><td valign='top'><b>{html.escape(k)}</b></td><td>{html.escape(v)}</td></tr>"
                       for k, v in self.about_rows())
        text = (f"<h3>GA-Sketching desktop {html.escape(ver)}</h3><p>Shape modeling from multi-view sketching "
                "with geometry-aligned deep implicit functions (Zhou et al., Pacific Graphics 2023).</p>"
                f"<table cellspacing=4>{rows}</table>")
        box = QtWidgets.QDialog(self)
        box.setWindowTitle("About GA-Sketching")
        lay = QtWidgets.QVBoxLayout(box)
        browser = QtWidgets.QTextBrowser()
        browser.setObjectName("about")
        browser.setHtml(text)
        lay.addWidget(browser)
        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Ok)
        buttons.accepted.connect(box.accept)
        lay.addWidget(buttons)
        box.resize(680, 520)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()
        self._about_box = box

    def show_guide(self) -> QtWidgets.QMessageBox:
        from .guide import guide_html

        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "Quick guide", guide_html(self.category),
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setTextFormat(QtCore.Qt.TextFormat.RichText)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()
        self._guide_box = box
        return box

    def first_run_guide(self) -> bool:
        """Show the quick guide if this user has never seen it (not in study windows, whose
        participants are instructed by the study, nor without dialogs); returns whether it did."""
        if not self.dialogs or not self._keep_tools or self.prefs.bool("help/guide_shown", False):
            return False
        self.prefs.set("help/guide_shown", True)
        self._sync_prefs()
        self.show_guide()
        return True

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

    def _on_smoothing(self, v: int) -> None:
        self.canvas.smoothing = float(v)
        self._update_slider_label(self.smooth_slider)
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
        c.show_underlay = self.act_show_photo.isChecked()
        c.view_label = self._view_text(self.key) + ("  \U0001f512" if self.act_lock.isChecked() else "")
        hint = ""
        if self.act_hints.isChecked():
            cur = self.history.current
            if not self.has_shape and cur.is_blank:
                hint = f"Draw {_article(self.category)} as seen from this angle, then press Generate (G)."
                if self.category in DRAWING_TIPS:
                    hint += " " + DRAWING_TIPS[self.category]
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
        self.act_load_points.setEnabled(self.ready)
        study = getattr(self, "study", None)
        in_study = study is not None and study.active
        self.act_open_mesh.setEnabled(self.ready and not shape_busy and not in_study)
        self.act_clear_points.setEnabled(self.ready and self.cloud is not None)
        self.act_reference.setEnabled(self.ready and self.has_shape)
        self.act_save_session.setEnabled(self.ready)
        self.act_save_session_as.setEnabled(self.ready)
        self.act_open_session.setEnabled(self.ready and not in_study and not shape_busy)
        self.act_recover.setEnabled(self.ready and self.autosave is not None and not in_study)
        self.act_study_start.setEnabled(self.ready and not in_study)
        self.act_study_done.setEnabled(study is not None and study.state == "task")
        self.act_study_questionnaires.setEnabled(study is not None and study.state == "questionnaire")
        self.act_study_abort.setEnabled(in_study)
        self.category_box.setEnabled(not (study is not None and study.locks_category))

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
            about = dict(self.engine_about)
            tip = [f"Category: {self.category}"] + [f"{k.capitalize()}: {about[k]}" for k in ("weights", "device")
                                                    if k in about]
            self.engine_label.setToolTip("\n".join(tip + ["(Help > About: the training data, recipe and network)"]))
        st = self.shape
        if st is None or st.n_views == 0:
            self.info_label.setText("no shape yet")
        else:
            self.info_label.setText(f"{st.n_views} view{'s' if st.n_views != 1 else ''} \u00b7 scale {st.scale:.2f}"
                                    f" \u00b7 {_size_text(self._export_extents(st), self.export_options)}"
                                    f" \u00b7 last step {st.kind} {st.seconds:.2f} s \u00b7 {st.n_faces} faces")
        n = len(self.drafts)
        self.drafts_label.setText(f"{n} kept draft{'s' if n != 1 else ''}" if n else "")
        self.drafts_label.setVisible(bool(n))

    def _refresh_all(self) -> None:
        self._drop_stale_region()
        self._refresh_canvas_state()
        self._refresh_actions()
        self._refresh_status()
        self._refresh_title()

    def _export_extents(self, st) -> tuple | None:
        """The size of ``st``'s mesh as Export writes it: without the pieces Export options drop (smoothing,
        which moves the surface by a percent or two, left out)."""
        if self.export_options.min_part and st.pieces:
            return kept_extents(st.pieces, self.export_options.min_part)
        return st.extents

    def _refresh_title(self) -> None:
        """"NAME[*] - GA-Sketching": the session file's name (Untitled before the first save) and
        a mark while the work has changed since it was saved or opened."""
        name = self.session_file.name if self.session_file is not None else "Untitled"
        title = f"{name}[*] \u2014 GA-Sketching"
        if self.windowTitle() != title:
            self.setWindowTitle(title)
        self.setWindowModified(self.unsaved_since_save)

    # ================================================================= lifetime =============

    def closeEvent(self, e: QtGui.QCloseEvent) -> None:
        if self.dialogs and self.unsaved_since_save and not self.ask(self._quit_question()):
            e.ignore()
            return
        self._save_prefs()
        for win in self._playbacks:
            if isValid(win):
                win.close()
        fitting = getattr(self, "_mesh_progress", None) is not None
        if fitting:
            self._mesh_progress.cancel()  # a fit stops at its next step (seconds), so the worker can finish
        self.engine.invalidate()
        if self._canvas_autosave_timer.isActive():  # strokes of the last seconds, not autosaved yet
            self._autosave()
            if not self.engine.wait_for("autosave"):
                log.warning("the last autosave did not finish in time")
        if self.engine.busy:  # the wait below can take the rest of a step: say why the window is still there
            self.statusBar().showMessage("Finishing the step that is running, then closing\u2026")
            self.statusBar().repaint()
        self.engine.shutdown(60000 if fitting else 10000)
        if self.autosave is not None:
            try:
                self.autosave.release()  # a clean exit: no crash marker
            except OSError as err:
                log.warning("could not remove the autosave lock: %s", err)
            self.autosave = None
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
    p.add_argument("--device", help="torch device for inference, e.g. cpu, cuda, cuda:1 or auto (default: "
                   "Edit > Preferences' choice, else the CPU)")
    p.add_argument("--resolution", type=int, default=None, help="mesh resolution, marching cubes (default: Edit > "
                   "Preferences' choice, else 128)")
    p.add_argument("--threads", type=int, default=None, help="torch threads, 0: torch's default (default: Edit > "
                   "Preferences' choice, else all cores but one, which stays free for the window)")
    p.add_argument("--sync", action="store_true", help="run the engine on the GUI thread (debugging)")
    p.add_argument("--study", metavar="DIR", help="study mode: ask for a participant ID and run the tasks; the "
                   "results go to DIR/<participant>/ (docs/user_study.md)")
    p.add_argument("--tasks", metavar="FILE", help="study task list (JSON; default: a chair, then an airplane)")
    p.add_argument("--open", metavar="SESSION", help="open a saved session (folder or .zip) at start")
    p.add_argument("file", nargs="?", metavar="FILE", help="open FILE at start as if dropped on the window: a session "
                   "(folder, session.json or .zip), a sketch image or a point cloud")
    p.add_argument("--no-autosave", action="store_true", help="do not autosave (default: after every shape "
                   "step, to $GA_SKETCHING_AUTOSAVE_DIR or the user's data folder)")
    p.add_argument("--quit-after", type=float, default=0, help="close after N seconds without asking (smoke tests)")
    p.add_argument("--no-splash", action="store_true", help="no start-up splash screen")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    return p


def _timeline_text(e: dict) -> str:
    """One entry of the shape history (``Session.timeline``) in words."""
    at = f" at {e['view'][0]:g}\u00b0, {e['view'][1]:g}\u00b0" if e.get("view") else ""
    views = f" \u00b7 {e['n_views']} view{'s' if e['n_views'] != 1 else ''}" if e["n_views"] else ""
    text = {"empty": "No shape", "first": f"First sketch{at}", "refine": f"Refined{at}", "edit": f"Edited{at}",
            "scale": f"Scaled to {e['scale']:.2f}" + (f" with a sketch{at}" if at else ""),
            "mirror": f"Mirror {'on' if e.get('mirror') else 'off'}", "loaded": "Opened", "mesh": "Opened a mesh"}.get(e["kind"], e["kind"])
    return text + (views if e["kind"] != "mesh" else "")


def _open_when_ready(w: MainWindow, path: str, session: bool = True) -> None:
    """Open ``path`` once the engine has loaded (polls): a session (given up when loading failed),
    or with ``session=False`` whatever ``open_dropped`` opens (which says why when it cannot; a
    sketch image goes onto the canvas even without a model: drawing needs none)."""

    def attempt():
        if w.engine_state == "loading":
            QtCore.QTimer.singleShot(100, attempt)
        elif not session:
            w.open_dropped(path)
        elif w.ready:
            w.open_session(path, confirm=False)

    QtCore.QTimer.singleShot(0, attempt)


def session_options(args: argparse.Namespace, pref: dict, weights: str | None = None) -> SessionOptions:
    """The engine's options from the command line (``build_parser``), Edit > Preferences' choice
    (``Preferences.engine``) and File > Use weights' bundle (``weights``): what the command line
    gives wins, for this run."""
    threads = pref["threads"] if args.threads is None else args.threads
    if args.weights or args.random_weights:
        weights = args.weights
    return SessionOptions(weights=weights, random_weights=args.random_weights,
                          device=args.device or pref["device"], resolution=args.resolution or pref["resolution"],
                          threads=None if threads == 0 else threads)


def run(argv: list[str], splash=None) -> int:
    """The desktop app (``ga-sketching app``); ``splash``: the start-up splash (``app.splash``) shown while the
    modules were imported, closed when the window shows itself."""
    from . import splash as splash_screen

    try:
        args = build_parser().parse_args(argv)
    except SystemExit:
        if splash is not None:
            splash.close()
        raise
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    app = splash_screen.application()
    prefs = Preferences()
    opts = session_options(args, prefs.engine(), prefs.weights())
    tasks = None
    if args.tasks:
        from model.study import StudyError, load_tasks

        try:
            tasks = load_tasks(args.tasks)
        except StudyError as e:
            if splash is not None:
                splash.close()
            print(f"error: {e}", file=sys.stderr)
            return 2
    if splash is not None:
        splash.step("Building the window and its 3D viewer\u2026")
    w = MainWindow(args.category, options=opts, sync=True if args.sync else None,
                   autosave_dir=False if args.no_autosave else None, study_dir=args.study, tasks=tasks)
    w.show()
    if splash is None:
        log.info("start-up: window shown")
    else:
        splash.finish()
        log.info("start-up: window shown %.3f s after the splash", splash_screen.elapsed() - splash.shown_at)
    QtCore.QTimer.singleShot(0, w.first_run_guide)
    if args.study:
        QtCore.QTimer.singleShot(0, w.study.start_dialog)
    if args.open:
        _open_when_ready(w, args.open)
    elif args.file:
        _open_when_ready(w, args.file, session=False)
    if args.quit_after:
        def quit_now():  # a smoke test's close asks nothing (the autosave keeps the work)
            w.dialogs = False
            w.close()

        QtCore.QTimer.singleShot(int(args.quit_after * 1000), quit_now)
    return app.exec()

