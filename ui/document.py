"""The open document: its text, its latest valid model, undo/redo, atomic save, recent files, autosave.

The text is the truth a file holds; every change to it — typing, a tree edit, a players-panel edit —
is one command on a QUndoStack holding the old and new text, so undo is the same for all of them. A
tree edit produces a new immutable model; the language printer turns it into the new text. Unsaved
work is autosaved (off the GUI thread) into the settings folder's ``recovery/`` at most
``autosave_seconds`` after the first unsaved change, however steadily the typing goes on, and offered
back by the next start if this process dies before saving. Each recovery file has a lock file its
process holds (``flock``) while it runs: the kernel drops the lock when the process dies, so a file whose
lock is free is left work, whatever process now has the old PID.
"""

from __future__ import annotations

import fcntl
import json
import os
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QObject, QTimer, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from lsys_studio.export.atomic import atomic_write
from lsys_studio.lang.loader import kind_of_file
from lsys_studio.lang.program import Program

from .settings import Settings
from .worker import Worker

__all__ = ["Document", "Recovery", "RecoveredEdit", "model_text", "PRODUCT"]

PRODUCT = "LSys Studio"
_TYPING = 1  # merge id: consecutive keystrokes are one undo step


def model_text(model: Program) -> str:
    """The program text of a model, through its language's printer."""
    return model.to_text()


class _TextChange(QUndoCommand):
    def __init__(self, doc: Document, old: str, new: str, label: str, merge: bool, model=None,
                 old_model=None) -> None:
        super().__init__(label)
        self.doc, self.old, self.new, self.merge, self.model = doc, old, new, merge, model
        self.old_model = old_model  # a model edit knows the model it started from (valid or not)

    def id(self) -> int:  # noqa: A003 - Qt's name
        return _TYPING if self.merge else -1

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 - Qt's name
        if not (isinstance(other, _TextChange) and other.merge and other.old == self.new):
            return False
        self.new, self.model = other.new, other.model
        return True

    def redo(self) -> None:
        self.doc._set_text(self.new, self.model)

    def undo(self) -> None:
        self.doc._set_text(self.old, self.old_model)


class Document(QObject):
    """One program being edited. Signals carry the new value; ``model`` is None until a text parses."""

    textChanged = Signal(str)
    modelChanged = Signal(object)  # the model the tree shows (a tree edit's model at once, unchecked)
    modelChecked = Signal(object)  # a model parsed from the text: the one to develop and play
    diagnosticsChanged = Signal(list)
    pathChanged = Signal(object)
    dirtyChanged = Signal(bool)

    def __init__(self, settings: Settings, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.settings = settings
        self.path: Path | None = None
        self.kind = "lsys"
        self.text = ""
        self.model = None
        self.diagnostics: list = []
        self.generation = 0  # counts text changes, so a stale parse result is recognised
        self.undo_stack = QUndoStack(self)
        self.undo_stack.cleanChanged.connect(lambda clean: self.dirtyChanged.emit(not clean))
        self.recovery = Recovery(settings.recovery_folder)
        self._autosave = QTimer(self, singleShot=True)
        self._autosave.timeout.connect(self.autosave_now)
        self.undo_stack.indexChanged.connect(self._schedule_autosave)

    # ---- naming
    @property
    def display_name(self) -> str:
        return self.path.name if self.path is not None else f"untitled.{self.kind}"

    @property
    def title(self) -> str:
        """Window title with Qt's modified placeholder: ``sonata.cell[*] — LSys Studio``. It ends with the
        application's display name, so Qt does not append that name a second time."""
        return f"{self.display_name}[*] — {PRODUCT}"

    @property
    def dirty(self) -> bool:
        return not self.undo_stack.isClean()

    # ---- loading and saving
    def new(self, kind: str = "lsys", text: str = "") -> None:
        self.path, self.kind = None, kind
        self._reset(text)

    def open(self, path: str | Path) -> None:
        """Read ``path`` (raises OSError/UnicodeDecodeError with the file named)."""
        path = Path(path).resolve()
        text = path.read_text(encoding="utf-8")
        self.path, self.kind = path, kind_of_file(path)
        self.settings.add_recent(path)
        self.settings.last_folder = str(path.parent)
        self._reset(text)

    def restore(self, edit: RecoveredEdit) -> None:
        """Take back autosaved work: the saved file (if any) is the clean state, the edit is an undoable change."""
        path = Path(edit.path) if edit.path else None
        base = ""
        if path is not None and path.is_file():
            base = path.read_text(encoding="utf-8")
        self.path, self.kind = path, edit.kind
        self._reset(base)
        if edit.text != base:
            self.set_text(edit.text, "Recovered edit", merge=False)
        self.recovery.discard(edit)

    def save(self) -> Path:
        if self.path is None:
            raise ValueError("this document has no file yet: use save_as")
        return self.save_as(self.path)

    def save_as(self, path: str | Path) -> Path:
        """Write atomically (a half-written file never replaces the old one) and mark clean."""
        path = Path(path).resolve()
        with atomic_write(path, "w", encoding="utf-8") as f:
            f.write(self.text)
        if path != self.path:
            self.path, self.kind = path, kind_of_file(path)
            self.pathChanged.emit(path)
        self.settings.add_recent(path)
        self.undo_stack.setClean()
        self.recovery.clear()
        return path

    def close(self) -> None:
        """Forget the recovery file (the user chose what to do with unsaved work)."""
        self._autosave.stop()
        self.recovery.clear()

    # ---- edits
    def set_text(self, text: str, label: str = "Typing", merge: bool = True) -> None:
        """Replace the whole text as one undoable step (consecutive typing merges into one)."""
        if text != self.text:
            self.undo_stack.push(_TextChange(self, self.text, text, label, merge))

    def apply_model(self, model, label: str, text: str | None = None) -> None:
        """An edit made on the model, pushed as one undo step: ``text`` is the new program text (a tree edit
        splices the composer's text, see :mod:`lsys_studio.lang.source_splice`); without it the model is printed (players panel)."""
        text = model_text(model) if text is None else text
        if text != self.text:
            self.undo_stack.push(_TextChange(self, self.text, text, label, False, model, self.model))

    def set_parsed(self, generation: int, model, diagnostics: list) -> bool:
        """A parse of the text of ``generation`` finished; ignored (False) if the text changed since."""
        if generation != self.generation:
            return False
        self.diagnostics = list(diagnostics)
        self.diagnosticsChanged.emit(self.diagnostics)
        if model is not None:
            self.model = model
            self.modelChanged.emit(model)
            self.modelChecked.emit(model)
        return True

    # ---- autosave
    def autosave_now(self) -> None:
        if self.dirty:
            self.recovery.write(self.path, self.kind, self.text)
        else:
            self.recovery.clear()

    def _schedule_autosave(self, _index: int = 0) -> None:
        """Save at most ``autosave_seconds`` after the first unsaved change: later changes do not push the
        save back (a timer restarted by each keystroke never fires while someone types steadily)."""
        if not self._autosave.isActive():
            self._autosave.start(int(max(0.1, self.settings.autosave_seconds) * 1000))

    # ---- inside
    def _reset(self, text: str) -> None:
        self.undo_stack.clear()
        self.model, self.diagnostics = None, []
        self._set_text(text, None)
        self.undo_stack.setClean()
        self.pathChanged.emit(self.path)
        self.dirtyChanged.emit(False)

    def _set_text(self, text: str, model) -> None:
        self.text = text
        self.generation += 1
        self.textChanged.emit(text)
        if model is not None:  # a model edit: its model is valid at once (a parse will refresh positions)
            self.model = model
            self.modelChanged.emit(model)


@dataclass(frozen=True)
class RecoveredEdit:
    """Unsaved work found in the recovery folder: the document's file (or None) and its text."""

    file: Path  # the recovery file itself
    path: str | None
    kind: str
    text: str
    saved_at: float
    pid: int

    @property
    def name(self) -> str:
        return Path(self.path).name if self.path else f"untitled.{self.kind}"


def _lock_file(file: Path) -> Path:
    return file.with_suffix(".lock")


class Recovery:
    """One JSON file per running document in ``folder``, written off the GUI thread, atomically, and a
    ``.lock`` file beside it that this process holds locked (``flock``) for as long as the JSON exists."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.file = folder / f"{os.getpid()}-{uuid.uuid4().hex[:8]}.json"
        self._lock = threading.Lock()
        self._latest: dict | None = None  # the newest edit not yet on disk (older ones are skipped)
        self._draining = False  # a job writing ``_latest`` is queued or running
        self._worker = Worker("autosave")
        self._owner_fd: int | None = None  # the held lock on _lock_file(self.file)

    def _hold(self) -> None:
        """Take this document's lock before its first recovery file is written (drain thread)."""
        if self._owner_fd is None:
            fd = os.open(_lock_file(self.file), os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
            fcntl.flock(fd, fcntl.LOCK_EX)
            self._owner_fd = fd

    def _release(self) -> None:
        with self._lock:
            fd, self._owner_fd = self._owner_fd, None
        if fd is not None:
            _lock_file(self.file).unlink(missing_ok=True)
            os.close(fd)

    def write(self, path: Path | None, kind: str, text: str) -> None:
        entry = {"path": str(path) if path else None, "kind": kind, "text": text, "saved_at": time.time(),
                 "pid": os.getpid()}
        with self._lock:
            self._latest = entry
            if self._draining:
                return
            self._draining = True
        self._worker.submit("autosave", self._drain)

    def wait(self, timeout: float = 5.0) -> None:
        """Block until pending autosaves are on disk (tests, exit)."""
        self._worker.wait(timeout)

    def _drain(self) -> None:
        """(autosave thread) Write the newest edit until none is left."""
        try:
            while True:
                with self._lock:
                    entry, self._latest = self._latest, None
                    if entry is None:
                        self._draining = False
                        return
                self.folder.mkdir(parents=True, exist_ok=True)
                self._hold()
                with atomic_write(self.file, "w", encoding="utf-8") as f:
                    json.dump(entry, f)
        except BaseException:
            with self._lock:
                self._draining = False  # the next edit tries again
            raise

    def clear(self) -> None:
        self.wait()
        self.file.unlink(missing_ok=True)
        self._release()

    def pending(self) -> list[RecoveredEdit]:
        """Edits left by processes that are no longer running (their lock is free), newest first."""
        out = []
        for file in sorted(self.folder.glob("*.json")) if self.folder.is_dir() else ():
            if file == self.file or _owner_alive(file):
                continue
            try:
                data = json.loads(file.read_text(encoding="utf-8"))
                edit = RecoveredEdit(file, data.get("path"), data.get("kind", "lsys"), str(data["text"]),
                                     float(data.get("saved_at", 0)), int(data.get("pid", 0)))
            except (OSError, ValueError, KeyError, TypeError):
                continue
            out.append(edit)
        return sorted(out, key=lambda e: -e.saved_at)

    @staticmethod
    def discard(edit: RecoveredEdit) -> None:
        edit.file.unlink(missing_ok=True)
        _lock_file(edit.file).unlink(missing_ok=True)


def _owner_alive(file: Path) -> bool:
    """Whether the process that wrote recovery ``file`` still runs: it holds the lock on the file's
    ``.lock`` while it does (no lock file: written by a process that is gone, or by an older version)."""
    try:
        fd = os.open(_lock_file(file), os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # closing drops a lock taken here
    return False
