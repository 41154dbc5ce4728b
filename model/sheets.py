"""Contact sheets, side-by-side sketch comparisons and ShadowDraw-style shadow backdrops.

All images here come from the one renderer and the one line recipe (``model.render``,
``model.lines``), so what a person judges is exactly what the model is trained on.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

from .cameras import IMG, View, training_views
from .data.store import write_image
from .lines import sketch_of
from .render import Renderer, shade

log = logging.getLogger(__name__)

SHEET_VIEW = View(30.0, 20.0)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    img = img.copy()
    cv2.putText(img, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, 0, 1, cv2.LINE_AA)
    return img


def _cell(mesh, view: View, label: str, size: int) -> np.ndarray:
    maps = Renderer(mesh).render(view, back=False)
    shaded = shade(maps)
    sketch = ((1.0 - sketch_of(maps)) * 255).astype(np.uint8)
    pair = np.hstack([shaded, sketch])
    pair = cv2.resize(pair, (2 * size, size), interpolation=cv2.INTER_AREA)
    pair[:, size - 1] = 160  # divider
    return _label(pair, label)


def grid(cells: list[np.ndarray], cols: int) -> np.ndarray:
    """Tile equally sized uint8 images into rows of ``cols`` with a thin border."""
    h, w = cells[0].shape[:2]
    rows = (len(cells) + cols - 1) // cols
    out = np.full((rows * (h + 2), cols * (w + 2)), 255, np.uint8)
    for i, c in enumerate(cells):
        r, k = divmod(i, cols)
        out[r * (h + 2) + 1 : r * (h + 2) + 1 + h, k * (w + 2) + 1 : k * (w + 2) + 1 + w] = c
    return out


def contact_sheet(category: str, count: int, seed: int = 0, view: View = SHEET_VIEW, size: int = 160,
                  cols: int = 8) -> np.ndarray:
    """A sheet of ``count`` generated shapes, each shaded and as its sketch, labelled with its
    sub-type."""
    from .data.build import build_jobs
    from .shapes import generate

    cells = []
    for job in build_jobs(category, count, seed):
        mesh, info = generate(category, job.seed)
        cells.append(_cell(mesh, view, f"{info.get('subtype', '')}", size))
    return grid(cells, cols)


def compare_sheet(left: list, right: list, views: list[View], size: int = 128) -> np.ndarray:
    """Rows of sketches at the same ``views``: each row one mesh; ``left`` meshes (e.g. generated)
    then ``right`` meshes (e.g. imported real ones)."""
    rows = []
    for mesh in list(left) + list(right):
        r = Renderer(mesh)
        row = [cv2.resize(((1 - sketch_of(r.render(v, back=False))) * 255).astype(np.uint8), (size, size),
                          interpolation=cv2.INTER_AREA) for v in views]
        rows.append(row)
    cells = [c for row in rows for c in row]
    return grid(cells, len(views))


# --- shadows -------------------------------------------------------------------------------

def shadow_name(view: View) -> str:
    """File name of the shadow image of grid view ``view``, e.g. ``az030_el+15.png``."""
    v = view.normalized()
    return f"az{int(round(v.azimuth)) % 360:03d}_el{int(round(v.elevation)):+03d}.png"


def nearest_shadow(folder: Path, view: View) -> Path:
    """The shadow image of the training-grid view nearest to ``view``."""
    from .cameras import view_index

    return Path(folder) / shadow_name(training_views()[view_index(view)])


def make_shadows(category: str, count: int, out: Path, seed: int = 7, levels: int = 32) -> list[Path]:
    """ShadowDraw-style backdrops: for each of the 120 grid views, the mean of the sketches of
    ``count`` generated shapes, contrast-stretched, quantized to ``levels`` grey levels (small
    PNGs), dark lines on white."""
    from tqdm import tqdm

    from .data.build import build_jobs
    from .shapes import generate

    views = training_views()
    acc = np.zeros((len(views), IMG, IMG), np.float64)
    for job in tqdm(build_jobs(category, count, seed), desc=f"{category} shadows", unit="shape"):
        mesh, _ = generate(category, job.seed)
        r = Renderer(mesh)
        for i, v in enumerate(views):
            s = sketch_of(r.render(v, back=False))
            acc[i] += cv2.GaussianBlur(s, (0, 0), 1.2)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, v in enumerate(views):
        m = acc[i] / count
        m = np.clip(m / max(np.percentile(m, 99.5), 1e-6), 0, 1)
        q = np.round(m * (levels - 1)) / (levels - 1)
        img = (255 - q * 200).astype(np.uint8)  # the darkest shadow is mid grey, not black
        p = out / shadow_name(v)
        write_image(p, img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        paths.append(p)
    return paths


# --- qualitative results -------------------------------------------------------------------

def _shaded(mesh, view: View, size: int) -> np.ndarray:
    if mesh is None or len(getattr(mesh, "faces", ())) == 0:
        return np.full((size, size), 255, np.uint8)
    img = shade(Renderer(mesh).render(view, back=False))
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)


def qualitative_sheet(category: str, data: Path, variant: str = "ours", weights: str | None = None,
                      limit: int = 6, n_views: int = 3, device=None, seed: int = 0, size: int = 160,
                      view: View = SHEET_VIEW, split: str = "test", subtype: str | None = None,
                      ids: list[str] | None = None) -> np.ndarray:
    """One row per test shape: the protocol's sketches of views 1..n, the reconstruction after
    1..n views (shaded, from ``view``), and the ground truth: sketch -> mesh, as the evaluation
    produces it (same views, same reconstructor); ``subtype``, ``ids``: which shapes
    (``evaluate.split_ids``)."""
    from .config import resolve_device
    from .data import store
    from .evaluate import VIEWS, make_reconstructor, protocol_views, split_ids

    data = Path(data)
    ids = split_ids(category, data, split, limit, subtype, ids)
    rec = make_reconstructor(variant, category, weights, resolve_device(device))
    cells = []
    for sid in ids:
        stored = store.Views(data, sid)
        vis = protocol_views(sid, n_views, seed)
        rec.reset()
        sketches, meshes = [], []
        for k, vi in enumerate(vis):
            sk = stored.sketch(vi)
            meshes.append(rec.add_view(sk, VIEWS[vi]))
            img = cv2.resize(((1.0 - sk) * 255).astype(np.uint8), (size, size), interpolation=cv2.INTER_AREA)
            sketches.append(_label(img, f"sketch {k + 1}"))
        shaded = [_label(_shaded(m, view, size), f"{k + 1} view{'s' if k else ''}") for k, m in enumerate(meshes)]
        gt = _label(_shaded(store.load_mesh(data, sid), view, size), "ground truth")
        cells += sketches + shaded + [gt]
    return grid(cells, 2 * n_views + 1)


def shape_strokes(category: str, seed: int, view: View) -> list[np.ndarray]:
    """Pen strokes (``lines.stroke_polylines``) tracing the training-style sketch of generated
    shape ``seed`` of ``category`` at ``view``: what a person copying that drawing would draw."""
    from .lines import stroke_polylines
    from .shapes import generate

    mesh, _ = generate(category, int(seed))
    return stroke_polylines(sketch_of(Renderer(mesh).render(view, back=False)))
