"""Session files (model/recording.py): save -> open -> continue, atomic autosave, replay, errors."""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from model import recording, weights
from model.cameras import View
from model.recording import (
    AutosaveStore,
    Recorder,
    SessionFileError,
    engine_settings,
    load_session,
    mesh_iou,
    replay,
    replay_steps,
    resume_start,
    weights_identity,
)
from model.session import Session

V0, V1, V2 = View(30.0, 15.0), View(120.0, 15.0), View(200.0, 30.0)


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


@pytest.fixture(scope="module")
def bundle(demo_bundle):
    """The demo model as a weights bundle, and the model loaded back from it (fp16 round trip)."""
    return demo_bundle, weights.load_model(demo_bundle)[0]


def _mask():
    m = np.zeros((256, 256), bool)
    m[40:140, 60:200] = True
    return m


def _strokes():
    return {"ink": [{"tool": "pen", "width": 0.01, "points": [[0.2, 0.3], [0.4, 0.5]]}], "mask": [], "base_kind": ""}


def record(model, ident=None, category="chair", short=False):
    """A session with every kind of shape step, recorded (``short``: a first sketch and an edit)."""
    s = Session(category, model=model, resolution=32, history=8)
    rec = Recorder(category, ident or weights_identity(kind="demo"), engine_settings(s))
    sk0, sk1 = demo_sketches(model)
    rec.generate(s, sk0, V0, strokes=_strokes())
    if short:
        rec.generate(s, sk0, V0, mask=_mask())
        return s, rec
    rec.generate(s, sk1, V1, base=sk0[::-1])
    rec.generate(s, sk0, V0, mask=_mask())
    rec.set_scale(s, 1.2)
    rec.set_scale(s, 1.1, sk1, V1)
    rec.undo(s)
    rec.undo(s)
    rec.redo(s)
    return s, rec


_SKETCHES = {}


def demo_sketches(model):
    if "s" not in _SKETCHES:
        from model.lines import sketch_of
        from model.render import Renderer
        from model.shapes import generate

        shape, _ = generate("chair", 3)
        r = Renderer(shape)
        _SKETCHES["s"] = [sketch_of(r.render(v)) for v in (V0, V1)]
    return _SKETCHES["s"]


def fresh(model):
    return lambda cat: Session(cat, model=model, resolution=32, history=8)


def same_state(a: Session, b: Session):
    assert torch.equal(a.A, b.A) and torch.equal(a.A_unscaled, b.A_unscaled)
    assert a.scale == b.scale and a.base_scale == b.base_scale and a.n_views == b.n_views
    np.testing.assert_array_equal(np.asarray(a.mesh.vertices), np.asarray(b.mesh.vertices))
    np.testing.assert_array_equal(np.asarray(a.mesh.faces), np.asarray(b.mesh.faces))
    assert a.history_sizes == b.history_sizes


# ----------------------------------------------------------------------------------------------


def test_save_open_continue_equals_an_uninterrupted_session(demo, tmp_path):
    name = "sess"  # the .zip form: test_replay_command_reproduces_every_mesh
    s1, rec = record(demo.model)
    kinds = [st["kind"] for st in rec.steps]
    assert kinds == ["generate", "refine", "edit", "scale", "scale", "undo", "undo", "redo"]
    path = rec.save(tmp_path / name)
    sf = load_session(path)
    s2, last = replay_steps(sf, fresh(demo.model))
    same_state(s1, s2)
    assert last.kind == "redo"
    # continue both with one more sketch: the resumed session goes on exactly like the original
    sk0, _ = demo_sketches(demo.model)
    rec2 = sf.recorder()
    rec.generate(s1, sk0, V2)
    rec2.generate(s2, sk0, V2)
    same_state(s1, s2)
    s1.undo(), s2.undo()
    same_state(s1, s2)
    # the continued recording holds the old steps and the new one, and replays to the same state
    p2 = rec2.save(tmp_path / "more.zip")
    sf2 = load_session(p2)
    assert len(sf2.steps) == 9 and sf2.steps[-1]["kind"] == "refine"
    s3, _ = replay_steps(sf2, fresh(demo.model))
    s2.redo()
    same_state(s2, s3)


def test_session_file_is_json_png_and_meshes_only(demo, tmp_path):
    _, rec = record(demo.model)
    canvas = {"bases": ["canvas/abc.png"], "note": "app canvas"}
    path = rec.save(tmp_path / "s", canvas, {"canvas/abc.png": np.eye(256, dtype=np.float32)})
    files = sorted(p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file())
    assert {Path(f).suffix for f in files} == {".json", ".png", ".ply"}, files
    for f in files:  # never a pickle (protocol 2+ starts with 0x80)
        assert not (path / f).read_bytes().startswith(b"\x80")
    doc = json.loads((path / "session.json").read_text())
    assert doc["kind"] == "ga-sketching-session" and doc["format"] == 1 and doc["app_version"]
    assert doc["category"] == "chair" and doc["weights"]["chair"]["kind"] == "demo"
    assert doc["created"].endswith("Z") and doc["modified"] >= doc["created"]
    assert doc["engine"]["resolution"] == 32 and doc["engine"]["history"] == 8
    st = doc["steps"]
    assert st[0]["view"] == [30.0, 15.0] and st[0]["result"] == "first" and st[0]["strokes"] == _strokes()
    assert st[0]["sketch"] == "steps/0000_sketch.png" and st[0]["mask"] is None
    assert st[1]["base"] == "steps/0001_base.png"
    assert st[2]["mask"] == "steps/0002_mask.png" and st[2]["kind"] == "edit"
    assert st[3]["target_scale"] == 1.2 and st[3]["sketch"] is None and st[4]["view"] == [120.0, 15.0]
    for s in st:
        assert s["seconds"] >= 0 and s["started"].endswith("Z") and s["mesh"].endswith(".ply")
        assert s["faces"] > 0
    assert st[6]["mesh"] == st[2]["mesh"]  # undo to the edit: the same bytes, one file
    import cv2

    img = cv2.imread(str(path / st[0]["sketch"]), cv2.IMREAD_UNCHANGED)
    assert img.shape == (256, 256) and img.dtype == np.uint8 and set(np.unique(img)) <= {0, 255}
    assert doc["canvas"] == canvas and (path / "canvas/abc.png").exists()


def test_autosave_interrupted_mid_write_leaves_the_previous_one_loadable(demo, tmp_path, monkeypatch):
    store = AutosaveStore(tmp_path / "auto")
    store.acquire()
    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", None, engine_settings(s))
    sk0, sk1 = demo_sketches(demo.model)
    rec.generate(s, sk0, V0)
    rec.generate(s, sk1, V1)
    d = store.save(rec)
    good = (d / "session.json").read_bytes()
    rec.generate(s, sk0, V0, mask=_mask())

    real, calls = recording._write_bytes, []

    def failing(path, data):  # the disk fills up after the first new file
        calls.append(Path(path).name)
        if len(calls) > 1:
            raise OSError(28, "No space left on device")
        real(path, data)

    monkeypatch.setattr(recording, "_write_bytes", failing)
    with pytest.raises(OSError, match="No space"):
        store.save(rec)
    assert calls[0].startswith("0002_") and (d / "session.json").read_bytes() == good
    sf = load_session(AutosaveStore.latest(store.slot))
    assert len(sf.steps) == 2
    s2, _ = replay_steps(sf, fresh(demo.model))
    assert s2.n_views == 2
    # a failure while writing session.json itself (the commit point) changes nothing either
    calls.clear()
    monkeypatch.setattr(recording, "_write_bytes", lambda p, b: (_ for _ in ()).throw(OSError(5, "I/O error"))
                        if Path(p).name == "session.json" else real(p, b))
    with pytest.raises(OSError):
        store.save(rec)
    assert len(load_session(d).steps) == 2
    monkeypatch.setattr(recording, "_write_bytes", real)
    store.save(rec)
    assert len(load_session(d).steps) == 3
    # a save over an existing session folder that fails half-way keeps the old folder
    target = rec.save(tmp_path / "saved")
    before = (target / "session.json").read_bytes()
    rec.undo(s)
    monkeypatch.setattr(recording, "_write_bytes", lambda p, b: (_ for _ in ()).throw(OSError(28, "full"))
                        if Path(p).name == "session.json" else real(p, b))
    with pytest.raises(OSError):
        rec.save(target)
    assert (target / "session.json").read_bytes() == before and len(load_session(target).steps) == 3
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".saved")]  # no temporary left


def test_corrupt_or_newer_session_files_are_clear_errors(demo, tmp_path):
    _, rec = record(demo.model)
    good = rec.save(tmp_path / "good")

    def variant(name, edit):
        p = tmp_path / name
        shutil.copytree(good, p)
        edit(p)
        return p

    bad_json = variant("badjson", lambda p: (p / "session.json").write_text('{"kind": "ga-sketching-session", '))
    with pytest.raises(SessionFileError, match="not valid JSON"):
        load_session(bad_json)
    missing = variant("missing", lambda p: (p / "steps/0001_sketch.png").unlink())
    with pytest.raises(SessionFileError, match=r"incomplete: steps/0001_sketch.png .*missing"):
        load_session(missing)
    broken = variant("broken", lambda p: (p / "steps/0002_mask.png").write_bytes(b"\x89PNG\r\n\x1a\nxx"))
    with pytest.raises(SessionFileError, match="corrupt PNG"):
        load_session(broken)

    def newer(p):
        d = json.loads((p / "session.json").read_text())
        d["format"] = 2
        d["app_version"] = "9.0"
        (p / "session.json").write_text(json.dumps(d))

    with pytest.raises(SessionFileError, match=r"newer GA-Sketching \(session format 2.*Update the app"):
        load_session(variant("newer", newer))
    with pytest.raises(SessionFileError, match="not a GA-Sketching session"):
        load_session(variant("other", lambda p: (p / "session.json").write_text('{"kind": "something"}')))
    with pytest.raises(SessionFileError, match="does not exist"):
        load_session(tmp_path / "nowhere")
    (tmp_path / "junk.zip").write_bytes(b"PK not really")
    with pytest.raises(SessionFileError, match="not a session folder or a .zip"):
        load_session(tmp_path / "junk.zip")
    with zipfile.ZipFile(tmp_path / "empty.zip", "w") as z:
        z.writestr("readme.txt", "hi")
    with pytest.raises(SessionFileError, match="without a session.json"):
        load_session(tmp_path / "empty.zip")
    # a zip of the folder itself (one top folder) opens too
    shutil.make_archive(str(tmp_path / "zipped"), "zip", tmp_path, "good")
    assert len(load_session(tmp_path / "zipped.zip").steps) == 8
    # saving never clobbers a folder that is not a session
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"meow")
    with pytest.raises(ValueError, match="not a session"):
        rec.save(other)
    assert (other / "cat.jpg").read_bytes() == b"meow"
    # the replay command reads and checks the file before it writes anything
    from model.cli import main

    out = tmp_path / "out"
    assert main(["session", "replay", str(missing), "--out", str(out)]) == 2
    assert not out.exists()


def test_replay_command_reproduces_every_mesh(bundle, tmp_path, capsys):
    path, model = bundle
    _, rec = record(model, weights_identity(path))
    sess = rec.save(tmp_path / "s.zip")
    from model.cli import main

    out = tmp_path / "replayed"
    assert main(["session", "replay", str(sess), "--out", str(out), "--points", "100000"]) == 0
    text = capsys.readouterr().out
    assert "all match" in text and "sha256 matches" in text
    rep = json.loads((out / "replay.json").read_text())
    assert rep["ok"] and rep["min_iou"] >= 0.99 and len(rep["steps"]) == 8
    assert all(r["iou"] >= 0.99 for r in rep["steps"])
    sf = load_session(sess)
    for st in sf.steps:
        i = st["index"]
        assert (out / "steps" / f"{i:04d}_mesh.ply").exists()
        mine = sf.mesh(st["mesh"])
        import trimesh

        again = trimesh.load(out / "steps" / f"{i:04d}_mesh.ply", process=False)
        assert mesh_iou(mine, again, 20000) >= 0.99
    assert (out / "steps/0000_sketch.png").read_bytes() == sf.files["steps/0000_sketch.png"]
    assert (out / "steps/0002_mask.png").exists()


def test_step_labels_say_what_a_scale_or_mirror_step_did(demo):
    """The storyboard's and Play back's label of a scale step said "#3 scale" without the size, and of a step with
    Mirror off nothing about it (with it on: "mirror mean"), so a Mirror toggle read "#4 mirror 1.26 s", on or off
    unknown; now "scale to 1.20" and "mirror off"."""
    from model.storyboard import step_label

    s, rec = record(demo.model, short=True)  # (the demo session starts with Mirror off)
    rec.set_mirror(s, "mean")
    rec.set_scale(s, 1.2)
    rec.set_mirror(s, None)
    labels = [step_label(i, st) for i, st in enumerate(rec.steps)]
    assert labels[0].endswith("mirror off") and labels[2].endswith("mirror mean"), labels
    assert labels[3].startswith("#3 scale to 1.20  ") and labels[3].endswith("mirror mean"), labels
    assert labels[4].startswith("#4 mirror  ") and labels[4].endswith("mirror off"), labels
    assert "mirror" not in step_label(0, {"kind": "generate", "view": [30, 15]})  # a file from before Mirror


def test_storyboard_draws_every_step_from_the_file_alone(demo, tmp_path, capsys):
    import cv2

    from model.cli import main
    from model.storyboard import LABEL_H, MASK_TINT

    _, rec = record(demo.model)
    sess = rec.save(tmp_path / "s.zip")
    size, gap = 96, 4
    assert main(["session", "storyboard", str(sess), "--out", str(tmp_path / "b.png"), "--size", str(size)]) == 0
    assert "wrote" in capsys.readouterr().out
    img = cv2.imread(str(tmp_path / "b.png"))
    kinds = [st["kind"] for st in load_session(sess).steps]
    assert kinds == ["generate", "refine", "edit", "scale", "scale", "undo", "undo", "redo"]
    row_h = LABEL_H + size + gap
    assert img.shape == (LABEL_H + 6 + len(kinds) * row_h, 3 * size + 4 * gap, 3)

    def cell(step, col):
        y, x = LABEL_H + 6 + step * row_h + LABEL_H, gap + col * (size + gap)
        return img[y : y + size, x : x + size].astype(int)

    tint = (0.65 * 255 + 0.35 * MASK_TINT).astype(int)
    for i, kind in enumerate(kinds):
        sketch, here, overview = cell(i, 0), cell(i, 1), cell(i, 2)
        for c in (here, overview):  # a shaded shape after every step
            assert (c.min(-1) < 200).mean() > 0.05, (i, kind)
        has_tint = (np.abs(sketch - tint).max(-1) < 20).mean() > 0.05
        assert has_tint == (kind == "edit"), (i, kind)  # the mask is tinted in the edit's sketch only
        dark = (sketch.max(-1) < 100).mean()
        assert (dark > 0.005) == (kind in ("generate", "refine", "edit") or i == 4), (i, kind, dark)
    # bad input: a cell size too small, a file that is not a session
    with pytest.raises(SystemExit) as e:  # refused by the parser (tests/test_cli_input.py)
        main(["session", "storyboard", str(sess), "--out", str(tmp_path / "c.png"), "--size", "8"])
    assert e.value.code == 2
    assert "64 to 1024 pixels" in capsys.readouterr().err and not (tmp_path / "c.png").exists()
    (tmp_path / "x.zip").write_text("no")
    assert main(["session", "storyboard", str(tmp_path / "x.zip"), "--out", str(tmp_path / "c.png")]) == 2
    assert "not a session folder" in capsys.readouterr().err


def test_a_point_cloud_step_s_storyboard_row_shows_the_shape_it_kept(completion_demo, tmp_path):
    """Setting or clearing a point cloud leaves the shape as it was (it conditions the later steps): its row
    shows that shape, as the row before it does, not 'no shape' (the step records no mesh of its own)."""
    import cv2

    from model.storyboard import LABEL_H, storyboard

    s = Session("chair", model=completion_demo, resolution=32, history=8)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    sk0, _ = demo_sketches(completion_demo)
    rec.generate(s, sk0, V0)
    rec.set_points(s, np.random.default_rng(0).uniform(-0.3, 0.3, (500, 3)))
    rec.set_points(s, None)
    rec.reset(s)
    sess = rec.save(tmp_path / "p.zip")
    sf = load_session(sess)
    assert [st["kind"] for st in sf.steps] == ["generate", "points", "points", "reset"]
    size, gap = 96, 4
    storyboard(sf, tmp_path / "b.png", size=size)
    img = cv2.imread(str(tmp_path / "b.png"))
    row_h = LABEL_H + size + gap

    def cell(step, col):
        y, x = LABEL_H + 6 + step * row_h + LABEL_H, gap + col * (size + gap)
        return img[y : y + size, x : x + size]

    for i in (1, 2):  # the cloud's steps: the generated shape, from the same views
        for col in (1, 2):
            np.testing.assert_array_equal(cell(i, col), cell(0, col))
    assert (cell(3, 2).min(-1) < 200).mean() < 0.01  # after the reset: no shape
    from model.storyboard import step_meshes  # (File > Play back session shows the same)

    assert step_meshes(sf.steps) == [sf.steps[0]["mesh"]] * 3 + [None]


def test_a_long_session_s_storyboard_goes_on_pages_no_taller_than_the_cap(demo, tmp_path, capsys):
    """A storyboard was one PNG a row per step, however many: 218 px a step at the default size, so a
    session of hundreds of steps made an image tens of thousands of pixels tall (past what viewers
    show, and JPEG's 65535). Now pages of at most MAX_HEIGHT pixels: every step on one of them, in
    order, each page but the last naming the next."""
    import cv2

    from model.cli import main
    from model.storyboard import LABEL_H

    size, gap, max_height = 192, 4, 8192  # the default cell size; the cap on a page's height (documented)
    head_h, row_h = LABEL_H + 6, LABEL_H + size + gap
    per = (max_height - head_h - LABEL_H) // row_h  # steps a page holds: 37
    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    n = 2 * per + 6
    sketched = {0, per - 1, per, n - 1}  # either side of the first page break, and the last step
    for i in range(n):
        if i in sketched:
            rec.generate(s, demo_sketches(demo.model)[0], V0)
        else:
            rec.reset(s)
    sess = rec.save(tmp_path / "long.zip")
    assert main(["session", "storyboard", str(sess), "--out", str(tmp_path / "board.png")]) == 0
    assert cv2.imread(str(tmp_path / "board.png")).shape[0] <= max_height
    out = capsys.readouterr().out
    assert f"({n} steps, 3 pages: board_page2.png, board_page3.png beside it)" in out, out
    assert not (tmp_path / "board_page4.png").exists()
    pages = [cv2.imread(str(tmp_path / f)) for f in ("board.png", "board_page2.png", "board_page3.png")]
    assert [p.shape[0] for p in pages] == [head_h + per * row_h + LABEL_H] * 2 + [head_h + 6 * row_h]
    assert all(p.shape[0] <= max_height and p.shape[1] == 3 * size + 4 * gap for p in pages)
    for k, page in enumerate(pages):
        rows = (page.shape[0] - head_h) // row_h
        for r in range(rows):  # step k * per + r: strokes in its sketch cell where it had a sketch
            y = head_h + r * row_h + LABEL_H
            cell = page[y : y + size, gap : gap + size]
            assert ((cell.max(-1) < 100).mean() > 0.005) == (k * per + r in sketched), (k, r)
        foot = page[head_h + rows * row_h :].astype(int)  # "... steps #37-#79 continue on board_page2.png"
        assert (foot[..., 2] - foot[..., 0] > 60).any() == (k < 2), k
    from model.storyboard import MAX_HEIGHT, steps_per_page

    assert MAX_HEIGHT == max_height and (steps_per_page(64), steps_per_page(size), steps_per_page(1024)) == (90, per, 7)
    # a shorter session's board in the same place leaves none of the longer one's pages behind
    short = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    short.generate(s, demo_sketches(demo.model)[0], V0)
    assert main(["session", "storyboard", str(short.save(tmp_path / "short.zip")), "--out",
                 str(tmp_path / "board.png")]) == 0
    assert not (tmp_path / "board_page2.png").exists() and not (tmp_path / "board_page3.png").exists()


def test_replay_refuses_other_weights_unless_given(bundle, tmp_path, capsys):
    path, model = bundle
    mine = tmp_path / "mine.pt"
    shutil.copy(path, mine)
    _, rec = record(model, weights_identity(mine), short=True)
    sess = rec.save(tmp_path / "s")
    # the file at the recorded path changes (other bytes, other sha256)
    weights.save_bundle(mine, model.state_dict(), model.cfg.to_dict(), {"note": "re-exported"})
    from model.cli import main

    assert main(["session", "replay", str(sess), "--out", str(tmp_path / "o1")]) == 2
    err = capsys.readouterr().err
    assert "sha256" in err and "--weights" in err and "mine.pt" in err
    assert main(["session", "replay", str(sess), "--out", str(tmp_path / "o2"), "--weights", str(mine),
                 "--points", "20000"]) == 0
    text = capsys.readouterr().out
    assert "instead of the recorded" in text and "all match" in text
    # development weights cannot be re-created: say so
    _, rec_demo = record(model, short=True)
    with pytest.raises(recording.WeightsMismatch, match="cannot be re-created.*--weights"):
        replay(rec_demo.save(tmp_path / "d"))
    rep = replay(tmp_path / "d", model_for=lambda cat: model, n_points=20000)
    assert rep.ok and rep.min_iou >= 0.99


def test_resume_starts_after_the_last_reset_or_category_switch(demo, tmp_path):
    s, rec = record(demo.model, short=True)
    rec.reset(s)
    sk0, _ = demo_sketches(demo.model)
    rec.generate(s, sk0, V1)
    rec.switch_category("airplane", weights_identity(kind="demo"))
    s2 = Session("airplane", model=demo.model, resolution=32, history=8)
    rec.generate(s2, sk0, V0)
    doc = rec.document()
    kinds = [st["kind"] for st in doc["steps"]]
    assert kinds[2:] == ["reset", "generate", "category", "generate"]
    assert resume_start(doc) == 5 and doc["final_category"] == "airplane" and doc["category"] == "chair"
    sf = load_session(rec.save(tmp_path / "s"))
    made = []

    def session_for(cat):
        made.append(cat)
        return Session(cat, model=demo.model, resolution=32, history=8)

    s3, _ = replay_steps(sf, session_for, resume_start(sf.doc))
    assert made == ["airplane"] and s3.category == "airplane"
    same_state(s2, s3)
    made.clear()
    replay_steps(sf, session_for)  # the whole story: chair, then airplane
    assert made == ["chair", "airplane"]


def test_mesh_iou_known_answers():
    import trimesh

    box = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    half = trimesh.creation.box(extents=(0.5, 0.5, 0.25))
    assert mesh_iou(box, box, 20000) == 1.0
    assert mesh_iou(box, half, 50000) == pytest.approx(0.5, abs=0.02)
    assert mesh_iou(trimesh.Trimesh(), trimesh.Trimesh()) == 1.0 and mesh_iou(box, trimesh.Trimesh()) == 0.0


def test_autosave_lock_marks_crashes(tmp_path):
    root = tmp_path / "auto"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    crashed = AutosaveStore(root)
    crashed.acquire()
    (crashed.slot / "lock.json").write_text(json.dumps({"pid": dead.pid, "host": crashed.host, "started": "x"}))
    rec = Recorder("chair")
    rec.record("reset", seconds=0.0)
    crashed.save(rec)
    alive = AutosaveStore(root)  # another instance that is still running (this process)
    alive.acquire()
    alive.save(rec)
    me = AutosaveStore(root)
    me.acquire()
    found = me.crashed()
    assert [c.slot for c in found] == [crashed.slot] and found[0].pid == dead.pid and found[0].steps == 1
    assert me.previous() == found[0].session
    me.forget(crashed.slot)
    assert me.crashed() == []
    alive.release()  # a clean exit: the lock goes, the autosave stays
    assert not (alive.slot / "lock.json").exists() and AutosaveStore.latest(alive.slot) is not None
    me.release()
    assert not me.slot.exists()  # nothing was saved in it: removed
    keep = AutosaveStore(root, keep=1)
    keep.prune()
    assert len([p for p in root.iterdir() if p.is_dir()]) == 1
    assert os.getpid() > 0


def test_an_older_recording_replays_with_the_extraction_it_was_made_with(demo, tmp_path, monkeypatch):
    import model.session as ms
    from model.extract import DEFAULT_RULE, LEGACY_RULE

    s = Session("chair", model=demo.model, resolution=64, history=4, rule=LEGACY_RULE)
    eng = engine_settings(s)
    assert eng["band"] == [0.0] * 3 and eng["base_resolution"] == 32 and eng["margin"] == 1
    assert engine_settings(Session("chair", model=demo.model))["band"] == list(DEFAULT_RULE.band)
    json.dumps(eng)  # plain JSON
    rec = Recorder("chair", weights_identity(kind="demo"), eng)
    sk0, sk1 = demo_sketches(demo.model)
    rec.generate(s, sk0, V0)
    rec.generate(s, sk1, V1)
    path = rec.save(tmp_path / "old")
    doc = json.loads((path / "session.json").read_text())
    for k in ("base_resolution", "band", "band_gap"):  # what a file from before the near-miss rule holds
        del doc["engine"][k]
    (path / "session.json").write_text(json.dumps(doc))
    seen = []

    class Spy(ms.Session):
        def __init__(self, *a, **k):
            seen.append(k["rule"])
            super().__init__(*a, **k)

    monkeypatch.setattr(ms, "Session", Spy)
    rep = replay(path, model_for=lambda cat: demo.model, n_points=20000)
    assert rep.ok and rep.min_iou >= 0.99
    assert seen and all(r == LEGACY_RULE for r in seen)


def test_later_depth_setting_is_recorded_and_replayed(demo, tmp_path, monkeypatch):
    import model.session as ms

    s = Session("chair", model=demo.model, resolution=64, history=4)
    s.later_depth = "silhouette"
    eng = engine_settings(s)
    assert eng["later_depth"] == "silhouette"
    rec = Recorder("chair", weights_identity(kind="demo"), eng)
    sk0, sk1 = demo_sketches(demo.model)
    rec.generate(s, sk0, V0)
    rec.generate(s, sk1, V1)
    path = rec.save(tmp_path / "noref")
    made = []

    class Spy(ms.Session):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            made.append(self)

    monkeypatch.setattr(ms, "Session", Spy)
    rep = replay(path, model_for=lambda cat: demo.model, n_points=20000)
    assert rep.ok and rep.min_iou >= 0.99
    assert made and all(m.later_depth == "silhouette" for m in made)
    # a file from before the setting existed replays with the paper's t*
    doc = json.loads((path / "session.json").read_text())
    del doc["engine"]["later_depth"]
    (path / "session.json").write_text(json.dumps(doc))
    made.clear()
    replay(path, model_for=lambda cat: demo.model, n_points=20000)
    assert made and all(m.later_depth == "reference" for m in made)


def test_mirror_steps_and_settings_are_recorded_and_replayed(demo, tmp_path):
    """Mirror symmetry turned on mid-session (a step that extracts the shape again), a refine with
    it, an undo back past it, and a refine without it: the replay rebuilds every mesh and state."""
    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    assert rec.engine["mirror"] is None
    sk0, sk1 = demo_sketches(demo.model)
    rec.generate(s, sk0, V0)
    plain = np.asarray(s.mesh.vertices).copy()
    assert rec.set_mirror(s, "mean").kind == "mirror"
    rec.generate(s, sk1, V1)
    rec.undo(s)
    rec.undo(s)  # before the mirror step: off again
    assert s.mirror is None
    np.testing.assert_array_equal(np.asarray(s.mesh.vertices), plain)
    rec.generate(s, sk1, V1)
    assert rec.set_mirror(s, "mean").kind == "mirror"
    assert [st.get("mirror") for st in rec.steps] == [None, "mean", "mean", "mean", None, None, "mean"]
    assert rec.steps[1]["kind"] == "mirror" and rec.steps[1]["mesh"]
    path = rec.save(tmp_path / "mirror")
    rep = replay(path, model_for=lambda cat: demo.model, n_points=20000)
    assert rep.ok and rep.min_iou >= 0.99 and len(rep.steps) == 7
    assert [r["iou"] is not None for r in rep.steps] == [True] * 7
    t, _ = replay_steps(load_session(path), fresh(demo.model))
    same_state(s, t)
    assert t.mirror == "mean"
    # an unknown setting is refused when the file is opened
    doc = json.loads((path / "session.json").read_text())
    doc["steps"][2]["mirror"] = "left"
    (path / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match="mirror setting"):
        load_session(path)


def _mark_bf16(path, flags):
    """Say in ``path``'s session.json that its steps ran under bf16 autocast (``flags`` per step), as a
    machine with native bf16 records them."""
    doc = json.loads((path / "session.json").read_text())
    for st, f in zip(doc["steps"], flags):
        st["bf16"] = f
    doc["engine"]["bf16"] = bool(flags[0])
    (path / "session.json").write_text(json.dumps(doc))


def test_a_bf16_recording_replayed_in_fp32_is_judged_with_the_rounding_tolerance(demo, bundle, tmp_path, monkeypatch,
                                                                                    capsys):
    """A study recorded on a machine with AMX (bf16 autocast) and replayed on a CPU without native
    bf16 (fp32): the replay says so and judges those steps with IOU_OK_ACROSS_PRECISION, not IOU_OK
    (measured: rounding alone gave IoU 0.978-0.988 on bundled-weights chair sessions)."""
    import model.nets.common as common
    import model.session as ms

    monkeypatch.setattr(common, "cpu_bf16_supported", lambda: False)  # every CPU replays in fp32 here
    s = Session("chair", model=demo.model, resolution=32, history=4)
    sk0, sk1 = demo_sketches(demo.model)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    rec.generate(s, sk0, V0)
    rec.generate(s, sk1, V1)
    assert [st["bf16"] for st in rec.steps] == [False, False]  # each step records its precision
    paths = {name: rec.save(tmp_path / name) for name in ("fp32", "bf16", "mixed")}
    _mark_bf16(paths["bf16"], [True, True])
    _mark_bf16(paths["mixed"], [True, False])  # opened on a machine without AMX and continued there
    calls = []
    real = ms.Session.use_bf16
    monkeypatch.setattr(ms.Session, "use_bf16", lambda self, w: calls.append(w) or real(self, w))
    same = replay(paths["fp32"], model_for=lambda cat: demo.model, n_points=20000)
    other = replay(paths["bf16"], model_for=lambda cat: demo.model, n_points=20000)
    # each step asks for its recorded precision, then the session's own (fp32 on this CPU) comes back
    assert calls == [False, False, False, True, True, False]
    mixed = replay(paths["mixed"], model_for=lambda cat: demo.model, n_points=20000)
    assert same.threshold == recording.IOU_OK == 0.99 and same.ok
    assert other.threshold == recording.IOU_OK_ACROSS_PRECISION == 0.95 and other.ok
    assert [r["threshold"] for r in same.steps] == [0.99, 0.99]
    assert [r["threshold"] for r in other.steps] == [0.95, 0.95]
    assert [r["threshold"] for r in mixed.steps] == [0.95, 0.99]
    assert not any("bf16" in n for n in same.notes)
    assert any("recorded under bf16 autocast are replayed in fp32 (this CPU has no native bf16)" in n
               and "0.95" in n for n in other.notes)
    # a file from before steps recorded their precision: the session's engine.bf16 counts for every step
    doc = json.loads((paths["bf16"] / "session.json").read_text())
    for st in doc["steps"]:
        del st["bf16"]
    (paths["bf16"] / "session.json").write_text(json.dumps(doc))
    assert [r["threshold"] for r in replay(paths["bf16"], model_for=lambda cat: demo.model, n_points=20000).steps] \
        == [0.95, 0.95]
    # a mesh that moved by rounding (IoU 0.97) fails the same-precision check and passes the other
    monkeypatch.setattr(recording, "mesh_iou", lambda a, b, n=100_000, seed=0: 0.97)
    assert not replay(paths["fp32"], model_for=lambda cat: demo.model).ok
    assert replay(paths["bf16"], model_for=lambda cat: demo.model).ok
    assert not replay(paths["mixed"], model_for=lambda cat: demo.model).ok  # its fp32 step must match at 0.99
    from model.cli import main

    assert main(["session", "replay", str(paths["mixed"]), "--out", str(tmp_path / "cli"), "--weights",
                 str(bundle[0]), "--points", "1000"]) == 1
    text = capsys.readouterr().out
    assert "MISMATCH: step 1 below 0.99" in text and "replayed in fp32" in text
    monkeypatch.setattr(recording, "mesh_iou", lambda a, b, n=100_000, seed=0: 0.9)
    rep = replay(paths["bf16"], model_for=lambda cat: demo.model, out=tmp_path / "o")
    assert not rep.ok and json.loads((tmp_path / "o" / "replay.json").read_text())["threshold"] == 0.95


def test_the_interaction_log_is_saved_loaded_continued_and_checked(demo, tmp_path):
    from model.recording import MAX_EVENTS, Recorder

    _, rec = record(demo.model)
    rec.log("stroke", tool="pen", points=12, seconds=0.8, view=[30, 15])
    rec.log("view", view=[45, 15])
    rec.log("view", view=[60, 15])  # a drag's views: one event, where it ended
    rec.log("undo_stroke", view=[60, 15])
    assert [e["kind"] for e in rec.events] == ["stroke", "view", "undo_stroke"]
    assert rec.events[1]["view"] == [60, 15] and all(e["t"] >= 0 for e in rec.events)
    with pytest.raises(TypeError):
        rec.log("stroke", tool=object())  # JSON values only
    with pytest.raises(ValueError, match="kind"):
        rec.log("")
    p = rec.save(tmp_path / "s.zip")
    sf = load_session(p)
    assert [e["kind"] for e in sf.doc["events"]] == ["stroke", "view", "undo_stroke"]
    again = Recorder.from_session(sf)
    again.log("clear", view=[60, 15])
    assert [e["kind"] for e in again.events] == ["stroke", "view", "undo_stroke", "clear"]
    doc = json.loads((rec.save(tmp_path / "f") / "session.json").read_text())
    doc["events"] = [{"kind": "stroke"}]  # no time
    (tmp_path / "f" / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match="events"):
        load_session(tmp_path / "f")
    del doc["events"]  # files from before the log read as before
    (tmp_path / "f" / "session.json").write_text(json.dumps(doc))
    assert Recorder.from_session(load_session(tmp_path / "f")).events == []
    small = Recorder("chair")
    for i in range(MAX_EVENTS + 5):
        small._events.append({"t": 0.0, "kind": "x", "i": i})
    small.log("last")
    assert len(small.events) == MAX_EVENTS and small.events[-1]["kind"] == "last"


def test_a_category_switch_records_the_new_sessions_mirror_setting_and_a_resume_gets_it(demo, tmp_path):
    """Chair with Mirror off, then a switch to a category that starts with Mirror on (the app sets
    it before the switch is recorded): the resumed (and the replayed) session has the setting the
    recorded one had after the switch, not the chair's."""
    s = Session("chair", model=demo.model, resolution=32, history=8)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    sk0, _ = demo_sketches(demo.model)
    rec.generate(s, sk0, V0)
    s2 = Session("airplane", model=demo.model, resolution=32, history=8)
    s2.mirror = "mean"
    rec.switch_category("airplane", weights_identity(kind="demo"), engine_settings(s2))
    assert rec.steps[-1]["mirror"] == "mean"
    sf = load_session(rec.save(tmp_path / "s"))
    resumed, _ = replay_steps(sf, fresh(demo.model), resume_start(sf.doc))
    assert resumed.category == "airplane" and resumed.mirror == "mean"
    whole, _ = replay_steps(sf, fresh(demo.model))
    assert whole.mirror == "mean"


def test_a_continued_recording_keeps_its_modified_time_until_a_new_step(demo, tmp_path):
    _, rec = record(demo.model, short=True)
    rec.modified = "2030-01-02T03:04:05.678Z"  # the last step's time
    sf = load_session(rec.save(tmp_path / "s"))
    again = Recorder.from_session(sf)
    assert again.document()["modified"] == "2030-01-02T03:04:05.678Z" != again.created


def test_a_storyboard_of_a_session_with_a_damaged_sketch_draws_the_rest(demo, tmp_path, capsys):
    """One step sketch cut short (a copy that stopped) made ``session storyboard`` refuse the whole session (exit 2,
    "not a readable PNG"), while File > Open session opens such a session without it: the board is drawn, the
    damaged sketch's cell says so, and a warning names the file."""
    import cv2

    from model.cli import main
    from model.storyboard import LABEL_H

    _, rec = record(demo.model)
    sess = rec.save(tmp_path / "s")
    first = load_session(sess).steps[1]["sketch"]
    (sess / first).write_bytes((sess / first).read_bytes()[:40])
    board = tmp_path / "b.png"
    assert main(["session", "storyboard", str(sess), "--out", str(board), "--size", "96"]) == 0
    out = capsys.readouterr().out
    assert f"warning: {first} (step 1's sketch) cannot be read (its cell says so)" in out and "wrote" in out, out
    img = cv2.imread(str(board))
    n = len(load_session(sess, []).steps)
    assert img.shape[0] == LABEL_H + 6 + n * (LABEL_H + 96 + 4)  # every step has its row


def test_file_sha256_hashes_a_file_put_in_place_with_the_same_size_and_mtime_again(tmp_path):
    """The weights' sha256 was cached by (path, size, mtime): a bundle replaced by another of the same size and
    modification time (``cp -p``, a sync tool) kept the old file's hash, so a session recorded with it named the
    wrong weights. The inode and status change time are part of the key."""
    import hashlib

    from model.recording import file_sha256

    p = tmp_path / "w.pt"
    p.write_bytes(b"a" * 64)
    st = p.stat()
    assert file_sha256(p) == hashlib.sha256(b"a" * 64).hexdigest()
    other = tmp_path / "other.pt"
    other.write_bytes(b"b" * 64)
    os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))  # cp -p: the same modification time
    os.replace(other, p)
    assert (p.stat().st_size, p.stat().st_mtime_ns) == (st.st_size, st.st_mtime_ns)
    assert file_sha256(p) == hashlib.sha256(b"b" * 64).hexdigest()
