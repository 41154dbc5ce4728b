"""Point clouds for sketch-guided point-cloud completion (paper Sec. 6.1): read and check them,
voxelize them into the lifting volume's layout, and simulate partial scans of our shapes.

Frame. A cloud is given in the canonical frame of every shape (DESIGN.md): Y up, front facing
+Z, the shape inside the unit cube [-0.5, 0.5]^3; ``read_points(path, up="z")`` first turns a
Z-up cloud (front -Y) into it, as a Z-up mesh is turned. Nothing is rescaled or recentred: points
outside the cube are *dropped* and counted in a note (and a log warning); a cloud with no point
inside the cube is an error (it is not in the shapes' frame: normalize it first).

Readers (``read_points``): ``.ply`` (trimesh: a point cloud, or the vertices of a mesh), ``.xyz``
/ ``.txt`` / ``.pts`` / ``.asc`` / ``.csv`` (one point per line, whitespace- or comma-separated columns
``x y z [...]``, extra columns ignored, ``#`` and ``//`` comments, a first line of words such as
``x y z`` skipped as a header; a line that is not numbers, or has more or fewer of them than the
first point's line, is an error naming its line number), ``.npy`` (a plain numeric (N, 3) array;
pickled object arrays are refused). Every problem -- a missing or unreadable file, a wrong shape,
NaN or infinite values, no points -- is a ``PointCloudError`` (a ``ValueError``) naming the file.

Voxelizing (``voxelize``): the binary occupancy of the N^3 grid of ``cameras.grid_points``, as an
(N, N, N) array indexed ``[k, j, i]`` = (Z, Y, X): cell (k, j, i) spans
``[i / N - 0.5, (i + 1) / N - 0.5)`` in x (likewise j in y, k in z), so its centre is the
``grid_points(N)[k, j, i]`` that the lifting encoder projects. That is the fourth channel of the
lifted input X_i (``Lifting(in_extra=1)``, ``NetConfig.lift_extra_channels = 1``).

Simulated scans (``simulate_scan``): the stored ground-truth depth maps of one to three views
unprojected to points (``cameras.unproject``), Gaussian noise, holes cut by random spheres, and a
random subset of a few thousand points ("partial clouds simulated from our shapes").
"""

from __future__ import annotations

import io
import logging
import warnings
import zipfile
from pathlib import Path

import numpy as np

from .cameras import BG_DEPTH, View, unproject

log = logging.getLogger(__name__)

TEXT_SUFFIXES = (".xyz", ".txt", ".pts", ".asc", ".csv")
SUFFIXES = (".ply", ".npy") + TEXT_SUFFIXES
FILE_FILTER = "Point clouds (" + " ".join(f"*{s}" for s in SUFFIXES) + ");;All files (*)"
"""A Qt file-dialog filter of the readable formats."""
HALF = 0.5
"""Half the side of the unit cube the shapes (and the clouds) live in."""


class PointCloudError(ValueError):
    """A point cloud that cannot be used: missing, unreadable, of the wrong shape, with NaN or
    infinite values, empty, or with no point in the unit cube."""


def check_points(points, name: str = "the point cloud") -> tuple[np.ndarray, list[str]]:
    """``(points (M, 3) float32, notes)`` from an (N, 3) array in the shapes' frame: a clear
    ``PointCloudError`` for a wrong shape, non-finite values or no points; points outside the cube
    [-0.5, 0.5]^3 are dropped (a note says how many; none inside is an error)."""
    try:
        a = np.asarray(points)
    except (TypeError, ValueError) as e:
        raise PointCloudError(f"{name} is not an array of points: {e}") from e
    if a.dtype == bool or not np.issubdtype(a.dtype, np.number):
        raise PointCloudError(f"{name} must hold numbers, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise PointCloudError(f"{name} must be an (N, 3) array of x y z coordinates, got shape {a.shape}")
    if len(a) == 0:
        raise PointCloudError(f"{name} is empty (no points)")
    a = a.astype(np.float32)
    bad = ~np.isfinite(a).all(1)
    if bad.any():
        raise PointCloudError(f"{name} has NaN or infinite coordinates ({int(bad.sum())} of {len(a)} points)")
    inside = (np.abs(a) <= HALF).all(1)
    n_out = int((~inside).sum())
    if n_out == len(a):
        lo, hi = a.min(0), a.max(0)
        raise PointCloudError(
            f"none of the {len(a)} points of {name} lies in the unit cube [-0.5, 0.5]^3 (its bounds are "
            f"{np.round(lo, 3).tolist()} .. {np.round(hi, 3).tolist()}); clouds must be in the shapes' frame "
            "(Y up, front +Z, inside the unit cube): normalize it first")
    notes = []
    if n_out:
        notes.append(f"dropped {n_out} of {len(a)} points outside the unit cube [-0.5, 0.5]^3")
        log.warning("%s: %s", name, notes[-1])
        a = a[inside]
    return np.ascontiguousarray(a), notes


def npy_bytes(points: np.ndarray) -> bytes:
    """An (N, 3) float32 array as the bytes of a ``.npy`` file (no pickle)."""
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(points, np.float32), allow_pickle=False)
    return buf.getvalue()


def _npy_array(data: bytes, name: str) -> np.ndarray:
    """The array in ``.npy`` bytes (pickles refused), unchecked."""
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:  # "PK" at the start reads as an .npz archive
        raise PointCloudError(f"{name} is not a readable .npy array of numbers ({e})") from e
    except MemoryError as e:  # a damaged header claiming a huge array
        raise PointCloudError(f"{name} is not a readable .npy array of numbers (its header claims an array too "
                              "large to read)") from e
    if not isinstance(arr, np.ndarray):  # an .npz archive of arrays
        arr.close()
        raise PointCloudError(f"{name} is an .npz archive, not a .npy array of numbers: save one array with np.save")
    return arr


def points_from_npy(data: bytes, name: str = "the point cloud") -> tuple[np.ndarray, list[str]]:
    """``check_points`` of the array in ``.npy`` bytes (pickles refused)."""
    return check_points(_npy_array(data, name), name)


def _read_ply(p: Path) -> tuple[np.ndarray, list[str]]:
    import trimesh

    try:
        obj = trimesh.load(str(p), file_type="ply", process=False)
    except Exception as e:  # trimesh raises many kinds on a broken file
        raise PointCloudError(f"cannot read the point cloud {p}: not a readable PLY file ({e})") from e
    if isinstance(obj, trimesh.Scene):
        geoms = list(obj.geometry.values())
        if not geoms:  # a PLY of no vertices: check_points says it is empty
            return np.zeros((0, 3)), []
        obj = geoms[0] if len(geoms) == 1 else None
    if isinstance(obj, trimesh.PointCloud):
        return np.asarray(obj.vertices), []
    if isinstance(obj, trimesh.Trimesh):
        return np.asarray(obj.vertices), [f"{p.name} is a mesh: using its {len(obj.vertices)} vertices as points"]
    raise PointCloudError(f"cannot read the point cloud {p}: the PLY holds no single point set")


_COMMENTS = ("#", "//")


def _strip_comment(line: str) -> str:
    """``line`` without its comment (from the first ``#`` or ``//``) and with commas as spaces."""
    for c in _COMMENTS:
        i = line.find(c)
        if i >= 0:
            line = line[:i]
    return line.replace(",", " ")


def _numbers(fields: list[str]) -> bool:
    try:
        for f in fields:
            float(f)
    except ValueError:
        return False
    return True


def _first_bad_line(lines: list[str], header: int | None) -> str:
    """Why numpy could not read the columns: the first line (1-based) that is not numbers, or whose
    count of numbers differs from the first point's line."""
    first = None  # (line number, count of numbers)
    for n, line in enumerate(lines, 1):
        if n == header:
            continue
        fields = _strip_comment(line).split()
        if not fields:
            continue
        if not _numbers(fields):
            shown = line.strip()
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            return f"line {n} is not numbers ({shown!r}); expected numeric columns x y z per line"
        if first is None:
            first = (n, len(fields))
        elif len(fields) != first[1]:
            return (f"line {n} has {len(fields)} number(s) where line {first[0]} has {first[1]}; "
                    "every line needs the same columns x y z [...]")
    return "expected numeric columns x y z per line"


def _read_text(p: Path) -> tuple[np.ndarray, list[str]]:
    try:
        text = p.read_text(errors="strict")
    except UnicodeDecodeError as e:
        raise PointCloudError(f"cannot read the point cloud {p}: not a text file of x y z columns") from e
    lines = text.splitlines()
    header = None  # a first non-comment line of words ("x y z", "X,Y,Z"): a header, skipped
    for n, line in enumerate(lines, 1):
        fields = _strip_comment(line).split()
        if fields:
            if not _numbers(fields):
                header, header_text = n, line.strip()[:40]
                lines[n - 1] = ""
            break
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": an empty cloud, reported below
            a = np.loadtxt(io.StringIO("\n".join(lines).replace(",", " ")), dtype=np.float64, comments=_COMMENTS,
                           ndmin=2)
    except ValueError as e:
        raise PointCloudError(f"cannot read the point cloud {p}: {_first_bad_line(lines, header)}") from e
    if a.size == 0:
        return np.zeros((0, 3)), []
    if a.shape[1] < 3:
        raise PointCloudError(f"cannot read the point cloud {p}: {a.shape[1]} column(s) per line, need x y z")
    notes = [f"used the first 3 of {a.shape[1]} columns"] if a.shape[1] > 3 else []
    if header is not None:
        notes.insert(0, f"skipped the header line {header} ({header_text!r})")
    return a[:, :3], notes


def read_points(path, up: str = "y") -> tuple[np.ndarray, list[str]]:
    """``(points (M, 3) float32, notes)`` from a ``.ply``, ``.xyz``/``.txt``/``.pts``/``.asc``/``.csv`` or
    ``.npy`` file (see the module docstring); ``PointCloudError`` on any problem. ``up``: the file's
    up axis, ``"y"`` (the shapes' frame) or ``"z"`` (turned as ``shapes.importer`` turns a Z-up mesh:
    (x, y, z) -> (x, z, -y), which maps the unit cube onto itself), before the points outside the
    cube are dropped."""
    from .shapes.importer import UP_AXES, Z_UP_TO_Y_UP

    p = Path(path)
    up = str(up).lower()
    if up not in UP_AXES:
        raise PointCloudError(f"cannot read the point cloud {p}: unknown up axis {up!r} (use {' or '.join(UP_AXES)})")
    if not p.is_file():
        raise PointCloudError(f"cannot read the point cloud {p}: {'it is a folder' if p.is_dir() else 'no such file'}")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            data = p.read_bytes()
        except OSError as e:
            raise PointCloudError(f"cannot read the point cloud {p}: {e.strerror or e}") from e
        a, notes = _npy_array(data, str(p)), []
    elif suffix == ".ply":
        a, notes = _read_ply(p)
    elif suffix in TEXT_SUFFIXES:
        a, notes = _read_text(p)
    else:
        raise PointCloudError(f"cannot read the point cloud {p}: unknown format {p.suffix!r} "
                              f"(use one of {', '.join(SUFFIXES)})")
    if up == "z":
        a = np.asarray(a)
        if a.ndim == 2 and a.shape[1] == 3 and a.dtype != bool and np.issubdtype(a.dtype, np.number):
            a = a.astype(np.float64) @ Z_UP_TO_Y_UP.T  # anything else: check_points says what is wrong
    pts, more = check_points(a, str(p))
    return pts, notes + more


def voxelize(points: np.ndarray, grid: int) -> np.ndarray:
    """(grid, grid, grid) float32 occupancy, indexed (Z, Y, X) like ``cameras.grid_points``: 1 in
    every cell that holds a point, 0 elsewhere. Points outside [-0.5, 0.5]^3 are ignored; a point
    on the cube's upper faces (coordinate exactly 0.5) falls into the last cell."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    p = p[(np.abs(p) <= HALF).all(1)]
    idx = np.clip(np.floor((p + HALF) * grid).astype(np.int64), 0, grid - 1)
    vol = np.zeros((grid, grid, grid), np.float32)
    vol[idx[:, 2], idx[:, 1], idx[:, 0]] = 1.0
    return vol


def simulate_scan(depths, views, rng: np.random.Generator, noise: float = 0.005, holes: tuple[int, int] = (1, 4),
                  hole_radius: tuple[float, float] = (0.04, 0.1), n_points: int = 3000) -> np.ndarray:
    """A partial, noisy point cloud (M, 3) float32 of a shape seen by a depth scanner.

    depths: one (H, W) depth map per view (normalized depth, ``BG_DEPTH`` = background), e.g.
    ``store.Views.depth(i)``; views: their ``View`` objects. Every foreground pixel is unprojected
    (``cameras.unproject``), then Gaussian noise of standard deviation ``noise`` is added to each
    coordinate, ``holes`` (inclusive range) holes are cut (the points within a sphere of radius
    ``hole_radius`` (uniform range) about a random point are dropped), and at most ``n_points``
    points are kept (a random subset). All randomness comes from ``rng``. No foreground: (0, 3)."""
    if len(depths) != len(views):
        raise ValueError(f"give one view per depth map ({len(depths)} depth maps, {len(views)} views)")
    parts = []
    for d, v in zip(depths, views):
        d = np.asarray(d, np.float32)
        if d.ndim != 2 or d.shape[0] != d.shape[1]:
            raise ValueError(f"a depth map must be a square (H, W) image, got shape {d.shape}")
        if not isinstance(v, View):
            raise TypeError(f"views must be cameras.View objects, got {type(v).__name__}")
        r, c = np.nonzero(d < BG_DEPTH - 1e-6)
        parts.append(unproject(r, c, d[r, c], v, size=d.shape[0]))
    pts = np.concatenate(parts) if parts else np.zeros((0, 3))
    if not len(pts):
        return np.zeros((0, 3), np.float32)
    if noise > 0:
        pts = pts + rng.normal(0.0, noise, pts.shape)
    for _ in range(int(rng.integers(holes[0], holes[1] + 1))):
        if len(pts) < 2:
            break
        centre = pts[rng.integers(len(pts))]
        radius = rng.uniform(*hole_radius)
        pts = pts[np.einsum("ij,ij->i", pts - centre, pts - centre) > radius * radius]
    if len(pts) > n_points:
        pts = pts[rng.choice(len(pts), n_points, replace=False)]
    return np.ascontiguousarray(pts, np.float32)
