"""Live inputs through the Conductor, offline (no ports): what arrives changes what develops from the next
step; the take saved replays to the same notes (``render --take``), and a seek in the replay is exact."""

from __future__ import annotations

from fractions import Fraction

from lsys_studio.cli.render import render_file
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.lang.loader import parse_program
from lsys_studio.music.events import Note
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.conductor import Conductor

#: One note a beat; controller 1 picks its register and controller 2 its loudness, from the next step on.
PROGRAM = """live high = cc(1, default 0, min 0, max 1);
live loud = cc(2, default 0.5, min 0, max 1);
set bpm = 120; set steps = 40; set step_beats = 1;
axiom: x;
x : high > 0.5 -> x velN(loud) G5;
x -> x velN(loud) C4;
G5 -> ; C4 -> ;
"""


def notes(events):
    return [(round(e.start_beats, 9), e.pitch, e.velocity) for e in events if isinstance(e, Note)]


def test_offline_the_defaults_play():
    m = parse_program(PROGRAM, "lsys")
    alone = notes(perform(development_for(m)).events)
    with_inputs = notes(perform(development_for(m, live=LiveInputs(m.live, fixed=True))).events)
    assert alone == with_inputs
    assert {(p, v) for _b, p, v in alone} == {(60, 64)}


def _live_run(m, moves):
    """Perform interval by interval (0.25 s = half a beat), feeding each move before the interval at its
    beat: the notes performed and the conductor."""
    live = LiveInputs(m.live)
    c = Conductor(development_for(m, live=live), live=live)
    got = []
    t = Fraction(0)
    step = Fraction(1, 4)
    while t < 20:
        beat = float(c.beats_at(t))
        for at, data in moves:
            if at == beat:
                c.live_feed(bytes(data))
        got.extend(c.perform(t, step, send=False).events())
        c._pos_s = t = t + step
    return notes(got), c


def test_a_move_takes_effect_from_the_next_step_and_the_take_replays_exactly(tmp_path):
    m = parse_program(PROGRAM, "lsys")
    moves = [(4.5, (0xB0, 1, 127)), (7.0, (0xB0, 2, 100)), (12.5, (0xB0, 1, 0))]
    heard, c = _live_run(m, moves)
    by_beat = {b: (p, v) for b, p, v in heard}
    assert by_beat[4.0] == (60, 64) and by_beat[5.0] == (79, 64)  # stamped 4.5: step 5 answers
    assert by_beat[7.0] == (79, 64) and by_beat[8.0][1] == 100  # stamped 7.0: read strictly after it
    assert by_beat[13.0] == (60, 100)
    take = tmp_path / "take.json"
    end = c.save_take(take)
    assert end == 40.0
    program = tmp_path / "piece.lsys"
    program.write_text(PROGRAM)
    replay = render_file(program, take=take, midi=str(tmp_path / "out.mid"))
    assert [n for n in notes(replay.performance.events) if n[0] < end] == heard
    assert heard != notes(perform(development_for(m)).events)  # the moves were heard


def test_a_seek_in_the_replay_of_a_take_is_exact(tmp_path):
    m = parse_program(PROGRAM, "lsys")
    heard, c = _live_run(m, [(3.0, (0xB0, 1, 127)), (9.5, (0xB0, 2, 20)), (15.0, (0xB0, 1, 10))])
    take = tmp_path / "take.json"
    c.save_take(take)
    live, end = LiveInputs.from_take_file(take, m.live)
    replay = Conductor(development_for(m, live=live, beats=end), live=live)
    for target in (12, 6, 17, 2):  # forwards and backwards: the state at b is the take's before b
        seconds = replay.seconds_at(target)
        replay._relocate(seconds)
        got = notes(replay.perform(seconds, Fraction(3, 2), send=False).events())
        assert got == [n for n in heard if target <= n[0] < target + 3], target


def test_a_live_relocation_forgets_what_came_after_it():
    m = parse_program(PROGRAM, "lsys")
    _heard, c = _live_run(m, [(3.0, (0xB0, 1, 127)), (9.0, (0xB0, 1, 0))])
    c._relocate(c.seconds_at(6))
    assert [row[0] for row in c.live.take()["values"]] == [3.0]
    assert c.live.high_water == 6.0


def test_played_notes_make_chords_and_feed_velocity():
    live = LiveInputs(parse_program("live v = velocity(min 0, max 127);\nlive call = notes();\naxiom: x;\n",
                                    "lsys").live)
    for beat, pitch in ((1.0, 60), (1.05, 64), (1.1, 67), (2.0, 62)):
        live.feed(bytes((0x90, pitch, 90)), beat)
    live.feed(bytes((0x80, 62, 0)), 2.5)
    live.at(3.0)
    assert live.played_events(2) == [(("note", 0, 4), ("note", 4, 4), ("note", 7, 4)), (("note", 2, 4),)]
    assert live.value("v") == 90.0
    live.at(1.0)
    assert live.played_events(2) == []  # strictly before the cursor
