import numpy as np
import trimesh

from model.metrics import chamfer_nc, evaluate_mesh, volume_iou


def test_identical_meshes_score_perfectly():
    s = trimesh.creation.icosphere(4, 0.3)
    m = evaluate_mesh(s, s, n=20_000)
    assert m["iou"] == 1.0
    assert m["cd"] < 1e-4 and m["nc"] > 0.99


def test_known_answers_for_offset_and_scaled_shapes():
    a = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
    b = a.copy()
    b.apply_translation((0.2, 0, 0))
    # overlap is half of each box: IoU = 0.5 / 1.5
    np.testing.assert_allclose(volume_iou(b, a, n=50_000), 1 / 3, atol=0.01)
    s1, s2 = trimesh.creation.icosphere(4, 0.2), trimesh.creation.icosphere(4, 0.25)
    cd, nc = chamfer_nc(s1, s2, n=20_000)
    np.testing.assert_allclose(cd, 0.05**2, rtol=0.1)  # concentric spheres: every distance is 0.05
    assert nc > 0.99  # normals still agree


def test_empty_prediction_is_finite_and_bad():
    ref = trimesh.creation.icosphere(3, 0.3)
    m = evaluate_mesh(trimesh.Trimesh(), ref, n=5_000)
    assert m["iou"] == 0.0 and m["nc"] == 0.0 and np.isfinite(m["cd"]) and m["cd"] > 0.01


def test_chamfer_terms_separate_missing_parts_from_stray_ones():
    """A prediction missing a part has a large completeness^2 and a zero accuracy^2; one with a
    stray part the other way round (scripts/cd_split.py reads them apart)."""
    from model.metrics import chamfer_terms

    body = trimesh.creation.box(extents=(0.3, 0.3, 0.3))
    leg = trimesh.creation.box(extents=(0.05, 0.3, 0.05))
    leg.apply_translation((0, -0.3, 0))
    whole = trimesh.util.concatenate([body, leg])
    missing = chamfer_terms(body, whole, n=20_000)
    stray = chamfer_terms(whole, body, n=20_000)
    assert missing["acc2"] < 1e-5 < 1e-3 < missing["comp2"]
    assert stray["comp2"] < 1e-5 < 1e-3 < stray["acc2"]
    cd, nc = chamfer_nc(body, whole, n=20_000)
    np.testing.assert_allclose(cd, 0.5 * (missing["acc2"] + missing["comp2"]))
    assert nc == missing["nc"]


def _square(angle_deg=0.0, offset=0.0, flip=False):
    """A 0.4 x 0.4 square in the xy plane (normal +z; -z if ``flip``), tilted by ``angle_deg``
    about the x axis, then moved ``offset`` along z."""
    v = np.array([[-0.2, -0.2, 0], [0.2, -0.2, 0], [0.2, 0.2, 0], [-0.2, 0.2, 0]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    m = trimesh.Trimesh(v, f[:, ::-1] if flip else f, process=False)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.radians(angle_deg), (1, 0, 0)))
    m.apply_translation((0, 0, offset))
    return m


def test_chamfer_and_normal_consistency_known_answers_on_planes():
    """Chamfer-L2 is the mean of the two mean *squared* distances; NC the mean of |n_p . n_q|,
    so flipped normals still agree and a tilt by t scores cos(t)."""
    from model.metrics import chamfer_terms

    h = 0.1  # two parallel squares h apart: every nearest distance is about h
    t = chamfer_terms(_square(offset=h), _square(), n=20_000)
    np.testing.assert_allclose([t["acc2"], t["comp2"]], [h**2, h**2], rtol=0.02)
    cd, nc = chamfer_nc(_square(offset=h), _square(), n=20_000)
    np.testing.assert_allclose(cd, h**2, rtol=0.02)
    np.testing.assert_allclose(nc, 1.0, atol=1e-9)
    _, nc = chamfer_nc(_square(flip=True), _square(), n=20_000)
    np.testing.assert_allclose(nc, 1.0, atol=1e-9)  # the absolute dot product: orientation does not count
    _, nc = chamfer_nc(_square(angle_deg=60), _square(), n=20_000)
    np.testing.assert_allclose(nc, 0.5, atol=1e-6)  # |cos 60°| for every pair
