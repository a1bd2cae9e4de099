"""The one typed settings object of the application, stored with QSettings.

Every persistent preference (ports, sync source, time format, recent files, library folder, window
layout) is a typed attribute here, so no other module reads or writes QSettings keys by hand. Pass an
ini ``path`` to keep a test's settings apart from the user's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from PySide6.QtCore import QByteArray, QSettings, QStandardPaths

from .engine_bridge import SYNC_SOURCES  # the engine's list of sync sources: one place

__all__ = ["Settings", "TIME_FORMATS", "SYNC_SOURCES", "FRAME_RATES", "MAX_RECENT", "documents_folder",
           "evolved_folder"]

TIME_FORMATS = ("smpte", "bbt", "seconds")
FRAME_RATES = ("24", "25", "29.97df", "29.97", "30")
MAX_RECENT = 10


def documents_folder() -> Path:
    """The user's documents folder (XDG_DOCUMENTS_DIR on Linux, through Qt), else ~/Documents."""
    found = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.DocumentsLocation)
    return Path(found) if found else Path.home() / "Documents"


def evolved_folder(program: str | Path | None = None) -> Path:
    """Where evolved children are saved by default: ``Documents/LSys Studio/evolved/<program>``, never
    inside the installation or beside the examples in grammars/."""
    base = documents_folder() / "LSys Studio" / "evolved"
    return base / Path(program).stem if program else base


class _Setting:
    """A typed QSettings entry: ``Settings.sync_source`` reads and writes key ``transport/sync_source``."""

    def __init__(self, key: str, kind: type, default: Any, choices: tuple | None = None) -> None:
        self.key, self.kind, self.default, self.choices = key, kind, default, choices

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Settings | None, owner: type) -> Any:
        if obj is None:
            return self
        raw = obj.qsettings.value(self.key, None)
        if raw is None:
            return self.default
        try:
            value = _convert(raw, self.kind)
        except (TypeError, ValueError):
            return self.default
        if self.choices is not None and value not in self.choices:
            return self.default
        return value

    def __set__(self, obj: Settings, value: Any) -> None:
        value = _convert(value, self.kind)
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"setting {self.name} must be one of {', '.join(self.choices)}, not {value!r}")
        obj.qsettings.setValue(self.key, value)


def _convert(raw: Any, kind: type) -> Any:
    if kind is bool:
        return raw if isinstance(raw, bool) else str(raw).lower() in ("1", "true", "yes")
    if kind is list:
        if raw in ("", None):
            return []
        return [str(x) for x in raw] if isinstance(raw, list | tuple) else [str(raw)]
    if kind is QByteArray:
        return raw if isinstance(raw, QByteArray) else QByteArray(raw)
    return kind(raw)


class Settings:
    """Typed application settings; each attribute is read from and written to QSettings at once."""

    output_port = _Setting("midi/output_port", str, "synth")  # "synth": built-in; "": LSys Studio's virtual output
    soundfont = _Setting("synth/soundfont", str, "")  # "" = the first GM soundfont found in the standard places
    sync_port = _Setting("midi/sync_port", str, "")  # where MTC / MIDI clock comes in
    sync_source = _Setting("transport/sync_source", str, "internal", SYNC_SOURCES)
    time_format = _Setting("transport/time_format", str, "bbt", TIME_FORMATS)
    frame_rate = _Setting("transport/frame_rate", str, "25", FRAME_RATES)
    interval_ms = _Setting("transport/interval_ms", int, 40)  # the thesis's 40 ms update interval
    recent_files = _Setting("files/recent", list, [])
    last_folder = _Setting("files/last_folder", str, "")
    user_library = _Setting("library/user_folder", str, "")
    autosave_seconds = _Setting("files/autosave_seconds", float, 2.0)
    geometry = _Setting("window/geometry", QByteArray, QByteArray())
    window_state = _Setting("window/state", QByteArray, QByteArray())

    def __init__(self, path: str | Path | None = None) -> None:
        if path is None:
            self.qsettings = QSettings(QSettings.Format.IniFormat, QSettings.Scope.UserScope,
                                       "lsys-studio", "lsys-studio")
        else:
            self.qsettings = QSettings(str(path), QSettings.Format.IniFormat)

    @property
    def folder(self) -> Path:
        """The folder holding the settings file (recovery files live beside it)."""
        return Path(self.qsettings.fileName()).resolve().parent

    @property
    def recovery_folder(self) -> Path:
        """Where autosaved unsaved edits wait to be offered back after a crash."""
        return self.folder / "recovery"

    def add_recent(self, path: str | Path) -> list[str]:
        """Put ``path`` first in the recent files (no duplicates, at most MAX_RECENT); returns the list."""
        name = str(Path(path).resolve())
        recent = [name] + [p for p in self.recent_files if p != name]
        self.recent_files = recent[:MAX_RECENT]
        return self.recent_files

    def sync(self) -> None:
        """Write pending changes to disk now."""
        self.qsettings.sync()
