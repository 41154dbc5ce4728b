"""Sketch2Depth's BatchNorm statistics: hard-mask IoU with the true silhouette on the first
protocol view of the first N test shapes, in eval mode (running statistics, as inference runs
it), in train mode (batch statistics over those N views) and in eval mode after
``train.recalibrate_batchnorm`` over 100 training batches of 4.

    .venv/bin/python scripts/bn_check.py RUN_OR_BUNDLE CATEGORY TRAIN_DATA TEST_DATA [N [OUT.pt]]

With OUT.pt, also recalibrates t* (on simulated reference depths, as its training stage does) and
writes the model with both recalibrated Sketch2Depth nets as a weights bundle (an experiment: the
later stages were trained on the old statistics).
"""

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    from torch.utils.data import DataLoader

    from model.cameras import BG_DEPTH
    from model.data import store
    from model.data.dataset import SketchViews
    from model.evaluate import VIEWS, protocol_views
    from model.metrics import mask_iou
    from model.nets import build_model
    from model.nets.config import NetConfig
    from model.train import calibrate_sketch2depth, read_weights
    from model.weights import save_bundle

    src, _cat, train_data, test_data = sys.argv[1:5]
    n = int(sys.argv[5]) if len(sys.argv) > 5 else 8
    torch.set_num_threads(1)
    state, net = read_weights(src)
    model = build_model(NetConfig.from_dict(net))
    model.load_state_dict(state)
    s2d = model.s2d_first
    sk, gt, views = [], [], []
    for sid in store.read_split(Path(test_data), "test")[:n]:
        st, vi = store.Views(Path(test_data), sid), protocol_views(sid, 1)[0]
        sk.append(st.sketch(vi))
        gt.append(st.depth(vi) < BG_DEPTH)
        views.append(VIEWS[vi])
    S, G = torch.from_numpy(np.stack(sk))[:, None], np.stack(gt)

    def iou(mode):
        getattr(s2d, mode)()
        with torch.no_grad():
            fp = model.depth(S, views, hard=True)[:, 0].numpy() < BG_DEPTH
        return mask_iou(fp, G), float(fp.mean())

    for label, mode in (("eval mode (running statistics)", "eval"), ("train mode (batch statistics)", "train")):
        print(f"{label}: hard-mask IoU %.3f, predicted foreground %.3f of the image" % iou(mode))
    loader = DataLoader(SketchViews(train_data, "train"), batch_size=4, shuffle=True,
                        generator=torch.Generator().manual_seed(0))
    cpu = torch.device("cpu")
    calibrate_sketch2depth(model, "s2d", loader, 100, cpu, bf16=False)
    print("eval mode after recalibration over 100 batches: hard-mask IoU %.3f, predicted foreground %.3f" % iou("eval"))
    print(f"(true foreground {G.mean():.3f} of the image)")
    if len(sys.argv) > 6:
        calibrate_sketch2depth(model, "s2d_ref", loader, 100, cpu, bf16=False, seed=1)
        out = save_bundle(sys.argv[6], model.state_dict(), net,
                          {"data": f"{src} with Sketch2Depth BatchNorm statistics recalibrated (scripts/bn_check.py)"})
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
