"""The main window's engine choices and fresh starts: File > Use weights and Use the bundled weights,
Edit > Preferences (device, mesh resolution, torch threads), New session, and switching the
category (both start the session over).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from PySide6 import QtWidgets

from model.shapes import CATEGORIES

from .engine import Reply
from .sessions import SessionOptions, make_factory
from .sketch import SketchHistory

_PREF_WORDS = {"device": "device", "resolution": "mesh resolution"}


def _engine_key(device, resolution) -> dict:
    """A device and a mesh resolution as compared for "used from the next start": the device's name
    lower-cased (None, or empty: the default), the resolution a whole number."""
    dev = str(device).strip().lower() if device else ""
    return {"device": dev or None, "resolution": int(resolution)}


def _with_threads(device_text: str, n: int) -> str:
    """``Session.about``'s device row with its thread count replaced by ``n``."""
    head = device_text.rsplit(", ", 1)[0] if "torch thread" in device_text else device_text
    return f"{head}, {n} torch thread{'s' if n != 1 else ''}"


class WeightsMixin:
    """What the session runs with, and starting it over."""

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
        before = self._work_marker()  # what the question above was about (or found nothing to lose)

        def job(holder):
            from model.session import Session
            from model.weights import load_model

            model, description = load_model(p, device)
            Session(category, model=model)  # refuses a model no session can run (a PIFu baseline's bundle),
            # here, before the app starts over with it
            return str(description.get("category") or "")

        def done(trained_on, error):
            if error:
                self.report_error(f"Could not use the weights {p.name}: {error}")
                return
            # the check took a while: what the user did meanwhile is not lost without a word
            if self.study.active or self.engine.busy_on("shape") or self.engine.busy_on("points"):
                why = "a study task started" if self.study.active else "a step you asked for is running"
                self.notify(f"{p.name} was not used: {why} while it was checked. Choose File > Use weights again "
                            "when it is done.", toast=False)
                return
            if confirm and self._work_changed_since(before) and not self.ask(
                    f"Use {p.name} now? The {self._work_words()} made while it was checked will be lost."):
                self.notify(f"{p.name} was not used; your work is kept.", toast=False)
                return
            self.prefs.set_weights(str(p.resolve()))
            self._sync_prefs()
            unkept = self.prefs.sync()  # (said once per window by _sync_prefs, then hidden by the line below)
            self._use_options(dataclasses.replace(self.options, weights=str(p), random_weights=False))
            what = f" (trained on {trained_on} shapes)" if trained_on else ""
            later = (f" It is used in this run only: {unkept} (start the app with --weights {p} to use it again)."
                     if unkept else "")
            self.notify(f"Using {p.name}{what} for every category (File > Use the bundled weights goes back).{later}",
                        toast=False)

        self._call(job, done)
        return True

    def _work_changed_since(self, marker: tuple) -> bool:
        """Whether there is work now that was not there at ``marker`` (``_work_marker``), compared as
        ``unsaved_since_save`` compares the work with the last save."""
        saved = self._saved_marker
        self._saved_marker = marker
        try:
            return self.unsaved_since_save
        finally:
            self._saved_marker = saved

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
        self._bundle_identity = self._bundle_trained = None  # the new factory reads its bundle anew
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
        """Keep ``engine`` (``PreferencesDialog.engine``) for the next start; the threads are set now, and an engine
        that could not start (its device is not here) starts now with another device."""
        old = self.prefs.engine()
        self.prefs.set_engine(engine["device"], engine["resolution"], engine["threads"])
        self._sync_prefs()
        unkept = self.prefs.sync()  # a next start would not see the choice: said, not "used from the next start"
        # compared with what the running engine was started with (``self.options``: the preferences then, or
        # the command line), not with the last preference: a choice back to the running one needs no restart
        running = _engine_key(self.options.device, self.options.resolution)
        was, now = _engine_key(old["device"], old["resolution"]), _engine_key(engine["device"], engine["resolution"])
        changed = [k for k in ("device", "resolution") if now[k] != was[k]]
        later = [k for k in changed if now[k] != running[k]]
        if (self.engine_state == "unavailable" and now["device"] != running["device"] and not self.study.active
                and self._identity_fn == self._options_identity):
            # the engine did not start (a GPU not here): there is no session to keep, so it starts now with the
            # new choice, the drawing kept (it said "from the next start": the app had to be closed and opened)
            self._bundle_identity = None
            self.options = dataclasses.replace(self.options, device=engine["device"],
                                               resolution=int(engine["resolution"]))
            self.factory = make_factory(self.options)
            self.notify("The engine starts now with the new device…", toast=False)
            self._load_session(self.category)
            if engine["threads"] != old["threads"]:
                self.set_threads(engine["threads"])
            return
        said = []
        if later and unkept:
            flags = " and ".join(f"--{k}" for k in later)
            said.append(f"The new {' and '.join(_PREF_WORDS[k] for k in later)} cannot be kept for the next start "
                        f"of the app: {unkept} (give {flags} on the command line instead).")
        elif later:
            said.append(f"The new {' and '.join(_PREF_WORDS[k] for k in later)} will be used from the next start "
                        "of the app.")
        for k in changed:
            if k not in later:  # e.g. 256 for a try, then back to the 128 the app started with
                said.append(f"The {_PREF_WORDS[k]} is the one in use now "
                            f"({'the default' if running[k] is None else running[k]}).")
        if said:
            self.notify(" ".join(said), toast=False)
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
            self._keep_threads(value)
            self.notify(f"The engine uses {value} torch thread{'s' if value != 1 else ''} now.", toast=False)

        self._call(job, done)

    def _keep_threads(self, n: int) -> None:
        """Keep ``n`` torch threads for the sessions made from now on: a category switch, an opened session
        and File > Use weights make a new one, which set the threads the app started with (the count chosen
        in Edit > Preferences lasted until the next category switch). The factory's network stays loaded."""
        self.options = dataclasses.replace(self.options, threads=n)  # what ``_use_options`` makes its factory with
        base = getattr(self.factory, "unthreaded", self.factory)

        def factory(category: str, base=base):
            from model.session import set_threads

            session = base(category)
            set_threads(n)
            return session

        factory.unthreaded = base
        self.factory = factory

    # -- New session and categories ---------------------------------------------------------------

    def _reset_local(self) -> None:
        self._wheel_timer.stop()
        self._wheel_total = None
        self._scale_sent = None
        self._ref_wanted = None
        self.canvas.preview_zoom = 1.0
        self.drafts.clear()
        self.history = SketchHistory()
        self.underlays = {}
        self.session_file = None
        self._restored_slot = None  # the work restored from it is not this window's any more: it stays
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
        if self.refused_while_opening("File > New starts a new session"):
            return False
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
        if self.refused_while_opening("The category can be switched"):
            return False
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
