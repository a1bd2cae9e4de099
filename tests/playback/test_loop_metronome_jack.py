"""The loop (cycle) and the metronome on a real JACK server, into a receiver in its own process
(tests/support/jack_peer.py): a loop wraps 20 times with every note-on matched by its note-off and the same
notes on every pass; the metronome's count-in and clicks arrive on the beats. Content is checked exactly
on every run; timing through ``realtime.judge`` (only where JACK kept time)."""

from __future__ import annotations

import time

import pytest

from lsys_studio.devices.midi_ports import MidiOutput
from lsys_studio.music.events import Note
from lsys_studio.playback.conductor import Conductor
from lsys_studio.playback.metronome import ACCENT_PITCH, BEAT_PITCH, CLICK_CHANNEL

BPM = 240  # a beat is 0.25 s: 20 passes of a two-beat loop take 10 s
LOOP = (4, 6)  # the trio's second bar, first half
WRAPS = 20


def paired(messages):
    """[t on, t off, channel, pitch, velocity] for each note-on, matched with the next note-off of its key."""
    open_, out = {}, []
    for t, m in messages:
        if m.type == "note_on" and m.velocity:
            open_.setdefault((m.channel, m.note), []).append(len(out))
            out.append([t, None, m.channel, m.note, m.velocity])
        elif m.type in ("note_on", "note_off") and open_.get((m.channel, m.note)):
            out[open_[(m.channel, m.note)].pop(0)][1] = t
    return out


class Looped:
    def __init__(self) -> None:
        self.wraps: list[int] = []
        self.problems: list[str] = []

    def notify(self, kind, payload) -> None:
        if kind == "looped":
            self.wraps.append(time.monotonic_ns())
        elif kind in ("warning", "error"):
            self.problems.append(str(payload))


@pytest.mark.realtime
def test_a_loop_wraps_20_times_with_every_note_ended_and_the_same_notes_each_pass(live, jack_peers, realtime,
                                                                                sent_log, jack_server):
    path = live.GRAMMARS / "trio_players_11_6_2.lsys"
    reference = live.offline(path)
    one_pass = sorted((n for n in reference.notes() if LOOP[0] <= n.start_beats < LOOP[1]),
                      key=lambda n: n.start_beats)
    assert len({n.start_beats for n in one_pass}) >= 4  # a loop with something in it
    period_ns = jack_server.period_seconds * 1e9

    def run():
        with jack_peers.peer("receive", "loop-rx") as proc:
            out = sent_log(MidiOutput("loop-rx:in"))
            c = Conductor(live.development(path), output=out)
            seen = Looped()
            c.add_observer(seen)
            c.set_tempo(BPM)
            c.set_loop(*LOOP)
            c.locate(LOOP[0])
            c.play()
            deadline = time.monotonic() + 60
            while len(seen.wraps) < WRAPS and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.3)  # into the 21st pass (a wrap is told a lookahead before it sounds)
            c.stop()
            c.sync()
            c.drained(5)
            time.sleep(0.1)
            c.close()
            out.close()
            return live.received(jack_peers.finish(proc)), out.sent, seen

    def key(n):
        return n.channel - 1, n.pitch, n.velocity

    def content(result, missed):
        got, sent, seen = result
        if len(seen.wraps) < WRAPS:
            return f"only {len(seen.wraps)} wraps"
        for where, pairs in (("sent", sent), ("received", [] if missed else got)):
            notes = paired(pairs)
            if not pairs:
                continue
            if any(off is None for _, off, *_ in notes):
                return f"{where}: a note-on without its note-off"
            if live.sounding(m for _, m in pairs):
                return f"{where}: notes left sounding"
            keys = [(ch, p, v) for _, _, ch, p, v in notes]
            full = [key(n) for n in one_pass] * WRAPS
            if keys[:len(full)] != full:
                return f"{where}: the passes differ from the loop's notes in the render"
            rest = keys[len(full):]
            if rest != [key(n) for n in one_pass][:len(rest)] or not rest:
                return f"{where}: the 21st pass is not the loop's beginning"
        return None

    def timing(result):
        notes = paired(result[0])
        beat_ns = 60e9 / BPM
        span = (LOOP[1] - LOOP[0]) * beat_ns
        want = [k * span + (n.start_beats - LOOP[0]) * beat_ns for k in range(WRAPS) for n in one_pass]
        t0 = notes[0][0]
        errors = [abs(on - t0 - w) for (on, *_), w in zip(notes, want, strict=False)]
        if max(errors) > period_ns + 1e6:
            return f"onsets up to {max(errors) / 1e6:.2f} ms off the loop's grid"
        return None

    got, sent, seen = realtime.judge(run, content, timing)
    assert not [p for p in seen.problems if "late" not in p]  # lateness only when the machine is busy


@pytest.mark.realtime
def test_the_count_in_and_the_metronome_clicks_arrive_on_the_beats(live, jack_peers, realtime, sent_log,
                                                                  jack_server):
    path = live.GRAMMARS / "trio_players_11_6_2.lsys"
    reference = live.offline(path)
    first = min(n.start_beats for n in reference.notes())
    assert first == 0
    period_ns = jack_server.period_seconds * 1e9
    beats = 8

    def run():
        with jack_peers.peer("receive", "click-rx") as proc:
            out = sent_log(MidiOutput("click-rx:in"))
            c = Conductor(live.development(path), output=out)
            c.set_tempo(BPM)
            c.set_range(0, beats)
            c.set_metronome(True, count_in_bars=1)
            c.play()
            assert c.wait(30) and c.drained(5)
            time.sleep(0.1)
            c.close()
            out.close()
            return live.received(jack_peers.finish(proc)), out.sent

    clicks_wanted = [ACCENT_PITCH, BEAT_PITCH, BEAT_PITCH, BEAT_PITCH] * 3  # a bar of count-in, two bars

    def clicks(pairs):
        return [(t, m.note) for t, m in pairs if m.type == "note_on" and m.velocity and m.channel == CLICK_CHANNEL - 1]

    def content(result, missed):
        for where, pairs in (("sent", result[1]), ("received", [] if missed else result[0])):
            if not pairs:
                continue
            if [p for _, p in clicks(pairs)] != clicks_wanted:
                return f"{where}: clicks {[p for _, p in clicks(pairs)]}, not a count-in bar and a click a beat"
            if live.sounding(m for _, m in pairs):
                return f"{where}: notes left sounding"
            music = [m for _, m in pairs if m.type == "note_on" and m.velocity and m.channel != CLICK_CHANNEL - 1]
            if len(music) != len([n for n in reference.notes() if n.start_beats < beats]):
                return f"{where}: {len(music)} notes of the piece"
        return None

    def timing(result):
        got = result[0]
        beat_ns = 60e9 / BPM
        ticks = clicks(got)
        t0 = ticks[0][0]
        errors = [abs(t - t0 - k * beat_ns) for k, (t, _) in enumerate(ticks)]
        first_note = next(t for t, m in got if m.type == "note_on" and m.velocity and m.channel != CLICK_CHANNEL - 1)
        if max(errors) > period_ns + 1e6:
            return f"clicks up to {max(errors) / 1e6:.2f} ms off the beats"
        if abs(first_note - t0 - 4 * beat_ns) > period_ns + 1e6:
            return f"the music began {(first_note - t0) / 1e6:.1f} ms after the count-in's first click, not a bar"
        return None

    realtime.judge(run, content, timing)
    assert any(isinstance(n, Note) for n in reference.notes())
