"""Occupancy field -> mesh: coarse-to-fine evaluation and marching cubes in one class.

The decoder is the bottleneck on a CPU (~100 k points/s): a dense 128^3 grid (2.1 M points, what
the official code does) costs 17-40 s. ``Extractor.coarse_to_fine`` evaluates a coarse grid of
cell corners, then repeatedly halves the cell size, evaluating exactly only the corners of cells
near the surface (cells whose corners straddle the threshold, dilated by ``margin`` cells) and
filling every other corner by trilinear interpolation of the level above (far from the surface,
where the sign cannot change). ``Extractor.dense`` keeps the dense path for comparison.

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


def corner_points(res: int) -> np.ndarray:
    """(res+1, res+1, res+1, 3) float32 corner positions, indexed [ix, iy, iz]."""
    c = np.linspace(-0.5, 0.5, res + 1, dtype=np.float32)
    x, y, z = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([x, y, z], -1)


class Extractor:
    """Surface extraction from an occupancy function ``occ_fn``."""

    def __init__(self, occ_fn: OccFn, threshold: float = 0.5, batch: int = 200_000):
        self.occ_fn = occ_fn
        self.threshold = threshold
        self.batch = batch

    def _eval(self, pts: np.ndarray) -> np.ndarray:
        out = np.empty(len(pts), np.float32)
        for s in range(0, len(pts), self.batch):
            out[s : s + self.batch] = self.occ_fn(pts[s : s + self.batch])
        return out

    def dense(self, res: int = 128) -> Extraction:
        """Evaluate every corner of the ``res`` grid."""
        pts = corner_points(res).reshape(-1, 3)
        return Extraction(self._eval(pts).reshape((res + 1,) * 3), res, len(pts))

    def coarse_to_fine(self, res: int = 128, base: int = 32, margin: int | Sequence[int] = 1) -> Extraction:
        """Evaluate the ``base`` grid densely, then refine near the surface up to ``res``
        (``res = base * 2^k``). ``margin``: cells of dilation around the surface cells, one int
        for every level or one per refinement level (e.g. ``(1, 0)``: dilate when going 32 -> 64,
        refine only straddling cells when going 64 -> 128). Corners already evaluated exactly at
        a coarser level are not evaluated again."""
        levels = int(round(np.log2(res / base)))
        if base * 2**levels != res:
            raise ValueError(f"res ({res}) must be base ({base}) times a power of two")
        margins = [int(margin)] * levels if np.isscalar(margin) else [int(m) for m in margin]
        if len(margins) != levels:
            raise ValueError(f"margin needs one entry per refinement level ({levels}), got {len(margins)}")
        ext = self.dense(base)
        vals, r, n = ext.values, base, ext.evaluated
        exact = np.ones(vals.shape, bool)  # corners whose value came from occ_fn, not interpolation
        for m in margins:
            active = self._surface_cells(vals, m)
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
            sel = np.argwhere(act_fine & ~fine_exact)
            if len(sel):
                pts = (-0.5 + sel / r2).astype(np.float32)
                fine[sel[:, 0], sel[:, 1], sel[:, 2]] = self._eval(pts)
                n += len(sel)
            vals, r, exact = fine, r2, fine_exact | act_fine
        return Extraction(vals, r, n)

    def _surface_cells(self, vals: np.ndarray, margin: int) -> np.ndarray:
        """(r, r, r) bool: cells whose corners straddle the threshold, dilated by ``margin``."""
        inside = vals > self.threshold
        lo = np.ones(tuple(s - 1 for s in vals.shape), bool)
        hi = np.zeros_like(lo)
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    c = inside[dx : dx + lo.shape[0], dy : dy + lo.shape[1], dz : dz + lo.shape[2]]
                    lo &= c
                    hi |= c
        cells = hi & ~lo
        if margin > 0:
            cells = ndimage.binary_dilation(cells, iterations=margin)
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
    # skimage orients faces for "inside = below level"; we want outward normals for inside > level
    return trimesh.Trimesh(verts, faces[:, ::-1], process=True)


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
