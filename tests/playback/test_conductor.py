"""The Conductor without ports: the three stages of perform, time stamps, live voicing, the adaptive
interval, the transport in real time into a recording output, observers, MTC and clock masters."""

from __future__ import annotations

import random
import threading
import time
from fractions import Fraction

import mido
import pytest

from lsys_studio.errors import UsageError
from lsys_studio.export.midifile import resolve_overlaps
from lsys_studio.midi.clock import ClockFollower
from lsys_studio.midi.mtc import ChaseState, MtcChaser, MtcGenerator
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.music.events import Note
from lsys_studio.playback.buffer import Buffer, LiveVoicing
from lsys_studio.playback.conductor import AdaptiveInterval, Conductor, Status
from lsys_studio.playback.tevents import END, START, Timed
from lsys_studio.timing.smpte import FrameRate, Timecode

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

FAST = "set bpm = 960; set steps = 20;\naxiom: C D E;\nC -> D : 1/2; C -> E : 1/2;\nD -> E; E -> F; F -> G; G -> C;\n"


def ons(messages):
    return [m for m in messages if m.type == "note_on" and m.velocity]


class Events:
    """An observer that keeps (monotonic ns, kind, payload)."""

    def __init__(self) -> None:
        self.got: list[tuple[int, str, object]] = []
        self.changed = threading.Event()

    def notify(self, kind, payload) -> None:
        self.got.append((time.monotonic_ns(), kind, payload))
        self.changed.set()

    def of(self, kind):
        return [p for _, k, p in self.got if k == kind]

    def wait_for(self, kind, value=None, timeout=5.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(k == kind and (value is None or p == value) for _, k, p in list(self.got)):
                return True
            self.changed.wait(0.01)
            self.changed.clear()
        return False


def test_perform_develops_an_interval_and_stamps_each_message_with_its_deadline(live):
    c = Conductor(live.development(live.GRAMMARS / "default.lsys"))  # 120 bpm: a quarter note is 0.5 s
    seen = []
    c.sinks.append(seen.append)
    buffer = c.perform(0, 2, real_s=1, at_ns=10**9)  # two seconds of music in one real second
    assert seen == [buffer] and (buffer.start_s, buffer.end_s) == (0, 2)
    starts = [i for i in buffer.items if i.kind == START and isinstance(i.event, Note)]
    assert [i.event.pitch for i in starts] == [60, 64, 60, 67]  # C E C G: mu_0 .. mu_2 of (11.2)
    on = [s for s in buffer.messages if s.message.type == "note_on"]
    assert [s.deadline_ns for s in on] == [10**9 + k * 250_000_000 for k in range(4)]
    off = [s for s in buffer.messages if s.message.type == "note_off"]
    assert [s.seconds for s in off] == [0.5, 1.0, 1.5]  # the fourth note ends in the next interval
    later = c.perform(2, 1)
    assert all(s.deadline_ns is None for s in later.messages) and later.messages[0].message.type == "note_off"


def test_live_voicing_retriggers_a_key_played_again_like_the_midi_file():
    notes = [Note(0, 2, 60), Note(1, 2, 60), Note(1, 1, 60, velocity=90), Note(4, 1, 62)]
    items = []
    for n in notes:
        items += [Timed(n.start_beats, n, None, START), Timed(n.end_beats, n, None, END)]
    buffer = Buffer(Fraction(0), Fraction(10), items=sorted(items, key=Timed.order.fget))
    got = [(s.seconds, s.message.type, s.message.note) for s in LiveVoicing().messages(buffer)]
    expected = []
    for on, off, n in resolve_overlaps(notes, ppq=1):
        expected += [(on, "note_on", n.pitch), (off, "note_off", n.pitch)]
    assert got == sorted(expected, key=lambda r: (r[0], r[1] == "note_on"))
    assert got[:4] == [(0, "note_on", 60), (1, "note_off", 60), (1, "note_on", 60), (3, "note_off", 60)]


def test_the_adaptive_interval_widens_with_delta_reverts_and_knows_its_limits():
    a = AdaptiveInterval(Fraction(1, 25), Fraction(1, 200), Fraction(1, 5), gain=2)
    assert a.update(Fraction(1, 100)) == Fraction(1, 25)  # computation fits: unchanged
    assert a.update(Fraction(1, 20)) == Fraction(1, 25) + 2 * Fraction(1, 100)  # delta -10 ms: 20 ms wider
    assert a.delta == Fraction(-1, 100) and not a.saturated
    assert a.update(Fraction(1, 40)) == Fraction(3, 50)  # delta 35 ms is not more than the 40 ms target
    assert a.update(Fraction(1, 1000)) == Fraction(1, 25)  # delta 59 ms > 40 ms: back to the previous value
    for _ in range(10):
        a.update(1)
    assert a.current == Fraction(1, 5) and a.saturated  # at its maximum, and still too slow
    a.desired(Fraction(1, 1000))
    assert a.current == Fraction(1, 200)  # the minimum
    with pytest.raises(UsageError, match="interval limits"):
        AdaptiveInterval(1, 2, 1)


def test_a_development_too_heavy_for_real_time_widens_the_interval_and_says_so(live):
    # (8.3) grows like Fibonacci's rabbits: 200,000 notes by beat 24, at 8 beats a second (9.6.1.7)
    dev = live.development(live.GRAMMARS / "timed_8_3.lsys", beats=24)
    c = Conductor(dev, interval_s=Fraction(1, 50), max_interval_s=Fraction(1, 10))
    seen = Events()
    c.add_observer(seen)
    c.set_tempo(480)
    c.play()
    assert c.wait(240)  # 3 s of music; its development takes much longer than that on a busy machine
    c.close()
    intervals = seen.of("interval")
    assert intervals and max(intervals) == pytest.approx(0.1) and any(0.02 < i < 0.1 for i in intervals)
    warnings = seen.of("warning")
    assert len(warnings) >= 1 and "cannot keep real time" in warnings[0]
    assert c.realtime_lost > 0 and seen.of("end") == [24.0]


def play_fast(c: Conductor, rec, seen: Events) -> None:
    c.add_observer(seen)
    c.play()
    assert c.wait(10)
    assert c.drained(5)
    time.sleep(0.05)


def test_playing_to_the_end_sends_the_offline_render_on_time(live):
    reference = live.offline(FAST)
    rec, seen, sent = live.Recorder(), Events(), []
    scheduler = Scheduler(rec, on_sent=lambda deadline, _sent, message: sent.append((deadline, message))).start()
    c = Conductor(live.development(FAST), output=scheduler)
    began = time.monotonic_ns()
    play_fast(c, rec, seen)
    c.close()
    got = [(t, m) for t, m in sent if m.type == "note_on" and m.velocity]
    assert [m.note for _, m in got] == [n.pitch for n in reference.notes()]
    t0 = got[0][0]
    errors = [abs(t - t0 - reference.seconds_at(n.start_beats) * 1e9)
              for (t, _), n in zip(got, reference.notes(), strict=True)]
    assert max(errors) <= 1  # deadlines to the nanosecond: absolute, never summed
    assert 0.09e9 < t0 - began < 0.5e9  # the first note sounds one lookahead (0.1 s) after play
    assert live.sounding(rec.messages()) == 0
    assert seen.of("state") == ["playing", "stopped"] and seen.of("end") == [reference.end_beats]
    assert c.status == Status("stopped", reference.end_beats, pytest.approx(reference.end_seconds), c.status.load)


def test_pause_resumes_where_it_was_heard_and_stop_goes_back_to_the_start(live):
    reference = live.offline(FAST)
    rec, seen = live.Recorder(), Events()
    c = Conductor(live.development(FAST), output=rec)
    c.add_observer(seen)
    c.play()
    time.sleep(0.5)
    c.pause()
    c.sync()
    paused = c.status
    assert paused.state == "stopped" and 0.3 < paused.position_seconds < 0.6
    heard = ons(rec.messages())
    assert live.sounding(rec.messages()) == 0
    rec.got.clear()
    c.play()
    time.sleep(0.3)
    c.stop()
    c.sync()
    resumed = ons(rec.messages())
    pitches = [n.pitch for n in reference.notes()]
    assert [m.note for m in heard + resumed] == pitches[:len(heard) + len(resumed)]  # nothing lost or doubled
    assert c.status.position_beats == 0 and live.sounding(rec.messages()) == 0
    c.close()


def test_locate_while_playing_continues_from_the_new_place(live):
    reference = live.offline(FAST)
    rec = live.Recorder()
    c = Conductor(live.development(FAST), output=rec)
    c.play()
    time.sleep(0.2)
    c.locate(40)
    c.sync()
    rec.got.clear()
    time.sleep(0.4)
    c.close()
    after = [m.note for m in ons(rec.messages())]
    expected = [n.pitch for n in reference.notes() if n.start_beats >= 40]
    assert len(after) > 3 and after == expected[:len(after)]


def test_a_range_plays_from_its_start_to_its_end_and_step_plays_one_beat(live):
    reference = live.offline(FAST)
    rec, seen = live.Recorder(), Events()
    c = Conductor(live.development(FAST), output=rec)
    c.add_observer(seen)
    c.set_range(4, 8)
    c.play()
    assert c.wait(5) and c.drained(5)
    time.sleep(0.05)
    assert [m.note for m in ons(rec.messages())] == [n.pitch for n in reference.notes() if 4 <= n.start_beats < 8]
    assert seen.of("end") == [8.0]
    rec.got.clear()
    c.locate(20)
    c.step()
    c.sync()
    assert c.drained(5)
    time.sleep(0.05)
    assert [m.note for m in ons(rec.messages())] == [n.pitch for n in reference.notes() if 20 <= n.start_beats < 21]
    assert c.status.state == "stopped" and c.status.position_beats == 21 and live.sounding(rec.messages()) == 0
    c.close()


def test_switching_to_free_run_while_playing_plays_the_rest_at_once(live):
    reference = live.offline(FAST)
    rec, seen = live.Recorder(), Events()
    c = Conductor(live.development(FAST), output=rec)
    c.add_observer(seen)
    c.play()
    time.sleep(0.3)
    c.set_sync("free")
    assert c.wait(5) and c.drained(5)
    time.sleep(0.05)
    assert c.status.position_beats == reference.end_beats and c.status.state == "stopped"
    assert seen.of("state") == ["playing", "stopped"]
    # what was queued ahead of the switch is dropped and played again from what had been heard
    assert [m.note for m in ons(rec.messages())] == [n.pitch for n in reference.notes()]
    assert live.sounding(rec.messages()) == 0
    c.close()


def test_five_hundred_random_transport_operations_leave_no_note_sounding(live):
    rng = random.Random(500)
    rec = live.Recorder()
    c = Conductor(live.development(FAST), output=rec)
    operations = [c.play, c.pause, c.stop, c.rewind, c.step, lambda: c.locate(rng.uniform(0, 100)),
                  lambda: c.set_sync(rng.choice(("internal", "free", "internal"))), c.play, c.play]
    for _ in range(500):
        rng.choice(operations)()
        time.sleep(rng.random() * 0.01)
    assert c.sync(10)
    c.close()
    assert live.sounding(rec.messages()) == 0
    assert len(ons(rec.messages())) > 100


def test_close_while_playing_silences_every_note(live):
    rec = live.Recorder()
    c = Conductor(live.development("set bpm = 60; set steps = 0;\naxiom: WN (C E G);\n"), output=rec)
    c.play()
    time.sleep(0.3)
    assert len(ons(rec.messages())) == 3
    c.close()
    assert live.sounding(rec.messages()) == 0
    types = [m.type for m in rec.messages()]
    after = rec.messages()[types.index("note_off"):]
    assert sorted(m.note for m in after[:3]) == [60, 64, 67] and {m.type for m in after[:3]} == {"note_off"}
    assert after[3:] and all(m.type == "control_change" and m.control == 123 for m in after[3:])


def test_a_failing_observer_does_not_stop_the_music(live, capsys):
    rec = live.Recorder()
    c = Conductor(live.development(FAST), output=rec)

    def broken(kind, payload):
        raise RuntimeError("a front end fell over")

    c.add_observer(broken)
    c.play()
    assert c.wait(10) and c.drained(5)
    c.close()
    assert len(ons(rec.messages())) == len(live.offline(FAST).notes())
    assert "a front end fell over" in capsys.readouterr().err


def test_bad_sync_requests_are_refused_with_reasons(live):
    c = Conductor(live.development(FAST), mtc_out=live.Recorder(), clock_out=live.Recorder())
    with pytest.raises(UsageError, match="sync source must be one of internal, mtc, clock, link, free"):
        c.set_sync("smpte")
    with pytest.raises(UsageError, match="MTC out runs on the internal clock: cannot send it with sync 'mtc'"):
        c.set_sync("mtc")
    c.close()
    c = Conductor(live.development(FAST), clock_out=live.Recorder())
    with pytest.raises(UsageError, match="cannot follow MIDI clock while sending it"):
        c.set_sync("clock")
    c.close()


def test_mtc_and_clock_out_follow_the_transport(live):
    mtc, clock, notes = live.Recorder(), live.Recorder(), live.Recorder()
    # a follower reads the messages at their deadlines (send times jitter on a busy machine)
    mtc_times, clock_times = [], []
    mtc_out = Scheduler(mtc, on_sent=lambda deadline, _sent, message: mtc_times.append((deadline, message)))
    clock_out = Scheduler(clock, on_sent=lambda deadline, _sent, message: clock_times.append((deadline, message)))
    c = Conductor(live.development(FAST), output=notes, mtc_out=mtc_out.start(), clock_out=clock_out.start(),
                  start_timecode="01:00:00:00", mtc_rate="25")
    c.play()
    time.sleep(0.8)
    c.pause()
    c.sync()
    stopped_at = c.status.position_seconds
    time.sleep(0.05)
    c.close()
    sent = [bytes(m.bytes()) for m in mtc.messages()]
    start = Timecode(1, 0, 0, 0, rate=FrameRate.FPS_25)
    generator = MtcGenerator(FrameRate.FPS_25)
    assert sent[0] == generator.full_frame(start)
    quarters = [data for _, data in generator.quarter_frames(start, 0, count=len(sent) - 2)]
    assert sent[1:-1] == quarters and len(quarters) > 60  # 100 a second
    assert sent[-1] == generator.full_frame(Timecode.from_seconds(3600 + stopped_at, FrameRate.FPS_25))
    chaser = MtcChaser()  # what a DAW following us would read
    for t, m in mtc_times[:-1]:
        chaser.feed(bytes(m.bytes()), t)
    state, seconds, _ = chaser.position(mtc_times[-2][0])
    assert state is ChaseState.LOCKED and seconds == pytest.approx(3600 + stopped_at, abs=0.04)  # a frame
    follower = ClockFollower()
    for t, m in clock_times:
        follower.feed(bytes(m.bytes()), t)
    kinds = [m.type for m in clock.messages()]
    assert kinds[0] == "start" and kinds[-1] == "stop" and set(kinds[1:-1]) == {"clock"}
    assert follower.position() == ("stopped", pytest.approx(960 / 60 * stopped_at, abs=0.1),
                                   pytest.approx(960, rel=0.001))


def test_a_locate_while_stopped_tells_the_followers_where(live):
    mtc, clock = live.Recorder(), live.Recorder()
    c = Conductor(live.development(FAST), mtc_out=mtc, clock_out=clock, start_timecode="00:59:58:00")
    c.locate(32)  # 2 s at 960 bpm
    c.sync()
    time.sleep(0.05)
    c.close()
    assert bytes(mtc.messages()[0].bytes()) == MtcGenerator().full_frame(Timecode(1, 0, 0, 0))
    assert clock.messages()[0] == mido.Message("songpos", pos=128)
