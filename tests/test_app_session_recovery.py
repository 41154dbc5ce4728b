"""Opening damaged sessions, autosave without a model or while a session opens, and picking which autosave
File > Recover autosave restores (app/window_files.py)."""

import json

import cv2
import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, draw_chair, gated_factory, key, pump, wait_until  # noqa: E402,F401
from PySide6.QtCore import Qt  # noqa: E402

pytestmark = GUI_MARKS


def _sketch_png(tmp_path):
    img = np.full((256, 256), 255, np.uint8)
    cv2.rectangle(img, (70, 60), (190, 200), 0, 3)
    p = tmp_path / "box.png"
    cv2.imwrite(str(p), img)
    return p


def _saved(w, path):
    assert w.save_session_to(path), w.last_message
    wait_until(lambda: not w.engine.busy_on("save"), 20)
    assert (path / "session.json").is_file(), w.last_message
    return path


def test_a_damaged_canvas_image_leaves_the_rest_of_the_session_to_open(make_window, tmp_path):
    """A truncated canvas PNG (the loaded sketch image under the strokes) made the whole session unopenable.
    The rest opens (the shape, the strokes), the message names the damaged file, and Save does not write over
    the folder that still holds it."""
    w1 = make_window()
    assert w1.load_sketch(_sketch_png(tmp_path))
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.has_shape
    draw(w1.canvas, [[(0.2, 0.8), (0.8, 0.8)]])  # not generated yet
    p = _saved(w1, tmp_path / "s")
    bases = json.loads((p / "session.json").read_text())["canvas"]["bases"]
    assert bases
    damaged = p / bases[0]
    damaged.write_bytes(damaged.read_bytes()[:60])
    before = damaged.read_bytes()
    w2 = make_window()
    assert w2.open_session(p, confirm=False), w2.last_message
    assert w2.has_shape and w2.shape.n_faces == w1.shape.n_faces
    assert w2.history.current.ink == w1.history.current.ink and w2.history.current.base is None
    assert bases[0] in w2.last_error and "left out" in w2.last_error
    assert w2.session_file is None and w2.unsaved_since_save  # not the file's: Save asks where
    assert not w2.save_session_to(p) and "Not saved" in w2.last_message
    assert damaged.read_bytes() == before
    assert w2.save_session_to(tmp_path / "new")  # elsewhere it saves
    wait_until(lambda: not w2.engine.busy_on("save"), 20)
    assert (tmp_path / "new" / "session.json").is_file()


def test_a_damaged_step_sketch_opens_the_steps_before_it(make_window, tmp_path):
    """A garbage step sketch: the steps before it open, the message says which steps were left out and why."""
    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    first = w1.shape.n_faces
    w1.set_view(120, 15)
    key(w1, Qt.Key.Key_G)
    assert w1.shape.kind == "refine"
    p = _saved(w1, tmp_path / "s")
    steps = json.loads((p / "session.json").read_text())["steps"]
    (p / steps[1]["sketch"]).write_bytes(b"not a png at all")
    w2 = make_window()
    assert w2.open_session(p, confirm=False), w2.last_message
    assert w2.has_shape and w2.shape.n_faces == first and w2.shape.n_views == 1
    assert "the last 1 shape step (from step 2 of 2" in w2.last_error and steps[1]["sketch"] in w2.last_error
    assert (p / steps[1]["sketch"]).read_bytes() == b"not a png at all"


def _no_model(category):
    raise FileNotFoundError(f"no weights for {category} (test)")


def _as_crashed(w, root):
    """A copy of ``w``'s autosave in a slot of ``root`` whose lock names a process that has ended (a crash)."""
    import shutil
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    slot = root / f"20200101T000000-{dead.pid}-abcdef"
    shutil.copytree(w.autosave.slot, slot)
    (slot / "lock.json").write_text(json.dumps({"pid": dead.pid, "host": w.autosave.host, "started": "x"}))
    return slot


def test_drawing_without_a_model_is_autosaved_and_restored_after_a_crash(make_window, tmp_path, monkeypatch):
    """The app opens without weights and lets you draw: the drawing was never autosaved (a crash lost it), and
    an autosave was offered only once a model had loaded. Now both work without a model."""
    from app.main_window import MainWindow
    from model.recording import AutosaveStore, load_session

    w1 = make_window(session_factory=_no_model)
    assert w1.engine_state == "unavailable"
    draw_chair(w1)
    assert w1._canvas_autosave_timer.isActive()
    w1._canvas_autosave_timer.timeout.emit()  # (as its 3 s run out)
    rec = AutosaveStore.latest(w1.autosave.slot)
    assert rec is not None and load_session(rec).steps == [], w1.last_message
    strokes = w1.history.current.ink
    crashed = _as_crashed(w1, tmp_path / "autosave")
    asked = []
    monkeypatch.setattr(MainWindow, "ask_restore", lambda self, text, answer: (asked.append(text), answer(True)))
    w2 = make_window(session_factory=_no_model)
    assert wait_until(lambda: asked and w2.history.current.ink == strokes, 10), (asked, w2.last_message)
    assert "sketches, no shape yet" in asked[0] and "Restored the autosaved session" in w2.last_message
    assert w2.history.dirty and not w2.has_shape and w2.engine_state == "unavailable"
    assert wait_until(lambda: not crashed.exists(), 10)  # w2's own autosave holds the drawing now
    assert load_session(AutosaveStore.latest(w2.autosave.slot)).canvas is not None


def test_a_drawing_without_a_model_is_saved_and_opened_by_hand(make_window, tmp_path):
    """Without weights the drawing was autosaved but File > Save session, Save as, Open session and Recover
    autosave were greyed out (and Save said only that generation is unavailable): the drawing could not be kept
    anywhere by hand. They work for sketches; a session with shape steps is still refused, saying why."""
    from model.recording import load_session

    w1 = make_window(session_factory=_no_model)
    assert w1.engine_state == "unavailable"
    assert all(a.isEnabled() for a in (w1.act_save_session, w1.act_save_session_as, w1.act_open_session,
                                       w1.act_recover))
    draw_chair(w1)
    strokes = w1.history.current.ink
    path = _saved(w1, tmp_path / "sketches")
    assert "Saved the session (0 steps)" in w1.last_message and not w1.unsaved_since_save
    assert load_session(path).steps == [] and load_session(path).canvas is not None
    w2 = make_window(session_factory=_no_model)
    assert w2.open_session(path)
    assert wait_until(lambda: w2.history.current.ink == strokes, 10), w2.last_message
    assert w2.engine_state == "unavailable" and not w2.has_shape


def test_an_autosave_with_shape_steps_waits_for_the_model(make_window, factory, tmp_path, monkeypatch):
    """Without a model an autosave with shape steps cannot be replayed: it is said, kept, and offered again once the
    window has a model (it was offered only by the next start)."""
    from app.main_window import MainWindow

    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    assert w1.has_shape
    crashed = _as_crashed(w1, tmp_path / "autosave")
    asked = []
    monkeypatch.setattr(MainWindow, "ask_restore", lambda self, text, answer: (asked.append(text), answer(True)))
    w2 = make_window(session_factory=_no_model)
    assert wait_until(lambda: "need the model" in w2.last_message, 10), w2.last_message
    assert not asked and (crashed / "lock.json").exists()
    w2.factory = factory  # weights loaded in that window (as File > Use weights does)
    w2._load_session(w2.category)
    assert wait_until(lambda: w2.has_shape, 10) and asked and "1 shape step" in asked[0]
    asked.clear()
    make_window()
    pump(50)
    assert not asked  # restored: not offered again


def test_a_canvas_autosave_while_a_session_opens_never_mixes_the_two(make_window, factory, tmp_path, monkeypatch):
    """A canvas autosave that fired while File > Open replayed another session ran after the replay in the worker:
    the opened session's steps were autosaved beside the old canvas (a crash then restored that mix). It waits for
    the open; every autosave holds one session's steps with its own canvas."""
    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    p = _saved(w1, tmp_path / "s")
    opened_ink = len(w1.history.current.ink)
    sessions, entered, release = gated_factory(factory, "generate")
    w2 = make_window(session_factory=sessions, sync=False)
    assert wait_until(lambda: w2.ready, 20)
    saved = []
    real = w2.autosave.save
    monkeypatch.setattr(w2.autosave, "save", lambda rec, canvas, images: (
        saved.append((len(rec), len(canvas["strokes"]))), real(rec, canvas, images))[1])
    draw(w2.canvas, [[(0.2, 0.2), (0.8, 0.2)]])
    assert w2.open_session(p, confirm=False) and entered.wait(20)
    draw(w2.canvas, [[(0.2, 0.5), (0.8, 0.5)]])  # drawn while it opens
    w2._canvas_autosave_timer.timeout.emit()  # (its 3 s run out)
    release.set()
    assert wait_until(lambda: w2._pending_open is None and w2.has_shape and not w2.engine.busy, 30), w2.last_message
    assert (1, opened_ink) in saved, saved
    assert all(steps == 0 or strokes == opened_ink for steps, strokes in saved), saved


def test_recover_autosave_lets_the_user_pick_among_several_newest_first(make_window, monkeypatch):
    """File > Recover autosave took the newest autosave only: with several (several crashed or closed windows) the
    others could not be restored. It lists them, newest first, with the local time, category and steps."""
    import os
    import time

    from model.recording import AutosaveStore

    made = []
    for n in (0, 1, 2):  # sketches only, one shape step, two
        w = make_window()
        draw_chair(w)
        for i in range(n):
            w.set_view(30 + 90 * i, 15)
            key(w, Qt.Key.Key_G)
        w._autosave()
        rec = AutosaveStore.latest(w.autosave.slot)
        assert rec is not None
        made.append((rec, [s.ink for s in w.history.states], w.shape.n_faces if w.has_shape else 0))
        w.close()
    stamps = [time.mktime((2024, 5, 1, 12, m, 0, 0, 0, -1)) for m in (10, 20, 30)]  # the last one made is newest
    for t, (rec, _, _) in zip(stamps, made):
        os.utime(rec / "session.json", (t, t))
    w4 = make_window()
    shown = []
    monkeypatch.setattr(w4, "choose_autosave", lambda labels: (shown.append(labels), 1)[1])
    assert w4.recover_autosave(), w4.last_message
    labels = shown[0]
    assert len(labels) == 3 and all("chair" in x for x in labels)
    assert "2 shape steps" in labels[0] and "1 shape step" in labels[1] and "sketches, no shape yet" in labels[2]
    assert labels[1].startswith("2024-05-01 12:20:00")  # this computer's clock
    assert w4.has_shape and w4.shape.n_views == 1 and w4.shape.n_faces == made[1][2]  # the one picked
    monkeypatch.setattr(w4, "choose_autosave", lambda labels: None)  # cancelled: nothing changes
    assert not w4.recover_autosave() and w4.shape.n_views == 1


def test_an_autosave_folder_that_cannot_be_written_is_said_not_only_logged(make_window, tmp_path):
    """The autosave folder could not be made (a file in the way, a read-only disk): autosave went off with a line in
    the log only, so the user went on trusting it. The window says so, and what to do."""
    (tmp_path / "blocked").write_text("a file, not a folder")
    w = make_window(autosave_dir=tmp_path / "blocked" / "autosave")
    assert w.autosave is None and not w.act_autosave.isChecked()
    assert "Autosave is off: cannot write to" in w.last_error and "blocked" in w.last_error
    assert "File > Save session" in w.last_error


def test_quitting_asks_when_the_saved_session_has_gone_from_the_disk(make_window, tmp_path):
    """The session folder the work was saved to was deleted (or moved, or its drive taken out) after the Save:
    quitting asked nothing, as if the work were on disk. It asks, as for work never saved."""
    import shutil

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    p = _saved(w, tmp_path / "s")
    assert w.session_file == p and not w.unsaved_since_save
    shutil.rmtree(p)
    assert w.unsaved_since_save
    asked = []
    w.dialogs, w.ask = True, lambda q: (asked.append(q), False)[1]
    w.close()
    assert asked and "not saved in a session file" in asked[0] and w.isVisible()
    w.dialogs = False


def test_turning_autosave_back_on_autosaves_the_work_done_while_it_was_off(make_window):
    """File > Autosave off, a shape made, Autosave on again: nothing was autosaved until the next step or edit, so
    a crash meanwhile lost the work. Turning it on autosaves a moment later, as a canvas edit does."""
    from model.recording import AutosaveStore, load_session

    w = make_window()
    w.act_autosave.setChecked(False)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape and AutosaveStore.latest(w.autosave.slot) is None
    w._canvas_autosave_timer.stop()  # (the strokes' 3 s ran out while it was off)
    w.act_autosave.setChecked(True)
    assert w._canvas_autosave_timer.isActive()
    w._canvas_autosave_timer.timeout.emit()  # (its 3 s run out)
    rec = AutosaveStore.latest(w.autosave.slot)
    assert rec is not None and len(load_session(rec).steps) == 1


def test_a_session_is_not_saved_into_the_autosave_folder_which_the_app_clears_out(make_window, tmp_path):
    """Save session as into the autosave folder (where the file dialog opens after an autosave was opened by hand):
    the next start's clean-up, or the restored autosave's removal, deleted the saved session. It is refused."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    target = w.autosave.slot / "mine.zip"
    assert not w.save_session_to(target)
    assert "inside the autosave folder" in w.last_error and not target.exists()
    assert w.save_session_to(tmp_path / "mine")


def test_the_quit_question_does_not_promise_an_autosave_that_failed(make_window, monkeypatch):
    """With the autosave failing (a full disk), the quit question still said the autosave keeps the work for
    File > Recover autosave. It says the autosave failed, and to save first; once it works again, as before."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert "stays for File > Recover autosave" in w._quit_question()
    real = w.autosave.save
    monkeypatch.setattr(w.autosave, "save", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    w._autosave()
    q = w._quit_question()
    assert "stays for File > Recover" not in q and "last autosave failed" in q and "No space left" in q
    monkeypatch.setattr(w.autosave, "save", real)
    w._autosave()
    assert "stays for File > Recover autosave" in w._quit_question()


def test_a_corrupt_canvas_part_leaves_the_shape_to_open(make_window, tmp_path):
    """The canvas part of session.json damaged (a stroke's points garbage): the whole session was refused. The
    shape's steps open, and the message says the canvas was left out and why."""
    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    p = _saved(w1, tmp_path / "s")
    doc = json.loads((p / "session.json").read_text())
    doc["canvas"]["strokes"][0]["points"] = "garbage"
    (p / "session.json").write_text(json.dumps(doc))
    w2 = make_window()
    assert w2.open_session(p, confirm=False), w2.last_error
    assert w2.has_shape and w2.shape.n_faces == w1.shape.n_faces
    assert "the canvas (" in w2.last_error and "left out" in w2.last_error and w2.session_file is None


def test_two_autosaves_alike_to_the_second_get_labels_of_their_own(make_window, monkeypatch):
    """Two autosaves of the same time, category and steps had the same line in Recover's list, so picking the
    second (the dialog answers with the text) restored the first."""
    import os
    import time

    from model.recording import AutosaveStore

    for _ in range(2):
        w = make_window()
        draw_chair(w)
        w._autosave()
        t = time.mktime((2024, 5, 1, 12, 0, 0, 0, 0, -1))
        os.utime(AutosaveStore.latest(w.autosave.slot) / "session.json", (t, t))
        w.close()
    w3 = make_window()
    shown = []
    monkeypatch.setattr(w3, "choose_autosave", lambda labels: (shown.append(labels), None)[1])
    assert not w3.recover_autosave()
    assert len(shown[0]) == 2 and len(set(shown[0])) == 2


def test_the_first_failed_autosave_of_a_run_is_a_message_box_not_only_a_status_line(make_window, monkeypatch):
    """An autosave that failed (a full disk) said so in the status bar only, where the next message hid it. The first
    failure of a run is an error (a message box with dialogs) saying what to do; the next ones stay in the status
    bar, and a failure after one that worked is said again."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    errors = []
    monkeypatch.setattr(w, "report_error", lambda text: errors.append(text))
    real = w.autosave.save
    monkeypatch.setattr(w.autosave, "save", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    w._autosave()
    w._autosave()
    assert len(errors) == 1 and "No space left" in errors[0] and "Save session as" in errors[0]
    assert "Autosave failed" in w.last_error
    monkeypatch.setattr(w.autosave, "save", real)
    w._autosave()
    monkeypatch.setattr(w.autosave, "save", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    w._autosave()
    assert len(errors) == 2


def test_play_back_shows_a_session_whose_canvas_image_is_damaged(make_window, tmp_path):
    """File > Play back session shows the steps, not the canvas, yet a damaged canvas image refused it; a damaged
    step sketch is still refused, naming it."""
    w = make_window()
    assert w.load_sketch(_sketch_png(tmp_path))
    key(w, Qt.Key.Key_G)
    draw(w.canvas, [[(0.2, 0.8), (0.8, 0.8)]])
    p = _saved(w, tmp_path / "s")
    doc = json.loads((p / "session.json").read_text())
    (p / doc["canvas"]["bases"][0]).write_bytes(b"garbage")
    pb = w.play_back(p)
    assert pb is not None and doc["canvas"]["bases"][0] in w.last_message
    pb.close()


def test_play_back_plays_a_session_whose_step_sketch_is_damaged_and_names_the_step(make_window, tmp_path):
    """File > Play back session refused a session with a damaged step sketch ('not a readable PNG'), though its
    window shows such a step (it says so, with the step's mesh): it plays, and the message names the step."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    w.set_view(120, 15)
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.3)]])
    key(w, Qt.Key.Key_G)
    p = _saved(w, tmp_path / "s")
    rel = json.loads((p / "session.json").read_text())["steps"][1]["sketch"]
    (p / rel).write_bytes((p / rel).read_bytes()[:40])  # cut short
    before = (p / rel).read_bytes()
    pb = w.play_back(p)
    assert pb is not None, w.last_error
    assert f"step 2's sketch ({rel}) is damaged" in w.last_message, w.last_message
    pb.slider.setValue(1)
    assert rel in pb.step_label.text() and pb.viewer.n_faces > 0
    pb.close()
    assert (p / rel).read_bytes() == before


def test_the_crash_offer_of_a_torn_lock_names_no_process_minus_one(make_window, tmp_path, monkeypatch):
    """A lock cut off mid-write (a power cut) is a crash whose process is unknown: the offer said "(process -1)"."""
    from app.main_window import MainWindow

    w1 = make_window()
    draw_chair(w1)
    w1._autosave()
    crashed = _as_crashed(w1, tmp_path / "autosave")
    (crashed / "lock.json").write_text('{"pid": 12')
    asked = []
    monkeypatch.setattr(MainWindow, "ask_restore", lambda self, text, answer: (asked.append(text), answer(False)))
    make_window()
    assert wait_until(lambda: asked, 10)
    assert "did not close properly last time. Restore" in asked[0] and "process" not in asked[0]


def _held_open(make_window, factory, tmp_path):
    """``(w, path, release)``: a threaded window replaying File > Open of a saved one-step session, its replay held
    in the worker until the test sets ``release``; its canvas holds one stroke of its own."""
    w1 = make_window()
    draw_chair(w1)
    key(w1, Qt.Key.Key_G)
    p = _saved(w1, tmp_path / "s")
    sessions, entered, release = gated_factory(factory, "generate")
    w = make_window(session_factory=sessions, sync=False)
    assert wait_until(lambda: w.ready, 20)
    draw(w.canvas, [[(0.2, 0.2), (0.8, 0.2)]])
    assert w.open_session(p, confirm=False) and entered.wait(20)
    return w, p, release


def test_drawing_while_a_session_opens_is_refused_and_said_not_lost_when_it_opens(make_window, factory, tmp_path):
    """Strokes drawn (or a canvas cleared, a sketch loaded) while File > Open replayed a session went without a
    word once it opened (its canvas took the canvas's place). They are refused meanwhile, and the status bar says
    why and when to draw again."""
    w, p, release = _held_open(make_window, factory, tmp_path)
    try:
        before = w.history.current.ink
        draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])
        assert w.history.current.ink == before and "Still opening s" in w.last_message, w.last_message
        w.clear_canvas()
        assert w.history.current.ink == before
        assert not w.load_sketch(_sketch_png(tmp_path)) and w.history.current.base is None
    finally:
        release.set()
    assert wait_until(lambda: w._pending_open is None and w.has_shape and not w.engine.busy, 30), w.last_message
    draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])  # once it has opened, drawing works again
    assert w.history.dirty


def test_new_while_a_session_opens_is_refused_and_records_no_reset_on_the_opened_steps(make_window, factory,
                                                                                       tmp_path):
    """File > New pressed while File > Open replayed a session said "New session", but the replay went on and put
    the opened recording in place, and the reset was recorded on top of its steps. New is refused until it has
    opened; the recording is the opened session's alone."""
    w, p, release = _held_open(make_window, factory, tmp_path)
    try:
        assert not w.new_session(confirm=False)
        assert "Still opening s" in w.last_message and "File > New" in w.last_message, w.last_message
    finally:
        release.set()
    assert wait_until(lambda: w._pending_open is None and w.has_shape and not w.engine.busy, 30), w.last_message
    kinds = [s["kind"] for s in w._wrec.recorder.steps]
    assert kinds == [s["kind"] for s in json.loads((p / "session.json").read_text())["steps"]], kinds
    assert "reset" not in kinds and w.session_file == p


def test_a_category_switch_while_a_session_opens_is_refused_and_records_nothing(make_window, factory, tmp_path):
    """The category box switched while File > Open replayed a session: the switch was recorded on top of the
    opened steps. It is refused until the session has opened (the box shows the category still in force)."""
    w, p, release = _held_open(make_window, factory, tmp_path)
    try:
        assert not w.switch_category("airplane", confirm=False)
        assert "Still opening s" in w.last_message and "category" in w.last_message, w.last_message
        assert w.category == "chair" and w.category_box.currentText() == "chair"
    finally:
        release.set()
    assert wait_until(lambda: w._pending_open is None and w.has_shape and not w.engine.busy, 30), w.last_message
    assert wait_until(lambda: w.engine_state == "ready", 20)
    kinds = [s["kind"] for s in w._wrec.recorder.steps]
    assert kinds == [s["kind"] for s in json.loads((p / "session.json").read_text())["steps"]], kinds
    assert w.category == "chair" and w._wrec.recorder.category == "chair"


def test_open_while_a_session_opens_says_it_is_opening_not_working_on_a_step(make_window, factory, tmp_path):
    """File > Open (or Open recent, Recover autosave) while another session was being opened said "Still working
    on the last step", though no step had been asked for; it says which session is still opening."""
    w, p, release = _held_open(make_window, factory, tmp_path)
    try:
        assert not w.open_session(p, confirm=False)
        assert "Still opening s" in w.last_message and "last step" not in w.last_message, w.last_message
    finally:
        release.set()
    assert wait_until(lambda: w._pending_open is None and w.has_shape and not w.engine.busy, 30), w.last_message


def test_opening_a_one_step_session_says_one_step_in_the_singular(make_window, factory, tmp_path):
    """The status bar said "Opening s: replaying 1 steps…" while a one-step session opened."""
    w, p, release = _held_open(make_window, factory, tmp_path)
    try:
        assert w.statusBar().currentMessage() == "Opening s: replaying 1 step\u2026", w.statusBar().currentMessage()
    finally:
        release.set()
    assert wait_until(lambda: w._pending_open is None and w.has_shape and not w.engine.busy, 30), w.last_message
