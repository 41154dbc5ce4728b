"""Does Sketch2Depth t learn depth? Train the s2d stage alone (chair data, the retrain recipe's
settings) under one setting, then compare t's raw depth head with the best constant depth (the
true mean) on 32 test views (8 test chairs x 4 views), L1 over the true foreground:

    .venv/bin/python scripts/s2d_probe.py bf16        # 400 steps from scratch, as retrain.sh
    .venv/bin/python scripts/s2d_probe.py fp32        # the same without bf16 autocast
    .venv/bin/python scripts/s2d_probe.py nonormal    # the same without the normal loss
    .venv/bin/python scripts/s2d_probe.py long        # 3000 more steps from runs/chair_v5's t
    .venv/bin/python scripts/s2d_probe.py v5          # runs/chair_v5's t itself (1200 steps; no training)

Runs go to runs/exp_s2d_NAME (resumable); prints one JSON line.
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
from model.data import store  # noqa: E402
from model.evaluate import VIEWS, split_ids  # noqa: E402
from model.nets import build_model  # noqa: E402
from model.nets.common import as_cameras, autocast_context  # noqa: E402
from model.nets.config import NetConfig  # noqa: E402
from model.train import TrainConfig, train  # noqa: E402
from model.trainutil import load_checkpoint  # noqa: E402

SETTINGS = {
    "bf16": dict(steps=400),
    "fp32": dict(steps=400, bf16=False),
    "nonormal": dict(steps=400, normal_weight=0.0),
    "long": dict(steps=3000, init_from=str(ROOT / "runs/chair_v5/model.pt")),
    "v5": dict(steps=0),
}


def depth_vs_constant(model, bf16: bool, data="data/chair_test", n_shapes=8, views=(5, 20, 47, 90)) -> dict:
    rows = []
    for sid in split_ids("chair", data, "test", n_shapes):
        v = store.Views(data, sid)
        for i in views:
            gt = np.asarray(v.depth(i), np.float32)
            sk = torch.from_numpy(np.asarray(v.sketch(i), np.float32))[None, None]
            with torch.inference_mode(), autocast_context("cpu", bf16):
                raw = model.s2d_first(sk, as_cameras([VIEWS[i]]).vectors, None, return_raw=True)[2]
            raw = raw[0, 0].float().numpy()
            fg = gt < BG_DEPTH
            rows.append((np.abs(raw - gt)[fg].mean(), np.abs(gt[fg].mean() - gt)[fg].mean()))
    r = np.asarray(rows)
    return {"test_raw_l1": float(r[:, 0].mean()), "constant_l1": float(r[:, 1].mean()), "views": len(rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("setting", choices=sorted(SETTINGS))
    a = ap.parse_args()
    kw = dict(SETTINGS[a.setting])
    steps = kw.pop("steps")
    out = ROOT / "runs" / (f"exp_s2d_{a.setting}" if steps else "chair_v5")
    torch.set_num_threads(1)
    cfg = TrainConfig(category="chair", data=(str(ROOT / "data/chair"),), out=str(out), stages=("s2d",),
                      steps=(steps,), lr=1e-3, lr_min=5e-5, n_points=10000, threads=1, ckpt_every=120,
                      single_first_views="all", occ_pos_weight=2.0,
                      net={"s2d_max_channels": 64, "agg_residual": True}, **kw)
    if steps:
        train(cfg)
    ck = load_checkpoint(out / "model.pt", map_location="cpu")
    model = build_model(NetConfig.from_dict(ck["net_config"]))
    model.load_state_dict(ck["model"])
    model.eval()
    print(json.dumps({"setting": a.setting, "steps": steps, **depth_vs_constant(model, cfg.bf16)}))


if __name__ == "__main__":
    main()
