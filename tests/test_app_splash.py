"""The start-up splash (``app.splash``): shown before the heavy modules are imported, closed when the window
shows itself, left out with ``--no-splash`` and for ``--help``."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS  # noqa: E402
from PySide6 import QtCore, QtWidgets  # noqa: E402

pytestmark = GUI_MARKS
ROOT = Path(__file__).resolve().parents[1]


def test_the_splash_module_imports_neither_torch_nor_the_viewer():
    """What makes the splash quick: ``app.cli`` and ``app.splash`` import PySide6 and nothing heavy, so the
    splash is up before torch, trimesh and VTK are loaded (scripts/startup_time.py measures the times)."""
    code = ("import sys, app.cli, app.splash; "
            "print(sorted(m for m in ('torch', 'trimesh', 'pyvista', 'vtk', 'matplotlib', 'model', 'app.main_window') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout


def test_the_splash_shows_its_steps_and_closes_when_the_window_is_shown(qtbot, monkeypatch, tmp_path):
    import model.weights as mw
    from app import cli
    from app import splash as splash_screen

    monkeypatch.setattr(mw, "WEIGHTS_DIR", tmp_path)  # no weights: the window opens all the same
    made = []
    real_start = splash_screen.start

    def start():
        s = real_start()
        made.append((s, s.isVisible()))
        return s

    monkeypatch.setattr(splash_screen, "start", start)
    seen = {}

    def check():  # while the window runs: the splash is gone, the main window up
        seen["main"] = any(hasattr(t, "engine_state") and t.isVisible() for t in QtWidgets.QApplication.topLevelWidgets())
        seen["splash"] = made[0][0].isVisible() if made else None

    QtCore.QTimer.singleShot(800, check)
    assert cli.main(["app", "--no-autosave", "--quit-after", "1.2"]) == 0
    assert len(made) == 1 and made[0][1], made  # shown at once
    s = made[0][0]
    assert s.messages == ["Starting\u2026", "Loading the model code\u2026", "Building the window and its 3D viewer\u2026"]
    assert s.shown_at is not None and s.shown_at >= 0
    assert seen == {"main": True, "splash": False}, seen
    # --no-splash and --help start none
    made.clear()
    QtCore.QTimer.singleShot(800, check)
    assert cli.main(["app", "--no-autosave", "--no-splash", "--quit-after", "1.2"]) == 0
    assert made == [] and seen["main"] is True
    with pytest.raises(SystemExit):
        cli.main(["app", "--help"])
    assert made == []


def test_a_bad_argument_closes_the_splash(qtbot, monkeypatch, capsys):
    """An argument the parser refuses ends the start with its message, and the splash does not stay on screen."""
    from app import cli
    from app import splash as splash_screen

    made = []
    real_start = splash_screen.start
    monkeypatch.setattr(splash_screen, "start", lambda: made.append(real_start()) or made[-1])
    with pytest.raises(SystemExit) as e:
        cli.main(["app", "--resolution", "abc"])
    assert e.value.code == 2 and "--resolution: must be a whole number of at least 4" in capsys.readouterr().err
    assert len(made) == 1 and not made[0].isVisible()
