import os

import pytest

pytest.importorskip("PySide6")
pytestmark = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs a display: run under xvfb-run")


def test_main_window_opens_and_reports_weights(qtbot):
    from app.main_window import MainWindow

    w = MainWindow()
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    text = w.centralWidget().text()
    assert "chair" in text and "airplane" in text


def test_pyvista_qt_interactor_renders(qtbot):
    import numpy as np
    import pyvista as pv
    from pyvistaqt import QtInteractor

    plotter = QtInteractor()
    qtbot.addWidget(plotter)
    plotter.add_mesh(pv.Sphere(), color="orange")
    plotter.show()
    plotter.render()
    img = plotter.screenshot(return_img=True)
    assert img.shape[0] > 0 and np.unique(img.reshape(-1, img.shape[-1]), axis=0).shape[0] > 2
    plotter.close()
