"""How fast a Python worker thread runs while the GUI thread waits with ``QTest.qWait`` and while it waits with
``tests/app_support.pump`` (``processEvents`` + ``time.sleep``): why the GUI tests that wait on the threaded engine
use ``pump``/``wait_until`` (PySide6's ``qWait`` keeps the GIL while it waits). Also the waits the app itself makes
while the engine may work: a modal dialog's ``exec`` (QDialog, QMessageBox, the static QFileDialog and QMessageBox
calls), a ``QEventLoop``, and ``Engine.wait_for``'s ``processEvents`` loop; each is closed by a timer.

    QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/qwait_gil.py [--seconds 1] [--repeats 3]

Each repeat times a counting loop in a worker thread during each kind of wait, back to back (the machine's swings
fall on all three); printed are the medians, in million loop turns per second, and their ratio to a wait in
``time.sleep`` alone (the baseline: the worker has the GIL to itself).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path


def _speed(wait, seconds: float) -> float:
    box, stop = [], threading.Event()

    def worker():
        n = 0
        while not stop.is_set():
            n += 1
        box.append(n)

    t = threading.Thread(target=worker)
    t.start()
    t0 = time.monotonic()
    wait(seconds)
    dt = time.monotonic() - t0
    stop.set()
    t.join()
    return box[0] / dt / 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from app_support import pump
    from PySide6 import QtCore, QtWidgets
    from PySide6.QtTest import QTest

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["qwait_gil"])  # noqa: F841

    def closed_after(s, close):  # close the modal widget (or loop) after s seconds
        QtCore.QTimer.singleShot(int(s * 1000), close)

    def modal(make):
        def wait(s):
            w = make()
            closed_after(s, (lambda: w.done(0)) if hasattr(w, "done") else w.quit)
            w.exec()
        return wait

    def static(call):
        def wait(s):
            closed_after(s, lambda: QtWidgets.QApplication.activeModalWidget().done(0))
            call()
        return wait

    def events(s):  # Engine.wait_for's loop
        t = time.monotonic() + s
        flags = QtCore.QEventLoop.ProcessEventsFlag.ExcludeUserInputEvents
        while time.monotonic() < t:
            QtCore.QCoreApplication.processEvents(flags, 50)
            time.sleep(0.005)

    no_native = QtWidgets.QFileDialog.Option.DontUseNativeDialog
    waits = {"time.sleep (baseline)": time.sleep, "QTest.qWait": lambda s: QTest.qWait(int(s * 1000)),
             "app_support.pump": lambda s: pump(s * 1000),
             "QDialog.exec": modal(QtWidgets.QDialog),
             "QMessageBox.exec": modal(lambda: QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Question, "t", "q?")),
             "QFileDialog.getOpenFileName": static(lambda: QtWidgets.QFileDialog.getOpenFileName(
                 None, "t", "", "", options=no_native)),
             "QMessageBox.question": static(lambda: QtWidgets.QMessageBox.question(None, "t", "q?")),
             "QEventLoop.exec": modal(QtCore.QEventLoop),
             "Engine.wait_for loop": events}
    runs = {k: [] for k in waits}
    for _ in range(a.repeats):
        for k, w in waits.items():
            runs[k].append(_speed(w, a.seconds))
    base = statistics.median(runs["time.sleep (baseline)"])
    for k, v in runs.items():
        m = statistics.median(v)
        print(f"{k:28s} worker {m:7.2f} M turns/s  ({m / base:6.1%} of the baseline)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
