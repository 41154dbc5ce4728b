"""How responsive the window stays while the engine works, for several torch thread counts.

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python scripts/gui_latency.py [--threads 1,2] [--repeats 3]

Opens the app's main window (asynchronous engine, bundled weights), traces a procedural shape's
sketch at the first view, and presses Generate ``--repeats`` times for each thread count (the
counts alternate, so slow minutes of the machine fall on all of them). While each step runs, a
5 ms timer on the GUI thread records when it fires; a late tick is what a user feels as a stuck
window. Printed per thread count: the step's wall time (Generate pressed until the shape is
shown), the engine's own time for it, and the event-loop latency during it (the gaps between
ticks beyond 5 ms: each step's 95th percentile and largest gap), medians over the steps; and the
CPU the idle window then uses (CPU seconds per second over 3 s). Each step after the first is a
refine from the same view, as when a user presses Generate again. One window per
``--auto-update`` value (pyvistaqt's timer re-render rate; 0 = off, the app's setting), so the
viewer's baseline and ours run in the same invocation.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TICK_MS = 5


def _wait(app, cond, timeout_s: float = 120.0) -> None:
    t = time.monotonic()
    while not cond():
        if time.monotonic() - t > timeout_s:
            raise TimeoutError("the engine did not answer in time")
        app.processEvents()
        time.sleep(0.002)


def measure(win, app, threads: int) -> dict:
    """One Generate with ``threads`` torch threads: wall time and the tick gaps while it ran."""
    import numpy as np
    import torch
    from PySide6 import QtCore

    # torch's thread count is per OS thread once that thread has run an op: set it where the engine runs
    win.engine.submit("call", lambda holder: torch.set_num_threads(threads), channel="call:threads")
    _wait(app, lambda: not win.engine.busy_on("call:threads"))
    ticks: list[float] = []
    timer = QtCore.QTimer()
    timer.setInterval(TICK_MS)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    loop = QtCore.QEventLoop()
    done = QtCore.QTimer()
    done.setInterval(1)
    done.timeout.connect(lambda: None if win.engine.busy_on("shape") else loop.quit())
    views0 = win.shape.n_views if win.has_shape else 0
    replies = []
    win.engine.replied.connect(replies.append)
    timer.start()
    t0 = time.perf_counter()
    if not win.generate():
        raise RuntimeError(win.last_message)
    done.start()
    loop.exec()
    wall = time.perf_counter() - t0
    timer.stop()
    done.stop()
    win.engine.replied.disconnect(replies.append)
    shape = [r for r in replies if r.channel == "shape"]
    job_s = shape[-1].seconds if shape else float("nan")
    timings = dict(getattr(shape[-1].value, "timings", {}) or {}) if shape else {}
    gaps = np.diff(np.asarray(ticks)) * 1000.0 - TICK_MS if len(ticks) > 1 else np.zeros(1)
    gaps = np.maximum(gaps, 0.0)
    if not (win.has_shape and win.shape.n_views > views0):
        raise RuntimeError(f"no new shape after Generate: {win.last_message}")
    return {"wall_s": wall, "job_s": job_s, "p95_ms": float(np.percentile(gaps, 95)), "max_ms": float(gaps.max()),
            "ticks": len(ticks), "timings": timings}


def idle_cpu(app, seconds: float = 3.0) -> float:
    """CPU seconds per second the whole process uses while the window sits idle with a shape."""
    from PySide6 import QtCore

    loop = QtCore.QEventLoop()
    QtCore.QTimer.singleShot(int(seconds * 1000), loop.quit)
    c0, t0 = time.process_time(), time.perf_counter()
    loop.exec()
    return (time.process_time() - c0) / (time.perf_counter() - t0)


def run_window(app, a, counts: list[int], auto_update: float) -> dict:
    """The measurements of one window, its viewer made with pyvistaqt ``auto_update``."""
    import app.viewer as viewer
    from app.main_window import MainWindow
    from app.screenshot import FIRST_VIEW, draw_polylines
    from app.sessions import SessionOptions, make_factory
    from model.cameras import View
    from model.sheets import shape_strokes

    viewer.AUTO_UPDATE = auto_update if auto_update > 0 else False
    win = MainWindow(a.category, session_factory=make_factory(SessionOptions(threads=None)), sync=False,
                     dialogs=False, settings=False)
    win.resize(1280, 760)
    win.show()
    _wait(app, lambda: win.ready or bool(win.engine_error))
    if not win.ready:
        raise RuntimeError(f"generation unavailable: {win.engine_error}")
    win.set_view(*FIRST_VIEW)
    draw_polylines(win.canvas, [[tuple(q) for q in poly]
                                for poly in shape_strokes(a.category, a.seed, View(*FIRST_VIEW))])
    measure(win, app, counts[0])  # warm-up: the first generate, untimed
    runs: dict[int, list[dict]] = {t: [] for t in counts}
    for r in range(a.repeats):
        for t in (counts if r % 2 == 0 else counts[::-1]):
            runs[t].append(measure(win, app, t))
    out = {"idle_cpu": idle_cpu(app)}
    for t, rs in runs.items():
        out[str(t)] = {k: statistics.median(x[k] for x in rs) for k in ("wall_s", "job_s", "p95_ms", "max_ms")}
        out[str(t)]["steps"] = rs
    win.engine.shutdown()
    win.close()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", default="1,2", help="torch thread counts to compare (default 1,2)")
    p.add_argument("--auto-update", default="5,0", help="pyvistaqt auto_update values to compare, one "
                   "window each (default 5,0: pyvistaqt's default, then the app's, off)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--category", default="chair")
    p.add_argument("--seed", type=int, default=7, help="the procedural shape whose sketch is traced")
    p.add_argument("--json", help="also write the figures here")
    a = p.parse_args(argv)
    counts = [int(t) for t in a.threads.split(",")]
    from PySide6 import QtWidgets

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["gui-latency"])
    out = {}
    for au in (float(v) for v in a.auto_update.split(",")):
        try:
            out[f"auto_update={au:g}"] = run_window(app, a, counts, au)
        except RuntimeError as e:
            print(e, file=sys.stderr)
            return 2
    print(f"{'viewer':>14} {'threads':>7} {'step s':>8} {'engine s':>9} {'p95 gap ms':>11} {'max gap ms':>11} "
          f"{'idle CPU':>9}  (medians of {a.repeats} steps)")
    for name, res in out.items():
        for t in counts:
            o = res[str(t)]
            print(f"{name:>14} {t:>7} {o['wall_s']:>8.3f} {o['job_s']:>9.3f} {o['p95_ms']:>11.1f} "
                  f"{o['max_ms']:>11.1f} {res['idle_cpu']:>9.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
