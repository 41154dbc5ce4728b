"""File > Export options: how Export writes the shape (``model.session.ExportOptions``): the surface's
resolution, smoothing, the pieces left out, the real height and its unit, standing on the ground, and which axis is up.
The choices are kept between runs (``app.settings.Preferences.export_options``)."""

from __future__ import annotations

from PySide6 import QtWidgets

from model.session import UNITS, ExportOptions

RESOLUTIONS = ((None, "As shown (the session's mesh)"), (256, "Finer: 256\u00b3 (the field extracted again: the export takes longer)"))


def ok_cancel_layout(dialog: QtWidgets.QDialog, form: QtWidgets.QLayout, *below: QtWidgets.QWidget) -> None:
    """Lay ``dialog`` out: ``form``, the widgets ``below`` it, then OK and Cancel."""
    buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Ok
                                         | QtWidgets.QDialogButtonBox.StandardButton.Cancel)
    buttons.accepted.connect(dialog.accept)
    buttons.rejected.connect(dialog.reject)
    box = QtWidgets.QVBoxLayout(dialog)
    box.addLayout(form)
    for w in below:
        box.addWidget(w)
    box.addWidget(buttons)


class ExportOptionsDialog(QtWidgets.QDialog):
    def __init__(self, options: ExportOptions, parent=None, shown_resolution: int | None = None, original=None):
        """``shown_resolution``: the session's mesh resolution (Edit > Preferences), where a finer surface offered
        is no finer than the one shown. ``original``: the mesh opened in this session (``app.mesh_open.OriginalSize``),
        offered as "At the size of NAME" in place of the Height (this session only; ``use_original``)."""
        super().__init__(parent)
        self.setWindowTitle("Export options")
        form = QtWidgets.QFormLayout()
        self.surface = QtWidgets.QComboBox()
        for value, text in RESOLUTIONS:
            if value and shown_resolution and shown_resolution >= value:
                text = (f"{text.split(' (')[0]} (no finer than shown: the mesh resolution is {shown_resolution}\u00b3, "
                        "Edit > Preferences)")
            self.surface.addItem(text, value)
        self.smooth = QtWidgets.QSpinBox()
        self.smooth.setRange(0, 100)
        self.smooth.setSpecialValueText("none")
        self.smooth.setSuffix(" iterations")
        self.smooth.setToolTip("Taubin smoothing: takes off the facets of marching cubes and keeps the volume")
        self.sized = QtWidgets.QCheckBox("Height")
        self.height = QtWidgets.QDoubleSpinBox()
        self.height.setRange(0.001, 100000.0)
        self.height.setDecimals(3)
        self.unit = QtWidgets.QComboBox()
        self.unit.addItems(list(UNITS))
        self.unit.setToolTip("A .glb file is written in metres (glTF's unit), other formats in this unit")
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.sized)
        row.addWidget(self.height, 1)
        row.addWidget(self.unit)
        self.sized.toggled.connect(self.height.setEnabled)
        self.sized.toggled.connect(self.unit.setEnabled)
        self.min_part = QtWidgets.QSpinBox()
        self.min_part.setRange(0, 50)
        self.min_part.setSuffix(" % of the largest")
        self.min_part.setPrefix("smaller than ")
        self.min_part.setSpecialValueText("keep every piece")
        self.min_part.setToolTip("Leave out the separate pieces of the surface (specks, fragments) whose area is "
                                 "under this share of the largest piece's")
        self.ground = QtWidgets.QCheckBox("Stand on the ground (lowest point at 0)")
        self.z_up = QtWidgets.QCheckBox("Z up (3D printing, CAD, Blender); otherwise Y up")
        self.z_up.setToolTip("A .glb file stays Y up, as glTF's specification says (glTF readers, Blender's "
                             "included, turn it themselves)")
        form.addRow("Surface", self.surface)
        form.addRow("Smoothing", self.smooth)
        form.addRow("Drop pieces", self.min_part)
        form.addRow("Size", row)
        self.original = None
        if original is not None:
            self.original = QtWidgets.QCheckBox(f"At the size of {original.name}: {original.height:.4g} tall in its "
                                                "units (this session only)")
            self.original.setToolTip("The opened mesh was scaled to the modelling size; this writes it at the file's "
                                     "own size again (a .glb, in metres, takes the file's units as the unit above). "
                                     "Other sessions use the Height as set here.")
            form.addRow("", self.original)
            self.original.toggled.connect(self._original_toggled)
        form.addRow("", self.ground)
        form.addRow("", self.z_up)
        ok_cancel_layout(self, form)
        self.set_options(options)
        if self.original is not None:
            self.original.setChecked(original.use)
            self._original_toggled(original.use)

    def _original_toggled(self, on: bool) -> None:
        self.sized.setEnabled(not on)
        self.height.setEnabled(not on and self.sized.isChecked())

    def use_original(self) -> bool:
        """Whether Export writes the opened mesh at its own size (this session)."""
        return self.original is not None and self.original.isChecked()

    def set_options(self, o: ExportOptions) -> None:
        i = self.surface.findData(o.resolution)
        self.surface.setCurrentIndex(max(i, 0))
        self.smooth.setValue(int(o.smooth))
        self.sized.setChecked(o.height is not None)
        self.height.setValue(o.height if o.height is not None else 90.0)
        self.unit.setCurrentText(o.unit)
        self.height.setEnabled(o.height is not None)
        self.unit.setEnabled(o.height is not None)
        self.ground.setChecked(o.ground)
        self.z_up.setChecked(o.z_up)
        self.min_part.setValue(round(o.min_part * 100))

    def options(self) -> ExportOptions:
        return ExportOptions(resolution=self.surface.currentData(), smooth=self.smooth.value(),
                             height=self.height.value() if self.sized.isChecked() else None,
                             unit=self.unit.currentText(), ground=self.ground.isChecked(),
                             z_up=self.z_up.isChecked(), min_part=self.min_part.value() / 100.0).check()
