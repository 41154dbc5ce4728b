"""Coarse-to-fine extraction rules against dense 128^3 decoding on trained fields: for each
category's weights, procedural shapes and one- and two-view states (sketches at 30/15 and 150/30),
the points each rule decodes and the IoU of its 129^3 corner grid with the dense one. The state is
built with the app's default rule (the second view's reference depth is rendered from the first
mesh), then every rule extracts the same features.

    .venv/bin/python scripts/extraction_check.py --categories chair,airplane --shapes 0,5,11,17 --json results/extraction_check.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from model import weights as W
from model.cameras import View
from model.extract import DEFAULT_RULE, LEGACY_RULE, Extractor, Rule
from model.lines import sketch_of
from model.render import Renderer
from model.session import Session
from model.shapes import generate

RULES = {
    "legacy (32^3, margins 1/0, no band)": LEGACY_RULE,
    "default (16^3, bands .45/.30/.15, gaps 0/0/1)": DEFAULT_RULE,
    "16^3, bands .40/.20/.15, gaps 0/1/1": Rule(band=(0.4, 0.2, 0.15), band_gap=(0, 1, 1)),
    "16^3, bands .30/.20/.10, gaps 0/1/1": Rule(band=(0.3, 0.2, 0.1), band_gap=(0, 1, 1)),
    "32^3, bands .30/.15, gaps 0/1": Rule(base_resolution=32, band=(0.3, 0.3, 0.15), band_gap=(0, 0, 1)),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--categories", default="chair,airplane")
    ap.add_argument("--shapes", default="0,5,11,17", help="procedural shape seeds")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    rows = {k: [] for k in RULES}
    for cat in args.categories.split(","):
        model, _ = W.load_model(cat, None)
        for seed in (int(s) for s in args.shapes.split(",")):
            shape, _ = generate(cat, seed)
            r = Renderer(shape)
            s = Session(cat, model=model)
            for n, v in enumerate((View(30.0, 15.0), View(150.0, 30.0)), 1):
                s.generate(sketch_of(r.render(v)), v)
                dense = s.extraction(dense=True).values > 0.5
                line = f"{cat} #{seed}, {n} view{'s' * (n > 1)}:"
                with torch.inference_mode(), s._autocast():
                    feats = s.model.encode(s._A)
                    for i, (name, rule) in enumerate(RULES.items(), 1):
                        counter = [0]
                        ext = Extractor(s._occ_fn(feats, s.clip_radius(), counter), s.threshold, batch=s.decode_chunk)
                        c = ext.extract(s.resolution, rule).values > 0.5
                        u = (c | dense).sum()
                        iou = float((c & dense).sum() / u) if u else 1.0
                        rows[name].append({"category": cat, "shape": seed, "views": n, "points": counter[0], "iou": iou})
                        line += f"  [{i}] {counter[0]} pts, IoU {iou:.4f}"
                print(line, flush=True)
    dense_pts = (s.resolution + 1) ** 3
    summary = {}
    print(f"\n{'rule ([1], [2], ... above)':<48}{'mean points':>12}{'x fewer':>9}{'mean IoU':>10}{'min IoU':>9}")
    for name, rs in rows.items():
        pts, ious = np.array([x["points"] for x in rs]), np.array([x["iou"] for x in rs])
        summary[name] = {"settings": RULES[name].settings(), "mean_points": float(pts.mean()),
                         "point_ratio": float(dense_pts / pts.mean()), "mean_iou": float(ious.mean()),
                         "min_iou": float(ious.min())}
        print(f"{name:<48}{pts.mean():>12.0f}{dense_pts / pts.mean():>9.1f}{ious.mean():>10.4f}{ious.min():>9.4f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "rows": rows, "dense_points": dense_pts}, f, indent=1)


if __name__ == "__main__":
    main()
