"""Other ways than the app's to make the field mirror symmetric, measured against its "mean"
(``model.extract.Extractor(mirror="mean")``): this script replaces that extraction's symmetrising
step for one run of ``ga-sketching`` (or of a script such as ``scripts/cd_split.py``) given with
``--mirror mean``, and nothing else of the pipeline.

- ``max``: the maximum of the field at (x, y, z) and (-x, y, z): the union of the shape and its
  mirror image (a thin part seen on one side only is kept, and so is every stray blob);
- ``near``: a weighted mean in which each half of the field counts by how much the sketch views so
  far face it: with c_v = sin(az) cos(el) of view v, the half x > 0 weighs
  ``0.5 + alpha * (sum max(c_v, 0) / sum |c_v| - 0.5)`` and the other half the rest (0.5 each when
  no view faces a side); alpha 1 copies the half the camera sees onto the other.

    .venv/bin/python scripts/mirror_modes.py --mode near -- eval --category airplane --data data/airplane_test --views 1,2,3 --variant ours --mirror mean --json results/v28/airplane_test_ours_near.json
    .venv/bin/python scripts/mirror_modes.py --mode max -- scripts/cd_split.py --category airplane --data data/airplane_test --subtype glider --limit 13 --mirror mean

RESULTS.md (2026-12-23, third round) has what they measured: neither beats "mean".
"""

from __future__ import annotations

import argparse
import math
import runpy
import sys

import numpy as np

import model.evaluate as ev
import model.extract as ex


def near_weight(views, alpha: float) -> float:
    """The weight of the half x > 0 of the field (module docstring) for the sketch ``views``."""
    c = [math.sin(math.radians(v.azimuth)) * math.cos(math.radians(v.elevation)) for v in views]
    den = sum(abs(x) for x in c)
    if den < 1e-6:
        return 0.5
    return 0.5 + alpha * (sum(max(x, 0.0) for x in c) / den - 0.5)


def symmetrise(vals: np.ndarray, mode: str, w_plus: float = 0.5) -> np.ndarray:
    """A corner grid (indexed [ix, iy, iz], symmetric about its middle x index) made mirror
    symmetric by ``mode`` ("max" or "near" with the weight ``w_plus`` of the half x > 0; "near" up to
    float32 rounding of the two weights)."""
    if mode == "max":
        return np.maximum(vals, vals[::-1])
    r = vals.shape[0] - 1
    i = np.arange(r + 1)
    w = np.where(2 * i > r, w_plus, np.where(2 * i < r, 1.0 - w_plus, 0.5)).astype(np.float32)[:, None, None]
    return w * vals + (1 - w) * vals[::-1]


def install(mode: str, alpha: float) -> None:
    """Patch ``Extractor`` (and, for "near", the evaluation's reconstructor, to follow the views)."""
    views: list = []

    def _symmetric(self, vals):
        if self.mirror is None:
            return vals
        return symmetrise(vals, mode, near_weight(views, alpha))

    ex.Extractor._symmetric = _symmetric
    reset, add_view = ev.SessionReconstructor.reset, ev.SessionReconstructor.add_view

    def _reset(self):
        views.clear()
        return reset(self)

    def _add_view(self, sketch, view):
        views.append(view)
        return add_view(self, sketch, view)

    ev.SessionReconstructor.reset, ev.SessionReconstructor.add_view = _reset, _add_view


def main() -> int:
    argv = sys.argv[1:]
    rest = argv[argv.index("--") + 1:] if "--" in argv else []
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", required=True, choices=("max", "near"))
    ap.add_argument("--alpha", type=float, default=1.0, help="near: 1 copies the seen half, 0 is the mean")
    a = ap.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    if "--mirror" not in rest:
        ap.error("the command after -- must be given --mirror mean (the extraction this replaces)")
    install(a.mode, a.alpha)
    if rest and rest[0].endswith(".py"):
        sys.argv = rest
        runpy.run_path(rest[0], run_name="__main__")
        return 0
    from model.cli import main as cli

    return cli(rest)


if __name__ == "__main__":
    sys.exit(main())
