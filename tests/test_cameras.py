import numpy as np
import pytest
import torch

from model import cameras as C
from model.cameras import View


def test_front_view_known_answers():
    # az 0, el 0: camera on +Z; +X is to the right, +Y up, nearest point has z = 0.5
    row, col, depth = C.project(np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5], [0, 0, -0.5]]), View(0, 0))
    np.testing.assert_allclose(col, [255.5, 127.5, 127.5, 127.5])
    np.testing.assert_allclose(row, [127.5, -0.5, 127.5, 127.5])
    np.testing.assert_allclose(depth, [0.5, 0.5, 0.0, 1.0])


def test_side_and_back_views():
    # az 90: the camera moved from +Z to +X, so +X is nearest and +Z appears on the left
    row, col, depth = C.project(np.array([[0.5, 0, 0], [0, 0, 0.5]]), View(90, 0))
    np.testing.assert_allclose(depth, [0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(col, [127.5, -0.5], atol=1e-9)
    # az 180: looking at the back; +X appears on the left, -Z is nearest
    row, col, depth = C.project(np.array([[0.5, 0, 0], [0, 0, -0.5]]), View(180, 0))
    np.testing.assert_allclose(col, [-0.5, 127.5], atol=1e-9)
    np.testing.assert_allclose(depth, [0.5, 0.0], atol=1e-12)


def test_elevation_45_looks_down():
    s = np.sqrt(0.5)
    # the point on the camera's axis above-front is nearest; the top of the object moves up in the image
    row, col, depth = C.project(np.array([[0, 0.5 * s, 0.5 * s], [0, 0.5, 0]]), View(0, 45))
    np.testing.assert_allclose(depth[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(row[0], 127.5, atol=1e-9)
    assert row[1] < 127.5 and depth[1] < 0.5  # seen from above, +Y is up in the image and nearer


@pytest.mark.parametrize("view", [View(0, 0), View(37, -15), View(215, 45), View(359, 30)])
def test_frames_orthonormal_and_round_trip(view):
    f = C.camera_frame(view)
    np.testing.assert_allclose(f @ f.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(f) > 0  # right-handed
    p = np.random.default_rng(0).uniform(-0.5, 0.5, (100, 3))
    back = C.unproject(*C.project(p, view), view)
    np.testing.assert_allclose(back, p, atol=1e-12)


def test_torch_projection_matches_numpy():
    views = [View(30, 15), View(200, -10)]
    p = np.random.default_rng(1).uniform(-0.5, 0.5, (50, 3)).astype(np.float32)
    uv, d = C.project_torch(torch.from_numpy(p), C.frames_tensor(views))
    for b, v in enumerate(views):
        row, col, depth = C.project(p, v)
        # grid_sample with align_corners=False: u = (2 col + 1) / W - 1
        np.testing.assert_allclose(uv[b, :, 0].numpy(), (2 * col + 1) / C.IMG - 1, atol=1e-5)
        np.testing.assert_allclose(uv[b, :, 1].numpy(), (2 * row + 1) / C.IMG - 1, atol=1e-5)
        np.testing.assert_allclose(d[b].numpy(), depth, atol=1e-6)


def test_training_views_and_nearest_index():
    views = C.training_views()
    assert len(views) == 120 and len(set(views)) == 120
    for i, v in enumerate(views):
        assert C.view_index(v) == i
    assert views[C.view_index(View(367, 40))] == View(0, 45)


def test_grid_points_layout():
    g = C.grid_points(4)
    assert g.shape == (4, 4, 4, 3)
    np.testing.assert_allclose(g[0, 0, 0], [-0.375, -0.375, -0.375])
    np.testing.assert_allclose(g[3, 2, 1], [-0.125, 0.125, 0.375])  # [k, j, i] holds (x_i, y_j, z_k)
    # grid_sample at 2p of a (Z, Y, X) volume returns the cell value exactly
    vol = torch.arange(64, dtype=torch.float32).reshape(1, 1, 4, 4, 4)
    q = torch.from_numpy(C.to_grid_sample_coords(g)).reshape(1, 1, 1, -1, 3)
    out = torch.nn.functional.grid_sample(vol, q, align_corners=False).flatten()
    np.testing.assert_allclose(out.numpy(), vol.flatten().numpy())


def test_normals_from_depth_match_rendered_normals():
    import trimesh
    from scipy import ndimage

    from model.render import render

    maps = render(trimesh.creation.icosphere(4, 0.3), View(30, 20))
    n = C.normals_from_depth(torch.from_numpy(maps.depth)[None, None])[0].permute(1, 2, 0).numpy()
    inner = ndimage.binary_erosion(maps.mask, iterations=3)
    cos = (n * maps.normal).sum(-1)[inner]
    assert cos.mean() > 0.999 and cos.min() > 0.99
    # a plane tilted so depth grows to the right faces right (+x)
    ramp = torch.linspace(0.2, 0.6, 256).view(1, 1, 1, 256).expand(1, 1, 256, 256)
    n = C.normals_from_depth(ramp)[0, :, 128, 128]
    # slope: depth rises 0.4 over the image width 1, so n ~ (0.4, 0, 1) normalized
    np.testing.assert_allclose(n.numpy(), np.array([0.4, 0.0, 1.0]) / np.hypot(0.4, 1.0), atol=2e-3)


def test_mirrored_view_sees_the_mirror_image_flipped():
    """A point's mirror image about x = 0, seen from ``View.mirrored``, lands on the pixel column
    mirrored about the image's middle, at the same row and depth; ``mirror_image`` flips the columns."""
    from model.cameras import IMG, mirror_image, project

    rng = np.random.default_rng(3)
    p = rng.uniform(-0.4, 0.4, (200, 3))
    for view in (View(30, 15), View(300, 45), View(0, 0)):
        r, c, d = project(p, view)
        rm, cm, dm = project(p * [-1.0, 1.0, 1.0], view.mirrored())
        np.testing.assert_allclose(rm, r, atol=1e-9)
        np.testing.assert_allclose(cm, IMG - 1 - c, atol=1e-9)
        np.testing.assert_allclose(dm, d, atol=1e-9)
    img = np.arange(12.0).reshape(3, 4)
    np.testing.assert_array_equal(mirror_image(img), img[:, ::-1])
    assert mirror_image(img).flags["C_CONTIGUOUS"]
