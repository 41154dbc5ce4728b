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


def test_a_corner_at_exactly_the_threshold_keeps_the_mesh_watertight():
    """Marching cubes puts the vertex of every edge at a corner whose value is the threshold on that corner;
    merged into one vertex they left degenerate faces and edges of four faces (a 256^3 export of a chair was
    not watertight: a broken STL for a 3D printer)."""
    v = np.zeros((7, 7, 7), np.float32)
    v[2:5, 2:5, 2:5] = 1.0
    v[3, 3, 2] = 0.5  # a corner of the solid's face at exactly the threshold
    m = mesh_from_grid(v, 6)
    assert len(m.faces) and m.is_watertight and m.is_winding_consistent and m.volume > 0
    f = np.asarray(m.faces)
    assert not ((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])).any()


def faint_blob(p):
    """A broad region just below the threshold (0.42) with a small peak (0.65) between the corners
    of a 16^3 grid: a part thinner than a cell whose neighbourhood reads 'almost inside'."""
    plateau = 0.42 / (1 + np.exp((np.linalg.norm(p, axis=1) - 0.25) * 40))
    peak = 0.23 * np.exp(-((np.linalg.norm(p - [0.031, 0.031, 0.031], axis=1) / 0.025) ** 2))
    return (plateau + peak).astype(np.float32)


def test_near_misses_keep_a_part_thinner_than_a_cell():
    e = Extractor(faint_blob)
    dense = e.dense(64)
    assert (dense.values > 0.5).sum() > 10  # the peak is there at 64^3 ...
    legacy = e.coarse_to_fine(64, base=16, margin=1)
    assert (legacy.values > 0.5).sum() == 0  # ... but no coarse corner straddles 0.5: lost
    near = e.coarse_to_fine(64, base=16, margin=0, band=0.15, gap=1)
    a, b = dense.values > 0.5, near.values > 0.5
    assert (a & b).sum() / (a | b).sum() > 0.99
    assert near.evaluated < dense.evaluated / 2


def test_band_gap_skips_the_slope_next_to_a_found_surface():
    e = Extractor(ball_and_plate)
    dense = e.dense(128)
    no_gap = e.coarse_to_fine(128, base=16, margin=0, band=0.15, gap=0)
    gap = e.coarse_to_fine(128, base=16, margin=0, band=0.15, gap=1)
    for c in (no_gap, gap):
        a, b = dense.values > 0.5, c.values > 0.5
        assert (a & b).sum() / (a | b).sum() > 0.999
    assert gap.evaluated < 0.9 * no_gap.evaluated
    with pytest.raises(ValueError, match="band needs one entry per refinement level"):
        e.coarse_to_fine(128, base=32, band=(0.1, 0.1, 0.1))


def test_mirror_extracts_the_mean_of_the_field_and_its_mirror_image():
    """A ball a little off the symmetry plane: mirrored, the field is the mean of the ball and its
    image, exactly symmetric; a part on one side only reads 0.5 at most and is gone."""
    def ball(p, cx=0.05, r0=0.15):
        r = np.linalg.norm(p - [cx, 0.0, 0.0], axis=1)
        return (1 / (1 + np.exp(-(r0 - r) * 80))).astype(np.float32)

    def flip(x):
        return x * np.float32([-1, 1, 1])

    mirror = Extractor(ball, mirror="mean")
    dense = mirror.dense(64)
    p = corner_points(64).reshape(-1, 3)
    np.testing.assert_allclose(dense.values.ravel(), (ball(p) + ball(flip(p))) / 2, atol=1e-6)
    c2f = mirror.coarse_to_fine(128, base=16, band=0.3)
    np.testing.assert_array_equal(c2f.values, c2f.values[::-1])  # exactly symmetric
    ref = Extractor(lambda x: (ball(x) + ball(flip(x))) / 2).dense(128).values
    assert np.abs(c2f.values - ref)[np.abs(ref - 0.5) < 0.2].max() < 1e-5  # exact near the surface
    inside = c2f.values > 0.5
    plain = Extractor(ball).coarse_to_fine(128, base=16, band=0.3).values > 0.5
    assert 0 < inside.sum() < plain.sum()  # the lens where the ball and its image overlap
    assert inside[:64].sum() == inside[65:].sum()
    one_side = Extractor(lambda x: ball(x, cx=0.3, r0=0.1), mirror="mean").coarse_to_fine(128, base=16)
    assert one_side.values.max() <= 0.5
    # a symmetric field's refinement asks for no more points mirrored than plain
    def sym(x):
        return (ball(x) + ball(flip(x))) / 2

    assert Extractor(sym, mirror="mean").coarse_to_fine(128, base=16, band=0.3).evaluated == \
        Extractor(sym).coarse_to_fine(128, base=16, band=0.3).evaluated
    with pytest.raises(ValueError, match="mirror"):
        Extractor(ball, mirror="max")


def test_a_resolution_below_the_base_grid_is_refused_not_answered_at_the_base():
    """``res`` must be ``base`` times a power of two: 16 with a 32^3 base was answered with a 32^3 grid."""
    with pytest.raises(ValueError, match="power of two"):
        Extractor(ball_and_plate).coarse_to_fine(16, base=32)
    assert Extractor(ball_and_plate).coarse_to_fine(32, base=32).resolution == 32


def test_whole_scale_is_where_a_shape_reaches_the_feature_cube():
    from model.extract import whole_scale

    v = np.array([[-0.25, 0.0, 0.1], [0.2, -0.1, 0.0]])
    assert whole_scale(v, 1.0) == pytest.approx(2.0)  # 0.25 from the centre: twice as large reaches 0.5
    assert whole_scale(v, 1.5) == pytest.approx(3.0)  # made at scale 1.5 already
    assert whole_scale(np.zeros((0, 3)), 1.0) is None
