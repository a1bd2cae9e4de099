"""The 3D view: the turtle geometry of the developing system, drawn with vispy, animated in step with
the Conductor (the geometry of the derivation step being heard), with an orbit (turntable) camera.

The vispy SceneCanvas renders off screen (EGL, no window) and the view shows its frames as images: an
OpenGL widget inside the window would make Qt composite the whole window through OpenGL on every
repaint, which in software rendering (Mesa under Xvfb, remote desktops) costs far more than the GUI
thread may spend.
Dragging orbits the camera, the wheel zooms; a frame is rendered only when the geometry or the camera
changes. The canvas is made the first time there is something to draw (panels are built lazily).
"""

from __future__ import annotations

import os

import numpy as np
from PySide6.QtCore import QPointF, QRect, Qt, QTimer
from PySide6.QtGui import QColor, QImage, QPainter
from PySide6.QtWidgets import QWidget

__all__ = ["View3D", "geometry_arrays"]

_EMPTY_TEXT = ("Nothing to draw: this program has no turtle commands (F f + - & ^ \\ / | and so on, "
               "in its words or, for a cell program, its geom: lists). Open a program that draws to see it grow here.")
_NOTHING_YET_TEXT = ("Nothing drawn at this time: the word here has no turtle commands yet.\n"
                     "The form appears as the system grows (play, or click later in the time bar).")
_FRAME_MARGIN = 1.1  # the camera frames the grown form's bounding box with this much room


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


def _offscreen_canvas(size: tuple[int, int]):
    """A vispy SceneCanvas that renders without a window: EGL without a display server (Mesa's
    surfaceless platform) where it works, else a Qt OpenGL widget that is never shown."""
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")  # read when libEGL is first loaded
    from vispy import scene

    try:
        return scene.SceneCanvas(app="egl", keys=None, show=False, bgcolor="#101418", size=size)
    except Exception:  # noqa: BLE001 - no usable EGL: fall back to Qt's OpenGL
        import vispy

        vispy.use(app="pyside6")
        canvas = scene.SceneCanvas(keys=None, show=False, bgcolor="#101418", size=size)
        canvas.native.setAttribute(Qt.WidgetAttribute.WA_DontShowOnScreen, True)
        canvas.show()
        return canvas


def _release_egl(canvas) -> None:
    """Leave no EGL context current on the GUI thread after a render: Mesa then refuses Qt's own
    (GLX) contexts on that thread, and any QOpenGLWidget of the process would stop drawing. vispy
    makes its context current again at the start of every render."""
    if getattr(canvas.app.backend_name, "lower", lambda: "")() != "egl":
        return
    from vispy.app.backends import _egl
    from vispy.ext import egl

    egl.eglMakeCurrent(_egl._EGL_DISPLAY, egl.EGL_NO_SURFACE, egl.EGL_NO_SURFACE, egl.EGL_NO_CONTEXT)


class View3D(QWidget):
    """``set_track(GeometryTrack)`` then ``set_position(beats)``; ``canvas`` is the vispy SceneCanvas."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.track = None
        self.current = None
        self.canvas = None
        self.view = None
        self.image: QImage | None = None
        self.renders = 0
        self._lines = self._points = None
        self._drag: QPointF | None = None
        self._framed = False
        self._render_timer = QTimer(self, singleShot=True, interval=15)
        self._render_timer.timeout.connect(self.render_now)
        self.setMinimumSize(160, 120)
        self.setMouseTracking(False)
        self.setToolTip("Drag to orbit, wheel to zoom")

    # ---- the off-screen canvas
    def ensure_canvas(self):
        if self.canvas is None:
            self.canvas = _offscreen_canvas(self._size())
            from vispy import scene

            self.view = self.canvas.central_widget.add_view()
            self.view.camera = scene.cameras.TurntableCamera(fov=40, elevation=15, azimuth=20, up="+y")
            self._lines = scene.visuals.Line(pos=np.zeros((2, 3)), connect="segments", color=(1, 1, 1, 1),
                                             parent=self.view.scene)
            self._points = scene.visuals.Markers(parent=self.view.scene)
            self._axes = scene.visuals.XYZAxis(parent=self.view.scene)
        return self.canvas

    def _size(self) -> tuple[int, int]:
        return max(self.width(), 64), max(self.height(), 64)

    def release(self) -> None:
        """Close the vispy canvas and its OpenGL context (at window close)."""
        self._render_timer.stop()
        if self.canvas is not None:
            native = self.canvas.native
            self.canvas.close()
            if hasattr(native, "deleteLater"):
                native.deleteLater()
            self.canvas = None
            self.view = None

    # ---- content
    def set_track(self, track) -> None:
        self.track = track
        self.current = None
        self.image = None
        self._framed = False
        if track is not None and not track.empty:
            self.ensure_canvas()
            self.set_position(0.0)
        self.update()

    def set_position(self, beats: float, fit: bool = False) -> None:
        """Show the geometry in force at ``beats`` (rendered only when it changes). The camera frames the
        form the first time something is drawn (a form that starts empty is framed when it appears)."""
        if self.track is None or self.track.empty:
            return
        geometry = self.track.at(beats)
        if geometry is self.current and not fit:
            return
        self.current = geometry
        if self.drawn() and not self._framed:
            fit, self._framed = True, True
        self._load(geometry, fit)
        self.update()

    def drawn(self) -> bool:
        """Whether the geometry shown now draws anything."""
        g = self.current
        return g is not None and bool(len(g.lines) + len(g.cylinders) + len(g.primitives))

    def segment_count(self) -> int:
        return 0 if self.current is None else len(self.current.lines) + len(self.current.cylinders)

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

    def _load(self, geometry, fit: bool) -> None:
        if self.canvas is None or geometry is None:
            return
        verts, colors, centres, prim_colors = geometry_arrays(geometry)
        self._lines.visible = bool(len(verts))
        if len(verts):
            self._lines.set_data(pos=verts, color=colors, connect="segments", width=2)
        self._points.visible = bool(len(centres))
        if len(centres):
            self._points.set_data(centres, face_color=prim_colors, size=8, edge_width=0)
        if fit:
            bounds = self.bounds()
            if bounds is not None:
                lo, hi = bounds
                self.view.camera.center = tuple((lo + hi) / 2)
                self.view.camera.scale_factor = float(max(np.max(hi - lo), 1e-3) * _FRAME_MARGIN)
        self.schedule_render()

    # ---- rendering
    def schedule_render(self) -> None:
        self._render_timer.start()

    def render_now(self) -> None:
        if self.canvas is None:
            return
        if tuple(self.canvas.size) != self._size():
            self.canvas.size = self._size()
            # vispy's EGL canvas emits no resize event: without this the scene keeps its first size,
            # drawn small in one corner of a larger image
            self.canvas.central_widget.size = self.canvas.size
        rgb = np.ascontiguousarray(self.canvas.render(alpha=False)[..., :3])
        _release_egl(self.canvas)
        h, w, _ = rgb.shape
        self.image = QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
        self.renders += 1
        self.update()

    def paintEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        p = QPainter(self)
        shown = self.image is not None and self.drawn()
        p.fillRect(self.rect(), QColor("#101418") if shown else QColor("#fafafa"))
        if shown:
            p.drawImage(QRect(0, 0, self.image.width(), self.image.height()), self.image)
        else:
            p.setPen(QColor("#607d8b"))
            p.drawText(self.rect().adjusted(12, 12, -12, -12), Qt.AlignmentFlag.AlignCenter | Qt.TextFlag.TextWordWrap,
                       _NOTHING_YET_TEXT if self.track is not None and not self.track.empty else _EMPTY_TEXT)
        p.end()

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt's name
        super().resizeEvent(event)
        if self.canvas is not None:
            self.schedule_render()

    # ---- orbit camera
    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self._drag = event.position()

    def mouseMoveEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self._drag is None or self.view is None:
            return
        d = event.position() - self._drag
        self._drag = event.position()
        self.orbit(-0.5 * d.x(), 0.5 * d.y())

    def mouseReleaseEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        self._drag = None

    def wheelEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self.view is not None:
            self.zoom(0.9 ** (event.angleDelta().y() / 120))

    def orbit(self, azimuth_deg: float, elevation_deg: float) -> None:
        cam = self.view.camera
        cam.azimuth = cam.azimuth + azimuth_deg
        cam.elevation = max(-90.0, min(90.0, cam.elevation + elevation_deg))
        self.schedule_render()

    def zoom(self, factor: float) -> None:
        self.view.camera.scale_factor = self.view.camera.scale_factor * factor
        self.schedule_render()

    def grab_image(self) -> QImage:
        """The last rendered frame (for screenshots), or the widget as drawn."""
        if self.canvas is not None:
            self.render_now()
        return self.image.copy() if self.image is not None else self.grab().toImage()
