"""The 3D viewer: a pyvistaqt ``QtInteractor`` showing the current mesh.

``set_view`` puts the camera where the canvas's camera is (``model.cameras.camera_frame``:
position along ``back``, view-up ``up``, orthographic with the 256^2 image's [-0.5, 0.5]^2
framing), so the viewer starts at the canvas view; the user can then rotate it freely.
``set_points`` draws a point cloud (sketch-guided completion) as orange points with the shape;
``set_ghost`` the previous shape, grey and see-through, to compare a step's result with what it
changed; ``set_region`` the region a masked edit will change, orange and see-through;
``set_edges`` shows the mesh's triangle edges; ``turntable`` renders one turn about the shape.
"""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

SHAPE_COLOR = (0.55, 0.7, 0.95)
BACKGROUND = (1.0, 1.0, 1.0)
GHOST_COLOR = (0.55, 0.55, 0.55)
GHOST_OPACITY = 0.25
"""The previous shape (``set_ghost``): grey and see-through, under the current one."""
REGION_COLOR = (1.0, 0.47, 0.0)
REGION_OPACITY = 0.3
"""The region a masked edit will change (``set_region``): the mask's orange, see-through."""
CLOUD_COLOR = (0.9, 0.35, 0.05)
"""Colour of the point cloud's points (orange, against the blue shape)."""
TURNTABLE_FRAMES = 36
"""Frames of File > Save turntable animation (one turn, 10 degrees a frame)."""
MAX_CLOUD_POINTS = 30000
"""At most this many cloud points are drawn (a seeded random subset)."""
AUTO_UPDATE: float | bool = False
"""pyvistaqt's ``auto_update`` (renders per second from a timer, whether or not anything changed;
its default is 5). Off: every change here asks for a repaint itself (``plotter.update()``) and
VTK's interactor renders camera moves, so the timer only burned CPU; on a software OpenGL it took
both cores of a 2-core machine while the engine worked (BENCHMARKS.md, ``scripts/gui_latency.py``)."""


class MeshViewer(QtWidgets.QWidget):
    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        import pyvista as pv
        from pyvistaqt import QtInteractor

        self._pv = pv
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.plotter = QtInteractor(self, auto_update=AUTO_UPDATE)
        self.plotter.set_background(BACKGROUND)
        self.plotter.enable_parallel_projection()
        lay.addWidget(self.plotter.interactor)
        self._no_keys()
        self.setToolTip("The generated shape. Left-drag: rotate, wheel: zoom, middle-drag: pan.")
        self.setMinimumSize(256, 256)
        self.n_faces = 0
        self.n_vertices = 0
        self.n_points = 0
        self.ghost_faces = 0
        self.region_faces = 0
        self._cloud_key = None
        self._view = None
        self._fit = 1.0  # _fit_factor when the camera was framed
        self._placeholder = "Your 3D shape appears here"
        self._message = self._placeholder  # shown while there is no mesh
        self._shown_text = None
        self._show_text()
        self.plotter.add_axes(interactive=False, line_width=2, labels_off=False)
        self._warm_up()

    def _no_keys(self) -> None:
        """The viewer is worked with the mouse only: a click in it leaves the keyboard focus where it was (the
        canvas, whose keys the user goes on pressing), and keys that reach it do nothing. VTK's and pyvista's
        own keys did things the window knew nothing of: 3 turned on red-blue stereo, Shift+W drew the shape as a
        wire frame (Show edges unticked), Shift+R and Shift+V moved the camera off the canvas view."""
        self.plotter.interactor.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)
        self.plotter.iren.clear_key_event_callbacks()  # pyvista's: v isometric view, b picking, q a screenshot
        # an observer of its own replaces the style's OnChar (vtkInteractorStyle's HandleObservers)
        self.plotter.iren.style.AddObserver("CharEvent", lambda *_: None)

    def _show_text(self) -> None:
        """The message over the viewer while it shows no mesh (``set_mesh``'s): none with a mesh, and the
        placeholder ("appears here") none over a point cloud either, which the 3D view image and the turntable
        would keep in every picture of the cloud."""
        text = "" if self.n_faces else self._message
        if text == self._placeholder and self.n_points:
            text = ""
        if text == self._shown_text:
            return
        self._shown_text = text
        self.plotter.remove_actor("placeholder")
        if text:
            self.plotter.add_text(text, position="upper_edge", font_size=9, color=(0.35, 0.35, 0.4),
                                  name="placeholder")
        self.plotter.update()

    def _warm_up(self) -> None:
        """Create the shape actor once with a speck of a mesh and render it, so that the shaders
        are compiled now and not when the first generated shape arrives (on a software GL that
        takes a noticeable fraction of a second)."""
        speck = self._pv.PolyData(np.array([[0, 0, 0], [1e-5, 0, 0], [0, 1e-5, 0]], float),
                                  np.array([3, 0, 1, 2]))
        speck.point_data["Normals"] = np.tile([0.0, 0.0, 1.0], (3, 1))
        speck.point_data.active_normals_name = "Normals"
        self._actor = self.plotter.add_mesh(speck, color=SHAPE_COLOR, name="shape", specular=0.3,
                                            reset_camera=False)
        self._actor.prop.interpolation = "gouraud"
        self.plotter.render()
        self._actor.SetVisibility(False)

    def set_mesh(self, mesh, message: str = "", normals: np.ndarray | None = None) -> None:
        """Show a ``trimesh.Trimesh`` (None or empty: nothing, with ``message``). ``normals``:
        (V, 3) vertex normals computed elsewhere (the engine's worker), else trimesh's."""
        faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))))
        if mesh is None or len(faces) == 0:
            self.n_faces = self.n_vertices = 0
            self._actor.SetVisibility(False)
            self._message = message or self._placeholder
        else:
            v = np.asarray(mesh.vertices, np.float64)
            f = np.hstack([np.full((len(faces), 1), 3, np.int64), faces.astype(np.int64)]).ravel()
            poly = self._pv.PolyData(v, f)
            n = np.asarray(normals if normals is not None else mesh.vertex_normals, np.float32)
            if n.shape == v.shape:
                poly.point_data["Normals"] = n
                poly.point_data.active_normals_name = "Normals"
            self._actor.mapper.dataset = poly
            self._actor.SetVisibility(True)
            self.n_faces, self.n_vertices = len(faces), len(v)
        self._show_text()
        self.plotter.update()  # render on the next paint, not inside this call

    def set_edges(self, on: bool) -> None:
        """Draw the shape's triangle edges (a designer checking the mesh) or not."""
        self._actor.prop.show_edges = bool(on)
        self._actor.prop.edge_color = (0.2, 0.25, 0.35)
        self.plotter.update()

    @property
    def shows_edges(self) -> bool:
        return bool(self._actor.prop.show_edges)

    def _overlay(self, name: str, mesh, color, opacity: float) -> int:
        """Show ``mesh`` as the see-through actor ``name`` with the shape (None or empty removes
        it); returns its number of faces."""
        faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))))
        if mesh is None or len(faces) == 0:
            self.plotter.remove_actor(name)
            self.plotter.update()
            return 0
        f = np.hstack([np.full((len(faces), 1), 3, np.int64), faces.astype(np.int64)]).ravel()
        poly = self._pv.PolyData(np.asarray(mesh.vertices, np.float64), f)
        self.plotter.add_mesh(poly, color=color, opacity=opacity, name=name, reset_camera=False,
                              show_scalar_bar=False, pickable=False)
        self.plotter.update()
        return len(faces)

    def set_ghost(self, mesh) -> None:
        """Show ``mesh`` (the previous step's shape) grey and see-through with the current one;
        None or empty removes it."""
        if mesh is None and not self.ghost_faces:
            return
        self.ghost_faces = self._overlay("ghost", mesh, GHOST_COLOR, GHOST_OPACITY)

    @property
    def shows_ghost(self) -> bool:
        return self.ghost_faces > 0

    def set_region(self, mesh) -> None:
        """Show ``mesh`` (the surface of the cells an edit will change) orange and see-through with
        the shape; None or empty removes it."""
        if mesh is None and not self.region_faces:
            return
        self.region_faces = self._overlay("region", mesh, REGION_COLOR, REGION_OPACITY)

    @property
    def shows_region(self) -> bool:
        return self.region_faces > 0

    def set_points(self, points: np.ndarray | None, scale: float = 1.0) -> None:
        """Draw a point cloud (N, 3) as points, scaled by ``scale`` like the shape (the cloud is
        given at scale 1); None or empty removes it. At most ``MAX_CLOUD_POINTS`` are drawn."""
        if points is None or not len(points):
            if self.n_points:
                self.plotter.remove_actor("cloud")
                self.plotter.update()
            self.n_points, self._cloud_key = 0, None
            self._show_text()
            return
        key = (points, float(scale))
        if self._cloud_key is not None and self._cloud_key[0] is points and self._cloud_key[1] == key[1]:
            return
        p = np.asarray(points, np.float64)
        if len(p) > MAX_CLOUD_POINTS:
            p = p[np.random.default_rng(0).choice(len(p), MAX_CLOUD_POINTS, replace=False)]
        self.plotter.add_points(p * float(scale), color=CLOUD_COLOR, point_size=4.0, name="cloud",
                                reset_camera=False, render_points_as_spheres=False)
        self.n_points, self._cloud_key = len(p), key
        self._show_text()
        self.plotter.update()

    @property
    def shows_points(self) -> bool:
        return self.n_points > 0

    @property
    def shows_mesh(self) -> bool:
        return bool(self._actor.GetVisibility()) and self.n_faces > 0

    def set_view(self, view) -> None:
        """Camera at ``view`` (a ``model.cameras.View``), framing [-0.5, 0.5]^2 like the canvas."""
        from model.cameras import camera_frame

        self._view = view
        right, up, back = camera_frame(view)
        cam = self.plotter.camera
        cam.focal_point = (0.0, 0.0, 0.0)
        cam.position = tuple(3.0 * back)
        cam.up = tuple(up)
        cam.parallel_projection = True
        self._fit = self._fit_factor()
        cam.parallel_scale = 0.5 * self._fit * 1.02
        cam.clipping_range = (0.5, 6.0)
        self.plotter.update()

    def _fit_factor(self) -> float:
        """How much taller than 1 the camera's view must be to show the unit square's width too (the viewer
        taller than wide)."""
        w, h = max(1, self.plotter.width()), max(1, self.plotter.height())
        return max(1.0, h / w)

    def resizeEvent(self, e) -> None:  # noqa: N802 - Qt's name
        """Keep the framing when the viewer changes shape (the splitter, the window): made taller than wide, the
        camera's view grows so that the shape is not cut off at the sides (a zoom of the user's kept)."""
        super().resizeEvent(e)
        if self._view is None:
            return
        fit = self._fit_factor()
        if abs(fit - self._fit) > 1e-9:
            self.plotter.camera.parallel_scale *= fit / self._fit
            self._fit = fit
            self.plotter.update()

    def screenshot(self) -> np.ndarray:
        """(H, W, 3) uint8 rendering of the viewer."""
        return np.asarray(self.plotter.screenshot(return_img=True))

    def turntable(self, frames: int = TURNTABLE_FRAMES) -> list[np.ndarray]:
        """``frames`` renderings (``screenshot``) of one turn of the camera about the shapes' up
        axis (+Y) through the focal point, starting from the current camera, which is put back."""
        cam = self.plotter.camera
        saved = (cam.position, cam.focal_point, cam.up)
        f = np.asarray(cam.focal_point, float)
        p0, u0 = np.asarray(cam.position, float) - f, np.asarray(cam.up, float)
        out = []
        try:
            for i in range(int(frames)):
                a = 2.0 * np.pi * i / frames
                c, s = np.cos(a), np.sin(a)
                rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
                cam.position, cam.up = tuple(f + rot @ p0), tuple(rot @ u0)
                self.plotter.render()
                out.append(self.screenshot())
        finally:
            cam.position, cam.focal_point, cam.up = saved
            self.plotter.render()
        return out

    def close_viewer(self) -> None:
        self.plotter.close()
