"""Images as OpenCV decodes them (``cv2.IMREAD_UNCHANGED``: grey, BGR or BGRA; 8 or 16 bits a channel)
flattened to one grey level, shared by the session files (``recording.decode_png``), the engine CLI
(``engine_cli.read_sketch`` / ``read_mask``) and the app's File > Load sketch (``app.sketch``).

Transparency is composited over the background the image is read against: white for a drawing or a photo
(paper), black for the stored sketches and masks (white ink on black, ``recording.encode_png``). One
exception, ``alpha_ink``: a single colour on transparency (ink strokes on a transparent layer) is the
drawing's alpha channel itself, whatever that colour is.

OpenCV refuses an image whose header claims more than ``MAX_PIXELS`` by raising ``cv2.error`` (it does
not return None): ``decode`` turns that into ``TooLarge``, a ``ValueError``.
"""

from __future__ import annotations

import numpy as np

MAX_PIXELS = 1 << 30
"""OpenCV's limit on an image's pixels (``CV_IO_MAX_IMAGE_PIXELS``)."""


class TooLarge(ValueError):
    """An image whose header claims more pixels than OpenCV decodes (or that OpenCV otherwise refuses)."""


def decode(data: bytes | np.ndarray) -> np.ndarray | None:
    """An encoded image as OpenCV reads it unchanged, None when it is not one OpenCV can decode (empty
    data too); raises ``TooLarge`` when OpenCV refuses it outright."""
    import cv2

    buf = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else data
    if buf.size == 0:
        return None
    try:
        img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    except cv2.error:
        raise TooLarge(f"it is too large to load (over {MAX_PIXELS:,} pixels) or its header is damaged") from None
    return None if img is None or img.size == 0 else img


def levels(img: np.ndarray) -> np.ndarray:
    """``img`` as float32 in [0, 255]: 16-bit scaled down (65535 -> 255), float taken as [0, 1]."""
    a = np.asarray(img)
    if a.dtype == np.uint16:
        return a.astype(np.float32) / 257.0
    if a.dtype.kind == "f":
        return np.clip(a.astype(np.float32), 0.0, 1.0) * 255.0
    return a.astype(np.float32)


def alpha_ink(img: np.ndarray) -> np.ndarray | None:
    """(H, W) float32 alpha in [0, 1] when ``img`` (BGRA) is one colour on transparency, so that its alpha
    is the drawing; None otherwise (no alpha, an opaque image, or colours that vary where it is opaque)."""
    if not (img.ndim == 3 and img.shape[2] == 4):
        return None
    a = levels(img)
    alpha = a[..., 3] / 255.0
    opaque = alpha > 0.5
    if alpha.min() >= 0.98 or not opaque.any() or a[..., :3][opaque].std() >= 8:
        return None
    return alpha


def flatten(img: np.ndarray, background: float = 255.0) -> np.ndarray:
    """(H, W) float32 grey in [0, 255] of an image as OpenCV reads it (grey, BGR or BGRA, any depth):
    colour to grey, transparency composited over ``background`` (0 black .. 255 white)."""
    import cv2

    a = levels(img)
    if a.ndim == 2:
        return a
    if a.shape[2] == 1:
        return a[..., 0]
    if a.shape[2] == 4:
        alpha = a[..., 3:] / 255.0
        a = a[..., :3] * alpha + float(background) * (1.0 - alpha)
    return cv2.cvtColor(np.ascontiguousarray(a[..., :3]), cv2.COLOR_BGR2GRAY)


def grey8(img: np.ndarray, background: float = 255.0) -> np.ndarray:
    """``flatten`` rounded to (H, W) uint8 (an 8-bit grey image comes back as it is)."""
    if img.dtype == np.uint8 and img.ndim == 2:
        return img
    return np.round(np.clip(flatten(img, background), 0.0, 255.0)).astype(np.uint8)
