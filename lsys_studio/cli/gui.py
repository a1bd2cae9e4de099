"""``gui [FILE]``: open the desktop application (the ``ui`` package; Qt is imported only here)."""

from __future__ import annotations

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("gui", help="open the LSys Studio window (on FILE, or on a new composition)")
    p.add_argument("file", nargs="?", metavar="FILE", help=".lsys or .cell program to open")
    p.add_argument("--settings", metavar="PATH", help="settings file to use instead of the user's")
    p.set_defaults(func=cmd_gui)


def cmd_gui(args) -> int:
    from ui.app import run  # lazy: PySide6 is heavy and needs a display; the other commands run headless

    return run(args.file, settings_path=args.settings)
