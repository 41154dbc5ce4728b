"""Procedural airplanes: determinism, watertight normalized output, sub-types, pose, symmetry."""

from __future__ import annotations

import json

import numpy as np
import pytest

from model.cameras import View
from model.render import Renderer
from model.shapes import airplane

SEEDS = list(range(0, 400, 20))  # 20 seeds, a mix of sub-types
# sub-types whose fin (or T-tail) is always the highest point
FIN_ON_TOP = ("airliner", "business_jet", "fighter", "light_prop")


@pytest.fixture(scope="module")
def fleet():
    return {s: airplane.generate(s) for s in SEEDS}


@pytest.fixture(scope="module")
def by_subtype():
    return {t: airplane.generate(7, t) for t in airplane.SUBTYPES}


def test_subtypes_listed():
    assert len(airplane.SUBTYPES) == 7
    assert {"airliner", "business_jet", "fighter", "light_prop", "glider", "biplane", "twin_boom"} == set(
        airplane.SUBTYPES
    )


def test_deterministic():
    for seed, sub in ((3, None), (11, "biplane"), (42, "fighter")):
        a, ia = airplane.generate(seed, sub)
        b, ib = airplane.generate(seed, sub)
        assert np.array_equal(a.vertices, b.vertices)
        assert np.array_equal(a.faces, b.faces)
        assert ia == ib


def test_different_seeds_differ():
    a, _ = airplane.generate(1, "airliner")
    b, _ = airplane.generate(2, "airliner")
    assert a.vertices.shape != b.vertices.shape or not np.allclose(a.vertices, b.vertices)


def test_watertight_and_normalized(fleet):
    for seed, (mesh, _) in fleet.items():
        assert mesh.is_watertight and mesh.is_volume and mesh.volume > 0, seed
        lo, hi = mesh.bounds
        assert abs(np.linalg.norm(hi - lo) - 1.0) < 1e-6, seed
        assert np.allclose((lo + hi) / 2, 0.0, atol=1e-6), seed
        assert 1000 < len(mesh.faces) < 25000, (seed, len(mesh.faces))
        assert mesh.body_count == 1, seed  # one solid: no floating wheels, struts or tails


def test_no_floating_parts():
    # seed 520 (a light_prop on a round fuselage) had its main-gear struts anchored just outside
    # the fuselage: wheel and strut floated beside the plane, a separate solid on each side
    mesh, info = airplane.generate(520)
    assert info["subtype"] == "light_prop"
    assert mesh.body_count == 1 and mesh.is_watertight


def test_info_json(fleet):
    for seed, (_, info) in fleet.items():
        assert info["category"] == "airplane"
        assert info["seed"] == seed
        assert info["subtype"] in airplane.SUBTYPES
        assert isinstance(info["params"], dict) and info["params"]
        assert json.loads(json.dumps(info)) == info


def test_every_subtype_on_request(by_subtype):
    for sub, (mesh, info) in by_subtype.items():
        assert info["subtype"] == sub
        assert mesh.is_watertight and mesh.is_volume


def test_unknown_subtype():
    with pytest.raises(ValueError):
        airplane.generate(0, "zeppelin")


def test_nose_toward_plus_z(by_subtype, fleet):
    meshes = [m for m, _ in by_subtype.values()] + [m for m, _ in fleet.values()]
    for mesh in meshes:
        v = mesh.vertices
        front = v[v[:, 2] > v[:, 2].max() - 0.005]
        assert np.abs(front[:, 0]).max() < 0.02  # the nose (or spinner) is on the centreline
    for sub, (mesh, _) in by_subtype.items():
        if sub in FIN_ON_TOP:
            v = mesh.vertices
            assert v[v[:, 1].argmax(), 2] < 0, sub  # the fin tip is aft
        # the span (x) exceeds the height (y); gliders and airliners have span ~ length or more
        ext = mesh.extents
        assert ext[0] > ext[1] and ext[2] > ext[1], sub


def test_symmetric_about_x(by_subtype):
    for sub, (mesh, _) in by_subtype.items():
        assert abs(mesh.center_mass[0]) < 1e-4, sub
        r = Renderer(mesh, 128)
        for view in (View(0, 0), View(0, 40), View(180, -10)):
            maps = r.render(view, back=False)
            m, d = maps.mask, maps.depth
            mf, df = m[:, ::-1], d[:, ::-1]
            union = m | mf
            assert (m ^ mf).sum() <= 0.01 * union.sum() + 4, (sub, view)
            both = m & mf
            assert np.mean(np.abs(d[both] - df[both]) < 2e-3) > 0.98, (sub, view)
