"""Edit > Preferences: where and how the engine runs. The inference device (the CPU, a CUDA GPU when
this torch build sees one, or "a GPU when there is one") and the mesh resolution take effect the
next time the app starts (the weights are loaded onto the device once, and a session's meshes keep
one resolution, which its recording names), or at once where the engine could not start on the device it
had (a GPU that is not here: there is no session to keep); the torch threads take effect at once. The choices are
kept (``app.settings.Preferences.engine``); ``--device``, ``--resolution`` and ``--threads`` on the
command line win over them for that run."""

from __future__ import annotations

import os

from PySide6 import QtWidgets

from .export_options import ok_cancel_layout
from .settings import MESH_RESOLUTIONS

RESOLUTION_TEXT = {64: "64\u00b3: coarse, fastest", 128: "128\u00b3 (default)",
                   256: "256\u00b3: finest surface, slowest steps"}


class PreferencesDialog(QtWidgets.QDialog):
    def __init__(self, engine: dict, cuda: list[tuple[str, str]], now: str = "", parent=None):
        """``engine``: ``Preferences.engine()``; ``cuda``: ``model.config.cuda_devices()``;
        ``now``: what the engine runs on now, in words."""
        super().__init__(parent)
        self.setWindowTitle("Preferences")
        form = QtWidgets.QFormLayout()
        self.device = QtWidgets.QComboBox()
        self.device.addItem("CPU (default)", None)
        self.device.addItem("A CUDA GPU when there is one, else the CPU", "auto")
        for name, label in cuda:
            self.device.addItem(label, name)
        self.device.setToolTip("Where the networks run; used from the next start")
        self.resolution = QtWidgets.QComboBox()
        for r in MESH_RESOLUTIONS:
            self.resolution.addItem(RESOLUTION_TEXT.get(r, f"{r}\u00b3"), r)
        self.resolution.setToolTip("Cells per side of the marching cubes that make each step's mesh; used from "
                                   "the next start")
        self.auto_threads = QtWidgets.QCheckBox("All cores but one (default)")
        self.threads = QtWidgets.QSpinBox()
        self.threads.setRange(1, max(1, os.cpu_count() or 1))
        self.threads.setSuffix(" threads")
        self.threads.setToolTip("torch threads for the networks; on a CPU other programs keep busy, fewer can be "
                                "faster. Used at once")
        self.auto_threads.toggled.connect(lambda on: self.threads.setEnabled(not on))
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.auto_threads)
        row.addWidget(self.threads, 1)
        form.addRow("Device", self.device)
        self._seen = {name for name, _ in cuda}
        self.device_note = QtWidgets.QLabel()
        self.device_note.setWordWrap(True)
        form.addRow("", self.device_note)
        self.device.currentIndexChanged.connect(self._note_device)
        form.addRow("Mesh resolution", self.resolution)
        form.addRow("Threads", row)
        if now:
            form.addRow("Running now", QtWidgets.QLabel(now))
        hint = QtWidgets.QLabel("The device and the mesh resolution are used from the next start of the app; "
                                "the threads at once.")
        hint.setWordWrap(True)
        ok_cancel_layout(self, form, hint)
        self.set_engine(engine)

    def set_engine(self, engine: dict) -> None:
        i = self.device.findData(engine.get("device"))
        if i < 0 and engine.get("device"):  # a GPU this machine does not see (kept, said so)
            self.device.addItem(f"{engine['device']} (not found here)", engine["device"])
            i = self.device.count() - 1
        self.device.setCurrentIndex(max(i, 0))
        self._note_device()
        self.resolution.setCurrentIndex(max(self.resolution.findData(engine.get("resolution")), 0))
        t = int(engine.get("threads", -1))
        self.auto_threads.setChecked(t < 1)
        self.threads.setEnabled(t >= 1)
        self.threads.setValue(t if t >= 1 else max(1, (os.cpu_count() or 2) - 1))

    def _note_device(self) -> None:
        """Under the device: that this torch build sees no GPU, and what a kept GPU that is not here does."""
        name = self.device.currentData()
        if name not in (None, "auto") and name not in self._seen:
            text = (f"{name} is not found here: with it chosen the engine does not start (the app says so). Choose "
                    "the CPU, or a CUDA GPU when there is one, to use this machine.")
        elif not self._seen:
            text = "This torch build sees no CUDA GPU: the engine runs on the CPU."
        else:
            text = ""
        self.device_note.setText(text)
        self.device_note.setVisible(bool(text))

    def engine(self) -> dict:
        return {"device": self.device.currentData(), "resolution": int(self.resolution.currentData()),
                "threads": -1 if self.auto_threads.isChecked() else int(self.threads.value())}
