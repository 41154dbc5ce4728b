import json
import os
import zlib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from model.cameras import training_views
from model.data import build, store
from model.lines import sketch_of
from model.render import Renderer


def test_store_round_trip(tmp_path):
    mesh = trimesh.creation.box(extents=(0.5, 0.4, 0.3))
    pts, occ, sk, dp, nm = build.process_mesh(mesh, seed=3)
    assert sk.shape == (120, 256, 256) and dp.shape == (120, 256, 256) and nm.shape == (120, 256, 256, 3)
    assert pts.shape == (build.N_QUERY_POINTS, 3)
    # half the points are near the surface, so about a quarter to a half of them are inside
    assert 0.2 < occ.mean() < 0.6
    store.write_shape(tmp_path, "box", mesh, pts, occ, sk, dp, nm, {"subtype": "box"})
    assert store.is_complete(tmp_path, "box")
    p2, o2 = store.load_samples(tmp_path, "box")
    np.testing.assert_array_equal(p2, pts)
    np.testing.assert_array_equal(o2, occ)
    v = store.Views(tmp_path, "box")
    i = 37
    np.testing.assert_array_equal(v.sketch(i), sk[i])
    np.testing.assert_allclose(v.depth(i), dp[i], atol=1 / 65535)
    np.testing.assert_allclose(v.normal(i), nm[i], atol=1 / 127)
    # the stored view i is the render of training view i
    m = Renderer(mesh).render(training_views()[i])
    np.testing.assert_array_equal(sketch_of(m), v.sketch(i))
    assert np.allclose(store.load_mesh(tmp_path, "box").volume, mesh.volume)


def test_split_is_deterministic_and_balanced():
    ids = [f"chair_s0_{i:05d}" for i in range(2000)]
    s = [build.split_of(i) for i in ids]
    assert s == [build.split_of(i) for i in ids]
    frac = {k: s.count(k) / len(s) for k in store.SPLITS}
    assert 0.75 < frac["train"] < 0.85 and 0.07 < frac["test"] < 0.13


@pytest.mark.parametrize("category", ["chair", "airplane", "animal"])
def test_build_is_resumable_and_deterministic(tmp_path, category):
    out = tmp_path / "d"
    s = build.build(category, 2, out, seed=5, workers=1, split="train")
    assert s["made"] == 2 and s["failed"] == 0 and s["shapes_per_minute"] > 0
    ids = store.read_split(out, "train")
    assert len(ids) == 2
    first = store.load_samples(out, ids[0])
    # an interrupted build: drop the completion marker of one shape and run again
    (store.shape_dir(out, ids[0]) / "info.json").unlink()
    s2 = build.build(category, 2, out, seed=5, workers=1, split="train")
    assert s2["made"] == 1 and s2["skipped"] == 1
    again = store.load_samples(out, ids[0])
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])
    meta = json.loads((out / "meta.json").read_text())
    assert meta["category"] == category and meta["format"] == store.FORMAT_VERSION
    with pytest.raises(ValueError, match="holds a"):
        build.build("chair" if category == "airplane" else "airplane", 1, out, workers=1)


def test_import_reports_bad_files_and_processes_the_rest(tmp_path):
    meshes = tmp_path / "in"
    meshes.mkdir()
    trimesh.creation.icosphere(3, 1.0).export(meshes / "ball.obj")
    (meshes / "broken.obj").write_text("v 1 2\nf 1 2 3 4 5\nthis is not a mesh\n")
    (meshes / "notes.txt").write_text("hello")
    s = build.import_meshes("chair", meshes, tmp_path / "out", workers=1)
    assert s["made"] == 1
    assert set(s["failures"]) == {"chair_broken", "notes.txt"}
    assert "unsupported" in s["failures"]["notes.txt"]
    assert store.read_split(tmp_path / "out", "test") == ["chair_ball"]
    with pytest.raises(ValueError, match="no mesh files"):
        build.import_jobs("chair", _empty(tmp_path))


def test_a_shape_listed_in_two_splits_is_resampled_and_counted_once_with_a_warning(tmp_path, capsys):
    """A hand-edited split file that lists a shape in train and test (and twice in train): resample makes
    it once, a second run skips it once (was 'made 1, skipped 2', then 'skipped 3'), the split files keep
    what they said, and the command warns that the test figures would come from a trained-on shape."""
    from model.cli import main

    src, out = tmp_path / "src", tmp_path / "out"
    m = trimesh.creation.icosphere(3, 0.3)
    pts, occ, sk, dp, nm = build.process_mesh(m, seed=4)
    store.write_shape(src, "a", m, pts, occ, sk[:2], dp[:2], nm[:2], {"seed": 4})
    store.write_json(src / "meta.json", {"category": "chair", "source": "procedural"})
    (src / "train.txt").write_text("a\na\n")
    (src / "test.txt").write_text("a\n")
    assert store.read_split(src, "train") == ["a"]
    argv = ["data", "resample", "--data", str(src), "--out", str(out), "--tight-frac", "0.5"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "made 1 shapes, skipped 0 already complete" in cap.out, cap.out
    assert "warning: --data" in cap.err and "1 shape is in more than one split: a (train.txt and test.txt)" in cap.err
    assert main(argv) == 0
    assert "made 0 shapes, skipped 1 already complete" in capsys.readouterr().out
    assert store.read_split(out, "train") == ["a"] and store.read_split(out, "test") == ["a"]


def test_split_overlap_names_five_shapes_and_counts_the_rest(tmp_path):
    assert store.split_overlap(tmp_path) is None  # no split files: nothing to say
    store.write_splits(tmp_path, {"train": [f"s{i}" for i in range(8)], "val": ["s7"], "test": [f"s{i}" for i in range(1, 8)]})
    note = store.split_overlap(tmp_path)
    assert "7 shapes are in more than one split" in note and "s1 (train.txt and test.txt)" in note
    assert "s7 (train.txt and val.txt and test.txt)" not in note and "and 2 more" in note  # s1..s5 named, s6 and s7 counted
    store.write_splits(tmp_path, {"train": ["a", "b"], "test": ["c"]})
    assert store.split_overlap(tmp_path) is None


def test_a_split_file_that_is_not_text_is_named(tmp_path, capsys):
    from cli_support import cli

    store.write_json(tmp_path / "meta.json", {"category": "chair"})
    (tmp_path / "test.txt").write_bytes(b"\xff\xfe\x00binary")
    assert cli(["eval", "--category", "chair", "--data", tmp_path, "--json", tmp_path / "e.json"]) == 2
    err = capsys.readouterr().err  # was a bare "'utf-8' codec can't decode byte 0xff ..."
    assert err.startswith("error: --data ") and f"{tmp_path / 'test.txt'} is not a split file (not text" in err, err
    assert not (tmp_path / "e.json").exists()


def _empty(tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    return d


def test_resample_relinks_views_redraws_samples_and_resumes(tmp_path, capsys):
    from model.cli import main
    from model.data.occupancy import NEAR_SIGMA

    src, out = tmp_path / "src", tmp_path / "out"
    meshes = {"a": trimesh.creation.box(extents=(0.6, 0.02, 0.3)), "b": trimesh.creation.icosphere(3, 0.3)}
    for i, (sid, m) in enumerate(meshes.items()):
        pts, occ, sk, dp, nm = build.process_mesh(m, seed=10 + i)
        store.write_shape(src, sid, m, pts, occ, sk[:2], dp[:2], nm[:2], {"seed": 10 + i, "subtype": "t"})
    store.write_splits(src, {"train": ["a"], "test": ["b"]})
    store.write_json(src / "meta.json", {"category": "airplane", "source": "procedural"})

    # tight_frac 0 draws the build's own points again (same seed), up to the PLY round trip
    s = build.resample(src, tmp_path / "same", 0.0)
    assert s["made"] == 2 and s["failed"] == 0
    for sid in meshes:
        (p0, o0), (p1, o1) = store.load_samples(src, sid), store.load_samples(tmp_path / "same", sid)
        assert np.abs(p0 - p1).max() < 1e-6 and (o0 == o1).mean() > 0.999

    assert main(["data", "resample", "--data", str(src), "--out", str(out), "--tight-frac", "1.0"]) == 0
    assert "made 2 shapes" in capsys.readouterr().out
    meta = store.read_json(out / "meta.json")
    assert meta["sampling"] == {"tight_frac": 1.0, "tight_sigma": 0.004} and meta["category"] == "airplane"
    assert store.read_split(out, "train") == ["a"] and store.read_split(out, "test") == ["b"]
    assert (out / "shapes/a/views.npz").read_bytes() == (src / "shapes/a/views.npz").read_bytes()
    assert store.read_json(out / "shapes/a/info.json")["subtype"] == "t"
    (p0, o0), (p1, o1) = store.load_samples(src, "a"), store.load_samples(out, "a")
    half = len(p0) // 2
    def off(p):   # distance from the slab's faces y = +-0.01 (most of its area)
        return np.median(np.abs(np.abs(p[:half, 1]) - 0.01))
    assert off(p1) < 0.5 * off(p0)
    assert o1.mean() > 1.3 * o0.mean() and o1.mean() > 0.1                            # more inside labels
    assert NEAR_SIGMA > 0.004

    # resumable, and refuses to mix samplings in one folder or write over its source
    assert build.resample(src, out, 1.0)["skipped"] == 2
    with pytest.raises(SystemExit, match="resampled from"):
        main(["data", "resample", "--data", str(src), "--out", str(out), "--tight-frac", "0.5"])
    with pytest.raises(SystemExit, match="must differ"):
        main(["data", "resample", "--data", str(src), "--out", str(src), "--tight-frac", "0.5"])
    with pytest.raises(SystemExit, match="not a dataset"):
        main(["data", "resample", "--data", str(tmp_path / "none"), "--out", str(out), "--tight-frac", "0.5"])


def test_import_gives_two_files_of_one_name_one_shape_and_names_the_other(tmp_path):
    """ball.obj and ball.stl (or "a b.obj" and "a_b.obj") make the same shape id: they were two jobs
    writing one shape folder (counted as made twice; with two workers one shape's files could mix)."""
    meshes = tmp_path / "in"
    meshes.mkdir()
    ball = trimesh.creation.icosphere(2, 0.3)
    for name in ("ball.obj", "ball.stl", "a b.obj", "a_b.obj"):
        ball.export(meshes / name)
    jobs, rejected = build.import_jobs("chair", meshes)
    assert sorted(j.shape_id for j in jobs) == ["chair_a_b", "chair_ball"]
    assert set(rejected) == {"a_b.obj", "ball.stl"}
    assert "a b.obj" in rejected["a_b.obj"] and "ball.obj" in rejected["ball.stl"]


def test_an_interrupted_parallel_build_stops_its_workers(tmp_path, monkeypatch):
    """Ctrl-C during a build with workers: the pool is terminated, not closed and joined (which waited
    for every queued shape to be made before the command could stop)."""
    calls = []

    class FakePool:
        def __init__(self, *a, **kw):
            pass

        def imap_unordered(self, fn, jobs):
            raise KeyboardInterrupt
            yield

        def close(self):
            calls.append("close")

        def terminate(self):
            calls.append("terminate")

        def join(self):
            calls.append("join")

    class FakeContext:
        Pool = FakePool

    monkeypatch.setattr(build.mp, "get_context", lambda method: FakeContext())
    with pytest.raises(KeyboardInterrupt):
        build.build("chair", 3, tmp_path / "d", workers=2)
    assert "terminate" in calls and calls[-1] == "join"


def test_a_file_name_too_long_for_a_folder_gets_a_shorter_shape_id(tmp_path):
    """A 251-character file name made a 257-character shape id: its folder could not be made, and
    the run stopped at the end with 'File name too long', without a summary or split files."""
    meshes = tmp_path / "in"
    meshes.mkdir()
    ball = trimesh.creation.icosphere(1, 0.3)
    for name in ("L" * 251 + ".obj", "L" * 250 + "M.obj", "ball.obj"):
        ball.export(meshes / name)
    jobs, rejected = build.import_jobs("chair", meshes)
    assert not rejected and len({j.shape_id for j in jobs}) == 3
    assert "chair_ball" in {j.shape_id for j in jobs}
    for j in jobs:
        assert len(j.shape_id) <= 255
        store.shape_dir(tmp_path / "out", j.shape_id).mkdir(parents=True)  # the folder can be made
        assert not store.is_complete(tmp_path / "out", j.shape_id)


def test_materials_textures_and_hidden_files_beside_the_meshes_are_not_failures(tmp_path):
    """An OBJ download comes with its .mtl and textures, a folder copied from a Mac with .DS_Store
    and ._ball.obj (AppleDouble, not a mesh): each was a FAILED line and counted as failed."""
    meshes = tmp_path / "in"
    meshes.mkdir()
    trimesh.creation.icosphere(1, 0.3).export(meshes / "ball.obj")
    (meshes / "ball.mtl").write_text("newmtl wood\nmap_Kd wood.png\n")
    for name in ("wood.png", "wood_normal.JPG", ".DS_Store", "._ball.obj"):
        (meshes / name).write_bytes(b"\0\x05\x16\x07")
    (meshes / "notes.txt").write_text("hello")
    jobs, rejected = build.import_jobs("chair", meshes)
    assert [j.shape_id for j in jobs] == ["chair_ball"]
    assert set(rejected) == {"notes.txt"}  # what is neither a mesh nor a mesh's companion still is named


def test_meshes_in_subfolders_are_imported_but_not_the_output_dataset(tmp_path):
    """A download sorted into folders (ModelNet's chair/train/, chair/test/): the meshes in subfolders
    were passed over without a word ('holds no mesh files' when all were). The output dataset inside
    the mesh folder is not read back as meshes."""
    meshes = tmp_path / "in"
    (meshes / "train" / "deep").mkdir(parents=True)
    (meshes / ".git").mkdir()
    ball = trimesh.creation.icosphere(1, 0.3)
    ball.export(meshes / "top.obj")
    ball.export(meshes / "train" / "a.off")
    ball.export(meshes / "train" / "deep" / "b.obj")
    ball.export(meshes / ".git" / "hidden.obj")
    (meshes / "train" / "readme.txt").write_text("hello")
    out = meshes / "dataset"
    (out / "shapes" / "chair_x").mkdir(parents=True)
    ball.export(out / "shapes" / "chair_x" / "mesh.ply")
    jobs, rejected = build.import_jobs("chair", meshes, exclude=out)
    assert sorted(j.shape_id for j in jobs) == ["chair_top", "chair_train_a", "chair_train_deep_b"]
    assert set(rejected) == {"train/readme.txt"}  # named by its path in the mesh folder
    only_nested = tmp_path / "nested"
    (only_nested / "sub").mkdir(parents=True)
    ball.export(only_nested / "sub" / "c.stl")
    assert [j.shape_id for j in build.import_jobs("chair", only_nested)[0]] == ["chair_sub_c"]


def test_a_single_mesh_file_as_the_mesh_folder_is_named_a_file_not_missing(tmp_path):
    """``data import --meshes chair.obj`` (one file, not a folder) said 'mesh folder chair.obj does not
    exist' of a file that is there."""
    one = tmp_path / "chair.obj"
    trimesh.creation.box().export(one)
    from model.data.store import missing_folder

    with pytest.raises(NotADirectoryError) as e:
        build.import_jobs("chair", one)
    # store.missing_folder's words, as export / Save session / reconstruct -o say them, and the hint
    assert str(e.value) == (f"cannot read the meshes: {missing_folder(one)}; data import reads a folder of "
                            "mesh files (put the file in a folder of its own)")
    assert f"{one} is a file, not a folder" in str(e.value)
    with pytest.raises(FileNotFoundError) as e:
        build.import_jobs("chair", tmp_path / "nowhere")
    assert str(e.value) == f"cannot read the meshes: {missing_folder(tmp_path / 'nowhere')}"
    assert f"the folder {tmp_path / 'nowhere'} does not exist" in str(e.value)


def test_file_names_that_are_not_utf8_are_named_printably_in_the_failures(tmp_path):
    """A Latin-1 name (st\\xfchl) in a failure: printing the summary to a strict UTF-8 terminal or
    file stopped the command with a UnicodeEncodeError after the work."""
    meshes = tmp_path / "in"
    meshes.mkdir()
    try:
        for raw, text in ((b"st\xfchl.txt", "hello"), (b"b\xe4d.obj", "not a mesh")):
            Path(os.fsdecode(os.fsencode(str(meshes)) + b"/" + raw)).write_text(text)
    except (OSError, UnicodeError):  # pragma: no cover - a file system that stores only UTF-8 names
        pytest.skip("this file system does not take a non-UTF-8 name")
    s = build.import_meshes("chair", meshes, tmp_path / "out", workers=1)
    assert s["made"] == 0 and s["failed"] == 2
    for sid, why in s["failures"].items():
        f"FAILED {sid}: {why}".encode("utf-8")  # printable: no lone surrogates
    assert "st\\xfchl.txt" in s["failures"]
    assert "b\\xe4d.obj" in s["failures"]["chair_b_d_%08x" % zlib.crc32(b"b\xe4d")]  # not UTF-8: with a hash


def test_import_fails_a_mesh_with_far_outliers_with_the_reason_unless_told_to_keep_them(tmp_path, capsys):
    """A ball plus one stray triangle far away was imported as a speck in an empty unit cube (its
    watertight grid 20 times too coarse), without a word; its failure is retried by the next run once the
    file is mended, as a warned-about shape would not be (complete shapes are skipped)."""
    from model.cli import main

    meshes, out = tmp_path / "in", tmp_path / "out"
    meshes.mkdir()
    ball = trimesh.creation.icosphere(3, 0.5)
    stray = trimesh.Trimesh([[20.0, 25.0, 10.0], [20.05, 25.0, 10.0], [20.0, 25.05, 10.0]], [[0, 1, 2]])
    trimesh.util.concatenate([ball, stray]).export(meshes / "ball.obj")
    argv = ["data", "import", "--category", "chair", "--meshes", str(meshes), "--out", str(out), "--workers", "0"]
    assert main(argv) == 1
    printed = capsys.readouterr().out
    assert "FAILED chair_ball: MeshImportError: ball.obj: 3 vertices lie far outside the rest of the mesh" in printed
    assert "--keep-outliers" in printed and "made 0 shapes" in printed
    assert not store.is_complete(out, "chair_ball") and "chair_ball" in json.loads((out / "failures.json").read_text())
    assert main(argv + ["--keep-outliers"]) == 0
    assert "made 1 shapes" in capsys.readouterr().out
    info = json.loads((store.shape_dir(out, "chair_ball") / "info.json").read_text())
    assert len(info["warnings"]) == 1 and info["warnings"][0].startswith("ball.obj: 3 vertices lie far outside")
    assert json.loads((out / "failures.json").read_text()) == {}
    # --drop-outliers: the ball without the stray (at its own size), said in info.json
    dropped = tmp_path / "dropped"
    assert main(argv[:-4] + ["--out", str(dropped), "--workers", "0", "--drop-outliers"]) == 0
    info = json.loads((store.shape_dir(dropped, "chair_ball") / "info.json").read_text())
    assert len(info["warnings"]) == 1 and "left out" in info["warnings"][0] and info["faces_in"] == len(ball.faces)
    with pytest.raises(SystemExit):
        main(argv + ["--keep-outliers", "--drop-outliers"])


def test_names_that_are_not_ascii_get_distinct_stable_shape_ids(tmp_path):
    """стул.obj and стол.obj (chair, table) both became chair_____ (every letter a _): the second was
    rejected as the same shape id, though they are two meshes. Accents are dropped (stühl -> stuhl);
    other letters keep a hash of the name; ASCII names keep their ids."""
    meshes = tmp_path / "in"
    (meshes / "дом").mkdir(parents=True)
    ball = trimesh.creation.icosphere(1, 0.3)
    names = ("стул.obj", "стол.obj", "кресло.obj", "дом/стул.obj", "stühl.obj", "ﬁne.obj", "a b.obj", "ball.obj")
    for name in names:
        ball.export(meshes / name)
    jobs, rejected = build.import_jobs("chair", meshes)
    ids = {Path(j.source).relative_to(meshes).as_posix(): j.shape_id for j in jobs}
    assert not rejected and set(ids) == set(names) and len(set(ids.values())) == len(names)
    assert ids["стул.obj"] == "chair_" + "____" + "_33a0b0eb"  # the same on every run and machine: a CRC-32
    assert ids["стол.obj"] == "chair_" + "____" + "_%08x" % zlib.crc32("стол".encode())
    assert ids["дом/стул.obj"] == "chair_" + "___" + "_" + "____" + "_%08x" % zlib.crc32("дом/стул".encode())
    assert ids["stühl.obj"] == "chair_stuhl" and ids["ﬁne.obj"] == "chair_fine"
    assert ids["a b.obj"] == "chair_a_b" and ids["ball.obj"] == "chair_ball"
    assert build.id_text("st\u00fchl") == build.id_text("stu\u0308hl") == "stuhl"  # NFC or macOS's NFD
    assert build.import_jobs("chair", meshes)[0] == jobs


def test_rerunning_an_import_with_another_up_axis_is_refused_before_anything_is_written(tmp_path, capsys):
    """An import rerun into its dataset with --up z instead of y rewrote meta.json's "up" for the shapes
    imported Y up (and would have put Z-up shapes beside them)."""
    from model.cli import main

    meshes, out = tmp_path / "in", tmp_path / "out"
    meshes.mkdir()
    trimesh.creation.icosphere(1, 0.3).export(meshes / "ball.obj")
    argv = ["data", "import", "--category", "chair", "--meshes", str(meshes), "--out", str(out), "--workers", "0"]
    assert main(argv) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert main(argv + ["--up", "z"]) == 2
    err = capsys.readouterr().err
    assert f"error: {out} holds meshes imported with --up y, not --up z: rerun with --up y" in err, err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # nothing written
    assert json.loads((out / "meta.json").read_text())["up"] == "y"
    assert main(argv + ["--up", "y"]) == 0  # the same axis (the default) goes on
    assert "made 0 shapes, skipped 1" in capsys.readouterr().out
