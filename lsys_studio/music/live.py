"""Live inputs (thesis 11.8, the composer as conductor): names a program binds to a MIDI input, and the
timeline of what arrived on them, which the engine reads at the beat it is developing.

A :class:`LiveBinding` is one ``live NAME = SOURCE(...)`` statement (parsed in :mod:`lsys_studio.lang.live_syntax`):
a controller (``cc``), pitch bend (``bend``), channel pressure (``pressure``), the velocity of played notes
(``velocity``), or the played notes themselves (``notes``: the "played before" context of call and response).

:class:`LiveInputs` is the one place the values live. Whoever owns the input (the Conductor) *feeds* it decoded
values with the beat of the development's timeline at which they take effect; the engine only *reads*: the
development says which beat it is developing (:meth:`LiveInputs.at`) and reads :meth:`LiveInputs.value`, the
last value that arrived strictly before that beat (the binding's default before any). So what develops at beat
``b`` is a function of the events before ``b`` and nothing else: a take (:meth:`LiveInputs.take`) played back
gives the same music, a seek in it lands on the same state. An event is never stamped before a beat already
read (the *high-water* mark), so what has been developed is never contradicted by what arrives later.
Thread-safe: a reader thread may feed while the engine reads.
"""

from __future__ import annotations

import json
import math
import threading
from bisect import bisect_left
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from lsys_studio.errors import UsageError
from lsys_studio.music.theory import midi_to_name, sound_token

__all__ = ["LIVE_SOURCES", "LiveBinding", "LiveInputs", "CHORD_WINDOW_BEATS", "TAKE_VERSION", "MAX_TAKE_EVENTS",
           "decode_midi"]

#: what a name can be bound to, and what its arguments are
LIVE_SOURCES = {"cc": "a controller number (0-127)", "bend": "pitch bend", "pressure": "channel pressure",
                "velocity": "the velocity of played notes", "notes": "the notes played (the 'played before' context)"}
#: onsets closer than this (beats) to the first of a group are one chord of the "played before" context
CHORD_WINDOW_BEATS = 0.125
TAKE_VERSION = 1
#: a take holds at most this many events (a controller streaming for hours is about 1 000 000)
MAX_TAKE_EVENTS = 2_000_000
NOTES_NAME = "\x00notes"  # the timeline of played notes (not a name a program can write)


@dataclass(frozen=True)
class LiveBinding:
    """``live name = source(number, channel K, default D, min A, max B);``: raw MIDI (0-127, bend 0-16383)
    is scaled linearly onto [low, high]; ``default`` is the value before anything arrives (and offline)."""

    name: str
    source: str
    number: int | None = None  # the controller number of 'cc'
    channel: int | None = None  # 1-16; None: any channel
    default: float = 0.0
    low: float = 0.0
    high: float = 1.0
    line: int = 0
    column: int = 0

    def scaled(self, raw: float, full: float = 127.0) -> float:
        """A raw MIDI value (0..full) on this binding's range."""
        return self.low + (self.high - self.low) * (raw / full)

    def raw(self, value: float) -> int:
        """The nearest raw MIDI value (0-127, bend 0-16383) of ``value`` (the studio's sliders send these)."""
        full = 16383 if self.source == "bend" else 127
        span = self.high - self.low
        x = 0.0 if span == 0 else (value - self.low) / span
        return max(0, min(full, round(x * full)))

    def text(self) -> str:
        """The statement as a program writes it (for messages and the documentation)."""
        args = [str(self.number)] if self.number is not None else []
        if self.channel is not None:
            args.append(f"channel {self.channel}")
        if self.source != "notes":
            args += [f"default {self.default:g}", f"min {self.low:g}", f"max {self.high:g}"]
        return f"live {self.name} = {self.source}({', '.join(args)});"


def decode_midi(data: bytes) -> tuple[str, int, int, int] | None:
    """(kind, channel 1-16, a, b) of a channel message: ``cc`` (number, value), ``bend`` (value 0-16383, 0),
    ``pressure`` (value, 0), ``on``/``off`` (pitch, velocity); None for anything else."""
    if len(data) < 2 or data[0] < 0x80 or data[0] >= 0xF0:
        return None
    kind, channel = data[0] & 0xF0, (data[0] & 0x0F) + 1
    a = data[1] & 0x7F
    b = data[2] & 0x7F if len(data) > 2 else 0
    if kind == 0xB0 and len(data) > 2:
        return "cc", channel, a, b
    if kind == 0xE0 and len(data) > 2:
        return "bend", channel, a | (b << 7), 0
    if kind == 0xD0:
        return "pressure", channel, a, 0
    if kind == 0x90 and len(data) > 2:
        return ("on" if b else "off"), channel, a, b
    if kind == 0x80 and len(data) > 2:
        return "off", channel, a, b
    return None


class LiveInputs:
    """The bound names of a program and the timeline of their values (module docstring).

    ``fixed=True`` (a take played back, an offline render): nothing more arrives, a relocation keeps the whole
    timeline. Otherwise (live): a relocation back to beat ``b`` forgets what was stamped at or after ``b``
    (the performance goes on from there) and the high-water mark goes back to ``b``."""

    def __init__(self, bindings: Iterable[LiveBinding] = (), *, fixed: bool = False) -> None:
        self.bindings: dict[str, LiveBinding] = {b.name: b for b in bindings}
        self.fixed = fixed
        self._lock = threading.Lock()
        self._beats: dict[str, list[float]] = {n: [] for n in self.bindings}
        self._values: dict[str, list[float]] = {n: [] for n in self.bindings}
        self._notes: list[tuple[float, int, int, int]] = []  # (beat, pitch, velocity, channel) of note-ons
        self._midi: list[tuple[float, str]] = []  # every message that arrived (beat, hex), bound or not
        self._cursor = 0.0
        self._high = 0.0
        self._count = 0
        # values at the cursor: what arrives is stamped at or after it, so they hold until the cursor moves
        self._cache: dict[str, float] = {}

    def __deepcopy__(self, memo) -> LiveInputs:
        return self  # one timeline shared by every copy of a development's state (snapshots hold no inputs)

    def __copy__(self) -> LiveInputs:
        return self

    # --- what the program bound ------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """The names bound to values (not the played notes), in the program's order."""
        return tuple(n for n, b in self.bindings.items() if b.source != "notes")

    @property
    def hears_notes(self) -> bool:
        """The program takes the played notes as its "played before" context."""
        return any(b.source == "notes" for b in self.bindings.values())

    def defaults(self) -> dict[str, float]:
        return {n: self.bindings[n].default for n in self.names}

    # --- the engine's side: read at the beat being developed ------------------------------------------
    def at(self, beat: float) -> None:
        """The development is now developing ``beat``: later reads see what arrived before it."""
        with self._lock:
            if float(beat) != self._cursor:
                self._cache = {}
            self._cursor = float(beat)
            if self._cursor > self._high:
                self._high = self._cursor

    def value(self, name: str, default: float | None = None) -> float:
        """The value of ``name`` at the cursor: the last one stamped strictly before it, else the default."""
        cached = self._cache.get(name)
        if cached is not None:
            return cached
        beats = self._beats.get(name)
        if beats is None:
            if default is None:
                raise KeyError(name)
            return default
        with self._lock:
            i = bisect_left(beats, self._cursor)
            value = self._values[name][i - 1] if i else self.bindings[name].default
            self._cache[name] = value
            return value

    def played_events(self, memory: int, channel: int | None = None) -> list[tuple]:
        """The last ``memory`` events played before the cursor, oldest first, as music-context events
        (tuples of sound tokens, :func:`lsys_studio.music.theory.sound_token`): onsets within
        :data:`CHORD_WINDOW_BEATS` of the first of a group sound as one chord. ``channel``: only its notes."""
        if memory <= 0:
            return []
        with self._lock:
            i = bisect_left(self._notes, (self._cursor, -1, -1, -1))
            groups: list[list[tuple[float, int]]] = []
            k = i - 1
            # walk back over enough onsets to form ``memory`` groups, then group them forwards
            while k >= 0 and len(groups) <= memory:
                beat, pitch, _velocity, ch = self._notes[k]
                k -= 1
                if channel is not None and ch != channel:
                    continue
                if groups and groups[-1][0][0] - beat <= CHORD_WINDOW_BEATS:
                    groups[-1].insert(0, (beat, pitch))
                else:
                    groups.append([(beat, pitch)])
            onsets = [on for g in reversed(groups) for on in g]
        events: list[list[int]] = []
        first = -math.inf
        for beat, pitch in onsets:
            if events and beat - first <= CHORD_WINDOW_BEATS:
                if pitch not in events[-1]:
                    events[-1].append(pitch)
            else:
                events.append([pitch])
                first = beat
        out = [tuple(sorted(sound_token(midi_to_name(p)) for p in sorted(ev))) for ev in events]
        return out[-memory:]

    # --- the owner's side: feed what arrived -----------------------------------------------------------
    def _stamp(self, beat: float) -> float:
        """Never before a beat already developed: what was read there stays true."""
        return max(float(beat), self._high)

    def set(self, name: str, value: float, beat: float) -> float:
        """``name`` takes ``value`` from ``beat`` (or from the high-water mark, if that is later); the stamp."""
        binding = self.bindings.get(name)
        if binding is None or binding.source == "notes":
            raise UsageError(f"no live value named '{name}' (bound: {', '.join(self.names) or 'none'})")
        if not math.isfinite(value):
            raise UsageError(f"live value {name} = {value}: not a finite number")
        with self._lock:
            stamp = self._stamp(beat)
            self._append(name, stamp, float(value))
            return stamp

    def _append(self, name: str, stamp: float, value: float) -> None:
        self._count += 1
        if self._count > MAX_TAKE_EVENTS:
            raise UsageError(f"too many live events (more than {MAX_TAKE_EVENTS:,}): the take is full")
        beats, values = self._beats[name], self._values[name]
        if beats and beats[-1] == stamp:  # two moves in one interval: the later one wins
            values[-1] = value
            return
        beats.append(stamp)
        values.append(value)

    def note(self, pitch: int, velocity: int, channel: int, beat: float) -> float:
        """A note-on played at ``beat`` (the played-before context; velocity bindings follow it)."""
        with self._lock:
            stamp = self._stamp(beat)
            self._count += 1
            if self._count > MAX_TAKE_EVENTS:
                raise UsageError(f"too many live events (more than {MAX_TAKE_EVENTS:,}): the take is full")
            self._notes.append((stamp, int(pitch), int(velocity), int(channel)))
            for b in self.bindings.values():
                if b.source == "velocity" and b.channel in (None, channel):
                    self._append(b.name, stamp, b.scaled(velocity))
            return stamp

    def feed(self, data: bytes, beat: float) -> list[tuple[str, float]]:
        """A MIDI message that arrived, taking effect at ``beat``: the (name, value) pairs it set (a played
        note sets its velocity bindings; the note itself joins the played notes of ``notes()``)."""
        with self._lock:
            self._count += 1
            if self._count > MAX_TAKE_EVENTS:
                raise UsageError(f"too many live events (more than {MAX_TAKE_EVENTS:,}): the take is full")
            self._midi.append((self._stamp(beat), bytes(data).hex()))
        decoded = decode_midi(bytes(data))
        if decoded is None:
            return []
        kind, channel, a, b = decoded
        if kind == "on":
            if not any(x.source in ("notes", "velocity") and x.channel in (None, channel)
                       for x in self.bindings.values()):
                return []
            self.note(a, b, channel, beat)
            return [(x.name, x.scaled(b)) for x in self.bindings.values()
                    if x.source == "velocity" and x.channel in (None, channel)]
        changed = []
        for binding in self.bindings.values():
            if binding.channel not in (None, channel) or binding.source != kind:
                continue
            if kind == "cc" and binding.number != a:
                continue
            raw, full = (a, 16383.0) if kind == "bend" else ((b, 127.0) if kind == "cc" else (a, 127.0))
            value = binding.scaled(raw, full)
            self.set(binding.name, value, beat)
            changed.append((binding.name, value))
        return changed

    def relocated(self, beat: float) -> None:
        """The transport moved to ``beat``. Live: what was stamped at or after it is forgotten."""
        if self.fixed:
            return
        with self._lock:
            b = float(beat)
            for name in self._beats:
                i = bisect_left(self._beats[name], b)
                del self._beats[name][i:], self._values[name][i:]
            del self._notes[bisect_left(self._notes, (b, -1, -1, -1)):]
            del self._midi[bisect_left(self._midi, (b, "")):]
            self._high = min(self._high, b)
            self._cursor = min(self._cursor, b)
            self._cache = {}

    @property
    def high_water(self) -> float:
        return self._high

    # --- takes -----------------------------------------------------------------------------------------
    def take(self, end_beats: float | None = None) -> dict:
        """Everything that arrived, with its beat: the data of a take file (JSON). ``values`` and ``notes``
        are what the engine reads (a replay reads only them); ``midi`` is every message as it arrived."""
        with self._lock:
            values = [[beat, name, value] for name in self._beats
                      for beat, value in zip(self._beats[name], self._values[name], strict=True)]
            notes = [list(n) for n in self._notes]
            midi = [list(m) for m in self._midi]
        values.sort(key=lambda e: (e[0], list(self.bindings).index(e[1])))
        return {"version": TAKE_VERSION, "bindings": [asdict(b) for b in self.bindings.values()],
                "values": values, "notes": notes, "midi": midi, "end_beats": end_beats}

    def save_take(self, path: str | Path, end_beats: float | None = None) -> None:
        Path(path).write_text(json.dumps(self.take(end_beats)) + "\n", encoding="utf-8")

    def load_take(self, data: dict, where: str = "take") -> None:
        """Fill the timeline from a take's data (checked: a located message for a broken file)."""
        if not isinstance(data, dict) or data.get("version") != TAKE_VERSION:
            raise UsageError(f"{where}: not an LSys Studio take (version {TAKE_VERSION})")
        values, notes = data.get("values", []), data.get("notes", [])
        if not isinstance(values, list) or not isinstance(notes, list):
            raise UsageError(f"{where}: 'values' and 'notes' must be lists")
        if len(values) + len(notes) > MAX_TAKE_EVENTS:
            raise UsageError(f"{where}: more than {MAX_TAKE_EVENTS:,} events")
        taken = {b.get("name") for b in data.get("bindings", []) if isinstance(b, dict)}
        missing = [n for n in taken if n not in self.bindings]
        if missing:
            raise UsageError(f"{where}: the program binds no live name {', '.join(sorted(missing))} "
                             f"(it binds: {', '.join(self.bindings) or 'none'})")
        try:
            rows = sorted((float(b), str(n), float(v)) for b, n, v in values)
            played = sorted((float(b), int(p), int(v), int(c)) for b, p, v, c in notes)
        except (TypeError, ValueError) as exc:
            raise UsageError(f"{where}: a broken event ({exc})") from None
        with self._lock:
            for name in self._beats:
                self._beats[name], self._values[name] = [], []
            for beat, name, value in rows:
                if name not in self.bindings or not (math.isfinite(beat) and math.isfinite(value)):
                    raise UsageError(f"{where}: a broken event at beat {beat}: {name} = {value}")
                self._beats[name].append(beat)
                self._values[name].append(value)
            self._notes = played
            self._count = len(rows) + len(played)
            self._cache = {}

    @classmethod
    def from_take_file(cls, path: str | Path, bindings: Sequence[LiveBinding]) -> tuple[LiveInputs, float | None]:
        """A fixed timeline read from a take file, and the beat where the take ended (None: not said)."""
        p = Path(path)
        try:
            if p.stat().st_size > 512 * 1024 * 1024:
                raise UsageError(f"{p}: a take file may be at most 512 MiB")
            data = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise UsageError(f"cannot read the take {p}: {exc.strerror or exc}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise UsageError(f"{p}: not a take file ({exc})") from None
        live = cls(bindings, fixed=True)
        live.load_take(data, str(p))
        end = data.get("end_beats")
        return live, (float(end) if isinstance(end, (int, float)) and math.isfinite(end) else None)
