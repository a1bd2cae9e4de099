"""Ableton Link as a sync source (:class:`LinkChase`) and master (:class:`LinkMaster`), beside MTC and MIDI clock.

Both take the binding's ``Link`` object (LinkPython-extern's ``link.Link``, opened by
:func:`lsys_studio.devices.link_session.open_link`) from whoever builds the Conductor; nothing here imports it.
Link's clock is its own (CLOCK_MONOTONIC_RAW on Linux, in microseconds): :func:`link_offset_ns` measures how far
the monotonic clock the scheduler uses is from it at each look, so times are exact to a microsecond.

Piece beats are Link beats counted from an origin: the session's bar line (a multiple of ``quantum``) where it
started playing, or, when that has passed by the time it is seen (or is nearer than ``PREROLL_S``), the next bar
line (Link's quantized launch): the piece's bars fall on the session's bars and its first beat is never cut.
Until the origin the chaser reports negative piece seconds (a count-in), so the first notes are scheduled in time. The chaser gives the MTC-slaved ticker (state, piece seconds, speed) through the piece's tempo map,
as :class:`~lsys_studio.midi.sync.ClockChase` does for MIDI clock: the session's tempo becomes the speed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from fractions import Fraction

from lsys_studio.midi.mtc import ChaseState
from lsys_studio.timing.tempo import Number, TempoMap, as_fraction

__all__ = ["QUANTUM", "LinkChase", "LinkMaster", "link_offset_ns"]

QUANTUM = 4.0  # beats per bar shared with the session: phase is kept within it
PREROLL_S = 0.25  # a bar line closer than this when the session is first seen playing is too near: the next one


def link_offset_ns(link, tries: int = 3) -> int:
    """monotonic ns minus Link's clock in ns, now: the mean of a monotonic reading on either side of Link's, from
    the narrowest of ``tries`` such pairs (a thread preempted between two readings would blur one)."""
    clock = link.clock()
    best: tuple[int, int] | None = None
    for _ in range(tries):
        before = time.monotonic_ns()
        micros = clock.micros()
        after = time.monotonic_ns()
        if best is None or after - before < best[0]:
            best = (after - before, (before + after) // 2 - micros * 1000)
    assert best is not None
    return best[1]


class LinkChase:
    """A Link session seen as a chaser: ``position(t_ns)`` -> (state, piece seconds, speed) (module docstring).

    ``start_stop``: follow the session's start/stop (stopped while it is); without it, play whenever enabled.
    ``epoch`` changes when playback (re)starts, so the ticker relocates there.
    """

    def __init__(self, link, tempo: TempoMap | Callable[[], TempoMap], *, quantum: float = QUANTUM,
                 start_stop: bool = True) -> None:
        self.link = link
        self.quantum = quantum
        self.start_stop = start_stop
        self._tempo = tempo if callable(tempo) else (lambda: tempo)
        self.epoch = 0
        self._origin: float | None = None  # the Link beat that is piece beat 0 while playing

    def beats(self, t_ns: int | None = None) -> tuple[bool, float, float]:
        """(playing, piece beats, session bpm) at monotonic ``t_ns`` (default now)."""
        t_ns = time.monotonic_ns() if t_ns is None else t_ns
        micros = (t_ns - link_offset_ns(self.link)) / 1000
        state = self.link.captureAppSessionState()
        bpm = state.tempo()
        playing = state.isPlaying() if self.start_stop else True
        if not playing:
            if self._origin is not None:
                self._origin = None
                self.epoch += 1
            return False, 0.0, bpm
        now_beat = state.beatAtTime(int(micros), self.quantum) + (micros - int(micros)) * bpm / 60e6
        if self._origin is None:  # the session's bar where it started, unless that has passed: the next one
            began = state.beatAtTime(state.timeForIsPlaying(), self.quantum) if self.start_stop else now_beat
            origin = self.quantum * math.ceil(began / self.quantum - 1e-3)
            if origin < now_beat + PREROLL_S * bpm / 60:
                origin = self.quantum * math.ceil((now_beat + PREROLL_S * bpm / 60) / self.quantum)
            self._origin = origin
            self.epoch += 1
        return True, now_beat - self._origin, bpm

    def position(self, t_ns: int | None = None) -> tuple[ChaseState, float, float]:
        playing, beats, bpm = self.beats(t_ns)
        if not playing:
            return ChaseState.STOPPED, 0.0, 0.0
        tempo = self._tempo()
        if beats < 0:  # the count-in before the piece's first beat, at its first tempo
            first = float(tempo.bpm_at(Fraction(0)))
            return ChaseState.LOCKED, beats * 60 / first, bpm / first
        b = as_fraction(beats)
        return ChaseState.LOCKED, float(tempo.seconds_at(b)), bpm / float(tempo.bpm_at(b))

    def feed(self, data: bytes, t_ns: int | None = None) -> None:  # a chaser's face: Link needs no MIDI
        pass


class LinkMaster:
    """LSys Studio leads the session: its tempo, and (with start/stop sync) its start and stop.

    ``start`` asks the session to put piece beat ``beats`` at ``at_ns`` on the bar grid (others are in a session
    already: Link moves it to the next matching phase, never jumping their beats) and says it plays; ``post`` tells
    the session each tempo change of the piece at the time it sounds; ``stop`` says it stopped.
    """

    def __init__(self, link, *, quantum: float = QUANTUM) -> None:
        self.link = link
        self.quantum = quantum
        self._bpm: float | None = None
        self.rolling = False

    def _commit(self, change: Callable[[object, int], None], at_ns: int) -> None:
        state = self.link.captureAppSessionState()
        change(state, max(0, (at_ns - link_offset_ns(self.link)) // 1000))
        self.link.commitAppSessionState(state)

    def start(self, beats: Number, bpm: Number, at_ns: int) -> None:
        self._bpm = float(bpm)
        self.rolling = True
        beat = float(as_fraction(beats))
        self._commit(lambda s, us: (s.setTempo(self._bpm, us),
                                    s.setIsPlayingAndRequestBeatAtTime(True, us, beat, self.quantum)), at_ns)

    def post(self, bpm: Number, at_ns: int) -> None:
        if self.rolling and float(bpm) != self._bpm:
            self._bpm = float(bpm)
            self._commit(lambda s, us: s.setTempo(self._bpm, us), at_ns)

    def stop(self, now_ns: int | None = None) -> None:
        if self.rolling:
            self.rolling = False
            self._commit(lambda s, us: s.setIsPlaying(False, us), now_ns or time.monotonic_ns())

