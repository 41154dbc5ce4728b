"""The canvas's drawing model, free of Qt: strokes, one immutable sketch state per edit, per-view
histories and drafts, rasterization for the engine, and loading a sketch image.

Model
-----
* A ``Stroke`` is a polyline in normalized canvas coordinates: ``(x, y)`` in [0, 1]^2 with
  ``(0, 0)`` the top-left corner of the square drawing area and y pointing down (the image
  convention of ``model.cameras``: ``col = x * 256``, ``row = y * 256``). Its ``width`` is a
  fraction of the drawing area's side, so strokes do not depend on the widget's size or on the
  screen's device-pixel ratio.
* A ``Sketch`` is one immutable state of a view's canvas: an optional raster ``base`` (a
  reference sketch rendered by the engine or a loaded image; 256x256 float32, 1 = stroke) below
  an ordered tuple of ``ink`` strokes (pen and line add ink, the eraser removes ink from the base
  and from earlier strokes), plus an ordered tuple of ``mask`` strokes (the mask brush adds to
  the editing mask, the un-mask brush removes from it). Editing returns a new ``Sketch``; states
  share their arrays, so keeping every state for undo is cheap.
* A ``Selection`` (``Sketch.select(lasso)``) is a part of one state taken by a lasso: the strokes
  wholly inside it and the other pixels inside it. ``Sketch.edit_selection`` moves, copies, mirrors
  or deletes that part and returns the new state with the part's selection at its new place.
* A ``SketchHistory`` is the undo/redo stack of one view's canvas, with a *clean* marker: the
  state that was last generated from or that came from the engine. ``dirty`` means the canvas
  holds strokes the shape has not seen yet; the app never drops a dirty history silently (it keeps
  it as a draft of its view, see ``Drafts``).

Rasterization (``Sketch.raster``): the model was trained on binary 1-2 px lines (OpenCV adaptive
thresholds of rendered depth and normals, ``model.lines``), so the engine gets binary strokes of
about that width whatever the display size: ink strokes are drawn 4x supersampled (1024^2) with a
width of ``clamp(width * 256, PEN_MIN_PX, PEN_MAX_PX)`` pixels at 256, area-averaged down to
256^2 and thresholded at ``INK_THRESHOLD`` (a little under half coverage, so that thin diagonal
lines stay connected). The result is exactly (256, 256) float32 with values in {0, 1}. Eraser
and mask strokes keep their full width (they cover areas, not lines). A bar stroke (a thin part
in one straight stroke) is drawn as the outline of a band ``BAR_PX`` wide, in lines of
``PEN_MIN_PX``. The engine gets ``Sketch.engine_image(category)``: the raster with, for the
categories of ``OUTLINE_GROW_PX``, the outlines of closed regions wider outward
(``grow_outline``), as the training sketches' silhouettes are wider than their inner lines.
"""

from __future__ import annotations

import enum
import functools
import io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from model.images import MAX_PIXELS, TooLarge, alpha_ink, decode, flatten

SIZE = 256
"""Side of the engine's sketch image (``model.cameras.IMG``)."""
SUPERSAMPLE = 4
PEN_MIN_PX = 2.0
"""Measured (RESULTS.md 2026-12-23, ``scripts/line_width_check.py``: the stored test sketches traced
into pen strokes, one view, 20 shapes): 1-px strokes gave the bundled models IoU 0.218 (chair),
0.271 (airplane) and 0.000 (animal), 2-px strokes 0.396 / 0.522 / 0.638, and 2.5-3 px no more for
chairs and airplanes; the recipe's lines, which the models learned, are 1-4 px wide."""
PEN_MAX_PX = 2.0
BAR_PX = 6.0
"""Width at 256 of the band whose outline the bar tool draws (a chair leg of side 0.025 is 6.4 px):
one stroke gives a thin part both its outlines, as the training sketches show it; a single pen line
there reads as the edge of a solid block (``scripts/thin_parts_check.py``)."""
INK_THRESHOLD = 0.4
MASK_THRESHOLD = 0.5
OUTLINE_GROW_PX = {"animal": 1}
"""Per category, how many pixels wider (outward) the outlines of the drawing's closed regions go to
the engine (``Sketch.engine_image``): the recipe draws a silhouette wider than inner lines, and the
animal model learned that. Measured (RESULTS.md, 2026-12-23; the stored test sketches traced into
2-px pen strokes, one view, 20 shapes each): animal IoU 0.638 -> 0.788 with 1 px (the stored
sketches: 0.808); airplane 0.522 -> 0.478, so 0 there; chair IoU and CD within noise, NC +0.006 (0)."""


class Tool(str, enum.Enum):
    PEN = "pen"
    LINE = "line"
    BAR = "bar"
    ERASER = "eraser"
    MASK = "mask"
    UNMASK = "unmask"
    MASK_AREA = "mask_area"
    """The mask tool with Ctrl: the region inside a lasso is added to the mask (points: its outline)."""
    UNMASK_AREA = "unmask_area"
    SELECT = "select"
    """Not a stroke: the lasso that selects a part of the drawing (``Sketch.edit_selection``)."""

    @property
    def is_mask(self) -> bool:
        return self in (Tool.MASK, Tool.UNMASK, Tool.MASK_AREA, Tool.UNMASK_AREA)

    @property
    def adds(self) -> bool:
        return self in (Tool.PEN, Tool.LINE, Tool.BAR, Tool.MASK, Tool.MASK_AREA)

    @property
    def area(self) -> bool:
        """A filled lasso (its points are the outline), not a line."""
        return self in (Tool.MASK_AREA, Tool.UNMASK_AREA)

    @property
    def straight(self) -> bool:
        """Press, drag, release: a straight segment."""
        return self in (Tool.LINE, Tool.BAR)


@dataclass(frozen=True)
class Stroke:
    """A polyline in normalized canvas coordinates (see the module docstring)."""

    tool: Tool
    points: tuple[tuple[float, float], ...]
    width: float
    """Fraction of the drawing area's side."""

    def __post_init__(self):
        if not self.points:
            raise ValueError("a stroke needs at least one point")
        if not (self.width > 0 and math.isfinite(self.width)):
            raise ValueError(f"stroke width must be positive, got {self.width}")

    def scaled(self, factor: float, centre: tuple[float, float] = (0.5, 0.5)) -> Stroke:
        cx, cy = centre
        pts = tuple((cx + (x - cx) * factor, cy + (y - cy) * factor) for x, y in self.points)
        return replace(self, points=pts, width=self.width * factor)

    def raster_width(self) -> float:
        """Width in pixels at 256 used for the engine's image (for a bar: its band's width, whose
        outline is drawn with lines of ``PEN_MIN_PX``)."""
        px = self.width * SIZE
        if self.tool in (Tool.PEN, Tool.LINE):
            return float(min(max(px, PEN_MIN_PX), PEN_MAX_PX))
        if self.tool is Tool.BAR:
            return float(max(px, 2.0 * PEN_MIN_PX))
        return float(max(px, 1.0))


def _draw(canvas: np.ndarray, stroke: Stroke, value: float) -> None:
    """Draw ``stroke`` into a supersampled float canvas (SIZE * SUPERSAMPLE square)."""
    n = canvas.shape[0]
    shift = 4
    pts = np.round(np.asarray(stroke.points, np.float64) * n * (1 << shift)).astype(np.int32)

    def polyline(target: np.ndarray, width_px: float, v: float) -> None:
        thick = max(1, int(round(width_px * n / SIZE)))
        if len(pts) == 1:
            cv2.circle(target, tuple(int(c) for c in pts[0]), max(1, (thick * (1 << shift)) // 2), v, -1,
                       cv2.LINE_8, shift)
        else:
            cv2.polylines(target, [pts.reshape(-1, 1, 2)], False, v, thick, cv2.LINE_8, shift)

    if stroke.tool.area:
        if len(pts) >= 3:
            cv2.fillPoly(canvas, [pts.reshape(-1, 1, 2)], value, cv2.LINE_8, shift)
        return
    if stroke.tool is Tool.BAR:
        # the outline of a band: the band widened by a pen line, less the band narrowed by one
        ring = np.zeros_like(canvas)
        polyline(ring, stroke.raster_width() + PEN_MIN_PX, 1.0)
        polyline(ring, stroke.raster_width() - PEN_MIN_PX, 0.0)
        np.maximum(canvas, ring * value, out=canvas)
    else:
        polyline(canvas, stroke.raster_width(), value)


SMOOTHING_MAX = 10
"""The pen's strongest smoothing (``smooth_points``)."""


def smooth_points(points, strength: float) -> tuple[tuple[float, float], ...]:
    """A freehand polyline (normalized points) with the jitter of the hand taken out: resampled
    every half pixel at 256 along its length and averaged with a Gaussian of ``strength`` pixels
    (0: the points as they are; at most ``SMOOTHING_MAX``), its two ends kept where they were
    (and a closed stroke stays closed)."""
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    if strength <= 0 or len(pts) < 3:
        return tuple(map(tuple, pts.tolist()))
    sigma = float(min(strength, SMOOTHING_MAX)) / SIZE
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    length = float(seg.sum())
    if length <= 0:
        return tuple(map(tuple, pts.tolist()))
    at = np.concatenate([[0.0], np.cumsum(seg)])
    step = 0.5 / SIZE
    t = np.linspace(0.0, length, max(3, int(math.ceil(length / step)) + 1))
    xy = np.stack([np.interp(t, at, pts[:, 0]), np.interp(t, at, pts[:, 1])], 1)
    half = max(1, int(math.ceil(3 * sigma / step)))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) * step / sigma) ** 2)
    k /= k.sum()
    # the ends are fixed: pad by point reflection through them, so a straight end stays straight
    pad = min(half, len(xy) - 1)
    head = 2 * xy[0] - xy[pad:0:-1]
    tail = 2 * xy[-1] - xy[-2:-pad - 2:-1]
    ext = np.concatenate([head, xy, tail])
    ext = np.concatenate([np.repeat(ext[:1], half - pad, 0), ext, np.repeat(ext[-1:], half - pad, 0)])
    out = np.stack([np.convolve(ext[:, i], k, mode="valid") for i in range(2)], 1)
    out[0], out[-1] = pts[0], pts[-1]
    keep = np.unique(np.concatenate([np.arange(0, len(out), 2), [len(out) - 1]]))  # every pixel or so
    return tuple(map(tuple, out[keep].tolist()))


def grow_outline(img: np.ndarray, strokes: np.ndarray, px: int) -> np.ndarray:
    """``img`` (bool, (H, W)) with the outlines of its closed regions ``px`` pixels wider, outward:
    each time, the background pixels outside the drawing (connected to the image border through
    background, 4-connected) that touch (8-connected) a pixel of ``strokes`` lying within 3 pixels
    of an enclosed background region become ink. Open lines, inner lines and holes stay as they are."""
    out = np.asarray(img, bool).copy()
    strokes = np.asarray(strokes, bool) & out
    k3, k7 = np.ones((3, 3), np.uint8), np.ones((7, 7), np.uint8)
    for _ in range(int(px)):
        _, lab = cv2.connectedComponents((~out).astype(np.uint8), connectivity=4)
        edge = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
        outside = np.isin(lab, edge[edge > 0]) & ~out
        enclosed = ~out & ~outside
        rim = strokes & (cv2.dilate(enclosed.astype(np.uint8), k7) > 0)
        grown = outside & (cv2.dilate(rim.astype(np.uint8), k3) > 0)
        out |= grown
        strokes |= grown
    return out


def _downsample(big: np.ndarray) -> np.ndarray:
    return cv2.resize(big, (SIZE, SIZE), interpolation=cv2.INTER_AREA)


def _supersampled(strokes, base: np.ndarray | None = None) -> np.ndarray:
    """(SIZE * SUPERSAMPLE,) * 2 float32: ``strokes`` drawn in order (adding tools 1, the others 0) over ``base``
    (or nothing)."""
    n = SIZE * SUPERSAMPLE
    big = np.zeros((n, n), np.float32) if base is None else cv2.resize(base, (n, n), interpolation=cv2.INTER_NEAREST)
    for s in strokes:
        _draw(big, s, 1.0 if s.tool.adds else 0.0)
    return big


def _render(strokes, base: np.ndarray | None, threshold: float) -> np.ndarray:
    """(SIZE, SIZE) bool: ``_supersampled`` area-averaged down and thresholded at ``threshold``."""
    return _downsample(_supersampled(strokes, base)) >= threshold


def _render_mask(strokes) -> np.ndarray:
    """(SIZE, SIZE) bool: the mask ``strokes`` drawn in order, supersampled; a pixel is in when more than
    ``MASK_THRESHOLD`` of it is covered, and one covered exactly half is in when its top-left sub-pixel is. So
    the strokes of an inverted mask (``Sketch.mask_inverted``) give exactly the complement, edges included."""
    k = SUPERSAMPLE
    sub = (_supersampled(strokes) > 0.5).reshape(SIZE, k, SIZE, k)
    covered = sub.sum(axis=(1, 3)) / (k * k)
    return (covered > MASK_THRESHOLD) | ((covered == MASK_THRESHOLD) & sub[:, 0, :, 0])


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, np.float32)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Sketch:
    """One immutable state of a view's canvas (see the module docstring)."""

    base: np.ndarray | None = None
    ink: tuple[Stroke, ...] = ()
    mask: tuple[Stroke, ...] = ()
    base_kind: str = ""
    """Where ``base`` came from: ``"reference"``, ``"image"`` or ``""``."""

    def __post_init__(self):
        if self.base is not None:
            b = np.asarray(self.base)
            if b.shape != (SIZE, SIZE):
                raise ValueError(f"base must be ({SIZE}, {SIZE}), got {b.shape}")
            object.__setattr__(self, "base", _readonly(b))

    # -- edits (each returns a new state) -------------------------------------------------------

    def add(self, stroke: Stroke) -> Sketch:
        if stroke.tool.is_mask:
            return replace(self, mask=self.mask + (stroke,))
        return replace(self, ink=self.ink + (stroke,))

    def cleared(self) -> Sketch:
        """No ink (base and strokes gone); the mask stays."""
        return replace(self, base=None, ink=(), base_kind="")

    def mask_cleared(self) -> Sketch:
        return replace(self, mask=())

    def mask_inverted(self) -> Sketch:
        """The editing mask turned inside out: the whole canvas, then each mask stroke with the
        opposite effect (what added now removes and the other way round)."""
        flip = {Tool.MASK: Tool.UNMASK, Tool.UNMASK: Tool.MASK, Tool.MASK_AREA: Tool.UNMASK_AREA,
                Tool.UNMASK_AREA: Tool.MASK_AREA}
        whole = Stroke(Tool.MASK_AREA, ((-0.01, -0.01), (1.01, -0.01), (1.01, 1.01), (-0.01, 1.01)), 1.0 / SIZE)
        return replace(self, mask=(whole,) + tuple(replace(m, tool=flip[m.tool]) for m in self.mask))

    def with_base(self, base: np.ndarray | None, kind: str, keep_ink: bool = True) -> Sketch:
        return replace(self, base=base, base_kind=kind if base is not None else "",
                       ink=self.ink if keep_ink else ())

    def scaled(self, factor: float) -> Sketch:
        """Strokes and mask scaled about the centre of the canvas (the base is not: it is
        re-rendered by the engine at the new scale)."""
        return replace(self, ink=tuple(s.scaled(factor) for s in self.ink),
                       mask=tuple(s.scaled(factor) for s in self.mask))

    def zoomed(self, factor: float) -> Sketch:
        """This sketch zoomed by ``factor`` about the image centre (the object origin), the base
        layer resampled: what the canvas shows while the wheel scales the shape."""
        if factor == 1.0:
            return self
        c = (SIZE - 1) / 2.0  # pixel-centre coordinates of the image centre
        base = None
        if self.base is not None:
            m = np.array([[factor, 0, (1 - factor) * c], [0, factor, (1 - factor) * c]], np.float32)
            z = cv2.warpAffine(self.base, m, (SIZE, SIZE), flags=cv2.INTER_LINEAR, borderValue=0.0)
            base = (z >= 0.5 * min(1.0, factor)).astype(np.float32)
        return replace(self, base=base).scaled(factor)

    # -- queries --------------------------------------------------------------------------------

    @property
    def has_mask(self) -> bool:
        return bool(self.mask_raster().any()) if self.mask else False

    @property
    def has_ink(self) -> bool:
        """Whether the engine image has any stroke pixel."""
        return bool(self.raster().any())

    @property
    def is_blank(self) -> bool:
        return self.base is None and not self.ink and not self.mask

    @functools.cached_property
    def _raster(self) -> np.ndarray:
        if self.base is None and not self.ink:
            return _readonly(np.zeros((SIZE, SIZE), np.float32))
        return _readonly(_render(self.ink, self.base, INK_THRESHOLD).astype(np.float32))

    def raster(self) -> np.ndarray:
        """(256, 256) float32 in {0, 1}, 1 = stroke: the canvas's image (read-only)."""
        return self._raster

    def engine_image(self, category: str) -> np.ndarray:
        """(256, 256) float32 in {0, 1}: what the engine gets for ``category``: ``raster`` with the
        outlines that the user's drawing makes around closed regions ``OUTLINE_GROW_PX[category]`` pixels
        wider (``grow_outline``): the strokes' and a loaded image's (a drawing too, e.g. one saved by Save
        sketch image, which then reads back as it was sent), not the engine's reference sketch's."""
        px = OUTLINE_GROW_PX.get(category, 0)
        img = self.raster() > 0
        loaded = self.base is not None and self.base_kind == "image"
        if not px or not (loaded or any(s.tool.adds for s in self.ink)):
            return img.astype(np.float32)
        strokes = img if self.base is None or loaded else img & _render(self.ink, None, INK_THRESHOLD)
        return grow_outline(img, strokes, px).astype(np.float32)

    @functools.cached_property
    def _mask_raster(self) -> np.ndarray:
        out = np.zeros((SIZE, SIZE), bool) if not self.mask else _render_mask(self.mask)
        out.setflags(write=False)
        return out

    def mask_raster(self) -> np.ndarray:
        """(256, 256) bool editing mask (read-only)."""
        return self._mask_raster

    # -- a selected part of the drawing -----------------------------------------------------------

    def select(self, lasso) -> Selection | None:
        """What the lasso ``lasso`` (normalized points, at least 3) takes of this sketch, or None
        when nothing is drawn inside it: the strokes whose every point lies inside it (whole, as
        vectors) and every other pixel of the drawing inside it (the reference sketch or loaded
        image, and the inside part of a stroke that crosses the lasso)."""
        poly = _polygon(lasso)
        region = polygon_region(poly)
        strokes = tuple(s for s in self.ink if s.tool.adds and _inside(poly, s))
        if not strokes and not (self.raster() > 0)[region].any():
            return None
        return Selection(tuple(map(tuple, poly.tolist())), strokes, _readonly_bool(region))

    def edit_selection(self, selection: Selection, op: str, offset: tuple[float, float] = (0.0, 0.0),
                       factor: float = 1.0) -> tuple[Sketch, Selection | None]:
        """``(sketch, selection)``: this sketch with the selected part moved by ``offset``
        (``op="move"``; normalized, rounded to whole pixels at 256), copied there
        (``"duplicate"``), removed (``"delete"``) or mirrored left to right about the vertical line
        through the middle of the lasso's bounds (``"flip"``) or scaled by ``factor`` about the
        middle of those bounds (``"scale"``: strokes keep their width, pixels are resampled), and
        the selection of the part at its
        new place (of the copy after a duplicate; None after a delete), which takes just that part
        and not what lies under it there.

        Everything else keeps its pixels: outside the part's old and new places (grown by a pixel)
        the engine image is unchanged. An eraser works on the strokes drawn before it, so the
        strokes that an eraser drew over near the part, and the strokes that cross its outline, are
        merged with that eraser into the base layer first (as pixels, what the canvas showed), and
        that base becomes ``base_kind="image"``: the user's drawing, no longer the engine's
        reference. The whole strokes taken stay vectors unless merged so. The editing mask is not
        touched."""
        if op not in SELECTION_OPS:
            raise ValueError(f"unknown selection edit {op!r}; one of {', '.join(SELECTION_OPS)}")
        poly = _polygon(selection.lasso)
        move = _selection_transform(poly, op, offset, factor)
        inside = [any(s is t for t in selection.strokes) for s in self.ink]
        cut = np.array(selection.pixels, bool)  # the pixels taken (whole strokes move as vectors)
        zone = cut | (move.pixels(cut) if move is not None else False)
        reach = [_reach(s) for s in self.ink]
        moved_reach = [move.pixels(r) if (move is not None and ok) else None for r, ok in zip(reach, inside)]
        bake = set()
        for i, s in enumerate(self.ink):
            if not s.tool.adds and (reach[i] & zone).any():
                bake.add(i)  # an eraser where the pixels leave or land
            elif s.tool.adds and not inside[i] and (reach[i] & cut).any():
                bake.add(i)  # a stroke that crosses the lasso: its inside part is taken as pixels
        for i, s in enumerate(self.ink):  # an eraser later than a whole stroke taken, where it is or goes
            if s.tool.adds or i in bake:
                continue
            for j in range(i):
                if inside[j] and ((reach[i] & reach[j]).any()
                                  or (moved_reach[j] is not None and (reach[i] & moved_reach[j]).any())):
                    bake.add(i)
                    break
        changed = True
        while changed:  # an eraser and a stroke drawn before it that it overlaps are merged together
            changed = False
            for i, s in enumerate(self.ink):
                if i in bake:
                    continue
                for j in list(bake):
                    if i < j and s.tool.adds != self.ink[j].tool.adds and (reach[i] & reach[j]).any():
                        bake.add(i)
                        changed = True
                        break
        for i in bake:
            if inside[i]:
                cut |= _footprint(self.ink[i])  # a whole stroke merged: taken as its pixels
        layer = np.zeros((SIZE, SIZE), bool) if self.base is None else self.base >= 0.5
        if bake:
            # where a merged stroke reaches, the base takes the canvas's image itself: drawn over it,
            # the strokes that stay vectors give back exactly the image they gave (a pixel's block of
            # the base is 1 only where the image was)
            # (less the whole strokes that move as vectors: they leave nothing behind)
            near = np.logical_or.reduce([reach[i] for i in bake])
            going = [i for i, ok in enumerate(inside) if ok and i not in bake]
            image = self.raster() > 0 if not going else _render(
                [s for i, s in enumerate(self.ink) if i not in going], self.base, INK_THRESHOLD)
            layer = np.where(near, image, layer)
        taken = layer & cut
        if op == "delete":
            out = layer & ~cut
        elif op == "duplicate":
            out = layer | move.pixels(taken)
        else:
            out = (layer & ~cut) | move.pixels(taken)
        ink, moved = [], []
        for i, s in enumerate(self.ink):
            if i in bake or (inside[i] and op == "delete"):
                continue
            if inside[i] and op in ("move", "flip", "scale"):
                s = move.stroke(s)
                moved.append(s)
            ink.append(s)
        if op == "duplicate":
            moved = [move.stroke(s) for i, s in enumerate(self.ink) if inside[i] and i not in bake]
            ink += moved
        if not bake and not taken.any():
            base, kind = self.base, self.base_kind  # only whole strokes moved: the base layer as it was
        elif out.any():
            base, kind = out.astype(np.float32), "image"
        else:  # (every pixel deleted, or moved off the canvas: an empty canvas, not an empty image of the user's)
            base, kind = None, ""
        sketch = replace(self, base=base, base_kind=kind, ink=tuple(ink))
        if move is None:
            return sketch, None
        lasso = move.stroke(Stroke(Tool.PEN, selection.lasso, 1.0)).points
        return sketch, Selection(lasso, tuple(moved), _readonly_bool(move.pixels(taken)))


def _readonly_bool(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, bool)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Selection:
    """A selected part of one sketch state (``Sketch.select``): the lasso shown around it (normalized
    points), the whole strokes it takes (by identity: the state's own ``Stroke`` objects) and the
    pixels it takes besides them ((SIZE, SIZE) bool; any ink the state has there)."""

    lasso: tuple[tuple[float, float], ...]
    strokes: tuple[Stroke, ...]
    pixels: np.ndarray


SELECTION_OPS = ("move", "duplicate", "delete", "flip", "scale")
SCALE_RANGE = (0.25, 4.0)
"""How much one selection edit may scale a part (``Sketch.edit_selection(..., "scale", factor=k)``)."""


def _polygon(polygon) -> np.ndarray:
    poly = np.asarray(polygon, np.float64).reshape(-1, 2)
    if len(poly) < 3 or not np.isfinite(poly).all():
        raise ValueError("a selection needs a polygon of at least 3 finite points")
    return poly


def polygon_region(polygon) -> np.ndarray:
    """(SIZE, SIZE) bool: the pixels at 256 whose centres lie inside ``polygon`` (normalized points)."""
    poly = _polygon(polygon)
    out = np.zeros((SIZE, SIZE), np.uint8)
    shift = 4
    pts = np.round((poly * SIZE - 0.5) * (1 << shift)).astype(np.int32)  # pixel-centre coordinates
    cv2.fillPoly(out, [pts.reshape(-1, 1, 2)], 1, cv2.LINE_8, shift)
    return out.astype(bool)


def point_in_polygon(polygon, point) -> bool:
    return cv2.pointPolygonTest(np.asarray(polygon, np.float32).reshape(-1, 1, 2),
                                (float(point[0]), float(point[1])), False) >= 0


def _inside(poly: np.ndarray, s: Stroke) -> bool:
    c = np.asarray(poly, np.float32).reshape(-1, 1, 2)
    return all(cv2.pointPolygonTest(c, (float(x), float(y)), False) >= 0 for x, y in s.points)


def _footprint(s: Stroke) -> np.ndarray:
    """(SIZE, SIZE) bool: the pixels that ``s`` alone gives the canvas's image."""
    return _coverage(s) >= INK_THRESHOLD


def _coverage(s: Stroke) -> np.ndarray:
    """(SIZE, SIZE) float: how much of each pixel ``s`` covers (an eraser as wide as it erases)."""
    big = np.zeros((SIZE * SUPERSAMPLE, SIZE * SUPERSAMPLE), np.float32)
    _draw(big, s, 1.0)
    return _downsample(big)


def reaches_image(s: Stroke) -> bool:
    """Whether any of ``s`` lies on the canvas's image ([0, 1]^2): a stroke drawn wholly beside it (in the margin
    of a canvas wider than its square) shows nothing and reaches neither the engine's image nor the mask."""
    if any(0.0 <= x <= 1.0 and 0.0 <= y <= 1.0 for x, y in s.points):
        return True
    if s.tool.area and len(s.points) < 3:
        return False
    return bool((_coverage(s) > 0).any())  # (a line across the square, or a lasso around it)


def _reach(s: Stroke) -> np.ndarray:
    """(SIZE, SIZE) bool: every pixel ``s`` touches at all, and its neighbours (where two strokes
    can change each other's pixels)."""
    return cv2.dilate((_coverage(s) > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


@dataclass(frozen=True)
class _Move:
    """A selection edit's map, in pixels at 256 (pixel edges at integers): a shift by whole pixels
    (dx, dy), or with ``flip2`` the mirror image about the column line x = flip2 / 2, or with
    ``scale`` != 1 a scaling about ``centre``."""

    dx: int = 0
    dy: int = 0
    flip2: int | None = None
    scale: float = 1.0
    centre: tuple[float, float] = (0.0, 0.0)

    def pixels(self, img: np.ndarray) -> np.ndarray:
        if self.scale != 1.0:
            # resampled 4x supersampled and area-averaged down, so that shrunk lines stay connected
            k, n = self.scale, SUPERSAMPLE
            cx, cy = (c * n for c in self.centre)
            m = np.array([[k, 0, (1 - k) * (cx - 0.5)], [0, k, (1 - k) * (cy - 0.5)]], np.float32)
            big = cv2.resize(img.astype(np.float32), (SIZE * n, SIZE * n), interpolation=cv2.INTER_NEAREST)
            big = cv2.warpAffine(big, m, (SIZE * n, SIZE * n), flags=cv2.INTER_LINEAR, borderValue=0.0)
            return _downsample(big) >= INK_THRESHOLD
        out = np.zeros_like(img)
        rows, cols = np.nonzero(img)
        if self.flip2 is not None:
            cols = self.flip2 - 1 - cols
        rows, cols = rows + self.dy, cols + self.dx
        ok = (rows >= 0) & (rows < SIZE) & (cols >= 0) & (cols < SIZE)
        out[rows[ok], cols[ok]] = True
        return out

    def stroke(self, s: Stroke) -> Stroke:
        if self.scale != 1.0:
            cx, cy = (c / SIZE for c in self.centre)
            k = self.scale
            return replace(s, points=tuple((cx + k * (x - cx), cy + k * (y - cy)) for x, y in s.points))
        fx = (lambda x: self.flip2 / SIZE - x) if self.flip2 is not None else (lambda x: x)
        pts = tuple((fx(x) + self.dx / SIZE, y + self.dy / SIZE) for x, y in s.points)
        return replace(s, points=pts)


def _selection_transform(poly: np.ndarray, op: str, offset, factor: float) -> _Move | None:
    if op == "delete":
        return None
    if op == "flip":
        return _Move(flip2=int(round((poly[:, 0].min() + poly[:, 0].max()) * SIZE)))
    if op == "scale":
        k = float(factor)
        if not (math.isfinite(k) and SCALE_RANGE[0] <= k <= SCALE_RANGE[1]):
            raise ValueError(f"a selection scales by {SCALE_RANGE[0]} to {SCALE_RANGE[1]} at a time, got {factor}")
        centre = ((poly[:, 0].min() + poly[:, 0].max()) / 2 * SIZE, (poly[:, 1].min() + poly[:, 1].max()) / 2 * SIZE)
        return _Move(scale=k, centre=centre)
    dx, dy = (float(v) for v in offset)
    if not (math.isfinite(dx) and math.isfinite(dy)):
        raise ValueError(f"a selection offset must be finite, got {offset}")
    return _Move(int(round(dx * SIZE)), int(round(dy * SIZE)))


@dataclass
class SketchHistory:
    """Undo/redo of one view's canvas, with a clean marker (see the module docstring)."""

    states: list[Sketch] = field(default_factory=lambda: [Sketch()])
    index: int = 0
    clean: Sketch | None = None
    limit: int = 200
    seen: Sketch | None = None
    """A second state the shape has seen (the canvas before a masked edit used its mask up), so that undoing
    back to it brings the mask back as it was generated from, not as strokes still to generate."""

    def __post_init__(self):
        if self.clean is None:
            self.clean = self.states[self.index]

    @property
    def current(self) -> Sketch:
        return self.states[self.index]

    def push(self, state: Sketch) -> Sketch:
        del self.states[self.index + 1 :]
        self.states.append(state)
        if len(self.states) > self.limit:
            drop = len(self.states) - self.limit
            del self.states[:drop]
        self.index = len(self.states) - 1
        return state

    @property
    def can_undo(self) -> bool:
        return self.index > 0

    @property
    def can_redo(self) -> bool:
        return self.index < len(self.states) - 1

    def undo(self) -> Sketch:
        if self.can_undo:
            self.index -= 1
        return self.current

    def redo(self) -> Sketch:
        if self.can_redo:
            self.index += 1
        return self.current

    def replace_or_push(self, state: Sketch) -> Sketch:
        """Replace the only state of a fresh, untouched history (so that undo does not go back to
        a blank canvas the user never saw as such), else push. ``state`` the current one over a base when no state
        has one yet (a new view's canvas drawn on before its reference sketch came): the base goes under every state,
        so that undo takes back the strokes, not the reference sketch."""
        if len(self.states) == 1 and self.current.is_blank:
            was_clean = self.current is self.clean
            self.states[0] = state
            if was_clean:
                self.clean = state
            return state
        cur = self.current
        if (state.base is not None and all(s.base is None for s in self.states) and state.ink == cur.ink
                and state.mask == cur.mask):
            under = {id(s): replace(s, base=state.base, base_kind=state.base_kind) for s in self.states}
            under[id(cur)] = state
            self.clean = under.get(id(self.clean), self.clean)
            self.seen = under.get(id(self.seen), self.seen) if self.seen is not None else None
            self.states = [under[id(s)] for s in self.states]
            return state
        return self.push(state)

    def restart(self, state: Sketch) -> Sketch:
        """Start over from ``state``, clean: the canvas after a shape step that drew it anew (a global scaling),
        whose earlier states belong to the shape before the step and must not come back with an undo as
        strokes not yet generated."""
        self.states, self.index, self.clean, self.seen = [state], 0, state, None
        return state

    def zoom(self, factor: float) -> None:
        """This canvas zoomed by ``factor`` about the image centre (the object origin), as a global scaling of the
        shape (or a shape undo or redo across one) zooms it: strokes, mask and reference sketch at the old size
        would no longer lie on the shape. It starts over from there, its clean state zoomed too (an undo must not
        bring back the drawing at the old size), the current state on top when it is not that one (still to
        generate, unless it was the state a masked edit used, ``seen``)."""
        if factor == 1.0:
            return
        clean, seen, cur = self.clean, self.seen, self.current
        self.restart(clean.zoomed(factor))
        if cur is not clean:
            self.push(cur.zoomed(factor))
            if cur is seen:
                self.seen = self.current

    def refresh_reference(self, base: np.ndarray) -> bool:
        """Every state whose base is the engine's reference sketch gets ``base`` (the current shape's reference
        sketch at this view) in its place, its strokes and mask as they were, and the clean and seen markers
        follow: a draft kept while the shape changed, back at its view, lies over the shape as it is now, and
        undoing its strokes does not bring the old shape's lines back. Returns whether any state changed."""
        new = _readonly(base)
        if new.shape != (SIZE, SIZE):
            raise ValueError(f"a reference sketch must be ({SIZE}, {SIZE}), got {new.shape}")
        stale: dict[int, bool] = {}  # by base array (states share them)
        changed: dict[int, Sketch] = {}  # by state (all held in ``states``: no id is reused meanwhile)
        for s in self.states:
            if s.base_kind == "reference" and s.base is not None:
                if id(s.base) not in stale:
                    stale[id(s.base)] = not np.array_equal(s.base, new)
                if stale[id(s.base)]:
                    changed[id(s)] = replace(s, base=new)
        if not changed:
            return False
        self.clean = changed.get(id(self.clean), self.clean)
        self.seen = changed.get(id(self.seen), self.seen) if self.seen is not None else None
        self.states = [changed.get(id(s), s) for s in self.states]
        return True

    def mark_clean(self, state: Sketch | None = None, keep: bool = False) -> None:
        """``state`` (default: the current one) is what the shape was generated from; ``keep``: the state marked
        before stays clean too (``seen``)."""
        self.seen = self.clean if keep else None
        self.clean = self.current if state is None else state

    @property
    def dirty(self) -> bool:
        """The current state has strokes (ink or mask) that were neither generated from nor
        came from the engine."""
        cur = self.current
        if cur is self.clean or cur is self.seen:
            return False
        return bool(cur.ink or cur.mask or (cur.base is not None and cur.base_kind == "image"))


def view_key(azimuth: float, elevation: float) -> tuple[int, int]:
    """Canvas views are whole degrees: azimuth in [0, 360), elevation as is."""
    return int(round(azimuth)) % 360, int(round(elevation))


class Drafts:
    """Canvases with strokes not yet generated, kept per view when the user rotates away."""

    def __init__(self):
        self._by_view: dict[tuple[int, int], SketchHistory] = {}

    def keep(self, key: tuple[int, int], history: SketchHistory) -> None:
        self._by_view[key] = history

    def take(self, key: tuple[int, int]) -> SketchHistory | None:
        return self._by_view.pop(key, None)

    def keys(self) -> list[tuple[int, int]]:
        return sorted(self._by_view)

    def items(self) -> list[tuple[tuple[int, int], SketchHistory]]:
        return sorted(self._by_view.items(), key=lambda kv: kv[0])

    def clear(self) -> None:
        self._by_view.clear()

    def zoom(self, factor: float) -> None:
        """Every draft zoomed by ``factor`` about the image centre (``SketchHistory.zoom``), as a global scaling of
        the shape zooms it: strokes, mask and reference sketch kept at the old size would no longer lie on the
        shape when their view comes back."""
        for h in self._by_view.values():
            h.zoom(factor)

    def discard_clean(self) -> None:
        """Forget drafts that hold nothing new any more (e.g. they were generated from)."""
        for k in [k for k, h in self._by_view.items() if not h.dirty]:
            del self._by_view[k]

    def __len__(self) -> int:
        return len(self._by_view)

    def __contains__(self, key) -> bool:
        return key in self._by_view


# -- how large and how centred a drawing is ---------------------------------------------------

DRAWING_EXTENT = {"chair": (0.54, 0.104), "airplane": (0.43, 0.119), "animal": (0.50, 0.102)}
"""Per category, of the procedural dataset's sketches (60 shapes x 18 views each: the chairs' and animal
heads' training set, the airplanes' test set, made by the same generator; ``scripts/sketch_extent.py``,
2026-12-24): the 1st percentile of their extent (``drawing_extent``) and their largest centre offset.
A first drawing under 0.8 of that extent, or off centre by more than 1.5 times that offset, is
outside what the model learned from (``drawing_tip``)."""


def drawing_extent(img: np.ndarray) -> tuple[float, float]:
    """``(extent, offset)`` of a sketch's ink: the larger side of its bounding box and the larger
    distance of the box's centre from the image's centre along x or y, both fractions of the image's
    side; ``(0, 0)`` for a blank image."""
    a = np.asarray(img) > 0.5
    ys, xs = np.nonzero(a)
    if not len(xs):
        return 0.0, 0.0
    h, w = a.shape
    side = max((xs.max() - xs.min()) / w, (ys.max() - ys.min()) / h)
    off = max(abs((xs.max() + xs.min()) / 2 - w / 2) / w, abs((ys.max() + ys.min()) / 2 - h / 2) / h)
    return float(side), float(off)


def drawing_tip(img: np.ndarray, category: str) -> str:
    """A tip for a first drawing that is much smaller, or much further off centre, than the training
    sketches of ``category`` (``DRAWING_EXTENT``), or ''."""
    lo, max_off = DRAWING_EXTENT.get(category, min(DRAWING_EXTENT.values()))
    side, off = drawing_extent(img)
    if 0 < side < 0.8 * lo:
        return (f"The drawing spans {side:.0%} of the canvas, the drawings the model learned from at least "
                f"{lo:.0%}: draw the {category} about as large as the shadow (the mouse wheel scales the shape "
                "afterwards).")
    if off > 1.5 * max_off:
        return ("The drawing is far from the middle of the canvas; the model learned from centred drawings: "
                "draw it over the shadow.")
    return ""


# -- loading a sketch image -----------------------------------------------------------------

def read_image(path: str | Path) -> np.ndarray:
    """An image file as OpenCV decodes it unchanged (grey, BGR or BGRA; 8 or 16 bits a channel: the input
    ``model.images.alpha_ink`` and ``flatten`` take), turned upright by its EXIF orientation. Raises
    ``ValueError`` with a message for the user when the file cannot be read or is not an image."""
    path = Path(path)
    try:
        data = np.fromfile(str(path), np.uint8)
    except OSError as e:
        raise ValueError(f"Could not read {path.name}: {e.strerror or e}") from e
    try:
        img = decode(data)
    except TooLarge:  # OpenCV refuses it outright: a header claiming over CV_IO_MAX_IMAGE_PIXELS (2^30)
        raise ValueError(f"{path.name} is too large to load (over {MAX_PIXELS:,} pixels) or its header is "
                         "damaged.") from None
    if img is None:
        if data.size == 0:
            raise ValueError(f"{path.name} is empty (0 bytes): not an image this app can read.")
        fmt = _IMAGE_FORMATS.get(path.suffix.lower())
        if fmt is not None:  # "use PNG or JPG" would be no help for a .png: the file itself is bad
            raise ValueError(f"{path.name} is not an image this app can read: the file is damaged (cut short?) or "
                             f"not really a {fmt} image. Save it again from the program that made it.")
        raise ValueError(f"{path.name} is not an image this app can read (use PNG or JPG).")
    return upright(img, exif_orientation(data))


_IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF",
                  ".webp": "WebP"}
"""The file name endings of the image formats OpenCV reads, and their names (``read_image``'s messages)."""


def exif_orientation(data: np.ndarray) -> int:
    """The EXIF orientation tag (1-8) of an encoded image, 1 where it has none (or it cannot be read): a phone
    stores its photos as the sensor saw them and says in this tag how to turn them."""
    try:
        from PIL import Image

        with Image.open(io.BytesIO(data.tobytes())) as im:
            o = int(im.getexif().get(0x0112, 1))
    except Exception:  # no EXIF block, a format Pillow does not know, or no Pillow: taken as upright
        return 1
    return o if 1 <= o <= 8 else 1


def upright(img: np.ndarray, orientation: int) -> np.ndarray:
    """``img`` (rows, columns[, channels]) turned and flipped as EXIF ``orientation`` says, to show as a viewer
    shows it (``cv2.IMREAD_UNCHANGED``, which keeps the alpha channel, leaves the tag alone)."""
    turn = {2: lambda a: a[:, ::-1], 3: lambda a: a[::-1, ::-1], 4: lambda a: a[::-1],
            5: lambda a: a.swapaxes(0, 1), 6: lambda a: np.rot90(a, -1), 7: lambda a: a[::-1, ::-1].swapaxes(0, 1),
            8: lambda a: np.rot90(a, 1)}.get(orientation)
    return img if turn is None else np.ascontiguousarray(turn(img))


def load_sketch_image(path: str | Path, stats: dict | None = None) -> np.ndarray:
    """Read a sketch drawn elsewhere: PNG/JPG/BMP, any size, dark lines on light paper or light
    lines on dark (detected from the background, the median of the image), transparency
    composited (or taken as the ink when the colour is uniform). Returns (256, 256) float32 in
    {0, 1}, 1 = stroke: fitted into the square keeping its aspect, centred, binarized, and thick
    lines thinned to ~2 px (the width the model was trained on).

    ``stats``, when given, gets ``"coverage"``: the fraction of the square that is ink after
    binarizing, before thinning (a photo's is large, a line drawing's a few percent).

    Raises ``ValueError`` with a message for the user when the file is not a readable image or
    has no lines."""
    path = Path(path)
    img = read_image(path)
    ink = alpha_ink(img)  # uniform colour on transparency: alpha is the line
    gray = flatten(img, 255.0) if ink is None else None  # other transparency over white paper
    if gray is not None:
        g = gray / 255.0
        ink = 1.0 - g if np.median(g) >= 0.5 else g  # background is the majority
        lo, hi = np.percentile(ink, 1), np.percentile(ink, 99.9)
        if hi - lo <= 0.1:  # under 0.1 % ink (one short stroke): its darkest pixel is the line's
            hi = float(ink.max())
        ink = np.clip((ink - lo) / max(hi - lo, 1e-6), 0, 1) if hi - lo > 0.1 else np.zeros_like(ink)
    h, w = ink.shape
    s = SIZE / max(h, w)
    nh, nw = max(1, round(h * s)), max(1, round(w * s))
    if s < 1:  # a large image: lines thinner than the shrink would average away are widened to it first
        grow = math.ceil(1 / s)
        ink = cv2.dilate(ink.astype(np.float32), np.ones((grow, grow), np.uint8))
    small = cv2.resize(ink.astype(np.float32), (nw, nh), interpolation=cv2.INTER_AREA)
    out = np.zeros((SIZE, SIZE), np.float32)
    y0, x0 = (SIZE - nh) // 2, (SIZE - nw) // 2
    out[y0 : y0 + nh, x0 : x0 + nw] = small
    binary = (out >= 0.35).astype(np.uint8)
    if not binary.any():
        raise ValueError(f"{path.name} has no visible lines.")
    if stats is not None:
        stats["coverage"] = float(binary.mean())
    binary = _thin_if_thick(binary)
    return binary.astype(np.float32)


def _thin_if_thick(binary: np.ndarray) -> np.ndarray:
    """Thin lines thicker than ~3 px to a 1 px skeleton, dilated to ~2 px."""
    try:
        skel = cv2.ximgproc.thinning(binary * 255) > 0
    except AttributeError:  # OpenCV without contrib
        from skimage.morphology import skeletonize

        skel = skeletonize(binary > 0)
    length = max(int(skel.sum()), 1)
    if binary.sum() / length <= 3.0:
        return binary
    return cv2.dilate(skel.astype(np.uint8), np.ones((2, 2), np.uint8))
