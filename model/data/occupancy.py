"""Occupancy labels and training query points.

``inside(mesh, points)`` labels points against a watertight mesh by ray parity along three
fixed, non-axis-aligned directions and takes the majority, so a ray grazing an edge or vertex
cannot flip a label on its own. With embree this labels ~1 M points/s here.

``sample_queries`` draws the training query points the way IF-Net and the paper's code do: half
near the surface (surface samples + N(0, 0.015^2) noise) and half wider (N(0, 0.2^2)), all
clipped to the cube [-0.5, 0.5]^3. ``tight_frac`` > 0 draws that fraction of the near half with
N(0, ``tight_sigma``^2) instead: a wing 0.0075 thick (the airplane generator's floor, half a 64³
voxel) holds about a fifth of the near points drawn from its faces at sigma 0.015 (the normal
distribution's mass within one thickness inward: 19 %), and nearly half at 0.004 (47 %)
(``data resample`` relabels a dataset so).
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..render import intersector

NEAR_SIGMA = 0.015
FAR_SIGMA = 0.2
TIGHT_SIGMA = 0.004
_DIRECTIONS = np.array(
    [[0.5773, 0.5774, 0.5774], [-0.7071, 0.1, 0.7], [0.1, -0.8, 0.59]], np.float64
)


def inside(mesh: trimesh.Trimesh, points: np.ndarray, isect=None, chunk: int = 500_000) -> np.ndarray:
    """(N,) bool: which of the (N, 3) points lie inside the watertight ``mesh``."""
    points = np.asarray(points, np.float64)
    isect = isect or intersector(mesh)
    votes = np.zeros(len(points), np.int8)
    for d in _DIRECTIONS:
        d = d / np.linalg.norm(d)
        for s in range(0, len(points), chunk):
            p = points[s : s + chunk]
            dirs = np.broadcast_to(d, p.shape)
            _, ray = isect.intersects_id(p, dirs, multiple_hits=True, return_locations=False)
            counts = np.bincount(ray, minlength=len(p))
            votes[s : s + chunk] += (counts % 2).astype(np.int8)
    return votes >= 2


def sample_queries(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator, tight_frac: float = 0.0,
                   tight_sigma: float = TIGHT_SIGMA) -> np.ndarray:
    """(n, 3) float32 query points: n/2 near the surface (sigma 0.015; the last ``tight_frac`` of
    them at sigma ``tight_sigma``), n/2 wide (sigma 0.2). ``tight_frac`` 0 draws exactly what
    earlier versions drew from the same ``rng``."""
    if not 0.0 <= tight_frac <= 1.0 or tight_sigma <= 0:
        raise ValueError(f"tight_frac must be in [0, 1] and tight_sigma > 0, not {tight_frac}, {tight_sigma}")
    n_near = n // 2
    surf, _ = trimesh.sample.sample_surface(mesh, n_near, seed=int(rng.integers(2**31)))
    if tight_frac > 0:
        sigma = np.full((n_near, 1), NEAR_SIGMA)
        sigma[n_near - int(round(n_near * tight_frac)):] = tight_sigma
        near = surf + rng.standard_normal(surf.shape) * sigma
    else:
        near = surf + rng.normal(0, NEAR_SIGMA, surf.shape)
    surf2, _ = trimesh.sample.sample_surface(mesh, n - n_near, seed=int(rng.integers(2**31)))
    far = surf2 + rng.normal(0, FAR_SIGMA, surf2.shape)
    pts = np.vstack([near, far])
    return np.clip(pts, -0.5, 0.5).astype(np.float32)


def uniform_points(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) float32 points uniform in the cube [-0.5, 0.5]^3 (the IoU protocol)."""
    return rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Volumetric IoU of two boolean occupancy arrays over the same points."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0
