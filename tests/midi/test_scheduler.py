"""Scheduler: deadlines, order, the sending thread, and silencing (no hung notes) — with injected clocks."""

import random
import threading
import time

import mido
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.timing.tickers import ManualClock


class Recorder:
    def __init__(self, clock=None):
        self.clock = clock
        self.sent = []
        self.lock = threading.Lock()

    def send(self, message):
        with self.lock:
            self.sent.append((self.clock.now_ns() if self.clock else time.monotonic_ns(), message))

    def messages(self):
        return [m for _, m in self.sent]


def on(note, ch=0, vel=100):
    return mido.Message("note_on", channel=ch, note=note, velocity=vel)


def off(note, ch=0):
    return mido.Message("note_off", channel=ch, note=note)


def test_messages_go_out_at_their_deadlines_in_order():
    clock = ManualClock(0)
    out = Recorder(clock)
    sched = Scheduler(out, clock=clock)
    sched.schedule_many([(300, off(60)), (100, on(60)), (100, on(64)), (200, b"\xb0\x07\x40")])
    clock.advance(99)
    assert sched.pump() == 0
    clock.advance(1)
    assert sched.pump() == 2
    clock.advance(1000)
    sched.pump()
    assert [m.type for m in out.messages()] == ["note_on", "note_on", "control_change", "note_off"]
    assert [m.note for m in out.messages()[:2]] == [60, 64]  # equal deadlines keep their order
    assert sched.sounding() == {(0, 64)}


def test_flush_drops_the_queue_and_silences_sounding_notes():
    clock = ManualClock(0)
    out = Recorder(clock)
    sched = Scheduler(out, clock=clock)
    sched.schedule_many([(0, on(60, ch=2)), (0, on(60, ch=2)), (0, on(40, ch=9)), (10, off(60, ch=2))])
    sched.pump()
    sched.flush()
    assert sched.pending() == 0 and sched.sounding() == set()
    tail = [(m.type, m.channel, getattr(m, "note", None) or m.control) for m in out.messages()[3:]]
    assert tail == [("note_off", 2, 60), ("note_off", 2, 60), ("note_off", 9, 40),
                    ("control_change", 2, 123), ("control_change", 9, 123)]


def test_a_flush_may_send_what_is_due_before_dropping_the_rest():
    """A sync output whose thread is late still sends the pulses of time that has passed (a follower counts them)."""
    clock = ManualClock(0)
    out = Recorder(clock)
    sched = Scheduler(out, clock=clock)
    pulses = [(t, mido.Message("clock")) for t in range(0, 100, 10)]
    sched.schedule_many(pulses)
    clock.advance(45)  # the thread has not run: pulses at 0..40 are due and unsent
    sched.flush(due_first=True)
    assert [t for t, _ in out.sent] == [45] * 5 and sched.pending() == 0
    sched.schedule_many(pulses)
    sched.flush()  # by default, nothing queued goes
    assert len(out.sent) == 5


def test_note_on_with_velocity_zero_ends_a_note():
    clock = ManualClock(0)
    sched = Scheduler(Recorder(clock), clock=clock)
    sched.schedule_many([(0, on(60)), (0, on(60, vel=0))])
    sched.pump()
    assert sched.sounding() == set()


def test_panic_sends_all_notes_off_everywhere():
    out = Recorder()
    sched = Scheduler(out, clock=ManualClock(0))
    sched.panic()
    ccs = [(m.channel, m.control) for m in out.messages()]
    assert len(ccs) == 32 and (15, 123) in ccs and (0, 120) in ccs


def test_port_loss_forgets_notes_and_restore_resets_channels():
    clock = ManualClock(0)
    out = Recorder(clock)
    sched = Scheduler(out, clock=clock)
    sched.schedule_many([(0, on(60, ch=3)), (5, off(60, ch=3))])
    sched.pump()
    sched.port_lost("synth")
    assert sched.pending() == 0 and sched.sounding() == set()
    sched.port_restored("synth")
    assert (out.messages()[-1].type, out.messages()[-1].channel, out.messages()[-1].control) == ("control_change", 3, 123)


def test_close_silences_and_later_scheduling_is_ignored():
    out = Recorder()
    sched = Scheduler(out).start()
    sched.schedule(time.monotonic_ns(), on(70))
    time.sleep(0.05)
    sched.close()
    sched.schedule(time.monotonic_ns(), on(71))
    types = [m.type for m in out.messages()]
    assert types == ["note_on", "note_off", "control_change"]


@pytest.mark.realtime
def test_thread_sends_at_absolute_deadlines_without_drift(wallclock):
    def run():
        out = Recorder()
        errors = []
        sched = Scheduler(out, on_sent=lambda d, s, m: errors.append(s - d)).start()
        t0 = time.monotonic_ns() + 20_000_000
        sched.schedule_many([(t0 + k * 5_000_000, on(60 + k % 10, vel=1 + k % 100)) for k in range(100)])
        sched.schedule(t0 - 5_000_000, off(1))  # earlier than the head: wakes the thread
        time.sleep(0.6)
        sched.close()
        return out, sorted(errors)

    def content(result, _missed):
        out, errors = result
        sent = [(m.type, m.note) for _, m in out.sent if m.type in ("note_on", "note_off")]
        want = [("note_off", 1)] + [("note_on", 60 + k % 10) for k in range(100)]
        if len(errors) != 101 or sent[:101] != want:
            return f"sent {len(errors)} messages in the order {sent[:4]}..., not the 101 scheduled in order"
        if errors[0] < 0:
            return f"a message left {-errors[0]} ns before its deadline"
        return None

    def timing(result):
        out, errors = result
        if errors[98] >= 2_000_000:  # sub-ms typical on an idle machine
            return f"the 99th of 101 messages left {errors[98] / 1e6:.2f} ms after its deadline (limit 2 ms)"
        sent_times = [t for t, m in out.sent if m.type == "note_on"]
        drift = abs((sent_times[-1] - sent_times[0]) - 99 * 5_000_000)
        return None if drift < 2_000_000 else f"100 notes 5 ms apart spanned {drift / 1e6:.2f} ms too much or little"

    wallclock.judge(run, content, timing)


def test_an_earlier_message_scheduled_while_waiting_goes_first():
    out = Recorder()
    sched = Scheduler(out).start()
    now = time.monotonic_ns()
    sched.schedule(now + 200_000_000, on(80))
    time.sleep(0.02)
    sched.schedule(now + 30_000_000, on(81))
    time.sleep(0.3)
    sched.close()
    assert [m.note for m in out.messages()[:2]] == [81, 80]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 1000), st.integers(0, 15), st.integers(0, 127), st.booleans(),
                          st.sampled_from(["pump", "flush", "none"])), max_size=80))
def test_no_hung_notes_after_any_sequence_of_operations(ops):
    clock = ManualClock(0)
    out = Recorder(clock)
    sched = Scheduler(out, clock=clock)
    rng = random.Random(len(ops))
    for dt, ch, note, is_on, op in ops:
        t = clock.now_ns() + dt
        sched.schedule(t, on(note, ch) if is_on else off(note, ch))
        sched.schedule(t + rng.randint(0, 500), off(note, ch))
        clock.advance(rng.randint(0, 300))
        if op == "pump":
            sched.pump()
        elif op == "flush":
            sched.flush()
    sched.close()
    sounding = sounding_after(out.messages())
    assert all(v <= 0 for v in sounding.values())


def sounding_after(messages):
    counts = {}
    for m in messages:
        key = (m.channel, getattr(m, "note", None))
        if m.type == "note_on" and m.velocity > 0:
            counts[key] = counts.get(key, 0) + 1
        elif m.type in ("note_on", "note_off"):
            counts[key] = max(counts.get(key, 0) - 1, 0)
        elif m.type == "control_change" and m.control == 123:
            for k in list(counts):
                if k[0] == m.channel:
                    counts[k] = 0
    return counts


class TimedRecorder(Recorder):
    """An output that plays messages at their deadlines itself (as the built-in synth does), here recording
    (handed-over time, deadline, message); ``cancel`` drops what it holds for later."""

    lead_ns = 100

    def send_at(self, deadline_ns, message):
        with self.lock:
            self.sent.append((self.clock.now_ns(), deadline_ns, message))

    def cancel(self):
        with self.lock:
            now = self.clock.now_ns()
            self.cancelled = [s for s in self.sent if len(s) == 3 and s[1] > now]
            self.sent = [s for s in self.sent if not (len(s) == 3 and s[1] > now)]

    def pending(self):
        now = self.clock.now_ns()
        return sum(1 for s in self.sent if len(s) == 3 and s[1] > now)

    def messages(self):
        return [s[-1] for s in self.sent]


def test_a_timed_output_gets_each_message_lead_ns_early_with_its_deadline_and_flush_cancels_it():
    clock = ManualClock(0)
    out = TimedRecorder(clock)
    sched = Scheduler(out, clock=clock)
    sched.schedule_many([(300, on(60)), (500, off(60)), (1000, on(62))])
    clock.advance(199)
    assert sched.pump() == 0
    clock.advance(1)
    assert sched.pump() == 1 and out.sent == [(200, 300, on(60))]  # handed over 100 ns early, with its time
    clock.advance(200)
    assert sched.pump() == 1 and out.sent[-1] == (400, 500, off(60))
    assert sched.pending() == 1 + 1  # one queued here, one held by the output for later
    sched.schedule(700, on(64))
    clock.advance(200)  # 600: on(64) handed over, due at 700
    assert sched.pump() == 1
    sched.flush()  # stop: the output drops what it holds, and the sounding note is ended now
    assert [m for _, _, m in out.cancelled] == [on(64)]
    assert sched.pending() == 0
    assert [m.type for m in out.messages()[-2:]] == ["note_off", "control_change"]  # note-off 64, CC 123
