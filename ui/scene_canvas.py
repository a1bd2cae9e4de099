"""The 3D view's drawing, without a window: a vispy SceneCanvas rendered off screen (EGL) into RGB arrays.

One :class:`SceneRenderer` draws either a turtle Geometry (lines, cylinder axes, primitives as points) or a
cell :class:`~lsys_studio.interpret.cell_scene.CellScene` (its turtle geometry, every grid pool as a
textured square of one texel per cell, nearest-filtered so each cell is a flat square of its colour,
spatial cells as glyphs sized in world units, the systems' regions as grey outlines with their names). The studio's 3D view shows its frames as images; ``lsys-studio frames`` writes
them to files. The orbit camera is vispy's TurntableCamera.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["SceneRenderer", "Camera", "geometry_arrays", "frame_bounds", "offscreen_canvas", "release_egl"]

BACKGROUND = "#101418"
FRAME_MARGIN = 1.1  # the camera frames the grown form's bounding box with this much room
MAX_LABELS = 24  # at most this many systems are named in the view (the shallowest)


def geometry_arrays(geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(segment vertices (2n, 3), their colours (2n, 4), primitive centres (m, 3), colours (m, 4)) of a
    turtle Geometry: lines and cylinder axes as segments, primitives as points."""
    verts, colors = [np.zeros((0, 3))], [np.zeros((0, 4))]
    if geometry is None:
        return verts[0], colors[0], np.zeros((0, 3)), np.zeros((0, 4))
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


def _is_scene(frame) -> bool:
    return hasattr(frame, "grids")


def frame_bounds(frame) -> tuple[np.ndarray, np.ndarray] | None:
    """The bounding box (lo, hi) of what a frame (Geometry or CellScene) draws, or None."""
    geometry = frame.geometry if _is_scene(frame) else frame
    verts, _c, centres, _pc = geometry_arrays(geometry)
    pts = [verts, centres]
    if _is_scene(frame):
        for g in frame.grids:
            h, w = g.rgb.shape[:2]
            x, y, z = g.corner
            pts.append(np.array([[x, y, z], [x + w * g.cell, y - h * g.cell, z]]))
        if frame.points is not None:
            pts.append(frame.points.positions)
        for r in frame.outlines():
            x0, y0, x1, y1 = r.rect()
            pts.append(np.array([[x0, y0, r.corner[2]], [x1, y1, r.corner[2]]]))
    pts = np.concatenate(pts)
    if not len(pts):
        return None
    return pts.min(axis=0), pts.max(axis=0)


def offscreen_canvas(size: tuple[int, int], qt_fallback: bool = True):
    """A vispy SceneCanvas that renders without a window: EGL without a display server (Mesa's
    surfaceless platform) where it works, else (``qt_fallback``) a Qt OpenGL widget never shown."""
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")  # read when libEGL is first loaded
    from vispy import scene

    try:
        return scene.SceneCanvas(app="egl", keys=None, show=False, bgcolor=BACKGROUND, size=size)
    except Exception:  # noqa: BLE001 - no usable EGL: fall back to Qt's OpenGL
        if not qt_fallback:
            raise
        import vispy
        from PySide6.QtCore import Qt

        vispy.use(app="pyside6")
        canvas = scene.SceneCanvas(keys=None, show=False, bgcolor=BACKGROUND, size=size)
        canvas.native.setAttribute(Qt.WidgetAttribute.WA_DontShowOnScreen, True)
        canvas.show()
        return canvas


def release_egl(canvas) -> None:
    """Leave no EGL context current on this thread after a render: Mesa then refuses Qt's own (GLX)
    contexts on that thread, and any QOpenGLWidget of the process would stop drawing. vispy makes its
    context current again at the start of every render."""
    if getattr(canvas.app.backend_name, "lower", lambda: "")() != "egl":
        return
    from vispy.app.backends import _egl
    from vispy.ext import egl

    egl.eglMakeCurrent(_egl._EGL_DISPLAY, egl.EGL_NO_SURFACE, egl.EGL_NO_SURFACE, egl.EGL_NO_CONTEXT)


@dataclass(frozen=True)
class Camera:
    """The turntable camera's state as plain values, so the GUI thread can keep it while a render thread
    owns the vispy camera (``scale_factor`` None: vispy's own until something is framed)."""

    azimuth: float = 20.0
    elevation: float = 15.0
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale_factor: float | None = None

    def fitted(self, bounds: tuple[np.ndarray, np.ndarray] | None) -> Camera:
        """Framing the box ``bounds``."""
        if bounds is None:
            return self
        lo, hi = bounds
        return replace(self, center=tuple(float(x) for x in (lo + hi) / 2),
                       scale_factor=float(max(np.max(hi - lo), 1e-3) * FRAME_MARGIN))

    def face_on(self) -> Camera:
        """Looking straight at the x-y plane (a grid seen as the thesis's figures show it)."""
        return replace(self, azimuth=90.0, elevation=0.0)  # (+y up: azimuth 90 faces -z)

    def orbited(self, azimuth_deg: float, elevation_deg: float) -> Camera:
        return replace(self, azimuth=self.azimuth + azimuth_deg,
                       elevation=max(-90.0, min(90.0, self.elevation + elevation_deg)))

    def zoomed(self, factor: float) -> Camera:
        return self if self.scale_factor is None else replace(self, scale_factor=self.scale_factor * factor)


def _outline_segments(regions) -> tuple[np.ndarray, np.ndarray]:
    """The squares of ``regions`` as line segments (8 vertices each) and their colours: grey, lighter
    the deeper the system (the thesis's figures shade systems grey)."""
    seg, col = [], []
    for r in regions:
        x0, y0, x1, y1 = r.rect()
        z = r.corner[2]
        corners = [(x0, y1, z), (x1, y1, z), (x1, y0, z), (x0, y0, z)]
        for k in range(4):
            seg += [corners[k], corners[(k + 1) % 4]]
        grey = min(0.45 + 0.12 * r.depth, 0.9)
        col += [(grey, grey, grey, 1.0)] * 8
    return np.array(seg, float), np.array(col, float)


_GLYPHS = "".join(chr(c) for c in range(32, 127))  # what a system's name is written with: drawn once at start


class SceneRenderer:
    """A canvas, its turntable camera and the visuals of one frame; ``load(frame)`` then ``render()``."""

    def __init__(self, size: tuple[int, int], qt_fallback: bool = True) -> None:
        from vispy import scene

        self.canvas = offscreen_canvas(size, qt_fallback)
        self.view = self.canvas.central_widget.add_view()
        self.view.camera = scene.cameras.TurntableCamera(fov=40, elevation=15, azimuth=20, up="+y")
        self.lines = scene.visuals.Line(pos=np.zeros((2, 3)), connect="segments", color=(1, 1, 1, 1),
                                        parent=self.view.scene)
        self.markers = scene.visuals.Markers(parent=self.view.scene)
        self.cells = scene.visuals.Markers(scaling="scene", parent=self.view.scene)  # sizes in world units
        self.outlines = scene.visuals.Line(pos=np.zeros((2, 3)), connect="segments", color=(1, 1, 1, 1),
                                           parent=self.view.scene)
        self.labels = scene.visuals.Text("", color=(0.75, 0.78, 0.8, 1), font_size=7, anchor_x="left",
                                         anchor_y="bottom", method="gpu", parent=self.view.scene)  # the outlined systems' names
        # (glyphs made on the GPU: vispy's CPU distance field holds the GIL ~18 ms a glyph, in the render thread)
        self.axes = scene.visuals.XYZAxis(parent=self.view.scene)
        self.images: list = []  # one Image visual per grid pool, reused from frame to frame
        self._places: list = []  # each image's (scale, translate)
        self._warm_up()
        self.camera = Camera()
        self.set_camera(self.camera)

    def _warm_up(self) -> None:
        """Draw every kind of visual once, hidden from no one (the canvas is new): vispy builds a visual's
        shader programs (a regular expression over each shader's source that holds the GIL some 50 ms) and a
        label's glyphs the first time they are drawn, and that first time would otherwise fall when a piece
        starts playing. Nothing of it stays: every visual is hidden again, the labels emptied."""
        from vispy import scene

        dot, seg = np.zeros((1, 3), np.float32), np.zeros((2, 3), np.float32)
        grey = np.full((1, 4), 0.5, np.float32)
        self.lines.set_data(pos=seg, color=(1, 1, 1, 1), connect="segments", width=2)
        self.markers.set_data(dot, face_color=grey, size=8, edge_width=0)
        self.cells.set_data(dot, face_color=grey, size=np.full(1, 0.2), edge_width=0, symbol="disc")
        self.outlines.set_data(pos=seg, color=(1, 1, 1, 1), connect="segments", width=1)
        self.labels.text = [_GLYPHS]
        self.labels.pos = dot.astype(float)
        self.images.append(scene.visuals.Image(np.zeros((1, 1, 3), np.uint8), interpolation="nearest",
                                               clim=(0, 255), parent=self.view.scene))
        self._places.append(None)
        try:
            self.canvas.render(alpha=True)
        except RuntimeError as err:  # only a head start: a later draw builds what this one did not
            logging.getLogger(__name__).warning("3D view: the warm-up draw failed (%s)", err)
        release_egl(self.canvas)
        self.lines.visible = self.markers.visible = self.cells.visible = self.outlines.visible = False
        self.labels.visible = self.images[0].visible = False
        self.labels.text = ""

    def set_camera(self, camera: Camera) -> None:
        """Put the vispy camera in the state ``camera``."""
        cam = self.view.camera
        cam.azimuth, cam.elevation, cam.center = camera.azimuth, camera.elevation, camera.center
        if camera.scale_factor is not None:
            cam.scale_factor = camera.scale_factor
        self.camera = camera

    def load(self, frame) -> None:
        """Put ``frame`` (a turtle Geometry or a CellScene; None draws nothing) in the scene."""
        from vispy import scene
        from vispy.visuals.transforms import STTransform

        geometry = frame.geometry if _is_scene(frame) else frame
        verts, colors, centres, prim_colors = geometry_arrays(geometry)
        self.lines.visible = bool(len(verts))
        if len(verts):
            self.lines.set_data(pos=verts, color=colors, connect="segments", width=2)
        self.markers.visible = bool(len(centres))
        if len(centres):
            self.markers.set_data(centres, face_color=prim_colors, size=8, edge_width=0)
        grids = frame.grids if _is_scene(frame) else ()
        points = frame.points if _is_scene(frame) else None
        while len(self.images) < len(grids):
            self.images.append(scene.visuals.Image(np.zeros((1, 1, 3), np.uint8), interpolation="nearest",
                                                   clim=(0, 255), parent=self.view.scene))
            self._places.append(None)
        for k, image in enumerate(self.images):
            image.visible = k < len(grids)
            if k < len(grids):
                g = grids[k]
                image.set_data(g.rgb)
                place = ((g.cell, -g.cell, 1.0), tuple(g.corner))
                if self._places[k] != place:  # a new transform re-links the shaders: only when it moves
                    image.transform = STTransform(scale=place[0], translate=place[1])
                    self._places[k] = place
        self.cells.visible = points is not None and len(points.positions) > 0
        if self.cells.visible:
            sizes = points.sizes if points.sizes is not None else np.full(len(points.positions), 0.2)
            self.cells.set_data(points.positions, face_color=points.colours, size=np.maximum(sizes, 1e-6),
                                edge_width=0, symbol=list(points.symbols) or "disc")
        regions = frame.outlines() if _is_scene(frame) else ()
        self.outlines.visible = bool(regions)
        if regions:
            seg, col = _outline_segments(regions)
            self.outlines.set_data(pos=seg, color=col, connect="segments", width=1)
        named = sorted(regions, key=lambda r: r.depth)[:MAX_LABELS]
        self.labels.visible = bool(named)
        if named:
            self.labels.text = [r.system.rsplit("::", 1)[-1] for r in named]
            self.labels.pos = np.array([(r.corner[0] + 0.015 * r.side, r.corner[1] - 0.015 * r.side, r.corner[2])
                                        for r in named], float)
        self.axes.visible = not grids and not regions  # the axes would cross the cells' squares

    def fit(self, bounds: tuple[np.ndarray, np.ndarray] | None) -> None:
        """Frame the box ``bounds`` with the camera."""
        self.set_camera(self.camera.fitted(bounds))

    def face_on(self) -> None:
        """Look straight at the x-y plane (a grid seen as the thesis's figures show it)."""
        self.set_camera(self.camera.face_on())

    def resize(self, size: tuple[int, int]) -> None:
        if tuple(self.canvas.size) != tuple(size):
            self.canvas.size = size
            # vispy's EGL canvas emits no resize event: without this the scene keeps its first size,
            # drawn small in one corner of a larger image
            self.canvas.central_widget.size = self.canvas.size

    def render(self) -> np.ndarray:
        """The frame as an (h, w, 4) uint8 array (RGB and an opaque alpha: no copy to drop it)."""
        rgba = self.canvas.render(alpha=True)
        release_egl(self.canvas)
        return rgba

    def orbit(self, azimuth_deg: float, elevation_deg: float) -> None:
        self.set_camera(self.camera.orbited(azimuth_deg, elevation_deg))

    def zoom(self, factor: float) -> None:
        self.set_camera(self.camera.zoomed(factor))

    def close(self) -> None:
        native = self.canvas.native
        self.canvas.close()
        if hasattr(native, "deleteLater"):
            native.deleteLater()
