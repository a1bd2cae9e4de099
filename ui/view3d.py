"""The 3D view: what the developing system draws, with vispy, animated in step with the Conductor (the
form of the derivation step being heard; a cell program's pools at the time being heard: grids as
coloured squares, spatial cells as glyphs sized and coloured by their geom, systems inside systems as
nested regions), with an orbit (turntable) camera.

The vispy SceneCanvas renders off screen (EGL, no window; :mod:`.scene_canvas`) in the view's own render
thread, with its own EGL context, and the view shows its frames as images: the GUI thread only posts what
to draw (the frame and the camera) and paints the image that comes back. One render is in flight at a
time; positions that arrive meanwhile are coalesced into the next render (frames are dropped, never
queued), so a slow software rasteriser (llvmpipe under Xvfb) slows the picture, never the window. An
OpenGL widget inside the window would make Qt composite the whole window through OpenGL on every
repaint, which in software rendering costs far more than the GUI thread may spend.
Dragging orbits the camera, the wheel zooms; a frame is rendered only when the form or the camera
changes. The canvas is made the first time there is something to draw (panels are built lazily).
Where EGL cannot run, the canvas is a hidden Qt OpenGL widget and renders on the GUI thread, as Qt requires.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QPointF, QRect, Qt
from PySide6.QtGui import QColor, QImage, QPainter
from PySide6.QtWidgets import QWidget

from .scene_canvas import Camera, SceneRenderer, frame_bounds, geometry_arrays
from .worker import Worker

__all__ = ["View3D", "geometry_arrays"]

_EMPTY_TEXT = ("Nothing to draw: this program has no turtle commands (F f + - & ^ \\ / | and so on, "
               "in its words or, for a cell program, its geom: lists). Open a program that draws to see it grow here.")
_NOTHING_YET_TEXT = ("Nothing drawn at this time: the word here has no turtle commands yet.\n"
                     "The form appears as the system grows (play, or click later in the time bar).")
RENDER_TIMEOUT_S = 60.0  # a synchronous render (tests, screenshots) waits at most this long


@dataclass(frozen=True)
class _Request:
    """What one render draws: the frame, the camera and the image size, numbered in the order asked."""

    serial: int
    frame: object
    camera: Camera
    size: tuple[int, int]


class _Painter:
    """The render thread's side: the SceneRenderer (made there, so its EGL context is current only there)
    and the frame it holds. Only the render thread touches it."""

    def __init__(self, qt_fallback: bool) -> None:
        self.qt_fallback = qt_fallback
        self.renderer: SceneRenderer | None = None
        self.loaded: object = None

    def render(self, req: _Request) -> tuple[int, QImage, float]:
        t0 = time.perf_counter()
        if self.renderer is None:
            self.renderer = SceneRenderer(req.size, qt_fallback=self.qt_fallback)
        r = self.renderer
        if req.frame is not self.loaded:
            r.load(req.frame)
            self.loaded = req.frame
        r.set_camera(req.camera)
        r.resize(req.size)
        rgba = np.ascontiguousarray(r.render())
        h, w, _ = rgba.shape
        image = QImage(rgba.data, w, h, 4 * w, QImage.Format.Format_RGBX8888).copy()
        return req.serial, image, 1000 * (time.perf_counter() - t0)

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
            self.loaded = None


class View3D(QWidget):
    """``set_track(track)`` (a GeometryTrack or a cell SceneTrack) then ``set_position(beats)``;
    ``canvas`` is the vispy SceneCanvas, ``frame_ms`` the last frames' render times."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.track = None
        self.current = None
        self.camera = Camera()  # the GUI's copy; each render carries it to the render thread
        self.image: QImage | None = None
        self.renders = 0
        self.dropped = 0  # frames never rendered because a newer one was asked for while a render ran
        self.frame_ms: list[float] = []  # render + read-back + image in the render thread, per frame (last 200)
        self._drag: QPointF | None = None
        self._framed = False
        self._worker: Worker | None = Worker("view3d-render", self)  # the render thread
        self._worker.done.connect(self._rendered)
        self._painter = _Painter(qt_fallback=False)  # used in the render thread only
        self._gui_painter: _Painter | None = None  # no EGL: a Qt canvas rendering on the GUI thread
        self._serial = 0
        self._in_flight = 0  # serial of the render running, 0 when none
        self._dirty = False  # something changed while a render ran: render again when it is back
        self._shown = 0  # serial of the image shown
        self.setMinimumSize(160, 120)
        self.setMouseTracking(False)
        self.setToolTip("Drag to orbit, wheel to zoom")

    @property
    def renderer(self) -> SceneRenderer | None:
        """The SceneRenderer (it lives in the render thread: read it, never drive it from here)."""
        return self._gui_painter.renderer if self._gui_painter is not None else self._painter.renderer

    @property
    def canvas(self):
        return None if self.renderer is None else self.renderer.canvas

    @property
    def threaded(self) -> bool:
        """Whether frames render in the view's own thread (EGL), not on the GUI thread (Qt's OpenGL)."""
        return self._gui_painter is None

    # ---- the off-screen canvas
    def ensure_canvas(self) -> None:
        """Nothing to make here: the render thread makes its canvas with its first frame."""

    def _size(self) -> tuple[int, int]:
        return max(self.width(), 64), max(self.height(), 64)

    def release(self) -> None:
        """Close the vispy canvas and its OpenGL context (at window close), in the thread that made it."""
        worker, self._worker = self._worker, None
        if worker is not None:
            future = worker.submit("close", self._painter.close)
            if future is not None:
                try:
                    future.result(RENDER_TIMEOUT_S)
                except Exception:  # noqa: BLE001, S110 - closing anyway; the failure was printed
                    pass
            worker.shutdown(wait=False)
        if self._gui_painter is not None:
            self._gui_painter.close()

    # ---- content
    def set_track(self, track) -> None:
        self.track = track
        self.current = None
        self.image = None
        self._framed = False
        if track is not None and not track.empty:
            if any(hasattr(f, "flat") and f.flat() for _s, f in track.frames[:1]):
                self.camera = self.camera.face_on()  # pools are seen face on first, as the thesis draws them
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
        if frame is None:
            return
        if fit:
            self.camera = self.camera.fitted(self.bounds())
        self.schedule_render()

    # ---- rendering
    def schedule_render(self) -> None:
        """Render the current frame with the current camera: now if no render is running, else once the
        running one is back (what was asked meanwhile is dropped for the newest)."""
        if self.current is None:
            return
        if not self.threaded:
            self.render_now()
            return
        if self._in_flight:
            if self._dirty:
                self.dropped += 1
            self._dirty = True
            return
        self._submit()

    def _request(self) -> _Request:
        self._serial += 1
        return _Request(self._serial, self.current, self.camera, self._size())

    def _submit(self, box: list | None = None):
        """Post a render of what is current; ``box`` receives its result too (a synchronous render)."""
        if self._worker is None:
            return None
        req = self._request()
        self._in_flight, self._dirty = req.serial, False
        painter = self._painter

        def job(req: _Request):
            result = painter.render(req)
            if box is not None:
                box.append(result)
            return result

        future = self._worker.submit("render", job, req)
        if future is None:
            self._in_flight = 0
        return future

    def _rendered(self, _name: str, result: object) -> None:
        """(GUI thread) A render is back: show it unless a newer one was shown; render again if asked."""
        if _name != "render":
            return
        if isinstance(result, Exception):
            self._in_flight = 0
            if self._gui_painter is None and self._painter.renderer is None:  # no EGL: render on this thread
                self._gui_painter = _Painter(qt_fallback=True)
                self.render_now()
            return
        serial, image, ms = result
        if serial == self._in_flight:
            self._in_flight = 0
        self._show(serial, image, ms)
        if not self._in_flight and self._dirty:
            self._submit()

    def _show(self, serial: int, image: QImage, ms: float) -> None:
        if serial <= self._shown:
            return
        self._shown = serial
        self.image = image
        self.renders += 1
        self.frame_ms = [*self.frame_ms[-199:], ms]
        self.update()

    def render_now(self) -> None:
        """Render the current frame and wait for it (tests, screenshots; the Qt fallback always)."""
        if self.current is None:
            return
        if self._gui_painter is not None:
            self._show(*self._gui_painter.render(self._request()))
            return
        box: list = []
        future = self._submit(box)
        if future is None:
            return
        future.result(RENDER_TIMEOUT_S)  # the job hands its own errors back through ``done``
        if box:
            self._rendered("render", box[0])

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
        if self.image is not None:
            self.schedule_render()

    # ---- orbit camera
    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self._drag = event.position()

    def mouseMoveEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self._drag is None or self.current is None:
            return
        d = event.position() - self._drag
        self._drag = event.position()
        self.orbit(-0.5 * d.x(), 0.5 * d.y())

    def mouseReleaseEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        self._drag = None

    def wheelEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self.current is not None:
            self.zoom(0.9 ** (event.angleDelta().y() / 120))

    def orbit(self, azimuth_deg: float, elevation_deg: float) -> None:
        self.camera = self.camera.orbited(azimuth_deg, elevation_deg)
        self.schedule_render()

    def zoom(self, factor: float) -> None:
        self.camera = self.camera.zoomed(factor)
        self.schedule_render()

    def grab_image(self) -> QImage:
        """The current frame rendered now (for screenshots), or the widget as drawn."""
        if self.current is not None:
            self.render_now()
        return self.image.copy() if self.image is not None else self.grab().toImage()
