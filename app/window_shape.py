"""The main window's shape steps: Generate (first view, refinement, masked edit), the preview of an
edit's region, showing a new shape, the shape history (undo, redo, going to a step), Mirror, and
the global scaling (mouse wheel).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from PySide6 import QtGui, QtWidgets

from model.extract import MIRROR_DEFAULT, MIRRORS, whole_scale

from .engine import Reply, ShapeState, shape_state
from .session_io import sketch_strokes
from .sketch import Sketch, drawing_tip
from .window_engine import _article

WHEEL_FACTOR = 1.1
"""Scale change per wheel notch."""

SCALE_RANGE = (0.3, 3.0)
WHEEL_DEBOUNCE_MS = 200


class ShapeMixin:
    """Shape steps sent to the engine, and their replies."""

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
        if mask is not None and _changed_outside(state, hist.clean, mask):
            tip = ("Only the masked region changed: what you drew or erased outside the mask leaves the shape as it "
                   "was (paint the mask over it too, or clear the mask, Shift+C, and Generate to refine everywhere).")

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
        elif edited and st.edit_cells == 0:  # (was "Edited in 0.9 s", the shape as it was)
            self.notify("Nothing changed: the mask covers no part of the shape, nor of what you drew there, as seen "
                        "from this view. Paint the mask over the part to change and Generate again (Ctrl+Z brings "
                        "this mask back; Undo shape, Ctrl+Alt+Z, takes the step back).")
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

    # -- the shape and its history --------------------------------------------------------------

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
        factor = _scaling_between(self.shape, r.value)
        self._set_shape(r.value)
        # back (or forward) across scale steps: the canvas and the drafts are zoomed with the shape, as the scaling
        # zoomed them, so that they stay on it (a clean canvas then gets the reference sketch at its new size)
        self.history.zoom(factor)
        self.drafts.zoom(factor)
        self.canvas.zoom_stroke(factor)  # a stroke being drawn (Ctrl+Alt+Z with the button down) stays on the shape
        if self._wheel_total is not None:  # a wheel notch not sent yet: previewed from the shape's new size
            self.canvas.preview_zoom = self._wheel_total / max(r.value.scale, 1e-6)
            self.canvas.update()
        views = f"{r.value.n_views} view{'s' if r.value.n_views != 1 else ''}"
        here = next((i for i, e in enumerate(r.value.timeline) if e["current"]), None)
        what = f"Went to shape step {here}" if r.kind == "goto" and here is not None else f"Shape {r.kind} done"
        self.notify(f"{what}: {views}.", toast=False)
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
        if self.canvas.dragging:  # the stroke's points so far lie on the shape at its size now
            self.notify("Finish the stroke first: the wheel scales the shape once the mouse button is up.", toast=False)
            return
        total = float(np.clip(self._scale_ahead() * WHEEL_FACTOR ** steps, *SCALE_RANGE))
        self._wheel_total = total
        self.canvas.preview_zoom = total / max(self.shape.scale, 1e-6)
        self.canvas.update()
        self._wheel_timer.start()
        if self.engine.sync:
            self._wheel_timer.stop()
            self._send_scale()

    def _scale_ahead(self) -> float:
        """The scale the shape is going to: the wheel's total not sent yet, else the one a scale step now running
        was sent with (a notch turned meanwhile goes on from it, not from the shape's scale before the step:
        it was lost), else the shape's."""
        if self._wheel_total is not None:
            return self._wheel_total
        gen, total = getattr(self, "_scale_sent", None) or (None, None)
        if gen is not None and self.engine.latest.get("shape") == gen and self.engine.busy_on("shape"):
            return total
        return self.shape.scale

    def reset_scale(self) -> None:
        """Back to the generated size (scale 1), like the wheel; says so when it is already."""
        if self.canvas.dragging:  # as the wheel: the stroke's points so far lie on the shape at its size now
            self.notify("Finish the stroke first: the shape is scaled once the mouse button is up.", toast=False)
            return
        if self.has_shape and abs(self._scale_ahead() - 1.0) < 1e-6:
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
        # turn and pull the shape towards its own rendering. With a mask painted the strokes are a masked edit
        # still to generate (G): sent unmasked they would change the shape outside the mask, so the step scales
        # the shape alone and they stay on the canvas, scaled with it (``_reply_scale``).
        masked = state.has_mask
        zoomed = state.zoomed(factor).engine_image(self.category) if self.history.dirty and not masked else None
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

        self._pending_scale = (self.history, state, sketch is None and masked, sketch is not None)
        self._scale_sent = (self.engine.submit("scale", job, channel="shape"), total)

    def _reply_scale(self, r: Reply) -> None:
        if self._wheel_total is None:
            self.canvas.preview_zoom = 1.0
        if r.error:
            self.canvas.preview_zoom = 1.0
            self.report_error(f"Scaling failed: {r.error}")
            return
        st, ref, key, factor = r.value
        before = self.shape
        self._set_shape(st)
        hist, sent, held, with_sketch = getattr(self, "_pending_scale", (None, None, False, False))
        if with_sketch and hist is not self.history:  # the canvas turned to another view during the step: the
            hist.mark_clean(sent)  # strokes sent are in the shape now, not a draft to generate again
            self.drafts.discard_clean()
        self.drafts.zoom(factor)  # the strokes kept at other views, drawn on the shape at its old size
        if hist is not self.history:  # the view turned during the step: the canvas there (a draft restored, strokes
            self.history.zoom(factor)  # drawn since) lies on the shape at its old size too
        if hist is not self.history or (ref is not None and key == self.key):
            self.canvas.zoom_stroke(factor)  # a stroke being drawn meanwhile, zoomed with the canvas's strokes
        if ref is not None and key == self.key and hist is self.history:
            cur = hist.current
            # the sketch went into the shape with the scaling: the canvas becomes the fresh
            # reference sketch (strokes drawn since the request stay, scaled, on top)
            new = Sketch(base=np.asarray(ref.sketch, np.float32), base_kind="reference",
                         mask=tuple(m.scaled(factor) for m in cur.mask))
            if not held:
                kept = () if cur is sent else cur.ink[len(sent.ink):]
            else:  # a masked edit's strokes were not sent: they stay on the canvas to generate, scaled with it
                kept = _pending_ink(cur, hist.clean)
            # the canvas of the scaled shape starts over: an undo must not bring back the drawing at the
            # old size as strokes to generate from (Ctrl+Alt+Z takes the scaling itself back)
            hist.restart(new)
            if kept is None:  # not strokes on top of what was generated from: the canvas as the wheel showed it
                hist.push(cur.zoomed(factor))
            elif kept:
                hist.push(dataclasses.replace(new, ink=tuple(s.scaled(factor) for s in kept)))
        if self._wheel_total is not None:
            self.canvas.preview_zoom = self._wheel_total / max(st.scale, 1e-6)
        self.notify(f"Scale {st.scale:.2f}." + _cut_off_note(before, st), toast=False)
        self._refresh_all()
        self._autosave()


def _cut_off_note(before, after) -> str:
    """What a scaling up says when the shape before it, grown by as much, would pass the faces of the cube the
    feature tensor covers: the parts beyond are cut off there, so the shape stops growing whole."""
    if before is None or after.scale <= before.scale + 1e-9:
        return ""
    limit = whole_scale(before.mesh.vertices, before.scale) if before.mesh is not None else None
    if limit is None or after.scale <= limit * 1.001:
        return ""
    return (f" The shape no longer fits the modelling space: past scale {limit:.2f} its parts beyond the space's "
            f"edges are cut off. Scroll back (or Ctrl+Alt+Z) to keep it whole.")


OUTSIDE_MASK_PX = 20
"""A masked edit says that strokes outside the mask change nothing when more pixels than this changed there."""


def _changed_outside(state: Sketch, clean: Sketch | None, mask: np.ndarray) -> bool:
    """Whether the canvas ``state`` differs from ``clean`` (what the shape was generated from, or the reference
    sketch) by more than ``OUTSIDE_MASK_PX`` pixels away from the edit ``mask`` (grown by 4 px): strokes drawn or
    erased there, which a masked edit does not use (features outside the mask are copied)."""
    clean = clean if clean is not None else Sketch()
    if state.base_kind == "reference" and clean.base is not state.base:
        # the engine's reference sketch came after the clean state (it arrived while the user drew, or R): the
        # shape's own lines, not the user's changes
        clean = dataclasses.replace(clean, base=state.base, base_kind="reference")
    changed = (state.raster() > 0) != (clean.raster() > 0)
    near = cv2.dilate(np.asarray(mask, np.uint8), np.ones((9, 9), np.uint8)) > 0
    return int((changed & ~near).sum()) > OUTSIDE_MASK_PX


def _pending_ink(state: Sketch, clean: Sketch) -> tuple | None:
    """The strokes of ``state`` drawn on top of ``clean`` (what the shape was generated from, or the engine's
    reference sketch): ``state``'s ink after ``clean``'s, with the same base; None when ``state`` is not
    ``clean`` with strokes added (e.g. undone past it, or a loaded image)."""
    n, a, b = len(clean.ink), state.base, clean.base
    same_base = a is b or (a is not None and b is not None and np.array_equal(a, b))
    if not same_base or len(state.ink) < n or any(s is not c for s, c in zip(state.ink, clean.ink)):
        return None
    return state.ink[n:]


def _scaling_between(old: ShapeState | None, new: ShapeState) -> float:
    """The zoom of the shape's scale steps between two states of one shape history (an undo, a redo, a go to
    a step): the product of the scale changes of the "scale" steps passed, inverted going back. Other steps
    that set the scale (an opened mesh, at its own size) replace the shape rather than resample it: no zoom."""
    tl = new.timeline
    if old is None or len(old.timeline) != len(tl):
        return 1.0
    a = next((i for i, e in enumerate(old.timeline) if e["current"]), None)
    b = next((i for i, e in enumerate(tl) if e["current"]), None)
    if a is None or b is None or a == b:
        return 1.0
    f = 1.0
    for i in range(min(a, b) + 1, max(a, b) + 1):
        if tl[i]["kind"] == "scale":
            f *= tl[i]["scale"] / max(tl[i - 1]["scale"], 1e-6)
    if abs(f - 1.0) < 1e-9:  # there and back again: nothing to zoom (nor the canvas's undo history to drop)
        return 1.0
    return f if b > a else 1.0 / f


def _timeline_text(e: dict) -> str:
    """One entry of the shape history (``Session.timeline``) in words."""
    at = f" at {e['view'][0]:g}\u00b0, {e['view'][1]:g}\u00b0" if e.get("view") else ""
    views = f" \u00b7 {e['n_views']} view{'s' if e['n_views'] != 1 else ''}" if e["n_views"] else ""
    text = {"empty": "No shape", "first": f"First sketch{at}", "refine": f"Refined{at}", "edit": f"Edited{at}",
            "scale": f"Scaled to {e['scale']:.2f}" + (f" with a sketch{at}" if at else ""),
            "mirror": f"Mirror {'on' if e.get('mirror') else 'off'}", "loaded": "Opened", "mesh": "Opened a mesh"}.get(e["kind"], e["kind"])
    return text + (views if e["kind"] != "mesh" else "")
