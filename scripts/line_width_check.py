"""Line width check: how the bundled models respond to the width of the strokes the app sends.

    .venv/bin/python scripts/line_width_check.py

For the first 8 test shapes of data/animal and data/chair_test, at the protocol's first view: the
stored training-style sketch, and the same sketch traced into pen strokes
(model.lines.stroke_polylines) and rasterized by the app's own drawing model (app.sketch) at
1 px and at 2 px; prints the mean single-view IoU of each (30k points).
"""

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    from app.sketch import Sketch, Stroke, Tool
    from model.cameras import training_views
    from model.data import store
    from model.evaluate import protocol_views
    from model.lines import stroke_polylines
    from model.metrics import volume_iou
    from model.session import Session

    torch.set_num_threads(1)
    views = training_views()
    for cat, data in (("animal", "data/animal"), ("chair", "data/chair_test")):
        session = Session(cat, resolution=128)
        res = {"stored": [], "1 px": [], "2 px": []}
        for sid in store.read_split(Path(data), "test")[:8]:
            vi = protocol_views(sid, 1)[0]
            gt = store.load_mesh(Path(data), sid)
            stored = store.Views(Path(data), sid).sketch(vi)
            images = {"stored": stored}
            for px in (1, 2):
                sk = Sketch()
                for poly in stroke_polylines(stored):
                    sk = sk.add(Stroke(Tool.PEN, tuple(map(tuple, poly)), px / 256))
                images[f"{px} px"] = sk.raster()
            for key, img in images.items():
                session.reset()
                res[key].append(volume_iou(session.generate(img, views[vi]).mesh, gt, 30000, 0))
        print(cat, {k: round(float(np.mean(v)), 3) for k, v in res.items()}, flush=True)


if __name__ == "__main__":
    main()
