"""The sketch canvas widget: shows a ``Sketch`` (see ``app.sketch``) and turns mouse input into
strokes, view drags and wheel steps. It holds no session state: the main window gives it the
sketch, the shadow backdrop and the spatial-cue points, and listens to its signals.

The drawing area is the largest centred square of the widget; every coordinate the canvas emits
is normalized to it ([0, 1]^2, y down), so the drawing model does not depend on the widget's size
or on the device-pixel ratio (layers are rendered at device resolution for crisp HiDPI output).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import cv2
import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from .sketch import (
    BAR_PX,
    PEN_MIN_PX,
    SIZE,
    Selection,
    Sketch,
    Stroke,
    Tool,
    point_in_polygon,
    reaches_image,
    smooth_points,
)
from .underlay import Underlay

INK = QtGui.QColor(25, 25, 30)
MASK_COLOR = QtGui.QColor(255, 120, 0)
MASK_OPACITY = 0.35
SHADOW_OPACITY = 0.45
CUE_OPACITY = 0.8
BACKGROUND = QtGui.QColor(226, 228, 232)
ZOOM_MAX = 4.0
"""The canvas's largest zoom (the image then spans 4x the frame: ~2400 px layers on a 600 px canvas)."""
SNAP_DEGREES = 15.0
"""Shift with the Line or Bar tool: the stroke's angle snaps to multiples of this."""
SELECTION_SCALE_STEP = 1.1
"""The Select tool: the wheel over the selection (or , and .) scales it by this per notch."""
UNDERLAY_SCALE_STEP = 1.05
"""A wheel notch scales the reference photo by this (while adjusting it)."""
ZOOM_STEP = 1.25
"""Zoom factor per wheel notch or Ctrl++ / Ctrl+-."""
BASE_SMOOTH_MAX = 1024
"""The reference sketch's (or a loaded image's) pixels are smoothed at up to this many pixels a side (``_base_image``);
a larger layer (the canvas zoomed in) enlarges that."""
CUE_SUPERSAMPLE_MAX = 1200
"""The spatial-cue layer is drawn supersampled 2x up to this many device pixels a side (its dots a few pixels
across); a larger one (the canvas zoomed in) at its own size, anti-aliased."""


def _polygon_area(pts) -> float:
    """Area of a polygon of normalized points (shoelace)."""
    xy = np.asarray(pts, np.float64)
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _shown_px(tool: Tool, width: float, n: int) -> float:
    """How wide a stroke of ``tool`` and ``width`` (a fraction of the image's side) is drawn on a layer of ``n``
    pixels: as wide as the engine's image has it (``Stroke.raster_width``), so that the canvas shows what the model
    gets at every zoom (a pen stroke drawn at 400 % was 2 px wide for the model and a hairline at 100 %)."""
    return Stroke(tool, ((0.0, 0.0),), width).raster_width() / SIZE * n


def _base_image(base: np.ndarray, n: int) -> QtGui.QImage:
    """(256, 256) float ink -> (n, n) ARGB32 QImage: ink colour with alpha = ink, upsampled
    smoothly (blurred by about a third of a source pixel and re-sharpened around half
    coverage) so that binary reference lines do not show 256-pixel stair steps."""
    b = np.asarray(base, np.float32)
    m = min(n, BASE_SMOOTH_MAX)  # smoothed at up to this size, then only enlarged (the blur grows with the size:
    if m != b.shape[0]:  # at 400 % on a HiDPI screen, 1-6 s a Ctrl + wheel notch; the same look within an edge pixel)
        b = cv2.resize(b, (m, m), interpolation=cv2.INTER_LINEAR)
        b = cv2.GaussianBlur(b, (0, 0), 0.35 * m / base.shape[0])
        b = np.clip((b - 0.5) * 2.5 + 0.5, 0.0, 1.0)
    a = np.clip(b * 255.0, 0, 255).astype(np.uint8)
    if n != m:
        a = cv2.resize(a, (n, n), interpolation=cv2.INTER_LINEAR)
    h, w = a.shape
    bgra = np.empty((h, w, 4), np.uint8)
    bgra[..., 0], bgra[..., 1], bgra[..., 2] = INK.blue(), INK.green(), INK.red()
    bgra[..., 3] = a
    img = QtGui.QImage(bgra.data, w, h, 4 * w, QtGui.QImage.Format.Format_ARGB32)
    return img.copy()  # own the pixels


class SketchCanvas(QtWidgets.QWidget):
    strokeFinished = QtCore.Signal(object)
    """A finished ``Stroke``."""
    viewDragged = QtCore.Signal(float, float)
    """Right-drag: (dx, dy) in logical pixels since the last event."""
    wheelSteps = QtCore.Signal(float)
    """Mouse wheel: steps (+1 per notch away from the user)."""
    lockedDragAttempt = QtCore.Signal()
    strokeDropped = QtCore.Signal(str)
    """A stroke was not kept: why, for the user (a Ctrl + mask outline too small to hold a region)."""
    selectionMade = QtCore.Signal(object)
    """Select tool: a closed lasso (tuple of normalized points) was drawn."""
    selectionEdited = QtCore.Signal(str, object)
    """Select tool: ``("move", offset)``: the selection was dragged (normalized offset);
    ``("scale", factor)``: the wheel turned over it."""
    underlayChanged = QtCore.Signal(object)
    """Adjusting the reference photo (``adjust_underlay``): the moved or scaled ``Underlay``, after a
    drag or a wheel step."""

    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self.setObjectName("canvas")
        self.setMinimumSize(256, 256)
        self.setMouseTracking(True)
        self.setFocusPolicy(QtCore.Qt.FocusPolicy.StrongFocus)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding, QtWidgets.QSizePolicy.Policy.Expanding)
        self.setToolTip("Left-drag: draw with the current tool. Right-drag: rotate the view.\n"
                        "Mouse wheel: scale the shape. Ctrl + wheel: zoom the canvas.\n"
                        "Space + drag (touchpad, pen) or middle-drag: pan the zoomed canvas.\n"
                        "Shift + mask brush: remove from the mask; Ctrl + mask: a lasso fills a region.\n"
                        "Shift + line or bar: angles in 15\u00b0 steps. Select tool: lasso, then drag.")
        self.tool = Tool.PEN
        self.pen_px = 3.0
        self.smoothing = 0.0
        """Pen strokes are smoothed by this many pixels at 256 at 100 % (``smooth_points``; 0: as drawn); by this
        many screen pixels' worth when zoomed (``smoothing_px``)."""
        self.brush_px = 24.0
        self.view_locked = False
        self._sketch = Sketch()
        self._shadow: QtGui.QImage | None = None
        self.show_shadow = True
        self._cue: tuple[np.ndarray, np.ndarray, list[QtGui.QColor]] | None = None
        self.show_cue = True
        self.hint = ""
        self.banner = ""
        self.view_label = ""
        self.preview_zoom = 1.0
        self._toast = ""
        self._toast_timer = QtCore.QTimer(self, singleShot=True, interval=3500)
        self._toast_timer.timeout.connect(self._clear_toast)
        self._ink_cache: QtGui.QImage | None = None
        self._mask_cache: QtGui.QImage | None = None
        self._cache_key: tuple[Sketch, int] | None = None  # the sketch (held) and the size the layers show
        self._cue_img: QtGui.QImage | None = None
        self._cue_key = None
        self._current: list[tuple[float, float]] | None = None
        self._stroke_started = 0.0
        self.last_stroke_seconds = 0.0
        """How long the last finished stroke took, press to release (the study's interaction log)."""
        self._current_tool: Tool | None = None
        self._drag_last: QtCore.QPointF | None = None
        self._pan_last: QtCore.QPointF | None = None
        self._pan_button = QtCore.Qt.MouseButton.MiddleButton  # the button of the pan in progress (left: Space held)
        self._space_held = False
        """Space is held (the pointer over the canvas): a left drag (mouse, touchpad or pen) pans the zoomed
        canvas instead of drawing (``eventFilter``)."""
        self._space_filtering = False
        self._hovered = False
        self._cursor_before: tuple[bool, QtGui.QCursor] | None = None  # the cursor that the open hand replaced
        self._mouse: QtCore.QPointF | None = None
        self._last_event: tuple[QtCore.QPointF, object] | None = None  # the left drag's last (position, modifiers)
        self.zoom = 1.0
        self._center = (0.5, 0.5)  # the normalized point at the frame's centre
        self.selection: Selection | None = None
        """The selected part of the drawing (``Tool.SELECT``; ``Sketch.select``), or None."""
        self._sel_from: tuple[float, float] | None = None  # where a drag of the selection began
        self._sel_offset = (0.0, 0.0)
        self._sel_wheel = 0.0
        self._ants = 0
        self._ants_timer = QtCore.QTimer(self, interval=200)
        self._ants_timer.timeout.connect(self._march)
        self.underlay: Underlay | None = None
        """The reference photo under the strokes (``app.underlay``; only shown), or None."""
        self.show_underlay = True
        self.adjust_underlay = False
        """While on, left-drag moves the reference photo and the wheel scales it (nothing is drawn)."""
        self._ul_from: tuple[float, float] | None = None
        self._ul_start: Underlay | None = None
        self._ul_image: tuple[np.ndarray, QtGui.QImage] | None = None
        self._stylus_eraser = False  # the next press comes from a stylus's eraser end (``tabletEvent``)

    def sizeHint(self) -> QtCore.QSize:
        return QtCore.QSize(560, 560)

    # -- state from the window ------------------------------------------------------------------

    @property
    def sketch(self) -> Sketch:
        return self._sketch

    def set_sketch(self, sketch: Sketch) -> None:
        """Show ``sketch``; a selection made on another sketch is dropped (``set_selection``)."""
        if sketch is not self._sketch:
            self._sketch = sketch  # (its layers follow at the next paint: ``_layers``)
            self.set_selection(None)
            self.update()

    def set_selection(self, selection: Selection | None) -> None:
        """Show ``selection`` (a part of the sketch shown now) with marching ants, or none."""
        self.selection = selection
        self._sel_from, self._sel_offset = None, (0.0, 0.0)
        if self.selection is None:
            self._sel_wheel = 0.0  # the wheel's turn over the selection not yet a whole notch (``wheelEvent``)
            self._ants_timer.stop()
        elif not self._ants_timer.isActive():
            self._ants_timer.start()
        self.update()

    def _march(self) -> None:
        self._ants = (self._ants + 1) % 8
        self.update()

    def over_selection(self, pos: QtCore.QPointF) -> bool:
        return self.selection is not None and point_in_polygon(self.selection.lasso, self.to_sketch(pos))

    def set_underlay(self, underlay: Underlay | None) -> None:
        """Show ``underlay`` under the strokes (None: no reference photo)."""
        self.underlay = underlay
        self._ul_from = self._ul_start = None
        self.update()

    def set_adjust_underlay(self, on: bool) -> None:
        if not on and self._ul_from is not None:
            self._end_left_drag()  # turned off mid-drag: the photo stays (and is kept) where it is shown
        self.adjust_underlay = bool(on)
        self._ul_from = self._ul_start = None
        self.set_tool_cursor(QtCore.Qt.CursorShape.SizeAllCursor if on else None)
        self.update()

    def _underlay_qimage(self) -> QtGui.QImage:
        img = self.underlay.image
        if self._ul_image is None or self._ul_image[0] is not img:  # (the array held: no id reuse)
            a = np.ascontiguousarray(img)
            q = QtGui.QImage(a.data, a.shape[1], a.shape[0], a.strides[0], QtGui.QImage.Format.Format_Grayscale8)
            self._ul_image = (img, q.copy())
        return self._ul_image[1]

    def underlay_rect(self) -> QtCore.QRectF | None:
        """Where the reference photo is drawn, in logical widget coordinates (None: none)."""
        if self.underlay is None:
            return None
        a = self.area()
        x, y, w, h = self.underlay.rect()
        return QtCore.QRectF(a.left() + x * a.width(), a.top() + y * a.height(), w * a.width(), h * a.height())

    def set_shadow(self, image: QtGui.QImage | None) -> None:
        self._shadow = image
        self.update()

    def set_cue(self, rows: np.ndarray | None, cols: np.ndarray | None = None, depth=None, colors=None) -> None:
        """Spatial cue: points at image ``rows``/``cols`` (pixels at 256), drawn far to near."""
        if rows is None or len(rows) == 0:
            self._cue = None
        else:
            order = np.argsort(-np.asarray(depth)) if depth is not None else np.arange(len(rows))
            rgb = np.clip(np.asarray(colors)[order] * 255 * CUE_OPACITY, 0, 255).astype(int)
            a = int(255 * CUE_OPACITY)
            bgra = [(b, g, r, a) for r, g, b in rgb.tolist()]  # premultiplied
            self._cue = ((np.asarray(cols)[order] + 0.5) / 256.0, (np.asarray(rows)[order] + 0.5) / 256.0, bgra)
        self.update()

    @property
    def has_cue(self) -> bool:
        return self._cue is not None

    def show_toast(self, text: str) -> None:
        self._toast = text
        self._toast_timer.start()
        self.update()

    def _clear_toast(self) -> None:
        self._toast = ""
        self.update()

    # -- geometry -------------------------------------------------------------------------------

    def frame(self) -> QtCore.QRectF:
        """The square the canvas shows, in logical widget coordinates (the whole image at zoom 1)."""
        m = 8.0
        side = max(16.0, min(self.width(), self.height()) - 2 * m)
        return QtCore.QRectF((self.width() - side) / 2, (self.height() - side) / 2, side, side)

    def area(self) -> QtCore.QRectF:
        """The whole image's square in logical widget coordinates: the frame at zoom 1, larger
        (and partly outside the frame) when zoomed in."""
        f = self.frame()
        side = f.width() * self.zoom
        c = f.center()
        return QtCore.QRectF(c.x() - self._center[0] * side, c.y() - self._center[1] * side, side, side)

    def _clamp_center(self, cx: float, cy: float) -> tuple[float, float]:
        h = 0.5 / self.zoom  # the frame stays inside the image
        return min(max(cx, h), 1.0 - h), min(max(cy, h), 1.0 - h)

    def set_zoom(self, zoom: float, anchor: QtCore.QPointF | None = None) -> None:
        """Zoom the canvas to ``zoom`` (1 to ``ZOOM_MAX``; 1 shows the whole image), keeping the
        image point under ``anchor`` (a widget position; default the frame's centre) where it is."""
        zoom = float(min(max(zoom, 1.0), ZOOM_MAX))
        if zoom == self.zoom:
            return
        f = self.frame()
        anchor = QtCore.QPointF(anchor) if anchor is not None else f.center()
        x, y = self.to_normalized(anchor)
        self.zoom = zoom
        side = f.width() * zoom
        self._center = self._clamp_center(x - (anchor.x() - f.center().x()) / side,
                                           y - (anchor.y() - f.center().y()) / side)
        self._cache_key = None
        self.update()

    def pan_by(self, dx: float, dy: float) -> None:
        """Move the zoomed image by (dx, dy) logical pixels."""
        side = self.area().width()
        self._center = self._clamp_center(self._center[0] - dx / side, self._center[1] - dy / side)
        self.update()

    def to_normalized(self, pos: QtCore.QPointF) -> tuple[float, float]:
        a = self.area()
        return ((pos.x() - a.left()) / a.width(), (pos.y() - a.top()) / a.height())

    def to_sketch(self, pos: QtCore.QPointF) -> tuple[float, float]:
        """The sketch's normalized point shown at widget position ``pos``: ``to_normalized`` through the
        wheel's scaling preview too (``preview_zoom``, about the image centre), so that a stroke, lasso or
        selection drag made while the preview shows lands under the pointer, as it is shown (the
        scaling's reply zooms those strokes like the shape)."""
        x, y = self.to_normalized(pos)
        z = self.preview_zoom
        return (x, y) if z == 1.0 else (0.5 + (x - 0.5) / z, 0.5 + (y - 0.5) / z)

    def smoothing_px(self) -> float:
        """The pen's smoothing in pixels at 256 now: ``smoothing`` at 100 %, less as the canvas is zoomed in (and as
        the wheel's preview shows the drawing larger). The hand's jitter is a few screen pixels whatever the zoom:
        smoothed by image pixels, a detail drawn at 400 % had its corners rounded four times as much as at 100 %."""
        return self.smoothing / (self.zoom * self.preview_zoom)

    def _reaches_view(self, stroke: Stroke) -> bool:
        """Whether any of ``stroke`` lies on the part of the image the frame shows: beside the square (in the grey
        margin of a canvas wider than tall) a zoomed-in canvas's image goes on, hidden, and a stroke drawn there
        showed nothing while the model got it."""
        if not reaches_image(stroke):
            return False
        f = self.frame()
        (x0, y0), (x1, y1) = self.to_sketch(f.topLeft()), self.to_sketch(f.bottomRight())
        sx, sy = x1 - x0, y1 - y0
        if sx <= 0 or sy <= 0:
            return True
        shown = replace(stroke, points=tuple(((x - x0) / sx, (y - y0) / sy) for x, y in stroke.points),
                        width=stroke.width / sx)  # the stroke in the frame's coordinates
        return reaches_image(shown)

    def brush_ring_px(self) -> float:
        """The diameter of the eraser's and mask brush's ring under the mouse, in logical pixels: as wide as the brush
        paints (and the model gets it: at least a pixel at 256; a 4 px brush at 400 % painted twice its ring)."""
        side = self.area().width() * self.preview_zoom
        return _shown_px(Tool.ERASER, self.brush_px / side, side)

    def to_widget(self, x: float, y: float) -> QtCore.QPoint:
        """Normalized canvas coordinates -> integer widget position (for tests and scripts)."""
        a = self.area()
        return QtCore.QPoint(round(a.left() + x * a.width()), round(a.top() + y * a.height()))

    # -- mouse ----------------------------------------------------------------------------------

    def tabletEvent(self, e: QtGui.QTabletEvent) -> None:
        """A pen tablet: the stylus's eraser end erases whatever the tool (a stroke of
        ``Tool.ERASER``). The event is left to Qt, which sends it on as mouse events (the strokes)."""
        if e.type() == QtCore.QEvent.Type.TabletPress:
            self._stylus_eraser = e.pointerType() == QtGui.QPointingDevice.PointerType.Eraser
        e.ignore()

    @staticmethod
    def _is_eraser_end(e: QtGui.QMouseEvent) -> bool:
        dev = e.pointingDevice()
        return dev is not None and dev.pointerType() == QtGui.QPointingDevice.PointerType.Eraser

    def _active_tool(self, modifiers) -> Tool:
        if self.tool is Tool.MASK:
            shift = bool(modifiers & QtCore.Qt.KeyboardModifier.ShiftModifier)
            if modifiers & QtCore.Qt.KeyboardModifier.ControlModifier:
                return Tool.UNMASK_AREA if shift else Tool.MASK_AREA
            return Tool.UNMASK if shift else Tool.MASK
        return self.tool

    def _left_dragging(self) -> bool:
        return self._current is not None or self._sel_from is not None or self._ul_from is not None

    def _end_drags(self) -> None:
        """Finish the drags in progress as if their buttons came up where the mouse was last seen: the
        release goes elsewhere when a dialog opens or the window is left mid-drag. A stroke (or lasso,
        move) is kept as drawn so far, and hovering afterwards neither draws nor turns the view."""
        self._end_left_drag()
        self._drag_last = None
        self._end_pan()

    # -- Space + drag: the hand that pans the zoomed canvas ------------------------------------------

    @property
    def space_panning(self) -> bool:
        """A left drag with Space held is panning the canvas (nothing is drawn)."""
        return self._pan_last is not None and self._pan_button == QtCore.Qt.MouseButton.LeftButton

    def _end_pan(self) -> None:
        was_space = self.space_panning
        self._pan_last = None
        if was_space:
            if self._space_held:
                self.setCursor(QtCore.Qt.CursorShape.OpenHandCursor)
            else:
                self._restore_cursor()
            self._watch_space(self._hovered)

    def set_tool_cursor(self, shape: QtCore.Qt.CursorShape | None) -> None:
        """The cursor of the tool in use (None: the default). While Space is held it is the one the hand gives back
        (a tool picked meanwhile took the hand away, and Space's release brought back the old tool's cursor)."""
        if self._space_held or self.space_panning:
            self._cursor_before = (shape is not None, QtGui.QCursor(shape) if shape is not None else QtGui.QCursor())
        elif shape is None:
            self.unsetCursor()
        else:
            self.setCursor(shape)

    def _restore_cursor(self) -> None:
        if self._cursor_before is not None:
            had, cursor = self._cursor_before
            self._cursor_before = None
            if had:
                self.setCursor(cursor)
            else:
                self.unsetCursor()

    def _watch_space(self, on: bool) -> None:
        """Hear Space application-wide while the pointer is over the canvas (whichever widget has the keyboard
        focus: a slider just moved, say), and while Space is held or its pan goes on (its release may come
        anywhere). Only then: an application's event filter sees every event."""
        app = QtWidgets.QApplication.instance()
        if on and not self._space_filtering:
            app.installEventFilter(self)
            self._space_filtering = True
        elif not on and self._space_filtering and not self._space_held and not self.space_panning:
            app.removeEventFilter(self)
            self._space_filtering = False

    def _space_for_canvas(self) -> bool:
        """Whether a Space press now is the canvas's hand (not a key typed into a field or pressing a button)."""
        if not self.isVisible() or not self.isEnabled() or not self.window().isActiveWindow():
            return False
        if QtWidgets.QApplication.activePopupWidget() is not None or (
                QtWidgets.QApplication.activeModalWidget() not in (None, self.window())):
            return False
        f = QtWidgets.QApplication.focusWidget()
        if f is None or f is self:
            return True
        if f.window() is not self.window():
            return False
        text = (QtWidgets.QLineEdit, QtWidgets.QTextEdit, QtWidgets.QPlainTextEdit, QtWidgets.QAbstractSpinBox,
                QtWidgets.QAbstractButton)
        return not isinstance(f, text) and not (isinstance(f, QtWidgets.QComboBox) and f.isEditable())

    def set_space_held(self, held: bool) -> None:
        """Space went down (``held``) or up: while it is held the cursor is an open hand and a left drag pans."""
        held = bool(held)
        if held == self._space_held:
            return
        self._space_held = held
        if held:
            self._watch_space(True)
            if self._cursor_before is None:
                self._cursor_before = (self.testAttribute(QtCore.Qt.WidgetAttribute.WA_SetCursor), self.cursor())
            if not self.space_panning:
                self.setCursor(QtCore.Qt.CursorShape.OpenHandCursor)
        else:
            if not self.space_panning:  # (a pan goes on to the button's release)
                self._restore_cursor()
            self._watch_space(self._hovered)
        self.update()

    def eventFilter(self, obj, e) -> bool:
        t = e.type()
        if t in (QtCore.QEvent.Type.KeyPress, QtCore.QEvent.Type.KeyRelease) and e.key() == QtCore.Qt.Key.Key_Space:
            if e.isAutoRepeat():
                return self._space_held  # (the held key's repeats: nothing else gets them either)
            if t == QtCore.QEvent.Type.KeyPress:
                if self._space_held or not self._space_for_canvas():
                    return self._space_held
                self.set_space_held(True)
                return True
            if self._space_held:
                self.set_space_held(False)
                return True
        elif t == QtCore.QEvent.Type.WindowDeactivate and obj is self.window():
            self.set_space_held(False)  # its release goes to another window
        return False

    def keyPressEvent(self, e: QtGui.QKeyEvent) -> None:
        if e.key() == QtCore.Qt.Key.Key_Space:  # (the canvas has the focus and the filter was not listening)
            if not e.isAutoRepeat():
                self.set_space_held(True)
            e.accept()
            return
        super().keyPressEvent(e)

    def keyReleaseEvent(self, e: QtGui.QKeyEvent) -> None:
        if e.key() == QtCore.Qt.Key.Key_Space:
            if not e.isAutoRepeat():
                self.set_space_held(False)
            e.accept()
            return
        super().keyReleaseEvent(e)

    def event(self, e: QtCore.QEvent) -> bool:
        if (e.type() == QtCore.QEvent.Type.NativeGesture
                and e.gestureType() == QtCore.Qt.NativeGestureType.ZoomNativeGesture):
            # a touchpad's pinch (macOS, Linux): zooms the canvas about the fingers, as Ctrl + wheel does (Windows
            # sends a pinch as Ctrl + wheel already); before, it did nothing
            self.set_zoom(self.zoom * (1.0 + e.value()), e.position())
            e.accept()
            return True
        return super().event(e)

    def enterEvent(self, e) -> None:
        self._hovered = True
        self._watch_space(True)
        super().enterEvent(e)

    def _end_left_drag(self) -> None:
        if self._left_dragging() and self._last_event is not None:
            pos, mods = self._last_event
            self.mouseReleaseEvent(QtGui.QMouseEvent(QtCore.QEvent.Type.MouseButtonRelease, pos,
                                                     QtCore.QPointF(self.mapToGlobal(pos)),
                                                     QtCore.Qt.MouseButton.LeftButton,
                                                     QtCore.Qt.MouseButton.NoButton, mods))

    def focusOutEvent(self, e: QtGui.QFocusEvent) -> None:
        self._end_drags()
        super().focusOutEvent(e)

    def mousePressEvent(self, e: QtGui.QMouseEvent) -> None:
        if e.button() == QtCore.Qt.MouseButton.LeftButton:
            self._end_left_drag()  # (when the last release never came)
            self._last_event = (QtCore.QPointF(e.position()), e.modifiers())
            if self._toast:  # drawing again: the message (still in the status bar) stops covering the drawing
                self._toast_timer.stop()
                self._clear_toast()
        eraser_end, self._stylus_eraser = self._stylus_eraser or self._is_eraser_end(e), False
        if e.button() == QtCore.Qt.MouseButton.LeftButton and self._space_held and self._pan_last is None:
            # Space + drag: the hand pans (a touchpad's, a one-button mouse's or a pen's middle-drag); nothing drawn
            self._pan_last, self._pan_button = QtCore.QPointF(e.position()), QtCore.Qt.MouseButton.LeftButton
            self.setCursor(QtCore.Qt.CursorShape.ClosedHandCursor)
            if self.zoom == 1.0:  # the whole canvas shows: there is nowhere to pan to
                self.show_toast("Space + drag pans a zoomed-in canvas: zoom in first (Ctrl + wheel, Ctrl++).")
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and eraser_end:
            self._stroke_started = time.monotonic()
            self.set_selection(None)
            self._current_tool = Tool.ERASER
            self._current = [self.to_sketch(e.position())]
            self.update()
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self.adjust_underlay:
            if self.underlay is not None:
                self._ul_from, self._ul_start = self.to_normalized(e.position()), self.underlay
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self.tool is Tool.SELECT:
            p = self.to_sketch(e.position())
            if self.over_selection(e.position()):
                self._sel_from, self._sel_offset = p, (0.0, 0.0)
            else:
                self.set_selection(None)
                self._current_tool, self._current = Tool.SELECT, [p]
            self.update()
        elif e.button() == QtCore.Qt.MouseButton.LeftButton:
            self._stroke_started = time.monotonic()
            self._current_tool = self._active_tool(e.modifiers())
            p = self.to_sketch(e.position())
            self._current = [p, p] if self._current_tool.straight else [p]
            self.update()
        elif e.button() == QtCore.Qt.MouseButton.RightButton:
            if self.view_locked:
                self.lockedDragAttempt.emit()
            else:
                self._drag_last = e.position()
        elif e.button() == QtCore.Qt.MouseButton.MiddleButton and not self.space_panning:
            self._pan_last, self._pan_button = QtCore.QPointF(e.position()), QtCore.Qt.MouseButton.MiddleButton
        e.accept()

    def _straight_end(self, start: tuple[float, float], pos: QtCore.QPointF, modifiers) -> tuple[float, float]:
        """The end of a straight stroke from ``start`` at the mouse's ``pos``; with Shift its angle
        snaps to a multiple of ``SNAP_DEGREES`` (the length kept)."""
        x, y = self.to_sketch(pos)
        if not modifiers & QtCore.Qt.KeyboardModifier.ShiftModifier:
            return x, y
        dx, dy = x - start[0], y - start[1]
        r = math.hypot(dx, dy)
        if r == 0:
            return x, y
        step = math.radians(SNAP_DEGREES)
        ang = round(math.atan2(dy, dx) / step) * step
        return start[0] + r * math.cos(ang), start[1] + r * math.sin(ang)

    def mouseMoveEvent(self, e: QtGui.QMouseEvent) -> None:
        buttons = e.buttons()
        if self._left_dragging() and not buttons & QtCore.Qt.MouseButton.LeftButton:
            self._end_left_drag()  # the release went elsewhere
        if self._left_dragging():
            self._last_event = (QtCore.QPointF(e.position()), e.modifiers())
        if not buttons & QtCore.Qt.MouseButton.RightButton:
            self._drag_last = None
        if self._pan_last is not None and not buttons & self._pan_button:
            self._end_pan()  # the release went elsewhere
        self._mouse = e.position()
        if (self.tool is Tool.SELECT and self._current is None and self._sel_from is None and not self.adjust_underlay
                and not self._space_held and self._pan_last is None):
            over = self.over_selection(e.position())
            self.setCursor(QtCore.Qt.CursorShape.SizeAllCursor if over else QtCore.Qt.CursorShape.CrossCursor)
        if self._ul_from is not None:
            p = self.to_normalized(e.position())
            self.underlay = self._ul_start.moved(p[0] - self._ul_from[0], p[1] - self._ul_from[1])
        elif self._sel_from is not None:
            p = self.to_sketch(e.position())
            self._sel_offset = (p[0] - self._sel_from[0], p[1] - self._sel_from[1])
        elif self._current is not None:
            p = self.to_sketch(e.position())
            if self._current_tool.straight:
                self._current[-1] = self._straight_end(self._current[0], e.position(), e.modifiers())
            else:
                q = self._current[-1]
                side = self.area().width() * self.preview_zoom
                if math.hypot(p[0] - q[0], p[1] - q[1]) * side >= 0.75:
                    self._current.append(p)
        elif self._drag_last is not None:
            d = e.position() - self._drag_last
            self._drag_last = e.position()
            if d.x() or d.y():
                self.viewDragged.emit(d.x(), d.y())
        elif self._pan_last is not None:
            d = e.position() - self._pan_last
            self._pan_last = e.position()
            self.pan_by(d.x(), d.y())
        self.update()
        e.accept()

    def mouseReleaseEvent(self, e: QtGui.QMouseEvent) -> None:
        if self._pan_last is not None and e.button() == self._pan_button:
            self._end_pan()
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self._ul_from is not None:
            p = self.to_normalized(e.position())
            moved = self._ul_start.moved(p[0] - self._ul_from[0], p[1] - self._ul_from[1])
            start, self._ul_from, self._ul_start = self._ul_start, None, None
            self.underlay = moved
            self.update()
            if moved.center != start.center:
                self.underlayChanged.emit(moved)
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self._sel_from is not None:
            p = self.to_sketch(e.position())
            off = (p[0] - self._sel_from[0], p[1] - self._sel_from[1])
            self._sel_from, self._sel_offset = None, (0.0, 0.0)
            self.update()
            if round(off[0] * SIZE) or round(off[1] * SIZE):
                self.selectionEdited.emit("move", off)
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self._current_tool is Tool.SELECT:
            pts = self._current + [self.to_sketch(e.position())]
            self._current, self._current_tool = None, None
            self.update()
            # (another tool picked mid-lasso: the lasso is dropped, as a selection is when a tool is picked)
            # (a lasso wholly beside the zoomed square, where nothing shows, takes nothing: what it would take is hidden)
            if (self.tool is Tool.SELECT and len(pts) >= 3 and _polygon_area(pts) * SIZE * SIZE >= 16.0
                    and self._reaches_view(Stroke(Tool.MASK_AREA, tuple(pts), 1.0 / SIZE))):
                self.selectionMade.emit(tuple(pts))
        elif e.button() == QtCore.Qt.MouseButton.LeftButton and self._current is not None:
            pts, tool = self._current, self._current_tool
            self._current, self._current_tool = None, None
            if tool.straight:
                pts[-1] = self._straight_end(pts[0], e.position(), e.modifiers())
                if pts[0] == pts[1]:
                    pts = pts[:1]
            elif self.to_sketch(e.position()) != pts[-1]:
                pts.append(self.to_sketch(e.position()))
            if tool is Tool.PEN and self.smoothing > 0:
                pts = list(smooth_points(pts, self.smoothing_px()))
            if tool.area:
                if len(pts) < 3 or _polygon_area(pts) * SIZE * SIZE < 16.0:
                    self.update()
                    what = "removes the mask inside" if tool is Tool.UNMASK_AREA else "fills the mask inside"
                    self.strokeDropped.emit(f"That outline was too small to hold a region: with Ctrl held, the mask "
                                            f"brush {what} the outline you drag around a part.")
                    return
                width = 1.0 / SIZE  # unused: the region inside the outline is the stroke
            elif tool is Tool.BAR:
                width = BAR_PX / SIZE / self.preview_zoom  # a band of the engine's size, whatever the widget's
            else:
                width = ((self.pen_px if tool in (Tool.PEN, Tool.LINE) else self.brush_px)
                         / (self.area().width() * self.preview_zoom))  # as wide as shown
            stroke = Stroke(tool, tuple(pts), width)
            self.last_stroke_seconds = time.monotonic() - self._stroke_started
            self.update()
            if not self._reaches_view(stroke):  # wholly in the grey margin beside the square: it would show nothing
                self.strokeDropped.emit("Nothing was drawn: that stroke lay outside the canvas (the white square).")
                return
            self.strokeFinished.emit(stroke)
        elif e.button() == QtCore.Qt.MouseButton.RightButton:
            self._drag_last = None
        e.accept()

    def wheelEvent(self, e: QtGui.QWheelEvent) -> None:
        steps = e.angleDelta().y() / 120.0
        if steps and e.modifiers() & QtCore.Qt.KeyboardModifier.ControlModifier:
            self.set_zoom(self.zoom * ZOOM_STEP ** steps, e.position())
        elif steps and self.adjust_underlay:
            if self.underlay is not None and self._ul_from is None:
                scaled = self.underlay.scaled(UNDERLAY_SCALE_STEP ** steps)
                if scaled.scale != self.underlay.scale:
                    self.underlay = scaled
                    self.update()
                    self.underlayChanged.emit(scaled)
        elif steps and self.tool is Tool.SELECT and self.over_selection(e.position()) and self._sel_from is None:
            # whole notches only: a touchpad or a free-spinning wheel sends a notch in many small events, and
            # each edit resamples the part's pixels (its lines thicken a little every time) and is an undo step
            self._sel_wheel += steps
            notches = int(self._sel_wheel)
            if notches:
                self._sel_wheel -= notches
                self.selectionEdited.emit("scale", SELECTION_SCALE_STEP ** notches)
        elif steps:
            self.wheelSteps.emit(steps)
        e.accept()

    def leaveEvent(self, e) -> None:
        self._mouse = None
        self._hovered = False
        self._watch_space(False)
        self.update()

    @property
    def drawing(self) -> bool:
        return self._current is not None

    @property
    def dragging(self) -> bool:
        """A left drag is in progress: a stroke or lasso drawn, the selection or the reference photo moved."""
        return self._left_dragging()

    def zoom_stroke(self, factor: float) -> None:
        """The stroke (or lasso) being drawn zoomed by ``factor`` about the image centre, as the canvas's strokes
        are when a scaling's reply zooms them with the shape mid-stroke: the points drawn before the reply stay
        under the shape, joined to those drawn after it."""
        if self._current is not None and factor != 1.0:
            self._current = [(0.5 + (x - 0.5) * factor, 0.5 + (y - 0.5) * factor) for x, y in self._current]
            self.update()

    # -- painting -------------------------------------------------------------------------------

    def _layers(self) -> tuple[QtGui.QImage, QtGui.QImage]:
        a = self.area()
        dpr = self.devicePixelRatioF()
        n = max(1, int(round(a.width() * dpr)))
        sk = self._sketch
        if self._cache_key is None or self._cache_key[0] is not sk or self._cache_key[1] != n:
            # a stroke added (the common edit) is painted onto the layer it adds to, an unchanged layer is kept:
            # rendering every stroke anew took 70 ms a stroke with 100 strokes drawn, 290 ms at 400 % (now 2 and 30 ms)
            old = self._cache_key[0] if self._cache_key is not None and self._cache_key[1] == n else None
            self._ink_cache = self._grown(self._ink_cache, old.ink if old else None, old.base if old else None,
                                          sk.ink, sk.base, n, INK)
            self._mask_cache = self._grown(self._mask_cache, old.mask if old else None, None, sk.mask, None, n,
                                           MASK_COLOR)
            self._cache_key = (sk, n)
        return self._ink_cache, self._mask_cache

    @classmethod
    def _grown(cls, layer, old_strokes, old_base, strokes, base, n: int, color) -> QtGui.QImage:
        """The layer of ``strokes`` over ``base``: ``layer`` (that of ``old_strokes`` over ``old_base``; None: none)
        itself when they are the same, a copy with the strokes added painted on when ``strokes`` starts with
        ``old_strokes`` over the same base, else rendered anew (the same pixels every way: the same paints in order)."""
        if (layer is None or old_strokes is None or base is not old_base or len(strokes) < len(old_strokes)
                or any(a is not b for a, b in zip(strokes, old_strokes))):
            return cls._render_strokes(strokes, base, n, color)
        if len(strokes) == len(old_strokes):
            return layer
        out = layer.copy()
        p = QtGui.QPainter(out)
        p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
        p.setRenderHint(QtGui.QPainter.RenderHint.SmoothPixmapTransform)
        for s in strokes[len(old_strokes):]:
            cls._paint_stroke(p, s.tool, s.points, _shown_px(s.tool, s.width, n), n, color)
        p.end()
        return out

    def _cue_layer(self, n: int, side: float) -> QtGui.QImage:
        """The spatial-cue dots, far to near, rendered once per (points, size) into a layer
        (with OpenCV: ~20x faster than 2000 QPainter ellipses, so the GUI thread stays free)."""
        key = (self._cue, n)  # (the points themselves, held: a new set of them may get a freed one's id)
        if self._cue_key is None or self._cue_key[0] is not self._cue or self._cue_key[1] != n:
            xs, ys, bgra = self._cue
            # small dots are drawn at twice the size and averaged down (round dots); a large layer (the canvas
            # zoomed in: dots of several pixels) is drawn at its size, anti-aliased: at 2x a 400 % zoom's layer
            # took ~200 MB and most of a second per Ctrl + wheel notch
            ss = 2 if n <= CUE_SUPERSAMPLE_MAX else 1
            big = ss * n
            img = np.zeros((big, big, 4), np.uint8)
            shift = 4
            r = int(round(max(1.2, side / 256.0 * 0.9) * big / side * (1 << shift)))
            cx = np.round(xs * big * (1 << shift)).astype(np.int64)
            cy = np.round(ys * big * (1 << shift)).astype(np.int64)
            line = cv2.LINE_8 if ss > 1 else cv2.LINE_AA  # (over transparency AA blends premultiplied colours)
            for x, y, c in zip(cx.tolist(), cy.tolist(), bgra):
                cv2.circle(img, (x, y), r, c, -1, line, shift)
            if ss > 1:
                img = np.ascontiguousarray(cv2.resize(img, (n, n), interpolation=cv2.INTER_AREA))
            q = QtGui.QImage(img.data, n, n, 4 * n, QtGui.QImage.Format.Format_ARGB32_Premultiplied)
            self._cue_img, self._cue_key = q.copy(), key
        return self._cue_img

    @staticmethod
    def _new_layer(n: int) -> QtGui.QImage:
        img = QtGui.QImage(n, n, QtGui.QImage.Format.Format_ARGB32_Premultiplied)
        img.fill(QtCore.Qt.GlobalColor.transparent)
        return img

    @classmethod
    def _render_strokes(cls, strokes, base, n: int, color: QtGui.QColor) -> QtGui.QImage:
        img = cls._new_layer(n)
        p = QtGui.QPainter(img)
        p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
        p.setRenderHint(QtGui.QPainter.RenderHint.SmoothPixmapTransform)
        if base is not None:
            p.drawImage(QtCore.QRectF(0, 0, n, n), _base_image(base, n))
        for s in strokes:
            cls._paint_stroke(p, s.tool, s.points, _shown_px(s.tool, s.width, n), n, color)
        p.end()
        return img

    @staticmethod
    def _paint_stroke(p: QtGui.QPainter, tool: Tool, points, width_px: float, n: int, color) -> None:
        pts = [QtCore.QPointF(x * n, y * n) for x, y in points]
        if tool.area:
            p.setCompositionMode(QtGui.QPainter.CompositionMode.CompositionMode_SourceOver if tool.adds
                                 else QtGui.QPainter.CompositionMode.CompositionMode_Clear)
            p.setPen(QtCore.Qt.PenStyle.NoPen)
            p.setBrush(color)
            p.drawPolygon(QtGui.QPolygonF(pts))
            p.setBrush(QtCore.Qt.BrushStyle.NoBrush)
            p.setCompositionMode(QtGui.QPainter.CompositionMode.CompositionMode_SourceOver)
            return
        if tool is Tool.BAR:
            # the band's outline, in lines as wide as the engine's (what the model will see)
            line = max(1.0, PEN_MIN_PX * n / SIZE)
            p.setPen(QtGui.QPen(color, line, QtCore.Qt.PenStyle.SolidLine, QtCore.Qt.PenCapStyle.RoundCap,
                                QtCore.Qt.PenJoinStyle.RoundJoin))
            p.setBrush(QtCore.Qt.BrushStyle.NoBrush)
            if all(q == pts[0] for q in pts[1:]):  # a click: the ring the raster has (a stroker makes nothing)
                r = max(width_px, 1.0) / 2
                p.drawEllipse(pts[0], r, r)
                return
            path = QtGui.QPainterPath(pts[0])
            for q in pts[1:]:
                path.lineTo(q)
            stroker = QtGui.QPainterPathStroker()
            stroker.setWidth(max(width_px, 1.0))
            stroker.setCapStyle(QtCore.Qt.PenCapStyle.RoundCap)
            p.drawPath(stroker.createStroke(path).simplified())
            return
        pen = QtGui.QPen(color, max(width_px, 0.5), QtCore.Qt.PenStyle.SolidLine,
                         QtCore.Qt.PenCapStyle.RoundCap, QtCore.Qt.PenJoinStyle.RoundJoin)
        p.setCompositionMode(QtGui.QPainter.CompositionMode.CompositionMode_SourceOver if tool.adds
                             else QtGui.QPainter.CompositionMode.CompositionMode_Clear)
        p.setPen(pen)
        if len(pts) == 1:
            p.drawPoint(pts[0])
        else:
            p.drawPolyline(pts)
        p.setCompositionMode(QtGui.QPainter.CompositionMode.CompositionMode_SourceOver)

    def paintEvent(self, _e) -> None:
        p = QtGui.QPainter(self)
        p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
        p.setRenderHint(QtGui.QPainter.RenderHint.SmoothPixmapTransform)
        p.fillRect(self.rect(), BACKGROUND)
        a, frame = self.area(), self.frame()
        p.fillRect(frame, QtCore.Qt.GlobalColor.white)
        p.save()
        p.setClipRect(frame)
        if self.show_shadow and self._shadow is not None:
            p.setOpacity(SHADOW_OPACITY)
            p.drawImage(a, self._shadow)
            p.setOpacity(1.0)
        if self.show_underlay and self.underlay is not None:
            p.setOpacity(self.underlay.opacity)
            p.drawImage(self.underlay_rect(), self._underlay_qimage())
            p.setOpacity(1.0)
        if self.preview_zoom != 1.0:
            c = a.center()
            p.translate(c)
            p.scale(self.preview_zoom, self.preview_zoom)
            p.translate(-c)
        ink, mask = self._layers()
        n = ink.width()
        cur, tool = self._current, self._current_tool
        ink_at = mask_at = a  # where the layers are drawn
        if cur is not None and tool in (Tool.ERASER, Tool.MASK, Tool.UNMASK):
            # the brush stroke painted onto (a copy of) its layer, as it will be kept: a mask stroke drawn over the
            # translucent mask with its own opacity showed the overlap darker until the release
            # Only the part the frame shows is copied: zoomed in, the layer is 4x the frame a side (16x its pixels),
            # and copying all of it at every mouse move made a brush stroke at 400 % lag
            r = self._shown_part(p, a, frame, n)
            target = (ink if tool is Tool.ERASER else mask).copy(r)
            q = QtGui.QPainter(target)
            q.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
            q.translate(-r.x(), -r.y())
            self._paint_stroke(q, tool, cur, _shown_px(tool, self.brush_px / (a.width() * self.preview_zoom), n), n,
                               MASK_COLOR if tool is Tool.MASK else INK)
            q.end()
            at = QtCore.QRectF(a.left() + r.x() * a.width() / n, a.top() + r.y() * a.height() / n,
                               r.width() * a.width() / n, r.height() * a.height() / n)
            if tool is Tool.ERASER:
                ink, ink_at = target, at
            else:
                mask, mask_at = target, at
        if self.selection is not None and self._sel_offset != (0.0, 0.0):
            # dragging the selection: what the lasso holds follows the mouse (pixels of the layer;
            # the sketch itself changes on release)
            lasso = self._lasso_path(self.selection.lasso, a)
            rest = QtGui.QPainterPath()
            rest.addRect(a)
            p.save()
            p.setClipPath(rest.subtracted(lasso), QtCore.Qt.ClipOperation.IntersectClip)
            p.drawImage(a, ink)
            p.restore()
            p.save()
            p.translate(self._sel_offset[0] * a.width(), self._sel_offset[1] * a.height())
            p.setClipPath(lasso, QtCore.Qt.ClipOperation.IntersectClip)
            p.drawImage(a, ink)
            p.restore()
        else:
            p.drawImage(ink_at, ink)
        p.setOpacity(MASK_OPACITY)
        p.drawImage(mask_at, mask)
        p.setOpacity(1.0)
        if cur is not None and tool is Tool.BAR:
            p.save()
            p.translate(a.topLeft())
            self._paint_stroke(p, tool, cur, _shown_px(tool, BAR_PX / SIZE / self.preview_zoom, a.width()), a.width(),
                               INK)
            p.restore()
        if cur is not None and tool in (Tool.PEN, Tool.LINE):
            shown_px = _shown_px(tool, self.pen_px / (a.width() * self.preview_zoom), a.width())  # as it will be kept
            p.setPen(QtGui.QPen(INK, shown_px, QtCore.Qt.PenStyle.SolidLine,
                                QtCore.Qt.PenCapStyle.RoundCap, QtCore.Qt.PenJoinStyle.RoundJoin))
            shown = smooth_points(cur, self.smoothing_px()) if tool is Tool.PEN and self.smoothing > 0 else cur
            self._draw_line(p, [QtCore.QPointF(a.left() + x * a.width(), a.top() + y * a.height()) for x, y in shown])
        if self.show_cue and self._cue is not None:
            p.drawImage(a, self._cue_layer(n, a.width()))
        if cur is not None and (tool is Tool.SELECT or tool.area):
            self._paint_lasso(p, self._lasso_path(cur, a, close=False))
        elif self.selection is not None:
            path = self._lasso_path(self.selection.lasso, a).translated(self._sel_offset[0] * a.width(),
                                                                         self._sel_offset[1] * a.height())
            path = p.transform().map(path)  # (through the wheel's preview) in widget coordinates
            inner = frame.adjusted(1.5, 1.5, -1.5, -1.5)
            if not inner.contains(path.boundingRect()):
                # the selection goes on past the frame (Ctrl+A zoomed in: the whole image, its edges off-screen, and
                # no ants showed at all): the ants run along the part of it the frame shows, its edges inside
                clip = QtGui.QPainterPath()
                clip.addRect(inner)
                path = path.intersected(clip)
            p.save()
            p.resetTransform()
            self._paint_lasso(p, path)
            p.restore()
        p.restore()
        if self.adjust_underlay and self.underlay is not None:
            # (outside the wheel's preview, as the photo is: while a scaling's reply was awaited the outline was
            # drawn scaled, off the photo)
            p.save()
            p.setClipRect(frame)
            p.setPen(QtGui.QPen(QtGui.QColor(40, 110, 200), 1.5, QtCore.Qt.PenStyle.DashLine))
            p.setBrush(QtCore.Qt.BrushStyle.NoBrush)
            p.drawRect(self.underlay_rect())
            p.restore()
        p.setPen(QtGui.QPen(QtGui.QColor(150, 150, 160), 1))
        p.setBrush(QtCore.Qt.BrushStyle.NoBrush)
        p.drawRect(frame)
        self._paint_texts(p, frame)
        if (self._mouse is not None and self.tool in (Tool.ERASER, Tool.MASK) and frame.contains(self._mouse)
                and not self.adjust_underlay and not self._space_held and not self.space_panning):
            p.setPen(QtGui.QPen(QtGui.QColor(90, 90, 90), 1, QtCore.Qt.PenStyle.DashLine))
            r = self.brush_ring_px() / 2
            p.drawEllipse(self._mouse, r, r)
        p.end()

    @staticmethod
    def _shown_part(p: QtGui.QPainter, a: QtCore.QRectF, frame: QtCore.QRectF, n: int) -> QtCore.QRect:
        """The pixels of a layer of ``n`` a side drawn over ``a`` (through ``p``'s transform: the wheel's preview)
        that the frame shows, a pixel more each way."""
        inv, ok = p.transform().inverted()
        vis = (inv.mapRect(frame) if ok else QtCore.QRectF(frame)).intersected(a)
        if vis.isEmpty():
            return QtCore.QRect(0, 0, n, n)
        k = n / a.width()
        x0 = max(0, math.floor((vis.left() - a.left()) * k) - 1)
        y0 = max(0, math.floor((vis.top() - a.top()) * k) - 1)
        x1 = min(n, math.ceil((vis.right() - a.left()) * k) + 1)
        y1 = min(n, math.ceil((vis.bottom() - a.top()) * k) + 1)
        return QtCore.QRect(x0, y0, max(1, x1 - x0), max(1, y1 - y0))

    @staticmethod
    def _draw_line(p: QtGui.QPainter, pts: list[QtCore.QPointF]) -> None:
        """A polyline, or a dot where all its points are one (a press not moved yet: Qt draws no zero-length line)."""
        if all(q == pts[0] for q in pts[1:]):
            p.drawPoint(pts[0])
        else:
            p.drawPolyline(pts)

    @staticmethod
    def _lasso_path(points, a: QtCore.QRectF, close: bool = True) -> QtGui.QPainterPath:
        pts = [QtCore.QPointF(a.left() + x * a.width(), a.top() + y * a.height()) for x, y in points]
        path = QtGui.QPainterPath(pts[0])
        for q in pts[1:]:
            path.lineTo(q)
        if close:
            path.closeSubpath()
        return path

    def _paint_lasso(self, p: QtGui.QPainter, path: QtGui.QPainterPath) -> None:
        """A lasso as marching ants: white under black dashes that move."""
        p.setBrush(QtCore.Qt.BrushStyle.NoBrush)
        p.setPen(QtGui.QPen(QtCore.Qt.GlobalColor.white, 1.5))
        p.drawPath(path)
        pen = QtGui.QPen(QtGui.QColor(20, 20, 20), 1.5, QtCore.Qt.PenStyle.CustomDashLine)
        pen.setDashPattern([4, 4])
        pen.setDashOffset(self._ants)
        p.setPen(pen)
        p.drawPath(path)

    def _paint_texts(self, p: QtGui.QPainter, a: QtCore.QRectF) -> None:
        f = p.font()
        f.setPointSizeF(max(8.0, f.pointSizeF()))
        p.setFont(f)
        label = self.view_label + (f"  \u00b7  zoom {self.zoom * 100:.0f} %" if self.zoom != 1.0 else "")
        if label:
            p.setPen(QtGui.QColor(80, 80, 90))
            p.drawText(a.adjusted(8, 6, -8, -6), QtCore.Qt.AlignmentFlag.AlignLeft | QtCore.Qt.AlignmentFlag.AlignTop,
                       label)
        for text, where, bg in ((self.banner, "top", QtGui.QColor(255, 235, 200, 235)),
                                (self.hint, "bottom", QtGui.QColor(40, 60, 110, 215)),
                                (self._toast, "middle", QtGui.QColor(30, 30, 30, 220))):
            if not text:
                continue
            box = a.adjusted(16, 0, -16, 0)
            fm = QtGui.QFontMetricsF(p.font())
            br = fm.boundingRect(box.adjusted(12, 0, -12, 0), int(QtCore.Qt.TextFlag.TextWordWrap), text)
            h = br.height() + 16
            top = {"top": a.top() + 28, "bottom": a.bottom() - h - 14, "middle": a.center().y() - h / 2}[where]
            r = QtCore.QRectF(box.left(), top, box.width(), h)
            p.setPen(QtCore.Qt.PenStyle.NoPen)
            p.setBrush(bg)
            p.drawRoundedRect(r, 8, 8)
            p.setPen(QtGui.QColor(60, 40, 0) if where == "top" else QtCore.Qt.GlobalColor.white)
            p.drawText(r.adjusted(12, 8, -12, -8),
                       int(QtCore.Qt.AlignmentFlag.AlignCenter | QtCore.Qt.TextFlag.TextWordWrap), text)
            p.setBrush(QtCore.Qt.BrushStyle.NoBrush)

    @property
    def toast(self) -> str:
        return self._toast
