"""Session files, autosave, crash recovery and study mode in the real window (pytest-qt, Xvfb):

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app_study.py

Same engine as tests/test_app.py: a real ``Session`` on the fitted demo model, resolution 32, one
torch thread, synchronous worker; autosaves go to a temporary folder.
"""

import csv
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, chair_strokes, demo_one_thread, draw, draw_chair, key, pump  # noqa: E402,F401
from PySide6 import QtCore, QtWidgets  # noqa: E402

pytestmark = GUI_MARKS

Qt = QtCore.Qt


def model_three_steps(w, edit=True):
    """First sketch, a refinement from the reference sketch, a masked edit."""
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.shape is not None and w.shape.n_faces > 0, w.last_message
    w.set_view(120, 15)
    key(w, Qt.Key.Key_G)
    assert w.shape.kind == "refine"
    if edit:
        key(w, Qt.Key.Key_M)
        draw(w.canvas, [[(0.3, 0.2), (0.7, 0.2), (0.7, 0.45)]])
        key(w, Qt.Key.Key_P)
        draw(w.canvas, [[(0.35, 0.15), (0.5, 0.1), (0.65, 0.15)]])
        key(w, Qt.Key.Key_G)
        assert w.shape.kind == "edit"


def A(w):
    return w.engine.holder.session.A.numpy()


def same_shape(w1, w2):
    np.testing.assert_array_equal(A(w1), A(w2))
    np.testing.assert_array_equal(np.asarray(w1.shape.mesh.vertices), np.asarray(w2.shape.mesh.vertices))
    assert (w1.shape.n_views, w1.shape.scale, w1.shape.can_undo) == (w2.shape.n_views, w2.shape.scale,
                                                                     w2.shape.can_undo)


# ----------------------------------------------------------------------------------------------


def test_save_open_continue_in_the_app(make_window, tmp_path):
    w1 = make_window()
    model_three_steps(w1)
    w1._on_wheel(1)  # a scale step (with the zoomed sketch)
    assert w1.shape.kind == "scale"
    w1.set_view(200, 30)
    draw(w1.canvas, [[(0.3, 0.6), (0.6, 0.65)]])  # not generated yet
    w1.set_view(250, 30)  # ... kept as a draft
    draw(w1.canvas, [[(0.4, 0.4), (0.5, 0.3)]])
    assert (200, 30) in w1.drafts and w1.history.dirty
    path = tmp_path / "mine.zip"
    assert w1.save_session_to(path) and path.exists() and "Saved the session (4 steps)" in w1.last_message

    w2 = make_window(category="airplane")
    assert w2.open_session(path) and "Opened mine.zip: 4 steps replayed" in w2.last_message, w2.last_error
    assert w2.category == "chair" and w2.category_box.currentText() == "chair"
    same_shape(w1, w2)
    assert w2.viewer.n_faces == w1.shape.n_faces
    # the canvas comes back: view, strokes (vector), undo stack, drafts
    assert w2.key == (250, 30) and w2.history.dirty
    assert w2.history.current.ink == w1.history.current.ink
    np.testing.assert_array_equal(w2.history.current.raster(), w1.history.current.raster())
    assert len(w2.history.states) == len(w1.history.states) and w2.history.index == w1.history.index
    assert (200, 30) in w2.drafts
    # continue both: one more sketch, then undo -- the same as the uninterrupted session
    for w in (w1, w2):  # (two windows: only the active one gets shortcuts, so call the slots)
        assert w.generate() and w.shape.kind == "refine"
    same_shape(w1, w2)
    for w in (w1, w2):
        w.undo_shape()
        assert w.shape.kind == "undo"
    same_shape(w1, w2)
    # the recording went on: saving again gives all the steps
    assert w2.save_session_to(tmp_path / "more")
    doc = json.loads((tmp_path / "more" / "session.json").read_text())
    assert [s["kind"] for s in doc["steps"]] == ["generate", "refine", "edit", "scale", "refine", "undo"]


def test_save_session_as_over_a_session_folder_by_picking_its_session_json(make_window, tmp_path, monkeypatch):
    """Save session as, answered with an existing session folder's session.json (the file dialog goes into a
    folder typed as the name, so picking that file is how one saves over the folder; the dialog itself asked
    whether to replace it): the folder is saved over, not refused as 'a file of that name exists'."""
    w = make_window()
    model_three_steps(w, edit=False)
    folder = tmp_path / "mine"
    assert w.save_session_to(folder) and (folder / "session.json").is_file()
    w.generate()  # one more step: the save over it has three
    picked = []
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (picked.append(a), (str(folder / "session.json"),
                                                                          "Session folder (*)"))[1]))
    w.save_session_dialog()
    assert picked and "Saved the session (3 steps)" in w.last_message, (w.last_message, w.last_error)
    assert w.session_file == folder and not w.unsaved_since_save and w.windowTitle().startswith("mine")
    from model.recording import load_session

    assert len(load_session(folder).steps) == 3
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".mine")]  # nothing left beside it


def test_save_pressed_while_a_step_runs_saves_that_steps_strokes_as_generated(make_window, factory, tmp_path):
    """Generate, then Save session at once, while the step runs: the file took the canvas before the step's
    reply, so it held the step and its strokes as new ones (opened again, G put them into the shape a second
    time) and the title stayed marked changed. Save now lets the step finish first, as quitting does."""
    from app_support import SlowSession, wait_until

    from app.session_io import canvas_restore
    from model.recording import load_session

    w = make_window(session_factory=lambda c: SlowSession(factory(c), delay=1.0), sync=False)
    assert wait_until(lambda: w.ready, 30)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.engine.busy_on("shape")
    path = tmp_path / "mine.zip"
    assert w.save_session_to(path)
    assert wait_until(lambda: "Saved the session" in w.last_message and not w.engine.busy, 60), w.last_message
    assert w.has_shape and not w.history.dirty and not w.unsaved_since_save and not w.isWindowModified()
    sf = load_session(path)
    assert [st["kind"] for st in sf.steps] == ["generate"]
    _, hist, _ = canvas_restore(sf.canvas, sf.image)
    assert hist.current.ink and not hist.dirty  # the strokes are the shape's, not new ones


def test_a_session_asked_for_at_start_without_a_model_says_it_was_not_opened(make_window, tmp_path):
    """``ga-sketching app --open SESSION`` (or FILE, or a drop) without usable weights: the session was given up
    without a word (or with only "Generation is unavailable"), as if it had opened empty. It says that the
    session was not opened, why, and that Play back shows it without the model."""
    from app_support import wait_until

    from app.main_window import _open_when_ready
    from model.recording import Recorder
    from model.weights import WeightsError

    rec = Recorder("chair", None, {"resolution": 32})
    rec.record("generate", view=(30.0, 15.0), sketch=np.zeros((256, 256), np.float32))
    path = rec.save(tmp_path / "mine")

    def no_weights(category):
        raise WeightsError(f"no bundled weights for {category} yet")

    for session in (True, False):
        w = make_window(session_factory=no_weights)
        assert w.engine_state == "unavailable"
        _open_when_ready(w, str(path / "session.json"), session=session)
        assert wait_until(lambda w=w: "was not opened" in w.last_error, 5), (w.last_message, w.last_error)
        assert w.last_error.startswith("mine was not opened") and "no bundled weights" in w.last_error
        assert "Play back session" in w.last_error and not w.has_shape


def test_save_while_a_session_opens_is_refused_and_leaves_the_file_of_the_work_before(make_window, factory, tmp_path):
    """Ctrl+S while File > Open session replays another session (seconds; an opened mesh is fitted again): the
    save ran after the replay, so the work's own file got the opened session's steps beside the old canvas. It
    is refused until the session has opened."""
    from app_support import SlowSession, wait_until

    from model.recording import load_session

    w1 = make_window()
    model_three_steps(w1, edit=False)
    other = tmp_path / "other.zip"
    assert w1.save_session_to(other)
    w = make_window(session_factory=lambda c: SlowSession(factory(c), delay=0.5), sync=False)
    assert wait_until(lambda: w.ready, 30)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert wait_until(lambda: w.has_shape and not w.engine.busy, 30)
    mine = tmp_path / "mine"
    assert w.save_session_to(mine) and wait_until(lambda: not w.engine.busy, 30)
    before = (mine / "session.json").read_bytes()
    assert w.open_session(other, confirm=False) and w._pending_open is not None
    assert not w.save_session_to(mine) and "Still opening other.zip" in w.last_message
    assert wait_until(lambda: w._pending_open is None and not w.engine.busy, 60), w.last_message
    assert (mine / "session.json").read_bytes() == before and len(load_session(mine).steps) == 1
    assert w.session_file == other


def test_open_recent_lists_saved_and_opened_sessions_and_drops_gone_ones(make_window, tmp_path):
    w1 = make_window()
    model_three_steps(w1, edit=False)
    a, b = tmp_path / "a.zip", tmp_path / "b"
    assert w1.save_session_to(a) and w1.save_session_to(b)
    assert w1.prefs.recent() == [str(b.resolve()), str(a.resolve())]
    w1._fill_recent_menu()
    names = [x.text() for x in w1.recent_menu.actions() if not x.isSeparator()]
    assert names == ["&1 b", "&2 a.zip", "Clear the list"]
    w1.close()  # the list is in the preferences file: a new window has it
    w2 = make_window(category="airplane")
    assert w2.prefs.recent() == [str(b.resolve()), str(a.resolve())]
    w2._fill_recent_menu()
    next(x for x in w2.recent_menu.actions() if x.text() == "&2 a.zip").trigger()
    assert "Opened a.zip: 2 steps replayed" in w2.last_message, w2.last_error
    assert w2.category == "chair" and w2.prefs.recent()[0] == str(a.resolve())  # opened: to the top
    shutil.rmtree(b)
    assert not w2.open_recent(b) and "no longer exists" in w2.last_error
    assert w2.prefs.recent() == [str(a.resolve())]
    w2._clear_recent()
    w2._fill_recent_menu()
    assert [x.text() for x in w2.recent_menu.actions()] == ["(none)"]


def test_a_folder_session_opened_by_its_session_json_is_listed_in_open_recent_by_its_folder(make_window, tmp_path):
    """File > Open session picks a folder session's session.json: Open recent listed that file ("session.json"
    for every folder session, and the folder a second time beside it once saved), not the session's folder."""
    w1 = make_window()
    model_three_steps(w1, edit=False)
    a, b = tmp_path / "first", tmp_path / "second"
    assert w1.save_session_to(a) and w1.save_session_to(b)
    w2 = make_window(category="airplane")
    w2.prefs.clear_recent()
    for p in (a, b, a):
        assert w2.open_session(p / "session.json") and f"Opened {p.name}: 2 steps" in w2.last_message, w2.last_error
    assert w2.session_file == a and w2.prefs.recent() == [str(a.resolve()), str(b.resolve())]
    w2._fill_recent_menu()
    assert [x.text() for x in w2.recent_menu.actions() if not x.isSeparator()] == ["&1 first", "&2 second",
                                                                                   "Clear the list"]


def test_play_back_shows_each_recorded_step_without_touching_the_session(make_window, tmp_path):
    from app.playback import PlaybackWindow
    from model.recording import load_session

    w = make_window()
    model_three_steps(w)
    path = tmp_path / "s.zip"
    assert w.save_session_to(path)
    sf = load_session(path)
    state = (w.shape, w.history.current)
    pb = w.play_back(path)
    assert isinstance(pb, PlaybackWindow) and pb.isVisible() and pb.index == 0
    assert "#0 generate" in pb.step_label.text() and "step 1 of 3" in pb.step_label.text()
    for i, st in enumerate(sf.steps):
        pb.slider.setValue(i)
        assert pb.index == i and f"#{i} {st['kind']}" in pb.step_label.text()
        assert pb.viewer.n_faces == len(sf.mesh(st["mesh"]).faces) > 0
        assert not pb.sketch_label.pixmap().isNull()
    assert pb.viewer._view.as_tuple() == tuple(sf.steps[-1]["view"])  # the viewer is put at each step's view
    pb.slider.setValue(0)
    assert pb.viewer._view.as_tuple() == tuple(sf.steps[0]["view"]) != tuple(sf.steps[-1]["view"])
    pb.play_button.setChecked(True)
    pb._tick()
    pb._tick()
    assert pb.index == 2
    pb._tick()  # past the last step: stops
    assert not pb.play_button.isChecked() and not pb.timer.isActive()
    assert (w.shape, w.history.current) == state  # the window's own session is untouched
    (tmp_path / "bad.zip").write_text("no")
    assert w.play_back(tmp_path / "bad.zip") is None and "Could not play back the session" in w.last_error
    from shiboken6 import isValid

    pb.close()  # a closed playback window is deleted, with its viewer (six of them were kept before)
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
    assert not isValid(pb)
    pb2 = w.play_back(path)
    assert w._playbacks == [pb2]
    w.close()  # closing the main window closes the playback windows it opened
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
    assert not isValid(pb2)


def test_play_back_of_a_point_cloud_step_shows_the_shape_it_kept(qtbot, completion_demo, tmp_path):
    """A point cloud set or cleared leaves the shape as it was: Play back shows that shape at the cloud's
    steps (it showed 'no shape after this step': they record no mesh of their own)."""
    from app.playback import PlaybackWindow
    from model.cameras import View
    from model.recording import Recorder, engine_settings, load_session
    from model.session import Session

    s = Session("chair", model=completion_demo, resolution=32, history=8)
    rec = Recorder("chair", None, engine_settings(s))
    import cv2

    sk = np.zeros((256, 256), np.float32)
    for poly in chair_strokes(View(30.0, 15.0)):
        pts = (np.asarray(poly) * 255).round().astype(np.int32)
        cv2.polylines(sk, [pts], False, 1.0, 2)
    rec.generate(s, sk, View(30.0, 15.0))
    rec.set_points(s, np.random.default_rng(0).uniform(-0.3, 0.3, (500, 3)))
    rec.set_points(s, None)
    pb = PlaybackWindow(load_session(rec.save(tmp_path / "p.zip")))
    qtbot.addWidget(pb)
    faces = []
    for i in range(3):
        pb.slider.setValue(i)
        faces.append(pb.viewer.n_faces)
    assert faces[0] > 0 and faces == [faces[0]] * 3, faces
    pb.close()


def test_play_back_of_a_session_without_steps_says_so_and_leaves_no_window_behind(make_window, tmp_path, monkeypatch):
    """A session saved before its first step (strokes only) has nothing to play back: that is said,
    and no hidden window is left attached to the main window (one was, for every try); a later
    playback opens as usual."""
    from shiboken6 import isValid

    from app.playback import PlaybackWindow
    from model.recording import load_session

    def windows():  # the top-level widgets the main window holds
        return [c for c in w.findChildren(QtWidgets.QWidget) if c.isWindow()]

    w = make_window()
    draw_chair(w)
    empty = tmp_path / "strokes-only.zip"
    assert w.save_session_to(empty) and load_session(empty).steps == [], w.last_error
    before = windows()
    for _ in range(2):
        assert w.play_back(empty) is None
        assert "Could not play back the session" in w.last_error and "no steps to play back" in w.last_error
        QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
        assert windows() == before and w._playbacks == []
    key(w, Qt.Key.Key_G)
    assert w.has_shape and w.save_session_to(tmp_path / "one.zip")

    def broken(self, i):
        raise ValueError("a step that cannot be shown")

    with monkeypatch.context() as m:  # a failure later in the building (its viewer made): taken away too
        m.setattr(PlaybackWindow, "show_step", broken)
        assert w.play_back(tmp_path / "one.zip") is None and "a step that cannot be shown" in w.last_error
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
    assert windows() == before and w._playbacks == []
    pb = w.play_back(tmp_path / "one.zip")
    assert isinstance(pb, PlaybackWindow) and pb.isVisible() and pb.index == 0 and "step 1 of 1" in pb.step_label.text()
    assert w._playbacks == [pb] and windows() == [*before, pb]
    pb.close()
    QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
    assert not isValid(pb) and windows() == before


def _relaunch_after_crash(w1, crashed, make_window, monkeypatch):
    """``w1``'s autosave copied into the slot ``crashed`` whose lock names a dead process, then a new
    window that is asked to restore it and says yes: ``(new window, the questions it asked)``."""
    from app.main_window import MainWindow

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    shutil.copytree(w1.autosave.slot, crashed)
    (crashed / "lock.json").write_text(json.dumps({"pid": dead.pid, "host": w1.autosave.host, "started": "x"}))
    asked = []
    monkeypatch.setattr(MainWindow, "ask_restore", lambda self, text, answer: (asked.append(text), answer(True)))
    w2 = make_window()
    pump(50)
    return w2, asked


def test_autosave_after_every_step_and_restore_after_a_crash(make_window, tmp_path, monkeypatch):
    from model.recording import AutosaveStore, load_session

    root = tmp_path / "autosave"
    w1 = make_window()
    assert (w1.autosave.slot / "lock.json").exists()
    lock = json.loads((w1.autosave.slot / "lock.json").read_text())
    assert lock["pid"] == os.getpid()
    model_three_steps(w1, edit=False)
    rec = AutosaveStore.latest(w1.autosave.slot)
    assert rec is not None and len(load_session(rec).steps) == 2  # after every shape step
    # a crashed instance: the same autosave in a slot whose lock names a dead process
    crashed = root / "20200101T000000-1-abcdef"
    w2, asked = _relaunch_after_crash(w1, crashed, make_window, monkeypatch)
    assert asked and "did not close properly" in asked[0] and "2 shape steps" in asked[0]
    assert w2.shape is not None and "Restored the autosaved session" in w2.last_message
    same_shape(w1, w2)
    assert w2.key == w1.key and not crashed.exists()  # restored: the crashed slot is gone
    assert len(load_session(AutosaveStore.latest(w2.autosave.slot)).steps) == 2  # now w2's autosave
    # a clean exit removes the lock, so the next launch asks nothing
    slot = w2.autosave.slot
    w2.close()
    assert not (slot / "lock.json").exists()
    asked.clear()
    make_window()
    pump(50)
    assert not asked


def test_the_restore_offer_gives_the_autosaves_time_on_this_computers_clock(make_window, tmp_path, monkeypatch):
    """The offer said "last saved 2020-01-01T00:00:00.000Z": UTC, hours off the clock of a user elsewhere, in ISO
    form. It says the local time, to the minute."""
    import time

    w1 = make_window()
    model_three_steps(w1, edit=False)
    monkeypatch.setenv("TZ", "Asia/Tokyo")  # UTC+9, no daylight saving
    time.tzset()
    try:
        crashed = tmp_path / "autosave" / "20200101T000000-2-abcdef"
        rec_dir = next(d for d in w1.autosave.slot.iterdir() if d.is_dir())
        doc = json.loads((rec_dir / "session.json").read_text())
        doc["modified"] = "2020-01-01T00:00:00.000Z"
        (rec_dir / "session.json").write_text(json.dumps(doc))
        w2, asked = _relaunch_after_crash(w1, crashed, make_window, monkeypatch)
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    assert asked and "last saved 2020-01-01 09:00)" in asked[0], asked


def test_corrupt_or_newer_session_changes_nothing(make_window, tmp_path):
    from model.recording import AutosaveStore

    w = make_window()
    model_three_steps(w, edit=False)
    good = tmp_path / "good"
    assert w.save_session_to(good)
    shape, hist = w.shape, w.history
    auto = AutosaveStore.latest(w.autosave.slot) / "session.json"
    auto_bytes = auto.read_bytes()

    def variant(name, edit):
        p = tmp_path / name
        shutil.copytree(good, p)
        edit(p)
        return p

    def bump(p):
        d = json.loads((p / "session.json").read_text())
        d["format"] = 7
        (p / "session.json").write_text(json.dumps(d))

    def bad_replay(p):  # valid file, but its first step cannot run (nothing to undo)
        d = json.loads((p / "session.json").read_text())
        d["steps"].insert(0, {"index": 0, "kind": "undo", "category": "chair"})
        (p / "session.json").write_text(json.dumps(d))

    cases = [(variant("json", lambda p: (p / "session.json").write_text("{oops")), "not valid JSON"),
             (variant("png", lambda p: (p / "steps/0001_sketch.png").unlink()), "0001_sketch.png"),
             (variant("newer", bump), "newer GA-Sketching"),
             (variant("replay", bad_replay), "nothing to undo")]
    for p, why in cases:
        w.last_error = ""
        w.open_session(p, confirm=False)
        assert "Could not open the session" in w.last_error and why in w.last_error, (p, w.last_error)
        assert w.shape is shape and w.history is hist and w.category == "chair"
        assert auto.read_bytes() == auto_bytes  # the autosave is not clobbered
    w.set_view(200, 15)
    key(w, Qt.Key.Key_G)  # and the session goes on
    assert w.shape.n_views == 3


def test_study_two_participants_then_report(make_window, tmp_path):
    from app.main_window import build_parser
    from model.recording import load_session, replay
    from model.study import report

    assert build_parser().parse_args(["--study", "d", "--tasks", "t.json"]).study == "d"
    root = tmp_path / "study"
    w = make_window(study_dir=root)
    c = w.study
    answers = {"P1": ([5, 1, 4, 2, 4, 2, 5, 1, 4, 2], [2, 1, 2, 4, 2, 1]), "P2": ([3] * 10, [3] * 6)}
    for pid, (sus, tlx) in answers.items():
        assert c.begin(pid) and c.state == "task" and c.index == 0
        assert w.category == "chair" and not w.category_box.isEnabled() and c.bar.isVisible()
        assert w.shape is None  # a fresh session per task
        assert not w.switch_category("airplane", confirm=False)  # fixed during a task
        model_three_steps(w, edit=pid == "P1")
        pump(20)
        assert c.elapsed > 0 and "task 1 of 2" in c.label.text()
        assert c.done() and c.state == "task" and c.index == 1 and w.category == "airplane"
        assert w.shape is None
        draw_chair(w)
        key(w, Qt.Key.Key_G)
        assert c.done() and c.state == "questionnaire"
        if pid == "P1":  # through the dialog, clicking the answers
            dlg = c.show_questionnaires()
            assert not dlg.ok.isEnabled()
            for groups, vals in ((dlg.sus_groups, sus), (dlg.tlx_groups, tlx)):
                for g, v in zip(groups, vals):
                    g.button(v).click()
            assert dlg.ok.isEnabled()
            dlg.ok.click()
        else:
            assert c.submit_questionnaires(sus, tlx)
        assert c.state == "done" and "Thank you" in w.last_message and w.category_box.isEnabled()
    assert not c.begin("P1")  # an ID with results already is refused
    for pid in answers:
        rec = json.loads((root / pid / "study.json").read_text())
        assert rec["completed"] and [t["category"] for t in rec["tasks"]] == ["chair", "airplane"]
        for t in rec["tasks"]:
            assert (root / pid / t["mesh"]).exists() and t["seconds"] > 0
            assert len(load_session(root / pid / t["session"]).steps) == t["steps"]
    # a task's session replays headlessly to the recorded meshes
    net = w.engine.holder.session.model
    rep = replay(root / "P1" / "task1_chair", model_for=lambda cat: net, n_points=20000)
    assert rep.ok and len(rep.steps) == 3

    out = tmp_path / "report"
    res = report(root, out)
    assert res["participants"] == 2 and res["rows"] == 4 and not res["warnings"]
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert [(r["participant"], r["category"]) for r in rows] == [("P1", "chair"), ("P1", "airplane"),
                                                                  ("P2", "chair"), ("P2", "airplane")]
    assert (rows[0]["views"], rows[0]["edits"], rows[0]["steps"]) == ("2", "1", "3")
    assert (rows[2]["views"], rows[2]["edits"], rows[1]["views"]) == ("2", "0", "1")
    assert float(rows[0]["sus_score"]) == 85.0 and float(rows[2]["sus_score"]) == 50.0
    assert rows[0]["tlx_performance"] == "4" and rows[3]["tlx_mental"] == "3"
    assert all(float(r["seconds"]) > 0 for r in rows)
    # the interaction log: the airplane task drew the chair wireframe's strokes and nothing else
    from model.cameras import View

    n = len(chair_strokes(View(30.0, 15.0)))
    assert (rows[1]["strokes"], rows[1]["erasures"], rows[1]["stroke_undos"]) == (str(n), "0", "0")
    assert float(rows[1]["draw_seconds"]) > 0 and int(rows[0]["strokes"]) > 0
    events = load_session(root / "P1" / "task2_airplane").doc["events"]
    assert [e["kind"] for e in events].count("stroke") == n and all(e["view"] == [30, 15] for e in events)
    import cv2

    for name in ("sus.png", "tlx.png", "gallery.png"):
        img = cv2.imread(str(out / name))
        assert img is not None and img.std() > 10 and (img.min(-1) < 128).mean() > 0.005, name
    boards = sorted(p.name for p in (out / "storyboards").iterdir())
    assert boards == ["P1_task1_chair.png", "P1_task2_airplane.png", "P2_task1_chair.png", "P2_task2_airplane.png"]
    assert cv2.imread(str(out / "storyboards" / "P1_task1_chair.png")).shape[0] > 3 * 192  # a row per step


def test_study_menu_and_dialogs_exist(make_window, tmp_path, monkeypatch):
    from app.session_io import AUTOSAVE_ENV, autosave_root
    from app.study import ParticipantDialog

    monkeypatch.setenv(AUTOSAVE_ENV, str(tmp_path / "elsewhere"))
    assert autosave_root() == tmp_path / "elsewhere"
    monkeypatch.delenv(AUTOSAVE_ENV)
    assert autosave_root().name == "autosave"

    w = make_window(study_dir=tmp_path / "s")
    names = {a.text() for a in w.menuBar().actions()}
    assert "&Study" in names
    texts = {a.text() for a in w.actions()}
    for t in ("Save session", "Save session as\u2026", "Open session\u2026", "Autosave", "Recover autosave\u2026", "Start study\u2026",
              "Task done"):
        assert t in texts, t
    assert not w.act_study_done.isEnabled()
    dlg = ParticipantDialog(w, tmp_path / "s", w.study.tasks)
    dlg.pid.setText("bad id")
    dlg._check()
    assert "participant ID" in dlg.error.text() and dlg.result() == 0
    dlg.pid.setText("P9")
    dlg._check()
    assert dlg.result() == QtWidgets.QDialog.DialogCode.Accepted and dlg.participant == "P9"


def test_opening_a_bf16_recording_in_fp32_says_the_meshes_may_differ(make_window, tmp_path, monkeypatch):
    """A session saved on a machine whose CPU runs bf16 natively, opened on one without (fp32)."""
    import model.nets.common as common

    monkeypatch.setattr(common, "cpu_bf16_supported", lambda: False)
    w1 = make_window()
    model_three_steps(w1, edit=False)
    assert w1.save_session_to(tmp_path / "amx")
    doc_path = tmp_path / "amx" / "session.json"
    w2 = make_window()
    assert w2.open_session(tmp_path / "amx", confirm=False)
    assert "bf16" not in w2.last_message, w2.last_message
    doc = json.loads(doc_path.read_text())
    assert [st["bf16"] for st in doc["steps"]] == [False, False]
    for st in doc["steps"]:
        st["bf16"] = True  # as recorded where bf16 autocast ran
    doc["engine"]["bf16"] = True
    doc_path.write_text(json.dumps(doc))
    w3 = make_window()
    assert w3.open_session(tmp_path / "amx", confirm=False)
    assert "recorded under bf16 autocast" in w3.last_message and "may differ slightly" in w3.last_message
    same_shape(w2, w3)  # the same fp32 replay either way


def test_strokes_not_generated_yet_are_autosaved_and_restored_after_a_crash(make_window, tmp_path, monkeypatch):
    from app.main_window import CANVAS_AUTOSAVE_MS
    from model.recording import AutosaveStore, load_session

    root = tmp_path / "autosave"
    w1 = make_window()
    assert AutosaveStore.latest(w1.autosave.slot) is None  # nothing drawn: nothing autosaved
    draw_chair(w1)
    assert AutosaveStore.latest(w1.autosave.slot) is None  # not at once: a moment after the last edit
    pump(CANVAS_AUTOSAVE_MS + 500)
    rec = AutosaveStore.latest(w1.autosave.slot)
    assert rec is not None and load_session(rec).steps == []
    strokes = w1.history.current.ink
    w2, asked = _relaunch_after_crash(w1, root / "20200101T000000-2-abcdef", make_window, monkeypatch)
    assert asked and "sketches, no shape yet" in asked[0]
    assert not w2.has_shape and w2.history.current.ink == strokes and w2.history.dirty
    key(w2, Qt.Key.Key_G)  # and the drawing goes on to a shape
    assert w2.shape is not None and w2.shape.n_faces > 0


def test_study_task_conditions_fix_the_interface_for_that_task(make_window, tmp_path):
    import cv2

    from model.study import Task, report

    root = tmp_path / "study"
    locked = {"shadow": True, "mirror": False, "photo": False, "points": True}
    w = make_window(study_dir=root, tasks=(Task("chair", conditions=locked), Task("chair", name="chair-free")))
    c = w.study
    photo = tmp_path / "photo.png"
    img = np.full((64, 64), 230, np.uint8)
    img[16:48, 16:48] = 20
    cv2.imwrite(str(photo), img)
    assert c.begin("P1") and c.state == "task"
    assert w.act_shadow.isChecked() and not w.act_shadow.isEnabled() and not w.check_shadow.isEnabled()
    assert w.act_cue.isChecked() and not w.act_cue.isEnabled()
    assert w.mirror_mode is None and not w.act_mirror.isChecked() and not w.act_mirror.isEnabled()
    assert not w.load_photo(photo) and "not part of this study task" in w.last_message and w.photo is None
    key(w, Qt.Key.Key_S)  # the shadow's shortcut does nothing while locked
    assert w.act_shadow.isChecked()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape and w.act_shadow.isChecked()  # (it goes off after the first shape when not fixed)
    assert c.done() and c.index == 1 and c.state == "task"
    assert w.act_shadow.isEnabled() and w.act_mirror.isEnabled() and w.act_mirror.isChecked()  # the default
    assert w.load_photo(photo)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert not w.act_shadow.isChecked()
    assert c.done() and c.state == "questionnaire"
    rec = json.loads((root / "P1" / "study.json").read_text())
    assert rec["tasks"][0]["conditions"] == locked and "conditions" not in rec["tasks"][1]
    assert c.submit_questionnaires([3] * 10, [3] * 6)
    report(root, tmp_path / "report")
    rows = list(csv.DictReader((tmp_path / "report" / "study.csv").open()))
    assert [(r["condition_shadow"], r["condition_mirror"], r["condition_hints"]) for r in rows] == [
        ("1", "0", ""), ("", "", "")]


def test_recover_autosave_restores_the_work_as_unsaved_not_as_a_file_of_the_users(make_window, tmp_path):
    """File > Recover autosave after a clean quit: the work comes back as this window's unsaved work (Untitled,
    quit and New ask first), not as a session file in the autosave folder (which is pruned): Ctrl+S asks where
    to save, and Open recent does not list the autosave."""
    w1 = make_window()
    model_three_steps(w1, edit=False)
    w1.close()  # a clean quit (no dialogs: nothing asked); its autosave stays for Recover
    w2 = make_window()
    assert w2.recover_autosave() and w2.has_shape, w2.last_message
    assert "Restored the autosaved session" in w2.last_message
    same_shape(w1, w2)
    assert w2.session_file is None and w2.unsaved_since_save and w2.isWindowModified()
    assert w2.windowTitle().startswith("Untitled")
    assert not any("autosave" in str(p) for p in w2.prefs.recent())
    asked = []
    w2.dialogs, w2.ask = True, lambda q: (asked.append(q), False)[1]
    assert not w2.new_session() and asked and w2.has_shape  # New asks, and No keeps the work
    w2.dialogs = False


def test_a_recovered_autosave_stays_on_disk_until_this_windows_autosave_holds_it(make_window, tmp_path,
                                                                                monkeypatch):
    """File > Recover autosave with File > Autosave off, or with an autosave that fails (a full disk): the
    recovered autosave stays on disk (it was deleted at once, leaving the work only in memory), and goes once
    this window's own autosave holds the work."""
    from model.recording import AutosaveStore, load_session

    w1 = make_window()
    model_three_steps(w1, edit=False)
    old = w1.autosave.slot
    w1.close()  # a clean quit: its autosave stays for Recover
    w2 = make_window()
    w2.act_autosave.setChecked(False)
    assert w2.recover_autosave() and w2.has_shape, w2.last_message
    assert AutosaveStore.latest(old) is not None and not (old / "lock.json").exists()  # kept, not offered as a crash
    assert AutosaveStore.latest(w2.autosave.slot) is None
    w2.act_autosave.setChecked(True)
    real = w2.autosave.save
    monkeypatch.setattr(w2.autosave, "save", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    w2._autosave()
    pump(20)
    assert "Autosave failed" in w2.last_error and AutosaveStore.latest(old) is not None  # still the only copy
    monkeypatch.setattr(w2.autosave, "save", real)
    w2._autosave()
    pump(20)
    assert len(load_session(AutosaveStore.latest(w2.autosave.slot)).steps) == 2
    assert not old.exists()  # now w2's autosave holds the work: the recovered one goes


def test_an_autosave_opened_by_hand_is_restored_as_unsaved_work_not_a_file_save_writes_into(make_window, tmp_path):
    """File > Open session of a session.json in the autosave folder (docs/user_study.md names where it is): it
    became the window's session file, so Ctrl+S saved into the autosave folder, which is pruned (the work gone
    a few launches later) and Open recent listed it. It is restored as Recover autosave restores one; an
    autosave of an instance still running is opened the same way and left where it is."""
    from model.recording import AutosaveStore

    w1 = make_window()
    model_three_steps(w1, edit=False)
    old = w1.autosave.slot
    w1.close()
    w2 = make_window()
    w2.prefs.clear_recent()
    assert w2.open_session(AutosaveStore.latest(old) / "session.json"), w2.last_error
    assert "Restored the autosaved session: 2 steps" in w2.last_message and w2.has_shape
    assert w2.session_file is None and w2.unsaved_since_save and w2.prefs.recent() == []
    assert not old.exists()  # w2's own autosave holds it now, as after Recover autosave
    w3 = make_window()
    running = AutosaveStore.latest(w2.autosave.slot)
    assert w3.open_session(running / "session.json") and w3.session_file is None and w3.prefs.recent() == []
    assert AutosaveStore.latest(w2.autosave.slot) == running and (w2.autosave.slot / "lock.json").exists()


def test_a_late_yes_to_the_restore_offer_asks_before_replacing_work_done_since(make_window, tmp_path, monkeypatch):
    """The crash-restore offer does not block: a user who draws and generates first and answers Yes later is
    asked before that work is replaced, and No keeps it (the offer's Yes was the old work's, not a new one's)."""
    from app.main_window import MainWindow

    w1 = make_window()
    model_three_steps(w1, edit=False)
    answers = []
    monkeypatch.setattr(MainWindow, "ask_restore", lambda self, text, answer: answers.append(answer))
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    crashed = tmp_path / "autosave" / "20200101T000000-3-abcdef"
    shutil.copytree(w1.autosave.slot, crashed)
    (crashed / "lock.json").write_text(json.dumps({"pid": dead.pid, "host": w1.autosave.host, "started": "x"}))
    w2 = make_window()
    pump(50)
    assert len(answers) == 1  # offered, not answered yet
    w2.set_view(200, 15)
    draw_chair(w2)
    key(w2, Qt.Key.Key_G)
    assert w2.has_shape and w2.shape.n_views == 1 and w2.unsaved_since_save
    mine = A(w2)
    asked = []
    w2.dialogs, w2.ask = True, lambda q: (asked.append(q), False)[1]
    answers[0](True)  # the late Yes
    assert asked and "Restore the autosaved session?" in asked[0] and "will be lost" in asked[0]
    np.testing.assert_array_equal(A(w2), mine)  # No: the new work stays
    w2.ask = lambda q: True
    answers[0](True)  # asked again, Yes: the autosave replaces it
    w2.dialogs = False
    assert w2.shape.n_views == 2 and "Restored the autosaved session" in w2.last_message


def test_strokes_drawn_just_before_quitting_are_in_the_autosave(make_window, tmp_path):
    """The canvas autosaves a moment after the last edit (``CANVAS_AUTOSAVE_MS``); a quit within that moment
    autosaves at once, so File > Recover autosave gets the last strokes too."""
    from model.recording import AutosaveStore, load_session

    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    w1.set_view(120, 15)
    draw(w1.canvas, [[(0.2, 0.9), (0.8, 0.9)]])  # and quit at once
    assert w1._canvas_autosave_timer.isActive()
    ink, slot = w1.history.current.ink, w1.autosave.slot
    asked = []  # the question says so (it said "the last autosave (after the last shape step)", as if not)
    w1.dialogs, w1.ask = True, lambda q: (asked.append(q), True)[1]
    w1.close()
    assert asked and "not generated yet included" in asked[0] and "after the last shape step" not in asked[0]
    rec = AutosaveStore.latest(slot)
    assert rec is not None and load_session(rec).canvas is not None
    w2 = make_window()
    assert w2.recover_autosave()
    assert w2.key == (120, 15) and w2.history.current.ink == ink and w2.history.dirty


def test_closing_while_a_step_runs_autosaves_its_strokes_as_generated(make_window, factory):
    """Generate, turn to 120\u00b0, draw, Generate and close at once, while that refine runs: the close handled the
    step's reply only after dropping it, so the autosave recorded the step "Refined at 120\u00b0" with a canvas
    on which the 120\u00b0 strokes were still new; after Recover autosave, G aggregated them a second time. The
    close now waits for the step and handles its reply first (and a close with nothing to save still closes)."""
    from app_support import SlowSession, wait_until

    w1 = make_window(session_factory=lambda c: SlowSession(factory(c), delay=1.0), sync=False)
    assert wait_until(lambda: w1.ready, 30)
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert wait_until(lambda: w1.has_shape and not w1.engine.busy, 30), w1.last_message
    w1.set_view(120, 15)
    assert wait_until(lambda: not w1.engine.busy, 30)  # the reference sketch
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.engine.busy_on("shape") and w1._canvas_autosave_timer.isActive()
    assert w1.close() and not w1.isVisible()
    assert w1.shape.n_views == 2 and not w1.history.dirty  # the reply was handled before the window went
    w2 = make_window()
    assert w2.recover_autosave() and w2.shape.n_views == 2, w2.last_message
    assert w2.key == (120, 15) and w2.history.current.ink and not w2.history.dirty  # generated, not new
    w3 = make_window(session_factory=lambda c: SlowSession(factory(c), delay=1.0), sync=False, autosave_dir=False)
    assert wait_until(lambda: w3.ready, 30)
    draw_chair(w3)
    key(w3, Qt.Key.Key_G)
    assert w3.engine.busy_on("shape")
    assert w3.close() and not w3.isVisible() and w3.has_shape


def test_starting_a_study_asks_before_unsaved_work_goes(make_window, tmp_path):
    """Each task starts with an empty canvas: a study started over unsaved work (e.g. a restored autosave) asks
    first, and No keeps the work and starts nothing."""
    w = make_window(study_dir=tmp_path / "study")
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    asked = []
    w.dialogs, w.ask = True, lambda q: (asked.append(q), False)[1]
    assert not w.study.begin("P1") and asked and "Start the study?" in asked[0]
    assert w.has_shape and w.study.state == "idle" and not (tmp_path / "study" / "P1").exists()
    w.ask = lambda q: True
    assert w.study.begin("P1")
    w.study.dialog.done(0)  # the first task's prompt: Start
    assert w.study.state == "task" and not w.has_shape
    w.study.abort()
    w.dialogs = False


def test_the_questionnaires_stay_open_on_esc_and_study_menu_reopens_them(make_window, tmp_path):
    from PySide6.QtTest import QTest as T

    w = make_window(study_dir=tmp_path / "study", tasks=(__import__("model.study", fromlist=["Task"]).Task("chair"),))
    c = w.study
    assert c.begin("P1") and not w.act_study_questionnaires.isEnabled()
    assert c.done() and c.state == "questionnaire" and w.act_study_questionnaires.isEnabled()
    dlg = c.show_questionnaires()
    dlg.sus_groups[0].button(4).click()
    T.keyClick(dlg, Qt.Key.Key_Escape)
    assert dlg.isVisible() and dlg.sus_groups[0].checkedId() == 4 and "press Submit" in dlg.missing.text()
    dlg.close()  # the window's close button: kept open too
    assert dlg.isVisible()
    assert c.show_questionnaires() is dlg  # one dialog, raised
    dlg.hide()  # (however it went away) the menu brings the questionnaires back
    w.act_study_questionnaires.trigger()
    assert isinstance(c.dialog, type(dlg)) and c.dialog.isVisible()
    assert c.submit_questionnaires([3] * 10, [3] * 6) and c.state == "done"
    assert not w.act_study_questionnaires.isEnabled() and c.show_questionnaires() is None


def test_abort_while_a_task_saves_or_the_next_gets_ready_ends_the_study(make_window, tmp_path, monkeypatch):
    """Abort between Done and the save's reply: the saved task still goes into the record, and no next task
    starts; abort while the next task gets ready: it does not start (and runs with no conditions unlocked)."""
    from model.study import Task

    root = tmp_path / "study"
    w = make_window(study_dir=root, tasks=(Task("chair"), Task("chair", conditions={"shadow": True}), Task("chair")))
    c = w.study
    saves, readies = [], []
    real_save, real_fresh = w.save_study_task, w.start_fresh
    monkeypatch.setattr(w, "save_study_task", lambda *a: saves.append(a))
    assert c.begin("P1")
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert c.done() and c.state == "saving" and len(saves) == 1
    assert not w.new_session(confirm=False) and "a moment" in w.last_message  # the study's fresh session comes
    c.abort()
    assert c.state == "idle" and not c.bar.isVisible()
    real_save(*saves[0])  # the save's reply comes after the abort
    rec = json.loads((root / "P1" / "study.json").read_text())
    assert rec["aborted"] and len(rec["tasks"]) == 1 and c.state == "idle" and c.index == 0
    # abort while the next task gets ready
    monkeypatch.setattr(w, "save_study_task", real_save)
    monkeypatch.setattr(w, "start_fresh", lambda cat, on_ready=None, mirror=None: readies.append(on_ready))
    assert c.begin("P2")
    monkeypatch.setattr(w, "start_fresh", real_fresh)
    assert c.state == "starting" and len(readies) == 1
    c.abort()
    readies[0](True)  # the fresh session's reply, after the abort
    assert c.state == "idle" and not c.done() and w.act_shadow.isEnabled()
    rec = json.loads((root / "P2" / "study.json").read_text())
    assert rec["aborted"] and rec["tasks"] == []


def test_done_without_a_shape_and_abort_ask_first_and_meshes_or_clouds_are_not_opened_in_a_study(make_window, tmp_path):
    import trimesh

    w = make_window(study_dir=tmp_path / "study")
    c = w.study
    assert c.begin("P1")
    asked = []
    w.dialogs, w.ask = True, lambda q: (asked.append(q), False)[1]
    assert not c.done_asked() and "without a shape" in asked[-1] and c.state == "task"
    c.abort_asked()
    assert "Abort the study?" in asked[-1] and c.state == "task"
    mesh = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.5, 0.4, 0.3)).export(mesh)
    assert not w.act_open_mesh.isEnabled()
    assert not w.open_mesh(mesh) and "cannot be opened during a study" in w.last_message and not w.has_shape
    cloud = tmp_path / "cloud.xyz"
    np.savetxt(cloud, np.random.default_rng(0).uniform(-0.3, 0.3, (500, 3)))
    assert not w.act_load_points.isEnabled()
    assert not w.load_points(cloud) and "cannot be loaded during a study" in w.last_message
    w.ask = lambda q: True
    assert c.done_asked() and c.state == "starting" and c.index == 1  # told yes: done, the next task's prompt shows
    c.dialog.done(0)
    assert c.state == "task"
    c.abort_asked()
    assert c.state == "idle" and w.act_open_mesh.isEnabled() and w.act_load_points.isEnabled()
    w.dialogs = False


def test_a_study_the_app_stopped_in_goes_on_under_the_same_id(make_window, tmp_path):
    from model.study import Task, report

    root = tmp_path / "study"
    tasks = (Task("chair", name="warm-up", practice=True), Task("chair"), Task("airplane"))
    w1 = make_window(study_dir=root, tasks=tasks)
    assert w1.study.begin("P1")
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.study.done() and w1.study.index == 1  # then the app "crashes" during task 2: w1 is left as it is

    w2 = make_window(study_dir=root)  # launched again, with the default task list
    c = w2.study
    assert not c.begin("P1") and "stopped before it was finished (1 of 3 tasks done)" in w2.last_error
    assert not (root / "P1" / "task2_chair").exists()
    asked = []
    w2.dialogs, w2.ask = True, lambda q: (asked.append(q), False)[1]
    assert not c.begin("P1") and "Continue it at task 2 of 3 (chair" in asked[-1] and c.state == "idle"
    w2.dialogs = False
    said, notify = [], w2.notify
    w2.notify = lambda text, *a, **k: (said.append(text), notify(text, *a, **k))
    assert c.begin("P1", resume=True) and c.state == "task" and c.index == 1
    assert c.tasks == tasks and "P1's study goes on with the task list it started with: 1 of 3" in said[0]
    assert w2.shape is None and w2.category == "chair"
    draw_chair(w2)
    key(w2, Qt.Key.Key_G)
    assert c.done() and c.index == 2 and w2.category == "airplane"
    draw_chair(w2)
    key(w2, Qt.Key.Key_G)
    assert c.done() and c.state == "questionnaire"
    assert c.submit_questionnaires([3] * 10, [3] * 6) and c.state == "done"
    rec = json.loads((root / "P1" / "study.json").read_text())
    assert rec["completed"] and [t["index"] for t in rec["tasks"]] == [0, 1, 2]
    assert [bool(t.get("restarted")) for t in rec["tasks"]] == [False, True, False]
    assert [r["task"] for r in rec["resumed"]] == [1]
    rows = report(root, tmp_path / "report")
    assert rows["participants"] == 1 and rows["rows"] == 3
    got = list(csv.DictReader(open(tmp_path / "report" / "study.csv")))
    assert [r["restarted"] for r in got] == ["0", "1", "0"]
    # a complete study is refused, saying so; the next participant gets the launch's own task list
    assert not c.begin("P1", resume=True) and "has completed the study" in w2.last_error
    assert c.begin("P2") and len(c.tasks) == 2 and c.index == 0
    c.abort()
    assert not c.begin("P2", resume=True) and "was aborted" in w2.last_error


def test_after_a_resumed_study_the_start_dialog_lists_the_tasks_a_new_participant_gets(make_window, tmp_path):
    from model.study import DEFAULT_TASKS, Task, new_record, write_record

    root = tmp_path / "study"
    write_record(root, new_record("P1", (Task("airplane", name="warm-up", practice=True), Task("airplane"))))
    w = make_window(study_dir=root)  # launched with the default task list
    c = w.study
    assert c.begin("P1", resume=True) and [t.category for t in c.tasks] == ["airplane", "airplane"]
    c.abort()
    c.start_dialog()
    listed = [lab.text() for lab in c.dialog.findChildren(QtWidgets.QLabel) if lab.text().startswith("1. ")]
    c.dialog.reject()
    assert listed == ["\n".join(f"{i + 1}. {t.prompt}" for i, t in enumerate(DEFAULT_TASKS))]
    assert c.begin("P2") and c.tasks == DEFAULT_TASKS  # what the dialog listed is what P2 runs


def test_a_study_stopped_before_its_questionnaires_goes_on_with_them(make_window, tmp_path):
    from app.study import ParticipantDialog
    from model.study import Task

    root = tmp_path / "study"
    w1 = make_window(study_dir=root, tasks=(Task("chair"),))
    assert w1.study.begin("P1")
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.study.done() and w1.study.state == "questionnaire"  # the app stops with the questionnaires open
    w2 = make_window(study_dir=root)
    dlg = ParticipantDialog(w2, root, w2.study.tasks)
    dlg.pid.setText("P1")
    dlg._check()
    assert dlg.result() == QtWidgets.QDialog.DialogCode.Accepted and dlg.participant == "P1"  # begin() asks
    assert w2.study.begin("P1", resume=True) and w2.study.state == "questionnaire"
    assert w2.study.submit_questionnaires([4] * 10, [2] * 6)
    rec = json.loads((root / "P1" / "study.json").read_text())
    assert rec["completed"] and len(rec["tasks"]) == 1 and not rec["tasks"][0].get("restarted")
    assert rec["resumed"][0]["task"] == 1 and "restarted" not in rec
    dlg2 = ParticipantDialog(w2, root, w2.study.tasks)
    dlg2.pid.setText("P1")
    dlg2._check()
    assert "has completed the study" in dlg2.error.text() and dlg2.result() != QtWidgets.QDialog.DialogCode.Accepted


def test_the_study_bar_shows_its_clock_in_characters_its_font_has(make_window, tmp_path):
    """The study bar's elapsed time came after a stopwatch sign (U+23F1) that common fonts lack (DejaVu, the
    fallback of many Linux desktops): every participant saw a box before the time; now the bar is plain text."""
    from PySide6 import QtGui

    w = make_window(study_dir=tmp_path / "study")
    assert w.study.begin("P1") and w.study.state == "task"
    text = w.study.label.text()
    assert "0:0" in text
    fm = QtGui.QFontMetrics(w.study.label.font())
    assert all(fm.inFontUcs4(ord(ch)) for ch in text), [ch for ch in text if not fm.inFontUcs4(ord(ch))]
    w.study.abort()


def test_after_a_participant_s_last_task_the_next_start_and_quitting_do_not_call_the_work_unsaved(make_window,
                                                                                                   tmp_path):
    """The last task's shape stays in the window after the study, saved in the task's session file, yet the title
    marked it changed and starting the next participant asked "the current shape and sketches that are not saved
    in a session file will be lost" (so did quitting): now the work a task saved counts as saved; what is drawn
    after Done does not."""
    from model.study import Task

    w = make_window(study_dir=tmp_path / "study", tasks=[Task("chair", "Model a chair.", "chair")])
    assert w.study.begin("P1") and w.study.state == "task"
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape and w.unsaved_since_save
    assert w.study.done() and w.study.state == "questionnaire"
    assert w.has_shape and not w.unsaved_since_save and not w.isWindowModified()
    assert w.study.submit_questionnaires([3] * 10, [2] * 6)
    asked = []
    w.dialogs, w.ask = True, lambda q: (asked.append(q), True)[1]
    assert w.study.begin("P2")
    assert not asked  # nothing to lose: P1's task is in its session file
    w.study.dialog.done(0)
    draw_chair(w)  # P2's work, not saved yet: asked about
    key(w, Qt.Key.Key_G)
    assert w.study.done() and w.study.state == "questionnaire" and not w.unsaved_since_save
    draw(w.canvas, [[(0.1, 0.1), (0.3, 0.1)]])  # drawn after Done: in no file
    assert w.unsaved_since_save
    w.study.abort()
    w.dialogs = False


def test_done_pressed_while_a_step_runs_saves_the_task_with_that_steps_strokes_as_generated(make_window, factory,
                                                                                           tmp_path):
    """Generate, then Done at once, while the step runs: the task's session file took the canvas before the
    step's reply, so its strokes were saved as new (not generated; opened again they would go into the shape a
    second time) and the window called its shape unsaved after the last task. Done now lets the step finish."""
    from app_support import SlowSession, wait_until

    from app.session_io import canvas_restore
    from model.recording import load_session
    from model.study import Task

    w = make_window(session_factory=lambda c: SlowSession(factory(c), delay=1.0), sync=False,
                    study_dir=tmp_path / "study", tasks=[Task("chair", "Model a chair.", "chair")])
    assert wait_until(lambda: w.ready, 30)
    assert w.study.begin("P1") and wait_until(lambda: w.study.state == "task", 30)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.engine.busy_on("shape")
    assert w.study.done()
    assert wait_until(lambda: w.study.state == "questionnaire", 60), w.last_message
    assert w.has_shape and not w.history.dirty and not w.unsaved_since_save
    sf = load_session(tmp_path / "study" / "P1" / "task1_chair")
    assert [st["kind"] for st in sf.steps] == ["generate"]
    _, hist, _ = canvas_restore(sf.canvas, sf.image)
    assert hist.current.ink and not hist.dirty  # the strokes are the shape's, not new ones
    w.study.abort()


def test_the_questionnaires_keep_the_size_they_open_at_with_every_item_still_to_answer(qtbot):
    """The line under the questions listing the items still to answer (all 16 at first) was one line, so the
    dialog opened about 950 px wide instead of its 760 (wider than a small laptop's window); it wraps now."""
    from app.study import QuestionnaireDialog

    dlg = QuestionnaireDialog()
    qtbot.addWidget(dlg)
    dlg.show()
    pump(50)
    assert "TLX Q6" in dlg.missing.text() and dlg.width() <= 780, dlg.width()


def test_a_participant_id_typed_in_another_case_is_refused_naming_the_participant(make_window, tmp_path):
    """After a crash in P1's second task the operator typed p1: a new study started for p1 at task 1, beside P1's
    (on Linux two folders; on macOS and Windows one, with P1's record in it), and P1 never went on. Now an ID that
    is an existing participant's but for case is refused, naming that participant, in the start dialog too."""
    from app.study import ParticipantDialog
    from model.study import DEFAULT_TASKS

    root = tmp_path / "study"
    w1 = make_window(study_dir=root)
    assert w1.study.begin("P1")
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.study.done() and w1.study.index == 1  # the app "crashes" in task 2

    w2 = make_window(study_dir=root)
    c = w2.study
    assert not c.begin("p1", resume=True) and c.state == "idle"
    assert "P1 is already a participant" in w2.last_error and "type P1" in w2.last_error
    assert sorted(p.name for p in root.iterdir()) == ["P1"]
    dlg = ParticipantDialog(w2, root, DEFAULT_TASKS)
    dlg.pid.setText("p1")
    dlg._check()
    assert "P1 is already a participant" in dlg.error.text() and not hasattr(dlg, "participant")
    dlg.deleteLater()
    assert c.begin("P1", resume=True) and c.index == 1  # the participant meant goes on
    c.abort()
    assert c.begin("P2") and c.state == "task"  # other IDs as before
    c.abort()
