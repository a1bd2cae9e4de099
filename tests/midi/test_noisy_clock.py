"""A noisy MIDI clock cannot make the player relocate (and re-send every channel's state) on every tick
(issue 20, part 3: 809 re-sends in 6 s). The real :class:`ClockFollower` and :class:`ClockChase` are fed a
clock line with bit errors (a pulse F8 turned into Start FA, Continue FB, Stop FC, a SysEx F0 ...) and
random stray bytes; the :class:`MtcTicker` the Conductor chases with runs on a manual clock and, as in the Conductor, is woken
by each new epoch of the chaser."""

from __future__ import annotations

import random
from fractions import Fraction

from lsys_studio.midi.clock import ClockFollower
from lsys_studio.midi.sync import ClockChase
from lsys_studio.timing.tempo import TempoMap
from lsys_studio.timing.tickers import ManualClock, MtcTicker

PULSE_NS = round(1e9 * 60 / 120 / 24)  # 120 bpm
SECONDS = 6


def noisy_clock(seed: int, flip: float, stray: float):
    rng = random.Random(seed)
    events = [(0, bytes((0xFA,)))]
    for k in range(SECONDS * 48):
        t = 1_000_000 + k * PULSE_NS + rng.randint(-3_000_000, 3_000_000)
        byte = 0xF8 ^ (1 << rng.randrange(8)) if rng.random() < flip else 0xF8
        events.append((t, bytes((byte,))))
        if rng.random() < stray:
            events.append((t + 1, bytes((rng.choice((0xFA, 0xFB, 0xFC, 0xF2, 0xF8)), rng.randrange(128)))))
    return sorted(events)


def relocations(events) -> tuple[int, int]:
    clock = ManualClock(0)
    follower = ClockFollower(now_ns=clock.now_ns)
    chase = ClockChase(follower, TempoMap(default_bpm=120))
    ticker = MtcTicker(chase, interval_s=Fraction(1, 25), lookahead_s=Fraction(1, 10), clock=clock)
    i, ticks, moved = 0, 0, 0
    while clock.now_ns() < SECONDS * 1_000_000_000:
        due = ticker._next_ns
        if i < len(events) and (due is None or events[i][0] < due):
            # a message arrives before the next tick: as in the Conductor, a new epoch wakes the ticker
            clock.t_ns = max(clock.now_ns(), events[i][0])
            epoch = chase.epoch
            follower.feed(events[i][1], events[i][0])
            i += 1
            if chase.epoch == epoch:
                continue
            ticker.stop()
        tick = ticker.next_tick()
        ticks += 1
        moved += tick.relocated
    return moved, ticks


def test_a_noisy_clock_relocates_a_bounded_number_of_times():
    moved, ticks = relocations(noisy_clock(seed=3, flip=0.2, stray=0.9))
    # 3 at once, then one per 0.25 s at most: 27 in 6 s, whatever the noise (it was nearly every tick)
    assert ticks >= 150 and moved <= 3 + SECONDS / 0.25, (moved, ticks)


def test_a_clean_clock_relocates_once():
    assert relocations(noisy_clock(seed=3, flip=0.0, stray=0.0))[0] == 1
