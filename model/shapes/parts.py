"""Watertight primitives and the union that turns a list of them into one watertight mesh.

Every procedural generator builds its shape from these parts and finishes with ``assemble``,
which unions them (manifold3d) and normalizes the result into the canonical frame (bounding-box
centre at the origin, bounding-box diagonal = 1, so the shape fits in the sphere of radius 0.5);
``carve`` subtracts cutters (eye sockets, nostrils) from a union first. Units before
normalization are arbitrary; generators work in roughly metres-like proportions.
"""

from __future__ import annotations

import numpy as np
import trimesh


def box(size, center=(0, 0, 0), rotation=None) -> trimesh.Trimesh:
    """Axis-aligned box of ``size`` (x, y, z) at ``center``; ``rotation`` is an optional (3, 3)."""
    m = trimesh.creation.box(extents=np.maximum(np.asarray(size, float), 1e-4))
    return _place(m, center, rotation)


def rounded_box(size, radius, center=(0, 0, 0), rotation=None, sections=6) -> trimesh.Trimesh:
    """Box with rounded vertical edges (a rounded rectangle in x-z, extruded along y)."""
    sx, sy, sz = (float(s) for s in size)
    r = float(min(radius, sx / 2 - 1e-4, sz / 2 - 1e-4))
    if r <= 1e-4:
        return box(size, center, rotation)
    pts = []
    for cx, cz, a0 in ((sx / 2 - r, sz / 2 - r, 0), (-sx / 2 + r, sz / 2 - r, 90),
                       (-sx / 2 + r, -sz / 2 + r, 180), (sx / 2 - r, -sz / 2 + r, 270)):
        for t in np.linspace(np.radians(a0), np.radians(a0 + 90), sections):
            pts.append((cx + r * np.cos(t), cz + r * np.sin(t)))
    return prism(np.array(pts), sy, center, rotation)


def prism(polygon_xz, height, center=(0, 0, 0), rotation=None) -> trimesh.Trimesh:
    """Extrude a convex or simple polygon given in the x-z plane (counter-clockwise seen from +y)
    along y by ``height``, centred on ``center``."""
    poly = np.asarray(polygon_xz, float)
    n = len(poly)
    bottom = np.column_stack([poly[:, 0], np.full(n, -height / 2), poly[:, 1]])
    top = bottom + [0, height, 0]
    return _place(_loft_rings([bottom, top]), center, rotation)


def cylinder(radius, p0, p1, sections=16) -> trimesh.Trimesh:
    """Cylinder of ``radius`` from point ``p0`` to point ``p1``."""
    return frustum(radius, radius, p0, p1, sections)


def frustum(r0, r1, p0, p1, sections=16) -> trimesh.Trimesh:
    """Truncated cone from ``p0`` (radius r0) to ``p1`` (radius r1)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return tube([p0, p1], [r0, r1], sections=sections)


def ellipsoid(radii, center=(0, 0, 0), rotation=None, subdivisions=3) -> trimesh.Trimesh:
    """Ellipsoid with semi-axes ``radii`` (x, y, z)."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    m.apply_scale(np.maximum(np.asarray(radii, float), 1e-4))
    return _place(m, center, rotation)


def sphere(radius, center=(0, 0, 0), subdivisions=2) -> trimesh.Trimesh:
    return ellipsoid((radius, radius, radius), center, None, subdivisions)


def tube(path, radii, sections=12, closed_ends=True) -> trimesh.Trimesh:
    """Sweep a circle along a polyline ``path`` (K, 3) with per-point ``radii`` (K,) or a scalar.

    The frames are parallel-transported, so curved paths (bent legs, cantilever frames, armrest
    loops) do not twist.
    """
    path = np.asarray(path, float)
    radii = np.broadcast_to(np.asarray(radii, float), (len(path),))
    t = np.gradient(path, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True) + 1e-12
    ref = np.array([0, 1, 0]) if abs(t[0][1]) < 0.9 else np.array([1, 0, 0])
    n = np.cross(t[0], ref)
    n /= np.linalg.norm(n)
    rings = []
    ang = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    for i in range(len(path)):
        if i > 0:  # parallel transport of the normal
            n = n - np.dot(n, t[i]) * t[i]
            n /= np.linalg.norm(n) + 1e-12
        b = np.cross(t[i], n)
        rings.append(path[i] + radii[i] * (np.cos(ang)[:, None] * n + np.sin(ang)[:, None] * b))
    return _loft_rings(rings, closed_ends)


def loft(sections) -> trimesh.Trimesh:
    """Watertight skin through a list of closed cross-section rings, each (M, 3) with the same M
    and consistent orientation (e.g. fuselage stations, airfoil sections along a wing)."""
    return _loft_rings([np.asarray(s, float) for s in sections])


def airfoil(chord, thickness, m=24) -> np.ndarray:
    """(2m, 2) closed symmetric NACA-00xx-like airfoil outline in (x along chord, y thickness),
    leading edge at x = 0, counter-clockwise."""
    beta = np.linspace(0, np.pi, m)
    x = (1 - np.cos(beta)) / 2
    yt = 5 * thickness * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    yt = np.maximum(yt, 0.002)  # closed but not degenerate trailing edge
    upper = np.column_stack([x, yt])[::-1]
    lower = np.column_stack([x, -yt])[1:-1]
    return np.vstack([upper, lower]) * chord


def ring(profile_2d, origin, u_axis, v_axis) -> np.ndarray:
    """Embed a 2D outline (M, 2) into 3D as ``origin + x * u_axis + y * v_axis``."""
    p = np.asarray(profile_2d, float)
    return np.asarray(origin, float) + p[:, :1] * np.asarray(u_axis, float) + p[:, 1:2] * np.asarray(v_axis, float)


def rotation(axis, degrees) -> np.ndarray:
    """(3, 3) rotation about ``axis`` ('x', 'y', 'z' or a vector) by ``degrees``."""
    ax = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}.get(axis, axis) if isinstance(axis, str) else axis
    return trimesh.transformations.rotation_matrix(np.radians(degrees), ax)[:3, :3]


def mirror_x(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Mirror a part across the x = 0 plane (keeping outward normals)."""
    m = mesh.copy()
    m.apply_transform(np.diag([-1.0, 1, 1, 1]))
    m.invert() if m.volume < 0 else None
    return m


def assemble(parts, normalize: bool = True) -> trimesh.Trimesh:
    """Union watertight ``parts`` into one watertight mesh, then (by default) normalize it into
    the canonical frame. Raises ``ValueError`` if the result is not a non-empty watertight solid.

    The union runs in float64 with manifold3d's batch boolean (trimesh's wrapper rounds to
    float32, so vertices a hair apart collapse and pinch the surface). The result is accepted
    only if it stays watertight after ``merge_vertices`` (so a later ``process=True`` reload
    cannot pinch it), and specks under 0.05% of the volume, left where parts graze, are dropped.
    """
    mesh = _solid(_union(_manifolds(parts, "nothing to assemble")), "procedural assembly")
    return normalize_solid(mesh) if normalize else mesh


def carve(parts, cutters) -> trimesh.Trimesh:
    """The union of watertight ``parts`` minus the union of watertight ``cutters`` (eye sockets,
    nostrils), as one watertight mesh in the parts' own units (not normalized: pass it on to
    ``assemble`` with whatever is to be added afterwards). Same float64 manifold3d booleans and
    the same checks as ``assemble``; raises ``ValueError`` if the result is not a watertight solid."""
    import manifold3d as m3d

    body = _union(_manifolds(parts, "nothing to carve"))
    cut = [c for c in cutters if c is not None and len(c.faces)]
    if cut:
        body = m3d.Manifold.batch_boolean([body, _union(_manifolds(cut, "no cutters"))], m3d.OpType.Subtract)
    return _solid(body, "carving")


def _manifolds(parts, empty_message: str) -> list:
    """manifold3d solids (float64) of the non-empty trimesh ``parts``."""
    import manifold3d as m3d

    parts = [p for p in parts if p is not None and len(p.faces)]
    if not parts:
        raise ValueError(empty_message)
    ms = []
    for p in parts:
        if p.volume < 0:
            p.invert()
        m = m3d.Manifold(m3d.Mesh64(vert_properties=np.ascontiguousarray(p.vertices, np.float64),
                                    tri_verts=np.ascontiguousarray(p.faces, np.uint32)))
        if m.status() != m3d.Error.NoError or m.is_empty():
            raise ValueError(f"part is not a closed oriented manifold: {m.status()}")
        ms.append(m)
    return ms


def _union(ms):
    import manifold3d as m3d

    return m3d.Manifold.batch_boolean(ms, m3d.OpType.Add) if len(ms) > 1 else ms[0]


def _solid(u, what: str) -> trimesh.Trimesh:
    """A manifold3d result as a trimesh: vertices merged, specks dropped, checked watertight."""
    out = u.to_mesh64()
    mesh = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts, np.int64), process=False)
    mesh.merge_vertices()
    if mesh.body_count > 1:
        bodies = mesh.split(only_watertight=True)
        if bodies:
            vols = np.array([b.volume for b in bodies])
            keep = [b for b, v in zip(bodies, vols) if v > 5e-4 * vols.sum()]
            mesh = trimesh.util.concatenate(keep) if len(keep) > 1 else keep[0]
    if len(mesh.faces) == 0 or not mesh.is_watertight or not mesh.is_winding_consistent or mesh.volume <= 0:
        raise ValueError(f"{what} did not give a watertight solid")
    return mesh


def normalize_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Centre the bounding box at the origin and scale the bounding-box diagonal to 1 (the same
    normalization as ../shared/realval), so the mesh lies in the sphere of radius 0.5."""
    lo, hi = mesh.bounds
    m = mesh.copy()
    m.apply_translation(-(lo + hi) / 2)
    m.apply_scale(1.0 / np.linalg.norm(hi - lo))
    return m


def normalize_solid(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``normalize_mesh`` of an assembled solid, checked again: scaling moves vertices a hair
    apart into one rounding cell of ``merge_vertices``, so a normalized mesh can pinch on a
    ``process=True`` reload although the unnormalized one did not (chair seed 187). Raises
    ``ValueError`` then (the generators retry with their parts nudged)."""
    m = normalize_mesh(mesh)
    if not trimesh.Trimesh(m.vertices, m.faces, process=True).is_watertight:
        raise ValueError("the normalized solid pinches when its vertices are merged")
    return m


def _place(mesh, center, rot):
    if rot is not None:
        t = np.eye(4)
        t[:3, :3] = rot
        mesh.apply_transform(t)
    mesh.apply_translation(center)
    return mesh


def _loft_rings(rings, closed_ends: bool = True) -> trimesh.Trimesh:
    rings = [np.asarray(r, float) for r in rings]
    k, m = len(rings), len(rings[0])
    verts = np.vstack(rings)
    faces = []
    for i in range(k - 1):
        a, b = i * m, (i + 1) * m
        for j in range(m):
            j1 = (j + 1) % m
            faces.append((a + j, b + j, b + j1))
            faces.append((a + j, b + j1, a + j1))
    if closed_ends:
        c0, c1 = len(verts), len(verts) + 1
        verts = np.vstack([verts, rings[0].mean(0), rings[-1].mean(0)])
        for j in range(m):
            j1 = (j + 1) % m
            faces.append((c0, j, j1))
            b = (k - 1) * m
            faces.append((c1, b + j1, b + j))
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


class Draws:
    """Random draws of a generator, each recorded by name into ``params`` (the shape's info), and
    the growing list of parts. The generators subclass it (chair, animal)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.params: dict = {}
        self.parts: list[trimesh.Trimesh] = []

    def u(self, name, lo, hi):
        v = float(self.rng.uniform(lo, hi))
        self.params[name] = round(v, 4)
        return v

    def i(self, name, lo, hi):
        v = int(self.rng.integers(lo, hi + 1))
        self.params[name] = v
        return v

    def pick(self, name, options, weights=None):
        w = None if weights is None else np.asarray(weights, float) / np.sum(weights)
        v = options[int(self.rng.choice(len(options), p=w))]
        self.params[name] = v
        return v

    def flag(self, name, p):
        v = bool(self.rng.random() < p)
        self.params[name] = v
        return v

    def set(self, name, v):
        self.params[name] = round(float(v), 4) if isinstance(v, float) else v
        return v

    def add(self, *meshes):
        self.parts.extend(m for m in meshes if m is not None)


def subtype_for(seed: int, subtypes) -> str:
    """The sub-type a generator builds for ``seed`` when none is requested (uniform over
    ``subtypes``; chair and animal)."""
    return subtypes[int(np.random.default_rng([int(seed), 0]).integers(len(subtypes)))]
