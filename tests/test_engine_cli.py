"""The engine's command line (model/engine_cli.py): reconstruct and bench."""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from model import engine_cli, weights
from model.cameras import IMG, View
from model.engine_cli import (
    BENCH_KEYS,
    CliError,
    add_commands,
    group_steps,
    parse_view,
    read_mask,
    read_sketch,
)
from model.session import Session

ROOT = Path(__file__).resolve().parent.parent
V0, V1 = View(30.0, 15.0), View(120.0, 15.0)


@pytest.fixture(scope="module", autouse=True)
def _one_thread(one_thread):
    pass


@pytest.fixture(scope="module")
def bundle(demo_bundle):
    return demo_bundle


@pytest.fixture(scope="module")
def pngs(demo, tmp_path_factory):
    """The demo sketches as files: the first dark-on-white, the second white-on-black; a mask."""
    d = tmp_path_factory.mktemp("png")
    s0, s1 = demo.sketches
    cv2.imwrite(str(d / "a.png"), ((1.0 - s0) * 255).astype(np.uint8))
    cv2.imwrite(str(d / "b.png"), (s1 * 255).astype(np.uint8))
    mask = np.zeros((IMG, IMG), np.uint8)
    mask[150:, 40:220] = 255
    cv2.imwrite(str(d / "m.png"), mask)
    cv2.imwrite(str(d / "white.png"), np.full((IMG, IMG), 255, np.uint8))
    cv2.imwrite(str(d / "black.png"), np.zeros((IMG, IMG), np.uint8))
    (d / "text.png").write_text("not an image")
    return d


def run_cli(argv):
    p = argparse.ArgumentParser(prog="ga-sketching")
    add_commands(p.add_subparsers(dest="command", required=True))
    args = p.parse_args([str(a) for a in argv])
    return args.func(args)


# ----------------------------------------------------------------------------------------------
# images, views, option grouping
# ----------------------------------------------------------------------------------------------


def test_read_sketch_detects_polarity_alpha_and_resizes(demo, pngs, tmp_path):
    s0, s1 = demo.sketches
    a, notes = read_sketch(pngs / "a.png")
    np.testing.assert_array_equal(a, s0)
    assert "dark strokes on a light background" in notes
    b, notes = read_sketch(pngs / "b.png")
    np.testing.assert_array_equal(b, s1)
    assert "light strokes on a dark background" in notes
    rgba = np.zeros((IMG, IMG, 4), np.uint8)
    rgba[..., 3] = (s0 * 255).astype(np.uint8)  # black strokes on a transparent background
    cv2.imwrite(str(tmp_path / "alpha.png"), rgba)
    np.testing.assert_array_equal(read_sketch(tmp_path / "alpha.png")[0], s0)
    big = np.kron(1.0 - s0, np.ones((2, 2)))  # 512x512 drawing
    cv2.imwrite(str(tmp_path / "big.png"), (big * 255).astype(np.uint8))
    r, notes = read_sketch(tmp_path / "big.png")
    assert r.shape == (IMG, IMG) and any("resized 512x512" in n for n in notes)
    np.testing.assert_array_equal(r, s0)
    wide = np.full((IMG, IMG + 128), 255, np.uint8)
    wide[:, 64:64 + IMG] = ((1.0 - s0) * 255).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "wide.png"), wide)
    w, notes = read_sketch(tmp_path / "wide.png")  # padded to a square, then shrunk: same strokes, smaller
    assert w.shape == (IMG, IMG) and any("384x256" in n for n in notes)
    assert 0.3 * s0.sum() < w.sum() < s0.sum()
    assert read_mask(pngs / "m.png").sum() == (IMG - 150) * 180


def test_parse_view_and_group_steps():
    assert parse_view("30,15") == View(30.0, 15.0)
    assert parse_view(" -400, -15 ") == View(-400.0, -15.0)
    for bad, msg in (("30", "AZIMUTH,ELEVATION"), ("a,b", "AZIMUTH"), ("nan,10", "not finite"),
                     ("0,46", "outside the canvas range -15..45"), ("0,-16", "outside")):
        with pytest.raises(CliError, match=msg):
            parse_view(bad)
    steps = group_steps([("sketch", "a"), ("view", "1,2"), ("sketch", "b"), ("mask", "m"), ("view", "3,4")])
    assert steps == [{"sketch": "a", "view": "1,2", "mask": None}, {"sketch": "b", "view": "3,4", "mask": "m"}]


def _lines():
    """A (256, 256) float32 sketch, strokes 1.0 on 0.0: a few 2-pixel lines."""
    s = np.zeros((IMG, IMG), np.uint8)
    for (x0, y0), (x1, y1) in (((40, 40), (200, 60)), ((60, 200), (220, 180)), ((128, 30), (120, 230))):
        cv2.line(s, (x0, y0), (x1, y1), 1, 2)
    return s.astype(np.float32)


def _huge_png(path):
    """A PNG whose header claims 60000 x 60000 pixels (over OpenCV's 2^30), one row of data."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 0, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\x00" + b"\xff" * 60000)) + chunk(b"IEND", b""))
    return path


def test_unusable_image_files_are_a_cli_error_naming_the_file(tmp_path, monkeypatch, capsys):
    """A header over OpenCV's pixel limit raised cv2.error (not a ValueError: a traceback, not ``error: ...``);
    a file that cannot be read was called "not an image OpenCV can decode"."""
    huge = _huge_png(tmp_path / "huge.png")
    for read in (read_sketch, read_mask):
        with pytest.raises(CliError, match=r"cannot read the image .*huge.png: it is too large"):
            read(huge)
    (tmp_path / "empty.png").write_bytes(b"")
    (tmp_path / "text.png").write_text("not an image")
    for name in ("empty.png", "text.png"):
        with pytest.raises(CliError, match=rf"cannot read the image .*{name}: not an image"):
            read_sketch(tmp_path / name)
    cv2.imwrite(str(tmp_path / "locked.png"), np.zeros((8, 8), np.uint8))
    real = Path.read_bytes

    def read_bytes(self):
        if self.name == "locked.png":
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    with pytest.raises(CliError, match=r"cannot read the image .*locked.png: Permission denied"):
        read_sketch(tmp_path / "locked.png")
    monkeypatch.undo()
    rc = run_cli(["reconstruct", "--category", "chair", "--sketch", huge, "--view", "30,15",
                  "-o", tmp_path / "o.obj", "--weights", tmp_path / "text.png"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: ") and ("huge.png" in err or "text.png" in err), err
    assert not (tmp_path / "o.obj").exists()


def test_alpha_and_16_bit_images_read_as_the_app_reads_them(tmp_path):
    """Uniform ink on transparency: the alpha is the line (as before). A drawing on opaque paper with transparent
    margins (colours that vary): composited over white, as File > Load sketch does; its paper was taken as one
    big stroke. 16-bit files read as the 8-bit ones they were made from."""
    s = _lines()
    rgba = np.zeros((IMG, IMG, 4), np.uint8)
    rgba[..., :3] = 255
    rgba[..., 3] = (s * 255).astype(np.uint8)  # white ink on transparency
    cv2.imwrite(str(tmp_path / "ink.png"), rgba)
    got, notes = read_sketch(tmp_path / "ink.png")
    np.testing.assert_array_equal(got, s)
    assert "strokes from the alpha channel" in notes
    paper = np.zeros((IMG, IMG, 4), np.uint8)  # dark lines on opaque white paper, the margins transparent
    paper[..., :3] = (255 * (1 - s)).astype(np.uint8)[..., None]
    paper[20:-20, 20:-20, 3] = 255
    cv2.imwrite(str(tmp_path / "paper.png"), paper)
    got, notes = read_sketch(tmp_path / "paper.png")
    np.testing.assert_array_equal(got[20:-20, 20:-20], s[20:-20, 20:-20])
    assert not got[:20].any() and "dark strokes on a light background" in notes
    cv2.imwrite(str(tmp_path / "s16.png"), ((1 - s) * 65535).astype(np.uint16))
    np.testing.assert_array_equal(read_sketch(tmp_path / "s16.png")[0], s)
    c16 = np.zeros((IMG, IMG, 4), np.uint16)
    c16[..., 3] = (s * 65535).astype(np.uint16)  # black ink on transparency, 16 bits a channel
    cv2.imwrite(str(tmp_path / "c16.png"), c16)
    np.testing.assert_array_equal(read_sketch(tmp_path / "c16.png")[0], s)
    m = np.zeros((IMG, IMG), bool)
    m[150:, 40:220] = True
    mask = np.zeros((IMG, IMG, 4), np.uint8)  # white region on opaque black, transparent margins
    mask[m, :3] = 255
    mask[10:-10, 10:-10, 3] = 255
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    np.testing.assert_array_equal(read_mask(tmp_path / "mask.png"), m & (mask[..., 3] > 0))
    cv2.imwrite(str(tmp_path / "m16.png"), m.astype(np.uint16) * 65535)
    np.testing.assert_array_equal(read_mask(tmp_path / "m16.png"), m)


# ----------------------------------------------------------------------------------------------
# reconstruct
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("mirror_args, mirror", [([], "mean"), (["--mirror", "off"], None)])
def test_reconstruct_reproduces_the_session(demo, bundle, pngs, tmp_path, capsys, mirror_args, mirror):
    """As the app does it: with the chair's default mirror symmetry, or with it off."""
    out = tmp_path / "shape.ply"
    rc = run_cli(["reconstruct", "--category", "chair", "--sketch", pngs / "a.png", "--view", "30,15",
                  "--sketch", pngs / "b.png", "--view", "120,15", "--mask", pngs / "m.png",
                  "-o", out, "--weights", bundle, "--resolution", "64", "--threads", "1", *mirror_args])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "step 1: first" in text and "step 2: edit" in text and f"wrote {out}" in text
    model, _ = weights.load_model(bundle)
    s = Session("chair", model=model, resolution=64)
    s.mirror = mirror
    s.generate(demo.sketches[0], V0)
    s.generate(demo.sketches[1], V1, read_mask(pngs / "m.png"))
    got = trimesh.load(out, force="mesh")
    assert len(got.faces) == len(s.mesh.faces) > 100
    assert len(got.vertices) == len(s.mesh.vertices)
    np.testing.assert_allclose(np.sort(got.vertices, 0), np.sort(s.mesh.vertices, 0), atol=1e-6)
    assert sorted(os.listdir(tmp_path)) == ["shape.ply"]


def test_reconstruct_export_options_size_and_orient_the_written_mesh(bundle, pngs, tmp_path, capsys):
    plain, sized = tmp_path / "plain.obj", tmp_path / "sized.stl"
    base = ["reconstruct", "--category", "chair", "--sketch", pngs / "a.png", "--view", "30,15", "--weights", bundle,
            "--resolution", "32", "--threads", "1"]
    assert run_cli(base + ["-o", plain]) == 0
    assert run_cli(base + ["-o", sized, "--height", "90cm", "--ground", "--z-up", "--smooth", "5",
                           "--min-part", "0.05"]) == 0, capsys.readouterr()
    text = capsys.readouterr().out
    assert "smoothed 5x, pieces under 5% of the largest dropped, 90 cm tall, on the ground, Z up" in text
    a, b = trimesh.load(plain, force="mesh"), trimesh.load(sized, force="mesh")
    assert b.bounds[0][2] == pytest.approx(0.0, abs=1e-4) and b.extents[2] == pytest.approx(90.0, rel=1e-4)
    assert b.extents[0] / b.extents[2] == pytest.approx(a.extents[0] / a.extents[1], rel=0.05)
    with pytest.raises(SystemExit) as e:  # argparse's own refusal, exit 2
        run_cli(base + ["-o", tmp_path / "x.obj", "--height", "tall"])
    assert e.value.code == 2 and "a height is a positive length" in capsys.readouterr().err
    rc = run_cli(base + ["-o", tmp_path / "x.obj", "--export-resolution", "48"])
    assert rc == 2 and "power of two" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["plain.obj", "sized.stl"]


@pytest.fixture
def no_bundled_weights(monkeypatch, tmp_path):
    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path / "none")


@pytest.mark.parametrize(
    "steps, out, extra, message",
    [
        (["--sketch", "white.png", "--view", "30,15"], "o.obj", [], "white.png: the sketch is empty"),
        (["--sketch", "black.png", "--view", "30,15"], "o.obj", [], "the sketch is empty"),
        (["--sketch", "text.png", "--view", "30,15"], "o.obj", [], "cannot read the image"),
        (["--sketch", "missing.png", "--view", "30,15"], "o.obj", [], "no such file"),
        (["--sketch", "a.png", "--view", "30,60"], "o.obj", [], "outside the canvas range -15..45"),
        (["--sketch", "a.png", "--view", "nan,10"], "o.obj", [], "not finite"),
        (["--sketch", "a.png", "--view", "30"], "o.obj", [], "AZIMUTH,ELEVATION"),
        (["--sketch", "a.png", "--view", "30,15", "--sketch", "b.png"], "o.obj", [], "2 --sketch but 1 --view"),
        (["--sketch", "a.png", "--view", "30,15", "--view", "10,10"], "o.obj", [], "more than one --view"),
        (["--view", "30,15", "--sketch", "a.png"], "o.obj", [], "before any --sketch"),
        (["--sketch", "a.png", "--view", "30,15", "--mask", "m.png"], "o.obj", [], "first sketch cannot have"),
        (["--sketch", "a.png", "--view", "30,15", "--sketch", "b.png", "--view", "1,1", "--mask", "black.png"],
         "o.obj", [], "edit mask is empty"),
        ([], "o.obj", [], "at least one --sketch"),
        (["--sketch", "a.png", "--view", "30,15"], "o.xyz", [], "unknown format '.xyz'"),
        (["--sketch", "a.png", "--view", "30,15"], "nowhere/o.obj", [], "does not exist"),
        (["--sketch", "a.png", "--view", "30,15"], "o.obj", ["--weights", "text.png"], "corrupt"),
        (["--sketch", "a.png", "--view", "30,15"], "o.obj", None, "pass --weights PATH"),
    ],
)
def test_reconstruct_bad_inputs_exit_2_and_write_nothing(steps, out, extra, message, pngs, bundle, tmp_path,
                                                         capsys, no_bundled_weights):
    argv = ["reconstruct", "--category", "chair", "-o", tmp_path / out]
    for a in steps:
        argv.append(pngs / a if a.endswith(".png") else a)
    if extra is not None:
        argv += [pngs / e if e.endswith(".png") else e for e in extra] or ["--weights", bundle]
    rc = run_cli(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and message in err, err
    assert os.listdir(tmp_path) == [], "nothing may be written"


def test_python_m_entry_point_and_argparse_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "model.engine_cli", "reconstruct", "--category", "chair"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "-o/--out" in r.stderr


# ----------------------------------------------------------------------------------------------
# bench
# ----------------------------------------------------------------------------------------------


def test_bench_writes_every_key(bundle, tmp_path, capsys):
    out = tmp_path / "bench.json"
    rc = run_cli(["bench", "--json", out, "--repeats", "2", "--weights", bundle, "--history-steps", "2",
                  "--threads", "1"])
    text = capsys.readouterr().out
    assert rc == 0, text
    res = json.loads(out.read_text())
    assert set(BENCH_KEYS) <= set(res)
    assert all(isinstance(res[k], float) and res[k] > 0 for k in BENCH_KEYS)
    assert 0.0 < res["iou_vs_dense"] <= 1.0 and res["dense_points"] == 129**3
    assert str(bundle) in res["weights"] and res["threads"] == 1 and "history_rss_per_step_mb" in res
    # the baseline in the same run: the legacy extraction rule on the same state
    from model.extract import DEFAULT_RULE, LEGACY_RULE

    legacy = res["legacy_extraction"]
    assert legacy["settings"] == LEGACY_RULE.settings() and res["extraction"] == DEFAULT_RULE.settings()
    assert legacy["points"] > 0 and 0.0 < legacy["iou_vs_dense"] <= 1.0 and legacy["speedup_vs_dense"] > 0
    assert "legacy rule" in text
    mirror = res["mirror_extraction"]  # and mirror symmetry on the same state
    assert mirror["points"] > 0 and mirror["extract_s"] > 0 and mirror["edit_s"] > 0 and "mirror symmetry" in text
    assert mirror["edit_cells"] > res["edit_cells"]  # every timed edit (2 repeats) was made on both sides
    # other decoder chunk sizes time the same extraction and give the same values
    from model.session import DECODE_CHUNK

    sweep = res["decode_chunk_sweep"]
    assert res["decode_chunk"] == DECODE_CHUNK and str(DECODE_CHUNK) in sweep and "4096" in sweep
    assert all(v["extract_s"] > 0 and v["max_abs_diff"] < 1e-5 for v in sweep.values())
    assert "decode chunk 4096: extraction" in text
    for k in BENCH_KEYS:
        assert k in text
    assert engine_cli.TARGETS["generate_first_s"] in text
