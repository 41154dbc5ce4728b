"""Bundled-weights registry: category -> checkpoint under ``assets/weights/``.

Checkpoints are data: a state dict, the network config and metadata, loaded with
``torch.load(..., weights_only=True)``.
"""

from __future__ import annotations

from pathlib import Path

ASSETS = Path(__file__).resolve().parent.parent / "assets"
WEIGHTS_DIR = ASSETS / "weights"
REGISTRY = {"chair": "chair.pt", "airplane": "airplane.pt"}


def weights_path(category: str) -> Path:
    if category not in REGISTRY:
        raise ValueError(f"no bundled weights are registered for category {category!r}")
    return WEIGHTS_DIR / REGISTRY[category]


def bundled_status() -> dict[str, str]:
    """A human-readable line per category saying whether its bundled weights are present."""
    out = {}
    for cat in REGISTRY:
        p = weights_path(cat)
        out[cat] = f"weights at {p.relative_to(ASSETS.parent)}" if p.exists() else (
            f"no trained weights yet (expected {p.relative_to(ASSETS.parent)})")
    return out
