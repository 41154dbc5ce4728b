"""How long the app takes to start, with and without its splash screen.

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python scripts/startup_time.py [--repeats 5] [--json OUT]

Starts ``ga-sketching app --no-autosave --quit-after 2 -v`` (bundled weights, default category) as a user would,
``--repeats`` times with the splash and as many without (``--no-splash``: the baseline, alternating so that slow
minutes of the machine fall on both), with a settings file of its own (an untimed first start shows the quick guide and marks it as seen,
as a user's first start does), and reads its log lines as they arrive. Printed per form, medians over the runs, seconds since the process was
started: when the first window appeared (the splash; without it the main window), when the main window
appeared, and when the engine had loaded its weights ("engine ready"). The splash's time is the main window's
minus the gap the app logs between the two (``start-up: window shown N s after the splash``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GAP = re.compile(r"start-up: window shown(?: ([0-9.]+) s after the splash)?")


def start_once(splash: bool, settings: Path, timeout_s: float = 300.0) -> dict:
    """One start of the app: the times (s since the process started) of its first window, main window and engine."""
    cmd = [sys.executable, "-c", "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))",
           "app", "--no-autosave", "--quit-after", "2", "-v"] + ([] if splash else ["--no-splash"])
    env = dict(os.environ, GA_SKETCHING_SETTINGS=str(settings), PYTHONUNBUFFERED="1")
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    out: dict = {"splash": splash}
    lines = []
    for line in p.stderr:
        now = time.perf_counter() - t0
        lines.append(line)
        m = GAP.search(line)
        if m:
            out["window_s"] = now
            out["first_window_s"] = now - float(m.group(1)) if m.group(1) else now
        elif "engine ready" in line:
            out["engine_ready_s"] = now
        if now > timeout_s:
            p.kill()
            break
    rc = p.wait()
    if rc != 0 or "window_s" not in out:
        raise RuntimeError(f"the app did not start (exit status {rc}):\n{''.join(lines[-20:])}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="write the runs and medians here")
    a = ap.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        settings = Path(tmp) / "settings.ini"
        start_once(True, settings)  # untimed: the first start reads the files from disk and shows the guide
        for i in range(a.repeats):
            for splash in (False, True):
                r = start_once(splash, settings)
                runs.append(r)
                print(f"run {i + 1} {'splash' if splash else 'no splash'}: first window {r['first_window_s']:.2f} s, "
                      f"main window {r['window_s']:.2f} s, engine ready {r.get('engine_ready_s', float('nan')):.2f} s",
                      flush=True)
    med = {}
    for splash in (False, True):
        rs = [r for r in runs if r["splash"] == splash]
        med["splash" if splash else "no_splash"] = {
            k: round(statistics.median(r[k] for r in rs), 3) for k in ("first_window_s", "window_s", "engine_ready_s")
            if all(k in r for r in rs)}
    for k, v in med.items():
        print(f"{k}: medians over {a.repeats}: " + ", ".join(f"{n} {x:.2f}" for n, x in v.items()))
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps({"runs": runs, "medians": med, "load_average": load}, indent=1) + "\n")
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
