import numpy as np
import trimesh

from model.data.occupancy import FAR_SIGMA, NEAR_SIGMA, inside, iou, sample_queries, uniform_points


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


def test_iou_edge_cases():
    a = np.array([1, 1, 0, 0], bool)
    assert iou(a, a) == 1.0
    assert iou(a, ~a) == 0.0
    assert iou(np.zeros(3, bool), np.zeros(3, bool)) == 1.0
