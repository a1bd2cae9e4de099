"""The program editor: a plain-text editor with syntax highlighting for ``.lsys``/``.cell`` and live checking.

Checking parses the text on a debounce timer in a worker thread (never on the GUI thread) and marks each
diagnostic — the same :class:`~lsys_studio.errors.Diagnostic` the CLI prints — with a wavy underline at
its line and column (red for errors, amber for warnings). The highlighter's word lists come from the
engine's own tables (functions, constants, player commands), so a new built-in is coloured at once.
"""

from __future__ import annotations

import re
from pathlib import Path

from PySide6.QtCore import QEvent, QObject, QRect, QSize, Qt, QTimer, Signal
from PySide6.QtGui import (
    QColor,
    QFont,
    QFontDatabase,
    QKeySequence,
    QPainter,
    QSyntaxHighlighter,
    QTextCharFormat,
    QTextCursor,
)
from PySide6.QtWidgets import QPlainTextEdit, QTextEdit, QWidget

from lsys_studio.errors import Diagnostic, LSysError, SourceError
from lsys_studio.lang.loader import parse_program

from .worker import Worker

__all__ = ["SourceEditor", "Highlighter", "LiveChecker", "KEYWORDS"]

#: Statement keywords of the two languages (thesis 5.3/11.6.2 for .lsys, 9.3 for .cell).
KEYWORDS = {
    "lsys": ("axiom", "module", "equiv", "ignore", "resolve", "seed", "set", "lsystem", "player", "interpret",
             "meter", "first", "random", "specific", "specific-random", "all", "final"),
    "cell": ("system", "module", "rules", "geom", "integer", "int", "real", "vector", "string", "rate", "me",
             "age", "time", "timestep", "seed", "set"),
}
DEBOUNCE_MS = 300


def _rule(pattern: str, color: str, bold: bool = False, italic: bool = False) -> tuple[re.Pattern, QTextCharFormat]:
    fmt = QTextCharFormat()
    fmt.setForeground(QColor(color))
    if bold:
        fmt.setFontWeight(QFont.Weight.Bold)
    fmt.setFontItalic(italic)
    return re.compile(pattern), fmt


def _words(names) -> str:
    names = sorted({re.escape(n) for n in names if n}, key=len, reverse=True)
    return r"(?<![\w#&@])(?:" + "|".join(names) + r")(?![\w#&@])"


class Highlighter(QSyntaxHighlighter):
    """Colours keywords, built-in functions and constants, player commands, note names, numbers,
    strings, arrows and comments (``//`` and ``/* */`` across lines)."""

    def __init__(self, document, kind: str = "lsys") -> None:
        super().__init__(document)
        from lsys_studio.lang.functions import CONSTANTS, FUNCTIONS
        from lsys_studio.music.commands import BY_NAME

        self.kind = kind
        self.rules = [
            _rule(_words(KEYWORDS.get(kind, ())), "#1f5fbf", bold=True),
            _rule(_words(FUNCTIONS), "#7a3e9d"),
            _rule(_words(CONSTANTS), "#a0522d", bold=True),
            _rule(_words(BY_NAME), "#0b7a75"),
            _rule(r"(?<![\w#&@])[A-Ga-g][#&@]*[0-9]?(?![\w])", "#2e7d32", bold=True),
            _rule(r"(?<![\w.])\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", "#b5651d"),
            _rule(r"->|<|>|::", "#c62828", bold=True),
            _rule(r"^\s*#\s*\w+", "#6d4c41", bold=True),
            _rule(r'"[^"\n]*"', "#8e24aa"),
        ]
        self.comment = QTextCharFormat()
        self.comment.setForeground(QColor("#7f8c8d"))
        self.comment.setFontItalic(True)

    def highlightBlock(self, text: str) -> None:  # noqa: N802 - Qt's name
        for pattern, fmt in self.rules:
            for m in pattern.finditer(text):
                self.setFormat(m.start(), m.end() - m.start(), fmt)
        # comments last, so they win; block state 1 = inside /* ... */
        self.setCurrentBlockState(0)
        start = 0 if self.previousBlockState() == 1 else -1
        i = 0
        while i <= len(text):
            if start < 0:
                line = text.find("//", i)
                block = text.find("/*", i)
                if line >= 0 and (block < 0 or line < block):
                    self.setFormat(line, len(text) - line, self.comment)
                    return
                if block < 0:
                    return
                start, i = block, block + 2
            end = text.find("*/", i)
            if end < 0:
                self.setFormat(start, len(text) - start, self.comment)
                self.setCurrentBlockState(1)
                return
            self.setFormat(start, end + 2 - start, self.comment)
            start, i = -1, end + 2


class _Gutter(QWidget):
    def __init__(self, editor: SourceEditor) -> None:
        super().__init__(editor)
        self.editor = editor

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt's name
        return QSize(self.editor.gutter_width(), 0)

    def paintEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self.editor.paint_gutter(event)


class SourceEditor(QPlainTextEdit):
    """Monospaced program editor with line numbers and diagnostics underlined in place.

    Undo/redo are the document's (one stack for typing and tree edits), so the widget's own are off and
    its Ctrl+Z/Ctrl+Shift+Z reach the window's actions.
    """

    def __init__(self, kind: str = "lsys", parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setFont(QFontDatabase.systemFont(QFontDatabase.SystemFont.FixedFont))
        self.setLineWrapMode(QPlainTextEdit.LineWrapMode.NoWrap)
        self.setUndoRedoEnabled(False)
        self.setTabStopDistance(4 * self.fontMetrics().horizontalAdvance(" "))
        self.highlighter = Highlighter(self.document(), kind)
        self.diagnostics: list[Diagnostic] = []
        self.painted_marks: dict[int, str] = {}  # line -> colour of its number as last painted (marked only)
        self._gutter = _Gutter(self)
        self.blockCountChanged.connect(self._update_margin)
        self.updateRequest.connect(self._scroll_gutter)
        self._update_margin()

    def set_kind(self, kind: str) -> None:
        if kind != self.highlighter.kind:
            self.highlighter.setDocument(None)
            self.highlighter = Highlighter(self.document(), kind)

    # ---- text from the document, keeping the cursor where it was
    def set_text_keep_cursor(self, text: str) -> None:
        if text == self.toPlainText():
            return
        pos = self.textCursor().position()
        bar = self.verticalScrollBar().value()
        self.blockSignals(True)
        self.setPlainText(text)
        self.blockSignals(False)
        cursor = self.textCursor()
        cursor.setPosition(min(pos, len(text)))
        self.setTextCursor(cursor)
        self.verticalScrollBar().setValue(bar)
        self.textChanged.emit()

    def go_to(self, line: int, column: int = 1, length: int = 0) -> None:
        """Put the cursor at 1-based ``line``/``column`` (selecting ``length`` characters) and show it."""
        start, end = self._span(line, column, length)
        cursor = self.textCursor()
        cursor.setPosition(start)
        cursor.setPosition(end, QTextCursor.MoveMode.KeepAnchor)
        self.setTextCursor(cursor)
        self.centerCursor()

    # ---- diagnostics
    def set_diagnostics(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        marks = []
        for d in self.diagnostics:
            sel = QTextEdit.ExtraSelection()
            fmt = sel.format
            color = QColor("#d32f2f") if d.severity == "error" else QColor("#f9a825")
            fmt.setUnderlineStyle(QTextCharFormat.UnderlineStyle.WaveUnderline)
            fmt.setUnderlineColor(color)
            fmt.setBackground(QColor(color.red(), color.green(), color.blue(), 40))
            fmt.setToolTip(d.message)
            start, end = self._span(d.line, d.column, max(1, d.length))
            cursor = QTextCursor(self.document())
            cursor.setPosition(start)
            cursor.setPosition(end, QTextCursor.MoveMode.KeepAnchor)
            sel.cursor = cursor
            marks.append(sel)
        self.setExtraSelections(marks)
        self._gutter.update()  # the line numbers' marks follow the check (a fixed error's red goes at once)

    def marked_spans(self) -> list[tuple[int, int, int, str]]:
        """(line, column, length, text) of each underlined span, 1-based, as the user sees them."""
        out = []
        for sel in self.extraSelections():
            c = sel.cursor
            block = self.document().findBlock(c.selectionStart())
            out.append((block.blockNumber() + 1, c.selectionStart() - block.position() + 1,
                        c.selectionEnd() - c.selectionStart(), c.selectedText()))
        return out

    def _span(self, line: int, column: int, length: int) -> tuple[int, int]:
        doc = self.document()
        block = doc.findBlockByNumber(max(0, min(line, doc.blockCount()) - 1))
        text_len = block.length() - 1  # without the paragraph separator
        col = max(0, column - 1)
        if col >= text_len and text_len > 0 and length > 0:  # at the end of the line: mark its last character
            col = text_len - 1
        start = block.position() + min(col, max(text_len, 0))
        end = block.position() + min(col + length, max(text_len, col + (1 if length else 0)))
        return start, min(end, doc.characterCount() - 1)

    # ---- undo belongs to the document
    def event(self, e) -> bool:
        if e.type() == QEvent.Type.ShortcutOverride and (
                e.matches(QKeySequence.StandardKey.Undo) or e.matches(QKeySequence.StandardKey.Redo)):
            e.ignore()
            return False
        return super().event(e)

    # ---- line-number gutter
    def gutter_width(self) -> int:
        digits = len(str(max(1, self.blockCount())))
        return 10 + self.fontMetrics().horizontalAdvance("9") * max(3, digits)

    def _update_margin(self, _count: int = 0) -> None:
        self.setViewportMargins(self.gutter_width(), 0, 0, 0)

    def _scroll_gutter(self, rect: QRect, dy: int) -> None:
        if dy:
            self._gutter.scroll(0, dy)
        else:
            self._gutter.update(0, rect.y(), self._gutter.width(), rect.height())

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt's name
        super().resizeEvent(event)
        cr = self.contentsRect()
        self._gutter.setGeometry(QRect(cr.left(), cr.top(), self.gutter_width(), cr.height()))

    def paint_gutter(self, event) -> None:
        painter = QPainter(self._gutter)
        painter.fillRect(event.rect(), QColor("#f0f0f0"))
        error_lines = {d.line for d in self.diagnostics if d.severity == "error"}
        warning_lines = {d.line for d in self.diagnostics} - error_lines
        block = self.firstVisibleBlock()
        top = round(self.blockBoundingGeometry(block).translated(self.contentOffset()).top())
        height = self.fontMetrics().height()
        while block.isValid() and top <= event.rect().bottom():
            number = block.blockNumber() + 1
            color = "#d32f2f" if number in error_lines else "#b26a00" if number in warning_lines else "#8a8a8a"
            painter.setPen(QColor(color))
            if top + height >= event.rect().top():  # painted now: remember what the composer sees
                if color != "#8a8a8a":
                    self.painted_marks[number] = color
                else:
                    self.painted_marks.pop(number, None)
            painter.drawText(0, top, self._gutter.width() - 5, height, Qt.AlignmentFlag.AlignRight, str(number))
            top += round(self.blockBoundingRect(block).height())
            block = block.next()
        painter.end()


class LiveChecker(QObject):
    """Parses text ``DEBOUNCE_MS`` after the last change, off the GUI thread; emits ``checked``.

    ``checked(generation, model_or_None, diagnostics)``: errors of a failed parse, or the warnings of a
    successful one. Any unexpected failure becomes a diagnostic too — checking never raises.
    The checks run on a :class:`~ui.worker.Worker` with ``MAX_RUNNING`` threads, so a slow one (a huge text)
    never holds up the next: a newer request cancels it — its answer is dropped when it comes — and while
    ``MAX_RUNNING`` run, only the newest request waits (submitted when one finishes).
    """

    checked = Signal(int, object, list)
    MAX_RUNNING = 3

    def __init__(self, parent: QObject | None = None, debounce_ms: int = DEBOUNCE_MS) -> None:
        super().__init__(parent)
        self._timer = QTimer(self, singleShot=True, interval=debounce_ms)
        self._timer.timeout.connect(self._submit)
        self._worker = Worker("live-check", self, threads=self.MAX_RUNNING)
        self._worker.done.connect(self._checked)
        self._job: tuple | None = None
        self._running: set[int] = set()  # generations being checked (GUI thread only)
        self._latest: int | None = None  # the one whose answer is wanted
        self._closed = False

    @property
    def busy(self) -> bool:
        """The check whose answer is wanted is running (or its result is on its way to the GUI thread)."""
        return self._latest in self._running

    def request(self, generation: int, text: str, kind: str, name: str, folder: Path | None,
                immediately: bool = False) -> None:
        self._job = (generation, text, kind, name, folder)
        if immediately:
            self._timer.stop()
            self._submit()
        else:
            self._timer.start()

    def pending(self) -> bool:
        return self._timer.isActive() or self._job is not None or self.busy

    def cancel(self) -> None:
        """Forget the waiting request and drop the answers of the checks still running."""
        self._timer.stop()
        self._job = None
        self._latest = None

    def _submit(self) -> None:
        if self._job is None or self._closed or len(self._running) >= self.MAX_RUNNING:
            return  # (a full house is retried when a check finishes)
        job, self._job = self._job, None
        self._running.add(job[0])
        self._latest = job[0]
        self._worker.submit("check", self._check, *job)

    def _checked(self, _name: str, result) -> None:
        generation, model, diagnostics = result
        self._running.discard(generation)
        if generation == self._latest and not self._closed:
            self.checked.emit(generation, model, diagnostics)
        self._submit()

    @staticmethod
    def _check(generation: int, text: str, kind: str, name: str, folder: Path | None) -> tuple:
        """(worker thread) (generation, model or None, diagnostics): never raises."""
        model, diagnostics = None, []
        try:
            model = parse_program(text, kind, name, folder)
            diagnostics = list(model.warnings)
        except SourceError as exc:
            diagnostics = list(exc.diagnostics)
        except (LSysError, RecursionError, MemoryError) as exc:
            diagnostics = [Diagnostic(str(exc), name)]
        except Exception as exc:  # noqa: BLE001 - a bug in a parser must not take the editor down
            diagnostics = [Diagnostic(f"internal error while checking: {type(exc).__name__}: {exc}", name)]
        return generation, model, diagnostics

    def shutdown(self) -> None:
        self._closed = True
        self.cancel()
        self._worker.shutdown(wait=False)
