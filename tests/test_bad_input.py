"""Bad input to the headless commands: a clear one-line error (exit status 2) and nothing lost. An
output that would replace an input (a session's files, a mesh, a shard, a run's checkpoint) is
refused; an image output that cannot be written is an error, not a "wrote" line; files keep the
permissions a plain write gives; malformed weights and eval files are named as such."""

import json
import os
import re
import stat

import numpy as np
import pytest
import torch
import trimesh
from cli_support import cli as _cli
from cli_support import usage_error as _usage_error

from model.cameras import View
from model.data.store import atomic_write_bytes, refuse_overwriting, write_image

# ----------------------------------------------------------------------------------------------
# writing files
# ----------------------------------------------------------------------------------------------


def test_atomic_writes_keep_the_files_permissions_and_name_the_path_on_failure(tmp_path):
    old = os.umask(0o022)
    try:
        p = tmp_path / "a.bin"
        atomic_write_bytes(p, b"x")
        assert stat.S_IMODE(p.stat().st_mode) == 0o644  # as open(..., "w") makes it, not mkstemp's 0600
        p.chmod(0o640)
        atomic_write_bytes(p, b"y")
        assert stat.S_IMODE(p.stat().st_mode) == 0o640 and p.read_bytes() == b"y"  # the replaced file's
        os.umask(0o077)
        atomic_write_bytes(tmp_path / "b.bin", b"x")
        assert stat.S_IMODE((tmp_path / "b.bin").stat().st_mode) == 0o600
    finally:
        os.umask(old)
    (tmp_path / "folder").mkdir()
    with pytest.raises(IsADirectoryError, match="folder"):
        atomic_write_bytes(tmp_path / "folder", b"x")
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(OSError, match=r"cannot write .*file/c.bin") as e:  # a file where a folder should be
        atomic_write_bytes(tmp_path / "file" / "c.bin", b"x")
    assert ".tmp" not in str(e.value)  # the temporary file's name is not the user's business


def test_refuse_overwriting_an_input_or_a_file_inside_an_input_folder(tmp_path):
    (tmp_path / "sess" / "steps").mkdir(parents=True)
    (tmp_path / "in.obj").write_text("v 0 0 0\n")
    refuse_overwriting(tmp_path / "out.obj", [tmp_path / "in.obj", tmp_path / "sess", None])  # elsewhere: fine
    with pytest.raises(ValueError, match="replace the input"):
        refuse_overwriting(tmp_path / "x" / ".." / "in.obj", [tmp_path / "in.obj"])  # compared resolved
    with pytest.raises(ValueError, match="inside the input folder"):
        refuse_overwriting(tmp_path / "sess" / "steps" / "0000_mesh.ply", [tmp_path / "sess"])


def test_write_image_by_suffix_and_refusals(tmp_path):
    img = np.full((8, 8, 3), 200, np.uint8)
    assert write_image(tmp_path / "a.png", img).read_bytes().startswith(b"\x89PNG")
    assert write_image(tmp_path / "a.jpg", img).read_bytes().startswith(b"\xff\xd8")  # a JPEG, not PNG bytes
    with pytest.raises(ValueError, match="unknown image type '.txt'"):
        write_image(tmp_path / "a.txt", img)
    with pytest.raises(ValueError, match="unknown image type '\\(no suffix\\)'"):
        write_image(tmp_path / "noext", img)
    (tmp_path / "d.png").mkdir()
    with pytest.raises(ValueError, match="is a folder"):
        write_image(tmp_path / "d.png", img)


# ----------------------------------------------------------------------------------------------
# command lines
# ----------------------------------------------------------------------------------------------


def test_numeric_and_view_options_are_checked_by_the_parser(capsys, tmp_path):
    base = ["eval", "--category", "chair", "--data", tmp_path, "--json", tmp_path / "e.json"]
    assert "at least 1, not '0'" in _usage_error(base + ["--limit", "0"], capsys)  # 0 meant "all shapes"
    assert "at least 1, not '-1'" in _usage_error(base + ["--metric-points", "-1"], capsys)
    assert "view counts like 1 or 1,2,3, not 'abc'" in _usage_error(base + ["--views", "abc"], capsys)
    assert "AZ,EL in degrees" in _usage_error(base + ["--first-view", "abc"], capsys)
    assert "elevation -90..90" in _usage_error(base + ["--first-view", "30,100"], capsys)
    assert "at least 1" in _usage_error(["data", "sheet", "--category", "chair", "--count", "0",
                                          "--out", tmp_path / "s.png"], capsys)
    assert not (tmp_path / "e.json").exists() and not (tmp_path / "s.png").exists()


def test_image_commands_refuse_what_they_cannot_write_before_the_work(capsys, tmp_path):
    assert _cli(["data", "sheet", "--category", "chair", "--count", "1", "--out", tmp_path / "s.txt"]) == 2
    assert "unknown image type '.txt'" in capsys.readouterr().err
    (tmp_path / "d.png").mkdir()
    assert _cli(["data", "sheet", "--category", "chair", "--count", "1", "--out", tmp_path / "d.png"]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert _cli(["data", "compare", "--category", "chair", "--imported", tmp_path / "nowhere",
                 "--out", tmp_path / "c.png"]) == 2
    assert "not a dataset made by data import" in capsys.readouterr().err and not (tmp_path / "c.png").exists()


def _eval_json(path, iou=0.5, n=3):
    per = {str(i): {"1": {"iou": iou + 0.01 * i, "cd": 1e-3, "nc": 0.8}} for i in range(n)}
    res = {"category": "chair", "variant": "ours", "n_shapes": n, "seconds": 1.0,
           "views": {"1": {"iou": iou, "cd": 1e-3, "nc": 0.8}}, "per_shape": per}
    path.write_text(json.dumps(res))
    return path


def test_eval_files_that_are_not_eval_results_are_named(capsys, tmp_path):
    good = _eval_json(tmp_path / "good.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "broken.json").write_text("x\n")
    (tmp_path / "odd.json").write_text(json.dumps({"category": "chair", "variant": "ours", "n_shapes": 1,
                                                   "views": {"1": "abc"}}))
    for argv, name in ((["eval-table", tmp_path / "list.json"], "list.json"),
                       (["eval-table", good, tmp_path / "broken.json"], "broken.json"),
                       (["eval-table", tmp_path / "odd.json"], "odd.json"),
                       (["eval-compare", good, tmp_path / "list.json"], "list.json"),
                       (["eval-merge", "--json", tmp_path / "m.json", good, tmp_path / "broken.json"], "broken.json")):
        assert _cli(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("error: ") and name in err and "Traceback" not in err, err
    assert not (tmp_path / "m.json").exists()
    assert _cli(["eval-table", good]) == 0 and "| ours | 3 |" in capsys.readouterr().out


def test_eval_merge_does_not_write_over_a_shard(capsys, tmp_path):
    a, b = _eval_json(tmp_path / "a.json"), _eval_json(tmp_path / "b.json")
    before = a.read_bytes()
    assert _cli(["eval-merge", "--json", a, a, b]) == 2
    assert "would replace the input" in capsys.readouterr().err and a.read_bytes() == before


def test_export_weights_keeps_the_runs_checkpoint_and_checks_the_description(capsys, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text("{}")
    (run / "model.pt").write_bytes(b"checkpoint")
    assert _cli(["export-weights", "--run", run, "--out", run / "model.pt"]) == 2
    assert "training run's checkpoint" in capsys.readouterr().err and (run / "model.pt").read_bytes() == b"checkpoint"
    (tmp_path / "list.json").write_text("[1]")
    assert _cli(["export-weights", "--run", run, "--out", tmp_path / "w.pt", "--description", tmp_path / "list.json"]) == 2
    assert "must hold a JSON object" in capsys.readouterr().err
    assert _cli(["export-weights", "--run", tmp_path / "w.pt", "--out", tmp_path / "w.pt"]) == 2
    assert "not a training run's folder" in capsys.readouterr().err and not (tmp_path / "w.pt").exists()


def test_ctrl_c_is_one_line_and_status_130(capsys, monkeypatch, tmp_path):
    import model.cli as cli

    def interrupted(a):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_eval_table", interrupted)
    assert _cli(["eval-table", _eval_json(tmp_path / "a.json")]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_reconstruct_refuses_to_write_over_its_input_mesh_and_names_a_bad_device(demo_bundle, capsys, tmp_path):
    from model.config import resolve_device

    mesh = tmp_path / "box.obj"
    trimesh.creation.box((0.4, 0.4, 0.4)).export(mesh)
    before = mesh.read_bytes()
    argv = ["reconstruct", "--category", "chair", "--weights", demo_bundle, "--mesh", mesh, "--fit-steps", "1",
            "--resolution", "32", "--threads", "1"]
    assert _cli(argv + ["-o", mesh]) == 2
    assert "would replace the input" in capsys.readouterr().err and mesh.read_bytes() == before
    (tmp_path / "d.obj").mkdir()
    assert _cli(argv + ["-o", tmp_path / "d.obj"]) == 2 and "is a folder" in capsys.readouterr().err
    assert _cli(argv + ["-o", tmp_path / "o.obj", "--device", "mps"]) == 2
    err = capsys.readouterr().err
    assert "unknown device 'mps'" in err and "corrupt" not in err  # the device's fault, not the weights'
    with pytest.raises(RuntimeError, match="unknown device 'tpu'"):
        resolve_device("tpu")


def test_weights_whose_contents_are_malformed_are_clear_errors(demo_bundle, tmp_path):
    from model.weights import WeightsError, bundle_info, load_model

    b = torch.load(demo_bundle, weights_only=True)
    bad = {"no_state": dict(b, state_dict=None), "text_description": dict(b, description="a chair"),
           "not_a_tensor": dict(b, state_dict={**b["state_dict"], next(iter(b["state_dict"])): 3})}
    for name, content in bad.items():
        p = tmp_path / f"{name}.pt"
        torch.save(content, p)
        for f in (load_model, bundle_info):
            with pytest.raises(WeightsError, match=f"{name}.pt is corrupt"):
                f(p)
    no_desc = {k: v for k, v in b.items() if k != "description"}
    torch.save(no_desc, tmp_path / "no_desc.pt")
    assert load_model(tmp_path / "no_desc.pt")[1] == {}  # nothing to describe: loads, described as empty


def test_a_folder_or_an_empty_file_as_weights_is_named_so_not_corrupt(tmp_path, capsys):
    """``weights DIR`` / Load weights of a folder said 'is corrupt ... [Errno 21] Is a directory', and an empty
    (0 byte: an interrupted copy) file 'is corrupt ...: EOFError'."""
    from model.weights import WeightsError, bundle_info, load_model

    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    for p, words in ((tmp_path, "is a folder, not a weights file"), (empty, "is empty (0 bytes)")):
        for f in (load_model, bundle_info):
            with pytest.raises(WeightsError, match=re.escape(f"{p} {words}")):
                f(p)
    assert _cli(["weights", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "is a folder" in err and "corrupt" not in err, err


def test_wrong_category_weights_get_a_notice(demo, demo_bundle, capsys, tmp_path):
    import cv2

    from model import weights

    tiny = weights.load_bundle(demo_bundle)
    planes = tmp_path / "planes.pt"
    weights.save_bundle(planes, tiny["state_dict"], tiny["net_config"], {"category": "airplane"})
    cv2.imwrite(str(tmp_path / "a.png"), ((1.0 - demo.sketches[0]) * 255).astype(np.uint8))
    argv = ["reconstruct", "--category", "chair", "--sketch", tmp_path / "a.png", "--view", "30,15",
            "--resolution", "32", "--threads", "1", "-o", tmp_path / "o.obj"]
    _cli(argv + ["--weights", planes])
    assert "trained on airplane shapes, not chair" in capsys.readouterr().out
    _cli(argv + ["--weights", demo_bundle])
    assert "trained on" not in capsys.readouterr().out  # no category in its description: nothing to say
    (tmp_path / "o.obj").unlink()
    for res in ("0", "100"):  # refused before the reconstruction runs, not after it
        assert _cli(argv + ["--weights", demo_bundle, "--export-resolution", res]) == 2
        out, err = capsys.readouterr()
        assert f"export resolution must be 16 times a power of two, at most 512 (e.g. 128 or 256), got {res}" in err
        assert "step 1" not in out and not (tmp_path / "o.obj").exists()


def test_storyboard_and_replay_never_write_into_the_session_they_read(demo, demo_bundle, capsys, tmp_path):
    from model.recording import Recorder, engine_settings, weights_identity
    from model.session import Session

    s = Session("chair", model=demo.model, resolution=32, history=4)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    rec.generate(s, demo.sketches[0], View(30.0, 15.0))
    sess = rec.save(tmp_path / "sess")
    before = {p: p.read_bytes() for p in sess.rglob("*") if p.is_file()}
    for out in (sess / "session.json", sess / "steps" / "board.png"):
        assert _cli(["session", "storyboard", sess, "--out", out]) == 2
        err = capsys.readouterr().err
        assert "image type '.json'" in err or "inside the input folder" in err, err
    for out in (sess, sess / "replayed"):
        assert _cli(["session", "replay", sess, "--weights", demo_bundle, "--out", out]) == 2
        assert "will not write the replay" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in sess.rglob("*") if p.is_file()} == before  # the session is intact
    with pytest.raises(SystemExit):  # refused by the parser
        _cli(["session", "storyboard", sess, "--out", tmp_path / "b.jpg", "--size", "5000"])
    assert "64 to 1024 pixels" in capsys.readouterr().err
    assert _cli(["session", "storyboard", sess, "--out", tmp_path / "b.jpg"]) == 0
    assert (tmp_path / "b.jpg").read_bytes().startswith(b"\xff\xd8")


def test_a_replay_that_fails_takes_away_the_folders_it_made_and_keeps_what_it_wrote(demo, tmp_path, monkeypatch):
    """A replay that stops with an error leaves no empty --out folder behind; the steps it had written before the
    error stay (they show where it went wrong), and an --out folder that was there before stays."""
    from model import recording
    from model.recording import Recorder, engine_settings, replay, weights_identity
    from model.session import Session

    s = Session("chair", model=demo.model, resolution=32, history=4)
    rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
    rec.generate(s, demo.sketches[0], View(30.0, 15.0))
    sess = rec.save(tmp_path / "sess")
    real = recording.replay_steps

    def fail_at(n):
        def steps(sf, session_for, start, on_step):
            def counted(step, res, session):
                if step["index"] >= n:
                    raise RuntimeError("step diverged")
                on_step(step, res, session)
            return real(sf, session_for, start, counted)
        return steps

    monkeypatch.setattr(recording, "replay_steps", fail_at(0))
    out = tmp_path / "new" / "replay"
    with pytest.raises(RuntimeError, match="step diverged"):
        replay(sess, out, model_for=lambda c: demo.model)
    assert not (tmp_path / "new").exists() and tmp_path.is_dir()  # the folders it made are gone, no others
    kept = tmp_path / "kept"
    kept.mkdir()
    with pytest.raises(RuntimeError):
        replay(sess, kept, model_for=lambda c: demo.model)
    assert kept.is_dir() and not (kept / "steps").exists()
    monkeypatch.setattr(recording, "replay_steps", fail_at(1))  # the first step written, the next fails
    rec.generate(s, demo.sketches[1], View(120.0, 15.0))
    sess = rec.save(tmp_path / "sess2")
    with pytest.raises(RuntimeError):
        replay(sess, out, model_for=lambda c: demo.model)
    written = sorted(p.name for p in (out / "steps").iterdir())
    assert written and all(n.startswith("0000_") for n in written) and "0000_mesh.ply" in written, written
    assert not (out / "replay.json").exists()


def test_a_folder_given_for_an_input_file_is_named_a_folder(tmp_path):
    from model.engine_cli import CliError, read_sketch
    from model.pointcloud import PointCloudError, read_points
    from model.shapes.importer import MeshImportError, load_mesh_file

    for name in ("a.png", "c.ply", "m.obj"):
        (tmp_path / name).mkdir()
    with pytest.raises(CliError, match="a.png: it is a folder"):
        read_sketch(tmp_path / "a.png")
    with pytest.raises(PointCloudError, match="c.ply: it is a folder"):
        read_points(tmp_path / "c.ply")
    with pytest.raises(MeshImportError, match="m.obj: a folder, not a file"):
        load_mesh_file(tmp_path / "m.obj")
    with pytest.raises(CliError, match="no such file"):
        read_sketch(tmp_path / "missing.png")


def test_a_resized_mask_gets_a_notice_and_negative_fit_steps_are_refused(tmp_path, capsys):
    import cv2

    from model.engine_cli import read_mask

    m = np.zeros((50, 100), np.uint8)
    m[10:40, 20:60] = 255
    cv2.imwrite(str(tmp_path / "m.png"), m)
    notes: list[str] = []
    got = read_mask(tmp_path / "m.png", notes)
    assert got.shape == (256, 256) and got.any() and notes == ["resized 100x50 to 256x256"]
    assert "whole number of at least 0, not '-5'" in _usage_error(
        ["reconstruct", "--category", "chair", "--sketch", tmp_path / "a.png", "--view", "30,15",
         "-o", tmp_path / "o.obj", "--fit-steps", "-5"], capsys)
