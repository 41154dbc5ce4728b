"""Where a model's Chamfer distance comes from: accuracy^2 (prediction -> reference: stray or
misplaced surface) against completeness^2 (reference -> prediction: missing parts), with IoU, per
view count, on the evaluation protocol's views; ``--threshold`` re-extracts at another occupancy
level than the paper's sigma = 0.5 (a diagnostic: the app and ``eval`` always use 0.5).

    .venv/bin/python scripts/cd_split.py --category chair --data data/chair_test --weights runs/chair_v3/chair.pt --limit 8
    .venv/bin/python scripts/cd_split.py --category chair --data data/chair_test --variant no-dp --weights runs/chair_nodp_v6/chair_nodp.pt
    .venv/bin/python scripts/cd_split.py --category airplane --data data/airplane_test --subtype glider --limit 13 --mirror mean
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from model.config import resolve_device
from model.data import store
from model.evaluate import VIEWS, make_reconstructor, protocol_views, split_ids
from model.extract import MIRRORS
from model.metrics import chamfer_terms, volume_iou


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--category", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--variant", default="ours", choices=("ours", "no-dp", "avg", "updater"),
                    help="the model variant that --weights holds (default: ours)")
    ap.add_argument("--weights", default=None, help="a weights bundle (default: the bundled one)")
    ap.add_argument("--limit", type=int, default=8)
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--threshold", type=float, default=0.5)
    ap.add_argument("--later-depth", default=None, choices=("reference", "sketch", "silhouette"),
                    help="Sketch2Depth on later views (Session.later_depth): t* with the rendered reference "
                         "(the paper), t alone, or t's silhouette with t*'s depths; default: the weights' own")
    ap.add_argument("--mirror", default=None, choices=MIRRORS,
                    help="the session's mirror symmetry (Session.mirror; default: off, as eval)")
    ap.add_argument("--subtype", default=None, help="only the shapes of this generator sub-type (info.json)")
    ap.add_argument("--points", type=int, default=30_000, help="samples for IoU and each Chamfer direction")
    a = ap.parse_args()
    torch.set_num_threads(1)
    rec = make_reconstructor(a.variant, a.category, a.weights, resolve_device(None))
    rec.session.threshold = a.threshold
    if a.later_depth:
        rec.session.later_depth = a.later_depth
    if a.mirror:
        rec.session.mirror = a.mirror
    rows = {k: [] for k in range(1, a.views + 1)}
    for sid in split_ids(a.category, a.data, "test", a.limit, a.subtype):
        ref, stored = store.load_mesh(a.data, sid), store.Views(a.data, sid)
        vis = protocol_views(sid, a.views)
        rec.reset()
        for k in range(1, a.views + 1):
            mesh = rec.add_view(stored.sketch(vis[k - 1]), VIEWS[vis[k - 1]])
            t = chamfer_terms(mesh, ref, a.points)
            t["iou"] = volume_iou(mesh, ref, a.points)
            rows[k].append(t)
            print(f"{sid} {k} view(s): acc2 {t['acc2']*1e3:.3f} comp2 {t['comp2']*1e3:.3f} iou {t['iou']:.3f}", flush=True)
    print(f"threshold {a.threshold}, mirror {a.mirror or 'off'}; means over {len(rows[1])} shapes (x1e-3 for acc2, comp2, cd):")
    for k, r in rows.items():
        m = {key: float(np.mean([x[key] for x in r])) for key in ("acc2", "comp2", "iou")}
        print(f"  {k} view(s): acc2 {m['acc2']*1e3:.3f}  comp2 {m['comp2']*1e3:.3f}  "
              f"cd {(m['acc2'] + m['comp2'])*500:.3f}  iou {m['iou']:.3f}")


if __name__ == "__main__":
    main()
