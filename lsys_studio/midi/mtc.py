"""MIDI Time Code: a generator (master mode) and a chaser that locks to a DAW's timecode (slave mode).

Position model shared by both: a quarter-frame is a point on a grid of quarter frames, ``x = 4*T + p``,
where ``T`` is the frame count its set carries and ``p`` its piece (0-7). So when piece 7 completes a
forward set, the time is ``T + 1.75`` frames, and one quarter-frame later ``T + 2`` frames (the "+2 frames"
of the MTC standard); in reverse, pieces arrive 7..0 and piece 0 completes the set at ``T``.

The chaser is a pure state machine: bytes and their arrival times go in (``feed``), a position comes out
(``position``); time is injected, so the tests drive it with synthetic clocks.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from enum import StrEnum
from fractions import Fraction
from typing import NamedTuple

from lsys_studio.midi.messages import (
    MTC_RATE_CODES,
    QUARTER_FRAME,
    SYSEX,
    assemble_quarter_frames,
    decode_full_frame,
    encode_full_frame,
    encode_quarter_frame,
    split_messages,
)
from lsys_studio.timing.smpte import FrameRate, Timecode
from lsys_studio.timing.tempo import NS_PER_SECOND, Number, TimingError, as_fraction
from lsys_studio.timing.tickers import DelayLockedLoop

__all__ = [
    "FREEWHEEL_AFTER_QUARTERS",
    "SET_SPAN_TOLERANCE",
    "ChasePosition",
    "ChaseState",
    "MtcChaser",
    "MtcGenerator",
]


FREEWHEEL_AFTER_QUARTERS = 4.5  # silence (in quarter-frames) after which a locked chaser is free-wheeling
SET_SPAN_TOLERANCE = 1.5  # a set's 8 pieces must span 7 quarter-frames to within this many


# --- generation -------------------------------------------------------------------------------------------


class MtcGenerator:
    """Timestamped MTC for a transport at ``rate``: quarter-frames while rolling, full frames on locate."""

    def __init__(self, rate: FrameRate = FrameRate.FPS_25) -> None:
        self.rate = rate
        self.quarter_ns = Fraction(NS_PER_SECOND) / (4 * rate.fps)  # exact, summed never

    def full_frame(self, tc: Timecode | Number) -> bytes:
        """Full-frame SysEx for a locate, start or stop at ``tc`` (a Timecode, or seconds)."""
        return encode_full_frame(self._timecode(tc))

    def quarter_frames(self, start: Timecode | Number, start_ns: int, count: int | None = None,
                       reverse: bool = False) -> Iterator[tuple[int, bytes]]:
        """``(deadline_ns, F1 xx)`` pairs from ``start``: 4 per frame, a full set of 8 every 2 frames.

        Forward, piece 0 of the first set is sent at ``start_ns`` carrying ``start``; a start between two
        frames begins at the next frame boundary. Reverse runs the same grid backwards from piece 7 of
        the set carrying ``start``. Deadlines are absolute (``start_ns + k * quarter``), so they never drift.
        """
        rate = self.rate
        seconds = start.to_seconds() if isinstance(start, Timecode) else as_fraction(start)
        frame = math.ceil(seconds * rate.fps)
        base_ns = start_ns + round((Fraction(frame) / rate.fps - seconds) * NS_PER_SECOND)
        direction = -1 if reverse else 1
        x0 = 4 * frame + (7 if reverse else 0)
        k = 0
        while count is None or k < count:
            x = x0 + direction * k
            piece = (x - 4 * frame) % 8
            set_frame = (x - piece) // 4
            if set_frame < 0:
                return
            tc = Timecode.from_frames(set_frame, rate)
            yield base_ns + round(k * self.quarter_ns), encode_quarter_frame(piece, tc)
            k += 1

    def _timecode(self, tc: Timecode | Number) -> Timecode:
        return tc if isinstance(tc, Timecode) else Timecode.from_seconds(tc, self.rate)


# --- chasing ---------------------------------------------------------------------------------------------


class ChaseState(StrEnum):
    """What the chaser knows: nothing running, locked to timecode, or coasting after it stopped."""

    STOPPED = "stopped"
    LOCKED = "locked"
    FREEWHEELING = "freewheeling"


class ChasePosition(NamedTuple):
    """Answer of :meth:`MtcChaser.position`: timecode seconds (real seconds since 00:00:00:00) and speed."""

    state: ChaseState
    seconds: float
    speed: float


class MtcChaser:
    """Decode MTC (quarter-frames in either direction, full frames) and track the sender's position.

    * locks once a complete set of eight consecutive quarter-frames has arrived;
    * tracks speed with a :class:`~lsys_studio.timing.tickers.DelayLockedLoop` on the quarter-frame arrival times;
    * free-wheels ``freewheel_frames`` frames when timecode stops, then reports stopped;
    * relocates on a full frame, or when a set disagrees with the tracked position by more than 2 frames;
    * ignores garbage, duplicated, reordered and dropped quarter-frames and never raises.

    ``rate`` overrides the rate bits (say 29.97 non-drop, which MTC sends as code 3, "30"). ``epoch``
    increases at each lock and relocation, so a follower knows when to re-develop from a new position.
    """

    def __init__(self, freewheel_frames: int = 8, bandwidth_hz: float = 1.0, rate: FrameRate | None = None,
                 now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.freewheel_frames = freewheel_frames
        self.bandwidth_hz = bandwidth_hz
        self.rate_override = rate
        self.now_ns = now_ns
        self._lock = threading.Lock()  # fed from the MIDI reader thread, asked from the Conductor's
        self.epoch = 0
        self.rate: FrameRate | None = None
        self.lock_time_ns: int | None = None  # arrival of the quarter-frame that completed the first lock
        self._state = ChaseState.STOPPED
        self._x = 0  # quarter-frame position of the last accepted quarter-frame (or where we stopped)
        self._stopped_x = Fraction(0)
        self._direction = 1
        self._phase = 0  # x - piece (mod 8) of the locked stream
        self._last_ns = 0
        self._dll: DelayLockedLoop | None = None
        # set assembly from the raw stream, by adjacency of pieces
        self._nibbles = [0] * 8
        self._times = [0] * 8  # arrival of each piece of the set being collected
        self._have = 0
        self._asm_piece: int | None = None
        self._asm_dir = 0

    # --- input -----------------------------------------------------------------------------------------
    def feed(self, data: bytes | bytearray | list[int], t_ns: int | None = None) -> None:
        """Take the bytes of one or more MIDI messages that arrived at ``t_ns``; anything not MTC is ignored."""
        t = self.now_ns() if t_ns is None else int(t_ns)
        with self._lock:
            self._advance(t)
            for message in split_messages(data):
                if message[0] == QUARTER_FRAME:
                    self._quarter_frame(message[1], t)
                elif message[0] == SYSEX:
                    self._full_frame(message, t)

    def position(self, t_ns: int | None = None) -> ChasePosition:
        """State, timecode seconds and speed (1.0 = real time, negative in reverse) at ``t_ns``."""
        t = self.now_ns() if t_ns is None else int(t_ns)
        with self._lock:
            return self._position(t)

    def _position(self, t: int) -> ChasePosition:
        self._advance(t)
        rate = self.rate or FrameRate.FPS_25
        if self._state is ChaseState.STOPPED or self._dll is None:
            return ChasePosition(ChaseState.STOPPED, float(self._stopped_x / 4 / rate.fps), 0.0)
        dll = self._dll
        period = dll.period if dll.period > 0 else dll.e2
        x = self._x + self._direction * (t - dll.t0) / period
        speed = self._direction * float(NS_PER_SECOND / (4 * rate.fps)) / dll.e2  # smoothed period
        return ChasePosition(self._state, x / 4 / float(rate.fps), speed)

    def timecode(self, t_ns: int | None = None) -> Timecode | None:
        """The current label, or None before any timecode has been seen."""
        if self.rate is None:
            return None
        return Timecode.from_seconds(max(self.position(t_ns).seconds, 0.0), self.rate)

    @property
    def state(self) -> ChaseState:
        return self._state

    # --- state machine -----------------------------------------------------------------------------------
    def _frame_ns(self) -> float:
        return NS_PER_SECOND / float((self.rate or FrameRate.FPS_25).fps)

    def _advance(self, t: int) -> None:
        """Time-driven transitions: locked -> free-wheeling -> stopped when quarter-frames stop coming."""
        if self._state is ChaseState.STOPPED or self._dll is None:
            return
        silence = t - self._last_ns
        quarter = self._dll.e2
        if silence > self.freewheel_frames * self._frame_ns() + FREEWHEEL_AFTER_QUARTERS * quarter:
            self._stop(Fraction(self._x))
        elif silence > FREEWHEEL_AFTER_QUARTERS * quarter:
            self._state = ChaseState.FREEWHEELING

    def _stop(self, x: Fraction) -> None:
        self._state = ChaseState.STOPPED
        self._stopped_x = x
        self._dll = None

    def _quarter_frame(self, data: int, t: int) -> None:
        piece, nibble = (data >> 4) & 0x07, data & 0x0F
        accepted = self._track(piece, t)
        complete = self._assemble(piece, nibble, t)
        if complete is not None:
            self._on_set(complete, piece, t, accepted)

    def _track(self, piece: int, t: int) -> bool:
        """Accept a quarter-frame that falls where the locked stream predicts; advance the DLL with it."""
        dll = self._dll
        if dll is None:
            return False
        predicted = (t - dll.t0) / dll.e2  # quarter frames since the last accepted one
        steps = round(predicted)
        if steps < 1 or steps > 4 * self.freewheel_frames + 8 or abs(predicted - steps) > 0.45:
            return False
        x = self._x + self._direction * steps
        if (x - self._phase - piece) % 8:
            return False  # wrong piece for this slot: garbage, a duplicate or a reordered message
        dll.update(t, steps)
        self._x, self._last_ns = x, t
        self._state = ChaseState.LOCKED
        return True

    def _assemble(self, piece: int, nibble: int, t: int) -> tuple[int, int, int, int, int] | None:
        """Collect nibbles of consecutive pieces; a full run 0..7 (or 7..0 in reverse) makes a set."""
        last = self._asm_piece
        if last is not None and piece == last:
            return None  # duplicate
        step = 0 if last is None else ((piece - last) % 8)
        direction = 1 if step == 1 else -1 if step == 7 else 0
        if direction == 0 or (self._asm_dir != 0 and direction != self._asm_dir):
            self._have = 0  # a gap or a turn: start collecting again from this piece
        self._asm_dir = direction
        first = 0 if self._asm_dir >= 0 else 7
        if piece == first:
            self._have = 0
        self._asm_piece = piece
        self._nibbles[piece] = nibble
        self._times[piece] = t
        self._have |= 1 << piece
        if self._have == 0xFF and self._asm_dir != 0 and piece == 7 - first:
            self._have = 0
            return assemble_quarter_frames(self._nibbles)
        return None

    def _decode(self, h: int, m: int, s: int, f: int, code: int) -> tuple[FrameRate, int] | None:
        rate = self.rate_override or MTC_RATE_CODES[code]
        try:
            return rate, Timecode(h, m, s, f, 0, rate).frame_count
        except TimingError:
            return None  # not a label at this rate: garbage

    def _on_set(self, fields: tuple[int, int, int, int, int], piece: int, t: int, accepted: bool) -> None:
        decoded = self._decode(*fields)
        if decoded is None:
            return
        rate, frame = decoded
        x = 4 * frame + piece
        direction = self._asm_dir
        same_stream = self._dll is not None and rate is self.rate and direction == self._direction
        period = self._dll.e2 if same_stream else NS_PER_SECOND / float(4 * rate.fps)
        span = abs(t - self._times[7 - piece])  # from the set's first piece to its last: 7 quarter-frames
        if abs(span - 7 * period) > SET_SPAN_TOLERANCE * period:
            return  # pieces of this set came in bursts or out of place: do not trust its timing
        if same_stream and abs(x - (self._x if accepted else self._predicted_x(t))) <= 8:
            if accepted:  # the set's own count wins over counting quarter-frames
                self._x, self._phase = x, (x - piece) % 8
            elif self._state is ChaseState.FREEWHEELING:  # the tracker lost the stream: re-anchor on it
                self._dll.reset(t, self._dll.e2)
                self._x, self._phase, self._last_ns = x, (x - piece) % 8, t
                self._state = ChaseState.LOCKED
            return  # else a piece out of its slot completed the set while the tracker holds: ignore it
        if self._dll is None or rate is not self.rate:
            period = NS_PER_SECOND / float(4 * rate.fps)  # else keep the speed learnt so far across a jump
        self.rate, self._direction, self._x, self._phase = rate, direction, x, (x - piece) % 8
        self._dll = DelayLockedLoop(t, period, self.bandwidth_hz)
        self._last_ns = t
        self._state = ChaseState.LOCKED
        self.epoch += 1
        if self.lock_time_ns is None:
            self.lock_time_ns = t

    def _predicted_x(self, t: int) -> float:
        assert self._dll is not None
        return self._x + self._direction * (t - self._dll.t0) / self._dll.e2

    def _full_frame(self, message: bytes, t: int) -> None:
        fields = decode_full_frame(message)
        if fields is None:
            return
        decoded = self._decode(*fields)
        if decoded is None:
            return
        self.rate, frame = decoded
        self._stop(Fraction(4 * frame))
        self._have, self._asm_piece, self._asm_dir = 0, None, 0
        self.epoch += 1
