"""Open an existing mesh for editing: the feature tensor A fitted to the mesh's occupancy.

The networks turn sketches into A; a designer who already has a shape (a mesh from another tool,
an earlier export) wants to edit *that* shape with sketches and masks. ``Session.open_mesh``
builds an A for it in two stages:

1. **from its sketches**: the mesh's sketch lines (``lines.sketch_of``, the training recipe) at
   ``FIT_VIEWS``, lifted with the mesh's own front depth in place of Sketch2Depth's (the depth is
   known exactly) and aggregated as a multi-view session would (``GASketch.encode_views``);
2. **fitted**: A is then optimized (Adam, the networks frozen) so that the decoder's occupancy
   matches the mesh's on labelled query points (``occupancy.sample_queries``: half near the
   surface, half spread around it, plus uniform ones in the cube; labelled by ray parity),
   ``FIT_STEPS`` steps of ``FIT_BATCH`` points each.

The result is an ordinary session state: the reference sketches, refinements, masked edits (the
features outside the 3D mask stay bit-for-bit those of the fitted A), scaling and export all work on
it. Stage 2 makes the shape much closer to the mesh than the sketches alone
(``scripts/mesh_fit_check.py`` measures both, RESULTS.md); what the 64^3 feature grid and the decoder
cannot represent (parts thinner than about a cell) stays lost.

Everything is seeded (the query points, the batches), so the same mesh, weights and CPU give the
same A: a recorded ``mesh`` step replays (``model.recording``). Nothing here imports Qt.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
import torch.nn.functional as F
import trimesh

from .cameras import View

FIT_VIEWS: tuple[View, ...] = (View(30.0, 15.0), View(-60.0, 15.0), View(150.0, 30.0))
"""The views whose sketches start the fit: an informative first view (the eval protocol's kind),
then the other side and the back from above."""
FIT_STEPS = 40
"""Adam steps on A (``scripts/mesh_fit_check.py``: most of the gain comes in the first 20)."""
FIT_LR = 5e-2
"""Adam's learning rate on A (chosen by hand in trial fits; ``scripts/mesh_fit_check.py`` measures the result)."""
FIT_BATCH = 20_000
"""Query points per step."""
FIT_SAMPLES = 100_000
"""Labelled query points drawn once per mesh (the data engine's count)."""
FIT_UNIFORM = 0.5
"""Uniform query points in the cube, as a share of ``FIT_SAMPLES``."""
FIT_SEED = 0
MAX_FIT_STEPS = 1000
MIRROR_KEEP = 0.98
"""Mirror symmetry stays on for a mesh whose volume IoU with its own mirror image (about x = 0) is at least this
(``keeps_mirror``); below it the opened shape is extracted without it, keeping the mesh's asymmetry."""
FITTED_BASE_RESOLUTION = 64
"""The coarsest extraction grid of a fitted shape (``Session.fitted_rule``): a fitted field is sharper than
the networks' own, and from the default 16^3 grid, or 32^3, the coarse-to-fine extraction missed thin
legs and wings that a dense 128^3 extraction finds (``scripts/mesh_fit_check.py --bases``, RESULTS.md)."""


class FitCancelled(Exception):
    """``should_stop`` asked the fit to stop; nothing was changed."""


def check_fit_mesh(mesh) -> trimesh.Trimesh:
    """The mesh ``open_mesh`` takes: a watertight triangle mesh inside the unit cube (as
    ``shapes.importer.import_mesh`` makes any mesh file), or a clear ValueError."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError("open_mesh needs a triangle mesh with faces (read a file with "
                         "model.shapes.importer.import_mesh)")
    if not mesh.is_watertight:
        raise ValueError("the mesh is not watertight, so inside and outside are undefined: make it watertight "
                         "first (model.shapes.importer.import_mesh does, for any mesh file)")
    lo, hi = mesh.bounds
    if lo.min() < -0.5 - 1e-6 or hi.max() > 0.5 + 1e-6:
        raise ValueError(f"the mesh reaches outside the unit cube [-0.5, 0.5]^3 (bounds {lo.round(3).tolist()} .. "
                         f"{hi.round(3).tolist()}): normalize it first (import_mesh does)")
    return mesh


def check_fit_views(views) -> tuple[View, ...]:
    from .session import check_view

    out = tuple(check_view(v) for v in (FIT_VIEWS if views is None else views))
    if not out:
        raise ValueError("open_mesh needs at least one view")
    return out


def check_fit_steps(steps) -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 0 <= int(steps) <= MAX_FIT_STEPS:
        raise ValueError(f"the fit's steps must be an integer from 0 to {MAX_FIT_STEPS}, got {steps!r}")
    return int(steps)


def keeps_mirror(mesh: trimesh.Trimesh) -> tuple[bool, float]:
    """Whether an opened ``mesh`` keeps Mirror on (``MIRROR_KEEP``), and its volume IoU with its mirror image."""
    from .metrics import mirror_iou

    sym = float(mirror_iou(mesh))
    return sym >= MIRROR_KEEP, sym


def mesh_views(mesh: trimesh.Trimesh, views: Sequence[View]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The mesh's sketches ((256, 256) float32, 1 = stroke) and front depths (background 1) at ``views``."""
    from .lines import sketch_of
    from .render import Renderer

    r = Renderer(mesh)
    sketches, depths = [], []
    for v in views:
        maps = r.render(v, back=False)
        sketches.append(sketch_of(maps).astype(np.float32))
        depths.append(np.asarray(maps.depth, np.float32))
    return sketches, depths


def occupancy_targets(mesh: trimesh.Trimesh, n: int = FIT_SAMPLES, seed: int = FIT_SEED) -> tuple[np.ndarray, np.ndarray]:
    """``(points (n + n * FIT_UNIFORM, 3) float32, inside (...) bool)``: the data engine's query points of
    ``mesh`` and uniform ones in the cube (which hold the field empty far from the surface too), labelled."""
    from .data.occupancy import inside, sample_queries, uniform_points

    rng = np.random.default_rng(seed)
    pts = np.concatenate([sample_queries(mesh, n, rng), uniform_points(int(n * FIT_UNIFORM), rng)])
    return pts, inside(mesh, pts)


def initial_features(model, sketches: Sequence[np.ndarray], depths: Sequence[np.ndarray], views: Sequence[View],
                     device) -> torch.Tensor:
    """Stage 1: A (1, C, N, N, N) float32 from the sketches, lifted with the given depths."""
    from .nets.common import as_cameras

    def img(x):
        return torch.from_numpy(np.ascontiguousarray(x, np.float32)).to(device).view(1, 1, *x.shape)

    extra = None
    k = int(getattr(model.cfg, "lift_extra_channels", 0))
    if k:
        n = int(model.cfg.grid)
        extra = torch.zeros(1, k, n, n, n, device=device)
    with torch.inference_mode():
        a = model.encode_views([img(s) for s in sketches], [as_cameras(v, device) for v in views],
                               depths=[img(d) for d in depths] if model.cfg.uses_depth else None, extras=extra)
    return a.float().clone()


def fit_features(model, a0: torch.Tensor, points: np.ndarray, inside: np.ndarray, steps: int = FIT_STEPS,
                 lr: float = FIT_LR, batch: int = FIT_BATCH, seed: int = FIT_SEED, autocast=None,
                 progress: Callable[[int, int, float], None] | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 on_step: Callable[[int, torch.Tensor], None] | None = None) -> tuple[torch.Tensor, list[float]]:
    """Stage 2: ``a0`` optimized so that ``model``'s occupancy logits at ``points`` match ``inside``
    (binary cross-entropy; the networks are not changed and get no gradients). Returns the fitted
    A (float32, detached) and the loss of every step. ``progress(step, steps, loss)`` after each step;
    ``should_stop()`` is asked before each, and True raises ``FitCancelled``. ``autocast``: a context
    manager factory for the forward pass (the session's bf16 autocast), None for none. ``on_step(step, A)``
    (diagnostics: ``scripts/mesh_fit_check.py``) gets A after each step, not to be modified."""
    import contextlib

    steps = check_fit_steps(steps)
    a = a0.detach().clone().float().requires_grad_(True)
    opt = torch.optim.Adam([a], lr=float(lr))
    dev = a.device
    pts = torch.from_numpy(np.ascontiguousarray(points, np.float32)).to(dev)
    labels = torch.from_numpy(np.asarray(inside, np.float32)).to(dev)
    rng = np.random.default_rng(seed)
    params = [p for p in model.parameters()]
    needs = [p.requires_grad for p in params]
    losses: list[float] = []
    ctx = autocast or contextlib.nullcontext
    try:
        for p in params:
            p.requires_grad_(False)
        for k in range(steps):
            if should_stop is not None and should_stop():
                raise FitCancelled(f"the fit was stopped at step {k} of {steps}")
            idx = torch.from_numpy(rng.choice(len(pts), min(batch, len(pts)), replace=False)).to(dev)
            with torch.enable_grad(), ctx():
                logits = model.decode(model.encode(a), pts[idx][None])
            loss = F.binary_cross_entropy_with_logits(logits.float(), labels[idx][None])
            (grad,) = torch.autograd.grad(loss, [a])
            a.grad = grad
            opt.step()
            losses.append(float(loss.detach()))
            if progress is not None:
                progress(k + 1, steps, losses[-1])
            if on_step is not None:
                on_step(k + 1, a.detach())
    finally:
        for p, r in zip(params, needs):
            p.requires_grad_(r)
    return a.detach().clone(), losses
