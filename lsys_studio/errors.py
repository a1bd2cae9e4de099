"""The project's error and warning types, shared by every language, engine and front end.

Import-free on purpose: any module may raise these without pulling in the rest of the engine.
Every problem in a program text is a :class:`Diagnostic` (file, line, column, message, caret
excerpt); the CLI prints it as ``file:line:col: error: message`` and the GUI underlines the same
position in the editor.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MidiPortError", "SynthError",
    "Diagnostic",
    "LSysError",
    "SourceError",
    "GrowthLimitError",
    "EvaluationError",
    "UsageError",
]

_MAX_MESSAGE = 400  # characters of a message shown
_MAX_SHOWN = 160  # characters of a source line shown round the column


def _cut(text: str, limit: int) -> str:
    """``text`` cut in the middle to at most about ``limit`` characters."""
    if len(text) <= limit:
        return text
    half = limit // 2
    return f"{text[:half]} ... {text[-half:]}"


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One problem (or warning) at a place in a program text; line and column are 1-based."""

    message: str
    file: str = "<string>"
    line: int = 1
    column: int = 1
    source_line: str = ""
    length: int = 1
    severity: str = "error"  # "error" | "warning"

    def format(self) -> str:
        """``file:line:col: severity: message``, then the source line and a caret under the column; a
        long message or line is cut (a 2 MB line must not become a 2 MB message)."""
        message = _cut(self.message, _MAX_MESSAGE)
        head = f"{self.file}:{self.line}:{self.column}: {self.severity}: {message}"
        if not self.source_line:
            return head
        text = self.source_line.rstrip("\n").expandtabs(1)
        column, length = self.column, self.length
        if len(text) > _MAX_SHOWN:  # a window round the column, marked with '...' where it was cut
            start = max(0, min(column - 1 - _MAX_SHOWN // 2, len(text) - _MAX_SHOWN))
            end = start + _MAX_SHOWN
            shown = ("..." if start else "") + text[start:end] + ("..." if end < len(text) else "")
            column = column - start + (3 if start else 0)
            length = min(length, _MAX_SHOWN)
            text = shown
        caret = " " * (column - 1) + "^" + "~" * max(0, min(length, len(text) - column + 1) - 1)
        return f"{head}\n    {text}\n    {caret}"

    def __str__(self) -> str:
        return self.format()


class LSysError(Exception):
    """Root of every error LSys Studio raises on purpose."""


class UsageError(LSysError):
    """Bad use of an API or a command line (exit code 2), not a problem inside a program text."""


class SourceError(LSysError):
    """One or more problems in a program text, each a :class:`Diagnostic`."""

    def __init__(self, diagnostics: Diagnostic | list[Diagnostic] | tuple[Diagnostic, ...]):
        if isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        super().__init__("\n".join(d.format() for d in self.diagnostics))

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]

    # Convenience accessors for the (usual) single-problem case.
    @property
    def message(self) -> str:
        return self.first.message

    @property
    def line(self) -> int:
        return self.first.line

    @property
    def column(self) -> int:
        return self.first.column


class EvaluationError(SourceError):
    """An expression failed while developing (division by zero, overflow, bad data file...)."""


class GrowthLimitError(SourceError):
    """Development stopped because a word or pool would exceed its size limit."""


class MidiPortError(LSysError):
    """A MIDI port that cannot be found, is ambiguous, or cannot be opened."""


class SynthError(LSysError):
    """The built-in synthesiser cannot play: no libfluidsynth, no SoundFont, or no audio system."""
