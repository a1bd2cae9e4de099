"""Timed events (thesis 9.6.1.5): the composite hierarchy the Conductor performs, interval by interval.

Every node is a :class:`TEvent` with a start ``offset`` inside its parent (seconds, or an SMPTE duration
such as ``"00:00:10:00"``: 9.6.2 gives all times in SMPTE) and one job: perform an interval ``[a, b)`` of
its own time into :class:`Timed` items stamped with performance seconds.

* :class:`TDevelopment` is a leaf: one Development (an L-system composition, a timed L-system, a cell
  world) with its own tempo map -- learnt from the Tempo events it emits, unless a fixed map is given --
  relocated through a :class:`~lsys_studio.playback.seek.Seeker`.
* :class:`TSequence` plays its children one after another: each starts when the one before ends, plus
  its own offset. :class:`TSynchro` plays them together: each starts at the group's start plus its offset.

A note gives two items: its start, in the interval where it starts, and its end, in the interval where it
ends (so its end is converted to seconds only once the tempo up to there is known). Items with equal
times come note ends first, then in the order the development made them.
"""

from __future__ import annotations

import bisect
import heapq
import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from fractions import Fraction

from lsys_studio.music.events import Event, Marker, Note, Tempo
from lsys_studio.playback.seek import SNAPSHOT_BEATS, Seeker
from lsys_studio.timing.smpte import FrameRate, Timecode, parse_timecode
from lsys_studio.timing.tempo import DEFAULT_BPM, Number, TempoMap, TimingError, as_fraction

__all__ = ["END", "START", "CHASE", "Timed", "TEvent", "TDevelopment", "TComposite", "TSequence", "TSynchro",
           "as_offset", "performance_of"]

START, END, CHASE = "start", "end", "chase"
END_EPSILON = Fraction(1, 10**9)  # past its end a development is asked for events *at* its end (as perform does)
_TEMPO_PASSES = 64  # tempo changes learnt while developing one interval (each pass develops further)


@dataclass(frozen=True, slots=True)
class Timed:
    """An event at performance ``seconds``: its ``start``, the ``end`` of a note, or a ``chase`` event
    (a controller state re-sent after a relocation). ``part`` is the leaf that made it.

    Interval bounds are exact; an event's own time is a float (its beats are floats already), which
    keeps thousands of events per second cheap and is exact to far below a nanosecond.
    """

    seconds: float
    event: Event
    part: TDevelopment
    kind: str = START

    @property
    def order(self) -> tuple[float, bool]:
        """Sort key: time, then note ends before anything else (ties otherwise keep their order)."""
        return self.seconds, self.kind != END


def as_offset(value: Number | Timecode | str | None, rate: FrameRate | None = None) -> Fraction:
    """Seconds of an offset: a number of seconds, a :class:`Timecode`, or SMPTE text (25 fps unless ';')."""
    if value is None:
        return Fraction(0)
    if isinstance(value, Timecode):
        seconds = value.to_seconds()
    elif isinstance(value, str) and (":" in value or ";" in value):
        seconds = parse_timecode(value, rate).to_seconds()
    else:
        seconds = as_fraction(value)
    if seconds < 0:
        raise TimingError(f"an offset cannot be negative ({value!r})")
    return seconds


class TEvent:
    """A node of the timed-event tree; subclasses define the ``_`` methods (local time, ``origin`` = the
    performance seconds of local 0)."""

    def __init__(self, offset: Number | Timecode | str | None = 0, name: str = "") -> None:
        self.offset_s = as_offset(offset)
        self.name = name

    # --- in the parent's time (the root's parent is the performance timeline) ----------------------------
    def perform(self, start_s: Number, end_s: Number) -> list[Timed]:
        """Develop ``[start_s, end_s)``; the items that fall in it, in order."""
        out: list[Timed] = []
        a, b = as_fraction(start_s) - self.offset_s, as_fraction(end_s) - self.offset_s
        if b > a:
            self._perform(a, b, self.offset_s, out)
        out.sort(key=Timed.order.fget)
        return out

    def locate(self, t_s: Number) -> list[Timed]:
        """Re-develop to ``t_s`` as playing through would have; chase items that restore the receivers."""
        out: list[Timed] = []
        self._locate(as_fraction(t_s) - self.offset_s, self.offset_s, out)
        out.sort(key=Timed.order.fget)
        return out

    def drain(self) -> list[Timed]:
        """The ends of the notes still sounding (at the end of a performance), in order."""
        out: list[Timed] = []
        self._drain(self.offset_s, out)
        out.sort(key=Timed.order.fget)
        return out

    @property
    def end_s(self) -> Fraction | None:
        """Where it ends in the parent's time, as far as known (None: never)."""
        length = self.duration_s()
        return None if length is None else self.offset_s + length

    # --- to define -------------------------------------------------------------------------------------
    def reset(self) -> None:
        raise NotImplementedError

    def _perform(self, a: Fraction, b: Fraction, origin: Fraction, out: list[Timed]) -> None:
        raise NotImplementedError

    def _locate(self, t: Fraction, origin: Fraction, out: list[Timed]) -> None:
        raise NotImplementedError

    def _drain(self, origin: Fraction, out: list[Timed]) -> None:
        raise NotImplementedError

    def duration_s(self) -> Fraction | None:
        raise NotImplementedError

    def finished(self) -> bool:
        """Everything performed, every note ended."""
        raise NotImplementedError

    def leaves(self) -> Iterator[TDevelopment]:
        raise NotImplementedError

    def start_of(self, leaf: TDevelopment) -> Fraction | None:
        """Performance seconds (in the parent's time) at which ``leaf`` starts, if known."""
        raise NotImplementedError

    def prepare(self, budget_s: float | None = None) -> bool:
        """Index every leaf for quick relocation; True when done (see :meth:`Seeker.prepare`)."""
        return all([leaf.prepare(budget_s) for leaf in self.leaves()])

    def players(self) -> tuple:
        return tuple(p for leaf in self.leaves() for p in leaf.development.players())


class TDevelopment(TEvent):
    """A Development in performance time (the thesis's TCellSystem, for any kind of development).

    ``tempo_map`` fixes the tempo (the GUI's tempo box); by default the tempo follows the development's
    own Tempo events (120 bpm before the first). ``every_beats``/``snapshots``: see :class:`Seeker`.
    """

    def __init__(self, development, offset: Number | Timecode | str | None = 0, name: str = "", *,
                 tempo_map: TempoMap | None = None, every_beats: Number = SNAPSHOT_BEATS,
                 snapshots: bool = True) -> None:
        super().__init__(offset, name or getattr(development, "title", "") or "development")
        self.development = development
        self.fixed_tempo = tempo_map
        self._known: dict[Fraction, Fraction] = {}  # tempo changes learnt (deterministic: never unlearnt)
        self.sections: dict[tuple[float, str], None] = {}  # section markers learnt: (beats, name), the form
        self.tempo = tempo_map or TempoMap(default_bpm=DEFAULT_BPM)
        self._floats()
        self.tempo_version = 0  # counts changes of the learnt tempo map
        self.seeker = Seeker(development, every_beats, keep=snapshots, listener=self._learn)
        end = development.end_beats
        self.end_beats = None if end is None else as_fraction(end)
        self._order = itertools.count()
        self._clear()

    def _clear(self) -> None:
        self._pending: list[tuple[float, int, int, Event, str]] = []  # (beats, 0 end | 1, seq, event, kind)
        self._done = False

    def reset(self) -> None:
        self.seeker.reset()
        self._clear()

    # --- time ------------------------------------------------------------------------------------------
    def beats_at(self, local_s: Number) -> Fraction:
        """Beats of this development at ``local_s`` seconds after its start."""
        return self.tempo.beats_at(max(as_fraction(local_s), Fraction(0)))

    def seconds_at(self, beats: Number) -> Fraction:
        """Seconds after its start at which ``beats`` sounds."""
        return self.tempo.seconds_at(beats)

    def _floats(self) -> None:
        """The tempo map as floats, for stamping events (see :class:`Timed`)."""
        changes = self.tempo.changes
        self._fb = [float(c.start_beats) for c in changes]
        self._fs = [float(self.tempo.seconds_at(c.start_beats)) for c in changes]
        self._fk = [60 / float(c.bpm) for c in changes]

    def _sec(self, beats: float) -> float:
        i = max(bisect.bisect_right(self._fb, beats) - 1, 0)
        return self._fs[i] + (beats - self._fb[i]) * self._fk[i]

    def duration_s(self) -> Fraction | None:
        return None if self.end_beats is None else self.tempo.seconds_at(self.end_beats)

    def set_tempo(self, tempo_map: TempoMap | None) -> None:
        """Fix the tempo (None: follow the development's own Tempo events again)."""
        self.fixed_tempo = tempo_map
        self.tempo = tempo_map or self._learnt()
        self._floats()
        self.tempo_version += 1

    def _learnt(self) -> TempoMap:
        return TempoMap(sorted(self._known.items()), default_bpm=DEFAULT_BPM)

    def _learn(self, events: Iterable[Event]) -> None:
        """(Seeker listener) Take in the tempo changes and the named sections among ``events``."""
        changed = False
        for e in events:
            if type(e) is Marker and e.kind == "section":
                self.sections[(e.start_beats, e.text)] = None
            elif type(e) is Tempo:
                beat, bpm = as_fraction(e.start_beats), as_fraction(e.bpm)
                if self._known.get(beat) != bpm:
                    self._known[beat] = bpm
                    changed = True
        if changed and self.fixed_tempo is None:
            self.tempo = self._learnt()
            self._floats()
            self.tempo_version += 1

    def learn_to(self, beats: Number) -> None:
        """Develop to ``beats`` so that the tempo up to there is known (a locate follows: moves nothing
        a locate would not)."""
        self.seeker.seek(beats)

    # --- performing ------------------------------------------------------------------------------------
    def _goal(self, target: Fraction) -> Fraction:
        end = self.end_beats
        return target if end is None or target < end else end + END_EPSILON

    def _take(self, events: list[Event]) -> None:
        pending, order = self._pending, self._order
        for e in events:
            heapq.heappush(pending, (e.start_beats, 1, next(order), e, START))
            if type(e) is Note:
                heapq.heappush(pending, (e.start_beats + e.duration_beats, 0, next(order), e, END))

    def _perform(self, a: Fraction, b: Fraction, origin: Fraction, out: list[Timed]) -> None:
        if b <= 0 or self._done:
            return
        target = self.tempo.beats_at(b)
        for _ in range(_TEMPO_PASSES):
            goal = self._goal(target)
            if goal <= self.seeker.now:
                break
            version = self.tempo_version
            self._take(self.seeker.advance(goal))
            if version == self.tempo_version:
                break
            target = self.tempo.beats_at(b)
        self._release(float(target), float(origin), out)
        if self.end_beats is not None and self.seeker.now > self.end_beats and not self._pending:
            self._done = True

    def _release(self, before: float, origin: float, out: list[Timed]) -> None:
        pending, sec, pop = self._pending, self._sec, heapq.heappop
        while pending and pending[0][0] < before:
            beats, _, _, event, kind = pop(pending)
            out.append(Timed(origin + sec(beats), event, self, kind))

    def _drain(self, origin: Fraction, out: list[Timed]) -> None:
        ends = [p for p in self._pending if p[4] == END]
        self._pending = [p for p in self._pending if p[4] != END]
        heapq.heapify(self._pending)
        for beats, _, _, event, kind in sorted(ends):
            out.append(Timed(float(origin) + self._sec(beats), event, self, kind))

    def _locate(self, t: Fraction, origin: Fraction, out: list[Timed]) -> None:
        self._clear()
        local = max(t, Fraction(0))
        target = self.tempo.beats_at(local)
        for _ in range(_TEMPO_PASSES):  # the map up to ``local`` may only be known once developed there
            state = self.seeker.seek(target)
            again = self.tempo.beats_at(local)
            if again == target:
                break
            target = again
        if self.end_beats is not None and target > self.end_beats:
            self._done = True
            return
        at = float(origin + local)
        for e in state.chase(float(target)):
            out.append(Timed(at, e, self, CHASE))

    def finished(self) -> bool:
        return self._done

    def leaves(self) -> Iterator[TDevelopment]:
        yield self

    def start_of(self, leaf: TDevelopment) -> Fraction | None:
        return self.offset_s if leaf is self else None

    def prepare(self, budget_s: float | None = None) -> bool:
        if self.end_beats is None:
            return True
        return self.seeker.prepare(self.end_beats, budget_s)


class TComposite(TEvent):
    """A group of TEvents; :meth:`_starts` says where each child starts in the group's time."""

    def __init__(self, children: Iterable[TEvent] = (), offset: Number | Timecode | str | None = 0,
                 name: str = "") -> None:
        super().__init__(offset, name)
        self.children: list[TEvent] = list(children)

    def add(self, child: TEvent) -> TEvent:
        self.children.append(child)
        return child

    def remove(self, child: TEvent) -> None:
        self.children.remove(child)

    def reset(self) -> None:
        for child in self.children:
            child.reset()

    def _starts(self) -> Iterator[tuple[TEvent, Fraction | None]]:
        raise NotImplementedError

    def _perform(self, a: Fraction, b: Fraction, origin: Fraction, out: list[Timed]) -> None:
        for child, s in self._starts():  # lazily: a sequence places a child once the one before has ended
            if s is not None and b > s:
                child._perform(a - s, b - s, origin + s, out)

    def _locate(self, t: Fraction, origin: Fraction, out: list[Timed]) -> None:
        for child, s in self._starts():
            if s is None:
                child.reset()
            else:
                child._locate(t - s, origin + s, out)

    def _drain(self, origin: Fraction, out: list[Timed]) -> None:
        for child, s in self._starts():
            if s is not None:
                child._drain(origin + s, out)

    def finished(self) -> bool:
        return all(child.finished() for child in self.children)

    def leaves(self) -> Iterator[TDevelopment]:
        for child in self.children:
            yield from child.leaves()

    def start_of(self, leaf: TDevelopment) -> Fraction | None:
        for child, s in self._starts():
            inner = child.start_of(leaf)
            if inner is not None:
                return None if s is None else self.offset_s + s + (inner - child.offset_s)
        return None


class TSequence(TComposite):
    """Children one after another: each starts where the previous one ends, plus its own offset."""

    def _starts(self) -> Iterator[tuple[TEvent, Fraction | None]]:
        at: Fraction | None = Fraction(0)
        for child in self.children:
            start = None if at is None else at + child.offset_s
            yield child, start
            length = child.duration_s()
            at = None if start is None or length is None else start + length

    def duration_s(self) -> Fraction | None:
        end: Fraction | None = Fraction(0)
        for child, s in self._starts():
            length = child.duration_s()
            end = None if s is None or length is None else s + length
        return end


class TSynchro(TComposite):
    """Children together: each starts at the group's start plus its own offset."""

    def _starts(self) -> Iterator[tuple[TEvent, Fraction | None]]:
        for child in self.children:
            yield child, child.offset_s

    def duration_s(self) -> Fraction | None:
        ends = [child.end_s for child in self.children]
        if any(e is None for e in ends):
            return None
        return max(ends, default=Fraction(0))


def performance_of(root: TEvent, items: Iterable[Timed], title: str = ""):
    """The ``start`` items of a performance as a :class:`~lsys_studio.music.events.Performance`.

    One development: its own events, untouched. Several: one timeline in the first development's beats
    (its tempo and metre; the others' are dropped), and a player name used twice gets its
    development's name in front (``name/player``).
    """
    from dataclasses import replace

    from lsys_studio.music.events import Performance, TimeSignature

    leaves = list(root.leaves())
    main = leaves[0]
    title = title or getattr(main.development, "title", "")
    starts = [i for i in items if i.kind == START]
    if len(leaves) == 1:
        return Performance(tuple(i.event for i in starts), title, tuple(main.development.players()))
    players, names, seen = [], {}, set()
    for leaf in leaves:
        for p in leaf.development.players():
            name = p.name if p.name not in seen else f"{leaf.name}/{p.name}"
            seen.add(name)
            names[(id(leaf), p.name)] = name
            players.append(replace(p, name=name))
    origin = root.start_of(main) or Fraction(0)

    def beats(seconds: Number) -> Fraction:
        return main.beats_at(as_fraction(seconds) - origin)

    events = []
    for i in starts:
        e = i.event
        if i.part is not main and isinstance(e, Tempo | TimeSignature):
            continue
        start = beats(i.seconds)
        changes: dict = {"start_beats": float(start)}
        if isinstance(e, Note):
            ends = (root.start_of(i.part) or Fraction(0)) + i.part.seconds_at(e.end_beats)
            changes["duration_beats"] = max(float(beats(ends) - start), 1e-9)
        player = getattr(e, "player", None)
        if (id(i.part), player) in names:
            changes["player"] = names[(id(i.part), player)]
        events.append(replace(e, **changes))
    return Performance(tuple(events), title, tuple(players))
