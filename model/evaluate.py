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
"""

from __future__ import annotations

import json
import logging
import time
import zlib
from pathlib import Path

import numpy as np
import torch

from .cameras import View, training_views
from .data import store
from .data.dataset import first_view_candidates
from .extract import Extractor
from .metrics import chamfer_nc, volume_iou

log = logging.getLogger(__name__)

VARIANTS = ("ours", "no-dp", "avg", "updater", "pifu", "visual-hull")
VIEWS = training_views()


def protocol_views(shape_id: str, n: int, seed: int = 0, first: View | None = None) -> list[int]:
    """The view indices of one shape: first informative (or ``first``), the rest random, all
    distinct; a function of (shape id, seed) only."""
    from .cameras import view_index

    rng = np.random.default_rng([seed, zlib.crc32(shape_id.encode())])
    f = view_index(first) if first is not None else int(rng.choice(first_view_candidates()))
    rest = rng.choice([i for i in range(len(VIEWS)) if i != f], n - 1, replace=False)
    return [f] + [int(i) for i in rest]


class Reconstructor:
    """Turns the first k sketches of a shape into a mesh, one added view at a time."""

    def reset(self) -> None: ...

    def add_view(self, sketch: np.ndarray, view: View):
        raise NotImplementedError


class SessionReconstructor(Reconstructor):
    """The app's loop: ``Session.generate`` per view (t, then t* with rendered reference depth)."""

    def __init__(self, category, model, device, resolution=128):
        from .session import Session

        self.session = Session(category, model=model, device=device, resolution=resolution)

    def reset(self):
        self.session.reset()

    def add_view(self, sketch, view):
        return self.session.generate(sketch, view).mesh


class _CarvingReconstructor(Reconstructor):
    """Keeps every sketch so far; each added view re-extracts ``occupancy`` of all of them."""

    def __init__(self, resolution=128):
        self.res = resolution
        self.reset()

    def reset(self):
        self.sketches, self.views = [], []

    def occupancy(self):
        """A function (N, 3) points -> (N,) float32 occupancy of the views so far."""
        raise NotImplementedError

    def add_view(self, sketch, view):
        self.sketches.append(sketch)
        self.views.append(view)
        ex = Extractor(self.occupancy())
        return ex.mesh(ex.coarse_to_fine(self.res))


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
    """Non-learned: the intersection of the sketches' filled outlines, extracted at 128^3."""

    def occupancy(self):
        from .nets.baselines import visual_hull_points

        return lambda p: visual_hull_points(self.sketches, self.views, p).astype(np.float32)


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


def evaluate(category: str, data: Path, variant: str, views=(1, 2, 3), limit: int | None = None,
             weights: str | None = None, device=None, seed: int = 0, n_metric: int = 100_000,
             first_view: View | None = None, resolution: int = 128, split: str = "test") -> dict:
    """Run the protocol on ``data``'s ``split``; returns the JSON-able result."""
    from .config import resolve_device

    data = Path(data)
    meta = store.read_json(data / "meta.json")
    if meta.get("category") != category:
        raise ValueError(f"{data} holds {meta.get('category')!r} shapes, not {category!r}")
    ids = store.read_split(data, split)
    if not ids:
        raise ValueError(f"{data} has no shapes in its {split} split")
    ids = ids[:limit] if limit else ids
    dev = resolve_device(device)
    rec = make_reconstructor(variant, category, weights, dev, resolution)
    max_v = max(views)
    per = {str(k): {"iou": [], "cd": [], "nc": []} for k in views}
    per_shape = []
    t0 = time.time()
    for sid in ids:
        ref = store.load_mesh(data, sid)
        stored = store.Views(data, sid)
        vis = protocol_views(sid, max_v, seed, first_view)
        rec.reset()
        row = {"id": sid, "views": [VIEWS[i].as_tuple() for i in vis]}
        for k in range(1, max_v + 1):
            mesh = rec.add_view(stored.sketch(vis[k - 1]), VIEWS[vis[k - 1]])
            if k in views:
                iou = volume_iou(mesh, ref, n_metric, seed)
                cd, nc = chamfer_nc(mesh, ref, n_metric, seed)
                for key, val in (("iou", iou), ("cd", cd), ("nc", nc)):
                    per[str(k)][key].append(val)
                row[str(k)] = {"iou": iou, "cd": cd, "nc": nc}
        per_shape.append(row)
        log.info("%s %s: %s", variant, sid, {k: v for k, v in row.items() if k not in ("id", "views")})
    out = {
        "category": category,
        "variant": variant,
        "n_shapes": len(ids),
        "views": {k: {m: float(np.mean(v)) for m, v in d.items()} for k, d in per.items()},
        "data": str(data),
        "split": split,
        "seed": seed,
        "first_view": first_view.as_tuple() if first_view else None,
        "seconds": round(time.time() - t0, 1),
        "per_shape": per_shape,
    }
    return out


def format_row(res: dict) -> str:
    """One markdown table row: variant, then IoU / CD x1e3 / NC per view count."""
    cells = [res["variant"]]
    for k in sorted(res["views"], key=int):
        v = res["views"][k]
        cells += [f"{v['iou']:.3f}", f"{v['cd'] * 1e3:.3f}", f"{v['nc']:.3f}"]
    return "| " + " | ".join(cells) + " |"


def write_json(res: dict, path: str) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    store.atomic_write_bytes(p, json.dumps(res, indent=1).encode())
