"""Musical events: what a player produces and every sink (MIDI port, files, piano roll) consumes.

Frozen, slotted dataclasses with units in their field names. Time is musical (``start_beats``, quarter
note = 1.0); seconds exist only through the tempo map. Values are MIDI-ranged and checked cheaply on
construction: clamping out-of-range values (with a warning) is the player's job, here they raise ValueError.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from enum import IntEnum
from fractions import Fraction

from lsys_studio.music.theory import MAJOR, MODES, Key
from lsys_studio.timing.tempo import DEFAULT_BPM, TempoMap

__all__ = [
    "Event", "ChannelEvent",
    "Note", "ControlChange", "ProgramChange", "PitchBend", "ChannelPressure", "PolyPressure", "SysEx",
    "Tempo", "TimeSignature", "KeySignature", "Marker", "ARTICULATIONS", "TEMPO_RAMP_KINDS", "meter_events",
    "CONDUCTOR_TYPES", "MIN_BPM", "MAX_BPM", "DRUM_CHANNEL",
    "PlayerInfo", "Performance", "InstantRank", "instant_rank",
]

MIN_BPM, MAX_BPM = 3.6, 1000.0  # the tempi a MIDI file can hold (and the range every tempo setting accepts)
DRUM_CHANNEL = 10
MARKER_KINDS = ("section", "marker")
TEMPO_RAMP_KINDS = ("", "accel", "rit", "ramp")


def _check_time(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number of beats >= 0, not {value!r}")


def _check_range(name: str, value: int, low: int, high: int) -> None:
    if not (isinstance(value, int) and low <= value <= high):
        raise ValueError(f"{name} must be an integer in {low}..{high}, not {value!r}")


class Event:
    """Base of all events: each has ``start_beats``; ``end_beats`` is where it stops sounding."""

    __slots__ = ()
    start_beats: float

    @property
    def end_beats(self) -> float:
        return self.start_beats


class ChannelEvent(Event):
    """An event that belongs to a player and a MIDI channel (1–16)."""

    __slots__ = ()
    channel: int
    player: str

    def _check_channel(self) -> None:
        _check_time("start_beats", self.start_beats)
        _check_range("channel", self.channel, 1, 16)


@dataclass(frozen=True, slots=True)
class Note(ChannelEvent):
    """A sounding note. ``source`` names the production or cell that made it (provenance).

    ``written_beats`` is the value the score shows when the note sounds shorter than written (a gate
    or staccato; None: as long as it sounds); ``articulation`` holds space-separated marks from
    :data:`ARTICULATIONS` ("staccato accent", "slur-start" ...) for the notation passes.
    """

    start_beats: float
    duration_beats: float
    pitch: int
    velocity: int = 100
    release_velocity: int = 64
    channel: int = 1
    player: str = ""
    source: str | None = None
    written_beats: float | None = None
    articulation: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        if not (math.isfinite(self.duration_beats) and self.duration_beats > 0):
            raise ValueError(f"duration_beats must be a finite number > 0, not {self.duration_beats!r}")
        _check_range("pitch", self.pitch, 0, 127)
        _check_range("velocity", self.velocity, 1, 127)
        _check_range("release_velocity", self.release_velocity, 0, 127)

    @property
    def end_beats(self) -> float:
        return self.start_beats + self.duration_beats

    @property
    def notated_beats(self) -> float:
        """The length the score writes: ``written_beats`` when given, else the sounding length."""
        return self.duration_beats if self.written_beats is None else self.written_beats


#: The marks a Note's ``articulation`` may hold (slur ends mark the first and last note under a slur).
ARTICULATIONS = ("staccato", "tenuto", "accent", "slur-start", "slur-stop")


@dataclass(frozen=True, slots=True)
class ControlChange(ChannelEvent):
    """Continuous controller ``controller`` (0–127) set to ``value`` (0–127)."""

    start_beats: float
    controller: int
    value: int
    channel: int = 1
    player: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        _check_range("controller", self.controller, 0, 127)
        _check_range("value", self.value, 0, 127)


@dataclass(frozen=True, slots=True)
class ProgramChange(ChannelEvent):
    """Program (timbre) change; ``program`` is the MIDI byte 0–127 (GM number minus one)."""

    start_beats: float
    program: int
    channel: int = 1
    player: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        _check_range("program", self.program, 0, 127)


@dataclass(frozen=True, slots=True)
class PitchBend(ChannelEvent):
    """Pitch bend; ``value`` -8192..8191, 0 = centre."""

    start_beats: float
    value: int
    channel: int = 1
    player: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        _check_range("value", self.value, -8192, 8191)


@dataclass(frozen=True, slots=True)
class ChannelPressure(ChannelEvent):
    """Channel aftertouch, ``value`` 0–127."""

    start_beats: float
    value: int
    channel: int = 1
    player: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        _check_range("value", self.value, 0, 127)


@dataclass(frozen=True, slots=True)
class PolyPressure(ChannelEvent):
    """Polyphonic aftertouch on one ``pitch``, ``value`` 0–127."""

    start_beats: float
    pitch: int
    value: int
    channel: int = 1
    player: str = ""

    def __post_init__(self) -> None:
        self._check_channel()
        _check_range("pitch", self.pitch, 0, 127)
        _check_range("value", self.value, 0, 127)


@dataclass(frozen=True, slots=True)
class SysEx(Event):
    """System exclusive message; ``data`` are the bytes between F0 and F7, each 0–127."""

    start_beats: float
    data: tuple[int, ...]
    player: str = ""

    def __post_init__(self) -> None:
        _check_time("start_beats", self.start_beats)
        if not isinstance(self.data, tuple):
            raise ValueError(f"SysEx data must be a tuple of ints, not {type(self.data).__name__}")
        for i, b in enumerate(self.data):
            _check_range(f"SysEx data[{i}]", b, 0, 127)


@dataclass(frozen=True, slots=True)
class Tempo(Event):
    """Tempo change to ``bpm`` quarter notes per minute (3.6–1000, what a MIDI file can hold).

    ``ramp`` marks the steps of a gradual change (:func:`lsys_studio.timing.tempo.ramp_steps`): "accel"
    or "rit" on its first step, "ramp" on the others; the plain Tempo at its end is the new tempo.
    """

    start_beats: float
    bpm: float
    ramp: str = ""

    def __post_init__(self) -> None:
        _check_time("start_beats", self.start_beats)
        if not (math.isfinite(self.bpm) and MIN_BPM <= self.bpm <= MAX_BPM):
            raise ValueError(f"bpm must be in {MIN_BPM:g}..{MAX_BPM:g}, not {self.bpm!r}")
        if self.ramp not in TEMPO_RAMP_KINDS:
            raise ValueError(f"tempo ramp must be one of {TEMPO_RAMP_KINDS}, not {self.ramp!r}")


@dataclass(frozen=True, slots=True)
class TimeSignature(Event):
    """Time signature ``numerator``/``denominator`` (denominator a power of two, 1–64)."""

    start_beats: float
    numerator: int = 4
    denominator: int = 4

    def __post_init__(self) -> None:
        _check_time("start_beats", self.start_beats)
        _check_range("numerator", self.numerator, 1, 64)
        if self.denominator not in (1, 2, 4, 8, 16, 32, 64):
            raise ValueError(f"denominator must be a power of two 1..64, not {self.denominator!r}")

    @property
    def measure_beats(self) -> float:
        """Length of one measure in beats (quarter notes)."""
        return self.numerator * 4.0 / self.denominator

    @property
    def beat_length(self) -> Fraction:
        """Exact length of one signature beat in quarter notes (1/2 in 6/8): a bars:beats:ticks *beat*."""
        return Fraction(4, self.denominator)

    @property
    def bar_length(self) -> Fraction:
        """Exact length of one bar in quarter notes (3 in 6/8)."""
        return self.numerator * self.beat_length


@dataclass(frozen=True, slots=True)
class KeySignature(Event):
    """Key signature: ``sharps`` -7..7 (negative = flats) and ``mode``. ``player`` empty = all players."""

    start_beats: float
    sharps: int = 0
    mode: str = MAJOR
    player: str = ""

    def __post_init__(self) -> None:
        _check_time("start_beats", self.start_beats)
        _check_range("sharps", self.sharps, -7, 7)
        if self.mode not in MODES:
            raise ValueError(f"mode must be 'major' or 'minor', not {self.mode!r}")

    @property
    def key(self) -> Key:
        return Key(self.sharps, self.mode)

    @property
    def tonic_pc(self) -> int:
        return self.key.tonic_pc

    @property
    def tonic_name(self) -> str:
        return self.key.tonic_name


@dataclass(frozen=True, slots=True)
class Marker(Event):
    """A structural label: ``kind`` "section" (a form section, e.g. exposition) or "marker"."""

    start_beats: float
    text: str
    kind: str = "marker"

    def __post_init__(self) -> None:
        _check_time("start_beats", self.start_beats)
        if self.kind not in MARKER_KINDS:
            raise ValueError(f"marker kind must be 'section' or 'marker', not {self.kind!r}")


def meter_events(numerator: int, denominator: int, pickup_beats: float = 0.0) -> list[TimeSignature]:
    """The time signature at beat 0, after a pickup (upbeat) bar of ``pickup_beats`` when given: the
    pickup is a short bar of its own (as a MIDI file holds it; the score numbers it 0 and shows the
    main signature). ValueError when the pickup is not a whole number of beats shorter than a bar."""
    if not pickup_beats:
        return [TimeSignature(0.0, numerator, denominator)]
    count = pickup_beats * denominator / 4
    if count != int(count) or not 0 < count < numerator:
        raise ValueError(f"a pickup of {pickup_beats:g} beats is not a whole number of 1/{denominator} notes "
                         f"shorter than a {numerator}/{denominator} bar")
    return [TimeSignature(0.0, int(count), denominator), TimeSignature(float(pickup_beats), numerator, denominator)]


#: Events that describe the whole composition and go to the conductor track.
CONDUCTOR_TYPES = (Tempo, TimeSignature, Marker)


@dataclass(frozen=True, slots=True)
class PlayerInfo:
    """A player's voicing: ``channel`` 1–16 and GM ``program`` 0–127 (the MIDI byte)."""

    name: str
    channel: int = 1
    program: int = 0

    def __post_init__(self) -> None:
        _check_range("channel", self.channel, 1, 16)
        _check_range("program", self.program, 0, 127)

    @property
    def is_drums(self) -> bool:
        return self.channel == DRUM_CHANNEL


@dataclass(frozen=True, slots=True)
class Performance:
    """A finished composition: ``events`` sorted by start (stable), ``title``, ``players`` and ``composer``.

    A player named by an event but missing from ``players`` is described by :meth:`player_info`
    from its first event (channel) with program 0.
    """

    events: tuple[Event, ...] = ()
    title: str = ""
    players: tuple[PlayerInfo, ...] = ()
    composer: str = ""
    _starts: tuple[float, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        events = tuple(sorted(self.events, key=_start))
        for e in events:
            if not isinstance(e, Event):
                raise ValueError(f"not an event: {e!r}")
        object.__setattr__(self, "events", events)
        object.__setattr__(self, "players", tuple(self.players))
        object.__setattr__(self, "_starts", tuple(e.start_beats for e in events))
        names = [p.name for p in self.players]
        if len(set(names)) != len(names):
            raise ValueError(f"player names must be unique, got {names}")

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def notes(self) -> tuple[Note, ...]:
        return tuple(e for e in self.events if isinstance(e, Note))

    def of_type(self, *types: type) -> tuple[Event, ...]:
        return tuple(e for e in self.events if isinstance(e, types))

    @property
    def end_beats(self) -> float:
        """Where the last event stops sounding (0.0 when empty)."""
        return max((e.end_beats for e in self.events), default=0.0)

    @property
    def length_beats(self) -> float:
        return self.end_beats

    def player_names(self) -> tuple[str, ...]:
        """Declared players first, then any other player named by an event, in order of appearance."""
        names = [p.name for p in self.players]
        for e in self.events:
            name = getattr(e, "player", None)
            if name is not None and not isinstance(e, KeySignature) and name not in names:
                names.append(name)
        return tuple(names)

    def player_info(self, name: str) -> PlayerInfo:
        for p in self.players:
            if p.name == name:
                return p
        channel = next((e.channel for e in self.events
                        if isinstance(e, ChannelEvent) and e.player == name), 1)
        program = next((e.program for e in self.events
                        if isinstance(e, ProgramChange) and e.player == name), 0)
        return PlayerInfo(name, channel, program)

    def by_player(self) -> dict[str, tuple[Event, ...]]:
        """Each player's own events (channel events, SysEx, player-specific key signatures)."""
        out: dict[str, list[Event]] = {name: [] for name in self.player_names()}
        for e in self.events:
            if isinstance(e, ChannelEvent | SysEx) or (isinstance(e, KeySignature) and e.player):
                out.setdefault(e.player, []).append(e)
        return {k: tuple(v) for k, v in out.items()}

    def conductor_events(self) -> tuple[Event, ...]:
        """Tempo, time signatures, markers and key signatures meant for all players."""
        return tuple(e for e in self.events
                     if isinstance(e, CONDUCTOR_TYPES) or (isinstance(e, KeySignature) and not e.player))

    def between(self, start_beats: float, end_beats: float) -> tuple[Event, ...]:
        """Events starting in ``[start_beats, end_beats)``."""
        lo = bisect.bisect_left(self._starts, start_beats)
        hi = bisect.bisect_left(self._starts, end_beats)
        return self.events[lo:hi]

    def tempos(self) -> tuple[Tempo, ...]:
        return tuple(e for e in self.events if isinstance(e, Tempo))

    def tempo_map(self) -> TempoMap:
        """The tempo changes as a :class:`~lsys_studio.timing.tempo.TempoMap` (120 bpm before the first)."""
        return TempoMap(self.tempos(), default_bpm=DEFAULT_BPM)

    def seconds_at(self, beats: float) -> float:
        """Seconds from the start to ``beats`` through the tempo changes."""
        return float(self.tempo_map().seconds_at(beats))

    @property
    def end_seconds(self) -> float:
        return self.seconds_at(self.end_beats)

    def with_events(self, events: Iterable[Event]) -> Performance:
        return Performance(tuple(events), self.title, self.players, self.composer)

    def without_players(self, names: Iterable[str]) -> Performance:
        """The performance with the named players left out (their notes, controllers and parts): what is
        heard when they are muted. The conductor's events stay."""
        names = frozenset(names)
        if not names:
            return self
        own = (ChannelEvent, SysEx, KeySignature)
        return Performance(tuple(e for e in self.events if not (isinstance(e, own) and e.player in names)),
                           self.title, tuple(p for p in self.players if p.name not in names), self.composer)


def _start(e: Event) -> float:
    return e.start_beats


class InstantRank(IntEnum):
    """Order of the MIDI messages that share one instant (a tick of a file, a moment of playback):
    ends free their keys before anything starts again, and programs, controllers and bends are set
    before the notes they colour. The file writer and the live buffer both sort by it."""

    NOTE_OFF = 0
    META = 1
    SYSEX = 2
    PROGRAM = 3
    CONTROL = 4
    BEND = 5
    NOTE_ON = 6
    TOUCH = 7
    OTHER = 8


_RANKS = ((SysEx, InstantRank.SYSEX), (ProgramChange, InstantRank.PROGRAM), (ControlChange, InstantRank.CONTROL),
          (PitchBend, InstantRank.BEND), (Note, InstantRank.NOTE_ON), (ChannelPressure, InstantRank.TOUCH),
          (PolyPressure, InstantRank.TOUCH))


def instant_rank(event: Event) -> InstantRank:
    """The rank of the message that starts ``event`` (a Note's end is :attr:`InstantRank.NOTE_OFF`)."""
    for kind, rank in _RANKS:
        if isinstance(event, kind):
            return rank
    return InstantRank.OTHER
