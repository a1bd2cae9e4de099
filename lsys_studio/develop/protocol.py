"""The one question every development answers: "advance to time t; what happened?"

A D0L composition (one derivation per bar, strings played in turn), a timed L-system and a cell
world all implement :class:`Development`, so the Conductor, the exporters and the GUI never ask
which kind they hold. Time is musical time in beats (quarter note = 1.0). A development is
deterministic for a given seed: ``reset()`` then advancing to t always yields the same events in the same order,
whatever the sizes of the steps taken to get there (what you hear is what you export).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

__all__ = ["Development", "Observer"]


@runtime_checkable
class Development(Protocol):
    """Something that grows in musical time and emits events (``lsys_studio.music.events``)."""

    def reset(self) -> None:
        """Back to time 0 (the axiom), with the generator reseeded."""

    def advance(self, t_beats: float) -> Sequence[Any]:
        """Develop up to ``t_beats`` and return the events whose start lies in [previous t, t_beats)."""

    @property
    def now_beats(self) -> float:
        """How far development has got."""

    @property
    def end_beats(self) -> float | None:
        """Where the piece ends (None: it grows for ever; the caller chooses a length)."""

    @property
    def title(self) -> str:
        """The piece's title (the program's: :attr:`lsys_studio.lang.program.Program.title`)."""

    @property
    def warnings(self) -> Sequence[Any]:
        """What the program and its development warned about so far (``Diagnostic`` list)."""

    def players(self) -> Sequence[Any]:
        """The players (``PlayerInfo``) whose events this development emits."""

    def snapshot(self) -> Any:
        """An opaque copy of the whole state, so a seek can restart from here instead of from 0."""

    def restore(self, snapshot: Any) -> None:
        """Return to a state made by :meth:`snapshot`."""


class Observer(Protocol):
    """What the engine calls to notify a front end (the GUI adapts these to Qt signals)."""

    def notify(self, kind: str, payload: Any) -> None: ...
