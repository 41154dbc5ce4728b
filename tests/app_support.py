"""Helpers for the app tests: a slow session wrapper and the strokes of a chair wireframe."""

from __future__ import annotations

import time

import numpy as np


class SlowSession:
    """Wraps a session: ``generate`` sleeps ``delay`` seconds first (in the worker thread)."""

    def __init__(self, session, delay: float = 1.0):
        self._s = session
        self.delay = delay
        self.calls = 0

    def generate(self, *a, **k):
        self.calls += 1
        time.sleep(self.delay)
        return self._s.generate(*a, **k)

    def __getattr__(self, name):
        return getattr(self._s, name)


def chair_strokes(view=None) -> list[list[tuple[float, float]]]:
    """Polylines (normalized canvas coordinates) of a simple chair wireframe seen from ``view``:
    seat, four legs and a back, projected with ``model.cameras.project``."""
    from model.cameras import View, project

    view = view or View(30.0, 15.0)
    s, h, b = 0.22, -0.02, 0.42  # seat half-size, seat height, back top
    seat = [(-s, h, -s), (s, h, -s), (s, h, s), (-s, h, s), (-s, h, -s)]
    legs = [[(x, h, z), (x, -0.42, z)] for x in (-s + 0.02, s - 0.02) for z in (-s + 0.02, s - 0.02)]
    back = [(-s, h, -s), (-s, b, -s), (s, b, -s), (s, h, -s)]
    mid = [(-s, 0.2, -s), (s, 0.2, -s)]
    out = []
    for poly in [seat, back, mid] + legs:
        pts = np.asarray(poly, np.float64)
        # densify so mouse moves are small
        dense = [pts[0]]
        for a, c in zip(pts[:-1], pts[1:]):
            n = max(2, int(np.linalg.norm(c - a) / 0.02))
            dense += [a + (c - a) * t for t in np.linspace(0, 1, n)[1:]]
        r, c, _ = project(np.asarray(dense), view)
        out.append([((cc + 0.5) / 256.0, (rr + 0.5) / 256.0) for rr, cc in zip(r, c)])
    return out
