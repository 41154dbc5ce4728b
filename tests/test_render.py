import numpy as np
import trimesh

from model.cameras import BG_DEPTH, View
from model.lines import sketch_lines, sketch_of
from model.render import Renderer, render


def test_unit_cube_front_view_depth_and_silhouette():
    cube = trimesh.creation.box(extents=(0.5, 0.5, 0.5))  # spans [-0.25, 0.25]^3
    m = render(cube, View(0, 0))
    # the silhouette is the central 128 x 128 pixels: [-0.25, 0.25] of the [-0.5, 0.5] image
    assert m.mask.sum() == 128 * 128
    assert m.mask[64:192, 64:192].all()
    # front face at z = 0.25 -> depth 0.25; back face at z = -0.25 -> depth 0.75
    np.testing.assert_allclose(m.depth[m.mask], 0.25, atol=1e-5)
    np.testing.assert_allclose(m.back[m.mask], 0.75, atol=1e-5)
    assert (m.depth[~m.mask] == BG_DEPTH).all()
    np.testing.assert_allclose(m.normal[m.mask], np.tile([0.0, 0, 1], (128 * 128, 1)), atol=1e-6)


def test_unit_cube_at_45_degrees_azimuth():
    cube = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    m = render(cube, View(45, 0))
    # the cube's diagonal (0.5 * sqrt 2 wide) faces the camera; the nearest edge is at depth 0.5 - 0.25 sqrt 2
    width = m.mask[128].sum()
    assert abs(width - 0.5 * np.sqrt(2) * 256) <= 2
    np.testing.assert_allclose(m.depth[128, 127:129].min(), 0.5 - 0.25 * np.sqrt(2), atol=3e-3)
    # both visible faces have normals 45 degrees off the view axis, one to each side
    nx = m.normal[128][m.mask[128]][:, 0]
    assert (nx[:10] < -0.6).all() and (nx[-10:] > 0.6).all()


def test_sketch_has_silhouette_and_crease_lines():
    cube = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    m = Renderer(cube).render(View(30, 20))
    s = sketch_of(m)
    assert s.dtype == np.float32 and set(np.unique(s)) <= {0.0, 1.0}
    # every silhouette boundary pixel has a stroke within one pixel
    edge = m.mask ^ np.roll(m.mask, 1, axis=1)
    rr, cc = np.nonzero(edge)
    near = [s[max(r - 1, 0):r + 2, max(c - 2, 0):c + 2].max() for r, c in zip(rr, cc)]
    assert np.mean(near) > 0.95
    # flat faces are blank inside (lines are sparse), background far away is blank
    assert s.mean() < 0.1 and s[:20, :20].max() == 0


def test_empty_mesh_renders_background():
    m = render(trimesh.Trimesh(), View(0, 0))
    assert not m.mask.any() and (m.depth == BG_DEPTH).all()
    assert sketch_lines(m.depth, m.normal).max() == 0


def test_stroke_polylines_redraw_the_sketch():
    import cv2
    from scipy import ndimage

    from model.cameras import View
    from model.lines import sketch_of, stroke_polylines
    from model.render import Renderer
    from model.shapes import generate

    mesh, _ = generate("animal", 5)
    sk = sketch_of(Renderer(mesh).render(View(30, 15), back=False))
    polys = stroke_polylines(sk)
    assert len(polys) > 3 and all(p.shape[1] == 2 and 0 <= p.min() and p.max() <= 1 for p in polys)
    img = np.zeros(sk.shape, np.uint8)
    for p in polys:
        cv2.polylines(img, [np.round(p * 256 - 0.5).astype(np.int32)], False, 255, 2)
    a, b = sk > 0.5, img > 0
    assert (a & ndimage.binary_dilation(b)).sum() / a.sum() > 0.95  # every stroke is redrawn
    assert (b & ndimage.binary_dilation(a)).sum() / b.sum() > 0.95  # and nothing else
