"""The one choice of the Development that plays a program, and the one offline run of a Development.

Plain code, no registry: a ``.cell`` program plays as a cell world with its music interpreter (chapter 9),
a timed ``.lsys`` model as a timed development (8.2: a module's life is a note's life), any other ``.lsys``
model as a composition of players deriving in step (11.6.2).
"""

from __future__ import annotations

from collections.abc import Callable

from lsys_studio.develop.protocol import Development
from lsys_studio.errors import UsageError
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.timed_music import TimedDevelopment
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.music.events import Event, Performance

__all__ = ["development_for", "perform"]

_EPS = 1e-9


def development_for(model: LSystem | CellProgram, **options) -> Development:
    """The Development that plays ``model``; ``options`` are ``steps``, ``beats``, ``seed``, ``interpret``
    and ``size_limit`` (each kind takes the ones that mean something to it)."""
    if isinstance(model, CellProgram):
        return cell_development(model, **options)
    if isinstance(model, LSystem):
        if model.is_timed:
            return TimedDevelopment(model, **options)
        return LSystemComposition(model, **options)
    raise UsageError(f"cannot play a {type(model).__name__}: it is neither an .lsys nor a .cell program")


def perform(development: Development, *, beats: float | None = None, title: str = "",
            progress: Callable[[float, float | None], None] | None = None, chunk_beats: float = 64.0,
            reset: bool = True) -> Performance:
    """Advance ``development`` from its start to its end (or ``beats``) and collect the events: the one
    offline render. ``progress(now_beats, end_beats)`` is called after each chunk. ``reset=False`` when the
    caller knows the development has not been advanced since its reset (what it already developed to know
    its length is then not developed again)."""
    if reset:
        development.reset()
    end = development.end_beats if beats is None else beats
    if end is None:
        raise UsageError("this development grows for ever: say how long to play it (--beats)")
    events: list[Event] = []
    t = 0.0
    while True:
        t = min(t + chunk_beats, end)
        events.extend(development.advance(t + (_EPS if t >= end else 0.0)))
        if progress is not None:
            progress(t, end)
        if t >= end:
            break
    return Performance(tuple(events), title or development.title, tuple(development.players()))


