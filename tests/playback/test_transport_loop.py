"""The transport's loop, metronome, waiting for timecode and its late check, on a manual clock (no real
time: every interval is performed at once, and the clock says when it would have been)."""

from __future__ import annotations

import threading
import time
from fractions import Fraction

import pytest

from lsys_studio.errors import UsageError
from lsys_studio.midi.mtc import MtcChaser
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.playback.conductor import Conductor
from lsys_studio.playback.metronome import ACCENT_PITCH, BEAT_PITCH, CLICK_CHANNEL, Metronome
from lsys_studio.timing.tickers import ManualClock, MtcTicker, RealTimeTicker

TRIO = "trio_players_11_6_2.lsys"  # 100 bpm: a beat is 0.6 s; notes on every half beat


class StallClock(ManualClock):
    """A manual clock on which one wake-up, for ``deadline_ns``, comes ``stall_ns`` late: the thread was held
    up (the machine busy, another thread holding the interpreter). A double for a stall, which cannot be
    made to happen on demand on a real clock."""

    def __init__(self, at_ns: int, stall_ns: int) -> None:
        super().__init__(0)
        self.at_ns, self.stall_ns = at_ns, stall_ns

    def sleep_until(self, deadline_ns, wake=None) -> bool:
        done = super().sleep_until(deadline_ns, wake)
        if deadline_ns == self.at_ns:
            self.advance(self.stall_ns)
        return done


class GateClock(ManualClock):
    """A manual clock that holds the worker at ``gate_ns`` until the test opens the gate: a command can then
    be given "while playing" at a known place."""

    def __init__(self, gate_ns: int) -> None:
        super().__init__(0)
        self.gate_ns = gate_ns
        self.arrived, self.gate = threading.Event(), threading.Event()

    def sleep_until(self, deadline_ns, wake=None) -> bool:
        if deadline_ns >= self.gate_ns and not self.gate.is_set():
            self.arrived.set()
            self.gate.wait(10)
        return super().sleep_until(deadline_ns, wake)


class Seen:
    def __init__(self) -> None:
        self.got: list[tuple[str, object]] = []

    def notify(self, kind, payload) -> None:
        self.got.append((kind, payload))

    def of(self, kind):
        return [p for k, p in self.got if k == kind]


class Recorder:
    def __init__(self) -> None:
        self.got = []

    def send(self, message) -> None:
        self.got.append(message)


class Kept(Scheduler):
    """A scheduler that keeps everything it was given (deadline ns, message), in order."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.kept: list = []

    def schedule_many(self, items) -> None:
        items = list(items)
        with self._lock:
            self.kept.extend((int(t), k, m) for k, (t, m) in enumerate(items, start=len(self.kept)))
        super().schedule_many(items)


def manual_conductor(live, clock):
    scheduler = Kept(Recorder(), clock=clock)  # not started: nothing is sent, what was scheduled is kept
    c = Conductor(live.development(live.GRAMMARS / TRIO), ticker=RealTimeTicker(0, Fraction(1, 25), 0.1, clock),
                  clock=clock, output=scheduler)
    seen = Seen()
    c.add_observer(seen)
    return c, seen, scheduler


@pytest.mark.parametrize("stall_ms,warned", [(104, False), (300, True)])
def test_a_late_wake_up_warns_only_when_notes_actually_go_out_late(live, stall_ms, warned):
    # The interval starting at 0.6 s (a note on it: beat 1) is computed at 0.5 s on the clock (0.1 s of
    # lookahead; the origin is 0.1 s after Play). Waking 104 ms late puts it 4 ms after that note's
    # deadline: within tolerance, and the old check ("an interval started 104 ms late") warned on it.
    clock = StallClock(at_ns=600_000_000, stall_ns=stall_ms * 1_000_000)
    c, seen, _ = manual_conductor(live, clock)
    c.set_range(0, 4)
    c.play()
    assert c.wait(20)
    c.close()
    warnings = [w for w in seen.of("warning") if "real time" in w]
    assert bool(warnings) is warned, warnings
    if warned:
        assert "notes went out 200 ms late" in warnings[0] and "held up 300 ms" in warnings[0]


def test_the_loop_wraps_seamlessly_on_the_clock_and_ends_every_held_key_at_its_end(live):
    clock = ManualClock()
    c, seen, scheduler = manual_conductor(live, clock)
    c.set_loop(1, 3)  # 1.2 s
    c.locate(1)
    c.play()
    deadline = time.monotonic() + 10
    while len(seen.of("looped")) < 5 and time.monotonic() < deadline:
        time.sleep(0.001)
    with scheduler._lock:
        queued = sorted(scheduler.kept)  # (deadline ns, order, message) of what was performed
    c.close()
    ons = [(t, m) for t, _, m in queued if m.type == "note_on" and m.velocity]
    offs = [(t, m) for t, _, m in queued if m.type == "note_off" or (m.type == "note_on" and not m.velocity)]
    span = 1_200_000_000
    t0 = ons[0][0]
    passes: dict[int, list] = {}
    for t, m in ons:
        passes.setdefault((t - t0) // span, []).append(((t - t0) % span, m.channel, m.note))
    full = [passes[k] for k in sorted(passes)][:5]
    assert len(full) == 5 and all(p == full[0] for p in full)  # the same notes at the same offsets each pass
    assert {(m.channel, m.note) for _, m in ons} == {(m.channel, m.note) for _, m in offs}
    # no key sounds across a wrap: at each wrap every key on is off
    for k in range(1, 5):
        wrap = t0 + k * span
        held = {}
        for t, _, m in queued:
            if t > wrap or (t == wrap and m.type == "note_on" and m.velocity):
                break
            if m.type == "note_on" and m.velocity:
                held[(m.channel, m.note)] = held.get((m.channel, m.note), 0) + 1
            elif m.type in ("note_on", "note_off"):
                held[(m.channel, m.note)] = held.get((m.channel, m.note), 0) - 1
        assert not {key for key, n in held.items() if n > 0}, f"held across wrap {k}"
    assert seen.of("looped") == [1.0] * len(seen.of("looped"))


def test_a_loop_must_end_after_it_starts(live):
    c, _, _ = manual_conductor(live, ManualClock())
    with pytest.raises(UsageError, match="end after it starts"):
        c.set_loop(4, 4)
    c.close()


def test_the_metronome_accents_the_first_beat_of_each_bar_and_counts_in_a_bar():
    m = Metronome(on=True, count_in_bars=2)
    clicks = m.clicks(Fraction(3, 2), Fraction(9), lambda b: b * Fraction(1, 2))
    assert [float(c.beat) for c in clicks] == [2, 3, 4, 5, 6, 7, 8]
    assert [c.accent for c in clicks] == [False, False, True, False, False, False, True]
    count = m.count_in(Fraction(0), Fraction(1, 2))
    assert [c.seconds for c in count] == [k / 2 for k in range(8)]
    assert [c.messages()[0].note for c in count] == [ACCENT_PITCH, BEAT_PITCH, BEAT_PITCH, BEAT_PITCH] * 2
    assert {c.messages()[0].channel for c in count} == {CLICK_CHANNEL - 1}


def test_chasing_timecode_with_nothing_arriving_says_waiting_not_stopped(live):
    chaser = MtcChaser()  # nothing feeds it
    c = Conductor(live.development(live.GRAMMARS / TRIO), ticker=MtcTicker(chaser, interval_s=0.02))
    seen = Seen()
    c.add_observer(seen)
    c.play()
    time.sleep(0.3)
    assert c.status.state == "waiting" and seen.of("state") == ["waiting"]
    c.stop()
    c.sync()
    assert c.status.state == "stopped"
    c.close()


def test_a_loop_set_while_playing_skips_no_music_before_it_and_then_wraps(live):
    clock = GateClock(gate_ns=1_200_000_000)  # held at beat 2 (100 bpm)
    c, seen, scheduler = manual_conductor(live, clock)
    c.play()
    assert clock.arrived.wait(10)
    c.set_loop(8, 10)  # ahead of the playhead
    clock.gate.set()
    deadline = time.monotonic() + 10
    while len(seen.of("looped")) < 3 and time.monotonic() < deadline:
        time.sleep(0.001)
    with scheduler._lock:
        kept = sorted(scheduler.kept)
    c.close()
    ons = [(m.channel, m.note) for _, _, m in kept if m.type == "note_on" and m.velocity]
    reference = live.offline(live.GRAMMARS / TRIO)
    order = sorted(reference.notes(), key=lambda n: n.start_beats)

    def keys(a, b):
        return [(n.channel - 1, n.pitch) for n in order if a <= n.start_beats < b]

    first, again = keys(0, 10), keys(8, 10)
    assert ons[:len(first)] == first  # every note up to the loop's end, none skipped by setting it
    assert ons[len(first):len(first) + 2 * len(again)] == again * 2


def test_a_snapshot_kept_off_the_grid_gives_back_the_same_music(live):
    from lsys_studio.playback.seek import Seeker

    seeker = Seeker(live.development(live.GRAMMARS / TRIO))
    seeker.seek(Fraction(5))
    seeker.keep_here()
    assert Fraction(5) in seeker.marks and list(seeker.marks) == sorted(seeker.marks)
    first = [repr(e) for e in seeker.advance(9)]
    seeker.seek(20)
    seeker.seek(Fraction(5))  # restored from the snapshot at 5
    assert [repr(e) for e in seeker.advance(9)] == first and first
