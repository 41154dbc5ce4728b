"""How the app makes a ``model.session.Session`` for a category, from its command-line options.

The factory runs in the engine's worker thread (loading weights and importing the engine take
seconds), so the window opens at once. Without bundled weights ``Session(category)`` raises
``model.weights.WeightsError``; the window then says that generation is unavailable and why, and
drawing stays usable. ``--weights PATH`` (a weights bundle, used for every category) and
``--random-weights`` (an untrained tiny network, for development: its shapes are noise or
empty) run the app without bundled weights.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable


@dataclass(frozen=True)
class SessionOptions:
    weights: str | None = None
    """A weights bundle used for every category (default: the bundled weights per category)."""
    random_weights: bool = False
    """An untrained tiny network (development only)."""
    device: str | None = None
    """Torch device for inference (default: the engine's choice)."""
    resolution: int = 128
    """Marching-cubes resolution of the generated mesh."""
    history: int = 32
    """Shape steps kept for undo."""
    threads: int | None = -1
    """torch threads for inference: -1 (default) all cores but one, which stays free for the GUI
    thread; None: torch's default."""


SessionFactory = Callable[[str], object]


def make_factory(opts: SessionOptions = SessionOptions()) -> SessionFactory:
    """A function ``category -> Session`` for ``opts``. Models are cached, so switching back and
    forth between categories does not reload weights."""
    cache: dict[str, object] = {}

    def model_for(category: str):
        if opts.random_weights:
            if "random" not in cache:
                from model.nets import build_model, tiny_config

                cache["random"] = build_model(tiny_config()).eval()
            return cache["random"]
        if opts.weights:
            if "file" not in cache:
                from model.weights import load_model

                cache["file"] = load_model(Path(opts.weights), device=opts.device)[0]
            return cache["file"]
        return None  # the session loads the bundled weights of the category

    threads = opts.threads
    if threads is not None and threads < 0:
        threads = max(1, (os.cpu_count() or 2) - 1)

    def factory(category: str):
        from model.session import Session

        return Session(category, model=model_for(category), device=opts.device,
                       history=opts.history, resolution=opts.resolution, threads=threads)

    return factory
