"""The frame-accurate JACK output on a real JACK server, into a separate receiver process.

Nothing is mocked: the dummy-driver server (``jack_server``), the receiver of ``jack_peer.py`` (stamps
from frame offsets), and LSys Studio's scheduler and :class:`JackMidiOutput`. Content and order are
checked exactly; timing is judged only when no JACK client missed a cycle (``realtime.judge``).
"""

from __future__ import annotations

import random
import time

import mido
import pytest
from support.jack_fixtures import receiver_judged

from lsys_studio.devices.jack_output import JackMidiOutput, open_midi_output
from lsys_studio.devices.midi_ports import MidiOutput, MidiPortError
from lsys_studio.midi.scheduler import Scheduler

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def play(jp, name, make_plan):
    """Play ``make_plan()`` (made once the receiver and our port are up) into a receiver; (plan, received)."""
    with jp.peer("receive", name) as proc:
        out = JackMidiOutput(f"{name}:in")
        sched = Scheduler(out).start()
        plan = make_plan()
        sched.schedule_many(plan)
        time.sleep(max(0.0, (max(t for t, _ in plan) - time.monotonic_ns()) / 1e9) + 0.3)
        sched.close()
        out.close()
        return plan, jp.finish(proc)


def eight_bars():
    rng = random.Random(7)
    t0 = time.monotonic_ns() + 300_000_000
    plan = []
    for k in range(160):  # 8 bars of 16ths at 120 bpm, two-note chords every beat, odd offsets in the period
        start = t0 + k * 125_000_000 // 8 + rng.randint(0, 1_333_333)
        length = rng.choice([40, 60, 90]) * 1_000_000 + rng.randint(0, 999_999)
        notes = [60 + k % 12] + ([67 + k % 5] if k % 4 == 0 else [])
        for note in notes:
            plan.append((start, mido.Message("note_on", channel=k % 3, note=note, velocity=64 + k % 60)))
            plan.append((start + length, mido.Message("note_off", channel=k % 3, note=note)))
    return plan


def test_each_message_arrives_at_its_frame_in_order(jack_server, jack_peers, realtime):
    frame_ns = 1e9 / jack_server.sample_rate

    def content(result, missed):
        plan, received = result
        expected = sorted(plan, key=lambda p: p[0])  # stable: equal deadlines keep their order
        got = [(t, mido.Message.from_bytes(bytes.fromhex(h))) for t, h in received]
        notes = [m.bytes() for _, m in got if m.type in ("note_on", "note_off")]
        if missed == 0 and notes != [m.bytes() for _, m in expected]:
            return "the notes received differ from those sent, or their order"
        if missed and not set(map(tuple, notes)) <= {tuple(m.bytes()) for _, m in expected}:
            return "a message arrived that was never sent"
        rest = got[len(notes):]
        if missed == 0 and not all(m.type == "control_change" and m.control == 123 for _, m in rest):
            return "something other than all-notes-off after the notes"
        return None

    def timing(result):
        plan, received = result
        expected = sorted(plan, key=lambda p: p[0])
        got = [(t, mido.Message.from_bytes(bytes.fromhex(h))) for t, h in received]
        notes = [(t, m) for t, m in got if m.type in ("note_on", "note_off")]
        errors = [abs(t - d) for (t, _), (d, _) in zip(notes, expected, strict=True)]
        if percentile(errors, 0.99) > 100_000 or max(errors) > 200_000 or percentile(errors, 0.5) > 2 * frame_ns:
            return f"p50 {percentile(errors, 0.5)} ns, p99 {percentile(errors, 0.99)} ns, max {max(errors)} ns"
        return None

    realtime.judge(lambda: play(jack_peers, "lsys-frames", eight_bars), content, timing)


def test_many_messages_in_one_period_keep_their_order(jack_server, jack_peers, realtime):
    """301 messages inside one period, more than a JACK MIDI buffer holds: they spill into the next cycles,
    in order. (It once failed after missed cycles: a receiver run twice for one cycle recorded the same buffer
    twice, which read as a reordering; the receiver now records a re-read buffer once, and a writer run twice
    for one cycle leaves its buffer as it is.)"""
    def burst():  # 300 messages inside one period, then one more: a full JACK buffer spills into the next cycle
        t0 = time.monotonic_ns() + 200_000_000
        plan = [(t0 + k * 1000, mido.Message("control_change", channel=k % 16, control=k % 120, value=k % 128))
                for k in range(300)]
        return plan + [(t0 + 500_000, mido.Message("note_on", note=60, velocity=1))]

    def content(result, missed):
        plan, received = result
        sent = [bytes(m.bytes()).hex() for _, m in plan]
        wanted = set(sent)
        mine = [h for _, h in received if h in wanted]
        arrived = list(dict.fromkeys(mine))  # first arrivals; a missed cycle can lose one, never reorder
        if arrived != [h for h in sent if h in set(arrived)]:
            return "what arrived of the burst is out of order"
        if missed == 0 and (arrived != sent or len(mine) != len(sent)):  # all 301 fall in a dozen cycles
            return f"{len(sent) - len(arrived)} of the burst lost, {len(mine) - len(arrived)} arrived twice"
        return None

    realtime.judge(lambda: play(jack_peers, "lsys-burst", burst), content, lambda result: None)


def test_no_note_hangs_after_random_flushes(jack_peers, attempt_cleanly, request):
    def once():
        rng = random.Random(11)
        with jack_peers.peer("receive", "lsys-frames-chaos") as proc:
            out = JackMidiOutput("lsys-frames-chaos:in")
            sched = Scheduler(out).start()
            for _ in range(400):
                now = time.monotonic_ns()
                burst = []
                for _ in range(rng.randint(0, 6)):
                    start = now + rng.randint(0, 80_000_000)  # some inside the lead: already in the ring
                    ch, note = rng.randint(0, 15), rng.randint(30, 90)
                    burst += [(start, mido.Message("note_on", channel=ch, note=note, velocity=90)),
                              (start + rng.randint(1_000_000, 60_000_000),
                               mido.Message("note_off", channel=ch, note=note))]
                sched.schedule_many(burst)
                time.sleep(rng.random() * 0.01)
                if rng.random() < 0.5:
                    sched.flush()  # stop / pause / locate
            began = time.monotonic()
            sched.close()
            out.close()
            closing = time.monotonic() - began
            return jack_peers.finish(proc), closing

    (received, closing), missed = attempt_cleanly(once)
    assert closing < 3
    assert len(received) > 400
    if not receiver_judged(request.node.nodeid, missed, "the notes left sounding at the receiver"):
        return
    assert still_sounding(received, all_notes_off=True) == 0
    if not missed:  # every cycle arrived: the note-offs alone end every note (CC 123 is only belt and braces)
        assert still_sounding(received, all_notes_off=False) == 0


def still_sounding(received, all_notes_off: bool) -> int:
    """How many notes a synthesiser at the receiver would still play."""
    sounding: dict[tuple[int, int], int] = {}
    for _, h in received:
        m = mido.Message.from_bytes(bytes.fromhex(h))
        if m.type == "note_on" and m.velocity:
            sounding[(m.channel, m.note)] = sounding.get((m.channel, m.note), 0) + 1
        elif m.type in ("note_on", "note_off"):
            sounding[(m.channel, m.note)] = max(0, sounding.get((m.channel, m.note), 0) - 1)
        elif all_notes_off and m.type == "control_change" and m.control == 123:
            sounding = {key: n for key, n in sounding.items() if key[0] != m.channel}
    return sum(sounding.values())


def test_chosen_automatically_on_jack(jack_server, jack_peers, monkeypatch):
    with jack_peers.peer("receive", "lsys-choice"):
        with open_midi_output("choice:in") as out:
            assert isinstance(out, JackMidiOutput) and out.name == "lsys-choice:in" and out.connected
        with open_midi_output(virtual=True) as out:
            assert isinstance(out, JackMidiOutput) and out.name.startswith("LSys Studio")
        monkeypatch.setenv("LSYS_JACK_OUTPUT", "rtmidi")
        with open_midi_output("choice:in") as out:
            assert isinstance(out, MidiOutput)
        with pytest.raises(MidiPortError, match="(?s)no MIDI output port matches 'nowhere'.*lsys-choice:in"):
            monkeypatch.delenv("LSYS_JACK_OUTPUT")
            open_midi_output("nowhere")


def test_lost_target_is_reported_and_reconnected(jack_server, jack_peers):
    events: list[str] = []
    with jack_peers.peer("receive", "lsys-frames-flaky") as first:
        out = JackMidiOutput("lsys-frames-flaky:in", watch_interval_s=0.05,
                             on_lost=lambda n: events.append("lost"), on_restored=lambda n: events.append("back"))
        first.stdin.close()
        first.wait(10)
    deadline = time.monotonic() + 5
    while "lost" not in events and time.monotonic() < deadline:
        time.sleep(0.02)
    assert events == ["lost"] and not out.connected
    assert out.send(mido.Message("note_on", note=61)) is False
    with jack_peers.peer("receive", "lsys-frames-flaky") as second:
        deadline = time.monotonic() + 5
        while "back" not in events and time.monotonic() < deadline:
            time.sleep(0.02)
        assert events == ["lost", "back"] and out.connected
        sent = [mido.Message("note_on", note=62), mido.Message("note_off", note=62)]
        assert all(out.send(m) for m in sent)
        out.close()  # lets the ring empty first
        got = jack_peers.finish(second)
    assert [h for _, h in got] == [bytes(m.bytes()).hex() for m in sent]
