"""Bars, beats and ticks: the time signatures of a piece over time (:class:`Meter`) and the
``bar:beat:tick`` display and entry of a position in beats.

The signatures are the piece's own :class:`~lsys_studio.music.events.TimeSignature` events (one class for
the metre a player writes and the bars a display counts); beats stay exact ``Fraction`` as in the tempo map.
"""

from __future__ import annotations

import bisect
import re
from collections.abc import Iterable
from fractions import Fraction

from lsys_studio.music.events import TimeSignature
from lsys_studio.timing.tempo import TICKS_PER_BEAT, Number, TimingError, as_fraction

__all__ = ["Meter", "format_bbt", "parse_bbt"]


class Meter:
    """Time signatures over time, each change on a bar line (4/4 before the first)."""

    __slots__ = ("_bars", "_starts", "_sigs")

    def __init__(self, signatures: Iterable[TimeSignature] | TimeSignature = ()) -> None:
        if isinstance(signatures, TimeSignature):
            signatures = [signatures]
        by_beat = {Fraction(0): TimeSignature(0.0)}
        for sig in signatures:
            by_beat[as_fraction(sig.start_beats)] = sig
        starts = sorted(by_beat)
        bars = [0]
        for i in range(1, len(starts)):
            count = (starts[i] - starts[i - 1]) / by_beat[starts[i - 1]].bar_length
            if count.denominator != 1:
                raise TimingError(f"time signature change at beat {starts[i]} is not on a bar line")
            bars.append(bars[-1] + int(count))
        self._starts = starts
        self._sigs = [by_beat[b] for b in starts]
        self._bars = bars  # 0-based bar index at each change

    def _segment(self, beats: Fraction) -> int:
        return max(bisect.bisect_right(self._starts, beats) - 1, 0)

    def signature_at(self, beats: Number) -> TimeSignature:
        """Time signature in force at ``beats``."""
        return self._sigs[self._segment(as_fraction(beats))]

    def locate(self, beats: Number) -> tuple[int, Fraction, TimeSignature]:
        """0-based bar index, offset into that bar (quarter notes) and signature at ``beats`` >= 0."""
        b = as_fraction(beats)
        if b < 0:
            raise TimingError(f"bars:beats:ticks has no negative positions ({b} beats)")
        i = self._segment(b)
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
        raise TimingError(f"{text!r} is outside a {sig.numerator}/{sig.denominator} bar of {TICKS_PER_BEAT} "
                          f"ticks per beat")
    return start + (beat_n - 1 + Fraction(tick_n, TICKS_PER_BEAT)) * sig.beat_length
