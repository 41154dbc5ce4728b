"""Compare the model tensors of two training runs, tensor by tensor (the reproduction check):

    python scripts/same_weights.py runs/airplane_v5/model.pt runs/airplane_v6b/model.pt [--only s2d_first.]
    python scripts/same_weights.py --chain runs/grid64s runs/grid64s_r
    python scripts/same_weights.py runs/s2d_from_v6/model.pt assets/weights/airplane.pt --only s2d_

Either file may be a weights bundle (export-weights): the other then goes through the bundle's storage first
(model.weights.bundle_tensors: fp16, and int8 with an fp32 scale per output channel for the large kernels),
and the stored tensors are compared, an int8 tensor as its two parts NAME#q and NAME#scale. The scale is the
channel's largest |weight| / 127 in fp32, so a run that drifted even slightly shows there.

With --chain, A and B are the run prefixes of two runs of a chained script (scripts/retrain_grid.sh makes
PREFIX_g32, PREFIX_g64a, ..., PREFIX_agg2): every stage folder A_<stage> with a model.pt is compared with
B_<stage>, a line a stage with both runs' steps and stage times; a stage B has not reached, or is still training
(fewer steps in its last checkpoint), says so and does not count as a difference.

Otherwise it prints how many of the tensors are bit-for-bit equal, the largest absolute difference (inf where
shapes or dtypes differ), and the tensors that differ (at most 10); exits 1 when any tensor differs or the key sets do not
match, so a script can chain on it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from model.trainutil import load_checkpoint  # noqa: E402
from model.weights import KIND, bundle_tensors  # noqa: E402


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


def _seconds(ck: dict, run: Path) -> str:
    """A stage's training seconds: from the checkpoint, or (older checkpoints) its CSV logs, whose seconds
    column then started again from 0 at each resume (the segments are added)."""
    if ck.get("stage_seconds"):
        return f"{sum(ck['stage_seconds'].values()):.0f}"
    total, found = 0.0, False
    try:
        for f in run.glob("*.csv"):
            prev = 0.0
            for line in f.read_text().split()[1:]:
                t = float(line.split(",")[1])
                total, prev = total + (prev if t < prev else 0.0), t
            total, found = total + prev, True
    except (OSError, ValueError, IndexError):
        return "?"
    return f"{total:.0f}" if found else "?"


def _chain(a: Path, b: Path, tensors) -> int:
    runs = [d for d in a.parent.glob(a.name + "_*") if (d / "model.pt").exists()]
    runs = [d for d in runs if "_" not in d.name[len(a.name) + 1:]]  # B's folders when B is A_r: not stages
    stages = [d.name[len(a.name) + 1:] for d in sorted(runs, key=lambda d: (d / "model.pt").stat().st_mtime)]
    if not stages:
        print(f"no stage folders {a}_<stage>/model.pt")
        return 1
    bad = 0
    for s in stages:
        pa, pb = a.parent / f"{a.name}_{s}" / "model.pt", b.parent / f"{b.name}_{s}" / "model.pt"
        if not pb.exists():
            print(f"{s}: {pb} not there yet")
            continue
        ca, cb = (load_checkpoint(p, map_location="cpu") for p in (pa, pb))
        r = compare(tensors(ca), tensors(cb))
        secs = [_seconds(ck, p.parent) for ck, p in ((ca, pa), (cb, pb))]
        steps = [dict(ck.get("stage_steps", {})) for ck in (ca, cb)]
        same = not r["differ"] and not r["only_a"] and not r["only_b"]
        partial = steps[0] != steps[1]
        print(f"{s}: {r['equal']}/{r['n']} tensors bit-for-bit equal; max |difference| {r['max_abs']:.3g}; "
              f"steps {steps[0]} / {steps[1]}; {secs[0]} s / {secs[1]} s"
              + (" (B still training)" if partial else ""))
        bad += not same and not partial
    return 1 if bad else 0


def _flat(plain: dict, quantized: dict) -> dict:
    """A bundle's two tensor dicts as one: NAME for fp16 (and non-float) tensors, NAME#q and NAME#scale for
    int8 ones."""
    out = dict(plain)
    for k, e in quantized.items():
        out[f"{k}#q"], out[f"{k}#scale"] = e["q"], e["scale"]
    return out


def _stored(sd: dict, quantized: bool) -> dict:
    """A state dict as a bundle stores it, flat (``_flat``)."""
    return _flat(*bundle_tensors(sd, quantized))


def _read(path: Path) -> tuple[dict, bool | None]:
    """``(state dict, quantized)``: a checkpoint's model tensors (quantized None), or a bundle's stored ones
    (flat, as ``_stored`` names them; quantized whether it has int8 tensors, format 2)."""
    raw = torch.load(path, map_location="cpu", weights_only=True) if path.exists() else None
    if isinstance(raw, dict) and raw.get("kind") == KIND:
        return _flat(raw["state_dict"], raw.get("quantized") or {}), bool(raw.get("quantized"))
    return load_checkpoint(path, map_location="cpu")["model"], None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", type=Path, help="a run's model.pt (training checkpoint) or a weights bundle, or with "
                                         "--chain a run prefix")
    p.add_argument("b", type=Path)
    p.add_argument("--chain", action="store_true", help="A and B are run prefixes: compare every stage")
    p.add_argument("--only", action="append", default=[], metavar="PREFIX",
                   help="compare only the tensors whose names start with PREFIX (repeatable), "
                        "e.g. s2d_first. while a run is still in its later stages")
    args = p.parse_args(argv)

    def tensors(ck):
        sd = ck["model"]
        return {k: v for k, v in sd.items() if not args.only or any(k.startswith(o) for o in args.only)}

    if args.chain:
        return _chain(args.a, args.b, tensors)

    (sa, qa), (sb, qb) = _read(args.a), _read(args.b)
    if (qa is None) != (qb is None):  # a checkpoint against a bundle: the checkpoint as the bundle stores it
        sa, sb = (_stored(sa, qb) if qa is None else sa), (_stored(sb, qa) if qb is None else sb)
    elif qa is not None and qa != qb:
        print("one bundle has int8 tensors (format 2), the other not: compare them with a checkpoint instead")
        return 1
    r = compare(*(tensors({"model": sd}) for sd in (sa, sb)))
    stored = "" if qa is None and qb is None else " (as a bundle stores them: int8 tensors as NAME#q, NAME#scale)"
    print(f"{r['equal']}/{r['n']} tensors bit-for-bit equal{stored}; max |difference| {r['max_abs']:.3g}")
    for k in r["differ"][:10]:
        print("  differs:", k)
    for side in ("only_a", "only_b"):
        if r[side]:
            print(f"  {side}: {len(r[side])} tensors, e.g. {r[side][0]}")
    return 0 if not r["differ"] and not r["only_a"] and not r["only_b"] else 1


if __name__ == "__main__":
    sys.exit(main())
