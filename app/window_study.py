"""The main window's side of study mode (``app.study`` drives it): a task's conditions, its fresh
session, and saving a finished task.
"""

from __future__ import annotations

from pathlib import Path

from .engine import Reply
from .sketch import view_key
from .window_engine import _about_rows, _article
from .window_view import START_VIEW


class StudyMixin:
    """What the study controller asks of the window."""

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
