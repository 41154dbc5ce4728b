"""Preferences kept between runs of the app: the window's size, position and splitter, the pen
and brush sizes, the canvas toggles (Points, Hints, Viewer follows), the export options, the
engine's device, mesh resolution and threads (Edit > Preferences), the folder each kind of file
dialog last used, and the recent session files (File > Open recent).

They are an INI file written by ``QSettings``: ``$GA_SKETCHING_SETTINGS`` when it is set, else
Qt's per-user place for it (``~/.config/GA-Sketching/ga-sketching.ini`` on Linux). A value that
cannot be read (a hand-edited or foreign file) is its default; a file that cannot be written loses
only the preferences, which the app says once. ``Preferences(False)`` keeps nothing (a study
window's tools start from the defaults for every participant)."""

from __future__ import annotations

import os
from pathlib import Path

from PySide6 import QtCore

ENV = "GA_SKETCHING_SETTINGS"
RECENT_MAX = 8
FOLDER_KINDS = ("sketch", "photo", "points", "mesh", "export", "session", "image", "weights")
MESH_RESOLUTIONS = (64, 128, 256)
"""The mesh resolutions Edit > Preferences offers (``model.session.Session``'s ``resolution``)."""
DEFAULT_RESOLUTION = 128


class Preferences:
    def __init__(self, path: str | Path | bool | None = None):
        """``path``: the INI file (None: ``$GA_SKETCHING_SETTINGS`` or the per-user default;
        False: nothing is read or written)."""
        self.enabled = path is not False
        self._mem: dict[str, object] = {}
        if not self.enabled:
            self.q = None
            return
        path = path or os.environ.get(ENV)
        Ini = QtCore.QSettings.Format.IniFormat
        self.q = (QtCore.QSettings(str(path), Ini) if path else
                  QtCore.QSettings(Ini, QtCore.QSettings.Scope.UserScope, "GA-Sketching", "ga-sketching"))

    @property
    def path(self) -> str | None:
        return self.q.fileName() if self.q is not None else None

    def _get(self, key: str):
        return self.q.value(key) if self.q is not None else self._mem.get(key)

    def set(self, key: str, value) -> None:
        if self.q is not None:
            self.q.setValue(key, value)
        else:
            self._mem[key] = value

    def sync(self) -> str | None:
        """Write to disk; returns why it could not be written, or None."""
        if self.q is None:
            return None
        self.q.sync()
        status = self.q.status()
        if status == QtCore.QSettings.Status.FormatError:  # Qt could not read it and has written it anew
            if Path(self.q.fileName()).is_file() and os.access(self.q.fileName(), os.W_OK):
                return None
        if status != QtCore.QSettings.Status.NoError:
            return f"could not write the preferences file {self.q.fileName()}"
        return None

    # -- typed reads: anything unreadable is the default ------------------------------------------

    def int(self, key: str, default: int, lo: int, hi: int) -> int:
        try:
            v = int(str(self._get(key)))
        except (TypeError, ValueError):
            return default
        return v if lo <= v <= hi else default

    def bool(self, key: str, default: bool) -> bool:
        v = self._get(key)
        if isinstance(v, bool):
            return v
        return {"true": True, "false": False}.get(str(v).lower(), default)

    def bytes(self, key: str) -> QtCore.QByteArray | None:
        v = self._get(key)
        return v if isinstance(v, QtCore.QByteArray) and not v.isEmpty() else None

    def float(self, key: str, default: float | None, lo: float, hi: float) -> float | None:
        try:
            v = float(str(self._get(key)))
        except (TypeError, ValueError):
            return default
        return v if lo <= v <= hi else default

    def choice(self, key: str, default: str, choices) -> str:
        v = self._get(key)
        return v if isinstance(v, str) and v in choices else default

    # -- export options ---------------------------------------------------------------------------

    def export_options(self) -> dict:
        """The keyword arguments of ``model.session.ExportOptions`` that File > Export options last
        chose (anything unreadable is its default)."""
        # only what the dialog offers (export_options.RESOLUTIONS): a hand-edited 48 failed every export, a 512
        # made each one a 512³ extraction
        res = self.choice_int("export/resolution", 0, (0, 256))
        return {"resolution": res or None, "smooth": self.int("export/smooth", 0, 0, 100),
                "height": self.float("export/height", None, 1e-3, 1e5),
                "unit": self.choice("export/unit", "cm", ("mm", "cm", "m")),
                "ground": self.bool("export/ground", False), "z_up": self.bool("export/z_up", False),
                "min_part": self.float("export/min_part", 0.0, 0.0, 0.5)}

    def set_export_options(self, o) -> None:
        self.set("export/resolution", int(o.resolution or 0))
        self.set("export/smooth", int(o.smooth))
        self.set("export/height", "" if o.height is None else repr(float(o.height)))
        self.set("export/unit", o.unit)
        self.set("export/ground", bool(o.ground))
        self.set("export/z_up", bool(o.z_up))
        self.set("export/min_part", repr(float(o.min_part)))

    # -- the engine (Edit > Preferences) ----------------------------------------------------------

    def engine(self) -> dict:
        """``{"device": str | None, "resolution": int, "threads": int}`` that Edit > Preferences last
        chose: device None is the engine's choice (the CPU, or ``$GA_SKETCHING_DEVICE``), threads -1
        all cores but one (anything unreadable is its default)."""
        import re

        from model.config import DEVICE_NAME

        dev = self._get("engine/device")
        dev = dev.strip().lower() if isinstance(dev, str) else ""
        return {"device": dev if re.fullmatch(DEVICE_NAME, dev) else None,
                "resolution": self.choice_int("engine/resolution", DEFAULT_RESOLUTION, MESH_RESOLUTIONS),
                # at most this machine's cores: a count kept from a larger machine runs many times slower here
                "threads": min(self.int("engine/threads", -1, -1, 1024) or -1, os.cpu_count() or 1)}

    def set_engine(self, device: str | None, resolution: int, threads: int) -> None:
        self.set("engine/device", device or "")
        self.set("engine/resolution", int(resolution))
        self.set("engine/threads", int(threads))

    def weights(self) -> str | None:
        """The weights bundle File > Use weights chose for every category, if that file still
        exists (None: the bundled weights)."""
        v = self._get("engine/weights")
        return v if isinstance(v, str) and v and Path(v).is_file() else None

    def missing_weights(self) -> str | None:
        """The bundle File > Use weights chose, where that file is gone (moved, deleted, an unmounted drive)."""
        v = self._get("engine/weights")
        return v if isinstance(v, str) and v and not Path(v).is_file() else None

    def set_weights(self, path: str | None) -> None:
        self.set("engine/weights", path or "")

    def choice_int(self, key: str, default: int, choices) -> int:
        v = self.int(key, default, min(choices), max(choices))
        return v if v in choices else default

    # -- file dialogs ----------------------------------------------------------------------------

    @staticmethod
    def _kind(kind: str) -> str:
        if kind not in FOLDER_KINDS:
            raise ValueError(f"unknown file dialog kind {kind!r} (known: {', '.join(FOLDER_KINDS)})")
        return kind

    def folder(self, kind: str) -> str:
        """The folder the ``kind`` dialog last used, if it still exists ('' : the current folder)."""
        v = self._get(f"folders/{self._kind(kind)}")
        return str(v) if isinstance(v, str) and v and Path(v).is_dir() else ""

    def start(self, kind: str, name: str = "") -> str:
        """Where a ``kind`` file dialog opens: its last folder, with ``name`` as the suggested file."""
        d = self.folder(kind)
        return str(Path(d) / name) if d and name else (d or name)

    def remember(self, kind: str, path: str | Path) -> None:
        """A ``kind`` dialog chose ``path``: open its next dialog in that file's folder."""
        self.set(f"folders/{self._kind(kind)}", str(Path(path).resolve().parent))

    # -- recent sessions -------------------------------------------------------------------------

    def recent(self) -> list[str]:
        v = self._get("recent/sessions")
        items = [v] if isinstance(v, str) else (v if isinstance(v, list) else [])
        return [s for s in items if isinstance(s, str) and s][:RECENT_MAX]

    def add_recent(self, path: str | Path) -> None:
        p = str(Path(path).resolve())
        self.set("recent/sessions", ([p] + [s for s in self.recent() if s != p])[:RECENT_MAX])

    def remove_recent(self, path: str | Path) -> None:
        p = str(Path(path).resolve())
        self.set("recent/sessions", [s for s in self.recent() if s != p])

    def clear_recent(self) -> None:
        self.set("recent/sessions", [])
