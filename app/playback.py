"""Play back a saved session in a window of its own (File > Play back session…): how a shape was
modeled, step by step, from the session file alone (the recorded sketches, masks and meshes; no
network runs, and the window's own session is not touched).

A slider (or Left/Right, Home/End) picks the step; Play steps through them once a second. The left
side shows the sketch the engine got at the step's view (the editing mask of a masked edit tinted
orange), the right side the mesh after the step in a 3D viewer of its own, put at the step's view
(rotate it freely). The label gives the step's number, kind, view, duration and Mirror setting, as
the storyboard does (``model.storyboard``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

PLAY_INTERVAL_MS = 1000


class PlaybackWindow(QtWidgets.QWidget):
    def __init__(self, session_file, parent: QtWidgets.QWidget | None = None):
        """``session_file``: a loaded ``model.recording.SessionFile`` (``load_session``). A file
        without steps is a ValueError, raised before any widget is made; any other failure while the
        window is built takes the half-built window (and its viewer) away before it is raised, so
        that a failed playback leaves nothing attached to ``parent``."""
        steps = session_file.steps
        if not steps:  # before the widget: a child made here would stay with the parent, hidden
            raise ValueError(f"{Path(session_file.path).name} has no steps to play back (it was saved "
                             "before the first shape step)")
        super().__init__(parent, QtCore.Qt.WindowType.Window)
        self.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)  # its viewer and meshes go with it
        self.sf = session_file
        self.steps = steps
        self.viewer = None
        try:
            self._build()
        except BaseException:
            self._discard()
            raise

    def _discard(self) -> None:
        """Undo a construction that failed: the viewer's plotter closed, the widget detached and deleted."""
        if hasattr(self, "timer"):
            self.timer.stop()
        if self.viewer is not None:
            self.viewer.close_viewer()
        self.setParent(None)
        self.deleteLater()

    def _build(self) -> None:
        from model.storyboard import step_meshes, step_views

        from .viewer import MeshViewer

        session_file = self.sf
        self.setWindowTitle(f"Play back {Path(session_file.path).name}")
        self.resize(1000, 560)
        self.sketch_label = QtWidgets.QLabel()
        self.sketch_label.setMinimumSize(256, 256)
        self.sketch_label.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.sketch_label.setStyleSheet("background: white; border: 1px solid #bbb;")
        self.viewer = MeshViewer()
        self.step_label = QtWidgets.QLabel()
        self.slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(0, len(self.steps) - 1)
        self.slider.valueChanged.connect(self.show_step)
        self.play_button = QtWidgets.QPushButton("Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play)
        self.timer = QtCore.QTimer(self, interval=PLAY_INTERVAL_MS)
        self.timer.timeout.connect(self._tick)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(self.sketch_label, 1)
        top.addWidget(self.viewer, 1)
        bar = QtWidgets.QHBoxLayout()
        bar.addWidget(self.play_button)
        bar.addWidget(self.slider, 1)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(top, 1)
        lay.addWidget(self.step_label)
        lay.addLayout(bar)
        for keys, fn in (("Right", lambda: self.slider.setValue(self.slider.value() + 1)),
                         ("Left", lambda: self.slider.setValue(self.slider.value() - 1)),
                         ("Home", lambda: self.slider.setValue(0)),
                         ("End", lambda: self.slider.setValue(self.slider.maximum())),
                         ("Space", self.play_button.toggle)):
            QtGui.QShortcut(QtGui.QKeySequence(keys), self, fn)
        self.views, self.meshes = step_views(self.steps), step_meshes(self.steps)
        self.index = -1
        self.show_step(0)

    def show_step(self, i: int) -> None:
        from model.storyboard import sketch_cell, step_label

        i = int(min(max(i, 0), len(self.steps) - 1))
        if self.slider.value() != i:
            self.slider.setValue(i)  # comes back here
            return
        self.index = i
        step = self.steps[i]
        unreadable, empty = "", f"({step.get('kind', '?')}: no sketch)"
        sketch = mask = None
        # a damaged sketch or mask (``load_session(..., damaged)``) is said and left out, the rest of the step shown
        # (a damaged mask: the sketch without its tint), and the rest of the session plays
        for field in ("sketch", "mask"):
            if step.get(field):
                try:
                    if field == "sketch":
                        sketch = self.sf.sketch(step[field])
                    else:
                        mask = self.sf.mask(step[field])
                except ValueError as e:
                    unreadable += f"  \u2014 {e}"
                    if field == "sketch":
                        empty = "unreadable sketch"
        cell = sketch_cell(sketch, mask, 256, empty)
        rgb = np.ascontiguousarray(cell[..., ::-1])  # OpenCV's BGR -> RGB
        self._cell = QtGui.QImage(rgb.data, 256, 256, rgb.strides[0], QtGui.QImage.Format.Format_RGB888).copy()
        self._fit_sketch()
        text = step_label(i, step) + f"   (step {i + 1} of {len(self.steps)})" + unreadable
        try:
            mesh = self.sf.mesh(self.meshes[i])  # a step that kept the shape (a point cloud set) shows it
        except ValueError as e:
            mesh, text = None, text + f"  \u2014 {e}"
        self.viewer.set_mesh(mesh, "no shape after this step")
        self.viewer.set_view(self.views[i])
        self.step_label.setText(text)

    def _fit_sketch(self) -> None:
        """The step's sketch cell as large as its side of the window (again at every resize: it stayed as large
        as it was first shown, a small square in a maximized window)."""
        cell = getattr(self, "_cell", None)
        if cell is None:
            return
        side = max(256, min(self.sketch_label.width(), self.sketch_label.height()) - 4)
        self.sketch_label.setPixmap(QtGui.QPixmap.fromImage(cell).scaled(
            side, side, QtCore.Qt.AspectRatioMode.KeepAspectRatio, QtCore.Qt.TransformationMode.SmoothTransformation))

    def resizeEvent(self, e: QtGui.QResizeEvent) -> None:
        super().resizeEvent(e)
        self._fit_sketch()

    def _on_play(self, on: bool) -> None:
        self.play_button.setText("Pause" if on else "Play")
        if on:
            if self.index >= len(self.steps) - 1:
                self.slider.setValue(0)
            self.timer.start()
        else:
            self.timer.stop()

    def _tick(self) -> None:
        if self.index >= len(self.steps) - 1:
            self.play_button.setChecked(False)
            return
        self.slider.setValue(self.index + 1)

    def closeEvent(self, e: QtGui.QCloseEvent) -> None:
        self.timer.stop()
        self.viewer.close_viewer()
        super().closeEvent(e)
