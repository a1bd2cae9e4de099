"""Music from cells (thesis 9.2.4, 9.4, 11.7.2): each cell's geom list, read with its current state, is
played by the virtual player (:class:`~lsys_studio.interpret.player.Player`).

At every update the world's cells are read in pool order (a system's own geom first, then its
pool) by a player that starts each reading from its initial state, so commands earlier in the pool
(``absN``, a chord's ``incN``, ``incR``) set what later cells play. A note a cell plays (``N``, ``.``,
an upper-case note name) sounds from the cell's birth to its death, with the pitch it had when it
started. Controllers (``vol``, ``pan``, ``expr``, ``cc``, ``pb``) are sent when their value changes,
at updates and on a fine fixed grid in between, so a value driven by ``rate`` becomes a smooth
controller stream (Figure 11-8). A system's birth is a "section" marker, the birth of a module whose
geom only changes the player's state (a chord, a key change) a "marker".
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

from lsys_studio.develop.cells.world import CellWorld
from lsys_studio.errors import Diagnostic
from lsys_studio.interpret.player import HeldNote, Player
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.music.events import (
    ControlChange,
    KeySignature,
    Marker,
    PitchBend,
    PlayerInfo,
    ProgramChange,
    Tempo,
    TimeSignature,
)
from lsys_studio.music.theory import parse_note_name

__all__ = ["CellMusic", "cell_development"]

_SOUNDING = ("N", ".")


_NOTES: dict[str, object] = {}


def _note_name(name: str):
    """The note a command names (C4, e&, ...), or None; remembered, as most commands are not notes."""
    try:
        return _NOTES[name]
    except KeyError:
        pass
    try:
        note = parse_note_name(name)
    except ValueError:
        note = None
    _NOTES[name] = note
    return note


class CellMusic:
    """The music interpreter of a cell world (see the module docstring); ``name`` names the player."""

    def __init__(self, model: CellProgram, name: str | None = None):
        self.model = model
        self.name = name or (Path(model.name).stem if not model.name.startswith("<") else "cells")
        self.player = Player(self.name, file=model.name)
        self._lines = model.source_text.splitlines()
        self._where: dict[tuple[int, int], Diagnostic] = {}
        self._notes: dict[str, object] = {}

    # ---- the Interpreter hooks
    def start(self, world) -> None:
        self.player.reset()
        bpm = self.model.setting("bpm")
        self._out: list = [Tempo(0.0, bpm), TimeSignature(0.0, 4, 4)]
        self._sounding: dict[tuple[int, int], HeldNote] = {}
        self._cc: dict[tuple[int, int], int] = {}
        self._bend: dict[int, int] = {}
        self._program: dict[int, int] = {}
        self._key: tuple[int, str] | None = None
        self._tempo = bpm
        self._last_control = -1.0

    def born(self, cell, t: float) -> None:
        m = cell.master
        if m.is_command or cell.parent is None:
            return
        if m.is_system:
            self._out.append(Marker(t, m.display, "section"))
        elif m.geom and not m.sounding and not m.turtle_geom:
            self._out.append(Marker(t, m.display, "marker"))

    def died(self, cell, t: float) -> None:
        pass

    def _diag(self, line: int, col: int) -> Diagnostic | None:
        if line < 1:
            return None
        d = self._where.get((line, col))
        if d is None:
            src = self._lines[line - 1] if line <= len(self._lines) else ""
            d = self._where[(line, col)] = Diagnostic("", self.model.name, line, col, src)
        return d

    def frame(self, world, t: float, full: bool) -> None:
        """Read every cell at ``t``; ``full`` after an update (notes may start and stop), else a
        controller sample between updates."""
        if not full and t <= self._last_control:
            return
        p = self.player
        p.reset()
        p.now_beats = t
        sounding: set[tuple[int, int]] = set()
        started: dict[tuple[int, int], HeldNote] = {}
        cc: dict[tuple[int, int], int] = {}
        bend: dict[int, int] = {}
        program: dict[int, int] = {}
        key, tempo = None, None
        for cell, _depth, cmds in world.walk(t, music=True):
            for i, (name, args, line, col) in enumerate(cmds):
                where = self._diag(line, col)
                note = None if name in _SOUNDING or name in ("[", "]", "(", ")") else _note_name(name)
                if name in _SOUNDING or (note is not None and note.upper):
                    if not full:
                        continue
                    if note is not None:  # the note's name sets the pitch, the cell holds it
                        p.command(name.lower(), args or (), t, where)
                    k = (cell.uid, i)
                    sounding.add(k)
                    if k not in self._sounding:
                        v = args[0] if name == "N" and args else None
                        p.source = cell.master.display
                        started[k] = p.note_on(t, velocity=v, where=where)
                        if name == "N" and args and len(args) > 1:
                            self._notes[k] = args[1]
                    continue
                events = p.command(name, args or (), t, where)
                if name == "]":
                    continue  # restoring the saved state is not a change of the music
                for e in events:
                    if isinstance(e, ControlChange):
                        cc[(e.channel, e.controller)] = e.value
                    elif isinstance(e, PitchBend):
                        bend[e.channel] = e.value
                    elif isinstance(e, ProgramChange):
                        program[e.channel] = e.program
                    elif isinstance(e, KeySignature):
                        key = (e.sharps, e.mode)
                    elif isinstance(e, Tempo):
                        tempo = e.bpm
        out = self._out
        if full:
            for k in [k for k in self._sounding if k not in sounding]:
                held = self._sounding.pop(k)
                out.extend(p.note_off(held, t, self._notes.pop(k, None)))
            self._sounding.update(started)
            if key is not None and key != self._key:
                out.append(KeySignature(t, key[0], key[1]))
                self._key = key
        for (ch, n), v in cc.items():
            if self._cc.get((ch, n)) != v:
                self._cc[(ch, n)] = v
                out.append(ControlChange(t, n, v, ch, self.name))
        for ch, v in bend.items():
            if self._bend.get(ch) != v:
                self._bend[ch] = v
                out.append(PitchBend(t, v, ch, self.name))
        for ch, v in program.items():
            if self._program.get(ch) != v:
                self._program[ch] = v
                out.append(ProgramChange(t, v, ch, self.name))
        if tempo is not None and tempo != self._tempo:
            self._tempo = tempo
            out.append(Tempo(t, tempo))
        if not full:
            self._last_control = t

    def take(self, t: float) -> list:
        keep, give = [], []
        for e in self._out:
            (give if e.start_beats < t else keep).append(e)
        self._out = keep
        return give

    def has_open(self, t: float) -> bool:
        return any(h.start_beats < t for h in self._sounding.values())

    def finish(self, t: float) -> None:
        """End every note still sounding at ``t`` (the end of the piece)."""
        for k in list(self._sounding):
            held = self._sounding.pop(k)
            self._out.extend(self.player.note_off(held, t, self._notes.pop(k, None)))

    def split(self, t: float) -> None:
        """A note that sounds on past ``t`` is handed out up to ``t`` and goes on as a new note from ``t``."""
        for k, held in list(self._sounding.items()):
            if held.start_beats < t:
                self._out.extend(self.player.note_off(held, t, self._notes.get(k)))
                self._sounding[k] = replace(held, start_beats=t)

    def players(self) -> tuple[PlayerInfo, ...]:
        return (self.player.info,)

    @property
    def warnings(self) -> list[Diagnostic]:
        return self.player.warnings

    _STATE = ("_out", "_sounding", "_cc", "_bend", "_program", "_key", "_tempo", "_last_control", "_notes")

    def snapshot(self):
        return copy.deepcopy({k: getattr(self, k) for k in self._STATE})

    def restore(self, snap) -> None:
        for k, v in copy.deepcopy(snap).items():
            setattr(self, k, v)


def cell_development(model: CellProgram, *, seed: int | None = None, beats: float | None = None, **options) -> CellWorld:
    """The Development that plays a ``.cell`` program: its world with the music interpreter attached."""
    world = CellWorld.from_model(model, seed=seed, beats=beats, **options)
    world.interpreters.append(CellMusic(model))
    world.reset()
    return world
