"""Study mode: participant ID, the task list with per-task timing, and the SUS / NASA-TLX
questionnaires (paper Sec. 5.4). Scoring, records and reports are headless (``model.study``).

Flow (``StudyController``):

1. ``start_dialog()`` (Study > Start study..., or ``ga-sketching app --study DIR``) asks for the
   participant ID (``ParticipantDialog``; the study folder too when none was given) -- or call
   ``begin(participant, root)`` directly.
2. Each task of the task list (default: a chair, then an airplane; ``--tasks FILE``) starts a fresh
   recording in the task's category (``MainWindow.start_fresh``); with dialogs a box shows the task
   and the clock starts when the participant presses Start, else as soon as the engine is ready.
   The study bar shows the task and the elapsed time, and a Done button (``done()``) stops the
   clock. The task's session file, final mesh and metrics (views, edits) are written in the worker
   (``MainWindow.save_study_task``), and ``DIR/<participant>/study.json`` is rewritten after each
   task, so a crash loses at most the running task (whose strokes the autosave still holds); the same ID
   then goes on at its first task not done (``begin(..., resume=True)``, or asked).
3. After the last task: ``QuestionnaireDialog`` (SUS, 10 items, then NASA-TLX, 6 items, all on a
   5-point scale) -- or ``submit_questionnaires(sus, tlx)`` -- completes ``study.json``.

During a task the category is fixed and sessions cannot be opened (the recording is the task's).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from PySide6 import QtCore, QtWidgets

from model.recording import utc_now
from model.study import (
    DEFAULT_TASKS,
    INTERACTION_KEYS,
    STUDY_JSON,
    SUS_ANCHORS,
    SUS_ITEMS,
    TLX_ITEMS,
    StudyError,
    Task,
    case_twin,
    check_participant_id,
    mark_resumed,
    new_record,
    read_record,
    resume_point,
    set_questionnaires,
    task_folder_name,
    write_record,
)

log = logging.getLogger(__name__)


def _twin_text(root: Path, pid: str) -> str:
    """Why ``pid`` cannot start under ``root`` when a participant's ID there is the same but for case
    (``model.study.case_twin``), or ''."""
    twin = case_twin(root, pid)
    if twin is None:
        return ""
    return (f"{twin} is already a participant in {root}, and {pid} differs from it only in case (one folder on "
            f"macOS and Windows): type {twin} to go on with that participant, or choose another ID.")


def _clock(seconds: float) -> str:
    s = int(max(0, seconds))
    return f"{s // 60}:{s % 60:02d}"


class ParticipantDialog(QtWidgets.QDialog):
    """Participant ID (and study folder) before a study starts."""

    def __init__(self, parent, root: Path | None, tasks):
        super().__init__(parent)
        self.setWindowTitle("Start a study session")
        self.root = Path(root) if root else None
        lay = QtWidgets.QFormLayout(self)
        self.pid = QtWidgets.QLineEdit()
        self.pid.setPlaceholderText("e.g. P1")
        self.pid.setToolTip("Letters, digits, '-' and '_'; the results go to STUDY FOLDER/<ID>/")
        lay.addRow("Participant ID", self.pid)
        row = QtWidgets.QHBoxLayout()
        self.folder = QtWidgets.QLabel(str(self.root) if self.root else "(choose a folder)")
        self.folder.setWordWrap(True)
        pick = QtWidgets.QPushButton("Choose\u2026")
        pick.setToolTip("The study folder: one sub-folder per participant")
        pick.clicked.connect(self._pick)
        row.addWidget(self.folder, 1)
        row.addWidget(pick)
        lay.addRow("Study folder", row)
        lay.addRow("Tasks", QtWidgets.QLabel("\n".join(
            f"{i + 1}. {t.prompt}" + (" (practice)" if t.practice else "") for i, t in enumerate(tasks))))
        self.error = QtWidgets.QLabel()
        self.error.setStyleSheet("color: #a03000;")
        self.error.setWordWrap(True)
        lay.addRow(self.error)
        bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Ok
                                        | QtWidgets.QDialogButtonBox.StandardButton.Cancel)
        bb.button(QtWidgets.QDialogButtonBox.StandardButton.Ok).setText("Start")
        bb.accepted.connect(self._check)
        bb.rejected.connect(self.reject)
        lay.addRow(bb)

    def _pick(self) -> None:
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Study folder", str(self.root or Path.home()))
        if d:
            self.root = Path(d)
            self.folder.setText(d)

    def _check(self) -> None:
        try:
            pid = check_participant_id(self.pid.text())
        except StudyError as e:
            self.error.setText(str(e))
            return
        if self.root is None:
            self.error.setText("Choose the study folder first.")
            return
        twin = _twin_text(self.root, pid)
        if twin:
            self.error.setText(twin)
            return
        if (self.root / pid / STUDY_JSON).exists():
            try:  # an unfinished study (the app stopped mid-way) goes on: begin() asks
                resume_point(read_record(self.root / pid / STUDY_JSON))
            except StudyError as e:
                self.error.setText(f"{pid} already has results in {self.root / pid} ({e}); choose another ID.")
                return
        self.participant = pid
        self.accept()


class QuestionnaireDialog(QtWidgets.QDialog):
    """The SUS (10 items) and NASA-TLX (6 items) questionnaires, every item on a 5-point scale."""

    submitted = QtCore.Signal(list, list)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Questionnaires")
        self.resize(760, 720)
        outer = QtWidgets.QVBoxLayout(self)
        intro = QtWidgets.QLabel("Please rate each statement about the system you just used "
                                 "(1 = lowest, 5 = highest). Every item needs an answer.")
        intro.setWordWrap(True)
        outer.addWidget(intro)
        scroll = QtWidgets.QScrollArea()
        scroll.setWidgetResizable(True)
        body = QtWidgets.QWidget()
        v = QtWidgets.QVBoxLayout(body)
        self.sus_groups = self._section(v, "System Usability Scale (SUS)",
                                        [(f"Q{i + 1}. {t}", *SUS_ANCHORS) for i, t in enumerate(SUS_ITEMS)])
        self.tlx_groups = self._section(v, "NASA Task Load Index (NASA-TLX)",
                                        [(f"Q{i + 1}. {t.title}: {t.question}", t.low, t.high)
                                         for i, t in enumerate(TLX_ITEMS)])
        v.addStretch(1)
        scroll.setWidget(body)
        outer.addWidget(scroll, 1)
        self.missing = QtWidgets.QLabel()
        self.missing.setStyleSheet("color: #a03000;")
        self.missing.setWordWrap(True)  # the 16 items still to answer, one line, made the dialog ~950 px wide
        outer.addWidget(self.missing)
        bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Ok)
        self.ok = bb.button(QtWidgets.QDialogButtonBox.StandardButton.Ok)
        self.ok.setText("Submit")
        bb.accepted.connect(self._submit)
        outer.addWidget(bb)
        self._update()

    def _section(self, layout, title: str, items) -> list[QtWidgets.QButtonGroup]:
        box = QtWidgets.QGroupBox(title)
        g = QtWidgets.QGridLayout(box)
        groups = []
        for r, (text, low, high) in enumerate(items):
            lab = QtWidgets.QLabel(text)
            lab.setWordWrap(True)
            g.addWidget(lab, 2 * r, 0, 1, 7)
            g.addWidget(QtWidgets.QLabel(low), 2 * r + 1, 0, QtCore.Qt.AlignmentFlag.AlignRight)
            grp = QtWidgets.QButtonGroup(self)
            for k in range(1, 6):
                b = QtWidgets.QRadioButton(str(k))
                b.setToolTip(f"{k} ({low} = 1, {high} = 5)")
                grp.addButton(b, k)
                g.addWidget(b, 2 * r + 1, k)
            g.addWidget(QtWidgets.QLabel(high), 2 * r + 1, 6)
            grp.idClicked.connect(lambda _id: self._update())
            groups.append(grp)
        layout.addWidget(box)
        return groups

    def answers(self) -> tuple[list, list]:
        """(SUS answers, TLX answers); None where an item has no answer yet."""

        def of(groups):
            return [g.checkedId() if g.checkedId() > 0 else None for g in groups]

        return of(self.sus_groups), of(self.tlx_groups)

    def set_answers(self, sus, tlx) -> None:
        for groups, vals in ((self.sus_groups, sus), (self.tlx_groups, tlx)):
            for g, v in zip(groups, vals):
                g.button(int(v)).setChecked(True)
        self._update()

    def _update(self) -> None:
        sus, tlx = self.answers()
        miss = [f"SUS Q{i + 1}" for i, v in enumerate(sus) if v is None] + \
               [f"TLX Q{i + 1}" for i, v in enumerate(tlx) if v is None]
        self.ok.setEnabled(not miss)
        self.missing.setText(f"Still to answer: {', '.join(miss)}" if miss else "")

    def _submit(self) -> None:
        sus, tlx = self.answers()
        if None in sus or None in tlx:
            return
        self.submitted.emit(sus, tlx)
        self.accept()

    def reject(self) -> None:
        """Esc and the window's close button keep the questionnaires open, answers and all: closed, they would
        be lost with no way back but Study > Questionnaires (which reopens them)."""
        self.missing.setText("Please answer every item and press Submit (Study > Abort study ends the study "
                             "without the questionnaires).")


class StudyController(QtCore.QObject):
    """Runs a study session in a ``MainWindow`` (see the module docstring)."""

    stateChanged = QtCore.Signal(str)

    def __init__(self, window, root=None, tasks=None):
        super().__init__(window)
        self.w = window
        self.root = Path(root) if root else None
        self.launch_tasks: tuple[Task, ...] = tuple(tasks or DEFAULT_TASKS)
        """The task list of new participants (a resumed study runs its record's own list)."""
        self.tasks: tuple[Task, ...] = self.launch_tasks
        self.state = "idle"
        """idle | starting | task | saving | questionnaire | done"""
        self.record: dict | None = None
        self.index = -1
        self._t0 = 0.0
        self._started = ""
        self.dialog: QtWidgets.QDialog | None = None
        self._run = 0  # bumped by begin and abort: a callback of an earlier run (a save, a task getting ready) is stale
        self._timer = QtCore.QTimer(self, interval=1000)
        self._timer.timeout.connect(self._tick)
        self._build_bar()

    # -- UI ----------------------------------------------------------------------------------

    def _build_bar(self) -> None:
        tb = QtWidgets.QToolBar("Study")
        tb.setObjectName("study")
        tb.setMovable(False)
        self.label = QtWidgets.QLabel()
        self.label.setObjectName("study-task")
        self.label.setStyleSheet("font-weight: bold; padding: 0 8px;")
        self.done_button = QtWidgets.QPushButton("\u2713 Done")
        self.done_button.setToolTip("Finish this task: its shape and session are saved and the clock stops")
        self.done_button.clicked.connect(self.done_asked)
        tb.addWidget(self.label)
        tb.addWidget(self.done_button)
        self.bar = tb
        self.w.addToolBarBreak()
        self.w.addToolBar(tb)
        tb.setVisible(False)

    def _tick(self) -> None:
        if self.state == "task":
            t = self.tasks[self.index]
            self.label.setText(f"{self.record['participant']} \u00b7 task {self.index + 1} of {len(self.tasks)}: "
                               f"{t.prompt}  \u00b7 time {_clock(self.elapsed)}")  # (no clock glyph: fonts lack it)

    def _set_state(self, s: str) -> None:
        self.state = s
        self.bar.setVisible(s in ("starting", "task", "saving"))
        self.done_button.setEnabled(s == "task")
        if s == "starting":
            self.label.setText(f"Task {self.index + 1} of {len(self.tasks)}: getting ready\u2026")
        elif s == "saving":
            self.label.setText("Saving the task\u2026")
        self._tick()
        self.stateChanged.emit(s)
        self.w._refresh_all()

    @property
    def active(self) -> bool:
        return self.state not in ("idle", "done")

    @property
    def locks_category(self) -> bool:
        return self.state in ("starting", "task", "saving")

    @property
    def elapsed(self) -> float:
        return time.monotonic() - self._t0 if self.state == "task" else 0.0

    @property
    def participant_dir(self) -> Path | None:
        return None if self.record is None or self.root is None else self.root / self.record["participant"]

    def start_dialog(self) -> None:
        if self.active:
            self.w.notify("A study session is already running.")
            return
        dlg = ParticipantDialog(self.w, self.root, self.launch_tasks)  # a new ID runs these (a resumed one: its own)
        dlg.accepted.connect(lambda: self.begin(dlg.participant, dlg.root))
        self.dialog = dlg
        dlg.open()

    # -- the protocol --------------------------------------------------------------------------

    def begin(self, participant: str, root=None, resume: bool | None = None) -> bool:
        """Start the study for ``participant`` (results under ``root/<participant>/``). An ID whose study
        stopped mid-way (the app crashed or was killed: its record is neither complete nor aborted) goes on
        at its first task not done, with its own task list, when ``resume`` is True or, with ``resume``
        None, when the user says so; the task that was running is timed anew."""
        if self.active:
            self.w.notify("A study session is already running.")
            return False
        if root is not None:
            self.root = Path(root)
        if self.root is None:
            self.w.report_error("Choose a study folder first (Study > Start study\u2026).")
            return False
        try:
            pid = check_participant_id(participant)
        except StudyError as e:
            self.w.report_error(str(e))
            return False
        twin = _twin_text(self.root, pid)
        if twin:  # (a resumed participant typed in another case would start a second study from task 1)
            self.w.report_error(twin)
            return False
        old = None
        if (self.root / pid / STUDY_JSON).exists():
            try:
                old = read_record(self.root / pid / STUDY_JSON)
                tasks, nxt = resume_point(old)
            except StudyError as e:
                self.w.report_error(f"{pid} already has results in {self.root / pid} ({e}); choose another ID.")
                return False
            where = (f"at task {nxt + 1} of {len(tasks)} ({tasks[nxt].name}; it starts again from an empty canvas)"
                     if nxt < len(tasks) else "with the questionnaires")
            text = f"{pid}'s study stopped before it was finished ({nxt} of {len(tasks)} tasks done)."
            if resume is None:
                resume = self.w.dialogs and self.w.ask(f"{text} Continue it {where}?")
                if not resume and not self.w.dialogs:
                    self.w.report_error(f"{text} Continue it from Study > Start study… with the same ID, or "
                                        "choose another ID.")
            if not resume:
                return False
        if not self.w.ready:
            self.w.report_error("The study cannot start: " + self.w._unavailable_text())
            return False
        if self.w.dialogs and self.w.unsaved_since_save and not self.w.ask(
                f"Start the study? The current {self.w._work_words()} that are not saved in a session file will "
                "be lost (each task starts with an empty canvas)."):
            return False
        if old is None:
            self.tasks = self.launch_tasks
            self.record, first = new_record(pid, self.tasks), 0
        else:
            self.tasks = tasks
            self.record, first = mark_resumed(old, nxt, tasks), nxt
        try:
            write_record(self.root, self.record)
        except OSError as e:
            self.record = None
            self.w.report_error(f"Cannot write to the study folder {self.root}: {e}")
            return False
        self._run += 1
        if old is None:
            self.w.notify(f"Study started for {pid}.", toast=False)
        else:
            own = "" if self.tasks == self.launch_tasks else " with the task list it started with"
            self.w.notify(f"{pid}'s study goes on{own}: {first} of {len(self.tasks)} tasks were done.", toast=False)
        if first < len(self.tasks):
            self._start_task(first)
        else:
            self.index = len(self.tasks) - 1
            self._to_questionnaires()
        return True

    def _start_task(self, i: int) -> None:
        self.index = i
        self._set_state("starting")
        t = self.tasks[i]
        self.w.start_fresh(t.category, on_ready=lambda ok, run=self._run: self._task_ready(ok, run),
                           mirror=t.conditions.get("mirror"))
        self.w.set_conditions(t.conditions)

    def _task_ready(self, ok: bool, run: int | None = None) -> None:
        if self.state != "starting" or (run is not None and run != self._run):
            return  # aborted (or started anew) while the task was getting ready
        if not ok:
            self._set_state("idle")
            self.w.report_error("The study stopped: the engine could not start the task.")
            return
        t = self.tasks[self.index]
        if self.w.dialogs:
            box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "Next task",
                                        f"Task {self.index + 1} of {len(self.tasks)}"
                                        + (" (practice)" if t.practice else "") + f":\n\n{t.prompt}\n\n"
                                        "The clock starts when you press Start.",
                                        QtWidgets.QMessageBox.StandardButton.Ok, self.w)
            box.button(QtWidgets.QMessageBox.StandardButton.Ok).setText("Start")
            box.finished.connect(lambda _r, run=self._run: self._go(run))
            self.dialog = box
            box.open()
        else:
            self._go()

    def _go(self, run: int | None = None) -> None:
        if self.state != "starting" or (run is not None and run != self._run):
            return  # aborted while the task's prompt was shown
        self._t0 = time.monotonic()
        self._started = utc_now()
        self._set_state("task")
        self._timer.start()
        self.w.notify(f"Task {self.index + 1}: {self.tasks[self.index].prompt}", toast=True)

    def done(self) -> bool:
        """The participant pressed Done: stop the clock, save the task, go on."""
        if self.state != "task":
            return False
        seconds = self.elapsed
        self._timer.stop()
        t = self.tasks[self.index]
        name = task_folder_name(self.index, t)
        pdir = self.participant_dir
        entry = {"index": self.index, "name": t.name, "category": t.category, "prompt": t.prompt,
                 "practice": t.practice, "started": self._started, "finished": utc_now(),
                 "seconds": round(seconds, 3)}
        if t.conditions:
            entry["conditions"] = dict(t.conditions)
        if self.index in (self.record.get("restarted") or []):
            entry["restarted"] = True  # the app stopped while this task ran: it was started again
        self._set_state("saving")
        # a step pressed just before Done: its reply marks its strokes generated before the canvas is taken for the
        # task's session file (else they were saved as new ones), as a closing window waits for it
        self.w.finish_shape_step()
        if self.state != "saving":  # pragma: no cover - nothing the participant does runs meanwhile
            return False
        record, root, run = self.record, self.root, self._run
        work = self.w._work_marker()  # what the task's session file holds (its canvas is taken now)
        self.w.save_study_task(pdir / name, pdir / f"{name}.ply",
                               lambda res, err, e=entry, n=name: self._saved(e, n, res, err, (record, root, run), work))
        return True

    def _saved(self, entry: dict, name: str, res, err, run_of=None, work=None) -> None:
        record, root, run = run_of if run_of is not None else (self.record, self.root, self._run)
        stale = run != self._run  # the study was aborted while the task saved
        if not err and work is not None:
            # the work is in the task's session file now: after the last task, starting the next participant or
            # quitting does not ask about it as if it were not saved
            self.w._saved_marker = work
            self.w._refresh_title()
        if err:
            if stale:
                self.w.report_error(f"Could not save the last task of the aborted study: {err}.")
                return
            self.w.report_error(f"Could not save the task: {err}. Press Done again to retry.")
            self._t0 = time.monotonic() - entry["seconds"]
            self._set_state("task")
            self._timer.start()
            return
        entry.update({"views": res["views"], "edits": res["edits"], "steps": res["steps"], "session": name,
                      "mesh": f"{name}.ply" if res["mesh"] else None})
        entry.update({k: res[k] for k in INTERACTION_KEYS if k in res})
        record["tasks"].append(entry)  # a task saved after an abort goes into its record all the same
        try:
            write_record(root, record)
        except OSError as e:
            self.w.report_error(f"Could not write {STUDY_JSON}: {e}")
        if stale:
            return
        if self.index + 1 < len(self.tasks):
            self._start_task(self.index + 1)
        else:
            self._to_questionnaires()

    def _to_questionnaires(self) -> None:
        self.w.set_conditions({})
        self._set_state("questionnaire")
        self.w.notify("All tasks done. Please fill in the questionnaires.", toast=False)
        if self.w.dialogs:
            self.show_questionnaires()

    def done_asked(self) -> bool:
        """Done from the menu, the bar or Ctrl+Shift+D: a task without a shape yet is finished only when the
        participant says so (Done cannot be taken back)."""
        if self.state == "task" and self.w.dialogs and not self.w.has_shape and not self.w.ask(
                "Finish this task without a shape? It cannot be taken back."):
            return False
        return self.done()

    def abort_asked(self) -> None:
        """Study > Abort study: asked first (an aborted participant cannot go on with the same ID; one whose app
        stopped mid-way can)."""
        if self.active and self.w.dialogs and not self.w.ask(
                "Abort the study? The finished tasks stay saved, the rest of the study is not run, and this "
                "participant ID cannot be used again."):
            return
        self.abort()

    def show_questionnaires(self) -> QuestionnaireDialog | None:
        """The closing questionnaires (after the last task; Study > Questionnaires reopens them)."""
        if self.state != "questionnaire":
            return None
        if isinstance(self.dialog, QuestionnaireDialog) and self.dialog.isVisible():
            self.dialog.raise_()
            return self.dialog
        dlg = QuestionnaireDialog(self.w)
        dlg.submitted.connect(self.submit_questionnaires)
        self.dialog = dlg
        dlg.open()
        return dlg

    def submit_questionnaires(self, sus, tlx) -> bool:
        if self.state != "questionnaire":
            return False
        try:
            set_questionnaires(self.record, sus, tlx)
            write_record(self.root, self.record)
        except (StudyError, OSError) as e:
            self.w.report_error(f"Could not save the questionnaires: {e}")
            return False
        self._set_state("done")
        self.w.notify(f"Thank you! The study results of {self.record['participant']} are saved in "
                      f"{self.participant_dir} (SUS {self.record['sus']['score']:.1f}).", toast=False)
        return True

    def abort(self) -> None:
        """Stop the study; what is saved stays (``study.json`` is marked incomplete). A task being saved is saved
        into the record; one getting ready does not start."""
        if not self.active:
            return
        self._run += 1
        self._timer.stop()
        if self.dialog is not None and self.dialog.isVisible():
            self.dialog.done(0)  # the next task's prompt or the questionnaires: gone with the study
        self.w.set_conditions({})
        if self.record is not None and self.root is not None:
            self.record["aborted"] = True
            try:
                write_record(self.root, self.record)
            except OSError:
                pass
        self._set_state("idle")
        self.w.notify("Study aborted; the finished tasks are saved.", toast=False)
