"""Damaged session files (model/recording.py): every kind of damage is a ``SessionFileError`` naming
the file and what is wrong, never a bare KeyError/TypeError/OverflowError..., and nothing is lost.

No network runs here: the files are made with ``Recorder.record`` (the low-level step record) and
tiny images, so each test takes well under a second."""

import json
import shutil
import types
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from model import recording
from model.recording import AutosaveStore, Recorder, SessionFileError, load_session, replay, replay_steps


def _sketch(seed=0):
    rng = np.random.default_rng(seed)
    return rng.random((256, 256)) > 0.7  # noisy: compresses badly, so a zip member has real deflate data


def _recorder(n=2, engine=None):
    rec = Recorder("chair", None, engine or {"resolution": 32, "history": 4})
    for i in range(n):
        rec.record("generate" if i == 0 else "refine", view=(30.0 + 90 * i, 15.0), sketch=_sketch(i))
    return rec


@pytest.fixture
def good(tmp_path):
    return _recorder().save(tmp_path / "good")


def _variant(good, name, edit_doc=None, text=None):
    """A copy of ``good`` whose session.json is edited (``edit_doc(doc)``) or replaced by ``text``."""
    p = good.parent / name
    shutil.copytree(good, p)
    if edit_doc is not None:
        doc = json.loads((p / "session.json").read_text())
        edit_doc(doc)
        text = json.dumps(doc)
    if text is not None:
        (p / "session.json").write_text(text)
    return p


def _set(key, value, step=None):
    def edit(doc):
        (doc if step is None else doc["steps"][step])[key] = value
    return edit


# ----------------------------------------------------------------------------------------------
# session.json
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("old, new", [('"seconds": 0.0', '"seconds": NaN'),
                                      ('"seconds": 0.0', '"seconds": -Infinity'),
                                      ('"seconds": 0.0', '"seconds": 1e999'),  # parses as inf
                                      ('"events": []', '"events": [{"t": NaN, "kind": "clear"}]')])
def test_nan_or_infinity_anywhere_is_refused_when_opened_not_when_saved_again(good, old, new):
    """The writer never writes NaN/Infinity (allow_nan=False): such a file loaded as good before, and then
    every save of the continued session (and every autosave) failed with a bare ValueError."""
    text = (good / "session.json").read_text()
    assert old in text
    p = _variant(good, "nan", text=text.replace(old, new, 1))
    with pytest.raises(SessionFileError, match=r"nan.*session\.json is corrupt.*(NaN|Infinity|1e999)"):
        load_session(p)


@pytest.mark.parametrize("value", ["1" * 5000, "[" * 100_000 + "]" * 100_000])
def test_json_that_python_cannot_parse_is_a_session_file_error(good, value):
    """A 5000-digit number (a bare ValueError from Python's int limit) or a deeply nested array (a
    RecursionError) in session.json."""
    text = (good / "session.json").read_text().replace('"canvas": null', f'"canvas": {value}')
    p = _variant(good, "odd", text=text)
    with pytest.raises(SessionFileError, match=r"odd.*session\.json is corrupt"):
        load_session(p)


@pytest.mark.parametrize("edit, what", [(_set("view", [10**400, 15.0], 0), "needs a view"),
                                        (lambda d: d["steps"].append({"index": 2, "kind": "scale",
                                                                      "target_scale": 10**400}), "target_scale"),
                                        (lambda d: d["steps"].append({"index": 2, "kind": "mesh",
                                                                      "input": "steps/x.ply", "fit_steps": 1,
                                                                      "fit_views": [[0, -10**400]]}), "fit_views")])
def test_huge_integers_in_views_and_scales_are_refused(good, edit, what):
    """JSON integers too large for a float made the finiteness check itself raise OverflowError."""
    with pytest.raises(SessionFileError, match=f"huge is corrupt: step .*{what}"):
        load_session(_variant(good, "huge", edit))


@pytest.mark.parametrize("index", ["missing", "1", None, -1, 2, 10**30, True, 1.0])
def test_a_step_without_a_valid_index_is_refused(good, index):
    """A step's index names its files in a replay's output (``{index:04d}_mesh.ply``): a missing one was
    a KeyError in ``replay``, a string a ValueError, None a TypeError, and -1 or 10**30 wrote odd files."""
    def edit(doc):
        if index == "missing":
            del doc["steps"][1]["index"]
        else:
            doc["steps"][1]["index"] = index
    with pytest.raises(SessionFileError, match=r"idx is corrupt: step 1 has no valid index \(an integer from 0 to 1"):
        load_session(_variant(good, "idx", edit))


@pytest.mark.parametrize("value", ["chair.pt", 5, None, ["kind", "bundle"]])
def test_weights_entries_must_be_objects(good, value):
    """``weights`` values were not checked: continuing such a file (``Recorder.from_session``) raised a bare
    TypeError/ValueError, and the app's open job an AttributeError (``rec_id.get``)."""
    with pytest.raises(SessionFileError, match=r"w is corrupt: the weights of \"chair\" are not an object"):
        load_session(_variant(good, "w", _set("weights", {"chair": value})))


@pytest.mark.parametrize("canvas", [[1, 2], "canvas/a.png", 3, True])
def test_the_canvas_must_be_an_object_or_null(good, canvas):
    """A canvas that is not an object loaded as good, then ``canvas_restore`` (app.session_io) raised
    AttributeError on it, which the app's Open did not catch."""
    with pytest.raises(SessionFileError, match=r"c is corrupt: \"canvas\" is not an object"):
        load_session(_variant(good, "c", _set("canvas", canvas)))


@pytest.mark.parametrize("bases", [5, 1.5, True])
def test_canvas_bases_that_are_not_a_list_do_not_crash_the_loader(good, bases):
    """``canvas_files`` iterated ``bases`` as it was: a number was a TypeError from ``load_session``."""
    p = _variant(good, "b", _set("canvas", {"bases": bases}))
    sf = load_session(p)  # the loader reads no canvas images; canvas_restore says the canvas is corrupt
    assert sf.canvas == {"bases": bases} and recording.canvas_files(sf.canvas) == []


# ----------------------------------------------------------------------------------------------
# referenced files
# ----------------------------------------------------------------------------------------------


def _png_with_size(data: bytes, w: int, h: int) -> bytes:
    """``data`` (a PNG) with its IHDR saying ``w`` x ``h`` (CRC fixed)."""
    ihdr = b"IHDR" + w.to_bytes(4, "big") + h.to_bytes(4, "big") + data[24:29]
    return data[:12] + ihdr + zlib.crc32(ihdr).to_bytes(4, "big") + data[33:]


def test_a_png_whose_header_says_a_huge_size_is_refused_before_it_is_decoded(good, monkeypatch):
    """A 30000x30000 grey PNG (under a MB on disk) took 13 s and ~1 GB to decode before the loader said
    it had the wrong size; the size is in the PNG's header."""
    import cv2

    rel = "steps/0001_sketch.png"
    p = _variant(good, "big")
    (p / rel).write_bytes(_png_with_size((p / rel).read_bytes(), 30000, 30000))
    real = cv2.imdecode

    def imdecode(buf, flags):
        assert bytes(buf[16:20]) == (256).to_bytes(4, "big"), "decoded a PNG of the wrong size"
        return real(buf, flags)

    monkeypatch.setattr(cv2, "imdecode", imdecode)
    with pytest.raises(SessionFileError, match=r"big: steps/0001_sketch.png \(step 1's sketch\) is 30000x30000, "
                                               r"expected 256x256"):
        load_session(p)
    monkeypatch.undo()
    # a reference photo may be up to PHOTO_MAX_SIDE a side: one the header says is larger is refused too
    photo = "canvas/photo-1.png"
    shutil.copy(p / "steps/0000_sketch.png", p / "steps/0001_sketch.png")
    (p / "canvas").mkdir()
    (p / photo).write_bytes(_png_with_size((p / "steps/0000_sketch.png").read_bytes(), 5000, 20))
    doc = json.loads((p / "session.json").read_text())
    doc["canvas"] = {"underlays": [{"image": photo}]}
    (p / "session.json").write_text(json.dumps(doc))
    with pytest.raises(SessionFileError, match=r"canvas/photo-1.png \(a reference photo\) is 5000x20, larger than"):
        load_session(p)


def test_a_zip_member_with_damaged_compressed_data_is_a_session_file_error(tmp_path):
    """Flipped bytes inside a deflated member: zipfile raised a bare zlib.error."""
    z = _recorder(1).save(tmp_path / "s.zip")
    data = bytearray(z.read_bytes())
    with zipfile.ZipFile(z) as zf:
        info = zf.getinfo("steps/0000_sketch.png")
    assert info.compress_type == zipfile.ZIP_DEFLATED and info.compress_size > 100
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    for i in range(start + 10, start + info.compress_size - 10):
        data[i] ^= 0x5A
    (tmp_path / "bad.zip").write_bytes(bytes(data))
    with pytest.raises(SessionFileError, match=r"bad.zip: steps/0000_sketch.png cannot be read from the archive"):
        load_session(tmp_path / "bad.zip")


def test_a_point_cloud_whose_header_claims_a_huge_array_is_a_session_file_error(tmp_path):
    """A damaged .npy header saying (10^13, 3): numpy raised MemoryError out of ``load_session``."""
    import io

    from model.pointcloud import npy_bytes

    rec = _recorder(1)
    rel = rec._add_file("steps/0001_points.npy", npy_bytes(np.zeros((4, 3), np.float32)))
    rec.record("points", seconds=0.0, points=rel, n_points=4)
    p = rec.save(tmp_path / "pts")
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f4", "fortran_order": False, "shape": (10**13, 3)})
    (p / rel).write_bytes(buf.getvalue() + b"\0" * 48)
    with pytest.raises(SessionFileError, match=r"pts: steps/0001_points.npy \(step 1's points\)"):
        load_session(p)


# ----------------------------------------------------------------------------------------------
# replaying
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("edit, why", [(lambda d: d["engine"].update(resolution=None), "int"),
                                       (lambda d: d["engine"].update(resolution="x"), "invalid literal"),
                                       (lambda d: d["engine"].update(history=-1), "history must be"),
                                       (lambda d: d["engine"].update(band="x"), "could not convert"),
                                       (lambda d: d["engine"].update(later_depth=5), "later_depth must be"),
                                       (lambda d: d.update(category="sofa"), "unknown category 'sofa'")])
def test_a_replay_with_unusable_engine_settings_or_category_is_a_session_file_error(good, edit, why):
    """The first session of a replay was made outside ``replay_steps``' error handling: damaged engine
    settings or an unknown category were bare TypeError/ValueError that did not name the file."""
    p = _variant(good, "eng", edit)
    with pytest.raises(SessionFileError, match=f"eng: replaying failed: cannot start the .* session: .*{why}"):
        replay(p, model_for=lambda cat: None)  # Session refuses the settings before it needs a model


def test_a_step_that_fails_in_a_replay_names_the_file(good):
    class Broken:
        category = "chair"

        def generate(self, *a):
            raise ValueError("boom")

    with pytest.raises(SessionFileError, match=r"good: replaying step 0 \(generate\) failed: boom"):
        replay_steps(load_session(good), lambda cat: Broken())


def test_duplicate_step_numbers_do_not_overwrite_each_others_replay_output(good, tmp_path, monkeypatch):
    """Two steps numbered 0 (a hand-edited file, which still opens): the replay's output files were named by
    the recorded number, so the second step's sketch and mesh replaced the first one's."""
    import trimesh

    import model.session as ms

    meshes = iter([trimesh.creation.box(), trimesh.creation.icosphere(1)])

    class Stub:  # a session that answers each sketch with a mesh of its own, no network
        def __init__(self, category, **kw):
            self.category, self.bf16 = category, False

        def generate(self, sketch, view, mask):
            return types.SimpleNamespace(kind="first", mesh=next(meshes))

    monkeypatch.setattr(ms, "Session", Stub)
    p = _variant(good, "dup", _set("index", 0, 1))
    rep = replay(p, tmp_path / "out", model_for=lambda cat: None, n_points=1000)
    assert [r["index"] for r in rep.steps] == [0, 0]
    out = tmp_path / "out" / "steps"
    assert sorted(f.name for f in out.iterdir()) == ["0000_mesh.ply", "0000_sketch.png", "0001_mesh.ply",
                                                     "0001_sketch.png"]
    assert (out / "0000_sketch.png").read_bytes() == (p / "steps/0000_sketch.png").read_bytes()
    assert (out / "0001_sketch.png").read_bytes() == (p / "steps/0001_sketch.png").read_bytes()


@pytest.mark.parametrize("ident", [{"kind": "bundle", "sha256": "ab" * 32, "path": ["a"]},
                                   {"kind": "bundle", "sha256": "ab" * 32, "path": 5},
                                   {"kind": "bundle", "sha256": "ab" * 32, "path": "."}])
def test_recorded_weights_whose_path_is_not_a_file_are_a_clear_mismatch(ident, tmp_path, monkeypatch):
    """A recorded weights path that is a list, a number (TypeError) or a folder (IsADirectoryError)."""
    from model import weights

    monkeypatch.setattr(weights, "weights_path", lambda cat: tmp_path / "absent.pt")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(recording.WeightsMismatch, match="recorded with .* no such file exists here"):
        recording.resolve_weights(ident, "chair")


# ----------------------------------------------------------------------------------------------
# autosave
# ----------------------------------------------------------------------------------------------


def test_damaged_autosaves_and_locks_are_skipped_not_raised(tmp_path):
    """The autosave listing runs at every start of the app: a session.json that is a JSON list, a lock that
    is a list or holds an impossible pid, and ``steps`` that are not a list were AttributeError,
    OverflowError and TypeError out of ``latest``, ``crashed`` and ``previous``."""
    root = tmp_path / "auto"
    me = AutosaveStore(root)
    me.acquire()
    for i, text in enumerate(("[1]", "5", "null")):  # a list, a number, null
        d = root / f"20200101T00000{i}-1-abcdef" / "rec"
        d.mkdir(parents=True)
        (d / "session.json").write_text(text)
        assert AutosaveStore.latest(d.parent) is None
    good = _recorder(1)
    names = {"list": "20200101T000000-2-000001", "inf": "20200101T000000-2-000002",
             "huge": "20200101T000000-2-000003", "nan": "20200101T000000-2-000004", "str": "20200101T000000-2-000005"}
    for name, lock in (("list", "[1]"), ("inf", '{"pid": Infinity}'), ("huge", '{"pid": 100000000000000000000000}'),
                       ("nan", '{"pid": NaN}'), ("str", '"x"')):
        slot = root / names[name]
        (slot / good.id).mkdir(parents=True)
        good.save(slot / good.id)
        (slot / "lock.json").write_text(lock)
    found = me.crashed()  # every one of them is a crash whose writer is gone
    assert sorted(c.slot.name for c in found) == sorted(names.values())
    assert all(c.steps == 1 for c in found) and me.previous() is not None
    slot = root / names["list"]
    doc = json.loads((slot / good.id / "session.json").read_text())
    doc["steps"] = 7
    (slot / good.id / "session.json").write_text(json.dumps(doc))
    assert {c.slot.name: c.steps for c in me.crashed()}[names["list"]] == 0
    me.prune()  # reads the same locks and autosaves
    assert me.slot.is_dir()


def test_a_failed_zip_save_keeps_the_previous_archive(tmp_path, monkeypatch):
    """Saving over an existing .zip that fails (disk full) leaves the old archive as it was: written to a
    temporary file and renamed (the folder case is in test_recording)."""
    rec = _recorder(1)
    z = rec.save(tmp_path / "s.zip")
    before = z.read_bytes()
    rec.record("refine", view=(90.0, 15.0), sketch=_sketch(5))
    import model.data.store as store

    real = store.os.replace
    monkeypatch.setattr(store.os, "replace", lambda a, b: (_ for _ in ()).throw(OSError(28, "No space left")))
    with pytest.raises(OSError):
        rec.save(z)
    monkeypatch.setattr(store.os, "replace", real)
    assert z.read_bytes() == before and len(load_session(z).steps) == 1
    assert [f.name for f in tmp_path.iterdir()] == ["s.zip"]  # no temporary left


def test_saving_to_a_session_folders_session_json_saves_over_that_folder(tmp_path):
    """A save dialog goes into a folder typed as the name, so a user saves over an existing session folder by
    picking its session.json: that is the folder (as Open reads it), not 'a file of that name exists'."""
    first = _recorder(1).save(tmp_path / "mine")
    assert first == tmp_path / "mine"
    p = _recorder(2).save(tmp_path / "mine" / "session.json")
    assert p == tmp_path / "mine" and (p / "session.json").is_file() and not (p / "session.json").is_dir()
    assert len(load_session(p).steps) == 2
    assert sorted(f.name for f in tmp_path.iterdir()) == ["mine"]  # nothing left beside it
    fresh = tmp_path / "new"
    fresh.mkdir()  # a new, empty folder with the name typed in it
    assert _recorder(1).save(fresh / "session.json") == fresh and len(load_session(fresh).steps) == 1
    with pytest.raises(ValueError, match="not a session"):  # a folder of other files is still not replaced
        (tmp_path / "other").mkdir()
        (tmp_path / "other" / "notes.txt").write_text("mine")
        _recorder(1).save(tmp_path / "other" / "session.json")
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def test_the_storyboard_command_counts_one_step_in_the_singular(tmp_path, capsys):
    from model.cli import main

    sess = _recorder(1).save(tmp_path / "one.zip")
    assert main(["session", "storyboard", str(sess), "--out", str(tmp_path / "b.png"), "--size", "64"]) == 0
    out = capsys.readouterr().out
    assert "(1 step)" in out and "1 steps" not in out, out


def test_an_autosave_whose_process_id_another_process_took_after_a_restart_is_offered(tmp_path):
    """After a power cut the machine starts again and another process may get the crashed app's process ID: by
    the ID alone its autosave counted as a running instance's, so it was never offered, nor found by File >
    Recover autosave. A process that started after the lock was written is not its writer."""
    import os

    if not Path(f"/proc/{os.getpid()}/stat").is_file():
        pytest.skip("this system does not say when a process started")
    root = tmp_path / "autosave"
    old = AutosaveStore(root)
    old.acquire()
    old.save(_recorder(1))
    # the lock names this test's own (live) process, written long before it started: another run's, before a restart
    (old.slot / "lock.json").write_text(json.dumps({"pid": os.getpid(), "host": old.host,
                                                    "started": "2020-01-01T00:00:00.000Z"}))
    me = AutosaveStore(root)
    me.acquire()
    assert [c.slot for c in me.crashed()] == [old.slot] and me.previous() is not None
    from model.recording import lock_alive, utc_now

    assert not me.running(old.slot)
    assert lock_alive({"pid": os.getpid(), "started": utc_now()})  # this process's own lock: running
    (old.slot / "lock.json").write_text(json.dumps({"pid": os.getpid(), "host": old.host, "started": utc_now()}))
    assert me.crashed() == [] and me.running(old.slot)


def test_unicode_names_round_trip(tmp_path):
    for name in ("séance 日本", "Ünïcödé.zip"):
        p = _recorder(1).save(tmp_path / name)
        sf = load_session(Path(p))
        assert sf.path.name == name and len(sf.steps) == 1


def test_a_save_cut_off_between_its_renames_says_where_the_previous_session_is(good):
    # the process killed after write_session moved the old folder aside, before the new one went in
    aside = good.parent / f".{good.name}.old-1a2b3c4d"
    good.rename(aside)
    with pytest.raises(SessionFileError, match=r"a save of it was cut off.*\.good\.old-1a2b3c4d.*rename it to good"):
        load_session(good)
    aside.rename(good)
    assert load_session(good).steps


# ----------------------------------------------------------------------------------------------
# PNGs edited outside the app: huge headers, alpha, 16-bit
# ----------------------------------------------------------------------------------------------


def test_decode_png_of_a_header_over_opencvs_pixel_limit_is_a_session_file_error_naming_it():
    """OpenCV raises cv2.error (it does not return None) for a header claiming over 2^30 pixels: it escaped
    ``decode_png`` as cv2.error instead of the ``SessionFileError`` its callers catch."""
    import cv2

    data = _png_with_size(recording.encode_png(np.zeros((256, 256), np.uint8)), 60000, 60000)
    with pytest.raises(SessionFileError, match=r"s: steps/0000_sketch.png is too large"):
        recording.decode_png(data, "s: steps/0000_sketch.png")
    with pytest.raises(SessionFileError, match="too large"):  # and not a 16-bit or colour one either
        _, buf = cv2.imencode(".png", np.zeros((4, 4, 4), np.uint16))
        recording.decode_png(_png_with_size(buf.tobytes(), 60000, 60000), "x")


def test_an_edited_sketch_or_photo_with_transparency_is_composited_over_its_own_background(good):
    """Stored sketches and masks are white ink (255) on black (0); reference photos are grey photos, read with
    transparency over white as the app's Load reference photo reads them. A sketch re-saved by an image editor
    with a transparent background (its colour white, the ink opaque) was read as grey with the alpha dropped:
    ink everywhere. A 16-bit PNG comes out as the 8-bit image it was made from."""
    import cv2

    p = _variant(good, "edited")
    sf = load_session(p)
    ink0, ink1 = sf.sketch("steps/0000_sketch.png"), sf.sketch("steps/0001_sketch.png")
    assert 0.1 < ink0.mean() < 0.5
    rgba = np.full((256, 256, 4), 255, np.uint8)
    rgba[..., 3] = (ink0 * 255).astype(np.uint8)  # white ink on a transparent (white) background
    cv2.imwrite(str(p / "steps/0000_sketch.png"), rgba)
    cv2.imwrite(str(p / "steps/0001_sketch.png"), (ink1 * 255).astype(np.uint16) * 257)  # 16-bit grey
    photo = np.tile(np.arange(256, dtype=np.uint8), (100, 1))
    bgra = np.zeros((100, 256, 4), np.uint8)  # black where it is transparent: white once composited
    bgra[..., :3] = photo[..., None]
    bgra[:50, :, 3] = 255
    (p / "canvas").mkdir()
    cv2.imwrite(str(p / "canvas/photo-1.png"), bgra)
    cv2.imwrite(str(p / "canvas/base-1.png"), rgba)  # a canvas base is a sketch: over black
    doc = json.loads((p / "session.json").read_text())
    doc["canvas"] = {"underlays": [{"image": "canvas/photo-1.png"}], "bases": ["canvas/base-1.png"]}
    (p / "session.json").write_text(json.dumps(doc))
    sf = load_session(p)
    np.testing.assert_array_equal(sf.sketch("steps/0000_sketch.png"), ink0)
    np.testing.assert_array_equal(sf.sketch("steps/0001_sketch.png"), ink1)
    np.testing.assert_array_equal(sf.image("canvas/base-1.png"), (ink0 * 255).astype(np.uint8))
    got = sf.image("canvas/photo-1.png")
    assert got.dtype == np.uint8 and got.shape == (100, 256)
    np.testing.assert_array_equal(got[:50], photo[:50])
    assert (got[50:] == 255).all()


def test_a_replay_into_another_session_folder_is_refused_and_leaves_it_as_it_was(good, tmp_path, monkeypatch):
    """``--out`` naming another session's folder: the replay wrote its own sketches and meshes over that
    session's recorded steps/0000_sketch.png ... (the same names), so the other session lost its recording."""
    import trimesh

    import model.session as ms

    class Stub:  # a session that answers each sketch with a box, no network
        def __init__(self, category, **kw):
            self.category, self.bf16 = category, False

        def generate(self, sketch, view, mask):
            return types.SimpleNamespace(kind="first", mesh=trimesh.creation.box())

    monkeypatch.setattr(ms, "Session", Stub)
    rec = Recorder("chair", None, {"resolution": 32, "history": 4})
    rec.record("generate", view=(10.0, 5.0), sketch=_sketch(7))
    other = rec.save(tmp_path / "other")
    before = {f.relative_to(other): f.read_bytes() for f in other.rglob("*") if f.is_file()}
    with pytest.raises(ValueError, match=r"will not write the replay to .*other: it is a session folder"):
        replay(good, other, model_for=lambda cat: None, n_points=1000)
    assert {f.relative_to(other): f.read_bytes() for f in other.rglob("*") if f.is_file()} == before
    assert load_session(other).steps[0]["view"] == [10.0, 5.0]


def test_a_replay_into_the_folder_of_an_earlier_replay_leaves_none_of_its_files(good, tmp_path, monkeypatch):
    """Replaying a shorter session (or one whose step now has no mesh) into a folder that held an earlier
    replay: the earlier replay's steps/0001_mesh.ply ... stayed beside the new ones, read as this session's."""
    import trimesh

    import model.session as ms

    class Stub:
        def __init__(self, category, **kw):
            self.category, self.bf16 = category, False

        def generate(self, sketch, view, mask):
            return types.SimpleNamespace(kind="first", mesh=trimesh.creation.box())

    monkeypatch.setattr(ms, "Session", Stub)
    out = tmp_path / "out"
    replay(good, out, model_for=lambda cat: None, n_points=1000)
    assert sorted(f.name for f in (out / "steps").iterdir()) == ["0000_mesh.ply", "0000_sketch.png",
                                                                 "0001_mesh.ply", "0001_sketch.png"]
    (out / "notes.txt").write_text("mine")  # what the user put there stays
    (out / "steps" / "look.txt").write_text("mine")
    short = _variant(good, "short", lambda d: d.update(steps=d["steps"][:1]))
    rep = replay(short, out, model_for=lambda cat: None, n_points=1000)
    assert sorted(f.name for f in (out / "steps").iterdir()) == ["0000_mesh.ply", "0000_sketch.png", "look.txt"]
    assert (out / "steps" / "0000_sketch.png").read_bytes() == (short / "steps/0000_sketch.png").read_bytes()
    assert (out / "notes.txt").read_text() == "mine"
    assert len(json.loads((out / "replay.json").read_text())["steps"]) == 1 == len(rep.steps)
    assert any("earlier replay" in n for n in rep.notes)


def test_a_replay_of_a_session_without_steps_is_refused_and_writes_nothing(tmp_path, capsys):
    """A session saved before its first shape step (strokes only): ``session replay`` printed '0 steps ... all
    match' and exit status 0, as if it had checked something; the app's Play back and the storyboard refuse it."""
    from model.cli import main

    rec = Recorder("chair", None, {"resolution": 32, "history": 4})
    empty = rec.save(tmp_path / "empty")
    assert load_session(empty).steps == []
    with pytest.raises(SessionFileError, match="has no steps to replay"):
        replay(empty, tmp_path / "out", model_for=lambda cat: None)
    assert main(["session", "replay", str(empty), "--out", str(tmp_path / "out")]) == 2
    assert "has no steps to replay" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_load_session_can_collect_damaged_files_instead_of_raising(good):
    """``load_session(path, damaged)``: a garbage referenced file is listed, the rest is read, and the damaged
    file's bytes are kept as they are (a later save writes them back unchanged)."""
    doc = json.loads((good / "session.json").read_text())
    sketch, other = doc["steps"][1]["sketch"], doc["steps"][0]["sketch"]
    (good / sketch).write_bytes(b"garbage")
    with pytest.raises(SessionFileError, match="not a PNG"):
        load_session(good)
    damaged = []
    sf = load_session(good, damaged)
    assert [d[0] for d in damaged] == [sketch] and "not a PNG" in damaged[0][2]
    assert sf.files[sketch] == b"garbage" and other in sf.files
    (good / other).unlink()
    with pytest.raises(SessionFileError, match="is missing"):  # (a missing one is not opened around)
        load_session(good, [])


def test_an_autosave_folder_that_holds_the_users_own_folders_leaves_them_alone(tmp_path):
    """``$GA_SKETCHING_AUTOSAVE_DIR`` set to a folder of the user's (Documents, say): every start's clean-up removed
    each of its sub-folders that held no autosave, or more than five that held a saved session, and Recover listed
    (then removed with the restored work) a folder of saved sessions. Only the app's own slots are touched."""
    root = tmp_path / "Documents"
    (root / "Photos").mkdir(parents=True)
    (root / "Photos" / "cat.jpg").write_bytes(b"jpeg")
    for i in range(7):
        (root / f"chairs{i}").mkdir()
        _recorder(1).save(root / f"chairs{i}" / "mine")  # a folder of saved sessions
    old = AutosaveStore(root)
    old.save(_recorder(1))  # a real autosave of a closed run
    me = AutosaveStore(root, keep=1)
    me.acquire()
    assert [c.slot for c in me.recoverable()] == [old.slot] and me.slot_of(root / "chairs0" / "mine") is None
    me.prune()
    assert (root / "Photos" / "cat.jpg").exists() and all((root / f"chairs{i}" / "mine").is_dir() for i in range(7))
    assert old.slot.is_dir() and me.slot_of(old.slot / "x") == old.slot


def test_an_autosave_whose_slot_was_removed_while_running_puts_its_lock_back(tmp_path):
    """The autosave folder cleared by hand while the app ran: the next autosave wrote the slot again without its
    lock, so another instance listed this running one's autosave as a closed run's (Recover restored it, then
    removed it). The lock comes back with it."""
    root = tmp_path / "auto"
    me = AutosaveStore(root)
    me.acquire()
    me.save(_recorder(1))
    shutil.rmtree(root)
    me.save(_recorder(1))
    assert (me.slot / "lock.json").exists()
    other = AutosaveStore(root)
    other.acquire()
    assert other.recoverable() == [] and other.running(me.slot)
    me.release()
    assert [c.slot for c in other.recoverable()] == [me.slot]
