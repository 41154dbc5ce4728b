"""The main window's canvas view: turning it (sliders, right-drag, arrow keys), locking it, the
3D viewer's options, the cue points at the view, View's lists of kept drafts and sketched views,
and the reference sketch of the shape at the view (the canvas's base layer).
"""

from __future__ import annotations

import numpy as np
from PySide6 import QtWidgets

from model.cameras import UI_ELEVATION_RANGE, View, project

from .engine import Reply
from .sketch import SketchHistory, view_key

START_VIEW = View(30.0, 15.0)

DRAG_DEG_PER_PX = (0.5, 0.3)
"""Right-drag: degrees of azimuth and elevation per logical pixel."""


class ViewMixin:
    """The view the canvas draws at, and what follows it."""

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
        dragging = self.canvas.dragging  # a stroke or lasso drawn, the selection or the photo moved
        if not dragging and key == self.key:
            return True
        if dragging:
            # (the status bar only: a message on the canvas would cover the stroke being drawn); a move of the
            # selection or the photo would be lost with the canvas it was on
            what = "stroke" if self.canvas.drawing else "move"
            self.notify(f"Finish the {what} first: the view turns once the mouse button is up.", toast=False)
            return False
        if self.history.dirty:
            self.drafts.keep(self.key, self.history)  # (a draft once Generate's reply has marked what it used)
            self.notify(self._left_strokes_text())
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
            self._draft_restored()  # (the reference sketch under them: the current shape's)
        else:
            self.history = SketchHistory()
            if self.has_shape:
                self._request_reference()
        if self.has_shape:
            self._rotated_since_first = True
        self._apply_view()
        self._refresh_all()
        return True

    def _left_strokes_text(self) -> str:
        """What becomes of the new strokes of the view the canvas leaves: a Generate that is running from them
        takes them into the shape (its reply marks them generated and no draft is kept; only strokes drawn since
        the Generate stay a draft), others are kept as a draft of that view."""
        where = self._view_text(self.key)
        kept = "come back to that view to continue them (View > Kept drafts)."
        hist, used = getattr(self, "_pending_generate", (None, None, False, ""))[:2]
        if "generate" not in self.engine.pending_kinds("shape") or hist is not self.history:
            cur = self.history.current
            if cur.has_mask:  # (was "Your strokes ... are kept": a mask painted to edit from another view)
                clean = self.history.clean
                drawn = cur.ink != (clean.ink if clean is not None else ())  # strokes since the last Generate
                what, verb = ("mask and strokes", "are") if drawn else ("mask", "is")
                return (f"Your {what} at {where} {verb} kept with that view: a mask edits the shape as seen from the "
                        "view it was painted at, so come back to that view (View > Kept drafts) to draw the edit.")
            return f"Your strokes at {where} are kept: {kept}"
        if self.history.current is used:
            return f"Your strokes at {where} are being generated: they will be part of the shape."
        return (f"Your strokes at {where} are being generated and will be part of the shape; those drawn since "
                f"Generate are kept: {kept}")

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

    def _update_cue(self) -> None:
        st = self.shape
        if st is None or st.n_views == 0 or len(st.points) == 0:
            self.canvas.set_cue(None)
            return
        rows, cols, depth = project(st.points, self.view)
        self.canvas.set_cue(rows, cols, depth, st.colors)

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
        # (the arrow keys' actions stay enabled: pressed, ``set_view`` says the view is locked and how to unlock it;
        # disabled, they did nothing without a word)
        self.notify("View locked." if locked else "View unlocked.", toast=False)
        self.canvas.update()

    # -- View > Kept drafts and Sketched views ----------------------------------------------------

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

    # -- reference sketches --------------------------------------------------------------------

    def refresh_reference(self) -> None:
        if not self.has_shape:
            self.notify("There is no shape yet: draw and press Generate (G) first.")
            return
        self._reference_asked_by_user()  # (the reference sketch goes onto whatever the canvas holds)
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
            if key == self.key and not self._reference_arrived(ref.sketch):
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
