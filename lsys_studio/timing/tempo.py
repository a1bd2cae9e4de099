"""Musical time: a tempo map from beats to seconds and back, and bars:beats:ticks display.

Beats are musical time (quarter note = 1) held as exact ``Fraction``; seconds come only from a
:class:`TempoMap` (exact ``Fraction`` too, or integer nanoseconds for the real-time scheduler), so
converting back and forth never accumulates rounding error.
"""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from numbers import Rational

from lsys_studio.errors import UsageError

__all__ = [
    "DEFAULT_BPM",
    "NS_PER_SECOND",
    "TICKS_PER_BEAT",
    "Meter",
    "TimingError",
    "TempoChange",
    "TempoMap",
    "TimeSignature",
    "as_fraction",
    "format_bbt",
    "ns_to_seconds",
    "parse_bbt",
    "ramp_seconds",
    "ramp_steps",
    "RAMP_STEP_BEATS",
    "seconds_to_ns",
]

DEFAULT_BPM = 120
NS_PER_SECOND = 1_000_000_000
TICKS_PER_BEAT = 480

Number = int | float | Fraction | Decimal | str


class TimingError(UsageError, ValueError):
    """A time value, tempo, signature or timecode that makes no sense (also a ``ValueError``)."""


def as_fraction(value: Number) -> Fraction:
    """Exact ``Fraction`` of a number; a float is read by its shortest decimal form (0.1 -> 1/10)."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, bool):
        raise TypeError("a boolean is not a time value")
    if isinstance(value, int | Rational):
        return Fraction(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            raise TimingError(f"not a finite time value: {value!r}")
        return Fraction(repr(value))
    return Fraction(value)


def seconds_to_ns(seconds: Number) -> int:
    """Integer nanoseconds nearest to ``seconds`` (halves round to even)."""
    return round(as_fraction(seconds) * NS_PER_SECOND)


def ns_to_seconds(ns: int) -> Fraction:
    """Exact seconds of an integer nanosecond count."""
    return Fraction(ns, NS_PER_SECOND)


@dataclass(frozen=True, slots=True)
class TempoChange:
    """From ``start_beats`` on, the tempo is ``bpm`` quarter notes per minute (a step change)."""

    start_beats: Fraction
    bpm: Fraction


class TempoMap:
    """Piecewise-constant tempo: exact beats <-> seconds conversion in both directions.

    ``changes`` holds ``(beat, bpm)`` pairs or objects with ``start_beats`` and ``bpm`` attributes (the
    ``Tempo`` event). Before the first change (and when there is none) the tempo is ``default_bpm``;
    a later change at the same beat replaces an earlier one. Negative times extrapolate the first tempo.
    """

    __slots__ = ("_beats", "_bpms", "_changes", "_seconds")

    def __init__(self, changes: Iterable[object] = (), default_bpm: Number = DEFAULT_BPM) -> None:
        by_beat: dict[Fraction, Fraction] = {Fraction(0): _positive_bpm(default_bpm)}
        for change in changes:
            if isinstance(change, tuple):
                beat, bpm = change
            else:
                beat, bpm = change.start_beats, change.bpm  # type: ignore[attr-defined]
            beat = as_fraction(beat)
            if beat < 0:
                raise TimingError(f"tempo change at negative beat {beat}")
            by_beat[beat] = _positive_bpm(bpm)
        beats = sorted(by_beat)
        self._changes = tuple(TempoChange(b, by_beat[b]) for b in beats)
        self._beats = beats
        self._bpms = [by_beat[b] for b in beats]
        seconds = [Fraction(0)]
        for i in range(1, len(beats)):
            seconds.append(seconds[-1] + (beats[i] - beats[i - 1]) * 60 / self._bpms[i - 1])
        self._seconds = seconds

    @property
    def changes(self) -> tuple[TempoChange, ...]:
        """The effective changes, sorted, the first always at beat 0."""
        return self._changes

    def bpm_at(self, beats: Number) -> Fraction:
        """Tempo in force at ``beats``."""
        return self._bpms[self._segment(self._beats, as_fraction(beats))]

    def seconds_at(self, beats: Number) -> Fraction:
        """Exact seconds from beat 0 to ``beats``."""
        b = as_fraction(beats)
        i = self._segment(self._beats, b)
        return self._seconds[i] + (b - self._beats[i]) * 60 / self._bpms[i]

    def ns_at(self, beats: Number) -> int:
        """Integer nanoseconds from beat 0 to ``beats``."""
        return seconds_to_ns(self.seconds_at(beats))

    def beats_at(self, seconds: Number) -> Fraction:
        """Exact beats reached after ``seconds`` (inverse of :meth:`seconds_at`)."""
        s = as_fraction(seconds)
        i = self._segment(self._seconds, s)
        return self._beats[i] + (s - self._seconds[i]) * self._bpms[i] / 60

    def beats_at_ns(self, ns: int) -> Fraction:
        """Exact beats reached after ``ns`` nanoseconds."""
        return self.beats_at(ns_to_seconds(ns))

    @staticmethod
    def _segment(starts: list[Fraction], value: Fraction) -> int:
        return max(bisect.bisect_right(starts, value) - 1, 0)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TempoMap) and self._changes == other._changes

    def __hash__(self) -> int:
        return hash(self._changes)

    def __repr__(self) -> str:
        pairs = ", ".join(f"({c.start_beats}, {c.bpm})" for c in self._changes)
        return f"TempoMap([{pairs}])"


#: A gradual tempo change is written as steps this long (a sixty-fourth of a whole note): inside a step
#: the time differs from the smooth curve by well under a millisecond, at every step's end not at all.
RAMP_STEP_BEATS = Fraction(1, 16)
_MAX_RAMP_STEPS = 4096


def ramp_seconds(length_beats: float, from_bpm: float, to_bpm: float, upto_beats: float | None = None) -> float:
    """Seconds taken by the first ``upto_beats`` (default all) of a ramp whose tempo moves linearly in
    beats from ``from_bpm`` to ``to_bpm`` over ``length_beats``: the exact integral of 60 / bpm(b) db."""
    x = length_beats if upto_beats is None else upto_beats
    if from_bpm == to_bpm or length_beats <= 0:
        return 60.0 * x / from_bpm
    slope = (to_bpm - from_bpm) / length_beats
    return 60.0 / slope * math.log((from_bpm + slope * x) / from_bpm)


def ramp_steps(start_beats: float, length_beats: float, from_bpm: float, to_bpm: float
               ) -> list[tuple[float, float]]:
    """(beat, bpm) steps that play a linear-in-beats ramp: each step's tempo is the logarithmic mean of
    the curve over it, so each step lasts exactly as long as the curve does (the exact integral) and a
    tempo map of the steps agrees with the curve at every step boundary. The tempo ``to_bpm`` itself,
    at the end, is the caller's to add."""
    if length_beats <= 0:
        return []
    count = max(1, min(_MAX_RAMP_STEPS, math.ceil(length_beats / RAMP_STEP_BEATS - 1e-9)))
    h = length_beats / count
    slope = (to_bpm - from_bpm) / length_beats
    out = []
    for i in range(count):
        a, b = from_bpm + slope * i * h, from_bpm + slope * (i + 1) * h
        bpm = a if abs(b - a) < 1e-12 * a else (b - a) / math.log(b / a)
        out.append((start_beats + i * h, bpm))
    return out


def _positive_bpm(bpm: Number) -> Fraction:
    value = as_fraction(bpm)
    if value <= 0:
        raise TimingError(f"tempo must be positive, got {bpm!r} bpm")
    return value


@dataclass(frozen=True, slots=True)
class TimeSignature:
    """``numerator``/``denominator`` metre; a bars:beats:ticks *beat* is one ``1/denominator`` note."""

    numerator: int = 4
    denominator: int = 4

    def __post_init__(self) -> None:
        if self.numerator < 1 or self.denominator < 1 or self.denominator & (self.denominator - 1):
            raise TimingError(f"bad time signature {self.numerator}/{self.denominator}")

    @property
    def beat_length(self) -> Fraction:
        """Length of one signature beat in quarter notes (1/2 in 6/8)."""
        return Fraction(4, self.denominator)

    @property
    def bar_length(self) -> Fraction:
        """Length of one bar in quarter notes (3 in 6/8)."""
        return self.numerator * self.beat_length

    def __str__(self) -> str:
        return f"{self.numerator}/{self.denominator}"


class Meter:
    """Time signatures over time: ``(start_beats, TimeSignature)`` changes, each on a bar line."""

    __slots__ = ("_bars", "_starts", "_sigs")

    def __init__(self, changes: Iterable[tuple[Number, TimeSignature]] | TimeSignature = ()) -> None:
        if isinstance(changes, TimeSignature):
            changes = [(0, changes)]
        by_beat = {Fraction(0): TimeSignature()}
        for beat, sig in changes:
            by_beat[as_fraction(beat)] = sig
        starts = sorted(by_beat)
        if starts[0] < 0:
            raise TimingError("time signature change at a negative beat")
        bars = [0]
        for i in range(1, len(starts)):
            count = (starts[i] - starts[i - 1]) / by_beat[starts[i - 1]].bar_length
            if count.denominator != 1:
                raise TimingError(f"time signature change at beat {starts[i]} is not on a bar line")
            bars.append(bars[-1] + int(count))
        self._starts = starts
        self._sigs = [by_beat[b] for b in starts]
        self._bars = bars  # 0-based bar index at each change

    def signature_at(self, beats: Number) -> TimeSignature:
        """Time signature in force at ``beats``."""
        return self._sigs[TempoMap._segment(self._starts, as_fraction(beats))]

    def locate(self, beats: Number) -> tuple[int, Fraction, TimeSignature]:
        """0-based bar index, offset into that bar (quarter notes) and signature at ``beats`` >= 0."""
        b = as_fraction(beats)
        if b < 0:
            raise TimingError(f"bars:beats:ticks has no negative positions ({b} beats)")
        i = TempoMap._segment(self._starts, b)
        sig = self._sigs[i]
        whole, offset = divmod(b - self._starts[i], sig.bar_length)
        return self._bars[i] + int(whole), offset, sig

    def bar_start(self, bar_index: int) -> tuple[Fraction, TimeSignature]:
        """Beat at which 0-based ``bar_index`` starts, and its signature."""
        if bar_index < 0:
            raise TimingError("bars are counted from 1")
        i = bisect.bisect_right(self._bars, bar_index) - 1
        sig = self._sigs[i]
        return self._starts[i] + (bar_index - self._bars[i]) * sig.bar_length, sig


def _as_meter(meter: Meter | TimeSignature | None) -> Meter:
    if meter is None:
        return Meter()
    return meter if isinstance(meter, Meter) else Meter(meter)


def format_bbt(beats: Number, meter: Meter | TimeSignature | None = None) -> str:
    """``bar:beat:tick`` (1-based bar and beat, 480 ticks per signature beat), rounded to the tick."""
    m = _as_meter(meter)
    bar, offset, sig = m.locate(beats)
    ticks = round(offset / sig.beat_length * TICKS_PER_BEAT)
    if ticks >= sig.numerator * TICKS_PER_BEAT:  # rounding reached the next bar line
        bar, ticks = bar + 1, 0
    beat, tick = divmod(ticks, TICKS_PER_BEAT)
    return f"{bar + 1}:{beat + 1}:{tick:03d}"


_BBT = re.compile(r"\s*(\d+)(?:[:.](\d+)(?:[:.](\d+))?)?\s*")


def parse_bbt(text: str, meter: Meter | TimeSignature | None = None) -> Fraction:
    """Beats of ``bar[:beat[:tick]]`` (``.`` also separates); inverse of :func:`format_bbt`."""
    match = _BBT.fullmatch(text)
    if not match:
        raise TimingError(f"not a bars:beats:ticks position: {text!r} (expected e.g. 3:2:240)")
    bar_s, beat_s, tick_s = match.groups()
    bar_n, beat_n, tick_n = int(bar_s), int(beat_s or 1), int(tick_s or 0)
    if bar_n < 1 or beat_n < 1:
        raise TimingError(f"bars and beats count from 1: {text!r}")
    start, sig = _as_meter(meter).bar_start(bar_n - 1)
    if beat_n > sig.numerator or tick_n >= TICKS_PER_BEAT:
        raise TimingError(f"{text!r} is outside a {sig} bar of {TICKS_PER_BEAT} ticks per beat")
    return start + (beat_n - 1 + Fraction(tick_n, TICKS_PER_BEAT)) * sig.beat_length
