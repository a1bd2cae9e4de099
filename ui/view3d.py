"""The 3D view: what the developing system draws, with vispy, animated in step with the Conductor (the
form of the derivation step being heard; a cell program's pools at the time being heard: grids as
coloured squares, spatial cells as points, systems inside systems as nested squares), with an orbit
(turntable) camera.

The vispy SceneCanvas renders off screen (EGL, no window; :mod:`.scene_canvas`) and the view shows its
frames as images: an OpenGL widget inside the window would make Qt composite the whole window through
OpenGL on every repaint, which in software rendering (Mesa under Xvfb, remote desktops) costs far more
than the GUI thread may spend.
Dragging orbits the camera, the wheel zooms; a frame is rendered only when the form or the camera
changes. The canvas is made the first time there is something to draw (panels are built lazily).
"""

from __future__ import annotations

import time

import numpy as np
from PySide6.QtCore import QPointF, QRect, Qt, QTimer
from PySide6.QtGui import QColor, QImage, QPainter
from PySide6.QtWidgets import QWidget

from .scene_canvas import SceneRenderer, frame_bounds, geometry_arrays

__all__ = ["View3D", "geometry_arrays"]

_EMPTY_TEXT = ("Nothing to draw: this program has no turtle commands (F f + - & ^ \\ / | and so on, "
               "in its words or, for a cell program, its geom: lists). Open a program that draws to see it grow here.")
_NOTHING_YET_TEXT = ("Nothing drawn at this time: the word here has no turtle commands yet.\n"
                     "The form appears as the system grows (play, or click later in the time bar).")


class View3D(QWidget):
    """``set_track(track)`` (a GeometryTrack or a cell SceneTrack) then ``set_position(beats)``;
    ``canvas`` is the vispy SceneCanvas, ``frame_ms`` the last frames' render times."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.track = None
        self.current = None
        self.renderer: SceneRenderer | None = None
        self.image: QImage | None = None
        self.renders = 0
        self.frame_ms: list[float] = []  # render + read-back + image, per frame (the last 200)
        self._drag: QPointF | None = None
        self._framed = False
        self._render_timer = QTimer(self, singleShot=True, interval=15)
        self._render_timer.timeout.connect(self.render_now)
        self.setMinimumSize(160, 120)
        self.setMouseTracking(False)
        self.setToolTip("Drag to orbit, wheel to zoom")

    @property
    def canvas(self):
        return None if self.renderer is None else self.renderer.canvas

    @property
    def view(self):
        return None if self.renderer is None else self.renderer.view

    # ---- the off-screen canvas
    def ensure_canvas(self):
        if self.renderer is None:
            self.renderer = SceneRenderer(self._size())
        return self.renderer.canvas

    def _size(self) -> tuple[int, int]:
        return max(self.width(), 64), max(self.height(), 64)

    def release(self) -> None:
        """Close the vispy canvas and its OpenGL context (at window close)."""
        self._render_timer.stop()
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    # ---- content
    def set_track(self, track) -> None:
        self.track = track
        self.current = None
        self.image = None
        self._framed = False
        if track is not None and not track.empty:
            self.ensure_canvas()
            if any(hasattr(f, "grids") and f.grids for _s, f in track.frames[:1]):
                self.renderer.face_on()  # a grid is seen face on first, as the thesis draws it
            self.set_position(0.0)
        self.update()

    def set_position(self, beats: float, fit: bool = False) -> None:
        """Show the form in force at ``beats`` (rendered only when it changes). The camera frames the
        form the first time something is drawn (a form that starts empty is framed when it appears)."""
        if self.track is None or self.track.empty:
            return
        frame = self.track.at(beats)
        if frame is self.current and not fit:
            return
        self.current = frame
        if self.drawn() and not self._framed:
            fit, self._framed = True, True
        self._load(frame, fit)
        self.update()

    def drawn(self) -> bool:
        """Whether the frame shown now draws anything."""
        g = self.current
        if g is None:
            return False
        if hasattr(g, "drawn"):
            return g.drawn()
        return bool(len(g.lines) + len(g.cylinders) + len(g.primitives))

    def _geometry(self):
        g = self.current
        return g.geometry if hasattr(g, "grids") else g

    def segment_count(self) -> int:
        g = self._geometry()
        return 0 if g is None else len(g.lines) + len(g.cylinders)

    def cell_count(self) -> int:
        """How many grid cells and spatial cells the frame shown now draws."""
        g = self.current
        if not hasattr(g, "grids"):
            return 0
        return sum(x.rgb.shape[0] * x.rgb.shape[1] for x in g.grids) + \
            (0 if g.points is None else len(g.points.positions))

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Bounding box of every frame of the track, so the camera frames the grown form."""
        boxes = [b for _s, f in (self.track.frames if self.track is not None else ())
                 if (b := frame_bounds(f)) is not None]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def _load(self, frame, fit: bool) -> None:
        if self.renderer is None or frame is None:
            return
        self.renderer.load(frame)
        if fit:
            self.renderer.fit(self.bounds())
        self.schedule_render()

    # ---- rendering
    def schedule_render(self) -> None:
        self._render_timer.start()

    def render_now(self) -> None:
        if self.renderer is None:
            return
        t0 = time.perf_counter()
        self.renderer.resize(self._size())
        rgba = np.ascontiguousarray(self.renderer.render())
        h, w, _ = rgba.shape
        self.image = QImage(rgba.data, w, h, 4 * w, QImage.Format.Format_RGBX8888).copy()
        self.renders += 1
        self.frame_ms = [*self.frame_ms[-199:], 1000 * (time.perf_counter() - t0)]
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
        self.renderer.orbit(azimuth_deg, elevation_deg)
        self.schedule_render()

    def zoom(self, factor: float) -> None:
        self.renderer.zoom(factor)
        self.schedule_render()

    def grab_image(self) -> QImage:
        """The last rendered frame (for screenshots), or the widget as drawn."""
        if self.renderer is not None:
            self.render_now()
        return self.image.copy() if self.image is not None else self.grab().toImage()
