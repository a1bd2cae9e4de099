"""``Program``: what every parsed program offers, whatever its language (``.lsys`` or ``.cell``).

Consumers (the command line, the studio, evolution, the players) read these instead of probing a model
for attributes; :func:`program_title` and :func:`program_steps` are the one title of the piece and the
one number of derivation steps a run plays when nobody asks for another.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Literal, Protocol, runtime_checkable

from lsys_studio.errors import Diagnostic

__all__ = ["Program", "ProgramKind", "program_title", "program_steps", "UNTITLED"]

ProgramKind = Literal["lsys", "cell"]
UNTITLED = "Untitled"  # the title of a program that has no file name (typed in, or a child of evolution)


@runtime_checkable
class Program(Protocol):
    """A frozen model of a program: :class:`~lsys_studio.lang.lsystem_model.LSystem` or
    :class:`~lsys_studio.lang.cell_model.CellProgram`."""

    @property
    def kind(self) -> ProgramKind:
        """``"lsys"`` or ``"cell"``: which language, parser and engine."""
        ...

    @property
    def name(self) -> str:
        """The file name it was read from (``"<string>"`` for text given directly)."""
        ...

    @property
    def folder(self) -> Path | None:
        """Where ``#include`` files are looked for (None: text given directly)."""
        ...

    @property
    def source_text(self) -> str:
        """The composer's text as written (empty for a model built in code)."""
        ...

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        """What the parser and checker warned about."""
        ...

    @property
    def settings(self) -> tuple[tuple[str, float], ...]:
        """The ``set KEY = value;`` statements in force, in order."""
        ...

    @property
    def settings_dict(self) -> dict[str, float]:
        """:attr:`settings` as a mapping."""
        ...

    @property
    def title(self) -> str:
        """The piece's title (:func:`program_title`): what the MIDI file, the MusicXML score and the studio show."""
        ...

    @property
    def steps(self) -> int:
        """How many derivation steps a run plays unless told otherwise (0 for a program that grows in time)."""
        ...

    def to_text(self) -> str:
        """The program printed back as text that parses to the same model."""
        ...


def program_title(name: str) -> str:
    """The title of the piece in file ``name``: its stem with ``_`` as spaces; :data:`UNTITLED` without a file."""
    if not name or name.startswith("<"):
        return UNTITLED
    return Path(name).stem.replace("_", " ")


def program_steps(settings: Iterable[tuple[str, float]], blocks: Iterable[Iterable[tuple[str, float]]] = ()) -> int:
    """The derivation steps of an ``.lsys`` program: its own ``set steps``, else the largest of its ``lsystem``
    blocks' (all of them derive in step), else 1."""
    own = dict(settings).get("steps")
    if own is not None:
        return int(own)
    values = [v for v in (dict(b).get("steps") for b in blocks) if v is not None]
    return int(max(values)) if values else 1
