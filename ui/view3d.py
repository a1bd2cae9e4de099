"""The 3D view: the turtle geometry of the developing system, drawn with vispy, animated in step with
the Conductor (the geometry of the derivation step being heard), with an orbit (turntable) camera.

The vispy canvas is created the first time the view is shown (panels are built lazily), so the window
opens fast; until a program draws something, a note says why the view is empty.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QStackedLayout, QWidget

__all__ = ["View3D", "geometry_arrays"]


def geometry_arrays(geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(segment vertices (2n, 3), their colours (2n, 4), primitive centres (m, 3), colours (m, 4)) of a
    turtle Geometry: lines and cylinder axes as segments, primitives as points."""
    verts, colors = [np.zeros((0, 3))], [np.zeros((0, 4))]
    for part in (geometry.lines, geometry.cylinders):
        if len(part):
            v = np.empty((2 * len(part), 3))
            v[0::2], v[1::2] = part.start, part.end
            verts.append(v)
            colors.append(np.repeat(np.asarray(part.color, float).reshape(-1, 4), 2, axis=0))
    prims = geometry.primitives
    centres = np.asarray(prims.matrix, float)[:, :3, 3] if len(prims) else np.zeros((0, 3))
    prim_colors = np.asarray(prims.color, float).reshape(-1, 4) if len(prims) else np.zeros((0, 4))
    return np.concatenate(verts), np.concatenate(colors), centres, prim_colors


class View3D(QWidget):
    """``set_track(GeometryTrack)`` then ``set_position(beats)``; ``canvas`` is the vispy SceneCanvas."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.track = None
        self.current = None
        self.canvas = None
        self.view = None
        self._lines = self._points = None
        self._stack = QStackedLayout(self)
        self.note = QLabel("No turtle geometry yet: this program's words have no turtle commands\n"
                           "(F f + - & ^ \\ / | and so on). Open a program that draws to see it grow here.")
        self.note.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.note.setWordWrap(True)
        self.note.setStyleSheet("color:#607d8b; background:#fafafa;")
        self._stack.addWidget(self.note)

    # ---- lazily made canvas
    def ensure_canvas(self):
        if self.canvas is None:
            import vispy

            vispy.use(app="pyside6")
            from vispy import scene

            self.canvas = scene.SceneCanvas(keys=None, show=False, bgcolor="#101418", parent=self)
            self.view = self.canvas.central_widget.add_view()
            self.view.camera = scene.cameras.TurntableCamera(fov=40, elevation=20, azimuth=30)
            self._lines = scene.visuals.Line(pos=np.zeros((2, 3)), connect="segments", color=(1, 1, 1, 1),
                                             parent=self.view.scene)
            self._points = scene.visuals.Markers(parent=self.view.scene)
            self._axes = scene.visuals.XYZAxis(parent=self.view.scene)
            self._stack.addWidget(self.canvas.native)
            self._show(self.current, fit=True)
        return self.canvas

    def showEvent(self, event) -> None:  # noqa: N802 - Qt's name
        super().showEvent(event)
        if self.track is not None and not self.track.empty:
            self.ensure_canvas()

    # ---- content
    def set_track(self, track) -> None:
        self.track = track
        self.current = None
        if track is None or track.empty:
            self._stack.setCurrentWidget(self.note)
            return
        if self.isVisible():
            self.ensure_canvas()
        self.set_position(0.0, fit=True)

    def set_position(self, beats: float, fit: bool = False) -> None:
        """Show the geometry in force at ``beats`` (redrawn only when it changes)."""
        if self.track is None or self.track.empty:
            return
        geometry = self.track.at(beats)
        if geometry is self.current and not fit:
            return
        self.current = geometry
        self._show(geometry, fit)

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Bounding box of every frame of the track, so the camera frames the grown form."""
        boxes = []
        for _start, geometry in self.track.frames if self.track is not None else ():
            verts, _c, centres, _pc = geometry_arrays(geometry)
            pts = np.concatenate([verts, centres])
            if len(pts):
                boxes.append((pts.min(axis=0), pts.max(axis=0)))
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def segment_count(self) -> int:
        return 0 if self.current is None else len(self.current.lines) + len(self.current.cylinders)

    def _show(self, geometry, fit: bool = False) -> None:
        if self.canvas is None or geometry is None:
            return
        verts, colors, centres, prim_colors = geometry_arrays(geometry)
        if len(verts):
            self._lines.set_data(pos=verts, color=colors, connect="segments", width=2)
            self._lines.visible = True
        else:
            self._lines.visible = False
        if len(centres):
            self._points.set_data(centres, face_color=prim_colors, size=8, edge_width=0)
            self._points.visible = True
        else:
            self._points.visible = False
        self._stack.setCurrentWidget(self.canvas.native)
        if fit:
            bounds = self.bounds()
            if bounds is not None:
                lo, hi = bounds
                self.view.camera.center = tuple((lo + hi) / 2)
                self.view.camera.scale_factor = float(max(np.max(hi - lo), 1e-3) * 1.4)
        self.canvas.update()

    def grab_image(self):
        """The rendered frame as a QImage (for screenshots): vispy draws it off screen."""
        from PySide6.QtGui import QImage

        if self.canvas is None:
            return self.grab().toImage()
        rgba = np.ascontiguousarray(self.canvas.render(alpha=False)[..., :3])
        h, w, _ = rgba.shape
        return QImage(rgba.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
