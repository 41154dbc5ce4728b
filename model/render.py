"""Mesh -> orthographic front depth, back depth and normal maps, by ray casting.

The camera comes from ``model.cameras`` (the one convention module); the ray caster is
trimesh's embree intersector (``embreex``) when present, else trimesh's pure-numpy one (slow).
Depth maps are (H, W) float32 in [0, 1] with ``BG_DEPTH`` on background pixels; normal maps
(H, W, 3) float32 in camera coordinates (z toward the camera), ``BG_NORMAL`` on background.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh

from .cameras import BG_DEPTH, BG_NORMAL, IMG, View, camera_frame, pixel_rays

log = logging.getLogger(__name__)


@dataclass
class Maps:
    """What one view of a mesh renders to."""

    depth: np.ndarray  # (H, W) float32 front depth, BG_DEPTH on background
    back: np.ndarray  # (H, W) float32 back depth (last exit), BG_DEPTH on background
    normal: np.ndarray  # (H, W, 3) float32 camera-space normals of the front surface
    mask: np.ndarray  # (H, W) bool silhouette


def intersector(mesh: trimesh.Trimesh):
    """A ray intersector for ``mesh`` (embree if available). Build it once per mesh and reuse it
    for many views."""
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    except Exception:  # pragma: no cover - embreex missing
        log.warning("embreex is not available; falling back to trimesh's slow ray caster")
        return trimesh.ray.ray_triangle.RayMeshIntersector(mesh)


class Renderer:
    """Renders one mesh from many views; holds the mesh's ray intersector."""

    def __init__(self, mesh: trimesh.Trimesh, size: int = IMG):
        self.mesh = mesh
        self.size = size
        self._isect = intersector(mesh)
        self._face_normals = np.asarray(mesh.face_normals, np.float64)

    def render(self, view: View, back: bool = True) -> Maps:
        """Front depth, normals, silhouette and (if ``back``) back depth at ``view``."""
        n = self.size
        origins, direction = pixel_rays(view, n, distance=1.0)
        dirs = np.broadcast_to(direction, origins.shape)
        depth = np.full(n * n, BG_DEPTH, np.float32)
        normal = np.tile(np.asarray(BG_NORMAL, np.float32), (n * n, 1))
        back_depth = np.full(n * n, BG_DEPTH, np.float32)
        if len(self.mesh.faces):
            tri, ray, loc = self._isect.intersects_id(
                origins, dirs, multiple_hits=back, return_locations=True
            )
            if len(ray):
                t = (loc - origins[ray]) @ direction  # distance along the ray
                d = (t - 0.5).astype(np.float32)  # origins sit at 1.0 from the origin plane
                # nearest hit per ray -> front; farthest -> back
                order = np.lexsort((d, ray))
                ray_s, d_s, tri_s = ray[order], d[order], tri[order]
                first = np.r_[True, ray_s[1:] != ray_s[:-1]]
                last = np.r_[ray_s[1:] != ray_s[:-1], True]
                depth[ray_s[first]] = np.clip(d_s[first], 0.0, 1.0)
                back_depth[ray_s[last]] = np.clip(d_s[last], 0.0, 1.0)
                fn = self._face_normals[tri_s[first]] @ camera_frame(view).T
                fn[fn[:, 2] < 0] *= -1  # facing the camera (robust to flipped faces)
                normal[ray_s[first]] = fn.astype(np.float32)
        mask = depth < BG_DEPTH
        return Maps(
            depth.reshape(n, n),
            back_depth.reshape(n, n),
            normal.reshape(n, n, 3),
            mask.reshape(n, n),
        )


def render(mesh: trimesh.Trimesh, view: View, size: int = IMG, back: bool = True) -> Maps:
    """One-shot convenience wrapper around ``Renderer``."""
    return Renderer(mesh, size).render(view, back)


def shade(maps: Maps, light=(0.4, 0.6, 0.7)) -> np.ndarray:
    """(H, W) uint8 Lambert-shaded image of the front surface on a white background, for
    contact sheets and previews."""
    light = np.asarray(light, np.float32)
    light /= np.linalg.norm(light)
    lam = np.clip(maps.normal @ light, 0, 1)
    img = 0.25 + 0.7 * lam
    img[~maps.mask] = 1.0
    return (img * 255).astype(np.uint8)
