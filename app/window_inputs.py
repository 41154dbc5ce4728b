"""The main window's geometry inputs: File > Open mesh (an existing mesh made the shape, to edit),
Load point cloud and Clear point cloud (sketch-guided completion), and the up axis they read
files with.
"""

from __future__ import annotations

from pathlib import Path

from .engine import Reply

UP_AXIS_MENU = "Up axis of opened files"
"""File's submenu: the up axis (Y or Z) that Open mesh and Load point cloud read files with."""


class InputsMixin:
    """Meshes and point clouds given to the engine."""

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
        from app.mesh_open import FitProgress, is_mesh_file, open_mesh_job

        if not self._can_step():
            return False
        if self.study.active:  # a study task's shape is sketched, as sessions are not opened during one either
            self.notify("Meshes cannot be opened during a study.")
            return False
        p = Path(path)
        if p.is_dir():
            self.report_error(f"Could not open the mesh: {p} is a folder, not a mesh file; choose a file in it.")
            return False
        if not p.is_file():
            self.report_error(f"Could not open the mesh: {p} does not exist.")
            return False
        if p.suffix.lower() == ".ply" and not is_mesh_file(p):  # as a dropped one is, a PLY of points alone
            self.report_error(f"Could not open the mesh: {p.name} holds points and no faces, a point cloud: "
                              "File > Load point cloud reads it.")
            return False
        progress = FitProgress(self, f"Opening {p.name}", show=self.dialogs, on_cancel=self._mesh_cancelled)
        self._mesh_progress = progress
        job = open_mesh_job(p, self._wrec, progress, "mirror" in self.conditions, steps, up=self.mesh_up)
        self.statusBar().showMessage(f"Opening {p.name}: fitting the shape to it\u2026")
        self.engine.submit("open_mesh", job, channel="shape")
        self._refresh_all()
        return True

    def _mesh_cancelled(self) -> None:
        """The progress dialog's Cancel (or closing the window): said at once, while the worker stops."""
        self.notify("Opening the mesh was cancelled: nothing changed.")

    def _reply_open_mesh(self, r: Reply) -> None:
        progress, self._mesh_progress = getattr(self, "_mesh_progress", None), None
        said = progress is not None and progress.cancelled.is_set()  # Cancel said so already
        if progress is not None:
            progress.close()
        if r.error:
            if r.exc_type == "FitCancelled":
                if not said:
                    self.notify("Opening the mesh was cancelled: nothing changed.")
            else:
                self.report_error(f"Could not open the mesh: {r.error}")
            return
        o = r.value
        first = not self.has_shape
        self._set_shape(o.state)
        size = ""
        if o.height and o.height > 0:
            from app.mesh_open import OriginalSize

            self._original_size = OriginalSize(o.name, float(o.height), self.engine.floor)
            size = (f" It was {o.height:.4g} tall in the file's units and is shown scaled to the modelling size; "
                    f"Export writes it {o.height:.4g} tall again in this session (File > Export options).")
        extra = " Mirror is off: the mesh is not its own mirror image." if o.mirror_off else ""
        if said:  # the fit's last step was done as Cancel was pressed: the shape changed after all
            extra += " (Cancel came after the fit had finished: Undo shape takes the mesh back.)"
        notes = f" ({'; '.join(o.notes)})" if o.notes else ""
        self.notify(f"Opened {o.name}{notes}: the shape matches it at volume IoU {o.iou:.2f} (after "
                    f"{o.state.seconds:.0f} s).{size} Mask (M) a part and redraw it to edit; Undo shape takes it back."
                    f"{extra} "
                    f"Read with {o.up.upper()} up: lying on its side? Undo, choose File > {UP_AXIS_MENU}, open it again.",
                    timeout=12000, toast=False)
        if first:
            self._auto_shadow(False)
        self._request_reference()
        self._autosave()

    # -- point clouds ---------------------------------------------------------------------------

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
        if self.study.active:  # a study task's shape is sketched (meshes and sessions are not opened either)
            self.notify("Point clouds cannot be loaded during a study.")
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
