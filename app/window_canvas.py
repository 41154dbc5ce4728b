"""The main window's canvas editing: the drawing tools, strokes, the selection, clearing and the
mask, undo and redo of canvas edits, loading a sketch image, the reference photos (shown under
the strokes, never given to the model), and the pen, brush and smoothing sliders.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from .sketch import Sketch, Stroke, Tool, load_sketch_image
from .underlay import DEFAULT_OPACITY, Underlay, load_underlay_image

DUPLICATE_OFFSET = (12 / 256, 12 / 256)
"""Where Duplicate selection puts the copy (normalized: 12 pixels right and down at 256)."""

SKETCH_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
IMAGE_FILTER = "Sketch images (" + " ".join(f"*{s}" for s in SKETCH_SUFFIXES) + ");;All files (*)"

PHOTO_COVERAGE = 0.2
"""A loaded sketch image whose binarized ink covers more than this fraction of its square (before
thin lines are made of thick ones) is said to look like a photo (line drawings cover a few percent)."""


class CanvasMixin:
    """Editing the sketch on the canvas, and the view's reference photo."""

    def set_tool(self, tool: Tool) -> None:
        self.canvas.tool = tool
        self.act_adjust_photo.setChecked(False)
        if tool is Tool.SELECT:
            self.canvas.set_tool_cursor(QtCore.Qt.CursorShape.CrossCursor)
        else:
            self.canvas.set_selection(None)
            self.canvas.set_tool_cursor(None)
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

    def _opening(self) -> bool:
        """Whether File > Open (or Recover autosave) is replaying a session now: its canvas takes this one's place
        once it has opened, so an edit of the canvas made meanwhile would be lost without a word. It is refused,
        and said (the canvas shows what it held); returns True then."""
        pending = getattr(self, "_pending_open", None)
        if pending is None:
            return False
        p = Path(pending[0])
        name = p.parent.name if p.name == "session.json" else p.name
        self.notify(f"Still opening {name}\u2026 Its canvas takes this one's place once it has opened, so nothing "
                    "is drawn or changed on the canvas until then: draw again when it has opened.", toast=False)
        self._refresh_all()  # (a stroke just drawn goes from the canvas)
        return True

    def _on_stroke(self, stroke: Stroke) -> None:
        if self._opening():
            return
        cur = self.history.current
        if stroke.tool is Tool.ERASER and cur.base is None and not any(s.tool.adds for s in cur.ink):
            # nothing drawn to erase: kept, the stroke would be an undo step that does nothing and make the empty
            # canvas hold "strokes" (a kept draft of nothing when the view turns, work to save)
            self.notify("Nothing to erase: the canvas has no strokes.")
            return
        if stroke.tool in (Tool.UNMASK, Tool.UNMASK_AREA) and not any(m.tool.adds for m in cur.mask):
            self.notify("Nothing to remove: the canvas has no editing mask (Shift takes away from the mask).")
            return
        self._set_sketch(cur.add(stroke))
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
        cur = self.history.current
        if not cur.has_ink and not any(s.tool.adds for s in cur.ink):  # (strokes moved past the edge: selectable)
            self.notify("Nothing is drawn yet: there is nothing to select.")
            return
        # the canvas and every stroke's points: a stroke drawn on past the canvas's edge is taken whole (a lasso
        # along the edge cut it there into pixels, and moving the drawing, e.g. to centre it, lost what lay past it)
        xs, ys = [0.0, 1.0], [0.0, 1.0]
        for s in cur.ink:
            xs += [x for x, _ in s.points]
            ys += [y for _, y in s.points]
        # (a point on the lasso is inside it; the lasso's middle stays the canvas's, which H mirrors about and
        # the wheel scales about)
        x0, y0 = min(min(xs), 1.0 - max(xs)), min(min(ys), 1.0 - max(ys))
        x1, y1 = 1.0 - x0, 1.0 - y0
        self._on_selection_made(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    def edit_selection(self, op: str, offset: tuple[float, float] | None = None, factor: float = 1.0) -> None:
        """Move (by ``offset``), duplicate (the copy ``DUPLICATE_OFFSET`` away unless ``offset``
        says), delete, flip or scale (by ``factor``) the selected part of the drawing: one undoable
        canvas edit, the selection following the part (``Sketch.edit_selection``)."""
        if self._opening():
            return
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

    # -- the reference sketch arriving: a kept draft back at its view, the user's own drawing -------------

    def _draft_restored(self) -> None:
        """(``set_view``) A kept draft became the canvas: ask for the current shape's reference sketch at its view,
        which takes the place of the one the draft was drawn over (``_reference_arrived``)."""
        self._ref_for = self.history if self.has_shape else None
        if self._ref_for is not None:
            self._request_reference()

    def _reference_asked_by_user(self) -> None:
        """(``refresh_reference``) R: the reference sketch that comes goes onto whatever the canvas holds."""
        self._ref_for = "user"

    def _reference_arrived(self, sketch) -> bool:
        """The reference sketch at the current view arrived (``_reply_reference``). Asked for a restored draft:
        every state of the draft drawn over an engine's reference sketch gets this one, the strokes kept
        (``SketchHistory.refresh_reference``), and the user is told when it changed; a draft over its own
        drawing (a loaded image, pixels moved) or over nothing keeps it. Asked by itself (a new view, a shape
        step), it leaves a drawing of the user's not generated yet (a loaded image, moved pixels) where it is, and
        says so. Returns whether it dealt with the reply (the caller then puts nothing on the canvas); asked with
        R, it does not."""
        asked, self._ref_for = getattr(self, "_ref_for", None), None
        h = self.history
        if isinstance(asked, str):
            return False
        if asked is not h:  # by itself (or for a draft no longer shown)
            if h.dirty and h.current.base_kind == "image":
                self.notify(f"The shape's reference sketch at {self._view_text(self.key)} came; your own drawing "
                            "stays (R puts the reference sketch in its place).", toast=False)
                return True
            return False
        if self.engine.busy_on("shape"):
            # a shape step asked for since (Generate pressed at once): asked again, the reply comes after the step's,
            # from the shape it makes (the step's own bookkeeping holds this draft's states: not changed under it)
            self._ref_for = h
            self._request_reference()
            return True
        if h.refresh_reference(np.asarray(sketch, np.float32)):
            self._refresh_all()
            where = self._view_text(self.key)
            if h.current.base_kind == "reference":
                self.notify(f"Restored your strokes at {where}. The shape has changed since you drew them: the "
                            "reference sketch under them is the current shape's.")
            else:  # the canvas holds the user's own drawing (loaded, or the old reference's pixels moved): kept
                self.notify(f"Restored your strokes at {where}. The shape has changed since you drew them; your "
                            "drawing here stays as it is (R puts the current shape's reference sketch under the "
                            "strokes instead).")
        return True

    # -- clearing, the mask, undo and redo, sketch images -------------------------------------------

    def clear_canvas(self) -> None:
        if self._opening():
            return
        cur = self.history.current
        if cur.base is None and not cur.ink:  # nothing to clear: say so, and where the mask goes
            self.notify("The sketch is empty; Clear mask (Shift+C) removes the editing mask." if cur.mask
                        else "The sketch is already empty.")
            return
        self._set_sketch(cur.cleared())
        self._log("clear")
        self.notify("Canvas cleared (Ctrl+Z brings it back).")

    def clear_mask(self) -> None:
        if self._opening():
            return
        if not self.history.current.mask:  # said, not done without a word
            self.notify("There is no editing mask to clear (the mask brush, M, paints one).")
            return
        self._set_sketch(self.history.current.mask_cleared())
        self._log("clear_mask")

    def invert_mask(self) -> None:
        if self._opening():
            return
        cur = self.history.current
        self._set_sketch(cur.mask_inverted())
        self._log("invert_mask")
        self.notify("Mask inverted: the edit changes everything but the region painted before (Ctrl+Z undoes)."
                    if cur.has_mask else "Mask inverted: the whole canvas is masked.", toast=False)

    def undo_stroke(self) -> None:
        if self._opening():
            return
        if self.history.can_undo:
            self.history.undo()
            self._log("undo_stroke")
            self._refresh_all()
            self._canvas_autosave_timer.start()

    def redo_stroke(self) -> None:
        if self._opening():
            return
        if self.history.can_redo:
            self.history.redo()
            self._log("redo_stroke")
            self._refresh_all()
            self._canvas_autosave_timer.start()

    def load_sketch_dialog(self) -> None:
        path = self._open_dialog("Load a sketch image", "sketch", IMAGE_FILTER)
        if path:
            self.load_sketch(path)

    def load_sketch(self, path: str | Path) -> bool:
        """Put a sketch image on the canvas (replacing its ink; undoable). A file that is not a
        readable sketch leaves the canvas unchanged and says why."""
        if self._opening():
            return False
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
        if self._opening():
            return False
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
            self.canvas.set_tool_cursor(QtCore.Qt.CursorShape.CrossCursor)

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
        if self._opening():
            return
        u = self.underlays.pop(self.key, None)
        if u is not None:
            self._photo_changed("remove_photo")
            self.notify(f"Removed the reference photo {u.name} (File > Load reference photo brings one back).")

    # -- the brush and smoothing sliders ---------------------------------------------------

    def _on_brush_size(self, v: int) -> None:
        self.canvas.brush_px = float(v)
        self._update_slider_label(self.brush_slider)
        self.canvas.update()  # the brush's ring under the mouse (Shift+[ / Shift+] while it hovers)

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
