"""``live NAME = SOURCE(...);`` in both languages: parsed to bindings, checked with located messages."""

from __future__ import annotations

import pytest

from lsys_studio.errors import SourceError
from lsys_studio.lang.loader import parse_program
from lsys_studio.music.live import LiveBinding

LSYS = """set top = 12;
live tension = cc(1, default 0.5, min 0, max 1);
live bent = bend(channel 2, min -2, max 2);
live press = pressure();
live loud = velocity(min 40, max top * 10);
live call = notes(channel 1);
set steps = 2;
axiom: A(1);
A(x) : tension > 0.7 && press < 1 -> A(x + bent) C;
A(x) -> A(x * loud) D;
"""


def test_lsys_bindings_parse_with_their_arguments():
    m = parse_program(LSYS, "lsys")
    got = {b.name: b for b in m.live}
    assert got["tension"] == LiveBinding("tension", "cc", 1, None, 0.5, 0.0, 1.0, 2, 6)
    assert (got["bent"].source, got["bent"].channel, got["bent"].low, got["bent"].high) == ("bend", 2, -2.0, 2.0)
    assert got["loud"].high == 120.0 and got["loud"].default == 40.0  # default: min
    assert got["call"].source == "notes" and got["call"].channel == 1
    assert set(m.live_defaults) == {"tension", "bent", "press", "loud"}  # notes are not a value
    again = parse_program(m.to_text(), "lsys")  # printed and read back: the same bindings
    assert [(b.name, b.source, b.number, b.channel, b.default, b.low, b.high) for b in again.live] == \
        [(b.name, b.source, b.number, b.channel, b.default, b.low, b.high) for b in m.live]


def test_cell_bindings_are_names_in_rules_and_rates():
    m = parse_program("live speed = cc(7, default 1, min 0.5, max 4);\nsystem s() {\n module a(real x) {\n"
                      "  rules:\n   : x < speed : rate x = speed;\n  geom: C4;\n }\n} a(0);\n", "cell")
    assert m.live_defaults == {"speed": 1.0}


@pytest.mark.parametrize(("text", "message", "line", "col"), [
    ("live t = knob(1);\naxiom: A;\n", "'knob' is not a live input", 1, 10),
    ("live t = cc(200);\naxiom: A;\n", "controller number is a whole number from 0 to 127", 1, 13),
    ("live t = cc();\naxiom: A;\n", "cc() takes a controller number", 1, 10),
    ("live t = bend(3);\naxiom: A;\n", "bend() takes no number", 1, 15),
    ("live t = cc(1, channel 17);\naxiom: A;\n", "a MIDI channel is a whole number from 1 to 16", 1, 6),
    ("live t = cc(1);\nlive t = cc(2);\naxiom: A;\n", "'t' is bound twice", 2, 6),
    ("set t = 1;\nlive t = cc(2);\naxiom: A;\n", "already a 'set' name", 2, 6),
    ("live t = notes(min 1);\naxiom: A;\n", "notes() takes only a channel", 1, 10),
    ("axiom: A(1);\nA(x) : tensoin > 1 -> A(x);\nlive tension = cc(1);\n", "unknown name 'tensoin'", 2, 8),
])
def test_bad_bindings_are_located(text, message, line, col):
    with pytest.raises(SourceError) as info:
        parse_program(text, "lsys")
    d = info.value.first
    assert message in d.message
    assert (d.line, d.column) == (line, col)


def test_live_belongs_at_the_top_level():
    with pytest.raises(SourceError, match="top level"):
        parse_program("lsystem a {\n live t = cc(1);\n axiom: C;\n}\nplayer p: a;\n", "lsys")


def test_a_module_named_like_the_keyword_still_parses():
    m = parse_program("axiom: lively;\nmodule lively;\n", "lsys")
    assert not m.live
