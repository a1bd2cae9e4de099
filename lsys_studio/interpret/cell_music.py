"""Music from cells (thesis 9.2.4, 9.4, 11.7.2): each cell's geom list, read with its current state, is
played by the virtual player (:class:`~lsys_studio.interpret.player.Player`).

At every update the world's cells are read in pool order (a system's own geom first, then its
pool) by a player that starts each reading from its initial state, so commands earlier in the pool
(``absN``, a chord's ``incN``, ``incR``) set what later cells play. A note a cell plays (``N``, ``.``,
an upper-case note name) sounds from the cell's birth to its death, with the pitch it had when it
started. Controllers (``vol``, ``pan``, ``expr``, ``cc``, ``pb``) are sent when their value changes,
at updates and on a fine fixed grid in between, so a value driven by ``rate`` becomes a smooth
controller stream (Figure 11-8). A system's birth is a "section" marker named after the system
(``exposition``; not the top system's, which is the piece itself), the birth of a module whose geom only changes the player's state (a chord, a key change)
a "marker".

Players (``player bass: walker, program "Acoustic Bass";``, the options of ``.lsys`` players): a cell plays
on the player bound to its own module or system, else on the one bound to the nearest system around it,
else on the default player (the one declared without ``:``, or one named after the file). Each player
keeps its own state while the pools are read, so a bass line does not take its pitch from the melody;
each is its own track and part. Key signatures and tempo stay global (the last one read wins).
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

from lsys_studio.develop.cells.world import CellWorld
from lsys_studio.errors import Diagnostic
from lsys_studio.geometry.turtle_commands import COMMANDS as TURTLE_COMMANDS
from lsys_studio.interpret.player import HeldNote, Player
from lsys_studio.lang.cell_model import CellProgram, SystemDef
from lsys_studio.lang.lsystem_model import PlayerSpec
from lsys_studio.music.commands import BY_NAME
from lsys_studio.music.events import (
    DRUM_CHANNEL,
    ControlChange,
    KeySignature,
    Marker,
    PitchBend,
    PlayerInfo,
    ProgramChange,
    Tempo,
    meter_events,
)
from lsys_studio.music.theory import parse_note_name

__all__ = ["CellMusic", "cell_development"]

_SOUNDING = ("N", ".")
_TURTLE_MOVES = ("F", "f")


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
    """The music interpreter of a cell world (see the module docstring); ``name`` names the default player."""

    def __init__(self, model: CellProgram, name: str | None = None):
        self.model = model
        self.name = name or (Path(model.name).stem if not model.name.startswith("<") else "cells")
        specs = list(model.players)
        default = next((s for s in specs if not s.cells), None)
        if default is None and (not specs or _default_needed(model)):
            default = PlayerSpec(self.name)
            specs.insert(0, default)
        used = {s.channel for s in specs if s.channel is not None}
        free = (c for c in range(1, 17) if c != DRUM_CHANNEL and c not in used)
        self._specs: list[PlayerSpec] = specs
        self._voices: list[Player] = []
        for s in specs:
            channel = s.channel if s.channel is not None else next(free, 1)
            self._voices.append(Player(s.name, channel=channel, program=s.program or 0, transpose=s.transpose,
                                       velocity=s.velocity, file=model.name))
        self._default_index = specs.index(default) if default is not None else 0
        self.player = self._voices[self._default_index]  # the default player
        self._binds = [(i, tuple(c.split("::"))) for i, s in enumerate(specs) for c in s.cells]
        self._bound: dict[int, int | None] = {}  # id(master) -> index of the player bound to it, or None
        self._lines = model.source_text.splitlines()
        self._where: dict[tuple[int, int], Diagnostic] = {}
        self._notes: dict[str, object] = {}
        self.draws = draws(model)  # F and f are the turtle's here, not notes

    def _player_of(self, cell) -> int:
        """Index of the player a cell plays on: its own binding, else its nearest system's, else the default."""
        if not self._binds:
            return self._default_index
        c = cell
        while c is not None:
            m = c.master
            key = id(m)
            idx = self._bound.get(key, -1)
            if idx == -1:
                idx = None
                path = tuple(getattr(m, "path", ())[1:]) or ((m.name,) if m.is_command else ())
                for i, want in self._binds:
                    if not m.is_command and path[-len(want):] == want:
                        idx = i
                        break
                self._bound[key] = idx
            if idx is not None:
                return idx
            c = c.parent
        return self._default_index

    # ---- the Interpreter hooks
    def start(self, world) -> None:
        for v in self._voices:
            v.reset()
        bpm = self.model.setting("bpm")
        self._out: list = [Tempo(0.0, bpm), *meter_events(4, 4, self.model.setting("pickup"))]
        for v, s in zip(self._voices, self._specs, strict=True):
            self._out.extend(v.initial_events(volume=s.volume, pan=s.pan, program=s.program is not None))
        self._sounding: dict[tuple[int, int], tuple[HeldNote, int]] = {}
        self._cc: dict[tuple[int, int, int], int] = {}
        self._bend: dict[tuple[int, int], int] = {}
        self._program: dict[tuple[int, int], int] = {}
        self._key: tuple[int, str] | None = None
        self._tempo = bpm
        self._last_control = -1.0

    def born(self, cell, t: float) -> None:
        m = cell.master
        if m.is_command or cell.parent is None:
            return
        if m.is_system:
            if cell.parent.parent is not None:  # the top system is the piece itself, not one of its sections
                self._out.append(Marker(t, m.name, "section"))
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
        voices = self._voices
        for v in voices:
            v.reset()
            v.now_beats = t
            v.tempo_bpm = self._tempo  # a bpmTo ramp starts from the tempo in force
        sounding: set[tuple[int, int]] = set()
        started: dict[tuple[int, int], tuple[HeldNote, int]] = {}
        cc: dict[tuple[int, int, int], int] = {}
        bend: dict[tuple[int, int], int] = {}
        program: dict[tuple[int, int], int] = {}
        key, tempo = None, None
        player_of = self._player_of
        for cell, _depth, cmds in world.walk(t, music=True):
            vi = player_of(cell)
            p = voices[vi]
            for i, (name, args, line, col) in enumerate(cmds):
                if self.draws and name in _TURTLE_MOVES:
                    continue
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
                        started[k] = (p.note_on(t, velocity=v, where=where), vi)
                        if name == "N" and args and len(args) > 1:
                            self._notes[k] = args[1]
                    continue
                events = p.command(name, args or (), t, where)
                if name == "]":
                    continue  # restoring the saved state is not a change of the music
                for e in events:
                    if isinstance(e, ControlChange):
                        cc[(vi, e.channel, e.controller)] = e.value
                    elif isinstance(e, PitchBend):
                        bend[(vi, e.channel)] = e.value
                    elif isinstance(e, ProgramChange):
                        program[(vi, e.channel)] = e.program
                    elif isinstance(e, KeySignature):
                        key = (e.sharps, e.mode)
                    elif isinstance(e, Tempo):
                        tempo = [x for x in events if isinstance(x, Tempo)]  # a step, or a ramp's steps
                        break
        out = self._out
        if full:
            for k in [k for k in self._sounding if k not in sounding]:
                held, vi = self._sounding.pop(k)
                out.extend(voices[vi].note_off(held, t, self._notes.pop(k, None)))
            self._sounding.update(started)
            if key is not None and key != self._key:
                out.append(KeySignature(t, key[0], key[1]))
                self._key = key
        for (vi, ch, n), v in cc.items():
            if self._cc.get((vi, ch, n)) != v:
                self._cc[(vi, ch, n)] = v
                out.append(ControlChange(t, n, v, ch, voices[vi].name))
        for (vi, ch), v in bend.items():
            if self._bend.get((vi, ch)) != v:
                self._bend[(vi, ch)] = v
                out.append(PitchBend(t, v, ch, voices[vi].name))
        for (vi, ch), v in program.items():
            if self._program.get((vi, ch)) != v:
                self._program[(vi, ch)] = v
                out.append(ProgramChange(t, v, ch, voices[vi].name))
        if tempo is not None and tempo[-1].bpm != self._tempo:
            self._tempo = tempo[-1].bpm
            out.extend(tempo)
        if not full:
            self._last_control = t

    def take(self, t: float) -> list:
        keep, give = [], []
        for e in self._out:
            (give if e.start_beats < t else keep).append(e)
        self._out = keep
        return give

    def has_open(self, t: float) -> bool:
        return any(h.start_beats < t for h, _vi in self._sounding.values())

    def finish(self, t: float) -> None:
        """End every note still sounding at ``t`` (the end of the piece)."""
        for k in list(self._sounding):
            held, vi = self._sounding.pop(k)
            self._out.extend(self._voices[vi].note_off(held, t, self._notes.pop(k, None)))

    def split(self, t: float) -> None:
        """A note that sounds on past ``t`` is handed out up to ``t`` and goes on as a new note from ``t``."""
        for k, (held, vi) in list(self._sounding.items()):
            if held.start_beats < t:
                self._out.extend(self._voices[vi].note_off(held, t, self._notes.get(k)))
                self._sounding[k] = (replace(held, start_beats=t), vi)

    def players(self) -> tuple[PlayerInfo, ...]:
        return tuple(v.info for v in self._voices)

    @property
    def warnings(self) -> list[Diagnostic]:
        return [w for v in self._voices for w in v.warnings]

    _STATE = ("_out", "_sounding", "_cc", "_bend", "_program", "_key", "_tempo", "_last_control", "_notes")

    def snapshot(self):
        return copy.deepcopy({k: getattr(self, k) for k in self._STATE})

    def restore(self, snap) -> None:
        for k, v in copy.deepcopy(snap).items():
            setattr(self, k, v)


def draws(model: CellProgram) -> bool:
    """A program that draws: some geom list uses a turtle command that is no player command (``f``,
    ``sphere``, ``&``, ``hsv`` ...). In it a bare ``F`` or ``f`` is the turtle's move, not the note F (write
    the note with its register, ``F4``), so a drawing does not drone."""
    only_turtle = {n for n in TURTLE_COMMANDS if n not in BY_NAME and n != "F"}
    return any(g.name in only_turtle for _path, d in model.walk() for g in d.geom)


def _default_needed(model: CellProgram) -> bool:
    """Whether a program whose players are all bound still needs a default player: some definition with a
    geom list is neither bound nor inside a bound system (read from the text; cells placed at run time
    inside a bound system play on that system's player)."""
    binds = [tuple(c.split("::")) for p in model.players for c in p.cells]

    def bound(path: tuple[str, ...]) -> bool:
        return any(path[-len(w):] == w for w in binds)

    stack = [((), model.root, False)]
    while stack:
        path, system, inside = stack.pop()
        for d in system.definitions:
            here = (*path, d.name)
            covered = inside or bound(here)
            if d.geom and not covered:
                return True
            if isinstance(d, SystemDef):
                stack.append((here, d, covered))
    return False


def cell_development(model: CellProgram, *, seed: int | None = None, beats: float | None = None, **options) -> CellWorld:
    """The Development that plays a ``.cell`` program: its world with the music interpreter attached."""
    world = CellWorld.from_model(model, seed=seed, beats=beats, **options)
    world.interpreters.append(CellMusic(model))
    world.reset()
    return world
