"""The start-up splash screen.

The window takes seconds to appear: importing torch, trimesh and VTK (pyvista imports matplotlib's
pyplot too) and building the 3D viewer come before it can be shown (``scripts/startup_time.py``
measures both). ``start`` shows a small window with the application's name at once, before any of
that is imported (this module imports only PySide6), so that a double-click is answered within a
fraction of a second; ``MainWindow`` closes it when it shows itself (``run``'s ``splash.finish()``).
"""

from __future__ import annotations

import logging
import time

from PySide6 import QtCore, QtGui, QtWidgets

log = logging.getLogger(__name__)

SIZE = (460, 180)
STARTED = time.perf_counter()
"""When this module was imported: the start-up's clock (``elapsed``)."""


def elapsed() -> float:
    """Seconds since the splash module was imported (for the start-up's log lines)."""
    return time.perf_counter() - STARTED


def application() -> QtWidgets.QApplication:
    """The running QApplication, or a new one named as ``run`` names it."""
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["ga-sketching"])
    app.setApplicationName("GA-Sketching")
    return app


def pixmap() -> QtGui.QPixmap:
    """The splash's picture: the name and what the app does (``Splash.step`` adds the line of progress)."""
    w, h = SIZE
    pm = QtGui.QPixmap(w, h)
    pm.fill(QtGui.QColor("#2b3a4a"))
    p = QtGui.QPainter(pm)
    try:
        p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
        p.setPen(QtGui.QColor("#ffffff"))
        f = p.font()
        f.setPointSize(22)
        f.setBold(True)
        p.setFont(f)
        p.drawText(QtCore.QRect(24, 24, w - 48, 44), QtCore.Qt.AlignmentFlag.AlignLeft, "GA-Sketching")
        f.setPointSize(11)
        f.setBold(False)
        p.setFont(f)
        p.setPen(QtGui.QColor("#c8d4e0"))
        p.drawText(QtCore.QRect(24, 72, w - 48, 44), QtCore.Qt.TextFlag.TextWordWrap,
                   "3D chairs, airplanes and animal heads from sketches drawn at as many views as you like")
    finally:
        p.end()
    return pm


class Splash(QtWidgets.QLabel):
    """The splash, with a progress line at its foot (``step``). A frameless window of its own rather than a
    QSplashScreen, whose ``show`` waits up to a second for the window system to say it is on screen (it
    waited the whole second under Xvfb and Qt's offscreen platform)."""

    def __init__(self):
        super().__init__(None, QtCore.Qt.WindowType.SplashScreen | QtCore.Qt.WindowType.FramelessWindowHint)
        self.setObjectName("splash")
        self.base = pixmap()
        self.setPixmap(self.base)
        self.setFixedSize(self.base.size())
        self.messages: list[str] = []
        self.shown_at: float | None = None  # ``elapsed()`` when it was first painted (``start``)
        screen = QtGui.QGuiApplication.primaryScreen()
        if screen is not None:
            r = self.frameGeometry()
            r.moveCenter(screen.availableGeometry().center())
            self.move(r.topLeft())

    def step(self, message: str) -> None:
        """Show ``message`` ("Loading the model code…") at the foot and let Qt paint it now."""
        self.messages.append(message)
        log.info("start-up %.2f s: %s", elapsed(), message)
        pm = QtGui.QPixmap(self.base)
        p = QtGui.QPainter(pm)
        try:
            p.setPen(QtGui.QColor("#ffffff"))
            p.drawText(QtCore.QRect(24, pm.height() - 40, pm.width() - 48, 24),
                       QtCore.Qt.AlignmentFlag.AlignLeft | QtCore.Qt.AlignmentFlag.AlignVCenter, message)
        finally:
            p.end()
        self.setPixmap(pm)
        self.repaint()
        QtWidgets.QApplication.processEvents()

    def finish(self) -> None:
        """Close: ``run`` calls this once the main window is shown."""
        self.close()


def start() -> Splash:
    """Show the splash now (making the QApplication if there is none) and return it."""
    application()
    s = Splash()
    s.show()
    s.step("Starting\u2026")
    s.shown_at = elapsed()
    return s
