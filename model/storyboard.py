"""A session's storyboard: one PNG that shows how a shape was modeled, step by step, from the
session file alone (the recorded sketches, masks and meshes; no network runs).

Each step is a row of three cells: the sketch the engine got at the step's view (the editing mask
of a masked edit tinted orange; steps without a sketch, such as undo or a mirror toggle, say what
they did), the mesh after the step seen from that view, and the mesh from a fixed overview
(azimuth 30°, elevation 20°), rendered with ``model.render`` (Lambert-shaded front surface). A
label gives the step's number, kind, view, duration and Mirror setting. ``ga-sketching session
storyboard`` writes one for a session file, and ``ga-sketching study report`` one per task."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .cameras import View
from .data.store import check_image_path, refuse_overwriting, write_image

log = logging.getLogger(__name__)

OVERVIEW = View(30.0, 20.0)
MASK_TINT = np.array([40, 140, 255], np.uint8)  # orange, in OpenCV's BGR
LABEL_H = 22
MIN_CELL, MAX_CELL = 64, 1024
"""The cell sizes (pixels) a storyboard is drawn at."""


def _cell(text: str, size: int) -> np.ndarray:
    import cv2

    img = np.full((size, size, 3), 255, np.uint8)
    cv2.putText(img, text, (6, size // 2), cv2.FONT_HERSHEY_SIMPLEX, max(0.25, 0.4 * size / 192), (120, 120, 120),
                1, cv2.LINE_AA)
    return img


def sketch_cell(sketch: np.ndarray | None, mask: np.ndarray | None, size: int, empty: str) -> np.ndarray:
    """(size, size, 3) uint8: the sketch's strokes dark on white, the mask tinted; ``empty`` as
    text where there is no sketch."""
    import cv2

    if sketch is None:
        return _cell(empty, size)
    img = np.full(sketch.shape + (3,), 255, np.uint8)
    if mask is not None:
        img[mask] = (0.65 * 255 + 0.35 * MASK_TINT).astype(np.uint8)
    img[sketch > 0.5] = (30, 30, 30)
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)


def mesh_cell(mesh, view: View, size: int) -> np.ndarray:
    """(size, size, 3) uint8: ``mesh`` shaded as seen from ``view`` ("no shape" when it is empty)."""
    import cv2

    from .render import Renderer, shade

    if mesh is None or not len(getattr(mesh, "faces", ())):
        return _cell("no shape", size)
    img = shade(Renderer(mesh).render(view, back=False))
    return cv2.cvtColor(cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA), cv2.COLOR_GRAY2BGR)


def step_label(i: int, step: dict) -> str:
    text = f"#{i} {step.get('kind', '?')}"
    v = step.get("view")
    if isinstance(v, (list, tuple)) and len(v) == 2:
        text += f"  view ({float(v[0]):g}, {float(v[1]):g})"
    secs = step.get("seconds")
    if isinstance(secs, (int, float)):
        text += f"  {secs:.2f} s"
    if step.get("mirror"):
        text += f"  mirror {step['mirror']}"
    if step.get("kind") == "category" and step.get("category"):
        text += f"  -> {step['category']}"
    return text


def step_views(steps: list[dict]) -> list[View]:
    """The view of every step: its own, or for a step without one (undo, a Mirror toggle) the
    last earlier step's (``OVERVIEW`` before any)."""
    out, view = [], OVERVIEW
    for step in steps:
        v = step.get("view")
        if isinstance(v, (list, tuple)) and len(v) == 2:
            view = View(float(v[0]), float(v[1]))
        out.append(view)
    return out


def storyboard(sf, path, size: int = 192) -> Path:
    """Write the storyboard PNG of ``sf`` (a ``recording.SessionFile``) to ``path``. A step whose
    mesh file cannot be read gets a cell saying so; the rest of the board is drawn."""
    import cv2

    if not MIN_CELL <= size <= MAX_CELL:
        raise ValueError(f"the cell size is {MIN_CELL} to {MAX_CELL} pixels, got {size}")
    check_image_path(path)
    refuse_overwriting(path, [sf.path], "the storyboard")
    steps = sf.steps
    if not steps:
        raise ValueError(f"{sf.path} has no steps: nothing to draw")
    gap = 4
    width = 3 * size + 4 * gap
    rows = []
    for i, (step, view) in enumerate(zip(steps, step_views(steps))):
        sketch = sf.sketch(step["sketch"]) if step.get("sketch") else None
        mask = sf.mask(step["mask"]) if step.get("mask") else None
        try:
            mesh = sf.mesh(step.get("mesh"))
            cells = [mesh_cell(mesh, view, size), mesh_cell(mesh, OVERVIEW, size)]
        except ValueError as e:
            log.warning("step %d: %s", i, e)
            cells = [_cell("unreadable mesh", size)] * 2
        cells.insert(0, sketch_cell(sketch, mask, size, f"({step.get('kind', '?')}: no sketch)"))
        row = np.full((LABEL_H + size + gap, width, 3), 255, np.uint8)
        cv2.putText(row, step_label(i, step), (gap + 2, LABEL_H - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (30, 30, 30), 1, cv2.LINE_AA)
        for j, c in enumerate(cells):
            x = gap + j * (size + gap)
            row[LABEL_H : LABEL_H + size, x : x + size] = c
            cv2.rectangle(row, (x - 1, LABEL_H - 1), (x + size, LABEL_H + size), (200, 200, 200), 1)
        rows.append(row)
    head = np.full((LABEL_H + 6, width, 3), 255, np.uint8)
    title = f"{Path(sf.path).name}: {sf.doc.get('category', '?')}, {len(steps)} steps"
    cv2.putText(head, title, (gap + 2, LABEL_H - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    for j, name in enumerate(("sketch (mask tinted)", "after the step, its view", "overview (30, 20)")):
        cv2.putText(head, name, (gap + j * (size + gap) + 2, LABEL_H + 4), cv2.FONT_HERSHEY_SIMPLEX,
                    max(0.25, 0.38 * size / 192), (110, 110, 110), 1, cv2.LINE_AA)
    board = np.concatenate([head] + rows, axis=0)
    return write_image(Path(path), board)
