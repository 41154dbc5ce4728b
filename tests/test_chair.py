"""Procedural chairs (model/shapes/chair.py): determinism, watertight + normalized output, every
sub-type, the pose convention (front toward +Z, back toward -Z, Y up) and x-symmetry."""

from __future__ import annotations

import collections
import json

import numpy as np
import pytest
import trimesh

from model.shapes import chair
from model.shapes import parts as P

SEEDS = list(range(20))


@pytest.fixture(scope="module")
def chairs():
    return {s: chair.generate(s) for s in SEEDS}


@pytest.fixture(scope="module")
def per_subtype():
    return {st: [chair.generate(s, st) for s in (3, 11)] for st in chair.SUBTYPES}


def _check_solid(mesh: trimesh.Trimesh):
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    lo, hi = mesh.bounds
    assert abs(np.linalg.norm(hi - lo) - 1.0) < 1e-6
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
    assert np.linalg.norm(mesh.vertices, axis=1).max() <= 0.5 + 1e-6
    # a reload that merges vertices (trimesh's default processing) must not pinch the surface
    again = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    assert again.is_watertight
    assert 500 <= len(mesh.faces) <= 30000
    assert mesh.body_count == 1  # one solid: no floating rails, backs or cushions


def test_subtypes_cover_the_frame_families():
    for name in ("four_leg", "office", "pedestal", "sled", "cantilever", "bar_stool", "lounge"):
        assert name in chair.SUBTYPES
    assert len(set(chair.SUBTYPES)) == len(chair.SUBTYPES)


def test_deterministic():
    a, ia = chair.generate(7)
    b, ib = chair.generate(7)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert ia == ib
    c, _ = chair.generate(8)
    assert len(c.vertices) != len(a.vertices) or not np.allclose(c.vertices, a.vertices)


def test_watertight_normalized_and_info(chairs):
    for seed, (mesh, info) in chairs.items():
        _check_solid(mesh)
        assert info["category"] == "chair" and info["seed"] == seed
        assert info["subtype"] in chair.SUBTYPES
        assert isinstance(info["params"], dict) and info["params"]
        json.dumps(info)


def test_normalized_chair_survives_a_merging_reload():
    # seed 187 (cantilever): the union was merge-safe, but normalizing it moved two vertices a
    # hair apart into one rounding cell of merge_vertices, so a process=True reload pinched it
    mesh, info = chair.generate(187)
    assert info["subtype"] == "cantilever"
    again = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    assert again.is_watertight and again.body_count == 1


def test_every_subtype_on_request(per_subtype):
    for st, results in per_subtype.items():
        for mesh, info in results:
            assert info["subtype"] == st
            _check_solid(mesh)


def test_subtype_drawn_roughly_uniformly():
    counts = collections.Counter(P.subtype_for(s, chair.SUBTYPES) for s in range(900))
    assert set(counts) == set(chair.SUBTYPES)
    assert min(counts.values()) > 900 / len(chair.SUBTYPES) * 0.6


def test_unknown_subtype_raises():
    with pytest.raises(ValueError):
        chair.generate(0, "hammock")


def test_back_toward_minus_z_and_up_is_y(per_subtype):
    for st, results in per_subtype.items():
        for mesh, info in results:
            if info["params"].get("back") == "none":
                continue
            v = mesh.vertices
            lo, hi = mesh.bounds
            top = v[v[:, 1] > hi[1] - 0.2 * (hi[1] - lo[1])]
            assert top[:, 2].mean() < 0, (st, info["seed"])  # the backrest is the highest part, behind
            assert lo[1] == pytest.approx(v[:, 1].min())
            # the floor contact (lowest 3 %) spreads sideways: it is the base, not the back
            low = v[v[:, 1] < lo[1] + 0.03 * (hi[1] - lo[1])]
            assert low[:, 0].max() - low[:, 0].min() > 0.1, (st, info["seed"])


def test_symmetric_about_x(per_subtype):
    from scipy.spatial import cKDTree

    for st, results in per_subtype.items():
        mesh, _ = results[0]
        lo, hi = mesh.bounds
        assert lo[0] == pytest.approx(-hi[0], abs=1e-6)
        assert abs(mesh.center_mass[0]) < 2e-3, st
        pts, _ = trimesh.sample.sample_surface(mesh, 20000, seed=0)
        dist, _ = cKDTree(pts).query(pts * [-1, 1, 1])
        assert np.quantile(dist, 0.99) < 0.02, st  # a missing arm or leg would leave far points
