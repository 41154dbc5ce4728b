"""Headless commands for session files and user studies: ``session replay``, ``session
storyboard`` and ``study report``.

``add_commands(subparsers)`` registers both on the ``ga-sketching`` sub-parser set
(``model/cli.py`` calls it); ``python -m model.recording_cli ...`` runs them stand-alone.

session replay::

    ga-sketching session replay SESSION --out DIR [--weights PATH] [--points N] [--device D]

Re-runs every step of a session file (folder, ``session.json`` or ``.zip``) headlessly, with the
weights it was recorded with (found at their recorded path or as the bundled weights of the
category, and only if their sha256 matches: otherwise an error that says so; ``--weights PATH``
replays with that bundle instead and says whether it matches). Writes each step's mesh
(``DIR/steps/0003_mesh.ply``), its input sketch and mask, and ``DIR/replay.json``; prints the
occupancy IoU of every replayed mesh against the recorded one (``--points`` uniform points,
100k by default). Exit status 0 when every mesh matches (IoU >= 0.99; >= 0.95 where steps
recorded under bf16 autocast, e.g. on a CPU with AMX, replay in fp32 on a CPU without native bf16,
which the output notes), 1 when one does not, 2 on an error (a corrupt or newer session file,
mismatched weights).

session storyboard::

    ga-sketching session storyboard SESSION --out BOARD.png [--size PX]

One PNG of the session step by step, from the file alone (no network runs): per step the sketch
the engine got (the editing mask tinted), the mesh after it from the step's view and from an
overview, labelled (``model.storyboard``). A page is at most 8192 pixels tall: the steps of a long
session that do not fit (beyond 37 at the default size) go on ``BOARD_page2.png``, ... beside it.

study report::

    ga-sketching study report DIR --out OUT [--error std|sem]

Aggregates every participant under ``DIR`` (``DIR/<participant>/study.json``, written by the
app's study mode) into ``OUT/study.csv`` (one row per participant and task: time, views, edits,
SUS score and items, NASA-TLX items; one row with an empty task for a participant who did no task), ``OUT/questions.csv`` (mean, s.d., s.e.m. per question),
``OUT/sus.png`` and ``OUT/tlx.png`` (bar charts of the mean score per question with error bars,
like the paper's Fig. 11-12), ``OUT/gallery.png`` (the final shapes, labelled), a storyboard per
task (``OUT/storyboards/<participant>_<task>.png``, study.csv's ``storyboard`` column; named by the
participant's folder, or with ``-2``, where IDs are the same or the same but for case, with a warning)
and ``OUT/summary.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _steps(n: int) -> str:
    return f"{n} step{'' if n == 1 else 's'}"  # ("1 steps")


def _replay(a) -> int:
    from .engine_cli import check_output_folder
    from .recording import replay

    out = check_output_folder(a.out, "the replay")
    print(f"replaying {a.session} \u2192 {out}")
    rep = replay(a.session, out, weights=a.weights, n_points=a.points, device=a.device,
                 progress=lambda line: print(line, flush=True))
    for n in rep.notes:
        print(f"note: {n}")
    mn = "-" if rep.min_iou is None else f"{rep.min_iou:.4f}"
    bad = [f"step {r['index']} below {r['threshold']}" for r in rep.steps
           if r["iou"] is not None and r["iou"] < r["threshold"]]
    print(f"{_steps(len(rep.steps))} in {rep.seconds:.1f} s; lowest IoU vs the recorded meshes {mn} "
          f"({'all match' if rep.ok else 'MISMATCH: ' + ', '.join(bad)}); wrote {out / 'replay.json'}")
    return 0 if rep.ok else 1


def _storyboard(a) -> int:
    from .engine_cli import check_output_file
    from .recording import load_session
    from .storyboard import storyboard

    check_output_file(a.out, "the storyboard")
    damaged: list = []  # a damaged sketch or mask (a copy cut short): its cell says so, the rest is drawn
    sf = load_session(a.session, damaged)
    for rel, what, why in damaged:
        said = "its cell says so" if what.startswith("step") else "the storyboard does not show it"
        print(f"warning: {rel} ({what}) cannot be read ({said}): {why}")
    pages = storyboard(sf, a.out, size=a.size)
    more = f", {len(pages)} pages: " + ", ".join(p.name for p in pages[1:]) + " beside it" if len(pages) > 1 else ""
    print(f"wrote {pages[0]} ({_steps(len(sf.steps))}{more})")
    return 0


def _report(a) -> int:
    from .engine_cli import check_output_folder
    from .study import report

    check_output_folder(a.out, "the report")
    res = report(Path(a.dir), Path(a.out), error=a.error)
    for w in res["warnings"]:
        print(f"warning: {w}")
    print(f"{res['participants']} participants, {res['rows']} task rows; wrote "
          + ", ".join(str(Path(p).name) for p in res["files"]) + f" to {a.out}")
    return 0


def add_commands(subparsers) -> None:
    from .engine_cli import int_at_least
    from .storyboard import MAX_CELL, MIN_CELL

    s = subparsers.add_parser("session", help="session files: replay, storyboard").add_subparsers(dest="session_cmd", required=True)
    r = s.add_parser("replay", help="re-run a saved session headlessly; per-step IoU vs the recorded meshes")
    r.add_argument("session", metavar="SESSION", help="a session folder, its session.json, or a .zip")
    r.add_argument("--out", required=True, metavar="DIR", help="where the replayed meshes and replay.json go")
    r.add_argument("--weights", metavar="PATH", default=None,
                   help="a weights bundle to replay with instead of the recorded one (for every category)")
    r.add_argument("--points", type=int_at_least(1), default=100_000, help="uniform points for the IoU (default 100k)")
    r.add_argument("--device", default=None)
    r.set_defaults(func=_replay)
    sb = s.add_parser("storyboard", help="one PNG of a session step by step: sketch, mesh from the step's view "
                      "and from an overview (from the file alone)")
    sb.add_argument("session", metavar="SESSION", help="a session folder, its session.json, or a .zip")
    sb.add_argument("--out", required=True, metavar="PNG")
    sb.add_argument("--size", type=int_at_least(MIN_CELL, MAX_CELL, "pixels"), default=192,
                    help=f"cell size in pixels, {MIN_CELL} to {MAX_CELL} (default 192)")
    sb.set_defaults(func=_storyboard)

    st = subparsers.add_parser("study", help="user studies: report").add_subparsers(dest="study_cmd", required=True)
    rp = st.add_parser("report", help="aggregate a study folder: CSV, SUS/TLX bar charts, gallery")
    rp.add_argument("dir", metavar="DIR", help="the study folder (one sub-folder per participant)")
    rp.add_argument("--out", required=True, metavar="OUT")
    rp.add_argument("--error", choices=("std", "sem"), default="std",
                    help="error bars: standard deviation (default) or standard error of the mean")
    rp.set_defaults(func=_report)


def main(argv=None) -> int:  # pragma: no cover - thin wrapper
    p = argparse.ArgumentParser(prog="python -m model.recording_cli")
    add_commands(p.add_subparsers(dest="command", required=True))
    a = p.parse_args(argv)
    try:
        return int(a.func(a) or 0)
    except (ValueError, FileNotFoundError, RuntimeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
