"""Live inputs on a real JACK server (issue 19, points 1-3): a separate JACK process (``jack_peer.py daw``)
sends controller moves or a played phrase into LSys Studio's live input while a program plays into a
receiver process. Content is checked exactly on every run (what the Conductor sent, and the take rendered
again); the reaction time only on a run where JACK kept time (``realtime.judge``).
"""

from __future__ import annotations

import json
import time

import pytest

from lsys_studio.cli.render import render_file
from lsys_studio.devices.midi_ports import MidiInput, MidiOutput
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import parse_program
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.conductor import Conductor

pytestmark = pytest.mark.realtime

#: A note every half beat at 120 bpm (a step is 0.25 s); controller 1 past half way: G5 instead of C4.
GESTURE = """live high = cc(1, default 0, min 0, max 1);
set bpm = 120; set steps = 20; set step_beats = 0.5;
axiom: x;
x : high > 0.5 -> x EN G5;
x -> x EN C4;
G5 -> ; C4 -> ;
"""

#: The same gesture in a timed L-system (thesis 8.2): a module lives half a beat, its successor is chosen
#: at its death by what arrived before it.
TIMED_GESTURE = """live high = cc(1, default 0, min 0, max 1);
set bpm = 120; set beats = 10;
axiom: (x, 0);
(x, 0.5) : high > 0.5 -> (G5, 0) (x, 0);
(x, 0.5) -> (C4, 0) (x, 0);
(G5, 0.5) -> ;
(C4, 0.5) -> ;
"""

#: Silent until the call (the C major chord, then D) has been played; then it answers A5 F5, a step long.
CALL = """live call = notes();
set bpm = 120; set steps = 8; set step_beats = 2;
axiom: x;
(C E G) D | x -> x A5 F5;
A5 -> ; F5 -> ;
"""

LOOKAHEAD_S = 0.1  # the Conductor's default: intervals are computed this far ahead of what sounds
INTERVAL_S = 0.04


def _perform(jack_peers, sent_log, name: str, program: str, plan: list[dict], tmp_path):
    """Play ``program`` into a receiver peer while a sender peer plays ``plan`` into the live input; what was
    sent, the sender's report, what the receiver got, and the take rendered again (notes as (beat, pitch))."""
    m = parse_program(program, "lsys")
    live = LiveInputs(m.live)
    with jack_peers.peer("receive", f"{name}-rx") as rx, jack_peers.peer("daw", f"{name}-tx", json.dumps(plan)) as tx:
        out = sent_log(MidiOutput(f"{name}-rx:in"))
        c = Conductor(development_for(m, live=live), output=out, midi_input=MidiInput, live=live)
        c.open_live(f"{name}-tx:mtc")
        c.play()
        time.sleep(0.3)
        tx.stdin.write("go\n")
        tx.stdin.flush()
        report = json.loads(tx.stdout.readline())  # once the last event is sent
        time.sleep(plan[-1].get("silence", 0.2))  # the plan's closing silence: the answer is heard
        c.stop()
        assert c.drained(10)
        time.sleep(0.1)
        take = tmp_path / f"{name}.json"
        end = c.save_take(take)
        c.close()
        out.close()
        got = json.loads(rx.communicate(timeout=30)[0])
    path = tmp_path / f"{name}.lsys"
    path.write_text(program)
    again = render_file(path, take=take)
    rendered = [(n.pitch, n.velocity) for n in again.performance.notes() if n.start_beats < end]
    return out.sent, report, got, rendered


def _reactions(sent, report) -> list[float]:
    """Seconds from each controller move (as the sender sent it) to the first note it changed."""
    out = []
    for move, pitch in ((report["starts_ns"][1], 79), (report["starts_ns"][3], 60)):
        first = next((t for t, m in _ons(sent) if t > move and m.note == pitch), None)
        out.append(round((first - move) / 1e9, 3) if first is not None else None)
    return out


def _ons(pairs):
    return [(t, m) for t, m in pairs if m.type == "note_on" and m.velocity]


@pytest.mark.parametrize("program", [GESTURE, TIMED_GESTURE], ids=["lsystem", "timed"])
def test_controller_moves_steer_what_plays_within_one_step_and_the_take_renders_the_same(
        jack_peers, realtime, sent_log, tmp_path, program):
    plan = [{"silence": 1.2}, {"raw": ["b0017f"]}, {"silence": 1.5}, {"raw": ["b00100"]}, {"silence": 1.0}]
    name = "gesture" if program is GESTURE else "timed-gesture"

    def run():
        return _perform(jack_peers, sent_log, name, program, plan, tmp_path)

    def content(result, missed):
        sent, report, _got, rendered = result
        pitches = [m.note for _t, m in _ons(sent)]
        runs = [p for k, p in enumerate(pitches) if k == 0 or pitches[k - 1] != p]
        print(f"reaction (move sent -> first changed note sent): {_reactions(sent, report)} s, "
              f"{missed} JACK cycles missed")
        # a missed JACK cycle can lose a move on its way in: then only the take (what the input got) is exact
        if runs != [60, 79, 60] and (missed == 0 or runs != [60, 79, 60][:len(runs)]):
            return f"the moves were not heard as C4..., G5..., C4...: {pitches}"
        if [(m.note, m.velocity) for _t, m in _ons(sent)] != rendered:
            return f"the take renders to other notes: sent {pitches}, rendered {[p for p, _v in rendered]}"
        return None

    def timing(result):
        sent, report, _got, _rendered = result
        bound = LOOKAHEAD_S + INTERVAL_S + 0.25 + 0.02  # computed ahead, one interval, one step (0.25 s)
        for late in _reactions(sent, report):
            if late is None or late > bound:
                return f"a move was heard {late} s later (more than one step: {bound:.3f} s)"
        return None

    realtime.judge(run, content, timing)


def test_a_phrase_played_into_the_input_is_answered(jack_peers, realtime, sent_log, tmp_path):
    call = ["903c64", "904064", "904364"]  # the chord C E G (three events 10 ms apart), then D
    plan = [{"silence": 0.8}, {"raw": call, "gap": 0.01}, {"silence": 0.3}, {"raw": ["903e64", "803e00"], "gap": 0.2},
            {"silence": 2.5}]

    def run():
        return _perform(jack_peers, sent_log, "call", CALL, plan, tmp_path)

    def content(result, missed):
        sent, _report, _got, rendered = result
        pitches = [m.note for _t, m in _ons(sent)]
        # a missed JACK cycle can lose part of the call on its way in; the take (what the input got) rendered
        # again must still give exactly what was sent, answer or none
        if (missed == 0 or pitches) and (not pitches or pitches[:2] != [81, 77] or set(pitches) != {81, 77}):
            return f"the call was not answered A5 F5: {pitches}"
        if [(m.note, m.velocity) for _t, m in _ons(sent)] != rendered:
            return f"the take renders to other notes: sent {pitches}, rendered {[p for p, _v in rendered]}"
        return None

    def timing(result):
        sent, report, _got, _rendered = result
        played = report["sent"][-2][0]  # the D: the call is complete
        first = _ons(sent)[0][0]
        bound = LOOKAHEAD_S + INTERVAL_S + 1.0 + 0.02  # a step is 2 beats = 1 s
        if not 0 < (first - played) / 1e9 <= bound:
            return f"answered {(first - played) / 1e9:.3f} s after the call (not within one step, {bound:.2f} s)"
        return None

    realtime.judge(run, content, timing)


