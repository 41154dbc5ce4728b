"""Procedural shape generators (one module per category) and real-mesh import.

``generate(category, seed)`` is the one entry point the data engine uses; every generator
returns a watertight mesh normalized into the canonical frame (``parts.normalize_mesh``) and a
JSON-serializable info dict with at least ``category``, ``subtype`` and ``seed``.
"""

from __future__ import annotations

import importlib

CATEGORIES = ("chair", "airplane", "animal")
"""Every shape category, in menu order: the one list the CLI, the app, studies and the weights
registry derive theirs from."""


def generator(category: str):
    """The generator module of ``category`` (lazy import)."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown category {category!r}; known: {', '.join(CATEGORIES)}")
    return importlib.import_module(f"{__name__}.{category}")


def generate(category: str, seed: int, subtype: str | None = None):
    """``(mesh, info)`` for shape ``seed`` of ``category``."""
    return generator(category).generate(int(seed), subtype)
