"""Reference photos: an image (a photo of a chair, a designer's drawing) shown under the strokes of
one canvas view to trace over, free of Qt.

An ``Underlay`` belongs to the view it was loaded at (a photo shows its object from one viewpoint:
the user turns the canvas to match it, by eye or with the shadow). It is only shown: the engine never
sees it, so the sketch the model gets is the same with or without it (unlike File > Load sketch,
which makes an image the drawing). Its placement is in the canvas's normalized coordinates (``(0, 0)``
the top-left corner of the drawing area, ``(1, 1)`` the bottom-right one, as strokes): ``center`` is
where the image's middle lies and ``scale`` 1 makes the image's longer side span the drawing area.

The image is kept grey (``(H, W)`` uint8, at most ``MAX_SIDE`` pixels a side) and saved in session
files as a grey PNG beside the canvas's other images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from model.images import flatten
from model.recording import PHOTO_MAX_SIDE

from .sketch import read_image

MAX_SIDE = PHOTO_MAX_SIDE
"""The longest side an underlay is kept at (larger photos are downsized when loaded; the session
file's limit)."""
MIN_SCALE, MAX_SCALE = 0.1, 8.0
OPACITIES = (0.2, 0.4, 0.6, 0.8)
"""The opacities the View menu offers."""
DEFAULT_OPACITY = 0.4


@dataclass(frozen=True, eq=False)
class Underlay:
    image: np.ndarray
    """(H, W) uint8 grey image."""
    view: tuple[int, int]
    """The view key (azimuth, elevation) it belongs to."""
    name: str = ""
    """The file it was loaded from (its name only), for messages."""
    opacity: float = DEFAULT_OPACITY
    center: tuple[float, float] = (0.5, 0.5)
    scale: float = 1.0

    def __post_init__(self) -> None:
        a = self.image
        if not (isinstance(a, np.ndarray) and a.dtype == np.uint8 and a.ndim == 2 and min(a.shape) >= 1
                and max(a.shape) <= MAX_SIDE):
            raise ValueError(f"an underlay image must be (H, W) uint8 of at most {MAX_SIDE} px a side")
        if not 0.0 < self.opacity <= 1.0:
            raise ValueError(f"opacity {self.opacity} is not in (0, 1]")
        if not MIN_SCALE <= self.scale <= MAX_SCALE:
            raise ValueError(f"scale {self.scale} is not in [{MIN_SCALE}, {MAX_SCALE}]")
        if not all(0.0 <= c <= 1.0 for c in self.center):  # (NaN too) as ``moved`` keeps it: on the drawing area
            raise ValueError(f"centre {self.center} is not on the drawing area ([0, 1] x [0, 1])")

    def rect(self) -> tuple[float, float, float, float]:
        """``(left, top, width, height)`` in normalized canvas coordinates."""
        h, w = self.image.shape
        s = self.scale / max(h, w)
        return self.center[0] - w * s / 2, self.center[1] - h * s / 2, w * s, h * s

    def moved(self, dx: float, dy: float) -> Underlay:
        """Moved by ``(dx, dy)``, its middle kept on the drawing area (so it cannot be lost)."""
        cx = min(max(self.center[0] + dx, 0.0), 1.0)
        cy = min(max(self.center[1] + dy, 0.0), 1.0)
        return replace(self, center=(cx, cy))

    def scaled(self, factor: float) -> Underlay:
        """Scaled about its middle by ``factor`` (clamped to ``[MIN_SCALE, MAX_SCALE]``)."""
        return replace(self, scale=min(max(self.scale * factor, MIN_SCALE), MAX_SCALE))

    def fitted(self) -> Underlay:
        """Back to its place when loaded: centred, its longer side spanning the drawing area."""
        return replace(self, center=(0.5, 0.5), scale=1.0)

    def flipped(self) -> Underlay:
        """Mirrored left to right about its middle (a photo of the other side of a symmetric shape)."""
        return replace(self, image=np.ascontiguousarray(self.image[:, ::-1]))

    def with_opacity(self, opacity: float) -> Underlay:
        return replace(self, opacity=float(opacity))

    def placement(self) -> dict:
        """The JSON-able part (everything but the image)."""
        return {"view": [int(self.view[0]), int(self.view[1])], "name": self.name, "opacity": float(self.opacity),
                "center": [float(self.center[0]), float(self.center[1])], "scale": float(self.scale)}

    @classmethod
    def from_placement(cls, image: np.ndarray, d: dict) -> Underlay:
        """Inverse of ``placement``; raises ``ValueError`` for a corrupt entry."""
        def on_canvas(v) -> float:  # (a centre that could never show, NaN or far off: back on the drawing area,
            v = float(v)  # where a drag or Fit reference photo can reach it; the rest of the canvas is not lost)
            return min(max(v, 0.0), 1.0) if math.isfinite(v) else 0.5

        try:
            return cls(image=np.asarray(image, np.uint8), view=(int(d["view"][0]) % 360, int(d["view"][1])),
                       name=str(d.get("name", "")), opacity=float(d.get("opacity", DEFAULT_OPACITY)),
                       center=(on_canvas(d["center"][0]), on_canvas(d["center"][1])),
                       scale=float(d.get("scale", 1.0)))
        except (KeyError, IndexError, TypeError, ValueError) as e:
            raise ValueError(f"a reference photo of the canvas is corrupt ({e})") from e


def load_underlay_image(path: str | Path) -> np.ndarray:
    """Read a photo or drawing to trace over: PNG/JPG/BMP/TIFF/WebP, colour or grey, 8 or 16 bit,
    transparency composited on white. Returns (H, W) uint8 grey, downsized (keeping its aspect) so
    that its longer side is at most ``MAX_SIDE``.

    Raises ``ValueError`` with a message for the user when the file is not a readable image or
    shows nothing (a single colour)."""
    path = Path(path)
    img = flatten(read_image(path), 255.0)  # grey, transparency over white paper
    h, w = img.shape
    if max(h, w) > MAX_SIDE:
        s = MAX_SIDE / max(h, w)
        img = cv2.resize(img, (max(1, round(w * s)), max(1, round(h * s))), interpolation=cv2.INTER_AREA)
    grey = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if int(grey.max()) - int(grey.min()) < 8:
        raise ValueError(f"{path.name} shows nothing to trace (it is a single colour).")
    return grey
