"""A PNG screenshot of the window after a scripted session (for the README):

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m app.screenshot docs/app.png
    ... -m app.screenshot out.png --weights PATH      # a weights bundle
    ... -m app.screenshot out.png --demo              # before trained weights exist

The script draws a chair (a wireframe projected at the first view, drawn as pen strokes), presses
Generate, rotates the canvas to a second view (the reference sketch appears), adds a stroke and
generates again, then saves the window. ``--category airplane|animal --seed N`` instead traces
the sketch of generated shape N at the first view, generates, rotates, clears the reference and
traces the sketch at the second view, and generates again. With no option it uses the bundled weights;
``--demo`` uses ``model.session.fit_demo_model`` (tiny random networks with a decoder fitted to
one procedural chair in a few seconds: not trained weights, but a real surface).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

FIRST_VIEW = (30.0, 15.0)
SECOND_VIEW = (300.0, 15.0)


def _to_array(img: QtGui.QImage) -> np.ndarray:
    img = img.convertToFormat(QtGui.QImage.Format.Format_RGB888)
    h, w, bpl = img.height(), img.width(), img.bytesPerLine()
    return np.frombuffer(img.constBits(), np.uint8).reshape(h, bpl)[:, : 3 * w].reshape(h, w, 3).copy()


def save_window(window: QtWidgets.QWidget, path: str | Path) -> Path:
    """Save ``window`` as a PNG. Where the 3D viewer's area of the grab came out blank (some GL
    setups do not show up in ``QWidget.grab``), the viewer's own rendering is pasted in."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    QtWidgets.QApplication.processEvents()
    viewer = getattr(window, "viewer", None)
    if viewer is not None:
        viewer.plotter.render()
    pix = window.grab()
    img = pix.toImage()
    if viewer is not None:
        tl = viewer.mapTo(window, QtCore.QPoint(0, 0))
        dpr = pix.devicePixelRatio()
        region = _to_array(img)[int(tl.y() * dpr): int((tl.y() + viewer.height()) * dpr),
                                int(tl.x() * dpr): int((tl.x() + viewer.width()) * dpr)]
        if region.size == 0 or np.ptp(region.reshape(-1, 3), axis=0).max() < 8:
            shot = np.ascontiguousarray(viewer.screenshot()[..., :3])
            q = QtGui.QImage(shot.data, shot.shape[1], shot.shape[0], 3 * shot.shape[1],
                             QtGui.QImage.Format.Format_RGB888).copy()
            p = QtGui.QPainter(img)
            p.drawImage(QtCore.QRectF(tl.x() * dpr, tl.y() * dpr, viewer.width() * dpr, viewer.height() * dpr), q)
            p.end()
    if not img.save(str(path), "PNG"):
        raise OSError(f"could not write {path}")
    return path


LEG_SIDE = 0.025
"""Side of the wireframe chair's square legs (object units; about 6 px at 256)."""


def wireframe_chair(view, legs: str = "outlined") -> list[list[tuple[float, float]]]:
    """Polylines in normalized canvas coordinates of a simple chair seen from ``view``: the seat's
    outline, its front edge, the back's outline, a cross-bar, then the four legs. ``legs``:
    ``"outlined"`` draws each leg as its outline seen from ``view`` (the 2D hull of a square post
    of side ``LEG_SIDE``), as the training sketches show thin parts; ``"single"`` as one line
    each, which the bundled chair model reads as the edge of a solid block
    (``scripts/thin_parts_check.py``, README "Using the app")."""
    from model.cameras import project

    if legs not in ("outlined", "single"):
        raise ValueError(f"legs must be 'outlined' or 'single', got {legs!r}")
    s, h, b, f = 0.22, -0.02, 0.45, -0.42
    polys = [
        [(-s, h, -s), (s, h, -s), (s, h, s), (-s, h, s), (-s, h, -s)],
        [(-s, h - 0.05, s), (s, h - 0.05, s)],
        [(-s, h, -s), (-s, b, -s), (s, b, -s), (s, h, -s)],
        [(-s, 0.25, -s), (s, 0.25, -s)],
    ]
    feet = [(x, z) for x in (-s + 0.02, s - 0.02) for z in (-s + 0.02, s - 0.02)]
    out = []
    for poly in polys + ([[(x, h, z), (x, f, z)] for x, z in feet] if legs == "single" else []):
        pts = np.asarray(poly, np.float64)
        dense = [pts[0]]
        for a, c in zip(pts[:-1], pts[1:]):
            n = max(2, int(np.linalg.norm(c - a) / 0.02))
            dense += [a + (c - a) * t for t in np.linspace(0, 1, n)[1:]]
        r, c, _ = project(np.asarray(dense), view)
        out.append([((cc + 0.5) / 256.0, (rr + 0.5) / 256.0) for rr, cc in zip(r, c)])
    if legs == "outlined":
        import cv2

        w = LEG_SIDE / 2
        for x, z in feet:
            corners = np.array([(x + dx, y, z + dz) for dx in (-w, w) for dz in (-w, w) for y in (h, f)])
            r, c, _ = project(corners, view)
            hull = cv2.convexHull(np.column_stack([c, r]).astype(np.float32))[:, 0]
            hull = np.vstack([hull, hull[:1]])
            out.append([((cc + 0.5) / 256.0, (rr + 0.5) / 256.0) for cc, rr in hull])
    return out


def draw_polylines(canvas, polylines) -> None:
    """Draw polylines with real mouse events (what a user does)."""
    from PySide6.QtTest import QTest

    L, no = QtCore.Qt.MouseButton.LeftButton, QtCore.Qt.KeyboardModifier.NoModifier
    for poly in polylines:
        QTest.mousePress(canvas, L, no, canvas.to_widget(*poly[0]))
        for p in poly[1:]:
            QTest.mouseMove(canvas, canvas.to_widget(*p))
        QTest.mouseRelease(canvas, L, no, canvas.to_widget(*poly[-1]))


def scripted_session(window) -> None:
    """A chair after two views (window in synchronous mode)."""
    from model.cameras import View

    window.set_view(*FIRST_VIEW)
    draw_polylines(window.canvas, wireframe_chair(View(*FIRST_VIEW)))
    if not window.generate():
        raise RuntimeError(window.last_message)
    window.set_view(*SECOND_VIEW)
    # a refined front edge of the seat at the second view
    draw_polylines(window.canvas, wireframe_chair(View(*SECOND_VIEW))[1:2])
    if not window.generate():
        raise RuntimeError(window.last_message)
    window.set_view(*SECOND_VIEW)


def traced_session(window, category: str, seed: int, views: int = 2) -> None:
    """``views`` (1 or 2) views of generated shape ``seed``, each traced as pen strokes (window in
    synchronous mode)."""
    from model.cameras import View
    from model.sheets import shape_strokes

    for k, view in enumerate((FIRST_VIEW, SECOND_VIEW)[:views]):
        window.set_view(*view)
        if k:
            window.clear_canvas()
        draw_polylines(window.canvas, [[tuple(p) for p in poly] for poly in shape_strokes(category, seed, View(*view))])
        if not window.generate():
            raise RuntimeError(window.last_message)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.screenshot", description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, help="PNG file to write")
    p.add_argument("--weights", metavar="PATH", help="a weights bundle (default: the bundled weights)")
    p.add_argument("--demo", action="store_true", help="a demo model (random networks, decoder fitted to "
                   "one procedural chair) instead of trained weights")
    p.add_argument("--category", default="chair", help="shape category (chair: the wireframe chair)")
    p.add_argument("--seed", type=int, default=None,
                   help="trace generated shape SEED of the category (default for non-chair: 7)")
    p.add_argument("--views", type=int, choices=(1, 2), default=2, help="traced views (with --seed or a non-chair category)")
    p.add_argument("--size", default="1280x760", help="window size, WxH")
    p.add_argument("--resolution", type=int, default=128, help="mesh resolution")
    args = p.parse_args(argv)
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["ga-sketching-screenshot"])
    from .main_window import MainWindow
    from .sessions import SessionOptions, make_factory

    if args.demo:
        from model.nets import tiny_config
        from model.session import Session, fit_demo_model

        demo = fit_demo_model(tiny_config(grid=32), "chair", shape_seed=3, steps=150, batch=2048, lr=2e-2)
        print(demo.description, file=sys.stderr)

        def factory(category):
            return Session(category, model=demo.model, resolution=args.resolution)
    else:
        factory = make_factory(SessionOptions(weights=args.weights, resolution=args.resolution))
    w, h = (int(v) for v in args.size.lower().split("x"))
    win = MainWindow(args.category, session_factory=factory, sync=True, dialogs=False,
                     settings=False)  # the default tools, whatever the user's preferences
    win.resize(w, h)
    win.show()
    t = time.monotonic()
    while time.monotonic() - t < 0.5:
        app.processEvents()
    if not win.ready:
        print(f"generation unavailable: {win.engine_error}", file=sys.stderr)
        return 2
    if args.category == "chair" and args.seed is None:
        scripted_session(win)
    else:
        traced_session(win, args.category, 7 if args.seed is None else args.seed, args.views)
    out = save_window(win, args.out)
    print(f"wrote {out} ({win.shape.n_views} views, {win.shape.n_faces} faces)")
    win.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
