"""Tickers: contiguous intervals, absolute deadlines, stop, MTC slaving; the DLL and the clocks."""

import threading
import time
from fractions import Fraction

import pytest

from lsys_studio.timing.tickers import (
    DelayLockedLoop,
    FreeRunTicker,
    ManualClock,
    MonotonicClock,
    MtcTicker,
    RealTimeTicker,
    Tick,
)

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime


def test_free_run_hands_out_contiguous_intervals_without_deadlines():
    ticker = FreeRunTicker(start_s=2, interval_s=Fraction(1, 10))
    ticks = [ticker.next_tick() for _ in range(3)]
    assert [(t.start_s, t.end_s) for t in ticks] == [(2, Fraction(21, 10)), (Fraction(21, 10), Fraction(22, 10)),
                                                    (Fraction(22, 10), Fraction(23, 10))]
    assert all(t.deadline_ns is None and t.real_ns(5) is None for t in ticks)


def test_real_time_deadlines_are_absolute_and_woken_lookahead_early():
    clock = ManualClock(1_000)
    ticker = RealTimeTicker(interval_s=Fraction(1, 25), lookahead_s=Fraction(1, 10), clock=clock)
    ticks = []
    for _ in range(1000):
        ticks.append(ticker.next_tick())
        clock.advance(7_000)  # the Conductor's work takes a while
    origin = 1_000 + 100_000_000
    assert ticks[999].deadline_ns == origin + 999 * 40_000_000
    assert ticks[999].real_ns(Fraction(999, 25) + Fraction(1, 100)) == origin + 999 * 40_000_000 + 10_000_000
    assert all(a.end_s == b.start_s for a, b in zip(ticks, ticks[1:], strict=False))


def test_real_time_reports_lateness_and_accepts_a_new_interval():
    clock = ManualClock(0)
    ticker = RealTimeTicker(interval_s=Fraction(1, 25), lookahead_s=0, clock=clock)
    ticker.next_tick()
    clock.advance(55_000_000)  # overran the 40 ms interval by 15 ms
    late = ticker.next_tick()
    assert late.late_ns == 15_000_000
    ticker.interval_s = Fraction(1, 10)
    wider = ticker.next_tick()
    assert (wider.start_s, wider.end_s) == (Fraction(2, 25), Fraction(2, 25) + Fraction(1, 10))


def test_real_time_stop_wakes_a_blocked_ticker():
    ticker = RealTimeTicker(interval_s=10, lookahead_s=0)
    ticker.next_tick()
    result: list[Tick] = []
    thread = threading.Thread(target=lambda: result.append(ticker.next_tick()))
    thread.start()
    time.sleep(0.05)
    ticker.stop()
    thread.join(2)
    assert result and result[0].state == "stopped" and result[0].start_s == result[0].end_s


def test_monotonic_clock_never_wakes_early_and_usually_within_a_millisecond():
    clock = MonotonicClock()
    errors = []
    for _ in range(20):
        deadline = time.monotonic_ns() + 3_000_000
        clock.sleep_until(deadline)
        errors.append(time.monotonic_ns() - deadline)
    assert min(errors) >= 0
    assert sorted(errors)[10] < 1_000_000  # the median; a loaded machine may delay a few wake-ups


class FakeChaser:
    def __init__(self):
        self.epoch = 1
        self.answer = ("locked", 3600.0, 1.0)

    def position(self, t_ns=None):
        return self.answer


def test_mtc_ticker_follows_the_chaser_and_flags_relocations():
    clock = ManualClock(0)
    chaser = FakeChaser()
    ticker = MtcTicker(chaser, offset_s=3600, interval_s=Fraction(1, 25), lookahead_s=Fraction(1, 10), clock=clock)
    first = ticker.next_tick()
    assert first.relocated and first.start_s == 0 and first.end_s == Fraction(1, 10)
    assert first.deadline_ns == 0 and first.state == "locked"
    chaser.answer = ("locked", 3600.04, 1.0)
    second = ticker.next_tick()
    assert not second.relocated and second.start_s == first.end_s
    assert second.deadline_ns == pytest.approx(40_000_000 + 60_000_000, abs=2)
    chaser.epoch, chaser.answer = 2, ("locked", 3720.0, 1.0)
    jump = ticker.next_tick()
    assert jump.relocated and jump.start_s == 120
    chaser.answer = ("stopped", 3720.0, 0.0)
    assert ticker.next_tick().state == "stopped"


def test_dll_converges_on_a_noisy_period():
    dll = DelayLockedLoop(0, 10_000_000.0, bandwidth_hz=1.0)
    for k in range(1, 2000):
        dll.update(k * 10_010_000 + (300_000 if k % 2 else -300_000))
    assert dll.e2 == pytest.approx(10_010_000, rel=1e-4)
