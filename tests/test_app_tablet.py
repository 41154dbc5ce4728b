"""Pen tablets on the canvas, under Xvfb: the stylus's eraser end erases whatever the tool, and the
pen end draws with the tool as a mouse does."""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw, pump  # noqa: E402,F401
from PySide6 import QtCore, QtGui  # noqa: E402

pytestmark = GUI_MARKS

Qt = QtCore.Qt
PT = QtGui.QPointingDevice.PointerType


def _stylus(pointer, sid):
    return QtGui.QPointingDevice(f"stylus {pointer.name}", sid, QtGui.QInputDevice.DeviceType.Stylus, pointer,
                                 QtGui.QInputDevice.Capability.Position | QtGui.QInputDevice.Capability.Pressure,
                                 1, 2)


def _tablet_stroke(canvas, device, points):
    """A stroke as Qt delivers a tablet's: a tablet press the canvas leaves to Qt, then the mouse
    events Qt makes of it (QTest sends those; a real tablet's come from the window system)."""
    pos = QtCore.QPointF(canvas.to_widget(*points[0]))
    ev = QtGui.QTabletEvent(QtCore.QEvent.Type.TabletPress, device, pos, QtCore.QPointF(canvas.mapToGlobal(pos)),
                            0.7, 0.0, 0.0, 0.0, 0.0, 0.0, Qt.KeyboardModifier.NoModifier, Qt.MouseButton.LeftButton,
                            Qt.MouseButton.LeftButton)
    QtCore.QCoreApplication.sendEvent(canvas, ev)
    assert not ev.isAccepted()  # left to Qt, which makes the mouse events of it
    draw(canvas, [points])


def test_the_stylus_eraser_end_erases_whatever_the_tool(make_window):
    from app.sketch import Tool

    w = make_window()
    draw(w.canvas, [[(0.2, 0.5), (0.8, 0.5)]])
    for tool in (Tool.PEN, Tool.MASK, Tool.SELECT, Tool.BAR):
        w.set_tool(tool)
        _tablet_stroke(w.canvas, _stylus(PT.Eraser, 7), [(0.45, 0.4), (0.5, 0.5), (0.55, 0.6)])
        assert w.history.current.ink[-1].tool is Tool.ERASER, tool
        assert w.canvas.tool is tool  # the tool in use stays
    n = len(w.history.current.ink)
    assert w.history.current.raster()[128, 70] == 1 and w.history.current.raster()[128, 128] == 0
    # the pen end, and the mouse after it, draw with the tool
    w.set_tool(Tool.PEN)
    _tablet_stroke(w.canvas, _stylus(PT.Pen, 8), [(0.3, 0.3), (0.6, 0.3)])
    assert w.history.current.ink[-1].tool is Tool.PEN and len(w.history.current.ink) == n + 1
    draw(w.canvas, [[(0.3, 0.7), (0.6, 0.7)]])
    assert w.history.current.ink[-1].tool is Tool.PEN
    # a mouse event that names an eraser device (as Qt's synthesized ones may) erases too
    dev = _stylus(PT.Eraser, 9)
    for kind, p in ((QtCore.QEvent.Type.MouseButtonPress, (0.3, 0.7)), (QtCore.QEvent.Type.MouseMove, (0.45, 0.7)),
                    (QtCore.QEvent.Type.MouseButtonRelease, (0.6, 0.7))):
        pos = QtCore.QPointF(w.canvas.to_widget(*p))
        buttons = Qt.MouseButton.NoButton if kind == QtCore.QEvent.Type.MouseButtonRelease else Qt.MouseButton.LeftButton
        ev = QtGui.QMouseEvent(kind, pos, QtCore.QPointF(w.canvas.mapToGlobal(pos)),
                               Qt.MouseButton.NoButton if kind == QtCore.QEvent.Type.MouseMove else Qt.MouseButton.LeftButton,
                               buttons, Qt.KeyboardModifier.NoModifier, dev)
        QtCore.QCoreApplication.sendEvent(w.canvas, ev)
    assert w.history.current.ink[-1].tool is Tool.ERASER
    pump(10)
