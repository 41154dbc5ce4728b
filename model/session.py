"""The modeling session: the in-process inference engine behind the app and the CLI.

One ``Session`` holds the state that lives between modeling steps (DESIGN.md, "The data flow"):
the category and its ``GASketch``, the aggregated feature tensor ``A`` (1, C, N, N, N) (paper:
16 x 64^3, 16 MB), the current mesh, the global scale and a bounded undo/redo history. Each step
runs the paper's pipeline (Sec. 4):

* first sketch:  ``D = t(S)``,  ``A = V = lift(S, D)``;
* later sketch:  ``d`` = front depth of the current mesh at the view (ray cast, ``model.render``),
  ``D = t*(S, d)``, ``V = lift(S, D)``, ``A = agg(A, V)``;
* masked edit (Eq. 3-4): ``D_min = min(D, d_f)``, ``D_max = min(max(D, d_f), d_b)``; a cell of the
  N^3 grid is in the 3D mask iff its centre projects into a masked pixel showing a surface (of D or
  of the current shape) and its depth z lies in
  ``[D_min - h, D_max + h]`` at that pixel (``h`` = half a cell, so that a range thinner than a
  cell still marks the cells it passes through; pixel values are read with *nearest* sampling at
  the projection of the cell centre, the same projection the lifting encoder uses). The mask is
  dilated with a 5^3 max-pool (k = 5, stride 1, pad 2), then ``A' = where(M, V, A)``,
  ``A'' = agg(A', V)``, ``A = where(M, A'', A)``: features outside the dilated mask are copied,
  so they stay bit-for-bit unchanged; and since the encoder sees all of A (a local change of A moved
  the surface everywhere), the edit's occupancy is ``w * occ(A) + (1 - w) * occ_before`` with ``w``
  the dilated mask eroded by a cell, sampled trilinearly: 0 outside the dilated mask, where the
  surface stays vertex for vertex (``_State.weight`` / ``below``, up to ``MAX_EDIT_LAYERS`` edits in
  a row; a refinement extracts A alone again);
* then ``encode(A)``, coarse-to-fine occupancy (``model.extract``: the 33^3 corners densely,
  then only corners of cells near the surface at 64^3 and 128^3; decoder in chunks of 8192
  points under bf16 autocast where the CPU runs it natively, ``torch.inference_mode``) and
  marching cubes at 0.5. The ray caster of each new mesh is built once, at the end of its step,
  and serves the next step's reference depth and every reference sketch.

Mirror symmetry (``mirror = "mean"``, not in the paper; the app's default for chairs and airplanes,
``extract.MIRROR_DEFAULT``): the extraction takes the mean of the field at (x, y, z) and (-x, y, z),
so every mesh is symmetric about the plane x = 0, and a masked edit is made twice, as drawn and as
seen in the mirror (view (-az, el), sketch and mask flipped left to right, a point cloud's volume
too: the mirror image of the scene), so that features outside the mask and its mirror image stay bit-for-bit unchanged.
``set_mirror`` turns it on or off and re-extracts the current shape as an undoable step.

Opening a mesh (``open_mesh``, not in the paper; ``model.mesh_fit``): an existing watertight mesh becomes the
shape: A from its sketches lifted with its own depths, then fitted to its occupancy by gradient steps on A
alone (the networks untouched). It is one undoable step at scale 1; that state, and every state made from it,
is extracted from a finer coarse grid (``fitted_rule``), the fitted field being sharper than the networks'.

Global scaling (paper Sec. 3.3, Fig. 4d): the tensor is resampled trilinearly about the origin,
``A_s(p) = A_base(p / s)`` (border padding: the cube's border cells hold empty-space features),
*always* from the last tensor a network produced (``A_base``) with one total factor, so zooming
in and out never compounds interpolation losses. ``scale`` is the accumulated zoom relative to the
first shape (what a UI shows); ``base_scale`` is the zoom at which ``A_base`` was produced. A
later sketch (refine, edit, or the sketch given to ``set_scale``) aggregates into the *scaled*
tensor the user sees, and its result becomes the new ``A_base`` with ``base_scale = scale``: the
shape stays at its size, ``scale`` keeps counting, and a later zoom resamples the new base by
``total / base_scale``. ``set_scale(total, sketch, view)`` applies the zoom and that sketch in one
step (the official code dropped the sketch); its reference depth ``d`` comes from the current
mesh scaled geometrically by the same factor (what the zoomed reference sketch shows), which saves
an extraction.

Point-cloud completion (paper Sec. 6.1): with a completion model (``NetConfig.
lift_extra_channels = 1``), ``set_points`` (or ``Session(points=...)``) sets a partial point cloud
that conditions every later step: its voxelization (``pointcloud.voxelize``, at the session's
grid) is the fourth channel of every lifting call (first sketch, later sketches, masked edits);
the reference sketch / depth flow is unchanged. The cloud is given in the frame of the first shape
(scale 1) and follows the zoom (voxelized from ``points * scale``). With a cloud a sketch may be
empty (cloud-only completion). The cloud is an input setting, not part of the undo history; it
stays until ``set_points(None)``, ``reset`` or ``switch_category``. Without a cloud a completion
model's cloud channel is empty (zeros); sketch-only weights refuse a cloud (``NO_POINTS``).

Undo/redo: a ``deque(maxlen=history)`` of past states plus a redo stack; a new step drops the redo
branch. A state keeps ``A_base`` (on the CPU), the scales, the mesh as vertex (float64) / face
(int32) arrays and the view count; a scaled ``A`` is not stored but re-made from ``A_base`` on
restore (deterministic, so undo is exact). Undo and redo entries together never exceed
``history``, so with the current state memory is bounded by ``(history + 1) * (16 MB + mesh
arrays, ~2 MB)`` at N = 64: history 32 holds at most ~0.6 GB (less when scale-only steps share
their base). glibc may keep another ~16 MB per step of freed heap mapped until the history is
full; ``limit_malloc_fragmentation()`` (opt-in, process-wide) avoids that (BENCHMARKS.md).

Threading: a ``Session`` is NOT thread-safe. The app calls it from ONE worker thread; every
public method checks this and raises ``RuntimeError`` when a second thread calls while a call is
running. Meshes and tensors a step returns are never modified afterwards, so another thread may
read them (and the read-only properties) between steps.

Nothing here imports Qt; the device comes from ``model.config.resolve_device`` (CPU by default).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import math
import os
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import trimesh

from .cameras import BG_DEPTH, IMG, View, grid_points, mirror_image, project
from .config import resolve_device
from .data.store import missing_folder
from .extract import DEFAULT_RULE, Extraction, Extractor, Rule, check_mirror, mesh_from_grid
from .lines import sketch_of
from .nets.common import as_cameras, autocast_context, bf16_available

log = logging.getLogger(__name__)

EXPORT_FORMATS = {".obj": "obj", ".ply": "ply", ".stl": "stl", ".glb": "glb"}
"""Export suffix -> trimesh file type."""
UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}
"""Export lengths: the unit's size in metres (glTF files are in metres by its specification)."""


def region_mesh(cells: np.ndarray) -> trimesh.Trimesh:
    """The surface around the True cells of an (N, N, N) (Z, Y, X) grid over [-0.5, 0.5]^3 (e.g.
    ``Session.edit_region``), in the shapes' frame; empty when no cell is set."""
    from skimage.measure import marching_cubes

    c = np.asarray(cells, bool)
    if c.ndim != 3 or len(set(c.shape)) != 1:
        raise ValueError(f"cells must be an (N, N, N) grid, got shape {c.shape}")
    if not c.any():
        return trimesh.Trimesh()
    n = c.shape[0]
    vol = np.pad(c.astype(np.float32), 1)
    verts, faces, _, _ = marching_cubes(vol, 0.5)
    xyz = (verts[:, ::-1] - 0.5) / n - 0.5  # padded index -> cell centre coordinates, (z, y, x) -> (x, y, z)
    return trimesh.Trimesh(xyz, faces[:, ::-1], process=False)


def export_format(path) -> str:
    """The trimesh file type of an export ``path``, or ValueError / FileNotFoundError saying why it
    cannot be written there."""
    path = Path(path)
    ftype = EXPORT_FORMATS.get(path.suffix.lower())
    if ftype is None:
        raise ValueError(f"cannot export to {path}: unknown format {path.suffix!r} "
                         f"(use one of {', '.join(EXPORT_FORMATS)})")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot export to {path}: {missing_folder(path.parent)}")
    return ftype


def write_mesh(mesh: trimesh.Trimesh, path) -> Path:
    """Write ``mesh`` to ``path`` (format by suffix) atomically."""
    from .data.store import atomic_write_bytes

    path = Path(path)
    data = mesh.export(file_type=export_format(path))
    if isinstance(data, str):
        data = data.encode()
    atomic_write_bytes(path, data)  # its errors name the file and why
    return path


@dataclass(frozen=True)
class ExportOptions:
    """How ``Session.export`` writes the current shape. The defaults write the mesh as it is shown:
    the shapes' frame (Y up, front +Z, a bounding-box diagonal of about 1 at scale 1)."""

    resolution: int | None = None
    """Marching-cubes cells per side (e.g. 256 for a finer surface than the session's 128: the field
    is extracted again, which takes longer); None: the current mesh."""
    smooth: int = 0
    """Taubin smoothing iterations (0-100; volume-keeping, takes off marching cubes' facets)."""
    height: float | None = None
    """The shape's height (its extent along up) in ``unit``; None: as modelled."""
    unit: str = "cm"
    """Of ``height``: mm, cm or m. A .glb file is written in metres (glTF's unit), other formats in
    this unit."""
    ground: bool = False
    """Move the shape up so that its lowest point is at 0 (it stands on the ground plane)."""
    z_up: bool = False
    """+Z up (3D printing, CAD, Blender's convention; the front then faces -Y) instead of +Y."""
    min_part: float = 0.0
    """Drop the separate pieces of the surface whose area is less than this fraction of the largest
    piece's (0-0.5; 0 keeps every piece): the specks and fragments a field leaves about a shape."""

    def check(self) -> ExportOptions:
        """Itself, or ValueError saying which option is wrong."""
        if self.resolution is not None and int(self.resolution) != self.resolution:
            raise ValueError(f"export resolution must be a whole number, got {self.resolution}")
        if not (isinstance(self.smooth, int) and 0 <= self.smooth <= 100):
            raise ValueError(f"export smoothing must be 0 to 100 iterations, got {self.smooth}")
        if self.height is not None and not (math.isfinite(self.height) and self.height > 0):
            raise ValueError(f"export height must be a positive length, got {self.height}")
        if self.unit not in UNITS:
            raise ValueError(f"export unit must be one of {', '.join(UNITS)}, got {self.unit!r}")
        if not (isinstance(self.min_part, (int, float)) and 0.0 <= self.min_part <= 0.5):
            raise ValueError(f"the smallest piece kept must be 0 to 0.5 of the largest, got {self.min_part}")
        return self

    def describe(self, glb: bool = False) -> str:
        """A few words for the user, e.g. "256³, smoothed 10x, 90 cm tall, on the ground, Z up" (``glb``: of a .glb
        file, which is in metres and Y up whatever ``unit`` and ``z_up`` say)."""
        up = ("Y up, as glTF is" if glb else "Z up") if self.z_up else ""
        unit = " (written in m)" if glb and self.height and self.unit != "m" else ""
        parts = [f"{self.resolution}\u00b3" if self.resolution else "",
                 f"smoothed {self.smooth}x" if self.smooth else "",
                 f"pieces under {self.min_part:.0%} of the largest dropped" if self.min_part else "",
                 f"{self.height:g} {self.unit} tall{unit}" if self.height else "",
                 "on the ground" if self.ground else "", up]
        return ", ".join(p for p in parts if p) or "as modelled"


def _face_pieces(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """(the connected piece of each face (faces joined by shared vertices), each piece's area)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f = np.asarray(mesh.faces)
    nv = len(mesh.vertices)
    rows = np.concatenate([f[:, 0], f[:, 1]])
    cols = np.concatenate([f[:, 1], f[:, 2]])
    graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(nv, nv))
    _, label = connected_components(graph, directed=False)
    piece = label[f[:, 0]]
    return piece, np.bincount(piece, weights=mesh.area_faces)


def piece_bounds(mesh: trimesh.Trimesh) -> tuple[tuple[float, tuple, tuple], ...]:
    """(area, lowest corner, highest corner) of each connected piece of ``mesh``, largest first: what the size
    of the mesh ``drop_small_parts`` leaves is (``kept_extents``), without making that mesh."""
    f = np.asarray(mesh.faces)
    if not len(f):
        return ()
    piece, area = _face_pieces(mesh)
    corners = np.asarray(mesh.vertices)[f]  # (F, 3 corners, xyz)
    order = np.argsort(piece, kind="stable")
    ids, starts = np.unique(piece[order], return_index=True)
    lo = np.minimum.reduceat(corners.min(1)[order], starts)
    hi = np.maximum.reduceat(corners.max(1)[order], starts)
    return tuple((float(area[k]), tuple(map(float, lo[i])), tuple(map(float, hi[i])))
                 for i, k in sorted(enumerate(ids), key=lambda t: -area[t[1]]))


def kept_extents(pieces, fraction: float) -> tuple | None:
    """The bounding-box size (x, y, z) of the pieces (``piece_bounds``) whose area is at least ``fraction`` of the
    largest's: the mesh's size after ``drop_small_parts(mesh, fraction)``; None without pieces."""
    if not pieces:
        return None
    kept = [(lo, hi) for a, lo, hi in pieces if a >= fraction * pieces[0][0]]
    lo, hi = np.min([k[0] for k in kept], 0), np.max([k[1] for k in kept], 0)
    return tuple(float(x) for x in hi - lo)


def drop_small_parts(mesh: trimesh.Trimesh, fraction: float) -> trimesh.Trimesh:
    """``mesh`` without its connected pieces (faces joined by shared vertices) whose area is less
    than ``fraction`` of the largest piece's; the faces kept in their order."""
    f = np.asarray(mesh.faces)
    if not len(f):
        return mesh
    piece, area = _face_pieces(mesh)
    keep = area[piece] >= fraction * area.max()
    out = trimesh.Trimesh(np.array(mesh.vertices), f[keep], process=False)
    out.remove_unreferenced_vertices()
    return out


SCALE_RANGE = (0.25, 4.0)
"""Accepted accumulated scale factors (a shape scaled by more than ~2 leaves the unit cube)."""
CLIP_PAD = 1.5 / 32
"""How far beyond the shapes' sphere the extraction still decodes (1.5 cells of a 32^3 grid)."""
MASK_DILATION = 5
"""k of the 3D mask's dilation (paper: 5)."""
DECODE_CHUNK = 8192
"""Points per point-decoder call during extraction (``Session.decode_chunk``); the values do not
depend on it, only the time does (``bench`` times several chunk sizes in one run, BENCHMARKS.md)."""
STATE_KIND = "ga-sketching-session"
STATE_FORMAT = 1
NO_POINTS = ("these weights do not take a point cloud; use completion weights (a model trained with "
             "--net '{\"lift_extra_channels\": 1}', whose lifting encoder has a point-cloud channel)")
"""The error of ``Session.set_points`` on a sketch-only model."""


@dataclass
class StepResult:
    """What one modeling step returns."""

    mesh: trimesh.Trimesh
    """The current shape after the step (may be empty: 0 faces)."""
    kind: str
    """'first' | 'refine' | 'edit' | 'scale' | 'mirror' | 'mesh' | 'undo' | 'redo' | 'reset'."""
    seconds: float
    """Wall time of the step."""
    n_views: int
    """Sketches aggregated so far."""
    scale: float
    """Accumulated global scale."""
    timings: dict = field(default_factory=dict)
    """Per-phase seconds: render, depth, lift, mask, aggregate, resample, encode, extract,
    marching_cubes, bvh (those that ran)."""
    evaluated: int = 0
    """Query points the decoder evaluated (coarse-to-fine), 0 when no extraction ran."""
    edit_mask: np.ndarray | None = None
    """For 'edit': the dilated 3D mask, (N, N, N) bool in (Z, Y, X) cell order."""


@dataclass
class Reference:
    """The current shape seen from a view."""

    sketch: np.ndarray
    """(256, 256) float32, 1 = stroke: ``lines.sketch_of`` of the rendered maps."""
    depth: np.ndarray
    """(256, 256) float32 front depth, 1 = background."""
    back: np.ndarray
    """(256, 256) float32 back depth, 1 = background."""
    mask: np.ndarray
    """(256, 256) bool silhouette."""


@dataclass(frozen=True)
class _State:
    """One entry of the history (and the current state). ``base`` lives on the CPU."""

    base: torch.Tensor | None
    base_scale: float
    scale: float
    verts: np.ndarray | None  # (V, 3) float64
    faces: np.ndarray | None  # (F, 3) int32
    n_views: int
    mirror: str | None = None  # the Session.mirror its mesh was extracted with
    kind: str = ""  # the step that made it: first, refine, edit, scale, mirror, mesh, points, loaded
    view: tuple[float, float] | None = None  # (azimuth, elevation) of that step's sketch, if it had one
    fitted: bool = False  # made by open_mesh, or from a state that was: extracted with Session.fitted_rule
    # a masked edit (and a scale or mirror step of one): the field outside the edit's dilated 3D mask is the
    # shape's before the edit, not the edited tensor's (the encoder sees the whole tensor, so a local change of
    # A moved the surface everywhere). ``weight`` (1, 1, N, N, N) float32 at ``base_scale``: where ``base``'s
    # field counts (1 inside the mask, 0 outside the dilated mask); ``below``: the field under it, as
    # ((tensor, weight or None), ...) from the bottom up, at ``base_scale`` too (``Session._edit_stack``)
    weight: torch.Tensor | None = None
    below: tuple = ()


_EMPTY = _State(None, 1.0, 1.0, None, None, 0, kind="empty")


# ----------------------------------------------------------------------------------------------
# input checks (shared with the CLI)
# ----------------------------------------------------------------------------------------------


def check_sketch(sketch, allow_empty: bool = False) -> np.ndarray:
    """A (256, 256) float32 sketch in [0, 1] (stroke = 1.0) from an array, or a clear ValueError.

    bool and uint8 (0..255) arrays are accepted; stroke pixels are values >= 0.5. An empty sketch
    is an error unless ``allow_empty`` (a session with a point cloud: cloud-only completion)."""
    s = np.asarray(sketch)
    if s.shape != (IMG, IMG):
        raise ValueError(f"the sketch must be a {IMG}x{IMG} image, got shape {s.shape}")
    if s.dtype == np.uint8:
        s = s.astype(np.float32) / 255.0
    elif s.dtype == bool or np.issubdtype(s.dtype, np.number):
        s = s.astype(np.float32)
    else:
        raise ValueError(f"the sketch must be numeric, got dtype {s.dtype}")
    if not np.isfinite(s).all():
        raise ValueError("the sketch contains NaN or infinite values")
    if s.min() < -1e-3 or s.max() > 1.0 + 1e-3:
        raise ValueError(f"sketch values must lie in [0, 1] (stroke = 1.0), got [{s.min():g}, {s.max():g}]")
    s = np.clip(s, 0.0, 1.0)
    strokes = int((s >= 0.5).sum())
    if strokes == 0 and not allow_empty:
        raise ValueError("the sketch is empty (no stroke pixels); draw something first")
    if strokes > 0.5 * s.size:
        raise ValueError(f"the sketch looks inverted: {100 * strokes / s.size:.0f}% of its pixels are "
                         "strokes (strokes must be 1.0 on a 0.0 background)")
    return np.ascontiguousarray(s)


def check_later_depth(mode) -> str:
    from .nets.config import LATER_DEPTH

    if mode not in LATER_DEPTH:
        raise ValueError(f"later_depth must be one of {', '.join(LATER_DEPTH)}, got {mode!r}")
    return mode


def check_view(view) -> View:
    """A ``View`` from a View or an (azimuth, elevation) pair; elevation in [-90, 90], no NaN."""
    if not isinstance(view, View):
        try:
            az, el = view
            view = View(float(az), float(el))
        except (TypeError, ValueError) as e:
            raise ValueError(f"a view is a cameras.View or an (azimuth, elevation) pair, got {view!r}") from e
    az, el = float(view.azimuth), float(view.elevation)
    if not (math.isfinite(az) and math.isfinite(el)):
        raise ValueError(f"the view must be finite, got azimuth {az}, elevation {el}")
    if not -90.0 <= el <= 90.0:
        raise ValueError(f"the elevation must lie in [-90, 90] degrees, got {el:g}")
    return View(az, el)


def check_mask(mask) -> np.ndarray:
    """A (256, 256) bool edit mask (nonzero pixels = edit region), or a clear ValueError."""
    m = np.asarray(mask)
    if m.shape != (IMG, IMG):
        raise ValueError(f"the edit mask must be a {IMG}x{IMG} image, got shape {m.shape}")
    if not (m.dtype == bool or np.issubdtype(m.dtype, np.number)):
        raise ValueError(f"the edit mask must be numeric or bool, got dtype {m.dtype}")
    if m.dtype != bool and not np.isfinite(m).all():
        raise ValueError("the edit mask contains NaN or infinite values")
    m = m != 0
    if not m.any():
        raise ValueError("the edit mask is empty (no pixel marked for editing)")
    return m


def auto_threads() -> int:
    """Torch threads for this machine now: the CPUs not already kept busy by other processes
    (``cpu_count - 1-minute load average``, at least 1)."""
    n = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this platform
        return n
    return max(1, min(n, int(n - load + 0.5)))


def set_threads(threads: int | str) -> int:
    """``torch.set_num_threads`` (process-wide) to ``threads`` (``"auto"``: ``auto_threads()``; at
    least 1); returns the threads torch uses now."""
    torch.set_num_threads(auto_threads() if threads == "auto" else max(1, int(threads)))
    return torch.get_num_threads()


def limit_malloc_fragmentation(threshold_mb: int = 4) -> bool:
    """glibc only, process-wide, opt-in for long sessions: serve allocations of at least
    ``threshold_mb`` with mmap so that freed feature volumes go back to the OS. glibc's dynamic
    threshold otherwise moves 16-32 MB tensors onto the heap, where freed blocks stay mapped: RSS
    then grows ~32 MB per step until the history is full instead of the 16 MB the history holds.
    Returns whether the setting was applied."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        return bool(libc.mallopt(-3, int(threshold_mb) << 20))  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        return False


MAX_EDIT_LAYERS = 8
"""Consecutive masked edits whose earlier fields the session keeps (each a feature tensor, 16 MB at 64\u00b3, and an
encoder pass per extraction); past that the oldest is dropped, and its region reads the next one's field."""


def edit_weight(dilated: np.ndarray) -> torch.Tensor:
    """The (1, 1, N, N, N) float32 weight of an edit's field from its dilated 3D mask (N, N, N) bool: the mask
    eroded by one cell. Sampled trilinearly it is exactly 0 at every point outside the dilated mask's cells (so
    there the field is the one before the edit, bit for bit) and 1 well inside."""
    from scipy import ndimage

    core = ndimage.binary_erosion(np.asarray(dilated, bool), structure=np.ones((3, 3, 3), bool), border_value=1)
    return torch.from_numpy(core.astype(np.float32)).view(1, 1, *core.shape)


def sample_weight(w: torch.Tensor, p: np.ndarray) -> np.ndarray:
    """A (1, 1, N, N, N) weight (cells over [-0.5, 0.5]^3, (Z, Y, X)) at (M, 3) points, trilinear, 0 outside."""
    grid = torch.from_numpy(np.ascontiguousarray(p, np.float32) * 2.0).to(w.device).view(1, -1, 1, 1, 3)
    w = F.grid_sample(w, grid, mode="bilinear", padding_mode="zeros", align_corners=False).view(-1).cpu().numpy()
    return np.where(w > 1 - 1e-6, np.float32(1), w)  # well inside: 1 exactly (8 weights' sum may miss it)


def _edited_field(fns: list, weights: list):
    """The occupancy of a stack of masked edits: ``fns[j]`` the field of layer j's tensor, ``weights[j]`` where it
    counts ((1, 1, N, N, N), None for the bottom layer); layer j's field is ``w * fns[j] + (1 - w) * layer j - 1``,
    with only the points each weight needs decoded (the points outside an edit read the layer below exactly)."""

    def at(j: int, p: np.ndarray) -> np.ndarray:
        if j == 0 or weights[j] is None:
            return fns[j](p)
        w = sample_weight(weights[j], p)
        out = np.zeros(len(p), np.float32)
        hi, lo = w > 0, w < 1
        if hi.any():
            out[hi] = w[hi] * fns[j](np.ascontiguousarray(p[hi]))
        if lo.any():
            out[lo] += (1 - w[lo]) * at(j - 1, np.ascontiguousarray(p[lo]))
        return out

    return lambda p: at(len(fns) - 1, p)


def _scaled_mesh(mesh: trimesh.Trimesh, factor: float) -> trimesh.Trimesh:
    return trimesh.Trimesh(np.asarray(mesh.vertices) * factor, np.asarray(mesh.faces), process=False)


def resample_features(a: torch.Tensor, factor: float) -> torch.Tensor:
    """A (B, C, N, N, N) volume over [-0.5, 0.5]^3 scaled by ``factor`` about the origin:
    ``out(p) = a(p / factor)``, trilinear, border padding (float32)."""
    if a.ndim != 5:
        raise ValueError(f"expected a (B, C, N, N, N) volume, got {tuple(a.shape)}")
    b = a.shape[0]
    theta = torch.zeros(b, 3, 4, dtype=torch.float32, device=a.device)
    theta[:, 0, 0] = theta[:, 1, 1] = theta[:, 2, 2] = 1.0 / float(factor)
    grid = F.affine_grid(theta, list(a.shape), align_corners=False)
    return F.grid_sample(a.float(), grid, mode="bilinear", padding_mode="border", align_corners=False)


# ----------------------------------------------------------------------------------------------
# the session
# ----------------------------------------------------------------------------------------------


def _one_thread(method):
    """Run a public ``Session`` method under the session's one-thread guard."""

    @functools.wraps(method)
    def guarded(self, *args, **kwargs):
        with self._exclusive():
            return method(self, *args, **kwargs)

    return guarded


class Session:
    """An interactive modeling session for one category (see the module docstring).

    Args:
        category: 'chair' or 'airplane' (``weights.REGISTRY``).
        model: a ``GASketch``; None loads the category's bundled weights (``weights.load_model``;
            a ``WeightsError`` propagates with its message). The model is put in eval mode.
        device: device name for ``config.resolve_device``; None: the model's device if a model is
            given, else the configured default (CPU).
        history: how many past states undo can go back (>= 0).
        resolution: marching-cubes grid (cells per side); the coarse-to-fine extraction starts at
            ``min(base_resolution, resolution)`` and doubles up to it (a power-of-two multiple).
        bf16: use bf16 autocast where the device runs it natively *and* the model's config allows
            it (``NetConfig.bf16``); tensors kept between steps are float32 either way.
        rule: the coarse-to-fine extraction (``extract.Rule``). The default, ``DEFAULT_RULE``,
            was tuned on the trained fields, whose thin parts and fragments fall between the
            corners of a 32^3 grid (BENCHMARKS.md); ``LEGACY_RULE`` is the rule before
            2026-12-14, which replays of older recordings use.
        threads: if given, ``torch.set_num_threads(threads)`` (process-wide); ``"auto"`` picks
            ``auto_threads()``. On a CPU shared with other busy processes one thread can be several
            times faster than two (OpenMP waits for descheduled threads; see BENCHMARKS.md).
        points: an optional partial point cloud (N, 3) that conditions every step (``set_points``);
            needs completion weights.
    """

    def __init__(self, category: str, model=None, device=None, history: int = 32, resolution: int = 128,
                 bf16: bool = True, rule: Rule = DEFAULT_RULE, threads: int | str | None = None, points=None):
        if not isinstance(history, int) or history < 0:
            raise ValueError(f"history must be an integer >= 0, got {history!r}")
        base = min(rule.base_resolution, int(resolution))
        levels = math.log2(int(resolution) / base) if resolution > 0 else -1
        if resolution < 4 or levels != int(levels):
            raise ValueError(f"resolution must be 4..{rule.base_resolution} or {rule.base_resolution} "
                             f"times a power of two, got {resolution}")
        if threads is not None:
            set_threads(threads)
        self.history = history
        self.resolution = int(resolution)
        self.rule = rule
        self._bf16_wanted = bool(bf16)
        self._lock = threading.RLock()
        self.decode_chunk = DECODE_CHUNK
        self.clip_to_sphere = True
        self.threshold = 0.5
        """The occupancy level sigma of the surface (the paper's 0.5); only diagnostics such as
        ``scripts/cd_split.py --threshold`` change it."""
        self._mirror: str | None = None
        self._later_depth: str | None = None
        self._undo: deque[_State] = deque(maxlen=history)
        self._redo: list[_State] = []
        self._points: np.ndarray | None = None
        self._cloud: tuple[float, torch.Tensor] | None = None  # (scale, voxelized volume) cache
        self._install(category, model, device)
        self._set_current(_EMPTY, None, None)
        if points is not None:
            self.set_points(points)

    @property
    def later_depth(self) -> str:
        """How Sketch2Depth reads a sketch after the first view (``nets.config.LATER_DEPTH``):
        "reference", t*(S, d, theta) with d rendered from the current shape (the paper's Eq. 2);
        "sketch", the first-view t(S, theta) for every view; "silhouette", t's silhouette filled
        with t*'s depths (``GASketch.depth_in_silhouette``). Default: the weights' own
        (``NetConfig.later_depth``: the mode their agg stage trained with, unless
        ``export-weights --later-depth`` gave the bundle another); setting it overrides that
        (``eval --later-depth``), None returns to it. Recorded with the engine settings."""
        if self._later_depth is not None:
            return self._later_depth
        return getattr(getattr(self.model, "cfg", None), "later_depth", "reference")

    @later_depth.setter
    def later_depth(self, mode: str | None) -> None:
        self._later_depth = None if mode is None else check_later_depth(mode)

    @property
    def mirror(self) -> str | None:
        """Mirror symmetry of the extracted shapes about the plane x = 0 (``extract.MIRRORS``):
        "mean", every step's mesh is the surface of the mean of the field at (x, y, z) and at
        (-x, y, z); None (default, the paper's method): the field as the networks give it. The
        feature tensor A is the same either way; only extraction changes. Setting it changes
        the next steps; ``set_mirror`` also re-extracts the current shape as an undoable step.
        Undo and redo bring back the setting of the state they restore. Recorded per step."""
        return self._mirror

    @mirror.setter
    def mirror(self, mode: str | None) -> None:
        self._mirror = check_mirror(mode)

    # -- model -----------------------------------------------------------------------------------

    def _install(self, category: str, model, device) -> None:
        from . import weights
        from .nets.pipeline import GASketch

        if category not in weights.REGISTRY:
            raise ValueError(f"unknown category {category!r}; known: {', '.join(weights.REGISTRY)}")
        if model is None:
            dev = resolve_device(device)
            model, description = weights.load_model(category, dev)
        else:
            description = {"source": "given model"}
            if device is not None:
                model = model.to(resolve_device(device))
        if not isinstance(model, GASketch):
            raise TypeError(f"the session needs a GASketch model, got {type(model).__name__}")
        model.eval()
        self.model = model
        self.category = category
        self.description = description
        self.device = next(model.parameters()).device
        self.grid = model.cfg.grid
        self.bf16 = self._bf16_wanted and bool(model.cfg.bf16) and bf16_available(self.device)
        self._proj_cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _autocast(self):
        return autocast_context(self.device, True) if self.bf16 else contextlib.nullcontext()

    @property
    def bf16_possible(self) -> bool:
        """Whether this model on this device can run bf16 autocast natively (``NetConfig.bf16`` and
        ``bf16_available``): what ``use_bf16(True)`` gives."""
        return bool(self.model.cfg.bf16) and bf16_available(self.device)

    def use_bf16(self, wanted: bool) -> bool:
        """Run the next steps under bf16 autocast when ``wanted`` and ``bf16_possible``, else in fp32
        (a replay reproducing each recorded step's precision); returns whether they will."""
        self.bf16 = bool(wanted) and self.bf16_possible
        return self.bf16

    def about(self, identity: dict | None = None) -> list[tuple[str, str]]:
        """What this session runs on, as (label, text) rows for an About box: the category, the
        weights (``identity`` as ``recording.weights_identity`` gives it) with their description
        (training data, recipe), the network's size, the device, precision and torch threads, the
        feature grid, the mesh resolution and the later views' depth."""
        from .recording import describe_weights
        from .weights import description_rows

        rows = [("category", self.category), ("weights", describe_weights(identity))]
        if identity and identity.get("path"):
            rows.append(("path", str(identity["path"])))
        rows += [r for r in description_rows(self.description) if r[0] != "category"]
        sd = self.model.state_dict()
        threads = torch.get_num_threads()
        values = sum(v.numel() for v in sd.values())
        rows += [("network", f"{self.model.cfg.variant}, {len(sd)} tensors, {values:,} values"),
                 ("device", f"{self.device}, {'bf16 autocast' if self.bf16 else 'fp32'}, "
                            f"{threads} torch thread{'s' if threads != 1 else ''}"),
                 ("grid", f"{self.grid}\u00b3 features, meshes at {self.resolution}\u00b3"),
                 ("later views' depth", self.later_depth)]
        return rows

    @contextlib.contextmanager
    def _exclusive(self):
        if not self._lock.acquire(blocking=False):
            raise RuntimeError("the Session is being used from two threads at once; call it from one "
                               "worker thread only")
        try:
            yield
        finally:
            self._lock.release()

    # -- state -----------------------------------------------------------------------------------

    @property
    def A(self) -> torch.Tensor | None:
        """(1, C, N, N, N) float32 aggregated features of the current (scaled) shape, or None."""
        return self._A

    @property
    def A_unscaled(self) -> torch.Tensor | None:
        """The last tensor a network produced (``A`` is resampled from it by scale / base_scale)."""
        return self._cur.base

    @property
    def mesh(self) -> trimesh.Trimesh | None:
        """The current mesh (None before the first step; may have 0 faces)."""
        return self._mesh

    @property
    def scale(self) -> float:
        return self._cur.scale

    @property
    def base_scale(self) -> float:
        return self._cur.base_scale

    @property
    def n_views(self) -> int:
        return self._cur.n_views

    @property
    def fitted(self) -> bool:
        """Whether the current shape was opened from a mesh (``open_mesh``), or made from one that
        was: it is extracted with ``fitted_rule``."""
        return self._cur.fitted

    @property
    def can_undo(self) -> bool:
        return len(self._undo) > 0

    @property
    def can_redo(self) -> bool:
        return len(self._redo) > 0

    @property
    def history_sizes(self) -> tuple[int, int]:
        """(undo entries, redo entries); undo + redo <= history."""
        return len(self._undo), len(self._redo)

    def _set_current(self, state: _State, a: torch.Tensor | None, mesh: trimesh.Trimesh | None) -> float:
        """Make ``state`` current with its (device) tensor and mesh (and, for a shape, the mirror
        setting it was extracted with); builds the ray caster first, so that when that fails nothing
        changes. Returns the seconds spent building it."""
        renderer = None
        t = time.perf_counter()
        if mesh is not None and len(mesh.faces):
            from .render import Renderer

            renderer = Renderer(mesh)
        t = time.perf_counter() - t
        self._cur = state
        if state.base is not None:
            self._mirror = state.mirror
        self._A = a
        self._mesh = mesh
        self._renderer = renderer
        return t

    def _commit(self, state: _State, a: torch.Tensor, mesh: trimesh.Trimesh) -> float:
        """A new step: the current state goes onto the undo stack, the redo branch is dropped (only
        once the new state is current: a step that fails changes nothing)."""
        prev = self._cur
        t = self._set_current(state, a, mesh)
        self._undo.append(prev)
        self._redo.clear()
        return t

    def _restore(self, state: _State) -> None:
        if state.base is None:
            self._set_current(state, None, None)
            return
        base = state.base.to(self.device)
        a = base if state.scale == state.base_scale else resample_features(base, state.scale / state.base_scale)
        mesh = trimesh.Trimesh(state.verts.astype(np.float64), state.faces.astype(np.int64), process=False)
        self._set_current(state, a, mesh)

    def _state(self, base: torch.Tensor, base_scale: float, scale: float, mesh: trimesh.Trimesh,
               n_views: int, kind: str = "", view: View | None = None, stack=None) -> _State:
        weight, below = (None, ()) if stack is None else stack
        return _State(base.detach().to("cpu"), float(base_scale), float(scale),
                      np.array(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32).copy(),
                      int(n_views), self._mirror, kind, None if view is None else view.as_tuple(),
                      self._cur.fitted or kind == "mesh", weight, below)

    def _edit_stack(self, dilated: np.ndarray) -> tuple:
        """(weight, below) of a masked edit of the current state with dilated 3D mask ``dilated``, at the
        current scale: the current field (its tensor at this scale and its own stack) goes under the edit."""
        cur = self._cur
        rel = cur.scale / cur.base_scale

        def at_scale(t):
            return t if t is None or rel == 1.0 else resample_features(t, rel)

        below = tuple((at_scale(a), at_scale(w)) for a, w in cur.below)
        below += ((cur.base if rel == 1.0 else self._A.detach().float().cpu(), at_scale(cur.weight)),)
        return edit_weight(dilated), below[-MAX_EDIT_LAYERS:] if len(below) > MAX_EDIT_LAYERS else below

    def _layers(self, state: _State, scale: float) -> list:
        """``state``'s stack at ``scale`` on the device, bottom first: [(tensor, weight or None), ...] without its
        own tensor (empty for a state that is not a masked edit's)."""
        if state.weight is None:
            return []
        rel = float(scale) / state.base_scale

        def dev(t):
            if t is None:
                return None
            t = t.to(self.device).float()
            return t if rel == 1.0 else resample_features(t, rel)

        out = [(dev(a), dev(w)) for a, w in state.below]
        return out + [(None, dev(state.weight))]

    def _result(self, kind: str, t0: float, timings=None, evaluated=0, edit_mask=None) -> StepResult:
        mesh = self._mesh if self._mesh is not None else trimesh.Trimesh()
        return StepResult(mesh, kind, time.perf_counter() - t0, self.n_views, self.scale, dict(timings or {}),
                          evaluated, edit_mask)

    # -- the pipeline pieces -----------------------------------------------------------------------

    def _render(self, view: View, mesh: trimesh.Trimesh | None = None):
        """Maps of ``mesh`` (default: the current mesh, with its cached ray caster) at ``view``;
        None when there is no surface."""
        from .render import Renderer

        if mesh is None:
            r = self._renderer
        else:
            r = Renderer(mesh) if len(mesh.faces) else None
        return None if r is None else r.render(view, back=True)

    def _cell_pixels(self, view: View) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For the N^3 cell centres (``grid_points`` order, (Z, Y, X)) at ``view``: the flat index
        of the nearest pixel (N^3,) int64, whether it lies in the image (N^3,) bool, and the
        centre's depth (N^3,) float32 (``cameras.project``, the lifting encoder's projection).
        Cached per view."""
        key = view.as_tuple()
        hit = self._proj_cache.get(key)
        if hit is None:
            row, col, z = project(grid_points(self.grid).reshape(-1, 3), view)
            r, c = np.floor(row + 0.5).astype(np.int64), np.floor(col + 0.5).astype(np.int64)
            valid = (r >= 0) & (r < IMG) & (c >= 0) & (c < IMG)
            hit = (np.where(valid, r * IMG + c, 0), valid, z.astype(np.float32))
            if len(self._proj_cache) >= 64:
                self._proj_cache.clear()
            self._proj_cache[key] = hit
        return hit

    def edit_mask_3d(self, mask2d: np.ndarray, depth, d_front: np.ndarray, d_back: np.ndarray,
                     view: View) -> tuple[np.ndarray, np.ndarray]:
        """The 3D editing mask of Eq. 3 and its k = 5 dilation, (N, N, N) bool each, (Z, Y, X).

        mask2d (256, 256) bool; depth D (256, 256) (or (1, 1, 256, 256) tensor) predicted by
        Sketch2Depth; d_front / d_back (256, 256) front / back depth of the current mesh
        (1 = background). A cell is in the mask iff its centre's nearest pixel is masked, shows a surface (of D or of
        the current shape: a background pixel of both has nothing to add or remove, and took the cells at the far
        end of the cube, z ~ 1) and its depth z lies in [D_min - h, D_max + h] there, h = half a cell."""
        from scipy import ndimage

        n = self.grid
        d = depth.detach().float().cpu().numpy() if isinstance(depth, torch.Tensor) else np.asarray(depth)
        d = d.reshape(IMG, IMG).astype(np.float32)
        df = np.asarray(d_front, np.float32).reshape(IMG, IMG)
        db = np.asarray(d_back, np.float32).reshape(IMG, IMG)
        d_min = np.minimum(d, df)
        d_max = np.minimum(np.maximum(d, df), db)
        pix, valid, z = self._cell_pixels(view)
        h = 0.5 / n
        surface = (d < BG_DEPTH) | (df < BG_DEPTH)
        m3 = valid & (np.asarray(mask2d, bool) & surface).reshape(-1)[pix]
        m3 &= (z >= d_min.reshape(-1)[pix] - h) & (z <= d_max.reshape(-1)[pix] + h)
        m3 = m3.reshape(n, n, n)
        # the 3D max-pool of the paper (kernel k, stride 1, pad k // 2), separably
        dil = ndimage.maximum_filter(m3, size=MASK_DILATION, mode="constant", cval=False)
        return m3, dil

    def _masked_edit(self, prev: torch.Tensor, D, V: torch.Tensor, m2: np.ndarray, maps, view: View,
                     timings: dict) -> tuple[torch.Tensor, np.ndarray]:
        """The paper's replace, aggregate, replace (Eq. 4) of ``V`` into ``prev`` inside the dilated
        3D mask of ``m2`` at ``view`` (``maps``: the current shape's depths there, or None).
        Returns (A, the dilated mask); outside the mask A is ``prev`` copied exactly."""
        df = maps.depth if maps is not None else np.full((IMG, IMG), BG_DEPTH, np.float32)
        db = maps.back if maps is not None else df
        tm = time.perf_counter()
        _, dil_np = self.edit_mask_3d(m2, D, df, db, view)
        dil = torch.from_numpy(dil_np).to(self.device).view(1, 1, *dil_np.shape)
        timings["mask"] = timings.get("mask", 0.0) + time.perf_counter() - tm
        a1 = torch.where(dil, V, prev)  # replace
        a2 = self.model.aggregate(a1, V, n_prev=self.n_views)  # aggregate
        return torch.where(dil, a2, prev), dil_np  # replace

    def _occ_fn(self, feats, radius: float | None, counter: list):
        """Occupancy probabilities of (M, 3) points; points farther than ``radius`` from the
        origin read 0 (outside) without a decoder call. ``counter[0]`` counts decoded points."""

        def occ(p: np.ndarray) -> np.ndarray:
            if radius is None:
                q, keep = p, None
            else:
                keep = np.einsum("ij,ij->i", p, p) <= radius * radius
                q = np.ascontiguousarray(p[keep])
            counter[0] += len(q)
            if not len(q):
                return np.zeros(len(p), np.float32)
            pts = torch.from_numpy(q).to(self.device).view(1, -1, 3)
            vals = torch.sigmoid(self.model.decode(feats, pts))[0].float().cpu().numpy()
            if keep is None:
                return vals
            out = np.zeros(len(p), np.float32)
            out[keep] = vals
            return out

        return occ

    def clip_radius(self, scale: float | None = None) -> float | None:
        """Shapes are normalized into the sphere of radius 0.5 (DESIGN.md); at accumulated scale
        ``s`` they fit in radius 0.5 * max(1, s). Coarse-to-fine extraction does not ask the
        decoder beyond that radius plus ``CLIP_PAD`` (those corners read "outside"), which
        skips ~25 % of the cube at scale 1 and drops floaters in the cube's corners. None
        when ``clip_to_sphere`` is off or the sphere covers the cube."""
        s = self.scale if scale is None else float(scale)
        r = 0.5 * max(1.0, s) + CLIP_PAD
        return r if self.clip_to_sphere and r < math.sqrt(3) / 2 else None

    @property
    def fitted_rule(self) -> Rule:
        """The extraction rule of shapes made by ``open_mesh`` (and of every step after one): ``rule``
        with a coarse grid of at least ``mesh_fit.FITTED_BASE_RESOLUTION``. A fitted field is sharper
        than the networks' own, and the default 16^3 grid's corners missed a real chair's legs."""
        from .mesh_fit import FITTED_BASE_RESOLUTION

        b = max(int(self.rule.base_resolution), FITTED_BASE_RESOLUTION)
        return self.rule if b == self.rule.base_resolution else dataclasses.replace(self.rule, base_resolution=b)

    def extraction(self, a: torch.Tensor | None = None, dense: bool = False, resolution: int | None = None,
                   timings: dict | None = None, scale: float | None = None, fitted: bool | None = None,
                   state: _State | None = None) -> Extraction:
        """Occupancy corner grid of ``a`` (default: the current A, at ``scale``, default the
        current scale): coarse-to-fine within ``clip_radius`` (default), or dense over the whole
        cube (the official code's path, kept for comparison). ``evaluated`` counts the points
        the decoder saw. ``fitted`` (default: whether the current state is): extract with
        ``fitted_rule``. ``state`` (default: the current one when ``a`` is the current A): the state whose
        masked edits keep the field outside their masks as it was."""
        if state is None and (a is None or a is self._A):
            state = self._cur
        a = self._A if a is None else a
        if a is None:
            raise ValueError("there is no shape yet")
        res = resolution or self.resolution
        timings = {} if timings is None else timings
        counter = [0]
        with torch.inference_mode(), self._autocast():
            t = time.perf_counter()
            layers = [] if state is None else self._layers(state, self.scale if scale is None else scale)
            if layers:
                layers[-1] = (a, layers[-1][1])
            feats = [self.model.encode(x) for x, _ in layers] if layers else [self.model.encode(a)]
            timings["encode"] = time.perf_counter() - t
            t = time.perf_counter()
            radius = None if dense else self.clip_radius(scale)
            fns = [self._occ_fn(f, radius, counter) for f in feats]
            occ = fns[0] if not layers else _edited_field(fns, [w for _, w in layers])
            ext = Extractor(occ, self.threshold, batch=self.decode_chunk, mirror=self._mirror)
            fitted = self._cur.fitted if fitted is None else fitted
            out = ext.dense(res) if dense else ext.extract(res, self.fitted_rule if fitted else self.rule)
            timings["extract"] = time.perf_counter() - t
        return Extraction(out.values, out.resolution, counter[0])

    def _mesh_of(self, a: torch.Tensor, timings: dict, scale: float, fitted: bool | None = None,
                 state: _State | None = None) -> tuple[trimesh.Trimesh, int]:
        ext = self.extraction(a, timings=timings, scale=scale, fitted=fitted, state=state)
        t = time.perf_counter()
        mesh = mesh_from_grid(ext.values, ext.resolution, self.threshold)
        timings["marching_cubes"] = time.perf_counter() - t
        return mesh, ext.evaluated

    def _cloud_volume(self, scale: float) -> torch.Tensor | None:
        """The lifting's extra volume (1, k, N, N, N): the voxelized cloud at ``scale`` (cached),
        zeros without a cloud; None for sketch-only models (k = 0)."""
        k = int(self.model.cfg.lift_extra_channels)
        if not k:
            return None
        n = self.grid
        if self._points is None:
            return torch.zeros(1, k, n, n, n, device=self.device)
        if self._cloud is None or self._cloud[0] != float(scale):
            from .pointcloud import voxelize

            vol = torch.from_numpy(voxelize(self._points * float(scale), n)).to(self.device)
            self._cloud = (float(scale), vol.view(1, 1, n, n, n))
        return self._cloud[1]

    def _features(self, s: np.ndarray, view: View, ref_mesh_maps, timings: dict, scale: float | None = None,
                  mirrored: bool = False):
        """(S, D, V) tensors of a sketch: D = t(S) without reference maps, else t*(S, d); the
        lifting sees the point cloud at ``scale`` (default: the current scale), if one is set, and
        its mirror image about x = 0 with ``mirrored`` (the scene of a mirrored edit)."""
        S = torch.from_numpy(s).to(self.device).view(1, 1, IMG, IMG)
        cams = as_cameras(view, self.device)
        D = None
        t = time.perf_counter()
        if self.model.cfg.uses_depth:
            mode = self.later_depth
            if (ref_mesh_maps is None and self._A is None) or mode == "sketch":
                D = self.model.depth(S, cams, hard=True)
            else:
                d = ref_mesh_maps.depth if ref_mesh_maps is not None else np.full((IMG, IMG), BG_DEPTH, np.float32)
                ref = torch.from_numpy(np.ascontiguousarray(d, np.float32)).to(self.device).view(1, 1, IMG, IMG)
                if mode == "silhouette":
                    D = self.model.depth_in_silhouette(S, cams, ref)
                else:
                    D = self.model.depth(S, cams, ref_depth=ref, hard=True)
        timings["depth"] = timings.get("depth", 0.0) + time.perf_counter() - t
        t = time.perf_counter()
        cloud = self._cloud_volume(self.scale if scale is None else scale)
        if mirrored and cloud is not None:
            cloud = cloud.flip(-1)  # (1, k, Z, Y, X) cells about x = 0: cell i <-> N - 1 - i
        V = self.model.lift(S, D, cams, cloud)
        timings["lift"] = timings.get("lift", 0.0) + time.perf_counter() - t
        return S, D, V

    # -- public steps ---------------------------------------------------------------------------

    @_one_thread
    def generate(self, sketch: np.ndarray, view: View, mask: np.ndarray | None = None) -> StepResult:
        """One sketch: the first view, a refinement, or (with ``mask``) a masked edit."""
        t0 = time.perf_counter()
        s = check_sketch(sketch, allow_empty=self._points is not None)
        view = check_view(view)
        m2 = None
        if mask is not None:
            m2 = check_mask(mask)
            if self._A is None:
                raise ValueError("an edit mask needs an existing shape; generate from a sketch first")
            if not self.model.cfg.uses_depth:
                raise ValueError(f"masked editing needs the Sketch2Depth prior (variant "
                                 f"{self.model.cfg.variant!r} has none)")
        timings: dict[str, float] = {}
        edit_mask = None
        with torch.inference_mode(), self._autocast():
            maps = None
            if self._A is not None:
                t = time.perf_counter()
                maps = self._render(view)
                timings["render"] = time.perf_counter() - t
            S, D, V = self._features(s, view, maps, timings)
            t = time.perf_counter()
            if self._A is None:
                kind, a = "first", V
            elif m2 is None:
                kind = "refine"
                a = self.model.aggregate(self._A, V, n_prev=self.n_views)
            else:
                kind = "edit"
                a, edit_mask = self._masked_edit(self._A, D, V, m2, maps, view, timings)
                if self._mirror is not None:
                    # the same edit seen in the mirror (view (-az, el), images flipped left to right),
                    # so that an edit on one side is made on both and the mean does not halve it
                    vm = view.mirrored()
                    tm = time.perf_counter()
                    maps_m = self._render(vm)
                    timings["render"] = timings.get("render", 0.0) + time.perf_counter() - tm
                    _, Dm, Vm = self._features(mirror_image(s), vm, maps_m, timings, mirrored=True)
                    t += time.perf_counter() - tm  # rendering and features are not aggregation
                    a, mirrored = self._masked_edit(a, Dm, Vm, mirror_image(m2), maps_m, vm, timings)
                    edit_mask = edit_mask | mirrored
            timings["aggregate"] = time.perf_counter() - t - timings.get("mask", 0.0)
            a = a.float()
        stack = None if edit_mask is None else self._edit_stack(edit_mask)
        probe = None if stack is None else _State(None, self.scale, self.scale, None, None, 0, weight=stack[0],
                                                  below=stack[1])
        mesh, evaluated = self._mesh_of(a, timings, self.scale, state=probe if probe is not None else _EMPTY)
        st = self._state(a, self.scale, self.scale, mesh, self.n_views + 1, kind, view, stack)
        timings["bvh"] = self._commit(st, a, mesh)
        res = self._result(kind, t0, timings, evaluated, edit_mask)
        log.debug("%s step in %.3f s: %s", kind, res.seconds, timings)
        return res

    @_one_thread
    def edit_region(self, sketch: np.ndarray, view: View, mask: np.ndarray) -> np.ndarray:
        """The (N, N, N) bool cells, (Z, Y, X), that ``generate(sketch, view, mask)`` would change:
        the dilated 3D mask of the edit (with mirror symmetry on, its mirror image's too), from the
        same Sketch2Depth depths and current mesh. Nothing of the session changes."""
        s = check_sketch(sketch, allow_empty=True)
        view = check_view(view)
        m2 = check_mask(mask)
        if self._A is None:
            raise ValueError("an edit mask needs an existing shape; generate from a sketch first")
        if not self.model.cfg.uses_depth:
            raise ValueError(f"masked editing needs the Sketch2Depth prior (variant {self.model.cfg.variant!r} has none)")
        region = None
        with torch.inference_mode(), self._autocast():
            sides = [(s, view, m2, False)]
            if self._mirror is not None:
                sides.append((mirror_image(s), view.mirrored(), mirror_image(m2), True))
            for img, v, m, mirrored in sides:
                maps = self._render(v)
                _, D, _ = self._features(img, v, maps, {}, mirrored=mirrored)
                df = maps.depth if maps is not None else np.full((IMG, IMG), BG_DEPTH, np.float32)
                db = maps.back if maps is not None else df
                _, dil = self.edit_mask_3d(m, D, df, db, v)
                region = dil if region is None else region | dil
        return region

    @_one_thread
    def set_scale(self, total: float, sketch: np.ndarray | None = None, view: View | None = None) -> StepResult:
        """Scale the shape to ``total`` (accumulated, relative to the first shape) by resampling
        ``A_unscaled``; with ``sketch`` and ``view``, apply that sketch as a refinement in the same
        step. ``zoom(f)`` is ``set_scale(scale * f)``."""
        t0 = time.perf_counter()
        total = float(total)
        if not math.isfinite(total) or not SCALE_RANGE[0] <= total <= SCALE_RANGE[1]:
            raise ValueError(f"the scale must lie in [{SCALE_RANGE[0]}, {SCALE_RANGE[1]}], got {total}")
        if (sketch is None) != (view is None):
            raise ValueError("give both a sketch and its view, or neither")
        if self._A is None:
            raise ValueError("there is no shape to scale yet; generate from a sketch first")
        s = check_sketch(sketch, allow_empty=self._points is not None) if sketch is not None else None
        view = check_view(view) if view is not None else None
        cur = self._cur
        timings: dict[str, float] = {}
        t = time.perf_counter()
        base = cur.base.to(self.device)
        rel = total / cur.base_scale
        a_s = base if rel == 1.0 else resample_features(base, rel)
        timings["resample"] = time.perf_counter() - t
        if s is None:
            mesh, evaluated = self._mesh_of(a_s, timings, total, state=cur)
            st = _State(cur.base, cur.base_scale, total, np.array(mesh.vertices, np.float64),
                        np.asarray(mesh.faces, np.int32).copy(), cur.n_views, self._mirror, "scale", fitted=cur.fitted,
                        weight=cur.weight, below=cur.below)
            timings["bvh"] = self._commit(st, a_s, mesh)
            return self._result("scale", t0, timings, evaluated)
        with torch.inference_mode(), self._autocast():
            t = time.perf_counter()
            maps = None
            if self._mesh is not None and len(self._mesh.faces):
                maps = self._render(view, _scaled_mesh(self._mesh, total / cur.scale))
            timings["render"] = time.perf_counter() - t
            _, _, V = self._features(s, view, maps, timings, total)
            t = time.perf_counter()
            a = self.model.aggregate(a_s, V, n_prev=cur.n_views).float()
            timings["aggregate"] = time.perf_counter() - t
        mesh, evaluated = self._mesh_of(a, timings, total, state=_EMPTY)
        st = self._state(a, total, total, mesh, cur.n_views + 1, "scale", view)
        timings["bvh"] = self._commit(st, a, mesh)
        return self._result("scale", t0, timings, evaluated)

    @_one_thread
    def set_mirror(self, mode: str | None) -> StepResult | None:
        """Set ``mirror`` and, when there is a shape extracted with another setting, extract it
        again with this one (the same A and scale): a step of kind "mirror" that undo takes back,
        setting and all. Returns None when no shape changed."""
        mode = check_mirror(mode)
        if self._A is None or mode == self._cur.mirror:
            self._mirror = mode
            return None
        t0 = time.perf_counter()
        old, self._mirror = self._mirror, mode
        cur = self._cur
        timings: dict[str, float] = {}
        try:
            mesh, evaluated = self._mesh_of(self._A, timings, cur.scale, state=cur)
        except BaseException:
            self._mirror = old  # nothing changed
            raise
        st = _State(cur.base, cur.base_scale, cur.scale, np.array(mesh.vertices, np.float64),
                    np.asarray(mesh.faces, np.int32).copy(), cur.n_views, mode, "mirror", fitted=cur.fitted,
                    weight=cur.weight, below=cur.below)
        timings["bvh"] = self._commit(st, self._A, mesh)
        return self._result("mirror", t0, timings, evaluated)

    @_one_thread
    def open_mesh(self, mesh: trimesh.Trimesh, views=None, steps: int | None = None, progress=None,
                  should_stop=None) -> StepResult:
        """An existing shape to edit (``model.mesh_fit``): A from ``mesh``'s sketches at ``views``
        (default ``FIT_VIEWS``) lifted with its own depths, then fitted to its occupancy in ``steps``
        Adam steps (default ``FIT_STEPS``; 0: the sketches only). ``mesh``: watertight, inside the unit
        cube (``shapes.importer.import_mesh`` makes one of any mesh file). The new shape replaces the
        current one as an undoable step of kind "mesh" at scale 1 (the mesh's own size), with
        ``len(views)`` views, extracted with the current ``mirror`` setting; a point cloud set before
        is kept but does not take part. ``progress(step, steps, loss)`` after each fit step;
        ``should_stop()`` True stops it with ``mesh_fit.FitCancelled``, and nothing changes."""
        from . import mesh_fit as mf

        t0 = time.perf_counter()
        mesh = mf.check_fit_mesh(mesh)
        views = mf.check_fit_views(views)
        steps = mf.check_fit_steps(mf.FIT_STEPS if steps is None else steps)
        timings: dict[str, float] = {}
        t = time.perf_counter()
        sketches, depths = mf.mesh_views(mesh, views)
        points, inside = mf.occupancy_targets(mesh)
        timings["render"] = time.perf_counter() - t
        t = time.perf_counter()
        with self._autocast():
            a = mf.initial_features(self.model, sketches, depths, views, self.device)
        timings["lift"] = time.perf_counter() - t
        t = time.perf_counter()
        a, losses = mf.fit_features(self.model, a, points, inside, steps, autocast=self._autocast,
                                    progress=progress, should_stop=should_stop)
        timings["fit"] = time.perf_counter() - t
        mesh_out, evaluated = self._mesh_of(a, timings, 1.0, fitted=True, state=_EMPTY)
        st = self._state(a, 1.0, 1.0, mesh_out, len(views), "mesh")
        timings["bvh"] = self._commit(st, a, mesh_out)
        return self._result("mesh", t0, timings, evaluated)

    @_one_thread
    def zoom(self, factor: float, sketch: np.ndarray | None = None, view: View | None = None) -> StepResult:
        """``set_scale(scale * factor, sketch, view)`` (one mouse-wheel notch)."""
        return self.set_scale(self.scale * float(factor), sketch, view)

    @_one_thread
    def undo(self) -> StepResult:
        """Back to the state before the last step (exact: same tensor, same mesh). RuntimeError
        when there is nothing to undo (see ``can_undo``)."""
        if not self._undo:
            raise RuntimeError("nothing to undo")
        t0 = time.perf_counter()
        prev = self._cur
        self._restore(self._undo[-1])  # an error here (e.g. out of memory) leaves both stacks as they were
        self._undo.pop()
        self._redo.append(prev)
        return self._result("undo", t0)

    @_one_thread
    def redo(self) -> StepResult:
        """Forward again after an undo; a new step after an undo drops the redo branch."""
        if not self._redo:
            raise RuntimeError("nothing to redo")
        t0 = time.perf_counter()
        prev = self._cur
        self._restore(self._redo[-1])
        self._redo.pop()
        self._undo.append(prev)
        return self._result("redo", t0)

    def timeline(self) -> list[dict]:
        """The shape history as a user sees it, oldest first: every state undo can reach, the
        current one and those redo can reach, each ``{"kind", "view", "n_views", "scale", "mirror",
        "current"}`` (``view`` (azimuth, elevation) or None). ``goto(i)`` goes to the i-th."""
        states = list(self._undo) + [self._cur] + list(reversed(self._redo))
        here = len(self._undo)
        return [{"kind": st.kind or ("empty" if st.base is None else "step"), "view": st.view,
                 "n_views": int(st.n_views), "scale": float(st.scale), "mirror": st.mirror, "current": i == here}
                for i, st in enumerate(states)]

    def goto(self, index: int, step=None) -> StepResult | None:
        """Undo or redo until the ``index``-th state of ``timeline()`` is the current one; ``step``
        (default: this session's ``undo`` / ``redo``) is called with "undo" or "redo" for each, e.g.
        a recorder's, so that every one is recorded. Returns the last step's result (None when
        already there); IndexError for an index the history does not hold."""
        here, n = len(self._undo), len(self._undo) + 1 + len(self._redo)
        if not 0 <= int(index) < n:
            raise IndexError(f"the shape history holds states 0 to {n - 1}, not {index}")
        run = step or (lambda which: getattr(self, which)())
        res = None
        for _ in range(abs(int(index) - here)):
            res = run("undo" if index < here else "redo")
        return res

    @_one_thread
    def reset(self) -> None:
        """Back to an empty session (no shape, scale 1, no point cloud) with an empty history."""
        self._undo.clear()
        self._redo.clear()
        self._points = self._cloud = None
        self._set_current(_EMPTY, None, None)

    # -- point cloud -----------------------------------------------------------------------------

    @property
    def takes_points(self) -> bool:
        """Whether the model takes a point cloud (``NetConfig.lift_extra_channels == 1``)."""
        return int(self.model.cfg.lift_extra_channels) == 1

    @property
    def points(self) -> np.ndarray | None:
        """The point cloud (M, 3) float32 conditioning every step (scale-1 frame), or None."""
        return self._points

    @_one_thread
    def set_points(self, points) -> list[str]:
        """Condition every later step on ``points`` (an (N, 3) array in the frame of the first
        shape, inside [-0.5, 0.5]^3: ``pointcloud.check_points`` drops points outside and says so in
        the returned notes), or clear the cloud (None). The current shape does not change until the
        next step. A sketch-only model raises ``ValueError(NO_POINTS)``; a bad cloud raises
        ``pointcloud.PointCloudError`` (a ``ValueError``) and leaves the cloud as it was."""
        if points is None:
            self._points = self._cloud = None
            return []
        if not self.takes_points:
            raise ValueError(NO_POINTS)
        from .pointcloud import check_points

        p, notes = check_points(points)
        p.setflags(write=False)  # read by other threads between steps (the app's viewer)
        self._points, self._cloud = p, None
        return notes

    @_one_thread
    def switch_category(self, category: str, model=None) -> None:
        """Load ``category``'s model (or use ``model``) and reset. On a loading error (e.g. a
        ``WeightsError``) the session keeps its old category, model and state."""
        old = (self.model, self.category, self.description, self.device, self.grid, self.bf16,
               self._proj_cache)
        try:
            self._install(category, model, None if model is not None else str(self.device))
        except BaseException:
            (self.model, self.category, self.description, self.device, self.grid, self.bf16,
             self._proj_cache) = old
            raise
        self._undo.clear()
        self._redo.clear()
        self._points = self._cloud = None
        self._set_current(_EMPTY, None, None)

    # -- views of the state ---------------------------------------------------------------------

    @_one_thread
    def reference_sketch(self, view: View, preview_scale: float | None = None) -> Reference:
        """The current shape at ``view``: front/back depth, silhouette and its sketch by the line
        recipe (``lines.sketch_of``). ``preview_scale``: show the mesh as it would look at that
        accumulated scale (for a zoom preview; the state does not change). No shape: a blank
        reference (no strokes, background depth)."""
        view = check_view(view)
        mesh = self._mesh
        if preview_scale is not None and mesh is not None and float(preview_scale) != self.scale:
            maps = self._render(view, _scaled_mesh(mesh, float(preview_scale) / self.scale))
        else:
            maps = self._render(view)
        if maps is None:
            bg = np.full((IMG, IMG), BG_DEPTH, np.float32)
            return Reference(np.zeros((IMG, IMG), np.float32), bg, bg.copy(), np.zeros((IMG, IMG), bool))
        return Reference(sketch_of(maps), maps.depth, maps.back, maps.mask)

    @_one_thread
    def surface_points(self, n: int = 2000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points on the current mesh (area-uniform, seeded) and an RGB colour per point in
        [0, 1] from its position in the mesh's bounding box (x -> red, y -> green, z -> blue), a
        colourful spatial cue to draw over the canvas. No surface: two (0, 3) arrays."""
        mesh = self._mesh
        if mesh is None or not len(mesh.faces) or n <= 0:
            return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
        pts, _ = trimesh.sample.sample_surface(mesh, int(n), seed=seed)
        lo, hi = mesh.bounds
        rgb = 0.15 + 0.85 * (pts - lo) / np.maximum(hi - lo, 1e-9)
        return pts.astype(np.float32), np.clip(rgb, 0.0, 1.0).astype(np.float32)

    def check_export_resolution(self, resolution) -> int:
        """``resolution`` as an int if ``export_mesh`` can extract at it (4 to the rule's base, or the
        base times a power of two, at most 512); ValueError saying which resolutions are possible."""
        res = int(resolution)
        base = min(self.rule.base_resolution, max(res, 1))
        if res < 4 or res > 512 or math.log2(res / base) != int(math.log2(res / base)):
            raise ValueError(f"export resolution must be {self.rule.base_resolution} times a power of two, "
                             f"at most 512 (e.g. 128 or 256), got {res}")
        return res

    @_one_thread
    def export_mesh(self, options: ExportOptions | None = None, glb: bool = False) -> trimesh.Trimesh:
        """The current shape as ``export`` writes it with ``options`` (``glb``: lengths in metres and Y up, as
        glTF's specification has them: Z up is left out, since every glTF reader turns the file itself)."""
        opt = (options or ExportOptions()).check()
        mesh = self._mesh
        if mesh is None or not len(mesh.faces):
            raise ValueError("there is no shape to export (the current shape is empty)")
        if opt.resolution and int(opt.resolution) != self.resolution:
            res = self.check_export_resolution(opt.resolution)
            ext = self.extraction(resolution=res, scale=self.scale)
            mesh = mesh_from_grid(ext.values, ext.resolution, self.threshold)
            if not len(mesh.faces):
                raise ValueError(f"the shape has no surface at {res}\u00b3; export it at the session's resolution")
        mesh = trimesh.Trimesh(np.array(mesh.vertices, np.float64), np.array(mesh.faces), process=False)
        if opt.min_part:
            mesh = drop_small_parts(mesh, opt.min_part)
        if opt.smooth:
            trimesh.smoothing.filter_taubin(mesh, iterations=int(opt.smooth))
        if opt.height:
            lo, hi = mesh.bounds
            tall = float(hi[1] - lo[1])
            if tall <= 0:
                raise ValueError("the shape has no height to scale to")
            k = opt.height / tall * (UNITS[opt.unit] if glb else 1.0)
            mesh.apply_scale(k)
        if opt.ground:
            mesh.apply_translation((0.0, -float(mesh.bounds[0][1]), 0.0))
        if opt.z_up and not glb:  # (x, y, z) -> (x, -z, y): up becomes +Z, the front (+Z) faces -Y
            mesh.apply_transform(np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], np.float64))
        return mesh

    def export(self, path, options: ExportOptions | None = None) -> Path:
        """Write the current mesh to ``path`` (.obj .ply .stl .glb by suffix) atomically, as
        ``options`` say (default: as shown)."""
        ftype = export_format(path)
        return write_mesh(self.export_mesh(options, glb=ftype == "glb"), path)

    # -- session files ---------------------------------------------------------------------------

    @_one_thread
    def state_dict(self) -> dict:
        """The current state as plain tensors and python values (``torch.save`` /
        ``torch.load(weights_only=True)`` safe). The history is not included, nor a masked edit's earlier fields
        (``_State.below``): the loaded state keeps its mesh, and a later extraction of it reads its tensor alone."""
        cur = self._cur
        return {
            "kind": STATE_KIND,
            "format": STATE_FORMAT,
            "category": self.category,
            "grid": self.grid,
            "scale": cur.scale,
            "base_scale": cur.base_scale,
            "n_views": cur.n_views,
            "base": None if cur.base is None else cur.base.clone(),
            "vertices": None if cur.verts is None else torch.from_numpy(cur.verts.copy()),
            "faces": None if cur.faces is None else torch.from_numpy(cur.faces.astype(np.int64)),
            "mirror": cur.mirror,
            "fitted": cur.fitted,
        }

    @_one_thread
    def load_state_dict(self, d: dict) -> None:
        """Restore a ``state_dict`` (of this category and grid); the history is emptied."""
        if not isinstance(d, dict) or d.get("kind") != STATE_KIND:
            raise ValueError("not a GA-Sketching session state")
        if d.get("format") != STATE_FORMAT:
            raise ValueError(f"session state format {d.get('format')}; this version reads {STATE_FORMAT}")
        if d.get("category") != self.category:
            raise ValueError(f"the state is for category {d.get('category')!r}, the session is "
                             f"{self.category!r}; switch_category first")
        base = d.get("base")
        if base is None:
            st = _EMPTY
        else:
            shape = (1, self.model.cfg.feat_channels) + (self.grid,) * 3
            if not isinstance(base, torch.Tensor) or tuple(base.shape) != shape:
                raise ValueError(f"the state's feature tensor must be {shape}, got "
                                 f"{getattr(base, 'shape', type(base).__name__)}")
            scale, base_scale = float(d["scale"]), float(d["base_scale"])
            mirror = check_mirror(d.get("mirror"))
            fitted = bool(d.get("fitted", False))
            verts, faces = d.get("vertices"), d.get("faces")
            if verts is None or faces is None:
                self._mirror = mirror
                a = base.float() if scale == base_scale else resample_features(base.float(), scale / base_scale)
                mesh, _ = self._mesh_of(a.to(self.device), {}, scale, fitted=fitted, state=_EMPTY)
                verts, faces = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32)
            else:
                verts = np.asarray(verts, np.float64).reshape(-1, 3)
                faces = np.asarray(faces, np.int64).astype(np.int32).reshape(-1, 3)
            st = _State(base.detach().float().cpu().clone(), base_scale, scale, verts, faces,
                        int(d["n_views"]), mirror, "loaded", fitted=fitted)
        self._undo.clear()
        self._redo.clear()
        self._restore(st)


# ----------------------------------------------------------------------------------------------
# a model with a real surface before trained weights exist (tests and the benchmark)
# ----------------------------------------------------------------------------------------------


@dataclass
class DemoModel:
    model: object
    """The GASketch (eval mode, no gradients)."""
    description: str
    shape: trimesh.Trimesh
    """The procedural shape the decoder was fitted to."""
    views: tuple
    sketches: list
    """Line sketches of ``shape`` at ``views`` (the inputs the fit used)."""
    fit_iou: float
    """IoU of the fitted field (first-view features, fp32) vs ``shape`` on uniform points."""


def fit_demo_model(cfg=None, category: str = "chair", shape_seed: int = 3, seed: int = 0, steps: int = 150,
                   views=(View(30.0, 15.0), View(120.0, 15.0)), batch: int = 4096, lr: float = 3e-3,
                   device=None) -> DemoModel:
    """A seeded random ``GASketch`` whose point decoder is fitted, in ``steps`` Adam steps, to the
    occupancy of one procedural shape, so that its field has a real surface (random weights give
    p ~ 0.5 everywhere and no surface). The encoders stay random; the decoder is fed the features
    of the shape's sketches at ``views`` (first view alone and aggregated with the second) plus the
    query coordinates, so in effect it learns a smooth version of the shape. Nothing is cached on
    disk. Not trained weights: use it for timings and engine tests only."""
    from .data.occupancy import inside, sample_queries, uniform_points
    from .nets import NetConfig, build_model
    from .render import Renderer
    from .shapes import generate

    dev = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = build_model(cfg or NetConfig()).to(dev).eval()
    for p in model.parameters():
        p.requires_grad_(False)
    shape, info = generate(category, shape_seed)
    r = Renderer(shape)
    maps = [r.render(v) for v in views]
    sketches = [sketch_of(m) for m in maps]
    k, n = model.cfg.lift_extra_channels, model.cfg.grid
    empty = torch.zeros(1, k, n, n, n, device=dev) if k else None  # completion configs: no cloud
    with torch.no_grad():
        feats = []
        a = None
        for i, (v, sk, mp) in enumerate(zip(views, sketches, maps)):
            S = torch.from_numpy(sk).to(dev).view(1, 1, IMG, IMG)
            ref = None if i == 0 else torch.from_numpy(mp.depth).to(dev).view(1, 1, IMG, IMG)
            D = model.depth(S, v, ref_depth=ref, hard=True) if model.cfg.uses_depth else None
            V = model.lift(S, D, v, empty)
            a = V if a is None else model.aggregate(a, V, n_prev=i)
            feats.append([f.detach() for f in model.encode(a)])
    pts = np.vstack([sample_queries(shape, 20000, rng), uniform_points(10000, rng)])
    lab = inside(shape, pts).astype(np.float32)
    pts_t = torch.from_numpy(pts).to(dev)
    lab_t = torch.from_numpy(lab).to(dev)
    dec = model.ifnet.decoder
    for p in dec.parameters():
        p.requires_grad_(True)
    opt = torch.optim.Adam(dec.parameters(), lr)
    g = torch.Generator().manual_seed(seed)
    loss = torch.tensor(float("nan"))
    for i in range(steps):
        idx = torch.randint(0, len(pts), (batch,), generator=g).to(dev)
        logits = model.decode(feats[i % len(feats)], pts_t[idx][None])
        loss = F.binary_cross_entropy_with_logits(logits, lab_t[idx][None])
        opt.zero_grad()
        loss.backward()
        opt.step()
    for p in dec.parameters():
        p.requires_grad_(False)
    model.eval()
    with torch.no_grad():
        u = uniform_points(20000, rng)
        occ = model.decode(feats[0], torch.from_numpy(u).to(dev)[None])[0].cpu().numpy() > 0
    gt = inside(shape, u)
    iou = float((occ & gt).sum() / max((occ | gt).sum(), 1))
    desc = (f"demo model: seeded random networks (seed {seed}) with the point decoder fitted {steps} steps "
            f"to procedural {category} #{shape_seed} ({info.get('subtype')}), IoU {iou:.2f}; NOT trained weights")
    return DemoModel(model, desc, shape, tuple(views), sketches, iou)
