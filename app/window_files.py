"""The main window's session files: Save and Open session, autosave and crash recovery, Open recent,
Play back session, what work is unsaved (the title's mark, the questions before discarding it),
and files dropped on the window.
"""

from __future__ import annotations

import logging
import time
import types
from pathlib import Path

from PySide6 import QtCore, QtGui, QtWidgets
from shiboken6 import isValid

from model.cameras import View
from model.recording import (
    RULE_KEYS,
    Recorder,
    SessionFileError,
    describe_weights,
    engine_settings,
    load_session,
    recorded_bf16,
    replay_steps,
    resume_start,
    weights_identity,
)

from .engine import Reply, shape_state
from .session_io import canvas_snapshot, salvage
from .sketch import SketchHistory
from .window_canvas import SKETCH_SUFFIXES

log = logging.getLogger("app.main_window")  # the window's log: one name for all its parts

SESSION_OPEN_FILTER = "GA-Sketching sessions (session.json *.zip);;All files (*)"
SESSION_SAVE_FILTER = "Session folder (*);;Session archive (*.zip)"


def _session_path(path: str | Path) -> Path:
    """The session a path names: a folder session's ``session.json`` names its folder."""
    p = Path(path)
    return p.parent if p.name == "session.json" else p


def _name(path: str | Path) -> str:
    """A session's name for messages (its folder's, not "session.json")."""
    return _session_path(path).name


def _steps_words(steps: int) -> str:
    return f"{steps} shape step{'s' if steps != 1 else ''}" if steps else "sketches, no shape yet"


def _autosave_label(c) -> str:
    """An autosave (``model.recording.Crashed``) as File > Recover autosave lists it: when it was last saved (this
    computer's clock), its category and what it holds."""
    when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(c.mtime)) if c.mtime else _local_time(c.modified)
    return f"{when}  \u2013  {c.category or '?'}, {_steps_words(c.steps)}"


def _local_time(stamp: str) -> str:
    """A recorded UTC time (``2025-03-01T10:15:00.123Z``) as this computer's clock shows it, to the minute
    (the raw text was UTC, hours off the user's clock); the text as it is when it is not such a time."""
    from datetime import datetime

    try:
        return datetime.fromisoformat(str(stamp).replace("Z", "+00:00")).astimezone().strftime("%Y-%m-%d %H:%M")
    except (ValueError, OverflowError, OSError):
        return str(stamp)



def _recorder(wrec, category: str) -> Recorder:
    """The window's recording (in the worker). With no model loaded (the app opens without weights, and the canvas
    works) there is none: the drawing is saved and autosaved all the same, in a recording without steps (a model
    loaded later carries it on: switch_category)."""
    if wrec.recorder is None:
        wrec.recorder = Recorder(category, weights_identity(kind="unknown"))
    return wrec.recorder

class FilesMixin:
    """Session files, autosave, recovery, and dropped files."""

    def _canvas_snapshot(self) -> tuple[dict, dict]:
        return canvas_snapshot(self.key, self.history, self.drafts, self.underlays.values())

    def save_session(self) -> None:
        """Save to the session file the work came from or was last saved to; the first time, ask where."""
        if self.session_file is not None and self._can_file:
            self.save_session_to(self.session_file)
        else:
            self.save_session_dialog()

    @property
    def _can_file(self) -> bool:
        """Whether sessions can be saved, opened and recovered now: with a model, or with none (the app opened
        without weights still lets you draw: the drawing is saved in a session without steps, which opens without
        a model), not while one loads."""
        return self.engine_state != "loading"

    def save_session_dialog(self) -> None:
        if not self._can_file:
            self.notify(self._unavailable_text())
            return
        path, filt = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save the session", self.prefs.start("session", f"{self.category}-session"), SESSION_SAVE_FILTER)
        if path:
            self.prefs.remember("session", path)
            if "zip" in filt:
                path = self._with_suffix(path, {".zip"}, ".zip")
            if path:
                self.save_session_to(path)

    def save_session_to(self, path: str | Path) -> bool:
        """Save the recording and the canvas to ``path`` (a folder; ``.zip``: one archive), in the
        worker, after the steps already asked for."""
        if not self._can_file:
            self.notify(self._unavailable_text())
            return False
        if self._pending_open is not None:  # (its replay would have put the opened steps beside this canvas)
            self.notify(f"Still opening {_name(self._pending_open[0])}\u2026 Save once it has opened.")
            return False
        if self._over_damaged(path):
            return False
        if self.autosave is not None and self.autosave.slot_of(path) is not None:
            # (the app removes what is there: a restored autosave's folder once this window's holds the work, and
            # at start every folder of it that holds no autosave; a session saved there went with it)
            self.report_error(f"Not saved: {path} is inside the autosave folder ({self.autosave.root}), which the app "
                              "clears out by itself. Save the session somewhere else.")
            return False
        # a step pressed just before Save: its reply marks its strokes generated before the canvas is taken (else
        # the file held them as new ones, beside the step that used them), as quitting waits for it
        self.finish_shape_step(lambda: (self.statusBar().showMessage("Saving after the step that is running\u2026"),
                                        self.statusBar().repaint()))
        canvas, images = self._canvas_snapshot()
        p, wrec, marker, cat = Path(path), self._wrec, self._work_marker(), self.category

        def job(holder):
            return _recorder(wrec, cat).save(p, canvas, images), len(wrec.recorder), marker

        self.engine.submit("save", job, channel="save")
        return True

    def refused_while_opening(self, what: str) -> bool:
        """Whether File > New or a category switch (``what`` it does, said) is refused, and said so: File > Open
        replays a session, in the worker, and puts the opened session's recording in place, so a reset or switch
        now was recorded on top of the opened steps (and the window showed them as a new or other session)."""
        if self._pending_open is None:
            return False
        self.notify(f"Still opening {_name(self._pending_open[0])}\u2026 {what} once it has opened.", toast=False)
        return True

    def _over_damaged(self, path: str | Path) -> bool:
        """Whether a save to ``path`` is refused: it is the session opened with damaged files left out (saving over
        it would lose for good what they still hold); with dialogs the user may say to save over it anyway."""
        src = self._damaged_source
        try:
            same = src is not None and _session_path(path).resolve() == src.resolve()
        except OSError:
            same = False
        if not same:
            return False
        text = (f"{src} has damaged files that were left out when it was opened; saving over it loses them and the "
                "steps after them for good.")
        if self.dialogs and self.ask(f"{text} Save over it anyway?"):
            self._damaged_source = None
            return False
        self.notify(f"Not saved: {text} Save session as\u2026 a new name.", toast=False)
        return True

    def _reply_save(self, r: Reply) -> None:
        if r.error:
            self.report_error(f"Could not save the session: {r.error}")
        else:
            path, n, self._saved_marker = r.value
            self.session_file = Path(path)
            self.notify(f"Saved the session ({n} step{'s' if n != 1 else ''}) to {path}.", toast=False)
            self.prefs.add_recent(path)
            self._sync_prefs()
            self._refresh_title()

    def _autosave(self) -> None:
        """Autosave the recording and the canvas (in the worker; see ``AutosaveStore.save``)."""
        if self.autosave is None or not self.act_autosave.isChecked():
            return
        if self._pending_open is not None:
            # File > Open replays another session: its recording replaces this one's in the worker before the
            # window shows its canvas, so an autosave now could put the opened steps beside this canvas; the open's
            # reply autosaves (and a failed open's canvas is autosaved once this timer runs out)
            self._canvas_autosave_timer.start()
            return
        self._canvas_autosave_timer.stop()
        canvas, images = self._canvas_snapshot()
        store, wrec, work, cat = self.autosave, self._wrec, self.unsaved_work, self.category
        taken = self._restored_slot  # discarded once this autosave holds its work

        def job(holder):
            rec = _recorder(wrec, cat) if work else wrec.recorder
            if rec is None or not (len(rec) or work):  # nothing drawn, loaded or generated yet
                return None
            return store.save(rec, canvas, images), taken

        self.engine.submit("autosave", job, channel="autosave")

    def _reply_autosave(self, r: Reply) -> None:
        first = r.error and not self._autosave_failed
        self._autosave_failed = r.error or ""
        if first:  # the first of a run of failures gets a message box: a crash now would lose the work
            self.report_error(f"Autosave failed: {r.error}. Until it works again a crash loses the work since the "
                              "last autosave: save the session (File > Save session as, to another drive if this "
                              "one is full).")
        elif r.error:
            self.last_error = f"Autosave failed: {r.error}"
            self.notify(self.last_error, toast=False)
        elif r.value is not None and r.value[1] is not None and r.value[1] == self._restored_slot:
            self._restored_slot = None
            if self.autosave is not None:
                self.autosave.discard(r.value[1])  # a restored autosave: this window's own holds its work now

    def open_session_dialog(self) -> None:
        path = self._open_dialog("Open a session", "session", SESSION_OPEN_FILTER)
        if path:
            self.open_session(path)

    def open_session(self, path: str | Path, confirm: bool = True, restored_slot: Path | None = None) -> bool:
        """Open a session file and continue it: validate it here (a corrupt file, a missing image
        or a newer format is a clear error and changes nothing), then replay its steps in the
        worker into a fresh session from the factory; only when that worked are the session, the
        recording and the canvas replaced. Returns whether the replay was started."""
        if not self.ready and not self._sketches_only(path):
            # (said only that generation is unavailable, not that the session was not opened)
            self.report_error(f"{_name(path)} was not opened: its steps are replayed by the model. "
                              f"{self._unavailable_text()} File > Play back session shows it without the model.")
            return False
        if self.study.active:
            self.notify("Sessions cannot be opened during a study.")
            return False
        if self._pending_open is not None:  # (not "the last step": the user asked for no step)
            self.notify(f"Still opening {_name(self._pending_open[0])}\u2026 Open another session once it has opened.")
            return False
        if self.engine.busy_on("shape"):
            self.notify("Still working on the last step\u2026")
            return False
        try:
            damaged: list = []
            sf = load_session(path, damaged)  # a damaged image or two: the rest opens (salvage), and is said
            start = resume_start(sf.doc)
            saved = salvage(sf, damaged, start)
            sf, canvas, photos, left_out = saved.session, saved.canvas, saved.photos, saved.left_out
        except (SessionFileError, ValueError) as e:
            self.report_error(f"Could not open the session: {e}")
            if restored_slot is not None and self.autosave is not None:
                self.autosave.forget(restored_slot)
            return False
        in_autosave = self.autosave is not None and self.autosave.slot_of(path) is not None
        if in_autosave and restored_slot is None:
            # an autosave opened by hand (its folder is named in docs/user_study.md): restored as Recover autosave
            # restores one, as this window's unsaved work, not as a file of the user's that Save would write into
            # the autosave folder, which is pruned (when no running instance's, it goes once this window's holds it)
            slot = self.autosave.slot_of(path)
            restored_slot = None if self.autosave.running(slot) else slot
        what = (f"Open {_name(path)}?" if restored_slot is None and not in_autosave
                else "Restore the autosaved session?")
        if confirm and self.unsaved_since_save and not self.ask(
                f"{what} The current {self._work_words()} that are not saved will be lost."):
            return False
        factory, wrec, ident = self.factory, self._wrec, self._identity_fn
        self._pending_open = (Path(path), canvas, restored_slot, photos, in_autosave, left_out)
        if not self.ready:  # sketches only (_sketches_only): nothing to replay, nothing the model must do

            def sketches(holder):
                wrec.recorder = sf.recorder()
                return None, sf.doc.get("final_category") or sf.doc["category"], [], 0

            self.engine.submit("open", sketches, channel="open")
            return True

        def job(holder):
            t0 = time.perf_counter()
            # fresh sessions: the old one is untouched; a closing window stops the replay between two steps
            session, last = replay_steps(sf, factory, start, on_step=holder.check_closing)
            notes = []
            for cat, rec_id in sf.doc["weights"].items() if sf.steps[start:] else ():  # (no steps: no shape)
                if any(s.get("category") == cat for s in sf.steps[start:]) or cat == session.category:
                    cur = ident(cat)
                    if (cur.get("kind"), cur.get("sha256")) != (rec_id.get("kind"), rec_id.get("sha256")):
                        notes.append(f"recorded with {describe_weights(rec_id)}, now {describe_weights(cur)}: "
                                     "the shapes may differ")
            eng, now = sf.doc.get("engine") or {}, engine_settings(session)
            diff = [k for k in ("resolution", *RULE_KEYS) if k in eng and eng[k] != now[k]]
            if diff:
                notes.append("recorded with other engine settings (" + ", ".join(
                    f"{k} {eng[k]} vs {now[k]}" for k in diff) + "): the meshes may differ slightly")
            if not session.bf16_possible and any(recorded_bf16(sf, st) for st in sf.steps[start:]):
                notes.append("recorded under bf16 autocast (e.g. on a CPU with AMX), replayed in fp32 here: "
                             "the meshes may differ slightly")
            holder.session, holder.category = session, session.category
            wrec.recorder = sf.recorder()
            step = last if last is not None else types.SimpleNamespace(kind="open", seconds=time.perf_counter() - t0)
            return (shape_state(session, step, pieces=holder.pieces_wanted), session.category, notes,
                    len(sf.steps) - start)

        n = len(sf.steps) - start
        self.statusBar().showMessage(f"Opening {_name(path)}: replaying {n} step{'s' if n != 1 else ''}\u2026")
        self.engine.submit("open", job, channel="shape")
        return True

    def _reply_open(self, r: Reply) -> None:
        path, canvas, slot, photos, in_autosave, left_out = self._pending_open or (None, None, None, {}, False, [])
        self._pending_open = None
        if r.error:
            self.report_error(f"Could not open the session: {r.error}")
            if slot is not None and self.autosave is not None:
                self.autosave.forget(slot)
            return
        st, cat, notes, n = r.value
        self.engine.invalidate()  # replies about the old state (e.g. a reference) are stale now
        self._reset_local()
        if cat != self.category:
            self.category = cat
            self.category_box.blockSignals(True)
            self.category_box.setCurrentText(cat)
            self.category_box.blockSignals(False)
        if canvas is not None:
            self.key, self.history, self.drafts = canvas
            self.view = View(float(self.key[0]), float(self.key[1]))
        self.underlays = dict(photos)
        self._apply_view()
        if st is not None:  # (None: sketches opened without a model)
            self._set_shape(st)
        if self.has_shape:
            self._auto_shadow(False)
            self._rotated_since_first = True
            if self.history.current.base is None and not self.history.dirty:
                self._request_reference()
        what = "Restored the autosaved session" if slot is not None or in_autosave else f"Opened {_name(path)}"
        text = (f"{what}: {n} step{'s' if n != 1 else ''} replayed; continue where it ended."
                + ("" if not notes else " Note: " + "; ".join(notes)))
        if st is None:
            text = f"{what}: its sketches, no shape yet. {self._unavailable_text()}"
        if left_out:
            # the damaged file stays as it is: not the window's file (Save asks where), an autosave not discarded
            where = _session_path(path)
            self._damaged_source = where
            text = (f"{text} Some of it was damaged and was left out: {'; '.join(left_out)}. {where} is left as it "
                    "is (Save session asks for a new name, so that what it still holds is not overwritten).")
            self.report_error(text)
        else:
            self.notify(text, toast=True)
        if slot is not None and self.autosave is not None:
            # not offered again as a crash; removed once this window's own autosave holds the work (not before:
            # with autosave off, or a failed autosave, it would be the only copy left on disk); one with damaged
            # files stays (pruned later like any earlier autosave)
            self.autosave.forget(slot)
            self._restored_slot = None if left_out else slot
        if slot is None and path is not None and not in_autosave and not left_out:
            self._saved_marker = self._work_marker()  # the work is that file's
            self.session_file = _session_path(path)
            self.prefs.add_recent(self.session_file)  # the folder, as Save lists it (not one more "session.json")
            self._sync_prefs()
            self._refresh_title()
        self._autosave()

    def _sketches_only(self, path) -> bool:
        """Whether ``path`` is a session without steps (its canvas only), which opens without a model."""
        try:
            return load_session(path, []).steps == []
        except (SessionFileError, ValueError):
            return False

    def _after_load(self, r: Reply) -> None:
        """Every reply: after a first engine load that failed (no weights), offer the autosave of an instance
        that died all the same (sketches open without a model; a successful load offers it in ``_reply_load``)."""
        if r.kind == "load" and r.error and not self._restore_offered and not self.engine.is_stale(r):
            self._restore_offered = True
            QtCore.QTimer.singleShot(0, self, self._offer_restore)

    def _offer_restore(self) -> None:
        """After the first engine load: offer the autosave of an instance that died (without a model: only
        sketches, no shape steps, can be restored; one with steps is said and stays offered)."""
        if self.autosave is None or self.engine_state == "loading":
            return
        try:
            crashed = self.autosave.crashed()
        except OSError as e:
            log.warning("cannot look for autosaves: %s", e)
            return
        if not self.ready:
            steps = [c for c in crashed if c.steps]
            crashed = [c for c in crashed if not c.steps]
            if steps:
                self._restore_offered = False  # offered by the first load that works (File > Use weights)
                self.notify(f"The autosave of a run that did not close properly holds {steps[0].steps} shape "
                            f"step{'s' if steps[0].steps != 1 else ''}, which need the model: it is kept, and "
                            "offered again once weights are loaded.", toast=False)
        if not crashed:
            return
        c = crashed[0]
        for other in crashed[1:]:
            self.autosave.forget(other.slot)
        more = len(crashed) - 1
        proc = f" (process {c.pid})" if c.pid > 0 else ""  # (a torn lock names none: not "process -1")
        text = (f"GA-Sketching did not close properly last time{proc}. Restore the autosaved "
                f"session ({_steps_words(c.steps)}, last saved {_local_time(c.modified)})?"
                + (f" ({more} other autosave{'s' if more != 1 else ''} of runs that did not close properly: File > "
                   "Recover autosave lists them.)" if more else ""))
        self.ask_restore(text, lambda yes, c=c: self._restore_answer(c, yes))

    def ask_restore(self, text: str, answer) -> None:
        """Offer to restore an autosave without blocking; ``answer(bool)`` gets the choice (tests
        replace this). Without dialogs the offer stays in the status bar (File > Recover)."""
        if not self.dialogs:
            self.notify(text + " Use File > Recover autosave.", toast=False)
            return
        B = QtWidgets.QMessageBox.StandardButton
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Question, "Restore the last session?", text,
                                    B.Yes | B.No, self)
        box.setDefaultButton(B.Yes)
        box.buttonClicked.connect(lambda b: answer(box.standardButton(b) == B.Yes))
        box.open()
        self._restore_box = box

    def _restore_answer(self, c, yes: bool) -> None:
        if yes:  # the offer does not block: work done since the start is asked about, not replaced unasked
            self.open_session(c.session, restored_slot=c.slot)
        elif self.autosave is not None:
            self.autosave.forget(c.slot)
            self.notify("The autosave is kept: File > Recover autosave opens it later.", toast=False)

    def recover_autosave(self) -> bool:
        if self.autosave is None:
            self.notify("Autosave is off.")
            return False
        try:
            found = self.autosave.recoverable()
        except OSError as e:
            self.report_error(f"Cannot read the autosave folder: {e}")
            return False
        if not found:
            self.notify(f"There is no earlier autosave (in {self.autosave.root}).")
            return False
        labels: list[str] = []
        for c in found:  # (each its own: the dialog answers with the text picked)
            label = _autosave_label(c)
            labels.append(label if label not in labels else f"{label} ({sum(x.startswith(label) for x in labels) + 1})")
        i = 0 if len(found) == 1 else self.choose_autosave(labels)
        if i is None:
            return False
        p = found[i].session
        # restored as a crash's autosave is: unsaved work of this window, not a file of the user's (no Save into
        # the autosave folder, which is pruned; no Open recent entry)
        return self.open_session(p, restored_slot=p.parent)

    def choose_autosave(self, labels: list[str]) -> int | None:
        """Which of several autosaves (``labels``, newest first) File > Recover autosave restores: its index, or None
        when cancelled (tests replace this). Without dialogs: the newest."""
        if not self.dialogs:
            return 0
        text, ok = QtWidgets.QInputDialog.getItem(
            self, "Recover autosave", f"{len(labels)} autosaves of earlier runs (newest first). Restore which?",
            labels, 0, False)
        return labels.index(text) if ok and text in labels else None

    # -- Open recent, Play back session ------------------------------------------------------------

    def _fill_recent_menu(self) -> None:
        self.recent_menu.clear()
        items = self.prefs.recent()
        for i, path in enumerate(items):
            a = self.recent_menu.addAction(f"&{i + 1} {Path(path).name}")
            a.setToolTip(path)
            a.triggered.connect(lambda _=False, p=path: self.open_recent(p))
        if not items:
            self.recent_menu.addAction("(none)").setEnabled(False)
        else:
            self.recent_menu.addSeparator()
            self.recent_menu.addAction("Clear the list", self._clear_recent)
        enabled = self.act_open_session.isEnabled()
        for a in self.recent_menu.actions():
            if a.toolTip() in items:
                a.setEnabled(enabled)

    def open_recent(self, path: str | Path) -> bool:
        """File > Open recent: open ``path``, or, when it has gone, say so and drop it from the list."""
        if not Path(path).exists():
            self.prefs.remove_recent(path)
            self._sync_prefs()
            self.report_error(f"{path} no longer exists; it was removed from the recent sessions.")
            return False
        return self.open_session(path)

    def _clear_recent(self) -> None:
        self.prefs.clear_recent()
        self._sync_prefs()

    def playback_dialog(self) -> None:
        path = self._open_dialog("Play back a session", "session", SESSION_OPEN_FILTER)
        if path:
            self.play_back(path)

    def play_back(self, path: str | Path):
        """Open a window that plays ``path`` back step by step (``app.playback``); a file that is
        not a readable session is said, and nothing opens. Returns the window or None."""
        from .playback import PlaybackWindow

        try:
            damaged: list = []
            sf = load_session(path, damaged)  # damaged files left out: the window says so at their steps
            win = PlaybackWindow(sf, self)
        except (SessionFileError, ValueError) as e:
            self.report_error(f"Could not play back the session: {e}")
            return None
        if damaged:
            bad = {d[0] for d in damaged}
            # what the window shows of a step: its sketch and mask (the sketch cell) and its mesh
            hit = [(i + 1, f, st[f]) for i, st in enumerate(sf.steps) for f in ("sketch", "mask")
                   if st.get(f) in bad]
            parts = []
            if hit:
                parts.append(", ".join(f"step {n}'s {f} ({rel})" for n, f, rel in hit)
                             + f" {'is' if len(hit) == 1 else 'are'} damaged: the step says so and shows its mesh")
            shown = {rel for _, _, rel in hit}
            rest = [d[0] for d in damaged if d[0] not in shown]
            if rest:
                parts.append(f"{', '.join(rest)} {'are' if len(rest) != 1 else 'is'} damaged but not needed to "
                             "play it back")
            self.notify(f"Playing back {_name(path)}: " + "; ".join(parts) + ". The files are left as they are.",
                        toast=False)
        self._playbacks = [w for w in self._playbacks if isValid(w)] + [win]  # a closed one is deleted
        win.show()
        return win

    # -- unsaved work ---------------------------------------------------------------------------

    @property
    def unsaved_work(self) -> bool:
        """Work a fresh session would lose: a shape, strokes or a loaded image not generated yet, kept
        drafts, reference photos, or a loaded point cloud (a recorded step a session file keeps)."""
        return (self.has_shape or self.history.dirty or len(self.drafts) > 0 or bool(self.underlays)
                or self.cloud is not None)

    def _work_words(self) -> str:
        """What the questions before discarding the work name: the point cloud too when one is loaded."""
        return "shape, sketches and point cloud" if self.cloud is not None else "shape and sketches"

    def _work_marker(self) -> tuple:
        """What the work is now: the shape step (the object itself, held, so that no new one can
        take its place) and the strokes, mask and loaded image of the current canvas and every kept
        draft that were not generated yet (``SketchHistory.dirty``; generated ones are in the
        shape's steps), the reference photos (each placement by identity: ``Underlay`` is
        immutable) and the loaded point cloud (by identity: a load or a clear replaces it). The view
        and a reference sketch are not work: both come back from the shape."""

        def content(h: SketchHistory) -> tuple:
            cur = h.current
            if not h.dirty:
                return (), (), None
            return cur.ink, cur.mask, cur.base if cur.base_kind == "image" else None

        photos = tuple(sorted(self.underlays.items(), key=lambda kv: kv[0]))  # photos by identity
        return ((self.shape, content(self.history), photos, self.cloud)
                + tuple((k, content(h)) for k, h in self.drafts.items()))

    @property
    def unsaved_since_save(self) -> bool:
        """Work that no session file holds: ``unsaved_work`` changed since the last Save session
        (or since the session file was opened)."""
        if not self.unsaved_work:
            return False
        if self.session_file is not None and not self.session_file.exists():
            return True  # the file it was saved to has gone since (deleted, moved, a drive taken out)
        saved, now = self._saved_marker, self._work_marker()
        if saved is None or len(saved) != len(now) or saved[0] is not now[0]:
            return True

        def same(a, b) -> bool:  # (ink, mask, image): strokes by value, an image by identity
            return a[0] == b[0] and a[1] == b[1] and a[2] is b[2]

        return not same(saved[1], now[1]) or saved[2] != now[2] or saved[3] is not now[3] or not all(
            ka == kb and same(a, b) for (ka, a), (kb, b) in zip(saved[4:], now[4:]))

    def _quit_question(self) -> str:
        keep = (" The autosave of it (strokes not generated yet included: quitting autosaves them) stays for File > "
                "Recover autosave."
                if self.autosave is not None and self.act_autosave.isChecked() else "")
        if keep and self._autosave_failed:  # (the autosave on quitting is likely to fail as well)
            keep = (f" The last autosave failed ({self._autosave_failed}): it may not hold this work, so save it "
                    "first (File > Save session as, to another drive if this one is full).")
        return f"Quit GA-Sketching? The current {self._work_words()} are not saved in a session file.{keep}"

    # -- files dropped on the window --------------------------------------------------------------

    def open_dropped(self, path: str | Path, photo: bool = False) -> bool:
        """A file dropped on the window: a session (its folder, ``session.json`` or ``.zip``) is
        opened, a sketch image loaded onto the canvas (``photo``, a drop with Shift held: shown
        under the strokes as the view's reference photo), a mesh opened (``open_mesh``; a PLY with
        faces), a point cloud loaded; anything else is said and changes nothing."""
        from model.pointcloud import SUFFIXES as CLOUD_SUFFIXES

        p = Path(path)
        suffix = p.suffix.lower()
        if (p.is_dir() and (p / "session.json").is_file()) or p.name == "session.json" or suffix == ".zip":
            return self.open_session(p)
        if suffix in SKETCH_SUFFIXES:
            return self.load_photo(p) if photo else self.load_sketch(p)
        from app.mesh_open import MESH_SUFFIXES, is_mesh_file

        if is_mesh_file(p):
            return self.open_mesh(p)
        if suffix in CLOUD_SUFFIXES:
            return self.load_points(p)
        self.report_error(f"Cannot open {p.name} here: drop a sketch image ({', '.join(SKETCH_SUFFIXES)}), a saved "
                          f"session (its folder, session.json or .zip), a mesh ({', '.join(MESH_SUFFIXES)}) or a "
                          f"point cloud ({', '.join(CLOUD_SUFFIXES)}).")
        return False

    @staticmethod
    def _dropped_files(mime: QtCore.QMimeData) -> list[str]:
        return [u.toLocalFile() for u in mime.urls() if u.isLocalFile()] if mime.hasUrls() else []

    def dragEnterEvent(self, e: QtGui.QDragEnterEvent) -> None:
        if self._dropped_files(e.mimeData()):
            e.acceptProposedAction()

    def dragMoveEvent(self, e: QtGui.QDragMoveEvent) -> None:
        if self._dropped_files(e.mimeData()):
            e.acceptProposedAction()

    def dropEvent(self, e: QtGui.QDropEvent) -> None:
        files = self._dropped_files(e.mimeData())
        if not files:
            return
        e.acceptProposedAction()
        self.open_dropped(files[0], photo=bool(e.modifiers() & QtCore.Qt.KeyboardModifier.ShiftModifier))
        if len(files) > 1:  # said after the opening's own message, which would hide it
            rest = [Path(f).name for f in files[1:]]
            skipped = ", ".join(rest[:3]) + (f" and {len(rest) - 3} more" if len(rest) > 3 else "")
            self.notify(f"{self.last_message} One file at a time: {skipped} not opened.".strip())
