"""Occupancy field -> mesh: coarse-to-fine evaluation and marching cubes in one class.

The decoder is the bottleneck on a CPU (~100 k points/s): a dense 128^3 grid (2.1 M points, what
the official code does) costs 17-40 s. ``Extractor.coarse_to_fine`` evaluates a coarse grid of
cell corners, then repeatedly halves the cell size, evaluating exactly only the corners of cells
near the surface and filling every other corner by trilinear interpolation of the level above
(far from the surface, where the sign cannot change). "Near the surface" is, per level: the cells
whose corners straddle the threshold, dilated by ``margin`` cells, plus the *near misses*: cells
with a corner value within ``band`` of the threshold that lie more than ``gap`` cells from a
straddling cell. A near miss is where a part thinner than a cell (a leg, a wing, a fragment)
can peak above the threshold between corners that all read just below it; next to a found
surface the near values are only that surface's slope, which ``gap`` leaves alone.
``Extractor.dense`` keeps the dense path for comparison.

Grids here are corner grids over the cube [-0.5, 0.5]^3, indexed ``[ix, iy, iz]``: a grid of
resolution ``r`` (cells per side) has ``(r + 1)^3`` values, value ``[i, j, k]`` at
``(-0.5 + i / r, -0.5 + j / r, -0.5 + k / r)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import trimesh
from scipy import ndimage

OccFn = Callable[[np.ndarray], np.ndarray]
"""(N, 3) float32 points -> (N,) float32 occupancy probabilities."""


@dataclass
class Extraction:
    """Result of an extraction: the corner grid of probabilities, its resolution and how many
    points the decoder evaluated."""

    values: np.ndarray
    resolution: int
    evaluated: int


def whole_scale(vertices, scale: float) -> float | None:
    """The largest accumulated scale at which a shape meshed as ``vertices`` at accumulated ``scale``
    still lies whole in the cube [-0.5, 0.5]^3 that the feature tensor covers, if it grew with the
    scale: a larger global scale (the mouse wheel) cuts it off at the cube's faces. None without
    vertices."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3)
    reach = float(np.abs(v).max()) if len(v) else 0.0
    return float(scale) * 0.5 / reach if reach > 0 else None


def corner_points(res: int) -> np.ndarray:
    """(res+1, res+1, res+1, 3) float32 corner positions, indexed [ix, iy, iz]."""
    c = np.linspace(-0.5, 0.5, res + 1, dtype=np.float32)
    x, y, z = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([x, y, z], -1)


def _level_values(value, levels: int, name: str, kind):
    """One value per refinement level from a scalar or a sequence of ``levels`` values."""
    if np.isscalar(value):
        return [kind(value)] * levels
    out = [kind(v) for v in value]
    if len(out) != levels:
        raise ValueError(f"{name} needs one entry per refinement level ({levels}), got {len(out)}")
    return out


def _three(value, kind, name: str) -> tuple:
    """(coarsest, middle, finest) from a scalar (the same at every level) or three values."""
    return tuple(_level_values(value, 3, f"{name} (coarsest, middle, finest level)", kind))


def _per_level(rule: tuple, levels: int) -> list:
    """A (coarsest, middle, finest) rule for ``levels`` refinement levels."""
    return [rule[0] if j == 0 else rule[2] if j == levels - 1 else rule[1] for j in range(levels)]


@dataclass(frozen=True)
class Rule:
    """A coarse-to-fine extraction rule: the coarse grid, the dilation of the straddling cells at
    every level but the last / at the last, and the near misses' ``band`` and ``band_gap`` as
    (coarsest, middle, finest) level values (a scalar: the same at every level; the first
    refinement level takes the coarsest value, the last the finest, any between the middle)."""

    base_resolution: int = 16
    margin: int = 0
    final_margin: int = 0
    band: float | tuple = (0.45, 0.3, 0.15)
    band_gap: int | tuple = (0, 0, 1)

    def __post_init__(self):
        band, gap = _three(self.band, float, "band"), _three(self.band_gap, int, "band_gap")
        if not all(0.0 <= b < 0.5 for b in band) or min(gap) < 0:
            raise ValueError(f"band must be in [0, 0.5) and band_gap >= 0, got {self.band}, {self.band_gap}")
        if int(self.base_resolution) < 4 or min(self.margin, self.final_margin) < 0:
            raise ValueError(f"base_resolution must be at least 4 and margins >= 0, got {self.base_resolution}, "
                             f"{self.margin}, {self.final_margin}")
        for k, v in (("band", band), ("band_gap", gap), ("base_resolution", int(self.base_resolution)),
                     ("margin", int(self.margin)), ("final_margin", int(self.final_margin))):
            object.__setattr__(self, k, v)

    def settings(self) -> dict:
        """JSON-able settings (``Rule(**settings)`` is this rule again)."""
        return {"base_resolution": self.base_resolution, "margin": self.margin, "final_margin": self.final_margin,
                "band": list(self.band), "band_gap": list(self.band_gap)}

    def arguments(self, res: int) -> dict:
        """``Extractor.coarse_to_fine`` keyword arguments for a ``res`` grid."""
        base = min(self.base_resolution, res)
        levels = int(round(np.log2(res / base)))
        margin = (self.margin,) * (levels - 1) + (self.final_margin,) if levels else ()
        band, gap = (tuple(_per_level(v, levels)) for v in (self.band, self.band_gap))
        return {"res": res, "base": base, "margin": margin, "band": band, "gap": gap}


DEFAULT_RULE = Rule()
"""Tuned on trained fields against dense decoding (BENCHMARKS.md): a 16^3 base and wide near-miss
bands keep the thin parts and fragments that a 32^3 base loses, for ~9 % more decoded points."""
LEGACY_RULE = Rule(base_resolution=32, margin=1, final_margin=0, band=0.0, band_gap=0)
"""The rule before 2026-12-14 (a 32^3 base, no near misses); exact on binary fields such as the
visual hull's, whose values say nothing of a part between two corners."""


MIRRORS = ("mean",)
"""How ``Extractor`` makes a field mirror symmetric about the plane x = 0 (the symmetry plane of
chairs and airplanes, DESIGN.md): "mean", the corner value at (x, y, z) becomes the mean of the
field there and at (-x, y, z)."""

MIRROR_DEFAULT = {"chair": "mean", "airplane": "mean", "animal": "mean"}
"""The ``Session.mirror`` (``session.py``) the app and ``reconstruct`` start a category with
(categories not listed: off). Chairs, airplanes and cartoon animal heads are mirror symmetric about
x = 0, and their symmetric extraction measured better on IoU and NC on the procedural test shapes
(and for chairs and airplanes on the real meshes of ../shared/realval), CD within noise or better
(RESULTS.md 2026-12-23, second round); the paper's method, and ``eval`` by default, extract the
field as it is."""


def check_mirror(mirror) -> str | None:
    """``mirror`` if it is None or one of ``MIRRORS``, else a ValueError naming them."""
    if mirror is not None and mirror not in MIRRORS:
        raise ValueError(f"mirror must be None or one of {', '.join(MIRRORS)}, got {mirror!r}")
    return mirror


class Extractor:
    """Surface extraction from an occupancy function ``occ_fn``.

    ``mirror`` ("mean", ``MIRRORS``) extracts the field made mirror symmetric about x = 0 instead:
    the corner grids are symmetric about their middle x index (corner ``i`` lies at ``-x`` of corner
    ``r - i``, exactly in float32), so every level combines each evaluated corner with its mirror
    image and refines a mirror-closed set of cells; the decoder sees each mirrored pair's two
    points, and no more points than the refinement of a symmetric field needs."""

    def __init__(self, occ_fn: OccFn, threshold: float = 0.5, batch: int = 200_000, mirror: str | None = None):
        self.occ_fn = occ_fn
        self.threshold = threshold
        self.batch = batch
        self.mirror = check_mirror(mirror)

    def _symmetric(self, vals: np.ndarray) -> np.ndarray:
        """A corner grid (indexed [ix, iy, iz]) made mirror symmetric about x = 0 (``mirror``)."""
        if self.mirror is None:
            return vals
        return 0.5 * (vals + vals[::-1])

    def _eval(self, pts: np.ndarray) -> np.ndarray:
        out = np.empty(len(pts), np.float32)
        for s in range(0, len(pts), self.batch):
            out[s : s + self.batch] = self.occ_fn(pts[s : s + self.batch])
        return out

    def dense(self, res: int = 128) -> Extraction:
        """Evaluate every corner of the ``res`` grid."""
        pts = corner_points(res).reshape(-1, 3)
        return Extraction(self._symmetric(self._eval(pts).reshape((res + 1,) * 3)), res, len(pts))

    def coarse_to_fine(self, res: int = 128, base: int = 32, margin: int | Sequence[int] = 1,
                       band: float | Sequence[float] = 0.0, gap: int | Sequence[int] = 0) -> Extraction:
        """Evaluate the ``base`` grid densely, then refine near the surface up to ``res``
        (``res = base * 2^k``). ``margin``, ``band`` and ``gap`` (module docstring): one value for
        every level or one per refinement level (e.g. ``margin=(1, 0)``: dilate when going
        32 -> 64, refine only straddling cells when going 64 -> 128). Corners already evaluated
        exactly at a coarser level are not evaluated again."""
        levels = int(round(np.log2(res / base)))
        if levels < 0 or base * 2**levels != res:  # a res below base is no power-of-two multiple of it
            raise ValueError(f"res ({res}) must be base ({base}) times a power of two")
        margins, bands, gaps = (_level_values(v, levels, name, t) for v, name, t in
                                ((margin, "margin", int), (band, "band", float), (gap, "gap", int)))
        ext = self.dense(base)
        vals, r, n = ext.values, base, ext.evaluated
        exact = np.ones(vals.shape, bool)  # corners whose value came from occ_fn, not interpolation
        for m, b, g in zip(margins, bands, gaps):
            active = self._surface_cells(vals, m, b, g)
            r2 = 2 * r
            fine = _upsample_corners(vals)
            fine_exact = np.zeros((r2 + 1,) * 3, bool)
            fine_exact[::2, ::2, ::2] = exact
            # corners of the fine grid that belong to an active coarse cell
            act_fine = np.zeros((r2 + 1,) * 3, bool)
            idx = np.argwhere(active)
            for dx in range(3):
                for dy in range(3):
                    for dz in range(3):
                        act_fine[2 * idx[:, 0] + dx, 2 * idx[:, 1] + dy, 2 * idx[:, 2] + dz] = True
            if self.mirror is not None:
                act_fine |= act_fine[::-1]  # a symmetric field's cells are mirror-closed already
            sel = np.argwhere(act_fine & ~fine_exact)
            if len(sel):
                pts = (-0.5 + sel / r2).astype(np.float32)
                fine[sel[:, 0], sel[:, 1], sel[:, 2]] = self._eval(pts)
                n += len(sel)
                fine = self._symmetric(fine)
            vals, r, exact = fine, r2, fine_exact | act_fine
        return Extraction(vals, r, n)

    def extract(self, res: int = 128, rule: Rule = DEFAULT_RULE) -> Extraction:
        """``coarse_to_fine`` with the levels of ``rule``."""
        return self.coarse_to_fine(**rule.arguments(res))

    def _surface_cells(self, vals: np.ndarray, margin: int, band: float = 0.0, gap: int = 0) -> np.ndarray:
        """(r, r, r) bool: cells whose corners straddle the threshold, dilated by ``margin``,
        plus the near misses of ``band`` / ``gap`` (module docstring)."""
        t = self.threshold
        shape = tuple(s - 1 for s in vals.shape)
        lo = np.full(shape, np.inf, np.float32)
        hi = np.full(shape, -np.inf, np.float32)
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    c = vals[dx : dx + shape[0], dy : dy + shape[1], dz : dz + shape[2]]
                    np.minimum(lo, c, out=lo)
                    np.maximum(hi, c, out=hi)
        straddle = (hi > t) & (lo <= t)
        cells = ndimage.binary_dilation(straddle, iterations=margin) if margin > 0 else straddle
        if band > 0:
            near = (hi > t - band) & (lo <= t + band) & ~cells
            if gap > 0:
                near &= ~ndimage.binary_dilation(straddle, iterations=gap)
            cells = cells | near
        return cells

    def mesh(self, ext: Extraction) -> trimesh.Trimesh:
        """Marching cubes at the threshold; an empty mesh when the field never crosses it."""
        return mesh_from_grid(ext.values, ext.resolution, self.threshold)


def mesh_from_grid(values: np.ndarray, res: int, level: float = 0.5) -> trimesh.Trimesh:
    """Marching cubes of a corner grid (indexed [ix, iy, iz]) into object space."""
    from skimage.measure import marching_cubes

    if not (values.min() < level < values.max()):
        return trimesh.Trimesh()
    # pad with "outside" so that shapes touching the cube's border still close
    v = np.pad(values, 1, constant_values=min(float(values.min()), 0.0))
    verts, faces, _, _ = marching_cubes(v, level, spacing=(1.0 / res,) * 3)
    verts = verts - 0.5 - 1.0 / res
    # skimage orients faces for "inside = below level"; we want outward normals for inside > level. Its vertices
    # are shared by the faces already; ``process`` would merge those that lie at one point (a corner whose value
    # is the level: every edge there puts its vertex on it), leaving degenerate faces and edges of four faces: a
    # mesh that is not watertight (a 256^3 export of a chair had 4 such edges, for 3D printing a broken STL)
    return trimesh.Trimesh(verts, faces[:, ::-1], process=False)


def _upsample_corners(vals: np.ndarray) -> np.ndarray:
    """Trilinear 2x upsampling of a corner grid: (r+1)^3 -> (2r+1)^3."""
    r1 = vals.shape[0]
    out = vals
    for axis in range(3):
        shape = list(out.shape)
        shape[axis] = 2 * r1 - 1
        up = np.empty(shape, np.float32)
        even = [slice(None)] * 3
        even[axis] = slice(0, None, 2)
        odd = [slice(None)] * 3
        odd[axis] = slice(1, None, 2)
        a = [slice(None)] * 3
        a[axis] = slice(0, -1)
        b = [slice(None)] * 3
        b[axis] = slice(1, None)
        up[tuple(even)] = out
        up[tuple(odd)] = 0.5 * (out[tuple(a)] + out[tuple(b)])
        out = up
    return out
