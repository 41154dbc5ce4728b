"""Evaluation with the paper's protocol and metrics (Sec. 5; Tables 1-5).

``ga-sketching eval --category C --data DIR --views 1,2,3 --variant V --json OUT [--limit N]``

* ``--data DIR`` evaluates DIR's test split (a folder made by ``data import`` is all test split
  unless its ``--split`` said otherwise).
* Views: the first from an informative viewpoint (elevation 15 or 30, azimuth not a multiple of
  90), later ones anywhere on the 120-view grid; drawn from a seed and the shape id, so every
  variant sees exactly the same views. ``--first-view AZ,EL`` fixes the first view instead (the
  28-viewpoint single-view table).
* Sketches are the stored training-style sketches of those views (``views.npz``).
* Multi-view reconstruction runs the app's own loop (``model.session.Session``): later views use
  t* with the depth rendered from the current shape, exactly as in the app.
* Metrics (``model.metrics``): IoU on 100k uniform points, Chamfer-L2 on 100k surface samples
  (reported x 10^-3), normal consistency.

Variants: ours, no-dp, avg, updater (``GASketch`` configs), pifu (``PIFuNet``), visual-hull
(carved from the sketches' filled outlines; no weights).

Point-cloud completion (paper Sec. 6.1), ``ga-sketching eval-completion --category C --data DIR
--weights W --views 1,2 --json OUT [--scan-views 1,2] [--limit N]`` (``evaluate_completion``):
the same protocol views and sketches, and per shape one simulated partial cloud
(``pointcloud.simulate_scan`` of the stored depth maps of 1-2 other grid views, noise 0.005,
holes; seeded by the shape id and ``--seed``), scored in three modes with completion weights:
``sketch+cloud``, ``sketch`` (no cloud) and ``cloud`` (blank sketches at the same views).
"""

from __future__ import annotations

import json
import logging
import time
import zlib
from pathlib import Path

import numpy as np
import torch

from .cameras import View, mirror_image, training_views
from .data import store
from .data.dataset import first_view_candidates
from .extract import DEFAULT_RULE, LEGACY_RULE, Extractor, check_mirror
from .metrics import evaluate_mesh

log = logging.getLogger(__name__)

VARIANTS = ("ours", "no-dp", "avg", "updater", "pifu", "visual-hull")
VIEWS = training_views()


PROTOCOL_DRAW = 3
"""Views drawn in one go by ``protocol_views``: the first three views of a shape are those of a
3-view draw (what the published ``--views 1,2,3`` runs used), any later ones follow in a fixed
order after them."""


def protocol_views(shape_id: str, n: int, seed: int = 0, first: View | None = None) -> list[int]:
    """The first ``n`` view indices of one shape: first informative (or ``first``), the rest
    random, all distinct; a function of (shape id, seed) only, and the first k of them the same
    for every ``n`` >= k (a ``--views 1,2`` run sees the 2 views of a ``--views 1,2,3`` run)."""
    from .cameras import view_index

    check_view_counts([n])
    rng = np.random.default_rng([seed, zlib.crc32(shape_id.encode())])
    f = view_index(first) if first is not None else int(rng.choice(first_view_candidates()))
    others = [i for i in range(len(VIEWS)) if i != f]
    # always draw PROTOCOL_DRAW - 1 (numpy's draw of k distinct items is no prefix of a draw of k + 1)
    rest = [int(i) for i in rng.choice(others, PROTOCOL_DRAW - 1, replace=False)]
    rest += [int(i) for i in rng.permutation([i for i in others if i not in rest])]
    return [f] + rest[: n - 1]


def check_view_counts(views) -> None:
    """A ``ValueError`` unless every view count is 1 .. the grid's 120 views (each shape's views
    are distinct grid views)."""
    if any(not 1 <= int(k) <= len(VIEWS) for k in views):
        raise ValueError(f"view counts must be 1 to {len(VIEWS)} (the grid's views), got {','.join(map(str, views))}")


class Reconstructor:
    """Turns the first k sketches of a shape into a mesh, one added view at a time."""

    def reset(self) -> None: ...

    def set_points(self, points) -> None:
        """Condition the following views on a point cloud (completion models only)."""
        raise ValueError(f"{type(self).__name__} does not take a point cloud")

    def add_view(self, sketch: np.ndarray, view: View):
        raise NotImplementedError


class SessionReconstructor(Reconstructor):
    """The app's loop: ``Session.generate`` per view (t, then t* with rendered reference depth)."""

    def __init__(self, category, model, device, resolution=128):
        from .session import Session

        self.session = Session(category, model=model, device=device, resolution=resolution)

    def reset(self):
        self.session.reset()

    def set_points(self, points):
        self.session.set_points(points)

    def add_view(self, sketch, view):
        return self.session.generate(sketch, view).mesh


class _CarvingReconstructor(Reconstructor):
    """Keeps every sketch so far; each added view re-extracts ``occupancy`` of all of them with
    ``rule`` (the app's ``DEFAULT_RULE`` for a learned field, as ``Session`` extracts ours).
    ``mirror`` ("mean" or None, as ``Session.mirror``): the field made mirror symmetric about
    x = 0 as the session's extraction makes it (``Extractor(mirror=...)``), where
    ``mirror_in_extraction``; otherwise ``occupancy`` is symmetric itself."""

    rule = DEFAULT_RULE
    mirror_in_extraction = True

    def __init__(self, resolution=128):
        self.res = resolution
        self.mirror: str | None = None
        self.reset()

    def reset(self):
        self.sketches, self.views = [], []

    def occupancy(self):
        """A function (N, 3) points -> (N,) float32 occupancy of the views so far."""
        raise NotImplementedError

    def add_view(self, sketch, view):
        self.sketches.append(sketch)
        self.views.append(view)
        ex = Extractor(self.occupancy(), mirror=self.mirror if self.mirror_in_extraction else None)
        return ex.mesh(ex.extract(self.res, self.rule))


class PIFuReconstructor(_CarvingReconstructor):
    """PIFu: all views so far encoded and average-pooled inside the MLP; coarse-to-fine
    extraction of its occupancy."""

    def __init__(self, model, device, resolution=128):
        self.model, self.device = model, device
        super().__init__(resolution)

    def occupancy(self):
        from .nets.common import as_cameras, autocast_context

        img = torch.from_numpy(np.stack(self.sketches)).float()[None, :, None].to(self.device)
        cams = [as_cameras([v], self.device) for v in self.views]
        with torch.inference_mode(), autocast_context(self.device):
            state = self.model.encode(img, cams)

        def occ(p):
            with torch.inference_mode(), autocast_context(self.device):
                t = torch.from_numpy(p).to(self.device)[None]
                return torch.sigmoid(self.model.decode(state, t))[0].float().cpu().numpy()

        return occ


class VisualHullReconstructor(_CarvingReconstructor):
    """Non-learned: the intersection of the sketches' filled outlines, extracted at 128^3. Its
    field is binary (no near misses to find), where ``LEGACY_RULE``'s 32^3 base gives the dense
    result (BENCHMARKS.md)."""

    rule = LEGACY_RULE
    mirror_in_extraction = False  # the carving below is symmetric already

    def occupancy(self):
        from .nets.baselines import visual_hull_points

        sketches, views = list(self.sketches), list(self.views)
        if self.mirror is not None:
            # symmetric carving: each sketch also carves as seen in the mirror (view (-az, el), the
            # image flipped left to right, as Session's mirrored edit sees it), so the hull is its
            # own mirror image without a field mean (which on a binary field would sit at the level)
            sketches += [mirror_image(sk) for sk in self.sketches]
            views += [v.mirrored() for v in self.views]
        return lambda p: visual_hull_points(sketches, views, p).astype(np.float32)


def make_reconstructor(variant: str, category: str, weights: str | None, device, resolution=128) -> Reconstructor:
    if variant == "visual-hull":
        return VisualHullReconstructor(resolution)
    from .weights import load_model, weights_path

    path = weights or str(weights_path(category) if variant == "ours" else "")
    if not path:
        raise ValueError(f"variant {variant!r} needs --weights (a bundle trained for it)")
    model, _ = load_model(path, device)
    got = model.cfg.variant if hasattr(model, "cfg") else "pifu"
    if variant == "pifu":
        if got != "pifu" and model.__class__.__name__ != "PIFuNet":
            raise ValueError(f"{path} holds a {got!r} model, not pifu")
        return PIFuReconstructor(model, device, resolution)
    if variant == "avg" and got == "ours":
        # Ours-AVG shares the lifting encoder and IF-Net of ours (paper Sec. 5.3): swap agg
        from .nets.baselines import MeanAggregator

        model.agg = MeanAggregator()
        model.cfg = model.cfg.replace(variant="avg")
        got = "avg"
    if got != variant:
        raise ValueError(f"{path} holds a {got!r} model, not {variant!r}")
    return SessionReconstructor(category, model, device, resolution)


def shape_subtype(data: Path, shape_id: str) -> str | None:
    """The generator sub-type in a shape's ``info.json`` (None for imported shapes, which have none)."""
    info = store.shape_dir(data, shape_id) / "info.json"
    return store.read_json(info).get("subtype") if info.exists() else None


def split_ids(category: str, data: Path, split: str = "test", limit: int | None = None,
              subtype: str | None = None, ids: list[str] | None = None) -> list[str]:
    """The shape ids of ``data``'s ``split`` (the first ``limit``), checking the category;
    ``subtype``: only the shapes whose ``info.json`` names that generator sub-type; ``ids``: only
    these shapes (each must be in the split), in the split's order."""
    data = Path(data)
    meta = store.read_json(data / "meta.json")
    if meta.get("category") != category:
        raise ValueError(f"{data} holds {meta.get('category')!r} shapes, not {category!r}")
    out = store.read_split(data, split)
    if not out:
        raise ValueError(f"{data} has no shapes in its {split} split")
    if ids:
        keep = set(ids)
        missing = sorted(keep - set(out))
        if missing:
            raise ValueError(f"not in {data}'s {split} split: {', '.join(missing)}")
        out = [sid for sid in out if sid in keep]
    if subtype is not None:
        out = [sid for sid in out if shape_subtype(data, sid) == subtype]
        if not out:
            raise ValueError(f"{data}'s {split} split has no {subtype!r} shapes")
    return out[:limit] if limit else out


def score_views(rec: Reconstructor, sketches, vis, views, ref, n_metric: int, seed: int, points=None) -> dict:
    """Reset ``rec`` (and give it ``points``, if any), add the sketches at the grid views ``vis``
    one at a time, and score the meshes after the view counts in ``views`` against ``ref``:
    ``{"k": {"iou", "cd", "nc"}}`` (``metrics.evaluate_mesh``)."""
    rec.reset()
    if points is not None:
        rec.set_points(points)
    out = {}
    for k in range(1, max(views) + 1):
        mesh = rec.add_view(sketches[k - 1], VIEWS[vis[k - 1]])
        if k in views:
            out[str(k)] = evaluate_mesh(mesh, ref, n_metric, seed)
    return out


def first_view_depth_check(rec: Reconstructor, sketch: np.ndarray, view: View, gt_depth: np.ndarray) -> dict | None:
    """How Sketch2Depth t does on the first view (``None`` for variants without it): the IoU of
    its hard foreground mask (as inference uses it) with the true silhouette and the mean
    |D - depth| where both are foreground (None where they never are), and, as a yardstick, the
    error of the best constant depth there (the true mean). A mask IoU near 0 means the lifting
    gets no depth at all (the bug of the v2 bundles, which this check would have caught); a depth
    error near the constant's means t has learnt the silhouette but hardly any depth."""
    model = getattr(getattr(rec, "session", None), "model", None)
    if model is None or not getattr(model.cfg, "uses_depth", False):
        return None
    from .nets.common import autocast_context

    dev = next(model.parameters()).device
    with torch.inference_mode(), autocast_context(dev, model.cfg.bf16):
        s = torch.from_numpy(np.asarray(sketch, np.float32)).to(dev)[None, None]
        d = model.depth(s, [view], hard=True)[0, 0].float().cpu().numpy()
    return depth_scores(d, gt_depth)


def depth_scores(d: np.ndarray, gt_depth: np.ndarray) -> dict:
    """A depth map ``d`` against the true one (background ``BG_DEPTH`` in both): the IoU of
    their foregrounds, the mean |d - depth| where both are foreground, and the same for the
    best constant depth there (the true mean); the errors are None where no pixel is in both."""
    from .cameras import BG_DEPTH
    from .metrics import mask_iou

    fp, fg = d < BG_DEPTH, gt_depth < BG_DEPTH
    both = fp & fg
    gt = gt_depth[both]
    return {"mask_iou": mask_iou(fp, fg),
            "depth_l1": float(np.abs(d[both] - gt).mean()) if both.any() else None,
            "constant_l1": float(np.abs(gt.mean() - gt).mean()) if both.any() else None}


def _summarise_depth_checks(out: dict) -> None:
    """Set ``out["s2d_first_view"]`` to the means of its shapes' first-view Sketch2Depth checks."""
    checks = [r["s2d_first_view"] for r in out["per_shape"] if "s2d_first_view" in r]
    if checks:
        l1 = [c["depth_l1"] for c in checks if c["depth_l1"] is not None]
        const = [c["constant_l1"] for c in checks if c["constant_l1"] is not None]
        out["s2d_first_view"] = {"mask_iou": float(np.mean([c["mask_iou"] for c in checks])),
                                 "depth_l1": float(np.mean(l1)) if l1 else None,
                                 "constant_l1": float(np.mean(const)) if const else None}


MERGE_KEYS = ("category", "variant", "data", "split", "seed", "first_view", "later_depth", "subset", "mirror",
              "weights", "limit", "metric_points", "resolution")
"""What the shards of one evaluation must share (files written before "weights", "limit",
"metric_points" and "resolution" were recorded lack them, and merge only with each other)."""


def merge_results(parts: list[dict], order: list[str] | None = None) -> dict:
    """Join the JSON results of ``eval --shard 1/N`` ... ``N/N`` into the result of the whole run:
    the same settings, every shard once, no shape twice; shapes in ``order`` (the split's ids),
    else in shard order."""
    if not parts:
        raise ValueError("nothing to merge")
    for key in MERGE_KEYS:
        vals = {json.dumps(p.get(key)) for p in parts}
        if len(vals) > 1:
            raise ValueError(f"the files differ in {key!r}: {sorted(vals)}")
    shards = [tuple(p.get("shard") or ()) for p in parts]
    if any(len(s) != 2 for s in shards):
        raise ValueError("every file must come from eval --shard K/N")
    n = {s[1] for s in shards}
    if len(n) > 1 or sorted(s[0] for s in shards) != list(range(1, shards[0][1] + 1)):
        raise ValueError(f"need shards 1..N of one N exactly once, got {sorted(shards)}")
    views = {tuple(sorted(p["views"], key=int)) for p in parts}
    if len(views) > 1:
        raise ValueError(f"the files score different view counts: {sorted(views)}")
    rows = [r for p in sorted(parts, key=lambda p: p["shard"][0]) for r in p["per_shape"]]
    ids = [r["id"] for r in rows]
    if len(set(ids)) != len(ids):
        raise ValueError("a shape is in more than one file")
    if order is not None:
        rank = {sid: i for i, sid in enumerate(order)}
        rows.sort(key=lambda r: rank.get(r["id"], len(rank)))
    out = {key: parts[0].get(key) for key in ("category", "variant")}
    out.update(n_shapes=len(rows), views=mean_scores(rows, sorted(int(k) for k in parts[0]["views"])))
    out.update({key: parts[0].get(key) for key in MERGE_KEYS[2:]})
    out.update(seconds=round(sum(p.get("seconds", 0.0) for p in parts), 1), per_shape=rows,
               merged_from=len(parts))
    _summarise_depth_checks(out)
    return out


def mean_scores(rows: list[dict], views) -> dict:
    """``{"k": {metric: mean}}`` over per-shape ``score_views`` results."""
    return {str(k): {m: float(np.mean([r[str(k)][m] for r in rows])) for m in ("iou", "cd", "nc")} for k in views}


def split_by_subtype(res: dict, data: Path | str | None = None) -> list[dict]:
    """An eval result split by the shapes' generator sub-type (``info.json`` "subtype" under
    ``data``/shapes/, by default the result's own ``data``; imported shapes have none and count
    as "-"): one result-like dict per sub-type, ``{"variant": "VARIANT: SUBTYPE", "n_shapes",
    "views"}``, in order of first appearance, means over that sub-type's shapes only."""
    rows = res.get("per_shape")
    if not rows:
        raise ValueError(f"the {res.get('variant')} result has no per-shape scores to split")
    root = Path(data if data is not None else res.get("data") or ".")
    if not (root / "shapes").is_dir():
        raise ValueError(f"{root} has no shapes/ folder: give the dataset the result was measured on")
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(shape_subtype(root, r["id"]) or "-", []).append(r)
    views = sorted(res["views"], key=int)
    return [{"variant": f"{res['variant']}: {sub}", "n_shapes": len(g), "views": mean_scores(g, views)}
            for sub, g in groups.items()]


def evaluate(category: str, data: Path, variant: str, views=(1, 2, 3), limit: int | None = None,
             weights: str | None = None, device=None, seed: int = 0, n_metric: int = 100_000,
             first_view: View | None = None, resolution: int = 128, split: str = "test",
             later_depth: str | None = None, shard: tuple[int, int] | None = None,
             subtype: str | None = None, ids: list[str] | None = None, sketch_transform=None,
             mirror: str | None = None) -> dict:
    """Run the protocol on ``data``'s ``split`` (``subtype``, ``ids``: a subset, ``split_ids``;
    recorded as "subset"); returns the JSON-able result. ``sketch_transform``: a function
    ``(256, 256) float32 -> (256, 256) float32`` applied to every stored sketch before the model
    sees it (e.g. the stored sketches redrawn as the app's pen strokes:
    ``scripts/line_width_check.py``), or None. ``later_depth``:
    how Sketch2Depth reads the later views (``Session.later_depth``; depth variants only;
    None: the weights' own). ``shard`` (K, N): only every N-th shape from the K-th (1-based), so
    that N processes can share the cores; ``merge_results`` joins their files. ``mirror``: the
    session's ``Session.mirror`` (mirror symmetry about x = 0, the app's setting), for pifu the
    same extraction of its field, for the visual hull carving with every sketch's mirror image
    too (``VisualHullReconstructor``); None, the paper's method."""
    from .config import resolve_device

    data = Path(data)
    subset = {k: v for k, v in (("subtype", subtype), ("ids", list(ids) if ids else None)) if v}
    views = sorted({int(k) for k in views})  # 3,1 or 1,1 as given: one score per count, in order
    check_view_counts(views)
    ids = split_ids(category, data, split, limit, subtype, ids)
    if shard is not None:
        k, n = shard
        if not 1 <= k <= n:
            raise ValueError(f"shard K/N needs 1 <= K <= N, got {k}/{n}")
        ids = ids[k - 1::n]
        if not ids:
            raise ValueError(f"shard {k}/{n} of {data}'s {split} split holds no shape")
    dev = resolve_device(device)
    rec = make_reconstructor(variant, category, weights, dev, resolution)
    used_weights = None
    if variant != "visual-hull":
        from .weights import weights_path

        used_weights = str(weights) if weights else str(weights_path(category))
    session = getattr(rec, "session", None)
    uses_depth = session is not None and getattr(session.model.cfg, "uses_depth", False)
    if later_depth is not None:
        if not uses_depth:
            raise ValueError(f"later_depth {later_depth!r} needs a variant with Sketch2Depth, not {variant!r}")
        session.later_depth = later_depth
    if mirror is not None:
        if session is not None:
            session.mirror = mirror
        else:  # pifu, visual-hull
            rec.mirror = check_mirror(mirror)
    max_v = max(views)
    per_shape = []
    t0 = time.time()
    for sid in ids:
        ref = store.load_mesh(data, sid)
        stored = store.Views(data, sid)
        vis = protocol_views(sid, max_v, seed, first_view)
        row = {"id": sid, "views": [VIEWS[i].as_tuple() for i in vis]}
        sketches = [stored.sketch(i) for i in vis]
        if sketch_transform is not None:
            sketches = [np.asarray(sketch_transform(sk), np.float32) for sk in sketches]
        row.update(score_views(rec, sketches, vis, views, ref, n_metric, seed))
        check = first_view_depth_check(rec, sketches[0], VIEWS[vis[0]], stored.depth(vis[0]))
        if check is not None:
            row["s2d_first_view"] = check
        per_shape.append(row)
        log.info("%s %s: %s", variant, sid, {k: v for k, v in row.items() if k not in ("id", "views")})
    out = {
        "category": category,
        "variant": variant,
        "n_shapes": len(ids),
        "views": mean_scores(per_shape, views),
        "data": str(data),
        "split": split,
        "seed": seed,
        "first_view": first_view.as_tuple() if first_view else None,
        "later_depth": session.later_depth if uses_depth else None,
        "mirror": session.mirror if session is not None else getattr(rec, "mirror", None),
        "weights": used_weights,
        "limit": limit,
        "metric_points": n_metric,
        "resolution": resolution,
        "seconds": round(time.time() - t0, 1),
        "per_shape": per_shape,
    }
    if shard is not None:
        out["shard"] = list(shard)
    if subset:
        out["subset"] = subset
    _summarise_depth_checks(out)
    if "s2d_first_view" in out:
        if out["s2d_first_view"]["mask_iou"] < 0.1:
            log.warning("Sketch2Depth's foreground masks barely overlap the silhouettes (mean IoU %.3f): "
                        "the lifting gets (almost) no depth; check the weights", out["s2d_first_view"]["mask_iou"])
    return out


COMPLETION_MODES = ("sketch+cloud", "sketch", "cloud")
"""Modes of ``evaluate_completion``: sketches and the cloud, sketches only, the cloud only."""


def completion_scan(stored: store.Views, shape_id: str, vis, seed: int = 0, scan_views=(1, 2),
                    noise: float = 0.005) -> tuple[np.ndarray, list[int]]:
    """The simulated partial cloud of one shape for ``evaluate_completion``: ``simulate_scan`` of
    the stored depth maps of ``scan_views`` (inclusive range) grid views other than the sketch
    views ``vis``; a function of (shape id, seed) only. Returns (points, scan view indices)."""
    from .pointcloud import simulate_scan

    rng = np.random.default_rng([seed, zlib.crc32(shape_id.encode()), 1])
    n = int(rng.integers(scan_views[0], scan_views[1] + 1))
    scan = [int(i) for i in rng.choice([i for i in range(len(VIEWS)) if i not in vis], n, replace=False)]
    return simulate_scan([stored.depth(i) for i in scan], [VIEWS[i] for i in scan], rng, noise=noise), scan


def evaluate_completion(category: str, data: Path, weights: str, views=(1, 2), limit: int | None = None,
                        device=None, seed: int = 0, n_metric: int = 100_000, resolution: int = 128,
                        split: str = "test", scan_views=(1, 2), noise: float = 0.005) -> dict:
    """Sketch-guided point-cloud completion on ``data``'s ``split`` with completion weights
    (``lift_extra_channels = 1``): the protocol views and sketches of ``evaluate`` and one
    ``completion_scan`` per shape, in the three ``COMPLETION_MODES``; the JSON-able result."""
    from .cameras import IMG
    from .config import resolve_device
    from .session import NO_POINTS
    from .weights import load_model

    data = Path(data)
    views = sorted({int(k) for k in views})
    check_view_counts(views)
    ids = split_ids(category, data, split, limit)
    dev = resolve_device(device)
    model, _ = load_model(weights, dev)
    if getattr(getattr(model, "cfg", None), "lift_extra_channels", 0) != 1:
        raise ValueError(f"{weights}: {NO_POINTS}")
    rec = SessionReconstructor(category, model, dev, resolution)
    max_v = max(views)
    blank = [np.zeros((IMG, IMG), np.float32)] * max_v
    per_shape = []
    t0 = time.time()
    for sid in ids:
        ref = store.load_mesh(data, sid)
        stored = store.Views(data, sid)
        vis = protocol_views(sid, max_v, seed)
        cloud, scan = completion_scan(stored, sid, vis, seed, scan_views, noise)
        sketches = [stored.sketch(i) for i in vis]
        row = {"id": sid, "views": [VIEWS[i].as_tuple() for i in vis],
               "scan_views": [VIEWS[i].as_tuple() for i in scan], "n_points": int(len(cloud))}
        for mode, sk, pts in (("sketch+cloud", sketches, cloud), ("sketch", sketches, None), ("cloud", blank, cloud)):
            row[mode] = score_views(rec, sk, vis, views, ref, n_metric, seed, pts)
        per_shape.append(row)
        log.info("completion %s: %s", sid, {m: row[m] for m in COMPLETION_MODES})
    return {
        "category": category,
        "variant": "completion",
        "n_shapes": len(ids),
        "modes": {m: mean_scores([r[m] for r in per_shape], views) for m in COMPLETION_MODES},
        "data": str(data),
        "split": split,
        "seed": seed,
        "weights": str(weights),
        "scan_views": list(scan_views),
        "noise": noise,
        "seconds": round(time.time() - t0, 1),
        "per_shape": per_shape,
    }


def format_row(res: dict, views: list[str] | None = None) -> str:
    """One markdown table row: variant, then IoU / CD x1e3 / NC per view count: those of ``views``
    (a file without one of them gets dashes, so rows of files with other view counts line up) or,
    by default, the file's own."""
    cells = [res["variant"]]
    for k in views if views is not None else sorted(res["views"], key=int):
        v = res["views"].get(k)
        cells += ["–"] * 3 if v is None else [f"{v['iou']:.3f}", f"{v['cd'] * 1e3:.3f}", f"{v['nc']:.3f}"]
    return "| " + " | ".join(cells) + " |"


def write_json(res: dict, path: str) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    store.atomic_write_bytes(p, json.dumps(res, indent=1).encode())


def first_view_grid(results: list[dict], metric: str = "iou") -> str:
    """Paper Table 1: single-view ``metric`` by first viewpoint, one markdown row per elevation
    and one column per azimuth, from eval results run with ``first_view`` fixed (views 1)."""
    cells: dict[tuple[float, float], float] = {}
    runs = {(r.get("category"), r.get("variant")) for r in results}
    if len(runs) > 1:
        raise ValueError(f"one grid is one variant's runs, got {', '.join(sorted(f'{c} {v}' for c, v in runs))}")
    for r in results:
        if not r.get("first_view"):
            raise ValueError(f"{r.get('variant')} result on {r.get('data')} was not run with a fixed first view")
        az, el = (float(x) for x in r["first_view"][:2])
        if "1" not in r["views"]:
            raise ValueError(f"{r.get('variant')} result at first view {az:g}, {el:g} has no 1-view scores "
                             f"(views {','.join(r['views'])}; the grid needs eval --views 1)")
        if (el, az) in cells:
            raise ValueError(f"two results at first view {az:g}, {el:g}: give one file per viewpoint")
        v = r["views"]["1"][metric]
        cells[(el, az)] = v * 1e3 if metric == "cd" else v
    els = sorted({e for e, _ in cells})
    azs = sorted({a for _, a in cells})
    head = "| elevation \\ azimuth | " + " | ".join(f"{a:g}°" for a in azs) + " | mean |"
    rows = [head, "|---|" + "---|" * (len(azs) + 1)]
    for e in els:
        vals = [cells.get((e, a)) for a in azs]
        got = [v for v in vals if v is not None]
        rows.append(f"| {e:g}° | " + " | ".join("–" if v is None else f"{v:.3f}" for v in vals)
                    + f" | {np.mean(got):.3f} |")
    return "\n".join(rows)


def paired_difference(a: dict, b: dict) -> dict:
    """Paired comparison of two ``evaluate`` results on the shapes both hold: per view count and
    metric, the mean of B - A, its standard error, a 95 % interval (normal approximation) and
    whether the difference is within noise (|mean| <= 1.96 SE): ``{k: {metric: {"mean", "se",
    "lo", "hi", "within_noise", "n"}}}``, for the view counts both results hold (a 1-view run
    against a 1/2/3-view one compares 1 view)."""
    rows_a = {r["id"]: r for r in a["per_shape"]}
    common = [r for r in b["per_shape"] if r["id"] in rows_a]
    out = {}
    for k in sorted(set(b["views"]) & set(a["views"]), key=int):
        out[k] = {}
        for m in ("iou", "cd", "nc"):
            d = np.array([r[k][m] - rows_a[r["id"]][k][m] for r in common if k in r and k in rows_a[r["id"]]])
            n = len(d)
            mean = float(d.mean()) if n else float("nan")
            se = float(d.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
            out[k][m] = {"mean": mean, "se": se, "lo": mean - 1.96 * se, "hi": mean + 1.96 * se,
                         "within_noise": bool(abs(mean) <= 1.96 * se), "n": n}
    return out

