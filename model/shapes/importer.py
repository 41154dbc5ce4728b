"""Real-mesh import and watertighting.

``import_mesh(path)`` reads an OBJ / OFF / PLY / STL file, turns it into the project's pose
(+Y up, front toward +Z, ../shared/DESIGN.md), makes it a watertight solid and normalizes it
(bounding-box centre at the origin, bounding-box diagonal 1, ``parts.normalize_mesh``), so a
downloaded web model can be used the same way as a procedural shape: occupancy labels
(``model.data.occupancy.inside``), renders, IoU. ``check_import(path)`` measures how well that
went (the figures the CLI reports).

Watertighting (``watertight``) follows the depth-fusion idea of the ShapeNet pipelines (Stutz &
Geiger's TSDF fusion, used for the paper's data), in a variant that keeps thin parts. It works
on the shape normalized to bounding-box diagonal 1, on a grid of spacing ``h = 1 / resolution``
covering the bounding box plus a margin (an internal ``[i, j, k]`` = (x, y, z) array, not the
project's 64^3 network grid):

1. **Visibility carving.** Front depth maps of the mesh (orthographic, ``image`` x ``image``
   pixels, rays from ``model.cameras.pixel_rays``, depths in its convention) from ``views``
   directions spread evenly over the whole sphere (a Fibonacci lattice, so the underside of a
   chair is seen as often as its top). A grid point is *free space* if ANY view sees it in front
   of the first surface hit, compared against the nearest of the 2x2 depth pixels around its
   projection (so a ray slipping past a thin part's silhouette carves nothing inside the part).
   Every other point is *solid*: inner faces, overlapping shells and gaps between the pieces of a
   polygon soup disappear, open surfaces are closed. As in every depth fusion, a concavity that
   no view sees into (a deep narrow slot, the inside of a cup seen from too few directions)
   becomes solid.
2. **Signed distance.** The unsigned distance from each grid point within a few voxels of the
   input surface (dense surface samples in a KD-tree, refined by the exact point-triangle
   distance to the faces of the nearest samples) gets the sign of step 1: ``f = -d`` on solid
   points, ``+d`` on free points; ``band`` (3 voxels) elsewhere.
3. **Clean-up on the grid.** Free space that is enclosed, or reaches the outside only through a
   mouth narrower than ``close_voxels`` (1: about 3 voxels including the offset) -- the interior
   of a fuselage with a slit along its belly, say -- is filled; solid pieces with less than
   ``min_component`` (1 %) of the volume (floating specks) are dropped. Free space is
   6-connected and solid 26-connected, so free space never leaks through a one-voxel sheet.
4. **Offset iso-surface.** Marching cubes (scikit-image) at ``f = offset``, 0.55 voxel above
   the input surface. Every grid cell crossed by a surface has a corner within half a voxel of
   it, so even a zero-thickness sheet (a wing or seat made of single faces) comes out as a closed
   slab at least 1.1 voxels thick, while the surface of thick parts moves out by only 0.55 voxel
   (0.0043 at resolution 128). The result is closed and manifold by construction.

At resolution 128 a mesh takes about 1.5 s of CPU time on one core (median of 32 real chairs
and airplanes, at most 2.5 s): about half for the 100 views of 384^2 rays (embree), most of
the rest for the distance field. Resolution 192 takes about 1.6x as long.

Up axis (``load_mesh_file(path, up)``): ``"y"`` means the file is already Y up (the project's
and most OBJ exporters' convention) and is not rotated; ``"z"`` means a CAD / Blender / 3ds Max
style file, Z up with its front toward -Y. It is rotated -90 degrees about X,
``(x, y, z) -> (x, z, -y)``: +Z becomes +Y, the -Y front becomes the +Z front, X is kept. A file
whose front faces another way has to be turned about Y afterwards; nothing here guesses it.
"""

from __future__ import annotations

import io
import logging
import math
import os
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from ..cameras import BG_DEPTH, View, camera_frame
from .parts import normalize_mesh

log = logging.getLogger(__name__)

SUPPORTED = (".obj", ".off", ".ply", ".stl")
UP_AXES = ("y", "z")

#: (3, 3) rotation taking a Z-up model (front toward -Y) to the project's pose (Y up, front +Z).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

DEFAULT_RESOLUTION = 128
DEFAULT_VIEWS = 100
DEFAULT_IMAGE = 384
OFFSET_VOXELS = 0.55
CLOSE_VOXELS = 1
BAND_VOXELS = 3.0
MIN_COMPONENT = 0.01
#: the end of ``import_mesh(outliers="refuse")``'s message (``data import`` has the option)
OUTLIER_ADVICE = ("import the file again, or import it without them with --drop-outliers, or as it is with "
                  "--keep-outliers")
FAR_FEW = 4  # ``far_outliers``: vertices always set aside per side; so few far ones are stray whatever their area


class MeshImportError(ValueError):
    """A mesh file could not be turned into a shape; the message says why, for a person."""


class ImportCancelled(Exception):
    """``import_mesh``'s ``should_stop`` asked it to stop (File > Open mesh's Cancel); nothing was made."""


def _check_stop(should_stop, where: str) -> None:
    if should_stop is not None and should_stop():
        raise ImportCancelled(f"the import was stopped {where}")


# --------------------------------------------------------------------------------------------
# loading


def load_mesh_file(path, up: str = "y", should_stop=None) -> trimesh.Trimesh:
    """Read ``path`` (one of ``SUPPORTED``) into one triangle mesh in the project's pose,
    normalized by ``parts.normalize_mesh`` (``read_mesh_file``: at the file's own size). Scenes with several objects are concatenated; the
    pieces' transforms are applied. ``up`` is the input's up axis, ``"y"`` or ``"z"`` (see the
    module docstring). Raises ``MeshImportError`` with a human reason on bad input (``ImportCancelled`` when
    ``should_stop()`` says so once the file is read)."""
    return normalize_mesh(read_mesh_file(path, up, should_stop))


def read_mesh_file(path, up: str = "y", should_stop=None) -> trimesh.Trimesh:
    """``load_mesh_file``'s mesh before it is normalized: in the project's pose, at the file's own size and place."""
    path = Path(path)
    up = str(up).lower()
    if up not in UP_AXES:
        raise MeshImportError(f"unknown up axis {up!r}: use one of {', '.join(UP_AXES)}")
    ext = path.suffix.lower()
    if ext not in SUPPORTED:
        raise MeshImportError(
            f"{path.name}: unsupported file type {ext or '(no extension)'!r}; "
            f"supported: {', '.join(SUPPORTED)}"
        )
    if not path.is_file():
        raise MeshImportError(f"{path.name}: {'a folder, not a file' if path.is_dir() else 'no such file'} ({path})")
    if path.stat().st_size == 0:
        raise MeshImportError(f"{path.name}: the file is empty")
    try:
        # from the bytes, not the path: trimesh names the geometry after the file and hashes
        # that name as UTF-8, which fails for a name that is not (a Latin-1 name on Linux)
        with open(path, "rb") as fh:
            raw = fh.read()
        if ext in (".obj", ".off"):  # text formats: drop a Windows editor's UTF-8 byte-order mark
            raw = raw.removeprefix(b"\xef\xbb\xbf")
        data = io.BytesIO(raw)
        resolver = trimesh.resolvers.FilePathResolver(str(path.parent))  # an OBJ's .mtl, textures
        loaded = trimesh.load(data, file_type=ext[1:], force="mesh", process=False, resolver=resolver)
    except Exception as e:  # trimesh raises many kinds of errors on broken files
        raise MeshImportError(f"{path.name}: could not read the file as {ext[1:].upper()} ({e})") from e
    _check_stop(should_stop, "after reading the file")
    if isinstance(loaded, trimesh.Trimesh) and not len(loaded.faces):  # forced into a mesh, a file of points is empty
        try:
            points = trimesh.load(io.BytesIO(raw), file_type=ext[1:], process=False)
        except Exception:
            points = None
        if isinstance(points, trimesh.PointCloud) and len(points.vertices):
            loaded = points
    mesh = _as_single_mesh(loaded, path.name, ext[1:].upper())
    if up == "z":
        t = np.eye(4)
        t[:3, :3] = Z_UP_TO_Y_UP
        mesh.apply_transform(t)
    return mesh


def ply_has_faces(path) -> bool:
    """Whether a PLY file declares faces (a mesh) rather than only vertices (a point cloud): its
    header's ``element face N`` with N > 0. An unreadable header reads as no faces."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
            while b"end_header" not in head and len(head) < (1 << 20):  # a header of many comments
                more = f.read(65536)
                if not more:
                    break
                head += more
    except OSError:
        return False
    for line in head.split(b"end_header")[0].splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == b"element" and parts[1] == b"face":
            try:
                return int(parts[2]) > 0
            except ValueError:
                return False
    return False


def _as_single_mesh(loaded, name: str, fmt: str = "mesh") -> trimesh.Trimesh:
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        loaded = trimesh.util.concatenate(geoms) if geoms else trimesh.Trimesh()
    if isinstance(loaded, trimesh.PointCloud):
        loaded = trimesh.Trimesh(loaded.vertices, np.zeros((0, 3), np.int64), process=False)  # said below
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshImportError(f"{name}: the file holds no triangles, only a {type(loaded).__name__}")
    v = np.asarray(loaded.vertices, np.float64)
    f = np.asarray(loaded.faces, np.int64).reshape(-1, 3)
    if len(f) == 0 and len(v):
        raise MeshImportError(f"{name}: no faces found, only {len(v)} points: a point cloud, not a mesh (a shape "
                              "needs faces)")
    if len(f) == 0 or len(v) == 0:
        raise MeshImportError(f"{name}: no faces found (not a valid {fmt} file, or it holds no triangles)")
    if f.min() < 0 or f.max() >= len(v):
        raise MeshImportError(f"{name}: faces refer to vertices the file does not have")
    broken = ~np.isfinite(v).all(axis=1)
    dropped = (0, 0)
    if broken.any():  # a broken export's NaN vertex: its faces are left out (the watertighting closes the hole)
        on = broken[f].any(axis=1)
        if on.all():
            raise MeshImportError(f"{name}: the mesh has non-finite vertex coordinates (NaN or inf) in every face")
        dropped = (int(on.sum()), int(np.unique(f[on][broken[f[on]]]).size))
        f = f[~on]
        v = np.where(broken[:, None], 0.0, v)  # unreferenced now (removed below)
    # vertices merged at the mesh's own scale: trimesh's fixed tolerance (1e-8) merged a mesh in tiny units into
    # one point, and its integer rounding overflowed for one in huge units
    used = v[np.unique(f)]
    centre = (used.min(0) + used.max(0)) / 2.0
    size = float(np.linalg.norm(np.ptp(used, axis=0)))
    k = size if np.isfinite(size) and size > 0 else 1.0
    mesh = trimesh.Trimesh((v - centre) / k, f, process=True)  # merges coincident vertices
    mesh.remove_unreferenced_vertices()
    mesh.vertices = np.asarray(mesh.vertices) * k + centre
    if dropped[0]:
        mesh.metadata["broken_faces"] = dropped
    diag0 = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    if not (mesh.area_faces > 1e-12 * diag0**2).any():
        raise MeshImportError(f"{name}: degenerate mesh, every face has zero area")
    pts = mesh.vertices - mesh.vertices.mean(0)
    diag = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    if diag <= 0:
        raise MeshImportError(f"{name}: degenerate mesh, all vertices coincide")
    sv = np.linalg.svd(pts / diag, compute_uv=False)
    if sv[1] < 1e-6 * math.sqrt(len(pts)):
        raise MeshImportError(f"{name}: degenerate mesh, all vertices lie on one line")
    if sv[2] < 1e-6 * math.sqrt(len(pts)):
        raise MeshImportError(f"{name}: flat mesh, all vertices lie in one plane; a shape needs volume")
    return mesh


def far_outliers(mesh: trimesh.Trimesh) -> dict | None:
    """A few vertices far outside the rest of ``mesh`` -- a stray triangle far away, a vertex with
    a broken coordinate that drags a needle out of the shape -- or ``None``. Normalization to
    bounding-box diagonal 1 would shrink the real shape to a small part of the unit cube.

    Two criteria, scale-free; either makes a finding:

    - by vertices (``_far_vertices``): the *bulk box* is the bounding box of the vertices left after
      setting aside, on each side of each axis, the ``t`` most extreme ones, ``t = max(4, 1 %`` of
      the vertices); *far* vertices lie farther from the bulk box than its own diagonal. A finding
      needs far vertices that are either at most ``FAR_FEW`` (4: a stray triangle or quad, one
      broken vertex however large the needle or fin its faces make) or whose faces (those using a
      far vertex) have an area of less than 1 % of the squared bounding-box diagonal: a real part
      reaching that far out of a small densely meshed bulk (a low-poly wing beside a detailed
      engine) has far more surface. Known false finding: a real part that far out with at most 4
      vertices of its own out there (one long box); ``data import --keep-outliers`` takes it.
    - by pieces (``_far_pieces``), for meshes of few vertices, where setting ``t`` aside per side
      leaves no bulk (a box-modelled chair of 8-vertex blocks): the bulk box is that of the largest
      connected pieces (faces joined by shared edges) that together hold 90 % of the surface; far pieces
      lie farther from it than its diagonal and have less than 1 % of the surface together.

    On the 32 real meshes of ../shared/realval (read Y up or Z up) neither fires (no vertex more than
    0.18 bulk diagonals outside the bulk box, no piece more than 0.058 outside its pieces' bulk box); on 1000 procedural airplanes and 150 chairs and
    animals each no vertex more than 0.49 (a low-poly wing tip; its faces have 15 % of the squared
    diagonal) and no piece out at all (``scripts/far_outlier_check.py``).

    Returns ``vertices`` and ``faces`` (the far ones and the faces using them), ``area_frac``
    (their share of the surface), ``shrink`` (bounding-box diagonal with them / without them:
    how many times smaller the shape comes out) and ``mask`` (the far vertices, a bool per vertex)."""
    v = np.asarray(mesh.vertices, np.float64)
    if len(v) < 4 or not len(mesh.faces):
        return None
    far = _far_vertices(mesh, v)
    if far is None:
        far = _far_pieces(mesh, v)
    if far is None:
        return None
    faces = far[np.asarray(mesh.faces)].any(axis=1)
    area = float(mesh.area_faces[faces].sum())
    full = float(np.linalg.norm(np.ptp(v, axis=0)))
    rest = float(np.linalg.norm(np.ptp(v[~far], axis=0)))
    return {"vertices": int(far.sum()), "faces": int(faces.sum()),
            "area_frac": area / max(float(mesh.area), 1e-300), "shrink": full / max(rest, 1e-300), "mask": far}


def box_gap(lo, hi, plo, phi) -> np.ndarray:
    """The distance from the box ``lo``-``hi`` of points ``plo``-``phi`` (boxes: (..., 3) corners, 0 inside or
    touching)."""
    return np.linalg.norm(np.maximum(lo - phi, 0.0) + np.maximum(plo - hi, 0.0), axis=-1)


def vertex_bulk(v: np.ndarray) -> tuple | None:
    """``far_outliers``'s vertex bulk box of the vertices ``v`` (N, 3): ``(lo, hi, diagonal)``, or None where
    setting the ``t`` most extreme aside per side leaves no box."""
    n = len(v)
    t = max(FAR_FEW, math.ceil(0.01 * n))
    if n <= 2 * t + 1:
        return None
    s = np.sort(v, axis=0)
    lo, hi = s[t], s[n - 1 - t]
    bulk = float(np.linalg.norm(hi - lo))
    return (lo, hi, bulk) if bulk > 0 else None


def piece_bulk(mesh: trimesh.Trimesh, v: np.ndarray) -> tuple | None:
    """``far_outliers``'s pieces of ``mesh`` (vertices ``v``) and their bulk box: ``(labels, area, plo, phi,
    lo, hi, diagonal)`` (each face's piece, each piece's area and box, the box of the largest pieces holding
    90 % of the surface), or None for a mesh of one piece or no area."""
    f = np.asarray(mesh.faces)
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(f))
    k = int(labels.max()) + 1
    if k < 2:
        return None
    area = np.bincount(labels, weights=mesh.area_faces, minlength=k)
    total = float(area.sum())
    if not total > 0:
        return None
    corners = v[f]  # (F, 3, 3)
    plo = np.full((k, 3), np.inf)
    phi = np.full((k, 3), -np.inf)
    np.minimum.at(plo, labels, corners.min(axis=1))
    np.maximum.at(phi, labels, corners.max(axis=1))
    order = np.argsort(-area, kind="stable")
    main = order[: int(np.searchsorted(np.cumsum(area[order]), 0.9 * total)) + 1]
    lo, hi = plo[main].min(axis=0), phi[main].max(axis=0)
    bulk = float(np.linalg.norm(hi - lo))
    return (labels, area, plo, phi, lo, hi, bulk) if bulk > 0 else None


def _far_vertices(mesh: trimesh.Trimesh, v: np.ndarray) -> np.ndarray | None:
    """``far_outliers``'s first criterion: a mask of the far vertices, or None."""
    box = vertex_bulk(v)
    if box is None:
        return None
    lo, hi, bulk = box
    far = box_gap(lo, hi, v, v) > bulk
    if not far.any():
        return None
    faces = far[np.asarray(mesh.faces)].any(axis=1)
    full = float(np.linalg.norm(np.ptp(v, axis=0)))
    if far.sum() > FAR_FEW and float(mesh.area_faces[faces].sum()) >= 0.01 * full**2:
        return None
    return far


def _far_pieces(mesh: trimesh.Trimesh, v: np.ndarray) -> np.ndarray | None:
    """``far_outliers``'s second criterion: a mask of the vertices of the far pieces, or None."""
    pieces = piece_bulk(mesh, v)
    if pieces is None:
        return None
    labels, area, plo, phi, lo, hi, bulk = pieces
    out = box_gap(lo, hi, plo, phi) > bulk
    if not out.any() or float(area[out].sum()) >= 0.01 * float(area.sum()):
        return None
    far = np.zeros(len(v), bool)
    far[np.asarray(mesh.faces)[out[labels]].ravel()] = True
    return far


def far_outlier_message(name: str, mesh: trimesh.Trimesh, advice: str = "import the file again",
                        far: dict | None = None) -> str | None:
    """What to tell the user about ``far_outliers(mesh)`` (or ``far``, found already) of the file
    ``name`` (``None`` when there are none), ending with what to do: delete them and ``advice``."""
    far = far_outliers(mesh) if far is None else far
    if far is None:
        return None
    k = far["vertices"]
    return (f"{name}: {_far_what(far)}; fitted into the unit cube together with {'it' if k == 1 else 'them'}, the "
            f"shape comes out {far['shrink']:.1f} times too small, its thin parts lost; delete "
            f"{'it' if k == 1 else 'them'} in a mesh editor and {advice}")


def _far_what(far: dict) -> str:
    k, f = far["vertices"], far["faces"]
    return (f"{k} {'vertex lies' if k == 1 else 'vertices lie'} far outside the rest of the mesh (used by "
            f"{f} face{'' if f == 1 else 's'}, {100 * far['area_frac']:.2g} % of its surface: a stray piece or a "
            f"broken coordinate?)")


def drop_far_outliers(mesh: trimesh.Trimesh, far: dict) -> trimesh.Trimesh:
    """``mesh`` without the far vertices of ``far`` (``far_outliers``) and the faces using them, normalized
    again (``parts.normalize_mesh``): the shape at its own size. A broken vertex's faces leave a hole,
    which the watertighting closes as it closes other small holes."""
    keep = ~far["mask"][np.asarray(mesh.faces)].any(axis=1)
    out = trimesh.Trimesh(mesh.vertices, np.asarray(mesh.faces)[keep], process=False)
    out.remove_unreferenced_vertices()
    return normalize_mesh(out)


# --------------------------------------------------------------------------------------------
# watertighting


def sphere_views(n: int = DEFAULT_VIEWS) -> list[View]:
    """``n`` views evenly spread over the whole sphere (a Fibonacci lattice): as many from below
    as from above, none exactly at a pole."""
    i = np.arange(n) + 0.5
    y = 1.0 - 2.0 * i / n  # elevation sine, uniform in (-1, 1)
    az = np.degrees(i * math.pi * (3.0 - math.sqrt(5.0))) % 360.0
    el = np.degrees(np.arcsin(y))
    return [View(float(a), float(e)) for a, e in zip(az, el)]


class _DepthCaster:
    """Front depth maps of one mesh (``model.cameras`` conventions: depth 0 nearest the camera,
    ``BG_DEPTH`` on background; the same maps as ``model.render.Renderer``, which a test
    checks). Uses embree directly when available, casting a single nearest-hit ray per pixel
    and only for the pixels inside the bounding rectangle of the mesh's projection; else falls
    back to ``model.render.Renderer``."""

    def __init__(self, mesh: trimesh.Trimesh, size: int):
        self.size = size
        self._scene = None
        self._xyz = np.ascontiguousarray(np.asarray(mesh.vertices).T, np.float32)
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            self._scene = rtcore_scene.EmbreeScene()
            TriangleMesh(self._scene, np.ascontiguousarray(mesh.triangles, np.float32))
        except Exception:  # pragma: no cover - embreex missing
            from ..render import Renderer

            log.warning("embreex is not available; watertighting falls back to the slow renderer")
            self._scene = None
            self._renderer = Renderer(mesh, size)

    def depth(self, view: View) -> np.ndarray:
        n = self.size
        if self._scene is None:  # pragma: no cover
            return self._renderer.render(view, back=False).depth
        out = np.full((n, n), BG_DEPTH, np.float32)
        row, col, _ = _project32(self._xyz, view, n)
        r0, r1 = max(int(np.floor(row.min())), 0), min(int(np.ceil(row.max())) + 1, n)
        c0, c1 = max(int(np.floor(col.min())), 0), min(int(np.ceil(col.max())) + 1, n)
        if r0 >= r1 or c0 >= c1:
            return out
        # rays through the pixel centres of rows r0..r1-1, columns c0..c1-1: the same rays as
        # cameras.pixel_rays (origins on the plane 1.0 from the origin toward the camera)
        right, up, back = camera_frame(view)
        x = ((np.arange(c0, c1) + 0.5) / n - 0.5)[None, :, None]
        y = (0.5 - (np.arange(r0, r1) + 0.5) / n)[:, None, None]
        origins = (x * right + y * up + back).reshape(-1, 3).astype(np.float32)
        dirs = np.ascontiguousarray(np.broadcast_to(-back, origins.shape), np.float32)
        t = self._scene.run(origins, dirs, output=1)["tfar"]
        d = np.where(np.isfinite(t) & (t < 1e30), t - 0.5, BG_DEPTH)  # origins 1.0 from origin
        out[r0:r1, c0:c1] = np.clip(d, 0.0, BG_DEPTH).reshape(r1 - r0, c1 - c0)
        return out


def _project32(xyz: np.ndarray, view: View, size: int):
    """``cameras.project`` for the many grid points of the carving loop: ``xyz`` is (3, N)
    float32 (coordinates as rows, which vectorizes better than a (N, 3) @ (3, 3) product);
    same frame (``cameras.camera_frame``), pixel and depth conventions -- a test checks they
    agree. Returns ``(row, col, depth)``, each (N,)."""
    f = camera_frame(view).astype(np.float32)
    x, y, z = xyz
    cx = x * f[0, 0] + y * f[0, 1] + z * f[0, 2]
    cy = x * f[1, 0] + y * f[1, 1] + z * f[1, 2]
    cz = x * f[2, 0] + y * f[2, 1] + z * f[2, 2]
    return (0.5 - cy) * size - 0.5, (cx + 0.5) * size - 0.5, 0.5 - cz


class _SurfaceDistance:
    """Unsigned distance to a triangle mesh: nearest dense surface samples (KD-tree), refined by
    the exact point-triangle distance to the faces those samples lie on."""

    def __init__(self, mesh: trimesh.Trimesh, spacing: float, max_samples: int = 600_000, seed: int = 0):
        n = int(np.clip(mesh.area / spacing**2, 20_000, max_samples))
        pts, fid = trimesh.sample.sample_surface(mesh, n, seed=seed)
        # make sure every face (also tiny ones) has a sample: add the face centroids (not of
        # zero-area faces, whose closest points are ill-defined; random samples miss them too)
        real = np.nonzero(mesh.area_faces > 1e-14)[0]
        self.points = np.vstack([pts, mesh.triangles_center[real]])
        self.faces = np.concatenate([fid, real])
        self.tri = np.asarray(mesh.triangles, np.float64)
        self.tree = cKDTree(self.points)

    def __call__(self, q: np.ndarray, upper: float = np.inf, k: int = 3, chunk: int = 200_000,
                 should_stop=None) -> np.ndarray:
        """(N,) distances of the (N, 3) points ``q``; values beyond ``upper`` come back as ``upper``
        (``should_stop``: asked before each chunk, True raises ``ImportCancelled``)."""
        q = np.asarray(q, np.float64)
        out = np.full(len(q), upper, np.float64)
        for s in range(0, len(q), chunk):
            _check_stop(should_stop, "in the distance field")
            p = q[s : s + chunk]
            d, idx = self.tree.query(
                p, k=k, distance_upper_bound=upper * 1.5 if np.isfinite(upper) else np.inf
            )
            d, idx = np.atleast_2d(d.T).T, np.atleast_2d(idx.T).T
            near = np.isfinite(d[:, 0])
            best = np.where(near, d[:, 0], upper)
            rows = np.nonzero(near)[0]
            for j in range(k):
                ok = np.isfinite(d[rows, j])
                r = rows[ok]
                if not len(r):
                    continue
                faces = self.faces[idx[r, j]]
                cp = trimesh.triangles.closest_point(self.tri[faces], p[r])
                best[r] = np.minimum(best[r], np.linalg.norm(cp - p[r], axis=1))
            out[s : s + chunk] = np.minimum(best, upper)
        return out


def closest_sign_inside(
    mesh: trimesh.Trimesh,
    points: np.ndarray,
    k: int = 8,
    spacing: float = 0.002,
    seed: int = 0,
    chunk: int = 100_000,
) -> np.ndarray:
    """(N,) bool: inside the closed ``mesh`` by the sign of the nearest surface point -- a
    labelling that casts no rays (the sign test of a signed distance field, Baerentzen & Aanaes
    2005). For each point the closest point on the candidate faces (those of its ``k`` nearest
    surface samples) is found exactly; the point is inside when it lies behind the
    angle-weighted pseudo-normal there: the face normal inside a face, the sum of the two face
    normals on an edge, the angle-weighted vertex normal at a vertex. Needs consistently
    outward-oriented faces."""
    sd = _SurfaceDistance(mesh, spacing=spacing, seed=seed)
    fn = np.asarray(mesh.face_normals, np.float64)
    vn = np.asarray(mesh.vertex_normals, np.float64)  # angle-weighted in trimesh
    en = np.zeros((len(mesh.edges_unique), 3))
    np.add.at(en, mesh.edges_unique_inverse, np.repeat(fn, 3, axis=0))
    face_edges = np.asarray(mesh.faces_unique_edges)  # edge e of a face joins corners e, e + 1
    faces = np.asarray(mesh.faces)
    q = np.asarray(points, np.float64)
    out = np.zeros(len(q), bool)
    for s in range(0, len(q), chunk):
        p = q[s : s + chunk]
        n = len(p)
        _, idx = sd.tree.query(p, k=k)
        cand = sd.faces[idx]  # (n, k)
        cp = trimesh.triangles.closest_point(sd.tri[cand.ravel()], np.repeat(p, k, 0)).reshape(n, k, 3)
        best = np.argmin(np.linalg.norm(p[:, None, :] - cp, axis=2), axis=1)
        face = cand[np.arange(n), best]
        c = cp[np.arange(n), best]
        bary = trimesh.triangles.points_to_barycentric(sd.tri[face], c)
        zero = bary < 1e-9
        normal = fn[face].copy()
        on_edge = zero.sum(1) == 1  # the corner with weight 0 is opposite the edge
        e = (np.argmax(zero[on_edge], axis=1) + 1) % 3
        normal[on_edge] = en[face_edges[face[on_edge], e]]
        on_vertex = zero.sum(1) == 2
        normal[on_vertex] = vn[faces[face[on_vertex], np.argmax(bary[on_vertex], axis=1)]]
        out[s : s + chunk] = np.einsum("nc,nc->n", p - c, normal) < 0
    return out


class Fusion:
    """The fused volume of one mesh (steps 1-3 of the module docstring) and its marching cubes.

    ``mesh`` must lie in the sphere of radius 0.5 about the origin (``watertight`` normalizes
    it first). ``field`` is an (Nx, Ny, Nz) float32 array indexed ``[i, j, k]`` = (x, y, z),
    grid point ``origin + h * (i, j, k)``: about minus the distance to the input surface on
    solid points, plus it on free points, clipped to ``band``; ``offset`` is the surface level.
    ``components`` / ``components_dropped`` count solid pieces kept / dropped,
    ``cavity_voxels`` the free grid points that were filled.
    """

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        resolution: int = DEFAULT_RESOLUTION,
        views: int = DEFAULT_VIEWS,
        image: int = DEFAULT_IMAGE,
        offset_voxels: float = OFFSET_VOXELS,
        close_voxels: int = CLOSE_VOXELS,
        min_component: float = MIN_COMPONENT,
        should_stop=None,
    ):
        """``should_stop()``: asked between the stages and views; True raises ``ImportCancelled``."""
        self.h = h = 1.0 / float(resolution)
        self.offset = offset_voxels * h
        self.band = max(BAND_VOXELS, offset_voxels + 2.0) * h
        pad = math.ceil(self.band / h) + 1
        lo, hi = mesh.bounds
        self.origin = lo - pad * h
        shape = tuple(int(math.ceil((hi[a] - lo[a]) / h)) + 2 * pad + 1 for a in range(3))
        self.shape = shape
        ax = [self.origin[a] + h * np.arange(shape[a]) for a in range(3)]
        pts = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)

        # 1. visibility carving: solid unless some view sees the point in front of the surface
        caster = _DepthCaster(mesh, image)
        cand = np.ascontiguousarray(pts.T, np.float32)  # (3, N) points not yet known to be free
        cid = np.arange(len(pts))
        for view in sphere_views(views):
            _check_stop(should_stop, "while carving the free space")
            if not len(cid):
                break
            depth = caster.depth(view)
            # the nearest surface among the 2x2 pixel centres around each image position
            d2 = np.minimum(
                np.minimum(depth[:-1, :-1], depth[1:, :-1]), np.minimum(depth[:-1, 1:], depth[1:, 1:])
            ).ravel()
            row, col, dp = _project32(cand, view, image)
            r0, c0 = np.floor(row).astype(np.int32), np.floor(col).astype(np.int32)
            off = (r0 < 0) | (c0 < 0) | (r0 > image - 2) | (c0 > image - 2)
            idx = np.clip(r0, 0, image - 2) * (image - 1) + np.clip(c0, 0, image - 2)
            keep = ~(off | (dp < d2[idx]))
            cand, cid = cand[:, keep], cid[keep]
        solid = np.zeros(len(pts), bool)
        solid[cid] = True

        # 2. signed distance near the surface
        _check_stop(should_stop, "before the distance field")
        dist = _SurfaceDistance(mesh, spacing=h / 3.0)
        udf = np.full(len(pts), self.band)
        near = self._near_surface(dist.points)
        udf[near] = dist(pts[near], upper=self.band, k=2, should_stop=should_stop)
        _check_stop(should_stop, "after the distance field")
        f = np.where(solid, -udf, udf).reshape(shape)

        # 3. clean the solid on the grid: fill cavities that are enclosed or open to the outside
        # only through a mouth narrower than ~2 * close_voxels, drop specks. Free space is
        # 6-connected, solid 26-connected (so free space cannot leak through a one-voxel sheet).
        inside = f < self.offset
        outside = ~inside
        core = outside
        if close_voxels > 0:
            core = ndimage.binary_erosion(outside, iterations=close_voxels, border_value=1)
        lab, _ = ndimage.label(core)
        rim = np.unique(
            np.concatenate([lab[[0, -1]].ravel(), lab[:, [0, -1]].ravel(), lab[:, :, [0, -1]].ravel()])
        )
        exterior = np.isin(lab, rim[rim > 0])
        if close_voxels > 0:
            exterior = ndimage.binary_dilation(exterior, iterations=close_voxels + 1, mask=outside)
        filled = ~exterior
        self.cavity_voxels = int((filled & outside).sum())
        f[filled & outside] = -self.band
        labels, n = ndimage.label(filled, structure=np.ones((3, 3, 3), bool))
        self.components_dropped = 0
        if n > 1:
            sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
            small = np.nonzero(sizes < min_component * sizes.sum())[0] + 1
            small = small[small != np.argmax(sizes) + 1]
            if len(small):
                f[np.isin(labels, small)] = self.band
                self.components_dropped = int(len(small))
        self.components = int(n - self.components_dropped)
        self.field = f.astype(np.float32)

    def _near_surface(self, samples: np.ndarray) -> np.ndarray:
        """(N,) bool over grid points: within ``band`` (in grid steps, rounded up) of a sample."""
        ijk = np.round((samples - self.origin) / self.h).astype(np.int64)
        ijk = np.clip(ijk, 0, np.array(self.shape) - 1)
        occ = np.zeros(self.shape, bool)
        occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
        r = int(math.ceil(self.band / self.h)) + 1
        occ = ndimage.binary_dilation(occ, structure=np.ones((3, 3, 3), bool), iterations=r)
        return occ.ravel()

    def mesh(self) -> trimesh.Trimesh:
        """Marching cubes of ``field`` at ``offset``: a watertight mesh in the input's frame."""
        from skimage.measure import marching_cubes

        if not (self.field < self.offset).any():
            raise MeshImportError("watertighting found no solid (is the mesh empty or far too small?)")
        # keep grid values off the iso-level, so no two marching-cubes vertices coincide (they
        # would sit on one grid point; merging them would make non-manifold edges)
        f = self.field.copy()
        tol = np.float32(1e-3 * self.h)
        f[np.abs(f - self.offset) < tol] = self.offset + tol
        verts, faces, _, _ = marching_cubes(
            f, level=self.offset, spacing=(self.h,) * 3, gradient_direction="ascent"
        )
        # marching cubes already shares vertices between cells: no merging (process=False)
        m = trimesh.Trimesh(verts.astype(np.float64) + self.origin, faces, process=False)
        if m.volume < 0:
            m.invert()
        return m

    def occupancy(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: the fused volume at arbitrary points (trilinear interpolation of ``field``,
        inside below ``offset``); points off the grid are outside."""
        g = (np.asarray(points, np.float64) - self.origin) / self.h
        v = ndimage.map_coordinates(self.field, g.T, order=1, mode="constant", cval=self.band)
        return v < self.offset


def watertight(
    mesh: trimesh.Trimesh,
    resolution: int = DEFAULT_RESOLUTION,
    views: int = DEFAULT_VIEWS,
    image: int = DEFAULT_IMAGE,
    offset_voxels: float = OFFSET_VOXELS,
    close_voxels: int = CLOSE_VOXELS,
    min_component: float = MIN_COMPONENT,
    return_fusion: bool = False,
    should_stop=None,
):
    """A watertight solid of ``mesh`` (any triangle soup: many pieces, open surfaces, inner
    faces), in the same frame as ``mesh``; see the module docstring for the method.

    ``resolution``: grid steps per unit length of the shape normalized to bounding-box
    diagonal 1; the voxel is ``1 / resolution`` of the diagonal. ``views``: ray-casting
    directions over the sphere. ``image``: depth-map size in pixels (over [-0.5, 0.5]^2).
    ``offset_voxels``: the iso-level above the input surface, in voxels (> 0.5 keeps
    zero-thickness sheets). ``close_voxels``: free space reaching the outside only through a
    narrower mouth is filled (0: only enclosed cavities). ``min_component``: solid pieces with a
    smaller fraction of the volume are dropped. With ``return_fusion`` the ``Fusion`` (its grid
    field, for checks) comes back too; it lives in the normalized frame (which is ``mesh``'s
    own frame when ``mesh`` is already normalized, as ``load_mesh_file`` returns it). ``should_stop()`` is
    asked between the stages; True raises ``ImportCancelled``."""
    if len(mesh.faces) == 0:
        raise MeshImportError("the mesh has no faces")
    lo, hi = mesh.bounds
    centre, diag = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo))
    if not diag > 0:
        raise MeshImportError("degenerate mesh: all vertices coincide")
    unit = mesh.copy()
    unit.apply_translation(-centre)
    unit.apply_scale(1.0 / diag)
    fusion = Fusion(unit, resolution, views, image, offset_voxels, close_voxels, min_component, should_stop)
    out = fusion.mesh()
    out.apply_scale(diag)
    out.apply_translation(centre)
    return (out, fusion) if return_fusion else out


def import_mesh(path, up: str = "y", resolution: int = DEFAULT_RESOLUTION, outliers: str = "warn",
                should_stop=None) -> tuple[trimesh.Trimesh, dict]:
    """Load ``path``, make it watertight and normalize it again: ``(mesh, info)``.

    ``outliers``: what to do with a few vertices far outside the rest (``far_outliers``):
    ``"warn"`` imports the mesh as it is with a warning in ``info``, ``"refuse"`` raises
    ``MeshImportError`` (its message ends with ``OUTLIER_ADVICE``, the option of ``data import``) before the
    watertighting, ``"drop"`` leaves them and their faces out (``drop_far_outliers``; as the small
    separate pieces are left out after the watertighting), saying so in ``info["warnings"]`` (the app's
    File > Open mesh and ``reconstruct --mesh``: the shape to edit at its own size).

    ``info``: ``source_file`` (file name), ``up``, ``resolution``, ``faces_in``, ``faces_out``,
    ``watertight_input`` (the loaded mesh's edges were all shared by two faces), ``bodies_in``
    (connected pieces of the input), ``components_out`` (solid pieces kept),
    ``components_dropped``, ``watertight_output``, ``cavity_voxels`` (free grid points filled
    as enclosed or narrow-mouthed cavities), ``volume`` (of the normalized result) and
    ``seconds``; ``source_height``: the height (the extent along up) of the mesh read, far outliers left out,
    in the file's own units (a mesh file does not say which: the app's Export writes it at that size again);
    ``warnings``: what the user should hear although the import went through, for
    a person, each naming the file (``far_outlier_message``; empty when all is well).

    ``should_stop()`` (File > Open mesh's Cancel) is asked between the stages (after reading the file, in the
    watertighting's views and distance chunks); True raises ``ImportCancelled`` within about a second."""
    t0 = time.perf_counter()
    if outliers not in ("warn", "refuse", "drop"):
        raise ValueError(f"outliers must be 'warn', 'refuse' or 'drop', not {outliers!r}")
    _check_stop(should_stop, "before reading the file")
    raw = read_mesh_file(path, up, should_stop)
    scale = float(np.linalg.norm(raw.extents))  # file units per unit of ``src``
    src = normalize_mesh(raw)
    name = os.path.basename(str(path))
    _check_stop(should_stop, "after reading the file")
    found = far_outliers(src)
    warnings = []
    broken = raw.metadata.get("broken_faces")
    if broken:
        nf, nv = broken
        warnings.append(f"{name}: {nf} face{'s' if nf != 1 else ''} on {nv} {'vertices' if nv != 1 else 'vertex'} with "
                        "broken coordinates (NaN or infinite) left out")
    if found is not None and outliers == "drop":
        kept = src.vertices[np.unique(np.asarray(src.faces)[~found["mask"][np.asarray(src.faces)].any(axis=1)])]
        scale *= float(np.linalg.norm(np.ptp(kept, axis=0)))  # drop_far_outliers normalizes again
        src = drop_far_outliers(src, found)
        warnings.append(f"{name}: {_far_what(found)}: left out, so that the shape keeps its own size")
    elif found is not None:
        far = far_outlier_message(name, src, OUTLIER_ADVICE if outliers == "refuse" else "import the file again",
                                  far=found)
        if outliers == "refuse":
            raise MeshImportError(far)
        warnings.append(far)
    _check_stop(should_stop, "before the watertighting")
    wt, fusion = watertight(src, resolution=resolution, return_fusion=True, should_stop=should_stop)
    out = normalize_mesh(wt)
    info = {
        "source_file": name,
        "up": up,
        "resolution": int(resolution),
        "faces_in": int(len(src.faces)),
        "faces_out": int(len(out.faces)),
        "watertight_input": bool(src.is_watertight),
        "bodies_in": int(src.body_count),
        "components_out": fusion.components,
        "components_dropped": fusion.components_dropped,
        "watertight_output": bool(out.is_watertight),
        "cavity_voxels": fusion.cavity_voxels,
        "volume": float(out.volume),
        "seconds": round(time.perf_counter() - t0, 3),
        "source_height": float(src.extents[1]) * scale,
        "warnings": warnings,
    }
    log.debug("imported %s", info)
    return out, info


# --------------------------------------------------------------------------------------------
# quality check


def _parity(mesh: trimesh.Trimesh, points: np.ndarray, direction, isect) -> np.ndarray:
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    _, ray = isect.intersects_id(
        points, np.broadcast_to(d, points.shape), multiple_hits=True, return_locations=False
    )
    return np.bincount(ray, minlength=len(points)) % 2 == 1


def check_import(
    path,
    up: str = "y",
    resolution: int = DEFAULT_RESOLUTION,
    n_points: int = 100_000,
    n_surface: int = 50_000,
    seed: int = 0,
    surface_spacing: float = 0.002,
    **options,
) -> dict:
    """Quality figures of watertighting one file: the acceptance check of mesh import, and
    what the CLI reports. ``options`` go to ``watertight``; ``surface_spacing`` is the spacing
    of the surface samples behind the distance queries (their candidate faces).

    The watertight mesh is compared in the frame of the loaded, normalized input, i.e. before
    ``import_mesh``'s final renormalization (which rescales by about 1 %).

    Occupancy -- all on the same ``n_points`` points, uniform in the watertight mesh's
    bounding box grown by 2 voxels (outside that box every labelling is empty, so these are the
    IoUs over the cube [-0.5, 0.5]^3, with far less sampling noise for thin airplanes):

    * ``iou_sign``: ``occupancy.inside`` (ray parity along 3 fixed directions, majority vote)
      against ``closest_sign_inside`` (no rays: the side of the nearest surface point, by its
      angle-weighted pseudo-normal). Two independent labellings of the same mesh; they agree
      only if the mesh bounds a well-defined, consistently oriented solid. Target >= 0.99.
    * ``iou_parity``: the smallest IoU, over 3 further random directions, of single-ray parity
      against ``occupancy.inside`` (1.0 for a closed mesh without self-intersections).
    * ``iou_grid``: ``occupancy.inside`` against the fused grid field it was extracted from
      (trilinear, inside below the iso-level). Not 1.0 even when all is well: marching cubes and
      trilinear interpolation differ inside the grid cells, and for shapes made of one-voxel
      slabs (sheet-metal chairs) that is a few % of the volume.
    * ``occupied_fraction``: the solid's share of the unit cube.

    Surface -- distances by exact point-triangle distance to the nearest candidate faces:

    * ``dist_mean``, ``dist_p95``, ``dist_p99``, ``dist_max``: from ``n_surface`` points on the
      watertight surface to the input surface (the offset is 0.55 voxel = 0.0043 at resolution
      128; larger where the fusion filled a concavity no view sees into). Target mean and
      p95 <= 0.01.
    * ``renorm_dist_mean``, ``renorm_dist_p95``: the same for the renormalized ``import_mesh``
      output.
    * ``cover_frac``: the fraction of input-surface samples within 0.01 of the watertight
      surface; ``lost_frac``: the fraction farther than 0.01 AND outside the solid (input
      surface the solid does not cover: lost thin parts, dropped pieces). Samples farther than
      0.01 but inside the solid are inner faces, removed on purpose.
    * ``seconds`` (load + watertight), ``seconds_load``; the counts of ``import_mesh``'s info.
    """
    from ..data.occupancy import inside, iou, uniform_points
    from ..render import intersector

    t0 = time.perf_counter()
    src = load_mesh_file(path, up)
    t1 = time.perf_counter()
    wt, fusion = watertight(src, resolution=resolution, return_fusion=True, **options)
    t2 = time.perf_counter()
    rng = np.random.default_rng(seed)
    lo, hi = wt.bounds
    lo, hi = lo - 2 * fusion.h, hi + 2 * fusion.h
    pts = lo + (hi - lo) * (uniform_points(n_points, rng).astype(np.float64) + 0.5)
    isect = intersector(wt)
    occ = inside(wt, pts, isect=isect)
    occ_grid = fusion.occupancy(pts)
    occ_sign = closest_sign_inside(wt, pts, spacing=surface_spacing, seed=seed + 6)
    dirs = rng.normal(size=(3, 3))
    iou_parity = min(iou(occ, _parity(wt, pts, d, isect)) for d in dirs)

    to_src = _SurfaceDistance(src, spacing=surface_spacing, seed=seed + 1)
    s_wt, _ = trimesh.sample.sample_surface(wt, n_surface, seed=seed + 2)
    d = to_src(s_wt)
    out = normalize_mesh(wt)
    s_out, _ = trimesh.sample.sample_surface(out, n_surface, seed=seed + 3)
    d_out = to_src(s_out)
    to_wt = _SurfaceDistance(wt, spacing=surface_spacing, seed=seed + 4)
    s_src, _ = trimesh.sample.sample_surface(src, n_surface, seed=seed + 5)
    c = to_wt(s_src)
    uncovered = c > 0.01
    lost = np.zeros(len(c), bool)
    if uncovered.any():
        lost[uncovered] = ~inside(wt, s_src[uncovered], isect=isect)
    return {
        "source_file": os.path.basename(str(path)),
        "faces_in": int(len(src.faces)),
        "faces_out": int(len(out.faces)),
        "watertight_input": bool(src.is_watertight),
        "watertight_output": bool(out.is_watertight),
        "components_out": fusion.components,
        "components_dropped": fusion.components_dropped,
        "iou_sign": iou(occ, occ_sign),
        "iou_grid": iou(occ, occ_grid),
        "iou_parity": float(iou_parity),
        "occupied_fraction": float(occ.mean() * np.prod(hi - lo)),  # of the unit cube
        "dist_mean": float(d.mean()),
        "dist_p95": float(np.percentile(d, 95)),
        "dist_p99": float(np.percentile(d, 99)),
        "dist_max": float(d.max()),
        "cover_frac": float((~uncovered).mean()),
        "lost_frac": float(lost.mean()),
        "renorm_dist_mean": float(d_out.mean()),
        "renorm_dist_p95": float(np.percentile(d_out, 95)),
        "seconds_load": round(t1 - t0, 3),
        "seconds": round(t2 - t0, 3),
    }


def main(argv=None) -> int:
    """``python -m model.shapes.importer FILE...``: ``check_import`` each file, one table row
    each (also ``ga-sketching data check-import``)."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("files", nargs="+")
    ap.add_argument("--up", default="y", choices=UP_AXES)
    ap.add_argument("--resolution", type=int, default=DEFAULT_RESOLUTION)
    args = ap.parse_args(argv)
    cols = ("iou_sign", "iou_parity", "iou_grid", "dist_mean", "dist_p95", "dist_p99", "lost_frac", "seconds")
    print(f"{'file':34s} {'wt':>3s} " + " ".join(f"{c:>10s}" for c in cols))
    bad = 0
    for f in args.files:
        try:
            r = check_import(f, up=args.up, resolution=args.resolution)
        except MeshImportError as e:
            print(f"{Path(f).name:34s} error: {e}")
            bad += 1
            continue
        wt = "yes" if r["watertight_output"] else "NO"
        print(f"{r['source_file'][:34]:34s} {wt:>3s} " + " ".join(f"{r[c]:10.4f}" for c in cols))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
