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


STROKE_WIDTHS = (1, 2, 3)
"""Pen widths (pixels at 256) that ``stroke_aug`` redraws a training sketch with, uniformly."""


def augment_strokes(sketch: np.ndarray, p: float, rng: np.random.Generator) -> np.ndarray:
    """With probability ``p``, ``lines.restroke`` the sketch at a random ``STROKE_WIDTHS`` width
    (blank sketches stay blank); else the sketch as it is."""
    if p <= 0 or rng.random() >= p or not sketch.any():
        return sketch
    from ..lines import restroke

    return restroke(sketch, int(rng.choice(STROKE_WIDTHS)))


class SketchViews(Dataset):
    """Every (shape, view) pair of a split: sketch (1, H, W), depth (1, H, W), normal (3, H, W),
    view index. ``stroke_aug``: the probability of redrawing a sketch with a uniform pen
    (``augment_strokes``), seeded by ``seed``, the item and the epoch."""

    def __init__(self, roots, split: str = "train", stroke_aug: float = 0.0, seed: int = 0):
        self.items = shape_ids(roots, split)
        self.stroke_aug, self.seed, self._epoch = float(stroke_aug), seed, 0

    def set_epoch(self, epoch: int) -> None:
        self._epoch = epoch

    def __len__(self) -> int:
        return len(self.items) * len(VIEWS)

    def __getitem__(self, k: int):
        root, sid = self.items[k // len(VIEWS)]
        vi = k % len(VIEWS)
        v = _views(root, sid)
        sketch = v.sketch(vi)
        if self.stroke_aug > 0:
            sketch = augment_strokes(sketch, self.stroke_aug, np.random.default_rng((self.seed, k, self._epoch, 1)))
        return {
            "sketch": torch.from_numpy(sketch)[None],
            "depth": torch.from_numpy(v.depth(vi))[None],
            "normal": torch.from_numpy(v.normal(vi)).permute(2, 0, 1).contiguous(),
            "view": vi,
            "shape": f"{root}|{sid}",
        }


class MultiViewShapes(Dataset):
    """Shapes with ``n_views`` views (first informative, others random) and ``n_points`` query
    points: sketch (V, 1, H, W), depth (V, 1, H, W), views (V,), points (P, 3), occ (P,).

    With ``cloud_grid`` = N > 0 (completion training, ``NetConfig.lift_extra_channels = 1``) each
    item also has ``cloud`` (1, N, N, N): the voxelized ``pointcloud.simulate_scan`` of the stored
    depth maps of 1..3 random views (drawn from the same generator as the views). With
    probability ``empty_sketch`` every sketch of the item is blank (cloud-only completion; the
    first-view Sketch2Depth then sees an empty sketch), else with probability ``empty_cloud`` the
    cloud is empty (sketch-only modeling). ``stroke_aug``: per view, the probability of
    redrawing its sketch with a uniform pen (``augment_strokes``)."""

    def __init__(self, roots, split: str = "train", n_views: int = 1, n_points: int = 5000, seed: int = 0,
                 fixed: bool = False, cloud_grid: int = 0, empty_sketch: float = 0.2, empty_cloud: float = 0.1,
                 first_views: str = "informative", stroke_aug: float = 0.0):
        if first_views not in ("informative", "all"):
            raise ValueError(f"first_views must be 'informative' or 'all', got {first_views!r}")
        self.first_views = first_views
        self.stroke_aug = float(stroke_aug)
        self.items = shape_ids(roots, split)
        self.n_views, self.n_points, self.seed, self.fixed = n_views, n_points, seed, fixed
        self.cloud_grid, self.empty_sketch, self.empty_cloud = int(cloud_grid), float(empty_sketch), float(empty_cloud)
        self._epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self._epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def choose_views(self, rng: np.random.Generator) -> list[int]:
        first = int(rng.choice(INFORMATIVE if self.first_views == "informative" else len(VIEWS)))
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
        item = {
            "sketch": torch.from_numpy(np.stack([augment_strokes(v.sketch(i), self.stroke_aug, rng)
                                                 for i in vis]))[:, None],
            "depth": torch.from_numpy(np.stack([v.depth(i) for i in vis]))[:, None],
            "views": torch.tensor(vis),
            "points": torch.from_numpy(pts[sel]),
            "occ": torch.from_numpy(occ[sel].astype(np.float32)),
            "shape": f"{root}|{sid}",
        }
        if self.cloud_grid:
            item["cloud"] = torch.from_numpy(self.cloud(v, rng))[None]
            u = rng.random()
            if u < self.empty_sketch:
                item["sketch"].zero_()
            elif u < self.empty_sketch + self.empty_cloud:
                item["cloud"].zero_()
        return item

    def cloud(self, views: store.Views, rng: np.random.Generator) -> np.ndarray:
        """(N, N, N) voxelized simulated scan of a shape from 1..3 random views."""
        from ..pointcloud import simulate_scan, voxelize

        scan = rng.choice(len(VIEWS), int(rng.integers(1, 4)), replace=False)
        pts = simulate_scan([views.depth(int(i)) for i in scan], [VIEWS[int(i)] for i in scan], rng)
        return voxelize(pts, self.cloud_grid)
