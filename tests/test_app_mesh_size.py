"""File > Open mesh and Export sizes, under Xvfb: an opened mesh is scaled to the modelling size, and Export writes
it at the file's own size again in that session (Export options can turn it off), without changing the Export
options kept for other sessions."""

import numpy as np
import pytest
import trimesh

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, draw_chair, key  # noqa: E402
from PySide6.QtCore import Qt  # noqa: E402

pytestmark = GUI_MARKS


def _chair(tmp_path, name="chair90.obj"):
    """A block 90 units tall (a 90 cm chair in a file in cm), away from the origin."""
    m = trimesh.creation.box((45.0, 90.0, 50.0))
    m.apply_translation((100.0, 45.0, 3.0))
    p = tmp_path / name
    m.export(p)
    return p


def test_an_opened_mesh_exports_at_its_own_size_this_session_only(make_window, tmp_path, monkeypatch):
    """A 90 cm chair opened and exported "as modelled" came out about 0.5 tall, and the open message did not say it
    had been rescaled. The message says the file's height; Export writes it that tall; Export options can turn it
    off for the session; the kept Export options stay as they were, and a new session forgets the size."""
    from PySide6 import QtWidgets

    from app import export_options, mesh_open

    monkeypatch.setattr(mesh_open, "IMPORT_RESOLUTION", 64)
    w = make_window()
    assert w.export_options.height is None  # "as modelled"
    assert w.open_mesh(_chair(tmp_path), steps=0) and w.shape.kind == "mesh"
    assert "It was 90 tall in the file's units" in w.last_message and "Export writes it 90 tall" in w.last_message
    assert w.original_size is not None and w.original_size.height == pytest.approx(90.0)
    assert "90 in chair90.obj's units (W" in w.info_label.text(), w.info_label.text()  # as Export writes it
    out = tmp_path / "out.obj"
    assert w.export_to(out)
    got = trimesh.load(out, force="mesh")
    assert got.extents[1] == pytest.approx(90.0, rel=1e-6), got.extents
    assert "at the size of chair90.obj: 90 tall" in w.last_message, w.last_message
    assert w.export_options.height is None  # the kept options are not changed

    # Export options offer it (checked), with the Height greyed out; turned off, Export writes as modelled
    def accept_without(dlg):
        assert dlg.original is not None and dlg.original.isChecked() and not dlg.sized.isEnabled()
        dlg.original.setChecked(False)
        assert dlg.sized.isEnabled()
        return QtWidgets.QDialog.DialogCode.Accepted

    monkeypatch.setattr(export_options.ExportOptionsDialog, "exec", accept_without)
    w.export_options_dialog()
    assert w.original_size is not None and not w.original_size.use
    assert w.export_to(out)
    assert trimesh.load(out, force="mesh").extents[1] < 2.0
    assert "units" not in w.info_label.text() and "W \u00d7 D \u00d7 H" in w.info_label.text()
    w.original_size.use = True

    # Undo shape takes the opened mesh back, and its size with it; Redo brings both back
    w.undo_shape()
    assert w.shape is None or w.shape.kind != "mesh"
    assert w.original_size is None
    w.redo_shape()
    assert w.has_shape and w.original_size is not None and w.original_size.height == pytest.approx(90.0)
    w.undo_shape()  # a shape sketched anew after the undo (the redo history cleared) is not the file's
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    assert w.has_shape and w.shape.kind == "first" and w.original_size is None
    assert w.export_to(out) and "chair90.obj" not in w.last_message, w.last_message
    assert trimesh.load(out, force="mesh").extents[1] < 2.0

    # a new session forgets it; the next start keeps the options as they were
    w.new_session(confirm=False)
    assert w.original_size is None
    w.close()
    assert make_window().export_options.height is None


def test_the_file_height_is_measured_without_far_outliers_and_with_the_up_axis(tmp_path):
    """``import_mesh``'s ``source_height``: the height the user knows, read with the up axis, a far stray
    triangle (left out) not counted."""
    from model.shapes.importer import import_mesh

    p = _chair(tmp_path)
    assert import_mesh(p, resolution=32)[1]["source_height"] == pytest.approx(90.0)
    assert import_mesh(p, up="z", resolution=32)[1]["source_height"] == pytest.approx(50.0)
    m = trimesh.load(p, force="mesh")
    stray = trimesh.util.concatenate([m, trimesh.Trimesh(np.array([[5e3, 5e3, 5e3], [5e3 + 1, 5e3, 5e3],
                                                                    [5e3, 5e3 + 1, 5e3]]), [[0, 1, 2]])])
    stray.export(tmp_path / "stray.obj")
    _, info = import_mesh(tmp_path / "stray.obj", resolution=32, outliers="drop")
    assert info["source_height"] == pytest.approx(90.0) and "left out" in info["warnings"][0]
