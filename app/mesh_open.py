"""File > Open mesh: an existing mesh (OBJ, OFF, PLY, STL) as the shape to edit.

The worker reads the file, makes it watertight and normalizes it (``model.shapes.importer.import_mesh``,
as ``data import`` does), turns Mirror off when the mesh is not its own mirror image (``mesh_fit.keeps_mirror``) (unless a study
task fixes Mirror), and fits the session's features to it (``Session.open_mesh``, recorded as a
``mesh`` step). The fit takes tens of seconds on a CPU: a progress dialog shows its steps and can
cancel it, which changes nothing: the import stops between its stages (``import_mesh``'s ``should_stop``), the
fit before its next step, and the dialog closes and says so at once. Nothing here does tensor math; the job only
calls ``model``.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

from PySide6 import QtCore, QtWidgets

from model.shapes.importer import SUPPORTED as MESH_SUFFIXES  # a PLY without faces is a point cloud

MESH_FILTER = "Meshes (" + " ".join(f"*{s}" for s in MESH_SUFFIXES) + ");;All files (*)"
IMPORT_RESOLUTION = 128
"""The watertighting grid of an opened mesh (``model.shapes.importer.import_mesh``'s ``resolution``; ``data
import``'s default): steps per unit of the bounding-box diagonal."""


def is_mesh_file(path: str | Path) -> bool:
    """Whether File > Open mesh (rather than Load point cloud) takes ``path``: an OBJ, OFF or STL, or a
    PLY that declares faces."""
    from model.shapes.importer import ply_has_faces

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".ply":
        return ply_has_faces(p)
    return suffix in MESH_SUFFIXES


@dataclass
class Opened:
    """What the worker returns: the shape state and what to tell the user."""

    state: object  # app.engine.ShapeState
    name: str
    iou: float
    """Volume IoU of the opened shape with the (watertight) mesh."""
    symmetric: float
    """The mesh's volume IoU with its mirror image."""
    mirror_off: bool
    """Mirror was turned off for this mesh."""
    notes: list
    up: str = "y"
    """The up axis the file was read with (File > Up axis of opened files)."""
    height: float | None = None
    """The mesh's height in the file's own units (``import_mesh``'s ``source_height``): the opened shape is
    scaled to the modelling size, and Export writes it this tall again (``OriginalSize``)."""


@dataclass
class OriginalSize:
    """The size of the mesh opened last in this session (File > Open mesh), for Export: ``use`` (on at the open;
    File > Export options turns it off or on) writes the shape ``height`` tall, in the file's own units, in place
    of the kept Export options' height. Never kept between runs; a new or opened session forgets it."""

    name: str
    height: float
    floor: int
    """The engine's stale floor when it was opened: a later New or Open session moves it (``Engine.invalidate``)."""
    use: bool = True


class FitProgress(QtCore.QObject):
    """The fit's progress, from the worker thread to a progress dialog on the GUI thread, and the
    dialog's Cancel back to the worker (``should_stop``). ``on_cancel()`` runs on the GUI thread at the
    first cancel (the window says at once that nothing changed, while the worker stops)."""

    advanced = QtCore.Signal(int, int)

    def __init__(self, parent: QtWidgets.QWidget, title: str, show: bool = True, on_cancel=None):
        super().__init__(parent)
        self.cancelled = threading.Event()
        self.on_cancel = on_cancel
        self.dialog = None
        if show:
            d = QtWidgets.QProgressDialog(f"{title}\nReading the mesh and making it watertight\u2026", "Cancel",
                                          0, 1, parent)
            d.setWindowTitle("Open mesh")
            d.setWindowModality(QtCore.Qt.WindowModality.WindowModal)
            d.setMinimumDuration(0)
            d.setAutoClose(False)
            d.setAutoReset(False)
            d.canceled.connect(self.cancel)
            d.setValue(0)
            d.show()
            self.dialog = d
            self.title = title
        self.advanced.connect(self._show, QtCore.Qt.ConnectionType.QueuedConnection)
        self.last = (0, 0)

    def cancel(self) -> None:
        if self.cancelled.is_set():
            return
        self.cancelled.set()
        self.close()  # at once: the worker stops at its next check (the import's next stage, the fit's next step)
        if self.on_cancel is not None:
            self.on_cancel()

    def should_stop(self) -> bool:
        return self.cancelled.is_set()

    def report(self, step: int, steps: int, _loss: float = 0.0) -> None:
        """Called by the worker after each fit step."""
        self.advanced.emit(int(step), int(steps))

    def _show(self, step: int, steps: int) -> None:
        self.last = (step, steps)
        if self.dialog is not None and not self.cancelled.is_set():
            self.dialog.setMaximum(max(steps, 1))
            self.dialog.setValue(step)
            self.dialog.setLabelText(f"{self.title}\nFitting the shape to the mesh: step {step} of {steps}")

    def close(self) -> None:
        d, self.dialog = self.dialog, None
        if d is not None:
            d.canceled.disconnect(self.cancel)  # a QProgressDialog closed says "canceled": not the user's Cancel
            d.close()
            d.deleteLater()


def open_mesh_job(path: Path, wrec, progress: FitProgress, mirror_fixed: bool, steps: int | None = None,
                  up: str = "y"):
    """The worker's job: import (``up``: the file's up axis, ``"y"`` or ``"z"``), the Mirror decision, the
    recorded fit; returns ``Opened``."""

    def job(holder):
        from app.engine import shape_state
        from model.mesh_fit import FitCancelled, keeps_mirror
        from model.recording import mesh_iou
        from model.shapes.importer import ImportCancelled, import_mesh

        s, rec = holder.session, wrec.recorder
        try:
            mesh, info = import_mesh(path, up=up, resolution=IMPORT_RESOLUTION, outliers="drop",
                                     should_stop=progress.should_stop)
        except ImportCancelled as e:
            raise FitCancelled(str(e)) from None  # the window's one word for a cancelled open
        if progress.should_stop():
            raise FitCancelled("the open was stopped after the import")
        notes = list(info.get("warnings") or [])  # e.g. the few vertices far outside the rest left out
        if info.get("components_dropped"):
            notes.append(f"{info['components_dropped']} tiny separate piece(s) left out")
        keep, sym = keeps_mirror(mesh)
        old = s.mirror
        mirror_off = old is not None and not mirror_fixed and not keep
        if mirror_off:
            s.mirror = None  # the mesh step runs (and is recorded, and replays) with Mirror off
        kw = {"progress": progress.report, "should_stop": progress.should_stop}
        try:
            step = (rec.open_mesh(s, mesh, None, steps, source=path.name, up=up, **kw) if rec is not None
                    else s.open_mesh(mesh, None, steps, **kw))
        except BaseException:
            s.mirror = old  # a cancelled or failed fit changes nothing
            raise
        st = shape_state(s, step, pieces=holder.pieces_wanted)
        return Opened(st, path.name, float(mesh_iou(step.mesh, mesh)), sym, mirror_off, notes, up,
                      info.get("source_height"))

    return job
