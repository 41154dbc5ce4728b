"""The main window's feedback: messages, errors and questions for the user, the file dialogs' shared
steps, Help's dialogs (About, Quick guide, Keyboard shortcuts), and refreshing what shows the app's
state (the canvas's hints and banner, the actions, the status bar, the title).
"""

from __future__ import annotations

import logging
from pathlib import Path

from PySide6 import QtCore, QtGui, QtWidgets

from model.session import ExportOptions

from .window_engine import _article

log = logging.getLogger("app.main_window")  # the window's log: one name for all its parts

def _size_text(extents, options: ExportOptions, unit: str | None = None) -> str:
    """The shape's size, width x depth x height: in the export's unit (``unit``, default the options') when Export
    options give it a height (as Export writes it), else in the shapes' frame (a bounding-box diagonal of about 1)."""
    if not extents or extents[1] <= 0:
        return "no size"
    w, h, d = extents
    if options.height:
        k = options.height / h
        return (f"{w * k:.3g} \u00d7 {d * k:.3g} \u00d7 {h * k:.3g} {unit or options.unit} "
                "(W \u00d7 D \u00d7 H)")
    return f"W \u00d7 D \u00d7 H {w:.2f} \u00d7 {d:.2f} \u00d7 {h:.2f}"


DRAWING_TIPS = {
    "chair": "Draw legs and rungs with both their outlines, or with the Bar tool (B): the model reads "
             "a single line as the edge of a solid block.",
}
"""Shown with the first-view hint. Chair: the README's wireframe chair with one line per leg came out
with a solid block under the seat from 3 of 4 views, with outlined legs from none
(``scripts/thin_parts_check.py``)."""


WEIGHTS_FAULTS = ("", "WeightsError", "TypeError", "FileNotFoundError")
"""The engine's load errors (``Reply.exc_type``; "" unknown) that other weights can cure: a missing, corrupt or
foreign bundle, or a network no session runs (a PIFu baseline's: TypeError)."""


class FeedbackMixin:
    """What the window tells and asks the user."""

    def notify(self, text: str, timeout: int = 6000, toast: bool = True) -> None:
        """A message for the user: in the status bar and, briefly, on the canvas (without the trailing space of a
        message whose last, optional part is empty)."""
        text = text.rstrip()
        self.last_message = text
        self.statusBar().showMessage(text, timeout)
        if toast:
            self.canvas.show_toast(text)
        log.info("%s", text)

    def report_error(self, text: str) -> None:
        """An error: status bar, canvas, and a (non-blocking) message box."""
        self.last_error = text
        self.notify(text, timeout=12000)
        if self.dialogs:
            if self._error_box is not None:
                self._error_box.close()
            box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Warning, "GA-Sketching", text,
                                        QtWidgets.QMessageBox.StandardButton.Ok, self)
            box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
            box.open()
            self._error_box = box

    def ask(self, question: str) -> bool:
        """Ask the user to confirm (tests replace this)."""
        b = QtWidgets.QMessageBox.question(self, "GA-Sketching", question,
                                           QtWidgets.QMessageBox.StandardButton.Yes
                                           | QtWidgets.QMessageBox.StandardButton.Cancel)
        return b == QtWidgets.QMessageBox.StandardButton.Yes

    def _open_dialog(self, title: str, kind: str, filt: str) -> str:
        """A file-open dialog in the folder that ``kind``'s dialogs last used ('' when cancelled)."""
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, title, self.prefs.start(kind), filt)
        if path:
            self.prefs.remember(kind, path)
        return path

    def _with_suffix(self, path: str, known, suffix: str) -> str | None:
        """A save dialog's answer with ``suffix`` added when it ends in none of ``known`` (a name typed without
        one, or with a dot of its own: "chair.v2"). The dialog asked before replacing the name typed, not the
        name made here: a file of that name is asked about now (None: keep it, save nothing)."""
        if Path(path).suffix.lower() in known:
            return path
        out = path + suffix
        if Path(out).exists() and self.dialogs and not self.ask(f"{Path(out).name} already exists. Replace it?"):
            return None
        return out

    def _unavailable_text(self) -> str:
        if self.engine_state == "loading":
            return f"Loading the {self.category} model\u2026 drawing works meanwhile."
        err = self.engine_error.rstrip()
        err += "" if err.endswith((".", "?", "!")) else "."  # (a reason ending in brackets ran into the next line)
        if getattr(self, "engine_error_kind", "") not in WEIGHTS_FAULTS:  # a device not there, a resolution refused:
            # other weights would not help (they said "Start the app with --weights PATH")
            return f"Generation is unavailable: {err} Drawing still works."
        if self.options.weights:  # File > Use weights' choice (kept between runs) or --weights
            return (f"Generation is unavailable: {err} Drawing still works. File > Use the bundled "
                    "weights goes back to the app's own, File > Use weights takes another bundle.")
        return (f"Generation is unavailable: {err} Drawing still works. Start the app with "
                "--weights PATH (a trained bundle) or --random-weights (development).")

    # -- Help ------------------------------------------------------------------------------------

    def about_rows(self) -> list[tuple[str, str]]:
        """What Help > About lists: the engine's rows (``Session.about``) and the Mirror setting,
        or why generation is unavailable."""
        if self.engine_state == "unavailable":
            return [("category", self.category), ("generation", f"unavailable: {self.engine_error}")]
        if self.engine_state == "loading" or not self.engine_about:
            return [("category", self.category), ("model", f"loading the {self.category} model\u2026")]
        mirror = "on (the mean of the shape and its mirror image)" if self.act_mirror.isChecked() else "off"
        return list(self.engine_about) + [("mirror", mirror)]

    def show_about(self) -> None:
        import html
        from importlib.metadata import PackageNotFoundError, version

        try:
            ver = version("ga-sketching")
        except PackageNotFoundError:
            ver = "(not installed)"
        rows = "".join(f"<tr><td valign='top'><b>{html.escape(k)}</b></td><td>{html.escape(v)}</td></tr>"
                       for k, v in self.about_rows())
        text = (f"<h3>GA-Sketching desktop {html.escape(ver)}</h3><p>Shape modeling from multi-view sketching "
                "with geometry-aligned deep implicit functions (Zhou et al., Pacific Graphics 2023).</p>"
                f"<table cellspacing=4>{rows}</table>")
        box = QtWidgets.QDialog(self)
        box.setWindowTitle("About GA-Sketching")
        lay = QtWidgets.QVBoxLayout(box)
        browser = QtWidgets.QTextBrowser()
        browser.setObjectName("about")
        browser.setHtml(text)
        lay.addWidget(browser)
        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Ok)
        buttons.accepted.connect(box.accept)
        lay.addWidget(buttons)
        box.resize(680, 520)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()
        self._about_box = box

    def show_guide(self) -> QtWidgets.QMessageBox:
        from .guide import guide_html

        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "Quick guide", guide_html(self.category),
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setTextFormat(QtCore.Qt.TextFormat.RichText)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()
        self._guide_box = box
        return box

    def first_run_guide(self) -> bool:
        """Show the quick guide if this user has never seen it (not in study windows, whose
        participants are instructed by the study, nor without dialogs); returns whether it did."""
        if not self.dialogs or not self._keep_tools or self.prefs.bool("help/guide_shown", False):
            return False
        self.prefs.set("help/guide_shown", True)
        self._sync_prefs()
        self.show_guide()
        return True

    def show_shortcuts(self) -> None:
        rows = []
        for a in self.actions():
            ks = a.shortcuts()
            if ks:
                keys = ", ".join(k.toString(QtGui.QKeySequence.SequenceFormat.NativeText) for k in ks)
                rows.append(f"<tr><td><b>{keys}</b></td><td>{a.statusTip() or a.text()}</td></tr>")
        text = "<table cellspacing=4>" + "".join(rows) + "</table>"
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "Keyboard shortcuts", text,
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setTextFormat(QtCore.Qt.TextFormat.RichText)
        box.setWindowModality(QtCore.Qt.WindowModality.NonModal)
        box.open()

    # -- refresh -------------------------------------------------------------------------------

    def _refresh_canvas_state(self, *_):
        c = self.canvas
        c.set_sketch(self.history.current)
        c.show_shadow = self.act_shadow.isChecked()
        c.show_cue = self.act_cue.isChecked()
        c.show_underlay = self.act_show_photo.isChecked()
        c.view_label = self._view_text(self.key) + ("  \U0001f512" if self.act_lock.isChecked() else "")
        hint = ""
        if self.act_hints.isChecked():
            cur = self.history.current
            if not self.has_shape and cur.is_blank:
                hint = f"Draw {_article(self.category)} as seen from this angle, then press Generate (G)."
                if self.category in DRAWING_TIPS:
                    hint += " " + DRAWING_TIPS[self.category]
            elif not self.has_shape and not self.engine.busy_on("shape") and cur.ink and len(cur.ink) >= 3:
                hint = "When the sketch is done, press Generate (G)."
            elif self.has_shape and not self._rotated_since_first:
                hint = ("Rotate the view (right-drag or the sliders) to refine the shape from another angle. "
                        "Mask (M) + sketch edits a part; the mouse wheel scales the shape.")
        c.hint = hint
        if self.engine_state == "unavailable":
            c.banner = "Generation is unavailable (see the status bar). You can still draw."
        elif self.engine_state == "loading":
            c.banner = f"Loading the {self.category} model\u2026"
        else:
            c.banner = ""
        c.update()

    def _refresh_actions(self) -> None:
        shape_busy = self.engine.busy_on("shape")
        self.act_generate.setEnabled(self.ready and not shape_busy)
        self.act_generate.setToolTip(
            "Generate the 3D shape from the sketch; with a mask, edit that region (G, Ctrl+Return)"
            if self.ready else self._unavailable_text())
        self.act_undo.setEnabled(self.history.can_undo)
        self.act_redo.setEnabled(self.history.can_redo)
        st = self.shape
        self.act_undo_shape.setEnabled(self.ready and st is not None and st.can_undo and not shape_busy)
        self.act_redo_shape.setEnabled(self.ready and st is not None and st.can_redo and not shape_busy)
        self.act_export.setEnabled(self.ready and self.has_shape)
        study = getattr(self, "study", None)
        in_study = study is not None and study.active
        self.act_load_points.setEnabled(self.ready and not in_study)
        self.act_open_mesh.setEnabled(self.ready and not shape_busy and not in_study)
        self.act_clear_points.setEnabled(self.ready and self.cloud is not None)
        self.act_reference.setEnabled(self.ready and self.has_shape)
        files = self._can_file  # (without a model too: sessions of sketches only)
        self.act_save_session.setEnabled(files)
        self.act_save_session_as.setEnabled(files)
        self.act_open_session.setEnabled(files and not in_study and not shape_busy)
        self.act_recover.setEnabled(files and self.autosave is not None and not in_study)
        self.act_study_start.setEnabled(self.ready and not in_study)
        self.act_study_done.setEnabled(study is not None and study.state == "task")
        self.act_study_questionnaires.setEnabled(study is not None and study.state == "questionnaire")
        self.act_study_abort.setEnabled(in_study)
        self.category_box.setEnabled(not (study is not None and study.locks_category))

    def _refresh_status(self) -> None:
        if self.engine_state == "unavailable":
            self.engine_label.setText("\u26a0 Generation unavailable")
            self.engine_label.setStyleSheet("color: #a03000; font-weight: bold;")
            self.engine_label.setToolTip(self._unavailable_text())
        elif self.engine_state == "loading":
            self.engine_label.setText(f"Loading {self.category} model\u2026")
            self.engine_label.setStyleSheet("")
            self.engine_label.setToolTip("")
        else:
            self.engine_label.setText(self.category)
            self.engine_label.setStyleSheet("")
            about = dict(self.engine_about)
            tip = [f"Category: {self.category}"] + [f"{k.capitalize()}: {about[k]}" for k in ("weights", "device")
                                                    if k in about]
            self.engine_label.setToolTip("\n".join(tip + ["(Help > About: the training data, recipe and network)"]))
        st = self.shape
        if st is None or st.n_views == 0:
            self.info_label.setText("no shape yet")
        else:
            opt, original = self.export_options_in_use  # (an opened mesh: as Export writes it, at the file's size)
            size = _size_text(self._export_extents(st), opt, f"in {original.name}'s units" if original else None)
            self.info_label.setText(f"{st.n_views} view{'s' if st.n_views != 1 else ''} \u00b7 scale {st.scale:.2f}"
                                    f" \u00b7 {size}"
                                    f" \u00b7 last step {st.kind} {st.seconds:.2f} s \u00b7 {st.n_faces} faces")
        n = len(self.drafts)
        self.drafts_label.setText(f"{n} kept draft{'s' if n != 1 else ''}" if n else "")
        self.drafts_label.setVisible(bool(n))

    def _refresh_all(self) -> None:
        self._drop_stale_region()
        self._refresh_canvas_state()
        self._refresh_actions()
        self._refresh_status()
        self._refresh_title()

    def _refresh_title(self) -> None:
        """"NAME[*] - GA-Sketching": the session file's name (Untitled before the first save) and
        a mark while the work has changed since it was saved or opened."""
        name = self.session_file.name if self.session_file is not None else "Untitled"
        title = f"{name}[*] \u2014 GA-Sketching"
        if self.windowTitle() != title:
            self.setWindowTitle(title)
        self.setWindowModified(self.unsaved_since_save)
