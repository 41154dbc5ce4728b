"""Compare the model tensors of two training runs, tensor by tensor (the reproduction check):

    python scripts/same_weights.py runs/airplane_v5/model.pt runs/airplane_v6b/model.pt [--only s2d_first.]

Prints how many of the tensors are bit-for-bit equal, the largest absolute difference (inf where shapes or dtypes differ), and
the tensors that differ (at most 10); exits 1 when any tensor differs or the key sets do not
match, so a script can chain on it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from model.trainutil import load_checkpoint  # noqa: E402


def compare(a: dict, b: dict) -> dict:
    """``{"n", "equal", "max_abs", "differ": [names], "only_a": [...], "only_b": [...]}`` for two state dicts."""
    keys = sorted(set(a) & set(b))
    differ, max_abs = [], 0.0
    for k in keys:
        x, y = a[k], b[k]
        if x.shape != y.shape or x.dtype != y.dtype:
            differ.append(k)
            max_abs = float("inf")
            continue
        if not torch.equal(x, y):
            differ.append(k)
            max_abs = max(max_abs, float((x.double() - y.double()).abs().max()))
    return {"n": len(keys), "equal": len(keys) - len(differ), "max_abs": max_abs, "differ": differ,
            "only_a": sorted(set(a) - set(b)), "only_b": sorted(set(b) - set(a))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", type=Path, help="a run's model.pt (training checkpoint)")
    p.add_argument("b", type=Path)
    p.add_argument("--only", action="append", default=[], metavar="PREFIX",
                   help="compare only the tensors whose names start with PREFIX (repeatable), "
                        "e.g. s2d_first. while a run is still in its later stages")
    args = p.parse_args(argv)

    def tensors(path):
        sd = load_checkpoint(path, map_location="cpu")["model"]
        return {k: v for k, v in sd.items() if not args.only or any(k.startswith(o) for o in args.only)}

    r = compare(tensors(args.a), tensors(args.b))
    print(f"{r['equal']}/{r['n']} tensors bit-for-bit equal; max |difference| {r['max_abs']:.3g}")
    for k in r["differ"][:10]:
        print("  differs:", k)
    for side in ("only_a", "only_b"):
        if r[side]:
            print(f"  {side}: {len(r[side])} tensors, e.g. {r[side][0]}")
    return 0 if not r["differ"] and not r["only_a"] and not r["only_b"] else 1


if __name__ == "__main__":
    sys.exit(main())
