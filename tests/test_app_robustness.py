"""What a GUI audit of the real window found (2026-12-24), each fixed and kept so: closing while a long job runs,
a new session's Mirror, phone photos' orientation, export names with a dot and the error messages of writes that
fail."""

import io
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, draw_chair, key, wait_until  # noqa: E402
from PySide6 import QtCore, QtWidgets  # noqa: E402

pytestmark = GUI_MARKS
Qt = QtCore.Qt
ROOT = Path(__file__).resolve().parents[1]


def test_closing_while_a_long_job_runs_waits_for_it_and_stops_a_replay_between_steps(tmp_path):
    """In a process of its own (Qt aborts the whole process when a running thread's QThread is dropped, as
    ``Engine.shutdown`` did after 10 s): a window opening a 5-step session with 1.5 s per generate is closed
    while it replays, and an engine whose job outlasts ``shutdown``'s timeout is shut down. Both end cleanly: the
    replay stops at its next step (well before the 7.5 s the whole replay takes), the long job is waited for."""
    script = textwrap.dedent(f"""
        import logging, os, sys, time
        sys.path.insert(0, {str(ROOT / 'tests')!r}); sys.path.insert(0, {str(ROOT)!r})
        os.environ["GA_SKETCHING_SETTINGS"] = {str(tmp_path / 'prefs.ini')!r}
        import torch
        torch.set_num_threads(1)
        from PySide6 import QtCore, QtWidgets
        from PySide6.QtTest import QTest
        app = QtWidgets.QApplication(["t"])
        from app_support import SlowSession, draw_chair, key, pump
        from app.engine import Engine
        from app.main_window import MainWindow
        from model.nets.config import tiny_config
        from model.session import Session, fit_demo_model
        demo = fit_demo_model(tiny_config(grid=32), "chair", shape_seed=3, steps=60, batch=1024, lr=2e-2)
        fast = lambda c: Session(c, model=demo.model, resolution=32, history=8)
        kw = dict(dialogs=False, shadows_root={str(tmp_path / 'none')!r}, autosave_dir={str(tmp_path / 'auto')!r})
        w = MainWindow(session_factory=fast, sync=True, **kw)
        w.show(); w.activateWindow()
        assert QTest.qWaitForWindowExposed(w) and QTest.qWaitForWindowActive(w)  # shortcuts need it
        draw_chair(w); key(w, QtCore.Qt.Key.Key_G)
        for az in (120, 200, 250, 300):
            w.set_view(az, 15); key(w, QtCore.Qt.Key.Key_G)
        assert w.shape.n_views == 5, w.last_message
        assert w.save_session_to({str(tmp_path / 'five')!r})
        w.close()
        w = MainWindow(session_factory=lambda c: SlowSession(fast(c), delay=1.5), sync=False, **kw)
        w.show()
        while w.engine_state == "loading":
            pump(20)
        assert w.open_session({str(tmp_path / 'five')!r})
        pump(300)
        assert w.engine.busy_on("shape")
        t = time.monotonic()
        w.close()
        print(f"closed while replaying in {{time.monotonic() - t:.2f}} s", flush=True)
        assert time.monotonic() - t < 5.0
        e = Engine(sync=False)
        ran = []
        e.submit("long", lambda holder: (ran.append("started"), time.sleep(1.0), ran.append("ended")))
        while not ran:
            pump(10)
        e.shutdown(timeout_ms=100)  # the job outlasts the timeout: waited for, not dropped
        assert ran == ["started", "ended"], ran
        print("engine shut down after its job", flush=True)
    """)
    r = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.returncode, r.stdout[-2000:], r.stderr[-3000:])
    assert "closed while replaying" in r.stdout and "engine shut down after its job" in r.stdout
    assert "waiting for its job to end" in r.stderr  # the timeout was logged, and the wait went on


def test_a_new_session_starts_with_the_categorys_mirror_default(make_window):
    """Mirror off (Y), then File > New session: on again, as every session starts (and as a category switch
    already did); the reset is recorded with it, so a replay's later steps see the same setting."""
    w = make_window()
    assert w.act_mirror.isChecked() and w.engine.holder.session.mirror == "mean"
    key(w, Qt.Key.Key_Y)
    assert not w.act_mirror.isChecked() and w.engine.holder.session.mirror is None
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.new_session(confirm=False)
    assert w.act_mirror.isChecked() and w.mirror_mode == "mean" and w.engine.holder.session.mirror == "mean"
    rec = w._wrec.recorder
    kinds = [s["kind"] for s in rec.document()["steps"]]
    assert kinds[-2:] == ["reset", "mirror"] and rec.document()["steps"][-1]["mirror"] == "mean", kinds
    key(w, Qt.Key.Key_Y)  # and a second New with Mirror already on records no mirror step
    key(w, Qt.Key.Key_Y)
    n = len(rec.document()["steps"])
    w.new_session(confirm=False)
    assert [s["kind"] for s in rec.document()["steps"][n:]] == ["reset"]


@pytest.mark.parametrize("orientation", range(1, 9))
def test_photos_are_read_as_a_viewer_shows_them_by_their_exif_orientation(tmp_path, orientation):
    """A phone stores a photo as the sensor saw it and says in its EXIF orientation tag how to turn it; the
    sketch and reference-photo loaders turn it so (as Pillow's ``exif_transpose`` does), where OpenCV's
    ``IMREAD_UNCHANGED`` left it sideways."""
    from PIL import Image, ImageOps

    from app.sketch import read_image

    rng = np.random.default_rng(orientation)
    a = (rng.random((30, 50, 3)) * 255).astype(np.uint8)
    im = Image.fromarray(a)
    exif = im.getexif()
    exif[0x0112] = orientation
    buf = io.BytesIO()
    im.save(buf, "PNG", exif=exif.tobytes())  # lossless, so the pixels can be compared exactly
    p = tmp_path / "photo.png"
    p.write_bytes(buf.getvalue())
    want = np.asarray(ImageOps.exif_transpose(Image.open(io.BytesIO(buf.getvalue()))))[..., ::-1]  # as BGR
    got = read_image(p)
    assert got.shape == want.shape and np.array_equal(got.astype(np.uint8), want)


def test_a_sideways_jpeg_loads_as_a_vertical_sketch(tmp_path):
    """The user's case: a photo of a vertical bar, stored sideways with Orientation 6, loads as a vertical bar."""
    import cv2
    from PIL import Image

    from app.sketch import load_sketch_image

    img = np.full((100, 200), 255, np.uint8)
    cv2.line(img, (20, 50), (180, 50), 0, 4)  # horizontal as stored; turned 90° clockwise it is vertical
    im = Image.fromarray(img)
    exif = im.getexif()
    exif[0x0112] = 6
    im.save(tmp_path / "bar.jpg", "JPEG", exif=exif.tobytes(), quality=95)
    ink = load_sketch_image(tmp_path / "bar.jpg")
    ys, xs = np.nonzero(ink)
    assert np.ptp(ys) > 4 * np.ptp(xs), (np.ptp(ys), np.ptp(xs))


def test_export_names_with_a_dot_get_the_filters_suffix_and_failed_writes_say_why_once(make_window, tmp_path,
                                                                                       monkeypatch):
    import trimesh

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(tmp_path / "chair.v2"), "STL (*.stl)")))
    w.last_error = ""
    w.export_dialog()
    assert (tmp_path / "chair.v2.stl").is_file() and not w.last_error, w.last_error
    assert len(trimesh.load(tmp_path / "chair.v2.stl", force="mesh").faces) > 0
    locked = Path("/sys")  # a folder nobody may write into, root included
    if not locked.is_dir() or _writable(locked):
        pytest.skip("no folder here that refuses writes")
    w.last_error = ""
    assert w.export_to(locked / "x.obj")
    assert w.last_error.count("cannot write") == 1 and "Errno" not in w.last_error, w.last_error
    w.last_error = ""
    w.save_session_to(locked / "sess")  # (the engine here is synchronous: the reply has come)
    assert "Could not save the session" in w.last_error and "/sys/sess" in w.last_error, w.last_error
    assert ".tmp-" not in w.last_error and w.session_file is None, w.last_error


def _writable(folder: Path) -> bool:
    try:
        (folder / "probe").write_text("x")
    except OSError:
        return False
    (folder / "probe").unlink()
    return True


@pytest.mark.parametrize("side,width", [(1024, 1), (2048, 2), (3000, 3)])
def test_thin_lines_of_a_large_sketch_image_survive_the_shrink_to_the_canvas(tmp_path, side, width):
    """Load sketch shrinks an image to 256²: lines thinner than the shrink averaged away (a 1024² drawing of 1 px
    lines loaded as 4 ink pixels). Now they come through whole, about as wide as the app's own strokes."""
    import cv2

    from app.sketch import load_sketch_image

    img = np.full((side, side), 255, np.uint8)
    k = side / 256
    rect = [(60, 40), (200, 40), (200, 220), (60, 220)]
    for a, b in zip(rect, rect[1:] + rect[:1]):
        cv2.line(img, (round(a[0] * k), round(a[1] * k)), (round(b[0] * k), round(b[1] * k)), 0, width)
    cv2.imwrite(str(tmp_path / "big.png"), img)
    ink = load_sketch_image(tmp_path / "big.png")
    want = np.zeros((256, 256), np.uint8)
    for a, b in zip(rect, rect[1:] + rect[:1]):
        cv2.line(want, a, b, 1, 1)
    near = cv2.dilate(want, np.ones((5, 5), np.uint8)) > 0
    assert ink[want > 0].mean() > 0.95  # every part of the outline is there
    assert ink[~near].sum() == 0 and ink.sum() < 3.5 * want.sum()  # and nothing else, not much wider


def test_one_short_stroke_saved_as_an_image_loads_back(tmp_path):
    """Under 0.1 % ink (one short stroke) the contrast stretch found no line and said "no visible lines"."""
    import cv2

    from app.sketch import load_sketch_image

    img = np.full((256, 256), 255, np.uint8)
    cv2.line(img, (120, 128), (135, 128), 0, 2)  # 32 ink pixels
    cv2.imwrite(str(tmp_path / "short.png"), img)
    ink = load_sketch_image(tmp_path / "short.png")
    assert ink[126:131, 118:138].sum() >= 28 and ink.sum() == ink[126:131, 118:138].sum()


def test_an_animal_sketch_saved_and_loaded_back_gives_the_model_the_same_sketch(make_window, tmp_path):
    """For animal heads the drawing's outlines reach the model wider (as the training sketches draw silhouettes);
    a drawing loaded from a file is a drawing too, so Save sketch image then Load sketch sends the same pixels."""
    from app_support import draw

    w = make_window(category="animal")
    draw(w.canvas, [[(0.3, 0.3), (0.7, 0.3), (0.7, 0.7), (0.3, 0.7), (0.3, 0.3)]])
    sent = w.history.current.engine_image("animal")
    assert sent.sum() > w.history.current.raster().sum()  # widened
    assert w.save_sketch_image(tmp_path / "head.png")
    w.clear_canvas()
    assert w.load_sketch(tmp_path / "head.png")
    np.testing.assert_array_equal(w.history.current.engine_image("animal"), sent)
    # the engine's own reference sketch is not widened
    from app.sketch import Sketch

    ref = Sketch().with_base(w.history.current.raster(), "reference")
    np.testing.assert_array_equal(ref.engine_image("animal"), ref.raster() > 0)


def test_a_name_typed_without_its_suffix_asks_before_replacing_the_file_it_means(make_window, tmp_path, monkeypatch):
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    old = tmp_path / "chair.obj"
    old.write_text("# an earlier export\n")
    for dialog_call, filt, made in ((w.export_dialog, "Wavefront OBJ (*.obj)", old),
                                    (w.save_sketch_image_dialog, "PNG images (*.png)", tmp_path / "chair.png")):
        made.write_bytes(made.read_bytes() if made.exists() else b"an earlier picture")
        before = made.read_bytes()
        monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                            staticmethod(lambda *a, f=filt, **k: (str(tmp_path / "chair"), f)))
        asked = []
        w.dialogs, w.ask = True, lambda q, asked=asked: (asked.append(q), False)[1]
        dialog_call()
        assert asked and f"{made.name} already exists" in asked[0] and made.read_bytes() == before
        w.ask = lambda q: True
        dialog_call()
        w.dialogs = False
        assert made.read_bytes() != before
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(tmp_path / "s.v2"), "PNG images (*.png)")))
    w.save_sketch_image_dialog()  # a dot of its own: the filter's suffix is added, as Export does
    assert (tmp_path / "s.v2.png").is_file()


def test_hand_edited_preferences_outside_the_dialogs_choices_fall_back(tmp_path, monkeypatch):
    import os

    from app.settings import Preferences

    ini = tmp_path / "p.ini"
    ini.write_text("[export]\nresolution=48\n[engine]\nthreads=64\n")
    monkeypatch.setenv("GA_SKETCHING_SETTINGS", str(ini))
    p = Preferences()
    assert p.export_options()["resolution"] is None  # "As shown": 48 failed every export
    assert p.engine()["threads"] == min(64, os.cpu_count() or 1)
    ok = tmp_path / "q.ini"  # (another file: Qt keeps what it read of a file within the second it was written)
    ok.write_text("[export]\nresolution=256\n[engine]\nthreads=1\n")
    monkeypatch.setenv("GA_SKETCHING_SETTINGS", str(ok))
    p = Preferences()
    assert p.export_options()["resolution"] == 256 and p.engine()["threads"] == 1


def test_a_damaged_preferences_file_is_written_anew_without_a_false_warning(tmp_path, monkeypatch):
    """A preferences file Qt cannot read (a half-written one, NUL bytes at its end) is written anew on the
    next save: that is not "could not write the preferences file"; a file that cannot be written still is."""
    from app.settings import Preferences

    ini = tmp_path / "p.ini"
    ini.write_bytes(b"[tools]\npen=5\n" + b"\x00" * 64 + b"\n")
    monkeypatch.setenv("GA_SKETCHING_SETTINGS", str(ini))
    p = Preferences()
    p.set("tools/pen", 9)
    assert p.sync() is None
    assert Preferences().int("tools/pen", 0, 0, 99) == 9 and b"\x00" not in ini.read_bytes()


def test_a_new_session_while_a_session_opens_leaves_open_session_usable(make_window, factory, tmp_path):
    """File > New (or a category switch) while an opened session still replays made its reply stale, and the
    dropped reply left the open marked as pending: every later Open session said "Still working on the last
    step" for good."""

    from app_support import SlowSession

    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.save_session_to(tmp_path / "s")
    w2 = make_window(session_factory=lambda c: SlowSession(factory(c), delay=0.5), sync=False)

    def wait(cond, seconds=30):
        assert wait_until(cond, seconds), w2.last_message

    wait(lambda: w2.ready)
    assert w2.open_session(tmp_path / "s", confirm=False)
    # (New is refused while the session opens: its reset was recorded on top of the opened steps)
    assert not w2.new_session(confirm=False) and "Still opening s" in w2.last_message, w2.last_message
    wait(lambda: not w2.engine.busy and w2._pending_open is None)
    assert w2.has_shape  # the open went through
    assert w2.open_session(tmp_path / "s", confirm=False), w2.last_message
    wait(lambda: w2.has_shape)
    assert w2.session_file == tmp_path / "s"


def test_a_session_archive_named_without_zip_asks_before_replacing_the_archive_it_means(make_window, tmp_path,
                                                                                      monkeypatch):
    """Save session as, the archive filter, "work" typed: the dialog asked about "work" (no such file), and
    "work.zip", an earlier archive, was replaced without a word (Export and the pictures already asked)."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    old = tmp_path / "work.zip"
    old.write_bytes(b"an earlier archive")
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(tmp_path / "work"), "Session archive (*.zip)")))
    asked = []
    w.dialogs, w.ask = True, lambda q: (asked.append(q), False)[1]
    w.save_session_dialog()
    assert asked and "work.zip already exists" in asked[0] and old.read_bytes() == b"an earlier archive"
    assert w.session_file is None
    w.ask = lambda q: True
    w.save_session_dialog()
    w.dialogs = False
    assert old.read_bytes() != b"an earlier archive" and w.session_file == old


def test_turning_away_while_generating_says_the_strokes_go_into_the_shape(make_window, factory):
    """Generate, then turn the view before the reply: the message said the strokes were kept (View > Kept drafts),
    but the reply takes them into the shape and drops the draft, so the menu never listed them. It says so now;
    strokes drawn after pressing Generate stay a draft of their view, as it says."""
    from app_support import SlowSession, draw

    w = make_window(session_factory=lambda c: SlowSession(factory(c), delay=1.0), sync=False)
    assert wait_until(lambda: w.ready, 30)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.engine.busy_on("shape")
    w.set_view(120, 15)
    assert "are being generated: they will be part of the shape" in w.last_message, w.last_message
    assert "Kept drafts" not in w.last_message
    assert wait_until(lambda: w.has_shape and not w.engine.busy, 30), w.last_message
    assert (30, 15) not in w.drafts and w.shape.n_views == 1  # as the message said: in the shape, no draft
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    draw(w.canvas, [[(0.2, 0.9), (0.8, 0.9)]])  # a stroke after Generate
    assert w.engine.busy_on("shape")
    w.set_view(200, 15)
    assert "being generated and will be part of the shape" in w.last_message, w.last_message
    assert "those drawn since Generate are kept" in w.last_message and "Kept drafts" in w.last_message
    assert wait_until(lambda: w.shape.n_views == 2 and not w.engine.busy, 30), w.last_message
    assert (120, 15) in w.drafts and dict(w.drafts.items())[(120, 15)].dirty  # the stroke drawn since, kept


def test_step_messages_end_without_a_trailing_space(make_window):
    """A refine said "Refined in 1.55 s from 2 views. " (the drawing tip after it empty), in the status bar too."""
    w = make_window()
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    w.set_view(120, 15)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.last_message.startswith("Refined in ") and w.last_message.endswith("from 2 views."), w.last_message
    assert w.statusBar().currentMessage() == w.last_message
