"""Pure notation passes between events and a score writer: measures, quantisation, voices, ties.

Every duration that leaves this module is one a notation program can write: a plain, dotted or
double-dotted value, or a value inside a 3:2 triplet that fills exactly one beat. Time inside the pass is
an integer count of grid units, so nothing is lost to float error; offsets come out as Fractions of beats.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

from lsys_studio.music.dynamics import loudness, mark_for
from lsys_studio.music.events import (
    ControlChange,
    KeySignature,
    Marker,
    Note,
    Performance,
    PlayerInfo,
    Tempo,
    TimeSignature,
)

__all__ = ["Grid", "MeasureSpan", "Element", "NotatedMeasure", "NotatedPart", "NotatedScore",
           "Placed", "Dynamic", "Wedge", "clef_for", "GRAND_STAFF_PROGRAMS", "BASS_CLEF_PROGRAMS", "layout_measures", "notate", "notate_part", "dynamics_of",
           "DEFAULT_GRID", "MIN_RAMP_NOTES"]

#: A crescendo or diminuendo hairpin needs this many notes in a row getting louder (softer), ending
#: at another mark than it started from.
MIN_RAMP_NOTES = 3
_CC_EXPRESSION = 11

# (type name, length in beats) from the longest; dots are added below.
_TYPES = (("breve", Fraction(8)), ("whole", Fraction(4)), ("half", Fraction(2)), ("quarter", Fraction(1)),
          ("eighth", Fraction(1, 2)), ("16th", Fraction(1, 4)), ("32nd", Fraction(1, 8)),
          ("64th", Fraction(1, 16)))
_TRIPLET = Fraction(2, 3)


@dataclass(frozen=True, slots=True)
class Grid:
    """Quantisation grid. ``duple``: divisions of a beat in straight time (8 = thirty-second notes);
    ``triplet``: divisions of a beat that is written as a triplet (3 = triplet eighths, 6 = triplet
    sixteenths, 0 = never); ``max_voices``: voices per part before overlapping notes get shortened."""

    duple: int = 8
    triplet: int = 3
    max_voices: int = 4

    def __post_init__(self) -> None:
        if self.duple not in (1, 2, 4, 8, 16):
            raise ValueError(f"duple grid must be 1, 2, 4, 8 or 16 divisions per beat, not {self.duple}")
        if self.triplet not in (0, 3, 6, 12):
            raise ValueError(f"triplet grid must be 0, 3, 6 or 12 divisions per beat, not {self.triplet}")
        if not 1 <= self.max_voices <= 4:
            raise ValueError(f"max_voices must be in 1..4, not {self.max_voices}")

    @property
    def unit(self) -> int:
        """Grid units per beat: a multiple of both grids and of 16 (time signatures down to x/64)."""
        return math.lcm(self.duple, self.triplet or 1, 16)

    def values(self, in_triplet: bool) -> tuple[tuple[int, str, int, int], ...]:
        """Writable (length in units, type, dots, undotted length), longest first, on this grid's steps."""
        if in_triplet and not self.triplet:
            return ()
        unit = self.unit
        step = unit // (self.triplet if in_triplet else self.duple)
        out = []
        for name, beats in _TYPES:
            for dots in (0, 1, 2):
                length = beats * (2 - Fraction(1, 2 ** dots)) * unit * (_TRIPLET if in_triplet else 1)
                if length.denominator == 1 and length % step == 0 and (not in_triplet or length < unit):
                    out.append((int(length), name, dots, int(beats * unit)))
        return tuple(sorted(out, reverse=True))


DEFAULT_GRID = Grid()


@dataclass(frozen=True, slots=True)
class MeasureSpan:
    """One bar: ``number`` from 1, ``start`` and ``length`` in grid units, its time signature and
    whether that signature is new here."""

    number: int
    start: int
    length: int
    numerator: int
    denominator: int
    new_time: bool
    pickup: bool = False  # a pickup (upbeat) bar: numbered 0, shorter than its signature says

    @property
    def end(self) -> int:
        return self.start + self.length


@dataclass(frozen=True, slots=True)
class Element:
    """A written note, chord or rest (``pitches`` empty) at ``offset`` beats into its measure.

    ``tuplet`` is 3 inside a 3:2 triplet (``bracket`` "start"/"stop" on its ends), ``tie`` is "start",
    "continue" or "stop" on pieces of one split note, ``hidden`` marks filler rests of voices 2–4.
    ``beams`` has one entry per beam level: "start", "continue", "stop", "partial-left", "partial-right".
    """

    offset: Fraction
    duration: Fraction
    pitches: tuple[int, ...]
    type: str
    dots: int = 0
    tuplet: int = 0
    bracket: str | None = None
    tie: str | None = None
    hidden: bool = False
    beams: tuple[str, ...] = ()
    articulations: tuple[str, ...] = ()  # from Note.articulation, on the first piece of a note


@dataclass(frozen=True, slots=True)
class NotatedMeasure:
    span: MeasureSpan
    voices: tuple[tuple[int, tuple[Element, ...]], ...]  # (voice number from 1, elements)


@dataclass(frozen=True, slots=True)
class Placed:
    """A conductor item placed in the score: measure index, ``offset`` beats into it, and the event."""

    measure: int
    offset: Fraction
    event: Tempo | Marker | KeySignature


@dataclass(frozen=True, slots=True)
class Dynamic:
    """A dynamic mark (``mark`` from :data:`lsys_studio.music.dynamics.DYNAMIC_MARKS`) at a note."""

    start_beats: float
    mark: str


@dataclass(frozen=True, slots=True)
class Wedge:
    """A hairpin, "crescendo" or "diminuendo", from the note at ``start`` to the note at ``end``
    (each a (measure index, offset beats) pair)."""

    kind: str
    start: tuple[int, Fraction]
    end: tuple[int, Fraction]


@dataclass(frozen=True, slots=True)
class NotatedPart:
    info: PlayerInfo
    measures: tuple[NotatedMeasure, ...]
    keys: tuple[Placed, ...]  # key signatures, each at the start of a measure
    lowest: int | None  # lowest and highest pitch (for a clef), None when the part has no notes
    highest: int | None
    dynamics: tuple[Placed, ...] = ()  # Dynamic marks, at the notes where the loudness changes
    wedges: tuple[Wedge, ...] = ()
    clef: str = "treble"  # see :func:`clef_for`
    staff: int = 0  # 0: a part of one staff; 1 and 2: the upper and lower staff of a grand staff

    @property
    def is_drums(self) -> bool:
        return self.info.is_drums


@dataclass(frozen=True, slots=True)
class NotatedScore:
    title: str
    composer: str
    grid: Grid
    measures: tuple[MeasureSpan, ...]
    parts: tuple[NotatedPart, ...]
    tempos: tuple[Placed, ...]
    markers: tuple[Placed, ...]


# --- measures -------------------------------------------------------------------------------------

def layout_measures(time_signatures: Iterable[TimeSignature], end_beats: float,
                    grid: Grid = DEFAULT_GRID) -> tuple[MeasureSpan, ...]:
    """Bars from beat 0 until ``end_beats`` is covered (at least one bar). A time signature takes effect
    at the first barline at or after its start (a change inside a bar waits for the next bar)."""
    unit = grid.unit
    pending = sorted(time_signatures, key=lambda t: t.start_beats)
    # an end within half a straight grid step of a barline snaps onto it: no empty bar after it
    end = max(1, math.ceil(end_beats * unit - unit / grid.duple / 2))
    num, den, i, pos, out = 4, 4, 0, 0, []
    while pos < end or not out:
        new = not out
        while i < len(pending) and round(pending[i].start_beats * unit) <= pos:
            if (pending[i].numerator, pending[i].denominator) != (num, den):
                num, den, new = pending[i].numerator, pending[i].denominator, True
            i += 1
        length = num * 4 * unit // den
        out.append(MeasureSpan(len(out) + 1, pos, length, num, den, new))
        pos += length
    if len(out) >= 2 and out[1].new_time and out[1].denominator == out[0].denominator \
            and out[0].numerator < out[1].numerator:  # a short first bar before the metre: a pickup
        first, second = out[0], out[1]
        out[0] = MeasureSpan(0, first.start, first.length, second.numerator, second.denominator, True, True)
        out[1] = MeasureSpan(1, second.start, second.length, second.numerator, second.denominator, False)
        out[2:] = [MeasureSpan(m.number - 1, m.start, m.length, m.numerator, m.denominator, m.new_time)
                   for m in out[2:]]
    return tuple(out)


class _Layout:
    """Measure lookup and the beat regions (one beat each, from the barline) a grid is chosen for."""

    def __init__(self, measures: Sequence[MeasureSpan], grid: Grid) -> None:
        self.measures = measures
        self.grid = grid
        self.unit = grid.unit
        self.starts = [m.start for m in measures]
        self.end = measures[-1].end

    def measure_index(self, units: float) -> int:
        return max(0, bisect.bisect_right(self.starts, units) - 1)

    def region(self, units: float) -> tuple[int, int]:
        """(start, length) in units of the beat region holding position ``units``."""
        m = self.measures[self.measure_index(units)]
        r = min(int((units - m.start) // self.unit), (m.length - 1) // self.unit)
        start = m.start + max(0, r) * self.unit
        return start, min(self.unit, m.end - start)


# --- quantisation and voices ----------------------------------------------------------------------

def _choose_triplet_regions(lay: _Layout, points: Iterable[float]) -> set[int]:
    """Beat regions where snapping the boundaries to the triplet grid errs less than the straight grid."""
    grid, unit = lay.grid, lay.unit
    if not grid.triplet:
        return set()
    errors: dict[int, list[float]] = {}
    for b in points:
        u = b * unit
        start, length = lay.region(u)
        if length != unit:
            continue
        x = (u - start) / unit
        err = errors.setdefault(start, [0.0, 0.0])
        err[0] += abs(x * grid.duple - round(x * grid.duple)) / grid.duple
        err[1] += abs(x * grid.triplet - round(x * grid.triplet)) / grid.triplet
    return {start for start, (duple, trip) in errors.items() if trip < duple - 1e-9}


def _quantiser(lay: _Layout, triplets: set[int]):
    unit, grid = lay.unit, lay.grid

    def step_at(start: int) -> int:
        return unit // (grid.triplet if start in triplets else grid.duple)

    def snap(b: float) -> int:
        """Nearest grid point to beat ``b``."""
        u = b * unit
        start, _length = lay.region(u)
        return start + round((u - start) / step_at(start)) * step_at(start)

    def step(point: int) -> int:
        """Grid step of the region holding ``point``."""
        return step_at(lay.region(point)[0])

    return snap, step


def _quantise(notes: Sequence[Note], lay: _Layout, triplets: set[int],
              marks: dict[int, set[str]] | None = None) -> dict[tuple[int, int], set[int]]:
    """Chords keyed by quantised (start, end) of the written values; a note that would vanish keeps one
    grid step. ``marks`` collects each start's articulations."""
    snap, step = _quantiser(lay, triplets)
    chords: dict[tuple[int, int], set[int]] = {}
    for n in notes:
        s, e = snap(n.start_beats), snap(n.start_beats + n.notated_beats)
        if n.articulation and marks is not None:
            marks.setdefault(s, set()).update(n.articulation.split())
        if e <= s:
            e = s + step(s)
        if e > lay.end:  # a vanishing note at the very end: its one step goes before the last barline
            s, e = lay.end - step(lay.end - 1), lay.end
        chords.setdefault((s, e), set()).add(n.pitch)
    return chords


def _assign_voices(chords: dict[tuple[int, int], set[int]], max_voices: int) -> list[list[list]]:
    """First-fit interval partitioning into at most ``max_voices`` voices of non-overlapping chords.
    Beyond that, the voice that frees first has its last chord cut short (or merged when it starts
    together with the new one): notation only, the MIDI file keeps every note as played."""
    voices: list[list[list]] = []
    for (s, e) in sorted(chords):
        pitches = chords[(s, e)]
        for v in voices:
            if v[-1][1] <= s:
                v.append([s, e, pitches])
                break
        else:
            if len(voices) < max_voices:
                voices.append([[s, e, pitches]])
                continue
            v = min(voices, key=lambda v: v[-1][1])
            last = v[-1]
            if last[0] < s:
                last[1] = s
                v.append([s, e, pitches])
            else:
                last[2] = last[2] | pitches
    return voices


# --- writing durations ----------------------------------------------------------------------------

def _voice_triplets(lay: _Layout, chords: Sequence[list]) -> set[int]:
    """Regions this voice writes as triplets: those holding a boundary off the straight grid."""
    step = lay.unit // lay.grid.duple
    out = set()
    for s, e, _p in chords:
        for u in (s, e):
            start, _length = lay.region(u)
            if (u - start) % step:
                out.add(start)
    return out


def _pieces(s: int, e: int, lay: _Layout, triplets: set[int], values: dict[bool, tuple],
            aligned: bool) -> list[tuple]:
    """Split [s, e) at barlines and triplet-region edges, then into writable values (greedy, longest
    first; with ``aligned``, as rests are written, a value has at most one dot and starts on a multiple of
    its length or of the beat).
    Returns (start, length, type, dots, in_triplet)."""
    unit, out, pos = lay.unit, [], s
    while pos < e:
        m = lay.measures[lay.measure_index(pos)]
        r_start, r_len = lay.region(pos)
        in_trip = r_start in triplets
        if in_trip:
            stop = min(e, r_start + r_len)
        else:
            stop = min(e, m.end)
            nxt = r_start + r_len
            while nxt < stop and nxt not in triplets:
                nxt += unit
            stop = min(stop, nxt)
        if stop <= pos:
            raise AssertionError(f"notation pass: no progress at unit {pos} (layout ends at {lay.end})")
        while pos < stop:
            for length, name, dots, base in values[in_trip]:
                if length <= stop - pos and not (aligned and not in_trip and (
                        dots > 1 or (pos - m.start) % min(base * (2 if dots else 1), unit))):
                    out.append((pos, length, name, dots, in_trip))
                    pos += length
                    break
            else:  # cannot happen on the grid; keep the pass total rather than loop forever
                raise AssertionError(f"no writable duration for {stop - pos} units")
    return out


def _write_voice(chords: Sequence[list], cover: Sequence[tuple[int, int]], lay: _Layout,
                 hidden_rests: bool, marks: dict[int, set[str]] | None = None) -> list[tuple[int, Element]]:
    """Notes of one voice plus rests filling ``cover`` (unit intervals), as (start units, Element)."""
    unit, grid = lay.unit, lay.grid
    triplets = _voice_triplets(lay, chords)
    values = {False: grid.values(False), True: grid.values(True)}
    items: list[tuple[int, int, tuple[int, ...]]] = [(s, e, tuple(sorted(p))) for s, e, p in chords]
    gaps, i = [], 0
    for c0, c1 in cover:  # rests in the gaps of each covered interval (intervals sorted, disjoint)
        pos = c0
        while i < len(items) and items[i][1] <= c0:
            i += 1
        while pos < c1:
            if i < len(items) and items[i][0] < c1:
                if items[i][0] > pos:
                    gaps.append((pos, items[i][0], ()))
                pos = max(pos, items[i][1])
                i += 1
            else:
                gaps.append((pos, c1, ()))
                pos = c1
    items = sorted(items + gaps)
    out: list[tuple[int, Element]] = []
    for s, e, pitches in items:
        pieces = _pieces(s, e, lay, triplets, values, aligned=not pitches)
        last = len(pieces) - 1
        for k, (ps, length, name, dots, in_trip) in enumerate(pieces):
            tie = None
            if pitches and last:
                tie = "start" if k == 0 else ("stop" if k == last else "continue")
            m = lay.measures[lay.measure_index(ps)]
            arts = tuple(a for a in _MARK_ORDER if a in marks.get(s, ())) if (marks and pitches and k == 0) else ()
            out.append((ps, Element(Fraction(ps - m.start, unit), Fraction(length, unit), pitches, name, dots,
                                    3 if in_trip else 0, None, tie, hidden_rests and not pitches, (),
                                    arts)))
    return _bracket_triplets(out, lay)


def _bracket_triplets(items: list[tuple[int, Element]], lay: _Layout) -> list[tuple[int, Element]]:
    """Mark the first and last element of each one-beat triplet group."""
    groups: dict[int, list[int]] = {}
    for i, (ps, el) in enumerate(items):
        if el.tuplet:
            groups.setdefault(lay.region(ps)[0], []).append(i)
    for idx in groups.values():
        items[idx[0]] = (items[idx[0]][0], replace(items[idx[0]][1], bracket="start"))
        items[idx[-1]] = (items[idx[-1]][0], replace(items[idx[-1]][1], bracket="stop"))
    return items


_BEAM_LEVELS = {"eighth": 1, "16th": 2, "32nd": 3, "64th": 4}


def _beam(elements: list[Element], span: MeasureSpan) -> list[Element]:
    """Beam runs of notes of an eighth or shorter inside one beat (a dotted quarter in compound time,
    a triplet group on its own); rests and longer notes break a run."""
    compound = span.denominator == 8 and span.numerator % 3 == 0
    window = Fraction(3, 2) if compound else Fraction(1)
    runs: list[list[int]] = []
    last_key = None
    for i, el in enumerate(elements):
        level = _BEAM_LEVELS.get(el.type, 0) if el.pitches else 0
        key = (el.offset // (1 if el.tuplet else window), el.tuplet) if level else None
        if key is not None and key == last_key and runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        elif key is not None:
            runs.append([i])
        last_key = key
    out = list(elements)
    for run in runs:
        if len(run) < 2:
            continue
        levels = [_BEAM_LEVELS[elements[i].type] for i in run]
        beams: list[list[str]] = [[] for _ in run]
        for lvl in range(1, max(levels) + 1):
            k = 0
            while k < len(run):
                if levels[k] < lvl:
                    k += 1
                    continue
                j = k
                while j + 1 < len(run) and levels[j + 1] >= lvl:
                    j += 1
                if j > k:
                    beams[k].append("start")
                    beams[k + 1:j] = [b + ["continue"] for b in beams[k + 1:j]]
                    beams[j].append("stop")
                else:
                    beams[k].append("partial-right" if k == 0 else "partial-left")
                k = j + 1
        for i, b in zip(run, beams, strict=True):
            out[i] = replace(elements[i], beams=tuple(b))
    return out


# --- parts and scores -----------------------------------------------------------------------------

_MARK_ORDER = ("staccato", "tenuto", "accent", "slur-start", "slur-stop")


def _note_triplets(lay: _Layout, notes: Sequence[Note]) -> set[int]:
    """The triplet regions of a part's notes (their starts and written ends)."""
    return _choose_triplet_regions(lay, (b for n in notes for b in (n.start_beats, n.start_beats + n.notated_beats)))


def notate_part(notes: Sequence[Note], measures: Sequence[MeasureSpan], grid: Grid = DEFAULT_GRID,
                triplets: set[int] | None = None) -> tuple[NotatedMeasure, ...]:
    """One player's notes as measures of voices (voice 1 filled with rests throughout); ``triplets``: the
    notes' triplet regions when the caller has them (:func:`notate` shares them with :func:`dynamics_of`)."""
    lay = _Layout(measures, grid)
    if triplets is None:
        triplets = _note_triplets(lay, notes)
    marks: dict[int, set[str]] = {}
    voices = _assign_voices(_quantise(notes, lay, triplets, marks), grid.max_voices) or [[]]
    per_measure: list[dict[int, list[Element]]] = [{} for _ in measures]
    for number, chords in enumerate(voices, start=1):
        if number == 1:
            cover = [(0, lay.end)]
        else:
            touched = sorted({i for s, e, _p in chords
                              for i in range(lay.measure_index(s), lay.measure_index(e - 1) + 1)})
            cover = _merge([(measures[i].start, measures[i].end) for i in touched])
        for ps, el in _write_voice(chords, cover, lay, hidden_rests=number > 1, marks=marks):
            per_measure[lay.measure_index(ps)].setdefault(number, []).append(el)
    return tuple(NotatedMeasure(span, tuple((v, tuple(_beam(els, span))) for v, els in sorted(d.items())))
                 for span, d in zip(measures, per_measure, strict=True))


def _merge(intervals: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Join touching or overlapping sorted intervals."""
    out: list[tuple[int, int]] = []
    for a, b in intervals:
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def dynamics_of(events: Sequence, measures: Sequence[MeasureSpan], grid: Grid = DEFAULT_GRID,
                triplets: set[int] | None = None) -> tuple[tuple[Placed, ...], tuple[Wedge, ...]]:
    """Dynamic marks and hairpins of one player's events: a mark at the first note and wherever the
    loudness (velocity x expression, :func:`~lsys_studio.music.dynamics.loudness`) moves to another
    mark; a run of at least :data:`MIN_RAMP_NOTES` onsets each louder (softer) than the one before,
    ending at another mark, is a crescendo (diminuendo) hairpin with the mark it reaches at its end.
    Accented notes do not count (an accent is not a change of dynamic). ``triplets``: the triplet regions
    of the events' notes when the caller has them."""
    notes = [e for e in events if isinstance(e, Note)]
    if not notes:
        return (), ()
    lay = _Layout(measures, grid)
    if triplets is None:
        triplets = _note_triplets(lay, notes)
    snap, _step = _quantiser(lay, triplets)
    expression: dict[int, list[tuple[float, int]]] = {}
    for e in events:
        if isinstance(e, ControlChange) and e.controller == _CC_EXPRESSION:
            expression.setdefault(e.channel, []).append((e.start_beats, e.value))
    onsets: dict[int, float] = {}
    for n in notes:
        if "accent" in n.articulation.split():
            continue
        changes = expression.get(n.channel, ())
        i = bisect.bisect_right(changes, (n.start_beats, 128)) - 1
        level = loudness(n.velocity, changes[i][1] if i >= 0 else 127)
        u = snap(n.start_beats)
        onsets[u] = max(onsets.get(u, 0.0), level)
    times = sorted(onsets)
    levels = [onsets[t] for t in times]
    marks = [mark_for(v) for v in levels]

    def at(u: int) -> tuple[int, Fraction]:
        i = lay.measure_index(u)
        return i, Fraction(u - lay.measures[i].start, lay.unit)

    placed: list[Placed] = []
    wedges: list[Wedge] = []
    current = None
    i, n = 0, len(times)
    while i < n:
        if marks[i] != current:
            current = marks[i]
            placed.append(Placed(*at(times[i]), Dynamic(times[i] / lay.unit, current)))
        j, direction = i, 0
        while j + 1 < n:
            d = (levels[j + 1] > levels[j]) - (levels[j + 1] < levels[j])
            if d == 0 or (direction and d != direction):
                break
            direction, j = d, j + 1
        if j - i + 1 >= MIN_RAMP_NOTES and marks[j] != marks[i]:
            wedges.append(Wedge("crescendo" if direction > 0 else "diminuendo", at(times[i]), at(times[j])))
            current = marks[j]
            placed.append(Placed(*at(times[j]), Dynamic(times[j] / lay.unit, current)))
            i = j + 1  # the next hairpin starts after this one's last note (hairpins never share a note)
        else:
            i += 1
    return tuple(placed), tuple(wedges)


def _place(events: Iterable, lay: _Layout, at_barline: bool) -> tuple[Placed, ...]:
    out = []
    for ev in events:
        u = round(ev.start_beats * lay.unit)
        if at_barline:
            i = bisect.bisect_left(lay.starts, u)
            if i < len(lay.measures):
                out.append(Placed(i, Fraction(0), ev))
        elif u < lay.end:
            i = lay.measure_index(u)
            out.append(Placed(i, Fraction(u - lay.measures[i].start, lay.unit), ev))
    return tuple(out)


def _last_per_place(placed: tuple[Placed, ...]) -> tuple[Placed, ...]:
    """One tempo mark per place (the last given there is the one in force, as in the tempo map), and
    the start of a gradual change beside it."""
    return tuple({(p.measure, p.offset, p.event.ramp): p for p in placed}.values())


#: GM programs (bytes) written on a grand staff when their range is wide: pianos, organs, the harp.
GRAND_STAFF_PROGRAMS = frozenset((*range(0, 8), *range(16, 24), 46))
#: GM programs written in the bass clef: the basses, cello, contrabass, trombone, tuba, bassoon.
BASS_CLEF_PROGRAMS = frozenset((*range(32, 40), 42, 43, 57, 58, 70))
_GUITARS, _VIOLA = frozenset(range(24, 32)), 41
GRAND_STAFF_SPLIT = 60  # middle C and above on the upper staff


def clef_for(info: PlayerInfo, lowest: int | None, highest: int | None) -> str:
    """The clef a musician gives this part: "percussion" on channel 10; "grand" for a keyboard (or harp)
    reaching below G3 and above E4 with more than two octaves between; the bass clef for the bass
    instruments (unless they play high); the alto clef for a viola in its middle range; the
    octave-lowered treble clef for guitars; else treble or bass by the middle of the range."""
    if info.is_drums:
        return "percussion"
    if lowest is None or highest is None:
        return "bass" if info.program in BASS_CLEF_PROGRAMS else "treble"
    middle = (lowest + highest) / 2
    if info.program in GRAND_STAFF_PROGRAMS and lowest < 55 and highest > 64 and highest - lowest > 24:
        return "grand"
    if info.program in BASS_CLEF_PROGRAMS:
        return "bass" if middle < 67 else "treble"
    if info.program == _VIOLA and 50 <= middle < 72:
        return "alto"
    if info.program in _GUITARS and middle < 72:
        return "treble8vb"
    return "bass" if middle < 57 else "treble"


def notate(performance: Performance, grid: Grid = DEFAULT_GRID) -> NotatedScore:
    """Run every pass over a performance: one notated part per player, conductor items placed."""
    written_end = max((n.start_beats + n.notated_beats for n in performance.notes()), default=0.0)
    measures = layout_measures(performance.of_type(TimeSignature), max(performance.end_beats, written_end), grid)
    lay = _Layout(measures, grid)
    global_keys = [e for e in performance.of_type(KeySignature) if not e.player]
    parts = []
    by_player = performance.by_player()
    for name in performance.player_names() or ("",):
        events = by_player.get(name, ())
        notes = [e for e in events if isinstance(e, Note)]
        own_keys = [e for e in events if isinstance(e, KeySignature)]
        keys = _place(sorted(global_keys + own_keys, key=lambda k: k.start_beats), lay, at_barline=True)
        keys = tuple({p.measure: p for p in keys}.values())  # the last change at a barline wins
        pitches = [n.pitch for n in notes]
        info = performance.player_info(name)
        low, high = min(pitches, default=None), max(pitches, default=None)
        triplets = _note_triplets(lay, notes)  # one choice for the dynamics and the notes (the same notes)
        dynamics, wedges = dynamics_of(events, measures, grid, triplets)
        clef = clef_for(info, low, high)
        if clef == "grand":
            upper = [n for n in notes if n.pitch >= GRAND_STAFF_SPLIT]
            lower = [n for n in notes if n.pitch < GRAND_STAFF_SPLIT]
            parts.append(NotatedPart(info, notate_part(upper, measures, grid), keys, GRAND_STAFF_SPLIT, high,
                                     dynamics, wedges, "treble", 1))
            parts.append(NotatedPart(info, notate_part(lower, measures, grid), keys, low,
                                     GRAND_STAFF_SPLIT - 1, (), (), "bass", 2))
            continue
        parts.append(NotatedPart(info, notate_part(notes, measures, grid, triplets), keys, low, high, dynamics,
                                 wedges, clef))
    return NotatedScore(performance.title, performance.composer, grid, measures, tuple(parts),
                        _last_per_place(_place([t for t in performance.of_type(Tempo) if t.ramp != "ramp"], lay,
                                               at_barline=False)),
                        _place(performance.of_type(Marker), lay, at_barline=False))
