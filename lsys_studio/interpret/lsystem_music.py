"""Compositions (thesis 11.6.2): several players, each voicing an L-system, deriving in step under one
master tempo, played through the :class:`~lsys_studio.develop.protocol.Development` protocol.

Interpretation modes: ``all`` (default) plays every derivation word mu_0 ... mu_N in turn, the
concatenation of 11.5.2; ``final`` plays only mu_N. Derivation step k starts for every player at once,
when the longest part of step k-1 has ended (or every ``step_beats`` beats when the file sets a step
length; a part longer than its step is cut there). Step boundaries get "section" markers, named by a
``sections: theme variation coda;`` statement (of the main L-system, or of an ``lsystem`` block a player
plays), else "step k".

A file without ``player`` statements is a one-player composition of its main L-system.
:func:`lsys_studio.interpret.select.development_for` chooses this Development for untimed models.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from lsys_studio.develop.engines import compile_model
from lsys_studio.develop.hierarchical import HierarchicalLSystem
from lsys_studio.develop.provenance import Provenance
from lsys_studio.errors import Diagnostic, GrowthLimitError, SourceError, UsageError
from lsys_studio.geometry.turtle_commands import SETTINGS as TURTLE_SETTINGS
from lsys_studio.interpret.player import Player
from lsys_studio.lang.functions import DEFAULT_SEED
from lsys_studio.lang.lsystem_model import INTERPRET_MODES, LSystem, PlayerSpec
from lsys_studio.lang.source import setting_error as source_setting_error
from lsys_studio.music.events import (
    DRUM_CHANNEL,
    MAX_BPM,
    MIN_BPM,
    Event,
    Marker,
    Note,
    PlayerInfo,
    Tempo,
    meter_events,
)
from lsys_studio.music.live import LiveInputs
from lsys_studio.timing.tempo import DEFAULT_BPM

__all__ = ["LSystemComposition", "MARKER_STEPS", "is_turtle_program"]

#: A piece's budget (one word is bounded by the size limit; these bound the whole piece): events played
#: and modules read by the players, over all its derivation steps.
MAX_PIECE_EVENTS = 150_000
MAX_PIECE_MODULES = 1_500_000
_STEP_COST = 10  # a derivation step costs as much as reading this many modules (a one-module word too)
#: Up to this many steps, each step boundary gets a section marker unless the file says ``set markers = 0``.
MARKER_STEPS = 16
#: Notes name the production that made them (see :mod:`lsys_studio.develop.provenance`) while words stay
#: below this many modules; larger words name only their derivation step.
PROVENANCE_MODULES = 100_000
_EPS = 1e-9

@dataclass
class _Voice:
    spec: PlayerSpec
    player: Player
    system: str | None


@dataclass
class _System:
    model: LSystem
    compiled: object
    seed: int
    word: object = None
    provenance: Provenance | None = None  # who made each module of ``word``; None: not traced


def _locator(model: LSystem):
    """name -> (line, column, source line, length) of the first template with that name, for warnings."""
    places: dict[str, tuple[int, int]] = {}
    systems = [model, *(m for _n, m in model.systems)]
    for m in systems:
        for t in m.axiom:
            places.setdefault(t.name, (t.line, t.column))
        for p in m.productions:
            for t in p.successor:
                places.setdefault(t.name, (t.line, t.column))
    lines = model.source_text.splitlines()

    def locate(name: str):
        pos = places.get(name)
        if pos is None or pos[0] < 1:
            return None
        line, col = pos
        return line, col, lines[line - 1] if line <= len(lines) else "", len(name)

    return locate


class LSystemComposition:
    """An ``.lsys`` composition as a Development: ``advance(t)`` derives and plays steps as needed.

    ``steps`` (default: the file's ``set steps``, else 1), ``beats`` (cut the piece there), ``seed``
    (overrides every L-system's seed), ``interpret`` ("all" or "final"; default: the file's), ``markers``
    (a section marker at each step; default: the file's ``set markers``, else on up to MARKER_STEPS steps),
    ``provenance`` (each note's ``source`` names the production that made its module; else "step k"),
    ``live`` (the :class:`~lsys_studio.music.live.LiveInputs` the file's ``live`` names read: each step k
    reads them at the beat where it starts; None: their defaults).
    """

    def __init__(self, model: LSystem, *, steps: int | None = None, beats: float | None = None,
                 seed: int | None = None, interpret: str | None = None, markers: bool | None = None,
                 size_limit: int | None = None, provenance: bool = True, live: LiveInputs | None = None):
        settings = model.settings_dict
        self.model = model
        self.title = model.title
        self.steps = int(steps if steps is not None else model.steps)
        if self.steps < 0:
            raise UsageError(f"the number of steps must be 0 or more, not {self.steps}")
        if beats is not None and not (math.isfinite(beats) and beats > 0):
            raise UsageError(f"--beats must be a positive number of beats, not {beats}")
        self.limit_beats = beats if beats is not None else settings.get("beats")
        self.interpret = interpret or model.interpret
        if self.interpret not in INTERPRET_MODES:
            raise UsageError(f"interpretation mode must be one of {', '.join(INTERPRET_MODES)}, not {self.interpret!r}")
        step_beats = settings.get("step_beats", 0.0)
        self.step_beats = float(step_beats) if step_beats and step_beats > 0 else None
        if markers is None:
            markers = bool(settings["markers"]) if "markers" in settings else self.steps <= MARKER_STEPS
        self.markers = markers
        #: names of derivation steps 0, 1 ... ('sections:' of the main L-system, else of the first player's)
        self.sections = model.sections or next(
            (model.system(p.system).sections for p in model.players if model.system(p.system).sections), ())
        self.bpm = float(settings.get("bpm", DEFAULT_BPM))
        if not MIN_BPM <= self.bpm <= MAX_BPM:  # what a MIDI file can hold (music.events.Tempo)
            raise setting_error(model, "bpm", f"set bpm = {self.bpm:g}: the tempo must be between {MIN_BPM:g} and {MAX_BPM:g} "
                                 "beats per minute")
        self.meter = model.meter or (4, 4)
        try:
            self.meter_events = meter_events(*self.meter, float(settings.get("pickup", 0.0)))
        except ValueError as exc:
            raise setting_error(model, "pickup", f"set pickup: {exc}") from None
        self.seed = seed
        self.size_limit = size_limit
        self.provenance = provenance
        self.on_step: Callable[[int], None] | None = None  # told each derivation step as it is played
        #: told ``(step, start beats, {system name: word})`` as each derivation step starts to play: the very
        #: words heard (the 3D view draws them; ``None`` names the file's main L-system)
        self.on_words: Callable[[int, float, dict[str | None, object]], None] | None = None
        self.turtle = is_turtle_program(model)
        specs = model.players or (PlayerSpec(_default_player_name(model)),)
        locate = _locator(model)
        self._voices: list[_Voice] = []
        used = {s.channel for s in specs if s.channel is not None}
        free = (c for c in range(1, 17) if c != DRUM_CHANNEL and c not in used)
        for s in specs:
            channel = s.channel if s.channel is not None else next(free, 1)
            player = Player(s.name, channel=channel, program=s.program or 0, transpose=s.transpose,
                            velocity=s.velocity, aliases=model.system(s.system).equivalents, file=model.name,
                            locate=locate, turtle=self.turtle, bpm=self.bpm)
            self._voices.append(_Voice(s, player, s.system))
        self._systems: dict[str | None, _System] = {}
        for v in self._voices:
            if v.system not in self._systems:
                sub = model.system(v.system)
                own = seed if seed is not None else (sub.seed if sub.seed is not None else DEFAULT_SEED)
                self._systems[v.system] = _System(sub, compile_model(sub, size_limit), own)
        self.live = live if live is not None and live.bindings else None
        for s in self._systems.values():
            s.compiled.env.live = self.live
        self.reset()

    # ---- the Development protocol
    def reset(self) -> None:
        for s in self._systems.values():
            s.word = s.provenance = None
        for v in self._voices:
            v.player.reset()
        self._step = 0  # next derivation step to play
        self._start = 0.0  # where it starts
        self._buffer: list[Event] = []
        self._head = 0  # buffer[:head] has been handed out
        self._now = 0.0
        self._done = False
        self._events_made = self._modules_read = 0  # the piece's budget spent so far (see _spend)
        self._initial()

    def advance(self, t_beats: float) -> list[Event]:
        while not self._done and self._start < t_beats:
            self._play_step()
        buf, i = self._buffer, self._head
        n = len(buf)
        j = i
        while j < n and buf[j].start_beats < t_beats:
            j += 1
        self._head = j
        self._now = max(self._now, t_beats)
        if j > 4096 and j == n:  # keep memory flat on long pieces
            self._buffer, self._head = [], 0
        return buf[i:j]

    @property
    def now_beats(self) -> float:
        return self._now

    @property
    def end_beats(self) -> float | None:
        if not self._done and self.live is not None and not self.live.fixed:
            # live inputs still arriving: the steps ahead are not known yet (developing them now would
            # read the inputs before they arrive); the piece ends where 'set beats' says, or when stopped
            return self.limit_beats
        while not self._done:
            self._play_step()
        return self._end

    def players(self) -> tuple[PlayerInfo, ...]:
        return tuple(v.player.info for v in self._voices)

    def snapshot(self):
        return {
            "systems": {k: (s.word, s.compiled.env.rng.getstate(), s.provenance and s.provenance.copy())
                        for k, s in self._systems.items()},
            "players": [v.player.snapshot() for v in self._voices],
            "state": (self._step, self._start, list(self._buffer[self._head:]), self._now, self._done,
                      getattr(self, "_end", None)),
        }

    def restore(self, snap) -> None:
        for k, (word, rng_state, provenance) in snap["systems"].items():
            s = self._systems[k]
            s.word = word
            s.provenance = provenance and provenance.copy()
            s.compiled.env.rng.setstate(rng_state)
        for v, ps in zip(self._voices, snap["players"], strict=True):
            v.player.restore(ps)
        self._step, self._start, buffer, self._now, self._done, end = snap["state"]
        self._buffer, self._head = list(buffer), 0
        if end is not None:
            self._end = end

    # ---- extras
    @property
    def warnings(self) -> list[Diagnostic]:
        out = list(self.model.warnings)
        for v in self._voices:
            out.extend(v.player.warnings)
            if v.player.suppressed_warnings:
                out.append(Diagnostic(f"{v.player.suppressed_warnings} more warnings for player "
                                      f"'{v.player.name}' not shown", self.model.name, severity="warning"))
        return out

    @property
    def steps_played(self) -> int:
        return self._step

    # ---- inside
    def _initial(self) -> None:
        out: list[Event] = [Tempo(0.0, self.bpm), *self.meter_events]
        for v in self._voices:
            s = v.spec
            out.extend(v.player.initial_events(volume=s.volume, pan=s.pan, program=s.program is not None))
        self._buffer.extend(out)

    def _word(self, system: _System, k: int):
        """mu_k of a system (k is the next step after the one held, or 0)."""
        compiled = system.compiled
        if k == 0:  # the derivation's own start: it seeds the system's generator and gives mu_0
            system.word = next(iter(compiled.derivation(0, system.seed)))
            # a hierarchical mu_0 also holds blocks' axioms: they name their own makers
            origins = compiled.origins(system.word) if isinstance(compiled, HierarchicalLSystem) else None
            system.provenance = Provenance(system.model, len(system.word), origins) if self.provenance else None
        elif system.provenance is not None and len(system.word) <= PROVENANCE_MODULES:
            system.word, trace = compiled.step_traced(system.word, k)  # the same word and draws as step()
            system.provenance.advance(trace, k)
        else:
            system.provenance = None
            system.word = compiled.step(system.word, k)
        return system.word

    def _spend(self, k: int, events: int) -> None:
        """Count a step's events and modules against the piece's budget: the size limit bounds one word,
        this bounds the piece (``set steps = 1000000000`` of ``C -> C`` would fill memory for ever)."""
        self._events_made += events
        self._modules_read += _STEP_COST + sum(len(s.word) for s in self._systems.values() if s.word is not None)
        if self._events_made > MAX_PIECE_EVENTS:
            raise _piece_limit_error(self.model, f"{self._events_made:,} events", k)
        if self._modules_read > MAX_PIECE_MODULES:
            raise _piece_limit_error(self.model, f"{self._modules_read:,} modules read", k)

    def _play_step(self) -> None:
        k = self._step
        last = self.steps
        if k > last or (self.limit_beats is not None and self._start >= self.limit_beats):
            self._finish()
            return
        if k == 0 and self.limit_beats is None and (last + 1) * _STEP_COST > MAX_PIECE_MODULES:
            # every step reads at least _STEP_COST: without a beat limit to cut it, the piece cannot fit
            raise _piece_limit_error(self.model, f"at least {(last + 1) * _STEP_COST:,} modules read", last)
        if self.live is not None:
            self.live.at(self._start)  # the step's inputs: what arrived before the beat it starts
        if self.interpret == "final":
            for s in self._systems.values():
                for i in range(k, last + 1):
                    self._word(s, i)
                    if i < last:  # the steps derived but not played count too (the last one is spent below)
                        self._spend(i, 0)
            k = last
        else:
            for s in self._systems.values():
                self._word(s, k)
        if self.on_step is not None:
            self.on_step(k)
        start = self._start
        if self.on_words is not None:
            self.on_words(k, start, {name: s.word for name, s in self._systems.items()})
        events: list[Event] = []
        ends = [start]
        sources = {name: s.provenance.sources(k) if s.provenance is not None else None
                   for name, s in self._systems.items()}
        for v in self._voices:
            v.player.source = f"step {k}"
            ev, end = v.player.play_word(self._systems[v.system].word, start, step=k, sources=sources[v.system])
            events.extend(ev)
            ends.append(end)
        length = self.step_beats if self.step_beats is not None else max(ends) - start
        stop = start + length
        if self.step_beats is not None:
            events = _cut(events, stop)
            for v in self._voices:
                v.player.now_beats = stop
        if self.limit_beats is not None:
            events = _cut(events, self.limit_beats)
        if (self.markers or k < len(self.sections)) and length > 0:
            events.insert(0, Marker(start, self.sections[k] if k < len(self.sections) else f"step {k}", "section"))
        events.sort(key=_start_of)
        self._spend(k, len(events))
        self._buffer.extend(events)
        self._step = k + 1
        self._start = stop
        if self._step > last:
            self._finish()

    def _finish(self) -> None:
        if self._done:
            return
        self._done = True
        end = self._start
        if self.limit_beats is not None:
            end = min(end, self.limit_beats)
        self._end = end


def _piece_limit_error(model: LSystem, what: str, k: int) -> GrowthLimitError:
    """The per-piece budget is spent: an error at the file's ``set steps`` (or its first line)."""
    message = (f"the piece is too large: {what} by derivation step {k} (a piece may hold at most "
               f"{MAX_PIECE_EVENTS:,} events and read {MAX_PIECE_MODULES:,} modules, a step counting as "
               f"{_STEP_COST}); play fewer steps, or "
               f"cut it with 'set beats' / --beats")
    return GrowthLimitError(setting_error(model, "steps", message).first)


def _cut(events: list[Event], stop: float) -> list[Event]:
    """Events starting before ``stop``; notes that would sound past it end there."""
    out = []
    for e in events:
        if e.start_beats >= stop - _EPS:
            continue
        if isinstance(e, Note) and e.end_beats > stop + _EPS:
            e = replace(e, duration_beats=stop - e.start_beats)
        out.append(e)
    return out


def setting_error(model: LSystem, key: str, message: str) -> SourceError:
    """A SourceError at the file's own ``set KEY`` statement in force, else at its first line."""
    return source_setting_error(model.source_text, model.name, model.folder, key, message)


def _start_of(e: Event) -> float:
    return e.start_beats


def is_turtle_program(model: LSystem) -> bool:
    """A turtle program: no ``player`` statements and a turtle setting (``set angle``, ``length``, ``width``,
    ``lod``). Its ``F`` and ``f`` are the turtle's moves, not notes: it is seen in the 3D view and heard
    through its shape (``lsys-studio sonify``), not droned by the player."""
    return not model.players and any(k in TURTLE_SETTINGS for k, _v in model.settings)


def _default_player_name(model: LSystem) -> str:
    return "player"
