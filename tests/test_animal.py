"""Procedural cartoon animal heads (model/shapes/animal.py): determinism, watertight + normalized
output, every sub-type, the pose convention (face toward +Z, Y up) and x-symmetry; the carve helper
of parts.py; the category's registration (one CATEGORIES list) and its missing-weights errors."""

from __future__ import annotations

import argparse
import collections
import json

import cv2
import numpy as np
import pytest
import trimesh

from model.cameras import View, project
from model.render import Renderer
from model.shapes import CATEGORIES, animal
from model.shapes import parts as P

SEEDS = list(range(30))


@pytest.fixture(scope="module")
def heads():
    return {s: animal.generate(s) for s in SEEDS}


@pytest.fixture(scope="module")
def per_subtype():
    return {st: [animal.generate(s, st) for s in (3, 11)] for st in animal.SUBTYPES}


def _check_solid(mesh: trimesh.Trimesh):
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume and mesh.volume > 0
    lo, hi = mesh.bounds
    assert abs(np.linalg.norm(hi - lo) - 1.0) < 1e-6
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
    # inside the sphere of radius 0.5, hence inside the unit cube the 64^3 grid covers
    assert np.linalg.norm(mesh.vertices, axis=1).max() <= 0.5 + 1e-6
    assert np.abs(mesh.vertices).max() <= 0.5
    # a reload that merges vertices (trimesh's default processing) must not pinch the surface
    again = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    assert again.is_watertight
    assert 2000 <= len(mesh.faces) <= 30000
    assert mesh.body_count == 1  # one solid: no floating ears, teeth, tines or eyeballs


def test_subtypes_listed():
    assert len(animal.SUBTYPES) >= 7 and len(set(animal.SUBTYPES)) == len(animal.SUBTYPES)
    for name in ("rabbit", "cat", "tiger", "goat", "bear", "dog", "deer", "mouse", "pig"):
        assert name in animal.SUBTYPES


def test_deterministic():
    for seed, sub in ((7, None), (11, "deer"), (42, "goat")):
        a, ia = animal.generate(seed, sub)
        b, ib = animal.generate(seed, sub)
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
        assert ia == ib


def test_different_seeds_differ():
    for sub in ("rabbit", "pig"):
        a, ia = animal.generate(1, sub)
        b, ib = animal.generate(2, sub)
        assert ia["params"] != ib["params"]
        assert a.vertices.shape != b.vertices.shape or not np.allclose(a.vertices, b.vertices)


def test_watertight_normalized_and_info(heads):
    for seed, (mesh, info) in heads.items():
        _check_solid(mesh)
        assert info["category"] == "animal" and info["seed"] == seed
        assert info["subtype"] == P.subtype_for(seed, animal.SUBTYPES)
        assert isinstance(info["params"], dict) and info["params"]
        assert json.loads(json.dumps(info)) == info


def test_every_subtype_on_request(per_subtype):
    for st, results in per_subtype.items():
        for mesh, info in results:
            assert info["subtype"] == st
            _check_solid(mesh)


def test_subtype_drawn_roughly_uniformly():
    counts = collections.Counter(P.subtype_for(s, animal.SUBTYPES) for s in range(1000))
    assert set(counts) == set(animal.SUBTYPES)  # every sub-type is reachable from a seed alone
    assert min(counts.values()) > 1000 / len(animal.SUBTYPES) * 0.6


def test_unknown_subtype_raises():
    with pytest.raises(ValueError, match="unknown animal subtype"):
        animal.generate(0, "unicorn")


def test_face_toward_plus_z_and_up_is_y(per_subtype):
    for st, results in per_subtype.items():
        for mesh, info in results:
            lm = {k: np.array(v) for k, v in info["landmarks"].items()}
            head, eye, muzzle = lm["head"], lm["eye"], lm["muzzle"]
            assert eye[0] > 0.02 and eye[2] > head[2], (st, info["seed"])  # the eyes look forward
            assert abs(muzzle[0]) < 1e-6 and muzzle[2] > head[2] + 0.05, (st, info["seed"])
            assert eye[1] > muzzle[1] - 0.01, (st, info["seed"])  # eyes above the snout
            # the frontmost part is on the centreline (snout, nose, pads, trunk), ahead of the eyes
            v = mesh.vertices
            front = v[v[:, 2] > v[:, 2].max() - 0.005]
            assert np.abs(front[:, 0]).max() < 0.1 and v[:, 2].max() > eye[2], (st, info["seed"])


def test_eyes_visible_from_the_informative_views(per_subtype):
    """The right eye is not hidden behind a snout, an ear or a horn at the front and the sheet
    views (its socket may be carved up to a few hundredths deep)."""
    for st, results in per_subtype.items():
        mesh, info = results[0]
        eye = np.array(info["landmarks"]["eye"])
        r = Renderer(mesh, 128)
        for view in (View(0, 10), View(30, 20)):
            depth = r.render(view, back=False).depth
            row, col, d = project(eye, view, 128)
            win = depth[int(round(float(row))) - 1: int(round(float(row))) + 2,
                        int(round(float(col))) - 1: int(round(float(col))) + 2]
            assert np.abs(win - float(d)).min() < 0.05, (st, view, float(d), win.min())


def test_symmetric_about_x(per_subtype):
    for st, results in per_subtype.items():
        mesh, _ = results[0]
        assert abs(mesh.center_mass[0]) < 2e-3, st
        r = Renderer(mesh, 128)
        for view in (View(0, 0), View(0, 40), View(180, -10)):
            maps = r.render(view, back=False)
            m, d = maps.mask, maps.depth
            mf, df = m[:, ::-1], d[:, ::-1]
            assert (m ^ mf).sum() <= 0.01 * (m | mf).sum() + 4, (st, view)
            both = m & mf
            assert np.mean(np.abs(d[both] - df[both]) < 2e-3) > 0.98, (st, view)


def test_carve_subtracts_and_stays_watertight():
    block = P.box((1.0, 1.0, 1.0))
    dent = P.sphere(0.3, (0.0, 0.0, 0.5), subdivisions=3)
    carved = P.carve([block], [dent])
    assert carved.is_watertight and carved.is_winding_consistent
    cap = dent.volume / 2  # the half of the ball inside the block
    assert carved.volume == pytest.approx(1.0 - cap, rel=2e-3)
    assert np.allclose(carved.bounds, block.bounds)  # not normalized
    assert P.carve([block], []).volume == pytest.approx(1.0)
    with pytest.raises(ValueError, match="watertight"):
        P.carve([block], [P.box((2.0, 2.0, 2.0))])  # nothing left


# -- the category's registration ----------------------------------------------------------------


def test_one_categories_list():
    from model import cli, engine_cli, study, weights

    assert CATEGORIES == ("chair", "airplane", "animal")
    assert cli.CATEGORIES is CATEGORIES and engine_cli.CATEGORIES is CATEGORIES and study.CATEGORIES is CATEGORIES
    assert list(weights.REGISTRY) == list(CATEGORIES) and weights.REGISTRY["animal"] == "animal.pt"
    p = cli.build_parser()
    for argv in (["data", "build", "--category", "animal", "--count", "4", "--out", "x"],
                 ["data", "sheet", "--category", "animal", "--out", "x.png"],
                 ["shadows", "--category", "animal", "--out", "x"],
                 ["reconstruct", "--category", "animal", "--sketch", "a.png", "--view", "30,15", "-o", "o.obj"]):
        assert p.parse_args(argv).category == "animal"


def test_missing_animal_weights_are_a_clear_error(monkeypatch, tmp_path):
    from model import weights
    from model.session import Session

    line = weights.bundled_status()["animal"]
    assert line.startswith("weights at" if weights.weights_path("animal").exists() else "no trained weights yet")
    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path)  # whether or not animal.pt gets bundled
    with pytest.raises(weights.WeightsError, match=r"animal\.pt does not exist"):
        Session("animal")


def test_reconstruct_animal_without_weights_exits_2(monkeypatch, tmp_path, capsys):
    from model import engine_cli, weights

    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path / "none")
    img = np.full((256, 256), 255, np.uint8)
    cv2.circle(img, (128, 128), 70, 0, 3)
    cv2.imwrite(str(tmp_path / "a.png"), img)
    p = argparse.ArgumentParser(prog="ga-sketching")
    engine_cli.add_commands(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(["reconstruct", "--category", "animal", "--sketch", str(tmp_path / "a.png"),
                         "--view", "30,15", "-o", str(tmp_path / "o.obj")])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "animal.pt does not exist" in err and "--weights" in err
    assert not (tmp_path / "o.obj").exists()
