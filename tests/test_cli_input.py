"""Bad input to the headless commands, beyond tests/test_bad_input.py: options out of range are refused
by the parser (before any work or any folder is made), an output under a file or a file where an output
folder should be is a clear one-line error before the work, and malformed option values and dataset files
are named. No traceback, nothing written."""

import json
import os

import pytest
from cli_support import cli as _cli
from cli_support import usage_error as _usage_error


def _error(argv, capsys) -> str:
    """A command's own refusal: exit status 2 and one ``error: ...`` line, no traceback."""
    assert _cli(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.fixture
def tiny_data(tmp_path_factory):
    """A chair dataset folder as far as the commands check it before their work (its meta.json)."""
    root = tmp_path_factory.mktemp("meta_only")
    (root / "meta.json").write_text(json.dumps({"category": "chair", "format": 1}))
    return root


@pytest.fixture
def a_file(tmp_path):
    """A plain file, under which no output can be written."""
    p = tmp_path / "plain.txt"
    p.write_text("keep me\n")
    return p


# ----------------------------------------------------------------------------------------------
# option values
# ----------------------------------------------------------------------------------------------


def test_data_compare_views_that_are_not_az_el_are_refused_by_the_parser(capsys, tmp_path):
    base = ["data", "compare", "--category", "chair", "--imported", tmp_path, "--count", "1",
            "--out", tmp_path / "c.png", "--views"]
    for bad in ("30", "30,15,5", "abc", "30,100"):  # was a TypeError traceback / a float() message
        err = _usage_error(base + [bad], capsys)
        assert "argument --views" in err and "AZ,EL" in err and "Traceback" not in err, err
    assert not (tmp_path / "c.png").exists()


@pytest.mark.parametrize("option, value, message", [
    ("--steps", "abc", "argument --steps"),          # was "invalid literal for int() with base 10"
    ("--steps", "-3", "argument --steps"),           # was a run "done" with no training
    ("--steps", "0", "argument --steps"),
    ("--net", "{bad", "argument --net: not valid JSON"),  # was a bare JSON message
    ("--net", "[1]", "argument --net: must be a JSON object"),  # was an AttributeError traceback
    ("--batch", "0", "argument --batch"),            # was a torch message after config.json was written
    ("--points", "-5", "argument --points"),         # was accepted
    ("--lr", "-1", "argument --lr"),
    ("--lr-min", "-1", "argument --lr-min"),
    ("--stroke-aug", "2", "argument --stroke-aug"),  # a probability
    ("--pos-weight", "-1", "argument --pos-weight"),
    ("--workers", "-1", "argument --workers"),
    ("--threads", "-1", "argument --threads"),
    ("--bn-calibration", "-1", "argument --bn-calibration"),
    ("--ckpt-every", "-1", "argument --ckpt-every"),
])
def test_train_options_out_of_range_are_refused_before_the_run_folder_is_made(option, value, message, capsys,
                                                                              tmp_path):
    out = tmp_path / "run"
    err = _usage_error(["train", "--category", "chair", "--data", tmp_path, "--out", out, "--stages", "s2d",
                        "--steps", "1", option, value], capsys)
    assert message in err and "Traceback" not in err, err
    assert not out.exists()


def test_data_options_out_of_range_are_refused(capsys, tmp_path, tiny_data):
    out = tmp_path / "resampled"
    for opts in (["--tight-frac", "2"], ["--tight-frac", "-1"], ["--tight-frac", "0.5", "--tight-sigma", "-1"],
                 ["--tight-frac", "nan"]):
        err = _usage_error(["data", "resample", "--data", tiny_data, "--out", out] + opts, capsys)
        assert "argument --tight-" in err, err
    assert not out.exists()  # was a dataset folder with no shapes, its meta.json blocking a correct rerun
    for cmd in (["build", "--count", "1"], ["import", "--meshes", tmp_path]):
        err = _usage_error(["data"] + cmd + ["--category", "chair", "--out", out, "--workers", "-1"], capsys)
        assert "argument --workers" in err
    err = _usage_error(["eval-completion", "--category", "chair", "--data", tiny_data, "--weights", tmp_path / "w.pt",
                        "--json", tmp_path / "e.json", "--noise", "-1"], capsys)
    assert "argument --noise" in err


def test_negative_seeds_are_refused_by_the_parser(capsys, tmp_path, tiny_data):
    """``data build --seed -1`` made every chair fail ('expected non-negative integer', one failure line a shape)
    after starting the build; every command's --seed is a whole number of at least 0."""
    out = tmp_path / "d"
    for argv in (["data", "build", "--category", "chair", "--count", "1", "--out", out],
                 ["eval", "--category", "chair", "--data", tiny_data, "--variant", "visual-hull", "--json",
                  tmp_path / "e.json"],
                 ["train", "--category", "chair", "--data", tiny_data, "--out", out, "--stages", "s2d"]):
        err = _usage_error(argv + ["--seed", "-1"], capsys)
        assert "argument --seed" in err and "at least 0" in err, err
    assert not out.exists()


def test_replay_needs_points_to_measure_the_iou(capsys, tmp_path):
    for bad in ("0", "-1"):  # 0 printed "IoU 1.0000 (all match)" without measuring; -1 a numpy message
        err = _usage_error(["session", "replay", tmp_path, "--out", tmp_path / "r", "--points", bad], capsys)
        assert "argument --points" in err and "at least 1" in err
    assert not (tmp_path / "r").exists()


def test_storyboard_size_is_refused_by_the_parser_before_the_session_is_read(capsys, tmp_path):
    """``session storyboard --size 0`` read the whole session first and only then said the size was wrong
    (or, for a session that is not there, only that); the parser refuses it in one line, naming the range."""
    (tmp_path / "junk.zip").write_text("not a session")
    for bad in ("0", "63", "-5", "1025", "big", "12.5"):
        for sess in (tmp_path / "nowhere", tmp_path / "junk.zip"):
            err = _usage_error(["session", "storyboard", sess, "--out", tmp_path / "b.png", "--size", bad], capsys)
            line = err.strip().splitlines()[-1]
            assert "argument --size" in line and f"whole number from 64 to 1024 pixels, not '{bad}'" in line, err
            assert "session" not in line.split("argument --size", 1)[1], err  # nothing was read
    assert not (tmp_path / "b.png").exists()


# ----------------------------------------------------------------------------------------------
# dataset folders
# ----------------------------------------------------------------------------------------------


def test_a_dataset_whose_meta_json_is_broken_is_named(capsys, tmp_path, tiny_data):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "meta.json").write_text("{x\n")
    for argv in (["eval", "--category", "chair", "--data", bad, "--json", tmp_path / "e.json"],
                 ["figure", "--category", "chair", "--data", bad, "--out", tmp_path / "f.png"],
                 ["train", "--category", "chair", "--data", tiny_data, bad, "--out", tmp_path / "run"]):
        err = _error(argv, capsys)  # was "error: Expecting property name ..." with no file named
        assert f"{bad / 'meta.json'}" in err and "not valid JSON" in err, err
    err = _error(["eval", "--category", "chair", "--data", tmp_path / "nowhere", "--json", tmp_path / "e.json"], capsys)
    assert "--data" in err and "not a dataset" in err and "nowhere" in err
    assert sorted(os.listdir(tmp_path)) == ["bad"]


def test_train_refuses_a_dataset_of_another_category(capsys, tmp_path, tiny_data):
    out = tmp_path / "run"
    err = _error(["train", "--category", "airplane", "--data", tiny_data, "--out", out, "--stages", "s2d",
                  "--steps", "1"], capsys)  # was trained as airplane weights on chairs
    assert "holds 'chair' shapes, not 'airplane'" in err and str(tiny_data) in err
    assert not out.exists()


# ----------------------------------------------------------------------------------------------
# outputs that cannot be written
# ----------------------------------------------------------------------------------------------


def _eval_json(path):
    per = {str(i): {"1": {"iou": 0.5, "cd": 1e-3, "nc": 0.8}} for i in range(2)}
    path.write_text(json.dumps({"category": "chair", "variant": "ours", "n_shapes": 2, "seconds": 1.0,
                                "views": {"1": {"iou": 0.5, "cd": 1e-3, "nc": 0.8}}, "per_shape": per}))
    return path


def test_json_outputs_under_a_file_are_refused_before_the_work(capsys, tmp_path, tiny_data, a_file, monkeypatch):
    import model.evaluate as evaluate

    def no_work(*a, **kw):
        raise AssertionError("the evaluation ran before its output was checked")

    monkeypatch.setattr(evaluate, "evaluate", no_work)
    monkeypatch.setattr(evaluate, "evaluate_completion", no_work)
    out = a_file / "e.json"
    for argv in (["eval", "--category", "chair", "--data", tiny_data, "--json", out],
                 ["eval-completion", "--category", "chair", "--data", tiny_data, "--weights", a_file, "--json", out],
                 ["eval-merge", "--json", out, _eval_json(tmp_path / "a.json")]):
        err = _error(argv, capsys)  # was "[Errno 17] File exists: '.../plain.txt'", after the work
        assert "cannot write" in err and f"{out}: {a_file} is a file, not a folder" in err, err
    assert a_file.read_text() == "keep me\n"


def test_eval_and_figure_outputs_that_would_replace_their_dataset_or_weights_are_refused(capsys, tmp_path,
                                                                                          tiny_data, monkeypatch):
    """``eval --json DATA/meta.json`` ran the whole evaluation and wrote its result over the dataset's
    meta.json (the dataset no longer opened); ``--json WEIGHTS`` replaced the weights file."""
    import model.evaluate as evaluate
    import model.sheets as sheets

    def no_work(*a, **kw):
        raise AssertionError("the work ran before its output was checked")

    for mod, name in ((evaluate, "evaluate"), (evaluate, "evaluate_completion"), (sheets, "qualitative_sheet")):
        monkeypatch.setattr(mod, name, no_work)
    meta = tiny_data / "meta.json"
    before = meta.read_text()
    wts = tmp_path / "w.pt"
    wts.write_bytes(b"weights")
    (tiny_data / "sheet.png").write_bytes(b"png")
    for argv, out in (
            (["eval", "--category", "chair", "--data", tiny_data, "--json", meta], meta),
            (["eval", "--category", "chair", "--data", tiny_data, "--weights", wts, "--json", wts], wts),
            (["eval-completion", "--category", "chair", "--data", tiny_data, "--weights", wts, "--json", meta], meta),
            (["figure", "--category", "chair", "--data", tiny_data, "--out", tiny_data / "sheet.png"],
             tiny_data / "sheet.png")):
        err = _error(argv, capsys)
        assert "will not write" in err and f"{out}" in err and "replace" in err, err
    assert meta.read_text() == before and wts.read_bytes() == b"weights"
    assert (tiny_data / "sheet.png").read_bytes() == b"png"


def test_image_outputs_under_a_file_are_refused_before_the_work(capsys, tmp_path, tiny_data, a_file, monkeypatch):
    import model.sheets as sheets

    def no_work(*a, **kw):
        raise AssertionError("the sheet was made before its output was checked")

    for name in ("qualitative_sheet", "contact_sheet", "compare_sheet"):
        monkeypatch.setattr(sheets, name, no_work)
    out = a_file / "s.png"
    for argv in (["data", "sheet", "--category", "chair", "--count", "1", "--out", out],
                 ["figure", "--category", "chair", "--data", tiny_data, "--out", out],
                 ["data", "compare", "--category", "chair", "--imported", tiny_data, "--count", "1", "--out", out]):
        err = _error(argv, capsys)
        assert "cannot write the image" in err and f"{out}: {a_file} is a file, not a folder" in err, err
    assert a_file.read_text() == "keep me\n"


@pytest.mark.parametrize("cmd", [
    ["shadows", "--category", "chair", "--count", "1"],
    ["data", "build", "--category", "chair", "--count", "1", "--workers", "0"],
    ["data", "import", "--category", "chair", "--meshes", "MESHES"],
    ["data", "resample", "--data", "DATA", "--tight-frac", "0.5"],
    ["train", "--category", "chair", "--data", "DATA", "--stages", "s2d", "--steps", "1"],
    ["study", "report", "STUDY"],
])
def test_output_folders_that_are_files_are_refused_before_the_work(cmd, capsys, tmp_path, tiny_data, a_file,
                                                                   monkeypatch):
    import model.sheets as sheets

    monkeypatch.setattr(sheets, "make_shadows", lambda *a, **kw: pytest.fail("rendered before checking --out"))
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    study = tmp_path / "study" / "P1"
    study.mkdir(parents=True)
    subs = {"MESHES": tmp_path / "meshes", "DATA": tiny_data, "STUDY": tmp_path / "study"}
    argv = [subs.get(c, c) for c in cmd]
    for out in (a_file, a_file / "sub"):  # was "[Errno 17] File exists" / "[Errno 20] Not a directory"
        err = _error(argv + ["--out", out], capsys)
        assert f"{a_file} is a file, not a folder" in err, err
    assert a_file.read_text() == "keep me\n"


def test_replay_and_storyboard_outputs_under_a_file_are_refused(capsys, tmp_path, a_file, demo, demo_bundle):
    from model.cameras import View
    from model.recording import Recorder, engine_settings, weights_identity
    from model.session import Session

    s = Session("chair", model=demo.model, resolution=32, history=4)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    rec.generate(s, demo.sketches[0], View(30.0, 15.0))
    sess = rec.save(tmp_path / "sess")
    for out in (a_file, a_file / "replay"):  # was "[Errno 20] Not a directory: '.../steps'"
        err = _error(["session", "replay", sess, "--weights", demo_bundle, "--out", out], capsys)
        assert f"{a_file} is a file, not a folder" in err, err
    err = _error(["session", "storyboard", sess, "--out", a_file / "b.png"], capsys)
    assert f"{a_file} is a file, not a folder" in err, err
    assert a_file.read_text() == "keep me\n"


def test_export_weights_names_a_bad_description_and_an_output_under_a_file(capsys, tmp_path, a_file):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text("{}")
    (run / "model.pt").write_bytes(b"checkpoint")
    (tmp_path / "d.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (tmp_path / "folder").mkdir()
    base = ["export-weights", "--run", run, "--out", tmp_path / "w.pt", "--description"]
    for desc, why in (("d.png", "is not valid JSON (not text)"),  # was "'utf-8' codec can't decode byte 0x89 ..."
                      ("missing.json", "no such file"), ("folder", "it is a folder")):
        err = _error(base + [tmp_path / desc], capsys)
        assert f"--description {tmp_path / desc}" in err and why in err, err
    err = _error(["export-weights", "--run", run, "--out", a_file / "w.pt"], capsys)  # was "File exists"
    assert f"{a_file / 'w.pt'}: {a_file} is a file, not a folder" in err, err
    assert not (tmp_path / "w.pt").exists() and (run / "model.pt").read_bytes() == b"checkpoint"


def test_eval_and_figure_give_reconstructs_notice_for_another_categorys_weights(capsys, tmp_path, tiny_data,
                                                                               demo_bundle, monkeypatch):
    import model.evaluate as evaluate
    import model.sheets as sheets
    from model import weights

    def stop(*a, **kw):
        raise ValueError("stopped after the checks")

    for mod, name in ((evaluate, "evaluate"), (evaluate, "evaluate_completion"), (sheets, "qualitative_sheet")):
        monkeypatch.setattr(mod, name, stop)
    tiny = weights.load_bundle(demo_bundle)
    planes = tmp_path / "planes.pt"
    weights.save_bundle(planes, tiny["state_dict"], tiny["net_config"], {"category": "airplane"})
    for argv in (["eval", "--category", "chair", "--data", tiny_data, "--json", tmp_path / "e.json"],
                 ["eval-completion", "--category", "chair", "--data", tiny_data, "--json", tmp_path / "e.json"],
                 ["figure", "--category", "chair", "--data", tiny_data, "--out", tmp_path / "f.png"]):
        assert _cli(argv + ["--weights", planes]) == 2
        assert "trained on airplane shapes, not chair" in capsys.readouterr().out  # was silent
        assert _cli(argv + ["--weights", demo_bundle]) == 2
        assert "trained on" not in capsys.readouterr().out  # no category in its description


def test_reconstruct_names_a_points_file_that_looks_like_a_zip(capsys, tmp_path):
    import cv2
    import numpy as np

    sketch = np.full((64, 64), 255, np.uint8)
    sketch[20:44, 30:34] = 0
    cv2.imwrite(str(tmp_path / "a.png"), sketch)
    (tmp_path / "c.npy").write_bytes(b"PK\x03\x04 not an archive")  # was a zipfile.BadZipFile traceback
    err = _error(["reconstruct", "--category", "chair", "--sketch", tmp_path / "a.png", "--view", "30,15",
                  "--points", tmp_path / "c.npy", "-o", tmp_path / "o.obj"], capsys)
    assert f"{tmp_path / 'c.npy'} is not a readable .npy array" in err, err
    assert not (tmp_path / "o.obj").exists()


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """``ga-sketching eval-table ... | head -1``: the reader closes the pipe before the table is written; the command
    printed 'error: [Errno 32] Broken pipe' (exit 2) as if something had gone wrong. It ends quietly (141, SIGPIPE's)."""
    import subprocess
    import sys

    res = {"category": "chair", "variant": "ours", "n_shapes": 1, "views": {"1": {"iou": 0.5, "cd": 1e-3, "nc": 0.8}}}
    files = []
    for i in range(3):
        files.append(tmp_path / f"r{i}.json")
        files[-1].write_text(json.dumps(res))
    p = subprocess.Popen([sys.executable, "-m", "model.cli", "eval-table", *map(str, files)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # before the interpreter has even started: every write meets a closed pipe
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert p.returncode == 141 and err == "", (p.returncode, err)


def test_reconstruct_output_under_a_file_says_it_is_a_file(capsys, tmp_path, a_file):
    """``-o plain.txt/o.obj`` said "the folder plain.txt does not exist"; now that it is a file, not a folder."""
    err = _error(["reconstruct", "--category", "chair", "--sketch", tmp_path / "a.png", "--view", "30,15",
                  "-o", a_file / "o.obj"], capsys)
    assert f"{a_file} is a file, not a folder" in err and "does not exist" not in err, err
    assert a_file.read_text() == "keep me\n"
