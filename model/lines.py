"""The sketch-line recipe: depth + normal maps -> a 256^2 line drawing.

This is the one function that makes every sketch in the project: training sketches, the app's
reference sketches and the shadow backdrops. It follows the paper (Sec. 5.1) and its public code:

* normal lines: the normal map's z component, as 8-bit, blurred 3x3, then an adaptive Gaussian
  threshold (block 3, C = 3): creases and curvature show up darker than their neighbourhood;
* depth lines: an adaptive Gaussian threshold on the 8-bit depth (block 5, C = -1), inverted:
  pixels clearly farther than their neighbourhood lie just behind a depth discontinuity
  (silhouettes, occluding contours);
* a pixel is a stroke where either recipe draws a line.

Output polarity (DESIGN.md): stroke = 1.0 on background 0.0, float32 (H, W).
"""

from __future__ import annotations

import cv2
import numpy as np


def sketch_lines(depth: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(H, W) depth in [0, 1] (background 1) and (H, W, 3) camera-space normals -> (H, W) float32
    sketch, 1.0 on strokes."""
    if depth.ndim != 2 or normal.shape != depth.shape + (3,):
        raise ValueError(f"expected depth (H, W) and normal (H, W, 3), got {depth.shape} and {normal.shape}")
    nz = np.clip((normal[..., 2] + 1.0) * 127.5, 0, 255).astype(np.uint8)
    nz = cv2.GaussianBlur(nz, (3, 3), 0)
    normal_ok = cv2.adaptiveThreshold(nz, 255, cv2.ADAPTIVE_THRESH_GAUSSIAN_C, cv2.THRESH_BINARY, 3, 3)
    d8 = np.clip(depth * 255.0, 0, 255).astype(np.uint8)
    depth_jump = cv2.adaptiveThreshold(d8, 255, cv2.ADAPTIVE_THRESH_GAUSSIAN_C, cv2.THRESH_BINARY, 5, -1)
    paper = (normal_ok > 0) & (depth_jump == 0)  # white paper, black lines (the recipe's output)
    return (~paper).astype(np.float32)


def sketch_of(maps) -> np.ndarray:
    """Sketch of a ``model.render.Maps``."""
    return sketch_lines(maps.depth, maps.normal)


def restroke(sketch: np.ndarray, width: int) -> np.ndarray:
    """The same drawing with every line ``width`` pixels wide, like a pen of one width: the
    1-pixel skeleton of the strokes, dilated by a ``width`` x ``width`` square. (256, 256)
    float32 {0, 1}. Training augmentation (``TrainConfig.stroke_aug``): the recipe draws 2-3 px
    silhouettes and 1 px inner lines, the app a uniform pen (``app/sketch.py`` ``PEN_MIN_PX``)."""
    from skimage.morphology import skeletonize

    if width < 1:
        raise ValueError(f"width must be >= 1 pixel, got {width}")
    skel = skeletonize(np.asarray(sketch) > 0.5).astype(np.uint8)
    if width > 1:
        skel = cv2.dilate(skel, np.ones((width, width), np.uint8))
    return skel.astype(np.float32)


def stroke_polylines(sketch: np.ndarray, min_points: int = 4) -> list[np.ndarray]:
    """Pen strokes that redraw a sketch: the 1-pixel skeleton of its strokes traced into
    polylines, each an (N, 2) float array of (x, y) in normalized canvas coordinates (0..1, the
    pixel centre of column c at (c + 0.5) / W). Used to drive the app like a person tracing a
    drawing (screenshots, GUI tests)."""
    from skimage.morphology import skeletonize

    h, w = sketch.shape
    skel = skeletonize(sketch > 0.5).astype(np.uint8)
    contours, _ = cv2.findContours(skel, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in contours:
        pts = c[:, 0, :].astype(np.float64)
        if len(pts) < min_points:
            continue
        # the contour of a 1-pixel skeleton runs along it and back: drawn, that is one line
        pts = np.vstack([pts[::2], pts[-1:]])
        out.append(np.column_stack([(pts[:, 0] + 0.5) / w, (pts[:, 1] + 0.5) / h]))
    return out
