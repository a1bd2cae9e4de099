"""Starting the desktop application: ``run(path)`` opens the main window (``lsys-studio gui [FILE]``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

__all__ = ["main", "run", "create_app", "display_available", "preload_engine", "ENGINE_MODULES"]


def display_available() -> bool:
    """True where a window can be shown (an X or Wayland display, or a platform chosen explicitly)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                or os.environ.get("QT_QPA_PLATFORM") or sys.platform in ("darwin", "win32"))


#: Engine modules the window needs, imported before Qt: once PySide6 is loaded its import hook reads the
#: source of every module imported later (shibokensupport's __feature__ check), which adds up to a few
#: hundred milliseconds of start-up for the engine's modules.
ENGINE_MODULES = (
    "lsys_studio.lang.loader", "lsys_studio.lang.lsys_parser", "lsys_studio.lang.cell_parser", "lsys_studio.interpret.select",
    "lsys_studio.develop.cells", "lsys_studio.interpret.turtle", "lsys_studio.devices.midi_ports",
    "lsys_studio.midi.scheduler", "lsys_studio.midi.mtc", "lsys_studio.midi.clock", "lsys_studio.timing.tickers",
    "lsys_studio.timing.smpte", "lsys_studio.playback.conductor", "lsys_studio.music.gm",
    "lsys_studio.export.atomic", "lsys_studio.lang.tree_edit", "lsys_studio.interpret.form_track",
    "lsys_studio.playback.mixer", "numpy",
)


def preload_engine() -> None:
    """Import the engine's modules (those present in this build) before Qt; see ENGINE_MODULES."""
    import importlib

    for name in ENGINE_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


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
    preload_engine()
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
