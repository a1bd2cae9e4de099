"""MIDI beat clock: 24 pulses per quarter note with start/stop/continue and song position, sent and followed.

Semantics of the MIDI 1.0 spec: after Start the first pulse is beat 0; after Song Position + Continue the
first pulse is that position (a whole number of sixteenths); Stop holds the position, so a later Continue
resumes with the next pulse.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from fractions import Fraction
from typing import NamedTuple

from lsys_studio.midi.messages import (
    CLOCK,
    CONTINUE,
    SONG_POSITION,
    START,
    STOP,
    decode_song_position,
    encode_song_position,
    split_messages,
)
from lsys_studio.timing.tempo import NS_PER_SECOND, Number, TempoMap, TimingError, as_fraction, seconds_to_ns
from lsys_studio.timing.tickers import DelayLockedLoop

__all__ = [
    "PPQ",
    "ClockFollower",
    "ClockGenerator",
    "FollowPosition",
]

PPQ = 24  # MIDI clock pulses per quarter note
PULSES_PER_SIXTEENTH = PPQ // 4
START_LEAD_NS = 1_000_000  # start/continue go out this long before the first pulse
MAX_PULSE_GAP_NS = 500_000_000  # a longer silence between pulses (slower than 5 bpm) is a pause


class ClockGenerator:
    """Timestamped MIDI clock for a tempo map (master mode)."""

    def __init__(self, tempo: TempoMap | None = None) -> None:
        self.tempo = tempo or TempoMap()

    def pulses(self, start_beats: Number, start_ns: int, end_beats: Number | None = None
               ) -> Iterator[tuple[int, bytes]]:
        """``(deadline_ns, F8)`` for every pulse at or after ``start_beats`` (sounding at ``start_ns``)."""
        b0 = as_fraction(start_beats)
        k = math.ceil(b0 * PPQ)
        end = None if end_beats is None else as_fraction(end_beats)
        while end is None or Fraction(k, PPQ) < end:
            yield start_ns + self._ns_between(b0, Fraction(k, PPQ)), bytes((CLOCK,))
            k += 1

    def _ns_between(self, a: Fraction, b: Fraction) -> int:
        return seconds_to_ns(self.tempo.seconds_at(b) - self.tempo.seconds_at(a))

    @staticmethod
    def song_position(beats: Number) -> bytes:
        """Song Position Pointer for ``beats`` (must be a whole number of sixteenths)."""
        sixteenths = as_fraction(beats) * 4
        if sixteenths.denominator != 1:
            raise TimingError(f"song position {beats} beats is not on a sixteenth note")
        return encode_song_position(int(sixteenths))

    def play(self, beats: Number, start_ns: int, end_beats: Number | None = None) -> Iterator[tuple[int, bytes]]:
        """The whole stream to play from ``beats`` (rounded up to a sixteenth, where the first pulse falls).

        From 0 that is Start then pulses; elsewhere Song Position, Continue, then pulses. ``start_ns`` is
        when ``beats`` sounds; start messages lead the first pulse by ``START_LEAD_NS``.
        """
        b = as_fraction(beats)
        first = Fraction(math.ceil(b * 4), 4)
        first_ns = start_ns + self._ns_between(b, first)
        if first == 0:
            yield first_ns - START_LEAD_NS, bytes((START,))
        else:
            yield first_ns - START_LEAD_NS, self.song_position(first)
            yield first_ns - START_LEAD_NS, bytes((CONTINUE,))
        yield from self.pulses(first, first_ns, end_beats)

    @staticmethod
    def stop() -> bytes:
        return bytes((STOP,))


class FollowPosition(NamedTuple):
    """Answer of :meth:`ClockFollower.position`: state, beats (quarter notes) and tempo (None until known)."""

    state: str  # "stopped" | "playing"
    beats: float
    bpm: float | None


class ClockFollower:
    """Follow an incoming MIDI clock: tempo from a DLL on pulse times, position from transport and pulses.

    Pulses that arrive while stopped (many masters never stop sending them) refine the tempo only.
    ``epoch`` increases at each Start, Continue and Song Position, so a follower knows when to relocate.
    """

    def __init__(self, bandwidth_hz: float = 1.0, now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.bandwidth_hz = bandwidth_hz
        self.now_ns = now_ns
        self.epoch = 0
        self.playing = False
        self._armed = False  # Start/Continue seen; the next pulse begins playback
        self._beats = Fraction(0)  # position of the last pulse played, or the pending position when stopped
        self._dll: DelayLockedLoop | None = None
        self._run = 0  # pulses since the clock (re)started
        self._last_ns = 0
        self._tempo_known = False
        self._lock = threading.Lock()  # fed from the MIDI reader thread, asked from the Conductor's

    def feed(self, data: bytes | bytearray | list[int], t_ns: int | None = None) -> None:
        """Take the bytes of one or more MIDI messages that arrived at ``t_ns``; others are ignored."""
        t = self.now_ns() if t_ns is None else int(t_ns)
        with self._lock:
            for message in split_messages(data):
                self._message(message, t)

    def _message(self, message: bytes, t: int) -> None:
        """One whole message from :func:`split_messages`."""
        status = message[0]
        if status == CLOCK:
            self._pulse(t)
        elif status == START:
            self._beats, self._armed, self.playing = Fraction(0), True, False
            self.epoch += 1
        elif status == CONTINUE:
            self._armed, self.playing = True, False
            self.epoch += 1
        elif status == STOP:
            if self.playing:
                self._beats += Fraction(1, PPQ)  # the pulse that did not come: Continue starts there
            self.playing = self._armed = False
        elif status == SONG_POSITION and not self.playing:
            sixteenths = decode_song_position(message)
            if sixteenths is not None:
                self._beats = Fraction(sixteenths, 4)
                self.epoch += 1

    def _pulse(self, t: int) -> None:
        dll = self._dll
        if dll is None or t - self._last_ns > MAX_PULSE_GAP_NS or t < self._last_ns:
            if dll is None:
                self._dll = DelayLockedLoop(t, NS_PER_SECOND / 48, self.bandwidth_hz)  # guess 120 bpm
            else:
                dll.reset(t, dll.e2)  # the clock paused: start timing afresh, keep the tempo
            self._run = 1
        elif self._run == 1:
            if t > dll.t0:  # two pulses stamped together (a burst read late) give no interval: wait for one
                dll.reset(t, t - dll.t0)  # the first interval is a far better guess than any default
                self._run, self._tempo_known = 2, True
        else:
            dll.update(t, max(1, round((t - dll.t0) / dll.e2)))
            self._run += 1
        self._last_ns = t
        if self._armed:
            self._armed, self.playing = False, True  # this pulse is the pending position
        elif self.playing:
            self._beats += Fraction(1, PPQ)

    @property
    def bpm(self) -> float | None:
        """Tempo of the incoming clock, once two pulses have come."""
        if self._dll is None or not self._tempo_known:
            return None
        return 60 * NS_PER_SECOND / (PPQ * self._dll.e2)

    def position(self, t_ns: int | None = None) -> FollowPosition:
        """State, beats and tempo at ``t_ns``: between pulses the position moves on at the tempo."""
        t = self.now_ns() if t_ns is None else int(t_ns)
        with self._lock:
            beats = float(self._beats)
            if self.playing and self._dll is not None and self._tempo_known:
                fraction = min(max((t - self._dll.t0) / self._dll.period, 0.0), 1.0)  # not past the next pulse
                beats += fraction / PPQ
            return FollowPosition("playing" if self.playing else "stopped", beats, self.bpm)
