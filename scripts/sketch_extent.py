"""How large and how centred the training sketches are: per category, over the first 60 shapes of
its dataset (data/CATEGORY, else data/CATEGORY_test) and 18 of their 120 views, the extent of each
sketch (the larger side of its ink's bounding box, a fraction of the 256-px image) and how far the
box's centre is from the image's (a fraction too). ``app.sketch.DRAWING_EXTENT`` holds the figures
this printed (the 1st percentile of the extent, the largest offset):

    .venv/bin/python scripts/sketch_extent.py [--shapes 60]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--shapes", type=int, default=60)
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from app.sketch import drawing_extent

    for cat in ("chair", "airplane", "animal"):
        dirs = sorted((ROOT / "data" / cat / "shapes").glob("*")) or sorted((ROOT / "data" / f"{cat}_test" / "shapes").glob("*"))
        side, off = [], []
        for d in dirs[: args.shapes]:
            sk = np.unpackbits(np.load(d / "views.npz")["sketch"], axis=-1)
            for i in range(0, len(sk), 7):
                if sk[i].any():
                    s, o = drawing_extent(sk[i])
                    side.append(s)
                    off.append(o)
        if not side:
            print(f"{cat}: no dataset (ga-sketching data build --category {cat} ...)")
            continue
        q = np.percentile(side, [1, 5, 50, 95, 100])
        print(f"{cat}: {len(side)} sketches; extent p1 {q[0]:.2f} p5 {q[1]:.2f} p50 {q[2]:.2f} p95 {q[3]:.2f} "
              f"max {q[4]:.2f}; centre offset p95 {np.percentile(off, 95):.3f} max {max(off):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
