"""The 3D view over a span of the development written as PNG frames (and a video): ``lsys-studio frames``
and the studio's File > Export frames. Headless: the same off-screen renderer as the view (EGL).

A frame is the view at beat ``beats_at(start_s + k / fps)`` of the piece's tempo: an L-system draws the
derivation step heard then (the studio's geometry track), a cell program its pools and turtle commands
at that time (a world developed forward once, frame after frame). Inputs are bounded: at most
:data:`MAX_FRAMES` frames of at most :data:`MAX_SIDE` pixels a side.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lsys_studio.errors import UsageError
from lsys_studio.export.atomic import atomic_path, check_output, check_output_folder
from lsys_studio.export.png import write_png

__all__ = ["FrameSpec", "write_frames", "MAX_FRAMES", "MAX_SIDE", "MAX_FPS"]

MAX_FRAMES = 20_000
MAX_SIDE = 4096
MAX_FPS = 240.0


@dataclass(frozen=True)
class FrameSpec:
    """What to write: ``fps`` frames per second of the piece from beat ``start`` to beat ``end`` (None:
    the end of the piece), ``size`` (width, height) pixels, into ``folder`` (``frame_00000.png`` ...),
    and ``video`` (an .mp4/.webm/.gif file) when given."""

    folder: str
    fps: float = 24.0
    start: float = 0.0
    end: float | None = None
    size: tuple[int, int] = (640, 480)
    video: str | None = None
    azimuth: float | None = None
    elevation: float | None = None


def _check(spec: FrameSpec, source: str | None) -> None:
    if not 0 < spec.fps <= MAX_FPS:
        raise UsageError(f"--fps must be more than 0 and at most {MAX_FPS:g}, not {spec.fps:g}")
    w, h = spec.size
    if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
        raise UsageError(f"--size must be 16..{MAX_SIDE} pixels a side, not {w}x{h}")
    if spec.start < 0 or (spec.end is not None and spec.end < spec.start):
        raise UsageError(f"--from/--to must be 0 <= from <= to beats, not {spec.start:g}..{spec.end}")
    check_output_folder(spec.folder, "frames folder")
    if spec.video is not None:
        check_output(spec.video, "video")
        if Path(spec.video).suffix.lower() not in (".mp4", ".webm", ".gif", ".mkv", ".mov"):
            raise UsageError(f"--video: {spec.video}: the file must end in .mp4, .webm, .mkv, .mov or .gif")
    if source is not None:
        src = os.path.realpath(source)
        for out in (spec.folder, spec.video):
            if out is not None and os.path.realpath(out) == src:
                raise UsageError(f"{out}: the output is the program being read")


def _times(spec: FrameSpec, tempo, end_beats: float) -> list[float]:
    end = end_beats if spec.end is None else spec.end
    s0, s1 = float(tempo.seconds_at(spec.start)), float(tempo.seconds_at(end))
    n = int(np.floor((s1 - s0) * spec.fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise UsageError(f"{n:,} frames asked for ({s1 - s0:.1f} s at {spec.fps:g} fps): at most {MAX_FRAMES:,}; "
                         "lower --fps or shorten --from/--to")
    return [float(tempo.beats_at(s0 + k / spec.fps)) for k in range(n)]


def write_frames(model, spec: FrameSpec, source: str | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[str]:
    """Write the frames (and the video) of ``model``; the PNG paths written, in order."""
    from lsys_studio.interpret.form_track import FormRecorder
    from lsys_studio.interpret.select import development_for, perform

    from .engine_bridge import OPEN_ENDED_BEATS
    from .scene_canvas import SceneRenderer, frame_bounds

    _check(spec, source)
    dev = development_for(model)
    is_cell = getattr(model, "kind", None) == "cell"
    if is_cell:
        from lsys_studio.interpret.cell_scene import cell_scene

        length = dev.end_beats
        end_beats = float(length) if length is not None else OPEN_ENDED_BEATS
        tempo = perform(development_for(model), beats=min(end_beats, 1.0)).tempo_map()
        def frame_at(beats: float):
            return cell_scene(dev, beats)

        track = None
    else:
        form = FormRecorder(model, dev)  # the words this development plays, as the studio draws them
        performance = perform(dev, beats=None if dev.end_beats is not None else OPEN_ENDED_BEATS)
        tempo, end_beats = performance.tempo_map(), performance.end_beats
        track = form.track(performance)
        frame_at = track.at
    times = _times(spec, tempo, end_beats)
    folder = Path(spec.folder)
    folder.mkdir(exist_ok=True)
    renderer = SceneRenderer(spec.size, qt_fallback=False)
    writer = None
    written: list[str] = []
    try:
        if spec.video is not None:
            import imageio.v2 as imageio

            video_tmp = atomic_path(spec.video)
            video_path = video_tmp.__enter__()
            writer = imageio.get_writer(video_path, fps=spec.fps, macro_block_size=1) \
                if not spec.video.lower().endswith(".gif") else imageio.get_writer(video_path, duration=1 / spec.fps)
        framed = False
        grid_seen = False
        for k, beats in enumerate(times):
            frame = frame_at(beats)
            renderer.load(frame)
            if frame is not None and not framed:
                bounds = _track_bounds(track) if track is not None else frame_bounds(frame)
                if bounds is not None:
                    renderer.fit(bounds)
                    framed = True
            if not grid_seen and hasattr(frame, "flat") and frame.flat():  # pools face on, as in the thesis
                renderer.face_on()
                grid_seen = True
            if spec.azimuth is not None:
                renderer.set_camera(replace(renderer.camera, azimuth=spec.azimuth))
            if spec.elevation is not None:
                renderer.set_camera(replace(renderer.camera, elevation=spec.elevation))
            rgb = renderer.render()[..., :3]
            path = folder / f"frame_{k:05d}.png"
            write_png(path, rgb / 255.0)
            written.append(str(path))
            if writer is not None:
                writer.append_data(np.ascontiguousarray(rgb))
            if progress is not None:
                progress(k + 1, len(times))
        if writer is not None:
            writer.close()
            writer = None
            video_tmp.__exit__(None, None, None)
    except BaseException as exc:
        if writer is not None:
            writer.close()
            video_tmp.__exit__(type(exc), exc, exc.__traceback__)
        raise
    finally:
        renderer.close()
    return written


def _track_bounds(track):
    from .scene_canvas import frame_bounds

    boxes = [b for _s, f in track.frames if (b := frame_bounds(f)) is not None]
    if not boxes:
        return None
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)
