"""The one convention module for views, cameras, projections and grids.

Every other module imports these functions; nothing re-derives a rotation.

Conventions (../shared/DESIGN.md):

* Object space is Y up; the front of a shape faces +Z. Shapes fit in the sphere of radius 0.5
  about the origin and hence in the cube [-0.5, 0.5]^3.
* A view is ``(azimuth, elevation)`` in degrees. Azimuth 0, elevation 0 looks at the front (the
  camera sits on +Z). Positive azimuth moves the camera from +Z toward +X; positive elevation
  puts the camera above the object, looking down.
* The camera is orthographic and looks at the origin. Its frame is ``right`` (image x, to the
  right), ``up`` (image y, up) and ``back`` (pointing from the origin toward the camera).
* Images are ``IMG`` x ``IMG`` (256) pixels spanning [-0.5, 0.5]^2 of the view plane. Pixel
  ``(row, col)`` has its centre at view-plane ``x = (col + 0.5) / IMG - 0.5``,
  ``y = 0.5 - (row + 0.5) / IMG`` (row 0 is the top of the image).
* Depth is ``0.5 - dot(p, back)``, in [0, 1] for points in the unit sphere: 0 nearest the camera.
  Background pixels of a depth map hold ``BG_DEPTH`` (= 1.0, the far plane).
* Sketches are float images with stroke = 1.0 on background = 0.0.
* Normal maps are in camera coordinates (x right, y up, z toward the camera); background normal
  is ``BG_NORMAL`` = (0, 0, 1); values are floats in [-1, 1].
* The 3D grid is ``GRID`` (64) cells per side over [-0.5, 0.5]^3. Volumes are stored as
  ``(C, Z, Y, X)`` tensors (so ``torch.nn.functional.grid_sample`` with ``align_corners=False``
  takes query points ``p`` directly as ``2 * p`` in (x, y, z) order); cell ``(k, j, i)`` has its
  centre at ``((i + 0.5) / N - 0.5, (j + 0.5) / N - 0.5, (k + 0.5) / N - 0.5)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

IMG = 256
GRID = 64
BG_DEPTH = 1.0
BG_NORMAL = (0.0, 0.0, 1.0)
UI_ELEVATION_RANGE = (-15.0, 45.0)
TRAIN_AZIMUTHS = tuple(float(a) for a in range(0, 360, 15))
TRAIN_ELEVATIONS = (-15.0, 0.0, 15.0, 30.0, 45.0)


@dataclass(frozen=True)
class View:
    """A viewpoint: azimuth and elevation in degrees."""

    azimuth: float
    elevation: float

    def normalized(self) -> View:
        """The same view with azimuth wrapped to [0, 360)."""
        return View(float(self.azimuth) % 360.0, float(self.elevation))

    def mirrored(self) -> View:
        """The view that sees the mirror image of the scene about the plane x = 0 as this view sees
        the scene, flipped left to right (``mirror_image``): ``(-azimuth, elevation)``."""
        return View(-self.azimuth, self.elevation)

    def as_tuple(self) -> tuple[float, float]:
        return (float(self.azimuth), float(self.elevation))

    def vector(self) -> np.ndarray:
        """(4,) float32 camera parameters fed to the view-aware networks:
        (sin az, cos az, sin el, cos el)."""
        a, e = math.radians(self.azimuth), math.radians(self.elevation)
        return np.array([math.sin(a), math.cos(a), math.sin(e), math.cos(e)], np.float32)


def mirror_image(img) -> np.ndarray:
    """An image (sketch, mask, ...; last axis = columns) flipped left to right: what
    ``View.mirrored`` sees of the scene's mirror image about x = 0."""
    return np.ascontiguousarray(np.asarray(img)[..., ::-1])


def training_views() -> list[View]:
    """The 120 training views: 24 azimuths (0..345 step 15) x 5 elevations (-15..45 step 15),
    ordered elevation-major (index = e * 24 + a)."""
    return [View(a, e) for e in TRAIN_ELEVATIONS for a in TRAIN_AZIMUTHS]


def view_index(view: View) -> int:
    """Index into ``training_views()`` of the grid view nearest to ``view``."""
    v = view.normalized()
    ai = int(round(v.azimuth / 15.0)) % 24
    ei = int(np.argmin([abs(v.elevation - e) for e in TRAIN_ELEVATIONS]))
    return ei * 24 + ai


def camera_frame(view: View) -> np.ndarray:
    """(3, 3) float64 rows ``right, up, back`` of the camera at ``view``, in object space.

    ``back`` points from the origin toward the camera; the camera looks along ``-back``.
    """
    a, e = math.radians(view.azimuth), math.radians(view.elevation)
    back = np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])
    right = np.array([math.cos(a), 0.0, -math.sin(a)])
    up = np.cross(back, right)
    return np.stack([right, up, back])


def world_to_camera(points: np.ndarray, view: View) -> np.ndarray:
    """(..., 3) object-space points -> (..., 3) camera coordinates (x right, y up, z back)."""
    return np.asarray(points, np.float64) @ camera_frame(view).T


def camera_to_world(points: np.ndarray, view: View) -> np.ndarray:
    """Inverse of ``world_to_camera``."""
    return np.asarray(points, np.float64) @ camera_frame(view)


def project(points: np.ndarray, view: View, size: int = IMG) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project (..., 3) object-space points: returns ``(row, col, depth)``, each (...,).

    ``row``/``col`` are continuous pixel coordinates (integer values at pixel centres) and
    ``depth`` is normalized depth (0 nearest the camera).
    """
    c = world_to_camera(points, view)
    col = (c[..., 0] + 0.5) * size - 0.5
    row = (0.5 - c[..., 1]) * size - 0.5
    depth = 0.5 - c[..., 2]
    return row, col, depth


def unproject(row: np.ndarray, col: np.ndarray, depth: np.ndarray, view: View, size: int = IMG) -> np.ndarray:
    """Inverse of ``project``: pixel coordinates and depth -> (..., 3) object-space points."""
    x = (np.asarray(col, np.float64) + 0.5) / size - 0.5
    y = 0.5 - (np.asarray(row, np.float64) + 0.5) / size
    z = 0.5 - np.asarray(depth, np.float64)
    return camera_to_world(np.stack([x, y, z], -1), view)


def pixel_rays(view: View, size: int = IMG, distance: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Orthographic rays through every pixel centre, row-major: ``(origins (size*size, 3),
    direction (3,))``. Origins lie on the plane at ``distance`` from the origin toward the camera,
    so a hit at ray parameter ``t`` has depth ``t - distance + 0.5``."""
    r, u, b = camera_frame(view)
    centres = (np.arange(size) + 0.5) / size - 0.5
    y, x = np.meshgrid(-centres, centres, indexing="ij")  # row-major: row 0 is the top
    origins = x.reshape(-1, 1) * r + y.reshape(-1, 1) * u + distance * b
    return origins, -b


def grid_points(n: int = GRID) -> np.ndarray:
    """(n, n, n, 3) float32 cell centres of the n^3 grid, indexed ``[k, j, i]`` = (z, y, x),
    each holding its (x, y, z) position."""
    c = ((np.arange(n) + 0.5) / n - 0.5).astype(np.float32)
    z, y, x = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([x, y, z], -1)


def to_grid_sample_coords(points):
    """Object-space points in [-0.5, 0.5] -> grid_sample coordinates in [-1, 1] (works on numpy
    arrays and torch tensors alike)."""
    return points * 2.0


def project_torch(points, frames):
    """Orthographic projection in torch, for the lifting encoder.

    points: (N, 3) object-space points; frames: (B, 3, 3) camera frames (``camera_frame`` rows).
    Returns ``(uv, depth)``: uv (B, N, 2) grid_sample coordinates in [-1, 1] for a (H, W) image
    (x to the right, y down), depth (B, N) normalized depth.
    """
    c = points.unsqueeze(0) @ frames.transpose(1, 2)  # (B, N, 3)
    uv = torch.stack([2.0 * c[..., 0], -2.0 * c[..., 1]], -1)
    return uv, 0.5 - c[..., 2]


def frames_tensor(views, dtype=None, device=None):
    """(B, 3, 3) torch tensor of the camera frames of a list of views."""
    m = np.stack([camera_frame(v) for v in views]).astype(np.float32)
    return torch.as_tensor(m, dtype=dtype, device=device)


def view_vectors(views, device=None):
    """(B, 4) torch tensor of ``View.vector()`` for a list of views."""
    return torch.as_tensor(np.stack([v.vector() for v in views]), device=device)


def normals_from_depth(depth):
    """Camera-space normals of a depth map by central differences, in torch.

    depth (B, 1, H, W) normalized depth (0 nearest) of an image spanning [-0.5, 0.5]^2 ->
    (B, 3, H, W) unit normals (x right, y up, z toward the camera). With z = 0.5 - depth and
    pixel pitch 1/W: n ~ (-dz/dx, -dz/dy, 1) = (W * dd/dcol, -H * dd/drow, 1). Border pixels use
    one-sided differences. This is the one depth -> normal operator of the project.
    """
    if depth.ndim != 4 or depth.shape[1] != 1:
        raise ValueError(f"depth must be (B, 1, H, W), got {tuple(depth.shape)}")
    H, W = depth.shape[-2:]
    d = torch.nn.functional.pad(depth, (1, 1, 1, 1), mode="replicate")
    ddc = (d[..., 1:-1, 2:] - d[..., 1:-1, :-2]) * 0.5
    ddr = (d[..., 2:, 1:-1] - d[..., :-2, 1:-1]) * 0.5
    n = torch.cat([W * ddc, -H * ddr, torch.ones_like(depth)], 1)
    return n / n.norm(dim=1, keepdim=True)
