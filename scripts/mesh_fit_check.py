"""How close File > Open mesh comes to the mesh it opens (``model.mesh_fit``, ``Session.open_mesh``):
for the test shapes of each data folder (procedural ones, or real meshes made by ``data import``),
IoU, Chamfer-L2 (x 10^-3) and normal consistency of the opened shape against the watertight mesh,
after the sketches alone (step 0) and after each of ``--steps`` fit steps, with the seconds the fit
took. Writes a JSON and prints a markdown table (the means):

    .venv/bin/python scripts/mesh_fit_check.py --category chair --data data/chair_test data/realval_chair \\
        [--limit 10] [--steps 0,10,20,40] [--bases 16,32,0] [--mirror mean] [--json results/mesh_fit/chair.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--category", required=True)
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--weights", default=None)
    p.add_argument("--limit", type=int, default=10)
    p.add_argument("--steps", default="0,10,20,40")
    p.add_argument("--mirror", default=None, choices=["mean"])
    p.add_argument("--bases", default="", help="also extract the last step's shape with these coarsest grids "
                   "(e.g. 16,32; 0: dense 128^3), to compare with mesh_fit.FITTED_BASE_RESOLUTION")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import torch

    from model import mesh_fit as mf
    from model.data import store
    from model.evaluate import split_ids
    from model.session import Session
    from model.weights import load_model

    torch.set_num_threads(args.threads)
    marks = sorted({int(s) for s in args.steps.split(",")})
    bases = [int(b) for b in args.bases.split(",") if b.strip()]
    model = load_model(args.weights or args.category)[0]
    session = Session(args.category, model=model)
    session.mirror = args.mirror
    out = {"category": args.category, "weights": args.weights or f"bundled {args.category}", "mirror": args.mirror,
           "views": [list(v.as_tuple()) for v in mf.FIT_VIEWS], "lr": mf.FIT_LR, "batch": mf.FIT_BATCH,
           "fitted_base_resolution": mf.FITTED_BASE_RESOLUTION, "threads": args.threads, "sets": {}}
    for data in args.data:
        rows = []
        for sid in split_ids(args.category, Path(data), "test", args.limit):
            row = check_shape(model, session, store.load_mesh(Path(data), sid), marks, bases)
            row["id"] = sid
            rows.append(row)
            print(sid, {k: (round(v["iou"], 3), round(v["cd"] * 1e3, 3)) for k, v in row["steps"].items()}, flush=True)
        out["sets"][data] = rows
    print(table(out, marks))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


def check_shape(model, session, ref, marks, bases=()) -> dict:
    """IoU, CD, NC of one mesh opened after each of ``marks`` fit steps, and the fit's own seconds; the last
    step's shape also extracted with each of ``bases`` as the coarsest grid (0: dense), with its seconds."""
    import dataclasses

    from model import mesh_fit as mf
    from model.extract import mesh_from_grid
    from model.metrics import evaluate_mesh

    t0 = time.perf_counter()
    sketches, depths = mf.mesh_views(ref, mf.FIT_VIEWS)
    pts, occ = mf.occupancy_targets(ref)
    a0 = mf.initial_features(model, sketches, depths, mf.FIT_VIEWS, session.device)
    row = {"prep_seconds": round(time.perf_counter() - t0, 2), "steps": {}}

    def score(a, k, seconds):
        ext = session.extraction(a, fitted=True)  # as the session extracts an opened mesh
        m = evaluate_mesh(mesh_from_grid(ext.values, ext.resolution), ref)
        row["steps"][str(k)] = {"iou": m["iou"], "cd": m["cd"], "nc": m["nc"], "fit_seconds": round(seconds, 2)}

    if 0 in marks:
        score(a0, 0, 0.0)
    t1, scoring = time.perf_counter(), [0.0]

    def on_step(k, a):
        if k in marks:
            t = time.perf_counter()
            score(a, k, t - t1 - scoring[0])  # the fit's own time: scoring left out
            scoring[0] += time.perf_counter() - t
        if k == max(marks) and bases:
            row["bases"] = {}
            for b in bases:
                t = time.perf_counter()
                if b:
                    keep, session.rule = session.rule, dataclasses.replace(session.rule, base_resolution=b)
                    ext = session.extraction(a, fitted=False)
                    session.rule = keep
                else:
                    ext = session.extraction(a, dense=True)
                dt = time.perf_counter() - t
                m = evaluate_mesh(mesh_from_grid(ext.values, ext.resolution), ref)
                row["bases"][str(b)] = {"iou": m["iou"], "cd": m["cd"], "nc": m["nc"], "seconds": round(dt, 2),
                                        "evaluated": int(ext.evaluated)}

    if max(marks) > 0:
        mf.fit_features(model, a0, pts, occ, max(marks), on_step=on_step)
    return row


def table(out: dict, marks) -> str:
    lines = ["| data | shapes | " + " | ".join(f"{k} steps: IoU / CD ×10⁻³ / NC" for k in marks) + " | fit s (last) |",
             "|---|---|" + "---|" * len(marks) + "---|"]
    for data, rows in out["sets"].items():
        cells = []
        for k in marks:
            v = [r["steps"][str(k)] for r in rows if str(k) in r["steps"]]
            cells.append(f"{np.mean([x['iou'] for x in v]):.3f} / {np.mean([x['cd'] for x in v]) * 1e3:.3f} / "
                         f"{np.mean([x['nc'] for x in v]):.3f}" if v else "-")
        secs = [r["steps"][str(max(marks))]["fit_seconds"] for r in rows if str(max(marks)) in r["steps"]]
        lines.append(f"| {data} | {len(rows)} | " + " | ".join(cells) + (f" | {np.mean(secs):.0f} |" if secs else " | - |"))
    for data, rows in out["sets"].items():
        for b in sorted({b for r in rows for b in r.get("bases", {})}, key=int):
            v = [r["bases"][b] for r in rows if b in r.get("bases", {})]
            lines.append(f"| {data}, last step extracted from {'dense 128³' if b == '0' else b + '³'} | {len(v)} | "
                         f"{np.mean([x['iou'] for x in v]):.3f} / {np.mean([x['cd'] for x in v]) * 1e3:.3f} / "
                         f"{np.mean([x['nc'] for x in v]):.3f}, {np.mean([x['seconds'] for x in v]):.1f} s |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
