"""ShadowDraw-style backdrops: the shadow image of the grid view nearest to the canvas view.

Files live in ``assets/shadows/<category>/az{AAA}_el{+EE}.png`` (grey PNG, dark shadow lines on
white, made by ``model.sheets.make_shadows``). A missing folder or file, or an unreadable one,
means no backdrop, never an error.
"""

from __future__ import annotations

import logging
from pathlib import Path

from PySide6 import QtGui

log = logging.getLogger(__name__)

DEFAULT_ROOT = Path(__file__).resolve().parent.parent / "assets" / "shadows"


class ShadowLibrary:
    def __init__(self, root: Path | str = DEFAULT_ROOT):
        self.root = Path(root)
        self._cache: dict[Path, QtGui.QImage | None] = {}

    def path(self, category: str, view) -> Path:
        from model.sheets import nearest_shadow

        return nearest_shadow(self.root / category, view)

    def image(self, category: str, view) -> QtGui.QImage | None:
        """The backdrop for ``view`` as a greyscale QImage, or None when there is none."""
        try:
            p = self.path(category, view)
        except Exception as e:  # pragma: no cover - a broken install of model.sheets
            log.warning("no shadows: %s", e)
            return None
        if p not in self._cache:
            img = None
            if p.is_file():
                q = QtGui.QImage(str(p))
                if not q.isNull():
                    img = q.convertToFormat(QtGui.QImage.Format.Format_Grayscale8)
                else:
                    log.warning("shadow image %s is unreadable", p)
            self._cache[p] = img
        return self._cache[p]

    def available(self, category: str) -> bool:
        d = self.root / category
        return d.is_dir() and any(d.glob("az*_el*.png"))
