"""Starting the desktop application: ``run(path)`` opens the main window (``lsys-studio gui [FILE]``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

__all__ = ["main", "run", "create_app", "display_available"]


def display_available() -> bool:
    """True where a window can be shown (an X or Wayland display, or a platform chosen explicitly)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                or os.environ.get("QT_QPA_PLATFORM") or sys.platform in ("darwin", "win32"))


def create_app(argv: list[str] | None = None):
    """The QApplication (made once), named for QSettings and the window system."""
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance()
    if app is None:
        app = QApplication(list(argv or ["lsys-studio"]))
    app.setApplicationName("LSys Studio")
    app.setOrganizationName("lsys-studio")
    app.setApplicationDisplayName("LSys Studio")
    app.setDesktopFileName("lsys-studio")
    return app


def run(path: str | Path | None = None, *, settings_path: str | Path | None = None) -> int:
    """Open the main window on ``path`` (or a new composition) and run until it is closed."""
    from lsys_studio.errors import UsageError

    if not display_available():
        raise UsageError("no display to open a window on (DISPLAY is not set); "
                         "use `lsys-studio render` for files without a window")
    if path is not None and not Path(path).is_file():
        raise UsageError(f"no such file: {path}")
    app = create_app()
    from .main_window import MainWindow
    from .settings import Settings

    window = MainWindow(Settings(settings_path), path)
    window.show()
    print(f"LSys Studio: window open ({window.windowTitle().replace('[*]', '')})", flush=True)
    return int(app.exec())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lsys-studio gui", description="Open the LSys Studio window.")
    parser.add_argument("file", nargs="?", help=".lsys or .cell program to open")
    parser.add_argument("--settings", help="settings file to use (default: the user's)")
    args = parser.parse_args(argv)
    return run(args.file, settings_path=args.settings)
