"""The Conductor on a real JACK server: into a receiver process, chasing a "DAW" process's MTC (lock, notes
on the timecode, a jump, free-wheel and stop), surviving bad timecode, and sending MTC and clock.

Nothing is mocked: the dummy-driver server (``jack_server``), peers in their own processes with their own
JACK clients (tests/midi/jack_peer.py, whose MTC encoder is independent of lsys_studio), and LSys Studio's
ports, scheduler, chaser and Conductor on the other side.
"""

from __future__ import annotations

import random
import time

import pytest
from support.jack_fixtures import NotJudged

from lsys_studio.devices.midi_ports import MidiOutput
from lsys_studio.export.midifile import resolve_overlaps
from lsys_studio.playback.conductor import Conductor
from lsys_studio.timing.smpte import FrameRate, parse_timecode

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

PPQ = 3840  # the player's time grid: resolve_overlaps at this resolution keeps every note where it is


def expected_notes(reference):
    """(seconds on, seconds off, channel 0-15, pitch, velocity) of the render, as the MIDI file has them."""
    rows = [(reference.seconds_at(on / PPQ), reference.seconds_at(off / PPQ), n.channel - 1, n.pitch, n.velocity)
            for on, off, n in resolve_overlaps(reference.notes(), PPQ)]
    order = {id(n): k for k, n in enumerate(reference.notes())}
    pairs = sorted(zip(rows, resolve_overlaps(reference.notes(), PPQ), strict=True),
                   key=lambda r: (r[0][0], order[id(r[1][2])]))
    return [r for r, _ in pairs]


def paired(messages):
    """(t on, t off, channel, pitch, velocity) for each note-on, matched with the next note-off of its key."""
    open_, out = {}, []
    for t, m in messages:
        if m.type == "note_on" and m.velocity:
            open_.setdefault((m.channel, m.note), []).append(len(out))
            out.append([t, None, m.channel, m.note, m.velocity])
        elif m.type in ("note_on", "note_off") and open_.get((m.channel, m.note)):
            out[open_[(m.channel, m.note)].pop(0)][1] = t
    return out


def test_eight_bars_into_a_jack_receiver_are_exactly_the_offline_render(live, jack_peers, realtime, sent_log,
                                                                       jack_server):
    path = live.GRAMMARS / "trio_players_11_6_2.lsys"  # 11.6.2: three players, 8 bars of 4/4
    reference = live.offline(path)
    assert reference.end_beats == 32 and len(reference.players) == 3
    want = expected_notes(reference)
    period_ns = jack_server.period_seconds * 1e9

    def run():
        with jack_peers.peer("receive", "cond-8bars") as proc:
            out = sent_log(MidiOutput("cond-8bars:in"))
            c = Conductor(live.development(path), output=out)
            c.play()
            assert c.wait(60) and c.drained(10)
            time.sleep(0.1)
            c.close()
            out.close()
            return live.received(jack_peers.finish(proc)), out.sent

    def same_notes(pairs) -> str | None:
        notes = paired(pairs)
        if [(ch, p, v) for _, _, ch, p, v in notes] != [(ch, p, v) for _, _, ch, p, v in want]:
            return "the notes (channel, pitch, velocity, order) differ from the render"
        if any(off is None for _, off, *_ in notes):
            return "a note-on without its note-off"
        if live.sounding(m for _, m in pairs):
            return "notes left sounding"
        return None

    def content(result, missed):
        got, sent = result
        problem = same_notes(sent)  # what the Conductor sent, exactly, however busy the machine
        if problem is not None:
            return f"sent: {problem}"
        if not missed and [m.bytes() for _, m in got] != [m.bytes() for _, m in sent]:
            return "JACK kept time, yet the receiver did not get exactly what was sent"
        return None

    def timing(result):
        notes = paired(result[0])
        t0 = notes[0][0]
        onsets = [abs(on - t0 - s * 1e9) for (on, *_), (s, *_) in zip(notes, want, strict=True)]
        lengths = [abs((off - on) - (e - s) * 1e9) for (on, off, *_), (s, e, *_) in zip(notes, want, strict=True)]
        if max(onsets) > period_ns + 1e6 or max(lengths) > 2 * period_ns + 1e6:
            return f"onset error up to {max(onsets) / 1e6:.2f} ms, length error {max(lengths) / 1e6:.2f} ms"
        return None

    got, sent = realtime.judge(run, content, timing)
    assert len(paired(sent)) == len(reference.notes())


RATES = [("25", "01:00:00:00", "01:00:01:00", "01:02:00:00"), ("29.97df", "01:00:00;00", "01:00:01;00", "01:02:00;02")]


@pytest.mark.parametrize("rate_label,daw_start,piece_start,jump", RATES)
def test_chases_a_daw_locks_plays_on_the_timecode_follows_a_jump_and_stops(
        live, jack_peers, jack_retry, jack_server, rate_label, daw_start, piece_start, jump):
    rate = FrameRate.parse(rate_label)
    frame_ns = 1e9 / float(rate.fps)
    reference = live.offline(live.WALK)  # 150 s of random quarter notes at 240 bpm
    onsets = [(reference.seconds_at(n.start_beats), n.pitch) for n in reference.notes()]
    piece0 = float(parse_timecode(piece_start, rate).to_seconds())
    plan = [{"tc": daw_start, "rate": rate_label, "seconds": 3.0}, {"tc": jump, "rate": rate_label, "seconds": 2.0}]

    def run():
        return live.chase(jack_peers, "cond-chase", plan, live.WALK, start_timecode=piece_start, mtc_rate=rate)

    def check(result, missed):
        report, got, seen, alive = result
        slack = 1 if missed else 0
        starts, sent = report["starts_ns"], report["sent"]
        n1 = round(3.0 * 4 * float(rate.fps))
        first = jack_peers.Timeline(sent, daw_start, rate_label, 0, n1)
        second = jack_peers.Timeline(sent, jump, rate_label, n1)
        states = [(t, p) for t, k, p in seen if k == "state"]
        locked = next((t for t, p in states if p == "locked"), None)
        if not alive or any(k == "error" for _, k, _ in seen):
            return "the conductor failed"
        if locked is None or locked - starts[0] > (2.25 + 2 * slack) * frame_ns:
            return f"locked {None if locked is None else (locked - starts[0]) / frame_ns} frames after the timecode began"
        moved = [t for t, k, _ in seen if k == "relocated" and t > starts[1]]
        if not moved or moved[0] - starts[1] > (2.25 + 2 * slack) * frame_ns:
            return "did not follow the jump within 2 frames and a quarter"
        ons = live.note_ons(got)
        # before the jump: every note of the piece's first 2 s, each at its timecode
        before = [(s, n) for s, n in ((first.seconds(t) - piece0, m.note) for t, m in ons if t < starts[1])
                  if s < 1.99]  # a note at the very instant of the jump may go either way
        want = [(s, p) for s, p in onsets if s < 1.99]
        # after the jump: from where it relocated to, the play-through's notes, each at its new timecode
        after = [(second.seconds(t) - piece0, m.note) for t, m in ons if moved[0] < t < sent[-1][0]]
        if not after:
            return "nothing played after the jump"
        landed = second.seconds(moved[0]) - piece0
        want_after = [(s, p) for s, p in onsets if landed <= s < after[-1][0] + 0.01]
        for got_notes, want_notes, where in ((before, want, "before"), (after, want_after, "after")):
            if [p for _, p in got_notes] != [p for _, p in want_notes]:
                return f"the notes {where} the jump are not the offline render's"
            error = max(abs(s - w) for (s, _), (w, _) in zip(got_notes, want_notes, strict=True))
            if error > 0.003 + 0.004 * slack:
                return f"notes {where} the jump are {1000 * error:.2f} ms off their timecode"
        end = sent[-1][0]
        later = [(t - end, p) for t, p in states if t > end]
        if [p for _, p in later] != ["freewheeling", "stopped"] or later[-1][0] > 8 * frame_ns + 6 * frame_ns:
            return f"after the timecode stopped: {later}"
        if live.sounding(m for _, m in got):
            return "notes left sounding after the timecode stopped"
        return None

    jack_retry(run, check)


def test_bad_timecode_never_crashes_it_and_it_relocks_on_clean_timecode(live, jack_peers, jack_retry):
    reference = live.offline(live.WALK)
    onsets = [(reference.seconds_at(n.start_beats), n.pitch) for n in reference.notes()]
    plan = [{"tc": "01:00:00:00", "rate": "25", "seconds": 2.0, "mangle": 7}, {"silence": 0.6},
            {"tc": "01:00:05:00", "rate": "25", "seconds": 2.0, "mangle": 8}, {"silence": 0.6},
            {"tc": "01:00:10:00", "rate": "25", "seconds": 2.0}]

    def run():
        return live.chase(jack_peers, "cond-bad", plan, live.WALK, start_timecode="01:00:00:00")

    def check(result, missed):
        report, got, seen, alive = result
        starts, sent = report["starts_ns"], report["sent"]
        if not alive or any(k == "error" for _, k, _ in seen):
            return "the conductor failed on bad timecode"
        clean = jack_peers.Timeline(sent, "01:00:10:00", "25", len(sent) - 200)
        relock = [t for t, k, p in seen if k == "state" and p == "locked" and t > starts[4]]
        if not relock or relock[0] - starts[4] > (2.25 + 2 * bool(missed)) * 40e6:
            return "did not re-lock within 2 frames and a quarter of clean timecode"
        ons = [(clean.seconds(t) - 3600, m.note) for t, m in live.note_ons(got) if relock[0] + 0.3e9 < t < sent[-1][0]]
        want = [(s, p) for s, p in onsets if ons and ons[0][0] - 0.01 < s < ons[-1][0] + 0.01]
        if not ons or [p for _, p in ons] != [p for _, p in want]:
            return "after re-locking, the notes are not the offline render's"
        if max(abs(s - w) for (s, _), (w, _) in zip(ons, want, strict=True)) > 0.003 + 0.004 * bool(missed):
            return "after re-locking, the notes are off their timecode"
        if live.sounding(m for _, m in got):
            return "notes left sounding"
        return None

    jack_retry(run, check)


def test_five_hundred_random_transport_operations_leave_no_note_sounding_at_the_receiver(live, jack_peers, jack_retry):
    def run():
        rng = random.Random(11)
        with jack_peers.peer("receive", "cond-ops") as proc:
            out = MidiOutput("cond-ops:in")
            c = Conductor(live.development(live.FAST), output=out, interval_s=0.01, lookahead_s=0.02)
            ops = [c.play, c.play, c.pause, c.stop, c.rewind, c.step, lambda: c.locate(rng.uniform(0, 150)),
                   lambda: c.set_tempo(rng.choice((None, 300, 480))), lambda: c.set_sync("internal")]
            c.play()
            for _ in range(500):
                rng.choice(ops)()
                time.sleep(0.1 if rng.random() < 0.1 else rng.random() * 0.01)  # now and then, let it play
            assert c.sync(10)
            time.sleep(0.2)
            c.close()
            out.close()
            return live.received(jack_peers.finish(proc))

    def check(got, missed):
        if live.sounding(m for _, m in got):
            return "a note was left sounding"
        if len(live.note_ons(got)) < 100:
            return f"only {len(live.note_ons(got))} notes played"
        return None

    jack_retry(run, check)


def test_a_daw_can_follow_its_mtc_and_clock(live, jack_peers, realtime, sent_log, jack_server):
    reference = live.offline(live.WALK)
    onsets = [(reference.seconds_at(n.start_beats), n.pitch) for n in reference.notes()]

    def run():
        with jack_peers.peer("receive", "cond-notes") as notes, jack_peers.peer("receive", "cond-mtc") as mtc, \
                jack_peers.peer("receive", "cond-clk") as clk:
            ports = [sent_log(MidiOutput(f"cond-{name}:in")) for name in ("notes", "mtc", "clk")]
            c = Conductor(live.development(live.WALK), output=ports[0], mtc_out=ports[1], clock_out=ports[2],
                          start_timecode="00:59:59:00", mtc_rate="25")
            c.play()
            time.sleep(2.5)
            c.pause()
            c.sync()
            stopped = c.status.position_seconds
            time.sleep(0.1)
            c.close()
            for p in ports:
                p.close()
            return [live.received(jack_peers.finish(p)) for p in (notes, mtc, clk)] + [stopped] \
                + [[p.sent for p in ports]]

    def streams(notes, mtc, clk, stopped) -> str | None:
        """The content and order of the three streams: MTC as the independent encoder writes it, the
        render's notes in order, a clock from start to stop."""
        raw = [(t, bytes(m.bytes())) for t, m in mtc]
        if raw[0][1] != jack_peers.full_frame(jack_peers.pypi_timecode.Timecode("25", "00:59:59:00"), "25"):
            return "MTC did not begin with a full frame of the start"
        quarters = [(t, d) for t, d in raw if d[0] == 0xF1]
        tc = jack_peers.pypi_timecode.Timecode("25", "00:59:59:00")
        expected = [jack_peers.quarter_frame(k % 8, tc + 2 * (k // 8), "25") for k in range(len(quarters))]
        got = [d for _, d in quarters]
        if got != expected:
            k = next(i for i, (a, b) in enumerate(zip(got, expected, strict=True)) if a != b)
            return (f"MTC quarter-frames differ from the independent encoder's from #{k} of {len(got)}: "
                    f"{[d.hex() for d in got[max(0, k - 2):k + 3]]} != {[d.hex() for d in expected[max(0, k - 2):k + 3]]}")
        if raw[-1][1][0] != 0xF0:
            return "no full frame at the stop"
        pitches = [m.note for _, m in live.note_ons(notes)]
        if len(pitches) < 6 or pitches != [p for _, p in onsets[:len(pitches)]]:
            return "the notes are not the render's, in order"
        kinds = [m.type for _, m in clk]
        pulses = [t for t, m in clk if m.type == "clock"]
        if kinds[0] != "start" or kinds[-1] != "stop" or abs(len(pulses) - 96 * stopped) > 3:  # 240 bpm
            return f"clock: {kinds[:2]}...{kinds[-2:]}, {len(pulses)} pulses"
        return None

    def content(result, missed):
        notes, mtc, clk, stopped, sent = result
        problem = streams(*sent, stopped)  # what the Conductor sent, exactly, however busy the machine
        if problem is not None:
            return f"sent: {problem}"
        if not missed:
            for name, got, out in zip(("notes", "MTC", "clock"), (notes, mtc, clk), sent, strict=True):
                if [m.bytes() for _, m in got] != [m.bytes() for _, m in out]:
                    return f"JACK kept time, yet the {name} receiver did not get exactly what was sent"
        return None

    def timing(result):
        notes, mtc, clk, stopped, _sent = result
        quarters = [(t, bytes(m.bytes())) for t, m in mtc if m.bytes()[0] == 0xF1]
        timeline = jack_peers.Timeline([[t, d.hex()] for t, d in quarters], "00:59:59:00", "25")
        ons = [(timeline.seconds(t) - 3599, m.note) for t, m in live.note_ons(notes) if timeline.covers(t)]
        want = [(s, p) for s, p in onsets if ons[0][0] - 0.01 < s < ons[-1][0] + 0.01]
        if [p for _, p in ons] != [p for _, p in want]:
            return "the notes a follower hears are not the render's"
        if max(abs(s - w) for (s, _), (w, _) in zip(ons, want, strict=True)) > jack_server.period_seconds + 0.001:
            return "the notes are not where the MTC says"
        pulses = [t for t, m in clk if m.type == "clock"]
        first_note = live.note_ons(notes)[0][0]
        errors = [abs(p - first_note - k * 1e9 / 96) for k, p in enumerate(pulses)]  # 96 pulses a second
        if max(errors) > 2 * jack_server.period_seconds * 1e9 + 1e6:
            return f"clock pulses up to {max(errors) / 1e6:.2f} ms off the beat"
        return None

    realtime.judge(run, content, timing)


def test_follows_a_midi_clock_start_to_stop(live, jack_peers, realtime):
    reference = live.offline(live.WALK)  # 240 bpm; the DAW's clock runs at 180: the piece follows it
    # It locks on the first pulse (the tempo is the piece's until the second pulse measures the clock's).
    onsets = [(n.start_beats, n.pitch) for n in reference.notes()]
    plan = [{"clock": 180, "beats": 8}]

    def run():
        return live.chase(jack_peers, "cond-clk", plan, live.WALK, sync="clock")

    def heard_and_wanted(result):
        report, got, seen, _alive = result
        t0 = report["starts_ns"][0]
        locked = next(p for _, k, p in seen if k == "relocated")[0]  # a note before the lock cannot be caught
        heard = [((t - t0) / 1e9 * 3, m.note) for t, m in live.note_ons(got)]  # beats of the clock's 180 bpm
        heard = [(b, p) for b, p in heard if b < 8 - 0.01]  # a note on the very beat of Stop may go either way
        return locked, heard, [(b, p) for b, p in onsets if locked <= b < 8 - 0.01]

    def content(result, missed):
        _report, got, seen, alive = result
        states = [p for _, k, p in seen if k == "state"]
        if alive and missed and "locked" not in states:  # the clock's Start or its pulses lost in a missed cycle
            return NotJudged(f"the piece never locked (states {states})")
        if not alive or states[-2:] != ["locked", "stopped"]:
            return f"states {states}"
        locked, heard, want = heard_and_wanted(result)
        if missed:  # a missed cycle loses pulses and notes on the way: the receiver's notes are not judged
            return None
        if locked > 2 / 24 or [p for _, p in heard] != [p for _, p in want]:
            return (f"locked at beat {locked:.3f}: the notes are not the render's, beat for beat: heard "
                    f"{[(round(b, 3), p) for b, p in heard]}, want {want}")
        if live.sounding(m for _, m in got):
            return "notes left sounding after Stop"
        return None

    def timing(result):
        _locked, heard, want = heard_and_wanted(result)
        late = [abs(b - w) * 1000 / 3 for (b, _), (w, _) in zip(heard, want, strict=True)]
        return None if max(late) <= 3 else f"notes up to {max(late):.2f} ms off the clock's beats"

    realtime.judge(run, content, timing)


def test_a_lost_port_is_reported_and_the_performance_goes_on_when_it_returns(live, jack_peers, jack_retry):
    reference = live.offline(live.WALK)
    onsets = [(reference.seconds_at(n.start_beats), n.pitch) for n in reference.notes()]

    def run():
        seen = []
        with jack_peers.peer("receive", "cond-flaky") as first:
            out = MidiOutput("cond-flaky:in", watch_interval_s=0.05)
            c = Conductor(live.development(live.WALK), output=out)
            c.add_observer(lambda kind, payload: seen.append((time.monotonic_ns(), kind, payload)))
            c.play()
            time.sleep(1.0)
            first.stdin.close()  # the synthesiser goes away in the middle of the piece
            first.wait(10)
        time.sleep(0.5)
        with jack_peers.peer("receive", "cond-flaky") as second:
            time.sleep(1.5)
            status = c.status
            c.close()
            out.close()
            got = live.received(jack_peers.finish(second))
        return seen, got, status

    def check(result, missed):
        seen, got, status = result
        said = [p for _, k, p in seen if k == "warning"]
        if len(said) != 2 or "is gone" not in said[0] or "is back" not in said[1]:
            return f"warnings: {said}"
        if status.state != "playing" or status.position_seconds < 2.5:
            return f"the performance did not go on: {status}"
        back = next(t for t, k, p in seen if k == "warning" and "is back" in p)
        ons = [m.note for t, m in live.note_ons(got)]
        heard = [p for s, p in onsets]
        tail = next((i for i in range(len(heard)) if heard[i:i + len(ons)] == ons), None)
        if len(ons) < 4 or tail is None:
            return "after the port came back, the notes are not the render's, in order"
        if live.sounding(m for _, m in got):
            return "notes left sounding"
        return None if back else "no restore"

    jack_retry(run, check)
