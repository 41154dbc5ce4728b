"""The main window: wires the canvas, the viewer, the controls and the engine together.

It holds the app's state (current view, the per-view sketch histories, the last shape snapshot)
and turns user actions into engine requests (``app.engine``); it never touches tensors and never
calls the session from the GUI thread.

Workflow (paper, Sec. 3): draw a sketch over the shadow backdrop, Generate; rotate the canvas (the
sliders or a right-drag) and the current shape's reference sketch appears as the canvas's base
layer, to be modified and generated again (refinement); paint an editing mask and sketch inside
it, Generate (local edit); the mouse wheel scales the shape globally.

Strokes are never lost silently: a canvas with strokes the shape has not seen yet is kept as a
*draft* of its view when the user rotates away, and comes back when the user returns to that view
(View > Kept drafts lists them). Clear, load and every stroke are undoable (Ctrl+Z).

Sessions (``model.recording``): every shape step is recorded, in the worker, by a ``Recorder``
(its inputs: sketch, mask, view, scale, strokes; its result: the mesh). File > Save session
writes the recording and the canvas (histories and drafts) as a session folder or ``.zip``; File >
Open session validates the file, replays its steps headlessly in the worker into a *fresh*
session (so a failure changes nothing), then swaps it in and restores the canvas. After every
shape step the app autosaves (``AutosaveStore``: ``$GA_SKETCHING_AUTOSAVE_DIR`` or the user's
AppData folder); a lock file with the PID marks a running instance, and the next launch offers to
restore the autosave of an instance that died. Study mode (``app.study``): Study menu or
``--study DIR``.

Sketch-guided point-cloud completion: File > Load point cloud reads a PLY / XYZ / NPY cloud in the
worker (``model.pointcloud``) and gives it to the session (``Session.set_points``, recorded), so
every later step is conditioned on it; the viewer draws it as points, and Generate works on an
empty canvas (cloud-only completion). Weights without a point-cloud channel refuse it with a clear
message. File > Clear point cloud, New session and a category switch remove it.

The window is put together from parts, one concern each (mixins of ``MainWindow``; each module's
docstring says what it holds): ``window_ui`` builds the actions, menus, toolbar and widgets;
``window_engine`` talks to the engine; ``window_canvas`` edits the sketch and the reference photos;
``window_view`` turns the view and keeps the reference sketch; ``window_shape`` sends the shape steps
(Generate, the shape history, Mirror, scaling); ``window_inputs`` opens meshes and point clouds;
``window_export`` exports the shape and pictures; ``window_files`` saves, opens, autosaves and recovers
sessions; ``window_weights`` chooses the weights and engine settings and starts over (New session, a
category switch); ``window_study`` is the window's side of study mode; ``window_feedback`` holds the
messages, questions, Help dialogs and refreshes. This module keeps the window's construction, its
preferences, its closing, and the app's command line (``run``).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets
from shiboken6 import isValid

from model.recording import AutosaveStore, Recorder, engine_settings
from model.session import ExportOptions
from model.shapes import CATEGORIES

from .engine import Engine, ShapeState
from .session_io import AUTOSAVE_ENV, autosave_root
from .sessions import SessionFactory, SessionOptions, make_factory
from .settings import Preferences
from .shadows import ShadowLibrary
from .sketch import Drafts, SketchHistory, view_key
from .underlay import Underlay
from .window_canvas import CanvasMixin
from .window_engine import EngineMixin
from .window_export import ExportMixin
from .window_feedback import FeedbackMixin
from .window_feedback import _size_text as _size_text  # re-exported: tests import it from here
from .window_files import FilesMixin
from .window_inputs import InputsMixin
from .window_shape import SCALE_RANGE as SCALE_RANGE  # re-exported: tests import it from here
from .window_shape import WHEEL_DEBOUNCE_MS, ShapeMixin
from .window_study import StudyMixin
from .window_ui import UiMixin
from .window_view import START_VIEW, ViewMixin
from .window_weights import WeightsMixin

log = logging.getLogger(__name__)


class _WorkerRecording:
    """What only engine jobs touch (the worker thread): the recorder of the current session."""

    def __init__(self):
        self.recorder: Recorder | None = None

    def on_load(self, session, category: str, ident: dict, fresh: bool = False) -> None:
        if self.recorder is None or fresh:
            self.recorder = Recorder(category, ident, engine_settings(session))
        else:
            self.recorder.switch_category(category, ident, engine_settings(session))


CANVAS_AUTOSAVE_MS = 3000
"""A canvas edit (stroke, erasure, clear, loaded image, selection edit) is autosaved this long after
the last one, so that a crash loses at most that much drawing; shape steps autosave at once."""


CLOSE_FINISHES = frozenset({"generate", "undo", "redo", "goto", "mirror", "scale"})
"""The shape steps a closing window waits for and handles the reply of (a step of a few seconds each); an opened
session's replay, a mesh fit and a reset are not waited for here (the replay and the fit stop at their next step)."""

CLOSE_STEP_WAIT_MS = 120000
"""How long a closing window waits for the running shape step's reply (then it closes without it, as before)."""


class MainWindow(UiMixin, EngineMixin, CanvasMixin, ViewMixin, ShapeMixin, InputsMixin, ExportMixin,
                 FilesMixin, WeightsMixin, StudyMixin, FeedbackMixin, QtWidgets.QMainWindow):
    """The GA-Sketching window.

    ``session_factory(category) -> Session`` makes the engine session (default: from
    ``options``, see ``app.sessions``); ``sync=True`` runs engine calls on the calling thread
    (tests); ``dialogs=False`` reports errors in the status bar and on the canvas only, without
    message boxes; ``shadows_root`` overrides ``assets/shadows``.

    ``autosave_dir``: where autosaves go (None: ``$GA_SKETCHING_AUTOSAVE_DIR`` or the AppData
    folder; False: no autosave). ``weights_identity(category) -> dict`` names the weights a
    custom ``session_factory`` uses (default: from ``options``; ``{"kind": "demo"}`` for a custom
    factory). ``study_dir`` / ``tasks``: the study folder and task list of study mode.
    ``settings``: the preferences file (``app.settings``; None: ``$GA_SKETCHING_SETTINGS`` or the
    per-user default; False: none); in study mode only the window's layout is kept, so that every
    participant starts with the same tools."""

    def __init__(self, category: str = "chair", session_factory: SessionFactory | None = None,
                 options: SessionOptions | None = None, sync: bool | None = None,
                 shadows_root: str | Path | None = None, dialogs: bool = True,
                 autosave_dir: str | Path | bool | None = None, weights_identity=None,
                 study_dir: str | Path | None = None, tasks=None, settings: str | Path | bool | None = None):
        super().__init__()
        if category not in CATEGORIES:
            raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")
        self.setWindowTitle("GA-Sketching")
        self.resize(1280, 760)
        self.category = category
        self.options = options or SessionOptions()
        self.factory = session_factory or make_factory(self.options)
        self._identity_fn = weights_identity or (
            (lambda cat: {"kind": "demo", "file": None, "sha256": None}) if session_factory is not None
            else self._options_identity)
        self.dialogs = dialogs
        self.prefs = Preferences(settings)
        self._keep_tools = study_dir is None
        self._prefs_warned = False
        self.shadows = ShadowLibrary(shadows_root) if shadows_root else ShadowLibrary()
        self.engine = Engine(self, sync=sync)
        self.engine.replied.connect(self._on_reply)
        self.engine.replied.connect(self._after_load)
        self.engine.dropped_reply.connect(self._on_dropped)
        self.engine.busyChanged.connect(self._on_busy)

        self.view = START_VIEW
        self.key = view_key(*self.view.as_tuple())
        self.history = SketchHistory()
        self.drafts = Drafts()
        self.underlays: dict[tuple[int, int], Underlay] = {}
        """The reference photos by view key (``app.underlay``; at most one a view, only shown)."""
        self.conditions: dict = {}
        """What the current study task fixes (``set_conditions``; empty outside study tasks)."""
        self.shape: ShapeState | None = None
        self.cloud: np.ndarray | None = None
        """The point cloud the engine's session holds (from the worker's replies), or None."""
        self.mirror_mode: str | None = None
        """The engine session's mirror symmetry setting (``Session.mirror``), as the Mirror action shows
        it; every session load starts it at the category's default (``_start_mirror``)."""
        self.engine_state = "loading"
        self.engine_error = ""
        self.engine_about: list[tuple[str, str]] = []
        self._ghost_of = None  # the shape before the last step (View > Ghost of the previous shape)
        self._playbacks: list = []  # File > Play back session windows
        self.last_message = ""
        self.last_error = ""
        self._rotated_since_first = False
        self._ref_wanted: tuple[int, int] | None = None
        self._wheel_total: float | None = None
        self._error_box: QtWidgets.QMessageBox | None = None
        self._canvas_autosave_timer = QtCore.QTimer(self, singleShot=True, interval=CANVAS_AUTOSAVE_MS)
        self._canvas_autosave_timer.timeout.connect(self._autosave)
        self._wheel_timer = QtCore.QTimer(self, singleShot=True, interval=WHEEL_DEBOUNCE_MS)
        self._wheel_timer.timeout.connect(self._send_scale)
        self._wrec = _WorkerRecording()  # engine jobs only
        self._calls: dict[str, object] = {}
        self._fresh_callback = None
        self._pending_open = None
        self._restored_slot: Path | None = None
        """A restored autosave's slot, removed once this window's own autosave holds its work."""
        self._autosave_failed = ""
        """Why the last autosave failed ("" when it worked)."""
        self._damaged_source: Path | None = None
        """A session opened with damaged files left out: Save does not write over it unasked."""
        self._restore_offered = False
        self.autosave: AutosaveStore | None = None
        autosave_off = ""  # why an autosave asked for cannot run (said once the window is built)
        if autosave_dir is not False:
            try:
                self.autosave = AutosaveStore(Path(autosave_dir) if autosave_dir else autosave_root())
                self.autosave.acquire()
                self.autosave.prune()
            except OSError as e:
                where = getattr(self.autosave, "root", autosave_dir)
                log.warning("autosave is off: cannot write to %s: %s", where, e)
                autosave_off = (f"Autosave is off: cannot write to {where} ({getattr(e, 'strerror', None) or e}). "
                                f"Work is kept only when you save it (File > Save session); set {AUTOSAVE_ENV} to "
                                "a folder you can write to for autosave.")
                try:  # (a lock written before the failure: not a crash to offer later)
                    if self.autosave is not None and self.autosave.slot.is_dir():
                        self.autosave.release()
                except OSError:
                    pass
                self.autosave = None

        from .study import StudyController

        self.export_options = ExportOptions()
        self._build_ui()
        if autosave_off:  # the user expects crash protection: said, not only logged
            self.act_autosave.setToolTip(autosave_off)
            self.report_error(autosave_off)
        self._restore_prefs()
        self.setAcceptDrops(True)
        self._saved_marker = None
        self.session_file: Path | None = None
        """The session file the work was last saved to or opened from (None: not saved yet)."""
        self.study = StudyController(self, root=study_dir, tasks=tasks)
        self._apply_view(initial=True)
        self._refresh_all()
        self._load_session(category)

    # -- preferences (app.settings) ---------------------------------------------------------------

    def _restore_prefs(self) -> None:
        p = self.prefs
        geo = p.bytes("window/geometry")
        if geo is not None:
            self.restoreGeometry(geo)
        split = p.bytes("window/splitter")
        if split is not None:
            self.splitter.restoreState(split)
        if not self._keep_tools:
            return
        try:
            self.export_options = ExportOptions(**p.export_options()).check()
        except ValueError:
            self.export_options = ExportOptions()
        for slider, key in ((self.brush_slider, "tools/brush"),
                            (self.smooth_slider, "tools/smoothing")):
            slider.setValue(p.int(key, slider.value(), slider.minimum(), slider.maximum()))
        for act, key in ((self.act_cue, "canvas/points"), (self.act_hints, "canvas/hints"),
                         (self.act_follow, "canvas/follow"), (self.act_edges, "viewer/edges"),
                         (self.act_ghost, "viewer/ghost")):
            act.setChecked(p.bool(key, act.isChecked()))
        self.mesh_up_actions[p.choice("mesh/up", self.mesh_up, tuple(self.mesh_up_actions))].setChecked(True)

    def _save_prefs(self) -> None:
        p = self.prefs
        p.set("window/geometry", self.saveGeometry())
        p.set("window/splitter", self.splitter.saveState())
        if self._keep_tools:
            p.set("tools/brush", self.brush_slider.value())
            p.set("tools/smoothing", self.smooth_slider.value())
            p.set("canvas/points", self.act_cue.isChecked())
            p.set("canvas/hints", self.act_hints.isChecked())
            p.set("canvas/follow", self.act_follow.isChecked())
            p.set("viewer/edges", self.act_edges.isChecked())
            p.set("viewer/ghost", self.act_ghost.isChecked())
            p.set("mesh/up", self.mesh_up)
            p.set_export_options(self.export_options)
        self._sync_prefs()

    def _sync_prefs(self) -> None:
        why = self.prefs.sync()
        if why and not self._prefs_warned:
            self._prefs_warned = True
            log.warning("%s", why)
            self.notify(f"Preferences are not kept: {why}.", toast=False)

    # ================================================================= lifetime =============

    def closeEvent(self, e: QtGui.QCloseEvent) -> None:
        if getattr(self, "_closing", False):  # a close while the first one waits for the running step
            e.ignore()
            return
        if self.dialogs and self.unsaved_since_save and not self.ask(self._quit_question()):
            e.ignore()
            return
        self._save_prefs()
        for win in self._playbacks:
            if isValid(win):
                win.close()
        fitting = getattr(self, "_mesh_progress", None) is not None
        if fitting:
            self._mesh_progress.cancel()  # a fit stops at its next step (seconds), so the worker can finish
        # a shape step of a few seconds runs: its reply is handled as usual (the strokes it was generated from
        # marked so, the shape shown, autosaved with them), so that the autosave's canvas matches its recorded
        # steps (invalidated first, the step was recorded and its strokes autosaved as new ones)
        self._closing = True  # (the events handled meanwhile may bring a second close: ignored)
        if not self.finish_shape_step(self._say_finishing):
            log.warning("the running shape step did not finish in %d ms; closing without its reply",
                        CLOSE_STEP_WAIT_MS)
        self._closing = False
        self.engine.invalidate()
        if self._canvas_autosave_timer.isActive():  # strokes of the last seconds, not autosaved yet
            self._autosave()
        if self.engine.busy_on("autosave") and not self.engine.wait_for("autosave"):
            log.warning("the last autosave did not finish in time")
        if self.engine.busy:  # the wait below can take the rest of a step: say why the window is still there
            self._say_finishing()
        self.engine.shutdown(60000 if fitting else 10000)
        if self.autosave is not None:
            try:
                self.autosave.release()  # a clean exit: no crash marker
            except OSError as err:
                log.warning("could not remove the autosave lock: %s", err)
            self.autosave = None
        self.viewer.close_viewer()
        super().closeEvent(e)

    def finish_shape_step(self, say=None) -> bool:
        """Wait for a running shape step of ``CLOSE_FINISHES`` and handle its reply (its strokes are then marked
        generated), before the canvas is taken for good: closing, Save session, a study task's Done. ``say``: called
        first when there is one to wait for (a word on why the window does not answer). False when it did not
        finish in ``CLOSE_STEP_WAIT_MS``."""
        steps = self.engine.pending_kinds("shape")
        if not steps or not set(steps) <= CLOSE_FINISHES:
            return True
        if say is not None:
            say()
        return self.engine.wait_for("shape", CLOSE_STEP_WAIT_MS)

    def _say_finishing(self) -> None:
        """Why a closing window is still there (its wait for the running step handles no input)."""
        self.statusBar().showMessage("Finishing the step that is running, then closing\u2026")
        self.statusBar().repaint()


def _whole_at_least(least: int, what: str):
    """An argparse type: a whole number of at least ``least``, else the parser refuses it saying so (``what``: an
    example of what is meant)."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = least - 1
        if n < least:
            raise argparse.ArgumentTypeError(f"must be a whole number of at least {least} ({what}), not {text!r}")
        return n
    return parse


_resolution = _whole_at_least(4, "e.g. 64, 128 or 256")
"""``--resolution``: at least 4, the least a session meshes at (0 gave the saved preference without a word)."""
_threads = _whole_at_least(0, "0: torch's default")
"""``--threads``: 0 or more (a negative count went on to torch)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ga-sketching app", description="GA-Sketching desktop: model 3D shapes by "
                                "sketching them from several views.")
    p.add_argument("--category", choices=CATEGORIES, default="chair", help="shape category to start with")
    p.add_argument("--weights", metavar="PATH", help="a weights bundle to use for every category "
                   "(default: the bundled weights under assets/weights)")
    p.add_argument("--random-weights", action="store_true",
                   help="an untrained tiny network (development: the shapes are noise)")
    p.add_argument("--device", help="torch device for inference, e.g. cpu, cuda, cuda:1 or auto (default: "
                   "Edit > Preferences' choice, else the CPU)")
    p.add_argument("--resolution", type=_resolution, default=None, help="mesh resolution, marching cubes, at "
                   "least 4 (default: Edit > Preferences' choice, else 128)")
    p.add_argument("--threads", type=_threads, default=None, help="torch threads, 0: torch's default (default: Edit > "
                   "Preferences' choice, else all cores but one, which stays free for the window)")
    p.add_argument("--sync", action="store_true", help="run the engine on the GUI thread (debugging)")
    p.add_argument("--study", metavar="DIR", help="study mode: ask for a participant ID and run the tasks; the "
                   "results go to DIR/<participant>/ (docs/user_study.md)")
    p.add_argument("--tasks", metavar="FILE", help="study task list (JSON; default: a chair, then an airplane)")
    p.add_argument("--open", metavar="SESSION", help="open a saved session (folder or .zip) at start")
    p.add_argument("file", nargs="?", metavar="FILE", help="open FILE at start as if dropped on the window: a session "
                   "(folder, session.json or .zip), a sketch image or a point cloud")
    p.add_argument("--no-autosave", action="store_true", help="do not autosave (default: after every shape "
                   "step, to $GA_SKETCHING_AUTOSAVE_DIR or the user's data folder)")
    p.add_argument("--quit-after", type=float, default=0, help="close after N seconds without asking (smoke tests)")
    p.add_argument("--no-splash", action="store_true", help="no start-up splash screen")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    return p


def _open_when_ready(w: MainWindow, path: str, session: bool = True) -> None:
    """Open ``path`` once the engine has loaded (polls): a session (given up when loading failed, saying so),
    or with ``session=False`` whatever ``open_dropped`` opens (which says why when it cannot; a
    sketch image goes onto the canvas even without a model: drawing needs none)."""

    def attempt():
        if w.engine_state == "loading":
            QtCore.QTimer.singleShot(100, attempt)
        elif not session:
            w.open_dropped(path)
        else:  # without a model it says that the session was not opened, and why (was silent)
            w.open_session(path, confirm=False)

    QtCore.QTimer.singleShot(0, attempt)


def session_options(args: argparse.Namespace, pref: dict, weights: str | None = None) -> SessionOptions:
    """The engine's options from the command line (``build_parser``), Edit > Preferences' choice
    (``Preferences.engine``) and File > Use weights' bundle (``weights``): what the command line
    gives wins, for this run."""
    threads = pref["threads"] if args.threads is None else args.threads
    if args.weights or args.random_weights:
        weights = args.weights
    return SessionOptions(weights=weights, random_weights=args.random_weights,
                          device=args.device or pref["device"],
                          resolution=pref["resolution"] if args.resolution is None else args.resolution,
                          threads=None if threads == 0 else threads)


def run(argv: list[str], splash=None) -> int:
    """The desktop app (``ga-sketching app``); ``splash``: the start-up splash (``app.splash``) shown while the
    modules were imported, closed when the window shows itself."""
    from . import splash as splash_screen

    try:
        args = build_parser().parse_args(argv)
    except SystemExit:
        if splash is not None:
            splash.close()
        raise
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    app = splash_screen.application()
    prefs = Preferences()
    opts = session_options(args, prefs.engine(), prefs.weights())
    tasks = None
    if args.tasks:
        from model.study import StudyError, load_tasks

        try:
            tasks = load_tasks(args.tasks)
        except StudyError as e:
            if splash is not None:
                splash.close()
            print(f"error: {e}", file=sys.stderr)
            return 2
    if splash is not None:
        splash.step("Building the window and its 3D viewer\u2026")
    w = MainWindow(args.category, options=opts, sync=True if args.sync else None,
                   autosave_dir=False if args.no_autosave else None, study_dir=args.study, tasks=tasks)
    w.show()
    if splash is None:
        log.info("start-up: window shown")
    else:
        splash.finish()
        log.info("start-up: window shown %.3f s after the splash", splash_screen.elapsed() - splash.shown_at)
    QtCore.QTimer.singleShot(0, w.first_run_guide)
    if args.study:
        QtCore.QTimer.singleShot(0, w.study.start_dialog)
    if args.open:
        _open_when_ready(w, args.open)
    elif args.file:
        _open_when_ready(w, args.file, session=False)
    if args.quit_after:
        def quit_now():  # a smoke test's close asks nothing (the autosave keeps the work)
            w.dialogs = False
            w.close()

        QtCore.QTimer.singleShot(int(args.quit_after * 1000), quit_now)
    return app.exec()
