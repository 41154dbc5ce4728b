"""The mesh's connected pieces (``ShapeState.pieces``: the status bar's size once Export options drop small
pieces) are worked out once per mesh, not by every engine step: by the worker while Export options drop pieces,
else when asked for:

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python -m pytest -q tests/test_app_pieces.py
"""

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw_chair, generated, key, wait_until  # noqa: E402,F401

pytestmark = GUI_MARKS


@pytest.fixture
def counted(monkeypatch):
    """``model.session.piece_bounds`` counting its calls: ``.calls`` (the meshes, in order), ``.threads`` (the
    thread of each call), ``.real`` (uncounted)."""
    import threading
    from types import SimpleNamespace

    import model.session as S

    out = SimpleNamespace(real=S.piece_bounds, calls=[], threads=[])

    def piece_bounds(mesh):
        out.calls.append(mesh)
        out.threads.append(threading.current_thread())
        return out.real(mesh)

    monkeypatch.setattr(S, "piece_bounds", piece_bounds)
    return out


class _Session:
    """What ``shape_state`` reads of a session."""

    n_views, scale, can_undo, can_redo, points, mirror = 1, 1.0, False, False, None, None

    def __init__(self, mesh):
        self.mesh = mesh

    def surface_points(self, n, seed):
        return np.zeros((n, 3)), np.zeros((n, 3))

    def timeline(self):
        return []


def _three_pieces():
    import trimesh

    body = trimesh.creation.box((0.4, 0.6, 0.3))
    leg = trimesh.creation.box((0.1, 0.1, 0.1)).apply_translation((0.5, 0, 0))
    speck = trimesh.creation.icosphere(1, 0.01).apply_translation((0, 0.55, 0))
    return trimesh.util.concatenate([body, leg, speck])


def test_a_step_leaves_the_pieces_until_asked_and_then_works_them_out_once_per_mesh(counted):
    from app.engine import shape_state
    from model.session import kept_extents

    mesh = _three_pieces()
    expected = counted.real(mesh)
    st = shape_state(_Session(mesh), None)
    assert counted.calls == []  # the step did not pay for them
    assert st.pieces == expected and len(st.pieces) == 3
    assert counted.calls == [mesh]
    again = shape_state(_Session(mesh), None)  # an undo back to the same mesh
    assert st.pieces == expected and again.pieces == expected and len(counted.calls) == 1
    np.testing.assert_allclose(kept_extents(again.pieces, 0.05), [0.75, 0.6, 0.3], atol=1e-12)  # no speck
    np.testing.assert_allclose(kept_extents(again.pieces, 0.1), [0.4, 0.6, 0.3], atol=1e-12)  # the body alone
    np.testing.assert_allclose(kept_extents(again.pieces, 0.0), mesh.extents, atol=1e-12)
    mesh.vertices = mesh.vertices * 2.0  # a changed mesh is worked out again
    assert st.pieces == counted.real(mesh) and st.pieces[0][0] == pytest.approx(4 * expected[0][0])
    assert len(counted.calls) == 2
    empty = shape_state(_Session(None), None)
    assert empty.pieces == () and empty.extents is None


def test_the_status_bar_size_is_the_same_and_steps_compute_no_pieces_while_export_keeps_every_piece(
        make_window, counted):
    from app.main_window import _size_text
    from model.session import ExportOptions, kept_extents

    w = make_window()
    st = generated(w)
    w.undo_shape()
    assert w.shape.n_views == 0, w.last_message
    w.redo_shape()
    assert w.shape.n_faces == st.n_faces and w.shape.n_views == 1, w.last_message
    assert counted.calls == []  # a generate, an undo and a redo: nobody asked
    e = w.shape.extents
    assert f"W \u00d7 D \u00d7 H {e[0]:.2f} \u00d7 {e[2]:.2f} \u00d7 {e[1]:.2f}" in w.info_label.text()

    options = ExportOptions(min_part=0.05, height=45.0, unit="cm")
    w.set_export_options(options)
    assert counted.calls == [w.shape.mesh]  # now the status bar asks, once for this mesh
    want = _size_text(kept_extents(counted.real(w.shape.mesh), 0.05), options)
    assert want in w.info_label.text()
    w.set_export_options(options)  # the status bar again: the same pieces, not worked out again
    assert len(counted.calls) == 1 and want in w.info_label.text()


def test_while_export_drops_pieces_the_worker_works_them_out_with_each_step_not_the_gui_thread(make_window, counted):
    import threading

    from PySide6 import QtCore

    from model.session import ExportOptions

    w = make_window(sync=False)
    assert wait_until(lambda: w.ready, 60), w.last_message
    assert not w.engine.holder.pieces_wanted
    w.set_export_options(ExportOptions(min_part=0.05))
    assert w.engine.holder.pieces_wanted
    draw_chair(w)
    key(w, QtCore.Qt.Key.Key_G)
    assert wait_until(lambda: w.shape is not None and not w.engine.busy, 60), w.last_message
    assert w.shape.n_faces > 0 and counted.calls == [w.shape.mesh]  # once, for the new mesh
    assert threading.main_thread() not in counted.threads  # in the worker: the GUI thread found them cached
    w.set_export_options(ExportOptions())
    assert not w.engine.holder.pieces_wanted
