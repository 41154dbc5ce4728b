"""Line width check: how the bundled models respond to the width of the pen strokes the app sends.

    .venv/bin/python scripts/line_width_check.py [--categories chair,airplane,animal] [--px 1,2,3]
        [--grow 1] [--limit 20] [--views 1] [--out results/line_width] [--shard K/N] [--data CAT=DIR] [--weights PATH]

For the first LIMIT test shapes of each category's test data (chair: data/chair_test, airplane:
data/airplane_test, animal: data/animal's test split), at the protocol's first view (one view, the
evaluation's metrics; ``--views 1,2,3``: the protocol's views, each view's sketch traced, as if
the user redrew every view): the stored training-style sketch, and the same sketch traced into pen
strokes (``model.lines.stroke_polylines``, a person tracing the drawing) and rasterized by the
app's own drawing model (``app.sketch``) with every pen stroke PX pixels wide at 256 (the app
itself draws ``app.sketch.PEN_MIN_PX``), and at the app's width with the outlines of closed regions
GROW pixels wider (``app.sketch.grow_outline``; the app does that for the categories of
``app.sketch.OUTLINE_GROW_PX``). Each run is written as an ``eval`` JSON (OUT/CATEGORY_stored.json,
OUT/CATEGORY_2px.json, OUT/CATEGORY_2px_grow1.json, ...), so ``ga-sketching eval-compare`` pairs any
two; the script prints the means and the paired differences against what the app sends.
Finished files are skipped (resumable); ``--shard K/N`` runs every N-th (category, width) job from
the K-th, so that N processes share the cores. ``--data CAT=DIR`` evaluates another folder's test
split for CAT; ``--weights PATH`` another bundle (default: the bundled weights of each category).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

DATA = {"chair": "data/chair_test", "airplane": "data/airplane_test", "animal": "data/animal"}


def traced(sketch: np.ndarray, px: float, grow: int = 0) -> np.ndarray:
    """``sketch`` traced into pen strokes and rasterized by the app's drawing model with every
    stroke ``px`` pixels wide (the app's clamp set to ``px`` for this call), then the outlines of
    closed regions ``grow`` pixels wider (``app.sketch.grow_outline``, what ``Sketch.engine_image``
    does for a category of ``OUTLINE_GROW_PX``)."""
    from app import sketch as drawing
    from model.lines import stroke_polylines

    old = drawing.PEN_MIN_PX, drawing.PEN_MAX_PX
    drawing.PEN_MIN_PX = drawing.PEN_MAX_PX = float(px)
    try:
        sk = drawing.Sketch()
        for poly in stroke_polylines(sketch):
            sk = sk.add(drawing.Stroke(drawing.Tool.PEN, tuple(map(tuple, poly)), px / drawing.SIZE))
        img = np.array(sk.raster())
    finally:
        drawing.PEN_MIN_PX, drawing.PEN_MAX_PX = old
    return drawing.grow_outline(img > 0, img > 0, grow).astype(np.float32) if grow else img


def label(px: float | None, grow: int = 0) -> str:
    return "stored" if px is None else f"{px:g}px" + (f"_grow{grow}" if grow else "")


def main(argv: list[str] | None = None) -> None:
    import torch

    from app.sketch import OUTLINE_GROW_PX, PEN_MIN_PX
    from model.evaluate import evaluate, paired_difference, write_json

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--categories", default="chair,airplane,animal")
    ap.add_argument("--px", default="1,1.5,2,2.5,3,4", help="pen widths in pixels at 256")
    ap.add_argument("--grow", type=int, default=1, help="also the app's pen width with the outlines this much wider")
    ap.add_argument("--limit", type=int, default=20)
    ap.add_argument("--views", default="1", help="view counts, e.g. 1,2,3 (every view's sketch traced)")
    ap.add_argument("--out", default="results/line_width")
    ap.add_argument("--shard", default="1/1", help="K/N: every N-th job from the K-th")
    ap.add_argument("--data", action="append", default=[], metavar="CAT=DIR", help="test data of CAT")
    ap.add_argument("--weights", default=None, help="a weights bundle (default: the bundled ones)")
    ap.add_argument("--metric-points", type=int, default=100_000, help="points per metric (the protocol's 100k)")
    args = ap.parse_args(argv)
    data = dict(DATA, **dict(v.split("=", 1) for v in args.data))
    views = tuple(sorted({int(v) for v in args.views.split(",") if v}))
    torch.set_num_threads(1)
    cats = [c for c in args.categories.split(",") if c]
    pen = float(PEN_MIN_PX)
    widths = sorted({float(v) for v in args.px.split(",") if v} | {pen})

    def settings(cat: str) -> list[tuple[float | None, int]]:
        """(width, grow) of each run: the stored sketches, every width, the app's width grown."""
        grown = {args.grow, OUTLINE_GROW_PX.get(cat, 0)} - {0}
        return [(None, 0)] + [(w, 0) for w in widths] + [(pen, g) for g in sorted(grown)]

    k, n = (int(v) for v in args.shard.split("/"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(c, w, g) for c in cats for w, g in settings(c)]
    for i, (cat, px, grow) in enumerate(jobs):
        path = out / f"{cat}_{label(px, grow)}.json"
        if i % n != k - 1 or path.exists():
            continue
        fn = None if px is None else (lambda s, px=px, grow=grow: traced(s, px, grow))
        res = evaluate(cat, Path(data[cat]), "ours", views=views, limit=args.limit, weights=args.weights,
                       n_metric=args.metric_points, sketch_transform=fn)
        res["sketches"] = "stored" if px is None else (
            f"traced into pen strokes, {px:g} px (app.sketch)" + (f", outlines {grow} px wider" if grow else ""))
        write_json(res, str(path))
        print(f"wrote {path} ({res['seconds']} s)", flush=True)
    if n > 1 and k != 1:
        return
    for cat in cats:
        app = label(pen, OUTLINE_GROW_PX.get(cat, 0))
        app_path = out / f"{cat}_{app}.json"
        if not app_path.exists():
            continue
        base = json.loads(app_path.read_text())
        for k in sorted(base["views"], key=int):
            print(f"\n{cat}: {k} view(s), {base['n_shapes']} test shapes; paired difference against what the app "
                  f"sends ({app}; 95 % interval)")
            print(f"{'sketches':<12}{'IoU':>7}{'CD e-3':>8}{'NC':>7}   {'IoU - app':>24}")
            for px, grow in settings(cat):
                path = out / f"{cat}_{label(px, grow)}.json"
                if not path.exists():
                    continue
                res = json.loads(path.read_text())
                if k not in res["views"]:
                    continue
                m = res["views"][k]
                d = paired_difference(base, res)[k]["iou"]
                print(f"{label(px, grow):<12}{m['iou']:>7.3f}{m['cd'] * 1e3:>8.3f}{m['nc']:>7.3f}   "
                      f"{d['mean']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}]")


if __name__ == "__main__":
    main()
