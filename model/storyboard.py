"""A session's storyboard: PNG pages that show how a shape was modeled, step by step, from the
session file alone (the recorded sketches, masks and meshes; no network runs).

Each step is a row of three cells: the sketch the engine got at the step's view (the editing mask
of a masked edit tinted orange; steps without a sketch, such as undo or a mirror toggle, say what
they did), the mesh after the step seen from that view, and the mesh from a fixed overview
(azimuth 30°, elevation 20°), rendered with ``model.render`` (Lambert-shaded front surface). A
label gives the step's number, kind, view, duration and Mirror setting. ``ga-sketching session
storyboard`` writes one for a session file, and ``ga-sketching study report`` one per task.

A page is at most ``MAX_HEIGHT`` (8192) pixels tall and ``3 * size + 16`` (at most 3088) wide, so a
long session never makes one enormous image: the steps a page cannot hold (``steps_per_page``: 37
at the default cell size of 192, 7 at 1024) go on further pages, ``board_page2.png``,
``board_page3.png``, ... beside ``board.png`` (``page_path``), each titled "page k of n" with its
steps' numbers, and every page but the last ends with a line naming the next one. No step is left
out; a session that fits one page gives the single image it always did."""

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
GAP = 4
HEAD_H = LABEL_H + 6  # a page's title and column names
MIN_CELL, MAX_CELL = 64, 1024
"""The cell sizes (pixels) a storyboard is drawn at."""
MAX_HEIGHT = 8192
"""The tallest a storyboard page gets (pixels); the steps beyond go on further pages."""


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
    scale = step.get("scale")
    if step.get("kind") == "scale" and isinstance(scale, (int, float)):
        text += f" to {float(scale):.2f}"
    v = step.get("view")
    if isinstance(v, (list, tuple)) and len(v) == 2:
        text += f"  view ({float(v[0]):g}, {float(v[1]):g})"
    secs = step.get("seconds")
    if isinstance(secs, (int, float)):
        text += f"  {secs:.2f} s"
    if step.get("mirror"):
        text += f"  mirror {step['mirror']}"
    elif "mirror" in step:  # recorded as off (a file from before the setting was recorded has no key)
        text += "  mirror off"
    if step.get("kind") == "category" and step.get("category"):
        text += f"  -> {step['category']}"
    return text


def step_images(sf, step: dict) -> tuple:
    """``(sketch, mask, empty)`` of a step for its sketch cell (``sketch_cell``): the recorded sketch and mask
    (None where there is none) and the text for a step without a sketch. A damaged image (a session read with
    ``load_session(..., damaged)``) raises ``ValueError`` naming it."""
    sketch = sf.sketch(step["sketch"]) if step.get("sketch") else None
    mask = sf.mask(step["mask"]) if step.get("mask") else None
    return sketch, mask, f"({step.get('kind', '?')}: no sketch)"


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


SHAPE_KEPT = ("points",)
"""Steps that leave the shape as it was (a point cloud set or cleared conditions the later steps only), so they
record no mesh of their own; a ``mirror`` step without a result (no shape to extract again) is one too."""


def step_meshes(steps: list[dict]) -> list[str | None]:
    """The mesh file after every step: its own ``mesh``, or for a step that leaves the shape as it was
    (``SHAPE_KEPT``, a ``mirror`` step without a result) the last earlier step's; None where there is no shape."""
    out, mesh = [], None
    for step in steps:
        if not (step.get("kind") in SHAPE_KEPT or (step.get("kind") == "mirror" and step.get("result") is None)):
            mesh = step.get("mesh")
        out.append(mesh)
    return out


def steps_per_page(size: int) -> int:
    """How many steps one page holds at cell size ``size`` (its height within ``MAX_HEIGHT``,
    room for the line naming the next page included)."""
    return max(1, (MAX_HEIGHT - HEAD_H - LABEL_H) // (LABEL_H + size + GAP))


def page_path(path, k: int) -> Path:
    """Where page ``k`` (1-based) of the storyboard at ``path`` goes: ``path`` itself for the
    first, ``<stem>_page<k><suffix>`` beside it for the others."""
    path = Path(path)
    return path if k == 1 else path.with_name(f"{path.stem}_page{k}{path.suffix}")


def page_paths(path, n_steps: int, size: int = 192) -> list[Path]:
    """Every page file the storyboard of a session of ``n_steps`` steps writes at ``path``."""
    per = steps_per_page(size)
    return [page_path(path, k + 1) for k in range(max(1, -(-n_steps // per)))]


def _text(img: np.ndarray, text: str, org, scale: float, color) -> None:
    """``text`` at ``org``, its font made smaller where it would run past the image's right edge."""
    import cv2

    room = img.shape[1] - org[0] - 2
    width = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
    if width > room > 0:
        scale = max(0.25, scale * room / width)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, 1, cv2.LINE_AA)


def _step_row(sf, i: int, step: dict, view: View, size: int, width: int, mesh_rel: str | None) -> np.ndarray:
    import cv2

    try:
        sketch, mask, empty = step_images(sf, step)
    except ValueError as e:  # a damaged sketch or mask (``load_session(..., damaged)``): the rest is drawn
        log.warning("step %d: %s", i, e)
        sketch, mask, empty = None, None, "unreadable sketch"
    try:
        mesh = sf.mesh(mesh_rel)
        cells = [mesh_cell(mesh, view, size), mesh_cell(mesh, OVERVIEW, size)]
    except ValueError as e:
        log.warning("step %d: %s", i, e)
        cells = [_cell("unreadable mesh", size)] * 2
    cells.insert(0, sketch_cell(sketch, mask, size, empty))
    row = np.full((LABEL_H + size + GAP, width, 3), 255, np.uint8)
    _text(row, step_label(i, step), (GAP + 2, LABEL_H - 7), 0.45, (30, 30, 30))
    for j, c in enumerate(cells):
        x = GAP + j * (size + GAP)
        row[LABEL_H : LABEL_H + size, x : x + size] = c
        cv2.rectangle(row, (x - 1, LABEL_H - 1), (x + size, LABEL_H + size), (200, 200, 200), 1)
    return row


def storyboard(sf, path, size: int = 192) -> list[Path]:
    """Write the storyboard of ``sf`` (a ``recording.SessionFile``) to ``path`` and, for a session
    longer than ``steps_per_page(size)`` steps, its further pages beside it (``page_path``); returns
    the files written, first page first. Further pages that an earlier, longer storyboard left at
    ``path`` are removed. A step whose mesh file cannot be read gets a cell saying so; the rest of
    the board is drawn."""
    import cv2

    if not MIN_CELL <= size <= MAX_CELL:
        raise ValueError(f"the cell size is {MIN_CELL} to {MAX_CELL} pixels, got {size}")
    steps = sf.steps
    if not steps:
        raise ValueError(f"{sf.path} has no steps: nothing to draw")
    paths = page_paths(path, len(steps), size)
    for p in paths:
        check_image_path(p)
        refuse_overwriting(p, [sf.path], "the storyboard")
    per, n = steps_per_page(size), len(paths)
    width = 3 * size + 4 * GAP
    views, meshes = step_views(steps), step_meshes(steps)
    written = []
    for k, p in enumerate(paths):
        first, last = k * per, min(len(steps), (k + 1) * per) - 1
        head = np.full((HEAD_H, width, 3), 255, np.uint8)
        title = f"{Path(sf.path).name}: {sf.doc.get('category', '?')}, {len(steps)} steps"
        if n > 1:
            title += f"; page {k + 1} of {n}: #{first}-#{last}"
        _text(head, title, (GAP + 2, LABEL_H - 3), 0.55, (0, 0, 0))
        for j, name in enumerate(("sketch (mask tinted)", "after the step, its view", "overview (30, 20)")):
            cv2.putText(head, name, (GAP + j * (size + GAP) + 2, LABEL_H + 4), cv2.FONT_HERSHEY_SIMPLEX,
                        max(0.25, 0.38 * size / 192), (110, 110, 110), 1, cv2.LINE_AA)
        parts = [head] + [_step_row(sf, i, steps[i], views[i], size, width, meshes[i]) for i in range(first, last + 1)]
        if k + 1 < n:
            foot = np.full((LABEL_H, width, 3), 255, np.uint8)
            _text(foot, f"... steps #{last + 1}-#{len(steps) - 1} continue on {paths[k + 1].name}",
                  (GAP + 2, LABEL_H - 7), 0.45, (0, 0, 160))
            parts.append(foot)
        written.append(write_image(p, np.concatenate(parts, axis=0)))
    k = n + 1  # the further pages of an earlier, longer board at ``path`` would pass for this one's
    while page_path(path, k).is_file():
        page_path(path, k).unlink()
        k += 1
    return written
