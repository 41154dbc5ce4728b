"""The main window's widgets, built once (``MainWindow._build_ui``): the actions (each with its
shortcut, tip and slot), the toolbar with the category box, the shape history dock, the menus, the
sliders and toggles above the canvas, the canvas beside the 3D viewer, and the status bar. The
slots are methods of the window's other parts (``app.window_*``).
"""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from model.cameras import UI_ELEVATION_RANGE
from model.shapes import CATEGORIES

from .canvas import SELECTION_SCALE_STEP, ZOOM_STEP, SketchCanvas
from .sketch import SMOOTHING_MAX, Tool
from .underlay import DEFAULT_OPACITY, OPACITIES
from .window_inputs import UP_AXIS_MENU


class UiMixin:
    """Building the window's actions, toolbar, dock, menus, controls and status bar."""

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
        self._build_canvas()
        self._build_edit_actions()
        self._build_file_actions()
        self._build_view_actions()
        self._build_session_actions()
        self._build_toolbar()
        self._build_history_dock()
        self._build_menus()
        self._build_controls()
        self._build_status_bar()
        self.canvas.setFocus()

    def _build_canvas(self) -> None:
        """The sketch canvas and what its signals do."""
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

    def _build_edit_actions(self) -> None:
        """Actions: the drawing tools, Clear, the mask, the selection, Mirror, Lock view, Generate,
        undo and redo of strokes and of shapes."""
        S = QtWidgets.QStyle.StandardPixmap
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

    def _build_file_actions(self) -> None:
        """Actions: Load sketch, the weights, Open mesh and the up axis of opened files, point
        clouds, Export and its options, Preferences, the pictures, New session."""
        S = QtWidgets.QStyle.StandardPixmap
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

    def _build_view_actions(self) -> None:
        """Actions: the reference photo, the canvas's backdrop, points, zoom and hints, the 3D
        viewer's, rotating the view, the pen and brush sizes and the shape's scale."""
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
                                        "(Ctrl + wheel or a pinch; Space + drag or middle-drag pans)",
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
        # (no pen size: the model reads pen lines 2 px wide at 256 whatever was drawn, and the canvas shows them so;
        # app/sketch.py PEN_MIN_PX, measured best)
        self.act_brush_smaller = self._action("Brush smaller", ["[", "Shift+["], "Smaller eraser / mask brush",
                                              lambda: self._bump(self.brush_slider, -4))
        self.act_brush_bigger = self._action("Brush bigger", ["]", "Shift+]"], "Bigger eraser / mask brush",
                                             lambda: self._bump(self.brush_slider, 4))
        self.act_scale_up = self._action("Scale up", ["+", "="], "Scale the shape up (like the wheel)",
                                         lambda: self._on_wheel(1))
        self.act_scale_down = self._action("Scale down", "-", "Scale the shape down (like the wheel)",
                                           lambda: self._on_wheel(-1))
        self.act_scale_reset = self._action("Original size", "0", "Scale the shape back to the size it was "
                                            "generated at (a shape step, undoable)", self.reset_scale)

    def _build_session_actions(self) -> None:
        """Actions: Help's, the session files and autosave, the study, Quit."""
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
                                        "Restore an autosave of an earlier run of the app (which one, when there are several)",
                                        self.recover_autosave)
        self.act_autosave = self._action("Autosave", None, "Save the session automatically after every shape "
                                         "step (for recovery after a crash)", checkable=True,
                                         checked=self.autosave is not None)
        self.act_autosave.setEnabled(self.autosave is not None)
        # turned back on: the work done meanwhile is autosaved in a moment (as a canvas edit is), not only after
        # the next step or edit
        self.act_autosave.toggled.connect(lambda on: self._canvas_autosave_timer.start() if on else None)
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

    def _build_toolbar(self) -> None:
        """The toolbar (short labels; the menus carry the full names), with the category box."""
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

    def _build_history_dock(self) -> None:
        """The shape history panel (a dock, hidden until asked for)."""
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

    def _build_menus(self) -> None:
        """The menu bar."""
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
        for a in list(self.tool_actions.values()) + [None, self.act_brush_smaller, self.act_brush_bigger, None,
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

    def _build_controls(self) -> None:
        """The sliders and toggles above the canvas; the canvas beside the 3D viewer."""
        self.brush_slider = self._slider(4, 120, 28, "Eraser and mask brush size in canvas pixels ([ and ])",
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
        for i, (name, s, unit) in enumerate((("Azimuth", self.az_slider, "\u00b0"),
                                              ("Elevation", self.el_slider, "\u00b0"),
                                              ("Eraser/Mask", self.brush_slider, "px"),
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
        # the canvas draws with the sizes the sliders show (its own defaults differ; a saved preference equal to
        # a slider's value, or none in a study window, changes no value, so the slots would never run)
        self._on_brush_size(self.brush_slider.value())
        self._on_smoothing(self.smooth_slider.value())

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

    def _build_status_bar(self) -> None:
        """The status bar's labels and progress bar."""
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
