"""torch Datasets over the on-disk format of ``model.data.store``.

``SketchViews`` yields single views (sketch, depth, normal, view) for the Sketch2Depth stages;
``MultiViewShapes`` yields a shape with ``n_views`` views and a subset of its query points for
the single-view and aggregation stages. Views are drawn as the evaluation protocol draws them:
the first from an informative viewpoint (elevation 15 or 30, azimuth not a multiple of 90), the
rest anywhere on the 120-view grid.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from ..cameras import training_views
from . import store

VIEWS = training_views()
INFORMATIVE = [i for i, v in enumerate(VIEWS) if v.elevation in (15.0, 30.0) and v.azimuth % 90 != 0]


def first_view_candidates() -> list[int]:
    """Indices (into ``training_views()``) of the informative first views."""
    return list(INFORMATIVE)


@lru_cache(maxsize=64)
def _views(root: str, sid: str) -> store.Views:
    return store.Views(Path(root), sid)


@lru_cache(maxsize=64)
def _samples(root: str, sid: str):
    return store.load_samples(Path(root), sid)


def shape_ids(roots, split: str) -> list[tuple[str, str]]:
    """``(root, shape_id)`` pairs of ``split`` over one or more dataset folders."""
    roots = [roots] if isinstance(roots, (str, Path)) else roots
    out = [(str(r), s) for r in roots for s in store.read_split(Path(r), split)]
    if not out:
        raise ValueError(f"no shapes in split {split!r} of {', '.join(map(str, roots))}")
    return out


class SketchViews(Dataset):
    """Every (shape, view) pair of a split: sketch (1, H, W), depth (1, H, W), normal (3, H, W),
    view index."""

    def __init__(self, roots, split: str = "train"):
        self.items = shape_ids(roots, split)

    def __len__(self) -> int:
        return len(self.items) * len(VIEWS)

    def __getitem__(self, k: int):
        root, sid = self.items[k // len(VIEWS)]
        vi = k % len(VIEWS)
        v = _views(root, sid)
        return {
            "sketch": torch.from_numpy(v.sketch(vi))[None],
            "depth": torch.from_numpy(v.depth(vi))[None],
            "normal": torch.from_numpy(v.normal(vi)).permute(2, 0, 1).contiguous(),
            "view": vi,
            "shape": f"{root}|{sid}",
        }


class MultiViewShapes(Dataset):
    """Shapes with ``n_views`` views (first informative, others random) and ``n_points`` query
    points: sketch (V, 1, H, W), depth (V, 1, H, W), views (V,), points (P, 3), occ (P,)."""

    def __init__(self, roots, split: str = "train", n_views: int = 1, n_points: int = 5000, seed: int = 0,
                 fixed: bool = False):
        self.items = shape_ids(roots, split)
        self.n_views, self.n_points, self.seed, self.fixed = n_views, n_points, seed, fixed
        self._epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self._epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def choose_views(self, rng: np.random.Generator) -> list[int]:
        first = int(rng.choice(INFORMATIVE))
        rest = [int(i) for i in rng.choice([i for i in range(len(VIEWS)) if i != first], self.n_views - 1,
                                           replace=False)]
        return [first] + rest

    def __getitem__(self, k: int):
        root, sid = self.items[k]
        rng = np.random.default_rng((self.seed, k, 0 if self.fixed else self._epoch))
        vis = self.choose_views(rng)
        v = _views(root, sid)
        pts, occ = _samples(root, sid)
        sel = rng.choice(len(pts), self.n_points, replace=False) if self.n_points < len(pts) else np.arange(len(pts))
        return {
            "sketch": torch.from_numpy(np.stack([v.sketch(i) for i in vis]))[:, None],
            "depth": torch.from_numpy(np.stack([v.depth(i) for i in vis]))[:, None],
            "views": torch.tensor(vis),
            "points": torch.from_numpy(pts[sel]),
            "occ": torch.from_numpy(occ[sel].astype(np.float32)),
            "shape": f"{root}|{sid}",
        }
