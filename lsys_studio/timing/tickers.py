"""Tickers: the time sources that drive the Conductor (thesis 9.6.1.6), plus the clock helpers they share.

Contract. A ticker hands out consecutive intervals of *performance time* (seconds from the start of the
piece, exact ``Fraction``), one per :meth:`Ticker.next_tick` call, as a :class:`Tick`::

    tick = ticker.next_tick()          # blocks until the interval should be computed (real-time tickers)
    for each event in [tick.start_s, tick.end_s):
        send at tick.real_ns(event_s)  # monotonic ns, or None when not in real time (offline rendering)

* Intervals are contiguous (``end_s`` of one is ``start_s`` of the next) unless ``tick.relocated`` is set:
  then the source jumped (an MTC locate) and the Conductor re-develops to ``start_s``.
* ``tick.state`` is ``playing`` (internal clock or free run), ``locked`` or ``freewheeling`` (MTC), or
  ``stopped`` (MTC stopped: nothing to perform; ``start_s == end_s``; the Conductor silences its notes).
* Real-time tickers return a tick ``lookahead_s`` before its ``start_s`` is due, so the output buffer is
  filled ahead of time; ``tick.late_ns`` says how late the wake-up was (the Conductor's adaptive interval
  (9.6.1.7) and its load report use it; it may change ``ticker.interval_s`` between ticks).
* Deadlines are absolute (origin + exact offset), never sums of sleeps, so a long performance does not drift.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Protocol

from lsys_studio.timing.tempo import NS_PER_SECOND, Number, as_fraction, seconds_to_ns

__all__ = [
    "Clock",
    "DelayLockedLoop",
    "FreeRunTicker",
    "ManualClock",
    "MonotonicClock",
    "MtcTicker",
    "RealTimeTicker",
    "Tick",
    "Ticker",
]

SPIN_NS = 200_000  # sleep until this close to a deadline, then spin: OS sleeps overshoot by ~0.1 ms


class Clock(Protocol):
    """A source of monotonic nanoseconds that can wait for a deadline (injected so timing is testable)."""

    def now_ns(self) -> int: ...

    def sleep_until(self, deadline_ns: int, wake: threading.Event | None = None) -> bool:
        """Block until ``deadline_ns``; return False early if ``wake`` gets set (a stop, new work)."""
        ...


class MonotonicClock:
    """The real clock: ``time.monotonic_ns``; sleeps until just before a deadline, then spins to it."""

    def __init__(self, spin_ns: int = SPIN_NS) -> None:
        self.spin_ns = spin_ns

    @staticmethod
    def now_ns() -> int:
        return time.monotonic_ns()

    def sleep_until(self, deadline_ns: int, wake: threading.Event | None = None) -> bool:
        while True:
            remaining = deadline_ns - time.monotonic_ns()
            if remaining <= 0:
                return True
            if wake is not None and wake.is_set():
                return False
            if remaining > self.spin_ns:
                seconds = (remaining - self.spin_ns) / NS_PER_SECOND
                if wake is not None:
                    wake.wait(seconds)
                else:
                    time.sleep(seconds)


class ManualClock:
    """A clock for tests and simulations: time moves only by ``advance`` or by sleeping to a deadline."""

    def __init__(self, start_ns: int = 0) -> None:
        self.t_ns = start_ns
        self._lock = threading.Lock()

    def now_ns(self) -> int:
        return self.t_ns

    def advance(self, ns: int) -> None:
        with self._lock:
            self.t_ns += ns

    def sleep_until(self, deadline_ns: int, wake: threading.Event | None = None) -> bool:
        if wake is not None and wake.is_set():
            return False
        with self._lock:
            self.t_ns = max(self.t_ns, deadline_ns)
        return True


class DelayLockedLoop:
    """Second-order DLL filtering the arrival times of periodic events (F. Adriaensen, 2005; as in Ardour).

    ``t0`` is the smoothed time of the last event, ``t1`` the predicted time of the next, ``e2`` the smoothed
    period. The bandwidth starts wide and narrows to ``bandwidth_hz``, so lock is quick and tracking smooth.
    """

    def __init__(self, t_ns: int, period_ns: float, bandwidth_hz: float = 1.0) -> None:
        self.bandwidth_hz = bandwidth_hz
        self.updates = 0
        self.reset(t_ns, period_ns)

    def reset(self, t_ns: int, period_ns: float) -> None:
        """Restart the time reference at an event at ``t_ns``, keeping ``period_ns`` as the period."""
        self.t0 = float(t_ns)
        self.e2 = float(period_ns)
        self.t1 = self.t0 + self.e2

    @property
    def period(self) -> float:
        """Period in force until the next event (``t1 - t0``)."""
        return self.t1 - self.t0

    def update(self, t_ns: int, steps: int = 1) -> None:
        """An event ``steps`` periods after the last one arrived at ``t_ns``."""
        self.updates += 1
        width = max(self.bandwidth_hz, 16.0 / (1 + self.updates / 8))  # Hz; wide while acquiring
        omega = min(2 * math.pi * width * self.e2 / NS_PER_SECOND, 0.5)
        b, c = math.sqrt(2) * omega, omega * omega
        expected = self.t1 + (steps - 1) * self.e2
        error = t_ns - expected
        if abs(error) > 4 * self.e2:  # a late burst (a blocked thread, a hiccup): restart on this event
            self.reset(t_ns, self.e2)
            return
        self.t0 = expected
        self.t1 = expected + b * error + self.e2
        self.e2 += c * error


@dataclass(frozen=True, slots=True)
class Tick:
    """One interval ``[start_s, end_s)`` of performance time to compute, and when it sounds."""

    start_s: Fraction
    end_s: Fraction
    deadline_ns: int | None  # monotonic ns at which start_s sounds; None when not real time
    speed: float = 1.0  # performance seconds per real second
    state: str = "playing"  # playing | locked | freewheeling | stopped
    relocated: bool = False
    late_ns: int = 0

    def real_ns(self, t_s: Number) -> int | None:
        """Monotonic ns at which performance time ``t_s`` sounds (None when not real time)."""
        if self.deadline_ns is None or self.speed <= 0:
            return self.deadline_ns
        return self.deadline_ns + seconds_to_ns((as_fraction(t_s) - self.start_s) / as_fraction(self.speed))


class Ticker(Protocol):
    """Anything with ``interval_s`` and ``next_tick()`` (see the module docstring for the contract)."""

    interval_s: Fraction

    def next_tick(self) -> Tick: ...


class FreeRunTicker:
    """As fast as possible (sync mode iii): offline rendering runs the same Conductor path through this."""

    def __init__(self, start_s: Number = 0, interval_s: Number = Fraction(1, 25)) -> None:
        self.position_s = as_fraction(start_s)
        self.interval_s = as_fraction(interval_s)

    def next_tick(self) -> Tick:
        start = self.position_s
        self.position_s = start + self.interval_s
        return Tick(start, self.position_s, None)

    def locate(self, start_s: Number) -> None:
        """Continue from ``start_s``."""
        self.position_s = as_fraction(start_s)

    def wrap(self, from_s: Number, to_s: Number) -> None:
        """A loop: performance time ``from_s`` becomes ``to_s`` (what is ahead of it moves along)."""
        self.position_s -= as_fraction(from_s) - as_fraction(to_s)


class RealTimeTicker:
    """The internal clock (sync mode i): interval after interval on the monotonic clock, absolute deadlines.

    ``start()`` (or the first ``next_tick``) sets the origin: performance time ``start_s`` sounds
    ``lookahead_s`` after it. ``stop()`` wakes a blocked ``next_tick`` from another thread.
    """

    def __init__(self, start_s: Number = 0, interval_s: Number = Fraction(1, 25), lookahead_s: Number = 0.1,
                 clock: Clock | None = None) -> None:
        self.interval_s = as_fraction(interval_s)
        self.lookahead_ns = seconds_to_ns(lookahead_s)
        self.clock = clock or MonotonicClock()
        self.position_s = as_fraction(start_s)
        self._origin_s = self.position_s
        self._origin_ns: int | None = None
        self._wake = threading.Event()

    def start(self, start_s: Number | None = None) -> None:
        """(Re)start the clock now, from ``start_s`` (default: where it is)."""
        if start_s is not None:
            self.position_s = as_fraction(start_s)
        self._origin_s = self.position_s
        self._origin_ns = self.clock.now_ns() + self.lookahead_ns
        self._wake.clear()

    def stop(self) -> None:
        """Wake a ``next_tick`` blocked in another thread; it returns a ``stopped`` tick."""
        self._wake.set()

    def delay(self, ns: int) -> None:
        """Everything from now on sounds ``ns`` later (a count-in before the music)."""
        if self._origin_ns is None:
            self.start()
        assert self._origin_ns is not None
        self._origin_ns += int(ns)

    def wrap(self, from_s: Number, to_s: Number) -> None:
        """A loop: performance time ``from_s`` becomes ``to_s``, sounding when ``from_s`` would have: the
        time line runs on seamlessly (deadlines stay absolute) and the position jumps back."""
        shift = as_fraction(from_s) - as_fraction(to_s)
        self._origin_s -= shift
        self.position_s -= shift

    def deadline_ns(self, t_s: Number) -> int:
        """Monotonic ns at which performance time ``t_s`` sounds."""
        if self._origin_ns is None:
            self.start()
        assert self._origin_ns is not None
        return self._origin_ns + seconds_to_ns(as_fraction(t_s) - self._origin_s)

    def next_tick(self) -> Tick:
        start = self.position_s
        deadline = self.deadline_ns(start)
        if not self.clock.sleep_until(deadline - self.lookahead_ns, self._wake):
            return Tick(start, start, deadline, 0.0, "stopped")
        late = max(self.clock.now_ns() - (deadline - self.lookahead_ns), 0)
        self.position_s = start + self.interval_s
        return Tick(start, self.position_s, deadline, late_ns=late)


class _Chaser(Protocol):  # what MtcTicker needs of lsys_studio.midi.mtc.MtcChaser
    epoch: int

    def position(self, t_ns: int | None = None) -> tuple[str, float, float]: ...


class MtcTicker:
    """Slaved to MIDI Time Code (sync mode ii): performance time is the chaser's timecode minus ``offset_s``.

    Each tick covers from where the last one ended up to ``lookahead_s`` past the chased position; a new
    chaser epoch (lock, full frame, jump) or a drift of more than ``relocate_s`` gives a relocated tick:
    ``burst`` of them at once, then one per ``hold_s`` on average. A noisy source (a jittery clock, stray
    Start bytes) would otherwise make every tick a relocation, and each one re-sends every channel's state;
    a relocation held back keeps playback going from where it was, and comes with a later tick.
    """

    def __init__(self, chaser: _Chaser, offset_s: Number = 0, interval_s: Number = Fraction(1, 25),
                 lookahead_s: Number = 0.1, relocate_s: Number = 0.1, clock: Clock | None = None,
                 hold_s: Number = 0.25, burst: int = 3) -> None:
        self.hold_ns = seconds_to_ns(as_fraction(hold_s))
        self.burst = burst
        self._allowance = float(burst)  # relocations that may come at once (a token bucket)
        self._allowance_ns: int | None = None
        self.chaser = chaser
        self.offset_s = as_fraction(offset_s)
        self.interval_s = as_fraction(interval_s)
        self.lookahead_s = as_fraction(lookahead_s)
        self.relocate_s = float(relocate_s)
        self.clock = clock or MonotonicClock()
        self.position_s: Fraction | None = None  # end of the last interval handed out
        self._epoch = -1
        self._next_ns: int | None = None
        self._wake = threading.Event()

    def stop(self) -> None:
        """Wake a ``next_tick`` blocked in another thread (a command, or new timecode: it looks at once)."""
        self._wake.set()

    def _may_relocate(self, now: int) -> bool:
        """Take one relocation from the allowance, refilled at one per ``hold_s`` up to ``burst``."""
        if self._allowance_ns is not None:
            self._allowance = min(float(self.burst), self._allowance + (now - self._allowance_ns) / self.hold_ns)
        self._allowance_ns = now
        if self._allowance < 1.0:
            return False
        self._allowance -= 1.0
        return True

    def next_tick(self) -> Tick:
        if self._next_ns is not None:
            self.clock.sleep_until(self._next_ns, self._wake)
            self._wake.clear()  # one wake-up per stop(): later ticks keep their interval
        now = self.clock.now_ns()
        self._next_ns = now + seconds_to_ns(self.interval_s)
        state, seconds, speed = self.chaser.position(now)
        here = Fraction(seconds) - self.offset_s
        state = str(state)
        if state == "stopped" or speed <= 0:
            self._epoch = -1 if state == "stopped" else self._epoch
            return Tick(here, here, None, 0.0, "stopped")
        ahead = None if self.position_s is None else float(self.position_s - here)
        relocated = (self.chaser.epoch != self._epoch or ahead is None
                     or not -self.relocate_s <= ahead <= self.relocate_s + float(self.lookahead_s))
        if relocated and ahead is not None and not self._may_relocate(now):
            relocated = False  # too many too soon: held back (the epoch is kept, so it comes later)
        if relocated:
            self._epoch = self.chaser.epoch
            self.position_s = here
        assert self.position_s is not None
        start = self.position_s
        end = max(start, here + self.lookahead_s)
        self.position_s = end
        deadline = now + seconds_to_ns((start - here) / as_fraction(speed))
        return Tick(start, end, deadline, speed, state, relocated)
