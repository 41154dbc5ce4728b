"""Does the bundled single-view network use the depth it is given? Run the evaluation protocol's
first view (the same shapes, views and metrics as ``ga-sketching eval``) with the lifting fed
one of these depths instead of Sketch2Depth t's:

    t          t's own depth (what ``eval`` does)
    gt         the true depth map of the view (an oracle: the best a perfect t could do)
    flat       t's hard silhouette filled with one constant, the true mean depth there
               (an oracle for the silhouette only: a t that learnt no depth at all)

    .venv/bin/python scripts/oracle_depth.py --category airplane --data data/airplane_test \\
        --limit 40 --json results/v8/airplane_oracle_depth.json \\
        --compare results/v6/airplane_test_no-dp.json

If ``gt`` scores far above ``t``, a better t (longer Sketch2Depth training) raises the 1-view
figures even with the other networks frozen; if ``t`` scores like ``flat``, the network gets
no more from t's depth than from its silhouette. Prints one line per mode and writes the JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from model.cameras import BG_DEPTH  # noqa: E402
from model.config import resolve_device  # noqa: E402
from model.data import store  # noqa: E402
from model.evaluate import make_reconstructor, mean_scores, protocol_views, score_views, split_ids  # noqa: E402

MODES = ("t", "gt", "flat")


def depth_override(model, mode: str, gt_depth: np.ndarray):
    """A replacement for ``model.depth`` (first view: no reference) that returns the ``mode``
    depth of this view, float32 (1, 1, H, W) with background ``BG_DEPTH``."""
    own = model.depth

    def depth(sketch, views, ref_depth=None, hard=False, return_mask=False):
        if ref_depth is not None or return_mask or mode == "t":
            return own(sketch, views, ref_depth, hard=hard, return_mask=return_mask)
        gt = torch.from_numpy(np.asarray(gt_depth, np.float32)).to(sketch.device)[None, None]
        if mode == "gt":
            return gt
        sil = own(sketch, views, None, hard=True) < BG_DEPTH
        fg = gt < BG_DEPTH
        const = float(gt[fg].mean()) if bool(fg.any()) else 0.5
        return torch.where(sil, torch.full_like(gt, const), torch.full_like(gt, BG_DEPTH))

    return depth


def one_view_means(path, ids) -> tuple[str, dict]:
    """``(variant, {"iou", "cd", "nc"})``: the 1-view means of the ``eval`` JSON at ``path`` over
    the shapes ``ids`` (all of which it must hold)."""
    res = json.loads(Path(path).read_text())
    rows = {r["id"]: r for r in res.get("per_shape", [])}
    missing = [sid for sid in ids if sid not in rows]
    if missing:
        raise SystemExit(f"{path} lacks {len(missing)} of these shapes (e.g. {missing[0]})")
    return res.get("variant", str(path)), mean_scores([rows[sid] for sid in ids], (1,))["1"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--category", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--weights", default=None, help="a bundle (default: the category's bundled weights)")
    ap.add_argument("--limit", type=int, default=30)
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--points", type=int, default=100_000, help="metric points per shape (eval's default)")
    ap.add_argument("--device", default=None, help="cpu (default), cuda, cuda:N or auto")
    ap.add_argument("--json", default=None)
    ap.add_argument("--compare", action="append", default=[], metavar="EVAL_JSON",
                    help="an `eval` JSON (per_shape rows) whose 1-view means over the same shapes are printed too")
    args = ap.parse_args()
    torch.set_num_threads(1)
    modes = [m for m in args.modes.split(",") if m]
    bad = [m for m in modes if m not in MODES]
    if bad:
        raise SystemExit(f"unknown mode(s) {bad}; modes: {', '.join(MODES)}")
    rec = make_reconstructor("ours", args.category, args.weights, resolve_device(args.device))
    model = rec.session.model
    own = model.depth
    ids = split_ids(args.category, Path(args.data), "test", args.limit)
    out = {"category": args.category, "data": args.data, "n_shapes": len(ids), "modes": {}}
    rows = {mode: [] for mode in modes}
    for sid in ids:  # each shape's data read once, every mode run on it
        stored = store.Views(args.data, sid)
        vis = protocol_views(sid, 1, 0)
        sketch, ref = stored.sketch(vis[0]), store.load_mesh(args.data, sid)
        for mode in modes:
            model.depth = depth_override(model, mode, stored.depth(vis[0]))
            try:
                rows[mode].append(score_views(rec, [sketch], vis, (1,), ref, args.points, 0))
            finally:
                model.depth = own
    for mode in modes:
        m = out["modes"][mode] = mean_scores(rows[mode], (1,))["1"]
        m["per_shape_iou"] = [r["1"]["iou"] for r in rows[mode]]
        print(f"{mode:5s} n={len(ids)} iou {m['iou']:.3f} cd {m['cd'] * 1e3:.2f}e-3 nc {m['nc']:.3f}", flush=True)
    for path in args.compare:
        variant, m = one_view_means(path, ids)
        out.setdefault("compared", {})[path] = m
        print(f"{variant} ({path}) n={len(ids)} iou {m['iou']:.3f} cd {m['cd'] * 1e3:.2f}e-3 nc {m['nc']:.3f}",
              flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
