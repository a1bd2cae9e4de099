"""Real JACK MIDI: the scheduler into a receiver process, port loss, and MTC chase of a "DAW" process.

Nothing is mocked: a dummy-driver JACK server (fixture ``jack_server``), separate processes with their own
JACK clients (``jack_peer.py``), and LSys Studio's ports, scheduler and chaser on the other side.
"""

from __future__ import annotations

import bisect
import random
import time

import mido
import pytest
from support.jack_fixtures import NotJudged, receiver_judged

from lsys_studio.devices.midi_ports import MidiInput, MidiOutput, MidiPortError, list_ports
from lsys_studio.midi.clock import ClockFollower, ClockGenerator
from lsys_studio.midi.mtc import ChaseState, MtcGenerator
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.timing.smpte import FrameRate, parse_timecode
from lsys_studio.timing.tempo import TempoMap

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def test_ports_are_listed_and_resolved_by_a_unique_part(jack_server, jack_peers):
    jp = jack_peers
    with jp.peer("receive", "lsys-list"):
        assert "lsys-list:in" in list_ports("output")
        with MidiOutput("list:in") as out:
            assert out.name == "lsys-list:in" and out.connected
        with pytest.raises(MidiPortError, match="(?s)no MIDI output port matches 'nowhere'.*lsys-list:in"):
            MidiOutput("nowhere")


def test_virtual_port_is_named_lsys_studio(jack_server):
    with MidiOutput(virtual=True) as out:
        assert "LSys Studio:LSys Studio" in list_ports("input")
        assert out.send(mido.Message("clock"))


def play_eight_bars(jp, sent_log):
    rng = random.Random(7)
    with jp.peer("receive", "lsys-recv") as proc:
        out = sent_log(MidiOutput("lsys-recv:in"))
        sched = Scheduler(out).start()
        t0 = time.monotonic_ns() + 300_000_000
        plan = []
        for k in range(160):  # 8 bars of 16ths at 120 bpm, with two-note chords every beat
            start = t0 + k * 125_000_000 // 8
            length = rng.choice([40, 60, 90]) * 1_000_000
            notes = [60 + k % 12] + ([67 + k % 5] if k % 4 == 0 else [])
            for note in notes:
                plan.append((start, mido.Message("note_on", channel=k % 3, note=note, velocity=64 + k % 60)))
                plan.append((start + length, mido.Message("note_off", channel=k % 3, note=note)))
        sched.schedule_many(plan)
        time.sleep((plan[-1][0] - time.monotonic_ns()) / 1e9 + 0.3)
        sched.close()
        out.close()
        return plan, jp.finish(proc), out.sent


def test_scheduled_notes_arrive_in_order_on_time_and_all_end(jack_server, jack_peers, realtime, sent_log):
    def notes_of(pairs):
        return [(t, m) for t, m in pairs if m.type in ("note_on", "note_off")]

    def content(result, missed):
        plan, received, sent = result
        want = [m.bytes() for _, m in sorted(plan, key=lambda p: p[0])]  # stable: equal deadlines keep their order
        if [m.bytes() for _, m in notes_of(sent)] != want:
            return "the scheduler did not send the plan's notes in deadline order"
        if not all(m.type == "control_change" and m.control == 123 for _, m in sent[len(want):]):
            return "the scheduler's close did not end with all-notes-off"
        got = [(t, mido.Message.from_bytes(bytes.fromhex(h))) for t, h in received]
        if not missed and [m.bytes() for m in (m for _, m in got)] != [m.bytes() for _, m in sent]:
            return "JACK kept time, yet the receiver did not get exactly what was sent"
        return None

    def timing(result):
        plan, received, _sent = result
        expected = sorted(plan, key=lambda p: p[0])
        notes = notes_of((t, mido.Message.from_bytes(bytes.fromhex(h))) for t, h in received)
        errors = [t - d for (t, _), (d, _) in zip(notes, expected, strict=True)]
        p99 = percentile(errors, 0.99)
        if p99 > jack_server.period_seconds * 1e9 + 1_000_000 or min(errors) <= -500_000:
            return f"p99 {p99} ns late, earliest {min(errors)} ns"
        return None

    realtime.judge(lambda: play_eight_bars(jack_peers, sent_log), content, timing, tries=4)


def play_and_flush_at_random(jp):
    rng = random.Random(11)
    with jp.peer("receive", "lsys-chaos") as proc:
        out = MidiOutput("lsys-chaos:in")
        sched = Scheduler(out).start()
        for _ in range(500):
            now = time.monotonic_ns()
            burst = []
            for _ in range(rng.randint(0, 6)):
                start = now + rng.randint(0, 20_000_000)
                ch, note = rng.randint(0, 15), rng.randint(30, 90)
                burst += [(start, mido.Message("note_on", channel=ch, note=note, velocity=90)),
                          (start + rng.randint(1_000_000, 60_000_000), mido.Message("note_off", channel=ch, note=note))]
            sched.schedule_many(burst)
            time.sleep(rng.random() * 0.01)
            if rng.random() < 0.5:
                sched.flush()  # stop / pause / locate
        sched.close()
        out.close()
        return jp.finish(proc)


def test_no_sounding_note_after_random_flushes_during_playback(jack_peers, attempt_cleanly):
    received, missed = attempt_cleanly(lambda: play_and_flush_at_random(jack_peers))
    sounding: dict[tuple[int, int], int] = {}  # what a synthesiser at the receiver would still play
    for _, h in received:
        m = mido.Message.from_bytes(bytes.fromhex(h))
        if m.type == "note_on" and m.velocity:
            sounding[(m.channel, m.note)] = sounding.get((m.channel, m.note), 0) + 1
        elif m.type in ("note_on", "note_off"):
            sounding[(m.channel, m.note)] = max(0, sounding.get((m.channel, m.note), 0) - 1)
        elif m.type == "control_change" and m.control == 123:
            sounding = {key: n for key, n in sounding.items() if key[0] != m.channel}
    assert sum(sounding.values()) == 0, f"{missed} JACK cycles missed"
    assert len(received) > 500


def test_lost_port_is_reported_and_reopened_when_it_returns(jack_server, jack_peers, request):
    jp = jack_peers
    events: list[str] = []
    before = jack_server.xruns()
    with jp.peer("receive", "lsys-flaky") as first:
        out = MidiOutput("lsys-flaky:in", watch_interval_s=0.05,
                         on_lost=lambda n: events.append("lost"), on_restored=lambda n: events.append("restored"))
        assert out.send(mido.Message("note_on", note=60))
        assert out.send(mido.Message("note_off", note=60))
        first.stdin.close()
        first.wait(10)
    deadline = time.monotonic() + 5
    while "lost" not in events and time.monotonic() < deadline:
        time.sleep(0.02)
    assert events == ["lost"] and not out.connected
    assert out.send(mido.Message("note_on", note=61)) is False  # dropped, not raised
    with jp.peer("receive", "lsys-flaky") as second:
        deadline = time.monotonic() + 5
        while "restored" not in events and time.monotonic() < deadline:
            time.sleep(0.02)
        assert events == ["lost", "restored"] and out.connected
        time.sleep(0.1)
        assert out.send(mido.Message("note_on", note=62))
        assert out.send(mido.Message("note_off", note=62))
        time.sleep(0.1)
        out.close()
        received = jp.finish(second)
    if receiver_judged(request.node.nodeid, jack_server.xruns() - before, "the two messages after the return"):
        assert [h for _, h in received] == ["903e40", "803e40"]


class Expected:
    """Where the DAW's timecode was at any monotonic time, from the times its quarter-frames were sent."""

    def __init__(self, sent, start_tc, rate, first, count):
        self.times = [t for t, _ in sent[first:first + count]]
        self.base = parse_timecode(start_tc, rate).to_seconds()
        self.quarter = 1 / (4 * float(rate.fps))

    def seconds(self, t):
        i = min(max(bisect.bisect_right(self.times, t) - 1, 0), len(self.times) - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        return float(self.base) + (i + (t - t0) / (t1 - t0)) * self.quarter


@pytest.mark.parametrize("rate_label,start,jump", [("25", "01:00:00:00", "01:02:00:00"),
                                                    ("29.97df", "01:00:00;00", "01:02:00;02")])
def test_chases_a_daw_lock_jump_freewheel_stop(jack_peers, realtime, rate_label, start, jump):
    rate = FrameRate.parse(rate_label)
    frame_ns = 1e9 / float(rate.fps)
    plan = [{"tc": start, "rate": rate_label, "seconds": 3.0}, {"tc": jump, "rate": rate_label, "seconds": 2.0}]

    def content(result, missed):
        """What the chaser made of the timecode, whatever JACK's timing: it locked, relocated once at the jump,
        and stopped after the timecode stopped. (Seeing the short free-wheel in between needs samples taken on
        time, so it is judged with the timing.)"""
        relocations, samples, report = result
        end = report["sent"][-1][0]
        states = [st for t, st, _ in samples]
        after = [st for t, st, _ in samples if t > end]
        if len(relocations) != 2:
            problem = f"{len(relocations)} relocations, not 2 (the start and the jump)"
        elif ChaseState.LOCKED not in states:
            problem = "never locked"
        elif not after or after[-1] is not ChaseState.STOPPED:
            problem = f"after the timecode stopped: {sorted(set(after), key=str)}, never stopped"
        else:
            return None
        # the timecode comes in over JACK: quarter-frames lost in a missed cycle are a gap in the DAW's timecode
        return NotJudged(f"the timecode may have lost quarter-frames: {problem}") if missed else problem

    def timing(result):
        relocations, samples, report = result
        starts, sent = report["starts_ns"], report["sent"]
        n1 = round(3.0 * 4 * float(rate.fps))
        first, second = Expected(sent, start, rate, 0, n1), Expected(sent, jump, rate, n1, len(sent) - n1)
        # lock: on the eighth quarter-frame, within 2 frames + 1 quarter-frame of the first set's start
        if relocations[0] - starts[0] > 2.25 * frame_ns:
            return f"locked {(relocations[0] - starts[0]) / 1e6:.1f} ms after the timecode began"
        # tracking the first segment, after a second of settling, to within about a JACK period
        errs = [abs(s - first.seconds(t)) for t, st, s in samples if starts[0] + 1e9 < t < starts[1] - 1e7]
        if not errs or max(errs) >= 0.002:
            return f"tracking the first segment: error {max(errs, default=0):.4f} s"
        if not all(st is ChaseState.LOCKED for t, st, _ in samples if starts[0] + 1e8 < t < starts[1]):
            return "lost the lock during the first segment"
        # the jump: relocated within 2 frames + 1 quarter-frame, then following the new timecode
        if relocations[1] - starts[1] > 2.25 * frame_ns:
            return f"relocated {(relocations[1] - starts[1]) / 1e6:.1f} ms after the jump"
        errs = [abs(s - second.seconds(t)) for t, st, s in samples if starts[1] + 3e8 < t < sent[-1][0]]
        if not errs or max(errs) >= 0.003:
            return f"tracking after the jump: error {max(errs, default=0):.4f} s"
        # timecode stops: free-wheel about 8 frames, then stopped
        end = sent[-1][0]
        after = [(t - end, st) for t, st, _ in samples if t > end]
        if not any(st is ChaseState.FREEWHEELING for dt, st in after if dt < 8 * frame_ns):
            return "did not free-wheel right after the timecode stopped"
        if not all(st is ChaseState.STOPPED for dt, st in after if dt > 8 * frame_ns + 4 * frame_ns):
            return "still running 12 frames after the timecode stopped"
        return None

    realtime.judge(lambda: jack_peers.chase_daw(f"daw-{rate_label}", plan), content, timing, tries=4)


def test_mtc_master_output_matches_an_independent_encoder(jack_peers, attempt_cleanly, request):
    jp = jack_peers  # its encoder (the DAW's) is written apart from lsys_studio.midi
    import timecode as pypi_timecode

    gen = MtcGenerator(FrameRate.FPS_2997_DF)
    start = parse_timecode("00:00:59;20")

    def send_timecode():
        with jp.peer("receive", "lsys-master") as proc:
            out = MidiOutput("lsys-master:in")
            sched = Scheduler(out).start()
            t0 = time.monotonic_ns() + 200_000_000
            sched.schedule(t0 - 1_000_000, gen.full_frame(start))
            sched.schedule_many(gen.quarter_frames(start, t0, count=80))  # across the drop at 00:01:00
            time.sleep(0.2 + 80 / 119.88 + 0.8)  # all 80 sent and through JACK before closing
            sched.close()
            out.close()
            return jp.finish(proc)

    received, missed = attempt_cleanly(send_timecode)
    got = [bytes.fromhex(h) for _, h in received]
    tc = pypi_timecode.Timecode("29.97", "00:00:59;20")
    expected = [jp.full_frame(tc, "29.97df")]
    expected += [jp.quarter_frame(k % 8, tc + 2 * (k // 8), "29.97df") for k in range(80)]
    # what LSys Studio sends, always: its generator's messages against the independent encoder
    sent = [gen.full_frame(start)] + [m for _, m in gen.quarter_frames(start, 0, count=80)]
    assert [bytes(m) for m in sent] == expected
    if receiver_judged(request.node.nodeid, missed, "the timecode received"):
        assert got == expected
        times = [t for t, _ in received[1:]]
        assert abs((times[-1] - times[0]) - 79 * 1e9 * 1001 / 120000) < 2e6


def play_clock():
    follower = ClockFollower()
    with MidiOutput(virtual=True, client_name="lsys-clock") as out, \
            MidiInput("lsys-clock:", callback=follower.feed) as _port:
        sched = Scheduler(out).start()
        t0 = time.monotonic_ns() + 100_000_000
        sched.schedule_many(ClockGenerator(TempoMap([(0, 132)])).play(2, t0, 6))
        time.sleep(0.1 + 4 * 60 / 132 + 0.1)
        sched.schedule(0, ClockGenerator.stop())
        time.sleep(0.05)
        sched.close()
    return follower.position()


def test_midi_clock_round_trip_through_jack(attempt_cleanly, request):
    position, missed = attempt_cleanly(play_clock)
    if receiver_judged(request.node.nodeid, missed, "the clock followed through JACK"):
        assert position == ("stopped", 6.0, pytest.approx(132, rel=0.003))
