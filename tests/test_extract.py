import numpy as np
import pytest

from model.extract import Extractor, corner_points, mesh_from_grid


def ball_and_plate(p):
    r = np.linalg.norm(p - [0.05, 0.0, 0.0], axis=1)
    ball = 1 / (1 + np.exp(-(0.3 - r) * 60))
    plate = (np.abs(p[:, 1] + 0.38) < 0.012) & (np.abs(p[:, 0]) < 0.4) & (np.abs(p[:, 2]) < 0.4)
    return np.maximum(ball, plate).astype(np.float32)


def test_coarse_to_fine_matches_dense_with_far_fewer_points():
    e = Extractor(ball_and_plate)
    dense = e.dense(128)
    c2f = e.coarse_to_fine(128, base=32)
    a, b = dense.values > 0.5, c2f.values > 0.5
    assert (a & b).sum() / (a | b).sum() > 0.999
    assert c2f.evaluated < dense.evaluated / 4


def test_marching_cubes_known_sphere():
    e = Extractor(lambda p: (np.linalg.norm(p, axis=1) < 0.3).astype(np.float32))
    m = e.mesh(e.coarse_to_fine(64, base=16))
    assert m.is_watertight
    np.testing.assert_allclose(m.volume, 4 / 3 * np.pi * 0.3**3, rtol=0.03)
    np.testing.assert_allclose(np.linalg.norm(m.vertices, axis=1), 0.3, atol=1.5 / 64)
    assert m.volume > 0  # outward normals


def test_corner_layout_and_empty_field():
    c = corner_points(4)
    np.testing.assert_allclose(c[4, 0, 2], [0.5, -0.5, 0.0])
    assert len(mesh_from_grid(np.zeros((5, 5, 5)), 4).faces) == 0
    with pytest.raises(ValueError):
        Extractor(ball_and_plate).coarse_to_fine(100, base=32)
