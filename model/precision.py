"""How much the bundle's int8 weights and the bf16 inference change the app's meshes.

``python -m model.precision WEIGHTS DATA [--category C] [--limit N]`` runs the evaluation
protocol's 3-view sessions on N test shapes of DATA with (a) the full-precision weights (a
training run folder or its ``model.pt``; or a bundle, as stored), run in fp32, (b) the same in
bf16 autocast (what the app does on AMX CPUs), and (c) the weights quantized to int8 per output
channel as ``export-weights`` writes them (``weights.quantize``), bf16; it prints the IoU
between the meshes of (a) and (b) and of (b) and (c), view by view. Both should be of the same order: int8 storage then
costs no more than the inference precision already accepted.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch


def compare(weights: str, data: str, category: str = "chair", limit: int = 4, n_points: int = 100_000) -> dict:
    from .data import store
    from .evaluate import VIEWS, SessionReconstructor, protocol_views
    from .metrics import volume_iou
    from .nets import build_model
    from .nets.config import NetConfig
    from .train import read_weights
    from .weights import load_model, save_bundle

    state, net = read_weights(weights)

    def full(bf16: bool):
        m = build_model(NetConfig.from_dict(net).replace(bf16=bf16))
        m.load_state_dict(state)
        return m.eval()

    fp32, bf16 = full(False), full(True)
    with tempfile.TemporaryDirectory() as tmp:  # (c) runs in bf16 like (b), whatever the weights' config says
        int8, _ = load_model(save_bundle(Path(tmp) / "int8.pt", state, dict(net, bf16=True), {}, quantized=True))
    cat = category
    dev = torch.device("cpu")
    recs = {k: SessionReconstructor(cat, m, dev) for k, m in (("fp32", fp32), ("bf16", bf16), ("int8", int8))}
    out = {"bf16_vs_fp32": [], "int8_vs_bf16": []}
    for sid in store.read_split(Path(data), "test")[:limit]:
        st = store.Views(Path(data), sid)
        for r in recs.values():
            r.reset()
        for vi in protocol_views(sid, 3):
            m = {k: r.add_view(st.sketch(vi), VIEWS[vi]) for k, r in recs.items()}
            out["bf16_vs_fp32"].append(volume_iou(m["bf16"], m["fp32"], n_points, 0))
            out["int8_vs_bf16"].append(volume_iou(m["int8"], m["bf16"], n_points, 0))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("weights", help="a training run folder, its model.pt, or a weights bundle")
    p.add_argument("data")
    p.add_argument("--category", default="chair")
    p.add_argument("--limit", type=int, default=4)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    res = compare(a.weights, a.data, a.category, a.limit)
    for k, v in res.items():
        print(f"{k}: mean IoU {np.mean(v):.4f}, min {np.min(v):.4f} over {len(v)} meshes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
