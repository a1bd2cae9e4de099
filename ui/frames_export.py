"""File > Export frames…: the 3D view over the whole piece as PNG frames and an .mp4, written by
``lsys-studio frames`` in a child process (its own off-screen EGL context; the GUI thread never renders
them), with a progress dialog fed by the command's progress bar."""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

from PySide6.QtCore import QObject, QProcess, Signal
from PySide6.QtWidgets import QProgressDialog, QWidget

__all__ = ["FramesExport"]

_PROGRESS = re.compile(r"(\d+)/(\d+)")


class FramesExport(QObject):
    """One export: ``start()``; ``finished(ok, message)`` when the child is done (or cancelled)."""

    finished = Signal(bool, str)

    def __init__(self, parent: QWidget, text: str, kind: str, folder: str, fps: float = 24.0,
                 size: tuple[int, int] = (640, 480)) -> None:
        super().__init__(parent)
        self._tmp = tempfile.TemporaryDirectory(prefix="lsys-frames-")
        self.program = Path(self._tmp.name) / f"program.{kind}"  # the editor's text, saved or not
        self.program.write_text(text, encoding="utf-8")
        self.folder = folder
        self.video = str(Path(folder) / f"{Path(folder).name}.mp4")
        self.args = ["-m", "lsys_studio.cli", "frames", str(self.program), "-o", folder, "--fps", f"{fps:g}",
                     "--size", f"{size[0]}x{size[1]}", "--video", self.video]
        self.process = QProcess(self)
        self.process.readyReadStandardError.connect(self._progress)
        self.process.finished.connect(self._done)
        self.dialog = QProgressDialog("Writing frames…", "Cancel", 0, 1, parent)
        self.dialog.setWindowTitle("Export frames")
        self.dialog.canceled.connect(self.process.kill)
        self._errors = ""

    def start(self) -> None:
        self.dialog.show()
        self.process.start(sys.executable, self.args)

    def _progress(self) -> None:
        text = bytes(self.process.readAllStandardError()).decode(errors="replace")
        self._errors = (self._errors + text)[-2000:]
        found = _PROGRESS.findall(text)
        if found:
            done, total = (int(x) for x in found[-1])
            self.dialog.setMaximum(total)
            self.dialog.setValue(done)

    def _done(self, code: int, _status) -> None:
        self.dialog.reset()
        self._tmp.cleanup()
        if code == 0:
            self.finished.emit(True, f"frames written to {self.folder} (and {self.video})")
        else:
            lines = [ln for ln in self._errors.splitlines() if ln.strip() and not ln.startswith("frames [")]
            self.finished.emit(False, lines[-1] if lines else "frames export cancelled")
