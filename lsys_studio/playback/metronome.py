"""The metronome and count-in: a MIDI click on every beat, on the General MIDI percussion channel.

The clicks are wire messages, never events of the piece: they go to the same output as the music (the
built-in synthesiser plays channel 10 as its drum kit, a MIDI port passes them on), and no export,
recording or piano roll sees them. The first beat of each bar (from the piece's :class:`Meter`) is
accented: a higher wood block, louder.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from fractions import Fraction

import mido

from lsys_studio.music.meter import Meter

__all__ = ["ACCENT_PITCH", "BEAT_PITCH", "CLICK_CHANNEL", "MAX_COUNT_IN_BARS", "Click", "Metronome"]

CLICK_CHANNEL = 10  # 1-16: General MIDI percussion
ACCENT_PITCH = 76  # GM Hi Wood Block: the first beat of a bar
BEAT_PITCH = 77  # GM Low Wood Block: the other beats
CLICK_S = 0.05  # how long a click's key is held
MAX_COUNT_IN_BARS = 8


class Click:
    """One click: ``seconds`` (performance time, or seconds into the count-in), accented or not."""

    __slots__ = ("accent", "beat", "seconds")

    def __init__(self, seconds: float, beat: Fraction, accent: bool) -> None:
        self.seconds, self.beat, self.accent = seconds, beat, accent

    def messages(self, channel: int = CLICK_CHANNEL) -> tuple[mido.Message, mido.Message]:
        """Its note-on and note-off (the off :data:`CLICK_S` later)."""
        pitch, velocity = (ACCENT_PITCH, 120) if self.accent else (BEAT_PITCH, 90)
        return (mido.Message("note_on", channel=channel - 1, note=pitch, velocity=velocity),
                mido.Message("note_off", channel=channel - 1, note=pitch, velocity=0))


class Metronome:
    """Clicks on the beats of a piece: ``on`` while the transport plays; ``count_in_bars`` before Play."""

    def __init__(self, meter: Meter | None = None, *, on: bool = False, count_in_bars: int = 0,
                 channel: int = CLICK_CHANNEL) -> None:
        self.meter = meter or Meter()
        self.on = on
        self.count_in_bars = max(0, min(int(count_in_bars), MAX_COUNT_IN_BARS))
        self.channel = channel

    def accent(self, beat: Fraction) -> bool:
        """Whether ``beat`` (a whole beat) begins a bar."""
        _bar, offset, _sig = self.meter.locate(beat)
        return offset == 0

    def clicks(self, beats_from: Fraction, beats_to: Fraction, seconds_at: Callable[[Fraction], Fraction]) -> list[Click]:
        """The clicks on the whole beats in ``[beats_from, beats_to)``, at their performance seconds."""
        first = Fraction(math.ceil(beats_from))
        out = []
        beat = first
        while beat < beats_to:
            out.append(Click(float(seconds_at(beat)), beat, self.accent(beat)))
            beat += 1
        return out

    def count_in(self, at_beats: Fraction, beat_s: Fraction) -> list[Click]:
        """The count-in before ``at_beats``: ``count_in_bars`` bars of the metre there, one click per beat
        ``beat_s`` apart; seconds from the count-in's start (the music begins after the last)."""
        if self.count_in_bars <= 0:
            return []
        bar = self.meter.signature_at(at_beats).bar_length
        beats = max(1, math.ceil(bar)) * self.count_in_bars
        per_bar = max(1, math.ceil(bar))
        return [Click(float(k * beat_s), Fraction(k), k % per_bar == 0) for k in range(beats)]
