"""Does the reference depth help Sketch2Depth on later views? On the evaluation protocol's views,
after the session has the first k views, compare t(S) and t*(S, d) on view k+1 (d rendered from
the current shape, as the app does) against the true depth: hard-mask IoU with the silhouette,
mean |D - depth| where both are foreground; the same for t's silhouette filled with t*'s raw
depth head, and for the reference d itself (how good the rendered reference was).

    .venv/bin/python scripts/ref_depth_check.py --category chair --data data/chair_test --limit 16
    .venv/bin/python scripts/ref_depth_check.py --category airplane --data data/airplane_test --subtype glider
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from model.cameras import BG_DEPTH  # noqa: E402
from model.config import resolve_device  # noqa: E402
from model.data import store  # noqa: E402
from model.evaluate import VIEWS, depth_scores, make_reconstructor, protocol_views, split_ids  # noqa: E402
from model.nets.common import as_cameras, autocast_context  # noqa: E402


def scores(d: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    r = depth_scores(d, gt)
    return r["mask_iou"], r["depth_l1"] if r["depth_l1"] is not None else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--category", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--weights", default=None, help="a weights bundle (default: the bundled one)")
    ap.add_argument("--limit", type=int, default=16)
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--subtype", default=None, help="only the test shapes of this generator sub-type")
    ap.add_argument("--ids", default=None, help="only these test shapes, comma-separated ids")
    a = ap.parse_args()
    torch.set_num_threads(1)
    rec = make_reconstructor("ours", a.category, a.weights, resolve_device(None))
    model = rec.session.model
    dev = next(model.parameters()).device
    rows = {k: [] for k in range(2, a.views + 1)}
    ids = split_ids(a.category, a.data, "test", a.limit, a.subtype, a.ids.split(",") if a.ids else None)
    for sid in ids:
        stored = store.Views(a.data, sid)
        vis = protocol_views(sid, a.views)
        rec.reset()
        rec.add_view(stored.sketch(vis[0]), VIEWS[vis[0]])
        for k in range(2, a.views + 1):
            i = vis[k - 1]
            view, gt, sk = VIEWS[i], stored.depth(i), stored.sketch(i)
            ref = rec.session.reference_sketch(view).depth
            with torch.inference_mode(), autocast_context(dev, model.cfg.bf16):
                s = torch.from_numpy(np.asarray(sk, np.float32)).to(dev)[None, None]
                r = torch.from_numpy(np.ascontiguousarray(ref, np.float32)).to(dev)[None, None]
                dt = model.depth(s, [view], hard=True)[0, 0].float().cpu().numpy()
                dts = model.depth(s, [view], ref_depth=r, hard=True)[0, 0].float().cpu().numpy()
                cams = as_cameras([view], dev)
                raw = model.s2d_ref(s, cams.vectors, r, return_raw=True)[2][0, 0].float().cpu().numpy()
            hybrid = np.where(dt < BG_DEPTH, raw, BG_DEPTH)  # t's silhouette, t*'s depth head
            row = {"t": scores(dt, gt), "t*": scores(dts, gt), "t-mask+t*-depth": scores(hybrid, gt),
                   "ref": scores(ref, gt)}
            rows[k].append(row)
            print(sid, f"view {k}:", "  ".join(f"{n} IoU {v[0]:.3f} L1 {v[1]:.4f}" for n, v in row.items()), flush=True)
            rec.add_view(sk, view)
    print(f"means over {len(ids)} shapes: mask IoU with the silhouette / depth L1 on the common foreground")
    for k, r in rows.items():
        print(f"  view {k}: " + "  ".join(
            f"{n} {np.mean([x[n][0] for x in r]):.3f} / {np.nanmean([x[n][1] for x in r]):.4f}" for n in r[0]))


if __name__ == "__main__":
    main()
