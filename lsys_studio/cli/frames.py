"""``frames FILE -o DIR``: the 3D view over a span of the development as PNG frames (and ``--video``),
headless (off-screen EGL), with a progress bar on stderr. The drawing is the studio's (``ui.frames``)."""

from __future__ import annotations

import sys

from lsys_studio.errors import UsageError
from lsys_studio.lang.loader import load

__all__ = ["register"]


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size must be WIDTHxHEIGHT (e.g. 640x480), not {text!r}") from None
    return w, h


def register(sub) -> None:
    p = sub.add_parser("frames", help="write the 3D view over a span of the development as PNG frames "
                                      "(and a video)")
    p.add_argument("file", metavar="FILE", help=".lsys or .cell program")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for frame_00000.png ...")
    p.add_argument("--fps", type=float, default=24.0, help="frames per second of the piece (default 24)")
    p.add_argument("--from", dest="start", type=float, default=0.0, metavar="BEATS", help="first beat (default 0)")
    p.add_argument("--to", dest="end", type=float, default=None, metavar="BEATS",
                   help="last beat (default: the end of the piece)")
    p.add_argument("--size", default="640x480", metavar="WxH", help="frame size in pixels (default 640x480)")
    p.add_argument("--video", metavar="FILE", help="also write a video (.mp4, .webm, .mkv, .mov, .gif)")
    p.add_argument("--azimuth", type=float, help="camera azimuth in degrees")
    p.add_argument("--elevation", type=float, help="camera elevation in degrees")
    p.set_defaults(func=cmd_frames)


def cmd_frames(args) -> int:
    from ui.frames import FrameSpec, write_frames  # the studio's drawing (vispy), loaded only here

    spec = FrameSpec(args.output, args.fps, args.start, args.end, _size(args.size), args.video,
                     args.azimuth, args.elevation)
    model = load(args.file)
    tty = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if tty or done == total or done % max(1, total // 20) == 0:
            bar = "#" * (30 * done // total)
            lead, tail = ("\r", "") if tty else ("", "\n")
            sys.stderr.write(f"{lead}frames [{bar:<30}] {done}/{total}{tail}")
            sys.stderr.flush()

    written = write_frames(model, spec, source=args.file, progress=progress)
    if tty:
        sys.stderr.write("\n")
    print(f"{len(written)} frames written to {args.output}" + (f", video {args.video}" if args.video else ""))
    return 0
