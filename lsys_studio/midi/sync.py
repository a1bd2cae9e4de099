"""Synchronisation outputs and inputs of the Conductor: MTC and MIDI clock, sent (master) and followed.

* :class:`MtcMaster` sends MIDI Time Code so a DAW can follow LSys Studio: a full frame on locate, start
  and stop, and quarter-frames at the chosen rate while the transport rolls.
* :class:`ClockMaster` sends MIDI clock (24 per quarter note): Start, or Song Position and Continue, then
  pulses; Stop when the transport stops; Song Position on a locate.
* :class:`ClockChase` makes a :class:`~lsys_studio.midi.clock.ClockFollower` look like an MTC chaser
  (state, seconds, speed), so the MTC-slaved ticker follows an incoming MIDI clock too.
* :class:`SyncLinks` holds the Conductor's masters and its chase input together.

The masters only *schedule* (on their own scheduler, for their own port): the Conductor calls
``start``/``post``/``stop``/``locate`` from its post-processing stage with each interval's deadlines.
MTC is :class:`~lsys_studio.midi.mtc.MtcGenerator`'s stream anchored at the start (absolute deadlines,
no drift: it needs the internal clock's real time); clock pulses are placed interval by interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from fractions import Fraction

from lsys_studio.errors import MidiPortError
from lsys_studio.midi.clock import PPQ, START_LEAD_NS, ClockFollower, ClockGenerator
from lsys_studio.midi.link import LinkChase, LinkMaster
from lsys_studio.midi.messages import CLOCK, CONTINUE, START
from lsys_studio.midi.mtc import ChaseState, MtcChaser, MtcGenerator
from lsys_studio.timing.smpte import FrameRate, Timecode
from lsys_studio.timing.tempo import Number, TempoMap, as_fraction

__all__ = ["ClockChase", "ClockMaster", "MtcMaster", "SyncLinks", "SyncMaster"]

FULL_FRAME_LEAD_NS = 2_000_000  # a full frame goes out this long before the first quarter-frame


class SyncMaster:
    """A stream anchored at a start: ``post(until_ns)`` schedules every message due before ``until_ns``."""

    def __init__(self, scheduler) -> None:
        self.scheduler = scheduler
        self._stream: Iterator[tuple[int, bytes]] | None = None
        self._next: tuple[int, bytes] | None = None

    @property
    def rolling(self) -> bool:
        return self._stream is not None

    def _roll(self, stream: Iterator[tuple[int, bytes]]) -> None:
        self._stream, self._next = stream, next(stream, None)

    def _halt(self) -> None:
        self._stream = self._next = None

    def post(self, until_ns: int) -> None:
        """Schedule the stream's messages with deadlines before ``until_ns``."""
        batch = []
        while self._next is not None and self._next[0] < until_ns:
            batch.append(self._next)
            self._next = next(self._stream, None)  # type: ignore[arg-type]
        if batch:
            self.scheduler.schedule_many(batch)


class MtcMaster(SyncMaster):
    """MTC out at ``rate``; performance second 0 is timecode ``start_s`` (seconds since 00:00:00:00)."""

    def __init__(self, scheduler, rate: FrameRate = FrameRate.FPS_25, start_s: Number = 0) -> None:
        super().__init__(scheduler)
        self.generator = MtcGenerator(rate)
        self.start_s = as_fraction(start_s)

    @property
    def rate(self) -> FrameRate:
        return self.generator.rate

    def timecode(self, piece_s: Number) -> Timecode:
        """The timecode label at performance time ``piece_s``."""
        return Timecode.from_seconds(max(self.start_s + as_fraction(piece_s), Fraction(0)), self.rate)

    def locate(self, piece_s: Number, now_ns: int = 0) -> None:
        """A full frame at once (transport stopped at ``piece_s``)."""
        self._halt()
        self.scheduler.schedule(now_ns, self.generator.full_frame(self.timecode(piece_s)))

    def start(self, piece_s: Number, at_ns: int) -> None:
        """Start rolling: ``piece_s`` sounds at ``at_ns``; a full frame first, then quarter-frames."""
        tc_s = max(self.start_s + as_fraction(piece_s), Fraction(0))
        self.scheduler.schedule(at_ns - FULL_FRAME_LEAD_NS, self.generator.full_frame(self.timecode(piece_s)))
        self._roll(self.generator.quarter_frames(tc_s, at_ns))

    def stop(self, piece_s: Number, now_ns: int = 0) -> None:
        """Stop rolling; a full frame tells the follower where the transport stopped."""
        self.locate(piece_s, now_ns)


class ClockMaster:
    """MIDI clock out: Start (or Song Position + Continue) when the transport starts, then 24 pulses per
    quarter note placed by the Conductor's own beats-to-deadline mapping of each interval (so any tempo
    map, and any speed of a followed source, is exact), Stop when it stops, Song Position on a locate."""

    def __init__(self, scheduler) -> None:
        self.scheduler = scheduler
        self._next: int | None = None  # index of the next pulse (beats * 24)

    @property
    def rolling(self) -> bool:
        return self._next is not None

    def start(self, beats: Number, at_ns: int) -> None:
        """Start rolling from ``beats`` (sounding at ``at_ns``): the first pulse is on the next sixteenth."""
        first = Fraction(math.ceil(max(as_fraction(beats), Fraction(0)) * 4), 4)
        messages = [bytes((START,))] if first == 0 else [ClockGenerator.song_position(first), bytes((CONTINUE,))]
        self.scheduler.schedule_many([(at_ns - START_LEAD_NS, m) for m in messages])
        self._next = int(first * PPQ)

    def post(self, end_beats: Fraction, deadline: Callable[[Fraction], int | None]) -> None:
        """Schedule the pulses before ``end_beats``; ``deadline(beats)`` says when each beat sounds."""
        if self._next is None:
            return
        k, batch = self._next, []
        while Fraction(k, PPQ) < end_beats:
            t = deadline(Fraction(k, PPQ))
            if t is None:
                break
            batch.append((t, bytes((CLOCK,))))
            k += 1
        self._next = k
        if batch:
            self.scheduler.schedule_many(batch)

    def stop(self, now_ns: int = 0) -> None:
        self._next = None
        self.scheduler.schedule(now_ns, ClockGenerator.stop())

    def locate(self, beats: Number, now_ns: int = 0) -> None:
        """Song Position of the sixteenth at or before ``beats`` (sent while stopped)."""
        self._next = None
        sixteenth = Fraction(math.floor(max(as_fraction(beats), Fraction(0)) * 4), 4)
        self.scheduler.schedule(now_ns, ClockGenerator.song_position(min(sixteenth, Fraction(16383, 4))))


class ClockChase:
    """An incoming MIDI clock seen as a chaser: ``position()`` gives (state, seconds, speed) through the
    piece's tempo map (the piece's own tempo until the second pulse tells the clock's)."""

    def __init__(self, follower: ClockFollower, tempo: TempoMap | Callable[[], TempoMap]) -> None:
        self.follower = follower
        self._tempo = tempo if callable(tempo) else (lambda: tempo)

    @property
    def epoch(self) -> int:
        """Changes on Start, Continue, Song Position and when the first pulse after them starts playback."""
        return 2 * self.follower.epoch + self.follower.playing

    def feed(self, data: bytes, t_ns: int | None = None) -> None:
        self.follower.feed(data, t_ns)

    def position(self, t_ns: int | None = None) -> tuple[ChaseState, float, float]:
        tempo = self._tempo()
        state, beats, bpm = self.follower.position(t_ns)
        seconds = float(tempo.seconds_at(as_fraction(beats)))
        if state != "playing":
            return ChaseState.STOPPED, seconds, 0.0
        here = float(tempo.bpm_at(as_fraction(beats)))
        return ChaseState.LOCKED, seconds, (bpm or here) / here


class SyncLinks:
    """The Conductor's sync connections: the masters it drives and the input it chases.

    ``mtc``/``clock`` are :class:`MtcMaster`/:class:`ClockMaster` (or None). :meth:`open_input` opens a
    port (or a virtual one named ``LSys Studio sync in``) feeding an :class:`~lsys_studio.midi.mtc.MtcChaser`
    or a :class:`ClockChase`; ``on_epoch`` is called (on the reader thread) when the chaser locks or jumps.
    """

    VIRTUAL_INPUT = "LSys Studio sync in"

    def __init__(self, mtc: MtcMaster | None = None, clock: ClockMaster | None = None, midi_input=None,
                 link=None) -> None:
        self.mtc, self.clock = mtc, clock
        self.midi_input = midi_input  # opens a port: MidiInput(port | virtual=True, client_name=, callback=)
        self.link = link  # the Link binding's session object (devices.link_session.open_link), or None
        self.link_master = None if link is None else LinkMaster(link)  # leads the session on the internal clock
        self.chaser = None
        self.input = None

    @property
    def masters(self) -> list[MtcMaster | ClockMaster]:
        return [m for m in (self.mtc, self.clock) if m is not None]

    def flush(self) -> None:
        """Drop every queued sync message not yet due (before a stop, locate or restart); what is due goes."""
        for master in self.masters:
            master.scheduler.flush(due_first=True)

    def post(self, until_ns: int, end_beats: Fraction, deadline: Callable[[Fraction], int | None]) -> None:
        """One interval: MTC due before ``until_ns``, clock pulses before ``end_beats`` (``deadline(beats)``)."""
        if self.mtc is not None:
            self.mtc.post(until_ns)
        if self.clock is not None:
            self.clock.post(end_beats, deadline)

    def start(self, piece_s: Number, beats: Number, at_ns: int, bpm: Number | None = None) -> None:
        if self.link_master is not None and bpm is not None:
            self.link_master.start(beats, bpm, at_ns)
        if self.mtc is not None:
            self.mtc.start(piece_s, at_ns)
        if self.clock is not None:
            self.clock.start(beats, at_ns)

    def stop(self, piece_s: Number, now_ns: int = 0) -> None:
        if self.link_master is not None:
            self.link_master.stop(now_ns or None)
        if self.mtc is not None:
            self.mtc.stop(piece_s, now_ns)
        if self.clock is not None:
            self.clock.stop(now_ns)

    def locate(self, piece_s: Number, beats: Number, now_ns: int = 0) -> None:
        if self.mtc is not None:
            self.mtc.locate(piece_s, now_ns)
        if self.clock is not None:
            self.clock.locate(beats, now_ns)

    def open_input(self, source: str, port: str | None, tempo: Callable[[], TempoMap],
                   on_epoch: Callable[[], None]) -> None:
        """Chase ``source`` ("mtc" or "clock") from ``port``, or the Link session ("link"); raises MidiPortError
        if it cannot be opened (or when these links were made without a way to open MIDI inputs, or Link)."""
        if source == "link":
            if self.link is None:
                raise MidiPortError("no Link session to follow: this Conductor was made without link= "
                                    "(pass lsys_studio.devices.link_session.open_link())")
            self.close_input()
            self.chaser = LinkChase(self.link, tempo)
            return
        if self.midi_input is None:
            raise MidiPortError("no MIDI input to chase from: this Conductor was made without midi_input "
                                "(pass lsys_studio.devices.midi_ports.MidiInput)")
        self.close_input()
        chaser = MtcChaser() if source == "mtc" else ClockChase(ClockFollower(), tempo)

        def feed(data: bytes, t_ns: int) -> None:
            epoch = chaser.epoch
            chaser.feed(data, t_ns)
            if chaser.epoch != epoch:
                on_epoch()

        self.chaser = chaser
        if port:
            self.input = self.midi_input(port, callback=feed)
        else:
            self.input = self.midi_input(virtual=True, client_name=self.VIRTUAL_INPUT, callback=feed)

    def close_input(self) -> None:
        if self.input is not None:
            self.input.close()
            self.input = None
        self.chaser = None

    def close(self, piece_s: Number) -> None:
        """Stop what rolls, close the input and the masters' schedulers."""
        for master in self.masters:
            if master.rolling:
                self.stop(piece_s)
                break
        for master in self.masters:
            master.scheduler.close()
        self.close_input()
