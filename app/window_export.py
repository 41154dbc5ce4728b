"""The main window's export: File > Export (a mesh file) and Export options, and the pictures: the
sketch image, the 3D view image and the turntable animation.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
from PySide6 import QtGui, QtWidgets

from model.session import EXPORT_FORMATS, ExportOptions, kept_extents

EXPORT_FILTER = "Wavefront OBJ (*.obj);;Stanford PLY (*.ply);;STL (*.stl);;glTF binary (*.glb)"

TURNTABLE_SIDE = 480
"""The longest side of a turntable animation's frames (px)."""


SHAPE_ROOTS = ("mesh", "first", "reset", "empty", "loaded")
"""Timeline kinds of the states that start a shape anew (``model.session.Session.timeline``)."""


class ExportMixin:
    """Writing the shape and pictures of it to files."""

    def _nothing_to_export(self) -> bool:
        """Whether there is no shape to write (said, before a file name is asked for): none yet, or an empty one
        (a step that found no surface), which the export refused only once the file name was chosen."""
        if not self.ready or not self.has_shape:
            self.notify("There is no shape to export yet.")
            return True
        if self.shape.n_faces == 0:
            self.notify("The shape is empty: there is nothing to export. Draw more clearly and Generate (G) again, "
                        "or Undo shape (Ctrl+Alt+Z) back to the last shape.")
            return True
        return False

    def export_dialog(self) -> None:
        if self._nothing_to_export():
            return
        path, filt = QtWidgets.QFileDialog.getSaveFileName(
            self, "Export the shape", self.prefs.start("export", f"{self.category}.obj"), EXPORT_FILTER)
        if path:
            self.prefs.remember("export", path)
            path = self._with_suffix(path, EXPORT_FORMATS, "." + filt.split("*.")[1].split(")")[0]
                                     if "*." in filt else ".obj")
            if path:
                self.export_to(path)

    def export_to(self, path: str | Path) -> bool:
        """Export the shape to ``path`` as File > Export options say (``self.export_options``)."""
        if self._nothing_to_export():
            return False
        p, (opt, used) = Path(path), self.export_options_in_use
        if opt.resolution:
            self.notify(f"Exporting at {opt.resolution}\u00b3\u2026", toast=False)
        # a call of its own, answered also when stale: an export sent while another was written (one channel: the
        # earlier reply was dropped), or a New session meanwhile, wrote its file, or failed, without a word
        self._call(lambda h: (h.session.export(p, opt), opt, used), self._export_done)
        return True

    @property
    def export_options_in_use(self) -> tuple:
        """``(options, original)``: how Export writes the shape now, the kept Export options with, while this
        session's opened mesh is in use at its own size (``original``, else None), that mesh's height."""
        opt, original = self.export_options, self.original_size
        if original is None or not original.use:
            return opt, None
        return replace(opt, height=original.height), original

    @property
    def original_size(self):
        """The size of the mesh opened in this session (``app.mesh_open.OriginalSize``), or None: none opened, a
        New or Open session since, or the opened mesh undone."""
        o = getattr(self, "_original_size", None)
        if o is None or o.floor != self.engine.floor:
            return None
        line = list(self.shape.timeline) if self.shape is not None else []
        here = next((i for i, t in enumerate(line) if t.get("current")), len(line) - 1)
        # the shape is the opened mesh's, or made from it, when the last state that starts a shape anew at or before
        # the current one is the mesh: Undo shape took it back (Redo brings it and its size back), or a shape
        # sketched anew after that undo (the redo history cleared: no mesh left in it) is not the file's
        roots = [t.get("kind") for t in line[:here + 1] if t.get("kind") in SHAPE_ROOTS]
        if roots and roots[-1] != "mesh":
            return None
        if not roots and any(t.get("kind") == "mesh" for t in line[here + 1:]):
            return None
        return o  # (no root left in a long history: the mesh's steps went past its undo depth)

    def _export_done(self, value, error: str | None) -> None:
        if error:
            self.report_error(f"Could not export: {error}")
        else:
            path, opt, original = value
            glb = Path(path).suffix.lower() == ".glb"
            if original is None:
                how = opt.describe(glb=glb)
            else:
                rest = replace(opt, height=None).describe(glb=glb)
                how = (f"at the size of {original.name}: {original.height:.4g} tall in its units"
                       + (f", taken as {opt.unit} (a .glb is in metres)" if glb else "")
                       + ("" if rest == "as modelled" else f", {rest}"))
            self.notify(f"Saved {path} ({how}).", toast=False)

    def export_options_dialog(self) -> None:
        from .export_options import ExportOptionsDialog

        original = self.original_size
        dlg = ExportOptionsDialog(self.export_options, self, shown_resolution=self.options.resolution,
                                  original=original)
        if dlg.exec() == QtWidgets.QDialog.DialogCode.Accepted:
            if original is not None:
                original.use = dlg.use_original()  # this session only: the kept options stay as they are
            self.set_export_options(dlg.options())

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
        o = self.original_size
        if o is not None and o.use:
            rest = replace(options, height=None).describe()
            self.notify(f"Export: at the size of {o.name}, {o.height:.4g} tall in its units, in this session"
                        + ("" if rest == "as modelled" else f"; {rest}") + ".", toast=False)
        else:
            self.notify(f"Export: {options.describe()}.", toast=False)
        self._refresh_status()  # the size in the status bar is in the export's unit

    def _export_extents(self, st) -> tuple | None:
        """The size of ``st``'s mesh as Export writes it: without the pieces Export options drop (smoothing,
        which moves the surface by a percent or two, left out)."""
        if self.export_options.min_part and st.pieces:
            return kept_extents(st.pieces, self.export_options.min_part)
        return st.extents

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
        """An animated GIF of one turn of the 3D viewer's camera about the shape or the loaded point cloud
        (``MeshViewer.turntable``;
        ``frames``: its default, 36), frames at most ``TURNTABLE_SIDE`` px a side, 3 s a turn, looping;
        written atomically (a name without ``.gif`` gets it)."""
        from PIL import Image

        p = Path(path)
        if p.suffix.lower() != ".gif":
            p = p.with_name(p.name + ".gif")
        if not (self.viewer.shows_mesh or self.viewer.shows_points):  # a loaded point cloud alone turns too
            self.notify("There is no shape to turn yet: draw and Generate (G) first.")
            return False
        if not p.parent.is_dir():
            self.report_error(f"Could not save the turntable animation: the folder {p.parent} does not exist.")
            return False
        if p.is_dir():
            self.report_error(f"Could not save the turntable animation: {p} is a folder; choose a file name.")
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
        if not (self.viewer.shows_mesh or self.viewer.shows_points):  # said before a file name is asked for
            self.save_view_image("")
            return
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
        """What the 3D viewer shows, at its size, as a picture file (a shape or a point cloud; an empty viewer is
        refused, as the turntable is)."""
        if not (self.viewer.shows_mesh or self.viewer.shows_points):
            self.notify("There is no shape in the 3D view yet: draw and Generate (G) first.")
            return False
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
        if p.is_dir():
            self.report_error(f"Could not save the {what} image: {p} is a folder; choose a file name.")
            return False
        # written beside it, then put in its place: a write that fails part way (a full disk), or a type Qt cannot
        # write (which QImage.save finds out only after emptying the file), left a picture of that name empty
        tmp = p.with_name(f".{p.name}.part")
        try:
            if not img.save(str(tmp), p.suffix[1:].lower()):
                raise OSError("")
            os.replace(tmp, p)
        except OSError as e:
            tmp.unlink(missing_ok=True)
            why = e.strerror or "a folder without write permission, a full disk, or an unknown picture type"
            self.report_error(f"Could not save the {what} image to {p}: it cannot be written there ({why}).")
            return False
        self.notify(f"Saved the {what} image to {p}.", toast=False)
        return True
