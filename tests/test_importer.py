"""Mesh import and watertighting (model/shapes/importer.py).

Small synthetic meshes only (the real validation meshes in ../shared/realval are never read by
tests); every watertighting runs at a resolution that keeps the whole file well under 30 s.
"""

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from model.cameras import View
from model.data.occupancy import inside
from model.render import Renderer
from model.shapes import importer
from model.shapes.importer import (
    OFFSET_VOXELS,
    SUPPORTED,
    MeshImportError,
    check_import,
    import_mesh,
    load_mesh_file,
    sphere_views,
    watertight,
)
from model.shapes.parts import normalize_mesh

RES = 96  # a bit coarser than the default 128, to keep the file fast
EPS = OFFSET_VOXELS / RES  # how far the watertight surface sits outside the input surface


def quad(corners):
    """Two triangles over four corners (in order), with their own vertices."""
    return trimesh.Trimesh(np.asarray(corners, float), [[0, 1, 2], [0, 2, 3]], process=False)


def cube_soup(half=0.5, inset=0.0):
    """A cube of side 2 * half as six separate quads, each shrunk by ``inset`` at its edges so no
    two quads share a vertex or an edge (an open polygon soup)."""
    h, a = half, half - inset
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            u, v = [i for i in range(3) if i != axis]
            c = []
            for du, dv in ((-a, -a), (a, -a), (a, a), (-a, a)):
                p = np.zeros(3)
                p[axis], p[u], p[v] = sign * h, du, dv
                c.append(p)
            faces.append(quad(c))
    return trimesh.util.concatenate(faces)


def surface_distance(points, mesh):
    return importer._SurfaceDistance(mesh, spacing=0.002)(points)


def test_cube_soup_becomes_a_watertight_cube():
    soup = normalize_mesh(cube_soup(inset=0.002))
    assert not soup.is_watertight and soup.body_count == 6
    side = 1 / np.sqrt(3)  # a cube with bounding-box diagonal 1
    wt = watertight(soup, resolution=RES)
    assert wt.is_watertight and wt.is_winding_consistent and wt.body_count == 1
    # the surface sits EPS outside the cube (edges rounded with radius EPS)
    np.testing.assert_allclose(wt.volume, (side + 2 * EPS) ** 3, rtol=0.02)
    d = surface_distance(wt.sample(2000, seed=0), trimesh.creation.box(extents=(side,) * 3))
    assert abs(d.mean() - EPS) < 0.3 / RES and d.max() < EPS + 0.7 / RES


def test_cube_soup_file_imports_with_the_volume_of_the_cube(tmp_path):
    path = tmp_path / "soup.obj"
    cube_soup(inset=0.002).export(path)
    mesh, info = import_mesh(path, resolution=64)
    side = 1 / np.sqrt(3)
    assert mesh.is_watertight and info["watertight_output"] and not info["watertight_input"]
    np.testing.assert_allclose(mesh.volume, side**3, rtol=0.03)  # renormalized: diagonal 1 again
    np.testing.assert_allclose(np.linalg.norm(np.ptp(mesh.vertices, axis=0)), 1.0, atol=1e-9)
    assert info["source_file"] == "soup.obj" and info["faces_in"] == 12 and info["faces_out"] > 1000
    assert info["components_out"] == 1 and info["resolution"] == 64


def test_two_overlapping_boxes_become_one_solid_of_their_union():
    a = trimesh.creation.box(extents=(0.6, 0.2, 0.2))
    b = trimesh.creation.box(extents=(0.2, 0.6, 0.2))
    b.apply_translation((0.1, 0.1, 0.0))
    two = trimesh.util.concatenate([a, b])  # two shells, each one's faces inside the other
    union = trimesh.boolean.union([a, b], engine="manifold")
    scale = 1.0 / np.linalg.norm(np.ptp(two.vertices, axis=0))
    two, union = normalize_mesh(two), normalize_mesh(union)
    np.testing.assert_allclose(union.volume, 0.04 * scale**3, rtol=1e-6)
    wt = watertight(two, resolution=RES)
    assert wt.is_watertight and wt.body_count == 1
    # volume of the union grown by EPS (first order: + EPS * area)
    np.testing.assert_allclose(wt.volume, union.volume + EPS * union.area, rtol=0.02)
    # no trace of the inner faces: every surface point is EPS from the union's surface
    d = surface_distance(wt.sample(3000, seed=1), union)
    assert d.max() < EPS + 0.7 / RES


def test_zero_thickness_sheet_survives_as_a_thin_slab():
    body = trimesh.creation.box(extents=(0.1, 0.1, 0.7))
    wing = quad([(-0.35, 0, -0.05), (0.35, 0, -0.05), (0.35, 0, 0.1), (-0.35, 0, 0.1)])
    mesh = normalize_mesh(trimesh.util.concatenate([body, wing]))
    wt = watertight(mesh, resolution=RES)
    assert wt.is_watertight and wt.body_count == 1
    # points on the wing's mid-plane, away from the body and the wing's rim, are inside the slab
    s = trimesh.sample.sample_surface(mesh, 20_000, seed=2)[0]
    lo, hi = mesh.bounds
    on_wing = np.abs(s[:, 1]) < 1e-9
    z0, z1 = s[on_wing, 2].min(), s[on_wing, 2].max()
    rim = 2.0 / RES  # marching cubes rounds the slab's rim off within a voxel or two
    on_wing &= (np.abs(s[:, 0]) > 0.1) & (np.abs(s[:, 0]) < hi[0] - rim)
    on_wing &= (s[:, 2] > z0 + rim) & (s[:, 2] < z1 - rim)
    assert on_wing.sum() > 500
    assert inside(wt, s[on_wing]).mean() > 0.99
    # and the slab is thin: about 2 EPS
    above = s[on_wing] + [0, 2 * EPS + 1.0 / RES, 0]
    assert inside(wt, above).mean() < 0.01


def test_a_shell_with_a_narrow_slit_is_filled_but_an_open_box_is_carved():
    box = trimesh.creation.box(extents=(0.6, 0.3, 0.3))
    top = box.faces[box.face_normals[:, 1] > 0.5]
    rest = trimesh.Trimesh(box.vertices, box.faces[box.face_normals[:, 1] < 0.5])
    x0, x1, z0, z1, y = -0.3, 0.3, -0.15, 0.15, 0.15
    g = 0.002  # a slit 0.002 wide along the top, far below a voxel
    slit = trimesh.util.concatenate(
        [
            quad([(x0, y, z0), (x0, y, -g), (x1, y, -g), (x1, y, z0)]),
            quad([(x0, y, g), (x0, y, z1), (x1, y, z1), (x1, y, g)]),
        ]
    )
    assert len(top) == 2
    shell = normalize_mesh(trimesh.util.concatenate([rest, slit]))
    full = float(normalize_mesh(box).volume)
    assert watertight(shell, resolution=64).volume > full
    # the same box with its top wide open: seen from above, the inside is free space
    cup = watertight(normalize_mesh(rest), resolution=64)
    assert cup.is_watertight and cup.volume < 0.3 * full


def test_z_up_input_is_turned_y_up_with_its_front_to_plus_z(tmp_path):
    tall = trimesh.creation.box(extents=(0.3, 0.4, 1.0))  # tall along Z
    nose = trimesh.creation.box(extents=(0.1, 0.2, 0.1))
    nose.apply_translation((0.0, -0.3, -0.45))  # the front of a Z-up model faces -Y
    path = tmp_path / "zup.stl"
    trimesh.util.concatenate([tall, nose]).export(path)
    y_up = load_mesh_file(path, up="y")
    assert np.argmax(np.ptp(y_up.vertices, axis=0)) == 2  # left as it is: tall along Z
    m = load_mesh_file(path, up="z")
    ext = np.ptp(m.vertices, axis=0)
    assert np.argmax(ext) == 1  # the tall axis is now Y
    np.testing.assert_allclose(np.sort(ext) / ext.max(), np.sort([0.3, 0.6, 1.0]), atol=1e-6)
    lo, hi = m.bounds
    tip = m.vertices[m.vertices[:, 2] > hi[2] - 1e-6]
    assert len(tip) == 4 and np.ptp(tip[:, 0]) < 0.11 * ext.max()  # the nose is the front (+Z) ...
    assert (tip[:, 1] < lo[1] + 0.1 * ext.max() + 1e-6).all()  # ... at the bottom
    np.testing.assert_allclose(np.linalg.norm(ext), 1.0)
    with pytest.raises(MeshImportError, match="up axis"):
        load_mesh_file(path, up="x")


@pytest.mark.parametrize("ext", SUPPORTED)
def test_every_supported_format_loads(tmp_path, ext):
    box = trimesh.creation.box(extents=(0.4, 0.8, 0.5))
    box.apply_translation((3.0, -1.0, 2.0))
    path = tmp_path / f"box{ext}"
    box.export(path)
    m = load_mesh_file(path)
    assert len(m.faces) == 12 and m.is_watertight
    np.testing.assert_allclose(m.bounds.mean(0), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(np.ptp(m.vertices, axis=0)), 1.0, atol=1e-6)


def test_scene_files_are_concatenated(tmp_path):
    a = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    b = trimesh.creation.icosphere(subdivisions=1, radius=0.1)
    b.apply_translation((1.0, 0, 0))
    scene = trimesh.Scene({"a": a, "b": b})
    path = tmp_path / "scene.obj"
    scene.export(path)
    m = load_mesh_file(path)
    assert len(m.faces) == len(a.faces) + len(b.faces) and m.body_count == 2


@pytest.mark.parametrize(
    "name, content, reason",
    [
        ("model.glb", b"glTF", "unsupported file type"),
        ("model", b"v 0 0 0\n", "unsupported file type"),
        ("empty.obj", b"", "empty"),
        ("garbage.ply", b"hello, this is not a mesh\n", "could not read"),
        ("garbage.off", b"hello, this is not a mesh\n", "could not read"),
        ("garbage.stl", b"hello, this is not a mesh\n", "no faces"),
        ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("line.obj", b"v 0 0 0\nv 1 1 1\nv 2 2 2\nv 3 3 3\nf 1 2 3\nf 2 3 4\n", "degenerate"),
        ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n", "flat"),
    ],
)
def test_bad_files_raise_with_a_reason(tmp_path, name, content, reason):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(MeshImportError, match=reason) as e:
        load_mesh_file(path)
    assert name in str(e.value)  # the message names the file
    assert isinstance(e.value, ValueError)


def test_missing_file():
    with pytest.raises(MeshImportError, match="no such file"):
        import_mesh("/nonexistent/chair.obj")


def test_sphere_views_cover_above_and_below():
    views = sphere_views(100)
    assert len(views) == 100 and len(set(views)) == 100
    el = np.array([v.elevation for v in views])
    assert (el < 0).sum() == 50 and el.min() < -80 and el.max() > 80


def test_depth_caster_matches_the_renderer():
    mesh = normalize_mesh(trimesh.creation.icosphere(subdivisions=3, radius=0.3))
    caster = importer._DepthCaster(mesh, 128)
    for view in (View(0, 0), View(37, -60), View(200, 85)):
        ref = Renderer(mesh, 128).render(view, back=False).depth
        np.testing.assert_allclose(caster.depth(view), ref, atol=2e-5)


def test_check_import_figures(tmp_path):
    path = tmp_path / "cross.ply"
    a = trimesh.creation.box(extents=(0.6, 0.2, 0.2))
    b = trimesh.creation.box(extents=(0.2, 0.6, 0.2))
    trimesh.util.concatenate([a, b]).export(path)
    r = check_import(path, resolution=64, n_points=20_000, n_surface=5_000, surface_spacing=0.004)
    assert r["watertight_output"] and r["components_out"] == 1
    assert r["iou_sign"] >= 0.99 and r["iou_parity"] >= 0.99 and r["iou_grid"] >= 0.98
    assert abs(r["dist_mean"] - OFFSET_VOXELS / 64) < 0.002 and r["dist_p95"] <= 0.012
    assert r["cover_frac"] < 1.0 and r["lost_frac"] == 0.0  # inner faces gone, nothing else


def test_float32_projection_matches_the_camera_module():
    from model.cameras import project

    p = np.random.default_rng(3).uniform(-0.5, 0.5, (1000, 3)).astype(np.float32)
    for view in (View(0, 0), View(123, -40), View(300, 89)):
        for a, b in zip(importer._project32(np.ascontiguousarray(p.T), view, 384), project(p, view, 384)):
            np.testing.assert_allclose(a, b, atol=2e-4)


def test_a_file_name_that_is_not_utf8_loads(tmp_path):
    """A Latin-1 name from an old archive (st\\xfchl.obj, 'stühl') on Linux: the mesh is fine, but
    loading failed with "could not read the file as OBJ ('utf-8' codec can't encode ...)"."""
    path = Path(os.fsdecode(os.fsencode(str(tmp_path)) + b"/st\xfchl.obj"))
    try:
        trimesh.creation.box(extents=(0.4, 0.8, 0.5)).export(path)
    except (OSError, UnicodeError):  # pragma: no cover - a file system that stores only UTF-8 names
        pytest.skip("this file system does not take a non-UTF-8 name")
    m = load_mesh_file(path)
    assert len(m.faces) == 12 and m.is_watertight


@pytest.mark.parametrize("ext", [".obj", ".off"])
def test_a_text_mesh_saved_with_a_utf8_byte_order_mark_loads(tmp_path, ext):
    """Saved by a Windows editor with a byte-order mark: the first line was not read, and the OBJ
    failed with 'index 7 is out of bounds for axis 0 with size 7'."""
    path = tmp_path / f"box{ext}"
    trimesh.creation.box(extents=(0.4, 0.8, 0.5)).export(path)
    lines = [x for x in path.read_bytes().splitlines(True) if not x.startswith(b"#")]
    path.write_bytes(b"\xef\xbb\xbf" + b"".join(lines))  # the mark before the first vertex (or OFF)
    m = load_mesh_file(path)
    assert len(m.faces) == 12 and m.is_watertight


def ball_with(extra, subdivisions=3):
    """An icosphere of radius 0.5 at the origin, with ``extra`` (a mesh, or None) added."""
    ball = trimesh.creation.icosphere(subdivisions, 0.5)
    return ball if extra is None else trimesh.util.concatenate([ball, extra])


def stray_triangle(at, size=0.05):
    p = np.asarray(at, float)
    return trimesh.Trimesh([p, p + (size, 0, 0), p + (0, size, 0)], [[0, 1, 2]], process=False)


def test_far_outliers_finds_a_stray_triangle_and_a_broken_vertex_but_not_real_parts():
    """A stray triangle 30 ball diameters away, or one vertex with a broken coordinate that drags a needle
    out of the ball: normalization shrank the real shape to a speck (or a needle), without a word."""
    stray = importer.far_outliers(ball_with(stray_triangle((20.0, 25.0, 10.0))))
    assert stray["vertices"] == 3 and stray["faces"] == 1 and stray["area_frac"] < 1e-3
    assert 19 < stray["shrink"] < 21  # bounding-box diagonals: with it and without it
    ball = ball_with(None)
    v = np.array(ball.vertices)
    v[np.argmax(v[:, 1]), 1] = 4.0  # 3.5 diameters above the ball: its 6 faces make a needle
    needle = importer.far_outliers(trimesh.Trimesh(v, ball.faces))
    assert needle["vertices"] == 1 and needle["faces"] == 6 and needle["area_frac"] > 0.1  # no small part
    assert 2.6 < needle["shrink"] < 2.8
    # no finding: a clean ball, a box, two pieces side by side (scene file test), procedural shapes, a
    # stray triangle near the shape, a low-poly post (16 vertices) reaching far out of a dense ball
    assert importer.far_outliers(ball) is None
    assert importer.far_outliers(trimesh.creation.box(extents=(0.4, 0.8, 0.5))) is None
    assert importer.far_outliers(ball_with(stray_triangle((0.8, 0.0, 0.0)))) is None
    from model.shapes import generate

    for category in ("chair", "airplane"):
        assert importer.far_outliers(generate(category, 0)[0]) is None
    post = trimesh.creation.cylinder(radius=0.3, height=4.0, sections=8)
    post.apply_translation((0.0, 0.0, 2.3))
    assert importer.far_outliers(ball_with(post, subdivisions=5)) is None



def test_far_outliers_of_a_mesh_of_few_vertices_go_by_its_pieces():
    """A box-modelled stool (five 8-vertex blocks, 40 vertices): setting 4 vertices aside per side left no bulk
    box to measure from, so a stray triangle far away went unreported; its pieces show it."""
    seat = trimesh.creation.box((0.5, 0.05, 0.5))
    seat.apply_translation((0, 0.45, 0))
    legs = [trimesh.creation.box((0.05, 0.45, 0.05)).apply_translation((x, 0.2, z))
            for x in (-0.2, 0.2) for z in (-0.2, 0.2)]
    stool = trimesh.util.concatenate([seat, *legs])
    assert importer.far_outliers(stool) is None  # separate blocks side by side: no finding
    found = importer.far_outliers(trimesh.util.concatenate([stool, stray_triangle((6.0, 5.0, 4.0))]))
    assert found is not None and found["vertices"] == 3 and found["faces"] == 1, found
    assert found["shrink"] > 10
    block = trimesh.creation.box((0.5, 0.3, 0.4))  # 8 vertices and a stray: 11 vertices in all
    assert importer.far_outliers(trimesh.util.concatenate([block, stray_triangle((5.0, 5.0, 5.0))]))["faces"] == 1
    near = trimesh.util.concatenate([stool, stray_triangle((0.5, 0.3, 0.0))])  # a stray beside the stool
    assert importer.far_outliers(near) is None


def test_import_warns_of_far_outliers_or_refuses_them_before_the_work(tmp_path):
    path = tmp_path / "ball_and_stray.obj"
    ball_with(stray_triangle((20.0, 25.0, 10.0))).export(path)
    with pytest.raises(MeshImportError, match="--keep-outliers") as e:
        import_mesh(path, resolution=32, outliers="refuse")
    msg = str(e.value)
    assert msg.startswith("ball_and_stray.obj: 3 vertices lie far outside the rest of the mesh (used by 1 face,")
    assert "times too small" in msg and "delete them in a mesh editor" in msg
    mesh, info = import_mesh(path, resolution=32)  # default: imported as it is, with the warning
    assert mesh.is_watertight and len(info["warnings"]) == 1
    assert info["warnings"][0].startswith("ball_and_stray.obj: 3 vertices") and "--keep" not in info["warnings"][0]
    clean = tmp_path / "ball.obj"
    ball_with(None).export(clean)
    assert import_mesh(clean, resolution=32, outliers="refuse")[1]["warnings"] == []
    # "drop" (the app's File > Open mesh): the stray left out, the ball at its own size, and said
    ball, _ = import_mesh(clean, resolution=32, outliers="drop")
    dropped, info = import_mesh(path, resolution=32, outliers="drop")
    assert len(info["warnings"]) == 1 and "left out" in info["warnings"][0] and "3 vertices" in info["warnings"][0]
    np.testing.assert_allclose(dropped.extents, ball.extents, atol=0.02)
    with pytest.raises(ValueError, match="outliers"):
        import_mesh(clean, resolution=32, outliers="cut")


def test_should_stop_stops_the_import_between_its_stages(tmp_path):
    """File > Open mesh's Cancel: a 1.3M-face file took 28 s to read and watertight, and Cancel only stopped the
    fit after it. ``should_stop`` is asked from reading the file through the watertighting's views and distance
    chunks; True raises ImportCancelled at the next check, without working on."""
    path = tmp_path / "cube.obj"
    cube_soup().export(path)
    asked = []

    def stop_at(n):
        def should_stop():
            asked.append(n)
            return len(asked) >= n
        return should_stop

    with pytest.raises(importer.ImportCancelled):
        import_mesh(path, resolution=32, should_stop=stop_at(1))  # before the file is read
    assert len(asked) == 1
    for n in (3, 6, 40):  # in the carving's views, and further on
        asked.clear()
        with pytest.raises(importer.ImportCancelled):
            import_mesh(path, resolution=32, should_stop=stop_at(n))
        assert len(asked) == n  # stopped at the check that said so
    asked.clear()
    mesh, _ = import_mesh(path, resolution=32, should_stop=lambda: asked.append(0) or False)
    assert mesh.is_watertight and len(asked) > 100  # asked all along (the 100 views among them), never stopped


def _box_obj(extra_vertices="", extra_faces="", scale=1.0) -> str:
    b = trimesh.creation.box((0.6, 1.0, 0.4))
    v = "\n".join(f"v {float(x) * scale!r} {float(y) * scale!r} {float(z) * scale!r}" for x, y, z in b.vertices)
    f = "\n".join(f"f {a + 1} {c + 1} {d + 1}" for a, c, d in b.faces)
    return f"{v}\n{extra_vertices}{f}\n{extra_faces}"


def test_faces_on_a_nan_vertex_are_left_out_with_a_warning(tmp_path):
    """One face on a vertex with a NaN coordinate (a broken export) refused the whole file ("non-finite vertex
    coordinates"); the faces using such vertices are left out, and the import says so. A file of nothing else is
    still refused."""
    path = tmp_path / "broken_vertex.obj"
    path.write_text(_box_obj("v nan 0 0\nv 0 inf 0\n", "f 1 2 9\nf 2 3 10\n"))
    mesh, info = import_mesh(path, resolution=32)
    assert mesh.is_watertight and info["source_height"] == pytest.approx(1.0)
    assert any("2 faces on 2 vertices with broken coordinates (NaN or infinite)" in w and "left out" in w
               for w in info["warnings"]), info["warnings"]
    assert len(load_mesh_file(path).faces) == 12  # the box's own faces
    only = tmp_path / "only_nan.obj"
    only.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MeshImportError, match="non-finite"):
        load_mesh_file(only)


@pytest.mark.parametrize("scale", [1e-12, 1e12])
def test_a_mesh_in_very_small_or_large_units_loads(tmp_path, scale):
    """A box at 1e-12 (merged into one point by trimesh's fixed merging tolerance) or 1e12 (whose merging overflowed)
    was refused as "every face has zero area"; vertices are merged at the mesh's own scale."""
    path = tmp_path / "box.obj"
    path.write_text(_box_obj(scale=scale))
    mesh, info = import_mesh(path, resolution=32)
    assert mesh.is_watertight and info["source_height"] == pytest.approx(scale, rel=1e-6)


def test_a_file_of_points_only_says_it_is_a_point_cloud(tmp_path):
    """An OBJ of vertices alone was "no faces found (not a valid OBJ file, or it holds no triangles)", as if broken."""
    path = tmp_path / "scan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n")
    with pytest.raises(MeshImportError, match="only 4 points: a point cloud, not a mesh"):
        load_mesh_file(path)


def test_a_ply_with_a_long_header_is_still_a_mesh(tmp_path):
    """A PLY whose header (many comments) ran past its first 4 KB read as a point cloud: dropped on the window it
    went to Load point cloud, and File > Open mesh refused it."""
    path = tmp_path / "commented.ply"
    trimesh.creation.box((0.5, 0.3, 0.4)).export(path, encoding="ascii")
    text = path.read_bytes()
    magic, fmt, rest = text.split(b"\n", 2)
    path.write_bytes(magic + b"\n" + fmt + b"\n" + b"comment made by a scanner\n" * 400 + rest)
    assert importer.ply_has_faces(path)
    assert len(load_mesh_file(path).faces) == 12
