import numpy as np
import pytest
import trimesh

from model.data.occupancy import (
    FAR_SIGMA,
    NEAR_SIGMA,
    TIGHT_SIGMA,
    inside,
    iou,
    sample_queries,
    uniform_points,
)


def test_sphere_occupancy_known_answer():
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.4)
    rng = np.random.default_rng(0)
    p = uniform_points(100_000, rng)
    occ = inside(sphere, p)
    truth = np.linalg.norm(p, axis=1) < 0.4
    # the only disagreements are in the thin gap between the facets and the true sphere
    r = np.linalg.norm(p, axis=1)
    wrong = occ != truth
    assert wrong.mean() < 5e-4
    assert (np.abs(r[wrong] - 0.4) < 0.002).all()
    assert iou(occ, truth) > 0.998
    np.testing.assert_allclose(occ.mean(), 4 / 3 * np.pi * 0.4**3, rtol=0.02)


def test_query_points_near_and_wide():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.3)
    pts = sample_queries(sphere, 20_000, np.random.default_rng(1))
    assert pts.shape == (20_000, 3) and pts.dtype == np.float32
    assert np.abs(pts).max() <= 0.5
    d = np.abs(np.linalg.norm(pts, axis=1) - 0.3)
    near, wide = d[:10_000], d[10_000:]
    assert np.median(near) < 2 * NEAR_SIGMA
    assert np.median(wide) > 3 * NEAR_SIGMA and np.median(wide) < FAR_SIGMA


def test_tight_band_sits_closer_to_the_surface_and_labels_a_thin_slab():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.3)
    plain = sample_queries(sphere, 20_000, np.random.default_rng(1))
    assert np.array_equal(plain, sample_queries(sphere, 20_000, np.random.default_rng(1), tight_frac=0.0))
    pts = sample_queries(sphere, 20_000, np.random.default_rng(1), tight_frac=0.5)
    d = np.abs(np.linalg.norm(pts, axis=1) - 0.3)
    loose, tight, wide = d[:5_000], d[5_000:10_000], d[10_000:]
    assert np.median(loose) > 2 * np.median(tight)
    assert abs(np.median(tight) / (0.6745 * TIGHT_SIGMA) - 1) < 0.1   # median |N(0, s)| = 0.6745 s
    assert np.median(wide) > 3 * NEAR_SIGMA
    # a slab 0.0075 thick (half a 64^3 voxel): the tight band puts far more of its points inside
    slab = trimesh.creation.box(extents=(0.8, 0.0075, 0.3))
    frac = [inside(slab, sample_queries(slab, 20_000, np.random.default_rng(2), tight_frac=t)[:10_000]).mean()
            for t in (0.0, 1.0)]
    assert frac[0] < 0.25 and frac[1] > 0.4
    with pytest.raises(ValueError, match="tight_frac"):
        sample_queries(sphere, 100, np.random.default_rng(0), tight_frac=1.5)


def test_iou_edge_cases():
    a = np.array([1, 1, 0, 0], bool)
    assert iou(a, a) == 1.0
    assert iou(a, ~a) == 0.0
    assert iou(np.zeros(3, bool), np.zeros(3, bool)) == 1.0
