"""Helpers for the app tests: a slow session wrapper and the strokes of a chair wireframe."""

from __future__ import annotations

import time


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
    """Polylines (normalized canvas coordinates) of a simple chair wireframe seen from ``view``
    (the one the README screenshot draws, ``app.screenshot.wireframe_chair``)."""
    from app.screenshot import wireframe_chair
    from model.cameras import View

    return wireframe_chair(view or View(30.0, 15.0))

