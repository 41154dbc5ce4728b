"""How mirror symmetric the shapes are about x = 0: each reference mesh's inside against its own mirror image.

    .venv/bin/python scripts/mirror_check.py data/realval_chair data/realval_airplane [--split test] [--points 50000]

For every shape of each data folder's split it prints the volume IoU of the mesh with itself mirrored
(x -> -x) on uniform points of the unit cube (1.0: symmetric), then the folder's minimum, median and
maximum (``model.metrics.mirror_iou``): how far the prior of ``Session.mirror`` (the app's Mirror
setting) holds for those shapes.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main(argv=None) -> int:
    from model.data import store
    from model.metrics import mirror_iou

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", nargs="+", type=Path, help="data folders (data build / data import)")
    ap.add_argument("--split", default="test")
    ap.add_argument("--points", type=int, default=50_000)
    args = ap.parse_args(argv)
    for d in args.data:
        ids = store.read_split(d, args.split)
        if not ids:
            print(f"{d}: no shapes in the {args.split} split", file=sys.stderr)
            return 2
        vals = []
        for sid in ids:
            vals.append(mirror_iou(store.load_mesh(d, sid), args.points))
            print(f"{d.name} {sid}: mirror IoU {vals[-1]:.3f}")
        print(f"{d}: {len(vals)} shapes, mirror IoU min {min(vals):.3f}, median {np.median(vals):.3f}, "
              f"max {max(vals):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
