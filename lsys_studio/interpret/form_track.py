"""The form over time that the 3D view draws: the turtle geometry of the very development that is heard.

An ``.lsys`` composition tells :class:`FormRecorder` each derivation word as it starts to play (the same
steps, seed and words as the music, so a stochastic program draws what it plays); a cell world's geom
lists are read at evenly spaced times of the piece from a world made with the same options (seed, beats).
"""

from __future__ import annotations

from dataclasses import dataclass

from lsys_studio.geometry.arrays import Geometry
from lsys_studio.interpret.cell_geom import cell_geometry
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.select import development_for
from lsys_studio.interpret.turtle import Turtle
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.music.events import Performance

__all__ = ["GeometryTrack", "FormRecorder", "CELL_GEOMETRY_FRAMES", "cell_geometry_track"]

#: How many times a cell world's geometry is sampled over the piece for the 3D view.
CELL_GEOMETRY_FRAMES = 32


@dataclass(frozen=True)
class GeometryTrack:
    """Turtle geometry over time: ``(start_beats, geometry)`` per derivation step, in order."""

    frames: tuple[tuple[float, Geometry], ...] = ()

    def at(self, beats: float) -> Geometry | None:
        best = None
        for start, geometry in self.frames:
            if start <= beats + 1e-9:
                best = geometry
            else:
                break
        return best if best is not None else (self.frames[0][1] if self.frames else None)

    @property
    def empty(self) -> bool:
        return not any(_has_drawing(g) for _s, g in self.frames)


def _has_drawing(geometry: Geometry | None) -> bool:
    return geometry is not None and any(len(part) for part in (geometry.lines, geometry.cylinders,
                                                               geometry.primitives))


class FormRecorder:
    """Attach to a development before it is performed; :meth:`track` is then the form of what it played.

    For an ``.lsys`` composition it keeps each step's word of the L-system the first player voices, with the
    beat where the step starts; for a cell program it remembers the development's options; a timed
    system develops in continuous time and draws nothing here."""

    def __init__(self, model: LSystem | CellProgram, development: object, **options: object) -> None:
        self.model, self.options = model, dict(options)
        self.words: list[tuple[int, float, object]] = []  # (step, start beats, word)
        self.system: LSystem | None = None
        if isinstance(model, LSystem) and isinstance(development, LSystemComposition):
            players = model.players
            name = players[0].system if players else None
            self.system = model.system(name)  # the first player's L-system

            def heard(k: int, start: float, words: dict) -> None:
                while self.words and self.words[-1][0] >= k:  # played again from an earlier step (a reset)
                    self.words.pop()
                self.words.append((k, start, words[name]))

            development.on_words = heard

    def track(self, performance: Performance) -> GeometryTrack:
        """The geometry over time (an empty track for a program that draws nothing)."""
        if isinstance(self.model, CellProgram):
            return cell_geometry_track(self.model, performance, **self.options)
        if self.system is None or not self.system.axiom:
            return GeometryTrack()
        turtle = Turtle.for_model(self.system)
        return GeometryTrack(tuple((start, turtle.interpret(word)) for _k, start, word in self.words))


def cell_geometry_track(model: CellProgram, performance: Performance, **options: object) -> GeometryTrack:
    """A cell program's geometry read at evenly spaced times of the piece, from a world developed with the
    same ``options`` (seed, beats ...) as the one that plays."""
    world = development_for(model, **options)
    end = max(performance.end_beats, 1.0)
    frames = []
    for k in range(CELL_GEOMETRY_FRAMES):
        t = end * k / (CELL_GEOMETRY_FRAMES - 1)
        frames.append((t, cell_geometry(world, t)))
    return GeometryTrack(tuple(frames))
