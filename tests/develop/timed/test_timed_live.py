"""Timed L-systems read bound live names where the development is (thesis 8.2 with 11.8's live inputs).

A module rewritten at beat b reads what arrived strictly before b, in conditions and in parameters; offline
(nothing connected, no take) every name is its default. Inputs come from a fixed LiveInputs timeline, as a
take played back gives them (the real-input case is tests/playback/test_live_jack.py).
"""

from __future__ import annotations

from lsys_studio.develop.timed import TimedSystem
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import parse_program
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.conductor import Conductor

#: a note every half beat: G5 while controller 1 is past half way (a condition), else C4; G5's velocity is
#: controller 2 (a parameter)
PROGRAM = """live high = cc(1, default 0, min 0, max 1);
live loud = cc(2, default 0.5, min 0, max 1);
set bpm = 120;
set beats = 8;
axiom: (x(0), 0);
(x(n), 0.5) : high > 0.5 -> (velN(loud), 0) (G5, 0) (x(n + 1), 0);
(x(n), 0.5) -> (C4, 0) (x(n + 1), 0);
(G5, 0.5) -> ;
(C4, 0.5) -> ;
"""


def notes(program: str, live: LiveInputs | None = None):
    model = parse_program(program, "lsys")
    dev = development_for(model, live=live)
    return [(n.start_beats, n.pitch, n.velocity)
            for n in Conductor(dev, live=live, snapshots=False).render().notes()]


def take(*moves):
    """A fixed timeline (a take): each move is (name, value, beat)."""
    live = LiveInputs(parse_program(PROGRAM, "lsys").live, fixed=True)
    for name, value, beat in moves:
        live.set(name, value, beat)
    return live


def test_offline_every_live_name_is_its_default():
    as_settings = PROGRAM.replace("live high = cc(1, default 0, min 0, max 1);", "set high = 0;").replace(
        "live loud = cc(2, default 0.5, min 0, max 1);", "set loud = 0.5;")
    offline = notes(PROGRAM)
    assert offline == notes(as_settings) == notes(PROGRAM, take())
    assert {p for _b, p, _v in offline} == {60}


def test_what_plays_at_a_beat_reads_only_what_arrived_before_it():
    offline = notes(PROGRAM)
    played = notes(PROGRAM, take(("high", 1.0, 2.0), ("loud", 1.0, 3.0), ("high", 0.0, 5.0)))
    assert [b for b, _p, _v in played] == [b for b, _p, _v in offline]
    assert [n for n in played if n[0] <= 2.0] == [n for n in offline if n[0] <= 2.0]  # a rewrite at 2 reads before 2
    assert [(p, v) for b, p, v in played if 2.0 < b <= 5.0] == [(79, 64)] * 2 + [(79, 127)] * 4  # loud from 3
    assert {p for b, p, _v in played if b > 5.0} == {60}


def test_the_word_at_a_time_reads_the_same_values_either_way():
    model = parse_program(PROGRAM, "lsys")
    moves = (("high", 1.0, 1.25), ("loud", 0.2, 1.75))
    direct = TimedSystem(model, live=take(*moves)).word_at(4.0).text()
    state = TimedSystem(model, live=take(*moves)).state()
    state.advance(4.0)
    assert direct == state.word().text()
    assert "G5" in direct and direct != TimedSystem(model).word_at(4.0).text()
