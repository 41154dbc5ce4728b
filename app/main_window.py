"""The main window. It only wires parts together; the engine lives in ``model``.

Until the desktop app lands (sketch canvas, viewer, engine worker), the window opens and says
what is missing instead of pretending.
"""

from __future__ import annotations

import argparse

from PySide6 import QtCore, QtWidgets

from model.weights import bundled_status


class MainWindow(QtWidgets.QMainWindow):
    def __init__(self):
        super().__init__()
        self.setWindowTitle("GA-Sketching")
        self.resize(1200, 700)
        status = bundled_status()
        text = "<h2>GA-Sketching</h2>" + "<br>".join(
            f"{cat}: {msg}" for cat, msg in status.items()
        )
        label = QtWidgets.QLabel(text)
        label.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        label.setWordWrap(True)
        self.setCentralWidget(label)
        self.statusBar().showMessage("The sketch canvas and viewer are not built yet.")


def run(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="ga-sketching app")
    p.add_argument("--quit-after", type=float, default=0, help="close after N seconds (smoke tests)")
    args = p.parse_args(argv)
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    w = MainWindow()
    w.show()
    if args.quit_after:
        QtCore.QTimer.singleShot(int(args.quit_after * 1000), app.quit)
    return app.exec()
