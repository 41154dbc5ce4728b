"""How fast a Python worker thread runs while the GUI thread waits with ``QTest.qWait`` and while it waits with
``tests/app_support.pump`` (``processEvents`` + ``time.sleep``): why the GUI tests that wait on the threaded engine
use ``pump``/``wait_until`` (PySide6's ``qWait`` keeps the GIL while it waits).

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
    from PySide6 import QtWidgets
    from PySide6.QtTest import QTest

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["qwait_gil"])  # noqa: F841
    waits = {"time.sleep (baseline)": time.sleep, "QTest.qWait": lambda s: QTest.qWait(int(s * 1000)),
             "app_support.pump": lambda s: pump(s * 1000)}
    runs = {k: [] for k in waits}
    for _ in range(a.repeats):
        for k, w in waits.items():
            runs[k].append(_speed(w, a.seconds))
    base = statistics.median(runs["time.sleep (baseline)"])
    for k, v in runs.items():
        m = statistics.median(v)
        print(f"{k:24s} worker {m:7.2f} M turns/s  ({m / base:6.1%} of the baseline)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
