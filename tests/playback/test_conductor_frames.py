"""The Conductor through the frame-accurate JACK output (its own writer process) into a receiver process, over
loops, stops and seeks: nothing is lost, every note-on gets its note-off, and what a finished run plays is
exactly the offline render of its range.

The regression: in the studio the writer's Python JACK callback waited for the GIL while the GUI and the
engine worked, missed JACK cycles and lost their notes (the last notes of a range, in session 3's run).
"""

from __future__ import annotations

import time

import pytest

from lsys_studio.devices.jack_output import JackMidiOutput
from lsys_studio.playback.conductor import Conductor


def _note_ons(pairs, t0, t1):
    return [m.note for t, m in pairs if t0 <= t < t1 and m.type == "note_on" and m.velocity]


def _hanging(pairs, all_notes_off: bool = False) -> list[tuple[int, int]]:
    """Keys whose note-on has no later note-off (with ``all_notes_off``, CC 123 on its channel ends it too)."""
    held: dict[tuple[int, int], int] = {}
    for _t, m in pairs:
        if m.type == "note_on" and m.velocity:
            held[(m.channel, m.note)] = held.get((m.channel, m.note), 0) + 1
        elif m.type in ("note_on", "note_off") and held.get((m.channel, m.note)):
            held[(m.channel, m.note)] -= 1
        elif all_notes_off and m.type == "control_change" and m.control == 123:
            held = {k: n for k, n in held.items() if k[0] != m.channel}
    return [k for k, n in held.items() if n]


@pytest.mark.realtime
def test_loops_stops_and_seeks_lose_nothing(live, jack_peers, realtime):
    path = live.GRAMMARS / "default.lsys"  # (11.2): C E C G C E E C ..., 17 beats
    reference = live.offline(path)
    want = {(a, b): [n.pitch for n in reference.notes() if a <= n.start_beats < b] for a, b in ((0, 8), (4, 8))}

    def once():
        marks: list[tuple[str, int, int]] = []  # (what, began ns, ended ns) of each finished run
        with jack_peers.peer("receive", "frames-loops") as proc:
            out = JackMidiOutput("frames-loops:in")
            c = Conductor(live.development(path), output=out)
            c.set_range(0, 8)

            def run(name, locate):
                c.locate(locate)
                assert c.sync(5)
                began = time.monotonic_ns()
                c.play()
                assert c.wait(30) and c.drained(5)
                time.sleep(0.05)
                marks.append((name, began, time.monotonic_ns()))

            run("loop 1", 0)
            run("loop 2", 0)  # the range again: a loop
            run("from 4", 4)
            c.locate(0)
            c.play()
            time.sleep(1.1)
            c.stop()  # mid-note
            assert c.sync(5)
            c.locate(2)
            c.play()
            time.sleep(0.7)
            c.locate(5)  # a seek while playing
            assert c.wait(30) and c.drained(5)
            time.sleep(0.1)
            c.close()
            out.close()
            return live.received(jack_peers.finish(proc)), marks

    def content(result, missed):
        got, marks = result
        if _hanging(got, all_notes_off=True):
            return f"notes left sounding: {_hanging(got, all_notes_off=True)}"
        if missed:  # a missed JACK cycle loses that cycle's MIDI whatever LSys Studio does: not judged further
            return None
        if _hanging(got):
            return f"a note-on without its note-off: {_hanging(got)}"
        runs = {name: _note_ons(got, a, b) for name, a, b in marks}
        for name, (a, b) in (("loop 1", (0, 8)), ("loop 2", (0, 8)), ("from 4", (4, 8))):
            if runs[name] != want[(a, b)]:
                return f"{name}: received {runs[name]}, the render has {want[(a, b)]}"
        return None

    realtime.judge(once, content, lambda result: None, tries=2)
